//! Hand-derived answers: exact roots, tangency, clipping, transforms and
//! orientation, against decimal expansions computed to more digits than f64
//! holds (parsed to f32 and f64 by the correctly rounding `str::parse`).

use super::*;

const ID: [f32; 16] = [
    1., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1.,
];
const TAU32: f32 = 6.283_185_5; // 360f32.to_radians(), as the f32 path stores it

fn sphere() -> ShapeIn {
    ShapeIn::Sphere {
        radius: 1.0,
        zmin: -1.0,
        zmax: 1.0,
        phimax: TAU32,
    }
}

fn ask(shape: ShapeIn, o: [f32; 3], d: [f32; 3], m: [f32; 16], ro: bool) -> Answer {
    intersect(&Query {
        ray: RayIn {
            o,
            d,
            tmax: f32::INFINITY,
        },
        shape,
        object_to_world: m,
        reverse_orientation: ro,
    })
    .expect("decided")
}

fn value(s: &str) -> Rounded {
    Rounded {
        f32: s.parse().unwrap(),
        f64: s.parse().unwrap(),
    }
}

#[test]
fn exact_root_and_pole() {
    let a = ask(sphere(), [0.0, 0.0, -5.0], [0.0, 0.0, 1.0], ID, false);
    assert_eq!(
        a.class,
        Classification::Hit {
            root: Root::Near,
            near_clipped: false
        }
    );
    let h = a.hit.unwrap();
    assert_eq!(h.t, value("4"));
    assert_eq!(h.p, [value("0"), value("0"), value("-1")]);
    assert_eq!(h.n, [value("0"), value("0"), value("-1")]);
    assert_eq!((h.u, h.v), (value("0"), value("0")));
}

#[test]
fn irrational_root_is_correctly_rounded() {
    // t = 5 − √3/2
    let h = ask(sphere(), [0.5, 0.0, -5.0], [0.0, 0.0, 1.0], ID, false)
        .hit
        .unwrap();
    assert_eq!(h.t, value("4.13397459621556135323627682924706381652"));
    assert_eq!(h.p[2], value("-0.86602540378443864676372317075293618347"));
    // n = p for the unit sphere
    assert_eq!(h.n[0], value("0.5"));
    // u = π/phimax32, v = (θ − π)/(0 − π) with θ = π − π/6... θ = acos(−√3/2) = 5π/6: v = 1/6
    assert_eq!(h.v, value("0.16666666666666666666666666666666666667"));
}

#[test]
fn tangency_is_a_hit() {
    let a = ask(sphere(), [1.0, 0.0, -5.0], [0.0, 0.0, 1.0], ID, false);
    assert!(matches!(
        a.class,
        Classification::Hit {
            root: Root::Near,
            ..
        }
    ));
    assert_eq!(a.hit.unwrap().t, value("5"));
    let m = ask(sphere(), [1.0, 1e-30, -5.0], [0.0, 0.0, 1.0], ID, false);
    assert_eq!(m.class, Classification::Miss(Miss::NoCrossing));
}

#[test]
fn clipping_and_the_second_root() {
    let s = ShapeIn::Sphere {
        radius: 1.0,
        zmin: -1.0,
        zmax: 0.5,
        phimax: TAU32,
    };
    let a = ask(s, [0.0, 0.0, 5.0], [0.0, 0.0, -1.0], ID, false);
    assert_eq!(
        a.class,
        Classification::Hit {
            root: Root::Far,
            near_clipped: true
        }
    );
    assert_eq!(a.hit.unwrap().t, value("6"));
    let half = ShapeIn::Sphere {
        radius: 1.0,
        zmin: -1.0,
        zmax: 1.0,
        phimax: std::f32::consts::PI,
    };
    let a = ask(half, [0.0, -5.0, 0.0], [0.0, 1.0, 0.0], ID, false);
    assert_eq!(
        a.class,
        Classification::Hit {
            root: Root::Far,
            near_clipped: true
        }
    );
    // behind the origin: the far root without a clipped near root
    let a = ask(sphere(), [0.0, 0.0, 0.0], [1.0, 0.0, 0.0], ID, false);
    assert_eq!(
        a.class,
        Classification::Hit {
            root: Root::Far,
            near_clipped: false
        }
    );
    let a = ask(sphere(), [0.0, 0.0, 5.0], [0.0, 0.0, 1.0], ID, false);
    assert_eq!(a.class, Classification::Miss(Miss::OutOfRange));
    let c = ShapeIn::Cylinder {
        radius: 1.0,
        zmin: 0.0,
        zmax: 1.0,
        phimax: TAU32,
    };
    let a = ask(c, [-3.0, 0.0, 3.5], [1.0, 0.0, -1.0], ID, false);
    assert_eq!(a.class, Classification::Miss(Miss::Clipped));
}

#[test]
fn every_quadric_on_a_known_ray() {
    let x = |s: ShapeIn, o: [f32; 3], d: [f32; 3]| ask(s, o, d, ID, false).hit.unwrap().t;
    assert_eq!(
        x(
            ShapeIn::Cylinder {
                radius: 1.0,
                zmin: -1.0,
                zmax: 1.0,
                phimax: TAU32
            },
            [-5.0, 0.0, 0.0],
            [1.0, 0.0, 0.0]
        ),
        value("4")
    );
    assert_eq!(
        x(
            ShapeIn::Disk {
                height: 0.0,
                radius: 1.0,
                inner_radius: 0.0,
                phimax: TAU32
            },
            [0.5, 0.0, 5.0],
            [0.0, 0.0, -1.0]
        ),
        value("5")
    );
    assert_eq!(
        x(
            ShapeIn::Cone {
                height: 1.0,
                radius: 1.0,
                phimax: TAU32
            },
            [0.0, 0.0, 3.0],
            [0.25, 0.0, -1.0]
        ),
        value("2.66666666666666666666666666666666666667")
    );
    assert_eq!(
        x(
            ShapeIn::Paraboloid {
                radius: 1.0,
                zmin: 0.0,
                zmax: 1.0,
                phimax: TAU32
            },
            [0.5, 0.0, 5.0],
            [0.0, 0.0, -1.0]
        ),
        value("4.75")
    );
    let hyp = ShapeIn::Hyperboloid {
        p1: [0.0, 0.0, 0.0],
        p2: [1.0, 1.0, 1.0],
        phimax: TAU32,
    };
    // the cone rho = √2 z at z = 1/2: t = 5 − √2/2
    assert_eq!(
        x(hyp, [-5.0, 0.0, 0.5], [1.0, 0.0, 0.0]),
        value("4.29289321881345247559915563789515096071")
    );
}

#[test]
fn transforms_are_inverted_exactly_and_mirrors_flip() {
    // Scale 2 then Translate (0, 0, 1): a sphere of radius 2 about (0, 0, 1)
    let m = [
        2., 0., 0., 0., 0., 2., 0., 0., 0., 0., 2., 0., 0., 0., 1., 1.,
    ];
    let h = ask(sphere(), [0.0, 0.0, -5.0], [0.0, 0.0, 1.0], m, false)
        .hit
        .unwrap();
    assert_eq!(h.t, value("4"));
    assert_eq!(h.n[2], value("-1"));
    // a mirror in z: one flip; with ReverseOrientation as well: none
    let mirror = [
        1., 0., 0., 0., 0., 1., 0., 0., 0., 0., -1., 0., 0., 0., 0., 1.,
    ];
    assert_eq!(
        ask(sphere(), [0.0, 0.0, -5.0], [0.0, 0.0, 1.0], mirror, false)
            .hit
            .unwrap()
            .n[2],
        value("1")
    );
    assert_eq!(
        ask(sphere(), [0.0, 0.0, -5.0], [0.0, 0.0, 1.0], mirror, true)
            .hit
            .unwrap()
            .n[2],
        value("-1")
    );
    // a scale of 3 in x: the inverse 1/3 is not an f32, but is exact here
    let s3 = [
        3., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1.,
    ];
    let h = ask(sphere(), [-10.0, 0.0, 0.0], [1.0, 0.0, 0.0], s3, false)
        .hit
        .unwrap();
    assert_eq!(h.t, value("7"));
}

#[test]
fn bad_input_is_an_error() {
    let q = |m: [f32; 16], o: [f32; 3]| {
        intersect(&Query {
            ray: RayIn {
                o,
                d: [0.0, 0.0, 1.0],
                tmax: f32::INFINITY,
            },
            shape: sphere(),
            object_to_world: m,
            reverse_orientation: false,
        })
    };
    assert_eq!(q(ID, [f32::NAN, 0.0, 0.0]), Err(ReferenceError::NonFinite));
    let mut singular = ID;
    singular[0] = 0.0;
    assert_eq!(q(singular, [0.0; 3]), Err(ReferenceError::Singular));
    let mut proj = ID;
    proj[3] = 1.0;
    assert_eq!(q(proj, [0.0; 3]), Err(ReferenceError::Projective));
}

#[test]
fn points_on_and_off_the_sphere() {
    assert_eq!(
        sphere_relative_distance([0.0, 0.0, 1.0], 1.0, 128),
        Some(0.0)
    );
    assert_eq!(
        sphere_relative_distance([3.0, 4.0, 0.0], 5.0, 128),
        Some(0.0)
    );
    let d = sphere_relative_distance([0.0, 0.0, 2.0], 1.0, 128).unwrap();
    assert_eq!(d, 1.0);
    // one ulp above 1 on the z axis: 2^-23 exactly
    let d = sphere_relative_distance([0.0, 0.0, 1.0 + f32::EPSILON], 1.0, 128).unwrap();
    assert_eq!(d, f32::EPSILON as f64);
    assert_eq!(
        sphere_relative_distance([f32::NAN, 0.0, 0.0], 1.0, 128),
        None
    );
}

/// An independent computation: the plain textbook formula at 2000 bits (where
/// its cancellation costs nothing that matters) for full spheres and
/// cylinders under the identity; the reference's roundings must equal the
/// rounding of that value, for f32 and f64, on every ray.
#[test]
fn agrees_with_a_plain_high_precision_formula() {
    use rug::Float;
    let mut seed = 0x1234_5678_u64;
    let mut next = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
    };
    let mut checked = 0;
    for i in 0..400 {
        let cylinder = i % 2 == 1;
        let r = 0.5 + next().abs() * 2.0;
        let o = [next() * 6.0, next() * 6.0, next() * 6.0];
        let target = [next() * r, next() * r, next() * r];
        let d = [target[0] - o[0], target[1] - o[1], target[2] - o[2]];
        let shape = if cylinder {
            ShapeIn::Cylinder {
                radius: r,
                zmin: -1e30,
                zmax: 1e30,
                phimax: TAU32,
            }
        } else {
            ShapeIn::Sphere {
                radius: r,
                zmin: -r,
                zmax: r,
                phimax: TAU32,
            }
        };
        let a = intersect(&Query {
            ray: RayIn {
                o,
                d,
                tmax: f32::INFINITY,
            },
            shape,
            object_to_world: ID,
            reverse_orientation: false,
        });
        let Ok(a) = a else { panic!("undecided: {a:?}") };
        let p = 2000;
        let f = |x: f32| Float::with_val(p, x);
        let n = if cylinder { 2 } else { 3 };
        let dot = |u: &[f32; 3], v: &[f32; 3]| {
            (0..n).fold(Float::new(p), |acc, k| acc + f(u[k]) * f(v[k]))
        };
        let qa = dot(&d, &d);
        let qb = dot(&o, &d) * 2u32;
        let qc = dot(&o, &o) - f(r) * f(r);
        let disc = Float::with_val(p, &qb * &qb) - Float::with_val(p, &qa * &qc) * 4u32;
        if disc < 0 {
            assert!(
                a.hit.is_none(),
                "ray {i}: hit where the discriminant is negative"
            );
            continue;
        }
        let s = disc.sqrt();
        let t0 = (Float::with_val(p, -&qb) - &s) / Float::with_val(p, &qa * 2u32);
        let t1 = (Float::with_val(p, -&qb) + &s) / Float::with_val(p, &qa * 2u32);
        let t = if t0 > 0 { t0 } else { t1 };
        if t <= 0 {
            assert!(a.hit.is_none());
            continue;
        }
        let h = a
            .hit
            .unwrap_or_else(|| panic!("ray {i}: the reference misses"));
        assert_eq!(h.t.f32, t.to_f32(), "ray {i}");
        assert_eq!(h.t.f64, t.to_f64(), "ray {i}");
        checked += 1;
    }
    assert!(checked > 100, "only {checked} hits checked");
}

fn crossings_of(shape: ShapeIn, o: [f32; 3], d: [f32; 3]) -> Vec<(f64, bool)> {
    crossings(&Query {
        ray: RayIn {
            o,
            d,
            tmax: 1.0, // not applied
        },
        shape,
        object_to_world: ID,
        reverse_orientation: false,
    })
    .unwrap()
    .into_iter()
    .map(|c| (c.t.f64, c.rising))
    .collect()
}

/// Every crossing that survives the clipping, beyond `tmax` too: a
/// cylinder's two sides along x (falling in, rising out), none above its
/// z range; the far root alone when the near one is clipped; a cone
/// entered from outside its nappe; a disk's single crossing, rising
/// upward; a tangent ray, none.
#[test]
fn crossings_keep_every_unclipped_root() {
    let cyl = ShapeIn::Cylinder {
        radius: 1.0,
        zmin: -1.0,
        zmax: 1.0,
        phimax: TAU32,
    };
    assert_eq!(
        crossings_of(cyl, [-5.0, 0.0, 0.0], [1.0, 0.0, 0.0]),
        [(4.0, false), (6.0, true)]
    );
    assert!(crossings_of(cyl, [-5.0, 0.0, 2.0], [1.0, 0.0, 0.0]).is_empty());
    // x = −5 + 10t, z = z0 − 3t: the sides at t = 0.4 and 0.6; from z0 =
    // 1.7 both are in range (z = 0.5, −0.1), from z0 = 2.3 the near one is
    // at z = 1.1, clipped, and the far one (z = 0.5) stays
    let both = crossings_of(cyl, [-5.0, 0.0, 1.7], [10.0, 0.0, -3.0]);
    assert_eq!(both.len(), 2);
    let lifted = crossings_of(cyl, [-5.0, 0.0, 2.3], [10.0, 0.0, -3.0]);
    assert_eq!(lifted.len(), 1);
    assert!(
        (lifted[0].0 - 0.6).abs() < 1e-15 && lifted[0].1,
        "{lifted:?}"
    );
    let cone = ShapeIn::Cone {
        height: 2.0,
        radius: 1.0,
        phimax: TAU32,
    };
    // along x at z = 1: the cone's radius there is 0.5
    assert_eq!(
        crossings_of(cone, [-5.0, 0.0, 1.0], [1.0, 0.0, 0.0]),
        [(4.5, false), (5.5, true)]
    );
    let disk = ShapeIn::Disk {
        height: 0.5,
        radius: 1.0,
        inner_radius: 0.0,
        phimax: TAU32,
    };
    assert_eq!(
        crossings_of(disk, [0.0, 0.0, -1.0], [0.0, 0.0, 1.0]),
        [(1.5, true)]
    );
    assert_eq!(
        crossings_of(disk, [0.0, 0.0, 2.0], [0.0, 0.0, -1.0]),
        [(1.5, false)]
    );
    assert!(crossings_of(sphere(), [-5.0, 1.0, 0.0], [1.0, 0.0, 0.0]).is_empty());
}
