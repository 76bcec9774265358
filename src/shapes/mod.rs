//! The shapes, by family, one file each.
//!
//! - [`quadrics`]: the six quadrics and the one intersection procedure they
//!   share ([`Quadric`]): the ray is moved to object space, the surface's
//!   equation is solved by the chosen [`Method`], and each root in turn,
//!   nearest first, is tested against the clipping (z range, `phimax`,
//!   radii): a clipped near root falls through to the far root. Only then,
//!   and only for [`Shape::intersect`], is the differential geometry built.
//! - [`mesh`]: triangle meshes, the triangle kernels and methods, the SIMD
//!   packs, PLY files.
//! - [`refined`]: the shapes traced as the triangle mesh they refine into
//!   (height fields, NURBS, subdivision surfaces, fractals).
//! - [`compound`]: shapes made of other shapes (CSG, object instances).
//! - [`surfels`]: point clouds of oriented discs.
//!
//! The [`Shape`] interface, its typed view [`ShapeKind`] and the state every
//! shape carries ([`ShapeCommon`]) live here, above the families that
//! implement them. A shape's file imports from `crate::shapes` and the layers
//! below it (`geometry`, `numeric`, `interaction`, `params`, `accel`), never
//! from the scene or anything above (docs/architecture.md).

pub mod compound;
pub mod mesh;
pub mod quadrics;
pub mod refined;
pub mod surfels;

pub use compound::csg::Csg;
pub use compound::instance::{Children, Instance, ProtoShape, Prototype};
pub use mesh::mesh_data::{CloudInput, MeshData, MeshInput};
#[cfg(feature = "ply")]
pub use mesh::ply::parse as parse_ply;
pub use mesh::triangle::{test_triangle, Triangle, TriangleHit};
pub use mesh::TriangleMesh;
#[cfg(feature = "reference")]
pub use quadrics::reference::reference_shape_in;
pub use quadrics::{
    BasicHit, CertifiedLevel, Cone, Cylinder, Disk, Equation, Hyperboloid, Local, Paraboloid,
    Quadric, Sphere, Surface,
};
pub use refined::fractal::{FractalTerrain, Menger};
pub use refined::heightfield::{Heightfield, HeightfieldIntersector};
pub use refined::nurbs::{
    Dicing, KnotVector, Nurbs, NurbsIntersector, SurfaceHit, SurfacePoint, MAX_DICE, MAX_ORDER,
    PBRT_DICE,
};
pub use refined::subdiv::{CatmullClark, LoopSubdiv};
pub use surfels::{SurfelData, Surfels};

use std::fmt;

use glam::Vec3;
use std::path::PathBuf;
use std::sync::Arc;

use crate::geometry::{Bounds3, Ray, Transform};
pub use crate::interaction::ShapeId;
use crate::interaction::{DifferentialGeometry, Hit, NearestHit};
use crate::method::Method;
use crate::params::{Loc, ParamSet, SceneError};

/// What every shape carries: its placement, orientation and id.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShapeCommon {
    /// Object space to world space; [`ShapeCommon::world_to_object`] is its
    /// inverse (the same matrices the other way round: a transform holds both
    /// directions, so a shape carries one).
    pub object_to_world: Transform,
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
            reverse_orientation,
            transform_swaps_handedness: object_to_world.swaps_handedness(),
            id,
        }
    }

    /// World space to object space: `object_to_world`'s matrices swapped (no
    /// arithmetic).
    #[must_use]
    #[inline]
    pub fn world_to_object(&self) -> Transform {
        self.object_to_world.inverse()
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
    /// Refinement produced geometry that cannot be traced (a vertex that is
    /// not finite once transformed, for example).
    Refinement {
        /// The shape's name.
        shape: &'static str,
        /// What went wrong.
        reason: String,
    },
}

impl fmt::Display for ShapeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ShapeError::Degenerate { shape, reason } => write!(f, "degenerate {shape}: {reason}"),
            ShapeError::Invalid { shape, reason } => write!(f, "invalid {shape}: {reason}"),
            ShapeError::NotRefinable(s) => write!(f, "{s} cannot be refined"),
            ShapeError::Refinement { shape, reason } => {
                write!(f, "refining {shape} failed: {reason}")
            }
        }
    }
}

impl std::error::Error for ShapeError {}

/// What a shape is: one variant per shape, matched without a wildcard by
/// every consumer that must know (Embree, the reference adapter, the report),
/// so that a new shape makes the compiler list each place that handles it.
/// In the spirit of parry's `TypedShape`.
///
/// Shapes that refine ([`TriangleMesh`], [`Heightfield`], [`Nurbs`],
/// [`LoopSubdiv`], [`CatmullClark`], [`Menger`], [`FractalTerrain`]) are traced as the triangle mesh
/// [`Shape::refine`] gives: a consumer that handles meshes handles them by
/// that one path. An [`Instance`] is traced as the shapes
/// [`Shape::refine_shapes`] gives, each handled as what it is.
#[derive(Clone, Copy, Debug)]
pub enum ShapeKind<'a> {
    /// `Shape "sphere"`.
    Sphere(&'a Quadric<Sphere>),
    /// `Shape "cylinder"`.
    Cylinder(&'a Quadric<Cylinder>),
    /// `Shape "disk"`.
    Disk(&'a Quadric<Disk>),
    /// `Shape "cone"`.
    Cone(&'a Quadric<Cone>),
    /// `Shape "paraboloid"`.
    Paraboloid(&'a Quadric<Paraboloid>),
    /// `Shape "hyperboloid"`.
    Hyperboloid(&'a Quadric<Hyperboloid>),
    /// `Shape "trianglemesh"` and `Shape "plymesh"`.
    TriangleMesh(&'a TriangleMesh),
    /// `Shape "heightfield"`.
    Heightfield(&'a Heightfield),
    /// `Shape "nurbs"`.
    Nurbs(&'a Nurbs),
    /// `Shape "loopsubdiv"`.
    LoopSubdiv(&'a LoopSubdiv),
    /// `Shape "catmullclark"` (an extension).
    CatmullClark(&'a CatmullClark),
    /// `Shape "menger"` (an extension): the Menger sponge.
    Menger(&'a Menger),
    /// `Shape "fractalterrain"` (an extension): midpoint displacement.
    FractalTerrain(&'a FractalTerrain),
    /// `Shape "surfels"` (an extension): a point cloud of oriented discs,
    /// intersected directly through its own BVH.
    Surfels(&'a Surfels),
    /// `Shape "csg"` (an extension): a boolean operation on two solids.
    Csg(&'a Csg),
    /// `ObjectInstance`: a prototype's shapes placed in the world, what it
    /// refines into ([`Shape::refine_shapes`]).
    Instance(&'a Instance),
}

impl ShapeKind<'_> {
    /// The shape's name in scene files (a PLY mesh is a `trianglemesh`).
    #[must_use]
    pub fn name(&self) -> &'static str {
        match self {
            ShapeKind::Sphere(_) => "sphere",
            ShapeKind::Cylinder(_) => "cylinder",
            ShapeKind::Disk(_) => "disk",
            ShapeKind::Cone(_) => "cone",
            ShapeKind::Paraboloid(_) => "paraboloid",
            ShapeKind::Hyperboloid(_) => "hyperboloid",
            ShapeKind::TriangleMesh(_) => "trianglemesh",
            ShapeKind::Heightfield(_) => "heightfield",
            ShapeKind::Nurbs(_) => "nurbs",
            ShapeKind::LoopSubdiv(_) => "loopsubdiv",
            ShapeKind::CatmullClark(_) => "catmullclark",
            ShapeKind::Menger(_) => "menger",
            ShapeKind::FractalTerrain(_) => "fractalterrain",
            ShapeKind::Surfels(_) => "surfels",
            ShapeKind::Csg(_) => "csg",
            ShapeKind::Instance(_) => "objectinstance",
        }
    }
}

/// The interface every shape implements (the lecture's `Shape`).
///
/// Intersection is in two steps, as in pbrt-v4: a basic step that finds `t`
/// (and that [`Shape::intersect_p`] stops at), and a second step, paid only by
/// [`Shape::intersect`], that builds the differential geometry.
///
/// A shape that refines (its [`Shape::can_intersect`] is false) turns into a
/// triangle mesh ([`MeshData`]) once, on the first call of [`Shape::refine`],
/// or into other shapes ([`Shape::refine_shapes`]: an [`Instance`]), and
/// keeps it; a scene wraps it in an
/// [`scene::LazyAggregate`](crate::scene::LazyAggregate), which refines it and
/// builds its BVH (over the mesh's triangles, or over the shapes, each that
/// refines wrapped in turn) the first time a ray reaches its box.
pub trait Shape: Send + Sync + fmt::Debug {
    /// The shared state: transforms, orientation, id.
    fn common(&self) -> &ShapeCommon;

    /// What the shape is (see [`ShapeKind`]).
    fn kind(&self) -> ShapeKind<'_>;

    /// The shape's name in scene files ("sphere", "cone", ...).
    fn name(&self) -> &'static str {
        self.kind().name()
    }

    /// A box around the shape in object space.
    fn object_bound(&self) -> Bounds3;

    /// A box around the shape in world space: by default the transformed
    /// object box (which may be loose under rotation).
    fn world_bound(&self) -> Bounds3 {
        self.common().object_to_world.bounds(&self.object_bound())
    }

    /// Whether the scene should intersect the shape itself; if not, it is
    /// traced as the mesh [`Shape::refine`] gives, through a BVH.
    fn can_intersect(&self) -> bool {
        true
    }

    /// The triangle mesh this shape is traced as, in world space: made on the
    /// first call and shared after it. An error for a shape that does not
    /// refine, or whose refinement fails.
    fn refine(&self) -> Result<Arc<MeshData>, ShapeError> {
        Err(ShapeError::NotRefinable(self.name()))
    }

    /// The shapes this shape is traced as, in world space, with the number
    /// each one's primitives start at: made on the first call and shared
    /// after it (an [`Instance`]). An error for a shape that does not refine
    /// into shapes, or whose refinement fails.
    fn refine_shapes(&self) -> Result<Arc<Children>, ShapeError> {
        Err(ShapeError::NotRefinable(self.name()))
    }

    /// A hit on the mesh [`Shape::refine`] gives, moved onto the shape's
    /// true surface where the shape does that (a NURBS surface with the
    /// `"surface"` intersector); by default the hit itself.
    fn on_surface(&self, _ray: &Ray, hit: Hit) -> Hit {
        hit
    }

    /// The nearest hit with `0 < t <= ray.tmax`, in world space, by `method`.
    fn intersect(&self, ray: &Ray, method: Method) -> Option<Hit>;

    /// Whether there is any hit with `0 < t <= ray.tmax`; never builds
    /// differential geometry.
    fn intersect_p(&self, ray: &Ray, method: Method) -> bool;

    /// Whether [`Shape::on_surface`] may change a hit's `t` (a NURBS surface
    /// with the `"surface"` intersector): then only the full hit knows it.
    fn moves_hits(&self) -> bool {
        false
    }

    /// The nearest hit of [`Shape::intersect`] without its differential
    /// geometry, where the shape can leave it out (a mesh: the winner's
    /// `t`, number and barycentrics, its normal from the vertices the
    /// search already holds); by default the full hit's basic part.
    fn intersect_basic(&self, ray: &Ray, method: Method) -> Option<NearestHit> {
        self.intersect(ray, method).map(|h| NearestHit::of(&h))
    }

    /// A per-axis bound, in world space, on how far the hit point `hit.dg.p`
    /// is from the shape's true surface, for spawning rays off it
    /// ([`spawn_ray`](crate::geometry::spawn_ray)): the hit's own
    /// [`Hit::p_error`] where its method computed one, else (a quadric) one
    /// computed now, so that a camera ray pays nothing for it. `None` where
    /// the shape has none.
    fn spawn_error(&self, hit: &Hit) -> Option<Vec3> {
        hit.p_error
    }

    /// Surface area in world space (what an area light emits from). Exact for
    /// meshes and for quadrics under a similarity; see each shape for others.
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

    /// The shape's id.
    fn id(&self) -> ShapeId {
        self.common().id
    }
}

/// Where a shape is being made from a scene file: what a shape's
/// `from_params` needs besides its parameter list.
#[derive(Debug)]
pub struct ShapeSite<'a> {
    /// The shape's type as written ("sphere", "plymesh", ...).
    pub name: &'a str,
    /// Its placement, orientation and id.
    pub common: ShapeCommon,
    /// The position of its `Shape` directive.
    pub loc: Loc,
    /// The directory of each file read so far, by file index (a file a shape
    /// names is relative to the file that names it).
    pub dirs: &'a [PathBuf],
    /// The objects defined so far (`ObjectBegin`), by name.
    pub objects: &'a std::collections::HashMap<String, Arc<Prototype>>,
    /// Things the shape's parameters asked for that are not used: what and
    /// where, for the scene's notes.
    pub ignored: Vec<(String, Loc)>,
}

impl ShapeSite<'_> {
    /// A shape error at the directive, named as `Shape "name": ...`.
    #[must_use]
    pub fn error(&self, e: ShapeError) -> SceneError {
        self.err(format!("Shape \"{}\": {e}", self.name))
    }

    /// [`ShapeSite::error`] at parameter `name` where it is given (else at
    /// the directive): for an error about that parameter's value.
    #[must_use]
    pub fn error_in(&self, set: &ParamSet, name: &str, e: ShapeError) -> SceneError {
        let at = set.loc_of(name).unwrap_or(self.loc);
        SceneError::at(at, format!("Shape \"{}\": {e}", self.name))
    }

    /// An error at the directive.
    #[must_use]
    pub fn err(&self, msg: impl Into<String>) -> SceneError {
        SceneError::at(self.loc, msg)
    }

    /// Lists `what` as ignored, at `loc`.
    pub fn ignore(&mut self, what: String, loc: Loc) {
        self.ignored.push((what, loc));
    }

    /// The directory of the file `loc` is in.
    #[must_use]
    pub fn dir_of(&self, loc: Loc) -> PathBuf {
        self.dirs.get(loc.file).cloned().unwrap_or_default()
    }
}

/// Builds a shape from its parameter list.
pub type Builder = fn(&ParamSet, &mut ShapeSite) -> Result<Arc<dyn Shape>, SceneError>;

/// Every shape type a scene file can name, with its builder: the parser
/// dispatches on this table and knows no shape's parameters.
pub const BUILDERS: [(&str, Builder); 16] = [
    ("sphere", Quadric::<Sphere>::from_params),
    ("cylinder", Quadric::<Cylinder>::from_params),
    ("disk", Quadric::<Disk>::from_params),
    ("cone", Quadric::<Cone>::from_params),
    ("paraboloid", Quadric::<Paraboloid>::from_params),
    ("hyperboloid", Quadric::<Hyperboloid>::from_params),
    ("trianglemesh", TriangleMesh::from_params),
    ("plymesh", TriangleMesh::from_ply_params),
    ("heightfield", Heightfield::from_params),
    ("nurbs", Nurbs::from_params),
    ("loopsubdiv", LoopSubdiv::from_params),
    ("catmullclark", CatmullClark::from_params),
    ("menger", Menger::from_params),
    ("fractalterrain", FractalTerrain::from_params),
    ("surfels", Surfels::from_params),
    ("csg", Csg::from_params),
];

/// The builder of shape type `name`, if there is one.
#[must_use]
pub fn builder(name: &str) -> Option<Builder> {
    BUILDERS.iter().find(|(n, _)| *n == name).map(|(_, b)| *b)
}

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

thread_local! {
    /// How many times the certified method on this thread asked the exact
    /// reference.
    static CERTIFIED_ESCALATIONS: std::cell::Cell<u64> = const { std::cell::Cell::new(0) };
}

/// How many times the certified method on this thread has asked the exact
/// reference so far: a quadric its balls left undecided, a triangle test
/// its bound left undecided, the order of two triangles or two shapes at
/// the same rounded `t`, every surfel a ray reaches. The report's escalation count reads it before and
/// after a ray.
#[must_use]
pub fn certified_escalations() -> u64 {
    CERTIFIED_ESCALATIONS.with(std::cell::Cell::get)
}

/// Counts one question of the certified method to the reference.
pub(crate) fn note_certified_escalation() {
    CERTIFIED_ESCALATIONS.with(|c| c.set(c.get() + 1));
}
