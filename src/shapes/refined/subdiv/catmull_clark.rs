//! Catmull–Clark subdivision with boundaries and semi-sharp creases, on
//! polygon control meshes (quads, and n-gons through the first step).

use std::collections::HashMap;
use std::sync::{Arc, OnceLock};

use glam::{DVec3, Vec3};

use super::level::{face_normals, Level};
use crate::geometry::Bounds3;
use crate::params::{ParamSet, SceneError};
use crate::shapes::mesh::mesh_data::{MeshData, MeshInput};
use crate::shapes::{
    MeshShape, RefinedRef, Refines, Shape, ShapeCommon, ShapeError, ShapeKind, ShapeSite,
};

/// A polygon mesh: each face's vertex indices.
#[derive(Clone, Debug, PartialEq)]
pub struct PolyMesh {
    /// Vertices.
    pub p: Vec<Vec3>,
    /// Faces, each a list of 3 or more vertex indices, counter-clockwise
    /// seen from the side the normal points to.
    pub faces: Vec<Vec<u32>>,
    /// Crease sharpness of edges, by their ends (smaller index first).
    pub creases: HashMap<(u32, u32), f32>,
}

/// What Catmull–Clark needs to know about the edges and vertices of one
/// level: each undirected edge's faces and sharpness, each vertex's edges
/// and faces.
struct PolyTopology {
    /// `(a, b)` with `a < b` → the faces on it (one on a boundary).
    edges: HashMap<(u32, u32), Vec<u32>>,
    /// Each vertex's neighbours along edges.
    neighbours: Vec<Vec<u32>>,
    /// Each vertex's faces.
    faces_of: Vec<Vec<u32>>,
}

fn key(a: u32, b: u32) -> (u32, u32) {
    (a.min(b), a.max(b))
}

fn invalid(reason: String) -> ShapeError {
    ShapeError::Invalid {
        shape: "catmullclark",
        reason,
    }
}

impl PolyTopology {
    /// Errors: a face with fewer than 3 vertices or a repeated one, an edge
    /// with more than two faces, two faces running along an edge the same
    /// way, a vertex with more than two boundary edges (a non-manifold,
    /// "bowtie" vertex).
    fn new(m: &PolyMesh) -> Result<PolyTopology, ShapeError> {
        let n = m.p.len();
        let mut edges: HashMap<(u32, u32), Vec<u32>> = HashMap::new();
        let mut directed: HashMap<(u32, u32), u32> = HashMap::new();
        let mut faces_of = vec![Vec::new(); n];
        for (f, face) in m.faces.iter().enumerate() {
            if face.len() < 3 {
                return Err(invalid(format!("face {f} has {} vertices", face.len())));
            }
            for (k, &v) in face.iter().enumerate() {
                if v as usize >= n {
                    return Err(invalid(format!(
                        "face {f} has vertex index {v}, out of range for {n} vertices"
                    )));
                }
                if face[k + 1..].contains(&v) {
                    return Err(invalid(format!("face {f} names vertex {v} twice")));
                }
                faces_of[v as usize].push(f as u32);
                let w = face[(k + 1) % face.len()];
                if let Some(g) = directed.insert((v, w), f as u32) {
                    return Err(invalid(format!(
                        "faces {g} and {f} both run from vertex {v} to {w}: their orientations disagree"
                    )));
                }
                let e = edges.entry(key(v, w)).or_default();
                e.push(f as u32);
                if e.len() > 2 {
                    return Err(invalid(format!(
                        "the edge between vertices {} and {} is shared by more than two faces",
                        v.min(w),
                        v.max(w)
                    )));
                }
            }
        }
        let mut neighbours = vec![Vec::new(); n];
        let mut boundary = vec![0u32; n];
        for (&(a, b), fs) in &edges {
            neighbours[a as usize].push(b);
            neighbours[b as usize].push(a);
            if fs.len() == 1 {
                boundary[a as usize] += 1;
                boundary[b as usize] += 1;
            }
        }
        if let Some(v) = boundary.iter().position(|&b| b > 2) {
            return Err(invalid(format!(
                "vertex {v} joins faces that form more than one fan (a non-manifold vertex)"
            )));
        }
        Ok(PolyTopology {
            edges,
            neighbours,
            faces_of,
        })
    }

    /// The edge's sharpness: infinite on a boundary, else its crease's.
    fn sharpness(&self, m: &PolyMesh, a: u32, b: u32) -> f32 {
        match self.edges.get(&key(a, b)) {
            Some(f) if f.len() == 1 => f32::INFINITY,
            _ => m.creases.get(&key(a, b)).copied().unwrap_or(0.0),
        }
    }
}

/// One Catmull–Clark step with semi-sharp creases (DeRose, Kass and Truong
/// 1998): face points, edge points, vertex points; every face of `n` sides
/// becomes `n` quads. Sharpness `s ≥ 1` takes the sharp rule and passes
/// `s − 1` to the two child edges; `0 < s < 1` blends the smooth and the
/// sharp rule by `s`. Boundary edges are infinitely sharp.
pub fn step(m: &PolyMesh) -> Result<PolyMesh, ShapeError> {
    let topo = PolyTopology::new(m)?;
    let d = |i: u32| m.p[i as usize].as_dvec3();
    let centroid = |f: &Vec<u32>| f.iter().map(|&i| d(i)).sum::<DVec3>() / f.len() as f64;
    let face_pts: Vec<DVec3> = m.faces.iter().map(centroid).collect();
    let mut p: Vec<DVec3> = Vec::with_capacity(m.p.len() + topo.edges.len() + m.faces.len());
    // vertex points
    for v in 0..m.p.len() as u32 {
        let nb = &topo.neighbours[v as usize];
        let fs = &topo.faces_of[v as usize];
        let sharp: Vec<(u32, f32)> = nb
            .iter()
            .map(|&w| (w, topo.sharpness(m, v, w)))
            .filter(|&(_, s)| s > 0.0)
            .collect();
        let smooth = || {
            let n = nb.len() as f64;
            let fa = fs.iter().map(|&f| face_pts[f as usize]).sum::<DVec3>() / fs.len() as f64;
            let ra = nb.iter().map(|&w| (d(v) + d(w)) * 0.5).sum::<DVec3>() / n;
            (fa + ra * 2.0 + d(v) * (n - 3.0)) / n
        };
        let q = match sharp.len() {
            _ if fs.is_empty() => d(v),
            0 | 1 => smooth(),
            // a boundary vertex with a single face is a corner
            2 if fs.len() > 1 => {
                let crease = d(v) * 0.75 + (d(sharp[0].0) + d(sharp[1].0)) * 0.125;
                let s = (0.5 * (sharp[0].1 + sharp[1].1)).min(1.0) as f64;
                if s >= 1.0 {
                    crease
                } else {
                    smooth() * (1.0 - s) + crease * s
                }
            }
            _ => d(v),
        };
        p.push(q);
    }
    // edge points, in a fixed order: by face, then by edge of the face
    let mut edge_index: HashMap<(u32, u32), u32> = HashMap::new();
    let mut creases = HashMap::new();
    for face in &m.faces {
        for k in 0..face.len() {
            let (a, b) = (face[k], face[(k + 1) % face.len()]);
            if edge_index.contains_key(&key(a, b)) {
                continue;
            }
            let fs = &topo.edges[&key(a, b)];
            let s = topo.sharpness(m, a, b);
            let mid = (d(a) + d(b)) * 0.5;
            let q = if fs.len() == 1 || s >= 1.0 {
                mid
            } else {
                let smooth =
                    (d(a) + d(b) + face_pts[fs[0] as usize] + face_pts[fs[1] as usize]) * 0.25;
                smooth * (1.0 - s as f64) + mid * s as f64
            };
            let e = p.len() as u32;
            edge_index.insert(key(a, b), e);
            if fs.len() == 2 && s > 1.0 {
                creases.insert(key(a, e), s - 1.0);
                creases.insert(key(e, b), s - 1.0);
            }
            p.push(q);
        }
    }
    // face points and the quads
    let mut faces = Vec::with_capacity(4 * m.faces.len());
    for (f, face) in m.faces.iter().enumerate() {
        let c = p.len() as u32;
        p.push(face_pts[f]);
        let n = face.len();
        for k in 0..n {
            let (prev, v, next) = (face[(k + n - 1) % n], face[k], face[(k + 1) % n]);
            faces.push(vec![
                v,
                edge_index[&key(v, next)],
                c,
                edge_index[&key(prev, v)],
            ]);
        }
    }
    Ok(PolyMesh {
        p: p.iter().map(|v| v.as_vec3()).collect(),
        faces,
        creases,
    })
}

/// Each vertex's limit position (Halstead et al. 1993 for quad meshes):
/// interior `(n² v + 4 Σ eᵢ + Σ fᵢ) / (n (n + 5))` with `eᵢ` its edge
/// neighbours and `fᵢ` the vertex opposite it in each quad; on a crease or a
/// boundary (two sharp edges) the B-spline curve's `(a + 4v + b)/6`; a corner
/// (three or more sharp edges, or a boundary vertex with one face) stays.
/// Needs a mesh of quads (any mesh after one step).
pub fn limit(m: &PolyMesh) -> Result<Vec<Vec3>, ShapeError> {
    let topo = PolyTopology::new(m)?;
    let d = |i: u32| m.p[i as usize].as_dvec3();
    let mut out = Vec::with_capacity(m.p.len());
    for v in 0..m.p.len() as u32 {
        let nb = &topo.neighbours[v as usize];
        let fs = &topo.faces_of[v as usize];
        let sharp: Vec<u32> = nb
            .iter()
            .copied()
            .filter(|&w| topo.sharpness(m, v, w) > 0.0)
            .collect();
        let q = if fs.is_empty() {
            d(v)
        } else {
            match sharp.len() {
                0 | 1 => {
                    let n = nb.len() as f64;
                    let e: DVec3 = nb.iter().map(|&w| d(w)).sum();
                    let f: DVec3 = fs
                        .iter()
                        .map(|&f| {
                            let face = &m.faces[f as usize];
                            let k = face.iter().position(|&x| x == v).unwrap_or(0);
                            d(face[(k + 2) % face.len()])
                        })
                        .sum();
                    (d(v) * (n * n) + e * 4.0 + f) / (n * (n + 5.0))
                }
                2 if fs.len() > 1 => (d(sharp[0]) + d(v) * 4.0 + d(sharp[1])) / 6.0,
                _ => d(v),
            }
        };
        out.push(q.as_vec3());
    }
    Ok(out)
}

/// A Catmull–Clark subdivision surface (`Shape "catmullclark"`, an
/// extension): a polygon control mesh given as Embree's buffers are — a
/// vertex count per face (`"integer nverts"`), the faces' indices
/// (`"integer indices"`), the vertices (`"point P"`) — with optional creases
/// (`"integer creaseedges"`, pairs of vertex indices, and
/// `"float creaseweights"`, a sharpness per pair), subdivided `levels` times
/// (`"integer levels"`, default 3), its vertices pushed to their limit
/// positions, each quad split into two triangles along its first diagonal,
/// normals from the faces. Boundary edges are sharp; a boundary vertex with
/// a single face is a corner.
#[derive(Debug)]
pub struct CatmullClark {
    common: ShapeCommon,
    /// The control mesh.
    pub control: PolyMesh,
    /// Subdivision levels.
    pub levels: u32,
    /// The level chosen from the camera, for `levels "auto"`.
    pub lod: super::LevelOfDetail,
    bound: Bounds3,
    mesh: OnceLock<Result<Arc<MeshData>, ShapeError>>,
}

impl CatmullClark {
    /// A Catmull–Clark surface. Errors: every topology error of the control
    /// mesh, a vertex that is not finite, a crease naming no edge or with a
    /// negative or non-finite sharpness, more than [`super::MAX_LEVELS`].
    pub fn new(
        control: PolyMesh,
        levels: u32,
        common: ShapeCommon,
    ) -> Result<CatmullClark, ShapeError> {
        if levels > super::MAX_LEVELS {
            return Err(invalid(format!(
                "{levels} levels: at most {}",
                super::MAX_LEVELS
            )));
        }
        if let Some(k) = control.p.iter().position(|v| !v.is_finite()) {
            return Err(invalid(format!("P[{k}] is not finite")));
        }
        super::check_size("catmullclark", Self::triangles_at(&control, levels), levels)?;
        let topo = PolyTopology::new(&control)?;
        for (&(a, b), &s) in &control.creases {
            if !topo.edges.contains_key(&(a, b)) {
                return Err(invalid(format!("the crease ({a}, {b}) is not an edge")));
            }
            if !(s >= 0.0) || !s.is_finite() {
                return Err(invalid(format!("the crease ({a}, {b}) has sharpness {s}")));
            }
        }
        let bound = control
            .faces
            .iter()
            .flatten()
            .fold(Bounds3::EMPTY, |b, &i| b.union_point(control.p[i as usize]));
        Ok(CatmullClark {
            common,
            control,
            levels,
            lod: super::LevelOfDetail::fixed(),
            bound,
            mesh: OnceLock::new(),
        })
    }

    /// How many triangles `control` makes at `levels` (at least one step):
    /// an `n`-gon gives `n` quads, each quad 4 a level after that, 2 triangles
    /// a quad.
    fn triangles_at(control: &PolyMesh, levels: u32) -> u128 {
        let quads: u128 = control.faces.iter().map(|f| f.len() as u128).sum();
        2 * quads * 4u128.pow(levels.max(1) - 1)
    }

    /// `Shape "catmullclark"` from its parameters (see [`CatmullClark`]).
    pub fn from_params(set: &ParamSet, site: &mut ShapeSite) -> Result<Arc<dyn Shape>, SceneError> {
        let need = |what: &str| site.err(format!("Shape \"catmullclark\" needs \"{what}\""));
        let counts = set.ints("nverts")?.ok_or_else(|| need("integer nverts"))?;
        let indices = set
            .ints("indices")?
            .ok_or_else(|| need("integer indices"))?;
        let p = set
            .vec3s("P", &["point3"])?
            .ok_or_else(|| need("point P"))?;
        let at = |name: &str| set.loc_of(name).unwrap_or(site.loc);
        let err = |name: &str, msg: String| {
            SceneError::at(at(name), format!("Shape \"catmullclark\": {msg}"))
        };
        // summed in i128: counts near i64::MAX must not wrap to the length
        let total: i128 = counts.iter().map(|&c| i128::from(c)).sum();
        if counts.iter().any(|&c| c < 3) || total != indices.len() as i128 {
            return Err(err(
                "nverts",
                format!(
                    "\"nverts\" must give each face 3 or more vertices and sum to the {} indices (it sums to {total})",
                    indices.len()
                ),
            ));
        }
        let mut faces = Vec::with_capacity(counts.len());
        let mut at_index = 0usize;
        for &c in &counts {
            let f = &indices[at_index..at_index + c as usize];
            if let Some(&i) = f.iter().find(|&&i| i < 0 || i as usize >= p.len()) {
                return Err(err(
                    "indices",
                    format!("index {i} is out of range for {} vertices", p.len()),
                ));
            }
            faces.push(f.iter().map(|&i| i as u32).collect());
            at_index += c as usize;
        }
        let mut creases = HashMap::new();
        if let Some(ce) = set.ints("creaseedges")? {
            let w = set.floats("creaseweights")?.unwrap_or_default();
            if ce.len() % 2 != 0 || w.len() * 2 != ce.len() {
                return Err(err(
                    "creaseedges",
                    format!(
                        "{} crease indices and {} weights: a pair of indices per weight",
                        ce.len(),
                        w.len()
                    ),
                ));
            }
            for (pair, &s) in ce.chunks_exact(2).zip(&w) {
                let (a, b) = (pair[0], pair[1]);
                if let Some(&i) = pair.iter().find(|&&i| i < 0 || i as usize >= p.len()) {
                    return Err(err(
                        "creaseedges",
                        format!(
                            "crease edge {a}–{b}: index {i} is out of range for {} vertices",
                            p.len()
                        ),
                    ));
                }
                if creases.insert(key(a as u32, b as u32), s).is_some() {
                    site.ignored.push((
                        format!(
                            "an earlier weight of crease edge {a}–{b} of Shape \"catmullclark\" (given twice; the last is used)"
                        ),
                        at("creaseedges"),
                    ));
                }
            }
        }
        let (levels, lod) = super::levels_param(set, site, &["levels"])?;
        let control = PolyMesh { p, faces, creases };
        let mut s = CatmullClark::new(control, levels, site.common).map_err(|e| site.error(e))?;
        if let Some(cap) = lod.cap() {
            super::check_size("catmullclark", Self::triangles_at(&s.control, cap), cap)
                .map_err(|e| site.error(e))?;
        }
        let degenerate =
            super::degenerate_faces(s.control.faces.iter().map(Vec::as_slice), &s.control.p);
        super::note_degenerate(site, "catmullclark", &degenerate, s.control.faces.len());
        s.lod = lod;
        Ok(Arc::new(s))
    }

    /// The control mesh after `level` steps (before the limit step).
    pub fn level(&self, level: u32) -> Result<PolyMesh, ShapeError> {
        let mut m = self.control.clone();
        for _ in 0..level {
            m = step(&m)?;
        }
        Ok(m)
    }

    /// The refined surface at `levels` (at least one step, so that every
    /// face is a quad): limit positions, each quad `(a, b, c, d)` split into
    /// `(a, b, c)` and `(a, c, d)`.
    pub fn triangles(&self, levels: u32) -> Result<Level, ShapeError> {
        let m = self.level(levels.max(1))?;
        let p = limit(&m)?;
        let faces = m
            .faces
            .iter()
            .flat_map(|f| [[f[0], f[1], f[2]], [f[0], f[2], f[3]]])
            .collect();
        Ok(Level { p, faces })
    }

    fn refined(&self) -> Result<&Arc<MeshData>, &ShapeError> {
        self.mesh
            .get_or_init(|| {
                let l = self.triangles(self.lod.effective(self.levels))?;
                let n = face_normals(&l);
                let input = MeshInput {
                    indices: l.faces.iter().flatten().map(|&i| i as i64).collect(),
                    p: l.p,
                    n: Some(n),
                    ..MeshInput::default()
                };
                let c = &self.common;
                let data = MeshData::refined("catmullclark", input, c)?;
                Ok(Arc::new(data))
            })
            .as_ref()
    }
}

impl Refines for CatmullClark {
    fn refine(&self) -> Result<Arc<MeshData>, ShapeError> {
        self.refined().cloned().map_err(Clone::clone)
    }

    /// The surface subdivided exactly ([`super::exact`]).
    #[cfg(feature = "reference")]
    fn exact_mesh(&self, data: &Arc<MeshData>) -> Option<Arc<super::exact::ExactMesh>> {
        super::exact::catmull_clark_mesh(self, data)
    }

    fn refined_yet(&self) -> Option<Result<Arc<MeshData>, ShapeError>> {
        self.mesh.get().cloned()
    }
}

impl MeshShape for CatmullClark {
    fn common(&self) -> &ShapeCommon {
        &self.common
    }

    fn kind(&self) -> ShapeKind<'_> {
        ShapeKind::Refined(RefinedRef::CatmullClark(self))
    }

    /// The control mesh's box, grown by 10⁻⁴ of its size: every rule is a
    /// convex combination (crease blends too), so the surface lies in the
    /// control points' convex hull; the growth covers the `f32` rounding.
    fn object_bound(&self) -> Bounds3 {
        self.bound
            .expand(1e-4 * self.bound.diagonal().length().max(f32::MIN_POSITIVE))
    }
}
