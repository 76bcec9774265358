//! Lazy refinement: a shape that does not intersect itself (a mesh, a height
//! field) is refined into its triangle mesh, and the triangles put in a BVH,
//! the first time a ray reaches its box; an instance is refined into its
//! shapes, and they are put in a BVH of their own. Shapes no ray reaches are never
//! refined. A refinement that fails is kept, and reported by
//! [`LazyAggregate::error`]; the shape is then traced as empty.

use std::sync::{Arc, OnceLock};

use arrayvec::ArrayVec;
use glam::Vec3;

use crate::accel::spatial::Splits;
use crate::accel::{BuildItem, Bvh, WideBvh, WideBvh8};
use crate::geometry::bounds::gamma;
use crate::geometry::{Bounds3, Ray, Transform};
use crate::interaction::{DifferentialGeometry, Hit, NearestHit};
use crate::method::Method;
use crate::shapes::mesh::triangle::{unit_scaled_search, Nearest, RayTest};
use crate::shapes::mesh::triangle_pack::TrianglePack;
use crate::shapes::{Instance, MeshData, Shape, ShapeCommon, ShapeError, ShapeKind, TracedAs};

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
    // `None` when the refinement failed
    accel: OnceLock<Option<MeshAccel>>,
    shapes: OnceLock<Result<ShapesAccel, ShapeError>>,
    // how its mesh's tree (and those of an instance's children) is built
    splits: Splits,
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
    fn new(instance: &Instance, splits: Splits) -> Result<ShapesAccel, ShapeError> {
        let c = instance.children()?;
        let shapes: Vec<Arc<dyn Shape>> = c
            .shapes
            .iter()
            .map(|s| match s.traced_as() {
                TracedAs::Itself => s.clone(),
                TracedAs::Mesh(_) | TracedAs::Shapes(_) => {
                    Arc::new(LazyAggregate::with_splits(s.clone(), splits)) as Arc<dyn Shape>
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
/// order four to a pack (structure of arrays), so that a leaf's triangles are
/// tested from contiguous memory without going through the indices or a
/// shape object, and the watertight test rejects four at a time: what a
/// mesh's [`LazyAggregate`] builds when the first ray reaches it.
#[derive(Debug)]
pub struct MeshAccel {
    data: Arc<MeshData>,
    /// The tree, each leaf numbered by its first pack.
    bvh: WideBvh8,
    packs: Vec<TrianglePack>,
}

impl MeshAccel {
    /// The 8-wide tree over `data`'s triangles ([`WideBvh8::build`]) and
    /// the triangles gathered in its leaf order, a leaf of `n` in `⌈n/4⌉`
    /// packs of its own (on the worker threads with the feature
    /// `parallel`), both on huge pages where the system offers them.
    #[must_use]
    pub fn new(data: Arc<MeshData>) -> MeshAccel {
        MeshAccel::with_splits(data, Splits::Object)
    }

    /// [`MeshAccel::new`] with the tree built by `splits`: with spatial
    /// splits ([`crate::accel::spatial`]) a triangle may be in several leaves.
    #[must_use]
    pub fn with_splits(data: Arc<MeshData>, splits: Splits) -> MeshAccel {
        let bin = match splits {
            Splits::Object => Bvh::build(&BuildItem::triangles(&data)),
            Splits::Spatial => {
                let tris: Vec<[Vec3; 3]> = (0..data.tris.len()).map(|k| data.vertices(k)).collect();
                crate::accel::spatial::build(&tris, crate::accel::LEAF_SIZE)
            }
        };
        let mut bvh = WideBvh8::collapse(bin);
        // each leaf's count at its first position, then, in one pass in
        // position order, its first pack there; and each pack's first
        // position and number of triangles
        let mut at_first = vec![0u32; bvh.leaf_order().len()];
        for (first, count) in bvh.leaves() {
            at_first[first] = count as u32;
        }
        let mut runs: Vec<(u32, u32)> = Vec::with_capacity(at_first.len() / 3 + 1);
        for (first, slot) in at_first.iter_mut().enumerate() {
            let count = *slot as usize;
            if count == 0 {
                continue;
            }
            *slot = runs.len() as u32;
            for at in (first..first + count).step_by(4) {
                runs.push((at as u32, (first + count - at).min(4) as u32));
            }
        }
        bvh.renumber_leaves(|first| at_first[first]);
        let order = bvh.leaf_order();
        let packs = crate::accel::pages::collect_on_huge_pages(runs.len(), |j| {
            let (at, n) = (runs[j].0 as usize, runs[j].1 as usize);
            let tris: ArrayVec<([Vec3; 3], u32), 4> = order[at..at + n]
                .iter()
                .map(|&k| (data.vertices(k as usize), k))
                .collect();
            TrianglePack::new(&tris)
        });
        MeshAccel { data, bvh, packs }
    }

    /// The packs the leaves hold (a leaf of `n` triangles takes `⌈n/4⌉`).
    #[must_use]
    pub fn pack_count(&self) -> usize {
        self.packs.len()
    }

    /// The triangle references in the leaves: the triangle count, or more
    /// with spatial splits (a triangle in several leaves).
    #[must_use]
    pub fn references(&self) -> usize {
        self.bvh.leaf_order().len()
    }

    /// Bytes of the tree ([`WideBvh8::memory_bytes`]) and of the packs (160
    /// bytes each, four triangles or fewer).
    #[must_use]
    pub fn memory_bytes(&self) -> usize {
        self.bvh.memory_bytes() + std::mem::size_of_val(self.packs.as_slice())
    }

    /// The triangles of the leaf `first, count` (as the traversal numbers
    /// it) that `tester`'s rejection step keeps ([`RayTest::keep`]), pack by
    /// pack, as `(pack, lane)`: what the scalar test is left to decide.
    #[inline]
    fn kept<'a>(
        &'a self,
        tester: &'a RayTest,
        first: usize,
        count: usize,
    ) -> impl Iterator<Item = (&'a TrianglePack, usize)> + 'a {
        let packs = self.packs.get(first..first + count.div_ceil(4));
        packs
            .into_iter()
            .flatten()
            .enumerate()
            .flat_map(move |(j, p)| {
                // the lanes that hold one of the leaf's triangles
                let left = count - 4 * j;
                let lanes = if left >= 4 { 0b1111 } else { (1 << left) - 1 };
                let mut keep = tester.keep(p) & lanes;
                std::iter::from_fn(move || {
                    let lane = (keep != 0).then(|| keep.trailing_zeros() as usize)?;
                    keep &= keep - 1;
                    Some((p, lane))
                })
            })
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
                for (p, lane) in self.kept(&tester, first, count) {
                    let v = p.vertices(lane);
                    if let Some((h, ball)) = tester.test_with_ball(ray, v[0], v[1], v[2]) {
                        best.offer_with(&self.data, p.tri(lane), v, h, ball);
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
                let hit_here = self.kept(&tester, first, count).any(|(p, lane)| {
                    let [a, b, c] = p.vertices(lane);
                    tester.test(ray, a, b, c).is_some()
                });
                if hit_here {
                    hit = true;
                    return None;
                }
                Some(tmax)
            },
        );
        hit
    }

    /// Asks for the cache lines of the leaf `first, count`'s packs when it
    /// is pushed: the leaves a ray meets are fetched together, not one
    /// miss after another.
    fn prefetch(&self, first: usize, count: usize) {
        if let Some(run) = self.packs.get(first..first + count.div_ceil(4)) {
            crate::accel::prefetch_bytes(run);
        }
    }
}

impl LazyAggregate {
    /// Wraps a shape not traced as itself
    /// ([`ShapeKind::traced_as`](crate::shapes::ShapeKind::traced_as)).
    #[must_use]
    pub fn new(shape: Arc<dyn Shape>) -> Self {
        Self::with_splits(shape, Splits::Object)
    }

    /// [`LazyAggregate::new`], its mesh's tree (or those of an instance's
    /// children) built with `splits` ([`Splits`]).
    #[must_use]
    pub fn with_splits(shape: Arc<dyn Shape>, splits: Splits) -> Self {
        Self {
            splits,
            world: shape.world_bound(),
            shape,
            accel: OnceLock::new(),
            shapes: OnceLock::new(),
        }
    }

    /// The mesh the shape refines into, refining it now if no ray has yet
    /// (the tree waits for a ray); [`ShapeError::NotRefinable`] for a shape
    /// that does not refine into a mesh.
    pub fn refine(&self) -> Result<Arc<MeshData>, ShapeError> {
        match self.refines_into() {
            TracedAs::Mesh(r) => r.refine(),
            TracedAs::Itself | TracedAs::Shapes(_) => {
                Err(ShapeError::NotRefinable(self.shape.name()))
            }
        }
    }

    /// Whether the shape has been refined yet.
    #[must_use]
    pub fn is_refined(&self) -> bool {
        match self.refines_into() {
            TracedAs::Mesh(r) => r.refined_yet().is_some(),
            TracedAs::Shapes(_) => self.shapes.get().is_some(),
            TracedAs::Itself => false,
        }
    }

    /// What the shape refines into: a mesh (every shape that refines, a
    /// height field walked cell by cell alone included: wrapped, it is
    /// traced through its mesh's tree), other shapes (an instance), or
    /// nothing (a shape intersected directly, wrapped all the same: it is
    /// traced as itself).
    fn refines_into(&self) -> TracedAs<'_> {
        match self.shape.kind() {
            ShapeKind::Refined(r) => TracedAs::Mesh(r.refines()),
            ShapeKind::Instance(i) => TracedAs::Shapes(i),
            ShapeKind::Quadric(_) | ShapeKind::Surfels(_) | ShapeKind::Csg(_) => TracedAs::Itself,
        }
    }

    /// The refinement's error, once a refinement has been tried and failed
    /// (for an instance, its children's refinements are part of its own: it
    /// refines every child that refines, to number their primitives).
    #[must_use]
    pub fn error(&self) -> Option<ShapeError> {
        match self.refines_into() {
            TracedAs::Mesh(r) => r.refined_yet()?.err(),
            TracedAs::Shapes(_) => self.shapes.get()?.as_ref().err().cloned(),
            TracedAs::Itself => None,
        }
    }

    /// The instance's children in their BVH, refined when the first ray
    /// reaches the box; `None` if the ray does not reach it (and no ray has
    /// before) or the refinement failed.
    fn shapes_for(&self, instance: &Instance, ray: &Ray) -> Option<&ShapesAccel> {
        if self.shapes.get().is_none() && !self.reaches(ray) {
            return None;
        }
        self.shapes
            .get_or_init(|| ShapesAccel::new(instance, self.splits))
            .as_ref()
            .ok()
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
            .get_or_init(|| {
                self.refine()
                    .ok()
                    .map(|d| MeshAccel::with_splits(d, self.splits))
            })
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

    /// Through its own tree: a scene does not wrap it again.
    fn traced_as(&self) -> TracedAs<'_> {
        TracedAs::Itself
    }

    fn object_bound(&self) -> Bounds3 {
        self.shape.object_bound()
    }

    fn world_bound(&self) -> Bounds3 {
        self.world
    }

    /// The nearest triangle's hit (the smaller file index on ties): only the basic
    /// test during traversal, the differential geometry once, for the winner.
    fn intersect(&self, ray: &Ray, method: Method) -> Option<Hit> {
        let r = match self.refines_into() {
            TracedAs::Itself => return self.shape.intersect(ray, method),
            TracedAs::Shapes(i) => return self.shapes_for(i, ray)?.intersect(ray, method),
            TracedAs::Mesh(r) => r,
        };
        let m = self.accel_for(ray)?;
        #[cfg(feature = "reference")]
        if let Some(e) = crate::shapes::searched_exactly(r, &m.data, method) {
            return crate::shapes::refined::subdiv::certified::intersect(&e, ray);
        }
        unit_scaled_search(ray, method, |ray| m.nearest(ray, method)?.hit(&m.data))
            .map(|h| r.on_surface(ray, h, method))
    }

    /// A mesh's nearest hit without its differential geometry (the full
    /// hit's basic part for an instance, a shape that moves its hits, or
    /// one searched on its exact mesh).
    fn intersect_basic(&self, ray: &Ray, method: Method) -> Option<NearestHit> {
        let r = match self.refines_into() {
            TracedAs::Itself => return self.shape.intersect_basic(ray, method),
            TracedAs::Shapes(_) => return self.intersect(ray, method).map(|h| NearestHit::of(&h)),
            TracedAs::Mesh(r) => r,
        };
        let m = self.accel_for(ray)?;
        #[cfg(feature = "reference")]
        let exactly = crate::shapes::searched_exactly(r, &m.data, method).is_some();
        #[cfg(not(feature = "reference"))]
        let exactly = false;
        if r.moves_hits() || exactly {
            return self.intersect(ray, method).map(|h| NearestHit::of(&h));
        }
        unit_scaled_search(ray, method, |ray| m.nearest(ray, method)?.basic(&m.data))
    }

    fn intersect_p(&self, ray: &Ray, method: Method) -> bool {
        #[cfg_attr(not(feature = "reference"), allow(unused_variables))]
        let r = match self.refines_into() {
            TracedAs::Itself => return self.shape.intersect_p(ray, method),
            TracedAs::Shapes(i) => {
                return self
                    .shapes_for(i, ray)
                    .is_some_and(|a| a.intersect_p(ray, method))
            }
            TracedAs::Mesh(r) => r,
        };
        let Some(m) = self.accel_for(ray) else {
            return false;
        };
        if m.data.shadow_alpha_zero {
            return false;
        }
        #[cfg(feature = "reference")]
        if let Some(e) = crate::shapes::searched_exactly(r, &m.data, method) {
            return crate::shapes::refined::subdiv::certified::intersect_p(&e, ray);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numeric::Rng;
    use crate::shapes::MeshInput;

    /// A jittered grid of `n × n` quads (fans of triangles around every
    /// vertex) and nine triangles of one box, whose centroids no split can
    /// tell apart: a leaf of more than four, in more than one pack.
    fn grid_and_one_box(n: usize, rng: &mut Rng, needles: usize) -> MeshData {
        let mut p = Vec::new();
        for i in 0..=n {
            for j in 0..=n {
                let z = (rng.unit() as f32 - 0.5) * 0.3;
                p.push(Vec3::new(i as f32, j as f32, z));
            }
        }
        let at = |i: usize, j: usize| (i * (n + 1) + j) as i64;
        let mut indices = Vec::new();
        for i in 0..n {
            for j in 0..n {
                indices.extend([at(i, j), at(i + 1, j), at(i + 1, j + 1)]);
                indices.extend([at(i, j), at(i + 1, j + 1), at(i, j + 1)]);
            }
        }
        // nine triangles of one box, [0, 2]² × [2, 2.2]: one centroid
        for k in 0..9 {
            let c = p.len() as i64;
            let s = 0.2 * k as f32;
            p.extend([
                Vec3::new(0.0, 0.1 + s, 2.0),
                Vec3::new(2.0, 0.0, 2.1),
                Vec3::new(1.9 - s, 2.0, 2.2),
            ]);
            indices.extend([c, c + 1, c + 2]);
        }
        // long thin triangles across the grid's box, each overlapping many
        // others' boxes (what spatial splits are for)
        let mid = glam::DVec3::new(n as f64 / 2.0, n as f64 / 2.0, 1.0);
        for _ in 0..needles {
            let c = mid + rng.direction() * (0.25 * n as f64 * rng.unit());
            let u = rng.direction();
            let w = u.cross(rng.direction()).normalize_or_zero();
            let first = p.len() as i64;
            let half = 0.6 * n as f64;
            p.extend([c - u * half, c + u * half, c + w * 0.003].map(|v| v.as_vec3()));
            indices.extend([first, first + 1, first + 2]);
        }
        let input = MeshInput {
            indices,
            p,
            ..MeshInput::default()
        };
        MeshData::new(
            "trianglemesh",
            input,
            Transform::IDENTITY,
            false,
            crate::shape::ShapeId(1),
        )
        .map(|(d, _)| d)
        .expect("a valid mesh")
    }

    /// Checks `accel` against `data`'s triangles tested one by one with the
    /// same test and the same choice among equal `t`: the nearest hit's
    /// `t`, triangle, barycentrics and normal bit for bit, and whether any
    /// is hit, by every triangle method, on rays at random triangles'
    /// vertices, edges and insides (where the watertight test's rejection
    /// step sees edge functions near 0), from near and from far away.
    fn answers_as_one_by_one(
        data: &Arc<MeshData>,
        accel: &MeshAccel,
        methods: &[Method],
        cases: usize,
        rng: &mut Rng,
    ) {
        let brute = |ray: &Ray, m: Method| {
            let mut best = Nearest::new(ray, m);
            let tester = RayTest::new(ray, m);
            for k in 0..data.tris.len() {
                let [a, b, c] = data.vertices(k);
                if let Some((h, ball)) = tester.test_with_ball(ray, a, b, c) {
                    best.offer_with(data, k as u32, [a, b, c], h, ball);
                }
            }
            best
        };
        let key = |n: &Nearest| {
            n.basic(data).map(|h| {
                (
                    h.t.to_bits(),
                    h.prim,
                    h.barycentric.map(|b| b.map(f32::to_bits)),
                    h.ng.to_array().map(f32::to_bits),
                )
            })
        };
        let (mut hits, mut rays) = (0, 0);
        for case in 0..cases {
            let k = (rng.unit() * data.tris.len() as f64) as usize % data.tris.len();
            let [a, b, c] = data.vertices(k);
            let target = match case % 3 {
                0 => a,
                1 => a + (b - a) * rng.unit() as f32,
                _ => (a + b + c) / 3.0,
            };
            let dist = if case % 5 == 0 { 1e5 } else { 8.0 };
            let o = target + (rng.direction() * dist).as_vec3();
            let ray = Ray::new(o, target - o).unit_scaled().0;
            rays += 1;
            for &m in methods {
                let ours = accel.nearest(&ray, m).unwrap_or_default();
                let all = brute(&ray, m);
                assert_eq!(key(&ours), key(&all), "case {case} method {m} ray {ray:?}");
                assert_eq!(
                    accel.occluded(&ray, m),
                    all.t().is_some(),
                    "occluded, case {case} method {m}"
                );
                hits += usize::from(all.t().is_some());
            }
        }
        assert!(hits > rays, "{hits} hits of {rays} rays");
    }

    /// The packed leaves answer as the triangles one by one
    /// ([`answers_as_one_by_one`]), on the grid and the nine of one box,
    /// whose leaf takes more than one pack.
    #[test]
    fn packed_leaves_answer_as_the_triangles_one_by_one() {
        let mut rng = Rng::new(5);
        let data = Arc::new(grid_and_one_box(12, &mut rng, 0));
        let accel = MeshAccel::new(data.clone());
        let widest = accel.bvh.leaves().map(|l| l.1).max();
        assert!(widest > Some(4), "no leaf of several packs: {widest:?}");
        answers_as_one_by_one(&data, &accel, &Method::TRIANGLE, 3_000, &mut rng);
    }

    /// With spatial splits, which put triangles in several leaves (checked:
    /// more references than triangles), the watertight and certified tests
    /// still answer as the triangles one by one, on the grid and on a small
    /// sphere run through by long thin needles. (The other methods are not
    /// held to it: where a method's own `t` error exceeds a box's margin, a
    /// part's smaller box can be entered after a hit that error put
    /// earlier; see [`crate::accel::spatial`].)
    #[test]
    fn spatial_splits_answer_as_the_triangles_one_by_one() {
        let mut rng = Rng::new(8);
        for (data, cases) in [
            (Arc::new(grid_and_one_box(12, &mut rng, 0)), 3_000),
            (Arc::new(grid_and_one_box(6, &mut rng, 32)), 1_000),
        ] {
            let accel = MeshAccel::with_splits(data.clone(), Splits::Spatial);
            let refs = accel.bvh.leaf_order().len();
            assert!(
                refs > data.tris.len(),
                "{refs} references, {} triangles",
                data.tris.len()
            );
            answers_as_one_by_one(
                &data,
                &accel,
                &[Method::Watertight, Method::Certified],
                cases,
                &mut rng,
            );
        }
    }
}
