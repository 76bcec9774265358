//! What `ulpray report` writes: report.md and its plots, the generated docs
//! (docs/precision-pitfalls.md, its error images, refined.md and the
//! convergence plot), every case as scene and rays files, and the short
//! error-and-time table of a scene's shapes that `ulpray render` prints.
//! The command line parses and prints; the work is here.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use super::catalog::{Family, Kind};
use super::report::{Config, Report};
use crate::scene::{self, Scene};
use crate::shard::Shard;
use crate::{render, trace, Method};

/// The default of report's `--max-rays`.
pub const DEFAULT_MAX_REPORT_RAYS: u64 = 20_000;

/// Where `report --docs` writes docs/precision-pitfalls.md and docs/images:
/// the parent of the report folder.
#[must_use]
pub fn docs_dir(out: &Path) -> PathBuf {
    out.parent().unwrap_or(Path::new(".")).to_path_buf()
}

/// A folder that exists (made if need be) and takes a new file: checked
/// before a long run that writes into it at its end.
///
/// # Errors
/// A path that is not a folder, or a folder that cannot be made or written.
pub fn writable_dir(dir: &Path) -> Result<(), String> {
    if dir.exists() && !dir.is_dir() {
        return Err(format!("'{}' exists and is not a folder", dir.display()));
    }
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create '{}': {e}", dir.display()))?;
    let probe = dir.join(format!(".ulpray-write-test-{}", std::process::id()));
    std::fs::write(&probe, b"")
        .and_then(|()| std::fs::remove_file(&probe))
        .map_err(|e| format!("cannot write into '{}': {e}", dir.display()))
}

/// A report of `rays` rays per shape and family within `max`, checked
/// before any work.
///
/// # Errors
/// `rays` past `max`, with the time it would take.
pub fn check_report_rays(rays: u64, max: u64) -> Result<(), String> {
    // past what memory could hold whatever the limit: the cases of one
    // family and shape are held at once, a few hundred bytes each
    let most = (isize::MAX as u64) / 1024;
    if rays > most {
        return Err(format!(
            "--rays {rays} is past the {most} rays per shape and family that could be held in memory"
        ));
    }
    if rays > max {
        return Err(format!(
            "--rays {rays} is past the limit of {max} rays per shape and family (each ray is answered exactly, at about a thousand times an f32 answer's cost: {rays} rays is about {:.0} minutes per family here); pass --max-rays {rays} to run it anyway",
            rays as f64 / 400.0 * 0.3 / 60.0
        ));
    }
    Ok(())
}

/// What a report run will write, checked before the run (what can fail at
/// its end fails first): a shard writes only its samples (`samples`), so
/// `docs` and `export` are for the whole run; the folders written into
/// (`out`, its parent for `docs`, `export`, the samples' folder) must be
/// folders that can be written.
///
/// # Errors
/// The first of those that does not hold, in the user's terms.
pub fn check_report_outputs(
    out: &Path,
    docs: bool,
    export: Option<&Path>,
    samples: Option<&Path>,
    whole: bool,
) -> Result<(), String> {
    if !whole && (docs || export.is_some()) {
        return Err(
            "a shard writes only its samples: --docs and --export are for the whole run".into(),
        );
    }
    if whole {
        writable_dir(out)?;
    }
    if docs {
        writable_dir(&docs_dir(out))?;
    }
    if let Some(dir) = export {
        writable_dir(dir)?;
    }
    if let Some(p) = samples {
        writable_dir(
            p.parent()
                .filter(|d| !d.as_os_str().is_empty())
                .unwrap_or(Path::new(".")),
        )?;
    }
    Ok(())
}

/// The families named in `names` (all of the report's when empty).
///
/// # Errors
/// An unknown name, with the known ones.
pub fn families(names: &[String]) -> Result<Option<Vec<Family>>, String> {
    if names.is_empty() {
        return Ok(None);
    }
    names
        .iter()
        .map(|f| {
            Family::from_name(f).ok_or_else(|| {
                let known: Vec<_> = Family::ALL
                    .iter()
                    .chain(Family::TRIANGLE.iter())
                    .chain(Family::POINT.iter())
                    .chain(Family::CSG.iter())
                    .map(|f| f.name())
                    .collect();
                format!("unknown family '{f}' (known: {})", known.join(", "))
            })
        })
        .collect::<Result<_, _>>()
        .map(Some)
}

/// report.md and a plot per family into `out`; the markdown's path and the
/// number of plots.
///
/// # Errors
/// A file that cannot be written.
pub fn write_report(report: &Report, out: &Path) -> Result<(PathBuf, usize), String> {
    std::fs::create_dir_all(out).map_err(|e| format!("cannot create '{}': {e}", out.display()))?;
    let md = out.join("report.md");
    std::fs::write(&md, report.markdown())
        .map_err(|e| format!("cannot write '{}': {e}", md.display()))?;
    let mut families = Vec::new();
    for r in &report.rows {
        if !families.contains(&r.family) {
            families.push(r.family);
        }
    }
    for f in &families {
        let svg = out.join(format!("{}.svg", f.name()));
        std::fs::write(&svg, super::plot::family_svg(report, *f))
            .map_err(|e| format!("cannot write '{}': {e}", svg.display()))?;
    }
    Ok((md, families.len()))
}

/// The pitfalls' error images and docs/precision-pitfalls.md, beside the
/// report folder `out`, and refined.md with its convergence plot in it,
/// from `report` (made with `rays` rays and seed `seed`); `data` is the
/// folder of the test scenes (`tests/data`: the killeroo's boundary figures
/// come from `pbrt-v3/geometry/killeroo.pbrt` in it). What was written, as
/// a line to print.
///
/// # Errors
/// The killeroo not found in `data`, a pitfall scene that does not parse,
/// a file that cannot be written.
pub fn write_docs(
    report: &Report,
    out: &Path,
    data: &Path,
    rays: usize,
    seed: u64,
) -> Result<String, String> {
    use super::docs::{pitfalls_markdown, Figure, Spawned, Watertight, PITFALL_SCENES};
    use super::error_image::error_image;
    use super::meshes::{misses, watertight_cases};
    let killeroo_dir = data.join("pbrt-v3");
    let killeroo = scene::parse_source(
        "WorldBegin Include \"geometry/killeroo.pbrt\"",
        "killeroo",
        &killeroo_dir,
    )
    .map_err(|e| {
        format!(
            "report --docs takes the killeroo from {}/geometry/killeroo.pbrt (--data DIR): {e}",
            killeroo_dir.display()
        )
    })?;
    let docs = docs_dir(out);
    let images = docs.join("images");
    std::fs::create_dir_all(&images)
        .map_err(|e| format!("cannot create '{}': {e}", images.display()))?;
    let mut figs = Vec::new();
    for (key, text, methods, what) in PITFALL_SCENES {
        let scene = scene::parse_source(text, key, Path::new(".")).map_err(|e| e.to_string())?;
        for m in methods {
            let (img, st) = error_image(&scene, m, 160, 120);
            let file = format!("{key}-{m}.png");
            render::write_png(&img, false, &images.join(&file))
                .map_err(|e| format!("cannot write '{file}': {e}"))?;
            figs.push(Figure {
                caption: format!(
                    "{what}, method {m}: t error max {:.2e} ulps, mean log10(1 + ulps) {:.2}, {} pixels classified unlike the exact answer",
                    st.max_ulps, st.mean_log_ulps, st.differ
                ),
                file,
            });
        }
    }
    let command = format!(
        "cargo run --release -- report --docs --rays {rays} --seed {seed} --out {}",
        out.display()
    );
    let watertight: Vec<Watertight> = watertight_cases(200_000)
        .into_iter()
        .map(|(mesh, scene, rays)| Watertight {
            mesh: mesh.to_string(),
            rays: rays.len(),
            misses: misses(&scene, &rays),
        })
        .collect();
    let kl = killeroo
        .primitives
        .first()
        .and_then(|p| match p.shape.kind() {
            crate::ShapeKind::Refined(crate::shapes::RefinedRef::LoopSubdiv(l)) => Some(l),
            crate::ShapeKind::Refined(_)
            | crate::ShapeKind::Quadric(_)
            | crate::ShapeKind::Surfels(_)
            | crate::ShapeKind::Csg(_)
            | crate::ShapeKind::Instance(_) => None,
        });
    let boundary = kl.and_then(super::refined::boundary_limit_difference);
    let far_rays = rays.min(400);
    let spawned = Spawned {
        figures: super::spawn::doc_figures(10, 10_000)?,
        far: super::spawn::far_point_figures(far_rays, seed)?,
        far_rays,
    };
    let md = docs.join("precision-pitfalls.md");
    std::fs::write(
        &md,
        pitfalls_markdown(report, &figs, &watertight, boundary, &spawned, &command),
    )
    .map_err(|e| format!("cannot write '{}': {e}", md.display()))?;
    let refined = out.join("refined.md");
    let (cc, series) = super::refined::convergence_markdown(rays.min(400), seed);
    let svg = out.join("catmull-clark.svg");
    std::fs::write(&svg, super::plot::convergence_svg(&series))
        .map_err(|e| format!("cannot write '{}': {e}", svg.display()))?;
    std::fs::write(
        &refined,
        super::refined::markdown(rays, seed, &command, kl, &cc),
    )
    .map_err(|e| format!("cannot write '{}': {e}", refined.display()))?;
    Ok(format!(
        "wrote {} and {} error images in {}",
        md.display(),
        figs.len(),
        images.display()
    ))
}

/// Every case of the report `config` runs, as DIR/FAMILY/SHAPE-VARIANT.pbrt
/// and .csv (trace's RAYS.csv), to replay through `ulpray trace`; how many
/// files were written.
///
/// # Errors
/// A file or folder that cannot be written.
pub fn export_cases(config: &Config, dir: &Path) -> Result<usize, String> {
    use super::catalog::{generate, variants};
    let mut files = 0;
    for &f in &config.families {
        let fdir = dir.join(f.name());
        std::fs::create_dir_all(&fdir)
            .map_err(|e| format!("cannot create '{}': {e}", fdir.display()))?;
        for &k in &config.kinds {
            let vs = variants(f, k, config.seed);
            let cases = generate(f, k, config.rays, config.seed);
            for (vi, v) in vs.iter().enumerate() {
                let csv = trace::write_rays(
                    "ulpray report --export: the cases of this variant, in report order",
                    cases.iter().filter(|c| c.variant == vi).map(|c| &c.ray),
                );
                let stem = fdir.join(format!("{}-{vi}", k.name()));
                let write = |ext: &str, text: &str| {
                    let p = stem.with_extension(ext);
                    std::fs::write(&p, text)
                        .map_err(|e| format!("cannot write '{}': {e}", p.display()))
                };
                write("pbrt", &v.scene)?;
                write("csv", &csv)?;
                files += 2;
            }
        }
    }
    Ok(files)
}

/// The error-and-time table, in short, for the kinds of shape `scene` has
/// (100 rays per shape and five families); `None` for a scene with none.
#[must_use]
pub fn scene_table(scene: &Scene) -> Option<String> {
    let mut kinds: Vec<Kind> = scene
        .primitives
        .iter()
        .flat_map(|p| Kind::of(p.shape.as_ref()))
        .collect();
    kinds.sort();
    kinds.dedup();
    if kinds.is_empty() {
        return None;
    }
    let config = Config {
        rays: 100,
        seed: 1,
        families: vec![
            Family::Random,
            Family::NearSurface,
            Family::FarOrigin,
            Family::TriRandom,
            Family::EdgeVertex,
        ],
        kinds: kinds.clone(),
        methods: Method::ALL.to_vec(),
        reference_cost: false,
        shard: Shard::ALL,
    };
    let t = Instant::now();
    let report = super::report::run(&config, &|_, _| {});
    let names: Vec<_> = kinds.iter().map(|k| k.name()).collect();
    let mut s = String::new();
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "error against the reference and time, for this scene's shapes ({}), {} rays per shape and family:",
        names.join(", "),
        config.rays
    );
    s.push_str(&report.short_table());
    let _ = writeln!(
        s,
        "({:.1} s; t ulps: |t - t_exact| in f32 ulps at t_exact; p dist: distance from the exact surface \
         over the shape's size; p ulps: the hit point's largest coordinate error in f32 ulps; disagree: hit/miss, root or clip decisions unlike the exact answer; \
         every case family in full: ulpray report)",
        t.elapsed().as_secs_f64()
    );
    Some(s)
}
