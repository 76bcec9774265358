//! Property tests. Strategies are named after the case they produce; each
//! property states a bound that was measured and fails if it is broken.

mod bvh;
mod certified;
mod false_misses;
mod heightfield;
mod parser;
mod pitfalls;
mod quadratic;
mod scale;
mod sphere;
