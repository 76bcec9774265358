//! Unit tests of the six quadrics: hand-derived hits and misses, each clipping
//! rule, the second-root rule, orientation, areas, and the differential geometry.

use glam::{DVec3, Vec3};

use super::*;
use crate::geometry::{build, Ray, Transform};
use crate::method::Method;
use crate::shape::{Shape, ShapeCommon, ShapeId};

fn place<S: Surface>(s: S) -> Quadric<S> {
    Quadric::new(s, ShapeCommon::new(Transform::IDENTITY, false, ShapeId(1)))
}

fn place_with<S: Surface>(s: S, m: glam::DMat4, reverse: bool) -> Quadric<S> {
    Quadric::new(
        s,
        ShapeCommon::new(Transform::from_f64(m).unwrap(), reverse, ShapeId(1)),
    )
}

fn ray(o: [f32; 3], d: [f32; 3]) -> Ray {
    Ray::new(Vec3::from(o), Vec3::from(d))
}

const METHODS: [Method; 8] = Method::QUADRIC;

/// Checks `t`, `p` and `n` of a hit for every method.
fn assert_hit(s: &dyn Shape, r: Ray, t: f32, p: [f32; 3], n: [f32; 3]) {
    for m in METHODS {
        let h = s
            .intersect(&r, m)
            .unwrap_or_else(|| panic!("{} {m}: expected a hit for {r:?}", s.name()));
        assert!(
            (h.t - t).abs() <= 1e-5 * t.abs().max(1.0),
            "{} {m}: t {} != {t}",
            s.name(),
            h.t
        );
        assert!(
            (h.dg.p - Vec3::from(p)).length() < 1e-5,
            "{} {m}: p {:?}",
            s.name(),
            h.dg.p
        );
        let n = Vec3::from(n).normalize();
        assert!(
            (h.dg.n - n).length() < 1e-5,
            "{} {m}: n {:?} != {n:?}",
            s.name(),
            h.dg.n
        );
        assert!(
            s.intersect_p(&r, m),
            "{} {m}: intersect_p disagrees",
            s.name()
        );
    }
}

fn assert_miss(s: &dyn Shape, r: Ray) {
    for m in METHODS {
        assert!(
            s.intersect(&r, m).is_none(),
            "{} {m}: expected a miss for {r:?}",
            s.name()
        );
        assert!(
            !s.intersect_p(&r, m),
            "{} {m}: intersect_p disagrees",
            s.name()
        );
    }
}

#[test]
fn sphere_hits_misses_and_clipping() {
    let s = place(Sphere::new(1.0, -1.0, 1.0, 360.0).unwrap());
    assert_hit(
        &s,
        ray([0.0, 0.0, -5.0], [0.0, 0.0, 1.0]),
        4.0,
        [0.0, 0.0, -1.0],
        [0.0, 0.0, -1.0],
    );
    let z = -(0.75f32).sqrt();
    assert_hit(
        &s,
        ray([0.5, 0.0, -5.0], [0.0, 0.0, 1.0]),
        5.0 + z,
        [0.5, 0.0, z],
        [0.5, 0.0, z],
    );
    // the direction is not normalized: t is in units of |d|
    assert_hit(
        &s,
        ray([0.0, 0.0, -5.0], [0.0, 0.0, 2.0]),
        2.0,
        [0.0, 0.0, -1.0],
        [0.0, 0.0, -1.0],
    );
    // from inside: the near root is behind the origin
    assert_hit(
        &s,
        ray([0.0, 0.0, 0.0], [1.0, 0.0, 0.0]),
        1.0,
        [1.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
    );
    assert_miss(&s, ray([1.5, 0.0, -5.0], [0.0, 0.0, 1.0]));
    assert_miss(&s, ray([0.0, 0.0, -5.0], [0.0, 0.0, -1.0]));
    assert_miss(&s, Ray::with_tmax(Vec3::new(0.0, 0.0, -5.0), Vec3::Z, 3.9));
    // zmax clips the near root at z = 1: the far root at z = -1 is taken
    let c = place(Sphere::new(1.0, -1.0, 0.5, 360.0).unwrap());
    assert_hit(
        &c,
        ray([0.0, 0.0, 5.0], [0.0, 0.0, -1.0]),
        6.0,
        [0.0, 0.0, -1.0],
        [0.0, 0.0, -1.0],
    );
    // zmin clips
    let c = place(Sphere::new(1.0, 0.2, 1.0, 360.0).unwrap());
    assert_hit(
        &c,
        ray([0.0, 0.0, -5.0], [0.0, 0.0, 1.0]),
        6.0,
        [0.0, 0.0, 1.0],
        [0.0, 0.0, 1.0],
    );
    assert_miss(&c, ray([-5.0, 0.0, 0.0], [1.0, 0.0, 0.0]));
    // phimax = 180 keeps y >= 0: the near root at phi = 270 falls through
    let h = place(Sphere::new(1.0, -1.0, 1.0, 180.0).unwrap());
    assert_hit(
        &h,
        ray([0.0, -5.0, 0.0], [0.0, 1.0, 0.0]),
        6.0,
        [0.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
    );
}

#[test]
fn cylinder_hits_misses_and_clipping() {
    let s = place(Cylinder::new(1.0, -1.0, 1.0, 360.0).unwrap());
    assert_hit(
        &s,
        ray([-5.0, 0.0, 0.0], [1.0, 0.0, 0.0]),
        4.0,
        [-1.0, 0.0, 0.0],
        [-1.0, 0.0, 0.0],
    );
    let h = s
        .intersect(&ray([-5.0, 0.0, 0.0], [1.0, 0.0, 0.0]), Method::QForm)
        .unwrap();
    assert!((h.dg.u - 0.5).abs() < 1e-6 && (h.dg.v - 0.5).abs() < 1e-6);
    // parallel to the axis (a = 0): no crossing, inside, outside or on the surface
    assert_miss(&s, ray([0.5, 0.0, -5.0], [0.0, 0.0, 1.0]));
    assert_miss(&s, ray([1.0, 0.0, -5.0], [0.0, 0.0, 1.0]));
    assert_miss(&s, ray([3.0, 0.0, -5.0], [0.0, 0.0, 1.0]));
    // above zmax, then the far wall
    let c = place(Cylinder::new(1.0, 0.0, 1.0, 360.0).unwrap());
    assert_hit(
        &c,
        ray([-3.0, 0.0, 2.2], [2.0, 0.0, -1.0]),
        2.0,
        [1.0, 0.0, 0.2],
        [1.0, 0.0, 0.0],
    );
    // both roots outside z: miss
    assert_miss(&c, ray([-3.0, 0.0, 3.5], [1.0, 0.0, -1.0]));
    let p = place(Cylinder::new(1.0, -1.0, 1.0, 180.0).unwrap());
    assert_hit(
        &p,
        ray([0.0, -5.0, 0.0], [0.0, 1.0, 0.0]),
        6.0,
        [0.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
    );
}

#[test]
fn disk_hits_misses_and_clipping() {
    let s = place(Disk::new(0.0, 1.0, 0.0, 360.0).unwrap());
    assert_hit(
        &s,
        ray([0.5, 0.0, 5.0], [0.0, 0.0, -1.0]),
        5.0,
        [0.5, 0.0, 0.0],
        [0.0, 0.0, 1.0],
    );
    // the centre, where dpdu = 0: the limit normal
    assert_hit(
        &s,
        ray([0.0, 0.0, 5.0], [0.0, 0.0, -1.0]),
        5.0,
        [0.0, 0.0, 0.0],
        [0.0, 0.0, 1.0],
    );
    let h = s
        .intersect(&ray([0.5, 0.0, 5.0], [0.0, 0.0, -1.0]), Method::QForm)
        .unwrap();
    assert!((h.dg.v - 0.5).abs() < 1e-6 && h.dg.u == 0.0);
    assert_miss(&s, ray([0.5, 0.0, 5.0], [1.0, 0.0, 0.0]));
    assert_miss(&s, ray([1.5, 0.0, 5.0], [0.0, 0.0, -1.0]));
    let up = place(Disk::new(2.0, 1.0, 0.5, 90.0).unwrap());
    assert_miss(&up, ray([0.25, 0.0, 5.0], [0.0, 0.0, -1.0])); // inside innerradius
    assert_miss(&up, ray([-0.7, 0.0, 5.0], [0.0, 0.0, -1.0])); // phi = 180 > 90
    assert_hit(
        &up,
        ray([0.5, 0.5, 5.0], [0.0, 0.0, -1.0]),
        3.0,
        [0.5, 0.5, 2.0],
        [0.0, 0.0, 1.0],
    );
}

#[test]
fn cone_hits_misses_and_clipping() {
    let s = place(Cone::new(1.0, 1.0, 360.0).unwrap());
    assert_hit(
        &s,
        ray([-5.0, 0.0, 0.5], [1.0, 0.0, 0.0]),
        4.5,
        [-0.5, 0.0, 0.5],
        [-1.0, 0.0, 1.0],
    );
    assert_miss(&s, ray([-5.0, 0.0, 1.5], [1.0, 0.0, 0.0]));
    // the near root is on the upper nappe (z > height): the far root is taken
    assert_hit(
        &s,
        ray([0.0, 0.0, 3.0], [0.25, 0.0, -1.0]),
        8.0 / 3.0,
        [2.0 / 3.0, 0.0, 1.0 / 3.0],
        [1.0, 0.0, 1.0],
    );
    // below the base
    assert_miss(&s, ray([-5.0, 0.0, -0.5], [1.0, 0.0, 0.0]));
    // a = 0: the ray runs parallel to a surface line, a single crossing
    // (for height 1 and radius 1: from (-2, 0, 0) along (1, 0, 1), rho = 2 - t
    // meets 1 - z = 1 - t nowhere, but the far nappe rho = z - 1 at t = 1.5,
    // which is clipped: a miss, through the linear branch)
    assert_miss(&s, ray([-2.0, 0.0, 0.0], [1.0, 0.0, 1.0]));
    // along (1, 0, -1) from (-2, 0, 2): rho = |t - 2|, 1 - z = t - 1: t = 1.5
    assert_hit(
        &s,
        ray([-2.0, 0.0, 2.0], [1.0, 0.0, -1.0]),
        1.5,
        [-0.5, 0.0, 0.5],
        [-1.0, 0.0, 1.0],
    );
    let p = place(Cone::new(1.0, 1.0, 180.0).unwrap());
    assert_hit(
        &p,
        ray([0.0, -5.0, 0.5], [0.0, 1.0, 0.0]),
        5.5,
        [0.0, 0.5, 0.5],
        [0.0, 1.0, 1.0],
    );
}

#[test]
fn paraboloid_hits_misses_and_clipping() {
    let s = place(Paraboloid::new(1.0, 0.0, 1.0, 360.0).unwrap());
    // parallel to the axis: a = 0, the linear equation
    assert_hit(
        &s,
        ray([0.5, 0.0, 5.0], [0.0, 0.0, -1.0]),
        4.75,
        [0.5, 0.0, 0.25],
        [1.0, 0.0, -1.0],
    );
    assert_hit(
        &s,
        ray([-5.0, 0.0, 0.25], [1.0, 0.0, 0.0]),
        4.5,
        [-0.5, 0.0, 0.25],
        [-1.0, 0.0, -1.0],
    );
    assert_miss(&s, ray([-5.0, 0.0, 1.5], [1.0, 0.0, 0.0]));
    assert_miss(&s, ray([-5.0, 0.0, -0.5], [1.0, 0.0, 0.0]));
    let p = place(Paraboloid::new(1.0, 0.0, 1.0, 90.0).unwrap());
    assert_hit(
        &p,
        ray([-5.0, 0.0, 0.25], [1.0, 0.0, 0.0]),
        5.5,
        [0.5, 0.0, 0.25],
        [1.0, 0.0, -1.0],
    );
    let z = place(Paraboloid::new(1.0, 0.5, 1.0, 360.0).unwrap());
    assert_miss(&z, ray([-5.0, 0.0, 0.25], [1.0, 0.0, 0.0]));
    // the apex, where dpdv is infinite: the limit normal -z
    assert_hit(
        &s,
        ray([0.0, 0.0, 5.0], [0.0, 0.0, -1.0]),
        5.0,
        [0.0, 0.0, 0.0],
        [0.0, 0.0, -1.0],
    );
}

#[test]
fn hyperboloid_hits_misses_and_clipping() {
    // a vertical segment: the cylinder of radius 1, z in [0, 1]
    let c =
        place(Hyperboloid::new(Vec3::new(1.0, 0.0, 0.0), Vec3::new(1.0, 0.0, 1.0), 360.0).unwrap());
    assert_hit(
        &c,
        ray([-5.0, 0.0, 0.5], [1.0, 0.0, 0.0]),
        4.0,
        [-1.0, 0.0, 0.5],
        [-1.0, 0.0, 0.0],
    );
    let h = c
        .intersect(&ray([-5.0, 0.0, 0.5], [1.0, 0.0, 0.0]), Method::QForm)
        .unwrap();
    assert!((h.dg.u - 0.5).abs() < 1e-6 && (h.dg.v - 0.5).abs() < 1e-6);
    assert_miss(&c, ray([-5.0, 0.0, 1.5], [1.0, 0.0, 0.0]));
    // pbrt's defaults p1 = 0, p2 = (1,1,1): the cone rho = sqrt(2) z
    let d = place(Hyperboloid::new(Vec3::ZERO, Vec3::ONE, 360.0).unwrap());
    let x = 0.5 * 2f32.sqrt();
    assert_hit(
        &d,
        ray([-5.0, 0.0, 0.5], [1.0, 0.0, 0.0]),
        5.0 - x,
        [-x, 0.0, 0.5],
        [-1.0, 0.0, -2f32.sqrt()],
    );
    // a true hyperboloid: rho² = 1 + z², waist 1 at z = 0
    let w = place(
        Hyperboloid::new(Vec3::new(1.0, -1.0, -1.0), Vec3::new(1.0, 1.0, 1.0), 360.0).unwrap(),
    );
    assert_hit(
        &w,
        ray([-5.0, 0.0, 0.0], [1.0, 0.0, 0.0]),
        4.0,
        [-1.0, 0.0, 0.0],
        [-1.0, 0.0, 0.0],
    );
    let r = 2f32.sqrt();
    assert_hit(
        &w,
        ray([-5.0, 0.0, 1.0], [1.0, 0.0, 0.0]),
        5.0 - r,
        [-r, 0.0, 1.0],
        [-r, 0.0, -1.0],
    );
    // phimax 90 (phi from the segment's own point (1, 0, 0) at z = 0): the near
    // root at phi = 180 is clipped, the far root at phi = 0 is taken
    let q = place(
        Hyperboloid::new(Vec3::new(1.0, -1.0, -1.0), Vec3::new(1.0, 1.0, 1.0), 90.0).unwrap(),
    );
    assert_hit(
        &q,
        ray([-5.0, 0.0, 0.0], [1.0, 0.0, 0.0]),
        6.0,
        [1.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
    );
}

#[test]
fn degenerate_parameters_are_errors() {
    assert!(Sphere::new(0.0, -1.0, 1.0, 360.0).is_err());
    assert!(Sphere::new(1.0, 2.0, 3.0, 360.0).is_err());
    assert!(Sphere::new(1.0, -1.0, 1.0, 0.0).is_err());
    assert!(Sphere::new(f32::NAN, -1.0, 1.0, 360.0).is_err());
    assert!(Cylinder::new(1.0, 1.0, 1.0, 360.0).is_err());
    assert!(Disk::new(0.0, 1.0, 1.0, 360.0).is_err());
    assert!(Disk::new(0.0, 1.0, -0.5, 360.0).is_err());
    assert!(Cone::new(0.0, 1.0, 360.0).is_err());
    assert!(Paraboloid::new(1.0, 0.0, 0.0, 360.0).is_err());
    assert!(Hyperboloid::new(Vec3::new(1.0, 0.0, 0.0), Vec3::new(0.0, 1.0, 0.0), 360.0).is_err());
    assert!(Hyperboloid::new(Vec3::ZERO, Vec3::Z, 360.0).is_err());
    // pbrt's clamps: phimax above 360 is 360, z beyond the radius is the radius
    assert_eq!(
        Sphere::new(1.0, -5.0, 5.0, 720.0).unwrap(),
        Sphere::new(1.0, -1.0, 1.0, 360.0).unwrap()
    );
}

#[test]
fn normals_follow_reverse_orientation_and_mirrors() {
    let s = || Sphere::new(1.0, -1.0, 1.0, 360.0).unwrap();
    let r = ray([0.3, 0.2, -5.0], [0.0, 0.0, 1.0]);
    let outward = place(s()).intersect(&r, Method::QForm).unwrap().dg.n;
    assert!(outward.z < 0.0);
    let id = glam::DMat4::IDENTITY;
    let mirror = build::scale(DVec3::new(1.0, 1.0, -1.0));
    let n_ro = place_with(s(), id, true)
        .intersect(&r, Method::QForm)
        .unwrap()
        .dg
        .n;
    let n_m = place_with(s(), mirror, false)
        .intersect(&r, Method::QForm)
        .unwrap()
        .dg
        .n;
    let n_both = place_with(s(), mirror, true)
        .intersect(&r, Method::QForm)
        .unwrap()
        .dg
        .n;
    // each of ReverseOrientation and a mirroring transform flips n; both cancel
    assert!((n_ro + outward).length() < 1e-6);
    assert!((n_m + outward).length() < 1e-6);
    assert!((n_both - outward).length() < 1e-6);
    // a disk mirrored in y (as the houdini cone caps): +z stays +z, then flips
    let d = place_with(
        Disk::new(0.0, 1.0, 0.0, 360.0).unwrap(),
        build::scale(DVec3::new(1.0, -1.0, 1.0)),
        false,
    );
    let n = d
        .intersect(&ray([0.2, 0.1, 2.0], [0.0, 0.0, -1.0]), Method::QForm)
        .unwrap()
        .dg
        .n;
    assert!((n - Vec3::new(0.0, 0.0, -1.0)).length() < 1e-6);
}

/// Simpson's rule on [a, b] with n (even) intervals.
fn simpson(f: impl Fn(f64) -> f64, a: f64, b: f64, n: usize) -> f64 {
    let h = (b - a) / n as f64;
    let mut s = f(a) + f(b);
    for i in 1..n {
        s += f(a + i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
    }
    s * h / 3.0
}

#[test]
fn areas_match_closed_forms_and_quadrature() {
    let close = |a: f32, b: f64| assert!(((a as f64 - b) / b).abs() < 1e-5, "{a} vs {b}");
    let pi = std::f64::consts::PI;
    close(
        Sphere::new(2.0, -2.0, 2.0, 360.0).unwrap().area(),
        16.0 * pi,
    );
    close(Sphere::new(1.0, 0.0, 1.0, 180.0).unwrap().area(), pi);
    close(
        Cylinder::new(1.0, -1.0, 1.0, 360.0).unwrap().area(),
        4.0 * pi,
    );
    close(
        Disk::new(0.0, 1.0, 0.5, 180.0).unwrap().area(),
        pi / 2.0 * 0.75,
    );
    close(Cone::new(1.0, 1.0, 360.0).unwrap().area(), pi * 2f64.sqrt());
    // paraboloid z = zmax rho²/r²: 2π ∫ rho sqrt(1 + z'(rho)²) drho over its z range
    let (r, zmin, zmax) = (1.5f64, 0.3f64, 2.0f64);
    let c = zmax / (r * r);
    let para = 2.0
        * pi
        * simpson(
            |rho| rho * (1.0 + (2.0 * c * rho).powi(2)).sqrt(),
            (zmin / c).sqrt(),
            r,
            2000,
        );
    close(
        Paraboloid::new(r as f32, zmin as f32, zmax as f32, 360.0)
            .unwrap()
            .area(),
        para,
    );
    close(
        Hyperboloid::new(Vec3::new(1.0, 0.0, 0.0), Vec3::new(1.0, 0.0, 1.0), 360.0)
            .unwrap()
            .area(),
        2.0 * pi,
    );
    close(
        Hyperboloid::new(Vec3::ZERO, Vec3::ONE, 360.0)
            .unwrap()
            .area(),
        pi * 6f64.sqrt(),
    );
    // rho² = 1 + z² on [-1, 1]: 2π ∫ sqrt(1 + 2 z²) dz
    let hyp = 2.0 * pi * simpson(|z| (1.0 + 2.0 * z * z).sqrt(), -1.0, 1.0, 2000);
    close(
        Hyperboloid::new(Vec3::new(1.0, -1.0, -1.0), Vec3::new(1.0, 1.0, 1.0), 360.0)
            .unwrap()
            .area(),
        hyp,
    );
    // an off-centre waist and a twist, against quadrature of the swept segment
    let (p1, p2) = (DVec3::new(0.3, 0.9, -0.4), DVec3::new(1.2, -0.2, 1.1));
    let hv = simpson(
        |v| {
            let l = p1 + v * (p2 - p1);
            DVec3::new(-l.y, l.x, 0.0).cross(p2 - p1).length()
        },
        0.0,
        1.0,
        2000,
    );
    close(
        Hyperboloid::new(p1.as_vec3(), p2.as_vec3(), 270.0)
            .unwrap()
            .area(),
        1.5 * pi * hv,
    );
}

/// Hits on each quadric from a spread of rays, for the geometry checks.
fn sample_hits() -> Vec<(String, crate::interaction::Hit, bool)> {
    let shapes: Vec<(Box<dyn Shape>, bool)> = vec![
        (
            Box::new(place(Sphere::new(2.0, -1.5, 1.8, 300.0).unwrap())),
            false,
        ),
        (
            Box::new(place(Cylinder::new(1.5, -1.0, 1.0, 300.0).unwrap())),
            false,
        ),
        (
            Box::new(place(Disk::new(0.3, 1.0, 0.2, 300.0).unwrap())),
            false,
        ),
        (Box::new(place(Cone::new(1.5, 1.0, 300.0).unwrap())), false),
        (
            Box::new(place(Paraboloid::new(1.0, 0.1, 1.5, 300.0).unwrap())),
            false,
        ),
        (
            Box::new(place(
                Hyperboloid::new(Vec3::new(1.0, -0.5, -1.0), Vec3::new(0.5, 1.0, 1.0), 300.0)
                    .unwrap(),
            )),
            false,
        ),
        (
            Box::new(place_with(
                Sphere::new(1.0, -1.0, 1.0, 360.0).unwrap(),
                build::scale(DVec3::new(1.0, -2.0, 0.5))
                    * build::rotate(30.0, DVec3::new(1.0, 1.0, 0.0)).unwrap(),
                true,
            )),
            true,
        ),
    ];
    let mut out = Vec::new();
    for (s, flipped) in &shapes {
        for i in 0..400 {
            let a = i as f32 * 0.731;
            let b = i as f32 * 0.377;
            let o = Vec3::new(
                5.0 * a.cos() * b.sin(),
                5.0 * a.sin() * b.sin(),
                5.0 * b.cos(),
            );
            let target = Vec3::new((a * 3.1).sin(), (a * 1.7).cos(), (b * 2.3).sin()) * 0.8;
            if let Some(h) = s.intersect(&Ray::new(o, target - o), Method::QForm) {
                out.push((s.name().to_string(), h, *flipped));
            }
        }
    }
    out
}

#[test]
fn dpdu_cross_dpdv_is_parallel_to_n() {
    let hits = sample_hits();
    assert!(hits.len() > 1000, "only {} hits", hits.len());
    for (name, h, flipped) in hits {
        let c = h.dg.dpdu.cross(h.dg.dpdv).normalize();
        let sign = if flipped { -1.0 } else { 1.0 };
        assert!(
            (c * sign - h.dg.n).length() < 1e-3,
            "{name}: {:?} vs {:?}",
            c,
            h.dg.n
        );
        assert!((h.dg.n.length() - 1.0).abs() < 1e-6);
        assert!(
            (0.0..=1.0).contains(&h.dg.u) && (-1e-6..=1.0 + 1e-6).contains(&h.dg.v),
            "{name} uv {} {}",
            h.dg.u,
            h.dg.v
        );
    }
}

#[test]
fn weingarten_matches_known_curvatures() {
    // sphere: n = p/r, so dn/du = dpdu/r and dn/dv = dpdv/r
    let s = place(Sphere::new(2.0, -2.0, 2.0, 360.0).unwrap());
    let h = s
        .intersect(&ray([0.7, -0.4, -5.0], [0.0, 0.1, 1.0]), Method::QForm)
        .unwrap();
    assert!((h.dg.dndu - h.dg.dpdu / 2.0).length() < 1e-4);
    assert!((h.dg.dndv - h.dg.dpdv / 2.0).length() < 1e-4);
    // cylinder: dn/du = dpdu/r, dn/dv = 0
    let c = place(Cylinder::new(1.5, -1.0, 1.0, 360.0).unwrap());
    let h = c
        .intersect(&ray([-5.0, 0.3, 0.2], [1.0, 0.0, 0.1]), Method::QForm)
        .unwrap();
    assert!((h.dg.dndu - h.dg.dpdu / 1.5).length() < 1e-4);
    assert!(h.dg.dndv.length() < 1e-6);
    // disk: flat
    let d = place(Disk::new(0.0, 1.0, 0.0, 360.0).unwrap());
    let h = d
        .intersect(&ray([0.3, 0.2, 1.0], [0.0, 0.0, -1.0]), Method::QForm)
        .unwrap();
    assert!(h.dg.dndu.length() < 1e-6 && h.dg.dndv.length() < 1e-6);
    // reversed orientation flips the derivatives with the normal
    let r = place_with(
        Sphere::new(2.0, -2.0, 2.0, 360.0).unwrap(),
        glam::DMat4::IDENTITY,
        true,
    );
    let h = r
        .intersect(&ray([0.7, -0.4, -5.0], [0.0, 0.1, 1.0]), Method::QForm)
        .unwrap();
    assert!((h.dg.dndu + h.dg.dpdu / 2.0).length() < 1e-4);
}
