//! A mesh's way to the reference crate: the exact answer of each triangle,
//! on the mesh's own `f32` vertices or on exact ones (a subdivision surface
//! refined exactly), and the nearest of them as a hit
//! ([`mesh_reference_among`]). The certified method's last resort on a
//! subdivision surface and the exact layer's mesh judge both use it.

use std::sync::Arc;

use glam::{DVec3, Vec3};
use ulpray_reference::rug::Rational;
use ulpray_reference::{
    intersect_triangle, intersect_triangle_exact, intersect_triangle_iv, Iv, ReferenceError,
    Rounded, TriangleAnswer, TriangleClass, TriangleQuery,
};

use super::{MeshData, Triangle};
use crate::geometry::Ray;
use crate::interaction::{DifferentialGeometry, Hit};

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

/// The margin of the reference's box filters, relative to the coordinates:
/// `10⁻⁹` over a mesh's own `f32` vertices, `10⁻⁵` over an exactly refined
/// mesh's (within a few `f32` ulps of its `f32` ones).
#[must_use]
pub(crate) fn filter_margin(exact_vertices: bool) -> f64 {
    if exact_vertices {
        1e-5
    } else {
        1e-9
    }
}

/// Whether the ray can meet the box of three `f32` points, in `f64`, with a
/// margin far above the `f64` rounding of the test: never `false` for a
/// triangle the ray meets.
fn may_meet(ray: &Ray, p: [Vec3; 3], rel: f64) -> bool {
    let lo = p[0].min(p[1]).min(p[2]).as_dvec3();
    let hi = p[0].max(p[1]).max(p[2]).as_dvec3();
    segment_may_meet_box(ray, lo, hi, rel)
}

/// Whether the ray's segment `[0, tmax]` can meet the box `lo`–`hi`
/// widened by `rel` of its and the origin's coordinates (and its `t`
/// interval by `10⁻¹²` of itself): the slab test in `f64`, never `false`
/// where the exact segment meets the exact box. The reference's filters
/// (this file's per triangle, `exact::tree`'s per node) are this test.
pub(crate) fn segment_may_meet_box(ray: &Ray, lo: DVec3, hi: DVec3, rel: f64) -> bool {
    let (o, d) = (ray.o.as_dvec3(), ray.d.as_dvec3());
    if lo.x > hi.x {
        return false;
    }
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

/// The nearest exact hit on the triangles `among` of a mesh, on the
/// vertices `exact` in place of the mesh's own `f32` ones where given (an
/// exactly refined mesh: within a few `f32` ulps of them, so the box filter
/// keeps a margin of 10⁻⁵ of their size); of triangles at exactly the same
/// `t` (a shared edge or vertex), the smaller file index. Only (every triangle
/// the ray may meet must be among them: those whose boxes a BVH's
/// traversal meets, say).
pub fn mesh_reference_among(
    data: &Arc<MeshData>,
    exact: Option<&ExactVertices>,
    ray: &Ray,
    among: impl IntoIterator<Item = usize>,
) -> Result<Option<ExactHit>, ReferenceError> {
    let mut best: Option<(ulpray_reference::rug::Rational, u32, TriangleAnswer, usize)> = None;
    let rel = filter_margin(exact.is_some());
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
        }?;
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
