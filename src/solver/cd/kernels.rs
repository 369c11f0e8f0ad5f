//! The NLGS sweep kernels: one Gauss–Seidel pass over a slice of rows, each point's
//! local 2×2 problem solved exactly (`law::cd`) with every other impulse frozen and the
//! two bodies' velocities updated in place; and [`run`], one sweep of the fixed
//! schedule (the domains, then the interfaces up the tree; backwards the reverse) on
//! one thread.
//!
//! **Convergence norm** (LMGC90's "Quad" norm). After each sweep, with `Δr_α` the
//! change of the local impulse of point α over that sweep and `W_α` its local Delassus
//! matrix,
//!
//! ```text
//! ε = sqrt( Σ_α |W_α Δr_α|² / Σ_α |W_α r_α|² )
//! ```
//!
//! the quadratic mean of the velocity corrections over the quadratic mean of the
//! velocities the impulses carry (LMGC90 divides both by the number of active points,
//! which cancels, and evaluates them in a separate check pass; here the corrections are
//! those the sweep itself made). Without friction only the normal parts enter.
//! Converged when `ε < tolerance`; a sweep without any impulse and no change has
//! `ε = 0`. What it does not say: `ε` is a change per sweep, and Gauss–Seidel's slowest
//! (collective) modes change little per sweep while far from converged, so a small `ε`
//! does not bound the impulses' distance to the solution.
//!
//! **Full and partial sweeps** (`CdParams::partial_sweeps`). The first
//! [`FULL_SWEEPS_FIRST`] sweeps of a solve are full, then one in [`FULL_SWEEP_EVERY`];
//! the sweeps in between are *partial* and skip every point whose impulse is zero at
//! that moment (open points within the alert distance, contacts opening). The norm is
//! evaluated on full sweeps only, so a solve ends on a full sweep whose `ε` is below
//! the tolerance, exactly the criterion above; an open point that should close is
//! caught at the next full sweep (at most 7 sweeps late), and its correction then
//! enters `ε`. This is LMGC90's skipping of vanishing contacts, with a fixed period
//! instead of its growing back-off. `CdSolver::sweep` is always full.
//!
//! **Relaxation** (`CdParams::relaxation`, off by default). Projected over-relaxation:
//! a point's stick prediction is taken `ω` times as far from its impulse as the exact
//! local solve would (`x = r⁰ − ω W⁻¹ U`) before the exact Coulomb projection, which
//! keeps every iterate admissible. [`Relaxation`] decides ω per sweep: 1 for the first
//! [`RELAX_AFTER`] sweeps (a packing at rest converges within them and is untouched),
//! then the largest ω while the norm of the full sweeps falls, and 1 again for two
//! full-sweep periods whenever it grows. A fixed ω > 1 costs sweeps at rest with
//! friction and diverges at 1.8 (`benches/README.md`); the adaptive rule keeps the
//! first and guards against the second. With ω = 1 the arithmetic is exactly that of
//! plain Gauss–Seidel (a product by 1 is exact), so the bits do not change.
//!
//! **One loop per kind of sweep.** Each [`Kernel`] (disks or general rows, with or
//! without friction) has one loop for full and one for partial sweeps, chosen before
//! the loop: a test of the kind inside the loop is slower. On x86-64 the forward
//! sweeps (all but frictionless disk rows) go to `paired`, which solves two rows that
//! share no body at once with the same row functions' arithmetic ([`disk_row`],
//! [`general_row`]).

use super::params::CdParams;
use super::rows::{DiskRow, Row, RowData, Vel};
use super::schedule::{MAX_NODES, groups, phase};
use crate::law::cd as law;
use crate::math::Real;

/// Which sweep kernel a step uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kernel {
    /// No friction, every particle a disk: normal impulses only, no rotation (2 DOF).
    FrictionlessDisks,
    /// No friction, some non-circular particle: normal impulses, rotations (3 DOF).
    Frictionless,
    /// Friction, every particle a disk: `w_nt = 0`, decoupled exact solve.
    FrictionDisks,
    /// Friction, general shapes: the general exact 2×2 solve.
    Friction,
}

impl Kernel {
    /// True for the kernels of disk rows.
    pub(super) fn disks(self) -> bool {
        matches!(self, Kernel::FrictionlessDisks | Kernel::FrictionDisks)
    }
}

/// What a sweep over some rows returns: `Σ |W Δr|²`, `Σ |W r|²` (the two sums of the
/// convergence norm) and the number of local fallbacks.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Sums {
    pub(super) dv2: Real,
    pub(super) wr2: Real,
    pub(super) fallbacks: u64,
}

/// The body velocities as the kernels see them: a raw pointer, so that the two
/// domains can be swept at the same time. Sound because the rows of one domain only
/// touch that domain's bodies (see `schedule`), and a kernel checks each index
/// against `len` before any access.
#[derive(Clone, Copy)]
pub(super) struct Vels {
    pub(super) ptr: *mut Vel,
    pub(super) len: usize,
}

// SAFETY: see the type's docs: concurrent kernels never touch the same body.
unsafe impl Send for Vels {}
unsafe impl Sync for Vels {}

impl Vels {
    /// Slots `lo..hi`. SAFETY: no other thread may touch them meanwhile.
    #[allow(clippy::mut_from_ref)]
    pub(super) unsafe fn range(&self, lo: usize, hi: usize) -> &mut [Vel] {
        assert!(lo <= hi && hi <= self.len);
        unsafe { std::slice::from_raw_parts_mut(self.ptr.add(lo), hi - lo) }
    }
}

/// How one sweep goes through its rows.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Pass {
    /// From the last row to the first (symmetric Gauss–Seidel).
    pub(super) backward: bool,
    /// Skip the rows whose impulse is zero (module docs, "Full and partial sweeps").
    pub(super) partial: bool,
    /// Over-relaxation factor of this sweep (module docs, "Relaxation"); 1 for none.
    pub(super) omega: Real,
}

impl Pass {
    /// Sweep number `j` (from 1) of a solve, whose sweeps before it in the solver's
    /// life number `before`.
    pub(super) fn of(j: u64, before: u64, p: &CdParams) -> Pass {
        Pass {
            backward: p.symmetric && (before + j - 1) % 2 == 1,
            partial: p.partial_sweeps
                && !(j <= FULL_SWEEPS_FIRST || j.is_multiple_of(FULL_SWEEP_EVERY)),
            omega: 1.0,
        }
    }
}

/// Sweeps of a solve at ω = 1 before the relaxation may start (module docs).
pub const RELAX_AFTER: u32 = 16;

/// Full-sweep periods at ω = 1 after the norm grew (module docs).
const RELAX_BACK_OFF: u32 = 2;

/// The over-relaxation of one solve (module docs, "Relaxation").
#[derive(Clone, Copy, Debug)]
pub(super) struct Relaxation {
    max: Real,
    omega: Real,
    last: Real,
    hold: u32,
}

impl Relaxation {
    /// A solve's relaxation, up to `max` (1: none).
    pub(super) fn new(max: Real) -> Relaxation {
        Relaxation {
            max,
            omega: 1.0,
            last: Real::INFINITY,
            hold: 0,
        }
    }

    /// The ω of the next sweep.
    pub(super) fn omega(&self) -> Real {
        self.omega
    }

    /// After full sweep number `sweeps` (from 1) of the solve, whose norm was `norm`.
    pub(super) fn after_full(&mut self, sweeps: u32, norm: Real) {
        if self.max != 1.0 && sweeps >= RELAX_AFTER {
            if norm > self.last {
                self.omega = 1.0;
                self.hold = RELAX_BACK_OFF;
            } else if self.hold > 0 {
                self.hold -= 1;
            } else {
                self.omega = self.max;
            }
        }
        self.last = norm;
    }
}

/// The first sweeps of a solve are all full, so that a solve that converges in a few
/// sweeps (a packing at rest) runs as without partial sweeps.
const FULL_SWEEPS_FIRST: u64 = 8;
/// After them, one sweep in this many is full (module docs, "Full and partial sweeps").
const FULL_SWEEP_EVERY: u64 = 8;

/// A sweep kernel over a slice of rows.
pub(super) type KernelFn<R> = fn(&mut [R], Vels, Pass) -> Sums;

/// How [`run`] goes through the rows.
#[derive(Clone, Copy, Debug)]
pub(super) struct Schedule<'a> {
    /// Levels of the domain tree and the row groups' bounds (`schedule`, "Domains").
    pub(super) levels: u32,
    pub(super) bounds: &'a [usize],
    pub(super) pass: Pass,
}

impl Schedule<'_> {
    /// The phases of a sweep in order: the leaves first, the root last; backwards the
    /// reverse.
    pub(super) fn phases(&self) -> impl Iterator<Item = u32> + use<> {
        let (levels, backward) = (self.levels, self.pass.backward);
        (0..=levels).map(move |p| if backward { levels - p } else { p })
    }
}

/// Sums of the row groups combined in group order, whatever order they were swept in:
/// the one combination of the one-thread and the parallel sweeps.
pub(super) fn combine(sums: impl Iterator<Item = Sums>) -> Sums {
    sums.fold(Sums::default(), |acc, s| Sums {
        dv2: acc.dv2 + s.dv2,
        wr2: acc.wr2 + s.wr2,
        fallbacks: acc.fallbacks + s.fallbacks,
    })
}

/// One sweep with the fixed schedule, on the calling thread: the phases in order
/// (`Schedule::phases`), each phase's groups left to right; the sums combined as
/// `parallel::Domains` combines them ([`combine`]).
pub(super) fn run<R: RowData>(
    rows: &mut [R],
    vel: &mut [Vel],
    how: Schedule,
    kernel: KernelFn<R>,
) -> Sums {
    let vels = Vels {
        ptr: vel.as_mut_ptr(),
        len: vel.len(),
    };
    let b = how.bounds;
    let mut sums = [Sums::default(); MAX_NODES];
    for p in how.phases() {
        for g in phase(how.levels, p) {
            sums[g] = kernel(&mut rows[b[g]..b[g + 1]], vels, how.pass);
        }
    }
    combine(sums[..groups(how.levels)].iter().copied())
}

/// The convergence norm from the sums of a sweep (module docs).
pub(super) fn norm(s: Sums) -> Real {
    if s.wr2 > 0.0 {
        (s.dv2 / s.wr2).sqrt()
    } else if s.dv2 > 0.0 {
        Real::INFINITY
    } else {
        0.0
    }
}

/// One Gauss–Seidel sweep over disk rows. `FRICTION`: tangential impulses and
/// rotations. With `w_nt = 0` the exact local solution is
/// `r_n = max(0, r_n⁰ − U_n / w_nn)` and `r_t` the stick impulse `r_t⁰ − U_t / w_tt`
/// projected on `[−μ r_n, μ r_n]`, `U` the current local velocity.
pub(super) fn sweep_disks<const FRICTION: bool>(
    rows: &mut [DiskRow],
    vel: Vels,
    pass: Pass,
) -> Sums {
    // One loop per kind of sweep (module docs).
    if pass.partial {
        disk_loop::<FRICTION, true>(rows, vel, pass.backward, pass.omega)
    } else {
        disk_loop::<FRICTION, false>(rows, vel, pass.backward, pass.omega)
    }
}

#[inline(never)]
fn disk_loop<const FRICTION: bool, const PARTIAL: bool>(
    rows: &mut [DiskRow],
    vel: Vels,
    backward: bool,
    omega: Real,
) -> Sums {
    #[cfg(target_arch = "x86_64")]
    if FRICTION && !backward {
        return super::paired::disk_loop::<PARTIAL>(rows, vel, omega);
    }
    one_by_one::<_, PARTIAL>(rows, vel, backward, omega, disk_row::<FRICTION>)
}

/// A sweep one row after the other (`row` solves one), forward or backward, a
/// partial sweep skipping the rows without impulse: the backward sweeps, the
/// frictionless disk rows, processors without the paired kernel, and the paired
/// kernel's tests.
#[inline(always)]
pub(super) fn one_by_one<R: RowData, const PARTIAL: bool>(
    rows: &mut [R],
    vel: Vels,
    backward: bool,
    omega: Real,
    row: impl Fn(&mut R, Vels, Real, &mut Sums),
) -> Sums {
    let mut sums = Sums::default();
    let len = rows.len();
    for k in 0..len {
        let r = &mut rows[if backward { len - 1 - k } else { k }];
        if PARTIAL && r.impulses() == (0.0, 0.0) {
            continue;
        }
        row(r, vel, omega, &mut sums);
    }
    sums
}

/// One disk row's exact local solve, its impulses and its two bodies' velocities
/// updated, its terms added to the norm's sums.
#[inline(always)]
pub(super) fn disk_row<const FRICTION: bool>(
    r: &mut DiskRow,
    vel: Vels,
    omega: Real,
    sums: &mut Sums,
) {
    let (ia, ib) = (r.a as usize, r.b as usize);
    assert!(ia < vel.len && ib < vel.len && ia != ib);
    // SAFETY: both indices were checked just above and differ; no other thread
    // touches these bodies (see `Vels`).
    let (va, vb) = unsafe { (*vel.ptr.add(ia), *vel.ptr.add(ib)) };
    let (dx, dy) = (vb.x - va.x, vb.y - va.y);
    let un = r.nx * dx + r.ny * dy + r.bias;
    let (rn0, rt0) = (r.rn, r.rt);
    // Stick impulses from the current local velocity: x = r⁰ − ω U / w.
    let xn = rn0 - omega * (un * r.inv_nn);
    // SAFETY: as above.
    unsafe {
        let a = &mut *vel.ptr.add(ia);
        let b = &mut *vel.ptr.add(ib);
        if FRICTION {
            let ut = r.nx * dy - r.ny * dx + r.cb_t * vb.w - r.ca_t * va.w;
            let xt = rt0 - omega * (ut * r.inv_tt);
            let (rn, rt) = law::decoupled_from_stick(xn, xt, r.mu);
            let dn = rn - rn0;
            r.rn = rn;
            let dtg = rt - rt0;
            r.rt = rt;
            let (px, py) = (dn * r.nx - dtg * r.ny, dn * r.ny + dtg * r.nx);
            a.x -= r.ima * px;
            a.y -= r.ima * py;
            a.w -= r.ka_t * dtg;
            let (bn, bt) = (r.imb_n * dn, r.imb_t * dtg);
            b.x += bn * r.nx - bt * r.ny;
            b.y += bn * r.ny + bt * r.nx;
            b.w += r.kb_t * dtg;
            let (en, et) = (r.w_nn * dn, r.w_tt * dtg);
            let (fn_, ft) = (r.w_nn * rn, r.w_tt * rt);
            sums.dv2 += en * en + et * et;
            sums.wr2 += fn_ * fn_ + ft * ft;
        } else {
            let rn = law::decoupled_from_stick(xn, 0.0, 0.0).0;
            let dn = rn - rn0;
            r.rn = rn;
            a.x -= r.ima * dn * r.nx;
            a.y -= r.ima * dn * r.ny;
            let bn = r.imb_n * dn;
            b.x += bn * r.nx;
            b.y += bn * r.ny;
            let (en, fn_) = (r.w_nn * dn, r.w_nn * rn);
            sums.dv2 += en * en;
            sums.wr2 += fn_ * fn_;
        }
    }
}

/// One Gauss–Seidel sweep over general rows (3 DOF per particle). `FRICTION`:
/// tangential impulses and the general 2×2 exact solve (`w_nt ≠ 0`,
/// `law::solve_prepared` with the row's reciprocals); otherwise the normal impulse
/// only.
pub(super) fn sweep_general<const FRICTION: bool>(rows: &mut [Row], vel: Vels, pass: Pass) -> Sums {
    // One loop per kind of sweep (module docs).
    if pass.partial {
        general_loop::<FRICTION, true>(rows, vel, pass.backward, pass.omega)
    } else {
        general_loop::<FRICTION, false>(rows, vel, pass.backward, pass.omega)
    }
}

#[inline(never)]
fn general_loop<const FRICTION: bool, const PARTIAL: bool>(
    rows: &mut [Row],
    vel: Vels,
    backward: bool,
    omega: Real,
) -> Sums {
    #[cfg(target_arch = "x86_64")]
    if !backward {
        return super::paired::general_loop::<FRICTION, PARTIAL>(rows, vel, omega);
    }
    one_by_one::<_, PARTIAL>(rows, vel, backward, omega, general_row::<FRICTION>)
}

/// One general row's exact local solve, its impulses and its two bodies' velocities
/// updated, its terms added to the norm's sums (and a fallback of the local solve
/// counted).
#[inline(always)]
pub(super) fn general_row<const FRICTION: bool>(
    r: &mut Row,
    vel: Vels,
    omega: Real,
    sums: &mut Sums,
) {
    let (ia, ib) = (r.a as usize, r.b as usize);
    assert!(ia < vel.len && ib < vel.len && ia != ib);
    // SAFETY: both indices were checked just above and differ; no other thread
    // touches these bodies (see `Vels`).
    let (va, vb) = unsafe { (*vel.ptr.add(ia), *vel.ptr.add(ib)) };
    let (dx, dy) = (vb.x - va.x, vb.y - va.y);
    let un = r.nx * dx + r.ny * dy + r.bias + (r.cb_n * vb.w - r.ca_n * va.w);
    let (rn0, rt0) = (r.rn, r.rt);
    let (rn, rt);
    if FRICTION {
        let ut = r.nx * dy - r.ny * dx + r.cb_t * vb.w - r.ca_t * va.w;
        // ω U for U: the stick solution is then r⁰ − ω W⁻¹ U (module docs).
        let qn = omega * un - (r.w_nn * rn0 + r.w_nt * rt0);
        let qt = omega * ut - (r.w_nt * rn0 + r.w_tt * rt0);
        (rn, rt) = general_solve(r, qn, qt, sums);
    } else {
        let qn = omega * un - r.w_nn * rn0;
        rn = if qn >= 0.0 { 0.0 } else { -qn * r.inv.inv_nn };
        rt = 0.0;
    }
    let (dn, dtg) = (rn - rn0, rt - rt0);
    r.rn = rn;
    r.rt = rt;
    // Velocity updates, in place.
    let (px, py) = (dn * r.nx - dtg * r.ny, dn * r.ny + dtg * r.nx);
    let (bn, bt) = (r.imb_n * dn, r.imb_t * dtg);
    // SAFETY: as above.
    unsafe {
        let a = &mut *vel.ptr.add(ia);
        a.x -= r.ima * px;
        a.y -= r.ima * py;
        a.w -= r.ka_n * dn + r.ka_t * dtg;
        let b = &mut *vel.ptr.add(ib);
        b.x += bn * r.nx - bt * r.ny;
        b.y += bn * r.ny + bt * r.nx;
        b.w += r.kb_n * dn + r.kb_t * dtg;
    }
    // Convergence sums (without friction, of the normal part only).
    if FRICTION {
        let (en, et) = (r.w_nn * dn + r.w_nt * dtg, r.w_nt * dn + r.w_tt * dtg);
        let (fn_, ft) = (r.w_nn * rn + r.w_nt * rt, r.w_nt * rn + r.w_tt * rt);
        sums.dv2 += en * en + et * et;
        sums.wr2 += fn_ * fn_ + ft * ft;
    } else {
        let (en, fn_) = (r.w_nn * dn, r.w_nn * rn);
        sums.dv2 += en * en;
        sums.wr2 += fn_ * fn_;
    }
}

/// A frictional general row's exact local solve for the free velocities `(qn, qt)`
/// (`law::solve_prepared` with the row's reciprocals), a fallback counted.
#[inline(always)]
pub(super) fn general_solve(r: &Row, qn: Real, qt: Real, sums: &mut Sums) -> (Real, Real) {
    let lp = law::LocalProblem {
        w_nn: r.w_nn,
        w_nt: r.w_nt,
        w_tt: r.w_tt,
        q_n: qn,
        q_t: qt,
        mu: r.mu,
    };
    let (a, b, s) = law::solve_prepared(&lp, &r.inv);
    sums.fallbacks += (s == law::LocalState::Fallback) as u64;
    (a, b)
}
