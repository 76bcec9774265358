//! A wide BVH: each node holds the boxes of up to four (or eight) children
//! side by side, one `f32` lane each, and one slab test (SSE2 on x86-64,
//! four lanes at a time; a lane loop elsewhere) tests them all. The
//! children a ray meets are visited nearest first by their entry distance,
//! and a child whose entry is beyond the nearest hit found so far is
//! skipped when it comes off the stack.
//!
//! **Built by collapsing the binary SAH tree.** [`Bvh::build`] makes the
//! binary tree; each wide node takes a binary node's two children and then
//! opens the child of largest surface area until it has four (or eight; a
//! binary leaf stays a leaf). The leaves, and the order of the items in them, are the
//! binary tree's: a mesh's triangles gathered in that order stay contiguous
//! leaf by leaf.
//!
//! **Never loses a hit.** Each lane's test is the scalar
//! [`Bounds3::intersect_p`] operation for operation: the box grown by the
//! ray's margin, the near and far planes chosen by the sign bit of `1/d`,
//! the far distance scaled by `1 + 2γ₃`, `NaN` distances (the origin on a
//! slab plane of a zero direction component) ignored. SSE's `max`/`min`
//! return their second operand when either is `NaN`, so the running
//! entry and exit distances go second. The lane answer is therefore the
//! scalar answer (a test checks them equal on grazing rays), and the scalar
//! test is checked against the exact rational slab test.

use arrayvec::ArrayVec;

use super::{BuildItem, Bvh, MAX_DEPTH};
use crate::geometry::bounds::gamma;
use crate::geometry::{Bounds3, Ray};

/// The child of an empty lane.
const EMPTY: u32 = u32::MAX;

/// One node: four children's boxes in structure-of-arrays form (`lo[axis]
/// [lane]`), and each lane's child: an interior node's index (`count` 0),
/// or a leaf's first item position and item count. An empty lane has an
/// inverted box (`+inf` to `−inf`), which no ray with a finite margin
/// meets, and child [`EMPTY`], which the traversal skips (an infinite
/// margin, from a far origin under an ill-conditioned transform, makes
/// every box `NaN` and so met). 128 bytes.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
struct WideNode<const W: usize> {
    lo: [[f32; W]; 3],
    hi: [[f32; W]; 3],
    child: [u32; W],
    count: [u32; W],
}

impl<const W: usize> WideNode<W> {
    const EMPTY: Self = Self {
        lo: [[f32::INFINITY; W]; 3],
        hi: [[f32::NEG_INFINITY; W]; 3],
        child: [EMPTY; W],
        count: [0; W],
    };

    fn set(&mut self, lane: usize, b: &Bounds3, child: u32, count: u32) {
        for a in 0..3 {
            self.lo[a][lane] = b.min[a];
            self.hi[a][lane] = b.max[a];
        }
        self.child[lane] = child;
        self.count[lane] = count;
    }

    /// The lane's box (for tests).
    #[cfg(test)]
    fn bounds(&self, lane: usize) -> Bounds3 {
        Bounds3 {
            min: glam::Vec3::new(self.lo[0][lane], self.lo[1][lane], self.lo[2][lane]),
            max: glam::Vec3::new(self.hi[0][lane], self.hi[1][lane], self.hi[2][lane]),
        }
    }
}

/// A `W`-wide BVH (4 or 8 lanes) over items known by index, with the
/// binary [`Bvh`]'s guarantee and leaves. [`WideBvh`], 4 wide, is the one
/// meshes and scenes use; [`WideBvh8`] is measured beside it
/// (docs/benchmarks.md).
#[derive(Clone, Debug, Default)]
pub struct WideBvhN<const W: usize> {
    nodes: Vec<WideNode<W>>,
    items: Vec<u32>,
    kappa: f32,
    depth: usize,
}

/// What one ray brings to every node test: its origin, `1/d`, which plane
/// of each slab is the near one, its margin and its `tmax`.
#[derive(Clone, Copy, Debug)]
struct RayLanes {
    o: [f32; 3],
    inv: [f32; 3],
    neg: [bool; 3],
    margin: f32,
}

impl RayLanes {
    fn new(ray: &Ray, margin: f32) -> RayLanes {
        let inv = ray.d.recip();
        RayLanes {
            o: ray.o.to_array(),
            inv: inv.to_array(),
            neg: [
                inv.x.is_sign_negative(),
                inv.y.is_sign_negative(),
                inv.z.is_sign_negative(),
            ],
            margin,
        }
    }
}

/// The far distance's rounding factor, as in [`Bounds3::intersect_p`].
fn far_scale() -> f32 {
    1.0 + 2.0 * gamma(3)
}

/// The environment variable that switches this crate's AVX paths off:
/// `sse2` keeps every node test in SSE2 (the x86-64 baseline) even on a
/// processor with AVX, so that the paths a machine without AVX runs are
/// tested on one that has it (`./dev test` runs the suite both ways);
/// unset, empty or `auto`, AVX is used where the processor has it.
pub const SIMD_ENV: &str = "ULPRAY_SIMD";

/// What [`SIMD_ENV`] asks for: `Ok(true)` for AVX where the processor has
/// it, `Ok(false)` for SSE2 alone; an error naming the value otherwise.
pub fn simd_setting() -> Result<bool, String> {
    match std::env::var(SIMD_ENV).as_deref() {
        Err(_) | Ok("") | Ok("auto") => Ok(true),
        Ok("sse2") => Ok(false),
        Ok(other) => Err(format!(
            "{SIMD_ENV} is \"{other}\": \"sse2\" (no AVX path) or \"auto\""
        )),
    }
}

/// Whether the 8-wide node tests run in AVX: the processor has it and
/// [`SIMD_ENV`] does not switch it off (read once; a value [`simd_setting`]
/// refuses counts as `auto`, and the command line refuses it before any
/// ray is traced).
#[must_use]
pub fn avx_enabled() -> bool {
    static AVX: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *AVX.get_or_init(|| {
        #[cfg(target_arch = "x86_64")]
        let has = std::arch::is_x86_feature_detected!("avx");
        #[cfg(not(target_arch = "x86_64"))]
        let has = false;
        has && simd_setting().unwrap_or(true)
    })
}

/// The four lanes' slab tests: a bit per lane whose box the ray meets in
/// `[0, tmax]`, and each lane's entry distance.
#[cfg(target_arch = "x86_64")]
#[inline]
fn test_node<const W: usize>(n: &WideNode<W>, r: &RayLanes, tmax: f32) -> (u32, [f32; W]) {
    use std::arch::x86_64::{
        _mm_add_ps, _mm_cmple_ps, _mm_load_ps, _mm_max_ps, _mm_min_ps, _mm_movemask_ps, _mm_mul_ps,
        _mm_set1_ps, _mm_setzero_ps, _mm_storeu_ps, _mm_sub_ps,
    };
    let mut mask = 0u32;
    let mut near = [0.0f32; W];
    // SAFETY: SSE2 is part of the x86-64 baseline; the loads read four
    // lanes of the node's arrays at a multiple of four lanes (16 bytes)
    // from their start, which is 16-byte aligned (the node is 64-byte
    // aligned and each array a multiple of 16 bytes long); the stores
    // write four lanes of a local array.
    unsafe {
        let m = _mm_set1_ps(r.margin);
        let scale = _mm_set1_ps(far_scale());
        for g in (0..W).step_by(4) {
            let mut t0 = _mm_setzero_ps();
            let mut t1 = _mm_set1_ps(tmax);
            for a in 0..3 {
                let lo = _mm_sub_ps(_mm_load_ps(n.lo[a][g..].as_ptr()), m);
                let hi = _mm_add_ps(_mm_load_ps(n.hi[a][g..].as_ptr()), m);
                let (np, fp) = if r.neg[a] { (hi, lo) } else { (lo, hi) };
                let o = _mm_set1_ps(r.o[a]);
                let inv = _mm_set1_ps(r.inv[a]);
                let tn = _mm_mul_ps(_mm_sub_ps(np, o), inv);
                let tf = _mm_mul_ps(_mm_mul_ps(_mm_sub_ps(fp, o), inv), scale);
                // NaN in the first operand gives the second: a NaN distance
                // is ignored, as the scalar comparisons ignore it
                t0 = _mm_max_ps(tn, t0);
                t1 = _mm_min_ps(tf, t1);
            }
            mask |= (_mm_movemask_ps(_mm_cmple_ps(t0, t1)) as u32) << g;
            _mm_storeu_ps(near[g..].as_mut_ptr(), t0);
        }
    }
    (mask, near)
}

/// [`test_node`], or for an 8-wide node when `AVX` (the caller compiled
/// for AVX) [`test_node8_avx`]: the same answer.
#[inline(always)]
fn test_lanes<const W: usize, const AVX: bool>(
    n: &WideNode<W>,
    r: &RayLanes,
    tmax: f32,
) -> (u32, [f32; W]) {
    #[cfg(target_arch = "x86_64")]
    if AVX && W == 8 {
        // SAFETY: W is 8, so the node is a `WideNode<8>`; `AVX` is true only
        // in `traverse_avx`, which runs on a processor with AVX.
        let (mask, near8) =
            unsafe { test_node8_avx(&*(n as *const WideNode<W>).cast::<WideNode<8>>(), r, tmax) };
        let mut near = [0.0f32; W];
        near[..8].copy_from_slice(&near8);
        return (mask, near);
    }
    test_node(n, r, tmax)
}

/// [`test_node`] of an 8-wide node in one pass of AVX's eight lanes: lane
/// for lane the same operations (AVX's `max`/`min` return their second
/// operand on `NaN` as SSE's do, and the ordered `≤` is false on `NaN` as
/// SSE's `cmple` is), so the same answer bit for bit.
///
/// # Safety
/// The processor must have AVX.
#[cfg(target_arch = "x86_64")]
#[inline]
#[target_feature(enable = "avx")]
unsafe fn test_node8_avx(n: &WideNode<8>, r: &RayLanes, tmax: f32) -> (u32, [f32; 8]) {
    use std::arch::x86_64::{
        _mm256_add_ps, _mm256_cmp_ps, _mm256_load_ps, _mm256_max_ps, _mm256_min_ps,
        _mm256_movemask_ps, _mm256_mul_ps, _mm256_set1_ps, _mm256_setzero_ps, _mm256_storeu_ps,
        _mm256_sub_ps, _CMP_LE_OQ,
    };
    let mut near = [0.0f32; 8];
    // SAFETY (of the loads and the store): each array of eight lanes is 32
    // bytes at a multiple of 32 bytes from the node's start, which is
    // 64-byte aligned; the store writes a local array of eight.
    let m = _mm256_set1_ps(r.margin);
    let scale = _mm256_set1_ps(far_scale());
    let mut t0 = _mm256_setzero_ps();
    let mut t1 = _mm256_set1_ps(tmax);
    for a in 0..3 {
        let lo = _mm256_sub_ps(_mm256_load_ps(n.lo[a].as_ptr()), m);
        let hi = _mm256_add_ps(_mm256_load_ps(n.hi[a].as_ptr()), m);
        let (np, fp) = if r.neg[a] { (hi, lo) } else { (lo, hi) };
        let o = _mm256_set1_ps(r.o[a]);
        let inv = _mm256_set1_ps(r.inv[a]);
        let tn = _mm256_mul_ps(_mm256_sub_ps(np, o), inv);
        let tf = _mm256_mul_ps(_mm256_mul_ps(_mm256_sub_ps(fp, o), inv), scale);
        t0 = _mm256_max_ps(tn, t0);
        t1 = _mm256_min_ps(tf, t1);
    }
    let mask = _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(t0, t1)) as u32;
    _mm256_storeu_ps(near.as_mut_ptr(), t0);
    (mask, near)
}

/// The lanes' slab tests, one lane at a time (the same operations as the
/// SSE2 version).
#[cfg(not(target_arch = "x86_64"))]
#[inline]
fn test_node<const W: usize>(n: &WideNode<W>, r: &RayLanes, tmax: f32) -> (u32, [f32; W]) {
    let mut mask = 0;
    let mut near = [0.0f32; W];
    for lane in 0..W {
        let (mut t0, mut t1) = (0.0f32, tmax);
        for a in 0..3 {
            let lo = n.lo[a][lane] - r.margin;
            let hi = n.hi[a][lane] + r.margin;
            let (np, fp) = if r.neg[a] { (hi, lo) } else { (lo, hi) };
            let tn = (np - r.o[a]) * r.inv[a];
            let tf = (fp - r.o[a]) * r.inv[a] * far_scale();
            if tn > t0 {
                t0 = tn;
            }
            if tf < t1 {
                t1 = tf;
            }
        }
        if t0 <= t1 {
            mask |= 1 << lane;
        }
        near[lane] = t0;
    }
    (mask, near)
}

/// Asks for the node's cache lines ahead of its test: the children a
/// ray meets are fetched together, not one miss after another.
#[inline]
fn prefetch<const W: usize>(n: &WideNode<W>) {
    prefetch_bytes(std::slice::from_ref(n));
}

/// Asks for every cache line of `items` (a hint: nothing is read, and on
/// other targets than x86-64 nothing is done).
#[inline]
pub(crate) fn prefetch_bytes<T>(items: &[T]) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        let p = items.as_ptr().cast::<i8>();
        let bytes = std::mem::size_of_val(items);
        // one prefetch for each 64-byte line the slice touches, from the
        // line its first byte is in (the slice need not be aligned)
        let skew = p as usize % 64;
        let mut at = 0;
        // SAFETY: a prefetch is a hint that reads nothing, and every
        // address is inside `items` (its first byte, then the first byte
        // of each later line it touches).
        unsafe {
            while at < bytes {
                _mm_prefetch(p.add(at), _MM_HINT_T0);
                at += 64 - (skew + at) % 64;
            }
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = items;
}

/// The 4-wide BVH, the one meshes, instances and scenes are traced through.
pub type WideBvh = WideBvhN<4>;

/// The 8-wide BVH (two SSE2 tests of four lanes a node).
pub type WideBvh8 = WideBvhN<8>;

/// The traversal stack's capacity: at most 7 entries a level left behind
/// (8 lanes, one visited) over at most `MAX_DEPTH + 2` levels, and 8 more.
const STACK: usize = 7 * (MAX_DEPTH + 2) + 8;

/// A stack entry: a child to visit and the ray's entry distance into its box.
#[derive(Clone, Copy, Debug)]
struct Entry {
    t: f32,
    child: u32,
    count: u32,
}

impl<const W: usize> WideBvhN<W> {
    /// Builds the binary SAH tree ([`Bvh::build`]) and collapses it into
    /// 4-wide nodes.
    #[must_use]
    pub fn build(items: &[BuildItem]) -> Self {
        Self::collapse(Bvh::build(items))
    }

    /// [`WideBvh::build`] for shapes: a leaf per shape where their
    /// centroids can be told apart ([`Bvh::build_with_leaves`]), so that
    /// each shape's box is tested before the shape.
    #[must_use]
    pub fn build_shapes(items: &[BuildItem]) -> Self {
        Self::collapse(Bvh::build_with_leaves(items, 1))
    }

    /// The wide tree with the binary tree's leaves and item order.
    #[must_use]
    pub fn collapse(bin: Bvh) -> Self {
        const { assert!(W == 4 || W == 8, "4 or 8 lanes") };
        // each wide node but a lone leaf root stands for a binary interior
        // node of its own, of which there are at most half the binary
        // nodes: room enough that the vector never moves
        let mut wide = Self {
            nodes: super::pages::huge_vec(bin.nodes.len() / 2 + 1),
            items: Vec::new(),
            kappa: bin.kappa,
            depth: 0,
        };
        if let Some(root) = bin.nodes.first() {
            if root.count() > 0 {
                let mut n = WideNode::<W>::EMPTY;
                n.set(0, &root.bounds, root.offset, root.count());
                wide.nodes.push(n);
                wide.depth = 1;
            } else {
                wide.depth = wide.collapse_node(&bin, 0, 1);
            }
        }
        wide.items = bin.items;
        wide
    }

    /// Adds the wide node for binary interior node `at` (and its subtree);
    /// returns the subtree's depth in wide nodes.
    fn collapse_node(&mut self, bin: &Bvh, at: usize, depth: usize) -> usize {
        let second = |i: usize| bin.nodes[i].offset as usize;
        let mut kids: ArrayVec<usize, W> = ArrayVec::new();
        kids.push(at + 1);
        kids.push(second(at));
        while kids.len() < W {
            // open the interior child of largest surface area
            let open = kids
                .iter()
                .enumerate()
                .filter(|(_, &k)| bin.nodes[k].count() == 0)
                .max_by(|a, b| {
                    let sa = |k: usize| bin.nodes[k].bounds.surface_area();
                    sa(*a.1).total_cmp(&sa(*b.1))
                })
                .map(|(i, _)| i);
            let Some(i) = open else { break };
            let k = kids.swap_remove(i);
            kids.push(k + 1);
            kids.push(second(k));
        }
        let index = self.nodes.len();
        self.nodes.push(WideNode::<W>::EMPTY);
        let mut deepest = depth;
        for (lane, &k) in kids.iter().enumerate() {
            let node = &bin.nodes[k];
            if node.count() > 0 {
                self.nodes[index].set(lane, &node.bounds, node.offset, node.count());
            } else {
                let child = self.nodes.len() as u32;
                deepest = deepest.max(self.collapse_node(bin, k, depth + 1));
                self.nodes[index].set(lane, &node.bounds, child, 0);
            }
        }
        deepest
    }

    /// The margin a ray adds to every box, as in the binary tree.
    fn ray_margin(&self, ray: &Ray) -> f32 {
        self.kappa * gamma(8) * 2.0 * ray.o.abs().max_element()
    }

    /// Visits the leaves whose boxes the ray may meet, nearest entry first.
    /// `visit(first, count, tmax)` tests the items at positions
    /// `first..first + count` (in [`WideBvhN::leaf_order`]) and returns the
    /// new `tmax` (smaller after a hit), or `None` to stop.
    pub fn traverse_leaves(&self, ray: &Ray, visit: impl FnMut(usize, usize, f32) -> Option<f32>) {
        self.traverse_leaves_prefetching(ray, |_, _| {}, visit);
    }

    /// [`WideBvhN::traverse_leaves`], calling `prefetch_leaf(first, count)`
    /// for each leaf the ray meets as it is pushed, before any of them is
    /// visited: the caller asks for the cache lines of the leaf's items
    /// there, so that their misses overlap.
    pub fn traverse_leaves_prefetching(
        &self,
        ray: &Ray,
        prefetch_leaf: impl Fn(usize, usize),
        visit: impl FnMut(usize, usize, f32) -> Option<f32>,
    ) {
        #[cfg(target_arch = "x86_64")]
        if W == 8 && avx_enabled() {
            // SAFETY: the processor has AVX (avx_enabled checks it)
            unsafe { self.traverse_avx(ray, prefetch_leaf, visit) };
            return;
        }
        self.traverse_with::<false>(ray, prefetch_leaf, visit);
    }

    /// [`WideBvhN::traverse_with`] compiled for AVX, whose 8-wide nodes are
    /// tested in one pass of 256-bit lanes ([`test_node8_avx`]); the
    /// caller's closures are compiled into it.
    ///
    /// # Safety
    /// The processor must have AVX.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    unsafe fn traverse_avx(
        &self,
        ray: &Ray,
        prefetch_leaf: impl Fn(usize, usize),
        visit: impl FnMut(usize, usize, f32) -> Option<f32>,
    ) {
        self.traverse_with::<true>(ray, prefetch_leaf, visit);
    }

    /// The traversal, its 8-wide node tests in AVX when `AVX` (only called
    /// so from [`WideBvhN::traverse_avx`]).
    #[inline(always)]
    fn traverse_with<const AVX: bool>(
        &self,
        ray: &Ray,
        prefetch_leaf: impl Fn(usize, usize),
        mut visit: impl FnMut(usize, usize, f32) -> Option<f32>,
    ) {
        if self.nodes.is_empty() {
            return;
        }
        let lanes = RayLanes::new(ray, self.ray_margin(ray));
        let mut tmax = ray.tmax;
        // each node pushes at most W ≤ 8 entries and pops 1, and the tree is at
        // most MAX_DEPTH + 1 nodes deep (an array left uninitialised: no
        // clearing per ray)
        let mut stack: ArrayVec<Entry, STACK> = ArrayVec::new();
        let mut at = 0usize;
        loop {
            let node = &self.nodes[at];
            let (mut mask, near) = test_lanes::<W, AVX>(node, &lanes, tmax);
            // the lanes hit, sorted farthest first, pushed so that the
            // nearest comes off the stack first
            let base = stack.len();
            while mask != 0 {
                let lane = mask.trailing_zeros() as usize;
                mask &= mask - 1;
                if node.child[lane] == EMPTY {
                    continue;
                }
                let e = Entry {
                    t: near[lane],
                    child: node.child[lane],
                    count: node.count[lane],
                };
                if e.count == 0 {
                    prefetch(&self.nodes[e.child as usize]);
                } else {
                    prefetch_leaf(e.child as usize, e.count as usize);
                }
                // insertion by swaps (an insert moves the tail with a
                // memmove call)
                stack.push(e);
                let mut j = stack.len() - 1;
                while j > base && stack[j - 1].t < e.t {
                    stack.swap(j - 1, j);
                    j -= 1;
                }
            }
            // the next entry that may still hold a nearer hit
            loop {
                let Some(e) = stack.pop() else { return };
                if e.t > tmax {
                    continue;
                }
                if e.count == 0 {
                    at = e.child as usize;
                    break;
                }
                match visit(e.child as usize, e.count as usize, tmax) {
                    Some(t) => tmax = t,
                    None => return,
                }
            }
        }
    }

    /// Visits the items the ray may meet, one position at a time (in leaf
    /// order): `visit(position, tmax)` returns the new `tmax`, or `None` to
    /// stop.
    pub fn traverse_positions(&self, ray: &Ray, mut visit: impl FnMut(usize, f32) -> Option<f32>) {
        self.traverse_leaves(ray, |first, count, mut tmax| {
            for pos in first..first + count {
                tmax = visit(pos, tmax)?;
            }
            Some(tmax)
        });
    }

    /// [`WideBvhN::traverse_positions`], visiting items by index.
    pub fn traverse(&self, ray: &Ray, mut visit: impl FnMut(usize, f32) -> Option<f32>) {
        self.traverse_positions(ray, |pos, tmax| visit(self.items[pos] as usize, tmax));
    }

    /// The items in leaf order: `leaf_order()[pos]` is the item at position
    /// `pos`.
    #[must_use]
    pub fn leaf_order(&self) -> &[u32] {
        &self.items
    }

    /// Each leaf as `(first, count)`: its first position in
    /// [`WideBvhN::leaf_order`] (or what [`WideBvhN::renumber_leaves`] made
    /// of it) and its number of items, in no particular order.
    pub(crate) fn leaves(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        self.nodes.iter().flat_map(|n| {
            (0..W)
                .filter(|&lane| n.count[lane] > 0 && n.child[lane] != EMPTY)
                .map(|lane| (n.child[lane] as usize, n.count[lane] as usize))
        })
    }

    /// Replaces each leaf's first position by `number(first)`: what
    /// the traversal then hands to its visitor as the leaf's `first` (a
    /// mesh numbers its leaves by their first pack of triangles). The
    /// counts, the boxes and [`WideBvhN::leaf_order`] are unchanged.
    pub(crate) fn renumber_leaves(&mut self, number: impl Fn(usize) -> u32) {
        for n in &mut self.nodes {
            for lane in 0..W {
                if n.count[lane] > 0 && n.child[lane] != EMPTY {
                    n.child[lane] = number(n.child[lane] as usize);
                }
            }
        }
    }

    /// Number of wide nodes.
    #[must_use]
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// The depth of the tree in wide nodes (0 when empty).
    #[must_use]
    pub fn depth(&self) -> usize {
        self.depth
    }

    /// Bytes of the nodes and the item order.
    #[must_use]
    pub fn memory_bytes(&self) -> usize {
        self.nodes.len() * std::mem::size_of::<WideNode<W>>() + self.items.len() * 4
    }
}

/// The lane tests of a box: whether each wide node test meets `b`, whose
/// box sits in lane `lane % 4` of a 4-wide node and lane `lane % 8` of an
/// 8-wide one, the other lanes empty, with its entry distance, by name:
/// the 4-wide and the 8-wide SSE2 tests (on x86-64; the lane loop
/// elsewhere), and the 8-wide AVX test where the processor has AVX. For
/// the property test that each answers as [`Bounds3::intersect_p`] does.
#[must_use]
pub fn wide_lane_tests(
    b: &Bounds3,
    lane: usize,
    ray: &Ray,
    margin: f32,
) -> Vec<(&'static str, Option<f32>)> {
    let lanes = RayLanes::new(ray, margin);
    let answer =
        |(mask, near): (u32, &[f32]), lane: usize| (mask & (1 << lane) != 0).then_some(near[lane]);
    let mut n4 = WideNode::<4>::EMPTY;
    n4.set(lane % 4, b, 0, 1);
    let mut n8 = WideNode::<8>::EMPTY;
    n8.set(lane % 8, b, 0, 1);
    let (m4, near4) = test_node(&n4, &lanes, ray.tmax);
    let (m8, near8) = test_node(&n8, &lanes, ray.tmax);
    let mut out = vec![
        ("4 wide", answer((m4, &near4), lane % 4)),
        ("8 wide", answer((m8, &near8), lane % 8)),
    ];
    #[cfg(target_arch = "x86_64")]
    if avx_enabled() {
        // SAFETY: the processor has AVX (avx_enabled checks it)
        let (m, near) = unsafe { test_node8_avx(&n8, &lanes, ray.tmax) };
        out.push(("8 wide, AVX", answer((m, &near), lane % 8)));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    /// `ULPRAY_SIMD=sse2` switches the AVX paths off (the suite's passes that
    /// stand in for a processor without AVX rely on it); a test run with a
    /// value it does not know fails here.
    #[test]
    fn the_simd_switch_is_obeyed() {
        match std::env::var(SIMD_ENV).as_deref() {
            Ok("sse2") => {
                assert_eq!(simd_setting(), Ok(false));
                assert!(!avx_enabled());
            }
            Err(_) | Ok("") | Ok("auto") => {
                assert_eq!(simd_setting(), Ok(true));
                #[cfg(target_arch = "x86_64")]
                assert_eq!(avx_enabled(), std::arch::is_x86_feature_detected!("avx"));
            }
            // a mistyped value in a test run is a failure, not a quiet `auto`
            Ok(_) => panic!("{}", simd_setting().unwrap_err()),
        }
    }

    fn boxes(n: usize) -> Vec<BuildItem> {
        (0..n)
            .map(|i| {
                let c = Vec3::new((i % 7) as f32, ((i / 7) % 5) as f32, (i / 35) as f32);
                BuildItem {
                    bounds: Bounds3::new(c, c + Vec3::splat(0.5)),
                    condition: 1.0,
                }
            })
            .collect()
    }

    /// Checks that every item is in exactly one leaf of `w`, that every
    /// lane's box holds its subtree's boxes, and that a tree of at most `W`
    /// items is one node.
    fn check_collapse<const W: usize>(w: &WideBvhN<W>, items: &[BuildItem]) {
        fn walk<const W: usize>(
            w: &WideBvhN<W>,
            at: usize,
            outer: &Bounds3,
            items: &[BuildItem],
            seen: &mut [u32],
        ) {
            let node = &w.nodes[at];
            for lane in 0..W {
                let b = node.bounds(lane);
                if b.min.x > b.max.x {
                    continue;
                }
                assert!(outer.union(&b) == *outer, "lane box outside its parent");
                if node.count[lane] == 0 {
                    walk(w, node.child[lane] as usize, &b, items, seen);
                } else {
                    let first = node.child[lane] as usize;
                    for pos in first..first + node.count[lane] as usize {
                        let item = w.items[pos] as usize;
                        seen[item] += 1;
                        let ib = items[item].bounds;
                        assert!(b.union(&ib) == b, "item box outside its leaf");
                    }
                }
            }
        }
        let n = items.len();
        let mut seen = vec![0; n];
        let all = Bounds3 {
            min: Vec3::splat(-1.0),
            max: Vec3::splat(1000.0),
        };
        walk(w, 0, &all, items, &mut seen);
        assert!(seen.iter().all(|&s| s == 1), "W = {W}, n = {n}: {seen:?}");
        if n <= W {
            assert_eq!(w.node_count(), 1);
        }
    }

    /// The collapse keeps every item and box, 4 and 8 wide.
    #[test]
    fn the_collapse_keeps_every_item_and_box() {
        // 5,000 items: splits built on two threads too (PARALLEL_ITEMS)
        for n in [1, 3, 4, 5, 8, 9, 17, 200, 5000] {
            let items = boxes(n);
            check_collapse(&WideBvh::build(&items), &items);
            check_collapse(&WideBvh8::build(&items), &items);
        }
    }

    /// Traversal visits every item whose box the ray meets (a brute-force
    /// loop over the boxes), 4 and 8 wide.
    #[test]
    fn traversal_finds_every_box_the_ray_meets() {
        fn check<const W: usize>(w: &WideBvhN<W>, items: &[BuildItem]) {
            for k in 0..50 {
                let o = Vec3::new(-3.0 + 0.1 * k as f32, 2.2 - 0.07 * k as f32, -5.0);
                let ray = Ray::new(o, Vec3::new(0.3, 0.2, 1.0));
                let mut visited = vec![false; items.len()];
                w.traverse(&ray, |i, tmax| {
                    visited[i] = true;
                    Some(tmax)
                });
                for (i, it) in items.iter().enumerate() {
                    if it.bounds.intersect_p(&ray, ray.d.recip(), 0.0).is_some() {
                        assert!(visited[i], "W = {W}: ray {k} missed item {i}");
                    }
                }
            }
        }
        let items = boxes(200);
        check(&WideBvh::build(&items), &items);
        check(&WideBvh8::build(&items), &items);
    }
}
