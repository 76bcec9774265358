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

/// One exact step; faces numbered as the `f32` path numbers them.
fn step(p: &[P], faces: &[[u32; 3]]) -> Result<ExactLevel, ReferenceError> {
    let adj = adjacency(faces, p.len())?;
    let mut out: Vec<P> = Vec::with_capacity(p.len() + adj.edges.len());
    for (i, v) in p.iter().enumerate() {
        let mut q = zero();
        if !adj.boundary[i].is_empty() {
            add(&mut q, v, &r(3, 4));
            for &b in &adj.boundary[i] {
                add(&mut q, &p[b as usize], &r(1, 8));
            }
        } else if adj.neighbours[i].is_empty() {
            q = v.clone();
        } else {
            let n = adj.neighbours[i].len();
            let b = beta(n);
            add(
                &mut q,
                v,
                &(Rational::from(1) - Rational::from(&b * n as u32)),
            );
            for &j in &adj.neighbours[i] {
                add(&mut q, &p[j as usize], &b);
            }
        }
        out.push(q);
    }
    let mut index = BTreeMap::new();
    for (&(a, b), opp) in &adj.edges {
        let mut q = zero();
        if opp.len() == 1 {
            add(&mut q, &p[a as usize], &r(1, 2));
            add(&mut q, &p[b as usize], &r(1, 2));
        } else {
            add(&mut q, &p[a as usize], &r(3, 8));
            add(&mut q, &p[b as usize], &r(3, 8));
            add(&mut q, &p[opp[0] as usize], &r(1, 8));
            add(&mut q, &p[opp[1] as usize], &r(1, 8));
        }
        index.insert((a, b), out.len() as u32);
        out.push(q);
    }
    let e = |a: u32, b: u32| index[&(a.min(b), a.max(b))];
    let mut next = Vec::with_capacity(4 * faces.len());
    for t in faces {
        let (e01, e12, e20) = (e(t[0], t[1]), e(t[1], t[2]), e(t[2], t[0]));
        next.push([t[0], e01, e20]);
        next.push([t[1], e12, e01]);
        next.push([t[2], e20, e12]);
        next.push([e01, e12, e20]);
    }
    Ok((out, next))
}

/// The exact control points of every level up to `q.levels` (before the
/// limit step), object space, with each level's faces.
pub fn loop_levels(q: &LoopQuery) -> Result<Vec<ExactLevel>, ReferenceError> {
    let mut p: Vec<P> =
        q.p.iter()
            .map(|v| Ok([crate::q(v[0])?, crate::q(v[1])?, crate::q(v[2])?]))
            .collect::<Result<_, ReferenceError>>()?;
    if let Some(t) = q
        .faces
        .iter()
        .find(|t| t.iter().any(|&i| i as usize >= p.len()))
    {
        return Err(ReferenceError::Degenerate(format!(
            "face {t:?} is out of range"
        )));
    }
    let mut faces = q.faces.clone();
    let mut out = vec![(p.clone(), faces.clone())];
    for _ in 0..q.levels {
        let (np, nf) = step(&p, &faces)?;
        p = np;
        faces = nf;
        out.push((p.clone(), faces.clone()));
    }
    Ok(out)
}

/// The exact limit surface's vertices at level `q.levels`, in world space.
pub fn loop_limit(q: &LoopQuery) -> Result<LoopMesh, ReferenceError> {
    let levels = loop_levels(q)?;
    let (p, faces) = levels.into_iter().last().ok_or(ReferenceError::NonFinite)?;
    let adj = adjacency(&faces, p.len())?;
    let m = Affine::from_cols(&q.object_to_world)?;
    let (wv, wn) = if q.pbrt_boundary {
        (r(3, 5), r(1, 5))
    } else {
        (r(2, 3), r(1, 6))
    };
    let mut world = Vec::with_capacity(p.len());
    for (i, v) in p.iter().enumerate() {
        let mut l = zero();
        if !adj.boundary[i].is_empty() {
            add(&mut l, v, &wv);
            for &b in &adj.boundary[i] {
                add(&mut l, &p[b as usize], &wn);
            }
        } else if adj.neighbours[i].is_empty() {
            l = v.clone();
        } else {
            let n = adj.neighbours[i].len();
            // γ = 1/(n + 3/(8β))
            let g = Rational::from(1)
                / (Rational::from(n as u32) + Rational::from(3) / (Rational::from(8) * beta(n)));
            add(
                &mut l,
                v,
                &(Rational::from(1) - Rational::from(&g * n as u32)),
            );
            for &j in &adj.neighbours[i] {
                add(&mut l, &p[j as usize], &g);
            }
        }
        world.push(m.to_world_point(&l));
    }
    Ok(LoopMesh { world, faces })
}
