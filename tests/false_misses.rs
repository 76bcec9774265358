//! The default triangle method (`watertight`) against the exact answer on
//! the cases where it used to miss: a needle triangle, closed meshes under
//! a shear of 10⁷ and at 3·10³⁸, a Menger sponge under the same, and an
//! octahedron of 10⁻¹² whose triangles an `f32` area test called
//! degenerate. Each ray the exact answer hits, watertight hits, on the
//! nearest face.

use std::path::Path;

use glam::{DVec3, Vec3};
use ulpray::embree::{Device, EmbreeScene, SceneConfig};
use ulpray::geometry::Ray;
use ulpray::scene::{parse_source, Scene};
use ulpray::verify::catalog::Rng;
use ulpray::verify::scene_reference;
use ulpray::Method;

const CUBE: &str = "Shape \"trianglemesh\" \"point P\" [-0.5 -0.5 -0.5  0.5 -0.5 -0.5  0.5 0.5 -0.5  -0.5 0.5 -0.5  -0.5 -0.5 0.5  0.5 -0.5 0.5  0.5 0.5 0.5  -0.5 0.5 0.5] \"integer indices\" [0 2 1 0 3 2 4 5 6 4 6 7 0 1 5 0 5 4 1 2 6 1 6 5 2 3 7 2 7 6 3 0 4 3 4 7]";

fn scene(text: &str) -> Scene {
    parse_source(
        &format!("WorldBegin\n{text}\n"),
        "case.pbrt",
        Path::new("."),
    )
    .unwrap()
}

/// `n` rays from points `place(u)` for `u` in the box `[-0.4, 0.4]³`, in
/// random directions.
fn rays_from(n: usize, seed: u64, place: impl Fn(DVec3) -> DVec3) -> Vec<Ray> {
    let mut rng = Rng::new(seed);
    (0..n)
        .map(|_| {
            let u = DVec3::new(
                rng.range(-0.4, 0.4),
                rng.range(-0.4, 0.4),
                rng.range(-0.4, 0.4),
            );
            Ray::new(place(u).as_vec3(), rng.direction().as_vec3())
        })
        .collect()
}

/// Counts, over `rays`, the exact hits and watertight's false misses and
/// farther faces (a hit on another triangle than the exact answer's, at a
/// `t` above the exact one by more than `2⁻²⁰` of it); rays for which
/// `skip` holds of the exact `t` are left out.
fn judge(scene: &Scene, rays: &[Ray], skip: impl Fn(&Ray, f64) -> bool) -> (usize, usize, usize) {
    let (mut hits, mut missed, mut farther) = (0, 0, 0);
    for r in rays {
        let exact = scene_reference(scene, r).unwrap();
        let got = scene.intersect(r, Method::Watertight);
        let Some((_, e)) = exact else { continue };
        if skip(r, e.t64) {
            continue;
        }
        hits += 1;
        match got {
            None => missed += 1,
            // a t past f32's range is inf, rounded as the exact one is
            Some((_, h)) if h.t == f32::INFINITY && e.hit.t == f32::INFINITY => {}
            Some((_, h))
                if h.dg.prim != e.hit.dg.prim
                    && f64::from(h.t) - e.t64 > e.t64.abs() * 2f64.powi(-20) =>
            {
                farther += 1
            }
            Some(_) => {}
        }
    }
    (hits, missed, farther)
}

/// The exact answer's hit and watertight's on `r`, each required.
fn both_hit(s: &Scene, r: &Ray) -> (ulpray::verify::ExactHit, ulpray::Hit) {
    let (_, exact) = scene_reference(s, r)
        .unwrap()
        .expect("the exact answer hits");
    let (_, h) = s.intersect(r, Method::Watertight).expect("watertight hits");
    (exact, h)
}

/// The shear `x += 10⁷·y` of `Transform [1 0 0 0  1e7 1 0 0  0 0 1 0  0 0 0 1]`.
fn sheared(u: DVec3) -> DVec3 {
    DVec3::new(u.x + 1e7 * u.y, u.y, u.z)
}

const SHEAR: &str = "Transform [1 0 0 0  1e7 1 0 0  0 0 1 0  0 0 0 1]";

#[test]
fn a_needle_triangle_is_hit_where_the_exact_answer_hits() {
    let s = scene("Shape \"trianglemesh\" \"point P\" [-0.198396 -0.424494 -50  -0.197396 -0.424494 -50  -0.690141 -1.28305 50] \"integer indices\" [0 1 2]");
    let r = Ray::new(
        Vec3::new(-0.744204, -1.13832, -5.84383),
        Vec3::new(1.22729, 1.22381, 6.7962),
    );
    let (exact, h) = both_hit(&s, &r);
    assert_eq!(exact.hit.t, 0.26106006);
    assert!(
        (h.t - exact.hit.t).abs() <= 1e-6,
        "t {} against {}",
        h.t,
        exact.hit.t
    );
}

#[test]
fn a_sheared_cube_and_sponge_keep_every_ray_from_inside() {
    for (shape, seed) in [(CUBE, 1), ("Shape \"menger\" \"integer depth\" 2", 2)] {
        let s = scene(&format!("{SHEAR}\n{shape}"));
        let rays = rays_from(300, seed, sheared);
        let (hits, missed, farther) = judge(&s, &rays, |_, _| false);
        println!("{shape} under {SHEAR}: {hits} exact hits, {missed} missed, {farther} farther");
        assert!(hits > 50, "{hits} exact hits");
        assert_eq!((missed, farther), (0, 0), "{shape}");
    }
}

#[test]
fn a_cube_and_a_sponge_at_3e38_keep_every_ray_from_inside() {
    let cube = "Shape \"trianglemesh\" \"point P\" [-3e38 -3e38 -3e38  3e38 -3e38 -3e38  3e38 3e38 -3e38  -3e38 3e38 -3e38  -3e38 -3e38 3e38  3e38 -3e38 3e38  3e38 3e38 3e38  -3e38 3e38 3e38] \"integer indices\" [0 2 1 0 3 2 4 5 6 4 6 7 0 1 5 0 5 4 1 2 6 1 6 5 2 3 7 2 7 6 3 0 4 3 4 7]";
    // a hit is out of reach of f32 when its t, for the direction scaled
    // so that its largest component is in [1, 2) as every mesh search
    // scales it, is past f32's range: the segment from the origin to the
    // hit is longer than 3.4e38 on that axis (a t past f32's range for the
    // ray's own direction is inf, for watertight and the exact answer alike)
    let out_of_range = |r: &Ray, t: f64| {
        let m = f64::from(r.d.abs().max_element());
        t * 2f64.powi(m.log2().floor() as i32) > f64::from(f32::MAX)
    };
    for (text, place, seed) in [
        (cube.to_string(), 6e38, 3),
        (
            "Scale 3e38 3e38 3e38\nShape \"menger\" \"integer depth\" 2".to_string(),
            3e38,
            4,
        ),
    ] {
        let s = scene(&text);
        let rays = rays_from(300, seed, |u| u * place);
        let (hits, missed, farther) = judge(&s, &rays, out_of_range);
        let all = judge(&s, &rays, |_, _| false).0;
        let shape = text
            .lines()
            .last()
            .unwrap_or("")
            .split(" \"point")
            .next()
            .unwrap_or("");
        println!(
            "{shape} at 3e38: {hits} exact hits in reach ({} out of it), {missed} missed, {farther} farther",
            all - hits
        );
        assert!(hits > 200, "{hits} exact hits");
        assert_eq!((missed, farther), (0, 0));
    }
}

#[test]
fn an_octahedron_of_1e_minus_12_is_not_degenerate() {
    let s = scene("Shape \"trianglemesh\" \"point P\" [1e-12 0 0 -1e-12 0 0 0 1e-12 0 0 -1e-12 0 0 0 1e-12 0 0 -1e-12] \"integer indices\" [0 2 4 2 1 4 1 3 4 3 0 4 2 0 5 1 2 5 3 1 5 0 3 5]");
    let device = Device::new().unwrap();
    let e = EmbreeScene::new(&s, &device, SceneConfig::default()).unwrap();
    let mut rng = Rng::new(5);
    for _ in 0..50 {
        let o = Vec3::new(
            (rng.range(-0.4, 0.4) * 1e-12) as f32,
            (rng.range(-0.4, 0.4) * 1e-12) as f32,
            5.0,
        );
        let r = Ray::new(o, Vec3::new(0.0, 0.0, -1.0));
        let (exact, h) = both_hit(&s, &r);
        assert_eq!(h.t, exact.hit.t);
        let (_, eh) = e.intersect(&r).unwrap().expect("Embree hits");
        // Embree's t is its own (its kernels depend on the machine): it is
        // judged by the exact one, within 2 ulps at 5
        assert!(
            (eh.t - exact.hit.t).abs() <= 2.0 * f32::EPSILON * 4.0,
            "{}",
            eh.t
        );
    }
}
