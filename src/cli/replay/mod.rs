//! `grains replay DIR`: a recorded session played in the terminal explorer (the
//! default, or `--view`: play, pause, step, seek, speed, with the live explorer's
//! gauges and chart), and what else can be done with it — say what it holds
//! (`--summary`, `--json`), verify it bit for bit (`--verify`), branch it from a frame
//! with changed parameters (`--resume-frame K --branch NEWDIR …`), export its frames as
//! an animated GIF (`--gif FILE`), one frame as a picture or VTK (`--png`, `--vtk`) or
//! every frame as a ParaView time series (`--vtk-series`); the exports are `export`.
//!
//! The player needs an interactive terminal: without one (output piped, CI) it says so
//! and names the commands that need none (exit code 2), after the session itself was
//! checked, so a bad folder is reported first. It plays a torn or corrupt log up to its
//! last complete frame and shows the reader's warning; the other actions keep refusing
//! a corrupt log as below.
//!
//! Exit codes: 0 success; 1 a verification that found a divergence, or a file that
//! cannot be written; 2 a bad session (missing folder or file, invalid manifest, wrong
//! format version, a log action the simulation refuses) or bad arguments, with one
//! message naming the file. A log read only up to a torn or corrupt record is not an
//! error: everything before it is used and a WARNING names the file and byte offset.
//!
//! Verification re-simulates the session, which is bit-identical only with the same
//! build of the program, on the same platform and with the same worker thread count
//! as the recording: the thread pool is set to the manifest's count, and a divergence
//! message says when the build or platform differ.

mod export;

use super::progress::Progress;
use super::{CliError, eta_arg, family_arg, positive_arg};
use crate::cli::explore::method_arg;
use crate::session::{
    self, LogProblem, Manifest, RecordPolicy, Recording, Replayable, SessionReader,
};
use crate::shape::Family;
use crate::sim::run::{DriveError, Observer, Stepper, Until, drive};
use crate::sim::{Action, MethodKind, PhaseName, Simulation};
use crate::solver::{Knob, StepReport};
use clap::Args;
use std::io::IsTerminal;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};

/// Arguments of `grains replay`.
#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// The session folder (holding manifest.json, log.bin, gauges.csv).
    #[arg(value_name = "DIR")]
    pub dir: PathBuf,
    /// Play the session in the terminal explorer (what happens when no other action
    /// is given); with --frame K, start at frame K. Its value says how the packing is
    /// drawn, as for `grains explore --view`: auto (the default), halfblocks, graphics.
    #[arg(long, value_enum, num_args = 0..=1, default_missing_value = "auto", conflicts_with_all = ["verify", "branch", "resume_frame", "gif", "png", "vtk", "summary", "json"])]
    pub view: Option<crate::ui::graphics::ViewChoice>,
    /// Print what the session holds (scene, frames, actions) instead of playing it.
    #[arg(long, conflicts_with_all = ["verify", "branch", "gif"])]
    pub summary: bool,
    /// Re-simulate from the start applying the logged actions and compare the state
    /// hash at every frame (exit code 1 on a divergence).
    #[arg(long, conflicts_with_all = ["branch", "gif"])]
    pub verify: bool,
    /// Frame to branch from (0 = first; see the summary for the frames).
    #[arg(long, value_name = "K", requires = "branch")]
    pub resume_frame: Option<usize>,
    /// New session folder for the branch (must not exist or be empty).
    #[arg(long, value_name = "NEWDIR", requires = "resume_frame")]
    pub branch: Option<PathBuf>,
    /// Branch: re-inscribe with this η (and compact again).
    #[arg(long, value_parser = eta_arg, allow_hyphen_values = true, requires = "branch")]
    pub eta: Option<f64>,
    /// Branch: re-inscribe with this family (and compact again).
    #[arg(long, value_parser = family_arg, requires = "branch")]
    pub family: Option<Family>,
    /// Branch: switch the method (cd or md), keeping the state.
    #[arg(long, value_parser = method_arg, requires = "branch")]
    pub method: Option<MethodKind>,
    /// Branch: CD NLGS tolerance.
    #[arg(long, value_parser = positive_arg, requires = "branch")]
    pub tolerance: Option<f64>,
    /// Branch: time step (CD: in t0; MD: as a fraction of the contact time).
    #[arg(long, value_parser = positive_arg, requires = "branch")]
    pub dt: Option<f64>,
    /// Branch: MD normal stiffness kn / p0.
    #[arg(long, value_parser = positive_arg, requires = "branch")]
    pub stiffness: Option<f64>,
    /// Branch: start the scene's shear at the branch point.
    #[arg(long, requires = "branch", conflicts_with = "compact")]
    pub shear: bool,
    /// Branch: start the scene's compaction at the branch point.
    #[arg(long, requires = "branch")]
    pub compact: bool,
    /// Branch: steps to run (default: until the phase reaches its end).
    #[arg(long, requires = "branch", value_parser = clap::value_parser!(u64).range(1..))]
    pub steps: Option<u64>,
    /// Export the frames as an animated GIF.
    #[arg(long, value_name = "FILE")]
    pub gif: Option<PathBuf>,
    /// GIF frames per second (1 to 50).
    #[arg(long, default_value_t = 10, requires = "gif", value_parser = clap::value_parser!(u32).range(1..=50))]
    pub fps: u32,
    /// GIF width in pixels (64 to 4096).
    #[arg(long, default_value_t = 600, requires = "gif", value_parser = clap::value_parser!(u32).range(64..=4096))]
    pub width_px: u32,
    /// Print the result as JSON.
    #[arg(long)]
    pub json: bool,
    /// Write a picture of a recorded frame (the last one unless --frame is given), with
    /// its contact forces, as `grains snapshot` does.
    #[arg(long, value_name = "FILE")]
    pub png: Option<PathBuf>,
    /// With --png or --vtk: the frame index (0 = first); when playing: the frame to
    /// start at.
    #[arg(long, value_name = "K")]
    pub frame: Option<usize>,
    /// With --png: colour mode (family, pressure, rattlers, contacts, force-chains).
    #[arg(long, default_value = "force-chains")]
    pub mode: crate::draw::ColourMode,
    /// Write the recorded frame's particles and contacts as legacy VTK for ParaView.
    #[arg(long, value_name = "FILE")]
    pub vtk: Option<PathBuf>,
    /// Also write the recorded frame's particle outlines as VTK polygons to this file.
    #[arg(long, value_name = "FILE", requires = "vtk")]
    pub vtk_outlines: Option<PathBuf>,
    /// Write every recorded frame as a ParaView time series into this folder:
    /// `session.pvd` (and `session.vtk.series`) over one legacy VTK file per frame,
    /// each with its simulated time.
    #[arg(long, value_name = "OUTDIR", conflicts_with_all = ["verify", "branch", "gif", "png", "vtk"])]
    pub vtk_series: Option<PathBuf>,
    /// Overwrite output files that already exist (without it they are refused before
    /// any work starts).
    #[arg(long)]
    pub force: bool,
}

/// True when the arguments ask for the player: `--view`, or no other action.
fn plays(a: &ReplayArgs) -> bool {
    a.view.is_some()
        || !(a.verify
            || a.summary
            || a.json
            || a.branch.is_some()
            || a.resume_frame.is_some()
            || a.gif.is_some()
            || a.png.is_some()
            || a.vtk.is_some()
            || a.vtk_series.is_some())
}

/// The message when there is no terminal to play the session in.
pub const NOT_A_TERMINAL: &str = "grains replay DIR plays the session in an interactive \
     terminal, and this is not one (output piped or redirected, or no terminal at all); \
     without one use --summary (what it holds), --verify (check it bit for bit), \
     --png FILE [--frame K] (a frame as a picture) or --gif FILE (all frames)";

/// Runs `grains replay`.
pub fn run(a: ReplayArgs) -> Result<(), CliError> {
    if plays(&a) {
        return view(&a);
    }
    let reader = SessionReader::open(&a.dir)?;
    if let Some(w) = reader.warning() {
        // A torn last record is what a crash leaves: use what is before it. Anything
        // else is corruption: show what is readable, then refuse.
        if !matches!(
            w.problem,
            LogProblem::TornHeader { .. } | LogProblem::TornPayload { .. }
        ) {
            // A picture or a GIF uses the frames before the damage, as the player
            // does, and says so; a summary shows what is readable and then refuses; a
            // verification or a branch refuses.
            let pictures =
                a.gif.is_some() || a.png.is_some() || a.vtk.is_some() || a.vtk_series.is_some();
            if pictures && !a.verify && a.branch.is_none() {
                eprintln!("warning: {}", CliError::Corrupt(w.clone()));
            } else {
                if !a.verify && a.branch.is_none() && a.gif.is_none() {
                    summary(&reader, a.json);
                }
                return Err(CliError::Corrupt(w.clone()));
            }
        } else {
            eprintln!("{w}");
        }
    }
    // --frame names a frame of this session, whatever else is asked.
    if let Some(k) = a.frame {
        let frames = reader.frames().len();
        if k >= frames {
            return Err(CliError::Usage(format!(
                "--frame {k} is not in the session: it has {}",
                if frames == 0 {
                    "no frame".to_string()
                } else {
                    format!("frames 0 to {}", frames - 1)
                }
            )));
        }
    }
    if a.verify {
        if let Some(w) = gauges_warning(&reader) {
            eprintln!("warning: {w}");
        }
        return verify(&reader, a.json);
    }
    for (option, path) in [
        ("--gif", &a.gif),
        ("--png", &a.png),
        ("--vtk", &a.vtk),
        ("--vtk-outlines", &a.vtk_outlines),
    ] {
        if let Some(p) = path {
            super::output::file(option, p, a.force)?;
        }
    }
    if let (Some(k), Some(new_dir)) = (a.resume_frame, &a.branch) {
        branch(&reader, k, new_dir, &a)?;
    }
    if let Some(gif) = &a.gif {
        export::export_gif(&reader, gif, a.fps, a.width_px, a.json)?;
    }
    if let Some(dir) = &a.vtk_series {
        return export::vtk_series(&reader, dir, a.force, a.json);
    }
    if a.png.is_some() || a.vtk.is_some() {
        return export::frame_snapshot(&reader, &a);
    }
    if a.branch.is_none() && a.gif.is_none() {
        summary(&reader, a.json);
    }
    Ok(())
}

/// Plays the session in the terminal explorer: everything about the session is checked
/// (and reported, exit code 2) before the terminal is looked at or touched.
fn view(a: &ReplayArgs) -> Result<(), CliError> {
    // The player steps on its own thread (see `cli::global_pool`); a pool built by
    // --threads is kept.
    let _ = crate::cli::global_pool(None, false);
    let engine = crate::app::ReplayEngine::open(&a.dir, a.frame)?;
    if !(std::io::stdout().is_terminal() && std::io::stdin().is_terminal()) {
        return Err(CliError::NotATerminal(NOT_A_TERMINAL));
    }
    let mut model = crate::app::Model::replaying(&engine.info());
    let settings = crate::app::replay_settings(crate::app::REPLAY_FPS);
    crate::cli::explore::run_in_terminal(
        &mut model,
        engine,
        settings,
        &[],
        a.view.unwrap_or_default(),
    )
}

/// A fresh simulation of the session's scene.
fn fresh(reader: &SessionReader) -> Result<Simulation, CliError> {
    Simulation::new(&reader.manifest().scene).map_err(|source| CliError::SessionScene {
        file: reader.dir().join(session::MANIFEST_FILE),
        source,
    })
}

/// What is wrong with the session's `gauges.csv`, if anything: missing, another
/// format, or a damaged row (the rows before it are read). The frames do not depend on
/// it, so this is a warning, not a refusal.
fn gauges_warning(reader: &SessionReader) -> Option<String> {
    match session::read_gauges(reader.dir()) {
        Ok(t) => t.warning,
        Err(e) => Some(format!(
            "{e}: the gauge history (the curves of the summary, the player and the GIF) is missing; the frames are not affected"
        )),
    }
}

fn summary(reader: &SessionReader, json: bool) {
    if let Some(w) = gauges_warning(reader) {
        eprintln!("warning: {w}");
    }
    let m = reader.manifest();
    let s = &m.scene;
    let frames = reader.frames();
    let actions: Vec<(u64, &Action)> = reader.actions().collect();
    let last_step = reader.last_step();
    let gauge_rows = std::fs::read_to_string(reader.dir().join(session::GAUGES_FILE))
        .map(|t| t.lines().count().saturating_sub(1))
        .unwrap_or(0);
    if json {
        let v = serde_json::json!({
            "session": reader.dir().display().to_string(),
            "scene": s.name,
            "family": s.family.name(),
            "eta": s.eta,
            "n": s.n,
            "seed": m.seed,
            "method": m.method.name(),
            "program_version": m.program_version,
            "platform": m.platform,
            "created_utc": m.created_utc,
            "parent": m.parent,
            "frames": frames.iter().map(|f| serde_json::json!({
                "index": f.index, "step": f.step, "state_hash": format!("{:016x}", f.state_hash),
            })).collect::<Vec<_>>(),
            "actions": actions.iter().map(|(step, a)| serde_json::json!({
                "step": step, "action": a,
            })).collect::<Vec<_>>(),
            "last_step": last_step,
            "log_bytes": reader.good_len(),
            "gauge_rows": gauge_rows,
            "warning": reader.warning().map(|w| w.to_string()),
        });
        println!("{v}");
        return;
    }
    println!("session {}", reader.dir().display());
    println!(
        "  scene {}: {} ({}){}, N = {}, seed {}, method {}",
        s.name,
        s.family.name(),
        s.family.letter(),
        if s.family.has_eta() {
            format!(" η = {}", s.eta)
        } else {
            String::new()
        },
        s.n,
        m.seed,
        m.method.name()
    );
    println!(
        "  recorded by grains {} on {}/{} with {} thread(s), {}",
        m.program_version, m.platform.os, m.platform.arch, m.platform.threads, m.created_utc
    );
    if let Some(p) = &m.parent {
        let changes: Vec<String> = p.changes.iter().map(Action::to_string).collect();
        println!(
            "  branch of {} at frame {} (step {}), changes: {}",
            p.session,
            p.frame_index,
            p.step,
            if changes.is_empty() {
                "none".into()
            } else {
                changes.join(", ")
            }
        );
    }
    match (frames.first(), frames.last()) {
        (Some(a), Some(b)) => println!(
            "  {} frames, steps {} to {}; {} actions; last step {last_step}",
            frames.len(),
            a.step,
            b.step,
            actions.len()
        ),
        _ => println!("  no frames; {} actions", actions.len()),
    }
    println!("  log {} bytes, {gauge_rows} gauge rows", reader.good_len());
    for (step, a) in actions.iter().take(20) {
        println!("    step {step:>8}  {a}");
    }
    if actions.len() > 20 {
        println!("    … {} more actions", actions.len() - 20);
    }
    if let Some(w) = reader.warning() {
        println!("  {w}");
    }
}

/// What a re-simulation must match to be bit-identical, for messages.
fn identity_note(m: &Manifest) -> String {
    let mut v = Vec::new();
    let here = session::Platform::current(rayon::current_num_threads());
    if m.program_version != env!("CARGO_PKG_VERSION") {
        v.push(format!(
            "recorded by grains {}, verified by grains {}",
            m.program_version,
            env!("CARGO_PKG_VERSION")
        ));
    }
    if here.os != m.platform.os || here.arch != m.platform.arch {
        v.push(format!(
            "recorded on {}/{}, verified on {}/{}",
            m.platform.os, m.platform.arch, here.os, here.arch
        ));
    }
    if here.threads != m.platform.threads {
        v.push(format!(
            "recorded with {} thread(s), verified with {}",
            m.platform.threads, here.threads
        ));
    }
    let promise = "bit identity is promised only for the same build of grains, the same platform and the same thread count";
    if v.is_empty() {
        format!("{promise} (all match here, so this is a determinism bug)")
    } else {
        format!("{promise}: {}", v.join("; "))
    }
}

/// Uses the recording's thread count for the simulation (the global pool can be set
/// only once per process; if it was set already the note says what differs).
fn match_threads(m: &Manifest) {
    let _ = crate::cli::global_pool(Some(m.platform.threads), true);
}

fn verify(reader: &SessionReader, json: bool) -> Result<(), CliError> {
    let m = reader.manifest();
    match_threads(m);
    let mut sim = fresh(reader)?;
    let mut rows = Vec::new();
    let mut bad = None;
    let played = session::replay(reader, &mut sim, |sim, f| {
        let found = sim.state_hash();
        let ok = found == f.state_hash;
        if !json {
            if ok {
                println!(
                    "frame {:>4}  step {:>8}  {:016x}  match",
                    f.index, f.step, found
                );
            } else {
                println!(
                    "frame {:>4}  step {:>8}  recorded {:016x}, re-simulated {found:016x}  DIVERGED",
                    f.index, f.step, f.state_hash
                );
            }
        }
        rows.push(serde_json::json!({
            "index": f.index, "step": f.step, "ok": ok,
            "recorded": format!("{:016x}", f.state_hash), "found": format!("{found:016x}"),
        }));
        if ok {
            ControlFlow::Continue(())
        } else {
            bad = Some(*f);
            ControlFlow::Break(())
        }
    })?;
    let log = reader.log_path().display().to_string();
    if json {
        let v = serde_json::json!({
            "session": reader.dir().display().to_string(),
            "ok": bad.is_none() && reader.warning().is_none() && !rows.is_empty(),
            "frames_checked": rows.len(),
            "start_step": played.start_step,
            "steps_simulated": played.steps_simulated,
            "first_divergence": bad.map(|f| f.step),
            "frames": rows,
            "note": identity_note(m),
            "warning": reader.warning().map(|w| w.to_string()),
        });
        println!("{v}");
    }
    match bad {
        None => {
            if !json && !rows.is_empty() {
                println!(
                    "verified: {} frames of '{log}' match bit for bit ({} steps re-simulated from step {})",
                    rows.len(),
                    played.steps_simulated,
                    played.start_step
                );
            }
            // Success only if the whole recording was there to check.
            let why = match (reader.warning(), rows.len()) {
                (Some(w), _) => Some(format!(
                    "the log is damaged at byte {} after {} records ({})",
                    w.offset, w.records_read, w.problem
                )),
                (None, 0) => Some("the log holds no frame".to_string()),
                (None, _) => None,
            };
            match why {
                Some(why) => Err(CliError::Unverified {
                    log: reader.log_path().to_path_buf(),
                    checked: rows.len(),
                    last_step: reader.frames().last().map_or(0, |f| f.step),
                    why,
                }),
                None => Ok(()),
            }
        }
        Some(f) => Err(CliError::Diverged {
            log: reader.log_path().to_path_buf(),
            frame: f,
            found: sim.state_hash(),
            matched: f.index - reader.frames().first().map_or(0, |x| x.index),
            note: identity_note(m),
        }),
    }
}

/// The branch's changes, in the order they are applied: packing, method, knobs, phase.
fn changes_of(a: &ReplayArgs) -> Vec<Action> {
    let mut v = Vec::new();
    if let Some(f) = a.family {
        v.push(Action::SetFamily(f));
    }
    if let Some(e) = a.eta {
        v.push(Action::SetEta(e));
    }
    if let Some(k) = a.method {
        v.push(Action::SetMethod(k));
    }
    if let Some(t) = a.tolerance {
        v.push(Action::SetKnob(Knob::Tolerance, t));
    }
    if let Some(t) = a.dt {
        v.push(Action::SetKnob(Knob::TimeStep, t));
    }
    if let Some(k) = a.stiffness {
        v.push(Action::SetKnob(Knob::Stiffness, k));
    }
    if a.compact {
        v.push(Action::Compact);
    }
    if a.shear {
        v.push(Action::Shear);
    }
    v
}

fn branch(
    reader: &SessionReader,
    k: usize,
    new_dir: &Path,
    a: &ReplayArgs,
) -> Result<(), CliError> {
    match_threads(reader.manifest());
    let changes = changes_of(a);
    let frame = reader.frames().get(k).copied().ok_or_else(|| {
        CliError::Usage(format!(
            "--resume-frame {k}: session log '{}' holds {} frames (0 to {})",
            reader.log_path().display(),
            reader.frames().len(),
            reader.frames().len().saturating_sub(1)
        ))
    })?;
    let mut sim = fresh(reader)?;
    let rec = session::branch(reader, k, new_dir, &changes, &mut sim)?;
    let mut rec = Recording::continue_with(rec, &sim, RecordPolicy::default());
    if a.steps.is_none() && sim.phase_ended() {
        let _ = rec.finish(&mut sim);
        return Err(CliError::Usage(format!(
            "frame {k} (step {}) is at the end of its phase, so there is nothing to run on: add --shear or --compact, or --steps N (the branch folder '{}' holds the branch point only)",
            frame.step,
            new_dir.display()
        )));
    }
    let mut progress = BranchProgress(Progress::new(
        !a.json,
        indicatif::ProgressBar::new_spinner,
        "{spinner} branch [{elapsed_precise}] {msg}",
        indicatif::ProgressStyle::default_spinner(),
        None,
    ));
    let start = sim.world().step;
    let until = a.steps.map_or(Until::phase_end(), Until::steps);
    let trouble = match drive(&mut sim, until, &mut [&mut rec, &mut progress]) {
        Ok(_) => None,
        Err(DriveError::Step(e)) => Some(e),
        Err(DriveError::Observer(e)) => return Err(e),
    };
    progress.0.finish();
    let end = sim.world().step;
    let frames = {
        rec.sync(&mut sim)?;
        rec.frames()
    };
    let bytes = rec.log_bytes();
    rec.finish(&mut sim)?;
    if let Some(source) = trouble {
        return Err(CliError::BranchStopped {
            dir: new_dir.to_path_buf(),
            source,
        });
    }
    let changes_text: Vec<String> = changes.iter().map(Action::to_string).collect();
    if a.json {
        println!(
            "{}",
            serde_json::json!({
                "branch": new_dir.display().to_string(),
                "parent": reader.dir().display().to_string(),
                "frame_index": k,
                "from_step": frame.step,
                "changes": changes,
                "steps_run": end - start,
                "end_step": end,
                "frames": frames,
                "log_bytes": bytes,
            })
        );
    } else {
        println!(
            "branched {} from {} frame {k} (step {}), changes: {}; ran {} steps to step {end}; {frames} frames, {bytes} bytes of log",
            new_dir.display(),
            reader.dir().display(),
            frame.step,
            if changes_text.is_empty() {
                "none".into()
            } else {
                changes_text.join(", ")
            },
            end - start
        );
    }
    Ok(())
}

/// The progress of a branch on a terminal: the step, phase and strain every 20 steps.
struct BranchProgress(Progress);

impl Observer<Simulation, CliError> for BranchProgress {
    fn observe(
        &mut self,
        sim: &mut Simulation,
        _: &StepReport,
    ) -> Result<ControlFlow<()>, CliError> {
        if self.0.is_bar() && sim.world().step.is_multiple_of(20) {
            let phase = sim
                .phase()
                .map_or(PhaseName::Idle, |p| PhaseName::of(p.kind));
            let msg = format!(
                "step {}  {phase}  εyy {:.4}",
                sim.world().step,
                sim.strains().yy
            );
            self.0.show(msg, None);
        }
        Ok(ControlFlow::Continue(()))
    }
}
