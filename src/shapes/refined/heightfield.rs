//! `Shape "heightfield"`: a grid of heights over the unit square, traced
//! as its triangles, either through the mesh BVH or by walking the cells a
//! ray crosses ([`HeightfieldIntersector`]).

use std::sync::{Arc, OnceLock};

use glam::{DVec3, Vec2, Vec3};

use crate::geometry::{Bounds3, Ray, Transform};
use crate::interaction::{DifferentialGeometry, Hit};
use crate::method::Method;
use crate::params::{ParamSet, SceneError};
use crate::shapes::mesh::mesh_data::{MeshData, MeshInput};
use crate::shapes::mesh::triangle::{unit_scaled_search, Nearest, RayTest};
use crate::shapes::{RefinedRef, Refines, Shape, ShapeCommon, ShapeError, ShapeKind, ShapeSite};

/// How the scene traces a height field.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HeightfieldIntersector {
    /// As its refined triangle mesh, in a BVH (pbrt-v3's way; the default).
    Mesh,
    /// Directly: a walk over the cells under the ray (see [`Heightfield`]).
    Cells,
}

/// pbrt-v3's height field: `nu × nv` heights `Pz` over the unit square, the
/// vertex of column `x` and row `y` at `(x/(nu−1), y/(nv−1), Pz[x + y·nu])`
/// in object space with `(u, v)` its first two coordinates, each cell split
/// into two triangles along its `(x, y)–(x+1, y+1)` diagonal: triangle `2c`
/// is `(x,y), (x+1,y), (x+1,y+1)` and `2c+1` is `(x,y), (x+1,y+1), (x,y+1)`
/// for cell `c = x + y·(nu−1)`.
///
/// It refines into that mesh (once, on first use). With
/// `"string intersector" "cells"` (an extension) the scene intersects it
/// directly instead: the ray, taken to object space, is walked row by row
/// over the cells its `xy` projection crosses, rows and cells whose height
/// range it cannot meet are skipped, and each visited cell's two triangles
/// get the same world-space test the mesh path gives them, so both paths
/// find the same triangle at the same `t`. The walk widens every cell by a
/// margin that covers the rounding of the object-space ray (see `margin`), so
/// it never skips a cell the mesh path would hit.
#[derive(Debug)]
pub struct Heightfield {
    common: ShapeCommon,
    nu: usize,
    nv: usize,
    z: Vec<f32>,
    zmin: f32,
    zmax: f32,
    // per row of cells: the lowest and highest of its vertices' heights
    row_z: Vec<(f32, f32)>,
    // the largest world coordinate of the grid's box
    world_mag: f64,
    intersector: HeightfieldIntersector,
    mesh: OnceLock<Result<Refined, ShapeError>>,
}

/// The refined mesh and, per triangle of the file, its index among the kept
/// triangles (`u32::MAX` for one skipped as degenerate).
#[derive(Debug)]
struct Refined {
    data: Arc<MeshData>,
    kept: Vec<u32>,
}

impl Heightfield {
    /// A height field of `nu × nv` heights (row by row, `x` fastest). Errors:
    /// `nu` or `nv` below 2 (pbrt-v3 divides by `nu − 1`), a count of heights
    /// other than `nu·nv`, a height that is not finite.
    pub fn new(
        nu: usize,
        nv: usize,
        z: Vec<f32>,
        common: ShapeCommon,
        intersector: HeightfieldIntersector,
    ) -> Result<Heightfield, ShapeError> {
        let bad = |reason: String| ShapeError::Invalid {
            shape: "heightfield",
            reason,
        };
        if nu < 2 || nv < 2 {
            return Err(bad(format!(
                "nu = {nu} and nv = {nv}: each must be at least 2"
            )));
        }
        if nu.checked_mul(nv) != Some(z.len()) {
            return Err(bad(format!(
                "\"Pz\" has {} values, not nu·nv = {nu}·{nv}",
                z.len()
            )));
        }
        if let Some(k) = z.iter().position(|h| !h.is_finite()) {
            return Err(bad(format!("Pz[{k}] is {}", z[k])));
        }
        let zmin = z.iter().copied().fold(f32::INFINITY, f32::min);
        let zmax = z.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        let row_z = (0..nv - 1)
            .map(|y| {
                z[y * nu..(y + 2) * nu]
                    .iter()
                    .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &h| {
                        (lo.min(h), hi.max(h))
                    })
            })
            .collect();
        let world_mag = f64::from(
            common
                .object_to_world
                .bounds(&Bounds3::new(
                    Vec3::new(0.0, 0.0, zmin),
                    Vec3::new(1.0, 1.0, zmax),
                ))
                .magnitude(),
        );
        Ok(Heightfield {
            world_mag,
            common,
            nu,
            nv,
            z,
            zmin,
            zmax,
            row_z,
            intersector,
            mesh: OnceLock::new(),
        })
    }

    /// `Shape "heightfield"` from pbrt-v3's parameters `nu`, `nv`, `Pz`, and
    /// the extension `"string intersector"` (`"mesh"`, the default, or `"cells"`).
    pub fn from_params(set: &ParamSet, site: &mut ShapeSite) -> Result<Arc<dyn Shape>, SceneError> {
        let nu = set.int("nu", -1)?;
        let nv = set.int("nv", -1)?;
        let z = set
            .floats("Pz")?
            .ok_or_else(|| site.err("Shape \"heightfield\" needs \"float Pz\""))?;
        let intersector = match set.string("intersector")?.as_deref() {
            None | Some("mesh") => HeightfieldIntersector::Mesh,
            Some("cells") => HeightfieldIntersector::Cells,
            Some(other) => {
                let at = set.loc_of("intersector").unwrap_or(site.loc);
                return Err(SceneError::at(
                    at,
                    format!(
                        "Shape \"heightfield\": \"intersector\" is \"{other}\", not \"mesh\" or \"cells\""
                    ),
                ));
            }
        };
        let count = |n: i64, name: &str| {
            usize::try_from(n).map_err(|_| {
                let at = set.loc_of(name).unwrap_or(site.loc);
                let given = if n == -1 {
                    "missing".to_string()
                } else {
                    n.to_string()
                };
                SceneError::at(
                    at,
                    format!("Shape \"heightfield\": \"{name}\" is {given}; it must be at least 2"),
                )
            })
        };
        let (nu, nv) = (count(nu, "nu")?, count(nv, "nv")?);
        let h = Heightfield::new(nu, nv, z, site.common, intersector).map_err(|e| site.error(e))?;
        Ok(Arc::new(h))
    }

    /// The grid's size: heights per row and rows.
    #[must_use]
    pub fn size(&self) -> (usize, usize) {
        (self.nu, self.nv)
    }

    /// The heights, row by row.
    #[must_use]
    pub fn heights(&self) -> &[f32] {
        &self.z
    }

    /// How the scene traces it.
    #[must_use]
    pub fn intersector(&self) -> HeightfieldIntersector {
        self.intersector
    }

    /// The index in the file's numbering of a triangle of cell `(x, y)`: the
    /// lower one `(x,y), (x+1,y), (x+1,y+1)` or the upper one.
    #[must_use]
    pub fn triangle(&self, x: usize, y: usize, upper: bool) -> u32 {
        (2 * (x + y * (self.nu - 1)) + usize::from(upper)) as u32
    }

    /// The object-space vertex of column `x`, row `y`, as pbrt-v3 computes it
    /// (`f32` divisions).
    #[must_use]
    pub fn vertex(&self, x: usize, y: usize) -> Vec3 {
        Vec3::new(
            x as f32 / (self.nu - 1) as f32,
            y as f32 / (self.nv - 1) as f32,
            self.z[x + y * self.nu],
        )
    }

    /// The object-space mesh: pbrt-v3's vertices, uvs and triangles.
    #[must_use]
    pub fn mesh_input(&self) -> MeshInput {
        let (nu, nv) = (self.nu, self.nv);
        let mut p = Vec::with_capacity(nu * nv);
        let mut uv = Vec::with_capacity(nu * nv);
        for y in 0..nv {
            for x in 0..nu {
                let v = self.vertex(x, y);
                p.push(v);
                uv.push(Vec2::new(v.x, v.y));
            }
        }
        let mut indices = Vec::with_capacity(6 * (nu - 1) * (nv - 1));
        let at = |x: usize, y: usize| (x + y * nu) as i64;
        for y in 0..nv - 1 {
            for x in 0..nu - 1 {
                indices.extend([at(x, y), at(x + 1, y), at(x + 1, y + 1)]);
                indices.extend([at(x, y), at(x + 1, y + 1), at(x, y + 1)]);
            }
        }
        MeshInput {
            indices,
            p,
            uv: Some(uv),
            ..MeshInput::default()
        }
    }

    fn refined(&self) -> Result<&Refined, &ShapeError> {
        self.mesh
            .get_or_init(|| {
                let c = &self.common;
                let data = MeshData::refined("heightfield", self.mesh_input(), c)?;
                let mut kept = vec![u32::MAX; 2 * (self.nu - 1) * (self.nv - 1)];
                for (k, &f) in data.file_index.iter().enumerate() {
                    kept[f as usize] = k as u32;
                }
                Ok(Refined {
                    data: Arc::new(data),
                    kept,
                })
            })
            .as_ref()
    }

    /// The margin, in object units, by which the walk widens every cell and
    /// the height range, for the world ray `o + t d` (object space
    /// `o' + t d'`): `64·ε·(‖M⁻¹‖·2(|o| + |V|) + 2|o'| + |B| + 1)`, with `M⁻¹`
    /// the linear part of world-to-object, `|V|` the largest world coordinate
    /// of the grid's box and `|B|` of its object box (∞-norms). A hit that
    /// matters lies in the box, so there `t|d| ≤ |o| + |V|` and
    /// `t|d'| ≤ |o'| + |B|`: the margin holds at every such `t` without
    /// knowing it. The first term covers the rounding of the world-space
    /// vertices and of the world point at a hit's `t`, taken back to object
    /// space by `M⁻¹`; the others the rounding of the object-space ray and of
    /// the `f32` vertices. Each is a few `ε` of those magnitudes (`γ₃` per
    /// transformed component), well inside the factor 64.
    fn margin(&self, ray: &Ray, o: DVec3) -> f64 {
        let m = self.common.world_to_object().matrix().as_dmat4();
        let inv_norm = (0..3)
            .map(|r| (0..3).map(|c| m.col(c)[r].abs()).sum::<f64>())
            .fold(0.0, f64::max);
        let world = 2.0 * (ray.o.as_dvec3().abs().max_element() + self.world_mag);
        let b = f64::from(self.zmin.abs().max(self.zmax.abs())).max(1.0);
        let object = 2.0 * o.abs().max_element() + b + 1.0;
        64.0 * f64::from(f32::EPSILON) * (inv_norm * world + object)
    }

    /// Walks the cells the ray may meet, nearest row first; `visit(cell_x,
    /// cell_y)` tests one and returns the `t` beyond which nothing more is
    /// wanted (the best hit so far, or `None` to stop).
    fn walk(&self, ray: &Ray, mut visit: impl FnMut(usize, usize) -> Option<f64>) {
        let r = self.common.world_to_object().ray(ray);
        let (o, d) = (r.o.as_dvec3(), r.d.as_dvec3());
        if !o.is_finite() || !d.is_finite() || d == DVec3::ZERO {
            return;
        }
        let tmax = f64::from(ray.tmax);
        let t1 = if tmax.is_finite() {
            tmax * (1.0 + 1e-9)
        } else {
            f64::MAX
        };
        let lo0 = DVec3::new(0.0, 0.0, f64::from(self.zmin));
        let hi0 = DVec3::new(1.0, 1.0, f64::from(self.zmax));
        let m = self.margin(ray, o);
        let Some((t0, t1)) = slab(o, d, lo0 - m, hi0 + m, 0.0, t1) else {
            return;
        };
        let (hx, hy) = ((self.nu - 1) as f64, (self.nv - 1) as f64);
        let cell = |w: f64, n: f64| (w * n).floor().clamp(0.0, n - 1.0) as usize;
        let (ya, yb) = (o.y + t0 * d.y, o.y + t1 * d.y);
        let (jlo, jhi) = (cell(ya.min(yb) - m, hy), cell(ya.max(yb) + m, hy));
        let rows: Box<dyn Iterator<Item = usize>> = if d.y >= 0.0 {
            Box::new(jlo..=jhi)
        } else {
            Box::new((jlo..=jhi).rev())
        };
        let mut best = t1;
        for j in rows {
            // the part of [t0, t1] where the ray is over row j (widened)
            let (ylo, yhi) = (j as f64 / hy - m, (j + 1) as f64 / hy + m);
            let (ra, rb) = if d.y == 0.0 {
                if o.y < ylo || o.y > yhi {
                    continue;
                }
                (t0, t1)
            } else {
                let (a, b) = ((ylo - o.y) / d.y, (yhi - o.y) / d.y);
                (a.min(b).max(t0), a.max(b).min(t1))
            };
            let rb = rb.min(best * (1.0 + 1e-9));
            if ra > rb {
                if d.y != 0.0 && ra > best {
                    return;
                }
                continue;
            }
            let (za, zb) = (o.z + ra * d.z, o.z + rb * d.z);
            let (rz0, rz1) = self.row_z[j];
            if za.max(zb) < f64::from(rz0) - m || za.min(zb) > f64::from(rz1) + m {
                continue;
            }
            let (xa, xb) = (o.x + ra * d.x, o.x + rb * d.x);
            let (ilo, ihi) = (cell(xa.min(xb) - m, hx), cell(xa.max(xb) + m, hx));
            let mut step = |i: usize| -> bool {
                // the ray's heights over this cell (its widened x range)
                let (ca, cb) = if d.x == 0.0 {
                    (ra, rb)
                } else {
                    let (xlo, xhi) = (i as f64 / hx - m, (i + 1) as f64 / hx + m);
                    let (a, b) = ((xlo - o.x) / d.x, (xhi - o.x) / d.x);
                    (a.min(b).max(ra), a.max(b).min(rb))
                };
                let (zc, zd) = (o.z + ca * d.z, o.z + cb * d.z);
                if ca > cb || !self.cell_may_meet(i, j, zc.min(zd) - m, zc.max(zd) + m) {
                    return true;
                }
                match visit(i, j) {
                    Some(t) => {
                        best = best.min(t);
                        true
                    }
                    None => false,
                }
            };
            let go_on = if d.x >= 0.0 {
                (ilo..=ihi).all(&mut step)
            } else {
                (ilo..=ihi).rev().all(&mut step)
            };
            if !go_on {
                return;
            }
        }
    }

    /// Whether the heights of cell `(i, j)` reach into `[lo, hi]`.
    fn cell_may_meet(&self, i: usize, j: usize, lo: f64, hi: f64) -> bool {
        let n = self.nu;
        let h = [
            self.z[i + j * n],
            self.z[i + 1 + j * n],
            self.z[i + (j + 1) * n],
            self.z[i + 1 + (j + 1) * n],
        ];
        let (a, b) = h
            .iter()
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &x| {
                (a.min(x), b.max(x))
            });
        f64::from(b) >= lo && f64::from(a) <= hi
    }

    /// The kept triangles of cell `(i, j)`.
    fn cell_triangles(&self, refined: &Refined, i: usize, j: usize) -> [u32; 2] {
        let c = i + j * (self.nu - 1);
        [refined.kept[2 * c], refined.kept[2 * c + 1]]
    }
}

/// The part of `[t0, t1]` where `o + t d` is inside the box `[lo, hi]`, in
/// `f64`; `None` when empty.
fn slab(o: DVec3, d: DVec3, lo: DVec3, hi: DVec3, t0: f64, t1: f64) -> Option<(f64, f64)> {
    let (mut a, mut b) = (t0, t1);
    for k in 0..3 {
        if d[k] == 0.0 {
            if o[k] < lo[k] || o[k] > hi[k] {
                return None;
            }
            continue;
        }
        let (p, q) = ((lo[k] - o[k]) / d[k], (hi[k] - o[k]) / d[k]);
        a = a.max(p.min(q));
        b = b.min(p.max(q));
        if a > b {
            return None;
        }
    }
    Some((a, b))
}

impl Refines for Heightfield {
    /// The grid's two triangles a cell.
    fn refine(&self) -> Result<Arc<MeshData>, ShapeError> {
        self.refined().map(|r| r.data.clone()).map_err(Clone::clone)
    }

    fn refined_yet(&self) -> Option<Result<Arc<MeshData>, ShapeError>> {
        self.mesh
            .get()
            .map(|r| r.as_ref().map(|r| r.data.clone()).map_err(Clone::clone))
    }
}

/// A height field is intersected by its own walk over the cells, both as
/// a shape alone and, with the `"cells"` intersector, in a scene
/// ([`ShapeKind::traced_as`](crate::shapes::ShapeKind::traced_as)).
impl Shape for Heightfield {
    fn common(&self) -> &ShapeCommon {
        &self.common
    }

    fn kind(&self) -> ShapeKind<'_> {
        ShapeKind::Refined(RefinedRef::Heightfield(self))
    }

    fn object_bound(&self) -> Bounds3 {
        Bounds3::new(
            Vec3::new(0.0, 0.0, self.zmin),
            Vec3::new(1.0, 1.0, self.zmax),
        )
    }
    /// The walk over the cells (whichever intersector the scene uses): the
    /// nearest of the visited triangles, with the mesh's tie-break.
    fn intersect(&self, ray: &Ray, method: Method) -> Option<Hit> {
        let refined = self.refined().ok()?;
        let data = &refined.data;
        unit_scaled_search(ray, method, |ray| {
            let mut best = Nearest::new(ray, method);
            let tester = RayTest::new(ray, method);
            self.walk(ray, |i, j| {
                for k in self.cell_triangles(refined, i, j) {
                    if k == u32::MAX {
                        continue;
                    }
                    let v @ [a, b, c] = data.vertices(k as usize);
                    if let Some(h) = tester.test(ray, a, b, c) {
                        best.offer(data, k, v, h);
                    }
                }
                Some(best.cull_t().map_or(f64::MAX, f64::from))
            });
            best.hit(data)
        })
    }

    fn intersect_p(&self, ray: &Ray, method: Method) -> bool {
        let Ok(refined) = self.refined() else {
            return false;
        };
        let data = &refined.data;
        let (ray, _) = ray.unit_scaled_if(method.scales_the_ray());
        let ray = &ray;
        let tester = RayTest::new(ray, method);
        let mut hit = false;
        self.walk(ray, |i, j| {
            hit = self.cell_triangles(refined, i, j).iter().any(|&k| {
                k != u32::MAX && {
                    let [a, b, c] = data.vertices(k as usize);
                    tester.test(ray, a, b, c).is_some()
                }
            });
            (!hit).then_some(f64::MAX)
        });
        hit
    }

    /// The refined mesh's world-space area (refining it, if no ray has yet).
    fn area(&self) -> f32 {
        self.refined().map_or(0.0, |r| r.data.area())
    }

    fn shading_geometry(
        &self,
        object_to_world: &Transform,
        dg: &DifferentialGeometry,
    ) -> DifferentialGeometry {
        self.mesh_shading(object_to_world, dg)
    }
}
