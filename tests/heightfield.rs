//! Height fields: pbrt-v3's geometry, three intersectors (the refined mesh
//! in a BVH, the walk over cells, Embree's grid) against each other with the
//! exact answer as the judge, and every bad parameter a positioned error.

use std::path::Path;

use glam::Vec3;
use ulpray::embree::{Device, EmbreeScene, SceneConfig};
use ulpray::geometry::Ray;
use ulpray::render::{encode_png, render, Camera, Options};
use ulpray::scene::{parse_file, parse_source, Scene};
use ulpray::shapes::Heightfield;
use ulpray::verify::catalog::Rng;
use ulpray::verify::scene_reference;
use ulpray::{Method, ShapeKind};

fn houdini() -> Scene {
    parse_file(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/houdini/test_heightfield.pbrt"),
    )
    .unwrap()
}

/// The houdini terrain with the walk over cells as its intersector.
fn houdini_cells() -> Scene {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/houdini/test_heightfield.pbrt");
    let src = std::fs::read_to_string(&path).unwrap();
    let src = src.replace(
        "Shape \"heightfield\"",
        "Shape \"heightfield\" \"string intersector\" \"cells\"",
    );
    parse_source(&src, "cells", path.parent().unwrap()).unwrap()
}

fn terrain(scene: &Scene) -> (usize, &Heightfield) {
    scene
        .primitives
        .iter()
        .enumerate()
        .find_map(|(i, p)| match p.shape.kind() {
            ShapeKind::Refined(ulpray::shapes::RefinedRef::Heightfield(h)) => Some((i, h)),
            _ => None,
        })
        .expect("a heightfield")
}

/// Camera rays at `n × n` pixel centres, and as many random rays from a box
/// around the terrain aimed at points on it (seed 11).
fn rays(scene: &Scene, n: u32) -> Vec<Ray> {
    let cam = Camera::new(&scene.camera.unwrap(), &scene.film);
    let (sx, sy) = (
        scene.film.xres as f32 / n as f32,
        scene.film.yres as f32 / n as f32,
    );
    let mut out: Vec<Ray> = (0..n * n)
        .map(|k| cam.ray(((k % n) as f32 + 0.5) * sx, ((k / n) as f32 + 0.5) * sy))
        .collect();
    let (i, _) = terrain(scene);
    let b = scene.primitives[i].shape.world_bound();
    let mut rng = Rng::new(11);
    for _ in 0..n * n {
        let c = b.centroid().as_dvec3();
        let o = c + rng.direction() * 6.0;
        let e = b.diagonal().as_dvec3() * 0.5;
        let t = c + glam::DVec3::new(
            rng.range(-1.0, 1.0) * e.x,
            rng.range(-1.0, 1.0) * e.y,
            rng.range(-1.0, 1.0) * e.z,
        );
        out.push(Ray::new(o.as_vec3(), (t - o).as_vec3()));
    }
    out
}

#[test]
fn the_houdini_terrain_refines_as_pbrt_v3_does() {
    let scene = houdini();
    let (i, h) = terrain(&scene);
    assert_eq!(h.size(), (60, 60));
    let data = scene.primitives[i].shape.refine().unwrap();
    assert_eq!(data.tris.len(), 2 * 59 * 59);
    // vertex (x, y) at (x/59, y/59, Pz[x + 60 y]), placed by the transform
    let t = scene.primitives[i].shape.common().object_to_world;
    for (x, y) in [(0, 0), (59, 0), (0, 59), (17, 42), (59, 59)] {
        let k = x + 60 * y;
        let obj = Vec3::new(x as f32 / 59.0, y as f32 / 59.0, h.heights()[k]);
        assert_eq!(data.p[k], t.point(obj));
        assert_eq!(data.uv.as_ref().unwrap()[k], glam::Vec2::new(obj.x, obj.y));
    }
    // cell (x, y) = (3, 5): the lower triangle, then the upper one, split
    // along (x, y)–(x+1, y+1)
    let c = 3 + 5 * 59;
    let v = |x: u32, y: u32| x + 60 * y;
    assert_eq!(data.tris[2 * c], [v(3, 5), v(4, 5), v(4, 6)]);
    assert_eq!(data.tris[2 * c + 1], [v(3, 5), v(4, 6), v(3, 6)]);
    assert_eq!(h.triangle(3, 5, false), 2 * c as u32);
}

/// The walk over cells and the refined mesh in a BVH test the same triangles:
/// on every ray, with every triangle method, the same triangle at the same t.
#[test]
fn the_walk_over_cells_answers_what_the_mesh_answers() {
    let (mesh, cells) = (houdini(), houdini_cells());
    let (im, _) = terrain(&mesh);
    let (ic, _) = terrain(&cells);
    let rays = rays(&mesh, 80);
    let mut hits = 0;
    for m in Method::TRIANGLE {
        for r in &rays {
            let a = mesh.primitives[im].shape.intersect(r, m);
            let b = cells.primitives[ic].shape.intersect(r, m);
            assert_eq!(
                a.map(|h| (h.t, h.dg.prim)),
                b.map(|h| (h.t, h.dg.prim)),
                "{m} {r:?}"
            );
            assert_eq!(
                mesh.primitives[im].shape.intersect_p(r, m),
                cells.primitives[ic].shape.intersect_p(r, m)
            );
            hits += usize::from(a.is_some());
        }
    }
    println!(
        "{} rays × 4 methods, {hits} hits, none different",
        rays.len()
    );
    assert!(hits > rays.len(), "too few rays hit the terrain: {hits}");
}

/// Both intersectors render the same image, byte for byte.
#[test]
fn both_intersectors_render_the_same_image() {
    let opts = Options {
        resolution: Some((64, 48)),
        ..Options::default()
    };
    let a = encode_png(&render(&houdini(), &opts, None).0, true).unwrap();
    let b = encode_png(&render(&houdini_cells(), &opts, None).0, true).unwrap();
    assert_eq!(a, b);
}

/// Our path, Embree's grid (mirrored to split cells as pbrt does) and Embree's
/// triangles, with the exact answer deciding each disagreement.
#[test]
fn embree_grid_and_triangles_hit_the_cells_ours_hit() {
    let scene = houdini();
    let device = Device::new().unwrap();
    let grid = EmbreeScene::new(&scene, &device, SceneConfig::default()).unwrap();
    let tris_config = SceneConfig {
        heightfields_as_triangles: true,
        ..SceneConfig::default()
    };
    let tris = EmbreeScene::new(&scene, &device, tris_config).unwrap();
    assert!(grid.unsupported.is_empty() && tris.unsupported.is_empty());
    let rays = rays(&scene, 80);
    let key = |h: Option<(usize, ulpray::Hit)>| h.map(|(i, h)| (i, h.dg.prim));
    let mut tally = [[0usize; 4]; 2];
    for r in &rays {
        let ours = key(scene.intersect(r, Method::Watertight));
        for (k, e) in [&grid, &tris].iter().enumerate() {
            let theirs = key(e.intersect(r).unwrap());
            if ours == theirs {
                tally[k][0] += 1;
                continue;
            }
            let exact = scene_reference(&scene, r)
                .unwrap()
                .map(|(i, h)| (i, h.hit.dg.prim));
            let who = match (ours == exact, theirs == exact) {
                (true, _) => 1,
                (_, true) => 2,
                _ => 3,
            };
            tally[k][who] += 1;
        }
    }
    println!(
        "{} rays; [same, ours right, Embree right, neither]: grid {:?}, triangles {:?}",
        rays.len(),
        tally[0],
        tally[1]
    );
    for t in tally {
        assert_eq!(t[3], 0, "neither is right: {tally:?}");
        assert!(t[1] + t[2] <= 2 * MEASURED_DIFFER + 2, "{tally:?}");
    }
}

/// Disagreements measured on the 12,800 rays, grid and triangles together
/// (one, on the grid, where ours is right); Embree's multi-threaded build is
/// allowed twice that and two more.
const MEASURED_DIFFER: usize = 1;

/// The exact answer on the refined mesh agrees with the watertight path on
/// every camera ray of the terrain.
#[test]
fn the_reference_judges_the_refined_mesh() {
    let scene = houdini();
    let cam = Camera::new(&scene.camera.unwrap(), &scene.film);
    let (mut hits, mut differ) = (0, 0);
    for k in 0..40 * 30 {
        let r = cam.ray((k % 40) as f32 * 8.0 + 4.0, (k / 40) as f32 * 8.0 + 4.0);
        let ours = scene
            .intersect(&r, Method::Watertight)
            .map(|(i, h)| (i, h.dg.prim));
        let exact = scene_reference(&scene, &r)
            .unwrap()
            .map(|(i, h)| (i, h.hit.dg.prim));
        hits += usize::from(exact.is_some());
        differ += usize::from(ours != exact);
    }
    println!("1200 camera rays: {hits} exact hits, {differ} differ from watertight");
    assert!(hits >= 150, "too few rays hit the terrain: {hits}");
    assert_eq!(differ, 0);
}

fn error_of(src: &str) -> String {
    parse_source(src, "t.pbrt", Path::new("."))
        .map(|_| String::from("no error"))
        .unwrap_or_else(|e| e.to_string())
}

#[test]
fn bad_parameters_are_positioned_errors() {
    let cases = [
        (
            "WorldBegin\nShape \"heightfield\" \"integer nu\" 1 \"integer nv\" 2 \"float Pz\" [0 0]",
            "t.pbrt:2:1: Shape \"heightfield\": invalid heightfield: nu = 1 and nv = 2: each must be at least 2",
        ),
        (
            "WorldBegin\nShape \"heightfield\" \"integer nu\" 2 \"integer nv\" 2 \"float Pz\" [0 0 0]",
            "t.pbrt:2:1: Shape \"heightfield\": invalid heightfield: \"Pz\" has 3 values, not nu·nv = 2·2",
        ),
        (
            "WorldBegin\nShape \"heightfield\" \"integer nv\" 2 \"float Pz\" [0 0 0 0]",
            "t.pbrt:2:1: Shape \"heightfield\": \"nu\" is missing; it must be at least 2",
        ),
        (
            "WorldBegin\nShape \"heightfield\" \"integer nu\" -3 \"integer nv\" 2 \"float Pz\" [0 0]",
            "t.pbrt:2:21: Shape \"heightfield\": \"nu\" is -3; it must be at least 2",
        ),
        (
            "WorldBegin\nShape \"heightfield\" \"integer nu\" 2 \"integer nv\" 2",
            "t.pbrt:2:1: Shape \"heightfield\" needs \"float Pz\"",
        ),
        (
            "WorldBegin\nShape \"heightfield\" \"integer nu\" 2 \"integer nv\" 2 \"float Pz\" [0 0 0 0]\n  \"string intersector\" \"dda\"",
            "t.pbrt:3:3: Shape \"heightfield\": \"intersector\" is \"dda\", not \"mesh\" or \"cells\"",
        ),
    ];
    for (src, want) in cases {
        assert_eq!(error_of(src), want, "{src}");
    }
}

/// Heights that are finite in object space but not once scaled: the
/// refinement fails when the first ray reaches the terrain, and the scene
/// reports it at the shape's directive.
#[test]
fn a_refinement_that_fails_is_reported_at_the_directive() {
    let src = "WorldBegin\nScale 1 1 1e10\nShape \"heightfield\" \"integer nu\" 2 \"integer nv\" 2 \"float Pz\" [0 0 0 3e30]";
    let scene = parse_source(src, "t.pbrt", Path::new(".")).unwrap();
    assert!(scene.refinement_errors().is_empty());
    let r = Ray::new(Vec3::new(0.5, 0.5, -1.0), Vec3::Z);
    assert!(scene.intersect(&r, Method::Watertight).is_none());
    let errors: Vec<String> = scene
        .refinement_errors()
        .iter()
        .map(|e| e.to_string())
        .collect();
    assert_eq!(
        errors,
        ["t.pbrt:3:1: Shape \"heightfield\": refining heightfield failed: degenerate heightfield: a transformed position is not finite"]
    );
}

/// Refinement is lazy and happens once: no shape is refined at load, a ray
/// that misses a shape's box leaves it unrefined, and threads that reach it
/// together share one refined mesh.
#[test]
fn refinement_is_lazy_once_and_shared_between_threads() {
    let src = "WorldBegin\nShape \"heightfield\" \"integer nu\" 3 \"integer nv\" 2 \"float Pz\" [0 1 0 0 1 0]\nTranslate 100 0 0\nShape \"heightfield\" \"integer nu\" 2 \"integer nv\" 2 \"float Pz\" [0 0 0 0]";
    let scene = parse_source(src, "t.pbrt", Path::new(".")).unwrap();
    let refined = |s: &Scene| {
        s.lazy_primitives()
            .map(|(_, l)| l.is_refined())
            .collect::<Vec<_>>()
    };
    assert_eq!(refined(&scene), [false, false]);
    let r = Ray::new(Vec3::new(0.5, 0.5, 5.0), -Vec3::Z);
    let hit = scene.intersect(&r, Method::Watertight).unwrap();
    assert_eq!(hit.0, 0);
    assert_eq!(refined(&scene), [true, false]);
    let meshes: Vec<_> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..8)
            .map(|_| s.spawn(|| scene.primitives[1].shape.refine().unwrap()))
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    assert!(meshes.iter().all(|m| std::sync::Arc::ptr_eq(m, &meshes[0])));
    assert_eq!(refined(&scene), [true, true]);
}
