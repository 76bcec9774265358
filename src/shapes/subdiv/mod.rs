//! Subdivision surfaces: the topology they are built on, and each scheme in
//! its own file. Each refines into a triangle mesh ([`MeshData`](crate::shapes::MeshData)),
//! so every mesh path (the BVH, Embree's triangles, the exact triangle
//! answers) traces it with nothing written for it.

pub mod butterfly;
pub mod catmull_clark;
mod loop_scheme;
pub mod topology;

pub use catmull_clark::{CatmullClark, PolyMesh};
pub use loop_scheme::{BoundaryLimit, Level, LoopBeta, LoopSubdiv, Scheme, MAX_LEVELS};
