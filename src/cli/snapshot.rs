//! `grains snapshot`: runs a scene's compaction (and shear to a strain, if asked)
//! headless, then writes one picture of the final state (PNG, any colour mode, with
//! caption and legend) and optionally its ParaView export (legacy VTK: particles and
//! contacts, and particle outlines in a second file).
//!
//! [`write_outputs`] needs only a state — a `World`, its `ContactSet` and the contact
//! forces — so the same files can be written from a session frame or the explorer.
//! This command records nothing and prints no time series (that is `grains run`).

use super::progress::Progress;
use super::run::DEFAULT_SCENE;
use super::scene_args::{SceneArgs, cap_phases};
use super::{CliError, positive_arg};
use crate::contact::{ContactForce, ContactSet};
use crate::draw::ColourMode;
use crate::measure::NetworkOptions;
use crate::render::overlay::{StateOverlay, world_view};
use crate::render::{RenderOptions, render_packing, vtk};
use crate::scene::PhaseKind;
use crate::sim::run::{Observer, Until, drive};
use crate::sim::{PhaseName, Simulation};
use crate::solver::StepReport;
use crate::world::World;
use clap::Args;
use std::ops::ControlFlow;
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
    /// Stop each phase after this long (t0) even if its end criterion is not met
    /// (default: the scene's cap); the same duration for CD and MD, whatever the time
    /// step. The summary lists the phases that were cut (exit code 3).
    #[arg(long, value_name = "T", value_parser = positive_arg)]
    pub max_time: Option<f64>,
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
    /// Print the result as JSON instead of text.
    #[arg(long)]
    pub json: bool,
    /// Overwrite output files that already exist (without it they are refused before
    /// any work starts).
    #[arg(long)]
    pub force: bool,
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

/// Runs the current phase of `sim` to its end, or up to a vertical strain of
/// `strain` if given, with a spinner on a terminal (plain lines every 5 s otherwise).
fn run_phase(sim: &mut Simulation, strain: Option<f64>) -> Result<(), CliError> {
    let phase = sim
        .phase()
        .map_or(PhaseName::Idle, |p| PhaseName::of(p.kind));
    let mut progress = SnapshotProgress(Progress::spinner(phase.name()));
    let mut target = strain.map(StrainReached);
    let mut observers: Vec<&mut dyn Observer<Simulation, CliError>> = Vec::new();
    if let Some(t) = target.as_mut() {
        observers.push(t);
    }
    observers.push(&mut progress);
    drive(sim, Until::phase_end(), &mut observers)
        .map_err(|e| e.with(|source| CliError::Stopped { phase, source }))?;
    Ok(())
}

/// Stops the run once the vertical strain reaches its value.
struct StrainReached(f64);

impl Observer<Simulation, CliError> for StrainReached {
    fn observe(
        &mut self,
        sim: &mut Simulation,
        _: &StepReport,
    ) -> Result<ControlFlow<()>, CliError> {
        Ok(if sim.strains().yy >= self.0 {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        })
    }
}

/// The progress of `grains snapshot`: the step, the strain and the contacts, at most
/// every 0.2 s on a terminal.
struct SnapshotProgress(Progress);

impl Observer<Simulation, CliError> for SnapshotProgress {
    fn observe(
        &mut self,
        sim: &mut Simulation,
        r: &StepReport,
    ) -> Result<ControlFlow<()>, CliError> {
        let every = if self.0.is_bar() { 0.2 } else { 5.0 };
        if self.0.since_last().as_secs_f64() > every {
            let msg = format!(
                "step {}  ε_yy {:.4}  contacts {}",
                sim.world().step,
                sim.strains().yy,
                r.contacts
            );
            self.0.show(msg, None);
        }
        Ok(ControlFlow::Continue(()))
    }
}

/// Runs `grains snapshot`.
pub fn run(a: SnapshotArgs) -> Result<(), CliError> {
    let shear = match (a.phase.as_deref(), a.strain) {
        (Some("compaction"), Some(e)) => {
            return Err(CliError::Usage(format!(
                "--strain {e} needs --phase shear (compaction has no imposed strain)"
            )));
        }
        (Some("shear"), _) | (None, Some(_)) => true,
        _ => false,
    };
    let mut scene = a.scene.scene(DEFAULT_SCENE)?;
    cap_phases(&mut scene, a.strain, a.max_steps, a.max_time)?;
    super::output::file("--png", &a.png, a.force)?;
    if let Some(p) = &a.vtk {
        super::output::file("--vtk", p, a.force)?;
    }
    if let Some(p) = &a.vtk_outlines {
        super::output::file("--vtk-outlines", p, a.force)?;
    }
    let options = RenderOptions {
        width_px: a.width_px,
        mode: a.mode,
        ..RenderOptions::default()
    };
    let t0 = Instant::now();
    let mut sim = Simulation::new(&scene)?;
    sim.start_compaction();
    run_phase(&mut sim, None)?;
    let mut cut = Vec::new();
    if sim.phase().is_some_and(|p| p.capped || !p.done) {
        cut.push("compaction".to_string());
    }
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
        run_phase(&mut sim, Some(target))?;
        if sim.strains().yy < target {
            cut.push("shear".to_string());
        }
    }
    let capped = !cut.is_empty();
    let g = sim.gauges();
    let snap = sim.snapshot();
    let forces = sim.contact_forces().to_vec();
    let caption = crate::draw::state_caption(
        &crate::app::snapshot_facts(&snap),
        &g,
        format!(
            "seed {}, step {}{}",
            scene.seed,
            snap.step,
            if capped {
                " (phase cut at its cap)"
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
    if a.json {
        println!(
            "{}",
            serde_json::json!({
                "family": snap.family.name(),
                "eta": snap.eta,
                "phase": snap.phase.to_string(),
                "step": snap.step,
                "seconds": t0.elapsed().as_secs_f64(),
                "sin_phi": (g.z > 0.0).then_some(g.sin_phi),
                "packing_fraction": g.packing_fraction,
                "z": g.z,
                "contact_pairs": data.pairs.len(),
                "png": a.png.display().to_string(),
                "vtk": a.vtk.as_ref().map(|p| p.display().to_string()),
                "vtk_outlines": a.vtk_outlines.as_ref().map(|p| p.display().to_string()),
                "capped_phases": cut,
            })
        );
        if capped {
            return Err(CliError::RunCapped(cut));
        }
        return Ok(());
    }
    println!(
        "{} {} at step {} ({:.1} s): sin φ = {}, ρ = {:.4}, Z = {:.2}, {} contact pairs",
        snap.family.name(),
        snap.phase,
        snap.step,
        t0.elapsed().as_secs_f64(),
        if g.z > 0.0 {
            format!("{:.3}", g.sin_phi)
        } else {
            "— (no contacts)".to_string()
        },
        g.packing_fraction,
        g.z,
        data.pairs.len()
    );
    println!("picture written to {}", a.png.display());
    for p in [&a.vtk, &a.vtk_outlines].into_iter().flatten() {
        println!("VTK written to {}", p.display());
    }
    // The picture is of an unfinished phase: written, and said so with exit code 3.
    if capped {
        return Err(CliError::RunCapped(cut));
    }
    Ok(())
}
