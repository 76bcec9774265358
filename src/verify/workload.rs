//! The benchmark workloads: the scenes and rays that `benches/embree.rs`
//! times with criterion and `examples/bvh_ratio.rs` times against Embree in
//! alternating rounds, so that both measure the same thing.

use std::path::Path;
use std::sync::Arc;

use glam::Vec3;

use crate::accel::spatial::Splits;
use crate::geometry::{Ray, Transform};
use crate::method::Method;
use crate::render::Camera;
use crate::scene::{parse_file, CameraDesc, FilmDesc, Scene, SceneError};
use crate::shape::{Material, Primitive, ShapeId};
use crate::shapes::TriangleMesh;
use crate::verify::catalog::Rng;
use crate::verify::meshes::uv_sphere;

/// Rays a workload traces.
pub const RAYS: usize = 4096;

/// The killeroo scene (`tests/data/derived/killeroo-simple-mesh.pbrt`
/// under the checkout `root`).
///
/// # Errors
/// The scene file's error, if it cannot be read.
pub fn killeroo(root: &Path) -> Result<Scene, SceneError> {
    parse_file(&root.join("tests/data/derived/killeroo-simple-mesh.pbrt"))
}

/// A unit sphere of `2·segments·(rings − 1)` triangles, each vertex moved
/// radially by up to 1% (seeded), seen by a camera three radii away.
///
/// # Errors
/// The mesh's error (`rings < 2` or `segments < 3` make no mesh), as text.
pub fn big_mesh(rings: u32, segments: u32) -> Result<Scene, String> {
    big_mesh_with(rings, segments, Splits::Object)
}

/// [`big_mesh`], its tree built with `splits`.
///
/// # Errors
/// As [`big_mesh`].
pub fn big_mesh_with(rings: u32, segments: u32, splits: Splits) -> Result<Scene, String> {
    placed(uv_sphere(rings, segments, 1.0, Vec3::ZERO, 0.01, 9), splits)
}

/// The sphere of [`big_mesh`]`(rings, segments)` run through by `needles`
/// long thin triangles (seeded): each 2.6 long and 0.003 wide, through a
/// random point within half the radius of the centre, in a random
/// direction, so that each box is far larger than its triangle and
/// overlaps much of the sphere's (what spatial splits are for); seen as
/// [`big_mesh`] is, its tree built with `splits`.
///
/// # Errors
/// As [`big_mesh`].
pub fn needles_mesh(
    rings: u32,
    segments: u32,
    needles: usize,
    splits: Splits,
) -> Result<Scene, String> {
    let mut m = uv_sphere(rings, segments, 1.0, Vec3::ZERO, 0.01, 9);
    let mut rng = Rng::new(12);
    for _ in 0..needles {
        let c = rng.direction() * (0.5 * rng.unit());
        let u = rng.direction();
        let w = u.cross(rng.direction()).normalize_or_zero();
        let first = m.p.len() as i64;
        m.p.extend([c - u * 1.3, c + u * 1.3, c + w * 0.003].map(|v| v.as_vec3()));
        m.indices.extend([first, first + 1, first + 2]);
    }
    placed(m, splits)
}

/// One mesh in a scene, its tree built with `splits`, seen by a camera
/// three units away.
fn placed(mesh: crate::shapes::MeshInput, splits: Splits) -> Result<Scene, String> {
    let m = TriangleMesh::new(mesh, Transform::IDENTITY, false, ShapeId(1))
        .map_err(|e| e.to_string())?;
    let prim = Primitive {
        shape: Arc::new(m),
        material: Material::default(),
        emission: None,
    };
    let look = crate::geometry::build::look_at(
        glam::DVec3::new(0.0, -3.0, 0.5),
        glam::DVec3::ZERO,
        glam::DVec3::Z,
    )
    .ok_or("a degenerate look-at")?;
    let world_to_camera = Transform::from_f64(look).map_err(|e| e.to_string())?;
    let cam = CameraDesc {
        world_to_camera,
        fov: 45.0,
        ..CameraDesc::default()
    };
    Ok(Scene::from_parts_with(
        vec![prim],
        vec![],
        cam,
        FilmDesc {
            xres: 64,
            yres: 64,
            filename: None,
        },
        splits,
    ))
}

/// [`RAYS`] camera rays on a square grid over the film.
#[must_use]
pub fn camera_rays(s: &Scene) -> Vec<Ray> {
    camera_grid(s, (RAYS as f32).sqrt() as u32)
}

/// `side²` camera rays through the centres of a `side × side` grid over
/// the film (the default camera where the scene has none).
#[must_use]
pub fn camera_grid(s: &Scene, side: u32) -> Vec<Ray> {
    let cam = Camera::new(&s.camera.unwrap_or_default(), &s.film);
    let (sx, sy) = (
        s.film.xres as f32 / side as f32,
        s.film.yres as f32 / side as f32,
    );
    (0..side * side)
        .map(|i| {
            cam.ray(
                ((i % side) as f32 + 0.5) * sx,
                ((i / side) as f32 + 0.5) * sy,
            )
        })
        .collect()
}

/// [`RAYS`] random rays (seeded): from a sphere of 1.5 times the scene's
/// bounding sphere towards points inside half of it.
#[must_use]
pub fn random_rays(s: &Scene) -> Vec<Ray> {
    let b = s.primitives.iter().fold(crate::Bounds3::EMPTY, |b, p| {
        b.union(&p.shape.world_bound())
    });
    let (c, r) = (
        b.centroid().as_dvec3(),
        f64::from(b.diagonal().length() * 0.5),
    );
    let mut rng = Rng::new(4);
    (0..RAYS)
        .map(|_| {
            let o = c + rng.direction() * (r * 1.5);
            let t = c + rng.direction() * (r * 0.5 * rng.unit());
            Ray::new(o.as_vec3(), (t - o).as_vec3())
        })
        .collect()
}

/// The three scenes of the benchmark: the killeroo, the 523,264-triangle
/// sphere and a 1,047,552-triangle one.
///
/// # Errors
/// The killeroo's scene error, as text.
pub fn scenes(root: &Path) -> Result<[(&'static str, Scene); 3], String> {
    Ok([
        ("killeroo", killeroo(root).map_err(|e| e.to_string())?),
        ("sphere523k", big_mesh(512, 512)?),
        ("sphere1m", big_mesh(1024, 512)?),
    ])
}

/// How many of `rays` hit anything in `scene` by `method`, the full query
/// (differential geometry built): what the benchmarks time. Each ray goes
/// through [`std::hint::black_box`], so the work is not optimized away.
#[must_use]
pub fn full_hits(scene: &Scene, rays: &[Ray], method: Method) -> usize {
    rays.iter()
        .filter(|r| scene.intersect(std::hint::black_box(r), method).is_some())
        .count()
}

/// [`full_hits`] with the basic query ([`Scene::intersect_basic`]: no
/// differential geometry, what `rtcIntersect1` answers).
#[must_use]
pub fn basic_hits(scene: &Scene, rays: &[Ray], method: Method) -> usize {
    rays.iter()
        .filter(|r| {
            scene
                .intersect_basic(std::hint::black_box(r), method)
                .is_some()
        })
        .count()
}

/// [`full_hits`] with the shadow query ([`Scene::intersect_p`], no shape
/// skipped).
#[must_use]
pub fn shadow_hits(scene: &Scene, rays: &[Ray], method: Method) -> usize {
    rays.iter()
        .filter(|r| scene.intersect_p(std::hint::black_box(r), method, ShapeId::NONE))
        .count()
}

/// The median of `v` (sorted in place; 0 for none).
#[must_use]
pub fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(0.0)
}

/// Seconds `f` takes.
pub fn seconds(f: impl FnOnce() -> usize) -> f64 {
    let start = std::time::Instant::now();
    std::hint::black_box(f());
    start.elapsed().as_secs_f64()
}

/// `n` alternating rounds of two contenders: each round runs each twice,
/// timing the second run (which finds its own data in the caches, as
/// criterion's repeated iterations do), and which goes first alternates.
/// Returns the median round time of `a` and of `b` (s) and the median of
/// the rounds' ratios `b / a`: what a slow spell of a shared machine moves
/// least, as both sides of a round see the same spell.
pub fn alternating_rounds(
    n: usize,
    a: &dyn Fn() -> usize,
    b: &dyn Fn() -> usize,
) -> (f64, f64, f64) {
    let (mut ta, mut tb, mut ratio) = (Vec::new(), Vec::new(), Vec::new());
    let warm = |f: &dyn Fn() -> usize| {
        std::hint::black_box(f());
        seconds(f)
    };
    for round in 0..n {
        let (x, y) = if round % 2 == 0 {
            let x = warm(a);
            (x, warm(b))
        } else {
            let y = warm(b);
            (warm(a), y)
        };
        ta.push(x);
        tb.push(y);
        ratio.push(y / x);
    }
    (median(&mut ta), median(&mut tb), median(&mut ratio))
}

/// The processor this runs on, as Linux's /proc/cpuinfo names it (its model
/// name, family, model and stepping, and whether it has AVX2 and AVX-512),
/// and its threads; "unknown" where there is no /proc/cpuinfo.
#[must_use]
pub fn processor() -> String {
    let threads = std::thread::available_parallelism().map_or(0, usize::from);
    let Ok(info) = std::fs::read_to_string("/proc/cpuinfo") else {
        return format!("unknown processor, {threads} threads");
    };
    let field = |k: &str| {
        info.lines()
            .find(|l| l.split(':').next().is_some_and(|n| n.trim() == k))
            .and_then(|l| l.split_once(':'))
            .map_or_else(|| "?".to_string(), |(_, v)| v.trim().to_string())
    };
    let flags = field("flags");
    let has = |f: &str| flags.split_whitespace().any(|x| x == f);
    format!(
        "{} (family {}, model {}, stepping {}), {threads} threads, {}",
        field("model name"),
        field("cpu family"),
        field("model"),
        field("stepping"),
        match (has("avx512f"), has("avx2")) {
            (true, _) => "AVX-512 and AVX2",
            (false, true) => "AVX2, no AVX-512",
            (false, false) => "no AVX2",
        }
    )
}

/// One line for a benchmark or an example to print before its figures:
/// the processor ([`processor`]), the node tests this crate dispatched to
/// (AVX, or SSE2 where the processor lacks AVX or `ULPRAY_SIMD=sse2`), and,
/// with Embree, the kernels Embree runs ([`crate::embree::kernels`]).
#[must_use]
pub fn machine_line() -> String {
    let ours = if crate::accel::avx_enabled() {
        "avx"
    } else {
        "sse2"
    };
    #[cfg(feature = "embree")]
    let embree = match crate::embree::kernels() {
        Ok(k) => format!("; {k}"),
        Err(e) => format!("; Embree: {e}"),
    };
    #[cfg(not(feature = "embree"))]
    let embree = String::new();
    format!(
        "machine: {}; ulpray: {ours} node tests{embree}",
        processor()
    )
}
