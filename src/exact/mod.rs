//! The exact layer: from a placed shape and a ray to the reference crate's
//! plain numbers, and back to an exact answer. What `certified` escalates
//! to (a shape's undecided ray goes to [`shape_reference`], a subdivision
//! surface's to its exact search,
//! [`crate::shapes::refined::subdiv::certified`]), and what the verification
//! judges by.

mod tree;

pub(crate) use tree::triangles_on as mesh_triangles_on;

use std::fmt;
use std::sync::Arc;

use glam::Vec3;

use ulpray_reference::{intersect, Answer, Query, ReferenceError, ShapeIn};

use crate::geometry::Ray;
use crate::interaction::Hit;
use crate::shape::{Shape, ShapeError, ShapeKind};
pub use crate::shapes::mesh::reference::{mesh_reference_among, ExactHit, ExactVertices};
pub use crate::shapes::quadrics::reference::{answer_hit, quadric_query};
pub use crate::shapes::refined::subdiv::exact::{catmull_clark_query, loop_query, ExactMesh};
use crate::shapes::MeshData;

/// Why a reference answer could not be had.
#[derive(Clone, Debug, PartialEq)]
pub enum VerifyError {
    /// The shape has no reference implementation (it is not a quadric).
    Unsupported(&'static str),
    /// The reference could not decide or refused the input.
    Reference(ReferenceError),
    /// The shape's refinement into a mesh failed.
    Refinement(ShapeError),
}

impl fmt::Display for VerifyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            VerifyError::Unsupported(s) => write!(f, "the reference path has no {s}"),
            VerifyError::Reference(e) => write!(f, "reference: {e}"),
            VerifyError::Refinement(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for VerifyError {}

/// How the reference judges a shape: by a quadric's exact roots, or by the
/// exact triangle answers on the mesh the shape is traced as. Every shape
/// that refines into a mesh is judged by that one path.
#[derive(Clone, Debug)]
pub enum Judge<'a> {
    /// A quadric: its stored `f32` parameters.
    Quadric(ShapeIn),
    /// A mesh, or the mesh a shape refines into.
    Mesh(Arc<MeshData>),
    /// A subdivision surface refined exactly: the `f32` refined mesh's
    /// triangles with exact rational vertices (where every mask is rational).
    ExactMesh(Arc<ExactMesh>),
    /// The shapes a shape refines into (an instance), each with the number
    /// its primitives start at: each judged by its own judge.
    Shapes(Vec<(Arc<dyn Shape>, u32)>),
    /// A point cloud: its world-space surfels, each the reference's exact
    /// oriented disc.
    Surfels(&'a crate::shapes::Surfels),
    /// A csg shape: the same interval logic on its surfaces' exact
    /// crossings.
    Csg(&'a crate::shapes::Csg),
}

/// The judge of `shape` (refining it if it refines). Errors: a refinement
/// that fails.
pub fn judge(shape: &dyn Shape) -> Result<Judge<'_>, VerifyError> {
    match shape.kind() {
        ShapeKind::Quadric(q) => Ok(Judge::Quadric(crate::shapes::reference_shape_in(q))),
        ShapeKind::Refined(r) => {
            let r = r.refines();
            let data = r.refine().map_err(VerifyError::Refinement)?;
            Ok(match r.exact_mesh(&data) {
                Some(e) => Judge::ExactMesh(e),
                None => Judge::Mesh(data),
            })
        }
        ShapeKind::Surfels(s) => Ok(Judge::Surfels(s)),
        ShapeKind::Csg(c) => Ok(Judge::Csg(c)),
        ShapeKind::Instance(i) => i
            .children()
            .map(|c| {
                Judge::Shapes(
                    c.shapes
                        .iter()
                        .cloned()
                        .zip(c.first_prim.iter().copied())
                        .collect(),
                )
            })
            .map_err(VerifyError::Refinement),
    }
}

/// The reference's nearest hit on one shape: its quadric's exact roots, its
/// mesh's exact triangles, or the nearest of its children's (an instance:
/// their primitives numbered in it; of children at the same `t`, the first).
pub fn shape_reference(shape: &dyn Shape, ray: &Ray) -> Result<Option<ExactHit>, VerifyError> {
    Ok(match judge(shape)? {
        // "alpha" 0 hides a mesh from camera rays in every path
        Judge::Mesh(data) if data.alpha_zero => None,
        Judge::Mesh(data) => mesh_reference(&data, ray)?,
        Judge::ExactMesh(e) if e.data.alpha_zero => None,
        Judge::ExactMesh(e) => mesh_reference_exact(&e.data, Some(&e.world), ray)?,
        Judge::Quadric(s) => crate::shapes::quadrics::reference::exact(shape, s, ray)
            .map_err(VerifyError::Reference)?
            .map(|(hit, t64)| ExactHit { t64, hit }),
        Judge::Surfels(s) => surfels_reference(s, ray)?,
        Judge::Csg(c) => csg_reference(c, ray)?,
        Judge::Shapes(children) => {
            let mut best: Option<ExactHit> = None;
            for (c, first) in children {
                if !may_reach(c.as_ref(), ray) {
                    continue;
                }
                if let Some(mut h) = shape_reference(c.as_ref(), ray)? {
                    if best.as_ref().is_none_or(|b| h.t64 < b.t64) {
                        h.hit.dg.prim += first;
                        best = Some(h);
                    }
                }
            }
            best
        }
    })
}

/// Whether the ray's segment `[0, tmax]` may meet the shape's world box,
/// widened by `10⁻⁵` of its coordinates (far past the `f32` rounding of
/// any bound, and past a refined surface's exact vertices' distance from
/// its `f32` ones): the reference judges, and so refines, only the shapes
/// a ray may reach. A box that is not finite is not trusted: its shape is
/// judged.
#[must_use]
pub fn may_reach(shape: &dyn Shape, ray: &Ray) -> bool {
    let b = shape.world_bound();
    if !(b.min.is_finite() && b.max.is_finite()) {
        return true;
    }
    crate::shapes::mesh::reference::segment_may_meet_box(
        ray,
        b.min.as_dvec3(),
        b.max.as_dvec3(),
        1e-5,
    )
}

/// Whether the reference finds any hit on one shape for a shadow ray.
pub(crate) fn shape_occluded(shape: &dyn Shape, ray: &Ray) -> Result<bool, VerifyError> {
    match judge(shape)? {
        // "shadowalpha" 0 hides a mesh from shadow rays in every path
        Judge::Mesh(data) if data.shadow_alpha_zero => Ok(false),
        Judge::Mesh(data) => Ok(mesh_reference(&data, ray)?.is_some()),
        Judge::ExactMesh(e) if e.data.shadow_alpha_zero => Ok(false),
        Judge::ExactMesh(e) => Ok(mesh_reference_exact(&e.data, Some(&e.world), ray)?.is_some()),
        Judge::Quadric(q) => intersect(&quadric_query(shape, q, ray))
            .map(|a| a.hit.is_some())
            .map_err(VerifyError::Reference),
        Judge::Surfels(s) => Ok(surfels_reference(s, ray)?.is_some()),
        Judge::Csg(c) => Ok(csg_reference(c, ray)?.is_some()),
        Judge::Shapes(children) => {
            for (c, _) in children {
                if may_reach(c.as_ref(), ray) && shape_occluded(c.as_ref(), ray)? {
                    return Ok(true);
                }
            }
            Ok(false)
        }
    }
}

/// The nearest exact hit on a csg shape in `(0, tmax]`
/// ([`crate::shapes::Csg::exact_hit`]).
fn csg_reference(c: &crate::shapes::Csg, ray: &Ray) -> Result<Option<ExactHit>, VerifyError> {
    Ok(c.exact_hit(ray)
        .map_err(|e| match e {
            crate::shapes::compound::csg::ExactError::Reference(r) => VerifyError::Reference(r),
            crate::shapes::compound::csg::ExactError::Refinement(r) => VerifyError::Refinement(r),
        })?
        .map(|(t64, hit)| ExactHit { t64, hit }))
}

/// The nearest exact hit on a point cloud: every surfel whose bounding
/// ball the ray's line passes within (an `f64` filter with a margin of
/// `10⁻⁹` of the radius and `10⁻¹²` of the distance, far beyond its
/// rounding) answered by the reference's exact disc; of hits at the same
/// exact `t`, the smaller index. The normal is the surfel's stored one.
fn surfels_reference(
    s: &crate::shapes::Surfels,
    ray: &Ray,
) -> Result<Option<ExactHit>, VerifyError> {
    let data = s.data();
    use ulpray_reference::intersect_disc;
    let (o, d) = (ray.o.as_dvec3(), ray.d.as_dvec3());
    let dl = d.length();
    let mut best: Option<(
        ulpray_reference::rug::Rational,
        usize,
        ulpray_reference::DiscAnswer,
    )> = None;
    for i in 0..data.len() {
        let (c, r) = (data.p[i].as_dvec3(), f64::from(data.radius(i)));
        let co = c - o;
        if dl > 0.0 && co.cross(d).length() / dl > r * (1.0 + 1e-9) + 1e-12 * co.length() {
            continue;
        }
        let a = intersect_disc(&data.disc_query(ray, i)).map_err(VerifyError::Reference)?;
        if let Some(t) = a.t_exact.clone() {
            if best.as_ref().is_none_or(|(bt, _, _)| t < *bt) {
                best = Some((t, i, a));
            }
        }
    }
    let Some((_, i, a)) = best else {
        return Ok(None);
    };
    let (Some(t), Some(p)) = (a.t, a.p) else {
        return Ok(None);
    };
    let p = Vec3::new(p[0].f32, p[1].f32, p[2].f32);
    Ok(Some(ExactHit {
        t64: t.f64,
        hit: Hit {
            t: t.f32,
            dg: s.geometry(i, p),
            p_error: None,
            barycentric: None,
        },
    }))
}

/// The reference's question for `shape` and `ray`, for a quadric; `None` for
/// a shape judged as a mesh (its triangles' exact answers) or one that fails to refine.
#[must_use]
pub fn query(shape: &dyn Shape, ray: &Ray) -> Option<Query> {
    match judge(shape).ok()? {
        Judge::Quadric(s) => Some(quadric_query(shape, s, ray)),
        Judge::Mesh(_)
        | Judge::ExactMesh(_)
        | Judge::Shapes(_)
        | Judge::Surfels(_)
        | Judge::Csg(_) => None,
    }
}

/// The reference answer for one quadric.
pub fn reference(shape: &dyn Shape, ray: &Ray) -> Result<Answer, VerifyError> {
    match judge(shape)? {
        Judge::Quadric(s) => {
            intersect(&quadric_query(shape, s, ray)).map_err(VerifyError::Reference)
        }
        Judge::Mesh(_)
        | Judge::ExactMesh(_)
        | Judge::Shapes(_)
        | Judge::Surfels(_)
        | Judge::Csg(_) => Err(VerifyError::Unsupported(shape.name())),
    }
}

/// The nearest exact hit on a mesh; of triangles at exactly the same `t`
/// (a shared edge or vertex), the smaller file index.
pub(crate) fn mesh_reference(
    data: &Arc<MeshData>,
    ray: &Ray,
) -> Result<Option<ExactHit>, VerifyError> {
    mesh_reference_exact(data, None, ray)
}

/// The nearest exact hit on a mesh's own `f32` vertices (for a subdivision
/// surface, what its judge does not use: to compare with the exact mesh).
pub fn mesh_reference_f32(
    data: &Arc<MeshData>,
    ray: &Ray,
) -> Result<Option<ExactHit>, VerifyError> {
    mesh_reference(data, ray)
}

/// [`mesh_reference`] with the vertices `exact` in place of the mesh's own
/// `f32` ones where given (an exactly refined mesh: within a few `f32` ulps
/// of them, so the box filter keeps a margin of 10⁻⁵ of their size).
/// The triangles asked are those the reference's own box tree
/// ([`tree`]) says the ray may meet.
pub(crate) fn mesh_reference_exact(
    data: &Arc<MeshData>,
    exact: Option<&ExactVertices>,
    ray: &Ray,
) -> Result<Option<ExactHit>, VerifyError> {
    let rel = crate::shapes::mesh::reference::filter_margin(exact.is_some());
    let among = tree::triangles_on(data, rel, ray);
    mesh_reference_among(data, exact, ray, among).map_err(VerifyError::Reference)
}

/// The reference's question for a NURBS surface: its stored `f32` numbers.
#[must_use]
pub fn nurbs_query(n: &crate::shapes::Nurbs) -> ulpray_reference::NurbsQuery {
    ulpray_reference::NurbsQuery {
        uorder: n.u.order,
        vorder: n.v.order,
        uknots: n.u.knots.clone(),
        vknots: n.v.knots.clone(),
        nu: n.u.n,
        nv: n.v.n,
        cp: n.cp.iter().map(|c| c.to_array()).collect(),
        object_to_world: n.common().object_to_world.matrix().to_cols_array(),
    }
}
