//! The intersection methods a user can choose between, by name.

use std::fmt;
use std::str::FromStr;

/// How a quadric's ray equation is solved.
///
/// A runtime parameter of every intersection (`--method` on the command line),
/// so that two methods can be compared on the same rays in the same run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Method {
    /// `(−b ∓ √(b² − 4ac)) / 2a`, as written in textbooks: loses digits to
    /// cancellation (see [`crate::numeric::quadratic::textbook`]).
    Textbook,
    /// The lecture's (and pbrt's) `q = −½(b ± √disc)`, `t₀ = q/a`, `t₁ = c/q`.
    #[default]
    QForm,
    /// The lecture's geometric sphere test (closest approach, then the chord);
    /// other shapes, which have no such construction, use the q-form.
    Geometric,
    /// The discriminant rewritten as `4a(r² − |l|²)`, `l` the perpendicular
    /// from the centre (or axis) to the ray (Hearn & Baker; Ray Tracing Gems,
    /// ch. 7), with the textbook roots. Sphere and cylinder; the other shapes
    /// have no such rewrite and use the plain discriminant.
    HearnBaker,
    /// The Hearn–Baker discriminant with the q-form roots.
    HearnBakerQForm,
    /// The object-space ray, the coefficients and the q-form in `f64`
    /// (the ray through the `f64` inverse of the `f32` matrix), then one
    /// more solve from the ray's point at that root, which keeps the hit
    /// point right far from the origin; `t` and the point rounded to `f32`.
    F64QForm,
    /// pbrt-v4's style: the coefficients and roots as `f32` intervals, the
    /// hit point reprojected onto the surface, and a certified bound on its
    /// error ([`Hit::p_error`](crate::Hit)).
    Interval,
    /// Certified answers. Quadrics: every decision (the sign of the
    /// discriminant, a root in `(0, tmax]`, which root, the z, radius and φ
    /// clipping) is taken on `f64` balls that hold the exact values
    /// ([`crate::numeric::Ball`]); a ray any of them leaves undecided is
    /// answered by the exact reference (feature `reference`; without it, by
    /// [`Method::F64QForm`]). A decided hit's `t` is the `f64` q-form's root,
    /// inside a certified ball that rounds to one `f32` (so `t` is correctly
    /// rounded), its point within its certified box; an escalated hit's `t`
    /// and point are the reference's, correctly rounded. Triangles: the edge functions, the
    /// range of `t` and its rounding decided in `f64` under a forward error
    /// bound, the exact rational test where the bound cannot decide, and of
    /// two triangles at the same rounded `t` the exactly nearer; `t` and the
    /// point correctly rounded.
    Certified,
    /// Triangles: the lecture's algebraic method, the ray against the plane,
    /// then the point inside the three edges.
    Algebraic,
    /// Triangles: the parametric method, `o + t d = (1−u−v) p0 + u p1 + v p2`
    /// solved by Cramer's rule with full determinants.
    Cramer,
    /// Triangles: Möller–Trumbore's fast minimum-storage test.
    MollerTrumbore,
    /// Triangles: the watertight test of Woop, Benthin and Wald (2013), with
    /// pbrt-v4's `f64` recomputation of an edge function that is exactly 0.
    Watertight,
}

impl Method {
    /// Every method, in the order reports list them.
    pub const ALL: [Method; 12] = [
        Method::Textbook,
        Method::QForm,
        Method::Geometric,
        Method::HearnBaker,
        Method::HearnBakerQForm,
        Method::F64QForm,
        Method::Interval,
        Method::Certified,
        Method::Algebraic,
        Method::Cramer,
        Method::MollerTrumbore,
        Method::Watertight,
    ];

    /// The quadric methods (the others are triangle methods).
    pub const QUADRIC: [Method; 8] = [
        Method::Textbook,
        Method::QForm,
        Method::Geometric,
        Method::HearnBaker,
        Method::HearnBakerQForm,
        Method::F64QForm,
        Method::Interval,
        Method::Certified,
    ];

    /// The triangle methods ([`Method::Certified`] is one of the quadric
    /// methods too).
    pub const TRIANGLE: [Method; 5] = [
        Method::Algebraic,
        Method::Cramer,
        Method::MollerTrumbore,
        Method::Watertight,
        Method::Certified,
    ];

    /// Whether the method works on the ray with its direction scaled by a
    /// power of two ([`crate::Ray::unit_scaled`]): every method but the
    /// certified one, whose `f64` arithmetic has the range and whose `t`,
    /// rounded for a scaled ray among the `f32` subnormals, would not be the
    /// rounding of the ray's own `t`.
    #[must_use]
    pub fn scales_the_ray(self) -> bool {
        self != Method::Certified
    }

    /// Whether this is a method for triangles only (quadrics then use the
    /// q-form).
    #[must_use]
    pub fn is_triangle_method(self) -> bool {
        matches!(
            self,
            Method::Algebraic | Method::Cramer | Method::MollerTrumbore | Method::Watertight
        )
    }

    /// The method a quadric is intersected by when `self` is asked for:
    /// `self` for a quadric method, [`Method::QForm`] for a triangle method.
    /// Every quadric goes through this one mapping, and
    /// [`crate::scene::Scene::method_notes`] says where it applies.
    #[must_use]
    pub fn on_quadric(self) -> Method {
        match self {
            Method::Textbook
            | Method::QForm
            | Method::Geometric
            | Method::HearnBaker
            | Method::HearnBakerQForm
            | Method::F64QForm
            | Method::Interval
            | Method::Certified => self,
            Method::Algebraic | Method::Cramer | Method::MollerTrumbore | Method::Watertight => {
                Method::QForm
            }
        }
    }

    /// The method a triangle is tested by when `self` is asked for: `self`
    /// for a triangle method and for [`Method::Certified`],
    /// [`Method::Watertight`] for the other quadric methods.
    #[must_use]
    pub fn on_triangle(self) -> Method {
        match self {
            Method::Algebraic
            | Method::Cramer
            | Method::MollerTrumbore
            | Method::Watertight
            | Method::Certified => self,
            Method::Textbook
            | Method::QForm
            | Method::Geometric
            | Method::HearnBaker
            | Method::HearnBakerQForm
            | Method::F64QForm
            | Method::Interval => Method::Watertight,
        }
    }

    /// The name used on the command line and in reports.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Method::Textbook => "textbook",
            Method::QForm => "qform",
            Method::Geometric => "geometric",
            Method::HearnBaker => "hearn-baker",
            Method::HearnBakerQForm => "hearn-baker-qform",
            Method::F64QForm => "f64-qform",
            Method::Interval => "interval",
            Method::Certified => "certified",
            Method::Algebraic => "algebraic",
            Method::Cramer => "cramer",
            Method::MollerTrumbore => "moller-trumbore",
            Method::Watertight => "watertight",
        }
    }

    /// One line saying what the method is.
    #[must_use]
    pub fn describe(self) -> &'static str {
        match self {
            Method::Textbook => "textbook quadratic formula (-b -+ sqrt(b^2-4ac)) / 2a",
            Method::QForm => "q = -(b + sign(b) sqrt(disc))/2, t0 = q/a, t1 = c/q (pbrt)",
            Method::Geometric => "closest approach and chord (spheres; others use qform)",
            Method::HearnBaker => "discriminant 4a(r^2 - |l|^2), textbook roots (sphere, cylinder)",
            Method::HearnBakerQForm => {
                "discriminant 4a(r^2 - |l|^2), q-form roots (sphere, cylinder)"
            }
            Method::F64QForm => "object-space ray, coefficients and q-form in f64, then one more solve",
            Method::Interval => "f32 intervals, reprojection, certified hit-point bound (pbrt-v4)",
            Method::Certified => {
                "every decision under a certified f64 bound, the undecided rays by the exact reference"
            }
            Method::Algebraic => "triangles: ray against the plane, then inside the three edges",
            Method::Cramer => "triangles: barycentric system solved by Cramer's rule",
            Method::MollerTrumbore => "triangles: Moller-Trumbore fast minimum storage",
            Method::Watertight => {
                "triangles: watertight (Woop, Benthin, Wald 2013), edge functions in f64"
            }
        }
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A method name that is not one of [`Method::ALL`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UnknownMethod(pub String);

impl fmt::Display for UnknownMethod {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let names: Vec<_> = Method::ALL.iter().map(|m| m.name()).collect();
        write!(
            f,
            "unknown method '{}' (known: {})",
            self.0,
            names.join(", ")
        )
    }
}

impl std::error::Error for UnknownMethod {}

impl FromStr for Method {
    type Err = UnknownMethod;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Method::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| UnknownMethod(s.to_string()))
    }
}
