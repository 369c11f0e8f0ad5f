//! The live [`Simulation`] as a [`Replayable`]: what recording, verification, resumption
//! and branching drive; and [`Recording`], the run loop's observer that records it.
//!
//! The layering is `sim ← session`, so the implementation lives here rather than in
//! `sim`. Everything a frame does not hold (the method and its knobs, the family and η
//! of the reference packing) is set by actions, which the session replays in order;
//! `restore` replaces the state only.

use super::{Manifest, Recorder, Replayable, SessionError};
use crate::contact::ContactSet;
use crate::scene::Scene;
use crate::sim::run::Observer;
use crate::sim::{Action, ActivePhase, Simulation};
use crate::solver::StepReport;
use crate::world::World;
use std::borrow::BorrowMut;
use std::ops::ControlFlow;
use std::path::Path;

impl Replayable for Simulation {
    fn apply(&mut self, action: &Action) -> Result<(), String> {
        Simulation::apply(self, *action).map_err(|e| e.to_string())
    }

    fn step(&mut self) {
        Simulation::step(self);
    }

    fn world(&self) -> &World {
        Simulation::world(self)
    }

    fn contacts(&self) -> &ContactSet {
        Simulation::contacts(self)
    }

    fn phase(&self) -> Option<&ActivePhase> {
        Simulation::phase(self)
    }

    fn restore(&mut self, world: World, contacts: ContactSet, phase: Option<ActivePhase>) {
        Simulation::restore(self, world, contacts, phase);
    }
}

/// When a live recording writes frames and gauge rows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RecordPolicy {
    /// A frame (the full state, compressed) every this many steps (default 500: a
    /// 300-particle frame is a few tens of kB, so a long explorer session stays in
    /// megabytes, and a crash loses at most 500 steps). Frames are also written when a
    /// phase reaches its end and when the user asks to save.
    pub frame_every: u64,
    /// A gauge row every this many steps (default 50, as `grains run` samples).
    pub gauges_every: u64,
}

impl Default for RecordPolicy {
    fn default() -> Self {
        RecordPolicy {
            frame_every: 500,
            gauges_every: 50,
        }
    }
}

/// A session being recorded from a live [`Simulation`] as it runs: actions as they
/// are applied, a frame every [`RecordPolicy::frame_every`] steps (and at each phase
/// end), a gauge row every [`RecordPolicy::gauges_every`] steps. Each frame syncs the
/// log and the gauges to disk, so a crash loses at most the steps since the last frame.
#[derive(Debug)]
pub struct Recording {
    rec: Recorder,
    policy: RecordPolicy,
    last_frame: Option<u64>,
    last_gauges: Option<u64>,
    phase_done: bool,
}

impl Recording {
    /// Starts a root session of `sim`, built from `scene`, in `dir` (which must not hold files),
    /// with a first frame and gauge row of the current state. `threads` is the worker
    /// thread count the simulation runs on (determinism is promised for the same one).
    pub fn create(
        dir: &Path,
        scene: &Scene,
        sim: &mut Simulation,
        threads: usize,
        policy: RecordPolicy,
    ) -> Result<Recording, SessionError> {
        let manifest = Manifest::new(scene, threads);
        let rec = Recorder::create(dir, &manifest)?;
        let mut r = Recording::continue_with(rec, sim, policy);
        r.gauges(sim)?;
        r.frame(sim)?;
        Ok(r)
    }

    /// Continues a recorder already holding the state of `sim` (e.g. a branch just
    /// made by [`super::branch`], whose frame is in the log).
    pub fn continue_with(rec: Recorder, sim: &Simulation, policy: RecordPolicy) -> Recording {
        let has_frame = rec.frames() > 0;
        Recording {
            rec,
            policy: RecordPolicy {
                frame_every: policy.frame_every.max(1),
                gauges_every: policy.gauges_every.max(1),
            },
            last_frame: has_frame.then(|| sim.world().step),
            last_gauges: None,
            phase_done: sim.phase().is_some_and(|p| p.done),
        }
    }

    /// The session folder.
    pub fn dir(&self) -> &Path {
        self.rec.dir()
    }

    /// Frames written so far.
    pub fn frames(&self) -> usize {
        self.rec.frames()
    }

    /// Bytes of log written so far.
    pub fn log_bytes(&self) -> u64 {
        self.rec.log_bytes()
    }

    /// Records an action that `sim` has just accepted (at its current step).
    pub fn action(&mut self, sim: &Simulation, action: &Action) -> Result<(), SessionError> {
        self.rec.record_action(sim.world().step, action)?;
        // A new phase may end again: watch for its end.
        self.phase_done = sim.phase().is_some_and(|p| p.done);
        Ok(())
    }

    /// Call after each step of `sim`: writes the gauge row and the frame when due.
    pub fn after_step(&mut self, sim: &mut Simulation) -> Result<(), SessionError> {
        let step = sim.world().step;
        let done = sim.phase().is_some_and(|p| p.done);
        let phase_ended = done && !self.phase_done;
        self.phase_done = done;
        if step.is_multiple_of(self.policy.gauges_every) || phase_ended {
            self.gauges(sim)?;
        }
        if step.is_multiple_of(self.policy.frame_every) || phase_ended {
            self.frame(sim)?;
        }
        Ok(())
    }

    /// Writes a frame of the current state (unless one was written at this step) and
    /// syncs everything to disk: the session is complete up to now.
    pub fn sync(&mut self, sim: &mut Simulation) -> Result<(), SessionError> {
        if self.last_gauges != Some(sim.world().step) {
            self.gauges(sim)?;
        }
        self.frame(sim)
    }

    /// [`Recording::sync`], then closes the session.
    pub fn finish(mut self, sim: &mut Simulation) -> Result<(), SessionError> {
        self.sync(sim)?;
        self.rec.finish()
    }

    fn frame(&mut self, sim: &Simulation) -> Result<(), SessionError> {
        let step = sim.world().step;
        if self.last_frame != Some(step) {
            self.rec.record_state(sim)?;
            self.last_frame = Some(step);
        }
        Ok(())
    }

    fn gauges(&mut self, sim: &mut Simulation) -> Result<(), SessionError> {
        let step = sim.world().step;
        let g = sim.gauges();
        self.rec
            .record_gauges(step, sim.world().time, &g, &sim.strains())?;
        self.last_gauges = Some(step);
        Ok(())
    }
}

/// A recording observes any run of a [`Simulation`] (bare, or inside a wrapper that
/// lends it): after each step it writes what [`Recording::after_step`] says is due.
impl<S: BorrowMut<Simulation>, E: From<SessionError>> Observer<S, E> for Recording {
    fn observe(&mut self, sim: &mut S, _: &StepReport) -> Result<ControlFlow<()>, E> {
        self.after_step(sim.borrow_mut())?;
        Ok(ControlFlow::Continue(()))
    }
}
