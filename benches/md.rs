//! MD step cost: time per step of compacted packings of N = 1 000 and 5 000 disks and
//! trimers (η = 0.3), on one thread and on all cores. Divide the median by N for the
//! time per particle-step. Each packing is compacted once in the setup (isotropic,
//! frictionless, pressure-driven walls, kn/p0 = 1e4); the measured steps then use
//! friction μ = 0.5 between particles, as in the biaxial test.

use criterion::{Criterion, criterion_group, criterion_main};
use grains::contact::{ContactSet, Detector};
use grains::effect::{Effects, Friction};
use grains::packing::{DEFAULT_RMIN, default_width, deposit, inscribe, sample_radii};
use grains::shape::Family;
use grains::solver::md::{MdParams, MdSolver};
use grains::world::{Drive, Side, World};
use std::hint::black_box;

struct State {
    world: World,
    solver: MdSolver,
    contacts: ContactSet,
    detector: Detector,
    effects: Effects,
}

fn compacted(n: usize, family: Family, eta: f64) -> State {
    let radii = sample_radii(n, DEFAULT_RMIN, 1).unwrap();
    let reference = deposit(&radii, default_width(&radii)).unwrap();
    let packing = inscribe(&reference, family, eta, 1).unwrap();
    let mut world = World::from_packing(&packing, 1.0, 1);
    world.walls[Side::Right as usize].drive = Drive::Pressure(1.0);
    world.walls[Side::Top as usize].drive = Drive::Pressure(1.0);
    let mut effects = Effects {
        wall_drives: true,
        ..Effects::default()
    };
    let solver = MdSolver::new(MdParams::default(), &world, 1.0).unwrap();
    let mut s = State {
        world,
        solver,
        contacts: ContactSet::default(),
        detector: Detector::new(),
        effects,
    };
    for _ in 0..6000 {
        s.solver
            .step(&mut s.world, &mut s.contacts, &mut s.detector, &s.effects);
    }
    effects.friction = Some(Friction {
        particle: 0.5,
        wall: 0.0,
    });
    s.effects = effects;
    s
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("md_step");
    group.sample_size(20);
    group.measurement_time(std::time::Duration::from_secs(4));
    let all = std::thread::available_parallelism().map_or(1, |n| n.get());
    for (family, eta, name) in [
        (Family::Disk, 0.0, "disks"),
        (Family::Trimer, 0.3, "trimers"),
    ] {
        for n in [1000, 5000] {
            let mut s = compacted(n, family, eta);
            for threads in [1, all] {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                let id = format!("{name}/N={n}/threads={threads}");
                group.bench_function(&id, |b| {
                    // The timing loop runs inside the pool, so the steps use its threads.
                    b.iter_custom(|iters| {
                        pool.install(|| {
                            let start = std::time::Instant::now();
                            for _ in 0..iters {
                                black_box(s.solver.step(
                                    &mut s.world,
                                    &mut s.contacts,
                                    &mut s.detector,
                                    &s.effects,
                                ));
                            }
                            start.elapsed()
                        })
                    })
                });
            }
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
