use std::fmt;

use glam::{DVec3, Vec3};

use crate::geometry::{coordinate_system, Bounds3, Ray};
use crate::interaction::{DifferentialGeometry, Hit};
use crate::method::Method;
use crate::shape::{Shape, ShapeCommon};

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

/// A quadric surface in its object space: the part of a shape that differs
/// from one quadric to the next. [`Quadric`] turns it into a [`Shape`].
pub trait Surface: Send + Sync + fmt::Debug {
    /// The name in scene files.
    const NAME: &'static str;

    /// The roots `t₀ <= t₁` of the ray equation in object space (a double root
    /// for a single crossing), or `None`. Never NaN.
    fn roots(&self, ray: &Ray, method: Method) -> Option<(f32, f32)>;

    /// Whether the surface point `p` (found by a root) survives the clipping;
    /// returns the point (which a shape may snap onto its plane) and its
    /// azimuth φ.
    fn clip(&self, p: Vec3) -> Option<(Vec3, f32)>;

    /// (u, v) and the parametric derivatives at the unclipped point `p`.
    fn local(&self, p: Vec3, phi: f32) -> Local;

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
}

impl<S: Surface> Quadric<S> {
    /// Places `surface` by `common`.
    #[must_use]
    pub fn new(surface: S, common: ShapeCommon) -> Self {
        Self { common, surface }
    }

    /// The surface's parameters.
    #[must_use]
    pub fn surface(&self) -> &S {
        &self.surface
    }

    /// The basic intersection: `(t, object-space point, φ)` of the nearest
    /// unclipped root in `(0, tmax]`. The second root is tried when the first
    /// is behind the origin or clipped.
    #[must_use]
    pub fn basic_intersect(&self, ray: &Ray, method: Method) -> Option<(f32, Vec3, f32)> {
        let r = self.common.world_to_object.ray(ray);
        let (t0, t1) = self.surface.roots(&r, method)?;
        let candidates = if t0 == t1 { &[t0][..] } else { &[t0, t1][..] };
        for &t in candidates {
            if !(t > 0.0) {
                continue;
            }
            if !(t <= r.tmax) || !t.is_finite() {
                return None;
            }
            if let Some((p, phi)) = self.surface.clip(r.at(t)) {
                return Some((t, p, phi));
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

    fn name(&self) -> &'static str {
        S::NAME
    }

    fn object_bound(&self) -> Bounds3 {
        self.surface.object_bound()
    }

    fn intersect(&self, ray: &Ray, method: Method) -> Option<Hit> {
        let (t, p, phi) = self.basic_intersect(ray, method)?;
        let dg = self
            .object_geometry(p, phi)
            .transformed(&self.common.object_to_world);
        Some(Hit { t, dg })
    }

    fn intersect_p(&self, ray: &Ray, method: Method) -> bool {
        self.basic_intersect(ray, method).is_some()
    }

    fn area(&self) -> f32 {
        self.surface.area()
    }
}
