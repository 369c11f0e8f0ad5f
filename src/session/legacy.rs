//! Reading logs of session format 1: the record layout before phases carried a cap on
//! their duration (`EndCriteria::max_time`) and their start time. Postcard is not
//! self-describing, so a format-1 record is decoded with the old layout mirrored here
//! and converted: no time cap, start time unknown (unused without a time cap). Nothing
//! else changed between the formats; nothing here is written.

use super::log::Record;
use crate::contact::ContactSet;
use crate::effect::Effects;
use crate::math::Real;
use crate::shape::Family;
use crate::sim::{Action, ActivePhase, EndCriteria, MethodKind, Phase, PhaseKind};
use crate::solver::Knob;
use crate::world::World;
use serde::Deserialize;

/// `EndCriteria` of format 1.
#[derive(Clone, Copy, Deserialize)]
pub(super) struct EndV1 {
    kinetic_energy: Real,
    packing_fraction_change: Real,
    window: Real,
    vertical_strain: Real,
    max_steps: u64,
}

impl From<EndV1> for EndCriteria {
    fn from(e: EndV1) -> EndCriteria {
        EndCriteria {
            kinetic_energy: e.kinetic_energy,
            packing_fraction_change: e.packing_fraction_change,
            window: e.window,
            vertical_strain: e.vertical_strain,
            max_steps: e.max_steps,
            max_time: None,
        }
    }
}

/// `Phase` of format 1.
#[derive(Clone, Copy, Deserialize)]
pub(super) struct PhaseV1 {
    kind: PhaseKind,
    effects: Effects,
    end: EndV1,
}

/// `Action` of format 1 (the same variants in the same order).
#[derive(Clone, Copy, Deserialize)]
pub(super) enum ActionV1 {
    SetEta(Real),
    SetFamily(Family),
    Compact,
    Shear,
    SetMethod(MethodKind),
    SetKnob(Knob, Real),
    StartPhase(PhaseV1),
}

impl From<ActionV1> for Action {
    fn from(a: ActionV1) -> Action {
        match a {
            ActionV1::SetEta(e) => Action::SetEta(e),
            ActionV1::SetFamily(f) => Action::SetFamily(f),
            ActionV1::Compact => Action::Compact,
            ActionV1::Shear => Action::Shear,
            ActionV1::SetMethod(k) => Action::SetMethod(k),
            ActionV1::SetKnob(k, v) => Action::SetKnob(k, v),
            ActionV1::StartPhase(p) => Action::StartPhase(Phase {
                kind: p.kind,
                effects: p.effects,
                end: p.end.into(),
            }),
        }
    }
}

/// `ActivePhase` of format 1.
#[derive(Clone, Copy, Deserialize)]
pub(super) struct ActivePhaseV1 {
    kind: PhaseKind,
    effects: Effects,
    end: EndV1,
    start_step: u64,
    reference: (Real, Real),
    last_rho: Real,
    last_check: Real,
    done: bool,
    capped: bool,
}

impl From<ActivePhaseV1> for ActivePhase {
    fn from(p: ActivePhaseV1) -> ActivePhase {
        ActivePhase {
            kind: p.kind,
            effects: p.effects,
            end: p.end.into(),
            start_step: p.start_step,
            reference: p.reference,
            last_rho: p.last_rho,
            last_check: p.last_check,
            done: p.done,
            capped: p.capped,
            start_time: 0.0,
        }
    }
}

/// `Record` of format 1.
#[allow(clippy::large_enum_variant)]
#[derive(Deserialize)]
pub(super) enum RecordV1 {
    Action {
        step: u64,
        action: ActionV1,
    },
    Frame {
        step: u64,
        state_hash: u64,
        world: World,
        contacts: ContactSet,
        phase: Option<ActivePhaseV1>,
    },
}

impl From<RecordV1> for Record {
    fn from(r: RecordV1) -> Record {
        match r {
            RecordV1::Action { step, action } => Record::Action {
                step,
                action: action.into(),
            },
            RecordV1::Frame {
                step,
                state_hash,
                world,
                contacts,
                phase,
            } => Record::Frame {
                step,
                state_hash,
                world,
                contacts,
                phase: phase.map(Into::into),
            },
        }
    }
}
