//! Gauges (PROTOCOL.md §4), computed read-only from the state: stress tensors from
//! contacts and from walls, principal stresses and sin φ, packing fraction ρ, force-
//! bearing contacts, recursive rattler removal, coordination Z and Zc, friction
//! mobilisation M, contact kinds, strains, inertial number I and kinetic energy.
//!
//! Nothing here writes to the world or the contact set: measuring never changes a
//! trajectory. Forces come in as [`ContactForce`] per contact point, in the contact
//! frame: `normal ≥ 0` is the repulsive force acting on body `b` along `+n` (and on `a`
//! along `−n`), `tangent` acts on `b` along `perp(n)`; CD supplies impulses / dt.
//!
//! **Stress (choice, documented).** The contact stress is the Love–Weber average over
//! the area `V` inside the walls, `σ = (1/V) Σ f ⊗ ℓ`, with `ℓ` the centre-to-centre
//! branch vector for particle–particle contacts *and*, for particle–wall contacts, the
//! vector from the particle's centre to the contact point. Including the wall contacts
//! makes the identity with the boundary stress exact at static equilibrium; the
//! particle–particle sum alone misses a layer of half a grain along each wall, about
//! ⟨d⟩/W of the stress (3 % for N = 1 000). Sign: compression positive.
//!
//! **One step's stress is not an average.** Away from exact rest the identity with the
//! boundary stress misses the inertia term `Σ x_i ⊗ m_i a_i`, and in CD the forces of
//! a step are its impulses / dt, so the grains' velocity noise enters with the lever
//! arm of the whole frame. Steady-state values (sin φ*) are therefore means over many
//! steps.
//!
//! **Even at rest the contact stress need not be isotropic when the walls' is.** The
//! walls translate but cannot rotate, so they can hold a couple (the centres of
//! pressure on opposite walls need not line up), and the packing then carries the
//! matching shear stress σxy = σyx; [`wall_stress`] is diagonal by construction. It is a
//! boundary fluctuation and shrinks with N. (The figures for both: `benches/README.md`.)

pub use crate::contact::ContactForce;
use crate::contact::{ContactKind, ContactSet, pair_of_key};
use crate::math::{Real, Tensor2, Vec2, cross, perp, principal_values};
use crate::world::{Side, World, is_wall};
use serde::{Deserialize, Serialize};

/// Options of the contact-network gauges.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct NetworkOptions {
    /// A contact is force-bearing when its normal force exceeds this fraction of the
    /// mean normal force over all contacts with a positive force. Default 1e-4: well
    /// above the noise of an NLGS converged to 1.666e-4, far below any real force.
    pub force_threshold: Real,
    /// (choice) A particle is floating (a rattler) while it has fewer than this many
    /// force-bearing contacts (neighbours, walls included), removed recursively.
    pub rattler_min_contacts: usize,
}

impl Default for NetworkOptions {
    fn default() -> Self {
        NetworkOptions {
            force_threshold: 1e-4,
            rattler_min_contacts: 2,
        }
    }
}

/// The force network: which contacts carry force and which particles float.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Network {
    /// Per particle: true if floating (rattler) after recursive removal.
    pub rattler: Vec<bool>,
    /// Number of non-rattler particles.
    pub active_particles: usize,
    /// Force-bearing particle–particle neighbour pairs between non-rattlers.
    pub particle_pairs: usize,
    /// Force-bearing particle–wall pairs of non-rattlers.
    pub wall_pairs: usize,
    /// Force-bearing contact points (side-to-side and multiple trimer contacts count
    /// each point) between non-rattlers, particle–particle.
    pub particle_points: usize,
    /// Same, particle–wall.
    pub wall_points: usize,
    /// `Z`: mean force-bearing neighbours per non-rattler, particle–particle only.
    pub z: Real,
    /// `Z` counting walls as neighbours.
    pub z_with_walls: Real,
    /// `Zc`: mean force-bearing contact points per non-rattler, particle–particle only.
    pub zc: Real,
    /// `Zc` counting wall contact points.
    pub zc_with_walls: Real,
    /// Per-particle number of force-bearing neighbours (walls included), before removal.
    pub contacts_per_particle: Vec<u32>,
    /// Fractions of force-bearing particle–particle pairs of each kind, in the order
    /// point, side-to-side, simple, double, triple.
    pub kinds: [Real; 5],
    /// Independent cycles of the graph whose edges are the force-bearing side-to-side
    /// contacts (two points sharing a normal) between non-rattlers, particle–particle
    /// and particle–wall, all walls one node (they do not rotate). The two rows of a
    /// side-to-side contact differ by a pure relative-rotation row `L (ω_b − ω_a)`, and
    /// those rows sum to zero around a cycle: each cycle is one dependent constraint.
    /// So the independent constraints of a frictionless network are the force-bearing
    /// points minus this (checked against the rank of the contact Jacobian in the tests).
    pub flush_cycles: usize,
    /// Non-rattlers whose force-bearing normals are all parallel (to 1e-8 rad): a grain
    /// held between parallel faces, such as an elongated hexagon or a rounded-cap
    /// rectangle pressed on its two long sides. It can translate along the faces
    /// without changing any gap at first order (and at any order where one side of each
    /// contact is flat): one degree of freedom that no contact blocks, although the
    /// grain bears force and is no rattler. Each is one first-order mechanism, so a
    /// network with sliders is hypostatic by at least their number (checked against
    /// the contact Jacobian's null space in the tests).
    pub sliders: usize,
}

/// One pair's aggregated force state, for the network and for M.
struct PairForce {
    a: usize,
    b: u32,
    first: usize,
    count: usize,
    normal_sum: Real,
}

fn pairs_with_forces(contacts: &ContactSet, forces: &[ContactForce]) -> Vec<PairForce> {
    let pts = &contacts.points;
    let mut out = Vec::new();
    let mut i = 0;
    while i < pts.len() {
        let k = pair_of_key(pts[i].key);
        let mut j = i;
        let mut s = 0.0;
        while j < pts.len() && pair_of_key(pts[j].key) == k {
            s += forces[j].normal;
            j += 1;
        }
        out.push(PairForce {
            a: pts[i].a as usize,
            b: pts[i].b,
            first: i,
            count: j - i,
            normal_sum: s,
        });
        i = j;
    }
    out
}

/// Mean normal force over contact points with a positive normal force (0 if none).
pub fn mean_normal_force(forces: &[ContactForce]) -> Real {
    let (s, n) = forces
        .iter()
        .filter(|f| f.normal > 0.0)
        .fold((0.0, 0usize), |(s, n), f| (s + f.normal, n + 1));
    if n == 0 { 0.0 } else { s / n as Real }
}

/// The rattlers: particles removed recursively while they have fewer than `min`
/// force-bearing contacts, given each pair with whether it bears force and each
/// particle's count of bearing contacts (walls included).
fn rattlers<'a>(
    pairs: impl Iterator<Item = (&'a PairForce, &'a bool)> + Clone,
    mut degree: Vec<u32>,
    min: usize,
) -> Vec<bool> {
    let n = degree.len();
    // Adjacency of force-bearing particle–particle pairs, for recursive removal.
    let mut start = vec![0usize; n + 1];
    for (p, &fb) in pairs.clone() {
        if fb && !is_wall(p.b) {
            start[p.a + 1] += 1;
            start[p.b as usize + 1] += 1;
        }
    }
    for i in 0..n {
        start[i + 1] += start[i];
    }
    let mut adj = vec![0u32; start[n]];
    let mut fill = start.clone();
    for (p, &fb) in pairs.clone() {
        if fb && !is_wall(p.b) {
            adj[fill[p.a]] = p.b;
            fill[p.a] += 1;
            adj[fill[p.b as usize]] = p.a as u32;
            fill[p.b as usize] += 1;
        }
    }
    let mut rattler = vec![false; n];
    let mut stack: Vec<usize> = (0..n).filter(|&i| (degree[i] as usize) < min).collect();
    for &i in &stack {
        rattler[i] = true;
    }
    while let Some(i) = stack.pop() {
        for &j in &adj[start[i]..start[i + 1]] {
            let j = j as usize;
            if !rattler[j] {
                degree[j] -= 1;
                if (degree[j] as usize) < min {
                    rattler[j] = true;
                    stack.push(j);
                }
            }
        }
    }
    rattler
}

/// Builds the force network: force-bearing contacts, rattlers removed recursively,
/// coordination numbers and contact kinds.
pub fn network(
    world: &World,
    contacts: &ContactSet,
    forces: &[ContactForce],
    opts: &NetworkOptions,
) -> Network {
    let n = world.bodies.len();
    let threshold = opts.force_threshold * mean_normal_force(forces);
    let bearing_point = |i: usize| forces[i].normal > threshold;
    let pairs = pairs_with_forces(contacts, forces);
    let bearing: Vec<bool> = pairs.iter().map(|p| p.normal_sum > threshold).collect();
    let mut degree = vec![0u32; n];
    for (p, &fb) in pairs.iter().zip(&bearing) {
        if fb {
            degree[p.a] += 1;
            if !is_wall(p.b) {
                degree[p.b as usize] += 1;
            }
        }
    }
    let contacts_per_particle = degree.clone();
    let rattler = rattlers(
        pairs.iter().zip(&bearing),
        degree,
        opts.rattler_min_contacts,
    );
    let active = rattler.iter().filter(|r| !**r).count();
    let mut net = Network {
        active_particles: active,
        contacts_per_particle,
        ..Default::default()
    };
    let mut kind_count = [0usize; 5];
    let families = |id: u32| (!is_wall(id)).then(|| world.bodies.shape[id as usize].family());
    // Union–find over the particles plus one node (index n) for the walls: cycles =
    // edges − nodes + components of the side-to-side graph.
    let mut root: Vec<usize> = (0..=n).collect();
    fn find(root: &mut [usize], mut x: usize) -> usize {
        while root[x] != x {
            root[x] = root[root[x]];
            x = root[x];
        }
        x
    }
    let mut flush_edges = 0usize;
    let mut flush_merges = 0usize;
    // Sliders: per particle, the first bearing normal met and whether every other one
    // is parallel to it (|sin| ≤ 1e-8).
    let mut first_normal: Vec<Option<Vec2>> = vec![None; n];
    let mut parallel = vec![true; n];
    let mut see = |i: usize, normal: Vec2| match first_normal[i] {
        None => first_normal[i] = Some(normal),
        Some(m) => parallel[i] &= cross(m, normal).abs() <= 1e-8,
    };
    for (p, &fb) in pairs.iter().zip(&bearing) {
        if !fb || rattler[p.a] || (!is_wall(p.b) && rattler[p.b as usize]) {
            continue;
        }
        for i in (p.first..p.first + p.count).filter(|&i| bearing_point(i)) {
            see(p.a, contacts.points[i].normal);
            if !is_wall(p.b) {
                see(p.b as usize, contacts.points[i].normal);
            }
        }
        let points = (p.first..p.first + p.count)
            .filter(|&i| bearing_point(i))
            .count()
            .max(1);
        let trimer = families(p.a as u32) == Some(crate::shape::Family::Trimer)
            || families(p.b) == Some(crate::shape::Family::Trimer);
        if ContactKind::classify(points, trimer) == ContactKind::SideToSide {
            let (u, v) = (p.a, if is_wall(p.b) { n } else { p.b as usize });
            flush_edges += 1;
            let (ru, rv) = (find(&mut root, u), find(&mut root, v));
            if ru != rv {
                root[ru] = rv;
                flush_merges += 1;
            }
        }
        if is_wall(p.b) {
            net.wall_pairs += 1;
            net.wall_points += points;
        } else {
            net.particle_pairs += 1;
            net.particle_points += points;
            let k = match ContactKind::classify(points, trimer) {
                ContactKind::Point => 0,
                ContactKind::SideToSide => 1,
                ContactKind::Simple => 2,
                ContactKind::Double => 3,
                ContactKind::Triple => 4,
            };
            kind_count[k] += 1;
        }
    }
    if active > 0 {
        let na = active as Real;
        net.z = 2.0 * net.particle_pairs as Real / na;
        net.z_with_walls = (2.0 * net.particle_pairs as Real + net.wall_pairs as Real) / na;
        net.zc = 2.0 * net.particle_points as Real / na;
        net.zc_with_walls = (2.0 * net.particle_points as Real + net.wall_points as Real) / na;
    }
    // Each edge either merges two components or closes a cycle.
    net.flush_cycles = flush_edges - flush_merges;
    net.sliders = (0..n)
        .filter(|&i| !rattler[i] && first_normal[i].is_some() && parallel[i])
        .count();
    let total: usize = kind_count.iter().sum();
    if total > 0 {
        for (k, c) in net.kinds.iter_mut().zip(kind_count) {
            *k = c as Real / total as Real;
        }
    }
    net.rattler = rattler;
    net
}

/// The Love–Weber contact stress over the area inside the walls (force / length in
/// 2D, compression positive); see the module header for the wall-contact choice.
pub fn stress_tensor(world: &World, contacts: &ContactSet, forces: &[ContactForce]) -> Tensor2 {
    let pos = &world.bodies.position;
    let mut s = Tensor2::zeros();
    for (p, f) in contacts.points.iter().zip(forces) {
        if f.normal == 0.0 && f.tangent == 0.0 {
            continue;
        }
        let force = p.normal * f.normal + perp(p.normal) * f.tangent;
        let branch = if is_wall(p.b) {
            p.point - pos[p.a as usize]
        } else {
            pos[p.b as usize] - pos[p.a as usize]
        };
        s += force * branch.transpose();
    }
    s / world.frame_area()
}

/// The stress on the boundary from the wall reactions (force / length, compression
/// positive): `σxx = F_lateral / H`, `σyy = F_vertical / W`, the forces averaged over the
/// two opposite walls.
pub fn wall_stress(world: &World) -> Tensor2 {
    let r = |s: Side| world.wall(s).reaction;
    let fx = 0.5 * (r(Side::Right) - r(Side::Left));
    let fy = 0.5 * (r(Side::Top) - r(Side::Bottom));
    Tensor2::new(
        fx / world.frame_height(),
        0.0,
        0.0,
        fy / world.frame_width(),
    )
}

/// Shear strength `sin φ = (σ1 − σ2)/(σ1 + σ2)`; 0 when the mean stress is not positive.
pub fn sin_phi(s: &Tensor2) -> Real {
    let (s1, s2) = principal_values(s);
    if s1 + s2 > 0.0 {
        (s1 - s2) / (s1 + s2)
    } else {
        0.0
    }
}

/// Packing fraction `ρ = Σ Vp / V`, `V` the area inside the walls.
pub fn packing_fraction(world: &World) -> Real {
    world.bodies.shape.iter().map(|s| s.area()).sum::<Real>() / world.frame_area()
}

/// Friction mobilisation `M = ⟨|f_t| / (μ f_n)⟩` over force-bearing contacts between
/// non-rattlers. Points of one pair that share a normal (side-to-side) are combined into
/// their resultant; a trimer's points (each with its own normal) count separately.
/// `None` when μ = 0 (M is undefined) or no contact bears force.
pub fn friction_mobilization(
    contacts: &ContactSet,
    forces: &[ContactForce],
    net: &Network,
    mu: Real,
    threshold_fraction: Real,
) -> Option<Real> {
    if mu <= 0.0 {
        return None;
    }
    let threshold = threshold_fraction * mean_normal_force(forces);
    let pts = &contacts.points;
    let (mut sum, mut count) = (0.0, 0usize);
    let mut i = 0;
    while i < pts.len() {
        let mut j = i + 1;
        let (mut fnn, mut ft) = (forces[i].normal, forces[i].tangent);
        while j < pts.len()
            && pair_of_key(pts[j].key) == pair_of_key(pts[i].key)
            && (pts[j].normal - pts[i].normal).norm() < 1e-9
        {
            fnn += forces[j].normal;
            ft += forces[j].tangent;
            j += 1;
        }
        let (a, b) = (pts[i].a as usize, pts[i].b);
        let floating = net.rattler.get(a).copied().unwrap_or(false)
            || (!is_wall(b) && net.rattler.get(b as usize).copied().unwrap_or(false));
        if !is_wall(b) && !floating && fnn > threshold {
            sum += ft.abs() / (mu * fnn);
            count += 1;
        }
        i = j;
    }
    (count > 0).then(|| sum / count as Real)
}

/// Kinetic energy of the particles, translational plus rotational (mass · length² / time²).
pub fn kinetic_energy(world: &World) -> Real {
    let b = &world.bodies;
    (0..b.len())
        .map(|i| {
            0.5 * b.mass[i] * b.velocity[i].norm_squared()
                + 0.5 * b.inertia[i] * b.spin[i] * b.spin[i]
        })
        .sum()
}

/// Strains of the frame relative to a reference frame size `(W0, H0)`, compression
/// positive: `εxx = (W0 − W)/W0`, `εyy = (H0 − H)/H0`, `εq = εyy − εxx`, and the
/// volumetric strain `εv = (V0 − V)/V0` (negative when the packing dilates).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Strains {
    /// Horizontal strain.
    pub xx: Real,
    /// Vertical strain.
    pub yy: Real,
    /// Deviatoric strain εyy − εxx.
    pub q: Real,
    /// Volumetric strain.
    pub v: Real,
}

/// The strains of `world`'s frame relative to `reference = (W0, H0)`.
pub fn strains(world: &World, reference: (Real, Real)) -> Strains {
    let (w0, h0) = reference;
    let (w, h) = (world.frame_width(), world.frame_height());
    let xx = (w0 - w) / w0;
    let yy = (h0 - h) / h0;
    Strains {
        xx,
        yy,
        q: yy - xx,
        v: (w0 * h0 - w * h) / (w0 * h0),
    }
}

/// Inertial number `I = ε̇ ⟨d⟩ √(ρs / p)`: the ratio of the time a grain needs to
/// rearrange under pressure `p` to the time of the imposed deformation. Quasi-static
/// below about 1e-3.
pub fn inertial_number(
    strain_rate: Real,
    mean_diameter: Real,
    density: Real,
    pressure: Real,
) -> Real {
    if pressure <= 0.0 {
        return Real::INFINITY;
    }
    strain_rate.abs() * mean_diameter * (density / pressure).sqrt()
}

/// All gauges of one state, as shown live and written to the metrics CSV.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Gauges {
    /// Contact (Love–Weber) stress tensor.
    pub stress: [Real; 4],
    /// Boundary stress from the walls, (σxx, σyy).
    pub wall_stress: (Real, Real),
    /// Principal stresses (σ1, σ2) of the contact stress.
    pub principal: (Real, Real),
    /// sin φ of the contact stress.
    pub sin_phi: Real,
    /// sin φ of the wall stress (σ1, σ2 = the larger and smaller of σxx, σyy).
    pub sin_phi_walls: Real,
    /// Packing fraction ρ.
    pub packing_fraction: Real,
    /// Coordination Z (force-bearing neighbours per non-rattler, no walls).
    pub z: Real,
    /// Z with wall contacts.
    pub z_with_walls: Real,
    /// Zc (force-bearing contact points per non-rattler, no walls).
    pub zc: Real,
    /// Fraction of particles that float.
    pub rattler_fraction: Real,
    /// Friction mobilisation M (None when μ = 0).
    pub mobilization: Option<Real>,
    /// Contact kind fractions (point, side-to-side, simple, double, triple).
    pub kinds: [Real; 5],
    /// Kinetic energy.
    pub kinetic_energy: Real,
}

impl Gauges {
    /// Computes every gauge from the state and the contact forces.
    pub fn compute(
        world: &World,
        contacts: &ContactSet,
        forces: &[ContactForce],
        mu: Real,
        opts: &NetworkOptions,
    ) -> Gauges {
        let s = stress_tensor(world, contacts, forces);
        let ws = wall_stress(world);
        let net = network(world, contacts, forces, opts);
        let n = world.bodies.len().max(1) as Real;
        Gauges {
            stress: [s[(0, 0)], s[(0, 1)], s[(1, 0)], s[(1, 1)]],
            wall_stress: (ws[(0, 0)], ws[(1, 1)]),
            principal: principal_values(&s),
            sin_phi: sin_phi(&s),
            sin_phi_walls: sin_phi(&ws),
            packing_fraction: packing_fraction(world),
            z: net.z,
            z_with_walls: net.z_with_walls,
            zc: net.zc,
            rattler_fraction: (world.bodies.len() - net.active_particles) as Real / n,
            mobilization: friction_mobilization(contacts, forces, &net, mu, opts.force_threshold),
            kinds: net.kinds,
            kinetic_energy: kinetic_energy(world),
        }
    }
}

/// The isostatic count of a frictionless packing (PROTOCOL.md §5, Roux 2000): a rigid
/// frictionless packing at equilibrium has as many independent contact constraints as
/// degrees of freedom, so `ratio → 1` (below 1 for hypostatic shapes such as B).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct IsostaticCount {
    /// Force-bearing contact points of the non-rattlers, particle–particle plus
    /// particle–wall (a side-to-side contact counts two).
    pub contacts: usize,
    /// Cycles of side-to-side contacts, each one dependent constraint (see
    /// [`Network::flush_cycles`]; hexagons with sides at multiples of 60° close many).
    pub flush_cycles: usize,
    /// Independent constraints: `contacts − flush_cycles`.
    pub independent: usize,
    /// Degrees of freedom they block: 2 per non-rattler disk (a frictionless disk's
    /// spin is free and touches nothing) or 3 per other non-rattler, plus one per
    /// pressure-driven wall.
    pub dof: usize,
    /// `independent / dof`.
    pub ratio: Real,
    /// Non-rattlers held between parallel faces, each free to slide along them: one
    /// degree of freedom that no contact blocks, so one missing constraint each (see
    /// [`Network::sliders`]). Elongated hexagons (D) have many.
    pub sliders: usize,
}

impl IsostaticCount {
    /// Counts a state: `forces[k]` belongs to `contacts.points[k]`, `opts` decide the
    /// force-bearing contacts and the rattlers. A packing of disks only counts 2
    /// degrees of freedom per grain.
    pub fn of(
        world: &World,
        contacts: &ContactSet,
        forces: &[ContactForce],
        opts: &NetworkOptions,
    ) -> IsostaticCount {
        let net = network(world, contacts, forces, opts);
        let disks = world
            .bodies
            .shape
            .iter()
            .all(|s| s.family() == crate::shape::Family::Disk);
        let walls = world
            .walls
            .iter()
            .filter(|w| matches!(w.drive, crate::world::Drive::Pressure(_)))
            .count();
        let contacts = net.particle_points + net.wall_points;
        let independent = contacts - net.flush_cycles;
        let dof = if disks { 2 } else { 3 } * net.active_particles + walls;
        IsostaticCount {
            contacts,
            flush_cycles: net.flush_cycles,
            independent,
            dof,
            ratio: independent as Real / dof.max(1) as Real,
            sliders: net.sliders,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::{ContactPoint, point_key};
    use crate::math::Vec2;
    use crate::packing::Packing;
    use crate::shape::{Family, Shape};

    fn two_disks_between_walls() -> (World, ContactSet) {
        // Two unit disks side by side between the left and right walls, pressed together.
        let s = Shape::new(Family::Disk, 0.0, 1.0).unwrap();
        let p = Packing {
            shapes: vec![s.clone(), s],
            centres: vec![Vec2::new(1.0, 1.0), Vec2::new(3.0, 1.0)],
            angles: vec![0.0, 0.0],
            width: 4.0,
            height: 2.0,
        };
        let mut w = World::enclosing(
            &p.shapes,
            &p.centres,
            &p.angles,
            (p.width, p.height),
            1.0,
            0,
        );
        let f = 2.0;
        w.walls[Side::Right as usize].reaction = f;
        w.walls[Side::Left as usize].reaction = -f;
        let pt = |a, b, n: Vec2, x: Vec2| ContactPoint {
            a,
            b,
            key: point_key(a, b, 0, 0),
            normal: n,
            point: x,
            gap: 0.0,
        };
        let set = ContactSet {
            points: vec![
                pt(0, 1, Vec2::x(), Vec2::new(2.0, 1.0)),
                pt(0, Side::Left.id(), -Vec2::x(), Vec2::new(0.0, 1.0)),
                pt(1, Side::Right.id(), Vec2::x(), Vec2::new(4.0, 1.0)),
            ],
            state: vec![Default::default(); 3],
        };
        (w, set)
    }

    #[test]
    fn contact_stress_equals_wall_stress_for_a_chain_in_equilibrium() {
        let (w, set) = two_disks_between_walls();
        let forces = vec![
            ContactForce {
                normal: 2.0,
                tangent: 0.0,
            };
            3
        ];
        let s = stress_tensor(&w, &set, &forces);
        let ws = wall_stress(&w);
        assert!((s[(0, 0)] - ws[(0, 0)]).abs() < 1e-14, "{s} vs {ws}");
        assert!((s[(0, 0)] - 1.0).abs() < 1e-14); // F / H = 2 / 2
        assert!(sin_phi(&s) > 0.999);
    }

    #[test]
    fn a_chain_of_two_has_no_non_rattlers_with_the_default_rule_of_two() {
        let (w, set) = two_disks_between_walls();
        let forces = vec![
            ContactForce {
                normal: 1.0,
                tangent: 0.0,
            };
            3
        ];
        let net = network(&w, &set, &forces, &NetworkOptions::default());
        // Each disk has two force-bearing contacts (the other disk and a wall).
        assert_eq!(net.active_particles, 2);
        assert_eq!(net.z, 1.0);
        assert_eq!(net.z_with_walls, 2.0);
        let opts = NetworkOptions {
            rattler_min_contacts: 3,
            ..Default::default()
        };
        assert_eq!(network(&w, &set, &forces, &opts).active_particles, 0);
    }

    #[test]
    fn grains_whose_bearing_normals_are_parallel_are_sliders() {
        let (w, mut set) = two_disks_between_walls();
        let one = ContactForce {
            normal: 1.0,
            tangent: 0.0,
        };
        // The chain's normals are all horizontal: each disk can slide vertically.
        let net = network(&w, &set, &[one; 3], &NetworkOptions::default());
        assert_eq!(net.sliders, 2);
        // Disk 0 also rests on the bottom wall: only disk 1 can still slide.
        set.points.push(ContactPoint {
            a: 0,
            b: Side::Bottom.id(),
            key: point_key(0, Side::Bottom.id(), 0, 0),
            normal: -Vec2::y(),
            point: Vec2::new(1.0, 0.0),
            gap: 0.0,
        });
        set.state.push(Default::default());
        let mut order: Vec<usize> = (0..set.points.len()).collect();
        order.sort_by_key(|&i| set.points[i].key);
        set.points = order.iter().map(|&i| set.points[i]).collect();
        let net = network(&w, &set, &[one; 4], &NetworkOptions::default());
        assert_eq!(net.sliders, 1);
        // A force below the bearing threshold does not count.
        let mut forces = [one; 4];
        let bottom = set
            .points
            .iter()
            .position(|p| p.b == Side::Bottom.id())
            .unwrap();
        forces[bottom].normal = 1e-9;
        assert_eq!(
            network(&w, &set, &forces, &NetworkOptions::default()).sliders,
            2
        );
    }

    #[test]
    fn mobilization_is_undefined_without_friction() {
        let (w, set) = two_disks_between_walls();
        let forces = vec![
            ContactForce {
                normal: 1.0,
                tangent: 0.25,
            };
            3
        ];
        let net = network(&w, &set, &forces, &NetworkOptions::default());
        assert_eq!(friction_mobilization(&set, &forces, &net, 0.0, 1e-4), None);
        let m = friction_mobilization(&set, &forces, &net, 0.5, 1e-4).unwrap();
        assert!((m - 0.5).abs() < 1e-14);
    }

    #[test]
    fn inertial_number_scales_as_documented() {
        assert!((inertial_number(1e-3, 1.0, 1.0, 1.0) - 1e-3).abs() < 1e-18);
        assert!((inertial_number(1e-3, 1.0, 4.0, 1.0) - 2e-3).abs() < 1e-18);
    }
}
