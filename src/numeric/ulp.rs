/// `x` rounded up to `f32`: the nearest `f32` at or above it.
#[must_use]
pub fn f32_up(x: f64) -> f32 {
    let r = x as f32;
    if f64::from(r) < x {
        next_up(r)
    } else {
        r
    }
}

/// The next `f32` above `x` (`+inf` stays, NaN stays, `-0` and `+0` both go to
/// the smallest positive subnormal).
#[must_use]
pub fn next_up(x: f32) -> f32 {
    if x.is_nan() || x == f32::INFINITY {
        return x;
    }
    if x == 0.0 {
        return f32::from_bits(1);
    }
    let b = x.to_bits();
    f32::from_bits(if x > 0.0 { b + 1 } else { b - 1 })
}

/// The next `f32` below `x` (the mirror of [`next_up`]).
#[must_use]
pub fn next_down(x: f32) -> f32 {
    -next_up(-x)
}

/// How many `f32` values lie between `a` and `b` (0 when equal, `+0 == -0`);
/// `u32::MAX` when either is NaN.
#[must_use]
pub fn ulps_between(a: f32, b: f32) -> u32 {
    if a.is_nan() || b.is_nan() {
        return u32::MAX;
    }
    // Map the sign-magnitude bit patterns onto a monotone integer line.
    fn key(x: f32) -> i64 {
        let b = x.to_bits() as i64;
        if b & 0x8000_0000 != 0 {
            -(b & 0x7fff_ffff)
        } else {
            b
        }
    }
    (key(a) - key(b)).unsigned_abs().min(u32::MAX as u64) as u32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ulp_steps() {
        assert_eq!(next_up(1.0), 1.0 + f32::EPSILON);
        assert_eq!(next_down(1.0), 1.0 - f32::EPSILON / 2.0);
        assert_eq!(ulps_between(1.0, next_up(next_up(1.0))), 2);
        assert_eq!(ulps_between(0.0, -0.0), 0);
        assert_eq!(ulps_between(f32::from_bits(1), -f32::from_bits(1)), 2);
        assert_eq!(next_up(-f32::from_bits(1)), -0.0);
    }
}
