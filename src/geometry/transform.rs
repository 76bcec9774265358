use glam::{DMat3, DMat4, DVec3, Mat3, Mat4, Vec3, Vec4};

use super::{Bounds3, Ray};
use crate::numeric::{Ball, Interval};

/// An affine or projective transform, stored as its `f32` matrix and inverse.
///
/// The `f32` matrix *is* the transform: the scene is its `f32` numbers. The
/// inverse is computed from that `f32` matrix in `f64` and rounded once, so it
/// is the `f32` matrix nearest to the exact inverse up to the `f64` inversion
/// error; what is left is measured against the exact inverse by the reference
/// path (docs/precision-pitfalls.md, "the f32 inverse").
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform {
    m: Mat4,
    inv: Mat4,
    // The matrix and inverse as f64 paths apply them: the f32 matrix exactly,
    // and the f64 inverse of that f32 matrix (not the f32 inverse).
    // One f64 matrix is stored, the other is the exact f64 image of its f32
    // one (the scene's own matrix is exactly representable): for a scene
    // transform, `wide` is the f64 inverse of the f32 matrix and the f64
    // matrix is `m` itself; for its inverse, the other way round. 128 bytes
    // a transform fewer, 256 a shape.
    wide: DMat4,
    // whether `wide` is the f64 inverse (then the f64 matrix is `m`), or the
    // f64 matrix (then the f64 inverse is `inv`)
    wide_is_inv: bool,
    // Whether `m` is exactly the transform (the scene's matrix) rather than a
    // rounding of it (an f32 inverse); `inv_exact` likewise for `inv`.
    m_exact: bool,
    inv_exact: bool,
    // The identity is applied as a no-op, so that untransformed shapes see
    // their rays bit for bit (1·x + 0·y + 0·z + 0 would turn −0 into +0).
    identity: bool,
    // `entry_radius()` of this transform and of its inverse, computed once
    // when the transform is made (every certified ray asks for it twice)
    radius: (f64, f64),
    radius_inv: (f64, f64),
}

/// [`Transform::f64_entry_radius`] where nothing is known.
const UNKNOWN_RADIUS: (f64, f64) = (f64::INFINITY, f64::INFINITY);

/// A matrix with no usable inverse (zero, non-finite or overflowing determinant).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SingularTransform;

impl std::fmt::Display for SingularTransform {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("the transform is singular (it has no inverse)")
    }
}

impl std::error::Error for SingularTransform {}

impl Default for Transform {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Transform {
    /// The identity.
    pub const IDENTITY: Transform = Transform {
        m: Mat4::IDENTITY,
        inv: Mat4::IDENTITY,
        wide: DMat4::IDENTITY,
        wide_is_inv: true,
        m_exact: true,
        inv_exact: true,
        identity: true,
        radius: (0.0, 0.0),
        radius_inv: (0.0, 0.0),
    };

    /// The transform whose matrix is `m` rounded to `f32` (column-major, as
    /// glam stores it); its inverse is computed in `f64` from the rounded matrix.
    ///
    /// Fails when the rounded matrix is singular or its inverse is not finite in
    /// `f32` (for example `Scale 0 1 1`, or `Scale 1e-30 1 1`).
    pub fn from_f64(m: DMat4) -> Result<Transform, SingularTransform> {
        let m32 = m.as_mat4();
        if !m32.is_finite() {
            return Err(SingularTransform);
        }
        let md = m32.as_dmat4();
        let det = md.determinant();
        if det == 0.0 || !det.is_finite() {
            return Err(SingularTransform);
        }
        let mut inv64 = md.inverse();
        if md.row(3) == glam::DVec4::W {
            // the exact inverse of an affine matrix is affine; glam's general
            // inverse leaves rounding residue in the bottom row, which would
            // make every ball through this transform unknown
            inv64 = glam::DMat4::from(glam::DAffine3::from_mat4(md).inverse());
        }
        let inv = inv64.as_mat4();
        if !inv.is_finite() {
            return Err(SingularTransform);
        }
        let mut t = Transform::from_parts(m32, inv);
        t.wide = inv64;
        t.wide_is_inv = true;
        t.m_exact = true;
        t.inv_exact = inv.as_dmat4() == inv64;
        Ok(t.with_radii())
    }

    /// A transform from an `f32` matrix and an inverse the caller vouches for.
    #[must_use]
    pub fn from_parts(m: Mat4, inv: Mat4) -> Transform {
        Transform {
            m,
            inv,
            wide: inv.as_dmat4(),
            wide_is_inv: true,
            m_exact: false,
            inv_exact: false,
            identity: m == Mat4::IDENTITY && inv == Mat4::IDENTITY,
            radius: UNKNOWN_RADIUS,
            radius_inv: UNKNOWN_RADIUS,
        }
        .with_radii()
    }

    /// The matrix as the `f64` paths apply it.
    fn m64(&self) -> DMat4 {
        if self.wide_is_inv {
            self.m.as_dmat4()
        } else {
            self.wide
        }
    }

    /// The inverse as the `f64` paths apply it.
    fn inv64(&self) -> DMat4 {
        if self.wide_is_inv {
            self.wide
        } else {
            self.inv.as_dmat4()
        }
    }

    /// Whether this is exactly the identity (applied as a no-op).
    #[must_use]
    pub fn is_identity(&self) -> bool {
        self.identity
    }

    /// The matrix.
    #[must_use]
    pub fn matrix(&self) -> &Mat4 {
        &self.m
    }

    /// The stored inverse matrix.
    #[must_use]
    pub fn inverse_matrix(&self) -> &Mat4 {
        &self.inv
    }

    /// The inverse transform (swaps the two stored matrices; no arithmetic).
    #[must_use]
    #[inline]
    pub fn inverse(&self) -> Transform {
        Transform {
            m: self.inv,
            inv: self.m,
            wide: self.wide,
            wide_is_inv: !self.wide_is_inv,
            m_exact: self.inv_exact,
            inv_exact: self.m_exact,
            identity: self.identity,
            radius: self.radius_inv,
            radius_inv: self.radius,
        }
    }

    /// Whether the linear part has a negative determinant (a mirror), which
    /// flips the orientation of `dpdu × dpdv` and so of geometric normals.
    #[must_use]
    pub fn swaps_handedness(&self) -> bool {
        DMat3::from_mat4(self.m.as_dmat4()).determinant() < 0.0
    }

    /// Applies to a point, dividing by `w` when the matrix is projective.
    #[must_use]
    pub fn point(&self, p: Vec3) -> Vec3 {
        if self.identity {
            return p;
        }
        let r = self.m * Vec4::new(p.x, p.y, p.z, 1.0);
        if r.w == 1.0 {
            r.truncate()
        } else {
            r.truncate() / r.w
        }
    }

    /// A per-axis bound on the rounding of [`Transform::point`] at `p` in
    /// `f32`: `γ₃ (Σⱼ |mᵢⱼ pⱼ| + |mᵢ₃|)` on axis `i` (three multiplications
    /// and three additions, each rounded once; pbrt-v3, 3.9.3). Zero under
    /// the identity, infinite for a projective matrix.
    #[must_use]
    pub fn point_error_f32(&self, p: Vec3) -> Vec3 {
        if self.identity {
            return Vec3::ZERO;
        }
        let m = &self.m;
        if m.row(3) != Vec4::W {
            return Vec3::INFINITY;
        }
        let u = f64::from(f32::EPSILON) / 2.0;
        let gamma3 = 3.0 * u / (1.0 - 3.0 * u);
        Vec3::from_array(std::array::from_fn(|i| {
            let r = m.row(i);
            let sum = (f64::from(r.x) * f64::from(p.x)).abs()
                + (f64::from(r.y) * f64::from(p.y)).abs()
                + (f64::from(r.z) * f64::from(p.z)).abs()
                + f64::from(r.w).abs();
            // rounded up to f32: the bound is charged, never shaved
            let b = gamma3 * sum * (1.0 + 2f64.powi(-50));
            let f = b as f32;
            if f64::from(f) < b {
                crate::numeric::next_up(f)
            } else {
                f
            }
        }))
    }

    /// Bounds on the entries of the difference between the `f64` matrix
    /// this transform applies ([`Transform::point_f64`]) and the exact
    /// transform, `(linear part, translation)`: 0 where the `f64` matrix is
    /// the scene's own `f32` matrix. For the `f64` inverse `W = [L t]` of an
    /// exact affine `A = [K s]`, from residuals computed in `f64` (each
    /// entry's rounding bounded by `γ₄` of the sum of its terms'
    /// magnitudes): with `R = K·L − I`, `|L − K⁻¹| ≤ ‖L‖∞ ‖R‖∞ / (1 − ‖R‖∞)`,
    /// and the translation's error `K⁻¹(K·t + s)` at most
    /// `‖L‖∞ / (1 − ‖R‖∞) · ‖K·t + s‖∞`. Separating the two keeps a far
    /// translation from inflating the linear part's bound. Infinite where
    /// no exact matrix is at hand, the matrix is projective, or
    /// `‖R‖∞ ≥ ½`.
    #[must_use]
    #[inline]
    pub fn f64_entry_radius(&self) -> (f64, f64) {
        self.radius
    }

    /// This transform with [`Transform::f64_entry_radius`] computed for it
    /// and for its inverse.
    fn with_radii(mut self) -> Transform {
        self.radius = self.compute_entry_radius();
        self.radius_inv = self.inverse().compute_entry_radius();
        self
    }

    /// [`Transform::f64_entry_radius`], computed.
    fn compute_entry_radius(&self) -> (f64, f64) {
        if self.identity || (self.wide_is_inv && self.m_exact) {
            return (0.0, 0.0);
        }
        let unknown = UNKNOWN_RADIUS;
        if self.wide_is_inv || !self.inv_exact {
            return unknown;
        }
        let (a, w) = (self.inv.as_dmat4(), self.wide);
        if a.row(3) != glam::DVec4::W || w.row(3) != glam::DVec4::W {
            return unknown;
        }
        let u = f64::EPSILON / 2.0;
        let gamma4 = 4.0 * u / (1.0 - 4.0 * u);
        let (mut norm_r, mut norm_l, mut norm_res) = (0.0f64, 0.0f64, 0.0f64);
        for r in 0..3 {
            let (mut sr, mut sl) = (0.0, 0.0);
            for c in 0..3 {
                let (mut kl, mut mag) = (0.0, 0.0);
                for k in 0..3 {
                    kl += a.col(k)[r] * w.col(c)[k];
                    mag += (a.col(k)[r] * w.col(c)[k]).abs();
                }
                let id = if r == c { 1.0 } else { 0.0 };
                sr += (kl - id).abs() + gamma4 * mag;
                sl += w.col(c)[r].abs();
            }
            // row r of K·t + s
            let (mut kt, mut mag) = (a.col(3)[r], a.col(3)[r].abs());
            for k in 0..3 {
                kt += a.col(k)[r] * w.col(3)[k];
                mag += (a.col(k)[r] * w.col(3)[k]).abs();
            }
            norm_res = norm_res.max(kt.abs() + gamma4 * mag);
            norm_r = norm_r.max(sr);
            norm_l = norm_l.max(sl);
        }
        // the sums above are rounded too: a few units of u, charged twice
        let up = 1.0 + 16.0 * u;
        // 0 only when every product and residual is exactly 0; widened
        // against underflow only when tiny (a subnormal radius would make
        // every later ball operation take a microcode assist)
        let norm_r = crate::numeric::ball::underflow_safe(norm_r * up);
        if !(norm_r < 0.5) {
            return unknown;
        }
        let inv_norm = norm_l / (1.0 - norm_r) * up;
        (
            norm_l * norm_r / (1.0 - norm_r) * up,
            crate::numeric::ball::underflow_safe(inv_norm * norm_res * up * up),
        )
    }

    /// Applies to an exact point (a ray's `f32` origin) with the `f64`
    /// matrix, as balls that hold the exact transform of the point (affine
    /// transforms; a projective one gives balls of unknown value): per row,
    /// the `f64` sum `Σ mⱼ pⱼ + m₃` and the radius `ρ Σ|pⱼ| + ρ_t + γ₄ (Σ|mⱼ pⱼ| + |m₃|)`: the entries' own bounds
    /// ([`Transform::f64_entry_radius`]) and the sum's rounding (each term
    /// carries at most four roundings), widened by `1 + 8u` for the
    /// rounding of the bound itself and against underflow.
    #[must_use]
    pub fn point_ball_exact(&self, p: DVec3) -> [Ball; 3] {
        self.apply_ball_exact(p, true)
    }

    /// [`Transform::point_ball_exact`] for a vector (the linear part).
    #[must_use]
    pub fn vector_ball_exact(&self, v: DVec3) -> [Ball; 3] {
        self.apply_ball_exact(v, false)
    }

    #[inline]
    fn apply_ball_exact(&self, p: DVec3, point: bool) -> [Ball; 3] {
        if self.identity {
            return [Ball::exact(p.x), Ball::exact(p.y), Ball::exact(p.z)];
        }
        let (m, (rho, rho_t)) = (self.m64(), self.f64_entry_radius());
        if point && m.row(3) != glam::DVec4::W {
            let unknown = Ball {
                v: 0.0,
                r: f64::INFINITY,
            };
            return [unknown; 3];
        }
        let u = f64::EPSILON / 2.0;
        let gamma4 = 4.0 * u / (1.0 - 4.0 * u);
        let pa = p.abs();
        let spread = rho * (pa.x + pa.y + pa.z) + if point { rho_t } else { 0.0 };
        let row = |r: usize| {
            let (c0, c1, c2) = (m.x_axis[r] * p.x, m.y_axis[r] * p.y, m.z_axis[r] * p.z);
            let t = if point { m.w_axis[r] } else { 0.0 };
            let v = ((c0 + c1) + c2) + t;
            let mag = c0.abs() + c1.abs() + c2.abs() + t.abs();
            let r = (spread + gamma4 * mag) * (1.0 + 8.0 * u);
            Ball {
                v,
                r: crate::numeric::ball::underflow_safe(r),
            }
        };
        [row(0), row(1), row(2)]
    }

    /// The image of the box `p ± e` (an `f32` point and per-axis
    /// half-widths, each taken as exact) under the exact transform, as an
    /// `f64` centre and per-axis half-widths that hold it: the centre is
    /// `M p` in `f64` (each product of two `f32` is exact there, the three
    /// sums round by at most `γ₃` of the terms' magnitudes) and the
    /// half-width `|M| e` plus that rounding, the whole widened by `1 + 8u`
    /// for the bound's own roundings. `None` where the matrix is not the
    /// exact transform or is projective (the interval path,
    /// [`Transform::point_interval`], then applies). Cheaper than the
    /// interval path, whose every operation rounds outward.
    #[must_use]
    pub fn point_box_f64(&self, p: Vec3, e: Vec3) -> Option<(DVec3, DVec3)> {
        let (p, e) = (p.as_dvec3(), e.as_dvec3());
        if self.identity {
            return Some((p, e));
        }
        let m = self.m.as_dmat4();
        if !self.m_exact || m.row(3) != glam::DVec4::W {
            return None;
        }
        let u = f64::EPSILON / 2.0;
        let gamma3 = 3.0 * u / (1.0 - 3.0 * u);
        let row = |r: usize| {
            let terms = [m.x_axis[r] * p.x, m.y_axis[r] * p.y, m.z_axis[r] * p.z];
            let c = ((terms[0] + terms[1]) + terms[2]) + m.w_axis[r];
            let mag = terms[0].abs() + terms[1].abs() + terms[2].abs() + m.w_axis[r].abs();
            let w = m.x_axis[r].abs() * e.x + m.y_axis[r].abs() * e.y + m.z_axis[r].abs() * e.z;
            (c, (w + gamma3 * mag) * (1.0 + 8.0 * u))
        };
        let (x, y, z) = (row(0), row(1), row(2));
        Some((DVec3::new(x.0, y.0, z.0), DVec3::new(x.1, y.1, z.1)))
    }

    /// Applies to a point in `f64` (the f64 matrix: exact for a scene matrix,
    /// the f64 inverse of the f32 matrix for an inverse).
    #[must_use]
    pub fn point_f64(&self, p: DVec3) -> DVec3 {
        if self.identity {
            return p;
        }
        self.m64().project_point3(p)
    }

    /// Applies the linear part to a vector in `f64`.
    #[must_use]
    pub fn vector_f64(&self, v: DVec3) -> DVec3 {
        if self.identity {
            return v;
        }
        self.m64().transform_vector3(v)
    }

    /// Applies to a point in interval arithmetic: the result contains the
    /// exact image of `p` under the exact transform. An entry of a rounded
    /// matrix (an `f32` inverse) is the `f64` entry with its certified
    /// bound ([`Transform::f64_entry_radius`]) rounded out to `f32`; where
    /// no bound is known, the `f32` entry one ulp either way (see
    /// `entry_interval`).
    #[must_use]
    pub fn point_interval(&self, p: [Interval; 3]) -> [Interval; 3] {
        if self.identity {
            return p;
        }
        let e = |r: usize, c: usize| self.entry_interval(r, c);
        std::array::from_fn(|r| e(r, 0) * p[0] + e(r, 1) * p[1] + e(r, 2) * p[2] + e(r, 3))
    }

    /// Matrix entry (row `r`, column `c`) as an interval: exact for the
    /// scene's own matrix; for a rounded one (an inverse), the `f64` entry
    /// within its certified bound, rounded out. The `f32` entry's own
    /// error is not known: one ulp either way, which earlier versions
    /// assumed for every rounded matrix, holds only while it is far from
    /// singular, and is assumed now only where no bound is known (a
    /// transform composed for an instance, whose `f32` product is rounded).
    fn entry_interval(&self, r: usize, c: usize) -> Interval {
        let x = self.m.col(c)[r];
        if self.m_exact {
            return Interval::exact(x);
        }
        let (rho, rho_t) = self.f64_entry_radius();
        let rho = if c == 3 { rho_t } else { rho };
        if r == 3 || !rho.is_finite() {
            // no bound known (a composed instance transform): one ulp
            return Interval::around(x);
        }
        Ball {
            v: self.m64().col(c)[r],
            r: rho,
        }
        .interval()
    }

    /// Applies the linear part to a vector in interval arithmetic.
    #[must_use]
    pub fn vector_interval(&self, v: [Interval; 3]) -> [Interval; 3] {
        if self.identity {
            return v;
        }
        let e = |r: usize, c: usize| self.entry_interval(r, c);
        std::array::from_fn(|r| e(r, 0) * v[0] + e(r, 1) * v[1] + e(r, 2) * v[2])
    }

    /// Applies the linear part to a vector (no translation).
    #[must_use]
    pub fn vector(&self, v: Vec3) -> Vec3 {
        if self.identity {
            return v;
        }
        Mat3::from_mat4(self.m) * v
    }

    /// Applies to a surface normal: by the inverse transpose, so that it stays
    /// perpendicular to transformed tangents. Not normalized.
    #[must_use]
    pub fn normal(&self, n: Vec3) -> Vec3 {
        if self.identity {
            return n;
        }
        Mat3::from_mat4(self.inv).transpose() * n
    }

    /// Applies to a ray: origin as a point, direction as a vector, `tmax` kept
    /// (the direction is not renormalized, so `t` means the same in both spaces).
    #[must_use]
    pub fn ray(&self, r: &Ray) -> Ray {
        Ray {
            o: self.point(r.o),
            d: self.vector(r.d),
            tmax: r.tmax,
        }
    }

    /// The box around the eight transformed corners. Each corner carries the
    /// rounding of one transformed point (at most `γ₃` relative to the sum of
    /// the magnitudes of its terms); callers that need a conservative box grow it.
    #[must_use]
    pub fn bounds(&self, b: &Bounds3) -> Bounds3 {
        if b.is_empty() {
            return *b;
        }
        b.corners()
            .iter()
            .fold(Bounds3::EMPTY, |acc, &c| acc.union_point(self.point(c)))
    }

    /// `self ∘ other`: applies `other` first. Both `f32` matrices are
    /// multiplied in `f32` (the inverse as `other⁻¹ · self⁻¹`); the `f64`
    /// paths apply that `f32` product and the `f64` product of the `f64`
    /// inverses.
    #[must_use]
    pub fn compose(&self, other: &Transform) -> Transform {
        let mut t = Transform::from_parts(self.m * other.m, other.inv * self.inv);
        // the f64 inverse as the product of the f64 inverses; the f64 matrix
        // is then the f32 product itself
        t.wide = other.inv64() * self.inv64();
        t.wide_is_inv = true;
        t.with_radii()
    }

    /// The infinity norm of the linear part times that of its inverse: how
    /// much relative rounding error in a point can grow through this
    /// transform and back.
    #[must_use]
    pub fn condition(&self) -> f32 {
        fn norm(m: &Mat4) -> f32 {
            let m3 = Mat3::from_mat4(*m).transpose();
            [m3.x_axis, m3.y_axis, m3.z_axis]
                .iter()
                .map(|r| r.abs().element_sum())
                .fold(0.0, f32::max)
        }
        norm(&self.m) * norm(&self.inv)
    }
}

/// `f64` builders for the matrices of the scene language (pbrt-v3 semantics:
/// each directive post-multiplies the current transform).
pub mod build {
    use super::*;

    /// Translation by `d`.
    #[must_use]
    pub fn translate(d: DVec3) -> DMat4 {
        DMat4::from_translation(d)
    }

    /// Scale by `s` along each axis.
    #[must_use]
    pub fn scale(s: DVec3) -> DMat4 {
        DMat4::from_scale(s)
    }

    /// Rotation by `degrees` about `axis` (normalized here), counter-clockwise
    /// looking down the axis, as pbrt's `Rotate`. `None` for a zero axis.
    #[must_use]
    pub fn rotate(degrees: f64, axis: DVec3) -> Option<DMat4> {
        let a = axis.try_normalize()?;
        Some(DMat4::from_axis_angle(a, degrees.to_radians()))
    }

    /// pbrt-v3's `LookAt`: the world-to-camera transform of a camera at `pos`
    /// looking at `look`, with `up` projected into the image plane. `None` when
    /// `up` is parallel to the viewing direction or `pos == look`.
    #[must_use]
    pub fn look_at(pos: DVec3, look: DVec3, up: DVec3) -> Option<DMat4> {
        let dir = (look - pos).try_normalize()?;
        let right = up.try_normalize()?.cross(dir).try_normalize()?;
        let new_up = dir.cross(right);
        let cam_to_world = DMat4::from_cols(
            right.extend(0.0),
            new_up.extend(0.0),
            dir.extend(0.0),
            pos.extend(1.0),
        );
        Some(cam_to_world.inverse())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The default scene's partial cylinder (`Translate 1.1 0 3`, `Rotate
    /// -90 1 0 0`, `Rotate 150 0 0 1`): the inverse's `f64` matrix is
    /// exactly affine, so its entry radius is known and tiny, and so is that
    /// of the matrix itself (0: the scene's own). glam's general 4×4 inverse
    /// leaves 0.9999999999999999 in its corner, which made the radius
    /// unknown and sent every certified ray through it to the reference.
    #[test]
    fn a_rotation_has_a_known_entry_radius_both_ways() {
        let m = build::translate(DVec3::new(1.1, 0.0, 3.0))
            * build::rotate(-90.0, DVec3::X).unwrap()
            * build::rotate(150.0, DVec3::Z).unwrap();
        let t = Transform::from_f64(m).unwrap();
        assert_eq!(t.wide.row(3), glam::DVec4::W);
        assert_eq!(t.f64_entry_radius(), (0.0, 0.0));
        let (linear, translation) = t.inverse().f64_entry_radius();
        assert!(linear.is_finite() && translation.is_finite());
        assert!(
            linear < 1e-14 && translation < 1e-14,
            "{linear} {translation}"
        );
        // cached values equal computed ones, and survive composition
        assert_eq!(
            t.inverse().f64_entry_radius(),
            t.inverse().compute_entry_radius()
        );
        let c = t.compose(&t);
        assert_eq!(c.f64_entry_radius(), c.compute_entry_radius());
        assert_eq!(
            c.inverse().f64_entry_radius(),
            c.inverse().compute_entry_radius()
        );
    }

    #[test]
    fn normals_stay_perpendicular_under_nonuniform_scale() {
        let t = Transform::from_f64(build::scale(DVec3::new(2.0, 1.0, 1.0))).unwrap();
        let tangent = Vec3::new(1.0, -1.0, 0.0);
        let n = Vec3::new(1.0, 1.0, 0.0);
        assert!(t.vector(tangent).dot(t.normal(n)).abs() < 1e-6);
    }

    #[test]
    fn mirror_swaps_handedness() {
        let t = Transform::from_f64(build::scale(DVec3::new(1.0, -1.0, 1.0))).unwrap();
        assert!(t.swaps_handedness());
        assert!(!Transform::IDENTITY.swaps_handedness());
    }

    #[test]
    fn singular_scale_is_an_error() {
        assert_eq!(
            Transform::from_f64(build::scale(DVec3::new(0.0, 1.0, 1.0))),
            Err(SingularTransform)
        );
    }

    #[test]
    fn rotate_matches_pbrt_convention() {
        let r = Transform::from_f64(build::rotate(90.0, DVec3::Z).unwrap()).unwrap();
        let p = r.point(Vec3::X);
        assert!((p - Vec3::Y).length() < 1e-6);
    }

    #[test]
    fn look_at_maps_eye_to_origin_and_target_to_plus_z() {
        let m = build::look_at(DVec3::new(0.0, 0.0, -5.0), DVec3::ZERO, DVec3::Y).unwrap();
        let t = Transform::from_f64(m).unwrap();
        assert!(t.point(Vec3::new(0.0, 0.0, -5.0)).length() < 1e-6);
        assert!((t.point(Vec3::ZERO) - Vec3::new(0.0, 0.0, 5.0)).length() < 1e-5);
    }

    /// The `f64` box of [`Transform::point_box_f64`] holds the exact image
    /// of every corner of `p ± e` (so of the whole box: the image of a box
    /// under an affine map lies within the hull of its corners' images),
    /// checked in exact rationals, on far translations, rotations and
    /// uneven scales; shrunk by a sixteenth of its rounding slack it would
    /// not, on some of them (the slack is needed). A rounded matrix (the
    /// `f32` inverse of a scale by 3) has no such box.
    #[test]
    fn the_f64_box_holds_the_exact_image() {
        use rug::Rational;
        let q = |x: f64| Rational::from_f64(x).unwrap();
        let mut tight_fails = 0;
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for i in 0..300 {
            let m = build::translate(DVec3::new(1e7 * next(), -3.0e3 * next(), next()))
                * build::rotate(360.0 * next(), DVec3::new(next(), next(), 0.5)).unwrap()
                * build::scale(DVec3::new(1e-3 + next(), 7.0 * next() + 0.1, 1.0));
            let t = Transform::from_f64(m).unwrap();
            let p = Vec3::new(next() as f32 * 9.0, -(next() as f32), 1e4 * next() as f32);
            let e = Vec3::new(1e-6, if i % 2 == 0 { 0.0 } else { 3e-7 }, 2e-3);
            let (c, w) = t.point_box_f64(p, e).unwrap();
            let mx = t.matrix().as_dmat4();
            let u = f64::EPSILON / 2.0;
            for corner in 0..8 {
                let pc = [0, 1, 2].map(|k| {
                    let s = if corner >> k & 1 == 1 { 1.0 } else { -1.0 };
                    q(f64::from(p[k])) + q(f64::from(e[k]) * s)
                });
                for r in 0..3 {
                    let mut img = q(mx.w_axis[r]);
                    for (k, pk) in pc.iter().enumerate() {
                        img += q(mx.col(k)[r]) * pk;
                    }
                    let gap = (img - q(c[r])).abs();
                    assert!(gap <= q(w[r]), "row {r} of case {i}");
                    let mag: f64 = (0..3)
                        .map(|k| (mx.col(k)[r] * f64::from(p[k])).abs())
                        .sum::<f64>()
                        + mx.w_axis[r].abs();
                    let lin: f64 = (0..3).map(|k| mx.col(k)[r].abs() * f64::from(e[k])).sum();
                    if gap > q(lin + 3.0 * u * mag / 16.0) {
                        tight_fails += 1;
                    }
                }
            }
        }
        assert!(tight_fails > 0, "the rounding slack was never needed");
        assert!(Transform::from_f64(build::scale(DVec3::splat(3.0)))
            .unwrap()
            .inverse()
            .point_box_f64(Vec3::ZERO, Vec3::ONE)
            .is_none());
    }
}
