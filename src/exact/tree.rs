//! The reference's own box tree over a mesh's triangles: which triangles a
//! ray may meet, so that the exact test runs on those alone (its cost what
//! the ray meets, not the mesh). Written apart from the `f32` path's BVH
//! (`crate::accel`), so that a bug there cannot hide a hit from the
//! reference: boxes of the `f32` vertices (exact), tested in `f64` with a
//! margin on every side far above the `f64` rounding of the slab test and
//! above the distance between a refined mesh's `f32` vertices and its exact
//! ones.

use std::collections::HashMap;
use std::sync::{Arc, RwLock, Weak};

use glam::Vec3;

use crate::geometry::Ray;
use crate::shapes::mesh::reference::segment_may_meet_box;
use crate::shapes::MeshData;

/// Meshes with at most this many triangles are not given a tree: each
/// triangle's own box test is as fast.
const SMALL: usize = 64;

/// Triangles in a leaf.
const LEAF: usize = 8;

/// A node: its box, and either its triangles (`order[start..start + count]`)
/// or, with `count` 0, its two children (`start` and `start + 1`).
#[derive(Clone, Copy, Debug)]
struct Node {
    // the least and greatest of the triangles' f32 coordinates: exact
    lo: Vec3,
    hi: Vec3,
    start: u32,
    count: u32,
}

/// A binary tree of `f64` boxes over a mesh's triangles.
#[derive(Debug)]
pub(crate) struct BoxTree {
    nodes: Vec<Node>,
    order: Vec<u32>,
    // the margin every box is widened by, relative to its coordinates
    rel: f64,
}

fn triangle_box(data: &MeshData, k: usize) -> (Vec3, Vec3) {
    let [a, b, c] = data.vertices(k);
    (a.min(b).min(c), a.max(b).max(c))
}

impl BoxTree {
    /// The tree over `data`'s triangles, its boxes widened by `rel` of their
    /// coordinates' size where tested.
    fn new(data: &MeshData, rel: f64) -> BoxTree {
        let n = data.tris.len();
        let boxes: Vec<(Vec3, Vec3)> = (0..n).map(|k| triangle_box(data, k)).collect();
        let mut order: Vec<u32> = (0..n as u32).collect();
        let mut nodes = vec![Node {
            lo: Vec3::ZERO,
            hi: Vec3::ZERO,
            start: 0,
            count: 0,
        }];
        // (node, first, end) still to fill
        let mut todo = vec![(0usize, 0usize, n)];
        while let Some((at, first, end)) = todo.pop() {
            let (mut lo, mut hi) = (Vec3::INFINITY, Vec3::NEG_INFINITY);
            for &k in &order[first..end] {
                lo = lo.min(boxes[k as usize].0);
                hi = hi.max(boxes[k as usize].1);
            }
            if end - first <= LEAF {
                nodes[at] = Node {
                    lo,
                    hi,
                    start: first as u32,
                    count: (end - first) as u32,
                };
                continue;
            }
            // split at the median centre along the box's longest side
            let size = hi - lo;
            let axis = if size.x >= size.y && size.x >= size.z {
                0
            } else if size.y >= size.z {
                1
            } else {
                2
            };
            let mid = first + (end - first) / 2;
            let centre = |k: &u32| {
                let (a, b) = boxes[*k as usize];
                f64::from(a[axis]) + f64::from(b[axis])
            };
            order[first..end]
                .select_nth_unstable_by(mid - first, |x, y| centre(x).total_cmp(&centre(y)));
            let left = nodes.len();
            let blank = nodes[at];
            nodes.push(blank);
            nodes.push(blank);
            nodes[at] = Node {
                lo,
                hi,
                start: left as u32,
                count: 0,
            };
            todo.push((left, first, mid));
            todo.push((left + 1, mid, end));
        }
        BoxTree { nodes, order, rel }
    }

    /// Every triangle whose widened box the ray's segment `[0, tmax]` may
    /// meet, in no order.
    pub(crate) fn triangles_on(&self, ray: &Ray) -> Vec<usize> {
        let mut out = Vec::new();
        let mut stack = vec![0usize];
        while let Some(i) = stack.pop() {
            let node = self.nodes[i];
            let (lo, hi) = (node.lo.as_dvec3(), node.hi.as_dvec3());
            if !segment_may_meet_box(ray, lo, hi, self.rel) {
                continue;
            }
            let (s, c) = (node.start as usize, node.count as usize);
            if c > 0 {
                out.extend(self.order[s..s + c].iter().map(|&k| k as usize));
            } else {
                stack.push(s);
                stack.push(s + 1);
            }
        }
        out
    }
}

/// The triangles of `data` the ray may meet (all of a small mesh's): by a
/// [`BoxTree`] made on first use and kept while the mesh lives.
pub(crate) fn triangles_on(data: &Arc<MeshData>, rel: f64, ray: &Ray) -> Vec<usize> {
    if data.tris.len() <= SMALL {
        return (0..data.tris.len()).collect();
    }
    tree_for(data, rel).triangles_on(ray)
}

fn tree_for(data: &Arc<MeshData>, rel: f64) -> Arc<BoxTree> {
    type Cache = RwLock<HashMap<(usize, u64), (Weak<MeshData>, Arc<BoxTree>)>>;
    static CACHE: std::sync::OnceLock<Cache> = std::sync::OnceLock::new();
    let cache = CACHE.get_or_init(|| RwLock::new(HashMap::new()));
    // a live `Weak` at the same address is the same mesh
    let key = (Arc::as_ptr(data) as usize, rel.to_bits());
    if let Ok(c) = cache.read() {
        if let Some((w, t)) = c.get(&key) {
            if w.strong_count() > 0 && std::ptr::eq(w.as_ptr(), Arc::as_ptr(data)) {
                return t.clone();
            }
        }
    }
    let t = Arc::new(BoxTree::new(data, rel));
    if let Ok(mut c) = cache.write() {
        if c.len() > 1024 {
            c.retain(|_, (w, _)| w.strong_count() > 0);
        }
        c.insert(key, (Arc::downgrade(data), t.clone()));
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::method::Method;
    use crate::shapes::{MeshInput, Refines, Triangle, TriangleMesh};

    /// On a depth-3 Menger sponge (36,864 triangles), over rays through it:
    /// the tree gives every triangle the watertight test hits (found by
    /// testing all of them), the reference's answer through it is its
    /// answer over every triangle, and it gives under 5% of the mesh a ray.
    #[test]
    fn the_tree_gives_what_the_ray_may_meet() {
        let input: MeshInput = crate::shapes::refined::fractal::Menger::mesh_input(3);
        let mesh = TriangleMesh::new(
            input,
            crate::geometry::Transform::IDENTITY,
            false,
            crate::shape::ShapeId(0),
        )
        .unwrap();
        let data = mesh.refine().unwrap();
        let mut rng = crate::numeric::Rng::new(5);
        let (mut given, mut hits, mut exact_hits) = (0usize, 0usize, 0usize);
        let rays = 100;
        for _ in 0..rays {
            let o = (rng.direction() * 4.0).as_vec3();
            let t = (rng.direction() * 0.8).as_vec3();
            let ray = Ray::new(o, t - o);
            let on: std::collections::HashSet<usize> =
                triangles_on(&data, 1e-9, &ray).into_iter().collect();
            for k in 0..data.tris.len() {
                if Triangle::new(data.clone(), k as u32)
                    .intersect(&ray, Method::Watertight)
                    .is_some()
                {
                    hits += 1;
                    assert!(on.contains(&k), "triangle {k} is hit but not given");
                }
            }
            given += on.len();
            let all = super::super::mesh_reference_among(&data, None, &ray, 0..data.tris.len())
                .unwrap()
                .map(|h| (h.t64, h.hit.dg.prim));
            let by_tree = super::super::mesh_reference(&data, &ray)
                .unwrap()
                .map(|h| (h.t64, h.hit.dg.prim));
            assert_eq!(all, by_tree, "{ray:?}");
            exact_hits += usize::from(all.is_some());
        }
        assert!(hits > rays && exact_hits > rays / 2, "{hits} {exact_hits}");
        let share = given as f64 / (rays * data.tris.len()) as f64;
        println!(
            "{exact_hits} exact hits; the tree gives {:.3}% of the triangles a ray",
            share * 100.0
        );
        assert!(share < 0.05, "{share}");
    }
}
