//! The two time integrators and what they share: the [`StepReport`].
//!
//! * `cd`: contact dynamics (Moreau–Jean, θ-method, NLGS with exact Signorini–Coulomb).
//! * `md`: molecular dynamics (spring–dashpot contacts, explicit symplectic integration).
//!
//! A solver owns its parameters (with units and reasons) and a scratch workspace that
//! is never saved; the state it advances is `world::World` plus `contact::ContactSet`.
//! Inside a step nothing returns `Result`: numerical trouble is reported in the
//! [`StepReport`] and the caller stops the run with a clear message.

use crate::effect::EffectMask;
use crate::math::Real;
use serde::{Deserialize, Serialize};

/// What one step did and how well: read by gauges, the UI, tests and sessions.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StepReport {
    /// Index of the step just completed (world.step after it).
    pub step: u64,
    /// Solver iterations (CD: NLGS sweeps; MD: 1).
    pub iterations: u32,
    /// Convergence norm reached (CD; 0 for MD).
    pub residual: Real,
    /// True if the tolerance was reached within the iteration cap (always true for MD).
    pub converged: bool,
    /// Largest interpenetration after the step (length, ≥ 0).
    pub max_overlap: Real,
    /// True if any position, velocity or impulse became non-finite.
    pub non_finite: bool,
    /// Contact points handled.
    pub contacts: usize,
    /// Effects that were computed during the step.
    pub effects: EffectMask,
}

pub mod cd;
