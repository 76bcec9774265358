//! Real roots of `a·t² + b·t + c = 0` in `f32`, by named methods.
//!
//! Every solver here is total: it returns the roots in increasing order, or
//! `None`, and never NaN, never divides by zero. Shared rules:
//! - `a = 0` (a ray parallel to a cylinder's axis, or along a cone's surface
//!   line): the equation is linear, `t = −c/b`, returned as a double root; with
//!   `b = 0` too there is no root (the ray never meets the surface, or lies in
//!   it, which counts as no crossing).
//! - a negative discriminant: no root; a zero discriminant: a double root (an
//!   exact tangency is a hit).
//! - a NaN coefficient or one that overflowed to `±inf`: no root (the caller's
//!   squares overflowed; the `extreme_values` family measures where).
//! - `b² − 4ac` overflowing: the coefficients are rescaled by one power of two
//!   (exact, the roots do not change) and the discriminant recomputed.
//!
//! See docs/precision-pitfalls.md, "cancellation in the quadratic formula".

use super::Interval;

/// The textbook formula `(−b ∓ √(b² − 4ac)) / 2a`.
///
/// Precision: when `b² ≫ |4ac|`, one of `−b ± √disc` subtracts two nearly equal
/// numbers and that root loses about `log₂(b²/|4ac|)` bits (catastrophic
/// cancellation). It is here as the baseline that shows the loss.
#[must_use]
pub fn textbook(a: f32, b: f32, c: f32) -> Option<(f32, f32)> {
    let (a, b, c, disc) = prepare(a, b, c)?;
    with_disc(a, b, c, disc, textbook_roots)
}

/// The q-form of the lecture (and of pbrt): `q = −½(b + sign(b)·√disc)`,
/// `t₀ = q/a`, `t₁ = c/q`.
///
/// Precision: `b` and `sign(b)·√disc` have the same sign, so forming `q` never
/// cancels; each root is then one division away from `q`. What remains is the
/// rounding of `disc = b² − 4ac` itself, which cancels when `b² ≈ 4ac`
/// (grazing rays) and when the coefficients are large and the answer small
/// (far origins): see the Hearn–Baker rewrite.
#[must_use]
pub fn qform(a: f32, b: f32, c: f32) -> Option<(f32, f32)> {
    let (a, b, c, disc) = prepare(a, b, c)?;
    with_disc(a, b, c, disc, qform_roots)
}

/// The textbook formula with a discriminant the caller computed (for
/// example by the Hearn–Baker rewrite); the rules for `a = 0` and a negative
/// discriminant are those of [`textbook`].
#[must_use]
pub fn textbook_with(a: f32, b: f32, c: f32, disc: f32) -> Option<(f32, f32)> {
    with_disc(a, b, c, disc, textbook_roots)
}

/// The q-form with a discriminant the caller computed.
#[must_use]
pub fn qform_with(a: f32, b: f32, c: f32, disc: f32) -> Option<(f32, f32)> {
    with_disc(a, b, c, disc, qform_roots)
}

/// The shared rules: no root for a non-finite coefficient or a negative or
/// non-finite discriminant, the linear equation for `a = 0`, else `roots`.
fn with_disc(
    a: f32,
    b: f32,
    c: f32,
    disc: f32,
    roots: fn(f32, f32, f32, f32) -> (f32, f32),
) -> Option<(f32, f32)> {
    if !(a.is_finite() && b.is_finite() && c.is_finite()) {
        return None;
    }
    if a == 0.0 {
        return linear(b, c);
    }
    if !(disc >= 0.0) || !disc.is_finite() {
        return None;
    }
    Some(roots(a, b, c, disc))
}

fn textbook_roots(a: f32, b: f32, _c: f32, disc: f32) -> (f32, f32) {
    let s = disc.sqrt();
    let two_a = 2.0 * a;
    ordered((-b - s) / two_a, (-b + s) / two_a)
}

fn qform_roots(a: f32, b: f32, c: f32, disc: f32) -> (f32, f32) {
    let q = -0.5 * (b + disc.sqrt().copysign(b));
    if q == 0.0 {
        // b = 0 and disc = 0, hence c = 0: the double root t = 0.
        return (0.0, 0.0);
    }
    ordered(q / a, c / q)
}

/// The q-form in `f64`, with the same rules (no rescaling is needed: `f32`
/// inputs cannot overflow `f64` squares).
#[must_use]
pub fn qform_f64(a: f64, b: f64, c: f64) -> Option<(f64, f64)> {
    if !(a.is_finite() && b.is_finite() && c.is_finite()) {
        return None;
    }
    if a == 0.0 {
        if b == 0.0 {
            return None;
        }
        let t = -c / b;
        return t.is_finite().then_some((t, t));
    }
    let disc = b * b - 4.0 * a * c;
    if !(disc >= 0.0) || !disc.is_finite() {
        return None;
    }
    let q = -0.5 * (b + disc.sqrt().copysign(b));
    if q == 0.0 {
        return Some((0.0, 0.0));
    }
    let (t0, t1) = (q / a, c / q);
    Some(if t0 <= t1 { (t0, t1) } else { (t1, t0) })
}

/// The q-form in interval arithmetic (pbrt-v4's `Quadratic` on intervals):
/// roots as intervals ordered by their lower ends. `None` when the whole
/// discriminant interval is negative, or `a` may be 0 and `b` is 0 too.
/// When `a` contains 0 the linear root is used if `a` is exactly 0.
#[must_use]
pub fn qform_interval(
    a: Interval,
    b: Interval,
    c: Interval,
    disc: Interval,
) -> Option<(Interval, Interval)> {
    if !(a.is_finite() && b.is_finite() && c.is_finite()) {
        return None;
    }
    if a.lo == 0.0 && a.hi == 0.0 {
        if b.contains_zero() {
            return None;
        }
        let t = -c / b;
        return Some((t, t));
    }
    if !disc.is_finite() || disc.hi < 0.0 {
        return None;
    }
    let rd = disc.sqrt();
    let q = if b.mid() < 0.0 {
        Interval::exact(-0.5) * (b - rd)
    } else {
        Interval::exact(-0.5) * (b + rd)
    };
    let (t0, t1) = (q / a, c / q);
    Some(if t0.lo <= t1.lo { (t0, t1) } else { (t1, t0) })
}

/// Checks the coefficients and computes the discriminant, rescaling when
/// `b² − 4ac` overflows. `None` for NaN or infinite coefficients, a negative
/// discriminant, or a degenerate linear equation.
fn prepare(a: f32, b: f32, c: f32) -> Option<(f32, f32, f32, f32)> {
    if !(a.is_finite() && b.is_finite() && c.is_finite()) {
        return None;
    }
    if a == 0.0 {
        return Some((a, b, c, 0.0));
    }
    let mut disc = b * b - 4.0 * a * c;
    let (mut a, mut b, mut c) = (a, b, c);
    if !disc.is_finite() {
        // Scale so the largest coefficient is in [1, 2): exact (a power of two)
        // unless a small coefficient falls into the subnormals.
        let m = a.abs().max(b.abs()).max(c.abs());
        let k = m.log2().floor() as i32;
        let s = 2.0f32.powi(-k.clamp(-126, 127));
        (a, b, c) = (a * s, b * s, c * s);
        disc = b * b - 4.0 * a * c;
    }
    if disc < 0.0 || !disc.is_finite() {
        return None;
    }
    Some((a, b, c, disc))
}

fn linear(b: f32, c: f32) -> Option<(f32, f32)> {
    if b == 0.0 {
        return None;
    }
    let t = -c / b;
    t.is_finite().then_some((t, t))
}

fn ordered(t0: f32, t1: f32) -> (f32, f32) {
    if t0 <= t1 {
        (t0, t1)
    } else {
        (t1, t0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn simple_roots() {
        for f in [textbook, qform] {
            assert_eq!(f(1.0, -3.0, 2.0), Some((1.0, 2.0)));
            assert_eq!(f(1.0, 0.0, 1.0), None);
            assert_eq!(f(1.0, -2.0, 1.0), Some((1.0, 1.0)));
            assert_eq!(f(1.0, 0.0, 0.0), Some((0.0, 0.0)));
            assert_eq!(f(-1.0, 3.0, -2.0), Some((1.0, 2.0)));
        }
    }

    #[test]
    fn linear_and_degenerate() {
        for f in [textbook, qform] {
            assert_eq!(f(0.0, 2.0, -4.0), Some((2.0, 2.0)));
            assert_eq!(f(0.0, 0.0, 1.0), None);
            assert_eq!(f(0.0, 0.0, 0.0), None);
            assert_eq!(f(f32::NAN, 1.0, 1.0), None);
            assert_eq!(f(1.0, f32::INFINITY, 1.0), None);
        }
    }

    #[test]
    fn overflowing_discriminant_is_rescaled() {
        // b² overflows f32; the roots are ≈ −3e20 and ≈ −1/3.
        for f in [textbook, qform] {
            let (t0, t1) = f(1.0, 3e20, 1e20).unwrap();
            assert!(t0.is_finite() && t1.is_finite(), "{t0} {t1}");
            assert!((t0 / -3e20 - 1.0).abs() < 1e-6);
        }
        let (_, t1) = qform(1.0, 3e20, 1e20).unwrap();
        assert!((t1 * -3.0 - 1.0).abs() < 1e-6);
    }

    #[test]
    fn qform_keeps_the_small_root_that_textbook_loses() {
        // t² − 1e4 t + 1 = 0: small root ≈ 1e-4 (1.00000001e-4).
        let exact = 1.0e-4_f64 + 1.0e-12;
        let (q, _) = qform(1.0, -1.0e4, 1.0).unwrap();
        let (t, _) = textbook(1.0, -1.0e4, 1.0).unwrap();
        let rel = |x: f32| ((x as f64 - exact) / exact).abs();
        assert!(rel(q) < 1e-7, "qform {}", rel(q));
        assert!(rel(t) > 1e-3, "textbook {}", rel(t));
    }
}
