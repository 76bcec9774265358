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

    /// The same ray with its direction scaled by a power of two, `2^−e`,
    /// so that its largest component's magnitude is in `[1, 2)`, and `tmax`
    /// by `2^e` (rounded up where it must round), with the [`DirScale`]
    /// that turns a `t` of the scaled ray back into a `t` of this one
    /// (multiplying by `2^−e`).
    ///
    /// Scaling by a power of two is exact in binary floating point, short of
    /// overflow and underflow, so a method run on the scaled ray does what it
    /// would do on this one, only without the overflow and underflow that a
    /// very long or very short direction causes (`d·d` of a direction of
    /// 10⁻²³ is 0 in `f32`): every method's answer is then the same for `d`
    /// and for `2^k·d`, `t` scaled by `2^−k`. A zero or non-finite direction
    /// is left as it is.
    #[must_use]
    pub fn unit_scaled(&self) -> (Ray, DirScale) {
        let m = self.d.abs().max_element();
        if !(m > 0.0 && m.is_finite()) {
            return (*self, DirScale(0));
        }
        let e = if m >= f32::MIN_POSITIVE {
            ((m.to_bits() >> 23) & 0xff) as i32 - 127
        } else {
            // a subnormal: its exponent read in f64, where it is normal
            ((f64::from(m).to_bits() >> 52) & 0x7ff) as i32 - 1023
        };
        if e == 0 {
            return (*self, DirScale(0));
        }
        // the same significands, the largest now between 1 and 2: exact in
        // f32 when 2^−e is a normal f32 (a smaller component that falls into
        // the subnormals rounds once, as it would from f64), else in f64
        let d = if (-126..=127).contains(&-e) {
            self.d * f32::from_bits(((127 - e) as u32) << 23)
        } else {
            (self.d.as_dvec3() * pow2(-e)).as_vec3()
        };
        let tmax = if self.tmax.is_finite() {
            let exact = f64::from(self.tmax) * pow2(e);
            let t = exact as f32;
            if f64::from(t) < exact {
                crate::numeric::next_up(t)
            } else {
                t
            }
        } else {
            self.tmax
        };
        (Ray { o: self.o, d, tmax }, DirScale(-e))
    }

    /// [`Ray::unit_scaled`] when `scale`, else the ray as it is (scale 1).
    /// The certified method does not scale: its `f64` arithmetic has the
    /// range, and a `t` rounded to `f32` for the scaled ray is not the
    /// rounding of the ray's own `t` when either falls among the `f32`
    /// subnormals.
    #[must_use]
    pub fn unit_scaled_if(&self, scale: bool) -> (Ray, DirScale) {
        if scale {
            self.unit_scaled()
        } else {
            (*self, DirScale(0))
        }
    }

    /// Whether the ray can be traced: a finite origin, a finite non-zero
    /// direction, and a `tmax` that is not NaN (it may be `+inf`).
    #[must_use]
    pub fn is_valid(&self) -> bool {
        self.o.is_finite() && self.d.is_finite() && self.d != Vec3::ZERO && !self.tmax.is_nan()
    }
}

/// `2^e` in `f64` (for `e` in `−1022..=1023`).
fn pow2(e: i32) -> f64 {
    f64::from_bits(((1023 + e) as u64) << 52)
}

/// A power of two, `2^s`, by which a `t` of a ray scaled by
/// [`Ray::unit_scaled`] multiplies into a `t` of the ray it came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DirScale(pub i32);

impl DirScale {
    /// The scale that follows `self` and then `then` (a ray scaled twice).
    #[must_use]
    pub fn then(self, then: DirScale) -> DirScale {
        DirScale(self.0 + then.0)
    }

    /// `t` of the scaled ray as a `t` of the original: `t·2^s`, exact unless
    /// it leaves the range of `f32` (then correctly rounded: to 0, to a
    /// subnormal, or to infinity).
    #[must_use]
    pub fn t(self, t: f32) -> f32 {
        if self.0 == 0 {
            return t;
        }
        if (-126..=127).contains(&self.0) {
            // one rounding either way: a product by a normal power of two is
            // exact in f32 unless it leaves the normal range, and then it is
            // rounded once, as the f64 path rounds it
            return t * f32::from_bits(((127 + self.0) as u32) << 23);
        }
        // two steps, each within f64's exponent range for any f32 t and e
        let half = self.0 / 2;
        (f64::from(t) * pow2(half) * pow2(self.0 - half)) as f32
    }

    /// [`DirScale::t`] for an `f64` parameter.
    #[must_use]
    pub fn t64(self, t: f64) -> f64 {
        let half = self.0 / 2;
        t * pow2(half) * pow2(self.0 - half)
    }
}
