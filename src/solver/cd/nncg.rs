//! The nonsmooth nonlinear conjugate gradient over the NLGS sweeps (`CdParams::nncg`,
//! off by default; Silcowitz, Niebe & Erleben 2010). Each sweep `G` is taken as a
//! step along a search direction: after sweep `k + 1`, with `q = G(x_k) − x_k` its
//! change of the impulses and `β = |W q_{k+1}|² / |W q_k|²` (the sweeps' own `dv2`),
//!
//! ```text
//! x_{k+1} = G(x_k) + β p_k,    p_{k+1} = β p_k + q_{k+1},
//! ```
//!
//! and the direction restarts (`p = 0`, no step) whenever `β > 1`. The body velocities
//! follow the impulses exactly: the step `β p` of every row adds `β M⁻¹Hᵀ p` to the
//! bodies, kept as one velocity-space direction per body slot (`P = M⁻¹Hᵀ p`, updated
//! with each sweep's velocity change), so a step costs one pass over the rows and one
//! over the bodies, not a second sweep. The impulses after the step may leave the
//! Coulomb cone; the next sweep's exact local solves bring every point back onto it,
//! and a solve always ends on a sweep (no step after the last), so the impulses it
//! hands on are admissible and match the velocities.
//!
//! **Stopping is unchanged**: the norm of a full sweep below the tolerance, the
//! sweep's change measured from the stepped iterate — the same fixed-point residual as
//! plain Gauss–Seidel's. **A guard**: when [`STALL_SWEEPS`] sweeps pass without a new
//! lowest norm of a full sweep (the direction cycling on a frictional network), the
//! solve goes on with plain sweeps. Deterministic like the sweeps: the steps follow
//! only the sweeps' sums, and each pass is element by element, so any number of
//! threads gives the same bits. On several threads (`parallel`) the step runs on the
//! calling thread between two sweeps, while the helpers wait for the next; the
//! measured figures are in `benches/README.md`.

use super::kernels::Sums;
use super::rows::{RowData, Vel};
use crate::math::Real;

/// Sweeps without a new lowest full-sweep norm after which a solve drops the steps and
/// sweeps plainly (module docs).
pub const STALL_SWEEPS: u32 = 200;

/// The conjugate-gradient state of one solve (module docs).
#[derive(Clone, Debug, Default)]
pub(super) struct Nncg {
    /// Each row's direction `p` (impulses), in the rows' order.
    p: Vec<[Real; 2]>,
    /// Each row's impulses at the start of the last sweep.
    before: Vec<[Real; 2]>,
    /// The body velocities at the start of the last sweep, by slot.
    vel_before: Vec<Vel>,
    /// The direction in velocity space, `M⁻¹Hᵀ p`, by slot.
    dir: Vec<Vel>,
    /// `dv2` of the last sweep.
    last: Real,
    /// Lowest norm of a full sweep so far, and sweeps since it.
    best: Real,
    since: u32,
    /// The steps are dropped for the rest of the solve.
    off: bool,
}

impl Nncg {
    /// Starts a solve from the current rows and velocities.
    pub(super) fn start<R: RowData>(&mut self, rows: &[R], vel: &[Vel]) {
        self.p.clear();
        self.p.resize(rows.len(), [0.0; 2]);
        self.before.clear();
        self.before.extend(rows.iter().map(|r| {
            let (n, t) = r.impulses();
            [n, t]
        }));
        self.vel_before.clear();
        self.vel_before.extend_from_slice(vel);
        self.dir.clear();
        self.dir.resize(vel.len(), Vel::default());
        self.last = Real::INFINITY;
        self.best = Real::INFINITY;
        self.since = 0;
        self.off = false;
    }

    /// True once the steps are dropped (the guard): the solve then sweeps plainly.
    pub(super) fn off(&self) -> bool {
        self.off
    }

    /// After a sweep with sums `s` (`full`: its norm `norm` is the solve's
    /// convergence norm): the step along the direction, unless the solve is over.
    pub(super) fn after_sweep<R: RowData>(
        &mut self,
        rows: &mut [R],
        vel: &mut [Vel],
        s: Sums,
        full: Option<Real>,
    ) {
        if let Some(step) = self.plan(s, full) {
            let mut parts = self.parts();
            // SAFETY: the whole of every array, on this thread alone.
            unsafe {
                parts.rows(rows, 0, rows.len(), step);
                parts.vels(vel, 0, vel.len(), step);
            }
        }
    }

    /// The step after a sweep with sums `s` (`full` as in [`Nncg::after_sweep`]), or
    /// `None` when the guard drops the steps ([`Nncg::off`] is then true).
    pub(super) fn plan(&mut self, s: Sums, full: Option<Real>) -> Option<Step> {
        if let Some(norm) = full {
            if norm < self.best {
                self.best = norm;
                self.since = 0;
            } else {
                self.since += 1;
                if self.since > STALL_SWEEPS {
                    self.off = true;
                    return None;
                }
            }
        }
        let step = s.dv2 <= self.last;
        let beta = if step { s.dv2 / self.last } else { 0.0 };
        self.last = s.dv2;
        Some(Step { step, beta })
    }

    /// The per-row and per-slot arrays, for a step split between threads.
    pub(super) fn parts(&mut self) -> Parts {
        debug_assert_eq!(self.p.len(), self.before.len());
        debug_assert_eq!(self.dir.len(), self.vel_before.len());
        Parts {
            p: self.p.as_mut_ptr(),
            before: self.before.as_mut_ptr(),
            rows: self.p.len(),
            vel_before: self.vel_before.as_mut_ptr(),
            dir: self.dir.as_mut_ptr(),
            slots: self.dir.len(),
        }
    }
}

/// One step's coefficients ([`Nncg::plan`]): whether to step (else the direction
/// restarts) and β.
#[derive(Clone, Copy, Debug)]
pub(super) struct Step {
    pub(super) step: bool,
    pub(super) beta: Real,
}

/// The conjugate-gradient arrays as raw parts, so that threads can step disjoint
/// ranges of rows and slots at once: the step is element by element, so any split
/// gives the same bits.
#[derive(Clone, Copy, Debug)]
pub(super) struct Parts {
    p: *mut [Real; 2],
    before: *mut [Real; 2],
    rows: usize,
    vel_before: *mut Vel,
    dir: *mut Vel,
    slots: usize,
}

// SAFETY: threads touch disjoint ranges only (see the methods' contracts).
unsafe impl Send for Parts {}
unsafe impl Sync for Parts {}

impl Parts {
    /// Rows of the solve.
    pub(super) fn row_count(&self) -> usize {
        self.rows
    }

    /// Velocity slots of the solve.
    pub(super) fn slot_count(&self) -> usize {
        self.slots
    }

    /// The step of rows `lo..hi`, whose rows are `rows` (`rows.len() == hi − lo`).
    /// SAFETY: no other thread may touch rows `lo..hi` meanwhile, `hi ≤ row_count()`,
    /// and the arrays must still be those of [`Nncg::parts`].
    pub(super) unsafe fn rows<R: RowData>(
        &mut self,
        rows: &mut [R],
        lo: usize,
        hi: usize,
        st: Step,
    ) {
        assert!(lo <= hi && hi <= self.rows && rows.len() == hi - lo);
        // SAFETY: in bounds (above), and ours alone (the contract).
        let (p, before) = unsafe {
            (
                std::slice::from_raw_parts_mut(self.p.add(lo), hi - lo),
                std::slice::from_raw_parts_mut(self.before.add(lo), hi - lo),
            )
        };
        for ((r, p), b) in rows.iter_mut().zip(p).zip(before) {
            let (n, t) = r.impulses();
            let q = [n - b[0], t - b[1]];
            if st.step {
                let m = [st.beta * p[0], st.beta * p[1]];
                *p = [m[0] + q[0], m[1] + q[1]];
                if m != [0.0, 0.0] {
                    r.set_impulses(n + m[0], t + m[1]);
                }
            } else {
                *p = [0.0, 0.0];
            }
            let (n, t) = r.impulses();
            *b = [n, t];
        }
    }

    /// The step of slots `lo..hi`, whose velocities are `vel`. SAFETY: as for
    /// [`Parts::rows`], with slots.
    pub(super) unsafe fn vels(&mut self, vel: &mut [Vel], lo: usize, hi: usize, st: Step) {
        assert!(lo <= hi && hi <= self.slots && vel.len() == hi - lo);
        // SAFETY: in bounds (above), and ours alone (the contract).
        let (v0, dir) = unsafe {
            (
                std::slice::from_raw_parts_mut(self.vel_before.add(lo), hi - lo),
                std::slice::from_raw_parts_mut(self.dir.add(lo), hi - lo),
            )
        };
        for ((v, v0), d) in vel.iter_mut().zip(v0).zip(dir) {
            let q = [v.x - v0.x, v.y - v0.y, v.w - v0.w];
            if st.step {
                let m = [st.beta * d.x, st.beta * d.y, st.beta * d.w];
                v.x += m[0];
                v.y += m[1];
                v.w += m[2];
                d.x = m[0] + q[0];
                d.y = m[1] + q[1];
                d.w = m[2] + q[2];
            } else {
                d.x = 0.0;
                d.y = 0.0;
                d.w = 0.0;
            }
            *v0 = *v;
        }
    }
}
