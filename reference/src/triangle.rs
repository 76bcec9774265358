//! Ray against a triangle, in rationals: `t` and the barycentrics exactly
//! (Cramer's rule on the exact `f32` inputs), the inside/edge/vertex
//! classification exactly (a ray through a shared edge hits both triangles
//! there), and every output correctly rounded to `f32` and `f64`.

use std::cmp::Ordering;

use rug::Rational;

use crate::interval::{Iv, Rounded};
use crate::{q, ReferenceError};

/// A ray and a triangle's three world-space vertices, as stored in `f32`,
/// and optionally its per-vertex (u, v).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TriangleQuery {
    /// Origin.
    pub o: [f32; 3],
    /// Direction.
    pub d: [f32; 3],
    /// Largest `t` that counts.
    pub tmax: f32,
    /// The vertices.
    pub p: [[f32; 3]; 3],
    /// Per-vertex parametric coordinates (pbrt's defaults (0,0), (1,0), (1,1) if `None`).
    pub uv: Option<[[f32; 2]; 3]>,
}

/// Where on the triangle a hit is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Where {
    /// Strictly inside.
    Inside,
    /// On the edge opposite vertex `k` (barycentric `k` is exactly 0).
    Edge(u8),
    /// Exactly at vertex `k`.
    Vertex(u8),
}

/// The exact classification.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TriangleClass {
    /// The ray is parallel to the plane (or lies in it).
    Parallel,
    /// The plane is crossed outside the triangle.
    Outside,
    /// The crossing is at `t <= 0` or beyond `tmax`.
    OutOfRange,
    /// A hit.
    Hit(Where),
}

/// The reference answer for a triangle.
#[derive(Clone, Debug, PartialEq)]
pub struct TriangleAnswer {
    /// The classification.
    pub class: TriangleClass,
    /// The exact `t` of the plane crossing (also for misses outside), for
    /// exact comparisons between triangles.
    pub t_exact: Option<Rational>,
    /// `t`, rounded.
    pub t: Option<Rounded>,
    /// Barycentrics (weights of p0, p1, p2), rounded.
    pub b: Option<[Rounded; 3]>,
    /// The point `o + t·d`, rounded.
    pub p: Option<[Rounded; 3]>,
    /// The unit normal `normalize((p0 − p2) × (p1 − p2))`, rounded (the
    /// caller applies its orientation rule).
    pub n: Option<[Rounded; 3]>,
    /// The interpolated (u, v), rounded.
    pub uv: Option<[Rounded; 2]>,
}

fn det3(a: &[Rational; 3], b: &[Rational; 3], c: &[Rational; 3]) -> Rational {
    let cx = Rational::from(&b[1] * &c[2]) - Rational::from(&b[2] * &c[1]);
    let cy = Rational::from(&b[2] * &c[0]) - Rational::from(&b[0] * &c[2]);
    let cz = Rational::from(&b[0] * &c[1]) - Rational::from(&b[1] * &c[0]);
    Rational::from(&a[0] * &cx) + Rational::from(&a[1] * &cy) + Rational::from(&a[2] * &cz)
}

fn vec3(v: [f32; 3]) -> Result<[Rational; 3], ReferenceError> {
    Ok([q(v[0])?, q(v[1])?, q(v[2])?])
}

fn sub(a: &[Rational; 3], b: &[Rational; 3]) -> [Rational; 3] {
    std::array::from_fn(|i| Rational::from(&a[i] - &b[i]))
}

/// Rounds a rational correctly to f32 and f64 (Ziv on its enclosure).
pub(crate) fn round_rational(x: &Rational) -> Result<Rounded, ReferenceError> {
    let mut prec = 64;
    loop {
        if let Some(r) = Iv::rational(x, prec).round() {
            return Ok(r);
        }
        if prec >= 1 << 16 {
            return Err(ReferenceError::Undecided { precision: prec });
        }
        prec *= 2;
    }
}

/// Answers a triangle query exactly.
pub fn intersect_triangle(tq: &TriangleQuery) -> Result<TriangleAnswer, ReferenceError> {
    let p: [[Rational; 3]; 3] = [vec3(tq.p[0])?, vec3(tq.p[1])?, vec3(tq.p[2])?];
    intersect_triangle_exact(tq, &p)
}

/// Answers a triangle query exactly for the rational vertices `p` in place
/// of `tq.p` (a triangle of an exactly refined mesh, whose vertices are not
/// `f32` numbers).
pub fn intersect_triangle_exact(
    tq: &TriangleQuery,
    p: &[[Rational; 3]; 3],
) -> Result<TriangleAnswer, ReferenceError> {
    if tq.tmax.is_nan() {
        return Err(ReferenceError::NonFinite);
    }
    let (o, d) = (vec3(tq.o)?, vec3(tq.d)?);
    let (e1, e2, s) = (sub(&p[1], &p[0]), sub(&p[2], &p[0]), sub(&o, &p[0]));
    let md: [Rational; 3] = std::array::from_fn(|i| Rational::from(-&d[i]));
    let det = det3(&md, &e1, &e2);
    let none = |class| TriangleAnswer {
        class,
        t_exact: None,
        t: None,
        b: None,
        p: None,
        n: None,
        uv: None,
    };
    if det.cmp0() == Ordering::Equal {
        return Ok(none(TriangleClass::Parallel));
    }
    let t = det3(&s, &e1, &e2) / &det;
    let u = det3(&md, &s, &e2) / &det;
    let v = det3(&md, &e1, &s) / &det;
    let b0 = Rational::from(1) - &u - &v;
    let bs = [b0, u, v];
    if bs.iter().any(|b| b.cmp0() == Ordering::Less) {
        return Ok(TriangleAnswer {
            t_exact: Some(t),
            ..none(TriangleClass::Outside)
        });
    }
    let in_range = t.cmp0() == Ordering::Greater && (!tq.tmax.is_finite() || t <= q(tq.tmax)?);
    if !in_range {
        return Ok(TriangleAnswer {
            t_exact: Some(t),
            ..none(TriangleClass::OutOfRange)
        });
    }
    let zeros: Vec<u8> = (0..3)
        .filter(|&k| bs[k as usize].cmp0() == Ordering::Equal)
        .collect();
    let place = match zeros.as_slice() {
        [] => Where::Inside,
        [k] => Where::Edge(*k),
        // two zero barycentrics: the vertex with the third
        ks => Where::Vertex((0..3u8).find(|k| !ks.contains(k)).unwrap_or(0)),
    };
    let pw: [Rational; 3] = std::array::from_fn(|i| Rational::from(&t * &d[i]) + &o[i]);
    let (dp02, dp12) = (sub(&p[0], &p[2]), sub(&p[1], &p[2]));
    let c = [
        Rational::from(&dp02[1] * &dp12[2]) - Rational::from(&dp02[2] * &dp12[1]),
        Rational::from(&dp02[2] * &dp12[0]) - Rational::from(&dp02[0] * &dp12[2]),
        Rational::from(&dp02[0] * &dp12[1]) - Rational::from(&dp02[1] * &dp12[0]),
    ];
    let len2 = Rational::from(&c[0] * &c[0])
        + Rational::from(&c[1] * &c[1])
        + Rational::from(&c[2] * &c[2]);
    let uvs: [[Rational; 2]; 3] = match tq.uv {
        Some(uv) => [
            [q(uv[0][0])?, q(uv[0][1])?],
            [q(uv[1][0])?, q(uv[1][1])?],
            [q(uv[2][0])?, q(uv[2][1])?],
        ],
        None => [[r(0), r(0)], [r(1), r(0)], [r(1), r(1)]],
    };
    let uv: [Rational; 2] = std::array::from_fn(|k| {
        Rational::from(&bs[0] * &uvs[0][k])
            + Rational::from(&bs[1] * &uvs[1][k])
            + Rational::from(&bs[2] * &uvs[2][k])
    });
    // the normal has a square root: Ziv on the interval c / sqrt(len2)
    let mut prec = 64;
    let n = loop {
        let len = Iv::rational(&len2, prec).sqrt();
        let n: Option<Vec<Rounded>> = c
            .iter()
            .map(|ci| Iv::rational(ci, prec).div(&len).round())
            .collect();
        if let Some(n) = n {
            break [n[0], n[1], n[2]];
        }
        if prec >= 4096 {
            return Err(ReferenceError::Undecided { precision: prec });
        }
        prec *= 2;
    };
    Ok(TriangleAnswer {
        class: TriangleClass::Hit(place),
        t: Some(round_rational(&t)?),
        b: Some([
            round_rational(&bs[0])?,
            round_rational(&bs[1])?,
            round_rational(&bs[2])?,
        ]),
        p: Some([
            round_rational(&pw[0])?,
            round_rational(&pw[1])?,
            round_rational(&pw[2])?,
        ]),
        n: Some(n),
        uv: Some([round_rational(&uv[0])?, round_rational(&uv[1])?]),
        t_exact: Some(t),
    })
}

fn r(n: i32) -> Rational {
    Rational::from(n)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tq(o: [f32; 3], d: [f32; 3], p: [[f32; 3]; 3]) -> TriangleQuery {
        TriangleQuery {
            o,
            d,
            tmax: f32::INFINITY,
            p,
            uv: None,
        }
    }

    const T: [[f32; 3]; 3] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];

    #[test]
    fn inside_edge_vertex_and_misses() {
        let a = intersect_triangle(&tq([0.25, 0.25, 1.0], [0.0, 0.0, -1.0], T)).unwrap();
        assert_eq!(a.class, TriangleClass::Hit(Where::Inside));
        assert_eq!(a.t.unwrap().f32, 1.0);
        assert_eq!(a.b.unwrap()[0].f32, 0.5);
        // the hypotenuse x + y = 1 is the edge opposite vertex 0
        let a = intersect_triangle(&tq([0.5, 0.5, 1.0], [0.0, 0.0, -1.0], T)).unwrap();
        assert_eq!(a.class, TriangleClass::Hit(Where::Edge(0)));
        let a = intersect_triangle(&tq([1.0, 0.0, 1.0], [0.0, 0.0, -1.0], T)).unwrap();
        assert_eq!(a.class, TriangleClass::Hit(Where::Vertex(1)));
        assert_eq!(
            intersect_triangle(&tq([0.75, 0.75, 1.0], [0.0, 0.0, -1.0], T))
                .unwrap()
                .class,
            TriangleClass::Outside
        );
        assert_eq!(
            intersect_triangle(&tq([0.25, 0.25, 1.0], [1.0, 0.0, 0.0], T))
                .unwrap()
                .class,
            TriangleClass::Parallel
        );
        assert_eq!(
            intersect_triangle(&tq([0.25, 0.25, 1.0], [0.0, 0.0, 1.0], T))
                .unwrap()
                .class,
            TriangleClass::OutOfRange
        );
        // 1/3 is not an f32: its correct rounding
        let a = intersect_triangle(&tq([0.25, 0.25, 3.0], [0.0, 0.0, -9.0], T)).unwrap();
        assert_eq!(a.t.unwrap().f32, 1.0f32 / 3.0);
        assert_eq!(a.t.unwrap().f64, 1.0f64 / 3.0);
    }

    #[test]
    fn a_ray_through_a_shared_edge_hits_both_triangles() {
        let other = [[1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]];
        for (o, d) in [
            ([0.3f32, 0.7, 2.0], [0.0f32, 0.0, -1.0]),
            ([-1.0, 2.0, 1.0], [1.3, -1.3, -1.0]),
        ] {
            let a = intersect_triangle(&tq(o, d, T)).unwrap();
            let b = intersect_triangle(&tq(o, d, other)).unwrap();
            assert!(
                matches!(a.class, TriangleClass::Hit(Where::Edge(_))),
                "{:?}",
                a.class
            );
            assert!(
                matches!(b.class, TriangleClass::Hit(Where::Edge(_))),
                "{:?}",
                b.class
            );
            assert_eq!(a.t_exact, b.t_exact);
        }
    }
}
