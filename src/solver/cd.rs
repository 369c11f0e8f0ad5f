//! Contact dynamics (CD): Moreau–Jean time stepping with nonlinear Gauss–Seidel (NLGS)
//! and the exact Signorini–Coulomb law at every contact point.
//!
//! One [`CdSolver::step`] is a fixed list of stages:
//!
//! 1. **detect** the contact points with gap below the alert distance
//!    ([`CdParams::alert`]), carrying over each point's last impulses;
//! 2. **free velocities** `v_free = v⁻ + dt M⁻¹ F_ext`: gravity only if the scene declares
//!    it, the push `p × wall_length` of pressure-driven walls, the imposed velocity of
//!    velocity-driven walls, and the optional viscous damping (`v / (1 + c dt)`);
//! 3. **build** one flat row per contact point (normal, lever arms, local Delassus
//!    entries, inverse masses, body indices, anticipation term) in the sweep order
//!    (below), and apply the warm-start impulses;
//! 4. **NLGS** sweeps: at each point freeze all other impulses, solve the local 2×2
//!    problem exactly (`law::cd`), and update the two bodies' velocities in place;
//!    stop when the convergence norm of a full sweep falls below
//!    [`CdParams::tolerance`] (partial sweeps in between skip the points without
//!    impulse, see below);
//! 5. **update** with the θ-method, `x⁺ = x⁻ + dt ((1 − θ) v⁻ + θ v⁺)` (also for angles
//!    and wall coordinates), store the impulses for the next warm start, and the walls'
//!    reactions (force on the wall along its axis = impulse / dt);
//! 6. **report**: iterations, norm reached, convergence, largest interpenetration,
//!    non-finite values, contact count and the effects that ran.
//!
//! # Signorini with gap anticipation (the form used)
//!
//! A point detected at gap `g` (at the start of the step) with normal relative velocity
//! `u_n⁻` at the start reaches, after the explicit part of the θ-update, the predicted
//! gap `g* = g + (1 − θ) dt u_n⁻` (LMGC90's "gap at the θ configuration"). The law is
//! imposed on
//!
//! ```text
//! U_n = u_n⁺ + (max(g*, 0) + β min(g* + δ, 0)) / dt,      0 ≤ r_n ⊥ U_n ≥ 0
//! ```
//!
//! * open point (`g* > 0`): `U_n ≥ 0` lets it close at most by `g*` over the whole
//!   displacement `dt u_n⁺` — that is, it closes exactly when the *next* step's explicit
//!   move `(1 − θ) dt u_n⁺` is included, so penetration is **not created** by the
//!   θ-method's lag (dividing by `θ dt` instead would let the next step's explicit part
//!   push it in by `(1 − θ)/θ` of the gap);
//! * closed point (`g* ≤ 0`): `u_n⁺ ≥ 0` (restitution 0), and when the overlap exceeds
//!   the slop δ ([`CdParams::overlap_slop`]) `u_n⁺ ≥ −β (g* + δ)/dt`: a fraction β
//!   ([`CdParams::overlap_correction`]) of the excess is removed per step, so
//!   penetration left by drift (linearised rotations, curved surfaces, points found
//!   late) is **corrected** down to δ.
//!
//! Without an overlap the law is the exact Moreau velocity Signorini condition
//! `0 ≤ r_n ⊥ u_n⁺ ≥ 0`; the tangential law is exact Coulomb on `u_t⁺`. No restitution.
//!
//! # Convergence norm
//!
//! LMGC90's "Quad" norm: after each sweep, with `Δr_α` the change of the local impulse
//! of point α over that sweep and `W_α` its local Delassus matrix,
//!
//! ```text
//! ε = sqrt( Σ_α |W_α Δr_α|² / Σ_α |W_α r_α|² )
//! ```
//!
//! the quadratic mean of the velocity corrections over the quadratic mean of the
//! velocities the impulses carry (LMGC90 divides both by the number of active points,
//! which cancels, and evaluates them in a separate check pass; here the corrections are
//! those the sweep itself made). Without friction only the normal parts enter.
//! Converged when `ε < tolerance` (default 1.666e-4, the community's habit); a step
//! without any impulse (`Σ |W r|² = 0` and no change) has `ε = 0`.
//!
//! What it does not say: `ε` is a change per sweep, and Gauss–Seidel's slowest
//! (collective) modes change little per sweep while far from converged. Measured on
//! 1 000 disks in biaxial shear: at `ε = 1.666e-4` the impulses still differ by 6–10 %
//! (relative quadratic norm) from a solve converged to 1e-13.
//!
//! # Full and partial sweeps
//!
//! In a sheared packing about 40 % of the points handed to the solver carry no impulse
//! (open points within the alert distance, contacts opening); a sweep spends as long on
//! them as on the others. With [`CdParams::partial_sweeps`] (default), the first 8
//! sweeps of a step are full, then one sweep in 8: the 7 in between are *partial* and
//! skip every point whose impulse is zero at that moment. The convergence norm is
//! evaluated on full sweeps only, so a step ends on a full sweep whose `ε` is below the
//! tolerance, exactly the criterion above; an open point that should close is caught
//! at the next full sweep (at most 7 sweeps late), and its correction then enters `ε`.
//! This is LMGC90's skipping of vanishing contacts, with a fixed period instead of its
//! growing back-off. Measured (paired steps in one process, same states, one thread,
//! two runs): in biaxial shear 0.60–0.69× the time per step with full sweeps only for
//! 1 000 disks, 0.84–0.93× for 5 000, 0.69–0.73× for 1 000 hexagons, for as many
//! sweeps (830 against 862, 1 071 against 1 040, 967 against 914); at rest 0.85–1.07×
//! (few points without impulse, or few sweeps). [`CdSolver::sweep`] is always full.
//!
//! # Warm start
//!
//! Each point starts from the impulses it had at the end of the previous step (kept in
//! the contact set by key). After [`CdSolver::set_time_step`] they are scaled once by
//! `dt_new / dt_old`, so that they stand for the same forces. What warm starting buys
//! depends on how much the solution moves between steps (measured with the benchmark's
//! states, dt = 1e-2, sweeps per step warm / cold):
//!
//! * a compacted packing at rest **with friction** (μ = 0.5) holds: 9 / 1 811 sweeps
//!   for 1 000 disks, 22 / 3 293 for 5 000, 3.4 / 1 409 for 1 000 hexagons;
//! * without friction it does not stay at rest: it creeps along a floppy mode (the box
//!   changes its aspect ratio at constant area, kinetic energy growing from 1e-6 per
//!   particle, also with a tolerance of 1e-7), and takes 309 / 1 738 sweeps (1 000
//!   disks);
//! * in biaxial shear at I = 1e-3 the converged impulses change by 20–45 % from one
//!   step to the next, spread over hundreds of points (also on a trajectory converged
//!   to 1e-9, with or without overlap correction, with θ = 1, at dt = 1e-2 or 2e-3),
//!   and warm starting cuts the sweeps by 2.3× only (830 / 1 910 for 1 000 disks).
//!
//! # Sweep order
//!
//! Sweeps are latency-bound: a row reads two bodies' velocities, solves, and writes them
//! back, a chain of some 60 cycles. When consecutive rows share a body these chains
//! run one after the other; when they do not, the processor overlaps them. So rows are
//! ordered in two levels: (1) by the Morton code of the contact point (cells of one
//! mean diameter), which keeps the bodies a run of rows touches in cache; (2) within
//! blocks of `COLOUR_BLOCK` (64) consecutive rows, by a greedy colour (the smallest colour
//! that no earlier row of the block sharing a body has), stable within a colour, so
//! that rows of one colour that follow each other share no body. Disks have their
//! own compact rows (`DiskRow`, `1 / w_nn` and `1 / w_tt` precomputed, no lever arms
//! along n); general rows carry the reciprocals of their local solve
//! (`law::LocalInverses`: 7 % faster hexagon sweeps, paired comparison in one
//! process). Measured on one core, side by side with the earlier Morton-only order and
//! rows (medians of interleaved runs, ns per point and sweep, with / without
//! friction): 1 000 disks 14.2 → 8.8 / 6.2 → 4.3; 5 000 disks 17.1 → 8.9 /
//! 11.7 → 4.5; 1 000 hexagons (C, η = 0.3) 13.6 → 12.2 / 7.6 → 7.0. Almost all of
//! the disks' gain is the colour blocks (the compact rows alone gave nothing); the
//! number of sweeps per step did not change measurably.
//!
//! # Two domains (parallel NLGS)
//!
//! The particles are split in two at the median of their centres across the longer
//! side of the frame; a wall parallel to the cut belongs to the domain on its side, the
//! two walls the cut crosses to neither. Rows whose two bodies lie in one domain are
//! that domain's interior; all others (across the cut, or on a shared wall) are the
//! interface (4 % of the rows for 1 000 disks, 2 % for 5 000). A sweep is always:
//! domain 0's rows, domain 1's rows, then the interface rows (backwards: the reverse).
//! Interior rows of the two domains touch disjoint sets of bodies, so sweeping the two
//! domains at the same time on two threads gives the same bits as sweeping them one
//! after the other. The schedule never depends on the number of threads, so 1 and 2
//! threads give bit-identical trajectories (tested). The bodies' velocities are stored
//! by domain (each domain's particles, its walls, then an empty slot), so the two
//! threads never write one cache line.
//!
//! On two threads ([`CdSolver::solve`]) the caller sweeps domain 0 while a helper task
//! on another rayon worker, alive for the whole solve and spinning between sweeps,
//! sweeps domain 1; then the caller sweeps the interface and evaluates the norm: one
//! hand-over of a few atomics per sweep, no thread wake-up. Domain 1's part of each
//! sweep is claimed by compare-and-swap by whichever thread reaches it first, so the
//! solve never waits for a helper that is not running.
//!
//! This runs when rayon has more than one thread and both domains have at least
//! [`CdSolver::parallel_min_rows`] rows (default [`PARALLEL_MIN_ROWS`]). Measured on
//! the shared two-core machines at hand (paired solves in one process, one thread
//! against two, default tolerance, the benchmark's shear states): when the second
//! core was free, 1.12–1.33× for 1 000 disks, 1.2–1.66× for 5 000, 1.06–1.62× for
//! 1 000 hexagons; when it was busy with other work, 0.98–1.04× (the claim keeps the
//! solve from waiting). An earlier version that handed each sweep's domain 1 to a
//! sleeping rayon worker (`rayon::join`) lost: 0.79–0.88×. The helper spins only
//! during a solve.
//!
//! What it does not do: it uses at most two threads (more cores would need more
//! domains or a colouring, which would change the schedule), does not balance the two
//! domains beyond the median split, and sweeps the interface on one thread.
//!
//! # Degrees of freedom
//!
//! Particles are rigid bodies with 3 DOF. When nothing can make them spin — every
//! particle a disk and no friction — rotations are skipped altogether (2 DOF each, the
//! translational kernel). Walls are bodies with one DOF along their axis: `Fixed`
//! (infinite mass), `Velocity` (imposed), `Pressure` (mass `Wall::mass`, pushed inwards
//! by `pressure × world.wall_length(side)`); a wall does not move tangentially, so a
//! friction impulse on it only acts on the particle.
//!
//! # Determinism
//!
//! The schedule (domains, Morton order with ties broken by the point's index in the
//! key-sorted contact set, colour blocks) depends only on the world and the contact
//! set, and the convergence sums are combined in one fixed order: same inputs, same
//! build ⇒ bit-identical results, whatever the number of threads. There is no
//! relaxation (ω = 1) and no randomised order.
//!
//! This module does not measure (stress, Z: `measure`), does not decide when a phase
//! ends (scenes), and does not detect contacts itself (`contact::Detector`).

use crate::contact::{ContactForce, ContactSet, Detector};
use crate::effect::{Effects, FreeMotion};
use crate::law::cd as law;
use crate::math::{Real, Vec2, cross, perp};
use crate::shape::Family;
use crate::solver::{Integrator, Knob, SolveOutcome, StepReport, UpdateOutcome};
use crate::world::{Side, World, is_wall};

/// Parameters of the CD solver, with units (⟨d⟩ = 1, areal density 1, so that with a
/// confining pressure p0 = 1 the inertial time `⟨d⟩ √(ρ/p0)` is 1).
///
/// This is what a scene's `[method.cd]` validates into; its serialised form (a session's
/// manifest) names the time step `time_step`, and keys missing there take the defaults.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct CdParams {
    /// Time step (time). Default 2e-3 inertial times: at the quasi-static speeds of the
    /// benchmark (≲ 0.1 ⟨d⟩ per inertial time) a grain moves < 1e-3 ⟨d⟩ per step, well
    /// inside the alert distance, and the linearised gap errors (∝ displacement²) stay
    /// below 1e-6 ⟨d⟩.
    #[serde(rename = "time_step")]
    pub dt: Real,
    /// θ of the θ-method (dimensionless, 0.5 < θ ≤ 1 dissipative, 1/2 the benchmark's):
    /// positions advance with `(1 − θ) v⁻ + θ v⁺`.
    pub theta: Real,
    /// Convergence tolerance on the quadratic norm (see the module docs). Default
    /// 1.666e-4, the LMGC90 users' habit.
    pub tolerance: Real,
    /// Most NLGS sweeps per step. When reached the step goes on with the last iterate
    /// and reports `converged = false`. Default 2 000.
    pub max_iterations: u32,
    /// Alert distance (length): points with a gap below it are handed to the solver,
    /// so that contacts which may close during the step are anticipated. Default
    /// 0.02 ⟨d⟩: about 20 steps of a grain moving at 0.5 ⟨d⟩ per inertial time.
    pub alert: Real,
    /// Start each step from the previous step's impulses (default true). Without it
    /// every step starts from zero and needs far more sweeps.
    pub warm_start: bool,
    /// Fraction β of the part of an existing overlap beyond [`CdParams::overlap_slop`]
    /// removed per step of length `dt` (dimensionless, 0..=1, default 0.2; a step the
    /// step control shortens removes its share). It only acts on overlaps
    /// already there (drift), never on open points; 0 gives the pure velocity Signorini
    /// law.
    pub overlap_correction: Real,
    /// Overlap left alone by the correction (length, default 1e-5 ⟨d⟩). Correcting every
    /// tiny overlap injects a separation velocity β δ / dt each step, which keeps a
    /// static packing agitated (measured: a resting pile then misses its weight balance
    /// by 0.4 % at the default tolerance); overlaps below the slop are far below the
    /// 1e-3 ⟨d⟩ budget and are simply not allowed to grow.
    pub overlap_slop: Real,
    /// Symmetric Gauss–Seidel: alternate the sweep direction (forward, backward, ...)
    /// over the fixed contact order. Still deterministic. Default false: measured on
    /// 1 000 compacted disks under shear it needed *more* sweeps per step (584 against
    /// 449 frictionless, 1 181 against 912 with μ = 0.5).
    pub symmetric: bool,
    /// Partial sweeps: after the first 8 sweeps of a step, 7 sweeps in 8 skip the points
    /// whose impulse is zero, and the convergence norm is evaluated on the full ones
    /// only (module docs, "Full and partial sweeps"). Default true: measured in biaxial
    /// shear, a step takes 0.60–0.93× the time of full sweeps only (1 000 and 5 000
    /// disks, 1 000 hexagons), for as many sweeps; the same at rest within 15 %.
    pub partial_sweeps: bool,
    /// Step control (length, ⟨d⟩ = 1; default off): the largest overlap a contact point
    /// may gain before the solve sees it. A point that enters a step approaching at
    /// speed `u` moves in by the explicit half step `(1 − θ) dt u`, which the solve
    /// cannot undo (module docs); with a budget `b` each step is shortened to
    /// `dt' = min(dt, b / ((1 − θ) u_max))`, `u_max` the fastest approach among the
    /// points held, and never below `dt / 1000`. This bounds how far any approaching
    /// point moves in a step, and with it the error of the linearised rotation of fast
    /// spinning grains: measured, counting the gap (shortening only the steps where
    /// `(1 − θ) dt u` exceeds the gap plus the budget) left overlaps of 3e-3 ⟨d⟩ in
    /// compactions of B, C and D at dt = 1e-2, this rule 6e-4. Costs steps only while
    /// grains collide fast (a compaction's first instants, a collapse); quasi-static
    /// steps are untouched. Off by default, so that the fixed step of a scene that does
    /// not declare it and every recorded session stay as they were.
    pub overlap_budget: Option<Real>,
}

impl Default for CdParams {
    fn default() -> Self {
        CdParams {
            dt: 2e-3,
            theta: 0.5,
            tolerance: 1.666e-4,
            max_iterations: 2_000,
            alert: 0.02,
            warm_start: true,
            overlap_correction: 0.2,
            overlap_slop: 1e-5,
            symmetric: false,
            partial_sweeps: true,
            overlap_budget: None,
        }
    }
}

/// A body's velocity in the compact array the sweeps update in place: particles
/// `0..N`, then the four walls `N + side`. Half a cache line, never straddling two.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C, align(32))]
struct Vel {
    x: Real,
    y: Real,
    w: Real,
    _pad: Real,
}

/// One contact point between general (non-circular) bodies as the sweeps see it:
/// everything they need in one record, in the order the kernel reads it.
#[derive(Clone, Copy, Debug, Default)]
#[repr(C)]
struct Row {
    a: u32,
    b: u32,
    nx: Real,
    ny: Real,
    // Lever arms: ca_n = (x_point − x_a) × n, ca_t = ... × t; same for b.
    ca_n: Real,
    ca_t: Real,
    cb_n: Real,
    cb_t: Real,
    // Anticipation term of U_n (length / time).
    bias: Real,
    rn: Real,
    rt: Real,
    w_nn: Real,
    w_nt: Real,
    w_tt: Real,
    mu: Real,
    // Reciprocals of the local solve, computed once per step.
    inv: law::LocalInverses,
    // Inverse mass of a; of b along n and along t (a wall moves only along n).
    ima: Real,
    imb_n: Real,
    imb_t: Real,
    // Inverse inertias times lever arms (angular velocity change per unit impulse).
    ka_n: Real,
    ka_t: Real,
    kb_n: Real,
    kb_t: Real,
}

/// One contact point when every particle is a disk: the lever arms along `n` vanish
/// (`w_nt = 0`), so the row drops them and carries `1 / w_nn`, `1 / w_tt` instead,
/// which takes the two divisions off each local solve. 144 bytes, against 200 for
/// [`Row`].
#[derive(Clone, Copy, Debug, Default)]
#[repr(C)]
struct DiskRow {
    a: u32,
    b: u32,
    nx: Real,
    ny: Real,
    // Lever arms along t: ca_t = (x_point − x_a) × t; same for b (0 on a wall).
    ca_t: Real,
    cb_t: Real,
    bias: Real,
    rn: Real,
    rt: Real,
    inv_nn: Real,
    inv_tt: Real,
    mu: Real,
    ima: Real,
    imb_n: Real,
    imb_t: Real,
    // Inverse inertia times lever arm along t.
    ka_t: Real,
    kb_t: Real,
    w_nn: Real,
    w_tt: Real,
}

/// What the common stages (warm start, storing impulses, end gaps) need of a row.
trait RowData: Copy + Send {
    fn impulses(&self) -> (Real, Real);
    fn normal(&self) -> (Real, Real);
    /// Normal relative velocity `u_n` of the point for the velocities `vel`.
    fn normal_velocity(&self, vel: &[Vel]) -> Real;
    /// Applies the impulse `(dn, dt)` to the row's bodies (`+` on b, `−` on a).
    fn apply(&self, vel: &mut [Vel], dn: Real, dt: Real);
}

impl RowData for Row {
    fn impulses(&self) -> (Real, Real) {
        (self.rn, self.rt)
    }
    fn normal(&self) -> (Real, Real) {
        (self.nx, self.ny)
    }
    fn normal_velocity(&self, vel: &[Vel]) -> Real {
        let (va, vb) = (vel[self.a as usize], vel[self.b as usize]);
        self.nx * (vb.x - va.x) + self.ny * (vb.y - va.y) + self.cb_n * vb.w - self.ca_n * va.w
    }
    fn apply(&self, vel: &mut [Vel], dn: Real, dtg: Real) {
        let (px, py) = (dn * self.nx - dtg * self.ny, dn * self.ny + dtg * self.nx);
        let va = &mut vel[self.a as usize];
        va.x -= self.ima * px;
        va.y -= self.ima * py;
        va.w -= self.ka_n * dn + self.ka_t * dtg;
        let vb = &mut vel[self.b as usize];
        let (bn, bt) = (self.imb_n * dn, self.imb_t * dtg);
        vb.x += bn * self.nx - bt * self.ny;
        vb.y += bn * self.ny + bt * self.nx;
        vb.w += self.kb_n * dn + self.kb_t * dtg;
    }
}

impl RowData for DiskRow {
    fn impulses(&self) -> (Real, Real) {
        (self.rn, self.rt)
    }
    fn normal(&self) -> (Real, Real) {
        (self.nx, self.ny)
    }
    fn normal_velocity(&self, vel: &[Vel]) -> Real {
        let (va, vb) = (vel[self.a as usize], vel[self.b as usize]);
        self.nx * (vb.x - va.x) + self.ny * (vb.y - va.y)
    }
    fn apply(&self, vel: &mut [Vel], dn: Real, dtg: Real) {
        let (px, py) = (dn * self.nx - dtg * self.ny, dn * self.ny + dtg * self.nx);
        let va = &mut vel[self.a as usize];
        va.x -= self.ima * px;
        va.y -= self.ima * py;
        va.w -= self.ka_t * dtg;
        let vb = &mut vel[self.b as usize];
        let (bn, bt) = (self.imb_n * dn, self.imb_t * dtg);
        vb.x += bn * self.nx - bt * self.ny;
        vb.y += bn * self.ny + bt * self.nx;
        vb.w += self.kb_t * dtg;
    }
}

/// Which sweep kernel a step uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kernel {
    /// No friction, every particle a disk: normal impulses only, no rotation (2 DOF).
    FrictionlessDisks,
    /// No friction, some non-circular particle: normal impulses, rotations (3 DOF).
    Frictionless,
    /// Friction, every particle a disk: `w_nt = 0`, decoupled exact solve.
    FrictionDisks,
    /// Friction, general shapes: the general exact 2×2 solve.
    Friction,
}

impl Kernel {
    fn disks(self) -> bool {
        matches!(self, Kernel::FrictionlessDisks | Kernel::FrictionDisks)
    }
}

/// Rows per colour block (see the module docs, "Sweep order"): small enough that a
/// block's rows stay close on the space-filling curve (they touch a few dozen bodies,
/// all in cache), large enough that each colour holds several independent rows.
const COLOUR_BLOCK: usize = 64;

/// Default of [`CdSolver::parallel_min_rows`]: 512 rows take a few microseconds to
/// sweep, well above the ≈ 0.1–0.2 µs that handing a sweep to the spinning helper
/// costs (1 000 disks, 1 000 rows per domain, gained 1.12–1.25×).
pub const PARALLEL_MIN_ROWS: usize = 512;

/// Scratch space of the solver, never saved: rebuilt from the world each step.
#[derive(Debug, Default)]
struct Workspace {
    /// Rows of the general kernels (some particle is not a disk).
    rows: Vec<Row>,
    /// Rows of the disk kernels.
    disk_rows: Vec<DiskRow>,
    /// Row `k` (of whichever vector is in use) is contact point `order[k]` of the set.
    order: Vec<u32>,
    /// Rows `..split[0]` are interior to domain 0, `split[0]..split[1]` to domain 1,
    /// the rest are the interface rows.
    split: [usize; 2],
    keys: Vec<u64>,
    /// Domain of each body (particles, then the four walls): 0, 1, or 2 = shared.
    domain: Vec<u8>,
    /// Slot of each body (particles, then the four walls) in `vel` and `vel0`.
    slot: Vec<u32>,
    /// Length of `vel` and `vel0` (bodies and the empty slots between domains).
    slots: usize,
    coords: Vec<Real>,
    colours: Vec<u64>,
    block: Vec<(u8, u32)>,
    /// Velocities of the bodies by slot (start of step, `vel0`; current iterate, `vel`).
    vel: Vec<Vel>,
    vel0: Vec<Vel>,
    /// Start-of-step normal velocity of each row (length / time).
    un0: Vec<Real>,
    gap: Vec<Real>,
}

/// The CD solver: parameters plus a workspace that is never saved.
#[derive(Debug)]
pub struct CdSolver {
    /// Parameters.
    pub params: CdParams,
    ws: Workspace,
    kernel: Option<Kernel>,
    local_fallbacks: u64,
    sweeps: u64,
    /// Time step of the impulses stored in the contact set (the last step's), or None
    /// before the first step: the next warm start multiplies them by `dt / this`, so
    /// that they carry the same forces (an impulse is a force × dt) when the step
    /// changes, by [`CdSolver::set_time_step`] or by the step control.
    impulse_dt: Option<Real>,
    /// Time step of the step being prepared or last done (time): `params.dt`, or less
    /// under [`CdParams::overlap_budget`].
    step_dt: Real,
    /// Fewest rows in each spatial domain for the two domains to be swept on two
    /// threads at once (default [`PARALLEL_MIN_ROWS`]; `usize::MAX` never). It decides
    /// only *how* the fixed schedule runs, never the schedule, so it cannot change any
    /// result.
    pub parallel_min_rows: usize,
    /// Scratch of [`CdSolver::step`] (the free motion of `solver::step`).
    motion: FreeMotion,
}

impl Default for CdSolver {
    fn default() -> Self {
        CdSolver {
            params: CdParams::default(),
            ws: Workspace::default(),
            kernel: None,
            local_fallbacks: 0,
            sweeps: 0,
            impulse_dt: None,
            step_dt: CdParams::default().dt,
            parallel_min_rows: PARALLEL_MIN_ROWS,
            motion: FreeMotion::default(),
        }
    }
}

impl CdSolver {
    /// A solver with these parameters.
    pub fn new(params: CdParams) -> CdSolver {
        CdSolver {
            params,
            step_dt: params.dt,
            ..CdSolver::default()
        }
    }

    /// Changes the time step (time units). The impulses stored in the contact set were
    /// computed with the old step; the next warm start multiplies them by
    /// `dt / old dt`, so that the forces they stand for carry over unchanged.
    pub fn set_time_step(&mut self, dt: Real) {
        self.params.dt = dt;
    }

    /// Time step of the last step done, or of the step prepared (time): `params.dt`
    /// unless the step control shortened it. The contact forces are its impulses over it.
    pub fn step_dt(&self) -> Real {
        self.step_dt
    }

    /// The step's time step: `params.dt`, shortened under [`CdParams::overlap_budget`]
    /// so that no point held gains more than the budget of overlap in the explicit half
    /// step.
    fn controlled_dt(&self, world: &World, contacts: &ContactSet) -> Real {
        let p = &self.params;
        let Some(budget) = p.overlap_budget else {
            return p.dt;
        };
        let b = &world.bodies;
        let velocity = |id: u32, at: Vec2| -> Vec2 {
            if is_wall(id) {
                let w = &world.walls[Side::of(id) as usize];
                let mut v = Vec2::zeros();
                v[w.side.axis()] = w.velocity;
                v
            } else {
                let i = id as usize;
                b.velocity[i] + perp(at - b.position[i]) * b.spin[i]
            }
        };
        let approach = contacts
            .points
            .iter()
            .map(|c| {
                -c.normal
                    .dot(&(velocity(c.b, c.point) - velocity(c.a, c.point)))
            })
            .fold(0.0, Real::max);
        if approach > 0.0 {
            p.dt.min(budget / ((1.0 - p.theta) * approach))
                .max(1e-3 * p.dt)
        } else {
            p.dt
        }
    }

    /// One time step (the stages of `solver::step`) with this solver.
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

    /// The stages before the sweeps on an already detected contact set — step length,
    /// the effects' free motion, rows in sweep order, warm start — for benchmarks and
    /// studies that time sweeps ([`CdSolver::solve`] then runs them).
    pub fn prepare(&mut self, world: &World, contacts: &ContactSet, effects: &Effects) {
        let effects = effects.validated();
        let dt = self.controlled_dt(world, contacts);
        self.step_dt = dt;
        let motion = FreeMotion::of(world, &effects, dt);
        self.prepare_rows(world, contacts, &motion, &effects);
    }

    /// The contact solve's set-up: sweep order and velocity slots, the start and free
    /// velocities of every body in its slot, one row per contact point, warm start.
    fn prepare_rows(
        &mut self,
        world: &World,
        contacts: &ContactSet,
        motion: &FreeMotion,
        effects: &Effects,
    ) {
        let p = self.params;
        let dt = motion.dt;
        let n = world.bodies.len();
        let b = &world.bodies;
        let ws = &mut self.ws;

        // Sweep order and velocity slots (needs positions only).
        schedule(world, contacts, ws);

        // Start and free velocities of the particles, each in its slot.
        ws.vel0.clear();
        ws.vel0.resize(ws.slots, Vel::default());
        ws.vel.clear();
        ws.vel.resize(ws.slots, Vel::default());
        let free = motion.bodies();
        for i in 0..n {
            let v = Vel {
                x: b.velocity[i].x,
                y: b.velocity[i].y,
                w: b.spin[i],
                _pad: 0.0,
            };
            let f = match free {
                Some((fv, fw)) => Vel {
                    x: fv[i].x,
                    y: fv[i].y,
                    w: fw[i],
                    _pad: 0.0,
                },
                None => v,
            };
            let k = ws.slot[i] as usize;
            ws.vel0[k] = v;
            ws.vel[k] = f;
        }

        // Walls: start velocity, free velocity and inverse mass along the axis.
        let mut wall_im = [0.0; 4];
        for side in Side::ALL {
            let m = motion.walls[side as usize];
            wall_im[side as usize] = m.inverse_mass;
            let mut a = Vel::default();
            let mut f = Vel::default();
            if side.axis() == 0 {
                a.x = m.start;
                f.x = m.free;
            } else {
                a.y = m.start;
                f.y = m.free;
            }
            let k = ws.slot[n + side as usize] as usize;
            ws.vel0[k] = a;
            ws.vel[k] = f;
        }

        // Kernel.
        let friction = effects.friction.is_some();
        let all_disks = b.shape.iter().all(|s| s.family() == Family::Disk);
        let kernel = match (friction, all_disks) {
            (false, true) => Kernel::FrictionlessDisks,
            (false, false) => Kernel::Frictionless,
            (true, true) => Kernel::FrictionDisks,
            (true, false) => Kernel::Friction,
        };
        self.kernel = Some(kernel);

        // Rows.
        let rot = kernel != Kernel::FrictionlessDisks;
        // β per step of the nominal length: a step shortened by the step control removes
        // its share, so that the correction's speed β δ / dt does not grow as steps
        // shrink (which would throw colliding grains apart). Exactly β at dt = p.dt.
        let (theta, slop) = (p.theta, p.overlap_slop);
        let beta = p.overlap_correction * (dt / p.dt);
        let warm = if p.warm_start {
            dt / self.impulse_dt.unwrap_or(dt)
        } else {
            0.0
        };
        let pts = &contacts.points;
        ws.rows.clear();
        ws.disk_rows.clear();
        ws.un0.clear();
        ws.gap.clear();
        for &ci in &ws.order {
            let c = &pts[ci as usize];
            let st = &contacts.state[ci as usize];
            let ia = c.a as usize;
            let (nx, ny) = (c.normal.x, c.normal.y);
            let t = perp(c.normal);
            let disk_a = b.shape[ia].family() == Family::Disk;
            let ra = c.point - b.position[ia];
            let (ca_n, ca_t) = if disk_a {
                (0.0, cross(ra, t))
            } else {
                (cross(ra, c.normal), cross(ra, t))
            };
            let ima = 1.0 / b.mass[ia];
            let iia = if rot { 1.0 / b.inertia[ia] } else { 0.0 };
            let (ib, cb_n, cb_t, imb_n, imb_t, iib) = if is_wall(c.b) {
                let side = Side::of(c.b);
                (
                    n + side as usize,
                    0.0,
                    0.0,
                    wall_im[side as usize],
                    0.0,
                    0.0,
                )
            } else {
                let ib = c.b as usize;
                let rb = c.point - b.position[ib];
                let cb_n = if b.shape[ib].family() == Family::Disk {
                    0.0
                } else {
                    cross(rb, c.normal)
                };
                let im = 1.0 / b.mass[ib];
                let ii = if rot { 1.0 / b.inertia[ib] } else { 0.0 };
                (ib, cb_n, cross(rb, t), im, im, ii)
            };
            let mu = if friction {
                effects.mu(is_wall(c.b))
            } else {
                0.0
            };
            let w_nn = ima + imb_n + iia * ca_n * ca_n + iib * cb_n * cb_n;
            let w_tt = ima + imb_t + iia * ca_t * ca_t + iib * cb_t * cb_t;
            let w_nt = iia * ca_n * ca_t + iib * cb_n * cb_t;
            let (sa, sb) = (ws.slot[ia] as usize, ws.slot[ib] as usize);
            let (va, vb) = (ws.vel0[sa], ws.vel0[sb]);
            let mut un0 = nx * (vb.x - va.x) + ny * (vb.y - va.y);
            if rot {
                un0 += cb_n * vb.w - ca_n * va.w;
            }
            let gs = c.gap + (1.0 - theta) * dt * un0;
            let bias = (gs.max(0.0) + beta * (gs + slop).min(0.0)) / dt;
            let (rn, rt) = if warm != 0.0 {
                (
                    warm * st.normal_impulse,
                    if mu > 0.0 {
                        warm * st.tangent_impulse
                    } else {
                        0.0
                    },
                )
            } else {
                (0.0, 0.0)
            };
            if all_disks {
                ws.disk_rows.push(DiskRow {
                    a: sa as u32,
                    b: sb as u32,
                    nx,
                    ny,
                    ca_t,
                    cb_t,
                    bias,
                    rn,
                    rt,
                    inv_nn: 1.0 / w_nn,
                    inv_tt: 1.0 / w_tt,
                    mu,
                    ima,
                    imb_n,
                    imb_t,
                    ka_t: iia * ca_t,
                    kb_t: iib * cb_t,
                    w_nn,
                    w_tt,
                });
            } else {
                ws.rows.push(Row {
                    a: sa as u32,
                    b: sb as u32,
                    nx,
                    ny,
                    ca_n,
                    ca_t,
                    cb_n,
                    cb_t,
                    bias,
                    rn,
                    rt,
                    w_nn,
                    w_nt,
                    w_tt,
                    mu,
                    inv: law::LocalInverses::new(w_nn, w_nt, w_tt, mu),
                    ima,
                    imb_n,
                    imb_t,
                    ka_n: iia * ca_n,
                    ka_t: iia * ca_t,
                    kb_n: iib * cb_n,
                    kb_t: iib * cb_t,
                });
            }
            ws.un0.push(un0);
            ws.gap.push(c.gap);
        }
        // Warm start: apply the initial impulses.
        fn warm_start<R: RowData>(rows: &[R], vel: &mut [Vel]) {
            for r in rows {
                let (rn, rt) = r.impulses();
                if rn != 0.0 || rt != 0.0 {
                    r.apply(vel, rn, rt);
                }
            }
        }
        if all_disks {
            warm_start(&ws.disk_rows, &mut ws.vel);
        } else {
            warm_start(&ws.rows, &mut ws.vel);
        }
    }

    /// One full NLGS sweep over the prepared rows (every row), on the calling thread;
    /// returns the convergence norm (module docs). Public for studies; [`solve`] is
    /// the one that may use two threads.
    ///
    /// [`solve`]: CdSolver::solve
    pub fn sweep(&mut self) -> Real {
        let backward = self.params.symmetric && self.sweeps % 2 == 1;
        self.sweep_pass(Pass {
            backward,
            partial: false,
        })
    }

    fn sweep_pass(&mut self, pass: Pass) -> Real {
        let ws = &mut self.ws;
        self.sweeps += 1;
        let how = Schedule {
            split: ws.split,
            pass,
        };
        let vel = &mut ws.vel;
        let s = match self.kernel {
            Some(Kernel::FrictionlessDisks) => {
                run(&mut ws.disk_rows, vel, how, sweep_disks::<false>)
            }
            Some(Kernel::FrictionDisks) => run(&mut ws.disk_rows, vel, how, sweep_disks::<true>),
            Some(Kernel::Frictionless) => run(&mut ws.rows, vel, how, sweep_general::<false>),
            Some(Kernel::Friction) => run(&mut ws.rows, vel, how, sweep_general::<true>),
            None => Sums::default(),
        };
        self.local_fallbacks += s.fallbacks;
        norm(s)
    }

    /// Sweeps until the norm is below the tolerance or the cap is reached.
    ///
    /// When the two domains are to be swept on two threads and the caller is not one of
    /// rayon's workers, the whole loop runs inside the pool (one hand-over per solve,
    /// not one per sweep: entering the pool from outside costs about as much as a
    /// sweep of 1 000 disks).
    pub fn solve(&mut self) -> SolveOutcome {
        if !self.parallel() {
            return self.solve_here();
        }
        let p = self.params;
        let ws = &mut self.ws;
        let job = TwoThreads {
            split: ws.split,
            vels: Vels {
                ptr: ws.vel.as_mut_ptr(),
                len: ws.vel.len(),
            },
            params: p,
            before: self.sweeps,
        };
        let (out, fallbacks) = match self.kernel {
            Some(Kernel::FrictionlessDisks) => job.solve(&mut ws.disk_rows, sweep_disks::<false>),
            Some(Kernel::FrictionDisks) => job.solve(&mut ws.disk_rows, sweep_disks::<true>),
            Some(Kernel::Frictionless) => job.solve(&mut ws.rows, sweep_general::<false>),
            Some(Kernel::Friction) => job.solve(&mut ws.rows, sweep_general::<true>),
            None => return self.solve_here(),
        };
        self.sweeps += out.iterations as u64;
        self.local_fallbacks += fallbacks;
        out
    }

    /// True if the sweeps of the prepared rows run the two domains on two threads.
    fn parallel(&self) -> bool {
        let [s0, s1] = self.ws.split;
        let min = self.parallel_min_rows.max(1);
        s0 >= min && s1 - s0 >= min && rayon::current_num_threads() > 1
    }

    fn solve_here(&mut self) -> SolveOutcome {
        let mut iterations = 0;
        let mut residual = Real::INFINITY;
        let cap = self.params.max_iterations.max(1);
        let before = self.sweeps;
        while iterations < cap {
            let pass = Pass::of(iterations as u64 + 1, before, &self.params);
            let norm = self.sweep_pass(pass);
            iterations += 1;
            if !pass.partial {
                residual = norm;
                if residual < self.params.tolerance {
                    return SolveOutcome {
                        iterations,
                        residual,
                        converged: true,
                    };
                }
            }
        }
        SolveOutcome {
            iterations,
            residual,
            converged: false,
        }
    }

    /// The update and finalize stages after a solve prepared by hand
    /// ([`CdSolver::prepare`], [`CdSolver::solve`]): as in a step of `solver::step`.
    pub fn finish(
        &mut self,
        world: &mut World,
        contacts: &mut ContactSet,
        out: SolveOutcome,
        effects: &Effects,
    ) -> StepReport {
        let update = self.update_bodies(world, contacts);
        crate::solver::finalize(world, self.step_dt, out, update, effects.validated().mask())
    }

    /// The update stage: stores the impulses, advances bodies and walls with the
    /// θ-method, sets the walls' reactions.
    fn update_bodies(&mut self, world: &mut World, contacts: &mut ContactSet) -> UpdateOutcome {
        let (dt, theta) = (self.step_dt, self.params.theta);
        self.impulse_dt = Some(dt);
        let n = world.bodies.len();
        let ws = &self.ws;
        let mut reaction = [0.0; 4];
        let (mut non_finite, max_overlap) = if self.kernel.is_some_and(Kernel::disks) {
            store(&ws.disk_rows, ws, contacts, dt, theta, &mut reaction)
        } else {
            store(&ws.rows, ws, contacts, dt, theta, &mut reaction)
        };
        let b = &mut world.bodies;
        for i in 0..n {
            let k = ws.slot[i] as usize;
            let (v0, v) = (ws.vel0[k], ws.vel[k]);
            b.position[i] += dt
                * Vec2::new(
                    (1.0 - theta) * v0.x + theta * v.x,
                    (1.0 - theta) * v0.y + theta * v.y,
                );
            b.angle[i] += dt * ((1.0 - theta) * v0.w + theta * v.w);
            b.velocity[i] = Vec2::new(v.x, v.y);
            b.spin[i] = v.w;
            non_finite |= !(v.x.is_finite() && v.y.is_finite() && v.w.is_finite());
            non_finite |= !(b.position[i].x.is_finite() && b.position[i].y.is_finite());
        }
        for side in Side::ALL {
            let ax = side.axis();
            let k = ws.slot[n + side as usize] as usize;
            let pick = |v: Vel| if ax == 0 { v.x } else { v.y };
            let (v0, v) = (pick(ws.vel0[k]), pick(ws.vel[k]));
            let w = &mut world.walls[side as usize];
            w.coordinate += dt * ((1.0 - theta) * v0 + theta * v);
            w.velocity = v;
            w.reaction = reaction[side as usize] / dt;
            non_finite |= !(w.coordinate.is_finite() && w.velocity.is_finite());
        }
        UpdateOutcome {
            max_overlap,
            non_finite,
            contacts: ws.order.len(),
        }
    }

    /// The kernel the last prepared step used.
    pub fn kernel(&self) -> Option<Kernel> {
        self.kernel
    }

    /// How many local solves fell outside the proven existence regime
    /// (`μ |w_nt| ≥ w_nn`, see `law::cd`) since the solver was made.
    pub fn local_fallbacks(&self) -> u64 {
        self.local_fallbacks
    }

    /// Number of rows (contact points) prepared.
    pub fn rows(&self) -> usize {
        self.ws.order.len()
    }

    /// How the prepared rows are split between the two spatial domains and their
    /// interface (module docs, "Two domains"): `(domain 0, domain 1, interface)` row
    /// counts.
    pub fn domain_rows(&self) -> (usize, usize, usize) {
        let [s0, s1] = self.ws.split;
        (s0, s1 - s0, self.ws.order.len() - s1)
    }

    /// The current iterate's impulses `(r_n, r_t)` (force × time) of each prepared
    /// contact point, in the order of the contact set (not the sweep order). For studies
    /// of convergence; `finish` stores the same values in the contact set.
    pub fn impulses(&self, out: &mut Vec<(Real, Real)>) {
        fn fill<R: RowData>(rows: &[R], order: &[u32], out: &mut [(Real, Real)]) {
            for (k, r) in rows.iter().enumerate() {
                out[order[k] as usize] = r.impulses();
            }
        }
        out.clear();
        out.resize(self.ws.order.len(), (0.0, 0.0));
        if self.kernel.is_some_and(Kernel::disks) {
            fill(&self.ws.disk_rows, &self.ws.order, out);
        } else {
            fill(&self.ws.rows, &self.ws.order, out);
        }
    }
}

impl Integrator for CdSolver {
    fn detect(&mut self, world: &World, contacts: &mut ContactSet, detector: &mut Detector) {
        detector.detect(world, self.params.alert, contacts);
    }

    fn step_length(&mut self, world: &World, contacts: &ContactSet) -> Real {
        self.step_dt = self.controlled_dt(world, contacts);
        self.step_dt
    }

    fn solve_contacts(
        &mut self,
        world: &World,
        contacts: &mut ContactSet,
        motion: &FreeMotion,
        effects: &Effects,
    ) -> SolveOutcome {
        self.prepare_rows(world, contacts, motion, effects);
        self.solve()
    }

    fn update(
        &mut self,
        world: &mut World,
        contacts: &mut ContactSet,
        _motion: &FreeMotion,
    ) -> UpdateOutcome {
        self.update_bodies(world, contacts)
    }

    fn contact_forces(&self, contacts: &ContactSet, out: &mut Vec<ContactForce>) {
        crate::solver::forces_from_impulses(contacts, self.step_dt(), out);
    }

    fn time_step(&self) -> Real {
        self.params.dt
    }

    fn name(&self) -> &'static str {
        "cd"
    }

    fn knob(&self, knob: Knob) -> Option<Real> {
        match knob {
            Knob::Tolerance => Some(self.params.tolerance),
            Knob::TimeStep => Some(self.params.dt),
            Knob::Stiffness => None,
        }
    }

    fn set_knob(&mut self, knob: Knob, value: Real) -> Result<(), String> {
        match knob {
            Knob::Tolerance if value.is_finite() && value > 0.0 && value < 1.0 => {
                self.params.tolerance = value;
                Ok(())
            }
            Knob::Tolerance => Err(format!(
                "CD tolerance {value:e} is not allowed: a number in (0, 1)"
            )),
            // (choice) CD is unconditionally stable, but a step that moves grains by more
            // than the alert distance misses contacts: cap dt so that a grain at the
            // quasi-static speed scale (≈ 1 ⟨d⟩ per t0) moves less than the alert.
            Knob::TimeStep if value.is_finite() && value > 0.0 && value <= self.params.alert => {
                self.set_time_step(value);
                Ok(())
            }
            Knob::TimeStep => Err(format!(
                "CD time step {value:e} is not allowed: a number in (0, {:e}] (t0); beyond the alert distance per step contacts would be missed",
                self.params.alert
            )),
            Knob::Stiffness => {
                Err("CD particles are rigid: stiffness is an MD knob (switch method with m)".into())
            }
        }
    }
}

/// Stage 5 for the rows: stores the impulses in the contact set, adds the walls'
/// impulses to `reaction`, and returns (non-finite impulse found, largest overlap at
/// the end of the step).
fn store<R: RowData>(
    rows: &[R],
    ws: &Workspace,
    contacts: &mut ContactSet,
    dt: Real,
    theta: Real,
    reaction: &mut [Real; 4],
) -> (bool, Real) {
    let mut non_finite = false;
    let mut max_overlap: Real = 0.0;
    for (k, r) in rows.iter().enumerate() {
        let (rn, rt) = r.impulses();
        let st = &mut contacts.state[ws.order[k] as usize];
        st.normal_impulse = rn;
        st.tangent_impulse = rt;
        non_finite |= !(rn.is_finite() && rt.is_finite());
        let un = r.normal_velocity(&ws.vel);
        let end_gap = ws.gap[k] + dt * ((1.0 - theta) * ws.un0[k] + theta * un);
        max_overlap = max_overlap.max(-end_gap);
        let id = contacts.points[ws.order[k] as usize].b;
        if is_wall(id) {
            let side = Side::of(id) as usize;
            let (nx, ny) = r.normal();
            // Impulse on the wall (body b): r_n n + r_t t, t = perp(n).
            let imp = if Side::ALL[side].axis() == 0 {
                rn * nx - rt * ny
            } else {
                rn * ny + rt * nx
            };
            reaction[side] += imp;
        }
    }
    (non_finite, max_overlap)
}

/// Stage 3's order (module docs, "Sweep order" and "Two domains"): fills `ws.order`
/// (row `k` is contact point `order[k]`) and `ws.split`.
fn schedule(world: &World, contacts: &ContactSet, ws: &mut Workspace) {
    let pts = &contacts.points;
    let b = &world.bodies;
    let n = b.len();
    ws.keys.clear();
    ws.order.clear();
    ws.split = [0, 0];

    // Domains: split the particles at the median centre coordinate across the longer
    // side of the frame; each wall parallel to the cut belongs to the domain on its
    // side, the two walls the cut crosses are shared.
    let ax = if world.frame_width() >= world.frame_height() {
        0
    } else {
        1
    };
    ws.coords.clear();
    ws.coords.extend(b.position.iter().map(|x| x[ax]));
    let cut = if n > 0 {
        let mid = n / 2;
        let (_, m, _) = ws.coords.select_nth_unstable_by(mid, |a, b| a.total_cmp(b));
        *m
    } else {
        0.0
    };
    ws.domain.clear();
    ws.domain
        .extend(b.position.iter().map(|x| (x[ax] >= cut) as u8));
    for side in Side::ALL {
        ws.domain.push(match (side.axis() == ax, side) {
            (true, Side::Left | Side::Bottom) => 0,
            (true, _) => 1,
            (false, _) => 2,
        });
    }
    let body = |id: u32| {
        if is_wall(id) {
            n + Side::of(id) as usize
        } else {
            id as usize
        }
    };

    // Velocity slots: domain 0's particles (in index order) and walls, one empty slot,
    // domain 1's, one empty slot, the shared walls. The two threads of a parallel
    // sweep then write disjoint, contiguous blocks, never one cache line (two 32-byte
    // slots) from both. (Ordering each block along the Morton curve was measured
    // neutral for one thread and costs a sort per step.)
    ws.slot.clear();
    ws.slot.resize(n + 4, 0);
    let mut start = [0u32; 3];
    let mut count = [0u32; 3];
    for &d in &ws.domain {
        count[d as usize] += 1;
    }
    start[1] = count[0] + 1;
    start[2] = start[1] + count[1] + 1;
    let mut next = start;
    for (slot, &d) in ws.slot.iter_mut().zip(&ws.domain) {
        *slot = next[d as usize];
        next[d as usize] += 1;
    }
    let next = start[2] + count[2] + 1;
    ws.slots = next as usize;
    if pts.is_empty() {
        return;
    }

    // Morton code of the contact point on a grid of about one grain, within the class
    // (domain 0, domain 1, interface); ties broken by the point's index.
    let (mut lo, mut hi) = (pts[0].point, pts[0].point);
    for c in pts {
        lo = lo.inf(&c.point);
        hi = hi.sup(&c.point);
    }
    let cell = (world.mean_diameter()).max(1e-300);
    let span = ((hi - lo) / cell).max();
    // At most 2^16 cells per axis.
    let scale = if span > 65_000.0 {
        65_000.0 / span / cell
    } else {
        1.0 / cell
    };
    let mut counts = [0usize; 3];
    ws.keys.extend(pts.iter().enumerate().map(|(i, c)| {
        let (da, db) = (ws.domain[body(c.a)], ws.domain[body(c.b)]);
        let class = if da == db && da < 2 { da } else { 2 };
        counts[class as usize] += 1;
        let q = (c.point - lo) * scale;
        let code = morton(q.x as u32, q.y as u32);
        ((class as u64) << 62) | ((code as u64) << 30) | i as u64
    }));
    debug_assert!(pts.len() < 1 << 30);
    ws.keys.sort_unstable();
    ws.order
        .extend(ws.keys.iter().map(|k| (*k & ((1 << 30) - 1)) as u32));
    ws.split = [counts[0], counts[0] + counts[1]];

    // Colour blocks: within each run of COLOUR_BLOCK rows of one class, give each row
    // the smallest colour that no earlier row of the block touching one of its bodies
    // has, then order the block by colour (stable): rows that follow each other within
    // a colour share no body, so their updates do not wait on each other.
    ws.colours.clear();
    ws.colours.resize(n + 4, 0);
    let bounds = [0, ws.split[0], ws.split[1], ws.order.len()];
    for c in 0..3 {
        let class = &mut ws.order[bounds[c]..bounds[c + 1]];
        for block in class.chunks_mut(COLOUR_BLOCK) {
            ws.block.clear();
            for &ci in block.iter() {
                let p = &pts[ci as usize];
                let (ia, ib) = (body(p.a), body(p.b));
                let used = ws.colours[ia] | ws.colours[ib];
                // A block of at most 64 rows leaves a free colour below 64.
                let colour = (!used).trailing_zeros().min(63);
                ws.colours[ia] |= 1 << colour;
                ws.colours[ib] |= 1 << colour;
                ws.block.push((colour as u8, ci));
            }
            for &ci in block.iter() {
                let p = &pts[ci as usize];
                ws.colours[body(p.a)] = 0;
                ws.colours[body(p.b)] = 0;
            }
            ws.block.sort_by_key(|e| e.0);
            for (dst, e) in block.iter_mut().zip(&ws.block) {
                *dst = e.1;
            }
        }
    }
}

/// Interleaves the low 16 bits of `x` and `y` (Z-order curve).
#[inline]
fn morton(x: u32, y: u32) -> u32 {
    fn spread(mut v: u32) -> u32 {
        v &= 0xffff;
        v = (v | (v << 8)) & 0x00ff_00ff;
        v = (v | (v << 4)) & 0x0f0f_0f0f;
        v = (v | (v << 2)) & 0x3333_3333;
        (v | (v << 1)) & 0x5555_5555
    }
    spread(x) | (spread(y) << 1)
}

/// What a sweep over some rows returns: `Σ |W Δr|²`, `Σ |W r|²` (the two sums of the
/// convergence norm) and the number of local fallbacks.
#[derive(Clone, Copy, Debug, Default)]
struct Sums {
    dv2: Real,
    wr2: Real,
    fallbacks: u64,
}

/// The body velocities as the kernels see them: a raw pointer, so that the two
/// domains can be swept at the same time. Sound because the rows of one domain only
/// touch that domain's bodies (see [`schedule`]), and a kernel checks each index
/// against `len` before any access.
#[derive(Clone, Copy)]
struct Vels {
    ptr: *mut Vel,
    len: usize,
}

// SAFETY: see the type's docs: concurrent kernels never touch the same body.
unsafe impl Send for Vels {}
unsafe impl Sync for Vels {}

/// How one sweep goes through its rows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Pass {
    /// From the last row to the first (symmetric Gauss–Seidel).
    backward: bool,
    /// Skip the rows whose impulse is zero (module docs, "Full and partial sweeps").
    partial: bool,
}

impl Pass {
    /// Sweep number `j` (from 1) of a solve, whose sweeps before it in the solver's
    /// life number `before`.
    fn of(j: u64, before: u64, p: &CdParams) -> Pass {
        Pass {
            backward: p.symmetric && (before + j - 1) % 2 == 1,
            partial: p.partial_sweeps
                && !(j <= FULL_SWEEPS_FIRST || j.is_multiple_of(FULL_SWEEP_EVERY)),
        }
    }
}

/// The first sweeps of a solve are all full, so that a solve that converges in a few
/// sweeps (a packing at rest) runs as without partial sweeps.
const FULL_SWEEPS_FIRST: u64 = 8;
/// After them, one sweep in this many is full (module docs, "Full and partial sweeps").
const FULL_SWEEP_EVERY: u64 = 8;

/// A sweep kernel over a slice of rows.
type KernelFn<R> = fn(&mut [R], Vels, Pass) -> Sums;

/// How [`run`] goes through the rows.
#[derive(Clone, Copy, Debug)]
struct Schedule {
    /// End of domain 0's rows, end of domain 1's rows (the interface follows).
    split: [usize; 2],
    pass: Pass,
}

/// One sweep with the fixed schedule, on the calling thread: domain 0, domain 1, then
/// the interface rows; backwards: the same in reverse. The sums are combined in the
/// same fixed order as [`TwoThreads`] combines them.
fn run<R: RowData>(rows: &mut [R], vel: &mut [Vel], how: Schedule, kernel: KernelFn<R>) -> Sums {
    let Schedule { split, pass } = how;
    let vels = Vels {
        ptr: vel.as_mut_ptr(),
        len: vel.len(),
    };
    let (d0, rest) = rows.split_at_mut(split[0]);
    let (d1, iface) = rest.split_at_mut(split[1] - split[0]);
    let (s0, s1, si);
    if pass.backward {
        si = kernel(iface, vels, pass);
        s0 = kernel(d0, vels, pass);
        s1 = kernel(d1, vels, pass);
    } else {
        s0 = kernel(d0, vels, pass);
        s1 = kernel(d1, vels, pass);
        si = kernel(iface, vels, pass);
    }
    Sums {
        dv2: (s0.dv2 + s1.dv2) + si.dv2,
        wr2: (s0.wr2 + s1.wr2) + si.wr2,
        fallbacks: s0.fallbacks + s1.fallbacks + si.fallbacks,
    }
}

/// The convergence norm from the sums of a sweep (module docs).
fn norm(s: Sums) -> Real {
    if s.wr2 > 0.0 {
        (s.dv2 / s.wr2).sqrt()
    } else if s.dv2 > 0.0 {
        Real::INFINITY
    } else {
        0.0
    }
}

/// A whole NLGS solve on two threads, with the same schedule as [`run`].
///
/// The calling thread sweeps domain 0, a helper task on another rayon worker sweeps
/// domain 1, then the caller sweeps the interface and evaluates the norm. The helper
/// lives for the whole solve and spins between sweeps, so each sweep costs one
/// hand-over of a few atomics instead of a thread wake-up. Domain 1's part of a sweep
/// is *claimed* (compare-and-swap) by whichever thread gets to it first: if the helper
/// has not started (the other worker is busy) or lags, the caller sweeps domain 1
/// itself, so the solve never waits for a thread that is not running. Either way each
/// part is swept exactly once per sweep on the same data: the bits do not depend on
/// which thread did it.
struct TwoThreads {
    split: [usize; 2],
    vels: Vels,
    params: CdParams,
    /// Sweeps done before this solve (the parity of the symmetric sweeps).
    before: u64,
}

/// Domain 1's rows as the helper and the caller share them (see [`TwoThreads`]).
struct Shared<R> {
    ptr: *mut R,
    len: usize,
}

// SAFETY: the claim protocol of `TwoThreads` gives one thread at a time access.
unsafe impl<R: Send> Send for Shared<R> {}
unsafe impl<R: Send> Sync for Shared<R> {}

impl<R> Shared<R> {
    /// SAFETY: the caller must hold the claim of the current sweep.
    #[allow(clippy::mut_from_ref)]
    unsafe fn rows(&self) -> &mut [R] {
        unsafe { std::slice::from_raw_parts_mut(self.ptr, self.len) }
    }
}

/// Spins until `f` holds; yields to the scheduler now and then, so that a waiting
/// thread does not starve the one it waits for on a busy machine.
#[inline]
fn spin_until(mut f: impl FnMut() -> bool) {
    let mut n = 0u32;
    while !f() {
        n = n.wrapping_add(1);
        if n.is_multiple_of(4096) {
            std::thread::yield_now();
        } else {
            std::hint::spin_loop();
        }
    }
}

impl TwoThreads {
    /// Sweeps until converged or the cap; returns the outcome and the local fallbacks.
    fn solve<R: RowData + Send>(&self, rows: &mut [R], kernel: KernelFn<R>) -> (SolveOutcome, u64) {
        use std::sync::atomic::{AtomicU64, Ordering::*};
        const STOP: u64 = u64::MAX;
        let (d0, rest) = rows.split_at_mut(self.split[0]);
        let (d1, iface) = rest.split_at_mut(self.split[1] - self.split[0]);
        let d1 = Shared {
            ptr: d1.as_mut_ptr(),
            len: d1.len(),
        };
        let vels = self.vels;
        // `go`: (sweep number << 2) | partial << 1 | backward, published by the caller;
        // `claimed` and `done`: the last sweep whose domain-1 part was claimed, finished.
        let (go, claimed, done) = (AtomicU64::new(0), AtomicU64::new(0), AtomicU64::new(0));
        let sums1 = [AtomicU64::new(0), AtomicU64::new(0), AtomicU64::new(0)];
        let sweep_d1 = |k: u64, pass: Pass| {
            // SAFETY: called only by the thread whose compare-and-swap claimed sweep k.
            let s = kernel(unsafe { d1.rows() }, vels, pass);
            sums1[0].store(s.dv2.to_bits(), Relaxed);
            sums1[1].store(s.wr2.to_bits(), Relaxed);
            sums1[2].store(s.fallbacks, Relaxed);
            done.store(k, Release);
        };
        let claim = |k: u64| claimed.compare_exchange(k - 1, k, AcqRel, Acquire).is_ok();
        let mut out = SolveOutcome {
            iterations: 0,
            residual: Real::INFINITY,
            converged: false,
        };
        let mut fallbacks = 0;
        rayon::scope(|scope| {
            scope.spawn(|_| {
                let mut last = 0;
                loop {
                    let mut g = 0;
                    spin_until(|| {
                        g = go.load(Acquire);
                        g != last
                    });
                    if g == STOP {
                        break;
                    }
                    last = g;
                    let k = g >> 2;
                    let pass = Pass {
                        backward: g & 1 == 1,
                        partial: g & 2 == 2,
                    };
                    if claim(k) {
                        sweep_d1(k, pass);
                    }
                }
            });
            let mut k = 0u64;
            while out.iterations < self.params.max_iterations.max(1) {
                k += 1;
                let pass = Pass::of(k, self.before, &self.params);
                let si_back = if pass.backward {
                    Some(kernel(iface, vels, pass))
                } else {
                    None
                };
                go.store(
                    (k << 2) | (pass.partial as u64) << 1 | pass.backward as u64,
                    Release,
                );
                let s0 = kernel(d0, vels, pass);
                if claim(k) {
                    sweep_d1(k, pass);
                } else {
                    spin_until(|| done.load(Acquire) == k);
                }
                let s1 = Sums {
                    dv2: Real::from_bits(sums1[0].load(Relaxed)),
                    wr2: Real::from_bits(sums1[1].load(Relaxed)),
                    fallbacks: sums1[2].load(Relaxed),
                };
                let si = si_back.unwrap_or_else(|| kernel(iface, vels, pass));
                let s = Sums {
                    dv2: (s0.dv2 + s1.dv2) + si.dv2,
                    wr2: (s0.wr2 + s1.wr2) + si.wr2,
                    fallbacks: s0.fallbacks + s1.fallbacks + si.fallbacks,
                };
                fallbacks += s.fallbacks;
                out.iterations += 1;
                if !pass.partial {
                    out.residual = norm(s);
                    if out.residual < self.params.tolerance {
                        out.converged = true;
                        break;
                    }
                }
            }
            go.store(STOP, Release);
        });
        (out, fallbacks)
    }
}

/// One Gauss–Seidel sweep over disk rows. `FRICTION`: tangential impulses and
/// rotations. With `w_nt = 0` the exact local solution is
/// `r_n = max(0, r_n⁰ − U_n / w_nn)` and `r_t` the stick impulse `r_t⁰ − U_t / w_tt`
/// projected on `[−μ r_n, μ r_n]`, `U` the current local velocity.
fn sweep_disks<const FRICTION: bool>(rows: &mut [DiskRow], vel: Vels, pass: Pass) -> Sums {
    // One loop per kind of sweep: a run-time test in the loop slowed full sweeps.
    if pass.partial {
        disk_loop::<FRICTION, true>(rows, vel, pass.backward)
    } else {
        disk_loop::<FRICTION, false>(rows, vel, pass.backward)
    }
}

#[inline(never)]
fn disk_loop<const FRICTION: bool, const PARTIAL: bool>(
    rows: &mut [DiskRow],
    vel: Vels,
    backward: bool,
) -> Sums {
    let mut dv2 = 0.0;
    let mut wr2 = 0.0;
    let len = rows.len();
    for k in 0..len {
        let r = &mut rows[if backward { len - 1 - k } else { k }];
        if PARTIAL && r.rn == 0.0 && r.rt == 0.0 {
            continue;
        }
        let (ia, ib) = (r.a as usize, r.b as usize);
        assert!(ia < vel.len && ib < vel.len && ia != ib);
        // SAFETY: both indices were checked just above and differ; no other thread
        // touches these bodies (see `Vels`).
        let (va, vb) = unsafe { (*vel.ptr.add(ia), *vel.ptr.add(ib)) };
        let (dx, dy) = (vb.x - va.x, vb.y - va.y);
        let un = r.nx * dx + r.ny * dy + r.bias;
        let (rn0, rt0) = (r.rn, r.rt);
        // Stick impulses from the current local velocity: x = r⁰ − U / w.
        let xn = rn0 - un * r.inv_nn;
        // SAFETY: as above.
        unsafe {
            let a = &mut *vel.ptr.add(ia);
            let b = &mut *vel.ptr.add(ib);
            if FRICTION {
                let ut = r.nx * dy - r.ny * dx + r.cb_t * vb.w - r.ca_t * va.w;
                let xt = rt0 - ut * r.inv_tt;
                let (rn, rt) = law::decoupled_from_stick(xn, xt, r.mu);
                let dn = rn - rn0;
                r.rn = rn;
                let dtg = rt - rt0;
                r.rt = rt;
                let (px, py) = (dn * r.nx - dtg * r.ny, dn * r.ny + dtg * r.nx);
                a.x -= r.ima * px;
                a.y -= r.ima * py;
                a.w -= r.ka_t * dtg;
                let (bn, bt) = (r.imb_n * dn, r.imb_t * dtg);
                b.x += bn * r.nx - bt * r.ny;
                b.y += bn * r.ny + bt * r.nx;
                b.w += r.kb_t * dtg;
                let (en, et) = (r.w_nn * dn, r.w_tt * dtg);
                let (fn_, ft) = (r.w_nn * rn, r.w_tt * rt);
                dv2 += en * en + et * et;
                wr2 += fn_ * fn_ + ft * ft;
            } else {
                let rn = law::decoupled_from_stick(xn, 0.0, 0.0).0;
                let dn = rn - rn0;
                r.rn = rn;
                a.x -= r.ima * dn * r.nx;
                a.y -= r.ima * dn * r.ny;
                let bn = r.imb_n * dn;
                b.x += bn * r.nx;
                b.y += bn * r.ny;
                let (en, fn_) = (r.w_nn * dn, r.w_nn * rn);
                dv2 += en * en;
                wr2 += fn_ * fn_;
            }
        }
    }
    Sums {
        dv2,
        wr2,
        fallbacks: 0,
    }
}

/// One Gauss–Seidel sweep over general rows (3 DOF per particle). `FRICTION`:
/// tangential impulses and the general 2×2 exact solve (`w_nt ≠ 0`,
/// `law::solve_prepared` with the row's reciprocals); otherwise the normal impulse
/// only.
fn sweep_general<const FRICTION: bool>(rows: &mut [Row], vel: Vels, pass: Pass) -> Sums {
    // One loop per kind of sweep: a run-time test in the loop made full frictionless
    // sweeps of hexagons twice as slow (12.2 against 6.4 ns per point).
    if pass.partial {
        general_loop::<FRICTION, true>(rows, vel, pass.backward)
    } else {
        general_loop::<FRICTION, false>(rows, vel, pass.backward)
    }
}

#[inline(never)]
fn general_loop<const FRICTION: bool, const PARTIAL: bool>(
    rows: &mut [Row],
    vel: Vels,
    backward: bool,
) -> Sums {
    let mut dv2 = 0.0;
    let mut wr2 = 0.0;
    let mut fallbacks = 0;
    let len = rows.len();
    for k in 0..len {
        let r = &mut rows[if backward { len - 1 - k } else { k }];
        if PARTIAL && r.rn == 0.0 && r.rt == 0.0 {
            continue;
        }
        let (ia, ib) = (r.a as usize, r.b as usize);
        assert!(ia < vel.len && ib < vel.len && ia != ib);
        // SAFETY: both indices were checked just above and differ; no other thread
        // touches these bodies (see `Vels`).
        let (va, vb) = unsafe { (*vel.ptr.add(ia), *vel.ptr.add(ib)) };
        let (dx, dy) = (vb.x - va.x, vb.y - va.y);
        let un = r.nx * dx + r.ny * dy + r.bias + (r.cb_n * vb.w - r.ca_n * va.w);
        let (rn0, rt0) = (r.rn, r.rt);
        let (rn, rt);
        if FRICTION {
            let ut = r.nx * dy - r.ny * dx + r.cb_t * vb.w - r.ca_t * va.w;
            let qn = un - (r.w_nn * rn0 + r.w_nt * rt0);
            let qt = ut - (r.w_nt * rn0 + r.w_tt * rt0);
            let lp = law::LocalProblem {
                w_nn: r.w_nn,
                w_nt: r.w_nt,
                w_tt: r.w_tt,
                q_n: qn,
                q_t: qt,
                mu: r.mu,
            };
            let (a, b, s) = law::solve_prepared(&lp, &r.inv);
            fallbacks += (s == law::LocalState::Fallback) as u64;
            rn = a;
            rt = b;
        } else {
            let qn = un - r.w_nn * rn0;
            rn = if qn >= 0.0 { 0.0 } else { -qn * r.inv.inv_nn };
            rt = 0.0;
        }
        let (dn, dtg) = (rn - rn0, rt - rt0);
        r.rn = rn;
        r.rt = rt;
        // Velocity updates, in place.
        let (px, py) = (dn * r.nx - dtg * r.ny, dn * r.ny + dtg * r.nx);
        let (bn, bt) = (r.imb_n * dn, r.imb_t * dtg);
        // SAFETY: as above.
        unsafe {
            let a = &mut *vel.ptr.add(ia);
            a.x -= r.ima * px;
            a.y -= r.ima * py;
            a.w -= r.ka_n * dn + r.ka_t * dtg;
            let b = &mut *vel.ptr.add(ib);
            b.x += bn * r.nx - bt * r.ny;
            b.y += bn * r.ny + bt * r.nx;
            b.w += r.kb_n * dn + r.kb_t * dtg;
        }
        // Convergence sums (without friction, of the normal part only).
        if FRICTION {
            let (en, et) = (r.w_nn * dn + r.w_nt * dtg, r.w_nt * dn + r.w_tt * dtg);
            let (fn_, ft) = (r.w_nn * rn + r.w_nt * rt, r.w_nt * rn + r.w_tt * rt);
            dv2 += en * en + et * et;
            wr2 += fn_ * fn_ + ft * ft;
        } else {
            let (en, fn_) = (r.w_nn * dn, r.w_nn * rn);
            dv2 += en * en;
            wr2 += fn_ * fn_;
        }
    }
    Sums {
        dv2,
        wr2,
        fallbacks,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_have_the_documented_sizes() {
        assert_eq!(std::mem::size_of::<DiskRow>(), 144);
        assert_eq!(std::mem::size_of::<Row>(), 200);
        assert_eq!(std::mem::size_of::<Vel>(), 32);
    }

    #[test]
    fn morton_interleaves() {
        assert_eq!(morton(0, 0), 0);
        assert_eq!(morton(1, 0), 1);
        assert_eq!(morton(0, 1), 2);
        assert_eq!(morton(3, 3), 15);
    }
}
