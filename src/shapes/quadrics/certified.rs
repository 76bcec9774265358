//! The certified method on a quadric: three levels, each the next one's
//! filter. `f64` values whose errors are bounded a priori
//! ([`crate::numeric::mag`]), then `f64` balls for what those bounds cannot
//! decide, then the reference for what the balls cannot
//! ([`super::reference`]). Each level decides the discriminant's sign, a
//! root in `(0, tmax]`, which root, the clipping, and whether `t` and the
//! point round to one `f32`.

use glam::{DVec3, Vec3};

use super::clip::reach;
use super::{misses_ball, BasicHit, CertifiedLevel, Equation, Quadric, Surface};
use crate::geometry::Ray;
use crate::numeric::{Interval, Real};

/// What the certified method's fast path decided for a ray.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Decided {
    /// A hit, certain, its `t` in the units of the ray decided on.
    Hit(BasicHit),
    /// A hit, certain, for a shadow ray: no `t`, point or rounding asked.
    Occluded,
    /// Certainly no hit in `(0, tmax]`.
    Miss,
    /// Some decision could not be taken on the intervals.
    Undecided,
}

impl<S: Surface> Quadric<S> {
    /// The values of a hit a level decided: `t` the midpoint of its ball
    /// (the plain `f64` q-form's root: the levels' midpoints follow `f64`
    /// arithmetic), clamped into the ball (so its error is within the
    /// ball's radius, certified). The point: where every coordinate of the
    /// ball `pb` that holds the exact point (`o + t·d` for every `t` of the
    /// ball) rounds to one `f32`, that `f32`, the correct rounding, with no
    /// further work; else `o + t·d` in `f64` on the midpoints of the object
    /// ray, refined by a second solve ([`Quadric::refine_f64`]) when the
    /// origin is farther out than the point (as `f64-qform` refines), moved
    /// onto the surface and kept in the box `bx` (`pb` rounded out to
    /// `f32`).
    pub(super) fn certified_values(
        &self,
        ray: &Ray,
        (t, o, d): (crate::numeric::Ball, DVec3, DVec3),
        pb: [crate::numeric::Ball; 3],
        bx: [Interval; 3],
    ) -> BasicHit {
        let mut t64 = t.v.clamp(t.lo(), t.hi());
        let once = |b: crate::numeric::Ball| {
            let (lo, hi) = (b.lo() as f32, b.hi() as f32);
            (lo == hi).then_some(lo)
        };
        if let (Some(x), Some(y), Some(z)) = (once(pb[0]), once(pb[1]), once(pb[2])) {
            let p = Vec3::new(x, y, z);
            let mid = DVec3::new(pb[0].v, pb[1].v, pb[2].v);
            return BasicHit {
                t: t64 as f32,
                p,
                phi: self.azimuth_at(p),
                p_error: Some(reach(bx, p)),
                p_world: Some(self.common.object_to_world.point_f64(mid).as_vec3()),
            };
        }
        let mut p = o + d * t64;
        if (d * t64).abs().max_element() > p.abs().max_element() {
            (t64, p) = self.refine_f64(ray, t64, d);
            t64 = t64.clamp(t.lo(), t.hi());
        }
        let q = self.surface.surface_point(p);
        let p = q.as_vec3();
        let inside = (0..3).all(|i| bx[i].lo <= p[i] && p[i] <= bx[i].hi);
        let p = if inside {
            p
        } else {
            Vec3::from_array(std::array::from_fn(|i| p[i].clamp(bx[i].lo, bx[i].hi)))
        };
        let phi = self.azimuth_at(p);
        let err = reach(bx, p);
        BasicHit {
            t: t64 as f32,
            p,
            phi,
            p_error: Some(err),
            p_world: inside.then(|| self.common.object_to_world.point_f64(q).as_vec3()),
        }
    }

    /// The azimuth of the object-space point `p` as the clipping measures it
    /// (relative to the segment for the hyperboloid), or its plain azimuth
    /// where `p` is clipped: a decided hit rounded onto a boundary.
    pub(super) fn azimuth_at(&self, p: Vec3) -> f32 {
        self.surface
            .clip(p)
            .map_or_else(|| crate::shapes::azimuth(p.x, p.y), |(_, phi)| phi)
    }

    /// The certified method's decisions, level by level: a ray far from
    /// the whole shape is a miss before any coefficient is computed; then
    /// the static level ([`Quadric::certified_static`]); what it leaves
    /// undecided goes to the ball level ([`Quadric::certified_ball`]), and
    /// what that leaves is [`Decided::Undecided`], for the reference.
    pub(super) fn certified_decide(&self, ray: &Ray, full: bool) -> Decided {
        if self.reach.is_some_and(|b| misses_ball(ray, b)) {
            return Decided::Miss;
        }
        if let Some(decided) = self.certified_static(ray, full) {
            return decided;
        }
        self.certified_ball(ray, full)
    }

    /// Which level of the certified method decides `ray` (world space):
    /// what the report counts as the escalation rates.
    #[must_use]
    pub fn certified_level(&self, ray: &Ray) -> CertifiedLevel {
        if self.reach.is_some_and(|b| misses_ball(ray, b))
            || self.certified_static(ray, true).is_some()
        {
            CertifiedLevel::Static
        } else if matches!(self.certified_ball(ray, true), Decided::Undecided) {
            CertifiedLevel::Reference
        } else {
            CertifiedLevel::Ball
        }
    }

    /// The certified method's first level, on [`Mag`](crate::numeric::Mag)
    /// numbers: the object-space ray as the ball level takes it (each
    /// coordinate at `2⁻⁴⁶` of its magnitude or better), the coefficients,
    /// the plain discriminant and the q-form roots in plain `f64`, each with
    /// the magnitude that bounds its error a priori (`θ = 2⁻⁴⁰` of it; the
    /// derivation is in [`crate::numeric::mag`]). The decisions are the
    /// ball level's ([`Quadric::decide_roots`]) on those bounds. `None`
    /// where one cannot be taken: a sign of `a` or of the discriminant
    /// within its bound, a root quotient whose divisor is not known to
    /// `2⁻²⁰` of itself, roots that may touch, a value out of the level's
    /// range; the ball level then starts again from the ray.
    ///
    /// The values are the ball level's midpoints (the same `f64`
    /// operations in the same order), so a ray both levels decide gets the
    /// same answer from either.
    pub(super) fn certified_static(&self, ray: &Ray, full: bool) -> Option<Decided> {
        use crate::numeric::{mag::THETA, Mag};
        let w2o = self.common.world_to_object();
        let o = w2o.point_ball_exact(ray.o.as_dvec3()).map(Mag::input);
        let d = w2o.vector_ball_exact(ray.d.as_dvec3()).map(Mag::input);
        let (t0, t1) = match self.surface.equation::<Mag>(o, d) {
            Equation::None => return None,
            Equation::Linear(t) => (t.ball(), t.ball()),
            Equation::Quadratic { a, b, c } => {
                if !(a.positive() || a.negative()) || !b.is_finite() || !c.is_finite() {
                    return None;
                }
                let disc = b.sq() - Mag::of(4.0) * a * c;
                if disc.negative() {
                    return Some(Decided::Miss);
                }
                if !disc.positive() {
                    return None;
                }
                let root = disc.sqrt();
                let q = if b.v < 0.0 {
                    Mag::of(-0.5) * (b - root)
                } else {
                    Mag::of(-0.5) * (b + root)
                };
                let (r0, r1) = ((q / a).ball(), (c / q).ball());
                let (t0, t1) = if r0.v <= r1.v { (r0, r1) } else { (r1, r0) };
                if !(t0.is_finite() && t1.is_finite() && t0.hi() < t1.lo()) {
                    return None;
                }
                (t0, t1)
            }
        };
        // the point box o + t·d on magnitudes; the ball's radius is θ·m
        // exactly (a power of two), so `r / θ` gives back the magnitude
        let bx = |t: crate::numeric::Ball| {
            let t = Mag {
                v: t.v,
                m: t.r / THETA,
            };
            let at = |i: usize| (o[i] + t * d[i]).ball();
            [at(0), at(1), at(2)]
        };
        let mid = |v: [Mag; 3]| DVec3::new(v[0].v, v[1].v, v[2].v);
        match self.decide_roots(ray, (t0, t1), full, bx, (mid(o), mid(d))) {
            Decided::Undecided => None,
            decided => Some(decided),
        }
    }

    /// The certified method's second level, on `f64` balls
    /// ([`Ball`](crate::numeric::Ball)) that hold the exact values: the
    /// object-space ray through the `f64` inverse matrix with each entry's
    /// error bounded
    /// ([`Transform::f64_entry_radius`](crate::geometry::Transform::f64_entry_radius)),
    /// the coefficients, the discriminant (`b² − 4ac`, and the rewritten
    /// one of [`Surface::hb_discriminant`] only where that cannot decide the
    /// sign) and the q-form roots. A
    /// discriminant ball below 0 is a miss; one that reaches 0 (a tangent
    /// or nearly so), an `a` ball holding 0 and roots whose balls overlap
    /// leave the ray undecided, for the reference; so do the decisions of
    /// [`Quadric::decide_roots`].
    pub(super) fn certified_ball(&self, ray: &Ray, full: bool) -> Decided {
        use crate::numeric::Ball;
        let w2o = self.common.world_to_object();
        let o = w2o.point_ball_exact(ray.o.as_dvec3());
        let d = w2o.vector_ball_exact(ray.d.as_dvec3());
        let (t0, t1) = match self.surface.equation::<Ball>(o, d) {
            Equation::None => return Decided::Undecided,
            Equation::Linear(t) => (t, t),
            Equation::Quadratic { a, b, c } => {
                if !(a.is_finite() && b.is_finite() && c.is_finite()) || a.contains_zero() {
                    return Decided::Undecided;
                }
                // the plain discriminant first (cheaper), the rewritten one
                // (which does not cancel at far origins) where that cannot
                // decide its sign
                let plain = b.sq() - Ball::exact(4.0) * a * c;
                let signed = |x: Ball| x.is_finite() && (x.hi() < 0.0 || x.lo() > 0.0);
                let disc = if signed(plain) {
                    plain
                } else {
                    match self.surface.hb_discriminant(o, d, a) {
                        Some(hb) if signed(hb) => hb,
                        _ => return Decided::Undecided,
                    }
                };
                if disc.hi() < 0.0 {
                    return Decided::Miss;
                }
                let root = disc.sqrt();
                let q = if b.v < 0.0 {
                    Ball::exact(-0.5) * (b - root)
                } else {
                    Ball::exact(-0.5) * (b + root)
                };
                let (r0, r1) = (q / a, c / q);
                let (t0, t1) = if r0.v <= r1.v { (r0, r1) } else { (r1, r0) };
                if !(t0.is_finite() && t1.is_finite() && t0.hi() < t1.lo()) {
                    return Decided::Undecided;
                }
                (t0, t1)
            }
        };
        let bx = |t: Ball| -> [Ball; 3] { [o[0] + t * d[0], o[1] + t * d[1], o[2] + t * d[2]] };
        let mid = |v: [Ball; 3]| DVec3::new(v[0].v, v[1].v, v[2].v);
        self.decide_roots(ray, (t0, t1), full, bx, (mid(o), mid(d)))
    }

    /// The decisions both levels take on their roots, balls that hold the
    /// exact roots (one root twice for a plane), nearest first: a root
    /// straddling 0 or `tmax` or an `f32` rounding boundary (so that a
    /// decided `t` is the correct rounding), and a point box (`bx(t)`,
    /// balls that hold the exact point `o + t·d` for every `t` in the ball,
    /// rounded out to `f32`) straddling a clipping boundary
    /// ([`Surface::clip_certain`])
    /// leave the ray undecided. With `full` false (a shadow ray) a certain
    /// hit is [`Decided::Occluded`]: no rounding check, no point. `mids`
    /// are the object ray's `f64` origin and direction.
    pub(super) fn decide_roots(
        &self,
        ray: &Ray,
        (t0, t1): (crate::numeric::Ball, crate::numeric::Ball),
        full: bool,
        bx: impl Fn(crate::numeric::Ball) -> [crate::numeric::Ball; 3],
        mids: (DVec3, DVec3),
    ) -> Decided {
        let tmax = f64::from(ray.tmax);
        let candidates = if t0 == t1 { &[t0][..] } else { &[t0, t1][..] };
        for &t in candidates {
            if !t.is_finite() {
                return Decided::Undecided;
            }
            if t.hi() <= 0.0 {
                continue;
            }
            if t.lo() <= 0.0 {
                return Decided::Undecided;
            }
            if t.lo() > tmax {
                return Decided::Miss;
            }
            if t.hi() > tmax {
                return Decided::Undecided;
            }
            // a ball that straddles an f32 rounding boundary: only the
            // exact t can say which f32 is the correct rounding
            if full && t.lo() as f32 != t.hi() as f32 {
                return Decided::Undecided;
            }
            let pb = bx(t);
            let bx = [pb[0].interval(), pb[1].interval(), pb[2].interval()];
            match self.surface.clip_certain(bx) {
                None => return Decided::Undecided,
                Some(true) => continue,
                Some(false) if !full => return Decided::Occluded,
                Some(false) => {
                    let h = self.certified_values(ray, (t, mids.0, mids.1), pb, bx);
                    return Decided::Hit(h);
                }
            }
        }
        Decided::Miss
    }

    /// The certified method's answer for a ray its fast path left
    /// undecided: the reference's hit (`t`, the world point, correctly
    /// rounded; the object point from it in `f64`). Without the reference
    /// (feature `reference` off), or where it cannot decide, the `f64`
    /// method's.
    pub(super) fn certified_escalated(&self, ray: &Ray) -> Option<BasicHit> {
        crate::shapes::note_certified_escalation();
        #[cfg(feature = "reference")]
        if let Ok(answer) = super::reference::exact(
            self,
            super::reference::reference_shape_in(S::kind(self)),
            ray,
        ) {
            let (hit, _) = answer?;
            let pw = hit.dg.p;
            let p = self
                .common
                .world_to_object()
                .point_f64(pw.as_dvec3())
                .as_vec3();
            let phi = self.azimuth_at(p);
            return Some(BasicHit {
                t: hit.t,
                p,
                phi,
                p_error: None,
                p_world: Some(pw),
            });
        }
        self.basic_f64(ray)
    }
}
