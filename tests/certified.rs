//! The `certified` method answers what the exact reference answers: the
//! same hit or miss and root on every quadric family of the report's
//! catalog, the same triangle on every triangle family, `t` the correct
//! rounding, and each branch that escalates to the reference reached by a
//! ray built for it.

use glam::Vec3;
use ulpray::geometry::{Ray, Transform};
use ulpray::shape::{Shape, ShapeCommon, ShapeId};
use ulpray::shapes::{CertifiedLevel, Cylinder, Disk, Hyperboloid, Quadric, Sphere, Surface};
use ulpray::verify::catalog::{generate, Family, Kind};
use ulpray::verify::{measure, reference, shape_reference, Verdict};
use ulpray::Method;

fn decides(shape: &dyn Shape, ray: &Ray) -> bool {
    ulpray::verify::report::certified_decides(shape, ray)
}

fn level(shape: &dyn Shape, ray: &Ray) -> CertifiedLevel {
    ulpray::verify::report::certified_level(shape, ray)
}

/// Every quadric family and shape, 150 rays each: no disagreement with the
/// exact answer (hit or miss, root, clip; the shadow ray's occlusion too),
/// and `t` the correct rounding,
/// where the static bounds or the balls decided (a bound that rounds to
/// one `f32`) and where the reference answered; all three levels are used.
#[test]
fn certified_agrees_with_the_reference_on_every_quadric_family() {
    let (mut by_static, mut by_balls, mut escalated, mut hits) = (0, 0, 0, 0);
    for family in Family::ALL {
        for kind in Kind::QUADRICS {
            for c in generate(family, kind, 150, 7) {
                let Ok(exact) = reference(c.shape.as_ref(), &c.ray) else {
                    continue;
                };
                let before = ulpray::shapes::certified_escalations();
                let got = c.shape.intersect(&c.ray, Method::Certified);
                // the escalation count (the report's) moves exactly when the
                // balls leave the ray undecided
                assert_eq!(
                    ulpray::shapes::certified_escalations() != before,
                    !decides(c.shape.as_ref(), &c.ray),
                    "{} {}",
                    family.name(),
                    kind.name()
                );
                assert_eq!(
                    c.shape.intersect_p(&c.ray, Method::Certified),
                    exact.hit.is_some(),
                    "shadow ray, {} {}: {:?}",
                    family.name(),
                    kind.name(),
                    c.ray
                );
                let m = measure(c.shape.as_ref(), &c.ray, got.as_ref(), &exact);
                assert_eq!(
                    m.verdict,
                    Verdict::Agree,
                    "{} {}: {:?} for {:?}",
                    family.name(),
                    kind.name(),
                    got.map(|h| h.t),
                    c.ray
                );
                match level(c.shape.as_ref(), &c.ray) {
                    CertifiedLevel::Static => by_static += 1,
                    CertifiedLevel::Ball => by_balls += 1,
                    CertifiedLevel::Reference => escalated += 1,
                }
                if let (Some(h), Some(e)) = (got, exact.hit) {
                    hits += 1;
                    // decided or escalated, t is the correct rounding
                    assert_eq!(h.t, e.t.f32, "{} {}", family.name(), kind.name());
                }
            }
        }
    }
    println!(
        "{by_static} decided by the static bounds, {by_balls} by the balls, \
         {escalated} by the reference, {hits} hits"
    );
    assert!(by_static > 1000 && by_balls > 500 && escalated > 100 && hits > 1000);
}

/// A ray from `10⁷` away at the unit sphere: its plain discriminant (about
/// 3.6) is far inside the static level's bound (`2⁻⁴⁰` of a magnitude near
/// `8·10¹⁴`, over 700), so that level leaves it; the balls, whose radius
/// is the rounding that actually happened, decide it; the answer is the
/// reference's. A ray from 10 away is decided by the static level.
#[test]
fn the_balls_decide_what_the_static_bounds_cannot() {
    let unit = placed(Sphere::new(1.0, -1.0, 1.0, 360.0).unwrap());
    let far = Ray::new(Vec3::new(1.0e7, 0.3, 0.0), Vec3::new(-1.0, 0.0, 0.0));
    assert_eq!(level(&unit, &far), CertifiedLevel::Ball);
    let before = ulpray::shapes::certified_escalations();
    let h = unit.intersect(&far, Method::Certified).expect("a hit");
    assert_eq!(ulpray::shapes::certified_escalations(), before);
    let e = shape_reference(&unit, &far).unwrap().expect("a hit");
    assert_eq!(h.t, e.hit.t);
    let near = Ray::new(Vec3::new(10.0, 0.3, 0.0), Vec3::new(-1.0, 0.0, 0.0));
    assert_eq!(level(&unit, &near), CertifiedLevel::Static);
    let h = unit.intersect(&near, Method::Certified).expect("a hit");
    let e = shape_reference(&unit, &near).unwrap().expect("a hit");
    assert_eq!(h.t, e.hit.t);
}

fn placed<S: Surface + 'static>(s: S) -> Quadric<S> {
    Quadric::new(s, ShapeCommon::new(Transform::IDENTITY, false, ShapeId(0)))
}

/// `ray` escalates (the balls cannot decide it), and the answer is the
/// reference's: the same hit or miss and, for a hit, its `t`.
fn escalates_to_the_reference(shape: &dyn Shape, ray: Ray, what: &str) {
    assert!(!decides(shape, &ray), "{what}: decided by the balls");
    let got = shape.intersect(&ray, Method::Certified);
    let exact = shape_reference(shape, &ray).expect("reference");
    assert_eq!(got.is_some(), exact.is_some(), "{what}");
    if let (Some(h), Some(e)) = (got, exact) {
        assert_eq!(h.t, e.hit.t, "{what}");
        assert_eq!(h.dg.p, e.hit.dg.p, "{what}");
    }
}

/// Each undecided branch, reached on purpose: a discriminant ball that
/// reaches 0 (a tangent), `a` holding 0 (a ray along a cylinder's axis), a
/// root straddling 0 (an origin on the surface), a root straddling `tmax`,
/// a point on a z clip boundary, on the φ boundary, and a hyperboloid
/// clipped in φ (whose azimuth the balls leave undecided).
#[test]
fn each_undecided_branch_goes_to_the_reference() {
    let unit = placed(Sphere::new(1.0, -1.0, 1.0, 360.0).unwrap());
    escalates_to_the_reference(
        &unit,
        Ray::new(Vec3::new(-5.0, 1.0, 0.0), Vec3::X),
        "tangent",
    );
    let cyl = placed(Cylinder::new(1.0, -1.0, 1.0, 360.0).unwrap());
    escalates_to_the_reference(
        &cyl,
        Ray::new(Vec3::new(0.5, 0.0, -5.0), Vec3::Z),
        "parallel to the axis",
    );
    escalates_to_the_reference(
        &unit,
        Ray::new(Vec3::new(1.0, 0.0, 0.0), Vec3::new(-1.0, 0.1, 0.0)),
        "origin on the surface",
    );
    escalates_to_the_reference(
        &unit,
        Ray::with_tmax(Vec3::new(-5.0, 0.0, 0.0), Vec3::X, 4.0),
        "root at tmax",
    );
    let cap = placed(Sphere::new(1.0, -1.0, 0.5, 360.0).unwrap());
    let z = 0.5f32;
    let x = (1.0 - z * z).sqrt();
    escalates_to_the_reference(
        &cap,
        Ray::new(Vec3::new(-5.0, 0.0, z), Vec3::new(5.0 - x, 0.0, 0.0)),
        "z clip boundary",
    );
    let half = placed(Disk::new(0.0, 1.0, 0.0, 180.0).unwrap());
    escalates_to_the_reference(
        &half,
        Ray::new(Vec3::new(0.5, 0.0, 1.0), Vec3::new(0.0, 0.0, -1.0)),
        "φ boundary",
    );
    let hyp = placed(
        Hyperboloid::new(Vec3::new(1.0, 0.0, -1.0), Vec3::new(1.0, 1.0, 1.0), 270.0).unwrap(),
    );
    escalates_to_the_reference(
        &hyp,
        Ray::new(Vec3::new(-5.0, 0.3, 0.1), Vec3::X),
        "hyperboloid clipped in φ",
    );
}

/// The ordinary rays of the `random` family, on every quadric kind and
/// through every shape's placement, are all decided without the
/// reference, and at least 98% of them by the static level alone (what
/// keeps the method's cost near the `f64` q-form's). A hyperboloid whose
/// coefficients carried an `f32` ulp of doubt sent one ray in eight to the
/// reference.
#[test]
fn the_random_family_never_needs_the_reference() {
    let (mut all, mut by_static) = (0, 0);
    for kind in Kind::QUADRICS {
        for c in generate(Family::Random, kind, 200, 3) {
            let l = level(c.shape.as_ref(), &c.ray);
            assert_ne!(l, CertifiedLevel::Reference, "{}: {:?}", kind.name(), c.ray);
            all += 1;
            by_static += usize::from(l == CertifiedLevel::Static);
        }
    }
    assert!(by_static * 100 >= all * 98, "{by_static} of {all}");
}

/// Ordinary rays are decided by the static level (all but a few, by the
/// balls), and the answers carry
/// their boxes; `t` and, where the point's bounds round to one `f32` in
/// every coordinate (no transform here, so the object point is the world
/// point), the point are the reference's correct roundings.
#[test]
fn an_ordinary_ray_is_decided_without_the_reference() {
    let unit = placed(Sphere::new(1.0, -1.0, 1.0, 360.0).unwrap());
    let mut by_static = 0;
    for k in 0..64 {
        let y = -0.9 + 0.028 * k as f32;
        let ray = Ray::new(
            Vec3::new(-5.0, y, 0.1 + y / 3.0),
            Vec3::new(1.0, 0.01, -0.02),
        );
        let l = level(&unit, &ray);
        assert_ne!(l, CertifiedLevel::Reference, "{ray:?}");
        by_static += usize::from(l == CertifiedLevel::Static);
        let h = unit.intersect(&ray, Method::Certified).expect("a hit");
        let e = shape_reference(&unit, &ray).unwrap().expect("a hit");
        assert_eq!(h.t, e.hit.t);
        assert_eq!(h.dg.p, e.hit.dg.p, "{ray:?}");
        // the object-space point the geometry is built at, too
        let b = unit
            .basic_intersect(&ray, Method::Certified)
            .expect("a hit");
        assert_eq!(b.p, e.hit.dg.p, "{ray:?}");
        assert!(h.p_error.is_some());
    }
    // one of these (k = 25) has a root bound across an `f32` rounding
    // boundary, which the balls then decide
    assert!(by_static >= 60, "{by_static} of 64");
}

mod triangles {
    use std::sync::Arc;

    use glam::Vec3;
    use ulpray::geometry::{Ray, Transform};
    use ulpray::scene::Scene;
    use ulpray::shape::{Shape, ShapeId};
    use ulpray::shapes::{certified_escalations, MeshInput, TriangleMesh};
    use ulpray::verify::catalog::{generate, Family, Kind};
    use ulpray::verify::shape_reference;
    use ulpray::Method;

    fn alone(shape: Arc<dyn Shape>) -> Scene {
        Scene::of_shape(shape)
    }

    fn mesh(p: Vec<Vec3>, indices: Vec<i64>) -> Arc<dyn Shape> {
        let input = MeshInput {
            indices,
            p,
            ..MeshInput::default()
        };
        Arc::new(TriangleMesh::new(input, Transform::IDENTITY, false, ShapeId(0)).unwrap())
    }

    /// The certified answer on `shape` for `ray`, through the scene's BVH and
    /// through the shape's own search, is the exact answer the reference
    /// judges by (the mesh's `f32` triangles; a subdivision surface's
    /// exactly refined mesh): the same hit or miss, the same triangle, `t`
    /// and the point correctly rounded (bit for bit the reference's).
    /// Returns whether the ray went to the exact test.
    fn is_exact(shape: &Arc<dyn Shape>, scene: &Scene, ray: &Ray, what: &str) -> bool {
        let exact = shape_reference(shape.as_ref(), ray).expect("reference");
        let before = certified_escalations();
        let by_bvh = scene.intersect(ray, Method::Certified).map(|(_, h)| h);
        let escalated = certified_escalations() != before;
        let by_shape = shape.intersect(ray, Method::Certified);
        for got in [by_bvh, by_shape] {
            assert_eq!(got.is_some(), exact.is_some(), "{what}: {ray:?}");
            if let (Some(h), Some(e)) = (got, &exact) {
                assert_eq!(h.dg.prim, e.hit.dg.prim, "{what}: {ray:?}");
                assert_eq!(h.t, e.hit.t, "{what}: {ray:?}");
                assert_eq!(h.dg.p, e.hit.dg.p, "{what}: {ray:?}");
                let err = h.p_error.expect("a certified point bound");
                assert!(err.cmpge(Vec3::ZERO).all(), "{what}");
            }
            assert_eq!(
                shape.intersect_p(ray, Method::Certified),
                exact.is_some(),
                "{what}: shadow ray {ray:?}"
            );
        }
        escalated
    }

    /// Every triangle family of the report (slivers, rays through shared
    /// edges and vertices, far meshes, mixed magnitudes, terrain, NURBS and
    /// subdivision tessellations), 150 rays each: the exact answer on every
    /// ray, by the bound or by the exact test, and both are used.
    #[test]
    fn certified_is_exact_on_every_triangle_family() {
        let (mut fast, mut escalated) = (0, 0);
        for family in Family::TRIANGLE {
            for c in generate(family, Kind::Mesh, 150, 7) {
                let scene = alone(c.shape.clone());
                if is_exact(&c.shape, &scene, &c.ray, family.name()) {
                    escalated += 1;
                } else {
                    fast += 1;
                }
            }
        }
        println!("{fast} rays decided by the bound, {escalated} by the exact test");
        assert!(fast > 500 && escalated > 50, "{fast} / {escalated}");
    }

    /// Two triangles sharing the edge x = y on the plane z = 0 (a square cut
    /// along its diagonal), and a third, farther plane behind them.
    fn square() -> Arc<dyn Shape> {
        mesh(
            vec![
                Vec3::new(0.0, 0.0, 0.0),
                Vec3::new(1.0, 0.0, 0.0),
                Vec3::new(1.0, 1.0, 0.0),
                Vec3::new(0.0, 1.0, 0.0),
            ],
            vec![0, 1, 2, 0, 2, 3],
        )
    }

    /// Each branch that leaves the bound undecided, reached on purpose, and
    /// the exact answer on each: a ray through the shared edge (one edge
    /// function exactly 0: both triangles are hit at the same `t`, the
    /// smaller index wins), through a vertex, a `t` exactly at `tmax`, an
    /// origin on the plane (`t` = 0 is not a hit), a ray in the plane.
    #[test]
    fn each_undecided_branch_goes_to_the_exact_test() {
        let s = square();
        let scene = alone(s.clone());
        let cases = [
            (
                Ray::new(Vec3::new(0.25, 0.25, -3.0), Vec3::new(0.0, 0.0, 1.0)),
                "through the shared edge",
            ),
            (
                Ray::new(Vec3::new(-1.0, -2.0, -3.0), Vec3::new(2.0, 3.0, 3.0)),
                "through a vertex",
            ),
            (
                Ray::with_tmax(Vec3::new(0.3, 0.6, -3.0), Vec3::Z, 3.0),
                "t at tmax",
            ),
            (
                Ray::new(Vec3::new(0.3, 0.6, 0.0), Vec3::new(0.1, 0.2, 1.0)),
                "origin on the plane",
            ),
            (Ray::new(Vec3::new(-1.0, 0.5, 0.0), Vec3::X), "in the plane"),
        ];
        for (ray, what) in cases {
            assert!(is_exact(&s, &scene, &ray, what), "{what}: not escalated");
        }
        // the shared edge: the first triangle in the file wins the tie
        let h = scene.intersect(&cases[0].0, Method::Certified).unwrap().1;
        assert_eq!((h.dg.prim, h.t), (0, 3.0));
        // t at tmax is a hit; a hair less tmax is a miss
        let short = Ray::with_tmax(
            Vec3::new(0.3, 0.6, -3.0),
            Vec3::Z,
            ulpray::numeric::next_down(3.0),
        );
        assert!(scene.intersect(&short, Method::Certified).is_none());
    }

    /// The same two planes as two shapes of one scene: of their hits at the
    /// same rounded `t`, the scene takes the exactly nearer (the reference's
    /// choice), not the smaller shape id as the other methods do.
    #[test]
    fn the_exactly_nearer_of_two_shapes_wins() {
        let src = format!(
            "WorldBegin\n\
             Shape \"trianglemesh\" \"point P\" [-4 -4 1 4 -4 1 0 4 1] \"integer indices\" [0 1 2]\n\
             Shape \"trianglemesh\" \"point P\" [0 -4 1 1 -4 {} 0 4 1] \"integer indices\" [0 1 2]\n\
             WorldEnd\n",
            1.0 - 2f64.powi(-22)
        );
        let scene =
            ulpray::scene::parse_source(&src, "two planes", std::path::Path::new(".")).unwrap();
        let ray = Ray::new(Vec3::new(0.25, 0.0, -2.0), Vec3::Z);
        let (i, h) = scene.intersect(&ray, Method::Certified).unwrap();
        let (j, e) = ulpray::verify::scene_reference(&scene, &ray)
            .unwrap()
            .unwrap();
        assert_eq!((i, h.t), (j, e.hit.t));
        assert_eq!((i, h.t), (1, 3.0));
        let (k, w) = scene.intersect(&ray, Method::Watertight).unwrap();
        assert_eq!((k, w.t), (0, 3.0));
    }

    /// Two triangles whose hits round to the same `f32` `t`: when they
    /// differ exactly the exactly nearer wins, not the smaller index (their
    /// balls are apart: no exact test); when the planes cross at the hit the
    /// exact `t` are equal and the smaller index wins (the balls overlap:
    /// the exact test decides). And a point whose coordinate is 0 on a plane
    /// through 0, seen from far, is still correctly rounded (by the
    /// barycentric ball, without the exact test).
    #[test]
    fn the_exactly_nearer_of_two_equal_rounded_hits_wins() {
        // plane z = 1 (index 0), and a plane (index 1) with z = a + (b − a)x
        // over x in [0, 1]; a ray along +z at x = 0.25 from z = −2
        let pair = |a: f32, b: f32| {
            mesh(
                vec![
                    Vec3::new(-4.0, -4.0, 1.0),
                    Vec3::new(4.0, -4.0, 1.0),
                    Vec3::new(0.0, 4.0, 1.0),
                    Vec3::new(0.0, -4.0, a),
                    Vec3::new(1.0, -4.0, b),
                    Vec3::new(0.0, 4.0, a),
                ],
                vec![0, 1, 2, 3, 4, 5],
            )
        };
        let ray = Ray::new(Vec3::new(0.25, 0.0, -2.0), Vec3::Z);
        // tilted down by 2⁻²²: z = 1 − 2⁻²⁴ there, t = 3 − 2⁻²⁴, which rounds to 3
        let nearer = pair(1.0, 1.0 - 2f32.powi(-22));
        let scene = alone(nearer.clone());
        assert!(!is_exact(&nearer, &scene, &ray, "nearer"), "escalated");
        let h = scene.intersect(&ray, Method::Certified).unwrap().1;
        assert_eq!((h.dg.prim, h.t), (1, 3.0));
        // watertight takes the tie by index
        let w = scene.intersect(&ray, Method::Watertight).unwrap().1;
        assert_eq!((w.dg.prim, w.t), (0, 3.0));
        // crossing z = 1 at x = 0.25: both exactly at t = 3
        let crossing = pair(1.0 + 2f32.powi(-22), 1.0 - 3.0 * 2f32.powi(-22));
        let scene = alone(crossing.clone());
        assert!(
            is_exact(&crossing, &scene, &ray, "crossing"),
            "not escalated"
        );
        let h = scene.intersect(&ray, Method::Certified).unwrap().1;
        assert_eq!((h.dg.prim, h.t), (0, 3.0));

        let floor = mesh(
            vec![
                Vec3::new(-1e4, -1e4, 0.0),
                Vec3::new(1e4, -1e4, 0.0),
                Vec3::new(0.0, 1e4, 0.0),
            ],
            vec![0, 1, 2],
        );
        let ray = Ray::new(Vec3::new(3e3, 1e3, 7e3), Vec3::new(-0.3, 0.11, -1.0));
        let scene = alone(floor.clone());
        assert!(!is_exact(&floor, &scene, &ray, "floor"), "escalated");
        let h = scene.intersect(&ray, Method::Certified).unwrap().1;
        assert_eq!(h.dg.p.z, 0.0);
    }
}

/// On a subdivision surface the reference judges the exactly refined mesh,
/// a few ulps from the `f32` tessellation every method traces; `certified`
/// searches the exact mesh too, so on the camera rays of each subdivision
/// scene (Loop, the butterfly, Catmull–Clark) it answers what the reference
/// answers: the same hit or miss, the same triangle, `t` and the point
/// bit for bit, and a shadow ray's occlusion. `watertight` on the same rays
/// is not exact (its `t` differs on some), which is why this is needed.
mod subdivision {
    use std::path::Path;

    use ulpray::render::Camera;
    use ulpray::scene::parse_file;
    use ulpray::verify::scene_reference;
    use ulpray::Method;

    #[test]
    fn certified_is_the_reference_on_the_exact_mesh() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data");
        let mut watertight_off = 0;
        for file in [
            "houdini/test_loopsubdiv.pbrt",
            "derived/butterfly-icosahedron.pbrt",
            "derived/catmull-clark-shapes.pbrt",
        ] {
            let scene = parse_file(&root.join(file)).expect("scene");
            let cam = Camera::new(&scene.camera.unwrap_or_default(), &scene.film);
            let side = 40u32;
            let (sx, sy) = (
                scene.film.xres as f32 / side as f32,
                scene.film.yres as f32 / side as f32,
            );
            let mut hits = 0;
            for i in 0..side * side {
                let ray = cam.ray(
                    ((i % side) as f32 + 0.5) * sx,
                    ((i / side) as f32 + 0.5) * sy,
                );
                let exact = scene_reference(&scene, &ray).expect("reference");
                let got = scene.intersect(&ray, Method::Certified);
                assert_eq!(got.is_some(), exact.is_some(), "{file}: {ray:?}");
                assert_eq!(
                    scene.intersect_p(&ray, Method::Certified, ulpray::shape::ShapeId(u32::MAX)),
                    exact.is_some(),
                    "{file}: shadow {ray:?}"
                );
                if let (Some((_, h)), Some((_, e))) = (got, &exact) {
                    hits += 1;
                    assert_eq!(h.dg.prim, e.hit.dg.prim, "{file}: {ray:?}");
                    assert_eq!(h.t, e.hit.t, "{file}: {ray:?}");
                    assert_eq!(h.dg.p, e.hit.dg.p, "{file}: {ray:?}");
                    if let Some((_, w)) = scene.intersect(&ray, Method::Watertight) {
                        watertight_off += usize::from(w.t != e.hit.t);
                    }
                }
            }
            assert!(hits > 40, "{file}: {hits} hits");
        }
        assert!(watertight_off > 0);
    }
}
