//! The certified method on a subdivision surface, against its exactly
//! refined mesh.
//!
//! Every method traces a subdivision surface's `f32` tessellation, refined
//! in `f32` as pbrt-v3 refines it, whose vertices lie a few ulps from the
//! exact subdivision of the control points; the reference judges the exact
//! one ([`super::exact`]). So that `certified` answers what the
//! reference answers there too (the same hit or miss and triangle, `t` and
//! the point correctly rounded), it searches the exact mesh: each vertex as
//! an `f64` ball holding its exact position (from the reference's rationals,
//! or its MPFR enclosures where a mask has a cosine), a BVH over the
//! triangles' boxes of those balls, and each triangle tested in `f64` ball
//! arithmetic ([`Ball`]): the three edge functions `d·(b × c)` (`a, b, c`
//! the vertices relative to the origin), `t = n·a / n·d` with
//! `n = (p₁ − p₀) × (p₂ − p₀)`, and the point `o + t·d`. Balls, not the
//! static level's a-priori bounds: a small triangle far from the origin
//! has edges `p₁ − p₀` that cancel, and only a running error sees that the
//! vertices, good to `2⁻⁵³` of themselves, give the differences to nearly
//! that too (the static level's `2⁻⁴⁰` of the magnitudes is far wider
//! there: a `t` bound on such a triangle can straddle an `f32` rounding).
//! A triangle the ray certainly misses by the static level's bounds (two
//! edge functions of opposite signs, the usual case) is left before any
//! ball is computed. Where a sign, the range of `t`, its rounding, the
//! order of two triangles' `t`, or the point's rounding cannot be decided,
//! the ray goes to the reference's exact search of the exact mesh. The
//! rest of the hit (normal, `(u, v)`, derivatives) is the `f32` triangle's
//! at the barycentrics.
//!
//! The exact mesh and its (8-wide) BVH are made once per refined mesh, by
//! the first certified ray that reaches it, and kept (two threads that
//! reach it at once may both make it; one is kept).

use std::sync::{Arc, RwLock, Weak};

use glam::Vec3;
use ulpray_reference::rug::float::Round;
use ulpray_reference::rug::Rational;

use super::exact::ExactMesh;
use crate::accel::{BuildItem, WideBvh8};
use crate::geometry::{Bounds3, Ray};
use crate::interaction::Hit;
use crate::method::Method;
use crate::numeric::{f32_up, Ball, Mag, Real};
use crate::shapes::mesh::reference::{mesh_reference_among, ExactVertices};
use crate::shapes::{MeshData, Triangle};

/// A subdivision surface's exact mesh ready for certified rays: each
/// vertex as `f64` balls, and a BVH over the triangles' boxes of them.
#[derive(Debug)]
struct ExactSearch {
    exact: Arc<ExactMesh>,
    balls: Vec<[Ball; 3]>,
    bvh: WideBvh8,
}

/// The `f64` ball of an exact rational: its nearest `f64` (as `rug` rounds
/// it) and the exact distance to it, rounded up.
fn rational_ball(r: &Rational) -> Ball {
    let v = r.to_f64();
    if !v.is_finite() {
        return Ball {
            v: 0.0,
            r: f64::INFINITY,
        };
    }
    let Some(at) = Rational::from_f64(v) else {
        return Ball {
            v: 0.0,
            r: f64::INFINITY,
        };
    };
    let gap = (r - at).abs();
    let mut rad = gap.to_f64() * (1.0 + f64::EPSILON);
    if gap != 0 && rad == 0.0 {
        rad = f64::from_bits(1);
    }
    Ball { v, r: rad }
}

/// The `f64` ball that holds an MPFR interval: its ends rounded outward,
/// the midpoint and the half-width, rounded up.
fn interval_ball(iv: &ulpray_reference::Iv) -> Ball {
    let (lo, hi) = (
        iv.lo.to_f64_round(Round::Down),
        iv.hi.to_f64_round(Round::Up),
    );
    if !(lo.is_finite() && hi.is_finite()) {
        return Ball {
            v: 0.0,
            r: f64::INFINITY,
        };
    }
    let v = lo + (hi - lo) * 0.5;
    let r = (hi - v).max(v - lo) * (1.0 + f64::EPSILON) + f64::from_bits(1);
    Ball { v, r }
}

impl ExactSearch {
    fn new(exact: Arc<ExactMesh>) -> ExactSearch {
        let balls: Vec<[Ball; 3]> = match &exact.world {
            ExactVertices::Rational(w) => {
                w.iter().map(|p| p.each_ref().map(rational_ball)).collect()
            }
            ExactVertices::Interval(w) => {
                w.iter().map(|p| p.each_ref().map(interval_ball)).collect()
            }
        };
        let data = &exact.data;
        let items: Vec<BuildItem> = data
            .tris
            .iter()
            .map(|t| {
                let (mut lo, mut hi) = (Vec3::INFINITY, Vec3::NEG_INFINITY);
                for &i in t {
                    let b = balls[i as usize].map(Ball::interval);
                    lo = lo.min(Vec3::from_array(b.map(|x| x.lo)));
                    hi = hi.max(Vec3::from_array(b.map(|x| x.hi)));
                }
                BuildItem {
                    bounds: Bounds3::new(lo, hi),
                    condition: 1.0,
                }
            })
            .collect();
        let bvh = WideBvh8::build(&items);
        ExactSearch { exact, balls, bvh }
    }

    /// The vertices of triangle `k`.
    fn vertices(&self, k: usize) -> [[Ball; 3]; 3] {
        self.exact.data.tris[k].map(|i| self.balls[i as usize])
    }
}

/// The exact search over `exact`, made once and kept while its mesh lives.
fn search_for(exact: &Arc<ExactMesh>) -> Arc<ExactSearch> {
    let data = &exact.data;
    type Cache = RwLock<Vec<(Weak<MeshData>, Arc<ExactSearch>)>>;
    static CACHE: Cache = RwLock::new(Vec::new());
    // every certified ray on the surface asks: a shared lock and pointer
    // comparisons (a live `Weak` at the same address is the same mesh)
    if let Ok(c) = CACHE.read() {
        let hit = c
            .iter()
            .find(|(w, _)| w.strong_count() > 0 && std::ptr::eq(w.as_ptr(), Arc::as_ptr(data)));
        if let Some((_, s)) = hit {
            return s.clone();
        }
    }
    let s = Arc::new(ExactSearch::new(exact.clone()));
    if let Ok(mut c) = CACHE.write() {
        c.retain(|(w, _)| w.strong_count() > 0);
        c.push((Arc::downgrade(data), s.clone()));
    }
    s
}

/// One triangle's answer on the static level.
enum Tri {
    Miss,
    Undecided,
    /// A certain hit: a ball holding the exact `t`, the edge functions.
    Hit(Ball, [f64; 3]),
}

fn sub<T: Real>(a: [T; 3], b: [T; 3]) -> [T; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn cross<T: Real>(a: [T; 3], b: [T; 3]) -> [T; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn dot<T: Real>(a: [T; 3], b: [T; 3]) -> T {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Whether the static level's bounds ([`Mag`]) show the ray certainly
/// misses the triangle `p`: two edge functions of certainly opposite
/// signs. The common case, at a fraction of the balls' cost; where the
/// bounds are too loose for it (a small triangle far from the origin
/// cancels in its edges) the balls decide.
fn misses_statically(o: [Ball; 3], d: [Ball; 3], p: [[Ball; 3]; 3]) -> bool {
    let m = |v: [Ball; 3]| v.map(Mag::input);
    let (o, d) = (m(o), m(d));
    let (a, b, c) = (sub(m(p[0]), o), sub(m(p[1]), o), sub(m(p[2]), o));
    let e = [
        dot(d, cross(b, c)),
        dot(d, cross(c, a)),
        dot(d, cross(a, b)),
    ];
    e.iter().any(|x| x.positive()) && e.iter().any(|x| x.negative())
}

/// The triangle `p` (exact vertices, as balls) against the ray `(o, d)`
/// up to `tmax`.
fn test(o: [Ball; 3], d: [Ball; 3], tmax: f64, p: [[Ball; 3]; 3]) -> Tri {
    if misses_statically(o, d, p) {
        return Tri::Miss;
    }
    let (a, b, c) = (sub(p[0], o), sub(p[1], o), sub(p[2], o));
    let e = [
        dot(d, cross(b, c)),
        dot(d, cross(c, a)),
        dot(d, cross(a, b)),
    ];
    let pos = e.map(|x| x.is_finite() && x.lo() > 0.0);
    let neg = e.map(|x| x.is_finite() && x.hi() < 0.0);
    if !(pos.iter().all(|&x| x) || neg.iter().all(|&x| x)) {
        // two edge functions of certainly opposite signs: outside
        return if pos.iter().any(|&x| x) && neg.iter().any(|&x| x) {
            Tri::Miss
        } else {
            Tri::Undecided
        };
    }
    let n = cross(sub(p[1], p[0]), sub(p[2], p[0]));
    let t = dot(n, a) / dot(n, d);
    if !t.is_finite() {
        return Tri::Undecided;
    }
    if t.hi() <= 0.0 || t.lo() > tmax {
        return Tri::Miss;
    }
    if t.lo() <= 0.0 || t.hi() > tmax {
        return Tri::Undecided;
    }
    Tri::Hit(t, e.map(|x| x.v))
}

/// The ray as balls (its `f32` origin and direction exact).
fn ray_balls(ray: &Ray) -> ([Ball; 3], [Ball; 3]) {
    (
        ray.o.to_array().map(Ball::of),
        ray.d.to_array().map(Ball::of),
    )
}

/// The certified nearest hit on a subdivision surface whose refined mesh
/// has the exact twin `exact` ([`super::exact`]): searched on the exact
/// mesh, the reference asked where the bounds cannot decide.
pub(crate) fn intersect(exact: &Arc<ExactMesh>, ray: &Ray) -> Option<Hit> {
    if exact.data.alpha_zero {
        return None;
    }
    let s = search_for(exact);
    match nearest(&s, ray) {
        Bounded::Decided(h) => h,
        Bounded::Undecided => escalate(&s, ray),
    }
}

/// The exact mesh's answer from the reference, for a ray the bounds could
/// not decide.
/// Only the triangles whose boxes (which hold the exact triangles) the
/// ray meets are asked. Where the reference cannot decide either, the
/// watertight answer on the refined mesh (as the quadrics' certified path
/// gives the `f64` one): an undecided ray is never made a miss.
fn escalate(s: &ExactSearch, ray: &Ray) -> Option<Hit> {
    crate::shapes::note_certified_escalation();
    let mut among = Vec::new();
    s.bvh.traverse(ray, |k, tmax| {
        among.push(k);
        Some(tmax)
    });
    match mesh_reference_among(&s.exact.data, Some(&s.exact.world), ray, among) {
        Ok(e) => e.map(|e| e.hit),
        Err(_) => crate::shapes::mesh::intersect_all(&s.exact.data, ray, Method::Watertight),
    }
}

/// What the bounds decided for a ray.
enum Bounded {
    /// The nearest hit, or a certain miss.
    Decided(Option<Hit>),
    /// Something could not be decided: the reference answers.
    Undecided,
}

/// The nearest hit decided on the bounds.
fn nearest(s: &ExactSearch, ray: &Ray) -> Bounded {
    let (o, d) = ray_balls(ray);
    let mut best: Option<(Ball, usize, [f64; 3])> = None;
    let mut undecided = false;
    s.bvh.traverse(ray, |k, tmax| {
        match test(o, d, f64::from(ray.tmax), s.vertices(k)) {
            Tri::Miss => {}
            Tri::Undecided => {
                undecided = true;
                return None;
            }
            Tri::Hit(t, e) => match best {
                Some((b, _, _)) if t.lo() > b.hi() => {}
                Some((b, _, _)) if t.hi() >= b.lo() => {
                    // two triangles whose exact `t` may be in either order
                    undecided = true;
                    return None;
                }
                _ => best = Some((t, k, e)),
            },
        }
        Some(best.map_or(tmax, |(b, _, _)| f32_up(b.hi()).min(tmax)))
    });
    if undecided {
        return Bounded::Undecided;
    }
    let Some((t, k, e)) = best else {
        return Bounded::Decided(None);
    };
    // `t` and every coordinate of the point must round to one `f32` each
    let (t32, hi32) = (t.lo() as f32, t.hi() as f32);
    if t32 != hi32 {
        return Bounded::Undecided;
    }
    let mut p = [0.0f32; 3];
    let mut err = [0.0f32; 3];
    for i in 0..3 {
        let b = o[i] + t * d[i];
        let (lo, hi) = (b.lo() as f32, b.hi() as f32);
        if lo != hi || !b.is_finite() {
            return Bounded::Undecided;
        }
        p[i] = lo;
        err[i] = f32_up((f64::from(lo) - b.v).abs() + b.r);
    }
    let data = &s.exact.data;
    let sum = e[0] + e[1] + e[2];
    let bary = e.map(|x| (x / sum) as f32);
    let mut dg = Triangle::new(Arc::clone(data), k as u32).geometry(bary);
    dg.p = Vec3::from_array(p);
    Bounded::Decided(Some(Hit {
        t: t32,
        dg,
        p_error: Some(Vec3::from_array(err)),
        barycentric: Some(bary),
    }))
}

/// Whether the ray hits the exact mesh `exact`.
pub(crate) fn intersect_p(exact: &Arc<ExactMesh>, ray: &Ray) -> bool {
    if exact.data.shadow_alpha_zero {
        return false;
    }
    let s = search_for(exact);
    let (o, d) = ray_balls(ray);
    let (mut hit, mut undecided) = (false, false);
    s.bvh.traverse(ray, |k, tmax| {
        match test(o, d, f64::from(ray.tmax), s.vertices(k)) {
            Tri::Miss => Some(tmax),
            Tri::Undecided => {
                undecided = true;
                Some(tmax)
            }
            Tri::Hit(..) => {
                hit = true;
                None
            }
        }
    });
    hit || (undecided && escalate(&s, ray).is_some())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Balls of rationals and of MPFR intervals hold their values; an
    /// `f64` is its own ball.
    #[test]
    fn the_vertex_balls_hold_the_exact_values() {
        // the ball's ends as exact rationals
        let ends = |b: Ball| {
            let (v, r) = (
                Rational::from_f64(b.v).unwrap(),
                Rational::from_f64(b.r).unwrap(),
            );
            (Rational::from(&v - &r), v + r)
        };
        let third = Rational::from((1, 3));
        let b = rational_ball(&third);
        let (lo, hi) = ends(b);
        assert!(lo <= third && third <= hi && b.r > 0.0 && b.r < 1e-16);
        let exact = rational_ball(&Rational::from((3, 4)));
        assert_eq!((exact.v, exact.r), (0.75, 0.0));
        let iv = ulpray_reference::Iv::rational(&third, 200);
        let c = interval_ball(&iv);
        let (lo, hi) = ends(c);
        assert!(lo <= third && third <= hi && c.r < 1e-16);
    }
}
