//! Numbers `a + b·√d` with rational `a`, `b` and a fixed rational `d >= 0`:
//! the field the roots of a quadric's ray equation live in. Arithmetic is
//! exact; signs are decided exactly; evaluation avoids cancellation.

use std::cmp::Ordering;

use rug::Rational;

use crate::interval::Iv;

/// `a + b·√d`.
#[derive(Clone, Debug, PartialEq)]
pub struct Surd {
    /// The rational part.
    pub a: Rational,
    /// The coefficient of `√d`.
    pub b: Rational,
    /// The radicand (the same for every number of one computation), `>= 0`.
    pub d: Rational,
}

impl Surd {
    /// The rational `a` (in the field of `√d`).
    pub fn rational(a: Rational, d: &Rational) -> Surd {
        Surd {
            a,
            b: Rational::new(),
            d: d.clone(),
        }
    }

    /// `self + o`.
    pub fn add(&self, o: &Surd) -> Surd {
        Surd {
            a: Rational::from(&self.a + &o.a),
            b: Rational::from(&self.b + &o.b),
            d: self.d.clone(),
        }
    }

    /// `self − o`.
    pub fn sub(&self, o: &Surd) -> Surd {
        Surd {
            a: Rational::from(&self.a - &o.a),
            b: Rational::from(&self.b - &o.b),
            d: self.d.clone(),
        }
    }

    /// `self · o`.
    pub fn mul(&self, o: &Surd) -> Surd {
        let bb = Rational::from(&self.b * &o.b) * &self.d;
        Surd {
            a: Rational::from(&self.a * &o.a) + bb,
            b: Rational::from(&self.a * &o.b) + Rational::from(&self.b * &o.a),
            d: self.d.clone(),
        }
    }

    /// `self · q` for a rational `q`.
    pub fn scale(&self, q: &Rational) -> Surd {
        Surd {
            a: Rational::from(&self.a * q),
            b: Rational::from(&self.b * q),
            d: self.d.clone(),
        }
    }

    /// `self + q` for a rational `q`.
    pub fn add_rational(&self, q: &Rational) -> Surd {
        Surd {
            a: Rational::from(&self.a + q),
            b: self.b.clone(),
            d: self.d.clone(),
        }
    }

    /// `a² − b²d`: the product with the conjugate, a rational.
    fn norm(&self) -> Rational {
        Rational::from(&self.a * &self.a) - Rational::from(&self.b * &self.b) * &self.d
    }

    /// The exact sign.
    pub fn sign(&self) -> Ordering {
        let sa = self.a.cmp0();
        let sb = if self.d.cmp0() == Ordering::Equal {
            Ordering::Equal
        } else {
            self.b.cmp0()
        };
        match (sa, sb) {
            (s, Ordering::Equal) => s,
            (Ordering::Equal, s) => s,
            (x, y) if x == y => x,
            // opposite signs: compare a² with b²d
            (sa, _) => match self.norm().cmp0() {
                Ordering::Greater => sa,
                Ordering::Less => sa.reverse(),
                Ordering::Equal => Ordering::Equal,
            },
        }
    }

    /// Compares with a surd of any radicand exactly: the sign of
    /// `(a₁ − a₂) + (b₁√d₁ − b₂√d₂)`, the second part's sign from its terms'
    /// squares, and where the two parts have opposite signs, the sign of the
    /// difference of their squares, `(a₁ − a₂)² − b₁²d₁ − b₂²d₂ +
    /// 2b₁b₂√(d₁d₂)`, a surd under one radicand.
    pub fn cmp_surd(&self, o: &Surd) -> Ordering {
        if self.d == o.d {
            return self.sub(o).sign();
        }
        let a = Rational::from(&self.a - &o.a);
        let term = |x: &Surd| {
            let sign = if x.d.cmp0() == Ordering::Equal {
                Ordering::Equal
            } else {
                x.b.cmp0()
            };
            (sign, Rational::from(&x.b * &x.b) * &x.d)
        };
        let ((s1, m1), (s2, m2)) = (term(self), term(o));
        // the sign of w = b₁√d₁ − b₂√d₂
        let sw = match (s1, s2.reverse()) {
            (x, Ordering::Equal) => x,
            (Ordering::Equal, y) => y,
            (x, y) if x == y => x,
            // both terms of one sign: the larger square decides
            (x, _) => match m1.cmp(&m2) {
                Ordering::Equal => Ordering::Equal,
                Ordering::Greater => x,
                Ordering::Less => x.reverse(),
            },
        };
        let sa = a.cmp0();
        match (sa, sw) {
            (Ordering::Equal, s) | (s, Ordering::Equal) => s,
            (x, y) if x == y => x,
            _ => {
                let both = Surd {
                    a: Rational::from(&a * &a) - &m1 - &m2,
                    b: Rational::from(&self.b * &o.b) * 2u32,
                    d: Rational::from(&self.d * &o.d),
                };
                match both.sign() {
                    Ordering::Greater => sa,
                    Ordering::Less => sw,
                    Ordering::Equal => Ordering::Equal,
                }
            }
        }
    }

    /// Compares with a rational exactly.
    pub fn cmp_rational(&self, q: &Rational) -> Ordering {
        self.add_rational(&Rational::from(-q)).sign()
    }

    /// A rigorous enclosure at `prec` bits. When `a` and `b√d` have opposite
    /// signs the value is evaluated as `(a² − b²d)/(a − b√d)`, which does not
    /// cancel, so the enclosure is tight relative to the value.
    ///
    /// When `d` is the square of a rational (a ray through a sphere's pole,
    /// for example), the value is rational and enclosed as such: an
    /// enclosure of `√d` would never shrink to a point, so a value exactly
    /// halfway between two `f32`s could never be rounded.
    pub fn enclose(&self, prec: u32) -> Iv {
        if self.b.cmp0() == Ordering::Equal || self.d.cmp0() == Ordering::Equal {
            return Iv::rational(&self.a, prec);
        }
        if let Some(root) = rational_sqrt(&self.d) {
            return Iv::rational(&(Rational::from(&self.b * &root) + &self.a), prec);
        }
        let root = Iv::rational(&self.d, prec).sqrt();
        let bs = Iv::rational(&self.b, prec).mul(&root);
        let a = Iv::rational(&self.a, prec);
        if self.a.cmp0() == Ordering::Equal || self.a.cmp0() == self.b.cmp0() {
            a.add(&bs)
        } else {
            Iv::rational(&self.norm(), prec).div(&a.sub(&bs))
        }
    }
}

/// `√q` when it is rational (numerator and denominator perfect squares).
fn rational_sqrt(q: &Rational) -> Option<Rational> {
    let (n, m) = (q.numer(), q.denom());
    (n.cmp0() != Ordering::Less && n.is_perfect_square() && m.is_perfect_square())
        .then(|| Rational::from((n.clone().sqrt(), m.clone().sqrt())))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rug::Float;

    fn q(n: i64, m: i64) -> Rational {
        Rational::from((n, m))
    }

    /// `(2²⁴ − 2) + 7·√(9/49) = 2²⁴ + 1`, halfway between two `f32`s:
    /// rounded (to even), where an enclosure of `√(9/49)` (not a binary
    /// fraction) would never shrink to the point that decides it.
    #[test]
    fn a_rational_value_with_a_square_radicand_rounds_at_a_tie() {
        let x = Surd {
            a: q((1 << 24) - 2, 1),
            b: q(7, 1),
            d: q(9, 49),
        };
        for prec in [64, 4096] {
            let r = x.enclose(prec).round().expect("decided");
            assert_eq!(r.f32, 16_777_216.0);
            assert_eq!(r.f64, 16_777_217.0);
        }
    }

    #[test]
    fn signs_are_exact() {
        let d = q(2, 1);
        // 1.4142 - √2 < 0, 1.4143 - √2 > 0, 3 - √9... (d = 9)
        assert_eq!(
            Surd {
                a: q(14142, 10000),
                b: q(-1, 1),
                d: d.clone()
            }
            .sign(),
            Ordering::Less
        );
        assert_eq!(
            Surd {
                a: q(14143, 10000),
                b: q(-1, 1),
                d: d.clone()
            }
            .sign(),
            Ordering::Greater
        );
        assert_eq!(
            Surd {
                a: q(3, 1),
                b: q(-1, 1),
                d: q(9, 1)
            }
            .sign(),
            Ordering::Equal
        );
        assert_eq!(
            Surd {
                a: q(0, 1),
                b: q(0, 1),
                d
            }
            .sign(),
            Ordering::Equal
        );
    }

    #[test]
    fn enclosure_of_a_cancelling_value_is_tight() {
        // 1e8 + 1 - sqrt((1e8)^2 + 2e8): tiny, computed without cancellation
        let s = Surd {
            a: q(100_000_001, 1),
            b: q(-1, 1),
            d: q(10_000_000_200_000_000, 1),
        };
        let iv = s.enclose(64);
        assert!(iv.lo.cmp0() == Some(Ordering::Greater));
        let w = Float::with_val(64, &iv.hi - &iv.lo) / &iv.lo;
        assert!(w < 1e-17, "{w}");
    }
}
