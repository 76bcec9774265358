//! Exact sums of products of `f32` differences in `f64` expansions
//! (Shewchuk's error-free transformations): the exact zero test of a
//! triangle's cross product, at every scale `f32` has.
//!
//! A difference of two `f32` is exactly the sum of two `f64`
//! ([`two_sum`]), a product of two `f64` exactly the sum of two
//! ([`two_product`], by a fused multiply-add), and a sum of `f64` terms is
//! kept exactly as an expansion of non-overlapping terms
//! ([`Expansion::add`]), whose sign is the sign of its largest term. For
//! `f32` inputs nothing leaves `f64`'s normal range on the way: a
//! difference is at most `2¹²⁹`, a product of two at most `2²⁵⁸`, and
//! every term is a multiple of `2⁻²⁹⁸` (two differences' last bits), far
//! above `f64`'s subnormals, so every step is exact.

use glam::Vec3;

/// `a + b` as `(s, e)`, `s = fl(a + b)` and `s + e = a + b` exactly
/// (Knuth's two-sum; exact unless `s` overflows).
#[inline]
#[must_use]
pub fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    (s, (a - (s - bb)) + (b - bb))
}

/// `a·b` as `(p, e)`, `p = fl(a·b)` and `p + e = a·b` exactly (exact
/// unless `p` overflows or `e` underflows `f64`).
#[inline]
#[must_use]
pub fn two_product(a: f64, b: f64) -> (f64, f64) {
    let p = a * b;
    (p, a.mul_add(b, -p))
}

/// An exact sum of `f64` terms, kept as non-overlapping terms in order of
/// increasing magnitude (zeros dropped).
#[derive(Clone, Debug, Default)]
pub struct Expansion(Vec<f64>);

impl Expansion {
    /// Adds `b` exactly (Shewchuk's grow-expansion).
    pub fn add(&mut self, b: f64) {
        let mut q = b;
        let mut out = Vec::with_capacity(self.0.len() + 1);
        for &h in &self.0 {
            let (s, e) = two_sum(q, h);
            if e != 0.0 {
                out.push(e);
            }
            q = s;
        }
        if q != 0.0 {
            out.push(q);
        }
        self.0 = out;
    }

    /// The sign of the exact sum: −1, 0 or 1.
    #[must_use]
    pub fn sign(&self) -> i32 {
        match self.0.last() {
            Some(&x) if x > 0.0 => 1,
            Some(_) => -1,
            None => 0,
        }
    }
}

/// The exact sign of `(b₀ − a₀)(c₁ − a₁) − (b₁ − a₁)(c₀ − a₀)` for `f32`
/// coordinates: the orientation of three points in a plane.
#[must_use]
pub fn orient2d_sign(a: [f32; 2], b: [f32; 2], c: [f32; 2]) -> i32 {
    let d = |p: f32, q: f32| two_sum(f64::from(p), -f64::from(q));
    let (bx, by) = (d(b[0], a[0]), d(b[1], a[1]));
    let (cx, cy) = (d(c[0], a[0]), d(c[1], a[1]));
    let mut sum = Expansion::default();
    for (p, q, negate) in [(bx, cy, false), (by, cx, true)] {
        for x in [p.0, p.1] {
            for y in [q.0, q.1] {
                let (h, l) = two_product(x, y);
                let s = if negate { -1.0 } else { 1.0 };
                sum.add(s * h);
                sum.add(s * l);
            }
        }
    }
    sum.sign()
}

/// Whether the three `f32` points lie exactly on one line (their cross
/// product `(b − a) × (c − a)` is exactly 0): a triangle of zero area,
/// decided at every scale, where the cross product in `f32` underflows to
/// 0 for triangles of `10⁻¹²` and overflows for those of `10²⁰`.
#[must_use]
pub fn collinear(a: Vec3, b: Vec3, c: Vec3) -> bool {
    let on = |i: usize, j: usize| orient2d_sign([a[i], a[j]], [b[i], b[j]], [c[i], c[j]]) == 0;
    on(0, 1) && on(1, 2) && on(2, 0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The orientation is exact where `f64` arithmetic is not: points
    /// whose `f64` determinant cancels to 0 or to the wrong sign, tiny
    /// and huge triangles, and exactly collinear points.
    #[test]
    fn orientation_and_collinearity_are_exact() {
        // exactly collinear at every scale
        for s in [1e-30f32, 1e-12, 1.0, 3e19, 1e30] {
            let (a, b, c) = (Vec3::splat(0.0), Vec3::splat(s), Vec3::splat(2.0 * s));
            assert!(collinear(a, b, c), "scale {s}");
            // a triangle of area s² (its f32 cross product underflows at 1e-30)
            let c = Vec3::new(0.0, s, 0.0);
            let b = Vec3::new(s, 0.0, 0.0);
            assert!(!collinear(a, b, c), "scale {s}");
        }
        // a point off the line by one ulp of a coordinate near 2^24
        let big = 16_777_216.0f32;
        let off = Vec3::new(big, big + 2.0, 0.0);
        assert!(!collinear(Vec3::ZERO, Vec3::new(1.0, 1.0, 0.0), off));
        assert!(collinear(
            Vec3::ZERO,
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(big, big, 0.0)
        ));
        // subnormal coordinates
        let t = f32::from_bits(1);
        assert_eq!(orient2d_sign([0.0, 0.0], [t, 0.0], [0.0, t]), 1);
        assert!(!collinear(
            Vec3::ZERO,
            Vec3::new(t, 0.0, 0.0),
            Vec3::new(0.0, t, 0.0)
        ));
    }

    /// Against exact rationals on random points of random scales (10⁻⁴⁰
    /// to 10³⁸), on exactly collinear ones (some at three unrelated scales,
    /// where the differences and products need more than `f64`), and on
    /// points one ulp off a line, the sign is the exact one. Both signs and
    /// 0 are many.
    #[test]
    fn the_orientation_is_the_exact_sign() {
        use rug::Rational;
        let mut rng = crate::numeric::Rng::new(5);
        let (mut zeros, mut signs) = (0, [0; 3]);
        for case in 0..20_000 {
            let e = rng.range(-130.0, 126.0);
            let s = 2f64.powf(e);
            // points on a grid of 2⁻¹⁰ of the scale, so that a multiple of
            // their difference is exact in f32
            let mut pt =
                || [0, 1].map(|_| ((rng.range(-1.0, 1.0) * 1024.0).round() / 1024.0 * s) as f32);
            let (a, b) = (pt(), pt());
            let k = [-2.0, -1.0, 2.0, 3.0][case % 4];
            let on_line =
                [0, 1].map(|i| (f64::from(a[i]) + k * (f64::from(b[i]) - f64::from(a[i]))) as f32);
            let c = match case % 3 {
                0 => pt(),
                1 => on_line,
                // one ulp off the line
                _ => [crate::numeric::next_up(on_line[0]), on_line[1]],
            };
            // every fourth case: three points of the line y = 3x at three
            // unrelated scales (2⁻¹⁰⁰ to 2¹⁰⁰), exactly collinear, whose
            // differences and products do not fit in f64
            let (a, b, c) = if case % 4 == 3 {
                let mut on = || {
                    let x = (rng.range(1.0, 1000.0).round()
                        * 2f64.powf(rng.range(-100.0, 100.0).round()))
                        as f32;
                    [x, 3.0 * x]
                };
                (on(), on(), on())
            } else {
                (a, b, c)
            };
            if !c.iter().all(|x| x.is_finite()) {
                continue;
            }
            let q = |x: f32| Rational::from_f32(x).unwrap();
            let det = (q(b[0]) - q(a[0])) * (q(c[1]) - q(a[1]))
                - (q(b[1]) - q(a[1])) * (q(c[0]) - q(a[0]));
            let exact = det.cmp0() as i32;
            assert_eq!(orient2d_sign(a, b, c), exact, "{a:?} {b:?} {c:?}");
            zeros += i32::from(exact == 0);
            signs[(exact + 1) as usize] += 1;
        }
        assert!(signs.iter().all(|&n| n > 100), "{signs:?}");
        assert!(zeros > 1000, "{zeros} zeros");
    }
}
