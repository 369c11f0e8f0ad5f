//! Replay, verification, resumption and branching, generic over any simulation that
//! implements [`Replayable`]; each is a [`walk`] over the log's entries.

use super::reader::FrameInfo;
use super::walk::{Visit, walk};
use super::{
    LogWarning, Manifest, Parent, Platform, Recorder, SessionError, SessionReader, state_hash,
};
use crate::contact::ContactSet;
use crate::sim::{Action, ActivePhase};
use crate::world::World;
use std::ops::ControlFlow;
use std::path::Path;

/// What a simulation must offer to be recorded and replayed from a session.
///
/// The contract: with the same build and thread count, a simulation built from the
/// manifest's scene, given the same actions at the same steps, goes through the same
/// states (equal [`Replayable::state_hash`]es) as when it was recorded.
pub trait Replayable {
    /// Applies a user action now (between steps), as during recording.
    fn apply(&mut self, action: &Action) -> Result<(), String>;
    /// Advances one time step; [`Replayable::current_step`] must grow by one.
    fn step(&mut self);
    /// The current world.
    fn world(&self) -> &World;
    /// The current contact set with its persistent state.
    fn contacts(&self) -> &ContactSet;
    /// The phase in progress, if any.
    fn phase(&self) -> Option<&ActivePhase>;
    /// Replaces the state by a recorded one (the step count is the world's).
    fn restore(&mut self, world: World, contacts: ContactSet, phase: Option<ActivePhase>);
    /// Steps done: the world's step count unless the simulation counts otherwise.
    fn current_step(&self) -> u64 {
        self.world().step
    }
    /// [`state_hash`] of the current world and contacts (what frames record).
    fn state_hash(&self) -> u64 {
        state_hash(self.world(), self.contacts())
    }
}

/// Where a verification found the first difference.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Divergence {
    /// Index of the frame (among the log's frames).
    pub frame_index: usize,
    /// Its step.
    pub step: u64,
    /// Recorded hash.
    pub expected: u64,
    /// Hash of the re-simulated state.
    pub found: u64,
}

/// The outcome of [`verify`].
#[derive(Clone, Debug, PartialEq)]
pub struct VerifyReport {
    /// Frames whose hash was compared (including the divergent one).
    pub frames_checked: usize,
    /// Step of the first frame whose re-simulated state differs, if any.
    pub first_divergence: Option<u64>,
    /// Details of that frame.
    pub divergence: Option<Divergence>,
    /// Step the re-simulation started from (0, or a branch's first frame).
    pub start_step: u64,
    /// Steps re-simulated.
    pub steps_simulated: u64,
    /// The log's warning, if it was read only up to a bad record.
    pub log_warning: Option<LogWarning>,
    /// Set when the recording platform (OS, architecture) differs from this one: bit
    /// identity is then not promised, so a divergence may not be a bug.
    pub platform_note: Option<String>,
}

impl VerifyReport {
    /// True if every checked frame matched.
    pub fn ok(&self) -> bool {
        self.first_divergence.is_none()
    }
}

/// Re-simulates a session and compares the state hash at every logged frame.
///
/// `sim` must be freshly built from `reader.manifest().scene` (same build and thread
/// count as the recording). A root session is re-simulated from there; a branch is
/// resumed from its first frame ([`resume_from`]) and re-simulated after it. Actions
/// are applied at their steps, in log order. Stops at the first divergent frame.
pub fn verify<S: Replayable>(
    reader: &SessionReader,
    sim: &mut S,
) -> Result<VerifyReport, SessionError> {
    let mut report = VerifyReport {
        frames_checked: 0,
        first_divergence: None,
        divergence: None,
        start_step: 0,
        steps_simulated: 0,
        log_warning: reader.warning().cloned(),
        platform_note: platform_note(reader.manifest()),
    };
    let played = replay(reader, sim, |sim, f| {
        report.frames_checked += 1;
        let found = sim.state_hash();
        if found == f.state_hash {
            return ControlFlow::Continue(());
        }
        report.first_divergence = Some(f.step);
        report.divergence = Some(Divergence {
            frame_index: f.index,
            step: f.step,
            expected: f.state_hash,
            found,
        });
        ControlFlow::Break(())
    })?;
    report.start_step = played.start_step;
    report.steps_simulated = played.steps_simulated;
    Ok(report)
}

/// How far a [`replay`] went.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Played {
    /// Step the re-simulation started from (0, or a branch's first frame).
    pub start_step: u64,
    /// Steps simulated.
    pub steps_simulated: u64,
    /// Step the simulation is at when the replay ended.
    pub end_step: u64,
}

/// Re-plays a session on `sim` (fresh, built from the manifest's scene): a root
/// session from the start, a branch from its first frame. Applies each logged action
/// at its step; at each logged frame, once the simulation has reached its step, calls
/// `on_frame` with the simulation and the frame, which may stop the replay. This is
/// what a `replay` command or a viewer drives; [`verify`] is built on it.
pub fn replay<S: Replayable>(
    reader: &SessionReader,
    sim: &mut S,
    mut on_frame: impl FnMut(&S, &FrameInfo) -> ControlFlow<()>,
) -> Result<Played, SessionError> {
    let start = if reader.manifest().parent.is_some() && !reader.frames().is_empty() {
        resume_from(reader, 0, sim)?;
        reader.frame_position(0)
    } else {
        0
    };
    let start_step = sim.current_step();
    let entries = start..reader.entries().len();
    let steps_simulated = walk(reader, sim, entries, true, |sim, v| {
        Ok::<_, SessionError>(match v {
            Visit::Frame(f) => on_frame(sim, f),
            Visit::Action { .. } => ControlFlow::Continue(()),
        })
    })?;
    Ok(Played {
        start_step,
        steps_simulated,
        end_step: sim.current_step(),
    })
}

/// Brings a fresh simulation (built from the manifest's scene) to frame `frame_index`:
/// applies every action logged before that frame, in order — they set what the state
/// does not hold (method, knobs, reference packing) — then restores the frame's state.
/// Returns the frame's step.
pub fn resume_from<S: Replayable>(
    reader: &SessionReader,
    frame_index: usize,
    sim: &mut S,
) -> Result<u64, SessionError> {
    let frame = reader.frame(frame_index)?;
    let before = 0..reader.frame_position(frame_index);
    walk(reader, sim, before, false, |_, _| {
        Ok::<_, SessionError>(ControlFlow::Continue(()))
    })?;
    sim.restore(frame.world, frame.contacts, frame.phase);
    Ok(frame.step)
}

/// Starts a new session in `new_dir` from frame `frame_index` of `reader`'s session,
/// with `changes` (e.g. `SetKnob`, `SetMethod`) applied there.
///
/// The new log holds the parent's actions before the frame, a copy of the frame, then
/// the changes at the frame's step, so it can be resumed and verified on its own; its
/// manifest names the parent. `sim` (fresh, built from the manifest's scene) is brought
/// to the branch point with the changes applied, ready to step; the returned recorder
/// continues the new session.
pub fn branch<S: Replayable>(
    reader: &SessionReader,
    frame_index: usize,
    new_dir: &Path,
    changes: &[Action],
    sim: &mut S,
) -> Result<Recorder, SessionError> {
    let frame = reader.frame(frame_index)?;
    let parent = reader.manifest();
    let mut manifest = Manifest::new(&parent.scene, parent.platform.threads);
    manifest.method = parent.method;
    manifest.parent = Some(Parent {
        session: reader.dir().display().to_string(),
        frame_index,
        step: frame.step,
        state_hash: frame.state_hash,
        changes: changes.to_vec(),
    });
    // The parent's actions before the frame: applied to `sim`, kept for the log.
    let mut before_actions = Vec::new();
    let before = 0..reader.frame_position(frame_index);
    walk(reader, sim, before, false, |_, v| {
        if let Visit::Action { step, action } = v {
            before_actions.push((step, *action));
        }
        Ok::<_, SessionError>(ControlFlow::Continue(()))
    })?;
    // The changes are tried before the folder exists: a refused one leaves nothing
    // behind, and its error names the change, not the parent's log.
    sim.restore(frame.world.clone(), frame.contacts.clone(), frame.phase);
    for c in changes {
        sim.apply(c).map_err(|reason| SessionError::BadChange {
            change: c.to_string(),
            reason,
        })?;
    }
    let mut rec = Recorder::create(new_dir, &manifest)?;
    for (step, action) in &before_actions {
        rec.record_action(*step, action)?;
    }
    rec.record_frame(
        frame.step,
        &frame.world,
        &frame.contacts,
        frame.phase.as_ref(),
    )?;
    for c in changes {
        rec.record_action(frame.step, c)?;
    }
    Ok(rec)
}

fn platform_note(m: &Manifest) -> Option<String> {
    let here = Platform::current(m.platform.threads);
    (here.os != m.platform.os || here.arch != m.platform.arch).then(|| {
        format!(
            "recorded on {}/{}, verified on {}/{}: bit identity is promised on the same platform only",
            m.platform.os, m.platform.arch, here.os, here.arch
        )
    })
}
