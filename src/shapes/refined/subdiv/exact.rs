//! A subdivision surface refined exactly, from its own `f32` control
//! points under its `f32` matrix, in the numbering of its `f32` refined
//! mesh ([`loop_mesh`], [`catmull_clark_mesh`]): what the certified method searches
//! ([`super::certified`]) and what the exact layer judges the surface by.
//! The reference's questions for the two schemes ([`loop_query`],
//! [`catmull_clark_query`]) are its plain numbers.

use std::sync::Arc;

use ulpray_reference::rug::Rational;
use ulpray_reference::Iv;

use super::{CatmullClark, LoopBeta, LoopSubdiv, Scheme};
use crate::shapes::mesh::reference::ExactVertices;
use crate::shapes::MeshData;
use crate::shapes::Shape;

/// A subdivision surface's refined mesh with its vertices exact: the `f32`
/// mesh (for its triangles, uv and orientation) and each vertex's exact
/// world-space position, from the exact subdivision of the `f32` control
/// points under the `f32` matrix.
#[derive(Debug)]
pub struct ExactMesh {
    /// The `f32` refined mesh.
    pub data: Arc<MeshData>,
    /// Each of its vertices, exactly.
    pub world: ExactVertices,
}

/// `L p + t` for an enclosed point: an enclosure of the world point.
fn world_iv(m: &ulpray_reference::Affine, p: &[Iv; 3]) -> [Iv; 3] {
    let prec = ulpray_reference::IV_PREC;
    std::array::from_fn(|i| {
        let e = |x: &Rational| Iv::rational(x, prec);
        p[0].mul(&e(&m.l[i][0]))
            .add(&p[1].mul(&e(&m.l[i][1])))
            .add(&p[2].mul(&e(&m.l[i][2])))
            .add(&e(&m.t[i]))
    })
}

/// The exactly refined mesh of a Loop or butterfly surface, kept once
/// made: Loop with Warren's β and the butterfly where each vertex
/// a rule needs has valence 3, 4 or 6 or is on the boundary in rationals,
/// Loop's original β and the butterfly at valence 5 and 7 or more in MPFR
/// intervals (a mask has a cosine). `None` where the two paths number the
/// mesh differently (the reference then judges the `f32` mesh's own
/// vertices).
#[must_use]
pub fn loop_mesh(l: &LoopSubdiv, data: &Arc<MeshData>) -> Option<Arc<ExactMesh>> {
    cached(data, || {
        // at the level the f32 path refined it to
        let q = ulpray_reference::LoopQuery {
            levels: l.lod.effective(l.levels),
            ..loop_query(l)
        };
        let m = ulpray_reference::Affine::from_cols(&q.object_to_world).ok()?;
        let (world, faces) = match l.scheme {
            Scheme::Loop if l.beta == LoopBeta::Warren => {
                let lm = ulpray_reference::loop_limit(&q).ok()?;
                (ExactVertices::Rational(lm.world), lm.faces)
            }
            Scheme::Loop => {
                let (p, faces) = ulpray_reference::loop_limit_original(&q).ok()?;
                let w = p.iter().map(|v| world_iv(&m, v)).collect();
                (ExactVertices::Interval(w), faces)
            }
            Scheme::Butterfly { tension } => {
                match ulpray_reference::butterfly_levels(&q, tension) {
                    Ok(mut levels) => {
                        let (p, faces) = levels.pop()?;
                        let w = p.iter().map(|v| m.to_world_point(v)).collect();
                        (ExactVertices::Rational(w), faces)
                    }
                    Err(_) => {
                        let (p, faces) = ulpray_reference::butterfly_levels_iv(&q, tension)
                            .ok()?
                            .pop()?;
                        let w = p.iter().map(|v| world_iv(&m, v)).collect();
                        (ExactVertices::Interval(w), faces)
                    }
                }
            }
        };
        on_f32_vertices(data, &world, |f| faces.get(f as usize).copied())
    })
}

/// The exactly refined mesh of a Catmull–Clark surface, in rationals (its
/// masks are rational); `None` where the two paths number the mesh
/// differently.
#[must_use]
pub fn catmull_clark_mesh(c: &CatmullClark, data: &Arc<MeshData>) -> Option<Arc<ExactMesh>> {
    cached(data, || {
        let q = catmull_clark_query(c, c.lod.effective(c.levels).max(1));
        let (world, faces) = ulpray_reference::catmull_clark_limit(&q).ok()?;
        let world = ExactVertices::Rational(world);
        // each quad split along its first diagonal: file triangles 2f, 2f + 1
        on_f32_vertices(data, &world, |t| {
            let f = faces.get(t as usize / 2)?;
            if f.len() != 4 {
                return None;
            }
            Some(if t % 2 == 0 {
                [f[0], f[1], f[2]]
            } else {
                [f[0], f[2], f[3]]
            })
        })
    })
}

/// A subdivision surface's exactly refined mesh, computed once per refined
/// mesh `data` by `make` and kept while the mesh lives (its absence too:
/// a mesh numbered unlike the exact one is not asked again).
fn cached(
    data: &Arc<MeshData>,
    make: impl FnOnce() -> Option<ExactVertices>,
) -> Option<Arc<ExactMesh>> {
    use std::sync::{Mutex, Weak};
    type Cache = Mutex<Vec<(Weak<MeshData>, Option<Arc<ExactMesh>>)>>;
    static CACHE: Cache = Mutex::new(Vec::new());
    if let Ok(mut c) = CACHE.lock() {
        c.retain(|(w, _)| w.strong_count() > 0);
        let hit = c
            .iter()
            .find(|(w, _)| w.upgrade().is_some_and(|d| Arc::ptr_eq(&d, data)));
        if let Some((_, e)) = hit {
            return e.clone();
        }
    }
    let e = make().map(|world| {
        Arc::new(ExactMesh {
            data: data.clone(),
            world,
        })
    });
    if let Ok(mut c) = CACHE.lock() {
        c.push((Arc::downgrade(data), e.clone()));
    }
    e
}

/// The exact vertices in the numbering of the `f32` mesh `data`: the two
/// paths number the faces alike (`corners(file)` gives the exact corners of
/// the mesh's triangle `file`) but not every vertex, so each `f32` vertex is
/// the exact vertex at the same corner of the same face, which must be one
/// vertex for all its faces; `None` if not, or if a vertex is in no face.
fn on_f32_vertices(
    data: &MeshData,
    world: &ExactVertices,
    corners: impl Fn(u32) -> Option<[u32; 3]>,
) -> Option<ExactVertices> {
    let mut map: Vec<Option<u32>> = vec![None; data.p.len()];
    for (t, &f) in data.tris.iter().zip(&data.file_index) {
        let g = corners(f)?;
        for j in 0..3 {
            let slot = map.get_mut(t[j] as usize)?;
            match slot {
                None => *slot = Some(g[j]),
                Some(v) if *v == g[j] => {}
                Some(_) => return None,
            }
        }
    }
    fn pick<T: Clone>(map: &[Option<u32>], w: &[T]) -> Option<Vec<T>> {
        map.iter()
            .map(|v| v.and_then(|v| w.get(v as usize).cloned()))
            .collect()
    }
    Some(match world {
        ExactVertices::Rational(w) => ExactVertices::Rational(pick(&map, w)?),
        ExactVertices::Interval(w) => ExactVertices::Interval(pick(&map, w)?),
    })
}

/// The reference's question for a Catmull–Clark surface at `levels`: its
/// control mesh's `f32` numbers, its creases, its `f32` matrix.
#[must_use]
pub fn catmull_clark_query(
    c: &crate::shapes::CatmullClark,
    levels: u32,
) -> ulpray_reference::CatmullClarkQuery {
    ulpray_reference::CatmullClarkQuery {
        faces: c.control.faces.clone(),
        p: c.control.p.iter().map(|v| v.to_array()).collect(),
        creases: c.control.creases.iter().map(|(&e, &s)| (e, s)).collect(),
        levels,
        object_to_world: c.common().object_to_world.matrix().to_cols_array(),
    }
}

/// The reference's question for a Loop or butterfly surface: its control
/// mesh's `f32` numbers, its levels and boundary rule, its `f32` matrix.
#[must_use]
pub fn loop_query(l: &crate::shapes::LoopSubdiv) -> ulpray_reference::LoopQuery {
    ulpray_reference::LoopQuery {
        faces: l.faces.clone(),
        p: l.p.iter().map(|v| v.to_array()).collect(),
        levels: l.levels,
        pbrt_boundary: l.boundary == crate::shapes::refined::subdiv::BoundaryLimit::Pbrt,
        object_to_world: l.common().object_to_world.matrix().to_cols_array(),
    }
}
