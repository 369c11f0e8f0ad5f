//! The CD solver's parameters: for each its meaning, unit, default and the reason for
//! the default. The measurements behind the defaults are in `benches/README.md`
//! (section `solver::cd`), with how to reproduce them.

use crate::math::Real;

/// Parameters of the CD solver, with units (⟨d⟩ = 1, areal density 1, so that with a
/// confining pressure p0 = 1 the inertial time `⟨d⟩ √(ρ/p0)` is 1).
///
/// This is what a scene's `[method.cd]` validates into; its serialised form (a session's
/// manifest) names the time step `time_step`, and keys missing there take the defaults.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct CdParams {
    /// Time step (time). Default 2e-3 inertial times: at the quasi-static speeds of the
    /// benchmark (≲ 0.1 ⟨d⟩ per inertial time) a grain moves < 1e-3 ⟨d⟩ per step, well
    /// inside the alert distance, and the linearised gap errors (∝ displacement²) stay
    /// below 1e-6 ⟨d⟩.
    #[serde(rename = "time_step")]
    pub dt: Real,
    /// θ of the θ-method (dimensionless, 0.5 < θ ≤ 1 dissipative, 1/2 the benchmark's):
    /// positions advance with `(1 − θ) v⁻ + θ v⁺`.
    pub theta: Real,
    /// Convergence tolerance on the quadratic norm of the sweeps (dimensionless; the
    /// norm is defined with the sweep kernels). Default 1.666e-4, the LMGC90 users'
    /// habit.
    pub tolerance: Real,
    /// Most NLGS sweeps per step. When reached the step goes on with the last iterate
    /// and reports `converged = false`. Default 2 000.
    pub max_iterations: u32,
    /// Alert distance (length): points with a gap below it are handed to the solver,
    /// so that contacts which may close during the step are anticipated. Default
    /// 0.02 ⟨d⟩: about 20 steps of a grain moving at 0.5 ⟨d⟩ per inertial time.
    pub alert: Real,
    /// Start each step from the previous step's impulses (default true). Without it
    /// every step starts from zero and needs far more sweeps.
    pub warm_start: bool,
    /// Fraction β of the part of an existing overlap beyond [`CdParams::overlap_slop`]
    /// removed per step of length `dt` (dimensionless, 0..=1, default 0.2; a step the
    /// step control shortens removes its share). It only acts on overlaps
    /// already there (drift), never on open points; 0 gives the pure velocity Signorini
    /// law.
    pub overlap_correction: Real,
    /// Overlap left alone by the correction (length, default 1e-5 ⟨d⟩). Correcting every
    /// tiny overlap injects a separation velocity β δ / dt each step, which keeps a
    /// static packing agitated (a resting pile then misses its weight balance);
    /// overlaps below the slop are far below the 1e-3 ⟨d⟩ budget and are simply not
    /// allowed to grow.
    pub overlap_slop: Real,
    /// Symmetric Gauss–Seidel: alternate the sweep direction (forward, backward, ...)
    /// over the fixed contact order. Still deterministic. Default false: on compacted
    /// disks under shear it needs *more* sweeps per step, with and without friction.
    pub symmetric: bool,
    /// Partial sweeps: after the first 8 sweeps of a step, 7 sweeps in 8 skip the points
    /// whose impulse is zero, and the convergence norm is evaluated on the full ones
    /// only (see the sweep kernels, "Full and partial sweeps"). Default true: in biaxial
    /// shear a step takes less time than with full sweeps only, for as many sweeps, and
    /// about the same at rest.
    pub partial_sweeps: bool,
    /// Step control (length, ⟨d⟩ = 1; default off): the largest overlap a contact point
    /// may gain before the solve sees it. A point that enters a step approaching at
    /// speed `u` moves in by the explicit half step `(1 − θ) dt u`, which the solve
    /// cannot undo (the law with gap anticipation); with a budget `b` each step is
    /// shortened to `dt' = min(dt, b / ((1 − θ) u_max))`, `u_max` the fastest approach
    /// among the points held, and never below `dt / 1000`. This bounds how far any
    /// approaching point moves in a step, and with it the error of the linearised
    /// rotation of fast spinning grains; the gap is deliberately not counted (a rule
    /// that counts it leaves larger overlaps). Costs steps only while grains collide
    /// fast (a compaction's first instants, a collapse); quasi-static steps are
    /// untouched. Off by default, so that the fixed step of a scene that does not
    /// declare it and every recorded session stay as they were.
    pub overlap_budget: Option<Real>,
    /// Adaptive over-relaxation of the sweeps: the largest ω (dimensionless, 1 ≤ ω < 2;
    /// default 1, none). A solve sweeps at ω = 1 for its first
    /// [`RELAX_AFTER`](super::kernels::RELAX_AFTER) sweeps — a packing at rest converges
    /// within them, untouched — then at ω while the norm of the full sweeps falls, and
    /// back at 1 for two full-sweep periods whenever it grows (see the sweep kernels,
    /// "Relaxation"). The stopping test is unchanged, and stricter for ω > 1 (it
    /// measures the change of a sweep). Off by default until the accuracy study has
    /// measured it: it changes every result, so every recorded session stays as it was.
    pub relaxation: Real,
    /// Correct overlaps on the positions instead of the velocities (default false).
    /// The velocity law's correction lifts an overlapping grain out with a velocity
    /// `β (g + δ)/dt` that it keeps, so a landing grain rises above its contact height
    /// (restitution 0 is then not 0). With this on, the velocity law keeps only the
    /// gap anticipation (`u_n⁺ ≥ 0` at closed points), and the same fraction β of the
    /// overlap beyond δ is removed after the update by displacements that leave the
    /// velocities alone (the solver's `correction` stage). Off by default until the
    /// accuracy study has measured it: it changes every result with an overlap, so
    /// every recorded session stays as it was.
    pub split_correction: bool,
    /// Step along a conjugate direction after each sweep: the nonsmooth nonlinear
    /// conjugate gradient over the NLGS sweeps (`nncg` module docs; default false).
    /// The stopping test is unchanged; on several threads the step runs between
    /// sweeps on the calling thread. Fewer sweeps per step in shear and far fewer without
    /// friction (`benches/README.md`). Off by default: the accuracy study's ladder
    /// `cd-nncg` finds sheared trimers denser with it (ρ* beyond the 1e-3 goal, README),
    /// and it changes every result, so every recorded session stays as it was.
    pub nncg: bool,
}

impl Default for CdParams {
    fn default() -> Self {
        CdParams {
            dt: 2e-3,
            theta: 0.5,
            tolerance: 1.666e-4,
            max_iterations: 2_000,
            alert: 0.02,
            warm_start: true,
            overlap_correction: 0.2,
            overlap_slop: 1e-5,
            symmetric: false,
            partial_sweeps: true,
            overlap_budget: None,
            relaxation: 1.0,
            split_correction: false,
            nncg: false,
        }
    }
}

/// A CD parameter outside its range: its key (as in a scene's `[method.cd]`), its
/// value and what is allowed.
pub type Invalid = crate::limits::OutOfRange;

/// Most sweeps per step allowed (the accuracy study's references use up to 1e5).
pub const MAX_ITERATIONS: u32 = crate::limits::CD_MAX_ITERATIONS.max as u32;

impl CdParams {
    /// Every parameter against its range, the one place the ranges are written (scene
    /// files, command-line overrides and the explorer's knobs all check through it).
    /// The time step's bound is the alert distance per t0: a grain at the quasi-static
    /// speed scale (≈ 1 ⟨d⟩ per t0) must not cross the alert distance in one step, or
    /// contacts are missed.
    pub fn check(&self) -> Result<(), Invalid> {
        use crate::limits as l;
        l::CD_ALERT.check(self.alert)?;
        l::CD_TIME_STEP.up_to(self.alert).check(self.dt)?;
        l::CD_TOLERANCE.check(self.tolerance)?;
        l::CD_MAX_ITERATIONS.check(self.max_iterations as Real)?;
        l::CD_THETA.check(self.theta)?;
        l::CD_OVERLAP_CORRECTION.check(self.overlap_correction)?;
        l::CD_OVERLAP_SLOP.check(self.overlap_slop)?;
        if let Some(b) = self.overlap_budget {
            l::CD_OVERLAP_BUDGET.check(b)?;
        }
        l::CD_RELAXATION.check(self.relaxation)?;
        Ok(())
    }
}
