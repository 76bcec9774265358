//! ulpray: the shape layer of a physically based ray tracer, where every answer
//! can be checked.
//!
//! The tour, in the order data flows:
//! - [`geometry`]: [`Ray`], [`Bounds3`], [`Transform`] on glam's `f32` vectors.
//! - [`numeric`]: the quadratic solvers, by name ([`Method`]), and ulp helpers.
//! - [`interaction`]: [`ShapeId`] and the [`DifferentialGeometry`] at a hit.
//! - [`params`]: parameter lists of scene files, with their positions.
//! - [`shapes`]: the [`Shape`] interface (bounds, intersect, intersect_p, area,
//!   refine, shading geometry), its typed view [`ShapeKind`], and the shapes:
//!   the six quadrics and triangle meshes, each built from its parameter list.
//! - [`shape`]: [`Primitive`] (a shape with its material), and the interface
//!   re-exported.
//! - [`accel`]: a BVH whose ray–box test never loses a hit.
//! - [`scene`]: pbrt-v3 scene files.
//! - [`render`]: camera, direct lighting, output modes.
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
