//! `grains snapshot`: runs a scene's compaction (and shear to a strain, if asked)
//! headless, then writes one picture of the final state (PNG, any colour mode, with
//! caption and legend) and optionally its ParaView export (legacy VTK: particles and
//! contacts, and particle outlines in a second file).
//!
//! [`write_outputs`] needs only a state — a `World`, its `ContactSet` and the contact
//! forces — so the same files can be written from a session frame or the explorer.
//! This command records nothing and prints no time series (that is `grains run`).

use super::run::DEFAULT_SCENE;
use super::scene_args::{SceneArgs, cap_phases};
use super::{CliError, positive_arg};
use crate::contact::{ContactForce, ContactSet};
use crate::draw::ColourMode;
use crate::measure::NetworkOptions;
use crate::render::overlay::{StateOverlay, world_view};
use crate::render::{RenderOptions, render_packing, vtk};
use crate::scene::PhaseKind;
use crate::sim::Simulation;
use crate::world::World;
use clap::Args;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Arguments of `grains snapshot`.
#[derive(Debug, Args)]
pub struct SnapshotArgs {
    /// The scene and its overrides.
    #[command(flatten)]
    pub scene: SceneArgs,
    /// The state to picture: the end of compaction, or shear up to --strain.
    #[arg(long, value_parser = ["compaction", "shear"])]
    pub phase: Option<String>,
    /// Vertical strain of the shear to stop at (implies --phase shear; default: the
    /// scene's final shear strain).
    #[arg(long, value_parser = positive_arg)]
    pub strain: Option<f64>,
    /// Stop each phase after this many steps even if its end criterion is not met
    /// (default: the scene's cap). Compactions of non-disk shapes at the default
    /// kinetic-energy criterion can creep for a long time at constant ρ; a picture of
    /// their force network needs far fewer steps (the output then says it was capped).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    pub max_steps: Option<u64>,
    /// The PNG to write.
    #[arg(long)]
    pub png: PathBuf,
    /// Colouring: family, pressure, rattlers, contacts, forces (or force-chains).
    #[arg(long, value_parser = mode_arg, default_value = "force-chains")]
    pub mode: ColourMode,
    /// Width of the picture in pixels (16 to 16384).
    #[arg(long, default_value_t = 1200, value_parser = clap::value_parser!(u32).range(16..=16384))]
    pub width_px: u32,
    /// Also write particles and contacts as legacy VTK (ParaView) to this file.
    #[arg(long)]
    pub vtk: Option<PathBuf>,
    /// Also write the particle outlines as VTK polygons to this file.
    #[arg(long)]
    pub vtk_outlines: Option<PathBuf>,
}

fn mode_arg(s: &str) -> Result<ColourMode, String> {
    s.parse()
}

/// What to write from a state.
#[derive(Clone, Debug)]
pub struct Outputs<'a> {
    /// The picture, with its options (the overlay is computed from the state).
    pub png: Option<(&'a Path, RenderOptions)>,
    /// Particles and contacts (VTK).
    pub vtk: Option<&'a Path>,
    /// Particle outlines (VTK).
    pub vtk_outlines: Option<&'a Path>,
    /// The VTK files' title line.
    pub title: String,
}

/// Writes the picture and exports of one state: `forces[k]` belongs to
/// `contacts.points[k]`; `network` decides force-bearing contacts and rattlers.
pub fn write_outputs(
    world: &World,
    contacts: &ContactSet,
    forces: &[ContactForce],
    network: &NetworkOptions,
    out: &Outputs,
) -> Result<StateOverlay, CliError> {
    let data = StateOverlay::compute(world, contacts, forces, network);
    if let Some((path, options)) = &out.png {
        render_packing(&world_view(world), &data.overlay(), options)?.save_png(path)?;
    }
    if let Some(path) = out.vtk {
        vtk::save(path, |w| vtk::write_contacts(w, world, &data, &out.title))?;
    }
    if let Some(path) = out.vtk_outlines {
        vtk::save(path, |w| vtk::write_outlines(w, world, &data, &out.title))?;
    }
    Ok(data)
}

/// Steps the current phase until `stop` says so, with a spinner on a terminal (plain
/// lines every 5 s otherwise).
fn run_phase(
    sim: &mut Simulation,
    label: &str,
    stop: &dyn Fn(&Simulation) -> bool,
) -> Result<(), CliError> {
    let bar = std::io::stderr().is_terminal().then(|| {
        let b = indicatif::ProgressBar::new_spinner();
        b.set_style(
            indicatif::ProgressStyle::with_template("{spinner} {prefix} [{elapsed_precise}] {msg}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_spinner()),
        );
        b.set_prefix(label.to_string());
        b
    });
    let mut last = Instant::now();
    loop {
        let r = sim.step();
        if r.non_finite {
            return Err(CliError::Failed(format!(
                "numerical trouble at step {} ({label}): a non-finite position, velocity or force appeared; try a smaller time step",
                r.step
            )));
        }
        if stop(sim) {
            break;
        }
        if last.elapsed().as_secs_f64() > if bar.is_some() { 0.2 } else { 5.0 } {
            let msg = format!(
                "step {}  ε_yy {:.4}  contacts {}",
                sim.world().step,
                sim.strains().yy,
                r.contacts
            );
            match &bar {
                Some(b) => {
                    b.set_message(msg);
                    b.tick();
                }
                None => eprintln!("{label}: {msg}"),
            }
            last = Instant::now();
        }
    }
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    Ok(())
}

/// Runs `grains snapshot`.
pub fn run(a: SnapshotArgs) -> Result<(), CliError> {
    let shear = match (a.phase.as_deref(), a.strain) {
        (Some("compaction"), Some(e)) => {
            return Err(CliError::Input(format!(
                "--strain {e} needs --phase shear (compaction has no imposed strain)"
            )));
        }
        (Some("shear"), _) | (None, Some(_)) => true,
        _ => false,
    };
    let mut scene = a.scene.scene(DEFAULT_SCENE)?;
    cap_phases(&mut scene, a.strain, a.max_steps)?;
    let options = RenderOptions {
        width_px: a.width_px,
        mode: a.mode,
        ..RenderOptions::default()
    };
    let t0 = Instant::now();
    let mut sim = Simulation::new(&scene).map_err(|e| CliError::Input(e.to_string()))?;
    sim.start_compaction();
    run_phase(&mut sim, "compaction", &|s| {
        s.phase().map(|p| p.done).unwrap_or(true)
    })?;
    let mut capped = sim.phase().is_some_and(|p| p.capped || !p.done);
    if shear {
        let target = a.strain.unwrap_or_else(|| {
            scene
                .phases
                .iter()
                .find(|p| matches!(p.kind, PhaseKind::Shear { .. }))
                .map(|p| p.end.vertical_strain)
                .unwrap_or(crate::scene::EndCriteria::default().vertical_strain)
        });
        sim.start_shear();
        run_phase(&mut sim, "shear", &|s| {
            s.strains().yy >= target || s.phase().map(|p| p.done).unwrap_or(true)
        })?;
        capped |= sim.strains().yy < target;
    }
    let g = sim.gauges();
    let snap = sim.snapshot();
    let forces = sim.contact_forces().to_vec();
    let caption = crate::app::state_caption(
        &snap,
        &g,
        format!(
            "seed {}, step {}{}",
            scene.seed,
            snap.step,
            if capped {
                " (phase cut at its step cap)"
            } else {
                ""
            }
        ),
    );
    let title = format!("grains snapshot: {}", caption.items().join(", "));
    let out = Outputs {
        png: Some((
            &a.png,
            RenderOptions {
                caption: Some(caption),
                ..options
            },
        )),
        vtk: a.vtk.as_deref(),
        vtk_outlines: a.vtk_outlines.as_deref(),
        title,
    };
    let data = write_outputs(sim.world(), sim.contacts(), &forces, &sim.network, &out)?;
    println!(
        "{} {} at step {} ({:.1} s): sin φ = {:.3}, ρ = {:.4}, Z = {:.2}, {} contact pairs",
        snap.family.name(),
        snap.phase,
        snap.step,
        t0.elapsed().as_secs_f64(),
        g.sin_phi,
        g.packing_fraction,
        g.z,
        data.pairs.len()
    );
    if capped {
        println!(
            "warning: a phase stopped at its step cap before its end criterion (see --max-steps)"
        );
    }
    println!("picture written to {}", a.png.display());
    for p in [&a.vtk, &a.vtk_outlines].into_iter().flatten() {
        println!("VTK written to {}", p.display());
    }
    Ok(())
}
