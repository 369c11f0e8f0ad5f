//! The accuracy study: what each knob that trades accuracy for time does to the
//! results, measured. For one scene and a few shapes, the same packings (one per seed)
//! run on ladders of settings, one knob varied at a time with the others at the
//! scene's values ([`Ladder`]); each setting is compared with the reference of its
//! seed — the tightest value of its ladder, run with the sweep cap raised so that it
//! converges (for the tolerance, the next value too, used when the tightest still
//! stopped too many steps at the cap: [`AccuracyPlan::tolerance_fallback`]) — and the
//! differences are averaged over the seeds as a bias with its
//! standard error (paired by seed, so the sample's noise largely cancels).
//!
//! The cases are a study's like the sweep's ([`super::runner`]): one case per distinct
//! scene, so the default setting shared by every ladder of a method runs once.
//! Settings the solver refuses (an MD step beyond the stability limit) are found when
//! the case list is made, kept out of it and reported as refused.
//!
//! This module builds the case list and turns the finished cases' summaries into
//! [`AccuracyRow`]s; [`report`] writes them as the table, its CSV, the recommendation
//! and the Pareto figure. It runs nothing itself and prints nothing.

use super::runner::StudyCase;
use crate::math::Real;
use crate::scene::{Method, Scene};
use crate::shape::Family;
use crate::sim::{MethodKind, PhaseKind, Simulation};
use crate::solver::cd::CdParams;
use crate::solver::md::MdParams;
use serde_json::Value;
use std::collections::HashMap;

mod ladder;
pub mod report;

pub use ladder::{ALL_LADDERS, LADDERS, Ladder};

pub use report::{GOAL, REFERENCE_CAP_SHARE, csv, pareto_figure, recommendation, text_table};

/// A shape of the study: a family and its η.
pub type ShapeSpec = (Family, Real);

/// The shape as written in case names and tables: `disk`, `A0.3`.
pub fn shape_name((family, eta): ShapeSpec) -> String {
    if family == Family::Disk {
        "disk".into()
    } else {
        format!("{}{}", family.letter(), eta)
    }
}

/// What an accuracy study runs.
#[derive(Clone, Debug)]
pub struct AccuracyPlan {
    /// The scene every case starts from (compaction then shear), N applied.
    pub base: Scene,
    /// The shapes.
    pub shapes: Vec<ShapeSpec>,
    /// The seeds: one packing each, shared by every setting.
    pub seeds: Vec<u64>,
    /// The ladders run.
    pub ladders: Vec<Ladder>,
    /// The sweep cap of CD's references (the tightest tolerance and time step).
    pub reference_cap: u32,
    /// The tolerance ladder runs its next-tightest value as a reference too (with the
    /// cap raised), used when the tightest stopped [`REFERENCE_CAP_SHARE`] or more of
    /// its steps at the cap on some seed: on some steps of a sheared packing of
    /// trimers Gauss–Seidel stagnates at 1e-6 (its norm stays between 1e-6 and 1e-4
    /// from 20 000 to 400 000 sweeps), so no cap brings that share down, while at
    /// 1e-5 the same packing converges on nearly every step. Off only for a study
    /// planned before this fallback existed (read from its manifest), whose case list
    /// it keeps.
    pub tolerance_fallback: bool,
    /// The shear strains, as fractions of the final strain, after which a CD case's
    /// step is checked against a converged solve of the same step.
    pub check_fractions: Vec<Real>,
    /// Longest simulated time of a phase (t0): each case's phases are cut after
    /// `max_time / dt` steps (dt its own step), which replaces the scene's cap in
    /// steps (that would cut MD's finest steps before the end of the shear), so that a
    /// setting under which a compaction never settles (a loose tolerance, a small sweep
    /// cap) is reported as cut short instead of running to the scene's cap. Cut cases
    /// are done and flagged.
    pub max_time: Real,
}

/// One setting of the study for one shape and seed, and the case that runs it.
#[derive(Clone, Debug, PartialEq)]
pub struct Entry {
    /// Index into the plan's shapes.
    pub shape: usize,
    /// The seed.
    pub seed: u64,
    /// The ladder.
    pub ladder: Ladder,
    /// The knob's value.
    pub value: Real,
    /// True for the ladder's references (its tightest values, CD with the raised cap).
    pub reference: bool,
    /// The case's id (None when refused).
    pub case: Option<usize>,
    /// Why the solver refused the setting.
    pub refused: Option<String>,
}

/// The case list of a plan and what each entry of the ladders runs as.
#[derive(Clone, Debug)]
pub struct Layout {
    /// The distinct cases, in id order.
    pub cases: Vec<StudyCase>,
    /// Every (shape, seed, ladder, value) and its case.
    pub entries: Vec<Entry>,
}

impl AccuracyPlan {
    /// The CD parameters the ladders start from: the scene's, or the defaults.
    pub fn cd(&self) -> CdParams {
        match self.base.method {
            Method::Cd(p) => p,
            Method::Md(_) => CdParams::default(),
        }
    }

    /// The MD parameters the ladders start from: the scene's, or the defaults.
    pub fn md(&self) -> MdParams {
        match self.base.method {
            Method::Md(p) => p,
            Method::Cd(_) => MdParams::default(),
        }
    }

    /// The method a ladder varies, at the scene's settings.
    pub fn start(&self, ladder: Ladder) -> Method {
        match ladder.method() {
            MethodKind::Cd => Method::Cd(self.cd()),
            MethodKind::Md => Method::Md(self.md()),
        }
    }

    /// A ladder's values, loosest first, with the scene's own value among them.
    pub fn ladder_values(&self, ladder: Ladder) -> Vec<Real> {
        let mut v = ladder.values(&self.cd());
        if let Some(own) = ladder.value_in(&self.start(ladder))
            && !v.contains(&own)
        {
            v.push(own);
        }
        // Loosest first: larger tolerances and steps, smaller caps and stiffnesses.
        match ladder {
            Ladder::CdSweepCap | Ladder::MdStiffness => v.sort_by(Real::total_cmp),
            _ => v.sort_by(|a, b| b.total_cmp(a)),
        }
        v
    }

    /// A ladder's settings: each value, then its references (tightest first).
    pub fn settings(&self, ladder: Ladder) -> Vec<(Real, bool)> {
        let mut s: Vec<(Real, bool)> = self
            .ladder_values(ladder)
            .iter()
            .map(|&v| (v, false))
            .collect();
        s.extend(self.references(ladder).into_iter().map(|v| (v, true)));
        s
    }

    /// A ladder's candidate references: its tightest value, and for the tolerance the
    /// next one too ([`AccuracyPlan::tolerance_fallback`]), tightest first.
    pub fn references(&self, ladder: Ladder) -> Vec<Real> {
        let k = if ladder == Ladder::CdTolerance && self.tolerance_fallback {
            2
        } else {
            1
        };
        let v = self.ladder_values(ladder);
        v.iter().rev().take(k).copied().collect()
    }

    fn final_strain(&self) -> Real {
        self.base
            .phases
            .iter()
            .rev()
            .find(|p| matches!(p.kind, PhaseKind::Shear { .. }))
            .map_or(0.0, |p| p.end.vertical_strain)
    }

    /// The cases in a stable order and the entries that use them. A setting the solver
    /// refuses for a packing is an entry without a case; `Err` is a setting refused
    /// for another reason (bad input).
    pub fn layout(&self) -> Result<Layout, String> {
        let mut cases: Vec<StudyCase> = Vec::new();
        let mut by_text: HashMap<(String, String), usize> = HashMap::new();
        let mut entries = Vec::new();
        let strain = self.final_strain();
        let checks: Vec<Real> = self.check_fractions.iter().map(|f| f * strain).collect();
        for (si, &shape) in self.shapes.iter().enumerate() {
            for &seed in &self.seeds {
                for &ladder in &self.ladders {
                    let start = self.start(ladder);
                    for (value, reference) in self.settings(ladder) {
                        let mut method = ladder.set(start, value);
                        // CD's references run with the cap raised, except the cap
                        // ladder's, whose tightest value is the cap itself.
                        if let (true, Method::Cd(p)) = (reference, &mut method)
                            && ladder != Ladder::CdSweepCap
                        {
                            p.max_iterations = p.max_iterations.max(self.reference_cap);
                        }
                        let mut scene = self.base.clone();
                        (scene.family, scene.eta) = shape;
                        scene.seed = seed;
                        scene.method = method;
                        scene.name = format!("{}-accuracy", self.base.name);
                        let case_checks = match method {
                            Method::Cd(_) => checks.clone(),
                            Method::Md(_) => Vec::new(),
                        };
                        let key = (scene.to_toml(), format!("{case_checks:?}"));
                        let mut entry = Entry {
                            shape: si,
                            seed,
                            ladder,
                            value,
                            reference,
                            case: by_text.get(&key).copied(),
                            refused: None,
                        };
                        if entry.case.is_none() {
                            match time_step(&scene) {
                                Err(why) => {
                                    entry.refused = Some(why);
                                    entries.push(entry);
                                    continue;
                                }
                                Ok(dt) => cap_in_time(&mut scene, self.max_time, dt),
                            }
                            let id = cases.len();
                            let role = if reference {
                                "-ref".to_string()
                            } else {
                                String::new()
                            };
                            let setting = if method == start {
                                "default".to_string()
                            } else {
                                format!("{}{}{role}", ladder.key(), ladder.show(value))
                            };
                            let name = format!(
                                "{}-{}-{}-s{seed}",
                                shape_name(shape),
                                ladder.method().name(),
                                setting.replace('/', "_")
                            );
                            cases.push(StudyCase {
                                id,
                                name,
                                scene,
                                checks: case_checks,
                            });
                            by_text.insert(key, id);
                            entry.case = Some(id);
                        }
                        entries.push(entry);
                    }
                }
            }
        }
        Ok(Layout { cases, entries })
    }
}

/// The time step of `scene`'s method, or why the solver refuses it for its packing
/// (MD's step depends on the packing, whose masses are known once it is prepared).
fn time_step(scene: &Scene) -> Result<Real, String> {
    match scene.method {
        // CD's knobs are checked by the scene's own validation.
        Method::Cd(p) => Ok(p.dt),
        Method::Md(_) => Simulation::new(scene)
            .map(|s| s.integrator().time_step())
            .map_err(|e| e.to_string()),
    }
}

/// Cuts every phase of `scene` after `max_time` of simulated time at step `dt`, in
/// place of its cap in steps (an infinite `max_time` leaves the caps as they are).
fn cap_in_time(scene: &mut Scene, max_time: Real, dt: Real) {
    let steps = (max_time / dt).ceil();
    if steps.is_finite() && steps >= 1.0 {
        for p in &mut scene.phases {
            p.end.max_steps = steps as u64;
        }
    }
}

/// The quantities compared with the reference, as summary keys, and how they are
/// named in the table.
pub const COMPARED: [(&str, &str); 6] = [
    ("sin_phi_star", "sin φ*"),
    ("sin_phi_peak", "peak"),
    ("rho_iso", "ρ_iso"),
    ("rho_star", "ρ*"),
    ("z_star", "Z*"),
    ("m_star", "M*"),
];

/// A bias over seeds: the mean of `setting − reference` and its standard error.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Bias {
    /// Mean difference.
    pub mean: Real,
    /// Standard error of the mean (NaN with one seed).
    pub se: Real,
    /// Seeds it is over.
    pub seeds: usize,
}

impl Bias {
    /// The bias of paired differences `d` (None when empty).
    pub fn of(d: &[Real]) -> Option<Bias> {
        if d.is_empty() {
            return None;
        }
        let k = d.len() as Real;
        let mean = d.iter().sum::<Real>() / k;
        let se = if d.len() > 1 {
            (d.iter().map(|x| (x - mean).powi(2)).sum::<Real>() / (k - 1.0) / k).sqrt()
        } else {
            Real::NAN
        };
        Some(Bias {
            mean,
            se,
            seeds: d.len(),
        })
    }
}

/// One row of the accuracy table: a setting of one ladder for one shape, over the
/// seeds.
#[derive(Clone, Debug, PartialEq)]
pub struct AccuracyRow {
    /// The shape.
    pub shape: ShapeSpec,
    /// The ladder.
    pub ladder: Ladder,
    /// The knob's value.
    pub value: Real,
    /// The ladder's reference.
    pub reference: bool,
    /// The scene's own setting (the one every ladder of the method shares).
    pub default: bool,
    /// Why it was refused (then nothing else is filled in).
    pub refused: Option<String>,
    /// Mean over seeds of each [`COMPARED`] quantity.
    pub values: Vec<Option<Real>>,
    /// Bias against the reference of each [`COMPARED`] quantity.
    pub bias: Vec<Option<Bias>>,
    /// Mean of the largest interpenetration (⟨d⟩).
    pub max_overlap: Option<Real>,
    /// Mean of the stress balance over the shear window.
    pub stress_balance: Option<Real>,
    /// CD: mean relative impulse error of the checked steps against a converged solve.
    pub impulse_error: Option<Real>,
    /// Shear cost: wall seconds per unit vertical strain per 1 000 particles.
    pub cost: Option<Real>,
    /// Shear: mean NLGS sweeps per step (MD: 1).
    pub sweeps_per_step: Option<Real>,
    /// Share of all steps that ended at the sweep cap.
    pub cap_share: Option<Real>,
    /// Largest share at the cap among the seeds' runs of the reference used.
    pub reference_cap_share: Option<Real>,
    /// For a reference row: the ladder's differences are taken against it (the
    /// tightest candidate with less than [`REFERENCE_CAP_SHARE`] of its steps at the
    /// cap on every seed, or failing that the tightest).
    pub reference_used: bool,
    /// Mean wall seconds of a whole case.
    pub wall_seconds: Option<Real>,
    /// Seeds whose case was cut short: a phase stopped at its cap
    /// ([`AccuracyPlan::max_time`]) before its end criterion. Such a row is listed with
    /// its figures but neither plotted nor recommended.
    pub cut: usize,
}

/// True if a phase of the case stopped at its step cap.
fn was_cut(summary: &Value) -> bool {
    summary
        .get("capped_phases")
        .and_then(Value::as_array)
        .is_some_and(|a| !a.is_empty())
}

/// The shear phase's cost entry of a summary.
fn shear_cost(summary: &Value) -> Option<&Value> {
    summary
        .get("phases")?
        .as_array()?
        .iter()
        .find(|p| p.get("phase").and_then(Value::as_str) == Some("shear"))
}

fn num(v: &Value, key: &str) -> Option<Real> {
    v.get(key).and_then(Value::as_f64).filter(|x| x.is_finite())
}

fn mean(v: &[Real]) -> Option<Real> {
    (!v.is_empty()).then(|| v.iter().sum::<Real>() / v.len() as Real)
}

/// The shear's wall seconds per unit strain per 1 000 particles of a case.
fn cost_of(summary: &Value, strain: Real) -> Option<Real> {
    let n = num(summary, "n")?;
    let seconds = num(shear_cost(summary)?, "seconds")?;
    (strain > 0.0 && n > 0.0).then(|| seconds / strain / (n / 1000.0))
}

/// The mean impulse error of a case's checked steps.
fn impulse_error(summary: &Value) -> Option<Real> {
    let checks = summary.get("impulse_checks")?.as_array()?;
    mean(
        &checks
            .iter()
            .filter_map(|c| num(c, "error"))
            .collect::<Vec<_>>(),
    )
}

/// The table of a finished study: one row per (shape, ladder, value), in the layout's
/// order. `summaries[id]` is case `id`'s summary.
pub fn table(plan: &AccuracyPlan, layout: &Layout, summaries: &[Value]) -> Vec<AccuracyRow> {
    let strain = plan.final_strain();
    let mut rows: Vec<AccuracyRow> = Vec::new();
    for (si, &shape) in plan.shapes.iter().enumerate() {
        for &ladder in &plan.ladders {
            let start = plan.start(ladder);
            let of = |seed: u64, value: Real, reference: bool| {
                layout.entries.iter().find(|e| {
                    e.shape == si
                        && e.seed == seed
                        && e.ladder == ladder
                        && e.value == value
                        && e.reference == reference
                })
            };
            let summary = |seed: u64, value: Real| {
                of(seed, value, true)
                    .and_then(|e| e.case)
                    .and_then(|id| summaries.get(id))
            };
            // The largest share at the cap of a reference over the seeds, if every
            // seed has run it.
            let share = |value: Real| -> Option<Real> {
                plan.seeds.iter().try_fold(0.0, |m: Real, &seed| {
                    Some(m.max(num(summary(seed, value)?, "unconverged_fraction")?))
                })
            };
            let candidates = plan.references(ladder);
            let used = candidates
                .iter()
                .copied()
                .find(|&v| share(v).is_some_and(|s| s < REFERENCE_CAP_SHARE))
                .or(candidates.first().copied())
                .unwrap_or(0.0);
            for (value, reference) in plan.settings(ladder) {
                let mut row = AccuracyRow {
                    shape,
                    ladder,
                    value,
                    reference,
                    default: !reference && ladder.value_in(&start) == Some(value),
                    reference_used: reference && value == used,
                    refused: None,
                    values: Vec::new(),
                    bias: Vec::new(),
                    max_overlap: None,
                    stress_balance: None,
                    impulse_error: None,
                    cost: None,
                    sweeps_per_step: None,
                    cap_share: None,
                    reference_cap_share: None,
                    wall_seconds: None,
                    cut: 0,
                };
                let mut pairs: Vec<(&Value, Option<&Value>)> = Vec::new();
                for &seed in &plan.seeds {
                    let Some(e) = of(seed, value, reference) else {
                        continue;
                    };
                    if let Some(why) = &e.refused {
                        row.refused = Some(why.clone());
                        continue;
                    }
                    let Some(s) = e.case.and_then(|id| summaries.get(id)) else {
                        continue;
                    };
                    pairs.push((s, summary(seed, used)));
                }
                if pairs.is_empty() {
                    rows.push(row);
                    continue;
                }
                let over = |f: &dyn Fn(&Value) -> Option<Real>| {
                    mean(&pairs.iter().filter_map(|(s, _)| f(s)).collect::<Vec<_>>())
                };
                for (key, _) in COMPARED {
                    row.values.push(over(&|s| num(s, key)));
                    let d: Vec<Real> = pairs
                        .iter()
                        .filter_map(|(s, r)| Some(num(s, key)? - num((*r)?, key)?))
                        .collect();
                    row.bias.push(Bias::of(&d));
                }
                row.max_overlap = over(&|s| num(s, "max_overlap"));
                row.stress_balance = over(&|s| num(s, "stress_balance_star"));
                row.impulse_error = over(&impulse_error);
                row.cost = over(&|s| cost_of(s, strain));
                row.sweeps_per_step = over(&|s| num(shear_cost(s)?, "mean_iterations"));
                row.cap_share = over(&|s| num(s, "unconverged_fraction"));
                row.wall_seconds = over(&|s| num(s, "wall_seconds"));
                row.cut = pairs.iter().filter(|(s, _)| was_cut(s)).count();
                row.reference_cap_share = pairs
                    .iter()
                    .filter_map(|(_, r)| num((*r)?, "unconverged_fraction"))
                    .fold(None, |m: Option<Real>, x| Some(m.map_or(x, |m| m.max(x))));
                rows.push(row);
            }
        }
    }
    rows
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan() -> AccuracyPlan {
        let mut base = Scene::builtin("biaxial").expect("biaxial");
        base.n = 20;
        AccuracyPlan {
            base,
            shapes: vec![(Family::Disk, 0.0), (Family::Trimer, 0.3)],
            seeds: vec![1, 2],
            ladders: ALL_LADDERS.to_vec(),
            reference_cap: 20_000,
            tolerance_fallback: true,
            check_fractions: vec![0.5],
            max_time: 1000.0,
        }
    }

    /// Every case's phases are cut after the plan's simulated time at its own step: CD
    /// at its time step, MD at the step its contact time gives.
    #[test]
    fn phases_are_cut_after_the_same_simulated_time_at_every_step() {
        let p = plan();
        let l = p.layout().unwrap();
        for c in &l.cases {
            let dt = time_step(&c.scene).unwrap();
            for ph in &c.scene.phases {
                let simulated = ph.end.max_steps as Real * dt;
                assert!(
                    simulated >= p.max_time && simulated < p.max_time + dt,
                    "{}: {} steps of {dt:e} = {simulated} t0",
                    c.name,
                    ph.end.max_steps
                );
            }
        }
        // MD's finest steps are orders of magnitude below CD's: so are their cuts, and
        // they go beyond the scene's cap of 1e7 steps.
        let steps = |m: MethodKind| {
            l.cases
                .iter()
                .filter(|c| matches!(c.scene.method, Method::Md(_)) == (m == MethodKind::Md))
                .map(|c| c.scene.phases[0].end.max_steps)
                .max()
                .unwrap()
        };
        assert!(steps(MethodKind::Md) > 10 * steps(MethodKind::Cd));
        assert!(steps(MethodKind::Md) > 10_000_000);
    }

    /// The plan with the opt-in `ladder` added: the number of cases it adds, and each
    /// of its entries with the CD parameters of its case. Checks that the ladder is
    /// asked for by its key and is not in the default list.
    fn opt_in(ladder: Ladder, key: &str) -> (usize, Vec<(Entry, CdParams)>) {
        assert_eq!(Ladder::parse(key), Some(ladder));
        assert!(!ALL_LADDERS.contains(&ladder));
        let mut p = plan();
        let before = p.layout().unwrap().cases.len();
        p.ladders.push(ladder);
        let l = p.layout().unwrap();
        let per_shape_and_seed = (l.cases.len() - before) / (p.shapes.len() * p.seeds.len());
        assert_eq!(
            l.cases.len(),
            before + per_shape_and_seed * p.shapes.len() * p.seeds.len()
        );
        let entries = l
            .entries
            .iter()
            .filter(|e| e.ladder == ladder)
            .map(|e| {
                let Method::Cd(c) = l.cases[e.case.unwrap()].scene.method else {
                    panic!("a CD ladder")
                };
                (e.clone(), c)
            })
            .collect();
        (per_shape_and_seed, entries)
    }

    /// The relaxation ladder is asked for by name, leaves the default plan as it was,
    /// and is measured against plain Gauss–Seidel with the cap raised.
    #[test]
    fn the_relaxation_ladder_is_opt_in_and_its_reference_is_plain_gauss_seidel() {
        let (added, entries) = opt_in(Ladder::CdRelaxation, "cd-relaxation");
        // Per shape and seed: ω = 1.5, 1.3 and the reference; ω = 1 is the default case.
        assert_eq!(added, 3);
        for (e, c) in entries {
            assert_eq!(c.relaxation, e.value);
            if e.reference {
                assert_eq!((c.relaxation, c.max_iterations), (1.0, 20_000));
            }
        }
    }

    /// The correction ladder is asked for by name and measures the correction on the
    /// positions against the default one on the velocities, with the cap raised.
    #[test]
    fn the_correction_ladder_is_opt_in_and_its_reference_corrects_the_velocities() {
        let (added, entries) = opt_in(Ladder::CdCorrection, "cd-correction");
        // Per shape and seed: on the positions, and the reference.
        assert_eq!(added, 2);
        let mut seen = [false; 2];
        for (e, c) in entries {
            assert_eq!(c.split_correction, e.value > 0.5);
            seen[usize::from(c.split_correction)] = true;
            if e.reference {
                assert!(!c.split_correction);
                assert_eq!(c.max_iterations, 20_000);
            }
        }
        assert_eq!(seen, [true, true]);
    }

    /// The NNCG ladder is asked for by name and measures the conjugate steps against
    /// plain sweeps with the cap raised.
    #[test]
    fn the_nncg_ladder_is_opt_in_and_its_reference_sweeps_plainly() {
        let (added, entries) = opt_in(Ladder::CdNncg, "cd-nncg");
        // Per shape and seed: with the steps, and the reference.
        assert_eq!(added, 2);
        let mut seen = [false; 2];
        for (e, c) in entries {
            assert_eq!(c.nncg, e.value > 0.5);
            seen[usize::from(c.nncg)] = true;
            if e.reference {
                assert!(!c.nncg);
                assert_eq!(c.max_iterations, 20_000);
            }
        }
        assert_eq!(seen, [true, true]);
    }

    #[test]
    fn the_time_step_ladder_halves_from_the_alert_distance_to_2_5e_3() {
        let v = Ladder::CdTimeStep.values(&CdParams::default());
        assert_eq!(v, vec![0.02, 0.01, 0.005, 0.0025]);
    }

    #[test]
    fn each_setting_runs_once_and_references_have_the_raised_cap() {
        let p = plan();
        let l = p.layout().expect("layout");
        let texts: std::collections::HashSet<_> = l.cases.iter().map(|c| c.canonical()).collect();
        assert_eq!(texts.len(), l.cases.len(), "a scene runs in two cases");
        // The scene's own CD setting is one case per shape and seed, shared by the
        // three CD ladders.
        let default: Vec<_> = l
            .entries
            .iter()
            .filter(|e| e.shape == 0 && e.seed == 1 && !e.reference)
            .filter(|e| e.ladder.method() == MethodKind::Cd)
            .filter(|e| e.ladder.value_in(&p.base.method) == Some(e.value))
            .filter_map(|e| e.case)
            .collect();
        assert_eq!(default.len(), 3);
        assert!(default.iter().all(|&c| c == default[0]));
        for e in l.entries.iter().filter(|e| e.reference) {
            let Some(id) = e.case else { continue };
            match l.cases[id].scene.method {
                Method::Cd(c) if e.ladder == Ladder::CdSweepCap => {
                    assert_eq!(c.max_iterations, 10_000)
                }
                Method::Cd(c) => assert!(c.max_iterations >= 20_000, "{}", l.cases[id].name),
                Method::Md(_) => assert!(l.cases[id].checks.is_empty()),
            }
        }
        // The sweep-cap ladder's reference is its own tightest value: no extra case.
        let cap_ref = l
            .entries
            .iter()
            .find(|e| e.ladder == Ladder::CdSweepCap && e.reference && e.shape == 0)
            .and_then(|e| e.case);
        let cap_top = l
            .entries
            .iter()
            .find(|e| {
                e.ladder == Ladder::CdSweepCap
                    && !e.reference
                    && e.value == 10_000.0
                    && e.shape == 0
            })
            .and_then(|e| e.case);
        assert_eq!(cap_ref, cap_top);
    }

    /// The tolerance ladder runs its two tightest values as references, both with the
    /// cap raised, and measures against the tightest whose steps stopped at the cap
    /// less than 5 % of the time on every seed; failing both, against the tightest.
    #[test]
    fn the_tolerance_is_measured_against_the_tightest_reference_that_converged() {
        let mut p = plan();
        p.shapes.truncate(1);
        p.ladders = vec![Ladder::CdTolerance];
        let l = p.layout().unwrap();
        let refs: Vec<&Entry> = l.entries.iter().filter(|e| e.reference).collect();
        assert_eq!(refs.len(), 2 * p.seeds.len(), "{refs:?}");
        for e in &refs {
            assert!([1e-6, 1e-5].contains(&e.value), "{e:?}");
            let Method::Cd(c) = l.cases[e.case.unwrap()].scene.method else {
                panic!("CD")
            };
            assert_eq!((c.tolerance, c.max_iterations), (e.value, 20_000));
        }
        // Every case reads sin φ* = its tolerance × 1000, so a difference names the
        // reference it was taken against; `capped` (tolerance, seed) stopped 10 % of
        // its steps at the cap.
        let summaries = |capped: &[(Real, u64)]| -> Vec<Value> {
            l.cases
                .iter()
                .map(|c| {
                    let Method::Cd(m) = c.scene.method else {
                        panic!("CD")
                    };
                    let raised = m.max_iterations == 20_000;
                    let at_cap = if raised && capped.contains(&(m.tolerance, c.scene.seed)) {
                        0.10
                    } else {
                        0.01
                    };
                    serde_json::json!({
                        "n": 20.0,
                        "sin_phi_star": m.tolerance * 1000.0,
                        "unconverged_fraction": at_cap,
                    })
                })
                .collect()
        };
        let against = |capped: &[(Real, u64)]| -> (Real, Vec<(Real, bool)>) {
            let rows = table(&p, &l, &summaries(capped));
            let loosest = rows
                .iter()
                .find(|r| r.value == 1e-2 && !r.reference)
                .unwrap();
            let bias = loosest.bias[0].unwrap().mean;
            let refs = rows
                .iter()
                .filter(|r| r.reference)
                .map(|r| (r.value, r.reference_used))
                .collect();
            (10.0 - bias, refs)
        };
        let close = |a: Real, b: Real| (a - b).abs() < 1e-9;
        // Both converged: the tightest.
        let (r, used) = against(&[]);
        assert!(close(r, 1e-3), "measured against sin φ* {r}");
        assert_eq!(used, vec![(1e-6, true), (1e-5, false)]);
        // The tightest at the cap on one seed: the next.
        let (r, used) = against(&[(1e-6, 2)]);
        assert!(close(r, 1e-2), "measured against sin φ* {r}");
        assert_eq!(used, vec![(1e-6, false), (1e-5, true)]);
        // Both at the cap: the tightest, and the report warns.
        let (r, used) = against(&[(1e-6, 1), (1e-5, 1)]);
        assert!(close(r, 1e-3), "measured against sin φ* {r}");
        assert_eq!(used, vec![(1e-6, true), (1e-5, false)]);
        let rows = table(&p, &l, &summaries(&[(1e-6, 1), (1e-5, 1)]));
        let words = report::recommendation(&rows).join("\n");
        assert!(words.contains("warning: the reference (1e-6)"), "{words}");
        let rows = table(&p, &l, &summaries(&[(1e-6, 1)]));
        let words = report::recommendation(&rows).join("\n");
        assert!(
            words.contains("the reference is 1e-5: 1e-6, its cap raised too, stopped 5 % or more"),
            "{words}"
        );
        // A study planned before the fallback keeps its one reference per seed.
        p.tolerance_fallback = false;
        let old = p.layout().unwrap();
        assert_eq!(old.cases.len(), l.cases.len() - p.seeds.len());
        assert!(
            old.entries
                .iter()
                .filter(|e| e.reference)
                .all(|e| e.value == 1e-6)
        );
    }

    #[test]
    fn a_bias_over_seeds_has_its_standard_error() {
        let b = Bias::of(&[0.01, 0.03]).expect("bias");
        assert!((b.mean - 0.02).abs() < 1e-15);
        // sd = √2 · 0.01, se = sd / √2 = 0.01.
        assert!((b.se - 0.01).abs() < 1e-12);
        assert!(Bias::of(&[0.5]).expect("one").se.is_nan());
        assert!(Bias::of(&[]).is_none());
    }
}
