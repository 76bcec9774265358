//! The data of a triangle mesh, shared by its triangles and by every path
//! that traces it (the mesh BVH, Embree, the exact reference).

use glam::{Vec2, Vec3};

use crate::geometry::Transform;
use crate::shapes::{ShapeCommon, ShapeError, ShapeId};

/// The data of a triangle mesh, shared by its triangles. Positions, normals
/// and tangents are stored in world space (as the lecture says: transformed
/// once, when the mesh is made).
#[derive(Debug)]
pub struct MeshData {
    /// The mesh's placement (the triangles are tested in world space; the
    /// transform is kept for its orientation).
    pub common: ShapeCommon,
    /// World-space positions.
    pub p: Vec<Vec3>,
    /// The kept triangles' vertex indices.
    pub tris: Vec<[u32; 3]>,
    /// Each kept triangle's index in the file (degenerate ones are skipped,
    /// and the file's numbering is what `prim` reports).
    pub file_index: Vec<u32>,
    /// World-space shading normals, per vertex.
    pub n: Option<Vec<Vec3>>,
    /// World-space shading tangents, per vertex.
    pub s: Option<Vec<Vec3>>,
    /// Parametric coordinates, per vertex.
    pub uv: Option<Vec<Vec2>>,
    /// A face index per triangle of the file.
    pub face_indices: Option<Vec<i32>>,
    /// `alpha` is the constant 0: invisible to `intersect`.
    pub alpha_zero: bool,
    /// `shadowalpha` is the constant 0: invisible to `intersect_p`.
    pub shadow_alpha_zero: bool,
}

/// A point cloud as read (from a PLY file or a parameter list), before
/// validation: centres, normals and, if given, a radius each.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CloudInput {
    /// Object-space centres.
    pub p: Vec<Vec3>,
    /// Object-space normals, one a centre.
    pub n: Vec<Vec3>,
    /// A radius a centre, where the file gives them.
    pub radius: Option<Vec<f32>>,
}

/// What a mesh's input looked like before validation.
#[derive(Clone, Debug)]
pub struct MeshInput {
    /// Vertex indices, three per triangle.
    pub indices: Vec<i64>,
    /// Object-space positions.
    pub p: Vec<Vec3>,
    /// Object-space normals.
    pub n: Option<Vec<Vec3>>,
    /// Object-space tangents.
    pub s: Option<Vec<Vec3>>,
    /// Parametric coordinates.
    pub uv: Option<Vec<Vec2>>,
    /// Face indices.
    pub face_indices: Option<Vec<i32>>,
    /// The constant alpha (1 when not given).
    pub alpha: f32,
    /// The constant shadow alpha (1 when not given).
    pub shadow_alpha: f32,
}

impl Default for MeshInput {
    /// An empty, visible mesh: alpha and shadow alpha 1.
    fn default() -> Self {
        MeshInput {
            indices: Vec::new(),
            p: Vec::new(),
            n: None,
            s: None,
            uv: None,
            face_indices: None,
            alpha: 1.0,
            shadow_alpha: 1.0,
        }
    }
}

impl MeshData {
    /// Validates and places a mesh. Errors: an index count that is not a
    /// multiple of 3, an index out of range or negative, a per-vertex array
    /// (N, S, uv) whose length differs from P's, a non-finite value, a
    /// faceIndices count unlike the triangle count. Triangles of zero area
    /// are skipped and listed in the second value returned.
    pub fn new(
        shape: &'static str,
        input: MeshInput,
        object_to_world: Transform,
        reverse_orientation: bool,
        id: ShapeId,
    ) -> Result<(MeshData, Vec<u32>), ShapeError> {
        let bad = |reason: String| ShapeError::Degenerate { shape, reason };
        let nv = input.p.len();
        if input.indices.is_empty() || !input.indices.len().is_multiple_of(3) {
            return Err(bad(format!(
                "\"indices\" has {} values, not a non-zero multiple of 3",
                input.indices.len()
            )));
        }
        if let Some(i) = input.indices.iter().find(|&&i| i < 0 || i as usize >= nv) {
            return Err(bad(format!("index {i} is out of range for {nv} vertices")));
        }
        for (name, len) in [
            ("N", input.n.as_ref().map(Vec::len)),
            ("S", input.s.as_ref().map(Vec::len)),
            ("uv", input.uv.as_ref().map(Vec::len)),
        ] {
            if let Some(len) = len {
                if len != nv {
                    return Err(bad(format!(
                        "\"{name}\" has {len} entries for {nv} vertices"
                    )));
                }
            }
        }
        let ntri = input.indices.len() / 3;
        if let Some(f) = &input.face_indices {
            if f.len() != ntri {
                return Err(bad(format!(
                    "\"faceIndices\" has {} entries for {ntri} triangles",
                    f.len()
                )));
            }
        }
        if !input.p.iter().all(|p| p.is_finite()) {
            return Err(bad("a position is not finite".into()));
        }
        let p: Vec<Vec3> = input.p.iter().map(|&x| object_to_world.point(x)).collect();
        if !p.iter().all(|p| p.is_finite()) {
            return Err(bad("a transformed position is not finite".into()));
        }
        let mut tris = Vec::with_capacity(ntri);
        let mut file_index = Vec::with_capacity(ntri);
        let mut degenerate = Vec::new();
        for (k, t) in input.indices.chunks_exact(3).enumerate() {
            let v = [t[0] as u32, t[1] as u32, t[2] as u32];
            let (a, b, c) = (p[v[0] as usize], p[v[1] as usize], p[v[2] as usize]);
            // exactly: an f32 cross product underflows for triangles of 1e-12
            if crate::numeric::expansion::collinear(a, b, c) {
                degenerate.push(k as u32);
                continue;
            }
            tris.push(v);
            file_index.push(k as u32);
        }
        let n = input.n.map(|n| {
            n.iter()
                .map(|&x| crate::interaction::unit(object_to_world.normal(x)))
                .collect()
        });
        let s = input
            .s
            .map(|s| s.iter().map(|&x| object_to_world.vector(x)).collect());
        let data = MeshData {
            common: ShapeCommon::new(object_to_world, reverse_orientation, id),
            p,
            tris,
            file_index,
            n,
            s,
            uv: input.uv,
            face_indices: input.face_indices,
            alpha_zero: input.alpha == 0.0,
            shadow_alpha_zero: input.shadow_alpha == 0.0,
        };
        Ok((data, degenerate))
    }

    /// The mesh a shape refines into: [`MeshData::new`] for the shape placed
    /// by `common`, its errors as refinement errors of `shape` (degenerate
    /// triangles are skipped as for any mesh).
    pub fn refined(
        shape: &'static str,
        input: MeshInput,
        common: &ShapeCommon,
    ) -> Result<MeshData, ShapeError> {
        MeshData::new(
            shape,
            input,
            common.object_to_world,
            common.reverse_orientation,
            common.id,
        )
        .map(|(data, _)| data)
        .map_err(|e| ShapeError::Refinement {
            shape,
            reason: e.to_string(),
        })
    }

    /// The three world-space vertices of kept triangle `k`.
    #[must_use]
    pub fn vertices(&self, k: usize) -> [Vec3; 3] {
        let t = self.tris[k];
        [
            self.p[t[0] as usize],
            self.p[t[1] as usize],
            self.p[t[2] as usize],
        ]
    }

    /// The sum of the triangles' areas, in world space (where the vertices are).
    #[must_use]
    pub fn area(&self) -> f32 {
        (0..self.tris.len())
            .map(|k| {
                let [a, b, c] = self.vertices(k);
                0.5 * (b - a).cross(c - a).as_dvec3().length()
            })
            .sum::<f64>() as f32
    }
}

impl MeshData {
    /// The box of the world-space vertices.
    #[must_use]
    pub fn bounds(&self) -> crate::geometry::Bounds3 {
        self.p
            .iter()
            .fold(crate::geometry::Bounds3::EMPTY, |b, &p| b.union_point(p))
    }
}

// The tree's items of a mesh and of a shape are built here, by the shapes,
// so that the tree (below the shapes) knows only boxes.
impl crate::accel::BuildItem {
    /// The item of a shape: its world box and its transform's condition number.
    #[must_use]
    pub fn of(shape: &dyn crate::shapes::Shape) -> crate::accel::BuildItem {
        crate::accel::BuildItem {
            bounds: shape.world_bound(),
            condition: shape.common().object_to_world.condition(),
        }
    }

    /// The items of a mesh's triangles: their world boxes (they are tested
    /// in world space, condition 1).
    #[must_use]
    pub fn triangles(data: &MeshData) -> Vec<crate::accel::BuildItem> {
        (0..data.tris.len())
            .map(|k| {
                let [a, b, c] = data.vertices(k);
                crate::accel::BuildItem {
                    bounds: crate::geometry::Bounds3::new(a, b).union_point(c),
                    condition: 1.0,
                }
            })
            .collect()
    }
}
