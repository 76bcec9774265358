use std::f64::consts::PI;
use std::sync::{Arc, OnceLock};

use glam::{DVec3, Vec3};

use super::level::Level;
use super::topology::{Ring, Topology, TopologyError, NONE};
use crate::geometry::Bounds3;
use crate::params::{ParamSet, SceneError};
use crate::shapes::mesh::mesh_data::{MeshData, MeshInput};
use crate::shapes::{
    MeshShape, RefinedRef, Refines, Shape, ShapeCommon, ShapeError, ShapeKind, ShapeSite,
};

/// The most levels a mesh may be subdivided (each multiplies the triangles by 4).
pub const MAX_LEVELS: u32 = 10;

/// The weight β of an even (old) interior vertex's neighbours.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LoopBeta {
    /// Warren's β (pbrt-v3's): `3/16` at valence 3, `3/(8n)` otherwise.
    /// Rational, so the scheme can be run exactly.
    Warren,
    /// Loop's original β = `(5/8 − (3/8 + ¼ cos(2π/n))²) / n`, which involves
    /// a cosine.
    Loop,
}

impl LoopBeta {
    /// β at valence `n`.
    #[must_use]
    pub fn at(self, n: usize) -> f64 {
        let n = n as f64;
        match self {
            LoopBeta::Warren if n == 3.0 => 3.0 / 16.0,
            LoopBeta::Warren => 3.0 / (8.0 * n),
            LoopBeta::Loop => {
                let c = 3.0 / 8.0 + 0.25 * (2.0 * PI / n).cos();
                (5.0 / 8.0 - c * c) / n
            }
        }
    }
}

/// Which rules subdivide the control mesh.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Scheme {
    /// Loop's approximating scheme (pbrt-v3's), then the limit positions.
    Loop,
    /// The modified butterfly (an extension, `"string scheme" "butterfly"`):
    /// interpolating, with this tension `w` (1/16 by default; see
    /// [`super::butterfly`]). No limit step: the last level is the surface,
    /// with normals from its faces.
    Butterfly {
        /// The tension `w`.
        tension: f32,
    },
}

/// Where a boundary vertex's limit is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BoundaryLimit {
    /// `⅔ v + ⅙ (a + b)`: the limit of the boundary curve, which Loop's
    /// boundary rules (even ¾, ⅛, ⅛; odd ½, ½) subdivide as a uniform cubic
    /// B-spline (the left eigenvector of that subdivision matrix for the
    /// eigenvalue 1; as OpenSubdiv and Embree). The default.
    BSpline,
    /// pbrt-v3's `⅗ v + ⅕ (a + b)`, which is not a fixed point of the
    /// boundary rules: it puts boundary vertices off the limit curve.
    Pbrt,
}

/// pbrt-v3's Loop subdivision surface (`Shape "loopsubdiv"`): a triangle
/// control mesh subdivided `levels` times by Loop's rules, its vertices then
/// pushed to their limit positions, with limit normals from the tangent
/// masks, and refined into that triangle mesh (once, when a ray first
/// reaches it).
///
/// Normals point to the side the faces' winding gives (`(p1 − p0) × (p2 − p0)`,
/// counter-clockwise faces seen from outside give outward normals); pbrt-v3's
/// ring order gives the opposite of its tangent cross product, which it does
/// not correct. The tangent masks are applied to the last level's control
/// points (where the masks are defined); pbrt-v3 applies them to the limit
/// points.
#[derive(Debug)]
pub struct LoopSubdiv {
    common: ShapeCommon,
    /// Subdivision levels.
    pub levels: u32,
    /// The control mesh's triangles.
    pub faces: Vec<[u32; 3]>,
    /// The control mesh's object-space vertices.
    pub p: Vec<Vec3>,
    /// β of the even vertices.
    pub beta: LoopBeta,
    /// The boundary limit rule.
    pub boundary: BoundaryLimit,
    /// The scheme.
    pub scheme: Scheme,
    /// The level chosen from the camera, for `levels "auto"`.
    pub lod: super::LevelOfDetail,
    bound: Bounds3,
    mesh: OnceLock<Result<Arc<MeshData>, ShapeError>>,
}

fn topology_error(e: TopologyError) -> ShapeError {
    ShapeError::Invalid {
        shape: "loopsubdiv",
        reason: e.to_string(),
    }
}

impl LoopSubdiv {
    /// A Loop surface. Errors: an index count that is not a non-zero multiple
    /// of 3, a vertex that is not finite, more than [`MAX_LEVELS`] levels, and
    /// every [`TopologyError`] of the control mesh. Vertices no face uses are
    /// left out of the surface; their indices are returned.
    pub fn new(
        indices: &[i64],
        p: Vec<Vec3>,
        levels: u32,
        beta: LoopBeta,
        boundary: BoundaryLimit,
        common: ShapeCommon,
    ) -> Result<(LoopSubdiv, Vec<u32>), ShapeError> {
        let bad = |reason: String| ShapeError::Invalid {
            shape: "loopsubdiv",
            reason,
        };
        if indices.is_empty() || !indices.len().is_multiple_of(3) {
            return Err(bad(format!(
                "\"indices\" has {} values, not a non-zero multiple of 3",
                indices.len()
            )));
        }
        if levels > MAX_LEVELS {
            return Err(bad(format!("{levels} levels: at most {MAX_LEVELS}")));
        }
        if let Some(k) = p.iter().position(|v| !v.is_finite()) {
            return Err(bad(format!("P[{k}] is not finite")));
        }
        let n = p.len();
        let mut faces = Vec::with_capacity(indices.len() / 3);
        for (f, t) in indices.chunks_exact(3).enumerate() {
            if let Some(&i) = t.iter().find(|&&i| i < 0 || i as usize >= n) {
                return Err(topology_error(TopologyError::IndexOutOfRange {
                    face: f,
                    index: i,
                    vertices: n,
                }));
            }
            faces.push([t[0] as u32, t[1] as u32, t[2] as u32]);
        }
        super::check_size(
            "loopsubdiv",
            Self::triangles_at(faces.len(), levels),
            levels,
        )?;
        let topo = Topology::new(faces.clone(), n).map_err(topology_error)?;
        let unused: Vec<u32> = topo
            .rings
            .iter()
            .enumerate()
            .filter(|(_, r)| **r == Ring::Unused)
            .map(|(i, _)| i as u32)
            .collect();
        let bound = faces
            .iter()
            .flatten()
            .fold(Bounds3::EMPTY, |b, &i| b.union_point(p[i as usize]));
        Ok((
            LoopSubdiv {
                common,
                levels,
                faces,
                p,
                beta,
                boundary,
                scheme: Scheme::Loop,
                lod: super::LevelOfDetail::fixed(),
                bound,
                mesh: OnceLock::new(),
            },
            unused,
        ))
    }

    /// How many triangles `faces` control triangles make at `levels`.
    fn triangles_at(faces: usize, levels: u32) -> u128 {
        faces as u128 * 4u128.pow(levels)
    }

    /// The same control mesh subdivided by `scheme`.
    #[must_use]
    pub fn with_scheme(mut self, scheme: Scheme) -> LoopSubdiv {
        self.scheme = scheme;
        self.mesh = OnceLock::new();
        self
    }

    /// `Shape "loopsubdiv"` from pbrt-v3's parameters: `levels` (falling back
    /// to `nlevels`, default 3), `indices`, `P`; and the extensions
    /// `"string beta"` (`"warren"`, the default, or `"loop"`),
    /// `"string boundarylimit"` (`"bspline"`, the default, or `"pbrt"`),
    /// `"string scheme"` (`"loop"`, the default, or `"butterfly"`) and, for
    /// the butterfly, `"float tension"` (1/16).
    pub fn from_params(set: &ParamSet, site: &mut ShapeSite) -> Result<Arc<dyn Shape>, SceneError> {
        let at = |name: &str| set.loc_of(name).unwrap_or(site.loc);
        let err = |name: &str, msg: String| {
            SceneError::at(at(name), format!("Shape \"loopsubdiv\": {msg}"))
        };
        let (levels, lod) = super::levels_param(set, site, &["levels", "nlevels"])?;
        let indices = set
            .ints("indices")?
            .ok_or_else(|| site.err("Shape \"loopsubdiv\" needs \"integer indices\""))?;
        let p = set
            .vec3s("P", &["point3"])?
            .ok_or_else(|| site.err("Shape \"loopsubdiv\" needs \"point P\""))?;
        let pick = |name: &str, options: &[&str]| -> Result<usize, SceneError> {
            match set.string(name)? {
                None => Ok(0),
                Some(v) => options.iter().position(|o| *o == v).ok_or_else(|| {
                    err(
                        name,
                        format!("\"{name}\" is \"{v}\", not one of {}", options.join(", ")),
                    )
                }),
            }
        };
        let beta = [LoopBeta::Warren, LoopBeta::Loop][pick("beta", &["warren", "loop"])?];
        let boundary = [BoundaryLimit::BSpline, BoundaryLimit::Pbrt]
            [pick("boundarylimit", &["bspline", "pbrt"])?];
        let scheme = match pick("scheme", &["loop", "butterfly"])? {
            0 => Scheme::Loop,
            _ => {
                let tension = set.float("tension", 1.0 / 16.0)?;
                if !tension.is_finite() {
                    return Err(err("tension", format!("\"tension\" is {tension}")));
                }
                Scheme::Butterfly { tension }
            }
        };
        let (s, unused) = LoopSubdiv::new(&indices, p, levels, beta, boundary, site.common)
            .map_err(|e| site.error(e))?;
        if let Some(cap) = lod.cap() {
            super::check_size("loopsubdiv", Self::triangles_at(s.faces.len(), cap), cap)
                .map_err(|e| site.error(e))?;
        }
        let mut s = s.with_scheme(scheme);
        s.lod = lod;
        // the butterfly's box grows with the tension (its stencils' weights
        // reach 4|w|): past f32's range, no refined vertex could be held
        let b = MeshShape::object_bound(&s);
        if let Scheme::Butterfly { tension } = scheme {
            if !(b.min.is_finite() && b.max.is_finite()) {
                return Err(err(
                    "tension",
                    format!("\"tension\" {tension:e} makes the butterfly's stencils (weights up to 4|w|) take the surface past the range of f32"),
                ));
            }
        }
        let degenerate = super::degenerate_faces(s.faces.iter().map(|f| &f[..]), &s.p);
        super::note_degenerate(site, "loopsubdiv", &degenerate, s.faces.len());
        if let Some(first) = unused.first() {
            let what = format!(
                "{} vertices of Shape \"loopsubdiv\" that no face uses (left out of the surface), the first is {first}",
                unused.len()
            );
            site.ignore(what, site.loc);
        }
        Ok(Arc::new(s))
    }

    /// The control mesh subdivided `level` times (before the limit step), in
    /// `f32` as pbrt-v3 does it.
    pub fn level(&self, level: u32) -> Result<Level, ShapeError> {
        let mut cur = Level {
            p: self.p.clone(),
            faces: self.faces.clone(),
        };
        for _ in 0..level {
            cur = self.subdivide(&cur)?;
        }
        Ok(cur)
    }

    /// One step of Loop's rules: even vertices moved (β in the interior,
    /// ¾ ⅛ ⅛ on the boundary), one odd vertex per edge (⅜ ⅜ ⅛ ⅛ inside, ½ ½
    /// on the boundary), each triangle split in four with its orientation.
    pub fn subdivide(&self, m: &Level) -> Result<Level, ShapeError> {
        let topo = Topology::new(m.faces.clone(), m.p.len()).map_err(topology_error)?;
        if let Scheme::Butterfly { tension } = self.scheme {
            return Ok(super::butterfly::step(m, &topo, tension));
        }
        let mut p: Vec<Vec3> = topo
            .rings
            .iter()
            .enumerate()
            .map(|(i, r)| even(m.p[i], r, &m.p, self.beta))
            .collect();
        let edges = topo.edges();
        let mut edge_vertex = std::collections::HashMap::with_capacity(edges.len());
        for &((a, b), (f, g)) in &edges {
            let (pa, pb) = (m.p[a as usize], m.p[b as usize]);
            let q = if g == NONE {
                (pa + pb) * 0.5
            } else {
                let c = opposite(&topo.faces[f as usize], a, b);
                let d = opposite(&topo.faces[g as usize], a, b);
                (pa + pb) * 0.375 + (m.p[c as usize] + m.p[d as usize]) * 0.125
            };
            edge_vertex.insert((a.min(b), a.max(b)), p.len() as u32);
            p.push(q);
        }
        let faces = super::split_faces(&m.faces, |a, b| edge_vertex[&(a.min(b), a.max(b))]);
        Ok(Level { p, faces })
    }

    /// The limit positions and normals of a level's vertices (for the
    /// butterfly, which interpolates, the level itself and its faces'
    /// normals).
    #[must_use]
    pub fn limit(&self, m: &Level, topo: &Topology) -> (Vec<Vec3>, Vec<Vec3>) {
        if let Scheme::Butterfly { .. } = self.scheme {
            return (m.p.clone(), super::level::face_normals(m));
        }
        // the faces' winding, summed at each vertex, to orient the normals
        let mut winding = vec![DVec3::ZERO; m.p.len()];
        for t in &m.faces {
            let [a, b, c] = t.map(|i| m.p[i as usize].as_dvec3());
            let n = (b - a).cross(c - a);
            for &i in t {
                winding[i as usize] += n;
            }
        }
        let mut pos = Vec::with_capacity(m.p.len());
        let mut nrm = Vec::with_capacity(m.p.len());
        for (i, r) in topo.rings.iter().enumerate() {
            let v = m.p[i];
            let q = |k: u32| m.p[k as usize].as_dvec3();
            let (p, n) = match r {
                Ring::Unused => (v, Vec3::Z),
                Ring::Interior(ring) => {
                    let k = ring.len();
                    let beta = self.beta.at(k);
                    let gamma = 1.0 / (k as f64 + 3.0 / (8.0 * beta));
                    let sum = ring.iter().map(|&j| q(j)).sum::<DVec3>();
                    let p = v.as_dvec3() * (1.0 - k as f64 * gamma) + sum * gamma;
                    let (mut s, mut t) = (DVec3::ZERO, DVec3::ZERO);
                    for (j, &r) in ring.iter().enumerate() {
                        let a = 2.0 * PI * j as f64 / k as f64;
                        s += q(r) * a.cos();
                        t += q(r) * a.sin();
                    }
                    (p.as_vec3(), s.cross(t).as_vec3())
                }
                Ring::Boundary(ring) => {
                    let (a, b) = (q(ring[0]), q(ring[ring.len() - 1]));
                    let (wv, wn) = match self.boundary {
                        BoundaryLimit::BSpline => (2.0 / 3.0, 1.0 / 6.0),
                        BoundaryLimit::Pbrt => (3.0 / 5.0, 1.0 / 5.0),
                    };
                    let p = v.as_dvec3() * wv + (a + b) * wn;
                    (
                        p.as_vec3(),
                        boundary_normal(v.as_dvec3(), ring, &q).as_vec3(),
                    )
                }
            };
            let w = winding[i].as_vec3();
            let n = match n.try_normalize() {
                Some(n) if n.dot(w) < 0.0 => -n,
                Some(n) => n,
                None => w.try_normalize().unwrap_or(Vec3::Z),
            };
            pos.push(p);
            nrm.push(n);
        }
        (pos, nrm)
    }

    fn refined(&self) -> Result<&Arc<MeshData>, &ShapeError> {
        self.mesh
            .get_or_init(|| {
                let m = self.level(self.lod.effective(self.levels))?;
                let topo = Topology::new(m.faces.clone(), m.p.len()).map_err(topology_error)?;
                let (p, n) = self.limit(&m, &topo);
                let b = MeshShape::object_bound(self);
                let outside = m
                    .faces
                    .iter()
                    .flatten()
                    .find(|&&k| !b.contains(p[k as usize]));
                if let Some(&k) = outside {
                    let k = k as usize;
                    return Err(ShapeError::Refinement {
                        shape: "loopsubdiv",
                        reason: format!(
                            "refined vertex {k} at ({}, {}, {}) is outside the surface's box, ({}, {}, {}) to ({}, {}, {})",
                            p[k].x, p[k].y, p[k].z, b.min.x, b.min.y, b.min.z, b.max.x, b.max.y, b.max.z
                        ),
                    });
                }
                let input = MeshInput {
                    indices: m.faces.iter().flatten().map(|&i| i as i64).collect(),
                    p,
                    n: Some(n),
                    ..MeshInput::default()
                };
                let c = &self.common;
                let data = MeshData::refined("loopsubdiv", input, c)?;
                Ok(Arc::new(data))
            })
            .as_ref()
    }
}

/// The vertex of face `t` that is neither `a` nor `b`.
fn opposite(t: &[u32; 3], a: u32, b: u32) -> u32 {
    t.iter()
        .copied()
        .find(|&v| v != a && v != b)
        .unwrap_or(t[0])
}

/// An even vertex's new position.
fn even(v: Vec3, ring: &Ring, p: &[Vec3], beta: LoopBeta) -> Vec3 {
    match ring {
        Ring::Unused => v,
        Ring::Interior(r) => {
            let k = r.len();
            let b = beta.at(k) as f32;
            let sum: Vec3 = r.iter().map(|&j| p[j as usize]).sum();
            v * (1.0 - k as f32 * b) + sum * b
        }
        Ring::Boundary(r) => v * 0.75 + (p[r[0] as usize] + p[r[r.len() - 1] as usize]) * 0.125,
    }
}

/// The normal of a boundary vertex from pbrt-v3's tangent masks: along the
/// boundary `ring_last − ring_first`, across it a mask by valence (the
/// number of neighbours), their cross product.
fn boundary_normal(v: DVec3, ring: &[u32], q: &dyn Fn(u32) -> DVec3) -> DVec3 {
    let k = ring.len();
    let along = q(ring[k - 1]) - q(ring[0]);
    let across = match k {
        2 => q(ring[0]) + q(ring[1]) - v * 2.0,
        3 => q(ring[1]) - v,
        4 => -q(ring[0]) + q(ring[1]) * 2.0 + q(ring[2]) * 2.0 - q(ring[3]) - v * 2.0,
        _ => {
            let th = PI / (k - 1) as f64;
            let mut t = (q(ring[0]) + q(ring[k - 1])) * th.sin();
            for (j, &r) in ring.iter().enumerate().take(k - 1).skip(1) {
                t += q(r) * ((2.0 * th.cos() - 2.0) * (j as f64 * th).sin());
            }
            -t
        }
    };
    along.cross(across)
}

impl Refines for LoopSubdiv {
    fn refine(&self) -> Result<Arc<MeshData>, ShapeError> {
        self.refined().cloned().map_err(Clone::clone)
    }

    /// The surface subdivided exactly ([`super::exact`]).
    #[cfg(feature = "reference")]
    fn exact_mesh(&self, data: &Arc<MeshData>) -> Option<Arc<super::exact::ExactMesh>> {
        super::exact::loop_mesh(self, data)
    }

    fn refined_yet(&self) -> Option<Result<Arc<MeshData>, ShapeError>> {
        self.mesh.get().cloned()
    }
}

impl MeshShape for LoopSubdiv {
    fn common(&self) -> &ShapeCommon {
        &self.common
    }

    fn kind(&self) -> ShapeKind<'_> {
        ShapeKind::Refined(RefinedRef::LoopSubdiv(self))
    }

    /// The control mesh's box, grown. Loop's surface lies in the convex hull
    /// of the control points (every rule is a convex combination: Warren's
    /// and Loop's β are in (0, 1/n)), and 10⁻⁴ of the box covers the `f32`
    /// rounding of the levels. The butterfly's stencils have negative
    /// weights, summing to at most `N = max(4|w|, ¼)` in magnitude, so each
    /// level may leave the hull of the last by `N` times its edges' length,
    /// which halves with each level: the box grows by `2N` of its diagonal.
    /// The refinement checks every vertex against this box and fails, with
    /// an error, rather than lose hits outside it.
    fn object_bound(&self) -> Bounds3 {
        let d = self.bound.diagonal().length().max(f32::MIN_POSITIVE);
        let grow = match self.scheme {
            Scheme::Loop => 1e-4,
            Scheme::Butterfly { tension } => 2.0 * (4.0 * tension.abs()).max(0.25) + 1e-4,
        };
        self.bound.expand(grow * d)
    }
}
