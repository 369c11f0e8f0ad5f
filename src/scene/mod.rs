//! Scenes: the TOML file on disk ([`SceneSpec`]) validated into a [`Scene`].
//!
//! A scene gives the packing (family, η, N, seed), the method (CD or MD) with its
//! parameters, the confining pressure and the phases: preparation (deposit + inscribe,
//! geometric), isotropic compaction, biaxial shear. Each dynamic phase declares its
//! effects — only those run — and its end criterion. Unknown keys are errors; every
//! error names the file, the key and what is allowed. Built-in scenes live in
//! `assets/scenes/` and are compiled into the binary (`demo`, `compaction`, `biaxial`,
//! `pentagons`: a user-defined polygon).
//!
//! Units (see the README): lengths in mean diameters ⟨d⟩, the confining pressure `p0`
//! (force / length in 2D) and the areal density ρs set the time unit
//! `t0 = ⟨d⟩ √(ρs / p0)`. This module only reads and validates; it runs nothing and,
//! apart from [`Scene::from_file`], touches no files.

use crate::effect::{Damping, Effects, Friction, Gravity};
use crate::math::{Real, Vec2};
use crate::shape::{Family, PolygonDef, PolygonError, PolygonInput, parse_eta};
use crate::solver::cd::CdParams;
use crate::solver::md::MdParams;

pub use crate::sim::{Config, EndCriteria, Phase, PhaseKind};
pub use crate::solver::Method;
use serde::{Deserialize, Serialize};
use std::path::Path;

mod spec;
mod validate;

pub use spec::{
    CdSpec, DampingSpec, EffectsSpec, EndSpec, FrictionSpec, GravitySpec, MaterialSpec, MdSpec,
    MethodSpec, PackingSpec, PhaseSpec, SceneSpec,
};

/// Built-in scenes: `(name, TOML text)`.
pub const BUILTIN: [(&str, &str); 4] = [
    ("demo", include_str!("../../assets/scenes/demo.toml")),
    (
        "compaction",
        include_str!("../../assets/scenes/compaction.toml"),
    ),
    ("biaxial", include_str!("../../assets/scenes/biaxial.toml")),
    (
        "pentagons",
        include_str!("../../assets/scenes/pentagons.toml"),
    ),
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
        "no built-in scene '{0}': built-in scenes are demo, compaction, biaxial, pentagons (or give a file with --scene)"
    )]
    UnknownBuiltin(String),
}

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
    #[serde(default, skip_serializing_if = "Option::is_none")]
    polygon: Option<PolygonDef>,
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
                polygon: f.polygon,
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
            polygon: c.polygon,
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
    #[doc(hidden)]
    pub fn method_name(&self) -> &'static str {
        self.method.name()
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

    /// A CD switch `key` is a scene key, kept through the canonical text, and absent
    /// from the text of a scene that leaves it off (a study case's name does not
    /// change); `on` reads it from the parameters.
    fn a_cd_switch_is_a_scene_key_written_only_when_on(
        key: &str,
        on: fn(&crate::solver::cd::CdParams) -> bool,
    ) {
        let off = Scene::builtin("biaxial").unwrap();
        assert!(!off.to_toml().contains(key));
        let text = off
            .to_toml()
            .replace("[method.cd]\n", &format!("[method.cd]\n{key} = true\n"));
        let with = Scene::from_toml(&text, key).unwrap();
        let crate::solver::Method::Cd(p) = with.config.method else {
            panic!("a CD scene")
        };
        assert!(on(&p));
        assert!(with.to_toml().contains(&format!("{key} = true")));
        assert_eq!(Scene::from_toml(&with.to_toml(), "again").unwrap(), with);
    }

    /// The correction on the positions is a scene key written only when on.
    #[test]
    fn split_correction_is_a_scene_key_written_only_when_on() {
        a_cd_switch_is_a_scene_key_written_only_when_on("split_correction", |p| p.split_correction);
    }

    /// The conjugate steps are a scene key written only when on.
    #[test]
    fn nncg_is_a_scene_key_written_only_when_on() {
        a_cd_switch_is_a_scene_key_written_only_when_on("nncg", |p| p.nncg);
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
