//! CD: the coordination of frictionless packings compacted to rest, and what holds
//! their missing constraints.
//!
//! Force-bearing contact (used by the coordination counts): a contact point whose normal
//! force exceeds `FORCE_BEARING` × the mean normal force of all points with a positive
//! force. Rattlers: removed recursively while a particle has fewer than 2 force-bearing
//! neighbours (particles or walls).
//!
//! Independent constraints (used by the isostaticity tests): the rank of the Jacobian of
//! the force-bearing points of the non-rattlers, against their DOF plus one for each
//! pressure-driven wall. The force-bearing points exceed the rank by exactly the number
//! of cycles of flush (two-point) contacts, which are dependent (see
//! `frictionless_truncated_triangles_are_isostatic_up_to_flush_cycles`).
//!
//! Mechanisms (used by the hypostatic shapes' tests): the DOF − rank motions that no
//! bearing point resists at first order, split into pure translations (grains sliding
//! between parallel faces), modes the contact forces block at second order, and the
//! rest, from the curvature of the Lagrangian on them (see `Mechanisms`).

use super::{Sim, compact, disk_packing};
use grains::contact::narrow::SIDE_TO_SIDE_LEAVE_DEG;
use grains::contact::{ContactForce, ContactSet};
use grains::math::{Real, Vec2, cross};
use grains::measure::{self, NetworkOptions};
use grains::shape::Family;
use grains::world::{Side, World, is_wall};

/// Relative threshold of a force-bearing contact (of the mean positive normal force).
/// With converged frictionless packings the forces that should vanish come out below
/// 1e-8 of the mean while the weakest real ones are above 1e-4.
const FORCE_BEARING: Real = 1e-6;

// ---------------------------------------------------------------- isostaticity

/// Coordination of the force network, after recursive rattler removal.
#[derive(Debug)]
struct Coordination {
    particles: usize,
    non_rattlers: usize,
    /// Force-bearing contact points among non-rattlers, particle–particle.
    points_pp: usize,
    /// Force-bearing contact points of non-rattlers with walls.
    points_pw: usize,
    /// Force-bearing particle pairs among non-rattlers.
    pairs_pp: usize,
    /// Force-bearing particle–wall pairs.
    pairs_pw: usize,
    /// Degrees of freedom: of the non-rattlers, plus one for each of the two
    /// pressure-driven walls (top, right).
    dof: usize,
    /// Rank of the Jacobian of the force-bearing points among non-rattlers (rows: the
    /// points' normal relative velocities; columns: the DOF): the number of independent
    /// constraints.
    rank: usize,
    /// Independent cycles of the graph whose edges are the pairs with two force-bearing
    /// points (flush side-to-side contacts) and whose nodes are the particles plus one
    /// node for all walls (which do not rotate).
    flush_cycles: usize,
    /// Non-rattlers whose bearing normals are all parallel (`measure::Network::sliders`).
    sliders: usize,
}

/// The program's network gauge (`measure::network`, the count `grains run compaction`
/// reports: force-bearing at `FORCE_BEARING` of the mean force, rattlers removed
/// recursively below two neighbours) on the forces `impulse / dt`, which particles are
/// not rattlers, the force-bearing points among them, and the forces.
fn bearing(
    world: &World,
    contacts: &ContactSet,
    dt: Real,
) -> (measure::Network, Vec<bool>, Vec<usize>, Vec<ContactForce>) {
    let forces: Vec<ContactForce> = contacts
        .state
        .iter()
        .map(|s| ContactForce {
            normal: s.normal_impulse / dt,
            tangent: s.tangent_impulse / dt,
        })
        .collect();
    let opts = NetworkOptions {
        force_threshold: FORCE_BEARING,
        rattler_min_contacts: 2,
    };
    let net = measure::network(world, contacts, &forces, &opts);
    let alive: Vec<bool> = net.rattler.iter().map(|r| !r).collect();
    let live = |id: u32| is_wall(id) || alive[id as usize];
    let threshold = FORCE_BEARING * measure::mean_normal_force(&forces);
    let rows: Vec<usize> = (0..contacts.points.len())
        .filter(|&i| {
            let p = &contacts.points[i];
            forces[i].normal > threshold && live(p.a) && live(p.b)
        })
        .collect();
    (net, alive, rows, forces)
}

impl Coordination {
    /// The network from the program's own gauge (`measure::network`, the count that
    /// `grains run compaction` reports: force-bearing at `FORCE_BEARING` of the mean
    /// force, rattlers removed recursively below two neighbours), and the rank of the
    /// bearing points' Jacobian computed here, independently of it.
    fn of(world: &World, contacts: &ContactSet, dof_per_particle: usize) -> Coordination {
        // CD's impulses stand for the forces: the network is invariant under the scale.
        let (net, alive, rows, _) = bearing(world, contacts, 1.0);
        // The rank's rows are exactly the gauge's bearing points, so the tests check
        // `points − flush cycles` (what `grains run compaction` reports) against it.
        assert_eq!(rows.len(), net.particle_points + net.wall_points);
        Coordination {
            particles: world.bodies.len(),
            non_rattlers: net.active_particles,
            points_pp: net.particle_points,
            points_pw: net.wall_points,
            pairs_pp: net.particle_pairs,
            pairs_pw: net.wall_pairs,
            dof: dof_per_particle * net.active_particles + 2,
            rank: constraint_rank(world, contacts, &rows, &alive, dof_per_particle),
            flush_cycles: net.flush_cycles,
            sliders: net.sliders,
        }
    }
    /// Force-bearing contact points of the non-rattlers (particle–particle + wall).
    fn points(&self) -> usize {
        self.points_pp + self.points_pw
    }
    /// Z: force-bearing neighbours per non-rattler (walls counted or not).
    fn z(&self, walls: bool) -> Real {
        let ends = 2 * self.pairs_pp + if walls { self.pairs_pw } else { 0 };
        ends as Real / self.non_rattlers as Real
    }
    /// Zc: force-bearing contact points per non-rattler.
    fn zc(&self, walls: bool) -> Real {
        let ends = 2 * self.points_pp + if walls { self.points_pw } else { 0 };
        ends as Real / self.non_rattlers as Real
    }
}

/// The Jacobian `J` of the contact points `rows`: row α is the normal relative
/// velocity `u_n = n·(v_b + ω_b × r_b − v_a − ω_a × r_a)` of point α as a linear form of
/// the DOF of the bodies with `alive` set (`dof_per_particle` = 2: translations only,
/// disks; 3: with the rotation) and of the top and right walls, the last two columns
/// (the bottom and left walls are fixed). Returns it with each particle's first column
/// (`usize::MAX` for rattlers).
fn jacobian(
    world: &World,
    contacts: &ContactSet,
    rows: &[usize],
    alive: &[bool],
    dof_per_particle: usize,
) -> (nalgebra::DMatrix<Real>, Vec<usize>) {
    let b = &world.bodies;
    let mut column = vec![usize::MAX; b.len()];
    let mut m = 0;
    for (i, _) in alive.iter().enumerate().filter(|(_, a)| **a) {
        column[i] = m;
        m += dof_per_particle;
    }
    let (top, right) = (m, m + 1);
    let mut j = nalgebra::DMatrix::<Real>::zeros(rows.len(), m + 2);
    for (r, &i) in rows.iter().enumerate() {
        let p = &contacts.points[i];
        let n = p.normal;
        let mut add = |body: u32, sign: Real| {
            if is_wall(body) {
                match Side::of(body) {
                    Side::Top => j[(r, top)] += sign * n.y,
                    Side::Right => j[(r, right)] += sign * n.x,
                    Side::Bottom | Side::Left => {}
                }
            } else {
                let k = body as usize;
                let c = column[k];
                j[(r, c)] += sign * n.x;
                j[(r, c + 1)] += sign * n.y;
                if dof_per_particle == 3 {
                    j[(r, c + 2)] += sign * cross(p.point - b.position[k], n);
                }
            }
        };
        add(p.a, -1.0);
        add(p.b, 1.0);
    }
    (j, column)
}

/// Rank of the [`jacobian`] of the contact points `rows`. Singular values below 1e-10
/// of the largest count as zero (the measured spectra have a clean gap: ≈ 1e-2 down to
/// ≈ 1e-15).
fn constraint_rank(
    world: &World,
    contacts: &ContactSet,
    rows: &[usize],
    alive: &[bool],
    dof_per_particle: usize,
) -> usize {
    let (j, _) = jacobian(world, contacts, rows, alive, dof_per_particle);
    let sigma = j.singular_values();
    let largest = sigma.max();
    sigma.iter().filter(|s| **s > 1e-10 * largest).count()
}
/// Compacts N = 500 frictionless particles of `family` at `eta` (seed 5, damping
/// `damping_rate`, at most 30 000 steps) and returns the
/// coordination of the end state. Checks what holds for every shape: the largest
/// overlap stays below 1e-3 ⟨d⟩, most particles bear force, the independent
/// constraints do not exceed the DOF (no hyperstaticity of a frictionless rigid
/// packing, Roux 2000), and the only dependent contact points are the flush cycles
/// (see the truncated-triangle test).
fn compacted(
    family: Family,
    eta: Real,
    dof_per_particle: usize,
    damping_rate: Real,
) -> (Coordination, Sim) {
    let world = disk_packing(500, family, eta, 5);
    let (sim, steps, overlap) = compact(world, damping_rate, 1e-8, 30_000);
    let c = Coordination::of(&sim.world, &sim.contacts, dof_per_particle);
    eprintln!(
        "{family:?} η = {eta}: {c:?} after {steps} steps: Z = {:.4} (with walls {:.4}), Zc = {:.4} (with walls {:.4}), points {} = {:.4} dof, rank {} = {:.4} dof, max overlap {overlap:.2e}",
        c.z(false),
        c.z(true),
        c.zc(false),
        c.zc(true),
        c.points(),
        c.points() as Real / c.dof as Real,
        c.rank,
        c.rank as Real / c.dof as Real,
    );
    assert!(overlap < 1e-3, "overlap {overlap}");
    assert!(c.non_rattlers > c.particles / 2);
    assert!(c.rank <= c.dof, "rank {} > dof {}", c.rank, c.dof);
    assert_eq!(c.points() - c.rank, c.flush_cycles, "{c:?}");
    (c, sim)
}

#[test]
fn frictionless_disks_compacted_by_pressure_are_isostatic() {
    let (c, _) = compacted(Family::Disk, 0.0, 2, 5.0);
    // Disks touch at one point per pair.
    assert_eq!(c.points_pp, c.pairs_pp);
    let dof = 2 * c.non_rattlers;
    assert!(
        (c.points() as Real - dof as Real).abs() <= 0.02 * dof as Real,
        "contacts {} vs dof {dof}",
        c.points()
    );
}

/// Frictionless rounded-cap rectangles (2D spherocylinders) jam **hypostatic**: fewer
/// independent contact points than DOF, `Zc < 6`, and `Z < 5`.
///
/// * Literature: frictionless 2D spherocylinders jam hypostatic for every aspect
///   ratio, z_J < 6, even with side-to-side contacts treated properly (Marschall &
///   Teitel, PRE 97, 012905, 2018; VanderWerf et al., PRE 97, 012909, 2018, for
///   circulo-lines: contacts on the caps have convex constraint curvature and block
///   more than one DOF; the missing contacts are quartic modes). So `Zc → 6` is not the
///   physical limit for B; `points ≤ dof` (no hyperstaticity of a frictionless rigid
///   packing, Roux 2000), `Zc < 6` and `Z < 5` are.
/// * Measured with this protocol (N = 500, seed 5, η = 0.3, damping rate 5, the
///   solver's step control, 30 000 steps to t = 292; ≈ 25 s in release): 1 399
///   force-bearing points against 3 × 498 + 2 = 1 496 DOF (0.935); the rank of their
///   Jacobian is 1 399 (no dependent point; 83 particle pairs bear force at two points
///   but they close no cycle); Z = 4.79 (4.97 with walls), Zc = 5.12 (5.37 with
///   walls); largest overlap 4.8e-4 (1 445 shortened steps, the last at t = 10.6).
///   Still creeping at the end (KE/m 2.5e-7, walls 1.3e-4). With the earlier protocol
///   (steps shortened from outside the solver, the warm start not rescaled): 1 358
///   points against 1 490 DOF (0.911), KE/m 4.7e-6.
/// * Earlier, at a fixed dt = 1e-2: the largest interpenetration reached 1.06e-3
///   (3.9e-3 with damping rate 1) in the first ≈ 200 steps, at one-point contacts of
///   spinning grains whose overlap grew by ≈ 1.5e-5 per step: the explicit half step
///   of fast-approaching points, now bounded by the solver's step control.
///   With damping rate 5 the packing needs ≈ 22 000 steps to stop compacting (ρ 0.691
///   at step 1 000, 0.8856 at 23 000, 0.8861 at 30 000); with rate 1 the density
///   plateaus (ρ ≈ 0.888) by step ≈ 7 000. It never comes to rest: past the plateau
///   KE/m stays at 1e-7–1e-6, half of it rotational, with bursts (1e-5), the top and
///   right walls moving in opposite directions (a constant-area change of the box's
///   aspect ratio, on which the pressures do no work), and ρ still creeping; a tighter
///   NLGS tolerance (1e-6) does not lower it — the signature of floppy modes that no
///   contact blocks at first order. The count is insensitive to the force-bearing
///   threshold (1e-10 … 1e-3 of the mean force give the same network): 1 366 points
///   against 3 × 494 = 1 482 (0.922; rattler rule "< 3 neighbours": 0.927), 8 % of the
///   force-bearing pairs side-to-side.
///
/// * Second order (see [`Mechanisms`]; same end state, which still creeps): of the 97
///   mechanisms, 90 are blocked at second order by the contact forces (VanderWerf et
///   al.'s quartic modes), 6 are pure translations (4 grains between parallel flanks,
///   `measure::Network::sliders`) and 1 is driven by the load (curvature −0.019 p0).
///   On the earlier protocol's more agitated state (KE/m 4.7e-6): 132 = 111 + 8, and
///   13 driven (down to −0.99 p0).
///
/// The lower bound 0.85 on points / DOF is a guard against a gross loss of contacts
/// (measured 0.91–0.94), not a law.
#[test]
fn frictionless_rounded_rectangles_are_hypostatic() {
    let (c, sim) = compacted(Family::RoundedRectangle, 0.3, 3, 5.0);
    let m = mechanisms_hold(&c, &sim);
    assert!(c.points() <= c.dof, "{c:?}");
    assert!(c.points() as Real >= 0.85 * c.dof as Real, "{c:?}");
    assert!(c.zc(true) < 6.0, "Zc = {}", c.zc(true));
    assert!(c.z(true) < 5.0, "Z = {}", c.z(true));
    assert!(m.count > 0, "hypostatic: {m:?}");
}

/// Frictionless elongated hexagons (D, η = 0.3; sides at multiples of 60° like C) jam
/// **hypostatic**, and the second-order analysis says why: their missing constraints
/// are grains that slide between parallel faces and modes that the contact forces
/// block at second order, not a defect of the solve or of the protocol.
///
/// * Count (N = 500, seed 5, damping rate 1, the solver's step control, 30 000 steps to
///   t = 269, 6 234 shortened, the last at t = 52; tolerance 1e-8 from step 21 103,
///   KE/m 3.0e-11 at the end): 1 416 points against 3 × 475 + 2 = 1 427 DOF — a raw
///   count of 0.992 that looks isostatic — but rank 1 340 (0.939) with 76 flush cycles.
///   Z = 3.93, Zc = 5.72 with walls; largest overlap 6.2e-4.
/// * The 87 mechanisms (DOF − rank, see [`Mechanisms`]) are 43 pure translations —
///   grains, or rigid clusters of grains, sliding along parallel faces, which no gap
///   resists at any order since every contact is a vertex on a flat side; 13 of them
///   single grains whose bearing normals are all parallel (`measure::Network::sliders`,
///   what `grains run compaction` reports). Like every equiangular hexagon, D has its
///   opposite sides parallel, and its two long ones make 42 % of its perimeter at
///   η = 0.3, so a grain pressed on both is common: C, whose parallel sides pair a long
///   one with a short one, has 6 such translations in 21 mechanisms. D's other 44
///   are blocked at second order by the contact forces (positive curvature, like B's
///   quartic modes and Donev et al.'s hypostatic ellipses); there are no others. One
///   translation has a negative curvature (−0.57 p0), as in C.
/// * With the earlier protocol (steps shortened from outside the solver, the warm
///   start not rescaled), continued from its end state (0.943, 81 mechanisms: 43
///   translations, 32 at second order, 6 others) in runs of 30 000 steps, each
///   restarted cold: after the first, KE/m 4e-11, rank 1 345 of 1 418 DOF (0.9485), 73
///   mechanisms; the second ended in a rearrangement (KE/m 1.6e-6, 0.939), the third
///   back at 0.9465 — the deficit is a property of the shape, not of an unfinished
///   compaction.
#[test]
fn frictionless_elongated_hexagons_are_hypostatic_by_sliding_and_second_order_modes() {
    let (c, sim) = compacted(Family::ElongatedHexagon, 0.3, 3, 1.0);
    let m = mechanisms_hold(&c, &sim);
    assert!(c.z(true) < 5.0, "Z = {}", c.z(true));
    assert!(c.zc(true) < 6.5, "Zc = {}", c.zc(true));
    assert!(m.sliders > 0 && m.translations >= m.sliders, "{m:?}");
    assert!(m.unstable() <= 1, "{m:?}");
}

/// Frictionless truncated triangles (hexagons with sides at multiples of 60°) are
/// **isostatic up to their flush cycles**: the force-bearing points exceed the DOF by a
/// few per cent, the excess is exactly the number of independent cycles of flush
/// (two-point, side-to-side) contacts, each a dependent constraint, and the
/// independent constraints (the rank) equal the DOF within 2 % at rest.
///
/// * Why: the two points of a flush contact share the normal, so the difference of
///   their rows is `L (ω_b − ω_a)`, a pure relative-rotation constraint. Around any
///   cycle of flush contacts the relative rotations sum to zero, so one row per cycle
///   is a combination of the others — a state of self-stress (couples around the loop)
///   that the NLGS resolves by picking one force among a family. For these hexagons
///   (and D) a flush cycle is consistent for any positions, since every flush contact
///   fixes a relative angle modulo 60°: the degeneracy is forced by the shape, not a
///   numerical coincidence, and Roux's bound applies to the rank, not to the count.
///   The walls, which do not rotate, are one node of that graph.
/// * Measured with this test (N = 500, seed 5, η = 0.3, damping rate 1, the solver's
///   step control; 70–80 s in release alone): at rest after the switch to tolerance
///   1e-8 at step 19 577 (KE/m 1.0e-13, walls 3.7e-7 at step 30 000); 1 503 points
///   against 3 × 481 + 2 = 1 445 DOF (1.040), rank 1 424 (0.9855), flush cycles
///   79 = 1 503 − 1 424; Z = 4.07 (4.22 with walls), Zc = 5.80 (6.03 with walls);
///   largest overlap 5.5e-4 (7 607 shortened steps, the last at t = 106).
/// * With the earlier protocol (steps shortened from outside the solver, the warm
///   start not rescaled): 1 520 points, rank 1 428 of 1 454 (0.982), 92 cycles;
///   continued to 60 000 steps, rank 1 430 (0.984), 94 cycles, KE/m 1.4e-12.
/// * Closer to rest, closer to isostatic: damping rate 5 overdamps the collective
///   compaction and the packing still creeps after 30 000 steps (KE/m 6e-8, walls
///   1.6e-4): 1 516 points, DOF 1 469, rank 1 422 (0.968), 94 cycles. With the earlier
///   fixed dt = 1e-2: rate 5, creeping (KE/m 3e-7): 1 502 points, rank 1 420 (0.965 of
///   1 472), 82 cycles; rate 1, KE/m 1e-8: 1 488, rank 1 424 (0.975 of 1 460), 64
///   cycles. The identity `points − rank = flush cycles` held exactly on all five
///   states; the singular values have a clean gap (≈ 1e-2 down to 1e-15).
/// * In the creeping rate-5 state, of the 47 first-order mechanisms (DOF − rank), 23
///   sit each on one particle: the 22 non-rattlers with 2 or 3 bearing points (a
///   frictionless particle balanced by three forces has concurrent force lines, hence
///   a first-order floppy rotation about their intersection). Removing recursively
///   every particle with fewer than d_f + 1 = 4 bearing points changes rank / DOF
///   little (0.971): the rest are collective.
/// * Excluded as causes of the excess (gaps from a fresh detection of the earlier
///   rate-5 state): overlaps (the bearing points' gaps lie in [−1.4e-5, +1e-6], 1 075
///   of 1 499 within the slop [−1e-5, −1e-6]; the non-bearing ones ≥ −2e-6 and mostly
///   above 1e-4; since the whole network sits inside the slop, counting only points with
///   gap ≥ −x gives 0.99 at x = 1e-5 and 0.03 at x = 0, which says nothing about
///   constraints — the rank does); degenerate points (two-point pairs: identical
///   normals, points ≥ 1.3e-2 apart, no pair with more than two); the slop (δ = 0 gave
///   1.026 by count earlier); the wall DOF (counted: the top and right walls'
///   columns); creep (the identity holds at rest and creeping).
/// * Earlier, at a fixed dt = 1e-2, the largest interpenetration reached 7.2e-3
///   (damping rate 1; 2.4e-3 at rate 5) in the first ≈ 100 steps, at side-to-side
///   contacts of fast-spinning grains: the explicit half step `(1 − θ) dt u_n⁻` of a
///   point entering the set while approaching fast, now bounded by the solver's
///   step control.
/// * Second order (see [`Mechanisms`], the state at rest): the 21 mechanisms are 6
///   pure translations (1 single grain between parallel faces) and 15 modes blocked at
///   second order by the contact forces, none else. One translation has a negative
///   curvature (−0.060 p0): on the earlier protocol's state the like one was a grain
///   on a side-to-side contact whose edges lie 0.3° apart, where the shared normal is
///   an approximation.
#[test]
fn frictionless_truncated_triangles_are_isostatic_up_to_flush_cycles() {
    let (c, sim) = compacted(Family::TruncatedTriangle, 0.3, 3, 1.0);
    let m = mechanisms_hold(&c, &sim);
    assert!(m.unstable() <= 1, "{m:?}");
    assert!(c.flush_cycles > 0, "{c:?}");
    assert!(
        (c.rank as Real - c.dof as Real).abs() <= 0.02 * c.dof as Real,
        "rank {} vs dof {}",
        c.rank,
        c.dof
    );
    assert!(c.z(true) < 5.0, "Z = {}", c.z(true));
}

// ---------------------------------------------------------------- second order

/// The first-order mechanisms of a frictionless packing at rest (motions that change no
/// force-bearing gap at first order: the null space of the [`jacobian`], DOF − rank of
/// them) and what holds them at second order.
///
/// The packing at rest minimises the pressures' work `U = p0 · area` (the top and right
/// walls are pushed by `p0 × current length`) subject to the gaps `g_α ≥ 0`, with the
/// contact forces `f_α = impulse / dt` as multipliers: `∇U = Σ f_α ∇g_α`. Along a
/// mechanism `v` the first-order terms vanish and what decides is the curvature of the
/// Lagrangian, `vᵀ (∇²U − Σ f_α ∇²g_α) v` (Donev, Connelly, Stillinger & Torquato,
/// PRE 75, 051304, 2007: prestress stability of hypostatic packings): positive, the
/// contact forces block `v` at second order (a contact whose gap would close, such as a
/// vertex on the face of a neighbour that turns); zero, nothing blocks it; negative,
/// the load drives it.
///
/// `∇²g_α` comes from the narrow phase's own gaps, by central differences of step
/// 1e-4 over the 6 (3 at a wall) coordinates of the point's two bodies (smaller steps
/// where the point is not found at that step). Differences of the gap at 1e-4 are
/// exact to ≈ 1e-7 of the curvatures, which are O(p0 ⟨d⟩): eigenvalues within
/// `NEUTRAL` = 3e-4 of zero are zero (measured: none between 1e-4 and 1e-3).
#[derive(Debug)]
struct Mechanisms {
    /// DOF − rank of the bearing points.
    count: usize,
    /// Of the particles, those whose bearing normals are all parallel (the gauge's
    /// `measure::Network::sliders`), whose translation along the faces is a mechanism.
    sliders: usize,
    /// Mechanisms that are pure translations (every rotation and wall fixed): grains
    /// or rigid clusters of grains sliding along parallel faces.
    translations: usize,
    /// Eigenvalues of the Lagrangian's Hessian restricted to the mechanisms (an
    /// orthonormal basis of the null space), ascending (force / length).
    curvature: Vec<Real>,
    /// Largest `|∇_{x_a} g_α + n_α|`, the distance between the normal a point reports
    /// and the gradient of its gap: ≈ 0 for one-point contacts, at most the chord of
    /// `SIDE_TO_SIDE_LEAVE_DEG` for side-to-side ones, whose two points share the
    /// reference face's normal while the incident edge may lie up to 1.5° off.
    normal_error: Real,
    /// `Σ f` on the top wall over `p0 × width` − 1 (statics of the force scale).
    top_balance: Real,
}

/// Curvatures within this of zero are zero (force / length; see [`Mechanisms`]).
const NEUTRAL: Real = 3e-4;

impl Mechanisms {
    fn stable(&self) -> usize {
        self.curvature.iter().filter(|&&l| l > NEUTRAL).count()
    }
    fn neutral(&self) -> usize {
        self.curvature
            .iter()
            .filter(|&&l| l.abs() <= NEUTRAL)
            .count()
    }
    fn unstable(&self) -> usize {
        self.curvature.iter().filter(|&&l| l < -NEUTRAL).count()
    }

    /// The mechanisms of the state of `sim` (frictionless, at rest, the top and right
    /// walls under `p0` = 1).
    fn of(sim: &Sim) -> Mechanisms {
        let (world, contacts) = (&sim.world, &sim.contacts);
        let p0 = 1.0;
        // The forces are the last step's impulses over its time step.
        let (net, alive, rows, forces) = bearing(world, contacts, sim.solver.step_dt());
        let (j, column) = jacobian(world, contacts, &rows, &alive, 3);
        let m = j.ncols();
        let (top, right) = (m - 2, m - 1);
        // Σ f ∇²g over the bearing points, and the checks on their first derivatives.
        let mut stress = nalgebra::DMatrix::<Real>::zeros(m, m);
        let (mut normal_error, mut top_force): (Real, Real) = (0.0, 0.0);
        for &i in &rows {
            let p = &contacts.points[i];
            let f = forces[i].normal;
            if p.b == Side::Top.id() {
                top_force += f;
            }
            let mut cols = vec![column[p.a as usize]; 3];
            if !is_wall(p.b) {
                cols.extend([column[p.b as usize]; 3]);
            }
            for (k, c) in cols.iter_mut().enumerate() {
                *c += k % 3;
            }
            let (grad, h) = gap_derivatives(world, contacts, i, cols.len());
            normal_error = normal_error.max((Vec2::new(grad[0], grad[1]) + p.normal).norm());
            for (u, &cu) in cols.iter().enumerate() {
                for (v, &cv) in cols.iter().enumerate() {
                    stress[(cu, cv)] += f * h[u][v];
                }
            }
        }
        let mut lagrangian = -stress;
        lagrangian[(top, right)] += p0;
        lagrangian[(right, top)] += p0;
        // The null space of J from the eigenvectors of JᵀJ: eigenvalues σ² below 1e-10
        // of the largest (rounding leaves the zero ones at ≈ 1e-16; the smallest
        // non-zero σ is ≈ 1e-2 of the largest, σ² ≈ 1e-4).
        let e = nalgebra::SymmetricEigen::new(j.transpose() * &j);
        let largest = e.eigenvalues.max();
        let null: Vec<usize> = (0..m)
            .filter(|&c| e.eigenvalues[c] < 1e-10 * largest)
            .collect();
        let k = nalgebra::DMatrix::from_fn(m, null.len(), |r, c| e.eigenvectors[(r, null[c])]);
        let reduced = k.transpose() * &lagrangian * &k;
        let mut curvature: Vec<Real> = nalgebra::SymmetricEigen::new(reduced)
            .eigenvalues
            .iter()
            .copied()
            .collect();
        curvature.sort_by(Real::total_cmp);
        let translation_columns: Vec<usize> = (0..m - 2).filter(|c| c % 3 != 2).collect();
        let jt = j.select_columns(&translation_columns);
        let et = nalgebra::SymmetricEigen::new(jt.transpose() * &jt);
        let translations = et
            .eigenvalues
            .iter()
            .filter(|&&l| l < 1e-10 * largest)
            .count();
        Mechanisms {
            count: null.len(),
            translations,
            sliders: net.sliders,
            curvature,
            normal_error,
            top_balance: top_force / (p0 * world.frame_width()) - 1.0,
        }
    }
}

/// The [`Mechanisms`] of a compacted state, with the checks that hold for every shape:
/// as many as DOF − rank; every slider's slide among the translations; the reported
/// normals off the gaps' gradients by no more than the side-to-side hysteresis angle;
/// the top wall's contact forces balancing `p0 × width` (the force scale of the
/// curvatures); and no positive curvature on the translations (a vertex or a flank on a
/// flat side has a gap linear in translations, so the form vanishes on them and at
/// most `count − translations` eigenvalues are positive); and, the measured law of
/// every state so far, all but an eighth of the mechanisms at most are translations or
/// blocked at second order (measured: all of them for C and D at rest, 96 of 97 for B).
fn mechanisms_hold(c: &Coordination, sim: &Sim) -> Mechanisms {
    let m = Mechanisms::of(sim);
    eprintln!(
        "mechanisms {}: translations {}, sliders {}, stable {}, neutral {}, unstable {}, lowest {:?}, normal error {:.2e}, top balance {:.1e}",
        m.count,
        m.translations,
        m.sliders,
        m.stable(),
        m.neutral(),
        m.unstable(),
        &m.curvature[..m.curvature.len().min(4)],
        m.normal_error,
        m.top_balance
    );
    assert_eq!(m.count, c.dof - c.rank, "{c:?}");
    assert_eq!(m.sliders, c.sliders);
    assert!(m.sliders <= m.translations, "{m:?}");
    let hysteresis = 2.0 * (0.5 * SIDE_TO_SIDE_LEAVE_DEG.to_radians()).sin();
    assert!(m.normal_error <= hysteresis, "{m:?}");
    assert!(m.top_balance.abs() < 1e-3, "{m:?}");
    assert!(m.stable() + m.translations <= m.count, "{m:?}");
    // All but a few mechanisms are translations or blocked at second order.
    assert!(
        m.count - m.translations - m.stable() <= m.count / 8,
        "{m:?}"
    );
    m
}

/// Gradient and Hessian of the gap of contact point `i` over the `n` coordinates
/// (x, y, angle of `a`, then of `b` if a particle) by central differences of the
/// narrow phase's gap (with the set's side-to-side history). Tries steps 1e-4, 1e-5
/// and 1e-6 until the point is found at every displaced position.
fn gap_derivatives(
    world: &World,
    contacts: &ContactSet,
    i: usize,
    n: usize,
) -> ([Real; 6], [[Real; 6]; 6]) {
    use grains::contact::narrow::{History, collide_persistent, collide_wall_persistent};
    let p = contacts.points[i];
    let b = &world.bodies;
    let (ia, ib) = (p.a as usize, p.b as usize);
    let hist = History::new(&contacts.points);
    let mut out = Vec::new();
    let mut gap = |d: &[Real; 6]| -> Option<Real> {
        out.clear();
        let pa = b.position[ia] + Vec2::new(d[0], d[1]);
        let aa = b.angle[ia] + d[2];
        if is_wall(p.b) {
            let wall = &world.walls[Side::of(p.b) as usize];
            collide_wall_persistent(&b.shape[ia], pa, aa, wall, p.a, 0.05, hist, &mut out);
        } else {
            let pb = b.position[ib] + Vec2::new(d[3], d[4]);
            let ab = b.angle[ib] + d[5];
            let (sa, sb) = (&b.shape[ia], &b.shape[ib]);
            collide_persistent(sa, pa, aa, sb, pb, ab, p.a, p.b, 0.05, hist, &mut out);
        }
        out.iter().find(|q| q.key == p.key).map(|q| q.gap)
    };
    let at = |terms: &[(usize, Real)]| {
        let mut d = [0.0; 6];
        for &(u, x) in terms {
            d[u] += x;
        }
        d
    };
    'step: for h in [1e-4, 1e-5, 1e-6] {
        let Some(g0) = gap(&[0.0; 6]) else { break };
        let (mut grad, mut hess) = ([0.0; 6], [[0.0; 6]; 6]);
        for u in 0..n {
            let (Some(gp), Some(gm)) = (gap(&at(&[(u, h)])), gap(&at(&[(u, -h)]))) else {
                continue 'step;
            };
            grad[u] = (gp - gm) / (2.0 * h);
            hess[u][u] = (gp - 2.0 * g0 + gm) / (h * h);
        }
        for (u, v) in (0..n).flat_map(|u| (0..u).map(move |v| (u, v))) {
            let mut sum = 0.0;
            for (su, sv) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
                let Some(g) = gap(&at(&[(u, su * h), (v, sv * h)])) else {
                    continue 'step;
                };
                sum += su * sv * g;
            }
            hess[u][v] = sum / (4.0 * h * h);
            hess[v][u] = hess[u][v];
        }
        return (grad, hess);
    }
    panic!(
        "contact point {:?} not found when its bodies move by 1e-6",
        p
    );
}
