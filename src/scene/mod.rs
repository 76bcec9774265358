//! pbrt-v3 scene files: lexer, parameter lists, the directive state machine,
//! and the [`Scene`] they build (primitives in a BVH, lights, camera, film).
//!
//! The whole pbrt-v3 grammar is read. What this project uses is used; every
//! other directive, parameter and shape type is listed once in [`Notes`], by
//! name and first position, so that nothing is dropped silently.

mod camera;
mod lazy;
mod lexer;
mod parser;

use std::collections::BTreeMap;
use std::fmt;

use glam::Vec3;

pub use crate::params::{Loc, Param, ParamSet, SceneError, Value};
pub use camera::Camera;
pub use lazy::{LazyAggregate, MeshAccel};
pub use lexer::{lex, Tok, Token};
pub use parser::{parse_file, parse_source};

use std::sync::Arc;

use crate::accel::spatial::Splits;
use crate::accel::{BuildItem, WideBvh};
use crate::geometry::{Ray, Transform};
use crate::interaction::{Hit, NearestHit};
use crate::method::Method;
use crate::shape::{Material, Primitive, Shape, ShapeId, ShapeKind};
use crate::shapes::{QuadricRef, RefinedRef, TracedAs};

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
    /// How the meshes' trees are built: with spatial splits where the file
    /// says `Accelerator "bvh" "string splitmethod" "spatial"`, else with
    /// object splits only.
    pub splits: Splits,
    bvh: WideBvh,
    // the position of each primitive's `Shape` directive (none for scenes made in code)
    locs: Vec<Option<Loc>>,
    // the primitives traced through lazy refinement, by index
    lazy: Vec<(usize, Arc<LazyAggregate>)>,
}

/// Where a method does not apply to some of a scene's shapes as named, and
/// what those shapes use instead ([`Scene::method_notes`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MethodNote {
    /// A triangle method: the quadrics use the q-form.
    Quadrics(Method),
    /// A quadric method: the meshes use the watertight test.
    Meshes(Method),
    /// The geometric method: quadrics other than the sphere use the q-form.
    GeometricOffSpheres,
    /// A Hearn–Baker method: quadrics other than the sphere and the
    /// cylinder use the plain discriminant.
    HearnBakerOffSpheresAndCylinders(Method),
}

impl fmt::Display for MethodNote {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MethodNote::Quadrics(m) => write!(
                f,
                "method {m} applies to triangles; the quadrics use {}",
                m.on_quadric()
            ),
            MethodNote::Meshes(m) => write!(
                f,
                "method {m} applies to quadrics; the meshes use {}",
                m.on_triangle()
            ),
            MethodNote::GeometricOffSpheres => {
                f.write_str("method geometric applies to spheres; the other quadrics use qform")
            }
            MethodNote::HearnBakerOffSpheresAndCylinders(m) => write!(
                f,
                "method {m} rewrites the discriminant of spheres and cylinders; the other quadrics use the plain one"
            ),
        }
    }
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
            splits: Splits::Object,
            bvh: WideBvh::default(),
            locs: Vec::new(),
            lazy: Vec::new(),
        }
    }

    /// Where `method` does not apply to this scene's shapes as named, what
    /// is used instead, one note each: a triangle method on a quadric is the
    /// q-form ([`Method::on_quadric`]), a quadric method on a mesh (and on
    /// every shape that refines into one) is the watertight test
    /// ([`Method::on_triangle`]), the geometric method on a quadric other
    /// than the sphere is the q-form, and the Hearn–Baker discriminant on a
    /// quadric other than the sphere and the cylinder is the plain one.
    /// Empty when every shape is intersected by `method` itself.
    #[must_use]
    pub fn method_notes(&self, method: Method) -> Vec<MethodNote> {
        // (a quadric, a sphere, a cylinder) per shape, an instance's
        // prototype's shapes for it
        fn classes(s: &dyn Shape, out: &mut Vec<(bool, bool, bool)>) {
            match s.kind() {
                ShapeKind::Quadric(QuadricRef::Sphere(_)) => out.push((true, true, false)),
                ShapeKind::Quadric(QuadricRef::Cylinder(_)) => out.push((true, false, true)),
                ShapeKind::Quadric(
                    QuadricRef::Disk(_)
                    | QuadricRef::Cone(_)
                    | QuadricRef::Paraboloid(_)
                    | QuadricRef::Hyperboloid(_),
                ) => out.push((true, false, false)),
                ShapeKind::Refined(_) | ShapeKind::Surfels(_) | ShapeKind::Csg(_) => {
                    out.push((false, false, false))
                }
                ShapeKind::Instance(i) => {
                    for p in &i.prototype().shapes {
                        classes(p.shape.as_ref(), out);
                    }
                }
            }
        }
        let mut all = Vec::new();
        for p in &self.primitives {
            classes(p.shape.as_ref(), &mut all);
        }
        let has = |f: &dyn Fn((bool, bool, bool)) -> bool| all.iter().any(|c| f(*c));
        let mut out = Vec::new();
        if method.on_quadric() != method && has(&|c| c.0) {
            out.push(MethodNote::Quadrics(method));
        }
        if method.on_triangle() != method && has(&|c| !c.0) {
            out.push(MethodNote::Meshes(method));
        }
        if method == Method::Geometric && has(&|c| c.0 && !c.1) {
            out.push(MethodNote::GeometricOffSpheres);
        }
        if matches!(method, Method::HearnBaker | Method::HearnBakerQForm)
            && has(&|c| c.0 && !c.1 && !c.2)
        {
            out.push(MethodNote::HearnBakerOffSpheresAndCylinders(method));
        }
        out
    }

    /// One shape alone in a scene (default material, no lights, the default
    /// camera and film), traced as `ulpray trace` traces a scene file: BVH,
    /// lazy refinement and all.
    #[must_use]
    pub fn of_shape(shape: Arc<dyn Shape>) -> Scene {
        let prim = Primitive {
            shape,
            material: Material::default(),
            emission: None,
        };
        Scene::from_parts(
            vec![prim],
            vec![],
            CameraDesc::default(),
            FilmDesc::default(),
        )
    }

    /// A scene made in code from primitives and lights.
    #[must_use]
    pub fn from_parts(
        primitives: Vec<Primitive>,
        lights: Vec<Light>,
        camera: CameraDesc,
        film: FilmDesc,
    ) -> Scene {
        Scene::from_parts_with(primitives, lights, camera, film, Splits::Object)
    }

    /// [`Scene::from_parts`], the meshes' trees built with `splits`.
    #[must_use]
    pub fn from_parts_with(
        primitives: Vec<Primitive>,
        lights: Vec<Light>,
        camera: CameraDesc,
        film: FilmDesc,
        splits: Splits,
    ) -> Scene {
        let mut s = Scene::empty();
        s.splits = splits;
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
        for (i, p) in self.primitives.iter_mut().enumerate() {
            if !matches!(p.shape.traced_as(), TracedAs::Itself) {
                let lazy = Arc::new(LazyAggregate::with_splits(p.shape.clone(), self.splits));
                p.shape = lazy.clone();
                self.lazy.push((i, lazy));
            }
        }
        for p in &self.primitives {
            if let Some(l) = p.emission {
                let s = &p.shape;
                // world-space area (see `Shape::area`)
                let area = s.area();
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
        self.bvh = WideBvh::build_shapes(&items);
    }

    /// Where primitive `prim`'s `Shape` directive is, for a scene read from a file.
    #[must_use]
    pub fn loc_of(&self, prim: usize) -> Option<Loc> {
        self.locs.get(prim).copied().flatten()
    }

    /// An error about primitive `prim`, at its directive (with its file's name)
    /// when it has one.
    #[must_use]
    pub fn error_at(&self, prim: usize, msg: impl Into<String>) -> SceneError {
        let msg = msg.into();
        match self.loc_of(prim) {
            Some(loc) => SceneError {
                path: self.files.get(loc.file).cloned(),
                loc: Some(loc),
                msg,
            },
            None => SceneError::plain(msg),
        }
    }

    /// The primitives traced through lazy refinement, by index, with their
    /// aggregates (which say whether they have been refined yet).
    pub fn lazy_primitives(&self) -> impl Iterator<Item = (usize, &LazyAggregate)> {
        self.lazy.iter().map(|(i, l)| (*i, l.as_ref()))
    }

    /// The refinements tried so far that failed, each at its shape's
    /// directive: a shape whose refinement fails is traced as empty, and a
    /// caller that traced rays must report these.
    #[must_use]
    pub fn refinement_errors(&self) -> Vec<SceneError> {
        self.lazy
            .iter()
            .filter_map(|(i, l)| {
                let e = l.error()?;
                let shape = &self.primitives[*i].shape;
                let what = match shape.kind() {
                    ShapeKind::Instance(inst) => {
                        format!("ObjectInstance \"{}\"", inst.prototype().name)
                    }
                    ShapeKind::Quadric(_)
                    | ShapeKind::Refined(_)
                    | ShapeKind::Surfels(_)
                    | ShapeKind::Csg(_) => format!("Shape \"{}\"", shape.name()),
                };
                Some(self.error_at(*i, format!("{what}: {e}")))
            })
            .collect()
    }

    /// [`Scene::refinement_errors`] as the run's error: a shape whose
    /// refinement failed was traced as empty, which is an error of the run,
    /// named at each shape's directive, never a silent miss.
    ///
    /// # Errors
    /// Every failed refinement, one a line.
    pub fn check_refinements(&self) -> Result<(), String> {
        let errors = self.refinement_errors();
        if errors.is_empty() {
            return Ok(());
        }
        let lines: Vec<String> = errors.iter().map(ToString::to_string).collect();
        Err(lines.join("\nerror: "))
    }

    /// Chooses the level of every subdivision surface whose `levels` is
    /// `"auto"`, for the camera and `film`: the level at which its longest
    /// control edge (projected at the depth of its nearer end) is under a
    /// pixel, capped. Likewise the depth of a Menger sponge (its cells, a
    /// third of the side a level) and the levels of a fractal terrain (its
    /// cells, half the side a level) whose `depth` or `levels` is `"auto"`:
    /// the level at which a cell's side is under a pixel. Once per shape, before its refinement; returns, per
    /// such shape, its primitive index, the level and that edge in pixels.
    /// A scene without a camera chooses nothing (the fixed level is used).
    pub fn choose_levels(&self, film: &FilmDesc) -> Vec<(usize, u32, f32)> {
        let Some(cam) = self.camera else {
            return Vec::new();
        };
        let cam = Camera::new(&cam, film);
        let mut out = Vec::new();
        for (i, prim) in self.primitives.iter().enumerate() {
            let s = prim.shape.as_ref();
            // the level's detail shrinks by `ratio` a level
            let cube_edges = |lo: Vec3, hi: Vec3| -> Vec<(Vec3, Vec3)> {
                let c = |k: usize| {
                    Vec3::new(
                        if k & 1 == 0 { lo.x } else { hi.x },
                        if k & 2 == 0 { lo.y } else { hi.y },
                        if k & 4 == 0 { lo.z } else { hi.z },
                    )
                };
                (0..8)
                    .flat_map(|k| [1, 2, 4].map(|bit| (k, k | bit)))
                    .filter(|(a, b)| a != b)
                    .map(|(a, b)| (c(a), c(b)))
                    .collect()
            };
            let (lod, edges, ratio): (_, Vec<(Vec3, Vec3)>, f32) = match s.kind() {
                // the cells of a sponge of depth d are 3^−d of its side
                ShapeKind::Refined(RefinedRef::Menger(m)) => {
                    (&m.lod, cube_edges(Vec3::splat(-1.0), Vec3::ONE), 3.0)
                }
                // a terrain of L levels has 2^L cells a side
                ShapeKind::Refined(RefinedRef::FractalTerrain(t)) => (
                    &t.lod,
                    cube_edges(Vec3::ZERO, Vec3::new(1.0, 1.0, 0.0)),
                    2.0,
                ),
                ShapeKind::Refined(RefinedRef::LoopSubdiv(l)) => (
                    &l.lod,
                    l.faces
                        .iter()
                        .flat_map(|t| {
                            (0..3).map(move |k| (l.p[t[k] as usize], l.p[t[(k + 1) % 3] as usize]))
                        })
                        .collect(),
                    2.0,
                ),
                ShapeKind::Refined(RefinedRef::CatmullClark(c)) => (
                    &c.lod,
                    c.control
                        .faces
                        .iter()
                        .flat_map(|f| {
                            (0..f.len()).map(move |k| {
                                (
                                    c.control.p[f[k] as usize],
                                    c.control.p[f[(k + 1) % f.len()] as usize],
                                )
                            })
                        })
                        .collect(),
                    2.0,
                ),
                ShapeKind::Refined(
                    RefinedRef::TriangleMesh(_) | RefinedRef::Heightfield(_) | RefinedRef::Nurbs(_),
                )
                | ShapeKind::Quadric(_)
                | ShapeKind::Surfels(_)
                | ShapeKind::Csg(_) => continue,
                // an instance's subdivision surfaces keep the levels they were
                // given: their prototype is one for every instance
                ShapeKind::Instance(_) => continue,
            };
            if lod.cap().is_none() {
                continue;
            }
            let o2w = s.common().object_to_world;
            let longest = edges
                .iter()
                .filter_map(|&(a, b)| {
                    let (a, b) = (o2w.point(a), o2w.point(b));
                    let k = cam.pixels_per_unit(a)?.max(cam.pixels_per_unit(b)?);
                    Some((a - b).length() * k)
                })
                .fold(0.0f32, f32::max);
            let level = lod.choose(crate::shapes::refined::subdiv::level_for_ratio(
                longest, ratio,
            ));
            out.push((i, level, longest));
        }
        out
    }

    /// One note per shape whose level of detail [`Scene::choose_levels`]
    /// chose for `film` ([`level_note`]), as `ulpray render` prints it.
    #[must_use]
    pub fn level_notes(&self, film: &FilmDesc) -> Vec<String> {
        self.choose_levels(film)
            .into_iter()
            .map(|(i, level, px)| {
                let p = &self.primitives[i].shape;
                let what = level_note(p.name(), level, px);
                format!("level of detail: shape {} ({}) {what}", p.id(), p.name())
            })
            .collect()
    }

    /// The BVH over the primitives.
    #[must_use]
    pub fn bvh(&self) -> &WideBvh {
        &self.bvh
    }

    /// The nearest hit with `0 < t <= ray.tmax`; of hits at the same `t`, the
    /// one with the smaller shape id, so that the answer does not depend on
    /// the BVH's layout. Returns the primitive's index too.
    ///
    /// The certified method's `t` are correctly rounded, so only hits at the
    /// same `f32` `t` on two shapes can be out of order: those are ordered
    /// as the reference orders them ([`crate::verify::scene_reference`]: by
    /// their exact `t` rounded to `f64`, then by primitive index), and the
    /// boxes cull beyond the next `f32` (feature `reference`; without it,
    /// by shape id).
    #[must_use]
    pub fn intersect(&self, ray: &Ray, method: Method) -> Option<(usize, Hit)> {
        self.nearest(
            ray,
            method,
            |s| s.intersect(ray, method),
            |h| (h.t, h.dg.shape),
        )
    }

    /// [`Scene::intersect`] without the differential geometry where the
    /// shape can leave it out ([`Shape::intersect_basic`]): the same
    /// primitive, `t`, shape and triangle, what `rtcIntersect1` answers.
    #[must_use]
    pub fn intersect_basic(&self, ray: &Ray, method: Method) -> Option<(usize, NearestHit)> {
        self.nearest(
            ray,
            method,
            |s| s.intersect_basic(ray, method),
            |h| (h.t, h.shape),
        )
    }

    /// The nearest of the primitives' answers `query` gives (`key`: its `t`
    /// and shape), by the one rule of [`Scene::beats`], through the BVH.
    fn nearest<H>(
        &self,
        ray: &Ray,
        method: Method,
        query: impl Fn(&dyn Shape) -> Option<H>,
        key: impl Fn(&H) -> (f32, ShapeId),
    ) -> Option<(usize, H)> {
        let certified = method == Method::Certified;
        let mut best: Option<(usize, H)> = None;
        self.bvh.traverse(ray, |i, tmax| {
            // The shape sees the ray's own tmax, not the current best: a method
            // whose acceptance depends on tmax (the interval method rejects a
            // root whose interval reaches past it) then gives the same answer
            // whatever order the BVH visits shapes in. The boxes still cull.
            if let Some(h) = query(self.primitives[i].shape.as_ref()) {
                let b = best.as_ref().map(|(j, b)| (*j, key(b)));
                if self.beats(ray, method, (i, key(&h)), b) {
                    best = Some((i, h));
                }
            }
            Some(best.as_ref().map_or(tmax, |(_, b)| {
                let t = key(b).0;
                if certified {
                    crate::numeric::next_up(t)
                } else {
                    t
                }
            }))
        });
        best
    }

    /// Whether primitive `i`'s hit at `t` on shape `shape` is nearer than
    /// the best so far: the smaller `t`; at the same `t`, the smaller shape
    /// id, or for the certified method the exactly nearer
    /// ([`Scene::exactly_nearer`]). The one rule of [`Scene::intersect`],
    /// [`Scene::intersect_basic`] and [`Scene::intersect_brute_force`].
    fn beats(
        &self,
        ray: &Ray,
        method: Method,
        (i, (t, shape)): (usize, (f32, ShapeId)),
        best: Option<(usize, (f32, ShapeId))>,
    ) -> bool {
        match best {
            None => true,
            Some((j, (bt, _))) if method == Method::Certified && t == bt && i != j => {
                self.exactly_nearer(ray, i, j)
            }
            Some((_, (bt, bshape))) => t < bt || (t == bt && shape < bshape),
        }
    }

    /// Whether primitive `i`'s exact hit comes before primitive `j`'s as the
    /// reference orders them (the `f64` rounding of the exact `t`, then the
    /// primitive index).
    #[cfg(feature = "reference")]
    fn exactly_nearer(&self, ray: &Ray, i: usize, j: usize) -> bool {
        crate::shapes::note_certified_escalation();
        let t = |k: usize| {
            crate::exact::shape_reference(self.primitives[k].shape.as_ref(), ray)
                .ok()
                .flatten()
                .map(|e| e.t64)
        };
        match (t(i), t(j)) {
            (Some(a), Some(b)) => a < b || (a == b && i < j),
            _ => self.primitives[i].shape.id() < self.primitives[j].shape.id(),
        }
    }

    /// Without the reference: the smaller shape id.
    #[cfg(not(feature = "reference"))]
    fn exactly_nearer(&self, _ray: &Ray, i: usize, j: usize) -> bool {
        self.primitives[i].shape.id() < self.primitives[j].shape.id()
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
                let b = best.as_ref().map(|(j, b)| (*j, (b.t, b.dg.shape)));
                if self.beats(ray, method, (i, (h.t, h.dg.shape)), b) {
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

/// What `ulpray render` says of a level of detail [`Scene::choose_levels`]
/// chose for the shape named `name`: the level (a sponge's depth) and what
/// spans how many pixels.
#[must_use]
pub fn level_note(name: &str, level: u32, px: f32) -> String {
    match name {
        "menger" => format!(
            "at depth {level} (its longest side spans {px:.1} pixels, a cell {:.2})",
            px / 3f32.powi(level as i32)
        ),
        "fractalterrain" => format!(
            "at level {level} (its longest side spans {px:.1} pixels, a cell {:.2})",
            px / 2f32.powi(level as i32)
        ),
        _ => format!("at level {level} (its longest control edge spans {px:.1} pixels)"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `Accelerator "bvh" "string splitmethod" "spatial"` asks for spatial
    /// splits (and is not noted as ignored, but for its other parameters,
    /// each noted once); any other accelerator is
    /// ignored and noted; a splitmethod that is not a string is an error
    /// at its position.
    #[test]
    fn the_accelerator_directive_chooses_the_splits() {
        let scene = |accel: &str| {
            let src = format!("{accel}\nWorldBegin\nShape \"sphere\"\nWorldEnd\n");
            parse_source(&src, "t", std::path::Path::new("."))
        };
        let s = scene(r#"Accelerator "bvh" "string splitmethod" "spatial""#).unwrap();
        assert_eq!(s.splits, Splits::Spatial);
        assert!(s.notes.ignored.is_empty(), "{:?}", s.notes.ignored);
        // its other parameters are noted, each once
        let s = scene(
            r#"Accelerator "bvh" "string splitmethod" "spatial" "integer maxnodeprims" [ 2 ]"#,
        )
        .unwrap();
        assert_eq!(s.splits, Splits::Spatial);
        let noted: Vec<&String> = s.notes.ignored.keys().collect();
        assert_eq!(noted.len(), 1, "{noted:?}");
        assert!(noted[0].contains("maxnodeprims"), "{noted:?}");
        for other in [
            r#"Accelerator "bvh" "string splitmethod" "sah""#,
            r#"Accelerator "kdtree""#,
            "",
        ] {
            let s = scene(other).unwrap();
            assert_eq!(s.splits, Splits::Object, "{other}");
            assert_eq!(
                s.notes.ignored.len(),
                usize::from(!other.is_empty()),
                "{other}"
            );
        }
        let e = scene(r#"Accelerator "bvh" "float splitmethod" [ 1 ]"#).err();
        assert!(e.is_some_and(|e| e.loc.is_some()), "a float splitmethod");
    }

    /// The shadow test answers as testing every shape would, with the
    /// shape to skip and without: 40 spheres in a row, the first 20 of
    /// radius 1 and the others of radius 2, so that a ray at `y = z = 0.9`
    /// passes through every box and misses the first 20 spheres (only
    /// shapes far along the ray occlude it).
    #[test]
    fn shadow_rays_answer_as_every_shape_would() {
        let mut src = String::from("WorldBegin\n");
        for k in 0..40 {
            src += &format!(
                "AttributeBegin Translate {} 0 0 Shape \"sphere\" \"float radius\" [ {} ] AttributeEnd\n",
                5 * k,
                if k < 20 { 1 } else { 2 }
            );
        }
        src += "WorldEnd\n";
        let scene = parse_source(&src, "t", std::path::Path::new(".")).unwrap();
        let mut hits = 0;
        for (o, d, tmax) in [
            (Vec3::new(-10.0, 0.9, 0.9), Vec3::X, f32::INFINITY),
            (Vec3::new(-10.0, 0.9, 0.9), Vec3::X, 100.0),
            (Vec3::new(-10.0, 0.0, 0.0), Vec3::X, f32::INFINITY),
            (Vec3::new(300.0, 0.9, -0.9), -Vec3::X, f32::INFINITY),
            (Vec3::new(50.0, 5.0, 0.0), -Vec3::Y, f32::INFINITY),
            (Vec3::new(150.0, 5.0, 0.0), -Vec3::Y, f32::INFINITY),
        ] {
            let ray = Ray::with_tmax(o, d, tmax);
            for skip in [
                ShapeId::NONE,
                scene.primitives[0].shape.id(),
                scene.primitives[20].shape.id(),
            ] {
                let every = scene
                    .primitives
                    .iter()
                    .any(|p| p.shape.id() != skip && p.shape.intersect_p(&ray, Method::QForm));
                assert_eq!(
                    scene.intersect_p(&ray, Method::QForm, skip),
                    every,
                    "{ray:?} {skip:?}"
                );
                hits += usize::from(every);
            }
        }
        assert!(hits >= 10, "{hits}");
    }

    fn area_light(src: &str) -> Vec3 {
        let scene = parse_source(src, "t", std::path::Path::new(".")).unwrap();
        match scene.lights.as_slice() {
            [Light::Area { intensity, .. }] => *intensity,
            other => panic!("expected one area light, got {other:?}"),
        }
    }

    /// `Shape::area` is world-space for every shape, and the scene uses it
    /// as it is: a mesh scaled by its transform emits as the same mesh with
    /// its vertices scaled by hand (the transform is not applied twice).
    #[test]
    fn a_transformed_emitting_mesh_emits_by_its_world_area() {
        let mesh = |s: f32| {
            format!(
                "Shape \"trianglemesh\" \"point P\" [0 0 0 {s} 0 0 0 {s} 0] \"integer indices\" [0 1 2]"
            )
        };
        let scaled = area_light(&format!(
            "WorldBegin AreaLightSource \"diffuse\" \"rgb L\" [4 4 4] Scale 2 2 2 {}",
            mesh(1.0)
        ));
        let by_hand = area_light(&format!(
            "WorldBegin AreaLightSource \"diffuse\" \"rgb L\" [4 4 4] {}",
            mesh(2.0)
        ));
        // world area 2, L = 4: intensity L·A/4 = 2
        assert_eq!(by_hand, Vec3::splat(2.0));
        assert_eq!(scaled, by_hand);
        // and a quadric: a unit sphere scaled by 3 has area 36π
        let sphere = area_light(
            "WorldBegin AreaLightSource \"diffuse\" \"rgb L\" [1 1 1] Scale 3 3 3 Shape \"sphere\"",
        );
        let want = 36.0 * std::f32::consts::PI / 4.0;
        assert!((sphere.x - want).abs() <= 1e-5 * want, "{sphere:?}");
    }

    /// A mesh made from `MeshInput::default()` plus geometry is visible.
    #[test]
    fn default_mesh_input_is_visible() {
        let input = crate::shapes::MeshInput {
            indices: vec![0, 1, 2],
            p: vec![Vec3::ZERO, Vec3::X, Vec3::Y],
            ..crate::shapes::MeshInput::default()
        };
        assert_eq!((input.alpha, input.shadow_alpha), (1.0, 1.0));
        let mesh = crate::shapes::TriangleMesh::new(input, Transform::IDENTITY, false, ShapeId(1))
            .unwrap();
        let ray = Ray::new(Vec3::new(0.2, 0.2, -1.0), Vec3::Z);
        assert!(crate::Shape::intersect(&mesh, &ray, Method::Watertight).is_some());
        assert!(crate::Shape::intersect_p(&mesh, &ray, Method::Watertight));
    }
}
