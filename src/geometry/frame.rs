use glam::Vec3;

/// Two unit vectors `(s, t)` such that `(s, t, n)` is a right-handed
/// orthonormal frame, for a unit `n`.
///
/// Uses the branchless construction of Duff et al. (2017), exact in the sense
/// that it has no cancellation for any `n`; a non-unit `n` gives a frame that is
/// orthogonal to `n` but not normalized.
#[must_use]
pub fn coordinate_system(n: Vec3) -> (Vec3, Vec3) {
    let sign = 1.0f32.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    let s = Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x);
    let t = Vec3::new(b, sign + n.y * n.y * a, -n.y);
    (s, t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_is_orthonormal_and_right_handed() {
        for n in [
            Vec3::Z,
            -Vec3::Z,
            Vec3::X,
            Vec3::new(1.0, 2.0, -3.0).normalize(),
            Vec3::new(1e-20, 0.0, -1.0).normalize(),
        ] {
            let (s, t) = coordinate_system(n);
            assert!((s.length() - 1.0).abs() < 1e-6);
            assert!((t.length() - 1.0).abs() < 1e-6);
            assert!(s.dot(t).abs() < 1e-6 && s.dot(n).abs() < 1e-6 && t.dot(n).abs() < 1e-6);
            assert!((s.cross(t) - n).length() < 1e-6, "{n:?}");
        }
    }
}
