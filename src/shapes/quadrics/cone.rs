use glam::{DVec3, Vec3};

use super::clip::{above, below, or3, phi_over};
use super::Quadric;
use super::{nearer, radial};
use crate::geometry::Bounds3;
use crate::numeric::{Interval, Real};
use crate::params::{ParamSet, SceneError};
use crate::shapes::{
    azimuth, cos_sin, degenerate, finite, phimax_radians, Equation, Local, Surface,
};
use crate::shapes::{QuadricRef, ShapeError, ShapeSite};

/// A cone with its base circle of radius `radius` at z = 0 and its apex at
/// z = `height`, `0 <= φ <= phimax`. `u = φ/phimax`, `v = z/height`.
#[derive(Clone, Debug, PartialEq)]
pub struct Cone {
    /// Height of the apex.
    pub height: f32,
    /// Radius of the base.
    pub radius: f32,
    /// Largest azimuth, in radians.
    pub phimax: f32,
}

impl Cone {
    /// pbrt-v3's cone. Errors for a non-positive height or radius, or
    /// `phimax = 0`.
    pub fn new(height: f32, radius: f32, phimax_degrees: f32) -> Result<Self, ShapeError> {
        finite("cone", &[("height", height), ("radius", radius)])?;
        if !(height > 0.0) || !(radius > 0.0) {
            return Err(degenerate(
                "cone",
                format!("height {height} and radius {radius} must be positive"),
            ));
        }
        Ok(Cone {
            height,
            radius,
            phimax: phimax_radians("cone", phimax_degrees)?,
        })
    }
}

impl Surface for Cone {
    const NAME: &'static str = "cone";

    /// `a = dx² + dy² − k·dz²` is 0 for a ray parallel to a surface line:
    /// the equation is then linear.
    fn equation<T: Real>(&self, o: [T; 3], d: [T; 3]) -> Equation<T> {
        let (r, h) = (T::of(self.radius), T::of(self.height));
        let k = (r / h) * (r / h);
        let oz = o[2] - h;
        Equation::Quadratic {
            a: d[0].sq() + d[1].sq() - k * d[2] * d[2],
            b: T::of(2.0) * (d[0] * o[0] + d[1] * o[1] - k * d[2] * oz),
            c: o[0].sq() + o[1].sq() - k * oz * oz,
        }
    }

    fn kind(q: &Quadric<Self>) -> QuadricRef<'_> {
        QuadricRef::Cone(q)
    }

    /// pbrt-v3's parameters and defaults: `height` (1), `radius` (1), `phimax` (360).
    fn from_params(set: &ParamSet, site: &ShapeSite) -> Result<Self, SceneError> {
        Cone::new(
            set.float("height", 1.0)?,
            set.float("radius", 1.0)?,
            set.float("phimax", 360.0)?,
        )
        .map_err(|e| site.error(e))
    }

    fn clip(&self, p: Vec3) -> Option<(Vec3, f32)> {
        let phi = azimuth(p.x, p.y);
        if p.z < 0.0 || p.z > self.height || phi > self.phimax {
            return None;
        }
        Some((p, phi))
    }

    /// At the apex (`v = 1`) pbrt's `x/(1 − v)` is 0/0; its limit `r·cos φ` is
    /// used there.
    fn clip_certain(&self, b: [Interval; 3]) -> Option<bool> {
        let z = or3(below(b[2], 0.0), above(b[2], self.height));
        or3(z, phi_over(b[0], b[1], self.phimax))
    }

    fn local(&self, p: Vec3, phi: f32) -> Local {
        let pm = self.phimax;
        let v = p.z / self.height;
        let (cos_phi, sin_phi) = cos_sin(p.x, p.y, phi);
        let w = 1.0 - v;
        let (xs, ys) = if w > 0.0 {
            (p.x / w, p.y / w)
        } else {
            (self.radius * cos_phi, self.radius * sin_phi)
        };
        Local {
            u: phi / pm,
            v,
            dpdu: Vec3::new(-pm * p.y, pm * p.x, 0.0),
            dpdv: Vec3::new(-xs, -ys, self.height),
            d2pduu: -pm * pm * Vec3::new(p.x, p.y, 0.0),
            d2pduv: pm * Vec3::new(ys, -xs, 0.0),
            d2pdvv: Vec3::ZERO,
        }
    }

    /// In the plane `z = p.z` the cone (both nappes) has radius
    /// `|r (h − z) / h|`; above or below the point `(x, y)` its nappe on
    /// `p`'s side of the apex is at height `h (1 ∓ ρ/r)`, the nearer move
    /// near the apex and on a flat cone. Never the other nappe: that would
    /// carry a point above the apex, which the clipping rejects, onto the
    /// cone below it.
    fn surface_point(&self, p: DVec3) -> DVec3 {
        let (r, h) = (f64::from(self.radius), f64::from(self.height));
        let across = radial(p, (r * (h - p.z) / h).abs());
        let side = if (p.z - h) * h.signum() > 0.0 {
            1.0
        } else {
            -1.0
        };
        let up = DVec3::new(p.x, p.y, h * (1.0 + side * p.x.hypot(p.y) / r));
        nearer(p, across, up)
    }

    fn limit_normal(&self, p: Vec3) -> Vec3 {
        let k = (self.radius / self.height) * (self.radius / self.height);
        let g = Vec3::new(p.x, p.y, k * (self.height - p.z));
        if g == Vec3::ZERO {
            Vec3::Z
        } else {
            g
        }
    }

    fn object_bound(&self) -> Bounds3 {
        let r = self.radius;
        Bounds3::new(Vec3::new(-r, -r, 0.0), Vec3::new(r, r, self.height))
    }

    fn area(&self) -> f32 {
        self.radius * self.height.hypot(self.radius) * self.phimax / 2.0
    }
}
