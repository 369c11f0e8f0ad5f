//! The two time integrators, the one stage list that runs them, and what they share:
//! [`Method`] (the validated parameters a scene gives), [`StepReport`] and [`Knob`].
//!
//! * `cd`: contact dynamics (Moreau–Jean, θ-method, NLGS with exact Signorini–Coulomb).
//! * `md`: molecular dynamics (spring–dashpot contacts, explicit symplectic integration).
//!
//! A step is [`step`]: the fixed list [`Stage::ALL`] (detect → time step → external
//! forces → wall drives → contact solve → update → finalize). The effects' stages
//! (`effect`) are the same code for both methods; an [`Integrator`] supplies only what
//! differs — its detection, its step length, its contact solve and its time scheme.
//! A solver owns its parameters (with units and reasons) and a scratch workspace that is
//! never saved; the state it advances is `world::World` plus `contact::ContactSet`.
//! Inside a step nothing returns `Result`: numerical trouble is reported in the
//! [`StepReport`] and the caller stops the run with a clear message.

pub mod cd;
pub mod md;

use crate::contact::{ContactForce, ContactSet, Detector};
use crate::effect::{EffectMask, Effects, FreeMotion, Stage, wall_motions};
use crate::math::Real;
use crate::world::World;
use serde::{Deserialize, Serialize};

/// What one step did and how well: read by gauges, the UI, tests and sessions.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StepReport {
    /// Index of the step just completed (world.step after it).
    pub step: u64,
    /// Solver iterations (CD: NLGS sweeps; MD: 1).
    pub iterations: u32,
    /// Convergence norm reached (CD; 0 for MD).
    pub residual: Real,
    /// True if the tolerance was reached within the iteration cap (always true for MD).
    pub converged: bool,
    /// Largest interpenetration after the step (length, ≥ 0).
    pub max_overlap: Real,
    /// True if any position, velocity or impulse became non-finite.
    pub non_finite: bool,
    /// Contact points handled.
    pub contacts: usize,
    /// Effects that were computed during the step.
    pub effects: EffectMask,
    /// The step's time step (time): the method's, or shorter under CD's step control
    /// (`cd::CdParams::overlap_budget`).
    pub dt: Real,
}

/// A knob that trades accuracy for speed, shown and turned live.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Knob {
    /// CD: NLGS tolerance of the convergence norm (dimensionless).
    Tolerance,
    /// CD: time step (t0); MD: time step as a fraction of the contact time.
    TimeStep,
    /// MD: normal stiffness kn / p0.
    Stiffness,
}

impl Knob {
    /// Name for people.
    pub fn name(self) -> &'static str {
        match self {
            Knob::Tolerance => "tolerance",
            Knob::TimeStep => "time step",
            Knob::Stiffness => "kn/p0",
        }
    }
}

/// The method and its validated parameters: what a scene's `[method]` becomes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Method {
    /// Contact dynamics.
    Cd(cd::CdParams),
    /// Molecular dynamics.
    Md(md::MdParams),
}

impl Method {
    /// "cd" or "md".
    pub fn name(&self) -> &'static str {
        match self {
            Method::Cd(_) => "cd",
            Method::Md(_) => "md",
        }
    }
}

/// How the contact solve of a step went.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolveOutcome {
    /// Sweeps done (MD: 1).
    pub iterations: u32,
    /// Convergence norm after the last sweep (MD: 0).
    pub residual: Real,
    /// True if `residual < tolerance` within the iteration cap (MD: always).
    pub converged: bool,
}

/// What the update stage found.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct UpdateOutcome {
    /// Largest interpenetration (length, ≥ 0).
    pub max_overlap: Real,
    /// True if a position, velocity or force became non-finite.
    pub non_finite: bool,
    /// Contact points handled.
    pub contacts: usize,
}

/// What differs between CD and MD in a step: detection, the step's length, the contact
/// solve and the time scheme. [`step`] runs them in the order of [`Stage::ALL`].
pub trait Integrator: Send {
    /// [`Stage::Detect`]: the contact points (or candidate pairs) the solve will see.
    fn detect(&mut self, world: &World, contacts: &mut ContactSet, detector: &mut Detector);

    /// [`Stage::TimeStep`]: the length of this step (time).
    fn step_length(&mut self, world: &World, contacts: &ContactSet) -> Real;

    /// [`Stage::ContactSolve`]: the contact impulses (CD) or forces (MD) given the free
    /// motion; `effects` are validated and give the friction.
    fn solve_contacts(
        &mut self,
        world: &World,
        contacts: &mut ContactSet,
        motion: &FreeMotion,
        effects: &Effects,
    ) -> SolveOutcome;

    /// [`Stage::Update`]: advances bodies and walls over `motion.dt` with the method's
    /// time scheme, stores the contact impulses, sets the walls' reactions.
    fn update(
        &mut self,
        world: &mut World,
        contacts: &mut ContactSet,
        motion: &FreeMotion,
    ) -> UpdateOutcome;

    /// The force at every contact point of `contacts` after the last step, in the
    /// contact frame (impulse / dt of the last step). Read-only.
    fn contact_forces(&self, contacts: &ContactSet, out: &mut Vec<ContactForce>);

    /// The time step (time units).
    fn time_step(&self) -> Real;

    /// "cd" or "md".
    fn name(&self) -> &'static str;

    /// The value of a knob, if this method has it.
    fn knob(&self, knob: Knob) -> Option<Real>;

    /// Sets a knob; `Err` says why the value is refused (e.g. an MD time step beyond
    /// the stability limit) and what is allowed.
    fn set_knob(&mut self, knob: Knob, value: Real) -> Result<(), String>;
}

/// One time step: the stages of [`Stage::ALL`], in order, with `integrator` for the
/// method's own stages and the effects' code for theirs. `motion` is scratch space.
pub fn step(
    integrator: &mut dyn Integrator,
    world: &mut World,
    contacts: &mut ContactSet,
    detector: &mut Detector,
    effects: &Effects,
    motion: &mut FreeMotion,
) -> StepReport {
    let effects = effects.validated();
    let mut dt = 0.0;
    let mut solve = SolveOutcome {
        iterations: 0,
        residual: 0.0,
        converged: true,
    };
    let mut update = UpdateOutcome::default();
    let mut report = StepReport::default();
    for stage in Stage::ALL {
        match stage {
            Stage::Detect => integrator.detect(world, contacts, detector),
            Stage::TimeStep => dt = integrator.step_length(world, contacts),
            Stage::ExternalForces => motion.external_forces(&world.bodies, &effects, dt),
            Stage::WallDrives => motion.walls = wall_motions(world, effects.wall_drives, dt),
            Stage::ContactSolve => {
                solve = integrator.solve_contacts(world, contacts, motion, &effects);
            }
            Stage::Update => update = integrator.update(world, contacts, motion),
            Stage::Finalize => report = finalize(world, dt, solve, update, effects.mask()),
        }
    }
    report
}

/// [`Stage::Finalize`]: counts the step's time and index and writes its report.
pub fn finalize(
    world: &mut World,
    dt: Real,
    solve: SolveOutcome,
    update: UpdateOutcome,
    effects: EffectMask,
) -> StepReport {
    world.time += dt;
    world.step += 1;
    StepReport {
        step: world.step,
        iterations: solve.iterations,
        residual: solve.residual,
        converged: solve.converged,
        max_overlap: update.max_overlap,
        non_finite: update.non_finite || !solve.residual.is_finite(),
        contacts: update.contacts,
        effects,
        dt,
    }
}

/// Contact forces from the impulses a solver left in the contact state: both solvers
/// store, per point, the impulse of the last step (CD: the NLGS solution; MD: force ×
/// dt), so the force is impulse / dt.
pub fn forces_from_impulses(contacts: &ContactSet, dt: Real, out: &mut Vec<ContactForce>) {
    out.clear();
    out.extend(contacts.state.iter().map(|s| ContactForce {
        normal: s.normal_impulse / dt,
        tangent: s.tangent_impulse / dt,
    }));
}

/// Builds the integrator a method asks for; `Err` says which parameter is refused and
/// what is allowed.
pub fn build(
    method: &Method,
    world: &World,
    pressure: Real,
) -> Result<Box<dyn Integrator>, String> {
    match method {
        Method::Cd(p) => Ok(Box::new(cd::CdSolver::new(*p))),
        Method::Md(p) => md::MdSolver::new(*p, world, pressure)
            .map(|m| Box::new(m) as Box<dyn Integrator>)
            .map_err(|e| e.to_string()),
    }
}
