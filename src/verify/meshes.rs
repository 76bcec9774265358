//! Test meshes: a tessellated sphere, optionally jittered and moved, and
//! the bad triangles of the catalog.

use std::sync::Arc;

use glam::Vec3;

use super::catalog::Rng;
use crate::accel::spatial::Splits;
use crate::geometry::{Ray, Transform};
use crate::method::Method;
use crate::scene::{CameraDesc, FilmDesc, Scene};
use crate::shape::{Material, Primitive, ShapeId};
use crate::shapes::{MeshInput, TriangleMesh};

/// A closed UV-sphere mesh of `rings × segments` quads (two triangles each,
/// the poles fans), radius `r` about `centre`, each vertex moved radially by
/// up to `jitter·r` (seeded). Every edge is shared by exactly two triangles,
/// with identical vertex coordinates: a ray from inside must hit it.
#[must_use]
pub fn uv_sphere(
    rings: u32,
    segments: u32,
    r: f32,
    centre: Vec3,
    jitter: f32,
    seed: u64,
) -> MeshInput {
    let mut rng = Rng::new(seed);
    let mut p = vec![
        centre
            + Vec3::new(
                0.0,
                0.0,
                r * (1.0 + jitter * (rng.unit() as f32 * 2.0 - 1.0)),
            ),
    ];
    for i in 1..rings {
        let theta = std::f64::consts::PI * i as f64 / rings as f64;
        for j in 0..segments {
            let phi = 2.0 * std::f64::consts::PI * j as f64 / segments as f64;
            let k = 1.0 + jitter as f64 * (rng.unit() * 2.0 - 1.0);
            let v = glam::DVec3::new(
                theta.sin() * phi.cos(),
                theta.sin() * phi.sin(),
                theta.cos(),
            ) * (r as f64 * k);
            p.push(centre + v.as_vec3());
        }
    }
    p.push(
        centre
            + Vec3::new(
                0.0,
                0.0,
                -r * (1.0 + jitter * (rng.unit() as f32 * 2.0 - 1.0)),
            ),
    );
    let south = (p.len() - 1) as i64;
    let at = |i: u32, j: u32| (1 + (i - 1) * segments + j % segments) as i64;
    let mut indices = Vec::new();
    for j in 0..segments {
        indices.extend_from_slice(&[0, at(1, j), at(1, j + 1)]);
        indices.extend_from_slice(&[south, at(rings - 1, j + 1), at(rings - 1, j)]);
    }
    for i in 1..rings - 1 {
        for j in 0..segments {
            let (a, b, c, d) = (at(i, j), at(i, j + 1), at(i + 1, j), at(i + 1, j + 1));
            indices.extend_from_slice(&[a, c, b, b, c, d]);
        }
    }
    MeshInput {
        indices,
        p,
        alpha: 1.0,
        shadow_alpha: 1.0,
        ..MeshInput::default()
    }
}

/// A scene holding one [`uv_sphere`] (seed 5).
#[must_use]
pub fn sphere_scene(rings: u32, segments: u32, r: f32, centre: Vec3, jitter: f32) -> Scene {
    sphere_scene_with(rings, segments, r, centre, jitter, Splits::Object)
}

/// [`sphere_scene`], its mesh's tree built with `splits`.
#[must_use]
pub fn sphere_scene_with(
    rings: u32,
    segments: u32,
    r: f32,
    centre: Vec3,
    jitter: f32,
    splits: Splits,
) -> Scene {
    let mesh = uv_sphere(rings, segments, r, centre, jitter, 5);
    let prims = match TriangleMesh::new(mesh, Transform::IDENTITY, false, ShapeId(1)) {
        Ok(m) => vec![Primitive {
            shape: Arc::new(m),
            material: Material::default(),
            emission: None,
        }],
        Err(_) => vec![],
    };
    Scene::from_parts_with(
        prims,
        vec![],
        CameraDesc::default(),
        FilmDesc::default(),
        splits,
    )
}

/// Rays from random points within `spread·r` of the centre, aimed at the
/// scene's first mesh's edges (a random point of a random triangle's edge)
/// and vertices, where cracks are: every one must hit a closed mesh (seed 77).
#[must_use]
pub fn rays_at_edges(scene: &Scene, n: usize, centre: Vec3, r: f32, spread: f32) -> Vec<Ray> {
    let Some(Ok(data)) = scene.primitives.first().map(|p| p.shape.refine()) else {
        return Vec::new();
    };
    let mut rng = Rng::new(77);
    (0..n)
        .map(|i| {
            let o = centre.as_dvec3() + rng.direction() * (rng.unit() * (r * spread) as f64);
            let tri = data.tris[(rng.unit() * data.tris.len() as f64) as usize % data.tris.len()];
            let k = i % 3;
            let (a, b) = (
                data.p[tri[k] as usize].as_dvec3(),
                data.p[tri[(k + 1) % 3] as usize].as_dvec3(),
            );
            let target = if i % 4 == 0 {
                a
            } else {
                a + (b - a) * rng.unit()
            };
            Ray::new(o.as_vec3(), (target - o).as_vec3())
        })
        .collect()
}

/// The watertightness experiment: how many of `rays` each triangle method
/// (and Embree, with and without its robust flag, when built in) lets through
/// the closed mesh of `scene`.
#[must_use]
pub fn misses(scene: &Scene, rays: &[Ray]) -> Vec<(&'static str, usize)> {
    let mut out = Vec::new();
    for m in Method::TRIANGLE {
        out.push((
            m.name(),
            rays.iter()
                .filter(|r| scene.intersect(r, m).is_none())
                .count(),
        ));
    }
    #[cfg(feature = "embree")]
    {
        use crate::embree::{Device, EmbreeScene, SceneConfig};
        if let Ok(device) = Device::new() {
            for (name, robust) in [("embree", false), ("embree-robust", true)] {
                let config = SceneConfig {
                    robust,
                    ..SceneConfig::default()
                };
                if let Ok(e) = EmbreeScene::new(scene, &device, config) {
                    out.push((
                        name,
                        // a ray Embree refuses counts as missed
                        rays.iter()
                            .filter(|r| !matches!(e.intersect(r), Ok(Some(_))))
                            .count(),
                    ));
                }
            }
        }
    }
    out
}

/// The two closed meshes of the watertightness tests and docs: a jittered
/// sphere at the origin and a fine sphere far from it, with their rays.
#[must_use]
pub fn watertight_cases(rays: usize) -> Vec<(&'static str, Scene, Vec<Ray>)> {
    let near = sphere_scene(48, 96, 1.0, Vec3::ZERO, 0.02);
    let near_rays = rays_at_edges(&near, rays, Vec3::ZERO, 1.0, 0.5);
    let c = Vec3::new(5.0e3, -3.0e3, 4.0e3);
    let far = sphere_scene(256, 512, 1.0, c, 0.0);
    let far_rays = rays_at_edges(&far, rays, c, 1.0, 0.5);
    vec![
        (
            "a jittered sphere (48 × 96 quads, radius 1 at the origin, vertices moved by ±2%)",
            near,
            near_rays,
        ),
        (
            "a fine sphere (256 × 512 quads, radius 1, centre 7.1·10³ from the origin)",
            far,
            far_rays,
        ),
    ]
}
