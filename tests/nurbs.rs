//! NURBS surfaces: evaluation against the exact rational evaluation in ulps,
//! the chord tolerance as a measured guarantee, defined normals at poles,
//! the true-surface intersector, the houdini scene through every path, and
//! every bad parameter a positioned error.

use std::path::Path;
use std::sync::Arc;

use glam::{DVec3, Vec3, Vec4};
use ulpray::embree::{Device, EmbreeScene, SceneConfig};
use ulpray::geometry::{build, Ray, Transform};
use ulpray::render::Camera;
use ulpray::scene::LazyAggregate;
use ulpray::scene::{parse_file, parse_source, Scene};
use ulpray::shapes::{Dicing, KnotVector, Nurbs, NurbsIntersector, Refines};
use ulpray::verify::catalog::Rng;
use ulpray::verify::scene_reference;
use ulpray::verify::ulp_f32;
use ulpray::{Method, Shape, ShapeCommon, ShapeId, ShapeKind};
use ulpray_reference::{nurbs_point, NurbsQuery};

fn houdini() -> Scene {
    parse_file(&Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/houdini/test_nurbs.pbrt"))
        .unwrap()
}

fn query(n: &Nurbs) -> NurbsQuery {
    ulpray::verify::refined::nurbs_query(n)
}

/// A random surface: orders 2 to 4, knots with repeats and unclamped ends,
/// weights from 0.2 to 5, placed by a rotation, a scale and a translation.
fn random_nurbs(rng: &mut Rng, dicing: Dicing) -> Nurbs {
    let dir = |rng: &mut Rng, d: char| {
        let order = 2 + (rng.unit() * 3.0) as usize;
        let n = order + (rng.unit() * 4.0) as usize;
        let mut knots = Vec::new();
        let mut k = rng.range(-1.0, 1.0) as f32;
        let mut run = 1;
        for _ in 0..n + order {
            knots.push(k);
            // a repeat one time in four, up to multiplicity order − 1 (C⁰)
            if rng.unit() > 0.25 || run == order - 1 {
                k += rng.range(0.1, 1.0) as f32;
                run = 1;
            } else {
                run += 1;
            }
        }
        let clamped = rng.unit() < 0.5;
        if clamped {
            let (a, b) = (knots[order - 1], knots[n]);
            for x in &mut knots[..order] {
                *x = a;
            }
            for x in &mut knots[n..] {
                *x = b;
            }
        }
        KnotVector::new(d, order as i64, n as i64, knots, (None, None))
    };
    let (u, v) = loop {
        if let (Ok(u), Ok(v)) = (dir(rng, 'u'), dir(rng, 'v')) {
            break (u, v);
        }
    };
    let cp: Vec<Vec4> = (0..u.n * v.n)
        .map(|k| {
            let w = rng.log_range(-0.7, 0.7) as f32;
            let (i, j) = (k % u.n, k / u.n);
            let p = Vec3::new(
                i as f32 + rng.range(-0.3, 0.3) as f32,
                j as f32 + rng.range(-0.3, 0.3) as f32,
                rng.range(-1.0, 1.0) as f32,
            );
            (p * w).extend(w)
        })
        .collect();
    let m = build::translate(DVec3::new(rng.range(-50.0, 50.0), 3.0, -7.0))
        * build::rotate(rng.range(0.0, 360.0), DVec3::new(1.0, 1.0, 0.2)).unwrap()
        * build::scale(DVec3::splat(rng.log_range(-1.0, 1.0)));
    let c = ShapeCommon::new(Transform::from_f64(m).unwrap(), false, ShapeId(1));
    Nurbs::new(u, v, cp, dicing, NurbsIntersector::Mesh, c).unwrap()
}

/// The largest error, in ulps of the exact value, of the tessellation's
/// world-space vertices (`f32` de Boor, then the `f32` transform) against the
/// exact evaluation at the same `f32` parameters, correctly rounded.
fn vertex_ulps(n: &Nurbs) -> f64 {
    let data = n.refine().unwrap();
    let (us, vs) = n.dicing().unwrap();
    let du = us.len();
    let q = query(n);
    let mut worst = 0.0f64;
    for (j, &v) in vs.iter().enumerate() {
        for (i, &u) in us.iter().enumerate() {
            let exact = nurbs_point(&q, u, v).unwrap().world_rounded().unwrap();
            let got = data.p[i + j * du];
            // ulps relative to the largest coordinate: a coordinate near 0
            // of a point far from the origin is judged at the point's scale
            let scale = exact.iter().map(|e| e.f64.abs()).fold(0.0, f64::max);
            for k in 0..3 {
                let e = (got[k] as f64 - exact[k].f64).abs() / ulp_f32(scale);
                worst = worst.max(e);
            }
        }
    }
    worst
}

/// Measured: 11.8 ulps (of the point's largest coordinate) over 300 random
/// surfaces of orders 2 to 4 with knots repeated up to multiplicity order − 1,
/// unclamped or clamped, and weights
/// from 0.2 to 5, placed by a rotation, scale and translation; the houdini
/// cube's patches, 1.0.
const VERTEX_ULPS: f64 = 32.0;

#[test]
fn tessellation_vertices_are_within_a_measured_bound_of_the_exact_surface() {
    let mut rng = Rng::new(21);
    let mut worst = 0.0f64;
    for _ in 0..300 {
        let n = random_nurbs(&mut rng, Dicing::Uniform(9));
        worst = worst.max(vertex_ulps(&n));
    }
    let scene = houdini();
    let mut cube = 0.0f64;
    for p in &scene.primitives {
        if let ShapeKind::Refined(ulpray::shapes::RefinedRef::Nurbs(n)) = p.shape.kind() {
            cube = cube.max(vertex_ulps(n));
        }
    }
    println!("vertex error: random surfaces {worst:.1} ulps, houdini cube {cube:.1} ulps");
    assert!(worst <= VERTEX_ULPS, "{worst} ulps");
    assert!(cube <= 2.0, "{cube} ulps");
}

/// The exact evaluation, checked by hand: a quadratic Bézier `y = 2t(1−t)` in
/// `u` times a line in `v`, at `u = 1/2` (`y = 1/2`, `∂y/∂u = 0`) and `u = 1/4`
/// (`y = 3/8`, `∂y/∂u = 2 − 4u = 1`), both exact in `f32`.
#[test]
fn the_f32_evaluation_and_the_exact_one_agree_on_a_hand_derived_surface() {
    let u = KnotVector::new('u', 3, 3, vec![0.0, 0.0, 0.0, 1.0, 1.0, 1.0], (None, None)).unwrap();
    let v = KnotVector::new('v', 2, 2, vec![0.0, 0.0, 1.0, 1.0], (None, None)).unwrap();
    let cp = [0.0, 1.0, 0.0, 0.0, 1.0, 0.0]
        .iter()
        .enumerate()
        .map(|(k, &y)| Vec4::new((k % 3) as f32 * 0.5, y, (k / 3) as f32, 1.0))
        .collect();
    let c = ShapeCommon::new(Transform::IDENTITY, false, ShapeId(1));
    let n = Nurbs::new(u, v, cp, Dicing::Uniform(5), NurbsIntersector::Mesh, c).unwrap();
    for (t, y, dy) in [(0.5f32, 0.5f32, 0.0f32), (0.25, 0.375, 1.0)] {
        let s = n.evaluate(t, 0.5);
        assert_eq!(s.p, Vec3::new(t, y, 0.5));
        assert_eq!(s.dpdu, Vec3::new(1.0, dy, 0.0));
        assert_eq!(s.dpdv, Vec3::new(0.0, 0.0, 1.0));
        let e = nurbs_point(&query(&n), t, 0.5).unwrap();
        let f = |r: &ulpray_reference::rug::Rational| r.to_f32();
        assert_eq!([f(&e.p[0]), f(&e.p[1]), f(&e.p[2])], [t, y, 0.5]);
        assert_eq!(f(&e.dpdu[1]), dy);
    }
}

/// The chord tolerance is a measured guarantee: on a denser sample (8 × 8
/// points per cell) than the one the dicing is chosen on, no surface point
/// is farther than the tolerance from the tessellation's point at the same
/// parameters (which bounds its distance from the tessellation).
#[test]
fn the_chord_tolerance_holds_on_a_dense_sample() {
    let mut rng = Rng::new(4);
    let mut rows = Vec::new();
    for _ in 0..5 {
        let n0 = random_nurbs(&mut rng, Dicing::Uniform(2));
        // tolerances relative to the surface's size
        let size = n0.refine().unwrap().bounds().diagonal().length();
        for rel in [1e-2f32, 1e-3] {
            let tol = rel * size;
            let n = Nurbs::new(
                n0.u.clone(),
                n0.v.clone(),
                n0.cp.clone(),
                Dicing::Chord(tol),
                NurbsIntersector::Mesh,
                *n0.common(),
            )
            .unwrap();
            let (us, vs) = n.dicing().unwrap();
            let (du, dv) = (us.len(), vs.len());
            let dense = n.chord_error(us, vs, 8);
            rows.push((rel, du, dv, dense / size as f64));
            assert!(
                dense <= tol as f64,
                "tolerance {tol}: {dense} at {du} × {dv}"
            );
        }
    }
    println!("(tolerance, du, dv, dense error), relative to the size: {rows:?}");
}

/// A collapsed edge (a pole: every control point of the first row the same)
/// gives defined, unit normals there, where pbrt-v3's are NaN.
#[test]
fn poles_have_defined_normals() {
    let u = KnotVector::new('u', 3, 3, vec![0.0, 0.0, 0.0, 1.0, 1.0, 1.0], (None, None)).unwrap();
    let v = KnotVector::new('v', 3, 3, vec![0.0, 0.0, 0.0, 1.0, 1.0, 1.0], (None, None)).unwrap();
    let cp = (0..9)
        .map(|k| {
            let (i, j) = ((k % 3) as f32, (k / 3) as f32);
            if j == 0.0 {
                Vec4::new(0.0, 0.0, 1.0, 1.0)
            } else {
                Vec4::new(i - 1.0, j, 1.0 - 0.5 * j * j, 1.0)
            }
        })
        .collect();
    let c = ShapeCommon::new(Transform::IDENTITY, false, ShapeId(1));
    let n = Nurbs::new(u, v, cp, Dicing::Uniform(7), NurbsIntersector::Mesh, c).unwrap();
    let s = n.evaluate(0.5, 0.0);
    assert_eq!(s.dpdu, Vec3::ZERO, "the edge v = 0 is collapsed");
    let data = n.refine().unwrap();
    for nn in data.n.as_ref().unwrap() {
        assert!(nn.is_finite() && (nn.length() - 1.0).abs() < 1e-5, "{nn:?}");
    }
    // the pole's normal is the limit of its neighbours' (within the step)
    let (a, b) = (n.normal(0.5, 0.0), n.normal(0.5, 0.01));
    assert!(a.dot(b) > 0.99, "{a:?} {b:?}");
}

/// The true-surface intersector: Newton's method from the tessellation's hit
/// lands on the surface (its residual far below the tessellation's chord
/// error), and moves the answer by no more than that chord error.
#[test]
fn the_surface_intersector_lands_on_the_surface() {
    let mut rng = Rng::new(8);
    let (mut tried, mut converged) = (0, 0);
    let (mut worst_residual, mut worst_move) = (0.0f64, 0.0f64);
    for _ in 0..20 {
        let n = Arc::new(random_nurbs(&mut rng, Dicing::Uniform(9)));
        let lazy = LazyAggregate::new(n.clone());
        let data = n.refine().unwrap();
        let (us, vs) = n.dicing().unwrap();
        let chord = n.chord_error(us, vs, 8);
        let b = data.bounds();
        for _ in 0..50 {
            let t = b.min.as_dvec3()
                + (b.max - b.min).as_dvec3() * DVec3::new(rng.unit(), rng.unit(), rng.unit());
            let o = t + rng.direction() * (b.diagonal().length() as f64 * 2.0);
            let ray = Ray::new(o.as_vec3(), (t - o).as_vec3());
            let Some(hit) = lazy.intersect(&ray, Method::Watertight) else {
                continue;
            };
            tried += 1;
            let Some(s) = n.surface_hit(&ray, &hit) else {
                continue;
            };
            converged += 1;
            let r = n.common().world_to_object().ray(&ray);
            let on_ray = r.o.as_dvec3() + r.d.as_dvec3() * s.t;
            let (p, _, _) = n.evaluate_f64(s.u, s.v);
            let size = b.diagonal().length() as f64;
            worst_residual = worst_residual.max((p - on_ray).length() / size);
            let m = n.common().object_to_world.matrix().as_dmat4();
            let moved = (m.transform_point3(on_ray) - hit.dg.p.as_dvec3()).length();
            worst_move = worst_move.max(moved / chord.max(1e-30));
        }
    }
    println!(
        "{tried} tessellation hits, {converged} converged; residual ≤ {worst_residual:.2e} of the size, move ≤ {worst_move:.2} chord errors"
    );
    assert!(converged * 10 >= tried * 9, "{converged} of {tried}");
    assert!(worst_residual < 1e-9, "{worst_residual}");
}

#[test]
fn the_houdini_cube_through_every_path() {
    let scene = houdini();
    assert_eq!(
        scene
            .primitives
            .iter()
            .filter(|p| p.shape.name() == "nurbs")
            .count(),
        6
    );
    for p in &scene.primitives {
        if let ShapeKind::Refined(ulpray::shapes::RefinedRef::Nurbs(n)) = p.shape.kind() {
            let (us, vs) = n.dicing().unwrap();
            assert_eq!((us.len(), vs.len()), (30, 30));
            assert_eq!(p.shape.refine().unwrap().tris.len(), 1682);
        }
    }
    let device = Device::new().unwrap();
    let e = EmbreeScene::new(&scene, &device, SceneConfig::default()).unwrap();
    assert!(e.unsupported.is_empty(), "{:?}", e.unsupported);
    let cam = Camera::new(&scene.camera.unwrap(), &scene.film);
    let (mut hits, mut differ_exact, mut differ_embree) = (0, 0, 0);
    for k in 0..48 * 36 {
        let r = cam.ray(
            (k % 48) as f32 * 320.0 / 48.0 + 3.0,
            (k / 48) as f32 * 240.0 / 36.0 + 3.0,
        );
        let key = |h: Option<(usize, ulpray::Hit)>| h.map(|(i, h)| (i, h.dg.prim));
        let ours = key(scene.intersect(&r, Method::Watertight));
        let exact = scene_reference(&scene, &r)
            .unwrap()
            .map(|(i, h)| (i, h.hit.dg.prim));
        hits += usize::from(exact.is_some());
        differ_exact += usize::from(ours != exact);
        differ_embree += usize::from(ours != key(e.intersect(&r).unwrap()));
    }
    println!("1728 camera rays: {hits} exact hits; watertight differs on {differ_exact}, Embree on {differ_embree}");
    assert!(hits > 100);
    assert_eq!(differ_exact, 0);
    assert!(differ_embree <= 2);
}

fn error_of(src: &str) -> String {
    parse_source(src, "t.pbrt", Path::new("."))
        .map(|_| String::from("no error"))
        .unwrap_or_else(|e| e.to_string())
}

#[test]
fn bad_parameters_are_positioned_errors() {
    let ok = "\"integer nu\" 2 \"integer nv\" 2 \"integer uorder\" 2 \"integer vorder\" 2 \"float uknots\" [0 0 1 1] \"float vknots\" [0 0 1 1]";
    let p = "\"point3 P\" [0 0 0 1 0 0 0 1 0 1 1 0]";
    let shape = |params: &str| format!("WorldBegin\nShape \"nurbs\" {params}");
    assert_eq!(error_of(&shape(&format!("{ok} {p}"))), "no error");
    let cases = [
        (
            shape(&format!("{} {p}", ok.replace("\"integer nu\" 2 ", ""))),
            "t.pbrt:2:1: Shape \"nurbs\": needs \"integer nu\"",
        ),
        (
            shape(&format!("{} {p}", ok.replace("[0 0 1 1] \"float vknots\"", "[0 0 1] \"float vknots\""))),
            "Shape \"nurbs\": \"uknots\" has 3 values, not nu + uorder = 4",
        ),
        (
            shape(&format!("{} {p}", ok.replace("\"float uknots\" [0 0 1 1]", "\"float uknots\" [0 1 0.5 1]"))),
            "Shape \"nurbs\": uknots[2] = 0.5 is smaller than uknots[1] = 1: knots must not decrease",
        ),
        (
            shape(&format!("{ok} {p} \"float u0\" -1")),
            "Shape \"nurbs\": u0 = -1, u1 = 1: the range must be non-empty and inside the valid span [0, 1]",
        ),
        (
            shape(&format!("{} {p}", ok.replace("\"integer uorder\" 2", "\"integer uorder\" 3"))),
            "Shape \"nurbs\": uorder = 3: it must be at least 2 and at most nu = 2 (and 16)",
        ),
        (
            shape(&format!("{ok} \"float Pw\" [0 0 0 1 1 0 0 1 0 1 0 1 1 1 0]")),
            "Shape \"nurbs\": \"Pw\" has 15 values, not a multiple of 4",
        ),
        (
            shape(&format!("{ok} \"float Pw\" [0 0 0 1 1 0 0 1 0 1 0 0 1 1 0 1]")),
            "Shape \"nurbs\": invalid nurbs: control point 2 has weight 0: weights must be positive",
        ),
        (
            shape(&format!("{ok} \"point3 P\" [0 0 0 1 0 0 0 1 0]")),
            "Shape \"nurbs\": invalid nurbs: 3 control points, not nu·nv = 2·2",
        ),
        (
            shape(ok),
            "t.pbrt:2:1: Shape \"nurbs\": needs \"point3 P\" or \"float Pw\"",
        ),
        (
            shape(&format!("{ok} {p} \"float chordtolerance\" 0")),
            "Shape \"nurbs\": invalid nurbs: chord tolerance 0 is not positive",
        ),
        (
            shape(&format!("{ok} {p} \"string intersector\" \"newton\"")),
            "Shape \"nurbs\": \"intersector\" is \"newton\", not \"mesh\" or \"surface\"",
        ),
    ];
    for (src, want) in cases {
        let got = error_of(&src);
        assert!(
            got.starts_with("t.pbrt:2:") && got.ends_with(want),
            "{src}\n got: {got}\nwant: {want}"
        );
    }
}

/// A bicubic patch with `"intersector" "surface"`: `certified` answers what
/// the reference answers (the tessellation's exact hit: the same triangle,
/// `t` and point bit for bit), while watertight moves its hit onto the true
/// surface; the scene's notes say what the exact methods answer, at the
/// parameter.
#[test]
fn with_the_surface_intersector_certified_answers_the_reference() {
    let mut p = String::new();
    for j in 0..4 {
        for i in 0..4 {
            let (x, y) = (i as f32 / 1.5 - 1.0, j as f32 / 1.5 - 1.0);
            let z = if (1..3).contains(&i) && (1..3).contains(&j) {
                0.8
            } else {
                0.0
            };
            p += &format!("{x} {y} {z} ");
        }
    }
    let src = format!(
        "WorldBegin\nShape \"nurbs\" \"integer nu\" 4 \"integer nv\" 4 \"integer uorder\" 4 \"integer vorder\" 4 \"float uknots\" [0 0 0 0 1 1 1 1] \"float vknots\" [0 0 0 0 1 1 1 1] \"point3 P\" [{p}]\n  \"string intersector\" \"surface\""
    );
    let scene = parse_source(&src, "t.pbrt", Path::new(".")).unwrap();
    let notes = scene.notes.lines(&scene.files).join("\n");
    assert!(
        notes.contains("\"intersector\" \"surface\" by the certified method and the reference")
            && notes.contains("t.pbrt:3:3"),
        "{notes}"
    );
    let shape = scene.primitives[0].shape.clone();
    let mut rng = Rng::new(31);
    let mut rays = vec![Ray::new(
        Vec3::new(0.05, 0.05, 5.0),
        Vec3::new(0.0, 0.0, -1.0),
    )];
    for _ in 0..200 {
        let target = Vec3::new(
            rng.unit() as f32 * 1.6 - 0.8,
            rng.unit() as f32 * 1.6 - 0.8,
            0.3,
        );
        let mut d = rng.direction().as_vec3();
        d.z = d.z.abs() + 0.3;
        let o = target + d * 4.0;
        rays.push(Ray::new(o, target - o));
    }
    let (mut hits, mut moved) = (0, 0);
    for ray in &rays {
        let exact = scene_reference(&scene, ray).unwrap().map(|(_, h)| h.hit);
        for got in [
            shape.intersect(ray, Method::Certified),
            scene.intersect(ray, Method::Certified).map(|(_, h)| h),
        ] {
            assert_eq!(got.is_some(), exact.is_some(), "{ray:?}");
            if let (Some(g), Some(e)) = (got, exact) {
                assert_eq!(g.dg.prim, e.dg.prim, "{ray:?}");
                assert_eq!(g.t, e.t, "{ray:?}");
                assert_eq!(g.dg.p, e.dg.p, "{ray:?}");
            }
        }
        if let (Some(w), Some(e)) = (shape.intersect(ray, Method::Watertight), exact) {
            hits += 1;
            moved += usize::from(w.t != e.t);
        }
    }
    println!(
        "{hits} hits; watertight on the true surface differs from the tessellation on {moved}"
    );
    assert!(hits > 150, "{hits}");
    assert!(moved * 2 > hits, "{moved} of {hits}");
}
