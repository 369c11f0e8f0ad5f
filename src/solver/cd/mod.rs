//! Contact dynamics (CD): Moreau–Jean time stepping with nonlinear Gauss–Seidel (NLGS)
//! and the exact Signorini–Coulomb law at every contact point, for rigid particles.
//!
//! [`CdSolver`] supplies the method's stages of `solver::step`; the effects (gravity,
//! damping, wall drives) supply the free motion the solve starts from:
//!
//! * **detect**: every contact point with a gap below the alert distance
//!   ([`CdParams::alert`]), found by `contact::Detector`, each keeping its last
//!   impulses by key;
//! * **time step**: [`CdParams::dt`], shortened by the step control
//!   ([`CdParams::overlap_budget`], here) so that no point held gains more than the
//!   budget of overlap in the explicit part of the step;
//! * **contact solve**: one flat row per point, warm-started (`rows`: the Signorini law
//!   with gap anticipation, the degrees of freedom, the warm start), in a fixed order
//!   grouped by spatial domains and their interfaces (`schedule`); then sweeps until
//!   the convergence norm of a full sweep is below [`CdParams::tolerance`] or
//!   [`CdParams::max_iterations`] is reached (`kernels`: the local solves, the norm,
//!   partial sweeps; `paired`: two rows that share no body at once, the same bits;
//!   `parallel`: the domains of each phase on several threads; `nncg`, off by
//!   default: a conjugate-gradient step after each sweep);
//! * **update**: the θ-method for bodies and walls, the impulses kept for the next warm
//!   start, the walls' reactions, the largest interpenetration (`update`).
//!
//! Parameters, with units and the reasons for their defaults, are [`CdParams`].
//!
//! **Determinism.** The schedule depends only on the world and the contact set, the
//! convergence sums are combined in one fixed order, the relaxation and the
//! conjugate steps (off by default) follow only those sums, and there is no
//! randomised order: same inputs, same build ⇒ bit-identical results, on any number
//! of threads. Inside a step nothing returns `Result`: an unconverged solve or a
//! non-finite value is reported in the `StepReport`.
//!
//! This module does not detect contacts itself (`contact`), compute external forces
//! (`effect`), measure stresses or coordination (`measure`), or decide when a phase
//! ends (`scene`).

mod correction;
mod kernels;
mod nncg;
#[cfg(target_arch = "x86_64")]
mod paired;
mod parallel;
mod params;
mod rows;
mod schedule;
mod update;

#[doc(hidden)]
pub use kernels::Kernel;
pub use kernels::RELAX_AFTER;
pub use nncg::STALL_SWEEPS;
#[doc(hidden)]
pub use parallel::PARALLEL_MIN_ROWS;
pub use params::{CdParams, Invalid, MAX_ITERATIONS};
pub use schedule::{DOMAIN_PARTICLES, MAX_LEVELS};

use crate::contact::{ContactForce, ContactSet, Detector};
use crate::effect::{Effects, FreeMotion};
use crate::math::{Real, Vec2, perp};
use crate::solver::{Integrator, Knob, SolveOutcome, StepReport, UpdateOutcome};
use crate::world::{Side, World, is_wall};
use kernels::{Pass, Relaxation, Schedule, Sums, Vels, norm, run, sweep_disks, sweep_general};
use parallel::Domains;
use rows::{DiskRow, Row, RowData, Vel};

/// Scratch space of the solver, never saved: rebuilt from the world each step.
#[derive(Debug, Default)]
struct Workspace {
    /// Rows of the general kernels (some particle is not a disk).
    rows: Vec<Row>,
    /// Rows of the disk kernels.
    disk_rows: Vec<DiskRow>,
    /// Row `k` (of whichever vector is in use) is contact point `order[k]` of the set.
    order: Vec<u32>,
    /// Levels of the domain tree (`schedule`, "Domains").
    levels: u32,
    /// The rows of group `g` (a domain's interior or a node's interface, in phase
    /// order) are `bounds[g]..bounds[g + 1]`.
    bounds: Vec<usize>,
    keys: Vec<u128>,
    /// Node of each body (particles, then the four walls) in the domain tree, heap
    /// numbering (root 1).
    node: Vec<u8>,
    /// Slot of each body (particles, then the four walls) in `vel` and `vel0`.
    slot: Vec<u32>,
    /// Length of `vel` and `vel0` (bodies and the empty slots between groups).
    slots: usize,
    /// Scratch of the bisection: particles by node, each node's range of them, its
    /// region and cut axis; and a count per group.
    perm: Vec<u32>,
    range: Vec<(usize, usize)>,
    region: Vec<[Real; 4]>,
    axis: Vec<u8>,
    count: Vec<usize>,
    colours: Vec<u64>,
    block: Vec<(u8, u32)>,
    /// Velocities of the bodies by slot (start of step, `vel0`; current iterate, `vel`).
    vel: Vec<Vel>,
    vel0: Vec<Vel>,
    /// Start-of-step normal velocity of each row (length / time).
    un0: Vec<Real>,
    gap: Vec<Real>,
    /// With the correction on the positions (`correction`): each row's gap at the end
    /// of the step, the rows' correctors and the displacements by slot.
    end_gap: Vec<Real>,
    correct_rows: Vec<Row>,
    correct_disk_rows: Vec<DiskRow>,
    disp: Vec<Vel>,
    /// The conjugate-gradient state of a solve (`CdParams::nncg`).
    nncg: nncg::Nncg,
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
    /// Fewest rows in each spatial domain for the domains to be swept on several
    /// threads at once (default [`PARALLEL_MIN_ROWS`]; `usize::MAX` never). It decides
    /// only *how* the fixed schedule runs, never the schedule, so it cannot change any
    /// result.
    #[doc(hidden)]
    pub parallel_min_rows: usize,
    /// Fewest particles per spatial domain (default [`DOMAIN_PARTICLES`]): sets how
    /// many domains the schedule bisects the particles into. Unlike the threshold
    /// above it changes the schedule, hence the bits; for tests that need several
    /// levels of domains on a small packing.
    #[doc(hidden)]
    pub domain_particles: usize,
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
            domain_particles: DOMAIN_PARTICLES,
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
    #[doc(hidden)]
    pub fn prepare(&mut self, world: &World, contacts: &ContactSet, effects: &Effects) {
        let effects = effects.validated();
        let dt = self.controlled_dt(world, contacts);
        self.step_dt = dt;
        let motion = FreeMotion::of(world, &effects, dt);
        self.prepare_rows(world, contacts, &motion, &effects);
    }

    /// One full NLGS sweep over the prepared rows (every row), on the calling thread;
    /// returns the convergence norm (see the sweep kernels). Public for studies;
    /// [`solve`] is the one that may use several threads.
    ///
    /// [`solve`]: CdSolver::solve
    #[doc(hidden)]
    pub fn sweep(&mut self) -> Real {
        let backward = self.params.symmetric && self.sweeps % 2 == 1;
        self.sweep_pass(Pass {
            backward,
            partial: false,
            omega: 1.0,
        })
    }

    fn sweep_pass(&mut self, pass: Pass) -> Real {
        norm(self.sweep_sums(pass))
    }

    fn sweep_sums(&mut self, pass: Pass) -> Sums {
        let ws = &mut self.ws;
        self.sweeps += 1;
        let how = Schedule {
            levels: ws.levels,
            bounds: &ws.bounds,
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
        s
    }

    /// Sweeps until the norm is below the tolerance or the cap is reached.
    ///
    /// When the domains are to be swept on several threads and the caller is not one of
    /// rayon's workers, the whole loop runs inside the pool: one hand-over per solve,
    /// not one per sweep, because entering the pool from outside is expensive.
    #[doc(hidden)]
    pub fn solve(&mut self) -> SolveOutcome {
        if !self.parallel() {
            return self.solve_here();
        }
        let p = self.params;
        let on = self.start_nncg();
        let ws = &mut self.ws;
        let job = Domains {
            levels: ws.levels,
            bounds: &ws.bounds,
            vels: Vels {
                ptr: ws.vel.as_mut_ptr(),
                len: ws.vel.len(),
            },
            params: p,
            before: self.sweeps,
            threads: rayon::current_num_threads().min(1 << ws.levels),
            min_rows: self.parallel_min_rows.max(1),
        };
        let cg = on.then_some(&mut ws.nncg);
        let (out, fallbacks) = match self.kernel {
            Some(Kernel::FrictionlessDisks) => {
                job.solve(&mut ws.disk_rows, sweep_disks::<false>, cg)
            }
            Some(Kernel::FrictionDisks) => job.solve(&mut ws.disk_rows, sweep_disks::<true>, cg),
            Some(Kernel::Frictionless) => job.solve(&mut ws.rows, sweep_general::<false>, cg),
            Some(Kernel::Friction) => job.solve(&mut ws.rows, sweep_general::<true>, cg),
            None => return self.solve_here(),
        };
        self.sweeps += out.iterations as u64;
        self.local_fallbacks += fallbacks;
        out
    }

    /// True if the sweeps of the prepared rows run the domains on several threads:
    /// every domain has at least `parallel_min_rows` rows.
    fn parallel(&self) -> bool {
        let ws = &self.ws;
        let min = self.parallel_min_rows.max(1);
        rayon::current_num_threads() > 1
            && ws.bounds.len() > 1
            && schedule::phase(ws.levels, 0).all(|g| ws.bounds[g + 1] - ws.bounds[g] >= min)
    }

    /// Starts the conjugate steps of a solve from the prepared rows, if they are on
    /// (`CdParams::nncg`); true if they are.
    fn start_nncg(&mut self) -> bool {
        if !self.params.nncg || self.kernel.is_none() {
            return false;
        }
        let ws = &mut self.ws;
        if self.kernel.is_some_and(Kernel::disks) {
            ws.nncg.start(&ws.disk_rows, &ws.vel);
        } else {
            ws.nncg.start(&ws.rows, &ws.vel);
        }
        true
    }

    fn solve_here(&mut self) -> SolveOutcome {
        let mut iterations = 0;
        let mut residual = Real::INFINITY;
        let cap = self.params.max_iterations.max(1);
        let before = self.sweeps;
        let mut relax = Relaxation::new(self.params.relaxation);
        let mut cg = self.start_nncg();
        while iterations < cap {
            let pass = Pass {
                omega: relax.omega(),
                ..Pass::of(iterations as u64 + 1, before, &self.params)
            };
            let sums = self.sweep_sums(pass);
            let norm = norm(sums);
            iterations += 1;
            // No step after the solve's last sweep: it hands on a sweep's impulses.
            let last = (!pass.partial && norm < self.params.tolerance) || iterations == cap;
            if cg && !last {
                let ws = &mut self.ws;
                let full = (!pass.partial).then_some(norm);
                if self.kernel.is_some_and(Kernel::disks) {
                    ws.nncg
                        .after_sweep(&mut ws.disk_rows, &mut ws.vel, sums, full);
                } else {
                    ws.nncg.after_sweep(&mut ws.rows, &mut ws.vel, sums, full);
                }
                cg = !ws.nncg.off();
            }
            if !pass.partial {
                relax.after_full(iterations, norm);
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
    #[doc(hidden)]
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

    /// The kernel the last prepared step used.
    #[doc(hidden)]
    pub fn kernel(&self) -> Option<Kernel> {
        self.kernel
    }

    /// How many local solves fell outside the proven existence regime
    /// (`μ |w_nt| ≥ w_nn`, see `law::cd`) since the solver was made.
    #[doc(hidden)]
    pub fn local_fallbacks(&self) -> u64 {
        self.local_fallbacks
    }

    /// Number of rows (contact points) prepared.
    #[doc(hidden)]
    pub fn rows(&self) -> usize {
        self.ws.order.len()
    }

    /// How the prepared rows are split between the spatial domains and their
    /// interfaces (see the schedule, "Domains"): `(interior rows of the domains of the
    /// first half of the tree, of the second half, interface rows)`; with two domains
    /// (below 2 × [`DOMAIN_PARTICLES`] particles) the two domains' rows and the
    /// interface's.
    #[doc(hidden)]
    pub fn domain_rows(&self) -> (usize, usize, usize) {
        let ws = &self.ws;
        let leaves = schedule::phase(ws.levels, 0);
        let half = leaves.len() / 2;
        let b = |g: usize| ws.bounds.get(g).copied().unwrap_or(0);
        (
            b(half),
            b(leaves.end) - b(half),
            ws.order.len() - b(leaves.end),
        )
    }

    /// The rows of each group of each phase of a sweep (see the schedule, "Domains"):
    /// the domains first, then each level of interfaces up to the root's. As work
    /// counts, what limits a sweep on many threads: a phase takes at least as long as
    /// its largest group.
    #[doc(hidden)]
    pub fn phase_rows(&self) -> Vec<Vec<usize>> {
        let ws = &self.ws;
        if ws.bounds.len() < 2 {
            return Vec::new();
        }
        (0..=ws.levels)
            .map(|p| {
                schedule::phase(ws.levels, p)
                    .map(|g| ws.bounds[g + 1] - ws.bounds[g])
                    .collect()
            })
            .collect()
    }

    /// The current iterate's impulses `(r_n, r_t)` (force × time) of each prepared
    /// contact point, in the order of the contact set (not the sweep order). For studies
    /// of convergence; `finish` stores the same values in the contact set.
    #[doc(hidden)]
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
        let p = match knob {
            Knob::Tolerance => CdParams {
                tolerance: value,
                ..self.params
            },
            Knob::TimeStep => CdParams {
                dt: value,
                ..self.params
            },
            Knob::Stiffness => {
                return Err(
                    "CD particles are rigid: stiffness is an MD knob (switch method with m)".into(),
                );
            }
        };
        // The ranges are `CdParams::check`'s, as for scene files and the command line.
        p.check().map_err(|e| {
            format!(
                "CD {} {} is not allowed: {}",
                knob.name(),
                crate::limits::number(value),
                e.allowed
            )
        })?;
        self.params = p;
        Ok(())
    }
}
