//! Triangle meshes against themselves, Embree and the exact answer:
//! watertightness on closed meshes, reintersection of spawned rays, and
//! agreement with Embree on a real mesh with the reference as the judge.

use std::path::Path;

use glam::{DVec3, Vec3};
use ulpray::embree::{Device, EmbreeScene, SceneConfig};
use ulpray::geometry::{spawn_ray, Ray};
use ulpray::scene::{parse_file, parse_source, Scene};
use ulpray::verify::catalog::Rng;
use ulpray::verify::meshes::{misses, watertight_cases};
use ulpray::verify::scene_reference;
use ulpray::{Method, ShapeId};

fn count(v: &[(&str, usize)], name: &str) -> usize {
    v.iter()
        .find(|(n, _)| *n == name)
        .map(|(_, c)| *c)
        .unwrap_or(usize::MAX)
}

// The measured levels (200,000 rays each, aimed at the meshes' edges and
// vertices from inside; `cargo test --release --test meshes -- --nocapture`
// prints them): the watertight and certified methods miss none; the others' levels are
// asserted as measured, with room for Embree's own run-to-run variation.
const RAYS: usize = 200_000;

#[test]
fn closed_jittered_sphere_from_inside() {
    let (_, scene, rays) = watertight_cases(RAYS).remove(0);
    let m = misses(&scene, &rays);
    println!("jittered sphere, {RAYS} rays from inside: {m:?}");
    assert_eq!(count(&m, "watertight"), 0);
    assert_eq!(count(&m, "certified"), 0);
    assert_eq!(count(&m, "algebraic"), MEASURED_NEAR[0]);
    assert_eq!(count(&m, "cramer"), MEASURED_NEAR[1]);
    assert_eq!(count(&m, "moller-trumbore"), MEASURED_NEAR[2]);
    assert_embree_misses(&m, EMBREE_NEAR);
}

#[test]
fn fine_sphere_far_from_the_origin() {
    let (_, scene, rays) = watertight_cases(RAYS).remove(1);
    let m = misses(&scene, &rays);
    println!("fine sphere at |c| = 7.1e3, {RAYS} rays from inside: {m:?}");
    assert_eq!(count(&m, "watertight"), 0);
    assert_eq!(count(&m, "certified"), 0);
    assert_eq!(count(&m, "algebraic"), MEASURED_FAR[0]);
    assert_eq!(count(&m, "cramer"), MEASURED_FAR[1]);
    assert_eq!(count(&m, "moller-trumbore"), MEASURED_FAR[2]);
    assert_embree_misses(&m, EMBREE_FAR);
}

/// The two closed spheres with their meshes' trees built with spatial
/// splits: the watertight and certified tests still let no ray through, and
/// each ray's nearest hit by them (its `t`, triangle and barycentrics) is
/// the same as through the object-split tree. How many answers of the
/// other methods change is printed (`-- --nocapture`): their own `t` error
/// can exceed a part's box margin (see `ulpray::accel::spatial`).
#[test]
fn spatial_splits_keep_the_spheres_closed_and_the_answers() {
    use ulpray::accel::spatial::Splits;
    use ulpray::verify::meshes::{rays_at_edges, sphere_scene_with};
    let c = Vec3::new(5.0e3, -3.0e3, 4.0e3);
    for (name, centre, rings, jitter) in [("jittered", Vec3::ZERO, 48, 0.02), ("far", c, 256, 0.0)]
    {
        let object = sphere_scene_with(rings, 2 * rings, 1.0, centre, jitter, Splits::Object);
        let spatial = sphere_scene_with(rings, 2 * rings, 1.0, centre, jitter, Splits::Spatial);
        let rays = rays_at_edges(&object, 50_000, centre, 1.0, 0.5);
        let m = misses(&spatial, &rays);
        assert_eq!(count(&m, "watertight"), 0, "{name}: {m:?}");
        assert_eq!(count(&m, "certified"), 0, "{name}: {m:?}");
        let key = |s: &Scene, r: &Ray, m: Method| {
            s.intersect_basic(r, m).map(|(_, h)| {
                (
                    h.t.to_bits(),
                    h.prim,
                    h.barycentric.map(|b| b.map(f32::to_bits)),
                )
            })
        };
        for m in Method::TRIANGLE {
            let changed = rays
                .iter()
                .filter(|r| key(&object, r, m) != key(&spatial, r, m))
                .count();
            println!(
                "{name} sphere, spatial splits: {changed} of {} answers of {m} changed",
                rays.len()
            );
            if matches!(m, Method::Watertight | Method::Certified) {
                assert_eq!(changed, 0, "{name}: {m}");
            }
        }
    }
}

/// Misses of algebraic, cramer and moller-trumbore on the jittered sphere
/// (48 × 96, radius 1 at the origin, vertices moved by ±2%): our own `f32`
/// code, the same on every x86-64 machine.
const MEASURED_NEAR: [usize; 3] = [30480, 16458, 25665];
/// The same on the fine sphere (256 × 512, radius 1, centre 7.1·10³ away).
const MEASURED_FAR: [usize; 3] = [809, 6, 8];

/// Embree's misses (embree, embree-robust) on the jittered sphere, the most
/// under any instruction set it can be pinned to, measured on a 2-core AMD
/// EPYC (`ULPRAY_EMBREE_ISA=ISA cargo test --release --test meshes --
/// --nocapture`): sse2 17,107 and 100, sse4.2 17,107 and 100, avx 17,124
/// and 100, avx2 22,321 and 230. Every ray starts inside a closed mesh, so
/// the exact answer is a hit: each miss is a false one.
const EMBREE_NEAR: [usize; 2] = [22321, 230];
/// The same on the fine sphere: sse2, sse4.2 and avx 2 and 0, avx2 6,826
/// and 0.
const EMBREE_FAR: [usize; 2] = [6826, 0];

/// Embree judged by the exact answer (a hit on every ray): under whichever
/// kernels it runs, its false misses are at most the most measured (`most`,
/// within 2% and 3 rays: its BVH is built by several threads), the robust
/// mode loses no more than the default one, and the default one loses some
/// (the pitfall these tests show; 2 rays at the least measured).
fn assert_embree_misses(m: &[(&str, usize)], most: [usize; 2]) {
    let (e, r) = (count(m, "embree"), count(m, "embree-robust"));
    assert!(e <= most[0] + most[0] / 50 + 3, "{m:?}");
    assert!(r <= most[1] + most[1] / 50 + 3, "{m:?}");
    assert!(r <= e, "{m:?}");
    assert!(e > 0, "{m:?}");
}

fn killeroo() -> Scene {
    parse_file(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/derived/killeroo-simple-mesh.pbrt"),
    )
    .unwrap()
}

#[test]
fn spawned_rays_never_hit_their_own_triangle() {
    let scene = killeroo();
    let mut rng = Rng::new(3);
    let (mut spawned, mut selfhits) = (0, 0);
    let centre = Vec3::new(0.0, 0.0, 0.0);
    for _ in 0..20_000 {
        let o = (centre.as_dvec3() + rng.direction() * 600.0).as_vec3();
        let target = DVec3::new(
            rng.range(-150.0, 150.0),
            rng.range(-100.0, 200.0),
            rng.range(-140.0, 0.0),
        )
        .as_vec3();
        let Some((prim, h)) = scene.intersect(&Ray::new(o, target - o), Method::Watertight) else {
            continue;
        };
        // triangles only: a ray spawned into the scene's sphere meets its
        // far side, which tests/reintersect.rs tells from a self-hit
        if h.barycentric.is_none() {
            continue;
        }
        let Some(err) = h.p_error else { continue };
        for _ in 0..4 {
            let w = rng.direction().as_vec3();
            let r = spawn_ray(h.dg.p, err, h.dg.n, w);
            spawned += 1;
            if let Some((p2, h2)) = scene.intersect(&r, Method::Watertight) {
                if p2 == prim && h2.dg.prim == h.dg.prim {
                    selfhits += 1;
                }
            }
        }
    }
    println!("spawned {spawned} rays, {selfhits} hit their own triangle");
    assert!(spawned > 10_000);
    assert_eq!(selfhits, 0);
}

#[test]
fn agreement_with_embree_on_the_killeroo_judged_by_the_exact_answer() {
    let scene = killeroo();
    let device = Device::new().unwrap();
    let e = EmbreeScene::new(&scene, &device, SceneConfig::default()).unwrap();
    let cam = ulpray::render::Camera::new(&scene.camera.unwrap(), &scene.film);
    let n = 96u32;
    let (mut differ, mut ours_right, mut embree_right, mut neither) = (0, 0, 0, 0);
    let mut rays = 0;
    for y in 0..n {
        for x in 0..n {
            let s = scene.film.xres as f32 / n as f32;
            let r = cam.ray((x as f32 + 0.5) * s, (y as f32 + 0.5) * s);
            rays += 1;
            let ours = scene
                .intersect(&r, Method::Watertight)
                .map(|(i, h)| (i, h.dg.prim));
            let theirs = e.intersect(&r).unwrap().map(|(i, h)| (i, h.dg.prim));
            if ours == theirs {
                continue;
            }
            differ += 1;
            let exact = scene_reference(&scene, &r)
                .unwrap()
                .map(|(i, h)| (i, h.hit.dg.prim));
            match (ours == exact, theirs == exact) {
                (true, _) => ours_right += 1,
                (_, true) => embree_right += 1,
                _ => neither += 1,
            }
        }
    }
    println!("{rays} camera rays: {differ} differ (ours right {ours_right}, Embree right {embree_right}, neither {neither})");
    assert!(differ <= MEASURED_DIFFER * 2 + 5, "{differ} disagreements");
    assert_eq!(neither, 0);
}

const MEASURED_DIFFER: usize = 0;

/// The killeroo rendered through our path and through Embree: the images
/// agree except at pixels whose camera ray's primary hit differs between the
/// two (there the exact answer must side with one of them), and at pixels
/// whose shading differs by one level of 255 (the last bit of Embree's `t`).
#[test]
fn killeroo_images_agree_with_embree() {
    use ulpray::render::{render, render_with, Options};
    let scene = killeroo();
    let device = Device::new().unwrap();
    let e = EmbreeScene::new(&scene, &device, SceneConfig::default()).unwrap();
    let opts = Options {
        spp: 1,
        resolution: Some((350, 350)),
        method: Method::Watertight,
        ..Options::default()
    };
    let (a, _) = render(&scene, &opts, None);
    let (b, _) = render_with(&scene, &e, &opts, None);
    let (pa, pb) = (a.to_rgb8(true), b.to_rgb8(true));
    let cam = ulpray::render::Camera::new(
        &scene.camera.unwrap(),
        &ulpray::scene::FilmDesc {
            xres: 350,
            yres: 350,
            filename: None,
        },
    );
    let (mut differ, mut primary, mut shading, mut shadow_edge) = (0, 0, 0, 0);
    for i in 0..(350 * 350) {
        let (x, y) = ((i % 350) as f32, (i / 350) as f32);
        let ca = &pa[3 * i..3 * i + 3];
        let cb = &pb[3 * i..3 * i + 3];
        if ca == cb {
            continue;
        }
        differ += 1;
        let r = cam.ray(x + 0.5, y + 0.5);
        let ours = scene
            .intersect(&r, Method::Watertight)
            .map(|(i, h)| (i, h.dg.prim));
        let theirs = e.intersect(&r).unwrap().map(|(i, h)| (i, h.dg.prim));
        if ours != theirs {
            primary += 1;
            let exact = scene_reference(&scene, &r)
                .unwrap()
                .map(|(i, h)| (i, h.hit.dg.prim));
            assert!(
                exact == ours || exact == theirs,
                "pixel {i}: neither path matches the exact answer"
            );
        } else {
            // same primary hit: the shading may differ in its last bit, or
            // across a shadow's edge, where the two hit points (their
            // barycentrics rounded differently: 10⁻⁴ apart on the 2,000-wide
            // floor) are on its two sides
            let d = ca
                .iter()
                .zip(cb)
                .map(|(p, q)| p.abs_diff(*q))
                .max()
                .unwrap_or(0);
            if d <= 1 {
                shading += 1;
            } else {
                assert!(
                    across_a_shadow_edge(&scene, &e, &r),
                    "pixel {i}: {ca:?} vs {cb:?}, not at a shadow's edge"
                );
                shadow_edge += 1;
            }
        }
    }
    println!(
        "{differ} of 122500 pixels differ: {primary} by the primary hit, {shading} in shading only, {shadow_edge} across a shadow's edge"
    );
    assert!(primary <= MEASURED_PRIMARY_PIXELS + 5);
    assert!(shading <= MEASURED_SHADING_PIXELS * 2 + 5);
    assert!(shadow_edge <= MEASURED_SHADOW_EDGE_PIXELS * 2 + 5);
}

/// Whether the shadow rays from the two paths' hit points for camera ray
/// `r` (spawned as the renderer spawns them, toward the area light) get
/// different exact answers: the two points are on the two sides of a
/// shadow's edge, and the images may rightly differ there.
fn across_a_shadow_edge(scene: &Scene, e: &EmbreeScene, r: &Ray) -> bool {
    let (_, ours) = scene.intersect(r, Method::Watertight).unwrap();
    let (_, theirs) = e.intersect(r).unwrap().unwrap();
    let n = if ours.dg.n.dot(r.d) > 0.0 {
        -ours.dg.n
    } else {
        ours.dg.n
    };
    let perr = ours.p_error.unwrap();
    scene.lights.iter().any(|l| {
        let ulpray::scene::Light::Area { pos, shape, .. } = *l else {
            return false;
        };
        let occluded = |p: Vec3, err: Vec3| {
            let o = ulpray::geometry::offset_ray_origin(p, err, n, pos - p);
            let s = Ray::with_tmax(o, pos - o, 1.0 - 1e-4);
            // the exact first hit that is not the light's own sphere
            let mut hit = scene_reference(scene, &s).unwrap();
            if let Some((i, h)) = &hit {
                if scene.primitives[*i].shape.id() == shape {
                    let t = h.hit.t;
                    let s2 = Ray::with_tmax(s.at(t), s.d, s.tmax - t);
                    hit = scene_reference(scene, &s2)
                        .unwrap()
                        .filter(|(j, _)| scene.primitives[*j].shape.id() != shape);
                }
            }
            hit.is_some()
        };
        occluded(ours.dg.p, perr) != occluded(theirs.dg.p, perr + (theirs.dg.p - ours.dg.p).abs())
    })
}

/// Measured: at 350 × 350, 1 spp (`cargo test --release --test meshes
/// killeroo_images -- --nocapture` prints them).
const MEASURED_PRIMARY_PIXELS: usize = 0;
const MEASURED_SHADING_PIXELS: usize = 4;
const MEASURED_SHADOW_EDGE_PIXELS: usize = 1;

/// Alpha means the same to Embree as to this project's path: `"float
/// alpha" 0` hides a mesh from camera rays, `"float shadowalpha" 0` from
/// shadow rays (through Embree's ray masks), each without the other.
#[test]
fn embree_honours_alpha_and_shadowalpha() {
    let mesh = |extra: &str| {
        format!("Shape \"trianglemesh\" \"point P\" [-1 -1 0 1 -1 0 0 1 0] \"integer indices\" [0 1 2] {extra}\n")
    };
    let r = Ray::new(Vec3::new(0.0, 0.0, -5.0), Vec3::Z);
    let device = Device::new().unwrap();
    for (extra, camera, shadow) in [
        ("", true, true),
        ("\"float alpha\" [ 0 ]", false, true),
        ("\"float shadowalpha\" [ 0 ]", true, false),
        (
            "\"float alpha\" [ 0 ] \"float shadowalpha\" [ 0 ]",
            false,
            false,
        ),
    ] {
        let text = format!("WorldBegin\n{}", mesh(extra));
        let scene = ulpray::scene::parse_source(&text, "alpha.pbrt", Path::new(".")).unwrap();
        let e = EmbreeScene::new(&scene, &device, SceneConfig::default()).unwrap();
        let ours = (
            scene.intersect(&r, Method::Watertight).is_some(),
            scene.intersect_p(&r, Method::Watertight, ShapeId::NONE),
        );
        assert_eq!(ours, (camera, shadow), "{extra}");
        let theirs = (
            e.intersect(&r).unwrap().is_some(),
            e.occluded(&r, ShapeId::NONE).unwrap(),
        );
        assert_eq!(theirs, (camera, shadow), "embree: {extra}");
        // the loop that steps past a skipped shape uses shadow rays too
        let skip = ShapeId(99);
        assert_eq!(
            e.occluded(&r, skip).unwrap(),
            shadow,
            "embree, skipping: {extra}"
        );
    }
}

/// A depth-2 Menger sponge written two ways: `Shape "menger"` (one mesh
/// on a shared lattice) and as pbrt-v3 instancing would (20 copies of the
/// depth-1 sponge, each placed by `Translate` and `Scale 1/3`, its own
/// composed matrix rounded to `f32`), at the origin and 10⁴ from it.
///
/// Measured: how many lattice points (the corners of the sponge's cells)
/// end up at more than one `f32` position (two copies that touch there
/// disagree on where their shared corner is, so the watertight test's
/// guarantee, which holds for edges whose vertices are shared, no longer
/// covers that seam); and, for the `fractal_seams` rays at the sponge's
/// seams, how many exact hits lie on a face between two filled cells (a
/// ray that went into a gap between copies).
#[test]
fn instanced_sponge_splits_its_seams_far_from_the_origin() {
    use std::collections::{BTreeSet, HashMap};
    use ulpray::scene::parse_source;
    use ulpray::shapes::refined::fractal::menger_filled;
    use ulpray::verify::catalog::{generate, Family, Kind};
    let cases = generate(Family::FractalSeams, Kind::Mesh, 1200, 1);
    let mut splits = Vec::new();
    for (variant, at) in [(0usize, DVec3::ZERO), (2, DVec3::new(1e4, -3e3, 2e3))] {
        let place = if at == DVec3::ZERO {
            String::new()
        } else {
            format!("Translate {} {} {}\n", at.x, at.y, at.z)
        };
        let menger = format!("WorldBegin\n{place}Shape \"menger\" \"integer depth\" [ 2 ]\n");
        let mut copies = format!(
            "WorldBegin\nObjectBegin \"m1\"\nShape \"menger\" \"integer depth\" [ 1 ]\nObjectEnd\n{place}"
        );
        for k in 0..27 {
            let d = [k % 3, (k / 3) % 3, k / 9];
            if d.iter().filter(|&&x| x == 1).count() >= 2 {
                continue;
            }
            let o = d.map(|x| format!("{:.9}", (x as f64 - 1.0) * 2.0 / 3.0));
            copies += &format!(
                "AttributeBegin\nTranslate {} {} {}\nScale 0.333333333 0.333333333 0.333333333\nObjectInstance \"m1\"\nAttributeEnd\n",
                o[0], o[1], o[2]
            );
        }
        let a = parse_source(&menger, "menger.pbrt", Path::new(".")).unwrap();
        let b = parse_source(&copies, "copies.pbrt", Path::new(".")).unwrap();
        // the lattice point (cells 2/9 a side) nearest a world position
        let lattice = |p: Vec3| {
            let q = ((p.as_dvec3() - at + DVec3::ONE) * 4.5).round();
            [q.x as i64, q.y as i64, q.z as i64]
        };
        let split = |scene: &Scene| {
            let mut at_point: HashMap<[i64; 3], BTreeSet<[u32; 3]>> = HashMap::new();
            let mut add = |d: &ulpray::shapes::MeshData| {
                for p in &d.p {
                    let bits = [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()];
                    at_point.entry(lattice(*p)).or_default().insert(bits);
                }
            };
            for pr in &scene.primitives {
                match pr.shape.kind() {
                    ulpray::ShapeKind::Instance(i) => {
                        let c = i.children().unwrap();
                        c.shapes.iter().for_each(|s| add(&s.refine().unwrap()));
                    }
                    _ => add(&pr.shape.refine().unwrap()),
                }
            }
            let n = at_point.values().filter(|v| v.len() > 1).count();
            (n, at_point.len())
        };
        // whether a hit is on a face between two filled cells, on every side
        // of an edge or corner it may be on (within 0.02 of a cell of a
        // lattice line: half an ulp of 10⁴ is 0.002 of a cell)
        let inside = |p: Vec3, n: Vec3| {
            let q = (p.as_dvec3() - at + DVec3::ONE) * 4.5;
            let axis = n.abs().max_position();
            let choices = |k: usize| -> Vec<i64> {
                let r = q[k].round();
                if (q[k] - r).abs() < 0.02 {
                    vec![r as i64 - 1, r as i64]
                } else {
                    vec![q[k].floor() as i64]
                }
            };
            let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
            choices(u).iter().all(|&cu| {
                choices(v).iter().all(|&cv| {
                    let mut lo = [0i64; 3];
                    (lo[u], lo[v], lo[axis]) = (cu, cv, q[axis].round() as i64 - 1);
                    let mut hi = lo;
                    hi[axis] += 1;
                    menger_filled(2, lo) && menger_filled(2, hi)
                })
            })
        };
        let (mut rays, mut into) = (0, [0; 2]);
        for c in cases.iter().filter(|c| c.variant == variant) {
            rays += 1;
            for (k, s) in [&a, &b].into_iter().enumerate() {
                if let Some((_, h)) = scene_reference(s, &c.ray).unwrap() {
                    into[k] += usize::from(inside(h.hit.dg.p, h.hit.dg.n));
                }
            }
        }
        let (sa, sb) = (split(&a), split(&b));
        println!(
            "{}: lattice points at more than one f32 position: sponge {} of {}, copies {} of {}; of {rays} seam rays, exact hits inside the solid: sponge {}, copies {}",
            if variant == 0 { "at the origin" } else { "1e4 from the origin" },
            sa.0, sa.1, sb.0, sb.1, into[0], into[1]
        );
        // the shared lattice: one position a corner, no face inside to hit
        assert_eq!(sa.0, 0);
        assert_eq!(into[0], 0);
        splits.push(sb.0);
    }
    // the demonstration: at the origin the copies' corners agree; 10⁴ away
    // their separately rounded matrices put shared corners apart
    assert_eq!(splits[0], 0, "{splits:?}");
    assert!(splits[1] > 0, "{splits:?}");
}

/// A point cloud of 2,000 surfels sampled from the unit sphere (radius 0.8
/// of their spacing), against the exact discs: rays from outside into the
/// sphere, from its centre, and aimed at points on the discs' rims. The
/// certified method agrees with the reference on every ray; the f32 test
/// and Embree's discs disagree only within rounding of a rim (counted).
#[test]
fn surfels_against_the_exact_discs() {
    use ulpray::shapes::surfels::{sphere_cloud, sphere_spacing, sphere_surfels};
    use ulpray::shapes::Shape;
    use ulpray::verify::shape_reference;
    let n = 2000;
    let (p, nrm) = sphere_cloud(n);
    let r = 0.8 * sphere_spacing(n);
    let s = sphere_surfels(n, 0.8).unwrap();
    let mut rng = Rng::new(5);
    let mut rays = Vec::new();
    for k in 0..3000 {
        let ray = match k % 3 {
            0 => {
                let o = rng.direction().as_vec3() * rng.range(3.0, 6.0) as f32;
                Ray::new(o, rng.direction().as_vec3() * 0.9 - o)
            }
            1 => Ray::new(Vec3::ZERO, rng.direction().as_vec3()),
            _ => {
                // at a rim point of a random disc, from outside
                let i = (rng.unit() * n as f64) as usize % n;
                let (t, b) = ulpray::geometry::coordinate_system(nrm[i]);
                let a = rng.range(0.0, std::f64::consts::TAU) as f32;
                let target = p[i] + (t * a.cos() + b * a.sin()) * r;
                let o = target + rng.direction().as_vec3() * 3.0;
                Ray::new(o, target - o)
            }
        };
        rays.push(ray);
    }
    // per kind of ray (from outside, from the centre, at a rim): the f32
    // test's wrong hit or miss, and wrong disc
    let mut wrong = [[0usize; 2]; 3];
    for (k, ray) in rays.iter().enumerate() {
        let exact = shape_reference(&s, ray).unwrap();
        let want = exact.as_ref().map(|e| (e.hit.t, e.hit.dg.prim));
        let certified = s
            .intersect(ray, Method::Certified)
            .map(|h| (h.t, h.dg.prim));
        assert_eq!(certified, want, "{ray:?}");
        let f32_hit = s.intersect(ray, Method::QForm);
        let w = &mut wrong[k % 3];
        w[0] += usize::from(f32_hit.is_some() != want.is_some());
        w[1] += usize::from(matches!((f32_hit, want), (Some(h), Some(w)) if h.dg.prim != w.1));
    }
    println!(
        "{} rays: certified agrees on all; f32 wrong (hit or miss, disc): from outside {:?}, from the centre {:?}, at a rim {:?}",
        rays.len(),
        wrong[0],
        wrong[1],
        wrong[2]
    );
    // measured (seed 5): none off the rims; at a rim, where the f32 test
    // decides by rounding, about a fifth of the rays find another disc
    assert_eq!(wrong[0], [0, 0]);
    assert_eq!(wrong[1], [0, 0]);
    assert!(
        wrong[2][0] + wrong[2][1] > 0,
        "the rims decide nothing by rounding?"
    );
}

/// tests/data/derived/csg.pbrt (a unit ball and a cube of side 1.6,
/// intersected, and the cube minus the ball), against the exact answer:
/// rays from all around at the seams where the ball meets the cube's faces
/// (circles of radius 0.6 on the planes ±0.8), where an `f32` method
/// decides by rounding which operand's surface is crossed first, and rays
/// into the shapes' boxes. The certified method agrees with the reference
/// on every ray; the counts of the others are printed and bounded.
#[test]
fn csg_seams_against_the_exact_answer() {
    let scene =
        parse_file(&Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/derived/csg.pbrt"))
            .unwrap();
    let mut rng = Rng::new(8);
    let mut rays = Vec::new();
    for k in 0..2000 {
        let centre = Vec3::new(if k % 2 == 0 { -1.2 } else { 1.2 }, 0.0, 0.0);
        let target = if k % 4 < 2 {
            // a seam point: a face of the cube, rotated 30° about z as placed
            let a = rng.range(0.0, std::f64::consts::TAU) as f32;
            let (u, v) = (0.6 * a.cos(), 0.6 * a.sin());
            let face = (rng.unit() * 6.0) as usize % 6;
            let w = if face.is_multiple_of(2) { 0.8 } else { -0.8 };
            let local = match face / 2 {
                0 => Vec3::new(w, u, v),
                1 => Vec3::new(u, w, v),
                _ => Vec3::new(u, v, w),
            };
            centre + glam::Quat::from_rotation_z(30f32.to_radians()) * local
        } else {
            centre + rng.direction().as_vec3() * rng.range(0.0, 1.1) as f32
        };
        let o = target + rng.direction().as_vec3() * 4.0;
        rays.push(Ray::new(o, target - o));
    }
    let methods = [
        Method::QForm,
        Method::HearnBakerQForm,
        Method::Watertight,
        Method::Certified,
    ];
    // per kind of ray (at a seam, into the box) and method: wrong hit or
    // miss, wrong surface, t beyond 4 ulps
    let mut wrong = vec![[[0usize; 3]; 4]; 2];
    let mut undecided = 0;
    for (n, ray) in rays.iter().enumerate() {
        let Ok(exact) = scene_reference(&scene, ray) else {
            undecided += 1;
            continue;
        };
        let want = exact.map(|(i, h)| (i, h.hit.dg.prim, h.t64));
        for (k, &m) in methods.iter().enumerate() {
            let got = scene.intersect(ray, m).map(|(i, h)| (i, h.dg.prim, h.t));
            let w = &mut wrong[usize::from(n % 4 >= 2)][k];
            match (got, want) {
                (None, None) => {}
                (Some((i, p, t)), Some((j, q, te))) => {
                    if (i, p) != (j, q) {
                        w[1] += 1;
                    } else if (f64::from(t) - te).abs() > 4.0 * f64::from(f32::EPSILON) * te {
                        w[2] += 1;
                    }
                }
                _ => w[0] += 1,
            }
        }
    }
    for (kind, counts) in ["at a seam", "into the box"].iter().zip(&wrong) {
        for (m, w) in methods.iter().zip(counts) {
            println!(
                "{kind}, {}: hit/miss {}, surface {}, t beyond 4 ulps {} (of {} rays)",
                m.name(),
                w[0],
                w[1],
                w[2],
                rays.len() / 2
            );
        }
    }
    println!("undecided by the reference: {undecided}");
    assert_eq!(wrong[0][3], [0, 0, 0], "certified at the seams");
    assert_eq!(wrong[1][3], [0, 0, 0], "certified into the box");
    assert!(undecided < 10, "{undecided}");
    // the demonstration: at a seam the f32 path picks by rounding
    assert!(wrong[0][0][0] + wrong[0][0][1] > 0, "{:?}", wrong[0][0]);
}

/// Two instances of a mesh object, and a mesh of its own.
const INSTANCES: &str = r#"
LookAt 0 -6 2  0 0 0  0 0 1
Camera "perspective" "float fov" [ 40 ]
Film "image" "integer xresolution" [ 64 ] "integer yresolution" [ 64 ]
WorldBegin
ObjectBegin "tent"
  Shape "trianglemesh" "integer indices" [ 0 1 2  0 2 3  0 3 4 ]
    "point P" [ 0 0 1  -1 -1 0  1 -1 0  1 1 0  -1 1 0 ]
ObjectEnd
AttributeBegin
  Translate -1.2 0 0
  ObjectInstance "tent"
AttributeEnd
AttributeBegin
  Translate 1.2 0 0
  Rotate 30 0 0 1
  ObjectInstance "tent"
AttributeEnd
Shape "trianglemesh" "integer indices" [ 0 1 2  0 2 3 ]
  "point P" [ -4 -4 -0.5  4 -4 -0.5  4 4 -0.5  -4 4 -0.5 ]
WorldEnd
"#;

/// The basic query (`Scene::intersect_basic`, no differential geometry) is
/// the full query's answer: the same primitive, `t`, shape, triangle and
/// barycentrics on every ray, by every method, on the killeroo (meshes
/// searched without building the geometry), a mesh scene with an instance
/// and the default scene (shapes answering with their full hit); and a
/// triangle's `ng` is the full hit's normal up to length and sign.
#[test]
fn the_basic_query_is_the_full_querys_answer() {
    let mut compared = 0;
    each_query_ray(|name, scene, m, r| {
        let full = scene.intersect(r, m);
        let basic = scene.intersect_basic(r, m);
        let key_full = full.map(|(i, h)| (i, h.t, h.dg.shape, h.dg.prim, h.barycentric));
        let key_basic = basic.map(|(i, h)| (i, h.t, h.shape, h.prim, h.barycentric));
        assert_eq!(key_full, key_basic, "{name}, method {m}, ray {r:?}");
        if let (Some((_, f)), Some((_, b))) = (full, basic) {
            let along = f.dg.n.normalize().dot(b.ng.normalize()).abs();
            assert!(
                along > 0.999,
                "{name}, method {m}, ray {r:?}: {f:?} / {b:?}"
            );
            compared += 1;
        }
    });
    println!("{compared} hits compared");
    assert!(compared > 10_000, "{compared}");
}

/// `f` on every ray of the workloads (camera and random; a seventh of them
/// for the certified method), by every method, on each of the scenes of
/// [`query_scenes`], with the scene's name.
fn each_query_ray(mut f: impl FnMut(&str, &Scene, Method, &Ray)) {
    for (name, scene) in &query_scenes() {
        let mut rays = ulpray::verify::workload::camera_rays(scene);
        rays.extend(ulpray::verify::workload::random_rays(scene));
        for m in Method::ALL {
            let step = if m == Method::Certified { 7 } else { 1 };
            for r in rays.iter().step_by(step) {
                f(name, scene, m, r);
            }
        }
    }
}

/// The scenes the queries are compared on: the killeroo (meshes), the
/// fractals (refined shapes), the default scene (quadrics) and a mesh
/// scene with an instance.
fn query_scenes() -> [(&'static str, ulpray::scene::Scene); 4] {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    [
        ("killeroo", killeroo()),
        (
            "fractals",
            parse_file(&root.join("tests/data/derived/fractals.pbrt")).unwrap(),
        ),
        ("default", ulpray::scene::default_scene().unwrap()),
        (
            "instances",
            parse_source(INSTANCES, "instances", root).unwrap(),
        ),
    ]
}

/// The full query through the BVH answers bit for bit as asking every
/// primitive for its full hit in turn and keeping the nearest by the same
/// rule ([`Scene::intersect_brute_force`]): every field, on every ray of
/// the workloads, by every method, on the scenes of [`query_scenes`]. A
/// change to how the scene builds its hits (the geometry for the winner
/// alone, say) must keep it.
#[test]
fn the_full_query_answers_as_every_primitive_asked_in_turn() {
    let mut hits = 0;
    each_query_ray(|name, scene, m, r| {
        let through_the_bvh = scene.intersect(r, m);
        let every = scene.intersect_brute_force(r, m);
        // Debug prints each float's shortest round trip: -0 and 0 differ,
        // as their bits do
        assert_eq!(
            format!("{through_the_bvh:?}"),
            format!("{every:?}"),
            "{name}, method {m}, ray {r:?}"
        );
        hits += usize::from(through_the_bvh.is_some());
    });
    println!("{hits} hits compared");
    assert!(hits > 10_000, "{hits}");
}

/// A closed box mesh from `lo` to `hi` (points and indices from vertex
/// `base` on), wound counter-clockwise seen from outside, or the other way
/// round (`inward`, a cavity's).
fn box_mesh(lo: f32, hi: f32, base: usize, inward: bool) -> (String, String) {
    let mut p = String::new();
    for k in 0..8 {
        // the vertex order of tests/data/derived/csg.pbrt's cube
        let (x, y) = [(lo, lo), (hi, lo), (hi, hi), (lo, hi)][k % 4];
        p += &format!("{x} {y} {}  ", if k < 4 { lo } else { hi });
    }
    let tris = [
        [0, 2, 1],
        [0, 3, 2],
        [4, 5, 6],
        [4, 6, 7],
        [0, 1, 5],
        [0, 5, 4],
        [1, 2, 6],
        [1, 6, 5],
        [2, 3, 7],
        [2, 7, 6],
        [3, 0, 4],
        [3, 4, 7],
    ];
    let mut i = String::new();
    for t in tris {
        let t = if inward { [t[0], t[2], t[1]] } else { t };
        i += &format!("{} {} {}  ", t[0] + base, t[1] + base, t[2] + base);
    }
    (p, i)
}

/// CSG operands that are more than one closed piece: two overlapping boxes
/// (`[-1, 0.4]³` and `[-0.4, 1]³`) given as two meshes and as one mesh of
/// two parts are their union, and a box with a cavity wound the other way
/// is carved. Worked by hand: a ray along x through both boxes meets a ball
/// that lies in the second box alone (centre (0.7, 0, 0), radius 0.2)
/// after it has left the first, at t = 5.5; a ray from the cavity's centre
/// enters the hollow box's material at t = 0.5. Then over random rays, the
/// certified method is the exact answer on every ray (it is the reference's
/// decision: its own implementation of the rule) and watertight, deciding
/// by its own `f32` code, agrees with it on all but a measured few.
#[test]
fn csg_operands_of_several_pieces_are_their_union() {
    let (pa, ia) = box_mesh(-1.0, 0.4, 0, false);
    let (pb, ib) = box_mesh(-0.4, 1.0, 0, false);
    let (pb8, ib8) = box_mesh(-0.4, 1.0, 8, false);
    let mesh = |p: &str, i: &str| {
        format!("Shape \"trianglemesh\" \"point P\" [ {p}] \"integer indices\" [ {i}]\n")
    };
    let ball = "ObjectBegin \"ball\"\n AttributeBegin Translate 0.7 0 0 Shape \"sphere\" \"float radius\" 0.2 AttributeEnd\nObjectEnd\n";
    let two_shapes = format!(
        "ObjectBegin \"pair\"\n{}{}ObjectEnd\n",
        mesh(&pa, &ia),
        mesh(&pb, &ib)
    );
    let one_mesh = format!(
        "ObjectBegin \"pair\"\n{}ObjectEnd\n",
        mesh(&format!("{pa}{pb8}"), &format!("{ia}{ib8}"))
    );
    let csg = "Shape \"csg\" \"string operation\" \"intersection\" \"string operands\" [ \"pair\" \"ball\" ]\n";
    let (po, io) = box_mesh(-1.0, 1.0, 0, false);
    let (pi, ii) = box_mesh(-0.5, 0.5, 8, true);
    let hollow = format!(
        "ObjectBegin \"hollow\"\n{}ObjectEnd\nObjectBegin \"big\"\n Shape \"sphere\" \"float radius\" 3\nObjectEnd\nShape \"csg\" \"string operation\" \"intersection\" \"string operands\" [ \"hollow\" \"big\" ]\n",
        mesh(&format!("{po}{pi}"), &format!("{io}{ii}"))
    );
    let scenes = [
        ("two meshes", format!("WorldBegin\n{two_shapes}{ball}{csg}")),
        (
            "one mesh of two parts",
            format!("WorldBegin\n{one_mesh}{ball}{csg}"),
        ),
        ("a box with a cavity", format!("WorldBegin\n{hollow}")),
    ];
    let along_x = Ray::new(Vec3::new(-5.0, 0.0, 0.0), Vec3::X);
    let from_centre = Ray::new(Vec3::ZERO, Vec3::X);
    let mut rng = Rng::new(12);
    let mut rays = Vec::new();
    for k in 0..1500 {
        // half at the ball (and the cavity's centre), half anywhere in the boxes
        let r = if k % 2 == 0 { 0.25 } else { 1.2 };
        let c = if k % 2 == 0 {
            Vec3::new(0.7, 0.0, 0.0)
        } else {
            Vec3::ZERO
        };
        let t = c + Vec3::new(
            rng.range(-r, r) as f32,
            rng.range(-r, r) as f32,
            rng.range(-r, r) as f32,
        );
        let o = t + rng.direction().as_vec3() * 4.0;
        rays.push(Ray::new(o, t - o));
    }
    for (name, src) in &scenes {
        let scene = parse_source(src, name, Path::new(".")).unwrap();
        let (hand, want_t) = if name.contains("cavity") {
            (from_centre, 0.5)
        } else {
            (along_x, 5.5)
        };
        let certified = scene.intersect(&hand, Method::Certified).map(|(_, h)| h.t);
        assert_eq!(certified, Some(want_t), "{name}, certified");
        // watertight's sphere root is not correctly rounded: within 4 ulps
        let w = scene.intersect(&hand, Method::Watertight).map(|(_, h)| h.t);
        assert!(
            w.is_some_and(|t| (t - want_t).abs() <= 4.0 * f32::EPSILON * want_t),
            "{name}, watertight: {w:?}"
        );
        let exact = scene_reference(&scene, &hand)
            .unwrap()
            .map(|(_, h)| h.hit.t);
        assert_eq!(exact, Some(want_t), "{name}, the reference");
        let (mut hits, mut wrong, mut undecided) = (0, 0, 0);
        for ray in &rays {
            let Ok(exact) = scene_reference(&scene, ray) else {
                undecided += 1;
                continue;
            };
            let want = exact.map(|(_, h)| (h.hit.dg.prim, h.hit.t));
            hits += usize::from(want.is_some());
            let certified = scene
                .intersect(ray, Method::Certified)
                .map(|(_, h)| (h.dg.prim, h.t));
            assert_eq!(certified, want, "{name}: {ray:?}");
            let w = scene
                .intersect(ray, Method::Watertight)
                .map(|(_, h)| h.dg.prim);
            wrong += usize::from(w != want.map(|w| w.0));
        }
        println!("{name}: {} rays, {hits} exact hits, watertight differs on {wrong}, undecided {undecided}", rays.len());
        assert!(hits > 200, "{name}: {hits}");
        assert_eq!(undecided, 0, "{name}");
        assert!(wrong * 200 <= rays.len(), "{name}: {wrong}");
    }
}

/// Two operands whose spheres are one surface under different transforms
/// (radius 1, and radius 2 under `Scale 0.5`): their crossings are the
/// same exact roots under different radicands (5 − √0.87 and
/// 5 − √3.48 / 2 in each object's own space for the ray below), which the
/// reference orders exactly (it was undecided at 53 bits). By hand: the
/// ray from (0.3, 0.2, 5) along −z enters the union at t = 5 − √0.87.
#[test]
fn csg_crossings_under_different_radicands_are_ordered_exactly() {
    let src = "WorldBegin\nObjectBegin \"a\"\n Shape \"sphere\" \"float radius\" 1\nObjectEnd\nObjectBegin \"b\"\n AttributeBegin Scale 0.5 0.5 0.5 Shape \"sphere\" \"float radius\" 2 AttributeEnd\nObjectEnd\n";
    let want = (5.0f64 - 0.87f64.sqrt()) as f32;
    let ray = Ray::new(Vec3::new(0.3, 0.2, 5.0), Vec3::new(0.0, 0.0, -1.0));
    for op in ["union", "intersection"] {
        let scene = parse_source(
            &format!("{src}Shape \"csg\" \"string operation\" \"{op}\" \"string operands\" [ \"a\" \"b\" ]\n"),
            "t.pbrt",
            Path::new("."),
        )
        .unwrap();
        let exact = scene_reference(&scene, &ray).unwrap().map(|(_, h)| h.hit.t);
        assert_eq!(exact, Some(want), "{op}");
        let certified = scene.intersect(&ray, Method::Certified).map(|(_, h)| h.t);
        assert_eq!(certified, Some(want), "{op}");
    }
}
