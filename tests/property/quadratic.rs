//! The solvers are total: any finite coefficients give ordered roots or none,
//! never NaN.

use proptest::prelude::*;
use ulpray::numeric::quadratic::{qform, textbook};

/// Any finite f32, weighted towards the extremes (subnormals, huge values).
fn extreme_values() -> impl Strategy<Value = f32> {
    prop_oneof![
        any::<f32>().prop_filter("finite", |x| x.is_finite()),
        -4.0f32..4.0,
        Just(0.0f32),
        Just(f32::MAX),
        Just(f32::MIN_POSITIVE),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(4000))]

    #[test]
    fn roots_are_ordered_and_never_nan(a in extreme_values(), b in extreme_values(), c in extreme_values()) {
        for (name, f) in [("textbook", textbook as fn(f32, f32, f32) -> Option<(f32, f32)>), ("qform", qform)] {
            if let Some((t0, t1)) = f(a, b, c) {
                prop_assert!(!t0.is_nan() && !t1.is_nan(), "{name}({a}, {b}, {c}) = ({t0}, {t1})");
                prop_assert!(t0 <= t1, "{name}({a}, {b}, {c}) = ({t0}, {t1}) not ordered");
            }
        }
    }

    /// Each method finds real roots exactly when the exact discriminant is
    /// non-negative, wherever that discriminant is not within `f32`
    /// rounding of 0. For `f32` coefficients `b² − 4ac` has its exact sign
    /// in `f64`: each product is exact there and the one subtraction rounds
    /// correctly. A solver that botches the discriminant (a sign, a
    /// factor) fails this; comparing the two solvers with each other could
    /// not, as they share it.
    #[test]
    fn each_method_finds_roots_exactly_when_the_exact_discriminant_allows(
        a in -4.0f32..4.0,
        b in -4.0f32..4.0,
        c in -4.0f32..4.0,
    ) {
        prop_assume!(a != 0.0);
        let (a64, b64, c64) = (f64::from(a), f64::from(b), f64::from(c));
        let disc = b64 * b64 - 4.0 * a64 * c64;
        let scale = b64 * b64 + (4.0 * a64 * c64).abs();
        // within a few f32 roundings of 0 the f32 discriminant may have either sign
        prop_assume!(disc.abs() > 8.0 * f64::from(f32::EPSILON) * scale);
        for (name, f) in [("textbook", textbook as fn(f32, f32, f32) -> Option<(f32, f32)>), ("qform", qform)] {
            prop_assert_eq!(
                f(a, b, c).is_some(),
                disc >= 0.0,
                "{}({}, {}, {}): exact discriminant {}", name, a, b, c, disc
            );
        }
    }
}
