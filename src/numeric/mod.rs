//! Numerics the shapes are built on: quadratic solvers and `f32` ulp arithmetic.

pub mod ball;
pub mod interval;
pub mod mag;
pub mod quadratic;
mod ulp;

pub use ball::Ball;
pub use interval::{Interval, Real};
pub use mag::Mag;
pub use ulp::{f32_up, next_down, next_up, ulps_between};
