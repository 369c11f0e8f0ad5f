//! Scenes: the TOML file on disk ([`SceneSpec`]) validated into a [`Scene`].
//!
//! A scene gives the packing (family, η, N, seed), the method (CD or MD) with its
//! parameters, the confining pressure and the phases: preparation (deposit + inscribe,
//! geometric), isotropic compaction, biaxial shear. Each dynamic phase declares its
//! effects — only those run — and its end criterion. Unknown keys are errors; every
//! error names the file, the key and what is allowed. Built-in scenes live in
//! `assets/scenes/` and are compiled into the binary (`demo`, `compaction`, `biaxial`).
//!
//! Units (see the README): lengths in mean diameters ⟨d⟩, the confining pressure `p0`
//! (force / length in 2D) and the areal density ρs set the time unit
//! `t0 = ⟨d⟩ √(ρs / p0)`. This module only reads and validates; it runs nothing and,
//! apart from [`Scene::from_file`], touches no files.

use crate::effect::{Damping, Effects, Friction, Gravity};
use crate::math::{Real, Vec2};
use crate::shape::{Family, Shape, parse_eta};
use crate::solver::cd::CdParams;
use crate::solver::md::MdParams;

pub use crate::sim::{Config, EndCriteria, Phase, PhaseKind};
pub use crate::solver::Method;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Built-in scenes: `(name, TOML text)`.
pub const BUILTIN: [(&str, &str); 3] = [
    ("demo", include_str!("../assets/scenes/demo.toml")),
    (
        "compaction",
        include_str!("../assets/scenes/compaction.toml"),
    ),
    ("biaxial", include_str!("../assets/scenes/biaxial.toml")),
];

/// Why a scene is not valid.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SceneError {
    /// The file could not be read.
    #[error("cannot read scene file '{file}': {reason}")]
    Read {
        /// The file.
        file: String,
        /// The cause.
        reason: String,
    },
    /// Not valid TOML, a missing key, a wrong type or an unknown key.
    #[error("scene '{file}': {message}")]
    Syntax {
        /// The file (or built-in name).
        file: String,
        /// The parser's message, naming the key and the line.
        message: String,
    },
    /// A value outside what is allowed.
    #[error("scene '{file}': {key} = {value} is not allowed: {allowed}")]
    Value {
        /// The file (or built-in name).
        file: String,
        /// The key, dotted.
        key: String,
        /// The value given.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// No built-in scene of that name.
    #[error(
        "no built-in scene '{0}': built-in scenes are demo, compaction, biaxial (or give a file with --scene)"
    )]
    UnknownBuiltin(String),
}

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
    /// Time step as a fraction of the contact time π √(m_min / kn).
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
}

// ---------------------------------------------------------------- the validated scene

/// A validated scene: a named simulation configuration. It reads as its configuration
/// (`scene.n`, `scene.phases`, ...) through `Deref`. Serialised (a session's manifest)
/// as one flat table, name and description beside the configuration's keys.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(from = "FlatScene", into = "FlatScene")]
pub struct Scene {
    /// Name.
    pub name: String,
    /// What it is for.
    pub description: String,
    /// What the simulation is given.
    pub config: Config,
}

/// The serialised form of [`Scene`]: flat, as manifests have always held it. (Not
/// `#[serde(flatten)]`, which would lose the key path in a bad manifest's error.)
#[derive(Clone, Serialize, Deserialize)]
struct FlatScene {
    name: String,
    description: String,
    family: Family,
    eta: Real,
    n: usize,
    seed: u64,
    rmin: Real,
    method: Method,
    pressure: Real,
    density: Real,
    phases: Vec<Phase>,
}

impl From<FlatScene> for Scene {
    fn from(f: FlatScene) -> Scene {
        Scene {
            name: f.name,
            description: f.description,
            config: Config {
                family: f.family,
                eta: f.eta,
                n: f.n,
                seed: f.seed,
                rmin: f.rmin,
                method: f.method,
                pressure: f.pressure,
                density: f.density,
                phases: f.phases,
            },
        }
    }
}

impl From<Scene> for FlatScene {
    fn from(s: Scene) -> FlatScene {
        let c = s.config;
        FlatScene {
            name: s.name,
            description: s.description,
            family: c.family,
            eta: c.eta,
            n: c.n,
            seed: c.seed,
            rmin: c.rmin,
            method: c.method,
            pressure: c.pressure,
            density: c.density,
            phases: c.phases,
        }
    }
}

impl std::ops::Deref for Scene {
    type Target = Config;
    fn deref(&self) -> &Config {
        &self.config
    }
}

impl std::ops::DerefMut for Scene {
    fn deref_mut(&mut self) -> &mut Config {
        &mut self.config
    }
}

impl Scene {
    /// A built-in scene by name.
    pub fn builtin(name: &str) -> Result<Scene, SceneError> {
        let (n, text) = BUILTIN
            .iter()
            .find(|(n, _)| *n == name)
            .ok_or_else(|| SceneError::UnknownBuiltin(name.to_string()))?;
        Scene::from_toml(text, &format!("built-in {n}"))
    }

    /// Reads and validates a scene file.
    pub fn from_file(path: &Path) -> Result<Scene, SceneError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| SceneError::Read {
            file: file.clone(),
            reason: e.to_string(),
        })?;
        Scene::from_toml(&text, &file)
    }

    /// Parses and validates TOML text; `file` names it in errors.
    pub fn from_toml(text: &str, file: &str) -> Result<Scene, SceneError> {
        let spec: SceneSpec = toml::from_str(text).map_err(|e| SceneError::Syntax {
            file: file.to_string(),
            message: syntax_message(text, &e),
        })?;
        spec.validate(file)
    }

    /// "cd" or "md".
    pub fn method_name(&self) -> &'static str {
        self.method.name()
    }
}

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
                eta: Some(toml::Value::Float(self.eta)),
                n: self.n as i64,
                seed: self.seed as i64,
                rmin: Some(self.rmin),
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
            },
        }
    }
}

/// One line for a TOML error: `line L, column C (`the line`): what is wrong`. The
/// parser's own rendering spreads the quoted line and a caret over several lines; a
/// one-line message keeps `grains run`'s error a single statement while still naming
/// the key (the quoted line, or the table of a missing key) and the position.
fn syntax_message(text: &str, e: &toml::de::Error) -> String {
    let what = e.message().trim().replace('\n', " ");
    match e.span().and_then(|s| text.get(..s.start)) {
        Some(before) => {
            let line = before.matches('\n').count() + 1;
            let column = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
            let source = text.lines().nth(line - 1).unwrap_or("").trim();
            if source.is_empty() {
                format!("line {line}, column {column}: {what}")
            } else {
                format!("line {line}, column {column} (`{source}`): {what}")
            }
        }
        None => what,
    }
}

impl SceneSpec {
    /// Validates every value, naming the key and the allowed range on error.
    pub fn validate(&self, file: &str) -> Result<Scene, SceneError> {
        let bad = |key: &str, value: String, allowed: &str| SceneError::Value {
            file: file.to_string(),
            key: key.to_string(),
            value,
            allowed: allowed.to_string(),
        };
        let family: Family = self.packing.family.parse().map_err(|_| {
            bad(
                "packing.family",
                format!("\"{}\"", self.packing.family),
                crate::shape::FAMILY_NAMES,
            )
        })?;
        let eta = match &self.packing.eta {
            None => family.default_eta(),
            Some(toml::Value::Float(v)) => *v,
            Some(toml::Value::Integer(v)) => *v as Real,
            Some(toml::Value::String(s)) => parse_eta(s)
                .map_err(|_| bad("packing.eta", format!("\"{s}\""), "a number, or \"eta0\""))?,
            Some(v) => return Err(bad("packing.eta", v.to_string(), "a number, or \"eta0\"")),
        };
        if !family.accepts(eta) {
            return Err(bad(
                "packing.eta",
                format!("{eta}"),
                &format!(
                    "for family {} ({}): {}",
                    family.name(),
                    family.letter(),
                    family.eta_range_text()
                ),
            ));
        }
        Shape::new(family, eta, 1.0)
            .map_err(|e| bad("packing.eta", format!("{eta}"), &e.to_string()))?;
        if !(1..=10_000_000).contains(&self.packing.n) {
            return Err(bad(
                "packing.n",
                self.packing.n.to_string(),
                "a whole number from 1 to 10000000",
            ));
        }
        if self.packing.seed < 0 {
            return Err(bad(
                "packing.seed",
                self.packing.seed.to_string(),
                "a whole number ≥ 0",
            ));
        }
        let rmin = self.packing.rmin.unwrap_or(crate::packing::DEFAULT_RMIN);
        if !(rmin.is_finite() && rmin > 0.0) {
            return Err(bad("packing.rmin", rmin.to_string(), "a positive length"));
        }
        let positive = |key: &str, v: Real| positive(&bad, key, v);
        let pressure = positive("material.pressure", self.material.pressure)?;
        let density = positive("material.density", self.material.density)?;
        let method = self.method.validate(&bad)?;
        if self.phases.is_empty() {
            return Err(bad(
                "phase",
                "[]".into(),
                "at least one [[phase]] (compaction, then optionally shear)",
            ));
        }
        let phases = self
            .phases
            .iter()
            .enumerate()
            .map(|(i, p)| p.validate(i, &bad))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Scene {
            name: self.name.clone(),
            description: self.description.clone(),
            config: Config {
                family,
                eta,
                n: self.packing.n as usize,
                seed: self.packing.seed as u64,
                rmin,
                method,
                pressure,
                density,
                phases,
            },
        })
    }
}

/// Builds the error of a value out of range: key, value, what is allowed.
type Bad<'a> = dyn Fn(&str, String, &str) -> SceneError + 'a;

/// The value if it is finite and positive, else the error naming `key`.
fn positive(bad: &Bad, key: &str, v: Real) -> Result<Real, SceneError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(bad(key, v.to_string(), "a positive number"))
    }
}

impl MethodSpec {
    /// `[method]` validated into the solver's own parameters.
    fn validate(&self, bad: &Bad) -> Result<Method, SceneError> {
        let positive = |key: &str, v: Real| positive(bad, key, v);
        Ok(match self.kind.as_str() {
            "cd" => {
                let d = CdParams::default();
                let s = self.cd.clone().unwrap_or_default();
                let max_iterations = s.max_iterations.unwrap_or(d.max_iterations as i64);
                if !(1..=1_000_000).contains(&max_iterations) {
                    return Err(bad(
                        "method.cd.max_iterations",
                        max_iterations.to_string(),
                        "1 to 1000000",
                    ));
                }
                let tolerance =
                    positive("method.cd.tolerance", s.tolerance.unwrap_or(d.tolerance))?;
                if tolerance >= 1.0 {
                    return Err(bad(
                        "method.cd.tolerance",
                        tolerance.to_string(),
                        "a number in (0, 1)",
                    ));
                }
                let overlap_budget = match s.overlap_budget {
                    Some(b) if !(b > 0.0 && b <= 1e-2) => {
                        return Err(bad(
                            "method.cd.overlap_budget",
                            b.to_string(),
                            "a length in (0, 1e-2] ⟨d⟩ (the tests hold overlaps below 1e-3)",
                        ));
                    }
                    b => b,
                };
                Method::Cd(CdParams {
                    dt: positive("method.cd.time_step", s.time_step.unwrap_or(d.dt))?,
                    tolerance,
                    max_iterations: max_iterations as u32,
                    warm_start: s.warm_start.unwrap_or(d.warm_start),
                    overlap_budget,
                    ..d
                })
            }
            "md" => {
                let d = MdParams::default();
                let s = self.md.clone().unwrap_or_default();
                let stiffness = positive(
                    "method.md.stiffness",
                    s.stiffness.unwrap_or(d.stiffness_ratio),
                )?;
                if stiffness < 1e2 {
                    return Err(bad(
                        "method.md.stiffness",
                        stiffness.to_string(),
                        "kn/p0 ≥ 100 (the benchmark asks ≥ 1000)",
                    ));
                }
                let damping = s.damping.unwrap_or(d.damping_ratio);
                if !(0.0..1.0).contains(&damping) {
                    return Err(bad(
                        "method.md.damping",
                        damping.to_string(),
                        "a fraction of critical damping in [0, 1)",
                    ));
                }
                let ratio = positive(
                    "method.md.tangential_ratio",
                    s.tangential_ratio.unwrap_or(d.tangential_ratio),
                )?;
                let frac = positive(
                    "method.md.time_step_fraction",
                    s.time_step_fraction.unwrap_or(d.time_step_fraction),
                )?;
                Method::Md(MdParams {
                    stiffness_ratio: stiffness,
                    damping_ratio: damping,
                    tangential_ratio: ratio,
                    time_step_fraction: frac,
                    ..d
                })
            }
            other => {
                return Err(bad(
                    "method.kind",
                    format!("\"{other}\""),
                    "\"cd\" or \"md\"",
                ));
            }
        })
    }
}

impl PhaseSpec {
    /// `[[phase]]` number `i` validated; its effects validated too.
    fn validate(&self, i: usize, bad: &Bad) -> Result<Phase, SceneError> {
        let p = self;
        let positive = |key: &str, v: Real| positive(bad, key, v);
        let key = |k: &str| format!("phase[{i}].{k}");
        let kind = match p.kind.as_str() {
            "compaction" => {
                if p.inertial_number.is_some() {
                    return Err(bad(
                        &key("inertial_number"),
                        format!("{:?}", p.inertial_number),
                        "only in a shear phase",
                    ));
                }
                PhaseKind::Compaction
            }
            "shear" => {
                let inertial_number = p.inertial_number.unwrap_or(1e-3);
                if !(inertial_number.is_finite() && inertial_number > 0.0 && inertial_number <= 1.0)
                {
                    return Err(bad(
                        &key("inertial_number"),
                        inertial_number.to_string(),
                        "a number in (0, 1] (quasi-static: ≤ 1e-3)",
                    ));
                }
                PhaseKind::Shear { inertial_number }
            }
            other => {
                return Err(bad(
                    &key("kind"),
                    format!("\"{other}\""),
                    "\"compaction\" or \"shear\"",
                ));
            }
        };
        let friction = match &p.effects.friction {
            None => None,
            Some(f) => {
                for (k, v) in [("particle", f.particle), ("wall", f.wall)] {
                    if !(v.is_finite() && (0.0..=10.0).contains(&v)) {
                        return Err(bad(
                            &key(&format!("effects.friction.{k}")),
                            v.to_string(),
                            "a friction coefficient in [0, 10]",
                        ));
                    }
                }
                Some(Friction {
                    particle: f.particle,
                    wall: f.wall,
                })
            }
        };
        let gravity = match &p.effects.gravity {
            None => None,
            Some(g) => {
                if !(g.x.is_finite() && g.y.is_finite()) {
                    return Err(bad(
                        &key("effects.gravity"),
                        format!("({}, {})", g.x, g.y),
                        "finite components",
                    ));
                }
                Some(Gravity {
                    acceleration: Vec2::new(g.x, g.y),
                })
            }
        };
        let damping = match &p.effects.damping {
            None => None,
            Some(d) => Some(Damping {
                rate: positive(&key("effects.damping.rate"), d.rate)?,
            }),
        };
        let e = &p.end;
        let de = EndCriteria::default();
        let max_steps = e.max_steps.unwrap_or(de.max_steps as i64);
        if max_steps < 1 {
            return Err(bad(
                &key("end.max_steps"),
                max_steps.to_string(),
                "a whole number ≥ 1",
            ));
        }
        let vertical_strain = e.vertical_strain.unwrap_or(de.vertical_strain);
        if !(vertical_strain > 0.0 && vertical_strain < 0.9) {
            return Err(bad(
                &key("end.vertical_strain"),
                vertical_strain.to_string(),
                "a strain in (0, 0.9)",
            ));
        }
        let end = EndCriteria {
            kinetic_energy: positive(
                &key("end.kinetic_energy"),
                e.kinetic_energy.unwrap_or(de.kinetic_energy),
            )?,
            packing_fraction_change: positive(
                &key("end.packing_fraction_change"),
                e.packing_fraction_change
                    .unwrap_or(de.packing_fraction_change),
            )?,
            window: positive(&key("end.window"), e.window.unwrap_or(de.window))?,
            vertical_strain,
            max_steps: max_steps as u64,
        };
        Ok(Phase {
            kind,
            effects: Effects {
                gravity,
                friction,
                wall_drives: true,
                damping,
            }
            .validated(),
            end,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_canonical_text_validates_back_into_the_same_scene() {
        for (name, _) in BUILTIN {
            let scene = Scene::builtin(name).unwrap();
            let text = scene.to_toml();
            let back = Scene::from_toml(&text, "canonical").unwrap();
            assert_eq!(back, scene, "{name}:\n{text}");
            assert_eq!(back.to_toml(), text, "{name}: not a fixed point");
        }
    }

    #[test]
    fn builtin_scenes_are_valid() {
        for (name, _) in BUILTIN {
            let s = Scene::builtin(name).unwrap();
            assert!(!s.phases.is_empty(), "{name}");
        }
        let b = Scene::builtin("biaxial").unwrap();
        assert_eq!(b.phases.len(), 2);
        assert!(b.phases[0].effects.friction.is_none());
        assert_eq!(b.phases[1].effects.friction.unwrap().particle, 0.5);
    }
}
