//! The walk over a session's entries: the one loop that takes a simulation through a
//! recorded log, applying each logged action at its step and stopping at each frame.
//!
//! Everything that reads a log in order goes through [`walk`]: replay and verification
//! (which re-simulate the steps between entries), resuming and branching from a frame
//! (which only apply the actions before it: they set what a frame does not hold — the
//! method, the knobs, the reference packing), and the viewers that show frame after
//! frame (the GIF export, the explorer's playback). The steps themselves are done by
//! the run loop ([`crate::sim::run::drive`]). This module writes nothing.

use super::reader::{Entry, FrameInfo};
use super::{Replayable, SessionError, SessionReader};
use crate::sim::Action;
use crate::sim::run::{DriveError, Stepper, Until, drive};
use crate::solver::StepReport;
use std::ops::{ControlFlow, Range};

/// An entry a [`walk`] reached.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Visit<'a> {
    /// An action, just applied to the simulation at its step.
    Action {
        /// Steps done when it was applied.
        step: u64,
        /// The action.
        action: &'a Action,
    },
    /// A frame (the simulation has reached its step when re-simulating; its state is
    /// not restored: decode it with [`SessionReader::frame`] if needed).
    Frame(&'a FrameInfo),
}

/// Takes `sim` through `reader.entries()[entries]` in order: when `resimulate`, steps
/// it up to each entry's step first; applies each action (an action the simulation
/// refuses is [`SessionError::Replay`]); hands every entry to `visit`, which may stop
/// the walk. Returns the steps simulated.
pub fn walk<S: Replayable, E: From<SessionError>>(
    reader: &SessionReader,
    sim: &mut S,
    entries: Range<usize>,
    resimulate: bool,
    mut visit: impl FnMut(&mut S, Visit<'_>) -> Result<ControlFlow<()>, E>,
) -> Result<u64, E> {
    let mut steps = 0;
    for entry in &reader.entries()[entries] {
        if resimulate {
            steps += advance(reader, sim, entry)?;
        }
        let flow = match entry {
            Entry::Action {
                step,
                action,
                offset,
            } => {
                apply(reader, sim, *step, action, *offset)?;
                visit(
                    sim,
                    Visit::Action {
                        step: *step,
                        action,
                    },
                )?
            }
            Entry::Frame(f) => visit(sim, Visit::Frame(f))?,
        };
        if flow.is_break() {
            break;
        }
    }
    Ok(steps)
}

/// Applies a logged action (or a branch's change) to `sim`.
pub(super) fn apply<S: Replayable>(
    reader: &SessionReader,
    sim: &mut S,
    step: u64,
    action: &Action,
    offset: u64,
) -> Result<(), SessionError> {
    sim.apply(action).map_err(|reason| SessionError::Replay {
        file: reader.log_path().to_path_buf(),
        offset,
        step,
        reason,
    })
}

/// A [`Replayable`] as the run loop steps it. A replay repeats what was recorded,
/// steps that went non-finite included (the explorer records such a step before it
/// stops, and the session goes on after the action that follows), so its reports say
/// only the step reached.
struct Replaying<'a, S>(&'a mut S);

impl<S: Replayable> Stepper for Replaying<'_, S> {
    fn step(&mut self) -> StepReport {
        self.0.step();
        StepReport {
            step: self.0.current_step(),
            ..StepReport::default()
        }
    }

    fn current_step(&self) -> u64 {
        self.0.current_step()
    }

    fn phase_ended(&self) -> bool {
        self.0.phase().is_none_or(|p| p.done)
    }
}

/// Steps `sim` up to the entry's step; returns the steps done.
fn advance<S: Replayable>(
    reader: &SessionReader,
    sim: &mut S,
    entry: &Entry,
) -> Result<u64, SessionError> {
    let target = entry.step();
    let out_of_order = |current| SessionError::OutOfOrder {
        file: reader.log_path().to_path_buf(),
        offset: entry.offset(),
        step: target,
        current,
    };
    if sim.current_step() > target {
        return Err(out_of_order(sim.current_step()));
    }
    let ran = drive::<_, std::convert::Infallible>(
        &mut Replaying(&mut *sim),
        Until::step(target),
        &mut [],
    )
    .map_err(|e| match e {
        DriveError::Step(source) => SessionError::Step {
            file: reader.log_path().to_path_buf(),
            source,
        },
        DriveError::Observer(never) => match never {},
    })?;
    if sim.current_step() != target {
        return Err(out_of_order(sim.current_step()));
    }
    Ok(ran.steps)
}
