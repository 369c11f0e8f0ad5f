//! [`ReplayEngine`]: a recorded session served to the explorer as an [`Engine`], so
//! the same worker, model and views that show a live run show a recording.
//!
//! A "step" of this engine is the next recorded frame, and [`Engine::seek`] jumps to
//! any frame. Each frame is decoded from the log when shown (full exact state) into a
//! [`Simulation`] built from the manifest's scene, which holds the settings the
//! recording had at that frame (method, knobs, family): the logged actions before the
//! frame are applied to it in order, as `session::resume_from` does — going forward
//! applies only the actions passed, going back rebuilds it only if an action lies in
//! between. Gauges come from `gauges.csv` when it has a row at the frame's step;
//! otherwise (frames and rows are written at different periods) they are computed from
//! the frame's state, which gives what the recording would have written, since
//! measuring is read-only. The sin φ–εq curve is the recorded rows of the current
//! shear up to the frame, the same curve the live explorer drew.
//!
//! This module never steps physics, never writes to the session and knows nothing about
//! terminals.

use super::engine::{Engine, Position};
use crate::measure::Gauges;
use crate::scene::{PhaseKind, Scene};
use crate::session::{
    GaugeTable, LogProblem, SessionError, SessionReader, Visit, read_gauges, walk,
};
use crate::sim::{Action, SimError, Simulation, Snapshot};
use crate::solver::StepReport;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};

/// Why a session cannot be replayed in the explorer. Every message names the file.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// The session could not be opened or read.
    #[error(transparent)]
    Session(#[from] SessionError),
    /// The log holds no complete frame.
    #[error("session log '{0}' holds no complete frame to show")]
    NoFrames(PathBuf),
    /// The frame asked to open at is not in the session.
    #[error("frame {index} is not in the session '{dir}': it has frames 0 to {last}")]
    NoSuchFrame {
        /// The session folder.
        dir: PathBuf,
        /// The index asked for.
        index: usize,
        /// The last frame's index.
        last: usize,
    },
    /// The manifest's scene does not build.
    #[error("session manifest '{}': cannot build its scene: {source}", .file.display())]
    Scene {
        /// The manifest file.
        file: PathBuf,
        /// Why.
        #[source]
        source: SimError,
    },
}

/// What the explorer's model is told about a recording before it plays.
#[derive(Clone, Debug)]
pub struct ReplayInfo {
    /// The scene the session was recorded from.
    pub scene: Scene,
    /// The session folder.
    pub dir: PathBuf,
    /// Frames in the session.
    pub frames: usize,
    /// The frame shown first.
    pub start: usize,
    /// What was found wrong while reading (a torn or corrupt log, a bad gauges row),
    /// each naming the file; everything before the problem is shown.
    pub warnings: Vec<String>,
}

/// A recorded session played frame by frame (see the module docs).
pub struct ReplayEngine {
    reader: SessionReader,
    sim: Simulation,
    /// `reader.entries()[..applied]` have had their actions applied to `sim`.
    applied: usize,
    /// The step of the last action among those applied that starts a new curve (any
    /// action but a knob change, as in the live explorer).
    curve_start: Option<u64>,
    index: usize,
    table: GaugeTable,
    gauges: Gauges,
    failed: bool,
    notice: Option<String>,
    warnings: Vec<String>,
}

impl ReplayEngine {
    /// Opens the session in `dir` and shows frame `start` (default 0). A torn or
    /// corrupt log is not an error: the frames before the problem are played and
    /// [`ReplayInfo::warnings`] says what was ignored. A missing or unreadable
    /// `gauges.csv` is a warning too (the gauges are then computed from the frames).
    pub fn open(dir: &Path, start: Option<usize>) -> Result<ReplayEngine, ReplayError> {
        let reader = SessionReader::open(dir)?;
        let mut warnings = Vec::new();
        if let Some(w) = reader.warning() {
            let (kind, note) = if matches!(
                w.problem,
                LogProblem::TornHeader { .. } | LogProblem::TornPayload { .. }
            ) {
                ("torn", " (as a crash leaves it)")
            } else {
                ("corrupt", "")
            };
            // The problem itself is in `grains replay DIR --summary`.
            warnings.push(format!(
                "session log '{}' is {kind} at byte {}{note}: playing the {} complete frames before it",
                w.file.display(),
                w.offset,
                reader.frames().len()
            ));
        }
        let count = reader.frames().len();
        if count == 0 {
            return Err(ReplayError::NoFrames(reader.log_path().to_path_buf()));
        }
        let start = start.unwrap_or(0);
        if start >= count {
            return Err(ReplayError::NoSuchFrame {
                dir: dir.to_path_buf(),
                index: start,
                last: count - 1,
            });
        }
        let table = match read_gauges(dir) {
            Ok(t) => {
                warnings.extend(t.warning.clone());
                t
            }
            Err(e) => {
                warnings.push(format!("{e}; the gauges are computed from the frames"));
                GaugeTable::default()
            }
        };
        let sim = fresh(&reader)?;
        let mut engine = ReplayEngine {
            reader,
            sim,
            applied: 0,
            curve_start: None,
            index: 0,
            table,
            gauges: Gauges::default(),
            failed: false,
            notice: None,
            warnings,
        };
        engine.goto(start).map_err(|e| {
            ReplayError::Session(SessionError::Changed {
                file: engine.reader.log_path().to_path_buf(),
                problem: LogProblem::Invalid(e),
            })
        })?;
        Ok(engine)
    }

    /// What the model needs to know before playing.
    pub fn info(&self) -> ReplayInfo {
        ReplayInfo {
            scene: self.reader.manifest().scene.clone(),
            dir: self.reader.dir().to_path_buf(),
            frames: self.count(),
            start: self.index,
            warnings: self.warnings.clone(),
        }
    }

    /// The frame shown.
    pub fn index(&self) -> usize {
        self.index
    }

    /// True if the gauges of the frame shown are the recorded row of `gauges.csv`
    /// (false: computed from the frame's state).
    pub fn gauges_recorded(&self) -> bool {
        self.table.at(self.sim.world().step).is_some()
    }

    fn count(&self) -> usize {
        self.reader.frames().len()
    }

    /// Shows frame `k` (clamped to the last): decodes it, brings the settings to those
    /// in force at it, restores its state and takes its gauges. On an error nothing
    /// changes.
    fn goto(&mut self, k: usize) -> Result<(), String> {
        let k = k.min(self.count() - 1);
        let frame = self.reader.frame(k).map_err(|e| e.to_string())?;
        let pos = self.reader.frame_position(k);
        let entries = self.reader.entries();
        if pos < self.applied
            && entries[pos..self.applied]
                .iter()
                .any(|e| matches!(e, crate::session::Entry::Action { .. }))
        {
            // Settings cannot be undone: start again from the scene.
            self.sim = fresh(&self.reader).map_err(|e| e.to_string())?;
            self.applied = 0;
            self.curve_start = None;
        }
        let mut curve_start = self.curve_start;
        walk(
            &self.reader,
            &mut self.sim,
            self.applied.min(pos)..pos,
            false,
            |_, v| {
                if let Visit::Action { step, action } = v
                    && !matches!(action, Action::SetKnob(..))
                {
                    curve_start = Some(step);
                }
                Ok::<_, SessionError>(ControlFlow::Continue(()))
            },
        )
        .map_err(|e| e.to_string())?;
        self.curve_start = curve_start;
        self.applied = pos;
        self.sim.restore(frame.world, frame.contacts, frame.phase);
        self.index = k;
        self.gauges = match self.table.at(frame.step) {
            Some(row) => row.gauges.clone(),
            None => self.sim.gauges(),
        };
        Ok(())
    }
}

/// A fresh simulation of the session's scene.
fn fresh(reader: &SessionReader) -> Result<Simulation, ReplayError> {
    Simulation::new(&reader.manifest().scene).map_err(|source| ReplayError::Scene {
        file: reader.dir().join(crate::session::MANIFEST_FILE),
        source,
    })
}

impl Engine for ReplayEngine {
    /// The next frame (nothing at the last one).
    fn step(&mut self) -> StepReport {
        if !self.phase_done()
            && let Err(why) = self.goto(self.index + 1)
        {
            self.failed = true;
            self.notice = Some(format!("playback stopped: {why}"));
        }
        StepReport {
            step: self.sim.world().step,
            ..StepReport::default()
        }
    }

    fn apply(&mut self, a: Action) -> Result<(), String> {
        let _ = a;
        Err(format!(
            "a replay shows the recording as it was; to change it, branch from frame {}: grains replay {} --resume-frame {} --branch NEWDIR …",
            self.index,
            self.reader.dir().display(),
            self.index
        ))
    }

    fn snapshot(&self) -> Snapshot {
        self.sim.snapshot()
    }

    fn gauges(&mut self) -> Gauges {
        self.gauges.clone()
    }

    /// True at the last frame (or once a frame failed to decode): playback stops.
    fn phase_done(&self) -> bool {
        self.failed || self.index + 1 >= self.count()
    }

    fn save(&mut self) -> Result<PathBuf, String> {
        Err(format!(
            "a replay is read-only: the session is on disk in {}",
            self.reader.dir().display()
        ))
    }

    fn take_notice(&mut self) -> Option<String> {
        self.notice.take()
    }

    fn overlay(&mut self) -> Option<crate::render::overlay::StateOverlay> {
        Some(super::engine::overlay_of(&mut self.sim))
    }

    fn position(&self) -> Option<Position> {
        Some(Position {
            index: self.index,
            count: self.count(),
        })
    }

    fn seek(&mut self, index: usize) -> Result<(), String> {
        self.failed = false;
        self.goto(index)
            .map_err(|why| format!("cannot show frame {index}: {why}"))
    }

    fn chart(&mut self) -> Option<Vec<(f64, f64)>> {
        Some(self.curve(|g| g.sin_phi))
    }

    fn chart_walls(&mut self) -> Option<Vec<(f64, f64)>> {
        Some(self.curve(|g| g.sin_phi_walls))
    }
}

impl ReplayEngine {
    /// A gauge against εq over the shear up to the frame shown (empty outside
    /// shear), read from the gauge table.
    fn curve(&mut self, pick: fn(&Gauges) -> f64) -> Vec<(f64, f64)> {
        let shear = self
            .sim
            .phase()
            .is_some_and(|p| matches!(p.kind, PhaseKind::Shear { .. }));
        if !shear {
            return Vec::new();
        }
        let step = self.sim.world().step;
        let from = self.curve_start;
        let mut points = Vec::new();
        // The curve starts at the state the shear started from, at zero strain.
        if let Some(row) = from.and_then(|s| self.table.at(s)) {
            points.push((0.0, pick(&row.gauges)));
        }
        let rows = match from {
            Some(s) => self.table.between(s, step),
            None => &self.table.rows[..self.table.rows.partition_point(|r| r.step <= step)],
        };
        points.extend(rows.iter().map(|r| (r.strains.q, pick(&r.gauges))));
        if rows.last().is_none_or(|r| r.step != step) {
            points.push((self.sim.strains().q, pick(&self.gauges)));
        }
        points
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn demo() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/demo")
    }

    #[test]
    fn frames_play_in_order_and_seek_clamps_both_ways() {
        let mut e = ReplayEngine::open(&demo(), None).unwrap();
        let info = e.info();
        let last = info.frames - 1;
        assert!(last >= 8, "the demo has {} frames", info.frames);
        assert!(info.warnings.is_empty(), "{:?}", info.warnings);
        let steps: Vec<u64> = e.reader.frames().iter().map(|f| f.step).collect();
        assert_eq!(e.snapshot().step, steps[0]);
        for s in &steps[1..] {
            assert!(!e.phase_done());
            assert_eq!(e.step().step, *s);
        }
        assert!(e.phase_done());
        assert_eq!(e.step().step, *steps.last().unwrap(), "the end stays");
        e.seek(0).unwrap();
        assert_eq!(e.index(), 0);
        e.seek(999).unwrap();
        assert_eq!(e.index(), last);
    }

    #[test]
    fn settings_follow_the_log_when_seeking_back_across_an_action() {
        // The demo starts compaction at step 0 and shear after its compaction frames.
        let last = ReplayEngine::open(&demo(), None).unwrap().info().frames - 1;
        let mut e = ReplayEngine::open(&demo(), Some(last)).unwrap();
        assert_eq!(e.snapshot().phase.name(), "shear");
        e.seek(3).unwrap();
        assert_eq!(e.snapshot().phase.name(), "compaction");
        assert!(e.chart().unwrap().is_empty(), "no curve in compaction");
        e.seek(last).unwrap();
        let c = e.chart().unwrap();
        assert_eq!(c[0].0, 0.0, "the curve starts at zero strain");
        assert!(
            // εq = εyy − εxx need not grow monotonically (the lateral walls follow
            // the pressure), so only the curve's length and finiteness are checked.
            c.len() > 3 && c.iter().all(|p| p.0.is_finite() && p.1.is_finite()),
            "{c:?}"
        );
    }

    #[test]
    fn gauges_are_the_recorded_rows_and_computed_ones_agree_with_them() {
        let mut e = ReplayEngine::open(&demo(), None).unwrap();
        let table = read_gauges(&demo()).unwrap();
        let mut recorded = 0;
        for k in 0..e.info().frames {
            e.seek(k).unwrap();
            let step = e.snapshot().step;
            if let Some(row) = table.at(step) {
                recorded += 1;
                assert!(e.gauges_recorded());
                assert_eq!(e.gauges(), row.gauges, "frame {k}");
                // What the fallback would compute is what was recorded.
                let computed = e.sim.gauges();
                assert!(
                    (computed.sin_phi - row.gauges.sin_phi).abs() < 1e-12
                        && (computed.z - row.gauges.z).abs() < 1e-12
                        && (computed.packing_fraction - row.gauges.packing_fraction).abs() < 1e-12,
                    "frame {k}: {computed:?} vs {:?}",
                    row.gauges
                );
            } else {
                assert!(!e.gauges_recorded());
            }
        }
        assert!(recorded >= 5, "{recorded}");
    }
}
