//! The Shape interface of the lecture, its shared state, and Primitive.

use std::fmt;
use std::sync::Arc;

use glam::Vec3;

use crate::geometry::{Bounds3, Ray, Transform};
use crate::interaction::{DifferentialGeometry, Hit};
use crate::method::Method;

/// A shape's identity: unique within a scene, starting at 1; 0 means "no shape".
///
/// Ids are handed out by the scene in the order its `Shape` directives appear
/// (see [`ShapeIds`]), not from a process-wide counter, so that the same file
/// always gives the same ids.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct ShapeId(pub u32);

impl ShapeId {
    /// "No shape".
    pub const NONE: ShapeId = ShapeId(0);
}

impl fmt::Display for ShapeId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.0)
    }
}

/// Hands out shape ids 1, 2, 3, ...
#[derive(Debug)]
pub struct ShapeIds(u32);

impl Default for ShapeIds {
    fn default() -> Self {
        Self(1)
    }
}

impl ShapeIds {
    /// The next unused id.
    pub fn next_id(&mut self) -> ShapeId {
        let id = ShapeId(self.0);
        self.0 += 1;
        id
    }
}

/// What every shape carries: its placement, orientation and id.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShapeCommon {
    /// Object space to world space.
    pub object_to_world: Transform,
    /// World space to object space (the inverse of `object_to_world`).
    pub world_to_object: Transform,
    /// `ReverseOrientation` was in effect: the normal is flipped.
    pub reverse_orientation: bool,
    /// `object_to_world` is a mirror: the normal is flipped (again).
    pub transform_swaps_handedness: bool,
    /// The shape's id.
    pub id: ShapeId,
}

impl ShapeCommon {
    /// The shared state of a shape placed by `object_to_world`.
    #[must_use]
    pub fn new(object_to_world: Transform, reverse_orientation: bool, id: ShapeId) -> Self {
        Self {
            object_to_world,
            world_to_object: object_to_world.inverse(),
            reverse_orientation,
            transform_swaps_handedness: object_to_world.swaps_handedness(),
            id,
        }
    }

    /// Whether the geometric normal is flipped: once for each of
    /// `ReverseOrientation` and a mirroring transform, so two flips cancel.
    #[must_use]
    pub fn flips_normal(&self) -> bool {
        self.reverse_orientation ^ self.transform_swaps_handedness
    }
}

/// A shape that cannot be built, or an operation a shape does not have.
#[derive(Clone, Debug, PartialEq)]
pub enum ShapeError {
    /// Parameters that describe an empty or degenerate surface.
    Degenerate {
        /// The shape's name.
        shape: &'static str,
        /// Which parameter and why.
        reason: String,
    },
    /// Input that does not describe a shape (a mesh index out of range, counts
    /// that do not match).
    Invalid {
        /// The shape's name.
        shape: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// `refine` on a shape that intersects directly.
    NotRefinable(&'static str),
}

impl fmt::Display for ShapeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ShapeError::Degenerate { shape, reason } => write!(f, "degenerate {shape}: {reason}"),
            ShapeError::Invalid { shape, reason } => write!(f, "invalid {shape}: {reason}"),
            ShapeError::NotRefinable(s) => write!(f, "{s} cannot be refined"),
        }
    }
}

impl std::error::Error for ShapeError {}

/// The interface every shape implements (the lecture's `Shape`).
///
/// Intersection is in two steps, as in pbrt-v4: a basic step that finds `t`
/// (and that [`Shape::intersect_p`] stops at), and a second step, paid only by
/// [`Shape::intersect`], that builds the differential geometry.
pub trait Shape: Send + Sync + fmt::Debug {
    /// The shared state: transforms, orientation, id.
    fn common(&self) -> &ShapeCommon;

    /// The shape's name in scene files ("sphere", "cone", ...).
    fn name(&self) -> &'static str;

    /// A box around the shape in object space.
    fn object_bound(&self) -> Bounds3;

    /// A box around the shape in world space: by default the transformed
    /// object box (which may be loose under rotation).
    fn world_bound(&self) -> Bounds3 {
        self.common().object_to_world.bounds(&self.object_bound())
    }

    /// Whether [`Shape::intersect`] works; if not, use [`Shape::refine`].
    fn can_intersect(&self) -> bool {
        true
    }

    /// Shapes that together replace this one (a mesh into triangles).
    fn refine(&self) -> Result<Vec<Arc<dyn Shape>>, ShapeError> {
        Err(ShapeError::NotRefinable(self.name()))
    }

    /// The nearest hit with `0 < t <= ray.tmax`, in world space, by `method`.
    fn intersect(&self, ray: &Ray, method: Method) -> Option<Hit>;

    /// Whether there is any hit with `0 < t <= ray.tmax`; never builds
    /// differential geometry.
    fn intersect_p(&self, ray: &Ray, method: Method) -> bool;

    /// Surface area in object space, in closed form.
    fn area(&self) -> f32;

    /// The shading geometry at `dg` (perturbed normals, for meshes); by
    /// default the geometry itself.
    fn shading_geometry(
        &self,
        _object_to_world: &Transform,
        dg: &DifferentialGeometry,
    ) -> DifferentialGeometry {
        *dg
    }

    /// The stored parameters, for shapes the reference path can answer for.
    fn params(&self) -> Option<ShapeParams> {
        None
    }

    /// The mesh data, for a triangle mesh (what Embree is given).
    fn mesh(&self) -> Option<&Arc<crate::shapes::MeshData>> {
        None
    }

    /// The differential geometry at a world-space point on (or within
    /// rounding of) the surface, for hits found by another path (Embree).
    fn surface_geometry(&self, _p: Vec3) -> Option<DifferentialGeometry> {
        None
    }

    /// The shape's id.
    fn id(&self) -> ShapeId {
        self.common().id
    }
}

/// A quadric's stored parameters (angles in radians), as the reference path
/// takes them: the plain numbers the shape is made of.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ShapeParams {
    /// See [`crate::shapes::Sphere`].
    Sphere {
        /// Radius.
        radius: f32,
        /// Lower clip.
        zmin: f32,
        /// Upper clip.
        zmax: f32,
        /// Largest azimuth, radians.
        phimax: f32,
    },
    /// See [`crate::shapes::Cylinder`].
    Cylinder {
        /// Radius.
        radius: f32,
        /// Lower end.
        zmin: f32,
        /// Upper end.
        zmax: f32,
        /// Largest azimuth, radians.
        phimax: f32,
    },
    /// See [`crate::shapes::Disk`].
    Disk {
        /// Height of the plane.
        height: f32,
        /// Outer radius.
        radius: f32,
        /// Inner radius.
        inner_radius: f32,
        /// Largest azimuth, radians.
        phimax: f32,
    },
    /// See [`crate::shapes::Cone`].
    Cone {
        /// Apex height.
        height: f32,
        /// Base radius.
        radius: f32,
        /// Largest azimuth, radians.
        phimax: f32,
    },
    /// See [`crate::shapes::Paraboloid`].
    Paraboloid {
        /// Radius at zmax.
        radius: f32,
        /// Lower clip.
        zmin: f32,
        /// Upper clip.
        zmax: f32,
        /// Largest azimuth, radians.
        phimax: f32,
    },
    /// See [`crate::shapes::Hyperboloid`].
    Hyperboloid {
        /// First end of the segment.
        p1: Vec3,
        /// Second end.
        p2: Vec3,
        /// Largest azimuth, radians.
        phimax: f32,
    },
}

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
