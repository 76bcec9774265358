//! Point clouds sampled from a sphere: where surfels leave holes, how far
//! the point-sampled surface is from the sphere, and what a cloud costs in
//! memory.
//!
//! `cargo run --release --example surfels [-- --ply FILE N RADIUS]`: the
//! tables; with `--ply`, instead, writes a binary PLY cloud of N points on
//! the unit sphere with a radius of RADIUS times their spacing each.

use std::time::Instant;

use glam::Vec3;
use ulpray::geometry::Ray;
use ulpray::shapes::surfels::{hit_disc, sphere_cloud, sphere_spacing, sphere_surfels, Surfels};
use ulpray::shapes::Shape;
use ulpray::verify::catalog::Rng;
use ulpray::Method;

fn cloud(n: usize, k: f32) -> Surfels {
    sphere_surfels(n, k).expect("a valid cloud")
}

fn write_ply(path: &str, n: usize, k: f32) -> std::io::Result<()> {
    let (p, nrm) = sphere_cloud(n);
    let r = k * sphere_spacing(n);
    let mut out = format!(
        "ply\nformat binary_little_endian 1.0\ncomment {n} points on the unit sphere (Fibonacci lattice), radius {k} x their spacing\nelement vertex {n}\nproperty float x\nproperty float y\nproperty float z\nproperty float nx\nproperty float ny\nproperty float nz\nproperty float radius\nend_header\n"
    )
    .into_bytes();
    for (a, b) in p.iter().zip(&nrm) {
        for x in [a.x, a.y, a.z, b.x, b.y, b.z, r] {
            out.extend_from_slice(&x.to_le_bytes());
        }
    }
    std::fs::write(path, out)
}

fn main() {
    println!("{}", ulpray::verify::workload::machine_line());
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.first().map(String::as_str) == Some("--ply") {
        let (Some(path), Some(n), Some(k)) = (
            args.get(1),
            args.get(2).and_then(|x| x.parse().ok()),
            args.get(3).and_then(|x| x.parse().ok()),
        ) else {
            eprintln!("usage: --ply FILE N RADIUS");
            std::process::exit(2);
        };
        if let Err(e) = write_ply(path, n, k) {
            eprintln!("cannot write {path}: {e}");
            std::process::exit(1);
        }
        return;
    }
    // rays from the centre in uniformly random directions
    const RAYS: usize = 100_000;
    let mut rng = Rng::new(1);
    let dirs: Vec<Vec3> = (0..RAYS).map(|_| rng.direction().as_vec3()).collect();
    println!("Rays from the centre of the unit sphere ({RAYS} directions); the radius in units of the mean spacing √(4π/N).");
    println!("| points N | radius / spacing | escape | discs crossed, mean | max | t − 1 of the nearest hit, mean | max |");
    println!("| ---: | ---: | ---: | ---: | ---: | ---: | ---: |");
    for n in [1_000, 10_000, 100_000] {
        for k in [0.4f32, 0.5, 0.6, 0.7, 0.8, 1.0] {
            let s = cloud(n, k);
            let d = s.data();
            let (mut escape, mut crossed, mut most) = (0usize, 0usize, 0usize);
            let (mut dt, mut dt_max) = (0.0f64, 0.0f64);
            for &dir in &dirs {
                let ray = Ray::new(Vec3::ZERO, dir);
                let mut count = 0;
                s.bvh().traverse(&ray, |i, tmax| {
                    count += usize::from(hit_disc(&ray, d.p[i], d.n[i], d.radius(i)).is_some());
                    Some(tmax)
                });
                crossed += count;
                most = most.max(count);
                match s.intersect(&ray, Method::QForm) {
                    Some(h) => {
                        let e = f64::from(h.t) - 1.0;
                        dt += e;
                        dt_max = dt_max.max(e);
                    }
                    None => escape += 1,
                }
            }
            let hits = (RAYS - escape).max(1) as f64;
            println!(
                "| {n} | {k} | {:.4} | {:.2} | {most} | {:.2e} | {:.2e} |",
                escape as f64 / RAYS as f64,
                crossed as f64 / RAYS as f64,
                dt / hits,
                dt_max
            );
        }
    }
    println!();
    // rays from outside at the cloud; at each hit a shadow ray to a distant
    // light leaves the disc by its point error bound (the renderer's
    // spawn); where the exact sphere is lit there (its normal p/|p| facing
    // the light) and so is the disc, a hit is a false shadow: an
    // overlapping neighbour disc standing above this one
    let light = Vec3::new(0.3, -0.5, 0.8).normalize();
    println!("Self-shadowing: {RAYS} rays from outside (origins 3 to 6 from the centre, aimed within the sphere); at each hit, a shadow ray to a distant light spawned off the disc; false shadows among hits that the exact sphere and the disc both face the light from.");
    println!("| points N | radius / spacing | lit hits | falsely shadowed | share |");
    println!("| ---: | ---: | ---: | ---: | ---: |");
    for n in [1_000, 10_000, 100_000] {
        for k in [0.6f32, 0.7, 0.8, 1.0] {
            let s = cloud(n, k);
            let mut rng = Rng::new(2);
            let (mut lit, mut dark) = (0usize, 0usize);
            for _ in 0..RAYS {
                let o = rng.direction().as_vec3() * rng.range(3.0, 6.0) as f32;
                let target = rng.direction().as_vec3() * 0.9;
                let ray = Ray::new(o, target - o);
                let Some(h) = s.intersect(&ray, Method::QForm) else {
                    continue;
                };
                let exact_n = h.dg.p.normalize();
                if exact_n.dot(light) <= 0.0 || h.dg.n.dot(light) <= 0.0 {
                    continue;
                }
                lit += 1;
                let e = h.p_error.unwrap_or(Vec3::ZERO);
                let origin = ulpray::geometry::offset_ray_origin(h.dg.p, e, h.dg.n, light);
                dark += usize::from(s.intersect_p(&Ray::new(origin, light), Method::QForm));
            }
            println!(
                "| {n} | {k} | {lit} | {dark} | {:.4} |",
                dark as f64 / lit.max(1) as f64
            );
        }
    }
    println!();
    println!("Memory: the cloud's arrays and its BVH, counted, per point (one radius for all).");
    println!(
        "| points | build (s) | arrays (bytes/point) | BVH (bytes/point) | total (bytes/point) |"
    );
    println!("| ---: | ---: | ---: | ---: | ---: |");
    for n in [1_000_000, 10_000_000] {
        let t = Instant::now();
        let s = cloud(n, 0.7);
        let bvh = s.bvh().memory_bytes();
        let secs = t.elapsed().as_secs_f64();
        let arrays = s.data().memory_bytes();
        println!(
            "| {n} | {secs:.1} | {:.1} | {:.1} | {:.1} |",
            arrays as f64 / n as f64,
            bvh as f64 / n as f64,
            (arrays + bvh) as f64 / n as f64
        );
    }
}
