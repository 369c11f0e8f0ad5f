//! The accuracy study's per-step check of CD's solve: at a few strains of the shear,
//! the step that the case's own settings take from the current state against a solve
//! of the same step converged far tighter (norm [`REFERENCE_TOLERANCE`], or the
//! tightest reached within [`REFERENCE_SWEEPS`] sweeps). Both steps are taken on forks
//! of the state ([`Simulation::fork`]), so the case's own trajectory is untouched and
//! its bits do not depend on whether it is checked.
//!
//! What this module does not do: MD has no iterative solve, so MD cases are not
//! checked; and it compares one step's impulses, not trajectories (the study compares
//! those, through the cases' summaries).

use super::{Case, CaseError};
use crate::sim::run::Observer;
use crate::sim::{PhaseName, Simulation};
use crate::solver::cd::CdParams;
use crate::solver::{Method, StepReport};
use serde::{Deserialize, Serialize};
use std::ops::ControlFlow;

/// The norm the reference solve of a checked step aims at.
pub const REFERENCE_TOLERANCE: f64 = 1e-10;

/// The most sweeps the reference solve of a checked step may take.
pub const REFERENCE_SWEEPS: u32 = 100_000;

/// One checked step: its impulses with the case's settings against the reference
/// solve of the same step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ImpulseCheck {
    /// Vertical strain of the shear when the step was checked.
    pub strain: f64,
    /// The step checked (the one after this step number).
    pub step: u64,
    /// Contact points in the step.
    pub points: usize,
    /// `‖p − p*‖ / ‖p*‖` over every point's normal and tangential impulse, `p*` the
    /// reference's (0 when no point carries an impulse).
    pub error: f64,
    /// Sweeps the case's settings took.
    pub iterations: u32,
    /// The norm they reached.
    pub residual: f64,
    /// Sweeps the reference took.
    pub reference_iterations: u32,
    /// The norm it reached.
    pub reference_residual: f64,
    /// Whether it reached [`REFERENCE_TOLERANCE`].
    pub reference_converged: bool,
}

/// The run-loop observer that checks the step after each of `strains` is passed.
#[derive(Debug)]
pub struct ImpulseProbe {
    strains: Vec<f64>,
    next: usize,
    checks: Vec<ImpulseCheck>,
}

impl ImpulseProbe {
    /// A probe that checks once the shear's vertical strain passes each of `strains`.
    pub fn new(mut strains: Vec<f64>) -> ImpulseProbe {
        strains.sort_by(f64::total_cmp);
        ImpulseProbe {
            strains,
            next: 0,
            checks: Vec::new(),
        }
    }

    /// The checks made so far.
    pub fn into_checks(self) -> Vec<ImpulseCheck> {
        self.checks
    }
}

/// The step from `sim`'s state with its own CD settings against the reference solve
/// of the same step; None for MD.
pub fn check_step(sim: &Simulation) -> Result<Option<ImpulseCheck>, CaseError> {
    let Method::Cd(own) = sim.config().method else {
        return Ok(None);
    };
    let reference = CdParams {
        tolerance: REFERENCE_TOLERANCE,
        max_iterations: REFERENCE_SWEEPS,
        ..own
    };
    let mut a = sim.fork(&Method::Cd(own))?;
    let mut b = sim.fork(&Method::Cd(reference))?;
    let ra: StepReport = a.step();
    let rb: StepReport = b.step();
    // Both forks detect from the same state, so they hold the same points; match them
    // by key all the same.
    let (pa, pb) = (a.contacts(), b.contacts());
    let (mut diff, mut norm) = (0.0, 0.0);
    let mut j = 0;
    for (i, p) in pb.points.iter().enumerate() {
        while j < pa.points.len() && pa.points[j].key < p.key {
            j += 1;
        }
        let (n, t) = (pb.state[i].normal_impulse, pb.state[i].tangent_impulse);
        let (n_own, t_own) = match pa.points.get(j) {
            Some(q) if q.key == p.key => (pa.state[j].normal_impulse, pa.state[j].tangent_impulse),
            _ => (0.0, 0.0),
        };
        diff += (n_own - n).powi(2) + (t_own - t).powi(2);
        norm += n * n + t * t;
    }
    Ok(Some(ImpulseCheck {
        strain: sim.strains().yy,
        step: sim.world().step,
        points: pb.points.len(),
        error: if norm > 0.0 {
            (diff / norm).sqrt()
        } else {
            0.0
        },
        iterations: ra.iterations,
        residual: ra.residual,
        reference_iterations: rb.iterations,
        reference_residual: rb.residual,
        reference_converged: rb.converged,
    }))
}

impl Observer<Case, CaseError> for ImpulseProbe {
    fn observe(&mut self, case: &mut Case, _: &StepReport) -> Result<ControlFlow<()>, CaseError> {
        let sim = case.sim();
        let shear = sim
            .phase()
            .is_some_and(|p| PhaseName::of(p.kind) == PhaseName::Shear);
        if !shear || self.next >= self.strains.len() {
            return Ok(ControlFlow::Continue(()));
        }
        let eps = sim.strains().yy;
        if eps < self.strains[self.next] {
            return Ok(ControlFlow::Continue(()));
        }
        while self.next < self.strains.len() && self.strains[self.next] <= eps {
            self.next += 1;
        }
        if let Some(c) = check_step(sim)? {
            self.checks.push(c);
        }
        Ok(ControlFlow::Continue(()))
    }
}
