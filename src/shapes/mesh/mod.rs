//! Triangle meshes: [`TriangleMesh`] (`Shape "trianglemesh"` and
//! `"plymesh"`) and the mesh data every refining shape produces
//! ([`mesh_data`]). Beside them, in this folder: one triangle and its
//! methods (`triangle.rs`), the `f32` kernels (`triangle_kernels.rs`), the
//! certified test (`triangle_certified.rs`), the SIMD packs
//! (`triangle_pack.rs`), PLY files (`ply.rs`) and a mesh's way to the
//! reference crate ([`reference`](mod@reference)).

pub mod mesh_data;
#[cfg(feature = "ply")]
pub(crate) mod ply;
#[cfg(feature = "reference")]
pub mod reference;
pub(crate) mod triangle;
mod triangle_certified;
mod triangle_kernels;
pub(crate) mod triangle_pack;
#[cfg(test)]
mod triangle_tests;

pub use mesh_data::{CloudInput, MeshData, MeshInput};

use std::sync::Arc;

use super::{
    MeshShape, RefinedRef, Refines, Shape, ShapeCommon, ShapeError, ShapeId, ShapeKind, ShapeSite,
};
use crate::geometry::{Bounds3, Ray, Transform};
use crate::interaction::Hit;
use crate::method::Method;
use crate::params::{ParamSet, SceneError};
use triangle::{Nearest, Triangle};

/// A triangle mesh (pbrt's `trianglemesh`, and `plymesh` once read). The
/// scene traces it through a BVH over its triangles ([`Refines::refine`] gives
/// its data, which it already is); [`Shape::intersect`] on the mesh itself
/// tests every triangle, for checking the BVH.
#[derive(Debug, Clone)]
pub struct TriangleMesh {
    data: Arc<MeshData>,
    /// Triangles skipped as degenerate (zero area), by index in the file.
    pub degenerate: Vec<u32>,
}

impl TriangleMesh {
    /// Validates and places a mesh (see [`MeshData::new`] for the errors).
    /// Triangles of zero area are skipped and listed in
    /// [`TriangleMesh::degenerate`].
    pub fn new(
        input: MeshInput,
        object_to_world: Transform,
        reverse_orientation: bool,
        id: ShapeId,
    ) -> Result<TriangleMesh, ShapeError> {
        let (data, degenerate) = MeshData::new(
            "trianglemesh",
            input,
            object_to_world,
            reverse_orientation,
            id,
        )?;
        Ok(TriangleMesh {
            data: Arc::new(data),
            degenerate,
        })
    }

    /// `Shape "trianglemesh"` from its pbrt-v3 parameters: `P`, `indices`
    /// (optional for a single triangle), `N`, `S`, `uv`, `faceIndices`,
    /// constant `alpha` and `shadowalpha`.
    pub fn from_params(set: &ParamSet, site: &mut ShapeSite) -> Result<Arc<dyn Shape>, SceneError> {
        let p = set
            .vec3s("P", &["point3"])?
            .ok_or_else(|| site.err("Shape \"trianglemesh\" needs \"point P\""))?;
        let indices = match set.ints("indices")? {
            Some(i) => i,
            None if p.len() == 3 => vec![0, 1, 2],
            None => return Err(site.err("Shape \"trianglemesh\" needs \"integer indices\"")),
        };
        let (alpha, shadow_alpha) = alphas(set, site)?;
        let input = MeshInput {
            indices,
            p,
            n: set.vec3s("N", &["normal3"])?,
            s: set.vec3s("S", &["vector3"])?,
            uv: set.uvs()?,
            face_indices: set
                .ints("faceIndices")?
                .map(|v| v.into_iter().map(|x| x as i32).collect()),
            alpha,
            shadow_alpha,
        };
        Self::placed(input, site)
    }

    /// `Shape "plymesh"`: the PLY file named by `filename`, relative to the
    /// scene file that names it; constant `alpha` and `shadowalpha`.
    pub fn from_ply_params(
        set: &ParamSet,
        site: &mut ShapeSite,
    ) -> Result<Arc<dyn Shape>, SceneError> {
        let name = set
            .string("filename")?
            .ok_or_else(|| site.err("Shape \"plymesh\" needs \"string filename\""))?;
        let floc = set.loc_of("filename").unwrap_or(site.loc);
        let path = site.dir_of(floc).join(&name);
        let (alpha, shadow_alpha) = alphas(set, site)?;
        let mut input = read_ply(&path)
            .map_err(|e| SceneError::at(floc, format!("plymesh '{}': {e}", path.display())))?;
        input.alpha = alpha;
        input.shadow_alpha = shadow_alpha;
        Self::placed(input, site)
    }

    fn placed(input: MeshInput, site: &mut ShapeSite) -> Result<Arc<dyn Shape>, SceneError> {
        let c = site.common;
        let mesh = TriangleMesh::new(input, c.object_to_world, c.reverse_orientation, c.id)
            .map_err(|e| site.error(e))?;
        if let Some(&first) = mesh.degenerate.first() {
            let what = format!(
                "{} degenerate (zero-area) triangle(s) of Shape \"{}\", the first is triangle {first}",
                mesh.degenerate.len(),
                site.name
            );
            site.ignore(what, site.loc);
        }
        Ok(Arc::new(mesh))
    }

    /// The shared data.
    #[must_use]
    pub fn data(&self) -> &Arc<MeshData> {
        &self.data
    }

    /// The mesh's triangles.
    #[must_use]
    pub fn triangles(&self) -> Vec<Triangle> {
        (0..self.data.tris.len() as u32)
            .map(|i| Triangle::new(self.data.clone(), i))
            .collect()
    }
}

/// The constant `alpha` and `shadowalpha` (1 when absent); a texture is
/// listed as ignored.
fn alphas(set: &ParamSet, site: &mut ShapeSite) -> Result<(f32, f32), SceneError> {
    let mut out = [1.0f32; 2];
    for (k, name) in ["alpha", "shadowalpha"].iter().enumerate() {
        match set.params.iter().rev().find(|p| p.name == *name) {
            Some(p) if p.ty == "texture" => {
                set.mark_used(name);
                let what = format!(
                    "\"texture {name}\" of Shape \"{}\" (only a constant alpha is used)",
                    site.name
                );
                site.ignore(what, site.loc);
            }
            Some(_) => out[k] = set.float(name, 1.0)?,
            None => {}
        }
    }
    Ok((out[0], out[1]))
}

#[cfg(feature = "ply")]
fn read_ply(path: &std::path::Path) -> Result<MeshInput, String> {
    ply::read(path)
}

#[cfg(not(feature = "ply"))]
fn read_ply(_path: &std::path::Path) -> Result<MeshInput, String> {
    Err("this build has no PLY reader (the `ply` feature is off)".into())
}

/// The nearest hit on `data` among every triangle, by `method`: what a BVH
/// over the triangles must also answer.
#[must_use]
pub fn intersect_all(data: &Arc<MeshData>, ray: &Ray, method: Method) -> Option<Hit> {
    if data.alpha_zero {
        return None;
    }
    triangle::unit_scaled_search(ray, method, |ray| {
        let mut best = Nearest::new(ray, method);
        let tester = triangle::RayTest::new(ray, method);
        for k in 0..data.tris.len() {
            let v @ [a, b, c] = data.vertices(k);
            if let Some(h) = tester.test(ray, a, b, c) {
                best.offer(data, k as u32, v, h);
            }
        }
        best.hit(data)
    })
}

/// Whether the ray hits any triangle of `data` by `method` (never, when the
/// mesh's shadow alpha is 0): the shadow-ray test, with no differential
/// geometry built.
#[must_use]
pub fn any_hit(data: &MeshData, ray: &Ray, method: Method) -> bool {
    let (ray, _) = ray.unit_scaled_if(method.scales_the_ray());
    let tester = triangle::RayTest::new(&ray, method);
    !data.shadow_alpha_zero
        && (0..data.tris.len()).any(|k| {
            let [a, b, c] = data.vertices(k);
            tester.test(&ray, a, b, c).is_some()
        })
}

impl Refines for TriangleMesh {
    /// The mesh itself.
    fn refine(&self) -> Result<Arc<MeshData>, ShapeError> {
        Ok(self.data.clone())
    }

    fn refined_yet(&self) -> Option<Result<Arc<MeshData>, ShapeError>> {
        Some(Ok(self.data.clone()))
    }
}

impl MeshShape for TriangleMesh {
    fn common(&self) -> &ShapeCommon {
        &self.data.common
    }

    fn kind(&self) -> ShapeKind<'_> {
        ShapeKind::Refined(RefinedRef::TriangleMesh(self))
    }

    /// The box of the world-space vertices, taken back to object space.
    fn object_bound(&self) -> Bounds3 {
        self.data
            .common
            .world_to_object()
            .bounds(&MeshShape::world_bound(self))
    }

    fn world_bound(&self) -> Bounds3 {
        self.data.bounds()
    }
}
