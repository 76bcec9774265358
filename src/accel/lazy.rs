//! Lazy refinement: a shape that does not intersect itself (a mesh, a height
//! field) is refined into its triangle mesh, and the triangles put in a BVH,
//! the first time a ray reaches its box; an instance is refined into its
//! shapes, and they are put in a BVH of their own. Shapes no ray reaches are never
//! refined. A refinement that fails is kept, and reported by
//! [`LazyAggregate::error`]; the shape is then traced as empty.

use std::sync::{Arc, OnceLock};

use glam::Vec3;

use super::{BuildItem, WideBvh, WideBvh8};
use crate::geometry::bounds::gamma;
use crate::geometry::{Bounds3, Ray, Transform};
use crate::interaction::{DifferentialGeometry, Hit, NearestHit};
use crate::method::Method;
use crate::shapes::triangle::{unit_scaled_search, Nearest, RayTest};
use crate::shapes::{MeshData, Shape, ShapeCommon, ShapeError, ShapeKind};

/// A refinable shape and, once a ray has reached it, its mesh in a BVH, or
/// the shapes it refines into (an instance) in a BVH of their own, each
/// that refines wrapped in turn.
#[derive(Debug)]
pub struct LazyAggregate {
    shape: Arc<dyn Shape>,
    // the shape's world box, computed once (a mesh's is a pass over its
    // vertices, and every ray that a scene's leaf hands to a shape not yet
    // refined asks for it)
    world: Bounds3,
    mesh: OnceLock<Result<Arc<MeshData>, ShapeError>>,
    // `None` when the refinement failed
    accel: OnceLock<Option<MeshAccel>>,
    shapes: OnceLock<Result<ShapesAccel, ShapeError>>,
}

/// An instance's children in a BVH, those that refine wrapped in a
/// [`LazyAggregate`] of their own, with the number each one's primitives
/// start at.
#[derive(Debug)]
struct ShapesAccel {
    shapes: Vec<Arc<dyn Shape>>,
    first_prim: Vec<u32>,
    bvh: WideBvh,
}

impl ShapesAccel {
    fn new(shape: &dyn Shape) -> Result<ShapesAccel, ShapeError> {
        let c = shape.refine_shapes()?;
        let shapes: Vec<Arc<dyn Shape>> = c
            .shapes
            .iter()
            .map(|s| {
                if s.can_intersect() {
                    s.clone()
                } else {
                    Arc::new(LazyAggregate::new(s.clone())) as Arc<dyn Shape>
                }
            })
            .collect();
        let items: Vec<BuildItem> = shapes.iter().map(|s| BuildItem::of(s.as_ref())).collect();
        Ok(ShapesAccel {
            bvh: WideBvh::build_shapes(&items),
            first_prim: c.first_prim.clone(),
            shapes,
        })
    }

    /// The nearest child hit, numbered in the instance; of children at the
    /// same `t`, the first.
    fn intersect(&self, ray: &Ray, method: Method) -> Option<Hit> {
        let mut best: Option<(usize, Hit)> = None;
        self.bvh.traverse(ray, |k, tmax| {
            let mut r = *ray;
            r.tmax = tmax;
            if let Some(h) = self.shapes[k].intersect(&r, method) {
                let better = match &best {
                    None => true,
                    Some((j, b)) => h.t < b.t || (h.t == b.t && k < *j),
                };
                if better {
                    best = Some((k, h));
                }
            }
            Some(best.as_ref().map_or(tmax, |(_, b)| b.t))
        });
        best.map(|(k, mut h)| {
            h.dg.prim += self.first_prim[k];
            h
        })
    }

    fn intersect_p(&self, ray: &Ray, method: Method) -> bool {
        let mut hit = false;
        self.bvh.traverse(ray, |k, tmax| {
            if self.shapes[k].intersect_p(ray, method) {
                hit = true;
                return None;
            }
            Some(tmax)
        });
        hit
    }
}

/// A mesh's triangles in a BVH, their vertices gathered in the BVH's leaf
/// order, so that a leaf's triangles are tested from contiguous memory
/// without going through the indices or a shape object: what a mesh's
/// [`LazyAggregate`] builds when the first ray reaches it.
#[derive(Debug)]
pub struct MeshAccel {
    data: Arc<MeshData>,
    bvh: WideBvh8,
    leaf: Vec<LeafTriangle>,
}

/// A triangle as a leaf holds it: its vertices and its number among the
/// mesh's kept triangles side by side (40 bytes), so that the hit's number
/// comes with the vertices tested rather than from a second array.
#[derive(Clone, Copy, Debug)]
struct LeafTriangle {
    v: [Vec3; 3],
    tri: u32,
}

impl MeshAccel {
    /// The 8-wide tree over `data`'s triangles ([`WideBvh8::build`]) and
    /// the triangles gathered in its leaf order (on the worker threads with
    /// the feature `parallel`), both on huge pages where the system offers
    /// them.
    #[must_use]
    pub fn new(data: Arc<MeshData>) -> MeshAccel {
        let bvh = WideBvh8::build(&BuildItem::triangles(&data));
        let order = bvh.leaf_order();
        let leaf = super::pages::collect_on_huge_pages(order.len(), |pos| {
            let k = order[pos];
            LeafTriangle {
                v: data.vertices(k as usize),
                tri: k,
            }
        });
        MeshAccel { data, bvh, leaf }
    }

    /// Bytes of the tree ([`WideBvh8::memory_bytes`]) and of the gathered
    /// triangles (40 a triangle).
    #[must_use]
    pub fn memory_bytes(&self) -> usize {
        self.bvh.memory_bytes() + std::mem::size_of_val(self.leaf.as_slice())
    }

    /// The nearest triangle of the search on `ray` (scaled as
    /// [`unit_scaled_search`] scales it); `None` for an `alpha` 0 mesh.
    fn nearest(&self, ray: &Ray, method: Method) -> Option<Nearest> {
        if self.data.alpha_zero {
            return None;
        }
        let mut best = Nearest::new(ray, method);
        let tester = RayTest::new(ray, method);
        self.bvh.traverse_leaves_prefetching(
            ray,
            |first, count| self.prefetch(first, count),
            |first, count, tmax| {
                for l in &self.leaf[first..first + count] {
                    let [a, b, c] = l.v;
                    if let Some((h, ball)) = tester.test_with_ball(ray, a, b, c) {
                        best.offer_with(&self.data, l.tri, l.v, h, ball);
                    }
                }
                Some(best.cull_t().unwrap_or(tmax))
            },
        );
        Some(best)
    }

    /// Whether any triangle is hit (by `method`, on `ray` as given; no
    /// differential geometry): the search stops at the first.
    fn occluded(&self, ray: &Ray, method: Method) -> bool {
        let (ray, _) = ray.unit_scaled_if(method.scales_the_ray());
        let ray = &ray;
        let mut hit = false;
        let tester = RayTest::new(ray, method);
        self.bvh.traverse_leaves_prefetching(
            ray,
            |first, count| self.prefetch(first, count),
            |first, count, tmax| {
                for l in &self.leaf[first..first + count] {
                    let [a, b, c] = l.v;
                    if tester.test(ray, a, b, c).is_some() {
                        hit = true;
                        return None;
                    }
                }
                Some(tmax)
            },
        );
        hit
    }

    /// Asks for the cache lines of the `count` triangles from position
    /// `first` when their leaf is pushed: the leaves a ray meets are
    /// fetched together, not one miss after another.
    fn prefetch(&self, first: usize, count: usize) {
        if let Some(run) = self.leaf.get(first..first + count) {
            crate::accel::wide::prefetch_bytes(run);
        }
    }
}

impl LazyAggregate {
    /// Wraps a shape whose `can_intersect()` is false.
    #[must_use]
    pub fn new(shape: Arc<dyn Shape>) -> Self {
        Self {
            world: shape.world_bound(),
            shape,
            mesh: OnceLock::new(),
            accel: OnceLock::new(),
            shapes: OnceLock::new(),
        }
    }

    /// Whether the shape has been refined yet.
    #[must_use]
    pub fn is_refined(&self) -> bool {
        self.mesh.get().is_some() || self.shapes.get().is_some()
    }

    /// Whether the shape refines into other shapes (an instance) rather
    /// than into a mesh.
    fn refines_to_shapes(&self) -> bool {
        matches!(self.shape.kind(), ShapeKind::Instance(_))
    }

    /// The refinement's error, once a refinement has been tried and failed
    /// (for an instance, its children's refinements are part of its own: it
    /// refines every child that refines, to number their primitives).
    #[must_use]
    pub fn error(&self) -> Option<ShapeError> {
        if let Some(Err(e)) = self.mesh.get() {
            return Some(e.clone());
        }
        match self.shapes.get()? {
            Err(e) => Some(e.clone()),
            Ok(_) => None,
        }
    }

    /// The instance's children in their BVH, refined when the first ray
    /// reaches the box; `None` if the ray does not reach it (and no ray has
    /// before) or the refinement failed.
    fn shapes_for(&self, ray: &Ray) -> Option<&ShapesAccel> {
        if self.shapes.get().is_none() && !self.reaches(ray) {
            return None;
        }
        self.shapes
            .get_or_init(|| ShapesAccel::new(self.shape.as_ref()))
            .as_ref()
            .ok()
    }

    /// The mesh, refining on first use (once, whichever thread gets here
    /// first; the others wait for it).
    fn mesh(&self) -> Result<&Arc<MeshData>, &ShapeError> {
        self.mesh.get_or_init(|| self.shape.refine()).as_ref()
    }

    /// Whether the ray reaches the shape's world box (grown as the BVH grows
    /// boxes, so never `false` for a ray that would hit): before refining,
    /// so that a ray a scene's leaf hands to every shape in it does not
    /// refine shapes it passes far from.
    fn reaches(&self, ray: &Ray) -> bool {
        let b = self.world.expand(gamma(8) * self.world.magnitude());
        let margin = gamma(8) * 2.0 * ray.o.abs().max_element();
        b.intersect_p(ray, ray.d.recip(), margin).is_some()
    }

    /// The mesh's BVH for `ray`: built when the first ray reaches the box;
    /// `None` if the ray does not reach it (and no ray has before) or the
    /// refinement failed.
    fn accel_for(&self, ray: &Ray) -> Option<&MeshAccel> {
        if self.accel.get().is_none() && !self.reaches(ray) {
            return None;
        }
        self.accel()
    }

    /// The mesh's BVH, built on first use; `None` if the refinement failed.
    fn accel(&self) -> Option<&MeshAccel> {
        self.accel
            .get_or_init(|| self.mesh().ok().map(|d| MeshAccel::new(d.clone())))
            .as_ref()
    }
}

impl Shape for LazyAggregate {
    fn common(&self) -> &ShapeCommon {
        self.shape.common()
    }

    fn kind(&self) -> ShapeKind<'_> {
        self.shape.kind()
    }

    fn object_bound(&self) -> Bounds3 {
        self.shape.object_bound()
    }

    fn world_bound(&self) -> Bounds3 {
        self.world
    }

    fn can_intersect(&self) -> bool {
        true
    }

    /// The mesh (refining now if no ray has yet; the BVH waits for a ray).
    fn refine(&self) -> Result<Arc<MeshData>, ShapeError> {
        if self.refines_to_shapes() {
            return Err(ShapeError::NotRefinable(self.shape.name()));
        }
        self.mesh().cloned().map_err(Clone::clone)
    }

    /// The shapes an instance refines into (the shape's own refinement).
    fn refine_shapes(&self) -> Result<Arc<crate::shapes::Children>, ShapeError> {
        self.shape.refine_shapes()
    }

    /// The nearest triangle's hit (the smaller file index on ties): only the basic
    /// test during traversal, the differential geometry once, for the winner.
    fn intersect(&self, ray: &Ray, method: Method) -> Option<Hit> {
        if self.refines_to_shapes() {
            return self.shapes_for(ray)?.intersect(ray, method);
        }
        let m = self.accel_for(ray)?;
        if let Some(h) =
            crate::shapes::subdiv::certified_exact(self.shape.as_ref(), &m.data, ray, method)
        {
            return h;
        }
        unit_scaled_search(ray, method, |ray| m.nearest(ray, method)?.hit(&m.data))
            .map(|h| self.shape.on_surface(ray, h))
    }

    /// A mesh's nearest hit without its differential geometry (the full
    /// hit's basic part for an instance, or a shape that moves its hits).
    fn intersect_basic(&self, ray: &Ray, method: Method) -> Option<NearestHit> {
        if self.refines_to_shapes()
            || self.shape.moves_hits()
            || (method == Method::Certified
                && matches!(
                    self.shape.kind(),
                    ShapeKind::LoopSubdiv(_) | ShapeKind::CatmullClark(_)
                ))
        {
            return self.intersect(ray, method).map(|h| NearestHit::of(&h));
        }
        let m = self.accel_for(ray)?;
        unit_scaled_search(ray, method, |ray| m.nearest(ray, method)?.basic(&m.data))
    }

    fn moves_hits(&self) -> bool {
        self.shape.moves_hits()
    }

    fn intersect_p(&self, ray: &Ray, method: Method) -> bool {
        if self.refines_to_shapes() {
            return self
                .shapes_for(ray)
                .is_some_and(|a| a.intersect_p(ray, method));
        }
        let Some(m) = self.accel_for(ray) else {
            return false;
        };
        if m.data.shadow_alpha_zero {
            return false;
        }
        if let Some(hit) =
            crate::shapes::subdiv::certified_exact_p(self.shape.as_ref(), &m.data, ray, method)
        {
            return hit;
        }
        m.occluded(ray, method)
    }

    fn area(&self) -> f32 {
        self.shape.area()
    }

    /// The shape's shading geometry (for a mesh, the hit triangle's
    /// interpolated N and S).
    fn shading_geometry(
        &self,
        object_to_world: &Transform,
        dg: &DifferentialGeometry,
    ) -> DifferentialGeometry {
        self.shape.shading_geometry(object_to_world, dg)
    }
}
