//! The memory a refinement may take, checked from a shape's parameters
//! before it refines: a subdivision surface's levels, a Menger sponge's
//! depth and a fractal terrain's levels each say how many triangles they
//! make, and each triangle takes about the bytes measured for its family
//! ([`SUBDIVISION`], [`MENGER`], [`TERRAIN`]) at the peak of a run. Past the budget (2 GB by
//! default, [`set_budget`] to change it: `ulpray --max-refine-bytes`), the
//! shape is an error that says what it would take and how to lift the
//! limit, before any work. A NURBS surface diced to a chord tolerance
//! cannot say its triangles before it searches: its search has a budget of
//! work instead ([`work_budget`]), checked before each refinement of the
//! dicing.

use std::sync::atomic::{AtomicU64, Ordering};

use crate::shapes::ShapeError;

/// The default budget: 2·10⁹ bytes.
pub const DEFAULT_BUDGET: u64 = 2_000_000_000;

static BUDGET: AtomicU64 = AtomicU64::new(DEFAULT_BUDGET);

/// The bytes a refinement may take, for the whole process.
#[must_use]
pub fn budget() -> u64 {
    BUDGET.load(Ordering::Relaxed)
}

/// Sets [`budget`] for the whole process (the command line's
/// `--max-refine-bytes`).
pub fn set_budget(bytes: u64) {
    BUDGET.store(bytes, Ordering::Relaxed);
}

/// The default work budget of a NURBS surface's chord search
/// ([`work_budget`]): `2·10⁹` basis products.
pub const DEFAULT_WORK: u64 = 2_000_000_000;

static WORK: AtomicU64 = AtomicU64::new(DEFAULT_WORK);

/// The most basis products a NURBS surface's chord search may make, for
/// the whole process (each surface evaluation counted as `uorder × vorder`
/// products). The default took 10 s at order 16 on the 2-core AMD EPYC (a
/// product 4.8 ns; 9.2 ns at order 3).
#[must_use]
pub fn work_budget() -> u64 {
    WORK.load(Ordering::Relaxed)
}

/// Sets [`work_budget`] for the whole process (the command line's
/// `--max-refine-work`).
pub fn set_work_budget(products: u64) {
    WORK.store(products, Ordering::Relaxed);
}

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
/// bytes a triangle fit in [`budget`].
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
    let limit = budget();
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
