//! The `ulpray` command line: render a scene, or trace rays from a CSV file.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand};

use ulpray::backend::Backend;
use ulpray::render::{self, Adaptive, EdgeKey};
use ulpray::scene::Scene;
use ulpray::shard::{DiffTally, Shard};
use ulpray::trace;
use ulpray::verify::command::{self, RenderMode};
use ulpray::verify::output::{self, DEFAULT_MAX_REPORT_RAYS};
use ulpray::Method;

/// ulpray: ray–shape intersection where every answer can be checked.
#[derive(Parser)]
#[command(name = "ulpray", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// The most bytes a shape's refinement may take (a subdivision
    /// surface's levels, a Menger sponge's depth, a fractal terrain's
    /// levels, estimated from its parameters before it refines).
    #[arg(long, global = true, default_value_t = ulpray::shapes::refined::budget::DEFAULT_BUDGET)]
    max_refine_bytes: u64,
    /// The most basis products a NURBS surface's search for its
    /// `chordtolerance` dicing may take (its triangles are not known
    /// before it).
    #[arg(long, global = true, default_value_t = ulpray::shapes::refined::budget::DEFAULT_WORK)]
    max_refine_work: u64,
}

#[derive(Subcommand)]
enum Command {
    /// Render a pbrt-v3 scene (the built-in default scene without SCENE) to PNG.
    Render(RenderArgs),
    /// Trace the rays of a CSV file against a scene and print one row per ray.
    Trace(TraceArgs),
    /// The same rays through every method, Embree and the reference: a table
    /// of disagreements by kind, the exact answer saying who was right.
    Diff(DiffArgs),
    /// Join the outputs of a sharded sweep (`--shard K/N`, one shard a task
    /// of a batch engine's array job) into exactly the unsharded result.
    Merge(MergeArgs),
    /// Judge another program's answers to a rays file (trace's output
    /// contract; columns it does not give are not judged) by the exact
    /// answer: a table of disagreements by kind.
    Judge(command::JudgeJob),
    /// List the intersection methods.
    Methods,
    /// List the instruction sets Embree can be pinned to on this machine
    /// (for ULPRAY_EMBREE_ISA), one a line.
    EmbreeIsas,
    /// Measure every method against the reference on the catalog of stiff
    /// cases; write a markdown table and error-against-time plots.
    Report(ReportArgs),
}

/// The arguments of `ulpray render`.
#[derive(clap::Args)]
struct RenderArgs {
    /// The scene file; omitted: the built-in scene of the six quadrics.
    scene: Option<PathBuf>,
    /// Output PNG (default: the Film's filename with .png, else SCENE.png).
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// What pixels show: shaded, normal, depth, shape, uv, or error (the t
    /// error of --method against the reference, as a heat map).
    #[arg(long, default_value = "shaded")]
    mode: RenderMode,
    /// Samples per pixel [default: 4]; with --adaptive, the samples of a
    /// refined pixel [default: 4 times --base-spp].
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=4096))]
    spp: Option<u32>,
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
    #[arg(long, value_parser = command::parse_resolution)]
    res: Option<(u32, u32)>,
    /// Skip the error-and-time table of the scene's shapes.
    #[arg(long)]
    no_table: bool,
    /// The most pixels an image may have (width × height), checked
    /// before anything is traced; raise it for a larger image.
    #[arg(long, default_value_t = render::DEFAULT_MAX_PIXELS)]
    max_pixels: u64,
}

/// The arguments of `ulpray trace`.
#[derive(clap::Args)]
struct TraceArgs {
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
}

/// The arguments of `ulpray diff`.
#[derive(clap::Args)]
struct DiffArgs {
    /// The scene.
    scene: PathBuf,
    /// Rays to use (default: the camera's, one per pixel centre at --res).
    #[arg(long)]
    rays: Option<PathBuf>,
    /// Camera-ray resolution as WIDTHxHEIGHT.
    #[arg(long, value_parser = command::parse_resolution, default_value = "64x64")]
    res: (u32, u32),
    /// A t further than this many f32 ulps from the exact t counts as a disagreement.
    #[arg(long, default_value_t = 4.0, value_parser = command::parse_ulps)]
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
    /// The most camera rays (width × height of --res), checked before
    /// any is made; raise it for a larger grid.
    #[arg(long, default_value_t = render::DEFAULT_MAX_PIXELS)]
    max_pixels: u64,
}

/// The arguments of `ulpray merge`.
#[derive(clap::Args)]
struct MergeArgs {
    /// What the shards are: `trace` outputs, `diff` tallies or `report` samples.
    what: MergeWhat,
    /// The shards' files, in any order; every shard exactly once.
    #[arg(required = true)]
    files: Vec<PathBuf>,
    /// Where to write the result (default: standard output).
    #[arg(short, long)]
    output: Option<PathBuf>,
}

/// The arguments of `ulpray report`.
#[derive(clap::Args)]
struct ReportArgs {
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
    /// Also render the pitfalls' error images into docs/images/, rewrite
    /// docs/precision-pitfalls.md and write refined.md (with its convergence
    /// plot) into the report folder, from this run's numbers.
    #[arg(long)]
    docs: bool,
    /// The test scenes --docs reads (the killeroo, from
    /// DIR/pbrt-v3/geometry/killeroo.pbrt).
    #[arg(long, default_value = "tests/data", requires = "docs")]
    data: PathBuf,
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

fn main() -> ExitCode {
    // SAFETY: restores SIGPIPE's default action (Rust ignores it) before
    // any thread starts: a reader that closes the pipe (`ulpray trace … |
    // head`) ends the process quietly, as it ends other command-line tools,
    // instead of a panic in the next print.
    #[cfg(unix)]
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = Cli::parse();
    ulpray::shapes::refined::budget::BYTES.set(cli.max_refine_bytes);
    ulpray::shapes::refined::budget::WORK.set(cli.max_refine_work);
    if let Err(e) = ulpray::accel::simd_setting() {
        eprintln!("error: {e}");
        return ExitCode::FAILURE;
    }
    if let Err(e) = ulpray::embree::isa_setting() {
        eprintln!("error: {e}");
        return ExitCode::FAILURE;
    }
    let result = match cli.command {
        Command::Render(a) => run_render(a),
        Command::Trace(a) => run_trace(&a),
        Command::Report(a) => run_report(a),
        Command::Diff(a) => run_diff(&a),
        Command::Merge(a) => run_merge(&a),
        Command::Judge(a) => command::judge_job(&a, &SAY),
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

/// Results onto standard output, notes onto standard error.
const SAY: command::Say<'static> = command::Say {
    out: &|s| print!("{s}"),
    note: &|n| eprintln!("{n}"),
};

/// The scene (the built-in one without a path), its notes on stderr.
fn load(path: Option<&Path>) -> Result<(Scene, f64), String> {
    command::load(path, SAY.note)
}

fn run_render(args: RenderArgs) -> Result<(), String> {
    let RenderArgs {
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
    } = args;
    let job = command::RenderJob {
        scene,
        output,
        mode,
        spp,
        adaptive: adaptive.then_some(Adaptive {
            base: base_spp,
            by: adaptive_by,
        }),
        samples_map,
        method,
        res,
        table: !no_table,
        max_pixels,
    };
    command::render_job(&job, &SAY)
}

fn run_trace(args: &TraceArgs) -> Result<(), String> {
    let TraceArgs {
        scene: path,
        rays,
        method,
        output,
        shard,
    } = args;
    let (method, output, shard) = (*method, output.as_deref(), shard.unwrap_or(Shard::ALL));
    let (scene, _) = load(Some(path))?;
    if let Backend::F32(m) = method {
        command::note_method(&scene, m, SAY.note);
    }
    let numbered = trace::read_rays_file(rays)?;
    let (lines, rays_in): (Vec<usize>, Vec<ulpray::Ray>) = numbered.into_iter().unzip();
    let range = shard.range(rays_in.len());
    let embree = match method {
        Backend::Embree(flavor) => Some(command::embree_scene(&scene, flavor, SAY.note)?),
        _ => None,
    };
    // a shape that cannot be refined is named at its directive, rather than
    // by the reference's error on the ray that reached it
    let rows = ulpray::verify::trace_rows(&scene, method, embree.as_ref(), &rays_in, range.clone())
        .map_err(|e| scene.check_refinements().err().unwrap_or(e))?;
    for (i, why) in rows.refused.iter().take(REFUSED_SHOWN) {
        eprintln!(
            "{}:{}: ray {i}: {why}; its row has an empty hit field",
            rays.display(),
            lines[*i]
        );
    }
    let refused = rows.refused.len();
    scene.check_refinements()?;
    command::write_output(output, &rows.output(shard, &range, &rays_in))?;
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

fn run_merge(args: &MergeArgs) -> Result<(), String> {
    let MergeArgs {
        what,
        files,
        output,
    } = args;
    let output = output.as_deref();
    let parts = ulpray::shard::read_parts(files)?;
    let out = match what {
        MergeWhat::Report => {
            use ulpray::verify::report::Report;
            let report = Report::merge(&ulpray::shard::parse_parts(
                &parts,
                Report::from_samples_text,
            )?)?;
            let dir = output.unwrap_or(Path::new("docs/report"));
            let (md, plots) = output::write_report(&report, dir)?;
            print!("{}", report.short_table());
            println!("wrote {} and {plots} plots", md.display());
            return Ok(());
        }
        MergeWhat::Trace => ulpray::shard::merge_trace(&parts, trace::OUT_HEADER)?,
        MergeWhat::Diff => {
            DiffTally::merge(&ulpray::shard::parse_parts(&parts, DiffTally::from_csv)?)?.table()
        }
    };
    command::write_output(output, &out)
}

/// How many refused rays are named one by one before only the count is given.
const REFUSED_SHOWN: usize = 10;

fn run_report(args: ReportArgs) -> Result<(), String> {
    let ReportArgs {
        rays,
        max_rays,
        seed,
        out,
        families,
        docs,
        data,
        export,
        shard,
        samples,
    } = args;
    let job = command::ReportJob {
        rays,
        max_rays,
        seed,
        out,
        families,
        docs,
        data,
        export,
        shard,
        samples,
    };
    command::report_job(&job, &SAY)
}

fn run_diff(args: &DiffArgs) -> Result<(), String> {
    let DiffArgs {
        scene: path,
        rays,
        res,
        ulps,
        output,
        shard,
        tally: tally_out,
        max_pixels,
    } = args;
    let (rays, res, ulps, shard) = (rays.as_deref(), *res, *ulps, *shard);
    let (output, tally_out) = (output.as_deref(), tally_out.as_deref());
    let (scene, _) = load(Some(path))?;
    let rays = ulpray::verify::diff::rays_for(&scene, rays, res, *max_pixels)?;
    let count = rays.len();
    let range = shard.unwrap_or(Shard::ALL).range(count);
    let mut run =
        ulpray::verify::diff::diff(&scene, &rays[range], ulps, shard.map(|s| (s, count)))?;
    run.tally.rays_file = shard.map(|_| ulpray::shard::rays_fingerprint(&rays));
    for (id, name, why) in &run.embree_unsupported {
        eprintln!("{}", ulpray::embree::unsupported_note(*id, name, why));
    }
    print!("{}", run.tally.table());
    println!("time: {:.1} s", run.seconds);
    if let Some(p) = tally_out {
        std::fs::write(p, run.tally.to_csv())
            .map_err(|e| format!("cannot write '{}': {e}", p.display()))?;
    }
    scene.check_refinements()?;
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
