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
            let mut etas: Vec<Real> = Vec::new();
            let mut skipped: Vec<String> = Vec::new();
            for &p in &self.grid {
                match family_eta(family, p) {
                    Some(e) if !etas.contains(&e) => etas.push(e),
                    Some(_) => {}
                    None => skipped.push(p.to_string()),
                }
            }
            if !skipped.is_empty() && !etas.is_empty() {
                notes.push(format!(
                    "η = {} skipped for {} ({}): {}",
                    skipped.join(", "),
                    family.name(),
                    family.letter(),
                    family.eta_range_text()
                ));
            }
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
                        cases.push(StudyCase {
                            id,
                            name,
                            scene,
                            checks: Vec::new(),
                        });
                    }
                }
            }
        }
        Ok((cases, notes))
    }
}

/// The columns of `sweep.csv`: the case, then the run summary's JSON keys.
pub const COLUMNS: [&str; 26] = [
    "case",
    "family",
    "eta",
    "method",
    "seed",
    "n",
    "rho_iso",
    "z_iso",
    "zc_iso",
    "sin_phi_peak",
    "sin_phi_star",
    "m_star",
    "z_star",
    "zc_star",
    "rho_star",
    "point_star",
    "side_to_side_star",
    "simple_star",
    "double_star",
    "triple_star",
    "steps",
    "wall_seconds",
    "unconverged_fraction",
    "max_residual",
    "max_overlap",
    "capped_phases",
];

/// One row of `sweep.csv`: a finished case's summary, by column.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// The case's folder.
    pub case: String,
    /// Its family.
    pub family: Family,
    /// Its method.
    pub method: MethodKind,
    /// The summary (JSON, as `summary.json` holds it).
    pub summary: serde_json::Value,
}

impl Row {
    /// The row of `case` from its summary.
    pub fn of(case: &StudyCase, summary: serde_json::Value) -> Row {
        Row {
            case: case.folder(),
            family: case.scene.family,
            method: match case.scene.method {
                Method::Cd(_) => MethodKind::Cd,
                Method::Md(_) => MethodKind::Md,
            },
            summary,
        }
    }

    /// A number of the summary (None when absent or null).
    pub fn get(&self, key: &str) -> Option<f64> {
        self.summary.get(key).and_then(|v| v.as_f64())
    }

    /// The η of the case.
    pub fn eta(&self) -> f64 {
        self.get("eta").unwrap_or(f64::NAN)
    }

    /// The CSV fields, in [`COLUMNS`] order: numbers in round-trip form, absent values
    /// empty, the capped phases joined by `+`.
    pub fn fields(&self) -> Vec<String> {
        COLUMNS
            .iter()
            .map(|&k| match (k, self.summary.get(k)) {
                ("case", _) => self.case.clone(),
                (_, None | Some(serde_json::Value::Null)) => String::new(),
                (_, Some(serde_json::Value::String(s))) => s.clone(),
                (_, Some(serde_json::Value::Array(a))) => a
                    .iter()
                    .map(|v| v.as_str().map_or_else(|| v.to_string(), str::to_string))
                    .collect::<Vec<_>>()
                    .join("+"),
                (_, Some(v)) => v.to_string(),
            })
            .collect()
    }
}

/// `sweep.csv`: the header, then one line per row.
pub fn csv(rows: &[Row]) -> String {
    let mut out = COLUMNS.join(",");
    out.push('\n');
    for r in rows {
        out.push_str(&r.fields().join(","));
        out.push('\n');
    }
    out
}

/// Mean and spread (smallest, largest) of a quantity over the seeds of each
/// (family, method, η), in the rows' order of first appearance.
#[derive(Clone, Debug, PartialEq)]
pub struct Point {
    /// The family.
    pub family: Family,
    /// The method.
    pub method: MethodKind,
    /// η.
    pub eta: f64,
    /// Mean over the seeds that have a value.
    pub mean: f64,
    /// Smallest and largest value over those seeds.
    pub spread: (f64, f64),
    /// Seeds with a value.
    pub seeds: usize,
}

/// The points of `key` over the seeds (a point with no seed holding a value is left
/// out).
pub fn points(rows: &[Row], key: &str) -> Vec<Point> {
    let mut out: Vec<(Point, Vec<f64>)> = Vec::new();
    for r in rows {
        let eta = r.eta();
        let at = out
            .iter()
            .position(|(p, _)| p.family == r.family && p.method == r.method && p.eta == eta);
        let i = at.unwrap_or_else(|| {
            out.push((
                Point {
                    family: r.family,
                    method: r.method,
                    eta,
                    mean: f64::NAN,
                    spread: (f64::NAN, f64::NAN),
                    seeds: 0,
                },
                Vec::new(),
            ));
            out.len() - 1
        });
        if let Some(v) = r.get(key).filter(|v| v.is_finite()) {
            out[i].1.push(v);
        }
    }
    out.into_iter()
        .filter(|(_, v)| !v.is_empty())
        .map(|(mut p, v)| {
            p.seeds = v.len();
            p.mean = v.iter().sum::<f64>() / v.len() as f64;
            p.spread = v
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                    (a.min(x), b.max(x))
                });
            p
        })
        .collect()
}

/// The packing-fraction law of the benchmark for one family,
/// `ρ(η) = ν̂(η) ρ₀ / (1 − h(η) ρ₀)` with `h = α x + β x²`, `x = η − η_min`,
/// `ρ₀ = ρ(η_min)` and `ν̂ = ν(η) / ν(η_min)` (so that the law gives ρ₀ at η_min for a
/// family that starts at η0 too), fitted by least squares on ρ, linearised: the law is
/// linear in α and β through `h_i = (1 − ν̂_i ρ₀ / ρ_i) / ρ₀`, and a residual on `h`
/// moves ρ by `dρ/dh = ρ² / ν̂`, so each point's `h` residual is weighted by
/// `(ρ_i² / ν̂_i)²` (unweighted, the flat-sided families, whose ν̂ falls to 1/2, would
/// be fitted in the wrong quantity).
#[derive(Clone, Debug, PartialEq)]
pub struct PackingFit {
    /// The family.
    pub family: Family,
    /// Its first grid point.
    pub eta_min: f64,
    /// ρ at η_min (mean over seeds).
    pub rho0: f64,
    /// α.
    pub alpha: f64,
    /// β.
    pub beta: f64,
}

impl PackingFit {
    /// Fits the law to the mean ρ_iso of `points` of one family and method (None with
    /// fewer than three η values, where α and β are not determined with a residual).
    pub fn of(points: &[&Point]) -> Option<PackingFit> {
        let first = points.iter().min_by(|a, b| a.eta.total_cmp(&b.eta))?;
        let family = first.family;
        let nu = |eta: f64| {
            crate::shape::Shape::new(family, eta, 1.0)
                .map(|s| s.nu())
                .ok()
        };
        let (eta_min, rho0) = (first.eta, first.mean);
        let nu0 = nu(eta_min)?;
        // Weighted normal equations of h ≈ α x + β x².
        let (mut sxx, mut sx3, mut sx4, mut sxh, mut sx2h) = (0.0, 0.0, 0.0, 0.0, 0.0);
        let mut used = 0;
        for p in points.iter().filter(|p| p.eta > eta_min) {
            let x = p.eta - eta_min;
            let nu_hat = nu(p.eta)? / nu0;
            let h = (1.0 - nu_hat * rho0 / p.mean) / rho0;
            let w = (p.mean * p.mean / nu_hat).powi(2);
            sxx += w * x * x;
            sx3 += w * x * x * x;
            sx4 += w * x * x * x * x;
            sxh += w * x * h;
            sx2h += w * x * x * h;
            used += 1;
        }
        if used < 2 {
            return None;
        }
        let det = sxx * sx4 - sx3 * sx3;
        if det.abs() < 1e-300 {
            return None;
        }
        Some(PackingFit {
            family,
            eta_min,
            rho0,
            alpha: (sxh * sx4 - sx2h * sx3) / det,
            beta: (sxx * sx2h - sx3 * sxh) / det,
        })
    }

    /// The law's ρ / ρ₀ at η.
    pub fn ratio(&self, eta: f64) -> Option<f64> {
        let nu = |e: f64| {
            crate::shape::Shape::new(self.family, e, 1.0)
                .map(|s| s.nu())
                .ok()
        };
        let x = eta - self.eta_min;
        let h = self.alpha * x + self.beta * x * x;
        Some(nu(eta)? / nu(self.eta_min)? / (1.0 - h * self.rho0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_grid_is_rounded_and_bad_grids_say_what_is_allowed() {
        let g = parse_grid("0:0.5:0.1").unwrap();
        assert_eq!(g, vec![0.0, 0.1, 0.2, 0.3, 0.4, 0.5]);
        assert_eq!(g[3], 0.3);
        assert_eq!(parse_grid("0.1,eta0").unwrap()[1], round_grid(ETA0));
        for bad in ["0.6:0.1:0.1", "0:0.5:0", "0:1.5:0.5", "a", "0:1"] {
            let e = parse_grid(bad).unwrap_err();
            assert!(e.contains(bad) && e.contains("allowed"), "{bad}: {e}");
        }
    }

    #[test]
    fn eta0_stands_in_for_zero_only_where_a_family_starts_there() {
        assert_eq!(family_eta(Family::TruncatedTriangle, 0.0), Some(ETA0));
        assert_eq!(family_eta(Family::Trimer, 0.0), Some(0.0));
        assert_eq!(family_eta(Family::TruncatedTriangle, 0.1), None);
        assert_eq!(family_eta(Family::Disk, 0.2), None);
    }

    /// Points that follow the law exactly give back its α and β, for a family that
    /// starts at 0 and one that starts at η0 (where ν̂ matters).
    #[test]
    fn the_packing_law_fit_recovers_its_coefficients() {
        for (family, etas) in [
            (Family::RoundedRectangle, vec![0.0, 0.1, 0.2, 0.3, 0.4, 0.5]),
            (Family::TruncatedTriangle, vec![ETA0, 0.2, 0.3, 0.4, 0.5]),
        ] {
            let truth = PackingFit {
                family,
                eta_min: etas[0],
                rho0: 0.82,
                alpha: 0.4,
                beta: -0.9,
            };
            let pts: Vec<Point> = etas
                .iter()
                .map(|&eta| Point {
                    family,
                    method: MethodKind::Cd,
                    eta,
                    mean: truth.ratio(eta).unwrap() * truth.rho0,
                    spread: (0.0, 0.0),
                    seeds: 1,
                })
                .collect();
            let refs: Vec<&Point> = pts.iter().collect();
            let fit = PackingFit::of(&refs).unwrap();
            assert!((fit.alpha - 0.4).abs() < 1e-9, "{family:?} {fit:?}");
            assert!((fit.beta + 0.9).abs() < 1e-9, "{family:?} {fit:?}");
            assert!((fit.ratio(etas[0]).unwrap() - 1.0).abs() < 1e-12);
        }
        // Two points do not determine a fit with a residual.
        let two: Vec<Point> = [0.0, 0.2]
            .iter()
            .map(|&eta| Point {
                family: Family::Trimer,
                method: MethodKind::Cd,
                eta,
                mean: 0.8,
                spread: (0.8, 0.8),
                seeds: 1,
            })
            .collect();
        assert!(PackingFit::of(&two.iter().collect::<Vec<_>>()).is_none());
    }

    /// On points the law cannot follow exactly (truncated triangles, whose ρ drops at
    /// the triangle), the fit is the least-squares fit in ρ, not in `h`: no (α, β) on a
    /// fine grid around it leaves a sum of squared ρ residuals more than 1 % smaller.
    #[test]
    fn the_packing_law_fit_is_least_squares_in_rho() {
        let family = Family::TruncatedTriangle;
        let etas = [ETA0, 0.2, 0.3, 0.4, 0.5];
        let rho = [0.8414, 0.8491, 0.8723, 0.8782, 0.8309];
        let pts: Vec<Point> = etas
            .iter()
            .zip(rho)
            .map(|(&eta, mean)| Point {
                family,
                method: MethodKind::Cd,
                eta,
                mean,
                spread: (mean, mean),
                seeds: 1,
            })
            .collect();
        let fit = PackingFit::of(&pts.iter().collect::<Vec<_>>()).unwrap();
        let sse = |alpha: f64, beta: f64| {
            let f = PackingFit {
                alpha,
                beta,
                ..fit.clone()
            };
            etas.iter()
                .zip(rho)
                .map(|(&e, r)| (f.ratio(e).unwrap() * f.rho0 - r).powi(2))
                .sum::<f64>()
        };
        let ours = sse(fit.alpha, fit.beta);
        let mut best = f64::INFINITY;
        for i in -100..=100 {
            for j in -100..=100 {
                let (a, b) = (fit.alpha + 0.01 * i as f64, fit.beta + 0.02 * j as f64);
                best = best.min(sse(a, b));
            }
        }
        assert!(
            ours <= 1.01 * best,
            "fit {fit:?}: {ours:e} against {best:e}"
        );
    }
}
