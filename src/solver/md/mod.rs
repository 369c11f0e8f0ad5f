//! Molecular dynamics (MD, soft-particle DEM): linear spring–dashpot contacts with a
//! tangential spring history, integrated by an explicit symplectic scheme.
//!
//! [`MdSolver`] supplies the method's stages of `solver::step`; the effects (gravity,
//! damping, wall drives) supply the free motion the kick starts from:
//!
//! * **detect**: the Verlet neighbour list, rebuilt only when some surface point may
//!   have moved by half the skin (`neighbours`);
//! * **time step**: the fraction [`MdParams::time_step_fraction`] of the contact time,
//!   refused beyond the stability limit ([`MdSolver::stability_limit`]);
//! * **contact solve**: one force pass over the listed pairs in fixed chunks of bodies —
//!   the exact contact points, their springs carried over by key, their forces from
//!   `law::md` (`forces`; the circles of disks and trimers in `circles`);
//! * **update**: symplectic Euler in its leapfrog form, kick then drift, for bodies and
//!   pressure-driven walls (`update`).
//!
//! Contact forces are written into the contact state as impulses over the step
//! (`normal_impulse = f_n dt`, `tangent_impulse = f_t dt`, on body `b`, along `n` and
//! `perp(n)`), so gauges compute forces as impulse / dt for both solvers.
//! `StepReport::max_overlap` is the largest overlap seen by this step's force pass, at
//! the positions the step started from. Parameters, with units and the reasons for
//! their defaults, are [`MdParams`] and the `DEFAULT_*` constants.
//!
//! **State and determinism.** The tangential springs live in the `ContactSet` (state);
//! the neighbour list and every buffer live in the solver's workspace, never saved, and
//! change no result. Same inputs, same build ⇒ the same bits whatever the number of
//! threads (fixed chunks, ordered sums) and whether the run was resumed; tested bit for
//! bit (a much larger skin rebuilt every step; a resumed run; 1 and 2 threads). Whether
//! a step uses one thread or all of them is therefore free, and timed (`threads`).
//!
//! This module does not: detect contacts itself beyond circles and walls (it calls
//! `contact`), give shapes other than disks and trimers a fast path (they go through
//! the narrow-phase dispatcher on listed pairs, without the side-to-side hysteresis
//! history), adapt the skin, reorder bodies for locality (bodies keep their order; a
//! deposited packing is spatially coherent), choose end criteria of a phase (the scene
//! does), or clip the dashpot (see `law::md`).

mod circles;
mod forces;
mod neighbours;
mod params;
mod threads;
mod update;

pub use params::{
    DEFAULT_DAMPING_RATIO, DEFAULT_SKIN_RATIO, DEFAULT_STIFFNESS_RATIO, DEFAULT_TANGENTIAL_RATIO,
    DEFAULT_TIME_STEP_FRACTION, MdParams,
};

/// The work of a step below which it runs on one thread even in a pool of several:
/// listed pairs, weighted by what a second thread gains on them (2 for two disks, 12
/// for shapes through the narrow phase, 1 for circle-based bodies, whose per-step
/// circles are written on one thread and read on the other). **(choice)** 16 000: on
/// two cores a second thread slows a step of 1 000 disks and of 1 000 or 5 000 trimers
/// (its stages cost more to hand over, and their data to move between the cores, than
/// they save) and can speed one of 1 000 hexagons or 5 000 disks (`benches/README.md`).
/// Above it the step is timed both ways now and then and takes the faster (`threads`).
/// The choice changes no result: both paths give the same bits.
pub const DEFAULT_PARALLEL_MIN_WORK: usize = 16_000;

static PARALLEL_MIN_WORK: AtomicUsize = AtomicUsize::new(DEFAULT_PARALLEL_MIN_WORK);

/// Sets, for the whole process, the work below which MD steps run on one thread (see
/// [`DEFAULT_PARALLEL_MIN_WORK`]; above it the steps are timed on one and on all
/// threads and take the faster, `threads`); 0 runs every step on all the pool's
/// threads, untimed, as the tests of thread-count independence need. Changes no
/// result, only the time.
pub fn set_parallel_min_work(work: usize) {
    PARALLEL_MIN_WORK.store(work, Ordering::Relaxed);
}

use crate::contact::narrow::{Circles, Prim};
use crate::contact::{ContactPoint, ContactSet, Detector, PointState, broad};
use crate::effect::{Effects, FreeMotion};
use crate::law::md::contact_time;
use crate::math::{Real, Vec2};
use crate::solver::{Integrator, Knob, SolveOutcome, StepReport, UpdateOutcome};
use crate::world::World;
use forces::{ChunkOut, Halo, Load, PassTotals, PointForce};
use neighbours::Neighbour;
use std::sync::atomic::{AtomicUsize, Ordering};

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
    /// A parameter outside its range (`limits`).
    #[error(transparent)]
    Invalid(Box<crate::limits::OutOfRange>),
    /// The requested time step exceeds the explicit scheme's stability limit.
    #[error(
        "MD time step of {:.3} contact times exceeds the explicit scheme's stability limit of {fraction:.3} (contact time T_c = {contact_time:.3e} t0): give a time step fraction of at most {}",
        .dt / .contact_time,
        (.fraction * 1e3).floor() / 1e3
    )]
    TimeStepTooLarge {
        /// Requested step (time).
        dt: Real,
        /// Largest stable step (time).
        limit: Real,
        /// The limit as a fraction of the contact time.
        fraction: Real,
        /// `T_c = π √(m_c / kn)` (time).
        contact_time: Real,
    },
    /// The world has no particles (no contact time is defined).
    #[error("the MD solver needs at least one particle")]
    NoParticles,
}

/// Scratch space, never saved: nothing in it changes a result, only which pairs are
/// tested (see `neighbours`).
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
    /// True if every particle is made of circles, disks or trimers (cached with
    /// `disk_radius`): then no pair goes through the narrow phase and `placed` is unused.
    all_circles: bool,
    /// Each body's circles this step (disks and trimer lobes), unless all are disks.
    circles: Vec<Circles>,
    /// Each body placed in the world this step (`narrow::prim_of`), unless all are made
    /// of circles: polygons, capsules and hulls are placed once per step, not once per
    /// pair.
    placed: Vec<Prim>,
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
    force: Vec<PointForce>,
    /// Parallel path: one output per chunk; the first `pending` are yet to be gathered
    /// into `points` and `state`.
    outs: Vec<ChunkOut>,
    pending: usize,
    /// This step runs its stages on all the pool's threads (decided by the force pass:
    /// see [`DEFAULT_PARALLEL_MIN_WORK`] and `threads`).
    parallel: bool,
    threads: threads::ThreadChoice,
    /// Each body's contact force and torque, from the force pass, for the kick.
    load: Vec<Load>,
    /// The instances the force pass's disk chunks and the integration run (the same
    /// bits): the widest the CPU has, unless a test asked for a narrower one.
    instructions: Instructions,
}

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
    /// Smallest effective mass along a contact normal, `m_c` (mass).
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

/// The larger of a running maximum `m` and `x`, by a compare: like `f64::max` it leaves
/// a NaN `x` out, in fewer instructions (the largest overlap, the largest displacement).
#[inline(always)]
fn larger(m: Real, x: Real) -> Real {
    if x > m { x } else { m }
}

/// The instruction sets that the force pass's disk chunks and the integration have
/// instances for, narrowest first; all give the same bits. `Avx512` is its F and VL
/// subsets on 256-bit registers (the AVX2 lanes, with twice the registers); the
/// integration takes AVX2's instance there.
#[doc(hidden)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord)]
pub enum Instructions {
    #[default]
    Baseline,
    Avx2,
    Avx512,
}

impl Instructions {
    /// The widest set this CPU runs (x86_64; elsewhere the baseline). Each check is a
    /// cached load.
    #[inline]
    pub fn detected() -> Instructions {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::is_x86_feature_detected as has;
            if has!("avx2") {
                return if has!("avx512f") && has!("avx512vl") {
                    Instructions::Avx512
                } else {
                    Instructions::Avx2
                };
            }
        }
        Instructions::Baseline
    }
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
    /// `T_c = π √(m_c / kn)` of the most mobile contact (`m_c` the smallest effective
    /// mass along a contact normal, `1 / (1/m + ℓ²/I)` with the shape's
    /// [`Shape::normal_lever`](crate::shape::Shape::normal_lever) ℓ; the lightest mass
    /// for disks), and the time step. Refuses a
    /// time step beyond [`MdSolver::stability_limit`], with the limit in the error.
    pub fn new(params: MdParams, world: &World, p0: Real) -> Result<MdSolver, MdError> {
        let b = &world.bodies;
        if b.is_empty() {
            return Err(MdError::NoParticles);
        }
        // The contact time is that of the most mobile contact: the smallest effective
        // mass along a contact normal, a normal force at lever ℓ turning the body too.
        // For disks ℓ = 0 and this is the lightest mass.
        let m_min = (0..b.len())
            .map(|i| 1.0 / (1.0 / b.mass[i] + b.shape[i].normal_lever().powi(2) / b.inertia[i]))
            .fold(Real::INFINITY, Real::min);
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
            ws: Workspace {
                instructions: Instructions::detected(),
                ..Workspace::default()
            },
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
        p.check().map_err(|e| MdError::Invalid(Box::new(e)))?;
        let kn = p.stiffness_ratio * p0;
        let kt = p.tangential_ratio * kn;
        let contact_time = contact_time(self.m_min, kn);
        let omega = (2.0 * kn.max(kt) * self.inv_mass_max).sqrt();
        let z = p.damping_ratio;
        let stability_limit = 2.0 * ((1.0 + z * z).sqrt() - z) / omega;
        let f = p.time_step_fraction;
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
    /// Contact time `T_c = π √(m_c / kn)` of the most mobile contact (time).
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
    #[doc(hidden)]
    pub fn rebuilds(&self) -> u64 {
        self.ws.rebuilds
    }
    /// Number of pairs (particle–particle and particle–wall) in the neighbour list.
    #[doc(hidden)]
    pub fn neighbour_pairs(&self) -> usize {
        self.ws.pairs.len()
    }
    /// Runs the force pass's chunks and the integration in their instances for
    /// `instructions`, or the widest below it that the CPU has: for the test that all
    /// instances give the same bits. Returns the set taken.
    #[doc(hidden)]
    pub fn use_instructions(&mut self, instructions: Instructions) -> Instructions {
        self.ws.instructions = instructions.min(Instructions::detected());
        self.ws.instructions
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::packing::{DEFAULT_RMIN, Packing, default_width, deposit, inscribe, sample_radii};
    use crate::shape::Family;

    /// `n` particles of `family` at `eta`, deposited and inscribed with `seed`, in their
    /// enclosing walls.
    fn world(n: usize, family: Family, eta: Real, seed: u64) -> World {
        let r = sample_radii(n, DEFAULT_RMIN, seed).unwrap();
        let d = deposit(&r, default_width(&r)).unwrap();
        let p: Packing = inscribe(&d, family, eta, seed).unwrap();
        World::enclosing(
            &p.shapes,
            &p.centres,
            &p.angles,
            (p.width, p.height),
            1.0,
            1,
        )
    }

    fn small_world() -> World {
        world(20, Family::Disk, 0.0, 1)
    }

    #[test]
    fn the_avx2_and_avx512_instances_give_the_baseline_bits() {
        use crate::effect::Friction;
        let effects = Effects {
            friction: Some(Friction {
                particle: 0.5,
                wall: 0.3,
            }),
            ..Effects::default()
        };
        // The disks' chunk, and the general one on trimers (circles) and on hexagons
        // (the narrow phase).
        for (family, eta, n, squeeze) in [
            (Family::Disk, 0.0, 120, 0.97),
            (Family::Trimer, 0.4, 60, 0.9),
            (Family::TruncatedTriangle, 0.3, 40, 0.9),
        ] {
            let mut w = world(n, family, eta, 3);
            // Squeezed, so that particles and walls overlap and the springs load and
            // slide.
            for x in &mut w.bodies.position {
                *x *= squeeze;
            }
            let run = |instructions: Instructions| {
                let mut w = w.clone();
                let mut s = MdSolver::new(MdParams::default(), &w, 1.0).unwrap();
                s.use_instructions(instructions);
                let (mut c, mut det) = (ContactSet::default(), Detector::new());
                let (mut most, mut springs) = (0, false);
                for _ in 0..300 {
                    s.step(&mut w, &mut c, &mut det, &effects);
                    most = most.max(c.len());
                    springs |= c.state.iter().any(|s| s.tangent_spring != 0.0);
                }
                (w, c, most, springs)
            };
            let base = run(Instructions::Baseline);
            // Enough points for groups of four (and some left over), springs loaded.
            assert!(base.2 > n, "{family:?}: at most {} points", base.2);
            assert!(base.3, "{family:?}: no spring loaded");
            let bits = |w: &World| -> Vec<u64> {
                let b = &w.bodies;
                (0..b.len())
                    .flat_map(|i| {
                        let (x, v) = (b.position[i], b.velocity[i]);
                        [x.x, x.y, v.x, v.y, b.angle[i], b.spin[i]].map(f64::to_bits)
                    })
                    .collect()
            };
            // Each set the CPU has (a narrower one stands in for a missing one).
            for wide in [Instructions::Avx2, Instructions::Avx512] {
                let fast = run(wide);
                assert_eq!(bits(&base.0), bits(&fast.0), "{family:?} {wide:?}");
                assert_eq!(base.1.points, fast.1.points, "{family:?} {wide:?}");
                assert_eq!(base.1.state, fast.1.state, "{family:?} {wide:?}");
            }
        }
    }

    #[test]
    fn the_direct_circle_path_gives_the_narrow_phase_points() {
        for family in [Family::Disk, Family::Trimer] {
            let eta = if family == Family::Disk { 0.0 } else { 0.4 };
            let mut w = world(40, family, eta, 2);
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
        match MdSolver::new(bad, &w, 1.0) {
            Err(MdError::Invalid(e)) => assert_eq!(e.key, "stiffness"),
            other => panic!("{other:?}"),
        }
    }
}
