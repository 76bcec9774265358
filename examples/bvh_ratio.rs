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
//! cargo run --release --example bvh_ratio [ROUNDS]
//! ```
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
use ulpray::verify::workload;
use ulpray::{Method, ShapeId};

/// The median of `v` (sorted in place).
fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Seconds `f` takes.
fn time(f: impl FnOnce() -> usize) -> f64 {
    let start = Instant::now();
    black_box(f());
    start.elapsed().as_secs_f64()
}

/// The median round time of each contender (s) and the median ratio of
/// Embree's time to ours.
fn rounds(n: usize, ours: impl Fn() -> usize, embree: impl Fn() -> usize) -> (f64, f64, f64) {
    let (mut to, mut te, mut ratio) = (Vec::new(), Vec::new(), Vec::new());
    for round in 0..n {
        // each timed pass follows an untimed one of its own, so that it
        // finds its own data in the caches, as in criterion's iterations
        let warm = |f: &dyn Fn() -> usize| {
            black_box(f());
            time(f)
        };
        let (a, b) = if round % 2 == 0 {
            let a = warm(&ours);
            (a, warm(&embree))
        } else {
            let b = warm(&embree);
            (warm(&ours), b)
        };
        to.push(a);
        te.push(b);
        ratio.push(b / a);
    }
    (median(&mut to), median(&mut te), median(&mut ratio))
}

fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(31);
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
            let row = |query: &str, (o, m, r): (f64, f64, f64)| {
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
                rounds(
                    n,
                    || {
                        rays.iter()
                            .filter(|r| scene.intersect(black_box(r), Method::Watertight).is_some())
                            .count()
                    },
                    intersect1,
                ),
            );
            row(
                "basic",
                rounds(
                    n,
                    || {
                        rays.iter()
                            .filter(|r| {
                                scene
                                    .intersect_basic(black_box(r), Method::Watertight)
                                    .is_some()
                            })
                            .count()
                    },
                    intersect1,
                ),
            );
            row(
                "shadow",
                rounds(
                    n,
                    || {
                        rays.iter()
                            .filter(|r| {
                                scene.intersect_p(black_box(r), Method::Watertight, ShapeId::NONE)
                            })
                            .count()
                    },
                    || {
                        rays.iter()
                            .filter(|r| matches!(e.raw().occluded1(black_box(r)), Ok(true)))
                            .count()
                    },
                ),
            );
        }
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
