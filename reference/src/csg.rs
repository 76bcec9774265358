//! Constructive solid geometry decided exactly: which crossings of two
//! operands' surfaces along a ray are crossings of their union,
//! intersection or difference.
//!
//! Each operand is a solid bounded by closed pieces. A piece is either
//! solid (its enclosed region is material) or a cavity (its enclosed region
//! is carved out of the pieces around it). A point's winding number in an
//! operand is the number of solid pieces enclosing it less the number of
//! cavities enclosing it, and the point is in the operand where that number
//! is positive: solids that overlap are their union, and a cavity removes
//! what it encloses. Along the ray a piece's region is entered or left at
//! each of its crossings; the ray starts (at `t = 0`) inside a piece whose
//! first crossing leaves it, and outside every piece it never crosses.
//!
//! Crossings are ordered by their exact `t` (rationals and surds, under any
//! radicands, compared exactly). Where two of them are not known to be
//! equal or in order (a `t` known only by its rounding) and the order would
//! matter (they are of different pieces, or of one piece one way and the
//! other), the answer is [`ReferenceError::Undecided`].

use std::cmp::Ordering;

use rug::Rational;

use crate::{ReferenceError, Surd};

/// The operation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CsgOpIn {
    /// In either operand.
    Union,
    /// In both.
    Intersection,
    /// In the first and not the second.
    Difference,
}

/// A crossing's parameter along the ray.
#[derive(Clone, Debug)]
pub enum CsgT {
    /// Exactly, a rational (a plane's crossing).
    Rational(Rational),
    /// Exactly, `a + b√d` (a quadric's root).
    Surd(Surd),
    /// Known only by its correct rounding to `f64` (the key).
    Rounded,
}

/// One crossing of a piece's surface along the ray.
#[derive(Clone, Debug)]
pub struct CsgCrossing {
    /// 0 for the first operand, 1 for the second.
    pub operand: usize,
    /// The piece, numbered within its operand.
    pub piece: usize,
    /// `t`, exactly where known.
    pub t: CsgT,
    /// `t` correctly rounded to `f64`.
    pub key: f64,
    /// Whether the ray goes from outside the piece's enclosed region to
    /// inside it here (for a cavity: into the cavity).
    pub into_region: bool,
}

/// A crossing of the result.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CsgEvent {
    /// The operand crossing it is (an index into the crossings given): of
    /// the crossings at that `t` (in the order given) the first that
    /// changes its piece's region, of an operand whose inside changes
    /// there; the first operand's before the second's.
    pub index: usize,
    /// Whether the ray enters the result here.
    pub entering: bool,
    /// Whether the crossing's outward side is the result's inward side (the
    /// subtracted operand of a difference).
    pub flip: bool,
}

/// The exact order of two parameters, where it can be told.
fn order(x: &CsgCrossing, y: &CsgCrossing) -> Option<Ordering> {
    if x.key != y.key {
        // correct rounding is monotone: different roundings are ordered
        return x.key.partial_cmp(&y.key);
    }
    match (&x.t, &y.t) {
        (CsgT::Rational(a), CsgT::Rational(b)) => Some(a.cmp(b)),
        (CsgT::Surd(a), CsgT::Rational(b)) => Some(a.cmp_rational(b)),
        (CsgT::Rational(a), CsgT::Surd(b)) => Some(b.cmp_rational(a).reverse()),
        (CsgT::Surd(a), CsgT::Surd(b)) => Some(a.cmp_surd(b)),
        _ => None,
    }
}

/// The crossings of the result, nearest first. `cavities[k][p]` says
/// whether piece `p` of operand `k` is a cavity; every crossing's piece
/// must be one of them.
///
/// # Errors
/// [`ReferenceError::Undecided`] where the order of two crossings that
/// matters cannot be told; [`ReferenceError::Degenerate`] for a crossing of
/// a piece or operand that does not exist, or a NaN key.
pub fn csg_events(
    op: CsgOpIn,
    cavities: [&[bool]; 2],
    crossings: &[CsgCrossing],
) -> Result<Vec<CsgEvent>, ReferenceError> {
    for c in crossings {
        if c.operand > 1 || c.piece >= cavities[c.operand].len() || c.key.is_nan() {
            return Err(ReferenceError::Degenerate(format!(
                "a crossing of operand {} piece {} at {}",
                c.operand, c.piece, c.key
            )));
        }
    }
    // nearest first by the rounding, then runs of equal roundings ordered
    // exactly, and split where the exact values differ
    let mut idx: Vec<usize> = (0..crossings.len()).collect();
    idx.sort_by(|&a, &b| crossings[a].key.total_cmp(&crossings[b].key));
    let mut groups: Vec<Vec<usize>> = Vec::new();
    let mut start = 0;
    while start < idx.len() {
        let mut end = start + 1;
        while end < idx.len() && crossings[idx[end]].key == crossings[idx[start]].key {
            end += 1;
        }
        let run = &mut idx[start..end];
        let comparable = run.iter().all(|&a| {
            run.iter()
                .all(|&b| order(&crossings[a], &crossings[b]).is_some())
        });
        if comparable {
            // insertion sort: stable, and by the exact order alone
            for i in 1..run.len() {
                let mut j = i;
                while j > 0
                    && order(&crossings[run[j - 1]], &crossings[run[j]]) == Some(Ordering::Greater)
                {
                    run.swap(j - 1, j);
                    j -= 1;
                }
            }
            let mut g = vec![run[0]];
            for w in run.windows(2) {
                if order(&crossings[w[0]], &crossings[w[1]]) == Some(Ordering::Equal) {
                    g.push(w[1]);
                } else {
                    groups.push(std::mem::replace(&mut g, vec![w[1]]));
                }
            }
            groups.push(g);
        } else {
            let c0 = &crossings[run[0]];
            let same = run.iter().all(|&a| {
                let c = &crossings[a];
                (c.operand, c.piece, c.into_region) == (c0.operand, c0.piece, c0.into_region)
            });
            if !same {
                return Err(ReferenceError::Undecided { precision: 53 });
            }
            groups.push(run.to_vec());
        }
        start = end;
    }
    // each piece's region before the first crossing: inside where its first
    // crossing leaves it
    let mut inside: [Vec<bool>; 2] = [
        vec![false; cavities[0].len()],
        vec![false; cavities[1].len()],
    ];
    let mut seen: [Vec<bool>; 2] = inside.clone();
    for g in &groups {
        for &i in g {
            let c = &crossings[i];
            if !seen[c.operand][c.piece] {
                seen[c.operand][c.piece] = true;
                inside[c.operand][c.piece] = !c.into_region;
            }
        }
    }
    let winding = |inside: &[Vec<bool>; 2], k: usize| -> bool {
        let w: i64 = inside[k]
            .iter()
            .zip(cavities[k])
            .map(|(&i, &cav)| match (i, cav) {
                (false, _) => 0,
                (true, false) => 1,
                (true, true) => -1,
            })
            .sum();
        w > 0
    };
    let result = |a: bool, b: bool| match op {
        CsgOpIn::Union => a || b,
        CsgOpIn::Intersection => a && b,
        CsgOpIn::Difference => a && !b,
    };
    let mut out = Vec::new();
    for g in &groups {
        let was = [winding(&inside, 0), winding(&inside, 1)];
        let before = result(was[0], was[1]);
        let mut first_change: [Option<usize>; 2] = [None, None];
        for &i in g {
            let c = &crossings[i];
            if inside[c.operand][c.piece] != c.into_region {
                first_change[c.operand].get_or_insert(i);
            }
            inside[c.operand][c.piece] = c.into_region;
        }
        let now = [winding(&inside, 0), winding(&inside, 1)];
        let after = result(now[0], now[1]);
        if before == after {
            continue;
        }
        let k = (0..2)
            .find(|&k| was[k] != now[k] && first_change[k].is_some())
            .ok_or_else(|| ReferenceError::Degenerate("a change with no crossing".into()))?;
        let index = first_change[k].unwrap_or(g[0]);
        out.push(CsgEvent {
            index,
            entering: after,
            flip: op == CsgOpIn::Difference && k == 1,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(operand: usize, piece: usize, t: i64, into_region: bool) -> CsgCrossing {
        CsgCrossing {
            operand,
            piece,
            t: CsgT::Rational(Rational::from(t)),
            key: t as f64,
            into_region,
        }
    }

    /// Worked by hand: the first operand is two solid pieces overlapping on
    /// [2, 3] of the ray (their union is [1, 4]), the second a solid on
    /// [3.5, 5] given out of order: the intersection is [3.5, 4], entered
    /// at the second operand's crossing and left at the first's piece 1;
    /// the difference is [1, 3.5), its exit the second operand's entry,
    /// flipped.
    #[test]
    fn overlapping_pieces_are_their_union() {
        let x = [
            at(0, 0, 1, true),
            at(0, 1, 2, true),
            at(0, 0, 3, false),
            at(0, 1, 4, false),
            at(1, 0, 5, false),
            at(1, 0, 35, true),
        ];
        let mut x = x.to_vec();
        x[5].key = 3.5;
        x[5].t = CsgT::Rational(Rational::from((7, 2)));
        let cav: [&[bool]; 2] = [&[false, false], &[false]];
        let e = csg_events(CsgOpIn::Intersection, cav, &x).unwrap();
        let want = [(5, true, false), (3, false, false)];
        assert_eq!(
            e.iter()
                .map(|e| (e.index, e.entering, e.flip))
                .collect::<Vec<_>>(),
            want
        );
        let e = csg_events(CsgOpIn::Difference, cav, &x).unwrap();
        let want = [(0, true, false), (5, false, true)];
        assert_eq!(
            e.iter()
                .map(|e| (e.index, e.entering, e.flip))
                .collect::<Vec<_>>(),
            want
        );
        let e = csg_events(CsgOpIn::Union, cav, &x).unwrap();
        let want = [(0, true, false), (4, false, false)];
        assert_eq!(
            e.iter()
                .map(|e| (e.index, e.entering, e.flip))
                .collect::<Vec<_>>(),
            want
        );
    }

    /// A cavity (piece 1, [2, 3]) inside a solid (piece 0, [1, 4]), the ray
    /// starting inside the cavity's region at t = 0 (its first crossing
    /// leaves it at 3): the solid is entered at 3 and left at 4.
    #[test]
    fn a_cavity_is_carved_out() {
        let x = [at(0, 1, 3, false), at(0, 0, 4, false)];
        let cav: [&[bool]; 2] = [&[false, true], &[]];
        let e = csg_events(CsgOpIn::Union, cav, &x).unwrap();
        let want = [(0, true, false), (1, false, false)];
        assert_eq!(
            e.iter()
                .map(|e| (e.index, e.entering, e.flip))
                .collect::<Vec<_>>(),
            want
        );
    }

    fn surd(a: (i64, i64), b: (i64, i64), d: (i64, i64)) -> Surd {
        Surd {
            a: Rational::from(a),
            b: Rational::from(b),
            d: Rational::from(d),
        }
    }

    /// Surds under different radicands, compared by hand: 5 − √0.87 is
    /// 5 − √3.48 / 2 (two spheres, one scaled, meeting a ray at one point);
    /// 1 + √2 (2.41421…) is above √5.8284 (2.41421…, its square 5.82842…
    /// less 2.7·10⁻⁵); 3 − √2 (1.586) is below √3 (1.732), where the parts
    /// 3 and −√2 − √3 have opposite signs and 9 < 5 + 2√6.
    #[test]
    fn surds_under_different_radicands_are_ordered_exactly() {
        let x = surd((5, 1), (-1, 1), (87, 100));
        let y = surd((5, 1), (-1, 2), (348, 100));
        assert_eq!(x.cmp_surd(&y), Ordering::Equal);
        let x = surd((1, 1), (1, 1), (2, 1));
        let y = surd((0, 1), (1, 1), (58284, 10000));
        assert_eq!(x.cmp_surd(&y), Ordering::Greater);
        assert_eq!(y.cmp_surd(&x), Ordering::Less);
        let x = surd((3, 1), (-1, 1), (2, 1));
        let y = surd((0, 1), (1, 1), (3, 1));
        assert_eq!(x.cmp_surd(&y), Ordering::Less);
        assert_eq!(y.cmp_surd(&x), Ordering::Greater);
        // one radicand: the difference's sign
        let z = surd((3, 1), (-1, 1), (2, 1));
        assert_eq!(x.cmp_surd(&z), Ordering::Equal);
    }

    /// Two crossings of different pieces known only by one rounding are
    /// undecided; of one piece the same way, they are one crossing.
    #[test]
    fn an_order_that_cannot_be_told_is_undecided() {
        let rounded = |operand, piece, into_region| CsgCrossing {
            operand,
            piece,
            t: CsgT::Rounded,
            key: 2.0,
            into_region,
        };
        let cav: [&[bool]; 2] = [&[false, false], &[false]];
        let x = [
            rounded(0, 0, true),
            rounded(0, 1, true),
            at(0, 0, 3, false),
            at(0, 1, 3, false),
        ];
        assert!(matches!(
            csg_events(CsgOpIn::Union, cav, &x),
            Err(ReferenceError::Undecided { .. })
        ));
        let x = [rounded(0, 0, true), rounded(0, 0, true), at(0, 0, 3, false)];
        let e = csg_events(CsgOpIn::Union, cav, &x).unwrap();
        assert_eq!(
            e.iter().map(|e| (e.index, e.entering)).collect::<Vec<_>>(),
            [(0, true), (2, false)]
        );
        let bad = [at(0, 2, 1, true)];
        assert!(matches!(
            csg_events(CsgOpIn::Union, cav, &bad),
            Err(ReferenceError::Degenerate(_))
        ));
    }
}
