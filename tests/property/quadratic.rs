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

    /// Both methods agree on whether there are real roots whenever the
    /// discriminant is far from zero (they share the discriminant).
    #[test]
    fn methods_agree_on_existence(a in -4.0f32..4.0, b in -4.0f32..4.0, c in -4.0f32..4.0) {
        prop_assert_eq!(textbook(a, b, c).is_some(), qform(a, b, c).is_some());
    }
}
