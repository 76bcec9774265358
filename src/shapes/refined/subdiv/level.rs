//! One level of a subdivision: its vertices and triangles, and the vertex
//! normals its faces give. Every scheme steps from one level to the next.

use glam::Vec3;

/// One level's mesh: vertices and triangles.
#[derive(Clone, Debug, PartialEq)]
pub struct Level {
    /// Object-space vertices (in `f32`).
    pub p: Vec<Vec3>,
    /// Triangles.
    pub faces: Vec<[u32; 3]>,
}

/// Vertex normals of a mesh from its faces: the area-weighted sum of the
/// incident faces' normals (the faces' winding), normalized.
#[must_use]
pub fn face_normals(m: &Level) -> Vec<Vec3> {
    let mut n = vec![glam::DVec3::ZERO; m.p.len()];
    for t in &m.faces {
        let [a, b, c] = t.map(|i| m.p[i as usize].as_dvec3());
        let f = (b - a).cross(c - a);
        for &i in t {
            n[i as usize] += f;
        }
    }
    n.iter()
        .map(|v| v.try_normalize().map_or(Vec3::Z, |v| v.as_vec3()))
        .collect()
}
