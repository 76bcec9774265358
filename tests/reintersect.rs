//! pbrt-v3's reintersection test, ported to every quadric
//! ([`ulpray::verify::spawn`] has the shapes, the rays and the rule): rays
//! spawned from a hit into the normal's hemisphere, their origin moved off
//! the surface by the hit's error bound, must not hit the shape again.
//! pbrt-v3 runs it on the sphere, the partial sphere and the cylinder and
//! keeps its cone and paraboloid tests disabled; here every kind runs, at
//! pbrt's ranges (sizes `10^±4`, origins up to `10⁸` away) and again under
//! a random placement, with 10⁴ spawned rays a hit as in pbrt.

use ulpray::verify::spawn::{reintersect, SpawnKind};
use ulpray::Method;

fn check(method: Method, hits: usize, per_hit: usize) {
    let mut report = String::new();
    let mut total = 0;
    for placed in [false, true] {
        for (i, kind) in SpawnKind::ALL.into_iter().enumerate() {
            let seed = 100 + i as u64 + if placed { 50 } else { 0 };
            let c = reintersect(kind, placed, method, true, (hits, per_hit), seed)
                .unwrap_or_else(|e| panic!("{e}"));
            report.push_str(&format!(
                "{}{}: {} spawned, {} self-hits, {} hits elsewhere\n",
                kind.name(),
                if placed { " (placed)" } else { "" },
                c.spawned,
                c.self_hits,
                c.elsewhere
            ));
            assert_eq!(c.spawned, hits * per_hit);
            total += c.self_hits;
        }
    }
    println!("{method}:\n{report}");
    assert_eq!(total, 0, "{method}:\n{report}");
}

/// 10⁵ spawned rays a kind (10 hits, 10⁴ rays each) in object space as
/// pbrt-v3 runs it, and 10⁵ more with the shape under a random placement:
/// the default method, `f64-qform`, `interval` and `certified`.
#[test]
fn no_quadric_is_hit_again_by_its_spawned_rays() {
    for m in [
        Method::default(),
        Method::F64QForm,
        Method::Interval,
        Method::Certified,
    ] {
        check(m, 10, 10_000);
    }
}

/// The offset is what keeps them off: from the hit point itself, the same
/// rays hit their shapes again (the test can fail).
#[test]
fn without_the_offset_spawned_rays_hit_again() {
    let mut total = 0;
    for (i, kind) in SpawnKind::ALL.into_iter().enumerate() {
        let c = reintersect(
            kind,
            false,
            Method::default(),
            false,
            (10, 1000),
            100 + i as u64,
        )
        .unwrap_or_else(|e| panic!("{e}"));
        total += c.self_hits;
    }
    assert!(total > 1000, "{total}");
}

/// 10⁶ spawned rays a kind (100 hits, 10⁴ rays each), each way.
#[test]
#[ignore = "10^6 spawned rays a kind: cargo test --release --test reintersect -- --ignored"]
fn no_quadric_is_hit_again_by_a_million_spawned_rays() {
    for m in [
        Method::default(),
        Method::F64QForm,
        Method::Interval,
        Method::Certified,
    ] {
        check(m, 100, 10_000);
    }
}
