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
//! **States.** Built once and cached as JSON (world and contact set with its
//! warm-start impulses) under `target/bench-cache/`; delete a file to rebuild it.
//! Compaction: frictionless, pressure p0 = 1 on the top and right walls, viscous
//! damping (rate 5 per inertial time for disks, 1 for polygons, for which 5 is
//! overdamped), dt = 1e-2, until the kinetic energy per particle is below
//! 1e-6 p0⟨d⟩² (at least 1 000 steps, at most 8 000 for disks and 20 000 for
//! polygons); then velocities set to zero and 50 undamped frictionless steps give the
//! state **at rest**; 100 more steps with μ = 0.5 between particles (0 with the walls)
//! the state **at rest with friction**. From it, **shear**: the top wall moving down
//! at the benchmark's inertial number I = 1e-3 (ε̇ = 1e-3 per inertial time), both
//! lateral walls at p0, 100 steps. The step figures continue
//! from these states at dt = 1e-2 (benchmark step) and the default tolerance.
//!
//! Run with `cargo bench --bench cd` (a first run builds the states: minutes).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use grains::contact::{ContactSet, Detector};
use grains::effect::{Damping, Effects, Friction};
use grains::measure::packing_fraction;
use grains::packing::{DEFAULT_RMIN, default_width, deposit, inscribe, sample_radii};
use grains::shape::Family;
use grains::solver::cd::{CdParams, CdSolver};
use grains::world::{Drive, Side, World};
use std::hint::black_box;
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// Most compaction steps for disks and for polygons (which compact far more slowly).
const COMPACTION_MAX_STEPS: [usize; 2] = [8000, 20_000];
/// Kinetic energy per particle (p0 ⟨d⟩²) below which compaction stops.
const COMPACTION_KE: f64 = 1e-6;

/// A world and its contact set (with the impulses of its last step).
type State = (World, ContactSet);

fn params() -> CdParams {
    CdParams {
        dt: 1e-2,
        ..CdParams::default()
    }
}

fn frictionless() -> Effects {
    Effects {
        wall_drives: true,
        ..Effects::default()
    }
}

fn frictional() -> Effects {
    Effects {
        friction: Some(Friction {
            particle: 0.5,
            wall: 0.0,
        }),
        wall_drives: true,
        ..Effects::default()
    }
}

fn kinetic_energy(w: &World) -> f64 {
    let b = &w.bodies;
    (0..b.len())
        .map(|i| {
            0.5 * b.mass[i] * b.velocity[i].norm_squared() + 0.5 * b.inertia[i] * b.spin[i].powi(2)
        })
        .sum()
}

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
}

/// The states of `n` particles of `family` at `eta`: at rest (frictionless), at rest
/// with friction, in shear; from the cache or built and cached (see the module docs).
fn states(family: Family, eta: f64, n: usize) -> [State; 3] {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/bench-cache");
    let path = dir.join(format!("cd-states-{}-{n}.json", family.letter()));
    if let Ok(text) = std::fs::read_to_string(&path)
        && let Ok(s) = serde_json::from_str::<[State; 3]>(&text)
    {
        return s;
    }
    let radii = sample_radii(n, DEFAULT_RMIN, 1).unwrap();
    let dp = deposit(&radii, default_width(&radii)).unwrap();
    let p = inscribe(&dp, family, eta, 1).unwrap();
    let mut world = grains::sim::world_of(&p, 1.0, 1);
    world.walls[Side::Top as usize].drive = Drive::Pressure(1.0);
    world.walls[Side::Right as usize].drive = Drive::Pressure(1.0);
    // Disks settle fastest at rate 5 (as the compaction tests use); for polygons it is
    // overdamped and rate 1 compacts faster.
    let rate = if family == Family::Disk { 5.0 } else { 1.0 };
    let damped = Effects {
        damping: Some(Damping { rate }),
        ..frictionless()
    };
    let mut solver = CdSolver::new(params());
    let (mut contacts, mut detector) = (ContactSet::default(), Detector::new());
    let t0 = Instant::now();
    let mut steps = 0;
    let max_steps = COMPACTION_MAX_STEPS[(family != Family::Disk) as usize];
    while steps < max_steps {
        solver.step(&mut world, &mut contacts, &mut detector, &damped);
        steps += 1;
        if steps >= 1000 && kinetic_energy(&world) < COMPACTION_KE * n as f64 {
            break;
        }
    }
    eprintln!(
        "compacted {n} {} in {steps} steps ({:.0} s): kinetic energy per particle {:.1e}, ρ {:.4}",
        family.name(),
        t0.elapsed().as_secs_f64(),
        kinetic_energy(&world) / n as f64,
        packing_fraction(&world)
    );
    for v in &mut world.bodies.velocity {
        *v = Default::default();
    }
    world.bodies.spin.iter_mut().for_each(|w| *w = 0.0);
    for w in &mut world.walls {
        w.velocity = 0.0;
    }
    for _ in 0..50 {
        solver.step(&mut world, &mut contacts, &mut detector, &frictionless());
    }
    let rest = (world.clone(), contacts.clone());
    // Friction switched on: the first ≈ 25 steps rearrange the contacts (hundreds to
    // thousands of sweeps each), then the packing holds.
    for _ in 0..100 {
        solver.step(&mut world, &mut contacts, &mut detector, &frictional());
    }
    let rest_friction = (world.clone(), contacts.clone());
    // Biaxial shear at I = ε̇ ⟨d⟩ √(ρ/p0) = 1e-3 (⟨d⟩ = ρ = p0 = 1).
    world.walls[Side::Top as usize].drive = Drive::Velocity(-1e-3 * world.frame_height());
    world.walls[Side::Left as usize].drive = Drive::Pressure(1.0);
    for _ in 0..100 {
        solver.step(&mut world, &mut contacts, &mut detector, &frictional());
    }
    let states = [rest, rest_friction, (world, contacts)];
    std::fs::create_dir_all(&dir).ok();
    std::fs::write(&path, serde_json::to_string(&states).unwrap()).ok();
    states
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
