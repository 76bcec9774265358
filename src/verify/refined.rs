//! Shapes that refine, measured against their exact definitions: the
//! tessellation vertices of height fields and NURBS surfaces against the
//! exact (rational) evaluation, and a NURBS tessellation's answers against
//! the true surface as the dicing rate grows, with the time each costs.
//!
//! (How the triangle methods fare on the refined meshes against the exact
//! triangle answers is in the report's `terrain` and `patch` families.)

use std::fmt::Write;
use std::sync::Arc;
use std::time::Instant;

use ulpray_reference::rug::Rational;
use ulpray_reference::{
    correctly_rounded, loop_levels, loop_limit, nurbs_point, Affine, LoopQuery,
};

pub use crate::exact::{catmull_clark_query, loop_query, nurbs_query};

use super::catalog::{patches, terrains, Rng};
use super::report::Summary;
use super::ulp_f32;
use crate::geometry::Ray;
use crate::method::Method;
use crate::scene::LazyAggregate;
use crate::shape::{Shape, ShapeKind};
use crate::shapes::refined::subdiv::BoundaryLimit;
use crate::shapes::{Dicing, Heightfield, LoopSubdiv, Nurbs, RefinedRef, Refines};

/// The largest error of a height field's world-space vertices, in ulps of
/// each vertex's largest coordinate, against `M·(x/(nu−1), y/(nv−1), z)`
/// computed exactly and rounded correctly. `None` if the reference refuses.
#[must_use]
pub fn heightfield_vertex_ulps(h: &Heightfield) -> Option<f64> {
    let data = h.refine().ok()?;
    let (nu, nv) = h.size();
    let m = Affine::from_cols(&h.common().object_to_world.matrix().to_cols_array()).ok()?;
    let mut worst = 0.0f64;
    for y in 0..nv {
        for x in 0..nu {
            let obj = [
                Rational::from((x as u32, (nu - 1) as u32)),
                Rational::from((y as u32, (nv - 1) as u32)),
                Rational::from_f32(h.heights()[x + y * nu])?,
            ];
            let w = m.to_world_point(&obj);
            worst = worst.max(ulps(data.p[x + y * nu], &w)?);
        }
    }
    Some(worst)
}

/// `got` against the exact point `exact`, in ulps of its largest coordinate.
fn ulps(got: glam::Vec3, exact: &[Rational; 3]) -> Option<f64> {
    let r: Vec<f64> = exact
        .iter()
        .map(|c| correctly_rounded(c).ok().map(|r| r.f64))
        .collect::<Option<_>>()?;
    let scale = r.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    Some(
        (0..3)
            .map(|k| (got[k] as f64 - r[k]).abs() / ulp_f32(scale))
            .fold(0.0, f64::max),
    )
}

/// One level of an exact subdivision: its control points and faces.
type Level<T> = (Vec<[T; 3]>, Vec<[u32; 3]>);

/// The largest of `ulps` over every level's vertices of `l`, corner by
/// corner of the faces, against `levels` (the exact subdivision's); `None`
/// if the two number a level's faces differently.
fn worst_of<T>(
    l: &LoopSubdiv,
    levels: &[Level<T>],
    ulps: impl Fn(glam::Vec3, &[T; 3]) -> Option<f64>,
) -> Option<f64> {
    let mut worst = 0.0f64;
    for (k, (ep, ef)) in levels.iter().enumerate() {
        let m = l.level(k as u32).ok()?;
        if m.faces.len() != ef.len() {
            return None;
        }
        for (a, b) in m.faces.iter().zip(ef) {
            for j in 0..3 {
                worst = worst.max(ulps(m.p[a[j] as usize], &ep[b[j] as usize])?);
            }
        }
    }
    Some(worst)
}

/// [`ulps`] against an interval enclosure of the exact vertex: the distance
/// to its farther end, so the figure bounds the error from above (the
/// enclosures are 2⁻²⁵⁰ wide, far below an ulp).
fn ulps_iv(got: glam::Vec3, exact: &[ulpray_reference::Iv; 3]) -> Option<f64> {
    let ends: Vec<(f64, f64)> = exact
        .iter()
        .map(|c| (c.lo.to_f64(), c.hi.to_f64()))
        .collect();
    if ends.iter().any(|(a, b)| !a.is_finite() || !b.is_finite()) {
        return None;
    }
    let scale = ends
        .iter()
        .fold(0.0f64, |a, (l, h)| a.max(l.abs()).max(h.abs()));
    Some(
        (0..3)
            .map(|k| {
                let g = got[k] as f64;
                (g - ends[k].0).abs().max((g - ends[k].1).abs()) / ulp_f32(scale)
            })
            .fold(0.0, f64::max),
    )
}

/// The largest error, in ulps of each vertex's largest coordinate, of a Loop
/// surface with Loop's original β (its cosine makes the exact subdivision
/// irrational) against the subdivision in MPFR intervals: every level's
/// control points, object space. `None` if the paths disagree on the mesh.
#[must_use]
pub fn loop_original_vertex_ulps(l: &LoopSubdiv) -> Option<f64> {
    let q = loop_query(l);
    worst_of(
        l,
        &ulpray_reference::loop_levels_original(&q).ok()?,
        ulps_iv,
    )
}

/// The largest error, in ulps of each vertex's largest coordinate, of a Loop
/// surface's `f32` vertices against the exact subdivision: every level's
/// control points (object space), and the limit positions of the last level
/// (world space), compared corner by corner of the faces (both paths number
/// the faces of a level alike). `None` if either path refuses the mesh.
#[must_use]
pub fn loop_vertex_ulps(l: &LoopSubdiv) -> Option<(f64, f64)> {
    let q = loop_query(l);
    let levels = worst_of(l, &loop_levels(&q).ok()?, ulps)?;
    let exact = loop_limit(&q).ok()?;
    let data = l.refine().ok()?;
    let mut limit = 0.0f64;
    for (a, b) in data.tris.iter().zip(&exact.faces) {
        for j in 0..3 {
            limit = limit.max(ulps(data.p[a[j] as usize], &exact.world[b[j] as usize])?);
        }
    }
    Some((levels, limit))
}

/// How far apart the B-spline boundary limit (`⅔ ⅙ ⅙`) and pbrt-v3's
/// (`⅗ ⅕ ⅕`) put a Loop surface's boundary at its level: the number of
/// boundary vertices, and the largest and the mean distance between the two
/// limit positions over the surface's size (interior vertices do not move).
#[must_use]
pub fn boundary_limit_difference(l: &LoopSubdiv) -> Option<(usize, f64, f64)> {
    use crate::shapes::refined::subdiv::topology::{Ring, Topology};
    let m = l.level(l.levels).ok()?;
    let topo = Topology::new(m.faces.clone(), m.p.len()).ok()?;
    let idx: Vec<i64> = l.faces.iter().flatten().map(|&i| i as i64).collect();
    let other = |b| {
        LoopSubdiv::new(&idx, l.p.clone(), l.levels, l.beta, b, *l.common())
            .ok()
            .map(|(s, _)| s)
    };
    let (a, _) = other(BoundaryLimit::BSpline)?.limit(&m, &topo);
    let (b, _) = other(BoundaryLimit::Pbrt)?.limit(&m, &topo);
    let size = l.world_bound().diagonal().length() as f64;
    let d: Vec<f64> = topo
        .rings
        .iter()
        .enumerate()
        .filter(|(_, r)| matches!(r, Ring::Boundary(_)))
        .map(|(i, _)| (a[i] - b[i]).length() as f64 / size)
        .collect();
    let max = d.iter().copied().fold(0.0, f64::max);
    let mean = d.iter().sum::<f64>() / d.len().max(1) as f64;
    Some((d.len(), max, mean))
}

/// The largest error, in ulps of each vertex's largest coordinate, of a
/// Catmull–Clark surface's `f32` control points at every level up to its
/// own against the exact subdivision (object space), compared corner by
/// corner of the faces. `None` if either path refuses the mesh.
#[must_use]
pub fn catmull_clark_vertex_ulps(c: &crate::shapes::CatmullClark) -> Option<f64> {
    let q = catmull_clark_query(c, c.levels);
    let mut worst = 0.0f64;
    for (k, (ep, ef)) in ulpray_reference::catmull_clark_levels(&q)
        .ok()?
        .iter()
        .enumerate()
    {
        let m = c.level(k as u32).ok()?;
        if m.faces.len() != ef.len() {
            return None;
        }
        for (a, b) in m.faces.iter().zip(ef) {
            if a.len() != b.len() {
                return None;
            }
            for j in 0..a.len() {
                worst = worst.max(ulps(m.p[a[j] as usize], &ep[b[j] as usize])?);
            }
        }
    }
    Some(worst)
}

/// The largest error, in ulps of each vertex's largest coordinate, of a
/// butterfly surface's `f32` vertices at every level against the exact
/// butterfly subdivision: in rationals where its weights are (every interior
/// vertex of valence 3, 4 or 6), in MPFR intervals where they are not
/// (valence 5 and 7 or more, whose weights have cosines), compared corner by
/// corner of the faces. `None` if either path refuses the mesh.
#[must_use]
pub fn butterfly_vertex_ulps(l: &LoopSubdiv) -> Option<f64> {
    let crate::shapes::refined::subdiv::Scheme::Butterfly { tension } = l.scheme else {
        return None;
    };
    let q = LoopQuery {
        pbrt_boundary: false,
        ..loop_query(l)
    };
    // in rationals where every weight the mesh needs is rational, else in
    // MPFR intervals
    let worst = match ulpray_reference::butterfly_levels(&q, tension) {
        Ok(levels) => worst_of(l, &levels, ulps)?,
        Err(_) => worst_of(
            l,
            &ulpray_reference::butterfly_levels_iv(&q, tension).ok()?,
            ulps_iv,
        )?,
    };
    Some(worst)
}

/// The killeroo's control mesh refined at levels 1 to `max`: triangles,
/// refinement time (ms, this run) and the vertex errors of
/// [`loop_vertex_ulps`].
#[must_use]
pub fn loop_rows(killeroo: &LoopSubdiv, max: u32) -> Vec<(u32, usize, f64, f64, f64)> {
    let idx: Vec<i64> = killeroo.faces.iter().flatten().map(|&i| i as i64).collect();
    (1..=max)
        .filter_map(|levels| {
            let (l, _) = LoopSubdiv::new(
                &idx,
                killeroo.p.clone(),
                levels,
                killeroo.beta,
                killeroo.boundary,
                *killeroo.common(),
            )
            .ok()?;
            let t = Instant::now();
            let tris = l.refine().ok()?.tris.len();
            let ms = t.elapsed().as_secs_f64() * 1e3;
            let (a, b) = loop_vertex_ulps(&l)?;
            Some((levels, tris, ms, a, b))
        })
        .collect()
}

/// The largest error of a NURBS tessellation's world-space vertices, in
/// ulps of each vertex's largest coordinate, against the exact evaluation
/// at the same `f32` parameters.
#[must_use]
pub fn nurbs_vertex_ulps(n: &Nurbs) -> Option<f64> {
    let data = n.refine().ok()?;
    let (us, vs) = n.dicing().ok()?;
    let q = nurbs_query(n);
    let mut worst = 0.0f64;
    for (j, &v) in vs.iter().enumerate() {
        for (i, &u) in us.iter().enumerate() {
            let e = nurbs_point(&q, u, v).ok()?;
            worst = worst.max(ulps(data.p[i + j * us.len()], &e.world)?);
        }
    }
    Some(worst)
}

/// One dicing of one NURBS surface: its size, cost and error against the
/// true surface.
#[derive(Clone, Debug)]
pub struct TessellationRow {
    /// The surface.
    pub surface: String,
    /// The dicing.
    pub dicing: String,
    /// Triangles.
    pub triangles: usize,
    /// Refinement and BVH build, milliseconds.
    pub build_ms: f64,
    /// Rays that hit the tessellation.
    pub hits: usize,
    /// Of them, where Newton's method reached the surface.
    pub converged: usize,
    /// Distance between the tessellation's hit point and the surface's,
    /// over the surface's size.
    pub distance: Summary,
    /// The tessellation's vertices against the exact evaluation, ulps.
    pub vertex_ulps: f64,
    /// ns per ray through the tessellation's BVH.
    pub mesh_ns: f64,
    /// ns per ray with the hit moved onto the surface.
    pub surface_ns: f64,
}

/// Each `patch` surface at pbrt-v3's dicing and at coarser and finer ones,
/// and at chord tolerances of 10⁻² and 10⁻³ of its size: `rays` rays into
/// its box from 3 to 8 sizes away (seed `seed`).
#[must_use]
pub fn tessellation_rows(rays: usize, seed: u64) -> Vec<TessellationRow> {
    let mut out = Vec::new();
    for (shape, scene) in patches() {
        let ShapeKind::Refined(RefinedRef::Nurbs(n0)) = shape.kind() else {
            continue;
        };
        let what = scene
            .lines()
            .next()
            .unwrap_or("")
            .trim_start_matches("# ulpray catalog shape: nurbs, ")
            .to_string();
        let b = shape.world_bound();
        let size = b.diagonal().as_dvec3().length();
        let mut rng = Rng::new(seed);
        let batch: Vec<Ray> = (0..rays)
            .map(|_| {
                let c = b.centroid().as_dvec3();
                let t = c
                    + (b.diagonal().as_dvec3() * 0.5)
                        * glam::DVec3::new(
                            rng.range(-1.0, 1.0),
                            rng.range(-1.0, 1.0),
                            rng.range(-1.0, 1.0),
                        );
                let o = t + rng.direction() * size * rng.range(3.0, 8.0);
                Ray::new(o.as_vec3(), (t - o).as_vec3())
            })
            .collect();
        let dicings = [
            Dicing::Uniform(5),
            Dicing::Uniform(10),
            Dicing::Uniform(30),
            Dicing::Uniform(60),
            Dicing::Uniform(120),
            Dicing::Chord((1e-2 * size) as f32),
            Dicing::Chord((1e-3 * size) as f32),
        ];
        for d in dicings {
            let Ok(n) = Nurbs::new(
                n0.u.clone(),
                n0.v.clone(),
                n0.cp.clone(),
                d,
                crate::shapes::NurbsIntersector::Mesh,
                *n0.common(),
            ) else {
                continue;
            };
            let n = Arc::new(n);
            let t0 = Instant::now();
            let lazy = LazyAggregate::new(n.clone());
            let Ok(data) = lazy.refine() else { continue };
            let _ = lazy.intersect(&batch[0], Method::Watertight);
            let build_ms = t0.elapsed().as_secs_f64() * 1e3;
            let t1 = Instant::now();
            let hits: Vec<_> = batch
                .iter()
                .map(|r| lazy.intersect(r, Method::Watertight))
                .collect();
            let mesh_ns = t1.elapsed().as_secs_f64() * 1e9 / rays as f64;
            let t2 = Instant::now();
            let on: Vec<_> = batch
                .iter()
                .zip(&hits)
                .map(|(r, h)| h.as_ref().and_then(|h| n.surface_hit(r, h)))
                .collect();
            let newton_ns = t2.elapsed().as_secs_f64() * 1e9 / rays as f64;
            let m = n.common().object_to_world.matrix().as_dmat4();
            let dist: Vec<f64> = hits
                .iter()
                .zip(&on)
                .filter_map(|(h, s)| {
                    let (h, s) = (h.as_ref()?, s.as_ref()?);
                    Some((m.transform_point3(s.p) - h.dg.p.as_dvec3()).length() / size)
                })
                .collect();
            let dicing = match d {
                Dicing::Uniform(k) if k == crate::shapes::PBRT_DICE => {
                    format!("{k} × {k} (pbrt-v3)")
                }
                Dicing::Uniform(k) => format!("{k} × {k}"),
                Dicing::Chord(t) => {
                    let (us, vs) = n.dicing().unwrap_or((&[], &[]));
                    format!(
                        "chord {:.0e} of the size ({} × {})",
                        t as f64 / size,
                        us.len(),
                        vs.len()
                    )
                }
            };
            out.push(TessellationRow {
                surface: what.clone(),
                dicing,
                triangles: data.tris.len(),
                build_ms,
                hits: hits.iter().filter(|h| h.is_some()).count(),
                converged: dist.len(),
                distance: Summary::of(dist),
                vertex_ulps: nurbs_vertex_ulps(&n).unwrap_or(f64::NAN),
                mesh_ns,
                surface_ns: mesh_ns + newton_ns,
            });
        }
    }
    out
}

/// The vertex errors of the `terrain` family's height fields and the
/// `patch` family's surfaces (at pbrt-v3's dicing): name and ulps.
#[must_use]
pub fn vertex_rows() -> Vec<(String, f64)> {
    let mut out = Vec::new();
    for (shape, scene, _) in terrains(&mut Rng::new(1)) {
        if let ShapeKind::Refined(RefinedRef::Heightfield(h)) = shape.kind() {
            let name = scene
                .lines()
                .next()
                .unwrap_or("")
                .replace("# ulpray catalog shape: ", "");
            let far = if shape.world_bound().magnitude() > 100.0 {
                ", 10⁴ from the origin"
            } else {
                ""
            };
            out.push((
                format!("{name}{far}"),
                heightfield_vertex_ulps(h).unwrap_or(f64::NAN),
            ));
        }
    }
    for (shape, scene) in patches() {
        if let ShapeKind::Refined(RefinedRef::Nurbs(n)) = shape.kind() {
            let name = scene
                .lines()
                .next()
                .unwrap_or("")
                .replace("# ulpray catalog shape: ", "");
            out.push((name, nurbs_vertex_ulps(n).unwrap_or(f64::NAN)));
        }
    }
    out
}

/// The markdown of docs/report/refined.md, with the command that wrote it;
/// `killeroo` is pbrt-v3's killeroo control mesh, when the caller has it,
/// and `catmull_clark` the section [`convergence_markdown`] wrote (empty
/// without Embree).
#[must_use]
pub fn markdown(
    rays: usize,
    seed: u64,
    command: &str,
    killeroo: Option<&LoopSubdiv>,
    catmull_clark: &str,
) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# Shapes that refine, against their exact definitions\n\n\
         Written by `{command}` ({rays} rays per surface and dicing, seed {seed}). How every \
         triangle method fares on the refined meshes against the exact triangle answers is in \
         [report.md](report.md), families `terrain` and `patch`.\n\n\
         ## Tessellation vertices against the exact evaluation\n\n\
         Each vertex of the refined mesh (computed in `f32`: the height field's `x/(nu−1)`, a NURBS \
         surface's de Boor on homogeneous points and the quotient, then the `f32` object-to-world \
         transform) against the exact value (rationals: `M·(x/(nu−1), y/(nv−1), z)`; Cox–de Boor at the \
         same `f32` parameters) correctly rounded, in ulps of the vertex's largest coordinate.\n\n\
         | shape | largest vertex error (ulps) |\n| --- | ---: |"
    );
    for (name, u) in vertex_rows() {
        let _ = writeln!(s, "| {name} | {u:.2} |");
    }
    s.push_str(catmull_clark);
    if let Some(k) = killeroo {
        let _ = writeln!(
            s,
            "\n## Loop subdivision: the error as the levels grow\n\n\
             pbrt-v3's killeroo control mesh ({} triangles, {} vertices) subdivided in `f32` by \
             Loop's rules with Warren's β, against the same subdivision run exactly in rationals \
             (reference/src/subdiv.rs): the largest error over every level's control points, and \
             over the limit positions of the last level, in ulps of each vertex's largest \
             coordinate; the refinement's time in this run.\n\n\
             | levels | triangles | refinement ms | control points, ulps | limit positions, ulps |\n\
             | ---: | ---: | ---: | ---: | ---: |",
            k.faces.len(),
            k.p.len()
        );
        for (levels, tris, ms, a, b) in loop_rows(k, 3) {
            let _ = writeln!(s, "| {levels} | {tris} | {ms:.1} | {a:.2} | {b:.2} |");
        }
    }
    let _ = writeln!(
        s,
        "\n## NURBS: the tessellation against the true surface\n\n\
         For each ray that hits the tessellation (watertight, through its BVH), Newton's method on \
         `S(u, v) = o + t·d` from the tessellation's `(u, v, t)` finds the true surface's hit; the \
         distance between the two hit points, over the surface's size, is the tessellation's error \
         at that ray. That distance is along the ray, so at grazing incidence it exceeds the \
         tessellation's distance from the surface (what a chord tolerance bounds) by `1/cos` of the \
         angle to the normal. Build is the refinement and the BVH; ns per ray through the \
         tessellation alone and with the hit moved onto the surface (the `\"surface\"` \
         intersector), in this run.\n\n\
         | surface | dicing | triangles | build ms | hits | converged | distance median | p99 | max | vertex ulps | ns/ray mesh | ns/ray surface |\n\
         | --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"
    );
    for r in tessellation_rows(rays, seed) {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {:.2} | {} | {} | {:.2e} | {:.2e} | {:.2e} | {:.2} | {:.0} | {:.0} |",
            r.surface,
            r.dicing,
            r.triangles,
            r.build_ms,
            r.hits,
            r.converged,
            r.distance.median,
            r.distance.p99,
            r.distance.max,
            r.vertex_ulps,
            r.mesh_ns,
            r.surface_ns
        );
    }
    s
}

/// One level of a Catmull–Clark surface against Embree's own surface of the
/// same control mesh, on the same rays.
#[cfg(feature = "embree")]
#[derive(Clone, Debug)]
pub struct ConvergenceRow {
    /// Our level.
    pub level: u32,
    /// Our triangles.
    pub triangles: usize,
    /// Rays both hit.
    pub both: usize,
    /// Rays one of the two hits.
    pub one: usize,
    /// `|t_ours − t_embree|` times the ray's length, over the surface's size.
    pub dt: Summary,
}

/// Our Catmull–Clark surface of `control` at levels 1 to `max` against
/// Embree's `RTC_GEOMETRY_TYPE_SUBDIVISION` of the same control mesh
/// (tessellation rate `rate` on every edge, corners pinned), on `rays` rays
/// from 2 to 4 sizes away aimed into the box (seed `seed`).
#[cfg(feature = "embree")]
pub fn catmull_clark_convergence(
    control: &crate::shapes::CatmullClark,
    max: u32,
    rate: f32,
    rays: usize,
    seed: u64,
) -> Result<Vec<ConvergenceRow>, String> {
    use crate::embree::{Device, SceneBuilder, SceneConfig};
    let c = &control.control;
    let o2w = control.common().object_to_world;
    let world: Vec<glam::Vec3> = c.p.iter().map(|&p| o2w.point(p)).collect();
    let counts: Vec<u32> = c.faces.iter().map(|f| f.len() as u32).collect();
    let indices: Vec<u32> = c.faces.iter().flatten().copied().collect();
    let creases: Vec<([u32; 2], f32)> = c.creases.iter().map(|(&(a, b), &s)| ([a, b], s)).collect();
    let device = Device::new().map_err(|e| e.to_string())?;
    let mut b = SceneBuilder::new(&device, SceneConfig::default()).map_err(|e| e.to_string())?;
    b.subdivision(&world, &counts, &indices, &creases, rate)
        .map_err(|e| e.to_string())?;
    let embree = b.commit().map_err(|e| e.to_string())?;
    let bound = control.world_bound();
    let size = bound.diagonal().as_dvec3().length();
    let mut rng = Rng::new(seed);
    let batch: Vec<Ray> = (0..rays)
        .map(|_| {
            let ctr = bound.centroid().as_dvec3();
            let t = ctr
                + (bound.diagonal().as_dvec3() * 0.4)
                    * glam::DVec3::new(
                        rng.range(-1.0, 1.0),
                        rng.range(-1.0, 1.0),
                        rng.range(-1.0, 1.0),
                    );
            let o = t + rng.direction() * size * rng.range(2.0, 4.0);
            Ray::new(o.as_vec3(), (t - o).as_vec3())
        })
        .collect();
    let theirs: Vec<Option<f32>> = batch
        .iter()
        .map(|r| embree.intersect1(r).map(|h| h.map(|h| h.t)))
        .collect::<Result<_, _>>()
        .map_err(|e| e.to_string())?;
    let mut out = Vec::new();
    for level in 1..=max {
        let s = crate::shapes::CatmullClark::new(c.clone(), level, *control.common())
            .map_err(|e| e.to_string())?;
        let s = Arc::new(s);
        let lazy = LazyAggregate::new(s);
        let data = lazy.refine().map_err(|e| e.to_string())?;
        let (mut both, mut one, mut dt) = (0, 0, Vec::new());
        for (r, th) in batch.iter().zip(&theirs) {
            match (lazy.intersect(r, Method::Watertight).map(|h| h.t), th) {
                (Some(a), Some(b)) => {
                    both += 1;
                    dt.push((a - b).abs() as f64 * r.d.as_dvec3().length() / size);
                }
                (None, None) => {}
                _ => one += 1,
            }
        }
        out.push(ConvergenceRow {
            level,
            triangles: data.tris.len(),
            both,
            one,
            dt: Summary::of(dt),
        });
    }
    Ok(out)
}

/// A torus of 8 × 8 quads (radii 2 and 0.8): every vertex regular, so
/// Embree's bicubic patches are the exact Catmull–Clark limit surface.
#[must_use]
pub fn torus_control() -> crate::shapes::refined::subdiv::PolyMesh {
    let (n, m) = (8u32, 8u32);
    let at = |i: u32, j: u32| (i % n) + (j % m) * n;
    let p = (0..n * m)
        .map(|k| {
            let (i, j) = (k % n, k / n);
            let a = i as f32 * std::f32::consts::TAU / n as f32;
            let b = j as f32 * std::f32::consts::TAU / m as f32;
            let r = 2.0 + 0.8 * b.cos();
            glam::Vec3::new(r * a.cos(), r * a.sin(), 0.8 * b.sin())
        })
        .collect();
    let faces = (0..m)
        .flat_map(|j| {
            (0..n).map(move |i| vec![at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)])
        })
        .collect();
    crate::shapes::refined::subdiv::PolyMesh {
        p,
        faces,
        creases: Default::default(),
    }
}

/// The cube [−1, 1]³ as six quads wound outward: every vertex of valence 3
/// (extraordinary), where Embree fills with Gregory patches.
#[must_use]
pub fn cube_control() -> crate::shapes::refined::subdiv::PolyMesh {
    let p = (0..8)
        .map(|k| {
            let s = |b: u32| if k & b != 0 { 1.0 } else { -1.0 };
            glam::Vec3::new(s(1), s(2), s(4))
        })
        .collect();
    let faces = vec![
        vec![0, 2, 3, 1],
        vec![4, 5, 7, 6],
        vec![0, 1, 5, 4],
        vec![2, 6, 7, 3],
        vec![0, 4, 6, 2],
        vec![1, 3, 7, 5],
    ];
    crate::shapes::refined::subdiv::PolyMesh {
        p,
        faces,
        creases: Default::default(),
    }
}

/// Points of a plot, by series: a name and `(level, value)` pairs.
pub type Series = Vec<(String, Vec<(u32, f64)>)>;

/// The Catmull–Clark section of refined.md: the torus and the cube against
/// Embree's surface, levels 1 to 6, and the series for the plot.
#[cfg(feature = "embree")]
#[must_use]
pub fn convergence_markdown(rays: usize, seed: u64) -> (String, Series) {
    let mut s = String::new();
    let mut series = Vec::new();
    let _ = writeln!(
        s,
        "\n## Catmull–Clark against Embree's subdivision surface\n\n\
         The same control mesh given to Embree as `RTC_GEOMETRY_TYPE_SUBDIVISION` (corners pinned, \
         tessellation rate 128 on every edge, set explicitly) and refined here to level k \
         (limit positions, each quad split in two): on {rays} rays into its box (seed {seed}), \
         `|t_ours − t_embree|·|d|` over the surface's size, and how much the median fell from the \
         level before. On the torus every vertex is regular and Embree's bicubic patches are the \
         exact limit surface, so the difference is our refinement's alone (about 4⁻ᵏ is expected). \
         On the cube every vertex has valence 3, where Embree fills with Gregory patches, which are \
         not Catmull–Clark's limit: a floor under the difference, where the median would stop \
         falling, would be their distance from it. Plot: [catmull-clark.svg](catmull-clark.svg).\n\n\
         | control mesh | level | triangles | rays both hit | hit by one | median | ÷ | p99 | max |\n\
         | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"
    );
    let c = crate::shapes::ShapeCommon::new(
        crate::geometry::Transform::IDENTITY,
        false,
        crate::interaction::ShapeId(1),
    );
    for (name, mesh) in [
        ("torus, 8 × 8 quads", torus_control()),
        ("cube", cube_control()),
    ] {
        let Ok(cc) = crate::shapes::CatmullClark::new(mesh, 1, c) else {
            continue;
        };
        let Ok(rows) = catmull_clark_convergence(&cc, 6, 128.0, rays, seed) else {
            continue;
        };
        let mut pts: Vec<(u32, f64)> = Vec::new();
        for r in rows {
            let fell = pts
                .last()
                .map_or(String::new(), |&(_, m)| format!("{:.2}", m / r.dt.median));
            let _ = writeln!(
                s,
                "| {name} | {} | {} | {} | {} | {:.2e} | {fell} | {:.2e} | {:.2e} |",
                r.level, r.triangles, r.both, r.one, r.dt.median, r.dt.p99, r.dt.max
            );
            pts.push((r.level, r.dt.median));
        }
        series.push((name.to_string(), pts));
    }
    (s, series)
}
