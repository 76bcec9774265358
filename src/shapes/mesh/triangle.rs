use std::sync::Arc;

use glam::{DVec3, Vec2, Vec3};

use super::mesh_data::MeshData;
pub use super::triangle_kernels::TriangleHit;
use super::triangle_kernels::{
    algebraic, checked, cramer, moller_trumbore, watertight_in, Escalate, Sheared, Watertight,
};
use crate::geometry::bounds::gamma;
use crate::geometry::{coordinate_system, Bounds3, Ray, Transform};
use crate::interaction::{DifferentialGeometry, Hit, NearestHit};
use crate::method::Method;

/// One triangle of a [`TriangleMesh`](super::TriangleMesh): an index into
/// the mesh's shared data, tested in world space.
#[derive(Debug, Clone)]
pub struct Triangle {
    data: Arc<MeshData>,
    tri: u32,
}

impl Triangle {
    /// Triangle `tri` (among the mesh's kept triangles).
    #[must_use]
    pub fn new(data: Arc<MeshData>, tri: u32) -> Triangle {
        Triangle { data, tri }
    }

    /// The three world-space vertices.
    #[must_use]
    pub fn vertices(&self) -> [Vec3; 3] {
        let v = self.data.tris[self.tri as usize];
        [
            self.data.p[v[0] as usize],
            self.data.p[v[1] as usize],
            self.data.p[v[2] as usize],
        ]
    }

    /// The triangle's index in the file's `indices` (what `prim` reports).
    #[must_use]
    pub fn file_index(&self) -> u32 {
        self.data.file_index[self.tri as usize]
    }

    fn uvs(&self) -> [Vec2; 3] {
        match &self.data.uv {
            Some(uv) => {
                let v = self.data.tris[self.tri as usize];
                [uv[v[0] as usize], uv[v[1] as usize], uv[v[2] as usize]]
            }
            None => [
                Vec2::new(0.0, 0.0),
                Vec2::new(1.0, 0.0),
                Vec2::new(1.0, 1.0),
            ],
        }
    }

    /// The basic test by `method` (quadric methods mean the watertight test):
    /// `t` in `(0, tmax]` and the barycentrics, or `None`.
    #[must_use]
    pub fn basic_intersect(&self, ray: &Ray, method: Method) -> Option<TriangleHit> {
        let [p0, p1, p2] = self.vertices();
        test_triangle(ray, method, p0, p1, p2)
    }

    /// The differential geometry at barycentrics `b` (pbrt-v3's): `dpdu`,
    /// `dpdv` from the uv parameterization, or a frame about the normal when
    /// the uv matrix is degenerate; `n = normalize(dp02 × dp12)`, turned to
    /// the side of the shading normal when the mesh has normals, else flipped
    /// for ReverseOrientation and a mirroring transform.
    #[must_use]
    pub fn geometry(&self, b: [f32; 3]) -> DifferentialGeometry {
        self.geometry_of(self.vertices(), b)
    }

    /// [`Triangle::geometry`] with the triangle's vertices given (a copy
    /// the search already holds, so that the mesh's positions and indices
    /// are not fetched again for a mesh without uv or normals).
    #[must_use]
    pub fn geometry_of(&self, [p0, p1, p2]: [Vec3; 3], b: [f32; 3]) -> DifferentialGeometry {
        let [uv0, uv1, uv2] = self.uvs();
        let (duv02, duv12) = (uv0 - uv2, uv1 - uv2);
        let (dp02, dp12) = (p0 - p2, p1 - p2);
        let det = duv02.x * duv12.y - duv02.y * duv12.x;
        let mut ng = unit_normal(p0, p1, p2);
        let (mut dpdu, mut dpdv) = (Vec3::ZERO, Vec3::ZERO);
        let degenerate = det.abs() < 1e-8;
        if !degenerate {
            let inv = 1.0 / det;
            dpdu = (dp02 * duv12.y - dp12 * duv02.y) * inv;
            dpdv = (dp12 * duv02.x - dp02 * duv12.x) * inv;
        }
        if degenerate || dpdu.cross(dpdv).length_squared() == 0.0 {
            (dpdu, dpdv) = coordinate_system(ng);
        }
        let p = p0 * b[0] + p1 * b[1] + p2 * b[2];
        let uv = uv0 * b[0] + uv1 * b[1] + uv2 * b[2];
        if let Some(ns) = self.shading_normal(b) {
            if ng.dot(ns) < 0.0 {
                ng = -ng;
            }
        } else if self.data.common.flips_normal() {
            ng = -ng;
        }
        DifferentialGeometry {
            p,
            u: uv.x,
            v: uv.y,
            dpdu,
            dpdv,
            n: ng,
            dndu: Vec3::ZERO,
            dndv: Vec3::ZERO,
            shape: self.data.common.id,
            prim: self.file_index(),
        }
    }

    /// pbrt-v3's bound on the rounding error of the point `Σ bᵢ pᵢ` computed
    /// from barycentrics: `γ₇ Σ |bᵢ pᵢ|` per axis (section 3.9.2). It bounds the
    /// distance of the computed point from the triangle's plane, which is what
    /// spawning a ray off the surface needs.
    #[must_use]
    pub fn point_error(&self, b: [f32; 3]) -> Vec3 {
        point_error_of(self.vertices(), b)
    }

    fn shading_normal(&self, b: [f32; 3]) -> Option<Vec3> {
        let n = self.data.n.as_ref()?;
        let v = self.data.tris[self.tri as usize];
        let ns = n[v[0] as usize] * b[0] + n[v[1] as usize] * b[1] + n[v[2] as usize] * b[2];
        ns.try_normalize()
    }

    /// The barycentrics of a point in the triangle's plane (from the two
    /// largest components of the normal, where the projection is best).
    #[must_use]
    pub fn barycentrics_of(&self, p: Vec3) -> [f32; 3] {
        let [p0, p1, p2] = self.vertices();
        let n = (p1 - p0).cross(p2 - p0);
        let a = n.abs();
        let (i, j) = if a.x >= a.y && a.x >= a.z {
            (1, 2)
        } else if a.y >= a.z {
            (2, 0)
        } else {
            (0, 1)
        };
        let area = |a: Vec3, b: Vec3, c: Vec3| {
            (b[i] - a[i]) * (c[j] - a[j]) - (b[j] - a[j]) * (c[i] - a[i])
        };
        let total = area(p0, p1, p2);
        if total == 0.0 {
            return [1.0 / 3.0; 3];
        }
        let b1 = area(p0, p, p2) / total;
        let b2 = area(p0, p1, p) / total;
        [1.0 - b1 - b2, b1, b2]
    }
}

/// [`Triangle::point_error`] of the vertices `p`.
fn point_error_of([p0, p1, p2]: [Vec3; 3], b: [f32; 3]) -> Vec3 {
    ((p0 * b[0]).abs() + (p1 * b[1]).abs() + (p2 * b[2]).abs()) * gamma(7)
}

/// `normalize((p0 − p2) × (p1 − p2))`, in `f64` (the cross product of edges
/// near 10²⁰, and the edges themselves near `f32::MAX`, overflow `f32`),
/// from the two edges at the vertex opposite the longest edge: the same
/// vector, but on a sliver with one vertex far from the other two, the two
/// long edges round alike and their cross product cancels to 0.
fn unit_normal(p0: Vec3, p1: Vec3, p2: Vec3) -> Vec3 {
    let [a, b, c] = [p0, p1, p2].map(|p| p.as_dvec3());
    // (a − c) × (b − c) = (b − a) × (c − a) = (c − b) × (a − b)
    let (ab, bc, ca) = ((b - a).length(), (c - b).length(), (a - c).length());
    let n = if bc >= ab && bc >= ca {
        (b - a).cross(c - a)
    } else if ca >= ab {
        (c - b).cross(a - b)
    } else {
        (a - c).cross(b - c)
    };
    let n = n.normalize_or_zero();
    if n != DVec3::ZERO {
        return n.as_vec3();
    }
    // still 0: a sliver whose edges differ past f64's 53 bits (vertices
    // near 10³⁷ and 10⁹ apart). The cross product again, each edge an exact
    // sum of two f64 (TwoSum), each product an exact pair (FMA), the terms
    // summed with Neumaier's compensation.
    cross_compensated([p0, p1, p2])
        .normalize_or_zero()
        .as_vec3()
}

/// `(b − a) × (c − a)` for `f32` vertices, from exact edges and products:
/// good to a few ulps of the result however the terms cancel.
fn cross_compensated([a, b, c]: [Vec3; 3]) -> DVec3 {
    let two_sum = |x: f64, y: f64| {
        let s = x + y;
        let bb = s - x;
        (s, (x - (s - bb)) + (y - bb))
    };
    let edge = |p: Vec3, q: Vec3| -> [(f64, f64); 3] {
        std::array::from_fn(|i| two_sum(f64::from(p[i]), -f64::from(q[i])))
    };
    let (e1, e2) = (edge(b, a), edge(c, a));
    // every exact product term of x·y − z·w, x..w double-doubles
    let component = |x: (f64, f64), y: (f64, f64), z: (f64, f64), w: (f64, f64)| {
        let mut terms = Vec::with_capacity(16);
        for (s, (u, v)) in [(1.0, (x, y)), (-1.0, (z, w))] {
            for p in [u.0, u.1] {
                for q in [v.0, v.1] {
                    let hi = p * q;
                    terms.push(s * hi);
                    terms.push(s * p.mul_add(q, -hi));
                }
            }
        }
        // Neumaier's compensated sum
        let (mut sum, mut comp) = (0.0f64, 0.0f64);
        for t in terms {
            let s2 = sum + t;
            comp += if sum.abs() >= t.abs() {
                (sum - s2) + t
            } else {
                (t - s2) + sum
            };
            sum = s2;
        }
        sum + comp
    };
    DVec3::new(
        component(e1[1], e2[2], e1[2], e2[1]),
        component(e1[2], e2[0], e1[0], e2[2]),
        component(e1[0], e2[1], e1[1], e2[0]),
    )
}

/// Runs a triangle search on `ray` with its direction scaled to a largest
/// component in `[1, 2)` by a power of two ([`Ray::unit_scaled`]) and scales
/// the hit's `t` back: exact, so every triangle method's answer is the same
/// for `d` and `2^k·d`, and no method's products overflow or underflow for a
/// very long or very short direction. The certified method's search sees
/// the ray as it is ([`Ray::unit_scaled_if`]). The entry of every mesh
/// search.
pub(crate) fn unit_scaled_search<H: HitT>(
    ray: &Ray,
    method: Method,
    search: impl FnOnce(&Ray) -> Option<H>,
) -> Option<H> {
    let (r, k) = ray.unit_scaled_if(method.scales_the_ray());
    let mut h = search(&r)?;
    let t = h.t_mut();
    *t = k.t(*t);
    (*t > 0.0 && *t <= ray.tmax).then_some(h)
}

/// A search's answer with a ray parameter ([`unit_scaled_search`] scales
/// it back).
pub(crate) trait HitT {
    /// The ray parameter.
    fn t_mut(&mut self) -> &mut f32;
}

impl HitT for Hit {
    fn t_mut(&mut self) -> &mut f32 {
        &mut self.t
    }
}

impl HitT for NearestHit {
    fn t_mut(&mut self) -> &mut f32 {
        &mut self.t
    }
}

/// One triangle, given by its three vertices, by `method` (quadric methods
/// mean the watertight test), on any ray: `t` in `(0, tmax]` and the
/// barycentrics, or `None`. The direction is scaled as every mesh search
/// scales it ([`Ray::unit_scaled`]), so the answer is the one a mesh of this
/// one triangle gives.
#[must_use]
pub fn test_triangle(
    ray: &Ray,
    method: Method,
    p0: Vec3,
    p1: Vec3,
    p2: Vec3,
) -> Option<TriangleHit> {
    let (r, k) = ray.unit_scaled_if(method.scales_the_ray());
    let mut h = test(&r, method, p0, p1, p2)?;
    h.t = k.t(h.t);
    (h.t > 0.0 && h.t <= ray.tmax).then_some(h)
}

/// The basic test of three vertices by `method` (a quadric method means the
/// watertight test: [`Method::on_triangle`]): `t` in `(0, tmax]` and the
/// barycentrics, or `None`. `ray`'s direction should be scaled as
/// [`unit_scaled_search`] does.
#[must_use]
pub fn test(ray: &Ray, method: Method, p0: Vec3, p1: Vec3, p2: Vec3) -> Option<TriangleHit> {
    let h = match method.on_triangle() {
        Method::Algebraic => algebraic(ray, p0, p1, p2),
        Method::Cramer => cramer(ray, p0, p1, p2),
        Method::MollerTrumbore => moller_trumbore(ray, p0, p1, p2),
        Method::Certified => super::triangle_certified::intersect(ray, [p0, p1, p2]),
        // after `on_triangle`, a quadric method is never seen here
        Method::Watertight
        | Method::Textbook
        | Method::QForm
        | Method::Geometric
        | Method::HearnBaker
        | Method::HearnBakerQForm
        | Method::F64QForm
        | Method::Interval => watertight_escalated(ray, &Sheared::new(ray), p0, p1, p2),
    }?;
    checked(ray, h)
}

/// The watertight test in the frame `s` of `ray`, with what its `f32`
/// frame cannot decide answered by a test that can
/// ([`super::triangle_kernels::Escalate`]): the sign of `t` of a ray its
/// edge functions put inside, from the plane's `t` in `f64` with a bound
/// and exactly where the bound cannot decide
/// ([`super::triangle_certified::plane_crossing`]); a triangle whose frame
/// overflowed or whose edge functions are all 0, by the certified test
/// (the exact answer). Each escalation is counted
/// ([`crate::shapes::watertight_escalations`]).
#[inline]
pub(crate) fn watertight_escalated(
    ray: &Ray,
    s: &Sheared,
    p0: Vec3,
    p1: Vec3,
    p2: Vec3,
) -> Option<TriangleHit> {
    match watertight_in(ray, s, p0, p1, p2) {
        Watertight::Hit(h) => Some(h),
        Watertight::Miss => None,
        Watertight::Escalate(e) => escalate(ray, e, [p0, p1, p2]),
    }
}

/// [`watertight_escalated`]'s answer to an escalation (out of line: rare).
#[cold]
#[inline(never)]
fn escalate(ray: &Ray, e: Escalate, p: [Vec3; 3]) -> Option<TriangleHit> {
    crate::shapes::note_watertight_escalation();
    match e {
        Escalate::TSign { b } => {
            super::triangle_certified::plane_crossing(ray, p).map(|t| TriangleHit { t, b })
        }
        Escalate::Whole => super::triangle_certified::intersect(ray, p),
    }
}

/// A mesh search's triangle test for one ray: `method`'s, with the
/// watertight test's frame ([`Sheared`]) or the certified test's computed
/// once.
#[derive(Clone, Copy, Debug)]
pub(crate) struct RayTest {
    method: Method,
    sheared: Option<Sheared>,
    pack: Option<super::triangle_pack::PackFrame>,
    certified: Option<super::triangle_certified::Frame>,
}

impl RayTest {
    /// The test of `method` on `ray` (scaled as the search scales it).
    pub(crate) fn new(ray: &Ray, method: Method) -> RayTest {
        let on = method.on_triangle();
        let sheared = (on == Method::Watertight).then(|| Sheared::new(ray));
        RayTest {
            method,
            sheared,
            // the watertight test's frame for its rejection step, or the same
            // frame for the certified test's bounded one
            pack: matches!(on, Method::Watertight | Method::Certified).then(|| {
                let s = sheared.unwrap_or_else(|| Sheared::new(ray));
                let [kx, ky, kz] = s.k;
                super::triangle_pack::PackFrame {
                    k: s.k,
                    o: [ray.o[kx], ray.o[ky], ray.o[kz]],
                    sx: s.sx,
                    sy: s.sy,
                }
            }),
            certified: (on == Method::Certified)
                .then(|| super::triangle_certified::Frame::new(ray)),
        }
    }

    /// [`RayTest::test`], and for the certified method the ball of the
    /// plane's `t` where its bounds decided the hit (which
    /// [`Nearest::offer_with`] keeps for the winner's point).
    #[inline]
    pub(crate) fn test_with_ball(
        &self,
        ray: &Ray,
        p0: Vec3,
        p1: Vec3,
        p2: Vec3,
    ) -> Option<(TriangleHit, Option<crate::numeric::Ball>)> {
        if let Some(f) = &self.certified {
            return super::triangle_certified::intersect_with_ball(ray, f, [p0, p1, p2])
                .and_then(|(h, b)| checked(ray, h).map(|h| (h, b)));
        }
        self.test(ray, p0, p1, p2).map(|h| (h, None))
    }

    /// A bit per lane of `p` (of its four) left for [`RayTest::test`] to
    /// decide: for the watertight and the certified tests, all but those
    /// the exact test certainly misses ([`super::triangle_pack::keep`]),
    /// which neither hits; for the other methods, every lane.
    #[inline]
    pub(crate) fn keep(&self, p: &super::triangle_pack::TrianglePack) -> u32 {
        match &self.pack {
            Some(f) => super::triangle_pack::keep(f, p),
            None => 0b1111,
        }
    }

    /// The watertight test's frame as the packs use it (for tests).
    #[cfg(test)]
    pub(crate) fn pack_frame(&self) -> Option<super::triangle_pack::PackFrame> {
        self.pack
    }

    /// [`test`] of the three vertices: the same answer.
    #[inline]
    pub(crate) fn test(&self, ray: &Ray, p0: Vec3, p1: Vec3, p2: Vec3) -> Option<TriangleHit> {
        if let Some(s) = &self.sheared {
            return watertight_escalated(ray, s, p0, p1, p2).and_then(|h| checked(ray, h));
        }
        if let Some(f) = &self.certified {
            return super::triangle_certified::intersect_in(ray, f, [p0, p1, p2])
                .and_then(|h| checked(ray, h));
        }
        test(ray, self.method, p0, p1, p2)
    }
}

/// A triangle is not a shape of its own: it is tested as part of its mesh
/// (see [`super::TriangleMesh`]). These are its single-triangle answers.
impl Triangle {
    /// The box of the three vertices.
    #[must_use]
    pub fn world_bound(&self) -> Bounds3 {
        let [a, b, c] = self.vertices();
        Bounds3::new(a, b).union_point(c)
    }

    /// The hit by `method`, with its differential geometry (none when the
    /// mesh's alpha is 0).
    #[must_use]
    pub fn intersect(&self, ray: &Ray, method: Method) -> Option<Hit> {
        if self.data.alpha_zero {
            return None;
        }
        let h = self.basic_intersect(ray, method)?;
        let dg = self.geometry(h.b);
        Some(Hit {
            t: h.t,
            p_error: Some(self.point_error(h.b)),
            dg,
            barycentric: Some(h.b),
        })
    }

    /// Whether the ray hits (never, when the mesh's shadow alpha is 0).
    #[must_use]
    pub fn intersect_p(&self, ray: &Ray, method: Method) -> bool {
        !self.data.shadow_alpha_zero && self.basic_intersect(ray, method).is_some()
    }

    /// The area, in world space.
    #[must_use]
    pub fn area(&self) -> f32 {
        let [a, b, c] = self.vertices();
        0.5 * (b - a).cross(c - a).length()
    }

    /// The interpolated normal `N` and tangent `S` where the mesh has them,
    /// with `dndu`, `dndv` from the normals' uv derivatives.
    #[must_use]
    pub fn shading_geometry(
        &self,
        _object_to_world: &Transform,
        dg: &DifferentialGeometry,
    ) -> DifferentialGeometry {
        let Some(n) = &self.data.n else { return *dg };
        let b = self.barycentrics_of(dg.p);
        let Some(ns) = self.shading_normal(b) else {
            return *dg;
        };
        let v = self.data.tris[self.tri as usize];
        let ss = match &self.data.s {
            Some(s) => s[v[0] as usize] * b[0] + s[v[1] as usize] * b[1] + s[v[2] as usize] * b[2],
            None => dg.dpdu,
        };
        let ts = ns.cross(ss);
        let (ss, ts) = if ts.length_squared() > 0.0 {
            (ts.cross(ns).normalize(), ts.normalize())
        } else {
            coordinate_system(ns)
        };
        let [uv0, uv1, uv2] = self.uvs();
        let (duv02, duv12) = (uv0 - uv2, uv1 - uv2);
        let (dn1, dn2) = (
            n[v[0] as usize] - n[v[2] as usize],
            n[v[1] as usize] - n[v[2] as usize],
        );
        let det = duv02.x as f64 * duv12.y as f64 - duv02.y as f64 * duv12.x as f64;
        let (dndu, dndv) = if det.abs() < 1e-16 {
            (Vec3::ZERO, Vec3::ZERO)
        } else {
            let inv = 1.0 / det;
            let (d1, d2) = (dn1.as_dvec3(), dn2.as_dvec3());
            let du: DVec3 = (d1 * duv12.y as f64 - d2 * duv02.y as f64) * inv;
            let dv: DVec3 = (d2 * duv02.x as f64 - d1 * duv12.x as f64) * inv;
            (du.as_vec3(), dv.as_vec3())
        };
        DifferentialGeometry {
            n: ns,
            dpdu: ss,
            dpdv: ts,
            dndu,
            dndv,
            ..*dg
        }
    }
}

/// The shading geometry at a hit `dg` on the mesh `data` (the interpolated
/// `N` and `S` of the triangle `dg.prim` names); `dg` itself when the mesh has
/// no normals or `dg.prim` is not one of its triangles.
#[must_use]
pub fn shading_at(
    data: &Arc<MeshData>,
    object_to_world: &Transform,
    dg: &DifferentialGeometry,
) -> DifferentialGeometry {
    match data.file_index.binary_search(&dg.prim) {
        Ok(k) => Triangle::new(data.clone(), k as u32).shading_geometry(object_to_world, dg),
        Err(_) => *dg,
    }
}

/// The one nearest-hit rule over a mesh's triangles: the smaller `t`, and of
/// equal `t` (a shared edge or vertex) the smaller index in the file, so the
/// answer does not depend on the order triangles are visited in. For the
/// certified method, whose `t` are correctly rounded, equal `t` are ordered
/// by their exact values first, and the winner's point is certified
/// ([`super::triangle_certified`]).
#[derive(Clone, Copy, Debug, Default)]
pub struct Nearest {
    best: Option<(f32, u32, [f32; 3], [Vec3; 3])>,
    certified: Option<Ray>,
    // the certified winner's plane `t` ball, where the search has it
    t_ball: Option<crate::numeric::Ball>,
}

impl Nearest {
    /// The nearest hit of `ray` by `method` (the ray the triangles are tested
    /// with, after [`unit_scaled_search`] scaled it).
    #[must_use]
    pub fn new(ray: &Ray, method: Method) -> Nearest {
        Nearest {
            best: None,
            certified: (method == Method::Certified).then_some(*ray),
            t_ball: None,
        }
    }

    /// Considers the hit `h` on kept triangle `k` of `data`, whose vertices
    /// are `v`.
    pub fn offer(&mut self, data: &MeshData, k: u32, v: [Vec3; 3], h: TriangleHit) {
        self.offer_with(data, k, v, h, None);
    }

    /// [`Nearest::offer`], with the certified test's ball of the plane's
    /// `t` for this hit, if it has one (kept with the winner, so that its
    /// point does not compute it again).
    pub(crate) fn offer_with(
        &mut self,
        data: &MeshData,
        k: u32,
        v: [Vec3; 3],
        h: TriangleHit,
        t_ball: Option<crate::numeric::Ball>,
    ) {
        let better = self.best.is_none_or(|(t, bk, _, _)| {
            if h.t != t {
                return h.t < t;
            }
            let by_index = data.file_index[k as usize] < data.file_index[bk as usize];
            match &self.certified {
                None => by_index,
                Some(ray) => {
                    let (p, q) = (data.vertices(k as usize), data.vertices(bk as usize));
                    match super::triangle_certified::order(ray, p, q) {
                        std::cmp::Ordering::Less => true,
                        std::cmp::Ordering::Equal => by_index,
                        std::cmp::Ordering::Greater => false,
                    }
                }
            }
        });
        if better {
            self.best = Some((h.t, k, h.b, v));
            self.t_ball = t_ball;
        }
    }

    /// The nearest `t` so far.
    #[must_use]
    pub fn t(&self) -> Option<f32> {
        self.best.map(|(t, _, _, _)| t)
    }

    /// The `t` beyond which nothing need be visited: the nearest `t`, or for
    /// the certified method the next `f32` above it (a triangle whose exact
    /// `t` is below the winner's may round to the same `f32`).
    #[must_use]
    pub fn cull_t(&self) -> Option<f32> {
        let t = self.t()?;
        Some(if self.certified.is_some() {
            crate::numeric::next_up(t)
        } else {
            t
        })
    }

    /// The winner's basic hit ([`NearestHit`]): no differential geometry,
    /// its normal `(p0 − p2) × (p1 − p2)` from the vertices offered.
    #[must_use]
    pub fn basic(&self, data: &MeshData) -> Option<NearestHit> {
        let (t, k, b, [p0, p1, p2]) = self.best?;
        Some(NearestHit {
            t,
            shape: data.common.id,
            prim: data.file_index[k as usize],
            barycentric: Some(b),
            ng: (p0 - p2).cross(p1 - p2),
        })
    }

    /// The winner's hit, its differential geometry built once, here.
    #[must_use]
    pub fn hit(&self, data: &Arc<MeshData>) -> Option<Hit> {
        let (t, k, b, v) = self.best?;
        let tri = Triangle::new(data.clone(), k);
        let mut dg = tri.geometry_of(v, b);
        let certified = self
            .certified
            .and_then(|ray| super::triangle_certified::point_with(&ray, v, self.t_ball));
        let p_error = match certified {
            Some((p, e)) => {
                dg.p = p;
                e
            }
            None => point_error_of(v, b),
        };
        Some(Hit {
            t,
            dg,
            p_error: Some(p_error),
            barycentric: Some(b),
        })
    }
}
