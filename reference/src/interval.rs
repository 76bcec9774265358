//! Intervals of MPFR floats with outward rounding: every operation returns an
//! interval that contains the exact result, so a rounding decision made on it
//! is certain.

use std::cmp::Ordering;

use rug::float::{Constant, Round};
use rug::{Float, Rational};

/// A closed interval `[lo, hi]`.
#[derive(Clone, Debug)]
pub struct Iv {
    /// Lower end.
    pub lo: Float,
    /// Upper end.
    pub hi: Float,
}

/// An `f32` and an `f64`, each the correct rounding of the same exact value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rounded {
    /// Rounded to nearest `f32`.
    pub f32: f32,
    /// Rounded to nearest `f64`.
    pub f64: f64,
}

impl Iv {
    fn prec(&self) -> u32 {
        self.lo.prec().max(self.hi.prec())
    }

    /// The enclosure of a rational.
    pub fn rational(q: &Rational, prec: u32) -> Iv {
        Iv {
            lo: Float::with_val_round(prec, q, Round::Down).0,
            hi: Float::with_val_round(prec, q, Round::Up).0,
        }
    }

    /// π.
    pub fn pi(prec: u32) -> Iv {
        Iv {
            lo: Float::with_val_round(prec, Constant::Pi, Round::Down).0,
            hi: Float::with_val_round(prec, Constant::Pi, Round::Up).0,
        }
    }

    /// `self + o`.
    pub fn add(&self, o: &Iv) -> Iv {
        let p = self.prec();
        Iv {
            lo: Float::with_val_round(p, &self.lo + &o.lo, Round::Down).0,
            hi: Float::with_val_round(p, &self.hi + &o.hi, Round::Up).0,
        }
    }

    /// `self − o`.
    pub fn sub(&self, o: &Iv) -> Iv {
        let p = self.prec();
        Iv {
            lo: Float::with_val_round(p, &self.lo - &o.hi, Round::Down).0,
            hi: Float::with_val_round(p, &self.hi - &o.lo, Round::Up).0,
        }
    }

    /// `−self`.
    pub fn neg(&self) -> Iv {
        Iv {
            lo: Float::with_val(self.hi.prec(), -&self.hi),
            hi: Float::with_val(self.lo.prec(), -&self.lo),
        }
    }

    /// `self · o`.
    pub fn mul(&self, o: &Iv) -> Iv {
        let p = self.prec();
        let pairs = [
            (&self.lo, &o.lo),
            (&self.lo, &o.hi),
            (&self.hi, &o.lo),
            (&self.hi, &o.hi),
        ];
        let lo = pairs
            .iter()
            .map(|(a, b)| Float::with_val_round(p, *a * *b, Round::Down).0)
            .reduce(|x, y| if y < x { y } else { x });
        let hi = pairs
            .iter()
            .map(|(a, b)| Float::with_val_round(p, *a * *b, Round::Up).0)
            .reduce(|x, y| if y > x { y } else { x });
        match (lo, hi) {
            (Some(lo), Some(hi)) => Iv { lo, hi },
            _ => unreachable!("four products"),
        }
    }

    /// `self / o`; the whole line when `o` contains 0.
    pub fn div(&self, o: &Iv) -> Iv {
        let p = self.prec();
        if o.contains_zero() {
            return Iv {
                lo: Float::with_val(p, f64::NEG_INFINITY),
                hi: Float::with_val(p, f64::INFINITY),
            };
        }
        let pairs = [
            (&self.lo, &o.lo),
            (&self.lo, &o.hi),
            (&self.hi, &o.lo),
            (&self.hi, &o.hi),
        ];
        let mut lo = Float::with_val(p, f64::INFINITY);
        let mut hi = Float::with_val(p, f64::NEG_INFINITY);
        for (a, b) in pairs {
            let l = Float::with_val_round(p, a / b, Round::Down).0;
            let h = Float::with_val_round(p, a / b, Round::Up).0;
            if l < lo {
                lo = l;
            }
            if h > hi {
                hi = h;
            }
        }
        Iv { lo, hi }
    }

    /// `√self`, the negative part cut off.
    pub fn sqrt(&self) -> Iv {
        let p = self.prec();
        let zero = Float::new(p);
        let lo = if self.lo < 0 {
            zero.clone()
        } else {
            self.lo.clone()
        };
        let hi = if self.hi < 0 { zero } else { self.hi.clone() };
        Iv {
            lo: Float::with_val_round(p, lo.sqrt_ref(), Round::Down).0,
            hi: Float::with_val_round(p, hi.sqrt_ref(), Round::Up).0,
        }
    }

    /// Whether 0 is in the interval.
    pub fn contains_zero(&self) -> bool {
        self.lo <= 0 && self.hi >= 0
    }

    /// The exact value is certainly greater than `q`: `Some(true)`; certainly
    /// not: `Some(false)`; undecided at this precision: `None`.
    pub fn gt_rational(&self, q: &Rational) -> Option<bool> {
        if self.lo.partial_cmp(q) == Some(Ordering::Greater) {
            Some(true)
        } else if self
            .hi
            .partial_cmp(q)
            .is_some_and(|o| o != Ordering::Greater)
        {
            Some(false)
        } else {
            None
        }
    }

    /// The common rounding of every point of the interval to `f32` and to
    /// `f64` (round to nearest is monotone, so the ends decide), or `None`
    /// when the interval is still too wide.
    pub fn round(&self) -> Option<Rounded> {
        // ±0 are one value: an enclosure of 0 from both sides rounds to +0
        let z = |x: f32| x + 0.0;
        let w = |x: f64| x + 0.0;
        let (a, b) = (z(self.lo.to_f32()), z(self.hi.to_f32()));
        let (c, d) = (w(self.lo.to_f64()), w(self.hi.to_f64()));
        (a.to_bits() == b.to_bits() && c.to_bits() == d.to_bits() && !a.is_nan() && !c.is_nan())
            .then_some(Rounded { f32: a, f64: c })
    }

    /// The angle of the point `(x, y)` in `[0, 2π)`, measured from +x, given
    /// the exact signs of `y` and `x` (which settle the axis cases): the
    /// extreme angles of a box that avoids the origin are at its corners.
    pub fn azimuth(x: &Iv, y: &Iv, ysign: Ordering, xsign: Ordering) -> Iv {
        let p = x.prec().max(y.prec());
        if ysign == Ordering::Equal {
            return if xsign == Ordering::Less {
                Iv::pi(p)
            } else {
                Iv::rational(&Rational::new(), p)
            };
        }
        let mut yb = y.clone();
        if ysign == Ordering::Greater && yb.lo < 0 {
            yb.lo = Float::new(p);
        }
        if ysign == Ordering::Less && yb.hi > 0 {
            yb.hi = -Float::new(p);
        }
        if x.contains_zero() && yb.contains_zero() {
            let two_pi = Iv::pi(p).add(&Iv::pi(p));
            return Iv {
                lo: Float::new(p),
                hi: two_pi.hi,
            };
        }
        let corners = [
            (&yb.lo, &x.lo),
            (&yb.lo, &x.hi),
            (&yb.hi, &x.lo),
            (&yb.hi, &x.hi),
        ];
        let mut lo = Float::with_val(p, f64::INFINITY);
        let mut hi = Float::with_val(p, f64::NEG_INFINITY);
        for (yy, xx) in corners {
            let l = Float::with_val_round(p, yy.atan2_ref(xx), Round::Down).0;
            let h = Float::with_val_round(p, yy.atan2_ref(xx), Round::Up).0;
            if l < lo {
                lo = l;
            }
            if h > hi {
                hi = h;
            }
        }
        let a = Iv { lo, hi };
        if ysign == Ordering::Less {
            a.add(&Iv::pi(p).add(&Iv::pi(p)))
        } else {
            a
        }
    }
}
