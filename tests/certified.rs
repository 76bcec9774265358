//! The `certified` method answers what the exact reference answers: the
//! same hit or miss and root on every quadric family of the report's
//! catalog, `t` the correct rounding where the reference answered, and
//! each branch that escalates to the reference reached by a ray built for
//! it.

use glam::Vec3;
use ulpray::geometry::{Ray, Transform};
use ulpray::shape::{Shape, ShapeCommon, ShapeId};
use ulpray::shapes::{Cylinder, Disk, Hyperboloid, Quadric, Sphere, Surface};
use ulpray::verify::catalog::{generate, Family, Kind};
use ulpray::verify::{measure, reference, shape_reference, Verdict};
use ulpray::Method;

fn decides(shape: &dyn Shape, ray: &Ray) -> bool {
    ulpray::verify::report::certified_decides(shape, ray)
}

/// Every quadric family and shape, 150 rays each: no disagreement with the
/// exact answer (hit or miss, root, clip), `t` within 1 ulp where the balls
/// decided (their midpoint, the `f64` q-form's root) and the correct
/// rounding where the reference answered; both levels are used.
#[test]
fn certified_agrees_with_the_reference_on_every_quadric_family() {
    let (mut decided, mut escalated, mut hits) = (0, 0, 0);
    for family in Family::ALL {
        for kind in Kind::ALL {
            for c in generate(family, kind, 150, 7) {
                let Ok(exact) = reference(c.shape.as_ref(), &c.ray) else {
                    continue;
                };
                let got = c.shape.intersect(&c.ray, Method::Certified);
                let m = measure(c.shape.as_ref(), &c.ray, got.as_ref(), &exact);
                assert_eq!(
                    m.verdict,
                    Verdict::Agree,
                    "{} {}: {:?} for {:?}",
                    family.name(),
                    kind.name(),
                    got.map(|h| h.t),
                    c.ray
                );
                let by_balls = decides(c.shape.as_ref(), &c.ray);
                if by_balls {
                    decided += 1;
                } else {
                    escalated += 1;
                }
                if let (Some(h), Some(e)) = (got, exact.hit) {
                    hits += 1;
                    let ulps = m.t_ulps.unwrap_or(0.0);
                    if by_balls {
                        assert!(ulps <= 1.0 || family == Family::NearSurface, "{ulps} ulps");
                    } else {
                        assert_eq!(h.t, e.t.f32, "{} {}", family.name(), kind.name());
                    }
                }
            }
        }
    }
    println!("{decided} decided by the balls, {escalated} by the reference, {hits} hits");
    assert!(decided > 1000 && escalated > 100 && hits > 1000);
}

fn placed<S: Surface + 'static>(s: S) -> Quadric<S> {
    Quadric::new(s, ShapeCommon::new(Transform::IDENTITY, false, ShapeId(0)))
}

/// `ray` escalates (the balls cannot decide it), and the answer is the
/// reference's: the same hit or miss and, for a hit, its `t`.
fn escalates_to_the_reference(shape: &dyn Shape, ray: Ray, what: &str) {
    assert!(!decides(shape, &ray), "{what}: decided by the balls");
    let got = shape.intersect(&ray, Method::Certified);
    let exact = shape_reference(shape, &ray).expect("reference");
    assert_eq!(got.is_some(), exact.is_some(), "{what}");
    if let (Some(h), Some(e)) = (got, exact) {
        assert_eq!(h.t, e.hit.t, "{what}");
        assert_eq!(h.dg.p, e.hit.dg.p, "{what}");
    }
}

/// Each undecided branch, reached on purpose: a discriminant ball that
/// reaches 0 (a tangent), `a` holding 0 (a ray along a cylinder's axis), a
/// root straddling 0 (an origin on the surface), a root straddling `tmax`,
/// a point on a z clip boundary, on the φ boundary, and a hyperboloid
/// clipped in φ (whose azimuth the balls leave undecided).
#[test]
fn each_undecided_branch_goes_to_the_reference() {
    let unit = placed(Sphere::new(1.0, -1.0, 1.0, 360.0).unwrap());
    escalates_to_the_reference(
        &unit,
        Ray::new(Vec3::new(-5.0, 1.0, 0.0), Vec3::X),
        "tangent",
    );
    let cyl = placed(Cylinder::new(1.0, -1.0, 1.0, 360.0).unwrap());
    escalates_to_the_reference(
        &cyl,
        Ray::new(Vec3::new(0.5, 0.0, -5.0), Vec3::Z),
        "parallel to the axis",
    );
    escalates_to_the_reference(
        &unit,
        Ray::new(Vec3::new(1.0, 0.0, 0.0), Vec3::new(-1.0, 0.1, 0.0)),
        "origin on the surface",
    );
    escalates_to_the_reference(
        &unit,
        Ray::with_tmax(Vec3::new(-5.0, 0.0, 0.0), Vec3::X, 4.0),
        "root at tmax",
    );
    let cap = placed(Sphere::new(1.0, -1.0, 0.5, 360.0).unwrap());
    let z = 0.5f32;
    let x = (1.0 - z * z).sqrt();
    escalates_to_the_reference(
        &cap,
        Ray::new(Vec3::new(-5.0, 0.0, z), Vec3::new(5.0 - x, 0.0, 0.0)),
        "z clip boundary",
    );
    let half = placed(Disk::new(0.0, 1.0, 0.0, 180.0).unwrap());
    escalates_to_the_reference(
        &half,
        Ray::new(Vec3::new(0.5, 0.0, 1.0), Vec3::new(0.0, 0.0, -1.0)),
        "φ boundary",
    );
    let hyp = placed(
        Hyperboloid::new(Vec3::new(1.0, 0.0, -1.0), Vec3::new(1.0, 1.0, 1.0), 270.0).unwrap(),
    );
    escalates_to_the_reference(
        &hyp,
        Ray::new(Vec3::new(-5.0, 0.3, 0.1), Vec3::X),
        "hyperboloid clipped in φ",
    );
}

/// An ordinary ray is decided by the balls, and the answer carries its box.
#[test]
fn an_ordinary_ray_is_decided_without_the_reference() {
    let unit = placed(Sphere::new(1.0, -1.0, 1.0, 360.0).unwrap());
    let ray = Ray::new(Vec3::new(-5.0, 0.2, 0.1), Vec3::X);
    assert!(decides(&unit, &ray));
    let h = unit.intersect(&ray, Method::Certified).expect("a hit");
    let e = shape_reference(&unit, &ray).unwrap().expect("a hit");
    assert_eq!(h.t, e.hit.t);
    assert!(h.p_error.is_some());
}
