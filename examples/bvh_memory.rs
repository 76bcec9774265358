//! Bytes per triangle of the acceleration structures, ours and Embree's,
//! as the growth of the process's resident set over each build (Embree
//! reports nothing of its own).
//!
//! ```text
//! cargo run --release --example bvh_memory
//! ```
//!
//! For each mesh (a jittered sphere of 523,264 triangles and one of
//! 1,047,552, as in the `embree` benchmark), in a fresh process each so
//! that freed memory of one build cannot be reused by the next: the
//! scene is made (its mesh data, shared by both), then one ray refines the
//! mesh and builds our BVH (the wide nodes, the leaf order, the vertices
//! gathered in it), then Embree's scene is committed (its copies of the
//! vertex and index buffers, and its BVH). The resident set is read from
//! `/proc/self/statm` before and after each, after glibc's `malloc_trim`
//! has returned freed memory (a build's temporaries) to the system. Our
//! structure is also counted from its sizes: 256 bytes an 8-wide node, 4 an
//! item, and the 160-byte packs of up to four triangles (their vertices and
//! numbers) gathered in leaf order, with the triangles a pack holds on
//! average. The children run with `MALLOC_ARENA_MAX=1`, so
//! that what the build threads freed is not kept in arenas of their own.

use glam::Vec3;
use ulpray::embree::{Device, EmbreeScene, SceneConfig};
use ulpray::geometry::Ray;
use ulpray::scene::Scene;
use ulpray::Method;

extern "C" {
    /// glibc: give freed heap memory (of every arena) back to the system.
    fn malloc_trim(pad: usize) -> i32;
}

/// The resident set in bytes, after the allocator has returned what is
/// free (so that a build's temporaries, freed, are not counted).
fn rss() -> u64 {
    // SAFETY: malloc_trim only releases free memory; it takes no pointer.
    unsafe {
        malloc_trim(0);
    }
    let statm = std::fs::read_to_string("/proc/self/statm").unwrap_or_default();
    let pages: u64 = statm
        .split_whitespace()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(0);
    pages * 4096
}

/// The benchmark's sphere ([`ulpray::verify::workload::big_mesh`]), its
/// vertex and triangle counts.
fn scene(rings: u32, segments: u32) -> (Scene, usize, usize) {
    let s = ulpray::verify::workload::big_mesh(rings, segments).unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(1)
    });
    let (nv, nt) = match s.primitives[0].shape.refine() {
        Ok(d) => (d.p.len(), d.tris.len()),
        Err(_) => (0, 0),
    };
    (s, nv, nt)
}

fn main() {
    let arg = std::env::args().nth(1);
    let Some(which) = arg else {
        // one child process a mesh
        let me = std::env::current_exe().unwrap_or_default();
        println!("{}", ulpray::verify::workload::machine_line());
        println!("| mesh | triangles | ours, resident | ours, counted | triangles a pack | Embree, resident | of which Embree's buffer copies |");
        println!("| --- | ---: | ---: | ---: | ---: | ---: | ---: |");
        for m in ["523k", "1m"] {
            // one malloc arena: freed memory of the build threads' own
            // arenas is otherwise kept resident (measured: 114.5 bytes a
            // triangle resident against 64.4 counted on the smaller sphere)
            let child = std::process::Command::new(&me)
                .arg(m)
                .env("MALLOC_ARENA_MAX", "1")
                .status();
            match child {
                Ok(s) if s.success() => {}
                _ => std::process::exit(1),
            }
        }
        return;
    };
    let (rings, segments) = if which == "1m" {
        (1024, 512)
    } else {
        (512, 512)
    };
    let device = Device::new().unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(1)
    });
    let (s, nv, nt) = scene(rings, segments);
    let before = rss();
    let ray = Ray::new(Vec3::new(0.0, -3.0, 0.0), Vec3::Y);
    let hit = s.intersect(&ray, Method::Watertight).is_some();
    let ours = rss() - before;
    let before = rss();
    let e = EmbreeScene::new(&s, &device, SceneConfig::default()).unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(1)
    });
    let embree = rss() - before;
    let hit_e = matches!(e.raw().intersect1(&ray), Ok(Some(_)));
    if !(hit && hit_e) {
        eprintln!("the probe ray missed the sphere");
        std::process::exit(1)
    }
    let copies = nv * 12 + nt * 12;
    let (counted, packs) = {
        let data = s.primitives[0].shape.refine().ok();
        data.map_or((0, 0), |d| {
            let m = ulpray::scene::MeshAccel::new(d);
            (m.memory_bytes(), m.pack_count())
        })
    };
    let per = |b: u64| b as f64 / nt as f64;
    println!(
        "| sphere{which} | {nt} | {:.1} | {:.1} | {:.2} | {:.1} | {:.1} |",
        per(ours),
        counted as f64 / nt as f64,
        nt as f64 / packs.max(1) as f64,
        per(embree),
        copies as f64 / nt as f64
    );
}
