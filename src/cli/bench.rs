//! `grains bench`: what a step costs on standard states (compacted packings of 1 000 and
//! 5 000 disks, hexagons C and trimers A at η = 0.3; at rest, with and without friction,
//! and in biaxial shear), or on a packing read from a file in the peers' plain-text
//! format, with CD on one thread and on all, and MD. It prints a table, or with
//! `--json` the figures as JSON with the headline keys the speed goals are stated in.
//!
//! The states are built once (the first run compacts them: minutes) and cached in
//! `--cache DIR`; the library's `bench` module says how they are made and measured.

use super::CliError;
use crate::bench::{self, CdFigures, MdFigures, SITUATIONS, STANDARD, State};
use crate::effect::Effects;
use crate::shape::Family;
use clap::Args;
use serde_json::json;
use std::path::PathBuf;

/// Options of `grains bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Print the figures as JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Time on this packing of disks instead of the standard states: first line
    /// `N Lx phi Ly`, then `x y r` per disk (rescaled to ⟨d⟩ = 1, timed on its own
    /// contacts, without compaction).
    #[arg(long, value_name = "FILE", conflicts_with = "states")]
    pub packing: Option<PathBuf>,
    /// Only these standard states, comma-separated (disk-1000, disk-5000, C0.3-1000,
    /// A0.3-1000).
    #[arg(long, value_name = "LIST", value_delimiter = ',')]
    pub states: Vec<String>,
    /// Where the compacted states are cached (default: the user's cache folder,
    /// `$XDG_CACHE_HOME/grains/bench` or `~/.cache/grains/bench`).
    #[arg(long, value_name = "DIR")]
    pub cache: Option<PathBuf>,
    /// MD's normal stiffness kn / p0 for the MD rows (default: MD's default, 1e5); a
    /// packing file made at another stiffness wants its own (the shared peer packings:
    /// 1e3), or its overlaps push it apart.
    #[arg(long, value_name = "K", value_parser = super::positive_arg)]
    pub stiffness: Option<f64>,
    /// CD: the largest ω of the sweeps' adaptive over-relaxation for the CD rows
    /// (1 ≤ ω < 2; default 1, none), to measure what it saves.
    #[arg(long, value_name = "W", value_parser = super::positive_arg)]
    pub relaxation: Option<f64>,
    /// CD: a conjugate-gradient step after each sweep for the CD rows (NNCG), to
    /// measure what it saves.
    #[arg(long)]
    pub nncg: bool,
    /// CD steps timed per repeat (three repeats from the same start, median).
    #[arg(long, value_name = "K", default_value_t = 30, value_parser = clap::value_parser!(u32).range(1..=10_000))]
    pub steps: u32,
}

/// What builds (or reads) the three states of one packing.
type Builder = Box<dyn FnOnce() -> Result<[State; 3], CliError>>;

/// One measured row: a state, a situation, a method and its figures.
struct Row {
    state: String,
    situation: &'static str,
    n: usize,
    cd: Vec<CdFigures>,
    md: Vec<MdFigures>,
}

/// Runs `grains bench`; `threads` is the global `--threads` (default: every core).
pub fn run(a: BenchArgs, threads: Option<usize>) -> Result<(), CliError> {
    let all =
        threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let counts: Vec<usize> = if all > 1 { vec![1, all] } else { vec![1] };
    let cache = a.cache.clone().unwrap_or_else(bench::default_cache);
    let mut md_params = crate::solver::md::MdParams::default();
    if let Some(k) = a.stiffness {
        crate::limits::MD_STIFFNESS
            .check(k)
            .map_err(|e| super::out_of_range("--stiffness", e))?;
        md_params.stiffness_ratio = k;
    }
    let mut cd_params = bench::cd_params();
    if let Some(w) = a.relaxation {
        crate::limits::CD_RELAXATION
            .check(w)
            .map_err(|e| super::out_of_range("--relaxation", e))?;
        cd_params.relaxation = w;
    }
    cd_params.nncg = a.nncg;
    if cache.exists() && !cache.is_dir() {
        return Err(CliError::Usage(format!(
            "--cache '{}' is not allowed: it is a file; give a folder (made if missing)",
            cache.display()
        )));
    }
    // Everything the command line says is checked before the long work.
    let mut todo: Vec<(String, Builder)> = Vec::new();
    if let Some(file) = &a.packing {
        let p = crate::peers::read(file)?;
        let key = format!("{:016x}", p.fingerprint());
        let name = file
            .file_stem()
            .map_or("packing".into(), |s| s.to_string_lossy().into_owned());
        let cache = cache.clone();
        todo.push((
            name,
            Box::new(move || Ok(bench::states_from(p.world(1), &cache, &key))),
        ));
    } else {
        let names: Vec<String> = STANDARD
            .iter()
            .map(|&(f, e, n)| bench::standard_name(f, e, n))
            .collect();
        for s in &a.states {
            if !names.contains(s) {
                return Err(CliError::Usage(format!(
                    "--states {s} is not allowed: the standard states are {}",
                    names.join(", ")
                )));
            }
        }
        for (&(family, eta, n), name) in STANDARD.iter().zip(names) {
            if !a.states.is_empty() && !a.states.contains(&name) {
                continue;
            }
            let cache = cache.clone();
            todo.push((
                name,
                Box::new(move || {
                    bench::standard_states(family, eta, n, &cache, &mut |l| eprintln!("bench: {l}"))
                        .map_err(|e| CliError::Usage(e.to_string()))
                }),
            ));
        }
    }
    eprintln!(
        "bench: states cached in '{}' (the first run compacts them: minutes)",
        cache.display()
    );
    let mut rows = Vec::new();
    for (name, build) in todo {
        let states = build()?;
        for (state, situation) in states.iter().zip(SITUATIONS) {
            let effects: Effects = if situation == "rest-frictionless" {
                bench::frictionless()
            } else {
                bench::frictional()
            };
            let n = state.0.bodies.len();
            let cd: Vec<CdFigures> = counts
                .iter()
                .map(|&t| {
                    let f = bench::cd_figures(state, &effects, cd_params, t, a.steps as usize, 3);
                    eprintln!(
                        "bench: {name} {situation} CD {t} thread(s): {:.0} points, {:.1} sweeps/step ({:.0} % at the cap), {:.2} ms/step, {:.1} ns per point and sweep",
                        f.contact_points,
                        f.sweeps_per_step,
                        100.0 * f.cap_share,
                        f.ms_per_step,
                        f.ns_per_contact_sweep
                    );
                    f
                })
                .collect();
            // MD runs with friction: at rest and in shear.
            let md: Vec<MdFigures> = if situation == "rest-frictionless" {
                Vec::new()
            } else {
                let steps = (2e6 / n as f64).clamp(50.0, 5000.0) as usize;
                counts
                    .iter()
                    .map(|&t| {
                        let f = bench::md_figures(state, md_params, t, steps, 3)
                            .map_err(|e| CliError::Usage(e.to_string()))?;
                        eprintln!(
                            "bench: {name} {situation} MD {t} thread(s): {} points, {:.1} ns per particle-step, {:.3} ms/step",
                            f.contact_points, f.ns_per_particle_step, f.ms_per_step
                        );
                        Ok(f)
                    })
                    .collect::<Result<_, CliError>>()?
            };
            rows.push(Row {
                state: name.clone(),
                situation,
                n,
                cd,
                md,
            });
        }
    }
    if a.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&to_json(&rows, all, &cache))?
        );
    } else {
        print!("{}", table(&rows));
    }
    Ok(())
}

/// The row of `state` in `situation`, if measured.
fn find<'a>(rows: &'a [Row], state: &str, situation: &str) -> Option<&'a Row> {
    rows.iter()
        .find(|r| r.state == state && r.situation == situation)
}

/// The JSON document: every row, and the headline keys (null when their state was not
/// measured).
fn to_json(rows: &[Row], all: usize, cache: &std::path::Path) -> serde_json::Value {
    let disks = |n| bench::standard_name(Family::Disk, 0.0, n);
    let one = |r: &Row| r.cd.first().cloned();
    let last = |r: &Row| r.cd.last().cloned();
    let sweep = find(rows, &disks(5000), "shear-friction").and_then(one);
    let md = find(rows, &disks(5000), "rest-friction").and_then(|r| r.md.first().cloned());
    let shear = find(rows, &disks(1000), "shear-friction").and_then(last);
    json!({
        "version": env!("CARGO_PKG_VERSION"),
        "threads": all,
        "cache": cache.display().to_string(),
        "cd_ns_per_contact_sweep": sweep.map(|f| f.ns_per_contact_sweep),
        "md_ns_per_particle_step": md.map(|f| f.ns_per_particle_step),
        "cd_sweeps_per_shear_step": shear.as_ref().map(|f| f.sweeps_per_step),
        "cd_ms_per_shear_step": shear.map(|f| f.ms_per_step),
        "rows": rows.iter().map(|r| json!({
            "state": r.state,
            "situation": r.situation,
            "n": r.n,
            "cd": r.cd,
            "md": r.md,
        })).collect::<Vec<_>>(),
    })
}

/// The figures as a plain table.
fn table(rows: &[Row]) -> String {
    let mut t = format!(
        "{:<22} {:<18} {:>6} {:>3} {:>8} {:>9} {:>6} {:>9} {:>12}\n",
        "state", "situation", "method", "thr", "points", "sweeps", "cap %", "ms/step", "ns/unit"
    );
    for r in rows {
        for f in &r.cd {
            t.push_str(&format!(
                "{:<22} {:<18} {:>6} {:>3} {:>8.0} {:>9.1} {:>6.1} {:>9.3} {:>12.1}\n",
                r.state,
                r.situation,
                "CD",
                f.threads,
                f.contact_points,
                f.sweeps_per_step,
                100.0 * f.cap_share,
                f.ms_per_step,
                f.ns_per_contact_sweep
            ));
        }
        for f in &r.md {
            t.push_str(&format!(
                "{:<22} {:<18} {:>6} {:>3} {:>8} {:>9} {:>6} {:>9.3} {:>12.1}\n",
                r.state,
                r.situation,
                "MD",
                f.threads,
                f.contact_points,
                "-",
                "-",
                f.ms_per_step,
                f.ns_per_particle_step
            ));
        }
    }
    t.push_str("(ns/unit: CD per contact point and sweep, MD per particle-step; wall clock, medians of 3 repeats)\n");
    t.push_str(&domains_lines(rows));
    t
}

/// For each CD state: its spatial domains and interfaces (rows by phase of a sweep)
/// and the bound they put on a sweep's speed-up on more threads.
fn domains_lines(rows: &[Row]) -> String {
    let mut t = String::new();
    for r in rows {
        let Some(f) = r.cd.first() else { continue };
        let Some((leaves, interfaces)) = f.phase_rows.split_first() else {
            continue;
        };
        let (lo, hi) = (
            leaves.iter().min().copied().unwrap_or(0),
            leaves.iter().max().copied().unwrap_or(0),
        );
        let levels: Vec<String> = interfaces
            .iter()
            .map(|g| g.iter().sum::<usize>().to_string())
            .collect();
        let bound: Vec<String> = f
            .sweep_speedup_bound
            .iter()
            .map(|b| format!("{} {:.2}", b.threads, b.speedup))
            .collect();
        t.push_str(&format!(
            "{} {}: {} domains of {lo}–{hi} rows, interfaces {} rows (up to the root); a sweep's speed-up on threads, bound by these work counts: {}\n",
            r.state,
            r.situation,
            leaves.len(),
            levels.join(" + "),
            bound.join(", ")
        ));
    }
    t
}
