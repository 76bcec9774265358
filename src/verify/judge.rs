//! `ulpray judge`: another program's answers to a rays file, judged by the
//! exact answer.
//!
//! The answers are a CSV in `ulpray trace`'s output contract
//! ([`crate::trace::OUT_HEADER`]: `ray,hit,t,px,py,pz,nx,ny,nz,u,v,shape,prim`),
//! one row per ray in the rays file's order. `ray` and `hit` are needed;
//! every other column may be left out of the header, or left empty in a
//! row, and is then not judged for that ray. What is judged, each against
//! the reference's exact answer on the scene ([`super::scene_reference`]):
//!
//! - `hit`: a false hit or a false miss;
//! - `shape`: the shape id of the hit (`trace` numbers them as the scene
//!   file gives them, from 1);
//! - `prim`: the triangle of a mesh; where the ray crosses an edge or a
//!   vertex that two triangles share, either is right (the answered
//!   triangle is asked of the reference alone: an exact hit at the same
//!   exact `t` is right), in an instance too; and so is another shape hit
//!   at the same exact `t` (two meshes that share an edge);
//! - `t`: further than `--ulps` `f32` ulps from the exact `t`;
//! - `px,py,pz`: a coordinate further from the correctly rounded exact
//!   point's than `--ulps` `f32` ulps of that point's largest coordinate;
//! - `nx,ny,nz`: the normal's angle to the exact normal, either way round
//!   (renderers orient normals by their own rules), beyond `--angle`; where
//!   no triangle is given, the normal of any triangle the ray crosses at
//!   the exact `t` is right.
//!
//! A value that is not finite (a NaN `t`, a zero or NaN normal) is wrong.
//! `u` and `v` are read as numbers but not judged: each renderer has its
//! own parametrisation. A point or a normal is its three columns together.

use std::path::Path;

use glam::Vec3;

use crate::exact::ExactHit;
use crate::geometry::Ray;
use crate::interaction::Hit;
use crate::scene::Scene;
use crate::shape::Shape;

use super::{scene_reference, ulp_f32};

/// One program's answer to one ray; `None` fields were not given.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Answer {
    /// Whether it hit.
    pub hit: bool,
    /// `t`.
    pub t: Option<f32>,
    /// The point.
    pub p: Option<Vec3>,
    /// The normal.
    pub n: Option<Vec3>,
    /// The shape id.
    pub shape: Option<u32>,
    /// The triangle.
    pub prim: Option<u32>,
}

impl Answer {
    /// A hit of this crate's (`None`: a miss) as an answer: every column.
    #[must_use]
    pub fn of(hit: Option<&Hit>) -> Answer {
        hit.map_or_else(Answer::default, |h| Answer {
            hit: true,
            t: Some(h.t),
            p: Some(h.dg.p),
            n: Some(h.dg.n),
            shape: Some(h.dg.shape.0),
            prim: Some(h.dg.prim),
        })
    }

    /// This answer with only `columns` (of `t`, `p`, `n`, `shape`,
    /// `prim`, as [`Answers::columns`] names them) kept: to judge a method
    /// on what another program's answers give.
    #[must_use]
    pub fn only(self, columns: &[&str]) -> Answer {
        let keep = |c: &str| columns.contains(&c);
        Answer {
            hit: self.hit,
            t: self.t.filter(|_| keep("t")),
            p: self.p.filter(|_| keep("p")),
            n: self.n.filter(|_| keep("n")),
            shape: self.shape.filter(|_| keep("shape")),
            prim: self.prim.filter(|_| keep("prim")),
        }
    }
}

/// The kinds of disagreement, in the order the table counts them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Wrong {
    /// A hit where the exact answer misses.
    FalseHit = 0,
    /// A miss where the exact answer hits.
    FalseMiss = 1,
    /// Another shape.
    Shape = 2,
    /// Another triangle, not one at the same exact `t`.
    Prim = 3,
    /// `t` beyond the ulps.
    T = 4,
    /// The point beyond the ulps.
    P = 5,
    /// The normal beyond the angle.
    N = 6,
}

impl Wrong {
    /// Every kind, in the table's order.
    pub const ALL: [Wrong; 7] = [
        Wrong::FalseHit,
        Wrong::FalseMiss,
        Wrong::Shape,
        Wrong::Prim,
        Wrong::T,
        Wrong::P,
        Wrong::N,
    ];

    /// The table's name of the kind.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Wrong::FalseHit => "false hit",
            Wrong::FalseMiss => "false miss",
            Wrong::Shape => "shape",
            Wrong::Prim => "triangle",
            Wrong::T => "t",
            Wrong::P => "point",
            Wrong::N => "normal",
        }
    }
}

/// The limits an answer is judged by.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// `t` and the point's coordinates, in `f32` ulps of the exact value.
    pub ulps: f64,
    /// The normal's angle, radians.
    pub angle: f64,
}

/// The answers file read: each ray's answer, and which columns it has.
#[derive(Clone, Debug, PartialEq)]
pub struct Answers {
    /// One answer a ray, in order.
    pub rows: Vec<Answer>,
    /// Each row's 1-based line in the file.
    pub lines: Vec<usize>,
    /// The file's name, for errors.
    pub name: String,
    /// The header's columns that are judged (of `t`, `p`, `n`, `shape`,
    /// `prim`).
    pub columns: Vec<&'static str>,
    /// The program's own time for every ray of the file, in seconds, from
    /// a comment line `# seconds: X` (see [`read_answers`]).
    pub seconds: Option<f64>,
}

/// Reads an answers file (see the module): `name` names it in errors.
///
/// Lines starting with `#` are comments, but for one: `# seconds: X`, the
/// time the program took to answer every ray of the file (its own
/// measurement, without loading the scene), which the case-folder table
/// gives as nanoseconds a ray beside the errors.
///
/// # Errors
/// A header without `ray` and `hit`, an unknown column, a row whose `ray`
/// is not its position, a field that is not a number, a `# seconds:` that
/// is not a finite number of seconds or is given twice: each at
/// `name:line`.
pub fn read_answers(text: &str, name: &str) -> Result<Answers, String> {
    let known = crate::trace::OUT_HEADER.split(',').collect::<Vec<_>>();
    let mut seconds = None;
    for (k, l) in text.lines().enumerate() {
        let Some(x) = l
            .strip_prefix('#')
            .map(str::trim)
            .and_then(|c| c.strip_prefix("seconds:"))
        else {
            continue;
        };
        let x = x.trim();
        if seconds.is_some() {
            return Err(format!("{name}:{}: '# seconds:' given twice", k + 1));
        }
        match x.parse::<f64>() {
            Ok(v) if v.is_finite() && v >= 0.0 => seconds = Some(v),
            _ => {
                return Err(format!(
                    "{name}:{}: '# seconds: {x}': the program's time for the file's rays is a number of seconds, 0 or more",
                    k + 1
                ))
            }
        }
    }
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.starts_with('#'));
    let (hl, header) = lines
        .next()
        .ok_or_else(|| format!("{name}: no header (it needs at least ray,hit)"))?;
    let cols: Vec<&str> = header.split(',').map(str::trim).collect();
    for (k, c) in cols.iter().enumerate() {
        if !known.contains(c) {
            return Err(format!(
                "{name}:{}: unknown column '{c}' (the columns are {})",
                hl + 1,
                crate::trace::OUT_HEADER
            ));
        }
        if cols[..k].contains(c) {
            return Err(format!("{name}:{}: column '{c}' given twice", hl + 1));
        }
    }
    for group in [["px", "py", "pz"], ["nx", "ny", "nz"]] {
        let given: Vec<&str> = group.iter().copied().filter(|c| cols.contains(c)).collect();
        if !given.is_empty() && given.len() < 3 {
            return Err(format!(
                "{name}:{}: the header gives {} of {}: a {} is its three columns",
                hl + 1,
                given.join(" and "),
                group.join(","),
                if group[0] == "px" { "point" } else { "normal" }
            ));
        }
    }
    let at = |c: &str| cols.iter().position(|x| *x == c);
    let (Some(ray_col), Some(hit_col)) = (at("ray"), at("hit")) else {
        return Err(format!("{name}:{}: the header needs ray and hit", hl + 1));
    };
    let has = |c: &str| at(c).is_some();
    let mut columns = Vec::new();
    for (c, judged) in [
        ("t", has("t")),
        ("p", has("px") && has("py") && has("pz")),
        ("n", has("nx") && has("ny") && has("nz")),
        ("shape", has("shape")),
        ("prim", has("prim")),
    ] {
        if judged {
            columns.push(c);
        }
    }
    let mut rows = Vec::new();
    let mut numbers = Vec::new();
    for (k, line) in lines {
        let f: Vec<&str> = line.split(',').map(str::trim).collect();
        let err = |msg: String| format!("{name}:{}: {msg}", k + 1);
        if f.len() != cols.len() {
            return Err(err(format!(
                "{} fields where the header has {}",
                f.len(),
                cols.len()
            )));
        }
        if f[ray_col].parse::<usize>().ok() != Some(rows.len()) {
            return Err(err(format!(
                "ray '{}' where the row of ray {} was expected (one row a ray, in order)",
                f[ray_col],
                rows.len()
            )));
        }
        let num = |c: &str| -> Result<Option<f32>, String> {
            match at(c).map(|i| f[i]) {
                None | Some("") => Ok(None),
                Some(x) => x
                    .parse::<f32>()
                    .map(Some)
                    .map_err(|_| err(format!("{c} '{x}' is not a number"))),
            }
        };
        let whole = |c: &str| -> Result<Option<u32>, String> {
            match at(c).map(|i| f[i]) {
                None | Some("") => Ok(None),
                Some(x) => x
                    .parse::<u32>()
                    .map(Some)
                    .map_err(|_| err(format!("{c} '{x}' is not a whole number"))),
            }
        };
        let vec = |a: &str, b: &str, c: &str| -> Result<Option<Vec3>, String> {
            match (num(a)?, num(b)?, num(c)?) {
                (Some(x), Some(y), Some(z)) => Ok(Some(Vec3::new(x, y, z))),
                (None, None, None) => Ok(None),
                _ => Err(err(format!(
                    "{a},{b},{c} are given in part: all three or none"
                ))),
            }
        };
        let hit = match f[hit_col] {
            "1" => true,
            "0" => false,
            h => return Err(err(format!("hit '{h}' is not 0 or 1"))),
        };
        if !hit {
            if let Some(c) =
                (0..cols.len()).find(|&i| i != ray_col && i != hit_col && !f[i].is_empty())
            {
                return Err(err(format!(
                    "a miss with a value in {} (every field after hit is empty on a miss)",
                    cols[c]
                )));
            }
        }
        let a = Answer {
            hit,
            t: num("t")?,
            p: vec("px", "py", "pz")?,
            n: vec("nx", "ny", "nz")?,
            shape: whole("shape")?,
            prim: whole("prim")?,
        };
        // read, to refuse what is not a number, though not judged
        num("u")?;
        num("v")?;
        rows.push(a);
        numbers.push(k + 1);
    }
    Ok(Answers {
        rows,
        lines: numbers,
        name: name.to_string(),
        columns,
        seconds,
    })
}

/// The verdicts over a rays file.
#[derive(Clone, Debug, PartialEq)]
pub struct JudgeRun {
    /// How many rays.
    pub rays: usize,
    /// The rays the reference could not decide (not judged).
    pub undecided: usize,
    /// The exact answer's hits.
    pub exact_hits: usize,
    /// Per kind ([`Wrong`] as the index): how many rays.
    pub counts: [usize; 7],
    /// The indices of the rays with any disagreement, in order.
    pub wrong: Vec<usize>,
    /// `t` errors in ulps of the exact `t`, over the rays where both hit
    /// the same shape and a finite `t` was given.
    pub t_ulps: Vec<f64>,
    /// The columns judged.
    pub columns: Vec<&'static str>,
    /// Of those, the columns judged on only some of the rays (runs pooled
    /// from answers that gave different columns).
    pub partial: Vec<&'static str>,
    /// The limits.
    pub limits: Limits,
    /// The program's own time for these rays, in seconds, where it gave it.
    pub seconds: Option<f64>,
}

impl JudgeRun {
    /// Adds `other`'s rays to these (a family's variants, or a folder's
    /// cases, pooled): counts add up, `t` errors join, a time is kept only
    /// where both gave one; a column judged by either is judged, and
    /// partial where the other did not judge it.
    pub fn absorb(&mut self, other: &JudgeRun) {
        for &c in self.columns.iter().chain(&other.columns) {
            let both = self.columns.contains(&c) && other.columns.contains(&c);
            if (!both || other.partial.contains(&c)) && !self.partial.contains(&c) {
                self.partial.push(c);
            }
        }
        for &c in &other.columns {
            if !self.columns.contains(&c) {
                self.columns.push(c);
            }
        }
        let offset = self.rays;
        self.rays += other.rays;
        self.undecided += other.undecided;
        self.exact_hits += other.exact_hits;
        for (a, b) in self.counts.iter_mut().zip(other.counts) {
            *a += b;
        }
        self.wrong.extend(other.wrong.iter().map(|k| k + offset));
        self.t_ulps.extend_from_slice(&other.t_ulps);
        self.seconds = self.seconds.zip(other.seconds).map(|(a, b)| a + b);
    }

    /// `t`'s error in ulps at quantile `q` (0 the least, 1 the most) over
    /// the hits where it was judged; `None` without any.
    #[must_use]
    pub fn t_quantile(&self, q: f64) -> Option<f64> {
        let mut v = self.t_ulps.clone();
        v.sort_by(f64::total_cmp);
        let k = ((v.len().checked_sub(1)?) as f64 * q).round() as usize;
        v.get(k).copied()
    }

    /// The rays with any disagreement.
    #[must_use]
    pub fn wrong_rays(&self) -> usize {
        self.wrong.len()
    }

    /// The table `ulpray judge` prints.
    #[must_use]
    pub fn table(&self) -> String {
        let mut s = format!(
            "{} rays, {} exact hits, {} undecided by the reference (not judged); judged: hit{}; t and the point within {} ulps, the normal within {:e} rad\n",
            self.rays,
            self.exact_hits,
            self.undecided,
            self.columns.iter().map(|c| format!(", {c}")).collect::<String>(),
            self.limits.ulps,
            self.limits.angle,
        );
        s += "| disagreement | rays |\n| --- | ---: |\n";
        for w in Wrong::ALL {
            s += &format!("| {} | {} |\n", w.name(), self.counts[w as usize]);
        }
        s += &format!("| any | {} |\n", self.wrong.len());
        if let (Some(m), Some(p), Some(x)) = (
            self.t_quantile(0.5),
            self.t_quantile(0.99),
            self.t_quantile(1.0),
        ) {
            s += &format!(
                "t error over {} hits: median {m:.3} ulps, p99 {p:.3}, max {x:.3}\n",
                self.t_ulps.len(),
            );
        }
        if let Some(sec) = self.seconds.filter(|_| self.rays > 0) {
            s += &format!(
                "the program's own time: {:.0} ns a ray\n",
                sec * 1e9 / self.rays as f64
            );
        }
        s
    }
}

/// The angle between two directions, either way round; a right angle for
/// a direction that is zero or not finite (it is no direction).
fn line_angle(a: Vec3, b: Vec3) -> f64 {
    let (a, b) = (a.as_dvec3(), b.as_dvec3());
    let c = a.dot(b).abs() / (a.length() * b.length());
    if c.is_finite() {
        c.min(1.0).acos()
    } else {
        std::f64::consts::FRAC_PI_2
    }
}

/// The exact hits at exactly `t64` on `shape`: of triangle `prim` where
/// given (numbered as the shape numbers them, an instance's children one
/// after the other), else of every triangle the ray may meet; a shape that
/// is not a mesh answers its own hit alone.
fn hits_at(shape: &dyn Shape, prim: Option<u32>, ray: &Ray, t64: f64) -> Vec<ExactHit> {
    use crate::exact::Judge;
    let at_t = |h: Option<ExactHit>| h.filter(|h| h.t64 == t64);
    let mesh = |data: &std::sync::Arc<crate::shapes::MeshData>,
                exact: Option<&crate::exact::ExactVertices>| {
        let ks: Vec<usize> = match prim {
            Some(p) => (0..data.tris.len())
                .filter(|&k| data.file_index[k] == p)
                .collect(),
            // the reference's own tree, with its filter's margin
            None => {
                let rel = crate::shapes::mesh::reference::filter_margin(exact.is_some());
                crate::exact::mesh_triangles_on(data, rel, ray)
            }
        };
        // one triangle at a time: each crossing at t, not only the nearest
        ks.into_iter()
            .filter_map(|k| at_t(crate::exact::mesh_reference_among(data, exact, ray, [k]).ok()?))
            .collect::<Vec<_>>()
    };
    match crate::exact::judge(shape) {
        Ok(Judge::Mesh(d)) => mesh(&d, None),
        Ok(Judge::ExactMesh(e)) => mesh(&e.data, Some(&e.world)),
        Ok(Judge::Shapes(children)) => {
            let mut out = Vec::new();
            for (k, (c, first)) in children.iter().enumerate() {
                let end = children.get(k + 1).map_or(u32::MAX, |n| n.1);
                let inside = prim.map(|p| (p >= *first && p < end).then(|| p - first));
                if inside == Some(None) {
                    continue;
                }
                for mut h in hits_at(c.as_ref(), inside.flatten(), ray, t64) {
                    h.hit.dg.prim += first;
                    out.push(h);
                }
            }
            out
        }
        Ok(Judge::Quadric(_) | Judge::Surfels(_) | Judge::Csg(_)) | Err(_) => {
            if prim.is_some_and(|p| p != 0) {
                return Vec::new();
            }
            at_t(crate::exact::shape_reference(shape, ray).ok().flatten())
                .into_iter()
                .collect()
        }
    }
}

/// A hit `a` on `shape` judged by the exact hit `e` (`exact_shape`: whether
/// `shape` is the one `e` is on, rather than another the ray crosses at the
/// same exact `t`): its triangle, `t`, point and normal, each wrong one
/// pushed onto `wrong`; `t`'s error in ulps where `t` is given.
fn judge_on(
    shape: &dyn Shape,
    ray: &Ray,
    a: &Answer,
    e: &ExactHit,
    exact_shape: bool,
    limits: Limits,
    wrong: &mut Vec<Wrong>,
) -> Option<f64> {
    let same = exact_shape && a.prim.is_none_or(|p| p == e.hit.dg.prim);
    let h = if same {
        e.hit
    } else {
        let c = hits_at(shape, a.prim, ray, e.t64);
        if a.prim.is_some() && c.is_empty() {
            wrong.push(Wrong::Prim);
        }
        c.first().map_or(e.hit, |c| c.hit)
    };
    let t_ulps = a.t.map(|t| (f64::from(t) - e.t64).abs() / ulp_f32(e.t64));
    if t_ulps.is_some_and(|u| !(u <= limits.ulps)) {
        wrong.push(Wrong::T);
    }
    if let Some(p) = a.p {
        // in ulps of the exact point's largest coordinate: a coordinate
        // that is exactly 0 has no ulp of its own
        let scale = ulp_f32(f64::from(h.dg.p.abs().max_element()));
        let off = (0..3).any(|c| {
            let x = f64::from(h.dg.p[c]);
            !((f64::from(p[c]) - x).abs() <= limits.ulps * scale)
        });
        if off {
            wrong.push(Wrong::P);
        }
    }
    if let Some(n) = a.n {
        // any triangle crossed at t, where none was named
        let near = |c: &Hit| line_angle(n, c.dg.n) <= limits.angle;
        let right = near(&h)
            || (a.prim.is_none()
                && hits_at(shape, None, ray, e.t64)
                    .iter()
                    .any(|c| near(&c.hit)));
        if !right {
            wrong.push(Wrong::N);
        }
    }
    t_ulps
}

/// A false hit or a false miss pushed onto `wrong` (`answered`: the
/// answer hits; `exact`: the exact answer does), where they differ.
fn false_hit_or_miss(answered: bool, exact: bool, wrong: &mut Vec<Wrong>) {
    match (answered, exact) {
        (true, false) => wrong.push(Wrong::FalseHit),
        (false, true) => wrong.push(Wrong::FalseMiss),
        _ => {}
    }
}

/// One answer's verdict on one shape.
#[derive(Clone, Debug)]
pub struct Verdict {
    /// What is wrong with it; empty where it is right.
    pub wrong: Vec<Wrong>,
    /// `t`'s error in `f32` ulps of the exact `t`, where both hit and `t`
    /// was given.
    pub t_ulps: Option<f64>,
    /// The exact answer (`None`: a miss).
    pub exact: Option<ExactHit>,
}

/// `answer` to `ray` on `shape` alone (its `shape` field is not looked
/// at), judged by the exact answer as [`judge`] judges a scene's: for
/// another crate's tests, with ulpray as a dev-dependency.
///
/// ```
/// # fn main() -> Result<(), String> {
/// use ulpray::shapes::QuadricRef;
/// use ulpray::verify::catalog::{generate, Family, Kind};
/// use ulpray::verify::judge::{verdict, Answer, Limits, Wrong};
/// use ulpray::{Ray, Shape, ShapeKind};
///
/// // A renderer's ray–sphere test: the textbook quadratic, in f32.
/// fn naive(ray: &Ray, r: f32) -> Option<f32> {
///     let a = ray.d.dot(ray.d);
///     let b = 2.0 * ray.o.dot(ray.d);
///     let c = ray.o.dot(ray.o) - r * r;
///     let disc = b * b - 4.0 * a * c;
///     if disc < 0.0 {
///         return None;
///     }
///     let roots = [(-b - disc.sqrt()) / (2.0 * a), (-b + disc.sqrt()) / (2.0 * a)];
///     roots.into_iter().find(|&t| t > 0.0 && t <= ray.tmax)
/// }
///
/// let limits = Limits { ulps: 4.0, angle: 1e-3 };
/// let (mut judged, mut t_wrong) = (0, 0);
/// // the catalog's rays from far away, at full spheres about the origin
/// for case in generate(Family::FarOrigin, Kind::Sphere, 100, 1) {
///     let ShapeKind::Quadric(QuadricRef::Sphere(s)) = case.shape.kind() else {
///         unreachable!("far_origin on Kind::Sphere gives spheres")
///     };
///     let answer = match naive(&case.ray, s.surface().radius) {
///         Some(t) => Answer { hit: true, t: Some(t), ..Answer::default() },
///         None => Answer::default(),
///     };
///     let v = verdict(case.shape.as_ref(), &case.ray, &answer, limits)?;
///     judged += 1;
///     t_wrong += usize::from(v.wrong.contains(&Wrong::T));
/// }
/// // far from the origin the textbook formula loses t to cancellation
/// assert_eq!(judged, 100);
/// assert!(t_wrong > 10, "{t_wrong} of 100");
/// # Ok(())
/// # }
/// ```
///
/// # Errors
/// The reference's, where it cannot decide, or a shape that fails to
/// refine.
pub fn verdict(
    shape: &dyn Shape,
    ray: &Ray,
    answer: &Answer,
    limits: Limits,
) -> Result<Verdict, String> {
    let exact = crate::exact::shape_reference(shape, ray).map_err(|e| e.to_string())?;
    let mut wrong = Vec::new();
    let t_ulps = match &exact {
        Some(e) if answer.hit => judge_on(shape, ray, answer, e, true, limits, &mut wrong),
        e => {
            false_hit_or_miss(answer.hit, e.is_some(), &mut wrong);
            None
        }
    };
    Ok(Verdict {
        wrong,
        t_ulps,
        exact,
    })
}

/// One answer `a` to `ray` on `scene`, judged by the scene's exact answer
/// `exact` (the primitive's index and its exact hit, as
/// [`scene_reference`] gives it): what is wrong with it, and `t`'s error
/// in ulps where both hit the same shape and `t` was given. The one
/// classification of the crate: `judge` and `diff` both count by it.
#[must_use]
pub fn judge_ray(
    scene: &Scene,
    ray: &Ray,
    exact: Option<&(usize, ExactHit)>,
    a: &Answer,
    limits: Limits,
) -> (Vec<Wrong>, Option<f64>) {
    let mut wrong: Vec<Wrong> = Vec::new();
    let t_ulps = match exact {
        Some((i, e)) if a.hit => {
            // the shape and the triangles the answer may be on: the
            // exact one, or another crossed at the same exact t
            let mut on = *i;
            let mut other_shape = false;
            if let Some(s) = a.shape.filter(|&s| s != e.hit.dg.shape.0) {
                match scene.primitives.iter().position(|p| p.shape.id().0 == s) {
                    Some(j)
                        if !hits_at(scene.primitives[j].shape.as_ref(), None, ray, e.t64)
                            .is_empty() =>
                    {
                        on = j;
                    }
                    _ => other_shape = true,
                }
            }
            if other_shape {
                wrong.push(Wrong::Shape);
                None
            } else {
                let shape = scene.primitives[on].shape.as_ref();
                judge_on(shape, ray, a, e, on == *i, limits, &mut wrong)
            }
        }
        e => {
            false_hit_or_miss(a.hit, e.is_some(), &mut wrong);
            None
        }
    };
    (wrong, t_ulps)
}

/// Judges `answers` (one a ray of `rays`) by the exact answer on `scene`.
///
/// # Errors
/// Answers for another number of rays, or for a shape id the scene does
/// not have.
pub fn judge(
    scene: &Scene,
    rays: &[Ray],
    answers: &Answers,
    limits: Limits,
) -> Result<JudgeRun, String> {
    if answers.rows.len() != rays.len() {
        return Err(format!(
            "{}: {} answers for {} rays: one row a ray",
            answers.name,
            answers.rows.len(),
            rays.len()
        ));
    }
    let ids: Vec<u32> = scene.primitives.iter().map(|p| p.shape.id().0).collect();
    if let Some((k, s)) = answers
        .rows
        .iter()
        .enumerate()
        .find_map(|(k, a)| a.shape.filter(|s| !ids.contains(s)).map(|s| (k, s)))
    {
        return Err(format!(
            "{}:{}: the answer to ray {k} names shape {s}, which the scene does not have",
            answers.name,
            answers.lines.get(k).copied().unwrap_or(0)
        ));
    }
    let mut run = JudgeRun {
        rays: rays.len(),
        undecided: 0,
        exact_hits: 0,
        counts: [0; 7],
        wrong: Vec::new(),
        t_ulps: Vec::new(),
        columns: answers.columns.clone(),
        partial: Vec::new(),
        limits,
        seconds: answers.seconds,
    };
    for (k, (ray, a)) in rays.iter().zip(&answers.rows).enumerate() {
        let Ok(exact) = scene_reference(scene, ray) else {
            run.undecided += 1;
            continue;
        };
        let (wrong, t_ulps) = judge_ray(scene, ray, exact.as_ref(), a, limits);
        // a t that is not finite is counted wrong, not pooled
        run.t_ulps.extend(t_ulps.filter(|u| u.is_finite()));
        run.exact_hits += usize::from(exact.is_some());
        for w in &wrong {
            run.counts[*w as usize] += 1;
        }
        if !wrong.is_empty() {
            run.wrong.push(k);
        }
    }
    Ok(run)
}

/// [`read_answers`] of the file at `path`.
///
/// # Errors
/// The file's, or its contents', error.
pub fn read_answers_file(path: &Path) -> Result<Answers, String> {
    let text = crate::input::read_text(path).map_err(|e| format!("{}: {e}", path.display()))?;
    read_answers(&text, &path.display().to_string())
}
