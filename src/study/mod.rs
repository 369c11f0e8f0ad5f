//! Studies: a scene run headless as one case, its metrics and its summary, for
//! `grains run` today and for the sweeps of η and of accuracy against time that reuse
//! it (one [`run_case`] per point).
//!
//! [`run_case`] runs every phase of a scene through the one run loop
//! ([`crate::sim::run::drive`]), each phase started by an [`Action::StartPhase`] so a
//! recorded session replays it exactly. What is done after each step is said by its
//! observers: the session recorder (if asked), the metrics writer ([`CSV_HEADER`], one
//! row per sample), the [`Tally`] that builds the [`Summary`], and whatever the caller
//! adds (the command line adds its progress bar). The gauges are sampled every
//! `sample_every` steps and at each phase end, once per step however many observers
//! read them ([`Case::sample`]); sampling is read-only, so the trajectory does not
//! depend on it.
//!
//! What this module does not do: it prints nothing and knows no terminal; the command
//! line shows progress and prints the summary.

pub mod accuracy;
pub mod curves;
pub mod probe;
pub mod runner;
pub mod summary;
pub mod sweep;
pub mod sweep_figures;

pub use curves::curves_figure;
pub use summary::{PhaseCost, PhaseTally, Sample, Summary, Tally};

use crate::render::plot;
use crate::scene::Scene;
use crate::session::{RecordPolicy, Recording, SessionError};
use crate::sim::run::{Observer, StepError, Stepper, Until, drive};
use crate::sim::{Action, PhaseName, SimError, Simulation};
use crate::solver::StepReport;
use std::borrow::{Borrow, BorrowMut};
use std::io::Write;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The CSV header of the metrics time series.
pub const CSV_HEADER: &str = "step,time,phase,eps_xx,eps_yy,eps_q,eps_v,sin_phi,sin_phi_walls,sigma1,sigma2,sigma_xx_walls,sigma_yy_walls,packing_fraction,z,z_with_walls,zc,rattler_fraction,mobilization,kinetic_energy,iterations,residual,converged,max_overlap,contacts,inertial_number";

/// What a case writes besides its summary, and how often it samples.
#[derive(Clone, Copy, Debug)]
pub struct CaseOptions<'a> {
    /// Folder for `metrics.csv` and `curves.png` (created if missing).
    pub out: Option<&'a Path>,
    /// Sample the gauges every this many steps (≥ 1; and at each phase end).
    pub sample_every: u64,
    /// Record the run as a session: (folder, a frame every K steps); gauge rows are
    /// written every `sample_every` steps.
    pub record: Option<(&'a Path, u64)>,
}

impl Default for CaseOptions<'_> {
    fn default() -> Self {
        CaseOptions {
            out: None,
            sample_every: 50,
            record: None,
        }
    }
}

/// Why a case could not be run to its end.
#[derive(Debug, thiserror::Error)]
pub enum CaseError {
    /// The scene does not make a simulation, or a phase could not start.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// The session could not be recorded.
    #[error(transparent)]
    Session(#[from] SessionError),
    /// The output folder could not be created.
    #[error("cannot create '{}'", .path.display())]
    CreateFolder {
        /// The folder.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// The metrics file could not be written.
    #[error("cannot write '{}'", .path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// A step went wrong.
    #[error("phase {phase} stopped")]
    Stopped {
        /// The phase.
        phase: PhaseName,
        /// What went wrong.
        #[source]
        source: StepError,
    },
    /// The plot could not be drawn or written.
    #[error("cannot draw '{}': {message}", .path.display())]
    Plot {
        /// The picture.
        path: PathBuf,
        /// The plotter's message.
        message: String,
    },
}

impl CaseError {
    /// True when the case's input is at fault (the scene, an existing session
    /// folder), false when something failed while running.
    pub fn is_bad_input(&self) -> bool {
        match self {
            CaseError::Sim(_) => true,
            CaseError::Session(e) => e.is_bad_input(),
            _ => false,
        }
    }
}

/// A simulation being run as a case: what the run loop steps and the observers see.
pub struct Case {
    sim: Simulation,
    sample_every: u64,
    sample: Option<Sample>,
    phase: (usize, usize),
}

impl Case {
    /// The simulation.
    pub fn sim(&self) -> &Simulation {
        &self.sim
    }

    /// The phase running: (index from 0, number of phases of the scene).
    pub fn phase_number(&self) -> (usize, usize) {
        self.phase
    }

    /// The sample of the step just done, if one is due (every `sample_every` steps and
    /// at the phase's end): computed by the first observer that asks, then shared.
    pub fn sample(&mut self) -> Option<&Sample> {
        let step = self.sim.world().step;
        let done = self.sim.phase().is_none_or(|p| p.done);
        if !(step.is_multiple_of(self.sample_every) || done) {
            return None;
        }
        if self.sample.as_ref().is_none_or(|s| s.step != step) {
            self.sample = Some(Sample::of(&mut self.sim));
        }
        self.sample.as_ref()
    }
}

impl Borrow<Simulation> for Case {
    fn borrow(&self) -> &Simulation {
        &self.sim
    }
}

impl BorrowMut<Simulation> for Case {
    fn borrow_mut(&mut self) -> &mut Simulation {
        &mut self.sim
    }
}

impl Stepper for Case {
    fn step(&mut self) -> StepReport {
        self.sample = None;
        self.sim.step()
    }

    fn current_step(&self) -> u64 {
        self.sim.world().step
    }

    fn phase_ended(&self) -> bool {
        Stepper::phase_ended(&self.sim)
    }

    fn trouble(&self) -> Option<crate::sim::run::StepError> {
        self.sim.trouble()
    }
}

/// The metrics writer: one CSV row per sample, flushed at each so that a run that is
/// stopped keeps its series.
struct MetricsCsv {
    w: std::io::BufWriter<std::fs::File>,
    path: PathBuf,
}

impl MetricsCsv {
    fn create(dir: &Path) -> Result<MetricsCsv, CaseError> {
        std::fs::create_dir_all(dir).map_err(|source| CaseError::CreateFolder {
            path: dir.to_path_buf(),
            source,
        })?;
        let path = dir.join("metrics.csv");
        let mut csv = std::fs::File::create(&path)
            .map(|f| MetricsCsv {
                w: std::io::BufWriter::new(f),
                path: path.clone(),
            })
            .map_err(|source| CaseError::Write { path, source })?;
        let r = writeln!(csv.w, "{CSV_HEADER}");
        csv.check(r)?;
        Ok(csv)
    }

    fn check(&self, r: std::io::Result<()>) -> Result<(), CaseError> {
        r.map_err(|source| CaseError::Write {
            path: self.path.clone(),
            source,
        })
    }
}

impl Observer<Case, CaseError> for MetricsCsv {
    fn observe(&mut self, case: &mut Case, _: &StepReport) -> Result<ControlFlow<()>, CaseError> {
        if let Some(s) = case.sample() {
            let r = writeln!(self.w, "{}", csv_row(s)).and_then(|_| self.w.flush());
            self.check(r)?;
        }
        Ok(ControlFlow::Continue(()))
    }
}

fn csv_row(s: &Sample) -> String {
    let g = &s.gauges;
    let st = &s.strains;
    let r = &s.report;
    format!(
        "{},{:.6},{},{:.6e},{:.6e},{:.6e},{:.6e},{:.6},{:.6},{:.6e},{:.6e},{:.6e},{:.6e},{:.6},{:.5},{:.5},{:.5},{:.5},{},{:.6e},{},{:.3e},{},{:.3e},{},{:.3e}",
        s.step,
        s.time,
        s.phase.name(),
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
        s.inertial_number,
    )
}

/// Runs every phase of `scene` in order and returns its summary: the metrics and their
/// plot written into `opts.out`, the session recorded into `opts.record`, if given.
/// `watch` are further observers of every step (a progress bar), called last.
pub fn run_case(
    scene: &Scene,
    opts: &CaseOptions,
    watch: &mut [&mut dyn Observer<Case, CaseError>],
) -> Result<Summary, CaseError> {
    let t0 = Instant::now();
    let mut case = Case {
        sim: Simulation::new(scene)?,
        sample_every: opts.sample_every.max(1),
        sample: None,
        phase: (0, scene.phases.len()),
    };
    let mut rec = match opts.record {
        Some((dir, frame_every)) => Some(Recording::create(
            dir,
            scene,
            &mut case.sim,
            rayon::current_num_threads(),
            RecordPolicy {
                gauges_every: opts.sample_every,
                frame_every,
            },
        )?),
        None => None,
    };
    let mut csv = opts.out.map(MetricsCsv::create).transpose()?;
    let mut tally = Tally::new(scene);
    for (i, phase) in scene.phases.iter().enumerate() {
        let start = Action::StartPhase(*phase);
        case.sim.apply(start)?;
        if let Some(r) = rec.as_mut() {
            r.action(&case.sim, &start)?;
        }
        case.phase.0 = i;
        tally.start_phase(&case.sim);
        let mut observers: Vec<&mut dyn Observer<Case, CaseError>> = Vec::new();
        if let Some(r) = rec.as_mut() {
            observers.push(r);
        }
        if let Some(c) = csv.as_mut() {
            observers.push(c);
        }
        observers.push(&mut tally);
        for o in watch.iter_mut() {
            observers.push(&mut **o);
        }
        drive(&mut case, Until::phase_end(), &mut observers).map_err(|e| {
            e.with(|source| CaseError::Stopped {
                phase: PhaseName::of(phase.kind),
                source,
            })
        })?;
        tally.end_phase(&mut case.sim, phase);
    }
    if let Some(mut c) = csv {
        let r = c.w.flush();
        c.check(r)?;
        let png = c.path.with_file_name("curves.png");
        tally.summary_mut().metrics_csv = Some(c.path.display().to_string());
        let figure = curves_figure(scene, tally.samples(), tally.summary());
        plot::write_png(&figure, 1400, 900, &png).map_err(|message| CaseError::Plot {
            path: png.clone(),
            message,
        })?;
        tally.summary_mut().curves_png = Some(png.display().to_string());
    }
    if let Some(r) = rec {
        tally.summary_mut().session = Some(r.dir().display().to_string());
        r.finish(&mut case.sim)?;
    }
    tally.warn(scene);
    let (mut summary, _) = tally.into_parts();
    summary.steps = case.sim.world().step;
    summary.wall_seconds = t0.elapsed().as_secs_f64();
    Ok(summary)
}
