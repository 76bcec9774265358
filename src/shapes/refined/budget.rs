//! The memory a refinement may take, checked from a shape's parameters
//! before it refines: a subdivision surface's levels, a Menger sponge's
//! depth and a fractal terrain's levels each say how many triangles they
//! make, and each triangle takes about the bytes measured for its family
//! ([`SUBDIVISION`], [`MENGER`], [`TERRAIN`]) at the peak of a run. Past the budget (2 GB by
//! default, [`BYTES`]: `ulpray --max-refine-bytes`), the
//! shape is an error that says what it would take and how to lift the
//! limit, before any work. A NURBS surface diced to a chord tolerance
//! cannot say its triangles before it searches: its search has a budget of
//! work instead ([`WORK`]), checked before each refinement of the
//! dicing.

use std::sync::atomic::{AtomicU64, Ordering};

use crate::shapes::ShapeError;

/// A limit for the whole process, set by the command line before any scene
/// is read.
#[derive(Debug)]
pub struct Limit(AtomicU64);

impl Limit {
    /// A limit of `value`.
    #[must_use]
    pub const fn new(value: u64) -> Limit {
        Limit(AtomicU64::new(value))
    }

    /// The limit.
    #[must_use]
    pub fn get(&self) -> u64 {
        self.0.load(Ordering::Relaxed)
    }

    /// Sets the limit.
    pub fn set(&self, value: u64) {
        self.0.store(value, Ordering::Relaxed);
    }
}

/// The default of [`BYTES`]: 2·10⁹ bytes.
pub const DEFAULT_BUDGET: u64 = 2_000_000_000;

/// The bytes a refinement may take (the command line's
/// `--max-refine-bytes`).
pub static BYTES: Limit = Limit::new(DEFAULT_BUDGET);

/// The default of [`WORK`]: `2·10⁹` basis products.
pub const DEFAULT_WORK: u64 = 2_000_000_000;

/// The most basis products a NURBS surface's chord search may make (each
/// surface evaluation counted as `uorder × vorder` products; the command
/// line's `--max-refine-work`). The default took 10 s at order 16 on the
/// 2-core AMD EPYC (a product 4.8 ns; 9.2 ns at order 3).
pub static WORK: Limit = Limit::new(DEFAULT_WORK);

// Bytes a refined triangle takes at the peak of `ulpray trace` with one
// ray, by family, rounded up from the most measured (peak resident memory,
// `/usr/bin/time -f %M`, over the triangle count; docs/reliability.md).

/// A subdivision surface's bytes a triangle: a Catmull–Clark cube at level
/// 9 took 203 (3,145,728 triangles, 640 MB), a Loop cube at level 9, 166.
pub const SUBDIVISION: u64 = 210;
/// A Menger sponge's: depth 5 took 124 (13,062,144 triangles, 1.62 GB).
pub const MENGER: u64 = 125;
/// A fractal terrain's: 11 levels took 139 (8,388,608 triangles, 1.17 GB).
pub const TERRAIN: u64 = 140;

/// That `triangles` (what `what` makes: "levels 10", "depth 5") at `each`
/// bytes a triangle fit in [`BYTES`].
///
/// # Errors
/// Past the budget: what it would take, and the option that lifts it.
pub fn check(
    shape: &'static str,
    what: &str,
    triangles: u128,
    each: u64,
) -> Result<(), ShapeError> {
    let bytes = triangles.saturating_mul(u128::from(each));
    let limit = BYTES.get();
    if bytes > u128::from(limit) {
        let need = u64::try_from(bytes).unwrap_or(u64::MAX);
        return Err(ShapeError::Invalid {
            shape,
            reason: format!(
                "{what} makes {triangles} triangles, about {:.1} GB refined ({each} bytes a triangle), past the budget of {:.1} GB; pass --max-refine-bytes {need} to refine it anyway",
                bytes as f64 / 1e9,
                limit as f64 / 1e9
            ),
        });
    }
    Ok(())
}
