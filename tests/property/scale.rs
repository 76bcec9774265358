//! Scale: every method's answer does not depend on the length of the ray's
//! direction (it is the same for `d` and `2^k·d`, `t` scaled by `2^−k`), and
//! the watertight triangle test is right at every scale from 10⁻¹⁵ to 10¹⁵,
//! up to 10⁷ sizes from the origin, near the edges too, judged by the
//! exact rational answer.

use std::path::Path;

use glam::{DVec3, Vec3};
use proptest::prelude::*;
use ulpray::geometry::Ray;
use ulpray::scene::{parse_source, Scene};
use ulpray::Method;
use ulpray_reference::{intersect_triangle, TriangleClass, TriangleQuery};

const SHAPES: [&str; 8] = [
    "Shape \"sphere\"",
    "Shape \"sphere\" \"float zmin\" -0.5 \"float zmax\" 0.8 \"float phimax\" 270",
    "Shape \"cylinder\" \"float zmin\" -1 \"float zmax\" 1",
    "Shape \"disk\" \"float innerradius\" 0.25",
    "Shape \"cone\" \"float height\" 1.5",
    "Shape \"paraboloid\" \"float zmin\" 0 \"float zmax\" 1",
    "Shape \"hyperboloid\" \"point p1\" [1 0 -1] \"point p2\" [0 1 1]",
    "Shape \"trianglemesh\" \"point P\" [-1 -1 0.2 1 -1 -0.1 0 1 0.3 0 0 -1] \"integer indices\" [0 1 2 0 1 3 1 2 3]",
];

fn scene(shape: usize, scale: [f32; 3]) -> Scene {
    let text = format!(
        "WorldBegin\nScale {} {} {}\n{}\n",
        scale[0], scale[1], scale[2], SHAPES[shape]
    );
    parse_source(&text, "scale.pbrt", Path::new(".")).unwrap()
}

/// A shape under a scale of 10⁻²⁰ to 10²⁰ (uniform or not), a ray from a
/// few sizes away aimed near it, and a power of two `k` for the direction.
fn scaled_case() -> impl Strategy<Value = (usize, [f32; 3], Ray, i32)> {
    (
        0..SHAPES.len(),
        -20.0f64..20.0,
        prop::array::uniform3(-0.3f64..0.3),
        prop::array::uniform3(-1.0f64..1.0),
        prop::array::uniform3(-0.8f64..0.8),
        1.5f64..6.0,
        -60i32..60,
    )
        .prop_filter_map("degenerate", |(shape, e, aniso, dir, target, dist, k)| {
            let s = 10f64.powf(e);
            let scale = aniso.map(|a| (s * 10f64.powf(a)) as f32);
            let u = DVec3::from(dir).try_normalize()?;
            let size = DVec3::from(scale.map(f64::from));
            let t = DVec3::from(target) * size;
            let o = t + u * dist * size.max_element();
            let r = Ray::new(o.as_vec3(), (t - o).as_vec3());
            // the scaled direction stays normal (or zero) in every component
            let dk = r.d.as_dvec3() * 2f64.powi(k);
            let normal = |x: f64| x == 0.0 || (x.abs() >= 1.2e-38 && x.abs() < 3.4e38);
            (r.is_valid() && dk.to_array().iter().all(|&x| normal(x)))
                .then_some((shape, scale, r, k))
        })
}

fn with_direction_times(r: &Ray, k: i32) -> Ray {
    Ray::with_tmax(r.o, (r.d.as_dvec3() * 2f64.powi(k)).as_vec3(), r.tmax)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(3000))]

    /// Each method gives the same hit for `d` and `2^k·d`: the same shape,
    /// primitive, point, normal and (u, v), and `t` exactly `2^−k` times
    /// the other (where that is a normal `f32`).
    #[test]
    fn every_method_is_invariant_under_a_power_of_two_direction(
        (shape, scale, r, k) in scaled_case()
    ) {
        let sc = scene(shape, scale);
        let rk = with_direction_times(&r, k);
        for m in Method::ALL {
            let a = sc.intersect(&r, m);
            let b = sc.intersect(&rk, m);
            match (a, b) {
                (None, None) => {}
                (Some((i, h)), Some((j, g))) => {
                    prop_assert_eq!(i, j);
                    prop_assert_eq!(h.dg.prim, g.dg.prim);
                    prop_assert_eq!(h.dg.p, g.dg.p, "{} {:?} k={}", m.name(), r, k);
                    prop_assert_eq!(h.dg.n, g.dg.n);
                    prop_assert_eq!((h.dg.u, h.dg.v), (g.dg.u, g.dg.v));
                    let want = f64::from(h.t) * 2f64.powi(-k);
                    if want.abs() >= 1.2e-38 && want.abs() < 3.4e38 {
                        prop_assert_eq!(f64::from(g.t), want, "{} {:?} k={}", m.name(), r, k);
                    }
                }
                (a, b) => prop_assert!(
                    false,
                    "{}: {:?} with d, {:?} with 2^{} d: {:?}",
                    m.name(),
                    a.map(|x| x.1.t),
                    b.map(|x| x.1.t),
                    k,
                    r
                ),
            }
        }
    }
}

/// A triangle of size 10⁻¹⁵ to 10¹⁵, up to 10⁷ of its sizes from the
/// origin, a ray from 0.5 to 10⁶ sizes away aimed at a point of its plane
/// (barycentrics in −0.3..1.3, so about half hit).
fn triangle_case() -> impl Strategy<Value = ([[f32; 3]; 3], Ray)> {
    (
        -15.0f64..15.0,
        0.0f64..7.0,
        prop::array::uniform3(-1.0f64..1.0),
        prop::array::uniform3(prop::array::uniform3(-1.0f64..1.0)),
        prop::array::uniform2(-0.3f64..1.3),
        -0.3f64..6.0,
        prop::array::uniform3(-1.0f64..1.0),
    )
        .prop_filter_map("degenerate", |(e, far, at, corners, bary, dist, dir)| {
            let s = 10f64.powf(e);
            let c = DVec3::from(at) * s * 10f64.powf(far);
            let p = corners.map(|v| (c + DVec3::from(v) * s).as_vec3());
            let q = p.map(|v| v.as_dvec3());
            let area = (q[1] - q[0]).cross(q[2] - q[0]).length();
            if area.is_nan() || area <= 0.05 * s * s {
                return None;
            }
            let t = q[0] + (q[1] - q[0]) * bary[0] + (q[2] - q[0]) * bary[1];
            let u = DVec3::from(dir).try_normalize()?;
            let o = (t + u * s * 10f64.powf(dist)).as_vec3();
            let r = Ray::new(o, (t - o.as_dvec3()).as_vec3());
            r.is_valid().then_some((p.map(|v| v.to_array()), r))
        })
}

/// The barycentrics of the ray's plane crossing in `f64` (for the margin
/// from the edges only; the judge is the exact answer), and how much `f32`
/// rounding is amplified there: the distance from the origin to the
/// triangle in units of its size, over the cosine of the angle between the
/// ray and the normal (a grazing ray sees the triangle squashed, so its
/// projected coordinates' rounding is a larger share of it).
fn margin(p: &[[f32; 3]; 3], r: &Ray) -> Option<(f64, f64, f64)> {
    let q = p.map(|v| Vec3::from(v).as_dvec3());
    let (o, d) = (r.o.as_dvec3(), r.d.as_dvec3());
    let (e1, e2) = (q[1] - q[0], q[2] - q[0]);
    let pv = d.cross(e2);
    let det = e1.dot(pv);
    if det == 0.0 {
        return None;
    }
    let tv = o - q[0];
    let u = tv.dot(pv) / det;
    let v = d.dot(tv.cross(e1)) / det;
    let size = e1.length().max(e2.length());
    let dist = (o - q[0]).length() / size;
    let cos = e1.cross(e2).normalize().dot(d.normalize()).abs();
    Some((
        u.abs().min(v.abs()).min((1.0 - u - v).abs()),
        (1.0 + dist) / cos,
        cos,
    ))
}

/// The bound on watertight's `t` error against the exact `t`, in ulps of
/// the exact `t` times the cosine of the angle between the ray and the
/// normal (a grazing ray's `t` is that much worse conditioned). Measured
/// over 20,000 cases of `triangle_case` (`the_watertight_scale_constants_hold_on_a_fixed_sample`, seed
/// 7): at most 2.56 (docs/precision-pitfalls.md); the bound keeps a margin
/// of 3x.
const WATERTIGHT_T_ULPS: f64 = 8.0;

/// A ray whose crossing is closer to an edge than this, in barycentric
/// units, times the amplification of [`margin`], is one whose signs the
/// shear's rounding (a few `2⁻²⁴` of the distance) could decide: the
/// watertight test sends its triangle to the exact test (it once decided
/// such rays by the rounding, not always as the exact answer does). The
/// sample counts them apart, to show that they are judged too.
const NEAR_EDGE: f64 = 1e-6;

fn ulps(t: f32, exact: f64) -> f64 {
    let ulp = f64::from(f32::EPSILON) * 2f64.powi(exact.abs().log2().floor() as i32);
    (f64::from(t) - exact).abs() / ulp
}

/// Watertight against the exact answer: `Some(ulps)` for a hit both give,
/// `None` for a miss both give; an error for a disagreement.
fn judge_watertight(p: &[[f32; 3]; 3], r: &Ray) -> Result<Option<f64>, String> {
    let v = p.map(Vec3::from);
    let ours = ulpray::shapes::test_triangle(r, Method::Watertight, v[0], v[1], v[2]);
    let exact = intersect_triangle(&TriangleQuery {
        o: r.o.to_array(),
        d: r.d.to_array(),
        tmax: r.tmax,
        p: *p,
        uv: None,
    })
    .map_err(|e| e.to_string())?;
    match (ours, &exact.class) {
        (Some(h), TriangleClass::Hit(_)) => {
            let te = exact.t_exact.as_ref().map_or(f64::NAN, |q| q.to_f64());
            Ok(Some(ulps(h.t, te)))
        }
        (None, TriangleClass::Hit(_)) => Err("watertight misses an exact hit".into()),
        (Some(h), c) => Err(format!(
            "watertight hits at t = {} where the exact answer is {c:?}",
            h.t
        )),
        (None, _) => Ok(None),
    }
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 5000,
        max_global_rejects: 50_000,
        ..ProptestConfig::default()
    })]

    /// Watertight decides hit or miss as the exact answer does on every
    /// ray, near the edges too, at every scale, and its `t` is within
    /// `WATERTIGHT_T_ULPS` of the exact `t`.
    #[test]
    fn watertight_is_right_at_every_scale((p, r) in triangle_case()) {
        let Some((_, _, cos)) = margin(&p, &r) else { return Ok(()) };
        match judge_watertight(&p, &r) {
            Err(e) => prop_assert!(false, "{e}: {p:?} {r:?}"),
            Ok(Some(u)) => prop_assert!(
                u * cos <= WATERTIGHT_T_ULPS,
                "t off by {u} ulps at cos {cos}: {p:?} {r:?}"
            ),
            Ok(None) => {}
        }
    }
}

/// The figures the constants above are set from, on a fixed sample of
/// 20,000 cases (printed with `--nocapture`), checked against them: no
/// disagreement with the exact answer, near the edges included (before the
/// watertight test escalated the signs it cannot make, the widest one was
/// at 4.3·10⁻⁷ of the amplification), and `t` within `WATERTIGHT_T_ULPS`
/// (2.56 measured).
#[test]
fn the_watertight_scale_constants_hold_on_a_fixed_sample() {
    use proptest::strategy::ValueTree;
    use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
    let mut runner = TestRunner::new_with_rng(
        Config::default(),
        TestRng::from_seed(RngAlgorithm::ChaCha, &[7; 32]),
    );
    let strat = triangle_case();
    let (mut cases, mut hits, mut worst, mut near, mut wrong) = (0, 0, 0.0f64, 0, 0);
    // the largest margin (over the amplification) at which watertight and
    // the exact answer disagree, over every case, near the edges too
    let mut widest_wrong = 0.0f64;
    for _ in 0..20_000 {
        let (p, r) = strat.new_tree(&mut runner).unwrap().current();
        let Some((m, amp, cos)) = margin(&p, &r) else {
            continue;
        };
        let judged = judge_watertight(&p, &r);
        if judged.is_err() {
            widest_wrong = widest_wrong.max(m / amp);
        }
        if m <= NEAR_EDGE * amp {
            near += 1;
            continue;
        }
        cases += 1;
        match judged {
            Ok(Some(u)) => {
                hits += 1;
                worst = worst.max(u * cos);
            }
            Ok(None) => {}
            Err(_) => wrong += 1,
        }
    }
    println!("disagreements, near the edges included, reach a margin of {widest_wrong:.3e} times the amplification");
    println!(
        "{cases} cases judged ({near} too near an edge left out): {hits} hits, {wrong} disagreements, t within {worst:.2} ulps (times the cosine)"
    );
    assert!(cases > 10_000 && hits > 1_000, "{cases} cases, {hits} hits");
    assert_eq!(
        wrong, 0,
        "disagreements farther than NEAR_EDGE from an edge"
    );
    assert_eq!(
        widest_wrong, 0.0,
        "a disagreement near an edge, at margin {widest_wrong:e}"
    );
    assert!(worst <= WATERTIGHT_T_ULPS, "t off by {worst} ulps");
}
