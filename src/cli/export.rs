//! `grains export lammps SCENE --out DIR`: a disk scene, compacted by its own
//! compaction phase (or as prepared, `--state initial`), written as a LAMMPS data file,
//! input script and notes (`export::lammps`), so that the same MD can be run by LAMMPS
//! over MPI and set beside grains on the same packing.
//!
//! The checks that can fail come first — a non-disk family, an output folder that is a
//! file or takes no files, files already there without `--force` — and exit with code
//! 2 before any step is run. The files are written atomically (a temporary sibling
//! renamed into place). With `--compare` grains then relaxes the exported state as the
//! script does (MD, walls held, the same number of steps; `export::lammps::held_phase`)
//! and prints the figures the script prints and its time per step.
//!
//! This file runs phases through the library's one run loop (`sim::run::drive`) and
//! formats what it prints; the mapping and the files' text are `export::lammps`'s.

use super::CliError;
use super::output;
use super::progress::Progress;
use super::scene_args::{SceneArgs, cap_phases};
use crate::export::lammps::{self, Figures};
use crate::scene::Method;
use crate::sim::run::{Observer, Until, drive};
use crate::sim::{Action, MethodKind, PhaseName, Simulation};
use crate::solver::StepReport;
use crate::solver::md::MdParams;
use clap::{Args, Subcommand, ValueEnum};
use std::ops::ControlFlow;
use std::path::PathBuf;
use std::time::Instant;

/// The scene `grains export` takes when none is named: frictionless disks.
pub const DEFAULT_SCENE: &str = "compaction";

/// Arguments of `grains export`.
#[derive(Debug, Args)]
pub struct ExportArgs {
    /// The program to export to.
    #[command(subcommand)]
    pub to: ExportTo,
}

/// The programs `grains export` writes for.
#[derive(Debug, Subcommand)]
pub enum ExportTo {
    /// A disk scene as a LAMMPS data file and input script: pair_style
    /// gran/hooke/history with grains' stiffnesses, friction and time step, its
    /// dashpot exact for a pair of grains of mean mass (one gamma_n for all pairs in
    /// LAMMPS: the script's header gives each pair's damping range); grains' masses
    /// (through the density column) and the disk's inertia m r²/2 (fix nve/sphere
    /// disc). Walls: grains drives them by the pressure, which LAMMPS cannot; the
    /// script holds every wall (fix wall/gran planes) where it is in the exported
    /// state and relaxes the packing there. Run it with `lmp -in in.grains` or
    /// `mpirun -np K lmp -in in.grains` in DIR.
    Lammps(LammpsArgs),
}

/// Which state to export.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum State {
    /// After the scene's compaction phase (run first).
    Compacted,
    /// As prepared (deposit), before any step; the script then holds it loose.
    Initial,
}

/// Arguments of `grains export lammps`.
#[derive(Debug, Args)]
pub struct LammpsArgs {
    /// The scene and its overrides (disk scenes only; default: compaction).
    #[command(flatten)]
    pub scene: SceneArgs,
    /// The folder to write data.grains, in.grains and README.txt into (created if
    /// missing).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// The state to export.
    #[arg(long, value_enum, default_value = "compacted")]
    pub state: State,
    /// Export this packing of disks as it is instead of the scene's (the format
    /// `grains bench --packing` reads: first line `N Lx phi Ly`, then `x y r` per disk;
    /// rescaled to ⟨d⟩ = 1, at rest); the scene gives the MD parameters (a packing made
    /// at kn/p0 = 1e3 wants `--method md --stiffness 1e3`) and `--friction` the friction
    /// between grains (none with the walls); no viscous damping.
    #[arg(long, value_name = "FILE", conflicts_with_all = ["state", "compare"])]
    pub packing: Option<PathBuf>,
    /// MD steps the script relaxes the packing for (and `--compare` in grains).
    #[arg(long, default_value_t = 10_000, value_parser = clap::value_parser!(u64).range(1..=100_000_000))]
    pub steps: u64,
    /// Also relax the exported state in grains as the script does (MD, walls held, the
    /// same steps, springs from zero) and print the same figures and the time per step.
    #[arg(long)]
    pub compare: bool,
    /// Stop the compaction after this many steps even if its end criterion is not met.
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    pub max_steps: Option<u64>,
    /// Stop the compaction after this long (t0) even if its end criterion is not met.
    #[arg(long, value_name = "T", value_parser = super::positive_arg)]
    pub max_time: Option<f64>,
    /// Overwrite files already in DIR.
    #[arg(long)]
    pub force: bool,
}

/// Runs `grains export`.
pub fn run(a: ExportArgs) -> Result<(), CliError> {
    match a.to {
        ExportTo::Lammps(a) => lammps_run(a),
    }
}

fn bad(e: lammps::ExportError) -> CliError {
    CliError::Usage(e.to_string())
}

/// Runs `grains export lammps`.
fn lammps_run(a: LammpsArgs) -> Result<(), CliError> {
    let mut scene = a.scene.scene(DEFAULT_SCENE)?;
    lammps::check_family(scene.family).map_err(bad)?;
    cap_phases(&mut scene, None, a.max_steps, a.max_time)?;
    output::folder("--out", &a.out, &lammps::FILES, a.force)?;
    let md = match scene.method {
        Method::Md(p) => p,
        Method::Cd(_) => MdParams::default(),
    };
    let mut held = lammps::held_phase(&scene);
    if let Some(file) = &a.packing {
        // A packing file has no compaction of its own: `--friction` is its friction
        // between grains (none with the walls, as in the shear phases), and the
        // compaction's viscous damping is not applied (the contacts' dashpots damp it;
        // LAMMPS would time a Langevin fix for it).
        held.effects.damping = None;
        if let Some(mu) = a.scene.friction {
            crate::limits::FRICTION
                .check(mu)
                .map_err(|e| super::out_of_range("--friction", e))?;
            held.effects.friction = Some(crate::effect::Friction {
                particle: mu,
                wall: 0.0,
            });
        }
        return packing_run(&a, file, &scene, &md, &held);
    }
    let mut sim = Simulation::new(&scene)?;
    // The MD mapping of the prepared state: a time step the solver refuses is bad input,
    // found before the compaction runs.
    lammps::Mapping::of(sim.world(), &md, scene.pressure, &held.effects).map_err(bad)?;
    let t0 = Instant::now();
    let mut cut = false;
    if a.state == State::Compacted {
        sim.start_compaction();
        run_steps(&mut sim, Until::phase_end(), "compaction")?;
        cut = sim.phase().is_some_and(|p| p.capped || !p.done);
    }
    let probe = lammps::probe(&sim, &md, &held).map_err(bad)?;
    let world = &probe.world;
    let title = format!(
        "scene {}, {} disks, seed {}, {} state at step {} (t = {:.4} t0{}), {}",
        scene.name,
        world.bodies.len(),
        scene.seed,
        match a.state {
            State::Compacted => "compacted",
            State::Initial => "initial",
        },
        world.step,
        world.time,
        if cut {
            ", compaction cut at its cap"
        } else {
            ""
        },
        match (a.state, scene.method) {
            (State::Compacted, Method::Md(_)) => "compacted with MD",
            (State::Compacted, Method::Cd(_)) => {
                "compacted with CD, exported with grains' MD defaults"
            }
            (State::Initial, Method::Md(_)) => "the scene's MD parameters",
            (State::Initial, Method::Cd(_)) => "a CD scene, exported with grains' MD defaults",
        }
    );
    let export =
        lammps::export(world, &md, scene.pressure, &held.effects, a.steps, &title).map_err(bad)?;
    write_export(&a, &export, &title, t0)?;
    if a.state == State::Compacted && matches!(scene.method, Method::Cd(_)) {
        // Rigid CD grains overlap far less than MD's p0 / kn: held at the same walls,
        // the soft packing carries only a small part of the load.
        println!(
            "note: compacted with CD, whose overlaps are far below MD's p0/kn: in MD (LAMMPS or grains) this packing bears only a small part of p0; give --method md to export a packing that carries it"
        );
    }
    if a.compare {
        compare(&mut sim, &md, &held, a.steps)?;
    }
    if cut {
        return Err(CliError::RunCapped(vec!["compaction".into()]));
    }
    Ok(())
}

/// `--packing FILE`: the file's disks at rest, rescaled to ⟨d⟩ = 1, with the scene's
/// MD parameters.
fn packing_run(
    a: &LammpsArgs,
    file: &std::path::Path,
    scene: &crate::scene::Scene,
    md: &MdParams,
    held: &crate::sim::Phase,
) -> Result<(), CliError> {
    let t0 = Instant::now();
    let p = crate::peers::read(file)?;
    let world = p.world(scene.seed);
    lammps::Mapping::of(&world, md, scene.pressure, &held.effects).map_err(bad)?;
    let title = format!(
        "packing {} ({} disks, lengths over its mean diameter {:.6}), at rest, MD parameters of scene {}",
        file.display(),
        p.len(),
        p.mean_diameter(),
        scene.name
    );
    let export =
        lammps::export(&world, md, scene.pressure, &held.effects, a.steps, &title).map_err(bad)?;
    write_export(a, &export, &title, t0)
}

/// Writes the export's files and says what was written and how to run it.
fn write_export(
    a: &LammpsArgs,
    export: &lammps::Export,
    title: &str,
    t0: Instant,
) -> Result<(), CliError> {
    for (name, text) in export.files() {
        crate::study::runner::write_atomically(&a.out.join(name), text)
            .map_err(|e| CliError::Study(Box::new(e)))?;
    }
    let m = &export.mapping;
    println!(
        "exported {} disks ({}, {:.1} s) to {}: {}, {}, {}",
        m.n,
        title,
        t0.elapsed().as_secs_f64(),
        a.out.display(),
        lammps::DATA_FILE,
        lammps::SCRIPT_FILE,
        lammps::README_FILE
    );
    println!(
        "kn {:e}, kt {:e}, gamma_n {:e}, gamma_t {:e}, mu {} (walls {}), dt {:e}, {} steps; walls held",
        m.kn, m.kt, m.gamma_n, m.gamma_t, m.mu_particle, m.mu_wall, m.dt, a.steps
    );
    println!(
        "run: cd {} && lmp -in {} (or mpirun -np K lmp -in {})",
        a.out.display(),
        lammps::SCRIPT_FILE,
        lammps::SCRIPT_FILE
    );
    Ok(())
}

/// Relaxes `sim` as the exported script does and prints the same figures, at the
/// positions the last step reached (`lammps::probe`): MD (the scene's, or the defaults
/// after a CD compaction), the held phase, springs from zero.
fn compare(
    sim: &mut Simulation,
    md: &MdParams,
    held: &crate::sim::Phase,
    steps: u64,
) -> Result<(), CliError> {
    sim.apply(Action::SetMethod(MethodKind::Md))?;
    sim.apply(Action::StartPhase(*held))?;
    let mut contacts = sim.contacts().clone();
    for s in &mut contacts.state {
        s.tangent_spring = 0.0;
    }
    sim.restore(sim.world().clone(), contacts, sim.phase().copied());
    let (start, cpu_start) = (Instant::now(), cpu_seconds());
    run_steps(sim, Until::steps(steps), "relaxation")?;
    let seconds = start.elapsed().as_secs_f64();
    let cpu = cpu_start.zip(cpu_seconds()).map(|(a, b)| b - a);
    let f: Figures = lammps::probe(sim, md, held).map_err(bad)?.figures;
    let g = sim.gauges();
    println!(
        "grains relaxed: steps {steps} rho {:.6} Z {:.6} p {:.6} p_walls {:.6} ms_per_step {:.6} cpu_ms_per_step {} (threads {}; grains' own gauges: Z {:.4} without rattlers)",
        f.packing_fraction,
        f.coordination,
        f.mean_stress,
        f.wall_stress,
        1e3 * seconds / steps as f64,
        cpu.map_or("—".to_string(), |c| format!(
            "{:.6}",
            1e3 * c / steps as f64
        )),
        rayon::current_num_threads(),
        g.z
    );
    Ok(())
}

/// CPU time of this process so far (s), where the platform says it: on a loaded
/// machine the wall time of a step also counts the other processes' share of the
/// cores, and LAMMPS reports its CPU share beside its loop time.
#[cfg(unix)]
fn cpu_seconds() -> Option<f64> {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec and the clock id a constant of libc.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut ts) };
    (rc == 0).then_some(ts.tv_sec as f64 + 1e-9 * ts.tv_nsec as f64)
}

/// No process CPU clock off Unix.
#[cfg(not(unix))]
fn cpu_seconds() -> Option<f64> {
    None
}

/// Drives `sim` until `until` with a spinner on a terminal.
fn run_steps(sim: &mut Simulation, until: Until, label: &str) -> Result<(), CliError> {
    let phase = sim
        .phase()
        .map_or(PhaseName::Idle, |p| PhaseName::of(p.kind));
    let mut progress = Steps(Progress::spinner(label));
    drive(sim, until, &mut [&mut progress])
        .map_err(|e| e.with(|source| CliError::Stopped { phase, source }))?;
    Ok(())
}

/// The step and contacts, at most every 0.2 s on a terminal.
struct Steps(Progress);

impl Observer<Simulation, CliError> for Steps {
    fn observe(
        &mut self,
        sim: &mut Simulation,
        r: &StepReport,
    ) -> Result<ControlFlow<()>, CliError> {
        let every = if self.0.is_bar() { 0.2 } else { 5.0 };
        if self.0.since_last().as_secs_f64() > every {
            self.0.show(
                format!("step {}  contacts {}", sim.world().step, r.contacts),
                None,
            );
        }
        Ok(ControlFlow::Continue(()))
    }
}
