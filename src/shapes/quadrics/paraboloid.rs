use glam::{DVec3, Vec3};

use super::clip::{above, below, or3, phi_over};
use super::Quadric;
use super::{nearer, radial};
use crate::geometry::Bounds3;
use crate::numeric::{Interval, Real};
use crate::params::{ParamSet, SceneError};
use crate::shapes::{azimuth, degenerate, finite, phimax_radians, Equation, Local, Surface};
use crate::shapes::{QuadricRef, ShapeError, ShapeSite};

/// The paraboloid `z = zmax·(x² + y²)/radius²` (radius `radius` at
/// `z = zmax`), clipped to `zmin <= z <= zmax` and `0 <= φ <= phimax`.
/// `u = φ/phimax`, `v = (z − zmin)/(zmax − zmin)`.
#[derive(Clone, Debug, PartialEq)]
pub struct Paraboloid {
    /// Radius at `zmax`.
    pub radius: f32,
    /// Lower clipping height (>= 0).
    pub zmin: f32,
    /// Upper clipping height.
    pub zmax: f32,
    /// Largest azimuth, in radians.
    pub phimax: f32,
}

impl Paraboloid {
    /// pbrt-v3's paraboloid (z range ordered). `zmin` below 0 is raised to 0,
    /// which changes no point of the surface. Errors for a non-positive radius
    /// or `zmax`, an empty z range, or `phimax = 0`.
    pub fn new(radius: f32, zmin: f32, zmax: f32, phimax_degrees: f32) -> Result<Self, ShapeError> {
        finite(
            "paraboloid",
            &[("radius", radius), ("zmin", zmin), ("zmax", zmax)],
        )?;
        let (lo, hi) = (zmin.min(zmax).max(0.0), zmin.max(zmax));
        if !(radius > 0.0) || !(hi > 0.0) {
            return Err(degenerate(
                "paraboloid",
                format!("radius {radius} and zmax {hi} must be positive"),
            ));
        }
        if lo >= hi {
            return Err(degenerate(
                "paraboloid",
                format!("z range [{lo}, {hi}] is empty"),
            ));
        }
        Ok(Paraboloid {
            radius,
            zmin: lo,
            zmax: hi,
            phimax: phimax_radians("paraboloid", phimax_degrees)?,
        })
    }

    fn k(&self) -> f32 {
        self.zmax / (self.radius * self.radius)
    }
}

impl Surface for Paraboloid {
    const NAME: &'static str = "paraboloid";

    /// `a = k(dx² + dy²)` is 0 for a ray parallel to the axis: one crossing,
    /// from the linear equation.
    fn equation<T: Real>(&self, o: [T; 3], d: [T; 3]) -> Equation<T> {
        let r = T::of(self.radius);
        let k = T::of(self.zmax) / (r * r);
        Equation::Quadratic {
            a: k * (d[0].sq() + d[1].sq()),
            b: T::of(2.0) * k * (d[0] * o[0] + d[1] * o[1]) - d[2],
            c: k * (o[0].sq() + o[1].sq()) - o[2],
        }
    }

    fn kind(q: &Quadric<Self>) -> QuadricRef<'_> {
        QuadricRef::Paraboloid(q)
    }

    /// pbrt-v3's parameters and defaults: `radius` (1), `zmin` (0), `zmax` (1), `phimax` (360).
    fn from_params(set: &ParamSet, site: &ShapeSite) -> Result<Self, SceneError> {
        Paraboloid::new(
            set.float("radius", 1.0)?,
            set.float("zmin", 0.0)?,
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

    /// `dpdv` is infinite at the apex (`x/2z` as z → 0); the shape layer then
    /// uses the limit normal −z.
    fn clip_certain(&self, b: [Interval; 3]) -> Option<bool> {
        let z = or3(below(b[2], self.zmin), above(b[2], self.zmax));
        or3(z, phi_over(b[0], b[1], self.phimax))
    }

    fn local(&self, p: Vec3, phi: f32) -> Local {
        let pm = self.phimax;
        let h = self.zmax - self.zmin;
        Local {
            u: phi / pm,
            v: (p.z - self.zmin) / h,
            dpdu: Vec3::new(-pm * p.y, pm * p.x, 0.0),
            dpdv: h * Vec3::new(p.x / (2.0 * p.z), p.y / (2.0 * p.z), 1.0),
            d2pduu: -pm * pm * Vec3::new(p.x, p.y, 0.0),
            d2pduv: Vec3::ZERO,
            d2pdvv: -h * h * Vec3::new(p.x / (4.0 * p.z * p.z), p.y / (4.0 * p.z * p.z), 0.0),
        }
    }

    /// In the plane `z = p.z ≥ 0` the paraboloid has radius `r √(z/zmax)`;
    /// above the point `(x, y)` it is at height `zmax ρ²/r²`, the nearer
    /// move near the apex (and the only one below `z = 0`).
    fn surface_point(&self, p: DVec3) -> DVec3 {
        let (r, zmax) = (f64::from(self.radius), f64::from(self.zmax));
        let rho = p.x.hypot(p.y);
        let up = DVec3::new(p.x, p.y, zmax * (rho / r) * (rho / r));
        if p.z <= 0.0 {
            return up;
        }
        nearer(p, radial(p, r * (p.z / zmax).sqrt()), up)
    }

    fn limit_normal(&self, p: Vec3) -> Vec3 {
        let k = self.k();
        Vec3::new(2.0 * k * p.x, 2.0 * k * p.y, -1.0)
    }

    fn object_bound(&self) -> Bounds3 {
        let r = self.radius;
        Bounds3::new(Vec3::new(-r, -r, self.zmin), Vec3::new(r, r, self.zmax))
    }

    fn area(&self) -> f32 {
        let r2 = self.radius as f64 * self.radius as f64;
        let (zmin, zmax) = (self.zmin as f64, self.zmax as f64);
        let k = 4.0 * zmax / r2;
        let a = (r2 * r2 * self.phimax as f64 / (12.0 * zmax * zmax))
            * ((k * zmax + 1.0).powf(1.5) - (k * zmin + 1.0).powf(1.5));
        a as f32
    }
}
