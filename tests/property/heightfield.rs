//! The height field's walk over cells answers what its refined mesh, in a
//! BVH, answers: the same triangle at the same `t` (both test the same
//! world-space triangles; the walk only chooses which), and no miss where the
//! mesh hits. Every triangle method, under transforms from the identity to
//! rotated, scaled and moved far away, for rays that graze the terrain, fall
//! straight down, start far off, and aim at vertices and cell edges.

use std::sync::Arc;

use glam::{DMat4, DVec3, Vec3};
use proptest::prelude::*;
use ulpray::geometry::{build, Ray, Transform};
use ulpray::scene::LazyAggregate;
use ulpray::shapes::Refines;
use ulpray::shapes::{Heightfield, HeightfieldIntersector};
use ulpray::{Method, Shape, ShapeCommon, ShapeId};

/// A grid of 2..=10 by 2..=10 heights: smooth, flat, or with spikes.
fn grid() -> impl Strategy<Value = (usize, usize, Vec<f32>)> {
    (2usize..=10, 2usize..=10, 0u8..3).prop_flat_map(|(nu, nv, style)| {
        let n = nu * nv;
        let heights = match style {
            0 => prop::collection::vec(-0.3f32..0.3, n).boxed(),
            1 => Just(vec![0.25f32; n]).boxed(),
            _ => prop::collection::vec(prop_oneof![Just(0.0f32), -2.0f32..2.0], n).boxed(),
        };
        (Just(nu), Just(nv), heights)
    })
}

/// Placements: the identity, pbrt's houdini terrain transform (rotated,
/// scaled 3 × 3 × 1, centred), a non-uniform scale, and a translation up to
/// 10⁴ away.
fn placement() -> impl Strategy<Value = DMat4> {
    prop_oneof![
        Just(DMat4::IDENTITY),
        Just(
            build::rotate(-90.0, DVec3::Z).unwrap()
                * build::rotate(-90.0, DVec3::Y).unwrap()
                * build::scale(DVec3::new(3.0, 3.0, 1.0))
                * build::translate(DVec3::new(-0.5, -0.5, 0.0))
        ),
        (0.1f64..10.0, 0.1f64..10.0, 0.01f64..5.0)
            .prop_map(|(a, b, c)| build::scale(DVec3::new(a, b, c))),
        (prop::array::uniform3(-1.0e4f64..1.0e4), -180.0f64..180.0).prop_map(|(t, a)| {
            build::translate(DVec3::from(t)) * build::rotate(a, DVec3::new(1.0, 2.0, 3.0)).unwrap()
        }),
    ]
}

/// An object-space ray, by case.
#[derive(Clone, Copy, Debug)]
enum Case {
    /// From anywhere within a few units, aimed at a point above the grid.
    Random,
    /// Nearly horizontal, skimming the terrain at its own height.
    Grazing,
    /// Straight down (or up), parallel to the height axis.
    AxisParallel,
    /// From 10³ to 10⁵ units away.
    FarOrigin,
    /// At a vertex or a point on a cell's edge or diagonal.
    AtVertex,
}

fn case() -> impl Strategy<Value = Case> {
    prop::sample::select(vec![
        Case::Random,
        Case::Grazing,
        Case::AxisParallel,
        Case::FarOrigin,
        Case::AtVertex,
    ])
}

/// The object-space ray of a case, from uniform numbers in [0, 1).
fn object_ray(c: Case, nu: usize, nv: usize, z: &[f32], u: [f64; 6]) -> (DVec3, DVec3) {
    let (hx, hy) = ((nu - 1) as f64, (nv - 1) as f64);
    let s = |k: usize| 2.0 * u[k] - 1.0;
    match c {
        Case::Random => {
            let o = DVec3::new(3.0 * s(0), 3.0 * s(1), 3.0 * s(2));
            let t = DVec3::new(u[3], u[4], 0.5 * s(5));
            (o, t - o)
        }
        Case::Grazing => {
            let x = (u[0] * hx).floor() as usize;
            let y = (u[1] * hy).floor() as usize;
            let h = z[x.min(nu - 1) + y.min(nv - 1) * nu] as f64;
            let o = DVec3::new(-1.0, u[2], h + 1e-3 * s(3));
            (o, DVec3::new(1.0, 0.2 * s(4), 1e-3 * s(5)))
        }
        Case::AxisParallel => {
            let o = DVec3::new(u[0], u[1], if u[2] < 0.5 { 5.0 } else { -5.0 });
            (o, DVec3::new(0.0, 0.0, -o.z))
        }
        Case::FarOrigin => {
            let dir = DVec3::new(s(0), s(1), s(2)).normalize_or(DVec3::Z);
            let o = DVec3::new(0.5, 0.5, 0.0) + dir * 10f64.powf(3.0 + 2.0 * u[3]);
            let t = DVec3::new(u[4], u[5], 0.0);
            (o, t - o)
        }
        Case::AtVertex => {
            let x = ((u[0] * nu as f64) as usize).min(nu - 1);
            let y = ((u[1] * nv as f64) as usize).min(nv - 1);
            let v = DVec3::new(x as f64 / hx, y as f64 / hy, z[x + y * nu] as f64);
            // a vertex, or a point along the edge to the right or the diagonal
            let w = match (u[2] * 3.0) as usize {
                0 => v,
                1 => v + DVec3::new(u[3] / hx, 0.0, 0.0),
                _ => v + DVec3::new(u[3] / hx, u[3] / hy, 0.0),
            };
            let o = w + DVec3::new(s(4), s(5), 2.0);
            (o, w - o)
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(5000))]

    #[test]
    fn cells_walk_finds_what_the_mesh_finds(
        (nu, nv, z) in grid(),
        m in placement(),
        c in case(),
        u in prop::array::uniform6(0.0f64..1.0),
        method in prop::sample::select(Method::TRIANGLE.to_vec()),
    ) {
        let t = Transform::from_f64(m).unwrap();
        let common = ShapeCommon::new(t, false, ShapeId(1));
        let hf = Arc::new(
            Heightfield::new(nu, nv, z.clone(), common, HeightfieldIntersector::Cells).unwrap(),
        );
        let mesh = LazyAggregate::new(hf.clone());
        let (o, d) = object_ray(c, nu, nv, &z, u);
        let (o, d) = (m.transform_point3(o), m.transform_vector3(d));
        let ray = Ray::new(o.as_vec3(), d.as_vec3());
        prop_assume!(ray.d != Vec3::ZERO && ray.o.is_finite() && ray.d.is_finite());
        let a = hf.intersect(&ray, method);
        let b = mesh.intersect(&ray, method);
        let (ka, kb) = (a.map(|h| (h.t, h.dg.prim)), b.map(|h| (h.t, h.dg.prim)));
        if ka != kb && !matches!(method, Method::Watertight | Method::Certified) {
            // A test that is not watertight can return a point outside its
            // own triangle's box (its t off, near a vertex); the BVH's boxes
            // are conservative for the triangles, not for such points, so
            // there the two paths may differ. The nearer answer must be one.
            let data = hf.refine().unwrap();
            let near = match (a, b) {
                (Some(x), Some(y)) => if x.t < y.t { x } else { y },
                (Some(x), None) | (None, Some(x)) => x,
                (None, None) => unreachable!(),
            };
            let k = data.file_index.iter().position(|&f| f == near.dg.prim).unwrap();
            let [p0, p1, p2] = data.vertices(k);
            let bx = ulpray::geometry::Bounds3::new(p0, p1).union_point(p2);
            let p = ray.at(near.t);
            prop_assert!(
                !bx.contains(p),
                "case {:?}, method {}: {:?} against {:?}, the point inside its triangle's box",
                c, method, ka, kb
            );
        } else {
            prop_assert_eq!(ka, kb, "case {:?}, method {}", c, method);
            prop_assert_eq!(hf.intersect_p(&ray, method), mesh.intersect_p(&ray, method));
        }
    }
}
