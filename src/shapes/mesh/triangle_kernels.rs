//! The `f32` triangle kernels, one function per method: the lecture's
//! algebraic test, Cramer's rule, Möller–Trumbore, and the watertight test
//! of Woop, Benthin and Wald with its per-ray frame. Each gives `t` and the
//! barycentrics of three vertices, or `None`; [`super::triangle`] chooses
//! among them by method, and the certified test builds on the watertight one.

use glam::Vec3;

use crate::geometry::bounds::gamma;
use crate::geometry::Ray;

/// What a triangle test finds: `t` and the barycentric coordinates of the
/// hit (weights of `p0`, `p1`, `p2`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TriangleHit {
    /// The ray parameter.
    pub t: f32,
    /// Barycentric coordinates.
    pub b: [f32; 3],
}

/// `h` if its `t` is in `(0, tmax]` and it is finite: a method whose
/// arithmetic overflowed gives no hit rather than a NaN one.
#[inline]
pub(crate) fn checked(ray: &Ray, h: TriangleHit) -> Option<TriangleHit> {
    (h.t > 0.0 && h.t <= ray.tmax && h.t.is_finite() && h.b.iter().all(|b| b.is_finite()))
        .then_some(h)
}

/// The lecture's algebraic method: the plane `n·(x − p0) = 0`, then the
/// point inside each edge. Precision: `p = o + t d` carries the rounding of
/// `t`, and the inside tests are made on that rounded point, so points near
/// an edge can fall on either side: two triangles sharing the edge may both
/// miss (a crack) or both hit.
pub(crate) fn algebraic(ray: &Ray, p0: Vec3, p1: Vec3, p2: Vec3) -> Option<TriangleHit> {
    let n = (p1 - p0).cross(p2 - p0);
    match algebraic_with(ray, p0, p1, p2, n, n.dot(n)) {
        // n·n and the inside tests overflow f32 for coordinates past 10⁹:
        // then again with the unit normal (its length taken in f64)
        None if !n.dot(n).is_finite() => {
            let len = n.as_dvec3().length() as f32;
            if !(len > 0.0 && len.is_finite()) {
                return None;
            }
            let h = algebraic_with(ray, p0, p1, p2, n / len, 1.0)?;
            Some(TriangleHit {
                t: h.t,
                b: h.b.map(|b| b / len),
            })
        }
        h => h,
    }
}

/// The algebraic method with the normal `n` and the inside tests divided by
/// `area` (`n·n`, or 1 for a unit `n`, whose barycentrics the caller scales).
pub(crate) fn algebraic_with(
    ray: &Ray,
    p0: Vec3,
    p1: Vec3,
    p2: Vec3,
    n: Vec3,
    area: f32,
) -> Option<TriangleHit> {
    let denom = n.dot(ray.d);
    if denom == 0.0 || !area.is_finite() {
        return None;
    }
    let t = n.dot(p0 - ray.o) / denom;
    if !(t > 0.0 && t <= ray.tmax) {
        return None;
    }
    let p = ray.o + ray.d * t;
    let c0 = (p1 - p0).cross(p - p0).dot(n);
    let c1 = (p2 - p1).cross(p - p1).dot(n);
    let c2 = (p0 - p2).cross(p - p2).dot(n);
    if c0 < 0.0 || c1 < 0.0 || c2 < 0.0 {
        return None;
    }
    Some(TriangleHit {
        t,
        b: [c1 / area, c2 / area, c0 / area],
    })
}

pub(crate) fn det3(a: Vec3, b: Vec3, c: Vec3) -> f32 {
    a.dot(b.cross(c))
}

/// The parametric method: `[−d, e1, e2] (t, u, v)ᵀ = o − p0` by Cramer's rule,
/// four full 3×3 determinants.
pub(crate) fn cramer(ray: &Ray, p0: Vec3, p1: Vec3, p2: Vec3) -> Option<TriangleHit> {
    let (e1, e2, s) = (p1 - p0, p2 - p0, ray.o - p0);
    let md = -ray.d;
    let det = det3(md, e1, e2);
    if det == 0.0 {
        return None;
    }
    let t = det3(s, e1, e2) / det;
    let u = det3(md, s, e2) / det;
    let v = det3(md, e1, s) / det;
    if u < 0.0 || v < 0.0 || u + v > 1.0 {
        return None;
    }
    Some(TriangleHit {
        t,
        b: [1.0 - u - v, u, v],
    })
}

/// Möller–Trumbore (1997): the same system with shared cross products, one
/// division. No culling; a zero determinant (the ray in the plane) misses.
pub(crate) fn moller_trumbore(ray: &Ray, p0: Vec3, p1: Vec3, p2: Vec3) -> Option<TriangleHit> {
    let (e1, e2) = (p1 - p0, p2 - p0);
    let pv = ray.d.cross(e2);
    let det = e1.dot(pv);
    if det == 0.0 {
        return None;
    }
    let inv = 1.0 / det;
    let tv = ray.o - p0;
    let u = tv.dot(pv) * inv;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let qv = tv.cross(e1);
    let v = ray.d.dot(qv) * inv;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    let t = e2.dot(qv) * inv;
    Some(TriangleHit {
        t,
        b: [1.0 - u - v, u, v],
    })
}

pub(crate) fn permute(v: Vec3, x: usize, y: usize, z: usize) -> Vec3 {
    Vec3::new(v[x], v[y], v[z])
}

/// The watertight test's answer for one triangle: what its `f32` frame
/// decides, or what it leaves to a test that can decide.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Watertight {
    /// A hit, `t` certainly positive.
    Hit(TriangleHit),
    /// A miss: the edge functions have both signs, or `t` is certainly
    /// `≤ 0` or past `tmax`.
    Miss,
    /// A decision the frame cannot make.
    Escalate(Escalate),
}

/// What the watertight test leaves to a test that can decide it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Escalate {
    /// The edge functions put the ray inside (they decide it, so that the
    /// triangle's neighbours are decided the same way), but `t` is within
    /// its error bound of 0: its sign is decided exactly. `b` are the
    /// barycentrics from the edge functions.
    TSign {
        /// The barycentrics, `eᵢ / Σe`.
        b: [f32; 3],
    },
    /// The whole triangle goes to the exact test: its frame overflowed
    /// `f32` (a vertex's coordinate relative to the origin, or its shear,
    /// is infinite), or every edge function is 0 (the ray lies in the
    /// plane of the triangle as the frame rounds it, which the exact
    /// triangle need not).
    Whole,
}

/// The watertight test's frame of one ray, computed once for all the
/// triangles a search tests: the axes permuted so that `z` is the
/// direction's largest component, and the shear `(sx, sy, sz)`. The test
/// computes the same values per triangle whether it is given them or not.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Sheared {
    pub(crate) k: [usize; 3],
    pub(crate) sx: f32,
    pub(crate) sy: f32,
    pub(crate) sz: f32,
}

/// The axis of `d`'s largest component (on a tie the later axis, as
/// pbrt-v3's `MaxDimension`): the axis the triangle tests turn into their
/// `z`.
#[inline]
pub(crate) fn major_axis(d: Vec3) -> usize {
    let ad = d.abs();
    if ad.x > ad.y && ad.x > ad.z {
        0
    } else if ad.y > ad.z {
        1
    } else {
        2
    }
}

impl Sheared {
    pub(crate) fn new(ray: &Ray) -> Sheared {
        let kz = major_axis(ray.d);
        let kx = (kz + 1) % 3;
        let ky = (kx + 1) % 3;
        let d = permute(ray.d, kx, ky, kz);
        Sheared {
            k: [kx, ky, kz],
            sx: -d.x / d.z,
            sy: -d.y / d.z,
            sz: 1.0 / d.z,
        }
    }
}

/// The watertight test in the frame `s` of `ray` (see [`Sheared`]), of Woop, Benthin and Wald (2013), after pbrt-v3:
/// vertices moved to the ray's frame (origin at 0, the ray along +z after a
/// permutation and a shear), the three 2D edge functions, and a hit when
/// they share a sign.
///
/// The edge functions `x₁y₂ − y₁x₂` of the sheared `f32` coordinates are
/// computed in `f64`, where each product of two `f32` is exact, so
/// products that would overflow `f32` (coordinates near 10²⁰) or
/// underflow it (triangles of 10⁻²⁰) cannot turn a hit into a miss. Each
/// comes with a bound on its error against the exact edge function (see
/// `EDGE_REL`): the translation and the shear round, and near an edge,
/// or where the frame's rounding is as large as the triangle (a mesh
/// under a shear of 10⁷, a sliver seen end-on), they would decide the
/// sign. A sign within its bound of 0 is not decided in `f32`: the
/// triangle goes to the exact test. Every sign is then the exact one, so
/// both triangles on an edge are decided the same way and the test is
/// watertight. The determinant and `t` follow in `f64`, rounded once to
/// `f32`.
///
/// `t` must be certainly positive. When every vertex is ahead of the origin
/// by more than the rounding of its depth, it is: the hit's `t` is a convex
/// combination of the vertices' depths. Otherwise (a vertex behind the
/// origin or near it, as for a ray leaving a surface) `t` is certain when
/// it is farther from 0 than pbrt-v3's bound on its rounding error
/// (section 3.9.6), with the shear's error taken as `|sx|·max z` rather
/// than `max z`: pbrt-v3's form rejected every hit on a triangle 10⁻⁵
/// across seen from 5 away.
///
/// What the `f32` frame cannot decide is not a miss: it is answered as
/// [`Watertight::Escalate`] says, by the caller
/// ([`super::triangle::watertight_escalated`]).
///
/// The permutation of the axes is a constant, one version per axis the
/// ray's direction is largest on (indexing the axes at run time cost a
/// branch per coordinate).
#[inline]
pub(crate) fn watertight_in(ray: &Ray, s: &Sheared, p0: Vec3, p1: Vec3, p2: Vec3) -> Watertight {
    match s.k[2] {
        0 => watertight_axes::<1, 2, 0>(ray, s, p0, p1, p2),
        1 => watertight_axes::<2, 0, 1>(ray, s, p0, p1, p2),
        _ => watertight_axes::<0, 1, 2>(ray, s, p0, p1, p2),
    }
}

/// The watertight test's bound on an edge function's error against the
/// exact one (of the exact vertices, in the exactly sheared frame), first
/// order: `2⁻²¹` of `|x'_b|·Y_c + X_b·|y'_c| + |y'_b|·X_c + Y_b·|x'_c|`,
/// with `x'`, `y'` the computed sheared coordinates and `X = |x| + |sₓ|·|z|`
/// of the vertex relative to the origin (likewise `Y`); second order,
/// [`EDGE_SQ`].
///
/// With `u = 2⁻²⁴`: the relative vertex `fl(p − o)` errs by `u` of each
/// coordinate, the shear `fl(−dₓ/d_z)` by `u` of itself, so the sheared
/// `x' = fl(x + fl(sₓ z))` errs by at most `ε·X` with `ε = γ₄(1 + 2u)` (the
/// product and the sum one rounding each; `X` computed from the rounded
/// values, in `f64`). Writing the exact `x* = x' − δx`,
/// `x'_b y'_c − x*_b y*_c = x'_b δy_c + δx_b y'_c − δx_b δy_c`, which is at
/// most `ε(|x'_b| Y_c + X_b |y'_c|) + ε² X_b Y_c`; likewise the other
/// product, and the `f64` difference of the two exact products rounds by
/// `2⁻⁵³` of `|x'_b y'_c| + |y'_b x'_c|`, under `2⁻⁵³(1 + ε)` of the first
/// order sum. `ε` is under `4.01u`, so `2⁻²¹` (`8u`) covers the first
/// order twice over, with the rounding of the bound itself. The bound is
/// that of a triangle's own size: the coordinates' errors scale with the
/// distance (`X`), the edge functions with the distance times the size
/// (`|x'|` of a triangle the ray passes near), so a band of `2⁻²¹` of the
/// distance around each edge escalates, not one of the distance squared
/// over the size. A sign farther from 0 than its bound is the exact sign;
/// one that is not escalates, so that no decision the frame's rounding made
/// becomes a miss, and both triangles on an edge are decided the same way
/// (by the certain sign or by the exact test, which agree).
const EDGE_REL: f64 = 1.0 / (1u64 << 21) as f64;

/// The second-order part of the bound: `2⁻⁴³` of `X_b Y_c + Y_b X_c`,
/// twice `ε²` (under `16.1u²`, `2⁻⁴³·⁹`).
const EDGE_SQ: f64 = 1.0 / (1u64 << 43) as f64;

/// The absolute part of the bound, for coordinates that round in `f32`'s
/// subnormal range: each of the three operations of a sheared coordinate
/// errs by at most `2⁻¹⁵⁰` there, so an edge function by at most
/// `3·2⁻¹⁵⁰` times the other vertex's `|x'| + |y'|` (at most its `X + Y`
/// and a few ulps, per product) and their product; `2⁻¹⁴⁶` of the four
/// scales and `2⁻²⁹⁰` cover it.
const EDGE_ABS: f64 = 1.0 / (1u128 << 100) as f64 / (1u64 << 46) as f64;

/// The constant part of the absolute bound, `2⁻²⁹⁰`.
const EDGE_ABS2: f64 = EDGE_ABS * EDGE_ABS * (1u64 << 2) as f64;

/// [`watertight_in`] with the axes `KX, KY, KZ` (those of `s`).
#[inline(always)]
fn watertight_axes<const KX: usize, const KY: usize, const KZ: usize>(
    ray: &Ray,
    s: &Sheared,
    p0: Vec3,
    p1: Vec3,
    p2: Vec3,
) -> Watertight {
    let pm = |v: Vec3| {
        let a = v.to_array();
        Vec3::new(a[KX], a[KY], a[KZ])
    };
    let (mut a, mut b, mut c) = (pm(p0 - ray.o), pm(p1 - ray.o), pm(p2 - ray.o));
    let (sx, sy, sz) = (s.sx, s.sy, s.sz);
    // the depths before scaling, for the shear's error
    let max_z0 = f64::from(a.z.abs().max(b.z.abs()).max(c.z.abs()));
    // each vertex's X = |x| + |sx|·|z| and Y, the scale of its sheared
    // coordinates' rounding (see `EDGE_REL`)
    let (asx, asy) = (f64::from(sx.abs()), f64::from(sy.abs()));
    let scale = |v: Vec3| {
        let z = f64::from(v.z.abs());
        (
            f64::from(v.x.abs()) + asx * z,
            f64::from(v.y.abs()) + asy * z,
        )
    };
    let (sa, sb, sc) = (scale(a), scale(b), scale(c));
    for v in [&mut a, &mut b, &mut c] {
        v.x += sx * v.z;
        v.y += sy * v.z;
    }
    let f = |p: Vec3, q: Vec3| f64::from(p.x) * f64::from(q.y) - f64::from(p.y) * f64::from(q.x);
    let (e0, e1, e2) = (f(b, c), f(c, a), f(a, b));
    // products of finite f32 are finite in f64: an infinite or NaN sum
    // means an infinite sheared coordinate
    let det = e0 + e1 + e2;
    if !det.is_finite() {
        return Watertight::Escalate(Escalate::Whole);
    }
    // the bound of edge function (p, q): p's scales and sheared x, y, then q's
    let bound = |p: (f64, f64), pv: Vec3, q: (f64, f64), qv: Vec3| {
        let (px, py) = (f64::from(pv.x.abs()), f64::from(pv.y.abs()));
        let (qx, qy) = (f64::from(qv.x.abs()), f64::from(qv.y.abs()));
        EDGE_REL * (px * q.1 + p.0 * qy + py * q.0 + p.1 * qx)
            + EDGE_SQ * (p.0 * q.1 + p.1 * q.0)
            + EDGE_ABS * (p.0 + p.1 + q.0 + q.1)
            + EDGE_ABS2
    };
    let (r0, r1, r2) = (
        bound(sb, b, sc, c),
        bound(sc, c, sa, a),
        bound(sa, a, sb, b),
    );
    if (e0 < -r0 || e1 < -r1 || e2 < -r2) && (e0 > r0 || e1 > r1 || e2 > r2) {
        return Watertight::Miss;
    }
    // a sign the rounding of the frame may have changed (an edge function
    // that may be 0): the exact test decides this triangle
    if !(e0.abs() > r0 && e1.abs() > r1 && e2.abs() > r2) {
        return Watertight::Escalate(Escalate::Whole);
    }
    let z = [a.z * sz, b.z * sz, c.z * sz].map(f64::from);
    if !z.iter().all(|z| z.is_finite()) {
        return Watertight::Escalate(Escalate::Whole);
    }
    let t = (e0 * z[0] + e1 * z[1] + e2 * z[2]) / det;
    if t > f64::from(ray.tmax) {
        return Watertight::Miss;
    }
    let g = |n: i32| f64::from(gamma(n));
    let max_zt = z[0].abs().max(z[1].abs()).max(z[2].abs());
    let delta_z = g(3) * max_zt;
    let ahead = z[0].min(z[1]).min(z[2]) > delta_z;
    let bary = [(e0 / det) as f32, (e1 / det) as f32, (e2 / det) as f32];
    if !ahead {
        let max_xt = f64::from(a.x.abs().max(b.x.abs()).max(c.x.abs()));
        let max_yt = f64::from(a.y.abs().max(b.y.abs()).max(c.y.abs()));
        let delta_x = g(5) * (max_xt + f64::from(sx.abs()) * max_z0);
        let delta_y = g(5) * (max_yt + f64::from(sy.abs()) * max_z0);
        let delta_e = 2.0 * (delta_y * max_xt + delta_x * max_yt);
        let max_e = e0.abs().max(e1.abs()).max(e2.abs());
        let delta_t =
            3.0 * (g(3) * max_e * max_zt + delta_e * max_zt + delta_z * max_e) / det.abs();
        if t < -delta_t {
            return Watertight::Miss;
        }
        // NaN (a bound that overflowed) is not certain either
        if !(t > delta_t) {
            return Watertight::Escalate(Escalate::TSign { b: bary });
        }
    }
    let t32 = t as f32;
    if !(t32 > 0.0) {
        // a positive t below f32's range
        return Watertight::Escalate(Escalate::TSign { b: bary });
    }
    Watertight::Hit(TriangleHit { t: t32, b: bary })
}
