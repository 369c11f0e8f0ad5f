//! MD cost per particle-step: compacted packings of N = 1 000 and 5 000 disks and
//! trimers (A, η = 0.3), and of 1 000 polygons (C, η = 0.3; D, η = 0.5), on one thread
//! and on all cores. The reported "time" is the time
//! of one step divided by N, i.e. **ns per particle-step** (the README's peers table
//! sets LAMMPS `gran/hooke/history`, serial, beside grains on the same packings).
//!
//! Each packing is compacted once (isotropic, frictionless, pressure-driven walls,
//! kn/p0 = 1e4) until the scene's end criterion, kinetic energy per particle below
//! 1e-6 p0⟨d⟩²; that takes 10⁵ steps and more, so the compacted state is cached in the
//! benchmarks' temporary folder under the target directory and reused by later runs
//! (delete it to compact again). The measured steps then use friction μ = 0.5 between
//! particles, as in the biaxial test, after 2 000 steps to load the tangential springs.
//! One line per packing on stderr gives its contacts, neighbour pairs and rebuilds.
//!
//! Two groups: `md_particle_step` is wall-clock time; `md_particle_step_cpu` is the CPU
//! time the process's threads spent (summed over threads, from the scheduler's
//! statistics; Linux only, skipped elsewhere). On a machine shared with other work the
//! wall-clock figure includes the time other processes held the core; the CPU figure
//! does not (it still includes their effect on shared caches), and on one thread it is
//! the cost of the code. With several threads, CPU time above the one-thread figure is
//! the parallel overhead (copies, waits spent spinning).

use criterion::{Criterion, criterion_group, criterion_main};
use grains::contact::{ContactSet, Detector};
use grains::effect::{Effects, Friction};
use grains::measure::kinetic_energy;
use grains::packing::{DEFAULT_RMIN, default_width, deposit, inscribe, sample_radii};
use grains::shape::Family;
use grains::solver::md::{MdParams, MdSolver};
use grains::world::{Drive, Side, World};
use std::hint::black_box;
use std::path::PathBuf;
use std::time::{Duration, Instant};

struct State {
    world: World,
    solver: MdSolver,
    contacts: ContactSet,
    detector: Detector,
    effects: Effects,
}

/// The scene's compaction end criterion (kinetic energy per particle, p0 ⟨d⟩²).
const KINETIC_ENERGY: f64 = 1e-6;
/// A cap on the compaction, in steps.
const MAX_STEPS: usize = 1_000_000;

/// The bench's kn / p0: 1e4, the stiffness its cached states were compacted at. The
/// cost of a step does not depend on kn (only the list rebuild rate per step does, and
/// it falls with the smaller step of a stiffer contact), so the figures stand for the
/// default 1e5 as well, at √10 more steps per unit of time.
const STIFFNESS_RATIO: f64 = 1e4;

fn params() -> MdParams {
    MdParams {
        stiffness_ratio: STIFFNESS_RATIO,
        ..MdParams::default()
    }
}

fn cache_file(n: usize, name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("md-bench-{name}-{n}-v1.bin"))
}

/// The compacted (frictionless) packing: from the cache, or compacted now and cached.
fn compacted_state(n: usize, family: Family, eta: f64, name: &str) -> (World, ContactSet) {
    let file = cache_file(n, name);
    if let Some(s) = std::fs::read(&file)
        .ok()
        .and_then(|b| postcard::from_bytes::<(World, ContactSet)>(&b).ok())
        .filter(|(w, _)| w.bodies.len() == n)
    {
        return s;
    }
    let radii = sample_radii(n, DEFAULT_RMIN, 1).unwrap();
    let reference = deposit(&radii, default_width(&radii)).unwrap();
    let packing = inscribe(&reference, family, eta, 1).unwrap();
    let mut world = grains::sim::world_of(&packing, 1.0, 1);
    world.walls[Side::Right as usize].drive = Drive::Pressure(1.0);
    world.walls[Side::Top as usize].drive = Drive::Pressure(1.0);
    let effects = Effects {
        wall_drives: true,
        ..Effects::default()
    };
    let mut solver = MdSolver::new(params(), &world, 1.0).unwrap();
    let (mut contacts, mut detector) = (ContactSet::default(), Detector::new());
    let start = Instant::now();
    for k in 1..=MAX_STEPS {
        solver.step(&mut world, &mut contacts, &mut detector, &effects);
        if k % 1000 == 0 && kinetic_energy(&world) / (n as f64) < KINETIC_ENERGY {
            eprintln!(
                "{name} N={n}: compacted in {k} steps ({:.0} s)",
                start.elapsed().as_secs_f64()
            );
            break;
        }
    }
    if let Ok(bytes) = postcard::to_stdvec(&(&world, &contacts)) {
        let _ = std::fs::write(&file, bytes);
    }
    (world, contacts)
}

fn compacted(n: usize, family: Family, eta: f64, name: &str) -> State {
    let (world, contacts) = compacted_state(n, family, eta, name);
    let effects = Effects {
        wall_drives: true,
        friction: Some(Friction {
            particle: 0.5,
            wall: 0.0,
        }),
        ..Effects::default()
    };
    let solver = MdSolver::new(params(), &world, 1.0).unwrap();
    let mut s = State {
        world,
        solver,
        contacts,
        detector: Detector::new(),
        effects,
    };
    for _ in 0..2000 {
        s.solver
            .step(&mut s.world, &mut s.contacts, &mut s.detector, &s.effects);
    }
    let rebuilds = s.solver.rebuilds();
    for _ in 0..1000 {
        s.solver
            .step(&mut s.world, &mut s.contacts, &mut s.detector, &s.effects);
    }
    eprintln!(
        "{name} N={n}: {} contact points, {} neighbour pairs, {} list rebuilds per 1 000 steps",
        s.contacts.len(),
        s.solver.neighbour_pairs(),
        s.solver.rebuilds() - rebuilds
    );
    s
}

/// CPU time used so far by all the process's threads, if the system says.
fn cpu_time() -> Option<Duration> {
    let mut ns = 0;
    for task in std::fs::read_dir("/proc/self/task").ok()? {
        let stat = std::fs::read_to_string(task.ok()?.path().join("schedstat")).ok()?;
        ns += stat.split_whitespace().next()?.parse::<u64>().ok()?;
    }
    Some(Duration::from_nanos(ns))
}

fn bench(c: &mut Criterion) {
    let all = std::thread::available_parallelism().map_or(1, |n| n.get());
    let with_cpu = cpu_time().is_some();
    let mut states = Vec::new();
    for (family, eta, name, sizes) in [
        (Family::Disk, 0.0, "disks", &[1000, 5000][..]),
        (Family::Trimer, 0.3, "trimers", &[1000, 5000]),
        // Polygons: 1 000 only (their compaction is the slow part of a first run).
        (Family::TruncatedTriangle, 0.3, "hexagons-C0.3", &[1000]),
        (Family::ElongatedHexagon, 0.5, "hexagons-D0.5", &[1000]),
    ] {
        for &n in sizes {
            states.push((name, n, compacted(n, family, eta, name)));
        }
    }
    for cpu in [false, true] {
        if cpu && !with_cpu {
            continue;
        }
        let mut group = c.benchmark_group(if cpu {
            "md_particle_step_cpu"
        } else {
            "md_particle_step"
        });
        group.sample_size(20);
        group.measurement_time(Duration::from_secs(4));
        for (name, n, s) in &mut states {
            let n = *n;
            for threads in [1, all] {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                let id = format!("{name}/N={n}/threads={threads}");
                group.bench_function(&id, |b| {
                    // The timing loop runs inside the pool, so the steps use its threads;
                    // the time is divided by N: time per particle-step.
                    b.iter_custom(|iters| {
                        pool.install(|| {
                            let (start, cpu0) = (Instant::now(), cpu_time());
                            for _ in 0..iters {
                                black_box(s.solver.step(
                                    &mut s.world,
                                    &mut s.contacts,
                                    &mut s.detector,
                                    &s.effects,
                                ));
                            }
                            let spent = match (cpu, cpu_time(), cpu0) {
                                (true, Some(t1), Some(t0)) => t1.saturating_sub(t0),
                                _ => start.elapsed(),
                            };
                            spent / n as u32
                        })
                    })
                });
            }
        }
        group.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
