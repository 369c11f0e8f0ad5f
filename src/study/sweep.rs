//! The η sweep: how packing and strength depend on the shape parameter η, for each
//! family and method — the benchmark's figures from one command.
//!
//! A sweep is a study ([`super::runner`]): one case per (family, η, method, seed), in
//! that order (families in the benchmark's order, the η grid ascending, seeds as
//! given, CD before MD), each prepared from the reference disk packing of its seed
//! (PROTOCOL.md §2: the same deposit serves every family and η, so cases of one seed
//! differ only by shape), compacted and sheared with the given scene (`biaxial` by
//! default). η0 stands in for a grid point 0 where a family starts there (C, D); a grid
//! point outside a family's range is skipped with a note, and a family with no valid
//! point at all is an error. Grid values are rounded to 1e-9.
//!
//! This module builds the case list and turns finished cases into `sweep.csv` rows and
//! figures; running them is the runner's.

use super::runner::StudyCase;
use crate::math::Real;
use crate::scene::{Method, Scene};
use crate::shape::{ETA0, Family};
use crate::sim::MethodKind;
use crate::solver::md::MdParams;

/// Rounds a grid value to 1e-9, so that `0:0.5:0.1` gives 0.3, not 0.30000000000000004.
pub fn round_grid(x: Real) -> Real {
    (x * 1e9).round() / 1e9
}

/// Parses an η grid: `start:stop:step` (inclusive of `stop` to 1e-9), or a comma list
/// (`0.1,0.3`, `eta0`); every value in [0, 1).
pub fn parse_grid(text: &str) -> Result<Vec<Real>, String> {
    let allowed = "start:stop:step with 0 ≤ start ≤ stop < 1 and step > 0 (e.g. 0:0.5:0.1), or a comma list of values in [0, 1) (e.g. 0.1,0.3,eta0)";
    let bad = |why: &str| format!("--eta {text}: {why}; allowed: {allowed}");
    let value = |s: &str| -> Result<Real, String> {
        crate::shape::parse_eta(s).map_err(|_| bad(&format!("'{s}' is not a number")))
    };
    let values: Vec<Real> = if text.contains(':') {
        let parts: Vec<&str> = text.split(':').collect();
        let [a, b, c] = parts[..] else {
            return Err(bad("a range has three parts"));
        };
        let (start, stop, step) = (value(a)?, value(b)?, value(c)?);
        if step.is_nan() || step <= 0.0 {
            return Err(bad("the step must be positive"));
        }
        if start > stop {
            return Err(bad("start is above stop"));
        }
        let count = ((stop - start) / step + 1e-9).floor() as usize + 1;
        if count > 1000 {
            return Err(bad("more than 1000 points"));
        }
        (0..count)
            .map(|i| round_grid(start + i as Real * step))
            .collect()
    } else {
        text.split(',')
            .map(|s| value(s).map(round_grid))
            .collect::<Result<_, _>>()?
    };
    if values.is_empty() {
        return Err(bad("no value"));
    }
    if let Some(v) = values.iter().find(|v| !(**v >= 0.0 && **v < 1.0)) {
        return Err(bad(&format!("{v} is outside [0, 1)")));
    }
    Ok(values)
}

/// The η a family runs at for a grid point: the point itself, η0 for a point 0 where
/// the family starts at η0, or None when the family does not accept it.
pub fn family_eta(family: Family, point: Real) -> Option<Real> {
    let eta = if point == 0.0 && !family.accepts(0.0) && family.accepts(ETA0) {
        ETA0
    } else {
        point
    };
    family.accepts(eta).then_some(eta)
}

/// What a sweep runs: every override the case list is built from.
#[derive(Clone, Debug)]
pub struct SweepPlan {
    /// The scene each case starts from (compaction then shear).
    pub base: Scene,
    /// Families, in the benchmark's order.
    pub families: Vec<Family>,
    /// The η grid.
    pub grid: Vec<Real>,
    /// N per case.
    pub n: usize,
    /// Seeds.
    pub seeds: Vec<u64>,
    /// The method of every case.
    pub method: MethodKind,
    /// Families also run with MD (when the method is CD).
    pub md_families: Vec<Family>,
}

impl SweepPlan {
    /// The cases in their stable order, and a note per skipped grid point; `Err` names a
    /// family that has no valid grid point.
    pub fn cases(&self) -> Result<(Vec<StudyCase>, Vec<String>), String> {
        let mut families = self.families.clone();
        families.sort_by_key(|f| Family::ALL.iter().position(|g| g == f));
        families.dedup();
        let mut cases = Vec::new();
        let mut notes = Vec::new();
        for &family in &families {
            let etas: Vec<Real> = {
                let mut v = Vec::new();
                for &p in &self.grid {
                    match family_eta(family, p) {
                        Some(e) if !v.contains(&e) => v.push(e),
                        Some(_) => {}
                        None => notes.push(format!(
                            "η = {p} skipped for {} ({}): {}",
                            family.name(),
                            family.letter(),
                            family.eta_range_text()
                        )),
                    }
                }
                v
            };
            if etas.is_empty() {
                return Err(format!(
                    "family {} ({}) has no point of the η grid in its range ({})",
                    family.name(),
                    family.letter(),
                    family.eta_range_text()
                ));
            }
            let mut methods = vec![self.method];
            if self.method == MethodKind::Cd && self.md_families.contains(&family) {
                methods.push(MethodKind::Md);
            }
            for &eta in &etas {
                for &seed in &self.seeds {
                    for &method in &methods {
                        let id = cases.len();
                        let mut scene = self.base.clone();
                        scene.family = family;
                        scene.eta = eta;
                        scene.n = self.n;
                        scene.seed = seed;
                        scene.method = match (method, self.base.method) {
                            (MethodKind::Cd, m @ Method::Cd(_)) => m,
                            (MethodKind::Md, m @ Method::Md(_)) => m,
                            (MethodKind::Cd, _) => Method::Cd(Default::default()),
                            (MethodKind::Md, _) => Method::Md(MdParams::default()),
                        };
                        scene.name = format!("{}-sweep", self.base.name);
                        let name =
                            format!("{}-{:.4}-{}-s{seed}", family.letter(), eta, method.name());
                        cases.push(StudyCase { id, name, scene });
                    }
                }
            }
        }
        Ok((cases, notes))
    }
}
