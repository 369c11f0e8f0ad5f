//! Contact dynamics benchmarks: time per NLGS sweep per contact point, time per step at
//! the default tolerance, and sweeps per step with and without warm start, on compacted
//! packings of N = 1 000 and 5 000 disks (and truncated-triangle hexagons when the
//! narrow phase handles them).
//!
//! The compacted state is built once (pressure p0 = 1 on the top and right walls,
//! frictionless, damped, 2 000 steps of dt = 1e-2 at the default tolerance) and cached
//! as JSON under `target/bench-cache/`; delete the file to rebuild it.
//!
//! Run with `cargo bench --bench cd`; one core is what the figures mean (the solver is
//! sequential).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use grains::contact::{ContactSet, Detector};
use grains::effect::{Damping, Effects, Friction};
use grains::packing::{DEFAULT_RMIN, default_width, deposit, inscribe, sample_radii};
use grains::shape::Family;
use grains::solver::cd::{CdParams, CdSolver};
use grains::world::{Drive, Side, World, is_wall};
use std::hint::black_box;
use std::path::PathBuf;

const COMPACTION_STEPS: usize = 2000;

fn cache_path(family: Family, n: usize) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/bench-cache");
    std::fs::create_dir_all(&dir).ok();
    dir.join(format!("cd-{}-{n}.json", family.letter()))
}

/// A compacted world of `n` particles, from the cache or built and cached.
fn compacted(family: Family, eta: f64, n: usize) -> World {
    let path = cache_path(family, n);
    if let Ok(text) = std::fs::read_to_string(&path)
        && let Ok(w) = serde_json::from_str::<World>(&text)
    {
        return w;
    }
    let radii = sample_radii(n, DEFAULT_RMIN, 1).unwrap();
    let dp = deposit(&radii, default_width(&radii)).unwrap();
    let p = inscribe(&dp, family, eta, 1).unwrap();
    let mut world = World::from_packing(&p, 1.0, 1);
    world.walls[Side::Top as usize].drive = Drive::Pressure(1.0);
    world.walls[Side::Right as usize].drive = Drive::Pressure(1.0);
    let effects = Effects {
        wall_drives: true,
        damping: Some(Damping { rate: 5.0 }),
        ..Effects::default()
    };
    let mut solver = CdSolver::new(CdParams {
        dt: 1e-2,
        ..CdParams::default()
    });
    let (mut contacts, mut detector) = (ContactSet::default(), Detector::new());
    let t0 = std::time::Instant::now();
    for _ in 0..COMPACTION_STEPS {
        solver.step(&mut world, &mut contacts, &mut detector, &effects);
    }
    eprintln!(
        "compacted {n} {} in {:.1} s",
        family.name(),
        t0.elapsed().as_secs_f64()
    );
    // Start the benchmarks from rest.
    for v in &mut world.bodies.velocity {
        *v = Default::default();
    }
    world.bodies.spin.iter_mut().for_each(|w| *w = 0.0);
    for w in &mut world.walls {
        w.velocity = 0.0;
    }
    std::fs::write(&path, serde_json::to_string(&world).unwrap()).ok();
    world
}

fn shear_effects() -> Effects {
    Effects {
        friction: Some(Friction {
            particle: 0.5,
            wall: 0.0,
        }),
        wall_drives: true,
        ..Effects::default()
    }
}

fn iso_effects() -> Effects {
    Effects {
        wall_drives: true,
        ..Effects::default()
    }
}

/// Mean sweeps per step over `steps` steps from `world` (after 20 steps that build up
/// the impulses and the motion), with or without warm start.
fn sweeps_per_step(world: &World, effects: &Effects, warm: bool, steps: usize) -> f64 {
    let mut world = world.clone();
    let mut solver = CdSolver::new(CdParams {
        dt: 1e-2,
        ..CdParams::default()
    });
    let (mut contacts, mut detector) = (ContactSet::default(), Detector::new());
    for _ in 0..20 {
        solver.step(&mut world, &mut contacts, &mut detector, effects);
    }
    solver.params.warm_start = warm;
    let mut total = 0u64;
    for _ in 0..steps {
        total += solver
            .step(&mut world, &mut contacts, &mut detector, effects)
            .iterations as u64;
    }
    total as f64 / steps as f64
}

fn bench_family(c: &mut Criterion, family: Family, eta: f64, n: usize) {
    let mut world = compacted(family, eta, n);
    world.walls[Side::Top as usize].drive = Drive::Velocity(-1e-3 * world.frame_height());
    world.walls[Side::Left as usize].drive = Drive::Pressure(1.0);
    let tag = format!("{}-{n}", family.letter());

    let mut contacts = ContactSet::default();
    let mut detector = Detector::new();
    detector.detect(&world, CdParams::default().alert, &mut contacts);
    let pp = contacts.points.iter().filter(|p| !is_wall(p.b)).count();
    if pp == 0 {
        eprintln!("{tag}: no particle–particle contacts (narrow phase missing); skipped");
        return;
    }

    // Warm start figures (printed, not timed).
    for (name, effects) in [("frictionless", iso_effects()), ("μ=0.5", shear_effects())] {
        let warm = sweeps_per_step(&world, &effects, true, 50);
        let cold = sweeps_per_step(&world, &effects, false, 50);
        eprintln!(
            "{tag} {name}: {} contact points; sweeps/step at the default tolerance: warm start {warm:.1}, cold start {cold:.1}",
            contacts.len()
        );
    }

    let mut g = c.benchmark_group(format!("cd-sweep-{tag}"));
    g.throughput(Throughput::Elements(contacts.len() as u64));
    for (name, effects) in [
        ("frictionless", iso_effects()),
        ("friction", shear_effects()),
    ] {
        let mut solver = CdSolver::new(CdParams {
            dt: 1e-2,
            ..CdParams::default()
        });
        // Converge one step so the impulses are realistic, then time sweeps.
        let mut w = world.clone();
        let mut cs = ContactSet::default();
        let mut det = Detector::new();
        solver.step(&mut w, &mut cs, &mut det, &effects);
        det.detect(&w, solver.params.alert, &mut cs);
        solver.prepare(&w, &cs, &effects);
        g.bench_function(name, |b| b.iter(|| black_box(solver.sweep())));
    }
    g.finish();

    let mut g = c.benchmark_group(format!("cd-step-{tag}"));
    g.sample_size(20);
    for (name, effects) in [
        ("frictionless", iso_effects()),
        ("friction", shear_effects()),
    ] {
        let mut solver = CdSolver::new(CdParams {
            dt: 1e-2,
            ..CdParams::default()
        });
        let mut w = world.clone();
        let (mut cs, mut det) = (ContactSet::default(), Detector::new());
        for _ in 0..20 {
            solver.step(&mut w, &mut cs, &mut det, &effects);
        }
        g.bench_function(name, |b| {
            b.iter(|| black_box(solver.step(&mut w, &mut cs, &mut det, &effects)))
        });
    }
    g.finish();
}

fn benches(c: &mut Criterion) {
    for n in [1000, 5000] {
        bench_family(c, Family::Disk, 0.0, n);
    }
    bench_family(c, Family::TruncatedTriangle, grains::shape::ETA0, 1000);
}

criterion_group!(cd, benches);
criterion_main!(cd);
