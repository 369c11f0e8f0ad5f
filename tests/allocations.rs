//! A step allocates nothing once warmed up: CD (at rest and in shear, disks and
//! hexagons; its buffers grow only when the contact count reaches a new high) and MD
//! (disks), each on a one-thread rayon pool, counted by an allocator
//! that counts only the calls made on the thread that asks (the pool's one thread), so
//! that other tests' threads do not pollute the count.

use grains::bench::{self, State, frictional};
use grains::contact::Detector;
use grains::shape::Family;
use grains::solver::cd::CdSolver;
use grains::solver::md::{MdParams, MdSolver};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    static CALLS: Cell<u64> = const { Cell::new(0) };
}

// SAFETY: every call is forwarded to the system allocator unchanged; the counter is a
// thread-local cell, which allocates nothing once the thread runs.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = CALLS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = CALLS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

fn calls() -> u64 {
    CALLS.with(|c| c.get())
}

/// The three standard situations of `n` particles (built in a scratch cache).
fn states(family: Family, eta: f64, n: usize) -> [State; 3] {
    let dir = std::env::temp_dir().join(format!("grains-alloc-{}", std::process::id()));
    let s = bench::standard_states(family, eta, n, &dir, &mut |_| {}).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    s
}

/// Allocation calls in `measured` CD steps after `warm` steps from `state`, in the
/// steps where no buffer had to grow: the buffers grow (geometrically) only when the
/// number of contact points exceeds every earlier count, in that step or, for the
/// double buffers that alternate between steps, the next. Also returns the calls in
/// the steps where they did grow.
fn cd_allocations(state: &State, warm: usize, measured: usize) -> (u64, u64) {
    bench::pool(1).install(|| {
        let (mut w, mut cs) = state.clone();
        let (mut s, mut det) = (CdSolver::new(bench::cd_params()), Detector::new());
        let effects = frictional();
        let mut counts = vec![cs.len()];
        for _ in 0..warm {
            s.step(&mut w, &mut cs, &mut det, &effects);
            counts.push(cs.len());
        }
        let (mut steady, mut growing) = (0, 0);
        for _ in 0..measured {
            let before = calls();
            s.step(&mut w, &mut cs, &mut det, &effects);
            let spent = calls() - before;
            counts.push(cs.len());
            let k = counts.len() - 1;
            let high = |i: usize| counts[i] > counts[..i].iter().copied().max().unwrap_or(0);
            if high(k) || high(k - 1) {
                growing += spent;
            } else {
                steady += spent;
            }
        }
        (steady, growing)
    })
}

#[test]
fn a_cd_step_allocates_nothing_after_warm_up() {
    for (family, eta) in [(Family::Disk, 0.0), (Family::TruncatedTriangle, 0.3)] {
        let [_, rest, shear] = states(family, eta, 150);
        for (name, state) in [("rest", &rest), ("shear", &shear)] {
            let (steady, growing) = cd_allocations(state, 50, 100);
            assert_eq!(
                steady, 0,
                "{family:?} {name}: {steady} allocations in steady steps"
            );
            // A handful of buffers, each doubling: a few calls, never one per step.
            assert!(
                growing <= 20,
                "{family:?} {name}: {growing} calls while growing"
            );
        }
    }
}

#[test]
fn an_md_step_allocates_nothing_after_warm_up() {
    let [_, rest, shear] = states(Family::Disk, 0.0, 150);
    for (name, state) in [("rest", &rest), ("shear", &shear)] {
        let n = bench::pool(1).install(|| {
            let (mut w, mut cs) = state.clone();
            let mut s = MdSolver::new(MdParams::default(), &w, 1.0).unwrap();
            let mut det = Detector::new();
            let effects = frictional();
            for _ in 0..2000 {
                s.step(&mut w, &mut cs, &mut det, &effects);
            }
            let before = calls();
            for _ in 0..2000 {
                s.step(&mut w, &mut cs, &mut det, &effects);
            }
            calls() - before
        });
        assert_eq!(n, 0, "MD {name}: {n} allocations in 2 000 steps");
    }
}
