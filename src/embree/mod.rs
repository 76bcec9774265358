//! Intel Embree 3 through our own bindgen bindings (build.rs), and a small
//! safe wrapper: a device whose error callback becomes Rust errors, scenes
//! with their flags and build quality, geometries (triangle meshes, sphere
//! points, oriented disc points) released when the scene is, and the single
//! ray and 8-wide packet queries.
//!
//! Embree answers `t` and the hit's primitive and barycentrics; everything the
//! trace contract reports beyond that (the point, the oriented normal, the
//! uv) is computed by this project's own geometry at the hit Embree found,
//! so the two paths differ only in what Embree decides.

#[allow(
    non_upper_case_globals,
    non_camel_case_types,
    non_snake_case,
    dead_code,
    missing_docs,
    unsafe_op_in_unsafe_fn,
    clippy::all
)]
pub mod ffi {
    include!(concat!(env!("OUT_DIR"), "/embree3.rs"));
}

mod scene;

use std::ffi::{c_char, c_void, CStr};
use std::fmt;
use std::sync::{Arc, Mutex};

use glam::Vec3;

pub use scene::{unsupported_note, EmbreeScene, EmbreeTracer};

use crate::geometry::Ray;

/// `RTC_INVALID_GEOMETRY_ID`, a cast macro bindgen does not emit.
pub const INVALID_GEOMETRY_ID: u32 = u32::MAX;

/// The ray mask bit of camera rays ([`Scene::intersect1`]): a geometry
/// whose mask lacks it (a mesh with `"float alpha" 0`) is not hit by them.
pub const CAMERA_RAYS: u32 = 1;

/// The ray mask bit of shadow rays ([`Scene::occluded1`],
/// [`Scene::intersect1_shadow`]): a geometry whose mask lacks it (a mesh
/// with `"float shadowalpha" 0`) casts no shadow.
pub const SHADOW_RAYS: u32 = 2;

/// The largest coordinate Embree 3 takes (its `FLT_LARGE`, `1.844e18`, about
/// `2^60.7`). A ray with an origin or direction component beyond it fails
/// Embree's `ray.valid()` assertion, which aborts the process; a vertex or a
/// sphere beyond it is dropped from the build without a word. Both are
/// refused here before they reach Embree.
pub const FLT_LARGE: f32 = 1.844e18;

/// Whether Embree takes `ray` (the check of Embree's `RayK::valid`: every
/// origin and direction component at most [`FLT_LARGE`] in magnitude, and
/// `tmax` not NaN); an error saying which component is out of range.
pub fn check_ray(ray: &Ray) -> Result<(), EmbreeError> {
    let parts = [("origin", ray.o), ("direction", ray.d)];
    for (what, v) in parts {
        // each component by itself: `max_element` would pass over a NaN
        if !v.to_array().iter().all(|x| x.abs() <= FLT_LARGE) {
            return Err(EmbreeError(format!(
                "the ray's {what} {v} is beyond Embree's range of ±{FLT_LARGE:e}; \
                 it is not given to Embree"
            )));
        }
    }
    if ray.tmax.is_nan() {
        return Err(EmbreeError("the ray's tmax is NaN".into()));
    }
    Ok(())
}

/// Whether Embree builds every one of `coords` (Embree's `isvalid`: each
/// strictly inside ±[`FLT_LARGE`]); an error naming `what` and the first
/// coordinate that is not.
pub fn check_coords(what: &str, coords: impl IntoIterator<Item = f32>) -> Result<(), EmbreeError> {
    match coords.into_iter().find(|x| !(x.abs() < FLT_LARGE)) {
        None => Ok(()),
        Some(x) => Err(EmbreeError(format!(
            "{what} has the coordinate {x:e}, beyond Embree's range of ±{FLT_LARGE:e} \
             (Embree would drop it without a word)"
        ))),
    }
}

fn vec_coords(v: &[Vec3]) -> impl Iterator<Item = f32> + '_ {
    v.iter().flat_map(|p| p.to_array())
}

/// An error Embree reported (through the device's error callback or
/// `rtcGetDeviceError`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct EmbreeError(pub String);

impl fmt::Display for EmbreeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Embree: {}", self.0)
    }
}

impl std::error::Error for EmbreeError {}

struct DeviceInner {
    raw: ffi::RTCDevice,
    // boxed so that its address, given to Embree as the callback's user
    // pointer, stays fixed
    errors: Box<Mutex<Vec<String>>>,
}

// Embree devices are thread-safe (the Embree 3 API documentation): handles
// may be shared across threads.
unsafe impl Send for DeviceInner {}
unsafe impl Sync for DeviceInner {}

impl Drop for DeviceInner {
    fn drop(&mut self) {
        // SAFETY: `raw` came from rtcNewDevice and is released once, here.
        unsafe { ffi::rtcReleaseDevice(self.raw) };
    }
}

unsafe extern "C" fn on_error(user: *mut c_void, code: ffi::RTCError, msg: *const c_char) {
    if user.is_null() {
        return;
    }
    // SAFETY: `user` is the address of the device's boxed error list, which
    // lives as long as the device.
    let errors = unsafe { &*(user as *const Mutex<Vec<String>>) };
    let text = if msg.is_null() {
        String::new()
    } else {
        // SAFETY: Embree passes a NUL-terminated message.
        unsafe { CStr::from_ptr(msg) }
            .to_string_lossy()
            .into_owned()
    };
    if let Ok(mut e) = errors.lock() {
        e.push(format!("{code:?}: {text}"));
    }
}

/// An Embree device.
#[derive(Clone)]
pub struct Device {
    inner: Arc<DeviceInner>,
}

impl fmt::Debug for Device {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("Device")
    }
}

/// An instruction set Embree's kernels can be pinned to (the `isa=` option
/// of `rtcNewDevice`'s configuration string). Embree picks its kernels by the
/// processor, and its floats differ between kernels by an ulp or so, so the
/// test suite runs once under every one the machine has
/// ([`Isa::available`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Isa {
    /// SSE2, the x86-64 baseline.
    Sse2,
    /// SSE4.2.
    Sse42,
    /// AVX (8-wide).
    Avx,
    /// AVX2 with FMA.
    Avx2,
    /// AVX-512 (the Skylake-X kernels).
    Avx512,
}

impl Isa {
    /// Every instruction set Embree 3 names, from the oldest.
    pub const ALL: [Isa; 5] = [Isa::Sse2, Isa::Sse42, Isa::Avx, Isa::Avx2, Isa::Avx512];

    /// The name in Embree's configuration string (`sse2`, `sse4.2`, `avx`,
    /// `avx2`, `avx512`).
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Isa::Sse2 => "sse2",
            Isa::Sse42 => "sse4.2",
            Isa::Avx => "avx",
            Isa::Avx2 => "avx2",
            Isa::Avx512 => "avx512",
        }
    }

    /// The instruction set named `name` (as [`Isa::name`] gives it); an
    /// error listing the names otherwise.
    pub fn parse(name: &str) -> Result<Isa, EmbreeError> {
        Isa::ALL
            .into_iter()
            .find(|i| i.name() == name)
            .ok_or_else(|| {
                let names: Vec<&str> = Isa::ALL.iter().map(|i| i.name()).collect();
                EmbreeError(format!(
                    "{ISA_ENV} is \"{name}\", not an Embree instruction set: one of {}",
                    names.join(", ")
                ))
            })
    }

    /// The instruction sets this Embree can be pinned to on this machine:
    /// those for which a device pinned to it is created. Embree refuses a set
    /// the processor lacks (`RTC_ERROR_UNSUPPORTED_CPU`); a set it was built
    /// without would run its best lower kernels instead (Debian's Embree 3.13
    /// has every one, SSE2 to AVX-512).
    #[must_use]
    pub fn available() -> Vec<Isa> {
        Isa::ALL
            .into_iter()
            .filter(|&i| Device::with_config(&format!("isa={}", i.name())).is_ok())
            .collect()
    }
}

/// What Embree runs on this machine, for a benchmark to print beside its
/// figures.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Kernels {
    /// Embree's version, as `3.13.5`.
    pub version: String,
    /// The instruction set of the kernels a [`Device::new`] runs: the one
    /// [`ISA_ENV`] pins, else Embree's own choice, the best of
    /// [`Isa::available`] (rtcNewDevice(3): without `isa=`, the best the
    /// processor supports of those Embree was built with).
    pub isa: Isa,
    /// Whether [`ISA_ENV`] pinned it.
    pub pinned: bool,
    /// The instruction sets Embree can run here.
    pub available: Vec<Isa>,
    /// Whether `rtcIntersect8` and `rtcIntersect16` run native packets
    /// (rather than smaller ones in turn).
    pub native: [bool; 2],
}

impl fmt::Display for Kernels {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let names: Vec<&str> = self.available.iter().map(|i| i.name()).collect();
        write!(
            f,
            "Embree {}: {} kernels ({}; native packets of 8: {}, of 16: {})",
            self.version,
            self.isa.name(),
            if self.pinned {
                format!("pinned by {ISA_ENV}")
            } else {
                format!("its choice, the best of {}", names.join(", "))
            },
            if self.native[0] { "yes" } else { "no" },
            if self.native[1] { "yes" } else { "no" },
        )
    }
}

/// What Embree runs on this machine ([`Kernels`]).
///
/// # Errors
/// A device that cannot be made, or an [`ISA_ENV`] this machine lacks.
pub fn kernels() -> Result<Kernels, EmbreeError> {
    let device = Device::new()?;
    let v = device.property(ffi::RTCDeviceProperty::RTC_DEVICE_PROPERTY_VERSION);
    let available = Isa::available();
    let pinned = isa_setting()?;
    let isa = pinned
        .or_else(|| available.last().copied())
        .ok_or_else(|| EmbreeError("Embree runs no instruction set here".into()))?;
    let native = [
        ffi::RTCDeviceProperty::RTC_DEVICE_PROPERTY_NATIVE_RAY8_SUPPORTED,
        ffi::RTCDeviceProperty::RTC_DEVICE_PROPERTY_NATIVE_RAY16_SUPPORTED,
    ]
    .map(|p| device.property(p) != 0);
    Ok(Kernels {
        version: format!("{}.{}.{}", v / 10000, v / 100 % 100, v % 100),
        isa,
        pinned: pinned.is_some(),
        available,
        native,
    })
}

/// The environment variable that pins every device [`Device::new`] makes to
/// one instruction set (a name of [`Isa::name`]); unset or empty, Embree
/// chooses. `./dev test` runs the whole suite once under each.
pub const ISA_ENV: &str = "ULPRAY_EMBREE_ISA";

/// What [`ISA_ENV`] asks for: `None` if unset or empty (Embree chooses), the
/// instruction set if it names one this machine has; an error naming the
/// variable and its value otherwise (the command line checks it before any
/// work, so that a run asked to be pinned is never quietly left unpinned or
/// without Embree).
pub fn isa_setting() -> Result<Option<Isa>, EmbreeError> {
    match std::env::var(ISA_ENV) {
        Ok(name) if !name.is_empty() => {
            let isa = Isa::parse(&name)?;
            Device::with_isa(isa).map_err(|e| {
                EmbreeError(format!(
                    "{ISA_ENV} is \"{name}\", which this machine lacks: {e}"
                ))
            })?;
            Ok(Some(isa))
        }
        _ => Ok(None),
    }
}

impl Device {
    /// A device with Embree's default configuration, or pinned to the
    /// instruction set that [`ISA_ENV`] names; an error if it names none.
    pub fn new() -> Result<Device, EmbreeError> {
        match std::env::var(ISA_ENV) {
            Ok(name) if !name.is_empty() => Device::with_isa(Isa::parse(&name)?),
            _ => Device::with_config(""),
        }
    }

    /// A device whose kernels are Embree's for `isa`; an error if the
    /// processor or this Embree lacks it.
    pub fn with_isa(isa: Isa) -> Result<Device, EmbreeError> {
        Device::with_config(&format!("isa={}", isa.name()))
            .map_err(|e| EmbreeError(format!("Embree pinned to {}: {}", isa.name(), e.0)))
    }

    /// A device made with `config`, Embree's configuration string
    /// (rtcNewDevice(3): `threads=`, `isa=`, `max_isa=`, `verbose=` ...);
    /// empty, the defaults.
    pub fn with_config(config: &str) -> Result<Device, EmbreeError> {
        let c = std::ffi::CString::new(config)
            .map_err(|_| EmbreeError("the configuration string holds a NUL byte".into()))?;
        // SAFETY: a null configuration means the defaults; otherwise a
        // NUL-terminated string that lives across the call.
        let raw = unsafe {
            ffi::rtcNewDevice(if config.is_empty() {
                std::ptr::null()
            } else {
                c.as_ptr()
            })
        };
        if raw.is_null() {
            // SAFETY: a null device asks for the error of device creation.
            let code = unsafe { ffi::rtcGetDeviceError(std::ptr::null_mut()) };
            return Err(EmbreeError(format!("rtcNewDevice failed: {code:?}")));
        }
        let inner = DeviceInner {
            raw,
            errors: Box::new(Mutex::new(Vec::new())),
        };
        let user = &*inner.errors as *const Mutex<Vec<String>> as *mut c_void;
        // SAFETY: the callback and its user pointer outlive the device.
        unsafe { ffi::rtcSetDeviceErrorFunction(raw, Some(on_error), user) };
        Ok(Device {
            inner: Arc::new(inner),
        })
    }

    /// A device property (rtcGetDeviceProperty(3)).
    fn property(&self, p: ffi::RTCDeviceProperty) -> isize {
        // SAFETY: a valid device and a property Embree 3 defines.
        unsafe { ffi::rtcGetDeviceProperty(self.inner.raw, p) }
    }

    /// Whether this Embree was built with ray masks.
    fn ray_masks(&self) -> bool {
        self.property(ffi::RTCDeviceProperty::RTC_DEVICE_PROPERTY_RAY_MASK_SUPPORTED) != 0
    }

    /// The errors reported since the last check, as one error.
    fn check(&self) -> Result<(), EmbreeError> {
        let mut e = self
            .inner
            .errors
            .lock()
            .map_err(|_| EmbreeError("error list poisoned".into()))?;
        if e.is_empty() {
            return Ok(());
        }
        let msg = e.join("; ");
        e.clear();
        Err(EmbreeError(msg))
    }
}

/// How Embree builds the BVH of a scene.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SceneConfig {
    /// `RTC_SCENE_FLAG_ROBUST`: avoid optimizations that lose hits at edges.
    pub robust: bool,
    /// `RTC_SCENE_FLAG_COMPACT`: a smaller BVH, slower to traverse.
    pub compact: bool,
    /// `RTC_BUILD_QUALITY_HIGH` rather than the default medium.
    pub high_quality: bool,
    /// Height fields as triangle meshes rather than `RTC_GEOMETRY_TYPE_GRID`
    /// (see [`scene::EmbreeScene`]).
    pub heightfields_as_triangles: bool,
    /// Catmull–Clark surfaces as Embree's own subdivision surfaces
    /// (`RTC_GEOMETRY_TYPE_SUBDIVISION` of the control mesh, tessellated at
    /// this rate on every edge), rather than as this project's refined
    /// triangles; `None`: the triangles.
    pub subdivision_surfaces: Option<u16>,
}

/// A hit as Embree reports it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RawHit {
    /// The ray parameter.
    pub t: f32,
    /// The geometry's id in the Embree scene.
    pub geom: u32,
    /// The primitive inside the geometry.
    pub prim: u32,
    /// Barycentric u, v (weights of the second and third vertex).
    pub u: f32,
    /// See `u`.
    pub v: f32,
    /// The unnormalized geometric normal.
    pub ng: Vec3,
    /// The instance's geometry id in the top scene, for a hit inside an
    /// instance ([`INVALID_GEOMETRY_ID`] otherwise).
    pub inst: u32,
}

/// A scene being built: attach geometries, then commit.
pub struct SceneBuilder {
    device: Device,
    raw: ffi::RTCScene,
    // the mask of the next geometry attached
    mask: u32,
}

/// A committed scene, ready for queries from any thread.
pub struct Scene {
    device: Device,
    raw: ffi::RTCScene,
}

// Committed Embree scenes may be queried from many threads at once.
unsafe impl Send for Scene {}
unsafe impl Sync for Scene {}

impl Drop for SceneBuilder {
    fn drop(&mut self) {
        if !self.raw.is_null() {
            // SAFETY: a scene handle from rtcNewScene, released once.
            unsafe { ffi::rtcReleaseScene(self.raw) };
        }
    }
}

impl Drop for Scene {
    fn drop(&mut self) {
        // SAFETY: a scene handle from rtcNewScene, released once.
        unsafe { ffi::rtcReleaseScene(self.raw) };
    }
}

impl fmt::Debug for Scene {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("embree::Scene")
    }
}

fn context() -> ffi::RTCIntersectContext {
    // rtcInitIntersectContext is a static inline function: written here.
    ffi::RTCIntersectContext {
        flags: ffi::RTCIntersectContextFlags_RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT,
        filter: None,
        instID: [INVALID_GEOMETRY_ID],
    }
}

/// The smallest `tnear` Embree accepts that keeps `t > 0` (Embree's range is
/// `[tnear, tfar]`, inclusive).
const TNEAR: f32 = f32::from_bits(1);

impl SceneBuilder {
    /// A new, empty scene.
    pub fn new(device: &Device, config: SceneConfig) -> Result<SceneBuilder, EmbreeError> {
        // SAFETY: a valid device.
        let raw = unsafe { ffi::rtcNewScene(device.inner.raw) };
        device.check()?;
        if raw.is_null() {
            return Err(EmbreeError("rtcNewScene failed".into()));
        }
        let mut flags = ffi::RTCSceneFlags_RTC_SCENE_FLAG_NONE;
        if config.robust {
            flags |= ffi::RTCSceneFlags_RTC_SCENE_FLAG_ROBUST;
        }
        if config.compact {
            flags |= ffi::RTCSceneFlags_RTC_SCENE_FLAG_COMPACT;
        }
        let quality = if config.high_quality {
            ffi::RTCBuildQuality_RTC_BUILD_QUALITY_HIGH
        } else {
            ffi::RTCBuildQuality_RTC_BUILD_QUALITY_MEDIUM
        };
        // SAFETY: a valid scene.
        unsafe {
            ffi::rtcSetSceneFlags(raw, flags);
            ffi::rtcSetSceneBuildQuality(raw, quality);
        }
        device.check()?;
        Ok(SceneBuilder {
            device: device.clone(),
            raw,
            mask: u32::MAX,
        })
    }

    /// The mask of the next geometry added (only that one; then back to
    /// every bit): a ray hits a geometry only where its own mask
    /// ([`CAMERA_RAYS`], [`SHADOW_RAYS`]) and the geometry's share a bit.
    /// Debian's Embree is built with ray masks
    /// (`RTC_DEVICE_PROPERTY_RAY_MASK_SUPPORTED` is 1); with an Embree
    /// built without them, adding a geometry with a narrower mask is an
    /// error rather than a mask silently ignored.
    pub fn mask_next(&mut self, mask: u32) {
        self.mask = mask;
    }

    /// Fills a new buffer of `count` items of `stride` bytes from `data`.
    fn buffer<T: Copy>(
        &self,
        geom: ffi::RTCGeometry,
        kind: ffi::RTCBufferType,
        format: ffi::RTCFormat,
        data: &[T],
    ) -> Result<(), EmbreeError> {
        let stride = std::mem::size_of::<T>();
        // SAFETY: a valid geometry; Embree allocates (with its padding) and
        // returns a buffer of data.len() items of `stride` bytes.
        let ptr =
            unsafe { ffi::rtcSetNewGeometryBuffer(geom, kind, 0, format, stride, data.len()) };
        self.device.check()?;
        if ptr.is_null() {
            return Err(EmbreeError(
                "rtcSetNewGeometryBuffer returned no buffer".into(),
            ));
        }
        // SAFETY: the buffer holds data.len() items of T's size; the copy is bytewise.
        unsafe { std::ptr::copy_nonoverlapping(data.as_ptr(), ptr as *mut T, data.len()) };
        Ok(())
    }

    fn attach(&mut self, geom: ffi::RTCGeometry) -> Result<u32, EmbreeError> {
        let mask = std::mem::replace(&mut self.mask, u32::MAX);
        if mask != u32::MAX && !self.device.ray_masks() {
            // SAFETY: a geometry of ours, not attached: released once.
            unsafe { ffi::rtcReleaseGeometry(geom) };
            return Err(EmbreeError(
                "this Embree is built without ray masks, so a geometry cannot be hidden from some rays".into(),
            ));
        }
        // SAFETY: a valid geometry and scene; the scene keeps its own
        // reference, so ours is released at once.
        let id = unsafe {
            ffi::rtcSetGeometryMask(geom, mask);
            ffi::rtcCommitGeometry(geom);
            let id = ffi::rtcAttachGeometry(self.raw, geom);
            ffi::rtcReleaseGeometry(geom);
            id
        };
        self.device.check()?;
        Ok(id)
    }

    fn new_geometry(&self, kind: ffi::RTCGeometryType) -> Result<ffi::RTCGeometry, EmbreeError> {
        // SAFETY: a valid device.
        let g = unsafe { ffi::rtcNewGeometry(self.device.inner.raw, kind) };
        self.device.check()?;
        if g.is_null() {
            return Err(EmbreeError("rtcNewGeometry failed".into()));
        }
        Ok(g)
    }

    /// A triangle mesh (world-space vertices); returns its geometry id. An
    /// error for a vertex beyond [`FLT_LARGE`].
    pub fn triangles(&mut self, vertices: &[Vec3], tris: &[[u32; 3]]) -> Result<u32, EmbreeError> {
        check_coords("a triangle mesh", vec_coords(vertices))?;
        let g = self.new_geometry(ffi::RTCGeometryType_RTC_GEOMETRY_TYPE_TRIANGLE)?;
        let v: Vec<[f32; 3]> = vertices.iter().map(|p| p.to_array()).collect();
        self.buffer(
            g,
            ffi::RTCBufferType_RTC_BUFFER_TYPE_VERTEX,
            ffi::RTCFormat_RTC_FORMAT_FLOAT3,
            &v,
        )?;
        self.buffer(
            g,
            ffi::RTCBufferType_RTC_BUFFER_TYPE_INDEX,
            ffi::RTCFormat_RTC_FORMAT_UINT3,
            tris,
        )?;
        self.attach(g)
    }

    /// The largest width or height of one Embree grid, in vertices.
    pub const GRID_MAX: usize = 32767;

    /// A grid of `width × height` world-space vertices, row by row
    /// (`RTC_GEOMETRY_TYPE_GRID`, one grid primitive): Embree splits each cell
    /// along its `(x+1, y)–(x, y+1)` diagonal. Errors: a side below 2 or above
    /// [`SceneBuilder::GRID_MAX`], or a vertex count other than `width·height`.
    pub fn grid(
        &mut self,
        vertices: &[Vec3],
        width: usize,
        height: usize,
    ) -> Result<u32, EmbreeError> {
        let side = 2..=Self::GRID_MAX;
        if !side.contains(&width) || !side.contains(&height) || vertices.len() != width * height {
            return Err(EmbreeError(format!(
                "a grid of {width} × {height} vertices ({} given) is not one Embree grid",
                vertices.len()
            )));
        }
        check_coords("a grid", vec_coords(vertices))?;
        let g = self.new_geometry(ffi::RTCGeometryType_RTC_GEOMETRY_TYPE_GRID)?;
        let v: Vec<[f32; 3]> = vertices.iter().map(|p| p.to_array()).collect();
        self.buffer(
            g,
            ffi::RTCBufferType_RTC_BUFFER_TYPE_VERTEX,
            ffi::RTCFormat_RTC_FORMAT_FLOAT3,
            &v,
        )?;
        let grid = ffi::RTCGrid {
            startVertexID: 0,
            stride: width as u32,
            width: width as u16,
            height: height as u16,
        };
        self.buffer(
            g,
            ffi::RTCBufferType_RTC_BUFFER_TYPE_GRID,
            ffi::RTCFormat_RTC_FORMAT_GRID,
            &[grid],
        )?;
        self.attach(g)
    }

    /// A Catmull–Clark subdivision surface (`RTC_GEOMETRY_TYPE_SUBDIVISION`):
    /// vertices, a vertex count per face, the faces' indices, creases as
    /// vertex pairs with a sharpness each, the boundary mode
    /// `RTC_SUBDIVISION_MODE_PIN_CORNERS` (boundaries as B-spline curves,
    /// boundary vertices with one face pinned, as this project's
    /// Catmull–Clark does), and the tessellation rate set on every edge
    /// explicitly (Embree's default is 2 in the code, 1 in its docs).
    pub fn subdivision(
        &mut self,
        vertices: &[Vec3],
        face_counts: &[u32],
        indices: &[u32],
        creases: &[([u32; 2], f32)],
        rate: f32,
    ) -> Result<u32, EmbreeError> {
        check_coords("a subdivision surface", vec_coords(vertices))?;
        let g = self.new_geometry(ffi::RTCGeometryType_RTC_GEOMETRY_TYPE_SUBDIVISION)?;
        let v: Vec<[f32; 3]> = vertices.iter().map(|p| p.to_array()).collect();
        self.buffer(
            g,
            ffi::RTCBufferType_RTC_BUFFER_TYPE_VERTEX,
            ffi::RTCFormat_RTC_FORMAT_FLOAT3,
            &v,
        )?;
        self.buffer(
            g,
            ffi::RTCBufferType_RTC_BUFFER_TYPE_FACE,
            ffi::RTCFormat_RTC_FORMAT_UINT,
            face_counts,
        )?;
        self.buffer(
            g,
            ffi::RTCBufferType_RTC_BUFFER_TYPE_INDEX,
            ffi::RTCFormat_RTC_FORMAT_UINT,
            indices,
        )?;
        let levels = vec![rate; indices.len()];
        self.buffer(
            g,
            ffi::RTCBufferType_RTC_BUFFER_TYPE_LEVEL,
            ffi::RTCFormat_RTC_FORMAT_FLOAT,
            &levels,
        )?;
        if !creases.is_empty() {
            let e: Vec<[u32; 2]> = creases.iter().map(|c| c.0).collect();
            let w: Vec<f32> = creases.iter().map(|c| c.1).collect();
            self.buffer(
                g,
                ffi::RTCBufferType_RTC_BUFFER_TYPE_EDGE_CREASE_INDEX,
                ffi::RTCFormat_RTC_FORMAT_UINT2,
                &e,
            )?;
            self.buffer(
                g,
                ffi::RTCBufferType_RTC_BUFFER_TYPE_EDGE_CREASE_WEIGHT,
                ffi::RTCFormat_RTC_FORMAT_FLOAT,
                &w,
            )?;
        }
        // SAFETY: a valid subdivision geometry; topology 0 is its only one.
        unsafe {
            ffi::rtcSetGeometrySubdivisionMode(
                g,
                0,
                ffi::RTCSubdivisionMode_RTC_SUBDIVISION_MODE_PIN_CORNERS,
            );
        }
        self.device.check()?;
        self.attach(g)
    }

    /// Spheres given as `[x, y, z, radius]`; returns the geometry id. An
    /// error for a centre or radius beyond [`FLT_LARGE`].
    pub fn spheres(&mut self, spheres: &[[f32; 4]]) -> Result<u32, EmbreeError> {
        check_coords("a sphere", spheres.iter().flatten().copied())?;
        let g = self.new_geometry(ffi::RTCGeometryType_RTC_GEOMETRY_TYPE_SPHERE_POINT)?;
        self.buffer(
            g,
            ffi::RTCBufferType_RTC_BUFFER_TYPE_VERTEX,
            ffi::RTCFormat_RTC_FORMAT_FLOAT4,
            spheres,
        )?;
        self.attach(g)
    }

    /// Discs given as `[x, y, z, radius]` and a normal each; returns the
    /// geometry id. An error for a centre or radius beyond [`FLT_LARGE`].
    pub fn discs(&mut self, discs: &[[f32; 4]], normals: &[Vec3]) -> Result<u32, EmbreeError> {
        check_coords("a disc", discs.iter().flatten().copied())?;
        let g = self.new_geometry(ffi::RTCGeometryType_RTC_GEOMETRY_TYPE_ORIENTED_DISC_POINT)?;
        self.buffer(
            g,
            ffi::RTCBufferType_RTC_BUFFER_TYPE_VERTEX,
            ffi::RTCFormat_RTC_FORMAT_FLOAT4,
            discs,
        )?;
        let n: Vec<[f32; 3]> = normals.iter().map(|p| p.to_array()).collect();
        self.buffer(
            g,
            ffi::RTCBufferType_RTC_BUFFER_TYPE_NORMAL,
            ffi::RTCFormat_RTC_FORMAT_FLOAT3,
            &n,
        )?;
        self.attach(g)
    }

    /// An instance of a committed scene under an affine transform (`m`: the
    /// 3×4 matrix column by column); returns its geometry id.
    pub fn instance(&mut self, child: &Scene, m: [f32; 12]) -> Result<u32, EmbreeError> {
        check_coords("an instance transform", m)?;
        let g = self.new_geometry(ffi::RTCGeometryType_RTC_GEOMETRY_TYPE_INSTANCE)?;
        // SAFETY: a valid geometry and committed child scene; Embree copies
        // the 12 floats.
        unsafe {
            ffi::rtcSetGeometryInstancedScene(g, child.raw);
            ffi::rtcSetGeometryTransform(
                g,
                0,
                ffi::RTCFormat_RTC_FORMAT_FLOAT3X4_COLUMN_MAJOR,
                m.as_ptr() as *const c_void,
            );
        }
        self.device.check()?;
        self.attach(g)
    }

    /// Builds the BVH.
    pub fn commit(mut self) -> Result<Scene, EmbreeError> {
        // SAFETY: a valid scene.
        unsafe { ffi::rtcCommitScene(self.raw) };
        self.device.check()?;
        let raw = std::mem::replace(&mut self.raw, std::ptr::null_mut());
        Ok(Scene {
            device: self.device.clone(),
            raw,
        })
    }
}

fn rtc_ray(r: &Ray, mask: u32) -> ffi::RTCRay {
    ffi::RTCRay {
        org_x: r.o.x,
        org_y: r.o.y,
        org_z: r.o.z,
        tnear: TNEAR,
        dir_x: r.d.x,
        dir_y: r.d.y,
        dir_z: r.d.z,
        time: 0.0,
        tfar: r.tmax,
        mask,
        id: 0,
        flags: 0,
    }
}

impl Scene {
    /// The nearest hit in `(0, tmax]` of a camera ray (`rtcIntersect1`,
    /// mask [`CAMERA_RAYS`]); an error, before Embree sees it, for a ray
    /// Embree does not take ([`check_ray`]).
    pub fn intersect1(&self, ray: &Ray) -> Result<Option<RawHit>, EmbreeError> {
        self.intersect1_masked(ray, CAMERA_RAYS, TNEAR)
    }

    /// [`Scene::intersect1`] for a shadow ray (mask [`SHADOW_RAYS`]), hits
    /// at `t >= tnear` only (see [`Scene::occluded1_from`]).
    pub fn intersect1_shadow(&self, ray: &Ray, tnear: f32) -> Result<Option<RawHit>, EmbreeError> {
        self.intersect1_masked(ray, SHADOW_RAYS, tnear)
    }

    fn intersect1_masked(
        &self,
        ray: &Ray,
        mask: u32,
        tnear: f32,
    ) -> Result<Option<RawHit>, EmbreeError> {
        check_ray(ray)?;
        let mut ray_in = rtc_ray(ray, mask);
        ray_in.tnear = tnear.max(TNEAR);
        let mut rh = ffi::RTCRayHit {
            ray: ray_in,
            hit: ffi::RTCHit {
                geomID: INVALID_GEOMETRY_ID,
                primID: INVALID_GEOMETRY_ID,
                instID: [INVALID_GEOMETRY_ID],
                ..Default::default()
            },
        };
        let mut ctx = context();
        // SAFETY: a committed scene; the ray-hit is aligned (repr(align(16))).
        unsafe { ffi::rtcIntersect1(self.raw, &mut ctx, &mut rh) };
        Ok((rh.hit.geomID != INVALID_GEOMETRY_ID).then(|| RawHit {
            t: rh.ray.tfar,
            geom: rh.hit.geomID,
            prim: rh.hit.primID,
            u: rh.hit.u,
            v: rh.hit.v,
            ng: Vec3::new(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z),
            inst: rh.hit.instID[0],
        }))
    }

    /// Whether anything is hit in `(0, tmax]` by a shadow ray
    /// (`rtcOccluded1`, mask [`SHADOW_RAYS`]); an error for a ray Embree
    /// does not take ([`check_ray`]).
    pub fn occluded1(&self, ray: &Ray) -> Result<bool, EmbreeError> {
        self.occluded1_from(ray, TNEAR)
    }

    /// [`Scene::occluded1`] counting only hits at `t >= tnear` (a shadow
    /// ray leaving a surface: Embree does not promise that a ray started a
    /// few ulps off a triangle misses it).
    pub fn occluded1_from(&self, ray: &Ray, tnear: f32) -> Result<bool, EmbreeError> {
        check_ray(ray)?;
        let mut r = rtc_ray(ray, SHADOW_RAYS);
        r.tnear = tnear.max(TNEAR);
        let mut ctx = context();
        // SAFETY: a committed scene; the ray is aligned.
        unsafe { ffi::rtcOccluded1(self.raw, &mut ctx, &mut r) };
        Ok(r.tfar == f32::NEG_INFINITY)
    }

    /// Up to 8 camera rays at once (`rtcIntersect8`); lanes past `rays.len()` are
    /// masked off. An error if any of the rays is one Embree does not take
    /// ([`check_ray`]).
    pub fn intersect8(&self, rays: &[Ray]) -> Result<[Option<RawHit>; 8], EmbreeError> {
        let n = rays.len().min(8);
        for r in rays.iter().take(n) {
            check_ray(r)?;
        }
        let mut valid = [0i32; 8];
        let mut rh = ffi::RTCRayHit8::default();
        for (i, r) in rays.iter().take(n).enumerate() {
            valid[i] = -1;
            rh.ray.org_x[i] = r.o.x;
            rh.ray.org_y[i] = r.o.y;
            rh.ray.org_z[i] = r.o.z;
            rh.ray.dir_x[i] = r.d.x;
            rh.ray.dir_y[i] = r.d.y;
            rh.ray.dir_z[i] = r.d.z;
            rh.ray.tnear[i] = TNEAR;
            rh.ray.tfar[i] = r.tmax;
            rh.ray.mask[i] = CAMERA_RAYS;
            rh.hit.geomID[i] = INVALID_GEOMETRY_ID;
            rh.hit.instID[0][i] = INVALID_GEOMETRY_ID;
        }
        let mut ctx = context();
        // SAFETY: a committed scene; the packet is 32-byte aligned
        // (repr(align(32))) and `valid` masks the unused lanes.
        unsafe { ffi::rtcIntersect8(valid.as_ptr(), self.raw, &mut ctx, &mut rh) };
        Ok(std::array::from_fn(|i| {
            (i < n && rh.hit.geomID[i] != INVALID_GEOMETRY_ID).then(|| RawHit {
                t: rh.ray.tfar[i],
                geom: rh.hit.geomID[i],
                prim: rh.hit.primID[i],
                u: rh.hit.u[i],
                v: rh.hit.v[i],
                ng: Vec3::new(rh.hit.Ng_x[i], rh.hit.Ng_y[i], rh.hit.Ng_z[i]),
                inst: rh.hit.instID[0][i],
            })
        }))
    }

    /// Errors Embree reported since the last check.
    pub fn check(&self) -> Result<(), EmbreeError> {
        self.device.check()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numeric::next_up;

    /// What a benchmark prints of Embree: the library's version as its
    /// header gives it, kernels of an instruction set the machine runs (the
    /// pinned one where ISA_ENV pins one), and a line that names both.
    #[test]
    fn the_kernels_are_named_as_embree_runs_them() {
        let k = kernels().unwrap();
        let header =
            std::str::from_utf8(&ffi::RTC_VERSION_STRING[..ffi::RTC_VERSION_STRING.len() - 1])
                .unwrap();
        assert_eq!(k.version, header);
        assert!(k.available.contains(&k.isa), "{k:?}");
        assert!(Device::with_isa(k.isa).is_ok());
        assert_eq!(k.pinned, isa_setting().unwrap().is_some());
        if !k.pinned {
            // nothing above the chosen one runs here
            assert!(Isa::ALL
                .iter()
                .skip_while(|i| **i != k.isa)
                .skip(1)
                .all(|i| !k.available.contains(i)));
        }
        let line = k.to_string();
        assert!(
            line.contains(&k.version) && line.contains(k.isa.name()),
            "{line}"
        );
    }

    /// Every name parses back to its instruction set, an unknown one is an
    /// error that lists the names, SSE2 (the x86-64 baseline) is always
    /// available, and a device pinned to an instruction set the processor
    /// lacks is refused, not silently made with another.
    #[test]
    fn instruction_sets_are_named_found_and_pinned() {
        for isa in Isa::ALL {
            assert_eq!(Isa::parse(isa.name()), Ok(isa));
        }
        let e = Isa::parse("avx3").unwrap_err();
        assert!(
            e.0.contains(ISA_ENV) && e.0.contains("\"avx3\"") && e.0.contains("sse4.2"),
            "{e}"
        );
        let have = Isa::available();
        assert!(have.contains(&Isa::Sse2), "{have:?}");
        // Embree's list is the processor's: a set it has is offered, and a
        // set whose instructions the processor lacks is refused
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::is_x86_feature_detected as has;
            assert_eq!(have.contains(&Isa::Sse42), has!("sse4.2"), "{have:?}");
            assert_eq!(have.contains(&Isa::Avx), has!("avx"), "{have:?}");
            if have.contains(&Isa::Avx2) {
                assert!(has!("avx2") && has!("fma"), "{have:?}");
            }
            if have.contains(&Isa::Avx512) {
                assert!(has!("avx512f"), "{have:?}");
            }
            if !has!("avx2") {
                assert!(!have.contains(&Isa::Avx2), "{have:?}");
            }
            if !has!("avx512f") {
                assert!(!have.contains(&Isa::Avx512), "{have:?}");
            }
        }
        for isa in Isa::ALL {
            assert_eq!(
                Device::with_isa(isa).is_ok(),
                have.contains(&isa),
                "{isa:?}"
            );
        }
        // the suite's runs under a pinned set (scripts/test.sh) really are
        if let Ok(name) = std::env::var(ISA_ENV) {
            if !name.is_empty() {
                assert!(have.contains(&Isa::parse(&name).unwrap()), "{name}");
                assert!(Device::new().is_ok());
                assert_eq!(isa_setting(), Ok(Isa::parse(&name).ok()));
            }
        }
    }

    /// The check is Embree's own boundary: a ray at exactly `FLT_LARGE`
    /// goes to Embree and comes back (a check one ulp too loose would let
    /// Embree's assertion abort this test process), one ulp beyond it is
    /// refused, and so are NaN components.
    #[test]
    fn check_ray_is_embrees_valid_to_the_ulp() {
        let device = Device::new().unwrap();
        let mut b = SceneBuilder::new(&device, SceneConfig::default()).unwrap();
        b.spheres(&[[0.0, 0.0, 0.0, 1.0]]).unwrap();
        let scene = b.commit().unwrap();
        let edge = Ray::new(Vec3::new(0.0, 0.0, -5.0), Vec3::new(0.0, 0.0, FLT_LARGE));
        assert!(scene.intersect1(&edge).unwrap().is_some());
        assert!(scene.occluded1(&edge).unwrap());
        // from 1.8e18 away the unit sphere is lost in Embree's rounding; what
        // matters is that Embree takes the ray
        let far = Ray::new(Vec3::new(FLT_LARGE, 0.0, 0.0), -Vec3::X);
        assert!(scene.intersect1(&far).is_ok());
        assert!(scene.intersect8(&[edge, far]).is_ok());
        let beyond = next_up(FLT_LARGE);
        let bad = [
            Ray::new(Vec3::new(0.0, 0.0, -beyond), Vec3::Z),
            Ray::new(Vec3::new(0.0, 0.0, -5.0), Vec3::new(0.0, 0.0, beyond)),
            Ray::new(Vec3::new(f32::NAN, 0.0, -5.0), Vec3::Z),
            Ray::with_tmax(Vec3::new(0.0, 0.0, -5.0), Vec3::Z, f32::NAN),
        ];
        for r in &bad {
            assert!(check_ray(r).is_err(), "{r:?}");
            assert!(scene.intersect1(r).is_err());
            assert!(scene.occluded1(r).is_err());
            assert!(scene.intersect8(&[edge, *r]).is_err());
        }
        assert!(check_coords("v", [-beyond]).is_err());
        assert!(check_coords("v", [FLT_LARGE]).is_err());
        assert!(check_coords("v", [crate::numeric::next_down(FLT_LARGE)]).is_ok());
    }
}
