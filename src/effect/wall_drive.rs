//! Wall drives: what moves the four walls of the frame (`world::Drive`), the same for
//! both methods.
//!
//! It acts in the wall-drive stage and gives each wall its [`WallMotion`] over the step:
//! the velocity it starts with, its free velocity (driven, before the particles push
//! back) and its inverse mass along its axis, which tells the contact solve how the
//! wall answers a contact impulse:
//!
//! | drive | start | free velocity | inverse mass |
//! |---|---|---|---|
//! | `Fixed` | 0 | 0 | 0 (infinite mass) |
//! | `Velocity(v)` | `v` | `v` | 0 (imposed) |
//! | `Pressure(p)` | `v⁻` | `v⁻ + dt p L / m` (pushed inwards, `L` the wall's length) | `1 / m` |
//!
//! Without wall drives in a phase every wall is treated as fixed. The particles'
//! reaction enters after the contact solve, in each method's own update.

use super::Stage;
use crate::math::Real;
use crate::world::{Drive, Side, World};

/// A wall's motion along its axis over one step, as the drives set it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WallMotion {
    /// Velocity at the start of the step (length / time).
    pub start: Real,
    /// Velocity at the end of the step if no particle touched it (length / time).
    pub free: Real,
    /// Inverse mass along the axis (1 / mass): 0 when the motion is imposed.
    pub inverse_mass: Real,
}

/// The stage the wall drives act in.
pub const STAGE: Stage = Stage::WallDrives;

/// The motion of each wall (indexed by `Side as usize`) over a step of length `dt`;
/// every wall fixed when `drives` is false.
pub fn wall_motions(world: &World, drives: bool, dt: Real) -> [WallMotion; 4] {
    std::array::from_fn(|k| {
        let side = Side::ALL[k];
        let w = world.wall(side);
        match (drives, w.drive) {
            (true, Drive::Velocity(v)) => WallMotion {
                start: v,
                free: v,
                inverse_mass: 0.0,
            },
            (true, Drive::Pressure(p)) => {
                let force = p * world.wall_length(side) * side.inward_normal()[side.axis()];
                WallMotion {
                    start: w.velocity,
                    free: w.velocity + dt * force / w.mass,
                    inverse_mass: 1.0 / w.mass,
                }
            }
            _ => WallMotion::default(),
        }
    })
}
