//! Numerics the shapes are built on: quadratic solvers, `f32` ulp arithmetic,
//! and the seeded stream generated cases are drawn from.

pub mod ball;
pub mod expansion;
pub mod interval;
pub mod mag;
pub mod quadratic;
mod rng;
mod ulp;

pub use ball::Ball;
pub use interval::{Interval, Real};
pub use mag::Mag;
pub use rng::Rng;
pub use ulp::{f32_up, next_down, next_up, ulps_between};
