//! Contact dynamics: laws and limits. Here, a body on a tilted plane (sticking below μ,
//! sliding above it), the equilibrium of a column and a pile, the step control and the
//! warm start across a change of time step; in [`isostatic`], the coordination and
//! mechanisms of frictionless packings at rest; in [`numerics`], interpenetration,
//! determinism on any number of threads, and what over-relaxation and the conjugate
//! steps save. The simulation harness and the compaction they share are here.

mod isostatic;
mod numerics;

use grains::contact::{ContactSet, Detector};
use grains::effect::{Damping, Effects, Friction, Gravity};
use grains::math::{Real, Vec2};
use grains::packing::{DEFAULT_RMIN, Packing, default_width, deposit, inscribe, sample_radii};
use grains::shape::{Family, Geometry, Shape};
use grains::solver::StepReport;
use grains::solver::cd::{CdParams, CdSolver};
use grains::world::{Drive, Side, World, is_wall};

struct Sim {
    world: World,
    contacts: ContactSet,
    detector: Detector,
    solver: CdSolver,
    effects: Effects,
}

impl Sim {
    fn new(world: World, params: CdParams, effects: Effects) -> Sim {
        Sim {
            world,
            contacts: ContactSet::default(),
            detector: Detector::new(),
            solver: CdSolver::new(params),
            effects,
        }
    }
    fn step(&mut self) -> StepReport {
        self.solver.step(
            &mut self.world,
            &mut self.contacts,
            &mut self.detector,
            &self.effects,
        )
    }
    fn kinetic_energy(&self) -> Real {
        let b = &self.world.bodies;
        (0..b.len())
            .map(|i| {
                0.5 * b.mass[i] * b.velocity[i].norm_squared()
                    + 0.5 * b.inertia[i] * b.spin[i] * b.spin[i]
            })
            .sum()
    }
    /// Largest overlap of the current configuration, from a fresh detection.
    fn overlap_now(&self) -> Real {
        let mut set = ContactSet::default();
        Detector::new().detect(&self.world, 0.0, &mut set);
        set.points.iter().map(|p| -p.gap).fold(0.0, Real::max)
    }
}

fn one_body_world(shape: Shape, pos: Vec2, angle: Real) -> World {
    let p = Packing {
        shapes: vec![shape],
        centres: vec![pos],
        angles: vec![angle],
        width: 1.0,
        height: 1.0,
    };
    let mut w = grains::sim::world_of(&p, 1.0, 1);
    w.walls[Side::Bottom as usize].coordinate = 0.0;
    w.walls[Side::Left as usize].coordinate = -1e3;
    w.walls[Side::Right as usize].coordinate = 1e3;
    w.walls[Side::Top as usize].coordinate = 1e3;
    w
}

fn disk_packing(n: usize, family: Family, eta: Real, seed: u64) -> World {
    let radii = sample_radii(n, DEFAULT_RMIN, seed).unwrap();
    let dp = deposit(&radii, default_width(&radii)).unwrap();
    let p = inscribe(&dp, family, eta, seed).unwrap();
    grains::sim::world_of(&p, 1.0, seed)
}

// ---------------------------------------------------------------- tilted plane

/// A body resting on the bottom wall (orientation `angle`, centre at `height`) under
/// gravity tilted by α (tan α = `tan_alpha`), friction μ with the wall. Returns the
/// measured and the expected velocity along the plane after time `t`.
fn tilted_plane(shape: Shape, angle: Real, height: Real, mu: Real, tan_alpha: Real) {
    let alpha = tan_alpha.atan();
    let g = 1.0;
    let world = one_body_world(shape.clone(), Vec2::new(0.0, height), angle);
    let effects = Effects {
        gravity: Some(Gravity {
            acceleration: Vec2::new(g * alpha.sin(), -g * alpha.cos()),
        }),
        friction: Some(Friction {
            particle: mu,
            wall: mu,
        }),
        wall_drives: false,
        damping: None,
    };
    let params = CdParams {
        tolerance: 1e-8,
        ..CdParams::default()
    };
    let mut sim = Sim::new(world, params, effects);
    let steps = 500;
    for _ in 0..steps {
        let r = sim.step();
        assert!(!r.non_finite && r.converged, "{r:?}");
        assert!(r.contacts >= 2, "the body must rest on two points: {r:?}");
    }
    let t = sim.world.time;
    let expected = if tan_alpha < mu {
        0.0
    } else {
        g * (alpha.sin() - mu * alpha.cos())
    } * t;
    let b = &sim.world.bodies;
    let v = b.velocity[0];
    assert!(
        (v.x - expected).abs() < 1e-6 * g * t,
        "{:?} tan α = {tan_alpha}, μ = {mu}: v = {}, expected {expected}",
        shape.family(),
        v.x
    );
    assert!(
        v.y.abs() < 1e-9 && b.spin[0].abs() < 1e-9,
        "{v:?} {}",
        b.spin[0]
    );
    assert!((b.position[0].y - height).abs() < 1e-6, "left the floor");
    assert!((b.angle[0] - angle).abs() < 1e-6, "tipped");
}

fn both_sides_of_mu(shape: Shape, angle: Real, height: Real) {
    let mu = 0.3;
    for tan_alpha in [0.0, 0.1, 0.25, 0.29] {
        tilted_plane(shape.clone(), angle, height, mu, tan_alpha);
    }
    for tan_alpha in [0.31, 0.4, 0.45] {
        tilted_plane(shape.clone(), angle, height, mu, tan_alpha);
    }
}

#[test]
fn a_trimer_on_two_lobes_sticks_below_mu_and_slides_above() {
    // η = 0.5: resting on two lobes it does not tip before tan α ≈ 0.58.
    let s = Shape::new(Family::Trimer, 0.5, 1.0).unwrap();
    let Geometry::Trimer {
        lobe_radius,
        lobe_offset,
    } = *s.geometry()
    else {
        unreachable!()
    };
    // Lobes at 90°, 210°, 330°: two of them touch the floor.
    both_sides_of_mu(
        s,
        std::f64::consts::FRAC_PI_2,
        0.5 * lobe_offset + lobe_radius,
    );
}

#[test]

fn a_rounded_rectangle_on_its_flank_sticks_below_mu_and_slides_above() {
    let s = Shape::new(Family::RoundedRectangle, 0.5, 1.0).unwrap();
    both_sides_of_mu(s.clone(), 0.0, s.inradius());
}

#[test]

fn a_truncated_triangle_on_a_long_side_sticks_below_mu_and_slides_above() {
    // At angle 0 the side with outward normal at 270° lies at y = −s R.
    let s = Shape::new(Family::TruncatedTriangle, 0.3, 1.0).unwrap();
    both_sides_of_mu(s.clone(), 0.0, s.inradius());
}

#[test]

fn an_elongated_hexagon_on_a_long_side_sticks_below_mu_and_slides_above() {
    let s = Shape::new(Family::ElongatedHexagon, 0.5, 1.0).unwrap();
    both_sides_of_mu(s.clone(), 0.0, s.inradius());
}

// ---------------------------------------------------------------- equilibrium

#[test]
fn a_column_of_disks_carries_the_weight_above_each_contact() {
    let n = 10;
    let r = 0.5;
    let shape = Shape::new(Family::Disk, 0.0, r).unwrap();
    let p = Packing {
        shapes: vec![shape.clone(); n],
        centres: (0..n)
            .map(|k| Vec2::new(r * 1.001, r + 2.0 * r * k as Real + 1e-4 * k as Real))
            .collect(),
        angles: vec![0.0; n],
        width: 2.0 * r * 1.002,
        height: 2.0 * r * n as Real + 1.0,
    };
    let world = grains::sim::world_of(&p, 1.0, 1);
    let effects = Effects {
        gravity: Some(Gravity {
            acceleration: Vec2::new(0.0, -1.0),
        }),
        ..Effects::default()
    };
    let params = CdParams {
        tolerance: 1e-8,
        ..CdParams::default()
    };
    let mut sim = Sim::new(world, params, effects);
    for _ in 0..400 {
        let rep = sim.step();
        assert!(!rep.non_finite && rep.converged);
    }
    let m = shape.mass(1.0);
    let dt = sim.solver.params.dt;
    let weight = n as Real * m;
    let bottom = sim.world.wall(Side::Bottom).reaction;
    assert!(
        (bottom + weight).abs() < 1e-6 * weight,
        "bottom {bottom}, weight {weight}"
    );
    // The contact between disk k and k+1 carries the weight of the n − 1 − k disks above.
    for (c, st) in sim.contacts.points.iter().zip(&sim.contacts.state) {
        let f = st.normal_impulse / dt;
        let expected = if is_wall(c.b) {
            if c.b == Side::Bottom.id() {
                weight
            } else {
                0.0
            }
        } else {
            (n - 1 - c.a as usize) as Real * m
        };
        assert!(
            (f - expected).abs() < 1e-6 * weight,
            "{}–{}: {f} vs {expected}",
            c.a,
            c.b
        );
    }
}

/// Two disks meeting head on at relative speed 10 ⟨d⟩/t0, 0.01 apart, with dt = 1e-2:
/// the explicit half step alone would drive them 0.04 ⟨d⟩ into each other before the
/// solve. With the step control (`overlap_budget`) the steps shrink to
/// `budget / ((1 − θ) u)` while they approach and the overlap stays within the budget;
/// once they have met (restitution 0) the steps are back to dt. Measured: 3.6e-2 without
/// the control, 2.5e-4 with it (11 steps shortened).
#[test]
fn the_step_control_holds_a_fast_collision_within_the_overlap_budget() {
    let shape = Shape::new(Family::Disk, 0.0, 0.5).unwrap();
    let p = Packing {
        shapes: vec![shape; 2],
        centres: vec![Vec2::new(5.0, 5.0), Vec2::new(6.01, 5.0)],
        angles: vec![0.0; 2],
        width: 11.0,
        height: 10.0,
    };
    let run = |budget: Option<Real>| {
        let mut world = grains::sim::world_of(&p, 1.0, 1);
        world.bodies.velocity[0] = Vec2::new(5.0, 0.0);
        world.bodies.velocity[1] = Vec2::new(-5.0, 0.0);
        let params = CdParams {
            dt: 1e-2,
            overlap_budget: budget,
            ..CdParams::default()
        };
        let mut sim = Sim::new(world, params, Effects::default());
        let (mut overlap, mut shortened, mut last): (Real, usize, StepReport) =
            (0.0, 0, StepReport::default());
        while sim.world.time < 0.1 {
            last = sim.step();
            overlap = overlap.max(last.max_overlap);
            shortened += usize::from(last.dt < 1e-2);
        }
        let v = sim.world.bodies.velocity.clone();
        (overlap, shortened, last, v)
    };
    let budget = 5e-4;
    let (free, none_shortened, _, _) = run(None);
    let (held, shortened, last, v) = run(Some(budget));
    eprintln!(
        "overlap {free:.2e} without the step control, {held:.2e} with ({shortened} steps shortened)"
    );
    assert_eq!(none_shortened, 0);
    assert!(free > 10.0 * budget, "{free}");
    assert!(held <= budget, "{held}");
    assert!(shortened > 0);
    // Momentum is conserved; afterwards the disks part only as fast as the overlap
    // correction removes the overlap left (at most β × budget / dt, β = 0.2), at full
    // steps.
    let beta = CdParams::default().overlap_correction;
    assert!((v[0] + v[1]).norm() < 1e-9, "{v:?}");
    assert!((v[0] - v[1]).norm() <= beta * budget / 1e-2, "{v:?}");
    assert_eq!(last.dt, 1e-2);
}

/// After a change of time step the stored impulses (force × old dt) are scaled to the
/// new step before they warm-start it, so a column at rest stays converged: measured
/// at tolerance 1e-8, 7 sweeps with the scaled warm start, 596 with the unscaled one
/// (a fresh solver handed the contact set, which cannot know the step its impulses
/// were computed with: impulses twice too large).
#[test]
fn a_time_step_change_scales_the_warm_start() {
    let n = 10;
    let r = 0.5;
    let shape = Shape::new(Family::Disk, 0.0, r).unwrap();
    let p = Packing {
        shapes: vec![shape; n],
        centres: (0..n)
            .map(|k| Vec2::new(r * 1.001, r + 2.0 * r * k as Real))
            .collect(),
        angles: vec![0.0; n],
        width: 2.0 * r * 1.002,
        height: 2.0 * r * n as Real + 1.0,
    };
    let effects = Effects {
        gravity: Some(Gravity {
            acceleration: Vec2::new(0.0, -1.0),
        }),
        ..Effects::default()
    };
    let params = CdParams {
        tolerance: 1e-8,
        ..CdParams::default()
    };
    let mut sim = Sim::new(grains::sim::world_of(&p, 1.0, 1), params, effects);
    for _ in 0..200 {
        sim.step();
    }
    let dt = sim.solver.params.dt;
    let mut unscaled = Sim::new(sim.world.clone(), sim.solver.params, effects);
    unscaled.contacts = sim.contacts.clone();
    unscaled.solver.params.dt = dt / 2.0;
    sim.solver.set_time_step(dt / 2.0);
    assert_eq!(sim.solver.params.dt, dt / 2.0);
    let stored: Vec<Real> = sim
        .contacts
        .state
        .iter()
        .map(|s| s.normal_impulse)
        .collect();
    sim.detector
        .detect(&sim.world, sim.solver.params.alert, &mut sim.contacts);
    sim.solver.prepare(&sim.world, &sim.contacts, &sim.effects);
    let mut warm = Vec::new();
    sim.solver.impulses(&mut warm);
    for (w, s) in warm.iter().zip(&stored) {
        assert_eq!(w.0, 0.5 * s);
    }
    let out = sim.solver.solve();
    sim.solver
        .finish(&mut sim.world, &mut sim.contacts, out, &sim.effects);
    let scaled = out.iterations;
    let not_scaled = unscaled.step().iterations;
    eprintln!("sweeps after halving dt: {scaled} with the scaled warm start, {not_scaled} without");
    assert!(
        scaled <= 10 && not_scaled > 10 * scaled,
        "{scaled} vs {not_scaled}"
    );
    // Once: the next step starts from impulses of the new step.
    assert!(sim.step().iterations <= 10);
}

#[test]
fn a_frictional_pile_settles_and_the_walls_carry_its_weight() {
    let world = disk_packing(150, Family::Disk, 0.0, 11);
    let weight: Real = world.bodies.mass.iter().sum();
    let effects = Effects {
        gravity: Some(Gravity {
            acceleration: Vec2::new(0.0, -1.0),
        }),
        // Frictionless walls (the benchmark's): with wall friction the side walls
        // would carry part of the weight by friction (Janssen), which `Wall::reaction`
        // (the force along the wall's axis) does not include.
        friction: Some(Friction {
            particle: 0.5,
            wall: 0.0,
        }),
        ..Effects::default()
    };
    let beta: Real = std::env::var("BETA")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0.2);
    let tol: Real = std::env::var("TOL")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1.666e-4);
    let params = CdParams {
        overlap_correction: beta,
        tolerance: tol,
        ..CdParams::default()
    };
    let mut sim = Sim::new(world, params, effects);
    let mut last = StepReport::default();
    for _ in 0..2000 {
        last = sim.step();
        assert!(!last.non_finite);
    }
    let ke = sim.kinetic_energy();
    let w = &sim.world;
    let (bottom, left, right, top) = (
        w.wall(Side::Bottom).reaction,
        w.wall(Side::Left).reaction,
        w.wall(Side::Right).reaction,
        w.wall(Side::Top).reaction,
    );
    eprintln!(
        "pile: KE {ke:.3e}, bottom {bottom:.6} (weight {weight:.6}), left {left:.3e}, right {right:.3e}, top {top:.1e}, last {last:?}"
    );
    assert!(ke < 1e-8 * weight, "not at rest: KE {ke}");
    assert!(
        (bottom + weight).abs() < 1e-4 * weight,
        "bottom {bottom} vs weight {weight}"
    );
    assert!((left + right).abs() < 1e-4 * weight, "sides {left} {right}");
    assert_eq!(top, 0.0);
}

// ---------------------------------------------------------------- compaction

/// Time step of the compaction, when no contact approaches fast.
const DT_COMPACTION: Real = 1e-2;
/// Largest overlap a contact may gain before the solver sees it (length, ⟨d⟩ = 1).
const OVERLAP_BUDGET: Real = 5e-4;

/// Compacts a packing by pressure p0 = 1 on the top and right walls (bottom and left
/// fixed), without gravity or friction, until it is at rest: first at the default
/// tolerance (cheap sweeps, warm started) until the kinetic energy per unit mass is
/// below 1e-9 and the walls' speeds below 1e-5, then at `tolerance` until they are below
/// 1e-15 and 1e-6. Returns the simulation, the
/// steps and the largest overlap met.
///
/// Time step: `DT_COMPACTION` = 1e-2 under the solver's step control
/// (`CdParams::overlap_budget` = `OVERLAP_BUDGET` = 5e-4 ⟨d⟩, half the 1e-3 bound the
/// tests assert): while contacts approach fast the steps shrink so that no point gains
/// more than the budget in the explicit half step `(1 − θ) dt u`, which the solve
/// cannot undo (see the solver docs). Without it, at a fixed dt = 1e-2, the largest
/// overlap reached 2.4e-3 (C, damping rate 5), 7.2e-3 (C, rate 1) and 1.06e-3 (B).
fn compact(
    world: World,
    damping_rate: Real,
    tolerance: Real,
    max_steps: usize,
) -> (Sim, usize, Real) {
    let mut world = world;
    world.walls[Side::Top as usize].drive = Drive::Pressure(1.0);
    world.walls[Side::Right as usize].drive = Drive::Pressure(1.0);
    // Viscous damping (a declared effect, `damping_rate` per inertial time) only speeds
    // up the settling: the end state is a static equilibrium, where damping does no work.
    let effects = Effects {
        wall_drives: true,
        damping: Some(Damping { rate: damping_rate }),
        ..Effects::default()
    };
    let params = CdParams {
        dt: DT_COMPACTION,
        overlap_budget: Some(OVERLAP_BUDGET),
        ..CdParams::default()
    };
    let mut sim = Sim::new(world, params, effects);
    let mut max_overlap: Real = 0.0;
    let mut steps = 0;
    let mut iterations = 0u64;
    let mass: Real = sim.world.bodies.mass.iter().sum();
    let mut tight = false;
    let (mut shortened, mut last_shortened) = (0usize, 0.0);
    while steps < max_steps {
        let r = sim.step();
        if r.dt < DT_COMPACTION {
            shortened += 1;
            last_shortened = sim.world.time;
        }
        assert!(!r.non_finite);
        max_overlap = max_overlap.max(r.max_overlap);
        iterations += r.iterations as u64;
        steps += 1;
        let ke = sim.kinetic_energy() / mass;
        let wv =
            sim.world.wall(Side::Top).velocity.abs() + sim.world.wall(Side::Right).velocity.abs();
        if steps % 2000 == 0 {
            eprintln!(
                "step {steps}: ke/m {ke:.3e}, walls {wv:.3e}, {:.1} sweeps/step, last {} sweeps, ε {:.1e}",
                iterations as Real / steps as Real,
                r.iterations,
                r.residual
            );
        }
        if !tight && ke < 1e-9 && wv < 1e-5 {
            tight = true;
            sim.solver.params.tolerance = tolerance;
            eprintln!("step {steps}: tolerance {tolerance:.0e}");
        }
        if tight && ke < 1e-15 && wv < 1e-6 && r.converged {
            break;
        }
    }
    eprintln!(
        "compaction: {steps} steps to t = {:.1} ({shortened} shortened, the last at t = {last_shortened:.1}), {:.1} sweeps/step, max overlap {max_overlap:.2e}",
        sim.world.time,
        iterations as Real / steps as Real
    );
    (sim, steps, max_overlap)
}
