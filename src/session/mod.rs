//! Sessions: recording a run to a folder (crash-safe), reading it back (validated), and
//! replaying, verifying, resuming and branching it.
//!
//! What it does: writes and reads the session format; computes the deterministic
//! [`state_hash`] of a state; drives any simulation that implements [`Replayable`]
//! through a recorded log ([`replay`], [`verify`], [`resume_from`], [`branch`]).
//! What it does not do: it runs no physics and knows no concrete simulation type (the
//! simulation implements [`Replayable`]); it computes no gauges (it stores the rows it
//! is given); it prints nothing (a torn log is reported as a [`LogWarning`] value for
//! the caller to show).
//!
//! The session format (version 1: `manifest.json`, `log.bin`, `gauges.csv`) and what
//! replay, verify, resume and branch promise are specified at [`FORMAT_VERSION`].
//! Everything that reads a log in order goes through one [`walk`] over its entries.

mod gauges;
mod hash;
mod legacy;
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
        /// The versions this program reads (e.g. "1 or 2").
        supported: String,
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
    /// A branch's change was refused (nothing was written).
    #[error("the branch's change {change} was refused: {reason} (no branch folder was made)")]
    BadChange {
        /// The change, as logged.
        change: String,
        /// The simulation's message.
        reason: String,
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
