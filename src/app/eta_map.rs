//! The η map: sin φ* (and ρ) against η for every family, built from a finished sweep
//! (`grains explore --sweep DIR`) and from every shear the user completes in the
//! explorer, so that exploring η interactively builds the benchmark's figure. A point
//! can be selected and jumped to: the explorer takes its family and η, re-inscribes
//! and compacts, ready to shear.
//!
//! A live shear's sin φ* is the mean of sin φ over the last third of its curve's
//! deviatoric strain, as near as the explorer's curve allows to the sweep's window; a
//! shear that ended below the sweep's final strain averaged over another window and is
//! kept apart ([`Origin::LiveShort`]). This module holds and changes the map only; the
//! panel is drawn in `ui`, and the keys are in its key map.

use crate::math::Real;
use crate::shape::Family;
use crate::sim::MethodKind;
use crate::study::runner::{self, StudyError};
use crate::study::sweep::{Row, points};
use std::path::Path;

/// Where a point of the map comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Origin {
    /// A case of the loaded sweep (mean over its seeds).
    Sweep,
    /// A shear completed in the explorer to the sweep's final strain.
    Live,
    /// A shear completed in the explorer that ended below the sweep's final strain.
    LiveShort,
}

/// One point of the map.
#[derive(Clone, Debug, PartialEq)]
pub struct MapPoint {
    /// Its family.
    pub family: Family,
    /// Its η.
    pub eta: Real,
    /// Its method.
    pub method: MethodKind,
    /// sin φ* (steady-state shear strength).
    pub sin_phi_star: Real,
    /// ρ after compaction (sweep) or at the end of the shear (live), when known.
    pub rho: Option<Real>,
    /// Where it comes from.
    pub origin: Origin,
}

/// The map: its points, which is selected, and whether it is shown.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EtaMap {
    /// True while the panel replaces the shear curve.
    pub visible: bool,
    /// The points, sweep first, then live ones in the order they were made.
    pub points: Vec<MapPoint>,
    /// The selected point, an index into `points`.
    pub selected: Option<usize>,
    /// The final vertical strain of the sweep's shear (the benchmark's 0.3 without a
    /// sweep).
    pub final_strain: Real,
    /// The sweep folder loaded, if any.
    pub source: Option<String>,
}

/// The benchmark's final vertical strain, the reference without a sweep.
pub const BENCHMARK_STRAIN: Real = 0.3;

impl EtaMap {
    /// An empty map (no sweep): live shears only.
    pub fn new() -> EtaMap {
        EtaMap {
            final_strain: BENCHMARK_STRAIN,
            ..EtaMap::default()
        }
    }

    /// The map of the finished sweep in `dir` (every case checked as a merge checks
    /// it: a missing or foreign case is an error naming it).
    pub fn load(dir: &Path) -> Result<EtaMap, StudyError> {
        let manifest = runner::read_manifest(dir)?;
        let cases = manifest.study_cases(&runner::manifest_path(dir))?;
        let done = runner::collect(dir, &cases, &manifest.version)?;
        let rows: Vec<Row> = cases
            .iter()
            .zip(done)
            .map(|(c, (_, summary))| Row::of(c, summary))
            .collect();
        let rho = points(&rows, "rho_iso");
        let map_points = points(&rows, "sin_phi_star")
            .into_iter()
            .map(|p| MapPoint {
                family: p.family,
                eta: p.eta,
                method: p.method,
                sin_phi_star: p.mean,
                rho: rho
                    .iter()
                    .find(|r| r.family == p.family && r.method == p.method && r.eta == p.eta)
                    .map(|r| r.mean),
                origin: Origin::Sweep,
            })
            .collect();
        let final_strain = cases
            .iter()
            .flat_map(|c| c.scene.phases.iter())
            .find(|p| matches!(p.kind, crate::sim::PhaseKind::Shear { .. }))
            .map_or(BENCHMARK_STRAIN, |p| p.end.vertical_strain);
        Ok(EtaMap {
            visible: true,
            points: map_points,
            selected: None,
            final_strain,
            source: Some(dir.display().to_string()),
        })
    }

    /// Adds the point of a shear completed live: its curve `(εq, sin φ)`, the vertical
    /// strain it reached and its final ρ. Returns the point, or None for a curve too
    /// short to average.
    pub fn add_shear(
        &mut self,
        family: Family,
        eta: Real,
        method: MethodKind,
        curve: &[(f64, f64)],
        strain_yy: Real,
        rho: Real,
    ) -> Option<&MapPoint> {
        let end = curve.last()?.0;
        let window: Vec<f64> = curve
            .iter()
            .filter(|(q, _)| *q >= end * 2.0 / 3.0)
            .map(|p| p.1)
            .filter(|v| v.is_finite())
            .collect();
        if window.len() < 3 {
            return None;
        }
        let origin = if strain_yy + 1e-6 >= self.final_strain {
            Origin::Live
        } else {
            Origin::LiveShort
        };
        self.points.push(MapPoint {
            family,
            eta,
            method,
            sin_phi_star: window.iter().sum::<f64>() / window.len() as f64,
            rho: Some(rho),
            origin,
        });
        self.selected = Some(self.points.len() - 1);
        self.points.last()
    }

    /// Selects the next (`forward`) or previous point in (family, η) order, wrapping.
    pub fn step_selection(&mut self, forward: bool) -> Option<&MapPoint> {
        if self.points.is_empty() {
            return None;
        }
        let mut order: Vec<usize> = (0..self.points.len()).collect();
        let key = |i: &usize| {
            let p = &self.points[*i];
            (
                Family::ALL.iter().position(|f| *f == p.family),
                p.eta.to_bits(),
            )
        };
        order.sort_by_key(key);
        let at = self
            .selected
            .and_then(|s| order.iter().position(|&i| i == s));
        let n = order.len();
        let next = match (at, forward) {
            (None, true) => 0,
            (None, false) => n - 1,
            (Some(k), true) => (k + 1) % n,
            (Some(k), false) => (k + n - 1) % n,
        };
        self.selected = Some(order[next]);
        self.points.get(order[next])
    }

    /// The selected point.
    pub fn selected_point(&self) -> Option<&MapPoint> {
        self.selected.and_then(|i| self.points.get(i))
    }
}
