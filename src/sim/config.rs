//! What a simulation is given: the packing to prepare, the method with its validated
//! parameters, the material and the phases with their effects and end criteria. Plain
//! values; [`Config::check`] holds every physical setting in them against its range
//! in `limits`, whoever built them (a scene file, command-line overrides, a branch).
//! This module reads no file.

use crate::effect::Effects;
use crate::limits::{self as l, OutOfRange};
use crate::math::Real;
use crate::shape::{Family, PolygonDef};
use crate::solver::Method;
use serde::{Deserialize, Serialize};

/// The configuration of a simulation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Config {
    /// Family.
    pub family: Family,
    /// η (0 for a polygon, which has none).
    pub eta: Real,
    /// The user polygon, for [`Family::Polygon`] (a scene's `[packing.polygon]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub polygon: Option<PolygonDef>,
    /// Number of particles.
    pub n: usize,
    /// Seed.
    pub seed: u64,
    /// Smallest radius (length).
    pub rmin: Real,
    /// Method and parameters.
    pub method: Method,
    /// Confining pressure p0 (force / length).
    pub pressure: Real,
    /// Areal density ρs.
    pub density: Real,
    /// Dynamic phases in order.
    pub phases: Vec<Phase>,
}

/// What a dynamic phase does to the walls.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum PhaseKind {
    /// Isotropic compaction: (choice) bottom and left walls fixed, top and right pushed
    /// by p0 × their length — for a frame without gravity equivalent to four pressure
    /// walls, and free of the rigid drift of the whole frame.
    Compaction,
    /// Biaxial shear: bottom fixed, top moving down at `ε̇ H0`, (choice) left fixed and
    /// right pushed by p0 (the lateral stress is then p0 on both sides).
    Shear {
        /// Inertial number `I = ε̇ ⟨d⟩ √(ρs/p0)` of the imposed rate.
        inertial_number: Real,
    },
}

impl PhaseKind {
    /// "compaction" or "shear".
    pub fn name(&self) -> &'static str {
        match self {
            PhaseKind::Compaction => "compaction",
            PhaseKind::Shear { .. } => "shear",
        }
    }
}

/// When a phase ends.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EndCriteria {
    /// Compaction: Ek / (N p0 ⟨d⟩²) below this (default 1e-6: grains then move at
    /// ~1e-3 ⟨d⟩/t0, the velocity noise CD leaves at its default tolerance; see
    /// `benches/README.md`).
    pub kinetic_energy: Real,
    /// Compaction: |Δρ| / ρ over `window` below this (default 1e-4).
    pub packing_fraction_change: Real,
    /// Compaction: check window (t0, default 2).
    pub window: Real,
    /// Shear: final vertical strain (default 0.3).
    pub vertical_strain: Real,
    /// Hard cap on the phase's steps (default 10 000 000, well above the ≈ 1e6 steps MD
    /// at the default stiffness needs for the benchmark's shear). Caps meant for the
    /// physics are durations ([`EndCriteria::max_time`]): a step count means a different
    /// time for each method and time step.
    pub max_steps: u64,
    /// Cap on the phase's duration (t0), whatever the method and time step; `None`: no
    /// cap but `max_steps`. A phase that stops at either cap says so.
    #[serde(default)]
    pub max_time: Option<Real>,
}

impl Default for EndCriteria {
    fn default() -> Self {
        EndCriteria {
            kinetic_energy: 1e-6,
            packing_fraction_change: 1e-4,
            window: 2.0,
            vertical_strain: 0.3,
            max_steps: 10_000_000,
            max_time: None,
        }
    }
}

/// A compaction whose ρ changed by less than this share of its criterion over a
/// window, and whose stresses balance, has settled even with a kinetic-energy floor up
/// to [`KINETIC_FLOOR_FACTOR`] times its criterion (a small chatter must not keep a run
/// spinning at constant ρ for hours).
pub const SETTLED_RHO_SHARE: Real = 0.1;
/// See [`SETTLED_RHO_SHARE`].
pub const KINETIC_FLOOR_FACTOR: Real = 10.0;

impl EndCriteria {
    /// Whether a compaction has settled, given over the last window the relative
    /// change of ρ `drho`, the reduced kinetic energy `ek` (Ek / (N p0 ⟨d⟩²)) and
    /// whether the contacts carry the walls' load (asked only if needed): either both
    /// criteria are met, or ρ stands still to a tenth of its criterion and the stresses
    /// balance with a kinetic-energy floor under ten times its criterion left.
    pub fn compaction_settled(
        &self,
        drho: Real,
        ek: Real,
        stresses_balanced: impl FnOnce() -> bool,
    ) -> bool {
        (ek < self.kinetic_energy && drho < self.packing_fraction_change)
            || (drho < SETTLED_RHO_SHARE * self.packing_fraction_change
                && ek < KINETIC_FLOOR_FACTOR * self.kinetic_energy
                && stresses_balanced())
    }
}

/// A validated dynamic phase.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Phase {
    /// What it does.
    pub kind: PhaseKind,
    /// Its effects (wall drives are always on in a phase).
    pub effects: Effects,
    /// When it ends.
    pub end: EndCriteria,
}

impl Config {
    /// Every physical setting against its range in `limits`: the one check of a
    /// configuration, whatever built it. The error's key is the scene file's
    /// (`packing.n`, `method.cd.time_step`, `phase[1].effects.friction.particle`), so
    /// that callers can name the option or key that set the value.
    pub fn check(&self) -> Result<(), OutOfRange> {
        if self.family == Family::Polygon && self.polygon.is_none() {
            return Err(OutOfRange {
                key: "packing.polygon".into(),
                value: Real::NAN,
                allowed: "a [packing.polygon] table with the vertices, for family polygon".into(),
            });
        }
        if !self.family.accepts(self.eta)
            || crate::shape::Shape::of(self.family, self.eta, self.polygon.as_ref(), 1.0).is_err()
        {
            return Err(OutOfRange {
                key: "packing.eta".into(),
                value: self.eta,
                allowed: format!(
                    "for family {} ({}): {}",
                    self.family.name(),
                    self.family.letter(),
                    self.family.eta_range_text()
                ),
            });
        }
        l::PARTICLES.check_as("packing.n", self.n as Real)?;
        l::RMIN.check_as("packing.rmin", self.rmin)?;
        l::PRESSURE.check_as("material.pressure", self.pressure)?;
        l::DENSITY.check_as("material.density", self.density)?;
        match &self.method {
            Method::Cd(p) => p.check().map_err(|e| e.within("method.cd"))?,
            Method::Md(p) => p.check().map_err(|e| e.within("method.md"))?,
        }
        for (i, p) in self.phases.iter().enumerate() {
            p.check().map_err(|e| e.within(&format!("phase[{i}]")))?;
        }
        Ok(())
    }
}

impl Phase {
    /// The phase's settings against their ranges; keys relative to the phase's table.
    pub fn check(&self) -> Result<(), OutOfRange> {
        if let PhaseKind::Shear { inertial_number } = self.kind {
            l::INERTIAL_NUMBER.check(inertial_number)?;
        }
        let e = &self.effects;
        if let Some(f) = e.friction {
            l::FRICTION.check_as("effects.friction.particle", f.particle)?;
            l::FRICTION.check_as("effects.friction.wall", f.wall)?;
        }
        if let Some(g) = e.gravity {
            l::GRAVITY.check_as("effects.gravity", g.acceleration.x)?;
            l::GRAVITY.check_as("effects.gravity", g.acceleration.y)?;
        }
        if let Some(d) = e.damping {
            l::DAMPING_RATE.check_as("effects.damping.rate", d.rate)?;
        }
        let end = &self.end;
        l::END_KINETIC_ENERGY.check_as("end.kinetic_energy", end.kinetic_energy)?;
        l::END_PACKING_FRACTION_CHANGE
            .check_as("end.packing_fraction_change", end.packing_fraction_change)?;
        l::END_WINDOW.check_as("end.window", end.window)?;
        l::END_STRAIN.check_as("end.vertical_strain", end.vertical_strain)?;
        l::END_MAX_STEPS.check_as("end.max_steps", end.max_steps as Real)?;
        if let Some(t) = end.max_time {
            l::END_MAX_TIME.check_as("end.max_time", t)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_compaction_settles_by_its_criteria_or_still_and_balanced_over_a_small_floor() {
        let e = EndCriteria::default();
        let (k, r) = (e.kinetic_energy, e.packing_fraction_change);
        let never = || -> bool { panic!("the balance is not asked for") };
        // Both criteria met: settled, whatever the stresses.
        assert!(e.compaction_settled(0.5 * r, 0.5 * k, never));
        // Still moving: not settled.
        assert!(!e.compaction_settled(2.0 * r, 0.5 * k, never));
        // A kinetic floor of 5× the criterion, ρ still and the load carried: settled.
        assert!(e.compaction_settled(0.05 * r, 5.0 * k, || true));
        // The same floor but the walls' load not carried (still being compacted).
        assert!(!e.compaction_settled(0.05 * r, 5.0 * k, || false));
        // ρ within its criterion but not still enough for the floor rule.
        assert!(!e.compaction_settled(0.5 * r, 5.0 * k, || true));
        // A floor above ten times the criterion is motion, not chatter.
        assert!(!e.compaction_settled(0.0, 20.0 * k, || true));
    }
}
