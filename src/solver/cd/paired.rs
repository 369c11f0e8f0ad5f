//! The forward frictional sweep two rows at a time, on the two lanes of SSE2 (part of
//! every x86-64 processor, so no run-time detection).
//!
//! Two rows that share no body can be solved at once: neither reads what the other
//! writes, so the pair gives what the two rows one after the other give. The colour
//! blocks (`schedule`) put such rows next to each other. The kernel takes each row
//! with the next row it would visit (a partial sweep's idle rows in between are
//! skipped anyway) and solves both in the lanes when their four bodies differ, and
//! the row alone otherwise ([`kernels::disk_row`], [`kernels::general_row`]). Each
//! lane does the scalar row's operations in the scalar row's order — products, sums,
//! no fused multiply-add; the branch-free projections (Signorini, and Coulomb for
//! disk rows) as compares and masks, the general rows' frictional local solve (which
//! branches) once per lane with the scalar routine — and the pair's terms enter the
//! norm's sums in row order, so the bits are the one-by-one sweep's (a test compares
//! them). What it does not do: pair frictionless disk rows (they cost half as much as
//! the others and pairing them saved nothing measurable), or rows on backward sweeps
//! (those run one by one).
//!
//! [`kernels::disk_row`]: super::kernels::disk_row
//! [`kernels::general_row`]: super::kernels::general_row

use super::kernels::{Sums, Vels, disk_row, general_row, general_solve};
use super::rows::{DiskRow, Row, RowData, Vel};
use crate::math::Real;
use std::arch::x86_64::{
    __m128d, _mm_add_pd, _mm_and_pd, _mm_andnot_pd, _mm_cmpge_pd, _mm_cmpgt_pd, _mm_cmplt_pd,
    _mm_cvtsd_f64, _mm_loadu_pd, _mm_mul_pd, _mm_or_pd, _mm_set_pd, _mm_set1_pd, _mm_setzero_pd,
    _mm_storeh_pd, _mm_storel_pd, _mm_storeu_pd, _mm_sub_pd, _mm_unpackhi_pd, _mm_unpacklo_pd,
    _mm_xor_pd,
};

/// The forward sweep over frictional disk rows, pairing independent rows (module
/// docs).
pub(super) fn disk_loop<const PARTIAL: bool>(rows: &mut [DiskRow], vel: Vels, omega: Real) -> Sums {
    pair_loop::<DiskRow, PARTIAL>(rows, vel, omega, disk_row::<true>, disk_pair)
}

/// The forward sweep over general rows, pairing independent rows (module docs).
pub(super) fn general_loop<const FRICTION: bool, const PARTIAL: bool>(
    rows: &mut [Row],
    vel: Vels,
    omega: Real,
) -> Sums {
    pair_loop::<Row, PARTIAL>(
        rows,
        vel,
        omega,
        general_row::<FRICTION>,
        general_pair::<FRICTION>,
    )
}

type One<R> = fn(&mut R, Vels, Real, &mut Sums);
/// Solves two rows at once; unsafe: the rows must share no body.
type Two<R> = unsafe fn(&mut R, &mut R, Vels, Real, &mut Sums);

/// Each row with the next one the sweep visits: both at once (`two`) when they share
/// no body, the row alone (`one`) otherwise.
#[inline(always)]
fn pair_loop<R: RowData, const PARTIAL: bool>(
    rows: &mut [R],
    vel: Vels,
    omega: Real,
    one: One<R>,
    two: Two<R>,
) -> Sums {
    let mut sums = Sums::default();
    let len = rows.len();
    let idle = |r: &R| PARTIAL && r.impulses() == (0.0, 0.0);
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
            one(&mut rows[k], vel, omega, &mut sums);
            k = j;
            continue;
        }
        let (head, tail) = rows.split_at_mut(j);
        // SAFETY: the two rows share no body (checked just above).
        unsafe { two(&mut head[k], &mut tail[0], vel, omega, &mut sums) };
        k = j + 1;
    }
    sums
}

#[inline(always)]
fn shares_a_body(r: &impl RowData, s: &impl RowData) -> bool {
    let ((a, b), (c, d)) = (r.slots(), s.slots());
    a == c || a == d || b == c || b == d
}

/// The two rows' four velocity slots, checked to be in range and distinct within a
/// row.
///
/// # Safety
/// The rows share no body.
#[inline(always)]
unsafe fn slot_refs<'v>(vel: Vels, (a0, b0): (u32, u32), (a1, b1): (u32, u32)) -> [&'v mut Vel; 4] {
    let (a0, b0, a1, b1) = (a0 as usize, b0 as usize, a1 as usize, b1 as usize);
    assert!(a0 < vel.len && b0 < vel.len && a1 < vel.len && b1 < vel.len);
    assert!(a0 != b0 && a1 != b1);
    // SAFETY: the four indices were checked against the slots just above and are
    // distinct (within a row just above, across the rows by the caller), so the four
    // references alias nothing; no other thread touches these bodies (see `Vels`).
    unsafe {
        [
            &mut *vel.ptr.add(a0),
            &mut *vel.ptr.add(b0),
            &mut *vel.ptr.add(a1),
            &mut *vel.ptr.add(b1),
        ]
    }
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

/// The `x` and the `y` of two slots, slot 0's in lane 0.
#[inline(always)]
fn load_xy(p0: &Vel, p1: &Vel) -> (__m128d, __m128d) {
    // SAFETY: SSE2 as in `two`; each load reads `x` and `y`, two consecutive `f64`s
    // of one slot (`Vel` is `repr(C)`).
    unsafe {
        let (xy0, xy1) = (_mm_loadu_pd(&p0.x), _mm_loadu_pd(&p1.x));
        (_mm_unpacklo_pd(xy0, xy1), _mm_unpackhi_pd(xy0, xy1))
    }
}

/// Writes lane 0 of `x` and `y` to slot `p0`, lane 1 to `p1`.
#[inline(always)]
fn store_xy(p0: &mut Vel, p1: &mut Vel, x: __m128d, y: __m128d) {
    // SAFETY: as in `load_xy`, each store writing `x` and `y` of one slot.
    unsafe {
        _mm_storeu_pd(&mut p0.x, _mm_unpacklo_pd(x, y));
        _mm_storeu_pd(&mut p1.x, _mm_unpackhi_pd(x, y));
    }
}

/// Writes lane 0 of `x` to `d0`, lane 1 to `d1`.
#[inline(always)]
fn store_two(d0: &mut Real, d1: &mut Real, x: __m128d) {
    // SAFETY: as in `two`; each store writes one `f64`.
    unsafe {
        _mm_storel_pd(d0, x);
        _mm_storeh_pd(d1, x);
    }
}

/// Frictional rows `r0` and `r1`, which share no body, solved at once: [`disk_row`]'s
/// arithmetic in each lane, the sums in row order.
///
/// # Safety
/// The rows share no body.
#[inline(always)]
unsafe fn disk_pair(r0: &mut DiskRow, r1: &mut DiskRow, vel: Vels, omega: Real, sums: &mut Sums) {
    // SAFETY: the rows share no body (this function's contract).
    let [pa0, pb0, pa1, pb1] = unsafe { slot_refs(vel, r0.slots(), r1.slots()) };
    // SAFETY: SSE2 is part of every x86-64 processor (module docs).
    unsafe {
        let (ax, ay) = load_xy(pa0, pa1);
        let (bx, by) = load_xy(pb0, pb1);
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
        store_two(&mut r0.rn, &mut r1.rn, rn);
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
        store_two(&mut r0.rt, &mut r1.rt, rt);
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
        store_two(&mut pa0.w, &mut pa1.w, aw);
        store_two(&mut pb0.w, &mut pb1.w, bw);
        let w_tt = two(r0.w_tt, r1.w_tt);
        let (en, et) = (_mm_mul_pd(w_nn, dn), _mm_mul_pd(w_tt, dtg));
        let (fnn, ft) = (_mm_mul_pd(w_nn, rn), _mm_mul_pd(w_tt, rt));
        let e = _mm_add_pd(_mm_mul_pd(en, en), _mm_mul_pd(et, et));
        let f = _mm_add_pd(_mm_mul_pd(fnn, fnn), _mm_mul_pd(ft, ft));
        store_xy(pa0, pa1, ax1, ay1);
        store_xy(pb0, pb1, bx1, by1);
        add_in_order(sums, e, f);
    }
}

/// General rows `r0` and `r1`, which share no body, solved at once: [`general_row`]'s
/// arithmetic in each lane; with friction its local solve (which branches) lane by
/// lane; the sums in row order.
///
/// # Safety
/// The rows share no body.
#[inline(always)]
unsafe fn general_pair<const FRICTION: bool>(
    r0: &mut Row,
    r1: &mut Row,
    vel: Vels,
    omega: Real,
    sums: &mut Sums,
) {
    // SAFETY: the rows share no body (this function's contract).
    let [pa0, pb0, pa1, pb1] = unsafe { slot_refs(vel, r0.slots(), r1.slots()) };
    // SAFETY: as in `disk_pair`.
    unsafe {
        let (ax, ay) = load_xy(pa0, pa1);
        let (bx, by) = load_xy(pb0, pb1);
        let aw = two(pa0.w, pa1.w);
        let bw = two(pb0.w, pb1.w);
        let (nx, ny) = (two(r0.nx, r1.nx), two(r0.ny, r1.ny));
        let dx = _mm_sub_pd(bx, ax);
        let dy = _mm_sub_pd(by, ay);
        let un = _mm_add_pd(
            _mm_add_pd(
                _mm_add_pd(_mm_mul_pd(nx, dx), _mm_mul_pd(ny, dy)),
                two(r0.bias, r1.bias),
            ),
            _mm_sub_pd(
                _mm_mul_pd(two(r0.cb_n, r1.cb_n), bw),
                _mm_mul_pd(two(r0.ca_n, r1.ca_n), aw),
            ),
        );
        let ut = _mm_sub_pd(
            _mm_add_pd(
                _mm_sub_pd(_mm_mul_pd(nx, dy), _mm_mul_pd(ny, dx)),
                _mm_mul_pd(two(r0.cb_t, r1.cb_t), bw),
            ),
            _mm_mul_pd(two(r0.ca_t, r1.ca_t), aw),
        );
        let (rn0, rt0) = (two(r0.rn, r1.rn), two(r0.rt, r1.rt));
        let (w_nn, w_nt, w_tt) = (
            two(r0.w_nn, r1.w_nn),
            two(r0.w_nt, r1.w_nt),
            two(r0.w_tt, r1.w_tt),
        );
        let om = _mm_set1_pd(omega);
        let (rn, rt) = if FRICTION {
            let qn = _mm_sub_pd(
                _mm_mul_pd(om, un),
                _mm_add_pd(_mm_mul_pd(w_nn, rn0), _mm_mul_pd(w_nt, rt0)),
            );
            let qt = _mm_sub_pd(
                _mm_mul_pd(om, ut),
                _mm_add_pd(_mm_mul_pd(w_nt, rn0), _mm_mul_pd(w_tt, rt0)),
            );
            let (rn_0, rt_0) = general_solve(r0, lane0(qn), lane0(qt), sums);
            let (rn_1, rt_1) = general_solve(r1, lane1(qn), lane1(qt), sums);
            (two(rn_0, rn_1), two(rt_0, rt_1))
        } else {
            let qn = _mm_sub_pd(_mm_mul_pd(om, un), _mm_mul_pd(w_nn, rn0));
            // r_n = 0 if q_n ≥ 0, else −q_n / w_nn (a NaN passes, as in the row).
            let open = _mm_cmpge_pd(qn, _mm_setzero_pd());
            let minus_qn = _mm_xor_pd(qn, _mm_set1_pd(-0.0));
            let inv_nn = two(r0.inv.inv_nn, r1.inv.inv_nn);
            let rn = _mm_andnot_pd(open, _mm_mul_pd(minus_qn, inv_nn));
            (rn, _mm_setzero_pd())
        };
        store_two(&mut r0.rn, &mut r1.rn, rn);
        store_two(&mut r0.rt, &mut r1.rt, rt);
        let dn = _mm_sub_pd(rn, rn0);
        let dtg = _mm_sub_pd(rt, rt0);
        let px = _mm_sub_pd(_mm_mul_pd(dn, nx), _mm_mul_pd(dtg, ny));
        let py = _mm_add_pd(_mm_mul_pd(dn, ny), _mm_mul_pd(dtg, nx));
        let bn = _mm_mul_pd(two(r0.imb_n, r1.imb_n), dn);
        let bt = _mm_mul_pd(two(r0.imb_t, r1.imb_t), dtg);
        let ima = two(r0.ima, r1.ima);
        let ax1 = _mm_sub_pd(ax, _mm_mul_pd(ima, px));
        let ay1 = _mm_sub_pd(ay, _mm_mul_pd(ima, py));
        let aw1 = _mm_sub_pd(
            aw,
            _mm_add_pd(
                _mm_mul_pd(two(r0.ka_n, r1.ka_n), dn),
                _mm_mul_pd(two(r0.ka_t, r1.ka_t), dtg),
            ),
        );
        let bx1 = _mm_add_pd(bx, _mm_sub_pd(_mm_mul_pd(bn, nx), _mm_mul_pd(bt, ny)));
        let by1 = _mm_add_pd(by, _mm_add_pd(_mm_mul_pd(bn, ny), _mm_mul_pd(bt, nx)));
        let bw1 = _mm_add_pd(
            bw,
            _mm_add_pd(
                _mm_mul_pd(two(r0.kb_n, r1.kb_n), dn),
                _mm_mul_pd(two(r0.kb_t, r1.kb_t), dtg),
            ),
        );
        store_xy(pa0, pa1, ax1, ay1);
        store_xy(pb0, pb1, bx1, by1);
        store_two(&mut pa0.w, &mut pa1.w, aw1);
        store_two(&mut pb0.w, &mut pb1.w, bw1);
        if FRICTION {
            let en = _mm_add_pd(_mm_mul_pd(w_nn, dn), _mm_mul_pd(w_nt, dtg));
            let et = _mm_add_pd(_mm_mul_pd(w_nt, dn), _mm_mul_pd(w_tt, dtg));
            let fnn = _mm_add_pd(_mm_mul_pd(w_nn, rn), _mm_mul_pd(w_nt, rt));
            let ft = _mm_add_pd(_mm_mul_pd(w_nt, rn), _mm_mul_pd(w_tt, rt));
            let e = _mm_add_pd(_mm_mul_pd(en, en), _mm_mul_pd(et, et));
            let f = _mm_add_pd(_mm_mul_pd(fnn, fnn), _mm_mul_pd(ft, ft));
            add_in_order(sums, e, f);
        } else {
            let (en, fnn) = (_mm_mul_pd(w_nn, dn), _mm_mul_pd(w_nn, rn));
            add_in_order(sums, _mm_mul_pd(en, en), _mm_mul_pd(fnn, fnn));
        }
    }
}

/// Lane 0.
#[inline(always)]
fn lane0(x: __m128d) -> Real {
    // SAFETY: as in `two`.
    unsafe { _mm_cvtsd_f64(x) }
}

/// Lane 1.
#[inline(always)]
fn lane1(x: __m128d) -> Real {
    // SAFETY: as in `two`.
    unsafe { _mm_cvtsd_f64(_mm_unpackhi_pd(x, x)) }
}

/// The pair's terms of the norm's sums, row 0's before row 1's.
#[inline(always)]
fn add_in_order(sums: &mut Sums, dv2: __m128d, wr2: __m128d) {
    sums.dv2 += lane0(dv2);
    sums.dv2 += lane1(dv2);
    sums.wr2 += lane0(wr2);
    sums.wr2 += lane1(wr2);
}

#[cfg(test)]
mod tests {
    use super::super::kernels::one_by_one;
    use super::*;
    use crate::law::cd as law;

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
    fn disk_rows(rng: &mut Rng, n: usize, bodies: usize) -> Vec<DiskRow> {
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

    fn bits(impulses: &[(Real, Real)], vel: &[Vel], s: Sums) -> Vec<u64> {
        let mut out = vec![s.dv2.to_bits(), s.wr2.to_bits(), s.fallbacks];
        for (rn, rt) in impulses {
            out.extend([rn.to_bits(), rt.to_bits()]);
        }
        for v in vel {
            out.extend([v.x.to_bits(), v.y.to_bits(), v.w.to_bits()]);
        }
        out
    }

    /// Six sweeps (ω = 1, then 1.4) of `rows` from random velocities, paired
    /// (`paired`) or one by one (`one`): the bits of the impulses, velocities and sums.
    fn sweeps<R: Clone + RowData>(
        rng: &mut Rng,
        rows: &[R],
        bodies: usize,
        paired: fn(&mut [R], Vels, Real) -> Sums,
        one: fn(&mut [R], Vels, Real) -> Sums,
    ) -> [Vec<u64>; 2] {
        let start: Vec<Vel> = (0..bodies)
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
        [true, false].map(|pair| {
            let (mut r, mut v) = (rows.to_vec(), start.clone());
            let vels = Vels {
                ptr: v.as_mut_ptr(),
                len: v.len(),
            };
            let mut total = Sums::default();
            for sweep in 0..6 {
                let omega = if sweep < 3 { 1.0 } else { 1.4 };
                let s = if pair {
                    paired(&mut r, vels, omega)
                } else {
                    one(&mut r, vels, omega)
                };
                total.dv2 += s.dv2;
                total.wr2 += s.wr2;
                total.fallbacks += s.fallbacks;
            }
            let impulses: Vec<_> = r.iter().map(|x| x.impulses()).collect();
            bits(&impulses, &v, total)
        })
    }

    fn compare<const PARTIAL: bool>(seed: u64, bodies: usize) {
        let same = |paired: &[u64], one: &[u64], what: &str| {
            let first = paired.iter().zip(one).position(|(a, b)| a != b);
            assert_eq!(
                first, None,
                "{what}, partial {PARTIAL}, seed {seed}, {bodies} bodies: the paired sweep differs at word {first:?}"
            );
        };
        let mut rng = Rng(seed);
        let rows = disk_rows(&mut rng, 300, bodies);
        let [paired, one] = sweeps(&mut rng, &rows, bodies, disk_loop::<PARTIAL>, |r, v, o| {
            one_by_one::<_, PARTIAL>(r, v, false, o, disk_row::<true>)
        });
        same(&paired, &one, "disk rows");
        let rows = general_rows(&mut rng, 300, bodies);
        let [paired, one] = sweeps(
            &mut rng,
            &rows,
            bodies,
            general_loop::<true, PARTIAL>,
            |r, v, o| one_by_one::<_, PARTIAL>(r, v, false, o, general_row::<true>),
        );
        same(&paired, &one, "general rows");
        let [paired, one] = sweeps(
            &mut rng,
            &rows,
            bodies,
            general_loop::<false, PARTIAL>,
            |r, v, o| one_by_one::<_, PARTIAL>(r, v, false, o, general_row::<false>),
        );
        same(&paired, &one, "frictionless general rows");
    }

    /// General rows on random pairs of `bodies` slots, some idle, with a random
    /// positive definite local matrix (`w_nt ≠ 0`) and its reciprocals.
    fn general_rows(rng: &mut Rng, n: usize, bodies: usize) -> Vec<Row> {
        disk_rows(rng, n, bodies)
            .into_iter()
            .map(|d| {
                let w_nt = rng.real(-0.4, 0.4) * d.w_nn;
                let mu = if rng.next().is_multiple_of(4) {
                    0.0
                } else {
                    d.mu
                };
                Row {
                    a: d.a,
                    b: d.b,
                    nx: d.nx,
                    ny: d.ny,
                    ca_n: rng.real(-0.3, 0.3),
                    ca_t: d.ca_t,
                    cb_n: rng.real(-0.3, 0.3),
                    cb_t: d.cb_t,
                    bias: d.bias,
                    rn: d.rn,
                    rt: d.rt,
                    w_nn: d.w_nn,
                    w_nt,
                    w_tt: d.w_tt,
                    mu,
                    inv: law::LocalInverses::new(d.w_nn, w_nt, d.w_tt, mu),
                    ima: d.ima,
                    imb_n: d.imb_n,
                    imb_t: d.imb_t,
                    ka_n: rng.real(-1.0, 1.0),
                    ka_t: d.ka_t,
                    kb_n: rng.real(-1.0, 1.0),
                    kb_t: d.kb_t,
                }
            })
            .collect()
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
