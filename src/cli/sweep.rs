//! `grains sweep`: the η sweep (`study::sweep`) from the command line — the case list
//! from the arguments, the cases run by the study runner with a progress display, then
//! `sweep.csv`, the figures and the fits; `--merge DIR` joins the shards of a sweep from
//! the folder's manifest alone. Every argument is checked, and the output folder
//! claimed, before the first case starts.

use super::scene_args::{cap_phases, method_arg};
use super::{CliError, count_arg, family_arg, positive_arg};
use crate::scene::{Method, Scene};
use crate::shape::Family;
use crate::sim::MethodKind;
use crate::study::runner::{self, Manifest, Progress, StudyCase, StudyError};
use crate::study::sweep::{self, Row, SweepPlan};
use crate::study::sweep_figures;
use clap::Args;
use std::path::{Path, PathBuf};

/// Arguments of `grains sweep`.
#[derive(Debug, Args)]
pub struct SweepArgs {
    /// Families, comma-separated: disk, A|trimer, B, C, D (default: all five)
    #[arg(long, value_delimiter = ',', value_parser = family_arg)]
    pub families: Vec<Family>,
    /// The η grid: start:stop:step (inclusive) or a comma list (eta0 allowed); a point
    /// 0 stands for η0 in families that start there; points outside a family's range
    /// are skipped with a note
    #[arg(long, default_value = "0:0.5:0.1", allow_hyphen_values = true)]
    pub eta: String,
    /// Particles per case (default: the scene's)
    #[arg(short = 'n', long = "particles", value_parser = count_arg)]
    pub n: Option<usize>,
    /// Seeds, comma-separated: each seed is one reference disk packing shared by every
    /// family and η
    #[arg(long, value_delimiter = ',', default_value = "1", value_parser = super::seed_arg)]
    pub seeds: Vec<u64>,
    /// Method of every case: cd or md (default: the scene's)
    #[arg(long, value_parser = method_arg)]
    pub method: Option<MethodKind>,
    /// Families also run with MD (comma-separated), when the method is CD
    #[arg(long, value_delimiter = ',', value_parser = family_arg)]
    pub md_families: Vec<Family>,
    /// A scene file (compaction then shear) instead of the built-in `biaxial`
    #[arg(long = "scene", value_name = "FILE")]
    pub scene_file: Option<PathBuf>,
    /// Final vertical strain of the shear, instead of the scene's
    #[arg(long, value_parser = positive_arg)]
    pub strain: Option<f64>,
    /// CD: NLGS tolerance instead of the scene's, a number in (0, 1)
    #[arg(long, value_parser = positive_arg)]
    pub tolerance: Option<f64>,
    /// How the cases run: jobs, shard or case, sampling
    #[command(flatten)]
    pub runner: RunnerArgs,
    /// Join the shards of the sweep in DIR: check every case, name the missing ones,
    /// write sweep.csv and the figures (no other argument needed)
    #[arg(long, value_name = "DIR")]
    pub merge: Option<PathBuf>,
    /// Output folder (created; must be empty or hold this same sweep)
    #[arg(long, default_value = "sweep")]
    pub out: PathBuf,
}

/// The study runner's arguments, the same for `grains sweep` and `grains accuracy`:
/// how many cases at once, which of them (a shard, one case), how often to sample.
/// The command that flattens them has a `--merge`, which excludes a shard or a case.
#[derive(Debug, Args)]
pub struct RunnerArgs {
    /// Cases run at once, each on one thread (default: one per core)
    #[arg(long, value_parser = jobs_arg)]
    pub jobs: Option<usize>,
    /// Run only the cases whose id ≡ k − 1 (mod n), for a job array: k/n
    #[arg(long, value_parser = shard_arg, conflicts_with = "merge")]
    pub shard: Option<(usize, usize)>,
    /// Run only the case with this id (see the ids in manifest.json)
    #[arg(long = "case", value_name = "I", conflicts_with = "merge")]
    pub case: Option<usize>,
    /// Sample the gauges every K steps in each case's metrics.csv
    #[arg(long, default_value_t = 50, value_parser = clap::value_parser!(u64).range(1..))]
    pub sample_every: u64,
}

impl RunnerArgs {
    /// Refuses a `--case` beyond the `count` cases of this `study` (named for people).
    pub(super) fn check_case(&self, count: usize, study: &str) -> Result<(), CliError> {
        match self.case {
            Some(i) if i >= count => Err(CliError::Usage(format!(
                "--case {i}: this {study} has cases 0 to {}",
                count.saturating_sub(1)
            ))),
            _ => Ok(()),
        }
    }

    /// Runs this run's share of `cases` (all, its shard or its case) into `out`, with the
    /// progress display, after a line saying what it runs; `kind` names the command.
    pub(super) fn run(
        &self,
        kind: &str,
        out: &Path,
        cases: &[StudyCase],
    ) -> Result<runner::RunReport, CliError> {
        let mine = runner::select(cases, self.shard, self.case);
        let jobs = self
            .jobs
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
        eprintln!(
            "{kind}: {} cases ({} in this run), {jobs} at a time, into '{}'",
            cases.len(),
            mine.len(),
            out.display()
        );
        Ok(runner::run(
            out,
            &mine,
            jobs,
            self.sample_every,
            &show_progress,
        )?)
    }

    /// For a shard or a single case, the end of the run: how to join the shards, and
    /// exit 3 if a case was capped. `None` when every case ran here (then the study is
    /// finished by its command).
    pub(super) fn shard_done(
        &self,
        kind: &str,
        out: &Path,
        report: &runner::RunReport,
    ) -> Option<Result<(), CliError>> {
        if self.shard.is_none() && self.case.is_none() {
            return None;
        }
        eprintln!(
            "{kind}: this run's cases are done; when every shard is, join them with `grains {kind} --merge {}`",
            out.display()
        );
        Some(if report.capped.is_empty() {
            Ok(())
        } else {
            Err(CliError::Capped(report.capped.clone()))
        })
    }
}

pub(super) fn jobs_arg(s: &str) -> Result<usize, String> {
    match s.trim().parse::<usize>() {
        Ok(n) if (1..=1024).contains(&n) => Ok(n),
        _ => Err(format!(
            "'{s}' is not a job count: give a whole number from 1 to 1024"
        )),
    }
}

pub(super) fn shard_arg(s: &str) -> Result<(usize, usize), String> {
    let bad = || format!("'{s}' is not a shard: give k/n with 1 ≤ k ≤ n (e.g. 3/8)");
    let (k, n) = s.split_once('/').ok_or_else(bad)?;
    let (k, n) = (
        k.trim().parse::<usize>().map_err(|_| bad())?,
        n.trim().parse::<usize>().map_err(|_| bad())?,
    );
    if k == 0 || n == 0 || k > n {
        return Err(bad());
    }
    Ok((k, n))
}

impl From<StudyError> for CliError {
    fn from(e: StudyError) -> CliError {
        CliError::Study(Box::new(e))
    }
}

/// The plan the arguments describe.
fn plan(a: &SweepArgs) -> Result<SweepPlan, CliError> {
    let mut base = match &a.scene_file {
        Some(p) => Scene::from_file(p)?,
        None => Scene::builtin("biaxial")?,
    };
    if !base
        .phases
        .iter()
        .any(|p| matches!(p.kind, crate::sim::PhaseKind::Shear { .. }))
    {
        return Err(CliError::Usage(format!(
            "scene '{}' has no shear phase: a sweep measures sin φ*, so its scene must compact then shear",
            base.name
        )));
    }
    cap_phases(&mut base, a.strain, None, None)?;
    let method = a.method.unwrap_or(match base.method {
        Method::Cd(_) => MethodKind::Cd,
        Method::Md(_) => MethodKind::Md,
    });
    if let Some(t) = a.tolerance {
        if t >= 1.0 {
            return Err(CliError::Usage(format!(
                "--tolerance {t} is not allowed: a number in (0, 1)"
            )));
        }
        if method == MethodKind::Md && a.md_families.is_empty() {
            return Err(CliError::Usage(
                "--tolerance applies to CD only (MD has no iterative solve): use --method cd"
                    .into(),
            ));
        }
        match &mut base.method {
            Method::Cd(p) => p.tolerance = t,
            Method::Md(_) => {
                base.method = Method::Cd(crate::solver::cd::CdParams {
                    tolerance: t,
                    ..Default::default()
                })
            }
        }
    }
    if !a.md_families.is_empty() && method == MethodKind::Md {
        return Err(CliError::Usage(
            "--md-families adds MD runs to a CD sweep: with --method md every case is MD already"
                .into(),
        ));
    }
    if let Some(f) = a
        .md_families
        .iter()
        .find(|f| !a.families.is_empty() && !a.families.contains(f))
    {
        return Err(CliError::Usage(format!(
            "--md-families {}: not among --families",
            f.letter()
        )));
    }
    let mut seeds = a.seeds.clone();
    seeds.dedup();
    if seeds.is_empty() {
        return Err(CliError::Usage("--seeds: give at least one seed".into()));
    }
    Ok(SweepPlan {
        n: a.n.unwrap_or(base.n),
        base,
        families: if a.families.is_empty() {
            Family::ALL.to_vec()
        } else {
            a.families.clone()
        },
        grid: sweep::parse_grid(&a.eta).map_err(CliError::Usage)?,
        seeds,
        method,
        md_families: a.md_families.clone(),
    })
}

/// The manifest's record of the arguments (not the shard, jobs or output folder, which
/// do not change the study; the sampling period does: sin φ* is a mean over samples).
fn args_json(a: &SweepArgs, p: &SweepPlan) -> serde_json::Value {
    serde_json::json!({
        "families": p.families.iter().map(|f| f.letter()).collect::<Vec<_>>(),
        "eta": p.grid,
        "n": p.n,
        "seeds": p.seeds,
        "method": p.method.name(),
        "md_families": p.md_families.iter().map(|f| f.letter()).collect::<Vec<_>>(),
        "scene": p.base.name,
        "strain": a.strain,
        "tolerance": a.tolerance,
        "sample_every": a.runner.sample_every,
    })
}

/// Runs `grains sweep`.
pub fn run(a: SweepArgs) -> Result<(), CliError> {
    if let Some(dir) = &a.merge {
        let manifest = runner::read_manifest(dir)?;
        if manifest.kind != "sweep" {
            return Err(CliError::Usage(format!(
                "'{}' holds a {} study, not a sweep",
                dir.display(),
                manifest.kind
            )));
        }
        let cases = manifest.study_cases(&runner::manifest_path(dir))?;
        return finish(dir, &cases, &manifest.version);
    }
    let plan = plan(&a)?;
    let (cases, notes) = plan.cases().map_err(CliError::Usage)?;
    a.runner.check_case(cases.len(), "sweep")?;
    let manifest = Manifest::new("sweep", args_json(&a, &plan), &cases);
    runner::claim(&a.out, &manifest)?;
    for n in &notes {
        eprintln!("note: {n}");
    }
    let report = a.runner.run("sweep", &a.out, &cases)?;
    eprintln!(
        "sweep: ran {}, {} already done{}",
        report.ran.len(),
        report.skipped,
        if report.capped.is_empty() {
            String::new()
        } else {
            format!(
                "; capped (a phase stopped at its step cap): {}",
                report.capped.join(", ")
            )
        }
    );
    if let Some(done) = a.runner.shard_done("sweep", &a.out, &report) {
        return done;
    }
    finish(&a.out, &cases, runner::VERSION)
}

/// The progress line: cases done / running / left and the time left.
pub(super) fn show_progress(p: &Progress) {
    let left = p.eta_seconds.map_or("estimating".to_string(), |s| {
        format!("about {} left", duration(s))
    });
    let last = p.finished.as_ref().map_or(String::new(), |(c, s)| {
        format!(" — {c} took {}", duration(*s))
    });
    eprintln!(
        "cases: {} done, {} running, {} left, {left}{last}",
        p.done, p.running, p.left
    );
}

fn duration(s: f64) -> String {
    if s < 10.0 {
        return format!("{:.1} s", s.max(0.0));
    }
    let s = s.round() as u64;
    match s {
        0..60 => format!("{s} s"),
        60..3600 => format!("{} min {} s", s / 60, s % 60),
        _ => format!("{} h {} min", s / 3600, s % 3600 / 60),
    }
}

/// Reads every case of the study in `out`, writes `sweep.csv`, the fits and the
/// figures, and prints where they are.
fn finish(out: &Path, cases: &[StudyCase], version: &str) -> Result<(), CliError> {
    let done = runner::collect(out, cases, version)?;
    let rows: Vec<Row> = cases
        .iter()
        .zip(&done)
        .map(|(c, (_, summary))| Row::of(c, summary.clone()))
        .collect();
    let csv_path = out.join("sweep.csv");
    runner::write_atomically(&csv_path, &sweep::csv(&rows))?;
    let n = cases.first().map_or(0, |c| c.scene.n);
    let mut seeds: Vec<u64> = cases.iter().map(|c| c.scene.seed).collect();
    seeds.sort_unstable();
    seeds.dedup();
    let capped: Vec<String> = cases
        .iter()
        .zip(&done)
        .filter(|(_, (m, _))| m.status == runner::CaseStatus::Capped)
        .map(|(c, _)| c.folder())
        .collect();
    // Capped cases are drawn like the others; the title says how many there are (the
    // table names them in `capped_phases`).
    let head = format!(
        "N = {n}, {} seed{}{}",
        seeds.len(),
        if seeds.len() == 1 { "" } else { "s" },
        match capped.len() {
            0 => String::new(),
            k => format!(
                " ({k} case{} capped, see sweep.csv)",
                if k == 1 { "" } else { "s" }
            ),
        }
    );
    let fits = sweep_figures::packing_fits(&rows);
    let mut fit_csv = String::from("family,eta_min,rho0,alpha,beta\n");
    for f in &fits {
        fit_csv.push_str(&format!(
            "{},{},{},{},{}\n",
            f.family.letter(),
            f.eta_min,
            f.rho0,
            f.alpha,
            f.beta
        ));
        println!(
            "packing law, {} ({}): ρ0 = {:.4} at η = {:.4}, α = {:.4}, β = {:.4}",
            f.family.name(),
            f.family.letter(),
            f.rho0,
            f.eta_min,
            f.alpha,
            f.beta
        );
    }
    runner::write_atomically(&out.join("packing_fit.csv"), &fit_csv)?;
    let pngs = sweep_figures::write_all(&rows, &head, out).map_err(CliError::Figure)?;
    println!("sweep.csv: {}", csv_path.display());
    for p in &pngs {
        println!("figure: {}", p.display());
    }
    if capped.is_empty() {
        Ok(())
    } else {
        Err(CliError::Capped(capped))
    }
}
