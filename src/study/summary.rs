//! The summary of a run: what each phase cost ([`PhaseCost`], tallied step by step by
//! [`PhaseTally`]), the state at the end of compaction (ρ_iso, Z_iso, Zc_iso and, when
//! it is frictionless, the [`IsostaticCount`]) and the steady-state means of the shear.
//!
//! The steady-state values (`sin_phi_star`, `m_star`, `z_star`, `zc_star`, `rho_star`)
//! are means over the samples in the last third of the shear's vertical strain (the
//! benchmark's window); the peak is the largest sin φ of any shear sample. They are
//! computed from the [`Sample`]s of the metrics series, so the summary and
//! `metrics.csv` cannot disagree.
//!
//! [`Tally`] is the run loop's observer that builds the summary: it counts each step
//! into the phase's tally and keeps each sample; [`super::run_case`] tells it where
//! the phases start and end. This module writes nothing and draws nothing.

use super::{Case, CaseError};
use crate::math::Real;
use crate::measure::{Gauges, IsostaticCount, Strains};
use crate::scene::{Phase, PhaseKind, Scene};
use crate::sim::run::Observer;
use crate::sim::{PhaseName, Simulation};
use crate::solver::StepReport;
use std::ops::ControlFlow;
use std::time::Instant;

/// Where the window of the "star" means (sin φ*, M*, Z*, ρ*) starts, as a share of
/// the shear's final vertical strain: its last third.
pub const STAR_WINDOW_START: f64 = 2.0 / 3.0;

/// Share of a phase's steps at the sweep cap above which the summary warns (1 %).
pub const UNCONVERGED_WARNING: f64 = 0.01;

/// One row of the metrics time series: the state after a step, as sampled.
#[derive(Clone, Debug)]
pub struct Sample {
    /// Step.
    pub step: u64,
    /// Simulated time (t0).
    pub time: Real,
    /// Phase.
    pub phase: PhaseName,
    /// Strains of the phase (ε_q = ε_yy − ε_xx).
    pub strains: Strains,
    /// The step's report.
    pub report: StepReport,
    /// Inertial number of the imposed shear (0 outside shear).
    pub inertial_number: Real,
    /// Gauges.
    pub gauges: Gauges,
}

impl Sample {
    /// Samples the current state (read-only with respect to the trajectory).
    pub fn of(sim: &mut Simulation) -> Sample {
        let gauges = sim.gauges();
        Sample {
            step: sim.world().step,
            time: sim.world().time,
            phase: sim
                .phase()
                .map_or(PhaseName::Idle, |p| PhaseName::of(p.kind)),
            strains: sim.strains(),
            report: *sim.report(),
            inertial_number: sim.inertial_number(),
            gauges,
        }
    }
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
    /// Seed of the packing.
    pub seed: u64,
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
    /// Mean fraction of point contacts (polygons, rectangles) over the same window.
    pub point_star: Option<f64>,
    /// Mean fraction of side-to-side contacts over the same window.
    pub side_to_side_star: Option<f64>,
    /// Mean fraction of simple contacts (trimers: one lobe touching) over the window.
    pub simple_star: Option<f64>,
    /// Mean fraction of double contacts (trimers) over the same window.
    pub double_star: Option<f64>,
    /// Mean fraction of triple contacts (trimers) over the same window.
    pub triple_star: Option<f64>,
    /// Steps done.
    pub steps: u64,
    /// Wall-clock seconds.
    pub wall_seconds: f64,
    /// Fraction of all steps whose solve stopped at its iteration cap (CD; 0 for MD).
    pub unconverged_fraction: f64,
    /// Largest overlap over every step of every phase (⟨d⟩).
    pub max_overlap: f64,
    /// Largest final convergence norm of any step (CD: the NLGS norm the step ended
    /// with, above the tolerance only for the steps that stopped at the sweep cap; 0
    /// for MD).
    pub max_residual: f64,
    /// Mean over the shear window of |p_contacts − p_walls| / p_walls, the mean stress
    /// of the contact forces against that of the wall reactions: 0 in equilibrium, a
    /// measure of how far the solve leaves the packing from balancing its walls.
    pub stress_balance_star: Option<f64>,
    /// What the run should be read with (steps at the sweep cap, phases cut at their
    /// step cap), each naming the knob that helps. Empty when nothing is to be said.
    pub warnings: Vec<String>,
    /// The accuracy study's per-step checks: a step's impulses against a solve of the
    /// same step converged far tighter, at a few strains (absent outside that study).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub impulse_checks: Vec<crate::study::probe::ImpulseCheck>,
    /// Phases that stopped at their step cap instead of their criterion.
    pub capped_phases: Vec<PhaseName>,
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
    /// Phase.
    pub phase: PhaseName,
    /// Steps of the phase.
    pub steps: u64,
    /// Simulated duration of the phase (t0): what its `max_time` caps.
    pub simulated_time: f64,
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
    /// Largest final convergence norm of any step of the phase (CD; 0 for MD).
    pub max_residual: f64,
}

/// The steps of a phase so far, for its [`PhaseCost`].
#[derive(Clone, Debug)]
pub struct PhaseTally {
    start: Instant,
    nominal_dt: f64,
    iterations: Vec<u32>,
    unconverged: u64,
    shortened: u64,
    max_overlap: f64,
    max_residual: f64,
    simulated_time: f64,
}

impl PhaseTally {
    /// Starts the tally of a phase run with the method's time step `nominal_dt`.
    pub fn new(nominal_dt: f64) -> PhaseTally {
        PhaseTally {
            start: Instant::now(),
            nominal_dt,
            iterations: Vec::new(),
            unconverged: 0,
            shortened: 0,
            max_overlap: 0.0,
            max_residual: 0.0,
            simulated_time: 0.0,
        }
    }

    /// Counts one step.
    pub fn add(&mut self, r: &StepReport) {
        self.iterations.push(r.iterations);
        self.unconverged += u64::from(!r.converged);
        self.shortened += u64::from(r.dt < self.nominal_dt);
        self.max_overlap = self.max_overlap.max(r.max_overlap);
        self.max_residual = self.max_residual.max(r.residual);
        self.simulated_time += r.dt;
    }

    /// The phase's cost, its time measured until now.
    pub fn finish(mut self, phase: PhaseName) -> PhaseCost {
        let seconds = self.start.elapsed().as_secs_f64();
        let steps = self.iterations.len() as u64;
        let per_step = |x: f64| x / steps.max(1) as f64;
        let mean = per_step(self.iterations.iter().map(|&i| i as f64).sum());
        self.iterations.sort_unstable();
        PhaseCost {
            phase,
            steps,
            simulated_time: self.simulated_time,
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
            max_residual: self.max_residual,
        }
    }
}

/// The observer that builds a run's [`Summary`] and keeps its [`Sample`]s.
#[derive(Debug)]
pub struct Tally {
    summary: Summary,
    samples: Vec<Sample>,
    phase: Option<PhaseTally>,
}

impl Tally {
    /// An empty summary of `scene`.
    pub fn new(scene: &Scene) -> Tally {
        Tally {
            summary: Summary {
                scene: scene.name.clone(),
                family: scene.family.name().to_string(),
                eta: scene.eta,
                n: scene.n,
                seed: scene.seed,
                method: scene.method.name().to_string(),
                ..Default::default()
            },
            samples: Vec::new(),
            phase: None,
        }
    }

    /// A phase starts on `sim` (its step counts begin here).
    pub fn start_phase(&mut self, sim: &Simulation) {
        self.phase = Some(PhaseTally::new(sim.integrator().time_step()));
    }

    /// `phase` has ended on `sim`: its cost, whether it was capped, and its results
    /// (compaction: the state reached; shear: the steady-state means).
    pub fn end_phase(&mut self, sim: &mut Simulation, phase: &Phase) {
        let name = PhaseName::of(phase.kind);
        if let Some(t) = self.phase.take() {
            self.summary.phases.push(t.finish(name));
        }
        let s = &mut self.summary;
        let steps: u64 = s.phases.iter().map(|p| p.steps).sum();
        let unconverged: f64 = s
            .phases
            .iter()
            .map(|p| p.unconverged_fraction * p.steps as f64)
            .sum();
        s.unconverged_fraction = unconverged / steps.max(1) as f64;
        s.max_overlap = s.phases.iter().map(|p| p.max_overlap).fold(0.0, f64::max);
        s.max_residual = s.phases.iter().map(|p| p.max_residual).fold(0.0, f64::max);
        if sim.phase().is_some_and(|p| p.capped) {
            s.capped_phases.push(name);
        }
        match phase.kind {
            PhaseKind::Compaction => {
                if let Some(last) = self.samples.last() {
                    s.rho_iso = Some(last.gauges.packing_fraction);
                    s.z_iso = Some(last.gauges.z);
                    s.zc_iso = Some(last.gauges.zc);
                }
                let frictionless = phase
                    .effects
                    .friction
                    .is_none_or(|f| f.particle == 0.0 && f.wall == 0.0);
                s.isostatic = frictionless.then(|| {
                    let forces = sim.contact_forces().to_vec();
                    IsostaticCount::of(sim.world(), sim.contacts(), &forces, &sim.network)
                });
            }
            PhaseKind::Shear { .. } => self.shear_means(),
        }
    }

    /// The peak and the means over the last third of the vertical strain, from every
    /// shear sample so far.
    fn shear_means(&mut self) {
        let shear: Vec<&Sample> = self
            .samples
            .iter()
            .filter(|s| s.phase == PhaseName::Shear)
            .collect();
        let target = shear.last().map(|s| s.strains.yy).unwrap_or(0.0);
        let window: Vec<&&Sample> = shear
            .iter()
            .filter(|s| s.strains.yy >= target * STAR_WINDOW_START)
            .collect();
        let mean = |f: &dyn Fn(&Sample) -> Option<f64>| {
            let v: Vec<f64> = window.iter().filter_map(|s| f(s)).collect();
            (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
        };
        let s = &mut self.summary;
        s.sin_phi_peak = shear
            .iter()
            .map(|s| s.gauges.sin_phi)
            .fold(None, |m: Option<f64>, x| Some(m.map_or(x, |m| m.max(x))));
        s.sin_phi_star = mean(&|s| Some(s.gauges.sin_phi));
        s.m_star = mean(&|s| s.gauges.mobilization);
        s.z_star = mean(&|s| Some(s.gauges.z));
        s.zc_star = mean(&|s| Some(s.gauges.zc));
        s.rho_star = mean(&|s| Some(s.gauges.packing_fraction));
        s.stress_balance_star = mean(&|s| {
            let g = &s.gauges;
            let walls = 0.5 * (g.wall_stress.0 + g.wall_stress.1);
            (walls > 0.0).then(|| (0.5 * (g.principal.0 + g.principal.1) - walls).abs() / walls)
        });
        let kind = |k: usize| mean(&|s| Some(s.gauges.kinds[k]));
        (
            s.point_star,
            s.side_to_side_star,
            s.simple_star,
            s.double_star,
            s.triple_star,
        ) = (kind(0), kind(1), kind(2), kind(3), kind(4));
    }

    /// Writes the summary's [`Summary::warnings`] once every phase has ended: each
    /// phase with more than [`UNCONVERGED_WARNING`] of its steps at the sweep cap, and
    /// each phase cut at its step cap, with the knob that helps.
    pub fn warn(&mut self, scene: &Scene) {
        let s = &mut self.summary;
        if let crate::solver::Method::Cd(cd) = &scene.method {
            for p in &s.phases {
                if p.unconverged_fraction > UNCONVERGED_WARNING {
                    s.warnings.push(format!(
                        "{:.1} % of the {} steps stopped at the sweep cap ({}) above the tolerance {:e} (largest norm {:.1e}): raise method.cd.max_iterations or loosen method.cd.tolerance (`grains accuracy` measures what either costs)",
                        100.0 * p.unconverged_fraction,
                        p.phase,
                        cd.max_iterations,
                        cd.tolerance,
                        p.max_residual
                    ));
                }
            }
        }
        for name in &s.capped_phases {
            let cap = scene
                .phases
                .iter()
                .find(|p| PhaseName::of(p.kind) == *name)
                .map_or(String::new(), |p| match p.end.max_time {
                    Some(t) => format!("{t} t0 or {} steps", p.end.max_steps),
                    None => format!("{} steps", p.end.max_steps),
                });
            s.warnings.push(format!(
                "phase {name} stopped at its cap ({cap}) before its end criterion: its results are not those of a finished phase; raise max_time or max_steps in its [phase.end] (or --max-time, --max-steps)"
            ));
        }
    }

    /// The summary so far.
    pub fn summary(&self) -> &Summary {
        &self.summary
    }

    /// The summary so far, to fill in what the run knows (files, steps, time).
    pub fn summary_mut(&mut self) -> &mut Summary {
        &mut self.summary
    }

    /// The samples so far, in step order.
    pub fn samples(&self) -> &[Sample] {
        &self.samples
    }

    /// The summary and the samples.
    pub fn into_parts(self) -> (Summary, Vec<Sample>) {
        (self.summary, self.samples)
    }
}

impl Observer<Case, CaseError> for Tally {
    fn observe(&mut self, case: &mut Case, r: &StepReport) -> Result<ControlFlow<()>, CaseError> {
        if let Some(t) = self.phase.as_mut() {
            t.add(r);
        }
        if let Some(s) = case.sample() {
            self.samples.push(s.clone());
        }
        Ok(ControlFlow::Continue(()))
    }
}
