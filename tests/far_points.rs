//! Hit points far from the origin: pbrt-v3's `PartialSphere.Normal` at its
//! ranges ([`ulpray::verify::spawn::partial_sphere_normal`]): partial
//! spheres of radius `10^±4` at the origin, rays from up to `10⁸` away; at
//! every hit the normal is parallel to the point within 4 ulps.

use ulpray::verify::spawn::partial_sphere_normal;
use ulpray::Method;

/// pbrt's test (100 partial spheres; 10⁴ rays each here, where pbrt traces
/// one), for the default method, `f64-qform`, `interval` and `certified`.
#[test]
fn pbrt_partial_sphere_normal_at_its_ranges() {
    for m in [
        Method::default(),
        Method::F64QForm,
        Method::Interval,
        Method::Certified,
    ] {
        let (hits, worst) = partial_sphere_normal(m, 100, 10_000, 1);
        println!("{m}: {hits} hits, |n·p| at most {worst} ulps from 1");
        assert!(hits > 10_000, "{m}: {hits}");
        assert!(worst <= 4, "{m}: {worst} ulps");
    }
}
