//! pbrt-v3 scene files: lexer, parameter lists, the directive state machine,
//! and the [`Scene`] they build (primitives in a BVH, lights, camera, film).
//!
//! The whole pbrt-v3 grammar is read. What this project uses is used; every
//! other directive, parameter and shape type is listed once in [`Notes`], by
//! name and first position, so that nothing is dropped silently.

mod lexer;
mod params;
mod parser;
#[cfg(feature = "ply")]
mod ply;

use std::collections::BTreeMap;
use std::fmt;

use glam::Vec3;

pub use lexer::{lex, Tok, Token};
pub use params::{Param, ParamSet, Value};
pub use parser::{parse_file, parse_source};

use crate::accel::{BuildItem, Bvh};
use crate::geometry::{Ray, Transform};
use crate::interaction::Hit;
use crate::method::Method;
use crate::shape::{Primitive, ShapeId};

/// A position in a scene file: the file's index in [`Scene::files`], 1-based
/// line and column.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct Loc {
    /// Index into the list of files read.
    pub file: usize,
    /// 1-based line.
    pub line: u32,
    /// 1-based column (in characters).
    pub col: u32,
}

/// A scene that cannot be read: a message with `file:line:column` when it
/// has a position.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneError {
    /// The file's path, once known.
    pub path: Option<String>,
    /// Where, if anywhere.
    pub loc: Option<Loc>,
    /// What is wrong.
    pub msg: String,
}

impl SceneError {
    /// An error at a position.
    pub fn at(loc: Loc, msg: impl Into<String>) -> SceneError {
        SceneError {
            path: None,
            loc: Some(loc),
            msg: msg.into(),
        }
    }

    /// An error with no position (a file that cannot be opened).
    pub fn plain(msg: impl Into<String>) -> SceneError {
        SceneError {
            path: None,
            loc: None,
            msg: msg.into(),
        }
    }
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (self.loc, &self.path) {
            (Some(l), Some(p)) => write!(f, "{p}:{}:{}: {}", l.line, l.col, self.msg),
            (Some(l), None) => write!(f, "{}:{}: {}", l.line, l.col, self.msg),
            _ => f.write_str(&self.msg),
        }
    }
}

impl std::error::Error for SceneError {}

/// What a scene asked for that was not used.
#[derive(Clone, Debug, Default)]
pub struct Notes {
    /// Ignored things, once each, with their first position and count.
    pub ignored: BTreeMap<String, (Loc, usize)>,
    /// Shapes not rendered: type, position, reason, in file order.
    pub skipped: Vec<(String, Loc, &'static str)>,
}

impl Notes {
    /// Records an ignored thing (counted, listed once).
    pub fn ignore(&mut self, what: String, loc: Loc) {
        self.ignored.entry(what).or_insert((loc, 0)).1 += 1;
    }

    /// Records a shape that is not rendered.
    pub fn skip(&mut self, ty: &str, loc: Loc, why: &'static str) {
        self.skipped.push((ty.to_string(), loc, why));
    }

    /// The notes as lines for a terminal, with `files` naming positions.
    #[must_use]
    pub fn lines(&self, files: &[String]) -> Vec<String> {
        let at = |l: &Loc| {
            let f = files.get(l.file).map(String::as_str).unwrap_or("?");
            format!("{f}:{}:{}", l.line, l.col)
        };
        let mut out = Vec::new();
        for (what, (loc, n)) in &self.ignored {
            let times = if *n > 1 {
                format!(" ({n} times)")
            } else {
                String::new()
            };
            out.push(format!("ignored: {what} at {}{times}", at(loc)));
        }
        for (ty, loc, why) in &self.skipped {
            out.push(format!("skipped: Shape \"{ty}\" at {}: {why}", at(loc)));
        }
        out
    }
}

/// The camera of the scene (pbrt-v3's perspective camera).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraDesc {
    /// The transform in effect at `Camera`: world to camera space.
    pub world_to_camera: Transform,
    /// Field of view in degrees, across the shorter image axis.
    pub fov: f32,
    /// `[xmin, xmax, ymin, ymax]` of the screen window, if given.
    pub screen_window: Option<[f32; 4]>,
    /// The frame aspect ratio, if given (else from the resolution).
    pub frame_aspect: Option<f32>,
}

impl Default for CameraDesc {
    fn default() -> Self {
        Self {
            world_to_camera: Transform::IDENTITY,
            fov: 90.0,
            screen_window: None,
            frame_aspect: None,
        }
    }
}

/// The film: resolution and file name.
#[derive(Clone, Debug, PartialEq)]
pub struct FilmDesc {
    /// Width in pixels.
    pub xres: u32,
    /// Height in pixels.
    pub yres: u32,
    /// The file name the scene asks for (its extension is replaced by .png).
    pub filename: Option<String>,
}

impl Default for FilmDesc {
    fn default() -> Self {
        Self {
            xres: 1280,
            yres: 720,
            filename: None,
        }
    }
}

/// A light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Light {
    /// An isotropic point light.
    Point {
        /// Position.
        pos: Vec3,
        /// Radiant intensity.
        intensity: Vec3,
    },
    /// A spotlight with a smooth falloff between two cone angles.
    Spot {
        /// Position.
        pos: Vec3,
        /// Unit direction of the cone's axis.
        dir: Vec3,
        /// Radiant intensity on the axis.
        intensity: Vec3,
        /// Cosine of the full cone angle.
        cos_total: f32,
        /// Cosine of the angle where the falloff starts.
        cos_falloff: f32,
    },
    /// A light infinitely far away.
    Distant {
        /// Unit direction towards the light.
        to_light: Vec3,
        /// Radiance arriving.
        radiance: Vec3,
    },
    /// An area light's shape, treated as a point light at the centre of its
    /// box with the intensity of a sphere of the same area (`L·A/4`). Its own
    /// shape does not shadow it.
    Area {
        /// Position.
        pos: Vec3,
        /// Radiant intensity.
        intensity: Vec3,
        /// The emitting shape.
        shape: ShapeId,
    },
}

/// A loaded scene: primitives in a BVH, lights, camera and film.
#[derive(Debug)]
pub struct Scene {
    /// The primitives, in the order their `Shape` directives appear.
    pub primitives: Vec<Primitive>,
    /// The lights, including area lights as points.
    pub lights: Vec<Light>,
    /// The camera, if the file has one.
    pub camera: Option<CameraDesc>,
    /// The film.
    pub film: FilmDesc,
    /// What was ignored or skipped.
    pub notes: Notes,
    /// The files read, the main file first.
    pub files: Vec<String>,
    /// Whether `WorldEnd` was seen.
    pub world_end: bool,
    bvh: Bvh,
}

impl Scene {
    fn empty() -> Scene {
        Scene {
            primitives: Vec::new(),
            lights: Vec::new(),
            camera: None,
            film: FilmDesc::default(),
            notes: Notes::default(),
            files: Vec::new(),
            world_end: false,
            bvh: Bvh::default(),
        }
    }

    /// A scene made in code from primitives and lights.
    #[must_use]
    pub fn from_parts(
        primitives: Vec<Primitive>,
        lights: Vec<Light>,
        camera: CameraDesc,
        film: FilmDesc,
    ) -> Scene {
        let mut s = Scene::empty();
        s.primitives = primitives;
        s.lights = lights;
        s.camera = Some(camera);
        s.film = film;
        s.world_end = true;
        s.finish();
        s
    }

    /// Wraps refinable shapes for lazy refinement, builds the BVH and turns
    /// emitting primitives into lights.
    fn finish(&mut self) {
        for p in &mut self.primitives {
            if !p.shape.can_intersect() {
                p.shape = std::sync::Arc::new(crate::accel::LazyAggregate::new(p.shape.clone()));
            }
        }
        for p in &self.primitives {
            if let Some(l) = p.emission {
                let s = &p.shape;
                let t = s.common().object_to_world;
                // Area scales with the square of the transform's mean stretch.
                let det = glam::Mat3::from_mat4(*t.matrix()).determinant().abs();
                let area = s.area() * det.cbrt().powi(2);
                self.lights.push(Light::Area {
                    pos: s.world_bound().centroid(),
                    intensity: l * area / 4.0,
                    shape: s.id(),
                });
            }
        }
        let items: Vec<BuildItem> = self
            .primitives
            .iter()
            .map(|p| BuildItem::of(p.shape.as_ref()))
            .collect();
        self.bvh = Bvh::build(&items);
    }

    /// The BVH over the primitives.
    #[must_use]
    pub fn bvh(&self) -> &Bvh {
        &self.bvh
    }

    /// The nearest hit with `0 < t <= ray.tmax`; of hits at the same `t`, the
    /// one with the smaller shape id, so that the answer does not depend on
    /// the BVH's layout. Returns the primitive's index too.
    #[must_use]
    pub fn intersect(&self, ray: &Ray, method: Method) -> Option<(usize, Hit)> {
        let mut best: Option<(usize, Hit)> = None;
        self.bvh.traverse(ray, |i, tmax| {
            // The shape sees the ray's own tmax, not the current best: a method
            // whose acceptance depends on tmax (the interval method rejects a
            // root whose interval reaches past it) then gives the same answer
            // whatever order the BVH visits shapes in. The boxes still cull.
            if let Some(h) = self.primitives[i].shape.intersect(ray, method) {
                let better = match &best {
                    None => true,
                    Some((_, b)) => h.t < b.t || (h.t == b.t && h.dg.shape < b.dg.shape),
                };
                if better {
                    best = Some((i, h));
                }
            }
            Some(best.as_ref().map_or(tmax, |(_, b)| b.t))
        });
        best
    }

    /// Whether anything other than shape `skip` is hit in `(0, ray.tmax]`.
    #[must_use]
    pub fn intersect_p(&self, ray: &Ray, method: Method, skip: ShapeId) -> bool {
        let mut hit = false;
        self.bvh.traverse(ray, |i, tmax| {
            let s = &self.primitives[i].shape;
            if s.id() != skip && s.intersect_p(ray, method) {
                hit = true;
                return None;
            }
            Some(tmax)
        });
        hit
    }

    /// The same answer as [`Scene::intersect`] by testing every primitive,
    /// for checking the BVH.
    #[must_use]
    pub fn intersect_brute_force(&self, ray: &Ray, method: Method) -> Option<(usize, Hit)> {
        let mut best: Option<(usize, Hit)> = None;
        for (i, p) in self.primitives.iter().enumerate() {
            if let Some(h) = p.shape.intersect(ray, method) {
                let better = match &best {
                    None => true,
                    Some((_, b)) => h.t < b.t || (h.t == b.t && h.dg.shape < b.dg.shape),
                };
                if better {
                    best = Some((i, h));
                }
            }
        }
        best
    }
}

/// The text of the built-in default scene (scenes/default.pbrt).
pub const DEFAULT_SCENE: &str = include_str!("../../scenes/default.pbrt");

/// The built-in default scene: the six quadrics, some partial, on a ground.
pub fn default_scene() -> Result<Scene, SceneError> {
    parse_source(DEFAULT_SCENE, "<default scene>", std::path::Path::new("."))
}
