//! Object instancing (pbrt-v3's `ObjectBegin` / `ObjectEnd` /
//! `ObjectInstance`): a shape that refines into other shapes.
//!
//! The shapes between `ObjectBegin` and `ObjectEnd` are a prototype, each
//! kept as its parameter list and its transform into the object's space (the
//! transform in effect at its `Shape` directive), and built once there to
//! check its parameters and to bound it. An `ObjectInstance` is an
//! [`Instance`]: the prototype placed by the transform in effect at the
//! directive. The first ray that reaches its box refines it into the
//! prototype's shapes in world space, each built from its parameter list
//! under the composed transform (instance to world times object to instance,
//! in `f64`, rounded to `f32` once, as a `Shape` directive's own transform
//! is), so an instanced shape is exactly the shape a scene file would give
//! with the same transforms written out. Every path reaches them through
//! [`Instance::children`]; a shape that refines into a mesh refines on.
//!
//! The instance is one shape: its children carry its id, and their
//! primitives are numbered one after another in prototype order (a quadric
//! is one, a mesh as many as its file's triangles). Materials are the
//! instance's (what is in effect at `ObjectInstance`); an area light inside a
//! prototype is not an emitter (pbrt-v3 does not support it either).

use std::path::PathBuf;
use std::sync::{Arc, OnceLock};

use glam::DMat4;

use crate::geometry::{Bounds3, Ray, Transform};
use crate::interaction::Hit;
use crate::method::Method;
use crate::params::{Loc, ParamSet};
use crate::shapes::{Shape, ShapeCommon, ShapeError, ShapeKind, ShapeSite};

/// One shape of a prototype, as written.
#[derive(Debug)]
pub struct ProtoShape {
    /// Its type ("sphere", "trianglemesh", ...).
    pub ty: String,
    /// Its parameters (behind a lock: a parameter list marks what is read,
    /// which only one thread may do at a time).
    pub params: std::sync::Mutex<ParamSet>,
    /// Object space to the prototype's space: the transform at its directive.
    pub object_to_instance: DMat4,
    /// `ReverseOrientation` at its directive.
    pub reverse_orientation: bool,
    /// Its `Shape` directive.
    pub loc: Loc,
    /// The shape built in the prototype's space (checked and bounded once).
    pub shape: Arc<dyn Shape>,
}

/// The shapes between `ObjectBegin "name"` and `ObjectEnd`.
#[derive(Debug)]
pub struct Prototype {
    /// The object's name.
    pub name: String,
    /// Its shapes, in order.
    pub shapes: Vec<ProtoShape>,
    /// The directory of each file read, for shapes that name files.
    pub dirs: Vec<PathBuf>,
    /// The objects defined before it, by name (a `csg` shape among its
    /// shapes names its operands from these).
    pub objects: std::collections::HashMap<String, Arc<Prototype>>,
}

/// An instance refined: its shapes in world space and, for each, the
/// number its primitives start at.
#[derive(Debug)]
pub struct Children {
    /// The shapes, in prototype order.
    pub shapes: Vec<Arc<dyn Shape>>,
    /// The first primitive number of each shape.
    pub first_prim: Vec<u32>,
}

/// `ObjectInstance "name"`: a prototype placed in the world.
#[derive(Debug)]
pub struct Instance {
    common: ShapeCommon,
    prototype: Arc<Prototype>,
    // instance to world as the parser composed it, in f64
    to_world: DMat4,
    bound: Bounds3,
    children: OnceLock<Result<Arc<Children>, ShapeError>>,
}

impl Instance {
    /// `prototype` placed by `to_world` (the transform at the directive, in
    /// `f64`); `common` is the instance's own (its id, its orientation).
    #[must_use]
    pub fn new(prototype: Arc<Prototype>, to_world: DMat4, common: ShapeCommon) -> Instance {
        let place = common.object_to_world;
        let bound = prototype
            .shapes
            .iter()
            .map(|s| place.bounds(&s.shape.world_bound()))
            .fold(Bounds3::EMPTY, |a, b| a.union(&b));
        // the prototype's boxes under the f32 matrix, grown for the rounding
        // of the composed transforms the children are built with
        let bound = bound.expand(1e-5 * bound.magnitude());
        Instance {
            common,
            prototype,
            to_world,
            bound,
            children: OnceLock::new(),
        }
    }

    /// The prototype.
    #[must_use]
    pub fn prototype(&self) -> &Prototype {
        &self.prototype
    }

    /// The shapes the instance places, in world space, with the number each
    /// one's primitives start at: made on the first call and shared after
    /// it. Errors: a child that cannot be made or refined.
    pub fn children(&self) -> Result<Arc<Children>, ShapeError> {
        self.children.get_or_init(|| self.build()).clone()
    }

    fn build(&self) -> Result<Arc<Children>, ShapeError> {
        let fail = |loc: Loc, reason: String| ShapeError::Refinement {
            shape: "objectinstance",
            reason: format!(
                "object \"{}\", its shape at line {}: {reason}",
                self.prototype.name, loc.line
            ),
        };
        let mut shapes = Vec::new();
        let mut first_prim = Vec::new();
        let mut next = 0u32;
        for p in &self.prototype.shapes {
            let o2w = Transform::from_f64(self.to_world * p.object_to_instance)
                .map_err(|e| fail(p.loc, e.to_string()))?;
            let build = crate::shapes::builder(&p.ty)
                .ok_or_else(|| fail(p.loc, format!("no shape type \"{}\"", p.ty)))?;
            let mut site = ShapeSite {
                name: &p.ty,
                common: ShapeCommon::new(o2w, p.reverse_orientation, self.common.id),
                loc: p.loc,
                dirs: &self.prototype.dirs,
                objects: &self.prototype.objects,
                ignored: Vec::new(),
            };
            let params = p
                .params
                .lock()
                .map_err(|_| fail(p.loc, "its parameters were poisoned".into()))?;
            let shape = build(&params, &mut site).map_err(|e| fail(p.loc, e.msg))?;
            drop(params);
            first_prim.push(next);
            next = next.saturating_add(shape.kind().prims()?);
            shapes.push(shape);
        }
        Ok(Arc::new(Children { shapes, first_prim }))
    }
}

impl Shape for Instance {
    fn common(&self) -> &ShapeCommon {
        &self.common
    }

    fn kind(&self) -> ShapeKind<'_> {
        ShapeKind::Instance(self)
    }

    /// The instance's box in its own space is the world box (an instance has
    /// no object space of its own beyond its children's).
    fn object_bound(&self) -> Bounds3 {
        self.common.world_to_object().bounds(&self.bound)
    }

    fn world_bound(&self) -> Bounds3 {
        self.bound
    }

    /// The nearest child's hit, every child tried (the scene traces an
    /// instance through a BVH over its children), its primitive numbered
    /// in the instance.
    fn intersect(&self, ray: &Ray, method: Method) -> Option<Hit> {
        let c = self.children().ok()?;
        let mut best: Option<Hit> = None;
        for (s, &first) in c.shapes.iter().zip(&c.first_prim) {
            let mut r = *ray;
            if let Some(b) = &best {
                r.tmax = b.t;
            }
            if let Some(mut h) = s.intersect(&r, method) {
                if best.as_ref().is_none_or(|b| h.t < b.t) {
                    h.dg.prim += first;
                    best = Some(h);
                }
            }
        }
        best
    }

    fn intersect_p(&self, ray: &Ray, method: Method) -> bool {
        self.children()
            .is_ok_and(|c| c.shapes.iter().any(|s| s.intersect_p(ray, method)))
    }

    /// The children's areas (refining the instance, if no ray has yet).
    fn area(&self) -> f32 {
        self.children()
            .map_or(0.0, |c| c.shapes.iter().map(|s| s.area()).sum())
    }
}
