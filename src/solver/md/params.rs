//! The MD solver's parameters and the defaults they take: for each its meaning, unit,
//! default and the reason for the default. The measurements behind the defaults are
//! in `benches/README.md` (section `solver::md`), with how to reproduce them.

use crate::math::Real;

/// Default `kn / p0`. **(choice)** 10⁵: the typical overlap is `δ / ⟨d⟩ ≈ p0 / kn =
/// 10⁻⁵`, and the benchmark's shear strength is at the rigid (CD) limit, where at 10⁴ it
/// still depends on the stiffness. The cost grows as √(kn / p0) steps per unit of time.
pub const DEFAULT_STIFFNESS_RATIO: Real = 1e5;

/// Default fraction ζ of critical damping. **(choice)** 0.9: restitution
/// `e = exp(−ζπ/√(1−ζ²)) ≈ 1.5·10⁻³`, i.e. practically inelastic collisions, as the
/// benchmark asks (restitution ≈ 0), while staying below critical so the dashpot's
/// explicit stability bound, `2(√(1+ζ²) − ζ)/ω`, is not tightened further.
pub const DEFAULT_DAMPING_RATIO: Real = 0.9;

/// Default `kt / kn`. **(choice)** 1/3, the 2D analogue of the usual 2/7 for spheres:
/// for a disk contact the tangential spring acts on the inverse mass
/// `1/m + R²/I = 3/m`, so `kt = kn / 3` gives tangential and normal oscillations the
/// same period; neither mode then sets a shorter time step.
pub const DEFAULT_TANGENTIAL_RATIO: Real = 1.0 / 3.0;

/// Default time step as a fraction of the contact time `T_c = π √(m_c / kn)`, `m_c` the
/// smallest effective mass along a contact normal (the lightest mass for disks; for
/// other shapes a normal force also turns the grain, see
/// [`MdSolver::new`](super::MdSolver::new)). **(choice)** 1/20: a particle–wall contact
/// is resolved in 20 steps and a contact between two of the most mobile particles in
/// 14; for disks this is a factor ≈ 2.3 below the single-contact stability bound
/// ([`MdSolver::stability_limit`](super::MdSolver::stability_limit)), margin that covers
/// the faster collective modes of a coordinated packing. Measured on the translational
/// `T_c` alone, flat-sided piles at rest kept a kinetic-energy floor (hard case 7).
pub const DEFAULT_TIME_STEP_FRACTION: Real = 1.0 / 20.0;

/// Default Verlet skin in units of the mean diameter ⟨d⟩. **(choice)** 0.05: the list
/// then lasts long on a compacted packing while holding not many more pairs than there
/// are contact points. A larger skin lists more pairs to test every step, a smaller one
/// rebuilds more often.
pub const DEFAULT_SKIN_RATIO: Real = 0.05;

/// Parameters of the MD solver. Units: lengths in ⟨d⟩ (the packing's units), forces in
/// force per unit thickness (2D), pressures in force / length.
///
/// This is what a scene's `[method.md]` validates into; its serialised form (a session's
/// manifest) uses the scene's key names, and keys missing there take the defaults.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct MdParams {
    /// Normal stiffness over the confining pressure, `kn / p0` (dimensionless: in 2D,
    /// `kn` and `p0` are both a force per length). Must be ≥ 1. Default
    /// [`DEFAULT_STIFFNESS_RATIO`].
    #[serde(rename = "stiffness")]
    pub stiffness_ratio: Real,
    /// Fraction ζ of critical damping of each contact's normal (and tangential)
    /// oscillator, `cn = 2 ζ √(m* kn)` with the reduced mass `m*` (dimensionless, ≥ 0).
    /// Default [`DEFAULT_DAMPING_RATIO`].
    #[serde(rename = "damping")]
    pub damping_ratio: Real,
    /// `kt / kn` (dimensionless, > 0). Default [`DEFAULT_TANGENTIAL_RATIO`].
    pub tangential_ratio: Real,
    /// The time step as a fraction of the contact time `T_c = π √(m_c / kn)`
    /// (dimensionless, > 0). Default [`DEFAULT_TIME_STEP_FRACTION`].
    pub time_step_fraction: Real,
    /// Verlet skin in units of the mean diameter (dimensionless, > 0). Default
    /// [`DEFAULT_SKIN_RATIO`].
    pub skin_ratio: Real,
}

impl Default for MdParams {
    fn default() -> Self {
        MdParams {
            stiffness_ratio: DEFAULT_STIFFNESS_RATIO,
            damping_ratio: DEFAULT_DAMPING_RATIO,
            tangential_ratio: DEFAULT_TANGENTIAL_RATIO,
            time_step_fraction: DEFAULT_TIME_STEP_FRACTION,
            skin_ratio: DEFAULT_SKIN_RATIO,
        }
    }
}

impl MdParams {
    /// Every parameter against its range in `limits` (the stability limit, which needs
    /// the masses, is the solver's); the key is the parameter's in `[method.md]`.
    pub fn check(&self) -> Result<(), crate::limits::OutOfRange> {
        use crate::limits as l;
        l::MD_STIFFNESS.check(self.stiffness_ratio)?;
        l::MD_DAMPING.check(self.damping_ratio)?;
        l::MD_TANGENTIAL_RATIO.check(self.tangential_ratio)?;
        l::MD_TIME_STEP_FRACTION.check(self.time_step_fraction)?;
        l::MD_SKIN.check(self.skin_ratio)?;
        Ok(())
    }
}
