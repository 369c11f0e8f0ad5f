//! The simulation: world + contacts + effects + integrator + scratch, driven through
//! the phases of a scene (compaction, shear) and by user actions.
//!
//! [`Simulation::step`] advances one time step of the current phase; [`Simulation::snapshot`]
//! and [`Simulation::gauges`] read the state without touching it, so measuring never
//! changes a trajectory. User actions ([`Action`]) are the only way the explorer and
//! session replays change a running simulation; applied at the same steps they give
//! the same trajectory. This module does not draw, read files or know about terminals.

use crate::contact::{ContactForce, ContactSet, Detector};
use crate::effect::{Effects, FreeMotion};
use crate::math::{Real, Vec2};
use crate::measure::{Gauges, NetworkOptions, Strains, inertial_number, packing_fraction, strains};
use crate::packing::{DiskPacking, Packing, default_width, deposit, inscribe_with, sample_radii};
use crate::shape::{Family, Shape};
use crate::solver::cd::CdParams;
use crate::solver::md::MdParams;
use crate::solver::{Integrator, Knob, Method, StepReport};
use crate::world::{Drive, Side, World};
use serde::{Deserialize, Serialize};

pub mod config;
pub mod run;

pub use config::{Config, EndCriteria, Phase, PhaseKind};

/// Why a simulation could not be built or changed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    /// The packing could not be prepared.
    #[error(transparent)]
    Packing(#[from] crate::packing::PackingError),
    /// The shape is not valid.
    #[error(transparent)]
    Shape(#[from] crate::shape::ShapeError),
    /// The integrator refused its parameters.
    #[error("{0}")]
    Solver(String),
}

/// A user action on a running simulation; recorded in sessions with its step.
// Variants are only ever appended: a session log stores the variant index.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Action {
    /// Re-inscribe the reference packing with this η and compact again.
    SetEta(Real),
    /// Re-inscribe with this family (at its default η if the current one is not valid)
    /// and compact again.
    SetFamily(Family),
    /// Start (or restart) isotropic compaction from the current state.
    Compact,
    /// Start biaxial shear from the current state.
    Shear,
    /// Switch method, keeping the state; contact history is reset.
    SetMethod(MethodKind),
    /// Set a knob of the current method.
    SetKnob(Knob, Real),
    /// Start this phase from the current state (what a headless run does for each
    /// phase of its scene, in order; `Compact` and `Shear` start the scene's first
    /// phase of that kind).
    StartPhase(Phase),
}

/// Relative difference of the contacts' and the walls' mean stress below which a
/// packing holds its load statically.
pub const STRESS_BALANCE: Real = 1e-2;

impl std::fmt::Display for Action {
    /// The action as people read it: `η → 0.4`, `method → md`, `time step → 5e-3`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Action::SetEta(e) => write!(f, "η → {e}"),
            Action::SetFamily(fam) => write!(f, "family → {}", fam.name()),
            Action::Compact => write!(f, "compaction"),
            Action::Shear => write!(f, "shear"),
            Action::StartPhase(p) => write!(f, "phase {}", p.kind.name()),
            Action::SetMethod(k) => write!(f, "method → {}", k.name()),
            Action::SetKnob(k, v) => write!(f, "{} → {}", k.name(), crate::limits::number(*v)),
        }
    }
}

/// CD or MD.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum MethodKind {
    /// Contact dynamics.
    Cd,
    /// Molecular dynamics.
    Md,
}

impl MethodKind {
    /// "cd" or "md".
    pub fn name(self) -> &'static str {
        match self {
            MethodKind::Cd => "cd",
            MethodKind::Md => "md",
        }
    }
}

/// What the simulation is doing, as viewers and outputs name it (serialised as its
/// [`PhaseName::name`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum PhaseName {
    /// No phase has started.
    #[default]
    Idle,
    /// Isotropic compaction.
    Compaction,
    /// Biaxial shear.
    Shear,
}

impl PhaseName {
    /// The name of a phase of this kind.
    pub fn of(kind: PhaseKind) -> PhaseName {
        match kind {
            PhaseKind::Compaction => PhaseName::Compaction,
            PhaseKind::Shear { .. } => PhaseName::Shear,
        }
    }

    /// "idle", "compaction" or "shear".
    pub fn name(self) -> &'static str {
        match self {
            PhaseName::Idle => "idle",
            PhaseName::Compaction => "compaction",
            PhaseName::Shear => "shear",
        }
    }
}

impl std::fmt::Display for PhaseName {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The phase the simulation is in.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ActivePhase {
    /// What it does.
    pub kind: PhaseKind,
    /// Its effects.
    pub effects: Effects,
    /// Its end criteria.
    pub end: EndCriteria,
    /// Step at which it started.
    pub start_step: u64,
    /// Frame size (W0, H0) when it started (strain reference).
    pub reference: (Real, Real),
    /// Packing fraction at the last end-criterion check.
    pub last_rho: Real,
    /// Time of the last end-criterion check.
    pub last_check: Real,
    /// True once its end criterion is met (or its step cap reached).
    pub done: bool,
    /// True if it ended by hitting the step cap rather than its criterion.
    pub capped: bool,
    /// Time at which it started (for [`EndCriteria::max_time`]).
    #[serde(default)]
    pub start_time: Real,
}

/// What a viewer needs of the state at a step (a copy: the viewer never holds a
/// reference into the running simulation).
#[derive(Clone, Debug)]
pub struct Snapshot {
    /// Steps done.
    pub step: u64,
    /// Simulated time (t0).
    pub time: Real,
    /// Family.
    pub family: Family,
    /// η.
    pub eta: Real,
    /// Method.
    pub method: MethodKind,
    /// Phase.
    pub phase: PhaseName,
    /// True once the phase reached its end criterion.
    pub phase_done: bool,
    /// Shapes.
    pub shapes: Vec<Shape>,
    /// Centres.
    pub positions: Vec<Vec2>,
    /// Orientations.
    pub angles: Vec<Real>,
    /// Lower-left corner of the frame.
    pub frame_min: Vec2,
    /// Upper-right corner of the frame.
    pub frame_max: Vec2,
    /// The last step's report.
    pub report: StepReport,
    /// Strains since the phase started.
    pub strains: Strains,
    /// Inertial number of the imposed shear (0 outside shear).
    pub inertial_number: Real,
    /// Time step (t0).
    pub time_step: Real,
    /// Knob values of the current method.
    pub knobs: Vec<(Knob, Real)>,
    /// Centroid velocities (⟨d⟩ / t0).
    pub velocities: Vec<Vec2>,
    /// Angular velocities (rad / t0).
    pub spins: Vec<Real>,
    /// The current phase's friction (none outside a phase or in a frictionless one).
    pub friction: Option<crate::effect::Friction>,
}

/// The world of a prepared packing: its particles at rest inside fixed walls that
/// enclose its rectangle exactly (see [`World::enclosing`]).
pub fn world_of(packing: &Packing, density: Real, seed: u64) -> World {
    World::enclosing(
        &packing.shapes,
        &packing.centres,
        &packing.angles,
        (packing.width, packing.height),
        density,
        seed,
    )
}

/// Builds the integrator for a method.
pub fn build_integrator(
    method: &Method,
    world: &World,
    pressure: Real,
) -> Result<Box<dyn Integrator>, SimError> {
    crate::solver::build(method, world, pressure).map_err(SimError::Solver)
}

/// A running simulation.
pub struct Simulation {
    config: Config,
    reference: DiskPacking,
    family: Family,
    eta: Real,
    world: World,
    contacts: ContactSet,
    detector: Detector,
    integrator: Box<dyn Integrator>,
    method: Method,
    phase: Option<ActivePhase>,
    report: StepReport,
    motion: FreeMotion,
    forces: Vec<ContactForce>,
    /// The particles' mean diameter and total area, which only a new packing changes:
    /// kept so that the per-step check ([`Simulation::trouble`]) costs O(1).
    extent: Extent,
    /// Options of the force network used by the gauges.
    pub network: NetworkOptions,
}

/// What [`Simulation::trouble`] needs of the particles: their mean diameter (length)
/// and total area (length²), fixed while the packing is.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Extent {
    mean_diameter: Real,
    area: Real,
}

impl Extent {
    fn of(world: &World) -> Extent {
        Extent {
            mean_diameter: world.mean_diameter(),
            area: world.bodies.shape.iter().map(|s| s.area()).sum(),
        }
    }
}

impl Simulation {
    /// Prepares the configuration's packing (deposit + inscription) and the method; no
    /// phase runs yet.
    pub fn new(config: &Config) -> Result<Simulation, SimError> {
        let radii = sample_radii(config.n, config.rmin, config.seed)?;
        let reference = deposit(&radii, default_width(&radii))?;
        let packing = inscribe_with(
            &reference,
            config.family,
            config.eta,
            config.polygon.as_ref(),
            config.seed,
        )?;
        let world = world_of(&packing, config.density, config.seed);
        let integrator = build_integrator(&config.method, &world, config.pressure)?;
        let extent = Extent::of(&world);
        Ok(Simulation {
            config: config.clone(),
            reference,
            family: config.family,
            eta: config.eta,
            world,
            contacts: ContactSet::default(),
            detector: Detector::new(),
            integrator,
            method: config.method,
            phase: None,
            report: StepReport::default(),
            motion: FreeMotion::default(),
            forces: Vec::new(),
            extent,
            network: NetworkOptions::default(),
        })
    }

    /// The configuration this simulation was built from.
    pub fn config(&self) -> &Config {
        &self.config
    }
    /// The state.
    pub fn world(&self) -> &World {
        &self.world
    }
    /// The contact set.
    pub fn contacts(&self) -> &ContactSet {
        &self.contacts
    }
    /// The current phase, if any.
    pub fn phase(&self) -> Option<&ActivePhase> {
        self.phase.as_ref()
    }
    /// The last step's report.
    pub fn report(&self) -> &StepReport {
        &self.report
    }
    /// Current family.
    pub fn family(&self) -> Family {
        self.family
    }
    /// The families this simulation can be re-inscribed with, in the explorer's
    /// order: the η-set, then the scene's polygon if it defines one
    /// ([`Family::cycle`]). `Action::SetFamily` with one of them re-inscribes.
    pub fn families(&self) -> Vec<Family> {
        Family::cycle(self.config.polygon.is_some())
    }
    /// Current η.
    pub fn eta(&self) -> Real {
        self.eta
    }
    /// The integrator.
    pub fn integrator(&self) -> &dyn Integrator {
        self.integrator.as_ref()
    }

    /// Replaces the state (resuming a session frame). The integrator keeps its
    /// parameters; scratch space is rebuilt on the next step.
    pub fn restore(&mut self, world: World, contacts: ContactSet, phase: Option<ActivePhase>) {
        self.family = world
            .bodies
            .shape
            .first()
            .map(|s| s.family())
            .unwrap_or(self.family);
        self.eta = world
            .bodies
            .shape
            .first()
            .map(|s| s.eta())
            .unwrap_or(self.eta);
        self.extent = Extent::of(&world);
        self.world = world;
        self.contacts = contacts;
        self.phase = phase;
    }

    /// A copy of this state (bodies, walls, contacts with their warm-start impulses, the
    /// phase) driven by a fresh integrator for `method`: what a step would give from here
    /// with other settings, leaving this simulation untouched (the accuracy study's
    /// per-step check).
    pub fn fork(&self, method: &Method) -> Result<Simulation, SimError> {
        Ok(Simulation {
            config: self.config.clone(),
            reference: self.reference.clone(),
            family: self.family,
            eta: self.eta,
            world: self.world.clone(),
            contacts: self.contacts.clone(),
            detector: Detector::new(),
            integrator: build_integrator(method, &self.world, self.config.pressure)?,
            method: *method,
            phase: self.phase,
            report: self.report,
            motion: FreeMotion::default(),
            forces: Vec::new(),
            extent: self.extent,
            network: self.network,
        })
    }

    /// The configuration's phase of a kind, or a default one (frictionless compaction; shear
    /// at μ = 0.5, I = 1e-3).
    fn phase_of(&self, compaction: bool) -> Phase {
        let found = self
            .config
            .phases
            .iter()
            .find(|p| matches!(p.kind, PhaseKind::Compaction) == compaction);
        match found {
            Some(p) => *p,
            None if compaction => Phase {
                kind: PhaseKind::Compaction,
                effects: Effects {
                    wall_drives: true,
                    ..Default::default()
                },
                end: EndCriteria::default(),
            },
            None => Phase {
                kind: PhaseKind::Shear {
                    inertial_number: 1e-3,
                },
                effects: Effects {
                    friction: Some(crate::effect::Friction {
                        particle: 0.5,
                        wall: 0.0,
                    }),
                    wall_drives: true,
                    ..Default::default()
                },
                end: EndCriteria::default(),
            },
        }
    }

    /// Imposed vertical strain rate of a shear phase (1 / t0).
    pub fn shear_rate(&self, inertial_number: Real) -> Real {
        inertial_number
            / (self.world.mean_diameter() * (self.world.density / self.config.pressure).sqrt())
    }

    /// Starts a phase from the current state: sets the wall drives (see
    /// [`PhaseKind`]) and the strain reference.
    pub fn start_phase(&mut self, phase: Phase) {
        let p0 = self.config.pressure;
        let w = &mut self.world.walls;
        for wall in w.iter_mut() {
            wall.velocity = 0.0;
        }
        w[Side::Bottom as usize].drive = Drive::Fixed;
        w[Side::Left as usize].drive = Drive::Fixed;
        w[Side::Right as usize].drive = Drive::Pressure(p0);
        match phase.kind {
            PhaseKind::Compaction => {
                w[Side::Top as usize].drive = Drive::Pressure(p0);
            }
            PhaseKind::Shear { inertial_number } => {
                let v = -self.shear_rate(inertial_number) * self.world.frame_height();
                let w = &mut self.world.walls;
                w[Side::Top as usize].drive = Drive::Velocity(v);
                w[Side::Top as usize].velocity = v;
            }
        }
        self.phase = Some(ActivePhase {
            kind: phase.kind,
            effects: phase.effects.validated(),
            end: phase.end,
            start_step: self.world.step,
            reference: (self.world.frame_width(), self.world.frame_height()),
            last_rho: packing_fraction(&self.world),
            last_check: self.world.time,
            done: false,
            capped: false,
            start_time: self.world.time,
        });
    }

    /// Starts the configuration's compaction phase.
    pub fn start_compaction(&mut self) {
        let p = self.phase_of(true);
        self.start_phase(p);
    }

    /// Starts the configuration's shear phase.
    pub fn start_shear(&mut self) {
        let p = self.phase_of(false);
        self.start_phase(p);
    }

    /// What went physically wrong in the last step: an interpenetration beyond
    /// [`run::MAX_OVERLAP`] ⟨d⟩ or a packing fraction outside (0, 1) — states no
    /// setting that suits the scene reaches, reported instead of measured.
    pub fn trouble(&self) -> Option<run::StepError> {
        let r = &self.report;
        let d = self.extent.mean_diameter;
        if r.max_overlap > run::MAX_OVERLAP * d {
            return Some(run::StepError::Overlap {
                step: r.step,
                overlap: r.max_overlap / d,
                bound: run::MAX_OVERLAP,
            });
        }
        let rho = self.extent.area / self.world.frame_area();
        if !(rho > 0.0 && rho < 1.0) {
            return Some(run::StepError::PackingFraction { step: r.step, rho });
        }
        None
    }

    /// Advances one step of the current phase (without a phase: walls fixed, no
    /// effects) and updates the phase's end criterion.
    pub fn step(&mut self) -> StepReport {
        let effects = self.phase.map(|p| p.effects).unwrap_or_default();
        self.report = crate::solver::step(
            self.integrator.as_mut(),
            &mut self.world,
            &mut self.contacts,
            &mut self.detector,
            &effects,
            &mut self.motion,
        );
        self.check_end();
        self.report
    }

    fn check_end(&mut self) {
        let Some(mut ph) = self.phase else {
            return;
        };
        if ph.done {
            return;
        }
        let over_time = ph
            .end
            .max_time
            .is_some_and(|t| self.world.time - ph.start_time >= t);
        if over_time || self.world.step - ph.start_step >= ph.end.max_steps {
            ph.done = true;
            ph.capped = true;
        } else {
            match ph.kind {
                PhaseKind::Compaction => {
                    if self.world.time - ph.last_check >= ph.end.window {
                        let rho = packing_fraction(&self.world);
                        let n = self.world.bodies.len().max(1) as Real;
                        let d = self.world.mean_diameter();
                        let ek = crate::measure::kinetic_energy(&self.world)
                            / (n * self.config.pressure * d * d);
                        let drho = ((rho - ph.last_rho) / rho).abs();
                        // The stress balance is only worked out when the floor
                        // rule needs it.
                        ph.done = ph
                            .end
                            .compaction_settled(drho, ek, || self.stresses_balanced());
                        ph.last_rho = rho;
                        ph.last_check = self.world.time;
                    }
                }
                PhaseKind::Shear { .. } => {
                    let s = strains(&self.world, ph.reference);
                    if s.yy >= ph.end.vertical_strain {
                        ph.done = true;
                    }
                }
            }
        }
        self.phase = Some(ph);
    }

    /// True if the mean stress the contacts carry equals the walls' to within
    /// [`STRESS_BALANCE`]: the packing holds its load statically.
    fn stresses_balanced(&mut self) -> bool {
        let g = self.gauges();
        let walls = 0.5 * (g.wall_stress.0 + g.wall_stress.1);
        let contacts = 0.5 * (g.principal.0 + g.principal.1);
        walls > 0.0 && ((contacts - walls) / walls).abs() < STRESS_BALANCE
    }

    /// The contact forces after the last step (read-only), into a reused buffer.
    pub fn contact_forces(&mut self) -> &[ContactForce] {
        let mut f = std::mem::take(&mut self.forces);
        self.integrator.contact_forces(&self.contacts, &mut f);
        self.forces = f;
        &self.forces
    }

    /// All gauges of the current state (read-only with respect to the trajectory).
    pub fn gauges(&mut self) -> Gauges {
        let mu = self
            .phase
            .and_then(|p| p.effects.friction)
            .map(|f| f.particle)
            .unwrap_or(0.0);
        let opts = self.network;
        let mut f = std::mem::take(&mut self.forces);
        self.integrator.contact_forces(&self.contacts, &mut f);
        let g = Gauges::compute(&self.world, &self.contacts, &f, mu, &opts);
        self.forces = f;
        g
    }

    /// Strains since the current phase started (zero without a phase).
    pub fn strains(&self) -> Strains {
        self.phase
            .map(|p| strains(&self.world, p.reference))
            .unwrap_or_default()
    }

    /// Inertial number of the current shear, from the top wall's speed over the current
    /// height: `I = (|v_top| / H) ⟨d⟩ √(ρs / p0)` (0 outside shear).
    pub fn inertial_number(&self) -> Real {
        match self.phase.map(|p| p.kind) {
            Some(PhaseKind::Shear { .. }) => {
                let rate = self.world.wall(Side::Top).velocity.abs() / self.world.frame_height();
                inertial_number(
                    rate,
                    self.world.mean_diameter(),
                    self.world.density,
                    self.config.pressure,
                )
            }
            _ => 0.0,
        }
    }

    /// A copy of what a viewer needs.
    pub fn snapshot(&self) -> Snapshot {
        let w = &self.world;
        let knobs = [Knob::Tolerance, Knob::TimeStep, Knob::Stiffness]
            .into_iter()
            .filter_map(|k| self.integrator.knob(k).map(|v| (k, v)))
            .collect();
        Snapshot {
            step: w.step,
            time: w.time,
            family: self.family,
            eta: self.eta,
            method: match self.method {
                Method::Cd(_) => MethodKind::Cd,
                Method::Md(_) => MethodKind::Md,
            },
            phase: self
                .phase
                .map_or(PhaseName::Idle, |p| PhaseName::of(p.kind)),
            phase_done: self.phase.map(|p| p.done).unwrap_or(false),
            shapes: w.bodies.shape.clone(),
            positions: w.bodies.position.clone(),
            angles: w.bodies.angle.clone(),
            frame_min: Vec2::new(
                w.wall(Side::Left).coordinate,
                w.wall(Side::Bottom).coordinate,
            ),
            frame_max: Vec2::new(w.wall(Side::Right).coordinate, w.wall(Side::Top).coordinate),
            report: self.report,
            strains: self.strains(),
            inertial_number: self.inertial_number(),
            time_step: self.integrator.time_step(),
            knobs,
            velocities: w.bodies.velocity.clone(),
            spins: w.bodies.spin.clone(),
            friction: self.phase.and_then(|p| p.effects.friction),
        }
    }

    /// Re-inscribes the reference packing with a family and η (same orientations seed),
    /// resets the state and starts compaction.
    pub fn reinscribe(&mut self, family: Family, eta: Real) -> Result<(), SimError> {
        Shape::of(family, eta, self.config.polygon.as_ref(), 1.0)?;
        let packing = inscribe_with(
            &self.reference,
            family,
            eta,
            self.config.polygon.as_ref(),
            self.config.seed,
        )?;
        let (step, time) = (self.world.step, self.world.time);
        self.world = world_of(&packing, self.config.density, self.config.seed);
        self.extent = Extent::of(&self.world);
        // Step and time keep counting, so a session's log stays in step order.
        self.world.step = step;
        self.world.time = time;
        self.contacts = ContactSet::default();
        self.family = family;
        self.eta = eta;
        self.integrator = build_integrator(&self.method, &self.world, self.config.pressure)?;
        self.start_compaction();
        Ok(())
    }

    /// Applies a user action.
    pub fn apply(&mut self, action: Action) -> Result<(), SimError> {
        match action {
            Action::SetEta(eta) => self.reinscribe(self.family, eta),
            Action::SetFamily(f) => {
                let eta = if f.has_eta() && self.family.has_eta() && f.accepts(self.eta) {
                    self.eta
                } else {
                    f.default_eta()
                };
                self.reinscribe(f, eta)
            }
            Action::Compact => {
                self.start_compaction();
                Ok(())
            }
            Action::Shear => {
                self.start_shear();
                Ok(())
            }
            Action::SetMethod(kind) => {
                let method = match (kind, self.method) {
                    (MethodKind::Cd, Method::Cd(_)) | (MethodKind::Md, Method::Md(_)) => {
                        return Ok(());
                    }
                    (MethodKind::Cd, _) => Method::Cd(match self.config.method {
                        Method::Cd(s) => s,
                        _ => CdParams::default(),
                    }),
                    (MethodKind::Md, _) => Method::Md(match self.config.method {
                        Method::Md(s) => s,
                        _ => MdParams::default(),
                    }),
                };
                self.integrator = build_integrator(&method, &self.world, self.config.pressure)?;
                self.method = method;
                for s in &mut self.contacts.state {
                    *s = Default::default();
                }
                Ok(())
            }
            Action::SetKnob(k, v) => self.integrator.set_knob(k, v).map_err(SimError::Solver),
            Action::StartPhase(p) => {
                self.start_phase(p);
                Ok(())
            }
        }
    }
}
