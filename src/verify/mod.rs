//! Verification: the catalog of stiff and extreme cases, the adapter from
//! shapes to the reference path, error metrics, and the report.
//!
//! Error is measured against the reference, in the units people use: `t` in
//! `f32` ulps at the exact `t` (and relative), the hit point's distance from
//! the exact surface relative to the shape's size, the normal's angle to the
//! exact normal, and classification disagreements counted by kind.

#[cfg(feature = "reference")]
mod adapter;
pub mod catalog;
#[cfg(feature = "reference")]
pub mod docs;
#[cfg(feature = "reference")]
pub mod error_image;
#[cfg(feature = "reference")]
pub(crate) mod exact_search;
pub mod meshes;
#[cfg(feature = "reference")]
mod metrics;
#[cfg(feature = "plot")]
pub mod plot;
#[cfg(feature = "reference")]
pub mod refined;
#[cfg(feature = "reference")]
pub mod report;
#[cfg(feature = "reference")]
pub mod spawn;
pub mod workload;

#[cfg(feature = "reference")]
pub use adapter::{
    exact_mesh, judge, mesh_reference_f32, query, reference, reference_hit, scene_reference,
    shape_reference, ExactHit, ExactMesh, ExactVertices, Judge, ReferenceTracer, VerifyError,
};
#[cfg(feature = "reference")]
pub use metrics::{measure, ulp_f32, Measure, Verdict};
