//! Molecular dynamics (soft-particle DEM): linear spring–dashpot contacts with a
//! tangential spring history, integrated by an explicit symplectic scheme.
//!
//! # What a step does
//!
//! 1. **Neighbour list (Verlet skin).** Pairs of bodies (particle–particle and
//!    particle–wall) whose surfaces are closer than a skin `s` are listed, sorted by
//!    `(a, b)` — the order of contact keys. Disks are listed straight from the broad
//!    phase's grid (for a disk the bounding-circle test is the surface-gap test) and a
//!    wall test; other shapes by a full detection (`contact::Detector` with alert
//!    distance `s`). The list is rebuilt only when some surface point may have moved by
//!    more than `s / 2` since (bound: `|Δx| + R |Δθ|` per particle, `R` the circumradius,
//!    `|Δx|` for disks; particle + wall motion below `s` for particle–wall pairs): a pair
//!    left out was at least `s` apart and cannot have closed, so no contact is missed.
//!    The check runs at the start of every step, so bodies moved by hand are covered.
//! 2. **One force pass over the listed pairs, in fixed chunks of bodies.** For each pair
//!    in order: its exact contact points (gap < 0, alert 0) — disk–disk and disk–wall
//!    on positions and radii read directly, trimer lobes on circles placed once per step
//!    (the same points, features and arithmetic as `contact::narrow`), any other shape
//!    through the narrow-phase dispatcher; each point's state (tangential spring, age)
//!    taken from the previous contact set by an aligned walk (both are in key order, so
//!    a cursor that only moves forward finds it: no search, no sort, no merge); its
//!    force; the force and torques added to the two bodies at once; the point and its
//!    state written to the new contact set. The contact set therefore holds exactly the
//!    overlapping points. Each point of a side-to-side contact keeps its own spring.
//! 3. **Forces** from `law::md`: `f_n = kn δ + cn δ̇`, `cn = 2ζ√(m* kn)` (computed per
//!    pair when the list is built); tangential spring capped by Coulomb, only if
//!    friction is declared (otherwise no tangential work at all). Gravity only if
//!    declared, global viscous damping only if declared.
//! 4. **Walls**: `Fixed`, `Velocity` (imposed), `Pressure` (a wall of mass `Wall::mass`
//!    pushed inwards by `p × wall_length`, integrated by the same scheme);
//!    `Wall::reaction` is the particles' force on the wall along its axis.
//! 5. **Integration: symplectic Euler in its leapfrog form** (kick, then drift):
//!    `v ← v + dt F(x, v)/m`, `x ← x + dt v`. Positions follow exactly the velocity
//!    Verlet trajectory (symplectic, time-reversible for conservative forces, one force
//!    evaluation per step) and the stored velocity is the half-step velocity
//!    `v_{n+1/2}`. **(choice)** Over velocity Verlet proper it needs no stored
//!    accelerations, so `World` + `ContactSet` alone resume a run bit-for-bit; the price
//!    is that the dashpot sees the velocity half a step late, an O(dt) error in the
//!    restitution coefficient: below 1 % for ζ ≤ 0.7 at `dt = T_c / 1000`; at the
//!    default step −0.5 % at ζ = 0.05 to −5 % at ζ = 0.3, and 25–45 % of an already
//!    small rebound (e < 0.17) for ζ ≥ 0.5 (the collisions are a little more
//!    dissipative than the formula says; see the integration tests). Rotation (3 degrees
//!    of freedom per body) is skipped when nothing can make a body spin: frictionless
//!    disks.
//!
//! Contact forces are written into the contact state as impulses over the step
//! (`normal_impulse = f_n dt`, `tangent_impulse = f_t dt`, on body `b`, along `n` and
//! `perp(n)`), so gauges compute forces as impulse / dt for both solvers.
//! `StepReport::max_overlap` is the largest overlap seen by this step's force
//! evaluation, i.e. at the positions the step started from.
//!
//! # State, workspace and resuming
//! The tangential springs live in the `ContactSet` (state); the neighbour list, its
//! reference positions and every buffer live in the solver's workspace, never saved. A
//! resumed run builds a new list at its first step, so its rebuild schedule differs from
//! the uninterrupted run's — and that changes nothing: the list only decides which pairs
//! are *tested*; the points found, their order and every sum are the same for any list
//! that holds all touching pairs. This is tested bit for bit (a run rebuilding a much
//! larger skin every step; a resumed run; 1 and 2 threads).
//!
//! # Determinism and threads
//! The force pass runs over fixed chunks of `BODY_CHUNK` (256) consecutive bodies (the pairs
//! whose first body `a` lies in the chunk), in parallel with rayon when the pool has
//! more than one thread. A chunk sums, in key order, the forces of its pairs on its own
//! bodies (starting from zero); a contact whose second body lies in a later chunk is
//! kept aside and added after the pass, chunk after chunk: a fixed grouping that
//! depends neither on the thread count nor on the list. Wall reactions are summed per
//! chunk then in chunk order; integration is per body. Results are bit-identical
//! whatever the number of threads; on one thread the same chunks run in order and write
//! the new contact set in place (on more, each chunk writes its own buffer and the
//! buffers are copied end to end in parallel).
//!
//! This module does not: detect contacts itself beyond circles and walls (it calls
//! `contact`), give shapes other than disks and trimers a fast path (they go through
//! the narrow-phase dispatcher on listed pairs, without the side-to-side hysteresis
//! history), adapt the skin, reorder bodies for locality (bodies keep their order; a
//! deposited packing is spatially coherent), choose end criteria of a phase (the scene
//! does), or clip the dashpot (see `law::md`).

use crate::contact::{
    ContactPoint, ContactSet, Detector, PointState, broad, narrow, pair_of_key, point_key,
};
use crate::effect::{Effects, FreeMotion};
use crate::law::md::{Tangential, contact_time, dashpot, normal_force, tangential_force};
use crate::math::{Real, Vec2, cross, cross_scalar, perp, rotate_cs};
use crate::shape::{Family, Geometry, Shape, trimer_lobe_centres};
use crate::solver::{Integrator, Knob, SolveOutcome, StepReport, UpdateOutcome};
use crate::world::{Bodies, BodyId, Side, WALL_BASE, Wall, World, is_wall};
use rayon::prelude::*;

/// Default `kn / p0`. **(choice)** 10⁵: the typical overlap is `δ / ⟨d⟩ ≈ p0 / kn =
/// 10⁻⁵`. The shear strength still depends on the stiffness at 10⁴ and is at the rigid
/// (CD) limit at 10⁵ — measured on the benchmark (trimers A, η = 0.3, N = 1 000,
/// sin φ* over ε_yy 0.2–0.3): 0.381 at 10⁴, 0.410 at 10⁵, CD 0.411. The cost grows as
/// √(kn / p0) steps per unit of time (1.5e6 steps for that run).
pub const DEFAULT_STIFFNESS_RATIO: Real = 1e5;

/// Default fraction ζ of critical damping. **(choice)** 0.9: restitution
/// `e = exp(−ζπ/√(1−ζ²)) ≈ 1.5·10⁻³`, i.e. practically inelastic collisions, as the
/// benchmark asks (restitution ≈ 0), while staying below critical so the dashpot's
/// explicit stability bound, `2(√(1+ζ²) − ζ)/ω`, is not tightened further.
pub const DEFAULT_DAMPING_RATIO: Real = 0.9;

/// Default `kt / kn`. **(choice)** 1/3, the 2D analogue of the usual 2/7 for spheres:
/// for a disk contact the tangential spring acts on the inverse mass
/// `1/m + R²/I = 3/m`, so `kt = kn / 3` gives tangential and normal oscillations the
/// same period; neither mode then sets a shorter time step.
pub const DEFAULT_TANGENTIAL_RATIO: Real = 1.0 / 3.0;

/// Default time step as a fraction of the contact time `T_c = π √(m_min / kn)`.
/// **(choice)** 1/20: a particle–wall contact is resolved in 20 steps and a contact
/// between two of the lightest particles (reduced mass `m_min / 2`) in 14; this is a
/// factor ≈ 2.3 below the single-contact stability bound [`MdSolver::stability_limit`]
/// for disks, margin that covers the faster collective modes of a coordinated packing
/// (the kn/p0 = 10⁵ compaction test runs at this fraction).
pub const DEFAULT_TIME_STEP_FRACTION: Real = 1.0 / 20.0;

/// Default Verlet skin in units of the mean diameter ⟨d⟩. **(choice)** 0.05: with
/// 5 000 disks still moving after a partial compaction, the list lasted ≈ 120 steps
/// while holding ≈ 1.7 times as many pairs as there were contact points; compacted
/// (N = 1 000 and 5 000 disks or trimers, friction 0.5), it is rebuilt about once per
/// 1 000 steps and holds 1.25 (disks) or 0.9 (trimers, several points per pair) pairs
/// per contact point. A larger skin lists more pairs to test every step, a smaller one
/// rebuilds more often.
pub const DEFAULT_SKIN_RATIO: Real = 0.05;

/// Parameters of the MD solver. Units: lengths in ⟨d⟩ (the packing's units), forces in
/// force per unit thickness (2D), pressures in force / length.
///
/// This is what a scene's `[method.md]` validates into; its serialised form (a session's
/// manifest) uses the scene's key names, and keys missing there take the defaults.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct MdParams {
    /// Normal stiffness over the confining pressure, `kn / p0` (dimensionless: in 2D,
    /// `kn` and `p0` are both a force per length). Must be ≥ 1. Default
    /// [`DEFAULT_STIFFNESS_RATIO`].
    #[serde(rename = "stiffness")]
    pub stiffness_ratio: Real,
    /// Fraction ζ of critical damping of each contact's normal (and tangential)
    /// oscillator, `cn = 2 ζ √(m* kn)` with the reduced mass `m*` (dimensionless, ≥ 0).
    /// Default [`DEFAULT_DAMPING_RATIO`].
    #[serde(rename = "damping")]
    pub damping_ratio: Real,
    /// `kt / kn` (dimensionless, > 0). Default [`DEFAULT_TANGENTIAL_RATIO`].
    pub tangential_ratio: Real,
    /// The time step as a fraction of the contact time `T_c = π √(m_min / kn)`
    /// (dimensionless, > 0). Default [`DEFAULT_TIME_STEP_FRACTION`].
    pub time_step_fraction: Real,
    /// Verlet skin in units of the mean diameter (dimensionless, > 0). Default
    /// [`DEFAULT_SKIN_RATIO`].
    pub skin_ratio: Real,
}

impl Default for MdParams {
    fn default() -> Self {
        MdParams {
            stiffness_ratio: DEFAULT_STIFFNESS_RATIO,
            damping_ratio: DEFAULT_DAMPING_RATIO,
            tangential_ratio: DEFAULT_TANGENTIAL_RATIO,
            time_step_fraction: DEFAULT_TIME_STEP_FRACTION,
            skin_ratio: DEFAULT_SKIN_RATIO,
        }
    }
}

/// Why an MD solver could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MdError {
    /// A parameter outside its range.
    #[error("MD parameter `{name}` = {value} is out of range: {range}")]
    OutOfRange {
        /// The parameter.
        name: &'static str,
        /// Its value.
        value: Real,
        /// The allowed range.
        range: &'static str,
    },
    /// The requested time step exceeds the explicit scheme's stability limit.
    #[error(
        "MD time step {dt:e} exceeds the stability limit {limit:e} \
         (= {fraction:.4} of the contact time T_c = {contact_time:e}); use at most {limit:e}"
    )]
    TimeStepTooLarge {
        /// Requested step (time).
        dt: Real,
        /// Largest stable step (time).
        limit: Real,
        /// The limit as a fraction of the contact time.
        fraction: Real,
        /// `T_c = π √(m_min / kn)` (time).
        contact_time: Real,
    },
    /// The world has no particles (no contact time is defined).
    #[error("the MD solver needs at least one particle")]
    NoParticles,
}

/// Force on `b` and the torques on `a` and `b` of one contact point.
#[derive(Clone, Copy, Debug, Default)]
struct PointForce {
    force: Vec2,
    torque_a: Real,
    torque_b: Real,
}

/// One entry of the neighbour list: a pair of bodies whose surfaces were closer than the
/// skin at the last rebuild.
#[derive(Clone, Copy, Debug)]
struct Neighbour {
    a: BodyId,
    b: BodyId,
    /// The pair's normal dashpot `cn = 2ζ√(m* kn)` (force · time / length), computed at
    /// the rebuild: a pure function of the pair, so where it is computed does not matter.
    cn: Real,
}

/// The force and torque of one contact on a body of a later chunk of the force pass,
/// added after the pass in chunk order.
#[derive(Clone, Copy, Debug)]
struct Halo {
    body: BodyId,
    force: Vec2,
    torque: Real,
}

/// What one chunk of the force pass adds up besides the bodies' forces.
#[derive(Clone, Copy, Debug, Default)]
struct Totals {
    /// Particles' force on each wall along its axis (force).
    reaction: [Real; 4],
    /// Largest overlap (length).
    max_overlap: Real,
}

impl Totals {
    fn add(&mut self, t: &Totals) {
        for k in 0..4 {
            self.reaction[k] += t.reaction[k];
        }
        self.max_overlap = self.max_overlap.max(t.max_overlap);
    }
}

/// Output buffers of one chunk of the force pass when chunks run in parallel.
#[derive(Debug, Default)]
struct ChunkOut {
    points: Vec<ContactPoint>,
    state: Vec<PointState>,
    halo: Vec<Halo>,
    scratch: Vec<ContactPoint>,
    cn: Vec<Real>,
    totals: Totals,
}

/// Scratch space, never saved: nothing in it changes a result, only which pairs are
/// tested (see the module docs).
#[derive(Debug, Default)]
struct Workspace {
    /// The neighbour list, sorted by `(a, b)`: for each `a`, particles then walls, the
    /// order of contact keys.
    pairs: Vec<Neighbour>,
    /// `pairs[chunk_first[c]..chunk_first[c + 1]]` are the pairs whose `a` lies in body
    /// chunk `c`.
    chunk_first: Vec<usize>,
    /// Rebuild buffers: the list as contact points (general shapes), or the grid and its
    /// candidate pairs (disks).
    list_set: ContactSet,
    grid: broad::Grid,
    candidates: Vec<(u32, u32)>,
    ref_position: Vec<Vec2>,
    ref_angle: Vec<Real>,
    ref_wall: [Real; 4],
    valid: bool,
    rebuilds: u64,
    lever: Vec<Real>,
    /// Radius of each disk, or a negative value for other families (fast path).
    disk_radius: Vec<Real>,
    /// True if every particle is a disk (cached with `disk_radius`).
    all_disks: bool,
    /// Each body's circles this step (disks and trimer lobes), unless all are disks.
    circles: Vec<Circles>,
    /// Unless all are disks: for each listed pair of circle-based bodies, bit `3k + l`
    /// (particle pair) or `k` (wall) says circle `k` of `a` and circle `l` of `b` were
    /// within the skin at the rebuild.
    masks: Vec<u16>,
    /// The next contact set, swapped with the caller's after the force pass.
    points: Vec<ContactPoint>,
    state: Vec<PointState>,
    /// One-thread path: the chunks' halos, in chunk order, and a narrow-phase buffer.
    halo: Vec<Halo>,
    scratch: Vec<ContactPoint>,
    cn: Vec<Real>,
    /// Parallel path: one output per chunk; the first `pending` are yet to be gathered
    /// into `points` and `state`.
    outs: Vec<ChunkOut>,
    pending: usize,
    force: Vec<Vec2>,
    torque: Vec<Real>,
}

/// Bodies per chunk of the force pass. **(choice)** 256: fixed, so that the grouping of
/// the force sums depends neither on the thread count nor on the neighbour list; small
/// enough that N = 1 000 gives four chunks to share between threads, large enough that
/// most contacts stay inside their chunk (≈ 20 % reach into a later one and are added
/// after the pass, at N = 5 000 in deposit order).
const BODY_CHUNK: usize = 256;

/// Bodies per chunk of the per-body passes (circles, integration): any size gives the
/// same result.
const INTEGRATION_CHUNK: usize = 1024;

/// The MD solver: parameters resolved into stiffnesses and a time step, and its
/// workspace.
#[derive(Debug)]
pub struct MdSolver {
    params: MdParams,
    kn: Real,
    kt: Real,
    dt: Real,
    contact_time: Real,
    stability_limit: Real,
    skin: Real,
    /// Reference pressure (force / length).
    p0: Real,
    /// Lightest particle mass (mass).
    m_min: Real,
    /// Largest contact inverse mass `1/m + R²/I` over the bodies (1 / mass).
    inv_mass_max: Real,
    /// Mean diameter (length), for the skin.
    mean_diameter: Real,
    ws: Workspace,
    /// What the last force pass found, for its update.
    pass: PassTotals,
    /// Scratch of [`MdSolver::step`] (the free motion of `solver::step`).
    motion: FreeMotion,
}

fn check(name: &'static str, value: Real, ok: bool, range: &'static str) -> Result<(), MdError> {
    if value.is_finite() && ok {
        Ok(())
    } else {
        Err(MdError::OutOfRange { name, value, range })
    }
}

impl MdSolver {
    /// Resolves `params` for `world` under the reference pressure `p0` (force / length):
    /// `kn = stiffness_ratio × p0`, `kt = tangential_ratio × kn`, the contact time
    /// `T_c = π √(m_min / kn)` of the lightest particle, and the time step. Refuses a
    /// time step beyond [`MdSolver::stability_limit`], with the limit in the error.
    pub fn new(params: MdParams, world: &World, p0: Real) -> Result<MdSolver, MdError> {
        let b = &world.bodies;
        if b.is_empty() {
            return Err(MdError::NoParticles);
        }
        let m_min = b.mass.iter().cloned().fold(Real::INFINITY, Real::min);
        // Single-contact bound: the stiffest spring between two of the most mobile
        // bodies, each contact point having inverse mass at most 1/m + R²/I (lever R).
        let inv_mass_max = (0..b.len())
            .map(|i| 1.0 / b.mass[i] + b.shape[i].circumradius().powi(2) / b.inertia[i])
            .fold(0.0, Real::max);
        let mut solver = MdSolver {
            params,
            kn: 0.0,
            kt: 0.0,
            dt: 0.0,
            contact_time: 0.0,
            stability_limit: 0.0,
            skin: 0.0,
            p0,
            m_min,
            inv_mass_max,
            mean_diameter: world.mean_diameter(),
            ws: Workspace::default(),
            pass: PassTotals::default(),
            motion: FreeMotion::default(),
        };
        solver.retune(params)?;
        Ok(solver)
    }

    /// Changes the parameters of a running solver (the explorer's knobs), keeping its
    /// workspace; refuses them, unchanged, exactly as [`MdSolver::new`] would.
    pub fn retune(&mut self, params: MdParams) -> Result<(), MdError> {
        let p = params;
        let p0 = self.p0;
        check("p0", p0, p0 > 0.0, "> 0 (force / length)")?;
        check(
            "stiffness_ratio",
            p.stiffness_ratio,
            p.stiffness_ratio >= 1.0,
            ">= 1 (kn / p0; the benchmark asks >= 1e3)",
        )?;
        check(
            "damping_ratio",
            p.damping_ratio,
            p.damping_ratio >= 0.0,
            ">= 0 (fraction of critical damping)",
        )?;
        check(
            "tangential_ratio",
            p.tangential_ratio,
            p.tangential_ratio > 0.0,
            "> 0 (kt / kn)",
        )?;
        check(
            "skin_ratio",
            p.skin_ratio,
            p.skin_ratio > 0.0,
            "> 0 (skin / <d>)",
        )?;
        let kn = p.stiffness_ratio * p0;
        let kt = p.tangential_ratio * kn;
        let contact_time = contact_time(self.m_min, kn);
        let omega = (2.0 * kn.max(kt) * self.inv_mass_max).sqrt();
        let z = p.damping_ratio;
        let stability_limit = 2.0 * ((1.0 + z * z).sqrt() - z) / omega;
        let f = p.time_step_fraction;
        check("time_step fraction", f, f > 0.0, "> 0 (dt / T_c)")?;
        let dt = f * contact_time;
        if dt > stability_limit {
            return Err(MdError::TimeStepTooLarge {
                dt,
                limit: stability_limit,
                fraction: stability_limit / contact_time,
                contact_time,
            });
        }
        let new_skin = p.skin_ratio * self.mean_diameter;
        // The list holds each pair's dashpot (ζ, kn) and was built for the old skin.
        self.ws.valid = false;
        self.params = params;
        self.kn = kn;
        self.kt = kt;
        self.dt = dt;
        self.contact_time = contact_time;
        self.stability_limit = stability_limit;
        self.skin = new_skin;
        Ok(())
    }

    /// The parameters.
    pub fn params(&self) -> &MdParams {
        &self.params
    }
    /// Normal stiffness `kn` (force / length).
    pub fn kn(&self) -> Real {
        self.kn
    }
    /// Tangential stiffness `kt` (force / length).
    pub fn kt(&self) -> Real {
        self.kt
    }
    /// Time step (time).
    pub fn dt(&self) -> Real {
        self.dt
    }
    /// Contact time `T_c = π √(m_min / kn)` (time).
    pub fn contact_time(&self) -> Real {
        self.contact_time
    }
    /// Largest stable time step (time): `2 (√(1+ζ²) − ζ) / ω` with
    /// `ω² = 2 max(kn, kt) max_i (1/m_i + R_i²/I_i)`, the highest frequency of a single
    /// contact between two of the most mobile bodies (lever arm bounded by the
    /// circumradius), damped at ζ.
    pub fn stability_limit(&self) -> Real {
        self.stability_limit
    }
    /// Verlet skin (length).
    pub fn skin(&self) -> Real {
        self.skin
    }
    /// Number of neighbour-list rebuilds so far.
    pub fn rebuilds(&self) -> u64 {
        self.ws.rebuilds
    }
    /// Number of pairs (particle–particle and particle–wall) in the neighbour list.
    pub fn neighbour_pairs(&self) -> usize {
        self.ws.pairs.len()
    }
    /// Forces the neighbour list to be rebuilt at the next step (e.g. after bodies were
    /// added). Moving bodies by hand needs no call: displacements are checked each step.
    pub fn invalidate(&mut self) {
        self.ws.valid = false;
    }

    /// One MD step (the stages of `solver::step`) with this solver.
    pub fn step(
        &mut self,
        world: &mut World,
        contacts: &mut ContactSet,
        detector: &mut Detector,
        effects: &Effects,
    ) -> StepReport {
        let mut motion = std::mem::take(&mut self.motion);
        let r = crate::solver::step(self, world, contacts, detector, effects, &mut motion);
        self.motion = motion;
        r
    }

    /// The contact solve: the force pass over the listed pairs (forces and torques in
    /// the workspace, the walls' reactions and the largest overlap in `self.pass`).
    fn force_stage(
        &mut self,
        world: &World,
        contacts: &mut ContactSet,
        motion: &FreeMotion,
        effects: &Effects,
    ) {
        let friction = effects.friction.is_some();
        let rotate = friction || !self.ws.all_disks;
        let coefs = Coefs {
            kn: self.kn,
            kt: self.kt,
            kt_over_kn_sqrt: (self.kt / self.kn).sqrt(),
            dt: motion.dt,
            mu_particle: effects.mu(false),
            mu_wall: effects.mu(true),
            wall_velocity: std::array::from_fn(|k| motion.walls[k].start),
        };
        let totals = self.forces(world, contacts, &coefs, friction, rotate);
        self.pass = PassTotals {
            reaction: totals.reaction,
            max_overlap: totals.max_overlap,
            rotate,
        };
    }

    /// The update: symplectic Euler (kick, then drift) of the bodies from their free
    /// velocities plus the contact forces, the walls from their free motion plus the
    /// particles' reaction; the new contact set takes the force pass's points.
    fn kick_and_drift(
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
        let integrate = || {
            b.position
                .par_chunks_mut(INTEGRATION_CHUNK)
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
        let gather = || {
            if !outs.is_empty() {
                gather(outs, points, state);
            }
        };
        let ((), body_non_finite) = rayon::join(gather, integrate);
        std::mem::swap(&mut contacts.points, &mut ws.points);
        std::mem::swap(&mut contacts.state, &mut ws.state);
        non_finite |= body_non_finite || !max_overlap.is_finite();
        UpdateOutcome {
            max_overlap,
            non_finite,
            contacts: contacts.len(),
        }
    }

    /// Rebuilds the neighbour list if some surface point may have moved by more than
    /// half the skin since the last build.
    fn update_neighbours(&mut self, world: &World, detector: &mut Detector) {
        let ws = &mut self.ws;
        let b = &world.bodies;
        let bodies = b;
        let n = b.len();
        if ws.lever.len() != n || ws.ref_position.len() != n {
            ws.valid = false;
            ws.lever.clear();
            ws.lever.extend(b.shape.iter().map(|s| match s.family() {
                Family::Disk => 0.0,
                _ => s.circumradius(),
            }));
            ws.disk_radius.clear();
            ws.disk_radius
                .extend(b.shape.iter().map(|s| match *s.geometry() {
                    Geometry::Disk { radius } => radius,
                    _ => -1.0,
                }));
            ws.all_disks = ws.disk_radius.iter().all(|&r| r > 0.0);
        }
        if ws.valid {
            let moved = if ws.all_disks {
                b.position
                    .iter()
                    .zip(&ws.ref_position)
                    .map(|(x, x0)| (x - x0).norm_squared())
                    .fold(0.0, Real::max)
                    .sqrt()
            } else {
                (0..n)
                    .map(|i| {
                        (b.position[i] - ws.ref_position[i]).norm()
                            + ws.lever[i] * (b.angle[i] - ws.ref_angle[i]).abs()
                    })
                    .fold(0.0, Real::max)
            };
            let wall_moved = (0..4)
                .map(|k| (world.walls[k].coordinate - ws.ref_wall[k]).abs())
                .fold(0.0, Real::max);
            // NaN compares false: a non-finite state forces a rebuild.
            if 2.0 * moved < self.skin && moved + wall_moved < self.skin {
                return;
            }
        }
        let (zeta, kn) = (self.params.damping_ratio, self.kn);
        let dashpot_of = |a: BodyId, b: BodyId| {
            let ma = bodies.mass[a as usize];
            let m_red = if is_wall(b) {
                ma
            } else {
                let mb = bodies.mass[b as usize];
                ma * mb / (ma + mb)
            };
            Neighbour {
                a,
                b,
                cn: dashpot(zeta, m_red, kn),
            }
        };
        ws.pairs.clear();
        if ws.all_disks {
            // Disks: the grid's bounding-circle test is the surface-gap test; for each
            // `a`, its particle pairs then the walls, in wall id order (key order).
            broad::candidates(world, self.skin, &mut ws.grid, &mut ws.candidates);
            let mut k = 0;
            for a in 0..n {
                while k < ws.candidates.len() && ws.candidates[k].0 as usize == a {
                    ws.pairs.push(dashpot_of(a as BodyId, ws.candidates[k].1));
                    k += 1;
                }
                for (side, w) in world.walls.iter().enumerate() {
                    let m = w.side.inward_normal();
                    let ax = w.side.axis();
                    if (bodies.position[a][ax] - w.coordinate) * m[ax] - ws.disk_radius[a]
                        < self.skin
                    {
                        ws.pairs
                            .push(dashpot_of(a as BodyId, WALL_BASE + side as BodyId));
                    }
                }
            }
        } else {
            // Other shapes: the full detection at alert `s`. For bodies made of
            // circles (trimers; disks among other shapes) its points also say which
            // circle pairs came within the skin: a circle's surface moves no more than
            // its body's bound, so only those can touch before the next rebuild.
            detector.detect(world, self.skin, &mut ws.list_set);
            ws.masks.clear();
            let mut last = u64::MAX;
            for p in &ws.list_set.points {
                let k = pair_of_key(p.key);
                if k != last {
                    ws.pairs.push(dashpot_of(p.a, p.b));
                    ws.masks.push(0);
                    last = k;
                }
                let (fa, fb) = (((p.key >> 6) & 63) as u32, (p.key & 63) as u32);
                let bit = if is_wall(p.b) { fa } else { 3 * fa + fb };
                if fa < 3 && fb < 3 {
                    *ws.masks.last_mut().unwrap() |= 1 << bit;
                }
            }
        }
        ws.chunk_first.clear();
        ws.chunk_first.extend((0..=n.div_ceil(BODY_CHUNK)).map(|c| {
            ws.pairs
                .partition_point(|q| (q.a as usize) < c * BODY_CHUNK)
        }));
        ws.ref_position.clone_from(&b.position);
        ws.ref_angle.clone_from(&b.angle);
        ws.ref_wall = std::array::from_fn(|k| world.walls[k].coordinate);
        ws.valid = true;
        ws.rebuilds += 1;
    }

    /// The force pass: exact contact points (gap < 0) of the listed pairs, their state
    /// carried over by key from `contacts`, their forces summed on the bodies
    /// (`ws.force`, `ws.torque`). The new points and states are in `ws.points` and
    /// `ws.state` (one thread) or still in the first `ws.pending` chunk outputs.
    fn forces(
        &mut self,
        world: &World,
        contacts: &mut ContactSet,
        coefs: &Coefs,
        friction: bool,
        rotate: bool,
    ) -> Totals {
        let ws = &mut self.ws;
        let b = &world.bodies;
        let n = b.len();
        if !ws.all_disks {
            ws.circles.resize(n, Circles::NONE);
            ws.circles
                .par_chunks_mut(INTEGRATION_CHUNK)
                .enumerate()
                .for_each(|(c, out)| {
                    let base = c * INTEGRATION_CHUNK;
                    for (k, o) in out.iter_mut().enumerate() {
                        let i = base + k;
                        *o = circles_of(&b.shape[i], b.position[i], b.angle[i]);
                    }
                });
        }
        ws.force.resize(n, Vec2::zeros());
        ws.torque.resize(n, 0.0);
        let pass = Pass {
            pairs: &ws.pairs,
            masks: &ws.masks,
            bodies: b,
            walls: &world.walls,
            disk_radius: &ws.disk_radius,
            circles: &ws.circles,
            old_points: &contacts.points,
            old_state: &contacts.state,
            coefs: *coefs,
        };
        let run: ChunkFn = match (ws.all_disks, friction, rotate) {
            (true, false, false) => run_chunk::<true, false, false>,
            (true, false, true) => run_chunk::<true, false, true>,
            (true, true, _) => run_chunk::<true, true, true>,
            (false, false, _) => run_chunk::<false, false, true>,
            (false, true, _) => run_chunk::<false, true, true>,
        };
        let first = &ws.chunk_first;
        let pairs = |c: usize| first[c]..first[c + 1];
        let mut totals = Totals::default();
        if rayon::current_num_threads() == 1 {
            ws.pending = 0;
            ws.points.clear();
            ws.state.clear();
            ws.halo.clear();
            // The same chunks in order, writing straight into the new set.
            let mut sink = Sink {
                points: &mut ws.points,
                state: &mut ws.state,
                halo: &mut ws.halo,
                scratch: &mut ws.scratch,
                cn: &mut ws.cn,
            };
            for (c, (f, t)) in ws
                .force
                .chunks_mut(BODY_CHUNK)
                .zip(ws.torque.chunks_mut(BODY_CHUNK))
                .enumerate()
            {
                totals.add(&run(&pass, pairs(c), c * BODY_CHUNK, f, t, &mut sink));
            }
            apply_halo(&ws.halo, &mut ws.force, &mut ws.torque);
        } else {
            let nchunks = n.div_ceil(BODY_CHUNK);
            ws.outs.resize_with(nchunks, ChunkOut::default);
            ws.force
                .par_chunks_mut(BODY_CHUNK)
                .zip(ws.torque.par_chunks_mut(BODY_CHUNK))
                .zip(ws.outs.par_iter_mut())
                .enumerate()
                .for_each(|(c, ((f, t), out))| {
                    out.points.clear();
                    out.state.clear();
                    out.halo.clear();
                    let mut sink = Sink {
                        points: &mut out.points,
                        state: &mut out.state,
                        halo: &mut out.halo,
                        scratch: &mut out.scratch,
                        cn: &mut out.cn,
                    };
                    out.totals = run(&pass, pairs(c), c * BODY_CHUNK, f, t, &mut sink);
                });
            for out in &ws.outs[..nchunks] {
                totals.add(&out.totals);
                apply_halo(&out.halo, &mut ws.force, &mut ws.torque);
            }
            ws.pending = nchunks;
        }
        totals
    }
}

/// The parallel path's new contact set: the chunks' outputs end to end, copied in
/// parallel. The buffers hold the set of two steps ago, of about the same length, so
/// the resize writes little.
fn gather(outs: &[ChunkOut], points: &mut Vec<ContactPoint>, state: &mut Vec<PointState>) {
    let total = outs.iter().map(|o| o.points.len()).sum();
    let filler = ContactPoint {
        a: 0,
        b: 0,
        key: 0,
        normal: Vec2::zeros(),
        point: Vec2::zeros(),
        gap: 0.0,
    };
    points.resize(total, filler);
    state.resize(total, PointState::default());
    concatenate(outs, points, state);
}

/// Adds the contacts that reached into a later chunk to their bodies, in order.
fn apply_halo(halo: &[Halo], force: &mut [Vec2], torque: &mut [Real]) {
    for h in halo {
        let i = h.body as usize;
        force[i] += h.force;
        torque[i] += h.torque;
    }
}

/// Copies the chunks' points and states end to end into `points` and `state` (of the
/// total length), halving the chunk list between two threads at each level.
fn concatenate(outs: &[ChunkOut], points: &mut [ContactPoint], state: &mut [PointState]) {
    match outs {
        [] => return,
        [out] => {
            points.copy_from_slice(&out.points);
            state.copy_from_slice(&out.state);
            return;
        }
        _ => {}
    }
    let (left, right) = outs.split_at(outs.len() / 2);
    let len = left.iter().map(|o| o.points.len()).sum();
    let (pl, pr) = points.split_at_mut(len);
    let (sl, sr) = state.split_at_mut(len);
    rayon::join(|| concatenate(left, pl, sl), || concatenate(right, pr, sr));
}

/// Up to three circles of a body in world coordinates (a disk, a trimer's lobes);
/// `count == 0` for the other families.
#[derive(Clone, Copy, Debug)]
struct Circles {
    centre: [Vec2; 3],
    radius: Real,
    count: u8,
}

impl Circles {
    const NONE: Circles = Circles {
        centre: [Vec2::new(0.0, 0.0); 3],
        radius: 0.0,
        count: 0,
    };
}

/// The same circles, in the same order, as the narrow phase's circle-based routines.
fn circles_of(shape: &Shape, pos: Vec2, angle: Real) -> Circles {
    match *shape.geometry() {
        Geometry::Disk { radius } => Circles {
            centre: [pos; 3],
            radius,
            count: 1,
        },
        Geometry::Trimer {
            lobe_radius,
            lobe_offset,
        } => {
            let (s, c) = angle.sin_cos();
            let l = trimer_lobe_centres(lobe_offset);
            Circles {
                centre: l.map(|v| pos + rotate_cs(v, c, s)),
                radius: lobe_radius,
                count: 3,
            }
        }
        _ => Circles {
            centre: [pos; 3],
            radius: 0.0,
            count: 0,
        },
    }
}

/// The contact point of two circles if they overlap: the narrow phase's circle–circle
/// geometry at alert 0 (same point, bit for bit).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn circle_point(
    ca: Vec2,
    ra: Real,
    cb: Vec2,
    rb: Real,
    a: BodyId,
    b: BodyId,
    fa: u32,
    fb: u32,
) -> Option<ContactPoint> {
    let (normal, point, gap) = narrow::circle_circle_geometry(ca, ra, cb, rb, 0.0)?;
    Some(ContactPoint {
        a,
        b,
        key: point_key(a, b, fa, fb),
        normal,
        point,
        gap,
    })
}

/// The contact point of a circle (feature `k` of body `a`) with a wall if they overlap.
#[inline(always)]
fn wall_point(c: Vec2, r: Real, wall: &Wall, a: BodyId, b: BodyId, k: u32) -> Option<ContactPoint> {
    let m = wall.side.inward_normal();
    let ax = wall.side.axis();
    let gap = (c[ax] - wall.coordinate) * m[ax] - r;
    (gap < 0.0).then(|| ContactPoint {
        a,
        b,
        key: point_key(a, b, k, 0),
        normal: -m,
        point: c - m * (r + 0.5 * gap),
        gap,
    })
}

/// What every chunk of the force pass reads.
struct Pass<'a> {
    /// The neighbour list and, for circle-based bodies, each pair's circle pairs.
    pairs: &'a [Neighbour],
    masks: &'a [u16],
    bodies: &'a Bodies,
    walls: &'a [Wall; 4],
    disk_radius: &'a [Real],
    circles: &'a [Circles],
    /// The previous step's contact set (sorted by key): the springs to carry over.
    old_points: &'a [ContactPoint],
    old_state: &'a [PointState],
    coefs: Coefs,
}

/// Where a chunk of the force pass writes, in key order.
struct Sink<'a> {
    points: &'a mut Vec<ContactPoint>,
    state: &'a mut Vec<PointState>,
    halo: &'a mut Vec<Halo>,
    scratch: &'a mut Vec<ContactPoint>,
    /// The dashpot of each point of the current chunk.
    cn: &'a mut Vec<Real>,
}

type ChunkFn =
    fn(&Pass, std::ops::Range<usize>, usize, &mut [Vec2], &mut [Real], &mut Sink) -> Totals;

/// One chunk's geometry pass: the cursor into the previous contact set and the
/// largest overlap.
struct Acc<'a, 'b> {
    cursor: usize,
    max_overlap: Real,
    sink: &'a mut Sink<'b>,
}

impl Acc<'_, '_> {
    /// Writes `p`, its state — the spring taken from the previous set by an aligned walk
    /// (points come in key order) — and its pair's dashpot `cn`.
    #[inline(always)]
    fn emit(&mut self, pass: &Pass, p: ContactPoint, cn: Real) {
        let old = pass.old_points;
        while self.cursor < old.len() && old[self.cursor].key < p.key {
            self.cursor += 1;
        }
        let s = if self.cursor < old.len() && old[self.cursor].key == p.key {
            let mut s = pass.old_state[self.cursor];
            s.age = s.age.saturating_add(1);
            s
        } else {
            PointState::default()
        };
        self.max_overlap = self.max_overlap.max(-p.gap);
        self.sink.points.push(p);
        self.sink.state.push(s);
        self.sink.cn.push(cn);
    }

    /// Emits the points of a general pair (left by the narrow phase in `scratch`), in
    /// key order.
    #[inline(never)]
    fn emit_scratch(&mut self, pass: &Pass, cn: Real) {
        let mut pts = std::mem::take(self.sink.scratch);
        pts.sort_unstable_by_key(|p| p.key);
        for p in pts.drain(..) {
            self.emit(pass, p, cn);
        }
        *self.sink.scratch = pts;
    }
}

/// The force pass over the pairs of one body chunk (bodies `lo..lo + force.len()`):
/// for each pair in order, its overlapping points and their states are written to the
/// sink; then the chunk's forces are zeroed and each point's force is computed and
/// added to its bodies, in the same (key) order. `DISKS`: every body is a disk
/// (positions and radii read directly).
fn run_chunk<const DISKS: bool, const FRICTION: bool, const ROTATE: bool>(
    pass: &Pass,
    pairs: std::ops::Range<usize>,
    lo: usize,
    force: &mut [Vec2],
    torque: &mut [Real],
    sink: &mut Sink,
) -> Totals {
    let first = sink.points.len();
    sink.cn.clear();
    let mut acc = Acc {
        cursor: pass.old_points.partition_point(|p| (p.a as usize) < lo),
        max_overlap: 0.0,
        sink,
    };
    let b = pass.bodies;
    for idx in pairs {
        let nb = &pass.pairs[idx];
        let (i, j) = (nb.a, nb.b);
        let a = i as usize;
        if is_wall(j) {
            let wall = &pass.walls[(j - WALL_BASE) as usize];
            if DISKS {
                if let Some(p) = wall_point(b.position[a], pass.disk_radius[a], wall, i, j, 0) {
                    acc.emit(pass, p, nb.cn);
                }
                continue;
            }
            let ca = &pass.circles[a];
            if ca.count == 0 {
                acc.sink.scratch.clear();
                let s = &b.shape[a];
                narrow::collide_wall(s, b.position[a], b.angle[a], wall, i, 0.0, acc.sink.scratch);
                acc.emit_scratch(pass, nb.cn);
                continue;
            }
            // Only the circles that were within the skin at the rebuild.
            let mut mask = pass.masks[idx];
            while mask != 0 {
                let k = mask.trailing_zeros() as usize;
                mask &= mask - 1;
                if let Some(p) = wall_point(ca.centre[k], ca.radius, wall, i, j, k as u32) {
                    acc.emit(pass, p, nb.cn);
                }
            }
            continue;
        }
        let c = j as usize;
        if DISKS {
            let (ra, rb) = (pass.disk_radius[a], pass.disk_radius[c]);
            if let Some(p) = circle_point(b.position[a], ra, b.position[c], rb, i, j, 0, 0) {
                acc.emit(pass, p, nb.cn);
            }
            continue;
        }
        let (ca, cb) = (&pass.circles[a], &pass.circles[c]);
        if ca.count > 0 && cb.count > 0 {
            // Only the circle pairs that were within the skin at the rebuild, in
            // feature (key) order: bit 3k + l.
            let mut mask = pass.masks[idx];
            while mask != 0 {
                let bit = mask.trailing_zeros() as usize;
                mask &= mask - 1;
                let (k, l) = (bit / 3, bit % 3);
                let (fa, fb) = (k as u32, l as u32);
                let (pa, pb) = (ca.centre[k], cb.centre[l]);
                if let Some(p) = circle_point(pa, ca.radius, pb, cb.radius, i, j, fa, fb) {
                    acc.emit(pass, p, nb.cn);
                }
            }
        } else {
            acc.sink.scratch.clear();
            narrow::collide(
                &b.shape[a],
                b.position[a],
                b.angle[a],
                &b.shape[c],
                b.position[c],
                b.angle[c],
                i,
                j,
                0.0,
                acc.sink.scratch,
            );
            acc.emit_scratch(pass, nb.cn);
        }
    }
    // Forces, in a second loop over the chunk's points: the geometry above and the
    // force chain below each keep more iterations in flight than one fused loop.
    let mut totals = Totals {
        reaction: [0.0; 4],
        max_overlap: acc.max_overlap,
    };
    force.fill(Vec2::zeros());
    torque.fill(0.0);
    let hi = lo + force.len();
    let sink = acc.sink;
    let points = &sink.points[first..];
    let state = &mut sink.state[first..];
    for ((p, s), &cn) in points.iter().zip(state.iter_mut()).zip(sink.cn.iter()) {
        let f = point_force::<FRICTION, ROTATE>(p, s, pass.bodies, &pass.coefs, cn);
        let a = p.a as usize - lo;
        force[a] -= f.force;
        if ROTATE {
            torque[a] += f.torque_a;
        }
        if is_wall(p.b) {
            let side = Side::of(p.b);
            totals.reaction[side as usize] += f.force[side.axis()];
        } else {
            let b = p.b as usize;
            if b < hi {
                force[b - lo] += f.force;
                if ROTATE {
                    torque[b - lo] += f.torque_b;
                }
            } else {
                sink.halo.push(Halo {
                    body: p.b,
                    force: f.force,
                    torque: f.torque_b,
                });
            }
        }
    }
    totals
}

/// Constants of the force evaluation of one step.
#[derive(Clone, Copy, Debug)]
struct Coefs {
    kn: Real,
    kt: Real,
    kt_over_kn_sqrt: Real,
    dt: Real,
    mu_particle: Real,
    mu_wall: Real,
    wall_velocity: [Real; 4],
}

/// The force on `b` of one contact point (and the torques), updating its state; `cn`
/// is the pair's normal dashpot. `FRICTION`: friction is declared; `ROTATE`: bodies
/// spin (otherwise spins and torques are left out).
#[inline(always)]
fn point_force<const FRICTION: bool, const ROTATE: bool>(
    p: &ContactPoint,
    s: &mut PointState,
    bodies: &Bodies,
    c: &Coefs,
    cn: Real,
) -> PointForce {
    let overlap = -p.gap;
    if overlap <= 0.0 {
        *s = PointState {
            age: s.age,
            ..PointState::default()
        };
        return PointForce::default();
    }
    let a = p.a as usize;
    let n = p.normal;
    let ra = p.point - bodies.position[a];
    let mut va = bodies.velocity[a];
    if ROTATE {
        va += cross_scalar(bodies.spin[a], ra);
    }
    let (vb, rb, mu) = if is_wall(p.b) {
        let side = Side::of(p.b);
        let mut vb = Vec2::zeros();
        vb[side.axis()] = c.wall_velocity[side as usize];
        (vb, Vec2::zeros(), c.mu_wall)
    } else {
        let b = p.b as usize;
        let rb = p.point - bodies.position[b];
        let mut vb = bodies.velocity[b];
        if ROTATE {
            vb += cross_scalar(bodies.spin[b], rb);
        }
        (vb, rb, c.mu_particle)
    };
    let vrel = vb - va;
    let fn_ = normal_force(overlap, -vrel.dot(&n), c.kn, cn);
    let mut force = n * fn_;
    let mut ft = 0.0;
    if FRICTION && mu > 0.0 {
        let t = perp(n);
        let law = Tangential {
            kt: c.kt,
            // 2ζ√(m* kt) = cn √(kt / kn).
            ct: cn * c.kt_over_kn_sqrt,
            mu,
        };
        ft = tangential_force(&mut s.tangent_spring, vrel.dot(&t), c.dt, fn_, law).0;
        force += t * ft;
    } else {
        s.tangent_spring = 0.0;
    }
    s.normal_impulse = fn_ * c.dt;
    s.tangent_impulse = ft * c.dt;
    if ROTATE {
        PointForce {
            force,
            torque_a: -cross(ra, force),
            torque_b: cross(rb, force),
        }
    } else {
        PointForce {
            force,
            torque_a: 0.0,
            torque_b: 0.0,
        }
    }
}

impl Integrator for MdSolver {
    fn detect(&mut self, world: &World, _contacts: &mut ContactSet, detector: &mut Detector) {
        self.update_neighbours(world, detector);
    }

    fn step_length(&mut self, _world: &World, _contacts: &ContactSet) -> Real {
        self.dt
    }

    fn solve_contacts(
        &mut self,
        world: &World,
        contacts: &mut ContactSet,
        motion: &FreeMotion,
        effects: &Effects,
    ) -> SolveOutcome {
        self.force_stage(world, contacts, motion, effects);
        SolveOutcome {
            iterations: 1,
            residual: 0.0,
            converged: true,
        }
    }

    fn update(
        &mut self,
        world: &mut World,
        contacts: &mut ContactSet,
        motion: &FreeMotion,
    ) -> UpdateOutcome {
        self.kick_and_drift(world, contacts, motion)
    }

    fn contact_forces(&self, contacts: &ContactSet, out: &mut Vec<crate::contact::ContactForce>) {
        crate::solver::forces_from_impulses(contacts, self.dt(), out);
    }

    fn time_step(&self) -> Real {
        self.dt()
    }

    fn name(&self) -> &'static str {
        "md"
    }

    fn knob(&self, knob: Knob) -> Option<Real> {
        match knob {
            Knob::Tolerance => None,
            Knob::TimeStep => Some(self.dt() / self.contact_time()),
            Knob::Stiffness => Some(self.params().stiffness_ratio),
        }
    }

    fn set_knob(&mut self, knob: Knob, value: Real) -> Result<(), String> {
        let mut p = *self.params();
        match knob {
            Knob::Tolerance => {
                return Err(
                    "MD has no solver tolerance (it is explicit): tighten its time step instead"
                        .into(),
                );
            }
            Knob::TimeStep => p.time_step_fraction = value,
            Knob::Stiffness => p.stiffness_ratio = value,
        }
        self.retune(p).map_err(|e| e.to_string())
    }
}

/// What the force pass leaves for the update.
#[derive(Clone, Copy, Debug, Default)]
struct PassTotals {
    reaction: [Real; 4],
    max_overlap: Real,
    rotate: bool,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::packing::{DEFAULT_RMIN, Packing, default_width, deposit, inscribe, sample_radii};

    fn small_world() -> World {
        let r = sample_radii(20, DEFAULT_RMIN, 1).unwrap();
        let d = deposit(&r, default_width(&r)).unwrap();
        let p: Packing = inscribe(&d, Family::Disk, 0.0, 1).unwrap();
        World::enclosing(
            &p.shapes,
            &p.centres,
            &p.angles,
            (p.width, p.height),
            1.0,
            1,
        )
    }

    #[test]
    fn the_direct_circle_path_gives_the_narrow_phase_points() {
        for family in [Family::Disk, Family::Trimer] {
            let r = sample_radii(40, DEFAULT_RMIN, 2).unwrap();
            let d = deposit(&r, default_width(&r)).unwrap();
            let eta = if family == Family::Disk { 0.0 } else { 0.4 };
            let p = inscribe(&d, family, eta, 2).unwrap();
            let mut w = World::enclosing(
                &p.shapes,
                &p.centres,
                &p.angles,
                (p.width, p.height),
                1.0,
                1,
            );
            // Squeeze the packing so that particles and walls overlap.
            for x in &mut w.bodies.position {
                *x *= 0.98;
            }
            let mut solver = MdSolver::new(MdParams::default(), &w, 1.0).unwrap();
            let (mut mine, mut reference) = (ContactSet::default(), ContactSet::default());
            let before = w.clone();
            solver.step(&mut w, &mut mine, &mut Detector::new(), &Effects::default());
            Detector::new().detect(&before, 0.0, &mut reference);
            assert!(mine.len() > 10);
            assert_eq!(mine.points, reference.points);
        }
    }

    #[test]
    fn defaults_resolve_and_a_too_large_step_is_refused_with_the_limit() {
        let w = small_world();
        let s = MdSolver::new(MdParams::default(), &w, 1.0).unwrap();
        assert!((s.kn() - DEFAULT_STIFFNESS_RATIO).abs() < 1e-9);
        assert!((s.dt() - s.contact_time() / 20.0).abs() < 1e-18);
        assert!(s.dt() < s.stability_limit());
        let params = MdParams {
            time_step_fraction: 0.5,
            ..MdParams::default()
        };
        match MdSolver::new(params, &w, 1.0) {
            Err(MdError::TimeStepTooLarge { limit, .. }) => {
                assert!((limit - s.stability_limit()).abs() < 1e-15);
                let msg = MdSolver::new(params, &w, 1.0).unwrap_err().to_string();
                assert!(msg.contains("stability limit"), "{msg}");
            }
            other => panic!("{other:?}"),
        }
        let bad = MdParams {
            stiffness_ratio: Real::NAN,
            ..MdParams::default()
        };
        assert!(matches!(
            MdSolver::new(bad, &w, 1.0),
            Err(MdError::OutOfRange {
                name: "stiffness_ratio",
                ..
            })
        ));
    }
}
