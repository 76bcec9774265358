//! Constructive solid geometry (an extension): the union, intersection or
//! difference of two closed solids.
//!
//! ```text
//! ObjectBegin "ball"  Shape "sphere" "float radius" [ 1 ]  ObjectEnd
//! ObjectBegin "box"   Shape "trianglemesh" ...             ObjectEnd
//! Shape "csg" "string operation" "difference" "string operands" [ "ball" "box" ]
//! ```
//!
//! Each operand is a named object (`ObjectBegin`), placed by the transform
//! at the `csg` directive as an `ObjectInstance` would be: the solid its
//! shapes bound. An operand's shapes must be closed surfaces (full spheres,
//! shapes whose triangle mesh is closed: every edge met by two triangles,
//! once each way round, as meshes, Menger sponges and closed subdivision
//! surfaces; `csg` shapes themselves), or one capped quadric: a full
//! cylinder with a full disk at `zmin` and one at `zmax`, or a full cone
//! with a full disk at its base, under one transform. Anything else (a
//! cylinder without caps, a disk, a partial sphere) is an error at the
//! directive: it bounds no solid.
//!
//! An operand's surfaces are split into closed pieces: a sphere, a capped
//! quadric (its side and caps together) or a csg shape is one piece; a
//! mesh has one piece for each set of triangles joined by shared edges. A
//! mesh's winding is taken from the sign of its enclosed volume, and a piece
//! of it wound the other way (its own volume of the other sign) is a
//! cavity. The operand is where its winding number is positive: the pieces
//! enclosing a point less the cavities enclosing it. So two solids that
//! overlap in one operand (two meshes, or one mesh of two overlapping
//! closed parts) are their union, and a cavity inside a solid is carved out
//! of it. A single piece whose surface passes through itself is not
//! detected (it bounds no solid, and the answer follows its crossings).
//!
//! A ray is answered from every crossing of each piece along it, `t > 0`,
//! each into its enclosed region or out of it (for a quadric, by the
//! direction its implicit function changes in; for a mesh, by the side of
//! its outward normal the ray comes from). A piece's region along the ray
//! is set by its last crossing (so two hits at an edge shared by two
//! triangles count once), and before the first by whether that one leaves
//! it. Crossings at the same `t` are taken together; the first `t` at which
//! the operation's state changes, in `(0, tmax]`, is the hit, with the
//! geometry of the crossing there that changed its piece, of the first
//! operand whose inside changed (its normal flipped for the subtracted
//! operand of a difference). The operands' primitives are numbered one
//! after the other, the first operand's first.
//!
//! The exact answer (the `certified` method, and the reference) takes the
//! reference's crossings, `t` and sides exactly, and decides the result by
//! the reference's own implementation of this rule
//! ([`ulpray_reference::csg_events`]), with the crossings in their exact
//! order: none of its decisions share code with the `f32` path.

use std::sync::{Arc, OnceLock};

use crate::accel::{BuildItem, WideBvh8};
use crate::geometry::{Bounds3, Ray};
use crate::interaction::Hit;
use crate::method::Method;
use crate::params::{ParamSet, SceneError};
use crate::shapes::{Instance, QuadricRef, Shape, ShapeCommon, ShapeKind, ShapeSite, Triangle};

/// A boolean operation on two solids.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CsgOp {
    /// In either.
    Union,
    /// In both.
    Intersection,
    /// In the first and not in the second.
    Difference,
}

impl CsgOp {
    /// The operation on "inside the first", "inside the second".
    #[must_use]
    pub fn apply(self, a: bool, b: bool) -> bool {
        match self {
            CsgOp::Union => a || b,
            CsgOp::Intersection => a && b,
            CsgOp::Difference => a && !b,
        }
    }

    /// Its name in scene files.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            CsgOp::Union => "union",
            CsgOp::Intersection => "intersection",
            CsgOp::Difference => "difference",
        }
    }
}

/// One surface of an operand: the shape in world space, the number its
/// primitives start at in the csg shape, the sign that turns its mesh's
/// normals outward.
pub type Surface = (Arc<dyn Shape>, u32, f32);

/// One crossing of a solid's boundary along a ray.
#[derive(Clone, Copy, Debug)]
pub struct Crossing {
    /// The hit there.
    pub hit: Hit,
    /// Whether the ray enters the solid there (else it leaves).
    pub entering: bool,
}

/// One operand: the object placed, and its surfaces in world space
/// (numbered and signed once, at the directive).
#[derive(Debug)]
struct Operand {
    name: String,
    solid: Instance,
    surfaces: Vec<Surface>,
    // a tree over each mesh surface's triangles (by the surface's index),
    // built on first use: a ray meets the triangles of its path, not all
    trees: Vec<OnceLock<WideBvh8>>,
    // which piece each surface's crossings are of (by the surface's index)
    pieces: Vec<Pieces>,
    // whether each piece is a cavity (by the piece's number)
    cavities: Vec<bool>,
}

/// Which of its operand's closed pieces a surface's crossings are of.
#[derive(Clone, Debug)]
enum Pieces {
    /// One piece: a sphere's, a capped quadric's (its side and caps
    /// together), a csg shape's.
    One(usize),
    /// A mesh's: one piece for each set of triangles joined by edges, by
    /// triangle.
    ByTriangle(Vec<usize>),
}

impl Pieces {
    /// The piece a crossing of triangle `tri` (or of the one surface) is of.
    fn of(&self, tri: u32) -> usize {
        match self {
            Pieces::One(p) => *p,
            Pieces::ByTriangle(v) => v.get(tri as usize).copied().unwrap_or(0),
        }
    }
}

/// A closed mesh's winding sign and its pieces: for each triangle the
/// piece it is in (numbered from 0), and whether each piece is a cavity
/// (wound the other way from the mesh as a whole).
type MeshPieces = (f32, Vec<usize>, Vec<bool>);

/// A mesh's pieces alone: each triangle's, and whether each is a cavity.
type TrianglePieces = (Vec<usize>, Vec<bool>);

/// `Shape "csg"`: see the module.
#[derive(Debug)]
pub struct Csg {
    common: ShapeCommon,
    op: CsgOp,
    operands: [Operand; 2],
    // both operands' primitive numbers
    prims: u32,
    bound: Bounds3,
}

/// A capped cylinder (a full cylinder and two full disks closing it at
/// `zmin` and `zmax`) or a capped cone (a full cone and a full disk at its
/// base), all under one transform: the sign of each surface's outward side
/// relative to its implicit function (1 for the side and a top cap, whose
/// outside is where the function is positive; −1 for a bottom cap). `None`
/// for any other set of shapes.
fn capped(shapes: &[Arc<dyn Shape>]) -> Option<Vec<f32>> {
    let full = |phimax: f32| phimax >= std::f32::consts::TAU;
    let first = shapes.first()?;
    let m = first.common().object_to_world.matrix().to_cols_array();
    if shapes
        .iter()
        .any(|s| s.common().object_to_world.matrix().to_cols_array() != m)
    {
        return None;
    }
    // the side, and where its caps must be (height, radius, sign)
    let mut caps: Vec<(f32, f32, f32)> = Vec::new();
    let mut side = None;
    for (i, s) in shapes.iter().enumerate() {
        match s.kind() {
            ShapeKind::Quadric(QuadricRef::Cylinder(c)) if side.is_none() => {
                let c = c.surface();
                if !full(c.phimax) {
                    return None;
                }
                side = Some(i);
                caps = vec![(c.zmin, c.radius, -1.0), (c.zmax, c.radius, 1.0)];
            }
            ShapeKind::Quadric(QuadricRef::Cone(c)) if side.is_none() => {
                let c = c.surface();
                if !full(c.phimax) {
                    return None;
                }
                side = Some(i);
                caps = vec![(0.0, c.radius, -1.0)];
            }
            // the caps, a second side, or a shape this rule does not take
            ShapeKind::Quadric(
                QuadricRef::Cylinder(_)
                | QuadricRef::Cone(_)
                | QuadricRef::Sphere(_)
                | QuadricRef::Disk(_)
                | QuadricRef::Paraboloid(_)
                | QuadricRef::Hyperboloid(_),
            )
            | ShapeKind::Refined(_)
            | ShapeKind::Surfels(_)
            | ShapeKind::Csg(_)
            | ShapeKind::Instance(_) => {}
        }
    }
    let side = side?;
    if shapes.len() != caps.len() + 1 {
        return None;
    }
    let mut signs = vec![1.0; shapes.len()];
    let mut used = vec![false; caps.len()];
    for (i, s) in shapes.iter().enumerate() {
        if i == side {
            continue;
        }
        let d = match s.kind() {
            ShapeKind::Quadric(QuadricRef::Disk(d)) => d,
            ShapeKind::Quadric(
                QuadricRef::Sphere(_)
                | QuadricRef::Cylinder(_)
                | QuadricRef::Cone(_)
                | QuadricRef::Paraboloid(_)
                | QuadricRef::Hyperboloid(_),
            )
            | ShapeKind::Refined(_)
            | ShapeKind::Surfels(_)
            | ShapeKind::Csg(_)
            | ShapeKind::Instance(_) => return None,
        };
        let d = d.surface();
        if !full(d.phimax) || d.inner_radius != 0.0 {
            return None;
        }
        let k = caps
            .iter()
            .enumerate()
            .position(|(k, c)| !used[k] && c.0 == d.height && c.1 == d.radius)?;
        used[k] = true;
        signs[i] = caps[k].2;
    }
    Some(signs)
}

/// Whether a shape bounds a solid, the sign of its mesh's winding (1:
/// counter-clockwise seen from outside), and a mesh's pieces. Errors say
/// why not.
fn closed(shape: &dyn Shape) -> Result<(f32, Option<TrianglePieces>), String> {
    let whole = |r: Result<f32, String>| r.map(|s| (s, None));
    match shape.kind() {
        ShapeKind::Quadric(QuadricRef::Sphere(q)) => {
            let s = q.surface();
            let full =
                s.phimax >= std::f32::consts::TAU && s.zmin <= -s.radius && s.zmax >= s.radius;
            whole(if full {
                Ok(1.0)
            } else {
                Err("a partial sphere bounds no solid".into())
            })
        }
        ShapeKind::Csg(_) => Ok((1.0, None)),
        ShapeKind::Refined(r) => {
            let data = r.refines().refine().map_err(|e| e.to_string())?;
            let (sign, tris, cavities) = mesh_orientation(&data).ok_or_else(|| {
                format!("its {} is not a closed mesh (an edge is not met by two triangles, once each way round, or a piece of it encloses no volume)", shape.name())
            })?;
            Ok((sign, Some((tris, cavities))))
        }
        ShapeKind::Quadric(QuadricRef::Cylinder(_) | QuadricRef::Disk(_) | QuadricRef::Cone(_)) => {
            whole(Err(format!(
            "a {} alone bounds no solid (a full cylinder takes a full disk at zmin and at zmax, a full cone one at its base, under the same transform)",
            shape.name()
        )))
        }
        ShapeKind::Quadric(QuadricRef::Paraboloid(_) | QuadricRef::Hyperboloid(_))
        | ShapeKind::Surfels(_)
        | ShapeKind::Instance(_) => whole(Err(format!(
            "a {} bounds no solid (operands take full spheres, closed meshes and csg shapes)",
            shape.name()
        ))),
    }
}

/// The sign of a closed mesh's winding (by the enclosed volume, Σ p₀·(p₁ ×
/// p₂)/6) and its pieces (triangles joined by shared edges; a piece is a
/// cavity where its own volume has the other sign), or `None` when the
/// mesh is not closed or a piece encloses no volume: vertices are the same
/// where their `f32` positions are, and every edge must be met once each
/// way round.
fn mesh_orientation(data: &crate::shapes::MeshData) -> Option<MeshPieces> {
    use std::collections::HashMap;
    let key = |i: u32| {
        let p = data.p[i as usize];
        [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()]
    };
    // the balance of each edge's two ways round, and a triangle on it
    let mut edges: HashMap<([u32; 3], [u32; 3]), (i32, usize)> = HashMap::new();
    // union-find over the triangles, joined where they share an edge
    let mut parent: Vec<usize> = (0..data.tris.len()).collect();
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    for (j, t) in data.tris.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (key(t[k]), key(t[(k + 1) % 3]));
            let (lo, hi, s) = if a < b { (a, b, 1) } else { (b, a, -1) };
            let e = edges.entry((lo, hi)).or_insert((0, j));
            e.0 += s;
            let (x, y) = (root(&mut parent, e.1), root(&mut parent, j));
            parent[x] = y;
        }
    }
    if data.tris.is_empty() || edges.values().any(|&(c, _)| c != 0) {
        return None;
    }
    // pieces numbered in the order of their first triangle, and their volumes
    let mut number: HashMap<usize, usize> = HashMap::new();
    let mut piece = Vec::with_capacity(data.tris.len());
    let mut volumes: Vec<f64> = Vec::new();
    for (j, t) in data.tris.iter().enumerate() {
        let r = root(&mut parent, j);
        let n = *number.entry(r).or_insert_with(|| {
            volumes.push(0.0);
            volumes.len() - 1
        });
        piece.push(n);
        let p = |k: usize| data.p[t[k] as usize].as_dvec3();
        volumes[n] += p(0).dot(p(1).cross(p(2))) / 6.0;
    }
    let volume: f64 = volumes.iter().sum();
    if volume == 0.0 || volumes.contains(&0.0) {
        return None;
    }
    let sign = volume.signum();
    let cavities = volumes.iter().map(|v| v.signum() != sign).collect();
    Some((sign as f32, piece, cavities))
}

impl Csg {
    /// `Shape "csg"`: `"string operation"` (`union`, `intersection` or
    /// `difference`) and `"string operands"`, two named objects.
    pub fn from_params(set: &ParamSet, site: &mut ShapeSite) -> Result<Arc<dyn Shape>, SceneError> {
        let at = |name: &str| set.loc_of(name).unwrap_or(site.loc);
        let op = match set.string("operation")?.as_deref() {
            Some("union") => CsgOp::Union,
            Some("intersection") => CsgOp::Intersection,
            Some("difference") => CsgOp::Difference,
            other => {
                return Err(SceneError::at(
                    at("operation"),
                    format!(
                        "Shape \"csg\": \"operation\" is {}: union, intersection or difference",
                        other.map_or("missing".to_string(), |o| format!("\"{o}\""))
                    ),
                ))
            }
        };
        let names = set.strings("operands")?.unwrap_or_default();
        if names.len() != 2 {
            return Err(SceneError::at(
                at("operands"),
                format!(
                    "Shape \"csg\": \"operands\" names {} objects: it takes two",
                    names.len()
                ),
            ));
        }
        let o2w = site.common.object_to_world;
        let place = o2w.matrix().as_dmat4();
        let mut operands = Vec::with_capacity(2);
        // the first primitive number of the operand being built
        let mut next = 0u32;
        for name in &names {
            let proto = site.objects.get(name).cloned().ok_or_else(|| {
                SceneError::at(
                    at("operands"),
                    format!("Shape \"csg\": no object \"{name}\" (define it with ObjectBegin before the csg shape)"),
                )
            })?;
            if proto.shapes.is_empty() {
                return Err(SceneError::at(
                    at("operands"),
                    format!("Shape \"csg\": object \"{name}\" has no shapes"),
                ));
            }
            let common = ShapeCommon::new(o2w, false, site.common.id);
            let solid = Instance::new(proto, place, common);
            let children = solid
                .children()
                .map_err(|e| site.err(format!("Shape \"csg\": operand \"{name}\": {e}")))?;
            // the surfaces' outward signs, their pieces, and which pieces
            // are cavities: a capped quadric is one piece, a sphere or a csg
            // shape one each, a mesh one for each set of joined triangles
            let (outward, pieces, cavities) = match capped(&children.shapes) {
                Some(signs) => {
                    let one = vec![Pieces::One(0); signs.len()];
                    (signs, one, vec![false])
                }
                None => {
                    let n = children.shapes.len();
                    let (mut outward, mut pieces) = (Vec::with_capacity(n), Vec::with_capacity(n));
                    let mut cavities = Vec::new();
                    for s in &children.shapes {
                        let (sign, mesh) = closed(s.as_ref()).map_err(|why| {
                            site.err(format!(
                                "Shape \"csg\": operand \"{name}\" is not a closed solid: {why}"
                            ))
                        })?;
                        outward.push(sign);
                        let base = cavities.len();
                        match mesh {
                            Some((tris, cav)) => {
                                pieces.push(Pieces::ByTriangle(
                                    tris.into_iter().map(|p| p + base).collect(),
                                ));
                                cavities.extend(cav);
                            }
                            None => {
                                pieces.push(Pieces::One(base));
                                cavities.push(false);
                            }
                        }
                    }
                    (outward, pieces, cavities)
                }
            };
            let surfaces: Vec<Surface> = children
                .shapes
                .iter()
                .zip(&children.first_prim)
                .zip(outward)
                .map(|((s, &f), sign)| (s.clone(), next + f, sign))
                .collect();
            next += match (children.first_prim.last(), children.shapes.last()) {
                (Some(&f), Some(s)) => f + s.kind().prims().unwrap_or(0),
                _ => 0,
            };
            operands.push(Operand {
                name: name.clone(),
                solid,
                trees: surfaces.iter().map(|_| OnceLock::new()).collect(),
                surfaces,
                pieces,
                cavities,
            });
        }
        let [a, b]: [Operand; 2] = operands
            .try_into()
            .map_err(|_| site.err("Shape \"csg\": two operands"))?;
        let bound = match op {
            CsgOp::Union => a.solid.world_bound().union(&b.solid.world_bound()),
            CsgOp::Intersection => {
                let both = a.solid.world_bound().intersection(&b.solid.world_bound());
                if both.is_empty() {
                    a.solid.world_bound()
                } else {
                    both
                }
            }
            CsgOp::Difference => a.solid.world_bound(),
        };
        Ok(Arc::new(Csg {
            common: site.common,
            op,
            operands: [a, b],
            prims: next,
            bound,
        }))
    }

    /// The operation.
    #[must_use]
    pub fn op(&self) -> CsgOp {
        self.op
    }

    /// How many primitive numbers it takes (both operands').
    #[must_use]
    pub fn prims(&self) -> u32 {
        self.prims
    }

    /// The operands' names and their surfaces in world space, each with the
    /// number its primitives start at in this shape (the first operand's
    /// from 0, the second's after them) and its outward sign.
    pub fn operands(&self) -> impl Iterator<Item = (&str, &[Surface])> {
        self.operands
            .iter()
            .map(|o| (o.name.as_str(), o.surfaces.as_slice()))
    }

    /// Every crossing of the result's boundary at `t > 0`, nearest first:
    /// where the operation's state changes.
    #[must_use]
    pub fn crossings(&self, ray: &Ray, method: Method) -> Vec<Crossing> {
        let mut all: Vec<Tagged> = Vec::new();
        for (k, o) in self.operands.iter().enumerate() {
            let surfaces = o.surfaces.iter().zip(&o.trees).zip(&o.pieces);
            for (((s, first, sign), tree), pieces) in surfaces {
                for mut c in surface_crossings(s.as_ref(), tree, ray, method, *sign) {
                    let piece = pieces.of(c.hit.dg.prim);
                    c.hit.dg.prim += first;
                    all.push(Tagged {
                        operand: k,
                        piece,
                        into_region: c.entering != o.cavities[piece],
                        crossing: c,
                    });
                }
            }
        }
        let [a, b] = &self.operands;
        combine(self.op, [&a.cavities, &b.cavities], all)
    }

    /// The first crossing of the result in `(0, tmax]` by `method`.
    fn first_crossing(&self, ray: &Ray, method: Method) -> Option<Hit> {
        self.crossings(ray, method)
            .into_iter()
            .map(|c| c.hit)
            .find(|h| h.t > 0.0 && h.t <= ray.tmax)
    }
}

/// The triangles of `data` whose box the line of `ray` meets (`t` from 0
/// on, whatever its `tmax`), by `tree` (built over the triangles' boxes on
/// first use): every triangle the ray can cross, in no order. The tree's
/// node test culls no box the exact ray meets.
fn triangles_on(
    tree: &OnceLock<WideBvh8>,
    data: &crate::shapes::MeshData,
    ray: &Ray,
) -> Vec<usize> {
    let tree = tree.get_or_init(|| {
        let items: Vec<BuildItem> = (0..data.tris.len())
            .map(|k| {
                let [a, b, c] = data.vertices(k);
                BuildItem {
                    bounds: Bounds3::new(a, b).union_point(c),
                    condition: 1.0,
                }
            })
            .collect();
        WideBvh8::build(&items)
    });
    let mut ray = *ray;
    ray.tmax = f32::INFINITY;
    let mut out = Vec::new();
    tree.traverse(&ray, |k, tmax| {
        out.push(k);
        Some(tmax)
    });
    out
}

/// A quadric's crossings as a solid's: entering where the implicit
/// function falls, for a surface whose outside is where it is positive
/// (`sign` 1), or where it rises (`sign` −1, a bottom cap).
fn from_rising(v: Vec<(Hit, bool)>, sign: f32) -> Vec<Crossing> {
    v.into_iter()
        .map(|(hit, rising)| Crossing {
            hit: outward(hit, sign),
            entering: rising == (sign < 0.0),
        })
        .collect()
}

/// The hit with its normal turned out of the solid where the surface's
/// own normal points in (`sign` −1: a bottom cap, an inward-wound mesh).
pub(crate) fn outward(mut hit: Hit, sign: f32) -> Hit {
    if sign < 0.0 {
        hit.dg.n = -hit.dg.n;
    }
    hit
}

/// The crossings of one closed surface, nearest first.
fn surface_crossings(
    s: &dyn Shape,
    tree: &OnceLock<WideBvh8>,
    ray: &Ray,
    method: Method,
    sign: f32,
) -> Vec<Crossing> {
    let mut out: Vec<Crossing> = match s.kind() {
        ShapeKind::Quadric(q) => from_rising(q.ops().crossings(ray, method), sign),
        ShapeKind::Csg(c) => c.crossings(ray, method),
        // an operand is a quadric, a csg shape or a closed mesh (`closed`)
        ShapeKind::Surfels(_) | ShapeKind::Instance(_) => Vec::new(),
        ShapeKind::Refined(r) => {
            let Ok(data) = r.refines().refine() else {
                return Vec::new();
            };
            let mut ray = *ray;
            ray.tmax = f32::INFINITY;
            triangles_on(tree, &data, &ray)
                .into_iter()
                .filter_map(|k| {
                    let tri = Triangle::new(data.clone(), k as u32);
                    let hit = tri.intersect(&ray, method)?;
                    let [a, b, c] = data.vertices(k);
                    let n = (b - a).cross(c - a) * sign;
                    let dn = ray.d.dot(n);
                    (dn != 0.0).then_some(Crossing {
                        hit: outward(hit, sign),
                        entering: dn < 0.0,
                    })
                })
                .collect()
        }
    };
    out.sort_by(|a, b| a.hit.t.total_cmp(&b.hit.t));
    out
}

/// A crossing of one piece of an operand.
struct Tagged {
    operand: usize,
    piece: usize,
    // into the piece's enclosed region (for a cavity: into the cavity)
    into_region: bool,
    crossing: Crossing,
}

/// The crossings of the operation's result from the operands' pieces', by
/// the rule of the module: each piece's region set by its last crossing,
/// an operand's inside by its winding number, crossings at the same `t`
/// taken together.
fn combine(op: CsgOp, cavities: [&[bool]; 2], mut all: Vec<Tagged>) -> Vec<Crossing> {
    all.sort_by(|a, b| a.crossing.hit.t.total_cmp(&b.crossing.hit.t));
    // before the first crossing: inside a piece whose first crossing leaves it
    let mut region: [Vec<Option<bool>>; 2] =
        [vec![None; cavities[0].len()], vec![None; cavities[1].len()]];
    for c in &all {
        region[c.operand][c.piece].get_or_insert(!c.into_region);
    }
    let mut region = region.map(|v| {
        v.into_iter()
            .map(|r| r.unwrap_or(false))
            .collect::<Vec<_>>()
    });
    let inside = |region: &[Vec<bool>; 2], k: usize| {
        let solid = region[k]
            .iter()
            .zip(cavities[k])
            .filter(|(&r, &c)| r && !c)
            .count();
        let carved = region[k]
            .iter()
            .zip(cavities[k])
            .filter(|(&r, &c)| r && c)
            .count();
        solid > carved
    };
    let mut out = Vec::new();
    let mut i = 0;
    while i < all.len() {
        let t = all[i].crossing.hit.t;
        let was = [inside(&region, 0), inside(&region, 1)];
        let mut changed_by: [Option<usize>; 2] = [None, None];
        let mut j = i;
        while j < all.len() && all[j].crossing.hit.t == t {
            let c = &all[j];
            if region[c.operand][c.piece] != c.into_region {
                changed_by[c.operand].get_or_insert(j);
            }
            region[c.operand][c.piece] = c.into_region;
            j += 1;
        }
        let now = [inside(&region, 0), inside(&region, 1)];
        let (before, after) = (op.apply(was[0], was[1]), op.apply(now[0], now[1]));
        // the crossing named: the first at this t to change its piece, of
        // the first operand whose inside changed
        let pick = (0..2)
            .filter(|&k| was[k] != now[k])
            .find_map(|k| changed_by[k].map(|x| (k, x)));
        if let (true, Some((k, x))) = (before != after, pick) {
            let mut c = all[x].crossing;
            if op == CsgOp::Difference && k == 1 {
                c.hit.dg.n = -c.hit.dg.n;
            }
            c.entering = after;
            out.push(c);
        }
        i = j;
    }
    out
}

impl Shape for Csg {
    fn common(&self) -> &ShapeCommon {
        &self.common
    }

    fn kind(&self) -> ShapeKind<'_> {
        ShapeKind::Csg(self)
    }

    fn object_bound(&self) -> Bounds3 {
        self.common.world_to_object().bounds(&self.bound)
    }

    fn world_bound(&self) -> Bounds3 {
        self.bound
    }

    /// The first crossing of the result in `(0, tmax]`; for the certified
    /// method, the exact one (every crossing answered by the reference), or
    /// where the reference cannot decide, the watertight one (an undecided
    /// ray is never made a miss).
    fn intersect(&self, ray: &Ray, method: Method) -> Option<Hit> {
        #[cfg(feature = "reference")]
        if method == Method::Certified {
            crate::shapes::note_certified_escalation();
            return match self.exact_hit(ray) {
                Ok(h) => h.map(|(_, h)| h),
                Err(_) => self.first_crossing(ray, Method::Watertight),
            };
        }
        self.first_crossing(ray, method)
    }

    fn intersect_p(&self, ray: &Ray, method: Method) -> bool {
        self.intersect(ray, method).is_some()
    }

    /// The error bound of the operand surface the hit is on (found by its
    /// primitive number).
    fn spawn_error(&self, hit: &Hit) -> Option<glam::Vec3> {
        if hit.p_error.is_some() {
            return hit.p_error;
        }
        // the surface whose numbers the primitive falls among: the last to
        // start at or before it (surfaces are numbered in order)
        let (s, first, _) = self
            .operands()
            .flat_map(|(_, v)| v.iter())
            .take_while(|(_, first, _)| *first <= hit.dg.prim)
            .last()?;
        let mut h = *hit;
        h.dg.prim -= first;
        s.spawn_error(&h)
    }

    /// The operands' surface areas summed: an upper bound on the result's.
    fn area(&self) -> f32 {
        self.operands.iter().map(|o| o.solid.area()).sum()
    }
}

/// Why the exact answer for a csg shape could not be given.
#[cfg(feature = "reference")]
#[derive(Clone, Debug)]
pub enum ExactError {
    /// The reference could not decide (or refused the input).
    Reference(ulpray_reference::ReferenceError),
    /// An operand's surface failed to refine.
    Refinement(crate::shapes::ShapeError),
}

#[cfg(feature = "reference")]
mod exact {
    use std::sync::OnceLock;

    use super::{Crossing, Csg, CsgOp, ExactError};
    use crate::accel::WideBvh8;
    use crate::geometry::Ray;
    use crate::interaction::Hit;
    use crate::shapes::{Shape, ShapeKind, Triangle};
    use ulpray_reference::rug::Rational;
    use ulpray_reference::{
        csg_events, intersect_triangle, CsgCrossing, CsgOpIn, CsgT as ExactT, Query, RayIn,
        ReferenceError, TriangleClass, TriangleQuery,
    };

    /// One exact crossing: `t` correctly rounded (`key`, its `f64`), exactly
    /// where known (a triangle's), entering or not.
    #[derive(Clone, Debug)]
    pub(super) struct ExactCrossing {
        pub key: f64,
        pub exact: ExactT,
        pub crossing: Crossing,
    }

    /// The order of an exact `t` and a rational, where it can be told.
    fn order(x: &ExactT, q: &Rational) -> Option<std::cmp::Ordering> {
        match x {
            ExactT::Rational(a) => Some(a.cmp(q)),
            ExactT::Surd(a) => Some(a.cmp_rational(q)),
            ExactT::Rounded => None,
        }
    }

    fn undecided() -> ExactError {
        ExactError::Reference(ReferenceError::Undecided { precision: 53 })
    }

    fn exact(x: f32) -> Result<Rational, ExactError> {
        ulpray_reference::exact(x).ok_or(ExactError::Reference(ReferenceError::NonFinite))
    }

    /// The exact crossings at `t > 0` of one closed surface (a full
    /// sphere's roots, a closed mesh's triangles, a csg shape's result),
    /// nearest first. A sphere's two roots rounded to the same `f64` are
    /// undecided (a tangent ray, or roots too close to order).
    pub(super) fn crossings(
        s: &dyn Shape,
        tree: &OnceLock<WideBvh8>,
        ray: &Ray,
        sign: f32,
    ) -> Result<Vec<ExactCrossing>, ExactError> {
        let mut out = Vec::new();
        match s.kind() {
            ShapeKind::Quadric(q) => {
                let shape_in = crate::shapes::reference_shape_in(q);
                let query = Query {
                    ray: RayIn {
                        o: ray.o.to_array(),
                        d: ray.d.to_array(),
                        tmax: f32::INFINITY,
                    },
                    shape: shape_in,
                    object_to_world: s.common().object_to_world.matrix().to_cols_array(),
                    reverse_orientation: s.common().reverse_orientation,
                };
                for x in ulpray_reference::crossings(&query).map_err(ExactError::Reference)? {
                    let p = ray.at(x.t.f32);
                    let dg = q.ops().surface_geometry(p);
                    let hit = Hit {
                        t: x.t.f32,
                        dg,
                        p_error: None,
                        barycentric: None,
                    };
                    out.push(ExactCrossing {
                        key: x.t.f64,
                        exact: ExactT::Surd(x.t_exact),
                        crossing: Crossing {
                            hit: super::outward(hit, sign),
                            entering: x.rising == (sign < 0.0),
                        },
                    });
                }
            }
            ShapeKind::Csg(c) => out = result(c, ray)?,
            // an operand is a quadric, a csg shape or a closed mesh (`closed`)
            ShapeKind::Surfels(_) | ShapeKind::Instance(_) => {}
            ShapeKind::Refined(r) => {
                let data = r.refines().refine().map_err(ExactError::Refinement)?;
                let d = [exact(ray.d.x)?, exact(ray.d.y)?, exact(ray.d.z)?];
                for k in super::triangles_on(tree, &data, ray) {
                    let tri = data.tris[k];
                    let p = [0, 1, 2].map(|j| data.p[tri[j] as usize]);
                    let tq = TriangleQuery {
                        o: ray.o.to_array(),
                        d: ray.d.to_array(),
                        tmax: f32::INFINITY,
                        p: p.map(|v| v.to_array()),
                        uv: None,
                    };
                    let a = intersect_triangle(&tq).map_err(ExactError::Reference)?;
                    let (TriangleClass::Hit(_), Some(t), Some(b)) = (a.class, a.t, a.b) else {
                        continue;
                    };
                    // the exact side: d · ((p1 − p0) × (p2 − p0)), times the winding's sign
                    let v = |j: usize| -> Result<[Rational; 3], ExactError> {
                        Ok([exact(p[j].x)?, exact(p[j].y)?, exact(p[j].z)?])
                    };
                    let (p0, p1, p2) = (v(0)?, v(1)?, v(2)?);
                    let e1: [Rational; 3] =
                        std::array::from_fn(|i| Rational::from(&p1[i] - &p0[i]));
                    let e2: [Rational; 3] =
                        std::array::from_fn(|i| Rational::from(&p2[i] - &p0[i]));
                    let n = [
                        Rational::from(&e1[1] * &e2[2]) - Rational::from(&e1[2] * &e2[1]),
                        Rational::from(&e1[2] * &e2[0]) - Rational::from(&e1[0] * &e2[2]),
                        Rational::from(&e1[0] * &e2[1]) - Rational::from(&e1[1] * &e2[0]),
                    ];
                    let dn = Rational::from(&d[0] * &n[0])
                        + Rational::from(&d[1] * &n[1])
                        + Rational::from(&d[2] * &n[2]);
                    let side = dn.cmp0() as i32 * if sign < 0.0 { -1 } else { 1 };
                    if side == 0 {
                        continue;
                    }
                    let bary = [b[0].f32, b[1].f32, b[2].f32];
                    let mut dg = Triangle::new(data.clone(), k as u32).geometry(bary);
                    dg.p = ray.at(t.f32);
                    let hit = Hit {
                        t: t.f32,
                        dg,
                        p_error: None,
                        barycentric: Some(bary),
                    };
                    out.push(ExactCrossing {
                        key: t.f64,
                        exact: a.t_exact.clone().map_or(ExactT::Rounded, ExactT::Rational),
                        crossing: Crossing {
                            hit: super::outward(hit, sign),
                            entering: side < 0,
                        },
                    });
                }
            }
        }
        out.sort_by(|a, b| a.key.total_cmp(&b.key));
        Ok(out)
    }

    /// The exact crossings of a csg shape's result: its operands' exact
    /// crossings, decided by the reference's own rule
    /// ([`ulpray_reference::csg_events`]: the pieces' winding numbers, the
    /// crossings ordered exactly, undecided where an order that matters
    /// cannot be told), none of it shared with the `f32` path.
    pub(super) fn result(c: &Csg, ray: &Ray) -> Result<Vec<ExactCrossing>, ExactError> {
        let mut all: Vec<ExactCrossing> = Vec::new();
        let mut tagged: Vec<CsgCrossing> = Vec::new();
        for (k, o) in c.operands.iter().enumerate() {
            let surfaces = o.surfaces.iter().zip(&o.trees).zip(&o.pieces);
            for (((s, first, sign), tree), pieces) in surfaces {
                for mut x in crossings(s.as_ref(), tree, ray, *sign)? {
                    let piece = pieces.of(x.crossing.hit.dg.prim);
                    x.crossing.hit.dg.prim += first;
                    tagged.push(CsgCrossing {
                        operand: k,
                        piece,
                        t: x.exact.clone(),
                        key: x.key,
                        into_region: x.crossing.entering != o.cavities[piece],
                    });
                    all.push(x);
                }
            }
        }
        let op = match c.op() {
            CsgOp::Union => CsgOpIn::Union,
            CsgOp::Intersection => CsgOpIn::Intersection,
            CsgOp::Difference => CsgOpIn::Difference,
        };
        let [a, b] = &c.operands;
        let events =
            csg_events(op, [&a.cavities, &b.cavities], &tagged).map_err(ExactError::Reference)?;
        Ok(events
            .into_iter()
            .map(|e| {
                let mut x = all[e.index].clone();
                if e.flip {
                    x.crossing.hit.dg.n = -x.crossing.hit.dg.n;
                }
                x.crossing.entering = e.entering;
                x
            })
            .collect())
    }

    /// The nearest exact crossing of the result in `(0, tmax]`.
    pub(super) fn nearest(c: &Csg, ray: &Ray) -> Result<Option<(f64, Hit)>, ExactError> {
        let tmax = f64::from(ray.tmax);
        let Some(x) = result(c, ray)?.into_iter().next() else {
            return Ok(None);
        };
        let within = if x.key < tmax {
            true
        } else if x.key > tmax || !ray.tmax.is_finite() {
            false
        } else {
            order(&x.exact, &exact(ray.tmax)?).ok_or_else(undecided)? != std::cmp::Ordering::Greater
        };
        Ok(within.then_some((x.key, x.crossing.hit)))
    }
}

#[cfg(feature = "reference")]
impl Csg {
    /// The exact answer: the operands' surfaces' crossings answered by the
    /// reference (a sphere's roots correctly rounded, a triangle's `t` and
    /// side exactly), decided by [`ulpray_reference::csg_events`], the nearest in `(0,
    /// tmax]`, with its `t` rounded to `f64` and its hit (`t` correctly
    /// rounded; the point `o + t·d` and the geometry of the `f32` surface
    /// there). Errors: the order of two operands' crossings that the
    /// rounded roots cannot tell apart.
    pub fn exact_hit(&self, ray: &Ray) -> Result<Option<(f64, Hit)>, ExactError> {
        exact::nearest(self, ray)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shapes::{MeshInput, Refines, TriangleMesh};

    /// A mesh operand's tree gives every triangle a ray crosses, and few
    /// others: on a depth-3 Menger sponge (36,864 triangles), over rays
    /// through it, the triangles the tree gives hold every one the
    /// watertight test hits (found by testing all of them), and they are
    /// under 5% of the mesh a ray (0.16% measured: a ray's cost is what it
    /// meets, not the mesh).
    #[test]
    fn a_mesh_operands_tree_gives_what_the_ray_meets() {
        let input: MeshInput = crate::shapes::refined::fractal::Menger::mesh_input(3);
        let mesh = TriangleMesh::new(
            input,
            crate::geometry::Transform::IDENTITY,
            false,
            crate::shape::ShapeId(0),
        )
        .unwrap();
        let data = mesh.refine().unwrap();
        let tree = OnceLock::new();
        let mut rng = crate::numeric::Rng::new(3);
        let (mut given, mut hits) = (0usize, 0usize);
        let rays = 200;
        for _ in 0..rays {
            let o = (rng.direction() * 4.0).as_vec3();
            let t = (rng.direction() * 0.8).as_vec3();
            let ray = Ray::new(o, t - o);
            let on: std::collections::HashSet<usize> =
                triangles_on(&tree, &data, &ray).into_iter().collect();
            for k in 0..data.tris.len() {
                let tri = Triangle::new(data.clone(), k as u32);
                if tri.intersect(&ray, Method::Watertight).is_some() {
                    hits += 1;
                    assert!(on.contains(&k), "triangle {k} is hit but not given");
                }
            }
            given += on.len();
        }
        assert!(hits > rays, "{hits} hits");
        let share = given as f64 / (rays * data.tris.len()) as f64;
        println!(
            "{hits} hits; the tree gives {:.3}% of the triangles a ray",
            share * 100.0
        );
        assert!(share < 0.05, "{share} of the triangles a ray");
    }
}
