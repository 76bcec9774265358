//! Shape ids, and the local differential geometry of a surface at a hit point.
//!
//! A leaf module (it depends on `geometry` only): shapes, accelerators and the
//! scene all speak of ids and hits, so these live below all of them.

use std::fmt;

use glam::Vec3;

use crate::geometry::Transform;

/// A shape's identity: unique within a scene, starting at 1; 0 means "no shape".
///
/// Ids are handed out by the scene in the order its `Shape` directives appear
/// (see [`ShapeIds`]), not from a process-wide counter, so that the same file
/// always gives the same ids.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct ShapeId(pub u32);

impl ShapeId {
    /// "No shape".
    pub const NONE: ShapeId = ShapeId(0);
}

impl fmt::Display for ShapeId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.0)
    }
}

/// Hands out shape ids 1, 2, 3, ...
#[derive(Debug)]
pub struct ShapeIds(u32);

impl Default for ShapeIds {
    fn default() -> Self {
        Self(1)
    }
}

impl ShapeIds {
    /// The next unused id.
    pub fn next_id(&mut self) -> ShapeId {
        let id = ShapeId(self.0);
        self.0 += 1;
        id
    }
}

/// Everything about a surface point that the rest of a renderer needs,
/// self-contained so that no one has to go back to the shape.
///
/// `n` is the unit geometric normal: `dpdu × dpdv` normalized, flipped once
/// for `ReverseOrientation` and once for a handedness-swapping transform.
/// `dndu`, `dndv` come from the Weingarten equations. Where the parameterization
/// is singular (a pole, an apex) `dpdu`, `dpdv` are an orthonormal frame about
/// the limit normal and `dndu = dndv = 0`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DifferentialGeometry {
    /// The point.
    pub p: Vec3,
    /// The shape's parametric coordinates.
    pub u: f32,
    /// See `u`.
    pub v: f32,
    /// ∂p/∂u.
    pub dpdu: Vec3,
    /// ∂p/∂v.
    pub dpdv: Vec3,
    /// Unit geometric normal, oriented as described above.
    pub n: Vec3,
    /// ∂n/∂u.
    pub dndu: Vec3,
    /// ∂n/∂v.
    pub dndv: Vec3,
    /// The shape hit.
    pub shape: ShapeId,
    /// The primitive inside the shape (0 for a quadric; the triangle for a mesh).
    pub prim: u32,
}

impl DifferentialGeometry {
    /// Moves object-space geometry to world space: the point and tangents as
    /// points and vectors, the normal and its derivatives by the inverse
    /// transpose, the normal renormalized (its orientation is kept: flips are
    /// applied in object space, before this).
    #[must_use]
    pub fn transformed(&self, t: &Transform) -> DifferentialGeometry {
        let n = unit(t.normal(self.n));
        DifferentialGeometry {
            // in f64, rounded once: a far translation adds half an ulp
            p: t.point_f64(self.p.as_dvec3()).as_vec3(),
            u: self.u,
            v: self.v,
            dpdu: t.vector(self.dpdu),
            dpdv: t.vector(self.dpdv),
            n: if n == Vec3::ZERO { self.n } else { n },
            dndu: t.normal(self.dndu),
            dndv: t.normal(self.dndv),
            shape: self.shape,
            prim: self.prim,
        }
    }
}

/// `v` over its length, for any finite `v`: divided by its largest
/// component first, so that a normal scaled by 10²² or 10⁻²² (whose squared
/// length overflows or falls into the subnormals) still comes out of unit
/// length; zero for a zero or non-finite `v`.
#[must_use]
pub fn unit(v: Vec3) -> Vec3 {
    let m = v.abs().max_element();
    if !(m > 0.0) || !m.is_finite() {
        return Vec3::ZERO;
    }
    (v / m).normalize_or_zero()
}

/// The nearest hit without its differential geometry: what a shadow-free
/// visibility query or a differential test against Embree needs, and what
/// `rtcIntersect1` answers (`t`, the geometry and primitive ids, the
/// barycentrics, a geometric normal). Meshes answer it without building
/// the differential geometry ([`Shape::intersect_basic`](crate::Shape::intersect_basic));
/// its `t`, shape and primitive are those of the full [`Hit`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NearestHit {
    /// The ray parameter, `0 < t <= tmax`.
    pub t: f32,
    /// The shape hit.
    pub shape: ShapeId,
    /// The primitive's number within the shape (a triangle's index in the
    /// file), as [`DifferentialGeometry::prim`].
    pub prim: u32,
    /// The barycentric coordinates of the hit, for a triangle.
    pub barycentric: Option<[f32; 3]>,
    /// A triangle's `(p0 − p2) × (p1 − p2)`, neither normalized nor
    /// oriented (as Embree's `Ng`); another shape's unit normal, oriented as
    /// the full hit's.
    pub ng: Vec3,
}

impl NearestHit {
    /// The basic part of a full hit (`ng` its unit normal).
    #[must_use]
    pub fn of(h: &Hit) -> NearestHit {
        NearestHit {
            t: h.t,
            shape: h.dg.shape,
            prim: h.dg.prim,
            barycentric: h.barycentric,
            ng: h.dg.n,
        }
    }
}

/// A hit: the ray parameter and the geometry there, in world space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// The ray parameter, `0 < t <= tmax`.
    pub t: f32,
    /// The geometry at `ray.at(t)`.
    pub dg: DifferentialGeometry,
    /// Per-axis bound on `|p − p_exact|` in world space, where the method
    /// computes one as it goes (triangles, the interval method, the
    /// certified method's decided hits); `None` otherwise, and
    /// [`Shape::spawn_error`](crate::Shape::spawn_error) gives one when a ray
    /// is to be spawned.
    pub p_error: Option<Vec3>,
    /// The barycentric coordinates of the hit, for a triangle.
    pub barycentric: Option<[f32; 3]>,
}
