//! Molecular dynamics contact laws: a linear spring–dashpot in the normal direction
//! and an incremental linear spring capped by Coulomb's law in the tangential one
//! (Cundall & Strack 1979; LAMMPS `gran/hooke/history`).
//!
//! Conventions (those of `contact::ContactPoint`): the normal `n` points from body `a`
//! to body `b`, the tangent is `t = perp(n)`; forces are the force **on `b`** (the force
//! on `a` is the opposite), positive normal force repels. The overlap is `δ = −gap`.
//! In 2D with unit thickness a force is a force per unit length of the third direction,
//! so the stiffnesses `kn`, `kt` are force / length² × length = force per length of
//! overlap per unit thickness, and `kn / p0` (p0 a force / length) is dimensionless.
//!
//! * [`normal_force`]: `f_n = kn δ + cn δ̇` while `δ > 0`, zero otherwise. **(choice)**
//!   The dashpot is not clipped: near the end of a damped contact the normal force may
//!   pull slightly (as in LAMMPS without `limit_damping`). This keeps the restitution
//!   coefficient exactly `e = exp(−ζπ/√(1−ζ²))` ([`restitution`]); clipping would raise
//!   it (by 2 % at ζ = 0.1, Schwager & Pöschel 2007) and make it depend on the time
//!   step. [`normal_force_clipped`] is the clipped variant, for callers who want it.
//! * [`dashpot`]: `cn = 2 ζ √(m* kn)` with the reduced mass `m* = m_a m_b / (m_a + m_b)`
//!   (`m* = m_a` against a wall, whose mass is treated as infinite): ζ is the fraction of
//!   critical damping of the two-body oscillator.
//! * [`tangential_force`]: the spring elongation `ξ` (a scalar along `t`, so it turns
//!   with the contact frame) grows by `v_t dt`; the trial force `−kt ξ − ct v_t` is capped
//!   at `μ max(f_n, 0)`; when the cap is reached the contact slides and `ξ` is set so
//!   that the spring alone carries the capped force (no stored elastic energy beyond
//!   the Coulomb limit).
//!
//! This module computes local forces only: no geometry, no bodies, no integration.

use crate::math::{PI, Real};

/// Normal force on `b` (force, positive = repulsive) of the linear spring–dashpot for
/// an overlap `overlap = −gap` (length) growing at `overlap_rate` (length / time), with
/// stiffness `kn` (force / length) and dashpot `cn` (force · time / length). Zero when
/// the surfaces do not overlap. Not clipped at zero (see the module docs).
#[inline(always)]
pub fn normal_force(overlap: Real, overlap_rate: Real, kn: Real, cn: Real) -> Real {
    if overlap > 0.0 {
        kn * overlap + cn * overlap_rate
    } else {
        0.0
    }
}

/// [`normal_force`] clipped at zero: the dashpot never pulls (cohesionless grains).
/// The restitution coefficient then departs from [`restitution`].
#[inline(always)]
pub fn normal_force_clipped(overlap: Real, overlap_rate: Real, kn: Real, cn: Real) -> Real {
    normal_force(overlap, overlap_rate, kn, cn).max(0.0)
}

/// Dashpot coefficient `2 ζ √(m* k)` (force · time / length) giving the fraction `zeta`
/// of critical damping to a spring of stiffness `k` (force / length) between bodies of
/// reduced mass `reduced_mass` (mass).
#[inline(always)]
pub fn dashpot(zeta: Real, reduced_mass: Real, k: Real) -> Real {
    2.0 * zeta * (reduced_mass * k).sqrt()
}

/// Reduced mass `m_a m_b / (m_a + m_b)` (mass); `m_b = ∞` (a wall) gives `m_a`.
#[inline(always)]
pub fn reduced_mass(ma: Real, mb: Real) -> Real {
    if mb.is_infinite() {
        ma
    } else {
        ma * mb / (ma + mb)
    }
}

/// The restitution coefficient of the (unclipped) linear spring–dashpot,
/// `e = exp(−ζπ/√(1−ζ²))` for `ζ < 1`, and 0 for `ζ ≥ 1` (no rebound).
pub fn restitution(zeta: Real) -> Real {
    if zeta >= 1.0 {
        0.0
    } else {
        (-zeta * PI / (1.0 - zeta * zeta).sqrt()).exp()
    }
}

/// Duration `π √(m / k)` (time) of an undamped contact of a mass `m` on a spring `k`
/// (half a period of the oscillator).
pub fn contact_time(mass: Real, k: Real) -> Real {
    PI * (mass / k).sqrt()
}

/// Parameters of the tangential law at one contact point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tangential {
    /// Tangential stiffness `kt` (force / length).
    pub kt: Real,
    /// Tangential dashpot `ct` (force · time / length).
    pub ct: Real,
    /// Friction coefficient μ (dimensionless).
    pub mu: Real,
}

/// Tangential force on `b` along `perp(n)` (force), updating the spring elongation
/// `spring` (length) by the sliding velocity `slip` (velocity of `b` relative to `a` at
/// the contact point, along `perp(n)`; length / time) over `dt` (time), and capping
/// the force at `μ max(normal_force, 0)`. Returns `(force, sliding)`.
#[inline(always)]
pub fn tangential_force(
    spring: &mut Real,
    slip: Real,
    dt: Real,
    normal_force: Real,
    law: Tangential,
) -> (Real, bool) {
    *spring += slip * dt;
    let trial = -law.kt * *spring - law.ct * slip;
    let cap = law.mu * normal_force.max(0.0);
    if trial.abs() <= cap {
        (trial, false)
    } else {
        let f = cap.copysign(trial);
        *spring = -f / law.kt;
        (f, true)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normal_force_is_zero_without_overlap_and_linear_with_it() {
        assert_eq!(normal_force(-1e-3, 5.0, 100.0, 1.0), 0.0);
        assert_eq!(normal_force(0.0, 5.0, 100.0, 1.0), 0.0);
        assert!((normal_force(1e-2, 0.0, 100.0, 1.0) - 1.0).abs() < 1e-15);
        // The dashpot adds while approaching and may pull while separating.
        assert!((normal_force(1e-2, 0.5, 100.0, 1.0) - 1.5).abs() < 1e-15);
        assert!(normal_force(1e-2, -2.0, 100.0, 1.0) < 0.0);
        assert_eq!(normal_force_clipped(1e-2, -2.0, 100.0, 1.0), 0.0);
    }

    #[test]
    fn critical_dashpot_and_reduced_mass() {
        // Critical damping of m x'' + c x' + k x = 0 is c = 2 √(k m).
        assert!((dashpot(1.0, 4.0, 9.0) - 12.0).abs() < 1e-14);
        assert_eq!(reduced_mass(2.0, 2.0), 1.0);
        assert_eq!(reduced_mass(3.0, Real::INFINITY), 3.0);
        assert_eq!(restitution(0.0), 1.0);
        assert_eq!(restitution(1.0), 0.0);
        assert!((contact_time(4.0, 1.0) - 2.0 * PI).abs() < 1e-14);
    }

    #[test]
    fn tangential_spring_sticks_then_slides_at_the_coulomb_cap() {
        let law = Tangential {
            kt: 10.0,
            ct: 0.0,
            mu: 0.5,
        };
        let mut xi = 0.0;
        // Small slip: elastic, force −kt ξ.
        let (f, sliding) = tangential_force(&mut xi, 0.01, 1.0, 1.0, law);
        assert!(!sliding && (f + 0.1).abs() < 1e-15 && (xi - 0.01).abs() < 1e-15);
        // Large slip: capped at μ f_n, spring reset to carry exactly the cap.
        let (f, sliding) = tangential_force(&mut xi, 1.0, 1.0, 1.0, law);
        assert!(sliding && (f + 0.5).abs() < 1e-15 && (xi - 0.05).abs() < 1e-15);
        // Reversal from the cap: the spring unloads elastically.
        let (f, sliding) = tangential_force(&mut xi, -0.02, 1.0, 1.0, law);
        assert!(!sliding && (f + 0.3).abs() < 1e-14);
        // No normal force, no friction, whatever the spring.
        let (f, _) = tangential_force(&mut xi, 0.0, 1.0, -1.0, law);
        assert_eq!(f, 0.0);
        assert_eq!(xi, 0.0);
    }
}
