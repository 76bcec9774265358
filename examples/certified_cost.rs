//! The cost of the `certified` method against its baseline on the same rays
//! in the same run: `qform` on a quadric family of the report's catalog,
//! `watertight` (what `qform` means on triangles) on a scene's camera rays.
//!
//! ```text
//! cargo run --release --example certified_cost -- family random [REPS [METHOD]]
//! cargo run --release --example certified_cost -- scene tests/data/derived/killeroo-simple-mesh.pbrt [REPS [METHOD]]
//! ```
//!
//! Each round times `REPS` passes over the rays (a scene's 64×64 camera
//! rays, one per pixel centre; a family's 400 rays a shape, seed 1, each
//! shape alone in a scene as the report traces it) with the baseline, then
//! with `certified`; it prints every round's ns per ray and their ratio,
//! then the median ratio of seven rounds. With `METHOD`, one round of that
//! method alone, and with `REPS` 0 nothing is traced: under `valgrind
//! --tool=callgrind` the difference of the two instruction counts, over
//! `REPS` times the rays, is the method's instructions per ray, which the
//! machine's load does not move (docs/benchmarks.md).

use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use ulpray::render::Camera;
use ulpray::scene::{parse_file, Scene};
use ulpray::verify::catalog::{generate, Family, Kind};
use ulpray::{Method, Ray};

fn usage() -> ! {
    eprintln!("usage: certified_cost family NAME [REPS [METHOD]] | scene FILE [REPS [METHOD]]");
    std::process::exit(2)
}

/// Each ray with the scene it is traced in.
type Work = Vec<(Arc<Scene>, Ray)>;

fn family(name: &str) -> Work {
    let Some(f) = Family::from_name(name) else {
        usage()
    };
    let kinds: Vec<Kind> = if f.is_triangle() {
        vec![Kind::Mesh]
    } else {
        Kind::QUADRICS.to_vec()
    };
    let mut work = Vec::new();
    for k in kinds {
        for c in generate(f, k, 400, 1) {
            work.push((Arc::new(Scene::of_shape(c.shape)), c.ray));
        }
    }
    work
}

fn scene(file: &str) -> Work {
    let s = match parse_file(Path::new(file)) {
        Ok(s) => Arc::new(s),
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(1)
        }
    };
    let cam = Camera::new(&s.camera.unwrap_or_default(), &s.film);
    let side = 64u32;
    let (sx, sy) = (
        s.film.xres as f32 / side as f32,
        s.film.yres as f32 / side as f32,
    );
    (0..side * side)
        .map(|i| {
            let r = cam.ray(
                ((i % side) as f32 + 0.5) * sx,
                ((i / side) as f32 + 0.5) * sy,
            );
            (Arc::clone(&s), r)
        })
        .collect()
}

fn ns_per_ray(work: &Work, method: Method, reps: usize) -> f64 {
    let start = Instant::now();
    let mut hits = 0usize;
    for _ in 0..reps {
        for (s, r) in work {
            hits += usize::from(s.intersect(std::hint::black_box(r), method).is_some());
        }
    }
    std::hint::black_box(hits);
    start.elapsed().as_nanos() as f64 / (reps * work.len()).max(1) as f64
}

fn main() {
    println!("{}", ulpray::verify::workload::machine_line());
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (work, baseline) = match args.first().map(String::as_str) {
        Some("family") => {
            let name = args.get(1).unwrap_or_else(|| usage());
            let base = if Family::from_name(name).is_some_and(Family::is_triangle) {
                Method::Watertight
            } else {
                Method::QForm
            };
            (family(name), base)
        }
        Some("scene") => (
            scene(args.get(1).unwrap_or_else(|| usage())),
            Method::Watertight,
        ),
        _ => usage(),
    };
    let reps: usize = match args.get(2) {
        Some(r) => r.parse().unwrap_or_else(|_| usage()),
        None => 200,
    };
    // refine every mesh before timing
    for (s, r) in &work {
        let _ = s.intersect(r, baseline);
    }
    if reps == 0 {
        return;
    }
    if let Some(m) = args.get(3) {
        let m: Method = m.parse().unwrap_or_else(|_| usage());
        println!("{}: {:.1} ns/ray", m.name(), ns_per_ray(&work, m, reps));
        return;
    }
    let mut ratios = Vec::new();
    for round in 0..7 {
        let b = ns_per_ray(&work, baseline, reps);
        let c = ns_per_ray(&work, Method::Certified, reps);
        println!(
            "round {round}: {} {b:.1} ns/ray, certified {c:.1} ns/ray, ratio {:.3}",
            baseline.name(),
            c / b
        );
        ratios.push(c / b);
    }
    ratios.sort_by(f64::total_cmp);
    println!(
        "{} rays; median ratio certified / {}: {:.3}",
        work.len(),
        baseline.name(),
        ratios[ratios.len() / 2]
    );
}
