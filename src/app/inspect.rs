//! The inspector and the picture's colour mode: which grain is selected, what the
//! explorer says of it (family, η, R, position, velocity, pressure, rattler, and each
//! contact with its forces and friction mobilisation), how a click or a key picks one,
//! and what happens to the selection when the packing changes under it.
//!
//! It reads the newest state and the overlay the worker computed with it
//! (`render::overlay::StateOverlay`, the numbers the PNG and VTK outputs show); it
//! computes no physics of its own. A selection is a particle index: re-inscription
//! keeps the particles' indices (each grain replaces the reference disk of the same
//! index), and a terminal resize does not touch the model, so the selection follows
//! the grain through both; a new packing with fewer particles clears it and says so.

use super::model::{Latest, Level, Model};
use crate::contact::ContactKind;
use crate::draw::{ColourMode, ForceSegment};
use crate::math::{Real, Vec2, rotate};
use crate::shape::Family;
use crate::sim::Snapshot;
use crate::world::{Side, WALL_BASE};

/// What a grain touches.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Neighbour {
    /// Another grain (its index).
    Grain(usize),
    /// A wall.
    Wall(Side),
}

/// One contact of the selected grain: a touching pair, its points combined.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactFacts {
    /// What it touches.
    pub other: Neighbour,
    /// The pair's kind (point, side-to-side, trimer simple / double / triple).
    pub kind: ContactKind,
    /// Contact points of the pair.
    pub points: usize,
    /// Sum of the points' normal forces (force).
    pub normal_force: Real,
    /// Magnitude of the resultant tangential force (force).
    pub tangential_force: Real,
    /// Friction mobilisation |f_t| / (μ f_n) of the pair; `None` without friction or
    /// without a normal force.
    pub mobilization: Option<Real>,
}

/// What the inspector shows of one grain.
#[derive(Clone, Debug, PartialEq)]
pub struct GrainFacts {
    /// The grain's index.
    pub index: usize,
    /// Its family.
    pub family: Family,
    /// Its η.
    pub eta: Real,
    /// Its circumradius R (⟨d⟩).
    pub radius: Real,
    /// Its centre (⟨d⟩).
    pub position: Vec2,
    /// Its velocity (⟨d⟩ / t0).
    pub velocity: Vec2,
    /// Its angular velocity (rad / t0).
    pub spin: Real,
    /// Its pressure tr(σ_i)/2 (force / length, the packing's stress unit), if the
    /// state came with its contacts.
    pub pressure: Option<Real>,
    /// Whether it carries no load, if known.
    pub rattler: Option<bool>,
    /// Its contacts, strongest normal force first.
    pub contacts: Vec<ContactFacts>,
}

/// The facts of grain `i` in a state, `None` if it has no such grain.
pub fn grain_facts(l: &Latest, i: usize) -> Option<GrainFacts> {
    let s = &l.snapshot;
    let shape = s.shapes.get(i)?;
    let mut contacts = Vec::new();
    if let Some(o) = &l.overlay {
        for p in &o.pairs {
            let other = if p.a as usize == i {
                if p.b >= WALL_BASE {
                    Neighbour::Wall(Side::of(p.b))
                } else {
                    Neighbour::Grain(p.b as usize)
                }
            } else if p.b as usize == i && p.b < WALL_BASE {
                Neighbour::Grain(p.a as usize)
            } else {
                continue;
            };
            let mu = s
                .friction
                .map_or(0.0, |f| f.mu(matches!(other, Neighbour::Wall(_))));
            contacts.push(ContactFacts {
                other,
                kind: p.kind,
                points: p.points,
                normal_force: p.normal_force,
                tangential_force: p.tangential_force,
                mobilization: (mu > 0.0 && p.normal_force > 0.0)
                    .then(|| p.tangential_force / (mu * p.normal_force)),
            });
        }
    }
    contacts.sort_by(|a, b| b.normal_force.total_cmp(&a.normal_force));
    Some(GrainFacts {
        index: i,
        family: shape.family(),
        eta: shape.eta(),
        radius: shape.circumradius(),
        position: s.positions[i],
        velocity: s.velocities.get(i).copied().unwrap_or_else(Vec2::zeros),
        spin: s.spins.get(i).copied().unwrap_or(0.0),
        pressure: l.overlay.as_ref().and_then(|o| o.pressure.get(i).copied()),
        rattler: l.overlay.as_ref().and_then(|o| o.rattlers.get(i).copied()),
        contacts,
    })
}

/// The segments the picture highlights for grain `i`: one per contact, from its
/// centre to the neighbour's (or to the contact point on a wall).
pub fn contact_segments(l: &Latest, i: usize) -> Vec<ForceSegment> {
    let Some(o) = &l.overlay else {
        return Vec::new();
    };
    o.pairs
        .iter()
        .zip(&o.forces)
        .filter(|(p, _)| p.a as usize == i || (p.b < WALL_BASE && p.b as usize == i))
        .map(|(_, f)| *f)
        .collect()
}

/// The grain whose outline contains the world point `p`, if any (the one whose centre
/// is nearest when outlines overlap by their tolerance).
pub fn grain_at(s: &Snapshot, p: Vec2) -> Option<usize> {
    (0..s.shapes.len())
        .filter(|&i| {
            let d = p - s.positions[i];
            d.norm() <= s.shapes[i].circumradius() && s.shapes[i].contains(rotate(d, -s.angles[i]))
        })
        .min_by(|&a, &b| {
            (p - s.positions[a])
                .norm()
                .total_cmp(&(p - s.positions[b]).norm())
        })
}

/// The grains in reading order (rows of one mean diameter from the top, left to
/// right in each), the order the selection keys walk.
pub fn reading_order(s: &Snapshot) -> Vec<usize> {
    let n = s.shapes.len();
    if n == 0 {
        return Vec::new();
    }
    let d = 2.0 * s.shapes.iter().map(|x| x.circumradius()).sum::<Real>() / n as Real;
    let row = |i: usize| ((s.frame_max.y - s.positions[i].y) / d).floor() as i64;
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| {
        row(a)
            .cmp(&row(b))
            .then(s.positions[a].x.total_cmp(&s.positions[b].x))
    });
    order
}

fn describe(m: &Model, i: usize) -> String {
    match m.latest.as_ref().and_then(|l| grain_facts(l, i)) {
        Some(g) => format!(
            "grain {i} selected: {} contacts{} — n N walk, Esc clears",
            g.contacts.len(),
            if g.rattler == Some(true) {
                ", a rattler"
            } else {
                ""
            }
        ),
        None => format!("grain {i} selected"),
    }
}

/// Selects the next (or previous) grain in reading order.
pub fn step_selection(m: &mut Model, forward: bool) {
    let Some(l) = &m.latest else {
        m.say(Level::Warning, "no packing yet to select a grain in");
        return;
    };
    let order = reading_order(&l.snapshot);
    if order.is_empty() {
        return;
    }
    let next = match m.selected.and_then(|s| order.iter().position(|&i| i == s)) {
        Some(k) if forward => order[(k + 1) % order.len()],
        Some(k) => order[(k + order.len() - 1) % order.len()],
        None if forward => order[0],
        None => order[order.len() - 1],
    };
    m.selected = Some(next);
    m.say(Level::Info, describe(m, next));
}

/// Selects the grain under a world point (a click on the packing); a point on no
/// grain leaves the selection as it is.
pub fn select_at(m: &mut Model, p: Vec2) {
    let Some(i) = m.latest.as_ref().and_then(|l| grain_at(&l.snapshot, p)) else {
        return;
    };
    m.selected = Some(i);
    m.say(Level::Info, describe(m, i));
}

/// Clears the selection (Esc).
pub fn clear_selection(m: &mut Model) {
    if m.selected.take().is_some() {
        m.say(Level::Info, "selection cleared");
    }
}

/// Keeps the selection valid for a new state: cleared, with a message, when the
/// packing no longer has the grain.
pub fn follow(m: &mut Model) {
    let (Some(i), Some(l)) = (m.selected, &m.latest) else {
        return;
    };
    let n = l.snapshot.shapes.len();
    if i >= n {
        m.selected = None;
        m.say(
            Level::Warning,
            format!("selection cleared: grain {i} is gone (the packing has {n} grains)"),
        );
    }
}

/// The next colour mode of the picture (family, pressure, rattlers, contacts, force
/// chains, as the snapshots' `--mode`).
pub fn cycle_colour(m: &mut Model) {
    let all = ColourMode::ALL;
    let k = all.iter().position(|&c| c == m.colour).unwrap_or(0);
    m.colour = all[(k + 1) % all.len()];
    m.say(
        Level::Info,
        format!("colours: {} (v for the next)", colour_text(m.colour)),
    );
}

/// What a colour mode shows, in a few words.
pub fn colour_text(c: ColourMode) -> &'static str {
    match c {
        ColourMode::Family => "by family",
        ColourMode::Pressure => "grain pressure p/⟨p⟩",
        ColourMode::Rattlers => "rattlers",
        ColourMode::Contacts => "contacts per grain",
        ColourMode::ForceChains => "force chains",
    }
}
