//! The families whose shapes come from scene files: height fields
//! (`terrain`), NURBS patches (`patch`), subdivision surfaces (`subdiv`),
//! csg shapes, point clouds (`surfel_rims`) and fractals
//! (`fractal_seams`), each shape with the scene text that makes it, and
//! the rays each family aims at them.

use std::f64::consts::PI;
use std::sync::Arc;

use glam::{DMat4, DVec3, Vec3};

use super::{aimed, ray32, Family, Rng, Variant};
use crate::geometry::{build, Ray, Transform};
use crate::shape::{Shape, ShapeCommon, ShapeId, ShapeKind};
use crate::shapes::RefinedRef;

/// Numbers as a scene file writes them: nine significant digits, which read
/// back to the same `f32`.
fn exact_list(xs: impl IntoIterator<Item = f32>) -> String {
    xs.into_iter()
        .map(|x| format!("{x:.8e}"))
        .collect::<Vec<_>>()
        .join(" ")
}

/// The `terrain` family's height fields and their scene files: a smooth
/// 16 × 16 terrain, an 8 × 8 one with spikes, and a flat 12 × 12 one placed
/// 10⁴ from the origin (scaled 4 × 4 × 1 in each case).
pub(crate) fn terrains(rng: &mut Rng) -> Vec<(Arc<dyn Shape>, String, DMat4)> {
    // the grid's side, its height at (x, y) in [0, 1)², and where it is
    type Terrain = (usize, Box<dyn Fn(&mut Rng, f64, f64) -> f32>, DVec3);
    let grids: [Terrain; 3] = [
        (
            16,
            Box::new(|_, x, y| (0.1 * (6.0 * x).sin() * (4.0 * y).cos()) as f32),
            DVec3::ZERO,
        ),
        (
            8,
            Box::new(|r, _, _| {
                if r.unit() < 0.2 {
                    r.range(0.2, 1.0) as f32
                } else {
                    0.0
                }
            }),
            DVec3::ZERO,
        ),
        (12, Box::new(|_, _, _| 0.25), DVec3::new(1e4, -3e3, 2e3)),
    ];
    grids
        .into_iter()
        .filter_map(|(n, h, at)| {
            let z: Vec<f32> = (0..n * n)
                .map(|k| h(rng, (k % n) as f64 / n as f64, (k / n) as f64 / n as f64))
                .collect();
            let m = build::translate(at) * build::scale(DVec3::new(4.0, 4.0, 1.0));
            let t = Transform::from_f64(m).ok()?;
            let c = ShapeCommon::new(t, false, ShapeId(1));
            let shape = crate::shapes::Heightfield::new(
                n,
                n,
                z.clone(),
                c,
                crate::shapes::HeightfieldIntersector::Mesh,
            )
            .ok()?;
            let scene = format!(
                "# ulpray catalog shape: heightfield {n} x {n}\nWorldBegin\nTransform [ {} ]\nShape \"heightfield\" \"integer nu\" [ {n} ] \"integer nv\" [ {n} ]\n  \"float Pz\" [ {} ]\nWorldEnd\n",
                exact_list(t.matrix().to_cols_array()),
                exact_list(z)
            );
            Some((Arc::new(shape) as Arc<dyn Shape>, scene, m))
        })
        .collect()
}

/// The `patch` family's NURBS surfaces and their scene files: a clamped
/// bicubic bump, a rational quadratic quarter cylinder (weights 1, √2/2, 1),
/// and a biquadratic patch whose first row collapses to a pole.
pub(crate) fn patches() -> Vec<(Arc<dyn Shape>, String)> {
    let bump: Vec<[f32; 4]> = (0..16)
        .map(|k| {
            let (i, j) = ((k % 4) as f32, (k / 4) as f32);
            let z = if (1.0..3.0).contains(&i) && (1.0..3.0).contains(&j) {
                1.5
            } else {
                0.0
            };
            [i / 3.0, j / 3.0, z, 1.0]
        })
        .collect();
    let w = std::f32::consts::FRAC_1_SQRT_2;
    let cylinder: Vec<[f32; 4]> = (0..6)
        .map(|k| {
            let (i, j) = (k % 3, (k / 3) as f32);
            let (x, y, wt) = [(1.0, 0.0, 1.0), (1.0, 1.0, w), (0.0, 1.0, 1.0)][i];
            [x * wt, y * wt, j * wt, wt]
        })
        .collect();
    let pole: Vec<[f32; 4]> = (0..9)
        .map(|k| {
            let (i, j) = ((k % 3) as f32, (k / 3) as f32);
            if j == 0.0 {
                [0.0, 0.0, 1.0, 1.0]
            } else {
                [i - 1.0, j, 1.0 - 0.5 * j * j, 1.0]
            }
        })
        .collect();
    let clamped = |n: usize, order: usize| -> Vec<f32> {
        let inner = n - order;
        let mut k = vec![0.0; order];
        k.extend((1..=inner).map(|i| i as f32 / (inner + 1) as f32));
        k.extend(vec![1.0; order]);
        k
    };
    let specs = [
        ("bicubic bump", 4, 4, 4, 4, bump),
        ("rational quarter cylinder", 3, 2, 3, 2, cylinder),
        ("biquadratic patch with a pole", 3, 3, 3, 3, pole),
    ];
    specs
        .into_iter()
        .filter_map(|(what, nu, nv, uo, vo, cp)| {
            let (uk, vk) = (clamped(nu, uo), clamped(nv, vo));
            let scene = format!(
                "# ulpray catalog shape: nurbs, {what}\nWorldBegin\nShape \"nurbs\" \"integer nu\" [ {nu} ] \"integer nv\" [ {nv} ] \"integer uorder\" [ {uo} ] \"integer vorder\" [ {vo} ]\n  \"float uknots\" [ {} ] \"float vknots\" [ {} ]\n  \"float Pw\" [ {} ]\nWorldEnd\n",
                exact_list(uk.iter().copied()),
                exact_list(vk.iter().copied()),
                exact_list(cp.iter().flatten().copied())
            );
            let scene_obj = crate::scene::parse_source(&scene, what, std::path::Path::new(".")).ok()?;
            let shape = scene_obj.primitives.first()?.shape.clone();
            Some((shape, scene))
        })
        .collect()
}

/// The `subdiv` family's surfaces and their scene files.
pub(crate) fn subdivision_surfaces() -> Vec<(Arc<dyn Shape>, String)> {
    let ico = "\"point P\" [ 0 -0.5257 0.8507  0 0.5257 0.8507  0 -0.5257 -0.8507  0 0.5257 -0.8507  0.8507 0 0.5257  0.8507 0 -0.5257  -0.8507 0 0.5257  -0.8507 0 -0.5257  0.5257 0.8507 0  -0.5257 0.8507 0  0.5257 -0.8507 0  -0.5257 -0.8507 0 ] \"integer indices\" [ 0 4 1  0 1 6  0 6 11  0 11 10  0 10 4  1 4 8  1 8 9  1 9 6  6 9 7  6 7 11  11 7 2  11 2 10  10 2 5  10 5 4  4 5 8  3 8 5  3 9 8  3 7 9  3 2 7  3 5 2 ]";
    let n = 9;
    let rim: Vec<String> = (0..n)
        .map(|k| {
            let a = k as f64 * 2.0 * PI / n as f64;
            format!("{:.6} {:.6} {:.3}", a.cos(), a.sin(), 0.1 * (3.0 * a).sin())
        })
        .collect();
    let fan_idx: Vec<String> = (0..n)
        .map(|k| format!("0 {} {}", 1 + k, 1 + (k + 1) % n))
        .collect();
    let fan = format!(
        "\"point P\" [ 0 0 0.3  {} ] \"integer indices\" [ {} ]",
        rim.join("  "),
        fan_idx.join("  ")
    );
    let oct = "\"point P\" [ 1 0 0  0 1 0  -1 0 0  0 -1 0  0 0 1  0 0 -1 ] \"integer indices\" [ 0 1 4  1 2 4  2 3 4  3 0 4  1 0 5  2 1 5  3 2 5  0 3 5 ]";
    let cube = "\"integer nverts\" [ 4 4 4 4 4 4 ] \"integer indices\" [ 0 2 3 1  4 5 7 6  0 1 5 4  2 6 7 3  0 4 6 2  1 3 7 5 ] \"point P\" [ -1 -1 -1  1 -1 -1  -1 1 -1  1 1 -1  -1 -1 1  1 -1 1  -1 1 1  1 1 1 ]";
    let specs = [
        (
            "Loop, icosahedron",
            format!("\"loopsubdiv\" \"integer levels\" [ 3 ] {ico}"),
        ),
        (
            "Loop, fan of valence 9",
            format!("\"loopsubdiv\" \"integer levels\" [ 3 ] {fan}"),
        ),
        (
            "butterfly, octahedron",
            format!(
                "\"loopsubdiv\" \"string scheme\" \"butterfly\" \"integer levels\" [ 3 ] {oct}"
            ),
        ),
        (
            "Catmull-Clark, cube",
            format!("\"catmullclark\" \"integer levels\" [ 3 ] {cube}"),
        ),
    ];
    specs
        .into_iter()
        .filter_map(|(what, shape)| {
            let scene =
                format!("# ulpray catalog shape: {what}\nWorldBegin\nShape {shape}\nWorldEnd\n");
            let s = crate::scene::parse_source(&scene, what, std::path::Path::new(".")).ok()?;
            Some((s.primitives.first()?.shape.clone(), scene))
        })
        .collect()
}

/// The csg family's shapes: a unit ball and a cube of side 1.6 about the
/// origin, as named objects, combined three ways; each from its scene file.
pub(super) fn csg_variants() -> Vec<Variant> {
    let objects = "ObjectBegin \"ball\"\nShape \"sphere\" \"float radius\" [ 1 ]\nObjectEnd\nObjectBegin \"cube\"\nShape \"trianglemesh\" \"point P\" [ -0.8 -0.8 -0.8  0.8 -0.8 -0.8  0.8 0.8 -0.8  -0.8 0.8 -0.8  -0.8 -0.8 0.8  0.8 -0.8 0.8  0.8 0.8 0.8  -0.8 0.8 0.8 ] \"integer indices\" [ 0 2 1  0 3 2  4 5 6  4 6 7  0 1 5  0 5 4  1 2 6  1 6 5  2 3 7  2 7 6  3 0 4  3 4 7 ]\nObjectEnd\n";
    let far = DVec3::new(1e3, -600.0, 300.0);
    let turn = build::rotate(30.0, DVec3::new(1.0, 2.0, 3.0)).unwrap_or(DMat4::IDENTITY);
    [
        ("intersection", "[ \"ball\" \"cube\" ]", DMat4::IDENTITY, String::new()),
        ("difference", "[ \"cube\" \"ball\" ]", DMat4::IDENTITY, String::new()),
        (
            "union",
            "[ \"ball\" \"cube\" ]",
            build::translate(far) * turn,
            format!("Translate {} {} {}\nRotate 30 1 2 3\n", far.x, far.y, far.z),
        ),
    ]
    .into_iter()
    .filter_map(|(op, operands, m, transform)| {
        let what = format!("csg {op} of a ball and a cube");
        let scene = format!(
            "# ulpray catalog shape: {what}\nWorldBegin\n{objects}{transform}Shape \"csg\" \"string operation\" \"{op}\" \"string operands\" {operands}\nWorldEnd\n"
        );
        let s = crate::scene::parse_source(&scene, &what, std::path::Path::new(".")).ok()?;
        Some(Variant {
            shape: s.primitives.first()?.shape.clone(),
            scene,
            size: 1.0,
            m,
        })
    })
    .collect()
}

/// A ray at a csg shape: half of them at a point of a seam (where the unit
/// ball meets a face of the cube, a circle of radius 0.6 on the plane ±0.8),
/// half into the ball's box, from any direction 4 away.
pub(super) fn csg_ray(var: &Variant, rng: &mut Rng) -> Option<Ray> {
    let local = if rng.unit() < 0.5 {
        let a = rng.range(0.0, 2.0 * PI);
        let (u, v) = (0.6 * a.cos(), 0.6 * a.sin());
        let w = if rng.unit() < 0.5 { 0.8 } else { -0.8 };
        match (rng.unit() * 3.0) as usize {
            0 => DVec3::new(w, u, v),
            1 => DVec3::new(u, w, v),
            _ => DVec3::new(u, v, w),
        }
    } else {
        rng.direction() * rng.range(0.0, 1.1)
    };
    let target = var.m.transform_point3(local);
    let o = target + rng.direction() * 4.0;
    ray32(o, target - o)
}

/// The surfel family's clouds: 500 points of a Fibonacci sampling of the
/// unit sphere, radius 0.8 of their spacing, at the origin, 10⁴ from it,
/// and scaled by 3 and rotated; each from its scene file.
pub(super) fn surfel_variants() -> Vec<Variant> {
    let (p, n) = crate::shapes::surfels::sphere_cloud(500);
    let r = 0.8 * crate::shapes::surfels::sphere_spacing(500);
    let list = |v: &[Vec3]| {
        v.iter()
            .map(|x| format!("{:e} {:e} {:e}", x.x, x.y, x.z))
            .collect::<Vec<_>>()
            .join(" ")
    };
    let shape = format!(
        "Shape \"surfels\" \"point P\" [ {} ] \"normal N\" [ {} ] \"float radius\" [ {r:e} ]",
        list(&p),
        list(&n)
    );
    [
        ("surfels, unit sphere", ""),
        ("surfels, 1e4 from the origin", "Translate 1e4 -3e3 2e3\n"),
        (
            "surfels, scaled by 3 and rotated",
            "Rotate 30 1 2 3\nScale 3 3 3\n",
        ),
    ]
    .into_iter()
    .filter_map(|(what, transform)| {
        let scene =
            format!("# ulpray catalog shape: {what}\nWorldBegin\n{transform}{shape}\nWorldEnd\n");
        let s = crate::scene::parse_source(&scene, what, std::path::Path::new(".")).ok()?;
        Some(Variant {
            shape: s.primitives.first()?.shape.clone(),
            scene,
            size: 1.0,
            m: DMat4::IDENTITY,
        })
    })
    .collect()
}

/// A ray at a cloud: by thirds, from outside into its sphere, from its
/// centre, or at a point on a random disc's rim from any direction.
pub(super) fn surfel_ray(var: &Variant, rng: &mut Rng) -> Option<Ray> {
    let s = match var.shape.kind() {
        ShapeKind::Surfels(s) => s,
        ShapeKind::Quadric(_)
        | ShapeKind::Refined(_)
        | ShapeKind::Csg(_)
        | ShapeKind::Instance(_) => return None,
    };
    let d = s.data();
    let b = var.shape.world_bound();
    let (c, size) = (
        b.centroid().as_dvec3(),
        b.diagonal().as_dvec3().length() * 0.5,
    );
    let (o, target) = match (rng.unit() * 3.0) as usize {
        0 => {
            let o = c + rng.direction() * size * rng.range(3.0, 6.0);
            (o, c + rng.direction() * size * 0.5)
        }
        1 => (c, c + rng.direction()),
        _ => {
            let i = (rng.unit() * d.len() as f64) as usize % d.len();
            let (t, u) = crate::geometry::coordinate_system(d.n[i]);
            let a = rng.range(0.0, 2.0 * PI);
            let rim = d.p[i].as_dvec3()
                + (t.as_dvec3() * a.cos() + u.as_dvec3() * a.sin()) * f64::from(d.radius(i));
            (rim + rng.direction() * size * 3.0, rim)
        }
    };
    ray32(o, target - o)
}

/// The fractal family's shapes: each from its scene file, so that the
/// variant's scene is exactly its shape.
pub(super) fn fractals() -> Vec<Variant> {
    let specs: [(&str, &str, DMat4); 4] = [
        ("Menger sponge, depth 2", "", DMat4::IDENTITY),
        (
            "Menger sponge, depth 3, rotated",
            "Rotate 30 1 2 3\n",
            build::rotate(30.0, DVec3::new(1.0, 2.0, 3.0)).unwrap_or(DMat4::IDENTITY),
        ),
        (
            "Menger sponge, depth 2, 1e4 from the origin",
            "Translate 1e4 -3e3 2e3\n",
            build::translate(DVec3::new(1e4, -3e3, 2e3)),
        ),
        (
            "fractal terrain, 5 levels",
            "Scale 4 4 1\n",
            build::scale(DVec3::new(4.0, 4.0, 1.0)),
        ),
    ];
    specs
        .into_iter()
        .filter_map(|(what, transform, m)| {
            let shape = if what.starts_with("fractal terrain") {
                "\"fractalterrain\" \"integer levels\" [ 5 ] \"integer seed\" [ 11 ] \"float amplitude\" [ 0.3 ]"
            } else if what.contains("depth 3") {
                "\"menger\" \"integer depth\" [ 3 ]"
            } else {
                "\"menger\" \"integer depth\" [ 2 ]"
            };
            let scene = format!(
                "# ulpray catalog shape: {what}\nWorldBegin\n{transform}Shape {shape}\nWorldEnd\n"
            );
            let s = crate::scene::parse_source(&scene, what, std::path::Path::new(".")).ok()?;
            Some(Variant {
                shape: s.primitives.first()?.shape.clone(),
                scene,
                size: 1.0,
                m,
            })
        })
        .collect()
}

/// A ray at a seam of a Menger sponge: at a point on one of a face
/// triangle's two cube edges (not its diagonal, the longest edge), or at a
/// corner, from any direction 3 to 8 sizes away.
fn seam_ray(var: &Variant, rng: &mut Rng) -> Option<Ray> {
    match var.shape.kind() {
        ShapeKind::Refined(RefinedRef::FractalTerrain(_)) => return terrain_ray(var, rng),
        // a sponge, or any shape refined into a mesh: its triangles' edges
        ShapeKind::Refined(
            RefinedRef::Menger(_)
            | RefinedRef::TriangleMesh(_)
            | RefinedRef::Heightfield(_)
            | RefinedRef::Nurbs(_)
            | RefinedRef::LoopSubdiv(_)
            | RefinedRef::CatmullClark(_),
        )
        | ShapeKind::Quadric(_)
        | ShapeKind::Surfels(_)
        | ShapeKind::Csg(_)
        | ShapeKind::Instance(_) => {}
    }
    let data = var.shape.refine().ok()?;
    let b = var.shape.world_bound();
    let size = (b.diagonal().as_dvec3().length() * 0.5).max(1e-30);
    let tri = data.tris[(rng.unit() * data.tris.len() as f64) as usize % data.tris.len()];
    let v = |k: usize| data.p[tri[k] as usize].as_dvec3();
    let len = |k: usize| (v((k + 1) % 3) - v(k)).length();
    let diagonal = (0..3)
        .max_by(|&a, &b| len(a).total_cmp(&len(b)))
        .unwrap_or(0);
    let k = (diagonal + 1 + (rng.unit() * 2.0) as usize % 2) % 3;
    let target = if rng.unit() < 0.25 {
        v(k)
    } else {
        v(k) + (v((k + 1) % 3) - v(k)) * rng.unit()
    };
    let dist = size * rng.range(3.0, 8.0);
    let (o, d) = aimed(rng, target, dist);
    ray32(o, d)
}

/// A ray at a height field's cell, nearly parallel to the terrain: 0.05° to
/// 2° above the object-space plane, at a point on one of the cell's edges or
/// its diagonal.
fn terrain_ray(var: &Variant, rng: &mut Rng) -> Option<Ray> {
    let data = var.shape.refine().ok()?;
    let tri = data.tris[(rng.unit() * data.tris.len() as f64) as usize % data.tris.len()];
    let v = |k: usize| data.p[tri[k] as usize].as_dvec3();
    let k = (rng.unit() * 3.0) as usize % 3;
    let target = v(k) + (v((k + 1) % 3) - v(k)) * rng.unit();
    let el = rng.range(0.05, 2.0).to_radians();
    let az = rng.range(0.0, 2.0 * PI);
    let local = DVec3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin());
    let dir = var.m.transform_vector3(local).normalize();
    let o = target + dir * rng.range(2.0, 6.0);
    ray32(o, -dir)
}

/// A ray for a triangle family: into the mesh's box, at a point inside one
/// of its triangles, or at an edge or vertex.
pub(super) fn one_mesh(family: Family, var: &Variant, rng: &mut Rng) -> Option<Ray> {
    if family == Family::Terrain {
        return terrain_ray(var, rng);
    }
    if family == Family::FractalSeams {
        return seam_ray(var, rng);
    }
    let data = var.shape.refine().ok()?;
    let b = var.shape.world_bound();
    let size = (b.diagonal().as_dvec3().length() * 0.5).max(1e-30);
    let tri = data.tris[(rng.unit() * data.tris.len() as f64) as usize % data.tris.len()];
    let v = |k: usize| data.p[tri[k] as usize].as_dvec3();
    let target = match family {
        Family::TriRandom | Family::FarMesh | Family::Patch | Family::Subdiv => {
            let (c, e) = (
                b.centroid().as_dvec3(),
                (b.diagonal().as_dvec3() * 0.6).max(DVec3::splat(size * 0.05)),
            );
            c + DVec3::new(
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
            ) * e
        }
        Family::EdgeVertex => {
            let k = (rng.unit() * 3.0) as usize % 3;
            if rng.unit() < 0.25 {
                v(k)
            } else {
                v(k) + (v((k + 1) % 3) - v(k)) * rng.unit()
            }
        }
        _ => {
            // a point inside: uniform barycentrics
            let (mut u, mut w) = (rng.unit(), rng.unit());
            if u + w > 1.0 {
                (u, w) = (1.0 - u, 1.0 - w);
            }
            v(0) * (1.0 - u - w) + v(1) * u + v(2) * w
        }
    };
    let dist = size * rng.range(3.0, 8.0);
    let (o, d) = aimed(rng, target, dist);
    ray32(o, d)
}
