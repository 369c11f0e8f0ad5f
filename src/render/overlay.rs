//! The per-particle and per-contact quantities of one mechanical state, computed once
//! from a [`World`], its [`ContactSet`] and the contact forces, for every output that
//! shows them: the [`Overlay`] of a picture ([`StateOverlay::overlay`]) and the
//! ParaView export ([`super::vtk`]). Both read the same numbers, so a PNG and a VTK
//! file of one state cannot disagree.
//!
//! It needs nothing but the state (no `Simulation`): a live run, a session frame or a
//! test's hand-made contact set all work. It reads, never writes, the state, and it
//! draws nothing (that is `draw` and the rest of `render`).
//!
//! **Particle pressure (choice).** `p_i = tr(σ_i) / 2`, with `σ_i` the Love–Weber stress
//! of particle `i` over its own area `A_i`:
//! `σ_i = −(1/A_i) Σ_c F_c ⊗ r_c`, the sum over the contact points of `i`, `F_c` the
//! force on `i` at the point and `r_c` the vector from `i`'s centre to the point
//! (compression positive; unit force / length, as the packing's stress). Summed over
//! particles, `Σ A_i σ_i` is exactly the packing's contact stress `σ V` of
//! `measure::stress_tensor` (wall contacts included), so `p / ⟨p⟩` maps how the mean
//! stress is shared. Unlike `Σ f_n`, it weighs each force by its lever arm and
//! divides by the area, so large and small particles compare fairly.
//!
//! **Contacts.** Rattlers and contact counts are those of `measure::network` (the
//! counts: force-bearing neighbours, walls included, before rattler removal). A pair's
//! normal force is the sum of its points' normal forces (for single points and
//! side-to-side pairs, which share one normal, this is the magnitude of the resultant
//! normal force; for a trimer's double or triple contact it adds the loads of the
//! touching lobes).

use crate::contact::{ContactForce, ContactKind, ContactSet};
use crate::draw::{ForceSegment, Overlay, PackingView};
use crate::math::{Real, Vec2, perp};
use crate::measure::{NetworkOptions, network};
use crate::world::{BodyId, Side, World, is_wall};

/// One pair of touching bodies, its points combined.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairData {
    /// First body (a particle index).
    pub a: BodyId,
    /// Second body: a particle with a larger index, or a wall (`world::WALL_BASE + side`).
    pub b: BodyId,
    /// The pair's kind (point, side-to-side, trimer simple / double / triple).
    pub kind: ContactKind,
    /// Number of contact points of the pair.
    pub points: usize,
    /// Centre of `a` (length).
    pub from: Vec2,
    /// Centre of `b`, or for a wall the pair's contact point (the points weighted by
    /// their normal forces; their plain mean when the pair carries none) (length).
    pub to: Vec2,
    /// Sum of the points' normal forces, ≥ 0 when repulsive (force).
    pub normal_force: Real,
    /// Magnitude of the resultant tangential force, `|Σ f_t perp(n)|` (force).
    pub tangential_force: Real,
    /// Resultant force on `b` (normal and tangential parts of every point) (force).
    pub force: Vec2,
}

impl PairData {
    /// True for a particle–wall pair.
    pub fn is_wall(&self) -> bool {
        is_wall(self.b)
    }

    /// Length of the branch vector `to − from` (length).
    pub fn branch_length(&self) -> Real {
        (self.to - self.from).norm()
    }
}

/// The quantities of one state that pictures and exports show (see the module header
/// for their definitions). Per-particle vectors follow the world's particle order;
/// pairs follow the contact set's key order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StateOverlay {
    /// Particle pressure `tr(σ_i)/2` (force / length).
    pub pressure: Vec<Real>,
    /// True for a rattler.
    pub rattlers: Vec<bool>,
    /// Force-bearing neighbours of each particle, walls included.
    pub contacts: Vec<u32>,
    /// Every touching pair (whether or not it carries force).
    pub pairs: Vec<PairData>,
    /// One force segment per pair, in the order of [`StateOverlay::pairs`].
    pub forces: Vec<ForceSegment>,
}

/// The label of [`StateOverlay::contacts`] in legends.
pub const CONTACTS_LABEL: &str = "force-bearing contacts per particle, walls included";

impl StateOverlay {
    /// Computes the quantities of a state. `forces[k]` is the force at
    /// `contacts.points[k]` (as `Simulation::contact_forces` gives them); `opts` are the
    /// network options that decide force-bearing contacts and rattlers.
    ///
    /// # Panics
    /// If `forces` and `contacts.points` differ in length.
    pub fn compute(
        world: &World,
        contacts: &ContactSet,
        forces: &[ContactForce],
        opts: &NetworkOptions,
    ) -> StateOverlay {
        assert_eq!(
            forces.len(),
            contacts.points.len(),
            "one force per contact point"
        );
        let b = &world.bodies;
        let n = b.len();
        let mut pressure = vec![0.0; n];
        for (p, f) in contacts.points.iter().zip(forces) {
            let on_b = p.normal * f.normal + perp(p.normal) * f.tangent;
            let a = p.a as usize;
            // F on a is −on_b; −(−on_b)·r_a = on_b·r_a.
            pressure[a] += on_b.dot(&(p.point - b.position[a]));
            if !is_wall(p.b) {
                let j = p.b as usize;
                pressure[j] -= on_b.dot(&(p.point - b.position[j]));
            }
        }
        for (p, s) in pressure.iter_mut().zip(&b.shape) {
            *p /= 2.0 * s.area();
        }
        let net = network(world, contacts, forces, opts);
        let mut pairs = Vec::new();
        for pair in contacts.pairs(world) {
            let range = pair.first..pair.first + pair.count;
            let pts = &contacts.points[range.clone()];
            let fs = &forces[range];
            let normal_force: Real = fs.iter().map(|f| f.normal).sum();
            let tangential: Vec2 = pts
                .iter()
                .zip(fs)
                .map(|(p, f)| perp(p.normal) * f.tangent)
                .sum();
            let force: Vec2 = pts
                .iter()
                .zip(fs)
                .map(|(p, f)| p.normal * f.normal)
                .sum::<Vec2>()
                + tangential;
            let from = b.position[pair.a as usize];
            let to = if is_wall(pair.b) {
                let w: Real = fs.iter().map(|f| f.normal.max(0.0)).sum();
                if w > 0.0 {
                    pts.iter()
                        .zip(fs)
                        .map(|(p, f)| p.point * f.normal.max(0.0))
                        .sum::<Vec2>()
                        / w
                } else {
                    pts.iter().map(|p| p.point).sum::<Vec2>() / pts.len() as Real
                }
            } else {
                b.position[pair.b as usize]
            };
            pairs.push(PairData {
                a: pair.a,
                b: pair.b,
                kind: pair.kind,
                points: pair.count,
                from,
                to,
                normal_force,
                tangential_force: tangential.norm(),
                force,
            });
        }
        let forces = pairs
            .iter()
            .map(|p| ForceSegment {
                a: p.from,
                b: p.to,
                normal_force: p.normal_force,
                side_to_side: p.kind == ContactKind::SideToSide,
            })
            .collect();
        StateOverlay {
            pressure,
            rattlers: net.rattler,
            contacts: net.contacts_per_particle,
            pairs,
            forces,
        }
    }

    /// The picture overlay borrowing these quantities (every colour mode served).
    pub fn overlay(&self) -> Overlay<'_> {
        Overlay {
            pressure: Some(&self.pressure),
            rattlers: Some(&self.rattlers),
            contacts: Some(&self.contacts),
            contacts_label: Some(CONTACTS_LABEL),
            forces: Some(&self.forces),
            highlight: None,
        }
    }

    /// Number of particle–wall pairs (the extra points of a VTK export).
    pub fn wall_pairs(&self) -> usize {
        self.pairs.iter().filter(|p| p.is_wall()).count()
    }
}

/// The picture's view of a world: its particles and the inner frame of its walls.
pub fn world_view(world: &World) -> PackingView<'_> {
    let b = &world.bodies;
    PackingView {
        shapes: &b.shape,
        centres: &b.position,
        angles: &b.angle,
        frame_min: Vec2::new(
            world.wall(Side::Left).coordinate,
            world.wall(Side::Bottom).coordinate,
        ),
        frame_max: Vec2::new(
            world.wall(Side::Right).coordinate,
            world.wall(Side::Top).coordinate,
        ),
    }
}
