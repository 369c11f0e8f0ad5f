//! The hard cases: configurations where contact codes are known to go wrong, each a
//! test of seconds whose doc line names the failure it guards against.
//!
//! Every step of every case goes through one guard ([`Rig::step`] or [`guard`]) that
//! asserts the same five things and says, when one breaks, what broke and at which
//! step: no non-finite value; no particle centre outside the box; interpenetration
//! under the case's bound; kinetic energy under the case's bound; and convergence
//! reported honestly (a CD step that says it converged reached its tolerance, one that
//! says it did not used every sweep it was allowed). The cases then assert what their
//! configuration is about (a contact kept, a rest held, an energy budget met).

use grains::contact::{ContactForce, ContactKind, ContactSet, Detector};
use grains::effect::{Damping, Effects, FreeMotion, Friction, Gravity};
use grains::math::{PI, Real, Vec2, rotate};
use grains::measure::kinetic_energy;
use grains::packing::{deposit, inscribe, sample_radii};
use grains::shape::{Family, Geometry, Shape};
use grains::solver::cd::CdParams;
use grains::solver::md::{MdParams, MdSolver};
use grains::solver::{self, Integrator, Knob, Method, StepReport};
use grains::world::{Drive, Side, World, is_wall};

// ------------------------------------------------------------------ the rig

/// What every step is held to.
#[derive(Clone, Copy, Debug)]
struct Bounds {
    /// Largest interpenetration after any step (length).
    overlap: Real,
    /// Largest kinetic energy (energy).
    energy: Real,
}

/// The bounds of a few grains settling at rest under their weight: overlaps within the
/// 1e-3 ⟨d⟩ budget, kinetic energy far below the fall's.
const NEAR_REST: Bounds = Bounds {
    overlap: 1e-3,
    energy: 1e-2,
};

/// A world, its contacts and a method, stepped through the library's one step.
struct Rig {
    world: World,
    contacts: ContactSet,
    detector: Detector,
    solver: Box<dyn Integrator>,
    motion: FreeMotion,
    effects: Effects,
    method: Method,
    bounds: Bounds,
    name: String,
    forces: Vec<ContactForce>,
}

impl Rig {
    fn new(name: &str, world: World, method: Method, effects: Effects, bounds: Bounds) -> Rig {
        let solver = solver::build(&method, &world, 1.0).expect("method accepted");
        Rig {
            world,
            contacts: ContactSet::default(),
            detector: Detector::new(),
            solver,
            motion: FreeMotion::default(),
            effects,
            method,
            bounds,
            name: name.to_string(),
            forces: Vec::new(),
        }
    }

    /// One step, held to the guard.
    fn step(&mut self) -> StepReport {
        let r = solver::step(
            self.solver.as_mut(),
            &mut self.world,
            &mut self.contacts,
            &mut self.detector,
            &self.effects,
            &mut self.motion,
        );
        let method = match self.method {
            Method::Cd(_) => {
                let tol = self.solver.knob(Knob::Tolerance).unwrap_or(0.0);
                Method::Cd(CdParams {
                    tolerance: tol,
                    ..cd_of(&self.method)
                })
            }
            m => m,
        };
        guard(&self.name, &self.world, &r, &method, self.bounds);
        r
    }

    fn run(&mut self, steps: usize) -> StepReport {
        let mut last = StepReport::default();
        for _ in 0..steps {
            last = self.step();
        }
        last
    }

    /// Steps that cover `time` (t0) at the method's time step.
    fn steps_for(&self, time: Real) -> usize {
        (time / self.solver.time_step()).ceil() as usize
    }

    fn run_for(&mut self, time: Real) -> StepReport {
        let steps = self.steps_for(time);
        self.run(steps)
    }

    fn energy(&self) -> Real {
        kinetic_energy(&self.world)
    }

    fn forces(&mut self) -> Vec<ContactForce> {
        self.solver.contact_forces(&self.contacts, &mut self.forces);
        self.forces.clone()
    }

    /// Indices of the contact points between bodies `a` and `b`.
    fn points_between(&self, a: u32, b: u32) -> Vec<usize> {
        (0..self.contacts.points.len())
            .filter(|&i| {
                let p = &self.contacts.points[i];
                (p.a == a && p.b == b) || (p.a == b && p.b == a)
            })
            .collect()
    }

    /// Indices of the points with a positive normal force.
    fn loaded(&mut self, points: &[usize]) -> Vec<usize> {
        let f = self.forces();
        points
            .iter()
            .copied()
            .filter(|&i| f[i].normal > 0.0)
            .collect()
    }
}

fn cd_of(m: &Method) -> CdParams {
    match m {
        Method::Cd(p) => *p,
        Method::Md(_) => CdParams::default(),
    }
}

/// The five checks of every step; panics naming the case, the step and what broke.
fn guard(name: &str, w: &World, r: &StepReport, method: &Method, bounds: Bounds) {
    let at = format!("{name}, step {}", w.step);
    assert!(!r.non_finite, "{at}: the step reported non-finite values");
    let b = &w.bodies;
    let (l, rt) = (
        w.wall(Side::Left).coordinate,
        w.wall(Side::Right).coordinate,
    );
    let (bt, tp) = (
        w.wall(Side::Bottom).coordinate,
        w.wall(Side::Top).coordinate,
    );
    for i in 0..b.len() {
        let (p, v) = (b.position[i], b.velocity[i]);
        assert!(
            p.x.is_finite() && p.y.is_finite() && v.x.is_finite() && v.y.is_finite(),
            "{at}: body {i} has a non-finite position {p:?} or velocity {v:?}"
        );
        assert!(
            b.angle[i].is_finite() && b.spin[i].is_finite(),
            "{at}: body {i} has a non-finite angle or spin"
        );
        assert!(
            p.x >= l && p.x <= rt && p.y >= bt && p.y <= tp,
            "{at}: body {i} at ({:.4}, {:.4}) left the box [{l:.4}, {rt:.4}] × [{bt:.4}, {tp:.4}]",
            p.x,
            p.y
        );
    }
    assert!(
        r.max_overlap <= bounds.overlap,
        "{at}: interpenetration {:.3e} exceeds the case's bound {:.1e}",
        r.max_overlap,
        bounds.overlap
    );
    let e = kinetic_energy(w);
    assert!(
        e.is_finite() && e <= bounds.energy,
        "{at}: kinetic energy {e:.3e} exceeds the case's bound {:.1e}",
        bounds.energy
    );
    if let Method::Cd(p) = method {
        if r.converged {
            assert!(
                r.residual <= p.tolerance,
                "{at}: reported converged with norm {:.2e} above the tolerance {:.2e}",
                r.residual,
                p.tolerance
            );
        } else {
            assert!(
                r.iterations >= p.max_iterations,
                "{at}: reported unconverged after {} of its {} sweeps",
                r.iterations,
                p.max_iterations
            );
        }
    }
}

/// A world of the given bodies in walls `[left, right] × [bottom, top]`, density 1,
/// at rest, walls fixed.
fn world_of(bodies: &[(Shape, Vec2, Real)], frame: [Real; 4]) -> World {
    super::common::world_in(bodies, frame, 1)
}

fn cd(dt: Real) -> Method {
    Method::Cd(CdParams {
        dt,
        ..CdParams::default()
    })
}

fn md() -> Method {
    Method::Md(MdParams::default())
}

fn gravity(g: Vec2, mu: Real, wall_mu: Real) -> Effects {
    Effects {
        gravity: Some(Gravity { acceleration: g }),
        friction: Some(Friction {
            particle: mu,
            wall: wall_mu,
        }),
        ..Effects::default()
    }
}

fn shape(f: Family, eta: Real, r: Real) -> Shape {
    Shape::new(f, eta, r).expect("valid shape")
}

/// (lobe radius, lobe offset) of a trimer.
fn lobes(s: &Shape) -> (Real, Real) {
    match *s.geometry() {
        Geometry::Trimer {
            lobe_radius,
            lobe_offset,
        } => (lobe_radius, lobe_offset),
        _ => panic!("not a trimer"),
    }
}

fn polar(r: Real, deg: Real) -> Vec2 {
    Vec2::new(r * deg.to_radians().cos(), r * deg.to_radians().sin())
}

fn total_weight(w: &World, g: Real) -> Real {
    w.bodies.mass.iter().sum::<Real>() * g
}

/// A small pile: `n` grains of a family deposited by the packing generator in a box
/// of their width, settled under gravity with damping, then left without it.
fn settled_pile(
    name: &str,
    (n, f, eta): (usize, Family, Real),
    method: Method,
    wall_mu: Real,
    settle: Real,
) -> Rig {
    let radii = sample_radii(n, 0.35, 7).unwrap();
    let dp = deposit(&radii, 4.0).unwrap();
    let p = inscribe(&dp, f, eta, 7).unwrap();
    let mut w = grains::sim::world_of(&p, 1.0, 7);
    w.walls[Side::Top as usize].coordinate += 5.0;
    let mut effects = gravity(Vec2::new(0.0, -1.0), 0.5, wall_mu);
    effects.damping = Some(Damping { rate: 2.0 });
    let weight = total_weight(&w, 1.0);
    let bounds = Bounds {
        overlap: 5e-3,
        energy: weight * 2.0,
    };
    let mut rig = Rig::new(name, w, method, effects, bounds);
    rig.run_for(settle);
    rig.effects.damping = None;
    rig
}

// ------------------------------------------------------------------ 1 interlocked trimers

/// Hard case 1 guards against a trimer pair losing one of its lobe contacts (two lobes of one
/// cradling a lobe of the other, or three lobe pairs at once): every one is a point.
#[test]
fn interlocked_trimers_keep_every_lobe_contact() {
    let big = shape(Family::Trimer, 0.5, 1.0);
    let small = shape(Family::Trimer, 0.5, 0.8);
    let (a, d) = lobes(&big);
    let (a2, d2) = lobes(&small);
    // A held by the floor and two walls, lobes at 30°, 150°, 270°; B's lobe at 270°
    // in A's upper notch, touching A's lobes at 30° and 150°.
    let side = d * (PI / 6.0).cos() + a;
    let notch = d / 2.0 + ((a + a2).powi(2) - 0.75 * d * d).sqrt();
    let w = world_of(
        &[
            (big.clone(), Vec2::zeros(), PI / 6.0),
            (small, Vec2::new(0.0, notch + d2 + 1e-7), PI / 6.0),
        ],
        [-side, side, -(d + a), 10.0],
    );
    let weight_b = w.bodies.mass[1];
    for method in [cd(2e-3), md()] {
        let name = format!("trimer in a notch ({})", method.name());
        let bounds = NEAR_REST;
        let mut rig = Rig::new(
            &name,
            w.clone(),
            method,
            gravity(Vec2::new(0.0, -1.0), 0.5, 0.0),
            bounds,
        );
        rig.run_for(2.0);
        for _ in 0..1500 {
            rig.step();
            let pair = rig.points_between(0, 1);
            assert_eq!(pair.len(), 2, "{name}, step {}: {pair:?}", rig.world.step);
            assert_eq!(rig.loaded(&pair).len(), 2, "{name}: both lobes carry B");
        }
        let f = rig.forces();
        let lift: Real = rig
            .points_between(0, 1)
            .iter()
            .map(|&i| {
                let p = &rig.contacts.points[i];
                // The force on b is `normal` along n and `tangent` along perp(n).
                let sign = if p.b == 1 { 1.0 } else { -1.0 };
                sign * (f[i].normal * p.normal.y + f[i].tangent * p.normal.x)
            })
            .sum();
        assert!(
            (lift - weight_b).abs() < 1e-3 * weight_b,
            "{name}: A's lobes carry B's weight {weight_b:.5}, not {lift:.5}"
        );
        let moved = (rig.world.bodies.position[1] - w.bodies.position[1]).norm();
        assert!(moved < 1e-3, "{name}: B moved {moved:.2e} out of the notch");
    }

    // Three lobe pairs at once: B's lobe in A's notch touches A's lobes at 30° and
    // 150°, and B's next lobe touches A's lobe at 30° too (both B's lobes at 2a from
    // it, a chord √3 d apart).
    let p1 = Vec2::new(0.0, d / 2.0 + (4.0 * a * a - 0.75 * d * d).sqrt());
    let c30 = polar(d, 30.0);
    let v = p1 - c30;
    let turn = 2.0 * (3f64.sqrt() * d / (4.0 * a)).asin();
    let p2 = c30 + rotate(v, -turn);
    let mid = 0.5 * (p1 + p2);
    let chord = p2 - p1;
    let up = Vec2::new(-chord.y, chord.x).normalize();
    let up = if up.y > 0.0 { up } else { -up };
    let centre = mid + up * (d / 2.0);
    let to1 = p1 - centre;
    let w = world_of(
        &[
            (big.clone(), Vec2::zeros(), PI / 6.0),
            (big, centre, to1.y.atan2(to1.x)),
        ],
        [-10.0, 10.0, -10.0, 10.0],
    );
    let mut rig = Rig::new(
        "three lobe pairs",
        w,
        cd(2e-3),
        Effects::default(),
        Bounds {
            overlap: 1e-9,
            energy: 1e-12,
        },
    );
    for _ in 0..200 {
        rig.step();
        let pair = rig.points_between(0, 1);
        assert_eq!(pair.len(), 3, "three lobe pairs, step {}", rig.world.step);
        for &i in &pair {
            assert!(rig.contacts.points[i].gap.abs() < 1e-9);
        }
        assert_eq!(ContactKind::classify(pair.len(), true), ContactKind::Triple);
    }
}

// ------------------------------------------------------------------ 2 column and pile

/// Hard case 2 guards against contacts or forces that drift or flicker in a packing at rest:
/// a column of trimers in a channel and a pile hold their contacts and their weight.
#[test]
fn a_column_and_a_pile_of_trimers_stay_at_rest_for_1000_steps() {
    let s = shape(Family::Trimer, 0.5, 1.0);
    let (a, d) = lobes(&s);
    // Each trimer's top lobe sits in the notch of the one above it.
    let rise = 1.5 * d + (4.0 * a * a - 0.75 * d * d).sqrt();
    let side = d * (PI / 6.0).cos() + a;
    let bodies: Vec<_> = (0..4)
        .map(|k| {
            (
                s.clone(),
                Vec2::new(0.0, a + d / 2.0 + k as Real * (rise + 1e-7)),
                PI / 2.0,
            )
        })
        .collect();
    let column = world_of(&bodies, [-side - 1e-9, side + 1e-9, 0.0, 20.0]);
    let weight = total_weight(&column, 1.0);
    let bounds = NEAR_REST;
    let mut rigs = vec![
        Rig::new(
            "column of trimers (cd)",
            column.clone(),
            cd(2e-3),
            gravity(Vec2::new(0.0, -1.0), 0.5, 0.0),
            bounds,
        ),
        Rig::new(
            "column of trimers (md)",
            column,
            md(),
            gravity(Vec2::new(0.0, -1.0), 0.5, 0.0),
            bounds,
        ),
        // Frictionless walls: the floor alone carries the weight.
        settled_pile(
            "pile of trimers (cd)",
            (24, Family::Trimer, 0.5),
            cd(2e-3),
            0.0,
            40.0,
        ),
    ];
    for rig in &mut rigs {
        rig.run_for(2.0);
        let weight = total_weight(&rig.world, 1.0);
        let start_count = rig.contacts.points.len();
        let start: Real = rig.forces().iter().map(|f| f.normal).sum();
        for _ in 0..1000 {
            rig.step();
            assert_eq!(
                rig.contacts.points.len(),
                start_count,
                "{}, step {}: the contact count changed at rest",
                rig.name,
                rig.world.step
            );
        }
        let end: Real = rig.forces().iter().map(|f| f.normal).sum();
        assert!(
            (end - start).abs() < 1e-2 * start,
            "{}: the total normal force drifted from {start:.5} to {end:.5}",
            rig.name
        );
        let floor = -rig.world.wall(Side::Bottom).reaction;
        assert!(
            (floor - weight).abs() < 1e-2 * weight,
            "{}: the floor carries {floor:.5}, the grains weigh {weight:.5}",
            rig.name
        );
    }
    let _ = weight;
}

// ------------------------------------------------------------------ 3 corner

/// Hard case 3 guards against a trimer sinking into, or creeping out of, a wall corner it is
/// pressed into: one constraint per wall, no growing overlap.
#[test]
fn a_trimer_wedged_in_a_wall_corner_holds_with_two_constraints() {
    let s = shape(Family::Trimer, 0.3, 1.0);
    let (a, d) = lobes(&s);
    // Lobes at 180° (against the left wall) and 300° (on the floor).
    let left = -d - a;
    let floor = -d * (PI / 3.0).sin() - a;
    let w = world_of(&[(s, Vec2::zeros(), PI)], [left, 10.0, floor, 10.0]);
    let g = Vec2::new(-1.0, -1.0) / 2f64.sqrt();
    for method in [cd(2e-3), md()] {
        let name = format!("trimer in a corner ({})", method.name());
        let bounds = NEAR_REST;
        let mut rig = Rig::new(&name, w.clone(), method, gravity(g, 0.5, 0.5), bounds);
        rig.run_for(3.0);
        let sunk = rig.run(1).max_overlap;
        let at = rig.world.bodies.position[0];
        for _ in 0..1500 {
            let r = rig.step();
            let walls: Vec<_> = rig
                .contacts
                .points
                .iter()
                .filter(|p| is_wall(p.a) || is_wall(p.b))
                .collect();
            assert_eq!(walls.len(), 2, "{name}: {walls:?}");
            assert!(
                r.max_overlap <= sunk + 1e-7,
                "{name}, step {}: the overlap grew from {sunk:.2e} to {:.2e} (sinking)",
                rig.world.step,
                r.max_overlap
            );
        }
        let moved = (rig.world.bodies.position[0] - at).norm();
        assert!(moved < 1e-5, "{name}: it crept {moved:.2e} in 1 500 steps");
    }
}

// ------------------------------------------------------------------ 4 slender rods

/// Hard case 4 guards against slender rounded-cap rectangles (η = 0.9) losing their flank-to-
/// flank contact or tunnelling when one falls across the other.
#[test]
fn slender_rounded_rectangles_lying_side_to_side_and_crossing_stay_stable() {
    let s = shape(Family::RoundedRectangle, 0.9, 1.0);
    let (half, cap) = match *s.geometry() {
        Geometry::RoundedRectangle {
            half_length,
            cap_radius,
        } => (half_length, cap_radius),
        _ => unreachable!(),
    };
    let stacked = world_of(
        &[
            (s.clone(), Vec2::new(0.0, cap), 0.0),
            (s.clone(), Vec2::new(0.3, 3.0 * cap + 1e-7), 0.0),
        ],
        [-3.0, 3.0, 0.0, 5.0],
    );
    let tilt: Real = 0.3;
    let crossing = world_of(
        &[
            (s.clone(), Vec2::new(0.0, cap), 0.0),
            (
                s,
                Vec2::new(half, 2.0 * cap + half * tilt.sin() + cap + 0.01),
                tilt,
            ),
        ],
        [-3.0, 3.0, 0.0, 5.0],
    );
    for method in [cd(2e-3), md()] {
        let bounds = Bounds {
            overlap: 2e-3,
            energy: 1.0,
        };
        let name = format!("rods side to side ({})", method.name());
        let mut rig = Rig::new(
            &name,
            stacked.clone(),
            method,
            gravity(Vec2::new(0.0, -1.0), 0.5, 0.5),
            bounds,
        );
        rig.run_for(2.0);
        for _ in 0..1000 {
            rig.step();
            let pair = rig.points_between(0, 1);
            assert_eq!(pair.len(), 2, "{name}, step {}: {pair:?}", rig.world.step);
        }
        let name = format!("rod falling across a rod ({})", method.name());
        let mut rig = Rig::new(
            &name,
            crossing.clone(),
            method,
            gravity(Vec2::new(0.0, -1.0), 0.5, 0.5),
            bounds,
        );
        rig.run_for(10.0);
        let e = rig.energy();
        assert!(
            e < 1e-4,
            "{name}: still moving after the fall, Ek = {e:.2e}"
        );
        assert!(
            rig.world.bodies.position[1].y > cap,
            "{name}: the falling rod went through the other"
        );
    }
}

// ------------------------------------------------------------------ 5 sharp corners

/// Hard case 5 guards against small disks tunnelling into sharp-cornered or slender polygons
/// (a hexagon, a triangle with 60° corners, a slender hexagon) when thrown at them.
#[test]
fn small_disks_thrown_at_sharp_polygons_do_not_tunnel() {
    let eta0 = 1.0 - 3f64.sqrt() / 2.0;
    for (f, eta) in [
        (Family::TruncatedTriangle, eta0),
        (Family::TruncatedTriangle, 0.5),
        (Family::ElongatedHexagon, 0.9),
    ] {
        let big = shape(f, eta, 1.0);
        let Geometry::Polygon(poly) = *big.geometry() else {
            unreachable!()
        };
        let small = shape(Family::Disk, 0.0, 0.05);
        let mut bodies = vec![(big.clone(), Vec2::zeros(), 0.0)];
        for v in poly.vertices() {
            // Aimed at the corner and at the middle of the next side.
            bodies.push((small.clone(), *v * 1.6, 0.0));
        }
        let mut w = world_of(&bodies, [-3.0, 3.0, -3.0, 3.0]);
        let speed = 5.0;
        for i in 1..w.bodies.len() {
            let p = w.bodies.position[i];
            w.bodies.velocity[i] = -p.normalize() * speed;
        }
        for method in [cd(2e-3), md()] {
            let name = format!("disks at {}({eta:.3}) ({})", f.letter(), method.name());
            let bounds = Bounds {
                overlap: 0.025,
                energy: 1.0,
            };
            let mut rig = Rig::new(&name, w.clone(), method, Effects::default(), bounds);
            for _ in 0..rig.steps_for(0.6) {
                rig.step();
                let b = &rig.world.bodies;
                let (c, ang) = (b.position[0], b.angle[0]);
                for i in 1..b.len() {
                    let local = rotate(b.position[i] - c, -ang);
                    assert!(
                        !big.contains(local),
                        "{name}, step {}: disk {i}'s centre is inside the polygon",
                        rig.world.step
                    );
                }
            }
        }
    }
}

// ------------------------------------------------------------------ 6 near-parallel edges

/// Hard case 6 guards against the point set or normal of a flat-on-flat contact flipping
/// between steps when the edges are parallel to within 1e-9 … 1e-3 rad or exactly.
#[test]
fn near_parallel_edges_keep_one_two_point_contact_and_its_normal() {
    let s = shape(Family::ElongatedHexagon, 0.5, 1.0);
    let Geometry::Polygon(poly) = *s.geometry() else {
        unreachable!()
    };
    let v = poly.vertices();
    // The first edge: its outward normal turned to +y for the lower body, −y for the
    // upper one.
    let e = v[1] - v[0];
    let normal_angle = (-e.x).atan2(e.y);
    let lower = PI / 2.0 - normal_angle;
    let upper = -PI / 2.0 - normal_angle;
    let extent = |angle: Real, up: bool| {
        v.iter().map(|p| rotate(*p, angle).y).fold(
            if up { Real::MIN } else { Real::MAX },
            |m, y| {
                if up { m.max(y) } else { m.min(y) }
            },
        )
    };
    for tilt in [0.0, 1e-9, 1e-6, 1e-3] {
        let bottom = -extent(lower, false);
        let top_of_lower = extent(lower, true);
        let above = top_of_lower - extent(upper + tilt, false) + 1e-7;
        let w = world_of(
            &[
                (s.clone(), Vec2::zeros(), lower),
                (s.clone(), Vec2::new(0.1, above), upper + tilt),
            ],
            [-4.0, 4.0, -bottom, 6.0],
        );
        for method in [cd(2e-3), md()] {
            let name = format!("parallel to {tilt:e} rad ({})", method.name());
            let bounds = NEAR_REST;
            let mut rig = Rig::new(
                &name,
                w.clone(),
                method,
                gravity(Vec2::new(0.0, -1.0), 0.5, 0.5),
                bounds,
            );
            // Soft grains touch at the far end only once the upper one has settled
            // flat under its weight (its overlap is far below a 1e-3 rad tilt's gap).
            rig.run_for(match method {
                Method::Cd(_) => 0.4,
                Method::Md(_) => 3.0,
            });
            let keys = |rig: &Rig| {
                rig.points_between(0, 1)
                    .iter()
                    .map(|&i| rig.contacts.points[i].key)
                    .collect::<Vec<_>>()
            };
            let first = keys(&rig);
            assert_eq!(
                first.len(),
                2,
                "{name}: a flat-on-flat contact is two points"
            );
            let n0 = rig.contacts.points[rig.points_between(0, 1)[0]].normal;
            for _ in 0..800 {
                rig.step();
                assert_eq!(
                    keys(&rig),
                    first,
                    "{name}, step {}: the point set changed",
                    rig.world.step
                );
                for i in rig.points_between(0, 1) {
                    let n = rig.contacts.points[i].normal;
                    assert!(
                        n.dot(&n0) > 1.0 - 1e-6,
                        "{name}, step {}: the normal turned from {n0:?} to {n:?}",
                        rig.world.step
                    );
                }
            }
        }
    }
}

// ------------------------------------------------------------------ 7 flat-sided piles

/// Hard case 7 guards against a chatter floor: a pile of flat-sided shapes (C and D at η = 0.5)
/// at rest must lose its kinetic energy, and its contact set must not flicker.
#[test]
fn piles_of_flat_sided_shapes_come_to_rest_without_chatter() {
    for (f, eta) in [
        (Family::TruncatedTriangle, 0.5),
        (Family::ElongatedHexagon, 0.5),
    ] {
        for method in [cd(2e-3), md()] {
            let name = format!("pile of {}({eta}) ({})", f.letter(), method.name());
            // Damped until it must have come to rest; a pile that has not is the floor.
            let mut rig = settled_pile(&name, (20, f, eta), method, 0.5, 50.0);
            let n = rig.world.bodies.len() as Real;
            let e0 = rig.energy();
            assert!(
                e0 / n < 1e-9,
                "{name}: damped for 50 t0, it keeps a kinetic-energy floor of {:.2e} per grain",
                e0 / n
            );
            let steps = rig.steps_for(2.0);
            let mut changes = 0;
            let mut last = rig
                .contacts
                .points
                .iter()
                .map(|p| p.key)
                .collect::<Vec<_>>();
            for _ in 0..steps {
                rig.step();
                let now: Vec<_> = rig.contacts.points.iter().map(|p| p.key).collect();
                if now != last {
                    changes += 1;
                    last = now;
                }
            }
            let e = rig.energy();
            // Per grain, in units of its weight × its size (g = ⟨d⟩ = 1).
            let floor = e / n;
            assert!(
                floor < 1e-9,
                "{name}: undamped, its kinetic energy rose to {floor:.2e} per grain (from {:.2e})",
                e0 / n
            );
            assert!(
                changes <= 2,
                "{name}: the contact set changed {changes} times in {steps} steps at rest"
            );
        }
    }
}

// ------------------------------------------------------------------ 8 two walls

/// Hard case 8 guards against a particle touching two walls at once losing one of them or
/// having its weight counted twice.
#[test]
fn a_particle_touching_two_walls_at_once_is_held_by_both() {
    let g = Vec2::new(-0.6, -0.8);
    let disk = shape(Family::Disk, 0.0, 0.5);
    let tri = shape(Family::Trimer, 0.3, 1.0);
    let (a, d) = lobes(&tri);
    // The trimer's lobe at 225° touches both walls; the disk sits in its own corner.
    let corner = polar(d, 225.0) - Vec2::new(a, a);
    for (body, wall) in [
        ((disk, Vec2::zeros(), 0.0), Vec2::new(-0.5, -0.5)),
        ((tri, Vec2::zeros(), 225f64.to_radians()), corner),
    ] {
        let w = world_of(std::slice::from_ref(&body), [wall.x, 10.0, wall.y, 10.0]);
        let m = w.bodies.mass[0];
        for method in [cd(2e-3), md()] {
            let name = format!(
                "{} in a corner ({})",
                body.0.family().letter(),
                method.name()
            );
            // It may roll into the corner first: its energy is bounded by the fall.
            let bounds = Bounds {
                overlap: 1e-3,
                energy: 2.0 * m,
            };
            let mut rig = Rig::new(&name, w.clone(), method, gravity(g, 0.0, 0.0), bounds);
            rig.run_for(6.0);
            let walls = rig
                .contacts
                .points
                .iter()
                .filter(|p| is_wall(p.a) || is_wall(p.b))
                .count();
            assert!(walls >= 2, "{name}: {walls} wall contacts");
            let (rx, ry) = (
                rig.world.wall(Side::Left).reaction,
                rig.world.wall(Side::Bottom).reaction,
            );
            assert!(
                (rx - m * g.x).abs() < 1e-3 * m && (ry - m * g.y).abs() < 1e-3 * m,
                "{name}: the walls carry ({rx:.5}, {ry:.5}), the weight is ({:.5}, {:.5})",
                m * g.x,
                m * g.y
            );
        }
    }
}

// ------------------------------------------------------------------ 9 high friction

/// Hard case 9 guards against non-finite values or an impossible sin φ when friction is as high
/// as the hard cases allow (μ = 0.9 and 1) in biaxial shear.
#[test]
fn friction_0_9_and_1_in_shear_stay_finite_and_physical() {
    use grains::scene::Scene;
    use grains::sim::{Action, PhaseKind, Simulation};
    for mu in [0.9, 1.0] {
        for family in [Family::Disk, Family::Trimer] {
            let mut scene = Scene::builtin("biaxial").unwrap();
            scene.n = 40;
            scene.family = family;
            scene.eta = if family == Family::Disk { 0.0 } else { 0.3 };
            for p in &mut scene.phases {
                p.end.max_steps = 4000;
                if matches!(p.kind, PhaseKind::Shear { .. }) {
                    p.effects.friction = Some(Friction {
                        particle: mu,
                        wall: 0.0,
                    });
                    p.end.vertical_strain = 0.03;
                }
            }
            let name = format!("{} at μ = {mu}", family.letter());
            let mut sim = Simulation::new(&scene).unwrap();
            // A deposit pressed by p0 = 1 gains at most of the order of N p0 ⟨d⟩².
            let bounds = Bounds {
                overlap: 5e-3,
                energy: scene.n as Real,
            };
            for phase in scene.phases.clone() {
                sim.apply(Action::StartPhase(phase)).unwrap();
                while !sim.phase().is_some_and(|p| p.done) {
                    let r = sim.step();
                    guard(&name, sim.world(), &r, &scene.method, bounds);
                }
            }
            let g = sim.gauges();
            assert!(
                g.sin_phi.is_finite() && (0.0..1.0).contains(&g.sin_phi),
                "{name}: sin φ = {}",
                g.sin_phi
            );
            assert!(
                g.mobilization
                    .is_none_or(|m| (0.0..=1.0 + 1e-6).contains(&m)),
                "{name}: friction mobilisation {:?} outside [0, 1]",
                g.mobilization
            );
        }
    }
}

// ------------------------------------------------------------------ 10 jumps at rest

/// A compacted packing of `n` disks at rest under p0 = 1 (right and top walls
/// pressure-driven), with `method`.
fn compacted(name: &str, n: usize, method: Method, bounds: Bounds) -> Rig {
    let radii = sample_radii(n, 0.35, 3).unwrap();
    let dp = deposit(&radii, grains::packing::default_width(&radii)).unwrap();
    let p = inscribe(&dp, Family::Disk, 0.0, 3).unwrap();
    let mut w = grains::sim::world_of(&p, 1.0, 3);
    w.walls[Side::Right as usize].drive = Drive::Pressure(1.0);
    w.walls[Side::Top as usize].drive = Drive::Pressure(1.0);
    let effects = Effects {
        wall_drives: true,
        damping: Some(Damping { rate: 2.0 }),
        ..Effects::default()
    };
    let mut rig = Rig::new(name, w, method, effects, bounds);
    rig.run_for(80.0);
    rig.effects.damping = None;
    rig
}

/// Hard case 10 guards against a packing at rest exploding or jumping when the time step
/// changes (×2 up to the largest allowed, ÷4) or the pressure jumps ×1 000 in one step.
#[test]
fn time_step_and_pressure_jumps_at_rest_do_not_explode() {
    // The walls' work at ×1 000 bounds the energy: of the order of N p ⟨d⟩².
    let bounds = Bounds {
        overlap: 2e-2,
        energy: 0.1 * 40.0 * 1000.0,
    };
    let mut rig = compacted("CD at rest, dt jumps", 40, cd(1e-2), bounds);
    let e_rest = rig.energy();
    assert!(
        e_rest < 1e-6 * 40.0,
        "not at rest before the jumps: Ek = {e_rest:.2e}"
    );
    let at = rig.world.bodies.position.clone();
    for dt in [2e-2, 5e-3] {
        rig.solver.set_knob(Knob::TimeStep, dt).unwrap();
        rig.run(200);
        let moved = rig
            .world
            .bodies
            .position
            .iter()
            .zip(&at)
            .map(|(p, q)| (p - q).norm())
            .fold(0.0, Real::max);
        assert!(moved < 1e-2, "dt → {dt}: a grain moved {moved:.2e} at rest");
        assert!(
            rig.energy() < 1e-6 * 40.0 + 10.0 * e_rest,
            "dt → {dt}: Ek rose to {:.2e} from {e_rest:.2e}",
            rig.energy()
        );
    }
    assert!(
        rig.solver.set_knob(Knob::TimeStep, 4e-2).is_err(),
        "beyond the alert"
    );
    for method in [cd(1e-2), md()] {
        let name = format!("pressure ×1000 ({})", method.name());
        let mut rig = compacted(&name, 40, method, bounds);
        // Soft grains at p = 1 000 p0 overlap by about p / kn = 1e-2 ⟨d⟩ on average
        // (kn/p0 = 1e5), ten times that in the strongest chains.
        if let Method::Md(_) = method {
            rig.bounds.overlap = 0.1;
        }
        for s in [Side::Right, Side::Top] {
            rig.world.walls[s as usize].drive = Drive::Pressure(1000.0);
        }
        rig.effects.damping = Some(Damping { rate: 2.0 });
        rig.run_for(30.0);
        let e = rig.energy() / 40.0;
        assert!(
            e < 1e-3 * 1000.0,
            "{name}: not settled, Ek per grain {e:.2e}"
        );
    }
}

// ------------------------------------------------------------------ 11 MD stability

/// Hard case 11 guards against MD blowing up at its stiffest setting run at the stability
/// limit, and against a time step beyond the limit being accepted.
#[test]
fn md_at_stiffness_1e6_runs_at_its_stability_limit_and_refuses_beyond() {
    let probe = compacted(
        "MD probe",
        30,
        Method::Md(MdParams {
            stiffness_ratio: 1e6,
            ..MdParams::default()
        }),
        Bounds {
            overlap: 1e-3,
            energy: 50.0,
        },
    );
    let s = MdSolver::new(
        MdParams {
            stiffness_ratio: 1e6,
            ..MdParams::default()
        },
        &probe.world,
        1.0,
    )
    .unwrap();
    let limit = s.stability_limit() / s.contact_time();
    let at_limit = Method::Md(MdParams {
        stiffness_ratio: 1e6,
        time_step_fraction: limit * (1.0 - 1e-9),
        ..MdParams::default()
    });
    let mut rig = Rig::new(
        "MD kn/p0 = 1e6 at the limit",
        probe.world.clone(),
        at_limit,
        Effects {
            wall_drives: true,
            ..Effects::default()
        },
        Bounds {
            overlap: 1e-3,
            energy: 1.0,
        },
    );
    rig.run(5000);
    let beyond = MdParams {
        stiffness_ratio: 1e6,
        time_step_fraction: limit * 1.01,
        ..MdParams::default()
    };
    let refused = MdSolver::new(beyond, &probe.world, 1.0);
    assert!(
        refused.is_err(),
        "a step 1 % beyond the stability limit was accepted"
    );
    let why = refused.err().unwrap().to_string();
    assert!(why.contains("limit"), "the refusal names the limit: {why}");
}

// ------------------------------------------------------------------ 12 no rebound

/// Hard case 12 guards against CD's inelastic impacts rebounding at some time step: restitution
/// 0 from 1e-4 to 1e-2 t0, with the overlap correction on the positions
/// (`CdParams::split_correction`).
///
/// The default correction, on the velocities, fails it (kept off by default until the
/// accuracy study has measured the other): the correction that lifts a landed grain
/// out of its overlap leaves it the lifting velocity, and it rises above its contact
/// height — by 2.4e-4 ⟨d⟩ for a disk at dt = 1e-3 with the step control.
#[test]
fn cd_impacts_do_not_rebound_over_two_decades_of_time_step() {
    for s in [
        shape(Family::Disk, 0.0, 0.5),
        shape(Family::Trimer, 0.3, 0.5),
    ] {
        for dt in [1e-4, 1e-3, 1e-2] {
            let w = {
                // The trimer lands flat on two lobes: a rebound of its centre would be one
                // of its contacts (a spinning landing may lift the centre legitimately).
                let mut w = world_of(
                    &[(s.clone(), Vec2::new(0.0, 1.0), PI / 2.0)],
                    [-5.0, 5.0, 0.0, 5.0],
                );
                w.bodies.velocity[0] = Vec2::new(0.0, -2.0);
                w
            };
            let name = format!("{} falling, dt {dt:e}", s.family().letter());
            // Without step control a landing point moves in by the explicit half step
            // (1 − θ) dt u before the solve sees it, u ≤ 3 here.
            let bounds = Bounds {
                overlap: 0.5 * dt * 3.0 + 1e-4,
                energy: 10.0,
            };
            // With the step control the scenes use: without it a landing at dt = 1e-2
            // sinks by 1e-2 ⟨d⟩, and the correction that lifts it out leaves it a
            // velocity that rebounds it by 2e-3 ⟨d⟩ (the correction acts on velocities).
            let method = Method::Cd(CdParams {
                dt,
                overlap_budget: Some(5e-4),
                split_correction: true,
                ..CdParams::default()
            });
            let mut rig = Rig::new(
                &name,
                w,
                method,
                gravity(Vec2::new(0.0, -1.0), 0.0, 0.0),
                bounds,
            );
            let steps = (3.0 / dt) as usize;
            // Once it has landed its centre never rises again by more than the overlap
            // the landing left (which the overlap correction removes).
            let mut landed: Option<Real> = None;
            let mut sunk: Real = 0.0;
            for _ in 0..steps {
                let r = rig.step();
                sunk = sunk.max(r.max_overlap);
                let y = rig.world.bodies.position[0].y;
                if landed.is_none() && rig.forces().iter().any(|f| f.normal > 0.0) {
                    landed = Some(y);
                }
                if let Some(y0) = landed {
                    assert!(
                        y <= y0 + sunk + 1e-9,
                        "{name}, step {}: it rebounds, its centre {:.2e} above where it landed",
                        rig.world.step,
                        y - y0
                    );
                }
            }
            assert!(landed.is_some(), "{name}: never reached the floor");
        }
    }
}

// ------------------------------------------------------------------ 13 crystal

/// Hard case 13 guards against NLGS misbehaving on a hyperstatic monodisperse crystal under
/// load (every disk with six contacts): it stays a crystal and carries the load.
#[test]
fn a_monodisperse_hexagonal_crystal_under_load_holds() {
    let disk = shape(Family::Disk, 0.0, 0.5);
    let (cols, rows) = (8, 6);
    let h = 3f64.sqrt() / 2.0;
    let mut bodies = Vec::new();
    for j in 0..rows {
        let shift = if j % 2 == 0 { 0.0 } else { 0.5 };
        let count = if j % 2 == 0 { cols } else { cols - 1 };
        for i in 0..count {
            bodies.push((
                disk.clone(),
                Vec2::new(i as Real + shift, j as Real * h),
                0.0,
            ));
        }
    }
    let top = (rows - 1) as Real * h + 0.5;
    let mut w = world_of(&bodies, [-0.5, cols as Real - 0.5, -0.5, top]);
    w.walls[Side::Top as usize].drive = Drive::Pressure(1.0);
    let width = cols as Real;
    for method in [cd(2e-3), md()] {
        let name = format!("crystal ({})", method.name());
        let bounds = Bounds {
            overlap: 1e-3,
            energy: 1e-1,
        };
        let effects = Effects {
            wall_drives: true,
            damping: Some(Damping { rate: 2.0 }),
            ..Effects::default()
        };
        let mut rig = Rig::new(&name, w.clone(), method, effects, bounds);
        rig.run_for(4.0);
        let moved = rig
            .world
            .bodies
            .position
            .iter()
            .zip(&w.bodies.position)
            .map(|(p, q)| (p - q).norm())
            .fold(0.0, Real::max);
        assert!(moved < 1e-2, "{name}: the crystal deformed by {moved:.2e}");
        let floor = -rig.world.wall(Side::Bottom).reaction;
        assert!(
            (floor - width).abs() < 1e-2 * width,
            "{name}: the floor carries {floor:.4}, the top wall pushes {width:.4}"
        );
    }
}

// ------------------------------------------------------------------ 14 energy budget

/// Hard case 14 guards against energy created from nothing: over a compaction and a shear the
/// kinetic energy never exceeds the work the walls put in, and at rest with fixed
/// walls it never grows.
#[test]
fn kinetic_energy_never_grows_without_work_put_in() {
    for method in [cd(5e-3), md()] {
        let name = format!("energy budget ({})", method.name());
        let bounds = Bounds {
            overlap: 1e-2,
            energy: 50.0,
        };
        let radii = sample_radii(40, 0.35, 5).unwrap();
        let dp = deposit(&radii, grains::packing::default_width(&radii)).unwrap();
        let p = inscribe(&dp, Family::Disk, 0.0, 5).unwrap();
        let mut w = grains::sim::world_of(&p, 1.0, 5);
        w.walls[Side::Right as usize].drive = Drive::Pressure(1.0);
        w.walls[Side::Top as usize].drive = Drive::Pressure(1.0);
        let effects = Effects {
            wall_drives: true,
            friction: Some(Friction {
                particle: 0.5,
                wall: 0.0,
            }),
            ..Effects::default()
        };
        let mut rig = Rig::new(&name, w, method, effects, bounds);
        let (compaction, shear) = (rig.steps_for(20.0), rig.steps_for(10.0));
        let mut work = 0.0;
        let e0 = rig.energy();
        let mut budget = |rig: &mut Rig, steps: usize| {
            for _ in 0..steps {
                let before: Vec<Real> = rig.world.walls.iter().map(|w| w.coordinate).collect();
                rig.step();
                for (wall, c) in rig.world.walls.iter().zip(&before) {
                    // The particles push the wall with `reaction`; the wall does the
                    // opposite work on them.
                    work += -wall.reaction * (wall.coordinate - c);
                }
                let e = rig.energy();
                assert!(
                    e <= e0 + work.max(0.0) * (1.0 + 1e-6) + 1e-12,
                    "{}, step {}: Ek = {e:.4e} exceeds the work put in {work:.4e}",
                    rig.name,
                    rig.world.step
                );
            }
        };
        budget(&mut rig, compaction);
        let v = -1e-3 * rig.world.frame_height();
        rig.world.walls[Side::Top as usize].drive = Drive::Velocity(v);
        rig.world.walls[Side::Top as usize].velocity = v;
        budget(&mut rig, shear);
        // At rest: walls fixed, nothing put in.
        rig.effects.wall_drives = false;
        for wall in &mut rig.world.walls {
            wall.velocity = 0.0;
        }
        rig.effects.damping = Some(Damping { rate: 5.0 });
        rig.run_for(2.0);
        rig.effects.damping = None;
        // Rigid grains store nothing: their kinetic energy cannot grow. Soft ones store
        // it in their springs: their kinetic plus elastic energy cannot.
        // (MD's half-step velocities make its discrete energy wobble by O(dt) within a
        // step: it is held to its value at the start, and must have fallen by the end.)
        let start = rig.energy() + elastic_energy(&rig);
        let mut last = start;
        let wobble = match rig.method {
            Method::Cd(_) => 1e-9,
            Method::Md(_) => 1e-3,
        };
        for _ in 0..500 {
            rig.step();
            let e = rig.energy() + elastic_energy(&rig);
            let reference = match rig.method {
                Method::Cd(_) => last,
                Method::Md(_) => start,
            };
            assert!(
                e <= reference * (1.0 + wobble) + 1e-15,
                "{name}, step {}: the energy grew from {reference:.6e} to {e:.6e} with nothing put in",
                rig.world.step
            );
            last = e;
        }
        assert!(
            last <= start * (1.0 + 1e-12) + 1e-15,
            "{name}: {start:.6e} → {last:.6e}"
        );
    }
}

/// MD's elastic energy: ½ kn δ² over the overlaps of the current configuration and
/// ½ kt s² over the tangential springs (0 for CD).
fn elastic_energy(rig: &Rig) -> Real {
    let Method::Md(p) = rig.method else {
        return 0.0;
    };
    let kn = p.stiffness_ratio;
    let kt = p.tangential_ratio * kn;
    let mut set = ContactSet::default();
    Detector::new().detect(&rig.world, 0.0, &mut set);
    let normal: Real = set
        .points
        .iter()
        .map(|q| 0.5 * kn * q.gap.min(0.0).powi(2))
        .sum();
    let tangential: Real = rig
        .contacts
        .state
        .iter()
        .map(|s| 0.5 * kt * s.tangent_spring.powi(2))
        .sum();
    normal + tangential
}
