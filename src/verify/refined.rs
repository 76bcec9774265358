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
    correctly_rounded, loop_levels, loop_limit, nurbs_point, Affine, LoopQuery, NurbsQuery,
};

use super::catalog::{patches, terrains, Rng};
use super::report::Summary;
use super::ulp_f32;
use crate::accel::LazyAggregate;
use crate::geometry::Ray;
use crate::method::Method;
use crate::shape::{Shape, ShapeKind};
use crate::shapes::subdiv::BoundaryLimit;
use crate::shapes::{Dicing, Heightfield, LoopSubdiv, Nurbs};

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

/// The largest error, in ulps of each vertex's largest coordinate, of a Loop
/// surface's `f32` vertices against the exact subdivision: every level's
/// control points (object space), and the limit positions of the last level
/// (world space), compared corner by corner of the faces (both paths number
/// the faces of a level alike). `None` if either path refuses the mesh.
#[must_use]
pub fn loop_vertex_ulps(l: &LoopSubdiv) -> Option<(f64, f64)> {
    let q = LoopQuery {
        faces: l.faces.clone(),
        p: l.p.iter().map(|v| v.to_array()).collect(),
        levels: l.levels,
        pbrt_boundary: l.boundary == BoundaryLimit::Pbrt,
        object_to_world: l.common().object_to_world.matrix().to_cols_array(),
    };
    let mut levels = 0.0f64;
    for (k, (ep, ef)) in loop_levels(&q).ok()?.iter().enumerate() {
        let m = l.level(k as u32).ok()?;
        if m.faces.len() != ef.len() {
            return None;
        }
        for (a, b) in m.faces.iter().zip(ef) {
            for j in 0..3 {
                levels = levels.max(ulps(m.p[a[j] as usize], &ep[b[j] as usize])?);
            }
        }
    }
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
    use crate::shapes::subdiv::topology::{Ring, Topology};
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

/// The reference's question for a NURBS surface: its stored `f32` numbers.
#[must_use]
pub fn nurbs_query(n: &Nurbs) -> NurbsQuery {
    NurbsQuery {
        uorder: n.u.order,
        vorder: n.v.order,
        uknots: n.u.knots.clone(),
        vknots: n.v.knots.clone(),
        nu: n.u.n,
        nv: n.v.n,
        cp: n.cp.iter().map(|c| c.to_array()).collect(),
        object_to_world: n.common().object_to_world.matrix().to_cols_array(),
    }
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
        let ShapeKind::Nurbs(n0) = shape.kind() else {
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
        if let ShapeKind::Heightfield(h) = shape.kind() {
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
        if let ShapeKind::Nurbs(n) = shape.kind() {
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
/// `killeroo` is pbrt-v3's killeroo control mesh, when the caller has it.
#[must_use]
pub fn markdown(rays: usize, seed: u64, command: &str, killeroo: Option<&LoopSubdiv>) -> String {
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
