//! Contact dynamics benchmarks on compacted packings of N = 1 000 and 5 000 disks and
//! 1 000 truncated triangles (C, η = 0.3):
//!
//! * `cd-sweep-<tag>`: one NLGS sweep (throughput = contact points, so criterion's
//!   elements/s is the inverse of the time per sweep per point), frictionless and with
//!   μ = 0.5, on one thread and, for μ = 0.5, on two;
//! * `cd-step-<tag>`: one whole step (detection, build, NLGS at the default tolerance
//!   1.666e-4, update) of the packing at rest without and with friction, and in
//!   biaxial shear, on one thread and, in shear, on two; the mean over the same 30
//!   steps whose sweeps are counted (below), replayed from their start;
//! * printed before the timings (not timed): sweeps per step at the default tolerance
//!   with and without warm start in each of those three situations (full and partial
//!   sweeps together, the solver's default; a partial sweep skips the points without
//!   impulse), the number of contact points and how they split between the two NLGS
//!   domains.
//!
//! One thread means a rayon pool of one thread; two threads, a pool of two, where the
//! solver sweeps its two domains at once when both have at least `PARALLEL_MIN_ROWS`
//! rows: the same schedule and the same bits either way.
//!
//! **States.** Those of `grains bench` (the library's `bench` module says how they are
//! made), cached under `target/bench-cache/`; delete a file to rebuild it. The step
//! figures continue from them at dt = 1e-2 (benchmark step) and the default tolerance.
//!
//! Run with `cargo bench --bench cd` (a first run builds the states: minutes).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use grains::bench::{State, cd_params as params, frictional, frictionless, pool};
use grains::contact::Detector;
use grains::effect::Effects;
use grains::shape::Family;
use grains::solver::cd::CdSolver;
use std::hint::black_box;
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// The states of `n` particles of `family` at `eta`: at rest (frictionless), at rest
/// with friction, in shear; from the cache or built and cached (`grains::bench`).
fn states(family: Family, eta: f64, n: usize) -> [State; 3] {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/bench-cache");
    grains::bench::standard_states(family, eta, n, &dir, &mut |l| eprintln!("{l}")).unwrap()
}

/// Steps over which the warm sweeps per step and the step times are measured.
const STEPS_MEASURED: u64 = 30;

/// Mean sweeps per step over `steps` steps from `state`, after 10 steps that let the
/// impulses adapt to the effects, with or without warm start.
fn sweeps_per_step(state: &State, effects: &Effects, warm: bool, steps: usize) -> f64 {
    let (mut world, mut contacts) = state.clone();
    let mut solver = CdSolver::new(params());
    let mut detector = Detector::new();
    pool(1).install(|| {
        for _ in 0..10 {
            solver.step(&mut world, &mut contacts, &mut detector, effects);
        }
        solver.params.warm_start = warm;
        let total: u64 = (0..steps)
            .map(|_| {
                solver
                    .step(&mut world, &mut contacts, &mut detector, effects)
                    .iterations as u64
            })
            .sum();
        total as f64 / steps as f64
    })
}

fn bench_family(c: &mut Criterion, family: Family, eta: f64, n: usize) {
    let [rest, rest_friction, shear] = states(family, eta, n);
    let tag = format!("{}-{n}", family.letter());
    let cases = [
        ("rest-frictionless", &rest, frictionless()),
        ("rest-friction", &rest_friction, frictional()),
        ("shear-friction", &shear, frictional()),
    ];

    // Sweeps per step, warm and cold (printed, not timed).
    let cold_steps = if n > 2000 { 3 } else { 10 };
    for (name, state, effects) in &cases {
        let warm = sweeps_per_step(state, effects, true, STEPS_MEASURED as usize);
        let cold = sweeps_per_step(state, effects, false, cold_steps);
        eprintln!(
            "{tag} {name}: {} contact points; sweeps/step at the default tolerance: warm start {warm:.1}, cold start {cold:.1} (ratio {:.2})",
            state.1.len(),
            cold / warm
        );
    }

    // One sweep, from the state of a converged step: `solve` with a zero tolerance
    // and full sweeps only, so that two threads work as in a step.
    let mut g = c.benchmark_group(format!("cd-sweep-{tag}"));
    for (name, effects, threads) in [
        ("frictionless", frictionless(), 1),
        ("friction", frictional(), 1),
        ("friction-2threads", frictional(), 2),
    ] {
        let (mut w, mut cs) = shear.clone();
        let mut solver = CdSolver::new(params());
        let mut det = Detector::new();
        solver.step(&mut w, &mut cs, &mut det, &effects);
        det.detect(&w, solver.params.alert, &mut cs);
        solver.prepare(&w, &cs, &effects);
        solver.params.tolerance = 0.0;
        solver.params.partial_sweeps = false;
        if threads == 1 {
            eprintln!(
                "{tag}: {} rows, (domain 0, domain 1, interface) = {:?}",
                solver.rows(),
                solver.domain_rows()
            );
        }
        g.throughput(Throughput::Elements(solver.rows() as u64));
        let pool = pool(threads);
        g.bench_function(name, |b| {
            b.iter_custom(|iters| {
                pool.install(|| {
                    solver.params.max_iterations = iters as u32;
                    let t = Instant::now();
                    black_box(solver.solve());
                    t.elapsed()
                })
            })
        });
    }
    g.finish();

    // One step at the default tolerance: the same 30 steps as the warm sweeps/step
    // figure above (after the same 10 steps), replayed from the start every 30 steps.
    let mut g = c.benchmark_group(format!("cd-step-{tag}"));
    g.sample_size(10);
    g.measurement_time(Duration::from_secs(if n > 2000 { 20 } else { 8 }));
    let two = [("shear-friction-2threads", &shear, frictional())];
    for (name, state, effects) in cases.iter().chain(&two) {
        let threads = if name.ends_with("2threads") { 2 } else { 1 };
        let pool = pool(threads);
        let solver = || CdSolver::new(params());
        let start = pool.install(|| {
            let (mut w, mut cs) = (*state).clone();
            let (mut s, mut det) = (solver(), Detector::new());
            for _ in 0..10 {
                s.step(&mut w, &mut cs, &mut det, effects);
            }
            (w, cs)
        });
        g.bench_function(*name, |b| {
            b.iter_custom(|iters| {
                pool.install(|| {
                    let mut total = Duration::ZERO;
                    let mut run = None;
                    for i in 0..iters {
                        if i % STEPS_MEASURED == 0 {
                            run = Some((start.clone(), solver(), Detector::new()));
                        }
                        let ((w, cs), s, det) = run.as_mut().unwrap();
                        let t = Instant::now();
                        black_box(s.step(w, cs, det, effects));
                        total += t.elapsed();
                    }
                    total
                })
            })
        });
    }
    g.finish();
}

fn benches(c: &mut Criterion) {
    for n in [1000, 5000] {
        bench_family(c, Family::Disk, 0.0, n);
    }
    bench_family(c, Family::TruncatedTriangle, 0.3, 1000);
}

criterion_group!(cd, benches);
criterion_main!(cd);
