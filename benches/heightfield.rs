//! A height field's two intersectors as the grid grows from 10² to 10⁶
//! cells: the walk over cells against the refined mesh in a BVH, and
//! Embree's grid, on the same rays in the same run (one thread).
//!
//! `cargo bench --bench heightfield`; figures in docs/benchmarks.md.

use std::hint::black_box;
use std::sync::Arc;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use glam::Vec3;
use ulpray::embree::{Device, EmbreeScene, SceneConfig};
use ulpray::geometry::{Ray, Transform};
use ulpray::scene::LazyAggregate;
use ulpray::scene::Scene;
use ulpray::shape::{Shape, ShapeCommon, ShapeId};
use ulpray::shapes::{Heightfield, HeightfieldIntersector};
use ulpray::verify::catalog::Rng;
use ulpray::Method;

const RAYS: usize = 4096;

/// A terrain of `n × n` cells: a few sine waves and a little noise, scaled
/// to the unit square's size, placed 4 × 4 × 1 about the origin.
fn terrain(n: usize) -> Arc<Heightfield> {
    let mut rng = Rng::new(5);
    let m = n + 1;
    let z = (0..m * m)
        .map(|k| {
            let (x, y) = ((k % m) as f64 / n as f64, (k / m) as f64 / n as f64);
            let h = 0.05 * (7.0 * x).sin() * (5.0 * y).cos() + 0.03 * (23.0 * x + 11.0 * y).sin();
            (h + 0.002 * rng.range(-1.0, 1.0)) as f32
        })
        .collect();
    let t = Transform::from_f64(
        ulpray::geometry::build::scale(glam::DVec3::new(4.0, 4.0, 1.0))
            * ulpray::geometry::build::translate(glam::DVec3::new(-0.5, -0.5, 0.0)),
    )
    .unwrap();
    let c = ShapeCommon::new(t, false, ShapeId(1));
    Arc::new(Heightfield::new(m, m, z, c, HeightfieldIntersector::Cells).unwrap())
}

/// Rays from above at 30° to 80° elevation, aimed at random points of the
/// terrain (seed 9); and rays that graze it, 1° to 5° above the horizon.
fn rays(grazing: bool) -> Vec<Ray> {
    let mut rng = Rng::new(9);
    (0..RAYS)
        .map(|_| {
            let target = Vec3::new(
                rng.range(-1.8, 1.8) as f32,
                rng.range(-1.8, 1.8) as f32,
                0.0,
            );
            let (lo, hi) = if grazing { (1.0, 5.0) } else { (30.0, 80.0) };
            let el = rng.range(lo, hi).to_radians() as f32;
            let az = rng.range(0.0, std::f64::consts::TAU) as f32;
            let dir = Vec3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin());
            Ray::new(target + dir * 6.0, -dir)
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let device = Device::new().unwrap();
    let mut g = c.benchmark_group("heightfield");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(2))
        .throughput(Throughput::Elements(RAYS as u64));
    for n in [10usize, 32, 100, 316, 1000] {
        let hf = terrain(n);
        let mesh = LazyAggregate::new(hf.clone());
        let _ = mesh.refine();
        let scene = Scene::of_shape(hf.clone());
        let embree = EmbreeScene::new(&scene, &device, SceneConfig::default()).unwrap();
        for (kind, rays) in [("steep", rays(false)), ("grazing", rays(true))] {
            // the mesh's BVH is built by its first ray, outside the timing
            black_box(mesh.intersect(&rays[0], Method::Watertight));
            let id = |who: &str| BenchmarkId::new(format!("{kind}/{who}"), n * n);
            g.bench_function(id("cells"), |b| {
                b.iter(|| {
                    for r in &rays {
                        black_box(hf.intersect(r, Method::Watertight));
                    }
                })
            });
            g.bench_function(id("mesh-bvh"), |b| {
                b.iter(|| {
                    for r in &rays {
                        black_box(mesh.intersect(r, Method::Watertight));
                    }
                })
            });
            g.bench_function(id("embree-grid"), |b| {
                b.iter(|| {
                    for r in &rays {
                        let _ = black_box(embree.raw().intersect1(r));
                    }
                })
            });
        }
    }
    g.finish();
}

/// The machine the figures below come from, printed before them.
fn machine(_: &mut Criterion) {
    println!("{}", ulpray::verify::workload::machine_line());
}

criterion_group!(benches, machine, bench);
criterion_main!(benches);
