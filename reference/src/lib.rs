//! `ulpray-reference`: exact and arbitrary-precision answers for ulpray.
//!
//! Written independently of ulpray's `f32` path and depending on rug alone: it
//! takes plain numbers (the `f32` values a scene and a ray are made of),
//! converts them exactly (every `f32` is a rational and an MPFR float without
//! rounding) and answers from them alone, so that a bug shared with the `f32`
//! code cannot hide.

#![warn(missing_docs)]
// `!(x > 0.0)` is written on purpose: it is true for NaN, which `x <= 0.0` is not.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use rug::{Float, Rational};

/// The exact value of an `f32` as a rational. `None` for NaN or infinities.
#[must_use]
pub fn exact(x: f32) -> Option<Rational> {
    Rational::from_f32(x)
}

/// The distance of the point `p` from the sphere of radius `radius` about the
/// origin, relative to the radius: `| |p| − r | / r`, correctly rounded to
/// `f64` up to the final rounding of a `prec`-bit MPFR evaluation.
///
/// `|p|² − r²` is formed exactly in rationals, so the subtraction that would
/// cancel in floating point does not; the remaining `(|p|² − r²)/(|p| + r)/r`
/// has no cancellation. `None` for non-finite input or `radius <= 0`.
#[must_use]
pub fn sphere_relative_distance(p: [f32; 3], radius: f32, prec: u32) -> Option<f64> {
    if !(radius > 0.0) {
        return None;
    }
    let r = exact(radius)?;
    let mut pp = Rational::new();
    for c in p {
        let c = exact(c)?;
        pp += c.clone() * c;
    }
    let diff = pp.clone() - r.clone() * r.clone();
    let norm = Float::with_val(prec, &pp).sqrt();
    let rf = Float::with_val(prec, &r);
    let d = Float::with_val(prec, &diff) / (norm + &rf) / rf;
    Some(d.abs().to_f64())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_on_and_off_the_sphere() {
        assert_eq!(
            sphere_relative_distance([0.0, 0.0, 1.0], 1.0, 128),
            Some(0.0)
        );
        assert_eq!(
            sphere_relative_distance([3.0, 4.0, 0.0], 5.0, 128),
            Some(0.0)
        );
        let d = sphere_relative_distance([0.0, 0.0, 2.0], 1.0, 128).unwrap();
        assert_eq!(d, 1.0);
        // one ulp above 1 on the z axis: 2^-23 exactly
        let d = sphere_relative_distance([0.0, 0.0, 1.0 + f32::EPSILON], 1.0, 128).unwrap();
        assert_eq!(d, f32::EPSILON as f64);
        assert_eq!(
            sphere_relative_distance([f32::NAN, 0.0, 0.0], 1.0, 128),
            None
        );
    }
}
