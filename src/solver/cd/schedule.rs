//! The order in which the sweeps visit a step's rows, and the split of the rows
//! between two domains. It depends only on the world and the contact set, never on the
//! number of threads.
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
//! **Two domains.** The particles are split in two at the median of their centres
//! across the longer side of the frame; a wall parallel to the cut belongs to the domain
//! on its side, the two walls the cut crosses to neither. Rows whose two bodies lie in
//! one domain are that domain's interior; all others (across the cut, or on a shared
//! wall) are the interface. A sweep is always domain 0's rows, domain 1's rows, then
//! the interface rows (backwards: the reverse). Interior rows of the two domains touch
//! disjoint sets of bodies, so sweeping the two domains at once on two threads
//! (`parallel`) gives the same bits as sweeping them one after the other. The
//! velocities are stored by domain (each domain's particles and walls, then an empty
//! slot; the shared walls last), so two threads never write one cache line.

use super::Workspace;
use crate::contact::ContactSet;
use crate::world::{Side, World, is_wall};

/// Rows per colour block (module docs, "Sweep order"): small enough that a
/// block's rows stay close on the space-filling curve (they touch a few dozen bodies,
/// all in cache), large enough that each colour holds several independent rows.
const COLOUR_BLOCK: usize = 64;

/// The rows' order (module docs): fills `ws.order` (row `k` is contact point
/// `order[k]`), `ws.split`, and each body's velocity slot (`ws.slot`, `ws.slots`).
pub(super) fn schedule(world: &World, contacts: &ContactSet, ws: &mut Workspace) {
    let pts = &contacts.points;
    let b = &world.bodies;
    let n = b.len();
    ws.keys.clear();
    ws.order.clear();
    ws.split = [0, 0];

    // Domains: split the particles at the median centre coordinate across the longer
    // side of the frame; each wall parallel to the cut belongs to the domain on its
    // side, the two walls the cut crosses are shared.
    let ax = if world.frame_width() >= world.frame_height() {
        0
    } else {
        1
    };
    ws.coords.clear();
    ws.coords.extend(b.position.iter().map(|x| x[ax]));
    let cut = if n > 0 {
        let mid = n / 2;
        let (_, m, _) = ws.coords.select_nth_unstable_by(mid, |a, b| a.total_cmp(b));
        *m
    } else {
        0.0
    };
    ws.domain.clear();
    ws.domain
        .extend(b.position.iter().map(|x| (x[ax] >= cut) as u8));
    for side in Side::ALL {
        ws.domain.push(match (side.axis() == ax, side) {
            (true, Side::Left | Side::Bottom) => 0,
            (true, _) => 1,
            (false, _) => 2,
        });
    }
    let body = |id: u32| {
        if is_wall(id) {
            n + Side::of(id) as usize
        } else {
            id as usize
        }
    };

    // Velocity slots: domain 0's particles (in index order) and walls, one empty slot,
    // domain 1's, one empty slot, the shared walls. The two threads of a parallel
    // sweep then write disjoint, contiguous blocks, never one cache line (two 32-byte
    // slots) from both.
    ws.slot.clear();
    ws.slot.resize(n + 4, 0);
    let mut start = [0u32; 3];
    let mut count = [0u32; 3];
    for &d in &ws.domain {
        count[d as usize] += 1;
    }
    start[1] = count[0] + 1;
    start[2] = start[1] + count[1] + 1;
    let mut next = start;
    for (slot, &d) in ws.slot.iter_mut().zip(&ws.domain) {
        *slot = next[d as usize];
        next[d as usize] += 1;
    }
    let next = start[2] + count[2] + 1;
    ws.slots = next as usize;
    if pts.is_empty() {
        return;
    }

    // Morton code of the contact point on a grid of about one grain, within the class
    // (domain 0, domain 1, interface); ties broken by the point's index.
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
    let mut counts = [0usize; 3];
    ws.keys.extend(pts.iter().enumerate().map(|(i, c)| {
        let (da, db) = (ws.domain[body(c.a)], ws.domain[body(c.b)]);
        let class = if da == db && da < 2 { da } else { 2 };
        counts[class as usize] += 1;
        let q = (c.point - lo) * scale;
        let code = morton(q.x as u32, q.y as u32);
        ((class as u64) << 62) | ((code as u64) << 30) | i as u64
    }));
    debug_assert!(pts.len() < 1 << 30);
    ws.keys.sort_unstable();
    ws.order
        .extend(ws.keys.iter().map(|k| (*k & ((1 << 30) - 1)) as u32));
    ws.split = [counts[0], counts[0] + counts[1]];

    // Colour blocks: within each run of COLOUR_BLOCK rows of one class, give each row
    // the smallest colour that no earlier row of the block touching one of its bodies
    // has, then order the block by colour (stable): rows that follow each other within
    // a colour share no body, so their updates do not wait on each other.
    ws.colours.clear();
    ws.colours.resize(n + 4, 0);
    let bounds = [0, ws.split[0], ws.split[1], ws.order.len()];
    for c in 0..3 {
        let class = &mut ws.order[bounds[c]..bounds[c + 1]];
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

    #[test]
    fn morton_interleaves() {
        assert_eq!(morton(0, 0), 0);
        assert_eq!(morton(1, 0), 1);
        assert_eq!(morton(0, 1), 2);
        assert_eq!(morton(3, 3), 15);
    }
}
