use glam::{DVec3, Vec3};

use super::clip::{or3, phi_over};
use super::Quadric;
use crate::geometry::Bounds3;
use crate::numeric::{Interval, Real};
use crate::params::{ParamSet, SceneError};
use crate::shapes::{
    azimuth, cos_sin, degenerate, finite, phimax_radians, Equation, Local, Surface,
};
use crate::shapes::{QuadricRef, ShapeError, ShapeSite};

/// A disk (or annulus) in the plane `z = height`, `innerradius <= ρ <= radius`,
/// `0 <= φ <= phimax`, facing +z. `u = φ/phimax`, `v` runs from 0 at the rim to
/// 1 at the inner radius.
#[derive(Clone, Debug, PartialEq)]
pub struct Disk {
    /// The plane's height.
    pub height: f32,
    /// Outer radius.
    pub radius: f32,
    /// Inner radius (0 for a full disk).
    pub inner_radius: f32,
    /// Largest azimuth, in radians.
    pub phimax: f32,
}

impl Disk {
    /// pbrt-v3's disk. Errors for a non-positive radius, an inner radius
    /// outside `[0, radius)`, or `phimax = 0`.
    pub fn new(
        height: f32,
        radius: f32,
        inner_radius: f32,
        phimax_degrees: f32,
    ) -> Result<Self, ShapeError> {
        finite(
            "disk",
            &[
                ("height", height),
                ("radius", radius),
                ("innerradius", inner_radius),
            ],
        )?;
        if !(radius > 0.0) {
            return Err(degenerate(
                "disk",
                format!("radius {radius} is not positive"),
            ));
        }
        if !(inner_radius >= 0.0 && inner_radius < radius) {
            return Err(degenerate(
                "disk",
                format!("innerradius {inner_radius} is not in [0, radius {radius})"),
            ));
        }
        Ok(Disk {
            height,
            radius,
            inner_radius,
            phimax: phimax_radians("disk", phimax_degrees)?,
        })
    }
}

impl Surface for Disk {
    const NAME: &'static str = "disk";

    /// One root, `t = (h − oz)/dz`, the same for every method; a ray parallel
    /// to the plane (`dz = 0`) never crosses it.
    fn equation<T: Real>(&self, o: [T; 3], d: [T; 3]) -> Equation<T> {
        if d[2].is_zero() {
            return Equation::None;
        }
        Equation::Linear((T::of(self.height) - o[2]) / d[2])
    }

    fn kind(q: &Quadric<Self>) -> QuadricRef<'_> {
        QuadricRef::Disk(q)
    }

    /// pbrt-v3's parameters and defaults: `height` (0), `radius` (1), `innerradius` (0), `phimax` (360).
    fn from_params(set: &ParamSet, site: &ShapeSite) -> Result<Self, SceneError> {
        Disk::new(
            set.float("height", 0.0)?,
            set.float("radius", 1.0)?,
            set.float("innerradius", 0.0)?,
            set.float("phimax", 360.0)?,
        )
        .map_err(|e| site.error(e))
    }

    /// Snaps the point onto the plane (`z = height` exactly), then tests the
    /// radii and the azimuth.
    fn clip(&self, p: Vec3) -> Option<(Vec3, f32)> {
        let dist2 = p.x * p.x + p.y * p.y;
        if dist2 > self.radius * self.radius || dist2 < self.inner_radius * self.inner_radius {
            return None;
        }
        let phi = azimuth(p.x, p.y);
        if phi > self.phimax {
            return None;
        }
        Some((Vec3::new(p.x, p.y, self.height), phi))
    }

    /// `ρ²` against the squared radii, each squared in `f64` (exact for an
    /// `f32`) and compared as intervals rounded outward to `f32`.
    fn clip_certain(&self, b: [Interval; 3]) -> Option<bool> {
        let rho2 = b[0].sqr() + b[1].sqr();
        let sq = |r: f32| f64::from(r) * f64::from(r);
        let (outer, inner) = (sq(self.radius), sq(self.inner_radius));
        let (lo, hi) = (f64::from(rho2.lo), f64::from(rho2.hi));
        let out = if lo > outer {
            Some(true)
        } else if hi <= outer {
            Some(false)
        } else {
            None
        };
        let hole = if hi < inner {
            Some(true)
        } else if lo >= inner {
            Some(false)
        } else {
            None
        };
        or3(or3(out, hole), phi_over(b[0], b[1], self.phimax))
    }

    fn local(&self, p: Vec3, phi: f32) -> Local {
        let pm = self.phimax;
        let rho = p.x.hypot(p.y);
        let (cos_phi, sin_phi) = cos_sin(p.x, p.y, phi);
        let dr = self.inner_radius - self.radius;
        Local {
            u: phi / pm,
            v: (self.radius - rho) / (self.radius - self.inner_radius),
            dpdu: Vec3::new(-pm * p.y, pm * p.x, 0.0),
            dpdv: dr * Vec3::new(cos_phi, sin_phi, 0.0),
            d2pduu: -pm * pm * Vec3::new(p.x, p.y, 0.0),
            d2pduv: pm * dr * Vec3::new(-sin_phi, cos_phi, 0.0),
            d2pdvv: Vec3::ZERO,
        }
    }

    fn surface_point(&self, p: DVec3) -> DVec3 {
        DVec3::new(p.x, p.y, f64::from(self.height))
    }

    fn limit_normal(&self, _p: Vec3) -> Vec3 {
        Vec3::Z
    }

    fn object_bound(&self) -> Bounds3 {
        let r = self.radius;
        Bounds3::new(Vec3::new(-r, -r, self.height), Vec3::new(r, r, self.height))
    }

    fn area(&self) -> f32 {
        self.phimax * 0.5 * (self.radius * self.radius - self.inner_radius * self.inner_radius)
    }
}
