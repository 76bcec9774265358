use glam::Vec3;

use super::Ray;

/// An axis-aligned box. An empty box has `min > max` on every axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds3 {
    /// The low corner.
    pub min: Vec3,
    /// The high corner.
    pub max: Vec3,
}

impl Default for Bounds3 {
    fn default() -> Self {
        Self::EMPTY
    }
}

/// `gamma(n) = n·ε / (1 − n·ε)` with `ε = 2⁻²⁴`: the bound on the relative
/// error of `n` rounded `f32` operations (Higham's γₙ, as pbrt uses it).
#[must_use]
pub const fn gamma(n: i32) -> f32 {
    let e = f32::EPSILON * 0.5;
    (n as f32 * e) / (1.0 - n as f32 * e)
}

impl Bounds3 {
    /// The empty box: the union identity.
    pub const EMPTY: Bounds3 = Bounds3 {
        min: Vec3::splat(f32::INFINITY),
        max: Vec3::splat(f32::NEG_INFINITY),
    };

    /// The box spanned by two corners, in any order.
    #[must_use]
    pub fn new(a: Vec3, b: Vec3) -> Self {
        Self {
            min: a.min(b),
            max: a.max(b),
        }
    }

    /// Whether the box holds no point.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.min.cmpgt(self.max).any()
    }

    /// The smallest box holding both.
    #[must_use]
    pub fn union(&self, o: &Bounds3) -> Bounds3 {
        Bounds3 {
            min: self.min.min(o.min),
            max: self.max.max(o.max),
        }
    }

    /// The box both boxes contain (empty where they do not meet).
    #[must_use]
    pub fn intersection(&self, o: &Bounds3) -> Bounds3 {
        Bounds3 {
            min: self.min.max(o.min),
            max: self.max.min(o.max),
        }
    }

    /// The smallest box holding this one and `p`.
    #[must_use]
    pub fn union_point(&self, p: Vec3) -> Bounds3 {
        Bounds3 {
            min: self.min.min(p),
            max: self.max.max(p),
        }
    }

    /// The eight corners.
    #[must_use]
    pub fn corners(&self) -> [Vec3; 8] {
        let (a, b) = (self.min, self.max);
        [
            Vec3::new(a.x, a.y, a.z),
            Vec3::new(b.x, a.y, a.z),
            Vec3::new(a.x, b.y, a.z),
            Vec3::new(b.x, b.y, a.z),
            Vec3::new(a.x, a.y, b.z),
            Vec3::new(b.x, a.y, b.z),
            Vec3::new(a.x, b.y, b.z),
            Vec3::new(b.x, b.y, b.z),
        ]
    }

    /// The centre point.
    #[must_use]
    pub fn centroid(&self) -> Vec3 {
        (self.min + self.max) * 0.5
    }

    /// `max - min`.
    #[must_use]
    pub fn diagonal(&self) -> Vec3 {
        self.max - self.min
    }

    /// Surface area (0 for an empty box).
    #[must_use]
    pub fn surface_area(&self) -> f32 {
        if self.is_empty() {
            return 0.0;
        }
        let d = self.diagonal();
        2.0 * (d.x * d.y + d.y * d.z + d.z * d.x)
    }

    /// The largest absolute coordinate of either corner: the scale against which
    /// rounding errors of points in the box are measured.
    #[must_use]
    pub fn magnitude(&self) -> f32 {
        self.min.abs().max(self.max.abs()).max_element()
    }

    /// The box grown by `delta` on every side.
    #[must_use]
    pub fn expand(&self, delta: f32) -> Bounds3 {
        Bounds3 {
            min: self.min - Vec3::splat(delta),
            max: self.max + Vec3::splat(delta),
        }
    }

    /// Whether `p` is inside or on the box.
    #[must_use]
    pub fn contains(&self, p: Vec3) -> bool {
        p.cmpge(self.min).all() && p.cmple(self.max).all()
    }

    /// Conservative slab test: the ray's parameter interval `(t0, t1)` inside the
    /// box grown by `margin`, clipped to `(0, ray.tmax]`, or `None`.
    ///
    /// Conservative means: it never answers `None` for a ray that exactly meets
    /// the (grown) box. The far slab distance is scaled by `1 + 2γ₃` to cover the
    /// rounding of `(b − o)·(1/d)` (pbrt-v3, section 3.9.2). The near and far
    /// planes of each slab are chosen by the sign bit of `1/d`, not by comparing
    /// the two distances: a zero direction component gives `±inf` distances,
    /// and where the origin lies on a slab plane `0·inf = NaN`, which the
    /// comparisons ignore; a `−0` component (`1/d = −inf`) then still names
    /// the right plane as the near one, as a comparison of `NaN` with `−inf`
    /// cannot. `inv_d` is `1/ray.d`, computed once per ray.
    #[must_use]
    pub fn intersect_p(&self, ray: &Ray, inv_d: Vec3, margin: f32) -> Option<(f32, f32)> {
        let mut t0 = 0.0f32;
        let mut t1 = ray.tmax;
        let lo = self.min - Vec3::splat(margin);
        let hi = self.max + Vec3::splat(margin);
        for i in 0..3 {
            let (near, far) = if inv_d[i].is_sign_negative() {
                (hi[i], lo[i])
            } else {
                (lo[i], hi[i])
            };
            let tn = (near - ray.o[i]) * inv_d[i];
            let tf = (far - ray.o[i]) * inv_d[i] * (1.0 + 2.0 * gamma(3));
            if tn > t0 {
                t0 = tn;
            }
            if tf < t1 {
                t1 = tf;
            }
            if t0 > t1 {
                return None;
            }
        }
        Some((t0, t1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slab_test_hits_and_misses() {
        let b = Bounds3::new(Vec3::splat(-1.0), Vec3::splat(1.0));
        let r = Ray::new(Vec3::new(0.0, 0.0, -5.0), Vec3::Z);
        let (t0, t1) = b.intersect_p(&r, r.d.recip(), 0.0).unwrap();
        assert!((t0 - 4.0).abs() < 1e-6 && (t1 - 6.0).abs() < 1e-5);
        let miss = Ray::new(Vec3::new(2.0, 0.0, -5.0), Vec3::Z);
        assert!(b.intersect_p(&miss, miss.d.recip(), 0.0).is_none());
        // the ray lies in the face plane x = 1: 0·inf = NaN must not reject it
        let edge = Ray::new(Vec3::new(1.0, 0.0, -5.0), Vec3::Z);
        assert!(b.intersect_p(&edge, edge.d.recip(), 0.0).is_some());
        let short = Ray::with_tmax(Vec3::new(0.0, 0.0, -5.0), Vec3::Z, 3.0);
        assert!(b.intersect_p(&short, short.d.recip(), 0.0).is_none());
    }

    #[test]
    fn empty_box_union_identity() {
        let b = Bounds3::new(Vec3::ZERO, Vec3::ONE);
        assert!(Bounds3::EMPTY.is_empty());
        assert_eq!(Bounds3::EMPTY.union(&b), b);
        assert_eq!(Bounds3::EMPTY.surface_area(), 0.0);
    }
}
