//! The shapes traced as the triangle mesh they refine into, once, on the
//! first ray that reaches them: height fields ([`heightfield`]), NURBS
//! surfaces ([`nurbs`]), subdivision surfaces ([`subdiv`]) and fractals
//! ([`fractal`]).

pub mod budget;
pub mod fractal;
pub mod heightfield;
pub mod nurbs;
pub mod subdiv;
