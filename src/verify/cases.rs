//! `ulpray judge --cases DIR --answers-dir DIR`: another program's answers
//! to a whole `report --export` folder, judged case by case by the exact
//! answer ([`super::judge::judge`]) and tabled per family and shape.
//!
//! The case folder holds `FAMILY/SHAPE-VARIANT.pbrt` and `.csv` (the rays);
//! the answers folder holds the program's `FAMILY/SHAPE-VARIANT.csv`, each in
//! `trace`'s output contract. A case without an answers file is listed as
//! not answered, not judged: a renderer without cones leaves the cones out.
//! This crate's own methods can be judged on the same cases beside it, on
//! the same columns, with their time measured in the same run.

use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::geometry::Ray;
use crate::method::Method;

use super::judge::{judge, read_answers_file, Answer, Answers, JudgeRun, Limits, Wrong};

/// One case judged for one program.
#[derive(Clone, Debug)]
pub struct CaseRun {
    /// The family (the case's folder).
    pub family: String,
    /// The case (its file's stem, `SHAPE-VARIANT`).
    pub case: String,
    /// Whose answers: the program's name, or a method's.
    pub program: String,
    /// The verdicts.
    pub run: JudgeRun,
    /// The case's rays, to write the wrong ones.
    pub rays: Vec<Ray>,
}

impl CaseRun {
    /// The kind of shape: the case's name before its variant.
    #[must_use]
    pub fn shape(&self) -> &str {
        self.case.rsplit_once('-').map_or(&self.case, |(s, _)| s)
    }
}

/// A case folder judged.
#[derive(Clone, Debug)]
pub struct Folder {
    /// Every case judged, for the program and then for each method.
    pub runs: Vec<CaseRun>,
    /// The cases without an answers file (`FAMILY/CASE`).
    pub unanswered: Vec<String>,
    /// The scenes' notes, each with its file.
    pub notes: Vec<String>,
    /// The program's name, as the table gives it.
    pub program: String,
}

/// What [`judge_cases`] is asked.
#[derive(Clone, Debug)]
pub struct CasesJob<'a> {
    /// The `report --export` folder.
    pub cases: &'a Path,
    /// The program's answers, laid out as the case folder.
    pub answers: &'a Path,
    /// The program's name in the table.
    pub program: &'a str,
    /// This crate's methods to judge beside it.
    pub methods: &'a [Method],
    /// The limits.
    pub limits: Limits,
}

/// The entries of `dir` that `keep` keeps, sorted by name.
fn sorted(dir: &Path, keep: impl Fn(&Path) -> bool) -> Result<Vec<PathBuf>, String> {
    let read =
        std::fs::read_dir(dir).map_err(|e| format!("cannot read '{}': {e}", dir.display()))?;
    let mut v = Vec::new();
    for e in read {
        let p = e
            .map_err(|e| format!("cannot read '{}': {e}", dir.display()))?
            .path();
        if keep(&p) {
            v.push(p);
        }
    }
    v.sort();
    Ok(v)
}

/// `method`'s answers to `rays` on `scene`, with only `columns` kept, and
/// its time: the fastest of three passes over the rays.
fn method_answers(
    scene: &crate::scene::Scene,
    rays: &[Ray],
    method: Method,
    columns: &[&'static str],
) -> Answers {
    let mut best = f64::INFINITY;
    let mut rows = Vec::new();
    for _ in 0..3 {
        let t = Instant::now();
        rows = rays
            .iter()
            .map(|r| scene.intersect(r, method).map(|(_, h)| h))
            .collect::<Vec<_>>();
        best = best.min(t.elapsed().as_secs_f64());
    }
    Answers {
        rows: rows
            .iter()
            .map(|h| Answer::of(h.as_ref()).only(columns))
            .collect(),
        lines: (0..rays.len()).collect(),
        name: method.name().to_string(),
        columns: columns.to_vec(),
        seconds: Some(best),
    }
}

/// Every case of `job.cases` that has answers in `job.answers`, judged;
/// then each of `job.methods` on it.
///
/// # Errors
/// A folder that cannot be read, a folder without a case, a case whose
/// scene, rays or answers fail (positioned), answers that do not fit their
/// rays, and an answers folder that answers no case.
pub fn judge_cases(job: &CasesJob<'_>) -> Result<Folder, String> {
    if let Some(m) = job.methods.iter().find(|m| m.name() == job.program) {
        return Err(format!(
            "the program is named '{}', as a method of --methods is: give --program another name",
            m.name()
        ));
    }
    if let Some((k, m)) = job
        .methods
        .iter()
        .enumerate()
        .find(|(k, m)| job.methods[..*k].contains(m))
    {
        return Err(format!(
            "--methods names {} twice (at {} and {})",
            m.name(),
            job.methods.iter().position(|x| x == m).unwrap_or(0) + 1,
            k + 1
        ));
    }
    if !job.answers.is_dir() {
        return Err(format!(
            "cannot read the answers folder '{}': not a folder",
            job.answers.display()
        ));
    }
    let mut folder = Folder {
        runs: Vec::new(),
        unanswered: Vec::new(),
        notes: Vec::new(),
        program: job.program.to_string(),
    };
    let families = sorted(job.cases, Path::is_dir)?;
    let mut cases = 0;
    for fdir in &families {
        let Some(family_os) = fdir.file_name() else {
            continue;
        };
        let family = family_os.to_string_lossy().into_owned();
        for scene_path in sorted(fdir, |p| p.extension().is_some_and(|e| e == "pbrt"))? {
            cases += 1;
            let case = scene_path
                .file_stem()
                .map_or_else(String::new, |f| f.to_string_lossy().into_owned());
            let answers_path = job.answers.join(family_os).join(
                scene_path
                    .with_extension("csv")
                    .file_name()
                    .unwrap_or_default(),
            );
            // a dangling link is there, and fails to read, as it should
            if answers_path.symlink_metadata().is_err() {
                folder.unanswered.push(format!("{family}/{case}"));
                continue;
            }
            let scene = crate::scene::parse_file(&scene_path).map_err(|e| e.to_string())?;
            folder.notes.extend(scene.notes.lines(&scene.files));
            let rays: Vec<Ray> = crate::trace::read_rays_file(&scene_path.with_extension("csv"))?
                .into_iter()
                .map(|(_, r)| r)
                .collect();
            let answers = read_answers_file(&answers_path)?;
            let run = judge(&scene, &rays, &answers, job.limits)?;
            let mut push = |program: &str, run: JudgeRun| {
                folder.runs.push(CaseRun {
                    family: family.clone(),
                    case: case.clone(),
                    program: program.to_string(),
                    run,
                    rays: rays.clone(),
                });
            };
            push(job.program, run);
            for &m in job.methods {
                let ours = method_answers(&scene, &rays, m, &answers.columns);
                push(m.name(), judge(&scene, &rays, &ours, job.limits)?);
            }
        }
    }
    if cases == 0 {
        return Err(format!(
            "{}: no case (a report --export folder holds FAMILY/SHAPE-VARIANT.pbrt and .csv)",
            job.cases.display()
        ));
    }
    if folder.runs.is_empty() {
        return Err(format!(
            "{}: answers no case of {} (each is FAMILY/SHAPE-VARIANT.csv, as the cases are laid out)",
            job.answers.display(),
            job.cases.display()
        ));
    }
    Ok(folder)
}

impl Folder {
    /// The program's rays with any disagreement, over every case.
    #[must_use]
    pub fn wrong_rays(&self) -> usize {
        self.runs
            .iter()
            .filter(|c| c.program == self.program)
            .map(|c| c.run.wrong_rays())
            .sum()
    }

    /// Runs pooled by (family, shape, program), in the folder's order, and
    /// by program alone at the end (family and shape "all").
    #[must_use]
    pub fn pooled(&self) -> Vec<(String, String, String, JudgeRun)> {
        let mut out: Vec<(String, String, String, JudgeRun)> = Vec::new();
        let mut all: Vec<(String, String, String, JudgeRun)> = Vec::new();
        for c in &self.runs {
            let key = (c.family.as_str(), c.shape(), c.program.as_str());
            match out
                .iter_mut()
                .find(|(f, s, p, _)| (f.as_str(), s.as_str(), p.as_str()) == key)
            {
                Some(e) => e.3.absorb(&c.run),
                None => out.push((
                    key.0.to_string(),
                    key.1.to_string(),
                    key.2.to_string(),
                    c.run.clone(),
                )),
            }
            match all.iter_mut().find(|e| e.2 == c.program) {
                Some(e) => e.3.absorb(&c.run),
                None => all.push(("all".into(), "all".into(), c.program.clone(), c.run.clone())),
            }
        }
        out.extend(all);
        out
    }

    /// The table `ulpray judge --cases` prints: per family, shape and
    /// program, the rays, the disagreements by kind (– where a column was
    /// not judged), `t`'s error in ulps and the time a ray where given.
    #[must_use]
    pub fn table(&self) -> String {
        let pooled = self.pooled();
        let limits = self.runs.first().map(|c| c.run.limits);
        let mut s = String::new();
        if let Some(l) = limits {
            s += &format!(
                "t and the point within {} ulps, the normal within {:e} rad (–: a column not judged; *: judged on only some of the pooled rays, where their answers gave it); t error in f32 ulps of the exact t over the hits on the exact shape; ns/ray: the program's own time\n",
                l.ulps, l.angle
            );
        }
        s += "| family | shape | answers | rays | undecided | exact hits |";
        for w in Wrong::ALL {
            s += &format!(" {} |", w.name());
        }
        s += " any | t median | t p99 | t max | ns/ray |\n|";
        s += &" --- |".repeat(3);
        s += &" ---: |".repeat(3 + Wrong::ALL.len() + 5);
        s += "\n";
        for (f, sh, p, r) in &pooled {
            s += &format!(
                "| {f} | {sh} | {p} | {} | {} | {} |",
                r.rays, r.undecided, r.exact_hits
            );
            for w in Wrong::ALL {
                let column = match w {
                    Wrong::FalseHit | Wrong::FalseMiss => None,
                    Wrong::Shape => Some("shape"),
                    Wrong::Prim => Some("prim"),
                    Wrong::T => Some("t"),
                    Wrong::P => Some("p"),
                    Wrong::N => Some("n"),
                };
                s += &match column {
                    Some(c) if !r.columns.contains(&c) => " – |".to_string(),
                    Some(c) if r.partial.contains(&c) => format!(" {}* |", r.counts[w as usize]),
                    _ => format!(" {} |", r.counts[w as usize]),
                };
            }
            let q = |x: f64| {
                r.t_quantile(x)
                    .map_or_else(|| "–".to_string(), |v| format!("{v:.2}"))
            };
            let ns = r.seconds.filter(|_| r.rays > 0).map_or_else(
                || "–".to_string(),
                |sec| format!("{:.0}", sec * 1e9 / r.rays as f64),
            );
            s += &format!(
                " {} | {} | {} | {} | {ns} |\n",
                r.wrong_rays(),
                q(0.5),
                q(0.99),
                q(1.0)
            );
        }
        if !self.unanswered.is_empty() {
            s += &format!(
                "not answered, not judged ({}): {}\n",
                self.unanswered.len(),
                self.unanswered.join(", ")
            );
        }
        s
    }

    /// The program's wrong rays, one RAYS.csv a case with any, as
    /// `DIR/FAMILY/CASE.csv`; how many files were written.
    ///
    /// # Errors
    /// A folder or file that cannot be written.
    pub fn write_wrong(&self, dir: &Path) -> Result<usize, String> {
        let mut files = 0;
        for c in self.runs.iter().filter(|c| c.program == self.program) {
            if c.run.wrong.is_empty() {
                continue;
            }
            let fdir = dir.join(&c.family);
            std::fs::create_dir_all(&fdir)
                .map_err(|e| format!("cannot create '{}': {e}", fdir.display()))?;
            let p = fdir.join(format!("{}.csv", c.case));
            let comment = format!(
                "the {} rays of {}/{} whose answers from {} disagree with the exact answer",
                c.run.wrong_rays(),
                c.family,
                c.case,
                self.program
            );
            let text = crate::trace::write_rays(&comment, c.run.wrong.iter().map(|&k| &c.rays[k]));
            std::fs::write(&p, text).map_err(|e| format!("cannot write '{}': {e}", p.display()))?;
            files += 1;
        }
        Ok(files)
    }
}
