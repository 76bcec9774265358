//! Primitive: a shape with its appearance; and, re-exported, the Shape
//! interface and its typed view (defined in [`crate::shapes`], beside the
//! shapes that implement it).

use std::sync::Arc;

use glam::Vec3;

pub use crate::interaction::{ShapeId, ShapeIds};
pub use crate::shapes::{Shape, ShapeCommon, ShapeError, ShapeKind};

/// How a surface scatters light: a diffuse colour, or nothing (`Material "none"`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Material {
    /// Lambertian reflection with this reflectance.
    Diffuse(Vec3),
    /// No scattering (an emitter's own surface, for example).
    None,
}

impl Default for Material {
    fn default() -> Self {
        Material::Diffuse(Vec3::splat(0.5))
    }
}

/// A shape with its appearance: the lecture's Primitive = Shape + Material.
#[derive(Clone, Debug)]
pub struct Primitive {
    /// The geometry.
    pub shape: Arc<dyn Shape>,
    /// The material.
    pub material: Material,
    /// Emitted radiance, for the shape of an `AreaLightSource`.
    pub emission: Option<Vec3>,
}
