//! A scene of this project given to Embree: meshes as triangle geometries,
//! full spheres and full disks under similarity transforms as sphere and
//! oriented disc points, and under other affine transforms as instances of
//! the object-space point (an ellipsoid, an ellipse); every other shape
//! (partial quadrics, cones, cylinders, ...) is listed as not representable.
//! Catmull–Clark surfaces go as the refined triangles, or, with
//! [`SceneConfig::subdivision_surfaces`], as Embree's own subdivision
//! surfaces of their control meshes.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

use glam::{Mat3, Vec3};

use super::{check_coords, check_ray, Device, EmbreeError, SceneBuilder, SceneConfig};
use crate::geometry::{Ray, Transform};
use crate::interaction::{DifferentialGeometry, Hit};
use crate::render::Tracer;
use crate::scene::Scene;
use crate::shape::{Shape, ShapeId, ShapeKind};
use crate::shapes::{Heightfield, MeshData, QuadricRef, RefinedRef, Refines, Triangle};

/// One Embree geometry: the scene's primitive it belongs to, the number its
/// primitives start at inside that primitive (an instance's child), and the
/// shape or mesh that answers for it.
#[derive(Debug)]
enum Geom {
    Mesh {
        prim: usize,
        offset: u32,
        data: Arc<MeshData>,
    },
    Grid {
        prim: usize,
        offset: u32,
        data: Arc<MeshData>,
        shape: Arc<dyn Shape>,
    },
    /// A Catmull–Clark surface as Embree's own subdivision surface.
    Surface {
        prim: usize,
        offset: u32,
        id: ShapeId,
    },
    /// A point cloud as Embree's oriented disc points.
    Surfels {
        prim: usize,
        offset: u32,
        shape: Arc<dyn Shape>,
    },
    /// A full sphere or disk (as a point, or an instance of one).
    Point {
        prim: usize,
        offset: u32,
        shape: Arc<dyn Shape>,
    },
}

/// The Embree version of a scene.
#[derive(Debug)]
pub struct EmbreeScene<'a> {
    scene: &'a Scene,
    embree: super::Scene,
    geoms: Vec<Geom>,
    // the instanced object-space scenes, kept alive with the top scene
    _children: Vec<super::Scene>,
    // each instance's shape and world-to-object transform: Embree moves a
    // ray into the instance's space, where it must be in range too
    instanced: Vec<(ShapeId, Transform)>,
    // rays refused through the `Tracer` interface, which has no error path
    refused: AtomicUsize,
    /// Shapes Embree cannot represent: id, name, why. They are not traced.
    pub unsupported: Vec<(ShapeId, &'static str, String)>,
}

/// The round shapes Embree has: a full sphere or a full disk, in object space.
#[derive(Clone, Copy, Debug)]
enum Point {
    Sphere { radius: f32 },
    Disk { height: f32, radius: f32 },
}

impl Point {
    /// Adds the point placed by `t`, a similarity of scale `k`.
    fn add(self, b: &mut SceneBuilder, t: &Transform, k: f32) -> Result<u32, EmbreeError> {
        match self {
            Point::Sphere { radius } => {
                let c = t.point(Vec3::ZERO);
                b.spheres(&[[c.x, c.y, c.z, radius * k]])
            }
            Point::Disk { height, radius } => {
                let c = t.point(Vec3::new(0.0, 0.0, height));
                let n = t.normal(Vec3::Z).normalize();
                b.discs(&[[c.x, c.y, c.z, radius * k]], &[n])
            }
        }
    }
}

/// The Embree mask of a mesh: hidden from camera rays by `"float alpha" 0`,
/// from shadow rays by `"float shadowalpha" 0`, as in this project's own path.
fn alpha_mask(data: &MeshData) -> u32 {
    let mut m = u32::MAX;
    if data.alpha_zero {
        m &= !super::CAMERA_RAYS;
    }
    if data.shadow_alpha_zero {
        m &= !super::SHADOW_RAYS;
    }
    m
}

/// Whether a height field is one Embree grid.
fn fits_grid(h: &Heightfield) -> bool {
    let (nu, nv) = h.size();
    nu <= SceneBuilder::GRID_MAX && nv <= SceneBuilder::GRID_MAX
}

/// The grid's vertices mirrored in `x` (row by row, each row reversed).
///
/// Embree splits each cell along its `(x+1, y)–(x, y+1)` diagonal and pbrt
/// along `(x, y)–(x+1, y+1)`: mirrored, Embree's cell `i` of a row is our
/// cell `nu − 2 − i`, and its diagonal from `(i+1, y)` to `(i, y+1)` is our
/// `(x, y)–(x+1, y+1)`, so both split every cell into the same two triangles.
fn mirrored(p: &[Vec3], nu: usize, nv: usize) -> Vec<Vec3> {
    (0..nv)
        .flat_map(|y| (0..nu).rev().map(move |x| p[x + y * nu]))
        .collect()
}

/// Our kept triangle for Embree's grid coordinates `(u, v)` (each in [0, 1]
/// over the whole mirrored grid): the cell from their integer parts, the
/// triangle from which side of the diagonal the fractions are on.
fn grid_triangle(h: &Heightfield, data: &MeshData, u: f32, v: f32) -> Option<u32> {
    let (nu, nv) = h.size();
    let ex = u.clamp(0.0, 1.0) * (nu - 1) as f32;
    let ey = v.clamp(0.0, 1.0) * (nv - 1) as f32;
    let (ie, j) = ((ex as usize).min(nu - 2), (ey as usize).min(nv - 2));
    let (fu, fv) = (ex - ie as f32, ey - j as f32);
    // in our cell, x runs the other way: the lower triangle is where 1 − fu ≥ fv
    let file = h.triangle(nu - 2 - ie, j, 1.0 - fu < fv);
    data.file_index.binary_search(&file).ok().map(|k| k as u32)
}

/// `M = s·R` (a rotation, maybe a mirror, times a uniform scale): the scale.
fn similarity_scale(t: &Transform) -> Option<f32> {
    let m = Mat3::from_mat4(*t.matrix());
    let (a, b, c) = (m.x_axis, m.y_axis, m.z_axis);
    let (la, lb, lc) = (a.length(), b.length(), c.length());
    let tol = 1e-5 * la;
    let orthogonal =
        a.dot(b).abs() <= tol * la && b.dot(c).abs() <= tol * la && a.dot(c).abs() <= tol * la;
    ((la - lb).abs() <= tol && (la - lc).abs() <= tol && orthogonal && la > 0.0).then_some(la)
}

/// The note that names a shape Embree cannot represent (one of
/// [`EmbreeScene::unsupported`]), as the command line prints it.
#[must_use]
pub fn unsupported_note(id: ShapeId, name: &str, why: &str) -> String {
    format!("embree: cannot represent shape {id} ({name}): {why}; it is not traced")
}

impl<'a> EmbreeScene<'a> {
    /// One note per shape Embree cannot represent ([`unsupported_note`]).
    pub fn unsupported_notes(&self) -> impl Iterator<Item = String> + '_ {
        self.unsupported
            .iter()
            .map(|(id, name, why)| unsupported_note(*id, name, why))
    }

    /// Builds the Embree scene (one geometry per mesh, per sphere, per disk).
    pub fn new(
        scene: &'a Scene,
        device: &Device,
        config: SceneConfig,
    ) -> Result<Self, EmbreeError> {
        let mut b = SceneBuilder::new(device, config)?;
        let mut geoms = Vec::new();
        let mut children = Vec::new();
        let mut unsupported = Vec::new();
        let mut instanced = Vec::new();
        // the 3×4 affine part, column by column
        let affine = |t: &Transform| -> [f32; 12] {
            let c = t.matrix().to_cols_array();
            [
                c[0], c[1], c[2], c[4], c[5], c[6], c[8], c[9], c[10], c[12], c[13], c[14],
            ]
        };
        let affine_ok = |t: &Transform| {
            let c = t.matrix().to_cols_array();
            c[3] == 0.0 && c[7] == 0.0 && c[11] == 0.0 && c[15] == 1.0
        };
        // depth first, in scene order: an instance's children right after it
        let mut work: Vec<(Arc<dyn Shape>, usize, u32)> = scene
            .primitives
            .iter()
            .enumerate()
            .rev()
            .map(|(i, p)| (p.shape.clone(), i, 0))
            .collect();
        while let Some((shape, prim, offset)) = work.pop() {
            let s: &dyn Shape = shape.as_ref();
            let b_world = s.world_bound();
            let corners = [b_world.min, b_world.max];
            if let Err(e) = check_coords("its world box", super::vec_coords(&corners)) {
                unsupported.push((s.id(), s.name(), e.0));
                continue;
            }
            let full = |phimax: f32| phimax >= std::f32::consts::TAU;
            let point = match s.kind() {
                ShapeKind::Instance(i) => {
                    match i.children() {
                        Ok(c) => {
                            for (child, first) in c.shapes.iter().zip(&c.first_prim).rev() {
                                work.push((child.clone(), prim, offset + first));
                            }
                        }
                        Err(e) => unsupported.push((s.id(), s.name(), e.to_string())),
                    }
                    continue;
                }
                ShapeKind::Csg(_) => {
                    unsupported.push((
                        s.id(),
                        s.name(),
                        "Embree has no constructive solid geometry".into(),
                    ));
                    continue;
                }
                ShapeKind::Surfels(sf) => {
                    let d = sf.data();
                    let discs: Vec<[f32; 4]> = (0..d.len())
                        .map(|i| {
                            let c = d.p[i];
                            [c.x, c.y, c.z, d.radius(i)]
                        })
                        .collect();
                    match b.discs(&discs, &d.n) {
                        Ok(_) => geoms.push(Geom::Surfels {
                            prim,
                            offset,
                            shape: shape.clone(),
                        }),
                        Err(e) => unsupported.push((s.id(), s.name(), e.0)),
                    }
                    continue;
                }
                ShapeKind::Refined(RefinedRef::Heightfield(h))
                    if !config.heightfields_as_triangles && fits_grid(h) =>
                {
                    match h.refine() {
                        Ok(data) => {
                            let (nu, nv) = h.size();
                            b.mask_next(alpha_mask(&data));
                            match b.grid(&mirrored(&data.p, nu, nv), nu, nv) {
                                Ok(_) => geoms.push(Geom::Grid {
                                    prim,
                                    offset,
                                    data,
                                    shape: shape.clone(),
                                }),
                                Err(e) => unsupported.push((s.id(), s.name(), e.0)),
                            }
                        }
                        Err(e) => unsupported.push((s.id(), s.name(), e.to_string())),
                    }
                    continue;
                }
                ShapeKind::Refined(RefinedRef::CatmullClark(cc))
                    if config.subdivision_surfaces.is_some() =>
                {
                    let c = &cc.control;
                    let o2w = s.common().object_to_world;
                    let world: Vec<Vec3> = c.p.iter().map(|&p| o2w.point(p)).collect();
                    let counts: Vec<u32> = c.faces.iter().map(|f| f.len() as u32).collect();
                    let indices: Vec<u32> = c.faces.iter().flatten().copied().collect();
                    let mut creases: Vec<([u32; 2], f32)> =
                        c.creases.iter().map(|(&(a, b), &w)| ([a, b], w)).collect();
                    creases.sort_by_key(|c| c.0);
                    let rate = f32::from(config.subdivision_surfaces.unwrap_or(16));
                    match b.subdivision(&world, &counts, &indices, &creases, rate) {
                        Ok(_) => geoms.push(Geom::Surface {
                            prim,
                            offset,
                            id: s.id(),
                        }),
                        Err(e) => unsupported.push((s.id(), s.name(), e.0)),
                    }
                    continue;
                }
                // every other shape that refines: its triangles
                ShapeKind::Refined(r) => {
                    match r.refines().refine() {
                        // no triangle left (every one degenerate): nothing
                        // to hit, and Embree gives no buffer of 0 items
                        Ok(data) if data.tris.is_empty() => {}
                        Ok(data) => {
                            b.mask_next(alpha_mask(&data));
                            match b.triangles(&data.p, &data.tris) {
                                Ok(id) => {
                                    debug_assert_eq!(id as usize, geoms.len());
                                    geoms.push(Geom::Mesh { prim, offset, data });
                                }
                                Err(e) => unsupported.push((s.id(), s.name(), e.0)),
                            }
                        }
                        Err(e) => unsupported.push((s.id(), s.name(), e.to_string())),
                    }
                    continue;
                }
                ShapeKind::Quadric(QuadricRef::Sphere(q)) => {
                    let sp = q.surface();
                    if sp.zmin <= -sp.radius && sp.zmax >= sp.radius && full(sp.phimax) {
                        Ok(Point::Sphere { radius: sp.radius })
                    } else {
                        Err("a partial sphere")
                    }
                }
                ShapeKind::Quadric(QuadricRef::Disk(q)) => {
                    let d = q.surface();
                    (d.inner_radius == 0.0 && full(d.phimax))
                        .then_some(Point::Disk {
                            height: d.height,
                            radius: d.radius,
                        })
                        .ok_or("a partial disk or an annulus")
                }
                ShapeKind::Quadric(
                    QuadricRef::Cylinder(_)
                    | QuadricRef::Cone(_)
                    | QuadricRef::Paraboloid(_)
                    | QuadricRef::Hyperboloid(_),
                ) => {
                    unsupported.push((s.id(), s.name(), "Embree has no such geometry".into()));
                    continue;
                }
            };
            let geom = Geom::Point {
                prim,
                offset,
                shape: shape.clone(),
            };
            let t = s.common().object_to_world;
            let why = match point {
                Err(why) => why,
                Ok(pt) => {
                    if let Some(k) = similarity_scale(&t) {
                        // placed directly: the centre moved, the radius scaled
                        pt.add(&mut b, &t, k)?;
                    } else if affine_ok(&t) {
                        // an instance of the object-space point: an ellipsoid or an ellipse
                        let mut cb = SceneBuilder::new(device, config)?;
                        pt.add(&mut cb, &Transform::IDENTITY, 1.0)?;
                        let child = cb.commit()?;
                        b.instance(&child, affine(&t))?;
                        children.push(child);
                        instanced.push((s.id(), s.common().world_to_object()));
                    } else {
                        unsupported.push((s.id(), s.name(), "a projective transform".to_string()));
                        continue;
                    }
                    geoms.push(geom);
                    continue;
                }
            };
            unsupported.push((s.id(), s.name(), why.to_string()));
        }
        Ok(EmbreeScene {
            scene,
            embree: b.commit()?,
            geoms,
            _children: children,
            instanced,
            refused: AtomicUsize::new(0),
            unsupported,
        })
    }

    /// Whether Embree takes `ray`: in range in world space
    /// ([`check_ray`]) and in the object space of every instanced shape
    /// (an ellipsoid or an ellipse), into which Embree moves it with its own
    /// `f32` inverse: there the test keeps a factor of 2 in hand for the
    /// difference between that inverse and ours.
    pub fn check(&self, ray: &Ray) -> Result<(), EmbreeError> {
        check_ray(ray)?;
        for (id, w2o) in &self.instanced {
            let (o, d) = (w2o.point(ray.o), w2o.vector(ray.d));
            let coords = o.to_array().into_iter().chain(d.to_array());
            // the largest magnitude, a NaN winning (`f32::max` would drop it)
            let big = coords.fold(0f32, |m, x| {
                if x.abs() > m || x.is_nan() {
                    x.abs()
                } else {
                    m
                }
            });
            if !(big <= super::FLT_LARGE / 2.0) {
                return Err(EmbreeError(format!(
                    "in the object space of shape {id}, which Embree traces as an instance, \
                     the ray has the coordinate {big:e}, beyond Embree's range of ±{:e}; \
                     it is not given to Embree",
                    super::FLT_LARGE
                )));
            }
        }
        Ok(())
    }

    /// How many rays the [`Tracer`] interface (which has no error path) has
    /// refused so far: they were answered as misses, and the caller should
    /// say so.
    #[must_use]
    pub fn refused(&self) -> usize {
        self.refused.load(Ordering::Relaxed)
    }

    /// The Embree scene itself.
    #[must_use]
    pub fn raw(&self) -> &super::Scene {
        &self.embree
    }

    /// Embree's nearest hit, with this project's geometry at that hit:
    /// for a triangle from Embree's barycentrics, for a quadric at `o + t·d`.
    /// An error, and nothing given to Embree, for a ray it does not take
    /// ([`EmbreeScene::check`]).
    pub fn intersect(&self, ray: &Ray) -> Result<Option<(usize, Hit)>, EmbreeError> {
        self.check(ray)?;
        Ok(self
            .embree
            .intersect1(ray)?
            .and_then(|h| self.to_hit(ray, h)))
    }

    fn to_hit(&self, ray: &Ray, h: super::RawHit) -> Option<(usize, Hit)> {
        let key = if h.inst != super::INVALID_GEOMETRY_ID {
            h.inst
        } else {
            h.geom
        };
        let (prim, offset, mut hit) = match self.geoms.get(key as usize)? {
            Geom::Mesh { prim, offset, data } => {
                if (h.prim as usize) >= data.tris.len() {
                    return None;
                }
                let b = [1.0 - h.u - h.v, h.u, h.v];
                let dg = Triangle::new(data.clone(), h.prim).geometry(b);
                let hit = Hit {
                    t: h.t,
                    dg,
                    p_error: None,
                    barycentric: Some(b),
                };
                (*prim, *offset, hit)
            }
            Geom::Grid {
                prim,
                offset,
                data,
                shape,
            } => {
                let hf = match shape.kind() {
                    ShapeKind::Refined(RefinedRef::Heightfield(h)) => h,
                    // only a height field is placed as a grid
                    ShapeKind::Refined(
                        RefinedRef::TriangleMesh(_)
                        | RefinedRef::Nurbs(_)
                        | RefinedRef::LoopSubdiv(_)
                        | RefinedRef::CatmullClark(_)
                        | RefinedRef::Menger(_)
                        | RefinedRef::FractalTerrain(_),
                    )
                    | ShapeKind::Quadric(_)
                    | ShapeKind::Surfels(_)
                    | ShapeKind::Csg(_)
                    | ShapeKind::Instance(_) => return None,
                };
                let k = grid_triangle(hf, data, h.u, h.v)?;
                let tri = Triangle::new(data.clone(), k);
                let b = tri.barycentrics_of(ray.at(h.t));
                let hit = Hit {
                    t: h.t,
                    dg: tri.geometry(b),
                    p_error: None,
                    barycentric: Some(b),
                };
                (*prim, *offset, hit)
            }
            Geom::Surface { prim, offset, id } => {
                // Embree's surface: its point, its geometric normal and its
                // patch coordinates; the primitive is the control face
                let n = h.ng.try_normalize().unwrap_or(Vec3::ZERO);
                let (dpdu, dpdv) = crate::geometry::coordinate_system(n);
                let dg = DifferentialGeometry {
                    p: ray.at(h.t),
                    u: h.u,
                    v: h.v,
                    dpdu,
                    dpdv,
                    n,
                    dndu: Vec3::ZERO,
                    dndv: Vec3::ZERO,
                    shape: *id,
                    prim: h.prim,
                };
                (*prim, *offset, self.point_hit(h.t, dg))
            }
            Geom::Surfels {
                prim,
                offset,
                shape,
            } => {
                let sf = match shape.kind() {
                    ShapeKind::Surfels(sf) => sf,
                    // only a point cloud is placed as discs
                    ShapeKind::Quadric(_)
                    | ShapeKind::Refined(_)
                    | ShapeKind::Csg(_)
                    | ShapeKind::Instance(_) => return None,
                };
                if (h.prim as usize) >= sf.data().len() {
                    return None;
                }
                let dg = sf.geometry(h.prim as usize, ray.at(h.t));
                (*prim, *offset, self.point_hit(h.t, dg))
            }
            Geom::Point {
                prim,
                offset,
                shape,
            } => {
                let p = ray.at(h.t);
                let dg = match shape.kind() {
                    ShapeKind::Quadric(q) => q.ops().surface_geometry(p),
                    // only quadrics (full spheres and discs) are placed as points
                    ShapeKind::Refined(_)
                    | ShapeKind::Surfels(_)
                    | ShapeKind::Csg(_)
                    | ShapeKind::Instance(_) => return None,
                };
                (*prim, *offset, self.point_hit(h.t, dg))
            }
        };
        hit.dg.prim += offset;
        Some((prim, hit))
    }

    /// A hit on a sphere or disc point: this project's geometry at `o + t·d`.
    fn point_hit(&self, t: f32, dg: DifferentialGeometry) -> Hit {
        Hit {
            t,
            dg,
            p_error: None,
            barycentric: None,
        }
    }

    /// Whether anything but shape `skip` is hit in `(0, tmax]`; an error for
    /// a ray Embree does not take ([`EmbreeScene::check`]).
    ///
    /// A shadow ray leaves a surface from a point moved off it by a bound on
    /// the point's error, which keeps this project's own tests from hitting
    /// that surface again (their `t > 0` is certified); Embree's is not, so
    /// here hits count only from `t = 2⁻¹⁶·(1 + |o|)/|d|` (largest
    /// components), Embree's own epsilon.
    pub fn occluded(&self, ray: &Ray, skip: ShapeId) -> Result<bool, EmbreeError> {
        self.check(ray)?;
        let tnear = 2f32.powi(-16) * (1.0 + ray.o.abs().max_element()) / ray.d.abs().max_element();
        if skip == ShapeId::NONE {
            return self.embree.occluded1_from(ray, tnear);
        }
        // step past hits on the skipped shape (a few at most: a closed emitter)
        let mut r = *ray;
        for _ in 0..8 {
            let Some(h) = self.embree.intersect1_shadow(&r, tnear)? else {
                return Ok(false);
            };
            let Some((prim, _)) = self.to_hit(&r, h) else {
                return Ok(true);
            };
            if self.scene.primitives[prim].shape.id() != skip {
                return Ok(true);
            }
            let t = crate::numeric::next_up(h.t);
            r = Ray::with_tmax(r.at(t), r.d, r.tmax - t);
            self.check(&r)?;
        }
        Ok(false)
    }
}

/// Renders with Embree answering every ray.
pub type EmbreeTracer<'a> = EmbreeScene<'a>;

/// A ray Embree does not take is answered as a miss (not occluded) and
/// counted in [`EmbreeScene::refused`].
impl Tracer for EmbreeScene<'_> {
    fn intersect(&self, ray: &Ray) -> Option<(usize, Hit)> {
        EmbreeScene::intersect(self, ray).unwrap_or_else(|_| {
            self.refused.fetch_add(1, Ordering::Relaxed);
            None
        })
    }

    fn occluded(&self, ray: &Ray, skip: ShapeId) -> bool {
        EmbreeScene::occluded(self, ray, skip).unwrap_or_else(|_| {
            self.refused.fetch_add(1, Ordering::Relaxed);
            false
        })
    }
}
