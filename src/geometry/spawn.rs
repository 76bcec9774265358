//! Rays leaving a surface without hitting it again (pbrt-v3, 3.9.5).

use glam::Vec3;

use super::Ray;
use crate::numeric::{next_down, next_up};

/// The origin for a ray leaving the point `p`, whose computed position is
/// within `p_error` (per axis) of the true surface, in direction `w`: `p`
/// moved along the normal `n` (to `w`'s side) by `|n|·p_error`, the distance
/// that clears the error box, then rounded one more ulp away from `p`, so
/// that the rounding of the addition cannot bring it back inside.
#[must_use]
pub fn offset_ray_origin(p: Vec3, p_error: Vec3, n: Vec3, w: Vec3) -> Vec3 {
    let d = n.abs().dot(p_error);
    let mut offset = n * d;
    if w.dot(n) < 0.0 {
        offset = -offset;
    }
    let mut po = p + offset;
    for i in 0..3 {
        if offset[i] > 0.0 {
            po[i] = next_up(po[i]);
        } else if offset[i] < 0.0 {
            po[i] = next_down(po[i]);
        }
    }
    po
}

/// A ray from a surface point in direction `w` (see [`offset_ray_origin`]).
#[must_use]
pub fn spawn_ray(p: Vec3, p_error: Vec3, n: Vec3, w: Vec3) -> Ray {
    Ray::new(offset_ray_origin(p, p_error, n, w), w)
}
