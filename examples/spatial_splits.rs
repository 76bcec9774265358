//! The mesh tree with spatial splits against the one with object splits
//! only, and both against Embree's medium-quality build (its default, no
//! spatial splits) and its high-quality one (spatial splits), on a mesh of
//! long thin triangles (a tilted cylinder's side, [`workload::thin_mesh`])
//! and on the 523,264-triangle sphere of the benchmark, whose triangles
//! are small.
//!
//! ```text
//! cargo run --release --example spatial_splits [ROUNDS]
//! ```
//!
//! For each mesh: the build time of each tree (the median of five builds of
//! [`MeshAccel::with_splits`]; Embree's: its scene made and committed, the
//! buffer copies with the tree), its triangle references and counted bytes
//! per triangle ([`MeshAccel::memory_bytes`]); then for camera and random
//! rays (4,096 each) the median time of the basic query in alternating
//! rounds ([`workload::alternating_rounds`]) and the ratios: the
//! object-split tree's time over the spatial one's, and Embree's (medium,
//! high) over the spatial one's (higher is better for spatial splits).

use std::hint::black_box;
use std::sync::Arc;

use ulpray::accel::spatial::Splits;
use ulpray::embree::{Device, EmbreeScene, SceneConfig};
use ulpray::scene::MeshAccel;
use ulpray::scene::Scene;
use ulpray::verify::workload;
use ulpray::Method;

fn main() {
    println!("{}", ulpray::verify::workload::machine_line());
    let n: usize = match std::env::args().nth(1) {
        None => 21,
        Some(s) => match s.parse() {
            Ok(n) if n >= 1 => n,
            _ => {
                eprintln!("spatial_splits: ROUNDS must be a whole number of at least 1, not {s:?}");
                std::process::exit(2)
            }
        },
    };
    let fail = |e: String| -> ! {
        eprintln!("{e}");
        std::process::exit(1)
    };
    let device = Device::new().unwrap_or_else(|e| fail(e.to_string()));
    type Make = fn(Splits) -> Result<Scene, String>;
    let meshes: [(&str, Make); 2] = [
        ("sphere131k + 256 needles", |s| {
            workload::needles_mesh(257, 256, 256, s)
        }),
        ("sphere523k", |s| workload::big_mesh_with(512, 512, s)),
    ];
    println!("| mesh | triangles | tree | build (ms) | references a triangle | bytes a triangle |");
    println!("| --- | ---: | --- | ---: | ---: | ---: |");
    let mut timed = Vec::new();
    for (name, make) in meshes {
        let object = make(Splits::Object).unwrap_or_else(|e| fail(e));
        let spatial = make(Splits::Spatial).unwrap_or_else(|e| fail(e));
        let Some(Ok(data)) = object.primitives.first().map(|p| p.shape.refine()) else {
            fail(format!("{name}: no mesh"))
        };
        let tris = data.tris.len();
        for (tree, splits) in [("object", Splits::Object), ("spatial", Splits::Spatial)] {
            let mut times = Vec::new();
            let mut last = None;
            for _ in 0..5 {
                let d = Arc::clone(&data);
                let start = std::time::Instant::now();
                last = Some(black_box(MeshAccel::with_splits(d, splits)));
                times.push(start.elapsed().as_secs_f64());
            }
            let Some(accel) = last else { continue };
            println!(
                "| {name} | {tris} | {tree} | {:.1} | {:.3} | {:.1} |",
                workload::median(&mut times) * 1e3,
                accel.references() as f64 / tris as f64,
                accel.memory_bytes() as f64 / tris as f64
            );
        }
        for (tree, high_quality) in [("Embree medium", false), ("Embree high", true)] {
            let config = SceneConfig {
                high_quality,
                ..SceneConfig::default()
            };
            let mut times = Vec::new();
            for _ in 0..5 {
                let start = std::time::Instant::now();
                let e = EmbreeScene::new(&object, &device, config);
                times.push(start.elapsed().as_secs_f64());
                if let Err(e) = black_box(e) {
                    fail(e.to_string());
                }
            }
            println!(
                "| {name} | {tris} | {tree} | {:.1} | | |",
                workload::median(&mut times) * 1e3
            );
        }
        timed.push((name, object, spatial));
    }
    println!();
    println!("| mesh / rays | spatial (ms) | object (ms) | Embree medium (ms) | Embree high (ms) | object / spatial | medium / spatial | high / spatial |");
    println!("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |");
    for (name, object, spatial) in &timed {
        let embree = |high_quality| {
            let config = SceneConfig {
                high_quality,
                ..SceneConfig::default()
            };
            EmbreeScene::new(object, &device, config).unwrap_or_else(|e| fail(e.to_string()))
        };
        let (medium, high) = (embree(false), embree(true));
        for (kind, rays) in [
            ("camera", workload::camera_rays(object)),
            ("random", workload::random_rays(object)),
        ] {
            // refine and build before timing
            let _ = object.intersect(&rays[0], Method::Watertight);
            let _ = spatial.intersect(&rays[0], Method::Watertight);
            let ours = |s: &Scene| workload::basic_hits(s, &rays, Method::Watertight);
            let theirs = |e: &EmbreeScene| {
                rays.iter()
                    .filter(|r| matches!(e.raw().intersect1(black_box(r)), Ok(Some(_))))
                    .count()
            };
            if ours(spatial) != ours(object) {
                fail(format!("{name}, {kind}: the two trees' hits differ"));
            }
            let (ts, to, r_obj) =
                workload::alternating_rounds(n, &|| ours(spatial), &|| ours(object));
            let (_, tm, r_med) =
                workload::alternating_rounds(n, &|| ours(spatial), &|| theirs(&medium));
            let (_, th, r_high) =
                workload::alternating_rounds(n, &|| ours(spatial), &|| theirs(&high));
            println!(
                "| {name}, {kind} | {:.3} | {:.3} | {:.3} | {:.3} | {r_obj:.2} | {r_med:.2} | {r_high:.2} |",
                ts * 1e3,
                to * 1e3,
                tm * 1e3,
                th * 1e3
            );
        }
    }
}
