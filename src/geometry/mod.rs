//! Geometry core: rays, boxes and transforms, on glam's `f32` vectors.
//!
//! Everything here is plain `f32` arithmetic; where a result carries rounding
//! error that callers must know about (a transformed box, a slab test), the doc
//! comment says how large it can be.

pub(crate) mod bounds;
mod frame;
mod ray;
mod spawn;
mod transform;

pub use bounds::Bounds3;
pub use frame::coordinate_system;
pub use glam::{Mat4, Vec3};
pub use ray::{DirScale, Ray};
pub use spawn::{offset_ray_origin, spawn_ray};
pub use transform::{build, SingularTransform, Transform};
