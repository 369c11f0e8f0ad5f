//! The contact solve of MD: one force pass over the listed pairs, in fixed chunks of
//! bodies.
//!
//! For each pair in order: its exact contact points (gap < 0, alert 0) — disk–disk and
//! disk–wall on positions and radii read directly, trimer lobes on circles placed once
//! per step (`circles`: the same points, features and arithmetic as `contact::narrow`),
//! any other shape through the narrow-phase dispatcher, on the bodies placed once per
//! step; each point's state (tangential
//! spring, age) taken from the previous contact set by an aligned walk (both are in key
//! order, so a cursor that only moves forward finds it: no search, no sort, no merge);
//! its force; the force and torques added to the two bodies. The new contact set holds
//! exactly the overlapping points; each point of a side-to-side contact keeps its own
//! spring.
//!
//! **Forces** from `law::md`: `f_n = kn δ + cn δ̇`, `cn = 2ζ√(m* kn)` (per pair, computed
//! when the list is built); the tangential spring, capped by Coulomb, only where
//! friction is declared (otherwise no tangential work at all); no torques when nothing
//! can make a body spin (frictionless disks). The walls' reactions are the particles'
//! forces on each wall along its axis.
//!
//! **Chunks and determinism.** The pass runs over fixed chunks of [`BODY_CHUNK`]
//! consecutive bodies (the pairs whose first body `a` lies in the chunk), in parallel
//! with rayon when the pool has more than one thread. A chunk sums, in key order, the
//! forces of its pairs on its own bodies, starting from zero; a contact whose second
//! body lies in a later chunk is kept aside (its halo) and added after the pass, chunk
//! after chunk: a fixed grouping that depends neither on the thread count nor on the
//! list. Wall reactions are summed per chunk, then in chunk order. On one thread the
//! same chunks run in order and write the new contact set in place; on more, each chunk
//! writes its own buffer and the buffers are copied end to end in parallel.
//!
//! **Instruction sets.** Both chunks, the disks' and the general one, have instances
//! compiled for AVX2 and for AVX-512, taken at run time where the CPU has them
//! (`instances`). They compute the forces of four particle–particle points at once in
//! the lanes of vector registers (`lanes`) into a buffer, then add them to the bodies
//! in key order in a second loop: each lane does the scalar law's operations in its
//! order, and Rust forms no fused multiply–add by itself, so the same bits as the
//! baseline (tested for disks, trimers and hexagons). The integration has an AVX2
//! instance too (`update`). The narrow phase, called out of line, runs the baseline
//! instructions in every instance.

mod instances;
#[cfg(target_arch = "x86_64")]
mod lanes;
mod points;

use points::{Kinematics, chunk_forces};

use super::circles::circle_point;
use super::neighbours::Neighbour;
use super::update::INTEGRATION_CHUNK;
use super::{MdSolver, larger};
use crate::contact::narrow::{Circles, History, Prim};
use crate::contact::{ContactPoint, ContactSet, PointState, narrow};
use crate::effect::{Effects, FreeMotion};
use crate::math::{Real, Vec2};
use crate::world::{Bodies, BodyId, WALL_BASE, Wall, World, is_wall};
use rayon::prelude::*;
use std::sync::atomic::Ordering;

/// Bodies per chunk of the force pass. **(choice)** 256: fixed, so that the grouping of
/// the force sums depends neither on the thread count nor on the neighbour list; small
/// enough that N = 1 000 gives four chunks to share between threads, large enough that
/// most contacts stay inside their chunk (the others are added after the pass).
pub(super) const BODY_CHUNK: usize = 256;

impl MdSolver {
    /// The contact solve: the force pass over the listed pairs (forces and torques in
    /// the workspace, the walls' reactions and the largest overlap in `self.pass`).
    pub(super) fn force_stage(
        &mut self,
        world: &World,
        contacts: &mut ContactSet,
        motion: &FreeMotion,
        effects: &Effects,
    ) {
        let friction = effects.friction.is_some();
        let rotate = friction || !self.ws.all_disks;
        let coefs = Coefs {
            kn: self.kn,
            kt: self.kt,
            kt_over_kn_sqrt: (self.kt / self.kn).sqrt(),
            dt: motion.dt,
            mu_particle: effects.mu(false),
            mu_wall: effects.mu(true),
            wall_velocity: std::array::from_fn(|k| motion.walls[k].start),
        };
        let totals = self.forces(world, contacts, &coefs, friction, rotate);
        self.pass = PassTotals {
            reaction: totals.reaction,
            max_overlap: totals.max_overlap,
            rotate,
        };
    }

    /// The force pass: exact contact points (gap < 0) of the listed pairs, their state
    /// carried over by key from `contacts`, their forces summed on the bodies
    /// (`ws.load`). The new points and states are in `ws.points` and
    /// `ws.state` (one thread) or still in the first `ws.pending` chunk outputs.
    fn forces(
        &mut self,
        world: &World,
        contacts: &mut ContactSet,
        coefs: &Coefs,
        friction: bool,
        rotate: bool,
    ) -> Totals {
        let ws = &mut self.ws;
        let b = &world.bodies;
        let n = b.len();
        let weight = if ws.all_disks {
            2
        } else if ws.all_circles {
            1
        } else {
            12
        };
        let floor = super::PARALLEL_MIN_WORK.load(Ordering::Relaxed);
        let eligible = rayon::current_num_threads() > 1 && ws.pairs.len() * weight >= floor;
        ws.parallel = ws.threads.next(eligible, floor == 0);
        // One job (no split, nothing handed to another thread) unless parallel.
        let min_len = if ws.parallel { 1 } else { usize::MAX };
        if !ws.all_disks {
            ws.circles.resize(n, Circles::NONE);
            ws.circles
                .par_chunks_mut(INTEGRATION_CHUNK)
                .with_min_len(min_len)
                .enumerate()
                .for_each(|(c, out)| {
                    let base = c * INTEGRATION_CHUNK;
                    for (k, o) in out.iter_mut().enumerate() {
                        let i = base + k;
                        *o = Circles::of(&b.shape[i], b.position[i], b.angle[i]);
                    }
                });
        }
        if !ws.all_circles {
            let circles = &ws.circles;
            ws.placed.resize(n, Prim::Circles(Circles::NONE));
            ws.placed
                .par_chunks_mut(INTEGRATION_CHUNK)
                .with_min_len(min_len)
                .enumerate()
                .for_each(|(c, out)| {
                    let base = c * INTEGRATION_CHUNK;
                    for (k, q) in out.iter_mut().enumerate() {
                        let i = base + k;
                        // The same primitive `narrow::collide` places for each pair.
                        *q = if circles[i].count > 0 {
                            Prim::Circles(circles[i])
                        } else {
                            let (sn, cs) = b.angle[i].sin_cos();
                            narrow::prim_of(&b.shape[i], b.position[i], cs, sn)
                        };
                    }
                });
        }
        ws.load.resize(n, Load::default());
        let pass = Pass {
            pairs: &ws.pairs,
            masks: &ws.masks,
            bodies: b,
            walls: &world.walls,
            disk_radius: &ws.disk_radius,
            circles: &ws.circles,
            placed: &ws.placed,
            old_points: &contacts.points,
            old_state: &contacts.state,
            coefs: *coefs,
        };
        let run = instances::chunk_fn(ws.all_disks, friction, rotate, ws.instructions);
        let first = &ws.chunk_first;
        let pairs = |c: usize| first[c]..first[c + 1];
        let mut totals = Totals::default();
        if !ws.parallel {
            ws.pending = 0;
            ws.points.clear();
            ws.state.clear();
            ws.halo.clear();
            // The same chunks in order, writing straight into the new set.
            let mut sink = Sink {
                points: &mut ws.points,
                state: &mut ws.state,
                halo: &mut ws.halo,
                scratch: &mut ws.scratch,
                cn: &mut ws.cn,
                force: &mut ws.force,
            };
            for (c, load) in ws.load.chunks_mut(BODY_CHUNK).enumerate() {
                totals.add(&run(&pass, pairs(c), c * BODY_CHUNK, load, &mut sink));
            }
            apply_halo(&ws.halo, &mut ws.load);
        } else {
            let nchunks = n.div_ceil(BODY_CHUNK);
            ws.outs.resize_with(nchunks, ChunkOut::default);
            ws.load
                .par_chunks_mut(BODY_CHUNK)
                .zip(ws.outs.par_iter_mut())
                .enumerate()
                .for_each(|(c, (load, out))| {
                    out.points.clear();
                    out.state.clear();
                    out.halo.clear();
                    let mut sink = Sink {
                        points: &mut out.points,
                        state: &mut out.state,
                        halo: &mut out.halo,
                        scratch: &mut out.scratch,
                        cn: &mut out.cn,
                        force: &mut out.force,
                    };
                    out.totals = run(&pass, pairs(c), c * BODY_CHUNK, load, &mut sink);
                });
            for out in &ws.outs[..nchunks] {
                totals.add(&out.totals);
                apply_halo(&out.halo, &mut ws.load);
            }
            ws.pending = nchunks;
        }
        totals
    }
}

/// What the force pass leaves for the update.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct PassTotals {
    pub(super) reaction: [Real; 4],
    pub(super) max_overlap: Real,
    pub(super) rotate: bool,
}

/// Force on `b` and the torques on `a` and `b` of one contact point; `repr(C)`: four
/// f64 in this order, as `lanes` writes them.
#[derive(Clone, Copy, Debug, Default)]
#[repr(C)]
pub(super) struct PointForce {
    force: Vec2,
    torque_a: Real,
    torque_b: Real,
}

/// A body's contact force and torque, summed by the force pass.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Load {
    pub(super) force: Vec2,
    pub(super) torque: Real,
}

/// The force and torque of one contact on a body of a later chunk of the force pass,
/// added after the pass in chunk order.
#[derive(Clone, Copy, Debug)]
pub(super) struct Halo {
    body: BodyId,
    force: Vec2,
    torque: Real,
}

/// What one chunk of the force pass adds up besides the bodies' forces.
#[derive(Clone, Copy, Debug, Default)]
struct Totals {
    /// Particles' force on each wall along its axis (force).
    reaction: [Real; 4],
    /// Largest overlap (length).
    max_overlap: Real,
}

impl Totals {
    fn add(&mut self, t: &Totals) {
        for k in 0..4 {
            self.reaction[k] += t.reaction[k];
        }
        self.max_overlap = self.max_overlap.max(t.max_overlap);
    }
}

/// Output buffers of one chunk of the force pass when chunks run in parallel.
#[derive(Debug, Default)]
pub(super) struct ChunkOut {
    points: Vec<ContactPoint>,
    state: Vec<PointState>,
    halo: Vec<Halo>,
    scratch: Vec<ContactPoint>,
    cn: Vec<Real>,
    force: Vec<PointForce>,
    totals: Totals,
}

/// The parallel path's new contact set: the chunks' outputs end to end, copied in
/// parallel. The buffers hold the set of two steps ago, of about the same length, so
/// the resize writes little.
pub(super) fn gather(
    outs: &[ChunkOut],
    points: &mut Vec<ContactPoint>,
    state: &mut Vec<PointState>,
) {
    let total = outs.iter().map(|o| o.points.len()).sum();
    let filler = ContactPoint {
        a: 0,
        b: 0,
        key: 0,
        normal: Vec2::zeros(),
        point: Vec2::zeros(),
        gap: 0.0,
    };
    points.resize(total, filler);
    state.resize(total, PointState::default());
    concatenate(outs, points, state);
}

/// Adds the contacts that reached into a later chunk to their bodies, in order.
fn apply_halo(halo: &[Halo], load: &mut [Load]) {
    for h in halo {
        let l = &mut load[h.body as usize];
        l.force += h.force;
        l.torque += h.torque;
    }
}

/// Copies the chunks' points and states end to end into `points` and `state` (of the
/// total length), halving the chunk list between two threads at each level.
fn concatenate(outs: &[ChunkOut], points: &mut [ContactPoint], state: &mut [PointState]) {
    match outs {
        [] => return,
        [out] => {
            points.copy_from_slice(&out.points);
            state.copy_from_slice(&out.state);
            return;
        }
        _ => {}
    }
    let (left, right) = outs.split_at(outs.len() / 2);
    let len = left.iter().map(|o| o.points.len()).sum();
    let (pl, pr) = points.split_at_mut(len);
    let (sl, sr) = state.split_at_mut(len);
    rayon::join(|| concatenate(left, pl, sl), || concatenate(right, pr, sr));
}

/// What every chunk of the force pass reads.
struct Pass<'a> {
    /// The neighbour list and, for circle-based bodies, each pair's circle pairs.
    pairs: &'a [Neighbour],
    masks: &'a [u16],
    bodies: &'a Bodies,
    walls: &'a [Wall; 4],
    disk_radius: &'a [Real],
    circles: &'a [Circles],
    /// Unless all are made of circles: each body placed in the world this step, once
    /// for all its pairs (the shapes other than circles go through the narrow phase).
    placed: &'a [Prim],
    /// The previous step's contact set (sorted by key): the springs to carry over.
    old_points: &'a [ContactPoint],
    old_state: &'a [PointState],
    coefs: Coefs,
}

/// Where a chunk of the force pass writes, in key order.
struct Sink<'a> {
    points: &'a mut Vec<ContactPoint>,
    state: &'a mut Vec<PointState>,
    halo: &'a mut Vec<Halo>,
    scratch: &'a mut Vec<ContactPoint>,
    /// The dashpot of each point of the current chunk.
    cn: &'a mut Vec<Real>,
    /// The force of each point of the current chunk (`LANES`' first loop).
    #[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
    force: &'a mut Vec<PointForce>,
}

type ChunkFn = fn(&Pass, std::ops::Range<usize>, usize, &mut [Load], &mut Sink) -> Totals;

/// One chunk's geometry pass (general shapes): the largest overlap and the sink.
struct Acc<'a, 'b> {
    max_overlap: Real,
    sink: &'a mut Sink<'b>,
}

impl Acc<'_, '_> {
    /// Writes `p` and its pair's dashpot `cn`.
    #[inline(always)]
    fn emit(&mut self, p: ContactPoint, cn: Real) {
        self.max_overlap = larger(self.max_overlap, -p.gap);
        self.sink.points.push(p);
        self.sink.cn.push(cn);
    }

    /// Emits the points of a general pair (left by the narrow phase in `scratch`), in
    /// key order.
    #[inline(never)]
    fn emit_scratch(&mut self, cn: Real) {
        match self.sink.scratch.len() {
            0 => {}
            1 => self.emit(self.sink.scratch[0], cn),
            // A side-to-side contact (the most common case after one point).
            2 => {
                let (p, q) = (self.sink.scratch[0], self.sink.scratch[1]);
                let (p, q) = if q.key < p.key { (q, p) } else { (p, q) };
                self.emit(p, cn);
                self.emit(q, cn);
            }
            _ => {
                let mut pts = std::mem::take(self.sink.scratch);
                pts.sort_unstable_by_key(|p| p.key);
                for p in pts.drain(..) {
                    self.emit(p, cn);
                }
                *self.sink.scratch = pts;
            }
        }
    }
}

/// The force pass over the pairs of one body chunk (bodies `lo..lo + load.len()`):
/// for each pair in order, its overlapping points are written to the sink; then the
/// chunk's forces are zeroed and each point's state carried over, its force computed
/// and added to its bodies, in the same (key) order. Packings of disks only take
/// [`disk_chunk`]. Inlined into its instances (`instances`).
#[inline(always)]
fn run_chunk<const FRICTION: bool, const ROTATE: bool, const LANES: bool>(
    pass: &Pass,
    pairs: std::ops::Range<usize>,
    lo: usize,
    load: &mut [Load],
    sink: &mut Sink,
) -> Totals {
    let first = sink.points.len();
    sink.cn.clear();
    let mut acc = Acc {
        max_overlap: 0.0,
        sink,
    };
    for idx in pairs {
        let nb = &pass.pairs[idx];
        let (i, j) = (nb.a, nb.b);
        let a = i as usize;
        if is_wall(j) {
            let wall = &pass.walls[(j - WALL_BASE) as usize];
            let ca = &pass.circles[a];
            if ca.count == 0 {
                acc.sink.scratch.clear();
                narrow::collide_wall_prim(
                    &pass.placed[a],
                    wall,
                    i,
                    0.0,
                    History::none(),
                    acc.sink.scratch,
                );
                acc.emit_scratch(nb.cn);
                continue;
            }
            // Only the circles that were within the skin at the rebuild.
            let mut mask = pass.masks[idx];
            while mask != 0 {
                let k = mask.trailing_zeros() as usize;
                mask &= mask - 1;
                if let Some(p) =
                    narrow::contact_circle_wall(ca.centre[k], ca.radius, wall, i, k as u32, 0.0)
                {
                    acc.emit(p, nb.cn);
                }
            }
            continue;
        }
        let c = j as usize;
        let (ca, cb) = (&pass.circles[a], &pass.circles[c]);
        if ca.count > 0 && cb.count > 0 {
            // Only the circle pairs that were within the skin at the rebuild, in
            // feature (key) order: bit 3k + l.
            let mut mask = pass.masks[idx];
            while mask != 0 {
                let bit = mask.trailing_zeros() as usize;
                mask &= mask - 1;
                let (k, l) = (bit / 3, bit % 3);
                let (fa, fb) = (k as u32, l as u32);
                let (pa, pb) = (ca.centre[k], cb.centre[l]);
                if let Some(p) = circle_point::<false>(pa, ca.radius, pb, cb.radius, i, j, fa, fb) {
                    acc.emit(p, nb.cn);
                }
            }
        } else {
            acc.sink.scratch.clear();
            narrow::collide_prims(
                &pass.placed[a],
                &pass.placed[c],
                i,
                j,
                0.0,
                History::none(),
                acc.sink.scratch,
            );
            acc.emit_scratch(nb.cn);
        }
    }
    // Forces, in a second loop over the chunk's points: the geometry above and the
    // force chain below each keep more iterations in flight than one fused loop. The
    // walk of the old set runs in the force loop, which waits on its chain of
    // dependent operations and has issue slots to spare, not in the geometry loop.
    let max_overlap = acc.max_overlap;
    chunk_forces::<FRICTION, ROTATE, LANES>(pass, lo, load, acc.sink, first, max_overlap)
}

/// [`run_chunk`] for a packing of disks only: its own geometry loop, with positions and
/// radii read directly and cut to the body count (one index check covers both), then
/// the same force loop ([`chunk_forces`]): the same points, states and sums, the same
/// bits. Inlined into its instances (`instances`); those for AVX2 and AVX-512 take the
/// forces four points at a time (`LANES`, `lanes`).
#[inline(always)]
fn disk_chunk<const FRICTION: bool, const ROTATE: bool, const LANES: bool>(
    pass: &Pass,
    pairs: std::ops::Range<usize>,
    lo: usize,
    load: &mut [Load],
    sink: &mut Sink,
) -> Totals {
    let first = sink.points.len();
    let list = &pass.pairs[pairs];
    // At most one point per pair: the chunk's points are written by index into the
    // sinks' spare capacity, reserved here, with no capacity check per point.
    let m = list.len();
    sink.cn.clear();
    sink.points.reserve(m);
    sink.cn.reserve(m);
    let mut max_overlap: Real = 0.0;
    let mut k = 0;
    {
        let points = &mut sink.points.spare_capacity_mut()[..m];
        let cn = &mut sink.cn.spare_capacity_mut()[..m];
        let n = pass.disk_radius.len();
        let (position, radius) = (&pass.bodies.position[..n], &pass.disk_radius[..n]);
        for nb in list {
            let (i, j) = (nb.a, nb.b);
            let a = i as usize;
            let point = if is_wall(j) {
                let wall = &pass.walls[(j - WALL_BASE) as usize];
                narrow::contact_circle_wall(position[a], radius[a], wall, i, 0, 0.0)
            } else {
                let c = j as usize;
                circle_point::<true>(position[a], radius[a], position[c], radius[c], i, j, 0, 0)
            };
            if let Some(p) = point {
                max_overlap = larger(max_overlap, -p.gap);
                points[k].write(p);
                cn[k].write(nb.cn);
                k += 1;
            }
        }
    }
    // SAFETY: the first `k` elements of each spare capacity were written above, and
    // `k <= m`, the capacity reserved beyond each length.
    unsafe {
        sink.points.set_len(first + k);
        sink.cn.set_len(k);
    }
    chunk_forces::<FRICTION, ROTATE, LANES>(pass, lo, load, sink, first, max_overlap)
}

/// Constants of the force evaluation of one step.
#[derive(Clone, Copy, Debug)]
struct Coefs {
    kn: Real,
    kt: Real,
    kt_over_kn_sqrt: Real,
    dt: Real,
    mu_particle: Real,
    mu_wall: Real,
    wall_velocity: [Real; 4],
}
