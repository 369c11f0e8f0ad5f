//! The simulation: world + contacts + effects + integrator + scratch, driven through
//! the phases of a scene (compaction, shear) and by user actions.
//!
//! [`Simulation::step`] advances one time step of the current phase; [`Simulation::snapshot`]
//! and [`Simulation::gauges`] read the state without touching it, so measuring never
//! changes a trajectory. User actions ([`Action`]) are the only way the explorer and
//! session replays change a running simulation; applied at the same steps they give
//! the same trajectory. This module does not draw, read files or know about terminals.

use crate::effect::Effects;
use crate::math::{Real, Vec2};
use crate::measure::Strains;
use crate::scene::{EndCriteria, PhaseKind};
use crate::shape::{Family, Shape};
use crate::solver::{Knob, StepReport};
use serde::{Deserialize, Serialize};

/// Why a simulation could not be built or changed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    /// The packing could not be prepared.
    #[error(transparent)]
    Packing(#[from] crate::packing::PackingError),
    /// The shape is not valid.
    #[error(transparent)]
    Shape(#[from] crate::shape::ShapeError),
    /// The integrator refused its parameters.
    #[error("{0}")]
    Solver(String),
}

/// A user action on a running simulation; recorded in sessions with its step.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Action {
    /// Re-inscribe the reference packing with this η and compact again.
    SetEta(Real),
    /// Re-inscribe with this family (at its default η if the current one is not valid)
    /// and compact again.
    SetFamily(Family),
    /// Start (or restart) isotropic compaction from the current state.
    Compact,
    /// Start biaxial shear from the current state.
    Shear,
    /// Switch method, keeping the state; contact history is reset.
    SetMethod(MethodKind),
    /// Set a knob of the current method.
    SetKnob(Knob, Real),
}

/// CD or MD.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum MethodKind {
    /// Contact dynamics.
    Cd,
    /// Molecular dynamics.
    Md,
}

impl MethodKind {
    /// "cd" or "md".
    pub fn name(self) -> &'static str {
        match self {
            MethodKind::Cd => "cd",
            MethodKind::Md => "md",
        }
    }
}

/// The phase the simulation is in.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ActivePhase {
    /// What it does.
    pub kind: PhaseKind,
    /// Its effects.
    pub effects: Effects,
    /// Its end criteria.
    pub end: EndCriteria,
    /// Step at which it started.
    pub start_step: u64,
    /// Frame size (W0, H0) when it started (strain reference).
    pub reference: (Real, Real),
    /// Packing fraction at the last end-criterion check.
    pub last_rho: Real,
    /// Time of the last end-criterion check.
    pub last_check: Real,
    /// True once its end criterion is met (or its step cap reached).
    pub done: bool,
    /// True if it ended by hitting the step cap rather than its criterion.
    pub capped: bool,
}

/// What a viewer needs of the state at a step (a copy: the viewer never holds a
/// reference into the running simulation).
#[derive(Clone, Debug)]
pub struct Snapshot {
    /// Steps done.
    pub step: u64,
    /// Simulated time (t0).
    pub time: Real,
    /// Family.
    pub family: Family,
    /// η.
    pub eta: Real,
    /// Method name.
    pub method: &'static str,
    /// Phase name ("compaction", "shear", or "idle").
    pub phase: &'static str,
    /// True once the phase reached its end criterion.
    pub phase_done: bool,
    /// Shapes.
    pub shapes: Vec<Shape>,
    /// Centres.
    pub positions: Vec<Vec2>,
    /// Orientations.
    pub angles: Vec<Real>,
    /// Lower-left corner of the frame.
    pub frame_min: Vec2,
    /// Upper-right corner of the frame.
    pub frame_max: Vec2,
    /// The last step's report.
    pub report: StepReport,
    /// Strains since the phase started.
    pub strains: Strains,
    /// Inertial number of the imposed shear (0 outside shear).
    pub inertial_number: Real,
    /// Time step (t0).
    pub time_step: Real,
    /// Knob values of the current method.
    pub knobs: Vec<(Knob, Real)>,
}
