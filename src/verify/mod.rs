//! Verification: the catalog of stiff and extreme cases, the reference over
//! a whole scene, error metrics, and the report. The adapter from shapes to
//! the reference path is the layer below ([`crate::exact`]); its names are
//! re-exported here.
//!
//! Error is measured against the reference, in the units people use: `t` in
//! `f32` ulps at the exact `t` (and relative), the hit point's distance from
//! the exact surface relative to the shape's size, the normal's angle to the
//! exact normal, and classification disagreements counted by kind.

#[cfg(feature = "reference")]
pub mod cases;
pub mod catalog;
#[cfg(all(feature = "cli", feature = "embree"))]
pub mod command;
#[cfg(all(feature = "reference", feature = "embree"))]
pub mod diff;
#[cfg(feature = "reference")]
pub mod docs;
#[cfg(feature = "reference")]
pub mod error_image;
#[cfg(feature = "reference")]
pub mod judge;
pub mod meshes;
#[cfg(feature = "reference")]
mod metrics;
#[cfg(all(feature = "plot", feature = "png", feature = "embree"))]
pub mod output;
#[cfg(feature = "plot")]
pub mod plot;
#[cfg(feature = "reference")]
pub mod refined;
#[cfg(feature = "reference")]
pub mod report;
#[cfg(feature = "reference")]
pub mod spawn;
#[cfg(feature = "reference")]
mod tracer;
pub mod workload;

#[cfg(feature = "reference")]
pub use crate::exact::{
    judge, mesh_reference_f32, query, reference, shape_reference, ExactHit, ExactMesh,
    ExactVertices, Judge, VerifyError,
};
#[cfg(feature = "reference")]
pub use metrics::{measure, ulp_f32, Measure, Verdict};
#[cfg(feature = "reference")]
pub use tracer::{reference_hit, scene_reference, ReferenceTracer};
#[cfg(all(feature = "reference", feature = "embree"))]
pub use tracer::{render_by, trace_rows, TraceRows};
