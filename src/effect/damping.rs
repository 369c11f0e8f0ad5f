//! Viscous damping: a drag force `−c m v` and torque `−c I ω` on every particle, the
//! same for both methods.
//!
//! It acts in the external-force stage, after gravity, on the free velocity the body
//! brings into the step: `v_free ← v_free / (1 + c dt)`, `ω_free ← ω_free / (1 + c dt)`
//! (backward Euler of `dv/dt = −c v`). **(choice)** The implicit form over the explicit
//! `v (1 − c dt)`: it is unconditionally stable and never reverses a velocity, whatever
//! `c dt` (the explicit form overshoots for `c dt > 1` and diverges beyond 2); for
//! `c dt ≪ 1` the two agree to `O((c dt)²)`. Contact forces act after it, undamped, so
//! a static equilibrium is the same with or without damping. A scene without damping
//! never reaches this code.

use super::Stage;
use crate::math::{Real, Vec2};
use serde::{Deserialize, Serialize};

/// Global viscous damping of particle motion: a force `−c m v` and torque `−c I ω`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Damping {
    /// Rate `c` (1 / time).
    pub rate: Real,
}

impl Damping {
    /// The stage of the step it acts in.
    pub const STAGE: Stage = Stage::ExternalForces;

    /// Damps every particle's free velocity and spin over a step of length `dt`.
    pub fn apply(&self, dt: Real, velocity: &mut [Vec2], spin: &mut [Real]) {
        let c = 1.0 / (1.0 + self.rate * dt);
        for v in velocity {
            v.x *= c;
            v.y *= c;
        }
        for w in spin {
            *w *= c;
        }
    }
}
