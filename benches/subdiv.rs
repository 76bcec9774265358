//! Loop subdivision: the refinement's time and memory per level on pbrt-v3's
//! killeroo, and ray throughput on the refined killeroo scene against
//! Embree's on the same triangles, in the same run (one thread).
//!
//! `cargo bench --bench subdiv`; figures in docs/benchmarks.md.

use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use ulpray::accel::{BuildItem, WideBvh8};
use ulpray::embree::{Device, EmbreeScene, SceneConfig};
use ulpray::geometry::Ray;
use ulpray::scene::{parse_source, Scene};
use ulpray::shapes::LoopSubdiv;
use ulpray::shapes::Refines;
use ulpray::{Method, Shape, ShapeKind};

/// killeroo-simple.pbrt with its killeroos at `levels`.
fn scene(levels: u32) -> Scene {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/pbrt-v3");
    let main = std::fs::read_to_string(dir.join("killeroo-simple.pbrt")).unwrap();
    let geo = std::fs::read_to_string(dir.join("geometry/killeroo.pbrt")).unwrap();
    let geo = geo.replace(
        "\"integer nlevels\" [1 ]",
        &format!("\"integer nlevels\" [{levels}]"),
    );
    let text = main.replace("Include \"geometry/killeroo.pbrt\"", &geo);
    parse_source(&text, "killeroo", &dir).unwrap()
}

fn control(s: &Scene) -> &LoopSubdiv {
    s.primitives
        .iter()
        .find_map(|p| match p.shape.kind() {
            ShapeKind::Refined(ulpray::shapes::RefinedRef::LoopSubdiv(l)) => Some(l),
            _ => None,
        })
        .unwrap()
}

fn camera_rays(s: &Scene, side: u32) -> Vec<Ray> {
    ulpray::verify::workload::camera_grid(s, side)
}

fn refine(c: &mut Criterion) {
    let s = scene(1);
    let k = control(&s);
    let idx: Vec<i64> = k.faces.iter().flatten().map(|&i| i as i64).collect();
    let mut g = c.benchmark_group("loop_refine");
    g.sample_size(10).measurement_time(Duration::from_secs(3));
    for levels in 1..=3 {
        let make = || {
            LoopSubdiv::new(&idx, k.p.clone(), levels, k.beta, k.boundary, *k.common())
                .unwrap()
                .0
        };
        let data = make().refine().unwrap();
        let bvh = WideBvh8::build(&BuildItem::triangles(&data));
        let (nv, nt) = (data.p.len(), data.tris.len());
        // positions and normals (12 bytes a vertex), triangles (12) and their
        // file indices (4); the 8-wide BVH's nodes (256) and item order (4),
        // and its leaf-ordered copy of the vertices (36) and triangle
        // numbers (4)
        let mesh_bytes = nv * 24 + nt * 16;
        let bvh_bytes = bvh.memory_bytes() + nt * 40;
        eprintln!(
            "level {levels}: {nt} triangles, {nv} vertices; mesh {:.1} MB, BVH {:.1} MB ({:.0} bytes a triangle in all)",
            mesh_bytes as f64 / 1e6,
            bvh_bytes as f64 / 1e6,
            (mesh_bytes + bvh_bytes) as f64 / nt as f64
        );
        g.bench_function(BenchmarkId::new("refine", levels), |b| {
            b.iter(|| black_box(make().refine().unwrap().tris.len()))
        });
    }
    g.finish();
}

fn throughput(c: &mut Criterion) {
    let device = Device::new().unwrap();
    for levels in [1, 3] {
        let s = scene(levels);
        for p in &s.primitives {
            let _ = p.shape.refine();
        }
        let e = EmbreeScene::new(&s, &device, SceneConfig::default()).unwrap();
        let rays = camera_rays(&s, 64);
        // build our BVHs before timing: one ray through each killeroo's box
        for r in &rays {
            let _ = s.intersect(r, Method::Watertight);
        }
        let mut g = c.benchmark_group(format!("killeroo_level{levels}/camera"));
        g.sample_size(10)
            .measurement_time(Duration::from_secs(3))
            .throughput(Throughput::Elements(rays.len() as u64));
        g.bench_function("ours/watertight", |b| {
            b.iter(|| {
                rays.iter()
                    .filter(|r| s.intersect(black_box(r), Method::Watertight).is_some())
                    .count()
            })
        });
        g.bench_function("embree/intersect1", |b| {
            b.iter(|| {
                rays.iter()
                    .filter(|r| matches!(e.raw().intersect1(black_box(r)), Ok(Some(_))))
                    .count()
            })
        });
        g.finish();
    }
}

/// The machine the figures below come from, printed before them.
fn machine(_: &mut Criterion) {
    println!("{}", ulpray::verify::workload::machine_line());
}

criterion_group!(benches, machine, refine, throughput);
criterion_main!(benches);
