//! Unit tests of triangles and meshes: each method on hand-derived hits and
//! misses, shared edges, validation, alpha, orientation, uv and shading.

use glam::{DVec3, Vec2, Vec3};

use super::{MeshInput, TriangleMesh};
use crate::geometry::{build, Ray, Transform};
use crate::method::Method;
use crate::shape::ShapeId;

fn mesh(p: &[[f32; 3]], idx: &[i64]) -> MeshInput {
    MeshInput {
        indices: idx.to_vec(),
        p: p.iter().map(|&v| Vec3::from(v)).collect(),
        alpha: 1.0,
        shadow_alpha: 1.0,
        ..MeshInput::default()
    }
}

fn unit() -> MeshInput {
    mesh(
        &[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        &[0, 1, 2],
    )
}

fn place(m: MeshInput) -> TriangleMesh {
    TriangleMesh::new(m, Transform::IDENTITY, false, ShapeId(1)).unwrap()
}

#[test]
fn every_method_finds_a_known_hit_and_miss() {
    let tri = place(unit()).triangles().remove(0);
    let r = Ray::new(Vec3::new(0.25, 0.25, 1.0), Vec3::new(0.0, 0.0, -1.0));
    for m in Method::TRIANGLE {
        let h = tri.intersect(&r, m).unwrap_or_else(|| panic!("{m} missed"));
        assert!((h.t - 1.0).abs() < 1e-6, "{m}: t {}", h.t);
        let b = h.barycentric.unwrap();
        assert!(
            (b[0] - 0.5).abs() < 1e-6 && (b[1] - 0.25).abs() < 1e-6 && (b[2] - 0.25).abs() < 1e-6,
            "{m}: {b:?}"
        );
        assert!((h.dg.p - Vec3::new(0.25, 0.25, 0.0)).length() < 1e-6);
        assert_eq!(h.dg.prim, 0);
        // outside, parallel, behind, beyond tmax
        assert!(
            tri.intersect(
                &Ray::new(Vec3::new(0.75, 0.75, 1.0), Vec3::new(0.0, 0.0, -1.0)),
                m
            )
            .is_none(),
            "{m}"
        );
        assert!(
            tri.intersect(
                &Ray::new(Vec3::new(-1.0, 0.2, 0.0), Vec3::new(1.0, 0.0, 0.0)),
                m
            )
            .is_none(),
            "{m}"
        );
        assert!(
            tri.intersect(
                &Ray::new(Vec3::new(0.25, 0.25, 1.0), Vec3::new(0.0, 0.0, 1.0)),
                m
            )
            .is_none(),
            "{m}"
        );
        assert!(
            tri.intersect(&Ray::with_tmax(r.o, r.d, 0.5), m).is_none(),
            "{m}"
        );
        assert!(tri.intersect_p(&r, m));
    }
}

#[test]
fn the_watertight_test_leaves_no_crack_on_a_shared_edge() {
    // two triangles sharing the edge (1,0,0)-(0,1,0); rays through points of
    // that edge, from many directions
    let m = place(mesh(
        &[
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [1.0, 1.0, 0.0],
        ],
        &[0, 1, 2, 1, 3, 2],
    ));
    let tris = m.triangles();
    let mut misses = 0;
    for i in 0..2000 {
        let f = (i as f32 + 0.5) / 2000.0;
        let target = Vec3::new(1.0 - f, f, 0.0);
        let o = Vec3::new(
            (i as f32 * 0.37).sin() * 3.0,
            (i as f32 * 0.71).cos() * 3.0,
            2.0 + (i % 7) as f32,
        );
        let r = Ray::new(o, target - o);
        if !tris.iter().any(|t| t.intersect_p(&r, Method::Watertight)) {
            misses += 1;
        }
    }
    assert_eq!(misses, 0);
}

#[test]
fn bad_meshes_are_errors_and_degenerate_triangles_are_listed() {
    let bad = |m: MeshInput| TriangleMesh::new(m, Transform::IDENTITY, false, ShapeId(1)).is_err();
    assert!(bad(mesh(
        &[[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        &[0, 1, 3]
    )));
    assert!(bad(mesh(
        &[[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        &[0, 1, -1]
    )));
    assert!(bad(mesh(
        &[[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        &[0, 1]
    )));
    let mut n = unit();
    n.n = Some(vec![Vec3::Z; 2]);
    assert!(bad(n));
    let mut uv = unit();
    uv.uv = Some(vec![Vec2::ZERO; 4]);
    assert!(bad(uv));
    assert!(bad(mesh(
        &[[f32::NAN, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        &[0, 1, 2]
    )));
    // a zero-area triangle is skipped and listed; the others keep their file index
    let m = place(mesh(
        &[[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [2.0, 0.0, 0.0]],
        &[0, 1, 3, 0, 1, 2],
    ));
    assert_eq!(m.degenerate, vec![0]);
    let t = m.triangles();
    assert_eq!(t.len(), 1);
    assert_eq!(t[0].file_index(), 1);
    let h = t[0]
        .intersect(
            &Ray::new(Vec3::new(0.2, 0.2, 1.0), -Vec3::Z),
            Method::Watertight,
        )
        .unwrap();
    assert_eq!(h.dg.prim, 1);
}

#[test]
fn constant_alpha_zero_hides_the_mesh() {
    let r = Ray::new(Vec3::new(0.25, 0.25, 1.0), -Vec3::Z);
    let mut a = unit();
    a.alpha = 0.0;
    let t = place(a).triangles().remove(0);
    assert!(t.intersect(&r, Method::Watertight).is_none());
    assert!(t.intersect_p(&r, Method::Watertight));
    let mut s = unit();
    s.shadow_alpha = 0.0;
    let t = place(s).triangles().remove(0);
    assert!(t.intersect(&r, Method::Watertight).is_some());
    assert!(!t.intersect_p(&r, Method::Watertight));
}

#[test]
fn orientation_uv_and_shading() {
    let r = Ray::new(Vec3::new(0.25, 0.25, 1.0), -Vec3::Z);
    let t = place(unit()).triangles().remove(0);
    let h = t.intersect(&r, Method::Watertight).unwrap();
    // n = normalize(dp02 × dp12) = normalize((0,0,0)-(0,1,0)) × ((1,0,0)-(0,1,0)) = +z
    assert!((h.dg.n - Vec3::Z).length() < 1e-6, "{:?}", h.dg.n);
    // default uvs (0,0), (1,0), (1,1): u = b1 + b2, v = b2
    assert!((h.dg.u - 0.5).abs() < 1e-6 && (h.dg.v - 0.25).abs() < 1e-6);
    assert!(h.dg.dpdu.cross(h.dg.dpdv).dot(h.dg.n).abs() > 0.0);
    // ReverseOrientation flips, and so does a mirror; both cancel
    let ro = TriangleMesh::new(unit(), Transform::IDENTITY, true, ShapeId(1))
        .unwrap()
        .triangles()
        .remove(0);
    assert!((ro.intersect(&r, Method::Watertight).unwrap().dg.n + Vec3::Z).length() < 1e-6);
    let mirror = Transform::from_f64(build::scale(DVec3::new(-1.0, 1.0, 1.0))).unwrap();
    let both = TriangleMesh::new(unit(), mirror, true, ShapeId(1))
        .unwrap()
        .triangles()
        .remove(0);
    let rm = Ray::new(Vec3::new(-0.25, 0.25, 1.0), -Vec3::Z);
    let nb = both.intersect(&rm, Method::Watertight).unwrap().dg.n;
    // mirrored in x, the cross product flips to -z; the two flips restore it
    assert!((nb + Vec3::Z).length() < 1e-6, "{nb:?}");
    // with per-vertex N the geometric normal faces it, and shading interpolates it
    let mut n = unit();
    n.n = Some(vec![
        Vec3::new(0.0, 0.0, -1.0),
        Vec3::new(0.6, 0.0, -0.8),
        Vec3::new(0.0, 0.0, -1.0),
    ]);
    let tn = place(n).triangles().remove(0);
    let h = tn.intersect(&r, Method::Watertight).unwrap();
    assert!((h.dg.n + Vec3::Z).length() < 1e-6);
    let s = tn.shading_geometry(&Transform::IDENTITY, &h.dg);
    let expect = (Vec3::new(0.0, 0.0, -1.0) * 0.75 + Vec3::new(0.6, 0.0, -0.8) * 0.25).normalize();
    assert!((s.n - expect).length() < 1e-5, "{:?}", s.n);
    assert!(s.dpdu.dot(s.n).abs() < 1e-5 && s.dpdv.dot(s.n).abs() < 1e-5);
    // degenerate uvs: a frame about the normal
    let mut d = unit();
    d.uv = Some(vec![Vec2::ZERO; 3]);
    let h = place(d)
        .triangles()
        .remove(0)
        .intersect(&r, Method::Watertight)
        .unwrap();
    assert!(h.dg.dpdu.length() > 0.0 && h.dg.dpdu.dot(h.dg.n).abs() < 1e-6);
}
