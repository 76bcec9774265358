use glam::{DVec3, Vec3};

use super::clip::{above, below, or3, phi_over};
use super::Quadric;
use crate::geometry::{Bounds3, Ray};
use crate::numeric::{Interval, Real};
use crate::params::{ParamSet, SceneError};
use crate::shapes::{
    azimuth, cos_sin, degenerate, finite, phimax_radians, Equation, Local, Surface,
};
use crate::shapes::{QuadricRef, ShapeError, ShapeSite};

fn dot<T: Real>(u: [T; 3], v: [T; 3]) -> T {
    u[0] * v[0] + u[1] * v[1] + u[2] * v[2]
}

/// A sphere of radius `radius` about the origin, clipped to `zmin <= z <= zmax`
/// and `0 <= φ <= phimax`. `u = φ/phimax`, `v` runs from 0 at `zmin` to 1 at
/// `zmax` (through θ, as pbrt-v3).
#[derive(Clone, Debug, PartialEq)]
pub struct Sphere {
    /// Radius.
    pub radius: f32,
    /// Lower clipping height, in [-radius, radius].
    pub zmin: f32,
    /// Upper clipping height, in [zmin, radius].
    pub zmax: f32,
    /// θ at `zmin` (`acos(zmin/r)`).
    pub theta_zmin: f32,
    /// θ at `zmax`.
    pub theta_zmax: f32,
    /// Largest azimuth, in radians.
    pub phimax: f32,
}

impl Sphere {
    /// pbrt-v3's sphere: the z range is ordered and clamped to `[-r, r]`,
    /// `phimax` (degrees) clamped to [0, 360]. Errors for a non-positive or
    /// non-finite radius, an empty z range, or `phimax = 0`.
    pub fn new(radius: f32, zmin: f32, zmax: f32, phimax_degrees: f32) -> Result<Self, ShapeError> {
        finite(
            "sphere",
            &[("radius", radius), ("zmin", zmin), ("zmax", zmax)],
        )?;
        if !(radius > 0.0) {
            return Err(degenerate(
                "sphere",
                format!("radius {radius} is not positive"),
            ));
        }
        let lo = zmin.min(zmax).clamp(-radius, radius);
        let hi = zmin.max(zmax).clamp(-radius, radius);
        if lo >= hi {
            return Err(degenerate(
                "sphere",
                format!("z range [{lo}, {hi}] is empty"),
            ));
        }
        Ok(Sphere {
            radius,
            zmin: lo,
            zmax: hi,
            theta_zmin: (lo / radius).clamp(-1.0, 1.0).acos(),
            theta_zmax: (hi / radius).clamp(-1.0, 1.0).acos(),
            phimax: phimax_radians("sphere", phimax_degrees)?,
        })
    }

    /// The lecture's geometric test: the closest approach of the (normalized)
    /// ray to the centre, then half the chord by Pythagoras.
    ///
    /// Precision: `d² = o·o − tca²` cancels for far origins just as the
    /// textbook discriminant does; it is here to be measured.
    fn chord_roots(&self, ray: &Ray) -> Option<(f32, f32)> {
        let len = ray.d.length();
        if !(len > 0.0) || !len.is_finite() {
            return None;
        }
        let dn = ray.d / len;
        let r2 = self.radius * self.radius;
        let oo = ray.o.dot(ray.o);
        let inside = oo < r2;
        let tca = -ray.o.dot(dn);
        if tca < 0.0 && !inside {
            return None;
        }
        let d2 = oo - tca * tca;
        let s2 = r2 - d2;
        if !(s2 >= 0.0) {
            return None;
        }
        let s = s2.sqrt();
        let (t0, t1) = ((tca - s) / len, (tca + s) / len);
        (t0.is_finite() && t1.is_finite()).then_some((t0, t1))
    }
}

impl Surface for Sphere {
    const NAME: &'static str = "sphere";

    fn equation<T: Real>(&self, o: [T; 3], d: [T; 3]) -> Equation<T> {
        let r = T::of(self.radius);
        Equation::Quadratic {
            a: d[0].sq() + d[1].sq() + d[2].sq(),
            b: T::of(2.0) * dot(d, o),
            c: o[0].sq() + o[1].sq() + o[2].sq() - r.sq(),
        }
    }

    /// `4a(r + |l|)(r − |l|)` with `l = o − (o·d/a) d` the perpendicular from
    /// the centre: no `|o|²` is formed, so far origins do not cancel.
    fn hb_discriminant<T: Real>(&self, o: [T; 3], d: [T; 3], a: T) -> Option<T> {
        let s = dot(o, d) / a;
        let l: [T; 3] = std::array::from_fn(|i| o[i] - s * d[i]);
        let len = (l[0].sq() + l[1].sq() + l[2].sq()).sqrt();
        let r = T::of(self.radius);
        Some(T::of(4.0) * a * (r + len) * (r - len))
    }

    fn geometric_roots(&self, ray: &Ray) -> Option<Option<(f32, f32)>> {
        Some(self.chord_roots(ray))
    }

    fn kind(q: &Quadric<Self>) -> QuadricRef<'_> {
        QuadricRef::Sphere(q)
    }

    /// pbrt-v3's parameters and defaults: `radius` (1), `zmin` (−radius), `zmax` (radius), `phimax` (360).
    fn from_params(set: &ParamSet, site: &ShapeSite) -> Result<Self, SceneError> {
        let r = set.float("radius", 1.0)?;
        Sphere::new(
            r,
            set.float("zmin", -r)?,
            set.float("zmax", r)?,
            set.float("phimax", 360.0)?,
        )
        .map_err(|e| site.error(e))
    }

    fn clip(&self, p: Vec3) -> Option<(Vec3, f32)> {
        let phi = azimuth(p.x, p.y);
        let r = self.radius;
        if (self.zmin > -r && p.z < self.zmin)
            || (self.zmax < r && p.z > self.zmax)
            || phi > self.phimax
        {
            return None;
        }
        Some((p, phi))
    }

    fn clip_certain(&self, b: [Interval; 3]) -> Option<bool> {
        let r = self.radius;
        let z = or3(
            if self.zmin > -r {
                below(b[2], self.zmin)
            } else {
                Some(false)
            },
            if self.zmax < r {
                above(b[2], self.zmax)
            } else {
                Some(false)
            },
        );
        or3(z, phi_over(b[0], b[1], self.phimax))
    }

    fn local(&self, p: Vec3, phi: f32) -> Local {
        let pm = self.phimax;
        let (cos_phi, sin_phi) = cos_sin(p.x, p.y, phi);
        let theta = (p.z / self.radius).clamp(-1.0, 1.0).acos();
        let dtheta = self.theta_zmax - self.theta_zmin;
        Local {
            u: phi / pm,
            v: (theta - self.theta_zmin) / dtheta,
            dpdu: Vec3::new(-pm * p.y, pm * p.x, 0.0),
            dpdv: dtheta * Vec3::new(p.z * cos_phi, p.z * sin_phi, -self.radius * theta.sin()),
            d2pduu: -pm * pm * Vec3::new(p.x, p.y, 0.0),
            d2pduv: dtheta * p.z * pm * Vec3::new(-sin_phi, cos_phi, 0.0),
            d2pdvv: -dtheta * dtheta * p,
        }
    }

    fn surface_point(&self, p: DVec3) -> DVec3 {
        let l = p.length();
        if l > 0.0 {
            p * (f64::from(self.radius) / l)
        } else {
            DVec3::new(0.0, 0.0, f64::from(self.radius))
        }
    }

    fn limit_normal(&self, p: Vec3) -> Vec3 {
        p
    }

    fn object_bound(&self) -> Bounds3 {
        let r = self.radius;
        Bounds3::new(Vec3::new(-r, -r, self.zmin), Vec3::new(r, r, self.zmax))
    }

    fn area(&self) -> f32 {
        self.phimax * self.radius * (self.zmax - self.zmin)
    }
}
