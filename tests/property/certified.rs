//! `certified` equals `--method reference` on random rays, one property per
//! quadric kind: the same hit or miss, `t` correctly rounded and the point
//! within 2 ulps;
//! and on triangle meshes: the same hit or miss, the same triangle, `t` and
//! the point correctly rounded.

use glam::Vec3;
use proptest::prelude::*;
use ulpray::geometry::{Ray, Transform};
use ulpray::shape::{Shape, ShapeCommon, ShapeId};
use ulpray::shapes::Refines;
use ulpray::shapes::{Cone, Cylinder, Disk, Hyperboloid, Paraboloid, Quadric, Sphere, Surface};
use ulpray::verify::shape_reference;
use ulpray::Method;

fn placed<S: Surface + 'static>(s: S) -> Box<dyn Shape> {
    Box::new(Quadric::new(
        s,
        ShapeCommon::new(Transform::IDENTITY, false, ShapeId(0)),
    ))
}

/// Rays from a box around the shapes, aimed at a point near them.
fn rays() -> impl Strategy<Value = Ray> {
    (
        prop::array::uniform3(-4.0f32..4.0),
        prop::array::uniform3(-1.5f32..1.5),
    )
        .prop_filter_map("degenerate direction", |(o, t)| {
            let (o, t) = (Vec3::from(o), Vec3::from(t));
            let d = t - o;
            (d.length() > 1e-3).then(|| Ray::new(o, d))
        })
}

fn agrees(shape: &dyn Shape, ray: &Ray) -> Result<(), TestCaseError> {
    let got = shape.intersect(ray, Method::Certified);
    let Ok(exact) = shape_reference(shape, ray) else {
        return Ok(());
    };
    prop_assert_eq!(got.is_some(), exact.is_some(), "{:?}", ray);
    if let (Some(h), Some(e)) = (got, exact) {
        let ulp = |x: f32| (ulpray::numeric::next_up(x.abs()) - x.abs()).max(f32::MIN_POSITIVE);
        prop_assert_eq!(h.t, e.hit.t, "t");
        for i in 0..3 {
            let (a, b) = (h.dg.p[i], e.hit.dg.p[i]);
            prop_assert!(
                (a - b).abs() <= 2.0 * ulp(b) + 1e-30,
                "p {} vs {}",
                h.dg.p,
                e.hit.dg.p
            );
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    #[test]
    fn certified_is_the_reference_on_spheres(r in rays(), partial in any::<bool>()) {
        let s = if partial { Sphere::new(1.0, -0.6, 0.8, 250.0) } else { Sphere::new(1.0, -1.0, 1.0, 360.0) };
        agrees(placed(s.unwrap()).as_ref(), &r)?;
    }

    #[test]
    fn certified_is_the_reference_on_cylinders(r in rays(), partial in any::<bool>()) {
        let phimax = if partial { 250.0 } else { 360.0 };
        agrees(placed(Cylinder::new(1.0, -1.0, 1.0, phimax).unwrap()).as_ref(), &r)?;
    }

    #[test]
    fn certified_is_the_reference_on_disks(r in rays(), partial in any::<bool>()) {
        let phimax = if partial { 250.0 } else { 360.0 };
        agrees(placed(Disk::new(0.25, 1.0, 0.3, phimax).unwrap()).as_ref(), &r)?;
    }

    #[test]
    fn certified_is_the_reference_on_cones(r in rays(), partial in any::<bool>()) {
        let phimax = if partial { 250.0 } else { 360.0 };
        agrees(placed(Cone::new(1.5, 1.0, phimax).unwrap()).as_ref(), &r)?;
    }

    #[test]
    fn certified_is_the_reference_on_paraboloids(r in rays(), partial in any::<bool>()) {
        let phimax = if partial { 250.0 } else { 360.0 };
        agrees(placed(Paraboloid::new(1.0, 0.0, 1.5, phimax).unwrap()).as_ref(), &r)?;
    }

    #[test]
    fn certified_is_the_reference_on_hyperboloids(r in rays(), partial in any::<bool>()) {
        let phimax = if partial { 250.0 } else { 360.0 };
        let h = Hyperboloid::new(Vec3::new(1.0, -0.5, -1.0), Vec3::new(0.6, 1.0, 1.0), phimax);
        agrees(placed(h.unwrap()).as_ref(), &r)?;
    }
}

/// Two triangles sharing an edge (a random quadrilateral split along a
/// diagonal, at a random scale and offset), and a ray from a random origin
/// at a point of the quad: a random one, or one on the shared edge (its
/// midpoint, or a vertex, as `f32` rounds them).
fn quad_case() -> impl Strategy<Value = ([Vec3; 4], Ray)> {
    (
        prop::array::uniform4(prop::array::uniform3(-1.0f32..1.0)),
        -3i32..4,
        prop::array::uniform3(-1e3f32..1e3),
        prop::array::uniform3(-6.0f32..6.0),
        0usize..4,
        (0.0f32..1.0, 0.0f32..1.0),
    )
        .prop_filter_map("degenerate", |(q, k, off, o, aim, (s, t))| {
            let scale = 10f32.powi(k * 2);
            let off = Vec3::from(off) * if k > 0 { scale } else { 1.0 };
            let p = q.map(|v| Vec3::from(v) * scale + off);
            let target = match aim {
                0 => p[0] * (1.0 - s) + p[1] * (s * (1.0 - t)) + p[2] * (s * t),
                1 => p[0] + (p[2] - p[0]) * 0.5,
                2 => p[2],
                _ => p[0] * (1.0 - s) + p[2] * s,
            };
            let o = Vec3::from(o) * scale + off;
            let d = target - o;
            (d.length() > 1e-6 * scale && d.is_finite()).then(|| (p, Ray::new(o, d)))
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(600))]

    #[test]
    fn certified_is_the_reference_on_triangle_meshes((p, ray) in quad_case()) {
        use ulpray::shapes::{MeshInput, TriangleMesh};
        let input = MeshInput {
            indices: vec![0, 1, 2, 0, 2, 3],
            p: p.to_vec(),
            ..MeshInput::default()
        };
        let Ok(mesh) = TriangleMesh::new(input, Transform::IDENTITY, false, ShapeId(0)) else {
            return Ok(());
        };
        let data = mesh.refine().unwrap();
        let exact = ulpray::verify::mesh_reference_f32(&data, &ray).unwrap();
        let got = mesh.intersect(&ray, Method::Certified);
        prop_assert_eq!(got.is_some(), exact.is_some(), "{:?}", ray);
        if let (Some(h), Some(e)) = (got, exact) {
            prop_assert_eq!(h.dg.prim, e.hit.dg.prim);
            prop_assert_eq!(h.t, e.hit.t);
            prop_assert_eq!(h.dg.p, e.hit.dg.p);
        }
        prop_assert_eq!(mesh.intersect_p(&ray, Method::Certified), got.is_some());
    }
}
