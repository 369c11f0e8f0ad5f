//! Sessions: recording a run to a folder (crash-safe), reading it back (validated), and
//! replaying, verifying, resuming and branching it.
//!
//! What it does: writes and reads the session format below; computes the deterministic
//! [`state_hash`] of a state; drives any simulation that implements [`Replayable`]
//! through a recorded log ([`replay`], [`verify`], [`resume_from`], [`branch`]).
//! What it does not do: it runs no physics and knows no concrete simulation type (the
//! simulation implements [`Replayable`]); it computes no gauges (it stores the rows it
//! is given); it prints nothing (a torn log is reported as a [`LogWarning`] value for
//! the caller to show).
//!
//! # Session format (version 1)
//!
//! A session is a folder, e.g. `sessions/<name>/`, holding three files.
//!
//! ## `manifest.json`
//!
//! A JSON object, written once when the session is created (to `manifest.json.tmp`,
//! synced, renamed over `manifest.json`, then the folder synced, so a crash leaves
//! either no manifest or a complete one). Keys, all required except `parent`:
//!
//! | key | meaning |
//! |---|---|
//! | `format_version` | integer, the session format version: `1`. Readers refuse others. |
//! | `program_version` | the version of the program that recorded it, e.g. `"0.1.0"` |
//! | `scene` | the full validated scene (family, η, N, seed, method, pressure, phases…) |
//! | `seed` | the scene's seed (must equal `scene.seed`) |
//! | `method` | the method and its parameters at the start of the session |
//! | `platform` | `{ "os", "arch", "threads" }`: determinism is promised for the same build and thread count only |
//! | `created_unix` | creation time, seconds since 1970-01-01 UTC |
//! | `created_utc` | the same, as `YYYY-MM-DDThh:mm:ssZ` |
//! | `parent` | for a branch: `{ "session", "frame_index", "step", "state_hash", "changes" }`, the folder it came from, the frame it starts from and the actions applied there; `null` for a root session |
//!
//! Floats are written so that they read back bit for bit.
//!
//! ## `log.bin`
//!
//! An append-only sequence of records, nothing before the first one. Each record is
//!
//! ```text
//! offset  size  field
//! 0       4     magic   u32 little-endian = 0x4C53_5247 (the bytes "GRSL")
//! 4       4     len     u32 little-endian, length of the payload in bytes (≤ 256 MiB)
//! 8       4     crc32   u32 little-endian, CRC-32 (IEEE) of the payload bytes
//! 12      len   payload raw DEFLATE stream of the postcard encoding of one record
//! ```
//!
//! Each payload is compressed on its own, so any record can be read from its offset.
//! A record (postcard: a varint variant index, then the fields in order; integers as
//! varints, `f64` as its 8 little-endian bytes, so values are exact) is one of
//!
//! * `0 = Action { step: u64, action: Action }`: a user action applied when the
//!   simulation had done `step` steps, before the next step;
//! * `1 = Frame { step: u64, state_hash: u64, world: World, contacts: ContactSet,
//!   phase: Option<ActivePhase> }`: the full exact state after `step` steps, including
//!   contact history (warm-start impulses, tangential springs) and the RNG state.
//!
//! Records are in the order things happened; their steps never decrease. Each record
//! is appended with one write, and the log is synced to disk (`sync_data`) after every
//! frame, so after a crash (or `kill -9`) it reads up to at least the last complete
//! frame; actions written after that frame survive a killed process but may be lost
//! if the machine itself stops. A reader stops at the first record
//! that is torn (shorter than its header says), has a wrong magic or CRC, does not
//! decode, or whose frame does not match its own `state_hash`; it keeps everything
//! before it and reports a warning naming the file and the byte offset.
//!
//! `state_hash` is 64-bit FNV-1a over the postcard bytes of `(world, contacts)`: a fixed
//! order, no hash-map iteration, every `f64` bit counted. It is stable for one build of
//! the program; compare hashes only between runs of the same version.
//!
//! ## `gauges.csv`
//!
//! Comma-separated, a header line then one line per sample: `step`, `time`, the contact
//! stress `sxx,sxy,syx,syy`, the wall stress `wall_sxx,wall_syy`, principal stresses
//! `s1,s2`, `sin_phi`, `sin_phi_walls`, `packing_fraction`, `z`, `z_with_walls`, `zc`,
//! `rattler_fraction`, `mobilization` (empty when μ = 0), the contact-kind fractions
//! `kind_point,kind_side_to_side,kind_simple,kind_double,kind_triple`,
//! `kinetic_energy`, and the strains `eps_xx,eps_yy,eps_q,eps_v`. Numbers are written
//! in Rust's shortest round-trip form. The file is flushed and synced with each frame.
//! [`read_gauges`] reads it back.
//!
//! ## Replay, verify, resume, branch
//!
//! *Replay* ([`replay`]) drives a simulation through a session, handing each frame to
//! the caller once the simulation reaches it. *Verify* re-runs a session: from a fresh simulation of the manifest's scene (or, for
//! a branch, from its first frame), it applies each logged action at its step and, at
//! each logged frame, compares the simulation's `state_hash` with the recorded one; it
//! reports the number of frames checked and the first step where they differ.
//! *Resume* restores the state of a frame. Settings that are not part of the state
//! (method, knobs, η of the reference packing) come from actions, so resuming applies
//! every action logged before the frame, in order, then restores the frame's state.
//! *Branch* starts a new session from a frame of an old one: its log holds the old
//! actions before the frame, a copy of the frame, then the changes (actions at the
//! frame's step); its manifest names the parent.
//!
//! ## Recording a live run
//!
//! [`Recording`] records a [`crate::sim::Simulation`] as it runs (the explorer and
//! `grains run --record` use it): the first frame and gauge row at creation, each
//! accepted action at its step, a frame every [`RecordPolicy::frame_every`] steps
//! (default 500) and whenever a phase reaches its end, a gauge row every
//! [`RecordPolicy::gauges_every`] steps, and a last frame when it is finished.
//! Verification is bit-identical only for the same build, platform and worker thread
//! count as the recording (`platform` in the manifest); `grains replay --verify` sets
//! the thread count from the manifest and says what differs when a frame diverges.

mod gauges;
mod hash;
mod live;
pub mod log;
mod manifest;
mod reader;
mod recorder;
mod replay;
mod walk;

pub use gauges::{GaugeRow, GaugeTable, read_gauges};
pub use hash::{Fnv1a, state_hash};
pub use live::{RecordPolicy, Recording};
pub use log::{LogProblem, LogWarning, Record};
pub use manifest::{FORMAT_VERSION, Manifest, Parent, Platform};
pub use reader::{Entry, Frame, FrameInfo, SessionReader};
pub use recorder::{GAUGES_HEADER, Recorder};
pub use replay::{
    Divergence, Played, Replayable, VerifyReport, branch, replay, resume_from, verify,
};
pub use walk::{Visit, walk};

use std::path::PathBuf;

/// File name of the manifest inside a session folder.
pub const MANIFEST_FILE: &str = "manifest.json";
/// File name of the record log inside a session folder.
pub const LOG_FILE: &str = "log.bin";
/// File name of the gauge table inside a session folder.
pub const GAUGES_FILE: &str = "gauges.csv";

/// Why a session could not be written, read or replayed. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum SessionError {
    /// An operating-system error on a file.
    #[error("session file '{file}': cannot {action}: {source}")]
    Io {
        /// The file or folder.
        file: PathBuf,
        /// What was being done.
        action: FileAction,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// A new session's folder already holds files.
    #[error(
        "session folder '{0}' already exists and is not empty: choose another name or remove it"
    )]
    Exists(PathBuf),
    /// The session folder does not exist (or is not a folder).
    #[error("session folder '{0}' does not exist or is not a folder")]
    NoFolder(PathBuf),
    /// A file every session has is missing.
    #[error(
        "session file '{file}' is missing: a session folder holds {MANIFEST_FILE}, {LOG_FILE} and {GAUGES_FILE}"
    )]
    Missing {
        /// The file.
        file: PathBuf,
    },
    /// `gauges.csv` does not start with the header this program writes.
    #[error(
        "session gauges '{file}': the first line is not the gauges header this program writes (see the session format)"
    )]
    GaugesHeader {
        /// The file.
        file: PathBuf,
    },
    /// The manifest is not valid JSON, lacks a key or has a value of the wrong type.
    #[error("session manifest '{file}': {message}")]
    ManifestSyntax {
        /// The file.
        file: PathBuf,
        /// The parser's message, naming the key and the line.
        message: String,
    },
    /// The manifest's format version is not one this program reads.
    #[error(
        "session manifest '{file}': format_version = {found} is not supported: this program reads format_version {supported}"
    )]
    UnsupportedVersion {
        /// The file.
        file: PathBuf,
        /// The version found (as written).
        found: String,
        /// The version this program reads.
        supported: u32,
    },
    /// A manifest value outside what is allowed.
    #[error("session manifest '{file}': {key} = {value} is not allowed: {allowed}")]
    ManifestValue {
        /// The file.
        file: PathBuf,
        /// The key, dotted.
        key: String,
        /// The value found.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// A frame index past the frames the log holds.
    #[error("session log '{file}': no frame {index}: the log holds {count} complete frames")]
    NoFrame {
        /// The log file.
        file: PathBuf,
        /// The index asked for.
        index: usize,
        /// Frames available.
        count: usize,
    },
    /// A record that read fine when the session was opened no longer does.
    #[error("session log '{file}': {problem} (the file changed after it was opened?)")]
    Changed {
        /// The log file.
        file: PathBuf,
        /// What is wrong now.
        problem: LogProblem,
    },
    /// Encoding a record failed (a value serde cannot write).
    #[error("session log '{file}': cannot encode a record: {message}")]
    Encode {
        /// The log file.
        file: PathBuf,
        /// The encoder's message.
        message: String,
    },
    /// A record was given a step below the previous record's.
    #[error(
        "session log '{file}': cannot record step {step} after step {previous}: steps never decrease"
    )]
    StepBackwards {
        /// The log file.
        file: PathBuf,
        /// The step given.
        step: u64,
        /// The previous record's step.
        previous: u64,
    },
    /// A record's step is behind the simulation during a replay.
    #[error(
        "session log '{file}': record at byte {offset} is for step {step} but the simulation is already at step {current}"
    )]
    OutOfOrder {
        /// The log file.
        file: PathBuf,
        /// Byte offset of the record.
        offset: u64,
        /// Its step.
        step: u64,
        /// The simulation's step.
        current: u64,
    },
    /// The simulation refused a logged action during a replay.
    #[error(
        "session log '{file}': action at step {step} (byte {offset}) failed on replay: {reason}"
    )]
    Replay {
        /// The log file.
        file: PathBuf,
        /// Byte offset of the record.
        offset: u64,
        /// Its step.
        step: u64,
        /// The simulation's message.
        reason: String,
    },
    /// A step went wrong while re-simulating (it did not advance the step count).
    #[error("replaying session log '{file}': {source}")]
    Step {
        /// The log file.
        file: PathBuf,
        /// What went wrong.
        #[source]
        source: crate::sim::run::StepError,
    },
}

impl SessionError {
    /// True when the session read (or the folder asked for) is at fault: a missing or
    /// invalid file, a log the simulation cannot follow, a folder that already holds
    /// a session. False when writing failed.
    pub fn is_bad_input(&self) -> bool {
        match self {
            SessionError::Io { action, .. } => action.is_read(),
            SessionError::Encode { .. } | SessionError::StepBackwards { .. } => false,
            _ => true,
        }
    }
}

/// What was being done to a file when the operating system refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FileAction {
    /// Creating a file.
    Create,
    /// Creating a folder.
    CreateFolder,
    /// Writing.
    Write,
    /// Syncing a file to disk.
    Sync,
    /// Opening a folder to sync it.
    OpenFolder,
    /// Syncing a folder.
    SyncFolder,
    /// Renaming the temporary manifest over the manifest.
    Rename,
    /// Reading a file.
    Read,
    /// Opening a file to read it.
    Open,
    /// Seeking in a file being read.
    SeekIn,
}

impl FileAction {
    /// What was being done, as a verb for messages ("cannot …").
    pub fn text(self) -> &'static str {
        match self {
            FileAction::Create => "create",
            FileAction::CreateFolder => "create folder",
            FileAction::Write => "write",
            FileAction::Sync => "sync",
            FileAction::OpenFolder => "open folder",
            FileAction::SyncFolder => "sync folder",
            FileAction::Rename => "rename the temporary manifest to",
            FileAction::Read => "read",
            FileAction::Open => "open",
            FileAction::SeekIn => "seek in",
        }
    }

    /// True for reading a session (rather than writing one).
    pub fn is_read(self) -> bool {
        matches!(
            self,
            FileAction::Read | FileAction::Open | FileAction::SeekIn
        )
    }
}

impl std::fmt::Display for FileAction {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.text())
    }
}

/// Builds an [`SessionError::Io`] for `file`.
fn io_err(
    file: &std::path::Path,
    action: FileAction,
) -> impl FnOnce(std::io::Error) -> SessionError {
    let file = file.to_path_buf();
    move |source| SessionError::Io {
        file,
        action,
        source,
    }
}

/// Syncs a folder so that a rename or a new file in it survives a crash. On systems
/// where folders cannot be opened for syncing this does nothing.
fn sync_dir(dir: &std::path::Path) -> Result<(), SessionError> {
    #[cfg(unix)]
    {
        let d = std::fs::File::open(dir).map_err(io_err(dir, FileAction::OpenFolder))?;
        d.sync_all().map_err(io_err(dir, FileAction::SyncFolder))?;
    }
    #[cfg(not(unix))]
    let _ = dir;
    Ok(())
}

/// A folder for a new session of the scene `scene` under `root`:
/// `<root>/<scene>-<YYYYMMDD>-<hhmmss>` (UTC, now), with `-2`, `-3`… appended if that
/// folder already exists. The scene name is kept to letters, digits, `-` and `_`.
pub fn new_session_dir(root: &std::path::Path, scene: &str) -> PathBuf {
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    let stamp: String = manifest::utc_string(now)
        .chars()
        .filter(|c| c.is_ascii_digit() || *c == 'T')
        .map(|c| if c == 'T' { '-' } else { c })
        .collect();
    let name: String = scene
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    let base = format!(
        "{}-{stamp}",
        if name.is_empty() { "session" } else { &name }
    );
    let mut dir = root.join(&base);
    let mut k = 2;
    while dir.exists() {
        dir = root.join(format!("{base}-{k}"));
        k += 1;
    }
    dir
}
