//! The physical effects a scene may switch on. An effect that a scene does not declare
//! is never computed: the solvers read [`Effects`] and skip every term whose effect is
//! `None` (no gravity term, no tangential work when there is no friction), and the
//! [`EffectMask`] in each step report says which effects ran.
//!
//! | effect | stage of the step | what it does |
//! |---|---|---|
//! | [`Gravity`] | external forces | uniform body force `m g` |
//! | [`Friction`] | contact solve | Coulomb friction (CD: exact cone; MD: capped spring) |
//! | wall drives | external forces / wall update | pressure- or velocity-driven walls (`world::Drive`) |
//! | [`Damping`] | external forces | viscous drag on particle velocities (MD compaction aid) |
//!
//! This module holds the declarations and their parameters; the solvers apply them.

use crate::math::{Real, Vec2};
use serde::{Deserialize, Serialize};

/// Uniform gravity.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Gravity {
    /// Acceleration (length / time²), e.g. `(0, −1)`.
    pub acceleration: Vec2,
}

/// Coulomb friction at contacts.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Friction {
    /// Friction coefficient μ between particles (the benchmark's shear: 0.5).
    pub particle: Real,
    /// Friction coefficient between particles and walls (the benchmark: 0).
    pub wall: Real,
}

/// Global viscous damping of particle motion: a force `−c m v` and torque `−c I ω`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Damping {
    /// Rate `c` (1 / time).
    pub rate: Real,
}

/// The effects of a phase. `None` means the effect does not exist for this phase.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Effects {
    /// Gravity, if declared.
    pub gravity: Option<Gravity>,
    /// Friction, if declared.
    pub friction: Option<Friction>,
    /// Wall drives (pressure or velocity) act; without it every wall stays where it is.
    pub wall_drives: bool,
    /// Viscous damping, if declared.
    pub damping: Option<Damping>,
}

impl Effects {
    /// The friction coefficient against body `b` (a particle or a wall), 0 without friction.
    pub fn mu(&self, b_is_wall: bool) -> Real {
        match self.friction {
            Some(f) if b_is_wall => f.wall,
            Some(f) => f.particle,
            None => 0.0,
        }
    }

    /// The mask of declared effects.
    pub fn mask(&self) -> EffectMask {
        let mut m = EffectMask::default();
        if self.gravity.is_some() {
            m.insert(EffectMask::GRAVITY);
        }
        if self.friction.is_some() {
            m.insert(EffectMask::FRICTION);
        }
        if self.wall_drives {
            m.insert(EffectMask::WALL_DRIVES);
        }
        if self.damping.is_some() {
            m.insert(EffectMask::DAMPING);
        }
        m
    }
}

/// A set of effects, as recorded in a step report.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct EffectMask(pub u8);

impl EffectMask {
    /// Gravity term computed.
    pub const GRAVITY: EffectMask = EffectMask(1);
    /// Tangential (friction) work done at contacts.
    pub const FRICTION: EffectMask = EffectMask(2);
    /// Wall drives applied.
    pub const WALL_DRIVES: EffectMask = EffectMask(4);
    /// Damping applied.
    pub const DAMPING: EffectMask = EffectMask(8);

    /// Adds an effect.
    pub fn insert(&mut self, e: EffectMask) {
        self.0 |= e.0;
    }
    /// True if `e` is in the set.
    pub fn contains(self, e: EffectMask) -> bool {
        self.0 & e.0 == e.0
    }
    /// Names of the effects in the set.
    pub fn names(self) -> Vec<&'static str> {
        [
            (EffectMask::GRAVITY, "gravity"),
            (EffectMask::FRICTION, "friction"),
            (EffectMask::WALL_DRIVES, "wall-drives"),
            (EffectMask::DAMPING, "damping"),
        ]
        .iter()
        .filter(|(m, _)| self.contains(*m))
        .map(|(_, n)| *n)
        .collect()
    }
}
