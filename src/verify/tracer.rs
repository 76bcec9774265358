//! The reference over a whole scene: the nearest exact hit among its
//! primitives, and a [`Tracer`] that renders with it.

use std::sync::atomic::{AtomicUsize, Ordering};

use ulpray_reference::Answer;

use crate::exact::{answer_hit, shape_occluded, shape_reference, ExactHit, VerifyError};
use crate::geometry::Ray;
use crate::interaction::Hit;
use crate::render::Tracer;
use crate::scene::Scene;
use crate::shape::ShapeId;

/// The nearest reference hit over every primitive of the scene (each shape
/// tested, no BVH: nothing of the `f32` path is involved; a mesh's
/// triangles are filtered by a conservative `f64` box test before the exact
/// test), with the primitive's index. Of hits whose `t` rounds to the same
/// `f64`, the one with the smaller shape id.
pub fn scene_reference(scene: &Scene, ray: &Ray) -> Result<Option<(usize, ExactHit)>, VerifyError> {
    let mut best: Option<(usize, ExactHit)> = None;
    for (i, p) in scene.primitives.iter().enumerate() {
        let Some(h) = shape_reference(p.shape.as_ref(), ray)? else {
            continue;
        };
        if best.as_ref().is_none_or(|(_, b)| h.t64 < b.t64) {
            best = Some((i, h));
        }
    }
    Ok(best)
}

/// A reference answer as a [`Hit`]: `t`, `p`, `n`, `(u, v)` correctly rounded
/// to `f32`; the derivatives, which the reference does not compute, are zero.
#[must_use]
pub fn reference_hit(scene: &Scene, prim: usize, answer: &Answer) -> Option<Hit> {
    answer_hit(scene.primitives.get(prim)?.shape.id(), answer)
}

/// Renders with the reference answering every camera and shadow ray (each
/// shape tested, no BVH): for small renders. Rays it cannot decide count as
/// misses and are counted in `undecided`.
#[derive(Debug)]
pub struct ReferenceTracer<'a> {
    /// The scene.
    pub scene: &'a Scene,
    /// Rays the reference could not decide.
    pub undecided: AtomicUsize,
}

impl<'a> ReferenceTracer<'a> {
    /// A tracer over `scene`.
    #[must_use]
    pub fn new(scene: &'a Scene) -> Self {
        Self {
            scene,
            undecided: AtomicUsize::new(0),
        }
    }
}

impl Tracer for ReferenceTracer<'_> {
    fn intersect(&self, ray: &Ray) -> Option<(usize, Hit)> {
        match scene_reference(self.scene, ray) {
            Ok(Some((i, e))) => Some((i, e.hit)),
            Ok(None) => None,
            Err(_) => {
                self.undecided.fetch_add(1, Ordering::Relaxed);
                None
            }
        }
    }

    fn occluded(&self, ray: &Ray, skip: ShapeId) -> bool {
        self.scene.primitives.iter().any(|p| {
            let s = p.shape.as_ref();
            let hit = || shape_occluded(s, ray);
            s.id() != skip
                && hit().unwrap_or_else(|_| {
                    self.undecided.fetch_add(1, Ordering::Relaxed);
                    false
                })
        })
    }
}
