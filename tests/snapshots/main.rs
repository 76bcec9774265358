//! Snapshot tests: a render of each quadric, of the houdini quadric scenes
//! and of the default scene, locked as PNG bytes plus a readable summary
//! (hit counts, per-shape coverage, mean depth) that a review can diff.

use std::fmt::Write;
use std::path::Path;

use ulpray::render::{encode_png, render, sample_offset, Adaptive, Camera, EdgeKey, Mode, Options};
use ulpray::scene::{default_scene, parse_file, parse_source, Scene};
use ulpray::Method;

fn summary(scene: &Scene, opts: &Options) -> String {
    let (image, stats) = render(scene, opts, None);
    let mut s = String::new();
    let _ = writeln!(
        s,
        "resolution {}x{}, {} spp, mode {}, method {}",
        image.width, image.height, opts.spp, opts.mode, opts.method
    );
    let _ = writeln!(
        s,
        "camera rays {}, shadow rays {}",
        stats.camera_rays, stats.shadow_rays
    );
    for p in &scene.primitives {
        let n = stats.hits.get(&p.shape.id()).copied().unwrap_or(0);
        // of the camera rays (for a uniform render: pixels × spp)
        let cover = n as f64 / stats.camera_rays as f64;
        let _ = writeln!(
            s,
            "shape {} {}: {} hits, coverage {:.4}",
            p.shape.id(),
            p.shape.name(),
            n,
            cover
        );
    }
    let hits = stats.camera_rays - stats.misses;
    let _ = writeln!(s, "misses {}", stats.misses);
    if hits > 0 {
        let _ = writeln!(s, "mean depth {:.4}", stats.depth_sum / hits as f64);
    }
    for line in scene.notes.lines(&scene.files) {
        // positions only: the directory differs between machines
        let line = line.replace(&*scene.files[0], "<scene>");
        let _ = writeln!(s, "{line}");
    }
    s
}

fn check(name: &str, scene: &Scene, w: u32, h: u32) {
    let opts = Options {
        mode: Mode::Shaded,
        spp: 2,
        method: Method::QForm,
        resolution: Some((w, h)),
        adaptive: None,
    };
    let (image, _) = render(scene, &opts, None);
    let png = encode_png(&image, true).expect("encode");
    insta::assert_binary_snapshot!(&format!("{name}.png"), png);
    insta::assert_snapshot!(format!("{name}_summary"), summary(scene, &opts));
    // the normal AOV of the same view, locked by its summary only
    let n = Options {
        mode: Mode::Normal,
        ..opts
    };
    let (nimg, _) = render(scene, &n, None);
    let mean = nimg.pixels.iter().fold(glam::Vec3::ZERO, |a, p| a + *p) / nimg.pixels.len() as f32;
    insta::assert_snapshot!(
        format!("{name}_normal_mean"),
        format!("{:.4} {:.4} {:.4}", mean.x, mean.y, mean.z)
    );
}

/// One quadric under a camera, lit by a point light, on a ground disk.
fn one_shape(shape: &str) -> Scene {
    let src = format!(
        r#"LookAt 0 -5 3  0 0 0.3  0 0 1
Camera "perspective" "float fov" [ 40 ]
WorldBegin
LightSource "point" "point from" [ -3 -4 6 ] "rgb I" [ 60 60 60 ]
AttributeBegin
  Material "matte" "rgb Kd" [ 0.4 0.4 0.4 ]
  Translate 0 0 -1.01
  Shape "disk" "float radius" [ 5 ]
AttributeEnd
AttributeBegin
  Material "matte" "rgb Kd" [ 0.8 0.4 0.2 ]
  Rotate 35 0 0 1
  {shape}
AttributeEnd
WorldEnd
"#
    );
    parse_source(&src, "snapshot.pbrt", Path::new(".")).expect("scene parses")
}

#[test]
fn sphere() {
    check(
        "sphere",
        &one_shape(
            r#"Shape "sphere" "float zmin" [ -0.7 ] "float zmax" [ 0.8 ] "float phimax" [ 290 ]"#,
        ),
        96,
        72,
    );
}

#[test]
fn cylinder() {
    check(
        "cylinder",
        &one_shape(r#"Shape "cylinder" "float radius" [ 0.8 ] "float phimax" [ 270 ]"#),
        96,
        72,
    );
}

#[test]
fn disk() {
    check(
        "disk",
        &one_shape(
            r#"Rotate 60 1 0 0 Shape "disk" "float radius" [ 1 ] "float innerradius" [ 0.3 ] "float phimax" [ 300 ]"#,
        ),
        96,
        72,
    );
}

#[test]
fn cone() {
    check(
        "cone",
        &one_shape(
            r#"Translate 0 0 -1 Shape "cone" "float height" [ 1.8 ] "float phimax" [ 300 ]"#,
        ),
        96,
        72,
    );
}

#[test]
fn paraboloid() {
    check(
        "paraboloid",
        &one_shape(
            r#"Translate 0 0 -1 Shape "paraboloid" "float radius" [ 1 ] "float zmin" [ 0.2 ] "float zmax" [ 1.8 ] "float phimax" [ 300 ]"#,
        ),
        96,
        72,
    );
}

#[test]
fn hyperboloid() {
    check(
        "hyperboloid",
        &one_shape(
            r#"Shape "hyperboloid" "point p1" [ 1 0 -1 ] "point p2" [ 0 1 1 ] "float phimax" [ 300 ]"#,
        ),
        96,
        72,
    );
}

#[test]
fn default_scene_render() {
    check(
        "default_scene",
        &default_scene().expect("default scene"),
        160,
        90,
    );
}

fn houdini(name: &str) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/houdini")
        .join(format!("{name}.pbrt"));
    let scene = parse_file(&path).expect("houdini scene parses");
    check(name, &scene, 80, 60);
}

#[test]
fn houdini_cone_caps() {
    houdini("test_cone_caps");
}

#[test]
fn houdini_cylinder_caps() {
    houdini("test_cylinder_caps");
}

#[test]
fn houdini_sphere_xformed() {
    houdini("test_sphere_xformed");
}

#[test]
fn houdini_circle() {
    houdini("test_circle");
}

/// Rendering twice gives the same bytes (determinism across threads).
#[test]
fn renders_are_deterministic() {
    let s = default_scene().expect("default scene");
    let opts = Options {
        resolution: Some((64, 36)),
        ..Options::default()
    };
    let a = encode_png(&render(&s, &opts, None).0, true).unwrap();
    let b = encode_png(&render(&s, &opts, None).0, true).unwrap();
    assert_eq!(a, b);
}

fn data_scene(rel: &str) -> Scene {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(rel);
    parse_file(&path).expect("scene parses")
}

#[test]
fn killeroo_mesh() {
    check(
        "killeroo_mesh",
        &data_scene("derived/killeroo-simple-mesh.pbrt"),
        96,
        96,
    );
}

#[test]
fn houdini_trianglemesh() {
    check(
        "test_trianglemesh",
        &data_scene("houdini/test_trianglemesh.pbrt"),
        80,
        60,
    );
}

#[test]
fn houdini_trianglemesh_with_normals_and_uvs() {
    check(
        "test_trianglemesh_vtxN_vtxUV",
        &data_scene("houdini/test_trianglemesh_vtxN_vtxUV.pbrt"),
        80,
        60,
    );
}

#[test]
fn houdini_heightfield() {
    check(
        "test_heightfield",
        &data_scene("houdini/test_heightfield.pbrt"),
        80,
        60,
    );
}

#[test]
fn houdini_nurbs() {
    check("test_nurbs", &data_scene("houdini/test_nurbs.pbrt"), 80, 60);
}

#[test]
fn houdini_loopsubdiv() {
    check(
        "test_loopsubdiv",
        &data_scene("houdini/test_loopsubdiv.pbrt"),
        80,
        60,
    );
}

#[test]
fn killeroo_simple_with_its_killeroos() {
    check(
        "killeroo_simple",
        &data_scene("pbrt-v3/killeroo-simple.pbrt"),
        96,
        96,
    );
}

#[test]
fn butterfly_and_loop_side_by_side() {
    check(
        "butterfly_icosahedron",
        &data_scene("derived/butterfly-icosahedron.pbrt"),
        80,
        60,
    );
}

#[test]
fn catmull_clark_shapes() {
    check(
        "catmull_clark_shapes",
        &data_scene("derived/catmull-clark-shapes.pbrt"),
        80,
        60,
    );
}

/// killeroo-simple with its killeroos at `nlevels`: "auto" (an extension)
/// or the file's fixed level replaced by 3.
fn killeroo_levels(levels: &str) -> Scene {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/pbrt-v3");
    let main = std::fs::read_to_string(dir.join("killeroo-simple.pbrt")).unwrap();
    let geo = std::fs::read_to_string(dir.join("geometry/killeroo.pbrt")).unwrap();
    let geo = geo.replace("\"integer nlevels\" [1 ]", levels);
    let text = main.replace("Include \"geometry/killeroo.pbrt\"", &geo);
    parse_source(&text, "killeroo-levels", &dir).unwrap()
}

/// Level of detail: at 48 × 48 the killeroos' longest control edge spans
/// under 4 pixels, so "auto" picks level 2 where the fixed level is 3; both
/// images are locked, and they differ only in a few pixels (measured: see
/// the printed count; asserted: under 3% of the pixels).
#[test]
fn killeroo_level_of_detail() {
    let auto = killeroo_levels("\"string nlevels\" \"auto\"");
    let fixed = killeroo_levels("\"integer nlevels\" [3]");
    let film = ulpray::scene::FilmDesc {
        xres: 48,
        yres: 48,
        ..auto.film.clone()
    };
    let chosen = auto.choose_levels(&film);
    println!("auto levels at 48 × 48: {chosen:?}");
    assert_eq!(chosen.len(), 2);
    assert!(
        chosen
            .iter()
            .all(|&(_, l, px)| l == 2 && px > 2.0 && px <= 4.0),
        "{chosen:?}"
    );
    check("killeroo_lod_auto", &auto, 48, 48);
    check("killeroo_lod_fixed3", &fixed, 48, 48);
    let opts = Options {
        mode: Mode::Shaded,
        spp: 2,
        method: Method::QForm,
        resolution: Some((48, 48)),
        adaptive: None,
    };
    let (a, _) = render(&auto, &opts, None);
    let (b, _) = render(&fixed, &opts, None);
    let differ = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .filter(|(x, y)| (**x - **y).abs().max_element() > 1.0 / 255.0)
        .count();
    let tris = |s: &Scene| -> usize {
        s.primitives
            .iter()
            .map(|p| p.shape.refine().map_or(0, |d| d.tris.len()))
            .filter(|&n| n > 100)
            .sum()
    };
    println!(
        "48 × 48: {differ} of {} pixels differ; killeroo triangles auto {} against fixed {}",
        a.pixels.len(),
        tris(&auto),
        tris(&fixed)
    );
    assert!(differ * 100 < a.pixels.len() * 3, "{differ}");
    assert_eq!(tris(&auto) * 4, tris(&fixed));
}

/// The pixels adaptive sampling should refine, found from the camera's own
/// rays (not the renderer's): those whose first `base` samples saw more
/// than one surface, or another first surface than a 4-neighbour's.
fn expected_refined(
    scene: &Scene,
    (w, h): (u32, u32),
    base: u32,
    spp: u32,
    by: EdgeKey,
) -> Vec<bool> {
    let film = ulpray::scene::FilmDesc {
        xres: w,
        yres: h,
        ..scene.film.clone()
    };
    let cam = Camera::new(&scene.camera.unwrap_or_default(), &film);
    let key = |hit: Option<(usize, ulpray::Hit)>| match (by, hit) {
        (_, None) => (0, 0),
        (EdgeKey::Shape, Some((_, h))) => (h.dg.shape.0, 0),
        (EdgeKey::Primitive, Some((_, h))) => (h.dg.shape.0, h.dg.prim + 1),
        (EdgeKey::Shadow, _) => unreachable!("the test traces no shadow rays"),
    };
    let mut first = Vec::new();
    let mut mixed = Vec::new();
    for y in 0..h {
        for x in 0..w {
            let keys: Vec<_> = (0..base)
                .map(|s| {
                    let (jx, jy) = sample_offset(x, y, s, spp);
                    key(scene.intersect(&cam.ray(x as f32 + jx, y as f32 + jy), Method::QForm))
                })
                .collect();
            first.push(keys[0]);
            mixed.push(keys.iter().any(|k| *k != keys[0]));
        }
    }
    let (w, h) = (w as usize, h as usize);
    (0..w * h)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            let k = first[i];
            mixed[i]
                || (x > 0 && first[i - 1] != k)
                || (x + 1 < w && first[i + 1] != k)
                || (y > 0 && first[i - w] != k)
                || (y + 1 < h && first[i + w] != k)
        })
        .collect()
}

/// Adaptive sampling refines exactly the pixels at an edge of what the first
/// pass saw, and its pixels are the uniform renders' own: a refined pixel
/// bit for bit the render at `spp`, any other the render at `base`.
#[test]
fn adaptive_sampling_refines_the_edges_and_keeps_the_uniform_pixels() {
    let cases = [
        (
            default_scene().expect("default scene"),
            (96, 54),
            EdgeKey::Shape,
        ),
        (
            data_scene("derived/killeroo-simple-mesh.pbrt"),
            (40, 40),
            EdgeKey::Primitive,
        ),
        (
            default_scene().expect("default scene"),
            (96, 54),
            EdgeKey::Shadow,
        ),
    ];
    let mut shape_refined: Vec<bool> = Vec::new();
    for (scene, res, by) in cases {
        let (base, spp) = (4, 24);
        let uniform = |spp| Options {
            spp,
            resolution: Some(res),
            ..Options::default()
        };
        let (lo, _) = render(&scene, &uniform(base), None);
        let (hi, _) = render(&scene, &uniform(spp), None);
        let opts = Options {
            adaptive: Some(Adaptive { base, by }),
            ..uniform(spp)
        };
        let (image, stats) = render(&scene, &opts, None);
        let n = (res.0 * res.1) as usize;
        let refined: Vec<bool> = stats.samples.iter().map(|&c| c == spp).collect();
        assert_eq!(stats.samples.len(), n);
        assert!(stats.samples.iter().all(|&c| c == base || c == spp));
        if by == EdgeKey::Shadow {
            // the shape key's edges and the shadows' besides
            let more = refined
                .iter()
                .zip(&shape_refined)
                .filter(|(a, b)| **a && !**b)
                .count();
            assert!(refined.iter().zip(&shape_refined).all(|(a, b)| *a || !*b));
            assert!(more > 0, "no shadow edge refined");
        } else {
            let expected = expected_refined(&scene, res, base, spp, by);
            assert_eq!(refined, expected, "{by}: the refined pixels");
        }
        if by == EdgeKey::Shape {
            shape_refined = refined.clone();
        }
        let r = refined.iter().filter(|&&b| b).count();
        assert_eq!(stats.refined_pixels, r as u64);
        assert!(r > 0 && r < n, "{by}: {r} of {n} refined");
        assert_eq!(
            stats.camera_rays,
            (n * base as usize + r * (spp - base) as usize) as u64
        );
        for (i, &r) in refined.iter().enumerate() {
            let want = if r { hi.pixels[i] } else { lo.pixels[i] };
            assert_eq!(image.pixels[i], want, "{by}: pixel {i}");
        }
        println!("{by}: {r} of {n} pixels refined");
    }
}

/// An adaptive render of the default scene, locked.
#[test]
fn default_scene_adaptive() {
    let scene = default_scene().expect("default scene");
    let opts = Options {
        spp: 16,
        resolution: Some((160, 90)),
        adaptive: Some(Adaptive {
            base: 2,
            by: EdgeKey::Shape,
        }),
        ..Options::default()
    };
    let (image, stats) = render(&scene, &opts, None);
    insta::assert_binary_snapshot!(
        "default_scene_adaptive.png",
        encode_png(&image, true).expect("encode")
    );
    insta::assert_snapshot!(
        "default_scene_adaptive_summary",
        format!(
            "{}refined pixels {}",
            summary(&scene, &opts),
            stats.refined_pixels
        )
    );
}

/// A Menger sponge on a fractal terrain, both at the depth and levels the
/// view needs, locked.
#[test]
fn fractals() {
    check("fractals", &data_scene("derived/fractals.pbrt"), 96, 72);
}

/// `"auto"` refines a fractal only as far as the view shows: the sponge's
/// depth is the one at which a cell spans under a pixel (`⌈log₃ side⌉`,
/// capped), the terrain's levels likewise (`⌈log₂ side⌉`), so a smaller
/// image refines them less; the sponge's triangles are 2·(2·20^d + 4·8^d).
#[test]
fn fractal_level_of_detail_follows_the_footprint() {
    use ulpray::shapes::refined::fractal::{menger_faces, DEPTH_AUTO_CAP, TERRAIN_AUTO_CAP};
    let mut chosen = Vec::new();
    for (w, h) in [(12, 9), (48, 36), (400, 300)] {
        let scene = data_scene("derived/fractals.pbrt");
        let film = ulpray::scene::FilmDesc {
            xres: w,
            yres: h,
            ..scene.film.clone()
        };
        let levels = scene.choose_levels(&film);
        assert_eq!(levels.len(), 2);
        for &(i, level, px) in &levels {
            let shape = &scene.primitives[i].shape;
            let (ratio, cap) = match shape.name() {
                "menger" => (3f32, DEPTH_AUTO_CAP),
                _ => (2f32, TERRAIN_AUTO_CAP),
            };
            let cell = px / ratio.powi(level as i32);
            assert!(
                level == cap || cell <= 1.0,
                "{w}x{h}: level {level}, cell {cell}"
            );
            assert!(
                level == 0 || cell * ratio > 1.0,
                "{w}x{h}: level {level}, cell {cell}"
            );
            if shape.name() == "menger" {
                let tris = shape.refine().expect("refines").tris.len() as u64;
                assert_eq!(tris, 2 * menger_faces(level));
            }
        }
        chosen.push(levels.iter().map(|l| l.1).collect::<Vec<_>>());
    }
    println!("levels (terrain, sponge) at 12x9, 48x36, 400x300: {chosen:?}");
    assert!(
        chosen[0][1] < chosen[2][1] && chosen[0][0] < chosen[2][0],
        "{chosen:?}"
    );
}

/// Two point clouds sampled from a sphere, one closed and one with holes,
/// locked.
#[test]
fn surfels() {
    check("surfels", &data_scene("derived/surfels.pbrt"), 96, 54);
}

/// A ball and a cube intersected, and the cube minus the ball, locked.
#[test]
fn csg() {
    check("csg", &data_scene("derived/csg.pbrt"), 96, 72);
}
