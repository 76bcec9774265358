//! Four triangles at a time: the first step of the watertight test (the
//! vertices moved into the ray's sheared frame, the three edge functions
//! in `f64`, a miss when their signs differ), one SIMD lane per triangle.
//!
//! It only rejects. Each lane runs the scalar test's operations in the
//! scalar test's order (`f32` differences and shear with no fused
//! multiply-add, the edge functions' products and difference in `f64`),
//! so a lane rejects exactly the triangles the scalar test rejects at that
//! step; every triangle it keeps goes through the whole scalar test, which
//! gives the answer. The answers are therefore the scalar test's, bit for
//! bit, and a test checks it. On x86-64 the lanes are SSE2 (its baseline);
//! elsewhere, a loop over the lanes.

use glam::Vec3;

use crate::geometry::Ray;

/// Four triangles' vertices, coordinate by coordinate: `v[3·k + axis][lane]`
/// is vertex `k`'s coordinate `axis` in triangle `lane`.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(16))]
pub struct TrianglePack {
    v: [[f32; 4]; 9],
}

impl TrianglePack {
    /// Up to four triangles (the lanes beyond them are unused: callers mask
    /// them out).
    #[must_use]
    pub fn new(tris: &[[Vec3; 3]]) -> TrianglePack {
        let mut v = [[0.0f32; 4]; 9];
        for (lane, t) in tris.iter().take(4).enumerate() {
            for k in 0..3 {
                for axis in 0..3 {
                    v[3 * k + axis][lane] = t[k][axis];
                }
            }
        }
        TrianglePack { v }
    }
}

/// The ray as the watertight test's first step uses it: the axes permuted
/// so that `z` is the direction's largest component, the shear, the origin.
#[derive(Clone, Copy, Debug)]
pub struct ShearedRay {
    k: [usize; 3],
    o: [f32; 3],
    sx: f32,
    sy: f32,
}

impl ShearedRay {
    /// The frame of `ray` (whose direction the mesh search has scaled, as
    /// for the scalar test).
    #[must_use]
    pub fn new(ray: &Ray) -> ShearedRay {
        let ad = ray.d.abs();
        let kz = if ad.x > ad.y && ad.x > ad.z {
            0
        } else if ad.y > ad.z {
            1
        } else {
            2
        };
        let kx = (kz + 1) % 3;
        let ky = (kx + 1) % 3;
        let (dx, dy, dz) = (ray.d[kx], ray.d[ky], ray.d[kz]);
        ShearedRay {
            k: [kx, ky, kz],
            o: [ray.o[kx], ray.o[ky], ray.o[kz]],
            sx: -dx / dz,
            sy: -dy / dz,
        }
    }

    /// A bit per lane (of the first `n`) that the scalar watertight test
    /// does not reject at its edge-function step: the triangles left to
    /// test.
    #[must_use]
    pub fn keep(&self, p: &TrianglePack, n: usize) -> u32 {
        let valid = if n >= 4 { 0b1111 } else { (1u32 << n) - 1 };
        self.keep_lanes(p) & valid
    }

    #[cfg(target_arch = "x86_64")]
    #[inline]
    fn keep_lanes(&self, p: &TrianglePack) -> u32 {
        use std::arch::x86_64::{
            __m128, __m128d, _mm_add_ps, _mm_and_pd, _mm_cmpgt_pd, _mm_cmplt_pd, _mm_cvtps_pd,
            _mm_load_ps, _mm_movehl_ps, _mm_movemask_pd, _mm_mul_pd, _mm_mul_ps, _mm_or_pd,
            _mm_set1_ps, _mm_setzero_pd, _mm_sub_pd, _mm_sub_ps,
        };
        /// Two lanes' edge functions from the sheared `(x, y)` of the three
        /// vertices: a bit per lane whose signs do not differ.
        #[inline(always)]
        fn keep2(a: (__m128d, __m128d), b: (__m128d, __m128d), c: (__m128d, __m128d)) -> u32 {
            // SAFETY: SSE2 is part of the x86-64 baseline.
            unsafe {
                let f = |p: (__m128d, __m128d), q: (__m128d, __m128d)| {
                    _mm_sub_pd(_mm_mul_pd(p.0, q.1), _mm_mul_pd(p.1, q.0))
                };
                let (e0, e1, e2) = (f(b, c), f(c, a), f(a, b));
                let z = _mm_setzero_pd();
                let neg = _mm_or_pd(
                    _mm_or_pd(_mm_cmplt_pd(e0, z), _mm_cmplt_pd(e1, z)),
                    _mm_cmplt_pd(e2, z),
                );
                let pos = _mm_or_pd(
                    _mm_or_pd(_mm_cmpgt_pd(e0, z), _mm_cmpgt_pd(e1, z)),
                    _mm_cmpgt_pd(e2, z),
                );
                !(_mm_movemask_pd(_mm_and_pd(neg, pos)) as u32) & 0b11
            }
        }
        // SAFETY: SSE2 is part of the x86-64 baseline; the loads read the
        // pack's 16-byte-aligned rows (the pack is 16-byte aligned, each
        // row 16 bytes).
        unsafe {
            let [kx, ky, kz] = self.k;
            let (ox, oy, oz) = (
                _mm_set1_ps(self.o[0]),
                _mm_set1_ps(self.o[1]),
                _mm_set1_ps(self.o[2]),
            );
            let (sx, sy) = (_mm_set1_ps(self.sx), _mm_set1_ps(self.sy));
            // vertex k in the sheared frame: x + sx·z, y + sy·z
            let vert = |k: usize| -> (__m128, __m128) {
                let x = _mm_sub_ps(_mm_load_ps(p.v[3 * k + kx].as_ptr()), ox);
                let y = _mm_sub_ps(_mm_load_ps(p.v[3 * k + ky].as_ptr()), oy);
                let z = _mm_sub_ps(_mm_load_ps(p.v[3 * k + kz].as_ptr()), oz);
                (
                    _mm_add_ps(x, _mm_mul_ps(sx, z)),
                    _mm_add_ps(y, _mm_mul_ps(sy, z)),
                )
            };
            let (a, b, c) = (vert(0), vert(1), vert(2));
            // the lanes in f64, two at a time
            let lo = |x: __m128| _mm_cvtps_pd(x);
            let hi = |x: __m128| _mm_cvtps_pd(_mm_movehl_ps(x, x));
            let keep_lo = keep2((lo(a.0), lo(a.1)), (lo(b.0), lo(b.1)), (lo(c.0), lo(c.1)));
            let keep_hi = keep2((hi(a.0), hi(a.1)), (hi(b.0), hi(b.1)), (hi(c.0), hi(c.1)));
            keep_lo | keep_hi << 2
        }
    }

    #[cfg(not(target_arch = "x86_64"))]
    #[inline]
    fn keep_lanes(&self, p: &TrianglePack) -> u32 {
        let [kx, ky, kz] = self.k;
        let mut keep = 0;
        for lane in 0..4 {
            let vert = |k: usize| {
                let x = p.v[3 * k + kx][lane] - self.o[0];
                let y = p.v[3 * k + ky][lane] - self.o[1];
                let z = p.v[3 * k + kz][lane] - self.o[2];
                (f64::from(x + self.sx * z), f64::from(y + self.sy * z))
            };
            let (a, b, c) = (vert(0), vert(1), vert(2));
            let f = |p: (f64, f64), q: (f64, f64)| p.0 * q.1 - p.1 * q.0;
            let (e0, e1, e2) = (f(b, c), f(c, a), f(a, b));
            let reject = (e0 < 0.0 || e1 < 0.0 || e2 < 0.0) && (e0 > 0.0 || e1 > 0.0 || e2 > 0.0);
            if !reject {
                keep |= 1 << lane;
            }
        }
        keep
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::method::Method;
    use crate::shapes::triangle::test;
    use crate::verify::catalog::Rng;

    /// Every triangle the scalar watertight test hits is kept by its pack,
    /// whichever lane it is in: on random triangles, on the four triangles
    /// of a fan around one vertex (rays through the vertex and along the
    /// shared edges, where the signs are closest to 0) and far from the
    /// origin. Both hits and rejections are many (the check is not vacuous).
    #[test]
    fn a_pack_keeps_every_triangle_the_scalar_test_hits() {
        let mut rng = Rng::new(11);
        let (mut hits, mut rejected, mut lanes) = (0, 0, 0);
        for case in 0..20_000 {
            let scale = [1.0, 1e-3, 1e4][case % 3];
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
            let n = 1 + case % 4;
            let target = match case % 4 {
                0 => tris[0][0],
                1 => (tris[0][0] + tris[0][1]) * 0.5,
                _ => tris[case % n][0] * 0.3 + tris[case % n][1] * 0.3 + tris[case % n][2] * 0.4,
            };
            let o = target - (rng.direction() * 3.0 * scale).as_vec3();
            let ray = Ray::new(o, target - o);
            let (ray, _) = ray.unit_scaled();
            let pack = TrianglePack::new(&tris[..n]);
            let keep = ShearedRay::new(&ray).keep(&pack, n);
            assert_eq!(keep >> n, 0, "a lane beyond the triangles was kept");
            for (lane, t) in tris[..n].iter().enumerate() {
                lanes += 1;
                let hit = test(&ray, Method::Watertight, t[0], t[1], t[2]).is_some();
                let kept = keep & (1 << lane) != 0;
                assert!(!hit || kept, "case {case} lane {lane}: hit but rejected");
                hits += u32::from(hit);
                rejected += u32::from(!kept);
            }
        }
        eprintln!("{hits} hits, {rejected} rejected of {lanes} lanes");
        assert!(
            hits > 5_000 && rejected > 5_000,
            "{hits} hits, {rejected} rejected of {lanes}"
        );
    }
}
