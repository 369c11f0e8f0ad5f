//! The terminal explorer's brain, in the Elm style: a [`Model`], the [`Message`]s
//! that change it, and [`update`], the only function that changes it.
//!
//! `update` is pure with respect to the world outside: what must happen out there
//! (a command to the simulation thread, a PNG to write) is queued
//! as an [`Effect`] in [`Model::outbox`] and carried out by [`perform`], which feeds
//! the result back as a message. The simulation itself runs on the [`worker`] thread,
//! which owns the [`Engine`]; the model only ever holds copies of its state.
//!
//! # Recording
//!
//! The explorer records its session as it runs ([`engine::RecordedSimulation`]), into a
//! new folder `sessions/<scene>-<date>-<time>/` made at start: a scientist expects
//! what they explored to be there after a crash, and writing as it goes is cheap
//! (frames are compressed and written every 500 steps, at each phase end and on `w`;
//! the log is synced at each frame). The `w` key syncs a frame of the current state
//! and says where the session is.
//!
//! # Replay
//!
//! The same model plays a recorded session ([`Model::replaying`], [`Mode::Replay`]):
//! the worker then owns a [`ReplayEngine`], whose "steps" are the recorded frames, and
//! the keys play, pause, step, seek and change the playback speed (frames per second)
//! instead of changing the physics. Messages that would change the physics (η, family,
//! phase, method, knobs) are refused with the `grains replay … --branch` command that
//! does it from the frame shown.
//!
//! This module does not draw and imports no terminal crate: the views, the key map
//! and the event loop are in `ui`, which turns keys into these messages.

pub mod engine;
pub mod replay;
pub mod worker;

pub use engine::{Engine, EngineError, Position, RecordedSimulation, build};
pub use replay::{ReplayEngine, ReplayError, ReplayInfo};
pub use worker::{Command, Note, Worker, WorkerSettings, WorkerUpdate};

use crate::draw::{Caption, Overlay, PackingView};
use crate::math::Real;
use crate::measure::Gauges;
use crate::render::{RenderOptions, render_packing};
use crate::scene::{Method, Scene};
use crate::shape::Family;
use crate::sim::{Action, MethodKind, Snapshot};
use crate::solver::Knob;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// The η step of one key press.
pub const ETA_STEP: Real = 0.05;

/// The speeds (steps per frame period) the speed keys move through.
pub const SPEEDS: [u32; 10] = [1, 2, 5, 10, 20, 50, 100, 200, 500, 1000];

/// The playback speed a replay starts at (recorded frames per second): a session
/// records a frame every 500 steps, so this shows 2000 steps a second.
pub const REPLAY_FPS: f64 = 4.0;

/// The slowest playback speed (frames per second); the speed keys halve and double.
pub const REPLAY_FPS_MIN: f64 = 0.25;

/// The fastest playback speed (frames per second); above 32 frames a second the
/// screen shows every second, fourth… frame (it is redrawn at most 30 times a second).
pub const REPLAY_FPS_MAX: f64 = 128.0;

/// How the worker plays `fps` frames per second: frames per period and the period.
/// At most 32 periods a second, so fast playback skips frames rather than redraw
/// faster than the eye (and the terminal) can follow.
pub fn pace(fps: f64) -> (u32, Duration) {
    let fps = fps.clamp(REPLAY_FPS_MIN, REPLAY_FPS_MAX);
    let per_period = (fps / 32.0).ceil().max(1.0);
    (per_period as u32, Duration::from_secs_f64(per_period / fps))
}

/// The worker settings of a replay that starts paused at `fps` frames per second.
pub fn replay_settings(fps: f64) -> WorkerSettings {
    let (speed, frame) = pace(fps);
    WorkerSettings {
        speed,
        frame,
        paused: true,
    }
}

/// The factor one key press applies to a knob: tolerance and stiffness move by
/// √10 (a decade in two presses), the time step by 2.
pub fn knob_factor(k: Knob) -> Real {
    match k {
        Knob::Tolerance | Knob::Stiffness => 10f64.sqrt(),
        Knob::TimeStep => 2.0,
    }
}

/// Everything that can happen to the model.
#[derive(Clone, Debug)]
pub enum Message {
    /// η one step up (clamped to the family's range).
    EtaUp,
    /// η one step down (clamped to the family's range).
    EtaDown,
    /// The next family (disk, A, B, C, D, wrapping).
    NextFamily,
    /// The previous family.
    PreviousFamily,
    /// Start isotropic compaction (and resume).
    Compact,
    /// Start biaxial shear (and resume).
    Shear,
    /// Pause or resume stepping.
    TogglePause,
    /// Switch between CD and MD.
    ToggleMethod,
    /// CD tolerance ÷ √10.
    TighterTolerance,
    /// CD tolerance × √10.
    LooserTolerance,
    /// Time step ÷ 2.
    SmallerTimeStep,
    /// Time step × 2.
    LargerTimeStep,
    /// MD stiffness × √10.
    StifferContacts,
    /// MD stiffness ÷ √10.
    SofterContacts,
    /// More steps per frame.
    SpeedUp,
    /// Fewer steps per frame.
    SpeedDown,
    /// Replay: show the next frame (and pause).
    StepForward,
    /// Replay: show the previous frame (and pause).
    StepBack,
    /// Replay: jump forward a tenth of the frames.
    SeekForward,
    /// Replay: jump back a tenth of the frames.
    SeekBack,
    /// Replay: the first frame.
    SeekStart,
    /// Replay: the last frame.
    SeekEnd,
    /// Replay: a digit of a frame number being typed (0 to 9).
    Digit(u8),
    /// Replay: go to the frame number typed.
    GoTo,
    /// Write the current frame as `snapshot-<step>.png`.
    SavePng,
    /// Bring the recorded session up to date on disk and say where it is (the run is
    /// recorded as it goes; this syncs a frame of the current state).
    SaveSession,
    /// Show or hide the help overlay.
    ToggleHelp,
    /// Hide the help overlay.
    CloseHelp,
    /// Leave the explorer.
    Quit,
    /// The simulation thread's newest state.
    Worker(Box<WorkerUpdate>),
    /// The simulation thread died; the text says why.
    WorkerDied(String),
    /// A PNG was written (its path) or could not be (why).
    PngWritten(Result<PathBuf, String>),
}

/// Something `update` wants done outside the model.
#[derive(Clone, Debug, PartialEq)]
pub enum Effect {
    /// Send a command to the simulation thread.
    Send(Command),
    /// Write the current frame as a PNG in the working directory.
    WritePng,
}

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
    /// True while the simulation steps.
    pub running: bool,
    /// True once the phase met its end criterion.
    pub phase_done: bool,
    /// In a replay, the frame it is and how many there are.
    pub position: Option<Position>,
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
    /// The message under the status line.
    pub status: Option<Status>,
    /// Why the simulation thread died, if it did.
    pub dead: Option<String>,
    /// Effects waiting to be carried out by [`perform`].
    pub outbox: Vec<Effect>,
    /// Commands sent to the simulation thread so far.
    pub commands_sent: u64,
    /// Updates received so far.
    pub updates: u64,
    /// The folder the session is recorded in, if it is.
    pub session: Option<PathBuf>,
    /// Set when the model plays a recording instead of a live simulation.
    pub replay: Option<Replay>,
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

    fn send(&mut self, c: Command) {
        self.commands_sent += 1;
        self.outbox.push(Effect::Send(c));
    }

    fn say(&mut self, level: Level, text: impl Into<String>) {
        self.status = Some(Status {
            text: text.into(),
            level,
        });
    }
}

/// The largest η the η keys reach for a family: the top of its range, or one step
/// below an open top (B and D are degenerate at η = 1).
pub fn eta_top(f: Family) -> Real {
    let (_, hi, inclusive) = f.eta_range();
    if inclusive { hi } else { hi - ETA_STEP }
}

/// `x` on the grid of η steps when it is within rounding of it, so that 0.3 + 0.05
/// is 0.35 exactly (the nearest double), not 0.35000000000000003.
fn snap(x: Real) -> Real {
    let per_unit = (1.0 / ETA_STEP).round();
    let g = (x * per_unit).round() / per_unit;
    if (g - x).abs() < 1e-9 { g } else { x }
}

fn step_eta(m: &mut Model, up: bool) {
    let f = m.family;
    let (lo, _, _) = f.eta_range();
    let top = eta_top(f);
    if f == Family::Disk {
        m.say(
            Level::Warning,
            "disks have only η = 0: press → for another family",
        );
        return;
    }
    let at_end = if up {
        m.eta >= top - 1e-12
    } else {
        m.eta <= lo + 1e-12
    };
    if at_end {
        let end = if up { "top" } else { "bottom" };
        m.say(
            Level::Warning,
            format!(
                "η = {:.3} is the {end} of the {} range ({})",
                m.eta,
                f.name(),
                f.eta_range_text()
            ),
        );
        return;
    }
    let target = if up {
        m.eta + ETA_STEP
    } else {
        m.eta - ETA_STEP
    };
    m.eta = snap(target.clamp(lo, top));
    m.send(Command::Apply(Action::SetEta(m.eta)));
    m.say(
        Level::Info,
        format!("η → {:.3}: re-inscribing and compacting again", m.eta),
    );
}

fn step_family(m: &mut Model, next: bool) {
    m.family = if next {
        m.family.next()
    } else {
        m.family.previous()
    };
    if !m.family.accepts(m.eta) {
        m.eta = m.family.default_eta();
    }
    m.send(Command::Apply(Action::SetFamily(m.family)));
    m.say(
        Level::Info,
        format!(
            "family → {} ({}), η = {:.3}: re-inscribing and compacting again",
            m.family.name(),
            m.family.letter(),
            m.eta
        ),
    );
}

fn step_knob(m: &mut Model, k: Knob, up: bool) {
    let Some(v) = m.knob(k) else {
        m.say(
            Level::Warning,
            format!(
                "{} has no {} knob",
                m.method.name().to_uppercase(),
                k.name()
            ),
        );
        return;
    };
    let f = knob_factor(k);
    let new = if up { v * f } else { v / f };
    for e in m.knobs.iter_mut() {
        if e.0 == k {
            e.1 = new;
        }
    }
    m.send(Command::Apply(Action::SetKnob(k, new)));
    m.say(Level::Info, format!("{} → {:.3e}", k.name(), new));
}

fn step_speed(m: &mut Model, up: bool) {
    let i = SPEEDS.iter().position(|&s| s >= m.speed).unwrap_or(0);
    let j = if up {
        (i + 1).min(SPEEDS.len() - 1)
    } else {
        i.saturating_sub(1)
    };
    if SPEEDS[j] == m.speed {
        let end = if up { "fastest" } else { "slowest" };
        m.say(
            Level::Warning,
            format!("{} steps per frame is the {end} speed", m.speed),
        );
        return;
    }
    m.speed = SPEEDS[j];
    m.send(Command::Speed(m.speed));
    m.say(Level::Info, format!("speed → {} steps per frame", m.speed));
}

fn note_text(n: &Note) -> (Level, String) {
    match n {
        Note::Applied(Action::SetEta(e)) => {
            (Level::Info, format!("η = {e:.3}: re-inscribed, compacting"))
        }
        Note::Applied(Action::SetFamily(f)) => (
            Level::Info,
            format!("{} ({}): re-inscribed, compacting", f.name(), f.letter()),
        ),
        Note::Applied(Action::Compact) => (Level::Info, "compaction started".into()),
        Note::Applied(Action::Shear) => (Level::Info, "biaxial shear started".into()),
        Note::Applied(Action::StartPhase(p)) => (Level::Info, format!("{} started", p.kind.name())),
        Note::Applied(Action::SetMethod(k)) => (
            Level::Info,
            format!(
                "method → {} (contact history reset)",
                k.name().to_uppercase()
            ),
        ),
        Note::Applied(Action::SetKnob(k, v)) => (Level::Info, format!("{} = {v:.3e}", k.name())),
        Note::Refused(_, why) => (Level::Error, format!("refused: {why}")),
        Note::Trouble(why) => (Level::Error, why.clone()),
        Note::Saved(Ok(dir)) => (
            Level::Info,
            format!(
                "session saved in {} (recorded as it runs; replay it with `grains replay {}`)",
                dir.display(),
                dir.display()
            ),
        ),
        Note::Saved(Err(why)) => (Level::Warning, format!("session not saved: {why}")),
    }
}

/// The speed as people read it: "4 frames/s", "0.5 frames/s".
pub fn fps_text(fps: f64) -> String {
    format!("{fps} frames/s")
}

/// What a live-only message would change, and the `grains replay` flag that changes it
/// in a branch.
fn live_only(msg: &Message) -> Option<(&'static str, &'static str)> {
    Some(match msg {
        Message::EtaUp | Message::EtaDown => ("η is", "--eta X"),
        Message::NextFamily | Message::PreviousFamily => ("the family is", "--family F"),
        Message::Compact => ("the protocol is", "--compact"),
        Message::Shear => ("the protocol is", "--shear"),
        Message::ToggleMethod => ("the method is", "--method cd|md"),
        Message::TighterTolerance | Message::LooserTolerance => {
            ("the tolerance is", "--tolerance X")
        }
        Message::SmallerTimeStep | Message::LargerTimeStep => ("the time step is", "--dt X"),
        Message::StifferContacts | Message::SofterContacts => ("the stiffness is", "--stiffness X"),
        _ => return None,
    })
}

/// Asks the worker for frame `want` (clamped to the last), saying where that is; a
/// key that cannot move (at an end already) says so instead. `typed` is true for a
/// frame number the user typed: one past the end is then named.
fn seek_to(m: &mut Model, want: usize, typed: bool) {
    let Some(last) = m.replay.as_ref().map(Replay::last) else {
        return;
    };
    let current = m.frame_shown().unwrap_or(0);
    let to = want.min(last);
    let past = typed && want > last;
    if past && to == current {
        m.say(
            Level::Warning,
            format!(
                "frame {want} is past the end: the session has frames 0 to {last}, this is the last"
            ),
        );
        return;
    }
    if to == current {
        let text = if to == 0 {
            format!("already at the first frame (0 of 0–{last})")
        } else {
            format!("already at the last frame ({last} of 0–{last})")
        };
        m.say(Level::Warning, text);
        return;
    }
    if let Some(r) = m.replay.as_mut() {
        r.target = Some(to);
    }
    m.send(Command::Seek(to));
    if past {
        m.say(
            Level::Warning,
            format!("frame {want} is past the end: showing the last, frame {last}"),
        );
    } else {
        m.say(Level::Info, format!("frame {to} of 0–{last}"));
    }
}

/// A replay's answer to a message; `Some` gives back the messages both modes treat
/// alike (help, quit, PNG, worker news).
fn replay_update(m: &mut Model, msg: Message) -> Option<Message> {
    let r = m.replay.as_ref()?;
    let (last, fps, dir) = (r.last(), r.fps, r.dir.clone());
    let current = m.frame_shown().unwrap_or(0);
    let tenth = r.frames.div_ceil(10).max(1);
    if let Some((what, flag)) = live_only(&msg) {
        m.say(
            Level::Warning,
            format!(
                "{what} recorded: to change it, branch from this frame with grains replay {} --resume-frame {current} --branch NEWDIR {flag}",
                dir.display()
            ),
        );
        return None;
    }
    match msg {
        Message::TogglePause => {
            if last == 0 {
                m.say(Level::Warning, "the session has one frame: nothing to play");
            } else if current >= last {
                // At the end, play means play again.
                seek_to(m, 0, false);
                m.paused = false;
                m.send(Command::Pause(false));
                m.say(
                    Level::Info,
                    format!("playing from the start at {}", fps_text(fps)),
                );
            } else {
                m.paused = !m.paused;
                m.send(Command::Pause(m.paused));
                let text = if m.paused {
                    format!("paused at frame {current}")
                } else {
                    format!("playing at {}", fps_text(fps))
                };
                m.say(Level::Info, text);
            }
        }
        Message::StepForward | Message::StepBack => {
            if !m.paused {
                m.paused = true;
                m.send(Command::Pause(true));
            }
            let want = if matches!(msg, Message::StepForward) {
                current + 1
            } else {
                current.saturating_sub(1)
            };
            seek_to(m, want, false);
        }
        Message::SeekForward => seek_to(m, current + tenth, false),
        Message::SeekBack => seek_to(m, current.saturating_sub(tenth), false),
        Message::SeekStart => seek_to(m, 0, false),
        Message::SeekEnd => seek_to(m, last, false),
        Message::Digit(d) => {
            let r = m.replay.as_mut()?;
            let n = r
                .typed
                .unwrap_or(0)
                .saturating_mul(10)
                .saturating_add(d.min(9) as usize)
                .min(999_999_999);
            r.typed = Some(n);
            m.say(
                Level::Info,
                format!("go to frame {n}: press g (Esc forgets it)"),
            );
        }
        Message::GoTo => match m.replay.as_mut()?.typed.take() {
            Some(n) => seek_to(m, n, true),
            None => m.say(
                Level::Warning,
                format!("type a frame number first, then g (e.g. 5g; frames 0 to {last})"),
            ),
        },
        Message::SpeedUp | Message::SpeedDown => {
            let up = matches!(msg, Message::SpeedUp);
            let new = if up { fps * 2.0 } else { fps / 2.0 };
            if !(REPLAY_FPS_MIN..=REPLAY_FPS_MAX).contains(&new) {
                let end = if up { "fastest" } else { "slowest" };
                m.say(
                    Level::Warning,
                    format!("{} is the {end} playback", fps_text(fps)),
                );
                return None;
            }
            m.replay.as_mut()?.fps = new;
            let (speed, period) = pace(new);
            m.speed = speed;
            m.send(Command::Speed(speed));
            m.send(Command::Period(period));
            m.say(Level::Info, format!("playback → {}", fps_text(new)));
        }
        Message::SaveSession => m.say(
            Level::Warning,
            format!(
                "a replay is read-only: the session is on disk in {}",
                dir.display()
            ),
        ),
        Message::CloseHelp => {
            m.help = false;
            if m.replay.as_mut()?.typed.take().is_some() {
                m.say(Level::Info, "frame number forgotten");
            }
        }
        other => return Some(other),
    }
    None
}

/// What a replay makes of the worker's news (no phase announcements: the end of the
/// recording is announced instead).
fn receive_replay(m: &mut Model, up: &WorkerUpdate) {
    let caught_up = up.commands_seen >= m.commands_sent;
    let Some(r) = m.replay.as_mut() else { return };
    if caught_up {
        r.target = None;
    }
    let last = r.last();
    let was_end = m
        .latest
        .as_ref()
        .and_then(|l| l.position)
        .is_some_and(|p| p.at_end());
    if let Some(p) = up.position
        && p.at_end()
        && !was_end
        && !m.paused
        && caught_up
    {
        m.say(
            Level::Info,
            format!("end of the recording (frame {last}): space plays it again, ← steps back"),
        );
    }
}

fn receive(m: &mut Model, up: WorkerUpdate) {
    m.updates += 1;
    if m.replay.is_some() {
        receive_replay(m, &up);
    }
    // Settings come from the simulation only once it has seen every command sent:
    // an older update must not undo a key pressed since.
    if up.commands_seen >= m.commands_sent {
        m.family = up.snapshot.family;
        m.eta = up.snapshot.eta;
        m.method = up.snapshot.method;
        m.knobs = up.snapshot.knobs.clone();
    }
    if up.chart_reset {
        m.chart.clear();
    }
    m.chart.extend(up.chart.iter().copied());
    for n in &up.notes {
        let (level, text) = note_text(n);
        m.say(level, text);
    }
    if m.updates == 1 && up.notes.is_empty() && m.replay.is_none() {
        match &m.session {
            Some(dir) => {
                let text = format!(
                    "running, recording to {} — press ? for the keys",
                    dir.display()
                );
                m.say(Level::Info, text)
            }
            None => m.say(Level::Info, "running — press ? for the keys"),
        }
    }
    let was_done = m.latest.as_ref().is_some_and(|l| l.phase_done);
    if up.phase_done && !was_done && m.replay.is_none() {
        let next = if up.snapshot.phase == crate::sim::PhaseName::Shear {
            "c compacts again, ↑ ↓ → ← change the packing"
        } else {
            "s shears, ↑ ↓ → ← change the packing"
        };
        m.say(
            Level::Info,
            format!(
                "{} reached its end at step {}: {next}",
                up.snapshot.phase, up.snapshot.step
            ),
        );
    }
    m.latest = Some(Latest {
        snapshot: up.snapshot,
        gauges: up.gauges,
        ms_per_step: up.ms_per_step,
        running: up.running,
        phase_done: up.phase_done,
        position: up.position,
    });
}

/// Changes the model for one message; effects go to [`Model::outbox`].
pub fn update(m: &mut Model, msg: Message) {
    let msg = if m.replay.is_some() {
        match replay_update(m, msg) {
            Some(msg) => msg,
            None => return,
        }
    } else {
        msg
    };
    match msg {
        Message::EtaUp => step_eta(m, true),
        Message::EtaDown => step_eta(m, false),
        Message::NextFamily => step_family(m, true),
        Message::PreviousFamily => step_family(m, false),
        Message::Compact | Message::Shear => {
            let (action, what) = if matches!(msg, Message::Compact) {
                (Action::Compact, "compaction")
            } else {
                (Action::Shear, "shear")
            };
            m.send(Command::Apply(action));
            if m.paused {
                m.paused = false;
                m.send(Command::Pause(false));
            }
            m.say(Level::Info, format!("starting {what}…"));
        }
        Message::TogglePause => {
            m.paused = !m.paused;
            m.send(Command::Pause(m.paused));
            m.say(Level::Info, if m.paused { "paused" } else { "resumed" });
        }
        Message::ToggleMethod => {
            m.method = match m.method {
                MethodKind::Cd => MethodKind::Md,
                MethodKind::Md => MethodKind::Cd,
            };
            m.send(Command::Apply(Action::SetMethod(m.method)));
            m.say(
                Level::Info,
                format!("method → {}…", m.method.name().to_uppercase()),
            );
        }
        Message::TighterTolerance => step_knob(m, Knob::Tolerance, false),
        Message::LooserTolerance => step_knob(m, Knob::Tolerance, true),
        Message::SmallerTimeStep => step_knob(m, Knob::TimeStep, false),
        Message::LargerTimeStep => step_knob(m, Knob::TimeStep, true),
        Message::StifferContacts => step_knob(m, Knob::Stiffness, true),
        Message::SofterContacts => step_knob(m, Knob::Stiffness, false),
        Message::SpeedUp => step_speed(m, true),
        Message::SpeedDown => step_speed(m, false),
        Message::StepForward
        | Message::StepBack
        | Message::SeekForward
        | Message::SeekBack
        | Message::SeekStart
        | Message::SeekEnd
        | Message::Digit(_)
        | Message::GoTo => m.say(
            Level::Warning,
            "frames are for replays: `grains replay DIR` plays a recorded session",
        ),
        Message::SavePng => {
            if m.latest.is_some() {
                m.outbox.push(Effect::WritePng);
            } else {
                m.say(Level::Warning, "nothing to draw yet");
            }
        }
        Message::SaveSession => {
            m.send(Command::SaveSession);
            m.say(Level::Info, "saving the session…");
        }
        Message::ToggleHelp => m.help = !m.help,
        Message::CloseHelp => m.help = false,
        Message::Quit => {
            m.quit = true;
            m.send(Command::Quit);
        }
        Message::Worker(up) => receive(m, *up),
        Message::WorkerDied(why) => {
            m.say(Level::Error, why.clone());
            m.dead = Some(why);
        }
        Message::PngWritten(Ok(p)) => m.say(Level::Info, format!("wrote {}", p.display())),
        Message::PngWritten(Err(e)) => m.say(Level::Error, e),
    }
}

/// Width in pixels of the PNG that `p` writes.
pub const PNG_WIDTH: u32 = 1200;

/// The packing of a snapshot as the drawing code sees it: one conversion for the
/// explorer's view, its PNG and a replay's frames.
pub fn snapshot_view(s: &Snapshot) -> PackingView<'_> {
    PackingView {
        shapes: &s.shapes,
        centres: &s.positions,
        angles: &s.angles,
        frame_min: s.frame_min,
        frame_max: s.frame_max,
    }
}

/// Writes the model's current frame as `snapshot-<step>.png` in `dir`.
pub fn write_png(m: &Model, dir: &Path) -> Result<PathBuf, String> {
    let Some(l) = &m.latest else {
        return Err("nothing to draw yet".into());
    };
    let s = &l.snapshot;
    let view = snapshot_view(s);
    let g = &l.gauges;
    let note = match (&m.replay, l.position) {
        (Some(r), Some(p)) => format!(
            "session {}, frame {}, step {}",
            r.dir.display(),
            p.index,
            s.step
        ),
        _ => format!("step {}", s.step),
    };
    let options = RenderOptions {
        width_px: PNG_WIDTH,
        caption: Some(state_caption(s, g, note)),
        ..RenderOptions::default()
    };
    let path = dir.join(format!("snapshot-{}.png", s.step));
    render_packing(&view, &Overlay::default(), &options)
        .and_then(|p| p.save_png(&path))
        .map_err(|e| e.to_string())?;
    Ok(path)
}

/// The caption of a simulation state, shared by every picture of one (the explorer's
/// `p` key, `grains snapshot`, `grains replay`): family, η (not for disks, where it is
/// always 0), N, method, phase, strain (in shear), sin φ, ρ, Z and a note.
pub fn state_caption(s: &Snapshot, g: &Gauges, note: String) -> Caption {
    Caption {
        family: Some(s.family),
        eta: (s.family != Family::Disk).then_some(s.eta),
        particles: Some(s.shapes.len()),
        method: Some(s.method.name().to_uppercase()),
        phase: Some(s.phase.to_string()),
        strain: (s.phase == crate::sim::PhaseName::Shear).then_some(s.strains.yy),
        sin_phi: Some(g.sin_phi),
        rho: Some(g.packing_fraction),
        z: Some(g.z),
        note: Some(note),
    }
}

/// Carries out the model's queued effects: commands go to the worker, files are
/// written in `dir`, and each result comes back through [`update`].
pub fn perform(m: &mut Model, worker: &Worker, dir: &Path) {
    while !m.outbox.is_empty() {
        let effects = std::mem::take(&mut m.outbox);
        for e in effects {
            match e {
                Effect::Send(c) => worker.send(c),
                Effect::WritePng => {
                    let r = write_png(m, dir);
                    update(m, Message::PngWritten(r));
                }
            }
        }
    }
}

/// Takes the worker's newest update (and its death, if it died) into the model;
/// true if anything arrived.
pub fn poll(m: &mut Model, worker: &Worker) -> bool {
    let mut changed = false;
    if let Some(up) = worker.take() {
        update(m, Message::Worker(Box::new(up)));
        changed = true;
    }
    if m.dead.is_none()
        && let Some(why) = worker.dead()
    {
        update(m, Message::WorkerDied(why));
        changed = true;
    }
    changed
}
