//! The Verlet neighbour list of MD's detect stage: the pairs of bodies (particle–particle
//! and particle–wall) whose surfaces are closer than the skin `s` (`MdSolver::skin`),
//! sorted by `(a, b)` — the order of contact keys — each with its normal dashpot.
//!
//! **Building it.** Disks are listed straight from the broad phase's grid (for a disk
//! the bounding-circle test is the surface-gap test) and a wall test; other shapes by a
//! full detection (`contact::Detector` with alert distance `s`), whose points also say
//! which circles of circle-based bodies (trimer lobes) came within the skin: a circle's
//! surface moves no more than its body's bound, so only those can touch before the next
//! rebuild.
//!
//! **The rebuild rule.** The list is rebuilt only when some surface point may have moved
//! by more than `s / 2` since the last build (bound: `|Δx| + R |Δθ|` per particle, `R`
//! the circumradius; `|Δx|` for disks), or a particle and a wall together by `s`: a pair
//! left out was at least `s` apart and cannot have closed, so no contact is missed. The
//! check runs at the start of every step, so bodies moved by hand are covered. A
//! non-finite position does not force a rebuild (the largest displacement is taken so
//! that a NaN is left out): its pairs find no contact, and the step's own check reports
//! it (`non_finite`).
//!
//! **The list changes only the work.** It decides which pairs are tested; the points
//! found, their order and every sum are the same for any list that holds all touching
//! pairs. So a resumed run, whose first step builds a new list (its rebuild schedule
//! differs), follows the uninterrupted run bit for bit.

use super::forces::BODY_CHUNK;
use super::{MdSolver, larger};
use crate::contact::{Detector, broad, narrow, pair_of_key};
use crate::law::md::dashpot;
use crate::math::{Real, Vec2};
use crate::shape::{Family, Geometry};
use crate::world::{BodyId, World, is_wall};

/// One entry of the neighbour list: a pair of bodies whose surfaces were closer than the
/// skin at the last rebuild.
#[derive(Clone, Copy, Debug)]
pub(super) struct Neighbour {
    pub(super) a: BodyId,
    pub(super) b: BodyId,
    /// The pair's normal dashpot `cn = 2ζ√(m* kn)` (force · time / length), computed at
    /// the rebuild: a pure function of the pair, so where it is computed does not matter.
    pub(super) cn: Real,
}

impl MdSolver {
    /// Rebuilds the neighbour list if some surface point may have moved by more than
    /// half the skin since the last build.
    pub(super) fn update_neighbours(&mut self, world: &World, detector: &mut Detector) {
        let ws = &mut self.ws;
        let b = &world.bodies;
        let bodies = b;
        let n = b.len();
        if ws.lever.len() != n || ws.ref_position.len() != n {
            ws.valid = false;
            ws.lever.clear();
            ws.lever.extend(b.shape.iter().map(|s| match s.family() {
                Family::Disk => 0.0,
                _ => s.circumradius(),
            }));
            ws.disk_radius.clear();
            ws.disk_radius
                .extend(b.shape.iter().map(|s| match *s.geometry() {
                    Geometry::Disk { radius } => radius,
                    _ => -1.0,
                }));
            ws.all_disks = ws.disk_radius.iter().all(|&r| r > 0.0);
            ws.all_circles = b.shape.iter().all(|s| {
                matches!(
                    s.geometry(),
                    Geometry::Disk { .. } | Geometry::Trimer { .. }
                )
            });
        }
        if ws.valid {
            let moved = if ws.all_disks {
                largest_squared_displacement(&b.position, &ws.ref_position).sqrt()
            } else {
                (0..n)
                    .map(|i| {
                        (b.position[i] - ws.ref_position[i]).norm()
                            + ws.lever[i] * (b.angle[i] - ws.ref_angle[i]).abs()
                    })
                    .fold(0.0, Real::max)
            };
            let wall_moved = (0..4)
                .map(|k| (world.walls[k].coordinate - ws.ref_wall[k]).abs())
                .fold(0.0, Real::max);
            // A NaN displacement is left out by `max` (see the module's header).
            if 2.0 * moved < self.skin && moved + wall_moved < self.skin {
                return;
            }
        }
        let (zeta, kn) = (self.params.damping_ratio, self.kn);
        let dashpot_of = |a: BodyId, b: BodyId| {
            let ma = bodies.mass[a as usize];
            let m_red = if is_wall(b) {
                ma
            } else {
                let mb = bodies.mass[b as usize];
                ma * mb / (ma + mb)
            };
            Neighbour {
                a,
                b,
                cn: dashpot(zeta, m_red, kn),
            }
        };
        ws.pairs.clear();
        if ws.all_disks {
            // Disks: the grid's bounding-circle test is the surface-gap test; for each
            // `a`, its particle pairs then the walls, in wall id order (key order).
            broad::candidates(world, self.skin, &mut ws.grid, &mut ws.candidates);
            let mut k = 0;
            for a in 0..n {
                while k < ws.candidates.len() && ws.candidates[k].0 as usize == a {
                    ws.pairs.push(dashpot_of(a as BodyId, ws.candidates[k].1));
                    k += 1;
                }
                for w in &world.walls {
                    if narrow::wall_distance(bodies.position[a], w) - ws.disk_radius[a] < self.skin
                    {
                        ws.pairs.push(dashpot_of(a as BodyId, w.side.id()));
                    }
                }
            }
        } else {
            // Other shapes: the full detection at alert `s`. For bodies made of
            // circles (trimers; disks among other shapes) its points also say which
            // circle pairs came within the skin: a circle's surface moves no more than
            // its body's bound, so only those can touch before the next rebuild.
            detector.detect(world, self.skin, &mut ws.list_set);
            ws.masks.clear();
            let mut last = u64::MAX;
            for p in &ws.list_set.points {
                let k = pair_of_key(p.key);
                if k != last {
                    ws.pairs.push(dashpot_of(p.a, p.b));
                    ws.masks.push(0);
                    last = k;
                }
                let (fa, fb) = (((p.key >> 6) & 63) as u32, (p.key & 63) as u32);
                let bit = if is_wall(p.b) { fa } else { 3 * fa + fb };
                if fa < 3 && fb < 3 {
                    *ws.masks.last_mut().unwrap() |= 1 << bit;
                }
            }
        }
        ws.chunk_first.clear();
        ws.chunk_first.extend((0..=n.div_ceil(BODY_CHUNK)).map(|c| {
            ws.pairs
                .partition_point(|q| (q.a as usize) < c * BODY_CHUNK)
        }));
        ws.ref_position.clone_from(&b.position);
        ws.ref_angle.clone_from(&b.angle);
        ws.ref_wall = std::array::from_fn(|k| world.walls[k].coordinate);
        ws.valid = true;
        ws.rebuilds += 1;
    }
}

/// The largest `|x − x0|²` over the bodies (0 for none), in four running maxima that
/// the compiler keeps in vector lanes, each by [`larger`] (a NaN left out); the largest
/// of exact values does not depend on their grouping.
fn largest_squared_displacement(x: &[Vec2], x0: &[Vec2]) -> Real {
    let n = x.len().min(x0.len());
    let (x, x0) = (&x[..n], &x0[..n]);
    let mut m: [Real; 4] = [0.0; 4];
    let (chunks, chunks0) = (x.chunks_exact(4), x0.chunks_exact(4));
    let (rest, rest0) = (chunks.remainder(), chunks0.remainder());
    for (c, c0) in chunks.zip(chunks0) {
        for k in 0..4 {
            m[k] = larger(m[k], (c[k] - c0[k]).norm_squared());
        }
    }
    for (p, p0) in rest.iter().zip(rest0) {
        m[0] = larger(m[0], (p - p0).norm_squared());
    }
    larger(larger(m[0], m[1]), larger(m[2], m[3]))
}
