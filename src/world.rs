//! The serialisable state of a simulation: bodies (structure of arrays), the four
//! walls and their drives, time, step count and the RNG state.
//!
//! Everything a session must save to resume bit-for-bit lives here or in the contact
//! set (`contact::ContactSet`); grids, buffers and solver scratch space live in
//! workspaces that are never saved. This module does no physics: it holds state and
//! answers simple geometric questions about the frame of walls.

use crate::math::{Real, Rng64, Vec2, rng};
use crate::shape::Shape;
use serde::{Deserialize, Serialize};

/// Identifies a body in a contact: a particle index `0..N`, or one of the four walls
/// (`WALL_BASE + side`). Particles are numbered below `WALL_BASE`.
pub type BodyId = u32;

/// First wall id: walls are `WALL_BASE + Side as u32`. Particle indices must stay below
/// it (2²⁶ − 4 ≈ 67 million particles), which lets contact keys pack two ids in 52 bits.
pub const WALL_BASE: BodyId = (1 << 26) - 4;

/// True if the id is a wall.
#[inline(always)]
pub fn is_wall(id: BodyId) -> bool {
    id >= WALL_BASE
}

/// The four walls of the rectangular frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Side {
    /// y = bottom coordinate; particles above it.
    Bottom = 0,
    /// x = right coordinate; particles to its left.
    Right = 1,
    /// y = top coordinate; particles below it.
    Top = 2,
    /// x = left coordinate; particles to its right.
    Left = 3,
}

impl Side {
    /// All sides, in id order.
    pub const ALL: [Side; 4] = [Side::Bottom, Side::Right, Side::Top, Side::Left];

    /// The side of a wall id.
    pub fn of(id: BodyId) -> Side {
        Side::ALL[(id - WALL_BASE) as usize]
    }

    /// This wall's body id.
    pub fn id(self) -> BodyId {
        WALL_BASE + self as u32
    }

    /// Unit normal pointing from the wall into the box (towards the particles).
    pub fn inward_normal(self) -> Vec2 {
        match self {
            Side::Bottom => Vec2::new(0.0, 1.0),
            Side::Right => Vec2::new(-1.0, 0.0),
            Side::Top => Vec2::new(0.0, -1.0),
            Side::Left => Vec2::new(1.0, 0.0),
        }
    }

    /// The coordinate axis the wall moves along: 0 for x (left, right), 1 for y.
    pub fn axis(self) -> usize {
        match self {
            Side::Bottom | Side::Top => 1,
            Side::Left | Side::Right => 0,
        }
    }

    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Side::Bottom => "bottom",
            Side::Right => "right",
            Side::Top => "top",
            Side::Left => "left",
        }
    }
}

/// How a wall moves.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Drive {
    /// Does not move.
    Fixed,
    /// Moves at an imposed velocity along its axis (length / time, signed in the axis
    /// direction: a top wall moving down has a negative value).
    Velocity(Real),
    /// Pushed inwards by `pressure × current length` (pressure: force / length in 2D);
    /// its motion follows from that force and the contact forces through its mass.
    Pressure(Real),
}

/// One wall of the frame: an axis-aligned line that moves along its normal.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Wall {
    /// Which wall.
    pub side: Side,
    /// Its position: y for bottom/top, x for left/right (length).
    pub coordinate: Real,
    /// Velocity along its axis (length / time), +x or +y.
    pub velocity: Real,
    /// How it is driven.
    pub drive: Drive,
    /// Mass used when the wall is force-driven (mass). See [`World::enclosing`].
    pub mass: Real,
    /// Force the particles exerted on the wall during the last step, along its axis
    /// (force), e.g. negative for the bottom wall under a load from above.
    pub reaction: Real,
}

/// Bodies as a structure of arrays: index `i` of every array is particle `i`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Bodies {
    /// Shapes (body frame, centroid at the origin).
    pub shape: Vec<Shape>,
    /// Centroid positions (length).
    pub position: Vec<Vec2>,
    /// Orientations (rad, counter-clockwise).
    pub angle: Vec<Real>,
    /// Centroid velocities (length / time).
    pub velocity: Vec<Vec2>,
    /// Angular velocities (rad / time, counter-clockwise).
    pub spin: Vec<Real>,
    /// Masses (mass).
    pub mass: Vec<Real>,
    /// Moments of inertia about the centroid (mass · length²).
    pub inertia: Vec<Real>,
}

impl Bodies {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.shape.len()
    }
    /// True if there are no particles.
    pub fn is_empty(&self) -> bool {
        self.shape.is_empty()
    }
}

/// Everything that defines the mechanical state at a step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct World {
    /// The particles.
    pub bodies: Bodies,
    /// The walls, indexed by `Side as usize`.
    pub walls: [Wall; 4],
    /// Areal density of the particles (mass / length²).
    pub density: Real,
    /// Simulated time (time units).
    pub time: Real,
    /// Steps done.
    pub step: u64,
    /// The random number generator's state (for anything random after preparation).
    pub rng: Rng64,
}

/// A force-driven wall's mass in units of the mass of one row of grains,
/// `√N × ⟨m⟩`. (choice) Heavy enough that the wall does not rattle against single
/// grains, light enough that it follows the packing quasi-statically; the CD
/// literature uses walls of the order of a row of grains. Documented in the README.
pub const WALL_MASS_RATIO: Real = 1.0;

impl World {
    /// A world holding particles at rest (shapes, centres, orientations) inside walls
    /// that enclose the rectangle `[0, width] × [0, height]` exactly, all fixed; its
    /// random generator is seeded from `seed`. Scenes set the drives; `sim` builds a
    /// world from a prepared packing with it.
    pub fn enclosing(
        shapes: &[Shape],
        centres: &[Vec2],
        angles: &[Real],
        (width, height): (Real, Real),
        density: Real,
        seed: u64,
    ) -> World {
        let n = shapes.len();
        let mass: Vec<Real> = shapes.iter().map(|s| s.mass(density)).collect();
        let inertia: Vec<Real> = shapes.iter().map(|s| s.inertia(density)).collect();
        let mean_mass = mass.iter().sum::<Real>() / n.max(1) as Real;
        let wall = |side: Side, coordinate: Real| Wall {
            side,
            coordinate,
            velocity: 0.0,
            drive: Drive::Fixed,
            mass: WALL_MASS_RATIO * mean_mass * (n as Real).sqrt(),
            reaction: 0.0,
        };
        World {
            bodies: Bodies {
                shape: shapes.to_vec(),
                position: centres.to_vec(),
                angle: angles.to_vec(),
                velocity: vec![Vec2::zeros(); n],
                spin: vec![0.0; n],
                mass,
                inertia,
            },
            walls: [
                wall(Side::Bottom, 0.0),
                wall(Side::Right, width),
                wall(Side::Top, height),
                wall(Side::Left, 0.0),
            ],
            density,
            time: 0.0,
            step: 0,
            rng: rng(seed, 3),
        }
    }

    /// The wall on a side.
    pub fn wall(&self, side: Side) -> &Wall {
        &self.walls[side as usize]
    }

    /// Inner width of the frame, right − left (length).
    pub fn frame_width(&self) -> Real {
        self.walls[Side::Right as usize].coordinate - self.walls[Side::Left as usize].coordinate
    }

    /// Inner height of the frame, top − bottom (length).
    pub fn frame_height(&self) -> Real {
        self.walls[Side::Top as usize].coordinate - self.walls[Side::Bottom as usize].coordinate
    }

    /// Length of a wall between the two walls perpendicular to it (length): what a
    /// pressure acts on.
    pub fn wall_length(&self, side: Side) -> Real {
        match side.axis() {
            1 => self.frame_width(),
            _ => self.frame_height(),
        }
    }

    /// Area inside the walls (length²).
    pub fn frame_area(&self) -> Real {
        self.frame_width() * self.frame_height()
    }

    /// Mean particle diameter ⟨2R⟩ (length).
    pub fn mean_diameter(&self) -> Real {
        let n = self.bodies.len().max(1) as Real;
        2.0 * self
            .bodies
            .shape
            .iter()
            .map(|s| s.circumradius())
            .sum::<Real>()
            / n
    }
}
