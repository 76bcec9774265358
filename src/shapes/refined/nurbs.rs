//! `Shape "nurbs"`: a rational B-spline patch, diced into a triangle mesh
//! as pbrt-v3 does, or intersected on its true surface by Newton steps from
//! the mesh hit ([`NurbsIntersector`]).

use std::sync::{Arc, OnceLock};

use glam::{DVec3, Vec2, Vec3, Vec4};

use crate::geometry::{Bounds3, Ray};
use crate::interaction::{DifferentialGeometry, Hit};
use crate::method::Method;
use crate::numeric::Real;
use crate::params::{Loc, ParamSet, SceneError};
use crate::shapes::mesh::mesh_data::{MeshData, MeshInput};
use crate::shapes::{
    MeshShape, RefinedRef, Refines, Shape, ShapeCommon, ShapeError, ShapeKind, ShapeSite,
};

/// pbrt-v3's dicing rate: 30 × 30 vertices, 1,682 triangles.
pub const PBRT_DICE: usize = 30;

/// The highest order (degree + 1) a NURBS surface may have here (pbrt-v3
/// sets none; real files rarely pass 6).
pub const MAX_ORDER: usize = 16;

/// The most vertices per side an adaptive tessellation may use.
pub const MAX_DICE: usize = 2049;

/// The finest chord tolerance, relative to the largest coordinate the
/// surface reaches: `2⁵·2⁻²⁴`. The tessellation's vertices are `f32`,
/// each within half an ulp (`2⁻²⁴` relative) of the surface, and the search
/// asks for half the tolerance at sampled points: below a few ulps it cannot
/// converge.
pub const CHORD_FLOOR: f32 = 32.0 * f32::EPSILON / 2.0;

/// How a NURBS surface is tessellated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Dicing {
    /// pbrt-v3's: `n × n` vertices evenly spaced in `(u, v)`.
    Uniform(usize),
    /// The coarsest grid with a vertex on every knot and each knot span cut
    /// into `2^k` equal parts (`k` chosen in `u` and in `v`), whose largest
    /// distance from the surface, measured on 5 × 5 points of each cell, is
    /// below half this tolerance in world-space units (the half is for what
    /// falls between the samples; the tests check the whole tolerance on
    /// 9 × 9 points a cell).
    Chord(f32),
}

/// One parametric direction of a NURBS surface: order, knots, the parameter
/// range used, and the number of control points.
#[derive(Clone, Debug, PartialEq)]
pub struct KnotVector {
    /// The order (degree + 1), at least 2.
    pub order: usize,
    /// `n + order` non-decreasing knots.
    pub knots: Vec<f32>,
    /// The number of control points in this direction.
    pub n: usize,
    /// The start of the parameter range used.
    pub t0: f32,
    /// Its end.
    pub t1: f32,
}

impl KnotVector {
    /// Checks a knot vector as pbrt-v3 reads it (`t0`, `t1` defaulting to the
    /// ends of the valid span `[knots[order−1], knots[n]]`). Errors: an order
    /// below 2 or above `n`, a knot count other than `n + order`, a knot that is
    /// not finite or smaller than the one before, an empty valid span, a
    /// parameter range that is empty or leaves the valid span.
    pub fn new(
        dir: char,
        order: i64,
        n: i64,
        knots: Vec<f32>,
        range: (Option<f32>, Option<f32>),
    ) -> Result<KnotVector, String> {
        if n < 2 {
            return Err(format!(
                "n{dir} = {n}: at least 2 control points are needed"
            ));
        }
        if order < 2 || order > n || order > MAX_ORDER as i64 {
            return Err(format!(
                "{dir}order = {order}: it must be at least 2 and at most n{dir} = {n} (and {MAX_ORDER})"
            ));
        }
        let (order, n) = (order as usize, n as usize);
        if knots.len() != n + order {
            return Err(format!(
                "\"{dir}knots\" has {} values, not n{dir} + {dir}order = {}",
                knots.len(),
                n + order
            ));
        }
        if let Some(k) = knots.iter().position(|x| !x.is_finite()) {
            return Err(format!("{dir}knots[{k}] is {}", knots[k]));
        }
        if let Some(k) = (1..knots.len()).find(|&k| knots[k] < knots[k - 1]) {
            return Err(format!(
                "{dir}knots[{k}] = {} is smaller than {dir}knots[{}] = {}: knots must not decrease",
                knots[k],
                k - 1,
                knots[k - 1]
            ));
        }
        let (lo, hi) = (knots[order - 1], knots[n]);
        if !(lo < hi) {
            return Err(format!(
                "the valid span [{dir}knots[{}], {dir}knots[{n}]] = [{lo}, {hi}] is empty",
                order - 1
            ));
        }
        let (t0, t1) = (range.0.unwrap_or(lo), range.1.unwrap_or(hi));
        if !(t0 < t1) || t0 < lo || t1 > hi {
            return Err(format!(
                "{dir}0 = {t0}, {dir}1 = {t1}: the range must be non-empty and inside the valid span [{lo}, {hi}]"
            ));
        }
        Ok(KnotVector {
            order,
            knots,
            n,
            t0,
            t1,
        })
    }

    /// The knot span of `t`: the last `k` in `[order−1, n−1]` with
    /// `knots[k] <= t` and `knots[k] < knots[k+1]` (so never an empty span,
    /// which pbrt-v3 may pick at a repeated knot, dividing by zero).
    #[must_use]
    pub fn span(&self, t: f64) -> usize {
        let p = self.order - 1;
        let mut k = p;
        for j in p..self.n {
            if self.knots[j] < self.knots[j + 1] && f64::from(self.knots[j]) <= t {
                k = j;
            }
        }
        k
    }

    /// The distinct knots inside `(t0, t1)`, with `t0` and `t1`: where the
    /// surface may have a kink (a knot of multiplicity `order − 1`).
    #[must_use]
    pub fn breakpoints(&self) -> Vec<f32> {
        let mut b = vec![self.t0];
        for &k in &self.knots {
            if k > self.t0 && k < self.t1 && b.last() != Some(&k) {
                b.push(k);
            }
        }
        b.push(self.t1);
        b
    }

    /// Each interval between breakpoints cut into `m` equal parts: the
    /// parameter values of an adaptive tessellation, with a vertex on every
    /// knot (`f32` lerps, the breakpoints themselves exact).
    #[must_use]
    pub fn subdivided(&self, m: usize) -> Vec<f32> {
        let b = self.breakpoints();
        let mut out = vec![b[0]];
        for w in b.windows(2) {
            for i in 1..=m {
                let f = i as f32 / m as f32;
                out.push(if i == m {
                    w[1]
                } else {
                    (1.0 - f) * w[0] + f * w[1]
                });
            }
        }
        out
    }

    /// The `count` parameter values pbrt-v3 dices at: `lerp(i/(count−1), t0, t1)`
    /// in `f32`.
    #[must_use]
    pub fn dice(&self, count: usize) -> Vec<f32> {
        (0..count)
            .map(|i| {
                let f = i as f32 / (count - 1) as f32;
                (1.0 - f) * self.t0 + f * self.t1
            })
            .collect()
    }
}

/// A homogeneous point `(x, y, z, w)` in the arithmetic `T`.
type H<T> = [T; 4];

fn lerp<T: Real>(a: H<T>, b: H<T>, t: T) -> H<T> {
    std::array::from_fn(|i| a[i] + (b[i] - a[i]) * t)
}

/// de Boor's algorithm on homogeneous points, in the arithmetic `T`: the
/// curve of `cp(i)` (the control points of `kv`) at `t` in the knot span `k`,
/// and its derivative.
///
/// The derivative is `p / (knots[k+1] − knots[k]) · (d₁ − d₀)` for the two
/// points of the last level but one; the span `k` is never empty, so the
/// division is by a positive number, and every `α` divides by a positive
/// knot difference too (it contains the span).
fn de_boor<T: Real>(kv: &KnotVector, cp: impl Fn(usize) -> H<T>, t: T, k: usize) -> (H<T>, H<T>) {
    let p = kv.order - 1;
    let u = |i: usize| T::of(kv.knots[i]);
    let mut d = [[T::of(0.0); 4]; MAX_ORDER];
    for (j, dj) in d.iter_mut().enumerate().take(p + 1) {
        *dj = cp(k - p + j);
    }
    let mut deriv = [T::of(0.0); 4];
    for r in 1..=p {
        if r == p {
            let f = T::of(p as f32) / (u(k + 1) - u(k));
            deriv = std::array::from_fn(|i| (d[p][i] - d[p - 1][i]) * f);
        }
        for j in (r..=p).rev() {
            let i = k - p + j;
            let a = (t - u(i)) / (u(i + p + 1 - r) - u(i));
            d[j] = lerp(d[j - 1], d[j], a);
        }
    }
    (d[p], deriv)
}

/// A point of the surface and its partial derivatives, in object space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfacePoint {
    /// The point.
    pub p: Vec3,
    /// ∂p/∂u.
    pub dpdu: Vec3,
    /// ∂p/∂v.
    pub dpdv: Vec3,
}

/// A hit on the true surface, in object space, in `f64`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceHit {
    /// The ray parameter.
    pub t: f64,
    /// The surface parameters.
    pub u: f64,
    /// See `u`.
    pub v: f64,
    /// The point.
    pub p: DVec3,
    /// ∂p/∂u.
    pub dpdu: DVec3,
    /// ∂p/∂v.
    pub dpdv: DVec3,
}

/// pbrt-v3's NURBS surface (`Shape "nurbs"`): `nu × nv` homogeneous control
/// points (`P` with weight 1, or `Pw` as four numbers `x y z w` each, taken as
/// homogeneous coordinates as pbrt-v3 takes them: the point is
/// `(x/w, y/w, z/w)`), row by row with `u` fastest, and a knot vector in each
/// direction. It refines into a tessellation (pbrt-v3's 30 × 30 by default,
/// or one to a chord tolerance) with normals from the exact derivatives.
#[derive(Debug)]
pub struct Nurbs {
    common: ShapeCommon,
    /// The `u` direction.
    pub u: KnotVector,
    /// The `v` direction.
    pub v: KnotVector,
    /// Homogeneous control points `(x, y, z, w)`, `u` fastest.
    pub cp: Vec<Vec4>,
    /// How it is tessellated.
    pub dicing: Dicing,
    intersector: NurbsIntersector,
    bound: Bounds3,
    mesh: OnceLock<Result<Tessellation, ShapeError>>,
}

/// How the scene traces a NURBS surface.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NurbsIntersector {
    /// As its tessellation (pbrt-v3's way; the default).
    Mesh,
    /// The tessellation's hit refined onto the true surface by Newton's
    /// method on `(u, v, t)` (see [`Nurbs::surface_hit`]), by every method
    /// but `certified`: the reference answers the tessellation, and so does
    /// `certified`, exactly (the scene's notes say so).
    Surface,
}

/// A tessellation: the mesh and the parameters of its grid's vertices.
#[derive(Debug)]
struct Tessellation {
    data: Arc<MeshData>,
    us: Vec<f32>,
    vs: Vec<f32>,
}

impl Nurbs {
    /// A NURBS surface. Errors: a control point count other than `nu·nv`,
    /// a coordinate that is not finite, a weight that is not positive.
    pub fn new(
        u: KnotVector,
        v: KnotVector,
        cp: Vec<Vec4>,
        dicing: Dicing,
        intersector: NurbsIntersector,
        common: ShapeCommon,
    ) -> Result<Nurbs, ShapeError> {
        let bad = |reason: String| ShapeError::Invalid {
            shape: "nurbs",
            reason,
        };
        if u.n.checked_mul(v.n) != Some(cp.len()) {
            return Err(bad(format!(
                "{} control points, not nu·nv = {}·{}",
                cp.len(),
                u.n,
                v.n
            )));
        }
        if let Some(k) = cp.iter().position(|c| !c.is_finite()) {
            return Err(bad(format!("control point {k} is not finite")));
        }
        if let Some(k) = cp.iter().position(|c| !(c.w > 0.0)) {
            return Err(bad(format!(
                "control point {k} has weight {}: weights must be positive",
                cp[k].w
            )));
        }
        match dicing {
            Dicing::Uniform(n) if n < 2 => return Err(bad(format!("dicing rate {n} is below 2"))),
            Dicing::Chord(tol) if !(tol > 0.0) || !tol.is_finite() => {
                return Err(bad(format!("chord tolerance {tol} is not positive")))
            }
            _ => {}
        }
        // the convex hull property: the surface lies in the box of its
        // control points (with positive weights)
        let bound = cp
            .iter()
            .fold(Bounds3::EMPTY, |b, c| b.union_point(c.truncate() / c.w));
        // a tolerance finer than the f32 rounding of the tessellation's own
        // vertices can never be met, at any dicing (1e-30 searched for 12 s
        // before it said so)
        if let Dicing::Chord(tol) = dicing {
            let world = common.object_to_world.bounds(&bound);
            let size = world.min.abs().max(world.max.abs()).max_element();
            let floor = CHORD_FLOOR * size;
            if f64::from(tol) < f64::from(floor) {
                return Err(bad(format!(
                    "chord tolerance {tol} is below the f32 rounding of the surface's coordinates (about {floor:e} for a surface reaching {size:e}): no tessellation can meet it"
                )));
            }
        }
        Ok(Nurbs {
            common,
            u,
            v,
            cp,
            dicing,
            intersector,
            bound,
            mesh: OnceLock::new(),
        })
    }

    /// `Shape "nurbs"` from pbrt-v3's parameters (`nu`, `nv`, `uorder`,
    /// `vorder`, `uknots`, `vknots`, `u0`, `u1`, `v0`, `v1`, `P` or `Pw`) and the
    /// extensions `"float chordtolerance"` (adaptive dicing) and
    /// `"string intersector"` (`"mesh"`, the default, or `"surface"`).
    pub fn from_params(set: &ParamSet, site: &mut ShapeSite) -> Result<Arc<dyn Shape>, SceneError> {
        let at = |name: &str| set.loc_of(name).unwrap_or(site.loc);
        let err = |loc: Loc, msg: String| SceneError::at(loc, format!("Shape \"nurbs\": {msg}"));
        let dir = |d: char| -> Result<KnotVector, SceneError> {
            let (n, order, knots) = (format!("n{d}"), format!("{d}order"), format!("{d}knots"));
            let need = |name: &str, what: &str| err(site.loc, format!("needs \"{what} {name}\""));
            let nn = set.int(&n, -1)?;
            if nn == -1 {
                return Err(need(&n, "integer"));
            }
            let oo = set.int(&order, -1)?;
            if oo == -1 {
                return Err(need(&order, "integer"));
            }
            let kk = set.floats(&knots)?.ok_or_else(|| need(&knots, "float"))?;
            let (a, b) = (format!("{d}0"), format!("{d}1"));
            let range = (
                set.floats(&a)?.and_then(|v| v.first().copied()),
                set.floats(&b)?.and_then(|v| v.first().copied()),
            );
            KnotVector::new(d, oo, nn, kk, range).map_err(|m| err(at(&knots), m))
        };
        let (u, v) = (dir('u')?, dir('v')?);
        let cp: Vec<Vec4> = match (set.vec3s("P", &["point3"])?, set.floats("Pw")?) {
            (Some(_), Some(_)) => {
                return Err(err(
                    at("Pw"),
                    "gives both \"P\" and \"Pw\": the control points are one or the other".into(),
                ))
            }
            (Some(p), None) => p.iter().map(|p| p.extend(1.0)).collect(),
            (None, Some(pw)) => {
                if pw.len() % 4 != 0 {
                    return Err(err(
                        at("Pw"),
                        format!("\"Pw\" has {} values, not a multiple of 4", pw.len()),
                    ));
                }
                pw.chunks_exact(4).map(Vec4::from_slice).collect()
            }
            (None, None) => return Err(err(site.loc, "needs \"point3 P\" or \"float Pw\"".into())),
        };
        let dicing = match set.floats("chordtolerance")? {
            Some(t) => Dicing::Chord(t.first().copied().unwrap_or(f32::NAN)),
            None => Dicing::Uniform(PBRT_DICE),
        };
        let intersector = match set.string("intersector")?.as_deref() {
            None | Some("mesh") => NurbsIntersector::Mesh,
            Some("surface") => {
                // what the exact answer is of, said where it is asked for
                site.ignore(
                    "\"intersector\" \"surface\" by the certified method and the reference (they answer the tessellation, exactly)".into(),
                    at("intersector"),
                );
                NurbsIntersector::Surface
            }
            Some(other) => {
                return Err(err(
                    at("intersector"),
                    format!("\"intersector\" is \"{other}\", not \"mesh\" or \"surface\""),
                ))
            }
        };
        let n =
            Nurbs::new(u, v, cp, dicing, intersector, site.common).map_err(|e| site.error(e))?;
        Ok(Arc::new(n))
    }

    /// The homogeneous surface point and its two partial derivatives at
    /// `(u, v)` in the arithmetic `T` (the spans chosen from `(su, sv)`, the
    /// same parameters in `f64`): de Boor in `v` for each control column the
    /// `u` span needs, then in `u`, and the other way round for `∂/∂v`.
    fn homogeneous<T: Real>(&self, u: T, v: T, su: f64, sv: f64) -> (H<T>, H<T>, H<T>) {
        let (pu, pv) = (self.u.order - 1, self.v.order - 1);
        let (ku, kv) = (self.u.span(su), self.v.span(sv));
        let nu = self.u.n;
        let cp = |i: usize, j: usize| -> H<T> {
            let c = self.cp[i + j * nu];
            [T::of(c.x), T::of(c.y), T::of(c.z), T::of(c.w)]
        };
        let mut col = [[T::of(0.0); 4]; MAX_ORDER];
        for (c, i) in col.iter_mut().zip(ku - pu..=ku) {
            *c = de_boor(&self.v, |j| cp(i, j), v, kv).0;
        }
        let (s, s_u) = de_boor(&self.u, |i| col[i - (ku - pu)], u, ku);
        let mut row = [[T::of(0.0); 4]; MAX_ORDER];
        for (r, j) in row.iter_mut().zip(kv - pv..=kv) {
            *r = de_boor(&self.u, |i| cp(i, j), u, ku).0;
        }
        let (_, s_v) = de_boor(&self.v, |j| row[j - (kv - pv)], v, kv);
        (s, s_u, s_v)
    }

    /// The object-space point and partial derivatives at `(u, v)`, in `f32`
    /// (pbrt-v3's precision): the homogeneous values divided by `w`, the
    /// derivatives by the quotient rule `(Sᵤ − p·wᵤ)/w`.
    #[must_use]
    pub fn evaluate(&self, u: f32, v: f32) -> SurfacePoint {
        let (s, s_u, s_v) = self.homogeneous(u, v, u as f64, v as f64);
        let h = |a: H<f32>| Vec3::new(a[0], a[1], a[2]);
        let p = h(s) / s[3];
        SurfacePoint {
            p,
            dpdu: (h(s_u) - p * s_u[3]) / s[3],
            dpdv: (h(s_v) - p * s_v[3]) / s[3],
        }
    }

    /// [`Nurbs::evaluate`] in `f64` (for Newton's method on the surface).
    #[must_use]
    pub fn evaluate_f64(&self, u: f64, v: f64) -> (DVec3, DVec3, DVec3) {
        let (s, s_u, s_v) = self.homogeneous(u, v, u, v);
        let h = |a: H<f64>| DVec3::new(a[0], a[1], a[2]);
        let p = h(s) / s[3];
        (
            p,
            (h(s_u) - p * s_u[3]) / s[3],
            (h(s_v) - p * s_v[3]) / s[3],
        )
    }

    /// The unit normal at `(u, v)`: `dpdu × dpdv` normalized; where that
    /// vanishes (a collapsed edge, a pole) the normal a little way into the
    /// patch, towards its parametric centre — the limit normal there, up to
    /// that step; never NaN (pbrt-v3's `Normalize(Cross(...))` is).
    #[must_use]
    pub fn normal(&self, u: f32, v: f32) -> Vec3 {
        let s = self.evaluate(u, v);
        if let Some(n) = s.dpdu.cross(s.dpdv).try_normalize() {
            return n;
        }
        let (cu, cv) = (0.5 * (self.u.t0 + self.u.t1), 0.5 * (self.v.t0 + self.v.t1));
        for step in [1e-4f32, 1e-3, 1e-2, 1e-1] {
            let s = self.evaluate(u + (cu - u) * step, v + (cv - v) * step);
            if let Some(n) = s.dpdu.cross(s.dpdv).try_normalize() {
                return n;
            }
        }
        Vec3::Z
    }

    /// The tessellation at the parameters `us × vs` as a mesh: pbrt-v3's
    /// vertices there, normals, uvs, and two triangles per cell split along
    /// `(i, j)–(i+1, j+1)`.
    #[must_use]
    pub fn mesh_input(&self, us: &[f32], vs: &[f32]) -> MeshInput {
        let (du, dv) = (us.len(), vs.len());
        let mut p = Vec::with_capacity(du * dv);
        let mut n = Vec::with_capacity(du * dv);
        let mut uv = Vec::with_capacity(du * dv);
        for &v in vs {
            for &u in us {
                p.push(self.evaluate(u, v).p);
                n.push(self.normal(u, v));
                uv.push(Vec2::new(u, v));
            }
        }
        let at = |i: usize, j: usize| (i + j * du) as i64;
        let mut indices = Vec::with_capacity(6 * (du - 1) * (dv - 1));
        for j in 0..dv - 1 {
            for i in 0..du - 1 {
                indices.extend([at(i, j), at(i + 1, j), at(i + 1, j + 1)]);
                indices.extend([at(i, j), at(i + 1, j + 1), at(i, j + 1)]);
            }
        }
        MeshInput {
            indices,
            p,
            n: Some(n),
            uv: Some(uv),
            ..MeshInput::default()
        }
    }

    /// The largest world-space distance, over `(k+1)²` points of each cell of
    /// the tessellation at `us × vs` (evenly spaced in parameter space),
    /// between the surface there and the tessellation's point at the same
    /// parameters: an upper bound on the distance from those surface points
    /// to the tessellation.
    #[must_use]
    pub fn chord_error(&self, us: &[f32], vs: &[f32], samples_per_side: usize) -> f64 {
        self.chord_errors(us, vs, samples_per_side)[0]
    }

    /// [`Nurbs::chord_error`], and the same largest distance over the
    /// samples on the cells' `u` edges and on their `v` edges alone (which
    /// say which direction needs more vertices).
    fn chord_errors(&self, us: &[f32], vs: &[f32], samples_per_side: usize) -> [f64; 3] {
        let (du, dv) = (us.len(), vs.len());
        let m = self.common.object_to_world.matrix().as_dmat4();
        let world = |p: Vec3| m.transform_point3(p.as_dvec3());
        let grid: Vec<DVec3> = vs
            .iter()
            .flat_map(|&v| us.iter().map(move |&u| (u, v)))
            .map(|(u, v)| world(self.evaluate(u, v).p))
            .collect();
        let k = samples_per_side.max(2);
        let mut worst = [0.0f64; 3];
        for j in 0..dv - 1 {
            for i in 0..du - 1 {
                let c = [
                    grid[i + j * du],
                    grid[i + 1 + j * du],
                    grid[i + 1 + (j + 1) * du],
                    grid[i + (j + 1) * du],
                ];
                let (u0, u1) = (us[i] as f64, us[i + 1] as f64);
                let (v0, v1) = (vs[j] as f64, vs[j + 1] as f64);
                for a in 0..=k {
                    for b in 0..=k {
                        let (fu, fv) = (a as f64 / k as f64, b as f64 / k as f64);
                        // the tessellation's point at (fu, fv) of the cell
                        let flat = if fu >= fv {
                            c[0] + (c[1] - c[0]) * (fu - fv) + (c[2] - c[0]) * fv
                        } else {
                            c[0] + (c[2] - c[0]) * fu + (c[3] - c[0]) * (fv - fu)
                        };
                        let (u, v) = (u0 + (u1 - u0) * fu, v0 + (v1 - v0) * fv);
                        let e = (world(self.evaluate(u as f32, v as f32).p) - flat).length();
                        worst[0] = worst[0].max(e);
                        if b == 0 {
                            worst[1] = worst[1].max(e);
                        }
                        if a == 0 {
                            worst[2] = worst[2].max(e);
                        }
                    }
                }
            }
        }
        worst
    }

    /// The tessellation's parameters: pbrt-v3's fixed rate, or the coarsest
    /// subdivision of the knot spans that meets the chord tolerance (see
    /// [`Dicing::Chord`]). Errors: a tolerance that needs more than
    /// [`MAX_DICE`] vertices a side (a knot of multiplicity `order` or more
    /// inside the range can make the surface jump there, and no tessellation
    /// bridges a jump within a tolerance).
    fn parameters(&self) -> Result<(Vec<f32>, Vec<f32>), ShapeError> {
        match self.dicing {
            Dicing::Uniform(n) => Ok((self.u.dice(n), self.v.dice(n))),
            Dicing::Chord(tol) => {
                // sampled at 5 × 5 points a cell, with half the tolerance to
                // spare for what falls between the samples
                let target = 0.5 * tol as f64;
                let (mut mu, mut mv) = (2, 2);
                let mut work = 0u64;
                loop {
                    let (us, vs) = (self.u.subdivided(mu), self.v.subdivided(mv));
                    // 5 × 5 samples a cell, each uorder × vorder products
                    let step = (us.len() as u64 - 1)
                        * (vs.len() as u64 - 1)
                        * 25
                        * (self.u.order * self.v.order) as u64;
                    work = work.saturating_add(step);
                    let most = super::budget::WORK.get();
                    if work > most {
                        return Err(ShapeError::Refinement {
                            shape: "nurbs",
                            reason: format!(
                                "chord tolerance {tol} on an order {}×{} surface needs more than {most} basis products to search for (past {}×{} vertices); give a larger \"chordtolerance\", or pass --max-refine-work to search on",
                                self.u.order,
                                self.v.order,
                                us.len(),
                                vs.len()
                            ),
                        });
                    }
                    if us.len() > MAX_DICE || vs.len() > MAX_DICE {
                        return Err(ShapeError::Refinement {
                            shape: "nurbs",
                            reason: format!(
                                "chord tolerance {tol} needs more than {MAX_DICE} vertices per side"
                            ),
                        });
                    }
                    let [all, eu, ev] = self.chord_errors(&us, &vs, 4);
                    if all <= target {
                        return Ok((us, vs));
                    }
                    // halve the cells in the direction whose edges are off;
                    // if neither's are, the error is across the diagonal: both
                    let (more_u, more_v) = (eu > target, ev > target);
                    if more_u || !more_v {
                        mu *= 2;
                    }
                    if more_v || !more_u {
                        mv *= 2;
                    }
                }
            }
        }
    }

    fn tessellation(&self) -> Result<&Tessellation, &ShapeError> {
        self.mesh
            .get_or_init(|| {
                let (us, vs) = self.parameters()?;
                let c = &self.common;
                let input = self.mesh_input(&us, &vs);
                if !input.p.iter().all(|p| p.is_finite()) {
                    return Err(ShapeError::Refinement {
                        shape: "nurbs",
                        reason: "a tessellation vertex is not finite".into(),
                    });
                }
                let data = MeshData::refined("nurbs", input, c)?;
                Ok(Tessellation {
                    data: Arc::new(data),
                    us,
                    vs,
                })
            })
            .as_ref()
    }

    /// The parameters of the tessellation's vertices in `u` and in `v`,
    /// refining now if no ray has yet.
    pub fn dicing(&self) -> Result<(&[f32], &[f32]), ShapeError> {
        self.tessellation()
            .map(|t| (t.us.as_slice(), t.vs.as_slice()))
            .map_err(Clone::clone)
    }

    /// The hit on the true surface near a tessellation hit: Newton's method
    /// on `S(u, v) − (o + t·d) = 0` in object space, in `f64`, from the
    /// tessellation's `(u, v, t)`, until the step is below 10⁻¹² of the
    /// parameter ranges (at most 16 steps; from a seed on the tessellation it
    /// converges quadratically). `None` when it leaves the parameter range or
    /// `(0, tmax]`, or does not converge: the tessellation's answer is then the
    /// only one.
    #[must_use]
    pub fn surface_hit(&self, ray: &Ray, seed: &Hit) -> Option<SurfaceHit> {
        let r = self.common.world_to_object().ray(ray);
        let (o, d) = (r.o.as_dvec3(), r.d.as_dvec3());
        let (mut u, mut v, mut t) = (seed.dg.u as f64, seed.dg.v as f64, seed.t as f64);
        let (ru, rv) = (
            (self.u.t1 - self.u.t0) as f64,
            (self.v.t1 - self.v.t0) as f64,
        );
        for _ in 0..16 {
            let (p, dpdu, dpdv) = self.evaluate_f64(u, v);
            let f = p - (o + d * t);
            // J = [dpdu, dpdv, −d]; solve J·δ = −f by Cramer's rule
            let c = -d;
            let det = dpdu.dot(dpdv.cross(c));
            if det == 0.0 || !det.is_finite() {
                return None;
            }
            let du = -f.dot(dpdv.cross(c)) / det;
            let dv = -dpdu.dot(f.cross(c)) / det;
            let dt = -dpdu.dot(dpdv.cross(f)) / det;
            u += du;
            v += dv;
            t += dt;
            let inside = (self.u.t0 as f64..=self.u.t1 as f64).contains(&u)
                && (self.v.t0 as f64..=self.v.t1 as f64).contains(&v);
            if !inside || !(t > 0.0) || t > ray.tmax as f64 {
                return None;
            }
            if du.abs() <= 1e-12 * ru && dv.abs() <= 1e-12 * rv {
                let (p, dpdu, dpdv) = self.evaluate_f64(u, v);
                return Some(SurfaceHit {
                    t,
                    u,
                    v,
                    p,
                    dpdu,
                    dpdv,
                });
            }
        }
        None
    }
}

impl Refines for Nurbs {
    /// The tessellation's triangle mesh.
    fn refine(&self) -> Result<Arc<MeshData>, ShapeError> {
        self.tessellation()
            .map(|t| t.data.clone())
            .map_err(Clone::clone)
    }

    /// With the `"surface"` intersector, the tessellation's hit moved onto
    /// the true surface by [`Nurbs::surface_hit`]: `t`, the point, `(u, v)`,
    /// the derivatives and the normal of the surface there (the normal on the
    /// side of the tessellation's); the hit itself where Newton's method
    /// does not converge, with the `"mesh"` intersector, and for the
    /// certified method (whose answer is the reference's: the
    /// tessellation's exact hit).
    fn moves_hits(&self) -> bool {
        self.intersector != NurbsIntersector::Mesh
    }

    fn on_surface(&self, ray: &Ray, hit: Hit, method: Method) -> Hit {
        if self.intersector == NurbsIntersector::Mesh || method == Method::Certified {
            return hit;
        }
        let Some(s) = self.surface_hit(ray, &hit) else {
            return hit;
        };
        let local = DifferentialGeometry {
            p: s.p.as_vec3(),
            u: s.u as f32,
            v: s.v as f32,
            dpdu: s.dpdu.as_vec3(),
            dpdv: s.dpdv.as_vec3(),
            n: s.dpdu.cross(s.dpdv).normalize_or_zero().as_vec3(),
            dndu: Vec3::ZERO,
            dndv: Vec3::ZERO,
            shape: self.common.id,
            prim: hit.dg.prim,
        };
        let mut dg = local.transformed(&self.common.object_to_world);
        if dg.n == Vec3::ZERO {
            dg.n = hit.dg.n;
        } else if dg.n.dot(hit.dg.n) < 0.0 {
            dg.n = -dg.n;
        }
        Hit {
            t: s.t as f32,
            dg,
            p_error: None,
            barycentric: None,
        }
    }

    fn refined_yet(&self) -> Option<Result<Arc<MeshData>, ShapeError>> {
        self.mesh
            .get()
            .map(|r| r.as_ref().map(|t| t.data.clone()).map_err(Clone::clone))
    }
}

impl MeshShape for Nurbs {
    fn common(&self) -> &ShapeCommon {
        &self.common
    }

    fn kind(&self) -> ShapeKind<'_> {
        ShapeKind::Refined(RefinedRef::Nurbs(self))
    }

    /// The box of the control points (the convex hull property).
    fn object_bound(&self) -> Bounds3 {
        self.bound
    }
}
