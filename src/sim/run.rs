//! The one run loop: [`drive`] steps a [`Stepper`] until an [`Until`] condition holds,
//! checks every step for non-finite values, and hands each good step to a list of
//! [`Observer`]s.
//!
//! Every way of running a simulation goes through [`drive`]: `grains run` (a scene's
//! phases, through `study::run_case`), `grains snapshot`, a session's replay, resume,
//! branch and verification, and the explorer's worker (one frame's batch of steps).
//! What they differ in is said by their stop condition and their observers — a
//! progress bar, the metrics writer, the session recorder, the summary tally — not by
//! a loop of their own.
//!
//! The order is fixed and is what makes runs repeatable: before each step the stop
//! condition is checked (so a condition already met steps nothing); the step; the
//! non-finite check (a step that went non-finite stops the loop with
//! [`StepError::NonFinite`] before any observer sees it); the physics check (an overlap
//! beyond [`MAX_OVERLAP`] or a packing fraction outside (0, 1) stops it with
//! [`StepError::Overlap`] or [`StepError::PackingFraction`]); then every observer in list
//! order, each of which may ask to stop after this step. Observers only read the
//! simulation or write files: measuring never changes a trajectory, so the steps done
//! are the same whatever is observed.
//!
//! What this module does not do: it knows no files, terminals or sessions; the
//! observers live in the layers that own what they write (`session`, `study`, `cli`).

use super::Simulation;
use crate::solver::StepReport;
use std::ops::ControlFlow;
use std::time::Instant;

/// Something [`drive`] can step: the simulation, or a wrapper around it.
pub trait Stepper {
    /// Advances one time step and says how it went.
    fn step(&mut self) -> StepReport;
    /// Steps done so far (read by [`Until::step`] and its stall check only).
    fn current_step(&self) -> u64;
    /// True once the current phase has ended (or there is no phase to run).
    fn phase_ended(&self) -> bool;
    /// What went physically wrong in the last step, if anything (see
    /// [`Simulation::trouble`]); checked by [`drive`] after the non-finite check.
    fn trouble(&self) -> Option<StepError> {
        None
    }
}

impl Stepper for Simulation {
    fn step(&mut self) -> StepReport {
        Simulation::step(self)
    }

    fn current_step(&self) -> u64 {
        self.world().step
    }

    fn phase_ended(&self) -> bool {
        self.phase().is_none_or(|p| p.done)
    }

    fn trouble(&self) -> Option<StepError> {
        Simulation::trouble(self)
    }
}

/// Largest interpenetration a run may reach (in ⟨d⟩) before it is stopped as gone
/// wrong: a tenth of a diameter is far beyond what either method leaves when its step
/// suits the scene (CD's step control holds 5e-4, MD's soft contacts ~1e-3 at
/// kn/p0 = 1e4), and reached only when a step is far too coarse.
pub const MAX_OVERLAP: crate::math::Real = 0.1;

/// When [`drive`] stops: as soon as any condition set holds, checked before each step.
/// With none set it runs until an observer asks to stop.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Until {
    /// The current phase has ended ([`Stepper::phase_ended`]).
    pub phase_end: bool,
    /// This many steps were done by this call.
    pub steps: Option<u64>,
    /// The step count reached this step ([`Stepper::current_step`]); a step that does
    /// not advance the count is then an error ([`StepError::Stalled`]), since the
    /// target would never be reached.
    pub step: Option<u64>,
    /// This instant has passed (a frame's time budget).
    pub deadline: Option<Instant>,
}

impl Until {
    /// Until the current phase ends.
    pub fn phase_end() -> Until {
        Until {
            phase_end: true,
            ..Until::default()
        }
    }

    /// Until `n` steps are done.
    pub fn steps(n: u64) -> Until {
        Until {
            steps: Some(n),
            ..Until::default()
        }
    }

    /// Until the step count reaches `target`.
    pub fn step(target: u64) -> Until {
        Until {
            step: Some(target),
            ..Until::default()
        }
    }

    /// Also stop once the current phase ends.
    pub fn or_phase_end(self) -> Until {
        Until {
            phase_end: true,
            ..self
        }
    }

    /// Also stop once `deadline` has passed.
    pub fn or_deadline(self, deadline: Instant) -> Until {
        Until {
            deadline: Some(deadline),
            ..self
        }
    }

    fn reached<S: Stepper + ?Sized>(&self, sim: &S, ran: u64) -> bool {
        self.steps.is_some_and(|n| ran >= n)
            || self.step.is_some_and(|t| sim.current_step() >= t)
            || self.deadline.is_some_and(|d| Instant::now() >= d)
            || (self.phase_end && sim.phase_ended())
    }
}

/// Called by [`drive`] after each step that went well.
pub trait Observer<S: ?Sized, E> {
    /// Looks at the state after a step (`report` is that step's): records, writes,
    /// shows. `Break` stops the run after this step (the other observers still see
    /// it); an error stops it at once.
    fn observe(&mut self, sim: &mut S, report: &StepReport) -> Result<ControlFlow<()>, E>;
}

/// What went wrong with a step.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum StepError {
    /// A position, velocity or force became non-finite.
    #[error(
        "numerical trouble at step {step}: a non-finite position, velocity or force appeared; try a smaller time step"
    )]
    NonFinite {
        /// The step that went non-finite.
        step: u64,
    },
    /// The largest interpenetration passed [`MAX_OVERLAP`].
    #[error(
        "the run went wrong at step {step}: grains overlap by {overlap:.2e} ⟨d⟩, beyond {bound} ⟨d⟩; the time step is too large for this scene (lower --dt, or with MD raise the stiffness)"
    )]
    Overlap {
        /// The step.
        step: u64,
        /// The largest overlap (⟨d⟩).
        overlap: crate::math::Real,
        /// The bound (⟨d⟩).
        bound: crate::math::Real,
    },
    /// The packing fraction left (0, 1).
    #[error(
        "the run went wrong at step {step}: the packing fraction is {rho:.4}, outside (0, 1); the time step is too large for this scene (lower --dt)"
    )]
    PackingFraction {
        /// The step.
        step: u64,
        /// The packing fraction.
        rho: crate::math::Real,
    },
    /// Driving to a target step, a step did not advance the step count.
    #[error("the simulation did not advance past step {step} when stepped")]
    Stalled {
        /// The step it stayed at.
        step: u64,
    },
}

/// Why [`drive`] stopped before its condition: a step went wrong, or an observer failed.
#[derive(Debug, thiserror::Error)]
pub enum DriveError<E> {
    /// A step went wrong.
    #[error(transparent)]
    Step(StepError),
    /// An observer failed.
    #[error(transparent)]
    Observer(E),
}

impl<E> DriveError<E> {
    /// One error: the observer's as it is, a step's through `f` (which says where).
    pub fn with(self, f: impl FnOnce(StepError) -> E) -> E {
        match self {
            DriveError::Step(e) => f(e),
            DriveError::Observer(e) => e,
        }
    }
}

/// How a [`drive`] went.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Ran {
    /// Steps done.
    pub steps: u64,
    /// The last step's report, if a step was done.
    pub last: Option<StepReport>,
    /// True if an observer asked to stop (rather than the [`Until`] condition).
    pub stopped: bool,
}

/// Steps `sim` until `until` holds (checked before each step) or an observer asks to
/// stop, checking each step for non-finite values and then calling `observers` in
/// order. See the module docs for the order and why it is fixed.
pub fn drive<S: Stepper + ?Sized, E>(
    sim: &mut S,
    until: Until,
    observers: &mut [&mut dyn Observer<S, E>],
) -> Result<Ran, DriveError<E>> {
    let mut ran = Ran::default();
    loop {
        if until.reached(sim, ran.steps) {
            return Ok(ran);
        }
        let before = until.step.map(|_| sim.current_step());
        let report = sim.step();
        ran.steps += 1;
        ran.last = Some(report);
        if report.non_finite {
            return Err(DriveError::Step(StepError::NonFinite { step: report.step }));
        }
        if let Some(e) = sim.trouble() {
            return Err(DriveError::Step(e));
        }
        if let Some(step) = before
            && sim.current_step() <= step
        {
            return Err(DriveError::Step(StepError::Stalled { step }));
        }
        let mut stop = false;
        for o in observers.iter_mut() {
            stop |= o
                .observe(sim, &report)
                .map_err(DriveError::Observer)?
                .is_break();
        }
        if stop {
            ran.stopped = true;
            return Ok(ran);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Counts steps; goes non-finite at `bad`, stops counting at `stall`, overlaps
    /// beyond the bound from `overlap` on.
    struct Counter {
        step: u64,
        bad: Option<u64>,
        stall: Option<u64>,
        done_at: u64,
        overlap: Option<u64>,
    }

    impl Stepper for Counter {
        fn step(&mut self) -> StepReport {
            if self.stall != Some(self.step) {
                self.step += 1;
            }
            StepReport {
                step: self.step,
                non_finite: self.bad == Some(self.step),
                ..StepReport::default()
            }
        }
        fn current_step(&self) -> u64 {
            self.step
        }
        fn phase_ended(&self) -> bool {
            self.step >= self.done_at
        }
        fn trouble(&self) -> Option<StepError> {
            self.overlap
                .filter(|&k| self.step >= k)
                .map(|_| StepError::Overlap {
                    step: self.step,
                    overlap: 0.5,
                    bound: MAX_OVERLAP,
                })
        }
    }

    fn counter() -> Counter {
        Counter {
            step: 0,
            bad: None,
            stall: None,
            done_at: 10,
            overlap: None,
        }
    }

    /// Remembers the steps it saw; asks to stop at `stop_at`.
    struct Seen(Vec<u64>, Option<u64>);

    impl Observer<Counter, String> for Seen {
        fn observe(&mut self, _: &mut Counter, r: &StepReport) -> Result<ControlFlow<()>, String> {
            self.0.push(r.step);
            Ok(if self.1 == Some(r.step) {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            })
        }
    }

    #[test]
    fn conditions_are_checked_before_each_step() {
        let mut c = counter();
        let ran = drive::<_, String>(&mut c, Until::phase_end(), &mut []).unwrap();
        assert_eq!((ran.steps, c.step), (10, 10));
        // Already met: nothing is stepped.
        let ran = drive::<_, String>(&mut c, Until::phase_end(), &mut []).unwrap();
        assert_eq!(ran.steps, 0);
        let ran = drive::<_, String>(&mut c, Until::steps(3), &mut []).unwrap();
        assert_eq!((ran.steps, c.step), (3, 13));
        let ran = drive::<_, String>(&mut c, Until::step(20), &mut []).unwrap();
        assert_eq!((ran.steps, c.step), (7, 20));
        let ran = drive::<_, String>(&mut c, Until::steps(5).or_deadline(Instant::now()), &mut [])
            .unwrap();
        assert_eq!(ran.steps, 0, "a deadline passed steps nothing");
    }

    #[test]
    fn every_observer_sees_the_step_an_observer_stops_at() {
        let mut c = counter();
        let (mut a, mut b) = (Seen(Vec::new(), Some(4)), Seen(Vec::new(), None));
        let ran = drive(&mut c, Until::default(), &mut [&mut a, &mut b]).unwrap();
        assert!(ran.stopped);
        assert_eq!(a.0, vec![1, 2, 3, 4]);
        assert_eq!(b.0, a.0);
    }

    #[test]
    fn a_non_finite_step_stops_before_the_observers_and_a_stall_is_an_error() {
        let mut c = Counter {
            bad: Some(3),
            ..counter()
        };
        let mut a = Seen(Vec::new(), None);
        let e = drive(&mut c, Until::phase_end(), &mut [&mut a]).unwrap_err();
        assert!(matches!(
            e,
            DriveError::Step(StepError::NonFinite { step: 3 })
        ));
        assert_eq!(a.0, vec![1, 2]);
        let mut c = Counter {
            stall: Some(2),
            ..counter()
        };
        let e = drive::<_, String>(&mut c, Until::step(5), &mut []).unwrap_err();
        assert!(matches!(
            e,
            DriveError::Step(StepError::Stalled { step: 2 })
        ));
    }

    #[test]
    fn a_step_gone_wrong_stops_the_run_before_the_observers_and_says_what_broke() {
        let mut c = Counter {
            overlap: Some(4),
            ..counter()
        };
        let mut a = Seen(Vec::new(), None);
        let e = drive(&mut c, Until::phase_end(), &mut [&mut a]).unwrap_err();
        assert_eq!(a.0, vec![1, 2, 3], "no observer sees the step gone wrong");
        let DriveError::Step(e) = e else {
            panic!("a step error")
        };
        let why = e.to_string();
        assert!(
            why.contains("step 4") && why.contains("overlap") && why.contains("--dt"),
            "names the step, what broke and the knob: {why}"
        );
    }
}
