//! The scene arguments every simulating subcommand shares (`explore`, `run`,
//! `snapshot`): which scene, the overrides of its family, η, N, seed and method, the
//! physics a scientist varies (friction, pressure, inertial number, MD stiffness and
//! damping), the accuracy knobs (CD tolerance, time step) and phase caps (final
//! strain, step cap).
//!
//! One declaration (flattened into each subcommand with `#[command(flatten)]`) and one
//! [`SceneArgs::scene`] that applies and re-validates the overrides, so the commands
//! cannot drift apart in what they accept or how they check it. This file does not
//! run anything.

use super::{CliError, count_arg, eta_arg, family_arg, positive_arg};
use crate::effect::Friction;
use crate::scene::{Method, PhaseKind, Scene};
use crate::shape::Family;
use crate::sim::MethodKind;
use crate::solver::cd::CdParams;
use crate::solver::md::MdParams;
use clap::Args;
use std::path::PathBuf;

/// Which scene, and the overrides of what it prepares.
#[derive(Clone, Debug, Default, Args)]
pub struct SceneArgs {
    /// A built-in scene: demo, compaction, biaxial, pentagons (default: demo for `explore`,
    /// biaxial for `run` and `snapshot`, compaction for `export lammps`).
    #[arg(value_name = "SCENE", conflicts_with = "scene_file")]
    pub scene: Option<String>,
    /// A scene file (TOML) instead of a built-in scene.
    #[arg(long = "scene", value_name = "FILE")]
    pub scene_file: Option<PathBuf>,
    /// Family instead of the scene's: disk, A|trimer, B|rounded-rectangle,
    /// C|truncated-triangle, D|elongated-hexagon, or polygon (the scene's
    /// [packing.polygon]); with --family alone, the family's
    /// usual η if the scene's is a disk scene or its η is not valid for the family.
    #[arg(long, value_parser = family_arg)]
    pub family: Option<Family>,
    /// η instead of the scene's (a number, or eta0).
    #[arg(long, value_parser = eta_arg, allow_hyphen_values = true)]
    pub eta: Option<f64>,
    /// Number of particles instead of the scene's.
    #[arg(short = 'n', long = "particles", value_parser = count_arg)]
    pub n: Option<usize>,
    /// Seed instead of the scene's.
    #[arg(long, value_parser = super::seed_arg, allow_hyphen_values = true)]
    pub seed: Option<u64>,
    /// Method instead of the scene's: cd or md (with that method's default settings
    /// unless the scene already uses it).
    #[arg(long, value_parser = method_arg)]
    pub method: Option<MethodKind>,
    /// CD: NLGS tolerance instead of the scene's (a number in (0, 1); the scene
    /// default 1.666e-4 is LMGC90's). Tighter costs sweeps: see the StepReport.
    #[arg(long, value_parser = positive_arg)]
    pub tolerance: Option<f64>,
    /// CD: largest ω of the adaptive over-relaxation of the NLGS sweeps instead of the
    /// scene's (1 ≤ ω < 2; 1, the default, is none). Fewer sweeps per step in shear and
    /// without friction, the same at rest with friction: see benches/README.md.
    #[arg(long, value_parser = positive_arg)]
    pub relaxation: Option<f64>,
    /// CD: remove overlaps by moving the grains after each step rather than by giving
    /// them a separation velocity, which they keep (a landing grain then rebounds):
    /// `method.cd.split_correction`. Off by default.
    #[arg(long)]
    pub split_correction: bool,
    /// CD: after each NLGS sweep, a step along a conjugate direction (the nonsmooth
    /// nonlinear conjugate gradient): fewer sweeps per step for the same stopping test:
    /// `method.cd.nncg`. Off by default.
    #[arg(long)]
    pub nncg: bool,
    /// Time step instead of the scene's: CD in t0 = ⟨d⟩ √(ρ_s / p0); MD as a fraction
    /// of the contact time π √(m_c / kn) of the most mobile contact (refused beyond the stability limit).
    #[arg(long, value_parser = positive_arg)]
    pub dt: Option<f64>,
    /// Friction coefficient μ between particles, instead of the scene's, in every phase
    /// that declares friction and every shear phase (the benchmark compacts without
    /// friction and shears at μ = 0.5).
    #[arg(long, value_parser = number_arg, allow_hyphen_values = true)]
    pub friction: Option<f64>,
    /// Confining pressure p0 instead of the scene's (force / length; sets t0).
    #[arg(long, value_parser = number_arg, allow_hyphen_values = true)]
    pub pressure: Option<f64>,
    /// Inertial number of the shear instead of the scene's (quasi-static: ≤ 1e-3).
    #[arg(long, value_parser = number_arg, allow_hyphen_values = true)]
    pub inertial_number: Option<f64>,
    /// MD: normal stiffness kn / p0 instead of the scene's.
    #[arg(long, value_parser = number_arg, allow_hyphen_values = true)]
    pub stiffness: Option<f64>,
    /// MD: contact damping as a fraction of critical damping, instead of the scene's.
    #[arg(long, value_parser = number_arg, allow_hyphen_values = true)]
    pub damping: Option<f64>,
}

/// clap value parser for a number (its range is checked with the scene's, by
/// `Config::check`, so that the message names the range and its reason).
pub fn number_arg(s: &str) -> Result<f64, String> {
    s.trim()
        .parse::<f64>()
        .map_err(|_| format!("'{s}' is not a number"))
}

/// clap value parser for a method.
pub fn method_arg(s: &str) -> Result<MethodKind, String> {
    match s.trim().to_ascii_lowercase().as_str() {
        "cd" => Ok(MethodKind::Cd),
        "md" => Ok(MethodKind::Md),
        _ => Err(format!("'{s}' is not a method: give cd or md")),
    }
}

impl SceneArgs {
    /// The scene asked for (the built-in `default` when none is named) with the
    /// overrides applied and validated; bad values are bad input ([`CliError::kind`]).
    pub fn scene(&self, default: &str) -> Result<Scene, CliError> {
        let mut scene = match (&self.scene_file, &self.scene) {
            (Some(path), _) => Scene::from_file(path)?,
            (None, Some(name)) => Scene::builtin(name)?,
            (None, None) => Scene::builtin(default)?,
        };
        if let Some(f) = self.family {
            // A disk scene's η (0) says nothing about another family's shape, nor a
            // polygon scene's (it has none).
            if self.eta.is_none()
                && (scene.family == Family::Disk
                    || !scene.family.has_eta()
                    || !f.accepts(scene.eta))
            {
                scene.eta = f.default_eta();
            }
            if f == Family::Polygon && scene.polygon.is_none() {
                return Err(CliError::Usage(
                    "--family polygon needs a scene that defines [packing.polygon] (e.g. the built-in scene pentagons)".into(),
                ));
            }
            scene.family = f;
        }
        if let Some(eta) = self.eta {
            scene.eta = eta;
        }
        if let Some(n) = self.n {
            scene.n = n;
        }
        if let Some(seed) = self.seed {
            scene.seed = seed;
        }
        match (self.method, &scene.method) {
            (Some(MethodKind::Cd), Method::Md(_)) => scene.method = Method::Cd(CdParams::default()),
            (Some(MethodKind::Md), Method::Cd(_)) => scene.method = Method::Md(MdParams::default()),
            _ => {}
        }
        if let Some(p) = self.pressure {
            scene.pressure = p;
        }
        for ph in &mut scene.phases {
            if let (PhaseKind::Shear { inertial_number }, Some(i)) =
                (&mut ph.kind, self.inertial_number)
            {
                *inertial_number = i;
            }
            if let Some(mu) = self.friction {
                let shear = matches!(ph.kind, PhaseKind::Shear { .. });
                match &mut ph.effects.friction {
                    Some(f) => f.particle = mu,
                    None if shear => {
                        ph.effects.friction = Some(Friction {
                            particle: mu,
                            wall: 0.0,
                        })
                    }
                    None => {}
                }
            }
        }
        let cd_only = |name: &str| {
            CliError::Usage(format!(
                "{name} applies to CD only (MD has no iterative solve): use --method cd"
            ))
        };
        let md_only = |name: &str| {
            CliError::Usage(format!(
                "{name} applies to MD only (CD grains are rigid and collide without rebound): use --method md"
            ))
        };
        match &mut scene.method {
            Method::Cd(s) => {
                if self.stiffness.is_some() {
                    return Err(md_only("--stiffness"));
                }
                if self.damping.is_some() {
                    return Err(md_only("--damping"));
                }
                if let Some(t) = self.tolerance {
                    s.tolerance = t;
                }
                if let Some(w) = self.relaxation {
                    s.relaxation = w;
                }
                if self.split_correction {
                    s.split_correction = true;
                }
                if self.nncg {
                    s.nncg = true;
                }
                if let Some(dt) = self.dt {
                    s.dt = dt;
                }
            }
            Method::Md(s) => {
                if self.tolerance.is_some() {
                    return Err(cd_only("--tolerance"));
                }
                if self.relaxation.is_some() {
                    return Err(cd_only("--relaxation"));
                }
                if self.split_correction {
                    return Err(cd_only("--split-correction"));
                }
                if self.nncg {
                    return Err(cd_only("--nncg"));
                }
                if let Some(dt) = self.dt {
                    s.time_step_fraction = dt;
                }
                if let Some(k) = self.stiffness {
                    s.stiffness_ratio = k;
                }
                if let Some(z) = self.damping {
                    s.damping_ratio = z;
                }
            }
        }
        // One check of the whole configuration, each error named by the option that
        // set the value, or else by the scene's key.
        scene.config.check().map_err(|e| {
            let phase_key = |k: &str| e.key.starts_with("phase[") && e.key.ends_with(k);
            let by = match e.key.as_str() {
                "packing.eta" if self.eta.is_some() => Some("--eta"),
                "packing.eta" if self.family.is_some() => Some("--family"),
                "packing.n" if self.n.is_some() => Some("-n"),
                "method.cd.time_step" | "method.md.time_step_fraction" if self.dt.is_some() => {
                    Some("--dt")
                }
                "method.cd.tolerance" if self.tolerance.is_some() => Some("--tolerance"),
                "method.cd.relaxation" if self.relaxation.is_some() => Some("--relaxation"),
                "method.md.stiffness" if self.stiffness.is_some() => Some("--stiffness"),
                "method.md.damping" if self.damping.is_some() => Some("--damping"),
                "material.pressure" if self.pressure.is_some() => Some("--pressure"),
                _ if phase_key(".inertial_number") && self.inertial_number.is_some() => {
                    Some("--inertial-number")
                }
                _ if phase_key(".friction.particle") && self.friction.is_some() => {
                    Some("--friction")
                }
                _ => None,
            };
            let value = crate::limits::number(e.value);
            match by {
                Some(opt) => {
                    CliError::Usage(format!("{opt} {value} is not allowed: {}", e.allowed))
                }
                None => CliError::Usage(format!(
                    "the scene's {} = {value} is not allowed: {}",
                    e.key, e.allowed
                )),
            }
        })?;
        Ok(scene)
    }
}

/// Caps every phase of `scene`: the shear's final vertical strain (`strain`, in
/// (0, 0.9)), each phase's step count (`max_steps`, ≥ 1) and duration (`max_time`, in
/// t0), where given.
pub fn cap_phases(
    scene: &mut Scene,
    strain: Option<f64>,
    max_steps: Option<u64>,
    max_time: Option<f64>,
) -> Result<(), CliError> {
    if let Some(e) = strain {
        if e >= 0.9 {
            return Err(CliError::Usage(format!(
                "--strain {e} is not allowed: a strain in (0, 0.9)"
            )));
        }
        for p in &mut scene.phases {
            p.end.vertical_strain = e;
        }
    }
    if let Some(m) = max_steps {
        for p in &mut scene.phases {
            p.end.max_steps = m;
        }
    }
    if let Some(t) = max_time {
        crate::limits::END_MAX_TIME
            .check(t)
            .map_err(|e| super::out_of_range("--max-time", e))?;
        for p in &mut scene.phases {
            p.end.max_time = Some(t);
        }
    }
    Ok(())
}
