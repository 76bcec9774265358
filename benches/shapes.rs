//! ns per ray–shape test for each quadric and each quadratic method, on hitting
//! and missing rays; BVH build and render time of the default scene.
//!
//! `cargo bench --bench shapes`; figures in docs/benchmarks.md.

use std::hint::black_box;
use std::sync::Arc;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use glam::Vec3;
use ulpray::accel::{BuildItem, WideBvh};
use ulpray::geometry::{Ray, Transform};
use ulpray::render::{render, Options};
use ulpray::scene::default_scene;
use ulpray::shape::{Shape, ShapeCommon, ShapeId};
use ulpray::shapes::{Cone, Cylinder, Disk, Hyperboloid, Paraboloid, Quadric, Sphere};
use ulpray::Method;

const BATCH: usize = 512;

fn shapes() -> Vec<Arc<dyn Shape>> {
    let c = || ShapeCommon::new(Transform::IDENTITY, false, ShapeId(1));
    vec![
        Arc::new(Quadric::new(
            Sphere::new(1.0, -0.8, 0.9, 300.0).unwrap(),
            c(),
        )),
        Arc::new(Quadric::new(
            Cylinder::new(1.0, -1.0, 1.0, 300.0).unwrap(),
            c(),
        )),
        Arc::new(Quadric::new(Disk::new(0.0, 1.0, 0.2, 300.0).unwrap(), c())),
        Arc::new(Quadric::new(Cone::new(1.5, 1.0, 300.0).unwrap(), c())),
        Arc::new(Quadric::new(
            Paraboloid::new(1.0, 0.0, 1.5, 300.0).unwrap(),
            c(),
        )),
        Arc::new(Quadric::new(
            Hyperboloid::new(Vec3::new(1.0, -0.5, -1.0), Vec3::new(0.5, 1.0, 1.0), 300.0).unwrap(),
            c(),
        )),
    ]
}

/// A deterministic stream of numbers in [0, 1).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f32 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }
}

/// `BATCH` rays that hit (by the q-form) and `BATCH` that miss: origins on a
/// sphere of radius 4, aimed at points around the shape's box.
fn batches(s: &dyn Shape) -> (Vec<Ray>, Vec<Ray>) {
    let b = s.object_bound();
    let (c, ext) = (b.centroid(), b.diagonal());
    let mut rng = Lcg(42);
    let (mut hit, mut miss) = (Vec::new(), Vec::new());
    while hit.len() < BATCH || miss.len() < BATCH {
        let u = Vec3::new(rng.next() - 0.5, rng.next() - 0.5, rng.next() - 0.5);
        let Some(u) = u.try_normalize() else { continue };
        let o = c + u * 4.0;
        let t = c + ext * Vec3::new(rng.next() - 0.5, rng.next() - 0.5, rng.next() - 0.5) * 1.4;
        let r = Ray::new(o, t - o);
        if s.intersect_p(&r, Method::QForm) {
            if hit.len() < BATCH {
                hit.push(r);
            }
        } else if miss.len() < BATCH {
            miss.push(r);
        }
    }
    (hit, miss)
}

fn ray_shape(c: &mut Criterion) {
    for s in shapes() {
        let (hit, miss) = batches(s.as_ref());
        let mut g = c.benchmark_group(format!("ray_{}", s.name()));
        g.throughput(Throughput::Elements(BATCH as u64));
        for m in Method::QUADRIC {
            if m == Method::Geometric && s.name() != "sphere" {
                continue;
            }
            for (kind, rays) in [("hit", &hit), ("miss", &miss)] {
                g.bench_with_input(
                    BenchmarkId::new(format!("intersect_p/{kind}"), m),
                    rays,
                    |b, rays| {
                        b.iter(|| {
                            rays.iter()
                                .filter(|r| s.intersect_p(black_box(r), m))
                                .count()
                        })
                    },
                );
                g.bench_with_input(
                    BenchmarkId::new(format!("intersect/{kind}"), m),
                    rays,
                    |b, rays| {
                        b.iter(|| {
                            rays.iter()
                                .filter_map(|r| s.intersect(black_box(r), m))
                                .count()
                        })
                    },
                );
            }
        }
        g.finish();
    }
}

fn scene(c: &mut Criterion) {
    let scene = default_scene().unwrap();
    let items: Vec<BuildItem> = scene
        .primitives
        .iter()
        .map(|p| BuildItem::of(p.shape.as_ref()))
        .collect();
    let mut g = c.benchmark_group("default_scene");
    g.bench_function("parse_and_build", |b| b.iter(|| default_scene().unwrap()));
    g.bench_function("bvh_build", |b| {
        b.iter(|| WideBvh::build(black_box(&items)))
    });
    let opts = Options {
        resolution: Some((320, 180)),
        spp: 1,
        ..Options::default()
    };
    g.sample_size(10);
    g.bench_function("render_320x180_1spp", |b| {
        b.iter(|| render(&scene, &opts, None))
    });
    g.finish();
}

/// The reference path per ray at 64, 128 and 256 bits (one attempt at a
/// fixed precision, decided or not) beside the f32 q-form, on the same
/// hitting rays of each quadric.
fn reference(c: &mut Criterion) {
    use ulpray::verify::query;
    use ulpray_reference::{intersect_with, Precision};
    let mut g = c.benchmark_group("reference");
    let mut rays = Vec::new();
    for s in shapes() {
        let (hit, _) = batches(s.as_ref());
        rays.extend(hit.into_iter().take(64).map(|r| (s.clone(), r)));
    }
    g.throughput(Throughput::Elements(rays.len() as u64));
    g.bench_function("f32_qform", |b| {
        b.iter(|| {
            rays.iter()
                .filter(|(s, r)| s.intersect(black_box(r), Method::QForm).is_some())
                .count()
        })
    });
    let queries: Vec<_> = rays
        .iter()
        .filter_map(|(s, r)| query(s.as_ref(), r))
        .collect();
    for bits in [64u32, 128, 256] {
        let p = Precision {
            start: bits,
            cap: bits,
        };
        g.bench_function(BenchmarkId::new("mpfr", bits), |b| {
            b.iter(|| {
                queries
                    .iter()
                    .filter(|q| intersect_with(black_box(q), p).is_ok())
                    .count()
            })
        });
    }
    g.finish();
}

/// The machine the figures below come from, printed before them.
fn machine(_: &mut Criterion) {
    println!("{}", ulpray::verify::workload::machine_line());
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(1))
        .sample_size(20);
    targets = machine, ray_shape, scene, reference
}
criterion_main!(benches);
