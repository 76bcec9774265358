//! The shapes, one file each.
//!
//! The six quadrics share one intersection procedure ([`Quadric`]): the ray is
//! moved to object space, the surface's equation is solved by the chosen
//! [`Method`](crate::Method), and each root in turn, nearest first, is tested
//! against the clipping (z range, `phimax`, radii): a clipped near root falls
//! through to the far root. Only then, and only for [`Shape::intersect`](crate::Shape::intersect),
//! is the differential geometry built.

mod cone;
mod cylinder;
mod disk;
mod hyperboloid;
mod mesh;
mod paraboloid;
mod quadric;
mod sphere;
pub(crate) mod triangle;

pub use cone::Cone;
pub use cylinder::Cylinder;
pub use disk::Disk;
pub use hyperboloid::Hyperboloid;
pub use mesh::{MeshData, MeshInput, TriangleMesh};
pub use paraboloid::Paraboloid;
pub use quadric::{BasicHit, Equation, Local, Quadric, Surface};
pub use sphere::Sphere;
pub use triangle::{Triangle, TriangleHit};

use crate::shape::ShapeError;

/// `phimax` in degrees as pbrt-v3 takes it: clamped to [0, 360], in radians;
/// an error when it is not finite or clamps to 0 (an empty surface).
pub(crate) fn phimax_radians(shape: &'static str, degrees: f32) -> Result<f32, ShapeError> {
    if !degrees.is_finite() {
        return Err(degenerate(shape, format!("phimax is {degrees}")));
    }
    let r = degrees.clamp(0.0, 360.0).to_radians();
    if r <= 0.0 {
        return Err(degenerate(shape, "phimax <= 0 leaves no surface".into()));
    }
    Ok(r)
}

pub(crate) fn degenerate(shape: &'static str, reason: String) -> ShapeError {
    ShapeError::Degenerate { shape, reason }
}

/// Checks that every parameter is finite.
pub(crate) fn finite(shape: &'static str, params: &[(&str, f32)]) -> Result<(), ShapeError> {
    for (name, v) in params {
        if !v.is_finite() {
            return Err(degenerate(shape, format!("{name} is {v}")));
        }
    }
    Ok(())
}

/// The azimuth of `(x, y)` in [0, 2π).
pub(crate) fn azimuth(x: f32, y: f32) -> f32 {
    let phi = y.atan2(x);
    if phi < 0.0 {
        phi + 2.0 * std::f32::consts::PI
    } else {
        phi
    }
}

/// `(cos φ, sin φ)` of the point `(x, y)`, from the point itself when it is
/// off the axis, else from the azimuth `phi`.
pub(crate) fn cos_sin(x: f32, y: f32, phi: f32) -> (f32, f32) {
    let rho = x.hypot(y);
    if rho > 0.0 {
        (x / rho, y / rho)
    } else {
        (phi.cos(), phi.sin())
    }
}

#[cfg(test)]
mod tests;

#[cfg(test)]
mod triangle_tests;
