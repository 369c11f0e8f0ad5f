//! Contact detection and the persistent contact set.
//!
//! * [`broad`]: a uniform grid over the particles; candidate particle pairs in a
//!   deterministic order. The walls are four half-planes tested against each
//!   particle's circumscribed circle in [`Detector::detect`].
//! * [`narrow`]: one dispatcher over every pair of families and particle–wall, giving
//!   contact points (`contact_<a>_<b>` routines).
//! * [`ContactSet`]: the contact points of the current step, sorted by a stable
//!   [`ContactPoint::key`], with the per-point state that must persist from step to
//!   step (CD warm-start impulses, MD tangential springs), carried over by a merge on
//!   the keys.
//!
//! Conventions: a contact point joins body `a` (always a particle) and body `b` (a
//! particle with a larger index, or a wall). Its `normal` is the unit vector from `a`
//! to `b`; its `gap` is the signed distance between the two surfaces along that normal
//! (negative when they overlap); its `point` is midway between the two surfaces. A pair
//! of bodies may touch at several points: two for a side-to-side contact (edge–edge, or
//! the flanks of two rounded-cap rectangles) sharing one normal, each with its own gap;
//! one per touching lobe pair for trimers, each with its own normal.
//!
//! This module computes geometry only: no forces, no impulses (those are `law` and
//! `solver`), and it never moves bodies.

pub mod broad;
pub mod narrow;

use crate::math::{Real, Vec2};
use crate::shape::Family;
use crate::world::{BodyId, World, is_wall};
use serde::{Deserialize, Serialize};

/// One contact point between two bodies.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ContactPoint {
    /// First body: a particle.
    pub a: BodyId,
    /// Second body: a particle with a larger index, or a wall.
    pub b: BodyId,
    /// Stable key (bodies and touching features), see [`point_key`].
    pub key: u64,
    /// Unit normal from `a` to `b`.
    pub normal: Vec2,
    /// World position midway between the two surfaces (length).
    pub point: Vec2,
    /// Signed surface distance along the normal (length); negative = overlap.
    pub gap: Real,
}

/// Builds the stable key of a contact point: `a` (26 bits), `b` (26 bits) and the
/// features of each body that touch (6 bits each: a lobe, a vertex, an edge, a clip
/// end). Sorting by key groups a pair's points together, pairs in `(a, b)` order.
#[inline]
pub fn point_key(a: BodyId, b: BodyId, feature_a: u32, feature_b: u32) -> u64 {
    debug_assert!(a < (1 << 26) && b < (1 << 26) && feature_a < 64 && feature_b < 64);
    ((a as u64) << 38) | ((b as u64) << 12) | ((feature_a as u64) << 6) | feature_b as u64
}

/// The `(a, b)` part of a key: equal for all points of one pair.
#[inline]
pub fn pair_of_key(key: u64) -> u64 {
    key >> 12
}

/// The force at one contact point, in its contact frame (force units): `normal ≥ 0`
/// is the repulsive force on body `b` along `+n` (on `a` along `−n`), `tangent` acts on
/// `b` along `perp(n)`. CD reports impulses / dt; MD its spring–dashpot forces.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ContactForce {
    /// Normal force, ≥ 0 when repulsive; acts on `b` along `+n`.
    pub normal: Real,
    /// Tangential force along `perp(n)`, acting on `b`.
    pub tangent: Real,
}

/// What persists at a contact point from one step to the next.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PointState {
    /// CD: normal impulse of the last step (force × time), warm start of the next.
    pub normal_impulse: Real,
    /// CD: tangential impulse along `perp(normal)` of the last step (force × time).
    pub tangent_impulse: Real,
    /// MD: elastic tangential spring elongation along `perp(normal)` (length).
    pub tangent_spring: Real,
    /// Steps this point has existed.
    pub age: u32,
}

/// The kind of a contact between two bodies (PROTOCOL.md §4, contact kinds).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum ContactKind {
    /// One point between two non-trimer bodies (point–face, vertex–vertex, disk).
    Point,
    /// Two points sharing one normal: edge–edge or flank–flank.
    SideToSide,
    /// A trimer touching at one place.
    Simple,
    /// A trimer touching at two places.
    Double,
    /// A trimer touching at three places.
    Triple,
}

impl ContactKind {
    /// The kind of a pair with `count` points; `trimer` if either body is a trimer.
    pub fn classify(count: usize, trimer: bool) -> ContactKind {
        match (trimer, count) {
            (true, 0 | 1) => ContactKind::Simple,
            (true, 2) => ContactKind::Double,
            (true, _) => ContactKind::Triple,
            (false, 0 | 1) => ContactKind::Point,
            (false, _) => ContactKind::SideToSide,
        }
    }
}

/// The points of one pair of bodies in a [`ContactSet`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pair {
    /// First body (a particle).
    pub a: BodyId,
    /// Second body (particle or wall).
    pub b: BodyId,
    /// Index of the first point in [`ContactSet::points`].
    pub first: usize,
    /// Number of points.
    pub count: usize,
    /// Its kind.
    pub kind: ContactKind,
}

/// The contact points of the current step, sorted by key, with their persistent state
/// (`state[i]` belongs to `points[i]`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ContactSet {
    /// Points, sorted by [`ContactPoint::key`].
    pub points: Vec<ContactPoint>,
    /// Persistent state of each point.
    pub state: Vec<PointState>,
}

impl ContactSet {
    /// Replaces the points by `fresh` (in any order), carrying the state of every point
    /// whose key existed before; new points start from zero. `fresh` is left holding the
    /// old points' storage for reuse (no allocation in steady state).
    pub fn update(
        &mut self,
        fresh: &mut Vec<ContactPoint>,
        old_state_scratch: &mut Vec<PointState>,
    ) {
        fresh.sort_unstable_by_key(|p| p.key);
        std::mem::swap(&mut self.points, fresh);
        std::mem::swap(&mut self.state, old_state_scratch);
        let (old_points, old_state) = (&*fresh, &*old_state_scratch);
        self.state.clear();
        self.state.reserve(self.points.len());
        let mut j = 0;
        for p in &self.points {
            while j < old_points.len() && old_points[j].key < p.key {
                j += 1;
            }
            if j < old_points.len() && old_points[j].key == p.key {
                let mut s = old_state[j];
                s.age = s.age.saturating_add(1);
                self.state.push(s);
            } else {
                self.state.push(PointState::default());
            }
        }
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// True if there are no points.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The pairs, in key order, each with its kind (needs the bodies' families).
    pub fn pairs(&self, world: &World) -> Vec<Pair> {
        let mut out = Vec::new();
        let mut i = 0;
        let pts = &self.points;
        while i < pts.len() {
            let k = pair_of_key(pts[i].key);
            let mut j = i + 1;
            while j < pts.len() && pair_of_key(pts[j].key) == k {
                j += 1;
            }
            let (a, b) = (pts[i].a, pts[i].b);
            let fam = |id: BodyId| (!is_wall(id)).then(|| world.bodies.shape[id as usize].family());
            let trimer = fam(a) == Some(Family::Trimer) || fam(b) == Some(Family::Trimer);
            out.push(Pair {
                a,
                b,
                first: i,
                count: j - i,
                kind: ContactKind::classify(j - i, trimer),
            });
            i = j;
        }
        out
    }
}

/// Scratch space of the detection, never saved: the grid, the candidate buffers and
/// the bodies placed in world coordinates for this step.
#[derive(Debug, Default)]
pub struct Detector {
    grid: broad::Grid,
    candidates: Vec<(u32, u32)>,
    placed: Vec<narrow::Prim>,
    fresh: Vec<ContactPoint>,
    old_state: Vec<PointState>,
}

impl Detector {
    /// A detector with empty buffers.
    pub fn new() -> Detector {
        Detector::default()
    }

    /// Finds every contact point with `gap < alert` in `world` and updates `set`,
    /// carrying over the state of persisting points.
    ///
    /// `alert` (length) is the anticipation distance: CD needs points that may close
    /// within a step; MD uses 0 plus a small margin. The points `set` holds on entry
    /// (the previous step's) drive the side-to-side hysteresis (see [`narrow`]).
    /// After the first calls, no allocation happens unless the number of bodies or
    /// contacts grows.
    pub fn detect(&mut self, world: &World, alert: Real, set: &mut ContactSet) {
        self.fresh.clear();
        broad::candidates(world, alert, &mut self.grid, &mut self.candidates);
        let b = &world.bodies;
        self.placed.clear();
        self.placed.extend((0..b.len()).map(|i| {
            let (s, c) = if b.shape[i].family() == Family::Disk {
                (0.0, 1.0)
            } else {
                b.angle[i].sin_cos()
            };
            narrow::prim_of(&b.shape[i], b.position[i], c, s)
        }));
        let hist = narrow::History::new(&set.points);
        for &(i, j) in &self.candidates {
            narrow::collide_prims(
                &self.placed[i as usize],
                &self.placed[j as usize],
                i as BodyId,
                j as BodyId,
                alert,
                hist,
                &mut self.fresh,
            );
        }
        // Walls: four half-planes; a particle is tested against a wall only when its
        // circumscribed circle comes within `alert` of the wall line.
        for w in &world.walls {
            for i in 0..b.len() {
                if narrow::wall_distance(b.position[i], w) - b.shape[i].circumradius() < alert {
                    narrow::collide_wall_prim(
                        &self.placed[i],
                        w,
                        i as BodyId,
                        alert,
                        hist,
                        &mut self.fresh,
                    );
                }
            }
        }
        set.update(&mut self.fresh, &mut self.old_state);
    }
}
