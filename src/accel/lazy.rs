//! Lazy refinement: a shape that cannot intersect itself (a mesh) is refined,
//! and its pieces put in a BVH, the first time a ray reaches its box. Shapes
//! no ray reaches are never refined.

use std::sync::{Arc, OnceLock};

use glam::Vec3;

use super::{BuildItem, Bvh};
use crate::geometry::{Bounds3, Ray};
use crate::interaction::Hit;
use crate::method::Method;
use crate::shape::{Shape, ShapeCommon};
use crate::shapes::triangle::test;
use crate::shapes::{MeshData, Triangle, TriangleMesh};

/// A refinable shape and, once a ray has reached it, its pieces in a BVH.
#[derive(Debug)]
pub struct LazyAggregate {
    shape: Arc<dyn Shape>,
    refined: OnceLock<(Vec<Arc<dyn Shape>>, Bvh)>,
    mesh: OnceLock<MeshAccel>,
}

/// A mesh's triangles in a BVH, their vertices gathered in the BVH's leaf
/// order, so that a leaf's triangles are tested from contiguous memory
/// without going through the indices or a shape object.
#[derive(Debug)]
struct MeshAccel {
    bvh: Bvh,
    verts: Vec<[Vec3; 3]>,
    tri: Vec<u32>,
}

impl MeshAccel {
    fn new(data: &MeshData) -> MeshAccel {
        let bvh = Bvh::build(&TriangleMesh::triangles_of(data));
        let tri: Vec<u32> = bvh.leaf_order().to_vec();
        let verts = tri
            .iter()
            .map(|&k| {
                let t = data.tris[k as usize];
                [
                    data.p[t[0] as usize],
                    data.p[t[1] as usize],
                    data.p[t[2] as usize],
                ]
            })
            .collect();
        MeshAccel { bvh, verts, tri }
    }
}

impl LazyAggregate {
    /// Wraps a shape whose `can_intersect()` is false.
    #[must_use]
    pub fn new(shape: Arc<dyn Shape>) -> Self {
        Self {
            shape,
            refined: OnceLock::new(),
            mesh: OnceLock::new(),
        }
    }

    /// Whether the shape has been refined yet.
    #[must_use]
    pub fn is_refined(&self) -> bool {
        self.refined.get().is_some() || self.mesh.get().is_some()
    }

    fn mesh_accel(&self) -> Option<(&Arc<MeshData>, &MeshAccel)> {
        let data = self.shape.mesh()?;
        Some((data, self.mesh.get_or_init(|| MeshAccel::new(data))))
    }

    /// The pieces and their BVH, refining on first use. A shape that fails
    /// to refine has no pieces.
    fn pieces(&self) -> &(Vec<Arc<dyn Shape>>, Bvh) {
        self.refined.get_or_init(|| {
            let mut out = Vec::new();
            let mut stack = self.shape.refine().unwrap_or_default();
            while let Some(s) = stack.pop() {
                if s.can_intersect() {
                    out.push(s);
                } else {
                    stack.extend(s.refine().unwrap_or_default());
                }
            }
            out.reverse();
            let items: Vec<BuildItem> = out.iter().map(|s| BuildItem::of(s.as_ref())).collect();
            let bvh = Bvh::build(&items);
            (out, bvh)
        })
    }
}

impl Shape for LazyAggregate {
    fn common(&self) -> &ShapeCommon {
        self.shape.common()
    }

    fn name(&self) -> &'static str {
        self.shape.name()
    }

    fn object_bound(&self) -> Bounds3 {
        self.shape.object_bound()
    }

    fn world_bound(&self) -> Bounds3 {
        self.shape.world_bound()
    }

    /// The nearest piece's hit; of equal `t`, the smaller primitive index.
    /// A mesh's triangles get only the basic test during traversal, and the
    /// differential geometry is built once, for the winner.
    fn intersect(&self, ray: &Ray, method: Method) -> Option<Hit> {
        if let Some((data, m)) = self.mesh_accel() {
            if data.alpha_zero {
                return None;
            }
            let mut best: Option<(f32, u32, [f32; 3])> = None;
            m.bvh.traverse_positions(ray, |pos, tmax| {
                let [a, b, c] = m.verts[pos];
                if let Some(h) = test(ray, method, a, b, c) {
                    let k = m.tri[pos];
                    let file = data.file_index[k as usize];
                    let better = best.is_none_or(|(t, bk, _)| {
                        h.t < t || (h.t == t && file < data.file_index[bk as usize])
                    });
                    if better {
                        best = Some((h.t, k, h.b));
                    }
                }
                Some(best.map_or(tmax, |(t, _, _)| t))
            });
            let (t, k, b) = best?;
            let tri = Triangle::new(data.clone(), k);
            return Some(Hit {
                t,
                dg: tri.geometry(b),
                p_error: Some(tri.point_error(b)),
                barycentric: Some(b),
            });
        }
        let (pieces, bvh) = self.pieces();
        let mut best: Option<Hit> = None;
        bvh.traverse(ray, |i, tmax| {
            if let Some(h) = pieces[i].intersect(ray, method) {
                let better = best
                    .as_ref()
                    .is_none_or(|b| h.t < b.t || (h.t == b.t && h.dg.prim < b.dg.prim));
                if better {
                    best = Some(h);
                }
            }
            Some(best.as_ref().map_or(tmax, |b| b.t))
        });
        best
    }

    fn intersect_p(&self, ray: &Ray, method: Method) -> bool {
        if let Some((data, m)) = self.mesh_accel() {
            if data.shadow_alpha_zero {
                return false;
            }
            let mut hit = false;
            m.bvh.traverse_positions(ray, |pos, tmax| {
                let [a, b, c] = m.verts[pos];
                if test(ray, method, a, b, c).is_some() {
                    hit = true;
                    return None;
                }
                Some(tmax)
            });
            return hit;
        }
        let (pieces, bvh) = self.pieces();
        let mut hit = false;
        bvh.traverse(ray, |i, tmax| {
            if pieces[i].intersect_p(ray, method) {
                hit = true;
                return None;
            }
            Some(tmax)
        });
        hit
    }

    fn area(&self) -> f32 {
        self.shape.area()
    }

    fn params(&self) -> Option<crate::shape::ShapeParams> {
        self.shape.params()
    }

    fn mesh(&self) -> Option<&Arc<crate::shapes::MeshData>> {
        self.shape.mesh()
    }

    /// For a mesh, the hit triangle's shading geometry (interpolated N and S).
    fn shading_geometry(
        &self,
        object_to_world: &crate::geometry::Transform,
        dg: &crate::interaction::DifferentialGeometry,
    ) -> crate::interaction::DifferentialGeometry {
        match self.shape.mesh() {
            Some(data) => match data.file_index.binary_search(&dg.prim) {
                Ok(k) => {
                    Triangle::new(data.clone(), k as u32).shading_geometry(object_to_world, dg)
                }
                Err(_) => *dg,
            },
            None => self.shape.shading_geometry(object_to_world, dg),
        }
    }

    fn surface_geometry(&self, p: glam::Vec3) -> Option<crate::interaction::DifferentialGeometry> {
        self.shape.surface_geometry(p)
    }
}
