//! The `ulpray` command line: render a scene, or trace rays from a CSV file.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};

use ulpray::backend::{Backend, EmbreeFlavor};
use ulpray::render::{self, Adaptive, EdgeKey, Mode, Options};
use ulpray::scene::{self, Scene};
use ulpray::shard::{DiffTally, Shard};
use ulpray::trace;
use ulpray::Method;

/// ulpray: ray–shape intersection where every answer can be checked.
#[derive(Parser)]
#[command(name = "ulpray", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render a pbrt-v3 scene (the built-in default scene without SCENE) to PNG.
    Render {
        /// The scene file; omitted: the built-in scene of the six quadrics.
        scene: Option<PathBuf>,
        /// Output PNG (default: the Film's filename with .png, else SCENE.png).
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// What pixels show: shaded, normal, depth, shape, uv, or error (the t
        /// error of --method against the reference, as a heat map).
        #[arg(long, default_value = "shaded")]
        mode: RenderMode,
        /// Samples per pixel (with --adaptive: the samples of a refined pixel).
        #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u32).range(1..=4096))]
        spp: u32,
        /// Adaptive sampling by shape id: --base-spp samples in every pixel,
        /// then --spp in the pixels whose samples, or whose neighbours'
        /// samples, saw another shape (a miss counts as one).
        #[arg(long)]
        adaptive: bool,
        /// The first pass of --adaptive: samples in every pixel.
        #[arg(long, default_value_t = 4, requires = "adaptive", value_parser = clap::value_parser!(u32).range(1..=4096))]
        base_spp: u32,
        /// What --adaptive compares: `shape` ids; `primitive` (the shape and
        /// the triangle of a mesh: every mesh edge refined too); or `shadow`
        /// (the shape and the lights its shadow rays reach: shadow edges too).
        #[arg(long, default_value = "shape", requires = "adaptive")]
        adaptive_by: EdgeKey,
        /// Also write the samples taken per pixel as a grey PNG (white: --spp).
        #[arg(long)]
        samples_map: Option<PathBuf>,
        /// Intersection method (`ulpray methods` lists them), or `reference`
        /// (every ray answered exactly: slow, for small renders).
        #[arg(long, default_value = "qform")]
        method: Backend,
        /// Resolution as WIDTHxHEIGHT, overriding the scene's Film.
        #[arg(long, value_parser = parse_resolution)]
        res: Option<(u32, u32)>,
        /// Skip the error-and-time table of the scene's shapes.
        #[arg(long)]
        no_table: bool,
        /// The most pixels an image may have (width × height), checked
        /// before anything is traced; raise it for a larger image.
        #[arg(long, default_value_t = DEFAULT_MAX_PIXELS)]
        max_pixels: u64,
    },
    /// Trace the rays of a CSV file against a scene and print one row per ray.
    Trace {
        /// The scene file (needs only WorldBegin and shapes).
        scene: PathBuf,
        /// The rays: header ox,oy,oz,dx,dy,dz[,tmax].
        #[arg(long)]
        rays: PathBuf,
        /// Intersection method (`ulpray methods` lists them), or `reference`
        /// for the exact answers (correctly rounded to f32).
        #[arg(long, default_value = "qform")]
        method: Backend,
        /// Output CSV (default: standard output).
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Trace only block K of N (0-based) of the rays, for a sweep split
        /// across machines; `ulpray merge trace` joins the shards' outputs.
        #[arg(long)]
        shard: Option<Shard>,
    },
    /// The same rays through every method, Embree and the reference: a table
    /// of disagreements by kind, the exact answer saying who was right.
    Diff {
        /// The scene.
        scene: PathBuf,
        /// Rays to use (default: the camera's, one per pixel centre at --res).
        #[arg(long)]
        rays: Option<PathBuf>,
        /// Camera-ray resolution as WIDTHxHEIGHT.
        #[arg(long, value_parser = parse_resolution, default_value = "64x64")]
        res: (u32, u32),
        /// A t further than this many f32 ulps from the exact t counts as a disagreement.
        #[arg(long, default_value_t = 4.0, value_parser = parse_ulps)]
        ulps: f64,
        /// Where to write the rays on which anything disagrees (a RAYS.csv).
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Judge only block K of N (0-based) of the rays, for a sweep split
        /// across machines.
        #[arg(long)]
        shard: Option<Shard>,
        /// Also write the counts as a tally file, which `ulpray merge diff`
        /// adds up over shards into the unsharded table.
        #[arg(long)]
        tally: Option<PathBuf>,
    },
    /// Join the outputs of a sharded sweep (`--shard K/N`, one shard a task
    /// of a batch engine's array job) into exactly the unsharded result.
    Merge {
        /// What the shards are: `trace` outputs or `diff` tallies.
        what: MergeWhat,
        /// The shards' files, in any order; every shard exactly once.
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// Where to write the result (default: standard output).
        #[arg(short, long)]
        output: Option<PathBuf>,
    },
    /// List the intersection methods.
    Methods,
    /// List the instruction sets Embree can be pinned to on this machine
    /// (for ULPRAY_EMBREE_ISA), one a line.
    EmbreeIsas,
    /// Measure every method against the reference on the catalog of stiff
    /// cases; write a markdown table and error-against-time plots.
    Report {
        /// Rays per shape and family.
        #[arg(long, default_value_t = 400, value_parser = clap::value_parser!(u64).range(1..))]
        rays: u64,
        /// The most rays per shape and family a run may take (each is
        /// answered exactly, at about a thousand times an f32 answer's
        /// cost); raise it for a longer run.
        #[arg(long, default_value_t = DEFAULT_MAX_REPORT_RAYS)]
        max_rays: u64,
        /// Seed of the case generators.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Output folder.
        #[arg(long, default_value = "docs/report")]
        out: PathBuf,
        /// Only these families (comma-separated names).
        #[arg(long, value_delimiter = ',')]
        families: Vec<String>,
        /// Also render the pitfalls' error images into docs/images/ and
        /// rewrite docs/precision-pitfalls.md from this run's numbers.
        #[arg(long)]
        docs: bool,
        /// Also write every case as DIR/FAMILY/SHAPE-VARIANT.pbrt and .csv, to
        /// replay through `ulpray trace`.
        #[arg(long)]
        export: Option<PathBuf>,
        /// Run only block K of N (0-based) of each shape and family's rays,
        /// for a sweep split across machines; needs --samples, and writes no
        /// report folder (`ulpray merge report` does, from every shard).
        #[arg(long, requires = "samples")]
        shard: Option<Shard>,
        /// Write every measure of the run to this file, which `ulpray merge
        /// report` joins over shards.
        #[arg(long)]
        samples: Option<PathBuf>,
    },
}

/// What `ulpray merge` joins.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
enum MergeWhat {
    /// `trace --shard` outputs.
    Trace,
    /// `diff --shard --tally` tallies.
    Diff,
    /// `report --shard --samples` samples: writes the report folder (-o,
    /// default docs/report).
    Report,
}

/// `--mode` of render: an output mode, or the error image.
#[derive(Clone, Copy, Debug, PartialEq)]
enum RenderMode {
    Aov(Mode),
    Error,
}

impl std::str::FromStr for RenderMode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        if s == "error" {
            return Ok(RenderMode::Error);
        }
        s.parse::<Mode>()
            .map(RenderMode::Aov)
            .map_err(|e| format!("{e}, or error"))
    }
}

fn parse_ulps(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(u) if u >= 0.0 && u.is_finite() => Ok(u),
        _ => Err(format!("'{s}' is not a finite number of ulps, 0 or more")),
    }
}

fn parse_resolution(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once('x')
        .ok_or_else(|| format!("'{s}' is not WIDTHxHEIGHT"))?;
    let w: u32 = w.parse().map_err(|_| format!("bad width in '{s}'"))?;
    let h: u32 = h.parse().map_err(|_| format!("bad height in '{s}'"))?;
    if w == 0 || h == 0 || w > 65536 || h > 65536 {
        return Err(format!("resolution '{s}' is out of range"));
    }
    Ok((w, h))
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    if let Err(e) = ulpray::accel::simd_setting() {
        eprintln!("error: {e}");
        return ExitCode::FAILURE;
    }
    if let Err(e) = ulpray::embree::isa_setting() {
        eprintln!("error: {e}");
        return ExitCode::FAILURE;
    }
    let result = match cli.command {
        Command::Render {
            scene,
            output,
            mode,
            spp,
            adaptive,
            base_spp,
            adaptive_by,
            samples_map,
            method,
            res,
            no_table,
            max_pixels,
        } => run_render(
            scene.as_deref(),
            (output, samples_map),
            mode,
            Sampling {
                spp,
                adaptive: adaptive.then_some(Adaptive {
                    base: base_spp,
                    by: adaptive_by,
                }),
            },
            method,
            (res, max_pixels),
            !no_table,
        ),
        Command::Trace {
            scene,
            rays,
            method,
            output,
            shard,
        } => run_trace(
            &scene,
            &rays,
            method,
            output.as_deref(),
            shard.unwrap_or(Shard::ALL),
        ),
        Command::Report {
            rays,
            max_rays,
            seed,
            out,
            families,
            docs,
            export,
            shard,
            samples,
        } => check_report_rays(rays, max_rays).and_then(|()| {
            run_report(
                rays as usize,
                seed,
                &out,
                &families,
                (docs, export.as_deref()),
                (shard.unwrap_or(Shard::ALL), samples.as_deref()),
            )
        }),
        Command::Diff {
            scene,
            rays,
            res,
            ulps,
            output,
            shard,
            tally,
        } => run_diff(
            &scene,
            rays.as_deref(),
            res,
            ulps,
            (output.as_deref(), tally.as_deref()),
            shard,
        ),
        Command::Merge {
            what,
            files,
            output,
        } => run_merge(what, &files, output.as_deref()),
        Command::Methods => {
            for m in Method::ALL {
                println!("{:<18} {}", m.name(), m.describe());
            }
            Ok(())
        }
        Command::EmbreeIsas => {
            for isa in ulpray::embree::Isa::available() {
                println!("{}", isa.name());
            }
            Ok(())
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(msg) => {
            eprintln!("error: {msg}");
            ExitCode::FAILURE
        }
    }
}

/// Where `report --docs` writes docs/precision-pitfalls.md and docs/images:
/// the parent of the report folder.
fn docs_dir(out: &Path) -> PathBuf {
    out.parent().unwrap_or(Path::new(".")).to_path_buf()
}

/// A folder that exists (made if need be) and takes a new file: checked
/// before a long run that writes into it at its end.
fn writable_dir(dir: &Path) -> Result<(), String> {
    if dir.exists() && !dir.is_dir() {
        return Err(format!("'{}' exists and is not a folder", dir.display()));
    }
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create '{}': {e}", dir.display()))?;
    let probe = dir.join(format!(".ulpray-write-test-{}", std::process::id()));
    std::fs::write(&probe, b"")
        .and_then(|()| std::fs::remove_file(&probe))
        .map_err(|e| format!("cannot write into '{}': {e}", dir.display()))
}

/// The default of render's `--max-pixels`: 2²⁵ (an 8K-by-4K image).
const DEFAULT_MAX_PIXELS: u64 = 1 << 25;

/// The default of report's `--max-rays`.
const DEFAULT_MAX_REPORT_RAYS: u64 = 20_000;

/// An image of `w × h` within `max` pixels and not empty, checked before
/// any work.
fn check_pixels(w: u32, h: u32, max: u64) -> Result<(), String> {
    let n = u64::from(w) * u64::from(h);
    if n == 0 {
        return Err(format!("the image is {w}x{h}: no pixels"));
    }
    if n > max {
        return Err(format!(
            "the image is {w}x{h}, {n} pixels, past the limit of {max} (about {} MB of film); pass --max-pixels {n} to render it anyway",
            max * 16 / 1_000_000
        ));
    }
    Ok(())
}

/// A report of `rays` rays per shape and family within `max`, checked
/// before any work.
fn check_report_rays(rays: u64, max: u64) -> Result<(), String> {
    if rays > max {
        return Err(format!(
            "--rays {rays} is past the limit of {max} rays per shape and family (each ray is answered exactly, at about a thousand times an f32 answer's cost: {rays} rays is about {:.0} minutes per family here); pass --max-rays {rays} to run it anyway",
            rays as f64 / 400.0 * 0.3 / 60.0
        ));
    }
    Ok(())
}

fn load(path: Option<&Path>) -> Result<(Scene, f64), String> {
    let t = Instant::now();
    let scene = match path {
        Some(p) => scene::parse_file(p),
        None => scene::default_scene(),
    }
    .map_err(|e| e.to_string())?;
    for line in scene.notes.lines(&scene.files) {
        eprintln!("{line}");
    }
    Ok((scene, t.elapsed().as_secs_f64()))
}

/// A shape whose refinement failed was traced as empty: that is an error of
/// the run, named at each shape's directive, never a silent miss.
fn refinements_ok(scene: &Scene) -> Result<(), String> {
    let errors = scene.refinement_errors();
    if errors.is_empty() {
        return Ok(());
    }
    let lines: Vec<String> = errors.iter().map(ToString::to_string).collect();
    Err(lines.join("\nerror: "))
}

/// The scene's method notes on stderr; not the meshes' watertight under the
/// default q-form, which the README documents as what the default means.
fn note_method(scene: &Scene, method: Method) {
    use ulpray::scene::MethodNote;
    for n in scene.method_notes(method) {
        if n != MethodNote::Meshes(Method::QForm) {
            eprintln!("note: {n}");
        }
    }
}

/// How render samples pixels: `spp`, and the first pass of adaptive sampling.
#[derive(Clone, Copy)]
struct Sampling {
    spp: u32,
    adaptive: Option<Adaptive>,
}

impl Sampling {
    /// Adaptive sampling with something to refine, checked before any work.
    fn check(self) -> Result<(), String> {
        match self.adaptive {
            Some(a) if a.base >= self.spp => Err(format!(
                "--adaptive refines pixels from --base-spp {} samples to --spp {}: --spp must be above --base-spp",
                a.base, self.spp
            )),
            _ => Ok(()),
        }
    }
}

fn run_render(
    path: Option<&Path>,
    (output, samples_map): (Option<PathBuf>, Option<PathBuf>),
    mode: RenderMode,
    Sampling { spp, adaptive }: Sampling,
    method: Backend,
    (res, max_pixels): (Option<(u32, u32)>, u64),
    table: bool,
) -> Result<(), String> {
    Sampling { spp, adaptive }.check()?;
    if adaptive.is_some() && mode == RenderMode::Error {
        return Err(
            "--adaptive samples the render modes; --mode error takes one ray per pixel centre"
                .into(),
        );
    }
    if let Some((w, h)) = res {
        check_pixels(w, h, max_pixels)?;
    }
    let (scene, load_s) = load(path)?;
    {
        let (w, h) = res.unwrap_or((scene.film.xres, scene.film.yres));
        check_pixels(w, h, max_pixels)?;
    }
    let out = output.unwrap_or_else(|| default_output(path, &scene));
    let f32_method = match method {
        Backend::F32(m) => {
            note_method(&scene, m);
            m
        }
        Backend::Reference | Backend::Embree(_) if mode == RenderMode::Error => {
            return Err(
                "--mode error compares an f32 method with the reference; pick an f32 --method"
                    .into(),
            )
        }
        Backend::Reference | Backend::Embree(_) => Method::QForm,
    };
    let mode = match mode {
        RenderMode::Aov(m) => m,
        RenderMode::Error => return run_error_image(&scene, f32_method, res, &out),
    };
    let opts = Options {
        mode,
        spp,
        method: f32_method,
        resolution: res,
        adaptive,
    };
    let (w, h) = res.unwrap_or((scene.film.xres, scene.film.yres));
    let film = ulpray::scene::FilmDesc {
        xres: w,
        yres: h,
        ..scene.film.clone()
    };
    for (i, level, px) in scene.choose_levels(&film) {
        let p = &scene.primitives[i].shape;
        let what = match p.name() {
            "menger" => format!(
                "at depth {level} (its longest side spans {px:.1} pixels, a cell {:.2})",
                px / 3f32.powi(level as i32)
            ),
            "fractalterrain" => format!(
                "at level {level} (its longest side spans {px:.1} pixels, a cell {:.2})",
                px / 2f32.powi(level as i32)
            ),
            _ => format!("at level {level} (its longest control edge spans {px:.1} pixels)"),
        };
        eprintln!("level of detail: shape {} ({}) {what}", p.id(), p.name());
    }
    let rows = AtomicUsize::new(0);
    let t = Instant::now();
    let reference = ulpray::verify::ReferenceTracer::new(&scene);
    let embree = match method {
        Backend::Embree(flavor) => Some(embree_scene(&scene, flavor)?),
        _ => None,
    };
    let passes = if adaptive.is_some() { 2 } else { 1 };
    let (image, stats) = with_progress(passes * h as u64, &rows, || match (&embree, method) {
        (Some(e), _) => render::render_with(&scene, e, &opts, Some(&rows)),
        (None, Backend::Reference) => render::render_with(&scene, &reference, &opts, Some(&rows)),
        (None, _) => render::render(&scene, &opts, Some(&rows)),
    });
    let render_s = t.elapsed().as_secs_f64();
    refinements_ok(&scene)?;
    render::write_png(&image, mode == Mode::Shaded, &out)
        .map_err(|e| format!("cannot write '{}': {e}", out.display()))?;
    println!("wrote {}", out.display());
    if let Some(map) = &samples_map {
        render::write_png(&render::samples_image(&image, &stats, spp), false, map)
            .map_err(|e| format!("cannot write '{}': {e}", map.display()))?;
        println!("wrote {} (samples per pixel, white: {spp})", map.display());
    }
    println!(
        "scene: {}",
        path.map_or("<built-in default scene>".to_string(), |p| p
            .display()
            .to_string())
    );
    println!("resolution: {w}x{h}, {spp} spp, mode {mode}, method {method}");
    println!(
        "rays traced: {} ({} camera, {} shadow)",
        stats.camera_rays + stats.shadow_rays,
        stats.camera_rays,
        stats.shadow_rays
    );
    if let Some(a) = adaptive {
        let pixels = u64::from(w) * u64::from(h);
        let uniform = pixels * u64::from(spp);
        println!(
            "adaptive by {}: {} of {pixels} pixels refined from {} to {spp} spp; {} camera rays, {:.3} of the {uniform} of uniform sampling at {spp} spp",
            a.by,
            stats.refined_pixels,
            a.base,
            stats.camera_rays,
            stats.camera_rays as f64 / uniform as f64
        );
    }
    println!("hits per shape (camera rays):");
    for p in &scene.primitives {
        let id = p.shape.id();
        let n = stats.hits.get(&id).copied().unwrap_or(0);
        println!("  shape {id:>3} {:<12} {n:>9}", p.shape.name());
    }
    println!("  {:<16} {:>9}", "(miss)", stats.misses);
    println!(
        "time: {:.3} s load + BVH ({} nodes), {:.3} s render",
        load_s,
        scene.bvh().node_count(),
        render_s
    );
    let undecided = reference.undecided.load(Ordering::Relaxed);
    if undecided > 0 {
        println!("rays the reference left undecided (counted as misses): {undecided}");
    }
    if table {
        print_scene_table(&scene);
    }
    if let Some(n) = embree.as_ref().map(|e| e.refused()).filter(|&n| n > 0) {
        return Err(format!(
            "Embree refused {n} rays outside its range (±{:e}); they were answered as misses, so the image is not Embree's",
            ulpray::embree::FLT_LARGE
        ));
    }
    Ok(())
}

fn run_error_image(
    scene: &Scene,
    method: Method,
    res: Option<(u32, u32)>,
    out: &Path,
) -> Result<(), String> {
    let (w, h) = res.unwrap_or((scene.film.xres, scene.film.yres));
    let t = Instant::now();
    let done = AtomicUsize::new(0);
    let (image, stats) = with_progress(1, &done, || {
        ulpray::verify::error_image::error_image(scene, method, w, h)
    });
    render::write_png(&image, false, out)
        .map_err(|e| format!("cannot write '{}': {e}", out.display()))?;
    println!("wrote {}", out.display());
    println!(
        "error image of method {method} against the reference, {w}x{h}, one ray per pixel centre"
    );
    println!(
        "pixels compared {}, classification differs {} (magenta), undecided {} (grey); t error max {:.3e} ulps, mean log10(1+ulps) {:.3}",
        stats.compared, stats.differ, stats.undecided, stats.max_ulps, stats.mean_log_ulps
    );
    println!("legend (bottom strip): 10^0 ulps at the left to 10^6 at the right, a white tick per decade; black: exact");
    println!("time: {:.1} s", t.elapsed().as_secs_f64());
    Ok(())
}

/// The error-and-time table, in short, for the kinds of shape the scene has.
fn print_scene_table(scene: &Scene) {
    use ulpray::verify::catalog::{Family, Kind};
    use ulpray::verify::report::{run, Config};
    let mut kinds: Vec<Kind> = scene
        .primitives
        .iter()
        .flat_map(|p| Kind::of(p.shape.as_ref()))
        .collect();
    kinds.sort();
    kinds.dedup();
    if kinds.is_empty() {
        return;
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
    let report = run(&config, &|_, _| {});
    let names: Vec<_> = kinds.iter().map(|k| k.name()).collect();
    println!();
    println!(
        "error against the reference and time, for this scene's shapes ({}), {} rays per shape and family:",
        names.join(", "),
        config.rays
    );
    print!("{}", report.short_table());
    println!(
        "({:.1} s; t ulps: |t - t_exact| in f32 ulps at t_exact; p dist: distance from the exact surface \
         over the shape's size; p ulps: the hit point's largest coordinate error in f32 ulps; disagree: hit/miss, root or clip decisions unlike the exact answer; \
         every case family in full: ulpray report)",
        t.elapsed().as_secs_f64()
    );
}

fn default_output(path: Option<&Path>, scene: &Scene) -> PathBuf {
    if let Some(f) = &scene.film.filename {
        if let Some(name) = Path::new(f).file_name() {
            return Path::new(name).with_extension("png");
        }
    }
    match path.and_then(Path::file_stem) {
        Some(stem) => PathBuf::from(stem).with_extension("png"),
        None => PathBuf::from("ulpray.png"),
    }
}

/// Runs `work`, showing a progress bar on stderr if it takes over a second.
fn with_progress<T>(total: u64, done: &AtomicUsize, work: impl FnOnce() -> T) -> T {
    let finished = Arc::new(AtomicBool::new(false));
    std::thread::scope(|s| {
        let f = finished.clone();
        s.spawn(move || {
            let start = Instant::now();
            while start.elapsed() < Duration::from_secs(1) {
                if f.load(Ordering::Relaxed) {
                    return;
                }
                std::thread::sleep(Duration::from_millis(20));
            }
            let bar = ProgressBar::new(total);
            if let Ok(style) = ProgressStyle::with_template("{bar:40} {pos}/{len} rows, {eta} left")
            {
                bar.set_style(style);
            }
            while !f.load(Ordering::Relaxed) {
                bar.set_position(done.load(Ordering::Relaxed) as u64);
                std::thread::sleep(Duration::from_millis(100));
            }
            bar.finish_and_clear();
        });
        let r = work();
        finished.store(true, Ordering::Relaxed);
        r
    })
}

fn run_trace(
    path: &Path,
    rays: &Path,
    method: Backend,
    output: Option<&Path>,
    shard: Shard,
) -> Result<(), String> {
    let (scene, _) = load(Some(path))?;
    if let Backend::F32(m) = method {
        note_method(&scene, m);
    }
    let text = read_rays_text(rays)?;
    let numbered =
        trace::read_rays_numbered(&text).map_err(|e| format!("{}: {e}", rays.display()))?;
    let (lines, rays_in): (Vec<usize>, Vec<ulpray::Ray>) = numbered.into_iter().unzip();
    let range = shard.range(rays_in.len());
    let embree = match method {
        Backend::Embree(flavor) => Some(embree_scene(&scene, flavor)?),
        _ => None,
    };
    let mut out = String::with_capacity(64 * (range.len() + 2));
    if !shard.is_all() {
        out.push_str(&ulpray::shard::shard_comment(shard, &range, rays_in.len()));
        out.push('\n');
    }
    out.push_str(trace::OUT_HEADER);
    out.push('\n');
    let mut refused = 0usize;
    for (i, r) in rays_in
        .iter()
        .enumerate()
        .skip(range.start)
        .take(range.len())
    {
        let row = match method {
            Backend::F32(m) => {
                let hit = scene.intersect(r, m);
                trace::format_row(i, hit.as_ref().map(|(_, h)| (h, h.dg.prim)))
            }
            Backend::Reference => {
                let hit = ulpray::verify::scene_reference(&scene, r)
                    .map_err(|e| format!("ray {i}: {e}"))?;
                reference_row(i, hit)
            }
            Backend::Embree(_) => match embree.as_ref().map(|e| e.intersect(r)) {
                Some(Err(e)) => {
                    refused += 1;
                    if refused <= REFUSED_SHOWN {
                        eprintln!(
                            "{}:{}: ray {i}: {e}; its row has an empty hit field",
                            rays.display(),
                            lines[i]
                        );
                    }
                    trace::format_unavailable(i)
                }
                Some(Ok(hit)) => trace::format_row(i, hit.as_ref().map(|(_, h)| (h, h.dg.prim))),
                None => trace::format_row(i, None),
            },
        };
        out.push_str(&row);
        out.push('\n');
    }
    refinements_ok(&scene)?;
    match output {
        Some(p) => {
            std::fs::write(p, out).map_err(|e| format!("cannot write '{}': {e}", p.display()))?;
        }
        None => {
            let mut so = std::io::stdout().lock();
            so.write_all(out.as_bytes())
                .and_then(|()| so.flush())
                .map_err(|e| format!("cannot write to standard output: {e}"))?;
        }
    }
    if refused > 0 {
        return Err(format!(
            "Embree refused {refused} of {} rays (outside its range of ±{:e}{}); their rows have an empty hit field, every other row is Embree's answer",
            range.len(),
            ulpray::embree::FLT_LARGE,
            if refused > REFUSED_SHOWN { format!("; the first {REFUSED_SHOWN} are listed above") } else { String::new() }
        ));
    }
    Ok(())
}

/// Each shard's text read by `parse`, with its file's name; an error names
/// the file.
fn parse_parts<T>(
    parts: &[(String, String)],
    parse: impl Fn(&str) -> Result<T, String>,
) -> Result<Vec<(String, T)>, String> {
    parts
        .iter()
        .map(|(n, t)| {
            parse(t)
                .map(|x| (n.clone(), x))
                .map_err(|e| format!("{n}: {e}"))
        })
        .collect()
}

fn run_merge(what: MergeWhat, files: &[PathBuf], output: Option<&Path>) -> Result<(), String> {
    let mut parts = Vec::new();
    for f in files {
        let text = ulpray::input::read_text(f)
            .map_err(|e| format!("cannot read '{}': {e}", f.display()))?;
        parts.push((f.display().to_string(), text));
    }
    let out = match what {
        MergeWhat::Report => {
            use ulpray::verify::report::Report;
            let report = Report::merge(&parse_parts(&parts, Report::from_samples_text)?)?;
            let dir = output.unwrap_or(Path::new("docs/report"));
            let (md, plots) = write_report(&report, dir)?;
            print!("{}", report.short_table());
            println!("wrote {} and {plots} plots", md.display());
            return Ok(());
        }
        MergeWhat::Trace => ulpray::shard::merge_trace(&parts, trace::OUT_HEADER)?,
        MergeWhat::Diff => DiffTally::merge(&parse_parts(&parts, DiffTally::from_csv)?)?.table(),
    };
    match output {
        Some(p) => {
            std::fs::write(p, out).map_err(|e| format!("cannot write '{}': {e}", p.display()))
        }
        None => {
            let mut so = std::io::stdout().lock();
            so.write_all(out.as_bytes())
                .and_then(|()| so.flush())
                .map_err(|e| format!("cannot write to standard output: {e}"))
        }
    }
}

/// The text of a rays file, read within the input bounds; an error at the
/// line (and column) where the file stops being readable text.
fn read_rays_text(p: &Path) -> Result<String, String> {
    ulpray::input::read_text(p).map_err(|e| match e.line {
        Some(_) => format!("{}:{e}", p.display()),
        None => format!("cannot read rays '{}': {e}", p.display()),
    })
}

/// How many refused rays are named one by one before only the count is given.
const REFUSED_SHOWN: usize = 10;

fn run_report(
    rays: usize,
    seed: u64,
    out: &Path,
    families: &[String],
    (docs, export): (bool, Option<&Path>),
    (shard, samples): (Shard, Option<&Path>),
) -> Result<(), String> {
    use ulpray::verify::catalog::Family;
    use ulpray::verify::report::{run, Config};
    if !shard.is_all() && (docs || export.is_some()) {
        return Err(
            "a shard writes only its samples: --docs and --export are for the whole run".into(),
        );
    }
    // what can fail at the end is checked before the run
    if shard.is_all() {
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
    let mut config = Config {
        rays,
        seed,
        shard,
        ..Config::default()
    };
    if !families.is_empty() {
        config.families = families
            .iter()
            .map(|f| {
                Family::from_name(f).ok_or_else(|| {
                    let names: Vec<_> = Family::ALL
                        .iter()
                        .chain(Family::TRIANGLE.iter())
                        .chain(Family::POINT.iter())
                        .chain(Family::CSG.iter())
                        .map(|f| f.name())
                        .collect();
                    format!("unknown family '{f}' (known: {})", names.join(", "))
                })
            })
            .collect::<Result<_, _>>()?;
    }
    let total = (config.families.len() * config.kinds.len()) as u64;
    let done = AtomicUsize::new(0);
    let t = Instant::now();
    let report = with_progress(total, &done, || {
        run(&config, &|d, _| {
            done.store(d, Ordering::Relaxed);
        })
    });
    if let Some(p) = samples {
        std::fs::write(p, report.samples_text())
            .map_err(|e| format!("cannot write '{}': {e}", p.display()))?;
        println!("wrote the samples of shard {shard} to {}", p.display());
    }
    if !shard.is_all() {
        return Ok(());
    }
    let (md, plots) = write_report(&report, out)?;
    print!("{}", report.short_table());
    println!(
        "wrote {} and {plots} plots in {:.1} s",
        md.display(),
        t.elapsed().as_secs_f64()
    );
    if docs {
        write_docs(&report, out, rays, seed)?;
    }
    if let Some(dir) = export {
        export_cases(&config, dir)?;
    }
    Ok(())
}

/// report.md and a plot per family into `out`; the markdown's path and the
/// number of plots.
fn write_report(
    report: &ulpray::verify::report::Report,
    out: &Path,
) -> Result<(PathBuf, usize), String> {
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
        std::fs::write(&svg, ulpray::verify::plot::family_svg(report, *f))
            .map_err(|e| format!("cannot write '{}': {e}", svg.display()))?;
    }
    Ok((md, families.len()))
}

/// Every case of the report as scene files and rays files.
fn export_cases(config: &ulpray::verify::report::Config, dir: &Path) -> Result<(), String> {
    use ulpray::verify::catalog::{generate, variants};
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
    println!("exported {files} files into {}", dir.display());
    Ok(())
}

/// The pitfalls' error images and docs/precision-pitfalls.md, beside the report folder.
fn write_docs(
    report: &ulpray::verify::report::Report,
    out: &Path,
    rays: usize,
    seed: u64,
) -> Result<(), String> {
    use ulpray::verify::docs::{pitfalls_markdown, Figure, Spawned, Watertight, PITFALL_SCENES};
    use ulpray::verify::error_image::error_image;
    use ulpray::verify::meshes::{misses, watertight_cases};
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
    let killeroo = scene::parse_source(
        "WorldBegin Include \"geometry/killeroo.pbrt\"",
        "killeroo",
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/pbrt-v3"),
    )
    .ok();
    let kl = killeroo
        .as_ref()
        .and_then(|k| match k.primitives.first()?.shape.kind() {
            ulpray::ShapeKind::Refined(ulpray::shapes::RefinedRef::LoopSubdiv(l)) => Some(l),
            _ => None,
        });
    let boundary = kl.and_then(ulpray::verify::refined::boundary_limit_difference);
    let far_rays = rays.min(400);
    let spawned = Spawned {
        figures: ulpray::verify::spawn::doc_figures(10, 10_000)?,
        far: ulpray::verify::spawn::far_point_figures(far_rays, seed)?,
        far_rays,
    };
    let md = docs.join("precision-pitfalls.md");
    std::fs::write(
        &md,
        pitfalls_markdown(report, &figs, &watertight, boundary, &spawned, &command),
    )
    .map_err(|e| format!("cannot write '{}': {e}", md.display()))?;
    let refined = out.join("refined.md");
    let (cc, series) = ulpray::verify::refined::convergence_markdown(rays.min(400), seed);
    let svg = out.join("catmull-clark.svg");
    std::fs::write(&svg, ulpray::verify::plot::convergence_svg(&series))
        .map_err(|e| format!("cannot write '{}': {e}", svg.display()))?;
    std::fs::write(
        &refined,
        ulpray::verify::refined::markdown(rays, seed, &command, kl, &cc),
    )
    .map_err(|e| format!("cannot write '{}': {e}", refined.display()))?;
    println!(
        "wrote {} and {} error images in {}",
        md.display(),
        figs.len(),
        images.display()
    );
    Ok(())
}

/// A trace row from the reference's correctly rounded f32 values.
fn reference_row(i: usize, hit: Option<(usize, ulpray::verify::ExactHit)>) -> String {
    match hit {
        None => trace::format_row(i, None),
        Some((_, e)) => trace::format_row(i, Some((&e.hit, e.hit.dg.prim))),
    }
}

/// The scene given to Embree; shapes it cannot represent are listed on stderr.
fn embree_scene(
    scene: &Scene,
    flavor: EmbreeFlavor,
) -> Result<ulpray::embree::EmbreeScene<'_>, String> {
    use ulpray::embree::{Device, EmbreeScene};
    let device = Device::new().map_err(|e| e.to_string())?;
    let config = flavor.config();
    let e = EmbreeScene::new(scene, &device, config).map_err(|e| e.to_string())?;
    for (id, name, why) in &e.unsupported {
        eprintln!("embree: cannot represent shape {id} ({name}): {why}; it is not traced");
    }
    Ok(e)
}

fn run_diff(
    path: &Path,
    rays: Option<&Path>,
    res: (u32, u32),
    ulps: f64,
    (output, tally_out): (Option<&Path>, Option<&Path>),
    shard: Option<Shard>,
) -> Result<(), String> {
    let (scene, _) = load(Some(path))?;
    let rays: Vec<ulpray::Ray> = match rays {
        Some(p) => {
            let text = read_rays_text(p)?;
            trace::read_rays(&text).map_err(|e| format!("{}: {e}", p.display()))?
        }
        None => {
            let mut film = scene.film.clone();
            (film.xres, film.yres) = res;
            let cam = render::Camera::new(&scene.camera.unwrap_or_default(), &film);
            (0..res.1)
                .flat_map(|y| (0..res.0).map(move |x| (x, y)))
                .map(|(x, y)| cam.ray(x as f32 + 0.5, y as f32 + 0.5))
                .collect()
        }
    };
    let count = rays.len();
    let range = shard.unwrap_or(Shard::ALL).range(count);
    let run = ulpray::verify::diff::diff(&scene, &rays[range], ulps, shard.map(|s| (s, count)))?;
    for (id, name, why) in &run.embree_unsupported {
        eprintln!("embree: cannot represent shape {id} ({name}): {why}; it is not traced");
    }
    print!("{}", run.tally.table());
    println!("time: {:.1} s", run.seconds);
    if let Some(p) = tally_out {
        std::fs::write(p, run.tally.to_csv())
            .map_err(|e| format!("cannot write '{}': {e}", p.display()))?;
    }
    refinements_ok(&scene)?;
    if let Some(out) = output {
        let csv = trace::write_rays(
            "rays on which some method disagrees with the exact answer (ulpray diff)",
            &run.disagreeing,
        );
        std::fs::write(out, csv).map_err(|e| format!("cannot write '{}': {e}", out.display()))?;
        println!(
            "wrote the {} disagreeing rays to {}",
            run.disagreeing.len(),
            out.display()
        );
    }
    Ok(())
}
