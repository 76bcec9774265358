//! Error metrics of one `f32` answer against the reference answer.

use glam::{DVec3, Vec3};
use ulpray_reference::{distance_to_surface, Answer, Classification, Root};

use crate::exact::query;
use crate::geometry::Ray;
use crate::interaction::Hit;
use crate::shape::Shape;

/// How the classification compares.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Verdict {
    /// Both miss, or both hit the same root.
    Agree,
    /// One hits, the other misses (`f32_hit` says which).
    HitVsMiss {
        /// Whether the `f32` path hit.
        f32_hit: bool,
    },
    /// Both hit, on different roots of the ray equation.
    WrongRoot,
    /// The `f32` path took a root the exact answer clips away (or hit where
    /// every exact root is clipped).
    WrongClip,
}

/// The measured error of one answer. The numeric errors are present when
/// both paths hit the same root.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measure {
    /// The classification verdict.
    pub verdict: Verdict,
    /// Whether the `f32` path hit.
    pub f32_hit: bool,
    /// Whether the exact answer hits.
    pub exact_hit: bool,
    /// `|t − t_exact|` in `f32` ulps at `t_exact`.
    pub t_ulps: Option<f64>,
    /// `|t − t_exact| / |t_exact|`.
    pub t_rel: Option<f64>,
    /// The hit point's distance from the exact surface over the shape's size
    /// (half the diagonal of its object-space box).
    pub p_dist: Option<f64>,
    /// The hit point's largest error over its three coordinates, each in
    /// `f32` ulps of the reference's correctly rounded coordinate.
    pub p_ulps: Option<f64>,
    /// The angle between the `f32` and the exact normal, radians.
    pub n_angle: Option<f64>,
}

/// The spacing of `f32` values at `x` (that of the `f32` nearest `x`).
#[must_use]
pub fn ulp_f32(x: f64) -> f64 {
    let a = (x.abs() as f32).min(f32::MAX);
    (crate::numeric::next_up(a) as f64 - a as f64).max(f32::from_bits(1) as f64)
}

/// Compares an `f32` answer with the reference answer for the same shape and ray.
#[must_use]
pub fn measure(shape: &dyn Shape, ray: &Ray, got: Option<&Hit>, exact: &Answer) -> Measure {
    let f32_hit = got.is_some();
    let exact_hit = matches!(exact.class, Classification::Hit { .. });
    let none = |verdict| Measure {
        verdict,
        f32_hit,
        exact_hit,
        t_ulps: None,
        t_rel: None,
        p_dist: None,
        p_ulps: None,
        n_angle: None,
    };
    let (h, class) = match (got, exact.class) {
        (None, Classification::Miss(_)) => return none(Verdict::Agree),
        (Some(_), Classification::Miss(ulpray_reference::Miss::Clipped)) => {
            return none(Verdict::WrongClip)
        }
        (Some(_), Classification::Miss(_)) => return none(Verdict::HitVsMiss { f32_hit: true }),
        (None, Classification::Hit { .. }) => return none(Verdict::HitVsMiss { f32_hit: false }),
        (Some(h), c) => (h, c),
    };
    let Classification::Hit { root, near_clipped } = class else {
        return none(Verdict::Agree);
    };
    // which exact root the f32 t is nearest to; a t that is the correct
    // rounding of the root the exact answer takes is that root, even where
    // the other root rounds to the same f32 (two roots closer than an ulp)
    let took = match exact.roots {
        _ if exact.hit.as_ref().is_some_and(|e| e.t.f32 == h.t) => root,
        [Some(a), Some(b)] => {
            if (h.t as f64 - a.f64).abs() <= (h.t as f64 - b.f64).abs() {
                Root::Near
            } else {
                Root::Far
            }
        }
        _ => Root::Near,
    };
    if took != root {
        return none(if near_clipped && took == Root::Near {
            Verdict::WrongClip
        } else {
            Verdict::WrongRoot
        });
    }
    let Some(e) = exact.hit else {
        return none(Verdict::Agree);
    };
    let te = e.t.f64;
    let dt = (h.t as f64 - te).abs();
    let size = {
        // in f64: a tiny shape's diagonal underflows in f32
        let b = shape.object_bound();
        ((b.max.as_dvec3() - b.min.as_dvec3()).length() * 0.5).max(f64::MIN_POSITIVE)
    };
    let p_dist = query(shape, ray)
        .and_then(|q| distance_to_surface(&q.shape, &q.object_to_world, h.dg.p.to_array()).ok())
        .map(|d| d / size);
    let ne = DVec3::new(e.n[0].f64, e.n[1].f64, e.n[2].f64);
    Measure {
        verdict: Verdict::Agree,
        f32_hit,
        exact_hit,
        t_ulps: Some(dt / ulp_f32(te)),
        t_rel: Some(if te != 0.0 { dt / te.abs() } else { dt }),
        p_dist,
        p_ulps: Some(p_ulps(h.dg.p, [e.p[0].f32, e.p[1].f32, e.p[2].f32])),
        n_angle: Some(angle(h.dg.n, ne)),
    }
}

/// The largest of `|p_i − e_i|` in ulps of `e_i`, for the correctly
/// rounded exact point `e`: 0 where `p` is the correct rounding.
pub(crate) fn p_ulps(p: glam::Vec3, e: [f32; 3]) -> f64 {
    (0..3)
        .map(|i| (f64::from(p[i]) - f64::from(e[i])).abs() / ulp_f32(f64::from(e[i])))
        .fold(0.0, f64::max)
}

/// The angle between two directions, by `atan2(|a × b|, a · b)` (accurate
/// for small angles, where `acos` of the dot product is not).
fn angle(a: Vec3, b: DVec3) -> f64 {
    let a = a.as_dvec3();
    a.cross(b).length().atan2(a.dot(b))
}

/// Compares an `f32` answer on a mesh with the exact nearest hit: a
/// different triangle counts as [`Verdict::WrongRoot`] (the wrong primitive);
/// the hit point's distance is from the plane of the exact triangle.
#[must_use]
pub fn measure_mesh(
    shape: &dyn Shape,
    got: Option<&Hit>,
    exact: Option<&super::ExactHit>,
) -> Measure {
    let none = |verdict, f32_hit, exact_hit| Measure {
        verdict,
        f32_hit,
        exact_hit,
        t_ulps: None,
        t_rel: None,
        p_dist: None,
        p_ulps: None,
        n_angle: None,
    };
    let (h, e) = match (got, exact) {
        (None, None) => return none(Verdict::Agree, false, false),
        (Some(_), None) => return none(Verdict::HitVsMiss { f32_hit: true }, true, false),
        (None, Some(_)) => return none(Verdict::HitVsMiss { f32_hit: false }, false, true),
        (Some(h), Some(e)) => (h, e),
    };
    if h.dg.prim != e.hit.dg.prim {
        return none(Verdict::WrongRoot, true, true);
    }
    let te = e.t64;
    let dt = (h.t as f64 - te).abs();
    let b = shape.world_bound();
    let size = ((b.max.as_dvec3() - b.min.as_dvec3()).length() * 0.5).max(f64::MIN_POSITIVE);
    // the exact triangle's plane, through its exact (f32) vertices, in f64
    let mesh = match crate::exact::judge(shape) {
        Ok(crate::exact::Judge::Mesh(data)) => Some(data),
        Ok(crate::exact::Judge::ExactMesh(e)) => Some(e.data.clone()),
        Ok(
            crate::exact::Judge::Quadric(_)
            | crate::exact::Judge::Shapes(_)
            | crate::exact::Judge::Surfels(_)
            | crate::exact::Judge::Csg(_),
        )
        | Err(_) => None,
    };
    let p_dist = mesh.and_then(|data| {
        let k = data.file_index.iter().position(|&f| f == e.hit.dg.prim)?;
        let t = data.tris[k];
        let (a, b, c) = (
            data.p[t[0] as usize].as_dvec3(),
            data.p[t[1] as usize].as_dvec3(),
            data.p[t[2] as usize].as_dvec3(),
        );
        let n = (b - a).cross(c - a);
        let len = n.length();
        (len > 0.0).then(|| (h.dg.p.as_dvec3() - a).dot(n).abs() / len / size)
    });
    let en = e.hit.dg.n.as_dvec3();
    Measure {
        verdict: Verdict::Agree,
        f32_hit: true,
        exact_hit: true,
        t_ulps: Some(dt / ulp_f32(te)),
        t_rel: Some(if te != 0.0 { dt / te.abs() } else { dt }),
        p_dist,
        p_ulps: Some(p_ulps(h.dg.p, e.hit.dg.p.to_array())),
        n_angle: Some(angle(h.dg.n, en).min(angle(-h.dg.n, en))),
    }
}
