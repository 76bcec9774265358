//! The renderer: camera rays through the BVH, direct lighting of diffuse
//! surfaces with shadow rays through `intersect_p`, and output modes (AOVs).
//!
//! Deterministic: each pixel's samples come from a hash of the pixel and
//! sample index, and statistics are summed in row order, so the same scene
//! and options give the same bytes whatever the thread count.

#[cfg(feature = "png")]
mod png_out;

use std::collections::BTreeMap;
use std::fmt;
use std::str::FromStr;
use std::sync::atomic::{AtomicUsize, Ordering};

use glam::Vec3;

pub use crate::scene::Camera;
#[cfg(feature = "png")]
pub use png_out::{encode_png, write_png};

use crate::geometry::{offset_ray_origin, Ray};
use crate::interaction::Hit;
use crate::method::Method;
use crate::scene::{Light, Scene};
use crate::shape::{Material, ShapeId};

/// What a pixel shows.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Mode {
    /// Direct lighting of diffuse surfaces, sRGB.
    #[default]
    Shaded,
    /// The world-space geometric normal, `(n + 1)/2` as RGB.
    Normal,
    /// Distance along the camera ray, white near to black far.
    Depth,
    /// A colour per shape id (black: no shape).
    Shape,
    /// `(u, v, 0)` as RGB.
    Uv,
}

impl Mode {
    /// Every mode.
    pub const ALL: [Mode; 5] = [
        Mode::Shaded,
        Mode::Normal,
        Mode::Depth,
        Mode::Shape,
        Mode::Uv,
    ];

    /// The name on the command line.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Mode::Shaded => "shaded",
            Mode::Normal => "normal",
            Mode::Depth => "depth",
            Mode::Shape => "shape",
            Mode::Uv => "uv",
        }
    }
}

impl fmt::Display for Mode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Mode {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Mode::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| format!("unknown mode '{s}' (known: shaded, normal, depth, shape, uv)"))
    }
}

/// How to render.
#[derive(Clone, Copy, Debug)]
pub struct Options {
    /// Output mode.
    pub mode: Mode,
    /// Samples per pixel (at least 1); with [`Options::adaptive`], the
    /// samples of a refined pixel.
    pub spp: u32,
    /// The intersection method.
    pub method: Method,
    /// Resolution override (else the scene's film).
    pub resolution: Option<(u32, u32)>,
    /// Adaptive sampling by shape id; `None`: `spp` samples in every pixel.
    pub adaptive: Option<Adaptive>,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            mode: Mode::Shaded,
            spp: 4,
            method: Method::QForm,
            resolution: None,
            adaptive: None,
        }
    }
}

/// Adaptive sampling by the ids the intersection returns: a first pass of
/// `base` samples in every pixel; a pixel whose samples saw more than one
/// surface (as [`EdgeKey`] tells surfaces apart), or whose first sample saw
/// another surface than one of its four neighbours' first samples, is
/// refined to [`Options::spp`] samples, in one second pass.
///
/// The samples of a pixel are the same whether it is refined or not (the
/// first `base` of the uniform render's `spp`, summed in the same order), so
/// a refined pixel is bit for bit the uniform render's pixel at `spp`, and
/// an unrefined one is the uniform render's at `base`. A `base` of `spp` or
/// more refines nothing: it is the uniform render at `spp`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Adaptive {
    /// Samples per pixel of the first pass (at least 1).
    pub base: u32,
    /// What counts as another surface.
    pub by: EdgeKey,
}

/// What the adaptive sampler compares between samples.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum EdgeKey {
    /// The shape id (a miss is a surface of its own): silhouettes and the
    /// boundaries between shapes.
    #[default]
    Shape,
    /// The shape id and the primitive inside it: also every triangle edge
    /// of a mesh (for flat-shaded meshes, whose edges show).
    Primitive,
    /// The shape id and which lights the sample's shadow rays reached: also
    /// the shadow boundaries (lights past the 64th share bits with the
    /// first 64; the AOV modes trace no shadow rays and compare shapes only).
    Shadow,
}

impl EdgeKey {
    /// The name on the command line.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            EdgeKey::Shape => "shape",
            EdgeKey::Primitive => "primitive",
            EdgeKey::Shadow => "shadow",
        }
    }

    /// The key of what a camera sample saw (0: nothing).
    fn of(self, sample: &Sample) -> u128 {
        let Some(h) = &sample.hit else { return 0 };
        let shape = u128::from(h.dg.shape.0) << 96;
        match self {
            EdgeKey::Shape => shape,
            EdgeKey::Primitive => shape | (u128::from(h.dg.prim) << 64),
            EdgeKey::Shadow => shape | u128::from(sample.lit),
        }
    }
}

impl fmt::Display for EdgeKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for EdgeKey {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        [EdgeKey::Shape, EdgeKey::Primitive, EdgeKey::Shadow]
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| format!("unknown edge key '{s}' (known: shape, primitive, shadow)"))
    }
}

/// What a render counted.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Stats {
    /// Camera rays traced.
    pub camera_rays: u64,
    /// Shadow rays traced.
    pub shadow_rays: u64,
    /// Camera-ray hits per shape id.
    pub hits: BTreeMap<ShapeId, u64>,
    /// Camera rays that hit nothing.
    pub misses: u64,
    /// Sum of hit distances along unit camera rays (for the mean depth).
    pub depth_sum: f64,
    /// Pixels refined by adaptive sampling (0 for a uniform render).
    pub refined_pixels: u64,
    /// Samples taken per pixel, row-major from the top.
    pub samples: Vec<u32>,
}

impl Stats {
    /// What `ulpray render` prints of a render of `scene` at `spp` samples
    /// per pixel (`adaptive`: the first pass of adaptive sampling): the rays
    /// traced, the pixels refined, the camera rays' hits per shape.
    #[must_use]
    pub fn summary(&self, scene: &Scene, spp: u32, adaptive: Option<Adaptive>) -> String {
        use std::fmt::Write as _;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "rays traced: {} ({} camera, {} shadow)",
            self.camera_rays + self.shadow_rays,
            self.camera_rays,
            self.shadow_rays
        );
        if let Some(a) = adaptive {
            let pixels = self.samples.len() as u64;
            let uniform = pixels * u64::from(spp);
            let _ = writeln!(
                s,
                "adaptive by {}: {} of {pixels} pixels refined from {} to {spp} spp; {} camera rays, {:.3} of the {uniform} of uniform sampling at {spp} spp",
                a.by,
                self.refined_pixels,
                a.base,
                self.camera_rays,
                self.camera_rays as f64 / uniform as f64
            );
        }
        let _ = writeln!(s, "hits per shape (camera rays):");
        for p in &scene.primitives {
            let id = p.shape.id();
            let n = self.hits.get(&id).copied().unwrap_or(0);
            let _ = writeln!(s, "  shape {id:>3} {:<12} {n:>9}", p.shape.name());
        }
        let _ = writeln!(s, "  {:<16} {:>9}", "(miss)", self.misses);
        s
    }

    fn merge(&mut self, o: Stats) {
        self.camera_rays += o.camera_rays;
        self.shadow_rays += o.shadow_rays;
        self.misses += o.misses;
        self.depth_sum += o.depth_sum;
        self.refined_pixels += o.refined_pixels;
        self.samples.extend(o.samples);
        for (k, v) in o.hits {
            *self.hits.entry(k).or_insert(0) += v;
        }
    }
}

/// A rendered image: linear RGB per pixel, row-major from the top.
#[derive(Clone, Debug)]
pub struct Image {
    /// Width.
    pub width: u32,
    /// Height.
    pub height: u32,
    /// Pixels.
    pub pixels: Vec<Vec3>,
}

impl Image {
    /// 8-bit RGB: sRGB-encoded for shaded images, linear for the AOVs.
    #[must_use]
    pub fn to_rgb8(&self, srgb: bool) -> Vec<u8> {
        let enc = |x: f32| {
            let x = if x.is_finite() {
                x.clamp(0.0, 1.0)
            } else {
                0.0
            };
            let y = if !srgb {
                x
            } else if x <= 0.003_130_8 {
                12.92 * x
            } else {
                1.055 * x.powf(1.0 / 2.4) - 0.055
            };
            (y * 255.0 + 0.5) as u8
        };
        self.pixels
            .iter()
            .flat_map(|p| [enc(p.x), enc(p.y), enc(p.z)])
            .collect()
    }
}

/// A splitmix64 step: the per-sample random numbers.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

fn unit(h: u64) -> f32 {
    (h >> 40) as f32 / (1u64 << 24) as f32
}

/// Where in pixel `(x, y)` sample `s` of `spp` lies, each coordinate in
/// `[0, 1)`: the centre for one sample a pixel, else a hash of the pixel and
/// the sample index. It does not depend on how many samples a pixel ends up
/// taking beyond `spp > 1`, so the first samples of a pixel refined by
/// adaptive sampling are its first pass.
#[must_use]
pub fn sample_offset(x: u32, y: u32, s: u32, spp: u32) -> (f32, f32) {
    if spp <= 1 {
        return (0.5, 0.5);
    }
    let h = mix((u64::from(y) << 40) ^ (u64::from(x) << 16) ^ u64::from(s));
    (unit(h), unit(mix(h)))
}

/// What answers the renderer's rays: the scene's BVH with an `f32` method,
/// or another path (the reference, for small renders).
pub trait Tracer: Sync {
    /// The nearest hit and its primitive's index.
    fn intersect(&self, ray: &Ray) -> Option<(usize, Hit)>;
    /// Whether anything but shape `skip` is hit in `(0, tmax]`.
    fn occluded(&self, ray: &Ray, skip: ShapeId) -> bool;
}

/// The scene's BVH with one `f32` method.
#[derive(Clone, Copy, Debug)]
pub struct F32Tracer<'a> {
    /// The scene.
    pub scene: &'a Scene,
    /// The method.
    pub method: Method,
}

impl Tracer for F32Tracer<'_> {
    fn intersect(&self, ray: &Ray) -> Option<(usize, Hit)> {
        self.scene.intersect(ray, self.method)
    }
    fn occluded(&self, ray: &Ray, skip: ShapeId) -> bool {
        self.scene.intersect_p(ray, self.method, skip)
    }
}

/// Renders `scene` with `opts.method`; `progress`, if given, counts finished rows.
#[must_use]
pub fn render(scene: &Scene, opts: &Options, progress: Option<&AtomicUsize>) -> (Image, Stats) {
    let tracer = F32Tracer {
        scene,
        method: opts.method,
    };
    render_with(scene, &tracer, opts, progress)
}

/// Renders `scene` with rays answered by `tracer` (`opts.method` unused).
#[must_use]
pub fn render_with(
    scene: &Scene,
    tracer: &dyn Tracer,
    opts: &Options,
    progress: Option<&AtomicUsize>,
) -> (Image, Stats) {
    let mut film = scene.film.clone();
    if let Some((w, h)) = opts.resolution {
        film.xres = w;
        film.yres = h;
    }
    let cam = Camera::new(&scene.camera.unwrap_or_default(), &film);
    // subdivision surfaces with levels "auto" take their level from this view
    let _ = scene.choose_levels(&film);
    let spp = opts.spp.max(1);
    let (w, h) = (film.xres as usize, film.yres as usize);
    let by = opts.adaptive.map_or(EdgeKey::Shape, |a| a.by);
    let first = opts.adaptive.map_or(spp, |a| a.base.clamp(1, spp));
    // samples `from..to` of pixel (x, y), added to `sum`; the key of the
    // first one, and whether any saw another surface
    let samples = |x: usize, y: usize, from: u32, to: u32, sum: &mut Vec3, stats: &mut Stats| {
        let mut key = None;
        let mut mixed = false;
        for s in from..to {
            let (jx, jy) = sample_offset(x as u32, y as u32, s, spp);
            let ray = cam.ray(x as f32 + jx, y as f32 + jy);
            let sample = shade(scene, tracer, &ray, opts, stats);
            *sum += sample.l;
            let k = by.of(&sample);
            mixed |= key.is_some_and(|k0| k0 != k);
            key.get_or_insert(k);
        }
        (key.unwrap_or(0), mixed)
    };
    // the first pass: every pixel, `first` samples
    let pass1 = |y: usize| -> (Vec<(Vec3, u128, bool)>, Stats) {
        let mut stats = Stats::default();
        let row = (0..w)
            .map(|x| {
                let mut sum = Vec3::ZERO;
                let (k, mixed) = samples(x, y, 0, first, &mut sum, &mut stats);
                (sum, k, mixed)
            })
            .collect();
        if let Some(p) = progress {
            p.fetch_add(1, Ordering::Relaxed);
        }
        (row, stats)
    };
    let (pixels1, mut stats) = rows_of(h, pass1);
    let mut sums: Vec<Vec3> = pixels1.iter().map(|p| p.0).collect();
    let mut counts = vec![first; w * h];
    if first < spp {
        let refine = edges(&pixels1, w, h);
        let pass2 = |y: usize| -> (Vec<(usize, Vec3)>, Stats) {
            let mut stats = Stats::default();
            let row = (0..w)
                .filter(|&x| refine[y * w + x])
                .map(|x| {
                    let mut sum = sums[y * w + x];
                    samples(x, y, first, spp, &mut sum, &mut stats);
                    (y * w + x, sum)
                })
                .collect();
            if let Some(p) = progress {
                p.fetch_add(1, Ordering::Relaxed);
            }
            (row, stats)
        };
        let (refined, stats2) = rows_of(h, pass2);
        stats.merge(stats2);
        for (i, sum) in refined {
            sums[i] = sum;
            counts[i] = spp;
            stats.refined_pixels += 1;
        }
    }
    let pixels = sums
        .iter()
        .zip(&counts)
        .map(|(s, &n)| *s / n as f32)
        .collect();
    stats.samples = counts;
    let mut image = Image {
        width: film.xres,
        height: film.yres,
        pixels,
    };
    if opts.mode == Mode::Depth {
        let far = image
            .pixels
            .iter()
            .map(|p| p.x)
            .filter(|d| d.is_finite())
            .fold(0.0f32, f32::max);
        for p in &mut image.pixels {
            *p = if p.x > 0.0 && far > 0.0 {
                Vec3::splat(1.0 - 0.9 * p.x / far)
            } else {
                Vec3::ZERO
            };
        }
    }
    (image, stats)
}

/// The rows `0..h` of a pass, on the thread pool where there is one, with
/// their items and statistics joined in row order.
fn rows_of<T: Send>(h: usize, row: impl Fn(usize) -> (Vec<T>, Stats) + Sync) -> (Vec<T>, Stats) {
    #[cfg(feature = "parallel")]
    let rows: Vec<(Vec<T>, Stats)> = {
        use rayon::prelude::*;
        (0..h).into_par_iter().map(&row).collect()
    };
    #[cfg(not(feature = "parallel"))]
    let rows: Vec<(Vec<T>, Stats)> = (0..h).map(row).collect();
    let mut stats = Stats::default();
    let mut items = Vec::new();
    for (r, s) in rows {
        items.extend(r);
        stats.merge(s);
    }
    (items, stats)
}

/// The pixels adaptive sampling refines: those whose first-pass samples saw
/// more than one surface, and those whose first surface differs from one of
/// their four neighbours' (an edge that passed between the samples of both).
fn edges(first: &[(Vec3, u128, bool)], w: usize, h: usize) -> Vec<bool> {
    let key = |x: usize, y: usize| first[y * w + x].1;
    let mut out = vec![false; w * h];
    for y in 0..h {
        for x in 0..w {
            let k = key(x, y);
            let differs = (x > 0 && key(x - 1, y) != k)
                || (x + 1 < w && key(x + 1, y) != k)
                || (y > 0 && key(x, y - 1) != k)
                || (y + 1 < h && key(x, y + 1) != k);
            out[y * w + x] = first[y * w + x].2 || differs;
        }
    }
    out
}

/// What one camera sample found.
struct Sample {
    /// Its radiance, or AOV value.
    l: Vec3,
    /// The hit.
    hit: Option<Hit>,
    /// Bit `i % 64` set: the shadow ray to light `i` was unoccluded.
    lit: u64,
}

/// One camera sample: its radiance (or AOV), the hit and the lights it saw.
fn shade(
    scene: &Scene,
    tracer: &dyn Tracer,
    ray: &Ray,
    opts: &Options,
    stats: &mut Stats,
) -> Sample {
    stats.camera_rays += 1;
    let Some((prim, hit)) = tracer.intersect(ray) else {
        stats.misses += 1;
        return Sample {
            l: Vec3::ZERO,
            hit: None,
            lit: 0,
        };
    };
    *stats.hits.entry(hit.dg.shape).or_insert(0) += 1;
    stats.depth_sum += hit.t as f64;
    let n = hit.dg.n;
    let mut lit = 0;
    let l = match opts.mode {
        Mode::Normal => (n + Vec3::ONE) * 0.5,
        Mode::Depth => Vec3::splat(hit.t),
        Mode::Uv => Vec3::new(hit.dg.u, hit.dg.v, 0.0),
        Mode::Shape => id_colour(hit.dg.shape),
        Mode::Shaded => {
            let p = &scene.primitives[prim];
            let mut l = p.emission.unwrap_or(Vec3::ZERO);
            if let Material::Diffuse(kd) = p.material {
                let (d, mask) = direct(scene, tracer, ray, &hit, prim, kd, stats);
                l += d;
                lit = mask;
            }
            l
        }
    };
    Sample {
        l,
        hit: Some(hit),
        lit,
    }
}

/// A bound on how far the hit point is from the true surface, per axis:
/// the shape's where it gives one ([`Shape::spawn_error`]: triangles, every
/// quadric method); otherwise (a hit of a NURBS surface or
/// of Embree) the interval method's certified bound at its own hit on the
/// same shape, plus the distance between the two points. Where that finds
/// no hit either, `2⁻¹⁰` of the point's magnitude: a guard, not a
/// certified bound.
fn point_error(scene: &Scene, prim: usize, ray: &Ray, hit: &Hit) -> Vec3 {
    let shape = &scene.primitives[prim].shape;
    if let Some(e) = shape.spawn_error(hit) {
        return e;
    }
    let p = hit.dg.p;
    match shape.intersect(ray, Method::Interval) {
        Some(h) => {
            let e = h.p_error.unwrap_or(Vec3::ZERO);
            e + (h.dg.p - p).abs()
        }
        None => Vec3::splat(p.abs().max_element() * 2f32.powi(-10)),
    }
}

/// Direct light from every light at a diffuse hit, and the lights whose
/// shadow rays were unoccluded (bit `i % 64` for light `i`); shadow rays
/// start off the surface by a bound on the hit point's error, on the
/// light's side ([`offset_ray_origin`]).
fn direct(
    scene: &Scene,
    tracer: &dyn Tracer,
    ray: &Ray,
    hit: &Hit,
    prim: usize,
    kd: Vec3,
    stats: &mut Stats,
) -> (Vec3, u64) {
    let p = hit.dg.p;
    // Shade both sides: face the normal towards the viewer. Shadow rays leave
    // along the geometric normal; the cosines use the shading normal (a mesh's
    // interpolated N, where it has one), turned to the same side.
    let n = if hit.dg.n.dot(ray.d) > 0.0 {
        -hit.dg.n
    } else {
        hit.dg.n
    };
    let ns = {
        let shape = &scene.primitives[prim].shape;
        let s = shape
            .shading_geometry(&shape.common().object_to_world, &hit.dg)
            .n;
        if s.dot(n) < 0.0 {
            -s
        } else {
            s
        }
    };
    // shadow rays leave from the hit point moved off the surface by a
    // certified bound on its error (pbrt-v3's spawn), to the light's side
    let p_error = point_error(scene, prim, ray, hit);
    let origin = |w: Vec3| offset_ray_origin(p, p_error, n, w);
    let f = kd / std::f32::consts::PI;
    let mut sum = Vec3::ZERO;
    let mut lit = 0;
    for (i, light) in scene.lights.iter().enumerate() {
        let (to, li, skip) = match *light {
            Light::Point { pos, intensity } => (Some(pos), intensity, ShapeId::NONE),
            Light::Area {
                pos,
                intensity,
                shape,
            } => (Some(pos), intensity, shape),
            Light::Spot {
                pos,
                dir,
                intensity,
                cos_total,
                cos_falloff,
            } => {
                let w = (p - pos).normalize_or_zero();
                let c = w.dot(dir);
                let fall = if c < cos_total {
                    0.0
                } else if c >= cos_falloff {
                    1.0
                } else {
                    ((c - cos_total) / (cos_falloff - cos_total)).powi(4)
                };
                (Some(pos), intensity * fall, ShapeId::NONE)
            }
            Light::Distant { to_light, radiance } => {
                let cos = ns.dot(to_light);
                if cos <= 0.0 {
                    continue;
                }
                stats.shadow_rays += 1;
                if !tracer.occluded(&Ray::new(origin(to_light), to_light), ShapeId::NONE) {
                    sum += f * radiance * cos;
                    lit |= 1 << (i % 64);
                }
                continue;
            }
        };
        let Some(pos) = to else { continue };
        let o = origin(pos - p);
        let d = pos - o;
        let dist2 = d.length_squared();
        let wi = d / dist2.sqrt();
        let cos = ns.dot(wi);
        if cos <= 0.0 || li == Vec3::ZERO || !(dist2 > 0.0) {
            continue;
        }
        stats.shadow_rays += 1;
        let shadow = Ray::with_tmax(o, d, 1.0 - 1e-4);
        if !tracer.occluded(&shadow, skip) {
            sum += f * li * cos / dist2;
            lit |= 1 << (i % 64);
        }
    }
    (sum, lit)
}

/// The samples taken per pixel ([`Stats::samples`]) as a grey image of
/// `image`'s size: black for none, white for `spp`.
#[must_use]
pub fn samples_image(image: &Image, stats: &Stats, spp: u32) -> Image {
    let n = (image.width * image.height) as usize;
    let pixels = (0..n)
        .map(|i| {
            let c = stats.samples.get(i).copied().unwrap_or(0);
            Vec3::splat(c as f32 / spp.max(1) as f32)
        })
        .collect();
    Image {
        width: image.width,
        height: image.height,
        pixels,
    }
}

/// A distinct, stable colour per shape id.
#[must_use]
pub fn id_colour(id: ShapeId) -> Vec3 {
    if id == ShapeId::NONE {
        return Vec3::ZERO;
    }
    let h = mix(id.0 as u64);
    Vec3::new(
        0.25 + 0.75 * unit(h),
        0.25 + 0.75 * unit(mix(h)),
        0.25 + 0.75 * unit(mix(mix(h))),
    )
}

/// The default of render's `--max-pixels`: 2²⁵ (an 8K-by-4K image).
pub const DEFAULT_MAX_PIXELS: u64 = 1 << 25;

/// The samples per pixel of a render: `spp` as given, else 4, or with
/// adaptive sampling 4 times the first pass's (so that the defaults
/// refine), checked before any work.
///
/// # Errors
/// Adaptive sampling with nothing to refine (`spp` not above the first
/// pass's), or with the error image (`error_mode`: one ray per pixel
/// centre, nothing sampled).
pub fn samples_per_pixel(
    spp: Option<u32>,
    adaptive: Option<Adaptive>,
    error_mode: bool,
) -> Result<u32, String> {
    let Some(a) = adaptive else {
        return Ok(spp.unwrap_or(4));
    };
    if error_mode {
        return Err(
            "--adaptive samples the render modes; --mode error takes one ray per pixel centre"
                .into(),
        );
    }
    let spp = spp.unwrap_or(a.base.saturating_mul(4).min(4096));
    if a.base >= spp {
        return Err(format!(
            "--adaptive refines pixels from --base-spp {} samples to --spp {spp}: --spp must be above --base-spp",
            a.base
        ));
    }
    Ok(spp)
}

/// An image of `w × h` within `max` pixels and not empty, checked before
/// any work.
///
/// # Errors
/// An empty image, or one past `max` pixels (with the option that raises it).
pub fn check_pixels(w: u32, h: u32, max: u64) -> Result<(), String> {
    let n = u64::from(w) * u64::from(h);
    if n == 0 {
        return Err(format!("the image is {w}x{h}: no pixels"));
    }
    if n > max {
        return Err(format!(
            "the image is {w}x{h}, {n} pixels, past the limit of {max} (about {} MB of film); pass --max-pixels {n} to go on anyway",
            max * 16 / 1_000_000
        ));
    }
    Ok(())
}

/// That an image can be written at `path`, checked before rendering: its
/// folder exists, and `path` is not a folder.
///
/// # Errors
/// What stands in the way, naming the path.
pub fn check_writable(path: &std::path::Path) -> Result<(), String> {
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(std::path::Path::new("."));
    if !dir.is_dir() {
        return Err(format!(
            "cannot write '{}': there is no folder '{}'",
            path.display(),
            dir.display()
        ));
    }
    if path.is_dir() {
        return Err(format!("cannot write '{}': it is a folder", path.display()));
    }
    Ok(())
}

/// Where `ulpray render` writes its image by default: the Film's
/// `filename` with `.png` (in the current folder), else the scene file's
/// stem with `.png`, else `ulpray.png` (the built-in scene).
#[must_use]
pub fn default_output(path: Option<&std::path::Path>, scene: &Scene) -> std::path::PathBuf {
    use std::path::{Path, PathBuf};
    if let Some(f) = &scene.film.filename {
        if let Some(name) = Path::new(f).file_name() {
            return Path::new(name).with_extension("png");
        }
    }
    match path.and_then(Path::file_stem) {
        Some(stem) => PathBuf::from(stem).with_extension("png"),
        None => PathBuf::from("ulpray.png"),
    }
}
