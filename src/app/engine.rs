//! The [`Engine`]: what the explorer needs from a running simulation, and [`build`],
//! the one place where a scene becomes an engine.
//!
//! The app is generic over this small trait so that it does not depend on how the
//! simulation is put together; `sim::Simulation` implements it. This module does not
//! step anything by itself and knows nothing about terminals.

use crate::measure::Gauges;
use crate::scene::Scene;
use crate::sim::{Action, Simulation, Snapshot};
use crate::solver::StepReport;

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
}

/// Why no engine could be built for a scene.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EngineError {
    /// The scene could not be turned into a simulation.
    #[error("cannot start the simulation: {0}")]
    Build(String),
}

impl Engine for Simulation {
    fn step(&mut self) -> StepReport {
        Simulation::step(self)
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
}

/// The engine for a scene: the simulation prepared (deposit, inscription) and ready
/// to run its first phase.
pub fn build(scene: &Scene) -> Result<Box<dyn Engine>, EngineError> {
    Simulation::new(scene)
        .map(|s| Box::new(s) as Box<dyn Engine>)
        .map_err(|e| EngineError::Build(e.to_string()))
}
