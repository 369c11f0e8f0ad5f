//! The local Signorini–Coulomb problem of contact dynamics, solved exactly.
//!
//! At one contact point, in the local frame `(n, t)` (`n` from body `a` to body `b`,
//! `t = perp(n)`), the solver of the whole system (NLGS) freezes every other impulse
//! and asks for the impulse `r = (r_n, r_t)` (force × time, acting on `b`; `−r` on `a`)
//! such that the local velocity
//!
//! ```text
//! U = q + W r,       W = [[w_nn, w_nt], [w_nt, w_tt]]  (symmetric positive definite)
//! ```
//!
//! satisfies, exactly (no regularisation, no relaxed cone):
//!
//! * **Signorini**: `0 ≤ r_n ⊥ U_n ≥ 0` (here `U_n` is the solver's gap-anticipated
//!   normal velocity, see `solver::cd`);
//! * **Coulomb**: `|r_t| ≤ μ r_n`; if `|r_t| < μ r_n` then `U_t = 0` (stick); if
//!   `U_t ≠ 0` then `r_t = −μ r_n sign(U_t)` (slide, friction opposing the slip).
//!
//! `q` is the local velocity the point would have with `r = 0`, and `W` is the local
//! Delassus matrix: `w_nt ≠ 0` for non-circular bodies and off-centre points, which
//! couples the normal and tangential parts; the general case is solved by enumerating
//! the four possible states (separation, stick, slide towards `+t`, slide towards `−t`),
//! each a 2×2 linear problem with a closed-form solution.
//!
//! **Existence.** Writing `r_t = λ r_n` with `λ ∈ [−μ, μ]` and `U_n = 0`, the tangential
//! velocity times `w_nn + λ w_nt` is affine in `λ`; as long as `μ |w_nt| < w_nn` every
//! denominator is positive and one of stick / slide(+) / slide(−) holds (intermediate
//! value theorem), so the enumeration always succeeds. For `μ |w_nt| ≥ w_nn` (very
//! large friction on very eccentric points — a Painlevé-like case that the benchmark's
//! μ = 0.5 never reaches) a solution may not exist in this form; [`solve`] then returns
//! the admissible state with the smallest violation and flags it.
//!
//! This module does not know bodies, walls, time steps or the global iteration.

use crate::math::Real;

/// The local problem at one contact point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LocalProblem {
    /// `w_nn` (1 / mass): normal–normal entry of the local Delassus matrix.
    pub w_nn: Real,
    /// `w_nt` (1 / mass): normal–tangent coupling (0 for disks).
    pub w_nt: Real,
    /// `w_tt` (1 / mass): tangent–tangent entry.
    pub w_tt: Real,
    /// `q_n` (length / time): normal velocity with zero impulse at this point.
    pub q_n: Real,
    /// `q_t` (length / time): tangential velocity with zero impulse at this point.
    pub q_t: Real,
    /// Friction coefficient μ ≥ 0.
    pub mu: Real,
}

/// Which state the exact solution is in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LocalState {
    /// `r = 0`, `U_n ≥ 0`.
    Separation,
    /// `U = 0` (or `U_n = 0`, `r_t = 0` without friction), `|r_t| ≤ μ r_n`.
    Stick,
    /// `U_n = 0`, `r_t = −μ r_n`, `U_t ≥ 0`: the point slips towards `+t`.
    SlidePositive,
    /// `U_n = 0`, `r_t = +μ r_n`, `U_t ≤ 0`: the point slips towards `−t`.
    SlideNegative,
    /// No state satisfied the law exactly (only possible if `μ |w_nt| ≥ w_nn`); the
    /// least violating admissible impulse was returned.
    Fallback,
}

/// Exact frictional solve for a disk-like point (`w_nt = 0`): the normal and tangential
/// parts decouple; `r_n = max(0, −q_n / w_nn)` and `r_t` is the stick impulse projected
/// on `[−μ r_n, μ r_n]`.
#[inline(always)]
pub fn solve_decoupled(w_nn: Real, w_tt: Real, q_n: Real, q_t: Real, mu: Real) -> (Real, Real) {
    if q_n >= 0.0 {
        return (0.0, 0.0);
    }
    let rn = -q_n / w_nn;
    let bound = mu * rn;
    let rt = (-q_t / w_tt).clamp(-bound, bound);
    (rn, rt)
}

/// The exact decoupled solution (`w_nt = 0`) from the stick impulses: given
/// `x_n = −q_n / w_nn` and `x_t = −q_t / w_tt` (which a solver may get from the current
/// local velocity as `r⁰ − U / w` without forming `q`), `r_n = max(0, x_n)` and `r_t`
/// is `x_t` projected on `[−μ r_n, μ r_n]`. Branch-free (stick and slip alternate
/// unpredictably in a sweep); a NaN `x_n` gives `r_n = 0`.
#[inline(always)]
pub fn decoupled_from_stick(x_n: Real, x_t: Real, mu: Real) -> (Real, Real) {
    let rn = if x_n > 0.0 { x_n } else { 0.0 };
    let bound = mu * rn;
    let upper = if x_t < bound { x_t } else { bound };
    let rt = if upper > -bound { upper } else { -bound };
    (rn, rt)
}

/// The reciprocals the general solve needs that depend only on `W` and `μ`: a solver
/// that solves the same point many times (NLGS sweeps) computes them once and
/// multiplies instead of dividing ([`solve_prepared`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LocalInverses {
    /// `1 / w_nn`.
    pub inv_nn: Real,
    /// `1 / det W`.
    pub inv_det: Real,
    /// `1 / (w_nn − s μ w_nt)` for sliding towards `+t` (`s = +1`, index 0) and
    /// towards `−t` (`s = −1`, index 1); 0 when that denominator is not positive (no
    /// such state).
    pub inv_slide: [Real; 2],
}

impl LocalInverses {
    /// The reciprocals for `W = [[w_nn, w_nt], [w_nt, w_tt]]` and friction `mu`.
    pub fn new(w_nn: Real, w_nt: Real, w_tt: Real, mu: Real) -> LocalInverses {
        let slide = |s: Real| {
            let den = w_nn - s * mu * w_nt;
            if den > 0.0 { 1.0 / den } else { 0.0 }
        };
        LocalInverses {
            inv_nn: 1.0 / w_nn,
            inv_det: 1.0 / (w_nn * w_tt - w_nt * w_nt),
            inv_slide: [slide(1.0), slide(-1.0)],
        }
    }
}

/// The exact solution `(r_n, r_t)` of the local Signorini–Coulomb problem and its state,
/// with the reciprocals of `W` computed beforehand ([`LocalInverses`]): products
/// instead of divisions, for a point solved many times in NLGS sweeps.
#[inline(always)]
pub fn solve_prepared(p: &LocalProblem, inv: &LocalInverses) -> (Real, Real, LocalState) {
    let LocalProblem {
        w_nn,
        w_nt,
        w_tt,
        q_n,
        q_t,
        mu,
    } = *p;
    // Separation: with r = 0 the point does not close.
    if q_n >= 0.0 {
        return (0.0, 0.0, LocalState::Separation);
    }
    if mu == 0.0 {
        return (-q_n * inv.inv_nn, 0.0, LocalState::Stick);
    }
    // Stick: U = 0, r = −W⁻¹ q.
    let rn = (w_nt * q_t - w_tt * q_n) * inv.inv_det;
    let rt = (w_nt * q_n - w_nn * q_t) * inv.inv_det;
    if rn >= 0.0 && rt.abs() <= mu * rn {
        return (rn, rt, LocalState::Stick);
    }
    // Slide with r_t = −s μ r_n, s = sign(U_t): try first the direction opposite to the
    // stick impulse that overshot the cone, then the other one.
    let first: Real = if rt > 0.0 { -1.0 } else { 1.0 };
    let mut best = (0.0, 0.0, Real::INFINITY);
    for s in [first, -first] {
        let inv_den = inv.inv_slide[(s < 0.0) as usize];
        if inv_den > 0.0 {
            let rn = -q_n * inv_den;
            let rt = -s * mu * rn;
            let ut = q_t + w_nt * rn + w_tt * rt;
            if s * ut >= 0.0 {
                let state = if s > 0.0 {
                    LocalState::SlidePositive
                } else {
                    LocalState::SlideNegative
                };
                return (rn, rt, state);
            }
            let violation = (s * ut).abs();
            if violation < best.2 {
                best = (rn, rt, violation);
            }
        }
    }
    if best.2.is_finite() {
        (best.0, best.1, LocalState::Fallback)
    } else {
        // Both slide denominators non-positive: keep the frictionless closing impulse.
        (-q_n * inv.inv_nn, 0.0, LocalState::Fallback)
    }
}

/// The exact solution `(r_n, r_t)` of the local Signorini–Coulomb problem, and its state:
/// [`solve_prepared`] with the reciprocals computed here, so that there is one local
/// solver and the tests below check the one the NLGS runs.
#[inline(always)]
pub fn solve(p: &LocalProblem) -> (Real, Real, LocalState) {
    solve_prepared(p, &LocalInverses::new(p.w_nn, p.w_nt, p.w_tt, p.mu))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Checks the Signorini–Coulomb conditions at `r` for problem `p`, to a tolerance
    /// relative to the problem's scales. Returns a description of the first violation.
    fn violation(p: &LocalProblem, rn: Real, rt: Real) -> Option<String> {
        let un = p.q_n + p.w_nn * rn + p.w_nt * rt;
        let ut = p.q_t + p.w_nt * rn + p.w_tt * rt;
        let vscale = p.q_n.abs() + p.q_t.abs() + 1e-300;
        let rscale = vscale / p.w_nn.min(p.w_tt) + 1e-300;
        let (ev, er) = (1e-9 * vscale, 1e-9 * rscale);
        if !(rn.is_finite() && rt.is_finite()) {
            return Some("non-finite".into());
        }
        if rn < -er {
            return Some(format!("r_n < 0: {rn}"));
        }
        if un < -ev {
            return Some(format!("U_n < 0: {un}"));
        }
        if rn > er && un > ev {
            return Some(format!("complementarity: r_n {rn}, U_n {un}"));
        }
        if rt.abs() > p.mu * rn + er {
            return Some(format!(
                "outside the cone: |r_t| {} > μ r_n {}",
                rt.abs(),
                p.mu * rn
            ));
        }
        if ut.abs() > ev {
            // Slipping: friction saturated and opposite to the slip.
            if rn > er && (rt.abs() - p.mu * rn).abs() > er {
                return Some(format!("slips ({ut}) without a saturated cone"));
            }
            if rt * ut > ev * er {
                return Some(format!("friction {rt} along the slip {ut}"));
            }
        }
        None
    }

    fn spd(a: Real, b: Real, c: Real) -> (Real, Real, Real) {
        // W = L Lᵀ with L = [[a, 0], [b, c]], a, c > 0: always SPD.
        (a * a, a * b, b * b + c * c)
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(20_000))]

        /// For random SPD W (in the regime μ|w_nt| < w_nn where a solution is proven to
        /// exist), random free velocities and μ, the result satisfies the law exactly.
        #[test]
        fn the_local_solution_satisfies_signorini_and_coulomb(
            a in 0.1f64..3.0, b_frac in -1.0f64..1.0, c in 0.1f64..3.0,
            q_n in -2.0f64..2.0, q_t in -2.0f64..2.0, mu in 0.0f64..1.5,
        ) {
            // |b| < a / μ keeps μ |w_nt| = μ a |b| below w_nn = a².
            let b = b_frac * (0.999 * a / mu.max(1e-9)).min(3.0);
            let (w_nn, w_nt, w_tt) = spd(a, b, c);
            prop_assert!(mu * w_nt.abs() < w_nn);
            let p = LocalProblem { w_nn, w_nt, w_tt, q_n, q_t, mu };
            let (rn, rt, state) = solve(&p);
            prop_assert_ne!(state, LocalState::Fallback);
            if let Some(v) = violation(&p, rn, rt) {
                prop_assert!(false, "{v} for {p:?} → ({rn}, {rt}, {state:?})");
            }
        }

        /// With w_nt = 0 the fast decoupled solve equals the general one.
        #[test]
        fn the_decoupled_solve_is_the_general_one_for_disks(
            w_nn in 0.1f64..5.0, w_tt in 0.1f64..5.0,
            q_n in -2.0f64..2.0, q_t in -2.0f64..2.0, mu in 0.0f64..1.5,
        ) {
            let p = LocalProblem { w_nn, w_nt: 0.0, w_tt, q_n, q_t, mu };
            let (rn, rt, _) = solve(&p);
            let (rn2, rt2) = solve_decoupled(w_nn, w_tt, q_n, q_t, mu);
            prop_assert!((rn - rn2).abs() <= 1e-12 * (1.0 + rn.abs()));
            prop_assert!((rt - rt2).abs() <= 1e-12 * (1.0 + rt.abs()));
            prop_assert!(violation(&p, rn2, rt2).is_none());
        }

        /// Outside the proven regime the solver still returns finite, admissible impulses.
        #[test]
        fn the_fallback_is_finite_and_in_the_cone(
            a in 0.1f64..3.0, b in -3.0f64..3.0, c in 0.1f64..3.0,
            q_n in -2.0f64..2.0, q_t in -2.0f64..2.0, mu in 0.0f64..20.0,
        ) {
            let (w_nn, w_nt, w_tt) = spd(a, b, c);
            let p = LocalProblem { w_nn, w_nt, w_tt, q_n, q_t, mu };
            let (rn, rt, _) = solve(&p);
            prop_assert!(rn.is_finite() && rt.is_finite() && rn >= 0.0);
            prop_assert!(rt.abs() <= mu * rn * (1.0 + 1e-12) + 1e-300);
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(20_000))]

        /// The prepared solve picks the same state as the reference one and the same
        /// impulses up to rounding, and satisfies the law.
        #[test]
        fn the_prepared_solve_is_the_reference_one(
            a in 0.1f64..3.0, b_frac in -1.0f64..1.0, c in 0.1f64..3.0,
            q_n in -2.0f64..2.0, q_t in -2.0f64..2.0, mu in 0.0f64..1.5,
        ) {
            let b = b_frac * (0.999 * a / mu.max(1e-9)).min(3.0);
            let (w_nn, w_nt, w_tt) = spd(a, b, c);
            let p = LocalProblem { w_nn, w_nt, w_tt, q_n, q_t, mu };
            let (rn, rt, state) = solve(&p);
            let (rn2, rt2, state2) = solve_prepared(&p, &LocalInverses::new(w_nn, w_nt, w_tt, mu));
            prop_assert_eq!(state, state2);
            let scale = 1e-12 * (1.0 + rn.abs() + rt.abs());
            prop_assert!((rn - rn2).abs() <= scale && (rt - rt2).abs() <= scale);
            prop_assert!(violation(&p, rn2, rt2).is_none());
        }

        /// The decoupled solve from the stick impulses is the decoupled solve.
        #[test]
        fn decoupled_from_stick_is_the_decoupled_solve(
            w_nn in 0.1f64..5.0, w_tt in 0.1f64..5.0,
            q_n in -2.0f64..2.0, q_t in -2.0f64..2.0, mu in 0.0f64..1.5,
        ) {
            let (rn, rt) = solve_decoupled(w_nn, w_tt, q_n, q_t, mu);
            let (rn2, rt2) = decoupled_from_stick(-q_n / w_nn, -q_t / w_tt, mu);
            prop_assert_eq!((rn, rt), (rn2, rt2));
        }
    }

    #[test]
    fn each_state_is_reached() {
        let base = LocalProblem {
            w_nn: 1.0,
            w_nt: 0.3,
            w_tt: 2.0,
            q_n: -1.0,
            q_t: 0.0,
            mu: 0.5,
        };
        assert_eq!(
            solve(&LocalProblem { q_n: 1.0, ..base }).2,
            LocalState::Separation
        );
        assert_eq!(solve(&base).2, LocalState::Stick);
        let (rn, rt, s) = solve(&LocalProblem { q_t: 5.0, ..base });
        assert_eq!(s, LocalState::SlidePositive);
        assert!((rt + 0.5 * rn).abs() < 1e-15);
        let (rn, rt, s) = solve(&LocalProblem { q_t: -5.0, ..base });
        assert_eq!(s, LocalState::SlideNegative);
        assert!((rt - 0.5 * rn).abs() < 1e-15);
    }
}
