//! Midpoint–radius ("ball") arithmetic in `f64`: a real number known to lie
//! in `[v − r, v + r]`. Each operation rounds its midpoint to nearest and
//! grows the radius by the propagated radii and a bound on that rounding
//! (`u·|v|`), the radius itself computed with a factor `1 + k·u` over the
//! `k` roundings of its own formula, so that it is never below the true
//! bound. `u = 2⁻⁵³`.
//!
//! **Underflow.** A result or a radius term below `2⁻⁹⁶⁹` may have lost up
//! to half the smallest subnormal to underflow; only then is a few times
//! that subnormal added to the radius ([`underflow_safe`]). An exact zero (a sum
//! that cancels, a product with an exact zero factor) keeps radius 0. This
//! matters for speed as much as for tightness: on x86-64 a multiplication
//! with a subnormal operand or result takes a microcode assist, tens of
//! times the cost of a plain one, and a subnormal radius on every exact
//! zero (a transform's zero entries, a coordinate that is 0) would put one
//! on every later operation.
//!
//! The certified method's second level: far cheaper than intervals whose
//! ends are rounded outward one operation at a time, and 2²⁹ times tighter
//! than `f32` intervals, so that most rays the `f32` intervals leave
//! undecided are decided here.

use std::ops::{Add, Div, Mul, Neg, Sub};

use super::Real;

/// A real number in `[v − r, v + r]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ball {
    /// The midpoint.
    pub v: f64,
    /// The radius (never negative; infinite when nothing is known).
    pub r: f64,
}

const U: f64 = f64::EPSILON / 2.0;
const ETA: f64 = f64::from_bits(1);
/// `2⁻⁹⁶⁹`: below this, a product or a radius term may have underflowed
/// (its rounding is no longer within `u` of it).
const TINY: f64 = f64::MIN_POSITIVE * (1u64 << 53) as f64;

/// `r` as a bound that survives underflow: itself when it is 0 (an exact
/// result) or far from underflow, else widened by four smallest subnormals,
/// as every ball operation's radius is.
#[must_use]
#[inline]
pub fn underflow_safe(r: f64) -> f64 {
    if r == 0.0 || r >= TINY {
        r
    } else {
        r + 4.0 * ETA
    }
}

/// The ball `[v − r, v + r]` of an operation's result (not checked for
/// overflow: an infinite or NaN midpoint or radius, which
/// [`Ball::is_finite`] reports, fails every comparison of [`Ball::lo`] and
/// [`Ball::hi`], so no decision is taken on it), `r` its propagated
/// radius with its rounding factor: as it is when `r` is far from
/// underflow (any underflow in its terms is within the factor's slack) or
/// when the result is exact (`exact`: the inputs were exact and the result
/// is `0` or far from underflow, so its rounding is within `u·|v|`, which
/// `r` holds); else widened by four smallest subnormals, more than all the
/// underflow its terms can have lost.
#[inline]
fn settle(v: f64, r: f64, exact: bool) -> Ball {
    if r >= TINY || exact {
        Ball { v, r }
    } else {
        Ball {
            v,
            r: r + 4.0 * ETA,
        }
    }
}

impl Ball {
    /// An exact value.
    #[must_use]
    pub fn exact(v: f64) -> Ball {
        Ball { v, r: 0.0 }
    }

    /// Nothing known.
    const UNKNOWN: Ball = Ball {
        v: 0.0,
        r: f64::INFINITY,
    };

    /// The lower end (rounded down).
    #[must_use]
    #[inline]
    pub fn lo(self) -> f64 {
        (self.v - self.r) - (U * (self.v - self.r).abs() + ETA)
    }

    /// The upper end (rounded up).
    #[must_use]
    #[inline]
    pub fn hi(self) -> f64 {
        (self.v + self.r) + (U * (self.v + self.r).abs() + ETA)
    }

    /// Whether the ball holds 0.
    #[must_use]
    pub fn contains_zero(self) -> bool {
        self.v.abs() <= self.r
    }

    /// Whether the midpoint and radius are finite.
    #[must_use]
    #[inline]
    pub fn is_finite(self) -> bool {
        self.v.is_finite() && self.r.is_finite()
    }

    /// The ball as an `f32` interval holding it.
    #[must_use]
    #[inline]
    pub fn interval(self) -> super::Interval {
        let (lo, hi) = (self.lo(), self.hi());
        let (l, h) = (lo as f32, hi as f32);
        super::Interval {
            lo: if f64::from(l) > lo {
                super::next_down(l)
            } else {
                l
            },
            hi: if f64::from(h) < hi {
                super::next_up(h)
            } else {
                h
            },
        }
    }
}

impl Add for Ball {
    type Output = Ball;
    fn add(self, o: Ball) -> Ball {
        let v = self.v + o.v;
        let r = (self.r + o.r + U * v.abs()) * (1.0 + 4.0 * U);
        // a sum of exact numbers: exact when it underflows (gradual underflow)
        settle(
            v,
            r,
            self.r == 0.0 && o.r == 0.0 && (v == 0.0 || v.abs() >= TINY),
        )
    }
}

impl Sub for Ball {
    type Output = Ball;
    fn sub(self, o: Ball) -> Ball {
        let v = self.v - o.v;
        let r = (self.r + o.r + U * v.abs()) * (1.0 + 4.0 * U);
        settle(
            v,
            r,
            self.r == 0.0 && o.r == 0.0 && (v == 0.0 || v.abs() >= TINY),
        )
    }
}

impl Neg for Ball {
    type Output = Ball;
    fn neg(self) -> Ball {
        Ball {
            v: -self.v,
            r: self.r,
        }
    }
}

impl Mul for Ball {
    type Output = Ball;
    fn mul(self, o: Ball) -> Ball {
        let v = self.v * o.v;
        let r = self.v.abs() * o.r + o.v.abs() * self.r + self.r * o.r + U * v.abs();
        let exact = self.r == 0.0 && o.r == 0.0 && (self.v == 0.0 || o.v == 0.0 || v.abs() >= TINY);
        settle(v, r * (1.0 + 8.0 * U), exact)
    }
}

impl Div for Ball {
    type Output = Ball;
    /// `|x/y − a/b| ≤ (r_a + |a/b|·r_b) / (|b| − r_b)` for `x, y` in the
    /// balls; unknown when the divisor's ball holds 0.
    fn div(self, o: Ball) -> Ball {
        let gap = o.v.abs() - o.r;
        if !(gap > 0.0) {
            return Ball::UNKNOWN;
        }
        let v = self.v / o.v;
        // `gap` is rounded: shrink it so the bound stays above the truth
        let gap = gap * (1.0 - 4.0 * U);
        let r = (self.r + v.abs() * o.r) / gap + U * v.abs();
        let exact = self.r == 0.0 && o.r == 0.0 && (self.v == 0.0 || v.abs() >= TINY);
        settle(v, r * (1.0 + 8.0 * U), exact)
    }
}

impl Real for Ball {
    fn of(x: f32) -> Ball {
        Ball::exact(f64::from(x))
    }
    /// The `f64` value with its bound.
    fn derived(_: f32, x64: f64, r64: f64) -> Ball {
        Ball { v: x64, r: r64 }
    }
    /// The square root of the non-negative part: `|√x − √v| ≤ r/√v`.
    fn sqrt(self) -> Ball {
        let lo = self.v - self.r;
        if lo > 0.0 {
            let v = self.v.sqrt();
            let r = (self.r / v + U * v) * (1.0 + 8.0 * U);
            return settle(v, r, self.r == 0.0 && v >= TINY);
        }
        // [0, √hi], about the midpoint's own root (so that the midpoint
        // stays the plain f64 value)
        let top = self.hi().max(0.0).sqrt() * (1.0 + 4.0 * U);
        let v = self.v.max(0.0).sqrt();
        settle(v, (top - v).max(v) * (1.0 + 4.0 * U), false)
    }
    fn sq(self) -> Ball {
        // an even function: the ball of |x| squared, never below 0
        let a = Ball {
            v: self.v.abs(),
            r: self.r,
        };
        let s = a * a;
        if s.v - s.r < 0.0 {
            // [0, top] about the midpoint's own square
            let top = s.v + s.r;
            return settle(s.v, (top - s.v).max(s.v) * (1.0 + 4.0 * U), false);
        }
        s
    }
    fn is_zero(self) -> bool {
        self.v == 0.0 && self.r == 0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each operation's ball holds the exact result of exact inputs (checked
    /// against exact rationals for one value each: 1/3, √2, a product and a
    /// cancelling difference), and a divisor ball around 0 knows nothing.
    #[test]
    fn balls_hold_the_exact_results() {
        let third = Ball::exact(1.0) / Ball::exact(3.0);
        // 1/3 lies within the radius of the midpoint
        assert!(third.r > 0.0 && (third.v * 3.0 - 1.0).abs() <= 3.0 * third.r + 1e-300);
        let r2 = Ball::exact(2.0).sqrt();
        assert!(r2.lo() <= std::f64::consts::SQRT_2 && std::f64::consts::SQRT_2 <= r2.hi());
        assert!(r2.lo() * r2.lo() <= 2.0 && r2.hi() * r2.hi() >= 2.0);
        let big = Ball::exact(1e16) + Ball::exact(1.0);
        let back = big - Ball::exact(1e16);
        assert!(back.lo() <= 1.0 && 1.0 <= back.hi());
        let p = Ball { v: 3.0, r: 0.5 } * Ball { v: -2.0, r: 0.25 };
        // [2.5, 3.5]·[−2.25, −1.75] = [−7.875, −4.375]
        assert!(p.lo() <= -7.875 && -4.375 <= p.hi());
        let q = Ball::exact(1.0) / Ball { v: 0.1, r: 0.2 };
        assert!(!q.is_finite());
        let s = Ball { v: 0.5, r: 1.0 }.sq();
        assert!(s.lo() <= 0.0 && 2.25 <= s.hi());
    }

    /// An exact zero stays exact (radius 0, never a subnormal radius that
    /// would slow every later operation), and a result that underflows still
    /// holds the exact value.
    #[test]
    fn exact_zeros_stay_exact_and_underflow_is_covered() {
        let zero = Ball::exact(0.0) * Ball::exact(3.0);
        assert_eq!((zero.v, zero.r), (0.0, 0.0));
        let cancel = Ball::exact(0.75) - Ball::exact(0.75);
        assert_eq!((cancel.v, cancel.r), (0.0, 0.0));
        let sum = Ball::exact(2.0) * Ball::exact(0.0) + Ball::exact(1.5);
        assert_eq!((sum.v, sum.r), (1.5, U * 1.5 * (1.0 + 4.0 * U)));
        // 10⁻²⁰⁰ squared is 10⁻⁴⁰⁰: 0 in f64, but inside the ball
        let tiny = Ball::exact(1e-200) * Ball::exact(1e-200);
        assert_eq!(tiny.v, 0.0);
        assert!(tiny.r > 0.0 && tiny.hi() > 0.0);
        // a subnormal quotient: within its radius of the exact 2⁻¹⁰⁷⁰/3
        let q = Ball::exact(f64::from_bits(16)) / Ball::exact(3.0);
        let exact = 16.0 / 3.0; // in units of the smallest subnormal
        let (lo, hi) = (q.lo() / ETA, q.hi() / ETA);
        assert!(lo <= exact && exact <= hi, "{lo} {hi}");
    }
}
