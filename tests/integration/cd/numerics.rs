//! CD numerics: interpenetration over a compaction and a shear, bit identity between
//! runs and across threads and spatial domains, and what the adaptive over-relaxation
//! and the conjugate steps save (sweeps) without changing the problem solved.

use super::{Sim, compact, disk_packing};
use grains::contact::ContactSet;
use grains::effect::{Damping, Effects, Friction, Gravity};
use grains::math::{Real, Vec2};
use grains::measure;
use grains::shape::Family;
use grains::solver::cd::{CdParams, CdSolver, DOMAIN_PARTICLES};
use grains::world::{Drive, Side, World, is_wall};

// ---------------------------------------------------------------- interpenetration

/// Compaction (5 000 steps at p0 = 1) then biaxial shear with friction 0.5 (5 000 steps,
/// top wall at constant velocity, inertial number 1e-3): the largest overlap stays below
/// 1e-3 ⟨d⟩ throughout, by the solver's report and by a fresh detection at the end.
fn overlap_over_compaction_and_shear(family: Family, eta: Real) {
    let mut world = disk_packing(120, family, eta, 3);
    world.walls[Side::Top as usize].drive = Drive::Pressure(1.0);
    world.walls[Side::Right as usize].drive = Drive::Pressure(1.0);
    let params = CdParams {
        dt: 1e-2,
        ..CdParams::default()
    };
    let mut sim = Sim::new(
        world,
        params,
        Effects {
            wall_drives: true,
            damping: Some(Damping { rate: 5.0 }),
            ..Effects::default()
        },
    );
    let mut worst: Real = 0.0;
    let mut sweeps = 0u64;
    for _ in 0..5000 {
        let r = sim.step();
        assert!(!r.non_finite);
        worst = worst.max(r.max_overlap);
        sweeps += r.iterations as u64;
    }
    let compaction = worst;
    let h = sim.world.frame_height();
    sim.world.walls[Side::Top as usize].drive = Drive::Velocity(-1e-3 * h);
    sim.world.walls[Side::Left as usize].drive = Drive::Pressure(1.0);
    sim.effects = Effects {
        friction: Some(Friction {
            particle: 0.5,
            wall: 0.0,
        }),
        wall_drives: true,
        ..Effects::default()
    };
    for _ in 0..5000 {
        let r = sim.step();
        assert!(!r.non_finite);
        worst = worst.max(r.max_overlap);
        sweeps += r.iterations as u64;
    }
    let end = sim.overlap_now();
    eprintln!(
        "{family:?}: max overlap compaction {compaction:.2e}, shear {worst:.2e}, at the end {end:.2e}; {:.1} sweeps/step; strain {:.3}",
        sweeps as Real / 1e4,
        1.0 - sim.world.frame_height() / h
    );
    assert!(worst < 1e-3 && end < 1e-3, "{worst} {end}");
}

#[test]
fn disks_interpenetrate_less_than_a_thousandth_over_compaction_and_shear() {
    overlap_over_compaction_and_shear(Family::Disk, 0.0);
}

#[test]
fn trimers_interpenetrate_less_than_a_thousandth_over_compaction_and_shear() {
    overlap_over_compaction_and_shear(Family::Trimer, 0.3);
}

// ---------------------------------------------------------------- determinism

fn run_trimers(steps: usize) -> (World, ContactSet) {
    let world = disk_packing(150, Family::Trimer, 0.4, 9);
    let mut sim = Sim::new(
        world,
        CdParams::default(),
        Effects {
            gravity: Some(Gravity {
                acceleration: Vec2::new(0.0, -1.0),
            }),
            friction: Some(Friction {
                particle: 0.5,
                wall: 0.3,
            }),
            wall_drives: true,
            damping: None,
        },
    );
    sim.world.walls[Side::Top as usize].drive = Drive::Pressure(0.5);
    for _ in 0..steps {
        sim.step();
    }
    (sim.world, sim.contacts)
}

#[test]
fn two_runs_are_bit_identical() {
    let (w1, c1) = run_trimers(400);
    let (w2, c2) = run_trimers(400);
    let bits = |w: &World| -> Vec<u64> {
        let b = &w.bodies;
        (0..b.len())
            .flat_map(|i| {
                [
                    b.position[i].x,
                    b.position[i].y,
                    b.angle[i],
                    b.velocity[i].x,
                    b.velocity[i].y,
                    b.spin[i],
                ]
            })
            .chain(
                w.walls
                    .iter()
                    .flat_map(|w| [w.coordinate, w.velocity, w.reaction]),
            )
            .map(Real::to_bits)
            .collect()
    };
    assert_eq!(bits(&w1), bits(&w2));
    let imp = |c: &ContactSet| -> Vec<u64> {
        c.state
            .iter()
            .flat_map(|s| [s.normal_impulse.to_bits(), s.tangent_impulse.to_bits()])
            .collect()
    };
    assert_eq!(imp(&c1), imp(&c2));
    assert!(w1.bodies.velocity.iter().any(|v| v.norm() > 0.0));
}

/// Rows per domain from which the bit-identity test sweeps the two domains on two
/// threads.
const MIN_ROWS: usize = 32;

/// The bits of a run ([`run_in_pool`]), its `(domain 0, domain 1, interface)` rows and
/// its rows by phase.
type PoolRun = (Vec<u64>, (usize, usize, usize), Vec<Vec<usize>>);

/// `steps` steps (dt = 1e-2) of `n` particles of `family` settling from their deposit
/// under gravity, with friction and pressure-driven top and right walls, inside a rayon pool of `threads`
/// threads, with at least `domain_particles` particles per spatial domain, the domains
/// swept at once from `min_rows` rows on. Returns the
/// bits of every position, angle, velocity and spin, the solver's `(domain 0,
/// domain 1, interface)` row counts and its rows by phase at the last step.
fn run_in_pool(
    family: Family,
    eta: Real,
    n: usize,
    steps: usize,
    threads: usize,
    domain_particles: usize,
    min_rows: usize,
) -> PoolRun {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let world = disk_packing(n, family, eta, 3);
        let mut sim = Sim::new(
            world,
            CdParams {
                dt: 1e-2,
                ..CdParams::default()
            },
            Effects {
                gravity: Some(Gravity {
                    acceleration: Vec2::new(0.0, -1.0),
                }),
                friction: Some(Friction {
                    particle: 0.5,
                    wall: 0.0,
                }),
                wall_drives: true,
                damping: None,
            },
        );
        sim.world.walls[Side::Top as usize].drive = Drive::Pressure(1.0);
        sim.world.walls[Side::Right as usize].drive = Drive::Pressure(1.0);
        // Small packings: let two threads take the domains from 32 rows on.
        sim.solver.parallel_min_rows = min_rows;
        sim.solver.domain_particles = domain_particles;
        for _ in 0..steps {
            let r = sim.step();
            assert!(!r.non_finite, "{r:?}");
        }
        let b = &sim.world.bodies;
        let bits = (0..b.len())
            .flat_map(|i| {
                [
                    b.position[i].x,
                    b.position[i].y,
                    b.angle[i],
                    b.velocity[i].x,
                    b.velocity[i].y,
                    b.spin[i],
                ]
            })
            .map(Real::to_bits)
            .collect();
        (bits, sim.solver.domain_rows(), sim.solver.phase_rows())
    })
}

/// The parallel NLGS (two spatial domains swept at the same time, then their
/// interface) follows a schedule that does not depend on the number of threads: one
/// and two threads give bit-identical trajectories, for the disk kernel and for the
/// general one (polygons).
#[test]
fn one_and_two_threads_are_bit_identical() {
    for (family, eta, n) in [
        (Family::Disk, 0.0, 300),
        (Family::TruncatedTriangle, 0.3, 300),
    ] {
        let (one, rows, _) = run_in_pool(family, eta, n, 100, 1, DOMAIN_PARTICLES, MIN_ROWS);
        let (two, _, _) = run_in_pool(family, eta, n, 100, 2, DOMAIN_PARTICLES, MIN_ROWS);
        // Both domains large enough that two threads really sweep them at once.
        assert!(
            rows.0 >= MIN_ROWS && rows.1 >= MIN_ROWS,
            "{family:?}: domain rows {rows:?}"
        );
        assert!(one == two, "{family:?}: 1 and 2 threads differ");
    }
}

/// With several levels of spatial domains (the schedule of a packing of thousands,
/// forced here on 300 particles: eight domains, then four, two and one interfaces) the
/// groups of each phase are swept at once on as many threads as are given: one, two
/// and three threads — more than a two-core machine has, so the sweep must not wait
/// for a helper that is not running — give bit-identical trajectories, for the disk
/// kernel and the general one; and every domain is large enough that the threads
/// really share the phase.
#[test]
fn several_levels_of_domains_are_bit_identical_on_any_number_of_threads() {
    for (family, eta) in [(Family::Disk, 0.0), (Family::TruncatedTriangle, 0.3)] {
        let (one, _, phases) = run_in_pool(family, eta, 300, 200, 1, 32, 8);
        let sizes: Vec<usize> = phases.iter().map(Vec::len).collect();
        assert_eq!(
            sizes,
            [8, 4, 2, 1],
            "{family:?}: groups by phase {phases:?}"
        );
        assert!(
            phases[0].iter().all(|&r| r >= 8),
            "{family:?}: every domain is swept in parallel: {phases:?}"
        );
        for threads in [2, 3] {
            let (other, _, _) = run_in_pool(family, eta, 300, 200, threads, 32, 8);
            assert!(one == other, "{family:?}: 1 and {threads} threads differ");
        }
    }
}

// ---------------------------------------------------------------- over-relaxation

/// The effects of a packing pressed by its walls: their drives only.
fn walls_only() -> Effects {
    Effects {
        wall_drives: true,
        ..Effects::default()
    }
}

/// 600 steps of a frictionless compaction of 200 disks pressed by the top and right
/// walls at p0 = 1, with `params`: every step converged (`what` names the setting in
/// the message), the sweeps counted.
fn pressed_compaction(params: CdParams, what: &str) -> (u64, Sim) {
    let mut w = disk_packing(200, Family::Disk, 0.0, 3);
    w.walls[Side::Top as usize].drive = Drive::Pressure(1.0);
    w.walls[Side::Right as usize].drive = Drive::Pressure(1.0);
    let mut sim = Sim::new(w, params, walls_only());
    let mut sweeps = 0u64;
    for k in 0..600 {
        let r = sim.step();
        assert!(r.converged && !r.non_finite, "{what}, step {k}: {r:?}");
        sweeps += r.iterations as u64;
    }
    (sweeps, sim)
}

/// `CdParams::relaxation` is adaptive over-relaxation: it must reach the same
/// tolerance in fewer sweeps where Gauss–Seidel is slow (a frictionless packing pressed
/// by its walls), and leave a solve that converges within its first sweeps (a packing
/// at rest with friction) exactly as it was.
#[test]
fn over_relaxation_saves_sweeps_where_gauss_seidel_is_slow_and_changes_nothing_at_rest() {
    let walls = walls_only();
    let params = |relaxation: Real| CdParams {
        dt: 1e-2,
        relaxation,
        ..CdParams::default()
    };
    // Frictionless compaction: every step converged, the sweeps counted.
    let compaction =
        |relaxation: Real| pressed_compaction(params(relaxation), &format!("ω ≤ {relaxation}"));
    let (plain, a) = compaction(1.0);
    let (relaxed, b) = compaction(1.5);
    eprintln!(
        "600 steps of a frictionless compaction: {plain} sweeps at ω = 1, {relaxed} at ω ≤ 1.5"
    );
    assert!(
        (relaxed as Real) < 0.8 * plain as Real,
        "{relaxed} sweeps relaxed against {plain}"
    );
    // The same compaction, to the accuracy study's goal on the packing fraction.
    let (ra, rb) = (
        measure::packing_fraction(&a.world),
        measure::packing_fraction(&b.world),
    );
    assert!((ra - rb).abs() < 1e-3, "ρ {ra} at ω = 1 and {rb} relaxed");

    // At rest with friction, from the same packing compacted to rest: the solves
    // converge within the first sweeps, where ω stays 1, so the runs are the same bits.
    let (mut rest, _, _) = compact(
        disk_packing(200, Family::Disk, 0.0, 3),
        1.0,
        1.666e-4,
        6_000,
    );
    let frictional = Effects {
        friction: Some(Friction {
            particle: 0.5,
            wall: 0.0,
        }),
        ..walls
    };
    // Friction on: the first steps load the tangential impulses from zero.
    rest.effects = frictional;
    for _ in 0..100 {
        rest.step();
    }
    let at_rest = |relaxation: Real| {
        let mut sim = Sim::new(rest.world.clone(), params(relaxation), frictional);
        sim.contacts = rest.contacts.clone();
        let mut most = 0;
        for _ in 0..300 {
            let r = sim.step();
            assert!(r.converged);
            most = most.max(r.iterations);
        }
        (most, sim.world.bodies.position.clone())
    };
    let (most, p1) = at_rest(1.0);
    let (_, p2) = at_rest(1.5);
    assert!(
        most < grains::solver::cd::RELAX_AFTER,
        "the state is not at rest: a solve took {most} sweeps"
    );
    assert_eq!(p1, p2, "a solve within the first sweeps is not relaxed");
}

/// Guards the conjugate-gradient steps after the sweeps (`CdParams::nncg`) against
/// saving sweeps by solving something else: on a frictionless compaction every step
/// converges, with far fewer sweeps, to the same packing fraction; in shear with
/// friction a solve converges in fewer sweeps to impulses on the Coulomb cone that
/// hold up as well as plain Gauss–Seidel's (one more plain sweep changes them by less
/// than the tolerance).
#[test]
fn conjugate_steps_save_sweeps_and_solve_the_same_problem() {
    let walls = walls_only();
    let params = |nncg: bool| CdParams {
        dt: 1e-2,
        nncg,
        ..CdParams::default()
    };
    let compaction = |nncg: bool| pressed_compaction(params(nncg), &format!("nncg {nncg}"));
    let (plain, a) = compaction(false);
    let (cg, b) = compaction(true);
    eprintln!("600 steps of a frictionless compaction: {plain} sweeps plain, {cg} with nncg");
    assert!(
        (cg as Real) < 0.6 * plain as Real,
        "{cg} sweeps with nncg against {plain}"
    );
    let (ra, rb) = (
        measure::packing_fraction(&a.world),
        measure::packing_fraction(&b.world),
    );
    assert!((ra - rb).abs() < 1e-3, "ρ {ra} plain and {rb} with nncg");

    // Shear with friction: from the compacted packing, the top wall pushed down.
    let mut shear = a;
    shear.effects = Effects {
        friction: Some(Friction {
            particle: 0.5,
            wall: 0.0,
        }),
        ..walls
    };
    shear.world.walls[Side::Top as usize].drive = Drive::Velocity(-0.02);
    for _ in 0..100 {
        shear.step();
    }
    shear
        .detector
        .detect(&shear.world, shear.solver.params.alert, &mut shear.contacts);
    let solve = |nncg: bool| {
        let mut s = CdSolver::new(params(nncg));
        s.prepare(&shear.world, &shear.contacts, &shear.effects);
        let out = s.solve();
        let mut r = Vec::new();
        s.impulses(&mut r);
        // Each point on its cone.
        for (k, &(n, t)) in r.iter().enumerate() {
            let mu = shear.effects.mu(is_wall(shear.contacts.points[k].b));
            assert!(
                n >= 0.0 && t.abs() <= mu * n * (1.0 + 1e-12),
                "nncg {nncg}: point {k} off its cone, (r_n, r_t) = ({n:e}, {t:e})"
            );
        }
        let again = s.sweep();
        // The velocities the solve ends with are the impulses' own: each particle's
        // momentum change is the sum of its points' impulses (no force but contacts).
        let (mut w, mut cs) = (shear.world.clone(), shear.contacts.clone());
        s.finish(&mut w, &mut cs, out, &shear.effects);
        let mut sum = vec![Vec2::zeros(); w.bodies.len()];
        for (c, st) in cs.points.iter().zip(&cs.state) {
            let j =
                c.normal * st.normal_impulse + grains::math::perp(c.normal) * st.tangent_impulse;
            sum[c.a as usize] -= j;
            if !is_wall(c.b) {
                sum[c.b as usize] += j;
            }
        }
        let scale = sum.iter().map(|j| j.norm()).fold(0.0, Real::max);
        for (i, j) in sum.iter().enumerate() {
            let dp = (w.bodies.velocity[i] - shear.world.bodies.velocity[i]) * w.bodies.mass[i];
            assert!(
                (dp - j).norm() <= 1e-9 * scale,
                "nncg {nncg}: particle {i} changes its momentum by {dp:?}, its impulses sum to {j:?}"
            );
        }
        (out, again)
    };
    let (p, p_again) = solve(false);
    let (c, c_again) = solve(true);
    // The same bits with the two domains swept on two threads, and with eight domains
    // on three (the steps between sweeps shared in chunks like the sweeps' phases).
    let impulses = |threads: usize, domain_particles: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut s = CdSolver::new(params(true));
            s.parallel_min_rows = if threads > 1 { 1 } else { usize::MAX };
            s.domain_particles = domain_particles;
            s.prepare(&shear.world, &shear.contacts, &shear.effects);
            let out = s.solve();
            let mut r = Vec::new();
            s.impulses(&mut r);
            (out.iterations, r)
        })
    };
    // The first difference, not the whole vectors, in the message.
    let same =
        |what: &str, (s1, r1): (u32, Vec<(Real, Real)>), (s2, r2): (u32, Vec<(Real, Real)>)| {
            assert_eq!(s1, s2, "{what}: other sweeps");
            assert_eq!(r1.len(), r2.len(), "{what}: other rows");
            if let Some(k) = (0..r1.len()).find(|&k| r1[k] != r2[k]) {
                panic!(
                    "{what}: impulses of point {k} differ: {:?} against {:?}",
                    r1[k], r2[k]
                );
            }
        };
    same(
        "nncg, one thread and two",
        impulses(1, DOMAIN_PARTICLES),
        impulses(2, DOMAIN_PARTICLES),
    );
    same(
        "nncg, eight domains, one thread and three",
        impulses(1, 16),
        impulses(3, 16),
    );
    eprintln!(
        "a shear step: {} sweeps plain, {} with nncg; one more sweep changes them by {p_again:.1e}, {c_again:.1e}",
        p.iterations, c.iterations
    );
    assert!(p.converged && c.converged, "plain {p:?}, nncg {c:?}");
    assert!(
        (c.iterations as Real) < 0.8 * p.iterations as Real,
        "{} sweeps with nncg against {} plain",
        c.iterations,
        p.iterations
    );
    let tol = params(true).tolerance;
    assert!(
        c_again < 2.0 * p_again.max(tol),
        "one more sweep after the nncg solve changes it by {c_again:e}, after the plain one by {p_again:e}"
    );
}
