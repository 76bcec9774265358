//! The error-against-time report: for each shape × case family × method, the
//! median, p99 and max of each metric, the disagreement counts and the
//! nanoseconds per ray measured in the same run; and what the reference
//! itself costs at several precisions.

use std::fmt::Write;
use std::time::Instant;

use ulpray_reference::{intersect_with, Answer, Precision};

use super::catalog::{generate, variants, Case, Family, Kind};
use super::{measure, query, reference, Measure, Verdict};
use crate::exact::Judge;
use crate::interaction::Hit;
use crate::method::Method;
use crate::scene::Scene;
use crate::shapes::CertifiedLevel;
use crate::shard::Shard;

/// What to run.
#[derive(Clone, Debug)]
pub struct Config {
    /// Rays per shape and family.
    pub rays: usize,
    /// The catalog's seed.
    pub seed: u64,
    /// Families to run.
    pub families: Vec<Family>,
    /// Shapes to run.
    pub kinds: Vec<Kind>,
    /// Methods to compare.
    pub methods: Vec<Method>,
    /// Whether to time the reference itself.
    pub reference_cost: bool,
    /// Which block of each shape × family's rays to run (all of them by
    /// default): a shard's report keeps its [`Report::samples`], which
    /// [`Report::merge`] joins into the unsharded report.
    pub shard: Shard,
}

impl Default for Config {
    fn default() -> Self {
        Self {
            rays: 400,
            seed: 1,
            families: Family::ALL
                .into_iter()
                .chain(Family::TRIANGLE)
                .chain(Family::POINT)
                .chain(Family::CSG)
                .collect(),
            kinds: Kind::QUADRICS
                .into_iter()
                .chain([Kind::Mesh, Kind::Surfels, Kind::Csg])
                .collect(),
            methods: Method::ALL.to_vec(),
            reference_cost: true,
            shard: Shard::ALL,
        }
    }
}

/// Median, 99th percentile and maximum of a metric over the cases where it
/// is defined.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Summary {
    /// How many values.
    pub count: usize,
    /// The median.
    pub median: f64,
    /// The 99th percentile (nearest rank).
    pub p99: f64,
    /// The largest.
    pub max: f64,
}

impl Summary {
    pub(crate) fn of(mut v: Vec<f64>) -> Summary {
        v.retain(|x| x.is_finite());
        if v.is_empty() {
            return Summary::default();
        }
        v.sort_by(f64::total_cmp);
        let at = |q: f64| v[((q * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1];
        Summary {
            count: v.len(),
            median: at(0.5),
            p99: at(0.99),
            max: v[v.len() - 1],
        }
    }
}

/// The figures of one shape × family × method.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Stats {
    /// Cases run.
    pub cases: usize,
    /// Cases the reference could not decide (left out of everything else).
    pub undecided: usize,
    /// Classification agrees.
    pub agree: usize,
    /// The `f32` path hit, the exact answer misses.
    pub false_hits: usize,
    /// The `f32` path missed, the exact answer hits.
    pub false_misses: usize,
    /// Both hit, different roots.
    pub wrong_root: usize,
    /// The `f32` path took a root the exact answer clips.
    pub wrong_clip: usize,
    /// Cases where one path hits and the other misses, whatever the reason
    /// (what two trace outputs show directly).
    pub hit_miss: usize,
    /// t error in ulps.
    pub t_ulps: Summary,
    /// t relative error.
    pub t_rel: Summary,
    /// Hit point distance from the surface over the shape's size.
    pub p_dist: Summary,
    /// Hit point error, the largest over the coordinates, in `f32` ulps of
    /// the correctly rounded exact coordinate.
    pub p_ulps: Summary,
    /// Normal angle error, radians.
    pub n_angle: Summary,
    /// Nanoseconds per `intersect` call, this run.
    pub ns_per_ray: f64,
}

impl Stats {
    /// Every classification disagreement.
    #[must_use]
    pub fn disagreements(&self) -> usize {
        self.false_hits + self.false_misses + self.wrong_root + self.wrong_clip
    }
}

/// One row of the report.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// The family.
    pub family: Family,
    /// The shape, or `None` for the family pooled over its shapes.
    pub kind: Option<Kind>,
    /// The method.
    pub method: Method,
    /// The figures.
    pub stats: Stats,
}

/// The reference's cost per ray at a fixed precision.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReferenceCost {
    /// Bits.
    pub bits: u32,
    /// Nanoseconds per ray (one attempt at this precision, decided or not).
    pub ns_per_ray: f64,
    /// The share of rays decided at this precision alone.
    pub decided: f64,
    /// `ns_per_ray` over the f32 q-form's, same rays, same run.
    pub ratio_to_qform: f64,
}

/// The raw measures of one shape × family × method, each case's (`None`:
/// the reference left it undecided), and the time per ray: what the
/// statistics of a [`Row`] are computed from, and what a shard keeps.
#[derive(Clone, Debug, PartialEq)]
pub struct Samples {
    /// The family.
    pub family: Family,
    /// The shape.
    pub kind: Kind,
    /// The method.
    pub method: Method,
    /// The index of the first case among the family's cases for the shape.
    pub first: usize,
    /// One per case, in case order.
    pub measures: Vec<Option<Measure>>,
    /// Nanoseconds per `intersect` call, in the run that measured these.
    pub ns_per_ray: f64,
}

/// The whole report.
#[derive(Clone, Debug, Default)]
pub struct Report {
    /// The configuration it ran.
    pub rays: usize,
    /// The seed.
    pub seed: u64,
    /// One row per shape × family × method, and pooled rows per family × method.
    pub rows: Vec<Row>,
    /// The reference's cost.
    pub reference_cost: Vec<ReferenceCost>,
    /// The measures the rows are computed from, in the order they ran.
    pub samples: Vec<Samples>,
    /// The shard this report is, if it is one.
    pub shard: Option<Shard>,
    /// Per family and shape, how far the `certified` method's levels had
    /// to go.
    pub escalations: Vec<Escalation>,
}

/// How far the `certified` method's levels went on one family's cases on
/// one shape.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Escalation {
    /// The family.
    pub family: Family,
    /// The shape.
    pub kind: Kind,
    /// The cases.
    pub rays: usize,
    /// How many a quadric's static level left to its `f64` balls, which
    /// decided them ([`CertifiedLevel::Ball`]).
    pub balls: usize,
    /// How many went to the exact reference.
    pub reference: usize,
}

/// Times `f` over the cases: the best of three runs of at least ~2 ms each
/// (the best, because preemption only ever adds time).
fn time_per_ray(cases: &[Case], f: impl Fn(&Case) -> bool) -> f64 {
    (0..3)
        .map(|_| time_once(cases, &f))
        .fold(f64::INFINITY, f64::min)
}

fn time_once(cases: &[Case], f: &impl Fn(&Case) -> bool) -> f64 {
    if cases.is_empty() {
        return 0.0;
    }
    let mut reps = 0usize;
    let start = Instant::now();
    let mut sink = 0usize;
    while reps == 0 || start.elapsed().as_secs_f64() < 0.002 {
        for c in cases {
            sink += f(std::hint::black_box(c)) as usize;
        }
        reps += 1;
    }
    std::hint::black_box(sink);
    start.elapsed().as_secs_f64() * 1e9 / (reps * cases.len()) as f64
}

/// The reference's answer for a case: a quadric's, or a mesh's nearest
/// exact hit (`None` inside: an exact miss).
enum Exact {
    Quadric(Answer),
    Mesh(Option<super::ExactHit>),
}

fn references(cases: &[Case]) -> Vec<Option<Exact>> {
    let f = |c: &Case| match crate::exact::judge(c.shape.as_ref()).ok()? {
        Judge::Mesh(data) => crate::exact::mesh_reference(&data, &c.ray)
            .ok()
            .map(Exact::Mesh),
        Judge::Quadric(_) => reference(c.shape.as_ref(), &c.ray).ok().map(Exact::Quadric),
        Judge::ExactMesh(e) => crate::exact::mesh_reference_exact(&e.data, Some(&e.world), &c.ray)
            .ok()
            .map(Exact::Mesh),
        Judge::Surfels(_) | Judge::Csg(_) => {
            crate::exact::shape_reference(c.shape.as_ref(), &c.ray)
                .ok()
                .map(Exact::Mesh)
        }
        Judge::Shapes(_) => None,
    };
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        cases.par_iter().map(f).collect()
    }
    #[cfg(not(feature = "parallel"))]
    {
        cases.iter().map(f).collect()
    }
}

fn accumulate(ms: &[Option<Measure>], ns: f64) -> Stats {
    let mut s = Stats {
        cases: ms.len(),
        ns_per_ray: ns,
        ..Stats::default()
    };
    let (mut tu, mut tr, mut pd, mut pu, mut na) = (vec![], vec![], vec![], vec![], vec![]);
    for m in ms {
        let Some(m) = m else {
            s.undecided += 1;
            continue;
        };
        s.hit_miss += (m.f32_hit != m.exact_hit) as usize;
        match m.verdict {
            Verdict::Agree => s.agree += 1,
            Verdict::HitVsMiss { f32_hit: true } => s.false_hits += 1,
            Verdict::HitVsMiss { f32_hit: false } => s.false_misses += 1,
            Verdict::WrongRoot => s.wrong_root += 1,
            Verdict::WrongClip => s.wrong_clip += 1,
        }
        tu.extend(m.t_ulps);
        tr.extend(m.t_rel);
        pd.extend(m.p_dist);
        pu.extend(m.p_ulps);
        na.extend(m.n_angle);
    }
    s.t_ulps = Summary::of(tu);
    s.t_rel = Summary::of(tr);
    s.p_dist = Summary::of(pd);
    s.p_ulps = Summary::of(pu);
    s.n_angle = Summary::of(na);
    s
}

/// Runs the report; `progress(done, total)` is called after each shape × family.
pub fn run(config: &Config, progress: &(dyn Fn(usize, usize) + Sync)) -> Report {
    let mut report = Report {
        rays: config.rays,
        seed: config.seed,
        shard: (!config.shard.is_all()).then_some(config.shard),
        ..Report::default()
    };
    let total = config
        .families
        .iter()
        .map(|f| config.kinds.iter().filter(|k| f.applies_to(**k)).count())
        .sum();
    let mut done = 0;
    for &family in &config.families {
        for &kind in config.kinds.iter().filter(|k| family.applies_to(**k)) {
            let all = generate(family, kind, config.rays, config.seed);
            let range = config.shard.range(all.len());
            let first = range.start;
            let cases = &all[range];
            // Each variant's shape alone in a scene, traced as `ulpray trace`
            // traces it (BVH and all), so that the figures can be reproduced there.
            let scenes: Vec<Scene> = variants(family, kind, config.seed)
                .into_iter()
                .map(|v| Scene::of_shape(v.shape))
                .collect();
            let trace =
                |c: &Case, m: Method| scenes[c.variant].intersect(&c.ray, m).map(|(_, h)| h);
            let exact = references(cases);
            for &method in &config.methods {
                if !kind.methods().contains(&method) {
                    continue;
                }
                // the rays on which the certified method asked the reference
                let mut escalated = 0;
                let hits: Vec<Option<Hit>> = cases
                    .iter()
                    .map(|c| {
                        let before = crate::shapes::certified_escalations();
                        let h = trace(c, method);
                        escalated += usize::from(crate::shapes::certified_escalations() != before);
                        h
                    })
                    .collect();
                let measures: Vec<Option<Measure>> = cases
                    .iter()
                    .zip(&hits)
                    .zip(&exact)
                    .map(|((c, h), e)| {
                        e.as_ref().map(|e| match e {
                            Exact::Quadric(a) => measure(c.shape.as_ref(), &c.ray, h.as_ref(), a),
                            Exact::Mesh(m) => super::metrics::measure_mesh(
                                c.shape.as_ref(),
                                h.as_ref(),
                                m.as_ref(),
                            ),
                        })
                    })
                    .collect();
                let ns_per_ray = if cases.is_empty() {
                    0.0
                } else {
                    time_per_ray(cases, |c| trace(c, method).is_some())
                };
                if method == Method::Certified {
                    let balls = cases
                        .iter()
                        .filter(|c| {
                            certified_level(c.shape.as_ref(), &c.ray) == CertifiedLevel::Ball
                        })
                        .count();
                    report.escalations.push(Escalation {
                        family,
                        kind,
                        rays: cases.len(),
                        balls,
                        reference: escalated,
                    });
                }
                report.samples.push(Samples {
                    family,
                    kind,
                    method,
                    first,
                    measures,
                    ns_per_ray,
                });
            }
            done += 1;
            progress(done, total);
        }
    }
    report.rows = rows_of(&report.samples);
    if config.reference_cost && config.shard.k == 0 {
        report.reference_cost = reference_cost(config);
    }
    report
}

/// Whether the certified method decides `ray` on `shape` without the
/// reference (see [`crate::shapes::Quadric::certified_level`]; `true` for
/// a shape that is not a quadric).
#[must_use]
pub fn certified_decides(shape: &dyn crate::Shape, ray: &crate::Ray) -> bool {
    certified_level(shape, ray) != CertifiedLevel::Reference
}

/// The level of the certified method that decides `ray` on `shape`
/// ([`crate::shapes::Quadric::certified_level`]; [`CertifiedLevel::Static`]
/// for a shape that is not a quadric).
#[must_use]
pub fn certified_level(shape: &dyn crate::Shape, ray: &crate::Ray) -> CertifiedLevel {
    use crate::ShapeKind;
    match shape.kind() {
        ShapeKind::Quadric(q) => q.ops().certified_level(ray),
        ShapeKind::Refined(_)
        | ShapeKind::Surfels(_)
        | ShapeKind::Csg(_)
        | ShapeKind::Instance(_) => CertifiedLevel::Static,
    }
}

/// The rows from the samples, in their order: per family, a row per shape
/// and method, then the family's methods pooled over its shapes (`ns/ray`
/// the mean over every case).
fn rows_of(samples: &[Samples]) -> Vec<Row> {
    let mut rows = Vec::new();
    let mut families: Vec<Family> = Vec::new();
    for s in samples {
        if !families.contains(&s.family) {
            families.push(s.family);
        }
    }
    for family in families {
        let of: Vec<&Samples> = samples.iter().filter(|s| s.family == family).collect();
        let mut methods: Vec<Method> = Vec::new();
        for s in &of {
            rows.push(Row {
                family,
                kind: Some(s.kind),
                method: s.method,
                stats: accumulate(&s.measures, s.ns_per_ray),
            });
            if !methods.contains(&s.method) {
                methods.push(s.method);
            }
        }
        // pooled rows in the order of Method::ALL, as the methods were run
        methods.sort_by_key(|m| Method::ALL.iter().position(|x| x == m));
        for method in methods {
            let parts: Vec<&&Samples> = of.iter().filter(|s| s.method == method).collect();
            let n: usize = parts.iter().map(|s| s.measures.len()).sum();
            if n == 0 {
                continue;
            }
            let ns = parts
                .iter()
                .map(|s| s.ns_per_ray * s.measures.len() as f64)
                .sum::<f64>()
                / n as f64;
            let ms: Vec<Option<Measure>> = parts
                .iter()
                .flat_map(|s| s.measures.iter().copied())
                .collect();
            rows.push(Row {
                family,
                kind: None,
                method,
                stats: accumulate(&ms, ns),
            });
        }
    }
    rows
}

/// The figures of `method` on `family`, pooled over `kinds` (no timing of
/// the reference): what the property tests assert bounds on.
#[must_use]
pub fn pooled_stats(
    family: Family,
    kinds: &[Kind],
    method: Method,
    rays: usize,
    seed: u64,
) -> Stats {
    let config = Config {
        rays,
        seed,
        families: vec![family],
        kinds: kinds.to_vec(),
        methods: vec![method],
        reference_cost: false,
        shard: Shard::ALL,
    };
    run(&config, &|_, _| {})
        .rows
        .into_iter()
        .find(|r| r.kind.is_none())
        .map(|r| r.stats)
        .unwrap_or_default()
}

/// The reference at 64, 128 and 256 bits on the random family, against the
/// `f32` q-form on the same rays.
fn reference_cost(config: &Config) -> Vec<ReferenceCost> {
    let mut cases = Vec::new();
    for &k in &config.kinds {
        cases.extend(generate(
            Family::Random,
            k,
            (config.rays / 4).max(20),
            config.seed,
        ));
    }
    let queries: Vec<_> = cases
        .iter()
        .filter_map(|c| query(c.shape.as_ref(), &c.ray))
        .collect();
    let qform = time_per_ray(&cases, |c| {
        c.shape.intersect(&c.ray, Method::QForm).is_some()
    });
    [64u32, 128, 256]
        .into_iter()
        .map(|bits| {
            let p = Precision {
                start: bits,
                cap: bits,
            };
            let start = Instant::now();
            let decided = queries
                .iter()
                .filter(|q| intersect_with(q, p).is_ok())
                .count();
            let ns = start.elapsed().as_secs_f64() * 1e9 / queries.len().max(1) as f64;
            ReferenceCost {
                bits,
                ns_per_ray: ns,
                decided: decided as f64 / queries.len().max(1) as f64,
                ratio_to_qform: ns / qform.max(1e-9),
            }
        })
        .collect()
}

fn verdict_code(v: Verdict) -> &'static str {
    match v {
        Verdict::Agree => "agree",
        Verdict::HitVsMiss { f32_hit: true } => "fh",
        Verdict::HitVsMiss { f32_hit: false } => "fm",
        Verdict::WrongRoot => "root",
        Verdict::WrongClip => "clip",
    }
}

fn verdict_of(code: &str) -> Option<Verdict> {
    Some(match code {
        "agree" => Verdict::Agree,
        "fh" => Verdict::HitVsMiss { f32_hit: true },
        "fm" => Verdict::HitVsMiss { f32_hit: false },
        "root" => Verdict::WrongRoot,
        "clip" => Verdict::WrongClip,
        _ => return None,
    })
}

impl Report {
    /// The samples (and the reference's cost, if timed) as text: what
    /// `report --shard K/N --samples FILE` writes and [`Report::merge`]
    /// reads. Every number is written in the shortest form that reads back
    /// to the same `f64`, so a merge computes the same statistics.
    #[must_use]
    pub fn samples_text(&self) -> String {
        let opt = |x: Option<f64>| x.map_or(String::new(), |x| x.to_string());
        let shard = self.shard.unwrap_or(Shard::ALL);
        let mut t = format!(
            "# ulpray report samples\nreport,{},{},{shard}\n",
            self.rays, self.seed
        );
        for c in &self.reference_cost {
            let _ = writeln!(
                t,
                "refcost,{},{},{},{}",
                c.bits, c.ns_per_ray, c.decided, c.ratio_to_qform
            );
        }
        for e in &self.escalations {
            let _ = writeln!(
                t,
                "esc,{},{},{},{},{}",
                e.family.name(),
                e.kind.name(),
                e.reference,
                e.rays,
                e.balls
            );
        }
        for s in &self.samples {
            let _ = writeln!(
                t,
                "set,{},{},{},{},{},{}",
                s.family.name(),
                s.kind.name(),
                s.method.name(),
                s.first,
                s.measures.len(),
                s.ns_per_ray
            );
            for m in &s.measures {
                match m {
                    None => t.push_str("u\n"),
                    Some(m) => {
                        let _ = writeln!(
                            t,
                            "m,{},{},{},{},{},{},{},{}",
                            verdict_code(m.verdict),
                            u8::from(m.f32_hit),
                            u8::from(m.exact_hit),
                            opt(m.t_ulps),
                            opt(m.t_rel),
                            opt(m.p_dist),
                            opt(m.n_angle),
                            opt(m.p_ulps)
                        );
                    }
                }
            }
        }
        t
    }

    /// Reads [`Report::samples_text`] back (the rows computed again from
    /// the samples); an error names the line.
    pub fn from_samples_text(text: &str) -> Result<Report, String> {
        let mut r = Report::default();
        let mut header = false;
        for (i, line) in text.lines().enumerate() {
            let bad = |what: &str| format!("line {}: {what}: '{line}'", i + 1);
            if line.starts_with('#') || line.is_empty() {
                continue;
            }
            let f: Vec<&str> = line.split(',').collect();
            let num = |k: usize| -> Result<f64, String> {
                f.get(k)
                    .and_then(|x| x.parse().ok())
                    .ok_or_else(|| bad("not a number"))
            };
            let family_kind = || -> Result<(Family, Kind), String> {
                let family = f
                    .get(1)
                    .and_then(|x| Family::from_name(x))
                    .ok_or_else(|| bad("unknown family"))?;
                let kind = f
                    .get(2)
                    .and_then(|x| Kind::from_name(x))
                    .ok_or_else(|| bad("unknown shape"))?;
                Ok((family, kind))
            };
            let opt = |k: usize| -> Result<Option<f64>, String> {
                match f.get(k) {
                    Some(&"") => Ok(None),
                    Some(x) => x.parse().map(Some).map_err(|_| bad("not a number")),
                    None => Err(bad("too few fields")),
                }
            };
            match f[0] {
                "report" => {
                    r.rays = num(1)? as usize;
                    r.seed = f
                        .get(2)
                        .and_then(|x| x.parse().ok())
                        .ok_or_else(|| bad("no seed"))?;
                    let shard: Shard = f
                        .get(3)
                        .and_then(|x| x.parse().ok())
                        .ok_or_else(|| bad("no shard"))?;
                    r.shard = (!shard.is_all()).then_some(shard);
                    header = true;
                }
                "refcost" => r.reference_cost.push(ReferenceCost {
                    bits: num(1)? as u32,
                    ns_per_ray: num(2)?,
                    decided: num(3)?,
                    ratio_to_qform: num(4)?,
                }),
                "esc" => {
                    let (family, kind) = family_kind()?;
                    r.escalations.push(Escalation {
                        family,
                        kind,
                        reference: num(3)? as usize,
                        rays: num(4)? as usize,
                        // absent from files written before the static level
                        balls: if f.len() > 5 { num(5)? as usize } else { 0 },
                    });
                }
                "set" => {
                    let (family, kind) = family_kind()?;
                    let method = f
                        .get(3)
                        .and_then(|x| x.parse().ok())
                        .ok_or_else(|| bad("unknown method"))?;
                    r.samples.push(Samples {
                        family,
                        kind,
                        method,
                        first: num(4)? as usize,
                        measures: Vec::with_capacity(num(5)? as usize),
                        ns_per_ray: num(6)?,
                    });
                }
                "u" | "m" => {
                    let s = r
                        .samples
                        .last_mut()
                        .ok_or_else(|| bad("a measure before its set"))?;
                    s.measures.push(if f[0] == "u" {
                        None
                    } else {
                        let b = |k: usize| f.get(k) == Some(&"1");
                        Some(Measure {
                            verdict: f
                                .get(1)
                                .and_then(|x| verdict_of(x))
                                .ok_or_else(|| bad("unknown verdict"))?,
                            f32_hit: b(2),
                            exact_hit: b(3),
                            t_ulps: opt(4)?,
                            t_rel: opt(5)?,
                            p_dist: opt(6)?,
                            n_angle: opt(7)?,
                            // samples written before the column have 8 fields
                            p_ulps: if f.len() > 8 { opt(8)? } else { None },
                        })
                    });
                }
                _ => return Err(bad("not a samples line")),
            }
        }
        if !header {
            return Err("not a samples file of `ulpray report` (no report line)".into());
        }
        r.rows = rows_of(&r.samples);
        Ok(r)
    }

    /// Joins the reports of the shards of one run (each `(name, report)`)
    /// into the unsharded report: the same rows, every statistic computed
    /// from the same measures; `ns/ray` is each shard's own timing, averaged
    /// over the cases, and the reference's cost is shard 0's. Errors: shards
    /// of different runs or splits, a shard missing or given twice, sets
    /// that do not line up.
    pub fn merge(parts: &[(String, Report)]) -> Result<Report, String> {
        let Some((_, first)) = parts.first() else {
            return Err("no shards to merge".into());
        };
        let Some(s0) = first.shard else {
            return Err(format!("{}: not the samples of a shard", parts[0].0));
        };
        let mut by_k: Vec<Option<&Report>> = vec![None; s0.n as usize];
        for (name, r) in parts {
            let Some(s) = r.shard else {
                return Err(format!("{name}: not the samples of a shard"));
            };
            if s.n != s0.n || (r.rays, r.seed) != (first.rays, first.seed) {
                return Err(format!(
                    "{name}: shard {s} of a run of {} rays, seed {}, where the first is of {} shards of {} rays, seed {}",
                    r.rays, r.seed, s0.n, first.rays, first.seed
                ));
            }
            if by_k[s.k as usize].replace(r).is_some() {
                return Err(format!("{name}: shard {s} given twice"));
            }
        }
        let missing: Vec<String> = (0..s0.n)
            .filter(|k| by_k[*k as usize].is_none())
            .map(|k| format!("{k}/{}", s0.n))
            .collect();
        if !missing.is_empty() {
            return Err(format!("missing shards: {}", missing.join(", ")));
        }
        let shards: Vec<&Report> = by_k.into_iter().flatten().collect();
        let mut out = Report {
            rays: first.rays,
            seed: first.seed,
            ..Report::default()
        };
        out.reference_cost = shards[0].reference_cost.clone();
        let key = |s: &Samples| (s.family, s.kind, s.method);
        for (i, set) in shards[0].samples.iter().enumerate() {
            let mut merged = Samples {
                measures: Vec::new(),
                ns_per_ray: 0.0,
                first: 0,
                ..set.clone()
            };
            let mut ns = 0.0;
            for (k, sh) in shards.iter().enumerate() {
                let s = sh
                    .samples
                    .get(i)
                    .filter(|s| key(s) == key(set))
                    .ok_or_else(|| {
                        format!("shard {k}/{}: its sets do not line up with shard 0's", s0.n)
                    })?;
                if s.first != merged.measures.len() {
                    return Err(format!(
                        "shard {k}/{}: {} {} {} starts at case {}, after {} cases",
                        s0.n,
                        set.family.name(),
                        set.kind.name(),
                        set.method.name(),
                        s.first,
                        merged.measures.len()
                    ));
                }
                ns += s.ns_per_ray * s.measures.len() as f64;
                merged.measures.extend(s.measures.iter().copied());
            }
            merged.ns_per_ray = ns / merged.measures.len().max(1) as f64;
            out.samples.push(merged);
        }
        // escalations: summed over the shards, per family and shape
        for sh in &shards {
            for e in &sh.escalations {
                match out
                    .escalations
                    .iter_mut()
                    .find(|x| x.family == e.family && x.kind == e.kind)
                {
                    Some(x) => {
                        x.rays += e.rays;
                        x.balls += e.balls;
                        x.reference += e.reference;
                    }
                    None => out.escalations.push(*e),
                }
            }
        }
        out.rows = rows_of(&out.samples);
        Ok(out)
    }
}

fn sci(x: f64) -> String {
    if x == 0.0 {
        "0".into()
    } else if (1e-2..1e4).contains(&x.abs()) {
        format!("{x:.3}")
    } else {
        format!("{x:.2e}")
    }
}

impl Report {
    /// The rows of one family pooled over shapes.
    pub fn pooled(&self, family: Family) -> impl Iterator<Item = &Row> {
        self.rows
            .iter()
            .filter(move |r| r.family == family && r.kind.is_none())
    }

    /// How often the `certified` method's fast path left a ray to the
    /// reference, per family (its shapes pooled), as a markdown section;
    /// empty when `certified` was not run.
    #[must_use]
    pub fn escalation_markdown(&self) -> String {
        if self.escalations.is_empty() {
            return String::new();
        }
        let mut s = String::from(
            "\n## How often `certified` asks the reference\n\nPer family (its shapes pooled), how far the `certified` method's levels went. On a quadric, the static level (`f64` values with a-priori bounds, [`numeric::mag`](../../src/numeric/mag.rs)) decides most rays; the share it left to the `f64` balls, which decided them, is the *balls* column. On a mesh there is one `f64` level. The rays no bound could decide (any decision of a quadric's balls; on a mesh, any triangle test, or the order of two triangles at the same rounded `t`) went to the exact reference. Every decided ray has `t` correctly rounded (a quadric's point within its certified box, or correctly rounded where its bounds allow; a triangle's correctly rounded).\n\n| family | rays | to the balls | share | to the reference | share |\n| --- | ---: | ---: | ---: | ---: | ---: |\n",
        );
        let mut families: Vec<Family> = Vec::new();
        for e in &self.escalations {
            if !families.contains(&e.family) {
                families.push(e.family);
            }
        }
        for f in families {
            let (b, e, n) = self
                .escalations
                .iter()
                .filter(|x| x.family == f)
                .fold((0, 0, 0), |(b, e, n), x| {
                    (b + x.balls, e + x.reference, n + x.rays)
                });
            let share = |k: usize| 100.0 * k as f64 / n.max(1) as f64;
            let _ = writeln!(
                s,
                "| {} | {n} | {b} | {:.1}% | {e} | {:.1}% |",
                f.name(),
                share(b),
                share(e)
            );
        }
        s
    }

    /// The reference's cost as a markdown table.
    #[must_use]
    pub fn reference_cost_markdown(&self) -> String {
        let mut s = String::from("| bits | ns per ray | decided at this precision | × f32 q-form |\n| ---: | ---: | ---: | ---: |\n");
        for c in &self.reference_cost {
            let _ = writeln!(
                s,
                "| {} | {:.0} | {:.1}% | {:.0} |",
                c.bits,
                c.ns_per_ray,
                100.0 * c.decided,
                c.ratio_to_qform
            );
        }
        s
    }

    /// The full report as markdown.
    #[must_use]
    pub fn markdown(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "# Error against time\n");
        let _ = writeln!(
            s,
            "Generated by `ulpray report --rays {} --seed {}`: {} rays per shape and family, every \
             answer compared with the reference (MPFR and exact rationals). Errors are over the rays \
             where both paths hit the same root; `t ulps` is `|t − t_exact|` in f32 ulps at `t_exact`, \
             `p dist` the hit point's distance from the exact surface over the shape's half-diagonal, \
             `p ulps` its largest coordinate error in `f32` ulps of the correctly rounded exact point, \
             `n angle` radians. Disagreements: false hits / false misses / wrong root / wrong clip. \
             `ns/ray` is one `intersect` call, measured in the same run.\n",
            self.rays, self.seed, self.rays
        );
        let mut families: Vec<Family> = self.rows.iter().map(|r| r.family).collect();
        families.dedup();
        s.push_str(&self.choice_markdown(&families));
        let _ = writeln!(s, "## Reference cost\n");
        s.push_str(&self.reference_cost_markdown());
        s.push_str(&self.escalation_markdown());
        for f in families {
            let _ = writeln!(s, "\n## {}\n", f.name());
            let _ = writeln!(
                s,
                "![{0}: t error and disagreements against ns per ray, all shapes and per shape]({0}.svg)\n",
                f.name()
            );
            let _ = writeln!(
                s,
                "| shape | method | t ulps median | p99 | max | p dist p99 | max | p ulps p99 | max | n angle max | disagree (fh/fm/root/clip) | undecided | ns/ray |\n| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | --- | ---: | ---: |"
            );
            for r in self.rows.iter().filter(|r| r.family == f) {
                let st = &r.stats;
                let _ = writeln!(
                    s,
                    "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {}/{}/{}/{} | {} | {:.0} |",
                    r.kind.map_or("**all**", |k| k.name()),
                    r.method,
                    sci(st.t_ulps.median),
                    sci(st.t_ulps.p99),
                    sci(st.t_ulps.max),
                    sci(st.p_dist.p99),
                    sci(st.p_dist.max),
                    sci(st.p_ulps.p99),
                    sci(st.p_ulps.max),
                    sci(st.n_angle.max),
                    st.false_hits,
                    st.false_misses,
                    st.wrong_root,
                    st.wrong_clip,
                    st.undecided,
                    st.ns_per_ray
                );
            }
        }
        s
    }

    /// For `family`, pooled over its shapes: the cheapest method with no
    /// disagreement with the exact answer (fewest ns/ray, this run), and the
    /// most accurate one (fewest disagreements, then the smallest p99 and
    /// max of the `t` error in ulps).
    #[must_use]
    pub fn choice(&self, family: Family) -> (Option<&Row>, Option<&Row>) {
        let pooled: Vec<&Row> = self.pooled(family).collect();
        let cheapest = pooled
            .iter()
            .filter(|r| r.stats.disagreements() == 0 && r.stats.undecided < r.stats.cases)
            .min_by(|a, b| a.stats.ns_per_ray.total_cmp(&b.stats.ns_per_ray))
            .copied();
        let key = |r: &Row| {
            (
                r.stats.disagreements(),
                r.stats.t_ulps.p99,
                r.stats.t_ulps.max,
            )
        };
        let accurate = pooled
            .iter()
            .min_by(|a, b| {
                let (ka, kb) = (key(a), key(b));
                ka.0.cmp(&kb.0)
                    .then(ka.1.total_cmp(&kb.1))
                    .then(ka.2.total_cmp(&kb.2))
            })
            .copied();
        (cheapest, accurate)
    }

    /// The table a user reads to choose a method: per family, the cheapest
    /// method with no disagreement and the most accurate one, with their
    /// figures ([`Report::choice`]).
    #[must_use]
    pub fn choice_markdown(&self, families: &[Family]) -> String {
        let mut s = String::from(
            "## Which method to use\n\nPer family, all shapes pooled: the cheapest method with no disagreement with the exact answer (its ns/ray from this run, so it can change with the machine's load between methods within a few percent of each other), and the most accurate method (fewest disagreements, then the smallest t error).\n\n| family | cheapest with 0 disagreements | t ulps p99 | ns/ray | most accurate | disagreements | t ulps p99 | ns/ray |\n| --- | --- | ---: | ---: | --- | ---: | ---: | ---: |\n",
        );
        for &f in families {
            let (cheap, best) = self.choice(f);
            let left = cheap.map_or("none | | ".to_string(), |r| {
                format!(
                    "{} | {} | {:.0}",
                    r.method,
                    sci(r.stats.t_ulps.p99),
                    r.stats.ns_per_ray
                )
            });
            let right = best.map_or("none | | | ".to_string(), |r| {
                format!(
                    "{} | {} | {} | {:.0}",
                    r.method,
                    r.stats.disagreements(),
                    sci(r.stats.t_ulps.p99),
                    r.stats.ns_per_ray
                )
            });
            let _ = writeln!(s, "| {} | {left} | {right} |", f.name());
        }
        s.push('\n');
        s
    }

    /// A short table: one line per method, pooled over the given shapes, for
    /// each family run.
    #[must_use]
    pub fn short_table(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "{:<14} {:<18} {:>10} {:>10} {:>10} {:>10} {:>9} {:>8}",
            "family",
            "method",
            "t ulps p99",
            "t ulps max",
            "p dist max",
            "p ulps max",
            "disagree",
            "ns/ray"
        );
        for r in self.rows.iter().filter(|r| r.kind.is_none()) {
            let st = &r.stats;
            let _ = writeln!(
                s,
                "{:<14} {:<18} {:>10} {:>10} {:>10} {:>10} {:>9} {:>8.0}",
                r.family.name(),
                r.method.name(),
                sci(st.t_ulps.p99),
                sci(st.t_ulps.max),
                sci(st.p_dist.max),
                sci(st.p_ulps.max),
                st.disagreements(),
                st.ns_per_ray
            );
        }
        s
    }
}

#[cfg(test)]
mod choice_tests {
    use super::*;

    fn row(method: Method, disagree: usize, p99: f64, ns: f64) -> Row {
        Row {
            family: Family::Random,
            kind: None,
            method,
            stats: Stats {
                cases: 10,
                false_hits: disagree,
                t_ulps: Summary {
                    count: 10,
                    median: p99 / 2.0,
                    p99,
                    max: p99,
                },
                ns_per_ray: ns,
                ..Stats::default()
            },
        }
    }

    /// The cheapest method among those with no disagreement, and the most
    /// accurate by disagreements first and then the t error.
    #[test]
    fn the_choice_is_the_cheapest_clean_and_the_most_accurate() {
        let report = Report {
            rows: vec![
                row(Method::Textbook, 1, 0.4, 50.0),
                row(Method::QForm, 0, 30.0, 90.0),
                row(Method::F64QForm, 0, 0.5, 95.0),
                row(Method::Interval, 0, 0.5, 300.0),
            ],
            ..Report::default()
        };
        let (cheap, best) = report.choice(Family::Random);
        assert_eq!(cheap.map(|r| r.method), Some(Method::QForm));
        assert_eq!(best.map(|r| r.method), Some(Method::F64QForm));
        let md = report.choice_markdown(&[Family::Random]);
        assert!(
            md.contains("| random | qform | 30.000 | 90 | f64-qform | 0 | 0.500 | 95 |"),
            "{md}"
        );
    }
}
