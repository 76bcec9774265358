//! Each precision pitfall, demonstrated and bounded on its catalog family.
//!
//! For every pitfall there are two tests: one asserts the naive method's loss
//! on the family (it would fail if the loss were not there), one asserts the
//! fixing method's bound on the same family (the measured figure with a
//! stated margin). A third checks the pair can fail: the loss test rejects
//! the fix and the bound test rejects the naive method. Every method also has
//! its measured bound on the random family.
//!
//! Figures: `cargo test --release --test property pitfalls -- --nocapture
//! --test-threads 1` prints them for exactly these configurations.

use ulpray::verify::catalog::{Family, Kind};
use ulpray::verify::report::{pooled_stats, Stats};
use ulpray::Method;

const RAYS: usize = 300;
const SEED: u64 = 11;

/// A pitfall: a family, the shapes it concerns, the naive and the fixing
/// method, what counts as the loss and what the bound is.
struct Pitfall {
    name: &'static str,
    family: Family,
    kinds: &'static [Kind],
    naive: Method,
    fix: Method,
    /// The loss: p99 of the t error above this many ulps, or this many
    /// classification disagreements.
    loss_ulps: f64,
    loss_disagreements: usize,
    /// The bound: p99 of the t error at most this, and at most this many
    /// disagreements.
    bound_ulps: f64,
    bound_disagreements: usize,
}

const ROUND: &[Kind] = &[Kind::Sphere, Kind::Cylinder];
const AXIAL: &[Kind] = &[
    Kind::Cylinder,
    Kind::Cone,
    Kind::Paraboloid,
    Kind::Hyperboloid,
];

// Each figure in the comments is the measured value (seed 11, 300 rays per shape).
const PITFALLS: [Pitfall; 4] = [
    // measured: textbook p99 5510.2 ulps, 241 disagreements;
    //           hearn-baker-qform p99 1.92 ulps, 12 disagreements
    Pitfall {
        name: "cancellation in the discriminant at far origins",
        family: Family::FarOrigin,
        kinds: ROUND,
        naive: Method::Textbook,
        fix: Method::HearnBakerQForm,
        loss_ulps: 300.0,
        loss_disagreements: 100,
        bound_ulps: 3.0,
        bound_disagreements: 20,
    },
    // measured: textbook p99 2.45e7 ulps, 248 disagreements;
    //           f64-qform p99 0.497 ulps, 0 disagreements
    Pitfall {
        name: "cancellation in the root near the surface",
        family: Family::NearSurface,
        kinds: ROUND,
        naive: Method::Textbook,
        fix: Method::F64QForm,
        loss_ulps: 1e5,
        loss_disagreements: 100,
        bound_ulps: 0.75,
        bound_disagreements: 3,
    },
    // measured: qform p99 2.48e4 ulps, 72 disagreements;
    //           f64-qform p99 0.496 ulps, 0 disagreements
    Pitfall {
        name: "the f32 inverse transform",
        family: Family::Transforms,
        kinds: ROUND,
        naive: Method::QForm,
        fix: Method::F64QForm,
        loss_ulps: 1e3,
        loss_disagreements: 40,
        bound_ulps: 0.75,
        bound_disagreements: 3,
    },
    // measured: textbook p99 1.89e6 ulps, 90 disagreements;
    //           qform p99 18.8 ulps, 0 disagreements
    Pitfall {
        name: "a = 0 and a tiny",
        family: Family::AxisParallel,
        kinds: AXIAL,
        naive: Method::Textbook,
        fix: Method::QForm,
        loss_ulps: 1e4,
        loss_disagreements: 50,
        bound_ulps: 28.0,
        bound_disagreements: 2,
    },
];

/// The method's figures on the pitfall's family, printed (`--nocapture`
/// shows what the bounds of the table above are set from).
fn stats(p: &Pitfall, m: Method) -> Stats {
    let s = pooled_stats(p.family, p.kinds, m, RAYS, SEED);
    println!(
        "{} / {m}: p99 {:.4} ulps, {} disagreements",
        p.name,
        s.t_ulps.p99,
        s.disagreements()
    );
    s
}

fn shows_loss(p: &Pitfall, s: &Stats) -> bool {
    s.t_ulps.p99 > p.loss_ulps || s.disagreements() >= p.loss_disagreements
}

fn within_bound(p: &Pitfall, s: &Stats) -> bool {
    s.t_ulps.count > 0 && s.t_ulps.p99 <= p.bound_ulps && s.disagreements() <= p.bound_disagreements
}

fn pitfall(name: &str) -> &'static Pitfall {
    PITFALLS
        .iter()
        .find(|p| p.name == name)
        .expect("a pitfall of this name")
}

macro_rules! pitfall_tests {
    ($demo:ident, $bound:ident, $can_fail:ident, $name:expr) => {
        #[test]
        fn $demo() {
            let p = pitfall($name);
            let s = stats(p, p.naive);
            assert!(
                shows_loss(p, &s),
                "{}: {} shows no loss: {s:?}",
                p.name,
                p.naive
            );
        }

        #[test]
        fn $bound() {
            let p = pitfall($name);
            let s = stats(p, p.fix);
            assert!(
                within_bound(p, &s),
                "{}: {} breaks its bound: {s:?}",
                p.name,
                p.fix
            );
        }

        #[test]
        fn $can_fail() {
            let p = pitfall($name);
            assert!(
                !shows_loss(p, &stats(p, p.fix)),
                "{}: the loss test passes the fix",
                p.name
            );
            assert!(
                !within_bound(p, &stats(p, p.naive)),
                "{}: the bound test passes the naive method",
                p.name
            );
        }
    };
}

pitfall_tests!(
    far_origin_textbook_loses,
    far_origin_hearn_baker_is_bounded,
    far_origin_tests_can_fail,
    "cancellation in the discriminant at far origins"
);
pitfall_tests!(
    near_surface_textbook_loses,
    near_surface_f64_is_bounded,
    near_surface_tests_can_fail,
    "cancellation in the root near the surface"
);
pitfall_tests!(
    transforms_f32_inverse_loses,
    transforms_f64_is_bounded,
    transforms_tests_can_fail,
    "the f32 inverse transform"
);
pitfall_tests!(
    axis_parallel_textbook_loses,
    axis_parallel_qform_is_bounded,
    axis_parallel_tests_can_fail,
    "a = 0 and a tiny"
);

/// Every method's bound on the random family, all six shapes pooled: the
/// p99 of the t error in ulps, and no disagreement.
/// measured (seed 11, 300 rays per shape): textbook 25.55, qform 25.07,
/// geometric 26.58, hearn-baker 22.97, hearn-baker-qform 21.10,
/// f64-qform 0.498, interval 17.88; the bounds keep a margin of 1.5x (the
/// f64 path's 0.55 is half an ulp, correct rounding, plus 10%).
const RANDOM_BOUNDS: [(Method, f64); 7] = [
    (Method::Textbook, 38.0),
    (Method::QForm, 38.0),
    (Method::Geometric, 40.0),
    (Method::HearnBaker, 34.0),
    (Method::HearnBakerQForm, 32.0),
    (Method::F64QForm, 0.55),
    (Method::Interval, 27.0),
];

#[test]
fn every_method_is_bounded_on_the_random_family() {
    for (m, bound) in RANDOM_BOUNDS {
        let s = pooled_stats(Family::Random, &Kind::QUADRICS, m, RAYS, SEED);
        println!(
            "random / {m}: p99 {:.4} ulps, max {:.4}, {} disagreements",
            s.t_ulps.p99,
            s.t_ulps.max,
            s.disagreements()
        );
        assert!(s.t_ulps.p99 <= bound, "{m}: p99 {} > {bound}", s.t_ulps.p99);
        assert_eq!(s.disagreements(), 0, "{m}: {s:?}");
        assert_eq!(s.undecided, 0, "{m}: the reference left cases undecided");
    }
}
