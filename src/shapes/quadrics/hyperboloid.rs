use glam::{DVec3, Vec3};

use super::clip::{above, below, or3};
use super::Quadric;
use super::{nearer, radial};
use crate::geometry::Bounds3;
use crate::numeric::{Interval, Real};
use crate::params::{ParamSet, SceneError};
use crate::shapes::{degenerate, finite, phimax_radians, Equation, Local, Surface};
use crate::shapes::{QuadricRef, ShapeError, ShapeSite};

/// The surface swept by the segment `p1 → p2` turning about the z axis,
/// `0 <= φ <= phimax`: a hyperboloid of one sheet (a cylinder when the segment
/// is vertical, a cone when its line meets the axis).
///
/// `v = (z − p1.z)/(p2.z − p1.z)` along the segment and `u = φ/phimax`, with φ
/// measured from the segment's own point at that height, as in pbrt-v3.
///
/// The implicit equation is `x² + y² = α z² + β z + γ`, derived from the
/// segment itself (in `f64`, rounded once). pbrt-v3 instead fits
/// `A(x² + y²) − C z² = 1` through two points of the line, which assumes the
/// waist is at z = 0 and never terminates when the waist has radius 0 (its
/// own default `p1 = (0,0,0)`, `p2 = (1,1,1)` is such a cone). Where pbrt's
/// form is right the two agree (`A = 1/γ`, `C = α/γ`).
#[derive(Clone, Debug, PartialEq)]
pub struct Hyperboloid {
    /// First end of the segment.
    pub p1: Vec3,
    /// Second end of the segment.
    pub p2: Vec3,
    /// Lower of the two heights.
    pub zmin: f32,
    /// Upper of the two heights.
    pub zmax: f32,
    /// The largest radius (at an end of the segment).
    pub rmax: f32,
    /// `x² + y² = alpha·z² + beta·z + gamma`.
    pub alpha: f32,
    /// See `alpha`.
    pub beta: f32,
    /// See `alpha`.
    pub gamma: f32,
    /// `alpha`, `beta`, `gamma` before rounding to `f32` (for the `f64` path).
    pub coefficients_f64: [f64; 3],
    /// Bounds on the distance of `coefficients_f64` from the exact
    /// coefficients of `p1`, `p2` (the same formulas in ball arithmetic),
    /// for the certified method.
    pub coefficient_radii: [f64; 3],
    /// Largest azimuth, in radians.
    pub phimax: f32,
}

impl Hyperboloid {
    /// pbrt-v3's hyperboloid. Errors for a horizontal segment (`p1.z = p2.z`,
    /// an annulus, which is a disk's job), a segment on the axis, or
    /// `phimax = 0`.
    pub fn new(p1: Vec3, p2: Vec3, phimax_degrees: f32) -> Result<Self, ShapeError> {
        finite(
            "hyperboloid",
            &[
                ("p1.x", p1.x),
                ("p1.y", p1.y),
                ("p1.z", p1.z),
                ("p2.x", p2.x),
                ("p2.y", p2.y),
                ("p2.z", p2.z),
            ],
        )?;
        if p1.z == p2.z {
            return Err(degenerate(
                "hyperboloid",
                format!("p1 and p2 are at the same height z = {}", p1.z),
            ));
        }
        let (sa, _, sc) = radius_quadratic::<f64>(
            p1.to_array().map(f64::from),
            (p2.as_dvec3() - p1.as_dvec3()).to_array(),
        );
        if sa == 0.0 && sc == 0.0 {
            return Err(degenerate(
                "hyperboloid",
                "the segment lies on the z axis".into(),
            ));
        }
        let [alpha, beta, gamma] = coefficients::<f64>(p1, p2);
        let radii = coefficients::<crate::numeric::Ball>(p1, p2).map(|b| b.r);
        Ok(Hyperboloid {
            p1,
            p2,
            zmin: p1.z.min(p2.z),
            zmax: p1.z.max(p2.z),
            rmax: p1.x.hypot(p1.y).max(p2.x.hypot(p2.y)),
            alpha: alpha as f32,
            beta: beta as f32,
            gamma: gamma as f32,
            coefficients_f64: [alpha, beta, gamma],
            coefficient_radii: radii,
            phimax: phimax_radians("hyperboloid", phimax_degrees)?,
        })
    }
}

/// `|a_xy + v·d_xy|² = A v² + B v + C`.
fn radius_quadratic<T: Real>(a: [T; 3], d: [T; 3]) -> (T, T, T) {
    (
        d[0] * d[0] + d[1] * d[1],
        T::of(2.0) * (a[0] * d[0] + a[1] * d[1]),
        a[0] * a[0] + a[1] * a[1],
    )
}

/// `alpha`, `beta`, `gamma` of `x² + y² = alpha·z² + beta·z + gamma` for the
/// segment from `p1` to `p2`: with `ρ²(v) = A v² + B v + C` along the
/// segment and `v = (z − p1.z)/d_z`. In `f64`, and in ball arithmetic for
/// the bounds the certified method needs (the same operations, so the
/// balls' midpoints are the `f64` values).
fn coefficients<T: Real>(p1: Vec3, p2: Vec3) -> [T; 3] {
    let a = p1.to_array().map(T::of);
    let d: [T; 3] = std::array::from_fn(|i| T::of(p2[i]) - a[i]);
    let (sa, sb, sc) = radius_quadratic(a, d);
    let dz = d[2];
    let dz2 = dz * dz;
    [
        sa / dz2,
        T::of(-2.0) * sa * a[2] / dz2 + sb / dz,
        sa * a[2] * a[2] / dz2 - sb * a[2] / dz + sc,
    ]
}

impl Surface for Hyperboloid {
    const NAME: &'static str = "hyperboloid";

    fn equation<T: Real>(&self, o: [T; 3], d: [T; 3]) -> Equation<T> {
        let [a64, b64, g64] = self.coefficients_f64;
        let [ra, rb, rg] = self.coefficient_radii;
        let (al, be, ga) = (
            T::derived(self.alpha, a64, ra),
            T::derived(self.beta, b64, rb),
            T::derived(self.gamma, g64, rg),
        );
        Equation::Quadratic {
            a: d[0].sq() + d[1].sq() - al * d[2] * d[2],
            b: T::of(2.0) * (d[0] * o[0] + d[1] * o[1] - al * d[2] * o[2]) - be * d[2],
            c: o[0].sq() + o[1].sq() - al * o[2] * o[2] - be * o[2] - ga,
        }
    }

    fn kind(q: &Quadric<Self>) -> QuadricRef<'_> {
        QuadricRef::Hyperboloid(q)
    }

    /// pbrt-v3's parameters and defaults: `p1` (0, 0, 0), `p2` (1, 1, 1), `phimax` (360).
    fn from_params(set: &ParamSet, site: &ShapeSite) -> Result<Self, SceneError> {
        Hyperboloid::new(
            set.point3("p1", Vec3::ZERO)?,
            set.point3("p2", Vec3::ONE)?,
            set.float("phimax", 360.0)?,
        )
        .map_err(|e| site.error(e))
    }

    /// φ is the angle from the segment's point at this height to `p`.
    fn clip(&self, p: Vec3) -> Option<(Vec3, f32)> {
        if p.z < self.zmin || p.z > self.zmax {
            return None;
        }
        let v = (p.z - self.p1.z) / (self.p2.z - self.p1.z);
        let pr = (1.0 - v) * self.p1 + v * self.p2;
        let mut phi = (pr.x * p.y - p.x * pr.y).atan2(p.x * pr.x + p.y * pr.y);
        if phi < 0.0 {
            phi += 2.0 * std::f32::consts::PI;
        }
        if phi > self.phimax {
            return None;
        }
        Some((p, phi))
    }

    /// The azimuth is measured from the segment's point at the same height;
    /// with `phimax` below 2π it is left undecided (the certified method
    /// asks the reference).
    fn clip_certain(&self, b: [Interval; 3]) -> Option<bool> {
        let z = or3(below(b[2], self.zmin), above(b[2], self.zmax));
        let phi = if f64::from(self.phimax) >= std::f64::consts::TAU {
            Some(false)
        } else {
            None
        };
        or3(z, phi)
    }

    fn local(&self, p: Vec3, phi: f32) -> Local {
        let pm = self.phimax;
        let d = self.p2 - self.p1;
        let (sin_phi, cos_phi) = phi.sin_cos();
        let dpdv = Vec3::new(
            d.x * cos_phi - d.y * sin_phi,
            d.x * sin_phi + d.y * cos_phi,
            d.z,
        );
        Local {
            u: phi / pm,
            v: (p.z - self.p1.z) / d.z,
            dpdu: Vec3::new(-pm * p.y, pm * p.x, 0.0),
            dpdv,
            d2pduu: -pm * pm * Vec3::new(p.x, p.y, 0.0),
            d2pduv: pm * Vec3::new(-dpdv.y, dpdv.x, 0.0),
            d2pdvv: Vec3::ZERO,
        }
    }

    /// The gradient of `x² + y² − αz² − βz − γ`, oriented like `dpdu × dpdv`
    /// (outward for `p1.z < p2.z`); the axis where it vanishes.
    /// In the plane `z = p.z` the surface has the radius of the segment's
    /// line at that height, `|p1 + s (p2 − p1)|` in x and y with
    /// `s = (z − z1)/(z2 − z1)` (from the segment, not the rounded
    /// coefficients).
    ///
    /// Where the waist is thin (the line passes near the axis) the point
    /// above or below `(x, y)` may be nearer: the heights where the line's
    /// radius is `ρ` solve `|a + s d|² = ρ²` in `s` (`a`, `d` the segment's
    /// start and direction in x and y), and the nearer of the two is taken
    /// when it is nearer than the radial point.
    fn surface_point(&self, p: DVec3) -> DVec3 {
        let (a, b) = (self.p1.as_dvec3(), self.p2.as_dvec3());
        let at = |z: f64| a + (b - a) * ((z - a.z) / (b.z - a.z));
        let q = at(p.z);
        let across = radial(p, q.x.hypot(q.y));
        let (qa, qb, qc) = radius_quadratic(a.to_array(), (b - a).to_array());
        let rho = p.x.hypot(p.y);
        let Some((s0, s1)) = crate::numeric::quadratic::qform_f64(qa, qb, qc - rho * rho) else {
            return across;
        };
        let z = |s: f64| a.z + s * (b.z - a.z);
        let (z0, z1) = (z(s0), z(s1));
        let zn = if (z0 - p.z).abs() <= (z1 - p.z).abs() {
            z0
        } else {
            z1
        };
        nearer(p, across, DVec3::new(p.x, p.y, zn))
    }

    fn limit_normal(&self, p: Vec3) -> Vec3 {
        let s = if self.p2.z > self.p1.z { 1.0 } else { -1.0 };
        let g = Vec3::new(2.0 * p.x, 2.0 * p.y, -2.0 * self.alpha * p.z - self.beta) * s;
        if g == Vec3::ZERO {
            Vec3::Z * s
        } else {
            g
        }
    }

    fn object_bound(&self) -> Bounds3 {
        let r = self.rmax;
        Bounds3::new(Vec3::new(-r, -r, self.zmin), Vec3::new(r, r, self.zmax))
    }

    /// `phimax · ∫₀¹ |L(v)_xy × d| dv`: the integrand is the square root of a
    /// quadratic in v, integrated in closed form (in `f64`).
    fn area(&self) -> f32 {
        let (a, b) = (self.p1.as_dvec3(), self.p2.as_dvec3());
        let d = b - a;
        let (sa, sb, sc) = radius_quadratic(a.to_array(), d.to_array());
        // |(-Ly, Lx, 0) × d|² = dz²·ρ² + (L_xy · d_xy)², with L_xy·d_xy = sb/2 + sa v.
        let dz2 = d.z * d.z;
        let qa = dz2 * sa + sa * sa;
        let qb = dz2 * sb + sa * sb;
        let qc = dz2 * sc + sb * sb / 4.0;
        (self.phimax as f64 * integrate_sqrt_quadratic(qa, qb, qc)) as f32
    }
}

/// `∫₀¹ √(a v² + b v + c) dv` for a quadratic that is non-negative on [0, 1].
fn integrate_sqrt_quadratic(a: f64, b: f64, c: f64) -> f64 {
    if a <= 0.0 {
        // Linear (here b = 0 as well: a vertical segment): constant integrand.
        return (c + b * 0.5).max(0.0).sqrt();
    }
    // a (v + m)² + k with m = b/2a, k = c − b²/4a >= 0.
    let m = b / (2.0 * a);
    let k = (c - b * b / (4.0 * a)).max(0.0);
    let f = |w: f64| {
        let s = (a * w * w + k).sqrt();
        if k > 0.0 {
            0.5 * w * s + k / (2.0 * a.sqrt()) * (w * (a / k).sqrt()).asinh()
        } else {
            0.5 * a.sqrt() * w * w.abs()
        }
    };
    f(1.0 + m) - f(m)
}
