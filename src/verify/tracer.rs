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
/// whose world box the ray may meet tested, no BVH: nothing of the `f32`
/// path's search is involved; a mesh's triangles are found by the
/// reference's own box tree and a conservative `f64` box test before the
/// exact test), with the primitive's index. Of hits whose `t` rounds to the same
/// `f64`, the one with the smaller shape id.
pub fn scene_reference(scene: &Scene, ray: &Ray) -> Result<Option<(usize, ExactHit)>, VerifyError> {
    let mut best: Option<(usize, ExactHit)> = None;
    for (i, p) in scene.primitives.iter().enumerate() {
        if !crate::exact::may_reach(p.shape.as_ref(), ray) {
            continue;
        }
        let Some(h) = shape_reference(p.shape.as_ref(), ray)? else {
            continue;
        };
        if best.as_ref().is_none_or(|(_, b)| h.t64 < b.t64) {
            best = Some((i, h));
        }
    }
    Ok(best)
}

/// The reference's error on ray `i`, at the directive of the shape it came
/// from (the first primitive whose reference answer errs on the ray).
#[cfg(feature = "embree")]
fn reference_error(scene: &Scene, ray: &Ray, i: usize, e: &VerifyError) -> String {
    let msg = format!("ray {i}: {e}");
    let failing = (0..scene.primitives.len())
        .find(|&k| shape_reference(scene.primitives[k].shape.as_ref(), ray).is_err());
    match failing {
        Some(k) => {
            let name = scene.primitives[k].shape.name();
            scene
                .error_at(k, format!("Shape \"{name}\": {msg}"))
                .to_string()
        }
        None => msg,
    }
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
                && crate::exact::may_reach(s, ray)
                && hit().unwrap_or_else(|_| {
                    self.undecided.fetch_add(1, Ordering::Relaxed);
                    false
                })
        })
    }
}

/// The rows of `ulpray trace` for `rays[range]`, each answered by `backend`
/// (through `embree` for an Embree flavour): the trace contract's output
/// rows, numbered by their index in `rays`, each ended by a newline.
#[cfg(feature = "embree")]
#[derive(Debug, Default)]
pub struct TraceRows {
    /// The rows.
    pub text: String,
    /// The rays Embree refused (outside its range), by index, with why:
    /// their rows have an empty `hit` field.
    pub refused: Vec<(usize, String)>,
}

#[cfg(feature = "embree")]
impl TraceRows {
    /// `ulpray trace`'s whole output for these rows: the shard's comment
    /// line when `range` is one block of the rays file's `rays`, the
    /// header, the rows.
    #[must_use]
    pub fn output(
        &self,
        shard: crate::shard::Shard,
        range: &std::ops::Range<usize>,
        rays: &[Ray],
    ) -> String {
        let mut out = String::with_capacity(self.text.len() + 128);
        if !shard.is_all() {
            let fingerprint = crate::shard::rays_fingerprint(rays);
            out.push_str(&crate::shard::shard_comment(
                shard,
                range,
                rays.len(),
                fingerprint,
            ));
            out.push('\n');
        }
        out.push_str(crate::trace::OUT_HEADER);
        out.push('\n');
        out.push_str(&self.text);
        out
    }
}

/// Renders `scene` as `opts` asks with rays answered by `backend`: an
/// `f32` method's (`opts.method`), the reference's, or Embree's through
/// `embree` (the scene given to it, for an Embree flavour). With the count
/// of rays the reference could not decide (answered as misses).
#[cfg(feature = "embree")]
#[must_use]
pub fn render_by(
    scene: &Scene,
    backend: crate::backend::Backend,
    embree: Option<&crate::embree::EmbreeScene<'_>>,
    opts: &crate::render::Options,
    progress: Option<&std::sync::atomic::AtomicUsize>,
) -> (crate::render::Image, crate::render::Stats, usize) {
    use crate::backend::Backend;
    let reference = ReferenceTracer::new(scene);
    let (image, stats) = match (embree, backend) {
        (Some(e), _) => crate::render::render_with(scene, e, opts, progress),
        (None, Backend::Reference) => crate::render::render_with(scene, &reference, opts, progress),
        (None, _) => crate::render::render(scene, opts, progress),
    };
    let undecided = reference
        .undecided
        .load(std::sync::atomic::Ordering::Relaxed);
    (image, stats, undecided)
}

/// Traces `rays[range]` through `scene` by `backend` ([`TraceRows`]);
/// `embree` is the scene given to Embree, for an Embree flavour (`None`
/// there: every row a miss).
///
/// # Errors
/// A ray the reference cannot decide, for [`crate::backend::Backend::Reference`].
#[cfg(feature = "embree")]
pub fn trace_rows(
    scene: &Scene,
    backend: crate::backend::Backend,
    embree: Option<&crate::embree::EmbreeScene<'_>>,
    rays: &[Ray],
    range: std::ops::Range<usize>,
) -> Result<TraceRows, String> {
    use crate::backend::Backend;
    use crate::trace::{format_row, format_unavailable};
    let mut out = TraceRows {
        text: String::with_capacity(64 * range.len()),
        refused: Vec::new(),
    };
    for (i, r) in rays.iter().enumerate().skip(range.start).take(range.len()) {
        let row = match backend {
            Backend::F32(m) => {
                let hit = scene.intersect(r, m);
                format_row(i, hit.as_ref().map(|(_, h)| (h, h.dg.prim)))
            }
            Backend::Reference => {
                let hit =
                    scene_reference(scene, r).map_err(|e| reference_error(scene, r, i, &e))?;
                format_row(i, hit.as_ref().map(|(_, e)| (&e.hit, e.hit.dg.prim)))
            }
            Backend::Embree(_) => match embree.map(|e| e.intersect(r)) {
                Some(Err(e)) => {
                    out.refused.push((i, e.to_string()));
                    format_unavailable(i)
                }
                Some(Ok(hit)) => format_row(i, hit.as_ref().map(|(_, h)| (h, h.dg.prim))),
                None => format_row(i, None),
            },
        };
        out.text.push_str(&row);
        out.text.push('\n');
    }
    Ok(out)
}
