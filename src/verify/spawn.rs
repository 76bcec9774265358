//! Spawned rays and hit points at pbrt-v3's test ranges: its
//! reintersection test ported to every quadric, and its
//! `PartialSphere.Normal` test. Shapes have sizes `10^±4` (pbrt's `pExp(4)`),
//! rays start up to `10⁸` away (`pExp(8)`) and aim at a random point of the
//! shape's box, their direction normalized half the time.
//!
//! The reintersection test: from a hit, rays leave into the normal's
//! hemisphere (uniform directions, pbrt's `Faceforward`), their origin moved
//! off the surface by the hit's error bound
//! ([`spawn_ray`]), and must not hit the shape
//! again. Every quadric but the hyperboloid is part of the boundary of a
//! convex solid with its normal pointing out, so any hit is a self-hit. The
//! hyperboloid of one sheet is a saddle: a spawned ray may meet it again
//! elsewhere, and a hit counts as a self-hit when the reference finds none,
//! or one more than twice as far.

use glam::{DVec3, Vec3};

use super::catalog::Rng;
use super::shape_reference;
use crate::geometry::{build, spawn_ray, Ray, Transform};
use crate::shape::{Shape, ShapeCommon, ShapeId};
use crate::shapes::{Cone, Cylinder, Disk, Hyperboloid, Paraboloid, Quadric, Sphere, Surface};
use crate::Method;

/// The shapes of the reintersection test.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SpawnKind {
    /// A full sphere.
    Sphere,
    /// A sphere clipped in z and φ (half the time full in φ).
    PartialSphere,
    /// A cylinder, clipped in φ half the time.
    Cylinder,
    /// A disk or an annulus.
    Disk,
    /// A cone.
    Cone,
    /// A paraboloid, from its apex or cut above it.
    Paraboloid,
    /// A hyperboloid through two random points.
    Hyperboloid,
}

impl SpawnKind {
    /// Every kind.
    pub const ALL: [SpawnKind; 7] = [
        SpawnKind::Sphere,
        SpawnKind::PartialSphere,
        SpawnKind::Cylinder,
        SpawnKind::Disk,
        SpawnKind::Cone,
        SpawnKind::Paraboloid,
        SpawnKind::Hyperboloid,
    ];

    /// Its name in the docs.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            SpawnKind::Sphere => "sphere",
            SpawnKind::PartialSphere => "partial sphere",
            SpawnKind::Cylinder => "cylinder",
            SpawnKind::Disk => "disk",
            SpawnKind::Cone => "cone",
            SpawnKind::Paraboloid => "paraboloid",
            SpawnKind::Hyperboloid => "hyperboloid",
        }
    }
}

/// What one run of the reintersection test counted.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SpawnCounts {
    /// Rays spawned.
    pub spawned: usize,
    /// Spawned rays that hit their own shape where they must not.
    pub self_hits: usize,
    /// Spawned rays that met the (non-convex) shape again where the
    /// reference does too.
    pub elsewhere: usize,
}

/// pbrt's `pExp`: `10^x`, `x` uniform in `[−e, e]`.
fn p_exp(rng: &mut Rng, e: f64) -> f32 {
    rng.log_range(-e, e) as f32
}

fn signed_exp(rng: &mut Rng, e: f64) -> f32 {
    p_exp(rng, e) * rng.sign() as f32
}

fn phimax(rng: &mut Rng) -> f32 {
    if rng.unit() < 0.5 {
        360.0
    } else {
        rng.range(1.0, 360.0) as f32
    }
}

/// A random placement: a translation of up to `10⁴` on each axis, a
/// rotation about a random axis and a scale of 1/2 to 2 on each axis (an
/// affine map keeps a convex solid convex and its outward normal outward).
fn placement(rng: &mut Rng) -> Transform {
    loop {
        let t = DVec3::new(
            f64::from(signed_exp(rng, 4.0)),
            f64::from(signed_exp(rng, 4.0)),
            f64::from(signed_exp(rng, 4.0)),
        );
        let s = DVec3::new(
            rng.range(0.5, 2.0),
            rng.range(0.5, 2.0),
            rng.range(0.5, 2.0),
        );
        let Some(r) = build::rotate(rng.range(0.0, 360.0), rng.direction()) else {
            continue;
        };
        if let Ok(m) = Transform::from_f64(build::translate(t) * r * build::scale(s)) {
            return m;
        }
    }
}

fn wrap<S: Surface + 'static>(m: &Transform, s: S) -> Box<dyn Shape> {
    Box::new(Quadric::new(s, ShapeCommon::new(*m, false, ShapeId(0))))
}

/// A shape of `kind` at pbrt's ranges, in its object space or (`placed`)
/// under a random placement.
pub fn shape(kind: SpawnKind, placed: bool, rng: &mut Rng) -> Box<dyn Shape> {
    let m = if placed {
        placement(rng)
    } else {
        Transform::IDENTITY
    };
    loop {
        let r = p_exp(rng, 4.0);
        let built = match kind {
            SpawnKind::Sphere => Sphere::new(r, -r, r, 360.0).ok().map(|s| wrap(&m, s)),
            SpawnKind::PartialSphere => {
                let a = rng.range(-1.0, 1.0) as f32 * r;
                let b = rng.range(-1.0, 1.0) as f32 * r;
                Sphere::new(r, a.min(b), a.max(b), phimax(rng))
                    .ok()
                    .map(|s| wrap(&m, s))
            }
            SpawnKind::Cylinder => {
                let (a, b) = (signed_exp(rng, 4.0), signed_exp(rng, 4.0));
                Cylinder::new(r, a.min(b), a.max(b), phimax(rng))
                    .ok()
                    .map(|s| wrap(&m, s))
            }
            SpawnKind::Disk => {
                let h = signed_exp(rng, 4.0);
                let inner = if rng.unit() < 0.5 {
                    0.0
                } else {
                    r * rng.unit() as f32
                };
                Disk::new(h, r, inner, phimax(rng))
                    .ok()
                    .map(|s| wrap(&m, s))
            }
            SpawnKind::Cone => Cone::new(p_exp(rng, 4.0), r, phimax(rng))
                .ok()
                .map(|s| wrap(&m, s)),
            SpawnKind::Paraboloid => {
                let zmax = p_exp(rng, 4.0);
                let zmin = if rng.unit() < 0.5 {
                    0.0
                } else {
                    zmax * rng.unit() as f32
                };
                Paraboloid::new(r, zmin, zmax, phimax(rng))
                    .ok()
                    .map(|s| wrap(&m, s))
            }
            SpawnKind::Hyperboloid => {
                let mut p = || {
                    Vec3::new(
                        signed_exp(rng, 4.0),
                        signed_exp(rng, 4.0),
                        signed_exp(rng, 4.0),
                    )
                };
                let (p1, p2) = (p(), p());
                Hyperboloid::new(p1, p2, phimax(rng))
                    .ok()
                    .map(|s| wrap(&m, s))
            }
        };
        if let Some(s) = built {
            return s;
        }
    }
}

/// A ray at pbrt's ranges at the shape's box.
fn aimed_ray(s: &dyn Shape, rng: &mut Rng, signed: bool) -> Ray {
    let b = s.world_bound();
    let mut o = || {
        if signed {
            signed_exp(rng, 8.0)
        } else {
            p_exp(rng, 8.0)
        }
    };
    let o = Vec3::new(o(), o(), o());
    let u = Vec3::new(rng.unit() as f32, rng.unit() as f32, rng.unit() as f32);
    let target = b.min + (b.max - b.min) * u;
    let mut d = target - o;
    if rng.unit() < 0.5 {
        d = d.normalize();
    }
    Ray::new(o, d)
}

/// A uniform direction in the hemisphere of `n` (pbrt's `Faceforward`).
fn leaving(rng: &mut Rng, n: Vec3) -> Vec3 {
    let w = rng.direction().as_vec3();
    if w.dot(n) < 0.0 {
        -w
    } else {
        w
    }
}

/// The reintersection test: `hits` hits on shapes of `kind` (a new shape
/// and ray each, origins of either sign), `per_hit` rays spawned from each
/// (pbrt-v3 spawns 10⁴). With `offset` false the rays start at the hit
/// point itself, to show what the offset is for. Errors: a method that
/// gives no error bound, or the reference failing.
pub fn reintersect(
    kind: SpawnKind,
    placed: bool,
    method: Method,
    offset: bool,
    (hits, per_hit): (usize, usize),
    seed: u64,
) -> Result<SpawnCounts, String> {
    let mut rng = Rng::new(seed);
    let mut c = SpawnCounts::default();
    let mut found = 0;
    while found < hits {
        let s = shape(kind, placed, &mut rng);
        let Some(h) = s.intersect(&aimed_ray(s.as_ref(), &mut rng, true), method) else {
            continue;
        };
        found += 1;
        let err = s
            .spawn_error(&h)
            .ok_or_else(|| format!("{method} gives no error bound on a {}", kind.name()))?;
        let err = if offset { err } else { Vec3::ZERO };
        for _ in 0..per_hit {
            let w = leaving(&mut rng, h.dg.n);
            let r = spawn_ray(h.dg.p, err, h.dg.n, w);
            c.spawned += 1;
            let Some(h2) = s.intersect(&r, method) else {
                continue;
            };
            let selfhit = kind != SpawnKind::Hyperboloid
                || match shape_reference(s.as_ref(), &r).map_err(|e| e.to_string())? {
                    Some(exact) => f64::from(h2.t) < 0.5 * exact.t64,
                    None => true,
                };
            if selfhit {
                c.self_hits += 1;
            } else {
                c.elsewhere += 1;
            }
        }
    }
    Ok(c)
}

/// How many `f32` ulps `x` is from 1.
fn ulps_from_one(x: f32) -> u64 {
    (i64::from(x.to_bits() as i32) - i64::from(1f32.to_bits() as i32)).unsigned_abs()
}

/// pbrt-v3's `PartialSphere.Normal` at its ranges: `shapes` partial
/// spheres at the origin (radius, z range and φ as pbrt draws them),
/// `rays` rays each from positive origins; at every hit `|n̂·p̂|` must be 1
/// (the normal parallel to the point) within 4 ulps, gtest's
/// `EXPECT_FLOAT_EQ`, computed in `f32` as pbrt computes it. Returns the
/// hits and the largest distance from 1 in ulps.
#[must_use]
pub fn partial_sphere_normal(
    method: Method,
    shapes: usize,
    rays: usize,
    seed: u64,
) -> (usize, u64) {
    let mut rng = Rng::new(seed);
    let (mut hits, mut worst) = (0, 0);
    for _ in 0..shapes {
        let r = p_exp(&mut rng, 4.0);
        let mut z = || {
            if rng.unit() < 0.5 {
                None
            } else {
                Some(rng.range(-1.0, 1.0) as f32 * r)
            }
        };
        let (zmin, zmax) = (z().unwrap_or(-r), z().unwrap_or(r));
        let phimax = if rng.unit() < 0.5 {
            360.0
        } else {
            rng.range(0.0, 360.0) as f32
        };
        let Ok(sphere) = Sphere::new(r, zmin.min(zmax), zmin.max(zmax), phimax) else {
            continue;
        };
        let s = wrap(&Transform::IDENTITY, sphere);
        for _ in 0..rays {
            let Some(h) = s.intersect(&aimed_ray(s.as_ref(), &mut rng, false), method) else {
                continue;
            };
            hits += 1;
            let dot = h.dg.n.normalize().dot(h.dg.p.normalize()).abs();
            worst = worst.max(ulps_from_one(dot));
        }
    }
    (hits, worst)
}

/// The methods and settings the docs' reintersection table compares: the
/// default method from the hit point itself (no offset), then each method
/// with its error bound's offset.
pub const DOC_COLUMNS: [(Method, bool); 6] = [
    (Method::QForm, false),
    (Method::QForm, true),
    (Method::Textbook, true),
    (Method::F64QForm, true),
    (Method::Interval, true),
    (Method::Certified, true),
];

/// The figures of docs/precision-pitfalls.md for spawned rays and far hit
/// points.
#[derive(Clone, Debug)]
pub struct SpawnFigures {
    /// Hits per cell of the reintersection table.
    pub hits: usize,
    /// Rays spawned per hit.
    pub per_hit: usize,
    /// Per kind and placement, the counts of each of [`DOC_COLUMNS`].
    pub rows: Vec<(SpawnKind, bool, Vec<SpawnCounts>)>,
    /// `PartialSphere.Normal` per method: hits and the largest distance of
    /// `|n̂·p̂|` from 1 in ulps.
    pub normal: Vec<(Method, usize, u64)>,
}

/// Runs both tests for the docs: the reintersection table with `hits` ×
/// `per_hit` rays a cell (the seeds of tests/reintersect.rs), and
/// `PartialSphere.Normal` with 100 spheres × 10⁴ rays for the default
/// method, `f64-qform`, `interval` and `certified`.
pub fn doc_figures(hits: usize, per_hit: usize) -> Result<SpawnFigures, String> {
    let cells: Vec<(bool, usize, SpawnKind)> = [false, true]
        .into_iter()
        .flat_map(|placed| {
            SpawnKind::ALL
                .into_iter()
                .enumerate()
                .map(move |(i, k)| (placed, i, k))
        })
        .collect();
    let row = |&(placed, i, kind): &(bool, usize, SpawnKind)| {
        let seed = 100 + i as u64 + if placed { 50 } else { 0 };
        DOC_COLUMNS
            .iter()
            .map(|&(m, offset)| reintersect(kind, placed, m, offset, (hits, per_hit), seed))
            .collect::<Result<Vec<_>, _>>()
            .map(|counts| (kind, placed, counts))
    };
    #[cfg(feature = "parallel")]
    let rows = {
        use rayon::prelude::*;
        cells.par_iter().map(row).collect::<Result<Vec<_>, _>>()?
    };
    #[cfg(not(feature = "parallel"))]
    let rows = cells.iter().map(row).collect::<Result<Vec<_>, _>>()?;
    let normal = [
        Method::QForm,
        Method::F64QForm,
        Method::Interval,
        Method::Certified,
    ]
    .into_iter()
    .map(|m| {
        let (h, w) = partial_sphere_normal(m, 100, 10_000, 1);
        (m, h, w)
    })
    .collect();
    Ok(SpawnFigures {
        hits,
        per_hit,
        rows,
        normal,
    })
}

/// One row of [`far_point_figures`]: the quadric kind, the cases, and
/// (p99, max) in ulps for each of the four ways.
pub type FarPointRow = (super::catalog::Kind, usize, [(f64, f64); 4]);

/// The hit point of the `f64` method on the `far_origin` family, computed
/// the four ways of [`Quadric::f64_point_variants`], against the reference's
/// correctly rounded point: per quadric kind, the cases where both hit, and
/// for each way the p99 and the largest coordinate error in `f32` ulps.
pub fn far_point_figures(rays: usize, seed: u64) -> Result<Vec<FarPointRow>, String> {
    use super::catalog::{generate, Family, Kind};
    use crate::shape::ShapeKind;
    let mut out = Vec::new();
    for kind in Kind::QUADRICS {
        let mut errs: [Vec<f64>; 4] = Default::default();
        for case in generate(Family::FarOrigin, kind, rays, seed) {
            let got = match case.shape.kind() {
                ShapeKind::Quadric(q) => q.ops().f64_point_variants(&case.ray),
                ShapeKind::Refined(_)
                | ShapeKind::Surfels(_)
                | ShapeKind::Csg(_)
                | ShapeKind::Instance(_) => None,
            };
            let Some(ps) = got else { continue };
            let Some(exact) =
                shape_reference(case.shape.as_ref(), &case.ray).map_err(|e| e.to_string())?
            else {
                continue;
            };
            // the same root only (a disagreement is the report's to count)
            let t = f64::from(exact.hit.t);
            if case
                .shape
                .intersect(&case.ray, Method::F64QForm)
                .is_none_or(|h| (f64::from(h.t) - t).abs() > 1e-3 * t.abs())
            {
                continue;
            }
            let e = exact.hit.dg.p.to_array();
            for (v, p) in errs.iter_mut().zip(ps) {
                v.push(super::metrics::p_ulps(p, e));
            }
        }
        let n = errs[0].len();
        // the report's p99 and max, so that the figures read the same way
        let figs = errs.map(|v| {
            let s = super::report::Summary::of(v);
            (s.p99, s.max)
        });
        out.push((kind, n, figs));
    }
    Ok(out)
}
