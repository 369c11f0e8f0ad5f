//! `grains scenes`: the built-in scenes listed with what each is for, and `grains
//! scenes show NAME` printing one as a complete scene file — every key written out,
//! defaults included, each with a comment saying what it means — to copy and edit
//! into a scene of one's own (`--scene FILE`). The ranges are in `docs/reference.md`.

use super::CliError;
use crate::scene::{BUILTIN, Scene};
use clap::{Args, Subcommand};

/// Arguments of `grains scenes`.
#[derive(Debug, Args)]
pub struct ScenesArgs {
    /// What to do (default: list the built-in scenes).
    #[command(subcommand)]
    pub action: Option<ScenesAction>,
}

/// `grains scenes` subcommands.
#[derive(Debug, Subcommand)]
pub enum ScenesAction {
    /// Print a built-in scene as a complete, commented scene file.
    Show {
        /// The scene: demo, compaction or biaxial.
        name: String,
    },
}

/// What each key of a scene file means (the comment written above it).
const KEY_DOCS: &[(&str, &str)] = &[
    ("name", "the scene's name"),
    ("description", "one line saying what the scene is"),
    (
        "family",
        "disk, A (trimer), B (rounded-rectangle), C (truncated-triangle), D (elongated-hexagon), polygon ([packing.polygon])",
    ),
    (
        "vertices",
        "the polygon's vertices [[x, y], ...]: convex, 3 to 62, either orientation, any unit",
    ),
    (
        "rounding",
        "the polygon's rounding radius, in the vertices' unit (0: sharp corners)",
    ),
    (
        "eta",
        "the shape parameter η (\"eta0\" for C's and D's smallest)",
    ),
    ("n", "number of particles"),
    ("seed", "seed of the radii and orientations"),
    (
        "rmin",
        "smallest radius; radii uniform by area in [rmin, 3 rmin]; 1/(3 ln 3) gives ⟨d⟩ = 1",
    ),
    (
        "kind",
        "method: \"cd\" (rigid, exact Coulomb) or \"md\" (soft); phase: \"compaction\" or \"shear\"",
    ),
    (
        "time_step",
        "CD time step, in t0 (at most the alert distance per t0, 0.02)",
    ),
    (
        "tolerance",
        "CD: NLGS convergence tolerance (tighter costs sweeps)",
    ),
    (
        "max_iterations",
        "CD: most NLGS sweeps per step; a step at the cap is counted unconverged",
    ),
    (
        "warm_start",
        "CD: start each step from the last step's impulses",
    ),
    (
        "overlap_budget",
        "CD step control: most overlap a contact may gain before the solve sees it (⟨d⟩)",
    ),
    (
        "split_correction",
        "CD: remove overlaps by moving the grains, not by giving them a velocity (true/false)",
    ),
    (
        "nncg",
        "CD: a conjugate-gradient step after each sweep, fewer sweeps per step (true/false)",
    ),
    ("stiffness", "MD: kn / p0"),
    (
        "damping",
        "MD: contact damping, a fraction of critical; effect: { rate = c } viscous damping (1 / t0)",
    ),
    ("tangential_ratio", "MD: kt / kn"),
    (
        "time_step_fraction",
        "MD: time step as a fraction of the contact time",
    ),
    (
        "pressure",
        "confining pressure p0 (force / length): sets t0 = ⟨d⟩ √(ρs / p0)",
    ),
    ("density", "areal density ρs"),
    (
        "inertial_number",
        "shear: I = ε̇ ⟨d⟩ √(ρs / p0) (quasi-static ≤ 1e-3)",
    ),
    (
        "friction",
        "{ particle = μ, wall = μ_w }; without it the phase is frictionless",
    ),
    ("gravity", "{ x, y } in ⟨d⟩ / t0²"),
    (
        "kinetic_energy",
        "compaction ends when Ek / (N p0 ⟨d⟩²) is below this …",
    ),
    (
        "packing_fraction_change",
        "… and ρ changed by less than this (relative) over the window",
    ),
    ("window", "compaction's check window (t0)"),
    ("vertical_strain", "shear ends at this vertical strain"),
    (
        "max_steps",
        "cap on the phase's steps (a safety net; prefer max_time)",
    ),
    (
        "max_time",
        "cap on the phase's duration (t0), the same for CD and MD",
    ),
    ("particle", "friction coefficient μ between particles"),
    ("wall", "friction coefficient between particles and walls"),
    ("x", "gravity, x component (⟨d⟩ / t0²)"),
    ("y", "gravity, y component (⟨d⟩ / t0²)"),
    (
        "rate",
        "viscous damping rate c (1 / t0): a force −c m v and torque −c I ω",
    ),
];

/// Runs `grains scenes`.
pub fn run(a: ScenesArgs) -> Result<(), CliError> {
    match a.action {
        None => {
            for (name, _) in BUILTIN {
                let s = Scene::builtin(name)?;
                // A polygon has no η.
                let shape = if s.family.has_eta() {
                    format!("{} {}", s.family.name(), s.eta)
                } else {
                    s.family.name().to_string()
                };
                println!(
                    "{name:<11} {} ({shape}, N = {}, {})",
                    s.description,
                    s.n,
                    s.method.name().to_uppercase()
                );
            }
            println!(
                "grains scenes show NAME prints one as a commented scene file; the keys and their ranges: docs/reference.md"
            );
        }
        Some(ScenesAction::Show { name }) => print!("{}", commented(&Scene::builtin(&name)?)),
    }
    Ok(())
}

/// The scene as a complete TOML file with a comment above every key.
pub fn commented(scene: &Scene) -> String {
    let mut out = String::from(
        "# A complete grains scene: every key written out, defaults included.\n# Ranges and units: docs/reference.md. Run it with grains run --scene FILE.\n",
    );
    for line in scene.to_toml().lines() {
        let key = line.split('=').next().unwrap_or("").trim();
        if line.contains('=')
            && !line.trim_start().starts_with('[')
            && let Some((_, doc)) = KEY_DOCS.iter().find(|(k, _)| *k == key)
        {
            out.push_str(&format!("# {doc}\n"));
        }
        out.push_str(line);
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_key_of_every_builtin_scene_is_documented_and_the_text_reads_back() {
        for (name, _) in BUILTIN {
            let s = Scene::builtin(name).unwrap();
            let text = commented(&s);
            for line in text.lines() {
                if line.contains('=') && !line.starts_with('#') && !line.starts_with('[') {
                    let key = line.split('=').next().unwrap().trim();
                    assert!(
                        KEY_DOCS.iter().any(|(k, _)| *k == key),
                        "{name}: key {key} has no comment"
                    );
                }
            }
            let back = Scene::from_toml(&text, name).unwrap();
            assert_eq!(back.to_toml(), s.to_toml(), "{name}");
        }
    }
}
