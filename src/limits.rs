//! The allowed range of every physical setting, written once, each with its unit and
//! the reason for its bounds.
//!
//! Every way a setting enters the program checks it here: a scene file
//! (`scene::validate`), a command-line override (`cli::scene_args`), an explorer key or
//! a branch option (`Simulation::apply`, through the solvers' own `check`). The scene
//! reference (`docs/reference.md`) lists [`ALL`]; a test keeps the two in step.
//!
//! Lengths are in units where the mean diameter ⟨d⟩ is about 1 (the alert distance,
//! slops and overlap bounds are absolute lengths chosen for it), times in
//! `t0 = ⟨d⟩ √(ρs / p0)`. This module only states and checks ranges: bounds that depend
//! on the state (MD's stability limit, which needs the masses) are checked where the
//! state is known.

use crate::math::Real;

/// The allowed range of one setting: `[min, max]`, either end open, with its unit and
/// why the bounds are where they are.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limit {
    /// The setting's key, as in a scene file (relative to its table).
    pub key: &'static str,
    /// Smallest value.
    pub min: Real,
    /// Whether `min` itself is refused.
    pub min_open: bool,
    /// Largest value.
    pub max: Real,
    /// Whether `max` itself is refused.
    pub max_open: bool,
    /// The unit, or "" for a pure number.
    pub unit: &'static str,
    /// Why the bounds are where they are, in a few words.
    pub why: &'static str,
}

/// A value outside its range: where it was given, the value, and what is allowed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{key} = {value} is not allowed: {allowed}")]
pub struct OutOfRange {
    /// The setting's full key (e.g. `phase[1].effects.friction.particle`).
    pub key: String,
    /// The value given.
    pub value: Real,
    /// The range with its unit and reason.
    pub allowed: String,
}

impl OutOfRange {
    /// The same error under a longer key (`prefix.key`).
    pub fn within(mut self, prefix: &str) -> OutOfRange {
        self.key = format!("{prefix}.{}", self.key);
        self
    }
}

impl Limit {
    /// `v` if it is finite and within the range, else the error naming [`Limit::key`].
    pub fn check(&self, v: Real) -> Result<Real, OutOfRange> {
        self.check_as(self.key, v)
    }

    /// As [`Limit::check`], the error naming `key` (a setting that shares this range).
    pub fn check_as(&self, key: &str, v: Real) -> Result<Real, OutOfRange> {
        let above = if self.min_open {
            v > self.min
        } else {
            v >= self.min
        };
        let below = if self.max_open {
            v < self.max
        } else {
            v <= self.max
        };
        if v.is_finite() && above && below {
            Ok(v)
        } else {
            Err(OutOfRange {
                key: key.to_string(),
                value: v,
                allowed: self.allowed(),
            })
        }
    }

    /// The range as people read it: `a number in (0, 1) (why)`, with the unit.
    pub fn allowed(&self) -> String {
        let unit = if self.unit.is_empty() {
            String::new()
        } else {
            format!(" {}", self.unit)
        };
        format!(
            "a value in {}{}, {}{}{} ({})",
            if self.min_open { "(" } else { "[" },
            number(self.min),
            number(self.max),
            if self.max_open { ")" } else { "]" },
            unit,
            self.why
        )
    }

    /// The same range with another upper bound (a bound set by another setting).
    pub const fn up_to(self, max: Real) -> Limit {
        Limit { max, ..self }
    }
}

/// A number written as people write it: `0.5`, `0.02`, `1.666e-4`, `1e6`, `200000`; whole
/// numbers below 1e15 in full.
pub fn number(v: Real) -> String {
    if v.fract() == 0.0 && v.abs() < 1e15 && (v.abs() < 1e6 || v.abs() % 1e3 != 0.0) {
        format!("{}", v as i64)
    } else {
        let plain = format!("{v}");
        if v.abs() >= 1e-3 && v.abs() < 1e6 && plain.len() <= 12 {
            plain
        } else {
            format!("{v:e}")
        }
    }
}

const fn closed(
    key: &'static str,
    min: Real,
    max: Real,
    unit: &'static str,
    why: &'static str,
) -> Limit {
    Limit {
        key,
        min,
        min_open: false,
        max,
        max_open: false,
        unit,
        why,
    }
}

const fn above(
    key: &'static str,
    min: Real,
    max: Real,
    unit: &'static str,
    why: &'static str,
) -> Limit {
    Limit {
        min_open: true,
        ..closed(key, min, max, unit, why)
    }
}

/// Most particles in a scene or a deposit.
pub const MAX_PARTICLES: usize = 200_000;

/// Number of particles (`packing.n`).
pub const PARTICLES: Limit = closed(
    "n",
    1.0,
    MAX_PARTICLES as Real,
    "particles",
    "beyond, one CD step takes seconds (about 20 µs per particle at 1 000 sweeps) and a biaxial test weeks on one machine: larger systems belong to an MPI engine such as LAMMPS",
);

/// Smallest radius of the polydisperse packing (`packing.rmin`; Rmax = 3 Rmin).
pub const RMIN: Limit = closed(
    "rmin",
    1e-2,
    10.0,
    "length",
    "the alert distance, slops and overlap bounds are lengths set for ⟨d⟩ ≈ 1; the default 1/(3 ln 3) gives ⟨d⟩ = 1",
);

/// Circumscribed radius of a single shape (`grains shape --radius`).
pub const RADIUS: Limit = closed(
    "radius",
    1e-6,
    1e6,
    "length",
    "areas scale as R² and polar moments as R⁴: the numbers for another R are those for R = 1 scaled",
);

/// Confining pressure p0 (`material.pressure`).
pub const PRESSURE: Limit = closed(
    "pressure",
    1e-6,
    1e6,
    "force / length",
    "results scale with p0 through t0; the bounds keep kn and the impulses far from overflow and admit a ×1 000 change",
);

/// Areal density ρs (`material.density`).
pub const DENSITY: Limit = closed(
    "density",
    1e-6,
    1e6,
    "mass / area",
    "results scale with ρs through t0; the bounds keep masses and impulses far from overflow",
);

/// Coulomb friction coefficient μ, between particles or with the walls.
pub const FRICTION: Limit = closed(
    "friction",
    0.0,
    2.0,
    "",
    "granular materials have μ ≲ 1; up to 2 for tests beyond it",
);

/// Inertial number `I = ε̇ ⟨d⟩ √(ρs / p0)` of a shear phase.
pub const INERTIAL_NUMBER: Limit = above(
    "inertial_number",
    0.0,
    1.0,
    "",
    "quasi-static flow needs I ≤ 1e-3; beyond 1 the flow is collisional, not a biaxial test",
);

/// Rate c of the global viscous damping effect.
pub const DAMPING_RATE: Limit = above(
    "rate",
    0.0,
    1e3,
    "1 / t0",
    "at c t0 = 1e3 a grain stops within 1e-3 t0: more damping is a frozen packing",
);

/// Each component of gravity.
pub const GRAVITY: Limit = closed(
    "gravity",
    -1e3,
    1e3,
    "⟨d⟩ / t0²",
    "a grain's weight beyond 1e3 p0 ⟨d⟩ crushes the packing the pressure is meant to hold",
);

/// Compaction's kinetic-energy end criterion, Ek / (N p0 ⟨d⟩²).
pub const END_KINETIC_ENERGY: Limit = above(
    "kinetic_energy",
    0.0,
    1.0,
    "",
    "a packing with Ek / (N p0 ⟨d⟩²) near 1 is a gas, not at rest",
);

/// Compaction's packing-fraction end criterion, |Δρ| / ρ over the window.
pub const END_PACKING_FRACTION_CHANGE: Limit = above(
    "packing_fraction_change",
    0.0,
    0.1,
    "",
    "a relative change of 10 % is not a settled packing",
);

/// Compaction's check window.
pub const END_WINDOW: Limit = above(
    "window",
    0.0,
    1e4,
    "t0",
    "a few t0 see a packing settle; the upper bound is a long run's whole length",
);

/// Shear's final vertical strain.
pub const END_STRAIN: Limit = Limit {
    max_open: true,
    ..above(
        "vertical_strain",
        0.0,
        0.9,
        "",
        "at 0.9 the sample is a tenth of its height, a few grains thick",
    )
};

/// A phase's cap on its duration.
pub const END_MAX_TIME: Limit = above(
    "max_time",
    0.0,
    1e8,
    "t0",
    "a biaxial test to ε = 0.3 at I = 1e-3 lasts 300 t0; the bound is far beyond any run",
);

/// A phase's cap on its steps.
pub const END_MAX_STEPS: Limit = closed(
    "max_steps",
    1.0,
    1e12,
    "steps",
    "a whole number; the bound is far beyond any run",
);

/// CD: alert distance.
pub const CD_ALERT: Limit = above(
    "alert",
    0.0,
    1.0,
    "⟨d⟩",
    "points closer than it are solved for; one ⟨d⟩ lists every neighbour",
);

/// CD: time step; its upper bound is the alert distance per t0 (see
/// [`Limit::up_to`]).
pub const CD_TIME_STEP: Limit = above(
    "time_step",
    0.0,
    2e-2,
    "t0",
    "at most the alert distance per t0: a longer step lets grains moving at ⟨d⟩ / t0 cross it unseen",
);

/// CD: tolerance of the NLGS convergence norm.
pub const CD_TOLERANCE: Limit = Limit {
    max_open: true,
    ..above(
        "tolerance",
        0.0,
        1.0,
        "",
        "a relative norm: 1 accepts any iterate",
    )
};

/// CD: most NLGS sweeps per step.
pub const CD_MAX_ITERATIONS: Limit = closed(
    "max_iterations",
    1.0,
    1e7,
    "sweeps",
    "a whole number; the accuracy study's references use up to 1e5",
);

/// CD: θ of the θ-method.
pub const CD_THETA: Limit = closed(
    "theta",
    0.5,
    1.0,
    "",
    "0.5 the benchmark's; below 0.5 the scheme is unstable",
);

/// CD: largest over-relaxation factor of the adaptive sweeps.
pub const CD_RELAXATION: Limit = Limit {
    max_open: true,
    ..closed(
        "relaxation",
        1.0,
        2.0,
        "",
        "1 sweeps without over-relaxation; at 2 and beyond Gauss–Seidel diverges",
    )
};

/// CD: share of an overlap removed per step.
pub const CD_OVERLAP_CORRECTION: Limit = closed(
    "overlap_correction",
    0.0,
    1.0,
    "",
    "a fraction of the overlap",
);

/// CD: overlap left alone by the correction.
pub const CD_OVERLAP_SLOP: Limit = closed(
    "overlap_slop",
    0.0,
    1e-2,
    "⟨d⟩",
    "the tests hold overlaps below 1e-3 ⟨d⟩",
);

/// CD: step control's overlap budget.
pub const CD_OVERLAP_BUDGET: Limit = above(
    "overlap_budget",
    0.0,
    1e-2,
    "⟨d⟩",
    "the tests hold overlaps below 1e-3 ⟨d⟩",
);

/// MD: normal stiffness over the pressure, kn / p0.
pub const MD_STIFFNESS: Limit = closed(
    "stiffness",
    1e2,
    1e7,
    "",
    "below 100 overlaps reach 1 % of ⟨d⟩ (the benchmark asks ≥ 1e3); steps grow as √(kn/p0), about 1e8 for a biaxial test at 1e7",
);

/// MD: fraction ζ of critical damping of each contact.
pub const MD_DAMPING: Limit = Limit {
    max_open: true,
    ..closed(
        "damping",
        0.0,
        1.0,
        "",
        "a fraction of critical damping; at 1 the dashpot's explicit stability bound vanishes",
    )
};

/// MD: tangential over normal stiffness, kt / kn.
pub const MD_TANGENTIAL_RATIO: Limit = above(
    "tangential_ratio",
    0.0,
    1.0,
    "",
    "a tangential spring stiffer than the normal one sets a shorter stable step for no physics",
);

/// MD: time step as a fraction of the contact time (the stability limit, which needs
/// the masses, is checked by the solver).
pub const MD_TIME_STEP_FRACTION: Limit = above(
    "time_step_fraction",
    0.0,
    1.0,
    "of the contact time",
    "within the explicit scheme's stability limit, about 0.12 for disks, which the solver checks",
);

/// MD: Verlet skin over the mean diameter.
pub const MD_SKIN: Limit = above(
    "skin_ratio",
    0.0,
    1.0,
    "⟨d⟩",
    "a skin of ⟨d⟩ lists every neighbour",
);

/// Every limit, in the order of the scene reference.
pub const ALL: [&Limit; 30] = [
    &PARTICLES,
    &RMIN,
    &RADIUS,
    &PRESSURE,
    &DENSITY,
    &FRICTION,
    &INERTIAL_NUMBER,
    &DAMPING_RATE,
    &GRAVITY,
    &END_KINETIC_ENERGY,
    &END_PACKING_FRACTION_CHANGE,
    &END_WINDOW,
    &END_STRAIN,
    &END_MAX_TIME,
    &END_MAX_STEPS,
    &CD_ALERT,
    &CD_TIME_STEP,
    &CD_TOLERANCE,
    &CD_MAX_ITERATIONS,
    &CD_THETA,
    &CD_OVERLAP_CORRECTION,
    &CD_OVERLAP_SLOP,
    &CD_OVERLAP_BUDGET,
    &CD_RELAXATION,
    &MD_STIFFNESS,
    &MD_DAMPING,
    &MD_TANGENTIAL_RATIO,
    &MD_TIME_STEP_FRACTION,
    &MD_SKIN,
    &THREADS,
];

/// Worker threads (`--threads`).
pub const THREADS: Limit = closed(
    "threads",
    1.0,
    1024.0,
    "threads",
    "results do not depend on it; more threads than cores only add waiting",
);

/// Where each limit's setting is given: scene key(s) and command-line option(s).
const SET_BY: [(&str, &str); 30] = [
    ("n", "`packing.n`, `-n`"),
    ("rmin", "`packing.rmin`, `pack --rmin`"),
    ("radius", "`shape --radius`"),
    ("pressure", "`material.pressure`, `--pressure`"),
    ("density", "`material.density`"),
    (
        "friction",
        "`phase.effects.friction.particle`, `.wall`, `--friction`",
    ),
    (
        "inertial_number",
        "`phase.inertial_number` (shear), `--inertial-number`",
    ),
    ("rate", "`phase.effects.damping.rate`"),
    ("gravity", "`phase.effects.gravity` (each of x, y)"),
    ("kinetic_energy", "`phase.end.kinetic_energy`"),
    (
        "packing_fraction_change",
        "`phase.end.packing_fraction_change`",
    ),
    ("window", "`phase.end.window`"),
    ("vertical_strain", "`phase.end.vertical_strain`, `--strain`"),
    ("max_time", "`phase.end.max_time`, `--max-time`"),
    ("max_steps", "`phase.end.max_steps`, `--max-steps`"),
    (
        "alert",
        "not a scene key: the solver's, recorded in session manifests",
    ),
    (
        "time_step",
        "`method.cd.time_step`, `--dt`, the explorer's time-step keys, `replay --branch --dt`",
    ),
    (
        "tolerance",
        "`method.cd.tolerance`, `--tolerance`, the explorer's tolerance keys, `replay --branch --tolerance`",
    ),
    ("max_iterations", "`method.cd.max_iterations`"),
    (
        "theta",
        "not a scene key: the solver's, recorded in session manifests",
    ),
    (
        "overlap_correction",
        "not a scene key: the solver's, recorded in session manifests",
    ),
    (
        "overlap_slop",
        "not a scene key: the solver's, recorded in session manifests",
    ),
    ("overlap_budget", "`method.cd.overlap_budget`"),
    ("relaxation", "`method.cd.relaxation`, `--relaxation`"),
    (
        "stiffness",
        "`method.md.stiffness`, `--stiffness`, the explorer's stiffness keys, `replay --branch --stiffness`",
    ),
    ("damping", "`method.md.damping`, `--damping`"),
    ("tangential_ratio", "`method.md.tangential_ratio`"),
    (
        "time_step_fraction",
        "`method.md.time_step_fraction`, `--dt` with `--method md`",
    ),
    (
        "skin_ratio",
        "not a scene key: the solver's, recorded in session manifests",
    ),
    ("threads", "`--threads`"),
];

/// The ranges as a Markdown table (the scene reference's, `docs/reference.md`).
pub fn reference_table() -> String {
    let mut t = String::from("| setting | given by | allowed | why |\n|---|---|---|---|\n");
    for l in ALL {
        let by = SET_BY
            .iter()
            .find(|(k, _)| *k == l.key)
            .map_or("", |(_, b)| b);
        let unit = if l.unit.is_empty() {
            String::new()
        } else {
            format!(" {}", l.unit)
        };
        t.push_str(&format!(
            "| {} | {by} | {}{}, {}{}{unit} | {} |\n",
            l.key,
            if l.min_open { "(" } else { "[" },
            number(l.min),
            number(l.max),
            if l.max_open { ")" } else { "]" },
            l.why
        ));
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn open_and_closed_ends_and_non_finite_values() {
        assert!(CD_TOLERANCE.check(0.0).is_err());
        assert!(CD_TOLERANCE.check(1.0).is_err());
        assert!(CD_TOLERANCE.check(0.5).is_ok());
        assert!(FRICTION.check(0.0).is_ok());
        assert!(FRICTION.check(2.0).is_ok());
        assert!(FRICTION.check(Real::NAN).is_err());
        assert!(PRESSURE.check(Real::INFINITY).is_err());
        let e = CD_TIME_STEP.check(1.0).unwrap_err();
        assert_eq!(e.key, "time_step");
        assert!(e.allowed.contains("(0, 0.02] t0"), "{}", e.allowed);
        assert_eq!(number(1.666e-4), "1.666e-4");
        assert_eq!(number(0.05), "0.05");
        assert_eq!(number(1e7), "1e7");
        assert_eq!(number(200_000.0), "200000");
    }

    #[test]
    fn every_key_is_listed_once() {
        let mut keys: Vec<&str> = ALL.iter().map(|l| l.key).collect();
        keys.sort();
        let n = keys.len();
        keys.dedup();
        assert_eq!(keys.len(), n, "a key listed twice");
        for l in ALL {
            assert!(
                SET_BY.iter().any(|(k, _)| *k == l.key),
                "{} says nowhere where it is given",
                l.key
            );
        }
    }
}
