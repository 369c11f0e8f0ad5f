//! The command line: one file per subcommand, argument types parsed and validated by
//! clap (with `--help` on every subcommand), then handed to the library.
//!
//! `main.rs` only parses, dispatches and prints errors. Errors stay typed up to here
//! ([`CliError`] wraps the error of the layer that failed) and are printed with their
//! causes on one line; an error whose [`CliError::kind`] is bad input exits with code
//! 2, a failure while working (a file that cannot be written) with code 1.

use crate::shape::{Family, parse_eta};
use clap::{Parser, Subcommand};

pub mod accuracy;
pub mod bench;
pub mod explore;
pub mod export;
pub mod output;
pub mod pack;
pub mod progress;
pub mod replay;
pub mod run;
pub mod scene_args;
pub mod scenes;
pub mod shape;
pub mod snapshot;
pub mod sweep;

/// grains: particle shape and the packing and strength of 2D granular media.
#[derive(Debug, Parser)]
#[command(name = "grains", version, about, long_about = None, args_conflicts_with_subcommands = true)]
pub struct Cli {
    /// What to do; with none, the explorer opens on the default scene, with the
    /// explorer's options (`grains --family C --eta 0.3` is `grains explore --family C
    /// --eta 0.3`).
    #[command(subcommand)]
    pub command: Option<Command>,
    /// The explorer's options, for `grains` without a subcommand.
    #[command(flatten)]
    pub explore: explore::ExploreArgs,
    /// Worker threads of the simulation (default: one per core). Results are the same
    /// bits whatever the count; sessions record it.
    #[arg(long, global = true, value_name = "K", value_parser = threads_arg)]
    pub threads: Option<usize>,
}

/// clap value parser for a thread count (`limits::THREADS`).
pub fn threads_arg(s: &str) -> Result<usize, String> {
    let l = crate::limits::THREADS;
    match s.trim().parse::<usize>() {
        Ok(k) if l.check(k as f64).is_ok() => Ok(k),
        _ => Err(format!(
            "'{s}' is not allowed: a whole number of threads from 1 to {} ({})",
            l.max, l.why
        )),
    }
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Print a shape's exact numbers (ν, area, polar moment) for R = 1.
    Shape(shape::ShapeArgs),
    /// Build a reference disk packing by geometric deposition and inscribe a family in it.
    Pack(pack::PackArgs),
    /// Open the live terminal explorer on a scene (the default when no command is given).
    Explore(explore::ExploreArgs),
    /// Run a scene headless: compaction and shear with a progress bar, metrics CSV, summary.
    Run(run::RunArgs),
    /// Play a recorded session in the terminal explorer; or summarise it, verify it,
    /// branch it from a frame, export a GIF or draw one frame.
    Replay(replay::ReplayArgs),
    /// Run a scene's compaction (and shear to a strain) headless and write a picture of
    /// the final state, optionally with its ParaView (VTK) export.
    Snapshot(snapshot::SnapshotArgs),
    /// Sweep η for every family (and method): the benchmark's figures, resumable, on one machine or as shards of a job array
    Sweep(sweep::SweepArgs),
    /// List the built-in scenes, or print one as a complete, commented scene file
    /// (`grains scenes show NAME`)
    Scenes(scenes::ScenesArgs),
    /// Time a step on standard states (or on a packing file): CD and MD, per contact
    /// point and sweep, per particle-step, sweeps per step, on one and on all threads
    Bench(bench::BenchArgs),
    /// Measure what accuracy costs in time: one scene on ladders of each knob (CD tolerance, time step, sweep cap; MD stiffness, time step) against converged references, resumable and shardable like a sweep
    Accuracy(accuracy::AccuracyArgs),
    /// Write a scene for another program: `grains export lammps SCENE --out DIR` (disk
    /// scenes; LAMMPS data file and input script)
    Export(export::ExportArgs),
}

/// Why a command failed: the typed error of the layer that failed, or a check of the
/// command line's own. [`CliError::kind`] says whether the input was at fault.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// A value or a combination of arguments the command refuses; the message names
    /// the value and what is allowed.
    #[error("{0}")]
    Usage(String),
    /// There is no interactive terminal; the message names what works without one.
    #[error("{0}")]
    NotATerminal(&'static str),
    /// The scene could not be read or is not valid.
    #[error(transparent)]
    Scene(#[from] crate::scene::SceneError),
    /// A shape is not valid.
    #[error(transparent)]
    Shape(#[from] crate::shape::ShapeError),
    /// A packing could not be prepared.
    #[error(transparent)]
    Packing(#[from] crate::packing::PackingError),
    /// The scene does not make a simulation.
    #[error(transparent)]
    Sim(#[from] crate::sim::SimError),
    /// A session's scene does not make a simulation.
    #[error("session manifest '{}': cannot build its scene", .file.display())]
    SessionScene {
        /// The manifest.
        file: std::path::PathBuf,
        /// Why.
        #[source]
        source: crate::sim::SimError,
    },
    /// A session could not be read, replayed or written.
    #[error(transparent)]
    Session(#[from] crate::session::SessionError),
    /// A session's log is corrupt (not merely torn by a crash).
    #[error(
        "session log '{}' is corrupt at byte {}: {}; the {} records before it are readable (the summary shows them), the rest is ignored",
        .0.file.display(), .0.offset, .0.problem, .0.records_read
    )]
    Corrupt(crate::session::LogWarning),
    /// The explorer's session recording could not start.
    #[error("cannot record the session (use --sessions DIR for another folder, or --no-record)")]
    Record(#[source] crate::session::SessionError),
    /// A session could not be played in the explorer.
    #[error(transparent)]
    Replay(#[from] crate::app::ReplayError),
    /// The explorer's engine could not be built.
    #[error(transparent)]
    Engine(#[from] crate::app::EngineError),
    /// A headless run (`grains run`) stopped.
    #[error(transparent)]
    Case(#[from] crate::study::CaseError),
    /// A phase stopped on a step that went wrong.
    #[error("phase {phase} stopped")]
    Stopped {
        /// The phase.
        phase: crate::sim::PhaseName,
        /// What went wrong.
        #[source]
        source: crate::sim::run::StepError,
    },
    /// A branch stopped on a step that went wrong.
    #[error("branch '{}' stopped (the session is kept up to that step)", .dir.display())]
    BranchStopped {
        /// The branch's folder.
        dir: std::path::PathBuf,
        /// What went wrong.
        #[source]
        source: crate::sim::run::StepError,
    },
    /// A re-simulated frame differs from the recorded one.
    #[error(
        "session log '{}': diverged at frame {} (step {}): recorded hash {:016x}, re-simulated {:016x}; the first {} frames matched. Platform note: {}",
        .log.display(), .frame.index, .frame.step, .frame.state_hash, .found, .matched, .note
    )]
    Diverged {
        /// The log.
        log: std::path::PathBuf,
        /// The frame that differs.
        frame: crate::session::FrameInfo,
        /// The re-simulated state's hash.
        found: u64,
        /// Frames that matched before it.
        matched: usize,
        /// What a re-simulation must share with the recording to be bit-identical.
        note: String,
    },
    /// A verification found nothing to check, or could check only the frames before a
    /// damaged record: what was recorded after it is not verified (exit 1).
    #[error(
        "session log '{}': only {checked} frame(s) could be verified (to step {last_step}); {why}: the rest of the recording cannot be checked",
        .log.display()
    )]
    Unverified {
        /// The log.
        log: std::path::PathBuf,
        /// Frames checked (all matched).
        checked: usize,
        /// The last checked frame's step.
        last_step: u64,
        /// Why the rest could not be checked.
        why: String,
    },
    /// A picture or an export could not be made or written.
    #[error(transparent)]
    Render(#[from] crate::render::RenderError),
    /// The GIF could not be written.
    #[error("cannot write GIF '{}'", .path.display())]
    Gif {
        /// The file.
        path: std::path::PathBuf,
        /// Why.
        #[source]
        source: image::ImageError,
    },
    /// The JSON output could not be made.
    #[error("cannot write the JSON output")]
    Json(#[from] serde_json::Error),
    /// The terminal could not be set up.
    #[error("cannot set up the terminal")]
    Terminal(#[source] std::io::Error),
    /// The terminal app stopped (drawing failed, or the simulation died).
    #[error(transparent)]
    Ui(#[from] crate::ui::RunError),
    /// A packing file was refused.
    #[error(transparent)]
    Peers(#[from] crate::peers::PeersError),
    /// A study could not run or merge.
    #[error(transparent)]
    Study(Box<crate::study::runner::StudyError>),
    /// A figure could not be drawn or written.
    #[error("cannot write a figure: {0}")]
    Figure(String),
    /// Every case is done, but some stopped a phase at its step cap (exit 3): their
    /// results are kept and flagged in the tables.
    #[error("{} case(s) stopped a phase at its step cap (kept, flagged in the tables): {}", .0.len(), .0.join(", "))]
    Capped(Vec<String>),
    /// A run finished, but some phase stopped at its step cap before its end criterion
    /// (exit 3): its summary is printed and says so.
    #[error("phase(s) {} stopped at their cap before the end criterion: the results are those of an unfinished phase (raise max_time or max_steps in [phase.end], or --max-time, --max-steps)", .0.join(", "))]
    RunCapped(Vec<String>),
}

/// Whose fault an error is, which decides the exit code.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ErrorKind {
    /// Bad input: a value, a file, a session, a terminal that cannot be used (exit 2).
    Input,
    /// Something failed while working (exit 1).
    Failed,
    /// The work was done, but some of it hit a cap (exit 3).
    Capped,
}

impl CliError {
    /// Whether the input was at fault, from the error itself (a session error says
    /// whether it was reading or writing, a picture error whether the size was bad).
    pub fn kind(&self) -> ErrorKind {
        use crate::render::RenderError;
        let input = |bad: bool| {
            if bad {
                ErrorKind::Input
            } else {
                ErrorKind::Failed
            }
        };
        match self {
            CliError::Usage(_)
            | CliError::NotATerminal(_)
            | CliError::Scene(_)
            | CliError::Shape(_)
            | CliError::Packing(_)
            | CliError::Sim(_)
            | CliError::SessionScene { .. }
            | CliError::Corrupt(_)
            | CliError::Engine(_)
            | CliError::Peers(_) => ErrorKind::Input,
            CliError::Session(e) | CliError::Record(e) => input(e.is_bad_input()),
            CliError::Replay(crate::app::ReplayError::Session(e)) => input(e.is_bad_input()),
            CliError::Replay(_) => ErrorKind::Input,
            CliError::Case(e) => input(e.is_bad_input()),
            CliError::Study(e) => input(e.is_bad_input()),
            CliError::Capped(_) | CliError::RunCapped(_) => ErrorKind::Capped,
            CliError::Figure(_) => ErrorKind::Failed,
            CliError::Render(e) => input(matches!(e, RenderError::BadSize(..))),
            CliError::Stopped { .. }
            | CliError::BranchStopped { .. }
            | CliError::Diverged { .. }
            | CliError::Unverified { .. }
            | CliError::Gif { .. }
            | CliError::Json(_)
            | CliError::Terminal(_)
            | CliError::Ui(_) => ErrorKind::Failed,
        }
    }

    /// The process exit code for this error: 2 for bad input, 3 for capped work, 1
    /// otherwise.
    pub fn exit_code(&self) -> i32 {
        match self.kind() {
            ErrorKind::Input => 2,
            ErrorKind::Failed => 1,
            ErrorKind::Capped => 3,
        }
    }
}

/// Builds rayon's global pool with `threads` threads (default: one per core). With
/// `steps_here`, the calling thread — the one that will step the simulation — is one
/// of them: a parallel stage called from it then runs in place, as it does inside a
/// pool, instead of being handed to a pool thread and waited for (two thread switches
/// per call, several per MD step: as long as the step itself for a few hundred
/// particles). Only for a thread that steps the simulation itself: that thread never
/// picks up work handed in from elsewhere, so with one thread such work would wait
/// for ever. The pool's threads carry the explorer's simulation thread's name, so that
/// a panic in a stage they run is reported like one in that thread
/// (`app::worker::quiet_worker_panics`). Later calls keep the first pool.
pub fn global_pool(
    threads: Option<usize>,
    steps_here: bool,
) -> Result<(), rayon::ThreadPoolBuildError> {
    let mut b = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .thread_name(|_| crate::app::worker::THREAD_NAME.to_string());
    if steps_here {
        b = b.use_current_thread();
    }
    b.build_global()
}

/// Runs a parsed command line.
pub fn run(cli: Cli) -> Result<(), CliError> {
    let command = cli.command.unwrap_or(Command::Explore(cli.explore));
    // The explorer and a replay's player step on a thread of their own; every other
    // command steps on this one, which then joins the pool (see `global_pool`). A
    // replay without --threads takes its recording's count itself (and joins the pool
    // when it verifies or branches, on this thread).
    let steps_here = !matches!(command, Command::Explore(_) | Command::Replay(_));
    if cli.threads.is_some() || !matches!(command, Command::Replay(_)) {
        // Built before any work, so every later use of the global pool gets it (a
        // replay that matches its recording's count then keeps this one: the bits do
        // not depend on it). Without --threads a pool that cannot be built here is
        // left to rayon's own default, built on first use.
        let built = global_pool(cli.threads, steps_here);
        if let (Some(k), Err(e)) = (cli.threads, built) {
            return Err(CliError::Usage(format!("--threads {k}: {e}")));
        }
    }
    let threads = cli.threads;
    match command {
        Command::Shape(a) => shape::run(a),
        Command::Pack(a) => pack::run(a),
        Command::Explore(a) => explore::run(a),
        Command::Run(a) => run::run(a),
        Command::Replay(a) => replay::run(a),
        Command::Snapshot(a) => snapshot::run(a),
        Command::Sweep(a) => sweep::run(a),
        Command::Accuracy(a) => accuracy::run(a),
        Command::Bench(a) => bench::run(a, threads),
        Command::Scenes(a) => scenes::run(a),
        Command::Export(a) => export::run(a),
    }
}

/// clap value parser for a shape family.
pub fn family_arg(s: &str) -> Result<Family, String> {
    s.parse::<Family>().map_err(|e| e.to_string())
}

/// clap value parser for η (a number, or `eta0`).
pub fn eta_arg(s: &str) -> Result<f64, String> {
    parse_eta(s).map_err(|e| e.to_string())
}

/// clap value parser for a particle count: a whole number in `limits::PARTICLES`.
pub fn count_arg(s: &str) -> Result<usize, String> {
    match s.trim().parse::<usize>() {
        Ok(n) if crate::limits::PARTICLES.check(n as f64).is_ok() => Ok(n),
        _ => Err(format!(
            "'{s}' is not allowed: a whole number of particles from 1 to {} ({})",
            crate::limits::MAX_PARTICLES,
            crate::limits::PARTICLES.why
        )),
    }
}

/// clap value parser for a seed: a whole number ≥ 0.
pub fn seed_arg(s: &str) -> Result<u64, String> {
    s.trim().parse::<u64>().map_err(|_| {
        format!(
            "'{s}' is not a seed: give a whole number from 0 to {}",
            u64::MAX
        )
    })
}

/// A range error of an option, as bad input naming the option.
pub fn out_of_range(option: &str, e: crate::limits::OutOfRange) -> CliError {
    CliError::Usage(format!(
        "{option} {} is not allowed: {}",
        crate::limits::number(e.value),
        e.allowed
    ))
}

/// clap value parser for a positive finite length.
pub fn positive_arg(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        _ => Err(format!("'{s}' is not a positive number")),
    }
}
