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
}

impl Method {
    /// Every method, in the order reports list them.
    pub const ALL: [Method; 3] = [Method::Textbook, Method::QForm, Method::Geometric];

    /// The name used on the command line and in reports.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Method::Textbook => "textbook",
            Method::QForm => "qform",
            Method::Geometric => "geometric",
        }
    }

    /// One line saying what the method is.
    #[must_use]
    pub fn describe(self) -> &'static str {
        match self {
            Method::Textbook => "textbook quadratic formula (-b -+ sqrt(b^2-4ac)) / 2a",
            Method::QForm => "q = -(b + sign(b) sqrt(disc))/2, t0 = q/a, t1 = c/q (pbrt)",
            Method::Geometric => "closest approach and chord (spheres; others use qform)",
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
