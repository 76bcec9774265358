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

/// Where on the triangle a hit is, from which barycentrics are zero: none
/// inside, one on the edge opposite its vertex, two at the third vertex.
fn place_of(zero: impl Fn(usize) -> bool) -> Where {
    let zeros: Vec<u8> = (0..3u8).filter(|&k| zero(k as usize)).collect();
    match zeros.as_slice() {
        [] => Where::Inside,
        [k] => Where::Edge(*k),
        ks => Where::Vertex((0..3u8).find(|k| !ks.contains(k)).unwrap_or(0)),
    }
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

/// The exact `t` at which the query's ray crosses the plane of its
/// triangle, inside the triangle or not and whatever its sign: `None` when
/// the ray is parallel to the plane (or lies in it).
pub fn triangle_plane_t(tq: &TriangleQuery) -> Result<Option<Rational>, ReferenceError> {
    let p: [[Rational; 3]; 3] = [vec3(tq.p[0])?, vec3(tq.p[1])?, vec3(tq.p[2])?];
    let (o, d) = (vec3(tq.o)?, vec3(tq.d)?);
    let (e1, e2, s) = (sub(&p[1], &p[0]), sub(&p[2], &p[0]), sub(&o, &p[0]));
    let md: [Rational; 3] = std::array::from_fn(|i| Rational::from(-&d[i]));
    let det = det3(&md, &e1, &e2);
    if det.cmp0() == Ordering::Equal {
        return Ok(None);
    }
    Ok(Some(det3(&s, &e1, &e2) / &det))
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
    let place = place_of(|k| bs[k].cmp0() == Ordering::Equal);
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

/// Answers a triangle query for vertices known as MPFR intervals that contain
/// them (a mesh refined by masks with cosines in them): every decision made
/// on enclosures, `t`, the barycentrics, the point, the normal and `(u, v)`
/// rounded where their enclosures round to one `f32`. A ray within the
/// enclosures' width (about 2⁻²⁴⁰ of the mesh's size) of an edge is taken as
/// on it, and one that close to parallel as parallel; `Undecided` where `t`'s
/// enclosure straddles 0 or `tmax`, or a value's enclosure straddles an
/// `f32` rounding. `t_exact` is the midpoint of `t`'s enclosure (for ordering).
pub fn intersect_triangle_iv(
    tq: &TriangleQuery,
    p: &[[Iv; 3]; 3],
) -> Result<TriangleAnswer, ReferenceError> {
    if tq.tmax.is_nan() {
        return Err(ReferenceError::NonFinite);
    }
    let prec = p[0][0].lo.prec();
    let undecided = || ReferenceError::Undecided { precision: prec };
    let (o, d) = (vec3(tq.o)?, vec3(tq.d)?);
    let iv = |x: &Rational| Iv::rational(x, prec);
    let o: [Iv; 3] = std::array::from_fn(|i| iv(&o[i]));
    let d: [Iv; 3] = std::array::from_fn(|i| iv(&d[i]));
    let sub = |a: &[Iv; 3], b: &[Iv; 3]| -> [Iv; 3] { std::array::from_fn(|i| a[i].sub(&b[i])) };
    let det3 = |a: &[Iv; 3], b: &[Iv; 3], c: &[Iv; 3]| {
        let cx = b[1].mul(&c[2]).sub(&b[2].mul(&c[1]));
        let cy = b[2].mul(&c[0]).sub(&b[0].mul(&c[2]));
        let cz = b[0].mul(&c[1]).sub(&b[1].mul(&c[0]));
        a[0].mul(&cx).add(&a[1].mul(&cy)).add(&a[2].mul(&cz))
    };
    let (e1, e2, s) = (sub(&p[1], &p[0]), sub(&p[2], &p[0]), sub(&o, &p[0]));
    let md: [Iv; 3] = std::array::from_fn(|i| d[i].neg());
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
    // within the enclosures' width of parallel: taken as parallel, as an
    // exactly parallel ray is (it meets no interior point)
    if det.contains_zero() {
        return Ok(none(TriangleClass::Parallel));
    }
    let t = det3(&s, &e1, &e2).div(&det);
    let u = det3(&md, &s, &e2).div(&det);
    let v = det3(&md, &e1, &s).div(&det);
    let b0 = iv(&Rational::from(1)).sub(&u).sub(&v);
    let bs = [b0, u, v];
    let mid = |x: &Iv| {
        let m = rug::Float::with_val(prec, &x.lo + &x.hi) / 2u32;
        m.to_rational()
    };
    if bs.iter().any(|b| b.hi < 0) {
        return Ok(TriangleAnswer {
            t_exact: mid(&t),
            ..none(TriangleClass::Outside)
        });
    }
    // within the enclosures' width of an edge (a ray through a symmetric
    // mesh's edge, where no precision can tell the side): taken as on the
    // edge, as an exact edge hit is; both triangles then give the same t and
    // point far below an f32 ulp, and the smaller file index wins
    let place = place_of(|k| bs[k].lo <= 0);
    let tmax = if tq.tmax.is_finite() {
        Some(q(tq.tmax)?)
    } else {
        None
    };
    let above = |x: &Iv, m: &Rational| x.gt_rational(m);
    // an enclosure of t far narrower than an f32 ulp that holds 0 or tmax
    // (a ray from a vertex that subdivision keeps exactly, or one whose
    // tmax is the exact distance to it) is taken as that value, as the
    // edges are above: t = 0 is out of range, t = tmax within it
    let pinned = |x: &Iv, m: &Rational| {
        let width = rug::Float::with_val(prec, &x.hi - &x.lo);
        let scale = rug::Float::with_val(prec, m.to_f64().abs().max(1.0));
        x.lo <= *m && x.hi >= *m && width <= scale >> (prec - 32)
    };
    let at_zero = pinned(&t, &Rational::new());
    let at_tmax = tmax.as_ref().is_some_and(|m| pinned(&t, m));
    let beyond = !at_tmax && tmax.as_ref().is_some_and(|m| above(&t, m) == Some(true));
    if t.hi <= 0 || at_zero || beyond {
        return Ok(TriangleAnswer {
            t_exact: mid(&t),
            ..none(TriangleClass::OutOfRange)
        });
    }
    let within = t.lo > 0 && (at_tmax || tmax.as_ref().is_none_or(|m| above(&t, m) == Some(false)));
    if !within {
        return Err(undecided());
    }
    let pw: [Iv; 3] = std::array::from_fn(|i| t.mul(&d[i]).add(&o[i]));
    let (dp02, dp12) = (sub(&p[0], &p[2]), sub(&p[1], &p[2]));
    let c = [
        dp02[1].mul(&dp12[2]).sub(&dp02[2].mul(&dp12[1])),
        dp02[2].mul(&dp12[0]).sub(&dp02[0].mul(&dp12[2])),
        dp02[0].mul(&dp12[1]).sub(&dp02[1].mul(&dp12[0])),
    ];
    let len = c[0]
        .mul(&c[0])
        .add(&c[1].mul(&c[1]))
        .add(&c[2].mul(&c[2]))
        .sqrt();
    let uvs: [[Iv; 2]; 3] = match tq.uv {
        Some(uv) => [
            [iv(&q(uv[0][0])?), iv(&q(uv[0][1])?)],
            [iv(&q(uv[1][0])?), iv(&q(uv[1][1])?)],
            [iv(&q(uv[2][0])?), iv(&q(uv[2][1])?)],
        ],
        None => {
            let (z, one) = (iv(&Rational::from(0)), iv(&Rational::from(1)));
            [[z.clone(), z.clone()], [one.clone(), z], [one.clone(), one]]
        }
    };
    let uv: [Iv; 2] = std::array::from_fn(|k| {
        bs[0]
            .mul(&uvs[0][k])
            .add(&bs[1].mul(&uvs[1][k]))
            .add(&bs[2].mul(&uvs[2][k]))
    });
    // the f32 must be certain; the f64 (for ordering) is the midpoint's
    // where the enclosure straddles an f64 rounding (a coordinate that is 0
    // by symmetry, enclosed as ±10⁻⁷⁵)
    // An enclosure far narrower than any f32 ulp that holds the tie between
    // two neighbouring f32 (a coordinate that is exactly that dyadic value,
    // as `o + t·d` is on an axis-aligned ray through a mesh's symmetric
    // vertices) is taken as the tie, rounded to even, as an exact tie is:
    // the same reading of an enclosure as the edge classification's above.
    let tie = |x: &Iv| -> Option<Rounded> {
        let (a, b) = (x.lo.to_f32(), x.hi.to_f32());
        if !a.is_finite() || !b.is_finite() || b != a.next_up() {
            return None;
        }
        let m = (f64::from(a) + f64::from(b)) / 2.0;
        let width = rug::Float::with_val(prec, &x.hi - &x.lo);
        let narrow = width <= rug::Float::with_val(prec, m.abs()) >> (prec - 32);
        (x.lo <= m && x.hi >= m && narrow).then_some(Rounded {
            f32: m as f32,
            f64: m,
        })
    };
    let r = |x: &Iv| {
        x.round()
            .or_else(|| {
                let (a, b) = (x.lo.to_f32() + 0.0, x.hi.to_f32() + 0.0);
                let m = rug::Float::with_val(prec, &x.lo + &x.hi) / 2u32;
                (a.to_bits() == b.to_bits() && !a.is_nan()).then(|| Rounded {
                    f32: a,
                    f64: m.to_f64(),
                })
            })
            .or_else(|| tie(x))
            .ok_or_else(undecided)
    };
    Ok(TriangleAnswer {
        class: TriangleClass::Hit(place),
        t: Some(r(&t)?),
        b: Some([r(&bs[0])?, r(&bs[1])?, r(&bs[2])?]),
        p: Some([r(&pw[0])?, r(&pw[1])?, r(&pw[2])?]),
        n: Some([
            r(&c[0].div(&len))?,
            r(&c[1].div(&len))?,
            r(&c[2].div(&len))?,
        ]),
        uv: Some([r(&uv[0])?, r(&uv[1])?]),
        t_exact: mid(&t),
    })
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
