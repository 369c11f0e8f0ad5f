//! Gravity: a uniform body force `m g` on every particle, the same for both methods.
//!
//! It acts in the external-force stage: over a step of length `dt` it adds `dt g` to
//! each particle's free velocity (the explicit impulse of a constant force, exact for
//! it). Walls feel no gravity. A scene without gravity never reaches this code.

use super::Stage;
use crate::math::{Real, Vec2};
use serde::{Deserialize, Serialize};

/// Uniform gravity.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Gravity {
    /// Acceleration (length / time²), e.g. `(0, −1)`.
    pub acceleration: Vec2,
}

impl Gravity {
    /// The stage of the step it acts in.
    pub const STAGE: Stage = Stage::ExternalForces;

    /// Adds the step's velocity increment `dt g` to every particle's free velocity.
    pub fn apply(&self, dt: Real, velocity: &mut [Vec2]) {
        let g = self.acceleration;
        for v in velocity {
            v.x += dt * g.x;
            v.y += dt * g.y;
        }
    }
}
