//! What the watertight test's escalations cost on the benchmark's scenes
//! (the killeroo, the 523,264- and the 1,047,552-triangle spheres; camera
//! and random rays, [`ulpray::verify::workload`]): how many rays escalate
//! (a triangle test the `f32` frame could not decide, answered by a test
//! that can), how many escalations there are, the time per ray of the
//! whole set, and the time per ray of the escalated rays alone.
//!
//! ```text
//! cargo run --release --example escalation_cost [REPS]
//! ```
//!
//! The times are medians of `REPS` (default 5) passes of the full query.
//! The cost of the escalations is their rays' extra time over the mean,
//! times their share of the rays.

use std::path::Path;
use std::time::Instant;

use ulpray::shapes::watertight_escalations;
use ulpray::verify::workload::{camera_rays, random_rays, scenes};
use ulpray::{Method, Ray};

fn median_ns(scene: &ulpray::scene::Scene, rays: &[Ray], reps: usize) -> f64 {
    let mut v: Vec<f64> = (0..reps)
        .map(|_| {
            let t = Instant::now();
            let hits = ulpray::verify::workload::full_hits(scene, rays, Method::Watertight);
            std::hint::black_box(hits);
            t.elapsed().as_nanos() as f64 / rays.len().max(1) as f64
        })
        .collect();
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    println!("{}", ulpray::verify::workload::machine_line());
    let reps: usize = std::env::args()
        .nth(1)
        .map_or(5, |s| s.parse().expect("REPS is a count"));
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let scenes = scenes(root).unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(1)
    });
    println!("| scene / rays | rays | escalated rays | escalations | ns/ray, all | ns/ray, escalated | cost of the escalations |");
    println!("| --- | ---: | ---: | ---: | ---: | ---: | ---: |");
    for (name, scene) in &scenes {
        for (kind, rays) in [
            ("camera", camera_rays(scene)),
            ("random", random_rays(scene)),
        ] {
            let mut escalated = Vec::new();
            let before_all = watertight_escalations();
            for r in &rays {
                let before = watertight_escalations();
                std::hint::black_box(scene.intersect(r, Method::Watertight));
                if watertight_escalations() != before {
                    escalated.push(*r);
                }
            }
            let count = watertight_escalations() - before_all;
            let all = median_ns(scene, &rays, reps);
            let (esc, cost) = if escalated.is_empty() {
                ("-".to_string(), 0.0)
            } else {
                let e = median_ns(scene, &escalated, reps);
                let share = escalated.len() as f64 / rays.len() as f64;
                (format!("{e:.0}"), (e - all).max(0.0) * share / all)
            };
            println!(
                "| {name} {kind} | {} | {} | {count} | {all:.0} | {esc} | {:.4}% |",
                rays.len(),
                escalated.len(),
                cost * 100.0
            );
        }
    }
}
