//! The explorer's whole state ([`Model`]) and its parts: the newest state received
//! from the worker, the status line, the replay being played. The view is a pure
//! function of it; only [`update`](fn@super::update) changes it.

use super::engine::Position;
use super::message::Effect;
use super::playback::{REPLAY_FPS, replay_settings};
use super::replay::ReplayInfo;
use super::worker::{Command, WorkerSettings};
use crate::draw::ColourMode;
use crate::math::Real;
use crate::measure::Gauges;
use crate::render::overlay::StateOverlay;
use crate::scene::{Method, Scene};
use crate::shape::Family;
use crate::sim::{MethodKind, Snapshot};
use crate::solver::Knob;
use std::path::{Path, PathBuf};

/// The η step of one key press.
pub const ETA_STEP: Real = 0.05;

/// The speeds (steps per frame period) the speed keys move through.
pub const SPEEDS: [u32; 10] = [1, 2, 5, 10, 20, 50, 100, 200, 500, 1000];

/// How much a status message matters.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Level {
    /// Something happened as asked.
    Info,
    /// Not done, and why (e.g. η at the end of its range).
    Warning,
    /// Something failed.
    Error,
}

/// The one-line message under the status line.
#[derive(Clone, Debug, PartialEq)]
pub struct Status {
    /// The text.
    pub text: String,
    /// How much it matters.
    pub level: Level,
}

/// The newest state received from the simulation thread.
#[derive(Clone, Debug)]
pub struct Latest {
    /// The state.
    pub snapshot: Snapshot,
    /// Its gauges.
    pub gauges: Gauges,
    /// Mean wall time per step of the last batch (ms).
    pub ms_per_step: f64,
    /// Share of the last second's steps that ended at the iteration cap (CD).
    pub capped_share: f64,
    /// True while the simulation steps.
    pub running: bool,
    /// True once the phase met its end criterion.
    pub phase_done: bool,
    /// In a replay, the frame it is and how many there are.
    pub position: Option<Position>,
    /// Pressures, rattlers, contacts and forces of the state, if the engine has them.
    pub overlay: Option<StateOverlay>,
}

/// Live explorer or replay of a recording: what the keys mean.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// A simulation running live.
    Live,
    /// A recorded session played back.
    Replay,
}

/// What the model knows of the recording it plays.
#[derive(Clone, Debug, PartialEq)]
pub struct Replay {
    /// The session folder.
    pub dir: PathBuf,
    /// Frames in the session.
    pub frames: usize,
    /// Playback speed (recorded frames per second).
    pub fps: f64,
    /// What was found wrong while reading the session (each names its file).
    pub warnings: Vec<String>,
    /// A frame number being typed (digits, then `g`).
    pub typed: Option<usize>,
    /// The frame last asked for, until the worker has seen the command (so keys
    /// pressed quickly count from it).
    pub target: Option<usize>,
}

impl Replay {
    /// The last frame's index.
    pub fn last(&self) -> usize {
        self.frames.saturating_sub(1)
    }
}

/// The explorer's whole state; the view is a pure function of it.
#[derive(Clone, Debug)]
pub struct Model {
    /// Name of the scene.
    pub scene: String,
    /// Number of particles.
    pub n: usize,
    /// The family asked for (the snapshot says which one is shown).
    pub family: Family,
    /// The η asked for.
    pub eta: Real,
    /// The method asked for.
    pub method: MethodKind,
    /// Knob values: the snapshot's, or the ones just asked for.
    pub knobs: Vec<(Knob, Real)>,
    /// Steps per frame period.
    pub speed: u32,
    /// True while paused by the user.
    pub paused: bool,
    /// True while the help overlay is shown.
    pub help: bool,
    /// True once the user asked to leave.
    pub quit: bool,
    /// The newest state, once one arrived.
    pub latest: Option<Latest>,
    /// The shear curve: (εq, sin φ).
    pub chart: Vec<(f64, f64)>,
    /// sin φ from the walls' forces against εq, beside it.
    pub chart_walls: Vec<(f64, f64)>,
    /// εq at which the shear entered the window sin φ* is averaged over (the last
    /// third of its vertical strain), once it has.
    pub star_window: Option<f64>,
    /// The vertical strain the scene's shear ends at.
    pub shear_strain: Real,
    /// True when the packing is drawn with the terminal's graphics (`V` switches).
    pub graphics: bool,
    /// True when the terminal has a graphics protocol to switch to.
    pub graphics_available: bool,
    /// Why the terminal's graphics protocol cannot be used although it has one (`V`
    /// says it).
    pub graphics_unusable: Option<String>,
    /// True when the scene defines a polygon, which the family keys then reach.
    pub with_polygon: bool,
    /// The message under the status line.
    pub status: Option<Status>,
    /// Why the simulation thread died, if it did.
    pub dead: Option<String>,
    /// Effects waiting to be carried out by [`perform`](super::perform()).
    pub outbox: Vec<Effect>,
    /// Commands sent to the simulation thread so far.
    pub commands_sent: u64,
    /// Updates received so far.
    pub updates: u64,
    /// The folder the session is recorded in, if it is.
    pub session: Option<PathBuf>,
    /// Set when the model plays a recording instead of a live simulation.
    pub replay: Option<Replay>,
    /// sin φ* against η: a loaded sweep and the shears completed here.
    pub eta_map: super::EtaMap,
    /// How the picture colours the grains.
    pub colour: ColourMode,
    /// The grain the inspector shows, if one is selected.
    pub selected: Option<usize>,
    /// Whether the worker was last asked to send the overlay (`Command::Overlay`).
    pub overlay_asked: bool,
    /// Recent values of the gauges, for their sparklines.
    pub history: super::history::History,
    /// The last frame's drawing time and the longest recent one (ms), shown by `t`.
    pub frame_times: Option<super::history::FrameTimes>,
}

impl Model {
    /// The model at start, for a scene and the worker's settings.
    pub fn new(scene: &Scene, settings: &WorkerSettings) -> Model {
        let (method, knobs) = match scene.method {
            Method::Cd(c) => (
                MethodKind::Cd,
                vec![(Knob::Tolerance, c.tolerance), (Knob::TimeStep, c.dt)],
            ),
            Method::Md(m) => (
                MethodKind::Md,
                vec![
                    (Knob::TimeStep, m.time_step_fraction),
                    (Knob::Stiffness, m.stiffness_ratio),
                ],
            ),
        };
        Model {
            scene: scene.name.clone(),
            n: scene.n,
            family: scene.family,
            eta: scene.eta,
            method,
            knobs,
            speed: settings.speed,
            paused: settings.paused,
            help: false,
            quit: false,
            latest: None,
            chart: Vec::new(),
            chart_walls: Vec::new(),
            star_window: None,
            graphics: false,
            graphics_available: false,
            graphics_unusable: None,
            with_polygon: scene.config.polygon.is_some(),
            shear_strain: scene
                .config
                .phases
                .iter()
                .find(|p| matches!(p.kind, crate::sim::PhaseKind::Shear { .. }))
                .map_or(crate::sim::EndCriteria::default().vertical_strain, |p| {
                    p.end.vertical_strain
                }),
            status: Some(Status {
                text: "preparing the packing… press ? for the keys".into(),
                level: Level::Info,
            }),
            dead: None,
            outbox: Vec::new(),
            commands_sent: 0,
            updates: 0,
            session: None,
            replay: None,
            eta_map: super::EtaMap::new(),
            colour: ColourMode::Family,
            selected: None,
            overlay_asked: false,
            history: super::history::History::default(),
            frame_times: None,
        }
    }

    /// The model at start for playing a recorded session (paused at its first frame
    /// shown, at [`REPLAY_FPS`]); the reader's warnings, if any, are the first message.
    pub fn replaying(info: &ReplayInfo) -> Model {
        let settings = replay_settings(REPLAY_FPS);
        let mut m = Model::new(&info.scene, &settings);
        m.paused = true;
        m.replay = Some(Replay {
            dir: info.dir.clone(),
            frames: info.frames,
            fps: REPLAY_FPS,
            warnings: info.warnings.clone(),
            typed: None,
            target: None,
        });
        match info.warnings.first() {
            Some(w) => {
                let more = match info.warnings.len() {
                    1 => String::new(),
                    n => format!(" (and {} more)", n - 1),
                };
                m.say(Level::Warning, format!("WARNING: {w}{more}"));
            }
            None => m.say(
                Level::Info,
                format!(
                    "replaying {}: {} frames — space plays, → ← step, Home End seek, ? for the keys",
                    info.dir.display(),
                    info.frames
                ),
            ),
        }
        m
    }

    /// Live explorer or replay.
    pub fn mode(&self) -> Mode {
        if self.replay.is_some() {
            Mode::Replay
        } else {
            Mode::Live
        }
    }

    /// In a replay, the frame shown — or, while a seek is on its way to the worker,
    /// the frame asked for.
    pub fn frame_shown(&self) -> Option<usize> {
        let r = self.replay.as_ref()?;
        r.target
            .or_else(|| self.latest.as_ref()?.position.map(|p| p.index))
    }

    /// The model at start for a run recorded into the session folder `dir`.
    pub fn recording(scene: &Scene, settings: &WorkerSettings, dir: &Path) -> Model {
        let mut m = Model::new(scene, settings);
        m.session = Some(dir.to_path_buf());
        m.say(
            Level::Info,
            format!(
                "preparing the packing… recording to {} — press ? for the keys",
                dir.display()
            ),
        );
        m
    }

    /// The value of a knob as the model knows it.
    pub fn knob(&self, k: Knob) -> Option<Real> {
        self.knobs.iter().find(|(q, _)| *q == k).map(|(_, v)| *v)
    }

    /// True if what is shown needs the overlay: a colour mode other than the family's,
    /// or a selected grain.
    pub fn needs_overlay(&self) -> bool {
        self.colour != ColourMode::Family || self.selected.is_some()
    }

    /// Asks the worker for the overlay, or tells it to stop sending it, when the need
    /// changed since it was last told.
    pub(super) fn ask_overlay(&mut self) {
        let need = self.needs_overlay();
        if need != self.overlay_asked {
            self.overlay_asked = need;
            self.send(Command::Overlay(need));
        }
    }

    pub(super) fn send(&mut self, c: Command) {
        self.commands_sent += 1;
        self.outbox.push(Effect::Send(c));
    }

    /// Shows a message on the message line.
    pub fn say(&mut self, level: Level, text: impl Into<String>) {
        self.status = Some(Status {
            text: text.into(),
            level,
        });
    }
}
