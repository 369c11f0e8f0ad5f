//! Reading a session: the validated manifest and an index of the log's good records.
//!
//! Opening checks every record (magic, CRC, decoding, frame consistency) and keeps an
//! index — actions in full, frames by offset and hash — so a long session does not
//! sit in memory; [`SessionReader::frame`] decodes one frame when asked.

use super::log::{Record, read_record_in, scan_with_in};
use super::{FileAction, LOG_FILE, LogWarning, Manifest, SessionError, io_err};
use crate::contact::ContactSet;
use crate::sim::{Action, ActivePhase};
use crate::world::World;
use std::io::{BufReader, Seek, SeekFrom};
use std::path::{Path, PathBuf};

/// Where a frame is in the log.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FrameInfo {
    /// Index among the log's frames (0 = first).
    pub index: usize,
    /// Steps done.
    pub step: u64,
    /// Its recorded state hash.
    pub state_hash: u64,
    /// Byte offset of its record in the log.
    pub offset: u64,
}

/// One good record of the log, in order.
#[derive(Clone, Debug, PartialEq)]
pub enum Entry {
    /// An action applied when the simulation had done `step` steps.
    Action {
        /// Steps done.
        step: u64,
        /// The action.
        action: Action,
        /// Byte offset of its record.
        offset: u64,
    },
    /// A frame (decode it with [`SessionReader::frame`]).
    Frame(FrameInfo),
}

impl Entry {
    /// The record's step.
    pub fn step(&self) -> u64 {
        match self {
            Entry::Action { step, .. } => *step,
            Entry::Frame(f) => f.step,
        }
    }

    /// The record's byte offset.
    pub fn offset(&self) -> u64 {
        match self {
            Entry::Action { offset, .. } => *offset,
            Entry::Frame(f) => f.offset,
        }
    }
}

/// A decoded frame: the full exact state after `step` steps.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// Steps done.
    pub step: u64,
    /// Recorded state hash (checked against the state when read).
    pub state_hash: u64,
    /// The world.
    pub world: World,
    /// The contact set with its persistent state.
    pub contacts: ContactSet,
    /// The phase in progress, if any.
    pub phase: Option<ActivePhase>,
}

/// An opened session: its manifest and the index of its log.
#[derive(Debug)]
pub struct SessionReader {
    dir: PathBuf,
    log_path: PathBuf,
    manifest: Manifest,
    entries: Vec<Entry>,
    frames: Vec<FrameInfo>,
    /// Index in `entries` of each frame.
    frame_entries: Vec<usize>,
    good_len: u64,
    warning: Option<LogWarning>,
}

impl SessionReader {
    /// Opens the session in `dir`: validates the manifest, then reads the log up to its
    /// first bad record (see [`SessionReader::warning`]). Errors name the file: a
    /// missing folder, manifest or log, an invalid manifest, an unreadable file.
    pub fn open(dir: &Path) -> Result<SessionReader, SessionError> {
        if !dir.is_dir() {
            return Err(SessionError::NoFolder(dir.to_path_buf()));
        }
        let manifest = Manifest::read(dir)?;
        let log_path = dir.join(LOG_FILE);
        let file = match std::fs::File::open(&log_path) {
            Ok(f) => f,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                return Err(SessionError::Missing { file: log_path });
            }
            Err(e) => return Err(io_err(&log_path, FileAction::Open)(e)),
        };
        let mut r = BufReader::with_capacity(1 << 16, file);
        let mut frame_count = 0;
        let format = manifest.format_version;
        let scan = scan_with_in(&mut r, &log_path, format, |offset, rec| {
            Some(match rec {
                Record::Action { step, action } => Entry::Action {
                    step,
                    action,
                    offset,
                },
                Record::Frame {
                    step, state_hash, ..
                } => {
                    frame_count += 1;
                    Entry::Frame(FrameInfo {
                        index: frame_count - 1,
                        step,
                        state_hash,
                        offset,
                    })
                }
            })
        });
        let entries: Vec<Entry> = scan.records.into_iter().map(|(_, e)| e).collect();
        let (frame_entries, frames) = entries
            .iter()
            .enumerate()
            .filter_map(|(i, e)| match e {
                Entry::Frame(f) => Some((i, *f)),
                Entry::Action { .. } => None,
            })
            .unzip();
        Ok(SessionReader {
            dir: dir.to_path_buf(),
            log_path,
            manifest,
            entries,
            frames,
            frame_entries,
            good_len: scan.good_len,
            warning: scan.warning,
        })
    }

    /// The session folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The log file's path.
    pub fn log_path(&self) -> &Path {
        &self.log_path
    }

    /// The validated manifest.
    pub fn manifest(&self) -> &Manifest {
        &self.manifest
    }

    /// The good records, in log order.
    pub fn entries(&self) -> &[Entry] {
        &self.entries
    }

    /// The good frames, in log order.
    pub fn frames(&self) -> &[FrameInfo] {
        &self.frames
    }

    /// Position in [`SessionReader::entries`] of frame `index` (the number of entries
    /// if there is no such frame).
    pub fn frame_position(&self, index: usize) -> usize {
        self.frame_entries
            .get(index)
            .copied()
            .unwrap_or(self.entries.len())
    }

    /// The step of the last good record (0 for an empty log).
    pub fn last_step(&self) -> u64 {
        self.entries.last().map_or(0, Entry::step)
    }

    /// The logged actions with their steps, in log order.
    pub fn actions(&self) -> impl Iterator<Item = (u64, &Action)> {
        self.entries.iter().filter_map(|e| match e {
            Entry::Action { step, action, .. } => Some((*step, action)),
            Entry::Frame(_) => None,
        })
    }

    /// Bytes of the log that hold good records.
    pub fn good_len(&self) -> u64 {
        self.good_len
    }

    /// Set if the log has a torn or corrupt record: where and why reading stopped.
    /// Everything before it is available; the caller should show the warning.
    pub fn warning(&self) -> Option<&LogWarning> {
        self.warning.as_ref()
    }

    /// Decodes frame `index` (0 = first) from the log.
    pub fn frame(&self, index: usize) -> Result<Frame, SessionError> {
        let info = self.frames.get(index).ok_or(SessionError::NoFrame {
            file: self.log_path.clone(),
            index,
            count: self.frames.len(),
        })?;
        let changed = |problem| SessionError::Changed {
            file: self.log_path.clone(),
            problem,
        };
        let mut f = std::fs::File::open(&self.log_path)
            .map_err(io_err(&self.log_path, FileAction::Open))?;
        f.seek(SeekFrom::Start(info.offset))
            .map_err(io_err(&self.log_path, FileAction::SeekIn))?;
        let mut r = BufReader::with_capacity(1 << 16, f);
        match read_record_in(&mut r, self.manifest.format_version).map_err(changed)? {
            Some((
                Record::Frame {
                    step,
                    state_hash,
                    world,
                    contacts,
                    phase,
                },
                _,
            )) if step == info.step && state_hash == info.state_hash => Ok(Frame {
                step,
                state_hash,
                world,
                contacts,
                phase,
            }),
            _ => Err(changed(super::LogProblem::Invalid(format!(
                "no frame {index} (step {}) at byte {}",
                info.step, info.offset
            )))),
        }
    }

    /// The last good frame, if any.
    pub fn last_frame(&self) -> Result<Option<Frame>, SessionError> {
        match self.frames.len() {
            0 => Ok(None),
            n => self.frame(n - 1).map(Some),
        }
    }
}
