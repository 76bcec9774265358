//! Adaptive sampling by shape id against uniform sampling, same run: rays
//! traced, render time, and each image's distance from a uniform render of
//! many more samples.
//!
//! `cargo run --release --example adaptive [-- OUT_DIR]`; with OUT_DIR, the
//! adaptive renders and their samples-per-pixel maps are written there as
//! PNG. Times are the best of three alternating runs (the machine is noisy).

use std::path::{Path, PathBuf};
use std::time::Instant;

use ulpray::render::{render, samples_image, write_png, Adaptive, EdgeKey, Image, Options, Stats};
use ulpray::scene::{default_scene, parse_file, Scene};

/// The first pass, the refined pixels' samples, and the reference's.
const BASE: u32 = 4;
const SPP: u32 = 64;
const REFERENCE: u32 = 1024;

/// How far an image is from the reference, in 8-bit sRGB levels.
struct Distance {
    rmse: f64,
    /// Pixels with a channel more than 8 levels off.
    off8: usize,
}

fn distance(a: &Image, reference: &[u8]) -> Distance {
    let a = a.to_rgb8(true);
    let mut sq = 0.0;
    let mut off8 = 0;
    for (pa, pr) in a.chunks(3).zip(reference.chunks(3)) {
        let mut worst = 0i32;
        for (x, y) in pa.iter().zip(pr) {
            let d = i32::from(*x) - i32::from(*y);
            sq += f64::from(d * d);
            worst = worst.max(d.abs());
        }
        off8 += usize::from(worst > 8);
    }
    Distance {
        rmse: (sq / a.len() as f64).sqrt(),
        off8,
    }
}

fn timed(scene: &Scene, opts: &Options) -> (Image, Stats, f64) {
    let t = Instant::now();
    let (image, stats) = render(scene, opts, None);
    (image, stats, t.elapsed().as_secs_f64())
}

fn run(name: &str, scene: &Scene, res: (u32, u32), out: Option<&Path>) {
    let uniform = |spp| Options {
        spp,
        resolution: Some(res),
        ..Options::default()
    };
    let adaptive = |by| Options {
        adaptive: Some(Adaptive { base: BASE, by }),
        ..uniform(SPP)
    };
    let (reference, _) = render(scene, &uniform(REFERENCE), None);
    let reference = reference.to_rgb8(true);
    let runs = [
        (format!("uniform {BASE} spp"), uniform(BASE)),
        (format!("uniform {SPP} spp"), uniform(SPP)),
        (
            format!("adaptive {BASE}->{SPP}, by shape"),
            adaptive(EdgeKey::Shape),
        ),
        (
            format!("adaptive {BASE}->{SPP}, by primitive"),
            adaptive(EdgeKey::Primitive),
        ),
        (
            format!("adaptive {BASE}->{SPP}, by shadow"),
            adaptive(EdgeKey::Shadow),
        ),
    ];
    let mut best = vec![f64::INFINITY; runs.len()];
    let mut results = Vec::new();
    for round in 0..3 {
        for (i, (_, opts)) in runs.iter().enumerate() {
            let (image, stats, s) = timed(scene, opts);
            best[i] = best[i].min(s);
            if round == 0 {
                results.push((image, stats));
            }
        }
    }
    let (w, h) = res;
    println!("{name}, {w}x{h}; reference: uniform {REFERENCE} spp; distance in 8-bit sRGB levels");
    println!("| sampling | refined pixels | camera rays | shadow rays | time (s) | time / uniform {SPP} | RMSE | pixels > 8 levels off |");
    println!("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |");
    let t_uniform = best[1];
    for (i, (label, _)) in runs.iter().enumerate() {
        let (image, stats) = &results[i];
        let d = distance(image, &reference);
        println!(
            "| {label} | {} | {} | {} | {:.3} | {:.3} | {:.2} | {} |",
            stats.refined_pixels,
            stats.camera_rays,
            stats.shadow_rays,
            best[i],
            best[i] / t_uniform,
            d.rmse,
            d.off8
        );
    }
    println!();
    if let Some(dir) = out {
        for (i, (label, opts)) in runs.iter().enumerate().skip(2) {
            let by = match opts.adaptive {
                Some(a) => a.by,
                None => continue,
            };
            let (image, stats) = &results[i];
            let file = |what: &str| dir.join(format!("adaptive-{name}-{by}{what}.png"));
            let r = write_png(image, true, &file("")).and_then(|()| {
                write_png(&samples_image(image, stats, SPP), false, &file("-samples"))
            });
            if let Err(e) = r {
                eprintln!("{label}: cannot write into {}: {e}", dir.display());
            }
        }
    }
}

fn main() {
    println!("{}", ulpray::verify::workload::machine_line());
    let out = std::env::args().nth(1).map(PathBuf::from);
    let default = default_scene().expect("the built-in scene");
    run("default", &default, (640, 360), out.as_deref());
    let killeroo =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/derived/killeroo-simple-mesh.pbrt");
    let killeroo = parse_file(&killeroo).expect("the killeroo scene");
    run("killeroo", &killeroo, (350, 350), out.as_deref());
}
