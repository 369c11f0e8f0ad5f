//! `manifest.json`: what a session is (scene, seed, method, platform, parent), written
//! atomically and validated when read.

use super::{FileAction, MANIFEST_FILE, SessionError, io_err, sync_dir};
use crate::scene::{Method, Scene};
use crate::sim::Action;
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::Path;

/// The session format version this program writes and reads.
///
/// # Session format (version 2; version 1 is read too)
///
/// A session is a folder, e.g. `sessions/<name>/`, holding three files.
///
/// ## `manifest.json`
///
/// A JSON object, written once when the session is created (to `manifest.json.tmp`,
/// synced, renamed over `manifest.json`, then the folder synced, so a crash leaves
/// either no manifest or a complete one). Keys, all required except `parent`:
///
/// | key | meaning |
/// |---|---|
/// | `format_version` | integer, the session format version: `2` (`1` before phases carried `max_time`, still read). Readers refuse others. |
/// | `program_version` | the version of the program that recorded it, e.g. `"0.1.0"` |
/// | `scene` | the full validated scene (family, η, N, seed, method, pressure, phases…) |
/// | `seed` | the scene's seed (must equal `scene.seed`) |
/// | `method` | the method and its parameters at the start of the session |
/// | `platform` | `{ "os", "arch", "threads" }`: determinism is promised for the same build and thread count only |
/// | `created_unix` | creation time, seconds since 1970-01-01 UTC |
/// | `created_utc` | the same, as `YYYY-MM-DDThh:mm:ssZ` |
/// | `parent` | for a branch: `{ "session", "frame_index", "step", "state_hash", "changes" }`, the folder it came from, the frame it starts from and the actions applied there; `null` for a root session |
///
/// Floats are written so that they read back bit for bit.
///
/// ## `log.bin`
///
/// An append-only sequence of records, nothing before the first one. Each record is
///
/// ```text
/// offset  size  field
/// 0       4     magic   u32 little-endian = 0x4C53_5247 (the bytes "GRSL")
/// 4       4     len     u32 little-endian, length of the payload in bytes (≤ 256 MiB)
/// 8       4     crc32   u32 little-endian, CRC-32 (IEEE) of the payload bytes
/// 12      len   payload raw DEFLATE stream of the postcard encoding of one record
/// ```
///
/// Each payload is compressed on its own, so any record can be read from its offset.
/// A record (postcard: a varint variant index, then the fields in order; integers as
/// varints, `f64` as its 8 little-endian bytes, so values are exact) is one of
///
/// * `0 = Action { step: u64, action: Action }`: a user action applied when the
///   simulation had done `step` steps, before the next step;
/// * `1 = Frame { step: u64, state_hash: u64, world: World, contacts: ContactSet,
///   phase: Option<ActivePhase> }`: the full exact state after `step` steps, including
///   contact history (warm-start impulses, tangential springs) and the RNG state.
///
/// Records are in the order things happened; their steps never decrease. Each record
/// is appended with one write, and the log is synced to disk (`sync_data`) after every
/// frame, so after a crash (or `kill -9`) it reads up to at least the last complete
/// frame; actions written after that frame survive a killed process but may be lost
/// if the machine itself stops. A reader stops at the first record
/// that is torn (shorter than its header says), has a wrong magic or CRC, does not
/// decode, or whose frame does not match its own `state_hash`; it keeps everything
/// before it and reports a warning naming the file and the byte offset.
///
/// `state_hash` is 64-bit FNV-1a over the postcard bytes of `(world, contacts)`: a fixed
/// order, no hash-map iteration, every `f64` bit counted. It is stable for one build of
/// the program; compare hashes only between runs of the same version.
///
/// ## `gauges.csv`
///
/// Comma-separated, a header line then one line per sample: `step`, `time`, the contact
/// stress `sigma_xx,sigma_xy,sigma_yx,sigma_yy`, the wall stress
/// `sigma_xx_walls,sigma_yy_walls`, principal stresses `sigma1,sigma2` (the names of
/// `metrics.csv`; sessions recorded before used `sxx…`, `wall_sxx…`, `s1,s2`, still
/// read), `sin_phi`, `sin_phi_walls`, `packing_fraction`, `z`, `z_with_walls`, `zc`,
/// `rattler_fraction`, `mobilization` (empty when μ = 0), the contact-kind fractions
/// `kind_point,kind_side_to_side,kind_simple,kind_double,kind_triple`,
/// `kinetic_energy`, and the strains `eps_xx,eps_yy,eps_q,eps_v`. Numbers are written
/// in Rust's shortest round-trip form. The file is flushed and synced with each frame.
/// [`read_gauges`](super::read_gauges) reads it back.
///
/// ## Replay, verify, resume, branch
///
/// *Replay* ([`replay`](super::replay)) drives a simulation through a session, handing each frame to
/// the caller once the simulation reaches it. *Verify* re-runs a session: from a fresh simulation of the manifest's scene (or, for
/// a branch, from its first frame), it applies each logged action at its step and, at
/// each logged frame, compares the simulation's `state_hash` with the recorded one; it
/// reports the number of frames checked and the first step where they differ.
/// *Resume* restores the state of a frame. Settings that are not part of the state
/// (method, knobs, η of the reference packing) come from actions, so resuming applies
/// every action logged before the frame, in order, then restores the frame's state.
/// *Branch* starts a new session from a frame of an old one: its log holds the old
/// actions before the frame, a copy of the frame, then the changes (actions at the
/// frame's step); its manifest names the parent.
///
/// ## Recording a live run
///
/// [`Recording`](super::Recording) records a [`crate::sim::Simulation`] as it runs (the explorer and
/// `grains run --record` use it): the first frame and gauge row at creation, each
/// accepted action at its step, a frame every [`RecordPolicy::frame_every`](super::RecordPolicy::frame_every) steps
/// (default 500) and whenever a phase reaches its end, a gauge row every
/// [`RecordPolicy::gauges_every`](super::RecordPolicy::gauges_every) steps, and a last frame when it is finished.
/// Verification is bit-identical only for the same build, platform and worker thread
/// count as the recording (`platform` in the manifest); `grains replay --verify` sets
/// the thread count from the manifest and says what differs when a frame diverges.
pub const FORMAT_VERSION: u32 = 2;

/// The session formats this program reads: 1 (before phases carried a cap on their
/// duration, read through `legacy`) and the current one.
pub const READABLE_VERSIONS: [u32; 2] = [1, FORMAT_VERSION];

/// Where a session was recorded: determinism is promised for the same build and the
/// same thread count.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Platform {
    /// Operating system (`std::env::consts::OS`, e.g. "linux").
    pub os: String,
    /// CPU architecture (`std::env::consts::ARCH`, e.g. "x86_64").
    pub arch: String,
    /// Worker threads the simulation used.
    pub threads: usize,
}

impl Platform {
    /// This machine, with the simulation running on `threads` threads.
    pub fn current(threads: usize) -> Platform {
        Platform {
            os: std::env::consts::OS.to_string(),
            arch: std::env::consts::ARCH.to_string(),
            threads,
        }
    }
}

/// The session a branch was made from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Parent {
    /// The parent session's folder, as given when branching.
    pub session: String,
    /// Index of the parent's frame the branch starts from.
    pub frame_index: usize,
    /// That frame's step.
    pub step: u64,
    /// That frame's state hash.
    pub state_hash: u64,
    /// The actions applied at the branch point (the changed parameters).
    pub changes: Vec<Action>,
}

/// The contents of `manifest.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// Session format version ([`FORMAT_VERSION`]).
    pub format_version: u32,
    /// Version of the program that recorded the session.
    pub program_version: String,
    /// The full validated scene.
    pub scene: Scene,
    /// The scene's seed (equal to `scene.seed`, repeated for people reading the file).
    pub seed: u64,
    /// The method and its parameters at the start of the session; later changes are
    /// actions in the log.
    pub method: Method,
    /// Where it was recorded.
    pub platform: Platform,
    /// Creation time, seconds since 1970-01-01 UTC.
    pub created_unix: u64,
    /// Creation time as `YYYY-MM-DDThh:mm:ssZ`.
    pub created_utc: String,
    /// For a branch, where it came from; `None` for a root session.
    #[serde(default)]
    pub parent: Option<Parent>,
}

impl Manifest {
    /// The manifest of a new root session of `scene`, created now, by this program,
    /// with the simulation on `threads` threads.
    pub fn new(scene: &Scene, threads: usize) -> Manifest {
        let now = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_secs())
            .unwrap_or(0);
        Manifest {
            format_version: FORMAT_VERSION,
            program_version: env!("CARGO_PKG_VERSION").to_string(),
            scene: scene.clone(),
            seed: scene.seed,
            method: scene.method,
            platform: Platform::current(threads),
            created_unix: now,
            created_utc: utc_string(now),
            parent: None,
        }
    }

    /// The manifest as pretty JSON (floats exact), ending with a newline.
    pub fn to_json(&self) -> String {
        // Plain data with finite floats (the scene is validated): serde_json cannot fail.
        let mut s = serde_json::to_string_pretty(self).unwrap_or_default();
        s.push('\n');
        s
    }

    /// Parses and validates manifest text; `file` names it in errors. Checks the format
    /// version first (so a newer file says so rather than listing keys it lacks), then
    /// every key and type, then the values.
    pub fn from_json(text: &str, file: &Path) -> Result<Manifest, SessionError> {
        let syntax = |message: String| SessionError::ManifestSyntax {
            file: file.to_path_buf(),
            message,
        };
        let value: serde_json::Value =
            serde_json::from_str(text).map_err(|e| syntax(describe(&e, text)))?;
        let Some(object) = value.as_object() else {
            return Err(syntax(format!(
                "must be a JSON object, found {}",
                kind_of(&value)
            )));
        };
        match object.get("format_version") {
            None => return Err(syntax("missing key `format_version`".into())),
            Some(v)
                if v.as_u64()
                    .is_some_and(|v| READABLE_VERSIONS.contains(&(v as u32))) => {}
            Some(v) if v.is_u64() || v.is_i64() => {
                return Err(SessionError::UnsupportedVersion {
                    file: file.to_path_buf(),
                    found: v.to_string(),
                    supported: READABLE_VERSIONS
                        .iter()
                        .map(|v| v.to_string())
                        .collect::<Vec<_>>()
                        .join(" or "),
                });
            }
            Some(v) => {
                return Err(syntax(format!(
                    "key `format_version` must be an integer, found {} {v}",
                    kind_of(v)
                )));
            }
        }
        let m: Manifest = serde_json::from_str(text).map_err(|e| syntax(describe(&e, text)))?;
        let bad = |key: &str, value: String, allowed: &str| SessionError::ManifestValue {
            file: file.to_path_buf(),
            key: key.to_string(),
            value,
            allowed: allowed.to_string(),
        };
        if m.program_version.trim().is_empty() {
            return Err(bad("program_version", "\"\"".into(), "a non-empty version"));
        }
        if m.seed != m.scene.seed {
            return Err(bad(
                "seed",
                m.seed.to_string(),
                &format!("the scene's seed, scene.seed = {}", m.scene.seed),
            ));
        }
        if m.platform.threads == 0 {
            return Err(bad("platform.threads", "0".into(), "1 or more"));
        }
        if m.scene.n == 0 {
            return Err(bad("scene.n", "0".into(), "1 or more particles"));
        }
        Ok(m)
    }

    /// Reads and validates `dir/manifest.json`.
    pub fn read(dir: &Path) -> Result<Manifest, SessionError> {
        let file = dir.join(MANIFEST_FILE);
        let text = match std::fs::read_to_string(&file) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                return Err(SessionError::Missing { file });
            }
            Err(e) => return Err(io_err(&file, FileAction::Read)(e)),
        };
        Manifest::from_json(&text, &file)
    }

    /// Writes `dir/manifest.json` crash-safely: to a temporary file, synced, renamed
    /// over the manifest, then the folder synced.
    pub fn write(&self, dir: &Path) -> Result<(), SessionError> {
        let file = dir.join(MANIFEST_FILE);
        let tmp = dir.join(format!("{MANIFEST_FILE}.tmp"));
        let mut f = std::fs::File::create(&tmp).map_err(io_err(&tmp, FileAction::Create))?;
        f.write_all(self.to_json().as_bytes())
            .map_err(io_err(&tmp, FileAction::Write))?;
        f.sync_all().map_err(io_err(&tmp, FileAction::Sync))?;
        drop(f);
        std::fs::rename(&tmp, &file).map_err(io_err(&file, FileAction::Rename))?;
        sync_dir(dir)
    }
}

/// A JSON value's kind, for messages.
fn kind_of(v: &serde_json::Value) -> &'static str {
    match v {
        serde_json::Value::Null => "null",
        serde_json::Value::Bool(_) => "a boolean",
        serde_json::Value::Number(_) => "a number",
        serde_json::Value::String(_) => "a string",
        serde_json::Value::Array(_) => "an array",
        serde_json::Value::Object(_) => "an object",
    }
}

/// serde_json's message, plus the key at the error's position when it can be found
/// (serde_json names a missing key but not the key of a value of the wrong type).
fn describe(e: &serde_json::Error, text: &str) -> String {
    let msg = e.to_string();
    if e.is_data()
        && !msg.starts_with("missing field")
        && let Some(key) = key_at(text, e.line(), e.column())
    {
        return format!("key `{key}`: {msg}");
    }
    msg
}

/// The last `"key":` on `line` (1-based) before `column` (1-based), if any.
fn key_at(text: &str, line: usize, column: usize) -> Option<String> {
    let l = text.lines().nth(line.checked_sub(1)?)?;
    let end = l.char_indices().nth(column).map_or(l.len(), |(i, _)| i);
    let prefix = &l[..end];
    let colon = prefix.rfind("\":")?;
    let open = prefix[..colon].rfind('"')?;
    Some(prefix[open + 1..colon].to_string())
}

/// `YYYY-MM-DDThh:mm:ssZ` for seconds since the Unix epoch (proleptic Gregorian).
pub(crate) fn utc_string(secs: u64) -> String {
    let days = (secs / 86_400) as i64;
    let rem = secs % 86_400;
    // Days to civil date (H. Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn utc_dates() {
        assert_eq!(utc_string(0), "1970-01-01T00:00:00Z");
        assert_eq!(utc_string(951_782_400), "2000-02-29T00:00:00Z");
        assert_eq!(utc_string(1_700_000_000), "2023-11-14T22:13:20Z");
    }

    #[test]
    fn key_of_a_bad_value() {
        let text = "{\n  \"a\": 1,\n  \"seed\": \"x\"\n}";
        assert_eq!(key_at(text, 3, 13).as_deref(), Some("seed"));
    }

    #[test]
    fn manifest_round_trips_exactly() {
        let scene = Scene::builtin("demo").unwrap();
        let m = Manifest::new(&scene, 1);
        let back = Manifest::from_json(&m.to_json(), Path::new("m.json")).unwrap();
        assert_eq!(back, m);
    }
}
