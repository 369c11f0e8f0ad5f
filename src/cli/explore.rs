//! `grains explore` (and `grains` with no arguments): the live terminal explorer on
//! a scene, with keys for η, family, phase, method and the accuracy knobs.
//!
//! This file only turns the arguments into a validated scene, checks that there is a
//! terminal, builds the engine and hands over to `ui::run`; the terminal is restored
//! on every way out (a panic included, by ratatui's panic hook).

use super::CliError;
use super::scene_args::SceneArgs;
pub use super::scene_args::method_arg;
use crate::app::{
    self, Command, Engine, EngineError, Model, RecordedSimulation, Worker, WorkerSettings,
};
use crate::scene::Scene;
use crate::session::RecordPolicy;
use crate::ui::graphics::{Graphics, ViewChoice};
use crate::ui::{self, RunOptions, TerminalEvents};
use clap::Args;
use std::io::IsTerminal;
use std::path::PathBuf;

/// The built-in scene the explorer opens when none is given.
pub const DEFAULT_SCENE: &str = "demo";

/// Arguments of `grains explore`.
#[derive(Debug, Args)]
pub struct ExploreArgs {
    /// The scene and its overrides.
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Steps per frame at start (1 to 1000; default 20).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub speed: Option<u32>,
    /// Start paused.
    #[arg(long)]
    pub paused: bool,
    /// How the packing is drawn: `auto` (the terminal's graphics — kitty, sixel,
    /// iTerm2 — where it has them, half blocks elsewhere), `halfblocks`, `graphics`.
    #[arg(long, value_enum, default_value_t = crate::ui::graphics::ViewChoice::Auto)]
    pub view: crate::ui::graphics::ViewChoice,
    /// Do not record the session (by default it is recorded as it runs into a new
    /// folder `<sessions>/<scene>-<date>-<time>/`).
    #[arg(long)]
    pub no_record: bool,
    /// Folder under which sessions are recorded (default: `sessions`).
    #[arg(long, value_name = "DIR", default_value = "sessions")]
    pub sessions: PathBuf,
    /// A finished sweep (`grains sweep --out DIR`) whose sin φ* against η the η map
    /// shows (key e), beside the shears completed in the explorer
    #[arg(long, value_name = "DIR")]
    pub sweep: Option<PathBuf>,
}

/// The scene the arguments ask for: the built-in or file scene with the overrides
/// applied and validated.
pub fn scene_of(a: &ExploreArgs) -> Result<Scene, CliError> {
    a.scene.scene(DEFAULT_SCENE)
}

/// The message when there is no terminal to draw in.
pub const NOT_A_TERMINAL: &str = "grains explore needs an interactive terminal, and this is \
     not one (output piped or redirected, or no terminal at all); for headless work use \
     `grains run` or `grains pack --png FILE`";

/// Runs `grains explore`.
pub fn run(a: ExploreArgs) -> Result<(), CliError> {
    let scene = scene_of(&a)?;
    // The sweep is read and checked before the terminal is taken over.
    if let Some(dir) = &a.sweep {
        app::EtaMap::load(dir)?;
    }
    require_terminal()?;
    if a.no_record {
        let engine = app::build(&scene)?;
        return run_engine(&scene, engine, &a, None);
    }
    let sim = crate::sim::Simulation::new(&scene).map_err(EngineError::Build)?;
    let dir = crate::session::new_session_dir(&a.sessions, &scene.name);
    let engine = RecordedSimulation::start(&scene, sim, &dir, RecordPolicy::default())
        .map_err(CliError::Record)?;
    run_engine(&scene, engine, &a, Some(&dir))
}

/// `Err` with [`NOT_A_TERMINAL`] (exit code 2) unless standard input and output are
/// both a terminal.
pub fn require_terminal() -> Result<(), CliError> {
    if std::io::stdout().is_terminal() && std::io::stdin().is_terminal() {
        Ok(())
    } else {
        Err(CliError::NotATerminal(NOT_A_TERMINAL))
    }
}

/// Runs the explorer on an engine already built for `scene`, in the real terminal,
/// and restores the terminal on the way out (ratatui's panic hook does it on a panic).
/// `session` is the folder the engine records into, if it does.
pub fn run_engine(
    scene: &Scene,
    engine: impl Engine,
    a: &ExploreArgs,
    session: Option<&std::path::Path>,
) -> Result<(), CliError> {
    let settings = WorkerSettings {
        speed: a.speed.unwrap_or(WorkerSettings::default().speed),
        paused: a.paused,
        ..WorkerSettings::default()
    };
    let mut model = match session {
        Some(dir) => Model::recording(scene, &settings, dir),
        None => Model::new(scene, &settings),
    };
    if let Some(dir) = &a.sweep {
        model.eta_map = app::EtaMap::load(dir)?;
        let n = model.eta_map.points.len();
        model.status = Some(app::Status {
            text: format!(
                "η map of {}: {n} points (e hides it, < > select, j jumps) — press ? for the keys",
                dir.display()
            ),
            level: app::Level::Info,
        });
    }
    // The explorer starts by compacting the prepared packing, as any run does.
    let start = [Command::Apply(crate::sim::Action::Compact)];
    run_in_terminal(&mut model, engine, settings, &start, a.view)
}

/// Runs the terminal app for `model` with `engine` on the worker thread (sent the
/// `start` commands first), in the real terminal, and restores the terminal on the
/// way out (ratatui's panic hook does it on a panic). The live explorer and
/// `grains replay DIR` both come here.
pub fn run_in_terminal(
    model: &mut Model,
    engine: impl Engine,
    settings: WorkerSettings,
    start: &[Command],
    view: ViewChoice,
) -> Result<(), CliError> {
    require_terminal()?;
    // The terminal is asked for its graphics before anything reads its input (the
    // answer comes there), and before it is taken over, so that a refused
    // `--view graphics` leaves it as it was.
    let (graphics, why_not) = match view {
        ViewChoice::Halfblocks => (None, None),
        _ => Graphics::detect(),
    };
    model.graphics =
        ui::graphics::choose(view, graphics.as_ref().map(|g| g.protocol())).map_err(|e| {
            CliError::Usage(why_not.as_ref().map_or(e, |w| {
                format!("--view graphics: {w}. Use --view halfblocks or auto")
            }))
        })?;
    model.graphics_available = graphics.is_some();
    // Without graphics, the half-block pictures are still painted off the frame.
    let graphics = graphics.or_else(|| Some(Graphics::half_blocks_aside()));
    if let Some(w) = why_not {
        model.say(app::Level::Warning, format!("{w}: half blocks only"));
        model.graphics_unusable = Some(w);
    }
    ui::signals::catch_quit_signals();
    // ratatui sets the terminal's modes and its panic hook; the frames then go through
    // a writer thread (`ui::output`), so that a terminal slow to read a picture does
    // not hold up the loop.
    drop(ratatui::try_init().map_err(CliError::Terminal)?);
    // Clicks select grains (the inspector). Most terminals still select text with
    // Shift held.
    let _ = ratatui::crossterm::execute!(
        std::io::stdout(),
        ratatui::crossterm::event::EnableMouseCapture
    );
    let output = ui::output::Output::spawn(std::io::stdout());
    let run_options = RunOptions {
        output: Some(output.status()),
        ..RunOptions::default()
    };
    let mut terminal = ratatui::Terminal::new(ratatui::backend::CrosstermBackend::new(output))
        .map_err(CliError::Terminal)?;
    // After ratatui's hook: a panic in the simulation is reported by the UI, which
    // then restores the terminal itself.
    app::worker::quiet_worker_panics();
    let result = {
        let worker = Worker::spawn(engine, settings);
        for c in start {
            worker.send(*c);
        }
        ui::run_with(
            &mut terminal,
            model,
            &worker,
            &mut TerminalEvents::start(),
            &run_options,
            graphics,
        )
        // The worker is dropped (stopped and joined) here, before the terminal is
        // restored.
    };
    if ui::signals::terminal_hung_up(std::time::Duration::ZERO) {
        // Nothing left to restore, and ratatui's complaints about it would go to the
        // same dead terminal (a failed write to stderr panics, in a drop: an abort).
        std::mem::forget(terminal);
    } else {
        // Its last frames written, and the writer thread ended.
        drop(terminal);
        let _ = ratatui::crossterm::execute!(
            std::io::stdout(),
            ratatui::crossterm::event::DisableMouseCapture
        );
        ratatui::restore();
    }
    ui::signals::restore_default_signals();
    result.map(|_| ()).map_err(CliError::from)
}
