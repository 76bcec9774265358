//! Ours against Embree's `rtcIntersect1` on the benchmark's workloads
//! ([`ulpray::verify::workload`]: the killeroo, the 523,264- and
//! 1,047,552-triangle spheres, camera and random rays), timed in
//! alternating rounds: each round traces the 4,096 rays twice with each
//! contender in turn (which goes first alternates), timing the second
//! pass (which finds its own data in the caches, as criterion's repeated
//! iterations do), and the ratio is taken round by round. The median of the rounds' ratios is what a slow
//! spell of a shared machine moves least: both sides of a round see the
//! same spell.
//!
//! ```text
//! cargo run --release --example bvh_ratio [ROUNDS [FILTER]]
//! ```
//!
//! `FILTER` keeps the rows whose `scene/rays/query` (say
//! `sphere1m/random/basic`) contains it, and of the candidate trees (the
//! second and third tables) those whose `scene/candidates` (say
//! `killeroo/candidates`; `watertight/candidates` for the watertightness
//! cases) does.
//!
//! The contenders: `full`, [`Scene::intersect`] (the nearest hit with its
//! differential geometry); `basic`, [`Scene::intersect_basic`] (the
//! nearest hit's `t`, shape, triangle and barycentrics, what
//! `rtcIntersect1` returns); `shadow`, [`Scene::intersect_p`] against
//! `rtcOccluded1`. Each prints the median time of a round in ms and the
//! median ratio Embree / ours (rays a second, ours over Embree's: higher
//! is better for ours).

use std::hint::black_box;
use std::path::Path;
use std::time::Instant;

use ulpray::embree::{Device, EmbreeScene, SceneConfig};
use ulpray::geometry::Ray;
use ulpray::scene::Scene;
use ulpray::shapes::test_triangle;
use ulpray::verify::workload;
use ulpray::Method;

fn main() {
    println!("{}", ulpray::verify::workload::machine_line());
    let n: usize = match std::env::args().nth(1) {
        None => 31,
        Some(s) => match s.parse() {
            Ok(n) if n >= 1 => n,
            _ => {
                eprintln!("bvh_ratio: ROUNDS must be a whole number of at least 1, not {s:?}");
                std::process::exit(2)
            }
        },
    };
    let filter = std::env::args().nth(2).unwrap_or_default();
    let fail = |e: String| -> ! {
        eprintln!("{e}");
        std::process::exit(1)
    };
    let device = Device::new().unwrap_or_else(|e| fail(e.to_string()));
    let scenes =
        workload::scenes(Path::new(env!("CARGO_MANIFEST_DIR"))).unwrap_or_else(|e| fail(e));
    println!("| scene / rays | query | ours (ms) | Embree (ms) | ours / Embree |");
    println!("| --- | --- | ---: | ---: | ---: |");
    for (name, scene) in &scenes {
        let e = EmbreeScene::new(scene, &device, SceneConfig::default())
            .unwrap_or_else(|e| fail(e.to_string()));
        for (kind, rays) in [
            ("camera", workload::camera_rays(scene)),
            ("random", workload::random_rays(scene)),
        ] {
            // refine the meshes before timing
            let _ = scene.intersect(&rays[0], Method::Watertight);
            check_same_hits(scene, &e, &rays);
            let row = |query: &str, ours: &dyn Fn() -> usize, embree: &dyn Fn() -> usize| {
                if !format!("{name}/{kind}/{query}").contains(&filter) {
                    return;
                }
                let (o, m, r) = workload::alternating_rounds(n, ours, embree);
                println!(
                    "| {name}, {kind} | {query} | {:.3} | {:.3} | {r:.2} |",
                    o * 1e3,
                    m * 1e3
                );
            };
            let intersect1 = || {
                rays.iter()
                    .filter(|r| matches!(e.raw().intersect1(black_box(r)), Ok(Some(_))))
                    .count()
            };
            row(
                "full",
                &|| workload::full_hits(scene, &rays, Method::Watertight),
                &intersect1,
            );
            row(
                "basic",
                &|| workload::basic_hits(scene, &rays, Method::Watertight),
                &intersect1,
            );
            row(
                "shadow",
                &|| workload::shadow_hits(scene, &rays, Method::Watertight),
                &|| {
                    rays.iter()
                        .filter(|r| matches!(e.raw().occluded1(black_box(r)), Ok(true)))
                        .count()
                },
            );
        }
    }
    candidates(&scenes, n, &filter);
}

/// The two candidate trees over one mesh, each with the mesh's vertices
/// gathered in its own order, and their build times (s).
struct Candidates {
    ours: ulpray::accel::WideBvh8,
    verts: Vec<[glam::Vec3; 3]>,
    cw: obvhs::cwbvh::CwBvh,
    cw_verts: Vec<[glam::Vec3; 3]>,
    build: (f64, f64),
}

fn v3a(v: glam::Vec3) -> glam_obvhs::Vec3A {
    glam_obvhs::Vec3A::new(v.x, v.y, v.z)
}

impl Candidates {
    /// Both trees over `data`'s triangles, timed (one build each).
    fn new(data: &ulpray::shapes::MeshData) -> Candidates {
        use ulpray::accel::{BuildItem, WideBvh8};
        let start = Instant::now();
        let ours = WideBvh8::build(&BuildItem::triangles(data));
        let ours_build = start.elapsed().as_secs_f64();
        let tris: Vec<obvhs::triangle::Triangle> = (0..data.tris.len())
            .map(|k| {
                let [a, b, c] = data.vertices(k);
                obvhs::triangle::Triangle {
                    v0: v3a(a),
                    v1: v3a(b),
                    v2: v3a(c),
                }
            })
            .collect();
        let start = Instant::now();
        let cw = obvhs::cwbvh::builder::build_cwbvh_from_tris(
            &tris,
            obvhs::BvhBuildParams::medium_build(),
            &mut std::time::Duration::default(),
        );
        let cw_build = start.elapsed().as_secs_f64();
        let gather = |order: &[u32]| -> Vec<[glam::Vec3; 3]> {
            order.iter().map(|&k| data.vertices(k as usize)).collect()
        };
        Candidates {
            verts: gather(ours.leaf_order()),
            cw_verts: gather(&cw.primitive_indices),
            ours,
            cw,
            build: (ours_build, cw_build),
        }
    }

    /// The nearest `t` through our tree.
    fn ours(&self, r: &Ray) -> Option<f32> {
        let mut best: Option<f32> = None;
        self.ours.traverse_positions(r, |pos, tmax| {
            let [a, b, c] = self.verts[pos];
            if let Some(h) = test_triangle(r, Method::Watertight, a, b, c) {
                if best.is_none_or(|t| h.t < t) {
                    best = Some(h.t);
                }
            }
            Some(best.unwrap_or(tmax))
        });
        best
    }

    /// The nearest `t` through obvhs's tree.
    fn obvhs(&self, r: &Ray) -> Option<f32> {
        let ray = obvhs::ray::Ray::new(v3a(r.o), v3a(r.d), 0.0, r.tmax);
        let mut hit = obvhs::ray::RayHit::none();
        self.cw
            .ray_traverse(ray, &mut hit, |_, id| {
                let [a, b, c] = self.cw_verts[id];
                test_triangle(r, Method::Watertight, a, b, c).map_or(f32::INFINITY, |h| h.t)
            })
            .then_some(hit.t)
    }
}

/// The candidate trees over the largest mesh of each scene, each traversed
/// for the nearest hit with the same per-triangle test (`test_triangle`,
/// the watertight test, which scales the ray for each triangle: the same
/// overhead for both): our 8-wide tree (`WideBvh8`) and obvhs's
/// compressed 8-wide tree (`CwBvh`, PLOC build, `medium_build`, on two
/// threads as ours), in alternating rounds. Prints the build times (one
/// build each), the median round times, the median ratio, and the rays
/// whose nearest `t` differs between the two. Then the watertightness
/// cases (rays from inside two closed spheres, aimed at their edges and
/// vertices, as tests/meshes.rs traces them): the rays that escape
/// through each tree (obvhs's node test has no rounding margin, so it may
/// cull a box a grazing ray meets).
fn candidates(scenes: &[(&str, Scene)], n: usize, filter: &str) {
    if !"/candidates".contains(filter) && !filter.ends_with("/candidates") {
        return;
    }
    println!();
    println!("| mesh / rays | ours, build (ms) | obvhs, build (ms) | ours (ms) | obvhs (ms) | obvhs / ours | rays whose nearest t differs |");
    println!("| --- | ---: | ---: | ---: | ---: | ---: | ---: |");
    let largest = |scene: &Scene| {
        scene
            .primitives
            .iter()
            .filter_map(|p| p.shape.refine().ok())
            .max_by_key(|d| d.tris.len())
    };
    for (name, scene) in scenes {
        if !format!("{name}/candidates").contains(filter) {
            continue;
        }
        let Some(data) = largest(scene) else { continue };
        let c = Candidates::new(&data);
        for (kind, rays) in [
            ("camera", workload::camera_rays(scene)),
            ("random", workload::random_rays(scene)),
        ] {
            let differ = rays.iter().filter(|r| c.ours(r) != c.obvhs(r)).count();
            let (o, w, ratio) = workload::alternating_rounds(
                n,
                &|| {
                    rays.iter()
                        .filter(|r| c.ours(black_box(r)).is_some())
                        .count()
                },
                &|| {
                    rays.iter()
                        .filter(|r| c.obvhs(black_box(r)).is_some())
                        .count()
                },
            );
            println!(
                "| {name} ({} triangles), {kind} | {:.1} | {:.1} | {:.3} | {:.3} | {ratio:.2} | {differ} |",
                data.tris.len(),
                c.build.0 * 1e3,
                c.build.1 * 1e3,
                o * 1e3,
                w * 1e3
            );
        }
    }
    if !"watertight/candidates".contains(filter) {
        return;
    }
    println!();
    println!("| closed mesh | rays from inside | escape through ours | escape through obvhs |");
    println!("| --- | ---: | ---: | ---: |");
    for (name, scene, rays) in ulpray::verify::meshes::watertight_cases(200_000) {
        let Some(data) = largest(&scene) else {
            continue;
        };
        let c = Candidates::new(&data);
        let ours = rays.iter().filter(|r| c.ours(r).is_none()).count();
        let cw = rays.iter().filter(|r| c.obvhs(r).is_none()).count();
        println!("| {name} | {} | {ours} | {cw} |", rays.len());
    }
}

/// The basic query agrees with the full one on every ray (the same `t`,
/// shape and triangle), and both hit where Embree hits on all but a few
/// rays (Embree's test is not watertight): the timed work is the same.
fn check_same_hits(scene: &Scene, e: &EmbreeScene, rays: &[Ray]) {
    let mut differ = 0;
    for r in rays {
        let full = scene.intersect(r, Method::Watertight);
        let basic = scene.intersect_basic(r, Method::Watertight);
        let same = match (&full, &basic) {
            (None, None) => true,
            (Some((i, f)), Some((j, b))) => {
                i == j && f.t == b.t && f.dg.shape == b.shape && f.dg.prim == b.prim
            }
            _ => false,
        };
        if !same {
            eprintln!("basic and full queries differ on {r:?}: {full:?} / {basic:?}");
            std::process::exit(1);
        }
        if full.is_some() != matches!(e.raw().intersect1(r), Ok(Some(_))) {
            differ += 1;
        }
    }
    if differ * 100 > rays.len() {
        eprintln!("ours and Embree differ on {differ} of {} rays", rays.len());
        std::process::exit(1);
    }
}
