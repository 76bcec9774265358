//! Subdivision surfaces: the topology they are built on, and each scheme in
//! its own file. Each refines into a triangle mesh ([`MeshData`](crate::shapes::MeshData)),
//! so every mesh path (the BVH, Embree's triangles, the exact triangle
//! answers) traces it with nothing written for it.

pub mod butterfly;
pub mod catmull_clark;
#[cfg(feature = "reference")]
pub mod certified;
#[cfg(feature = "reference")]
pub mod exact;
mod level;
mod loop_scheme;
pub mod topology;

pub use catmull_clark::{CatmullClark, PolyMesh};
pub use level::Level;
pub use loop_scheme::{BoundaryLimit, LoopBeta, LoopSubdiv, Scheme, MAX_LEVELS};

use std::sync::OnceLock;

use crate::params::{ParamSet, SceneError};
use crate::shapes::ShapeSite;

/// The level a subdivision surface is refined at when `levels` is
/// `"auto"` (an extension): chosen once, from the camera, before the first
/// refinement (see [`crate::scene::Scene::choose_levels`]); until then, and
/// for a scene with no camera, the fixed level.
#[derive(Debug, Default)]
pub struct LevelOfDetail {
    cap: Option<u32>,
    chosen: OnceLock<u32>,
}

/// The most triangles a subdivision surface may refine into (2²⁶, about 6 GB
/// with its BVH at 88 bytes a triangle): more levels are an error at the
/// directive, not an allocation that aborts the process.
pub const MAX_TRIANGLES: u64 = 1 << 26;

/// Checks that `triangles` (what `levels` make) is within [`MAX_TRIANGLES`]
/// and the refinement budget ([`crate::shapes::refined::budget`]).
pub(crate) fn check_size(
    shape: &'static str,
    triangles: u128,
    levels: u32,
) -> Result<(), crate::shapes::ShapeError> {
    if triangles > u128::from(MAX_TRIANGLES) {
        return Err(crate::shapes::ShapeError::Invalid {
            shape,
            reason: format!("{levels} levels make {triangles} triangles: at most {MAX_TRIANGLES}"),
        });
    }
    crate::shapes::refined::budget::check(
        shape,
        &format!("levels {levels}"),
        triangles,
        crate::shapes::refined::budget::SUBDIVISION,
    )
}

/// The most levels `"auto"` chooses, unless `"integer maxlevels"` says.
pub const AUTO_CAP: u32 = 4;

impl LevelOfDetail {
    /// A fixed level (no choice to make).
    #[must_use]
    pub fn fixed() -> LevelOfDetail {
        LevelOfDetail::default()
    }

    /// Chosen from the camera, at most `cap`.
    #[must_use]
    pub fn auto(cap: u32) -> LevelOfDetail {
        LevelOfDetail {
            cap: Some(cap),
            chosen: OnceLock::new(),
        }
    }

    /// The cap, when the level is chosen from the camera.
    #[must_use]
    pub fn cap(&self) -> Option<u32> {
        self.cap
    }

    /// Chooses `level` (capped), the first time; returns the level in force.
    pub fn choose(&self, level: u32) -> u32 {
        let cap = self.cap.unwrap_or(level);
        *self.chosen.get_or_init(|| level.min(cap))
    }

    /// The level to refine at: the chosen one, else `fixed`.
    #[must_use]
    pub fn effective(&self, fixed: u32) -> u32 {
        self.chosen.get().copied().unwrap_or(fixed)
    }
}

/// Each triangle split in four by its edges' new vertices (`vertex_of(a, b)`
/// for the edge from `a` to `b`): the corners' triangles in corner order,
/// then the middle one — the numbering the exact reference follows too.
pub(crate) fn split_faces(
    faces: &[[u32; 3]],
    vertex_of: impl Fn(u32, u32) -> u32,
) -> Vec<[u32; 3]> {
    let mut out = Vec::with_capacity(4 * faces.len());
    for t in faces {
        let (e01, e12, e20) = (
            vertex_of(t[0], t[1]),
            vertex_of(t[1], t[2]),
            vertex_of(t[2], t[0]),
        );
        out.push([t[0], e01, e20]);
        out.push([t[1], e12, e01]);
        out.push([t[2], e20, e12]);
        out.push([e01, e12, e20]);
    }
    out
}

/// The level at which the longest control edge, `longest` pixels on the
/// image at level 0, is under a pixel: each level halves the edges, so
/// `⌈log₂ longest⌉` (0 for an edge already under a pixel).
#[must_use]
pub fn level_for(longest: f32) -> u32 {
    if !(longest > 1.0) {
        return 0;
    }
    (longest.log2().ceil() as u32).min(MAX_LEVELS)
}

/// The level at which detail `longest` pixels on the image at level 0, and
/// `ratio` times smaller each level, is under a pixel: `⌈log_ratio
/// longest⌉` (0 for detail already under a pixel), at most 31.
#[must_use]
pub fn level_for_ratio(longest: f32, ratio: f32) -> u32 {
    if !(longest > 1.0) || !(ratio > 1.0) {
        return 0;
    }
    let mut level = 0;
    let mut size = f64::from(longest);
    while size > 1.0 && level < 31 {
        size /= f64::from(ratio);
        level += 1;
    }
    level
}

/// A subdivision surface's `levels` (falling back to `nlevels` for
/// pbrt-v3's Loop surfaces), default 3: an integer, or `"auto"` with
/// `"integer maxlevels"` (default [`AUTO_CAP`]) as its cap, in which case the
/// integer returned is the level used without a camera (3).
pub(crate) fn levels_param(
    set: &ParamSet,
    site: &ShapeSite,
    names: &[&str],
) -> Result<(u32, LevelOfDetail), SceneError> {
    level_param(
        set,
        site,
        names,
        LevelLimits {
            cap_name: "maxlevels",
            default: 3,
            auto_cap: AUTO_CAP,
            max: MAX_LEVELS,
        },
    )
}

/// The defaults and bounds of a level parameter ([`level_param`]).
#[derive(Clone, Copy, Debug)]
pub(crate) struct LevelLimits {
    /// The parameter that caps `"auto"`.
    pub cap_name: &'static str,
    /// The level when none is given, and without a camera under `"auto"`
    /// (at most the cap).
    pub default: u32,
    /// The cap of `"auto"` when `cap_name` is not given.
    pub auto_cap: u32,
    /// The largest cap allowed.
    pub max: u32,
}

/// A refinement level parameter, the first of `names` given: an integer, or
/// `"auto"` (chosen from the camera, see [`LevelOfDetail`]) capped by the
/// integer parameter `limits.cap_name`. Returns the level used without a
/// choice, and how it is chosen.
pub(crate) fn level_param(
    set: &ParamSet,
    site: &ShapeSite,
    names: &[&str],
    limits: LevelLimits,
) -> Result<(u32, LevelOfDetail), SceneError> {
    let shape = site.name;
    let err = |name: &str, msg: String| {
        SceneError::at(
            set.loc_of(name).unwrap_or(site.loc),
            format!("Shape \"{shape}\": {msg}"),
        )
    };
    let Some(&name) = names
        .iter()
        .find(|n| set.params.iter().any(|p| p.name == **n))
    else {
        return Ok((limits.default, LevelOfDetail::fixed()));
    };
    let is_string = set
        .params
        .iter()
        .rev()
        .find(|p| p.name == name)
        .is_some_and(|p| p.ty == "string");
    if is_string {
        return match set.string(name)?.as_deref() {
            Some("auto") => {
                let cap_name = limits.cap_name;
                let cap = set.int(cap_name, i64::from(limits.auto_cap))?;
                let cap = u32::try_from(cap)
                    .ok()
                    .filter(|c| *c <= limits.max)
                    .ok_or_else(|| {
                        err(
                            cap_name,
                            format!("\"{cap_name}\" is {cap}: 0 to {}", limits.max),
                        )
                    })?;
                Ok((limits.default.min(cap), LevelOfDetail::auto(cap)))
            }
            other => Err(err(
                name,
                format!(
                    "\"{name}\" is \"{}\": an integer or \"auto\"",
                    other.unwrap_or("")
                ),
            )),
        };
    }
    let l = set.int(name, i64::from(limits.default))?;
    let l = u32::try_from(l).map_err(|_| err(name, format!("\"{name}\" is {l}")))?;
    Ok((l, LevelOfDetail::fixed()))
}

/// The control faces whose vertices all lie on one line, decided exactly
/// (`numeric::expansion::collinear` over the fan from each face's first
/// vertex): faces of zero area, at every scale. A face the subdivision
/// smooths into its neighbours may still give area to the surface there;
/// a surface all of whose faces are degenerate lies on lines and shows
/// nothing.
pub(crate) fn degenerate_faces<'a>(
    faces: impl IntoIterator<Item = &'a [u32]>,
    p: &[glam::Vec3],
) -> Vec<usize> {
    let at = |i: u32| p.get(i as usize).copied().unwrap_or(glam::Vec3::ZERO);
    faces
        .into_iter()
        .enumerate()
        .filter(|(_, f)| {
            f.windows(2)
                .skip(1)
                .all(|w| crate::numeric::expansion::collinear(at(f[0]), at(w[0]), at(w[1])))
        })
        .map(|(k, _)| k)
        .collect()
}

/// The note for a subdivision surface's degenerate control faces, if any.
pub(crate) fn note_degenerate(
    site: &mut crate::shapes::ShapeSite,
    shape: &str,
    degenerate: &[usize],
    faces: usize,
) {
    let Some(first) = degenerate.first() else {
        return;
    };
    let what = if degenerate.len() == faces {
        format!(
            "every control face of Shape \"{shape}\" is degenerate (zero-area: its vertices lie on one line), so the surface has no area and shows nothing"
        )
    } else {
        format!(
            "{} degenerate (zero-area: vertices on one line) control face(s) of Shape \"{shape}\", the first is face {first}",
            degenerate.len()
        )
    };
    site.ignore(what, site.loc);
}
