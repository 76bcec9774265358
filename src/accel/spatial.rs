//! Spatial splits for a mesh's tree (the SBVH of Stich, Friedrich and
//! Dietrich, 2009), an option ([`Splits::Spatial`]): where the two sides of
//! the best object split overlap, a split plane may also cut triangles,
//! each side keeping a reference to the part of the triangle on its side,
//! in a box of that part alone. A long thin triangle across a mesh then no
//! longer makes every box it shares large.
//!
//! **The boxes stay conservative.** A reference's box must hold the part
//! of its triangle in the region of space its node stands for, grown by
//! the margin every triangle box has ([`super::Bvh::build`]'s
//! `γ₈·magnitude`), so that the traversal's guarantee holds unchanged. The
//! box of a part cut from a triangle by the planes `lo ≤ x_a ≤ hi` is the
//! box of the vertices between the planes and of the points where the
//! edges cross them (`part_box`). A crossing point is computed in `f64`
//! from the `f32` vertices, and each of its coordinates is widened by a
//! bound on that computation's error (derived at `crossing_error`) and
//! rounded outward to `f32`; its coordinate on the axis is the plane's,
//! exactly. The new box is that box grown by the margin and cut to the
//! reference's old box, both of which hold the part, so it holds it too. A
//! test checks every box against the part's corners in exact rationals.
//!
//! **Which tests it holds for.** The guarantee is that a box holds every
//! point where the watertight or the certified test can report a hit
//! (the triangle, within the margin): those two answer through a
//! spatial-split tree exactly as through the object-split one, and as the
//! triangles tested one by one (tests in `lazy.rs` and tests/meshes.rs).
//! A method whose own `t` error exceeds the margin (Möller–Trumbore and the
//! others, at grazing angles or far from the origin) reports hits off its
//! triangle; a smaller box can then be entered after a hit that error put
//! earlier, and that method's nearest hit can change, as a different tree
//! can change it anyway.
//!
//! **What it costs.** At most [`BUDGET`] more references than triangles,
//! the budget a split leaves shared between its two sides in proportion to
//! their references (so that the first subtrees built do not spend it
//! all); a spatial split is tried only where the object split's sides
//! overlap by more than [`ALPHA`] of the root's surface area, on the
//! node's longest axis, and taken where its SAH cost is lower. The bins'
//! part boxes that choose the plane are estimates (rounded to nearest);
//! the boxes a split keeps are the conservative ones above. No reference
//! is "unsplit" (Stich et al.'s last step). A triangle in two leaves is
//! tested in both; its answer is the same each time, and the nearest-hit
//! search keeps one. Measured in docs/benchmarks.md (`cargo run --release
//! --example spatial_splits`). With the feature `parallel`, the two sides
//! of a large split are built on two threads, into the same tree.

use glam::{Vec3, Vec3A};

use super::{
    blocks, partition_buckets, sah_buckets, Bvh, LaneBox, Node, PrimRef, COUNT_MASK, MAX_DEPTH,
};
use crate::geometry::bounds::gamma;
use crate::geometry::Bounds3;
use crate::numeric::f32_up;

/// How a mesh's tree is built.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Splits {
    /// Object splits only: each triangle in one leaf (the default).
    #[default]
    Object,
    /// Object splits and spatial splits, which may put a triangle in
    /// several leaves, each holding the box of its part there.
    Spatial,
}

/// Spatial splits are tried where the object split's two sides overlap by
/// more than this share of the root's surface area (Stich et al.'s `α`).
pub const ALPHA: f32 = 1e-5;

/// References allowed beyond the triangle count, as a share of it.
pub const BUDGET: f64 = 0.3;

/// Planes a spatial split chooses among: the bins' boundaries.
const BINS: usize = 16;

/// The binary tree over `tris` (a mesh's triangles by number) with object
/// and spatial splits, leaves of at most `max_leaf` references where a
/// split is cheaper. Its leaf order may name a triangle more than once.
#[must_use]
pub(crate) fn build(tris: &[[Vec3; 3]], max_leaf: usize) -> Bvh {
    let max_leaf = max_leaf.max(1);
    let refs: Vec<PrimRef> = tris
        .iter()
        .enumerate()
        .map(|(k, t)| {
            let b = Bounds3::new(t[0], t[1]).union_point(t[2]);
            let b = b.expand(margin(t));
            PrimRef {
                lo: b.min.into(),
                hi: b.max.into(),
                item: k as u32,
            }
        })
        .collect();
    let mut b = Builder {
        tris,
        max_leaf,
        root_area: 0.0,
        nodes: Vec::with_capacity(2 * tris.len()),
        order: Vec::with_capacity(tris.len()),
    };
    if !refs.is_empty() {
        b.root_area = bounds_of(&refs).0.surface_area();
        let budget = (tris.len() as f64 * BUDGET) as usize;
        b.subtree(refs, 0, budget);
    }
    Bvh {
        nodes: b.nodes,
        items: b.order,
        kappa: 1.0,
    }
}

/// The margin of a triangle's box, as the object build grows it
/// (condition 1: a mesh's triangles are tested in world space).
fn margin(t: &[Vec3; 3]) -> f32 {
    let b = Bounds3::new(t[0], t[1]).union_point(t[2]);
    gamma(8) * b.magnitude()
}

/// The box of `refs` and the box of their centroids.
fn bounds_of(refs: &[PrimRef]) -> (Bounds3, Bounds3) {
    let (b, c) = super::boxes_of(refs);
    (b.bounds(), c.bounds())
}

struct Builder<'a> {
    tris: &'a [[Vec3; 3]],
    max_leaf: usize,
    root_area: f32,
    nodes: Vec<Node>,
    order: Vec<u32>,
}

/// A spatial split's plane and cost.
struct Plane {
    axis: usize,
    at: f32,
    cost: f32,
}

impl Builder<'_> {
    /// Appends the subtree over `refs`, as [`super::Bvh::build`]'s: an
    /// interior node's first child follows it, its second at `offset`. The
    /// subtree may add `budget` references; what a split leaves of it is
    /// shared between the two sides in proportion to their references.
    fn subtree(&mut self, mut refs: Vec<PrimRef>, depth: usize, budget: usize) {
        let (bounds, cb) = bounds_of(&refs);
        let n = refs.len();
        let leaf = |me: &mut Self, refs: &[PrimRef]| {
            me.nodes.push(Node {
                bounds,
                offset: me.order.len() as u32,
                meta: (refs.len() as u32).min(COUNT_MASK),
            });
            me.order.extend(refs.iter().map(|r| r.item));
        };
        if n <= self.max_leaf || depth >= MAX_DEPTH {
            return leaf(self, &refs);
        }
        let ext = cb.diagonal();
        let axis = if ext.x >= ext.y && ext.x >= ext.z {
            0
        } else if ext.y >= ext.z {
            1
        } else {
            2
        };
        let object =
            (ext[axis] > 0.0).then(|| sah_buckets(&refs, axis, &cb, &bounds, self.max_leaf));
        let overlap = object.map_or(f32::INFINITY, |o| {
            let (lo, hi) = (o.left.lo.max(o.right.lo), o.left.hi.min(o.right.hi));
            if lo.cmple(hi).all() {
                LaneBox { lo, hi }.surface_area()
            } else {
                0.0
            }
        });
        let spatial = (budget > 0 && overlap > ALPHA * self.root_area)
            .then(|| self.best_plane(&refs, &bounds, budget))
            .flatten();
        let object_cost = object
            .filter(|o| o.split > 0)
            .map_or(f32::INFINITY, |o| o.cost);
        let best = spatial
            .as_ref()
            .map_or(object_cost, |p| p.cost.min(object_cost));
        if !best.is_finite() || (n <= 2 * self.max_leaf && best >= blocks(n, self.max_leaf)) {
            return leaf(self, &refs);
        }
        let (left, right) = match spatial {
            Some(p) if p.cost < object_cost => self.cut(refs, &p),
            _ => {
                let split = object.map_or(0, |o| o.split);
                let (mid, _, _) = partition_buckets(&mut refs, axis, &cb, split);
                let right = refs.split_off(mid);
                (refs, right)
            }
        };
        if left.is_empty() || right.is_empty() {
            let mut all = left;
            all.extend(right);
            return leaf(self, &all);
        }
        let index = self.nodes.len();
        self.nodes.push(Node {
            bounds,
            offset: 0,
            meta: (axis as u32) << 30,
        });
        let left_over = budget.saturating_sub(left.len() + right.len() - n);
        let to_left =
            (left_over as f64 * left.len() as f64 / (left.len() + right.len()) as f64) as usize;
        let to_right = left_over - to_left;
        if super::parallel_split(left.len() + right.len(), depth) {
            // both sides on their own builders (two threads), then their
            // nodes and leaf order appended, renumbered, in the same layout
            let (mut a, mut b) = (self.empty(), self.empty());
            super::both(
                || a.subtree(left, depth + 1, to_left),
                || b.subtree(right, depth + 1, to_right),
            );
            self.append(a);
            let second = self.nodes.len();
            self.append(b);
            self.nodes[index].offset = second as u32;
        } else {
            self.subtree(left, depth + 1, to_left);
            let second = self.nodes.len();
            self.subtree(right, depth + 1, to_right);
            self.nodes[index].offset = second as u32;
        }
    }

    /// A builder for a subtree of this one's, with no nodes yet.
    fn empty(&self) -> Self {
        Builder {
            tris: self.tris,
            max_leaf: self.max_leaf,
            root_area: self.root_area,
            nodes: Vec::new(),
            order: Vec::new(),
        }
    }

    /// Appends the subtree `sub` built: its interior nodes' second children
    /// and its leaves' first positions moved past what is here already.
    fn append(&mut self, sub: Self) {
        let (base, at) = (self.nodes.len() as u32, self.order.len() as u32);
        self.nodes.extend(sub.nodes.into_iter().map(|n| Node {
            offset: n.offset + if n.count() > 0 { at } else { base },
            ..n
        }));
        self.order.extend(sub.order);
    }

    /// The cheapest of the bin boundaries of `bounds` on its longest axis, as
    /// a spatial split (`None` where none has references on both sides or
    /// `budget` cannot pay for the references it would cut). The parts' boxes
    /// in the bins are estimates ([`part_box`] without its outward rounding):
    /// the split itself computes the boxes it keeps.
    fn best_plane(&self, refs: &[PrimRef], bounds: &Bounds3, budget: usize) -> Option<Plane> {
        let total_area = bounds.surface_area().max(f32::MIN_POSITIVE);
        let mut best: Option<Plane> = None;
        let d = bounds.diagonal();
        let longest = if d.x >= d.y && d.x >= d.z {
            0
        } else if d.y >= d.z {
            1
        } else {
            2
        };
        for axis in [longest] {
            let (lo, hi) = (bounds.min[axis], bounds.max[axis]);
            if !(hi > lo) {
                continue;
            }
            let width = (hi - lo) / BINS as f32;
            let plane = |k: usize| if k == BINS { hi } else { lo + width * k as f32 };
            let bin = |x: f32| (((x - lo) / width) as usize).min(BINS - 1);
            let mut boxes = [LaneBox::EMPTY; BINS];
            let (mut enter, mut exit) = ([0usize; BINS], [0usize; BINS]);
            for r in refs {
                let (first, last) = (bin(r.lo[axis]), bin(r.hi[axis]));
                enter[first] += 1;
                exit[last] += 1;
                if first == last {
                    // in one bin: its box is its part there
                    boxes[first].grow(r.lo, r.hi);
                    continue;
                }
                for (k, b) in boxes.iter_mut().enumerate().take(last + 1).skip(first) {
                    let (a, z) = (plane(k).max(r.lo[axis]), plane(k + 1).min(r.hi[axis]));
                    if let Some(part) = self.part::<false>(r, axis, a, z) {
                        b.grow(part.lo, part.hi);
                    }
                }
            }
            let mut below = [(LaneBox::EMPTY, 0usize); BINS];
            let mut acc = (LaneBox::EMPTY, 0);
            for k in 0..BINS {
                acc = (acc.0.union(boxes[k]), acc.1 + enter[k]);
                below[k] = acc;
            }
            let mut above = (LaneBox::EMPTY, 0);
            for k in (1..BINS).rev() {
                above = (above.0.union(boxes[k]), above.1 + exit[k]);
                let ((b0, c0), (b1, c1)) = (below[k - 1], above);
                if c0 == 0 || c1 == 0 || c0 + c1 - refs.len() > budget {
                    continue;
                }
                let cost = 0.125
                    + (blocks(c0, self.max_leaf) * b0.surface_area()
                        + blocks(c1, self.max_leaf) * b1.surface_area())
                        / total_area;
                if best.as_ref().is_none_or(|p| cost < p.cost) {
                    best = Some(Plane {
                        axis,
                        at: plane(k),
                        cost,
                    });
                }
            }
        }
        best
    }

    /// The references of `refs` on each side of the plane `p`, those it
    /// cuts in two, each part in its own box ([`Builder::part`]).
    fn cut(&self, refs: Vec<PrimRef>, p: &Plane) -> (Vec<PrimRef>, Vec<PrimRef>) {
        let (mut left, mut right) = (Vec::new(), Vec::new());
        let a = p.axis;
        for r in refs {
            if r.hi[a] <= p.at {
                left.push(r);
            } else if r.lo[a] >= p.at {
                right.push(r);
            } else {
                let l = self.part::<true>(&r, a, r.lo[a], p.at);
                let h = self.part::<true>(&r, a, p.at, r.hi[a]);
                match (l, h) {
                    (Some(l), Some(h)) => {
                        left.push(l);
                        right.push(h);
                    }
                    (Some(l), None) => left.push(l),
                    (None, Some(h)) => right.push(h),
                    // a triangle between the planes is in one part or the
                    // other; kept whole on the left if rounding lost both
                    (None, None) => left.push(r),
                }
            }
        }
        (left, right)
    }

    /// The reference to the part of `r`'s triangle with `lo ≤ x_axis ≤ hi`:
    /// [`part_box`] (outward when `OUTWARD`) grown by the margin, cut to
    /// `r`'s box; `None` where the triangle has no point between the planes.
    fn part<const OUTWARD: bool>(
        &self,
        r: &PrimRef,
        axis: usize,
        lo: f32,
        hi: f32,
    ) -> Option<PrimRef> {
        let t = &self.tris[r.item as usize];
        let b = part_box::<OUTWARD>(t, axis, lo, hi)?.expand(margin(t));
        let (lo3, hi3) = (Vec3A::from(b.min).max(r.lo), Vec3A::from(b.max).min(r.hi));
        lo3.cmple(hi3).all().then_some(PrimRef {
            lo: lo3,
            hi: hi3,
            item: r.item,
        })
    }
}

/// A bound on the error of a crossing point's coordinate `i` as
/// [`part_box`] computes it in `f64` from the `f32` coordinates `p_i`, `q_i`
/// of the edge's ends: `2⁻⁴⁸·(|p_i| + |q_i|)`.
///
/// The point is `p_i + s·(q_i − p_i)` with `s = (c − p_a)/(q_a − p_a)`,
/// exactly in `(0, 1)`. Each difference, the quotient, the product and the
/// sum is rounded once to nearest (`u = 2⁻⁵³`; values of `f32` inputs can
/// neither overflow nor underflow `f64` here): the computed `s` is within
/// `(3u + O(u²))·s` of the exact one, so the product is within `(5u +
/// O(u²))·|q_i − p_i|` of `s·(q_i − p_i)`, and the sum, whose exact value
/// lies between `p_i` and `q_i`, adds at most `u·(|p_i| + |q_i|)(1 + 5u)`.
/// The error is therefore under `6u·(|p_i| + |q_i|) + O(u²)`, less than a
/// fifth of the bound.
fn crossing_error(p: f64, q: f64) -> f64 {
    2f64.powi(-48) * (p.abs() + q.abs())
}

/// The box of the part of triangle `t` with `lo ≤ x_axis ≤ hi` (`None`
/// when there is none): the vertices between the planes and the edges'
/// crossings of them, each crossing widened by [`crossing_error`] and
/// rounded outward to `f32` when `OUTWARD` (the boxes a split keeps), to
/// nearest otherwise (the estimates that choose the plane).
pub(crate) fn part_box<const OUTWARD: bool>(
    t: &[Vec3; 3],
    axis: usize,
    lo: f32,
    hi: f32,
) -> Option<Bounds3> {
    let mut b = LaneBox::EMPTY;
    let mut any = false;
    for (j, &p) in t.iter().enumerate() {
        if (lo..=hi).contains(&p[axis]) {
            b.grow(p.into(), p.into());
            any = true;
        }
        let q = t[(j + 1) % 3];
        for c in [lo, hi] {
            let (dp, dq) = (
                f64::from(p[axis]) - f64::from(c),
                f64::from(q[axis]) - f64::from(c),
            );
            if !(dp < 0.0 && dq > 0.0 || dp > 0.0 && dq < 0.0) {
                continue;
            }
            let s = (f64::from(c) - f64::from(p[axis])) / (f64::from(q[axis]) - f64::from(p[axis]));
            let (mut x_lo, mut x_hi) = (Vec3A::ZERO, Vec3A::ZERO);
            for i in 0..3 {
                if i == axis {
                    x_lo[i] = c;
                    x_hi[i] = c;
                    continue;
                }
                let (pi, qi) = (f64::from(p[i]), f64::from(q[i]));
                let x = pi + s * (qi - pi);
                if !OUTWARD {
                    x_lo[i] = x as f32;
                    x_hi[i] = x_lo[i];
                    continue;
                }
                let e = crossing_error(pi, qi);
                x_lo[i] = -f32_up(-(x - e));
                x_hi[i] = f32_up(x + e);
            }
            b.grow(x_lo, x_hi);
            any = true;
        }
    }
    any.then(|| b.bounds())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numeric::Rng;
    use rug::Rational;

    fn q(x: f32) -> Rational {
        Rational::from_f32(x).unwrap_or_default()
    }

    /// The corners of the part of `t` between the planes, exactly: the
    /// vertices between them and the edges' crossings.
    fn exact_corners(t: &[Vec3; 3], axis: usize, lo: f32, hi: f32) -> Vec<[Rational; 3]> {
        let mut out = Vec::new();
        for j in 0..3 {
            let (p, r) = (t[j], t[(j + 1) % 3]);
            if (lo..=hi).contains(&p[axis]) {
                out.push([q(p.x), q(p.y), q(p.z)]);
            }
            for c in [lo, hi] {
                let (dp, dr) = (q(p[axis]) - q(c), q(r[axis]) - q(c));
                if !(dp < 0 && dr > 0 || dp > 0 && dr < 0) {
                    continue;
                }
                let s = (q(c) - q(p[axis])) / (q(r[axis]) - q(p[axis]));
                out.push([0, 1, 2].map(|i| q(p[i]) + s.clone() * (q(r[i]) - q(p[i]))));
            }
        }
        out
    }

    /// Every box [`part_box`] gives holds the exact part, corner by corner
    /// in rationals, on triangles at many scales and far from the origin,
    /// long and thin ones among them, cut by planes through them; and it
    /// is tight, within two `f32` ulps of the exact box on each side where
    /// the crossing's coordinate is the size of its edge's ends (the
    /// check is not vacuous: crossings are many).
    #[test]
    fn a_parts_box_holds_the_exact_part() {
        let mut rng = Rng::new(3);
        let (mut crossings, mut tight) = (0, 0);
        for case in 0..20_000 {
            let scale = [1.0, 1e-4, 3e3, 1e-30][case % 4];
            let far = [0.0, 1e5][case / 4 % 2];
            let c = Vec3::splat(far as f32);
            let mut v = |stretch: f64| c + (rng.direction() * scale * stretch).as_vec3();
            let t = if case % 3 == 0 {
                // long and thin
                let a = v(1.0);
                let d = v(40.0) - c;
                [a, a + d, a + d * 0.5 + (v(0.01) - c)]
            } else {
                [v(1.0), v(1.0), v(1.0)]
            };
            let axis = case % 3;
            let (tlo, thi) = (
                t.iter().map(|p| p[axis]).fold(f32::INFINITY, f32::min),
                t.iter().map(|p| p[axis]).fold(f32::NEG_INFINITY, f32::max),
            );
            let at = |u: f64| tlo + (thi - tlo) * u as f32;
            let (a, b) = (at(rng.unit()), at(rng.unit()));
            let (lo, hi) = if case % 5 == 0 {
                (tlo, a)
            } else {
                (a.min(b), a.max(b))
            };
            let corners = exact_corners(&t, axis, lo, hi);
            let Some(bx) = part_box::<true>(&t, axis, lo, hi) else {
                assert!(corners.is_empty(), "case {case}: no box for a part");
                continue;
            };
            assert!(!corners.is_empty(), "case {case}: a box for no part");
            for k in &corners {
                for (i, x) in k.iter().enumerate() {
                    assert!(
                        q(bx.min[i]) <= *x && *x <= q(bx.max[i]),
                        "case {case}: corner outside on axis {i}: {bx:?} {t:?} {lo} {hi}"
                    );
                }
            }
            crossings += corners.len();
            // tightness: the box's sides against the exact extremes
            for i in 0..3 {
                let min = corners.iter().map(|k| &k[i]).min().cloned();
                let max = corners.iter().map(|k| &k[i]).max().cloned();
                if let (Some(min), Some(max)) = (min, max) {
                    let ulps = |x: f32, e: &Rational| crate::numeric::ulps_between(x, e.to_f32());
                    if ulps(bx.min[i], &min) <= 2 && ulps(bx.max[i], &max) <= 2 {
                        tight += 1;
                    }
                }
            }
        }
        assert!(crossings > 20_000, "{crossings} corners");
        assert!(tight >= 59_400, "{tight} of 60,000 sides tight");
    }
}
