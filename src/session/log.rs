//! The record log (`log.bin`): framing, encoding and a scanner that never panics.
//!
//! A record is `[magic u32][len u32][crc32 u32][payload]` (little-endian), the payload
//! being the raw-DEFLATE-compressed postcard encoding of a [`Record`]. `encode` builds
//! the bytes of one record; [`scan`] walks a log from any reader, checking every record,
//! and stops at the first bad one with a [`LogWarning`]. Nothing here touches the file
//! system: the recorder and the session reader do.

use super::hash::state_hash;
use crate::contact::ContactSet;
use crate::sim::{Action, ActivePhase};
use crate::world::{World, is_wall};
use serde::{Deserialize, Serialize};
use std::io::Read;
use std::path::{Path, PathBuf};

/// First four bytes of every record: "GRSL" read as a little-endian u32.
pub const MAGIC: u32 = u32::from_le_bytes(*b"GRSL");
/// Bytes of a record header (magic, len, crc32).
pub const HEADER_LEN: usize = 12;
/// Largest payload a record may have (compressed bytes): 256 MiB. A larger `len` is
/// corruption, and refusing it keeps a bad header from asking for a huge buffer.
pub const MAX_PAYLOAD: u32 = 256 << 20;
/// Largest decompressed record: 1 GiB (a world of several million bodies).
pub const MAX_DECODED: u64 = 1 << 30;

/// One record of the log (owned, as read back).
// A frame is much larger than an action; records are handled one at a time (the
// reader keeps an index, not records), so boxing the world would only add a copy.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Record {
    /// A user action applied when the simulation had done `step` steps.
    Action {
        /// Steps done when it was applied.
        step: u64,
        /// The action.
        action: Action,
    },
    /// The full exact state after `step` steps.
    Frame {
        /// Steps done.
        step: u64,
        /// [`state_hash`] of `world` and `contacts`.
        state_hash: u64,
        /// The world.
        world: World,
        /// The contact set with its persistent state.
        contacts: ContactSet,
        /// The phase in progress, if any.
        phase: Option<ActivePhase>,
    },
}

impl Record {
    /// The record's step.
    pub fn step(&self) -> u64 {
        match self {
            Record::Action { step, .. } | Record::Frame { step, .. } => *step,
        }
    }
}

/// A record borrowed for writing; encodes to exactly the bytes of the matching
/// [`Record`] (serde writes a reference as the value it points to).
#[derive(Serialize)]
pub(crate) enum RecordRef<'a> {
    Action {
        step: u64,
        action: &'a Action,
    },
    Frame {
        step: u64,
        state_hash: u64,
        world: &'a World,
        contacts: &'a ContactSet,
        phase: Option<&'a ActivePhase>,
    },
}

/// The bytes of one record (header and compressed payload).
pub(crate) fn encode(record: &RecordRef<'_>) -> Result<Vec<u8>, String> {
    use flate2::{Compression, write::DeflateEncoder};
    use std::io::Write;
    let raw = postcard::to_stdvec(record).map_err(|e| e.to_string())?;
    // (choice) Fast compression: raw f64 state barely compresses, so a higher level
    // costs time for little gain; the zero-heavy parts (fresh contacts, fixed walls,
    // small varints) shrink well at level 1 too.
    let mut out = Vec::with_capacity(HEADER_LEN + raw.len() / 2);
    out.extend_from_slice(&[0u8; HEADER_LEN]);
    let mut enc = DeflateEncoder::new(out, Compression::fast());
    enc.write_all(&raw).map_err(|e| e.to_string())?;
    let mut out = enc.finish().map_err(|e| e.to_string())?;
    let len = out.len() - HEADER_LEN;
    if len > MAX_PAYLOAD as usize {
        return Err(format!(
            "record payload of {len} bytes exceeds the {MAX_PAYLOAD}-byte limit"
        ));
    }
    let crc = crc32fast::hash(&out[HEADER_LEN..]);
    out[0..4].copy_from_slice(&MAGIC.to_le_bytes());
    out[4..8].copy_from_slice(&(len as u32).to_le_bytes());
    out[8..12].copy_from_slice(&crc.to_le_bytes());
    Ok(out)
}

/// What is wrong with the record where a scan stopped.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum LogProblem {
    /// The file ends inside the record's header.
    #[error("torn record header: {available} of {HEADER_LEN} bytes")]
    TornHeader {
        /// Bytes present.
        available: usize,
    },
    /// The file ends inside the record's payload.
    #[error("torn record: payload of {expected} bytes, only {available} present")]
    TornPayload {
        /// Bytes announced.
        expected: u32,
        /// Bytes present.
        available: u64,
    },
    /// The first four bytes are not the record magic.
    #[error("bad record magic 0x{found:08x} (expected 0x{MAGIC:08x})")]
    BadMagic {
        /// What was found.
        found: u32,
    },
    /// The announced length is larger than any record may be.
    #[error("record length {len} exceeds the {MAX_PAYLOAD}-byte limit")]
    TooLong {
        /// The length found.
        len: u32,
    },
    /// The payload's CRC does not match.
    #[error("CRC mismatch: header says 0x{expected:08x}, payload gives 0x{found:08x}")]
    BadCrc {
        /// CRC in the header.
        expected: u32,
        /// CRC of the payload read.
        found: u32,
    },
    /// The payload does not decompress or decode into a record.
    #[error("record does not decode: {0}")]
    Decode(String),
    /// The record decodes but is not a consistent state.
    #[error("inconsistent record: {0}")]
    Invalid(String),
    /// The record's step is below the previous record's.
    #[error("record step {step} is below the previous record's step {previous}")]
    StepBackwards {
        /// This record's step.
        step: u64,
        /// The previous record's step.
        previous: u64,
    },
    /// Reading failed (an operating-system error).
    #[error("read error: {0}")]
    Io(String),
}

/// Where and why a log scan stopped before the end of the file. The records before
/// `offset` are all good and were kept.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error(
    "WARNING: session log '{}': stopped at byte {offset} after {records_read} good records: {problem}; ignoring the rest of the file",
    file.display()
)]
pub struct LogWarning {
    /// The log file.
    pub file: PathBuf,
    /// Byte offset of the bad record.
    pub offset: u64,
    /// Records read before it.
    pub records_read: usize,
    /// What is wrong.
    pub problem: LogProblem,
}

/// [`read_record_in`] for a log of the current format.
pub fn read_record<R: Read>(r: &mut R) -> Result<Option<(Record, u64)>, LogProblem> {
    read_record_in(r, super::FORMAT_VERSION)
}

/// Reads one record at the reader's position: the record and its total length in
/// bytes, or `Ok(None)` at a clean end of file.
pub fn read_record_in<R: Read>(
    r: &mut R,
    format: u32,
) -> Result<Option<(Record, u64)>, LogProblem> {
    let mut header = [0u8; HEADER_LEN];
    let got = read_full(r, &mut header)?;
    if got == 0 {
        return Ok(None);
    }
    if got < HEADER_LEN {
        return Err(LogProblem::TornHeader { available: got });
    }
    let word =
        |i: usize| u32::from_le_bytes([header[i], header[i + 1], header[i + 2], header[i + 3]]);
    let (magic, len, crc) = (word(0), word(4), word(8));
    if magic != MAGIC {
        return Err(LogProblem::BadMagic { found: magic });
    }
    if len > MAX_PAYLOAD {
        return Err(LogProblem::TooLong { len });
    }
    // Grows as bytes arrive: a torn record never allocates what its header claims.
    let mut payload = Vec::new();
    r.by_ref()
        .take(len as u64)
        .read_to_end(&mut payload)
        .map_err(|e| LogProblem::Io(e.to_string()))?;
    if payload.len() < len as usize {
        return Err(LogProblem::TornPayload {
            expected: len,
            available: payload.len() as u64,
        });
    }
    let found = crc32fast::hash(&payload);
    if found != crc {
        return Err(LogProblem::BadCrc {
            expected: crc,
            found,
        });
    }
    let record = decode_payload_in(&payload, format)?;
    Ok(Some((record, HEADER_LEN as u64 + len as u64)))
}

/// Decompresses and decodes a payload, then checks that the record is consistent
/// (a frame's arrays agree in length, its contacts name existing bodies, its hash is
/// its state's). Never panics, whatever the bytes.
pub fn decode_payload(payload: &[u8]) -> Result<Record, LogProblem> {
    decode_payload_in(payload, super::FORMAT_VERSION)
}

/// [`decode_payload`] for a log of session format `format` (1 or the current one).
pub fn decode_payload_in(payload: &[u8], format: u32) -> Result<Record, LogProblem> {
    let mut raw = Vec::new();
    flate2::read::DeflateDecoder::new(payload)
        .take(MAX_DECODED + 1)
        .read_to_end(&mut raw)
        .map_err(|e| LogProblem::Decode(format!("decompression: {e}")))?;
    if raw.len() as u64 > MAX_DECODED {
        return Err(LogProblem::Decode(format!(
            "decompresses to more than {MAX_DECODED} bytes"
        )));
    }
    decode_raw_in(&raw, format)
}

/// Decodes the postcard bytes of a record and checks it (see [`decode_payload`]).
pub fn decode_raw(raw: &[u8]) -> Result<Record, LogProblem> {
    decode_raw_in(raw, super::FORMAT_VERSION)
}

/// [`decode_raw`] for a log of session format `format`: format 1 is read with its own
/// layout (`legacy`) and converted.
pub fn decode_raw_in(raw: &[u8], format: u32) -> Result<Record, LogProblem> {
    let decode = |e: postcard::Error| LogProblem::Decode(e.to_string());
    let (record, rest): (Record, &[u8]) = if format == 1 {
        let (r, rest): (super::legacy::RecordV1, &[u8]) =
            postcard::take_from_bytes(raw).map_err(decode)?;
        (r.into(), rest)
    } else {
        postcard::take_from_bytes(raw).map_err(decode)?
    };
    if !rest.is_empty() {
        return Err(LogProblem::Decode(format!(
            "{} bytes left after the record",
            rest.len()
        )));
    }
    check(&record)?;
    Ok(record)
}

/// Consistency of a decoded record.
fn check(record: &Record) -> Result<(), LogProblem> {
    let Record::Frame {
        step,
        state_hash: h,
        world,
        contacts,
        ..
    } = record
    else {
        return Ok(());
    };
    let b = &world.bodies;
    let n = b.len();
    let lens = [
        b.position.len(),
        b.angle.len(),
        b.velocity.len(),
        b.spin.len(),
        b.mass.len(),
        b.inertia.len(),
    ];
    if lens.iter().any(|&l| l != n) {
        return Err(LogProblem::Invalid(format!(
            "body arrays of unequal lengths (shapes {n}, others {lens:?})"
        )));
    }
    if contacts.points.len() != contacts.state.len() {
        return Err(LogProblem::Invalid(format!(
            "{} contact points but {} point states",
            contacts.points.len(),
            contacts.state.len()
        )));
    }
    for (i, p) in contacts.points.iter().enumerate() {
        let bad = |id: u32| !is_wall(id) && id as usize >= n || id >= crate::world::WALL_BASE + 4;
        if bad(p.a) || bad(p.b) {
            return Err(LogProblem::Invalid(format!(
                "contact point {i} joins bodies {} and {} but there are {n} particles",
                p.a, p.b
            )));
        }
    }
    if world.step != *step {
        return Err(LogProblem::Invalid(format!(
            "frame for step {step} holds a world at step {}",
            world.step
        )));
    }
    let actual = state_hash(world, contacts);
    if actual != *h {
        return Err(LogProblem::Invalid(format!(
            "state hash 0x{actual:016x} differs from the recorded 0x{h:016x}"
        )));
    }
    Ok(())
}

/// Reads until `buf` is full or the end of the file; returns the bytes read.
fn read_full<R: Read>(r: &mut R, buf: &mut [u8]) -> Result<usize, LogProblem> {
    let mut got = 0;
    while got < buf.len() {
        match r.read(&mut buf[got..]) {
            Ok(0) => break,
            Ok(k) => got += k,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(LogProblem::Io(e.to_string())),
        }
    }
    Ok(got)
}

/// What [`scan`] found: every good record (or what the caller kept of it) with its
/// byte offset, and the warning if it stopped before the end.
#[derive(Debug)]
pub struct Scan<T = Record> {
    /// `(offset, record)` of each good record, in file order.
    pub records: Vec<(u64, T)>,
    /// Byte length of the good prefix of the file.
    pub good_len: u64,
    /// Set if the scan stopped at a bad record.
    pub warning: Option<LogWarning>,
}

/// Walks a whole log, keeping good records; stops at the first bad one with a warning
/// naming `file` and the byte offset. Steps must never decrease. Never panics.
pub fn scan<R: Read>(mut r: R, file: &Path) -> Scan {
    scan_with(&mut r, file, |_, rec| Some(rec))
}

/// Like [`scan`] but hands each good record to `keep`, which returns what to store
/// (so a reader can index frames without holding every world in memory).
pub fn scan_with<R: Read, T>(
    r: &mut R,
    file: &Path,
    keep: impl FnMut(u64, Record) -> Option<T>,
) -> Scan<T> {
    scan_with_in(r, file, super::FORMAT_VERSION, keep)
}

/// [`scan_with`] for a log of session format `format`.
pub fn scan_with_in<R: Read, T>(
    r: &mut R,
    file: &Path,
    format: u32,
    mut keep: impl FnMut(u64, Record) -> Option<T>,
) -> Scan<T> {
    let mut out = Scan {
        records: Vec::new(),
        good_len: 0,
        warning: None,
    };
    let mut count = 0;
    let mut previous = 0u64;
    loop {
        let offset = out.good_len;
        let problem = match read_record_in(r, format) {
            Ok(None) => break,
            Ok(Some((rec, len))) => {
                let step = rec.step();
                if step < previous {
                    Some(LogProblem::StepBackwards { step, previous })
                } else {
                    previous = step;
                    count += 1;
                    out.good_len += len;
                    if let Some(t) = keep(offset, rec) {
                        out.records.push((offset, t));
                    }
                    None
                }
            }
            Err(p) => Some(p),
        };
        if let Some(problem) = problem {
            out.warning = Some(LogWarning {
                file: file.to_path_buf(),
                offset,
                records_read: count,
                problem,
            });
            break;
        }
    }
    out
}
