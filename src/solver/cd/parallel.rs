//! The NLGS solve on several threads ([`Domains`]): the groups of rows of each phase
//! of the schedule (`schedule`, "Domains": the domains' interiors, then the interfaces
//! up the tree) swept at once, with the same schedule and the same combination of the
//! sums as the one-thread sweep (`kernels::run`), so the same bits on any number of
//! threads.
//!
//! It runs when rayon has more than one thread and every domain has at least
//! `CdSolver::parallel_min_rows` rows (default [`PARALLEL_MIN_ROWS`]); that threshold
//! decides only how the fixed schedule runs, never the schedule. The helper threads
//! spin only during a solve, and the solve never waits for a helper that is not
//! running.
//!
//! What it does not do: use more threads than there are domains (the schedule fixes
//! them by the particle count, not by the threads), balance the domains beyond the
//! median cuts, or split a phase with a single group (the root's interface) between
//! threads: those rows, the phases of small groups only (the interfaces low in the
//! tree, where handing over would cost more than it saves) run on the calling thread
//! while the helpers wait. A conjugate step (`nncg`) between two sweeps is shared
//! like a phase, in as many chunks of rows and slots as there are threads.

use super::kernels::{KernelFn, Pass, Relaxation, Schedule, Sums, Vels, combine, norm};
use super::nncg::{Nncg, Step};
use super::params::CdParams;
use super::rows::RowData;
use super::schedule::{MAX_LEVELS, MAX_NODES, groups, phase};
use crate::math::Real;
use crate::solver::SolveOutcome;
use std::sync::atomic::{AtomicU64, Ordering::*};

/// Default of [`CdSolver::parallel_min_rows`]: 512 rows take a few microseconds to
/// sweep, well above what handing a sweep to the spinning helper costs.
///
/// [`CdSolver::parallel_min_rows`]: super::CdSolver::parallel_min_rows
pub const PARALLEL_MIN_ROWS: usize = 512;

/// A whole NLGS solve on `threads` threads, with the same schedule as `kernels::run`.
///
/// For each phase of a sweep with more than one group, the calling thread publishes
/// the phase; it and the helper tasks (on other rayon workers, alive for the whole
/// solve and spinning between phases, so a phase costs a few atomics rather than a
/// thread wake-up) then *claim* its groups one at a time (compare-and-swap on a
/// counter tagged with the phase's number) and sweep them, and the caller waits until
/// every group is done. A phase of one group, or of small groups only, the caller
/// sweeps alone. If a helper has
/// not started (its worker is busy) or lags, the caller claims the groups itself, so
/// the solve never waits for a thread that is not running. Either way each group is
/// swept exactly once per sweep on the same data, and the sums are combined in group
/// order: the bits do not depend on which thread did what.
pub(super) struct Domains<'a> {
    /// Levels of the domain tree and the groups' bounds (`schedule`).
    pub(super) levels: u32,
    pub(super) bounds: &'a [usize],
    pub(super) vels: Vels,
    pub(super) params: CdParams,
    /// Sweeps done before this solve (the parity of the symmetric sweeps).
    pub(super) before: u64,
    /// Threads to sweep with, the caller included (at least 2).
    pub(super) threads: usize,
    /// A phase is shared between the threads only if one of its groups has at least
    /// this many rows (`CdSolver::parallel_min_rows`); the calling thread sweeps a
    /// smaller one alone, its groups in order.
    pub(super) min_rows: usize,
}

/// The rows as the threads share them (see [`Domains`]).
struct Shared<R> {
    ptr: *mut R,
    len: usize,
}

// SAFETY: the claim protocol of `Domains` gives each group to one thread at a time.
unsafe impl<R: Send> Send for Shared<R> {}
unsafe impl<R: Send> Sync for Shared<R> {}

impl<R> Shared<R> {
    /// Rows `a..b`. SAFETY: the caller must hold the claim of a group with these rows
    /// (or be the only thread at work), and `a ≤ b ≤ len`.
    #[allow(clippy::mut_from_ref)]
    unsafe fn rows(&self, a: usize, b: usize) -> &mut [R] {
        debug_assert!(a <= b && b <= self.len);
        unsafe { std::slice::from_raw_parts_mut(self.ptr.add(a), b - a) }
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

/// The word a phase is published with: its number (from 1) << 8, the phase << 3,
/// relaxed << 2, partial << 1, backward (relaxed: the sweep's ω is
/// `params.relaxation`, else 1).
fn publish(number: u64, p: u32, pass: Pass) -> u64 {
    (number << 8)
        | (p as u64) << 3
        | ((pass.omega != 1.0) as u64) << 2
        | (pass.partial as u64) << 1
        | pass.backward as u64
}

const STOP: u64 = u64::MAX;

/// The phase number that publishes a conjugate step (the sweeps' phases are 0..=6).
const STEP_PHASE: u32 = 7;

/// The `k`-th of `parts` near-equal consecutive ranges of `0..len`.
fn chunk(k: usize, parts: usize, len: usize) -> std::ops::Range<usize> {
    (k * len / parts)..((k + 1) * len / parts)
}

impl Domains<'_> {
    /// Sweeps until converged or the cap; returns the outcome and the local fallbacks.
    pub(super) fn solve<R: RowData + Send>(
        &self,
        rows: &mut [R],
        kernel: KernelFn<R>,
        mut cg: Option<&mut Nncg>,
    ) -> (SolveOutcome, u64) {
        let (levels, bounds) = (self.levels, self.bounds);
        let ngroups = groups(levels);
        assert!(bounds.len() == ngroups + 1 && bounds.windows(2).all(|w| w[0] <= w[1]));
        assert!(bounds[ngroups] <= rows.len());
        // Groups are taken from `all` under their claim, and all the rows for a
        // conjugate step between sweeps, while the helpers wait for the next phase:
        // never two live borrows of one row.
        let all = Shared {
            ptr: rows.as_mut_ptr(),
            len: rows.len(),
        };
        let vels = self.vels;
        // `go`: the current phase's word (`publish`); `claim`: its number << 32 and
        // the groups claimed so far; `done`: its groups finished.
        let (go, claim, done) = (AtomicU64::new(0), AtomicU64::new(0), AtomicU64::new(0));
        let sums: [[AtomicU64; 3]; MAX_NODES] =
            std::array::from_fn(|_| std::array::from_fn(|_| AtomicU64::new(0)));
        // The conjugate step's arrays, and the step to take (β's bits, and 1 to step or
        // 0 to restart), read by the helpers under the published phase.
        let parts = cg.as_deref_mut().map(Nncg::parts);
        let (beta, stepping) = (AtomicU64::new(0), AtomicU64::new(0));
        let step_chunk = |k: usize| {
            let Some(mut parts) = parts else { return };
            let st = Step {
                step: stepping.load(Relaxed) == 1,
                beta: Real::from_bits(beta.load(Relaxed)),
            };
            let rows = chunk(k, self.threads, parts.row_count());
            let slots = chunk(k, self.threads, parts.slot_count());
            // SAFETY: chunk k of the rows and of the slots, claimed by this thread
            // while no group is swept; both arrays are those of the solve.
            unsafe {
                parts.rows(all.rows(rows.start, rows.end), rows.start, rows.end, st);
                parts.vels(
                    vels.range(slots.start, slots.end),
                    slots.start,
                    slots.end,
                    st,
                );
            }
        };
        let sweep_group = |g: usize, pass: Pass| {
            // SAFETY: group g's rows (bounds checked above), claimed by this thread.
            let s = kernel(unsafe { all.rows(bounds[g], bounds[g + 1]) }, vels, pass);
            sums[g][0].store(s.dv2.to_bits(), Relaxed);
            sums[g][1].store(s.wr2.to_bits(), Relaxed);
            sums[g][2].store(s.fallbacks, Relaxed);
        };
        // Claims and sweeps the groups of phase `p` published as `number` until none
        // is left (for `STEP_PHASE`, steps the chunks of a conjugate step).
        let work = |number: u64, p: u32, pass: Pass| {
            let (first, total) = if p == STEP_PHASE {
                (0, self.threads as u64)
            } else {
                let groups = phase(levels, p);
                (groups.start, groups.len() as u64)
            };
            loop {
                let c = claim.load(Acquire);
                if c >> 32 != number || c & 0xffff_ffff >= total {
                    break;
                }
                if claim.compare_exchange(c, c + 1, AcqRel, Acquire).is_ok() {
                    let k = first + (c & 0xffff_ffff) as usize;
                    if p == STEP_PHASE {
                        step_chunk(k);
                    } else {
                        sweep_group(k, pass);
                    }
                    done.fetch_add(1, Release);
                }
            }
        };
        // Whether each phase is shared between the threads (fixed for the solve): more
        // than one group, and one of at least `min_rows` rows.
        let mut shared = [false; MAX_LEVELS as usize + 1];
        for (p, sh) in shared.iter_mut().enumerate().take(levels as usize + 1) {
            let groups = phase(levels, p as u32);
            let largest = groups.clone().map(|g| bounds[g + 1] - bounds[g]).max();
            *sh = groups.len() > 1 && largest >= Some(self.min_rows);
        }
        let relaxation = self.params.relaxation;
        let mut out = SolveOutcome {
            iterations: 0,
            residual: Real::INFINITY,
            converged: false,
        };
        let mut fallbacks = 0;
        rayon::scope(|scope| {
            let work = &work;
            let go = &go;
            for _ in 1..self.threads {
                scope.spawn(move |_| {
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
                        let pass = Pass {
                            backward: g & 1 == 1,
                            partial: g & 2 == 2,
                            omega: if g & 4 == 4 { relaxation } else { 1.0 },
                        };
                        work(g >> 8, ((g >> 3) & 7) as u32, pass);
                    }
                });
            }
            // Publishes phase `p` as `number`, takes part, and waits for its `total`
            // tasks.
            let share = |number: u64, p: u32, pass: Pass, total: u64| {
                done.store(0, Relaxed);
                claim.store(number << 32, Relaxed);
                go.store(publish(number, p, pass), Release);
                work(number, p, pass);
                spin_until(|| done.load(Acquire) == total);
            };
            let mut number = 0u64;
            let mut relax = Relaxation::new(self.params.relaxation);
            let cap = self.params.max_iterations.max(1);
            let mut k = 0u64;
            while out.iterations < cap {
                k += 1;
                let pass = Pass {
                    omega: relax.omega(),
                    ..Pass::of(k, self.before, &self.params)
                };
                let how = Schedule {
                    levels,
                    bounds,
                    pass,
                };
                for p in how.phases() {
                    let groups = phase(levels, p);
                    if !shared[p as usize] {
                        groups.for_each(|g| sweep_group(g, pass));
                        continue;
                    }
                    number += 1;
                    share(number, p, pass, groups.len() as u64);
                }
                let s: Sums = combine((0..ngroups).map(|g| Sums {
                    dv2: Real::from_bits(sums[g][0].load(Relaxed)),
                    wr2: Real::from_bits(sums[g][1].load(Relaxed)),
                    fallbacks: sums[g][2].load(Relaxed),
                }));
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
                // A conjugate step between sweeps (not after the last), in chunks shared
                // like a phase: every group of this sweep is done.
                if let Some(c) = cg.as_deref_mut()
                    && out.iterations < cap
                {
                    match c.plan(s, (!pass.partial).then_some(norm(s))) {
                        Some(st) => {
                            beta.store(st.beta.to_bits(), Relaxed);
                            stepping.store(st.step as u64, Relaxed);
                            number += 1;
                            share(number, STEP_PHASE, pass, self.threads as u64);
                        }
                        None => cg = None,
                    }
                }
            }
            go.store(STOP, Release);
        });
        (out, fallbacks)
    }
}
