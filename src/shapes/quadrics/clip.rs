//! Clipping decided on intervals: whether a box of points is certainly
//! inside or outside a quadric's z range, radii and `phimax`, or `None`
//! where the box straddles a boundary (then the next level decides).

use glam::Vec3;

use crate::numeric::Interval;

/// Three-valued "or": certainly true if either is, certainly false if both
/// are, else undecided.
pub(super) fn or3(a: Option<bool>, b: Option<bool>) -> Option<bool> {
    match (a, b) {
        (Some(true), _) | (_, Some(true)) => Some(true),
        (Some(false), Some(false)) => Some(false),
        _ => None,
    }
}

/// Whether `x < bound` for every point of `x` (`Some(true)`), for none
/// (`Some(false)`), or undecided.
pub(super) fn below(x: Interval, bound: f32) -> Option<bool> {
    if x.hi < bound {
        Some(true)
    } else if x.lo >= bound {
        Some(false)
    } else {
        None
    }
}

/// Whether `x > bound` for every point of `x`, for none, or undecided.
pub(super) fn above(x: Interval, bound: f32) -> Option<bool> {
    if x.lo > bound {
        Some(true)
    } else if x.hi <= bound {
        Some(false)
    } else {
        None
    }
}

/// Whether the azimuth `φ = atan2(y, x)` in `[0, 2π)` exceeds `phimax` for
/// every point of the box `x × y`, for none, or undecided. A `phimax` of at
/// least 2π clips nothing. Otherwise the box must not touch the origin nor
/// cross the positive x axis (where `φ` jumps from 2π to 0); its azimuths
/// then lie between those of its corners, computed in `f64` from exact
/// inputs (libm's `atan2` is within an ulp or two of `f64`), compared with a
/// margin of `2⁻⁴⁰`.
pub(super) fn phi_over(x: Interval, y: Interval, phimax: f32) -> Option<bool> {
    let pm = f64::from(phimax);
    if pm >= std::f64::consts::TAU {
        return Some(false);
    }
    if (x.contains_zero() && y.contains_zero()) || (y.contains_zero() && x.hi > 0.0) {
        return None;
    }
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for xv in [x.lo, x.hi] {
        for yv in [y.lo, y.hi] {
            let mut a = f64::from(yv).atan2(f64::from(xv));
            if a < 0.0 {
                a += std::f64::consts::TAU;
            }
            lo = lo.min(a);
            hi = hi.max(a);
        }
    }
    let m = 2f64.powi(-40);
    if lo > pm + m {
        Some(true)
    } else if hi < pm - m {
        Some(false)
    } else {
        None
    }
}

/// Per axis, the distance from `p` to the far side of the box `bx`, rounded
/// up: a bound on `|p − x|` for every `x` in the box.
pub(super) fn reach(bx: [Interval; 3], p: Vec3) -> Vec3 {
    Vec3::from_array(std::array::from_fn(|i| {
        crate::numeric::next_up((bx[i].hi - p[i]).max(p[i] - bx[i].lo).max(0.0))
    }))
}
