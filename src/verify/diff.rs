//! `ulpray diff`: every method and Embree (default and robust) on the same
//! rays, each answer classified against the exact one; the tally
//! ([`DiffTally`]) and the rays on which some answer disagrees.

use crate::embree::{Device, EmbreeScene, SceneConfig};
use crate::geometry::Ray;
use crate::interaction::ShapeId;
use crate::method::Method;
use crate::scene::Scene;
use crate::shard::{DiffTally, Shard};

use super::judge::{judge_ray, Answer, Limits, Wrong};
use super::scene_reference;

/// One answer as `diff` compares them: the primitive's index in the scene,
/// its shape id, the triangle (0 for a shape that has none), and `t`;
/// `None` for a miss.
pub type DiffAnswer = Option<(usize, ShapeId, u32, f32)>;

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

/// The column of `diff`'s table that `judge`'s verdict `wrong` on one
/// answer falls in ([`super::judge::judge_ray`], the crate's one
/// classification): a false hit or miss is `hit/miss`, another shape or
/// triangle (not one the ray crosses at the same exact `t`) is
/// `primitive`, a `t` beyond the ulps is `t`; `None` where it is right.
#[must_use]
pub fn column(wrong: &[Wrong]) -> Option<Disagreement> {
    let has = |k: &[Wrong]| wrong.iter().any(|w| k.contains(w));
    if has(&[Wrong::FalseHit, Wrong::FalseMiss]) {
        Some(Disagreement::HitMiss)
    } else if has(&[Wrong::Shape, Wrong::Prim]) {
        Some(Disagreement::Primitive)
    } else if has(&[Wrong::T]) {
        Some(Disagreement::T)
    } else {
        None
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
        Some(h.map(|(i, h)| (i, h.dg.shape, h.dg.prim, h.t)))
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
    // t alone, as diff has always judged: no point or normal is compared
    let limits = Limits {
        ulps,
        angle: std::f64::consts::PI,
    };
    for r in rays {
        let Ok(exact) = scene_reference(scene, r) else {
            undecided += 1;
            continue;
        };
        let got: Vec<Option<DiffAnswer>> = (0..names.len()).map(|k| answer(k, r)).collect();
        let verdict = |g: &DiffAnswer| {
            let a = g.map_or_else(Answer::default, |(_, s, p, t)| Answer {
                hit: true,
                t: Some(t),
                shape: Some(s.0),
                prim: Some(p),
                ..Answer::default()
            });
            column(&judge_ray(scene, r, exact.as_ref(), &a, limits).0)
        };
        let verdicts: Vec<Option<Option<Disagreement>>> =
            got.iter().map(|g| g.as_ref().map(verdict)).collect();
        let mut any = false;
        for (k, v) in verdicts.iter().enumerate() {
            match v {
                None => counts[k][3] += 1,
                Some(Some(d)) => {
                    counts[k][*d as usize] += 1;
                    any = true;
                }
                Some(None) => {}
            }
        }
        // our default path against Embree, where Embree answered: a ray
        // where they differ in hit or primitive, but for a tie that both
        // are right on (two triangles at a shared edge)
        let key = |a: &Option<DiffAnswer>| a.map(|a| a.map(|(i, _, p, _)| (i, p)));
        let right = |k: usize| {
            !matches!(
                verdicts[k],
                Some(Some(Disagreement::HitMiss | Disagreement::Primitive))
            )
        };
        let embree_k = Method::ALL.len();
        if let (Some(o), Some(e)) = (key(&got[ours]), key(&got[embree_k])) {
            if o != e && !(right(ours) && right(embree_k)) {
                pair_differ += 1;
                match (right(ours), right(embree_k)) {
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

    /// judge's kinds fall in diff's columns, the gravest first.
    #[test]
    fn judges_kinds_fall_in_diffs_columns() {
        assert_eq!(column(&[]), None);
        assert_eq!(column(&[Wrong::FalseHit]), Some(Disagreement::HitMiss));
        assert_eq!(column(&[Wrong::FalseMiss]), Some(Disagreement::HitMiss));
        assert_eq!(column(&[Wrong::Shape]), Some(Disagreement::Primitive));
        assert_eq!(
            column(&[Wrong::T, Wrong::Prim]),
            Some(Disagreement::Primitive)
        );
        assert_eq!(column(&[Wrong::T]), Some(Disagreement::T));
        // diff compares no point or normal: they count in no column
        assert_eq!(column(&[Wrong::P, Wrong::N]), None);
    }
}
