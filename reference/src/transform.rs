//! The object-to-world matrix as the scene gives it (its `f32` values) and
//! its exact inverse, in rationals.

use std::cmp::Ordering;

use rug::Rational;

use crate::{q, ReferenceError};

/// An affine map `x ↦ L x + t` with exact rational entries, and its inverse.
#[derive(Clone, Debug)]
pub struct Affine {
    /// The linear part, row-major.
    pub l: [[Rational; 3]; 3],
    /// The translation.
    pub t: [Rational; 3],
    /// The exact inverse of `l`, row-major.
    pub inv: [[Rational; 3]; 3],
    /// The sign of `det l` (negative: the map mirrors).
    pub det_sign: Ordering,
}

impl Affine {
    /// From a column-major 4×4 `f32` matrix (glam's layout). Errors for a
    /// projective bottom row, non-finite entries or a singular linear part.
    pub fn from_cols(m: &[f32; 16]) -> Result<Affine, ReferenceError> {
        let e = |row: usize, col: usize| q(m[col * 4 + row]);
        for (i, want) in [0.0f32, 0.0, 0.0, 1.0].iter().enumerate() {
            if m[i * 4 + 3] != *want {
                return Err(ReferenceError::Projective);
            }
        }
        let mut l: [[Rational; 3]; 3] = Default::default();
        let mut t: [Rational; 3] = Default::default();
        for (r, row) in l.iter_mut().enumerate() {
            for (c, x) in row.iter_mut().enumerate() {
                *x = e(r, c)?;
            }
            t[r] = e(r, 3)?;
        }
        let cof = |r0: usize, r1: usize, c0: usize, c1: usize| {
            Rational::from(&l[r0][c0] * &l[r1][c1]) - Rational::from(&l[r0][c1] * &l[r1][c0])
        };
        // adjugate: inv[i][j] = cofactor(j, i) / det
        let c = [
            [cof(1, 2, 1, 2), -cof(1, 2, 0, 2), cof(1, 2, 0, 1)],
            [-cof(0, 2, 1, 2), cof(0, 2, 0, 2), -cof(0, 2, 0, 1)],
            [cof(0, 1, 1, 2), -cof(0, 1, 0, 2), cof(0, 1, 0, 1)],
        ];
        let det = Rational::from(&l[0][0] * &c[0][0])
            + Rational::from(&l[0][1] * &c[0][1])
            + Rational::from(&l[0][2] * &c[0][2]);
        if det.cmp0() == Ordering::Equal {
            return Err(ReferenceError::Singular);
        }
        let mut inv: [[Rational; 3]; 3] = Default::default();
        for (i, row) in inv.iter_mut().enumerate() {
            for (j, x) in row.iter_mut().enumerate() {
                *x = Rational::from(&c[j][i] / &det);
            }
        }
        Ok(Affine {
            det_sign: det.cmp0(),
            l,
            t,
            inv,
        })
    }

    /// `L⁻¹ (p − t)`: a world point in object space, exactly.
    pub fn to_object_point(&self, p: &[Rational; 3]) -> [Rational; 3] {
        let d: [Rational; 3] = std::array::from_fn(|i| Rational::from(&p[i] - &self.t[i]));
        self.to_object_vector(&d)
    }

    /// `L⁻¹ v`: a world vector in object space, exactly.
    pub fn to_object_vector(&self, v: &[Rational; 3]) -> [Rational; 3] {
        std::array::from_fn(|i| {
            Rational::from(&self.inv[i][0] * &v[0])
                + Rational::from(&self.inv[i][1] * &v[1])
                + Rational::from(&self.inv[i][2] * &v[2])
        })
    }

    /// `L p + t`: an object point in world space, exactly.
    pub fn to_world_point(&self, p: &[Rational; 3]) -> [Rational; 3] {
        std::array::from_fn(|i| {
            Rational::from(&self.l[i][0] * &p[0])
                + Rational::from(&self.l[i][1] * &p[1])
                + Rational::from(&self.l[i][2] * &p[2])
                + &self.t[i]
        })
    }
}
