//! `ulpray-reference`: exact and arbitrary-precision answers for ulpray.
//!
//! Written independently of ulpray's `f32` path and depending on rug alone: it
//! takes plain numbers (the `f32` values a scene and a ray are made of),
//! converts them exactly (every `f32` is a rational and an MPFR float without
//! rounding) and answers from them alone, so that a bug shared with the `f32`
//! code cannot hide.
//!
//! - [`intersect`]: a ray against a quadric. The object-to-world matrix is
//!   inverted exactly; the roots are kept as exact numbers `a + b√D`; whether a
//!   root is in `(0, tmax]` and whether it is clipped by z or the radii is
//!   decided exactly; the φ comparison against `phimax`, which involves
//!   `atan2`, is decided on rigorous MPFR intervals — with certainty, and
//!   always eventually: φ of a point with algebraic coordinates can equal the
//!   rational `phimax` only if `e^{i·phimax}` were algebraic, which
//!   Lindemann–Weierstrass rules out for `phimax ≠ 0`, and the axis cases
//!   (φ exactly 0 or π) are settled by exact signs; and `t`, `p`, `n`, `(u, v)`
//!   are rounded correctly to `f32` and `f64` by raising the precision until the
//!   rounding is certain (Ziv), up to a cap past which the answer is
//!   [`ReferenceError::Undecided`].
//! - [`intersect_triangle`]: a ray against a triangle in rationals: `t` and
//!   the barycentrics exactly, the inside/edge/vertex classification exactly.
//! - [`intersect_disc`]: a ray against an oriented disc (a surfel) in
//!   rationals: the plane crossing and the rim decided exactly.
//! - [`nurbs_point`]: a NURBS surface's point and partial derivatives at
//!   given `f32` parameters, exactly in rationals (Cox–de Boor), and its
//!   world-space image.
//! - [`loop_limit`]: Loop subdivision (Warren's β) run exactly in rationals,
//!   every level, and the limit positions.
//! - [`csg_events`]: which crossings of two solids' pieces along a ray are
//!   crossings of their union, intersection or difference, by the winding
//!   number of each operand's pieces and the exact order of the crossings.
//! - [`sphere_relative_distance`]: how far a point is from a sphere, for the
//!   property tests.
//!
//! ```
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! use ulpray_reference::{intersect, Query, RayIn, ShapeIn};
//!
//! let identity = [1., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1.];
//! let q = Query {
//!     ray: RayIn { o: [0.5, 0.0, -5.0], d: [0.0, 0.0, 1.0], tmax: f32::INFINITY },
//!     shape: ShapeIn::Sphere { radius: 1.0, zmin: -1.0, zmax: 1.0, phimax: 6.283_185_5 },
//!     object_to_world: identity,
//!     reverse_orientation: false,
//! };
//! let hit = intersect(&q)?.hit.ok_or("a miss")?;
//! // t = 5 − √3/2 = 4.1339745962155613532…, correctly rounded to f32 and to f64
//! let exact = "4.13397459621556135323627682924706381652";
//! assert_eq!(hit.t.f32, exact.parse::<f32>()?);
//! assert_eq!(hit.t.f64, exact.parse::<f64>()?);
//! # Ok(())
//! # }
//! ```

#![warn(missing_docs)]
// `!(x > 0.0)` is written on purpose: it is true for NaN, which `x <= 0.0` is not.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod csg;
mod disc;
mod interval;
mod nurbs;
mod quadric;
mod subdiv;
mod surd;
mod transform;
mod triangle;

use std::fmt;

use rug::{Float, Rational};

pub use csg::{csg_events, CsgCrossing, CsgEvent, CsgOpIn, CsgT};
pub use disc::{intersect_disc, DiscAnswer, DiscQuery};
pub use interval::{Iv, Rounded};
/// The arbitrary-precision crate the answers are computed with.
pub use nurbs::{correctly_rounded, nurbs_point, NurbsPoint, NurbsQuery};
pub use quadric::{
    crossings, distance_to_surface, intersect, intersect_with, Answer, Classification, HitValues,
    Miss, Precision, QuadricCrossing, Query, RayIn, Root, ShapeIn,
};
pub use rug;
pub use subdiv::{
    butterfly_levels, butterfly_levels_iv, catmull_clark_levels, catmull_clark_limit, cos_turn,
    cosines_enclosed, loop_levels, loop_levels_original, loop_limit, loop_limit_original,
    CatmullClarkQuery, ExactLevel, ExactPolyLevel, IvLevel, LoopMesh, LoopQuery, Num, IV_PREC,
};
pub use surd::Surd;
pub use transform::Affine;
pub use triangle::{
    intersect_triangle, intersect_triangle_exact, intersect_triangle_iv, triangle_plane_t,
    TriangleAnswer, TriangleClass, TriangleQuery, Where,
};

/// A question the reference cannot answer.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ReferenceError {
    /// A NaN or infinite input where a finite one is needed.
    NonFinite,
    /// The matrix's bottom row is not `0 0 0 1`.
    Projective,
    /// The matrix has no inverse.
    Singular,
    /// Shape parameters that describe no surface.
    Degenerate(String),
    /// A decision or rounding was still uncertain at this many bits.
    Undecided {
        /// The last precision tried.
        precision: u32,
    },
}

impl fmt::Display for ReferenceError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ReferenceError::NonFinite => f.write_str("a NaN or infinite input"),
            ReferenceError::Projective => f.write_str("a projective object-to-world matrix"),
            ReferenceError::Singular => f.write_str("a singular object-to-world matrix"),
            ReferenceError::Degenerate(s) => write!(f, "degenerate shape: {s}"),
            ReferenceError::Undecided { precision } => write!(f, "undecided at {precision} bits"),
        }
    }
}

impl std::error::Error for ReferenceError {}

/// The exact value of an `f32` as a rational.
pub(crate) fn q(x: f32) -> Result<Rational, ReferenceError> {
    Rational::from_f32(x).ok_or(ReferenceError::NonFinite)
}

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
mod tests;
