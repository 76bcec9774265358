//! Loop subdivision: pbrt-v3's rules checked on hand-derived meshes, the
//! boundary limit that the rules converge to, orientation, topology errors,
//! and the real scenes that need it.

use std::path::Path;

use glam::Vec3;
use ulpray::geometry::Transform;
use ulpray::scene::{parse_file, parse_source};
use ulpray::shapes::refined::subdiv::topology::{Ring, Topology};
use ulpray::shapes::refined::subdiv::{BoundaryLimit, Level, LoopBeta, LoopSubdiv};
use ulpray::shapes::Refines;
use ulpray::{Method, Ray, Shape, ShapeCommon, ShapeId, ShapeKind};

fn loop_of(indices: &[i64], p: Vec<Vec3>, levels: u32, boundary: BoundaryLimit) -> LoopSubdiv {
    let c = ShapeCommon::new(Transform::IDENTITY, false, ShapeId(1));
    LoopSubdiv::new(indices, p, levels, LoopBeta::Warren, boundary, c)
        .unwrap()
        .0
}

/// The corner tetrahedron, faces wound outward.
fn tetrahedron() -> (Vec<i64>, Vec<Vec3>) {
    (
        vec![0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3],
        vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z],
    )
}

/// One step on the tetrahedron, by hand: every vertex has valence 3, so
/// β = 3/16 and an even vertex is `7/16 v + 3/16 Σ`; the odd vertex of edge
/// (0, 1) is `3/8 (p0 + p1) + 1/8 (p2 + p3)`. All exact in `f32`.
#[test]
fn interior_rules_match_the_hand_derived_step() {
    let (idx, p) = tetrahedron();
    let s = loop_of(&idx, p, 1, BoundaryLimit::BSpline);
    let l = s.level(1).unwrap();
    assert_eq!(l.faces.len(), 16);
    assert_eq!(l.p[0], Vec3::splat(3.0 / 16.0));
    assert_eq!(l.p[1], Vec3::new(7.0 / 16.0, 3.0 / 16.0, 3.0 / 16.0));
    // find the odd vertex made for edge (0, 1): the one with x = 3/8
    let want = Vec3::new(3.0 / 8.0, 1.0 / 8.0, 1.0 / 8.0);
    assert!(l.p[4..].contains(&want), "{:?}", &l.p[4..]);
    // the limit of vertex 0 at level 0: γ(3) = 1/(3 + 3/(8·3/16)) = 1/5
    let l0 = s.level(0).unwrap();
    let topo = Topology::new(l0.faces.clone(), 4).unwrap();
    let (pos, _) = s.limit(&l0, &topo);
    assert_eq!(pos[0], Vec3::splat(0.2));
}

/// On a boundary the rules are ¾ ⅛ ⅛ (even) and ½ ½ (odd), whatever the
/// interior does: one triangle, all boundary, by hand.
#[test]
fn boundary_rules_match_the_hand_derived_step() {
    let p = vec![
        Vec3::ZERO,
        Vec3::new(4.0, 0.0, 0.0),
        Vec3::new(0.0, 8.0, 0.0),
    ];
    let s = loop_of(&[0, 1, 2], p, 1, BoundaryLimit::BSpline);
    let l = s.level(1).unwrap();
    // even vertex 0: 3/4·0 + 1/8·(4, 0, 0) + 1/8·(0, 8, 0)
    assert_eq!(l.p[0], Vec3::new(0.5, 1.0, 0.0));
    // the odd vertices are the edge midpoints
    for m in [
        Vec3::new(2.0, 0.0, 0.0),
        Vec3::new(2.0, 4.0, 0.0),
        Vec3::new(0.0, 4.0, 0.0),
    ] {
        assert!(l.p[3..].contains(&m), "{m:?} in {:?}", &l.p[3..]);
    }
}

/// The boundary rules subdivide the boundary as a uniform cubic B-spline, so
/// a boundary vertex converges to `⅔ v + ⅙ (a + b)`, not to pbrt-v3's
/// `⅗ v + ⅕ (a + b)`: on a fan with a curved boundary, the vertex after 7
/// steps (no limit step) against both limits of the control mesh.
#[test]
fn the_boundary_converges_to_the_b_spline_limit_not_pbrt_v3s() {
    // a fan of 4 triangles about an interior-less centre: boundary polyline
    // 1-2-3-4-5 bent in the plane
    let p = vec![
        Vec3::new(0.0, -1.0, 0.0),
        Vec3::new(-2.0, 0.0, 0.0),
        Vec3::new(-1.0, 1.5, 0.0),
        Vec3::new(0.0, 2.0, 0.0),
        Vec3::new(1.0, 1.5, 0.0),
        Vec3::new(2.0, 0.0, 0.0),
    ];
    let idx = [0, 2, 1, 0, 3, 2, 0, 4, 3, 0, 5, 4];
    let fine = loop_of(&idx, p.clone(), 7, BoundaryLimit::BSpline)
        .level(7)
        .unwrap();
    let base = Level {
        p: p.clone(),
        faces: vec![[0, 2, 1], [0, 3, 2], [0, 4, 3], [0, 5, 4]],
    };
    let topo = Topology::new(base.faces.clone(), p.len()).unwrap();
    assert!(matches!(&topo.rings[3], Ring::Boundary(r) if r.len() == 3));
    let (bspline, _) = loop_of(&idx, p.clone(), 0, BoundaryLimit::BSpline).limit(&base, &topo);
    let (pbrt, _) = loop_of(&idx, p.clone(), 0, BoundaryLimit::Pbrt).limit(&base, &topo);
    let d = |a: Vec3, b: Vec3| (a - b).length();
    // vertex 3 keeps its index through the levels (even vertices come first)
    let (eb, ep) = (d(fine.p[3], bspline[3]), d(fine.p[3], pbrt[3]));
    println!(
        "after 7 steps, vertex 3 is {eb:.2e} from the B-spline limit and {ep:.2e} from pbrt-v3's"
    );
    assert!(eb < 1e-4, "{eb}");
    assert!(ep > 100.0 * eb, "{ep} vs {eb}");
}

/// The signed volume of a closed control mesh: positive when its faces are
/// wound counter-clockwise seen from outside.
fn signed_volume(l: &LoopSubdiv) -> f64 {
    l.faces
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| l.p[i as usize].as_dvec3());
            a.dot(b.cross(c)) / 6.0
        })
        .sum()
}

/// Normals follow the faces' winding, as for every mesh here (pbrt-v3's
/// ring order gives the opposite): the houdini cube is wound clockwise seen
/// from outside (negative signed volume), so its refined normals point in,
/// and a ray from outside meets a geometric normal along the ray; the
/// killeroo is wound counter-clockwise, and its normals point out.
#[test]
fn normals_follow_the_winding() {
    let scene = parse_file(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/houdini/test_loopsubdiv.pbrt"),
    )
    .unwrap();
    let (i, s) = scene
        .primitives
        .iter()
        .enumerate()
        .find(|(_, p)| p.shape.name() == "loopsubdiv")
        .unwrap();
    let ShapeKind::Refined(ulpray::shapes::RefinedRef::LoopSubdiv(l)) = s.shape.kind() else {
        panic!("not a Loop surface")
    };
    assert_eq!(l.levels, 3);
    assert!(signed_volume(l) < 0.0);
    let data = scene.primitives[i].shape.refine().unwrap();
    assert_eq!(data.tris.len(), 12 * 64);
    let c = data.bounds().centroid();
    let n = data.n.as_ref().unwrap();
    for (k, p) in data.p.iter().enumerate() {
        assert!(n[k].dot(*p - c) < 0.0, "vertex {k}: {:?} at {p:?}", n[k]);
    }
    // the geometric normal of a hit from outside points into the cube
    let r = Ray::new(c + Vec3::new(0.1, 0.2, 5.0), -Vec3::Z);
    let h = scene.intersect(&r, Method::Watertight).unwrap().1;
    assert!(h.dg.n.z < -0.9, "{:?}", h.dg.n);
    // the killeroo: wound the other way, normals out (on its closed parts,
    // most vertices; its 270 boundary vertices sit at open ends)
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/pbrt-v3");
    let k = parse_source("WorldBegin Include \"geometry/killeroo.pbrt\"", "k", &dir).unwrap();
    let ShapeKind::Refined(ulpray::shapes::RefinedRef::LoopSubdiv(kl)) =
        k.primitives[0].shape.kind()
    else {
        panic!("not a Loop surface")
    };
    assert!(signed_volume(kl) > 0.0);
    // rays from outside: the first hit's shading normal faces the ray
    let b = k.primitives[0].shape.world_bound();
    let mut rng = ulpray::verify::catalog::Rng::new(2);
    let (mut hits, mut facing) = (0, 0);
    for _ in 0..2000 {
        let c = b.centroid().as_dvec3();
        let t = c
            + (b.diagonal().as_dvec3() * 0.3)
                * glam::DVec3::new(
                    rng.range(-1.0, 1.0),
                    rng.range(-1.0, 1.0),
                    rng.range(-1.0, 1.0),
                );
        let o = c + rng.direction() * b.diagonal().length() as f64 * 2.0;
        let r = Ray::new(o.as_vec3(), (t - o).as_vec3());
        let Some((i, h)) = k.intersect(&r, Method::Watertight) else {
            continue;
        };
        let sh = k.primitives[i]
            .shape
            .shading_geometry(&Transform::IDENTITY, &h.dg);
        hits += 1;
        facing += usize::from(sh.n.dot(r.d) < 0.0);
    }
    println!("killeroo: {facing} of {hits} first hits from outside have a normal facing the ray");
    assert!(hits > 1000);
    assert!(facing * 100 >= hits * 99, "{facing} of {hits}");
}

fn error_of(src: &str) -> String {
    parse_source(src, "t.pbrt", Path::new("."))
        .map(|_| String::from("no error"))
        .unwrap_or_else(|e| e.to_string())
}

#[test]
fn bad_topology_and_parameters_are_positioned_errors() {
    let p6 = "\"point P\" [0 0 0 1 0 0 0 1 0 1 1 0 2 0 0 0 2 0]";
    let shape = |idx: &str, rest: &str| {
        format!("WorldBegin\nShape \"loopsubdiv\" \"integer indices\" [{idx}] {p6} {rest}")
    };
    let cases = [
        (shape("0 1 2 1 2 3", ""), "invalid loopsubdiv: faces 0 and 1 both run from vertex 1 to 2: their orientations disagree"),
        (shape("0 1 2 2 1 3 1 2 4", ""), "invalid loopsubdiv: the edge between vertices 1 and 2 is shared by more than two faces"),
        (shape("0 1 2 0 4 5", ""), "invalid loopsubdiv: vertex 0 joins faces that form more than one fan (a non-manifold vertex)"),
        (shape("0 1 9", ""), "invalid loopsubdiv: face 0 has vertex index 9, out of range for 6 vertices"),
        (shape("0 1 1", ""), "invalid loopsubdiv: face 0 names a vertex twice"),
        (shape("0 1", ""), "invalid loopsubdiv: \"indices\" has 2 values, not a non-zero multiple of 3"),
        (shape("0 1 2", "\"integer levels\" 11"), "invalid loopsubdiv: 11 levels: at most 10"),
        (shape("0 1 2", "\"integer levels\" -1"), "Shape \"loopsubdiv\": \"levels\" is -1"),
        (shape("0 1 2", "\"string beta\" \"catmull\""), "Shape \"loopsubdiv\": \"beta\" is \"catmull\", not one of warren, loop"),
    ];
    for (src, want) in cases {
        let got = error_of(&src);
        assert!(
            got.starts_with("t.pbrt:2:") && got.ends_with(want),
            "{src}\n got: {got}\nwant: {want}"
        );
    }
    // unused vertices are left out and listed, not an error
    let scene = parse_source(&shape("0 1 2", ""), "t.pbrt", Path::new(".")).unwrap();
    let notes = scene.notes.lines(&scene.files).join("\n");
    assert!(
        notes.contains("3 vertices of Shape \"loopsubdiv\" that no face uses"),
        "{notes}"
    );
    let data = scene.primitives[0].shape.refine().unwrap();
    assert!(
        data.tris.iter().flatten().all(|&v| !(3..6).contains(&v)),
        "a face uses an unused vertex"
    );
}

/// The killeroo scene renders whole: both killeroos are Loop surfaces now,
/// nothing is skipped, and every camera ray that hits one agrees with the
/// exact answer on the refined mesh.
#[test]
fn killeroo_simple_renders_with_its_killeroos() {
    let scene = parse_file(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/pbrt-v3/killeroo-simple.pbrt"),
    )
    .unwrap();
    assert!(scene.notes.skipped.is_empty(), "{:?}", scene.notes.skipped);
    let loops: Vec<_> = scene
        .primitives
        .iter()
        .filter(|p| p.shape.name() == "loopsubdiv")
        .collect();
    assert_eq!(loops.len(), 2);
    for l in &loops {
        assert_eq!(l.shape.refine().unwrap().tris.len(), 8316 * 4);
    }
    let cam = ulpray::render::Camera::new(&scene.camera.unwrap(), &scene.film);
    let (mut on_killeroo, mut differ) = (0, 0);
    for k in 0..40 * 40 {
        let r = cam.ray((k % 40) as f32 * 17.5 + 5.0, (k / 40) as f32 * 17.5 + 5.0);
        let ours = scene
            .intersect(&r, Method::Watertight)
            .map(|(i, h)| (i, h.dg.prim));
        if ours.is_none_or(|(i, _)| scene.primitives[i].shape.name() != "loopsubdiv") {
            continue;
        }
        on_killeroo += 1;
        let exact = ulpray::verify::scene_reference(&scene, &r)
            .unwrap()
            .map(|(i, h)| (i, h.hit.dg.prim));
        differ += usize::from(ours != exact);
    }
    println!("{on_killeroo} camera rays on the killeroos, {differ} unlike the exact answer");
    assert!(on_killeroo > 100);
    assert_eq!(differ, 0);
}

/// Loop's original β (with its cosine) behind `"string beta" "loop"`:
/// Warren's at valence 3 and 6 (the cosines are rational there), different
/// elsewhere.
#[test]
fn loops_original_beta_is_available() {
    for n in [3, 6] {
        assert!((LoopBeta::Loop.at(n) - LoopBeta::Warren.at(n)).abs() < 1e-15);
    }
    for n in [4, 5, 7, 10] {
        assert!(
            (LoopBeta::Loop.at(n) - LoopBeta::Warren.at(n)).abs() > 1e-3,
            "{n}"
        );
    }
    let src = "WorldBegin\nShape \"loopsubdiv\" \"string beta\" \"loop\" \"integer levels\" 2 \"integer indices\" [0 2 1 0 1 3 0 3 2 1 2 3] \"point P\" [0 0 0 1 0 0 0 1 0 0 0 1]";
    let scene = parse_source(src, "t.pbrt", Path::new(".")).unwrap();
    let ShapeKind::Refined(ulpray::shapes::RefinedRef::LoopSubdiv(l)) =
        scene.primitives[0].shape.kind()
    else {
        panic!()
    };
    assert_eq!(l.beta, LoopBeta::Loop);
    assert_eq!(scene.primitives[0].shape.refine().unwrap().tris.len(), 64);
}

/// How far apart the two boundary limits put the killeroo's boundary (at
/// its own level 1): measured, and in docs/precision-pitfalls.md.
#[test]
fn the_two_boundary_limits_on_the_killeroo() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/pbrt-v3");
    let k = parse_source("WorldBegin Include \"geometry/killeroo.pbrt\"", "k", &dir).unwrap();
    let ShapeKind::Refined(ulpray::shapes::RefinedRef::LoopSubdiv(l)) =
        k.primitives[0].shape.kind()
    else {
        panic!("not a Loop surface")
    };
    let (n, max, mean) = ulpray::verify::refined::boundary_limit_difference(l).unwrap();
    println!(
        "killeroo, level {}: {n} boundary vertices; the two limits differ by {max:.2e} of the size at most, {mean:.2e} on average",
        l.levels
    );
    assert_eq!(n, 540);
    assert!(max > 1e-5, "{max}");
}

fn exact_ulps(l: &LoopSubdiv) -> (f64, f64) {
    ulpray::verify::refined::loop_vertex_ulps(l).expect("both paths take the mesh")
}

/// An open fan of `n` triangles about a raised centre (interior, valence
/// `n`; the rim on the boundary) and a closed bipyramid over an `n`-gon
/// (apexes of valence `n`, the equator of valence 4), jittered (seed `n`).
fn fans(n: usize) -> Vec<(Vec<i64>, Vec<Vec3>)> {
    let mut rng = ulpray::verify::catalog::Rng::new(n as u64);
    let rim = |rng: &mut ulpray::verify::catalog::Rng| {
        (0..n)
            .map(|k| {
                let a = 2.0 * std::f64::consts::PI * k as f64 / n as f64 + rng.range(-0.1, 0.1);
                let r = rng.range(0.8, 1.2);
                Vec3::new(
                    (r * a.cos()) as f32,
                    (r * a.sin()) as f32,
                    rng.range(-0.1, 0.1) as f32,
                )
            })
            .collect::<Vec<_>>()
    };
    let mut fan = vec![Vec3::new(0.0, 0.0, 0.3)];
    fan.extend(rim(&mut rng));
    let fi: Vec<i64> = (0..n as i64)
        .flat_map(|k| [0, 1 + k, 1 + (k + 1) % n as i64])
        .collect();
    let mut bi = vec![Vec3::new(0.0, 0.0, 1.0), Vec3::new(0.0, 0.0, -1.0)];
    bi.extend(rim(&mut rng));
    let bpi: Vec<i64> = (0..n as i64)
        .flat_map(|k| {
            let (a, b) = (2 + k, 2 + (k + 1) % n as i64);
            [0, a, b, 1, b, a]
        })
        .collect();
    vec![(fi, fan), (bpi, bi)]
}

/// Measured: at most 2.86 ulps on the control points of levels 0–3 and 2.35
/// on the limit positions (both on the killeroo at level 3: 1.50, 2.34, 2.86
/// on the levels and 1.40, 1.85, 2.35 on the limit at levels 1, 2, 3), over
/// fans and bipyramids of every valence 3..10 (with boundaries) and the
/// killeroo's control mesh at levels 1–3.
const SUBDIV_ULPS: f64 = 4.0;

#[test]
fn every_f32_vertex_is_within_a_measured_bound_of_the_exact_subdivision() {
    let c = ShapeCommon::new(Transform::IDENTITY, false, ShapeId(1));
    let mut rows = Vec::new();
    for n in 3..=10 {
        for (idx, p) in fans(n) {
            for levels in 1..=3 {
                let (l, _) = LoopSubdiv::new(
                    &idx,
                    p.clone(),
                    levels,
                    LoopBeta::Warren,
                    BoundaryLimit::BSpline,
                    c,
                )
                .unwrap();
                let (a, b) = exact_ulps(&l);
                rows.push((
                    format!("valence {n}, {} faces, level {levels}", idx.len() / 3),
                    a,
                    b,
                ));
            }
        }
    }
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/pbrt-v3");
    let k = parse_source("WorldBegin Include \"geometry/killeroo.pbrt\"", "k", &dir).unwrap();
    let ShapeKind::Refined(ulpray::shapes::RefinedRef::LoopSubdiv(kl)) =
        k.primitives[0].shape.kind()
    else {
        panic!("not a Loop surface")
    };
    let idx: Vec<i64> = kl.faces.iter().flatten().map(|&i| i as i64).collect();
    for levels in 1..=3 {
        let (l, _) = LoopSubdiv::new(
            &idx,
            kl.p.clone(),
            levels,
            LoopBeta::Warren,
            BoundaryLimit::BSpline,
            *kl.common(),
        )
        .unwrap();
        let (a, b) = exact_ulps(&l);
        rows.push((format!("killeroo, level {levels}"), a, b));
    }
    let worst = rows
        .iter()
        .fold((0.0f64, 0.0f64), |w, r| (w.0.max(r.1), w.1.max(r.2)));
    for r in rows.iter().filter(|r| r.0.starts_with("killeroo")) {
        println!("{}: levels {:.2} ulps, limit {:.2} ulps", r.0, r.1, r.2);
    }
    println!(
        "worst over {} meshes: levels {:.2} ulps, limit {:.2} ulps",
        rows.len(),
        worst.0,
        worst.1
    );
    assert!(
        worst.0 <= SUBDIV_ULPS && worst.1 <= SUBDIV_ULPS,
        "{worst:?}"
    );
}

fn butterfly(indices: &[i64], p: Vec<Vec3>, levels: u32) -> LoopSubdiv {
    use ulpray::shapes::refined::subdiv::Scheme;
    loop_of(indices, p, levels, BoundaryLimit::BSpline).with_scheme(Scheme::Butterfly {
        tension: 1.0 / 16.0,
    })
}

/// The butterfly interpolates: every old vertex keeps its exact `f32`
/// position at every level (the killeroo's control mesh, levels 1 and 2,
/// every bit; and the refined surface passes through them).
#[test]
fn butterfly_keeps_the_original_vertices_exactly() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/pbrt-v3");
    let k = parse_source("WorldBegin Include \"geometry/killeroo.pbrt\"", "k", &dir).unwrap();
    let ShapeKind::Refined(ulpray::shapes::RefinedRef::LoopSubdiv(kl)) =
        k.primitives[0].shape.kind()
    else {
        panic!("not a Loop surface")
    };
    let idx: Vec<i64> = kl.faces.iter().flatten().map(|&i| i as i64).collect();
    let b = butterfly(&idx, kl.p.clone(), 2);
    for level in 1..=2 {
        let m = b.level(level).unwrap();
        for (i, p) in kl.p.iter().enumerate() {
            assert_eq!(
                m.p[i].to_array().map(f32::to_bits),
                p.to_array().map(f32::to_bits),
                "vertex {i} at level {level}"
            );
        }
    }
    assert_eq!(b.refine().unwrap().tris.len(), 8316 * 16);
}

/// A flat regular lattice (every vertex near the middle of valence 6): the
/// new vertex of the middle edge takes ½ of an end's height, 2w = ⅛ of a
/// face's third vertex, −w = −1/16 of a wing, 0 of anything else.
#[test]
fn butterfly_regular_stencil_by_hand() {
    // rows of a triangular lattice, 7 × 7, each vertex (i + j/2, j·√3/2)
    let n = 7i64;
    let at = |i: i64, j: i64| i + j * n;
    let mut idx = Vec::new();
    for j in 0..n - 1 {
        for i in 0..n - 1 {
            idx.extend([at(i, j), at(i + 1, j), at(i, j + 1)]);
            idx.extend([at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)]);
        }
    }
    let pos = |i: i64, j: i64| Vec3::new(i as f32 + 0.5 * j as f32, j as f32 * 0.866, 0.0);
    let flat: Vec<Vec3> = (0..n * n).map(|k| pos(k % n, k / n)).collect();
    // the middle edge (3,3)-(4,3): faces (3,3),(4,3),(3,4) and (4,3),(3,3),(3,2)+...
    let (a, b) = (at(3, 3), at(4, 3));
    let new_vertex = |bump: i64| {
        let mut p = flat.clone();
        p[bump as usize].z = 1.0;
        let s = butterfly(&idx, p, 1);
        let m = s.level(1).unwrap();
        // the new vertex of (a, b): the middle of the one face holding a, b as corners 0, 1
        let f = idx.chunks(3).position(|t| t[0] == a && t[1] == b).unwrap();
        m.p[m.faces[4 * f][1] as usize]
    };
    let mid = (flat[a as usize] + flat[b as usize]) * 0.5;
    assert_eq!(new_vertex(a).z, 0.5);
    assert_eq!(new_vertex(b).z, 0.5);
    // the faces' third vertices: (3,4) above, (4,2) below
    assert_eq!(new_vertex(at(3, 4)).z, 0.125);
    assert_eq!(new_vertex(at(4, 2)).z, 0.125);
    // the wings: (2,4), (4,4) above and (3,2), (5,2) below
    for w in [at(2, 4), at(4, 4), at(3, 2), at(5, 2)] {
        assert_eq!(new_vertex(w).z, -1.0 / 16.0, "wing {w}");
    }
    // outside the stencil: nothing
    assert_eq!(new_vertex(at(0, 0)).z, 0.0);
    let v = new_vertex(at(0, 0));
    assert!((v - mid).length() < 1e-6, "{v:?} {mid:?}");
}

/// The extraordinary rules: on the tetrahedron (valence 3) the new vertex of
/// edge (0, 1) is the mean of two valence-3 stencils, each giving −1/12 to
/// the two other vertices; on the octahedron (valence 4) −⅛ goes to the ring
/// vertex opposite the other end, 0 to the two beside it.
#[test]
fn butterfly_extraordinary_rules_by_hand() {
    let (idx, p) = tetrahedron();
    let h = |bump: usize, idx: &[i64], p: &[Vec3]| {
        let mut p = p.to_vec();
        p[bump].z += 1.0;
        let base = butterfly(idx, p.to_vec(), 1).level(1).unwrap();
        let mut q = p.clone();
        q[bump].z -= 1.0;
        let flat = butterfly(idx, q, 1).level(1).unwrap();
        let f = idx
            .chunks(3)
            .position(|t| t.contains(&0) && t.contains(&1))
            .unwrap();
        let t = &idx[3 * f..3 * f + 3];
        // the corner-0 child's edge vertex towards the other end of (0, 1)
        let k = 4 * f + t.iter().position(|&v| v == 0).unwrap();
        let child = base.faces[k];
        let e = if t[(t.iter().position(|&v| v == 0).unwrap() + 1) % 3] == 1 {
            child[1]
        } else {
            child[2]
        };
        base.p[e as usize].z - flat.p[e as usize].z
    };
    for other in [2, 3] {
        assert!(
            (h(other, &idx, &p) + 1.0 / 12.0).abs() < 1e-6,
            "{}",
            h(other, &idx, &p)
        );
    }
    assert!((h(0, &idx, &p) - (0.75 + 5.0 / 12.0) / 2.0).abs() < 1e-6);
    // octahedron: 0 = +x, 1 = +y, 2 = -x, 3 = -y, 4 = +z, 5 = -z
    let oct = vec![Vec3::X, Vec3::Y, -Vec3::X, -Vec3::Y, Vec3::Z, -Vec3::Z];
    let oi = vec![
        0, 1, 4, 1, 2, 4, 2, 3, 4, 3, 0, 4, 1, 0, 5, 2, 1, 5, 3, 2, 5, 0, 3, 5,
    ];
    // edge (0, 1): from 0, the ring from 1 is 1, 4 (or 5), 3, 5 (or 4): −⅛ on 3; from 1, −⅛ on 2
    assert!(
        (h(3, &oi, &oct) + 1.0 / 16.0).abs() < 1e-6,
        "{}",
        h(3, &oi, &oct)
    );
    assert!((h(2, &oi, &oct) + 1.0 / 16.0).abs() < 1e-6);
    assert!(h(4, &oi, &oct).abs() < 1e-6);
}

/// The 4-point rule on a boundary edge: 9/16 to its ends, −1/16 to the next
/// boundary vertex on each side.
#[test]
fn butterfly_boundary_four_point_rule_by_hand() {
    // the fan of the boundary test: rim 1-2-3-4-5 on the boundary
    let p = vec![
        Vec3::new(0.0, -1.0, 0.0),
        Vec3::new(-2.0, 0.0, 0.0),
        Vec3::new(-1.0, 1.5, 0.0),
        Vec3::new(0.0, 2.0, 0.0),
        Vec3::new(1.0, 1.5, 0.0),
        Vec3::new(2.0, 0.0, 0.0),
    ];
    let idx = [0, 2, 1, 0, 3, 2, 0, 4, 3, 0, 5, 4];
    // the boundary edge (3, 4) of face (0, 4, 3): its new vertex
    let z = |bump: usize| {
        let mut q = p.clone();
        q[bump].z = 1.0;
        let m = butterfly(&idx, q, 1).level(1).unwrap();
        // face 2 = (0, 4, 3): child 1 starts at corner 4 with edge vertex e(4,3)
        m.p[m.faces[4 * 2 + 1][1] as usize].z
    };
    assert_eq!(z(3), 9.0 / 16.0);
    assert_eq!(z(4), 9.0 / 16.0);
    assert_eq!(z(2), -1.0 / 16.0);
    assert_eq!(z(5), -1.0 / 16.0);
    assert_eq!(z(0), 0.0);
}

/// Every `f32` butterfly vertex at every level against the exact butterfly
/// subdivision (rationals where its weights are rational, at valences 3, 4
/// and 6 and on boundaries; MPFR intervals where they are not, at valence 5
/// and 7 or more): the tetrahedron, the octahedron, fans of every valence
/// 3..10 with their rims on the boundary, and bipyramids of every valence
/// 3..10, levels 1 to 3. Measured: see `BUTTERFLY_ULPS`.
#[test]
fn every_butterfly_vertex_is_within_a_measured_bound_of_the_exact_subdivision() {
    let (ti, tp) = tetrahedron();
    let oct = vec![Vec3::X, Vec3::Y, -Vec3::X, -Vec3::Y, Vec3::Z, -Vec3::Z];
    let oi = vec![
        0, 1, 4, 1, 2, 4, 2, 3, 4, 3, 0, 4, 1, 0, 5, 2, 1, 5, 3, 2, 5, 0, 3, 5,
    ];
    let mut meshes = vec![
        ("tetrahedron".to_string(), ti, tp),
        ("octahedron".to_string(), oi, oct),
    ];
    for n in 3..=10 {
        let mut two = fans(n);
        let (bi, bp) = two.remove(1);
        let (fi, fp) = two.remove(0);
        meshes.push((format!("fan of {n}"), fi, fp));
        meshes.push((format!("bipyramid of {n}"), bi, bp));
    }
    let mut worst = 0.0f64;
    for (name, idx, p) in meshes {
        for levels in 1..=3 {
            let u =
                ulpray::verify::refined::butterfly_vertex_ulps(&butterfly(&idx, p.clone(), levels))
                    .expect("both paths take it");
            println!("{name}, level {levels}: {u:.2} ulps");
            worst = worst.max(u);
        }
    }
    println!("butterfly, worst over every valence 3..10: {worst:.2} ulps");
    assert!(worst <= BUTTERFLY_ULPS, "{worst}");
}

/// Measured by the test above (`cargo test --release --test subdiv
/// every_butterfly -- --nocapture`): at most 4.05 ulps over every valence
/// 3..10 at levels 1–3; the bound keeps a margin of 1.5x.
const BUTTERFLY_ULPS: f64 = 6.0;

/// Loop's original β has a cosine in it, so its exact subdivision runs in
/// MPFR intervals: every `f32` control point of levels 1 to 3 of fans and
/// bipyramids of every valence 3..10 and of the killeroo's control mesh,
/// against the interval enclosure of the exact point (the farther end
/// counts). Measured: see `LOOP_ORIGINAL_ULPS`.
#[test]
fn loops_original_beta_is_within_a_measured_bound_of_the_exact_subdivision() {
    let c = ShapeCommon::new(Transform::IDENTITY, false, ShapeId(1));
    let mut worst = 0.0f64;
    let mut meshes: Vec<(String, Vec<i64>, Vec<Vec3>, ShapeCommon)> = Vec::new();
    for n in 3..=10 {
        for (k, (idx, p)) in fans(n).into_iter().enumerate() {
            meshes.push((
                format!("valence {n} ({})", ["fan", "bipyramid"][k]),
                idx,
                p,
                c,
            ));
        }
    }
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/pbrt-v3");
    let k = parse_source("WorldBegin Include \"geometry/killeroo.pbrt\"", "k", &dir).unwrap();
    let ShapeKind::Refined(ulpray::shapes::RefinedRef::LoopSubdiv(kl)) =
        k.primitives[0].shape.kind()
    else {
        panic!("not a Loop surface")
    };
    let kidx: Vec<i64> = kl.faces.iter().flatten().map(|&i| i as i64).collect();
    meshes.push(("killeroo".into(), kidx, kl.p.clone(), *kl.common()));
    for (name, idx, p, common) in meshes {
        for levels in 1..=3 {
            let (l, _) = LoopSubdiv::new(
                &idx,
                p.clone(),
                levels,
                LoopBeta::Loop,
                BoundaryLimit::BSpline,
                common,
            )
            .unwrap();
            let u = ulpray::verify::refined::loop_original_vertex_ulps(&l)
                .expect("both paths take the mesh");
            if name == "killeroo" {
                println!("killeroo, original β, level {levels}: {u:.2} ulps");
            }
            worst = worst.max(u);
        }
    }
    println!("Loop's original β, worst over every valence 3..10 and the killeroo: {worst:.2} ulps");
    assert!(worst <= LOOP_ORIGINAL_ULPS, "{worst}");
}

/// Measured by the test above (`cargo test --release --test subdiv
/// loops_original -- --nocapture`): at most 3.18 ulps (the killeroo at level
/// 3; 2.19 and 2.65 at levels 1 and 2); the bound keeps a margin of 1.5x.
const LOOP_ORIGINAL_ULPS: f64 = 5.0;

/// Levels that would make more than 2²⁶ triangles are an error at the
/// directive (the killeroo at level 10 is 8.7·10⁹ triangles: the refinement
/// would abort the process allocating them), for a fixed level and for the
/// cap of "auto".
#[test]
fn too_many_levels_are_an_error_not_an_abort() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/pbrt-v3");
    let geo = std::fs::read_to_string(dir.join("geometry/killeroo.pbrt")).unwrap();
    for levels in [
        "\"integer nlevels\" [10]",
        "\"string nlevels\" \"auto\" \"integer maxlevels\" [9]",
    ] {
        let src = format!(
            "WorldBegin\n{}",
            geo.replace("\"integer nlevels\" [1 ]", levels)
        );
        let e = parse_source(&src, "k.pbrt", &dir)
            .map(|_| ())
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("k.pbrt:2:5: Shape \"loopsubdiv\": invalid loopsubdiv:")
                && e.contains("triangles: at most 67108864"),
            "{e}"
        );
    }
}

/// `trace --method reference` on a subdivision surface answers the exactly
/// subdivided surface: the judge of a Loop surface, a butterfly surface and
/// a Catmull–Clark surface is its exact refined mesh, with rational vertices
/// where every mask is rational and MPFR enclosures where a mask has a
/// cosine (Loop's original β, the butterfly at valence 5). Its vertices are
/// within a few ulps of the `f32` refined mesh's (for Catmull–Clark this
/// checks the `f32` limit positions against the exact limit masks), and its
/// answers differ from those on the `f32` vertices by those few ulps,
/// reaching `t` differences on some rays.
#[test]
fn the_reference_judges_the_exactly_refined_mesh() {
    use ulpray::verify::{judge, shape_reference, ExactVertices, Judge};
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data");
    let (mut checked, mut intervals) = (0, 0);
    for (file, original) in [
        ("houdini/test_loopsubdiv.pbrt", false),
        ("houdini/test_loopsubdiv.pbrt", true),
        ("derived/butterfly-icosahedron.pbrt", false),
        ("derived/catmull-clark-shapes.pbrt", false),
    ] {
        let mut text = std::fs::read_to_string(dir.join(file)).unwrap();
        if original {
            text = text.replace(
                "Shape \"loopsubdiv\"",
                "Shape \"loopsubdiv\" \"string beta\" \"loop\"",
            );
        }
        let scene = parse_source(&text, file, &dir).unwrap();
        let subs: Vec<_> = scene
            .primitives
            .iter()
            .filter(|p| {
                matches!(
                    p.shape.kind(),
                    ShapeKind::Refined(ulpray::shapes::RefinedRef::LoopSubdiv(_))
                        | ShapeKind::Refined(ulpray::shapes::RefinedRef::CatmullClark(_))
                )
            })
            .map(|p| p.shape.clone())
            .collect();
        assert!(!subs.is_empty(), "{file}");
        for sub in subs {
            let Ok(Judge::ExactMesh(e)) = judge(sub.as_ref()) else {
                panic!("{file}: not judged by the exact mesh")
            };
            intervals += usize::from(matches!(e.world, ExactVertices::Interval(_)));
            let data = sub.refine().unwrap();
            // the f32 vertices against the exact ones (an enclosure's far end)
            let mut vertex_ulps = 0.0f64;
            for (i, v) in data.p.iter().enumerate() {
                let near = v.as_dvec3().to_array();
                let w = e.world.f64_far_from(i, near).unwrap();
                let scale = v.abs().max_element() as f64;
                for k in 0..3 {
                    let d = (near[k] - w[k]).abs();
                    vertex_ulps = vertex_ulps.max(d / ulpray::verify::ulp_f32(scale));
                }
            }
            let b = sub.world_bound();
            let (c, size) = (b.centroid(), b.diagonal());
            let (mut hits, mut differ, mut worst) = (0, 0, 0.0f64);
            for i in 0..30 {
                for j in 0..30 {
                    let o = c + Vec3::new(
                        (i as f32 / 29.0 - 0.5) * size.x,
                        (j as f32 / 29.0 - 0.5) * size.y,
                        -2.0 * size.max_element(),
                    );
                    let r = ulpray::Ray::new(o, Vec3::new(0.01, 0.02, 1.0));
                    let exact = shape_reference(sub.as_ref(), &r).unwrap();
                    let on_f32 = ulpray::verify::mesh_reference_f32(&data, &r).unwrap();
                    match (exact, on_f32) {
                        (Some(a), Some(b)) => {
                            hits += 1;
                            let ulps = (a.t64 - b.t64).abs() / ulpray::verify::ulp_f32(a.t64);
                            worst = worst.max(ulps);
                            differ += usize::from(a.hit.t != b.hit.t);
                        }
                        (None, None) => {}
                        (a, b) => panic!(
                            "{file} {r:?}: {:?} vs {:?}",
                            a.map(|h| h.t64),
                            b.map(|h| h.t64)
                        ),
                    }
                }
            }
            println!(
                "{file} ({}{}): vertices within {vertex_ulps:.2} ulps; {hits} hits, t differs on {differ}, by at most {worst:.2} ulps",
                sub.name(),
                if original { ", Loop's original β" } else { "" }
            );
            assert!(hits > 100, "{file}: {hits} hits");
            // measured (`-- --nocapture` prints them): vertices within 4.66
            // ulps (a butterfly; 1.07 for the others), t within 5.30 ulps (a
            // ray that grazes a triangle turns its vertices' error into more
            // of t's); bounds with margin, the vertices' that of the
            // butterfly's own vertex test
            assert!(
                vertex_ulps <= BUTTERFLY_ULPS && worst <= 8.0,
                "{vertex_ulps} {worst}"
            );
            checked += 1;
        }
    }
    assert!(checked >= 6 && intervals >= 2, "{checked} {intervals}");
}

/// The 12-triangle cube, corners at ±0.5, wound outward; `open` leaves its
/// top face out.
fn cube_faces(open: bool) -> (Vec<i64>, Vec<Vec3>) {
    let mut p = Vec::new();
    for k in 0..8 {
        let (x, y) = [(-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5)][k % 4];
        p.push(Vec3::new(x, y, if k < 4 { -0.5 } else { 0.5 }));
    }
    let mut i = vec![
        0, 2, 1, 0, 3, 2, 4, 5, 6, 4, 6, 7, 0, 1, 5, 0, 5, 4, 1, 2, 6, 1, 6, 5, 2, 3, 7, 2, 7, 6,
        3, 0, 4, 3, 4, 7,
    ];
    if open {
        i.drain(6..12);
    }
    (i, p)
}

/// Butterfly surfaces at level 1 on the cube and on the open box, and rays
/// that run along shared edges and through kept vertices: 2,166
/// axis-aligned rays (origins on a 19 × 19 grid, from each of the six
/// sides), the ray through the top face's diagonal plane of the finding,
/// and rays whose origin is a kept vertex or whose `tmax` is the exact
/// distance to one. Every vertex the butterfly adds at a valence-5 corner
/// has a cosine in its mask, so its exact position is an interval; a ray in
/// a plane that holds such an edge, or a coordinate that is exactly an
/// `f32` tie, cannot be told by any precision. The reference decides every
/// ray (it was undecided at 256 bits), certified gives the reference's
/// answer on every one, bit for bit, and hits wherever watertight does (it
/// missed 14 on the open box, 4 on the cube).
#[test]
fn butterfly_rays_along_shared_edges_are_decided() {
    let g: Vec<f32> = (0..19).map(|i| -0.45 + 0.05 * i as f32).collect();
    let mut rays = Vec::new();
    for axis in 0..3 {
        for s in [1.0f32, -1.0] {
            for &a in &g {
                for &b in &g {
                    let (mut o, mut d) = ([0.0f32; 3], [0.0f32; 3]);
                    o[axis] = -2.0 * s;
                    d[axis] = s;
                    o[(axis + 1) % 3] = a;
                    o[(axis + 2) % 3] = b;
                    rays.push(Ray::new(Vec3::from_array(o), Vec3::from_array(d)));
                }
            }
        }
    }
    let down = Vec3::new(0.0, 0.0, -1.0);
    rays.push(Ray::new(Vec3::new(-0.2, -0.2, 2.0), down));
    let corner = Vec3::new(-0.5, -0.5, 0.5);
    rays.push(Ray::new(corner, down));
    let mut to_corner = Ray::new(Vec3::new(-0.5, -0.5, 2.0), down);
    to_corner.tmax = 1.5;
    rays.push(to_corner);
    for open in [false, true] {
        let (i, p) = cube_faces(open);
        let s = butterfly(&i, p, 1);
        let (mut hits, mut undecided, mut missed) = (0, 0, 0);
        for ray in &rays {
            let exact = match ulpray::exact::shape_reference(&s, ray) {
                Ok(e) => e.map(|e| e.hit),
                Err(_) => {
                    undecided += 1;
                    continue;
                }
            };
            let got = s.intersect(ray, Method::Certified);
            assert_eq!(got.is_some(), exact.is_some(), "open {open}: {ray:?}");
            if let (Some(g), Some(e)) = (got, exact) {
                hits += 1;
                assert_eq!(
                    (g.dg.prim, g.t, g.dg.p),
                    (e.dg.prim, e.t, e.dg.p),
                    "open {open}: {ray:?}"
                );
            }
            assert_eq!(
                s.intersect_p(ray, Method::Certified),
                exact.is_some(),
                "{ray:?}"
            );
            let w = s.intersect(ray, Method::Watertight);
            missed += usize::from(w.is_some() && got.is_none());
            if let (Some(w), Some(e)) = (w, exact) {
                assert!(
                    (w.t - e.t).abs() <= 4.0 * f32::EPSILON * e.t.max(1.0),
                    "{ray:?}"
                );
            }
        }
        println!("open {open}: {} rays, {hits} hits, undecided {undecided}, certified misses where watertight hits {missed}", rays.len());
        assert_eq!(undecided, 0, "open {open}");
        assert_eq!(missed, 0, "open {open}");
        assert!(hits >= 2166, "open {open}: {hits}");
    }
    // the ray of the finding: it crosses the top face at x = y = −0.2, where
    // the f32 methods and Embree hit at t = 1.4029179; the correctly
    // rounded t (the reference's, above) is within one ulp of that
    let (i, p) = cube_faces(false);
    let h = butterfly(&i, p, 1)
        .intersect(&rays[2166], Method::Certified)
        .unwrap();
    let found = 1.402_917_9f32;
    assert!(
        h.t == found || h.t == found.next_up() || h.t == found.next_down(),
        "{}",
        h.t
    );
    assert_eq!((h.dg.p.x, h.dg.p.y), (-0.2, -0.2));
}

/// Degenerate control faces (vertices on one line, decided exactly at
/// every scale) are a note at the directive: one face of two, and every
/// face (the surface then shows nothing), for Loop, the butterfly and
/// Catmull–Clark; a face of 10⁻³⁰ that is not degenerate is no note
/// (its area underflows `f32`).
#[test]
fn degenerate_control_faces_are_noted() {
    let notes = |shape: &str| {
        let scene =
            parse_source(&format!("WorldBegin\n{shape}\n"), "t.pbrt", Path::new(".")).unwrap();
        scene.notes.lines(&scene.files).join("\n")
    };
    let line = "\"point P\" [0 0 0 1 0 0 2 0 0]";
    for scheme in ["", "\"string scheme\" \"butterfly\""] {
        let all = notes(&format!(
            "Shape \"loopsubdiv\" {scheme} \"integer levels\" 1 \"integer indices\" [0 1 2] {line}"
        ));
        assert!(
            all.contains("every control face of Shape \"loopsubdiv\" is degenerate")
                && all.contains("t.pbrt:2:1"),
            "{all}"
        );
    }
    let one = notes("Shape \"loopsubdiv\" \"integer levels\" 1 \"integer indices\" [0 1 2 0 2 3] \"point P\" [0 0 0 1 0 0 1 1 0 2 2 0]");
    assert!(one.contains("1 degenerate (zero-area: vertices on one line) control face(s) of Shape \"loopsubdiv\", the first is face 1"), "{one}");
    let quad = notes("Shape \"catmullclark\" \"integer levels\" 1 \"integer nverts\" [4] \"integer indices\" [0 1 2 3] \"point P\" [0 0 0 1 0 0 2 0 0 3 0 0]");
    assert!(
        quad.contains("every control face of Shape \"catmullclark\" is degenerate"),
        "{quad}"
    );
    let tiny = notes("Shape \"loopsubdiv\" \"integer levels\" 1 \"integer indices\" [0 1 2] \"point P\" [0 0 0 1e-30 0 0 0 1e-30 0]");
    assert!(!tiny.contains("degenerate"), "{tiny}");
    let square = notes("Shape \"catmullclark\" \"integer levels\" 1 \"integer nverts\" [4] \"integer indices\" [0 1 2 3] \"point P\" [0 0 0 1 0 0 1 1 0 0 1 0]");
    assert!(!square.contains("degenerate"), "{square}");
}

/// A butterfly tension whose stencils take the surface past `f32`'s range
/// is an error at the parameter, in words (the refinement printed Rust's
/// `Vec3(NaN, …)` and `Bounds3 { … }`), on a torus whose every vertex has
/// valence 6 (where the tension is used).
#[test]
fn a_tension_past_f32s_range_is_an_error_in_words() {
    let (n, m) = (6, 6);
    let mut p = String::new();
    let mut idx = String::new();
    for i in 0..n {
        for j in 0..m {
            let (u, v) = (
                std::f32::consts::TAU * i as f32 / n as f32,
                std::f32::consts::TAU * j as f32 / m as f32,
            );
            p += &format!(
                "{} {} {} ",
                (2.0 + v.cos()) * u.cos(),
                (2.0 + v.cos()) * u.sin(),
                v.sin()
            );
            let id = |a: usize, b: usize| (a % n) * m + b % m;
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            idx += &format!("{a} {b} {c} {a} {c} {d} ");
        }
    }
    let src = |w: &str| {
        format!("WorldBegin\nShape \"loopsubdiv\" \"string scheme\" \"butterfly\" \"float tension\" {w} \"integer levels\" 1 \"point P\" [{p}] \"integer indices\" [{idx}]\n")
    };
    let e = error_of(&src("3e38"));
    assert!(
        e.starts_with(
            "t.pbrt:2:48: Shape \"loopsubdiv\": \"tension\" 3e38 makes the butterfly's stencils"
        ),
        "{e}"
    );
    assert!(!e.contains("Vec3") && !e.contains("Bounds3"), "{e}");
    let scene = parse_source(&src("1e6"), "t.pbrt", Path::new(".")).unwrap();
    assert!(scene.primitives[0].shape.refine().is_ok());
}
