//! A mesh leaf's triangles four to a pack, coordinate by coordinate, and
//! the watertight test's rejection step on all four at once.
//!
//! **The pack** holds four triangles' vertices in structure-of-arrays
//! form (`v[3·k + axis][lane]`: vertex `k`'s coordinate `axis` of the
//! triangle in `lane`) and each triangle's number in its mesh: 160 bytes,
//! what four 40-byte records of a vertex triple and a number take. A
//! leaf of `n` triangles takes `⌈n/4⌉` consecutive packs.
//!
//! **The rejection step** ([`keep`]) moves the four triangles into the
//! ray's sheared frame with the scalar test's own `f32` operations, in its
//! order (no fused multiply-add), takes the three edge functions
//! `p.x·q.y − p.y·q.x` in `f32`, each with a bound on its error against
//! the exact edge function (of the exact vertices in the exactly sheared
//! frame), and rejects a lane only when one edge function is certainly
//! positive and another certainly negative: then the exact triangle is
//! missed, so neither the watertight test (which decides every sign it
//! cannot make in `f32` exactly) nor the certified test hits it. Every lane
//! kept goes through the whole scalar test, which gives the answer; a test
//! checks on fans of triangles, where the signs are closest to 0, that no
//! lane either test hits is rejected.
//!
//! On x86-64 the four lanes are SSE2 (its baseline); elsewhere a loop over
//! the lanes runs the same operations.

use glam::Vec3;

/// Four triangles of a leaf, coordinate by coordinate, and their numbers
/// in the mesh (lanes beyond a leaf's last triangle repeat its first, and
/// callers mask them out).
#[derive(Clone, Copy, Debug)]
#[repr(C, align(32))]
pub(crate) struct TrianglePack {
    v: [[f32; 4]; 9],
    tri: [u32; 4],
}

impl TrianglePack {
    /// The pack of up to four triangles, each as its vertices and its
    /// number (at least one; lanes past the last repeat the first).
    pub(crate) fn new(tris: &[([Vec3; 3], u32)]) -> TrianglePack {
        let mut p = TrianglePack {
            v: [[0.0; 4]; 9],
            tri: [0; 4],
        };
        for lane in 0..4 {
            let (v, k) = tris.get(lane).or(tris.first()).copied().unwrap_or_default();
            for (j, vert) in v.iter().enumerate() {
                for axis in 0..3 {
                    p.v[3 * j + axis][lane] = vert[axis];
                }
            }
            p.tri[lane] = k;
        }
        p
    }

    /// The vertices of the triangle in `lane` (0 to 3).
    #[inline]
    pub(crate) fn vertices(&self, lane: usize) -> [Vec3; 3] {
        let v = |j: usize| {
            Vec3::new(
                self.v[3 * j][lane],
                self.v[3 * j + 1][lane],
                self.v[3 * j + 2][lane],
            )
        };
        [v(0), v(1), v(2)]
    }

    /// The mesh's number of the triangle in `lane`.
    #[inline]
    pub(crate) fn tri(&self, lane: usize) -> u32 {
        self.tri[lane]
    }
}

/// The watertight test's frame of a ray, as the rejection step uses it:
/// the axis each sheared coordinate comes from (`k`, `z` the direction's
/// largest component), the origin on those axes and the shear.
#[derive(Clone, Copy, Debug)]
pub(crate) struct PackFrame {
    pub(crate) k: [usize; 3],
    pub(crate) o: [f32; 3],
    pub(crate) sx: f32,
    pub(crate) sy: f32,
}

/// The relative bound of [`keep`] on an `f32` edge function's error
/// against the exact one, `2⁻¹⁹` (derived there).
const CERTAIN: f32 = 1.0 / (1u32 << 19) as f32;

/// The absolute part of that bound, `2⁻¹⁴⁰`, for products that round in
/// `f32`'s subnormal range.
const CERTAIN_ABS: f32 = f32::from_bits(1 << 9);

/// A bit per lane of `p` (of all four lanes: the caller masks out those
/// past its leaf's end) whose triangle the exact test may hit: every lane
/// but those whose exact edge functions (in the ray's exactly sheared
/// frame) certainly have both signs. The watertight and the certified
/// tests hit no triangle of a lane it rejects.
///
/// The edge functions are those of [`keep`], in `f32`, each with a bound
/// on its error. With `u = 2⁻²⁴`: a relative vertex coordinate `r = fl(p −
/// o)` errs by `u|r|`, the shear `fl(−dₓ/d_z)` by `u|sₓ|`, so the sheared
/// `x' = fl(rₓ + fl(sₓ r_z))` errs by at most `γ₄·X` with `X = |rₓ| +
/// |sₓ||r_z|` (likewise `Y`), and `|x'| ≤ X`. An edge function `x_b y_c −
/// y_b x_c` of such values then errs by at most `(2γ₄ + γ₄² + 2u(1 +
/// γ₄)²)(X_b Y_c + Y_b X_c)`, under `11u` of the sum: the bound `2⁻¹⁹`
/// of it (`32u`) covers it and the rounding of `X`, `Y` and the bound
/// themselves (a few `u` more), and `2⁻¹⁴⁰` covers the absolute rounding
/// of products in the subnormal range (each at most `2⁻¹⁵⁰`). An infinite
/// or `NaN` bound decides nothing, so the lane is kept. A lane is
/// rejected only when one edge function is above its bound and another
/// below minus its bound: then the exact ones have both signs, and the
/// exact triangle is missed.
#[inline]
pub(crate) fn keep(f: &PackFrame, p: &TrianglePack) -> u32 {
    match f.k[2] {
        0 => keep_axes::<1, 2, 0>(f, p),
        1 => keep_axes::<2, 0, 1>(f, p),
        _ => keep_axes::<0, 1, 2>(f, p),
    }
}

/// [`keep`] with the axes `KX, KY, KZ` (those of `f`) as constants, in
/// SSE2.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn keep_axes<const KX: usize, const KY: usize, const KZ: usize>(
    f: &PackFrame,
    p: &TrianglePack,
) -> u32 {
    use std::arch::x86_64::{
        __m128, _mm_add_ps, _mm_and_ps, _mm_andnot_ps, _mm_cmpgt_ps, _mm_cmplt_ps, _mm_load_ps,
        _mm_movemask_ps, _mm_mul_ps, _mm_or_ps, _mm_set1_ps, _mm_sub_ps, _mm_xor_ps,
    };
    // SAFETY: SSE2 is part of the x86-64 baseline; each load reads one of
    // the pack's rows, 16 bytes at a 16-byte-aligned address (the pack is
    // 32-byte aligned and its rows 16 bytes each).
    unsafe {
        let sign = _mm_set1_ps(-0.0);
        let abs = |x: __m128| _mm_andnot_ps(sign, x);
        let (ox, oy, oz) = (
            _mm_set1_ps(f.o[0]),
            _mm_set1_ps(f.o[1]),
            _mm_set1_ps(f.o[2]),
        );
        let (sx, sy) = (_mm_set1_ps(f.sx), _mm_set1_ps(f.sy));
        let (asx, asy) = (abs(sx), abs(sy));
        // vertex j in the sheared frame: the scalar test's `v − o`, then
        // `x + sx·z`, `y + sy·z`, and its X and Y
        let vert = |j: usize| -> [__m128; 4] {
            let x = _mm_sub_ps(_mm_load_ps(p.v[3 * j + KX].as_ptr()), ox);
            let y = _mm_sub_ps(_mm_load_ps(p.v[3 * j + KY].as_ptr()), oy);
            let z = _mm_sub_ps(_mm_load_ps(p.v[3 * j + KZ].as_ptr()), oz);
            let az = abs(z);
            let bx = _mm_add_ps(abs(x), _mm_mul_ps(asx, az));
            let by = _mm_add_ps(abs(y), _mm_mul_ps(asy, az));
            [
                _mm_add_ps(x, _mm_mul_ps(sx, z)),
                _mm_add_ps(y, _mm_mul_ps(sy, z)),
                bx,
                by,
            ]
        };
        let (a, b, c) = (vert(0), vert(1), vert(2));
        let (rel, abs_part) = (_mm_set1_ps(CERTAIN), _mm_set1_ps(CERTAIN_ABS));
        // each edge function: above its bound, and below minus it (an
        // infinite or NaN bound is neither, so the lane is kept)
        let edge = |p: [__m128; 4], q: [__m128; 4]| -> (__m128, __m128) {
            let e = _mm_sub_ps(_mm_mul_ps(p[0], q[1]), _mm_mul_ps(p[1], q[0]));
            let bound = _mm_add_ps(
                _mm_mul_ps(
                    rel,
                    _mm_add_ps(_mm_mul_ps(p[2], q[3]), _mm_mul_ps(p[3], q[2])),
                ),
                abs_part,
            );
            (
                _mm_cmpgt_ps(e, bound),
                _mm_cmplt_ps(e, _mm_xor_ps(bound, sign)),
            )
        };
        let (e0, e1, e2) = (edge(b, c), edge(c, a), edge(a, b));
        let pos = _mm_or_ps(_mm_or_ps(e0.0, e1.0), e2.0);
        let neg = _mm_or_ps(_mm_or_ps(e0.1, e1.1), e2.1);
        !(_mm_movemask_ps(_mm_and_ps(neg, pos)) as u32) & 0b1111
    }
}

/// [`keep`] with the axes as constants, a lane at a time: on other
/// targets than x86-64 (on it, the tests check the SSE2 lanes against it).
#[cfg_attr(target_arch = "x86_64", cfg(test))]
#[inline(always)]
fn keep_lanes<const KX: usize, const KY: usize, const KZ: usize>(
    f: &PackFrame,
    p: &TrianglePack,
) -> u32 {
    let mut keep = 0;
    for lane in 0..4 {
        let vert = |j: usize| {
            let x = p.v[3 * j + KX][lane] - f.o[0];
            let y = p.v[3 * j + KY][lane] - f.o[1];
            let z = p.v[3 * j + KZ][lane] - f.o[2];
            [
                x + f.sx * z,
                y + f.sy * z,
                x.abs() + f.sx.abs() * z.abs(),
                y.abs() + f.sy.abs() * z.abs(),
            ]
        };
        let (a, b, c) = (vert(0), vert(1), vert(2));
        let edge = |p: [f32; 4], q: [f32; 4]| {
            let e = p[0] * q[1] - p[1] * q[0];
            let bound = CERTAIN * (p[2] * q[3] + p[3] * q[2]) + CERTAIN_ABS;
            (e > bound, e < -bound)
        };
        let (e0, e1, e2) = (edge(b, c), edge(c, a), edge(a, b));
        let reject = (e0.0 || e1.0 || e2.0) && (e0.1 || e1.1 || e2.1);
        if !reject {
            keep |= 1 << lane;
        }
    }
    keep
}

/// [`keep`] on other targets: the lanes one by one.
#[cfg(not(target_arch = "x86_64"))]
#[inline(always)]
fn keep_axes<const KX: usize, const KY: usize, const KZ: usize>(
    f: &PackFrame,
    p: &TrianglePack,
) -> u32 {
    keep_lanes::<KX, KY, KZ>(f, p)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Ray;
    use crate::method::Method;
    use crate::numeric::Rng;
    use crate::shapes::mesh::triangle::{test, RayTest};

    /// Every triangle the watertight or the certified test hits is kept
    /// by the pack's rejection step, in whichever lane it is: on random
    /// triangles, on fans of four triangles around one vertex (rays
    /// through the vertex and along the shared edges, where the edge
    /// functions are closest to 0), at four scales and far from the
    /// origin. The SSE2 lanes answer as the lane loop of other targets
    /// does. Both hits and rejections are many (the check is not vacuous).
    #[test]
    fn a_pack_keeps_every_triangle_the_scalar_tests_hit() {
        let mut rng = Rng::new(11);
        let (mut hits, mut rejected, mut lanes) = (0, 0, 0);
        let mut certified_hits = 0;
        for case in 0..40_000 {
            let scale = [1.0, 1e-3, 1e4, 1e-19][case % 4];
            let far = if case % 5 == 0 { 1e5 } else { 0.0 };
            let c = Vec3::splat(far as f32);
            let v = |rng: &mut Rng| c + (rng.direction() * scale).as_vec3();
            let tris: Vec<[Vec3; 3]> = if case % 2 == 0 {
                (0..4)
                    .map(|_| [v(&mut rng), v(&mut rng), v(&mut rng)])
                    .collect()
            } else {
                // a fan: triangle k is (hub, rim k, rim k + 1)
                let hub = v(&mut rng);
                let rim: Vec<Vec3> = (0..5).map(|_| v(&mut rng)).collect();
                (0..4).map(|k| [hub, rim[k], rim[k + 1]]).collect()
            };
            let at = case / 7 % 4;
            let target = match case % 3 {
                0 => tris[at][0],
                1 => (tris[at][0] + tris[at][1]) * 0.5,
                _ => tris[at][0] * 0.3 + tris[at][1] * 0.3 + tris[at][2] * 0.4,
            };
            let o = target - (rng.direction() * 3.0 * scale).as_vec3();
            let Some(ray) = Some(Ray::new(o, target - o)).filter(|r| r.d != Vec3::ZERO) else {
                continue;
            };
            let (ray, _) = ray.unit_scaled();
            let with: Vec<([Vec3; 3], u32)> = (0..4).map(|k| (tris[k], k as u32)).collect();
            let pack = TrianglePack::new(&with);
            let tester = RayTest::new(&ray, Method::Watertight);
            let keep = tester.keep(&pack);
            let frame = tester.pack_frame().expect("the watertight test's frame");
            let by_lane = match frame.k[2] {
                0 => keep_lanes::<1, 2, 0>(&frame, &pack),
                1 => keep_lanes::<2, 0, 1>(&frame, &pack),
                _ => keep_lanes::<0, 1, 2>(&frame, &pack),
            };
            assert_eq!(keep, by_lane, "case {case}: the lanes differ from the loop");
            assert_eq!(
                RayTest::new(&ray, Method::Certified).keep(&pack),
                keep,
                "case {case}: the certified test's step differs"
            );
            for (lane, t) in tris.iter().enumerate() {
                assert_eq!(pack.vertices(lane), *t);
                assert_eq!(pack.tri(lane), lane as u32);
                lanes += 1;
                let kept = keep & (1 << lane) != 0;
                let hit = test(&ray, Method::Watertight, t[0], t[1], t[2]).is_some();
                assert!(!hit || kept, "case {case} lane {lane}: hit but rejected");
                let exact = test(&ray, Method::Certified, t[0], t[1], t[2]).is_some();
                assert!(
                    !exact || kept,
                    "case {case} lane {lane}: a certified hit rejected"
                );
                certified_hits += u32::from(exact);
                hits += u32::from(hit);
                rejected += u32::from(!kept);
            }
        }
        assert!(
            hits > 10_000 && certified_hits > 10_000 && rejected > 10_000,
            "{hits} watertight and {certified_hits} certified hits, {rejected} rejected of {lanes}"
        );
    }

    /// Lanes past the triangles given repeat the first, and a pack of one
    /// holds it in lane 0.
    #[test]
    fn short_packs_repeat_their_first_triangle() {
        let t = [Vec3::X, Vec3::Y, Vec3::Z];
        let p = TrianglePack::new(&[(t, 7)]);
        for lane in 0..4 {
            assert_eq!((p.vertices(lane), p.tri(lane)), (t, 7));
        }
    }
}
