//! From a placed shape and a ray to the reference crate's plain numbers.

use std::fmt;

use ulpray_reference::{intersect, Answer, Query, RayIn, ReferenceError, ShapeIn};

use crate::geometry::Ray;
use crate::scene::Scene;
use crate::shape::{Shape, ShapeParams};

/// Why a reference answer could not be had.
#[derive(Clone, Debug, PartialEq)]
pub enum VerifyError {
    /// The shape has no reference implementation (it is not a quadric).
    Unsupported(&'static str),
    /// The reference could not decide or refused the input.
    Reference(ReferenceError),
}

impl fmt::Display for VerifyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            VerifyError::Unsupported(s) => write!(f, "the reference path has no {s}"),
            VerifyError::Reference(e) => write!(f, "reference: {e}"),
        }
    }
}

impl std::error::Error for VerifyError {}

/// The reference's question for `shape` and `ray`: the shape's stored `f32`
/// parameters, its `f32` object-to-world matrix, the ray's `f32` numbers.
#[must_use]
pub fn query(shape: &dyn Shape, ray: &Ray) -> Option<Query> {
    let shape_in = match shape.params()? {
        ShapeParams::Sphere {
            radius,
            zmin,
            zmax,
            phimax,
        } => ShapeIn::Sphere {
            radius,
            zmin,
            zmax,
            phimax,
        },
        ShapeParams::Cylinder {
            radius,
            zmin,
            zmax,
            phimax,
        } => ShapeIn::Cylinder {
            radius,
            zmin,
            zmax,
            phimax,
        },
        ShapeParams::Disk {
            height,
            radius,
            inner_radius,
            phimax,
        } => ShapeIn::Disk {
            height,
            radius,
            inner_radius,
            phimax,
        },
        ShapeParams::Cone {
            height,
            radius,
            phimax,
        } => ShapeIn::Cone {
            height,
            radius,
            phimax,
        },
        ShapeParams::Paraboloid {
            radius,
            zmin,
            zmax,
            phimax,
        } => ShapeIn::Paraboloid {
            radius,
            zmin,
            zmax,
            phimax,
        },
        ShapeParams::Hyperboloid { p1, p2, phimax } => ShapeIn::Hyperboloid {
            p1: p1.to_array(),
            p2: p2.to_array(),
            phimax,
        },
    };
    Some(Query {
        ray: RayIn {
            o: ray.o.to_array(),
            d: ray.d.to_array(),
            tmax: ray.tmax,
        },
        shape: shape_in,
        object_to_world: shape.common().object_to_world.matrix().to_cols_array(),
        reverse_orientation: shape.common().reverse_orientation,
    })
}

/// The reference answer for one shape.
pub fn reference(shape: &dyn Shape, ray: &Ray) -> Result<Answer, VerifyError> {
    let q = query(shape, ray).ok_or(VerifyError::Unsupported(shape.name()))?;
    intersect(&q).map_err(VerifyError::Reference)
}

/// The nearest reference hit over every primitive of the scene (each shape
/// tested, no BVH: nothing of the `f32` path is involved), with the
/// primitive's index. Of hits whose `t` rounds to the same `f64`, the one
/// with the smaller shape id.
pub fn scene_reference(scene: &Scene, ray: &Ray) -> Result<Option<(usize, Answer)>, VerifyError> {
    let mut best: Option<(usize, Answer)> = None;
    for (i, p) in scene.primitives.iter().enumerate() {
        let a = reference(p.shape.as_ref(), ray)?;
        let Some(h) = a.hit else { continue };
        let better = match &best {
            None => true,
            Some((_, b)) => b.hit.is_some_and(|bh| h.t.f64 < bh.t.f64),
        };
        if better {
            best = Some((i, a));
        }
    }
    Ok(best)
}
