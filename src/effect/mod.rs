//! The physical effects a scene may switch on, one file each, and the stages of a time
//! step they act in. An effect that a scene does not declare is never computed: its code
//! is not reached, and the [`EffectMask`] of each step report says which effects ran.
//!
//! | effect | file | stage | what it does |
//! |---|---|---|---|
//! | [`Gravity`] | `gravity.rs` | external forces | `dt g` added to each particle's free velocity |
//! | [`Damping`] | `damping.rs` | external forces | the free velocity and spin divided by `1 + c dt` |
//! | wall drives | `wall_drive.rs` | wall drives | each wall's start and free velocity, inverse mass |
//! | [`Friction`] | `friction.rs` | contact solve | the Coulomb coefficient the contact laws use |
//!
//! The body effects write into one shared per-body buffer, [`FreeMotion`]: the velocity
//! each particle would have at the end of the step if nothing touched it. Both solvers
//! read it (CD as the free velocity of its NLGS, MD as the velocity its kick adds the
//! contact forces to), so each effect is written once for both methods. The contact
//! forces themselves are the solvers' business (`solver`), and so is the time scheme
//! that turns velocities into positions.
//!
//! What a phase declares is validated once ([`Effects::validated`]): a friction whose
//! coefficients are all zero is no friction. The mask is decided from the validated
//! effects, so CD and MD report the same mask for the same scene.

pub mod damping;
pub mod friction;
pub mod gravity;
pub mod wall_drive;

pub use damping::Damping;
pub use friction::Friction;
pub use gravity::Gravity;
pub use wall_drive::{WallMotion, wall_motions};

use crate::math::{Real, Vec2};
use crate::world::Bodies;
use serde::{Deserialize, Serialize};

/// The stages of one time step, in the order the solvers run them (`solver::step`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Stage {
    /// Find the contact points (CD: every gap below the alert distance; MD: refresh the
    /// neighbour list). First, because the step's length may depend on them; it reads
    /// positions only, so running it before the free velocities changes nothing else.
    Detect,
    /// Choose the step's length: the method's time step, or less under CD's step control.
    TimeStep,
    /// Body effects (gravity, damping) set each particle's free velocity.
    ExternalForces,
    /// Wall drives set each wall's free motion.
    WallDrives,
    /// The contact impulses (CD) or forces (MD), friction included where declared.
    ContactSolve,
    /// Advance positions, angles and walls with the method's time scheme.
    Update,
    /// Count time and steps and write the step report.
    Finalize,
}

impl Stage {
    /// Every stage, in the order of a step.
    pub const ALL: [Stage; 7] = [
        Stage::Detect,
        Stage::TimeStep,
        Stage::ExternalForces,
        Stage::WallDrives,
        Stage::ContactSolve,
        Stage::Update,
        Stage::Finalize,
    ];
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
    /// The effects as they will run: a friction with every coefficient zero is no
    /// friction (so no tangential work is done and no disk is made to spin). Validating
    /// twice changes nothing.
    pub fn validated(self) -> Effects {
        Effects {
            friction: self.friction.filter(Friction::acts),
            ..self
        }
    }

    /// The friction coefficient at a contact against a wall or a particle, 0 without
    /// friction.
    pub fn mu(&self, against_wall: bool) -> Real {
        self.friction.map_or(0.0, |f| f.mu(against_wall))
    }

    /// True if some body effect (gravity, damping) acts in the external-force stage.
    pub fn acts_on_bodies(&self) -> bool {
        self.gravity.is_some() || self.damping.is_some()
    }

    /// The mask of the effects that run (call on validated effects).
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

/// The motion the effects give the bodies over one step, before any contact: each
/// particle's free velocity and spin (the one per-body increment every body effect adds
/// to) and each wall's [`WallMotion`]. Scratch space, never saved.
#[derive(Clone, Debug, Default)]
pub struct FreeMotion {
    /// The step's length (time).
    pub dt: Real,
    velocity: Vec<Vec2>,
    spin: Vec<Real>,
    /// False when no body effect is declared: the free velocities are then the bodies'
    /// own, and nothing was copied or computed.
    bodies_moved: bool,
    /// The walls' motion, indexed by `Side as usize`.
    pub walls: [WallMotion; 4],
}

impl FreeMotion {
    /// The external-force stage: the particles' free velocities over a step of length
    /// `dt`, gravity first, then damping. Without a body effect it does nothing.
    pub fn external_forces(&mut self, bodies: &Bodies, effects: &Effects, dt: Real) {
        self.dt = dt;
        self.bodies_moved = effects.acts_on_bodies();
        if !self.bodies_moved {
            return;
        }
        self.velocity.clear();
        self.velocity.extend_from_slice(&bodies.velocity);
        self.spin.clear();
        self.spin.extend_from_slice(&bodies.spin);
        if let Some(g) = effects.gravity {
            g.apply(dt, &mut self.velocity);
        }
        if let Some(d) = effects.damping {
            d.apply(dt, &mut self.velocity, &mut self.spin);
        }
    }

    /// The free velocities and spins, or `None` when they are the bodies' own.
    pub fn bodies(&self) -> Option<(&[Vec2], &[Real])> {
        self.bodies_moved
            .then_some((&self.velocity[..], &self.spin[..]))
    }

    /// Both effect stages at once, for a step of length `dt` (benchmarks and studies
    /// that prepare a solve by hand).
    pub fn of(world: &crate::world::World, effects: &Effects, dt: Real) -> FreeMotion {
        let mut m = FreeMotion::default();
        m.external_forces(&world.bodies, effects, dt);
        m.walls = wall_motions(world, effects.wall_drives, dt);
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
