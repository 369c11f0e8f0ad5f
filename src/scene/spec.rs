//! The scene file as written on disk ([`SceneSpec`] and its tables, every key
//! optional where a default exists) and its canonical text: a [`Scene`] written back
//! with every key, in a fixed order, so that its text names a study's case.

use super::*;

// ---------------------------------------------------------------- the file format

/// The TOML file as written on disk.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SceneSpec {
    /// Scene name.
    pub name: String,
    /// One line saying what the scene is for.
    #[serde(default)]
    pub description: String,
    /// The packing.
    pub packing: PackingSpec,
    /// The method and its parameters.
    pub method: MethodSpec,
    /// The confining pressure p0 (force / length) and the areal density.
    #[serde(default)]
    pub material: MaterialSpec,
    /// The dynamic phases, in order.
    #[serde(rename = "phase")]
    pub phases: Vec<PhaseSpec>,
}

/// `[packing]`: preparation by deposit and inscription.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PackingSpec {
    /// Family name or letter.
    pub family: String,
    /// η: a number, or the string "eta0". Default: the family's usual value.
    #[serde(default)]
    pub eta: Option<toml::Value>,
    /// Number of particles.
    pub n: i64,
    /// Seed of radii and orientations.
    #[serde(default = "one")]
    pub seed: i64,
    /// Smallest radius (default 1/(3 ln 3): ⟨d⟩ = 1).
    #[serde(default)]
    pub rmin: Option<Real>,
    /// `[packing.polygon]`, for `family = "polygon"`: `vertices = [[x, y], ...]` (convex,
    /// either orientation, any unit) and `rounding` (same unit, default 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub polygon: Option<PolygonInput>,
}

fn one() -> i64 {
    1
}

/// `[material]`.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MaterialSpec {
    /// Confining pressure p0 (force / length). Default 1: sets the force unit.
    #[serde(default = "unit")]
    pub pressure: Real,
    /// Areal density ρs (mass / length²). Default 1: sets the mass unit.
    #[serde(default = "unit")]
    pub density: Real,
}

fn unit() -> Real {
    1.0
}

impl Default for MaterialSpec {
    fn default() -> Self {
        MaterialSpec {
            pressure: 1.0,
            density: 1.0,
        }
    }
}

/// `[method]`.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MethodSpec {
    /// "cd" or "md".
    pub kind: String,
    /// CD parameters (used when kind = "cd").
    #[serde(default)]
    pub cd: Option<CdSpec>,
    /// MD parameters (used when kind = "md").
    #[serde(default)]
    pub md: Option<MdSpec>,
}

/// `[method.cd]`.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct CdSpec {
    /// Time step in units of t0.
    pub time_step: Option<Real>,
    /// NLGS tolerance of the quadratic convergence norm.
    pub tolerance: Option<Real>,
    /// NLGS iteration cap per step.
    pub max_iterations: Option<i64>,
    /// Warm start from the previous step's impulses.
    pub warm_start: Option<bool>,
    /// Step control: the largest overlap a point may gain before the solve (⟨d⟩).
    pub overlap_budget: Option<Real>,
    /// Largest ω of the adaptive over-relaxation of the sweeps (1 = none).
    pub relaxation: Option<Real>,
    /// Correct overlaps on the positions rather than the velocities.
    pub split_correction: Option<bool>,
    /// Step along a conjugate direction after each sweep (NNCG).
    pub nncg: Option<bool>,
}

/// `[method.md]`.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct MdSpec {
    /// Normal stiffness ratio kn / p0.
    pub stiffness: Option<Real>,
    /// Normal damping as a fraction of critical.
    pub damping: Option<Real>,
    /// Tangential to normal stiffness ratio kt / kn.
    pub tangential_ratio: Option<Real>,
    /// Time step as a fraction of the contact time π √(m_c / kn) of the most mobile contact.
    pub time_step_fraction: Option<Real>,
}

/// `[[phase]]`.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PhaseSpec {
    /// "compaction" or "shear".
    pub kind: String,
    /// The effects of this phase; an effect not listed does not exist in it.
    #[serde(default)]
    pub effects: EffectsSpec,
    /// Shear only: inertial number of the imposed vertical strain rate (default 1e-3).
    #[serde(default)]
    pub inertial_number: Option<Real>,
    /// When the phase ends.
    #[serde(default)]
    pub end: EndSpec,
}

/// `[phase.effects]`.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct EffectsSpec {
    /// `friction = { particle = 0.5, wall = 0.0 }`.
    pub friction: Option<FrictionSpec>,
    /// `gravity = { x = 0, y = -1 }` (length / t0²).
    pub gravity: Option<GravitySpec>,
    /// `damping = { rate = 0.1 }` (1 / t0): a viscous force `−c m v` and torque
    /// `−c I ω` on every particle. With CD it only speeds up settling (a static end
    /// state is the same equilibrium: damping does no work at rest); frictionless
    /// compactions of non-disk shapes need it to come to rest in a reasonable time.
    pub damping: Option<DampingSpec>,
}

/// Friction coefficients.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FrictionSpec {
    /// Between particles.
    pub particle: Real,
    /// Between particles and walls.
    #[serde(default)]
    pub wall: Real,
}

/// Gravity vector.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct GravitySpec {
    /// x component.
    #[serde(default)]
    pub x: Real,
    /// y component.
    pub y: Real,
}

/// Damping rate.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DampingSpec {
    /// Rate (1 / t0).
    pub rate: Real,
}

/// `[phase.end]`.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct EndSpec {
    /// Compaction: kinetic energy per particle below this, in units of p0 ⟨d⟩².
    pub kinetic_energy: Option<Real>,
    /// Compaction: relative change of ρ over the check window below this.
    pub packing_fraction_change: Option<Real>,
    /// Compaction: the check window, in time units t0.
    pub window: Option<Real>,
    /// Shear: vertical strain at which the phase ends (default 0.3).
    pub vertical_strain: Option<Real>,
    /// Any phase: hard cap on its steps (the phase stops there and says so).
    pub max_steps: Option<i64>,
    /// Any phase: cap on its duration, in t0 (the phase stops there and says so).
    pub max_time: Option<Real>,
}

// ---------------------------------------------------------------- the validated scene
impl Scene {
    /// The scene as a file with every key written out (defaults included), in a fixed
    /// order: validating it gives this scene back. Its text ([`Scene::to_toml`]) is the
    /// canonical form that names a study's case.
    pub fn to_spec(&self) -> SceneSpec {
        let (kind, cd, md) = match self.method {
            Method::Cd(p) => (
                "cd",
                Some(CdSpec {
                    time_step: Some(p.dt),
                    tolerance: Some(p.tolerance),
                    max_iterations: Some(p.max_iterations as i64),
                    warm_start: Some(p.warm_start),
                    overlap_budget: p.overlap_budget,
                    // Written only when on, so that the canonical text (a study
                    // case's name) of a scene without it is what it was.
                    relaxation: (p.relaxation != 1.0).then_some(p.relaxation),
                    split_correction: p.split_correction.then_some(true),
                    nncg: p.nncg.then_some(true),
                }),
                None,
            ),
            Method::Md(p) => (
                "md",
                None,
                Some(MdSpec {
                    stiffness: Some(p.stiffness_ratio),
                    damping: Some(p.damping_ratio),
                    tangential_ratio: Some(p.tangential_ratio),
                    time_step_fraction: Some(p.time_step_fraction),
                }),
            ),
        };
        SceneSpec {
            name: self.name.clone(),
            description: self.description.clone(),
            packing: PackingSpec {
                family: self.family.letter().to_string(),
                eta: self
                    .family
                    .has_eta()
                    .then_some(toml::Value::Float(self.eta)),
                n: self.n as i64,
                seed: self.seed as i64,
                rmin: Some(self.rmin),
                polygon: self.polygon.as_ref().map(|p| p.input().clone()),
            },
            method: MethodSpec {
                kind: kind.to_string(),
                cd,
                md,
            },
            material: MaterialSpec {
                pressure: self.pressure,
                density: self.density,
            },
            phases: self.phases.iter().map(PhaseSpec::of).collect(),
        }
    }

    /// [`Scene::to_spec`] as TOML text (floats in round-trip form).
    pub fn to_toml(&self) -> String {
        // Serialising plain strings, numbers and tables cannot fail.
        toml::to_string(&self.to_spec()).unwrap_or_default()
    }
}

impl PhaseSpec {
    /// The file form of a validated phase, every key written.
    fn of(p: &Phase) -> PhaseSpec {
        let (kind, inertial_number) = match p.kind {
            PhaseKind::Compaction => ("compaction", None),
            PhaseKind::Shear { inertial_number } => ("shear", Some(inertial_number)),
        };
        let e = &p.effects;
        PhaseSpec {
            kind: kind.to_string(),
            effects: EffectsSpec {
                friction: e.friction.map(|f| FrictionSpec {
                    particle: f.particle,
                    wall: f.wall,
                }),
                gravity: e.gravity.map(|g| GravitySpec {
                    x: g.acceleration.x,
                    y: g.acceleration.y,
                }),
                damping: e.damping.map(|d| DampingSpec { rate: d.rate }),
            },
            inertial_number,
            end: EndSpec {
                kinetic_energy: Some(p.end.kinetic_energy),
                packing_fraction_change: Some(p.end.packing_fraction_change),
                window: Some(p.end.window),
                vertical_strain: Some(p.end.vertical_strain),
                max_steps: Some(p.end.max_steps as i64),
                max_time: p.end.max_time,
            },
        }
    }
}
