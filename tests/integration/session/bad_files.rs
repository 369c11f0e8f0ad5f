//! Bad session files: a flipped byte, a truncated or empty log, a wrong format version,
//! a manifest that is not JSON or lacks a key, missing files; and the reader fuzzed.

use super::*;

// ------------------------------------------------------------------ bad files

fn must_warn(dir: &Path, frames: usize) -> grains::session::LogWarning {
    let r = SessionReader::open(dir).unwrap();
    let w = r.warning().cloned().expect("a warning");
    let text = w.to_string();
    assert!(text.starts_with("WARNING"), "{text}");
    assert!(
        text.contains(&dir.join(LOG_FILE).display().to_string()),
        "{text}"
    );
    assert!(text.contains(&format!("byte {}", w.offset)), "{text}");
    assert_eq!(r.frames().len(), frames, "{text}");
    assert_eq!(r.good_len(), w.offset);
    w
}

#[test]
fn a_flipped_byte_stops_the_log_with_a_warning() {
    let dir = temp_dir("flip");
    record(&dir, 40, 5);
    let r = SessionReader::open(&dir).unwrap();
    let target = r.frames()[4];
    drop(r);
    let path = dir.join(LOG_FILE);
    let mut bytes = std::fs::read(&path).unwrap();
    bytes[target.offset as usize + 40] ^= 0x10;
    std::fs::write(&path, &bytes).unwrap();
    let w = must_warn(&dir, 4);
    assert_eq!(w.offset, target.offset);
    assert!(matches!(w.problem, LogProblem::BadCrc { .. }), "{w}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_truncated_log_reads_up_to_its_last_complete_record() {
    let dir = temp_dir("truncate");
    record(&dir, 40, 5);
    let path = dir.join(LOG_FILE);
    let len = std::fs::metadata(&path).unwrap().len();
    let f = std::fs::OpenOptions::new().write(true).open(&path).unwrap();
    f.set_len(len - 7).unwrap();
    drop(f);
    let w = must_warn(&dir, 8);
    assert!(matches!(w.problem, LogProblem::TornPayload { .. }), "{w}");
    // Cut inside a header too.
    let r = SessionReader::open(&dir).unwrap();
    let last = r.frames()[7].offset;
    drop(r);
    let f = std::fs::OpenOptions::new().write(true).open(&path).unwrap();
    f.set_len(last + 5).unwrap();
    drop(f);
    let w = must_warn(&dir, 7);
    assert_eq!(w.problem, LogProblem::TornHeader { available: 5 });
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_empty_log_is_a_session_without_records() {
    let dir = temp_dir("empty");
    Recorder::create(&dir, &Manifest::new(&scene(), 1))
        .unwrap()
        .finish()
        .unwrap();
    let r = SessionReader::open(&dir).unwrap();
    assert!(r.warning().is_none());
    assert!(r.entries().is_empty());
    assert!(r.last_frame().unwrap().is_none());
    let _ = std::fs::remove_dir_all(&dir);
}

/// Opens `dir` after `edit` changed its manifest text; returns the error's message,
/// which must name the manifest file.
fn manifest_error(name: &str, edit: impl Fn(&str) -> String) -> (SessionError, String) {
    let dir = temp_dir(name);
    record(&dir, 5, 5);
    let path = dir.join(MANIFEST_FILE);
    let text = std::fs::read_to_string(&path).unwrap();
    std::fs::write(&path, edit(&text)).unwrap();
    let e = SessionReader::open(&dir).unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains(&path.display().to_string()), "{msg}");
    let _ = std::fs::remove_dir_all(&dir);
    (e, msg)
}

#[test]
fn a_wrong_format_version_is_refused() {
    let (e, msg) = manifest_error("version", |t| {
        t.replace(
            &format!("\"format_version\": {}", grains::session::FORMAT_VERSION),
            "\"format_version\": 7",
        )
    });
    assert!(
        matches!(e, SessionError::UnsupportedVersion { .. }),
        "{msg}"
    );
    assert!(msg.contains("format_version = 7") && msg.contains("reads format_version 1 or 2"));
    let (_, msg) = manifest_error("version-type", |t| {
        t.replace(
            &format!("\"format_version\": {}", grains::session::FORMAT_VERSION),
            "\"format_version\": \"1\"",
        )
    });
    assert!(msg.contains("`format_version` must be an integer"), "{msg}");
}

#[test]
fn a_manifest_that_is_not_json_is_refused() {
    let (e, msg) = manifest_error("not-json", |t| {
        String::from_utf8_lossy(&t.as_bytes()[..t.len() / 2]).into_owned()
    });
    assert!(matches!(e, SessionError::ManifestSyntax { .. }), "{msg}");
    assert!(msg.contains("line"), "{msg}");
    let (_, msg) = manifest_error("not-object", |_| "[1, 2]".into());
    assert!(msg.contains("must be a JSON object"), "{msg}");
}

#[test]
fn a_manifest_missing_a_key_is_refused() {
    let (e, msg) = manifest_error("missing-key", |t| {
        t.lines()
            .filter(|l| !l.trim_start().starts_with("\"program_version\""))
            .collect::<Vec<_>>()
            .join("\n")
    });
    assert!(matches!(e, SessionError::ManifestSyntax { .. }), "{msg}");
    assert!(msg.contains("missing field `program_version`"), "{msg}");
}

#[test]
fn a_manifest_value_of_the_wrong_type_is_refused() {
    let (_, msg) = manifest_error("wrong-type", |t| {
        let seed = Manifest::new(&scene(), 1).seed;
        t.replacen(&format!("\"seed\": {seed}"), "\"seed\": \"one\"", 1)
    });
    assert!(
        msg.contains("key `seed`") && msg.contains("invalid type"),
        "{msg}"
    );
    let (e, msg) = manifest_error("wrong-seed", |t| {
        let seed = Manifest::new(&scene(), 1).seed;
        // The top-level seed (the last "seed" key in the file) no longer matches.
        let at = t.rfind(&format!("\"seed\": {seed}")).unwrap();
        format!(
            "{}\"seed\": 999{}",
            &t[..at],
            &t[at + 8 + seed.to_string().len()..]
        )
    });
    assert!(matches!(e, SessionError::ManifestValue { .. }), "{msg}");
    assert!(msg.contains("seed = 999"), "{msg}");
}

#[test]
fn missing_files_are_named() {
    let dir = temp_dir("missing");
    record(&dir, 5, 5);
    std::fs::remove_file(dir.join(LOG_FILE)).unwrap();
    let e = SessionReader::open(&dir).unwrap_err();
    assert!(matches!(e, SessionError::Missing { .. }));
    assert!(
        e.to_string()
            .contains(&dir.join(LOG_FILE).display().to_string()),
        "{e}"
    );
    std::fs::remove_file(dir.join(MANIFEST_FILE)).unwrap();
    let e = SessionReader::open(&dir).unwrap_err();
    assert!(
        e.to_string()
            .contains(&dir.join(MANIFEST_FILE).display().to_string()),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
    let e = SessionReader::open(&dir).unwrap_err();
    assert!(e.to_string().contains(&dir.display().to_string()), "{e}");
}

// ------------------------------------------------------------------ fuzzing

/// 100 000 random inputs to the log reader and the manifest parser: random bytes,
/// random payloads inside valid framing (so decompression and decoding see garbage),
/// mutations of a valid log (bit flips, truncations, insertions, deletions,
/// overwrites), mutated postcard records, and mutated manifests. Nothing may panic,
/// and records before a mutation must survive it.
#[test]
fn fuzz_the_reader_with_100k_inputs() {
    let dir = temp_dir("fuzz");
    record(&dir, 12, 3);
    let valid = std::fs::read(dir.join(LOG_FILE)).unwrap();
    let manifest = std::fs::read_to_string(dir.join(MANIFEST_FILE)).unwrap();
    let path = dir.join(LOG_FILE);
    let clean = log::scan(&valid[..], &path);
    assert!(clean.warning.is_none());
    let ends: Vec<u64> = clean
        .records
        .iter()
        .skip(1)
        .map(|(o, _)| *o)
        .chain([valid.len() as u64])
        .collect();
    let raw: Vec<Vec<u8>> = clean
        .records
        .iter()
        .map(|(_, r)| postcard::to_stdvec(r).unwrap())
        .collect();
    let _ = std::fs::remove_dir_all(&dir);

    let mut rng = rand_pcg::Pcg64::seed_from_u64(0x5e55_1095);
    let frame = |payload: &[u8]| {
        let mut v = Vec::with_capacity(12 + payload.len());
        v.extend_from_slice(&log::MAGIC.to_le_bytes());
        v.extend_from_slice(&(payload.len() as u32).to_le_bytes());
        v.extend_from_slice(&crc32fast::hash(payload).to_le_bytes());
        v.extend_from_slice(payload);
        v
    };
    let start = std::time::Instant::now();
    let mut cases = 0usize;
    let mut decoded_garbage = 0usize;
    let mut stopped = 0usize;
    while cases < 100_000 {
        let kind = cases % 10;
        cases += 1;
        match kind {
            // Random bytes, sometimes behind a valid magic.
            0 => {
                let mut b = vec![0u8; rng.random_range(0..64)];
                rng.fill_bytes(&mut b);
                if rng.random_bool(0.5) && b.len() >= 4 {
                    b[..4].copy_from_slice(&log::MAGIC.to_le_bytes());
                }
                let s = log::scan(&b[..], &path);
                assert!(s.records.is_empty() || b.len() >= 12);
            }
            // Valid framing around random bytes, or around random postcard bytes
            // compressed for real: the decoder sees garbage.
            1 => {
                let mut p = vec![0u8; rng.random_range(0..200)];
                rng.fill_bytes(&mut p);
                if rng.random_bool(0.5) {
                    use std::io::Write;
                    let mut e =
                        flate2::write::DeflateEncoder::new(Vec::new(), flate2::Compression::fast());
                    e.write_all(&p).unwrap();
                    p = e.finish().unwrap();
                }
                let s = log::scan(&frame(&p)[..], &path);
                decoded_garbage += s.records.len();
            }
            // Mutated postcard records straight into the decoder.
            2 | 3 => {
                let mut r = raw[rng.random_range(0..raw.len())].clone();
                for _ in 0..rng.random_range(1..4) {
                    let at = rng.random_range(0..r.len());
                    match rng.random_range(0..3) {
                        0 => r[at] ^= 1 << rng.random_range(0..8),
                        1 => r.truncate(at),
                        _ => r.insert(at, rng.random()),
                    }
                    if r.is_empty() {
                        break;
                    }
                }
                if log::decode_raw(&r).is_ok() {
                    decoded_garbage += 1;
                }
            }
            // Mutated manifests.
            4 => {
                let mut m = manifest.clone().into_bytes();
                for _ in 0..rng.random_range(1..4) {
                    let at = rng.random_range(0..m.len());
                    match rng.random_range(0..3) {
                        0 => m[at] = rng.random_range(0x20..0x7f),
                        1 => m.truncate(at.max(1)),
                        _ => m.insert(at, b"{}[]\",:0-e."[rng.random_range(0..11)]),
                    }
                }
                let text = String::from_utf8_lossy(&m);
                let _ = Manifest::from_json(&text, Path::new(MANIFEST_FILE));
            }
            // Mutations of the valid log.
            _ => {
                let mut b = valid.clone();
                let at = rng.random_range(0..b.len());
                match rng.random_range(0..5) {
                    0 => b[at] ^= 1 << rng.random_range(0..8),
                    1 => b.truncate(at),
                    2 => {
                        let mut junk = vec![0u8; rng.random_range(1..16)];
                        rng.fill_bytes(&mut junk);
                        b.splice(at..at, junk);
                    }
                    3 => {
                        let end = (at + rng.random_range(1..32)).min(b.len());
                        b.drain(at..end);
                    }
                    _ => {
                        let end = (at + rng.random_range(1..8)).min(b.len());
                        rng.fill_bytes(&mut b[at..end]);
                    }
                }
                let s = log::scan(&b[..], &path);
                // Every record that ends before the mutation is still read.
                let intact = ends.iter().filter(|&&e| e <= at as u64).count();
                assert!(s.records.len() >= intact, "mutation at {at}");
                if let Some(w) = &s.warning {
                    stopped += 1;
                    assert!(w.offset <= b.len() as u64);
                    assert!(w.to_string().contains("log.bin"));
                }
            }
        }
    }
    let elapsed = start.elapsed();
    println!(
        "fuzzed the session reader with {cases} inputs in {:.2} s ({stopped} mutated logs stopped with a warning, {decoded_garbage} garbage payloads decoded)",
        elapsed.as_secs_f64()
    );
    assert_eq!(cases, 100_000);
    assert!(stopped > 40_000);
}

#[test]
fn a_frame_whose_hash_does_not_match_is_refused() {
    // A record that is well framed and decodes, but whose state was changed after the
    // hash was taken (e.g. a writer bug): the reader must not hand it out.
    let sim = Toy::new(&scene());
    let mut world = sim.world.clone();
    let good = state_hash(&world, &sim.contacts);
    world.time = 1.0;
    let rec = Record::Frame {
        step: 0,
        state_hash: good,
        world,
        contacts: sim.contacts.clone(),
        phase: None,
    };
    let e = log::decode_raw(&postcard::to_stdvec(&rec).unwrap()).unwrap_err();
    assert!(
        matches!(e, LogProblem::Invalid(ref m) if m.contains("state hash")),
        "{e}"
    );
}
