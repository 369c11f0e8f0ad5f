//! The NLGS solve on two threads ([`TwoThreads`]): the two domains' interior rows (see
//! `schedule`) swept at once, with the same schedule and the same combination of the
//! sums as the one-thread sweep (`kernels::run`), so the same bits.
//!
//! It runs when rayon has more than one thread and both domains have at least
//! `CdSolver::parallel_min_rows` rows (default [`PARALLEL_MIN_ROWS`]); that threshold
//! decides only how the fixed schedule runs, never the schedule. The helper thread
//! spins only during a solve, and the solve never waits for a helper that is not
//! running.
//!
//! What it does not do: use more than two threads (more cores would need more domains
//! or a colouring, which would change the schedule), balance the two domains beyond
//! the median split, or sweep the interface on more than one thread.

use super::kernels::{KernelFn, Pass, Relaxation, Sums, Vels, norm};
use super::nncg::Nncg;
use super::params::CdParams;
use super::rows::RowData;
use crate::math::Real;
use crate::solver::SolveOutcome;

/// Default of [`CdSolver::parallel_min_rows`]: 512 rows take a few microseconds to
/// sweep, well above what handing a sweep to the spinning helper costs.
///
/// [`CdSolver::parallel_min_rows`]: super::CdSolver::parallel_min_rows
pub const PARALLEL_MIN_ROWS: usize = 512;

/// A whole NLGS solve on two threads, with the same schedule as `kernels::run`.
///
/// The calling thread sweeps domain 0, a helper task on another rayon worker sweeps
/// domain 1, then the caller sweeps the interface and evaluates the norm. The helper
/// lives for the whole solve and spins between sweeps, so each sweep costs one
/// hand-over of a few atomics instead of a thread wake-up. Domain 1's part of a sweep
/// is *claimed* (compare-and-swap) by whichever thread gets to it first: if the helper
/// has not started (the other worker is busy) or lags, the caller sweeps domain 1
/// itself, so the solve never waits for a thread that is not running. Either way each
/// part is swept exactly once per sweep on the same data: the bits do not depend on
/// which thread did it.
pub(super) struct TwoThreads {
    pub(super) split: [usize; 2],
    pub(super) vels: Vels,
    pub(super) params: CdParams,
    /// Sweeps done before this solve (the parity of the symmetric sweeps).
    pub(super) before: u64,
}

/// Domain 1's rows as the helper and the caller share them (see [`TwoThreads`]).
struct Shared<R> {
    ptr: *mut R,
    len: usize,
}

// SAFETY: the claim protocol of `TwoThreads` gives one thread at a time access.
unsafe impl<R: Send> Send for Shared<R> {}
unsafe impl<R: Send> Sync for Shared<R> {}

impl<R> Shared<R> {
    /// SAFETY: the caller must hold the claim of the current sweep.
    #[allow(clippy::mut_from_ref)]
    unsafe fn rows(&self) -> &mut [R] {
        unsafe { std::slice::from_raw_parts_mut(self.ptr, self.len) }
    }
}

/// Spins until `f` holds; yields to the scheduler now and then, so that a waiting
/// thread does not starve the one it waits for on a busy machine.
#[inline]
fn spin_until(mut f: impl FnMut() -> bool) {
    let mut n = 0u32;
    while !f() {
        n = n.wrapping_add(1);
        if n.is_multiple_of(4096) {
            std::thread::yield_now();
        } else {
            std::hint::spin_loop();
        }
    }
}

impl TwoThreads {
    /// Sweeps until converged or the cap; returns the outcome and the local fallbacks.
    pub(super) fn solve<R: RowData + Send>(
        &self,
        rows: &mut [R],
        kernel: KernelFn<R>,
        mut cg: Option<&mut Nncg>,
    ) -> (SolveOutcome, u64) {
        use std::sync::atomic::{AtomicU64, Ordering::*};
        const STOP: u64 = u64::MAX;
        // The caller's parts (domain 0, the interface) are taken from `all` for each
        // sweep, and all the rows for a conjugate step between sweeps, while the helper
        // waits for the next sweep: never two live borrows of one row.
        let (len, [s0, s1]) = (rows.len(), self.split);
        assert!(s0 <= s1 && s1 <= len);
        let all = Shared {
            ptr: rows.as_mut_ptr(),
            len,
        };
        let d1 = Shared {
            // SAFETY: s0 ≤ len (checked above).
            ptr: unsafe { all.ptr.add(s0) },
            len: s1 - s0,
        };
        let vels = self.vels;
        // `go`: (sweep number << 3) | relaxed << 2 | partial << 1 | backward, published
        // by the caller (relaxed: the sweep's ω is `params.relaxation`, else 1);
        // `claimed` and `done`: the last sweep whose domain-1 part was claimed, finished.
        let (go, claimed, done) = (AtomicU64::new(0), AtomicU64::new(0), AtomicU64::new(0));
        let sums1 = [AtomicU64::new(0), AtomicU64::new(0), AtomicU64::new(0)];
        let sweep_d1 = |k: u64, pass: Pass| {
            // SAFETY: called only by the thread whose compare-and-swap claimed sweep k.
            let s = kernel(unsafe { d1.rows() }, vels, pass);
            sums1[0].store(s.dv2.to_bits(), Relaxed);
            sums1[1].store(s.wr2.to_bits(), Relaxed);
            sums1[2].store(s.fallbacks, Relaxed);
            done.store(k, Release);
        };
        let claim = |k: u64| claimed.compare_exchange(k - 1, k, AcqRel, Acquire).is_ok();
        let mut out = SolveOutcome {
            iterations: 0,
            residual: Real::INFINITY,
            converged: false,
        };
        let mut fallbacks = 0;
        rayon::scope(|scope| {
            // The whole `Shared` (which is `Sync`), not its raw pointer field.
            let all = &all;
            scope.spawn(|_| {
                let mut last = 0;
                loop {
                    let mut g = 0;
                    spin_until(|| {
                        g = go.load(Acquire);
                        g != last
                    });
                    if g == STOP {
                        break;
                    }
                    last = g;
                    let k = g >> 3;
                    let pass = Pass {
                        backward: g & 1 == 1,
                        partial: g & 2 == 2,
                        omega: if g & 4 == 4 {
                            self.params.relaxation
                        } else {
                            1.0
                        },
                    };
                    if claim(k) {
                        sweep_d1(k, pass);
                    }
                }
            });
            let mut k = 0u64;
            let mut relax = Relaxation::new(self.params.relaxation);
            let cap = self.params.max_iterations.max(1);
            while out.iterations < cap {
                k += 1;
                // SAFETY: disjoint ranges of `rows` (checked above); domain 1's rows are
                // reached only through `d1`, under the claim.
                let (d0, iface) = unsafe {
                    (
                        std::slice::from_raw_parts_mut(all.ptr, s0),
                        std::slice::from_raw_parts_mut(all.ptr.add(s1), len - s1),
                    )
                };
                let pass = Pass {
                    omega: relax.omega(),
                    ..Pass::of(k, self.before, &self.params)
                };
                let si_back = if pass.backward {
                    Some(kernel(iface, vels, pass))
                } else {
                    None
                };
                let relaxed = pass.omega != 1.0;
                go.store(
                    (k << 3)
                        | (relaxed as u64) << 2
                        | (pass.partial as u64) << 1
                        | pass.backward as u64,
                    Release,
                );
                let s0 = kernel(d0, vels, pass);
                if claim(k) {
                    sweep_d1(k, pass);
                } else {
                    spin_until(|| done.load(Acquire) == k);
                }
                let s1 = Sums {
                    dv2: Real::from_bits(sums1[0].load(Relaxed)),
                    wr2: Real::from_bits(sums1[1].load(Relaxed)),
                    fallbacks: sums1[2].load(Relaxed),
                };
                let si = si_back.unwrap_or_else(|| kernel(iface, vels, pass));
                let s = Sums {
                    dv2: (s0.dv2 + s1.dv2) + si.dv2,
                    wr2: (s0.wr2 + s1.wr2) + si.wr2,
                    fallbacks: s0.fallbacks + s1.fallbacks + si.fallbacks,
                };
                fallbacks += s.fallbacks;
                out.iterations += 1;
                if !pass.partial {
                    relax.after_full(out.iterations, norm(s));
                    out.residual = norm(s);
                    if out.residual < self.params.tolerance {
                        out.converged = true;
                        break;
                    }
                }
                // A conjugate step between sweeps (not after the last), on this thread:
                // the helper has finished this sweep's domain 1 (`done`) and touches
                // nothing before the next `go`.
                if let Some(c) = cg.as_deref_mut()
                    && out.iterations < cap
                {
                    // SAFETY: `d0` and `iface` are not used past this point of the
                    // sweep, and the helper is idle (above); `vels` spans `vel`.
                    let (rows, vel) = unsafe {
                        (
                            std::slice::from_raw_parts_mut(all.ptr, len),
                            std::slice::from_raw_parts_mut(vels.ptr, vels.len),
                        )
                    };
                    c.after_sweep(rows, vel, s, (!pass.partial).then_some(norm(s)));
                    if c.off() {
                        cg = None;
                    }
                }
            }
            go.store(STOP, Release);
        });
        (out, fallbacks)
    }
}
