//! The q-form on the `random` family at a unit sphere: how far the hit point
//! `o + t·d` lies from the exact surface, judged in MPFR by the reference crate.

use glam::Vec3;
use proptest::prelude::*;
use ulpray::geometry::{Ray, Transform};
use ulpray::shape::{Shape, ShapeCommon, ShapeId};
use ulpray::shapes::{Quadric, Sphere};
use ulpray::Method;
use ulpray_reference::sphere_relative_distance;

/// The ordinary case: origins 2 to 10 radii from the centre, aimed at a point
/// at most 0.9 radii from the centre, directions not normalized.
fn random() -> impl Strategy<Value = Ray> {
    (
        prop::array::uniform3(-1.0f32..1.0),
        2.0f32..10.0,
        prop::array::uniform3(-0.9f32..0.9),
        0.1f32..10.0,
    )
        .prop_filter_map("degenerate direction", |(dir, dist, target, scale)| {
            let u = Vec3::from(dir).try_normalize()?;
            let o = u * dist;
            if Vec3::from(target).length() > 0.9 {
                return None;
            }
            let d = (Vec3::from(target) - o) * scale;
            Some(Ray::new(o, d))
        })
}

/// The bound on the hit point's distance from the surface, in units of
/// `2⁻²⁴·|o|` (half an ulp at the origin's distance). The error grows with
/// `|o|` because the discriminant `b² − 4ac` cancels more the farther the
/// origin (docs/precision-pitfalls.md). Measured over 20,000 rays of this
/// family (`the_qform_bound_holds_on_a_fixed_sample`, seed 7): at most 28.42 (277 in units of
/// `2⁻²⁴·r`); the bound keeps a margin of 1.4x.
const QFORM_RANDOM_BOUND: f64 = 40.0;

fn unit_sphere() -> Quadric<Sphere> {
    let s = Sphere::new(1.0, -1.0, 1.0, 360.0).unwrap();
    Quadric::new(s, ShapeCommon::new(Transform::IDENTITY, false, ShapeId(1)))
}

fn error_units(s: &Quadric<Sphere>, r: &Ray) -> Option<f64> {
    let h = s.intersect(r, Method::QForm)?;
    let p = r.at(h.t);
    let d = sphere_relative_distance(p.to_array(), 1.0, 256)?;
    Some(d / 2f64.powi(-24))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn qform_hit_point_lies_within_bound_of_the_unit_sphere(r in random()) {
        let s = unit_sphere();
        let e = error_units(&s, &r);
        prop_assert!(e.is_some(), "a ray aimed inside the sphere missed: {r:?}");
        let scaled = e.unwrap() / r.o.length() as f64;
        prop_assert!(scaled <= QFORM_RANDOM_BOUND, "error {} > {}", scaled, QFORM_RANDOM_BOUND);
    }
}

/// The largest error over a fixed sample of 20,000 rays (printed with
/// `--nocapture`: 28.4 measured), checked against the bound above, which it
/// is set from.
#[test]
fn the_qform_bound_holds_on_a_fixed_sample() {
    use proptest::strategy::ValueTree;
    use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
    let mut runner = TestRunner::new_with_rng(
        Config::default(),
        TestRng::from_seed(RngAlgorithm::ChaCha, &[7; 32]),
    );
    let s = unit_sphere();
    let strat = random();
    let (mut worst, mut worst_scaled) = (0.0f64, 0.0f64);
    for _ in 0..20_000 {
        let r = strat.new_tree(&mut runner).unwrap().current();
        if let Some(e) = error_units(&s, &r) {
            worst = worst.max(e);
            worst_scaled = worst_scaled.max(e / r.o.length() as f64);
        }
    }
    println!("qform random: worst hit-point error {worst:.2} x 2^-24 radii, {worst_scaled:.2} x 2^-24 |o|");
    assert!(
        worst_scaled > 0.0 && worst_scaled <= QFORM_RANDOM_BOUND,
        "{worst_scaled}"
    );
}
