//! The update stage of MD: symplectic Euler in its leapfrog form (kick, then drift),
//! `v ← v_free + dt F(x, v)/m`, `x ← x + dt v`, and the same for spins and angles;
//! `v_free` is the velocity the effects gave (gravity, damping) and `F` the contact
//! forces of the force pass. Spins are not kicked when nothing can make a body spin
//! (frictionless disks).
//!
//! Positions follow exactly the velocity Verlet trajectory (symplectic, time-reversible
//! for conservative forces, one force evaluation per step), and the stored velocity is
//! the half-step velocity `v_{n+1/2}`. **(choice)** Over velocity Verlet proper it needs
//! no stored accelerations, so `World` + `ContactSet` alone resume a run bit for bit;
//! the price is that the dashpot sees the velocity half a step late, an O(dt) error in
//! the restitution coefficient: collisions are a little more dissipative than the
//! formula says (see the integration tests).
//!
//! Walls: each moves with the free motion its drive gives; a `Pressure` wall (mass
//! `Wall::mass`, pushed inwards by `p × wall_length`) is also kicked by the particles'
//! reaction, by the same scheme. `Wall::reaction` is the particles' force on the wall
//! along its axis. Integration is per body, in chunks of any size: the same result on
//! any number of threads.

use super::MdSolver;
use super::forces::{PassTotals, gather};
use crate::contact::ContactSet;
use crate::effect::FreeMotion;
use crate::math::Real;
use crate::solver::UpdateOutcome;
use crate::world::World;
use rayon::prelude::*;

/// Bodies per chunk of the per-body passes (circles, integration): any size gives the
/// same result.
pub(super) const INTEGRATION_CHUNK: usize = 1024;

impl MdSolver {
    /// The update: symplectic Euler (kick, then drift) of the bodies from their free
    /// velocities plus the contact forces, the walls from their free motion plus the
    /// particles' reaction; the new contact set takes the force pass's points.
    pub(super) fn kick_and_drift(
        &mut self,
        world: &mut World,
        contacts: &mut ContactSet,
        motion: &FreeMotion,
    ) -> UpdateOutcome {
        let dt = motion.dt;
        let PassTotals {
            reaction,
            max_overlap,
            rotate,
        } = self.pass;
        let ws = &mut self.ws;

        // Walls.
        let mut non_finite = false;
        for (k, w) in world.walls.iter_mut().enumerate() {
            let m = motion.walls[k];
            w.reaction = reaction[k];
            w.velocity = if m.inverse_mass == 0.0 {
                m.free
            } else {
                m.free + dt * reaction[k] * m.inverse_mass
            };
            w.coordinate += dt * w.velocity;
            non_finite |= !(w.coordinate.is_finite() && w.velocity.is_finite());
        }

        // Bodies: kick then drift.
        let free = motion.bodies();
        let b = &mut world.bodies;
        let (force, torque) = (&ws.force, &ws.torque);
        let parallel = ws.parallel;
        let min_len = if parallel { 1 } else { usize::MAX };
        let mut integrate = || {
            b.position
                .par_chunks_mut(INTEGRATION_CHUNK)
                .with_min_len(min_len)
                .zip(b.velocity.par_chunks_mut(INTEGRATION_CHUNK))
                .zip(b.angle.par_chunks_mut(INTEGRATION_CHUNK))
                .zip(b.spin.par_chunks_mut(INTEGRATION_CHUNK))
                .enumerate()
                .map(|(c, (((x, v), th), w))| {
                    let base = c * INTEGRATION_CHUNK;
                    let mut check: Real = 0.0;
                    for k in 0..x.len() {
                        let i = base + k;
                        if let Some((fv, fw)) = free {
                            v[k] = fv[i];
                            w[k] = fw[i];
                        }
                        v[k] += dt * (force[i] / b.mass[i]);
                        x[k] += dt * v[k];
                        if rotate {
                            w[k] += dt * (torque[i] / b.inertia[i]);
                        }
                        th[k] += dt * w[k];
                        check += x[k].x + x[k].y + v[k].x + v[k].y + w[k];
                    }
                    !check.is_finite()
                })
                .reduce(|| false, |p, q| p | q)
        };
        // The contact set's gathering (parallel path) and the integration are
        // independent: one fork–join for both.
        let (outs, points, state) = (&ws.outs[..ws.pending], &mut ws.points, &mut ws.state);
        let mut gather = || {
            if !outs.is_empty() {
                gather(outs, points, state);
            }
        };
        let body_non_finite = if parallel {
            rayon::join(gather, integrate).1
        } else {
            gather();
            integrate()
        };
        std::mem::swap(&mut contacts.points, &mut ws.points);
        std::mem::swap(&mut contacts.state, &mut ws.state);
        non_finite |= body_non_finite || !max_overlap.is_finite();
        UpdateOutcome {
            max_overlap,
            non_finite,
            contacts: contacts.len(),
        }
    }
}
