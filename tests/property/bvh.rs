//! The BVH never loses a hit.
//!
//! Two claims, tested separately: the conservative slab test never rejects a
//! box that the exact slab test (in rationals) accepts; and traversal gives
//! the same answer as testing every primitive. For far origins the second
//! holds for every hit whose point lies in its shape's (grown) box: a root
//! that a method computes kilometres off the surface is that method's error,
//! measured by the report, not the traversal's.

use glam::Vec3;
use proptest::prelude::*;
use rug::Rational;
use ulpray::geometry::{Bounds3, Ray};
use ulpray::scene::{default_scene, Scene};
use ulpray::Method;

/// Rays from anywhere within 30 units aimed into the scene's middle.
fn random() -> impl Strategy<Value = Ray> {
    (
        prop::array::uniform3(-30.0f32..30.0),
        prop::array::uniform3(-4.0f32..4.0),
    )
        .prop_filter_map("zero direction", |(o, t)| {
            let (o, t) = (Vec3::from(o), Vec3::from(t) + Vec3::new(0.0, 1.0, 1.5));
            (o != t).then(|| Ray::new(o, t - o))
        })
}

/// Origins 10³ to 10⁶ units away.
fn far_origin() -> impl Strategy<Value = Ray> {
    (
        prop::array::uniform3(-1.0f32..1.0),
        3.0f32..6.0,
        prop::array::uniform3(-3.0f32..3.0),
    )
        .prop_filter_map("zero direction", |(u, e, t)| {
            let o = Vec3::from(u).try_normalize()? * 10f32.powf(e);
            Some(Ray::new(o, Vec3::from(t) + Vec3::new(0.0, 1.0, 1.5) - o))
        })
}

/// Rays that graze a box: through points on its faces, edges and corners,
/// along directions with zero and tiny components.
fn grazing_box() -> impl Strategy<Value = (Bounds3, Ray)> {
    let coord = prop_oneof![
        -3.0f32..3.0,
        Just(0.0f32),
        Just(-0.0f32),
        Just(1e-30f32),
        Just(-1e-30f32)
    ];
    (
        prop::array::uniform3(-2.0f32..2.0),
        prop::array::uniform3(0.01f32..2.0),
        prop::array::uniform3(prop::sample::select(vec![0.0f32, 0.5, 1.0])),
        prop::array::uniform3(coord),
        1.0f32..50.0,
    )
        .prop_filter_map("zero direction", |(lo, ext, on, dir, back)| {
            let (lo, ext) = (Vec3::from(lo), Vec3::from(ext));
            let b = Bounds3::new(lo, lo + ext);
            let target = lo + ext * Vec3::from(on);
            let d = Vec3::from(dir);
            if d == Vec3::ZERO || !d.is_finite() {
                return None;
            }
            Some((b, Ray::new(target - d * back, d)))
        })
}

fn rational(x: f32) -> Rational {
    Rational::from_f32(x).expect("finite")
}

/// The slab test in exact arithmetic: does the ray meet the closed box for
/// some t in [0, tmax]?
fn exact_hits_box(b: &Bounds3, r: &Ray) -> bool {
    let mut t0 = Rational::from(0);
    let mut t1: Option<Rational> = r.tmax.is_finite().then(|| rational(r.tmax));
    for i in 0..3 {
        let (o, d) = (rational(r.o[i]), rational(r.d[i]));
        let (lo, hi) = (rational(b.min[i]), rational(b.max[i]));
        if d == 0 {
            if o < lo || o > hi {
                return false;
            }
            continue;
        }
        let (mut a, mut c) = ((lo - o.clone()) / d.clone(), (hi - o) / d);
        if a > c {
            std::mem::swap(&mut a, &mut c);
        }
        if a > t0 {
            t0 = a;
        }
        t1 = Some(match t1 {
            Some(t) if t < c => t,
            _ => c,
        });
    }
    t1.is_none_or(|t1| t0 <= t1)
}

fn scene() -> &'static Scene {
    static SCENE: std::sync::OnceLock<Scene> = std::sync::OnceLock::new();
    SCENE.get_or_init(|| default_scene().unwrap())
}

/// Compares traversal with brute force; `only_in_box` skips hits whose point
/// is outside the shape's world box.
fn same_answer(r: &Ray, only_in_box: bool) -> Result<(), TestCaseError> {
    let s = scene();
    for m in Method::ALL {
        let brute = s.intersect_brute_force(r, m);
        if only_in_box {
            if let Some((i, h)) = &brute {
                let b = s.primitives[*i].shape.world_bound();
                let grow = 1e-4 * b.magnitude().max(1.0);
                let at = (r.o.as_dvec3() + r.d.as_dvec3() * h.t as f64).as_vec3();
                if !b.expand(grow).contains(at) {
                    continue;
                }
            }
        }
        let a = s.intersect(r, m).map(|(i, h)| (i, h.t));
        let b = brute.map(|(i, h)| (i, h.t));
        prop_assert_eq!(a, b, "method {} ray {:?}", m, r);
        let any = s.intersect_p(r, m, ulpray::ShapeId::NONE);
        prop_assert_eq!(any, b.is_some(), "intersect_p, method {} ray {:?}", m, r);
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(3000))]

    #[test]
    fn slab_test_accepts_every_box_the_exact_test_accepts((b, r) in grazing_box()) {
        if exact_hits_box(&b, &r) {
            prop_assert!(b.intersect_p(&r, r.d.recip(), 0.0).is_some(), "box {b:?} ray {r:?}");
        }
    }

    /// The wide BVH's node tests (4 and 8 lanes in SSE2, 8 in AVX) answer
    /// as the scalar test does, in every lane, with and without a margin:
    /// so they too never reject a box the exact test accepts.
    #[test]
    fn wide_node_test_answers_as_the_scalar_test((b, r) in grazing_box(), lane in 0usize..8, m in prop_oneof![Just(0.0f32), 1e-7f32..1e-2]) {
        let scalar = b.intersect_p(&r, r.d.recip(), m).map(|(t0, _)| t0);
        for (test, wide) in ulpray::accel::wide_lane_tests(&b, lane, &r, m) {
            prop_assert_eq!(scalar.map(f32::to_bits), wide.map(f32::to_bits), "{} test, box {:?} ray {:?} lane {}", test, b, r, lane);
            if exact_hits_box(&b, &r) {
                prop_assert!(wide.is_some(), "{test} test, box {b:?} ray {r:?}");
            }
        }
    }

    #[test]
    fn traversal_equals_brute_force(r in random()) {
        same_answer(&r, false)?;
    }

    #[test]
    fn traversal_equals_brute_force_far(r in far_origin()) {
        same_answer(&r, true)?;
    }
}
