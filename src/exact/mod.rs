//! The exact layer: from a placed shape and a ray to the reference crate's
//! plain numbers, and back to an exact answer. What `certified` escalates
//! to (a shape's undecided ray goes to [`shape_reference`], a subdivision
//! surface's to [`search`]), and what the verification judges by.

pub mod search;

use std::fmt;
use std::sync::Arc;

use glam::Vec3;

use ulpray_reference::rug::Rational;
use ulpray_reference::{
    intersect, intersect_triangle, intersect_triangle_exact, intersect_triangle_iv, Answer, Iv,
    Query, ReferenceError, Rounded, ShapeIn, TriangleAnswer, TriangleClass, TriangleQuery,
};

use crate::geometry::Ray;
use crate::interaction::{DifferentialGeometry, Hit};
use crate::shape::{Shape, ShapeError, ShapeKind};
pub use crate::shapes::quadric_reference::{answer_hit, quadric_query};
use crate::shapes::{MeshData, Triangle};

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
pub enum Judge {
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
    Surfels(Arc<crate::shapes::SurfelData>),
    /// A csg shape: the same interval logic on its surfaces' exact
    /// crossings.
    Csg,
}

/// The judge of `shape` (refining it if it refines). Errors: a refinement
/// that fails.
pub fn judge(shape: &dyn Shape) -> Result<Judge, VerifyError> {
    match shape.kind() {
        ShapeKind::Sphere(_)
        | ShapeKind::Cylinder(_)
        | ShapeKind::Disk(_)
        | ShapeKind::Cone(_)
        | ShapeKind::Paraboloid(_)
        | ShapeKind::Hyperboloid(_) => crate::shapes::reference_shape_in(shape)
            .map(Judge::Quadric)
            .ok_or(VerifyError::Unsupported(shape.name())),
        ShapeKind::LoopSubdiv(_) | ShapeKind::CatmullClark(_) => {
            let data = shape.refine().map_err(VerifyError::Refinement)?;
            Ok(match exact_mesh(shape, &data) {
                Some(e) => Judge::ExactMesh(e),
                None => Judge::Mesh(data),
            })
        }
        ShapeKind::TriangleMesh(_)
        | ShapeKind::Heightfield(_)
        | ShapeKind::Nurbs(_)
        | ShapeKind::Menger(_)
        | ShapeKind::FractalTerrain(_) => shape
            .refine()
            .map(Judge::Mesh)
            .map_err(VerifyError::Refinement),
        ShapeKind::Surfels(s) => Ok(Judge::Surfels(s.data().clone())),
        ShapeKind::Csg(_) => Ok(Judge::Csg),
        ShapeKind::Instance(_) => shape
            .refine_shapes()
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

/// A subdivision surface's refined mesh with its vertices exact: the `f32`
/// mesh (for its triangles, uv and orientation) and each vertex's exact
/// world-space position, from the exact subdivision of the `f32` control
/// points under the `f32` matrix.
#[derive(Debug)]
pub struct ExactMesh {
    /// The `f32` refined mesh.
    pub data: Arc<MeshData>,
    /// Each of its vertices, exactly.
    pub world: ExactVertices,
}

/// An exactly refined mesh's vertices: rationals where every mask is
/// rational, MPFR intervals containing them where a mask has a cosine.
#[derive(Debug)]
pub enum ExactVertices {
    /// Exact rationals.
    Rational(Vec<[Rational; 3]>),
    /// Enclosures.
    Interval(Vec<[Iv; 3]>),
}

impl ExactVertices {
    /// How many vertices.
    #[must_use]
    pub fn len(&self) -> usize {
        match self {
            ExactVertices::Rational(v) => v.len(),
            ExactVertices::Interval(v) => v.len(),
        }
    }

    /// Whether there are none.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Vertex `i`'s coordinates as the nearest `f64` (an enclosure's farther
    /// end from `near`, so a distance from `near` is an upper bound).
    #[must_use]
    pub fn f64_far_from(&self, i: usize, near: [f64; 3]) -> Option<[f64; 3]> {
        Some(match self {
            ExactVertices::Rational(v) => v.get(i)?.clone().map(|c| c.to_f64()),
            ExactVertices::Interval(v) => {
                let w = v.get(i)?;
                std::array::from_fn(|k| {
                    let (lo, hi) = (w[k].lo.to_f64(), w[k].hi.to_f64());
                    if (lo - near[k]).abs() > (hi - near[k]).abs() {
                        lo
                    } else {
                        hi
                    }
                })
            }
        })
    }
}

/// `L p + t` for an enclosed point: an enclosure of the world point.
fn world_iv(m: &ulpray_reference::Affine, p: &[Iv; 3]) -> [Iv; 3] {
    let prec = ulpray_reference::IV_PREC;
    std::array::from_fn(|i| {
        let e = |x: &Rational| Iv::rational(x, prec);
        p[0].mul(&e(&m.l[i][0]))
            .add(&p[1].mul(&e(&m.l[i][1])))
            .add(&p[2].mul(&e(&m.l[i][2])))
            .add(&e(&m.t[i]))
    })
}

/// The exactly refined mesh of a subdivision surface, computed once per
/// refined mesh and kept: in rationals where every mask is rational (Loop
/// with Warren's β, the butterfly where each vertex a rule needs has
/// valence 3, 4 or 6 or is on the boundary, Catmull–Clark), in MPFR
/// intervals where a mask has a cosine (Loop's original β, the butterfly at
/// valence 5 and 7 or more); `None` where the two paths number the mesh
/// differently (the reference then judges the `f32` mesh's own vertices).
pub fn exact_mesh(shape: &dyn Shape, data: &Arc<MeshData>) -> Option<Arc<ExactMesh>> {
    use crate::shapes::subdiv::{LoopBeta, Scheme};
    use std::sync::{Mutex, Weak};
    type Cache = Mutex<Vec<(Weak<MeshData>, Arc<ExactMesh>)>>;
    static CACHE: Cache = Mutex::new(Vec::new());
    if let Ok(mut c) = CACHE.lock() {
        c.retain(|(w, _)| w.strong_count() > 0);
        let hit = c
            .iter()
            .find(|(w, _)| w.upgrade().is_some_and(|d| Arc::ptr_eq(&d, data)));
        if let Some((_, e)) = hit {
            return Some(e.clone());
        }
    }
    let world = match shape.kind() {
        ShapeKind::LoopSubdiv(l) => {
            // at the level the f32 path refined it to
            let q = ulpray_reference::LoopQuery {
                levels: l.lod.effective(l.levels),
                ..loop_query(l)
            };
            let m = ulpray_reference::Affine::from_cols(&q.object_to_world).ok()?;
            let (world, faces) = match l.scheme {
                Scheme::Loop if l.beta == LoopBeta::Warren => {
                    let lm = ulpray_reference::loop_limit(&q).ok()?;
                    (ExactVertices::Rational(lm.world), lm.faces)
                }
                Scheme::Loop => {
                    let (p, faces) = ulpray_reference::loop_limit_original(&q).ok()?;
                    let w = p.iter().map(|v| world_iv(&m, v)).collect();
                    (ExactVertices::Interval(w), faces)
                }
                Scheme::Butterfly { tension } => {
                    match ulpray_reference::butterfly_levels(&q, tension) {
                        Ok(mut levels) => {
                            let (p, faces) = levels.pop()?;
                            let w = p.iter().map(|v| m.to_world_point(v)).collect();
                            (ExactVertices::Rational(w), faces)
                        }
                        Err(_) => {
                            let (p, faces) = ulpray_reference::butterfly_levels_iv(&q, tension)
                                .ok()?
                                .pop()?;
                            let w = p.iter().map(|v| world_iv(&m, v)).collect();
                            (ExactVertices::Interval(w), faces)
                        }
                    }
                }
            };
            on_f32_vertices(data, &world, |f| faces.get(f as usize).copied())?
        }
        ShapeKind::CatmullClark(c) => {
            let q = catmull_clark_query(c, c.lod.effective(c.levels).max(1));
            let (world, faces) = ulpray_reference::catmull_clark_limit(&q).ok()?;
            let world = ExactVertices::Rational(world);
            // each quad split along its first diagonal: file triangles 2f, 2f + 1
            on_f32_vertices(data, &world, |t| {
                let f = faces.get(t as usize / 2)?;
                if f.len() != 4 {
                    return None;
                }
                Some(if t % 2 == 0 {
                    [f[0], f[1], f[2]]
                } else {
                    [f[0], f[2], f[3]]
                })
            })?
        }
        _ => return None,
    };
    let e = Arc::new(ExactMesh {
        data: data.clone(),
        world,
    });
    if let Ok(mut c) = CACHE.lock() {
        c.push((Arc::downgrade(data), e.clone()));
    }
    Some(e)
}

/// The exact vertices in the numbering of the `f32` mesh `data`: the two
/// paths number the faces alike (`corners(file)` gives the exact corners of
/// the mesh's triangle `file`) but not every vertex, so each `f32` vertex is
/// the exact vertex at the same corner of the same face, which must be one
/// vertex for all its faces; `None` if not, or if a vertex is in no face.
fn on_f32_vertices(
    data: &MeshData,
    world: &ExactVertices,
    corners: impl Fn(u32) -> Option<[u32; 3]>,
) -> Option<ExactVertices> {
    let mut map: Vec<Option<u32>> = vec![None; data.p.len()];
    for (t, &f) in data.tris.iter().zip(&data.file_index) {
        let g = corners(f)?;
        for j in 0..3 {
            let slot = map.get_mut(t[j] as usize)?;
            match slot {
                None => *slot = Some(g[j]),
                Some(v) if *v == g[j] => {}
                Some(_) => return None,
            }
        }
    }
    fn pick<T: Clone>(map: &[Option<u32>], w: &[T]) -> Option<Vec<T>> {
        map.iter()
            .map(|v| v.and_then(|v| w.get(v as usize).cloned()))
            .collect()
    }
    Some(match world {
        ExactVertices::Rational(w) => ExactVertices::Rational(pick(&map, w)?),
        ExactVertices::Interval(w) => ExactVertices::Interval(pick(&map, w)?),
    })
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
        Judge::Quadric(s) => crate::shapes::quadric_reference::exact(shape, s, ray)
            .map_err(VerifyError::Reference)?
            .map(|(hit, t64)| ExactHit { t64, hit }),
        Judge::Surfels(data) => surfels_reference(shape, &data, ray)?,
        Judge::Csg => csg_reference(shape, ray)?,
        Judge::Shapes(children) => {
            let mut best: Option<ExactHit> = None;
            for (c, first) in children {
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
        Judge::Surfels(data) => Ok(surfels_reference(shape, &data, ray)?.is_some()),
        Judge::Csg => Ok(csg_reference(shape, ray)?.is_some()),
        Judge::Shapes(children) => {
            for (c, _) in children {
                if shape_occluded(c.as_ref(), ray)? {
                    return Ok(true);
                }
            }
            Ok(false)
        }
    }
}

/// The nearest exact hit on a csg shape in `(0, tmax]`
/// ([`crate::shapes::Csg::exact_hit`]).
fn csg_reference(shape: &dyn Shape, ray: &Ray) -> Result<Option<ExactHit>, VerifyError> {
    let ShapeKind::Csg(c) = shape.kind() else {
        return Ok(None);
    };
    Ok(c.exact_hit(ray)
        .map_err(|e| match e {
            crate::shapes::csg::ExactError::Reference(r) => VerifyError::Reference(r),
            crate::shapes::csg::ExactError::Refinement(r) => VerifyError::Refinement(r),
        })?
        .map(|(t64, hit)| ExactHit { t64, hit }))
}

/// The nearest exact hit on a point cloud: every surfel whose bounding
/// ball the ray's line passes within (an `f64` filter with a margin of
/// `10⁻⁹` of the radius and `10⁻¹²` of the distance, far beyond its
/// rounding) answered by the reference's exact disc; of hits at the same
/// exact `t`, the smaller index. The normal is the surfel's stored one.
fn surfels_reference(
    shape: &dyn Shape,
    data: &crate::shapes::SurfelData,
    ray: &Ray,
) -> Result<Option<ExactHit>, VerifyError> {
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
    let ShapeKind::Surfels(s) = shape.kind() else {
        return Ok(None);
    };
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
        | Judge::Csg => None,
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
        | Judge::Csg => Err(VerifyError::Unsupported(shape.name())),
    }
}

/// The reference's nearest hit in a scene: `t` correctly rounded, and the
/// hit as the trace contract reports it (every value correctly rounded to
/// `f32`, the normal oriented by the shape's rule).
#[derive(Clone, Debug)]
pub struct ExactHit {
    /// `t` rounded to `f64` (for comparisons).
    pub t64: f64,
    /// The hit, from correctly rounded values; derivatives are zero.
    pub hit: Hit,
}

/// Whether the ray can meet the box of three `f32` points, in `f64`, with a
/// margin far above the `f64` rounding of the test: never `false` for a
/// triangle the ray meets.
fn may_meet(ray: &Ray, p: [Vec3; 3], rel: f64) -> bool {
    let (o, d) = (ray.o.as_dvec3(), ray.d.as_dvec3());
    let lo = p[0].min(p[1]).min(p[2]).as_dvec3();
    let hi = p[0].max(p[1]).max(p[2]).as_dvec3();
    let m = rel * (lo.abs().max(hi.abs()).max_element() + o.abs().max_element()) + 1e-300;
    let (mut t0, mut t1) = (0.0f64, ray.tmax as f64);
    for k in 0..3 {
        if d[k] == 0.0 {
            if o[k] < lo[k] - m || o[k] > hi[k] + m {
                return false;
            }
            continue;
        }
        let (mut a, mut b) = ((lo[k] - m - o[k]) / d[k], (hi[k] + m - o[k]) / d[k]);
        if a > b {
            std::mem::swap(&mut a, &mut b);
        }
        t0 = t0.max(a - 1e-12 * a.abs());
        t1 = t1.min(b + 1e-12 * b.abs());
        if t0 > t1 {
            return false;
        }
    }
    true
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
pub(crate) fn mesh_reference_exact(
    data: &Arc<MeshData>,
    exact: Option<&ExactVertices>,
    ray: &Ray,
) -> Result<Option<ExactHit>, VerifyError> {
    mesh_reference_among(data, exact, ray, 0..data.tris.len())
}

/// [`mesh_reference_exact`] on the triangles `among` only (every triangle
/// the ray may meet must be among them: those whose boxes a BVH's
/// traversal meets, say).
pub(crate) fn mesh_reference_among(
    data: &Arc<MeshData>,
    exact: Option<&ExactVertices>,
    ray: &Ray,
    among: impl IntoIterator<Item = usize>,
) -> Result<Option<ExactHit>, VerifyError> {
    let mut best: Option<(ulpray_reference::rug::Rational, u32, TriangleAnswer, usize)> = None;
    let rel = if exact.is_some() { 1e-5 } else { 1e-9 };
    for k in among {
        let Some(tri) = data.tris.get(k) else {
            continue;
        };
        let p = [
            data.p[tri[0] as usize],
            data.p[tri[1] as usize],
            data.p[tri[2] as usize],
        ];
        if !may_meet(ray, p, rel) {
            continue;
        }
        let uv = data.uv.as_ref().map(|uv| {
            [
                uv[tri[0] as usize].to_array(),
                uv[tri[1] as usize].to_array(),
                uv[tri[2] as usize].to_array(),
            ]
        });
        let q = TriangleQuery {
            o: ray.o.to_array(),
            d: ray.d.to_array(),
            tmax: ray.tmax,
            p: [p[0].to_array(), p[1].to_array(), p[2].to_array()],
            uv,
        };
        let corner = |j: usize| tri[j] as usize;
        let a = match exact {
            None => intersect_triangle(&q),
            Some(ExactVertices::Rational(w)) => {
                intersect_triangle_exact(&q, &std::array::from_fn(|j| w[corner(j)].clone()))
            }
            Some(ExactVertices::Interval(w)) => {
                intersect_triangle_iv(&q, &std::array::from_fn(|j| w[corner(j)].clone()))
            }
        }
        .map_err(VerifyError::Reference)?;
        if !matches!(a.class, TriangleClass::Hit(_)) {
            continue;
        }
        let Some(t) = a.t_exact.clone() else { continue };
        let file = data.file_index[k];
        let better = match &best {
            None => true,
            Some((bt, bf, _, _)) => t < *bt || (t == *bt && file < *bf),
        };
        if better {
            best = Some((t, file, a, k));
        }
    }
    let Some((_, file, a, k)) = best else {
        return Ok(None);
    };
    let (Some(t), Some(b), Some(p), Some(n), Some(uv)) = (a.t, a.b, a.p, a.n, a.uv) else {
        return Ok(None);
    };
    let f = |r: [Rounded; 3]| Vec3::new(r[0].f32, r[1].f32, r[2].f32);
    let mut n = f(n);
    // the mesh's orientation rule (pbrt-v3): towards the shading normal if
    // the mesh has normals, else flipped for ReverseOrientation xor a mirror
    let bs = [b[0].f32, b[1].f32, b[2].f32];
    let tri = Triangle::new(Arc::clone(data), k as u32);
    let oriented = tri.geometry(bs).n;
    if data.n.is_some() {
        if n.dot(oriented) < 0.0 {
            n = -n;
        }
    } else if data.common.flips_normal() {
        n = -n;
    }
    Ok(Some(ExactHit {
        t64: t.f64,
        hit: Hit {
            t: t.f32,
            dg: DifferentialGeometry {
                p: f(p),
                u: uv[0].f32,
                v: uv[1].f32,
                dpdu: Vec3::ZERO,
                dpdv: Vec3::ZERO,
                n,
                dndu: Vec3::ZERO,
                dndv: Vec3::ZERO,
                shape: data.common.id,
                prim: file,
            },
            p_error: None,
            barycentric: Some(bs),
        },
    }))
}

/// The reference's question for a Catmull–Clark surface at `levels`: its
/// control mesh's `f32` numbers, its creases, its `f32` matrix.
#[must_use]
pub fn catmull_clark_query(
    c: &crate::shapes::CatmullClark,
    levels: u32,
) -> ulpray_reference::CatmullClarkQuery {
    ulpray_reference::CatmullClarkQuery {
        faces: c.control.faces.clone(),
        p: c.control.p.iter().map(|v| v.to_array()).collect(),
        creases: c.control.creases.iter().map(|(&e, &s)| (e, s)).collect(),
        levels,
        object_to_world: c.common().object_to_world.matrix().to_cols_array(),
    }
}

/// The reference's question for a Loop or butterfly surface: its control
/// mesh's `f32` numbers, its levels and boundary rule, its `f32` matrix.
#[must_use]
pub fn loop_query(l: &crate::shapes::LoopSubdiv) -> ulpray_reference::LoopQuery {
    ulpray_reference::LoopQuery {
        faces: l.faces.clone(),
        p: l.p.iter().map(|v| v.to_array()).collect(),
        levels: l.levels,
        pbrt_boundary: l.boundary == crate::shapes::subdiv::BoundaryLimit::Pbrt,
        object_to_world: l.common().object_to_world.matrix().to_cols_array(),
    }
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
