//! A ray against an oriented disc (a surfel) in exact rationals.
//!
//! The disc is the set of points `x` with `(x − c)·n = 0` and
//! `|x − c|² ≤ r²`, for the `f32` centre `c`, normal `n` (any length) and
//! radius `r`: the plane crossing `t = ((c − o)·n)/(d·n)` and the distance
//! of `o + t·d` from the centre are exact rationals, so every decision (in
//! range, inside the rim) is exact. A ray in the disc's plane (`d·n = 0`)
//! misses, as a ray along a disk's plane does for pbrt.

use std::cmp::Ordering;

use rug::Rational;

use crate::triangle::round_rational;
use crate::{q, ReferenceError, Rounded};

/// A ray and an oriented disc, as `f32` numbers.
#[derive(Clone, Copy, Debug)]
pub struct DiscQuery {
    /// Origin.
    pub o: [f32; 3],
    /// Direction.
    pub d: [f32; 3],
    /// Largest `t` that counts.
    pub tmax: f32,
    /// The disc's centre.
    pub c: [f32; 3],
    /// Its normal (not necessarily of unit length).
    pub n: [f32; 3],
    /// Its radius.
    pub r: f32,
}

/// The exact answer for a disc.
#[derive(Clone, Debug)]
pub struct DiscAnswer {
    /// `t` exactly, for a hit.
    pub t_exact: Option<Rational>,
    /// `t`, correctly rounded.
    pub t: Option<Rounded>,
    /// The point `o + t·d`, correctly rounded.
    pub p: Option<[Rounded; 3]>,
    /// Whether the point is exactly on the rim (`|x − c| = r`).
    pub on_rim: bool,
}

impl DiscAnswer {
    fn miss() -> DiscAnswer {
        DiscAnswer {
            t_exact: None,
            t: None,
            p: None,
            on_rim: false,
        }
    }
}

fn dot(a: &[Rational; 3], b: &[Rational; 3]) -> Rational {
    Rational::from(&a[0] * &b[0]) + Rational::from(&a[1] * &b[1]) + Rational::from(&a[2] * &b[2])
}

fn vec3(v: [f32; 3]) -> Result<[Rational; 3], ReferenceError> {
    Ok([q(v[0])?, q(v[1])?, q(v[2])?])
}

/// Answers a disc query exactly. Errors: a non-finite input (but `tmax`
/// may be infinite), a zero normal, a radius that is negative.
pub fn intersect_disc(dq: &DiscQuery) -> Result<DiscAnswer, ReferenceError> {
    if dq.tmax.is_nan() {
        return Err(ReferenceError::NonFinite);
    }
    let (o, d, c, n) = (vec3(dq.o)?, vec3(dq.d)?, vec3(dq.c)?, vec3(dq.n)?);
    let r = q(dq.r)?;
    if n.iter().all(|x| x.cmp0() == Ordering::Equal) {
        return Err(ReferenceError::Degenerate(
            "a surfel with a zero normal".into(),
        ));
    }
    if r.cmp0() == Ordering::Less {
        return Err(ReferenceError::Degenerate(
            "a surfel of negative radius".into(),
        ));
    }
    let denom = dot(&d, &n);
    if denom.cmp0() == Ordering::Equal {
        return Ok(DiscAnswer::miss());
    }
    let co: [Rational; 3] = std::array::from_fn(|i| Rational::from(&c[i] - &o[i]));
    let t = dot(&co, &n) / denom;
    let in_range = t.cmp0() == Ordering::Greater && (!dq.tmax.is_finite() || t <= q(dq.tmax)?);
    if !in_range {
        return Ok(DiscAnswer::miss());
    }
    let x: [Rational; 3] = std::array::from_fn(|i| &o[i] + Rational::from(&t * &d[i]));
    let off: [Rational; 3] = std::array::from_fn(|i| Rational::from(&x[i] - &c[i]));
    let dist2 = dot(&off, &off);
    let r2 = Rational::from(&r * &r);
    let side = dist2.cmp(&r2);
    if side == Ordering::Greater {
        return Ok(DiscAnswer::miss());
    }
    Ok(DiscAnswer {
        t: Some(round_rational(&t)?),
        p: Some([
            round_rational(&x[0])?,
            round_rational(&x[1])?,
            round_rational(&x[2])?,
        ]),
        t_exact: Some(t),
        on_rim: side == Ordering::Equal,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn query(o: [f32; 3], d: [f32; 3]) -> DiscQuery {
        DiscQuery {
            o,
            d,
            tmax: f32::INFINITY,
            c: [0.0, 0.0, 1.0],
            n: [0.0, 0.0, 2.0],
            r: 0.5,
        }
    }

    /// Straight up through the disc at z = 1: t = 1 inside, the rim a hit
    /// (on it), past the rim and in the plane misses, tmax short of it too.
    #[test]
    fn hits_inside_and_on_the_rim_misses_beyond() {
        let a = intersect_disc(&query([0.25, 0.0, 0.0], [0.0, 0.0, 1.0])).unwrap();
        assert_eq!(a.t.unwrap().f32, 1.0);
        assert!(!a.on_rim);
        let rim = intersect_disc(&query([0.5, 0.0, 0.0], [0.0, 0.0, 1.0])).unwrap();
        assert!(rim.on_rim && rim.t.is_some());
        let beyond = intersect_disc(&query([0.500_000_06, 0.0, 0.0], [0.0, 0.0, 1.0])).unwrap();
        assert!(beyond.t.is_none());
        let plane = intersect_disc(&query([0.0, 0.0, 1.0], [1.0, 0.0, 0.0])).unwrap();
        assert!(plane.t.is_none());
        let mut short = query([0.0, 0.0, 0.0], [0.0, 0.0, 1.0]);
        short.tmax = 0.999_999_94;
        assert!(intersect_disc(&short).unwrap().t.is_none());
        let mut zero = query([0.0; 3], [0.0, 0.0, 1.0]);
        zero.n = [0.0; 3];
        assert!(intersect_disc(&zero).is_err());
    }
}
