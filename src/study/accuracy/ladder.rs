//! The knobs of the accuracy study ([`Ladder`]): each knob's values, loosest first,
//! how it is read from and set in a method's parameters, and how its values are
//! written. It builds no case and reads no summary (the parent module does).

use crate::math::Real;
use crate::scene::Method;
use crate::sim::MethodKind;
use crate::solver::cd::CdParams;
use crate::solver::md::MdParams;

/// A knob varied over a ladder of values.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Ladder {
    /// CD: NLGS tolerance.
    CdTolerance,
    /// CD: time step (t0).
    CdTimeStep,
    /// CD: most NLGS sweeps per step.
    CdSweepCap,
    /// MD: kn / p0.
    MdStiffness,
    /// MD: time step as a fraction of the contact time.
    MdTimeStep,
    /// CD: the largest ω of the sweeps' adaptive over-relaxation (a speed knob: it
    /// should cost no accuracy, which this ladder measures). Not in the default list,
    /// so that a study planned before it keeps its cases; `--ladders cd-relaxation`.
    CdRelaxation,
    /// CD: where overlaps are corrected, 1 on the positions (`split_correction`), 0 on
    /// the velocities (the default, and the reference with the cap raised). Not in the
    /// default list; `--ladders cd-correction`.
    CdCorrection,
    /// CD: a conjugate-gradient step after each sweep (`nncg`), 1 on, 0 off (the
    /// default, and the reference with the cap raised): a speed knob, which should cost
    /// no accuracy. Not in the default list; `--ladders cd-nncg`.
    CdNncg,
}

/// What `grains accuracy` takes as the default list of ladders.
pub const ALL_LADDERS: [Ladder; 5] = [
    Ladder::CdTolerance,
    Ladder::CdTimeStep,
    Ladder::CdSweepCap,
    Ladder::MdStiffness,
    Ladder::MdTimeStep,
];

/// Every ladder, in the order of tables and figures: the default ones, then those run
/// only when asked for.
pub const LADDERS: [Ladder; 8] = [
    Ladder::CdTolerance,
    Ladder::CdTimeStep,
    Ladder::CdSweepCap,
    Ladder::CdRelaxation,
    Ladder::MdStiffness,
    Ladder::MdTimeStep,
    // Last, so that the figures drawn before them keep their colours.
    Ladder::CdCorrection,
    Ladder::CdNncg,
];

impl Ladder {
    /// The name on the command line and in the CSV.
    pub fn key(self) -> &'static str {
        match self {
            Ladder::CdTolerance => "cd-tolerance",
            Ladder::CdTimeStep => "cd-dt",
            Ladder::CdSweepCap => "cd-cap",
            Ladder::MdStiffness => "md-stiffness",
            Ladder::MdTimeStep => "md-dt",
            Ladder::CdRelaxation => "cd-relaxation",
            Ladder::CdCorrection => "cd-correction",
            Ladder::CdNncg => "cd-nncg",
        }
    }

    /// The ladder named `s` (its key).
    pub fn parse(s: &str) -> Option<Ladder> {
        LADDERS.into_iter().find(|l| l.key() == s.trim())
    }

    /// For people: the knob and its unit.
    pub fn label(self) -> &'static str {
        match self {
            Ladder::CdTolerance => "CD tolerance",
            Ladder::CdTimeStep => "CD time step (t0)",
            Ladder::CdSweepCap => "CD sweep cap",
            Ladder::MdStiffness => "MD kn/p0",
            Ladder::MdTimeStep => "MD time step (T_c)",
            Ladder::CdRelaxation => "CD relaxation (ω)",
            Ladder::CdCorrection => "CD overlap correction",
            Ladder::CdNncg => "CD conjugate steps",
        }
    }

    /// The method whose knob this is.
    pub fn method(self) -> MethodKind {
        match self {
            Ladder::CdTolerance
            | Ladder::CdTimeStep
            | Ladder::CdSweepCap
            | Ladder::CdRelaxation
            | Ladder::CdCorrection
            | Ladder::CdNncg => MethodKind::Cd,
            Ladder::MdStiffness | Ladder::MdTimeStep => MethodKind::Md,
        }
    }

    /// The values, loosest (cheapest) first. The CD time step runs from the largest
    /// allowed, the alert distance per t0 (a grain at the quasi-static speed scale
    /// must not cross it in one step), down to 2.5e-3 by halves.
    pub fn values(self, cd: &CdParams) -> Vec<Real> {
        match self {
            Ladder::CdTolerance => vec![1e-2, 1e-3, 1.666e-4, 1e-4, 1e-5, 1e-6],
            Ladder::CdTimeStep => {
                let mut v = vec![cd.alert];
                while *v.last().unwrap_or(&0.0) / 2.0 >= 2.5e-3 * (1.0 - 1e-9) {
                    let next = v.last().copied().unwrap_or(0.0) / 2.0;
                    v.push(next);
                }
                v
            }
            Ladder::CdSweepCap => vec![500.0, 2000.0, 10_000.0],
            Ladder::MdStiffness => vec![1e3, 1e4, 1e5, 1e6],
            Ladder::MdTimeStep => vec![1.0 / 10.0, 1.0 / 20.0, 1.0 / 40.0, 1.0 / 80.0],
            // Plain Gauss–Seidel (ω = 1) last: the reference, with the cap raised.
            Ladder::CdRelaxation => vec![1.5, 1.3, 1.0],
            // On the velocities (the default) last: the reference, with the cap raised.
            Ladder::CdCorrection => vec![1.0, 0.0],
            // Plain sweeps (the default) last: the reference, with the cap raised.
            Ladder::CdNncg => vec![1.0, 0.0],
        }
    }

    /// The value of this knob in `method` (None for the other method's).
    pub fn value_in(self, method: &Method) -> Option<Real> {
        match (self, method) {
            (Ladder::CdTolerance, Method::Cd(p)) => Some(p.tolerance),
            (Ladder::CdTimeStep, Method::Cd(p)) => Some(p.dt),
            (Ladder::CdSweepCap, Method::Cd(p)) => Some(p.max_iterations as Real),
            (Ladder::MdStiffness, Method::Md(p)) => Some(p.stiffness_ratio),
            (Ladder::MdTimeStep, Method::Md(p)) => Some(p.time_step_fraction),
            (Ladder::CdRelaxation, Method::Cd(p)) => Some(p.relaxation),
            (Ladder::CdCorrection, Method::Cd(p)) => Some(Real::from(u8::from(p.split_correction))),
            (Ladder::CdNncg, Method::Cd(p)) => Some(Real::from(u8::from(p.nncg))),
            _ => None,
        }
    }

    /// `method` with this knob set to `v`.
    pub(super) fn set(self, method: Method, v: Real) -> Method {
        match (self, method) {
            (Ladder::CdTolerance, Method::Cd(p)) => Method::Cd(CdParams { tolerance: v, ..p }),
            (Ladder::CdTimeStep, Method::Cd(p)) => Method::Cd(CdParams { dt: v, ..p }),
            (Ladder::CdSweepCap, Method::Cd(p)) => Method::Cd(CdParams {
                max_iterations: v.round() as u32,
                ..p
            }),
            (Ladder::MdStiffness, Method::Md(p)) => Method::Md(MdParams {
                stiffness_ratio: v,
                ..p
            }),
            (Ladder::MdTimeStep, Method::Md(p)) => Method::Md(MdParams {
                time_step_fraction: v,
                ..p
            }),
            (Ladder::CdRelaxation, Method::Cd(p)) => Method::Cd(CdParams { relaxation: v, ..p }),
            (Ladder::CdCorrection, Method::Cd(p)) => Method::Cd(CdParams {
                split_correction: v > 0.5,
                ..p
            }),
            (Ladder::CdNncg, Method::Cd(p)) => Method::Cd(CdParams { nncg: v > 0.5, ..p }),
            (_, m) => m,
        }
    }

    /// A value as it is written in folder names and tables.
    pub fn show(self, v: Real) -> String {
        match self {
            Ladder::CdSweepCap => format!("{v:.0}"),
            Ladder::MdTimeStep => format!("1/{:.0}", 1.0 / v),
            Ladder::CdTimeStep | Ladder::CdRelaxation => format!("{v}"),
            Ladder::CdCorrection if v > 0.5 => "positions".into(),
            Ladder::CdCorrection => "velocities".into(),
            Ladder::CdNncg if v > 0.5 => "nncg".into(),
            Ladder::CdNncg => "plain".into(),
            _ => format!("{v:e}"),
        }
    }
}
