//! Point-sampled geometry (an extension): surfels, oriented discs with a
//! radius, stored once as shared arrays (not a shape object a point) and
//! traced through their own BVH.
//!
//! `Shape "surfels"` takes the points from a PLY file (`"string filename"`,
//! vertex properties `x y z nx ny nz` and an optional `radius`) or inline
//! (`"point P"`, `"normal N"`), with `"float radius"` for every point that
//! has none of its own. The points are moved to world space once; the
//! transform must be a similarity (a disc under a non-uniform scale is an
//! ellipse, which a surfel is not), and scales the radii.

use std::sync::{Arc, OnceLock};

use glam::{Mat3, Vec3};

use super::{Shape, ShapeCommon, ShapeError, ShapeKind, ShapeSite};
use crate::accel::{BuildItem, WideBvh8};
use crate::geometry::bounds::gamma;
use crate::geometry::{Bounds3, Ray};
use crate::interaction::{DifferentialGeometry, Hit};
use crate::method::Method;
use crate::params::{ParamSet, SceneError};

/// The surfels in world space.
#[derive(Debug)]
pub struct SurfelData {
    /// Centres.
    pub p: Vec<Vec3>,
    /// Unit normals.
    pub n: Vec<Vec3>,
    /// Radii: one for every surfel, or one each.
    pub r: Radii,
}

/// The radii of a point cloud.
#[derive(Clone, Debug, PartialEq)]
pub enum Radii {
    /// Every surfel's.
    One(f32),
    /// One a surfel.
    Each(Vec<f32>),
}

impl SurfelData {
    /// Surfel `i`'s radius.
    #[must_use]
    #[inline]
    pub fn radius(&self, i: usize) -> f32 {
        match &self.r {
            Radii::One(r) => *r,
            Radii::Each(r) => r[i],
        }
    }

    /// How many surfels.
    #[must_use]
    pub fn len(&self) -> usize {
        self.p.len()
    }

    /// Whether there are none.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.p.is_empty()
    }

    /// The reference's question for `ray` and surfel `i`: their `f32`
    /// numbers.
    #[cfg(feature = "reference")]
    #[must_use]
    pub fn disc_query(&self, ray: &Ray, i: usize) -> ulpray_reference::DiscQuery {
        ulpray_reference::DiscQuery {
            o: ray.o.to_array(),
            d: ray.d.to_array(),
            tmax: ray.tmax,
            c: self.p[i].to_array(),
            n: self.n[i].to_array(),
            r: self.radius(i),
        }
    }

    /// The bytes its arrays take.
    #[must_use]
    pub fn memory_bytes(&self) -> usize {
        let r = match &self.r {
            Radii::One(_) => 0,
            Radii::Each(r) => r.capacity() * 4,
        };
        (self.p.capacity() + self.n.capacity()) * 12 + r
    }

    /// Surfel `i`'s box: its centre ± `r·√(1 − n_k²)` on axis `k` (the
    /// disc's extent), grown by `γ₃` of its magnitude for the rounding of
    /// the square root and the products.
    #[must_use]
    pub fn bounds(&self, i: usize) -> Bounds3 {
        let (c, n, r) = (self.p[i], self.n[i], self.radius(i));
        let e = (Vec3::ONE - n * n).max(Vec3::ZERO);
        let e = Vec3::new(e.x.sqrt(), e.y.sqrt(), e.z.sqrt()) * r;
        let pad = (c.abs() + e) * gamma(3) + Vec3::splat(f32::MIN_POSITIVE);
        Bounds3::new(c - e - pad, c + e + pad)
    }
}

/// A ray against surfel `(c, n, r)` in `f32`: the plane crossing
/// `t = ((c − o)·n)/(d·n)`, in `(0, tmax]`, then `|o + t·d − c|² ≤ r²`.
///
/// Precision: `t` carries the rounding of two dot products, and the
/// numerator cancels when the origin is near the disc's plane (a ray
/// leaving a surfel), the denominator when the ray grazes it; the rim is
/// decided by an `f32` comparison of `|x − c|²` with `r²`, so a ray within
/// a few ulps of the rim may go either way (the certified method decides it
/// exactly). A ray in the disc's plane (`d·n = 0`) misses.
#[must_use]
#[inline]
pub fn hit_disc(ray: &Ray, c: Vec3, n: Vec3, r: f32) -> Option<f32> {
    let denom = ray.d.dot(n);
    if denom == 0.0 || !denom.is_finite() {
        return None;
    }
    let t = (c - ray.o).dot(n) / denom;
    if !(t > 0.0 && t <= ray.tmax) {
        return None;
    }
    let x = ray.o + ray.d * t;
    ((x - c).length_squared() <= r * r).then_some(t)
}

/// A bound, per axis, on how far the `f32` point `o + t·d` of a disc hit is
/// from the exact crossing of the disc's plane: the rounding of `t`
/// (`γ₃` on each of the two dot products' terms and on `c − o`, the
/// quotient's own half ulp) carried along `d`, plus `γ₂` of `|o| + |t·d|`
/// for forming the point.
fn point_error(ray: &Ray, c: Vec3, n: Vec3, t: f32) -> Vec3 {
    let co = (c - ray.o).abs() + (c.abs() + ray.o.abs()) * gamma(1);
    let num = co.dot(n.abs());
    let den = ray.d.dot(n).abs();
    let dt = gamma(4) * (num + t.abs() * ray.d.abs().dot(n.abs())) / den + gamma(1) * t.abs();
    ray.d.abs() * dt + (ray.o.abs() + (ray.d * t).abs()) * gamma(2)
}

/// `Shape "surfels"`: a point cloud of oriented discs (see the module).
#[derive(Debug)]
pub struct Surfels {
    common: ShapeCommon,
    data: Arc<SurfelData>,
    bound: Bounds3,
    bvh: OnceLock<WideBvh8>,
}

/// The similarity scale of a linear part: `Some(s)` when its columns are
/// orthogonal and of one length `s` within `10⁻⁵`.
fn similarity_scale(m: Mat3) -> Option<f32> {
    let cols = [m.x_axis, m.y_axis, m.z_axis];
    let s = cols.map(Vec3::length);
    let k = s[0];
    let tol = 1e-5 * k;
    let same = s.iter().all(|&x| (x - k).abs() <= tol);
    let orthogonal = (0..3).all(|i| cols[i].dot(cols[(i + 1) % 3]).abs() <= tol * k);
    (k > 0.0 && k.is_finite() && same && orthogonal).then_some(k)
}

impl Surfels {
    /// A cloud of surfels at object-space centres `p` with normals `n`
    /// (normalized here) and radii `r`, placed by `common`. Errors: no
    /// point, counts that differ, a value that is not finite, a zero normal,
    /// a radius that is not positive, a transform that is not a similarity.
    pub fn new(
        p: &[Vec3],
        n: &[Vec3],
        r: Radii,
        common: ShapeCommon,
    ) -> Result<Surfels, ShapeError> {
        let bad = |reason: String| ShapeError::Invalid {
            shape: "surfels",
            reason,
        };
        if p.is_empty() {
            return Err(bad("no points".into()));
        }
        if n.len() != p.len() {
            return Err(bad(format!("{} normals for {} points", n.len(), p.len())));
        }
        match &r {
            Radii::One(x) if !(*x > 0.0 && x.is_finite()) => {
                return Err(bad(format!("the radius is {x}: it must be positive")))
            }
            Radii::Each(v) if v.len() != p.len() => {
                return Err(bad(format!("{} radii for {} points", v.len(), p.len())))
            }
            Radii::Each(v) => {
                if let Some(i) = v.iter().position(|x| !(*x > 0.0 && x.is_finite())) {
                    return Err(bad(format!(
                        "point {i}'s radius is {}: it must be positive",
                        v[i]
                    )));
                }
            }
            Radii::One(_) => {}
        }
        if let Some(i) = p
            .iter()
            .zip(n)
            .position(|(a, b)| !a.is_finite() || !b.is_finite())
        {
            return Err(bad(format!("point {i} is not finite")));
        }
        if let Some(i) = n.iter().position(|&v| v == Vec3::ZERO) {
            return Err(bad(format!("point {i}'s normal is zero")));
        }
        let o2w = common.object_to_world;
        let k = similarity_scale(Mat3::from_mat4(*o2w.matrix())).ok_or_else(|| {
            bad("the transform is not a similarity: a disc under a non-uniform scale or a shear is an ellipse".into())
        })?;
        let wp: Vec<Vec3> = p.iter().map(|&x| o2w.point(x)).collect();
        let flip = if common.flips_normal() { -1.0 } else { 1.0 };
        let wn: Vec<Vec3> = n
            .iter()
            .map(|&x| crate::interaction::unit(o2w.normal(x)) * flip)
            .collect();
        let r = match r {
            Radii::One(x) => Radii::One(x * k),
            Radii::Each(v) => Radii::Each(v.into_iter().map(|x| x * k).collect()),
        };
        // the radii as the transform leaves them: a radius of 3.4e38 under
        // Scale 2 is infinite, one of 1e-30 under Scale 1e-20 is 0
        let world_radius = |x: f32| x > 0.0 && x.is_finite();
        let bad_radius = match &r {
            Radii::One(x) => (!world_radius(*x)).then_some((None, *x)),
            Radii::Each(v) => v
                .iter()
                .position(|&x| !world_radius(x))
                .map(|i| (Some(i), v[i])),
        };
        if let Some((i, x)) = bad_radius {
            let whose = i.map_or("the radius".to_string(), |i| format!("point {i}'s radius"));
            return Err(bad(format!(
                "{whose} is {x} once transformed (the transform scales it by {k}): it must be finite and positive"
            )));
        }
        if let Some(i) = wp
            .iter()
            .zip(&wn)
            .position(|(a, b)| !a.is_finite() || *b == Vec3::ZERO)
        {
            return Err(bad(format!("point {i} is not finite once transformed")));
        }
        let data = SurfelData { p: wp, n: wn, r };
        if let Some(i) = (0..data.len()).find(|&i| {
            let b = data.bounds(i);
            !(b.min.is_finite() && b.max.is_finite())
        }) {
            return Err(bad(format!(
                "point {i}'s disc reaches past the range of f32 once transformed"
            )));
        }
        let bound = (0..data.len()).fold(Bounds3::EMPTY, |b, i| b.union(&data.bounds(i)));
        Ok(Surfels {
            common,
            data: Arc::new(data),
            bound,
            bvh: OnceLock::new(),
        })
    }

    /// `Shape "surfels"` from `"string filename"` (a PLY point cloud) or
    /// `"point P"` and `"normal N"`, and `"float radius"` (every point's,
    /// unless the file gives each its own).
    pub fn from_params(set: &ParamSet, site: &mut ShapeSite) -> Result<Arc<dyn Shape>, SceneError> {
        let radius = set.float("radius", f32::NAN)?;
        let (p, n, radii) = match set.string("filename")? {
            Some(name) => {
                let floc = set.loc_of("filename").unwrap_or(site.loc);
                let path = site.dir_of(floc).join(&name);
                let cloud = read_cloud(&path).map_err(|e| {
                    SceneError::at(floc, format!("surfels '{}': {e}", path.display()))
                })?;
                (cloud.p, cloud.n, cloud.radius)
            }
            None => {
                let p = set.vec3s("P", &["point3"])?.ok_or_else(|| {
                    site.err("Shape \"surfels\" needs \"string filename\" or \"point P\"")
                })?;
                let n = set.vec3s("N", &["normal3"])?.ok_or_else(|| {
                    site.err("Shape \"surfels\" needs \"normal N\" with \"point P\"")
                })?;
                (p, n, None)
            }
        };
        let r =
            match radii {
                Some(v) if radius.is_nan() => Radii::Each(v),
                Some(_) | None if !radius.is_nan() => Radii::One(radius),
                _ => return Err(site.err(
                    "Shape \"surfels\" needs \"float radius\" (its points give none of their own)",
                )),
            };
        let s = Surfels::new(&p, &n, r, site.common).map_err(|e| {
            // a bad radius is the parameter's error; the others the directive's
            if matches!(&e, ShapeError::Invalid { reason, .. } if reason.contains("radius")) {
                site.error_in(set, "radius", e)
            } else {
                site.error(e)
            }
        })?;
        Ok(Arc::new(s))
    }

    /// The surfels, in world space.
    #[must_use]
    pub fn data(&self) -> &Arc<SurfelData> {
        &self.data
    }

    /// The BVH over the surfels' boxes, built on first use.
    pub fn bvh(&self) -> &WideBvh8 {
        self.bvh.get_or_init(|| {
            let items: Vec<BuildItem> = (0..self.data.len())
                .map(|i| BuildItem {
                    bounds: self.data.bounds(i),
                    condition: 1.0,
                })
                .collect();
            WideBvh8::build(&items)
        })
    }

    /// The differential geometry of a hit on surfel `i` at `p`: the disc's
    /// normal, `(u, v)` the offset from the centre in radii along a frame
    /// about the normal.
    #[must_use]
    pub fn geometry(&self, i: usize, p: Vec3) -> DifferentialGeometry {
        let (c, n, r) = (self.data.p[i], self.data.n[i], self.data.radius(i));
        let (s, t) = crate::geometry::coordinate_system(n);
        let off = p - c;
        DifferentialGeometry {
            p,
            u: off.dot(s) / r,
            v: off.dot(t) / r,
            dpdu: s * r,
            dpdv: t * r,
            n,
            dndu: Vec3::ZERO,
            dndv: Vec3::ZERO,
            shape: self.common.id,
            prim: i as u32,
        }
    }

    /// The nearest surfel hit (the smaller index on ties): its index, `t`,
    /// and the point where the method computes it correctly rounded.
    fn nearest(&self, ray: &Ray, method: Method) -> Option<(usize, f32, Option<Vec3>)> {
        #[cfg(feature = "reference")]
        if method == Method::Certified {
            return self.nearest_exact(ray);
        }
        let _ = method;
        let d = &self.data;
        let mut best: Option<(usize, f32)> = None;
        self.bvh().traverse(ray, |i, tmax| {
            if let Some(t) = hit_disc(ray, d.p[i], d.n[i], d.radius(i)) {
                if best.is_none_or(|(bi, bt)| t < bt || (t == bt && i < bi)) {
                    best = Some((i, t));
                }
            }
            Some(best.map_or(tmax, |b| b.1))
        });
        best.map(|(i, t)| (i, t, None))
    }

    /// The certified method: every surfel whose box the ray meets answered
    /// exactly (the reference's disc), the nearest by exact `t`; `t`
    /// and the point correctly rounded.
    #[cfg(feature = "reference")]
    fn nearest_exact(&self, ray: &Ray) -> Option<(usize, f32, Option<Vec3>)> {
        use ulpray_reference::rug::Rational;
        let d = &self.data;
        let mut best: Option<(usize, Rational, f32, Vec3)> = None;
        self.bvh().traverse(ray, |i, tmax| {
            // every disc the ray reaches is a question to the reference
            super::note_certified_escalation();
            let q = d.disc_query(ray, i);
            if let Ok(ulpray_reference::DiscAnswer {
                t_exact: Some(t),
                t: Some(rt),
                p: Some(p),
                ..
            }) = ulpray_reference::intersect_disc(&q)
            {
                let better = best
                    .as_ref()
                    .is_none_or(|(bi, bt, _, _)| t < *bt || (t == *bt && i < *bi));
                if better {
                    best = Some((i, t, rt.f32, Vec3::new(p[0].f32, p[1].f32, p[2].f32)));
                }
            }
            // boxes beyond the next f32 after the best t cannot hold a nearer hit
            Some(best.as_ref().map_or(tmax, |b| crate::numeric::next_up(b.2)))
        });
        best.map(|(i, _, t, p)| (i, t, Some(p)))
    }
}

/// The mean spacing of `n` points on the unit sphere ([`sphere_cloud`]):
/// the side of a square of their share of the area, `√(4π/n)`.
#[must_use]
pub fn sphere_spacing(n: usize) -> f32 {
    (4.0 * std::f32::consts::PI / n as f32).sqrt()
}

/// [`sphere_cloud`]'s `n` points as surfels of radius `k` times their
/// spacing ([`sphere_spacing`]), unplaced (the identity, shape id 1).
///
/// # Errors
/// The cloud's error ([`Surfels::new`]): none for `n ≥ 1` and a finite
/// `k > 0`.
pub fn sphere_surfels(n: usize, k: f32) -> Result<Surfels, ShapeError> {
    let (p, nrm) = sphere_cloud(n);
    Surfels::new(
        &p,
        &nrm,
        Radii::One(k * sphere_spacing(n)),
        ShapeCommon::new(
            crate::geometry::Transform::IDENTITY,
            false,
            crate::interaction::ShapeId(1),
        ),
    )
}

/// `n` points on the unit sphere on a Fibonacci lattice (each at the centre
/// of an equal share `4π/n` of the area, successive points turned by the
/// golden angle), with the outward normal: a point cloud sampled from a
/// sphere, for tests and measurements.
#[must_use]
pub fn sphere_cloud(n: usize) -> (Vec<Vec3>, Vec<Vec3>) {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    let p: Vec<Vec3> = (0..n)
        .map(|i| {
            let z = 1.0 - (2.0 * i as f64 + 1.0) / n as f64;
            let r = (1.0 - z * z).max(0.0).sqrt();
            let phi = golden * i as f64;
            glam::DVec3::new(r * phi.cos(), r * phi.sin(), z).as_vec3()
        })
        .collect();
    let n = p.iter().map(|x| x.normalize()).collect();
    (p, n)
}

/// A PLY point cloud: centres, normals and, if the file has them, radii.
#[cfg(feature = "ply")]
fn read_cloud(path: &std::path::Path) -> Result<super::CloudInput, String> {
    super::mesh::ply::read_points(path)
}

#[cfg(not(feature = "ply"))]
fn read_cloud(_: &std::path::Path) -> Result<super::CloudInput, String> {
    Err("reading PLY files needs the feature \"ply\"".into())
}

impl Shape for Surfels {
    fn common(&self) -> &ShapeCommon {
        &self.common
    }

    fn kind(&self) -> ShapeKind<'_> {
        ShapeKind::Surfels(self)
    }

    fn object_bound(&self) -> Bounds3 {
        self.common.world_to_object().bounds(&self.bound)
    }

    fn world_bound(&self) -> Bounds3 {
        self.bound
    }

    fn intersect(&self, ray: &Ray, method: Method) -> Option<Hit> {
        let (i, t, exact_p) = self.nearest(ray, method)?;
        let d = &self.data;
        // a correctly rounded point is within half an ulp a coordinate
        let (p, p_error) = match exact_p {
            Some(p) => (
                p,
                p.abs() * (f32::EPSILON * 0.5) + Vec3::splat(f32::from_bits(1)),
            ),
            None => (ray.at(t), point_error(ray, d.p[i], d.n[i], t)),
        };
        Some(Hit {
            t,
            dg: self.geometry(i, p),
            p_error: Some(p_error),
            barycentric: None,
        })
    }

    fn intersect_p(&self, ray: &Ray, method: Method) -> bool {
        if method == Method::Certified {
            return self.nearest(ray, method).is_some();
        }
        let d = &self.data;
        let mut hit = false;
        self.bvh().traverse(ray, |i, tmax| {
            if hit_disc(ray, d.p[i], d.n[i], d.radius(i)).is_some() {
                hit = true;
                return None;
            }
            Some(tmax)
        });
        hit
    }

    /// The discs' areas, `Σ π r²` (overlaps counted twice).
    fn area(&self) -> f32 {
        let d = &self.data;
        (0..d.len())
            .map(|i| std::f64::consts::PI * f64::from(d.radius(i)).powi(2))
            .sum::<f64>() as f32
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Transform;
    use crate::interaction::ShapeId;

    fn cloud(m: glam::DMat4) -> Result<Surfels, ShapeError> {
        let t = Transform::from_f64(m).unwrap();
        Surfels::new(
            &[Vec3::ZERO, Vec3::new(0.0, 0.0, 1.0)],
            &[Vec3::Z, Vec3::new(0.0, 0.0, 3.0)],
            Radii::One(0.5),
            ShapeCommon::new(t, false, ShapeId(1)),
        )
    }

    /// The nearer disc, its index, and the radius scaled with the transform;
    /// non-similarities, zero normals and bad radii are errors.
    #[test]
    fn nearest_disc_and_errors() {
        let s = cloud(glam::DMat4::from_scale(glam::DVec3::splat(2.0))).unwrap();
        let down = Ray::new(Vec3::new(0.9, 0.0, 5.0), Vec3::new(0.0, 0.0, -1.0));
        let h = s.intersect(&down, Method::QForm).unwrap();
        assert_eq!((h.t, h.dg.prim), (3.0, 1));
        assert_eq!(h.dg.n, Vec3::Z);
        let e = h.p_error.unwrap();
        assert!((h.dg.p - Vec3::new(0.9, 0.0, 2.0))
            .abs()
            .cmple(e + Vec3::splat(1e-7))
            .all());
        // radius 1 after the scale: 1.1 off the axis misses both
        assert!(!s.intersect_p(&Ray::new(Vec3::new(1.1, 0.0, 5.0), -Vec3::Z), Method::QForm));
        let certified = s.intersect(&down, Method::Certified).unwrap();
        assert_eq!((certified.t, certified.dg.prim), (3.0, 1));
        assert!(cloud(glam::DMat4::from_scale(glam::DVec3::new(1.0, 2.0, 1.0))).is_err());
        let c = ShapeCommon::new(Transform::IDENTITY, false, ShapeId(1));
        assert!(Surfels::new(&[Vec3::ZERO], &[Vec3::ZERO], Radii::One(1.0), c).is_err());
        assert!(Surfels::new(&[Vec3::ZERO], &[Vec3::Z], Radii::One(0.0), c).is_err());
        assert!(Surfels::new(&[Vec3::ZERO], &[Vec3::Z], Radii::Each(vec![]), c).is_err());
    }
}
