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

pub use quadrics::{QuadricOps, QuadricRef};

#[cfg(feature = "reference")]
use refined::subdiv::exact::ExactMesh;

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

/// What a shape is: a consumer that must know (Embree, the exact layer, the
/// report, the scene) matches this typed view, without a wildcard, so that
/// a new shape makes the compiler list each place that handles it. Two
/// levels, in the spirit of parry's `TypedShape`: the families, and inside
/// each the shapes ([`QuadricRef`], [`RefinedRef`]).
///
/// How a shape is traced follows from it ([`ShapeKind::traced_as`]): a
/// quadric, a point cloud and a CSG shape are intersected themselves; a
/// shape that refines, as the triangle mesh it refines into, so a consumer
/// that handles meshes handles them all by that one path; an [`Instance`],
/// as the shapes it places, each handled as what it is.
#[derive(Clone, Copy, Debug)]
pub enum ShapeKind<'a> {
    /// One of the six quadrics.
    Quadric(QuadricRef<'a>),
    /// A triangle mesh, or a shape traced as the mesh it refines into.
    Refined(RefinedRef<'a>),
    /// `Shape "surfels"` (an extension): a point cloud of oriented discs,
    /// intersected directly through its own BVH.
    Surfels(&'a Surfels),
    /// `Shape "csg"` (an extension): a boolean operation on two solids.
    Csg(&'a Csg),
    /// `ObjectInstance`: a prototype's shapes placed in the world
    /// ([`Instance::children`]).
    Instance(&'a Instance),
}

/// The shapes traced as a triangle mesh ([`ShapeKind::Refined`]).
#[derive(Clone, Copy, Debug)]
pub enum RefinedRef<'a> {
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
}

impl<'a> RefinedRef<'a> {
    /// The shape as its refinement: its mesh, and what a mesh consumer
    /// needs of it. The one place the seven are told apart for that.
    #[must_use]
    pub fn refines(self) -> &'a dyn Refines {
        match self {
            RefinedRef::TriangleMesh(s) => s,
            RefinedRef::Heightfield(s) => s,
            RefinedRef::Nurbs(s) => s,
            RefinedRef::LoopSubdiv(s) => s,
            RefinedRef::CatmullClark(s) => s,
            RefinedRef::Menger(s) => s,
            RefinedRef::FractalTerrain(s) => s,
        }
    }

    /// The shape's name in scene files (a PLY mesh is a `trianglemesh`).
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            RefinedRef::TriangleMesh(_) => "trianglemesh",
            RefinedRef::Heightfield(_) => "heightfield",
            RefinedRef::Nurbs(_) => "nurbs",
            RefinedRef::LoopSubdiv(_) => "loopsubdiv",
            RefinedRef::CatmullClark(_) => "catmullclark",
            RefinedRef::Menger(_) => "menger",
            RefinedRef::FractalTerrain(_) => "fractalterrain",
        }
    }
}

/// How the scene traces a shape ([`ShapeKind::traced_as`]).
#[derive(Clone, Copy, Debug)]
pub enum TracedAs<'a> {
    /// By the shape's own [`Shape::intersect`]: a quadric, a point cloud, a
    /// CSG shape, a height field walked cell by cell.
    Itself,
    /// Through a BVH over the triangle mesh it refines into.
    Mesh(&'a dyn Refines),
    /// Through a BVH over the shapes it places (an instance).
    Shapes(&'a Instance),
}

impl<'a> ShapeKind<'a> {
    /// The shape's name in scene files (a PLY mesh is a `trianglemesh`).
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            ShapeKind::Quadric(q) => q.name(),
            ShapeKind::Refined(r) => r.name(),
            ShapeKind::Surfels(_) => "surfels",
            ShapeKind::Csg(_) => "csg",
            ShapeKind::Instance(_) => "objectinstance",
        }
    }

    /// How the scene traces the shape: the one capability that tells a
    /// shape intersected directly from one that refines.
    #[must_use]
    pub fn traced_as(self) -> TracedAs<'a> {
        match self {
            ShapeKind::Quadric(_) | ShapeKind::Surfels(_) | ShapeKind::Csg(_) => TracedAs::Itself,
            ShapeKind::Refined(RefinedRef::Heightfield(h))
                if h.intersector() == HeightfieldIntersector::Cells =>
            {
                TracedAs::Itself
            }
            ShapeKind::Refined(r) => TracedAs::Mesh(r.refines()),
            ShapeKind::Instance(i) => TracedAs::Shapes(i),
        }
    }

    /// How many primitive numbers the shape takes (the `prim` column of the
    /// trace contract): one for a quadric, one per surfel, the file's
    /// triangles for a mesh (refining it), both operands' for a CSG shape,
    /// its children's for an instance (refining them). Errors: a
    /// refinement that fails.
    pub fn prims(self) -> Result<u32, ShapeError> {
        Ok(match self {
            ShapeKind::Quadric(_) => 1,
            ShapeKind::Refined(r) => {
                let d = r.refines().refine()?;
                d.file_index.iter().max().map_or(0, |m| m + 1)
            }
            ShapeKind::Surfels(s) => s.data().len() as u32,
            ShapeKind::Csg(c) => c.prims(),
            ShapeKind::Instance(i) => {
                let c = i.children()?;
                match (c.first_prim.last(), c.shapes.last()) {
                    (Some(&f), Some(last)) => f + last.kind().prims()?,
                    _ => 0,
                }
            }
        })
    }
}

/// A shape that refines into a triangle mesh: what every consumer of
/// meshes (the scene's BVH, Embree's triangles, the exact triangle
/// answers) needs of it, reached through [`RefinedRef::refines`].
pub trait Refines: Send + Sync + fmt::Debug {
    /// The triangle mesh this shape is traced as, in world space: made on
    /// the first call and shared after it. Errors: a refinement that fails.
    fn refine(&self) -> Result<Arc<MeshData>, ShapeError>;

    /// The refinement if it has been made (by any caller, on any thread),
    /// without making it: `None` for a shape no one has refined yet.
    fn refined_yet(&self) -> Option<Result<Arc<MeshData>, ShapeError>>;

    /// A hit on the mesh moved onto the shape's true surface where the
    /// shape does that (a NURBS surface with the `"surface"` intersector,
    /// by every method but `certified`, which answers the mesh exactly as
    /// the reference does); by default the hit itself.
    fn on_surface(&self, _ray: &Ray, hit: Hit, _method: Method) -> Hit {
        hit
    }

    /// Whether [`Refines::on_surface`] may change a hit's `t`: then only
    /// the full hit knows it, and the hit's shading geometry is the true
    /// surface's own.
    fn moves_hits(&self) -> bool {
        false
    }

    /// The shading geometry at `dg`, a hit on the mesh: the mesh's
    /// interpolated normals where it has them, the hit's own geometry where
    /// the refinement failed or the hit was moved onto the true surface
    /// (whose normal it keeps).
    fn mesh_shading(
        &self,
        object_to_world: &Transform,
        dg: &DifferentialGeometry,
    ) -> DifferentialGeometry {
        match self.refine() {
            Ok(d) if !self.moves_hits() => mesh::triangle::shading_at(&d, object_to_world, dg),
            _ => *dg,
        }
    }

    /// The refinement done exactly, in the numbering of `data` (the mesh
    /// [`Refines::refine`] gave): a subdivision surface's exactly
    /// subdivided control points. The certified method searches it, and
    /// the exact layer judges by it; `None` (the default) where the `f32`
    /// mesh is the shape's definition.
    #[cfg(feature = "reference")]
    fn exact_mesh(&self, _data: &Arc<MeshData>) -> Option<Arc<ExactMesh>> {
        None
    }
}

/// The exact mesh that `method` searches in place of `data`, the mesh `r`
/// refined into: for the certified method, the refinement's exact twin
/// ([`Refines::exact_mesh`]) where it has one; `None` otherwise (the `f32`
/// mesh is searched). Where a refined shape's certified decision is made.
#[cfg(feature = "reference")]
pub(crate) fn searched_exactly<R: Refines + ?Sized>(
    r: &R,
    data: &Arc<MeshData>,
    method: Method,
) -> Option<Arc<ExactMesh>> {
    if method == Method::Certified {
        r.exact_mesh(data)
    } else {
        None
    }
}

/// A shape traced only as its mesh: its [`Shape`] implementation is the
/// one below, shared by all of them (every triangle of the mesh tested, as
/// a shape outside a scene is; the scene traces the mesh through a BVH).
/// It gives what differs from one such shape to the next.
pub trait MeshShape: Refines {
    /// The shared state: transforms, orientation, id.
    fn common(&self) -> &ShapeCommon;

    /// What the shape is.
    fn kind(&self) -> ShapeKind<'_>;

    /// A box around the shape in object space (holding its refinement).
    fn object_bound(&self) -> Bounds3;

    /// A box around the shape in world space: by default the transformed
    /// object box.
    fn world_bound(&self) -> Bounds3 {
        MeshShape::common(self)
            .object_to_world
            .bounds(&MeshShape::object_bound(self))
    }
}

impl<T: MeshShape> Shape for T {
    fn common(&self) -> &ShapeCommon {
        MeshShape::common(self)
    }

    fn kind(&self) -> ShapeKind<'_> {
        MeshShape::kind(self)
    }

    fn object_bound(&self) -> Bounds3 {
        MeshShape::object_bound(self)
    }

    fn world_bound(&self) -> Bounds3 {
        MeshShape::world_bound(self)
    }

    /// The mesh's nearest hit (on the exact mesh for `certified` where the
    /// shape has one), moved onto the true surface where the shape does
    /// that.
    fn intersect(&self, ray: &Ray, method: Method) -> Option<Hit> {
        let data = self.refine().ok()?;
        #[cfg(feature = "reference")]
        if let Some(e) = searched_exactly(self, &data, method) {
            return refined::subdiv::certified::intersect(&e, ray);
        }
        let hit = mesh::intersect_all(&data, ray, method)?;
        Some(self.on_surface(ray, hit, method))
    }

    fn intersect_p(&self, ray: &Ray, method: Method) -> bool {
        let Ok(data) = self.refine() else {
            return false;
        };
        #[cfg(feature = "reference")]
        if let Some(e) = searched_exactly(self, &data, method) {
            return refined::subdiv::certified::intersect_p(&e, ray);
        }
        mesh::any_hit(&data, ray, method)
    }

    /// The mesh's world-space area (refining it, if no ray has yet).
    fn area(&self) -> f32 {
        self.refine().map_or(0.0, |d| d.area())
    }

    /// [`Refines::mesh_shading`].
    fn shading_geometry(
        &self,
        object_to_world: &Transform,
        dg: &DifferentialGeometry,
    ) -> DifferentialGeometry {
        self.mesh_shading(object_to_world, dg)
    }
}

impl dyn Shape + '_ {
    /// The triangle mesh the shape is traced as ([`Refines::refine`]);
    /// [`ShapeError::NotRefinable`] for a shape that is not a mesh and does
    /// not refine into one.
    pub fn refine(&self) -> Result<Arc<MeshData>, ShapeError> {
        match self.kind() {
            ShapeKind::Refined(r) => r.refines().refine(),
            k @ (ShapeKind::Quadric(_)
            | ShapeKind::Surfels(_)
            | ShapeKind::Csg(_)
            | ShapeKind::Instance(_)) => Err(ShapeError::NotRefinable(k.name())),
        }
    }
}

/// The interface every shape implements (the lecture's `Shape`).
///
/// Intersection is in two steps, as in pbrt-v4: a basic step that finds `t`
/// (and that [`Shape::intersect_p`] stops at), and a second step, paid only by
/// [`Shape::intersect`], that builds the differential geometry.
///
/// A shape that refines ([`ShapeKind::traced_as`]) turns into a triangle
/// mesh ([`MeshData`]) once, on the first call of [`Refines::refine`], or
/// into other shapes ([`Instance::children`]), and keeps it; a scene wraps
/// it in an [`scene::LazyAggregate`](crate::scene::LazyAggregate), which
/// refines it and builds its BVH (over the mesh's triangles, or over the
/// shapes, each that refines wrapped in turn) the first time a ray reaches
/// its box.
pub trait Shape: Send + Sync + fmt::Debug {
    /// The shared state: transforms, orientation, id.
    fn common(&self) -> &ShapeCommon;

    /// What the shape is (see [`ShapeKind`]).
    fn kind(&self) -> ShapeKind<'_>;

    /// The shape's name in scene files ("sphere", "cone", ...).
    fn name(&self) -> &'static str {
        self.kind().name()
    }

    /// How a scene traces the shape: by default what its kind says
    /// ([`ShapeKind::traced_as`]); a shape that already holds its own tree
    /// over what it refines into (a [`scene::LazyAggregate`](crate::scene::LazyAggregate))
    /// is traced as itself.
    fn traced_as(&self) -> TracedAs<'_> {
        self.kind().traced_as()
    }

    /// A box around the shape in object space.
    fn object_bound(&self) -> Bounds3;

    /// A box around the shape in world space: by default the transformed
    /// object box (which may be loose under rotation).
    fn world_bound(&self) -> Bounds3 {
        self.common().object_to_world.bounds(&self.object_bound())
    }

    /// The nearest hit with `0 < t <= ray.tmax`, in world space, by `method`.
    fn intersect(&self, ray: &Ray, method: Method) -> Option<Hit>;

    /// Whether there is any hit with `0 < t <= ray.tmax`; never builds
    /// differential geometry.
    fn intersect_p(&self, ray: &Ray, method: Method) -> bool;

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
    /// How many triangle tests of the watertight method on this thread
    /// escalated.
    static WATERTIGHT_ESCALATIONS: std::cell::Cell<u64> = const { std::cell::Cell::new(0) };
}

/// How many triangle tests of the watertight method (the default of every
/// mesh) on this thread have escalated so far: a ray its edge functions
/// put inside whose `t` is within its error bound of 0, a triangle whose
/// sheared frame overflowed `f32` or whose edge functions are all 0. Each
/// is answered by a test that can decide instead of becoming a miss.
#[must_use]
pub fn watertight_escalations() -> u64 {
    WATERTIGHT_ESCALATIONS.with(std::cell::Cell::get)
}

/// Counts one escalation of the watertight triangle test.
pub(crate) fn note_watertight_escalation() {
    WATERTIGHT_ESCALATIONS.with(|c| c.set(c.get() + 1));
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
