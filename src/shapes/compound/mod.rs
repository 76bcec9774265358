//! Shapes made of other shapes: a boolean operation on two solids
//! ([`csg`]) and a prototype's shapes placed in the world ([`instance`]).

pub mod csg;
pub mod instance;
