//! What the `ulpray` command line runs beside its argument parsing: the
//! parsers of its values, the progress bar of a long run, where its output
//! goes, and the render, report and judge jobs. The binary parses the
//! arguments into these; they say their results and notes through a
//! [`Say`].

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use crate::backend::{Backend, EmbreeFlavor};
use crate::method::Method;
use crate::render::{Adaptive, Mode};
use crate::scene::Scene;
use crate::shard::Shard;

/// Where a job says what it does: `out` for its results (standard output),
/// `note` for notes about the scene and the run (standard error), each
/// given whole lines.
pub struct Say<'a> {
    /// Results.
    pub out: &'a dyn Fn(&str),
    /// Notes, one a call, without its newline.
    pub note: &'a dyn Fn(&str),
}

/// The scene at `path` (the built-in default scene without one), its notes
/// said; and the seconds it took to load.
///
/// # Errors
/// The scene's error, at its position.
pub fn load(path: Option<&Path>, note: &dyn Fn(&str)) -> Result<(Scene, f64), String> {
    let t = Instant::now();
    let scene = match path {
        Some(p) => crate::scene::parse_file(p),
        None => crate::scene::default_scene(),
    }
    .map_err(|e| e.to_string())?;
    for line in scene.notes.lines(&scene.files) {
        note(&line);
    }
    Ok((scene, t.elapsed().as_secs_f64()))
}

/// The scene's notes on `method`, said; not the meshes' watertight under
/// the default q-form, which the README documents as what the default
/// means.
pub fn note_method(scene: &Scene, method: Method, note: &dyn Fn(&str)) {
    use crate::scene::MethodNote;
    for n in scene.method_notes(method) {
        if n != MethodNote::Meshes(Method::QForm) {
            note(&format!("note: {n}"));
        }
    }
}

/// The scene given to Embree; the shapes it cannot represent said.
///
/// # Errors
/// Embree's refusal of the device or the scene.
pub fn embree_scene<'s>(
    scene: &'s Scene,
    flavor: EmbreeFlavor,
    note: &dyn Fn(&str),
) -> Result<crate::embree::EmbreeScene<'s>, String> {
    let e = flavor.scene(scene)?;
    e.unsupported_notes().for_each(|n| note(&n));
    Ok(e)
}

/// What `ulpray render` is asked for.
#[derive(Clone, Debug)]
pub struct RenderJob {
    /// The scene file; `None`: the built-in default scene.
    pub scene: Option<PathBuf>,
    /// The PNG to write (default: the Film's filename, else the scene's).
    pub output: Option<PathBuf>,
    /// What pixels show.
    pub mode: RenderMode,
    /// Samples per pixel, if given.
    pub spp: Option<u32>,
    /// Adaptive sampling, if asked for.
    pub adaptive: Option<Adaptive>,
    /// Also the samples per pixel as a grey PNG.
    pub samples_map: Option<PathBuf>,
    /// Who answers the rays.
    pub method: Backend,
    /// The resolution, over the Film's.
    pub res: Option<(u32, u32)>,
    /// Whether to print the error-and-time table of the scene's shapes.
    pub table: bool,
    /// The most pixels the image may have.
    pub max_pixels: u64,
}

/// `ulpray render`: the image, and what it took, said as it is done.
///
/// # Errors
/// Limits passed, a scene or an output that fails, an error image asked of
/// a method that is not an `f32` one, Embree's refused rays (after the
/// image and its summary).
pub fn render_job(job: &RenderJob, say: &Say<'_>) -> Result<(), String> {
    use crate::render::{self, Options};
    let RenderJob {
        scene: path,
        output,
        mode,
        spp,
        adaptive,
        samples_map,
        method,
        res,
        table,
        max_pixels,
    } = job;
    let (path, mode, adaptive, method, res) = (path.as_deref(), *mode, *adaptive, *method, *res);
    let spp = render::samples_per_pixel(*spp, adaptive, mode == RenderMode::Error)?;
    if let Some((w, h)) = res {
        render::check_pixels(w, h, *max_pixels)?;
    }
    let (scene, load_s) = load(path, say.note)?;
    let (w, h) = res.unwrap_or((scene.film.xres, scene.film.yres));
    render::check_pixels(w, h, *max_pixels)?;
    let out = output
        .clone()
        .unwrap_or_else(|| render::default_output(path, &scene));
    for p in std::iter::once(&out).chain(samples_map.as_ref()) {
        render::check_writable(p)?;
    }
    let f32_method = match method {
        Backend::F32(m) => {
            note_method(&scene, m, say.note);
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
        RenderMode::Error => return error_image_job(&scene, f32_method, (w, h), &out, say),
    };
    let opts = Options {
        mode,
        spp,
        method: f32_method,
        resolution: res,
        adaptive,
    };
    let film = crate::scene::FilmDesc {
        xres: w,
        yres: h,
        ..scene.film.clone()
    };
    scene.level_notes(&film).iter().for_each(|n| (say.note)(n));
    let rows = AtomicUsize::new(0);
    let t = Instant::now();
    let embree = match method {
        Backend::Embree(flavor) => Some(embree_scene(&scene, flavor, say.note)?),
        Backend::F32(_) | Backend::Reference => None,
    };
    let passes = if adaptive.is_some() { 2 } else { 1 };
    let (image, stats, undecided) = with_progress(passes * u64::from(h), &rows, || {
        super::render_by(&scene, method, embree.as_ref(), &opts, Some(&rows))
    });
    let render_s = t.elapsed().as_secs_f64();
    scene.check_refinements()?;
    render::write_png(&image, mode == Mode::Shaded, &out)
        .map_err(|e| format!("cannot write '{}': {e}", out.display()))?;
    (say.out)(&format!("wrote {}\n", out.display()));
    if let Some(map) = samples_map {
        render::write_png(&render::samples_image(&image, &stats, spp), false, map)
            .map_err(|e| format!("cannot write '{}': {e}", map.display()))?;
        (say.out)(&format!(
            "wrote {} (samples per pixel, white: {spp})\n",
            map.display()
        ));
    }
    let name = path.map_or("<built-in default scene>".to_string(), |p| {
        p.display().to_string()
    });
    (say.out)(&format!(
        "scene: {name}\nresolution: {w}x{h}, {spp} spp, mode {mode}, method {method}\n{}time: {load_s:.3} s load + BVH ({} nodes), {render_s:.3} s render\n",
        stats.summary(&scene, spp, adaptive),
        scene.bvh().node_count(),
    ));
    if undecided > 0 {
        (say.out)(&format!(
            "rays the reference left undecided (counted as misses): {undecided}\n"
        ));
    }
    if let Some(t) = table.then(|| super::output::scene_table(&scene)).flatten() {
        (say.out)(&t);
    }
    if let Some(n) = embree.as_ref().map(|e| e.refused()).filter(|&n| n > 0) {
        return Err(format!(
            "Embree refused {n} rays outside its range (±{:e}); they were answered as misses, so the image is not Embree's",
            crate::embree::FLT_LARGE
        ));
    }
    Ok(())
}

/// A number of ulps, finite and 0 or more (`diff --ulps`).
///
/// # Errors
/// Anything else, in words.
pub fn parse_ulps(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(u) if u >= 0.0 && u.is_finite() => Ok(u),
        _ => Err(format!("'{s}' is not a finite number of ulps, 0 or more")),
    }
}

/// An angle in radians, finite and 0 or more (`judge --angle`).
///
/// # Errors
/// Anything else, in words.
pub fn parse_angle(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(a) if a >= 0.0 && a.is_finite() => Ok(a),
        _ => Err(format!("'{s}' is not a finite angle in radians, 0 or more")),
    }
}

/// A resolution `WIDTHxHEIGHT`, each side 1 to 65536.
///
/// # Errors
/// Anything else, in words.
pub fn parse_resolution(s: &str) -> Result<(u32, u32), String> {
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

/// `render --mode`: an output mode, or the error image.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RenderMode {
    /// An image of what the rays see ([`Mode`]).
    Aov(Mode),
    /// The `t` error of a method against the reference, as a heat map.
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

/// Runs `work`, showing a progress bar of `done` out of `total` on stderr
/// if it takes over a second. The bar's thread ends when `work` does, a
/// panic in it included, so the process never hangs on it.
pub fn with_progress<T>(total: u64, done: &AtomicUsize, work: impl FnOnce() -> T) -> T {
    use indicatif::{ProgressBar, ProgressStyle};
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
        // set on the way out, a panic in `work` included
        struct Done(Arc<AtomicBool>);
        impl Drop for Done {
            fn drop(&mut self) {
                self.0.store(true, Ordering::Relaxed);
            }
        }
        let _done = Done(finished.clone());
        work()
    })
}

/// `text` into the file `output`, or onto standard output.
///
/// # Errors
/// A file or standard output that cannot be written, named.
pub fn write_output(output: Option<&Path>, text: &str) -> Result<(), String> {
    match output {
        Some(p) => {
            std::fs::write(p, text).map_err(|e| format!("cannot write '{}': {e}", p.display()))
        }
        None => {
            let mut so = std::io::stdout().lock();
            so.write_all(text.as_bytes())
                .and_then(|()| so.flush())
                .map_err(|e| format!("cannot write to standard output: {e}"))
        }
    }
}

/// `render --mode error`: the error image of `method` against the
/// reference at `w`×`h`, written to `out`.
///
/// # Errors
/// An image that cannot be written.
pub fn error_image_job(
    scene: &Scene,
    method: Method,
    (w, h): (u32, u32),
    out: &Path,
    say: &Say<'_>,
) -> Result<(), String> {
    let t = Instant::now();
    let done = AtomicUsize::new(0);
    let (image, stats) = with_progress(1, &done, || {
        super::error_image::error_image(scene, method, w, h)
    });
    crate::render::write_png(&image, false, out)
        .map_err(|e| format!("cannot write '{}': {e}", out.display()))?;
    (say.out)(&format!(
        "wrote {}\n\
         error image of method {method} against the reference, {w}x{h}, one ray per pixel centre\n\
         pixels compared {}, classification differs {} (magenta), undecided {} (grey); t error max {:.3e} ulps, mean log10(1+ulps) {:.3}\n\
         legend (bottom strip): 10^0 ulps at the left to 10^6 at the right, a white tick per decade; black: exact\n\
         time: {:.1} s\n",
        out.display(),
        stats.compared,
        stats.differ,
        stats.undecided,
        stats.max_ulps,
        stats.mean_log_ulps,
        t.elapsed().as_secs_f64()
    ));
    Ok(())
}

/// What `ulpray report` is asked for.
#[derive(Clone, Debug)]
pub struct ReportJob {
    /// Rays per shape and family.
    pub rays: u64,
    /// The most rays per shape and family a run may take.
    pub max_rays: u64,
    /// Seed of the case generators.
    pub seed: u64,
    /// The report folder.
    pub out: PathBuf,
    /// Only these families (by name; empty: all).
    pub families: Vec<String>,
    /// Also write the generated docs, reading the test scenes from `data`.
    pub docs: bool,
    /// The test scenes the docs read.
    pub data: PathBuf,
    /// Also export every case into this folder.
    pub export: Option<PathBuf>,
    /// Run only this block of the rays.
    pub shard: Option<Shard>,
    /// Write every measure of the run to this file.
    pub samples: Option<PathBuf>,
}

/// `ulpray report`: the run, the report folder, and what was asked
/// besides, each said as it is done.
///
/// # Errors
/// Limits passed, outputs that cannot be written, unknown families.
pub fn report_job(job: &ReportJob, say: &Say<'_>) -> Result<(), String> {
    use super::output;
    use super::report::{run, Config};
    output::check_report_rays(job.rays, job.max_rays)?;
    let rays = job.rays as usize;
    let (export, samples) = (job.export.as_deref(), job.samples.as_deref());
    let shard = job.shard.unwrap_or(Shard::ALL);
    output::check_report_outputs(&job.out, job.docs, export, samples, shard.is_all())?;
    let mut config = Config {
        rays,
        seed: job.seed,
        shard,
        ..Config::default()
    };
    if let Some(f) = output::families(&job.families)? {
        config.families = f;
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
        (say.out)(&format!(
            "wrote the samples of shard {shard} to {}\n",
            p.display()
        ));
    }
    if !shard.is_all() {
        return Ok(());
    }
    let (md, plots) = output::write_report(&report, &job.out)?;
    (say.out)(&report.short_table());
    (say.out)(&format!(
        "wrote {} and {plots} plots in {:.1} s\n",
        md.display(),
        t.elapsed().as_secs_f64()
    ));
    if job.docs {
        let docs = output::write_docs(&report, &job.out, &job.data, rays, job.seed)?;
        (say.out)(&format!("{docs}\n"));
    }
    if let Some(dir) = export {
        let files = output::export_cases(&config, dir)?;
        (say.out)(&format!("exported {files} files into {}\n", dir.display()));
    }
    Ok(())
}

/// What `ulpray judge` is asked for: the command's arguments.
#[derive(Clone, Debug, clap::Args)]
pub struct JudgeJob {
    /// The scene the answers are to.
    #[arg(required_unless_present = "cases", requires = "rays")]
    pub scene: Option<PathBuf>,
    /// The rays: header ox,oy,oz,dx,dy,dz, and tmax if given.
    #[arg(long, requires = "answers")]
    pub rays: Option<PathBuf>,
    /// The answers: header ray,hit and any of t,px,py,pz,nx,ny,nz,u,v,shape,prim
    /// (u and v are not judged); one row a ray, in order; a comment line
    /// `# seconds: X` gives the program's own time for the file's rays.
    #[arg(long, requires = "scene")]
    pub answers: Option<PathBuf>,
    /// Judge a whole `report --export` folder instead: DIR/FAMILY/CASE.pbrt
    /// and .csv, answered by --answers-dir's FAMILY/CASE.csv.
    #[arg(long, conflicts_with_all = ["scene", "rays", "answers"], requires = "answers_dir")]
    pub cases: Option<PathBuf>,
    /// The answers to --cases, laid out as the cases (a case without its
    /// file is listed as not answered).
    #[arg(long, requires = "cases")]
    pub answers_dir: Option<PathBuf>,
    /// With --cases: the program's name in the table.
    #[arg(long, default_value = "answers", requires = "cases")]
    pub program: String,
    /// With --cases: also judge these methods of ulpray's (comma-separated)
    /// on the same cases and columns, timed in the same run.
    #[arg(long, value_delimiter = ',', requires = "cases")]
    pub methods: Vec<Method>,
    /// t and the point further than this many f32 ulps count as wrong.
    #[arg(long, default_value_t = 4.0, value_parser = parse_ulps)]
    pub ulps: f64,
    /// A normal further than this many radians from the exact one (either
    /// way round) counts as wrong.
    #[arg(long, default_value_t = 1e-3, value_parser = parse_angle)]
    pub angle: f64,
    /// Where to write the rays with a disagreement (a RAYS.csv; with
    /// --cases, a folder of them, DIR/FAMILY/CASE.csv).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Exit with status 1 when more rays than this are wrong (the
    /// program's, over every case).
    #[arg(long)]
    pub max_wrong: Option<usize>,
}

/// An error where `output` is one of `inputs`, or inside or around one
/// (a folder): writing it would overwrite what is judged.
fn refuse_input(output: &Path, inputs: &[&PathBuf]) -> Result<(), String> {
    // a path not made yet: its folder's, made whole, with its name
    let canon = |p: &Path| {
        std::fs::canonicalize(p).unwrap_or_else(|_| {
            let parent = p.parent().filter(|d| !d.as_os_str().is_empty());
            let dir = std::fs::canonicalize(parent.unwrap_or(Path::new(".")))
                .unwrap_or_else(|_| parent.unwrap_or(Path::new(".")).to_path_buf());
            p.file_name().map_or(dir.clone(), |n| dir.join(n))
        })
    };
    let out = canon(output);
    for i in inputs {
        let i = canon(i);
        if out == i || out.starts_with(&i) || i.starts_with(&out) {
            return Err(format!(
                "-o '{}' would overwrite the input '{}': write the wrong rays elsewhere",
                output.display(),
                i.display()
            ));
        }
    }
    Ok(())
}

/// `ulpray judge`: the answers judged by the exact answer
/// ([`super::judge::judge`], [`super::cases::judge_cases`]), the table
/// said, the wrong rays written.
///
/// # Errors
/// A scene, rays or answers file that fails (positioned), answers that do
/// not fit the rays or the scene, an output that cannot be written, and
/// more wrong rays than `max_wrong`.
pub fn judge_job(job: &JudgeJob, say: &Say<'_>) -> Result<(), String> {
    use super::judge;
    let limits = judge::Limits {
        ulps: job.ulps,
        angle: job.angle,
    };
    let wrong = if let (Some(cases), Some(answers)) = (&job.cases, &job.answers_dir) {
        if let Some(dir) = &job.output {
            refuse_input(dir, &[cases, answers])?;
            let empty = std::fs::read_dir(dir).map_or(true, |mut d| d.next().is_none());
            if !empty {
                return Err(format!(
                    "-o '{}' is a folder that is not empty: give a new or an empty one (it would mix this run's wrong rays with others')",
                    dir.display()
                ));
            }
        }
        let folder = super::cases::judge_cases(&super::cases::CasesJob {
            cases,
            answers,
            program: &job.program,
            methods: &job.methods,
            limits,
        })?;
        for n in &folder.notes {
            (say.note)(n);
        }
        (say.out)(&folder.table());
        if let Some(dir) = &job.output {
            let files = folder.write_wrong(dir)?;
            (say.out)(&format!(
                "wrote {} rays files of wrong rays into {}\n",
                files,
                dir.display()
            ));
        }
        folder.wrong_rays()
    } else {
        let (Some(scene_path), Some(rays_path), Some(answers_path)) =
            (&job.scene, &job.rays, &job.answers)
        else {
            return Err(
                "judge needs SCENE --rays R --answers A, or --cases DIR --answers-dir DIR".into(),
            );
        };
        let (scene, _) = load(Some(scene_path), say.note)?;
        let rays: Vec<crate::geometry::Ray> = crate::trace::read_rays_file(rays_path)?
            .into_iter()
            .map(|(_, r)| r)
            .collect();
        let answers = judge::read_answers_file(answers_path)?;
        if let Some(p) = &job.output {
            refuse_input(p, &[scene_path, rays_path, answers_path])?;
        }
        let run = judge::judge(&scene, &rays, &answers, limits)?;
        (say.out)(&run.table());
        if let Some(p) = &job.output {
            let comment = format!(
                "the {} rays of {} whose answers in {} disagree with the exact answer",
                run.wrong_rays(),
                rays_path.display(),
                answers_path.display()
            );
            let wrong = run.wrong.iter().map(|&k| &rays[k]);
            write_output(Some(p), &crate::trace::write_rays(&comment, wrong))?;
            (say.out)(&format!(
                "wrote {} ({} rays)\n",
                p.display(),
                run.wrong_rays()
            ));
        }
        run.wrong_rays()
    };
    match job.max_wrong {
        Some(m) if wrong > m => Err(format!("{wrong} rays are wrong, more than --max-wrong {m}")),
        Some(_) | None => Ok(()),
    }
}
