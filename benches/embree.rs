//! Ours against Embree in the same run: rays per second for camera rays and
//! random rays, on the killeroo mesh and on meshes of 523,264 and 1,047,552
//! triangles, for each of our triangle methods and for Embree's single-ray
//! and 8-wide packet calls; BVH build time against Embree's; and the
//! candidate trees (binary, 4-wide, 8-wide) over the same mesh in the same
//! run; and a million surfels against Embree's oriented disc points.
//!
//! `cargo bench --bench embree`; figures in docs/benchmarks.md.

use std::hint::black_box;
use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use glam::Vec3;
use ulpray::embree::{Device, EmbreeScene, SceneBuilder, SceneConfig};
use ulpray::geometry::Ray;
use ulpray::scene::Scene;
use ulpray::shapes::test_triangle;
use ulpray::verify::catalog::Rng;
use ulpray::verify::workload::{self, camera_rays, random_rays};
use ulpray::Method;

const N: usize = workload::RAYS;

/// The killeroo, the 523,264-triangle sphere and a 1,047,552-triangle one
/// ([`ulpray::verify::workload`]).
fn scenes() -> [(&'static str, Scene); 3] {
    workload::scenes(Path::new(env!("CARGO_MANIFEST_DIR"))).unwrap()
}

fn throughput(c: &mut Criterion) {
    let device = Device::new().unwrap();
    for (name, scene) in scenes() {
        let e = EmbreeScene::new(&scene, &device, SceneConfig::default()).unwrap();
        for (kind, rays) in [
            ("camera", camera_rays(&scene)),
            ("random", random_rays(&scene)),
        ] {
            // refine the meshes before timing
            let _ = scene.intersect(&rays[0], Method::Watertight);
            let mut g = c.benchmark_group(format!("{name}/{kind}"));
            g.throughput(Throughput::Elements(rays.len() as u64));
            for m in Method::TRIANGLE {
                g.bench_function(BenchmarkId::new("ours", m.name()), |b| {
                    b.iter(|| workload::full_hits(&scene, &rays, m))
                });
            }
            // the nearest hit without differential geometry: what
            // rtcIntersect1 answers
            g.bench_function("ours-basic/watertight", |b| {
                b.iter(|| workload::basic_hits(&scene, &rays, Method::Watertight))
            });
            g.bench_function("embree/intersect1", |b| {
                b.iter(|| {
                    rays.iter()
                        .filter(|r| matches!(e.raw().intersect1(black_box(r)), Ok(Some(_))))
                        .count()
                })
            });
            g.bench_function("embree/intersect1+our_geometry", |b| {
                b.iter(|| {
                    rays.iter()
                        .filter(|r| matches!(e.intersect(black_box(r)), Ok(Some(_))))
                        .count()
                })
            });
            g.bench_function("embree/intersect8", |b| {
                b.iter(|| {
                    rays.chunks(8)
                        .map(|ch| {
                            e.raw()
                                .intersect8(black_box(ch))
                                .map_or(0, |h| h.iter().flatten().count())
                        })
                        .sum::<usize>()
                })
            });
            g.finish();
        }
    }
}

fn build(c: &mut Criterion) {
    let device = Device::new().unwrap();
    let mut g = c.benchmark_group("bvh_build");
    g.sample_size(10);
    for (name, scene) in scenes() {
        let meshes: Vec<_> = scene
            .primitives
            .iter()
            .filter_map(|p| p.shape.refine().ok())
            .collect();
        g.bench_function(BenchmarkId::new("ours", name), |b| {
            b.iter(|| {
                // what a mesh builds for its first ray: the tree and the
                // triangles gathered in its leaf order, as Embree's commit
                // builds its tree and its leaves
                for m in &meshes {
                    black_box(ulpray::scene::MeshAccel::new(m.clone()));
                }
            })
        });
        g.bench_function(BenchmarkId::new("embree", name), |b| {
            b.iter(|| {
                let mut sb = SceneBuilder::new(&device, SceneConfig::default()).unwrap();
                for m in &meshes {
                    sb.triangles(&m.p, &m.tris).unwrap();
                }
                black_box(sb.commit().unwrap())
            })
        });
    }
    g.finish();
}

/// The nearest `t` on a mesh whose vertices `verts` are gathered in the
/// leaf order of `tree`, by the watertight test.
macro_rules! nearest {
    ($tree:expr, $verts:expr, $ray:expr) => {{
        let mut best: Option<f32> = None;
        $tree.traverse_positions($ray, |pos, tmax| {
            let [a, b, c] = $verts[pos];
            if let Some(h) = test_triangle($ray, Method::Watertight, a, b, c) {
                if best.is_none_or(|t| h.t < t) {
                    best = Some(h.t);
                }
            }
            Some(best.unwrap_or(tmax))
        });
        best
    }};
}

/// The candidate trees in the same run: the binary BVH, the 4-wide and the
/// 8-wide one over the same leaves, each traversed with the same per
/// triangle test (`test_triangle`, which scales the ray for each triangle:
/// the same overhead for all three) on the largest mesh of each scene.
fn trees(c: &mut Criterion) {
    for (name, scene) in scenes() {
        let Some(data) = scene
            .primitives
            .iter()
            .filter_map(|p| p.shape.refine().ok())
            .max_by_key(|d| d.tris.len())
        else {
            continue;
        };
        let items = ulpray::accel::BuildItem::triangles(&data);
        let bin = ulpray::accel::Bvh::build(&items);
        let w4 = ulpray::accel::WideBvh::build(&items);
        let w8 = ulpray::accel::WideBvh8::build(&items);
        let gather = |order: &[u32]| -> Vec<[Vec3; 3]> {
            order.iter().map(|&k| data.vertices(k as usize)).collect()
        };
        let (vb, v4, v8) = (
            gather(bin.leaf_order()),
            gather(w4.leaf_order()),
            gather(w8.leaf_order()),
        );
        for (kind, rays) in [
            ("camera", camera_rays(&scene)),
            ("random", random_rays(&scene)),
        ] {
            // the three trees find the same nearest t on every ray
            for r in &rays {
                let t = nearest!(bin, vb, r);
                assert_eq!(t, nearest!(w4, v4, r), "{name} {kind} {r:?}");
                assert_eq!(t, nearest!(w8, v8, r), "{name} {kind} {r:?}");
            }
            let mut g = c.benchmark_group(format!("trees/{name}/{kind}"));
            g.throughput(Throughput::Elements(rays.len() as u64));
            g.bench_function("binary", |b| {
                b.iter(|| {
                    rays.iter()
                        .filter(|r| nearest!(bin, vb, black_box(*r)).is_some())
                        .count()
                })
            });
            g.bench_function("wide4", |b| {
                b.iter(|| {
                    rays.iter()
                        .filter(|r| nearest!(w4, v4, black_box(*r)).is_some())
                        .count()
                })
            });
            g.bench_function("wide8", |b| {
                b.iter(|| {
                    rays.iter()
                        .filter(|r| nearest!(w8, v8, black_box(*r)).is_some())
                        .count()
                })
            });
            g.finish();
        }
        eprintln!(
            "{name}: {} triangles; binary {} nodes, wide4 {} nodes (depth {}), wide8 {} nodes (depth {})",
            data.tris.len(),
            bin.node_count(),
            w4.node_count(),
            w4.depth(),
            w8.node_count(),
            w8.depth()
        );
    }
}

/// A cloud of `n` surfels sampled from the unit sphere, radius 0.8 of their
/// spacing, as the only shape of a scene.
fn surfel_scene(n: usize) -> Scene {
    let s = ulpray::shapes::surfels::sphere_surfels(n, 0.8).unwrap();
    Scene::of_shape(Arc::new(s))
}

/// Surfels against Embree's oriented disc points, same run: a million
/// points, rays from outside into the sphere and from its centre.
fn surfels(c: &mut Criterion) {
    let device = Device::new().unwrap();
    let scene = surfel_scene(1_000_000);
    let e = EmbreeScene::new(&scene, &device, SceneConfig::default()).unwrap();
    let mut rng = Rng::new(3);
    let outside: Vec<Ray> = (0..N)
        .map(|_| {
            let o = rng.direction().as_vec3() * rng.range(3.0, 6.0) as f32;
            Ray::new(o, rng.direction().as_vec3() * 0.9 - o)
        })
        .collect();
    let inside: Vec<Ray> = (0..N)
        .map(|_| Ray::new(Vec3::ZERO, rng.direction().as_vec3()))
        .collect();
    let _ = scene.intersect(&outside[0], Method::QForm);
    for (kind, rays) in [("outside", outside), ("inside", inside)] {
        let mut g = c.benchmark_group(format!("surfels1m/{kind}"));
        g.throughput(Throughput::Elements(rays.len() as u64));
        g.bench_function("ours", |b| {
            b.iter(|| workload::full_hits(&scene, &rays, Method::QForm))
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

criterion_group! {
    name = benches;
    config = Criterion::default()
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
        .sample_size(20);
    targets = machine, throughput, build, trees, surfels
}
criterion_main!(benches);
