//! A quadric as the reference crate takes it, and its answer back: the
//! shape's stored `f32` parameters ([`reference_shape_in`]), the question
//! for one ray ([`quadric_query`]), and the exact answer as a hit
//! ([`answer_hit`], [`exact`]). The one place where the two paths' quadric
//! descriptions meet: the certified method's last resort on an undecided
//! ray, the exact layer's judge and the csg shape's exact crossings all go
//! through it.

use glam::Vec3;
use ulpray_reference::{intersect, Answer, Query, RayIn, ReferenceError, Rounded, ShapeIn};

use crate::geometry::Ray;
use crate::interaction::{DifferentialGeometry, Hit};
use crate::shapes::{QuadricRef, Shape, ShapeId};

/// A quadric's stored `f32` parameters as the reference takes them. The
/// one place the two paths' shape descriptions meet (the exact layer's
/// judge, the csg shape's exact crossings).
#[must_use]
pub fn reference_shape_in(quadric: QuadricRef<'_>) -> ShapeIn {
    match quadric {
        QuadricRef::Sphere(q) => {
            let s = q.surface();
            ShapeIn::Sphere {
                radius: s.radius,
                zmin: s.zmin,
                zmax: s.zmax,
                phimax: s.phimax,
            }
        }
        QuadricRef::Cylinder(q) => {
            let s = q.surface();
            ShapeIn::Cylinder {
                radius: s.radius,
                zmin: s.zmin,
                zmax: s.zmax,
                phimax: s.phimax,
            }
        }
        QuadricRef::Disk(q) => {
            let s = q.surface();
            ShapeIn::Disk {
                height: s.height,
                radius: s.radius,
                inner_radius: s.inner_radius,
                phimax: s.phimax,
            }
        }
        QuadricRef::Cone(q) => {
            let s = q.surface();
            ShapeIn::Cone {
                height: s.height,
                radius: s.radius,
                phimax: s.phimax,
            }
        }
        QuadricRef::Paraboloid(q) => {
            let s = q.surface();
            ShapeIn::Paraboloid {
                radius: s.radius,
                zmin: s.zmin,
                zmax: s.zmax,
                phimax: s.phimax,
            }
        }
        QuadricRef::Hyperboloid(q) => {
            let s = q.surface();
            ShapeIn::Hyperboloid {
                p1: s.p1.to_array(),
                p2: s.p2.to_array(),
                phimax: s.phimax,
            }
        }
    }
}

/// The reference's question for a quadric and a ray: the shape's stored
/// `f32` parameters, its `f32` object-to-world matrix, the ray's `f32` numbers.
#[must_use]
pub fn quadric_query(shape: &dyn Shape, shape_in: ShapeIn, ray: &Ray) -> Query {
    Query {
        ray: RayIn {
            o: ray.o.to_array(),
            d: ray.d.to_array(),
            tmax: ray.tmax,
        },
        shape: shape_in,
        object_to_world: shape.common().object_to_world.matrix().to_cols_array(),
        reverse_orientation: shape.common().reverse_orientation,
    }
}
/// A quadric's exact answer as a hit of shape `id`.
pub fn answer_hit(id: ShapeId, answer: &Answer) -> Option<Hit> {
    let h = answer.hit?;
    let v = |r: [Rounded; 3]| Vec3::new(r[0].f32, r[1].f32, r[2].f32);
    Some(Hit {
        t: h.t.f32,
        dg: DifferentialGeometry {
            p: v(h.p),
            u: h.u.f32,
            v: h.v.f32,
            dpdu: Vec3::ZERO,
            dpdv: Vec3::ZERO,
            n: v(h.n),
            dndu: Vec3::ZERO,
            dndv: Vec3::ZERO,
            shape: id,
            prim: 0,
        },
        p_error: None,
        barycentric: None,
    })
}

/// The exact nearest hit of a quadric whose reference description is
/// `shape_in` ([`reference_shape_in`]): the hit, correctly rounded, and its
/// `t` in `f64`; `None` for a miss. Errors: the reference could not decide.
pub fn exact(
    shape: &dyn Shape,
    shape_in: ShapeIn,
    ray: &Ray,
) -> Result<Option<(Hit, f64)>, ReferenceError> {
    let a = intersect(&quadric_query(shape, shape_in, ray))?;
    Ok(answer_hit(shape.id(), &a).map(|hit| (hit, a.hit.map_or(0.0, |h| h.t.f64))))
}
