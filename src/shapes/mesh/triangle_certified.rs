//! The certified triangle test ([`Method::Certified`](crate::Method) on a
//! triangle): the exact answer, decided in `f64` with a forward error bound
//! where the bound allows and by exact rationals where it does not.
//!
//! **The frame.** As in the watertight test, the vertices are taken
//! relative to the ray's origin, the axes permuted so that the direction's
//! largest component `d_z` is the third, and sheared by `x' = x + sₓ z`,
//! `y' = y + s_y z` with `sₓ = −dₓ/d_z`, `s_y = −d_y/d_z`. The shear has
//! determinant 1, so the signed volumes the exact test decides on are
//! unchanged: `d·(b × c) = d_z·(b'ₓ c'_y − b'_y c'ₓ)`. Here the sheared
//! coordinates are also scaled by `d_z`, `x'' = d_z x − dₓ z`, which needs
//! no division and multiplies every 2D edge function by `d_z²`, a positive
//! factor. The three edge functions `e₀ = b''ₓc''_y − b''_yc''ₓ`, `e₁`
//! (c, a), `e₂` (a, b) share a sign exactly when the ray meets the
//! triangle, and the barycentrics are `eᵢ / Σe`: the reference's Cramer
//! quotients, rearranged. `t` is taken from the plane, `n·(p₀ − o) / n·d`,
//! with its own bound (see `plane_t`).
//!
//! **The bound.** Unlike the watertight test, the sheared coordinates are
//! computed in `f64` and their rounding is bounded rather than ignored.
//! With `u = 2⁻⁵³`: the relative vertex `fl(p − o)` carries one relative
//! rounding, each product of `x'' = d_z·x − dₓ·z` one more and the
//! difference one, so `|x̂'' − x''| ≤ γ₃ Xᵥ` where `Xᵥ = |d_z|·|x| + |dₓ|·|z|`
//! (likewise `Yᵥ`). Then
//!
//! ```text
//! |ê₀ − e₀| ≤ 8u·(X_b Y_c + Y_b X_c) + O(u²)
//! ```
//!
//! (`6u` from the perturbed inputs, `2u` from the two products and the
//! subtraction). The bound `2⁻⁴⁹ (X_b Y_c + Y_b X_c)`, computed in `f64`
//! from the rounded `Xᵥ`, `Yᵥ`, is `16u` times the sum: twice the true
//! bound. Nothing overflows or underflows out of the bound's reach: a
//! non-zero `Xᵥ` is at least `2⁻²⁹⁸` (a product of two non-zero `f32`
//! quantities) and below `2²⁶⁰`, so every product of two lies inside
//! `f64`'s normal range, and an underflowing product of cancelled
//! coordinates errs by at most `2⁻¹⁰⁷⁴`, far below the bound. A sign is
//! decided when the computed value is farther from 0 than the bound.
//!
//! **What escalates.** A ray whose edge functions are not all decided
//! (within about `10⁻¹⁵` of the triangle's size of an edge or a vertex, or
//! nearly parallel to its plane), whose `t` may be `≤ 0` or past `tmax`, or
//! whose `t` ball straddles an `f32` rounding boundary, is answered by the
//! exact rational test of the reference crate (feature `reference`;
//! without it, by the watertight test). A decided hit's `t` is correctly
//! rounded: the whole ball rounds to the one `f32`.
//!
//! **Which triangle.** Of two triangles whose correctly rounded `t` are
//! equal, the exact `t` decide (their balls when they are apart, exact
//! rationals when they overlap), and the smaller index in the file when
//! the exact `t` are equal ([`Nearest`](super::triangle::Nearest)).

use std::cmp::Ordering;

use glam::Vec3;

use super::triangle_kernels::{major_axis, TriangleHit};
use crate::geometry::Ray;
use crate::numeric::{next_up, Ball};

/// `2⁻⁴⁹`: the filter's relative error bound on an edge function (see the
/// module's documentation).
const FILTER: f64 = 1.0 / (1u64 << 49) as f64;

/// The `f64` pass's answer for one triangle.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Decided {
    /// A certain hit: `t` in `(0, tmax]`.
    Hit {
        /// `t` correctly rounded.
        t: f32,
        /// A ball holding the exact `t`.
        t_ball: Ball,
        /// The barycentrics (`eᵢ / Σe` in `f64`, rounded).
        b: [f32; 3],
    },
    /// A certain miss.
    Miss,
    /// The bound could not decide.
    Undecided,
}

/// The ray as the certified test reads it, computed once per ray: its
/// origin and direction in `f64` and the axis its direction is largest on.
/// The test computes the same values from the ray whether it is given
/// them or not.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Frame {
    o: glam::DVec3,
    d: glam::DVec3,
    axis: usize,
}

impl Frame {
    /// The frame of `ray`.
    pub(crate) fn new(ray: &Ray) -> Frame {
        Frame {
            o: ray.o.as_dvec3(),
            d: ray.d.as_dvec3(),
            axis: major_axis(ray.d),
        }
    }
}

/// The three edge functions as balls when they certainly share a sign;
/// else whether the ray certainly misses or cannot be decided.
#[inline]
fn edge_functions(f: &Frame, p: [Vec3; 3]) -> Result<[Ball; 3], Decided> {
    // the axes permuted so that the direction's largest component is the
    // third (a constant permutation per branch: no indexing at run time)
    match f.axis {
        0 => edges_in::<1, 2, 0>(f, p),
        1 => edges_in::<2, 0, 1>(f, p),
        _ => edges_in::<0, 1, 2>(f, p),
    }
}

/// [`edge_functions`] with the axes `KX`, `KY`, `KZ`.
#[inline(always)]
fn edges_in<const KX: usize, const KY: usize, const KZ: usize>(
    f: &Frame,
    p: [Vec3; 3],
) -> Result<[Ball; 3], Decided> {
    let (o, d) = (f.o, f.d);
    let (dx, dy, dz) = (d[KX], d[KY], d[KZ]);
    let (adx, ady, adz) = (dx.abs(), dy.abs(), dz.abs());
    // per vertex: x and y sheared and scaled by d_z (no division), and
    // their bounds X and Y: `fl(fl(d_z x) − fl(dₓ z))` errs by at most
    // γ₃ (|d_z x| + |dₓ z|)
    let shear = |q: Vec3| {
        let r = q.as_dvec3() - o;
        let (x, y, z) = (r[KX], r[KY], r[KZ]);
        let za = z.abs();
        Sheared {
            x: dz * x - dx * z,
            y: dz * y - dy * z,
            bx: adz * x.abs() + adx * za,
            by: adz * y.abs() + ady * za,
        }
    };
    let v = [shear(p[0]), shear(p[1]), shear(p[2])];
    let edge = |i: usize, j: usize| {
        let (a, b) = (&v[i], &v[j]);
        Ball {
            v: a.x * b.y - a.y * b.x,
            r: FILTER * (a.bx * b.by + a.by * b.bx),
        }
    };
    let (e0, e1) = (edge(1, 2), edge(2, 0));
    let (s0, s1) = (sign(e0), sign(e1));
    if matches!((s0, s1), (Some(x), Some(y)) if x != y) {
        return Err(Decided::Miss);
    }
    let e2 = edge(0, 1);
    let s = [s0, s1, sign(e2)];
    if s.contains(&Some(1.0)) && s.contains(&Some(-1.0)) {
        return Err(Decided::Miss);
    }
    if s.contains(&None) {
        return Err(Decided::Undecided);
    }
    Ok([e0, e1, e2])
}

/// The `f64` pass: decides the ray against the triangle `p` with the
/// forward error bounds, or says it cannot. `ray`'s direction should be
/// scaled as every mesh search scales it.
#[must_use]
pub(crate) fn decide(ray: &Ray, p: [Vec3; 3]) -> Decided {
    decide_in(ray, &Frame::new(ray), p)
}

/// [`decide`] with the ray's frame `f` given.
#[inline]
fn decide_in(ray: &Ray, f: &Frame, p: [Vec3; 3]) -> Decided {
    let e = match edge_functions(f, p) {
        Ok(e) => e,
        Err(d) => return d,
    };
    let Some(t_ball) = plane_t(f, p) else {
        return Decided::Undecided;
    };
    let tmax = f64::from(ray.tmax);
    let (lo, hi) = (t_ball.lo(), t_ball.hi());
    if hi <= 0.0 || lo > tmax {
        return Decided::Miss;
    }
    // NaN fails every comparison and stays undecided
    if !(lo > 0.0 && hi <= tmax) {
        return Decided::Undecided;
    }
    let t = lo as f32;
    if t != hi as f32 {
        return Decided::Undecided;
    }
    let det = e[0].v + e[1].v + e[2].v;
    Decided::Hit {
        t,
        t_ball,
        b: e.map(|x| (x.v / det) as f32),
    }
}

/// `t` where the ray crosses the triangle's plane, `n·(p₀ − o) / n·d` with
/// `n = (p₁ − p₀) × (p₂ − p₀)`, and a bound on its error: `None` when the
/// ray may be parallel to the plane. The edge functions give `t` too
/// (`Σ eᵢ zᵢ / (d_z Σe)`), but their errors are set by the vertices'
/// distance from the origin, which on a sliver seen from afar is `10⁷`
/// times its width: the bound would be wider than an `f32` ulp. The
/// plane's normal errs only by the edges' roundings.
///
/// The bound: each edge carries one rounding and each of `n`'s components
/// two more, so `|n̂ₖ − nₖ| ≤ γ₄ Nₖ` with `Nₖ = |e₁ᵢ e₂ⱼ| + |e₁ⱼ e₂ᵢ|`; the dot
/// products add at most `γ₄` more of `Σ Nₖ |aₖ|`, so `2⁻⁴⁹ N·|a|` and
/// `2⁻⁴⁹ N·|d|` bound the numerator's and the denominator's errors. The
/// quotient's radius is `(ε_num + |t|·ε_den) / (|den| − ε_den)` plus its own
/// rounding, all widened by `2⁻⁵⁰` relative for the roundings of the bound.
/// The quotient is taken as `num·(1/den)`, one division (two roundings,
/// `3u|t|` charged), and `1/(|den| − ε_den)` is bounded by
/// `|1/den|·(1 + 2x)`, `x = ε_den·|1/den|`, which holds for `x ≤ ½`
/// (`1/(1 − x) ≤ 1 + 2x` there); a ray with `x` above ½, nearly parallel
/// to the plane, is left undecided.
/// Every term is a product of at most three differences of `f32`, inside
/// `f64`'s normal range (see the module's documentation).
fn plane_t(f: &Frame, p: [Vec3; 3]) -> Option<Ball> {
    let p0 = p[0].as_dvec3();
    let (u, v) = (p[1].as_dvec3() - p0, p[2].as_dvec3() - p0);
    let n = u.cross(v);
    let (ua, va) = (u.abs(), v.abs());
    let big_n = glam::DVec3::new(
        ua.y * va.z + ua.z * va.y,
        ua.z * va.x + ua.x * va.z,
        ua.x * va.y + ua.y * va.x,
    );
    let a = p0 - f.o;
    let d = f.d;
    let (num, den) = (n.dot(a), n.dot(d));
    let (e_num, e_den) = (FILTER * big_n.dot(a.abs()), FILTER * big_n.dot(d.abs()));
    // one division: `t = num·(1/den)`, two roundings from `num/den`; and
    // `1/(|den| − ε_den) ≤ |1/den|·(1 + 2x)` for `x = ε_den/|den| ≤ ½`
    let inv = 1.0 / den;
    let x = e_den * inv.abs();
    if !(x <= 0.5) {
        return None;
    }
    let t = num * inv;
    let r = ((e_num + t.abs() * e_den) * inv.abs() * (1.0 + 2.0 * x) + 3.0 * U * t.abs())
        * (1.0 + 2.0 * FILTER);
    Some(Ball { v: t, r })
}

/// `2⁻⁵³`, the unit roundoff.
const U: f64 = f64::EPSILON / 2.0;

/// A vertex's `x` and `y` in the ray's sheared frame (see [`decide`]).
struct Sheared {
    x: f64,
    y: f64,
    /// `|d_z|·|x| + |dₓ|·|z|` before the shear: the scale of `x`'s error.
    bx: f64,
    /// The same for `y`.
    by: f64,
}

/// Sign of a ball: `Some(±1)` when certain, `None` when it holds 0.
#[inline]
fn sign(x: Ball) -> Option<f64> {
    if x.v > x.r {
        Some(1.0)
    } else if x.v < -x.r {
        Some(-1.0)
    } else {
        None
    }
}

/// The certified test of one triangle: `t` correctly rounded in
/// `(0, tmax]`, and the barycentrics (`eᵢ / Σe` in `f64`, or the exact ones
/// rounded when the ray escalated); `None` for a miss.
#[must_use]
pub(crate) fn intersect(ray: &Ray, p: [Vec3; 3]) -> Option<TriangleHit> {
    intersect_in(ray, &Frame::new(ray), p)
}

/// [`intersect`] with the ray's frame `f` given.
#[inline]
pub(crate) fn intersect_in(ray: &Ray, f: &Frame, p: [Vec3; 3]) -> Option<TriangleHit> {
    intersect_with_ball(ray, f, p).map(|(h, _)| h)
}

/// [`intersect_in`], and the ball of the plane's `t` where the bounds
/// decided the hit (for [`point_with`]; `None` where the exact test did).
#[inline]
pub(crate) fn intersect_with_ball(
    ray: &Ray,
    f: &Frame,
    p: [Vec3; 3],
) -> Option<(TriangleHit, Option<Ball>)> {
    match decide_in(ray, f, p) {
        Decided::Hit { t, b, t_ball } => Some((TriangleHit { t, b }, Some(t_ball))),
        Decided::Miss => None,
        Decided::Undecided => exact(ray, p).map(|x| (x.hit, None)),
    }
}

/// An exact answer: the hit and its correctly rounded point.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Exact {
    /// `t` and the barycentrics, correctly rounded.
    pub hit: TriangleHit,
    /// The point, correctly rounded.
    pub p: Vec3,
}

/// The reference crate's query for `ray` against the triangle `p`.
#[cfg(feature = "reference")]
fn query(ray: &Ray, p: [Vec3; 3]) -> ulpray_reference::TriangleQuery {
    ulpray_reference::TriangleQuery {
        o: ray.o.to_array(),
        d: ray.d.to_array(),
        tmax: ray.tmax,
        p: p.map(|v| v.to_array()),
        uv: None,
    }
}

/// The exact rational test (the reference crate's).
#[cfg(feature = "reference")]
pub(crate) fn exact(ray: &Ray, p: [Vec3; 3]) -> Option<Exact> {
    crate::shapes::note_certified_escalation();
    use ulpray_reference::{intersect_triangle, TriangleClass};
    let a = intersect_triangle(&query(ray, p)).ok()?;
    if !matches!(a.class, TriangleClass::Hit(_)) {
        return None;
    }
    let (t, b, pw) = (a.t?, a.b?, a.p?);
    Some(Exact {
        hit: TriangleHit {
            t: t.f32,
            b: b.map(|x| x.f32),
        },
        p: Vec3::new(pw[0].f32, pw[1].f32, pw[2].f32),
    })
}

/// Without the reference: the answer of the `f64` pass's values without
/// their bounds (the edge functions' signs as computed, the plane's `t`
/// as computed), its point from the barycentrics. Not exact: the last
/// step of the certified test is exact only with the reference.
#[cfg(not(feature = "reference"))]
pub(crate) fn exact(ray: &Ray, p: [Vec3; 3]) -> Option<Exact> {
    crate::shapes::note_certified_escalation();
    let f = Frame::new(ray);
    let e = edges_as_computed(&f, p)?;
    let t = plane_t(&f, p)?.v;
    let det = e[0] + e[1] + e[2];
    let hit = TriangleHit {
        t: t as f32,
        b: e.map(|x| (x / det) as f32),
    };
    let hit = super::triangle_kernels::checked(ray, hit)?;
    Some(Exact {
        hit,
        p: p[0] * hit.b[0] + p[1] * hit.b[1] + p[2] * hit.b[2],
    })
}

/// The `f64` pass's edge functions as computed, without their bounds,
/// when they share a sign (a miss otherwise): the fallback of [`exact`]
/// without the reference.
#[cfg(not(feature = "reference"))]
fn edges_as_computed(f: &Frame, p: [Vec3; 3]) -> Option<[f64; 3]> {
    let (o, d) = (f.o, f.d);
    let (kz, kx) = (f.axis, (f.axis + 1) % 3);
    let ky = (kx + 1) % 3;
    let v = p.map(|q| {
        let r = q.as_dvec3() - o;
        (d[kz] * r[kx] - d[kx] * r[kz], d[kz] * r[ky] - d[ky] * r[kz])
    });
    let edge = |i: usize, j: usize| v[i].0 * v[j].1 - v[i].1 * v[j].0;
    let e = [edge(1, 2), edge(2, 0), edge(0, 1)];
    let pos = e.iter().any(|&x| x > 0.0);
    let neg = e.iter().any(|&x| x < 0.0);
    (pos != neg).then_some(e)
}

/// The `t` at which `ray` crosses the plane of the triangle `p`, for a ray
/// the watertight test's edge functions put inside `p` whose `t` its `f32`
/// bound leaves within reach of 0 ([`super::triangle_kernels::Escalate`]):
/// `Some(t)` when `t` is in `(0, tmax]`, `None` when it is not. From the
/// plane's `t` ball in `f64` (see `plane_t`) when the ball decides, else
/// exactly by the reference (correctly rounded); a positive `t` below
/// `f32`'s range is the least positive `f32`.
#[must_use]
pub(crate) fn plane_crossing(ray: &Ray, p: [Vec3; 3]) -> Option<f32> {
    let tmax = f64::from(ray.tmax);
    if let Some(b) = plane_t(&Frame::new(ray), p) {
        let (lo, hi) = (b.lo(), b.hi());
        if hi <= 0.0 || lo > tmax {
            return None;
        }
        if lo > 0.0 && hi <= tmax {
            return Some(least_positive(b.v as f32));
        }
    }
    exact_plane_crossing(ray, p, tmax)
}

/// `t`, or the least positive `f32` where a positive `t` rounded to 0.
fn least_positive(t: f32) -> f32 {
    t.max(f32::from_bits(1))
}

/// [`plane_crossing`]'s exact step: the reference's rational `t`.
#[cfg(feature = "reference")]
fn exact_plane_crossing(ray: &Ray, p: [Vec3; 3], tmax: f64) -> Option<f32> {
    use std::cmp::Ordering::Greater;
    crate::shapes::note_certified_escalation();
    let t = ulpray_reference::triangle_plane_t(&query(ray, p)).ok()??;
    let in_range =
        t.cmp0() == Greater && (!tmax.is_finite() || t <= ulpray_reference::exact(ray.tmax)?);
    if !in_range {
        return None;
    }
    let r = ulpray_reference::correctly_rounded(&t).ok()?;
    Some(least_positive(r.f32))
}

/// [`plane_crossing`]'s last step without the reference: the plane's `t`
/// as computed in `f64`.
#[cfg(not(feature = "reference"))]
fn exact_plane_crossing(ray: &Ray, p: [Vec3; 3], tmax: f64) -> Option<f32> {
    let t = plane_t(&Frame::new(ray), p)?.v;
    (t > 0.0 && t <= tmax).then(|| least_positive(t as f32))
}

/// The hit point of a certified hit on `p` (decided or escalated), and a
/// per-axis bound on its distance from the exact point. Each coordinate of
/// `o + t·d` from the ball of the plane's `t`, when it rounds to one `f32`; for the others (a coordinate
/// near 0 far from the origin, such as a floor's height), the intersection
/// of that ball with the ball of `Σ bᵢ pᵢ` in ball arithmetic; the exact
/// point rounded when neither rounds to one `f32`.
///
/// `t_ball` is the plane's `t` ball where the search already computed it
/// for this ray and triangle ([`intersect_with_ball`]): the same ball, not
/// computed twice.
#[must_use]
pub(crate) fn point_with(ray: &Ray, p: [Vec3; 3], t_ball: Option<Ball>) -> Option<(Vec3, Vec3)> {
    let ulp = |x: Vec3| Vec3::from_array(x.to_array().map(|c| next_up(c.abs()) - c.abs()));
    // the plane's t ball holds the exact t of a hit however it was decided
    let f = Frame::new(ray);
    if let Some(t_ball) = t_ball.or_else(|| plane_t(&f, p)) {
        let mut out = [0.0f32; 3];
        let mut err = [0.0f32; 3];
        let mut weights: Option<[Ball; 3]> = None;
        let mut rounded = true;
        for k in 0..3 {
            let (o, d) = (f64::from(ray.o[k]), f64::from(ray.d[k]));
            let td = t_ball.v * d;
            let x = o + td;
            // the exact point is within |d|·r_t of o + t·d, which two
            // roundings move by at most u(|t·d| + |x|)
            let r = (d.abs() * t_ball.r + U * (td.abs() + x.abs())) * (1.0 + 2.0 * FILTER);
            let along = Ball { v: x, r };
            let (mut lo, mut hi) = (along.lo(), along.hi());
            let mut v = lo as f32;
            if v != hi as f32 {
                // the barycentric form, whose radius shrinks with the
                // vertices' coordinates (0 on a plane through 0)
                let b = match weights {
                    Some(b) => b,
                    None => match edge_functions(&f, p) {
                        Ok(e) => {
                            let det = e[0] + e[1] + e[2];
                            let b = e.map(|x| x / det);
                            weights = Some(b);
                            b
                        }
                        Err(_) => {
                            rounded = false;
                            break;
                        }
                    },
                };
                let by_weights = b[0] * Ball::exact(f64::from(p[0][k]))
                    + b[1] * Ball::exact(f64::from(p[1][k]))
                    + b[2] * Ball::exact(f64::from(p[2][k]));
                lo = lo.max(by_weights.lo());
                hi = hi.min(by_weights.hi());
                v = lo as f32;
                if v != hi as f32 {
                    rounded = false;
                    break;
                }
            }
            if !v.is_finite() {
                rounded = false;
                break;
            }
            out[k] = v;
            // |v − exact| is at most the farther end of the ball from v
            let far = (f64::from(v) - lo).max(hi - f64::from(v));
            err[k] = next_up(far as f32);
        }
        if rounded {
            return Some((Vec3::from_array(out), Vec3::from_array(err)));
        }
    }
    let e = exact(ray, p)?;
    Some((e.p, ulp(e.p)))
}

/// The exact order of the `t` at which `ray` meets the triangles `p` and
/// `q` (both hit): their balls when these are apart, exact rationals when
/// they overlap (without the reference, the balls' midpoints).
#[must_use]
pub(crate) fn order(ray: &Ray, p: [Vec3; 3], q: [Vec3; 3]) -> Ordering {
    let ball = |v: [Vec3; 3]| match decide(ray, v) {
        Decided::Hit { t_ball, .. } => Some(t_ball),
        Decided::Miss | Decided::Undecided => None,
    };
    if let (Some(x), Some(y)) = (ball(p), ball(q)) {
        if x.hi() < y.lo() {
            return Ordering::Less;
        }
        if y.hi() < x.lo() {
            return Ordering::Greater;
        }
    }
    exact_order(ray, p, q)
}

#[cfg(feature = "reference")]
fn exact_order(ray: &Ray, p: [Vec3; 3], q: [Vec3; 3]) -> Ordering {
    crate::shapes::note_certified_escalation();
    let t = |v: [Vec3; 3]| {
        ulpray_reference::intersect_triangle(&query(ray, v))
            .ok()
            .and_then(|a| a.t_exact)
    };
    match (t(p), t(q)) {
        (Some(x), Some(y)) => x.cmp(&y),
        _ => Ordering::Equal,
    }
}

#[cfg(not(feature = "reference"))]
fn exact_order(ray: &Ray, p: [Vec3; 3], q: [Vec3; 3]) -> Ordering {
    let t = |v: [Vec3; 3]| match decide(ray, v) {
        Decided::Hit { t_ball, .. } => t_ball.v,
        Decided::Miss | Decided::Undecided => f64::NAN,
    };
    t(p).partial_cmp(&t(q)).unwrap_or(Ordering::Equal)
}
