//! The 8-wide BVH with its children's boxes quantized to a byte a plane:
//! each node stores one origin and one power-of-two step per axis, and
//! each lane's box as whole steps from the origin (128 bytes a node, half
//! of [`WideBvh8`]'s 256). A random ray through a large mesh is bound by
//! memory, so that half the bytes of a node is a node's cache misses
//! halved.
//!
//! **Never loses a hit.** A lane's box is decoded as `origin + q·2ᵉ`, in
//! `f32`: `q·2ᵉ` is exact (a byte times a power of two; at worst `+∞`),
//! and the sum is rounded once. The build chooses, for each plane, the
//! byte whose *decoded* value (the same operations the traversal performs,
//! so bit for bit the same number) lies outside the box: the low plane's
//! at or below the box's, the high plane's at or above. Each decoded box
//! therefore holds the box of the wide tree it is quantized from, and the
//! slab test, whose every rounding is monotonic, meets every box it would
//! have met before: the lane test of [`super::wide`], on the decoded box,
//! with the same margin and far-distance factor. An axis on which a box
//! reaches past `f32::MAX` (a vertex near it, grown by its margin) is
//! given a `NaN` step: its planes decode as `NaN`, which the slab test
//! ignores, so that the axis culls nothing. A property test checks
//! the decoded box against the exact box and the lanes against the scalar
//! test on it.

use arrayvec::ArrayVec;

use super::wide::{self, LaneNode, RayLanes, WideBvh8, EMPTY};
use super::{BuildItem, Bvh};
use crate::geometry::bounds::gamma;
use crate::geometry::{Bounds3, Ray};

/// A node: per axis the origin and the step's exponent, each lane's child
/// and item count, and each lane's box in steps (`lo[axis][lane]`,
/// `hi[axis][lane]`). An empty lane has child [`EMPTY`]. A leaf of more
/// than 255 items is a node of its own whose lanes split it (the box of
/// each is the leaf's).
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
pub(crate) struct QNode {
    origin: [f32; 3],
    step: [f32; 3],
    child: [u32; 8],
    count: [u8; 8],
    lo: [[u8; 8]; 3],
    hi: [[u8; 8]; 3],
}

/// `2ᵉ` for `−126 ≤ e ≤ 127` (a normal `f32`), from its bits.
fn pow2(e: i32) -> f32 {
    f32::from_bits(((e + 127) as u32) << 23)
}

/// The value plane byte `q` decodes to on an axis of origin `o` and step
/// `s`: what every test of the node computes, bit for bit.
#[inline(always)]
fn decode(o: f32, s: f32, q: u8) -> f32 {
    o + f32::from(q) * s
}

impl QNode {
    const EMPTY: QNode = QNode {
        origin: [0.0; 3],
        step: [0.0; 3],
        child: [EMPTY; 8],
        count: [0; 8],
        lo: [[0; 8]; 3],
        hi: [[0; 8]; 3],
    };

    /// The node's frame over the boxes of its lanes: per axis the smallest
    /// low plane as the origin, and the smallest power of two (from 2⁻¹²⁶)
    /// whose 255 steps from it decode at or above the largest high plane.
    fn frame(boxes: &[Bounds3]) -> ([f32; 3], [f32; 3]) {
        let mut origin = [0.0f32; 3];
        let mut step = [0.0f32; 3];
        for a in 0..3 {
            let lo = boxes.iter().map(|b| b.min[a]).fold(f32::INFINITY, f32::min);
            let hi = boxes
                .iter()
                .map(|b| b.max[a])
                .fold(f32::NEG_INFINITY, f32::max);
            if !(lo.is_finite() && hi.is_finite()) {
                // a box reaching past f32::MAX (a vertex near it, grown by
                // its margin): a NaN step decodes every plane of the axis
                // as NaN, which the slab test ignores, so that the axis
                // culls nothing
                step[a] = f32::NAN;
                continue;
            }
            // the exponent of the f64 extent over 255 (rounded up to a
            // power of two), then up while 255 steps decode short of hi
            let extent = (f64::from(hi) - f64::from(lo)) / 255.0;
            let mut e = if extent > 0.0 {
                let bits = extent.to_bits();
                let exp = ((bits >> 52) & 0x7ff) as i32 - 1023;
                let exact = bits & ((1u64 << 52) - 1) == 0;
                (if exact { exp } else { exp + 1 }).clamp(-126, 127)
            } else {
                -126
            };
            while e < 127 && decode(lo, pow2(e), 255) < hi {
                e += 1;
            }
            origin[a] = lo;
            step[a] = pow2(e);
        }
        (origin, step)
    }

    /// Lane `lane`'s box as bytes in this node's frame: each plane's byte
    /// the nearest whose decoded value lies outside `b`.
    fn set(&mut self, lane: usize, b: &Bounds3, child: u32, count: u8) {
        for a in 0..3 {
            let (o, s) = (self.origin[a], self.step[a]);
            // 1/s is exact (s a power of two); a NaN step guesses 0
            let inv = 1.0 / f64::from(s);
            let guess = |v: f32| ((f64::from(v) - f64::from(o)) * inv).clamp(0.0, 255.0);
            let mut lo = guess(b.min[a]).floor() as u8;
            while lo > 0 && decode(o, s, lo) > b.min[a] {
                lo -= 1;
            }
            let mut hi = guess(b.max[a]).ceil() as u8;
            while hi < 255 && decode(o, s, hi) < b.max[a] {
                hi += 1;
            }
            self.lo[a][lane] = lo;
            self.hi[a][lane] = hi;
        }
        self.child[lane] = child;
        self.count[lane] = count;
    }

    /// Lane `lane`'s decoded box.
    fn decoded(&self, lane: usize) -> Bounds3 {
        let d = |q: &[[u8; 8]; 3], a: usize| decode(self.origin[a], self.step[a], q[a][lane]);
        Bounds3 {
            min: glam::Vec3::new(d(&self.lo, 0), d(&self.lo, 1), d(&self.lo, 2)),
            max: glam::Vec3::new(d(&self.hi, 0), d(&self.hi, 1), d(&self.hi, 2)),
        }
    }

    /// The decoded boxes as the unquantized node the lane tests take.
    #[inline(always)]
    fn lanes(&self) -> ([[f32; 8]; 3], [[f32; 8]; 3]) {
        let mut lo = [[0.0f32; 8]; 3];
        let mut hi = [[0.0f32; 8]; 3];
        for a in 0..3 {
            for l in 0..8 {
                lo[a][l] = decode(self.origin[a], self.step[a], self.lo[a][l]);
                hi[a][l] = decode(self.origin[a], self.step[a], self.hi[a][l]);
            }
        }
        (lo, hi)
    }
}

impl LaneNode for QNode {
    #[inline(always)]
    fn test<const WIDE: bool>(&self, r: &RayLanes, tmax: f32) -> (u32, [f32; 8]) {
        #[cfg(target_arch = "x86_64")]
        if WIDE {
            // SAFETY: `WIDE` is true only in `QuantizedBvh8::traverse_avx2`,
            // which runs on a processor with AVX2.
            return unsafe { test_avx2(self, r, tmax) };
        }
        let (lo, hi) = self.lanes();
        wide::test_boxes8(&lo, &hi, r, tmax)
    }

    #[inline(always)]
    fn child(&self, lane: usize) -> u32 {
        self.child[lane]
    }

    #[inline(always)]
    fn count(&self, lane: usize) -> u32 {
        u32::from(self.count[lane])
    }
}

/// [`QNode`]'s lanes decoded and tested in AVX2's eight lanes: the bytes
/// widened to integers and converted (exactly) to `f32`, times the step,
/// plus the origin (the operations of [`decode`]), then the slab test of
/// [`wide`] on the decoded boxes.
///
/// # Safety
/// The processor must have AVX2.
#[cfg(target_arch = "x86_64")]
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn test_avx2(n: &QNode, r: &RayLanes, tmax: f32) -> (u32, [f32; 8]) {
    use std::arch::x86_64::{
        __m128i, __m256, _mm256_add_ps, _mm256_cvtepi32_ps, _mm256_cvtepu8_epi32, _mm256_mul_ps,
        _mm256_set1_ps, _mm_loadl_epi64,
    };
    let plane = |q: &[u8; 8], a: usize| -> __m256 {
        // SAFETY (of the load): it reads the eight bytes of `q`
        let bytes = _mm_loadl_epi64(q.as_ptr().cast::<__m128i>());
        let steps = _mm256_cvtepi32_ps(_mm256_cvtepu8_epi32(bytes));
        _mm256_add_ps(
            _mm256_set1_ps(n.origin[a]),
            _mm256_mul_ps(steps, _mm256_set1_ps(n.step[a])),
        )
    };
    let lo = [plane(&n.lo[0], 0), plane(&n.lo[1], 1), plane(&n.lo[2], 2)];
    let hi = [plane(&n.hi[0], 0), plane(&n.hi[1], 1), plane(&n.hi[2], 2)];
    wide::slab_avx(lo, hi, r, tmax)
}

/// The 8-wide BVH with quantized nodes ([`QNode`]), over items known by
/// index, with [`WideBvh8`]'s leaves, item order and guarantee: the tree
/// meshes are traced through.
#[derive(Clone, Debug, Default)]
pub struct QuantizedBvh8 {
    nodes: Vec<QNode>,
    items: Vec<u32>,
    kappa: f32,
}

impl QuantizedBvh8 {
    /// Builds the binary SAH tree ([`Bvh::build`]), collapses it into
    /// 8-wide nodes and quantizes them.
    #[must_use]
    pub fn build(items: &[BuildItem]) -> Self {
        Self::quantize(&WideBvh8::collapse(Bvh::build(items)))
    }

    /// The quantized form of `w`: node for node (a leaf of more than 255
    /// items split under a node of its own, appended).
    #[must_use]
    pub fn quantize(w: &WideBvh8) -> Self {
        let src = w.raw_nodes();
        let mut nodes: Vec<QNode> = super::pages::huge_vec(src.len() + src.len() / 8 + 1);
        nodes.resize(src.len(), QNode::EMPTY);
        for (i, n) in src.iter().enumerate() {
            let mut lanes: ArrayVec<(usize, Bounds3, u32, u32), 8> = ArrayVec::new();
            let mut boxes: ArrayVec<Bounds3, 8> = ArrayVec::new();
            for l in (0..8).filter(|&l| n.child_of(l) != EMPTY) {
                lanes.push((l, n.bounds_of(l), n.child_of(l), n.count_of(l)));
                boxes.push(n.bounds_of(l));
            }
            let (origin, step) = QNode::frame(&boxes);
            let mut q = QNode {
                origin,
                step,
                ..QNode::EMPTY
            };
            for (lane, b, child, count) in lanes {
                if count <= 255 {
                    q.set(lane, &b, child, count as u8);
                } else {
                    let at = split_leaf(&mut nodes, &b, child, count);
                    q.set(lane, &b, at, 0);
                }
            }
            nodes[i] = q;
        }
        QuantizedBvh8 {
            nodes,
            items: w.leaf_order().to_vec(),
            kappa: w.kappa(),
        }
    }

    /// The margin a ray adds to every box, as in the binary tree.
    fn ray_margin(&self, ray: &Ray) -> f32 {
        self.kappa * gamma(8) * 2.0 * ray.o.abs().max_element()
    }

    /// Visits the leaves whose boxes the ray may meet, nearest entry first,
    /// as [`WideBvh8::traverse_leaves_prefetching`] does.
    pub fn traverse_leaves_prefetching(
        &self,
        ray: &Ray,
        prefetch_leaf: impl Fn(usize, usize),
        visit: impl FnMut(usize, usize, f32) -> Option<f32>,
    ) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the processor has AVX2 (checked just above)
            unsafe { self.traverse_avx2(ray, prefetch_leaf, visit) };
            return;
        }
        let lanes = RayLanes::new(ray, self.ray_margin(ray));
        wide::traverse_nodes::<_, false>(&self.nodes, &lanes, ray.tmax, prefetch_leaf, visit);
    }

    /// The traversal compiled for AVX2, the nodes decoded and tested in
    /// 256-bit lanes; the caller's closures are compiled into it.
    ///
    /// # Safety
    /// The processor must have AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn traverse_avx2(
        &self,
        ray: &Ray,
        prefetch_leaf: impl Fn(usize, usize),
        visit: impl FnMut(usize, usize, f32) -> Option<f32>,
    ) {
        let lanes = RayLanes::new(ray, self.ray_margin(ray));
        wide::traverse_nodes::<_, true>(&self.nodes, &lanes, ray.tmax, prefetch_leaf, visit);
    }

    /// The items in leaf order ([`WideBvh8::leaf_order`]).
    #[must_use]
    pub fn leaf_order(&self) -> &[u32] {
        &self.items
    }

    /// Number of nodes.
    #[must_use]
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// Bytes of the nodes and the item order.
    #[must_use]
    pub fn memory_bytes(&self) -> usize {
        std::mem::size_of_val(self.nodes.as_slice()) + self.items.len() * 4
    }
}

/// Appends the node (or nodes) that split a leaf of `count > 255` items
/// from position `first`, each lane a run of at most 255 under box `b`;
/// returns the first one's index.
fn split_leaf(nodes: &mut Vec<QNode>, b: &Bounds3, first: u32, count: u32) -> u32 {
    let at = nodes.len() as u32;
    let (origin, step) = QNode::frame(std::slice::from_ref(b));
    nodes.push(QNode {
        origin,
        step,
        ..QNode::EMPTY
    });
    // eight lanes of up to 255 items; what is left goes under the last lane
    let mut pos = first;
    let end = first + count;
    for lane in 0..8 {
        let left = end - pos;
        if left == 0 {
            break;
        }
        if lane == 7 && left > 255 {
            let child = split_leaf(nodes, b, pos, left);
            nodes[at as usize].set(lane, b, child, 0);
            break;
        }
        let n = left.min(255);
        nodes[at as usize].set(lane, b, pos, n as u8);
        pos += n;
    }
    at
}

/// The lane test of a box through a quantized node: `b` in lane `lane %
/// 8` of a node of its own (with a second box, `other`, in another lane,
/// so that the frame is not `b`'s alone), the decoded box, and each lane
/// test's answer by name (the lane loop, and AVX2 where the processor has
/// it). For the property test that the decoded box holds `b` and that the
/// lanes answer as [`Bounds3::intersect_p`] does on it.
#[must_use]
pub fn quantized_lane_tests(
    b: &Bounds3,
    other: &Bounds3,
    lane: usize,
    ray: &Ray,
    margin: f32,
) -> (Bounds3, Vec<(&'static str, Option<f32>)>) {
    let lane = lane % 8;
    let (origin, step) = QNode::frame(&[*b, *other]);
    let mut n = QNode {
        origin,
        step,
        ..QNode::EMPTY
    };
    n.set(lane, b, 0, 1);
    n.set((lane + 1) % 8, other, 0, 1);
    let lanes = RayLanes::new(ray, margin);
    let answer = |(mask, near): (u32, [f32; 8])| (mask & (1 << lane) != 0).then_some(near[lane]);
    let mut out = vec![("lane loop", answer(n.test::<false>(&lanes, ray.tmax)))];
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the processor has AVX2 (checked just above)
        out.push(("AVX2", answer(unsafe { test_avx2(&n, &lanes, ray.tmax) })));
    }
    (n.decoded(lane), out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    /// Every decoded box holds its source box, on boxes near the origin,
    /// far from it, tiny, huge and flat.
    #[test]
    fn decoded_boxes_hold_their_boxes() {
        let cases = [
            (Vec3::ZERO, Vec3::ONE),
            (Vec3::splat(1e4), Vec3::splat(1e4 + 0.01)),
            (Vec3::splat(-3e38), Vec3::splat(3e38)),
            (Vec3::new(1e-30, 0.0, -1e-30), Vec3::new(2e-30, 0.0, 1e-30)),
            (Vec3::new(0.3, 0.7, 5.0), Vec3::new(0.3, 0.9, 5.0)),
        ];
        for (i, &(lo, hi)) in cases.iter().enumerate() {
            let b = Bounds3::new(lo, hi);
            let other = Bounds3::new(lo - (hi - lo).abs() * 3.0, lo);
            for bx in [b, other] {
                let (origin, step) = QNode::frame(&[b, other]);
                let mut n = QNode {
                    origin,
                    step,
                    ..QNode::EMPTY
                };
                n.set(2, &bx, 0, 1);
                let d = n.decoded(2);
                // a NaN plane (an axis reaching past f32::MAX) culls nothing
                let holds = (0..3).all(|a| {
                    (d.min[a] <= bx.min[a] || d.min[a].is_nan())
                        && (d.max[a] >= bx.max[a] || d.max[a].is_nan())
                });
                assert!(holds, "case {i}: {bx:?} decoded as {d:?}");
            }
        }
    }

    /// A box reaching infinity culls nothing on that axis: a ray along it
    /// meets the decoded box.
    #[test]
    fn infinite_boxes_cull_nothing() {
        let b = Bounds3::new(Vec3::new(0.0, 0.0, 0.0), Vec3::new(f32::INFINITY, 1.0, 1.0));
        let other = Bounds3::new(Vec3::ZERO, Vec3::ONE);
        let ray = Ray::new(Vec3::new(1e30, 0.5, 0.5), Vec3::new(0.0, 1.0, 0.0));
        let (_, answers) = quantized_lane_tests(&b, &other, 3, &ray, 0.0);
        for (name, a) in answers {
            assert!(a.is_some(), "{name}");
        }
    }

    /// A leaf of more items than a lane counts is split into runs that
    /// cover it once each.
    #[test]
    fn long_leaves_split_into_runs() {
        let b = Bounds3::new(Vec3::ZERO, Vec3::ONE);
        for count in [256u32, 2040, 2041, 5000] {
            let mut nodes = Vec::new();
            let at = split_leaf(&mut nodes, &b, 10, count);
            let mut runs = Vec::new();
            let mut stack = vec![at as usize];
            while let Some(i) = stack.pop() {
                for l in 0..8 {
                    let n = &nodes[i];
                    if n.child[l] == EMPTY {
                        continue;
                    }
                    if n.count[l] == 0 {
                        stack.push(n.child[l] as usize);
                    } else {
                        runs.push((n.child[l], u32::from(n.count[l])));
                    }
                }
            }
            runs.sort_unstable();
            let mut pos = 10;
            for (first, n) in runs {
                assert_eq!(first, pos, "{count}");
                pos += n;
            }
            assert_eq!(pos, 10 + count);
        }
    }
}
