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
//! any number of threads. Like the disks' force pass, each chunk has an AVX2 instance,
//! taken where the CPU has it, with the same operations and bits.

use super::MdSolver;
use super::forces::{Load, PassTotals, gather};
use crate::contact::ContactSet;
use crate::effect::FreeMotion;
use crate::math::{Real, Vec2};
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
        let load = &ws.load[..];
        let parallel = ws.parallel;
        let min_len = if parallel { 1 } else { usize::MAX };
        let kick = Kick {
            load,
            mass: &b.mass,
            inertia: &b.inertia,
            free,
            dt,
            rotate,
        };
        let avx2 = ws.instructions >= super::Instructions::Avx2;
        let mut integrate = || {
            b.position
                .par_chunks_mut(INTEGRATION_CHUNK)
                .with_min_len(min_len)
                .zip(b.velocity.par_chunks_mut(INTEGRATION_CHUNK))
                .zip(b.angle.par_chunks_mut(INTEGRATION_CHUNK))
                .zip(b.spin.par_chunks_mut(INTEGRATION_CHUNK))
                .enumerate()
                .map(|(c, (((x, v), th), w))| {
                    let bodies = Chunk {
                        base: c * INTEGRATION_CHUNK,
                        x,
                        v,
                        th,
                        w,
                    };
                    if avx2 {
                        kick_chunk_avx2(bodies, &kick)
                    } else {
                        kick_chunk(bodies, &kick)
                    }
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

/// What the kick of every body reads: the contact forces and torques (`load`), masses and
/// moments of inertia, the free velocities and spins if the effects moved the bodies.
struct Kick<'a> {
    load: &'a [Load],
    mass: &'a [Real],
    inertia: &'a [Real],
    free: Option<(&'a [Vec2], &'a [Real])>,
    dt: Real,
    rotate: bool,
}

/// One chunk of bodies, `base..base + x.len()`: positions, velocities, angles, spins.
struct Chunk<'a> {
    base: usize,
    x: &'a mut [Vec2],
    v: &'a mut [Vec2],
    th: &'a mut [Real],
    w: &'a mut [Real],
}

/// Kick then drift of one chunk; true if a position, velocity or spin came out
/// non-finite. The loop is chosen once per chunk for whether the effects gave free
/// velocities and whether bodies spin, so it tests neither per body.
#[inline(always)]
fn kick_body(c: Chunk, k: &Kick) -> bool {
    match (k.free, k.rotate) {
        (None, false) => kick_loop::<false, false>(c, k, (&[], &[])),
        (None, true) => kick_loop::<false, true>(c, k, (&[], &[])),
        (Some(free), false) => kick_loop::<true, false>(c, k, free),
        (Some(free), true) => kick_loop::<true, true>(c, k, free),
    }
}

/// [`kick_body`] for given `FREE` (start from the free velocities and spins `free`)
/// and `ROTATE` (kick spins by the torques). Every array is cut to the chunk first (one
/// index check covers them). The non-finite test sums the values in two accumulators:
/// any infinite or NaN value makes the sums non-finite, whatever their grouping.
#[inline(always)]
fn kick_loop<const FREE: bool, const ROTATE: bool>(
    c: Chunk,
    k: &Kick,
    free: (&[Vec2], &[Real]),
) -> bool {
    let n = c.x.len();
    let r = c.base..c.base + n;
    let (x, v, th, w) = (c.x, &mut c.v[..n], &mut c.th[..n], &mut c.w[..n]);
    let load = &k.load[r.clone()];
    let (mass, inertia) = (&k.mass[r.clone()], &k.inertia[r.clone()]);
    let (fv, fw) = if FREE {
        (&free.0[r.clone()], &free.1[r])
    } else {
        (&free.0[..0], &free.1[..0])
    };
    let dt = k.dt;
    let mut check_xv = Vec2::zeros();
    let mut check_w: Real = 0.0;
    for i in 0..n {
        if FREE {
            v[i] = fv[i];
            w[i] = fw[i];
        }
        v[i] += dt * (load[i].force / mass[i]);
        x[i] += dt * v[i];
        if ROTATE {
            w[i] += dt * (load[i].torque / inertia[i]);
        }
        th[i] += dt * w[i];
        check_xv += x[i] + v[i];
        check_w += w[i];
    }
    !(check_xv.x + check_xv.y + check_w).is_finite()
}

/// [`kick_body`], baseline instructions.
fn kick_chunk(c: Chunk, k: &Kick) -> bool {
    kick_body(c, k)
}

/// [`kick_body`] compiled for AVX2 where the CPU has it (checked here: a cached load),
/// the same operations in the same order (no fused multiply–add), else the baseline.
fn kick_chunk_avx2(c: Chunk, k: &Kick) -> bool {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2, checked on the line above.
        return unsafe { kick_avx2(c, k) };
    }
    kick_body(c, k)
}

/// [`kick_body`] compiled for AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn kick_avx2(c: Chunk, k: &Kick) -> bool {
    kick_body(c, k)
}
