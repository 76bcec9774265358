//! Lazy refinement: a shape that cannot intersect itself (a mesh) is refined,
//! and its pieces put in a BVH, the first time a ray reaches its box. Shapes
//! no ray reaches are never refined.

use std::sync::{Arc, OnceLock};

use super::{BuildItem, Bvh};
use crate::geometry::{Bounds3, Ray};
use crate::interaction::Hit;
use crate::method::Method;
use crate::shape::{Shape, ShapeCommon};

/// A refinable shape and, once a ray has reached it, its pieces in a BVH.
#[derive(Debug)]
pub struct LazyAggregate {
    shape: Arc<dyn Shape>,
    refined: OnceLock<(Vec<Arc<dyn Shape>>, Bvh)>,
}

impl LazyAggregate {
    /// Wraps a shape whose `can_intersect()` is false.
    #[must_use]
    pub fn new(shape: Arc<dyn Shape>) -> Self {
        Self {
            shape,
            refined: OnceLock::new(),
        }
    }

    /// Whether the shape has been refined yet.
    #[must_use]
    pub fn is_refined(&self) -> bool {
        self.refined.get().is_some()
    }

    /// The pieces and their BVH, refining on first use. A shape that fails
    /// to refine has no pieces.
    fn pieces(&self) -> &(Vec<Arc<dyn Shape>>, Bvh) {
        self.refined.get_or_init(|| {
            let mut out = Vec::new();
            let mut stack = self.shape.refine().unwrap_or_default();
            while let Some(s) = stack.pop() {
                if s.can_intersect() {
                    out.push(s);
                } else {
                    stack.extend(s.refine().unwrap_or_default());
                }
            }
            out.reverse();
            let items: Vec<BuildItem> = out
                .iter()
                .map(|s| BuildItem {
                    bounds: s.world_bound(),
                    condition: s.common().object_to_world.condition(),
                })
                .collect();
            let bvh = Bvh::build(&items);
            (out, bvh)
        })
    }
}

impl Shape for LazyAggregate {
    fn common(&self) -> &ShapeCommon {
        self.shape.common()
    }

    fn name(&self) -> &'static str {
        self.shape.name()
    }

    fn object_bound(&self) -> Bounds3 {
        self.shape.object_bound()
    }

    fn world_bound(&self) -> Bounds3 {
        self.shape.world_bound()
    }

    /// The nearest piece's hit; of equal `t`, the smaller primitive index.
    fn intersect(&self, ray: &Ray, method: Method) -> Option<Hit> {
        let (pieces, bvh) = self.pieces();
        let mut best: Option<Hit> = None;
        bvh.traverse(ray, |i, tmax| {
            if let Some(h) = pieces[i].intersect(ray, method) {
                let better = best
                    .as_ref()
                    .is_none_or(|b| h.t < b.t || (h.t == b.t && h.dg.prim < b.dg.prim));
                if better {
                    best = Some(h);
                }
            }
            Some(best.as_ref().map_or(tmax, |b| b.t))
        });
        best
    }

    fn intersect_p(&self, ray: &Ray, method: Method) -> bool {
        let (pieces, bvh) = self.pieces();
        let mut hit = false;
        bvh.traverse(ray, |i, tmax| {
            if pieces[i].intersect_p(ray, method) {
                hit = true;
                return None;
            }
            Some(tmax)
        });
        hit
    }

    fn area(&self) -> f32 {
        self.shape.area()
    }

    fn params(&self) -> Option<crate::shape::ShapeParams> {
        self.shape.params()
    }

    fn mesh(&self) -> Option<&Arc<crate::shapes::MeshData>> {
        self.shape.mesh()
    }

    fn surface_geometry(&self, p: glam::Vec3) -> Option<crate::interaction::DifferentialGeometry> {
        self.shape.surface_geometry(p)
    }
}
