//! MD solver: laws and limits (restitution, energy, static overlap, Coulomb on a tilted
//! plane), a stiff compaction that must not blow up, determinism across runs and
//! thread counts. Also [`md_compaction`], the setup of an isotropic MD compaction that
//! other tests (e.g. a CD/MD comparison) can call.

use grains::contact::{ContactSet, Detector};
use grains::effect::{Effects, Friction, Gravity};
use grains::law::md::restitution;
use grains::math::{PI, Real, Vec2};
use grains::measure::kinetic_energy;
use grains::packing::{DEFAULT_RMIN, default_width, deposit, inscribe, sample_radii};
use grains::shape::{Family, Geometry, Shape};
use grains::solver::StepReport;
use grains::solver::md::{MdParams, MdSolver, set_parallel_min_work};
use grains::world::{Drive, Side, World};

/// A world of the given particles inside walls `[left, right] × [bottom, top]`,
/// density 1, everything at rest and fixed.
fn world_of(shapes: Vec<Shape>, centres: Vec<Vec2>, angles: Vec<Real>, frame: [Real; 4]) -> World {
    let bodies: Vec<_> = shapes
        .into_iter()
        .zip(centres)
        .zip(angles)
        .map(|((s, c), a)| (s, c, a))
        .collect();
    super::common::world_in(&bodies, frame, 0)
}

fn disk(r: Real) -> Shape {
    Shape::new(Family::Disk, 0.0, r).unwrap()
}

fn params(zeta: Real, fraction: Real) -> MdParams {
    MdParams {
        damping_ratio: zeta,
        time_step_fraction: fraction,
        ..MdParams::default()
    }
}

/// Everything an MD run needs besides the world.
pub struct MdRun {
    /// The world being advanced.
    pub world: World,
    /// The solver.
    pub solver: MdSolver,
    /// The contact set (with tangential springs).
    pub contacts: ContactSet,
    /// Detection workspace.
    pub detector: Detector,
    /// Effects of the phase.
    pub effects: Effects,
}

impl MdRun {
    /// A run of `world` with `params` under reference pressure `p0`.
    pub fn new(world: World, params: MdParams, p0: Real, effects: Effects) -> MdRun {
        let solver = MdSolver::new(params, &world, p0).unwrap();
        MdRun {
            world,
            solver,
            contacts: ContactSet::default(),
            detector: Detector::new(),
            effects,
        }
    }

    /// One step.
    pub fn step(&mut self) -> StepReport {
        self.solver.step(
            &mut self.world,
            &mut self.contacts,
            &mut self.detector,
            &self.effects,
        )
    }
}

/// Isotropic MD compaction (PROTOCOL.md §2.4) of `n` particles of `family`/`eta` from
/// the seeded reference deposit: bottom and left walls fixed, right and top walls
/// pressure-driven at `p0`, no gravity, no friction (unless `mu` > 0 between particles).
pub fn md_compaction(
    n: usize,
    family: Family,
    eta: Real,
    seed: u64,
    params: MdParams,
    p0: Real,
    mu: Real,
) -> MdRun {
    let radii = sample_radii(n, DEFAULT_RMIN, seed).unwrap();
    let reference = deposit(&radii, default_width(&radii)).unwrap();
    let packing = inscribe(&reference, family, eta, seed).unwrap();
    let mut world = grains::sim::world_of(&packing, 1.0, seed);
    world.walls[Side::Right as usize].drive = Drive::Pressure(p0);
    world.walls[Side::Top as usize].drive = Drive::Pressure(p0);
    let effects = Effects {
        wall_drives: true,
        friction: (mu > 0.0).then_some(Friction {
            particle: mu,
            wall: 0.0,
        }),
        ..Effects::default()
    };
    MdRun::new(world, params, p0, effects)
}

/// Restitution of a collision of two unequal disks at damping ratio ζ.
fn measured_restitution(zeta: Real, fraction: Real) -> Real {
    let (r1, r2) = (0.5, 0.4);
    let w = world_of(
        vec![disk(r1), disk(r2)],
        vec![Vec2::new(4.0, 5.0), Vec2::new(4.0 + r1 + r2 + 0.01, 5.0)],
        vec![0.0, 0.0],
        [0.0, 10.0, 0.0, 10.0],
    );
    let mut run = MdRun::new(w, params(zeta, fraction), 1.0, Effects::default());
    run.world.bodies.velocity[0] = Vec2::new(1.0, 0.0);
    run.world.bodies.velocity[1] = Vec2::new(-0.5, 0.0);
    let before = run.world.bodies.velocity[1].x - run.world.bodies.velocity[0].x;
    let mut touched = false;
    for _ in 0..1_000_000 {
        let rep = run.step();
        if rep.contacts > 0 {
            touched = true;
        } else if touched {
            break;
        }
    }
    assert!(touched);
    let after = run.world.bodies.velocity[1].x - run.world.bodies.velocity[0].x;
    -after / before
}

#[test]
fn restitution_follows_the_spring_dashpot_formula() {
    for zeta in [0.05, 0.1, 0.2, 0.3, 0.5, 0.7] {
        let e = restitution(zeta);
        let fine = measured_restitution(zeta, 1e-3);
        let coarse = measured_restitution(zeta, 1.0 / 20.0);
        println!(
            "zeta {zeta}: e = {e:.6}, dt = Tc/1000: {fine:.6} ({:+.2e}), dt = Tc/20: {coarse:.6} ({:+.2e})",
            fine / e - 1.0,
            coarse / e - 1.0
        );
        assert!((fine / e - 1.0).abs() < 0.01, "zeta {zeta}: {fine} vs {e}");
    }
}

/// Relative drift of the kinetic energy of a disk bouncing between two walls, measured
/// in free flight after each collision.
fn energy_drift(fraction: Real, collisions: usize) -> Real {
    let r = 0.5;
    let w = world_of(
        vec![disk(r)],
        vec![Vec2::new(0.52, 5.0)],
        vec![0.0],
        [0.0, 1.04, 0.0, 10.0],
    );
    let mut run = MdRun::new(w, params(0.0, fraction), 1.0, Effects::default());
    run.world.bodies.velocity[0] = Vec2::new(1.0, 0.0);
    let e0 = kinetic_energy(&run.world);
    let (mut count, mut in_contact, mut worst) = (0, false, 0.0 as Real);
    while count < collisions {
        let rep = run.step();
        if rep.contacts > 0 {
            in_contact = true;
        } else if in_contact {
            in_contact = false;
            count += 1;
            worst = worst.max((kinetic_energy(&run.world) / e0 - 1.0).abs());
        }
    }
    worst
}

#[test]
fn without_damping_energy_is_conserved_over_a_thousand_collisions() {
    let fine = energy_drift(1.0 / 200.0, 1000);
    let coarse = energy_drift(1.0 / 20.0, 1000);
    println!(
        "energy drift over 1000 collisions: dt = Tc/200: {fine:.2e}, dt = Tc/20: {coarse:.2e}"
    );
    assert!(fine < 1e-4, "{fine}");
    // The error is bounded (symplectic), not accumulating, even at the default step.
    assert!(coarse < 1e-2, "{coarse}");
}

#[test]
fn overlap_under_gravity_is_weight_over_stiffness() {
    // A disk on the floor.
    let r = 0.5;
    let w = world_of(
        vec![disk(r)],
        vec![Vec2::new(5.0, r)],
        vec![0.0],
        [0.0, 10.0, 0.0, 10.0],
    );
    let g = Gravity {
        acceleration: Vec2::new(0.0, -1.0),
    };
    let effects = Effects {
        gravity: Some(g),
        ..Effects::default()
    };
    let mut run = MdRun::new(w, MdParams::default(), 1.0, effects);
    for _ in 0..3000 {
        run.step();
    }
    let m = run.world.bodies.mass[0];
    let expected = m / run.solver.kn();
    let overlap = r - run.world.bodies.position[0].y;
    println!("disk: overlap {overlap:.6e}, m g / kn {expected:.6e}");
    assert!(
        (overlap / expected - 1.0).abs() < 1e-6,
        "{overlap} vs {expected}"
    );
    let reaction = run.world.wall(Side::Bottom).reaction;
    assert!((reaction + m).abs() < 1e-6 * m, "{reaction}");

    // A trimer on two lobes: each lobe carries half the weight.
    let s = Shape::new(Family::Trimer, 0.5, 1.0).unwrap();
    let Geometry::Trimer {
        lobe_radius,
        lobe_offset,
    } = *s.geometry()
    else {
        unreachable!()
    };
    let w = world_of(
        vec![s],
        vec![Vec2::new(5.0, 0.5 * lobe_offset + lobe_radius)],
        vec![PI / 2.0],
        [0.0, 10.0, 0.0, 10.0],
    );
    let mut run = MdRun::new(w, MdParams::default(), 1.0, effects);
    for _ in 0..3000 {
        run.step();
    }
    let m = run.world.bodies.mass[0];
    let expected = 0.5 * m / run.solver.kn();
    assert_eq!(run.contacts.len(), 2);
    for p in &run.contacts.points {
        println!(
            "trimer lobe: overlap {:.6e}, m g / 2 kn {expected:.6e}",
            -p.gap
        );
        assert!(
            (-p.gap / expected - 1.0).abs() < 1e-5,
            "{} vs {expected}",
            -p.gap
        );
    }
}

/// A trimer resting on two lobes on a floor with friction μ, gravity tilted by θ
/// (`tan θ` given): returns (displacement along the floor, acceleration measured
/// between t = 1 and t = 3).
fn tilted_plane(tan_theta: Real, mu: Real) -> (Real, Real) {
    let s = Shape::new(Family::Trimer, 0.5, 1.0).unwrap();
    let Geometry::Trimer {
        lobe_radius,
        lobe_offset,
    } = *s.geometry()
    else {
        unreachable!()
    };
    let theta = tan_theta.atan();
    let w = world_of(
        vec![s],
        vec![Vec2::new(0.0, 0.5 * lobe_offset + lobe_radius)],
        vec![PI / 2.0],
        [-100.0, 100.0, 0.0, 100.0],
    );
    let effects = Effects {
        gravity: Some(Gravity {
            acceleration: Vec2::new(theta.sin(), -theta.cos()),
        }),
        friction: Some(Friction {
            particle: mu,
            wall: mu,
        }),
        ..Effects::default()
    };
    let mut run = MdRun::new(w, MdParams::default(), 1.0, effects);
    let dt = run.solver.dt();
    let (mut v1, mut t1) = (0.0, 0.0);
    while run.world.time < 3.0 {
        run.step();
        if t1 == 0.0 && run.world.time >= 1.0 {
            (v1, t1) = (run.world.bodies.velocity[0].x, run.world.time);
        }
        if run.world.time > 0.5 {
            assert_eq!(
                run.contacts.len(),
                2,
                "the trimer must stay on its two lobes"
            );
        }
    }
    let acc = (run.world.bodies.velocity[0].x - v1) / (run.world.time - t1);
    assert!(dt > 0.0);
    (run.world.bodies.position[0].x, acc)
}

#[test]
fn a_trimer_on_a_tilted_plane_sticks_below_the_friction_angle_and_slides_above() {
    let mu = 0.3;
    for tan_theta in [0.1, 0.25, 0.29] {
        let (x, acc) = tilted_plane(tan_theta, mu);
        println!("tan θ = {tan_theta}: displacement {x:.3e}, acceleration {acc:.3e}");
        assert!(
            x.abs() < 1e-3 && acc.abs() < 1e-6,
            "tan θ = {tan_theta}: {x} {acc}"
        );
    }
    for tan_theta in [0.35, 0.45, 0.55] {
        let (_, acc) = tilted_plane(tan_theta, mu);
        let theta: Real = tan_theta.atan();
        let expected = theta.sin() - mu * theta.cos();
        println!("tan θ = {tan_theta}: acceleration {acc:.5}, g (sin θ − μ cos θ) = {expected:.5}");
        assert!(
            (acc / expected - 1.0).abs() < 0.01,
            "tan θ = {tan_theta}: {acc} vs {expected}"
        );
    }
}

#[test]
fn a_stiff_compaction_does_not_blow_up() {
    let params = MdParams {
        stiffness_ratio: 1e5,
        ..MdParams::default()
    };
    let mut run = md_compaction(300, Family::Disk, 0.0, 11, params, 1.0, 0.0);
    let area0 = run.world.frame_area();
    let mut worst: Real = 0.0;
    for _ in 0..20_000 {
        let rep = run.step();
        assert!(!rep.non_finite, "step {}", rep.step);
        worst = worst.max(rep.max_overlap);
    }
    let rho = |w: &World| w.bodies.shape.iter().map(|s| s.area()).sum::<Real>() / w.frame_area();
    println!(
        "kn/p0 = 1e5, 20000 steps: max overlap {worst:.3e} <d>, area {area0:.2} -> {:.2}, ρ = {:.4}, \
         rebuilds {}, contacts {}, kinetic energy {:.3e}",
        run.world.frame_area(),
        rho(&run.world),
        run.solver.rebuilds(),
        run.contacts.len(),
        kinetic_energy(&run.world)
    );
    // Static overlaps are of order p0 / kn = 1e-5 <d>; the walls' impacts make dynamic
    // peaks of ~1e-3 <d>, bounded well below the skin (0.05 <d>).
    assert!(worst < 1e-2, "{worst}");
    assert!(run.world.frame_area() < area0);
}

/// A trimer at η = 0 is a disk (its three lobes coincide). Given as three coincident
/// circles, every contact came out as nine identical points, nine times the stiffness
/// the time step was chosen for, and an MD compaction of such trimers blew up within
/// 10 000 steps (ρ 0.72 → 6e-5). It must touch as a disk and compact like one.
#[test]
fn trimers_at_eta_zero_touch_as_disks_and_compact_without_blowing_up() {
    let s = Shape::new(Family::Trimer, 0.0, 0.5).unwrap();
    assert!(
        matches!(s.geometry(), Geometry::Disk { .. }),
        "{:?}",
        s.geometry()
    );
    let mut run = md_compaction(40, Family::Trimer, 0.0, 1, MdParams::default(), 1.0, 0.0);
    let area0 = run.world.frame_area();
    let mut worst: Real = 0.0;
    for _ in 0..15_000 {
        let rep = run.step();
        assert!(!rep.non_finite, "step {}", rep.step);
        worst = worst.max(rep.max_overlap);
    }
    // Every pair touches at one point at most.
    let mut pairs: Vec<(u32, u32)> = run.contacts.points.iter().map(|p| (p.a, p.b)).collect();
    let n = pairs.len();
    pairs.dedup();
    assert_eq!(pairs.len(), n, "a pair with several points");
    assert!(worst < 1e-2, "largest overlap {worst}");
    assert!(run.world.frame_area() < area0, "the packing expanded");
}

/// Determinism contract: same seed, same build ⇒ the same bits, whatever the thread
/// count. N = 700 spans three chunks of the force pass, so contacts cross from one chunk
/// into the next, and the steps take the parallel path whatever their work (a step this
/// small would otherwise run on one thread: `set_parallel_min_work`).
#[test]
fn runs_are_bit_identical_across_runs_and_thread_counts() {
    set_parallel_min_work(0);
    for (family, eta) in [(Family::Trimer, 0.3), (Family::Disk, 0.0)] {
        let run_with = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let mut run = md_compaction(700, family, eta, 5, MdParams::default(), 1.0, 0.5);
                for _ in 0..1500 {
                    run.step();
                }
                (run.world, run.contacts)
            })
        };
        let (w1, c1) = run_with(1);
        let (w1b, c1b) = run_with(1);
        let (w2, c2) = run_with(2);
        assert!(!c1.is_empty());
        assert!(c1.state.iter().any(|s| s.tangent_spring != 0.0));
        assert!(w1 == w1b && c1 == c1b, "{family:?}: two runs differ");
        assert!(w1 == w2 && c1 == c2, "{family:?}: 1 and 2 threads differ");
    }
}

#[test]
fn frictionless_disks_never_spin_and_undeclared_effects_do_not_run() {
    let mut run = md_compaction(100, Family::Disk, 0.0, 3, MdParams::default(), 1.0, 0.0);
    for _ in 0..500 {
        let rep = run.step();
        assert!(rep.effects.names() == vec!["wall-drives"]);
    }
    assert!(run.world.bodies.spin.iter().all(|&w| w == 0.0));
    assert!(
        run.contacts
            .state
            .iter()
            .all(|s| s.tangent_spring == 0.0 && s.tangent_impulse == 0.0)
    );
}

/// Issue 5: the Verlet list must not miss a contact that closes within the skin, and
/// must not change a result. A frictional compaction from the loose deposit (grains
/// and walls moving fast) is run twice: with the default skin and its rebuild schedule,
/// and with a six times larger skin rebuilt at every step, i.e. a full detection every
/// step testing far more pairs. Every step, the contact set must be exactly the full
/// detection's at the positions the step started from, and the two runs must stay bit
/// for bit identical (points, springs, positions, velocities, walls).
#[test]
fn the_neighbour_list_misses_no_contact_and_does_not_change_the_trajectory() {
    for (family, eta) in [(Family::Disk, 0.0), (Family::Trimer, 0.3)] {
        // Little damping, so that the stirred grains keep moving; kn/p0 = 1e4 so that
        // 3 000 steps cover enough time for springs to load.
        let listed = MdParams {
            damping_ratio: 0.05,
            stiffness_ratio: 1e4,
            ..MdParams::default()
        };
        let full = MdParams {
            skin_ratio: 0.3,
            ..listed
        };
        let mut a = md_compaction(150, family, eta, 7, listed, 1.0, 0.5);
        let mut b = md_compaction(150, family, eta, 7, full, 1.0, 0.5);
        // Stir: random velocities and spins moving a grain by up to 5 % of the skin
        // per step, so that pairs close fast and the list really has to be right.
        let speed = 0.05 * a.solver.skin() / a.solver.dt();
        let hash = |k: usize| ((k as Real * 12.9898).sin() * 43758.5453).fract();
        for run in [&mut a, &mut b] {
            let bodies = &mut run.world.bodies;
            for i in 0..bodies.len() {
                bodies.velocity[i] = speed * Vec2::new(hash(3 * i), hash(3 * i + 1));
                bodies.spin[i] = 2.0 * speed * hash(3 * i + 2);
            }
        }
        let mut reference = ContactSet::default();
        let mut detector = Detector::new();
        let mut touched = 0;
        for step in 0..3000 {
            let before = a.world.clone();
            a.step();
            b.solver.invalidate();
            b.step();
            detector.detect(&before, 0.0, &mut reference);
            assert_eq!(
                a.contacts.points, reference.points,
                "{family:?}: step {step}: the contact set is not the full detection's"
            );
            assert!(
                a.contacts == b.contacts && a.world == b.world,
                "{family:?}: step {step}: the listed run departs from the full detection"
            );
            touched = touched.max(a.contacts.len());
        }
        println!(
            "{family:?}: 3000 steps, {} list rebuilds (vs 3000), up to {touched} contact points",
            a.solver.rebuilds()
        );
        assert!(a.solver.rebuilds() < 1000 && touched > 50);
        assert!(a.contacts.state.iter().any(|s| s.tangent_spring != 0.0));
    }
}

/// State apart from workspace: a run resumed from its world and contact set alone (a
/// new solver, hence a new neighbour list and rebuild schedule) continues bit for bit,
/// on one thread and on two.
#[test]
fn a_resumed_run_is_bit_identical_to_an_uninterrupted_one() {
    // Every step on the parallel path on two threads (see above).
    set_parallel_min_work(0);
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            for (family, eta) in [(Family::Disk, 0.0), (Family::Trimer, 0.3)] {
                let params = MdParams::default();
                let mut run = md_compaction(300, family, eta, 9, params, 1.0, 0.5);
                for _ in 0..700 {
                    run.step();
                }
                let mut resumed = MdRun::new(run.world.clone(), params, 1.0, run.effects);
                resumed.contacts = run.contacts.clone();
                for _ in 0..700 {
                    run.step();
                    resumed.step();
                }
                assert!(!run.contacts.is_empty());
                assert!(
                    run.world == resumed.world && run.contacts == resumed.contacts,
                    "{family:?}, {threads} threads: the resumed run differs"
                );
            }
        });
    }
}

/// Regression guard on the rebuild rule (`2 × max displacement < skin`): pairs of disks
/// fly head-on at each other from gaps just above the skin, each disk moving s/7 per
/// step; the list must be rebuilt before any of them can touch unseen. A rule half as
/// strict (a single displacement < skin) misses some of these first contacts.
#[test]
fn head_on_pairs_are_caught_when_they_close_within_the_skin() {
    let pairs = 30;
    let r = 0.5;
    let mut shapes = Vec::new();
    let mut centres = Vec::new();
    let skin = MdParams::default().skin_ratio * 2.0 * r;
    for k in 0..pairs {
        let gap = skin * (0.9 + 0.07 * k as Real);
        let y = 2.0 + 2.0 * k as Real;
        shapes.extend([disk(r), disk(r)]);
        centres.extend([Vec2::new(4.0, y), Vec2::new(4.0 + 2.0 * r + gap, y)]);
    }
    let n = centres.len();
    let w = world_of(
        shapes,
        centres,
        vec![0.0; n],
        [0.0, 10.0, 0.0, 2.0 * pairs as Real + 2.0],
    );
    let mut run = MdRun::new(w, MdParams::default(), 1.0, Effects::default());
    assert!((run.solver.skin() - skin).abs() < 1e-12);
    let v = skin / 7.0 / run.solver.dt();
    for k in 0..pairs {
        run.world.bodies.velocity[2 * k] = Vec2::new(v, 0.0);
        run.world.bodies.velocity[2 * k + 1] = Vec2::new(-v, 0.0);
    }
    let mut reference = ContactSet::default();
    let mut detector = Detector::new();
    for step in 0..60 {
        let before = run.world.clone();
        run.step();
        detector.detect(&before, 0.0, &mut reference);
        assert_eq!(
            run.contacts.points.len(),
            reference.points.len(),
            "step {step}: a contact was missed"
        );
        assert_eq!(run.contacts.points, reference.points, "step {step}");
    }
    assert!(run.solver.rebuilds() > 3);
}
