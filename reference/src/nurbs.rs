//! NURBS surfaces evaluated exactly in rationals.
//!
//! The B-spline basis by the Cox–de Boor recursion (a different algorithm
//! from the `f32` path's de Boor triangle), on the exact values of the `f32`
//! knots, weights, control points and parameters: only `+ − × ÷` are needed,
//! so the point, its partial derivatives (the quotient rule on the
//! homogeneous sums) and its world-space image are exact rationals, rounded
//! correctly to `f32` at the end.

use rug::Rational;

use crate::interval::{Iv, Rounded};
use crate::transform::Affine;
use crate::{q, ReferenceError};

/// A NURBS surface as the `f32` path stores it: orders, knot vectors,
/// `nu × nv` homogeneous control points `(x, y, z, w)` with `u` fastest (the
/// point is `(x/w, y/w, z/w)`), and the object-to-world matrix (column-major).
#[derive(Clone, Debug, PartialEq)]
pub struct NurbsQuery {
    /// Order (degree + 1) in `u`.
    pub uorder: usize,
    /// Order in `v`.
    pub vorder: usize,
    /// `nu + uorder` knots.
    pub uknots: Vec<f32>,
    /// `nv + vorder` knots.
    pub vknots: Vec<f32>,
    /// Control points in `u`.
    pub nu: usize,
    /// Control points in `v`.
    pub nv: usize,
    /// Homogeneous control points, `u` fastest.
    pub cp: Vec<[f32; 4]>,
    /// Object to world, column-major.
    pub object_to_world: [f32; 16],
}

/// The exact surface point at one `(u, v)`.
#[derive(Clone, Debug, PartialEq)]
pub struct NurbsPoint {
    /// The object-space point.
    pub p: [Rational; 3],
    /// ∂p/∂u in object space.
    pub dpdu: [Rational; 3],
    /// ∂p/∂v in object space.
    pub dpdv: [Rational; 3],
    /// The world-space point, exactly `M·p`.
    pub world: [Rational; 3],
}

impl NurbsPoint {
    /// The world point correctly rounded to `f32` and `f64`.
    pub fn world_rounded(&self) -> Result<[Rounded; 3], ReferenceError> {
        let r = |x: &Rational| correctly_rounded(x);
        Ok([r(&self.world[0])?, r(&self.world[1])?, r(&self.world[2])?])
    }
}

/// The correct rounding of a rational to `f32` and `f64`, by enclosures of
/// rising precision (64 to 4096 bits).
pub fn correctly_rounded(x: &Rational) -> Result<Rounded, ReferenceError> {
    let mut prec = 64;
    while prec <= 4096 {
        if let Some(r) = Iv::rational(x, prec).round() {
            return Ok(r);
        }
        prec *= 2;
    }
    Err(ReferenceError::Undecided { precision: 4096 })
}

/// The basis functions of one direction at `t`, and their derivatives.
struct Basis {
    n: Vec<Rational>,
    dn: Vec<Rational>,
}

/// `a / b`, with `0/0 = 0` as the Cox–de Boor recursion needs for repeated knots.
fn ratio(a: Rational, b: &Rational) -> Rational {
    if *b == 0 {
        Rational::new()
    } else {
        a / b
    }
}

/// The basis of degree `order − 1` over `knots` at `t`, for the `count`
/// control points. The degree-0 functions are 1 on the span `[k_j, k_{j+1})`
/// chosen as the last non-empty one, among `j = order−1 .. count−1`, with
/// `k_j <= t` (so the right end of the valid range belongs to the last span).
fn basis(knots: &[Rational], order: usize, count: usize, t: &Rational) -> Basis {
    let p = order - 1;
    let m = knots.len();
    let span = (p..count)
        .rev()
        .find(|&j| knots[j] < knots[j + 1] && knots[j] <= *t)
        .unwrap_or(p);
    // degree 0 over all m − 1 intervals
    let mut n: Vec<Rational> = (0..m - 1)
        .map(|j| Rational::from(u8::from(j == span)))
        .collect();
    let mut lower = n.clone();
    for d in 1..=p {
        lower = n.clone();
        n = (0..m - 1 - d)
            .map(|i| {
                let left = ratio(
                    Rational::from(t - &knots[i]) * &lower[i],
                    &Rational::from(&knots[i + d] - &knots[i]),
                );
                let right = ratio(
                    Rational::from(&knots[i + d + 1] - t) * &lower[i + 1],
                    &Rational::from(&knots[i + d + 1] - &knots[i + 1]),
                );
                left + right
            })
            .collect();
    }
    // N'_{i,p} = p·N_{i,p−1}/(k_{i+p} − k_i) − p·N_{i+1,p−1}/(k_{i+p+1} − k_{i+1})
    let pq = Rational::from(p as u32);
    let dn = (0..count)
        .map(|i| {
            let a = ratio(
                Rational::from(&pq * &lower[i]),
                &Rational::from(&knots[i + p] - &knots[i]),
            );
            let b = ratio(
                Rational::from(&pq * &lower[i + 1]),
                &Rational::from(&knots[i + p + 1] - &knots[i + 1]),
            );
            a - b
        })
        .collect();
    n.truncate(count);
    Basis { n, dn }
}

/// The exact point and derivatives of the surface at the `f32` parameters
/// `(u, v)`. Errors: non-finite input, counts that do not match, an order
/// below 2, a singular or projective matrix, a zero homogeneous weight at
/// the point.
pub fn nurbs_point(s: &NurbsQuery, u: f32, v: f32) -> Result<NurbsPoint, ReferenceError> {
    let bad = |m: &str| ReferenceError::Degenerate(m.to_string());
    if s.uorder < 2 || s.vorder < 2 || s.uorder > s.nu || s.vorder > s.nv {
        return Err(bad("an order below 2 or above the control point count"));
    }
    if s.uknots.len() != s.nu + s.uorder
        || s.vknots.len() != s.nv + s.vorder
        || s.cp.len() != s.nu * s.nv
    {
        return Err(bad("counts do not match"));
    }
    let rat = |xs: &[f32]| xs.iter().map(|&x| q(x)).collect::<Result<Vec<_>, _>>();
    let (uk, vk) = (rat(&s.uknots)?, rat(&s.vknots)?);
    let (bu, bv) = (
        basis(&uk, s.uorder, s.nu, &q(u)?),
        basis(&vk, s.vorder, s.nv, &q(v)?),
    );
    // homogeneous sums: S, ∂S/∂u, ∂S/∂v, each (x, y, z, w)
    let zero = || std::array::from_fn::<Rational, 4, _>(|_| Rational::new());
    let (mut h, mut hu, mut hv) = (zero(), zero(), zero());
    for j in 0..s.nv {
        for i in 0..s.nu {
            let (a, b) = (&bu.n[i], &bv.n[j]);
            let (da, db) = (&bu.dn[i], &bv.dn[j]);
            if *a == 0 && *b == 0 && *da == 0 && *db == 0 {
                continue;
            }
            let c = s.cp[i + j * s.nu];
            for k in 0..4 {
                let ck = q(c[k])?;
                h[k] += Rational::from(a * b) * &ck;
                hu[k] += Rational::from(da * b) * &ck;
                hv[k] += Rational::from(a * db) * &ck;
            }
        }
    }
    if h[3] == 0 {
        return Err(bad("the homogeneous weight is 0 at the point"));
    }
    let p: [Rational; 3] = std::array::from_fn(|k| Rational::from(&h[k] / &h[3]));
    // the quotient rule: (Sᵤ − p·wᵤ) / w
    let d = |hd: &[Rational; 4]| -> [Rational; 3] {
        std::array::from_fn(|k| (&hd[k] - Rational::from(&p[k] * &hd[3])) / &h[3])
    };
    let (dpdu, dpdv) = (d(&hu), d(&hv));
    let m = Affine::from_cols(&s.object_to_world)?;
    let world = m.to_world_point(&p);
    Ok(NurbsPoint {
        p,
        dpdu,
        dpdv,
        world,
    })
}
