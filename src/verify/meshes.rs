//! Test meshes: a tessellated sphere, optionally jittered and moved, and
//! the bad triangles of the catalog.

use glam::Vec3;

use super::catalog::Rng;
use crate::shapes::MeshInput;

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
