//! The force law of four contact points at once, in the lanes of AVX2's 256-bit
//! registers: lever arms, relative velocity, the normal spring–dashpot, the tangential
//! spring and its Coulomb cap (a select, not a branch), the force and the torques.
//! Each lane runs the scalar `point_force`'s operations in its order, each correctly
//! rounded, so the same bits; four chains in flight instead of the one or two that
//! the out-of-order window holds of the scalar loop.
//!
//! It computes the forces of two particles in contact only: a group with a wall point
//! or a point that does not overlap takes the scalar path, and the caller carries the
//! springs over and adds the forces to the bodies in key order. It runs only where the
//! CPU has AVX2.

use std::arch::x86_64::*;

use std::mem::MaybeUninit;

use super::{Coefs, Kinematics, PointForce};
use crate::contact::ContactPoint;
use crate::math::{Real, Vec2};

/// What four points leave for their states, lane `q` for point `q`: the impulses over
/// the step and the new spring.
pub(super) struct Four {
    pub(super) normal_impulse: [Real; 4],
    pub(super) tangent_impulse: [Real; 4],
    pub(super) spring: [Real; 4],
}

/// `point_force` of four points between particles (no wall), each overlapping, with
/// their springs one step older `spring` and their pairs' dashpots `cn`, written to
/// `out` (a 4 × 4 transpose of the force, torque lanes: four stores); `friction`:
/// friction is declared and μ between particles is positive.
///
/// # Safety
/// The CPU must have AVX2.
#[inline(always)]
pub(super) unsafe fn point_forces<const ROTATE: bool>(
    p: &[ContactPoint; 4],
    spring: [Real; 4],
    cn: &[Real; 4],
    bodies: &Kinematics,
    c: &Coefs,
    friction: bool,
    out: &mut [MaybeUninit<PointForce>; 4],
) -> Four {
    // SAFETY: the caller runs where the CPU has AVX2 (this function's contract).
    unsafe {
        let (ia, ib) = (p.map(|p| p.a as usize), p.map(|p| p.b as usize));
        let (nx, ny) = transpose(p.map(|p| p.normal));
        let (px, py) = transpose(p.map(|p| p.point));
        let gap = from(p.map(|p| p.gap));
        let overlap = neg(gap);
        let (xa, ya) = transpose(ia.map(|i| bodies.position[i]));
        let (xb, yb) = transpose(ib.map(|i| bodies.position[i]));
        let (rax, ray) = (_mm256_sub_pd(px, xa), _mm256_sub_pd(py, ya));
        let (rbx, rby) = (_mm256_sub_pd(px, xb), _mm256_sub_pd(py, yb));
        let (mut vax, mut vay) = transpose(ia.map(|i| bodies.velocity[i]));
        let (mut vbx, mut vby) = transpose(ib.map(|i| bodies.velocity[i]));
        if ROTATE {
            // `v + ω × r`, with `ω × r = (−ω r.y, ω r.x)`.
            let wa = from(ia.map(|i| bodies.spin[i]));
            let wb = from(ib.map(|i| bodies.spin[i]));
            vax = _mm256_add_pd(vax, _mm256_mul_pd(neg(wa), ray));
            vay = _mm256_add_pd(vay, _mm256_mul_pd(wa, rax));
            vbx = _mm256_add_pd(vbx, _mm256_mul_pd(neg(wb), rby));
            vby = _mm256_add_pd(vby, _mm256_mul_pd(wb, rbx));
        }
        let (vx, vy) = (_mm256_sub_pd(vbx, vax), _mm256_sub_pd(vby, vay));
        // `normal_force(overlap, −v·n, kn, cn)`, the overlap known to be positive.
        let rate = neg(_mm256_add_pd(_mm256_mul_pd(vx, nx), _mm256_mul_pd(vy, ny)));
        let cn = from(*cn);
        let kn = _mm256_set1_pd(c.kn);
        let f_n = _mm256_add_pd(_mm256_mul_pd(kn, overlap), _mm256_mul_pd(cn, rate));
        let mut fx = _mm256_mul_pd(nx, f_n);
        let mut fy = _mm256_mul_pd(ny, f_n);
        let dt = _mm256_set1_pd(c.dt);
        let (ft, spring) = if friction {
            // `tangential_force` along t = perp(n) = (−n.y, n.x).
            let tx = neg(ny);
            let ct = _mm256_mul_pd(cn, _mm256_set1_pd(c.kt_over_kn_sqrt));
            let slip = _mm256_add_pd(_mm256_mul_pd(vx, tx), _mm256_mul_pd(vy, nx));
            let spring = _mm256_add_pd(from(spring), _mm256_mul_pd(slip, dt));
            let kt = _mm256_set1_pd(c.kt);
            let trial = _mm256_sub_pd(_mm256_mul_pd(neg(kt), spring), _mm256_mul_pd(ct, slip));
            // `μ max(f_n, 0)`: a NaN force gives 0, as `f64::max`; the sign of a zero cap
            // does not matter (it is compared, then its magnitude taken).
            let cap = _mm256_mul_pd(
                _mm256_set1_pd(c.mu_particle),
                _mm256_max_pd(f_n, _mm256_setzero_pd()),
            );
            let sign = _mm256_set1_pd(-0.0);
            let stick = _mm256_cmp_pd::<_CMP_LE_OQ>(_mm256_andnot_pd(sign, trial), cap);
            // Sliding: `cap.copysign(trial)`, and the spring `−f / kt` that it holds.
            let slide = _mm256_or_pd(_mm256_andnot_pd(sign, cap), _mm256_and_pd(sign, trial));
            let ft = _mm256_blendv_pd(slide, trial, stick);
            let held = _mm256_div_pd(neg(slide), kt);
            let spring = _mm256_blendv_pd(held, spring, stick);
            fx = _mm256_add_pd(fx, _mm256_mul_pd(tx, ft));
            fy = _mm256_add_pd(fy, _mm256_mul_pd(nx, ft));
            (ft, spring)
        } else {
            (_mm256_setzero_pd(), _mm256_setzero_pd())
        };
        let (torque_a, torque_b) = if ROTATE {
            // −cross(ra, f) and cross(rb, f), cross(r, f) = r.x f.y − r.y f.x.
            let ta = _mm256_sub_pd(_mm256_mul_pd(rax, fy), _mm256_mul_pd(ray, fx));
            let tb = _mm256_sub_pd(_mm256_mul_pd(rbx, fy), _mm256_mul_pd(rby, fx));
            (neg(ta), tb)
        } else {
            (_mm256_setzero_pd(), _mm256_setzero_pd())
        };
        // (fx, fy, ta, tb) of lane q is `PointForce` q (`repr(C)`: four f64).
        let lo_a = _mm256_unpacklo_pd(fx, fy); // fx0 fy0 fx2 fy2
        let hi_a = _mm256_unpackhi_pd(fx, fy); // fx1 fy1 fx3 fy3
        let lo_b = _mm256_unpacklo_pd(torque_a, torque_b);
        let hi_b = _mm256_unpackhi_pd(torque_a, torque_b);
        let rows = [
            _mm256_permute2f128_pd::<0x20>(lo_a, lo_b),
            _mm256_permute2f128_pd::<0x20>(hi_a, hi_b),
            _mm256_permute2f128_pd::<0x31>(lo_a, lo_b),
            _mm256_permute2f128_pd::<0x31>(hi_a, hi_b),
        ];
        for (o, r) in out.iter_mut().zip(rows) {
            _mm256_storeu_pd(o.as_mut_ptr().cast::<Real>(), r);
        }
        Four {
            normal_impulse: lanes(_mm256_mul_pd(f_n, dt)),
            tangent_impulse: lanes(_mm256_mul_pd(ft, dt)),
            spring: lanes(spring),
        }
    }
}

/// `−x`, a flip of the sign bit as the scalar negation.
#[inline(always)]
unsafe fn neg(x: __m256d) -> __m256d {
    // SAFETY: the caller runs where the CPU has AVX2 (this function's contract).
    unsafe { _mm256_xor_pd(x, _mm256_set1_pd(-0.0)) }
}

/// Four vectors as lanes of x and of y.
#[inline(always)]
unsafe fn transpose(v: [Vec2; 4]) -> (__m256d, __m256d) {
    // SAFETY: the caller runs where the CPU has AVX2 (this function's contract).
    unsafe {
        let xy = |q: usize| _mm_set_pd(v[q].y, v[q].x);
        // (x0, y0, x2, y2) and (x1, y1, x3, y3).
        let even = _mm256_set_m128d(xy(2), xy(0));
        let odd = _mm256_set_m128d(xy(3), xy(1));
        (_mm256_unpacklo_pd(even, odd), _mm256_unpackhi_pd(even, odd))
    }
}

/// Four values as lanes.
#[inline(always)]
unsafe fn from(v: [Real; 4]) -> __m256d {
    // SAFETY: the caller runs where the CPU has AVX2 (this function's contract).
    unsafe { _mm256_set_pd(v[3], v[2], v[1], v[0]) }
}

/// A register's four lanes.
#[inline(always)]
unsafe fn lanes(v: __m256d) -> [Real; 4] {
    // SAFETY: the caller runs where the CPU has AVX2 (this function's contract).
    unsafe {
        let mut out = [0.0; 4];
        // `out` holds four f64, the unaligned store's width.
        _mm256_storeu_pd(out.as_mut_ptr(), v);
        out
    }
}
