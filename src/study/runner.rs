//! The case runner every study shares (the η sweep, the accuracy study): a study is a
//! list of [`StudyCase`]s, each one complete run of a scene with every override
//! applied. The runner runs the cases not yet done, `jobs` at a time, each on a rayon
//! pool of its own with one thread (independent cases scale with the cores; one case's
//! NLGS gains little from a second thread at these sizes); it shows progress through a
//! callback and never prints.
//!
//! **Folders.** Case `c` lives in `<out>/cases/<id>-<name>/` with `scene.toml` (the
//! canonical scene), `summary.json`, `metrics.csv` and `done.json` (the case's hash, the
//! program version, wall seconds, status). A case is written into a temporary sibling
//! folder and renamed into place when complete, so a folder that exists is a finished
//! case and killing a study loses only the cases in flight. A failed case leaves its
//! temporary folder, named, for inspection; the next run replaces it.
//!
//! **Identity.** A case's hash is that of its canonical scene text (every key, in a
//! fixed order, floats in round-trip form) and the program version. A folder whose
//! `done.json` is missing, unreadable or of another hash is *foreign*: reported by
//! name, never used, never overwritten.
//!
//! **Shards.** `--shard k/n` takes the cases whose id ≡ k − 1 (mod n) and `--case I`
//! one case: shards of one study write to one folder, their case folders and the
//! study's [`Manifest`] (the same text from every shard, written atomically), which is
//! what a merge reads the case list from and what refuses a folder of another study.
//! A study grows by seeds in its folder when its cases keep their ids
//! ([`Manifest::extends`]): the finished cases count, only the new seeds' run.

use super::probe::ImpulseProbe;
use super::{CaseOptions, Summary, run_case};
use crate::scene::Scene;
use crate::session::Fnv1a;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

/// One case of a study: its stable id (index in the study's case list), a name for its
/// folder (`A-0.3-cd-s1`), and the scene it runs.
#[derive(Clone, Debug)]
pub struct StudyCase {
    /// Index in the study's case list (a deterministic function of its arguments).
    pub id: usize,
    /// Readable part of the folder name.
    pub name: String,
    /// The scene with every override applied.
    pub scene: Scene,
    /// Shear strains after which the accuracy study checks a step's impulses against a
    /// converged solve ([`super::probe`]); empty for every other study.
    pub checks: Vec<f64>,
}

impl StudyCase {
    /// The folder name, `<id>-<name>`.
    pub fn folder(&self) -> String {
        format!("{}-{}", self.id, self.name)
    }

    /// The canonical text of the case's scene.
    pub fn canonical(&self) -> String {
        self.scene.to_toml()
    }

    /// The case's hash under this program's version.
    pub fn hash(&self) -> String {
        self.hash_for(VERSION)
    }

    /// The case's hash: of its canonical text, its checks (if any) and a program
    /// version, in hex.
    pub fn hash_for(&self, version: &str) -> String {
        let mut h = Fnv1a::new();
        h.write(self.canonical().as_bytes());
        h.write(b"\0");
        h.write(version.as_bytes());
        if !self.checks.is_empty() {
            h.write(b"\0checks");
            for c in &self.checks {
                h.write(&c.to_le_bytes());
            }
        }
        format!("{:016x}", h.0)
    }
}

/// The program version that goes into every case's hash.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// How a finished case ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CaseStatus {
    /// Every phase met its end criterion.
    Finished,
    /// Done, but some phase stopped at its step cap (flagged in the tables).
    Capped,
}

/// `done.json`: what marks a case folder finished.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DoneMarker {
    /// The case's hash.
    pub hash: String,
    /// The program version that ran it.
    pub version: String,
    /// Wall seconds the case took.
    pub wall_seconds: f64,
    /// Particle-steps it ran (N × steps), for time estimates.
    pub particle_steps: f64,
    /// How it ended.
    pub status: CaseStatus,
}

/// `manifest.json` of a study: what it is (its kind and arguments), the program
/// version, and every case with its hash and canonical scene. Equal for every shard of
/// one study; a folder whose manifest differs holds another study.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// "sweep", "accuracy", ...
    pub kind: String,
    /// The program version.
    pub version: String,
    /// The study's arguments (shard and job count excluded: they do not change it).
    pub args: serde_json::Value,
    /// Every case of the study, in id order.
    pub cases: Vec<ManifestCase>,
}

/// One case as the manifest lists it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ManifestCase {
    /// Its id.
    pub id: usize,
    /// Its folder under `cases/`.
    pub folder: String,
    /// Its hash.
    pub hash: String,
    /// Its canonical scene (TOML).
    pub scene: String,
    /// Its impulse checks' strains (accuracy study only).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub checks: Vec<f64>,
}

impl Manifest {
    /// The manifest of a study of `kind` with `args` over `cases`.
    pub fn new(kind: &str, args: serde_json::Value, cases: &[StudyCase]) -> Manifest {
        Manifest {
            kind: kind.to_string(),
            version: VERSION.to_string(),
            args,
            cases: cases
                .iter()
                .map(|c| ManifestCase {
                    id: c.id,
                    folder: c.folder(),
                    hash: c.hash(),
                    scene: c.canonical(),
                    checks: c.checks.clone(),
                })
                .collect(),
        }
    }

    /// True when this manifest is the study of `old` on more seeds: the same kind,
    /// version and arguments but for `seeds`, whose old list starts the new one, and
    /// every case of `old` in this one under the same id, folder, hash and checks. Its
    /// finished cases are then this study's (a study grown seed by seed, as time
    /// allows).
    pub fn extends(&self, old: &Manifest) -> bool {
        let seeds = |m: &Manifest| m.args.get("seeds").and_then(|s| s.as_array()).cloned();
        let (Some(new_seeds), Some(old_seeds)) = (seeds(self), seeds(old)) else {
            return false;
        };
        self.kind == old.kind
            && self.version == old.version
            && without_seeds(&self.args) == without_seeds(&old.args)
            && new_seeds.len() > old_seeds.len()
            && new_seeds.starts_with(&old_seeds)
            && old
                .cases
                .iter()
                .all(|c| self.cases.get(c.id).is_some_and(|n| n == c))
    }

    /// The study's cases, rebuilt from their canonical scenes, each checked against its
    /// hash under the manifest's version (so a manifest edited by hand is refused; one
    /// written by another version reads, for merging and viewing, and
    /// [`claim`] refuses to run more cases in it).
    pub fn study_cases(&self, path: &Path) -> Result<Vec<StudyCase>, StudyError> {
        let bad = |why: String| StudyError::BadManifest {
            path: path.to_path_buf(),
            why,
        };
        self.cases
            .iter()
            .map(|m| {
                let scene = Scene::from_toml(&m.scene, &m.folder)
                    .map_err(|e| bad(format!("case {}: {e}", m.folder)))?;
                let name = m
                    .folder
                    .strip_prefix(&format!("{}-", m.id))
                    .ok_or_else(|| {
                        bad(format!(
                            "case {}: folder does not start with its id",
                            m.folder
                        ))
                    })?;
                let case = StudyCase {
                    id: m.id,
                    name: name.to_string(),
                    scene,
                    checks: m.checks.clone(),
                };
                if case.hash_for(&self.version) != m.hash {
                    return Err(bad(format!(
                        "case {}: hash {} does not match its scene under version {} ({})",
                        m.folder,
                        m.hash,
                        self.version,
                        case.hash_for(&self.version)
                    )));
                }
                Ok(case)
            })
            .collect()
    }
}

/// The manifest's path in a study folder.
pub fn manifest_path(out: &Path) -> PathBuf {
    out.join("manifest.json")
}

/// Reads a study folder's manifest.
pub fn read_manifest(out: &Path) -> Result<Manifest, StudyError> {
    let path = manifest_path(out);
    let text = std::fs::read_to_string(&path).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => StudyError::NotAStudy {
            out: out.to_path_buf(),
            why: "it has no manifest.json (not a folder a study wrote)".into(),
        },
        _ => io(&path)(e),
    })?;
    serde_json::from_str(&text).map_err(|e| StudyError::BadManifest {
        path: path.clone(),
        why: e.to_string(),
    })
}

/// Claims `out` for the study of `manifest`: creates it, refuses it (bad input) if it
/// holds anything but this study (another manifest, or files that are not a study's),
/// and writes the manifest atomically. A folder holding this study on fewer seeds
/// ([`Manifest::extends`]) is this study: its manifest is replaced, its cases kept.
pub fn claim(out: &Path, manifest: &Manifest) -> Result<(), StudyError> {
    let path = manifest_path(out);
    if out.exists() && !out.is_dir() {
        return Err(StudyError::NotAStudy {
            out: out.to_path_buf(),
            why: "it is a file, not a folder".into(),
        });
    }
    if path.exists() {
        let old = read_manifest(out)?;
        if old == *manifest {
            return Ok(());
        }
        if !manifest.extends(&old) {
            let why = if old.kind != manifest.kind {
                format!("it holds a {} study", old.kind)
            } else if old.version != manifest.version {
                format!("it holds a study run by version {}", old.version)
            } else if without_seeds(&old.args) == without_seeds(&manifest.args) {
                format!(
                    "it holds a study with other arguments: the seeds {} (more seeds join \
                     a study only after its own and when its cases keep their ids: one \
                     shape, or one family and η; run the larger study in another folder)",
                    old.args["seeds"]
                )
            } else if old.args != manifest.args {
                format!("it holds a study with other arguments: {}", old.args)
            } else {
                "it holds a study with another case list".into()
            };
            return Err(StudyError::NotAStudy {
                out: out.to_path_buf(),
                why,
            });
        }
    } else if let Ok(entries) = std::fs::read_dir(out) {
        let names: Vec<String> = entries
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| !n.starts_with(".tmp-manifest"))
            .collect();
        if !names.is_empty() {
            return Err(StudyError::NotAStudy {
                out: out.to_path_buf(),
                why: format!(
                    "it is not empty and has no manifest.json (it holds {})",
                    names.join(", ")
                ),
            });
        }
    }
    std::fs::create_dir_all(out).map_err(io(out))?;
    let text = serde_json::to_string_pretty(manifest).unwrap_or_default();
    write_atomically(&path, &text)
}

/// A study's arguments without their seeds.
fn without_seeds(args: &serde_json::Value) -> serde_json::Value {
    let mut a = args.clone();
    if let Some(m) = a.as_object_mut() {
        m.remove("seeds");
    }
    a
}

/// Writes `text` to `path` through a temporary sibling renamed into place, so a reader
/// never sees half a file (and concurrent writers of the same text are harmless).
pub fn write_atomically(path: &Path, text: &str) -> Result<(), StudyError> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!(".tmp-{name}-{}", std::process::id()));
    std::fs::write(&tmp, text).map_err(io(&tmp))?;
    std::fs::rename(&tmp, path).map_err(io(path))
}

/// Every case of the study, done by program `version` (this one's, or a manifest's
/// for a study read back): its marker and its summary, in id order. Missing cases are
/// named ([`StudyError::Missing`]), foreign folders too.
pub fn collect(
    out: &Path,
    cases: &[StudyCase],
    version: &str,
) -> Result<Vec<(DoneMarker, serde_json::Value)>, StudyError> {
    let mut done = Vec::new();
    let (mut missing, mut foreign) = (Vec::new(), Vec::new());
    for c in cases {
        match find(out, c, version) {
            Found::Done(m, v) => done.push((m, v)),
            Found::Missing => missing.push(c.folder()),
            Found::Foreign(why) => foreign.push(why),
        }
    }
    if !foreign.is_empty() {
        return Err(StudyError::Foreign {
            out: out.to_path_buf(),
            list: foreign,
        });
    }
    if !missing.is_empty() {
        return Err(StudyError::Missing {
            missing,
            total: cases.len(),
        });
    }
    Ok(done)
}

/// What a case's folder holds.
#[derive(Clone, Debug)]
pub enum Found {
    /// Finished, with the marker and the summary it wrote.
    Done(DoneMarker, serde_json::Value),
    /// No folder yet.
    Missing,
    /// A folder that is not this case's: why.
    Foreign(String),
}

/// Why a study could not run or merge.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// Folders that belong to another study or are damaged (bad input: choose another
    /// `--out` or remove them).
    #[error("'{}' holds case folders that are not this study's: {}", .out.display(), .list.join("; "))]
    Foreign {
        /// The study folder.
        out: PathBuf,
        /// One entry per folder: name and reason.
        list: Vec<String>,
    },
    /// A file could not be written or read.
    #[error("{}: {source}", .path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// A case failed while running.
    #[error("case {name} failed (its temporary folder '{}' is kept)", .dir.display())]
    Case {
        /// The case's folder name.
        name: String,
        /// Its temporary folder.
        dir: PathBuf,
        /// What went wrong.
        #[source]
        source: Box<super::CaseError>,
    },
    /// The study folder cannot hold this study (bad input).
    #[error("'{}' is not this study's folder: {why}; give another folder", .out.display())]
    NotAStudy {
        /// The folder.
        out: PathBuf,
        /// Why.
        why: String,
    },
    /// A manifest that cannot be read back into its cases (bad input).
    #[error("'{}' is not a valid study manifest: {why}", .path.display())]
    BadManifest {
        /// The manifest.
        path: PathBuf,
        /// Why.
        why: String,
    },
    /// Cases missing at a merge.
    #[error("{} of {total} cases are not done: {}", .missing.len(), .missing.join(", "))]
    Missing {
        /// Their folder names.
        missing: Vec<String>,
        /// Cases in the study.
        total: usize,
    },
}

impl StudyError {
    /// True when the input is at fault (exit code 2).
    pub fn is_bad_input(&self) -> bool {
        matches!(
            self,
            StudyError::Foreign { .. }
                | StudyError::NotAStudy { .. }
                | StudyError::BadManifest { .. }
        ) || matches!(self, StudyError::Case { source, .. } if source.is_bad_input())
    }
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> StudyError + '_ {
    move |source| StudyError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// The folder of the study's cases.
pub fn cases_dir(out: &Path) -> PathBuf {
    out.join("cases")
}

/// What `out` holds for `case`, as program `version` would have written it.
pub fn find(out: &Path, case: &StudyCase, version: &str) -> Found {
    let dir = cases_dir(out).join(case.folder());
    if !dir.exists() {
        return Found::Missing;
    }
    let read = |f: &str| std::fs::read_to_string(dir.join(f)).map_err(|e| format!("{f}: {e}"));
    let marker: DoneMarker = match read("done.json")
        .and_then(|t| serde_json::from_str(&t).map_err(|e| format!("done.json: {e}")))
    {
        Ok(m) => m,
        Err(why) => return Found::Foreign(format!("{}: {why}", case.folder())),
    };
    let hash = case.hash_for(version);
    if marker.hash != hash {
        return Found::Foreign(format!(
            "{}: hash {} in done.json, this study's case has {hash} (another setting or program version)",
            case.folder(),
            marker.hash,
        ));
    }
    match read("summary.json")
        .and_then(|t| serde_json::from_str(&t).map_err(|e| format!("summary.json: {e}")))
    {
        Ok(v) => Found::Done(marker, v),
        Err(why) => Found::Foreign(format!("{}: {why}", case.folder())),
    }
}

/// Cases of a shard: `(k, n)` takes ids ≡ k − 1 (mod n); `only` one id.
pub fn select(
    cases: &[StudyCase],
    shard: Option<(usize, usize)>,
    only: Option<usize>,
) -> Vec<StudyCase> {
    cases
        .iter()
        .filter(|c| shard.is_none_or(|(k, n)| c.id % n == k - 1))
        .filter(|c| only.is_none_or(|i| c.id == i))
        .cloned()
        .collect()
}

/// Where a study stands, for a progress display.
#[derive(Clone, Debug, Default)]
pub struct Progress {
    /// Cases finished (this run or before).
    pub done: usize,
    /// Cases running now.
    pub running: usize,
    /// Cases not started.
    pub left: usize,
    /// Estimated seconds left (None before the first case of this run ends).
    pub eta_seconds: Option<f64>,
    /// The case that just ended, if any, and its wall seconds.
    pub finished: Option<(String, f64)>,
}

/// What a run of a study did.
#[derive(Clone, Debug, Default)]
pub struct RunReport {
    /// Cases run now.
    pub ran: Vec<String>,
    /// Cases found done and skipped.
    pub skipped: usize,
    /// Cases run now that stopped a phase at its step cap.
    pub capped: Vec<String>,
}

/// Runs the cases of `cases` not yet done in `out`, `jobs` at a time, each on one
/// thread; `progress` hears of every start and end. Refuses to start (bad input) if a
/// folder of one of the cases is foreign; stops taking new cases after the first
/// failure, lets the running ones end, and returns that failure.
pub fn run(
    out: &Path,
    cases: &[StudyCase],
    jobs: usize,
    sample_every: u64,
    progress: &(dyn Fn(&Progress) + Sync),
) -> Result<RunReport, StudyError> {
    let dir = cases_dir(out);
    std::fs::create_dir_all(&dir).map_err(io(&dir))?;
    let mut todo = Vec::new();
    let mut foreign = Vec::new();
    let mut report = RunReport::default();
    for c in cases {
        match find(out, c, VERSION) {
            Found::Done(..) => report.skipped += 1,
            Found::Missing => todo.push(c.clone()),
            Found::Foreign(why) => foreign.push(why),
        }
    }
    if !foreign.is_empty() {
        return Err(StudyError::Foreign {
            out: out.to_path_buf(),
            list: foreign,
        });
    }
    struct Shared {
        queue: std::collections::VecDeque<StudyCase>,
        state: Progress,
        // Wall seconds and particle-steps of the cases finished in this run.
        spent: (f64, f64),
        failure: Option<StudyError>,
        report: RunReport,
    }
    let total_left = todo.len();
    let shared = Mutex::new(Shared {
        queue: todo.into(),
        state: Progress {
            done: report.skipped,
            running: 0,
            left: total_left,
            eta_seconds: None,
            finished: None,
        },
        spent: (0.0, 0.0),
        failure: None,
        report,
    });
    let lock = || shared.lock().unwrap_or_else(|e| e.into_inner());
    progress(&lock().state);
    let workers = jobs.max(1).min(total_left.max(1));
    std::thread::scope(|scope| {
        for _ in 0..workers {
            scope.spawn(|| {
                let pool = match rayon::ThreadPoolBuilder::new().num_threads(1).build() {
                    Ok(p) => p,
                    Err(_) => return,
                };
                loop {
                    let case = {
                        let mut s = lock();
                        if s.failure.is_some() {
                            return;
                        }
                        let Some(c) = s.queue.pop_front() else { return };
                        s.state.left -= 1;
                        s.state.running += 1;
                        s.state.finished = None;
                        progress(&s.state);
                        c
                    };
                    let t0 = Instant::now();
                    let result = pool.install(|| run_one(out, &case, sample_every));
                    let secs = t0.elapsed().as_secs_f64();
                    let mut s = lock();
                    s.state.running -= 1;
                    match result {
                        Ok(marker) => {
                            s.state.done += 1;
                            s.spent.0 += secs;
                            s.spent.1 += marker.particle_steps.max(1.0);
                            s.report.ran.push(case.folder());
                            if marker.status == CaseStatus::Capped {
                                s.report.capped.push(case.folder());
                            }
                            // Time left: the cases left and running, each as long as the
                            // mean finished case scaled by its N, shared by the workers.
                            let per_particle = s.spent.0
                                / s.report.ran.len() as f64
                                / mean_n(&s.report.ran, cases);
                            let n_left: f64 = s.queue.iter().map(|c| c.scene.n as f64).sum::<f64>()
                                + s.state.running as f64 * mean_n(&s.report.ran, cases) / 2.0;
                            s.state.eta_seconds = Some(per_particle * n_left / workers as f64);
                            s.state.finished = Some((case.folder(), secs));
                        }
                        Err(e) => {
                            s.failure.get_or_insert(e);
                        }
                    }
                    progress(&s.state);
                }
            });
        }
    });
    let s = shared.into_inner().unwrap_or_else(|e| e.into_inner());
    match s.failure {
        Some(e) => Err(e),
        None => Ok(s.report),
    }
}

/// Mean N of the named cases (1 if none).
fn mean_n(names: &[String], cases: &[StudyCase]) -> f64 {
    let ns: Vec<f64> = cases
        .iter()
        .filter(|c| names.contains(&c.folder()))
        .map(|c| c.scene.n as f64)
        .collect();
    if ns.is_empty() {
        1.0
    } else {
        ns.iter().sum::<f64>() / ns.len() as f64
    }
}

/// Runs one case into its temporary folder and renames it into place.
fn run_one(out: &Path, case: &StudyCase, sample_every: u64) -> Result<DoneMarker, StudyError> {
    let dir = cases_dir(out);
    let tmp = dir.join(format!(".tmp-{}", case.folder()));
    if tmp.exists() {
        std::fs::remove_dir_all(&tmp).map_err(io(&tmp))?;
    }
    std::fs::create_dir_all(&tmp).map_err(io(&tmp))?;
    let write = |name: &str, text: &str| {
        let p = tmp.join(name);
        std::fs::write(&p, text).map_err(io(&p))
    };
    write("scene.toml", &case.canonical())?;
    let t0 = Instant::now();
    let opts = CaseOptions {
        out: Some(&tmp),
        sample_every,
        record: None,
    };
    let mut probe = ImpulseProbe::new(case.checks.clone());
    let mut summary: Summary =
        run_case(&case.scene, &opts, &mut [&mut probe]).map_err(|source| StudyError::Case {
            name: case.folder(),
            dir: tmp.clone(),
            source: Box::new(source),
        })?;
    summary.impulse_checks = probe.into_checks();
    // The files are named where they will be once the folder is renamed into place.
    let dest = dir.join(case.folder());
    for path in [&mut summary.metrics_csv, &mut summary.curves_png] {
        if let Some(p) = path
            && let Ok(rest) = Path::new(p.as_str()).strip_prefix(&tmp)
        {
            *p = dest.join(rest).display().to_string();
        }
    }
    let marker = DoneMarker {
        hash: case.hash(),
        version: VERSION.to_string(),
        wall_seconds: t0.elapsed().as_secs_f64(),
        particle_steps: summary.steps as f64 * case.scene.n as f64,
        status: if summary.capped_phases.is_empty() {
            CaseStatus::Finished
        } else {
            CaseStatus::Capped
        },
    };
    write(
        "summary.json",
        &serde_json::to_string_pretty(&summary).unwrap_or_default(),
    )?;
    write(
        "done.json",
        &serde_json::to_string_pretty(&marker).unwrap_or_default(),
    )?;
    std::fs::rename(&tmp, &dest).map_err(io(&dest))?;
    Ok(marker)
}
