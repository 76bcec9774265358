//! Spawning rays off a quadric: a per-axis bound on how far a hit point is
//! from the true surface, computed only when a ray is spawned, so that a
//! camera ray pays nothing for it.

use glam::{DVec3, Vec3};

use super::clip::reach;
use super::{Equation, Quadric, Surface};
use crate::numeric::Interval;

impl<S: Surface> Quadric<S> {
    /// A per-axis bound, in object space, for spawning rays off the world
    /// point `p_world` that any `f32` or `f64` method found (pbrt-v3's
    /// `pError`, which those methods do not carry), at the object point `p`
    /// it maps to in `f64`. Three parts, each rounded up:
    ///
    /// 1. **Distance to the surface**: `|p − q|` for the nearby surface point
    ///    `q` of [`Surface::surface_point`], plus `2⁻⁴⁰` of the shape's size
    ///    for `q`'s own `f64` error. The box `p ± (1.)` holds `q`, a point of
    ///    the surface, so an origin moved off `p` along the normal by the
    ///    box's extent ([`spawn_ray`](crate::geometry::spawn_ray)) lies on
    ///    the normal's side of the tangent plane at `q`: for the convex
    ///    quadrics, outside the solid.
    /// 2. **The `f32` equation's resolution**: a spawned ray is intersected
    ///    again by an `f32` method, whose constant term `c = F(o)` (the
    ///    implicit function at the ray's origin) carries its own rounding; an
    ///    origin closer to the surface than that error can land on the wrong
    ///    side of the zero set the method sees, and the near root change
    ///    sign: a self-hit. `c` is evaluated at `p` in interval arithmetic
    ///    ([`Surface::equation`] with [`Interval`]): the interval holds both
    ///    the exact `F(p)` and the `f32` evaluation (each `f32` operation
    ///    rounds to nearest, inside the outward-rounded interval of the same
    ///    operation), so its width over `|∇F(p)|` (the `b` coefficient of the
    ///    ray `p + t·eᵢ` is `∂F/∂xᵢ`, in `f64`) bounds how far the two zero
    ///    sets are apart near `p` (`√width` where `|∇F|² ≤ width`, at and
    ///    next to a double point such as a cone's apex). Added on every
    ///    axis (the offset along a unit normal `n` is then at least this, as
    ///    `|n|₁ ≥ 1`). Zero for the disk: `h − o_z` keeps its sign in any
    ///    rounding.
    ///
    /// Each part is needed: pbrt-v3's reintersection test at its ranges
    /// (tests/reintersect.rs; docs/precision-pitfalls.md, "Self-intersection
    /// on every quadric") finds self-hits without part 2 on the hyperboloid
    /// and without part 3 on a placed cylinder, and none with all three.
    /// 3. **The world-to-object transform of the spawned origin**, in `f32`:
    ///    `γ₃ (Σⱼ |mᵢⱼ pⱼ| + |mᵢ₃|)` on axis `i` for the world point `p_w`
    ///    (zero under the identity).
    ///
    /// Returns the object point and the bound; `None` where any part is not
    /// finite.
    #[must_use]
    pub fn object_spawn_error(&self, p_world: Vec3) -> Option<(Vec3, Vec3)> {
        let w2o = self.common.world_to_object();
        let p64 = w2o.point_f64(p_world.as_dvec3());
        let p = p64.as_vec3();
        let q = self.surface.surface_point(p64);
        let b = self.surface.object_bound();
        let size = f64::from(b.min.abs().max(b.max.abs()).max_element());
        let slack = size * 2f64.powi(-40);
        let resolution = self.f32_resolution(p)?;
        // the f32 transform of a new origin (part 3), and the f64 one that
        // took the world point to `p64` here (2⁻²⁹ of it: f64's unit
        // roundoff over f32's)
        let transform = w2o.point_error_f32(p_world) * (1.0 + 2f32.powi(-29));
        let e = Vec3::from_array(std::array::from_fn(|i| {
            crate::numeric::f32_up(
                (p64[i] - q[i]).abs() + slack + resolution + f64::from(transform[i]),
            )
        }));
        e.is_finite().then_some((p, e))
    }

    /// [`Quadric::object_spawn_error`] as a world-space box about the world
    /// point: the object box `p ± e` through the object-to-world transform
    /// in interval arithmetic, measured from `p_world`.
    #[must_use]
    pub fn world_spawn_error(&self, p_world: Vec3) -> Option<Vec3> {
        let (p, e) = self.object_spawn_error(p_world)?;
        Some(self.world_box(p, e, p_world))
    }

    /// The world image of the object box `p ± e`, as a per-axis distance
    /// from the world point `pw` (rounded up).
    pub(super) fn world_box(&self, p: Vec3, e: Vec3, pw: Vec3) -> Vec3 {
        if let Some((c, w)) = self.common.object_to_world.point_box_f64(p, e) {
            // the farther side of `c ± w` from `pw`, rounded up (the
            // subtraction's own rounding, `u` of it, charged twice)
            let far = (c - pw.as_dvec3()).abs() + w;
            let far = far * (1.0 + f64::EPSILON);
            return Vec3::new(
                crate::numeric::f32_up(far.x),
                crate::numeric::f32_up(far.y),
                crate::numeric::f32_up(far.z),
            );
        }
        let bx: [Interval; 3] = std::array::from_fn(|i| Interval {
            lo: crate::numeric::next_down(p[i] - e[i]),
            hi: crate::numeric::next_up(p[i] + e[i]),
        });
        let w = self.common.object_to_world.point_interval(bx);
        reach(w, pw)
    }

    /// Part 2 of [`Quadric::object_spawn_error`]: the width of the interval `c` at
    /// `p` over `|∇F(p)|`.
    pub(super) fn f32_resolution(&self, p: Vec3) -> Option<f64> {
        let o = [
            Interval::exact(p.x),
            Interval::exact(p.y),
            Interval::exact(p.z),
        ];
        let zero = [Interval::exact(0.0); 3];
        let c = match self.surface.equation::<Interval>(o, zero) {
            Equation::Quadratic { c, .. } => c,
            Equation::None | Equation::Linear(_) => return Some(0.0),
        };
        let grad = DVec3::from_array(std::array::from_fn(|i| {
            let mut e = [0.0f64; 3];
            e[i] = 1.0;
            match self.surface.equation::<f64>(p.as_dvec3().to_array(), e) {
                Equation::Quadratic { b, .. } => b,
                Equation::None | Equation::Linear(_) => 0.0,
            }
        }));
        let width = f64::from(c.hi) - f64::from(c.lo);
        if width == 0.0 {
            return Some(0.0);
        }
        // Where the gradient vanishes (a cone's apex, a waistless
        // hyperboloid's) the first-order bound does not hold; near such a
        // double point `F` grows with the square of the distance (its
        // quadratic terms have coefficient 1 in x and y), so the zero sets
        // part by about `√width`, where `width / |∇F|` overstates it: the
        // smaller of the two is charged (`width / |∇F|` wherever
        // `|∇F|² > width`, which is everywhere but the double point's
        // neighbourhood).
        let g = grad.length();
        let r = if g * g > width {
            width / g
        } else {
            width.sqrt()
        };
        r.is_finite().then_some(r)
    }
}
