//! The terminal explorer's brain, in the Elm style: a [`Model`], the [`Message`]s
//! that change it, and [`update()`], the only function that changes it.
//!
//! `update` is pure with respect to the world outside: what must happen out there
//! (a command to the simulation thread, a PNG to write) is queued
//! as an [`Effect`] in [`Model::outbox`] and carried out by [`perform()`], which feeds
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
//!
//! Files: [`message`] (messages and effects), [`model`] (the state), [`eta_map`] (sin φ*
//! against η from a sweep and the shears done here), [`update`](mod@update)
//! (the live answers and the dispatch), [`playback`] (a replay's answers), [`picture`]
//! (snapshot to picture, the PNG), [`perform`](mod@perform) (effects carried out, news
//! taken in); [`worker`], [`engine`] and [`replay`] run the simulation or the recording.

pub mod engine;
pub mod eta_map;
pub mod history;
pub mod inspect;
pub mod message;
pub mod model;
pub mod perform;
pub mod picture;
pub mod playback;
pub mod replay;
pub mod update;
pub mod worker;

pub use engine::{Engine, EngineError, Position, RecordedSimulation, build};
pub use eta_map::{EtaMap, MapPoint, Origin};
pub use message::{Effect, Message};
pub use model::{ETA_STEP, Latest, Level, Mode, Model, Replay, SPEEDS, Status};
pub use perform::{perform, poll};
pub use picture::{PNG_WIDTH, snapshot_facts, snapshot_view, write_png};
pub use playback::{REPLAY_FPS, REPLAY_FPS_MAX, REPLAY_FPS_MIN, fps_text, pace, replay_settings};
pub use replay::{ReplayEngine, ReplayError, ReplayInfo};
pub use update::{eta_top, knob_factor, update};
pub use worker::{Command, Note, Worker, WorkerSettings, WorkerUpdate};
