//! `grains run`: a scene headless, phase after phase, with a progress bar on a terminal
//! (plain progress lines otherwise), a metrics time series as CSV with its plot
//! (`curves.png`: sin φ, M, Z and Zc, ρ against ε_q, or the compaction against the step),
//! and a summary.
//!
//! The summary's steady-state values (`sin_phi_star`, `m_star`, `z_star`, `zc_star`) are
//! means over the last third of the shear's vertical strain (the benchmark's window).
//! Gauges are sampled every `--sample-every` steps; sampling is read-only, so the
//! trajectory does not depend on it.

use super::scene_args::{SceneArgs, cap_phases};
use super::{CliError, positive_arg};
use crate::measure::Gauges;
use crate::render::plot::{self, Curve, Figure, Panel};
use crate::scene::{PhaseKind, Scene};
use crate::session::{RecordPolicy, Recording};
use crate::sim::{Action, Simulation};
use clap::Args;
use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::time::Instant;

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
}

/// The built-in scene `grains run` and `grains snapshot` use when none is named.
pub const DEFAULT_SCENE: &str = "biaxial";

/// Applies the command-line overrides to a scene, re-validating what they touch.
pub fn scene_with_overrides(a: &RunArgs) -> Result<Scene, CliError> {
    let mut scene = a.scene.scene(DEFAULT_SCENE)?;
    cap_phases(&mut scene, a.strain, a.max_steps)?;
    Ok(scene)
}

/// The CSV header of the metrics time series.
pub const CSV_HEADER: &str = "step,time,phase,eps_xx,eps_yy,eps_q,eps_v,sin_phi,sin_phi_walls,sigma1,sigma2,sigma_xx_walls,sigma_yy_walls,rho,z,z_walls,zc,rattler_fraction,m,kinetic_energy,iterations,residual,converged,max_overlap,contacts,inertial_number";

/// One row of the metrics time series.
#[derive(Clone, Debug)]
pub struct Sample {
    /// Step.
    pub step: u64,
    /// Phase name.
    pub phase: &'static str,
    /// Vertical strain of the phase.
    pub eps_yy: f64,
    /// Deviatoric strain ε_q = ε_yy − ε_xx of the phase.
    pub eps_q: f64,
    /// Gauges.
    pub gauges: Gauges,
}

/// The run's summary.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct Summary {
    /// Scene name.
    pub scene: String,
    /// Family.
    pub family: String,
    /// η.
    pub eta: f64,
    /// N.
    pub n: usize,
    /// Method.
    pub method: String,
    /// ρ at the end of compaction.
    pub rho_iso: Option<f64>,
    /// Z at the end of compaction.
    pub z_iso: Option<f64>,
    /// Zc at the end of compaction.
    pub zc_iso: Option<f64>,
    /// The isostatic count at the end of a frictionless compaction (None with
    /// friction, where the count has no such limit).
    pub isostatic: Option<IsostaticCount>,
    /// Peak sin φ during shear.
    pub sin_phi_peak: Option<f64>,
    /// Mean sin φ over the last third of the shear strain.
    pub sin_phi_star: Option<f64>,
    /// Mean M over the same window.
    pub m_star: Option<f64>,
    /// Mean Z over the same window.
    pub z_star: Option<f64>,
    /// Mean Zc over the same window.
    pub zc_star: Option<f64>,
    /// Mean ρ over the same window.
    pub rho_star: Option<f64>,
    /// Steps done.
    pub steps: u64,
    /// Wall-clock seconds.
    pub wall_seconds: f64,
    /// Phases that stopped at their step cap instead of their criterion.
    pub capped_phases: Vec<String>,
    /// What each phase cost and how accurate its steps were, in phase order.
    pub phases: Vec<PhaseCost>,
    /// The metrics file, if written.
    pub metrics_csv: Option<String>,
    /// The plot of the gauges (`curves.png` beside the metrics), if written.
    pub curves_png: Option<String>,
    /// The session folder, if the run was recorded.
    pub session: Option<String>,
}

/// What one phase cost and how accurate its steps were: the accuracy-for-time trade of
/// the solver's knobs (tolerance, time step, stiffness) as measured figures.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct PhaseCost {
    /// Phase name.
    pub phase: String,
    /// Steps of the phase.
    pub steps: u64,
    /// Wall-clock seconds of its steps (with the gauges' samples and any recording).
    pub seconds: f64,
    /// `seconds / steps` in milliseconds.
    pub ms_per_step: f64,
    /// Median solver iterations per step (CD: NLGS sweeps; MD: 1).
    pub median_iterations: u32,
    /// Mean solver iterations per step.
    pub mean_iterations: f64,
    /// Fraction of the steps that ended at the iteration cap without reaching the
    /// tolerance (CD; 0 for MD).
    pub unconverged_fraction: f64,
    /// Largest interpenetration after any step of the phase (length, ⟨d⟩ = 1): the
    /// rigid method's geometric error, or the soft method's deformation.
    pub max_overlap: f64,
    /// Steps that CD's step control (`method.cd.overlap_budget`) made shorter than the
    /// scene's time step.
    pub shortened_steps: u64,
}

/// The steps of a phase so far, for its [`PhaseCost`].
struct PhaseTally {
    start: Instant,
    iterations: Vec<u32>,
    unconverged: u64,
    shortened: u64,
    max_overlap: f64,
}

impl PhaseTally {
    fn new() -> PhaseTally {
        PhaseTally {
            start: Instant::now(),
            iterations: Vec::new(),
            unconverged: 0,
            shortened: 0,
            max_overlap: 0.0,
        }
    }

    /// Counts one step, done with the method's time step `nominal_dt`.
    fn add(&mut self, r: &crate::solver::StepReport, nominal_dt: f64) {
        self.iterations.push(r.iterations);
        self.unconverged += u64::from(!r.converged);
        self.shortened += u64::from(r.dt < nominal_dt);
        self.max_overlap = self.max_overlap.max(r.max_overlap);
    }

    fn finish(mut self, phase: &str) -> PhaseCost {
        let seconds = self.start.elapsed().as_secs_f64();
        let steps = self.iterations.len() as u64;
        let per_step = |x: f64| x / steps.max(1) as f64;
        let mean = per_step(self.iterations.iter().map(|&i| i as f64).sum());
        self.iterations.sort_unstable();
        PhaseCost {
            phase: phase.to_string(),
            steps,
            seconds,
            ms_per_step: per_step(1e3 * seconds),
            median_iterations: self
                .iterations
                .get(self.iterations.len() / 2)
                .copied()
                .unwrap_or(0),
            mean_iterations: mean,
            unconverged_fraction: per_step(self.unconverged as f64),
            max_overlap: self.max_overlap,
            shortened_steps: self.shortened,
        }
    }
}

/// The isostatic count of a frictionless packing (PROTOCOL.md §5, Roux 2000): a rigid
/// frictionless packing at equilibrium has as many independent contact constraints as
/// degrees of freedom, so `ratio → 1` (below 1 for hypostatic shapes such as B).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct IsostaticCount {
    /// Force-bearing contact points of the non-rattlers, particle–particle plus
    /// particle–wall (a side-to-side contact counts two).
    pub contacts: usize,
    /// Cycles of side-to-side contacts, each one dependent constraint (see
    /// [`crate::measure::Network::flush_cycles`]; hexagons with sides at multiples of 60°
    /// close many).
    pub flush_cycles: usize,
    /// Independent constraints: `contacts − flush_cycles`.
    pub independent: usize,
    /// Degrees of freedom they block: 2 per non-rattler disk (a frictionless disk's
    /// spin is free and touches nothing) or 3 per other non-rattler, plus one per
    /// pressure-driven wall.
    pub dof: usize,
    /// `independent / dof`.
    pub ratio: f64,
    /// Non-rattlers held between parallel faces, each free to slide along them: one
    /// degree of freedom that no contact blocks, so one missing constraint each (see
    /// [`crate::measure::Network::sliders`]). Elongated hexagons (D) have many.
    pub sliders: usize,
}

impl IsostaticCount {
    /// Counts the current state of `sim`, with its network options.
    pub fn of(sim: &mut Simulation, disks: bool) -> IsostaticCount {
        let opts = sim.network;
        let forces = sim.contact_forces().to_vec();
        let net = crate::measure::network(sim.world(), sim.contacts(), &forces, &opts);
        let walls = sim
            .world()
            .walls
            .iter()
            .filter(|w| matches!(w.drive, crate::world::Drive::Pressure(_)))
            .count();
        let contacts = net.particle_points + net.wall_points;
        let independent = contacts - net.flush_cycles;
        let dof = if disks { 2 } else { 3 } * net.active_particles + walls;
        IsostaticCount {
            contacts,
            flush_cycles: net.flush_cycles,
            independent,
            dof,
            ratio: independent as f64 / dof.max(1) as f64,
            sliders: net.sliders,
        }
    }
}

fn csv_row(s: &Sample, sim: &Simulation, time: f64) -> String {
    let g = &s.gauges;
    let st = sim.strains();
    let r = sim.report();
    format!(
        "{},{:.6},{},{:.6e},{:.6e},{:.6e},{:.6e},{:.6},{:.6},{:.6e},{:.6e},{:.6e},{:.6e},{:.6},{:.5},{:.5},{:.5},{:.5},{},{:.6e},{},{:.3e},{},{:.3e},{},{:.3e}",
        s.step,
        time,
        s.phase,
        st.xx,
        st.yy,
        st.q,
        st.v,
        g.sin_phi,
        g.sin_phi_walls,
        g.principal.0,
        g.principal.1,
        g.wall_stress.0,
        g.wall_stress.1,
        g.packing_fraction,
        g.z,
        g.z_with_walls,
        g.zc,
        g.rattler_fraction,
        g.mobilization
            .map(|m| format!("{m:.5}"))
            .unwrap_or_default(),
        g.kinetic_energy,
        r.iterations,
        r.residual,
        r.converged as u8,
        r.max_overlap,
        r.contacts,
        sim.inertial_number(),
    )
}

/// Runs `grains run`.
pub fn run(a: RunArgs) -> Result<(), CliError> {
    let scene = scene_with_overrides(&a)?;
    let (summary, _) = run_scene_recorded(
        &scene,
        a.out.as_deref(),
        a.sample_every,
        !a.json,
        a.record.as_deref().map(|d| (d, a.frame_every)),
    )?;
    if a.json {
        println!(
            "{}",
            serde_json::to_string(&summary).map_err(|e| CliError::Failed(e.to_string()))?
        );
    } else {
        print_summary(&summary);
    }
    Ok(())
}

fn print_summary(s: &Summary) {
    let f = |v: Option<f64>| v.map(|x| format!("{x:.4}")).unwrap_or_else(|| "—".into());
    println!(
        "scene {} — {} η = {:.4}, N = {}, method {}",
        s.scene, s.family, s.eta, s.n, s.method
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
            "  {}: {} steps ({} shortened), {:.2} ms/step, iterations median {} (mean {:.1}), {:.1} % unconverged, largest overlap {:.2e} ⟨d⟩",
            p.phase,
            p.steps,
            p.shortened_steps,
            p.ms_per_step,
            p.median_iterations,
            p.mean_iterations,
            100.0 * p.unconverged_fraction,
            p.max_overlap
        );
    }
    for p in &s.capped_phases {
        println!("  warning: phase {p} stopped at its step cap before its end criterion");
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

/// The figure of a run's gauges: the shear against ε_q (sin φ from contacts and walls
/// with sin φ* and its window, M, Z and Zc, ρ) when the scene shears, otherwise the
/// compaction against the step (ρ, Z and Zc, sin φ, kinetic energy).
pub fn curves_figure(scene: &Scene, samples: &[Sample], summary: &Summary) -> Figure {
    let curve = |label: &str, pts: Vec<(f64, f64)>| Curve {
        label: label.into(),
        points: pts,
    };
    let head = format!(
        "{} — {} η = {}, N = {}, {}",
        scene.name,
        scene.family.name(),
        scene.eta,
        scene.n,
        scene.method.name().to_uppercase()
    );
    // Z and Zc, or one curve where every contact has a single point (disks).
    let coordination = |z: Vec<(f64, f64)>, zc: Vec<(f64, f64)>| {
        if z == zc {
            vec![curve("Z = Zc", z)]
        } else {
            vec![curve("Z", z), curve("Zc", zc)]
        }
    };
    let shear: Vec<&Sample> = samples.iter().filter(|s| s.phase == "shear").collect();
    if let Some(last) = shear.last() {
        let series = |f: &dyn Fn(&Sample) -> Option<f64>| -> Vec<(f64, f64)> {
            shear
                .iter()
                .filter_map(|s| f(s).map(|y| (s.eps_q, y)))
                .collect()
        };
        // The steady window of sin φ*: the last third of the vertical strain.
        let from = shear
            .iter()
            .find(|s| s.eps_yy >= last.eps_yy * 2.0 / 3.0)
            .map(|s| s.eps_q);
        let window = from.map(|a| (a, last.eps_q));
        let mut panels = vec![Panel {
            y_label: "sin φ".into(),
            curves: vec![
                curve("contacts", series(&|s| Some(s.gauges.sin_phi))),
                curve("walls", series(&|s| Some(s.gauges.sin_phi_walls))),
            ],
            reference: summary
                .sin_phi_star
                .map(|v| (v, format!("sin φ* = {v:.3}"))),
            window,
        }];
        if shear.iter().any(|s| s.gauges.mobilization.is_some()) {
            panels.push(Panel {
                y_label: "friction mobilisation M".into(),
                curves: vec![curve("M", series(&|s| s.gauges.mobilization))],
                reference: summary.m_star.map(|v| (v, format!("M* = {v:.3}"))),
                window,
            });
        }
        panels.push(Panel {
            y_label: "coordination".into(),
            curves: coordination(
                series(&|s| Some(s.gauges.z)),
                series(&|s| Some(s.gauges.zc)),
            ),
            reference: None,
            window,
        });
        panels.push(Panel {
            y_label: "packing fraction ρ".into(),
            curves: vec![curve("ρ", series(&|s| Some(s.gauges.packing_fraction)))],
            reference: summary.rho_star.map(|v| (v, format!("ρ* = {v:.4}"))),
            window,
        });
        return Figure {
            title: format!("{head}: biaxial shear"),
            x_label: "deviatoric strain ε_q = ε_yy − ε_xx".into(),
            panels,
            columns: 2,
        };
    }
    let series = |f: &dyn Fn(&Sample) -> f64| -> Vec<(f64, f64)> {
        samples.iter().map(|s| (s.step as f64, f(s))).collect()
    };
    Figure {
        title: format!("{head}: compaction"),
        x_label: "step".into(),
        panels: vec![
            Panel {
                y_label: "packing fraction ρ".into(),
                curves: vec![curve("ρ", series(&|s| s.gauges.packing_fraction))],
                ..Panel::default()
            },
            Panel {
                y_label: "coordination".into(),
                curves: coordination(series(&|s| s.gauges.z), series(&|s| s.gauges.zc)),
                ..Panel::default()
            },
            Panel {
                y_label: "sin φ".into(),
                curves: vec![
                    curve("contacts", series(&|s| s.gauges.sin_phi)),
                    curve("walls", series(&|s| s.gauges.sin_phi_walls)),
                ],
                ..Panel::default()
            },
            Panel {
                y_label: "log10 kinetic energy".into(),
                curves: vec![curve(
                    "E_k",
                    series(&|s| s.gauges.kinetic_energy.max(1e-300).log10()),
                )],
                ..Panel::default()
            },
        ],
        columns: 2,
    }
}

/// Runs every phase of a scene; returns the summary and the samples.
pub fn run_scene(
    scene: &Scene,
    out: Option<&std::path::Path>,
    sample_every: u64,
    show_progress: bool,
) -> Result<(Summary, Vec<Sample>), CliError> {
    run_scene_recorded(scene, out, sample_every, show_progress, None)
}

/// [`run_scene`], recording the run as a session in `record = (folder, frame every K
/// steps)` if given (each phase is
/// started by an [`Action::StartPhase`], so the session replays the run exactly).
pub fn run_scene_recorded(
    scene: &Scene,
    out: Option<&std::path::Path>,
    sample_every: u64,
    show_progress: bool,
    record: Option<(&std::path::Path, u64)>,
) -> Result<(Summary, Vec<Sample>), CliError> {
    let t0 = Instant::now();
    let mut sim = Simulation::new(scene).map_err(|e| CliError::Input(e.to_string()))?;
    let session_err = |e: crate::session::SessionError| match e {
        crate::session::SessionError::Exists(_) => CliError::Input(e.to_string()),
        _ => CliError::Failed(e.to_string()),
    };
    let mut rec = match record {
        Some((dir, frame_every)) => Some(
            Recording::create(
                dir,
                scene,
                &mut sim,
                rayon::current_num_threads(),
                RecordPolicy {
                    gauges_every: sample_every,
                    frame_every,
                },
            )
            .map_err(session_err)?,
        ),
        None => None,
    };
    let mut csv = match out {
        Some(dir) => {
            std::fs::create_dir_all(dir)
                .map_err(|e| CliError::Failed(format!("cannot create '{}': {e}", dir.display())))?;
            let path = dir.join("metrics.csv");
            let f = std::fs::File::create(&path)
                .map_err(|e| CliError::Failed(format!("cannot write '{}': {e}", path.display())))?;
            let mut w = std::io::BufWriter::new(f);
            writeln!(w, "{CSV_HEADER}").map_err(|e| CliError::Failed(e.to_string()))?;
            Some((w, path))
        }
        None => None,
    };
    let terminal = show_progress && std::io::stderr().is_terminal();
    let mut summary = Summary {
        scene: scene.name.clone(),
        family: scene.family.name().to_string(),
        eta: scene.eta,
        n: scene.n,
        method: scene.method.name().to_string(),
        ..Default::default()
    };
    let mut samples: Vec<Sample> = Vec::new();
    for (pi, phase) in scene.phases.iter().enumerate() {
        let start = Action::StartPhase(*phase);
        sim.apply(start)
            .map_err(|e| CliError::Failed(e.to_string()))?;
        if let Some(r) = rec.as_mut() {
            r.action(&sim, &start).map_err(session_err)?;
        }
        let name = phase.kind.name();
        let bar = if terminal {
            let b = match phase.kind {
                PhaseKind::Shear { .. } => indicatif::ProgressBar::new(1000),
                PhaseKind::Compaction => indicatif::ProgressBar::new_spinner(),
            };
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "{spinner} {prefix} [{elapsed_precise}] {wide_bar} {msg}",
                )
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            b.set_prefix(format!("phase {}/{} {name}", pi + 1, scene.phases.len()));
            Some(b)
        } else {
            None
        };
        let mut last_print = Instant::now();
        let mut tally = PhaseTally::new();
        loop {
            let nominal_dt = sim.integrator().time_step();
            let r = sim.step();
            tally.add(&r, nominal_dt);
            if r.non_finite {
                return Err(CliError::Failed(format!(
                    "numerical trouble at step {}: a non-finite position, velocity or force appeared (phase {name}); try a smaller time step",
                    r.step
                )));
            }
            if let Some(r) = rec.as_mut() {
                r.after_step(&mut sim).map_err(session_err)?;
            }
            let step = sim.world().step;
            let done = sim.phase().map(|p| p.done).unwrap_or(true);
            if step % sample_every == 0 || done {
                let g = sim.gauges();
                let s = Sample {
                    step,
                    phase: name,
                    eps_yy: sim.strains().yy,
                    eps_q: sim.strains().q,
                    gauges: g,
                };
                if let Some((w, _)) = csv.as_mut() {
                    // Flushed at every sample: a run that is stopped keeps its series.
                    writeln!(w, "{}", csv_row(&s, &sim, sim.world().time))
                        .and_then(|_| w.flush())
                        .map_err(|e| CliError::Failed(e.to_string()))?;
                }
                let msg = format!(
                    "step {step}  ε_yy {:.4}  sin φ {:.3}  ρ {:.4}  Z {:.2}  it {}  res {:.1e}",
                    s.eps_yy,
                    s.gauges.sin_phi,
                    s.gauges.packing_fraction,
                    s.gauges.z,
                    r.iterations,
                    r.residual
                );
                if let Some(b) = &bar {
                    if let PhaseKind::Shear { .. } = phase.kind {
                        b.set_position(
                            (1000.0 * s.eps_yy / phase.end.vertical_strain).clamp(0.0, 1000.0)
                                as u64,
                        );
                    } else {
                        b.tick();
                    }
                    b.set_message(msg);
                } else if show_progress && last_print.elapsed().as_secs_f64() > 5.0 {
                    eprintln!("phase {name}: {msg}");
                    last_print = Instant::now();
                }
                samples.push(s);
            }
            if done {
                break;
            }
        }
        if let Some(b) = bar {
            b.finish_and_clear();
        }
        summary.phases.push(tally.finish(name));
        if sim.phase().map(|p| p.capped).unwrap_or(false) {
            summary.capped_phases.push(name.to_string());
        }
        if let PhaseKind::Compaction = phase.kind {
            if let Some(last) = samples.last() {
                summary.rho_iso = Some(last.gauges.packing_fraction);
                summary.z_iso = Some(last.gauges.z);
                summary.zc_iso = Some(last.gauges.zc);
            }
            summary.isostatic = phase
                .effects
                .friction
                .is_none_or(|f| f.particle == 0.0 && f.wall == 0.0)
                .then(|| IsostaticCount::of(&mut sim, scene.family == crate::shape::Family::Disk));
        }
        if let PhaseKind::Shear { .. } = phase.kind {
            let shear: Vec<&Sample> = samples.iter().filter(|s| s.phase == "shear").collect();
            let target = shear.last().map(|s| s.eps_yy).unwrap_or(0.0);
            let window: Vec<&&Sample> = shear
                .iter()
                .filter(|s| s.eps_yy >= target * 2.0 / 3.0)
                .collect();
            let mean = |f: &dyn Fn(&Sample) -> Option<f64>| {
                let v: Vec<f64> = window.iter().filter_map(|s| f(s)).collect();
                (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
            };
            summary.sin_phi_peak = shear
                .iter()
                .map(|s| s.gauges.sin_phi)
                .fold(None, |m: Option<f64>, x| Some(m.map_or(x, |m| m.max(x))));
            summary.sin_phi_star = mean(&|s| Some(s.gauges.sin_phi));
            summary.m_star = mean(&|s| s.gauges.mobilization);
            summary.z_star = mean(&|s| Some(s.gauges.z));
            summary.zc_star = mean(&|s| Some(s.gauges.zc));
            summary.rho_star = mean(&|s| Some(s.gauges.packing_fraction));
        }
    }
    if let Some((mut w, path)) = csv {
        w.flush().map_err(|e| CliError::Failed(e.to_string()))?;
        summary.metrics_csv = Some(path.display().to_string());
        let png = path.with_file_name("curves.png");
        plot::write_png(&curves_figure(scene, &samples, &summary), 1400, 900, &png)
            .map_err(CliError::Failed)?;
        summary.curves_png = Some(png.display().to_string());
    }
    if let Some(r) = rec {
        summary.session = Some(r.dir().display().to_string());
        r.finish(&mut sim).map_err(session_err)?;
    }
    summary.steps = sim.world().step;
    summary.wall_seconds = t0.elapsed().as_secs_f64();
    Ok((summary, samples))
}
