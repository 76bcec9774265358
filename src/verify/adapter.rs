//! From a placed shape and a ray to the reference crate's plain numbers.

use std::fmt;

use std::sync::atomic::{AtomicUsize, Ordering};

use glam::Vec3;
use ulpray_reference::{intersect, Answer, Query, RayIn, ReferenceError, Rounded, ShapeIn};

use crate::geometry::Ray;
use crate::interaction::{DifferentialGeometry, Hit};
use crate::render::Tracer;
use crate::scene::Scene;
use crate::shape::{Shape, ShapeId, ShapeParams};

/// Why a reference answer could not be had.
#[derive(Clone, Debug, PartialEq)]
pub enum VerifyError {
    /// The shape has no reference implementation (it is not a quadric).
    Unsupported(&'static str),
    /// The reference could not decide or refused the input.
    Reference(ReferenceError),
}

impl fmt::Display for VerifyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            VerifyError::Unsupported(s) => write!(f, "the reference path has no {s}"),
            VerifyError::Reference(e) => write!(f, "reference: {e}"),
        }
    }
}

impl std::error::Error for VerifyError {}

/// The reference's question for `shape` and `ray`: the shape's stored `f32`
/// parameters, its `f32` object-to-world matrix, the ray's `f32` numbers.
#[must_use]
pub fn query(shape: &dyn Shape, ray: &Ray) -> Option<Query> {
    let shape_in = match shape.params()? {
        ShapeParams::Sphere {
            radius,
            zmin,
            zmax,
            phimax,
        } => ShapeIn::Sphere {
            radius,
            zmin,
            zmax,
            phimax,
        },
        ShapeParams::Cylinder {
            radius,
            zmin,
            zmax,
            phimax,
        } => ShapeIn::Cylinder {
            radius,
            zmin,
            zmax,
            phimax,
        },
        ShapeParams::Disk {
            height,
            radius,
            inner_radius,
            phimax,
        } => ShapeIn::Disk {
            height,
            radius,
            inner_radius,
            phimax,
        },
        ShapeParams::Cone {
            height,
            radius,
            phimax,
        } => ShapeIn::Cone {
            height,
            radius,
            phimax,
        },
        ShapeParams::Paraboloid {
            radius,
            zmin,
            zmax,
            phimax,
        } => ShapeIn::Paraboloid {
            radius,
            zmin,
            zmax,
            phimax,
        },
        ShapeParams::Hyperboloid { p1, p2, phimax } => ShapeIn::Hyperboloid {
            p1: p1.to_array(),
            p2: p2.to_array(),
            phimax,
        },
    };
    Some(Query {
        ray: RayIn {
            o: ray.o.to_array(),
            d: ray.d.to_array(),
            tmax: ray.tmax,
        },
        shape: shape_in,
        object_to_world: shape.common().object_to_world.matrix().to_cols_array(),
        reverse_orientation: shape.common().reverse_orientation,
    })
}

/// The reference answer for one shape.
pub fn reference(shape: &dyn Shape, ray: &Ray) -> Result<Answer, VerifyError> {
    let q = query(shape, ray).ok_or(VerifyError::Unsupported(shape.name()))?;
    intersect(&q).map_err(VerifyError::Reference)
}

/// The nearest reference hit over every primitive of the scene (each shape
/// tested, no BVH: nothing of the `f32` path is involved), with the
/// primitive's index. Of hits whose `t` rounds to the same `f64`, the one
/// with the smaller shape id.
pub fn scene_reference(scene: &Scene, ray: &Ray) -> Result<Option<(usize, Answer)>, VerifyError> {
    let mut best: Option<(usize, Answer)> = None;
    for (i, p) in scene.primitives.iter().enumerate() {
        let a = reference(p.shape.as_ref(), ray)?;
        let Some(h) = a.hit else { continue };
        let better = match &best {
            None => true,
            Some((_, b)) => b.hit.is_some_and(|bh| h.t.f64 < bh.t.f64),
        };
        if better {
            best = Some((i, a));
        }
    }
    Ok(best)
}

/// A reference answer as a [`Hit`]: `t`, `p`, `n`, `(u, v)` correctly rounded
/// to `f32`; the derivatives, which the reference does not compute, are zero.
#[must_use]
pub fn reference_hit(scene: &Scene, prim: usize, answer: &Answer) -> Option<Hit> {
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
            shape: scene.primitives.get(prim)?.shape.id(),
            prim: 0,
        },
        p_error: None,
        barycentric: None,
    })
}

/// Renders with the reference answering every camera and shadow ray (each
/// shape tested, no BVH): for small renders. Rays it cannot decide count as
/// misses and are counted in `undecided`.
#[derive(Debug)]
pub struct ReferenceTracer<'a> {
    /// The scene.
    pub scene: &'a Scene,
    /// Rays the reference could not decide.
    pub undecided: AtomicUsize,
}

impl<'a> ReferenceTracer<'a> {
    /// A tracer over `scene`.
    #[must_use]
    pub fn new(scene: &'a Scene) -> Self {
        Self {
            scene,
            undecided: AtomicUsize::new(0),
        }
    }
}

impl Tracer for ReferenceTracer<'_> {
    fn intersect(&self, ray: &Ray) -> Option<(usize, Hit)> {
        match scene_reference(self.scene, ray) {
            Ok(Some((i, a))) => reference_hit(self.scene, i, &a).map(|h| (i, h)),
            Ok(None) => None,
            Err(_) => {
                self.undecided.fetch_add(1, Ordering::Relaxed);
                None
            }
        }
    }

    fn occluded(&self, ray: &Ray, skip: ShapeId) -> bool {
        self.scene.primitives.iter().any(|p| {
            p.shape.id() != skip
                && match reference(p.shape.as_ref(), ray) {
                    Ok(a) => a.hit.is_some(),
                    Err(_) => {
                        self.undecided.fetch_add(1, Ordering::Relaxed);
                        false
                    }
                }
        })
    }
}
