//! The six quadrics and the intersection procedure they share ([`Quadric`]),
//! one file per surface: each gives its equation, its clipping and its
//! differential geometry ([`Surface`]); this file solves, clips and builds
//! the hit for all six by every [`Method`]. [`reference`](mod@reference) is a quadric's
//! way to the exact reference crate.

mod certified;
mod clip;
mod cone;
mod cylinder;
mod disk;
mod hyperboloid;
mod paraboloid;
#[cfg(feature = "reference")]
pub mod reference;
mod spawn;
mod sphere;

pub use cone::Cone;
pub use cylinder::Cylinder;
pub use disk::Disk;
pub use hyperboloid::Hyperboloid;
pub use paraboloid::Paraboloid;
pub use sphere::Sphere;

use certified::Decided;
use clip::reach;

use std::fmt;

use glam::{DVec3, Vec3};

use super::{Shape, ShapeCommon, ShapeKind, ShapeSite};
use crate::geometry::{coordinate_system, Bounds3, DirScale, Ray};
use crate::interaction::{DifferentialGeometry, Hit};
use crate::method::Method;
use crate::numeric::quadratic::{
    qform, qform_f64, qform_interval, qform_with, textbook, textbook_with,
};
use crate::numeric::{Interval, Real};
use crate::params::{ParamSet, SceneError};
use std::sync::Arc;

/// A ray equation: a quadratic, a plane's single root, or nothing to solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Equation<T> {
    /// No crossing possible (a ray parallel to a plane).
    None,
    /// The single root of a plane.
    Linear(T),
    /// `a t² + b t + c = 0`.
    Quadratic {
        /// t² coefficient.
        a: T,
        /// t coefficient.
        b: T,
        /// constant.
        c: T,
    },
}

/// The result of the basic step: `t`, the object-space point, its azimuth,
/// and (interval method only) a certified bound on the point's error.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BasicHit {
    /// The ray parameter.
    pub t: f32,
    /// The object-space point.
    pub p: Vec3,
    /// Its azimuth φ.
    pub phi: f32,
    /// Per-axis bound on `|p − p_exact|` in object space, if certified.
    pub p_error: Option<Vec3>,
    /// The world-space point, where the method computed it there (rounded
    /// once from `f64`), rather than by transforming `p`.
    pub p_world: Option<Vec3>,
}

/// The level of the certified method that decides a ray: the cheapest
/// first, each the next one's filter.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CertifiedLevel {
    /// The world-space ball around the shape, or the static level's
    /// a-priori bounds ([`crate::numeric::mag`]).
    Static,
    /// The `f64` balls.
    Ball,
    /// The exact reference.
    Reference,
}

/// The parametric geometry of a surface point, in object space, before any
/// orientation flip.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Local {
    /// Parametric coordinate.
    pub u: f32,
    /// Parametric coordinate.
    pub v: f32,
    /// ∂p/∂u.
    pub dpdu: Vec3,
    /// ∂p/∂v.
    pub dpdv: Vec3,
    /// ∂²p/∂u².
    pub d2pduu: Vec3,
    /// ∂²p/∂u∂v.
    pub d2pduv: Vec3,
    /// ∂²p/∂v².
    pub d2pdvv: Vec3,
}

/// Which quadric a shape is ([`ShapeKind::Quadric`]): matched where a
/// consumer needs one surface's own parameters (Embree's spheres and discs,
/// the reference's question); everything the six share goes through
/// [`QuadricRef::ops`], the one place they are told apart for it.
#[derive(Clone, Copy, Debug)]
pub enum QuadricRef<'a> {
    /// `Shape "sphere"`.
    Sphere(&'a Quadric<Sphere>),
    /// `Shape "cylinder"`.
    Cylinder(&'a Quadric<Cylinder>),
    /// `Shape "disk"`.
    Disk(&'a Quadric<Disk>),
    /// `Shape "cone"`.
    Cone(&'a Quadric<Cone>),
    /// `Shape "paraboloid"`.
    Paraboloid(&'a Quadric<Paraboloid>),
    /// `Shape "hyperboloid"`.
    Hyperboloid(&'a Quadric<Hyperboloid>),
}

impl<'a> QuadricRef<'a> {
    /// What every quadric does, whichever it is.
    #[must_use]
    pub fn ops(self) -> &'a dyn QuadricOps {
        match self {
            QuadricRef::Sphere(q) => q,
            QuadricRef::Cylinder(q) => q,
            QuadricRef::Disk(q) => q,
            QuadricRef::Cone(q) => q,
            QuadricRef::Paraboloid(q) => q,
            QuadricRef::Hyperboloid(q) => q,
        }
    }

    /// The shape's name in scene files.
    #[must_use]
    pub fn name(self) -> &'static str {
        self.ops().name()
    }
}

/// The operations of [`Quadric`] that do not depend on its surface's type,
/// for a consumer holding a [`QuadricRef`].
pub trait QuadricOps: Shape {
    /// [`Quadric::certified_level`].
    fn certified_level(&self, ray: &Ray) -> CertifiedLevel;
    /// [`Quadric::f64_point_variants`].
    fn f64_point_variants(&self, ray: &Ray) -> Option<[Vec3; 4]>;
    /// [`Quadric::surface_geometry`].
    fn surface_geometry(&self, p: Vec3) -> DifferentialGeometry;
    /// [`Quadric::crossings`].
    fn crossings(&self, ray: &Ray, method: Method) -> Vec<(Hit, bool)>;
    /// The surface's parameters, as `{:?}` writes them.
    fn surface_debug(&self) -> String;
}

impl<S: Surface> QuadricOps for Quadric<S> {
    fn certified_level(&self, ray: &Ray) -> CertifiedLevel {
        Quadric::certified_level(self, ray)
    }
    fn f64_point_variants(&self, ray: &Ray) -> Option<[Vec3; 4]> {
        Quadric::f64_point_variants(self, ray)
    }
    fn surface_geometry(&self, p: Vec3) -> DifferentialGeometry {
        Quadric::surface_geometry(self, p)
    }
    fn crossings(&self, ray: &Ray, method: Method) -> Vec<(Hit, bool)> {
        Quadric::crossings(self, ray, method)
    }
    fn surface_debug(&self) -> String {
        format!("{:?}", self.surface)
    }
}

/// A quadric surface in its object space: the part of a shape that differs
/// from one quadric to the next. [`Quadric`] turns it into a [`Shape`].
pub trait Surface: Send + Sync + fmt::Debug {
    /// The name in scene files.
    const NAME: &'static str;

    /// The ray equation in object space, in the arithmetic `T`: the
    /// coefficients of `a t² + b t + c = 0`, or for a plane its single root.
    fn equation<T: Real>(&self, o: [T; 3], d: [T; 3]) -> Equation<T>;

    /// The Hearn–Baker discriminant `4a(r² − |l|²)` (`l` the perpendicular
    /// from the centre or axis to the ray), for surfaces that have one.
    fn hb_discriminant<T: Real>(&self, _o: [T; 3], _d: [T; 3], _a: T) -> Option<T> {
        None
    }

    /// Roots by a construction of the surface's own (the sphere's geometric
    /// test); `None` when it has none.
    fn geometric_roots(&self, _ray: &Ray) -> Option<Option<(f32, f32)>> {
        None
    }

    /// The typed view of a quadric of this surface.
    fn kind(q: &Quadric<Self>) -> QuadricRef<'_>
    where
        Self: Sized;

    /// The surface from its pbrt-v3 parameter list, with pbrt-v3's defaults;
    /// errors at the parameter or the directive.
    fn from_params(set: &ParamSet, site: &ShapeSite) -> Result<Self, SceneError>
    where
        Self: Sized;

    /// Whether the surface point `p` (found by a root) survives the clipping;
    /// returns the point (which a shape may snap onto its plane) and its
    /// azimuth φ.
    fn clip(&self, p: Vec3) -> Option<(Vec3, f32)>;

    /// [`Surface::clip`] decided for every point of the box `b` (object
    /// space, intervals that hold the exact hit point): `Some(true)` when
    /// every point is clipped, `Some(false)` when none is, `None` when the
    /// box straddles a clipping boundary (the certified method then asks the
    /// reference). The comparisons are those of the reference (`<` and `>`
    /// against the `f32` parameters taken as exact).
    fn clip_certain(&self, b: [Interval; 3]) -> Option<bool>;

    /// (u, v) and the parametric derivatives at the unclipped point `p`.
    fn local(&self, p: Vec3, phi: f32) -> Local;

    /// A point of the exact surface (the shape's `f32` parameters taken as
    /// exact) near the object-space point `p`, in `f64`: `p` moved along the
    /// radius (the sphere: from the centre; the surfaces of revolution: in
    /// its plane `z = p.z`, from the axis, or, where the surface crosses the
    /// axis, along z if that is the shorter move) or, for the disk, onto
    /// its plane.
    /// Each is a handful of `f64` operations on exact inputs, so the point is
    /// within a few units of `2⁻⁵³` of the surface's size:
    /// [`Quadric::intersect`] charges `2⁻⁴⁰` of it, a margin of over 500×.
    fn surface_point(&self, p: DVec3) -> DVec3;

    /// The outward normal direction at `p` where `dpdu × dpdv` vanishes or is
    /// not finite (a pole, an apex): the gradient of the implicit equation, or
    /// the axis where that vanishes too.
    fn limit_normal(&self, p: Vec3) -> Vec3;

    /// A box around the surface.
    fn object_bound(&self) -> Bounds3;

    /// The area, in closed form.
    fn area(&self) -> f32;
}

/// A quadric placed in the world: a [`Surface`] with its transform,
/// orientation and id.
#[derive(Clone, Debug)]
pub struct Quadric<S> {
    common: ShapeCommon,
    surface: S,
    /// A world-space ball that holds the whole shape (see
    /// [`enclosing_ball`]), for the certified method's quick misses.
    reach: Option<(DVec3, f64)>,
}

/// A world-space ball `(centre, radius)` that holds every point of the exact
/// shape: the object box's centre through the `f32` matrix (which is the
/// transform, exactly) in `f64`, and the half-diagonal (widened for the
/// box's own `f32` rounding) times a bound on the linear part's largest
/// stretch, widened by `2⁻⁴⁰` of every magnitude
/// involved, far above the `f64` roundings of the centre and the norm.
/// `None` for an empty or unbounded box or a projective matrix.
fn enclosing_ball(b: Bounds3, common: &ShapeCommon) -> Option<(DVec3, f64)> {
    let (lo, hi) = (b.min.as_dvec3(), b.max.as_dvec3());
    if b.is_empty() || !lo.is_finite() || !hi.is_finite() {
        return None;
    }
    let m = common.object_to_world.matrix().as_dmat4();
    if m.row(3) != glam::DVec4::W {
        return None;
    }
    let c = (lo + hi) * 0.5;
    // the box's `f32` bounds may fall an ulp or so inside the exact surface
    // (a hyperboloid's largest radius is an `f32` hypot): widened by 2⁻¹⁸ of
    // their magnitude
    let half = ((hi - lo) * 0.5).length()
        + 2f64.powi(-18) * (lo.abs().max_element() + hi.abs().max_element());
    let cw = m.transform_point3(c);
    // the largest stretch: ‖M‖₂² is at most the largest absolute row sum of
    // MᵀM (Gershgorin), which is 1 for a rotation and s² for a scale s;
    // MᵀM's roundings are within 2⁻⁴⁰ of the squared Frobenius norm
    let lin = glam::DMat3::from_mat4(m);
    let g = lin.transpose() * lin;
    let fro2 = g.x_axis.x + g.y_axis.y + g.z_axis.z;
    let rows = g.transpose();
    let stretch = (rows.x_axis.abs().element_sum())
        .max(rows.y_axis.abs().element_sum())
        .max(rows.z_axis.abs().element_sum())
        + 2f64.powi(-40) * fro2;
    let stretch = stretch.sqrt();
    let slack = 2f64.powi(-40)
        * (cw.abs().max_element()
            + m.w_axis.truncate().abs().max_element()
            + fro2.sqrt() * (c.abs().max_element() + half));
    let r = (half * stretch + slack) * (1.0 + 2f64.powi(-40));
    (cw.is_finite() && r.is_finite()).then_some((cw, r))
}

/// Whether the line of `ray` certainly passes outside the ball `(c, r)`:
/// the distance `|(c − o) × d| / |d|` above `r` by more than the `f64`
/// roundings of the test (`2⁻⁴⁸ |c − o|` covers them many times over).
fn misses_ball(ray: &Ray, (c, r): (DVec3, f64)) -> bool {
    let (o, d) = (ray.o.as_dvec3(), ray.d.as_dvec3());
    let v = c - o;
    let w = v.cross(d);
    let reach = r + 2f64.powi(-48) * v.abs().max_element() * 3.0;
    w.length_squared() > reach * reach * d.length_squared() * (1.0 + 2f64.powi(-40))
}

impl<S: Surface> Quadric<S> {
    /// Places `surface` by `common`.
    #[must_use]
    pub fn new(surface: S, common: ShapeCommon) -> Self {
        let reach = enclosing_ball(surface.object_bound(), &common);
        Self {
            common,
            surface,
            reach,
        }
    }

    /// The surface's parameters.
    #[must_use]
    pub fn surface(&self) -> &S {
        &self.surface
    }

    /// The quadric from its parameter list, placed as `site` says.
    pub fn from_params(set: &ParamSet, site: &mut ShapeSite) -> Result<Arc<dyn Shape>, SceneError>
    where
        S: 'static,
    {
        let surface = S::from_params(set, site)?;
        Ok(Arc::new(Quadric::new(surface, site.common)))
    }

    /// The geometry at the object-space image of the world point `p` (its
    /// azimuth from the clipping, or the plain azimuth where rounding puts it
    /// just outside), for hits found by another path (Embree).
    #[must_use]
    pub fn surface_geometry(&self, p: Vec3) -> DifferentialGeometry {
        let q = self.common.world_to_object().point(p);
        let (q, phi) = self
            .surface
            .clip(q)
            .unwrap_or((q, super::azimuth(q.x, q.y)));
        self.object_geometry(q, phi)
            .transformed(&self.common.object_to_world)
    }

    /// The basic intersection: `t`, the object-space point and φ of the
    /// nearest unclipped root in `(0, tmax]`, by `method`. The second root is
    /// tried when the first is behind the origin or clipped.
    ///
    /// Every method works on the ray with its direction scaled by a power of
    /// two to a largest component in `[1, 2)` ([`Ray::unit_scaled`]), in
    /// world space and, for the `f32` methods, again in object space, and
    /// `t` is scaled back: exact, so the answer does not depend on the
    /// length of the direction, and a direction of 10⁻²³ (or a unit sphere
    /// under `Scale 1e23`) no longer makes `a = d·d` underflow to 0. The
    /// certified method takes the ray as it is ([`Ray::unit_scaled_if`]).
    #[must_use]
    ///
    /// A triangle method means [`Method::QForm`] here ([`Method::on_quadric`]).
    pub fn basic_intersect(&self, ray: &Ray, method: Method) -> Option<BasicHit> {
        let method = method.on_quadric();
        let (world, k) = ray.unit_scaled_if(method.scales_the_ray());
        let (mut hit, k) = match method {
            Method::F64QForm => (self.basic_f64(&world)?, k),
            Method::Interval => {
                let (h, k2) = self.basic_interval(&world)?;
                (h, k.then(k2))
            }
            Method::Certified => match self.certified_decide(&world, true) {
                Decided::Hit(h) => (h, k),
                Decided::Miss | Decided::Occluded => return None,
                Decided::Undecided => (self.certified_escalated(&world)?, k),
            },
            Method::Textbook
            | Method::QForm
            | Method::Geometric
            | Method::HearnBaker
            | Method::HearnBakerQForm
            | Method::Algebraic
            | Method::Cramer
            | Method::MollerTrumbore
            | Method::Watertight => {
                let (r, k2) = self.common.world_to_object().ray(&world).unit_scaled();
                let roots = self.roots_f32(&r, method)?;
                (
                    self.select(roots, r.tmax, |t| self.on_surface(&r, t))?,
                    k.then(k2),
                )
            }
        };
        hit.t = k.t(hit.t);
        (hit.t > 0.0 && hit.t <= ray.tmax).then_some(hit)
    }

    /// The world-space hit of a basic hit: the differential geometry, the
    /// point error in world space.
    fn hit_of(&self, b: BasicHit) -> Option<Hit> {
        let o2w = &self.common.object_to_world;
        let mut dg = self.object_geometry(b.p, b.phi).transformed(o2w);
        if let Some(p) = b.p_world {
            dg.p = p;
        }
        if !dg.p.is_finite() {
            return None;
        }
        let p_error = b.p_error.map(|e| self.world_box(b.p, e, dg.p));
        Some(Hit {
            t: b.t,
            dg,
            p_error,
            barycentric: None,
        })
    }

    /// Every crossing of the ray with the surface at `t > 0` that survives
    /// the clipping, nearest first, each with whether the surface's
    /// implicit function rises along the ray there (the ray leaves the
    /// quadric's inside, or goes up through a disk): what a solid bounded
    /// by this surface needs for constructive solid geometry. Roots by
    /// `method` for the `f32` root methods, by the q-form for the others; a
    /// double root (the ray tangent) crosses nothing.
    #[must_use]
    pub fn crossings(&self, ray: &Ray, method: Method) -> Vec<(Hit, bool)> {
        let method = match method.on_quadric() {
            m @ (Method::Textbook
            | Method::QForm
            | Method::Geometric
            | Method::HearnBaker
            | Method::HearnBakerQForm) => m,
            _ => Method::QForm,
        };
        let (world, k) = ray.unit_scaled_if(method.scales_the_ray());
        let (r, k2) = self.common.world_to_object().ray(&world).unit_scaled();
        let k = k.then(k2);
        let (o, d) = (r.o.to_array(), r.d.to_array());
        let roots: Vec<(f32, bool)> = match self.surface.equation::<f32>(o, d) {
            Equation::None => Vec::new(),
            Equation::Linear(t) => vec![(t, r.d.z > 0.0)],
            Equation::Quadratic { a, .. } => match self.roots_f32(&r, method) {
                Some((t0, t1)) if t0 < t1 => {
                    let up = a > 0.0;
                    vec![(t0, !up), (t1, up)]
                }
                _ => Vec::new(),
            },
        };
        roots
            .into_iter()
            .filter(|(t, _)| t.is_finite())
            .filter_map(|(t, rising)| {
                let mut b = self.select((t, t), f32::INFINITY, |t| self.on_surface(&r, t))?;
                b.t = k.t(b.t);
                if !(b.t > 0.0) {
                    return None;
                }
                Some((self.hit_of(b)?, rising))
            })
            .collect()
    }

    fn roots_f32(&self, r: &Ray, method: Method) -> Option<(f32, f32)> {
        if method == Method::Geometric {
            if let Some(roots) = self.surface.geometric_roots(r) {
                return roots;
            }
        }
        let (o, d) = (r.o.to_array(), r.d.to_array());
        match self.surface.equation::<f32>(o, d) {
            Equation::None => None,
            Equation::Linear(t) => t.is_finite().then_some((t, t)),
            Equation::Quadratic { a, b, c } => match method {
                Method::Textbook => textbook(a, b, c),
                Method::HearnBaker => match self.surface.hb_discriminant(o, d, a) {
                    Some(disc) => textbook_with(a, b, c, disc),
                    None => textbook(a, b, c),
                },
                Method::HearnBakerQForm => match self.surface.hb_discriminant(o, d, a) {
                    Some(disc) => qform_with(a, b, c, disc),
                    None => qform(a, b, c),
                },
                // the geometric method past its construction (shapes other
                // than the sphere) and, after `on_quadric`, never a triangle
                // method: the q-form
                Method::QForm
                | Method::Geometric
                | Method::F64QForm
                | Method::Interval
                | Method::Certified
                | Method::Algebraic
                | Method::Cramer
                | Method::MollerTrumbore
                | Method::Watertight => qform(a, b, c),
            },
        }
    }

    /// The hit point of the object-space ray `r` at `t`: `o + t·d` in `f64`
    /// (each product of two `f32` is exact there, so the point is on the
    /// ray to one `f64` rounding), moved onto the surface
    /// ([`Surface::surface_point`], as pbrt-v3 moves a sphere's and a
    /// cylinder's), rounded once to `f32`. A method's error in `t` moves the
    /// point along the surface, never off it, and the normal, `(u, v)` and
    /// the clipping are those of a surface point.
    fn on_surface(&self, r: &Ray, t: f32) -> Vec3 {
        let p = r.o.as_dvec3() + r.d.as_dvec3() * f64::from(t);
        self.surface.surface_point(p).as_vec3()
    }

    /// Tries the roots nearest first: the first in `(0, tmax]` that survives
    /// the clipping is the hit.
    fn select(
        &self,
        (t0, t1): (f32, f32),
        tmax: f32,
        at: impl Fn(f32) -> Vec3,
    ) -> Option<BasicHit> {
        let candidates = if t0 == t1 { &[t0][..] } else { &[t0, t1][..] };
        for &t in candidates {
            if !(t > 0.0) {
                continue;
            }
            if !(t <= tmax) || !t.is_finite() {
                return None;
            }
            if let Some((p, phi)) = self.surface.clip(at(t)) {
                return Some(BasicHit {
                    t,
                    p,
                    phi,
                    p_error: None,
                    p_world: None,
                });
            }
        }
        None
    }

    /// Everything in `f64`: the ray through the `f64` inverse of the `f32`
    /// matrix, the coefficients and the q-form; then one refinement
    /// ([`Quadric::refine_f64`]), the point moved onto the surface, and `t`
    /// and the point rounded to `f32` for the clipping and the answer.
    fn basic_f64(&self, ray: &Ray) -> Option<BasicHit> {
        let w2o = &self.common.world_to_object();
        let o = w2o.point_f64(ray.o.as_dvec3());
        let d = w2o.vector_f64(ray.d.as_dvec3());
        let (t0, t1) = self.roots_f64(o, d)?;
        let candidates = if t0 == t1 { &[t0][..] } else { &[t0, t1][..] };
        for &t in candidates {
            if !(t > 0.0) {
                continue;
            }
            if !(t <= f64::from(ray.tmax)) || !t.is_finite() {
                return None;
            }
            let (t, p) = self.refine_f64(ray, t, d);
            let t32 = t as f32;
            if !(t32 > 0.0) {
                continue;
            }
            if !(t32 <= ray.tmax) {
                return None;
            }
            // on the surface in f64; the world point from it in f64, each
            // rounded once (a far translation or a flattening scale then
            // costs half an ulp of the world point, not an ulp of the
            // object point magnified)
            let q = self.surface.surface_point(p);
            if let Some((p, phi)) = self.surface.clip(q.as_vec3()) {
                return Some(BasicHit {
                    t: t32,
                    p,
                    phi,
                    p_error: None,
                    p_world: Some(self.common.object_to_world.point_f64(q).as_vec3()),
                });
            }
        }
        None
    }

    /// The world-space hit point of the `f64` method computed four ways, for
    /// docs/precision-pitfalls.md to measure against the reference: `[f32,
    /// f64, fma, refined]` are `o + t·d` in `f32` from `t` rounded to `f32`;
    /// in `f64` from the `f64` root (a product and a sum, two roundings);
    /// by fused multiply-adds (one rounding); and the method's own answer
    /// (one refinement step, then onto the surface, then the world point
    /// from the `f64` object point). `None` where the method has no hit.
    #[must_use]
    pub fn f64_point_variants(&self, ray: &Ray) -> Option<[Vec3; 4]> {
        let b = self.basic_intersect(ray, Method::F64QForm)?;
        let (world, _) = ray.unit_scaled();
        let w2o = &self.common.world_to_object();
        let (o, d) = (
            w2o.point_f64(world.o.as_dvec3()),
            w2o.vector_f64(world.d.as_dvec3()),
        );
        // the unrefined root the method started from: the first in range
        // whose refined point survives the clipping, as `basic_f64` takes it
        let (t0, t1) = self.roots_f64(o, d)?;
        let t = [t0, t1].into_iter().find(|&t| {
            t > 0.0 && {
                let (_, p) = self.refine_f64(&world, t, d);
                self.surface
                    .clip(self.surface.surface_point(p).as_vec3())
                    .is_some()
            }
        })?;
        let (ow, dw) = (world.o.as_dvec3(), world.d.as_dvec3());
        let plain = world.o + world.d * (t as f32);
        let twice = (ow + dw * t).as_vec3();
        let fused = DVec3::new(
            dw.x.mul_add(t, ow.x),
            dw.y.mul_add(t, ow.y),
            dw.z.mul_add(t, ow.z),
        )
        .as_vec3();
        let refined = b.p_world?;
        Some([plain, twice, fused, refined])
    }

    /// The roots of the ray equation in `f64` (a plane's twice).
    fn roots_f64(&self, o: DVec3, d: DVec3) -> Option<(f64, f64)> {
        match self.surface.equation::<f64>(o.to_array(), d.to_array()) {
            Equation::None => None,
            Equation::Linear(t) => Some((t, t)),
            Equation::Quadratic { a, b, c } => qform_f64(a, b, c),
        }
    }

    /// One step that keeps the hit point right far from the origin (Ray
    /// Tracing Gems, ch. 7): the world ray's origin moved to its point at
    /// `t`, `o + t·d` by a fused multiply-add (one rounding, so the new
    /// origin is on the ray to half an `f64` ulp of *its own* size, not of
    /// `o`'s), taken to object space, and the equation solved again there
    /// for the small correction `δ` (the root nearest 0). Returns `t + δ`
    /// (or `t` itself, for a ray from closer to the origin than its hit) and
    /// the object-space point `o' + δ·d` in `f64`. A ray from `10⁸` away at a
    /// shape of size `10⁻⁴` loses `10⁻⁸` to `o + t·d` in plain `f64`, ten
    /// thousand `f32` ulps of the point; after the step the point is good
    /// to the `f64` rounding of the shape's own coordinates. Where the new
    /// equation has no real root (a grazing ray whose new discriminant
    /// rounds below 0) the step is `δ = 0`.
    fn refine_f64(&self, ray: &Ray, t: f64, d: DVec3) -> (f64, DVec3) {
        let (o, dw) = (ray.o.as_dvec3(), ray.d.as_dvec3());
        let near = DVec3::new(
            dw.x.mul_add(t, o.x),
            dw.y.mul_add(t, o.y),
            dw.z.mul_add(t, o.z),
        );
        let o2 = self.common.world_to_object().point_f64(near);
        let delta = match self.roots_f64(o2, d) {
            Some((a, b)) if a.abs() <= b.abs() => a,
            Some((_, b)) => b,
            None => 0.0,
        };
        let delta = if delta.is_finite() { delta } else { 0.0 };
        // `t + δ` is the better `t` only where `t·d` is larger than the
        // point (the origin farther out than the hit): a ray that starts
        // next to the surface has its tiny `t` to full relative precision
        // already, and `δ` would bring in the rounding of `o'` instead
        let far = (dw * t).abs().max_element() > near.abs().max_element();
        (if far { t + delta } else { t }, o2 + d * delta)
    }

    /// The object-space ray as intervals holding the exact values (the
    /// world ray's `f32` numbers through the `f32` inverse matrix taken
    /// exactly), the direction scaled by a power of two as
    /// [`Ray::unit_scaled`] scales a direction (each bound rounded outward),
    /// that scale, and `tmax` in the scaled units.
    fn interval_ray(&self, ray: &Ray) -> ([Interval; 3], [Interval; 3], DirScale, f32) {
        let w2o = &self.common.world_to_object();
        let exact = |v: Vec3| {
            [
                Interval::exact(v.x),
                Interval::exact(v.y),
                Interval::exact(v.z),
            ]
        };
        let o = w2o.point_interval(exact(ray.o));
        let d = w2o.vector_interval(exact(ray.d));
        // the midpoint direction's scale, by which a direction scales as
        // its t does: applied to every bound, rounded outward where it rounds
        let mid = Vec3::new(d[0].mid(), d[1].mid(), d[2].mid());
        let (scaled, k) = Ray::with_tmax(Vec3::ZERO, mid, ray.tmax).unit_scaled();
        let out = |x: f32, up: bool| {
            let exact = k.t64(f64::from(x));
            let r = exact as f32;
            match (f64::from(r).partial_cmp(&exact), up) {
                (Some(std::cmp::Ordering::Less), true) => crate::numeric::next_up(r),
                (Some(std::cmp::Ordering::Greater), false) => crate::numeric::next_down(r),
                _ => r,
            }
        };
        let d = d.map(|i| Interval {
            lo: out(i.lo, false),
            hi: out(i.hi, true),
        });
        (o, d, k, scaled.tmax)
    }

    /// pbrt-v4's style: the object-space ray, the coefficients and the roots
    /// as intervals (which contain the exact values); a root counts only when
    /// its whole interval is in `(0, tmax]`. The point is computed from the
    /// interval midpoints, moved onto the surface, and
    /// given a certified error bound: the distance to the far side of the box
    /// `o + [t]·d`, which contains the exact hit point.
    ///
    /// The object-space direction's intervals are scaled by a power of two
    /// as [`Ray::unit_scaled`] scales a direction (exactly, both ends), and
    /// the `t` returned is in the units of the scaled ray, with the scale.
    fn basic_interval(&self, ray: &Ray) -> Option<(BasicHit, DirScale)> {
        let (o, d, k, tmax) = self.interval_ray(ray);
        let ray = &Ray::with_tmax(ray.o, ray.d, tmax);
        let (t0, t1) = match self.surface.equation::<Interval>(o, d) {
            Equation::None => return None,
            Equation::Linear(t) => (t, t),
            Equation::Quadratic { a, b, c } => {
                let disc = self
                    .surface
                    .hb_discriminant(o, d, a)
                    .unwrap_or_else(|| b.sqr() - Interval::exact(4.0) * a * c);
                // pbrt-v4's policy: a discriminant that may be negative is
                // no hit (`if (discrim.LowerBound() < 0) return {};`)
                if disc.lo < 0.0 {
                    return None;
                }
                qform_interval(a, b, c, disc)?
            }
        };
        if t0.hi > ray.tmax || t1.lo <= 0.0 {
            return None;
        }
        let mid = |v: [Interval; 3]| Vec3::new(v[0].mid(), v[1].mid(), v[2].mid());
        let (om, dm) = (mid(o), mid(d));
        let candidates = if t0 == t1 { &[t0][..] } else { &[t0, t1][..] };
        for &t in candidates {
            if t.lo <= 0.0 {
                continue;
            }
            if t.hi > ray.tmax || !t.is_finite() {
                return None;
            }
            let tm = t.mid();
            let p = self
                .surface
                .surface_point(om.as_dvec3() + dm.as_dvec3() * f64::from(tm))
                .as_vec3();
            if let Some((p, phi)) = self.surface.clip(p) {
                let bx: [Interval; 3] = std::array::from_fn(|i| o[i] + t * d[i]);
                let err = reach(bx, p);
                let hit = BasicHit {
                    t: tm,
                    p,
                    phi,
                    p_error: Some(err),
                    p_world: None,
                };
                return Some((hit, k));
            }
        }
        None
    }

    /// The full object-space differential geometry at an unclipped point,
    /// oriented (flipped for `ReverseOrientation` and for a mirroring
    /// transform). The fundamental forms are evaluated in `f64`, so that tiny
    /// or huge shapes do not underflow `EG − F²`.
    #[must_use]
    pub fn object_geometry(&self, p: Vec3, phi: f32) -> DifferentialGeometry {
        let mut l = self.surface.local(p, phi);
        // (θ − θmin)/(θmax − θmin) is −0 at a pole: report +0.
        l.u += 0.0;
        l.v += 0.0;
        let (dpdu, dpdv) = (l.dpdu.as_dvec3(), l.dpdv.as_dvec3());
        let n = dpdu.normalize_or_zero().cross(dpdv.normalize_or_zero());
        let finite = [l.dpdu, l.dpdv, l.d2pduu, l.d2pduv, l.d2pdvv]
            .iter()
            .all(|v| v.is_finite());
        let mut dg = if finite && n.length_squared() > 1e-24 {
            let n = n.normalize();
            let (dndu, dndv) = weingarten(
                dpdu,
                dpdv,
                n,
                l.d2pduu.as_dvec3(),
                l.d2pduv.as_dvec3(),
                l.d2pdvv.as_dvec3(),
            );
            DifferentialGeometry {
                p,
                u: l.u,
                v: l.v,
                dpdu: l.dpdu,
                dpdv: l.dpdv,
                n: n.as_vec3(),
                dndu,
                dndv,
                shape: self.common.id,
                prim: 0,
            }
        } else {
            let n = self.surface.limit_normal(p).normalize_or_zero();
            let n = if n == Vec3::ZERO { Vec3::Z } else { n };
            let (s, t) = coordinate_system(n);
            DifferentialGeometry {
                p,
                u: finite_or_zero(l.u),
                v: finite_or_zero(l.v),
                dpdu: s,
                dpdv: t,
                n,
                dndu: Vec3::ZERO,
                dndv: Vec3::ZERO,
                shape: self.common.id,
                prim: 0,
            }
        };
        if self.common.flips_normal() {
            dg.n = -dg.n;
            dg.dndu = -dg.dndu;
            dg.dndv = -dg.dndv;
        }
        dg
    }
}

fn finite_or_zero(x: f32) -> f32 {
    if x.is_finite() {
        x
    } else {
        0.0
    }
}

/// `p` moved in its plane `z = p.z` to radius `r` from the axis (along
/// `+x` from a point on the axis).
pub(crate) fn radial(p: DVec3, r: f64) -> DVec3 {
    let rho = p.x.hypot(p.y);
    if rho > 0.0 {
        DVec3::new(p.x * (r / rho), p.y * (r / rho), p.z)
    } else {
        DVec3::new(r, 0.0, p.z)
    }
}

/// Of two surface points, the one nearer to `p` (the first on a tie, or
/// where the second is not finite).
pub(crate) fn nearer(p: DVec3, a: DVec3, b: DVec3) -> DVec3 {
    if b.is_finite() && (b - p).length_squared() < (a - p).length_squared() {
        b
    } else {
        a
    }
}

/// The Weingarten equations: ∂n/∂u and ∂n/∂v from the first (E, F, G) and
/// second (e, f, g) fundamental forms. Zero where `EG − F² = 0`.
fn weingarten(
    dpdu: DVec3,
    dpdv: DVec3,
    n: DVec3,
    d2pduu: DVec3,
    d2pduv: DVec3,
    d2pdvv: DVec3,
) -> (Vec3, Vec3) {
    let (e1, f1, g1) = (dpdu.dot(dpdu), dpdu.dot(dpdv), dpdv.dot(dpdv));
    let (e2, f2, g2) = (n.dot(d2pduu), n.dot(d2pduv), n.dot(d2pdvv));
    let det = e1 * g1 - f1 * f1;
    if det == 0.0 || !det.is_finite() {
        return (Vec3::ZERO, Vec3::ZERO);
    }
    let inv = 1.0 / det;
    let dndu = dpdu * ((f2 * f1 - e2 * g1) * inv) + dpdv * ((e2 * f1 - f2 * e1) * inv);
    let dndv = dpdu * ((g2 * f1 - f2 * g1) * inv) + dpdv * ((f2 * f1 - g2 * e1) * inv);
    (dndu.as_vec3(), dndv.as_vec3())
}

impl<S: Surface> Shape for Quadric<S> {
    fn common(&self) -> &ShapeCommon {
        &self.common
    }

    fn kind(&self) -> ShapeKind<'_> {
        ShapeKind::Quadric(S::kind(self))
    }

    fn name(&self) -> &'static str {
        S::NAME
    }

    fn object_bound(&self) -> Bounds3 {
        self.surface.object_bound()
    }

    /// A hit whose world-space point is past `f32` (a shape near
    /// `f32::MAX` under a transform) is no hit: the trace contract's point
    /// is finite.
    fn intersect(&self, ray: &Ray, method: Method) -> Option<Hit> {
        let b = self.basic_intersect(ray, method)?;
        self.hit_of(b)
    }

    /// Whether the ray hits. For the certified method, the decisions alone
    /// (no `t` to round, no point), the reference where they cannot be taken.
    fn intersect_p(&self, ray: &Ray, method: Method) -> bool {
        if method != Method::Certified {
            return self.basic_intersect(ray, method).is_some();
        }
        match self.certified_decide(ray, false) {
            Decided::Hit(_) | Decided::Occluded => true,
            Decided::Miss => false,
            Decided::Undecided => self.certified_escalated(ray).is_some(),
        }
    }

    /// The hit's own bound (the interval method's box, the certified
    /// method's), else [`Quadric::world_spawn_error`].
    fn spawn_error(&self, hit: &Hit) -> Option<Vec3> {
        hit.p_error.or_else(|| self.world_spawn_error(hit.dg.p))
    }

    /// The object-space area in closed form times `|det M|^(2/3)` for the
    /// linear part `M` of the transform: exact under a similarity (a scale
    /// `s` multiplies area by `s²`); under a non-uniform scale it is the area
    /// scaled by the mean stretch, an approximation (an ellipsoid's area has
    /// no closed form).
    fn area(&self) -> f32 {
        let m = glam::Mat3::from_mat4(*self.common.object_to_world.matrix());
        let det = (m.determinant() as f64).abs();
        (self.surface.area() as f64 * det.cbrt().powi(2)) as f32
    }
}
