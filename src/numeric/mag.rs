//! Value–magnitude arithmetic in `f64`: the certified method's first,
//! static level. Each number is carried as its `f64` value `v` and a
//! magnitude `m`, the same expression evaluated on absolute values (a sum's
//! magnitude is the sum of its operands', a product's their product), and
//! its error is bounded a priori, once, at the end: `|v − exact| ≤ θ·m`
//! with `θ = 2⁻⁴⁰` ([`THETA`]). No radius is propagated and nothing is
//! rounded outward, so an operation costs two `f64` operations, where a
//! [`Ball`] operation costs about ten and a branch.
//!
//! **Why `θ·m` bounds the error.** Say a quantity is at level `λ` when
//! `|v − exact| ≤ λ·m` and `|v| ≤ m`. An input is at level `η = 2⁻⁴⁶`: its
//! magnitude is `max(|v|, 2⁴⁶ r)` for a value known to radius `r`
//! ([`Mag::input`]). With `u = 2⁻⁵³`:
//!
//! - a sum or difference of operands at levels `λ₁, λ₂` is at level
//!   `max(λ₁, λ₂) + 2u` (the operands' errors are at most `λ(m₁ + m₂)`,
//!   the rounding `u|v| ≤ u(m₁ + m₂)`, and the magnitude, rounded, no
//!   less than `(m₁ + m₂)(1 − u)`);
//! - a product, at level `λ₁ + λ₂ + λ₁λ₂ + 2u`
//!   (`|v₁v₂ − x₁x₂| ≤ |v₁||v₂ − x₂| + |x₂||v₁ − x₁|`);
//! - a quotient `x/y` whose divisor has `m_y ≤ 2²⁰ |v_y|`, at level
//!   `max(λ₁, λ₂)(1 + 2⁻¹⁹) + 2u` with magnitude `(m_x + |v|·m_y)/|v_y|`
//!   (`|x̃/ỹ − x/y| ≤ (λ m_x + |x/y| λ m_y) / (|ỹ| − λ m_y)`); any other
//!   divisor gives an unknown result (`m = ∞`);
//! - a square root of `x` with `v_x > θ m_x`, at level `λ + 2u` with
//!   magnitude `m_x / √v_x` (`|√x̃ − √x| = |x̃ − x| / (√x̃ + √x)`).
//!
//! The magnitudes are `≥ |v|` in every case (rounding is monotone). The
//! certified method's quantities are at most quartic in the inputs (the
//! discriminant), then a square root, a sum and two quotients (the roots),
//! then a product and a sum (the hit point): with inputs at `128u`, the
//! discriminant is at about `530u`, the roots at about `540u` and the point
//! at about `680u < 2⁻⁴³`. [`THETA`] is eight times that, which also covers
//! the rounding of `θ·m` itself and of `v ± θ·m` (each below `u·m`).
//!
//! **Range.** The relative bounds ignore underflow. A constant or input
//! whose magnitude is neither 0 nor in `[2⁻¹⁵⁰, 2¹⁵⁰]` is unknown, so every
//! product of degree up to 6 and every quotient of the method's is 0 or in
//! `[2⁻⁹⁰⁰, 2⁹⁰⁰]`: an underflow (at most the smallest subnormal, `2⁻¹⁰⁷⁴`)
//! is then below `2⁻¹⁷⁴` of the magnitude of the operation it happens in,
//! which no level above notices. A ray or shape outside that range goes to
//! the ball level, which tracks underflow.
//!
//! **Unknown values** have `m = ∞` (or NaN, from `∞ · 0`): they are not
//! [`Mag::is_finite`], and every decision the method takes checks that
//! first.

use std::ops::{Add, Div, Mul, Neg, Sub};

use super::{Ball, Real};

/// The a-priori relative bound: `|v − exact| ≤ THETA · m` for every
/// quantity the certified method's static level decides on.
pub const THETA: f64 = 1.0 / (1u64 << 40) as f64;

/// The inputs' level, `2⁻⁴⁶`: an input's magnitude is at least `2⁴⁶` times
/// its radius.
const INPUT_SCALE: f64 = (1u64 << 46) as f64;

/// The range a nonzero input magnitude must lie in, `[2⁻¹⁵⁰, 2¹⁵⁰]`.
const SMALLEST: f64 = 1.0 / (1u128 << 100) as f64 / (1u64 << 50) as f64;
const LARGEST: f64 = (1u128 << 100) as f64 * (1u64 << 50) as f64;

/// A real number as its `f64` value and the magnitude that bounds its error
/// (see the module's documentation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mag {
    /// The `f64` value.
    pub v: f64,
    /// The magnitude (never below `|v|`; `∞` or NaN when nothing is known).
    pub m: f64,
}

/// Nothing known.
const UNKNOWN: Mag = Mag {
    v: 0.0,
    m: f64::INFINITY,
};

/// `m` itself where it is 0 or in range, else unknown (`∞`).
#[inline]
fn ranged(v: f64, m: f64) -> Mag {
    if m == 0.0 || (SMALLEST..=LARGEST).contains(&m) {
        Mag { v, m }
    } else {
        Mag {
            v,
            m: f64::INFINITY,
        }
    }
}

impl Mag {
    /// An input known to the ball `b`: magnitude `max(|v|, 2⁴⁶ r)`, so that
    /// its radius is at most `2⁻⁴⁶` of it; unknown out of range.
    #[must_use]
    #[inline]
    pub fn input(b: Ball) -> Mag {
        ranged(b.v, b.v.abs().max(b.r * INPUT_SCALE))
    }

    /// The bound `θ·m` on the error.
    #[must_use]
    #[inline]
    pub fn err(self) -> f64 {
        THETA * self.m
    }

    /// Whether the value and the magnitude are finite (the bound is known).
    #[must_use]
    #[inline]
    pub fn is_finite(self) -> bool {
        self.v.is_finite() && self.m.is_finite()
    }

    /// Whether the exact value is certainly above 0 (false when unknown).
    #[must_use]
    #[inline]
    pub fn positive(self) -> bool {
        self.m.is_finite() && self.v > self.err()
    }

    /// Whether the exact value is certainly below 0 (false when unknown).
    #[must_use]
    #[inline]
    pub fn negative(self) -> bool {
        self.m.is_finite() && self.v < -self.err()
    }

    /// The ball `v ± θ·m`, which holds the exact value (radius ∞ when
    /// unknown).
    #[must_use]
    #[inline]
    pub fn ball(self) -> Ball {
        Ball {
            v: self.v,
            r: if self.m.is_finite() {
                self.err()
            } else {
                f64::INFINITY
            },
        }
    }
}

impl Add for Mag {
    type Output = Mag;
    #[inline]
    fn add(self, o: Mag) -> Mag {
        Mag {
            v: self.v + o.v,
            m: self.m + o.m,
        }
    }
}

impl Sub for Mag {
    type Output = Mag;
    #[inline]
    fn sub(self, o: Mag) -> Mag {
        Mag {
            v: self.v - o.v,
            m: self.m + o.m,
        }
    }
}

impl Neg for Mag {
    type Output = Mag;
    #[inline]
    fn neg(self) -> Mag {
        Mag {
            v: -self.v,
            m: self.m,
        }
    }
}

impl Mul for Mag {
    type Output = Mag;
    #[inline]
    fn mul(self, o: Mag) -> Mag {
        Mag {
            v: self.v * o.v,
            m: self.m * o.m,
        }
    }
}

impl Div for Mag {
    type Output = Mag;
    /// Known only where the divisor's magnitude is within `2²⁰` of its
    /// value (so its error is far below it).
    #[inline]
    fn div(self, o: Mag) -> Mag {
        let d = o.v.abs();
        if !(o.m <= d * (1u64 << 20) as f64) {
            return UNKNOWN;
        }
        let v = self.v / o.v;
        // rounded up enough: the (1 + 2⁻¹⁹) of the level and the few
        // roundings of this formula
        Mag {
            v,
            m: (self.m + v.abs() * o.m) / d * (1.0 + 1.0 / (1u64 << 18) as f64),
        }
    }
}

impl Real for Mag {
    /// Exact; always in range (a nonzero `f32` is between `2⁻¹⁴⁹` and
    /// `2¹²⁸` in magnitude), unknown only if not finite.
    fn of(x: f32) -> Mag {
        let v = f64::from(x);
        Mag { v, m: v.abs() }
    }
    /// The `f64` value known to `r64`, as [`Mag::input`] takes it.
    fn derived(_: f32, x64: f64, r64: f64) -> Mag {
        Mag::input(Ball { v: x64, r: r64 })
    }
    /// Known only where the value is certainly positive.
    fn sqrt(self) -> Mag {
        if !self.positive() {
            return UNKNOWN;
        }
        let s = self.v.sqrt();
        Mag {
            v: s,
            m: self.m / s * (1.0 + 1.0 / (1u64 << 40) as f64),
        }
    }
    fn is_zero(self) -> bool {
        self.v == 0.0 && self.m == 0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rug::Rational;

    fn exact(x: f64) -> Rational {
        Rational::from_f64(x).unwrap()
    }

    /// The bound holds on a computation that cancels badly (a far origin's
    /// `c = |o|² − r²` and discriminant), checked against exact rationals,
    /// and an error planted above it is caught.
    #[test]
    fn the_bound_holds_where_the_sum_cancels() {
        let (o, d, r) = ([1.0e6f32, 0.5, -3.25e-3], [-1.0f32, 1.0e-6, 7.0e-7], 1.0f32);
        let mo = o.map(Mag::of);
        let md = d.map(Mag::of);
        let a = md[0].sq() + md[1].sq() + md[2].sq();
        let b = Mag::of(2.0) * (md[0] * mo[0] + md[1] * mo[1] + md[2] * mo[2]);
        let c = mo[0].sq() + mo[1].sq() + mo[2].sq() - Mag::of(r).sq();
        let disc = b.sq() - Mag::of(4.0) * a * c;
        let eo = o.map(|x| exact(f64::from(x)));
        let ed = d.map(|x| exact(f64::from(x)));
        let dot = |x: &[Rational; 3], y: &[Rational; 3]| {
            Rational::from(&x[0] * &y[0])
                + Rational::from(&x[1] * &y[1])
                + Rational::from(&x[2] * &y[2])
        };
        let ea = dot(&ed, &ed);
        let eb = Rational::from(2) * dot(&ed, &eo);
        let ec = dot(&eo, &eo) - exact(f64::from(r)).square();
        let edisc = eb.clone().square() - Rational::from(4) * ea * ec;
        for (m, e) in [(b, eb), (disc, edisc)] {
            let gap = (exact(m.v) - e).abs();
            assert!(gap <= exact(m.err()), "{m:?}");
            // the bound is not vacuous: 2⁻³⁰ of the magnitude would be
            // caught as outside it
            assert!(exact(m.err()) < exact(m.m / f64::from(1u32 << 30)));
        }
    }

    /// Out-of-range inputs, a divisor near 0 and the root of a value not
    /// certainly positive are unknown, and unknown values decide nothing.
    #[test]
    fn unknown_values_decide_nothing() {
        let tiny = Mag::input(Ball { v: 1.0e-60, r: 0.0 });
        assert!(!tiny.is_finite() && !tiny.positive() && !tiny.negative());
        assert!(Mag::of(0.0).is_finite() && Mag::of(0.0).is_zero());
        let near_zero = Mag { v: 1.0e-20, m: 1.0 };
        assert!(!(Mag::of(1.0) / near_zero).is_finite());
        assert!(!near_zero.sqrt().is_finite());
        let poisoned = tiny * Mag::of(0.0);
        assert!(!poisoned.is_finite() && !poisoned.positive() && !poisoned.negative());
        assert_eq!(poisoned.ball().r, f64::INFINITY);
        let wide = Mag::input(Ball { v: 1.0, r: 1.0e-10 });
        assert!(wide.m >= 1.0e-10 * INPUT_SCALE);
    }
}
