//! The modified butterfly scheme (Zorin, Schröder and Sweldens 1996): an
//! interpolating scheme beside Loop's. Old vertices stay where they are;
//! each edge gets a new vertex by a stencil that depends on its ends:
//!
//! - both ends regular (interior, valence 6): the butterfly
//!   `½ (a + b) + 2w (c + d) − w (e₁ + e₂ + e₃ + e₄)`, `c`, `d` the faces'
//!   third vertices and `eᵢ` the wings beyond them (`w = 1/16`: ½, ⅛, −1/16);
//! - one end `v` extraordinary (interior, valence `k ≠ 6`): `¾ v + Σ sⱼ rⱼ`
//!   over its ring from the other end, with `s = (5/12, −1/12, −1/12)` at
//!   `k = 3`, `(3/8, 0, −1/8, 0)` at `k = 4`, and
//!   `sⱼ = (¼ + cos(2πj/k) + ½ cos(4πj/k))/k` for `k ≥ 5`; both ends
//!   extraordinary: the mean of the two;
//! - a boundary edge: the 4-point rule `−1/16, 9/16, 9/16, −1/16` along the
//!   boundary;
//! - an interior edge with an end on the boundary (where no butterfly
//!   exists): the stencil of its interior end (the valence-`k` rule, `k = 6`
//!   included), and with both ends on the boundary Loop's `⅜ ⅜ ⅛ ⅛`.
//!   (Zorin's later boundary rules are finer; this treatment is defined,
//!   documented and keeps the scheme interpolating.)

use std::f64::consts::PI;

use glam::Vec3;

use super::level::Level;
use super::topology::{Ring, Topology, NONE};

/// The weights of the valence-`k` rule on the ring from the other end
/// (their sum is ¼; the vertex itself has ¾).
#[must_use]
pub fn extraordinary_weights(k: usize) -> Vec<f64> {
    match k {
        3 => vec![5.0 / 12.0, -1.0 / 12.0, -1.0 / 12.0],
        4 => vec![3.0 / 8.0, 0.0, -1.0 / 8.0, 0.0],
        _ => (0..k)
            .map(|j| {
                let a = 2.0 * PI * j as f64 / k as f64;
                (0.25 + a.cos() + 0.5 * (2.0 * a).cos()) / k as f64
            })
            .collect(),
    }
}

/// The valence-`k` rule for the edge from interior vertex `v` (ring `ring`)
/// to `other`.
fn from_vertex(v: u32, ring: &[u32], other: u32, p: &[Vec3]) -> Vec3 {
    let k = ring.len();
    let start = ring.iter().position(|&r| r == other).unwrap_or(0);
    let w = extraordinary_weights(k);
    let mut q = p[v as usize].as_dvec3() * 0.75;
    for (j, wj) in w.iter().enumerate() {
        q += p[ring[(start + j) % k] as usize].as_dvec3() * *wj;
    }
    q.as_vec3()
}

/// The vertex of face `f` across its edge from `x` to `y` (either
/// direction): the third vertex of the neighbouring face, if any.
fn beyond(topo: &Topology, f: u32, x: u32, y: u32) -> Option<u32> {
    let t = topo.faces[f as usize];
    let k = (0..3).find(|&k| {
        let (a, b) = (t[k], t[(k + 1) % 3]);
        (a == x && b == y) || (a == y && b == x)
    })?;
    let g = topo.adj[f as usize][k];
    if g == NONE {
        return None;
    }
    let u = topo.faces[g as usize];
    u.iter().copied().find(|&z| z != x && z != y)
}

fn third(t: &[u32; 3], a: u32, b: u32) -> u32 {
    t.iter()
        .copied()
        .find(|&v| v != a && v != b)
        .unwrap_or(t[0])
}

/// The other boundary neighbour of boundary vertex `v` (not `not`).
fn along(ring: &Ring, not: u32) -> Option<u32> {
    match ring {
        Ring::Boundary(r) => {
            let (a, b) = (r[0], r[r.len() - 1]);
            Some(if a == not { b } else { a })
        }
        _ => None,
    }
}

/// The new vertex of edge `(a, b)` with faces `f` and `g` (`g` is [`NONE`]
/// on a boundary), with tension `w`.
fn edge_vertex(
    topo: &Topology,
    p: &[Vec3],
    (a, b): (u32, u32),
    (f, g): (u32, u32),
    w: f32,
) -> Vec3 {
    let (pa, pb) = (p[a as usize], p[b as usize]);
    let (ra, rb) = (&topo.rings[a as usize], &topo.rings[b as usize]);
    if g == NONE {
        return match (along(ra, b), along(rb, a)) {
            (Some(x), Some(y)) => {
                (pa + pb) * (9.0 / 16.0) - (p[x as usize] + p[y as usize]) * (1.0 / 16.0)
            }
            _ => (pa + pb) * 0.5,
        };
    }
    match (ra, rb) {
        (Ring::Interior(x), Ring::Interior(y)) if x.len() == 6 && y.len() == 6 => {
            let (c, d) = (
                third(&topo.faces[f as usize], a, b),
                third(&topo.faces[g as usize], a, b),
            );
            let wings = [
                beyond(topo, f, a, c),
                beyond(topo, f, b, c),
                beyond(topo, g, a, d),
                beyond(topo, g, b, d),
            ];
            let mut q = (pa + pb) * 0.5 + (p[c as usize] + p[d as usize]) * (2.0 * w);
            for e in wings.into_iter().flatten() {
                q -= p[e as usize] * w;
            }
            q
        }
        (Ring::Interior(x), Ring::Interior(y)) if x.len() != 6 && y.len() != 6 => {
            (from_vertex(a, x, b, p) + from_vertex(b, y, a, p)) * 0.5
        }
        (Ring::Interior(x), Ring::Interior(_)) if x.len() != 6 => from_vertex(a, x, b, p),
        (Ring::Interior(_), Ring::Interior(y)) => from_vertex(b, y, a, p),
        (Ring::Interior(x), _) => from_vertex(a, x, b, p),
        (_, Ring::Interior(y)) => from_vertex(b, y, a, p),
        _ => {
            let (c, d) = (
                third(&topo.faces[f as usize], a, b),
                third(&topo.faces[g as usize], a, b),
            );
            (pa + pb) * 0.375 + (p[c as usize] + p[d as usize]) * 0.125
        }
    }
}

/// One step of the modified butterfly with tension `w`: old vertices kept
/// exactly, one new vertex per edge, each triangle split in four (numbered
/// as Loop's step numbers them).
#[must_use]
pub fn step(m: &Level, topo: &Topology, w: f32) -> Level {
    let mut p = m.p.clone();
    let mut index = std::collections::HashMap::new();
    for (e, fg) in topo.edges() {
        index.insert((e.0.min(e.1), e.0.max(e.1)), p.len() as u32);
        p.push(edge_vertex(topo, &m.p, e, fg, w));
    }
    let faces = super::split_faces(&m.faces, |a, b| index[&(a.min(b), a.max(b))]);
    Level { p, faces }
}
