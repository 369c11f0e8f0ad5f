//! The order in which the sweeps visit a step's rows, and the split of the rows
//! between spatial domains. It depends only on the world, the contact set and the
//! particle count, never on the number of threads.
//!
//! **Sweep order.** Sweeps are latency-bound: a row reads two bodies' velocities,
//! solves and writes them back; rows that follow each other and share a body wait on
//! each other, rows that do not are overlapped by the processor. So rows are ordered in
//! two levels: (1) by the Morton code of the contact point (cells of one mean
//! diameter), which keeps the bodies a run of rows touches in cache, ties broken by the
//! point's index in the key-sorted contact set; (2) within blocks of [`COLOUR_BLOCK`]
//! consecutive rows, by a greedy colour (the smallest colour that no earlier row of the
//! block sharing a body has), stable within a colour, so that rows of one colour that
//! follow each other share no body.
//!
//! **Domains.** The particles are bisected recursively, [`levels`] times (once below
//! 2 × [`DOMAIN_PARTICLES`] particles, up to [`MAX_LEVELS`]): each node of the tree
//! cuts its particles at the median of their centres across the longer side of its
//! region, a wall parallel to the cut going to the child on its side and a wall the
//! cut crosses staying with the node. The tree's leaves are the domains. A row belongs
//! to the lowest node whose subtree holds both its bodies: a leaf's interior, or the
//! interface of the node whose cut (or shared wall) it spans. Rows are grouped by node,
//! in phases: the leaves, then the nodes one level up, …, the root's interface last;
//! within a phase, left to right. A sweep goes through the phases in that order
//! (backwards: the root first, each node's rows reversed). The nodes of one phase
//! touch disjoint sets of bodies, so sweeping them at once on several threads
//! (`parallel`) gives the same bits as sweeping them one after the other. The
//! velocities are stored by node (each node's particles and walls, then an empty slot,
//! in phase order), so two threads never write one cache line (two 32-byte slots).
//!
//! With one level this is two domains split at the median and the rows across the cut
//! (or on the two walls it crosses) last: the schedule of every packing below
//! 2 × [`DOMAIN_PARTICLES`] particles.

use super::Workspace;
use crate::contact::ContactSet;
use crate::world::{Side, World, is_wall};

/// Rows per colour block (module docs, "Sweep order"): small enough that a
/// block's rows stay close on the space-filling curve (they touch a few dozen bodies,
/// all in cache), large enough that each colour holds several independent rows.
const COLOUR_BLOCK: usize = 64;

/// Fewest particles per domain (default of `CdSolver::domain_particles`): beyond the
/// first cut (always made), a level of bisection is added only while every domain
/// keeps about this many. **(choice)** 512 particles carry about 1 200 rows in a dense
/// frictional packing, well above what a parallel sweep needs per thread
/// (`parallel::PARALLEL_MIN_ROWS`); and every packing below 2 048 particles keeps the
/// two domains (and the bits) of earlier versions.
pub const DOMAIN_PARTICLES: usize = 512;

/// Most levels of bisection: 2⁶ = 64 domains, as many threads as a sweep can use.
pub const MAX_LEVELS: u32 = 6;

/// Most nodes of the tree (and row groups): 2^(MAX_LEVELS + 1) − 1.
pub(super) const MAX_NODES: usize = (1 << (MAX_LEVELS + 1)) - 1;

/// Levels of bisection for `n` particles, at least `per_leaf` per domain: the largest
/// `l ≤ MAX_LEVELS` with `n ≥ 2^l · per_leaf`, and at least 1.
pub(super) fn levels(n: usize, per_leaf: usize) -> u32 {
    let per_leaf = per_leaf.max(1);
    let mut l = 1;
    while l < MAX_LEVELS && n / per_leaf >= 1 << (l + 1) {
        l += 1;
    }
    l
}

/// Row groups (nodes) of a tree of `levels` levels.
pub(super) fn groups(levels: u32) -> usize {
    (1 << (levels + 1)) - 1
}

/// The groups of phase `p` (0: the leaves, `levels`: the root).
pub(super) fn phase(levels: u32, p: u32) -> std::ops::Range<usize> {
    let start = (1usize << (levels + 1)) - (1usize << (levels + 1 - p));
    start..start + (1 << (levels - p))
}

/// Depth of heap node `v` (the root, 1, at depth 0).
fn depth(v: u32) -> u32 {
    31 - v.leading_zeros()
}

/// The group (position in phase order) of heap node `v` in a tree of `levels` levels.
fn group(levels: u32, v: u32) -> usize {
    let d = depth(v);
    phase(levels, levels - d).start + (v - (1 << d)) as usize
}

/// The lowest common ancestor of heap nodes `u` and `v`.
fn common(mut u: u32, mut v: u32) -> u32 {
    while depth(u) > depth(v) {
        u >>= 1;
    }
    while depth(v) > depth(u) {
        v >>= 1;
    }
    while u != v {
        u >>= 1;
        v >>= 1;
    }
    u
}

/// The rows' order (module docs): fills `ws.order` (row `k` is contact point
/// `order[k]`), `ws.levels` and `ws.bounds` (the rows of group `g` are
/// `bounds[g]..bounds[g + 1]`), and each body's velocity slot (`ws.slot`, `ws.slots`).
/// `per_leaf`: the fewest particles per domain ([`DOMAIN_PARTICLES`]).
pub(super) fn schedule(world: &World, contacts: &ContactSet, ws: &mut Workspace, per_leaf: usize) {
    let pts = &contacts.points;
    let b = &world.bodies;
    let n = b.len();
    let levels = levels(n, per_leaf);
    let groups = groups(levels);
    ws.levels = levels;
    ws.keys.clear();
    ws.order.clear();
    ws.bounds.clear();
    ws.bounds.resize(groups + 1, 0);

    // Domains: bisect the particles level by level (module docs). Node `v` (heap
    // numbering, root 1) holds `perm[range[v]]`, covers `region[v]` (left, right,
    // bottom, top) and cuts across `axis[v]`.
    let nodes = 1usize << (levels + 1);
    ws.perm.clear();
    ws.perm.extend(0..n as u32);
    ws.range.clear();
    ws.range.resize(nodes, (0, 0));
    ws.range[1] = (0, n);
    ws.region.clear();
    ws.region.resize(nodes, [0.0; 4]);
    ws.region[1] = [
        world.walls[Side::Left as usize].coordinate,
        world.walls[Side::Right as usize].coordinate,
        world.walls[Side::Bottom as usize].coordinate,
        world.walls[Side::Top as usize].coordinate,
    ];
    ws.axis.clear();
    ws.axis.resize(nodes, 0);
    for v in 1..(1 << levels) {
        let (lo, hi) = ws.range[v];
        let r = ws.region[v];
        let ax = if r[1] - r[0] >= r[3] - r[2] { 0 } else { 1 };
        ws.axis[v] = ax as u8;
        let seg = &mut ws.perm[lo..hi];
        let coord = |i: u32| b.position[i as usize][ax];
        let cut = if seg.is_empty() {
            0.5 * (r[2 * ax] + r[2 * ax + 1])
        } else {
            let mid = seg.len() / 2;
            let (_, m, _) = seg.select_nth_unstable_by(mid, |&i, &j| coord(i).total_cmp(&coord(j)));
            coord(*m)
        };
        // Below the cut to the first child, the rest (ties included) to the second.
        let mut k = 0;
        for j in 0..seg.len() {
            if coord(seg[j]) < cut {
                seg.swap(k, j);
                k += 1;
            }
        }
        ws.range[2 * v] = (lo, lo + k);
        ws.range[2 * v + 1] = (lo + k, hi);
        let (mut left, mut right) = (r, r);
        left[2 * ax + 1] = cut;
        right[2 * ax] = cut;
        ws.region[2 * v] = left;
        ws.region[2 * v + 1] = right;
    }
    ws.node.clear();
    ws.node.resize(n + 4, 1);
    for v in (1 << levels)..nodes {
        let (lo, hi) = ws.range[v];
        for &i in &ws.perm[lo..hi] {
            ws.node[i as usize] = v as u8;
        }
    }
    // A wall goes down the tree while the cuts are parallel to it.
    for side in Side::ALL {
        let mut v = 1;
        while depth(v) < levels && side.axis() == ws.axis[v as usize] as usize {
            v = 2 * v + matches!(side, Side::Right | Side::Top) as u32;
        }
        ws.node[n + side as usize] = v as u8;
    }
    let body = |id: u32| {
        if is_wall(id) {
            n + Side::of(id) as usize
        } else {
            id as usize
        }
    };

    // Velocity slots: each group's bodies (in index order), then one empty slot, in
    // group order. Threads sweeping different groups then write disjoint, contiguous
    // blocks, never one cache line (two 32-byte slots) from two groups.
    ws.count.clear();
    ws.count.resize(groups, 0);
    for &v in &ws.node {
        ws.count[group(levels, v as u32)] += 1;
    }
    let mut next = 0;
    for c in ws.count.iter_mut() {
        let start = next;
        next += *c + 1;
        *c = start;
    }
    ws.slots = next;
    ws.slot.clear();
    ws.slot.extend(ws.node.iter().map(|&v| {
        let c = &mut ws.count[group(levels, v as u32)];
        *c += 1;
        (*c - 1) as u32
    }));
    if pts.is_empty() {
        return;
    }

    // Morton code of the contact point on a grid of about one grain, within the group;
    // ties broken by the point's index.
    let (mut lo, mut hi) = (pts[0].point, pts[0].point);
    for c in pts {
        lo = lo.inf(&c.point);
        hi = hi.sup(&c.point);
    }
    let cell = (world.mean_diameter()).max(1e-300);
    let span = ((hi - lo) / cell).max();
    // At most 2^16 cells per axis.
    let scale = if span > 65_000.0 {
        65_000.0 / span / cell
    } else {
        1.0 / cell
    };
    ws.count.clear();
    ws.count.resize(groups, 0);
    ws.keys.extend(pts.iter().enumerate().map(|(i, c)| {
        let v = common(ws.node[body(c.a)] as u32, ws.node[body(c.b)] as u32);
        let g = group(levels, v);
        ws.count[g] += 1;
        let q = (c.point - lo) * scale;
        let code = morton(q.x as u32, q.y as u32);
        ((g as u128) << 62) | ((code as u128) << 30) | i as u128
    }));
    debug_assert!(pts.len() < 1 << 30);
    ws.keys.sort_unstable();
    ws.order
        .extend(ws.keys.iter().map(|k| (*k & ((1 << 30) - 1)) as u32));
    for g in 0..groups {
        ws.bounds[g + 1] = ws.bounds[g] + ws.count[g];
    }

    // Colour blocks: within each run of COLOUR_BLOCK rows of one group, give each row
    // the smallest colour that no earlier row of the block touching one of its bodies
    // has, then order the block by colour (stable): rows that follow each other within
    // a colour share no body, so their updates do not wait on each other.
    ws.colours.clear();
    ws.colours.resize(n + 4, 0);
    for g in 0..groups {
        let class = &mut ws.order[ws.bounds[g]..ws.bounds[g + 1]];
        for block in class.chunks_mut(COLOUR_BLOCK) {
            ws.block.clear();
            for &ci in block.iter() {
                let p = &pts[ci as usize];
                let (ia, ib) = (body(p.a), body(p.b));
                let used = ws.colours[ia] | ws.colours[ib];
                // A block of at most 64 rows leaves a free colour below 64.
                let colour = (!used).trailing_zeros().min(63);
                ws.colours[ia] |= 1 << colour;
                ws.colours[ib] |= 1 << colour;
                ws.block.push((colour as u8, ci));
            }
            for &ci in block.iter() {
                let p = &pts[ci as usize];
                ws.colours[body(p.a)] = 0;
                ws.colours[body(p.b)] = 0;
            }
            ws.block.sort_by_key(|e| e.0);
            for (dst, e) in block.iter_mut().zip(&ws.block) {
                *dst = e.1;
            }
        }
    }
}

/// Interleaves the low 16 bits of `x` and `y` (Z-order curve).
#[inline]
fn morton(x: u32, y: u32) -> u32 {
    fn spread(mut v: u32) -> u32 {
        v &= 0xffff;
        v = (v | (v << 8)) & 0x00ff_00ff;
        v = (v | (v << 4)) & 0x0f0f_0f0f;
        v = (v | (v << 2)) & 0x3333_3333;
        (v | (v << 1)) & 0x5555_5555
    }
    spread(x) | (spread(y) << 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::contact::Detector;
    use crate::packing::{DEFAULT_RMIN, default_width, deposit, inscribe, sample_radii};
    use crate::shape::Family;

    #[test]
    fn levels_keep_two_domains_below_twice_the_domain_size() {
        assert_eq!(levels(0, 512), 1);
        assert_eq!(levels(1023, 512), 1);
        assert_eq!(levels(2047, 512), 1);
        assert_eq!(levels(2048, 512), 2);
        assert_eq!(levels(5000, 512), 3);
        assert_eq!(levels(usize::MAX, 512), MAX_LEVELS);
        // Phases cover the groups once, leaves first, root last.
        for l in 1..=MAX_LEVELS {
            let mut next = 0;
            for p in 0..=l {
                let g = phase(l, p);
                assert_eq!(g.start, next);
                assert_eq!(g.len(), 1 << (l - p));
                next = g.end;
            }
            assert_eq!(next, groups(l));
            assert_eq!(group(l, 1), groups(l) - 1, "the root last");
            assert_eq!(group(l, 1 << l), 0, "the first leaf first");
        }
        assert_eq!(common(4, 5), 2);
        assert_eq!(common(4, 7), 1);
        assert_eq!(common(9, 2), 2);
        assert_eq!(common(3, 3), 3);
    }

    /// The property the parallel sweep stands on: every row lies in the subtree of its
    /// group's node, so the groups of one phase touch disjoint bodies; and every row
    /// is in exactly one group.
    #[test]
    fn groups_of_a_phase_touch_disjoint_bodies() {
        let radii = sample_radii(400, DEFAULT_RMIN, 2).unwrap();
        let dp = deposit(&radii, default_width(&radii)).unwrap();
        for family in [Family::Disk, Family::TruncatedTriangle] {
            let eta = if family == Family::Disk { 0.0 } else { 0.3 };
            let p = inscribe(&dp, family, eta, 2).unwrap();
            let world = crate::sim::world_of(&p, 1.0, 2);
            let mut contacts = ContactSet::default();
            Detector::new().detect(&world, 0.5, &mut contacts);
            assert!(
                contacts.len() > 400,
                "a deposit has contacts: {}",
                contacts.len()
            );
            let n = world.bodies.len();
            for per_leaf in [512, 40, 1] {
                let mut ws = Workspace::default();
                schedule(&world, &contacts, &mut ws, per_leaf);
                let l = ws.levels;
                assert_eq!(l, levels(n, per_leaf));
                let mut order = ws.order.clone();
                order.sort_unstable();
                assert!(order.iter().copied().eq(0..contacts.len() as u32));
                assert_eq!(ws.bounds[groups(l)], contacts.len());
                let body = |id: u32| {
                    if is_wall(id) {
                        n + Side::of(id) as usize
                    } else {
                        id as usize
                    }
                };
                for p in 0..=l {
                    let mut owner = vec![usize::MAX; n + 4];
                    for g in phase(l, p) {
                        for &ci in &ws.order[ws.bounds[g]..ws.bounds[g + 1]] {
                            let c = &contacts.points[ci as usize];
                            for id in [c.a, c.b] {
                                let o = &mut owner[body(id)];
                                assert!(
                                    *o == usize::MAX || *o == g,
                                    "{family:?}, {per_leaf}: body {id} in groups {o} and {g} of phase {p}"
                                );
                                *o = g;
                            }
                        }
                    }
                }
                // Median cuts: the domains hold as many particles, within one per level.
                let mut held = vec![0usize; 1 << l];
                for &v in &ws.node[..n] {
                    held[v as usize - (1 << l)] += 1;
                }
                let (lo, hi) = (held.iter().min().unwrap(), held.iter().max().unwrap());
                assert!(
                    hi - lo <= l as usize,
                    "{family:?}, {per_leaf}: domains {held:?}"
                );
                // Slots: one per body, distinct, within the length.
                let mut slots = ws.slot.clone();
                slots.sort_unstable();
                slots.dedup();
                assert_eq!(slots.len(), n + 4);
                assert!((*slots.last().unwrap() as usize) < ws.slots);
            }
        }
    }

    #[test]
    fn morton_interleaves() {
        assert_eq!(morton(0, 0), 0);
        assert_eq!(morton(1, 0), 1);
        assert_eq!(morton(0, 1), 2);
        assert_eq!(morton(3, 3), 15);
    }
}
