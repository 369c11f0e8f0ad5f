//! The [`Engine`]: what the explorer needs from a running simulation, and [`build`],
//! the one place where a scene becomes an engine.
//!
//! The app is generic over this small trait so that it does not depend on how the
//! simulation is put together; `sim::Simulation` implements it, and so does
//! [`super::replay::ReplayEngine`], which serves a recorded session's frames instead
//! of stepping physics (a "step" is then the next frame). This module does not step
//! anything by itself and knows nothing about terminals.

use crate::measure::Gauges;
use crate::render::overlay::StateOverlay;
use crate::scene::Scene;
use crate::session::{RecordPolicy, Recording};
use crate::sim::{Action, Simulation, Snapshot};
use crate::solver::StepReport;
use std::path::{Path, PathBuf};

/// A simulation the explorer can drive from its worker thread.
///
/// Every method is called from the worker thread only; the UI thread never touches
/// the engine, it sees copies ([`Snapshot`], [`Gauges`]).
pub trait Engine: Send + 'static {
    /// Advances one time step of the current phase and says how it went.
    fn step(&mut self) -> StepReport;
    /// Applies a user action (new η or family, a phase, the method, a knob); `Err`
    /// says, for people, why it was refused.
    fn apply(&mut self, a: Action) -> Result<(), String>;
    /// A copy of what a viewer needs of the current state.
    fn snapshot(&self) -> Snapshot;
    /// The gauges of the current state (`&mut` so an engine may reuse buffers; it must
    /// not change the trajectory).
    fn gauges(&mut self) -> Gauges;
    /// True once the current phase has met its end criterion (nothing left to step).
    fn phase_done(&self) -> bool;
    /// What went physically wrong in the last step (`Simulation::trouble`); none for
    /// an engine that does not simulate.
    fn trouble(&self) -> Option<crate::sim::run::StepError> {
        None
    }
    /// Brings the session being recorded up to date on disk (a frame of the current
    /// state, everything synced) and returns its folder; `Err` says why not (e.g. this
    /// engine does not record).
    fn save(&mut self) -> Result<PathBuf, String> {
        Err("this run is not being recorded".into())
    }
    /// Something the user must be told that is not the answer to an action (e.g. the
    /// recording stopped because the disk is full); taken once.
    fn take_notice(&mut self) -> Option<String> {
        None
    }
    /// Where a recording's playback is; `None` for a live simulation (the default).
    fn position(&self) -> Option<Position> {
        None
    }
    /// Shows recorded frame `index` (clamped to the last frame); `Err` says why not
    /// (a live simulation has no frames to seek, the default).
    fn seek(&mut self, index: usize) -> Result<(), String> {
        let _ = index;
        Err("a live simulation has no recorded frames to seek".into())
    }
    /// The whole sin φ–εq curve as it stands at the current state, for an engine that
    /// knows it at once (a recording reads it from its gauge table); `None` (the
    /// default) lets the worker draw the curve point by point as it steps.
    fn chart(&mut self) -> Option<Vec<(f64, f64)>> {
        None
    }
    /// The same for sin φ from the walls' forces (given when [`Engine::chart`] is).
    fn chart_walls(&mut self) -> Option<Vec<(f64, f64)>> {
        None
    }
    /// The per-particle and per-contact quantities of the current state (pressures,
    /// rattlers, contact counts, every touching pair and its forces) that the colour
    /// modes and the inspector show; `None` (the default) for an engine without
    /// contacts to show.
    fn overlay(&mut self) -> Option<StateOverlay> {
        None
    }
}

/// The overlay of a simulation's current state: the one computation the explorer,
/// a replay and the `snapshot` command share (`StateOverlay::compute`).
pub fn overlay_of(sim: &mut Simulation) -> StateOverlay {
    let forces = sim.contact_forces().to_vec();
    StateOverlay::compute(sim.world(), sim.contacts(), &forces, &sim.network)
}

/// Where the playback of a recorded session is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Position {
    /// The frame shown (0 = first, as `grains replay --frame K` counts).
    pub index: usize,
    /// Frames in the session.
    pub count: usize,
}

impl Position {
    /// The last frame's index.
    pub fn last(&self) -> usize {
        self.count.saturating_sub(1)
    }

    /// True at the last frame.
    pub fn at_end(&self) -> bool {
        self.index >= self.last()
    }
}

impl Engine for Box<dyn Engine> {
    fn step(&mut self) -> StepReport {
        (**self).step()
    }
    fn apply(&mut self, a: Action) -> Result<(), String> {
        (**self).apply(a)
    }
    fn snapshot(&self) -> Snapshot {
        (**self).snapshot()
    }
    fn gauges(&mut self) -> Gauges {
        (**self).gauges()
    }
    fn phase_done(&self) -> bool {
        (**self).phase_done()
    }
    fn trouble(&self) -> Option<crate::sim::run::StepError> {
        (**self).trouble()
    }
    fn save(&mut self) -> Result<PathBuf, String> {
        (**self).save()
    }
    fn take_notice(&mut self) -> Option<String> {
        (**self).take_notice()
    }
    fn position(&self) -> Option<Position> {
        (**self).position()
    }
    fn seek(&mut self, index: usize) -> Result<(), String> {
        (**self).seek(index)
    }
    fn chart(&mut self) -> Option<Vec<(f64, f64)>> {
        (**self).chart()
    }
    fn chart_walls(&mut self) -> Option<Vec<(f64, f64)>> {
        (**self).chart_walls()
    }
    fn overlay(&mut self) -> Option<StateOverlay> {
        (**self).overlay()
    }
}

/// Why no engine could be built for a scene.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EngineError {
    /// The scene could not be turned into a simulation.
    #[error("cannot start the simulation")]
    Build(#[source] crate::sim::SimError),
}

impl Engine for Simulation {
    fn step(&mut self) -> StepReport {
        Simulation::step(self)
    }
    fn trouble(&self) -> Option<crate::sim::run::StepError> {
        Simulation::trouble(self)
    }
    fn apply(&mut self, a: Action) -> Result<(), String> {
        Simulation::apply(self, a).map_err(|e| e.to_string())
    }
    fn snapshot(&self) -> Snapshot {
        Simulation::snapshot(self)
    }
    fn gauges(&mut self) -> Gauges {
        Simulation::gauges(self)
    }
    fn phase_done(&self) -> bool {
        self.phase().map(|p| p.done).unwrap_or(false)
    }
    fn overlay(&mut self) -> Option<StateOverlay> {
        Some(overlay_of(self))
    }
}

/// The engine for a scene: the simulation prepared (deposit, inscription) and ready
/// to run its first phase.
pub fn build(scene: &Scene) -> Result<Box<dyn Engine>, EngineError> {
    Simulation::new(scene)
        .map(|s| Box::new(s) as Box<dyn Engine>)
        .map_err(EngineError::Build)
}

/// The live simulation recording its session as it runs (see [`Recording`]): each
/// accepted action is logged at its step, a frame is written every
/// [`RecordPolicy::frame_every`] steps and at each phase end, gauge rows every
/// [`RecordPolicy::gauges_every`] steps. If writing fails (disk full, folder
/// removed), the simulation goes on unrecorded and the failure is told once.
pub struct RecordedSimulation {
    sim: Simulation,
    recording: Option<Recording>,
    dir: PathBuf,
    failure: Option<String>,
    notice: Option<String>,
}

impl RecordedSimulation {
    /// Starts recording `sim` (freshly built from `scene`, nothing applied yet) into the new
    /// session folder `dir`; the first frame is written at once.
    pub fn start(
        scene: &Scene,
        mut sim: Simulation,
        dir: &Path,
        policy: RecordPolicy,
    ) -> Result<RecordedSimulation, crate::session::SessionError> {
        let recording =
            Recording::create(dir, scene, &mut sim, rayon::current_num_threads(), policy)?;
        Ok(RecordedSimulation {
            sim,
            recording: Some(recording),
            dir: dir.to_path_buf(),
            failure: None,
            notice: None,
        })
    }

    /// The session folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    fn check(&mut self, r: Result<(), crate::session::SessionError>) {
        if let Err(e) = r {
            let why = format!("recording stopped: {e}");
            self.recording = None;
            self.notice = Some(why.clone());
            self.failure = Some(why);
        }
    }
}

impl Drop for RecordedSimulation {
    fn drop(&mut self) {
        // Leaving the explorer closes the session with a last frame.
        if let Some(r) = self.recording.take() {
            let _ = r.finish(&mut self.sim);
        }
    }
}

impl Engine for RecordedSimulation {
    fn trouble(&self) -> Option<crate::sim::run::StepError> {
        self.sim.trouble()
    }
    fn step(&mut self) -> StepReport {
        let report = Simulation::step(&mut self.sim);
        if let Some(r) = self.recording.as_mut() {
            let res = r.after_step(&mut self.sim);
            self.check(res);
        }
        report
    }
    fn apply(&mut self, a: Action) -> Result<(), String> {
        Simulation::apply(&mut self.sim, a).map_err(|e| e.to_string())?;
        if let Some(r) = self.recording.as_mut() {
            let res = r.action(&self.sim, &a);
            self.check(res);
        }
        Ok(())
    }
    fn snapshot(&self) -> Snapshot {
        self.sim.snapshot()
    }
    fn gauges(&mut self) -> Gauges {
        self.sim.gauges()
    }
    fn phase_done(&self) -> bool {
        Engine::phase_done(&self.sim)
    }
    fn save(&mut self) -> Result<PathBuf, String> {
        if let Some(why) = &self.failure {
            return Err(why.clone());
        }
        if let Some(r) = self.recording.as_mut() {
            let res = r.sync(&mut self.sim);
            self.check(res);
        }
        match &self.failure {
            Some(why) => Err(why.clone()),
            None => Ok(self.dir.clone()),
        }
    }
    fn take_notice(&mut self) -> Option<String> {
        self.notice.take()
    }
    fn overlay(&mut self) -> Option<StateOverlay> {
        Some(overlay_of(&mut self.sim))
    }
}
