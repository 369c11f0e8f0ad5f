//! `grains run`: a scene headless, phase after phase, with a progress bar on a terminal
//! (plain progress lines otherwise), a metrics time series as CSV with its plot
//! (`curves.png`: sin φ, M, Z and Zc, ρ against ε_q, or the compaction against the step),
//! and a summary, printed as text or JSON.
//!
//! The run itself is [`crate::study::run_case`] (which a sweep reuses); this file turns
//! the arguments into a scene and options, adds the progress bar as one more observer
//! of the run loop, and prints the [`Summary`].

use super::progress::Progress;
use super::scene_args::{SceneArgs, cap_phases};
use super::{CliError, positive_arg};
use crate::scene::{PhaseKind, Scene};
use crate::sim::PhaseName;
use crate::sim::run::Observer;
use crate::solver::StepReport;
use crate::study::{Case, CaseError, CaseOptions, Summary, run_case};
use clap::Args;
use std::ops::ControlFlow;
use std::path::PathBuf;

/// Arguments of `grains run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// The scene and its overrides.
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Override the final vertical strain of the shear.
    #[arg(long, value_parser = positive_arg)]
    pub strain: Option<f64>,
    /// Stop each phase after this many steps even if its end criterion is not met
    /// (default: the scene's cap). Frictionless compactions of non-disk shapes can
    /// creep at constant ρ for a long time; the summary lists the phases that were cut.
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    pub max_steps: Option<u64>,
    /// Stop each phase after this long (t0) even if its end criterion is not met
    /// (default: the scene's cap); the same duration for CD and MD, whatever the time
    /// step. The summary lists the phases that were cut (exit code 3).
    #[arg(long, value_name = "T", value_parser = positive_arg)]
    pub max_time: Option<f64>,
    /// Directory for `metrics.csv` and `curves.png`, the plot of the gauges against
    /// strain (created if missing).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Sample the gauges every K steps.
    #[arg(long, default_value_t = 50, value_parser = clap::value_parser!(u64).range(1..))]
    pub sample_every: u64,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
    /// Record the run as a session in this folder (must not exist or be empty): a
    /// frame every 500 steps and at each phase end, gauge rows every --sample-every
    /// steps; replay it with `grains replay DIR`.
    #[arg(long, value_name = "DIR")]
    pub record: Option<PathBuf>,
    /// With --record: a frame (the full state) every K steps.
    #[arg(long, value_name = "K", default_value_t = 500, requires = "record", value_parser = clap::value_parser!(u64).range(1..))]
    pub frame_every: u64,
    /// Overwrite output files that already exist (without it they are refused before
    /// any work starts).
    #[arg(long)]
    pub force: bool,
}

/// The built-in scene `grains run` and `grains snapshot` use when none is named.
pub const DEFAULT_SCENE: &str = "biaxial";

/// Applies the command-line overrides to a scene, re-validating what they touch.
pub fn scene_with_overrides(a: &RunArgs) -> Result<Scene, CliError> {
    let mut scene = a.scene.scene(DEFAULT_SCENE)?;
    cap_phases(&mut scene, a.strain, a.max_steps, a.max_time)?;
    Ok(scene)
}

/// Runs `grains run`.
pub fn run(a: RunArgs) -> Result<(), CliError> {
    let scene = scene_with_overrides(&a)?;
    if let Some(dir) = &a.out {
        super::output::folder("--out", dir, &["metrics.csv", "curves.png"], a.force)?;
    }
    let opts = CaseOptions {
        out: a.out.as_deref(),
        sample_every: a.sample_every,
        record: a.record.as_deref().map(|d| (d, a.frame_every)),
    };
    let mut progress = RunProgress::new(!a.json);
    let summary = run_case(&scene, &opts, &mut [&mut progress])?;
    drop(progress);
    if a.json {
        println!("{}", serde_json::to_string(&summary)?);
    } else {
        print_summary(&summary);
    }
    if !summary.capped_phases.is_empty() {
        return Err(CliError::RunCapped(
            summary
                .capped_phases
                .iter()
                .map(|p| p.name().to_string())
                .collect(),
        ));
    }
    Ok(())
}

/// The progress of `grains run`: a bar per phase (the shear's position is its strain,
/// the compaction spins), updated at each sample.
struct RunProgress {
    show: bool,
    /// The phase shown (index) and its progress.
    phase: Option<(usize, Progress)>,
}

impl RunProgress {
    fn new(show: bool) -> RunProgress {
        RunProgress { show, phase: None }
    }
}

impl Observer<Case, CaseError> for RunProgress {
    fn observe(&mut self, case: &mut Case, r: &StepReport) -> Result<ControlFlow<()>, CaseError> {
        let (index, count) = case.phase_number();
        let Some(active) = case.sim().phase().copied() else {
            return Ok(ControlFlow::Continue(()));
        };
        let name = PhaseName::of(active.kind);
        if self.phase.as_ref().is_none_or(|(i, _)| *i != index) {
            let shear = matches!(active.kind, PhaseKind::Shear { .. });
            let p = Progress::new(
                self.show,
                || {
                    if shear {
                        indicatif::ProgressBar::new(1000)
                    } else {
                        indicatif::ProgressBar::new_spinner()
                    }
                },
                "{spinner} {prefix} [{elapsed_precise}] {wide_bar} {msg}",
                indicatif::ProgressStyle::default_bar(),
                Some(format!("phase {name}")),
            );
            p.set_prefix(format!("phase {}/{count} {name}", index + 1));
            self.phase = Some((index, p));
        }
        if let (Some(s), Some((_, p))) = (case.sample(), self.phase.as_mut()) {
            let msg = format!(
                "step {}  ε_yy {:.4}  sin φ {:.3}  ρ {:.4}  Z {:.2}  it {}  res {:.1e}",
                s.step,
                s.strains.yy,
                s.gauges.sin_phi,
                s.gauges.packing_fraction,
                s.gauges.z,
                r.iterations,
                r.residual
            );
            let position = matches!(active.kind, PhaseKind::Shear { .. }).then(|| {
                (1000.0 * s.strains.yy / active.end.vertical_strain).clamp(0.0, 1000.0) as u64
            });
            p.show(msg, position);
        }
        if active.done
            && let Some((_, p)) = self.phase.as_mut()
        {
            p.finish();
        }
        Ok(ControlFlow::Continue(()))
    }
}

fn print_summary(s: &Summary) {
    let f = |v: Option<f64>| v.map(|x| format!("{x:.4}")).unwrap_or_else(|| "—".into());
    // A polygon has no η.
    let shape = if s.family == crate::shape::Family::Polygon.name() {
        s.family.to_string()
    } else {
        format!("{} η = {:.4}", s.family, s.eta)
    };
    println!(
        "scene {} — {shape}, N = {}, method {}",
        s.scene, s.n, s.method
    );
    println!(
        "  after compaction: ρ_iso = {}  Z = {}  Zc = {}",
        f(s.rho_iso),
        f(s.z_iso),
        f(s.zc_iso)
    );
    if let Some(c) = &s.isostatic {
        println!(
            "  isostatic count (frictionless): {} force-bearing contact points − {} flush cycles = {} independent constraints against {} degrees of freedom: {:.4}",
            c.contacts, c.flush_cycles, c.independent, c.dof, c.ratio
        );
        if c.sliders > 0 {
            println!(
                "  of the {} missing, {} are grains held between parallel faces, free to slide along them",
                c.dof.saturating_sub(c.independent),
                c.sliders
            );
        }
    }
    if s.sin_phi_star.is_some() {
        println!(
            "  shear: peak sin φ = {}  sin φ* = {}  M* = {}  Z* = {}  Zc* = {}  ρ* = {}",
            f(s.sin_phi_peak),
            f(s.sin_phi_star),
            f(s.m_star),
            f(s.z_star),
            f(s.zc_star),
            f(s.rho_star)
        );
    }
    println!("  {} steps in {:.1} s", s.steps, s.wall_seconds);
    for p in &s.phases {
        println!(
            "  {}: {} steps ({} shortened), {:.2} ms/step, iterations median {} (mean {:.1}), {:.1} % unconverged (largest norm {:.1e}), largest overlap {:.2e} ⟨d⟩",
            p.phase,
            p.steps,
            p.shortened_steps,
            p.ms_per_step,
            p.median_iterations,
            p.mean_iterations,
            100.0 * p.unconverged_fraction,
            p.max_residual,
            p.max_overlap
        );
    }
    for w in &s.warnings {
        println!("  warning: {w}");
    }
    if let Some(m) = &s.metrics_csv {
        println!("  metrics written to {m}");
    }
    if let Some(m) = &s.curves_png {
        println!("  curves drawn in {m}");
    }
    if let Some(d) = &s.session {
        println!("  session recorded in {d} (grains replay {d} --verify)");
    }
}
