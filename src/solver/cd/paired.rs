//! The forward disk sweep two rows at a time, on the two lanes of SSE2 (part of every
//! x86-64 processor, so no run-time detection).
//!
//! Two rows that share no body can be solved at once: neither reads what the other
//! writes, so the pair gives what the two rows one after the other give. The colour
//! blocks (`schedule`) put such rows next to each other. The kernel takes each row
//! with the next row it would visit (a partial sweep's idle rows in between are
//! skipped anyway) and solves both in the lanes when their four bodies differ, and
//! the row alone otherwise ([`kernels::disk_row`]). Each lane does the scalar row's
//! operations in the scalar row's order — products, sums, the branch-free Coulomb
//! projection as compares and masks, no fused multiply-add — and the pair's terms
//! enter the norm's sums in row order, so the bits are the one-by-one sweep's (a test
//! compares them). What it does not do: pair rows without friction (they cost half as
//! much and pairing them saved nothing measurable), rows on backward sweeps (those
//! run one by one), or general rows (their local solve branches).
//!
//! [`kernels::disk_row`]: super::kernels::disk_row

use super::kernels::{Sums, Vels, disk_row};
use super::rows::DiskRow;
use crate::math::Real;
use std::arch::x86_64::{
    __m128d, _mm_add_pd, _mm_and_pd, _mm_andnot_pd, _mm_cmpgt_pd, _mm_cmplt_pd, _mm_cvtsd_f64,
    _mm_loadu_pd, _mm_mul_pd, _mm_or_pd, _mm_set_pd, _mm_set1_pd, _mm_setzero_pd, _mm_storeh_pd,
    _mm_storel_pd, _mm_storeu_pd, _mm_sub_pd, _mm_unpackhi_pd, _mm_unpacklo_pd, _mm_xor_pd,
};

/// The forward sweep over frictional disk rows, pairing independent rows (module
/// docs).
pub(super) fn disk_loop<const PARTIAL: bool>(rows: &mut [DiskRow], vel: Vels, omega: Real) -> Sums {
    let mut sums = Sums::default();
    let len = rows.len();
    let idle = |r: &DiskRow| PARTIAL && r.rn == 0.0 && r.rt == 0.0;
    let mut k = 0;
    while k < len {
        if idle(&rows[k]) {
            k += 1;
            continue;
        }
        let mut j = k + 1;
        while PARTIAL && j < len && idle(&rows[j]) {
            j += 1;
        }
        if j == len || shares_a_body(&rows[k], &rows[j]) {
            disk_row::<true>(&mut rows[k], vel, omega, &mut sums);
            k = j;
            continue;
        }
        let (head, tail) = rows.split_at_mut(j);
        disk_pair(&mut head[k], &mut tail[0], vel, omega, &mut sums);
        k = j + 1;
    }
    sums
}

#[inline(always)]
fn shares_a_body(r: &DiskRow, s: &DiskRow) -> bool {
    r.a == s.a || r.a == s.b || r.b == s.a || r.b == s.b
}

/// Lane 0 from `r0`'s field, lane 1 from `r1`'s.
#[inline(always)]
fn two(x0: Real, x1: Real) -> __m128d {
    // SAFETY: SSE2 is part of every x86-64 processor (module docs).
    unsafe { _mm_set_pd(x1, x0) }
}

/// `if m { x } else { y }` lane by lane (`m` all ones or all zeros).
#[inline(always)]
fn select(m: __m128d, x: __m128d, y: __m128d) -> __m128d {
    // SAFETY: as in `two`.
    unsafe { _mm_or_pd(_mm_and_pd(m, x), _mm_andnot_pd(m, y)) }
}

/// Frictional rows `r0` and `r1`, which share no body, solved at once: [`disk_row`]'s
/// arithmetic in each lane, the sums in row order.
#[inline(always)]
fn disk_pair(r0: &mut DiskRow, r1: &mut DiskRow, vel: Vels, omega: Real, sums: &mut Sums) {
    let (a0, b0, a1, b1) = (r0.a as usize, r0.b as usize, r1.a as usize, r1.b as usize);
    assert!(a0 < vel.len && b0 < vel.len && a1 < vel.len && b1 < vel.len);
    assert!(a0 != b0 && a1 != b1);
    // SAFETY: the four indices were checked against the slots just above and are
    // distinct (the caller checked that the rows share no body), so the four
    // references alias nothing; no other thread touches these bodies (see `Vels`).
    let (pa0, pb0, pa1, pb1) = unsafe {
        (
            &mut *vel.ptr.add(a0),
            &mut *vel.ptr.add(b0),
            &mut *vel.ptr.add(a1),
            &mut *vel.ptr.add(b1),
        )
    };
    // SAFETY: SSE2 is part of every x86-64 processor; each load and store reads or
    // writes two consecutive `f64`s of one slot (`x` and `y`, laid out one after the
    // other: `Vel` is `repr(C)`), or one `f64`.
    unsafe {
        let a0xy = _mm_loadu_pd(&pa0.x);
        let a1xy = _mm_loadu_pd(&pa1.x);
        let b0xy = _mm_loadu_pd(&pb0.x);
        let b1xy = _mm_loadu_pd(&pb1.x);
        let (ax, ay) = (_mm_unpacklo_pd(a0xy, a1xy), _mm_unpackhi_pd(a0xy, a1xy));
        let (bx, by) = (_mm_unpacklo_pd(b0xy, b1xy), _mm_unpackhi_pd(b0xy, b1xy));
        let (nx, ny) = (two(r0.nx, r1.nx), two(r0.ny, r1.ny));
        let dx = _mm_sub_pd(bx, ax);
        let dy = _mm_sub_pd(by, ay);
        let un = _mm_add_pd(
            _mm_add_pd(_mm_mul_pd(nx, dx), _mm_mul_pd(ny, dy)),
            two(r0.bias, r1.bias),
        );
        let rn0 = two(r0.rn, r1.rn);
        let om = _mm_set1_pd(omega);
        let xn = _mm_sub_pd(
            rn0,
            _mm_mul_pd(om, _mm_mul_pd(un, two(r0.inv_nn, r1.inv_nn))),
        );
        // r_n = max(0, x_n) as `law::decoupled_from_stick` writes it: x_n > 0 or 0.
        let rn = _mm_and_pd(_mm_cmpgt_pd(xn, _mm_setzero_pd()), xn);
        let dn = _mm_sub_pd(rn, rn0);
        _mm_storel_pd(&mut r0.rn, rn);
        _mm_storeh_pd(&mut r1.rn, rn);
        let ima = two(r0.ima, r1.ima);
        let imb_n = two(r0.imb_n, r1.imb_n);
        let w_nn = two(r0.w_nn, r1.w_nn);
        let aw = two(pa0.w, pa1.w);
        let bw = two(pb0.w, pb1.w);
        let rt0 = two(r0.rt, r1.rt);
        let ut = _mm_sub_pd(
            _mm_add_pd(
                _mm_sub_pd(_mm_mul_pd(nx, dy), _mm_mul_pd(ny, dx)),
                _mm_mul_pd(two(r0.cb_t, r1.cb_t), bw),
            ),
            _mm_mul_pd(two(r0.ca_t, r1.ca_t), aw),
        );
        let xt = _mm_sub_pd(
            rt0,
            _mm_mul_pd(om, _mm_mul_pd(ut, two(r0.inv_tt, r1.inv_tt))),
        );
        // r_t: x_t projected on [−μ r_n, μ r_n], the two compares of the law.
        let bound = _mm_mul_pd(two(r0.mu, r1.mu), rn);
        let upper = select(_mm_cmplt_pd(xt, bound), xt, bound);
        let lower = _mm_xor_pd(bound, _mm_set1_pd(-0.0));
        let rt = select(_mm_cmpgt_pd(upper, lower), upper, lower);
        let dtg = _mm_sub_pd(rt, rt0);
        _mm_storel_pd(&mut r0.rt, rt);
        _mm_storeh_pd(&mut r1.rt, rt);
        let px = _mm_sub_pd(_mm_mul_pd(dn, nx), _mm_mul_pd(dtg, ny));
        let py = _mm_add_pd(_mm_mul_pd(dn, ny), _mm_mul_pd(dtg, nx));
        let ax1 = _mm_sub_pd(ax, _mm_mul_pd(ima, px));
        let ay1 = _mm_sub_pd(ay, _mm_mul_pd(ima, py));
        let aw = _mm_sub_pd(aw, _mm_mul_pd(two(r0.ka_t, r1.ka_t), dtg));
        let bn = _mm_mul_pd(imb_n, dn);
        let bt = _mm_mul_pd(two(r0.imb_t, r1.imb_t), dtg);
        let bx1 = _mm_add_pd(bx, _mm_sub_pd(_mm_mul_pd(bn, nx), _mm_mul_pd(bt, ny)));
        let by1 = _mm_add_pd(by, _mm_add_pd(_mm_mul_pd(bn, ny), _mm_mul_pd(bt, nx)));
        let bw = _mm_add_pd(bw, _mm_mul_pd(two(r0.kb_t, r1.kb_t), dtg));
        _mm_storel_pd(&mut pa0.w, aw);
        _mm_storeh_pd(&mut pa1.w, aw);
        _mm_storel_pd(&mut pb0.w, bw);
        _mm_storeh_pd(&mut pb1.w, bw);
        let w_tt = two(r0.w_tt, r1.w_tt);
        let (en, et) = (_mm_mul_pd(w_nn, dn), _mm_mul_pd(w_tt, dtg));
        let (fnn, ft) = (_mm_mul_pd(w_nn, rn), _mm_mul_pd(w_tt, rt));
        let e = _mm_add_pd(_mm_mul_pd(en, en), _mm_mul_pd(et, et));
        let f = _mm_add_pd(_mm_mul_pd(fnn, fnn), _mm_mul_pd(ft, ft));
        _mm_storeu_pd(&mut pa0.x, _mm_unpacklo_pd(ax1, ay1));
        _mm_storeu_pd(&mut pa1.x, _mm_unpackhi_pd(ax1, ay1));
        _mm_storeu_pd(&mut pb0.x, _mm_unpacklo_pd(bx1, by1));
        _mm_storeu_pd(&mut pb1.x, _mm_unpackhi_pd(bx1, by1));
        sums.dv2 += _mm_cvtsd_f64(e);
        sums.dv2 += _mm_cvtsd_f64(_mm_unpackhi_pd(e, e));
        sums.wr2 += _mm_cvtsd_f64(f);
        sums.wr2 += _mm_cvtsd_f64(_mm_unpackhi_pd(f, f));
    }
}

#[cfg(test)]
mod tests {
    use super::super::kernels::disk_loop_one_by_one;
    use super::*;
    use crate::solver::cd::rows::Vel;

    /// A small deterministic generator (xorshift), so the test needs no crate.
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> u64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            self.0
        }
        fn real(&mut self, lo: Real, hi: Real) -> Real {
            lo + (hi - lo) * (self.next() >> 11) as Real / (1u64 << 53) as Real
        }
    }

    /// Rows on random pairs of `bodies` slots (so that neighbours sometimes share a
    /// body), some idle (zero impulses), with random coefficients.
    fn rows(rng: &mut Rng, n: usize, bodies: usize) -> Vec<DiskRow> {
        (0..n)
            .map(|_| {
                let a = (rng.next() % bodies as u64) as u32;
                let mut b = (rng.next() % bodies as u64) as u32;
                if b == a {
                    b = (a + 1) % bodies as u32;
                }
                let t = rng.real(0.0, std::f64::consts::TAU);
                let idle = rng.next().is_multiple_of(3);
                let w = rng.real(0.5, 2.0);
                DiskRow {
                    a,
                    b,
                    nx: t.cos(),
                    ny: t.sin(),
                    ca_t: rng.real(-0.5, 0.5),
                    cb_t: rng.real(-0.5, 0.5),
                    bias: rng.real(-0.1, 0.1),
                    rn: if idle { 0.0 } else { rng.real(0.0, 1.0) },
                    rt: if idle { 0.0 } else { rng.real(-0.3, 0.3) },
                    inv_nn: 1.0 / w,
                    inv_tt: 1.0 / (1.5 * w),
                    mu: 0.5,
                    ima: rng.real(0.5, 1.5),
                    imb_n: rng.real(0.0, 1.5),
                    imb_t: rng.real(0.0, 1.5),
                    ka_t: rng.real(-1.0, 1.0),
                    kb_t: rng.real(-1.0, 1.0),
                    w_nn: w,
                    w_tt: 1.5 * w,
                }
            })
            .collect()
    }

    fn bits(rows: &[DiskRow], vel: &[Vel], s: Sums) -> Vec<u64> {
        let mut out = vec![s.dv2.to_bits(), s.wr2.to_bits()];
        for r in rows {
            out.extend([r.rn.to_bits(), r.rt.to_bits()]);
        }
        for v in vel {
            out.extend([v.x.to_bits(), v.y.to_bits(), v.w.to_bits()]);
        }
        out
    }

    fn compare<const PARTIAL: bool>(seed: u64, bodies: usize) {
        let mut rng = Rng(seed);
        let start_rows = rows(&mut rng, 300, bodies);
        let start_vel: Vec<Vel> = (0..bodies)
            .map(|_| {
                let mut v = Vel::default();
                (v.x, v.y, v.w) = (
                    rng.real(-1.0, 1.0),
                    rng.real(-1.0, 1.0),
                    rng.real(-1.0, 1.0),
                );
                v
            })
            .collect();
        let run = |paired: bool| {
            let (mut r, mut v) = (start_rows.clone(), start_vel.clone());
            let vels = Vels {
                ptr: v.as_mut_ptr(),
                len: v.len(),
            };
            let mut total = Sums::default();
            // Several sweeps, with over-relaxation on the last ones.
            for sweep in 0..6 {
                let omega = if sweep < 3 { 1.0 } else { 1.4 };
                let s = if paired {
                    disk_loop::<PARTIAL>(&mut r, vels, omega)
                } else {
                    disk_loop_one_by_one::<true, PARTIAL>(&mut r, vels, false, omega)
                };
                total.dv2 += s.dv2;
                total.wr2 += s.wr2;
            }
            bits(&r, &v, total)
        };
        let (one, two) = (run(false), run(true));
        let first = one.iter().zip(&two).position(|(a, b)| a != b);
        assert_eq!(
            first, None,
            "partial {PARTIAL}, seed {seed}, {bodies} bodies: the paired sweep differs at word {first:?}"
        );
    }

    /// The paired sweep gives the one-by-one sweep's bits: impulses, velocities and
    /// the norm's sums, full and partial sweeps, over packings dense in shared bodies
    /// (few bodies) and sparse (many).
    #[test]
    fn the_paired_sweep_gives_the_bits_of_the_one_by_one_sweep() {
        for seed in 1..=4 {
            for bodies in [8, 60, 400] {
                compare::<false>(seed, bodies);
                compare::<true>(seed, bodies);
            }
        }
    }
}
