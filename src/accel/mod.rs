//! A bounding volume hierarchy whose ray–box test never loses a hit.
//!
//! "Never loses a hit": the shape test transforms the ray into object space in
//! `f32`, so the point it reports for parameter `t` is not exactly the world
//! ray's point `o + t·d`; it can be off by about `κ·γ·(2|o| + |box|)`, where `κ`
//! is the condition number of the shape's transform. Each primitive's box is
//! grown by its share of that (`κ·γ₈·|box|`), each ray adds its share
//! (`κ_max·γ₈·2|o|`) at traversal time, and the slab test itself widens its
//! far distance by `1 + 2γ₃` for its own rounding. The property suite checks
//! the claim against a brute-force loop over all primitives.
//!
//! The binary tree is built here; [`WideBvh`] collapses it into 4-wide
//! nodes, which is what meshes, instances and scenes are traced through.

pub(crate) mod pages;
pub mod spatial;
mod wide;

pub(crate) use wide::prefetch_bytes;
pub use wide::{avx_enabled, simd_setting, wide_lane_tests, WideBvh, WideBvh8, WideBvhN, SIMD_ENV};

use crate::geometry::bounds::gamma;
use crate::geometry::{Bounds3, Ray};

/// One flattened node, 32 bytes: an interior node's first child follows it,
/// the second is at `offset`; a leaf holds `count` items starting at
/// `offset`. `meta` packs the split axis (top 2 bits) and the count.
#[derive(Clone, Copy, Debug)]
struct Node {
    bounds: Bounds3,
    offset: u32,
    meta: u32,
}

const COUNT_MASK: u32 = (1 << 30) - 1;

impl Node {
    /// The node as it is when its subtree starts `by` nodes further on.
    fn moved_by(self, by: usize) -> Node {
        if self.count() > 0 {
            self
        } else {
            Node {
                offset: self.offset + by as u32,
                ..self
            }
        }
    }
    fn count(&self) -> u32 {
        self.meta & COUNT_MASK
    }
    fn axis(&self) -> usize {
        (self.meta >> 30) as usize
    }
}

/// A BVH over items known by index (their boxes are given at build time).
#[derive(Clone, Debug, Default)]
pub struct Bvh {
    nodes: Vec<Node>,
    items: Vec<u32>,
    kappa: f32,
}

/// What a build is given for each item.
#[derive(Clone, Copy, Debug)]
pub struct BuildItem {
    /// The item's world-space box.
    pub bounds: Bounds3,
    /// The condition number of the transform its intersection goes through
    /// (1 for an item tested in world space).
    pub condition: f32,
}

pub(crate) const LEAF_SIZE: usize = 4;
const BUCKETS: usize = 12;
const MAX_DEPTH: usize = 60;

impl Bvh {
    /// Builds with the surface area heuristic over 12 buckets per split, on
    /// the axis where the item centroids spread most, each side's item count
    /// rounded up to whole leaves of four (a mesh tests a leaf's triangles
    /// four at a time, so a side of five costs what one of eight does). With the `parallel`
    /// feature, the two halves of a split of more than [`PARALLEL_ITEMS`]
    /// items are built on two threads (rayon); the tree is the same either
    /// way.
    #[must_use]
    pub fn build(items: &[BuildItem]) -> Bvh {
        Bvh::build_with_leaves(items, LEAF_SIZE)
    }

    /// [`Bvh::build`] with leaves of at most `max_leaf` items (at least
    /// 1; up to twice that where the SAH finds a leaf cheaper than any
    /// split), split as long as the items' centroids can be told apart: for
    /// items as costly to test as whole shapes, `max_leaf` 1 gives each
    /// its own box test (and no leaf of several is kept for being cheaper
    /// by the SAH's count). Each side of a split costs its count rounded
    /// up to a multiple of `max_leaf`.
    #[must_use]
    pub fn build_with_leaves(items: &[BuildItem], max_leaf: usize) -> Bvh {
        let max_leaf = max_leaf.max(1);
        let condition = |it: &BuildItem| {
            if it.condition.is_finite() {
                it.condition.max(1.0)
            } else {
                1.0
            }
        };
        let kappa = items.iter().map(condition).fold(1.0f32, f32::max);
        let prim_ref = |i: usize| {
            let it = &items[i];
            let b = it
                .bounds
                .expand(condition(it) * gamma(8) * it.bounds.magnitude());
            PrimRef {
                lo: b.min.into(),
                hi: b.max.into(),
                item: i as u32,
            }
        };
        // on the worker threads where there is enough of them to share
        #[cfg(feature = "parallel")]
        let mut refs: Vec<PrimRef> = if items.len() > 16 * PARALLEL_ITEMS {
            use rayon::prelude::*;
            (0..items.len()).into_par_iter().map(prim_ref).collect()
        } else {
            (0..items.len()).map(prim_ref).collect()
        };
        #[cfg(not(feature = "parallel"))]
        let mut refs: Vec<PrimRef> = (0..items.len()).map(prim_ref).collect();
        let mut nodes = Vec::with_capacity(2 * items.len());
        if !items.is_empty() {
            let boxes = boxes_of(&refs);
            build_subtree(&mut refs, 0, 0, max_leaf, &mut nodes, boxes);
        }
        Bvh {
            nodes,
            items: refs.iter().map(|r| r.item).collect(),
            kappa,
        }
    }

    /// The margin a ray adds to every box: its origin's share of the
    /// object-space transform error.
    fn ray_margin(&self, ray: &Ray) -> f32 {
        self.kappa * gamma(8) * 2.0 * ray.o.abs().max_element()
    }

    /// Visits the items whose boxes the ray may meet, front to back along
    /// each split axis. `visit(item, tmax)` tests one item and returns the
    /// new `tmax` (smaller after a hit) or `None` to stop.
    pub fn traverse(&self, ray: &Ray, mut visit: impl FnMut(usize, f32) -> Option<f32>) {
        self.traverse_positions(ray, |pos, tmax| visit(self.items[pos] as usize, tmax));
    }

    /// The items in leaf order: `leaf_order()[pos]` is the item at position
    /// `pos`, which is what [`Bvh::traverse_positions`] visits (for data
    /// stored in that order, next to its neighbours in the tree).
    #[must_use]
    pub fn leaf_order(&self) -> &[u32] {
        &self.items
    }

    /// [`Bvh::traverse`], visiting positions in leaf order instead of items.
    pub fn traverse_positions(&self, ray: &Ray, mut visit: impl FnMut(usize, f32) -> Option<f32>) {
        if self.nodes.is_empty() {
            return;
        }
        let inv_d = ray.d.recip();
        let neg = [inv_d.x < 0.0, inv_d.y < 0.0, inv_d.z < 0.0];
        let margin = self.ray_margin(ray);
        let mut r = *ray;
        let mut stack = [0usize; MAX_DEPTH + 1];
        let mut sp = 0;
        let mut at = 0usize;
        loop {
            let node = &self.nodes[at];
            if node.bounds.intersect_p(&r, inv_d, margin).is_some() {
                if node.count() > 0 {
                    let first = node.offset as usize;
                    for k in first..first + node.count() as usize {
                        match visit(k, r.tmax) {
                            Some(t) => r.tmax = t,
                            None => return,
                        }
                    }
                } else if neg[node.axis()] {
                    stack[sp] = at + 1;
                    sp += 1;
                    at = node.offset as usize;
                    continue;
                } else {
                    stack[sp] = node.offset as usize;
                    sp += 1;
                    at += 1;
                    continue;
                }
            }
            if sp == 0 {
                return;
            }
            sp -= 1;
            at = stack[sp];
        }
    }

    /// Number of nodes (for reports).
    #[must_use]
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }
}

/// Above this many items, the two halves of a split are built in parallel
/// (feature `parallel`).
pub const PARALLEL_ITEMS: usize = 1024;

/// Splits only this deep are built in parallel: enough work for every
/// thread, and a subtree built apart is copied into its parent's nodes once
/// for each parallel split above it.
const PARALLEL_DEPTH: usize = 6;

/// An item as the build moves it: its box (grown by its share of the
/// transform error), the box's centroid and the item's number. The build
/// partitions these records themselves, so that each pass over a subtree's
/// items reads memory in order (an array of numbers into the boxes made
/// each read a cache miss on a large mesh).
#[derive(Clone, Copy, Debug)]
struct PrimRef {
    lo: glam::Vec3A,
    hi: glam::Vec3A,
    item: u32,
}

impl PrimRef {
    /// The box's centroid, as [`Bounds3::centroid`] computes it.
    #[inline]
    fn centroid(&self) -> glam::Vec3A {
        (self.lo + self.hi) * 0.5
    }
}

/// A side of a split: the box of its items and the box of their centroids.
type Sides = (LaneBox, LaneBox);

/// A box in SIMD lanes, for the build's passes over many boxes.
#[derive(Clone, Copy, Debug)]
struct LaneBox {
    lo: glam::Vec3A,
    hi: glam::Vec3A,
}

impl LaneBox {
    const EMPTY: LaneBox = LaneBox {
        lo: glam::Vec3A::INFINITY,
        hi: glam::Vec3A::NEG_INFINITY,
    };

    #[inline]
    fn grow(&mut self, lo: glam::Vec3A, hi: glam::Vec3A) {
        self.lo = self.lo.min(lo);
        self.hi = self.hi.max(hi);
    }

    #[inline]
    fn union(self, o: LaneBox) -> LaneBox {
        LaneBox {
            lo: self.lo.min(o.lo),
            hi: self.hi.max(o.hi),
        }
    }

    fn bounds(self) -> Bounds3 {
        Bounds3 {
            min: self.lo.into(),
            max: self.hi.into(),
        }
    }

    /// [`Bounds3::surface_area`].
    #[inline]
    fn surface_area(self) -> f32 {
        self.bounds().surface_area()
    }
}

/// Appends to `out` the nodes of the subtree over `items` (which it
/// reorders into leaf order), numbered from `out.len()`: an interior node's
/// first child follows it, its second is at `offset`; a leaf's `offset` is
/// its first item's position, counted from `first` (the position of
/// `items[0]` in the whole tree). `sides` is the items' box and centroid
/// box.
fn build_subtree(
    items: &mut [PrimRef],
    first: usize,
    depth: usize,
    max_leaf: usize,
    out: &mut Vec<Node>,
    (b, c): Sides,
) {
    let (bounds, cb) = (b.bounds(), c.bounds());
    let leaf = Node {
        bounds,
        offset: first as u32,
        meta: (items.len() as u32).min(COUNT_MASK),
    };
    // The depth cap keeps the traversal stack bounded (MAX_DEPTH entries).
    if items.len() <= max_leaf || depth >= MAX_DEPTH {
        out.push(leaf);
        return;
    }
    let ext = cb.diagonal();
    let axis = if ext.x >= ext.y && ext.x >= ext.z {
        0
    } else if ext.y >= ext.z {
        1
    } else {
        2
    };
    let Some((mid, left_boxes, right_boxes)) = (ext[axis] > 0.0)
        .then(|| sah_split(items, axis, &cb, &bounds, max_leaf))
        .flatten()
    else {
        out.push(leaf);
        return;
    };
    let index = out.len();
    out.push(Node {
        bounds,
        offset: 0,
        meta: (axis as u32) << 30,
    });
    let n = items.len();
    let (left, right) = items.split_at_mut(mid);
    let second = if parallel_split(n, depth) {
        // the second half into nodes of its own, numbered from 0, moved
        // after the first half's once both are built
        let ((), r) = both(
            || build_subtree(left, first, depth + 1, max_leaf, out, left_boxes),
            || {
                let mut r = Vec::new();
                build_subtree(right, first + mid, depth + 1, max_leaf, &mut r, right_boxes);
                r
            },
        );
        let second = out.len();
        out.extend(r.into_iter().map(|n| n.moved_by(second)));
        second
    } else {
        build_subtree(left, first, depth + 1, max_leaf, out, left_boxes);
        let second = out.len();
        build_subtree(right, first + mid, depth + 1, max_leaf, out, right_boxes);
        second
    };
    out[index].offset = second as u32;
}

/// The box of `items` and the box of their centroids.
fn boxes_of(items: &[PrimRef]) -> (LaneBox, LaneBox) {
    let (mut b, mut c) = (LaneBox::EMPTY, LaneBox::EMPTY);
    for r in items {
        b.grow(r.lo, r.hi);
        let m = r.centroid();
        c.grow(m, m);
    }
    (b, c)
}

/// Whether a split of `n` items at `depth` is built on two threads: with
/// the feature `parallel`, above [`PARALLEL_ITEMS`] items and
/// [`PARALLEL_DEPTH`] deep at most.
fn parallel_split(n: usize, depth: usize) -> bool {
    cfg!(feature = "parallel") && n > PARALLEL_ITEMS && depth < PARALLEL_DEPTH
}

/// `(a(), b())`, on two threads with the feature `parallel`.
fn both<A: Send, B: Send>(a: impl FnOnce() -> A + Send, b: impl FnOnce() -> B + Send) -> (A, B) {
    #[cfg(feature = "parallel")]
    return rayon::join(a, b);
    #[cfg(not(feature = "parallel"))]
    (a(), b())
}

/// Partitions `items` at the cheapest bucket boundary, and returns how
/// many items are below it and each side's [`Sides`] (its box the union of
/// its buckets', its centroid box gathered in the partition, so that the
/// subtree needs no pass of its own to find them); `None` when a leaf is
/// cheaper (never, for leaves of one item) or no boundary separates them.
fn sah_split(
    items: &mut [PrimRef],
    axis: usize,
    cb: &Bounds3,
    bounds: &Bounds3,
    max_leaf: usize,
) -> Option<(usize, Sides, Sides)> {
    let best = sah_buckets(items, axis, cb, bounds, max_leaf);
    let n = items.len();
    if best.split == 0 || (max_leaf > 1 && n <= 2 * max_leaf && best.cost >= blocks(n, max_leaf)) {
        return None;
    }
    let (left, lc, rc) = partition_buckets(items, axis, cb, best.split);
    Some((left, (best.left, lc), (best.right, rc)))
}

/// A side of `c` items costs `c` rounded up to whole leaves of `max_leaf`
/// (a mesh tests a leaf's triangles four at a time).
fn blocks(c: usize, max_leaf: usize) -> f32 {
    c.div_ceil(max_leaf) as f32 * max_leaf as f32
}

/// The cheapest boundary between [`BUCKETS`] buckets of the centroids on
/// `axis`: its SAH cost (in item tests, a node visit 1/8), the first
/// bucket above it (0 when no boundary has items on both sides), and the
/// two sides' boxes.
#[derive(Clone, Copy, Debug)]
struct BucketSplit {
    cost: f32,
    split: usize,
    left: LaneBox,
    right: LaneBox,
}

/// The bucket of a centroid on `axis` of the centroid box `cb`.
#[inline]
fn bucket_of(cb: &Bounds3, axis: usize) -> impl Fn(&PrimRef) -> usize {
    let nb = BUCKETS;
    let (min, scale) = (cb.min[axis], nb as f32 / (cb.max[axis] - cb.min[axis]));
    move |r: &PrimRef| {
        let c = (r.lo[axis] + r.hi[axis]) * 0.5;
        (((c - min) * scale) as usize).min(nb - 1)
    }
}

/// The cheapest bucket boundary of `items` ([`BucketSplit`]).
fn sah_buckets(
    items: &[PrimRef],
    axis: usize,
    cb: &Bounds3,
    bounds: &Bounds3,
    max_leaf: usize,
) -> BucketSplit {
    let nb = BUCKETS;
    let bucket = bucket_of(cb, axis);
    let mut counts = [0usize; BUCKETS];
    let mut boxes = [LaneBox::EMPTY; BUCKETS];
    for r in items {
        let b = bucket(r);
        counts[b] += 1;
        boxes[b].grow(r.lo, r.hi);
    }
    let total_area = bounds.surface_area().max(f32::MIN_POSITIVE);
    // the boxes and counts below and above each boundary, by two sweeps
    let mut below = [(LaneBox::EMPTY, 0usize); BUCKETS];
    let mut acc = (LaneBox::EMPTY, 0);
    for k in 0..nb {
        acc = (acc.0.union(boxes[k]), acc.1 + counts[k]);
        below[k] = acc;
    }
    let mut best = BucketSplit {
        cost: f32::INFINITY,
        split: 0,
        left: LaneBox::EMPTY,
        right: LaneBox::EMPTY,
    };
    let mut above = (LaneBox::EMPTY, 0);
    for split in (1..nb).rev() {
        above = (above.0.union(boxes[split]), above.1 + counts[split]);
        let (b0, c0) = below[split - 1];
        let (b1, c1) = above;
        if c0 == 0 || c1 == 0 {
            continue;
        }
        let cost = 0.125
            + (blocks(c0, max_leaf) * b0.surface_area() + blocks(c1, max_leaf) * b1.surface_area())
                / total_area;
        if cost <= best.cost {
            best = BucketSplit {
                cost,
                split,
                left: b0,
                right: b1,
            };
        }
    }
    best
}

/// Moves the items of the buckets below `split` first; returns how many
/// they are and the two sides' centroid boxes.
fn partition_buckets(
    items: &mut [PrimRef],
    axis: usize,
    cb: &Bounds3,
    split: usize,
) -> (usize, LaneBox, LaneBox) {
    let bucket = bucket_of(cb, axis);
    let (mut lc, mut rc) = (LaneBox::EMPTY, LaneBox::EMPTY);
    let mut left = 0;
    for j in 0..items.len() {
        let m = items[j].centroid();
        if bucket(&items[j]) < split {
            lc.grow(m, m);
            items.swap(left, j);
            left += 1;
        } else {
            rc.grow(m, m);
        }
    }
    (left, lc, rc)
}
