//! `grains accuracy`: the accuracy study (`study::accuracy`) from the command line —
//! the case list from the arguments, the cases run by the study runner with the
//! sweep's progress display, then the table (printed and as `accuracy.csv`), the
//! recommendation it supports and the Pareto figure; `--merge DIR` joins the shards of
//! a study from its folder alone. Every argument is checked, and the output folder
//! claimed, before the first case starts.

use super::scene_args::cap_phases;
use super::sweep::RunnerArgs;
use super::{CliError, count_arg, positive_arg};
use crate::render::plot;
use crate::scene::Scene;
use crate::shape::{Family, Shape};
use crate::study::accuracy::{self, ALL_LADDERS, AccuracyPlan, Ladder, ShapeSpec};
use crate::study::runner::{self, CaseStatus, Manifest};
use clap::Args;
use std::path::{Path, PathBuf};

/// Arguments of `grains accuracy`.
#[derive(Debug, Args)]
pub struct AccuracyArgs {
    /// A built-in scene (compaction then shear; default biaxial)
    #[arg(value_name = "SCENE", conflicts_with = "scene_file")]
    pub scene: Option<String>,
    /// A scene file (TOML) instead of a built-in scene
    #[arg(long = "scene", value_name = "FILE")]
    pub scene_file: Option<PathBuf>,
    /// Particles per case (default: the scene's)
    #[arg(short = 'n', long = "particles", value_parser = count_arg)]
    pub n: Option<usize>,
    /// Shapes, comma-separated: disk, or a family letter and η as A:0.3 (default: the
    /// scene's)
    #[arg(long, value_delimiter = ',', value_parser = shape_arg)]
    pub shapes: Vec<ShapeSpec>,
    /// Seeds, comma-separated: one packing each, shared by every setting
    #[arg(long, value_delimiter = ',', default_value = "1,2,3", value_parser = super::seed_arg)]
    pub seeds: Vec<u64>,
    /// Ladders, comma-separated: cd-tolerance, cd-dt, cd-cap, md-stiffness, md-dt (the
    /// default: these five), and on request cd-relaxation (ω of the sweeps),
    /// cd-correction (overlaps corrected on the positions against the velocities) and
    /// cd-nncg (conjugate steps after the sweeps against plain sweeps)
    #[arg(long, value_delimiter = ',', value_parser = ladder_arg)]
    pub ladders: Vec<Ladder>,
    /// Sweep cap of CD's references (the tightest tolerance and time step), so that
    /// fewer than 5 % of their steps stop at it
    #[arg(long, default_value_t = 20_000, value_parser = clap::value_parser!(u32).range(1..=10_000_000))]
    pub reference_cap: u32,
    /// Final vertical strain of the shear, instead of the scene's
    #[arg(long, value_parser = positive_arg)]
    pub strain: Option<f64>,
    /// Longest simulated time of each phase of a case (t0): a phase that has not ended
    /// by then (a compaction that never settles under a loose setting) is cut, and the
    /// case is flagged as cut short
    #[arg(long, default_value_t = 1000.0, value_parser = positive_arg)]
    pub max_time: f64,
    /// How the cases run: jobs, shard or case, sampling
    #[command(flatten)]
    pub runner: RunnerArgs,
    /// Join the shards of the study in DIR and write its table and figure (no other
    /// argument needed)
    #[arg(long, value_name = "DIR")]
    pub merge: Option<PathBuf>,
    /// Output folder (created; must be empty or hold this same study)
    #[arg(long, default_value = "accuracy")]
    pub out: PathBuf,
}

/// clap value parser for a shape: `disk`, or `A:0.3` (family letter or name, η).
fn shape_arg(s: &str) -> Result<ShapeSpec, String> {
    let (f, eta) = match s.split_once(':') {
        Some((f, e)) => (f, Some(e)),
        None => (s, None),
    };
    let family: Family = f.parse().map_err(|e| format!("{e}"))?;
    let eta = match (family, eta) {
        (Family::Disk, None) => 0.0,
        (_, Some(e)) => crate::shape::parse_eta(e).map_err(|e| e.to_string())?,
        (_, None) => {
            return Err(format!(
                "'{s}': give the η of {} as {}:η ({})",
                family.name(),
                family.letter(),
                family.eta_range_text()
            ));
        }
    };
    if !family.accepts(eta) {
        return Err(format!(
            "'{s}': η = {eta} is not valid for {}: {}",
            family.name(),
            family.eta_range_text()
        ));
    }
    Shape::new(family, eta, 1.0).map_err(|e| e.to_string())?;
    Ok((family, eta))
}

fn ladder_arg(s: &str) -> Result<Ladder, String> {
    Ladder::parse(s).ok_or_else(|| {
        format!(
            "'{s}' is not a ladder: give {}",
            accuracy::LADDERS.map(|l| l.key()).join(", ")
        )
    })
}

/// The plan the arguments describe.
fn plan(a: &AccuracyArgs) -> Result<AccuracyPlan, CliError> {
    let mut base = match (&a.scene_file, &a.scene) {
        (Some(p), _) => Scene::from_file(p)?,
        (None, Some(name)) => Scene::builtin(name)?,
        (None, None) => Scene::builtin("biaxial")?,
    };
    if !base
        .phases
        .iter()
        .any(|p| matches!(p.kind, crate::sim::PhaseKind::Shear { .. }))
    {
        return Err(CliError::Usage(format!(
            "scene '{}' has no shear phase: the study compares sin φ*, so its scene must compact then shear",
            base.name
        )));
    }
    cap_phases(&mut base, a.strain, None, None)?;
    if let Some(n) = a.n {
        base.n = n;
    }
    let mut seeds = a.seeds.clone();
    seeds.sort_unstable();
    seeds.dedup();
    if seeds.is_empty() {
        return Err(CliError::Usage("--seeds: give at least one seed".into()));
    }
    let mut shapes = a.shapes.clone();
    if shapes.is_empty() {
        shapes.push((base.family, base.eta));
    }
    shapes.dedup();
    let mut ladders = if a.ladders.is_empty() {
        ALL_LADDERS.to_vec()
    } else {
        a.ladders.clone()
    };
    ladders.sort_by_key(|l| accuracy::LADDERS.iter().position(|m| m == l));
    ladders.dedup();
    Ok(AccuracyPlan {
        base,
        shapes,
        seeds,
        ladders,
        reference_cap: a.reference_cap,
        tolerance_fallback: true,
        check_fractions: vec![0.1, 0.5, 0.9],
        max_time: a.max_time,
    })
}

/// The manifest's record of the arguments: all a merge needs to rebuild the plan.
fn args_json(a: &AccuracyArgs, p: &AccuracyPlan) -> serde_json::Value {
    serde_json::json!({
        "base": p.base.to_toml(),
        "shapes": p.shapes.iter().map(|(f, e)| (f.letter(), e)).collect::<Vec<_>>(),
        "seeds": p.seeds,
        "ladders": p.ladders.iter().map(|l| l.key()).collect::<Vec<_>>(),
        "reference_cap": p.reference_cap,
        "tolerance_fallback": p.tolerance_fallback,
        "check_fractions": p.check_fractions,
        "max_time": p.max_time,
        "sample_every": a.runner.sample_every,
    })
}

/// The plan a study folder's manifest records.
fn plan_of(manifest: &Manifest, path: &Path) -> Result<AccuracyPlan, CliError> {
    let bad = |why: &str| {
        CliError::Usage(format!(
            "'{}' is not an accuracy study's manifest: {why}",
            path.display()
        ))
    };
    let a = &manifest.args;
    let base = a["base"].as_str().ok_or_else(|| bad("no base scene"))?;
    let base = Scene::from_toml(base, "manifest base scene")?;
    let shapes = list(&a["shapes"], |s| {
        let f: Family = s[0].as_str().unwrap_or("").parse().ok()?;
        Some((f, s[1].as_f64()?))
    })
    .ok_or_else(|| bad("no shapes"))?
    .ok_or_else(|| bad("a shape is not (family, η)"))?;
    let seeds = list(&a["seeds"], serde_json::Value::as_u64)
        .ok_or_else(|| bad("no seeds"))?
        .ok_or_else(|| bad("a seed is not a whole number"))?;
    let ladders = list(&a["ladders"], |s| Ladder::parse(s.as_str()?))
        .ok_or_else(|| bad("no ladders"))?
        .ok_or_else(|| bad("an unknown ladder"))?;
    let check_fractions = list(&a["check_fractions"], serde_json::Value::as_f64)
        .ok_or_else(|| bad("no check strains"))?
        .ok_or_else(|| bad("a check strain is not a number"))?;
    Ok(AccuracyPlan {
        base,
        shapes,
        seeds,
        ladders,
        reference_cap: a["reference_cap"]
            .as_u64()
            .ok_or_else(|| bad("no reference cap"))? as u32,
        // A study planned before the fallback reference ran the tightest only.
        tolerance_fallback: a["tolerance_fallback"].as_bool().unwrap_or(false),
        check_fractions,
        // A study recorded before phases were cut in time has no cut.
        max_time: a["max_time"].as_f64().unwrap_or(f64::INFINITY),
    })
}

/// A manifest's array read item by item: `None` if `v` is not an array, `Some(None)`
/// if an item does not read.
fn list<T>(
    v: &serde_json::Value,
    item: impl Fn(&serde_json::Value) -> Option<T>,
) -> Option<Option<Vec<T>>> {
    Some(v.as_array()?.iter().map(item).collect())
}

/// Runs `grains accuracy`.
pub fn run(a: AccuracyArgs) -> Result<(), CliError> {
    if let Some(dir) = &a.merge {
        let manifest = runner::read_manifest(dir)?;
        if manifest.kind != "accuracy" {
            return Err(CliError::Usage(format!(
                "'{}' holds a {} study, not an accuracy study",
                dir.display(),
                manifest.kind
            )));
        }
        let path = runner::manifest_path(dir);
        let plan = plan_of(&manifest, &path)?;
        let layout = plan.layout().map_err(CliError::Usage)?;
        let mut expected = Manifest::new("accuracy", manifest.args.clone(), &layout.cases);
        for (c, m) in expected.cases.iter_mut().zip(&layout.cases) {
            c.hash = m.hash_for(&manifest.version);
        }
        expected.version = manifest.version.clone();
        if expected != manifest {
            return Err(CliError::Usage(format!(
                "'{}': its case list is not the one its arguments give",
                path.display()
            )));
        }
        return finish(dir, &plan, &layout, &manifest.version);
    }
    let plan = plan(&a)?;
    let layout = plan.layout().map_err(CliError::Usage)?;
    a.runner.check_case(layout.cases.len(), "study")?;
    let manifest = Manifest::new("accuracy", args_json(&a, &plan), &layout.cases);
    runner::claim(&a.out, &manifest)?;
    for e in layout.entries.iter().filter(|e| e.refused.is_some()) {
        eprintln!(
            "note: {} {} = {} for {} seed {} is refused: {}",
            e.ladder.label(),
            if e.reference { "(reference)" } else { "" },
            e.ladder.show(e.value),
            accuracy::shape_name(plan.shapes[e.shape]),
            e.seed,
            e.refused.as_deref().unwrap_or("")
        );
    }
    let report = a.runner.run("accuracy", &a.out, &layout.cases)?;
    eprintln!(
        "accuracy: ran {}, {} already done",
        report.ran.len(),
        report.skipped
    );
    if let Some(done) = a.runner.shard_done("accuracy", &a.out, &report) {
        return done;
    }
    finish(&a.out, &plan, &layout, runner::VERSION)
}

/// Reads every case, writes `accuracy.csv`, `accuracy.txt` (the table and the
/// recommendation) and `pareto.png`, and prints the table.
fn finish(
    out: &Path,
    plan: &AccuracyPlan,
    layout: &accuracy::Layout,
    version: &str,
) -> Result<(), CliError> {
    let done = runner::collect(out, &layout.cases, version)?;
    let summaries: Vec<serde_json::Value> = done.iter().map(|(_, s)| s.clone()).collect();
    let rows = accuracy::table(plan, layout, &summaries);
    runner::write_atomically(&out.join("accuracy.csv"), &accuracy::csv(&rows))?;
    let head = format!(
        "{}, N = {}, {} seed{}",
        plan.base.name,
        plan.base.n,
        plan.seeds.len(),
        if plan.seeds.len() == 1 { "" } else { "s" }
    );
    let mut text = format!("{head}\n{}\n", accuracy::text_table(&rows));
    let unused = if rows.iter().any(|r| r.reference && !r.reference_used) {
        " (ref) the ladder's other candidate reference, not used (the tightest is, unless 5 % or more of its steps stopped at the cap);"
    } else {
        ""
    };
    text.push_str(&format!("(* the scene's setting; ref the ladder's reference, CD with the sweep cap raised;{unused} s/ε/1k: shear wall seconds per unit strain per 1 000 particles; impulses: ‖p − p*‖/‖p*‖ of checked steps against a converged solve)\n\n"));
    for line in accuracy::recommendation(&rows) {
        text.push_str(&line);
        text.push('\n');
    }
    runner::write_atomically(&out.join("accuracy.txt"), &text)?;
    print!("{text}");
    let png = out.join("pareto.png");
    plot::write_png(&accuracy::pareto_figure(&rows, &head), 1600, 1000, &png)
        .map_err(CliError::Figure)?;
    println!("accuracy.csv: {}", out.join("accuracy.csv").display());
    println!("figure: {}", png.display());
    let capped: Vec<String> = layout
        .cases
        .iter()
        .zip(&done)
        .filter(|(_, (m, _))| m.status == CaseStatus::Capped)
        .map(|(c, _)| c.folder())
        .collect();
    if capped.is_empty() {
        Ok(())
    } else {
        Err(CliError::Capped(capped))
    }
}
