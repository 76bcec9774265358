//! docs/precision-pitfalls.md, generated from a report's numbers (so it
//! cannot go stale): `ulpray report --docs` runs the report, renders the
//! error images and writes this text.

use std::fmt::Write;

use super::catalog::{Family, Kind};
use super::report::{Report, Stats};
use crate::method::Method;

/// An error image the text refers to.
#[derive(Clone, Debug)]
pub struct Figure {
    /// The file name in docs/images/.
    pub file: String,
    /// What it shows.
    pub caption: String,
}

fn stat(r: &Report, f: Family, k: Option<Kind>, m: Method) -> Option<&Stats> {
    r.rows
        .iter()
        .find(|row| row.family == f && row.kind == k && row.method == m)
        .map(|row| &row.stats)
}

fn num(x: f64) -> String {
    if x == 0.0 {
        "0".into()
    } else if (0.01..10_000.0).contains(&x.abs()) {
        format!("{x:.3}")
    } else {
        format!("{x:.2e}")
    }
}

/// "p99 X ulps (max Y), point within P ulps, D disagreements of N" for one
/// row.
fn line(r: &Report, f: Family, k: Option<Kind>, m: Method) -> String {
    match stat(r, f, k, m) {
        None => format!("`{m}`: not run"),
        Some(s) => format!(
            "`{m}`: t error p99 {} ulps (max {}), hit point within {} ulps (its largest coordinate error), {} disagreements of {}",
            num(s.t_ulps.p99),
            num(s.t_ulps.max),
            num(s.p_ulps.max),
            s.disagreements(),
            s.cases
        ),
    }
}

fn figures(out: &mut String, figs: &[Figure], key: &str) {
    for f in figs.iter().filter(|f| f.file.starts_with(key)) {
        let _ = writeln!(
            out,
            "\n![{}](images/{})\n\n*{}*",
            f.caption, f.file, f.caption
        );
    }
}

/// The watertightness experiment's results, for the text: the mesh, the
/// number of rays, and each method's misses.
#[derive(Clone, Debug)]
pub struct Watertight {
    /// What the mesh is.
    pub mesh: String,
    /// Rays shot.
    pub rays: usize,
    /// Misses per method.
    pub misses: Vec<(&'static str, usize)>,
}

/// The figures of the spawned-ray and far-point sections: the
/// reintersection table and `PartialSphere.Normal`
/// ([`doc_figures`](super::spawn::doc_figures)), and the hit point of the
/// `f64` method computed four ways
/// ([`far_point_figures`](super::spawn::far_point_figures)).
#[derive(Clone, Debug)]
pub struct Spawned {
    /// The reintersection table and the normal test.
    pub figures: super::spawn::SpawnFigures,
    /// Per quadric kind: cases, and (p99, max) in ulps of each way.
    pub far: Vec<super::spawn::FarPointRow>,
    /// Rays per kind of the far-point figures.
    pub far_rays: usize,
}

/// The whole of docs/precision-pitfalls.md.
#[must_use]
pub fn pitfalls_markdown(
    r: &Report,
    figs: &[Figure],
    watertight: &[Watertight],
    loop_boundary: Option<(usize, f64, f64)>,
    spawned: &Spawned,
    command: &str,
) -> String {
    let mut s = String::new();
    let sp = Some(Kind::Sphere);
    let cy = Some(Kind::Cylinder);
    let _ = writeln!(
        s,
        "# Precision pitfalls\n\n\
         Each pitfall the code avoids (or keeps on purpose, to be measured) has a name here, and the \
         code links to it. Every figure below comes from one run of the report ({} rays per shape and \
         case family, seed {}, every answer compared with the MPFR/rational reference), and this whole \
         file is written by that run: `{command}`. The full tables are in [report/report.md](report/report.md). \
         In the error images each pixel is one camera ray: black is exact, the heat scale runs from 1 ulp \
         (blue) to 10⁶ ulps (red) of `t`, magenta marks a classification unlike the exact one.\n",
        r.rays, r.seed
    );

    let _ = writeln!(s, "## Cancellation in the discriminant at far origins\n");
    let _ = writeln!(
        s,
        "`disc = b² − 4ac` is formed from two terms that grow with `|o|²` while their difference, \
         `4a(r² − |l|²)` (`l` the ray's perpendicular from the centre), does not: an origin 10ⁿ radii \
         away loses about 2n decimal digits of `disc` before any root is taken. The q-form does not help \
         (its trouble is elsewhere). The fix is to compute the discriminant in the rewritten form \
         (Hearn & Baker; Ray Tracing Gems ch. 7): `hearn-baker` and `hearn-baker-qform`.\n\n\
         Measured on the `far_origin` family (origins 10² to 10⁷ sizes away), sphere:\n"
    );
    for m in [
        Method::Textbook,
        Method::QForm,
        Method::HearnBakerQForm,
        Method::F64QForm,
    ] {
        let _ = writeln!(s, "- {}", line(r, Family::FarOrigin, sp, m));
    }
    let _ = writeln!(s, "\ncylinder (the same rewrite in the xy plane):\n");
    for m in [Method::QForm, Method::HearnBakerQForm] {
        let _ = writeln!(s, "- {}", line(r, Family::FarOrigin, cy, m));
    }
    figures(&mut s, figs, "far_origin");
    let _ = writeln!(
        s,
        "\nCode: `hb_discriminant` in src/shapes/quadrics/sphere.rs and cylinder.rs.\n"
    );

    let _ = writeln!(s, "## Cancellation in the root near the surface\n");
    let _ = writeln!(
        s,
        "A ray spawned on a surface has one root near 0. The textbook formula computes it as \
         `(−b + √disc)/2a`, two nearly equal numbers subtracted; the q-form computes it as `c/q`, \
         without that subtraction (for `t² − 10⁴t + 1 = 0` the textbook root in `f32` is 0, the \
         q-form's is correct to 10⁻⁷: `cargo test --release --lib qform_keeps_the_small_root_that_textbook_loses`). \
         But on a real spawned ray the q-form is not enough: `c = |o|² − r²` itself cancels when `o` \
         lies on the surface, and its `f32` rounding decides even the sign of the tiny root — the \
         self-intersection that renderers hide with offsets. Computing `c` in `f64` from the same `f32` \
         origin (`f64-qform`) keeps it.\n\n\
         Measured on the `near_surface` family (origins on the surface, rounded to `f32`), sphere:\n"
    );
    for m in [
        Method::Textbook,
        Method::QForm,
        Method::Interval,
        Method::F64QForm,
    ] {
        let _ = writeln!(s, "- {}", line(r, Family::NearSurface, sp, m));
    }
    let _ = writeln!(
        s,
        "\n(Here the ulps are ulps of the tiny exact `t`, which is why the figures are huge: what \
         matters is the disagreement count, each one a ray that hits its own surface or misses the \
         far side.)\n"
    );

    let _ = writeln!(s, "## The f32 inverse transform\n");
    let _ = writeln!(
        s,
        "A shape is intersected in object space after the ray goes through the `f32` inverse of its \
         object-to-world matrix (computed in `f64` from the `f32` matrix and rounded once, \
         src/geometry/transform.rs). Under a near-singular scale and a large translation the ray's \
         object-space origin carries the translation's rounding magnified by the inverse scale. The \
         reference inverts the `f32` matrix exactly; `f64-qform` applies the `f64` inverse.\n\n\
         Measured on the `transforms` family (one axis scaled by 10⁻⁴ to 1, rotations, translations up \
         to 10⁶), all shapes:\n"
    );
    for m in [Method::QForm, Method::HearnBakerQForm, Method::F64QForm] {
        let _ = writeln!(s, "- {}", line(r, Family::Transforms, None, m));
    }
    let _ = writeln!(
        s,
        "\nThe hit point's distance stays large even for `f64-qform`: the answer is an `f32` world \
         point, and a world `f32` point 10⁶ from the origin is 0.06 from its true place, which the \
         10⁴ inverse scale turns into a large object-space distance. That error is the output format's.\n"
    );
    figures(&mut s, figs, "transforms");

    let _ = writeln!(s, "## The ray parallel to the axis (a = 0)\n");
    let _ = writeln!(
        s,
        "For a ray parallel to a cylinder's or paraboloid's axis, or to a cone's surface line or a \
         hyperboloid's asymptote, `a = 0` or nearly. `(−b ± √disc)/2a` then divides a cancelled \
         difference by almost nothing; the q-form's `c/q` does not. Every solver treats `a = 0` exactly \
         as the linear equation `bt + c = 0` (no root when `b = 0`, the cylinder's case).\n\n\
         Measured on the `axis_parallel` family, paraboloid:\n"
    );
    for m in [Method::Textbook, Method::QForm] {
        let _ = writeln!(
            s,
            "- {}",
            line(r, Family::AxisParallel, Some(Kind::Paraboloid), m)
        );
    }
    let _ = writeln!(s, "\ncone:\n");
    for m in [Method::Textbook, Method::QForm] {
        let _ = writeln!(
            s,
            "- {}",
            line(r, Family::AxisParallel, Some(Kind::Cone), m)
        );
    }
    figures(&mut s, figs, "axis_parallel");

    if !watertight.is_empty() {
        let _ = writeln!(s, "\n## Cracks between triangles\n");
        let _ = writeln!(
            s,
            "A ray through the edge two triangles share must hit one of them. A test that decides the \
             edge by computed barycentrics or cross products, each rounded on its own, can let it \
             through both (a crack) or count it twice. The watertight test (Woop, Benthin and Wald 2013) \
             decides every edge by the same 2D edge function for both triangles, with a bound on its \
             error: a sign within its bound of 0 sends the triangle to the exact test, so every sign \
             is the exact one and no ray passes; the certified test decides each edge exactly too (an \
             edge function its `f64` bound cannot sign goes to exact rationals), so none passes \
             either. Measured with rays from inside closed \
             meshes, aimed at points on their edges and at their vertices (the test \
             `cargo test --release --test meshes`, the same cases):\n"
        );
        let _ = writeln!(
            s,
            "| mesh | rays | {} |",
            watertight[0]
                .misses
                .iter()
                .map(|(n, _)| format!("`{n}` misses"))
                .collect::<Vec<_>>()
                .join(" | ")
        );
        let _ = writeln!(
            s,
            "| --- | ---: |{}",
            " ---: |".repeat(watertight[0].misses.len())
        );
        for w in watertight {
            let _ = writeln!(
                s,
                "| {} | {} | {} |",
                w.mesh,
                w.rays,
                w.misses
                    .iter()
                    .map(|(_, c)| c.to_string())
                    .collect::<Vec<_>>()
                    .join(" | ")
            );
        }
        let _ = writeln!(s);
    }

    if r.rows.iter().any(|row| row.family.is_triangle()) {
        let _ = writeln!(
            s,
            "## Triangles: slivers, edges, far meshes, mixed magnitudes\n"
        );
        let _ = writeln!(
            s,
            "The triangle families of the catalog, against the exact rational answer (a different \
             triangle counts as a disagreement: near an edge it is the wrong side of it). On slivers \
             and on triangles whose coordinates mix magnitudes, pbrt-v3's watertight test rejects \
             real hits: its check that `t` exceeds its own error bound (3.9.6) grows like `1/det`, \
             and the determinant of a thin triangle is tiny. This project's watertight test needs \
             that bound only when a vertex is behind the ray's origin or near it (see the scale \
             section below), and decides exactly what its `f32` frame cannot (docs/reliability.md, \
             \"No false miss from the default triangle method\"), so the misses are gone; what \
             disagreements are left are rays within rounding of an edge (a sliver is nearly all \
             edge) put on the wrong side of it by the other `f32` methods, hits and misses alike \
             (`watertight`: at most one a family, below).\n"
        );
        for f in Family::TRIANGLE.into_iter().filter(|f| {
            ![
                Family::Terrain,
                Family::Patch,
                Family::Subdiv,
                Family::FractalSeams,
            ]
            .contains(f)
        }) {
            let _ = writeln!(s, "`{}`:\n", f.name());
            for m in Method::TRIANGLE {
                let _ = writeln!(s, "- {}", line(r, f, None, m));
            }
            let _ = writeln!(s);
        }
    }

    let _ = writeln!(
        s,
        "\n## Shapes that refine: cells seen edge-on, poles, knots of high multiplicity\n"
    );
    let _ = writeln!(
        s,
        "A height field or a NURBS surface is traced as the triangles it refines into, so its \
         answers carry the triangles' pitfalls and add their own; the vertices against the exact \
         evaluation and a NURBS tessellation against the true surface, as the dicing grows, are in \
         [report/refined.md](report/refined.md).\n\n\
         - Cells seen edge-on (`terrain`: rays 0.05° to 2° above the terrain at cell edges and \
         diagonals): a ray that skims a terrain crosses many cells at a shallow angle and meets their \
         shared edges; which of two triangles it hits there is decided by the last bits of the edge \
         functions, and a flat terrain 10⁴ from the origin adds the far-mesh loss. The walk over cells \
         (`\"string intersector\" \"cells\"`) tests the same triangles and gives the same answers \
         (tests/heightfield.rs); Embree's grid splits cells the other way unless mirrored \
         (src/embree/scene.rs).\n\
         - Poles: where a NURBS surface's edge collapses to a point, `∂p/∂u × ∂p/∂v` is 0 and \
         pbrt-v3's normal `Normalize(Cross(dpdu, dpdv))` is NaN; here the normal is taken a little \
         way into the patch (the limit normal, up to that step), never NaN (`patch` family: the \
         biquadratic patch with a pole).\n\
         - Knots of high multiplicity: a knot repeated `order − 1` times leaves a kink, which an even \
         dicing across it smooths over (the chord tolerance puts a vertex on every knot); repeated \
         `order` times or more inside the range it can make the surface jump, and no tessellation \
         bridges a jump within a tolerance: the chord dicing then fails with an error at the \
         shape's directive rather than dicing without end. A repeated knot that pbrt-v3's span \
         search lands on divides by a zero-length span; the span search here skips empty spans.\n"
    );
    for f in [Family::Terrain, Family::Patch] {
        let _ = writeln!(s, "`{}`:\n", f.name());
        for m in Method::TRIANGLE {
            let _ = writeln!(s, "- {}", line(r, f, None, m));
        }
        let _ = writeln!(s);
    }

    let _ = writeln!(
        s,
        "\n## Fractals: seams between instanced copies, detail under a pixel\n"
    );
    let _ = writeln!(
        s,
        "A Menger sponge of depth `d` is 20 copies of depth `d − 1`, and instancing is the natural \
         way to build it. Written with pbrt-v3's `ObjectInstance`, each copy is placed by its own \
         composed matrix, rounded to `f32`. Two copies that touch then round their shared corners \
         separately.\n\n\
         - Measured on a depth-2 sponge of side 2 made of 20 instanced depth-1 copies \
         (`Translate`, `Scale 1/3`; tests/meshes.rs, \
         `instanced_sponge_splits_its_seams_far_from_the_origin`): at the origin every corner \
         lands on one `f32` position; 10⁴ from the origin, 296 of the 896 lattice points are \
         at two or more.\n\
         - There the seams are no longer shared edges, so the watertight test's guarantee \
         does not cover them: the copies open gaps and overlaps an ulp of 10⁴ wide (about 0.4% \
         of a cell). Of the 300 `fractal_seams` rays aimed at that sponge's seams, none went into \
         a gap, which shows how narrow the gaps are, not that they are closed.\n\
         - `Shape \"menger\"` makes the copies the same way, by translations, but composes them \
         as integers on the lattice of `3^d` cells a side, exactly. It rounds each lattice point \
         once, to one vertex shared by every face that meets there. The same test finds no \
         lattice point at two positions and no exact hit inside the solid, at either placement.\n\
         - It keeps only the faces between a filled cell and an empty one: `2·20^d + 4·8^d` \
         faces, two triangles each (672,768 triangles at depth 4, 13.1 million at depth 5, the \
         most it allows).\n\
         - With `\"depth\" \"auto\"` it refines at the depth where a cell spans under a pixel. \
         The span is taken at the sponge's nearest point, and the depth is capped at \
         `\"maxdepth\"` (4). In tests/data/derived/fractals.pbrt at 100 × 75 (`ulpray render \
         tests/data/derived/fractals.pbrt --res 100x75`, which prints the depth) the sponge spans \
         47.6 pixels and gets depth 4, a cell 0.59 pixels. At 400 × 300 it spans 190.4 pixels; \
         that would need depth 5, and the cap keeps 4. tests/snapshots/main.rs \
         (`fractal_level_of_detail_follows_the_footprint`) checks the rule at 12 × 9, 48 × 36 and \
         400 × 300, where it chooses depths 2, 3 and 4.\n\
         - Fractal terrain (`Shape \"fractalterrain\"`: midpoint displacement, seeded) nests \
         exactly. The terrain at `L` levels has, at every other row and column, the heights of \
         the terrain at `L − 1`, bit for bit (each height depends only on coarser ones and on a \
         hash of its position on the finest grid). So changing the level of detail adds detail \
         and moves nothing that was already there. Its level is chosen by the same rule, from \
         its nearest point. A terrain seen at a grazing angle therefore gets the detail of its \
         nearest part everywhere: it pays for more than it shows, never the other way round.\n\n\
         The `fractal_seams` family aims rays from all around at the edges and corners where \
         the sponges' cubes meet. It uses depth-2 and depth-3 sponges, one rotated and one \
         10⁴ from the origin, and a terrain seen edge-on. Figures per method (report.md's \
         `fractal_seams` table splits the disagreements by kind: on these rays they are nearly \
         all which of the triangles meeting at a seam is hit, not whether):\n"
    );
    let _ = writeln!(s, "`{}`:\n", Family::FractalSeams.name());
    for m in Method::TRIANGLE {
        let _ = writeln!(s, "- {}", line(r, Family::FractalSeams, None, m));
    }
    let _ = writeln!(s);

    let _ = writeln!(s, "\n## Point clouds: holes, overlaps, rims\n");
    let _ = writeln!(
        s,
        "Surfels (`Shape \"surfels\"`, oriented discs) have three pitfalls. \
         [surfels.md](surfels.md) has every figure and the commands that measure them \
         (`cargo run --release --example surfels`; `cargo test --release --test meshes -- \
         surfels --nocapture`).\n\n\
         - **Holes.** On a Fibonacci sampling of the unit sphere, how many rays from the \
         centre escape depends on the radius relative to the points' spacing `√(4π/N)`, \
         whatever the density. At 0.5 spacings 22% escape, at 0.6 3 to 4%, and from 0.7 on \
         none of 100,000 do (except 10 at 1,000 points). The exact sphere lets none escape.\n\
         - **Overlaps.** The radius that closes the holes makes neighbours overlap (1.5 discs \
         crossed on average). Each disc is tangent at its own centre, so a neighbour stands \
         above it toward a light. At 0.7 spacings, 1% (100,000 points) to 8% (1,000 points) \
         of the lit hits are shadowed by the cloud itself, with the certified spawn offset. \
         That is geometry, not rounding. The point-sampled surface lies `≈ θ²/2` outside the \
         sphere, falling tenfold per tenfold in points.\n\
         - **Rims.** The `f32` test compares `|x − c|²` with `r²`, so a ray within rounding of \
         a rim goes either way. On 1,000 rays aimed at rims, 185 find another answer than the \
         exact disc (5 hits or misses, 180 another disc); on rays from outside or from the \
         centre, none do. The certified method decides rims exactly and agrees on all 3,000 \
         rays. Embree's disc leaves its rim out: a ray exactly on it misses.\n\n\
         The report's `surfel_rims` family (500-point clouds at the origin, 10⁴ from it, and \
         scaled and rotated; rays from outside, from the centre and at rims). Every `f32` \
         method is the one disc test, so it has one row, `qform`; `certified` answers each \
         disc exactly, at over a hundred times its cost (report.md):\n"
    );
    let _ = writeln!(s, "`{}`:\n", Family::SurfelRims.name());
    for &m in Kind::Surfels.methods() {
        let _ = writeln!(s, "- {}", line(r, Family::SurfelRims, None, m));
    }
    let _ = writeln!(s);

    let _ = writeln!(
        s,
        "\n## Constructive solid geometry: the seams, and the far root\n"
    );
    let _ = writeln!(
        s,
        "A `csg` shape answers a ray from every crossing of its operands' surfaces, not only \
         the nearest. That brings out two pitfalls a nearest-hit tracer hides.\n\n\
         - **The far root.** A ball subtracted from a cube is seen where the ray leaves the \
         ball: at the quadratic's far root. For a ray from 4 to 5 radii away, the q-form's \
         far root is off by up to tens of ulps. It comes from the same discriminant \
         cancellation as the near root at far origins. Hearn and Baker's discriminant takes \
         most of it away.\n\
         - **The seams.** Where the ball meets a face of the cube, which surface the ray \
         crosses first is decided by the last bits of two different computations, a root and \
         a triangle's `t`. The `f32` answer then takes the wrong surface, or misses, or hits \
         where the exact answer passes.\n\n\
         Measured on tests/data/derived/csg.pbrt (the ball intersected with the cube, and \
         the cube minus the ball; `cargo test --release --test meshes -- csg_seams \
         --nocapture`, 1,000 rays aimed at seam points and 1,000 into the shapes' boxes):\n\
         - At the seams, `qform` and `watertight` give 22 wrong hits or misses and 151 wrong \
         surfaces, and 50 `t` beyond 4 ulps. `hearn-baker-qform` gives 15, 136 and 14.\n\
         - Into the boxes, no wrong hit, miss or surface; 22 `t` beyond 4 ulps (1 with \
         `hearn-baker-qform`).\n\
         - `certified` agrees with the exact answer on all 2,000 rays.\n\n\
         **The exact answer and `certified`.** The reference gives every crossing exactly: \
         a quadric's roots that survive its clipping (`ulpray_reference::crossings`, with \
         the direction its implicit function changes in), each triangle's `t` and side (the \
         sign of `d·n`). Those crossings go through the same interval logic as the `f32` \
         path, `shapes::compound::csg::combine`. That logic is shared code, so the tests of \
         hand-derived answers (tests/cli.rs, `csg_traces_by_every_method_and_the_reference`, \
         `csg_takes_capped_cylinders_and_cones`, `csg_nests`) are what check it. Crossings of \
         two operands that round to the same `f64` are ordered exactly (roots as `a + b√d`, \
         triangles as rationals). Where that cannot be told (two roots under different \
         radicands), the ray is left undecided. None was in these runs.\n\n\
         The report's `csg_seams` family covers three shapes: the intersection, the \
         difference, and the union 10³ from the origin, rotated. Half its rays are aimed at \
         seams, half into the box:\n"
    );
    let _ = writeln!(s, "`{}`:\n", Family::CsgSeams.name());
    for &m in Kind::Csg.methods() {
        let _ = writeln!(s, "- {}", line(r, Family::CsgSeams, None, m));
    }
    let _ = writeln!(s);

    let _ = writeln!(
        s,
        "\n## Loop subdivision: which boundary limit, extraordinary vertices, error growth\n"
    );
    let _ = writeln!(
        s,
        "Loop's boundary rules are the cubic B-spline curve's: an even boundary vertex `v` with \
         boundary neighbours `a`, `b` becomes `⅛ a + ¾ v + ⅛ b`, the new vertex on the edge `(a, v)` \
         `½ a + ½ v`. On the local control points `(a, v, b)` one step is the matrix with rows \
         `(½, ½, 0)`, `(⅛, ¾, ⅛)`, `(0, ½, ½)`, and the limit of `v` is `l·(a, v, b)` for the left \
         eigenvector `l` of eigenvalue 1 with weights summing to 1: by symmetry `l = (x, y, x)`, the \
         first column gives `x/2 + y/8 = x`, so `y = 4x`, and `6x = 1`: `l = (⅙, ⅔, ⅙)`. pbrt-v3's \
         `(⅕, ⅗, ⅕)` is not a fixed point (its first column gives `1/10 + 3/40 = 7/40 ≠ ⅕`), so it \
         puts boundary vertices off the limit curve; the B-spline weights are the default here, \
         pbrt-v3's behind `\"string boundarylimit\" \"pbrt\"` (after 7 steps a boundary vertex is \
         10⁻⁵ from the B-spline limit and 3·10⁻² from pbrt-v3's: `cargo test --release --test subdiv \
         -- --nocapture boundary_converges`)."
    );
    if let Some((n, max, mean)) = loop_boundary {
        let _ = writeln!(
            s,
            "On pbrt-v3's killeroo at its level 1 ({n} boundary vertices), the two limits are \
             {} of the killeroo's size apart at most and {} on average (this run).",
            num(max),
            num(mean)
        );
    }
    let _ = writeln!(
        s,
        "\nExtraordinary vertices (interior valence other than 6, boundary valence other than 4) \
         keep their valence through the levels and get β = 3/16 (valence 3) or 3/(8n) (Warren), \
         whose limit weight `γ = 1/(n + 3/(8β))` is 1/5 at valence 3 and 1/(2n) elsewhere; Loop's \
         original β equals Warren's at valences 3 and 6 only. Every mask is a convex combination, \
         so the `f32` error of a vertex stays at a few ulps and grows slowly with the level: \
         [report/refined.md](report/refined.md) has it, level by level on the killeroo, against the \
         exact rational subdivision, from this run (tests/subdiv.rs asserts the bound). With Loop's \
         original β the masks have a cosine in them, and the reference subdivides in MPFR \
         intervals (256 bits, each interval containing the exact point): every `f32` control point \
         of levels 1–3 of fans and bipyramids of every valence 3..10 and of the killeroo is within \
         3.18 ulps of the far end of its interval (the killeroo at level 3; `cargo test --release \
         --test subdiv loops_original -- --nocapture`).\n\n\
         The modified butterfly interpolates (old vertices keep their bits) but its stencils have \
         negative weights, so its surface leaves the control points' convex hull: the box a BVH \
         gives it must grow (by twice the weights' negative sum per unit of edge, summed over the \
         halving levels), and the refinement checks every vertex against that box rather than \
         lose hits outside it. Its weights are rational at valences 3, 4 and 6 and on boundaries \
         (the reference checks those exactly, in rationals), and involve cosines elsewhere (there \
         in MPFR intervals): over the tetrahedron, the octahedron and fans and bipyramids of every \
         valence 3..10, levels 1–3, every `f32` vertex is within 4.05 ulps of the exact one \
         (`cargo test --release --test subdiv every_butterfly -- --nocapture`).\n\n\
         Catmull–Clark's masks are all rational (creases too, for `f32` sharpness): the reference \
         runs it exactly. Against Embree's own subdivision surface (Gregory patches around \
         extraordinary vertices, a tessellation of its patches at the rate it is given) level k \
         approaches at about 4⁻ᵏ: [report/refined.md](report/refined.md).\n"
    );
    let _ = writeln!(
        s,
        "The `subdiv` family (Loop around valence 5 and 9 with a boundary, the butterfly at valence \
         4, Catmull–Clark at valence 3; three levels), every triangle method against the exact \
         answer on the refined mesh:\n"
    );
    for m in Method::TRIANGLE {
        let _ = writeln!(s, "- {}", line(r, Family::Subdiv, None, m));
    }

    let _ = writeln!(s, "\n## Grazing rays\n");
    let _ = writeln!(
        s,
        "A ray within `r·10⁻⁷` to `r·10⁻²` of the silhouette has a discriminant near 0 whose sign \
         decides hit or miss. All shapes pooled, `grazing` family:\n"
    );
    for m in [
        Method::Textbook,
        Method::QForm,
        Method::HearnBakerQForm,
        Method::Interval,
        Method::F64QForm,
    ] {
        let _ = writeln!(s, "- {}", line(r, Family::Grazing, None, m));
    }
    let _ = writeln!(
        s,
        "\nThe interval method's disagreements are of one kind by design: it counts a root only when its \
         whole interval is in range, and rejects a discriminant whose interval is not certainly \
         non-negative, so near-tangent rays are reported as misses rather than guessed.\n"
    );

    let _ = writeln!(s, "## Clip boundaries\n");
    let _ = writeln!(
        s,
        "Hits within a relative 10⁻⁷ to 10⁻² of `zmin`, `zmax` or `phimax` on partial shapes: the \
         clip decision is made on the computed point, whose last bits decide it. All shapes pooled, \
         `clip_boundary` family:\n"
    );
    for m in [Method::QForm, Method::HearnBakerQForm, Method::F64QForm] {
        let _ = writeln!(s, "- {}", line(r, Family::ClipBoundary, None, m));
    }

    let _ = writeln!(s, "\n## Singular points, extreme values, scale\n");
    let _ = writeln!(
        s,
        "At a sphere's pole, a cone's apex and a paraboloid's apex `dpdu × dpdv` is zero or infinite; \
         there the normal is the limit normal (the implicit gradient, or the axis) and `dpdu`, `dpdv` a \
         frame about it, rather than NaN. `apex` family, all shapes:\n"
    );
    for m in [Method::QForm, Method::F64QForm] {
        let _ = writeln!(s, "- {}", line(r, Family::Apex, None, m));
    }
    let _ = writeln!(
        s,
        "\nTiny shapes (10⁻³⁸ to 10⁻³⁰: squares in the subnormals or zero) and origins 10¹⁷ to 10²⁰ away \
         (squares past `f32::MAX`, where a coefficient overflows and the solvers report no root rather \
         than NaN). `extreme_values` family, all shapes:\n"
    );
    for m in [Method::QForm, Method::F64QForm, Method::Interval] {
        let _ = writeln!(s, "- {}", line(r, Family::ExtremeValues, None, m));
    }
    let _ = writeln!(
        s,
        "\nThe same random geometry scaled by 10⁻⁶ to 10⁶ (`scale`), all shapes:\n"
    );
    for m in [Method::QForm, Method::F64QForm] {
        let _ = writeln!(s, "- {}", line(r, Family::Scale, None, m));
    }
    let _ = writeln!(
        s,
        "\nThe length of the direction is a scale too. `t` is measured in units of `|d|`, so a direction \
         of 10⁻²³ makes `a = d·d` 10⁻⁴⁶, which is 0 in `f32`: q-form then solved a linear equation \
         and put the hit at t = 2.4·10²³, p = (0, 0, −2.6) for a unit sphere the reference hits at \
         4·10²³, (0, 0, −1); a unit sphere under `Scale 1e23` was missed outright (its object-space \
         direction is 10⁻²³). Every method now scales the direction by a power of two to a largest \
         component in [1, 2) before it starts (in world space, and for the `f32` quadric methods again \
         in object space) and scales `t` back. A power of two changes no rounding, so the answer for \
         `2^k·d` is the answer for `d` with `t` times `2^−k`, bit for bit: \
         `tests/property/scale.rs` checks this for every method on all six quadrics and a mesh under \
         scales of 10⁻²⁰ to 10²⁰ and `k` from −60 to 60 (`cargo test --release --test property \
         every_method_is_invariant`).\n"
    );
    let _ = writeln!(
        s,
        "The watertight triangle test had two scale failures of its own. Its bound on `t` (pbrt-v3's \
         3.9.6) charges the shear with `max |z|` whatever the ray's slope, which on a triangle 10⁻⁵ \
         across seen from 5 away exceeds `t` itself: it missed every one of 1,000 rays that \
         Möller–Trumbore, Embree and the reference hit. And its edge functions overflowed `f32` for \
         coordinates near 10²⁰. The edge functions are now computed in `f64` from the sheared `f32` \
         coordinates, where each product is exact, each with a bound on its error against the exact \
         one (a sign within it goes to the exact test, so an edge is still decided alike in both its \
         triangles); `t` is certainly positive without a bound \
         when every vertex is ahead of the origin by more than its depth's rounding (`t` is then a \
         convex combination of the depths), and otherwise the bound charges the shear `|sx|·max |z|`. \
         Judged by the exact rational answer on triangles 10⁻¹⁵ to 10¹⁵ across, up to 10⁷ of their \
         sizes from the origin, seen from 0.5 to 10⁶ sizes away (`cargo test --release --test \
         property the_watertight_scale_constants_hold_on_a_fixed_sample -- --nocapture`, seed 7): 16,543 cases judged, \
         0 disagreements, `t` within 2.56 ulps over the cosine of the angle of incidence (a grazing \
         ray's `t` is that much worse conditioned); of the 3,454 rays closer to an edge than 10⁻⁶ \
         (in barycentric units) times the distance in sizes over that cosine, which the rounding of \
         the frame could decide, none disagrees either.\n"
    );

    let _ = writeln!(s, "\n## Every method on ordinary rays\n");
    let _ = writeln!(s, "The `random` family, all shapes pooled, with the time per `intersect` call in the same run:\n");
    let _ = writeln!(
        s,
        "| method | t ulps median | p99 | max | ns per ray |\n| --- | ---: | ---: | ---: | ---: |"
    );
    for m in Method::QUADRIC {
        if let Some(st) = stat(r, Family::Random, None, m) {
            let _ = writeln!(
                s,
                "| {m} | {} | {} | {} | {:.0} |",
                num(st.t_ulps.median),
                num(st.t_ulps.p99),
                num(st.t_ulps.max),
                st.ns_per_ray
            );
        }
    }
    if !r.reference_cost.is_empty() {
        let _ = writeln!(
            s,
            "\nThe reference itself, one attempt at a fixed precision on the same family:\n"
        );
        s.push_str(&r.reference_cost_markdown());
    }

    spawned_sections(&mut s, r, spawned);
    let _ = writeln!(s, "\n## Overflow of b²\n");
    let _ = writeln!(
        s,
        "`b²` overflows `f32` when `|b| > 1.8·10¹⁹` although the roots may be ordinary. The solvers \
         rescale `a, b, c` by a power of two (exact) and recompute the discriminant; a coefficient that \
         has itself overflowed gives no root rather than NaN \
         (`cargo test --release --lib overflowing_discriminant_is_rescaled`, and the property test \
         `roots_are_ordered_and_never_nan` over extreme coefficients).\n"
    );
    let _ = writeln!(s, "## The box test that loses hits\n");
    let _ = writeln!(
        s,
        "A slab test in `f32` rounds `(b − o)/d`; a tight box can then reject a ray that meets it \
         exactly. The far distance is widened by `1 + 2γ₃` (pbrt-v3, 3.9.2) and each box grown by its \
         share of the shape test's transform error (src/accel/mod.rs). The property tests check it: \
         the `f32` slab test accepts every box an exact rational slab test accepts on rays grazing faces, \
         edges and corners, and BVH traversal returns what testing every primitive returns, for every \
         method (`cargo test --release --test property bvh`).\n"
    );
    s
}

/// The sections on self-intersection and on hit points far from the
/// origin.
fn spawned_sections(s: &mut String, r: &Report, sp: &Spawned) {
    use super::spawn::DOC_COLUMNS;
    let f = &sp.figures;
    let _ = writeln!(s, "\n## Self-intersection on every quadric\n");
    let _ = writeln!(
        s,
        "A ray that leaves a hit point must start on the right side of the true surface, and the \
         method that intersects it must not find its own surface at `t ≈ 0`. pbrt-v3 moves the origin \
         along the normal by `|n|·e` for a per-axis bound `e` on the point's error, then one ulp more \
         (`spawn_ray`, src/geometry/spawn.rs), and derives `e` for the sphere, the cylinder and the \
         disk; its cone and paraboloid reintersection tests are disabled because they fail. Here every \
         quadric, under every method, gets `e` from `Quadric::object_spawn_error` (src/shapes/quadrics/spawn.rs, where \
         the derivation is written out; computed only when a ray is spawned, so a camera ray pays nothing \
         for it): (1) the distance from the point to a nearby point of the exact \
         surface, onto which every method's hit point is moved (`Surface::surface_point`, per shape), \
         (2) the resolution of the `f32` ray equation at the point (the width of its constant term in \
         interval arithmetic over the gradient: how far the zero set a method sees can lie from the true \
         one), and (3) the rounding of the `f32` world-to-object transform of the new origin. The \
         interval method carries its own certified box.\n\n\
         pbrt-v3's test, ported to every quadric (`verify::spawn`): shapes of size `10^±4`, rays from \
         up to `10⁸` away at the shape's box, and from each hit {} rays into the normal's hemisphere; \
         {} hits per cell, so {} spawned rays a cell, in object space as pbrt runs it and under a random \
         placement (translation up to `10⁴`, rotation, scale ½ to 2 per axis). Every quadric but the \
         hyperboloid bounds a convex solid, so any hit is a self-hit; on the hyperboloid (a saddle) a hit \
         is a self-hit when the reference finds none or one more than twice as far, and the hits it \
         confirms are given in parentheses. Self-hits:\n",
        f.per_hit,
        f.hits,
        f.hits * f.per_hit
    );
    let mut head = String::from("| shape |");
    let mut rule = String::from("| --- |");
    for (m, offset) in DOC_COLUMNS {
        let _ = write!(
            head,
            " {m}{} |",
            if offset { "" } else { ", from the hit point" }
        );
        rule.push_str(" ---: |");
    }
    let _ = writeln!(s, "{head}\n{rule}");
    for (kind, placed, counts) in &f.rows {
        let mut line = format!(
            "| {}{} |",
            kind.name(),
            if *placed { ", placed" } else { "" }
        );
        for c in counts {
            if c.elsewhere > 0 {
                let _ = write!(line, " {} ({}) |", c.self_hits, c.elsewhere);
            } else {
                let _ = write!(line, " {} |", c.self_hits);
            }
        }
        let _ = writeln!(s, "{line}");
    }
    let _ = writeln!(
        s,
        "\nThe ordinary suite asserts 0 for the default method, `f64-qform`, `interval` and `certified` at these \
         sizes (`cargo test --release --test reintersect`), and the same at 10⁶ spawned rays a cell \
         (`cargo test --release --test reintersect -- --ignored`). The first column is why the offset \
         exists: from the hit point itself, a spawned ray finds its own surface again on every kind but \
         the cylinder and the disk in object space, and on all of them once the shape is placed.\n"
    );

    let _ = writeln!(s, "## Hit points far from the origin\n");
    let _ = writeln!(
        s,
        "`o + t·d` in `f32` keeps nothing of a point that is small beside `o`: at pbrt's ranges (a \
         sphere of radius `10⁻⁴`, an origin `10⁸` away) an error of one ulp in `t` (8, at `10⁸`) is `10⁵` radii. Every \
         method forms `o + t·d` in `f64` from the object-space ray (each product of two `f32` is \
         exact there), moves it onto the surface, and rounds once; `f64-qform` also refines: it moves \
         the origin to `o + t·d` by fused multiply-adds (so the new origin lies on the ray to half an \
         `f64` ulp of its own size), solves again there for the small correction (Ray Tracing Gems, \
         ch. 7), and takes the world point from the `f64` object point (src/shapes/quadrics/mod.rs, \
         `refine_f64`). The four ways, for `f64-qform`'s root on the `far_origin` family ({} rays a \
         shape, where the method and the reference hit the same root), each point's largest \
         coordinate error in `f32` ulps of the reference's correctly rounded point, p99 / max:\n",
        sp.far_rays
    );
    let _ = writeln!(
        s,
        "| shape | cases | `f32` `o + t·d`, `t` rounded | `f64` `o + t·d` | `f64` by FMA | refined (the method) |\n| --- | ---: | ---: | ---: | ---: | ---: |"
    );
    for (kind, n, w) in &sp.far {
        let _ = writeln!(
            s,
            "| {} | {n} | {} / {} | {} / {} | {} / {} | {} / {} |",
            kind.name(),
            num(w[0].0),
            num(w[0].1),
            num(w[1].0),
            num(w[1].1),
            num(w[2].0),
            num(w[2].1),
            num(w[3].0),
            num(w[3].1)
        );
    }
    let _ = writeln!(
        s,
        "\nThe fused multiply-add alone does not help: what is lost is `t`'s own rounding, `10⁻¹⁶` of a \
         `t` of `10⁸`, which only the second solve, from an origin next to the surface, recovers. (The \
         disk's exact `z` is 0: any other value is an astronomical number of ulps of 0.) Over every \
         quadric family of the report, pooled, the largest coordinate error of each method's hit point \
         in ulps (`p ulps` in [report/report.md](report/report.md)):\n"
    );
    let methods = [
        Method::QForm,
        Method::HearnBakerQForm,
        Method::F64QForm,
        Method::Interval,
    ];
    let mut head = String::from("| family |");
    let mut rule = String::from("| --- |");
    for m in methods {
        let _ = write!(head, " {m} |");
        rule.push_str(" ---: |");
    }
    let _ = writeln!(s, "{head}\n{rule}");
    for fam in Family::ALL {
        let mut line = format!("| {} |", fam.name());
        for m in methods {
            let v = stat(r, fam, None, m).map_or("–".into(), |st| num(st.p_ulps.max));
            let _ = write!(line, " {v} |");
        }
        let _ = writeln!(s, "{line}");
    }
    let _ = writeln!(
        s,
        "\npbrt-v3's `PartialSphere.Normal` at its ranges (100 partial spheres of radius `10^±4` at \
         the origin, 10⁴ rays each from up to `10⁸` away; the normal must be parallel to the point, \
         `|n̂·p̂| = 1` within 4 ulps, `cargo test --release --test far_points`):\n"
    );
    for (m, hits, worst) in &f.normal {
        let _ = writeln!(s, "- {m}: {hits} hits, `|n̂·p̂|` at most {worst} ulps from 1");
    }
}

/// The scenes of the error images: a file-name key, the scene, the naive
/// and the fixing method, and what it shows.
pub const PITFALL_SCENES: [(&str, &str, [Method; 2], &str); 3] = [
    (
        "far_origin",
        r#"LookAt 0 0 -3000  0 0 0  0 1 0
Camera "perspective" "float fov" [ 0.06 ]
WorldBegin
AttributeBegin
  Translate -0.75 0 0
  Shape "sphere" "float radius" [ 0.7 ]
AttributeEnd
AttributeBegin
  Translate 0.85 0 0
  Rotate 90 1 0 0
  Shape "cylinder" "float radius" [ 0.5 ] "float zmin" [ -0.8 ] "float zmax" [ 0.8 ]
AttributeEnd
WorldEnd
"#,
        [Method::Textbook, Method::HearnBakerQForm],
        "a sphere and a cylinder seen from 3000 radii away",
    ),
    (
        "transforms",
        r#"LookAt 100000 -7 3  100000 0 0  0 0 1
Camera "perspective" "float fov" [ 28 ]
WorldBegin
AttributeBegin
  Translate 100000 0 0
  Rotate 25 0 0 1
  Scale 2.5 2.5 0.0005
  Shape "sphere"
AttributeEnd
WorldEnd
"#,
        [Method::QForm, Method::F64QForm],
        "a sphere flattened 2000:1 and moved 10⁵ from the origin",
    ),
    (
        "axis_parallel",
        r#"LookAt 0 0 2000  0 0 0  0 1 0
Camera "perspective" "float fov" [ 0.06 ]
WorldBegin
Shape "paraboloid" "float radius" [ 1 ] "float zmax" [ 1.5 ]
WorldEnd
"#,
        [Method::Textbook, Method::QForm],
        "a paraboloid seen along its axis from 2000 away: every ray nearly parallel to the axis",
    ),
];
