//! Ray against each quadric, exactly: the roots as numbers `a + b√D`, every
//! decision (which root, clipped or not) made exactly or on rigorous
//! intervals, every output rounded correctly by raising the precision until
//! the rounding is certain (Ziv's strategy).

use std::cmp::Ordering;

use rug::Rational;

use crate::interval::{Iv, Rounded};
use crate::surd::Surd;
use crate::transform::Affine;
use crate::{q, ReferenceError};

/// A quadric as the scene stores it: its `f32` parameters, angles in radians.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ShapeIn {
    /// `x² + y² + z² = r²`, `zmin <= z <= zmax`, `φ <= phimax`.
    Sphere {
        /// Radius.
        radius: f32,
        /// Lower clip (already clamped to `[-r, r]`).
        zmin: f32,
        /// Upper clip.
        zmax: f32,
        /// Largest azimuth, radians.
        phimax: f32,
    },
    /// `x² + y² = r²`, `zmin <= z <= zmax`.
    Cylinder {
        /// Radius.
        radius: f32,
        /// Lower end.
        zmin: f32,
        /// Upper end.
        zmax: f32,
        /// Largest azimuth, radians.
        phimax: f32,
    },
    /// `z = height`, `innerradius <= ρ <= radius`.
    Disk {
        /// Height of the plane.
        height: f32,
        /// Outer radius.
        radius: f32,
        /// Inner radius.
        inner_radius: f32,
        /// Largest azimuth, radians.
        phimax: f32,
    },
    /// `x² + y² = (r/h)²(z − h)²`, `0 <= z <= h`.
    Cone {
        /// Apex height.
        height: f32,
        /// Base radius.
        radius: f32,
        /// Largest azimuth, radians.
        phimax: f32,
    },
    /// `z = zmax (x² + y²)/r²`, `zmin <= z <= zmax`.
    Paraboloid {
        /// Radius at `zmax`.
        radius: f32,
        /// Lower clip.
        zmin: f32,
        /// Upper clip.
        zmax: f32,
        /// Largest azimuth, radians.
        phimax: f32,
    },
    /// The segment `p1 → p2` swept about z; φ is measured from the segment's
    /// own point at each height.
    Hyperboloid {
        /// First end.
        p1: [f32; 3],
        /// Second end.
        p2: [f32; 3],
        /// Largest azimuth, radians.
        phimax: f32,
    },
}

/// A ray: `f32` origin, direction (as given) and `tmax`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RayIn {
    /// Origin.
    pub o: [f32; 3],
    /// Direction.
    pub d: [f32; 3],
    /// Largest `t` that counts (`+inf` for none).
    pub tmax: f32,
}

/// One question: a ray, a shape, and how the shape is placed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Query {
    /// The world-space ray.
    pub ray: RayIn,
    /// The shape in its object space.
    pub shape: ShapeIn,
    /// Its object-to-world matrix, column-major, as stored in `f32`.
    pub object_to_world: [f32; 16],
    /// `ReverseOrientation` was in effect.
    pub reverse_orientation: bool,
}

/// Which root of the ray equation was hit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Root {
    /// The smaller root (or the only one).
    Near,
    /// The larger root.
    Far,
}

/// Why a ray misses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Miss {
    /// The ray never crosses the surface (no real root).
    NoCrossing,
    /// Every crossing is at `t <= 0` or beyond `tmax`.
    OutOfRange,
    /// Every crossing in `(0, tmax]` is clipped away.
    Clipped,
}

/// The exact classification of a ray against a shape.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Classification {
    /// No hit.
    Miss(Miss),
    /// A hit on `root`; `near_clipped` says the near root was in range but
    /// clipped, so the far root was taken.
    Hit {
        /// Which root.
        root: Root,
        /// The near root was in `(0, tmax]` and clipped.
        near_clipped: bool,
    },
}

/// The correctly rounded answers at a hit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HitValues {
    /// The ray parameter.
    pub t: Rounded,
    /// The world-space point `o + t·d`.
    pub p: [Rounded; 3],
    /// The unit world-space geometric normal, oriented as the shape's
    /// outward normal, flipped once for ReverseOrientation and once for a
    /// mirroring transform.
    pub n: [Rounded; 3],
    /// Parametric u.
    pub u: Rounded,
    /// Parametric v.
    pub v: Rounded,
}

/// The reference answer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Answer {
    /// Hit or miss, which root, clipped or not.
    pub class: Classification,
    /// The values, on a hit.
    pub hit: Option<HitValues>,
    /// Every root of the ray equation (in or out of range), increasing.
    pub roots: [Option<Rounded>; 2],
    /// The MPFR precision (bits) at which every decision and rounding was certain.
    pub precision: u32,
}

/// Where Ziv's strategy starts and where it gives up.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Precision {
    /// Bits of the first attempt.
    pub start: u32,
    /// Bits past which the answer is "undecided".
    pub cap: u32,
}

impl Default for Precision {
    fn default() -> Self {
        Self {
            start: 64,
            cap: 4096,
        }
    }
}

/// The shape in rationals.
enum Shape {
    Sphere {
        r: Rational,
        zmin: Rational,
        zmax: Rational,
    },
    Cylinder {
        r: Rational,
        zmin: Rational,
        zmax: Rational,
    },
    Disk {
        h: Rational,
        r: Rational,
        ri: Rational,
    },
    Cone {
        h: Rational,
        k: Rational,
    },
    Paraboloid {
        k: Rational,
        zmin: Rational,
        zmax: Rational,
    },
    Hyperboloid {
        p1: [Rational; 3],
        p2: [Rational; 3],
        alpha: Rational,
        beta: Rational,
        gamma: Rational,
    },
}

fn sq(x: &Rational) -> Rational {
    Rational::from(x * x)
}

fn r(n: i32) -> Rational {
    Rational::from(n)
}

impl Shape {
    fn new(s: &ShapeIn) -> Result<(Shape, Rational), ReferenceError> {
        let positive = |x: &Rational, what: &str| {
            if x.cmp0() == Ordering::Greater {
                Ok(())
            } else {
                Err(ReferenceError::Degenerate(format!(
                    "{what} must be positive"
                )))
            }
        };
        Ok(match *s {
            ShapeIn::Sphere {
                radius,
                zmin,
                zmax,
                phimax,
            } => {
                let rr = q(radius)?;
                positive(&rr, "radius")?;
                (
                    Shape::Sphere {
                        r: rr,
                        zmin: q(zmin)?,
                        zmax: q(zmax)?,
                    },
                    q(phimax)?,
                )
            }
            ShapeIn::Cylinder {
                radius,
                zmin,
                zmax,
                phimax,
            } => {
                let rr = q(radius)?;
                positive(&rr, "radius")?;
                (
                    Shape::Cylinder {
                        r: rr,
                        zmin: q(zmin)?,
                        zmax: q(zmax)?,
                    },
                    q(phimax)?,
                )
            }
            ShapeIn::Disk {
                height,
                radius,
                inner_radius,
                phimax,
            } => {
                let rr = q(radius)?;
                positive(&rr, "radius")?;
                (
                    Shape::Disk {
                        h: q(height)?,
                        r: rr,
                        ri: q(inner_radius)?,
                    },
                    q(phimax)?,
                )
            }
            ShapeIn::Cone {
                height,
                radius,
                phimax,
            } => {
                let (h, rr) = (q(height)?, q(radius)?);
                positive(&h, "height")?;
                positive(&rr, "radius")?;
                let k = Rational::from(&rr * &rr) / sq(&h);
                (Shape::Cone { h, k }, q(phimax)?)
            }
            ShapeIn::Paraboloid {
                radius,
                zmin,
                zmax,
                phimax,
            } => {
                let (rr, zmax) = (q(radius)?, q(zmax)?);
                positive(&rr, "radius")?;
                positive(&zmax, "zmax")?;
                let k = Rational::from(&zmax / &sq(&rr));
                (
                    Shape::Paraboloid {
                        k,
                        zmin: q(zmin)?,
                        zmax,
                    },
                    q(phimax)?,
                )
            }
            ShapeIn::Hyperboloid { p1, p2, phimax } => {
                let a: [Rational; 3] = [q(p1[0])?, q(p1[1])?, q(p1[2])?];
                let b: [Rational; 3] = [q(p2[0])?, q(p2[1])?, q(p2[2])?];
                let d: [Rational; 3] = std::array::from_fn(|i| Rational::from(&b[i] - &a[i]));
                if d[2].cmp0() == Ordering::Equal {
                    return Err(ReferenceError::Degenerate("p1.z = p2.z".into()));
                }
                // rho²(v) = A v² + B v + C along the segment, v = (z − p1.z)/dz
                let big_a = sq(&d[0]) + sq(&d[1]);
                let big_b = (Rational::from(&a[0] * &d[0]) + Rational::from(&a[1] * &d[1])) * r(2);
                let big_c = sq(&a[0]) + sq(&a[1]);
                if big_a.cmp0() == Ordering::Equal && big_c.cmp0() == Ordering::Equal {
                    return Err(ReferenceError::Degenerate(
                        "the segment lies on the axis".into(),
                    ));
                }
                let dz2 = sq(&d[2]);
                let alpha = Rational::from(&big_a / &dz2);
                let beta =
                    Rational::from(&big_b / &d[2]) - Rational::from(&big_a * &a[2]) * r(2) / &dz2;
                let gamma = big_c + Rational::from(&big_a * &sq(&a[2])) / &dz2
                    - Rational::from(&big_b * &a[2]) / &d[2];
                (
                    Shape::Hyperboloid {
                        p1: a,
                        p2: b,
                        alpha,
                        beta,
                        gamma,
                    },
                    q(phimax)?,
                )
            }
        })
    }

    /// The ray equation's coefficients `(a, b, c)`, or for a plane the single root.
    fn equation(&self, o: &[Rational; 3], d: &[Rational; 3]) -> Equation {
        let dot2 = |u: &[Rational; 3], v: &[Rational; 3]| {
            Rational::from(&u[0] * &v[0]) + Rational::from(&u[1] * &v[1])
        };
        match self {
            Shape::Sphere { r: rad, .. } => {
                let dot3 = |u: &[Rational; 3], v: &[Rational; 3]| {
                    dot2(u, v) + Rational::from(&u[2] * &v[2])
                };
                Equation::Quadratic(dot3(d, d), dot3(o, d) * r(2), dot3(o, o) - sq(rad))
            }
            Shape::Cylinder { r: rad, .. } => {
                Equation::Quadratic(dot2(d, d), dot2(o, d) * r(2), dot2(o, o) - sq(rad))
            }
            Shape::Disk { h, .. } => {
                if d[2].cmp0() == Ordering::Equal {
                    Equation::None
                } else {
                    Equation::Linear(Rational::from(h - &o[2]) / &d[2])
                }
            }
            Shape::Cone { h, k } => {
                let oz = Rational::from(&o[2] - h);
                Equation::Quadratic(
                    dot2(d, d) - Rational::from(k * &sq(&d[2])),
                    (dot2(o, d) - Rational::from(k * &d[2]) * &oz) * r(2),
                    dot2(o, o) - Rational::from(k * &sq(&oz)),
                )
            }
            Shape::Paraboloid { k, .. } => Equation::Quadratic(
                Rational::from(k * &dot2(d, d)),
                Rational::from(k * &dot2(o, d)) * r(2) - &d[2],
                Rational::from(k * &dot2(o, o)) - &o[2],
            ),
            Shape::Hyperboloid {
                alpha, beta, gamma, ..
            } => Equation::Quadratic(
                dot2(d, d) - Rational::from(alpha * &sq(&d[2])),
                (dot2(o, d) - Rational::from(alpha * &d[2]) * &o[2]) * r(2)
                    - Rational::from(beta * &d[2]),
                dot2(o, o)
                    - Rational::from(alpha * &sq(&o[2]))
                    - Rational::from(beta * &o[2])
                    - gamma,
            ),
        }
    }
}

enum Equation {
    None,
    Linear(Rational),
    Quadratic(Rational, Rational, Rational),
}

/// The precision-independent part of a query.
struct Setup {
    shape: Shape,
    phimax: Rational,
    affine: Affine,
    o: [Rational; 3],
    d: [Rational; 3],
    o_obj: [Rational; 3],
    d_obj: [Rational; 3],
    tmax: Option<Rational>,
    radicand: Rational,
    roots: Vec<Surd>,
    flip: bool,
}

/// Answers a query, starting at 64 bits and giving up past 4096.
pub fn intersect(query: &Query) -> Result<Answer, ReferenceError> {
    intersect_with(query, Precision::default())
}

/// Answers a query with the given precision schedule (doubling from `start`).
pub fn intersect_with(query: &Query, prec: Precision) -> Result<Answer, ReferenceError> {
    let s = setup(query)?;
    let mut p = prec.start.max(32);
    loop {
        if let Some(a) = attempt(&s, p) {
            return Ok(a);
        }
        if p >= prec.cap {
            return Err(ReferenceError::Undecided { precision: p });
        }
        p = (p * 2).min(prec.cap);
    }
}

fn setup(query: &Query) -> Result<Setup, ReferenceError> {
    let RayIn { o, d, tmax } = query.ray;
    if tmax.is_nan() {
        return Err(ReferenceError::NonFinite);
    }
    let o: [Rational; 3] = [q(o[0])?, q(o[1])?, q(o[2])?];
    let d: [Rational; 3] = [q(d[0])?, q(d[1])?, q(d[2])?];
    let affine = Affine::from_cols(&query.object_to_world)?;
    let (shape, phimax) = Shape::new(&query.shape)?;
    let o_obj = affine.to_object_point(&o);
    let d_obj = affine.to_object_vector(&d);
    let (radicand, roots) = match shape.equation(&o_obj, &d_obj) {
        Equation::None => (Rational::new(), vec![]),
        Equation::Linear(t) => (Rational::new(), vec![Surd::rational(t, &Rational::new())]),
        Equation::Quadratic(a, b, c) => {
            if a.cmp0() == Ordering::Equal {
                if b.cmp0() == Ordering::Equal {
                    (Rational::new(), vec![])
                } else {
                    (
                        Rational::new(),
                        vec![Surd::rational(-Rational::from(&c / &b), &Rational::new())],
                    )
                }
            } else {
                let disc = sq(&b) - Rational::from(&a * &c) * r(4);
                match disc.cmp0() {
                    Ordering::Less => (disc, vec![]),
                    Ordering::Equal => (
                        disc.clone(),
                        vec![Surd::rational(-Rational::from(&b / &a) / r(2), &disc)],
                    ),
                    Ordering::Greater => {
                        let two_a = Rational::from(&a * 2u32);
                        let base = -Rational::from(&b / &two_a);
                        let coef = Rational::from(1) / &two_a;
                        let lo = Surd {
                            a: base.clone(),
                            b: Rational::from(-&coef),
                            d: disc.clone(),
                        };
                        let hi = Surd {
                            a: base,
                            b: coef,
                            d: disc.clone(),
                        };
                        // for a < 0 the "−√" root is the larger one
                        let roots = if a.cmp0() == Ordering::Greater {
                            vec![lo, hi]
                        } else {
                            vec![hi, lo]
                        };
                        (disc, roots)
                    }
                }
            }
        }
    };
    let orient = match &shape {
        Shape::Hyperboloid { p1, p2, .. } => p2[2] < p1[2],
        _ => false,
    };
    Ok(Setup {
        flip: orient ^ query.reverse_orientation ^ (affine.det_sign == Ordering::Less),
        tmax: tmax.is_finite().then(|| q(tmax)).transpose()?,
        shape,
        phimax,
        affine,
        o,
        d,
        o_obj,
        d_obj,
        radicand,
        roots,
    })
}

/// One attempt at `prec` bits: `None` if a decision or a rounding is not yet certain.
fn attempt(s: &Setup, prec: u32) -> Option<Answer> {
    let mut roots = [None, None];
    for (k, t) in s.roots.iter().enumerate() {
        roots[k] = Some(t.enclose(prec).round()?);
    }
    let miss = |m: Miss, prec: u32| Answer {
        class: Classification::Miss(m),
        hit: None,
        roots,
        precision: prec,
    };
    let in_range: Vec<(usize, &Surd)> = s
        .roots
        .iter()
        .enumerate()
        .filter(|(_, t)| {
            t.sign() == Ordering::Greater
                && s.tmax
                    .as_ref()
                    .is_none_or(|m| t.cmp_rational(m) != Ordering::Greater)
        })
        .collect();
    if s.roots.is_empty() {
        return Some(miss(Miss::NoCrossing, prec));
    }
    if in_range.is_empty() {
        return Some(miss(Miss::OutOfRange, prec));
    }
    let mut near_clipped = false;
    for (index, t) in in_range {
        let p: [Surd; 3] = std::array::from_fn(|i| {
            Surd::rational(s.o_obj[i].clone(), &s.radicand).add(&t.scale(&s.d_obj[i]))
        });
        let (clipped, phi) = clip(s, &p, prec)?;
        if clipped {
            if index == 0 && s.roots.len() == 2 {
                near_clipped = true;
            }
            continue;
        }
        let root = if index == 0 { Root::Near } else { Root::Far };
        let hit = values(s, t, &p, phi, prec)?;
        return Some(Answer {
            class: Classification::Hit { root, near_clipped },
            hit: Some(hit),
            roots,
            precision: prec,
        });
    }
    Some(miss(Miss::Clipped, prec))
}

/// One crossing of a quadric's (clipped) surface along a ray, for
/// constructive solid geometry: see [`crossings`].
#[derive(Clone, Debug)]
pub struct QuadricCrossing {
    /// `t`, correctly rounded.
    pub t: Rounded,
    /// `t`, exactly.
    pub t_exact: Surd,
    /// Whether the shape's implicit function (`x² + y² + z² − r²` for the
    /// sphere, `x² + y² − r²` for the cylinder, the cone's `x² + y² −
    /// (r/h)²(h − z)²`, `z − h` for the disk, in object space) rises along
    /// the ray there: the ray leaves the quadric's inside (or goes up
    /// through a disk).
    pub rising: bool,
}

/// Every root of the ray equation at `t > 0` (the query's `tmax` is not
/// applied) that survives the clipping, increasing: each with its exact
/// and correctly rounded `t` and the direction the implicit function
/// changes in. A double root (the ray tangent) crosses nothing.
pub fn crossings(query: &Query) -> Result<Vec<QuadricCrossing>, ReferenceError> {
    let s = setup(query)?;
    // the sign of F' at each root: a quadratic's leading coefficient (F
    // falls between two roots when it is positive), a disk's d_z
    let slope_up = match s.shape.equation(&s.o_obj, &s.d_obj) {
        Equation::None => return Ok(Vec::new()),
        Equation::Linear(_) => vec![s.d_obj[2].cmp0() == Ordering::Greater],
        Equation::Quadratic(a, b, _) => {
            if a.cmp0() == Ordering::Equal {
                vec![b.cmp0() == Ordering::Greater]
            } else if s.roots.len() == 2 {
                let up = a.cmp0() == Ordering::Greater;
                vec![!up, up]
            } else {
                return Ok(Vec::new());
            }
        }
    };
    let prec = Precision::default();
    let mut p = prec.start.max(32);
    'attempt: loop {
        let mut out = Vec::new();
        for (t, &rising) in s.roots.iter().zip(&slope_up) {
            if t.sign() != Ordering::Greater {
                continue;
            }
            let pt: [Surd; 3] = std::array::from_fn(|i| {
                Surd::rational(s.o_obj[i].clone(), &s.radicand).add(&t.scale(&s.d_obj[i]))
            });
            let (Some((clipped, _)), Some(rt)) = (clip(&s, &pt, p), t.enclose(p).round()) else {
                if p >= prec.cap {
                    return Err(ReferenceError::Undecided { precision: p });
                }
                p = (p * 2).min(prec.cap);
                continue 'attempt;
            };
            if !clipped {
                out.push(QuadricCrossing {
                    t: rt,
                    t_exact: t.clone(),
                    rising,
                });
            }
        }
        return Ok(out);
    }
}

fn exact_value(n: i32) -> Rounded {
    Rounded {
        f32: n as f32,
        f64: n as f64,
    }
}

/// The azimuth of the object-space point (relative to the segment for the
/// hyperboloid) and whether the point is clipped; `None` when the φ
/// comparison is undecided at this precision.
fn clip(s: &Setup, p: &[Surd; 3], prec: u32) -> Option<(bool, Iv)> {
    let z = &p[2];
    let lt = |x: &Surd, b: &Rational| x.cmp_rational(b) == Ordering::Less;
    let gt = |x: &Surd, b: &Rational| x.cmp_rational(b) == Ordering::Greater;
    let (x, y) = (&p[0], &p[1]);
    let z_clipped = match &s.shape {
        Shape::Sphere { r: rad, zmin, zmax } => {
            (*zmin > Rational::from(-rad) && lt(z, zmin)) || (zmax < rad && gt(z, zmax))
        }
        Shape::Cylinder { zmin, zmax, .. } | Shape::Paraboloid { zmin, zmax, .. } => {
            lt(z, zmin) || gt(z, zmax)
        }
        Shape::Disk { r: rad, ri, .. } => {
            let rho2 = x.mul(x).add(&y.mul(y));
            gt(&rho2, &sq(rad)) || lt(&rho2, &sq(ri))
        }
        Shape::Cone { h, .. } => lt(z, &Rational::new()) || gt(z, h),
        Shape::Hyperboloid { p1, p2, .. } => {
            let (lo, hi) = if p1[2] < p2[2] {
                (&p1[2], &p2[2])
            } else {
                (&p2[2], &p1[2])
            };
            lt(z, lo) || gt(z, hi)
        }
    };
    let phi = azimuth(s, p, prec);
    if z_clipped {
        return Some((true, phi));
    }
    let over = phi.gt_rational(&s.phimax)?;
    Some((over, phi))
}

fn azimuth(s: &Setup, p: &[Surd; 3], prec: u32) -> Iv {
    match &s.shape {
        Shape::Hyperboloid { p1, p2, .. } => {
            // the segment's point at this height: pr = p1 + v (p2 − p1)
            let dz = Rational::from(&p2[2] - &p1[2]);
            let v = p[2]
                .add_rational(&Rational::from(-&p1[2]))
                .scale(&(Rational::from(1) / &dz));
            let pr: [Surd; 2] = std::array::from_fn(|i| {
                v.scale(&Rational::from(&p2[i] - &p1[i]))
                    .add_rational(&p1[i])
            });
            let cross = pr[0].mul(&p[1]).sub(&p[0].mul(&pr[1]));
            let dot = p[0].mul(&pr[0]).add(&p[1].mul(&pr[1]));
            Iv::azimuth(
                &dot.enclose(prec),
                &cross.enclose(prec),
                cross.sign(),
                dot.sign(),
            )
        }
        _ => Iv::azimuth(
            &p[0].enclose(prec),
            &p[1].enclose(prec),
            p[1].sign(),
            p[0].sign(),
        ),
    }
}

/// t, p, n, u, v at an unclipped root, rounded; `None` if not yet certain.
fn values(s: &Setup, t: &Surd, p_obj: &[Surd; 3], phi: Iv, prec: u32) -> Option<HitValues> {
    let d = &s.radicand;
    let rat = |x: &Rational| Surd::rational(x.clone(), d);
    let tr = t.enclose(prec).round()?;
    let mut pw = [tr; 3];
    for (i, out) in pw.iter_mut().enumerate() {
        *out = rat(&s.o[i]).add(&t.scale(&s.d[i])).enclose(prec).round()?;
    }
    // the outward gradient in object space
    let [x, y, z] = p_obj;
    let zero = rat(&Rational::new());
    let mut g: [Surd; 3] = match &s.shape {
        Shape::Sphere { .. } => [x.clone(), y.clone(), z.clone()],
        Shape::Cylinder { .. } => [x.clone(), y.clone(), zero.clone()],
        Shape::Disk { .. } => [zero.clone(), zero.clone(), rat(&Rational::from(1))],
        Shape::Cone { h, k } => [
            x.clone(),
            y.clone(),
            z.add_rational(&Rational::from(-h))
                .scale(&Rational::from(-k)),
        ],
        Shape::Paraboloid { k, .. } => [
            x.scale(&Rational::from(k * 2u32)),
            y.scale(&Rational::from(k * 2u32)),
            rat(&Rational::from(-1)),
        ],
        Shape::Hyperboloid { alpha, beta, .. } => [
            x.clone(),
            y.clone(),
            z.scale(&Rational::from(-alpha))
                .add_rational(&-Rational::from(beta / 2u32)),
        ],
    };
    if g.iter().all(|c| c.sign() == Ordering::Equal) {
        // an apex: the axis, pointing away from the base
        g = [zero.clone(), zero.clone(), rat(&Rational::from(1))];
    }
    // world normal: L^{-T} g
    let inv = &s.affine.inv;
    let gw: [Surd; 3] = std::array::from_fn(|i| {
        g[0].scale(&inv[0][i])
            .add(&g[1].scale(&inv[1][i]))
            .add(&g[2].scale(&inv[2][i]))
    });
    let len2 = gw[0]
        .mul(&gw[0])
        .add(&gw[1].mul(&gw[1]))
        .add(&gw[2].mul(&gw[2]));
    let len = len2.enclose(prec).sqrt();
    let mut n = [tr; 3];
    for i in 0..3 {
        let mut c = gw[i].enclose(prec).div(&len);
        if s.flip {
            c = c.neg();
        }
        n[i] = c.round()?;
    }
    let phimax = Iv::rational(&s.phimax, prec);
    let u = phi.div(&phimax).round()?;
    let one = Rational::from(1);
    let v = match &s.shape {
        // at the ends of the z range v is exactly 0 or 1 (θ − θmin would be an
        // interval around 0 whose sign no precision settles)
        Shape::Sphere { zmin, .. } if z.cmp_rational(zmin) == Ordering::Equal => exact_value(0),
        Shape::Sphere { zmax, .. } if z.cmp_rational(zmax) == Ordering::Equal => exact_value(1),
        Shape::Sphere { r: rad, zmin, zmax } => {
            let rho2 = x.mul(x).add(&y.mul(y));
            let theta = Iv::azimuth(
                &z.enclose(prec),
                &rho2.enclose(prec).sqrt(),
                rho2.sign(),
                z.sign(),
            );
            let theta_at = |zc: &Rational| {
                let s2 = sq(rad) - sq(zc);
                Iv::azimuth(
                    &Iv::rational(zc, prec),
                    &Iv::rational(&s2, prec).sqrt(),
                    s2.cmp0(),
                    zc.cmp0(),
                )
            };
            let (tmin, tmax) = (theta_at(zmin), theta_at(zmax));
            theta.sub(&tmin).div(&tmax.sub(&tmin)).round()?
        }
        Shape::Cylinder { zmin, zmax, .. } | Shape::Paraboloid { zmin, zmax, .. } => {
            let h = Rational::from(zmax - zmin);
            z.add_rational(&Rational::from(-zmin))
                .scale(&Rational::from(&one / &h))
                .enclose(prec)
                .round()?
        }
        Shape::Disk { r: rad, ri, .. } => {
            let rho = x.mul(x).add(&y.mul(y)).enclose(prec).sqrt();
            Iv::rational(rad, prec)
                .sub(&rho)
                .div(&Iv::rational(&Rational::from(rad - ri), prec))
                .round()?
        }
        Shape::Cone { h, .. } => z.scale(&Rational::from(&one / h)).enclose(prec).round()?,
        Shape::Hyperboloid { p1, p2, .. } => {
            let dz = Rational::from(&p2[2] - &p1[2]);
            z.add_rational(&Rational::from(-&p1[2]))
                .scale(&Rational::from(&one / &dz))
                .enclose(prec)
                .round()?
        }
    };
    Some(HitValues {
        t: tr,
        p: pw,
        n,
        u,
        v,
    })
}

/// The distance of the world point `p` from the (unclipped) surface of the
/// placed shape, to first order: `|f(q)| / |∇f(q)|` at the exact object-space
/// point `q`, with `f` the shape's implicit equation, evaluated exactly in
/// rationals and rounded once to `f64`. Exact for the disk's plane; for a
/// point `δ` off a curved surface the second-order term is `O(δ²·κ)`.
pub fn distance_to_surface(
    shape: &ShapeIn,
    object_to_world: &[f32; 16],
    p: [f32; 3],
) -> Result<f64, ReferenceError> {
    let affine = Affine::from_cols(object_to_world)?;
    let (shape, _) = Shape::new(shape)?;
    let pw: [Rational; 3] = [q(p[0])?, q(p[1])?, q(p[2])?];
    let [x, y, z] = affine.to_object_point(&pw);
    let two = r(2);
    let (f, g): (Rational, [Rational; 3]) = match &shape {
        Shape::Sphere { r: rad, .. } => (
            sq(&x) + sq(&y) + sq(&z) - sq(rad),
            [
                Rational::from(&x * &two),
                Rational::from(&y * &two),
                Rational::from(&z * &two),
            ],
        ),
        Shape::Cylinder { r: rad, .. } => (
            sq(&x) + sq(&y) - sq(rad),
            [
                Rational::from(&x * &two),
                Rational::from(&y * &two),
                Rational::new(),
            ],
        ),
        Shape::Disk { h, .. } => (
            Rational::from(&z - h),
            [Rational::new(), Rational::new(), r(1)],
        ),
        Shape::Cone { h, k } => {
            let dz = Rational::from(&z - h);
            (
                sq(&x) + sq(&y) - Rational::from(k * &sq(&dz)),
                [
                    Rational::from(&x * &two),
                    Rational::from(&y * &two),
                    -Rational::from(k * &dz) * &two,
                ],
            )
        }
        Shape::Paraboloid { k, .. } => (
            Rational::from(k * &(sq(&x) + sq(&y))) - &z,
            [
                Rational::from(k * &x) * &two,
                Rational::from(k * &y) * &two,
                r(-1),
            ],
        ),
        Shape::Hyperboloid {
            alpha, beta, gamma, ..
        } => (
            sq(&x) + sq(&y) - Rational::from(alpha * &sq(&z)) - Rational::from(beta * &z) - gamma,
            [
                Rational::from(&x * &two),
                Rational::from(&y * &two),
                -(Rational::from(alpha * &z) * &two) - beta,
            ],
        ),
    };
    let g2 = sq(&g[0]) + sq(&g[1]) + sq(&g[2]);
    if g2.cmp0() == Ordering::Equal {
        // an apex: the distance to the apex point itself is not first-order; report |f|
        return Ok(rug::Float::with_val(128, &Rational::from(f.abs_ref())).to_f64());
    }
    let num = rug::Float::with_val(128, &Rational::from(f.abs_ref()));
    let den = rug::Float::with_val(128, &g2).sqrt();
    Ok((num / den).to_f64())
}
