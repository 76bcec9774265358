//! `f32` intervals with outward rounding (pbrt-v4's `Interval`): every
//! operation's result is widened by one ulp on each side, so the exact result
//! of the same operations on the exact inputs always lies inside.

use std::ops::{Add, Div, Mul, Neg, Sub};

use super::{next_down, next_up};

/// A closed interval `[lo, hi]` of `f32`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interval {
    /// Lower end.
    pub lo: f32,
    /// Upper end.
    pub hi: f32,
}

impl Interval {
    /// The exact value `x`.
    #[must_use]
    pub fn exact(x: f32) -> Interval {
        Interval { lo: x, hi: x }
    }

    /// `x` known only to within one ulp either way (a value rounded once).
    #[must_use]
    pub fn around(x: f32) -> Interval {
        Interval {
            lo: next_down(x),
            hi: next_up(x),
        }
    }

    /// `[min(a, b), max(a, b)]`.
    #[must_use]
    pub fn spanning(a: f32, b: f32) -> Interval {
        Interval {
            lo: a.min(b),
            hi: a.max(b),
        }
    }

    /// The midpoint.
    #[must_use]
    pub fn mid(self) -> f32 {
        0.5 * self.lo + 0.5 * self.hi
    }

    /// Half the width: a bound on `|x − mid|` for every `x` inside.
    #[must_use]
    pub fn radius(self) -> f32 {
        next_up(0.5 * (self.hi - self.lo))
    }

    /// Whether 0 is inside.
    #[must_use]
    pub fn contains_zero(self) -> bool {
        self.lo <= 0.0 && self.hi >= 0.0
    }

    /// The square, which is never negative (unlike `x·x` of an interval around 0).
    #[must_use]
    pub fn sqr(self) -> Interval {
        let (a, b) = (self.lo.abs(), self.hi.abs());
        let (lo, hi) = (a.min(b), a.max(b));
        if self.contains_zero() {
            Interval {
                lo: 0.0,
                hi: next_up(hi * hi),
            }
        } else {
            Interval {
                lo: next_down(lo * lo),
                hi: next_up(hi * hi),
            }
        }
    }

    /// The square root of the non-negative part.
    #[must_use]
    pub fn sqrt(self) -> Interval {
        Interval {
            lo: next_down(self.lo.max(0.0).sqrt()).max(0.0),
            hi: next_up(self.hi.max(0.0).sqrt()),
        }
    }

    /// Whether the interval is a finite range.
    #[must_use]
    pub fn is_finite(self) -> bool {
        self.lo.is_finite() && self.hi.is_finite()
    }
}

impl Add for Interval {
    type Output = Interval;
    fn add(self, o: Interval) -> Interval {
        Interval {
            lo: next_down(self.lo + o.lo),
            hi: next_up(self.hi + o.hi),
        }
    }
}

impl Sub for Interval {
    type Output = Interval;
    fn sub(self, o: Interval) -> Interval {
        Interval {
            lo: next_down(self.lo - o.hi),
            hi: next_up(self.hi - o.lo),
        }
    }
}

impl Neg for Interval {
    type Output = Interval;
    fn neg(self) -> Interval {
        Interval {
            lo: -self.hi,
            hi: -self.lo,
        }
    }
}

impl Mul for Interval {
    type Output = Interval;
    fn mul(self, o: Interval) -> Interval {
        let p = [
            self.lo * o.lo,
            self.lo * o.hi,
            self.hi * o.lo,
            self.hi * o.hi,
        ];
        let lo = p.iter().copied().fold(f32::INFINITY, f32::min);
        let hi = p.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        Interval {
            lo: next_down(lo),
            hi: next_up(hi),
        }
    }
}

impl Div for Interval {
    type Output = Interval;
    /// The whole line when the divisor contains 0.
    fn div(self, o: Interval) -> Interval {
        if o.contains_zero() {
            return Interval {
                lo: f32::NEG_INFINITY,
                hi: f32::INFINITY,
            };
        }
        let p = [
            self.lo / o.lo,
            self.lo / o.hi,
            self.hi / o.lo,
            self.hi / o.hi,
        ];
        let lo = p.iter().copied().fold(f32::INFINITY, f32::min);
        let hi = p.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        Interval {
            lo: next_down(lo),
            hi: next_up(hi),
        }
    }
}

/// The arithmetic a quadric's ray equation is written in: `f32`, `f64` or
/// [`Interval`], so that one formula per shape serves every method.
pub trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// An exact `f32` input (a ray coordinate, a shape parameter).
    fn of(x: f32) -> Self;
    /// A derived parameter the shape stores rounded once: exact for `f32`,
    /// the `f64` value for `f64`, one ulp either way for an interval, and
    /// for a ball the `f64` value with `r64`, a bound on its distance from
    /// the exact value.
    fn derived(x32: f32, x64: f64, r64: f64) -> Self;
    /// The square root (of the non-negative part, for an interval).
    fn sqrt(self) -> Self;
    /// `x²` (never negative, also for an interval around 0).
    fn sq(self) -> Self {
        self * self
    }
    /// Whether the value is exactly zero (an interval: exactly `[0, 0]`).
    fn is_zero(self) -> bool;
}

impl Real for f32 {
    fn of(x: f32) -> f32 {
        x
    }
    fn derived(x32: f32, _: f64, _: f64) -> f32 {
        x32
    }
    fn sqrt(self) -> f32 {
        f32::sqrt(self)
    }
    fn is_zero(self) -> bool {
        self == 0.0
    }
}

impl Real for f64 {
    fn of(x: f32) -> f64 {
        x as f64
    }
    fn derived(_: f32, x64: f64, _: f64) -> f64 {
        x64
    }
    fn sqrt(self) -> f64 {
        f64::sqrt(self)
    }
    fn is_zero(self) -> bool {
        self == 0.0
    }
}

impl Real for Interval {
    fn of(x: f32) -> Interval {
        Interval::exact(x)
    }
    fn derived(x32: f32, _: f64, _: f64) -> Interval {
        Interval::around(x32)
    }
    fn sqrt(self) -> Interval {
        Interval::sqrt(self)
    }
    fn sq(self) -> Interval {
        self.sqr()
    }
    fn is_zero(self) -> bool {
        self.lo == 0.0 && self.hi == 0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn intervals_contain_the_exact_result() {
        let third = Interval::exact(1.0) / Interval::exact(3.0);
        assert!(
            third.lo < third.hi && (third.lo as f64) < 1.0 / 3.0 && (third.hi as f64) > 1.0 / 3.0
        );
        let s = Interval { lo: -1.0, hi: 2.0 }.sqr();
        assert_eq!(s.lo, 0.0);
        assert!(s.hi >= 4.0);
        assert!((Interval::exact(1.0) / Interval { lo: -1.0, hi: 1.0 })
            .lo
            .is_infinite());
        let r = Interval::exact(2.0).sqrt();
        assert!((r.lo as f64) < 2f64.sqrt() && (r.hi as f64) > 2f64.sqrt());
    }
}
