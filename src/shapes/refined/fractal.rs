//! Fractals refined on demand (extensions): the Menger sponge, a
//! self-similar solid made by instancing, and fractal terrain, midpoint
//! displacement into a height field.
//!
//! Both refine into a triangle mesh once, lazily, at a level that is
//! either given or chosen from the camera (`"auto"`: the level at which the
//! finest detail spans under a pixel, see
//! [`Scene::choose_levels`](crate::scene::Scene::choose_levels)), so a scene
//! pays only for the detail it can show. Every mesh path then traces them
//! unchanged: the BVH, Embree's triangles, the exact triangle answers.

use std::sync::{Arc, OnceLock};

use glam::Vec3;

use super::heightfield::{Heightfield, HeightfieldIntersector};
use super::subdiv::{level_param, LevelLimits, LevelOfDetail};
use crate::geometry::{Bounds3, Ray, Transform};
use crate::interaction::{DifferentialGeometry, Hit};
use crate::method::Method;
use crate::params::{ParamSet, SceneError};
use crate::shapes::mesh::mesh_data::{MeshData, MeshInput};
use crate::shapes::{
    MeshShape, RefinedRef, Refines, Shape, ShapeCommon, ShapeError, ShapeKind, ShapeSite,
};

/// The deepest Menger sponge: depth 5 is about 13 million triangles
/// (2·20⁵ + 4·8⁵ faces); depth 6 would be 256 million.
pub const MAX_DEPTH: u32 = 5;

/// The deepest sponge `"depth" "auto"` chooses unless `"maxdepth"` says.
pub const DEPTH_AUTO_CAP: u32 = 4;

/// The Menger sponge of depth `d` over the cube `[−1, 1]³` (object space).
///
/// Depth 0 is the cube. Depth `d` is 20 copies of depth `d − 1`, one third
/// the size, at the corners and edge midpoints of a 3 × 3 × 3 grid (the
/// centre and the six face centres left out). The copies are placed by
/// instancing: each is translated by an integer multiple of 3^(d−1) in the
/// lattice of the `3^d` cells a side, so the composed translations are
/// exact integers, never rounded.
///
/// The refined mesh keeps only the faces between a filled cell and an
/// empty one (or the outside), two triangles each, numbered in cell order
/// (`x` fastest, then `y`, then `z`) and, within a cell, the −x, +x, −y,
/// +y, −z, +z faces. A lattice point is one vertex, shared by every face
/// that meets at it: its object-space coordinate `2i/3^d − 1` is rounded to
/// `f32` once, so two cubes that touch share the same `f32` corners, and the
/// watertight triangle test leaves no crack at the seams between copies.
#[derive(Debug)]
pub struct Menger {
    common: ShapeCommon,
    depth: u32,
    /// How the depth is chosen (`"depth" "auto"`).
    pub lod: LevelOfDetail,
    mesh: OnceLock<Result<Arc<MeshData>, ShapeError>>,
}

/// Whether cell `c` of the depth-`depth` sponge's lattice is filled: at no
/// level do two of its coordinates' base-3 digits equal 1 (a cell in the
/// middle cross of a sub-cube at some level is one of the holes).
#[must_use]
pub fn menger_filled(depth: u32, c: [i64; 3]) -> bool {
    let n = 3i64.pow(depth);
    if c.iter().any(|&x| x < 0 || x >= n) {
        return false;
    }
    let mut c = c;
    for _ in 0..depth {
        let ones = c.iter().filter(|&&x| x % 3 == 1).count();
        if ones >= 2 {
            return false;
        }
        for x in &mut c {
            *x /= 3;
        }
    }
    true
}

/// The faces of the depth-`d` sponge: 2·20^d + 4·8^d (the surface area
/// `2(20/9)^d + 4(8/9)^d` of the unit sponge in cells of side `3^−d`).
#[must_use]
pub fn menger_faces(depth: u32) -> u64 {
    2 * 20u64.pow(depth) + 4 * 8u64.pow(depth)
}

/// The depth-`depth` sponge's triangle count in words: exact while it fits
/// in `u64`, else its size (the count overflows `u64` past depth 14).
fn about_triangles(depth: u32) -> String {
    let d = f64::from(depth);
    let n = 2.0 * (2.0 * 20f64.powf(d) + 4.0 * 8f64.powf(d));
    match (20u64.checked_pow(depth), 8u64.checked_pow(depth)) {
        (Some(a), Some(b)) if n < 1e18 => (4 * a + 8 * b).to_string(),
        _ if n.is_finite() => format!("about {n:.2e}"),
        _ => format!("about 10^{:.0}", d * 20f64.log10()),
    }
}

impl Menger {
    /// The sponge of depth `depth` placed by `common`. Errors: a depth past
    /// [`MAX_DEPTH`].
    pub fn new(depth: u32, common: ShapeCommon) -> Result<Menger, ShapeError> {
        if depth > MAX_DEPTH {
            return Err(ShapeError::Invalid {
                shape: "menger",
                reason: format!(
                    "depth {depth} makes {} triangles: at most depth {MAX_DEPTH}",
                    about_triangles(depth)
                ),
            });
        }
        Ok(Menger {
            common,
            depth,
            lod: LevelOfDetail::fixed(),
            mesh: OnceLock::new(),
        })
    }

    /// `Shape "menger"`: `"integer depth"` (default 3), or `"string depth"
    /// "auto"` with `"integer maxdepth"` (default [`DEPTH_AUTO_CAP`]).
    pub fn from_params(set: &ParamSet, site: &mut ShapeSite) -> Result<Arc<dyn Shape>, SceneError> {
        let limits = LevelLimits {
            cap_name: "maxdepth",
            default: 3,
            auto_cap: DEPTH_AUTO_CAP,
            max: MAX_DEPTH,
        };
        let (depth, lod) = level_param(set, site, &["depth"], limits)?;
        let mut m = Menger::new(depth, site.common).map_err(|e| site.error_in(set, "depth", e))?;
        // the deepest it may refine at, against the budget
        let deepest = lod.cap().unwrap_or(depth).max(depth);
        super::budget::check(
            "menger",
            &format!("depth {deepest}"),
            u128::from(2 * menger_faces(deepest.min(MAX_DEPTH))),
            super::budget::MENGER,
        )
        .map_err(|e| site.error_in(set, "depth", e))?;
        m.lod = lod;
        Ok(Arc::new(m))
    }

    /// The depth it refines at: the chosen one under `"auto"`, else the given.
    #[must_use]
    pub fn depth(&self) -> u32 {
        self.lod.effective(self.depth)
    }

    /// The object-space mesh of the depth-`depth` sponge (see [`Menger`]).
    #[must_use]
    pub fn mesh_input(depth: u32) -> MeshInput {
        let n = 3i64.pow(depth);
        // the filled cells, by instancing: each level's copies translated by
        // integer multiples of its cell size
        let mut cells: Vec<[i64; 3]> = vec![[0, 0, 0]];
        for level in (0..depth).rev() {
            let step = 3i64.pow(level);
            let mut next = Vec::with_capacity(cells.len() * 20);
            for c in &cells {
                for k in 0..27 {
                    let d = [k % 3, (k / 3) % 3, k / 9];
                    if d.iter().filter(|&&x| x == 1).count() >= 2 {
                        continue;
                    }
                    next.push([c[0] + d[0] * step, c[1] + d[1] * step, c[2] + d[2] * step]);
                }
            }
            cells = next;
        }
        cells.sort_by_key(|c| (c[2], c[1], c[0]));
        let side = (n + 1) as usize;
        let mut vertex = vec![u32::MAX; side * side * side];
        let mut p = Vec::new();
        let mut indices = Vec::with_capacity(6 * menger_faces(depth) as usize);
        let mut at = |q: [i64; 3]| -> i64 {
            let i = q[0] as usize + side * (q[1] as usize + side * q[2] as usize);
            if vertex[i] == u32::MAX {
                vertex[i] = p.len() as u32;
                let w = |x: i64| (2.0 * x as f64 / n as f64 - 1.0) as f32;
                p.push(Vec3::new(w(q[0]), w(q[1]), w(q[2])));
            }
            i64::from(vertex[i])
        };
        for c in &cells {
            for axis in 0..3 {
                for positive in [false, true] {
                    let mut nb = *c;
                    nb[axis] += if positive { 1 } else { -1 };
                    if menger_filled(depth, nb) {
                        continue;
                    }
                    let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
                    let mut base = *c;
                    base[axis] += i64::from(positive);
                    let corner = |du: i64, dv: i64| {
                        let mut q = base;
                        q[u] += du;
                        q[v] += dv;
                        q
                    };
                    let q = [corner(0, 0), corner(1, 0), corner(1, 1), corner(0, 1)];
                    let k = q.map(&mut at);
                    // counter-clockwise seen from outside: e_u × e_v = e_axis
                    if positive {
                        indices.extend([k[0], k[1], k[2], k[0], k[2], k[3]]);
                    } else {
                        indices.extend([k[0], k[2], k[1], k[0], k[3], k[2]]);
                    }
                }
            }
        }
        MeshInput {
            indices,
            p,
            ..MeshInput::default()
        }
    }

    fn refined(&self) -> Result<&Arc<MeshData>, &ShapeError> {
        self.mesh
            .get_or_init(|| {
                let input = Menger::mesh_input(self.depth());
                MeshData::refined("menger", input, &self.common).map(Arc::new)
            })
            .as_ref()
    }
}

impl Refines for Menger {
    fn refine(&self) -> Result<Arc<MeshData>, ShapeError> {
        self.refined().cloned().map_err(Clone::clone)
    }

    fn refined_yet(&self) -> Option<Result<Arc<MeshData>, ShapeError>> {
        self.mesh.get().cloned()
    }
}

impl MeshShape for Menger {
    fn common(&self) -> &ShapeCommon {
        &self.common
    }

    fn kind(&self) -> ShapeKind<'_> {
        ShapeKind::Refined(RefinedRef::Menger(self))
    }

    fn object_bound(&self) -> Bounds3 {
        Bounds3::new(Vec3::splat(-1.0), Vec3::splat(1.0))
    }
}

/// The most levels of fractal terrain: a grid of (2¹² + 1)² heights, 33.5
/// million triangles.
pub const MAX_TERRAIN_LEVELS: u32 = 12;

/// The most levels `"levels" "auto"` chooses unless `"maxlevels"` says.
pub const TERRAIN_AUTO_CAP: u32 = 9;

/// Fractal terrain: a height field over the unit square (object space, as
/// pbrt's `heightfield`) of `(2^L + 1)²` heights made by midpoint
/// displacement (the diamond–square algorithm).
///
/// The four corners get heights `a·r`; each level then sets the centre of
/// every square to the mean of its corners plus `a·2^(−H·l)·r`, and the
/// midpoint of every edge to the mean of its (three or four) neighbours
/// plus the same, with `a` the amplitude, `H` the roughness exponent, `l` the
/// level (0 for the corners) and `r` in `[−1, 1)` a hash of the seed and of
/// the point's position on the finest grid ([`MAX_TERRAIN_LEVELS`]). A
/// point's height depends only on the coarser levels, so the terrain at `L`
/// levels is the terrain at `L − 1` with detail added: its heights at every
/// other row and column are the coarser terrain's, bit for bit. The same
/// seed always makes the same terrain.
///
/// It refines into that height field's mesh ([`Heightfield`], two
/// triangles a cell, numbered as pbrt-v3 numbers them).
#[derive(Debug)]
pub struct FractalTerrain {
    common: ShapeCommon,
    seed: u64,
    amplitude: f32,
    roughness: f32,
    levels: u32,
    /// How the level is chosen (`"levels" "auto"`).
    pub lod: LevelOfDetail,
    field: OnceLock<Result<Heightfield, ShapeError>>,
}

/// A hash of `(seed, x, y)` in `[−1, 1)` (splitmix64).
fn hash_unit(seed: u64, x: u64, y: u64) -> f64 {
    let mut z =
        seed ^ x.wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ y.wrapping_mul(0xc2b2_ae3d_27d4_eb4f);
    for _ in 0..2 {
        z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
    }
    (z >> 11) as f64 / (1u64 << 52) as f64 - 1.0
}

impl FractalTerrain {
    /// A terrain of `levels` levels. Errors: levels past
    /// [`MAX_TERRAIN_LEVELS`], an amplitude or roughness that is not finite,
    /// a negative roughness.
    pub fn new(
        seed: u64,
        amplitude: f32,
        roughness: f32,
        levels: u32,
        common: ShapeCommon,
    ) -> Result<FractalTerrain, ShapeError> {
        let bad = |reason: String| ShapeError::Invalid {
            shape: "fractalterrain",
            reason,
        };
        if levels > MAX_TERRAIN_LEVELS {
            return Err(bad(format!(
                "levels is {levels}: at most {MAX_TERRAIN_LEVELS}"
            )));
        }
        if !amplitude.is_finite() {
            return Err(bad(format!("amplitude is {amplitude}")));
        }
        if !(roughness >= 0.0) || !roughness.is_finite() {
            return Err(bad(format!(
                "roughness is {roughness}: it must be finite and at least 0"
            )));
        }
        Ok(FractalTerrain {
            common,
            seed,
            amplitude,
            roughness,
            levels,
            lod: LevelOfDetail::fixed(),
            field: OnceLock::new(),
        })
    }

    /// `Shape "fractalterrain"`: `"integer seed"` (0), `"float amplitude"`
    /// (0.25), `"float roughness"` (H, 0.8), `"integer levels"` (6) or
    /// `"string levels" "auto"` with `"integer maxlevels"` (default
    /// [`TERRAIN_AUTO_CAP`]).
    pub fn from_params(set: &ParamSet, site: &mut ShapeSite) -> Result<Arc<dyn Shape>, SceneError> {
        let limits = LevelLimits {
            cap_name: "maxlevels",
            default: 6,
            auto_cap: TERRAIN_AUTO_CAP,
            max: MAX_TERRAIN_LEVELS,
        };
        let (levels, lod) = level_param(set, site, &["levels"], limits)?;
        let seed = set.int("seed", 0)?;
        let amplitude = set.float("amplitude", 0.25)?;
        let roughness = set.float("roughness", 0.8)?;
        // the parameter an error is about, in the order they are checked
        let culprit = if levels > MAX_TERRAIN_LEVELS {
            "levels"
        } else if !amplitude.is_finite() {
            "amplitude"
        } else {
            "roughness"
        };
        let mut t = FractalTerrain::new(seed as u64, amplitude, roughness, levels, site.common)
            .map_err(|e| site.error_in(set, culprit, e))?;
        // the most levels it may refine at, against the budget: 2·4^L triangles
        let most = lod
            .cap()
            .unwrap_or(levels)
            .max(levels)
            .min(MAX_TERRAIN_LEVELS);
        super::budget::check(
            "fractalterrain",
            &format!("levels {most}"),
            2u128 << (2 * most),
            super::budget::TERRAIN,
        )
        .map_err(|e| site.error_in(set, "levels", e))?;
        t.lod = lod;
        Ok(Arc::new(t))
    }

    /// The levels it refines at: the chosen ones under `"auto"`, else the given.
    #[must_use]
    pub fn levels(&self) -> u32 {
        self.lod.effective(self.levels)
    }

    /// A bound on `|height|` at any level: `|a|·Σₗ 2^(−H·l)` (a mean of
    /// heights is within their range, and each level adds at most its own
    /// displacement).
    fn height_bound(&self) -> f32 {
        let h = f64::from(self.roughness);
        let sum: f64 = (0..=MAX_TERRAIN_LEVELS)
            .map(|l| (-h * f64::from(l)).exp2())
            .sum();
        (f64::from(self.amplitude.abs()) * sum * (1.0 + 1e-6)) as f32
    }

    /// The `(2^levels + 1)²` heights, row by row (see [`FractalTerrain`]).
    #[must_use]
    pub fn heights(&self, levels: u32) -> Vec<f32> {
        let levels = levels.min(MAX_TERRAIN_LEVELS);
        let n = (1usize << levels) + 1;
        // a point's coordinates on the finest grid, for its hash
        let shift = MAX_TERRAIN_LEVELS - levels;
        let mut z = vec![0.0f64; n * n];
        let a = f64::from(self.amplitude);
        let disp = |x: usize, y: usize, l: u32| {
            let r = hash_unit(self.seed, (x << shift) as u64, (y << shift) as u64);
            a * (-f64::from(self.roughness) * f64::from(l)).exp2() * r
        };
        for (x, y) in [(0, 0), (n - 1, 0), (0, n - 1), (n - 1, n - 1)] {
            z[x + y * n] = disp(x, y, 0);
        }
        let mut step = n - 1;
        let mut l = 1;
        while step > 1 {
            let half = step / 2;
            // diamond: square centres
            for y in (half..n).step_by(step) {
                for x in (half..n).step_by(step) {
                    let mean = (z[(x - half) + (y - half) * n]
                        + z[(x + half) + (y - half) * n]
                        + z[(x - half) + (y + half) * n]
                        + z[(x + half) + (y + half) * n])
                        / 4.0;
                    z[x + y * n] = mean + disp(x, y, l);
                }
            }
            // square: edge midpoints, from their three or four neighbours
            for y in (0..n).step_by(half) {
                let x0 = if (y / half).is_multiple_of(2) {
                    half
                } else {
                    0
                };
                for x in (x0..n).step_by(step) {
                    let mut sum = 0.0;
                    let mut count = 0.0;
                    if x >= half {
                        sum += z[(x - half) + y * n];
                        count += 1.0;
                    }
                    if x + half < n {
                        sum += z[(x + half) + y * n];
                        count += 1.0;
                    }
                    if y >= half {
                        sum += z[x + (y - half) * n];
                        count += 1.0;
                    }
                    if y + half < n {
                        sum += z[x + (y + half) * n];
                        count += 1.0;
                    }
                    z[x + y * n] = sum / count + disp(x, y, l);
                }
            }
            step = half;
            l += 1;
        }
        z.into_iter().map(|h| h as f32).collect()
    }

    fn field(&self) -> Result<&Heightfield, &ShapeError> {
        self.field
            .get_or_init(|| {
                let levels = self.levels();
                let n = (1usize << levels) + 1;
                Heightfield::new(
                    n,
                    n,
                    self.heights(levels),
                    self.common,
                    HeightfieldIntersector::Mesh,
                )
                .map_err(|e| ShapeError::Refinement {
                    shape: "fractalterrain",
                    reason: e.to_string(),
                })
            })
            .as_ref()
    }
}

impl Refines for FractalTerrain {
    fn refine(&self) -> Result<Arc<MeshData>, ShapeError> {
        self.field().map_err(Clone::clone)?.refine()
    }

    fn refined_yet(&self) -> Option<Result<Arc<MeshData>, ShapeError>> {
        match self.field.get()? {
            Ok(h) => h.refined_yet(),
            Err(e) => Some(Err(e.clone())),
        }
    }
}

/// Outside a scene, the terrain is its height field, walked cell by cell
/// (a scene traces its mesh through a BVH).
impl Shape for FractalTerrain {
    fn common(&self) -> &ShapeCommon {
        &self.common
    }

    fn kind(&self) -> ShapeKind<'_> {
        ShapeKind::Refined(RefinedRef::FractalTerrain(self))
    }

    /// The unit square and the height bound: known without refining.
    fn object_bound(&self) -> Bounds3 {
        let b = self.height_bound();
        Bounds3::new(Vec3::new(0.0, 0.0, -b), Vec3::new(1.0, 1.0, b))
    }
    /// The height field's hit (its walk over the cells).
    fn intersect(&self, ray: &Ray, method: Method) -> Option<Hit> {
        self.field().ok()?.intersect(ray, method)
    }

    fn intersect_p(&self, ray: &Ray, method: Method) -> bool {
        self.field().is_ok_and(|f| f.intersect_p(ray, method))
    }

    /// The refined mesh's world-space area (refining it, if no ray has yet).
    fn area(&self) -> f32 {
        self.field().map_or(0.0, Shape::area)
    }

    fn shading_geometry(
        &self,
        object_to_world: &Transform,
        dg: &DifferentialGeometry,
    ) -> DifferentialGeometry {
        self.mesh_shading(object_to_world, dg)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    fn common() -> ShapeCommon {
        ShapeCommon::new(Transform::IDENTITY, false, crate::interaction::ShapeId(1))
    }

    /// 20^d cells filled; the faces kept are the sponge's surface,
    /// 2·20^d + 4·8^d, and every edge is met by as many faces one way
    /// round as the other (a closed surface: no crack, no open seam).
    #[test]
    fn sponge_cells_faces_and_closed_surface() {
        for depth in 0..=3 {
            let n = 3i64.pow(depth);
            let filled = (0..n * n * n)
                .filter(|i| menger_filled(depth, [i % n, (i / n) % n, i / (n * n)]))
                .count();
            assert_eq!(filled as u64, 20u64.pow(depth), "depth {depth}");
            let m = Menger::mesh_input(depth);
            assert_eq!(
                m.indices.len() as u64,
                6 * menger_faces(depth),
                "depth {depth}"
            );
            let mut edges: HashMap<(i64, i64), i64> = HashMap::new();
            for t in m.indices.chunks_exact(3) {
                for k in 0..3 {
                    let (a, b) = (t[k], t[(k + 1) % 3]);
                    *edges.entry((a.min(b), a.max(b))).or_insert(0) += if a < b { 1 } else { -1 };
                }
            }
            assert!(
                edges.values().all(|&c| c == 0),
                "depth {depth}: an open edge"
            );
            // the volume by the divergence theorem: 8·(20/27)^d
            let vol: f64 = m
                .indices
                .chunks_exact(3)
                .map(|t| {
                    let p = |k: usize| m.p[t[k] as usize].as_dvec3();
                    p(0).dot(p(1).cross(p(2))) / 6.0
                })
                .sum();
            let want = 8.0 * (20.0f64 / 27.0).powi(depth as i32);
            assert!(
                (vol - want).abs() < 1e-5 * want,
                "depth {depth}: volume {vol}, not {want}"
            );
        }
    }

    /// The refined sponge's area is the sponge's, `4(2(20/9)^d + 4(8/9)^d)`
    /// for a side of 2; a depth past the limit is an error.
    #[test]
    fn sponge_area_and_limit() {
        for depth in 0..=2 {
            let s = Menger::new(depth, common()).unwrap();
            let want = 4.0
                * (2.0 * (20.0f64 / 9.0).powi(depth as i32)
                    + 4.0 * (8.0f64 / 9.0).powi(depth as i32));
            let a = f64::from(s.area());
            assert!(
                (a - want).abs() < 1e-5 * want,
                "depth {depth}: {a} against {want}"
            );
        }
        assert!(Menger::new(MAX_DEPTH + 1, common()).is_err());
    }

    /// The terrain at L levels is the terrain at L − 1 with detail added, bit
    /// for bit; the seed decides it; heights stay within the bound.
    #[test]
    fn terrain_levels_nest_and_the_seed_decides() {
        let t = FractalTerrain::new(5, 0.3, 0.7, 6, common()).unwrap();
        for l in 1..=6 {
            let (fine, coarse) = (t.heights(l), t.heights(l - 1));
            let (nf, nc) = ((1usize << l) + 1, (1usize << (l - 1)) + 1);
            for y in 0..nc {
                for x in 0..nc {
                    assert_eq!(
                        fine[2 * x + 2 * y * nf].to_bits(),
                        coarse[x + y * nc].to_bits(),
                        "level {l} at ({x}, {y})"
                    );
                }
            }
            let b = t.height_bound();
            assert!(fine.iter().all(|h| h.abs() <= b), "level {l}");
        }
        let other = FractalTerrain::new(6, 0.3, 0.7, 6, common()).unwrap();
        assert_eq!(t.heights(4), t.heights(4));
        assert_ne!(t.heights(4), other.heights(4));
        assert!(FractalTerrain::new(1, 0.3, -0.1, 6, common()).is_err());
        assert!(FractalTerrain::new(1, f32::NAN, 0.5, 6, common()).is_err());
        assert!(FractalTerrain::new(1, 0.3, 0.5, MAX_TERRAIN_LEVELS + 1, common()).is_err());
    }
}
