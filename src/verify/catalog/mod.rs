//! The catalog of stiff and extreme cases: named, seeded, reproducible
//! generators of (shape, ray) pairs, shared by the property tests and the
//! report. Each family says what it stresses and why.

use std::f64::consts::PI;
use std::sync::Arc;

use glam::{DMat4, DVec3, Vec3};

use crate::geometry::{build, Ray, Transform};
pub use crate::numeric::Rng;
use crate::shape::{Shape, ShapeCommon, ShapeId, ShapeKind};
use crate::shapes::QuadricRef;
use crate::shapes::{
    Cone, Cylinder, Disk, Hyperboloid, MeshInput, Paraboloid, Quadric, Sphere, TriangleMesh,
};

mod scenes;
use scenes::{csg_ray, csg_variants, fractals, one_mesh, surfel_ray, surfel_variants};
pub(crate) use scenes::{patches, subdivision_surfaces, terrains};

/// The six quadrics, each in a canonical size-`s` form.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Kind {
    /// Radius `s`.
    Sphere,
    /// Radius `s`, `z ∈ [−s, s]`.
    Cylinder,
    /// Radius `s`, inner radius `s/4`, in the plane `z = 0`.
    Disk,
    /// Height `1.5 s`, radius `s`.
    Cone,
    /// Radius `s` at `zmax = 1.5 s`.
    Paraboloid,
    /// The segment `(s, −s/2, −s) → (0.6 s, s, s)` swept about z.
    Hyperboloid,
    /// A triangle mesh (the triangle families' shapes: a fan, slivers, ...).
    Mesh,
    /// A point cloud of surfels.
    Surfels,
    /// A csg shape (a ball and a cube combined).
    Csg,
}

impl Kind {
    /// The six quadric kinds (what the quadric families are measured on).
    pub const QUADRICS: [Kind; 6] = [
        Kind::Sphere,
        Kind::Cylinder,
        Kind::Disk,
        Kind::Cone,
        Kind::Paraboloid,
        Kind::Hyperboloid,
    ];

    /// Every kind: the quadrics, then meshes, point clouds and csg shapes.
    pub const ALL: [Kind; 9] = [
        Kind::Sphere,
        Kind::Cylinder,
        Kind::Disk,
        Kind::Cone,
        Kind::Paraboloid,
        Kind::Hyperboloid,
        Kind::Mesh,
        Kind::Surfels,
        Kind::Csg,
    ];

    /// The shape's name in scene files.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Kind::Sphere => "sphere",
            Kind::Cylinder => "cylinder",
            Kind::Disk => "disk",
            Kind::Cone => "cone",
            Kind::Paraboloid => "paraboloid",
            Kind::Hyperboloid => "hyperboloid",
            Kind::Mesh => "mesh",
            Kind::Surfels => "surfels",
            Kind::Csg => "csg",
        }
    }

    /// The kind of a shape name.
    #[must_use]
    pub fn from_name(s: &str) -> Option<Kind> {
        Kind::ALL.into_iter().find(|k| k.name() == s)
    }

    /// The kinds a placed shape is measured as: its quadric, `Mesh` for
    /// every shape traced as a triangle mesh, its prototype's kinds for an
    /// instance (without refining it).
    #[must_use]
    pub fn of(shape: &dyn Shape) -> Vec<Kind> {
        match shape.kind() {
            ShapeKind::Quadric(q) => vec![match q {
                QuadricRef::Sphere(_) => Kind::Sphere,
                QuadricRef::Cylinder(_) => Kind::Cylinder,
                QuadricRef::Disk(_) => Kind::Disk,
                QuadricRef::Cone(_) => Kind::Cone,
                QuadricRef::Paraboloid(_) => Kind::Paraboloid,
                QuadricRef::Hyperboloid(_) => Kind::Hyperboloid,
            }],
            ShapeKind::Refined(_) => vec![Kind::Mesh],
            ShapeKind::Surfels(_) => vec![Kind::Surfels],
            ShapeKind::Csg(_) => vec![Kind::Csg],
            ShapeKind::Instance(i) => i
                .prototype()
                .shapes
                .iter()
                .flat_map(|p| Kind::of(p.shape.as_ref()))
                .collect(),
        }
    }

    /// The methods that apply to this kind of shape.
    #[must_use]
    pub fn methods(self) -> &'static [crate::method::Method] {
        match self {
            Kind::Mesh => &crate::method::Method::TRIANGLE,
            // every f32 method is the one disc test
            Kind::Surfels => &[
                crate::method::Method::QForm,
                crate::method::Method::Certified,
            ],
            // the sphere's root methods (its triangles take the watertight test)
            Kind::Csg => &[
                crate::method::Method::Textbook,
                crate::method::Method::QForm,
                crate::method::Method::HearnBakerQForm,
                crate::method::Method::Certified,
            ],
            Kind::Sphere
            | Kind::Cylinder
            | Kind::Disk
            | Kind::Cone
            | Kind::Paraboloid
            | Kind::Hyperboloid => &crate::method::Method::QUADRIC,
        }
    }
}

/// A family of cases.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Family {
    /// The ordinary case: origins 3 to 8 sizes away, aimed into the shape's
    /// box. Every method's baseline.
    Random,
    /// Origins 10² to 10⁷ sizes away: `b²` and `4ac` grow with `|o|²` while
    /// their difference does not, so the discriminant cancels.
    FarOrigin,
    /// Origins on the surface (rounded to `f32`), as spawned shadow and
    /// reflection rays have: one root is near 0 and the textbook formula
    /// computes it by subtracting nearly equal numbers.
    NearSurface,
    /// Rays passing within `r·10⁻⁷` to `r·10⁻²` of the silhouette, inside or
    /// outside: the discriminant is near 0 and its sign decides hit or miss.
    Grazing,
    /// The random family with shape and rays scaled by 10⁻⁶ to 10⁶: a method
    /// with absolute epsilons or unscaled constants breaks here.
    Scale,
    /// Rays parallel or nearly parallel to the axis (cylinder, paraboloid) or
    /// to a surface line or asymptote (cone, hyperboloid): `a = 0` or tiny,
    /// where `q/a` and the textbook `/2a` divide by (almost) zero.
    AxisParallel,
    /// Partial shapes hit within a relative 10⁻⁷ to 10⁻² of `zmin`, `zmax`
    /// or `phimax`, from both sides: the clip decision, and the fall-through
    /// to the far root, hinge on the last bits of the hit point.
    ClipBoundary,
    /// Rays at the cone's tip, the paraboloid's apex, the hyperboloid's waist,
    /// the sphere's poles, the disk's centre: where the parameterization is
    /// singular and `dpdu × dpdv` vanishes.
    Apex,
    /// Tiny shapes (size 10⁻³⁸ to 10⁻³⁰, squares in the subnormals or zero)
    /// and origins 10¹⁷ to 10²⁰ away (squares near or past `f32::MAX`).
    ExtremeValues,
    /// Shapes under near-singular scales (one axis 10⁻⁴ to 1), rotations and
    /// translations up to 10⁶: the `f32` inverse transform's error.
    Transforms,
    /// Meshes: a fan of six triangles about a raised centre, rays from 3 to 8
    /// sizes away into its box. The triangle methods' baseline.
    TriRandom,
    /// Slivers: triangles 10³ to 10⁷ times longer than wide, hit inside. The
    /// edge functions and the determinant become small and cancel.
    Sliver,
    /// Rays through the fan's edges and vertices, where two or six triangles
    /// meet and a non-watertight test lets rays through (cracks).
    EdgeVertex,
    /// The fan 10³ to 10⁶ from the origin, rays from nearby: the vertices'
    /// magnitude swamps the triangle's size.
    FarMesh,
    /// Triangles whose vertex coordinates range from 10⁻⁶ to 10⁶ in
    /// magnitude within one triangle, in the manner of pbrt's Triangle.BadCases.
    MixedMagnitude,
    /// Height fields (a smooth terrain, one with spikes, a flat one 10⁴ from
    /// the origin), rays 0.05° to 2° above the local plane aimed at cell
    /// edges and diagonals: cells seen edge-on.
    Terrain,
    /// NURBS surfaces refined by pbrt-v3's dicing (a bicubic bump, a rational
    /// quarter cylinder, a patch with a pole), rays into their box: the
    /// tessellation's triangles as the exact answer sees them.
    Patch,
    /// Subdivision surfaces (Loop on an icosahedron, valence 5, and on a fan
    /// of valence 9 with its rim on the boundary; the butterfly on an
    /// octahedron; Catmull–Clark on a cube, valence 3), three levels, rays
    /// into their box: the refined meshes around extraordinary vertices.
    Subdiv,
    /// Fractals: Menger sponges of depth 2 and 3 (one rotated, one 10⁴ from
    /// the origin), rays from all around at the edges and corners where the
    /// instanced cubes meet (the seams between copies), and a fractal
    /// terrain seen edge-on as in `terrain`.
    FractalSeams,
    /// Point clouds of surfels sampled from a sphere (at the origin, 10⁴
    /// from it, and scaled and rotated), rays from outside, from the centre
    /// and at points on the discs' rims: where a disc ends, the `f32` test
    /// decides by rounding.
    SurfelRims,
    /// A unit ball and a cube of side 1.6 combined (their intersection, the
    /// cube minus the ball, and their union 10³ from the origin, rotated),
    /// rays from all around at the seams where the ball meets the cube's
    /// faces, and into the shapes' boxes: which operand's surface comes
    /// first is decided there by rounding.
    CsgSeams,
}

impl Family {
    /// The triangle families (shape kind [`Kind::Mesh`]).
    pub const TRIANGLE: [Family; 9] = [
        Family::TriRandom,
        Family::Sliver,
        Family::EdgeVertex,
        Family::FarMesh,
        Family::MixedMagnitude,
        Family::Terrain,
        Family::Patch,
        Family::Subdiv,
        Family::FractalSeams,
    ];

    /// The point cloud families (shape kind [`Kind::Surfels`]).
    pub const POINT: [Family; 1] = [Family::SurfelRims];

    /// The constructive solid geometry families (shape kind [`Kind::Csg`]).
    pub const CSG: [Family; 1] = [Family::CsgSeams];

    /// Whether this is a triangle family.
    #[must_use]
    pub fn is_triangle(self) -> bool {
        Family::TRIANGLE.contains(&self)
    }

    /// Whether the family applies to the kind (triangle families to meshes,
    /// the others to quadrics).
    #[must_use]
    pub fn applies_to(self, kind: Kind) -> bool {
        if Family::POINT.contains(&self) {
            return kind == Kind::Surfels;
        }
        if Family::CSG.contains(&self) {
            return kind == Kind::Csg;
        }
        !matches!(kind, Kind::Surfels | Kind::Csg) && self.is_triangle() == (kind == Kind::Mesh)
    }

    /// Every quadric family.
    pub const ALL: [Family; 10] = [
        Family::Random,
        Family::FarOrigin,
        Family::NearSurface,
        Family::Grazing,
        Family::Scale,
        Family::AxisParallel,
        Family::ClipBoundary,
        Family::Apex,
        Family::ExtremeValues,
        Family::Transforms,
    ];

    /// The family's name.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Family::Random => "random",
            Family::FarOrigin => "far_origin",
            Family::NearSurface => "near_surface",
            Family::Grazing => "grazing",
            Family::Scale => "scale",
            Family::AxisParallel => "axis_parallel",
            Family::ClipBoundary => "clip_boundary",
            Family::Apex => "apex",
            Family::ExtremeValues => "extreme_values",
            Family::Transforms => "transforms",
            Family::TriRandom => "tri_random",
            Family::Sliver => "sliver",
            Family::EdgeVertex => "edge_vertex",
            Family::FarMesh => "far_mesh",
            Family::MixedMagnitude => "mixed_magnitude",
            Family::Terrain => "terrain",
            Family::Patch => "patch",
            Family::Subdiv => "subdiv",
            Family::FractalSeams => "fractal_seams",
            Family::SurfelRims => "surfel_rims",
            Family::CsgSeams => "csg_seams",
        }
    }

    /// The family of a name.
    #[must_use]
    pub fn from_name(s: &str) -> Option<Family> {
        Family::ALL
            .into_iter()
            .chain(Family::TRIANGLE)
            .chain(Family::POINT)
            .chain(Family::CSG)
            .find(|f| f.name() == s)
    }
}

/// One case: a placed shape and a world-space ray.
#[derive(Clone, Debug)]
pub struct Case {
    /// The shape.
    pub shape: Arc<dyn Shape>,
    /// The ray.
    pub ray: Ray,
    /// Which of the family's shape variants (see [`Variant`]) the shape is.
    pub variant: usize,
}

/// One shape of a family: most families use one; `scale`, `transforms` and
/// `extreme_values` cycle through a few, so that every case can be replayed
/// as a scene file and a rays file (`ulpray report --export`).
#[derive(Clone, Debug)]
pub struct Variant {
    /// The shape.
    pub shape: Arc<dyn Shape>,
    /// A pbrt-v3 scene holding exactly this shape: its `f32` parameters
    /// written so they read back to the same `f32`, its `f32` matrix to nine
    /// significant digits (which read back to the same `f32`).
    pub scene: String,
    /// The size the rays are generated at.
    size: f64,
    /// The placement.
    m: DMat4,
}

const PARTIAL_PHIMAX: f64 = 270.0;

/// The canonical shape of `kind` at size `s`, placed by `m` (f64, rounded
/// once); `partial` clips it (`phimax` 270°, and z where the shape has a z
/// range). Returns the shape and a scene file that recreates it exactly.
#[must_use]
pub fn make_shape(kind: Kind, s: f32, partial: bool, m: DMat4) -> Option<(Arc<dyn Shape>, String)> {
    let t = Transform::from_f64(m).ok()?;
    let c = ShapeCommon::new(t, false, ShapeId(1));
    let pm = if partial {
        PARTIAL_PHIMAX as f32
    } else {
        360.0
    };
    let f = |name: &str, x: f32| format!(" \"float {name}\" [ {x} ]");
    let (shape, params): (Arc<dyn Shape>, String) = match kind {
        Kind::Sphere => {
            let (lo, hi) = if partial {
                (-0.5 * s, 0.7 * s)
            } else {
                (-s, s)
            };
            (
                Arc::new(Quadric::new(Sphere::new(s, lo, hi, pm).ok()?, c)),
                f("radius", s) + &f("zmin", lo) + &f("zmax", hi) + &f("phimax", pm),
            )
        }
        Kind::Cylinder => (
            Arc::new(Quadric::new(Cylinder::new(s, -s, s, pm).ok()?, c)),
            f("radius", s) + &f("zmin", -s) + &f("zmax", s) + &f("phimax", pm),
        ),
        Kind::Disk => (
            Arc::new(Quadric::new(Disk::new(0.0, s, 0.25 * s, pm).ok()?, c)),
            f("height", 0.0) + &f("radius", s) + &f("innerradius", 0.25 * s) + &f("phimax", pm),
        ),
        Kind::Cone => (
            Arc::new(Quadric::new(Cone::new(1.5 * s, s, pm).ok()?, c)),
            f("height", 1.5 * s) + &f("radius", s) + &f("phimax", pm),
        ),
        Kind::Paraboloid => {
            let lo = if partial { 0.3 * s } else { 0.0 };
            (
                Arc::new(Quadric::new(Paraboloid::new(s, lo, 1.5 * s, pm).ok()?, c)),
                f("radius", s) + &f("zmin", lo) + &f("zmax", 1.5 * s) + &f("phimax", pm),
            )
        }
        Kind::Mesh | Kind::Surfels | Kind::Csg => return None,
        Kind::Hyperboloid => {
            let (p1, p2) = (Vec3::new(s, -0.5 * s, -s), Vec3::new(0.6 * s, s, s));
            (
                Arc::new(Quadric::new(Hyperboloid::new(p1, p2, pm).ok()?, c)),
                format!(
                    " \"point p1\" [ {} {} {} ] \"point p2\" [ {} {} {} ]",
                    p1.x, p1.y, p1.z, p2.x, p2.y, p2.z
                ) + &f("phimax", pm),
            )
        }
    };
    let cols: Vec<String> = t
        .matrix()
        .to_cols_array()
        .iter()
        .map(|x| format!("{x:.8e}"))
        .collect();
    let scene = format!(
        "# ulpray catalog shape: {} (size {s}{})\nWorldBegin\nTransform [ {} ]\nShape \"{}\"{params}\nWorldEnd\n",
        kind.name(),
        if partial { ", partial" } else { "" },
        cols.join(" "),
        kind.name()
    );
    Some((shape, scene))
}

/// A mesh of `p` and `indices`, and a scene file that recreates it exactly
/// (positions to nine significant digits, which read back to the same `f32`).
#[must_use]
pub fn make_mesh(p: &[Vec3], indices: &[i64], what: &str) -> Option<(Arc<dyn Shape>, String)> {
    let input = MeshInput {
        indices: indices.to_vec(),
        p: p.to_vec(),
        alpha: 1.0,
        shadow_alpha: 1.0,
        ..MeshInput::default()
    };
    let mesh = TriangleMesh::new(input, Transform::IDENTITY, false, ShapeId(1)).ok()?;
    if !mesh.degenerate.is_empty() {
        return None;
    }
    let pts: Vec<String> = p
        .iter()
        .map(|v| format!("{:.8e} {:.8e} {:.8e}", v.x, v.y, v.z))
        .collect();
    let idx: Vec<String> = indices.iter().map(|i| i.to_string()).collect();
    let scene = format!(
        "# ulpray catalog shape: {what}\nWorldBegin\nShape \"trianglemesh\" \"integer indices\" [ {} ]\n  \"point P\" [ {} ]\nWorldEnd\n",
        idx.join(" "),
        pts.join("  ")
    );
    Some((Arc::new(mesh), scene))
}

/// The fan: six triangles about the centre `(0, 0, 0.1·s)` of a hexagon of
/// radius `s` in the plane z = 0, moved by `offset`.
fn fan(s: f32, offset: Vec3) -> (Vec<Vec3>, Vec<i64>) {
    let mut p = vec![offset + Vec3::new(0.0, 0.0, 0.1 * s)];
    for k in 0..6 {
        let a = k as f32 * std::f32::consts::FRAC_PI_3;
        p.push(offset + Vec3::new(s * a.cos(), s * a.sin(), 0.0));
    }
    let idx = (0..6).flat_map(|k| [0, 1 + k, 1 + (k + 1) % 6]).collect();
    (p, idx)
}

/// A point on the canonical surface (object space, `f64`) at the fractions
/// `fu` of `phimax` and `fv` along the shape's v, and the outward normal there.
fn surface_point(kind: Kind, s: f64, partial: bool, fu: f64, fv: f64) -> (DVec3, DVec3) {
    let pm = if partial { PARTIAL_PHIMAX } else { 360.0 }.to_radians();
    let phi = fu * pm;
    let (c, sn) = (phi.cos(), phi.sin());
    match kind {
        Kind::Mesh | Kind::Surfels | Kind::Csg => (DVec3::ZERO, DVec3::Z),
        Kind::Sphere => {
            let (lo, hi) = if partial {
                (-0.5 * s, 0.7 * s)
            } else {
                (-s, s)
            };
            let z = lo + fv * (hi - lo);
            let rho = (s * s - z * z).max(0.0).sqrt();
            let p = DVec3::new(rho * c, rho * sn, z);
            (p, p / s)
        }
        Kind::Cylinder => (
            DVec3::new(s * c, s * sn, -s + 2.0 * s * fv),
            DVec3::new(c, sn, 0.0),
        ),
        Kind::Disk => {
            let rho = s - fv * 0.75 * s;
            (DVec3::new(rho * c, rho * sn, 0.0), DVec3::Z)
        }
        Kind::Cone => {
            let (h, z) = (1.5 * s, fv * 1.5 * s);
            let rho = s * (1.0 - z / h);
            let k = (s / h) * (s / h);
            (
                DVec3::new(rho * c, rho * sn, z),
                DVec3::new(rho * c, rho * sn, k * (h - z)).normalize_or(DVec3::Z),
            )
        }
        Kind::Paraboloid => {
            let (zmax, lo) = (1.5 * s, if partial { 0.3 * s } else { 0.0 });
            let z = lo + fv * (zmax - lo);
            let k = zmax / (s * s);
            let rho = (z / k).max(0.0).sqrt();
            let p = DVec3::new(rho * c, rho * sn, z);
            (
                p,
                DVec3::new(2.0 * k * p.x, 2.0 * k * p.y, -1.0).normalize(),
            )
        }
        Kind::Hyperboloid => {
            let (p1, p2) = (DVec3::new(s, -0.5 * s, -s), DVec3::new(0.6 * s, s, s));
            let l = p1 + (p2 - p1) * fv;
            let p = DVec3::new(l.x * c - l.y * sn, l.x * sn + l.y * c, l.z);
            let dpdu = DVec3::new(-p.y, p.x, 0.0);
            let d = p2 - p1;
            let dpdv = DVec3::new(d.x * c - d.y * sn, d.x * sn + d.y * c, d.z);
            (p, dpdu.cross(dpdv).normalize())
        }
    }
}

/// The canonical shape's box centre and half-size.
fn extent(kind: Kind, s: f64) -> (DVec3, f64) {
    match kind {
        Kind::Sphere | Kind::Cylinder | Kind::Disk | Kind::Mesh | Kind::Surfels | Kind::Csg => {
            (DVec3::ZERO, s)
        }
        Kind::Cone | Kind::Paraboloid => (DVec3::new(0.0, 0.0, 0.75 * s), s),
        Kind::Hyperboloid => (DVec3::ZERO, 1.2 * s),
    }
}

fn ray32(o: DVec3, d: DVec3) -> Option<Ray> {
    let r = Ray::new(o.as_vec3(), d.as_vec3());
    r.is_valid().then_some(r)
}

/// A ray from `dist` away along a random direction, aimed at `target`.
fn aimed(rng: &mut Rng, target: DVec3, dist: f64) -> (DVec3, DVec3) {
    let o = target + rng.direction() * dist;
    (o, (target - o) / dist)
}

/// The shape variants of `family` on `kind`.
#[must_use]
pub fn variants(family: Family, kind: Kind, seed: u64) -> Vec<Variant> {
    let mut rng = Rng::new(seed ^ 0x5eed ^ ((family as u64) << 40) ^ ((kind as u64) << 32));
    let id = DMat4::IDENTITY;
    let specs: Vec<(f64, DMat4)> = match family {
        Family::Scale => (-6..=6).map(|k| (10f64.powi(k), id)).collect(),
        Family::ExtremeValues => [1e-38, 1e-36, 1e-34, 1e-32, 1e-30, 1.0]
            .iter()
            .map(|&s| (s, id))
            .collect(),
        Family::Transforms => (0..8)
            .filter_map(|_| {
                let mut sc = DVec3::ONE;
                sc[(rng.unit() * 3.0) as usize % 3] = rng.log_range(-4.0, 0.0);
                let axis = rng.direction();
                let tr = rng.direction() * rng.log_range(0.0, 6.0);
                let m = build::translate(tr)
                    * build::rotate(rng.range(0.0, 360.0), axis)?
                    * build::scale(sc);
                Some((1.0, m))
            })
            .collect(),
        _ => vec![(1.0, id)],
    };
    if Family::CSG.contains(&family) || kind == Kind::Csg {
        return if family.applies_to(kind) {
            csg_variants()
        } else {
            Vec::new()
        };
    }
    if Family::POINT.contains(&family) || kind == Kind::Surfels {
        return if family.applies_to(kind) {
            surfel_variants()
        } else {
            Vec::new()
        };
    }
    if kind == Kind::Mesh || family.is_triangle() {
        return mesh_variants(family, kind, &mut rng);
    }
    let partial = family == Family::ClipBoundary;
    specs
        .into_iter()
        .filter_map(|(size, m)| {
            let (shape, scene) = make_shape(kind, size as f32, partial, m)?;
            Some(Variant {
                shape,
                scene,
                size,
                m,
            })
        })
        .collect()
}

fn mesh_variants(family: Family, kind: Kind, rng: &mut Rng) -> Vec<Variant> {
    if kind != Kind::Mesh || !family.is_triangle() {
        return Vec::new();
    }
    let id = DMat4::IDENTITY;
    let variant = |(p, idx): (Vec<Vec3>, Vec<i64>), what: String, size: f64, m: DMat4| {
        make_mesh(&p, &idx, &what).map(|(shape, scene)| Variant {
            shape,
            scene,
            size,
            m,
        })
    };
    match family {
        Family::TriRandom | Family::EdgeVertex => {
            variant(fan(1.0, Vec3::ZERO), "fan".into(), 1.0, id)
                .into_iter()
                .collect()
        }
        Family::FarMesh => (3..=6)
            .filter_map(|k| {
                let off = (rng.direction() * 10f64.powi(k)).as_vec3();
                let m = build::translate(off.as_dvec3());
                variant(fan(1.0, off), format!("fan 1e{k} from the origin"), 1.0, m)
            })
            .collect(),
        Family::Sliver => (3..=7)
            .filter_map(|k| {
                let h = 10f32.powi(-k);
                let p = vec![
                    Vec3::ZERO,
                    Vec3::new(1.0, 0.0, 0.0),
                    Vec3::new(0.5, h, 0.1 * h),
                ];
                variant((p, vec![0, 1, 2]), format!("sliver 1:1e{k}"), 1.0, id)
            })
            .collect(),
        Family::Terrain => terrains(rng)
            .into_iter()
            .map(|(shape, scene, m)| Variant {
                shape,
                scene,
                size: 1.0,
                m,
            })
            .collect(),
        Family::Subdiv => subdivision_surfaces()
            .into_iter()
            .map(|(shape, scene)| Variant {
                shape,
                scene,
                size: 1.0,
                m: id,
            })
            .collect(),
        Family::FractalSeams => fractals(),
        Family::Patch => patches()
            .into_iter()
            .map(|(shape, scene)| Variant {
                shape,
                scene,
                size: 1.0,
                m: id,
            })
            .collect(),
        Family::MixedMagnitude => (0..8)
            .filter_map(|_| {
                let mut c = || (rng.sign() * rng.log_range(-6.0, 6.0)) as f32;
                let p = vec![
                    Vec3::new(c(), c(), c()),
                    Vec3::new(c(), c(), c()),
                    Vec3::new(c(), c(), c()),
                ];
                variant((p, vec![0, 1, 2]), "mixed magnitudes".into(), 1.0, id)
            })
            .collect(),
        _ => Vec::new(),
    }
}

/// `n` cases of `family` on `kind`, from `seed`; case `i` uses variant
/// `i mod` the number of variants.
#[must_use]
pub fn generate(family: Family, kind: Kind, n: usize, seed: u64) -> Vec<Case> {
    let vs = variants(family, kind, seed);
    if vs.is_empty() {
        return Vec::new();
    }
    let mut rng = Rng::new(seed ^ ((family as u64) << 40) ^ ((kind as u64) << 32));
    let mut out = Vec::with_capacity(n);
    let mut guard = 0;
    while out.len() < n && guard < 20 * n + 100 {
        guard += 1;
        let v = out.len() % vs.len();
        if let Some(ray) = one(family, kind, &vs[v], &mut rng) {
            out.push(Case {
                shape: vs[v].shape.clone(),
                ray,
                variant: v,
            });
        }
    }
    out
}

fn one(family: Family, kind: Kind, var: &Variant, rng: &mut Rng) -> Option<Ray> {
    if family == Family::SurfelRims {
        return surfel_ray(var, rng);
    }
    if family == Family::CsgSeams {
        return csg_ray(var, rng);
    }
    if family.is_triangle() {
        return one_mesh(family, var, rng);
    }
    let s = var.size;
    let into_box = |rng: &mut Rng, s: f64| {
        let (c, e) = extent(kind, s);
        c + DVec3::new(
            rng.range(-1.2, 1.2),
            rng.range(-1.2, 1.2),
            rng.range(-1.2, 1.2),
        ) * e
    };
    let (o, d) = match family {
        Family::Random | Family::FarOrigin | Family::Scale => {
            let dist = match family {
                Family::FarOrigin => s * rng.log_range(2.0, 7.0),
                _ => s * rng.range(3.0, 8.0),
            };
            let target = into_box(rng, s);
            aimed(rng, target, dist)
        }
        Family::NearSurface => {
            let (p, n) = surface_point(kind, s, false, rng.unit(), rng.unit());
            let mut d = rng.direction();
            if rng.unit() < 0.5 && d.dot(n) > 0.0 {
                d = -d;
            }
            (p.as_vec3().as_dvec3(), d)
        }
        Family::Grazing => {
            let (p, n) = surface_point(kind, s, false, rng.unit(), rng.range(0.05, 0.95));
            let tangent = n.cross(rng.direction()).normalize_or_zero();
            if tangent == DVec3::ZERO {
                return None;
            }
            let through = p + n * (s * rng.sign() * rng.log_range(-7.0, -2.0));
            (through - tangent * (s * rng.range(3.0, 8.0)), tangent)
        }
        Family::AxisParallel => {
            let phi = rng.range(0.0, 2.0 * PI);
            let slope = match kind {
                Kind::Cone => 1.0 / 1.5,
                Kind::Hyperboloid => {
                    // the asymptotic slope sqrt(alpha) of the canonical segment
                    let d = DVec3::new(-0.4, 1.5, 2.0);
                    (d.x * d.x + d.y * d.y).sqrt() / d.z
                }
                _ => 0.0,
            };
            let tiny = if rng.unit() < 0.5 {
                0.0
            } else {
                rng.log_range(-8.0, -2.0)
            };
            let d = DVec3::new(
                slope * phi.cos() + tiny * rng.sign(),
                slope * phi.sin() + tiny * rng.sign(),
                1.0,
            ) * rng.sign();
            let target = into_box(rng, s);
            (target - d * (s * rng.range(3.0, 8.0)), d)
        }
        Family::ClipBoundary => {
            let eps = rng.sign() * rng.log_range(-7.0, -2.0);
            let (fu, fv) = match (rng.unit() * 3.0) as u32 {
                0 => (1.0 + eps, rng.unit()),
                1 => (rng.unit(), eps.abs()),
                _ => (rng.unit(), 1.0 - eps.abs()),
            };
            let (p, _) = surface_point(kind, s, true, fu, fv.clamp(0.0, 1.0));
            let dist = s * rng.range(3.0, 8.0);
            aimed(rng, p, dist)
        }
        Family::Apex => {
            let apex = match kind {
                Kind::Sphere => DVec3::new(0.0, 0.0, rng.sign() * s),
                Kind::Cylinder => surface_point(kind, s, false, rng.unit(), 1.0).0,
                Kind::Disk | Kind::Paraboloid | Kind::Mesh | Kind::Surfels | Kind::Csg => {
                    DVec3::ZERO
                }
                Kind::Cone => DVec3::new(0.0, 0.0, 1.5 * s),
                Kind::Hyperboloid => {
                    // the waist: the segment's point nearest the axis
                    let (p1, d) = (DVec3::new(1.0, -0.5, -1.0), DVec3::new(-0.4, 1.5, 2.0));
                    let v = (-(p1.x * d.x + p1.y * d.y) / (d.x * d.x + d.y * d.y)).clamp(0.0, 1.0);
                    surface_point(kind, s, false, rng.unit(), v).0
                }
            };
            let target = apex + rng.direction() * (s * rng.log_range(-7.0, -2.0));
            let dist = s * rng.range(3.0, 8.0);
            aimed(rng, target, dist)
        }
        Family::ExtremeValues => {
            let target = into_box(rng, s);
            let dist = if s < 1e-20 {
                s * rng.range(3.0, 8.0)
            } else {
                rng.log_range(17.0, 20.0)
            };
            aimed(rng, target, dist)
        }
        Family::Transforms => {
            let target = var.m.transform_point3(into_box(rng, s));
            let dist = rng.range(3.0, 8.0);
            aimed(rng, target, dist)
        }
        _ => return None,
    };
    ray32(o, d)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A shape's plain numbers: a quadric's surface, a mesh's world-space
    /// vertices and triangles.
    fn numbers(s: &dyn Shape) -> String {
        use crate::shapes::RefinedRef as R;
        match s.kind() {
            ShapeKind::Refined(R::TriangleMesh(m)) => {
                format!("{:?} {:?}", m.data().p, m.data().tris)
            }
            ShapeKind::Refined(R::Heightfield(h)) => format!("{:?} {:?}", h.size(), h.heights()),
            ShapeKind::Refined(R::Nurbs(n)) => format!("{:?} {:?} {:?}", n.u, n.v, n.cp),
            ShapeKind::Refined(R::LoopSubdiv(l)) => {
                format!("{:?} {:?} {}", l.faces, l.p, l.levels)
            }
            ShapeKind::Refined(R::CatmullClark(c)) => format!("{:?} {}", c.control, c.levels),
            ShapeKind::Refined(R::Menger(m)) => format!("{}", m.depth()),
            ShapeKind::Refined(R::FractalTerrain(t)) => format!("{:?}", t.heights(t.levels())),
            ShapeKind::Surfels(s) => format!("{:?}", s.data()),
            ShapeKind::Csg(c) => format!("{:?}", c.op()),
            ShapeKind::Instance(i) => format!("{:?}", i.prototype().name),
            ShapeKind::Quadric(q) => q.ops().surface_debug(),
        }
    }

    #[test]
    fn families_are_reproducible_and_full() {
        for f in Family::ALL
            .into_iter()
            .chain(Family::TRIANGLE)
            .chain(Family::POINT)
            .chain(Family::CSG)
        {
            for k in Kind::QUADRICS
                .into_iter()
                .chain([Kind::Mesh])
                .filter(|k| f.applies_to(*k))
            {
                let a = generate(f, k, 50, 7);
                let b = generate(f, k, 50, 7);
                assert_eq!(a.len(), 50, "{} {}", f.name(), k.name());
                for (x, y) in a.iter().zip(&b) {
                    assert_eq!(x.ray, y.ray);
                }
                // every variant's scene file recreates its shape exactly
                for v in variants(f, k, 7) {
                    let scene =
                        crate::scene::parse_source(&v.scene, "variant", std::path::Path::new("."))
                            .unwrap();
                    let s = &scene.primitives[0].shape;
                    assert_eq!(
                        numbers(s.as_ref()),
                        numbers(v.shape.as_ref()),
                        "{}",
                        v.scene
                    );
                    assert_eq!(
                        s.common().object_to_world,
                        v.shape.common().object_to_world,
                        "{}",
                        v.scene
                    );
                }
            }
        }
    }
}
