use glam::{DVec3, Vec3};

use super::clip::{above, below, or3, phi_over};
use super::radial;
use super::Quadric;
use crate::geometry::Bounds3;
use crate::numeric::{Interval, Real};
use crate::params::{ParamSet, SceneError};
use crate::shapes::{azimuth, degenerate, finite, phimax_radians, Equation, Local, Surface};
use crate::shapes::{QuadricRef, ShapeError, ShapeSite};

/// A cylinder of radius `radius` about the z axis, `zmin <= z <= zmax`,
/// `0 <= φ <= phimax`, open at both ends. `u = φ/phimax`,
/// `v = (z − zmin)/(zmax − zmin)`.
#[derive(Clone, Debug, PartialEq)]
pub struct Cylinder {
    /// Radius.
    pub radius: f32,
    /// Lower end.
    pub zmin: f32,
    /// Upper end.
    pub zmax: f32,
    /// Largest azimuth, in radians.
    pub phimax: f32,
}

impl Cylinder {
    /// pbrt-v3's cylinder (z range ordered, `phimax` in degrees clamped to
    /// [0, 360]). Errors for a non-positive radius, `zmin = zmax` or
    /// `phimax = 0`.
    pub fn new(radius: f32, zmin: f32, zmax: f32, phimax_degrees: f32) -> Result<Self, ShapeError> {
        finite(
            "cylinder",
            &[("radius", radius), ("zmin", zmin), ("zmax", zmax)],
        )?;
        if !(radius > 0.0) {
            return Err(degenerate(
                "cylinder",
                format!("radius {radius} is not positive"),
            ));
        }
        if zmin == zmax {
            return Err(degenerate("cylinder", format!("zmin = zmax = {zmin}")));
        }
        Ok(Cylinder {
            radius,
            zmin: zmin.min(zmax),
            zmax: zmin.max(zmax),
            phimax: phimax_radians("cylinder", phimax_degrees)?,
        })
    }
}

impl Surface for Cylinder {
    const NAME: &'static str = "cylinder";

    /// `a = dx² + dy²` is 0 for a ray parallel to the axis: then `b = 0` too
    /// and the solvers report no root (the ray never crosses the side).
    fn equation<T: Real>(&self, o: [T; 3], d: [T; 3]) -> Equation<T> {
        let r = T::of(self.radius);
        Equation::Quadratic {
            a: d[0].sq() + d[1].sq(),
            b: T::of(2.0) * (d[0] * o[0] + d[1] * o[1]),
            c: o[0].sq() + o[1].sq() - r.sq(),
        }
    }

    /// The sphere's rewrite in the xy plane: `4a(r + |l|)(r − |l|)` with `l`
    /// the perpendicular from the axis to the ray's projection.
    fn hb_discriminant<T: Real>(&self, o: [T; 3], d: [T; 3], a: T) -> Option<T> {
        let s = (o[0] * d[0] + o[1] * d[1]) / a;
        let (lx, ly) = (o[0] - s * d[0], o[1] - s * d[1]);
        let len = (lx.sq() + ly.sq()).sqrt();
        let r = T::of(self.radius);
        Some(T::of(4.0) * a * (r + len) * (r - len))
    }

    fn kind(q: &Quadric<Self>) -> QuadricRef<'_> {
        QuadricRef::Cylinder(q)
    }

    /// pbrt-v3's parameters and defaults: `radius` (1), `zmin` (−1), `zmax` (1), `phimax` (360).
    fn from_params(set: &ParamSet, site: &ShapeSite) -> Result<Self, SceneError> {
        Cylinder::new(
            set.float("radius", 1.0)?,
            set.float("zmin", -1.0)?,
            set.float("zmax", 1.0)?,
            set.float("phimax", 360.0)?,
        )
        .map_err(|e| site.error(e))
    }

    fn clip(&self, p: Vec3) -> Option<(Vec3, f32)> {
        let phi = azimuth(p.x, p.y);
        if p.z < self.zmin || p.z > self.zmax || phi > self.phimax {
            return None;
        }
        Some((p, phi))
    }

    fn clip_certain(&self, b: [Interval; 3]) -> Option<bool> {
        let z = or3(below(b[2], self.zmin), above(b[2], self.zmax));
        or3(z, phi_over(b[0], b[1], self.phimax))
    }

    fn local(&self, p: Vec3, phi: f32) -> Local {
        let pm = self.phimax;
        Local {
            u: phi / pm,
            v: (p.z - self.zmin) / (self.zmax - self.zmin),
            dpdu: Vec3::new(-pm * p.y, pm * p.x, 0.0),
            dpdv: Vec3::new(0.0, 0.0, self.zmax - self.zmin),
            d2pduu: -pm * pm * Vec3::new(p.x, p.y, 0.0),
            d2pduv: Vec3::ZERO,
            d2pdvv: Vec3::ZERO,
        }
    }

    fn surface_point(&self, p: DVec3) -> DVec3 {
        radial(p, f64::from(self.radius))
    }

    fn limit_normal(&self, p: Vec3) -> Vec3 {
        Vec3::new(p.x, p.y, 0.0)
    }

    fn object_bound(&self) -> Bounds3 {
        let r = self.radius;
        Bounds3::new(Vec3::new(-r, -r, self.zmin), Vec3::new(r, r, self.zmax))
    }

    fn area(&self) -> f32 {
        (self.zmax - self.zmin) * self.radius * self.phimax
    }
}
