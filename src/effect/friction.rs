//! Coulomb friction at contacts.
//!
//! It acts in the contact-solve stage, through each method's tangential contact law
//! (`law`): CD solves the exact Coulomb cone at every point, MD caps an incremental
//! tangential spring at `μ f_n`. This file holds its coefficients and the one rule the
//! solvers ask of it, the coefficient against a body. A friction declared with both
//! coefficients zero is validated into no friction ([`super::Effects::validated`]), so
//! neither method then does any tangential work or spins disks.

use super::Stage;
use crate::math::Real;
use serde::{Deserialize, Serialize};

/// Coulomb friction at contacts.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Friction {
    /// Friction coefficient μ between particles (the benchmark's shear: 0.5).
    pub particle: Real,
    /// Friction coefficient between particles and walls (the benchmark: 0).
    pub wall: Real,
}

impl Friction {
    /// The stage of the step it acts in.
    pub const STAGE: Stage = Stage::ContactSolve;

    /// The coefficient at a contact whose second body is a wall or a particle.
    pub fn mu(&self, against_wall: bool) -> Real {
        if against_wall {
            self.wall
        } else {
            self.particle
        }
    }

    /// True if it can exert a force at all (some coefficient above zero).
    pub fn acts(&self) -> bool {
        // (choice) `!= 0` rather than `> 0`: a negative or NaN coefficient is kept, so
        // that the range check (`limits`) sees it instead of friction silently vanishing.
        self.particle != 0.0 || self.wall != 0.0
    }
}
