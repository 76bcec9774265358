//! `ulpray diff`: every method and Embree (default and robust) on the same
//! rays, each answer classified against the exact one; the tally
//! ([`DiffTally`]) and the rays on which some answer disagrees.

use crate::embree::{Device, EmbreeScene, SceneConfig};
use crate::geometry::Ray;
use crate::interaction::ShapeId;
use crate::method::Method;
use crate::scene::Scene;
use crate::shard::{DiffTally, Shard};

use super::{scene_reference, ulp_f32};

/// One answer as `diff` compares them: the primitive's index in the scene,
/// the triangle (0 for a shape that has none), and `t`; `None` for a miss.
pub type DiffAnswer = Option<(usize, u32, f32)>;

/// How an answer differs from the exact one, in the order `diff` counts
/// them (the index of its column).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Disagreement {
    /// One says hit, the other miss.
    HitMiss = 0,
    /// Both hit, another primitive or triangle.
    Primitive = 1,
    /// The same primitive, `t` more than the allowed ulps from the exact `t`.
    T = 2,
}

/// How `got` differs from `exact` (the exact primitive, triangle and `t` in
/// `f64`), with a `t` allowed `ulps` ulps of `f32` at the exact `t`;
/// `None` where they agree.
#[must_use]
pub fn classify(
    got: DiffAnswer,
    exact: Option<(usize, u32, f64)>,
    ulps: f64,
) -> Option<Disagreement> {
    match (got, exact) {
        (None, None) => None,
        (Some(_), None) | (None, Some(_)) => Some(Disagreement::HitMiss),
        (Some((i, p, t)), Some((j, q, te))) => {
            if (i, p) != (j, q) {
                Some(Disagreement::Primitive)
            } else if (f64::from(t) - te).abs() > ulps * ulp_f32(te) {
                Some(Disagreement::T)
            } else {
                None
            }
        }
    }
}

/// A diff over some rays: the tally and the rays on which some method or
/// Embree disagrees with the exact answer, and the shapes Embree could not
/// be given (its id, name and why), which it leaves out.
#[derive(Debug)]
pub struct DiffRun {
    /// The counts `diff` prints.
    pub tally: DiffTally,
    /// The rays with a disagreement, in their order.
    pub disagreeing: Vec<Ray>,
    /// What Embree could not represent: the shape's id, its name, why.
    pub embree_unsupported: Vec<(ShapeId, &'static str, String)>,
    /// Seconds spent answering and judging the rays (Embree's builds left
    /// out).
    pub seconds: f64,
}

/// The rays `ulpray diff` judges: those of the rays file `rays`, else the
/// scene camera's, one through each pixel centre of a `res` film, an
/// image checked against `max_pixels` before any ray is made.
///
/// # Errors
/// The rays file's error (positioned), or an image past `max_pixels`.
pub fn rays_for(
    scene: &Scene,
    rays: Option<&std::path::Path>,
    res: (u32, u32),
    max_pixels: u64,
) -> Result<Vec<Ray>, String> {
    if let Some(p) = rays {
        return Ok(crate::trace::read_rays_file(p)?
            .into_iter()
            .map(|(_, r)| r)
            .collect());
    }
    crate::render::check_pixels(res.0, res.1, max_pixels)?;
    let mut film = scene.film.clone();
    (film.xres, film.yres) = res;
    Ok(crate::render::Camera::new(&scene.camera.unwrap_or_default(), &film).pixel_centre_rays())
}

/// Every method of [`Method::ALL`], then Embree and Embree's robust mode, on
/// each of `rays`, judged by the exact answer ([`scene_reference`]; a ray it
/// cannot decide is counted as undecided and not compared). `shard` says
/// which part of how many rays these are, for the tally. Errors: Embree's
/// device or scene could not be made.
pub fn diff(
    scene: &Scene,
    rays: &[Ray],
    ulps: f64,
    shard: Option<(Shard, usize)>,
) -> Result<DiffRun, String> {
    let device = Device::new().map_err(|e| e.to_string())?;
    let embree = |robust: bool| {
        let config = SceneConfig {
            robust,
            ..SceneConfig::default()
        };
        EmbreeScene::new(scene, &device, config).map_err(|e| e.to_string())
    };
    let (plain, robust) = (embree(false)?, embree(true)?);
    let embree_unsupported = plain.unsupported.clone();
    let mut names: Vec<String> = Method::ALL.iter().map(|m| m.name().to_string()).collect();
    names.push("embree".into());
    names.push("embree-robust".into());
    // `None`: Embree refused the ray (outside its range)
    let answer = |k: usize, r: &Ray| -> Option<DiffAnswer> {
        let h = if k < Method::ALL.len() {
            scene.intersect(r, Method::ALL[k])
        } else if k == Method::ALL.len() {
            plain.intersect(r).ok()?
        } else {
            robust.intersect(r).ok()?
        };
        Some(h.map(|(i, h)| (i, h.dg.prim, h.t)))
    };
    // our default path (q-form for quadrics, watertight for triangles)
    let ours = Method::ALL
        .iter()
        .position(|m| *m == Method::QForm)
        .unwrap_or(0);
    // per method: hit/miss, different primitive, t beyond the ulps, refused
    let mut counts = vec![[0usize; 4]; names.len()];
    let (mut pair_differ, mut ours_right, mut embree_right, mut neither) = (0, 0, 0, 0);
    let mut disagreeing = Vec::new();
    let mut undecided = 0;
    let t0 = std::time::Instant::now();
    for r in rays {
        let exact = match scene_reference(scene, r) {
            Ok(e) => e.map(|(i, h)| (i, h.hit.dg.prim, h.t64)),
            Err(_) => {
                undecided += 1;
                continue;
            }
        };
        let got: Vec<Option<DiffAnswer>> = (0..names.len()).map(|k| answer(k, r)).collect();
        let mut any = false;
        for (k, g) in got.iter().enumerate() {
            match g {
                None => counts[k][3] += 1,
                Some(g) => {
                    if let Some(d) = classify(*g, exact, ulps) {
                        counts[k][d as usize] += 1;
                        any = true;
                    }
                }
            }
        }
        // our default path against Embree, where Embree answered
        let key = |a: &Option<DiffAnswer>| a.map(|a| a.map(|(i, p, _)| (i, p)));
        let ex = exact.map(|(i, p, _)| (i, p));
        if let (Some(o), Some(e)) = (key(&got[ours]), key(&got[Method::ALL.len()])) {
            if o != e {
                pair_differ += 1;
                match (o == ex, e == ex) {
                    (true, _) => ours_right += 1,
                    (_, true) => embree_right += 1,
                    _ => neither += 1,
                }
            }
        }
        if any {
            disagreeing.push(*r);
        }
    }
    Ok(DiffRun {
        tally: DiffTally {
            shard,
            // the caller knows the whole rays file
            rays_file: None,
            rays: rays.len(),
            undecided,
            ulps,
            methods: names.into_iter().zip(counts).collect(),
            pair_differ,
            ours_right,
            embree_right,
            neither,
        },
        disagreeing,
        embree_unsupported,
        seconds: t0.elapsed().as_secs_f64(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each kind of disagreement, and the ulps at the exact `t`: 4 is within
    /// one ulp of 4 (2⁻²¹) when one is allowed, not when half is.
    #[test]
    fn answers_are_classified_against_the_exact_one() {
        let ulp4 = f64::from(4.0f32.next_up() - 4.0);
        assert_eq!(classify(None, None, 0.5), None);
        assert_eq!(
            classify(Some((0, 0, 4.0)), None, 0.5),
            Some(Disagreement::HitMiss)
        );
        assert_eq!(
            classify(None, Some((0, 0, 4.0)), 0.5),
            Some(Disagreement::HitMiss)
        );
        assert_eq!(
            classify(Some((0, 1, 4.0)), Some((0, 2, 4.0)), 0.5),
            Some(Disagreement::Primitive)
        );
        assert_eq!(
            classify(Some((1, 0, 4.0)), Some((0, 0, 4.0)), 0.5),
            Some(Disagreement::Primitive)
        );
        let next = 4.0f32.next_up();
        assert_eq!(classify(Some((0, 0, next)), Some((0, 0, 4.0)), 1.0), None);
        assert_eq!(
            classify(Some((0, 0, next)), Some((0, 0, 4.0)), 0.5),
            Some(Disagreement::T)
        );
        assert_eq!(
            classify(Some((0, 0, 4.0)), Some((0, 0, 4.0 + ulp4 / 4.0)), 0.5),
            None
        );
    }
}
