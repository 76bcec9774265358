//! ulpray: the shape layer of a physically based ray tracer, where every answer
//! can be checked.
//!
//! The modules by layer, from the bottom up (each imports only from its own
//! layer and those below; docs/architecture.md has the table and the check):
//! - base: [`numeric`] (the quadratic solvers, ulps, certified bounds, balls
//!   and intervals), [`params`] (parameter lists with their positions),
//!   [`input`] (bounded readers), [`method`] (the methods by name, [`Method`]).
//! - [`geometry`]: [`Ray`], [`Bounds3`], [`Transform`] on glam's `f32` vectors.
//! - [`interaction`]: [`ShapeId`] and the [`DifferentialGeometry`] at a hit.
//! - [`accel`]: a BVH whose ray–box test never loses a hit.
//! - [`shapes`] and [`shape`]: the [`Shape`] interface (bounds, intersect,
//!   intersect_p, area, shading geometry), its typed view [`ShapeKind`], and
//!   every shape by family: the six quadrics, triangle meshes, the shapes
//!   that refine into a mesh (height fields, NURBS, subdivision surfaces,
//!   fractals), CSG and instances, point clouds; [`Primitive`], a shape with
//!   its material.
//! - [`exact`]: from any placed shape to the reference crate's exact answer.
//! - [`scene`]: pbrt-v3 scene files, the camera, lazy refinement.
//! - [`render`], [`embree`], [`trace`], [`shard`], [`backend`]: the renderer,
//!   Embree 3, the trace contract's CSV, shards of long runs, the backends.
//! - [`verify`]: the catalog of stiff cases, the report, the generated docs.
//!
//! With `default-features = false` the library depends on glam alone.
//!
//! ```
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! use ulpray::geometry::{Ray, Transform};
//! use ulpray::shape::{Shape, ShapeCommon, ShapeId};
//! use ulpray::shapes::{Quadric, Sphere};
//! use ulpray::{Method, Vec3};
//!
//! let sphere = Sphere::new(1.0, -1.0, 1.0, 360.0)?;
//! let s = Quadric::new(sphere, ShapeCommon::new(Transform::IDENTITY, false, ShapeId(1)));
//! let ray = Ray::new(Vec3::new(0.0, 0.0, -5.0), Vec3::Z);
//! let hit = s.intersect(&ray, Method::QForm).ok_or("a miss")?;
//! assert_eq!(hit.t, 4.0);
//! assert_eq!(hit.dg.n, Vec3::new(0.0, 0.0, -1.0));
//! # Ok(())
//! # }
//! ```

#![warn(missing_docs)]
// `!(x > 0.0)` is written on purpose: it is true for NaN, which `x <= 0.0` is not.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod accel;
pub mod backend;
#[cfg(feature = "embree")]
pub mod embree;
#[cfg(feature = "reference")]
pub mod exact;
pub mod geometry;
pub mod input;
pub mod interaction;
pub mod method;
pub mod numeric;
pub mod params;
pub mod render;
pub mod scene;
pub mod shape;
pub mod shapes;
pub mod shard;
pub mod trace;
pub mod verify;

pub use geometry::{Bounds3, Ray, Transform};
pub use glam::Vec3;
pub use interaction::{DifferentialGeometry, Hit, NearestHit};
pub use method::Method;
pub use shape::{Material, Primitive, Shape, ShapeCommon, ShapeError, ShapeId, ShapeKind};
