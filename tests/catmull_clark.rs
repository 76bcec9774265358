//! Catmull–Clark: the rules by hand, the limit masks, creases, n-gons,
//! errors, and the surface against Embree's own subdivision surface.

use std::collections::HashMap;
use std::path::Path;

use glam::Vec3;
use ulpray::geometry::Transform;
use ulpray::scene::parse_source;
use ulpray::shapes::refined::subdiv::catmull_clark::{limit, step};
use ulpray::shapes::refined::subdiv::{CatmullClark, PolyMesh};
use ulpray::verify::refined::catmull_clark_convergence;
use ulpray::{ShapeCommon, ShapeId};

fn cube(creases: HashMap<(u32, u32), f32>) -> PolyMesh {
    PolyMesh {
        creases,
        ..ulpray::verify::refined::cube_control()
    }
}

/// One step on the cube [−1, 1]³, by hand: a corner (valence 3) goes to
/// `(F + 2R + (n − 3) V)/n = (⅓ + 2·⅔)/3 = 5/9` in each coordinate; the edge
/// from (1,1,1) to (1,1,−1) gets `(a + b + f₁ + f₂)/4 = (¾, ¾, 0)`; each face
/// point is the face's centre; 24 quads.
#[test]
fn smooth_rules_by_hand_on_the_cube() {
    let m = step(&cube(HashMap::new())).unwrap();
    assert_eq!(m.faces.len(), 24);
    let close = |a: Vec3, b: Vec3| (a - b).length() < 1e-6;
    assert!(close(m.p[7], Vec3::splat(5.0 / 9.0)), "{:?}", m.p[7]);
    assert!(m.p.iter().any(|&q| close(q, Vec3::new(0.75, 0.75, 0.0))));
    assert!(m.p.iter().any(|&q| close(q, Vec3::new(1.0, 0.0, 0.0))));
}

/// The limit mask on a regular vertex, by hand: a 4 × 4 grid of quads, flat
/// but for the centre vertex raised by 1; its limit height is
/// `n²/(n(n+5)) = 16/36 = 4/9`, an edge neighbour's share of the centre is
/// `4/36`, a diagonal neighbour's `1/36`.
#[test]
fn the_limit_mask_by_hand() {
    let n = 5u32;
    let at = |i: u32, j: u32| i + j * n;
    let mut p: Vec<Vec3> = (0..n * n)
        .map(|k| Vec3::new((k % n) as f32, (k / n) as f32, 0.0))
        .collect();
    p[at(2, 2) as usize].z = 1.0;
    let faces = (0..n - 1)
        .flat_map(|j| {
            (0..n - 1).map(move |i| vec![at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)])
        })
        .collect();
    let l = limit(&PolyMesh {
        p,
        faces,
        creases: HashMap::new(),
    })
    .unwrap();
    let z = |i, j| l[at(i, j) as usize].z;
    assert!((z(2, 2) - 4.0 / 9.0).abs() < 1e-6);
    assert!((z(3, 2) - 1.0 / 9.0).abs() < 1e-6);
    assert!((z(3, 3) - 1.0 / 36.0).abs() < 1e-6);
    // a boundary vertex of the grid (two boundary edges, two faces): the curve's (a + 4v + b)/6
    assert_eq!(z(2, 0), 0.0);
}

/// A sharp crease (sharpness 10 on the cube's edge (0, 1), which the first
/// steps keep sharp): its edge point is the midpoint, and its end vertices,
/// with one sharp edge each, stay smooth; with three sharp edges at a
/// corner, the corner stays put.
#[test]
fn creases_by_hand() {
    let one: HashMap<_, _> = [((0, 1), 10.0)].into_iter().collect();
    let m = step(&cube(one)).unwrap();
    assert!(m
        .p
        .iter()
        .any(|&q| (q - Vec3::new(0.0, -1.0, -1.0)).length() < 1e-6));
    // a corner with three sharp edges stays put
    let three: HashMap<_, _> = [((0, 1), 10.0), ((0, 2), 10.0), ((0, 4), 10.0)]
        .into_iter()
        .collect();
    let m = step(&cube(three)).unwrap();
    assert_eq!(m.p[0], Vec3::splat(-1.0));
    // two sharp edges make a crease vertex: ¾ v + ⅛ (a + b)
    let two: HashMap<_, _> = [((0, 1), 10.0), ((0, 2), 10.0)].into_iter().collect();
    let m = step(&cube(two)).unwrap();
    assert!(
        (m.p[0] - Vec3::new(-0.75, -0.75, -1.0)).length() < 1e-6,
        "{:?}",
        m.p[0]
    );
    // the children of a sharpness-10 edge carry 9
    assert!(m.creases.values().all(|&s| s == 9.0));
}

/// n-gons become quads in one step: a pentagonal prism (two pentagons, five
/// quads) gives 5·2 + 4·5 = 30 quads.
#[test]
fn n_gons_become_quads() {
    let mut p = Vec::new();
    for z in [-1.0f32, 1.0] {
        for k in 0..5 {
            let a = k as f32 * std::f32::consts::TAU / 5.0;
            p.push(Vec3::new(a.cos(), a.sin(), z));
        }
    }
    let mut faces = vec![vec![4, 3, 2, 1, 0], vec![5, 6, 7, 8, 9]];
    for k in 0..5u32 {
        let n = (k + 1) % 5;
        faces.push(vec![k, n, 5 + n, 5 + k]);
    }
    let m = step(&PolyMesh {
        p,
        faces,
        creases: HashMap::new(),
    })
    .unwrap();
    assert_eq!(m.faces.len(), 30);
    assert!(m.faces.iter().all(|f| f.len() == 4));
}

fn error_of(src: &str) -> String {
    parse_source(src, "t.pbrt", Path::new("."))
        .map(|_| String::from("no error"))
        .unwrap_or_else(|e| e.to_string())
}

#[test]
fn bad_input_is_a_positioned_error() {
    let p = "\"point P\" [0 0 0 1 0 0 1 1 0 0 1 0 2 0 0]";
    let shape = |nv: &str, idx: &str, rest: &str| {
        format!("WorldBegin\nShape \"catmullclark\" \"integer nverts\" [{nv}] \"integer indices\" [{idx}] {p} {rest}")
    };
    assert_eq!(error_of(&shape("4", "0 1 2 3", "")), "no error");
    let cases = [
        (shape("4", "0 1 2", ""), "\"nverts\" must give each face 3 or more vertices and sum to the 3 indices (it sums to 4)"),
        (shape("4", "0 1 2 9", ""), "index 9 is out of range for 5 vertices"),
        (shape("4 3", "0 1 2 3 0 1 4", ""), "invalid catmullclark: faces 0 and 1 both run from vertex 0 to 1: their orientations disagree"),
        (shape("4", "0 1 1 3", ""), "invalid catmullclark: face 0 names vertex 1 twice"),
        (shape("4", "0 1 2 3", "\"integer creaseedges\" [0 2] \"float creaseweights\" [1]"), "invalid catmullclark: the crease (0, 2) is not an edge"),
        (shape("4", "0 1 2 3", "\"integer creaseedges\" [0 1] \"float creaseweights\" [1 2]"), "2 crease indices and 2 weights: a pair of indices per weight"),
    ];
    for (src, want) in cases {
        let got = error_of(&src);
        assert!(
            got.starts_with("t.pbrt:2:") && got.ends_with(want),
            "{src}\n got: {got}\nwant: {want}"
        );
    }
}

fn torus() -> CatmullClark {
    let c = ShapeCommon::new(Transform::IDENTITY, false, ShapeId(1));
    CatmullClark::new(ulpray::verify::refined::torus_control(), 1, c).unwrap()
}

/// On the torus of 8 × 8 quads every vertex is regular, so Embree's bicubic
/// patches are the exact limit surface (up to its tessellation at rate 128).
/// Measured (400 rays, seed 3): the median `|Δt|` over the size falls from
/// level to level by 3.87, 4.40, 4.05, 4.33 and 5.05 (levels 1→2 … 5→6), to
/// 2.7·10⁻⁶ at level 6 (max 3.1·10⁻⁵); asserted: at least 3 for each step
/// from level 2 on, and at level 6 a median of at most 4·10⁻⁶ and a max of at
/// most 5·10⁻⁵.
#[test]
fn converges_to_embrees_surface_at_about_four_to_the_minus_k() {
    let rows = catmull_clark_convergence(&torus(), 6, 128.0, 400, 3).unwrap();
    for r in &rows {
        println!(
            "level {}: {} triangles, {} rays both hit, {} one of the two; |dt|/size median {:.2e}, p99 {:.2e}, max {:.2e}",
            r.level, r.triangles, r.both, r.one, r.dt.median, r.dt.p99, r.dt.max
        );
    }
    assert!(rows.iter().all(|r| r.both > 100));
    for k in 1..5 {
        let ratio = rows[k].dt.median / rows[k + 1].dt.median;
        println!("level {} → {}: the median falls {ratio:.2}×", k + 1, k + 2);
        assert!(ratio >= 3.0, "level {} to {}: {ratio}", k + 1, k + 2);
    }
    // the limit positions matter: without them (the level's control points
    // as the mesh) the level-6 median is 5.1e-6 and the max 7.2e-5
    assert!(rows[5].dt.median <= 4e-6, "{}", rows[5].dt.median);
    assert!(rows[5].dt.max <= 5e-5, "{}", rows[5].dt.max);
}

/// The refined surface traces as a mesh through every path: one ray, the
/// cube's top face at its centre (the limit there is below 1: the cube
/// shrinks), the same answer from ours, the reference and Embree's triangles.
#[test]
fn traces_as_a_mesh() {
    let src = "WorldBegin\nShape \"catmullclark\" \"integer levels\" 3 \"integer nverts\" [4 4 4 4 4 4] \"integer indices\" [0 2 3 1 4 5 7 6 0 1 5 4 2 6 7 3 0 4 6 2 1 3 7 5] \"point P\" [-1 -1 -1 1 -1 -1 -1 1 -1 1 1 -1 -1 -1 1 1 -1 1 -1 1 1 1 1 1]";
    let scene = parse_source(src, "t.pbrt", Path::new(".")).unwrap();
    let r = ulpray::Ray::new(Vec3::new(0.01, 0.02, 5.0), -Vec3::Z);
    let ours = scene.intersect(&r, ulpray::Method::Watertight).unwrap();
    assert!(
        ours.1.dg.p.z < 1.0 && ours.1.dg.p.z > 0.5,
        "{:?}",
        ours.1.dg.p
    );
    let exact = ulpray::verify::scene_reference(&scene, &r)
        .unwrap()
        .unwrap();
    assert_eq!(ours.1.dg.prim, exact.1.hit.dg.prim);
    let device = ulpray::embree::Device::new().unwrap();
    let e = ulpray::embree::EmbreeScene::new(&scene, &device, Default::default()).unwrap();
    assert_eq!(
        e.intersect(&r).unwrap().map(|h| h.1.dg.prim),
        Some(ours.1.dg.prim)
    );
    assert_eq!(
        scene.primitives[0].shape.refine().unwrap().tris.len(),
        6 * 64 * 2
    );
}

/// Every `f32` control point at every level against the exact Catmull–Clark
/// subdivision (reference/src/subdiv.rs, rationals): the cube (valence 3),
/// the torus (valence 4), a pentagonal prism (n-gons), a cube with a
/// sharpness-2.5 and a sharpness-0.5 crease, and a 3 × 3 grid with its
/// boundary; levels 1 to 3. Measured: at most 1.14 ulps (the torus at level
/// 3); asserted: 2.
#[test]
fn every_f32_vertex_is_within_a_measured_bound_of_the_exact_subdivision() {
    let c = ShapeCommon::new(Transform::IDENTITY, false, ShapeId(1));
    let mut prism = PolyMesh {
        p: Vec::new(),
        faces: vec![vec![4, 3, 2, 1, 0], vec![5, 6, 7, 8, 9]],
        creases: HashMap::new(),
    };
    for z in [-1.0f32, 1.0] {
        for k in 0..5 {
            let a = k as f32 * std::f32::consts::TAU / 5.0;
            prism.p.push(Vec3::new(a.cos(), a.sin(), z));
        }
    }
    for k in 0..5u32 {
        let n = (k + 1) % 5;
        prism.faces.push(vec![k, n, 5 + n, 5 + k]);
    }
    let grid = {
        let at = |i: u32, j: u32| i + 4 * j;
        PolyMesh {
            p: (0..16)
                .map(|k| Vec3::new((k % 4) as f32, (k / 4) as f32, ((k * 7) % 5) as f32 * 0.1))
                .collect(),
            faces: (0..3)
                .flat_map(|j| {
                    (0..3)
                        .map(move |i| vec![at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)])
                })
                .collect(),
            creases: HashMap::new(),
        }
    };
    let creased: HashMap<_, _> = [((0, 1), 2.5), ((0, 2), 0.5)].into_iter().collect();
    let meshes = [
        ("cube", cube(HashMap::new())),
        ("torus", ulpray::verify::refined::torus_control()),
        ("prism", prism),
        ("creased cube", cube(creased)),
        ("grid", grid),
    ];
    let mut worst = 0.0f64;
    for (name, m) in meshes {
        for levels in 1..=3 {
            let s = CatmullClark::new(m.clone(), levels, c).unwrap();
            let u =
                ulpray::verify::refined::catmull_clark_vertex_ulps(&s).expect("both paths take it");
            println!("{name}, level {levels}: {u:.2} ulps");
            worst = worst.max(u);
        }
    }
    assert!(worst <= 2.0, "{worst}");
}

/// Levels past 2²⁶ triangles are an error at the directive, not an abort.
#[test]
fn too_many_levels_are_an_error_not_an_abort() {
    let t = ulpray::verify::refined::torus_control();
    let e = CatmullClark::new(
        t,
        10,
        ShapeCommon::new(Transform::IDENTITY, false, ShapeId(1)),
    )
    .unwrap_err();
    assert!(
        e.to_string()
            .contains("10 levels make 134217728 triangles: at most 67108864"),
        "{e}"
    );
}
