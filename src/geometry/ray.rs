use glam::Vec3;

/// A ray `o + t·d` for `0 < t <= tmax`.
///
/// The direction is kept as given, not normalized: `t` is measured in units of
/// `|d|`, which is what lets a transformed ray keep the same `t` in every space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    /// Origin.
    pub o: Vec3,
    /// Direction, as given (not normalized).
    pub d: Vec3,
    /// The largest parameter that counts as a hit; `f32::INFINITY` for none.
    pub tmax: f32,
}

impl Ray {
    /// A ray with no upper limit on `t`.
    #[must_use]
    pub fn new(o: Vec3, d: Vec3) -> Self {
        Self {
            o,
            d,
            tmax: f32::INFINITY,
        }
    }

    /// A ray with an upper limit on `t`.
    #[must_use]
    pub fn with_tmax(o: Vec3, d: Vec3, tmax: f32) -> Self {
        Self { o, d, tmax }
    }

    /// The point `o + t·d`, rounded once per operation in `f32`.
    #[must_use]
    pub fn at(&self, t: f32) -> Vec3 {
        self.o + self.d * t
    }

    /// Whether the ray can be traced: a finite origin, a finite non-zero
    /// direction, and a `tmax` that is not NaN (it may be `+inf`).
    #[must_use]
    pub fn is_valid(&self) -> bool {
        self.o.is_finite() && self.d.is_finite() && self.d != Vec3::ZERO && !self.tmax.is_nan()
    }
}
