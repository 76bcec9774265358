//! Loop subdivision run exactly, in rationals.
//!
//! Every mask of Loop's scheme with Warren's β is rational — even vertices
//! `(1 − nβ) v + β Σ` with `β = 3/16` at valence 3 and `3/(8n)` otherwise,
//! `¾ ⅛ ⅛` on the boundary; odd vertices `⅜ ⅜ ⅛ ⅛` and `½ ½`; the limit
//! `(1 − nγ) v + γ Σ` with `γ = 1/(n + 3/(8β))`, and `⅔ ⅙ ⅙` (or pbrt-v3's
//! `⅗ ⅕ ⅕`) on the boundary — so from the exact values of the `f32` control
//! points every vertex of every level is an exact rational.
//!
//! Written independently of the `f32` path: adjacency from an edge map
//! (which faces an undirected edge has, and each face's opposite vertex),
//! valence as the number of distinct neighbours, no ring order (positions do
//! not need one). The faces of a level are numbered as the `f32` path numbers
//! them (face `f` splits into `4f + 0..3`: the corners' triangles in corner
//! order, then the middle one), which is how the two are compared.

use std::collections::BTreeMap;

use rug::Rational;

use crate::interval::Iv;
use crate::transform::Affine;
use crate::ReferenceError;

/// A triangle control mesh as the `f32` path stores it.
#[derive(Clone, Debug, PartialEq)]
pub struct LoopQuery {
    /// Triangles, vertex indices.
    pub faces: Vec<[u32; 3]>,
    /// Object-space control points.
    pub p: Vec<[f32; 3]>,
    /// Levels of subdivision.
    pub levels: u32,
    /// pbrt-v3's boundary limit `⅗ ⅕ ⅕` instead of the B-spline's `⅔ ⅙ ⅙`.
    pub pbrt_boundary: bool,
    /// Object to world, column-major.
    pub object_to_world: [f32; 16],
}

/// The exact refined mesh: world-space limit positions and the faces.
#[derive(Clone, Debug, PartialEq)]
pub struct LoopMesh {
    /// Each vertex's limit position, exactly `M·p`.
    pub world: Vec<[Rational; 3]>,
    /// The faces of the last level.
    pub faces: Vec<[u32; 3]>,
}

type P = [Rational; 3];

/// One exact level: its control points (object space) and its faces.
pub type ExactLevel = (Vec<[Rational; 3]>, Vec<[u32; 3]>);

fn add(a: &mut P, b: &P, w: &Rational) {
    for k in 0..3 {
        a[k] += Rational::from(&b[k] * w);
    }
}

fn zero() -> P {
    std::array::from_fn(|_| Rational::new())
}

/// The numbers a subdivision runs in: exact rationals where every mask is
/// rational, MPFR intervals (which contain the exact value) where a mask
/// has a cosine in it.
pub trait Num: Clone {
    /// The rational `q`.
    fn of(q: &Rational) -> Self;
    /// `self + o`.
    fn plus(&self, o: &Self) -> Self;
    /// `self − o`.
    fn minus(&self, o: &Self) -> Self;
    /// `self · o`.
    fn times(&self, o: &Self) -> Self;
    /// `self / o`.
    fn over(&self, o: &Self) -> Self;
}

impl Num for Rational {
    fn of(q: &Rational) -> Self {
        q.clone()
    }
    fn plus(&self, o: &Self) -> Self {
        Rational::from(self + o)
    }
    fn minus(&self, o: &Self) -> Self {
        Rational::from(self - o)
    }
    fn times(&self, o: &Self) -> Self {
        Rational::from(self * o)
    }
    fn over(&self, o: &Self) -> Self {
        Rational::from(self / o)
    }
}

/// The precision of the interval subdivision: 256 bits keep every interval
/// far narrower than an `f32` ulp after any level this project runs.
pub const IV_PREC: u32 = 256;

impl Num for Iv {
    fn of(q: &Rational) -> Self {
        Iv::rational(q, IV_PREC)
    }
    fn plus(&self, o: &Self) -> Self {
        self.add(o)
    }
    fn minus(&self, o: &Self) -> Self {
        self.sub(o)
    }
    fn times(&self, o: &Self) -> Self {
        self.mul(o)
    }
    fn over(&self, o: &Self) -> Self {
        self.div(o)
    }
}

/// A point in `N`.
type PN<N> = [N; 3];

/// One level in `N`: control points and faces.
type LevelN<N> = (Vec<PN<N>>, Vec<[u32; 3]>);

fn n_of<N: Num>(n: i64, d: i64) -> N {
    N::of(&r(n, d))
}

fn n_zero<N: Num>() -> PN<N> {
    std::array::from_fn(|_| n_of(0, 1))
}

fn n_add<N: Num>(a: &mut PN<N>, b: &PN<N>, w: &N) {
    for k in 0..3 {
        a[k] = a[k].plus(&b[k].times(w));
    }
}

thread_local! {
    static COSINES: std::cell::Cell<u64> = const { std::cell::Cell::new(0) };
}

/// How many cosines [`cos_turn`] has enclosed on this thread: the work of
/// the interval subdivision's weights, for the tests.
#[must_use]
pub fn cosines_enclosed() -> u64 {
    COSINES.with(std::cell::Cell::get)
}

/// `cos(2π j/k)` enclosed: exact where it is rational (at multiples of a
/// quarter turn), else from MPFR's cosine rounded down and up at the ends of
/// the enclosure of the angle, reduced to `(0, π)`, where cosine decreases.
pub fn cos_turn(j: i64, k: i64) -> Iv {
    COSINES.with(|c| c.set(c.get() + 1));
    let (j, k) = (j.rem_euclid(k), k);
    // the angle 2πm/k with m in 0..=k/2 (cos(2π − x) = cos x)
    let m = j.min(k - j);
    let q = Rational::from((m, k));
    if m == 0 {
        return Iv::rational(&r(1, 1), IV_PREC);
    }
    if q == r(1, 2) {
        return Iv::rational(&r(-1, 1), IV_PREC);
    }
    if q == r(1, 4) {
        return Iv::rational(&r(0, 1), IV_PREC);
    }
    let two_pi_q =
        Iv::pi(IV_PREC + 16).mul(&Iv::rational(&Rational::from(&q * 2u32), IV_PREC + 16));
    // decreasing on (0, π): the low end of the cosine from the high angle
    // the ends kept outward as they are narrowed to the working precision
    let mut lo = rug::Float::with_val_round(IV_PREC, &two_pi_q.hi, rug::float::Round::Up).0;
    let mut hi = rug::Float::with_val_round(IV_PREC, &two_pi_q.lo, rug::float::Round::Down).0;
    lo.cos_round(rug::float::Round::Down);
    hi.cos_round(rug::float::Round::Up);
    Iv { lo, hi }
}

/// Per vertex: its neighbours, and (for a boundary vertex) the two it shares
/// boundary edges with.
struct Adjacency {
    neighbours: Vec<Vec<u32>>,
    boundary: Vec<Vec<u32>>,
    /// undirected edge → the opposite vertex of each face on it
    edges: BTreeMap<(u32, u32), Vec<u32>>,
}

fn adjacency(faces: &[[u32; 3]], n: usize) -> Result<Adjacency, ReferenceError> {
    let mut edges: BTreeMap<(u32, u32), Vec<u32>> = BTreeMap::new();
    for t in faces {
        for k in 0..3 {
            let (a, b, c) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
            edges.entry((a.min(b), a.max(b))).or_default().push(c);
        }
    }
    let mut neighbours = vec![Vec::new(); n];
    let mut boundary = vec![Vec::new(); n];
    for (&(a, b), opp) in &edges {
        if opp.len() > 2 {
            return Err(ReferenceError::Degenerate(format!(
                "edge ({a}, {b}) has {} faces",
                opp.len()
            )));
        }
        neighbours[a as usize].push(b);
        neighbours[b as usize].push(a);
        if opp.len() == 1 {
            boundary[a as usize].push(b);
            boundary[b as usize].push(a);
        }
    }
    if let Some(v) = boundary.iter().position(|b| !b.is_empty() && b.len() != 2) {
        return Err(ReferenceError::Degenerate(format!(
            "vertex {v} has {} boundary edges",
            boundary[v].len()
        )));
    }
    Ok(Adjacency {
        neighbours,
        boundary,
        edges,
    })
}

/// The exact values of `f32` points.
fn exact_points(p: &[[f32; 3]]) -> Result<Vec<P>, ReferenceError> {
    p.iter()
        .map(|v| Ok([crate::q(v[0])?, crate::q(v[1])?, crate::q(v[2])?]))
        .collect()
}

fn r(n: i64, d: i64) -> Rational {
    Rational::from((n, d))
}

/// Warren's β at valence `n`.
fn beta(n: usize) -> Rational {
    if n == 3 {
        r(3, 16)
    } else {
        r(3, 8 * n as i64)
    }
}

/// One exact step (Warren's β, rationals); faces numbered as the `f32`
/// path numbers them.
fn step(p: &[P], faces: &[[u32; 3]]) -> Result<ExactLevel, ReferenceError> {
    step_with(p, faces, &beta)
}

/// One step with the even-vertex weight `beta(n)` at valence `n`.
fn step_with<N: Num>(
    p: &[PN<N>],
    faces: &[[u32; 3]],
    beta: &dyn Fn(usize) -> N,
) -> Result<LevelN<N>, ReferenceError> {
    let adj = adjacency(faces, p.len())?;
    let mut out: Vec<PN<N>> = Vec::with_capacity(p.len() + adj.edges.len());
    for (i, v) in p.iter().enumerate() {
        let mut q = n_zero();
        if !adj.boundary[i].is_empty() {
            n_add(&mut q, v, &n_of(3, 4));
            for &b in &adj.boundary[i] {
                n_add(&mut q, &p[b as usize], &n_of(1, 8));
            }
        } else if adj.neighbours[i].is_empty() {
            q = v.clone();
        } else {
            let n = adj.neighbours[i].len();
            let b = beta(n);
            let centre = n_of::<N>(1, 1).minus(&b.times(&n_of(n as i64, 1)));
            n_add(&mut q, v, &centre);
            for &j in &adj.neighbours[i] {
                n_add(&mut q, &p[j as usize], &b);
            }
        }
        out.push(q);
    }
    let mut index = BTreeMap::new();
    for (&(a, b), opp) in &adj.edges {
        let mut q = n_zero();
        if opp.len() == 1 {
            n_add(&mut q, &p[a as usize], &n_of(1, 2));
            n_add(&mut q, &p[b as usize], &n_of(1, 2));
        } else {
            n_add(&mut q, &p[a as usize], &n_of(3, 8));
            n_add(&mut q, &p[b as usize], &n_of(3, 8));
            n_add(&mut q, &p[opp[0] as usize], &n_of(1, 8));
            n_add(&mut q, &p[opp[1] as usize], &n_of(1, 8));
        }
        index.insert((a, b), out.len() as u32);
        out.push(q);
    }
    Ok((out, split_faces(faces, &index)))
}

/// Each face split in four, numbered as the `f32` path numbers them (the
/// corners' triangles in corner order, then the middle one).
fn split_faces(faces: &[[u32; 3]], index: &BTreeMap<(u32, u32), u32>) -> Vec<[u32; 3]> {
    let e = |a: u32, b: u32| index[&(a.min(b), a.max(b))];
    let mut next = Vec::with_capacity(4 * faces.len());
    for t in faces {
        let (e01, e12, e20) = (e(t[0], t[1]), e(t[1], t[2]), e(t[2], t[0]));
        next.push([t[0], e01, e20]);
        next.push([t[1], e12, e01]);
        next.push([t[2], e20, e12]);
        next.push([e01, e12, e20]);
    }
    next
}

/// Loop's original β, `(5/8 − (3/8 + ¼ cos 2π/n)²)/n`, enclosed.
fn loop_beta(n: usize) -> Iv {
    let c = cos_turn(1, n as i64);
    let a = n_of::<Iv>(3, 8).plus(&c.times(&n_of(1, 4)));
    n_of::<Iv>(5, 8)
        .minus(&a.times(&a))
        .over(&n_of(n as i64, 1))
}

/// The control points of every level of `q` with Loop's original β, in
/// MPFR intervals (its β has a cosine), object space.
pub fn loop_levels_original(q: &LoopQuery) -> Result<Vec<IvLevel>, ReferenceError> {
    run_levels(q, |p, f| step_with(p, f, &loop_beta))
}

/// One level in intervals: control points and faces.
pub type IvLevel = (Vec<[Iv; 3]>, Vec<[u32; 3]>);

/// The exact control points of every level up to `q.levels` (before the
/// limit step), object space, with each level's faces.
pub fn loop_levels(q: &LoopQuery) -> Result<Vec<ExactLevel>, ReferenceError> {
    run_levels(q, step)
}

/// Levels 0 to `q.levels` of the control mesh of `q`, one `step` each.
/// Errors: a face out of range, and whatever `step` refuses.
fn run_levels<N: Num>(
    q: &LoopQuery,
    step: impl Fn(&[PN<N>], &[[u32; 3]]) -> Result<LevelN<N>, ReferenceError>,
) -> Result<Vec<LevelN<N>>, ReferenceError> {
    let p: Vec<PN<N>> = exact_points(&q.p)?
        .iter()
        .map(|v| std::array::from_fn(|k| N::of(&v[k])))
        .collect();
    if let Some(t) = q
        .faces
        .iter()
        .find(|t| t.iter().any(|&i| i as usize >= p.len()))
    {
        return Err(ReferenceError::Degenerate(format!(
            "face {t:?} is out of range"
        )));
    }
    let mut out = vec![(p, q.faces.clone())];
    for _ in 0..q.levels {
        let (p, faces) = out.last().ok_or(ReferenceError::NonFinite)?;
        let next = step(p, faces)?;
        out.push(next);
    }
    Ok(out)
}

/// The exact limit surface's vertices at level `q.levels`, in world space.
pub fn loop_limit(q: &LoopQuery) -> Result<LoopMesh, ReferenceError> {
    let levels = loop_levels(q)?;
    let (p, faces) = levels.into_iter().last().ok_or(ReferenceError::NonFinite)?;
    let m = Affine::from_cols(&q.object_to_world)?;
    let limit = limit_with(&p, &faces, q.pbrt_boundary, &beta)?;
    let world = limit.iter().map(|l| m.to_world_point(l)).collect();
    Ok(LoopMesh { world, faces })
}

/// The limit positions of a level's points `p` (object space), for the
/// even-vertex weight `beta(n)`: `(1 − nγ) v + γ Σ` with `γ = 1/(n +
/// 3/(8β))`, and the boundary's `⅔ ⅙ ⅙` (or pbrt-v3's `⅗ ⅕ ⅕`).
fn limit_with<N: Num>(
    p: &[PN<N>],
    faces: &[[u32; 3]],
    pbrt_boundary: bool,
    beta: &dyn Fn(usize) -> N,
) -> Result<Vec<PN<N>>, ReferenceError> {
    let adj = adjacency(faces, p.len())?;
    let (wv, wn) = if pbrt_boundary {
        (n_of::<N>(3, 5), n_of::<N>(1, 5))
    } else {
        (n_of::<N>(2, 3), n_of::<N>(1, 6))
    };
    let mut out = Vec::with_capacity(p.len());
    for (i, v) in p.iter().enumerate() {
        let mut l = n_zero();
        if !adj.boundary[i].is_empty() {
            n_add(&mut l, v, &wv);
            for &b in &adj.boundary[i] {
                n_add(&mut l, &p[b as usize], &wn);
            }
        } else if adj.neighbours[i].is_empty() {
            l = v.clone();
        } else {
            let n = adj.neighbours[i].len();
            let nn = n_of::<N>(n as i64, 1);
            let g = n_of::<N>(1, 1)
                .over(&nn.plus(&n_of::<N>(3, 1).over(&n_of::<N>(8, 1).times(&beta(n)))));
            n_add(&mut l, v, &n_of::<N>(1, 1).minus(&g.times(&nn)));
            for &j in &adj.neighbours[i] {
                n_add(&mut l, &p[j as usize], &g);
            }
        }
        out.push(l);
    }
    Ok(out)
}

/// Loop's original β's limit surface at level `q.levels`, in MPFR intervals,
/// object space, with its faces.
pub fn loop_limit_original(q: &LoopQuery) -> Result<IvLevel, ReferenceError> {
    let (p, faces) = loop_levels_original(q)?
        .into_iter()
        .last()
        .ok_or(ReferenceError::NonFinite)?;
    let limit = limit_with(&p, &faces, q.pbrt_boundary, &loop_beta)?;
    Ok((limit, faces))
}

/// A polygon control mesh for Catmull–Clark, as the `f32` path stores it.
#[derive(Clone, Debug, PartialEq)]
pub struct CatmullClarkQuery {
    /// Faces, each 3 or more vertex indices.
    pub faces: Vec<Vec<u32>>,
    /// Object-space control points.
    pub p: Vec<[f32; 3]>,
    /// Crease sharpness by edge (smaller index first).
    pub creases: Vec<((u32, u32), f32)>,
    /// Levels (at least 1 for the limit step, which needs quads).
    pub levels: u32,
    /// Object to world, column-major.
    pub object_to_world: [f32; 16],
}

/// Crease sharpness by edge, exact.
type Creases = BTreeMap<(u32, u32), Rational>;

/// One exact polygon level: control points and faces.
pub type ExactPolyLevel = (Vec<[Rational; 3]>, Vec<Vec<u32>>);

fn scale(p: &P, w: &Rational) -> P {
    std::array::from_fn(|k| Rational::from(&p[k] * w))
}

fn sum<'a>(ps: impl Iterator<Item = &'a P>) -> P {
    let mut s = zero();
    for p in ps {
        for k in 0..3 {
            s[k] += &p[k];
        }
    }
    s
}

/// One exact Catmull–Clark step, with semi-sharp creases; children numbered
/// as the `f32` path numbers them (face `f` of `n` corners gives `n` quads
/// in corner order: the corner, its next edge's point, the face point, its
/// previous edge's point).
fn cc_step(
    p: &[P],
    faces: &[Vec<u32>],
    creases: &BTreeMap<(u32, u32), Rational>,
) -> Result<(ExactPolyLevel, Creases), ReferenceError> {
    let n = p.len();
    let key = |a: u32, b: u32| (a.min(b), a.max(b));
    let mut edge_faces: BTreeMap<(u32, u32), Vec<usize>> = BTreeMap::new();
    let mut vfaces = vec![Vec::new(); n];
    for (f, face) in faces.iter().enumerate() {
        for k in 0..face.len() {
            let (a, b) = (face[k], face[(k + 1) % face.len()]);
            edge_faces.entry(key(a, b)).or_default().push(f);
            vfaces[a as usize].push(f);
        }
    }
    let mut vnb = vec![Vec::new(); n];
    for &(a, b) in edge_faces.keys() {
        vnb[a as usize].push(b);
        vnb[b as usize].push(a);
    }
    let sharp = |a: u32, b: u32| -> Option<Rational> {
        match edge_faces.get(&key(a, b)).map(Vec::len) {
            Some(1) => None, // a boundary: infinitely sharp
            _ => Some(creases.get(&key(a, b)).cloned().unwrap_or_default()),
        }
    };
    let is_sharp = |a: u32, b: u32| sharp(a, b).is_none_or(|s| s > 0);
    let fp: Vec<P> = faces
        .iter()
        .map(|f| {
            scale(
                &sum(f.iter().map(|&i| &p[i as usize])),
                &r(1, f.len() as i64),
            )
        })
        .collect();
    let mut out = Vec::with_capacity(n + edge_faces.len() + faces.len());
    for v in 0..n {
        let nb = &vnb[v];
        let fs = &vfaces[v];
        let sh: Vec<u32> = nb
            .iter()
            .copied()
            .filter(|&w| is_sharp(v as u32, w))
            .collect();
        let smooth = || {
            let k = nb.len() as i64;
            let f = scale(&sum(fs.iter().map(|&f| &fp[f])), &r(1, fs.len() as i64));
            let mut rr = zero();
            for &w in nb {
                add(&mut rr, &p[v], &r(1, 2 * k));
                add(&mut rr, &p[w as usize], &r(1, 2 * k));
            }
            let mut q = scale(&f, &r(1, k));
            add(&mut q, &rr, &r(2, k));
            add(&mut q, &p[v], &r(k - 3, k));
            q
        };
        let q = if fs.is_empty() {
            p[v].clone()
        } else if sh.len() <= 1 {
            smooth()
        } else if sh.len() == 2 && fs.len() > 1 {
            let mut crease = scale(&p[v], &r(3, 4));
            add(&mut crease, &p[sh[0] as usize], &r(1, 8));
            add(&mut crease, &p[sh[1] as usize], &r(1, 8));
            let s = match (sharp(v as u32, sh[0]), sharp(v as u32, sh[1])) {
                (Some(a), Some(b)) => {
                    let m = Rational::from(&a + &b) / 2;
                    if m > 1 {
                        Rational::from(1)
                    } else {
                        m
                    }
                }
                _ => Rational::from(1),
            };
            let mut q = scale(&smooth(), &(Rational::from(1) - &s));
            add(&mut q, &crease, &s);
            q
        } else {
            p[v].clone()
        };
        out.push(q);
    }
    let mut index: BTreeMap<(u32, u32), u32> = BTreeMap::new();
    let mut next_creases = BTreeMap::new();
    for face in faces {
        for k in 0..face.len() {
            let (a, b) = (face[k], face[(k + 1) % face.len()]);
            if index.contains_key(&key(a, b)) {
                continue;
            }
            let fs = &edge_faces[&key(a, b)];
            let mut mid = scale(&p[a as usize], &r(1, 2));
            add(&mut mid, &p[b as usize], &r(1, 2));
            let s = sharp(a, b);
            let q = match &s {
                None => mid,
                Some(s) if *s >= 1 => mid,
                Some(s) => {
                    let mut sm = scale(&p[a as usize], &r(1, 4));
                    add(&mut sm, &p[b as usize], &r(1, 4));
                    add(&mut sm, &fp[fs[0]], &r(1, 4));
                    add(&mut sm, &fp[fs[1]], &r(1, 4));
                    let mut q = scale(&sm, &(Rational::from(1) - s));
                    add(&mut q, &mid, s);
                    q
                }
            };
            let e = out.len() as u32;
            index.insert(key(a, b), e);
            if let Some(s) = s {
                if s > 1 {
                    let c = Rational::from(&s - 1);
                    next_creases.insert(key(a, e), c.clone());
                    next_creases.insert(key(e, b), c);
                }
            }
            out.push(q);
        }
    }
    let mut next = Vec::with_capacity(4 * faces.len());
    for (f, face) in faces.iter().enumerate() {
        let c = out.len() as u32;
        out.push(fp[f].clone());
        let m = face.len();
        for k in 0..m {
            let (prev, v, nx) = (face[(k + m - 1) % m], face[k], face[(k + 1) % m]);
            next.push(vec![v, index[&key(v, nx)], c, index[&key(prev, v)]]);
        }
    }
    Ok(((out, next), next_creases))
}

/// The exact Catmull–Clark levels 0 to `q.levels`, object space.
pub fn catmull_clark_levels(q: &CatmullClarkQuery) -> Result<Vec<ExactPolyLevel>, ReferenceError> {
    Ok(cc_run(q)?.0)
}

/// Every level of `q`, and the creases of the last.
fn cc_run(q: &CatmullClarkQuery) -> Result<(Vec<ExactPolyLevel>, Creases), ReferenceError> {
    let mut p = exact_points(&q.p)?;
    let mut faces = q.faces.clone();
    let mut creases: BTreeMap<(u32, u32), Rational> = q
        .creases
        .iter()
        .map(|&(e, s)| Ok((e, crate::q(s)?)))
        .collect::<Result<_, ReferenceError>>()?;
    let mut out = vec![(p.clone(), faces.clone())];
    for _ in 0..q.levels {
        let ((np, nf), nc) = cc_step(&p, &faces, &creases)?;
        p = np;
        faces = nf;
        creases = nc;
        out.push((p.clone(), faces.clone()));
    }
    Ok((out, creases))
}

/// The exact limit positions of the last level of `q`, in world space, with
/// its faces (an [`ExactPolyLevel`] whose points are the limit's): at a smooth vertex of valence `n`, `(n²·v + 4 Σ eᵢ + Σ fᵢ) /
/// (n (n + 5))` (`eᵢ` the neighbours, `fᵢ` each face's vertex opposite `v`);
/// on a crease or boundary through `v` (two sharp edges), the cubic
/// B-spline's `(s₀ + 4 v + s₁)/6`; a corner (three or more sharp edges, or
/// a single face) stays. A boundary edge is sharp; a crease is sharp while
/// its sharpness is above 0. All rational.
pub fn catmull_clark_limit(q: &CatmullClarkQuery) -> Result<ExactPolyLevel, ReferenceError> {
    let (levels, creases) = cc_run(q)?;
    let (p, faces) = levels.into_iter().last().ok_or(ReferenceError::NonFinite)?;
    let key = |a: u32, b: u32| (a.min(b), a.max(b));
    let mut edge_faces: BTreeMap<(u32, u32), usize> = BTreeMap::new();
    let mut neighbours: Vec<std::collections::BTreeSet<u32>> = vec![Default::default(); p.len()];
    let mut faces_of: Vec<Vec<usize>> = vec![Vec::new(); p.len()];
    for (f, face) in faces.iter().enumerate() {
        for k in 0..face.len() {
            let (a, b) = (face[k], face[(k + 1) % face.len()]);
            *edge_faces.entry(key(a, b)).or_default() += 1;
            neighbours[a as usize].insert(b);
            neighbours[b as usize].insert(a);
            faces_of[a as usize].push(f);
        }
    }
    let sharp = |a: u32, b: u32| {
        edge_faces.get(&key(a, b)) == Some(&1)
            || creases
                .get(&key(a, b))
                .is_some_and(|s| s.cmp0() == std::cmp::Ordering::Greater)
    };
    let m = Affine::from_cols(&q.object_to_world)?;
    let mut world = Vec::with_capacity(p.len());
    for v in 0..p.len() as u32 {
        let nb = &neighbours[v as usize];
        let fs = &faces_of[v as usize];
        let sharps: Vec<u32> = nb.iter().copied().filter(|&w| sharp(v, w)).collect();
        let pv = &p[v as usize];
        let l = if fs.is_empty() {
            pv.clone()
        } else {
            match sharps.len() {
                0 | 1 => {
                    let n = nb.len() as i64;
                    let mut l = scale(pv, &r(n * n, 1));
                    for &w in nb {
                        add(&mut l, &p[w as usize], &r(4, 1));
                    }
                    for &f in fs {
                        let face = &faces[f];
                        let k = face.iter().position(|&x| x == v).unwrap_or(0);
                        add(&mut l, &p[face[(k + 2) % face.len()] as usize], &r(1, 1));
                    }
                    scale(&l, &r(1, n * (n + 5)))
                }
                2 if fs.len() > 1 => {
                    let mut l = scale(pv, &r(4, 6));
                    add(&mut l, &p[sharps[0] as usize], &r(1, 6));
                    add(&mut l, &p[sharps[1] as usize], &r(1, 6));
                    l
                }
                _ => pv.clone(),
            }
        };
        world.push(m.to_world_point(&l));
    }
    Ok((world, faces))
}

/// The modified butterfly's valence-`k` weights on the ring from the other
/// end, where they are rational (`k` = 3, 4, 6); `None` for the others,
/// whose weights `(¼ + cos 2πj/k + ½ cos 4πj/k)/k` involve cosines.
fn butterfly_weights(k: usize) -> Option<Vec<Rational>> {
    Some(match k {
        3 => vec![r(5, 12), r(-1, 12), r(-1, 12)],
        4 => vec![r(3, 8), r(0, 1), r(-1, 8), r(0, 1)],
        // cos(πj/3) and cos(2πj/3) are ±1, ±½
        6 => vec![
            r(7, 24),
            r(1, 12),
            r(-1, 12),
            r(-1, 24),
            r(-1, 12),
            r(1, 12),
        ],
        _ => return None,
    })
}

/// The butterfly subdivision run exactly, where its weights are rational:
/// every level of `q` (tension `w`, given as an `f32`), object space.
/// Errors for an interior vertex of valence other than 3, 4 or 6 that a
/// rule needs, and for what [`loop_levels`] refuses.
pub fn butterfly_levels(q: &LoopQuery, w: f32) -> Result<Vec<ExactLevel>, ReferenceError> {
    let w = crate::q(w)?;
    run_levels(q, |p, faces| {
        butterfly_step(p, faces, &w, &butterfly_weights)
    })
}

/// The butterfly weights of valence `k`, enclosed: the special rules at 3
/// and 4, and `(¼ + cos 2πj/k + ½ cos 4πj/k)/k` from 5 on, rational or not.
fn butterfly_weights_iv(k: usize) -> Option<Vec<Iv>> {
    if k < 5 {
        return butterfly_weights(k).map(|w| w.iter().map(Iv::of).collect());
    }
    let ki = k as i64;
    Some(
        (0..ki)
            .map(|j| {
                n_of::<Iv>(1, 4)
                    .plus(&cos_turn(j, ki))
                    .plus(&cos_turn(2 * j, ki).times(&n_of(1, 2)))
                    .over(&n_of(ki, 1))
            })
            .collect(),
    )
}

/// The butterfly subdivision of every valence, in MPFR intervals (valence 5
/// and 7 or more have cosines in their weights): every level of `q`,
/// object space.
pub fn butterfly_levels_iv(q: &LoopQuery, w: f32) -> Result<Vec<IvLevel>, ReferenceError> {
    let w = Iv::of(&crate::q(w)?);
    run_levels(q, |p, faces| {
        butterfly_step(p, faces, &w, &butterfly_weights_iv)
    })
}

fn butterfly_step<N: Num>(
    p: &[PN<N>],
    faces: &[[u32; 3]],
    w: &N,
    weights: &dyn Fn(usize) -> Option<Vec<N>>,
) -> Result<LevelN<N>, ReferenceError> {
    let adj = adjacency(faces, p.len())?;
    // next around each vertex: face (v, a, b) gives a → b
    let mut next: Vec<BTreeMap<u32, u32>> = vec![BTreeMap::new(); p.len()];
    for t in faces {
        for k in 0..3 {
            next[t[k] as usize].insert(t[(k + 1) % 3], t[(k + 2) % 3]);
        }
    }
    let ring_from = |v: u32, start: u32| -> Vec<u32> {
        let mut ring = vec![start];
        let mut cur = start;
        while let Some(&n) = next[v as usize].get(&cur) {
            if n == start {
                break;
            }
            ring.push(n);
            cur = n;
        }
        ring
    };
    let interior = |v: u32| adj.boundary[v as usize].is_empty();
    let valence = |v: u32| adj.neighbours[v as usize].len();
    // the third vertex of the face on edge {x, y} other than `not`
    let beyond = |x: u32, y: u32, not: u32| -> Option<u32> {
        adj.edges[&(x.min(y), x.max(y))]
            .iter()
            .copied()
            .find(|&z| z != not)
    };
    // each valence's weights once a step: a vertex of valence k asks for its
    // k weights (each with two cosines, for the intervals) at each of its k
    // edges, which made a valence-1000 vertex cost 10⁶ cosines
    let memo: std::cell::RefCell<BTreeMap<usize, Option<std::rc::Rc<Vec<N>>>>> =
        std::cell::RefCell::new(BTreeMap::new());
    let weights_of = |k: usize| {
        memo.borrow_mut()
            .entry(k)
            .or_insert_with(|| weights(k).map(std::rc::Rc::new))
            .clone()
    };
    let from_vertex = |v: u32, other: u32| -> Result<PN<N>, ReferenceError> {
        let ring = ring_from(v, other);
        let ws = weights_of(ring.len()).ok_or_else(|| {
            ReferenceError::Degenerate(format!(
                "valence {} has irrational butterfly weights",
                ring.len()
            ))
        })?;
        let mut q = n_zero();
        n_add(&mut q, &p[v as usize], &n_of(3, 4));
        for (j, wj) in ws.iter().enumerate() {
            n_add(&mut q, &p[ring[j] as usize], wj);
        }
        Ok(q)
    };
    let half = n_of::<N>(1, 2);
    let mut out: Vec<PN<N>> = p.to_vec();
    let mut index = BTreeMap::new();
    for (&(a, b), opp) in &adj.edges {
        let q = if opp.len() == 1 {
            let x = adj.boundary[a as usize].iter().copied().find(|&z| z != b);
            let y = adj.boundary[b as usize].iter().copied().find(|&z| z != a);
            let mut q = n_zero();
            n_add(&mut q, &p[a as usize], &n_of(9, 16));
            n_add(&mut q, &p[b as usize], &n_of(9, 16));
            for z in [x, y].into_iter().flatten() {
                n_add(&mut q, &p[z as usize], &n_of(-1, 16));
            }
            q
        } else {
            let (ia, ib) = (interior(a), interior(b));
            let (ka, kb) = (valence(a), valence(b));
            if ia && ib && ka == 6 && kb == 6 {
                let (c, d) = (opp[0], opp[1]);
                let mut q = n_zero();
                n_add(&mut q, &p[a as usize], &half);
                n_add(&mut q, &p[b as usize], &half);
                let two_w = w.times(&n_of(2, 1));
                n_add(&mut q, &p[c as usize], &two_w);
                n_add(&mut q, &p[d as usize], &two_w);
                let mw = n_of::<N>(0, 1).minus(w);
                for (x, y, not) in [(a, c, b), (b, c, a), (a, d, b), (b, d, a)] {
                    if let Some(e) = beyond(x, y, not) {
                        n_add(&mut q, &p[e as usize], &mw);
                    }
                }
                q
            } else if ia && ib && ka != 6 && kb != 6 {
                let (qa, qb) = (from_vertex(a, b)?, from_vertex(b, a)?);
                let mut q = n_zero();
                n_add(&mut q, &qa, &half);
                n_add(&mut q, &qb, &half);
                q
            } else if ia && (ka != 6 || !ib) {
                from_vertex(a, b)?
            } else if ib {
                from_vertex(b, a)?
            } else {
                let mut q = n_zero();
                n_add(&mut q, &p[a as usize], &n_of(3, 8));
                n_add(&mut q, &p[b as usize], &n_of(3, 8));
                n_add(&mut q, &p[opp[0] as usize], &n_of(1, 8));
                n_add(&mut q, &p[opp[1] as usize], &n_of(1, 8));
                q
            }
        };
        index.insert((a, b), out.len() as u32);
        out.push(q);
    }
    Ok((out, split_faces(faces, &index)))
}

#[cfg(test)]
mod iv_tests {
    use super::*;

    fn contains(iv: &Iv, x: &Rational) -> bool {
        iv.lo <= *x && *x <= iv.hi
    }

    /// The butterfly's interval weights of a valence are enclosed once a
    /// step, not once an edge.
    #[test]
    fn a_valences_weights_are_enclosed_once_a_step() {
        // a bipyramid over a 200-gon: two poles of valence 200, whose every
        // edge takes the pole's 200 weights, two cosines each
        let n = 200u32;
        let mut p = vec![[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]];
        let mut faces = Vec::new();
        for k in 0..n {
            let a = std::f32::consts::TAU * k as f32 / n as f32;
            p.push([a.cos(), a.sin(), 0.0]);
            let (x, y) = (2 + k, 2 + (k + 1) % n);
            faces.push([0, x, y]);
            faces.push([1, y, x]);
        }
        let identity = [
            1., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1.,
        ];
        let q = LoopQuery {
            faces,
            p,
            levels: 1,
            pbrt_boundary: false,
            object_to_world: identity,
        };
        let before = cosines_enclosed();
        let levels = butterfly_levels_iv(&q, 1.0 / 16.0).unwrap();
        let used = cosines_enclosed() - before;
        assert_eq!(levels.len(), 2);
        // valence 200's weights once (400 cosines, both poles), and the
        // equator's valence-4 vertices none (their weights are rational);
        // 160,000 when each of the poles' 400 edges enclosed them again
        assert!(used <= 2 * u64::from(n) + 16, "{used} cosines");
    }

    /// The enclosures hold what they must: cos(2π/5) = (√5 − 1)/4, exact
    /// values at quarter turns, Loop's β against its f64 formula, and the
    /// butterfly's interval weights around the rational ones at valences 3,
    /// 4 and 6; and they are narrow.
    #[test]
    fn cosines_and_weights_are_enclosed() {
        let c5 = cos_turn(1, 5);
        let lo = rug::Float::with_val(300, 5).sqrt() - 1u32;
        let x = rug::Float::with_val(300, lo / 4u32);
        assert!(c5.lo <= x && x <= c5.hi);
        let width = rug::Float::with_val(300, &c5.hi - &c5.lo);
        assert!(width < 1e-70, "{width}");
        assert!(contains(&cos_turn(3, 12), &r(0, 1)));
        assert!(contains(&cos_turn(2, 4), &r(-1, 1)));
        assert!(contains(&cos_turn(1, 6), &r(1, 2)));
        for n in 3..=10usize {
            let b = loop_beta(n);
            let c = (2.0 * std::f64::consts::PI / n as f64).cos();
            let f = (0.625 - (0.375 + 0.25 * c).powi(2)) / n as f64;
            let mid = rug::Float::with_val(64, &b.lo + &b.hi) / 2u32;
            assert!((mid.to_f64() - f).abs() < 1e-15, "{n}");
        }
        for k in [3usize, 4, 6] {
            let exact = butterfly_weights(k).unwrap();
            for (e, iv) in exact.iter().zip(butterfly_weights_iv(k).unwrap()) {
                assert!(contains(&iv, e), "valence {k}: {e}");
            }
        }
    }
}
