//! The chunks of the force pass — the disks' ([`disk_chunk`]) and the general one
//! ([`run_chunk`]) — compiled for the baseline, for AVX2 and for AVX-512 (its F and VL
//! subsets, on 256-bit registers: the same lanes, twice as many registers for the
//! four-point force law), and the one a solver runs.
//!
//! Every instance performs the same operations in the same order (Rust forms no fused
//! multiply–add by itself, and each lane of a vector operation is rounded as the scalar
//! one), so all give the same bits (tested). Each wider instance is called through a
//! wrapper that checks the CPU again (a cached load), so that a function pointer to it
//! is safe to call anywhere.

use super::{ChunkFn, Load, Pass, Sink, Totals, disk_chunk, run_chunk};
use crate::solver::md::Instructions;

/// The chunk for a packing of disks only (`disks`) or of any shapes, for these effects,
/// on `instructions`.
pub(super) fn chunk_fn(
    disks: bool,
    friction: bool,
    rotate: bool,
    instructions: Instructions,
) -> ChunkFn {
    match (disks, friction, rotate) {
        (true, false, false) => pick::<true, false, false>(instructions),
        (true, false, true) => pick::<true, false, true>(instructions),
        // Friction makes bodies spin.
        (true, true, _) => pick::<true, true, true>(instructions),
        // Shapes other than disks always spin (a frictionless contact off the centre
        // line exerts a torque).
        (false, false, _) => pick::<false, false, true>(instructions),
        (false, true, _) => pick::<false, true, true>(instructions),
    }
}

fn pick<const DISKS: bool, const FRICTION: bool, const ROTATE: bool>(
    instructions: Instructions,
) -> ChunkFn {
    match instructions {
        Instructions::Baseline => baseline::<DISKS, FRICTION, ROTATE>,
        Instructions::Avx2 => avx2::<DISKS, FRICTION, ROTATE>,
        Instructions::Avx512 => avx512::<DISKS, FRICTION, ROTATE>,
    }
}

/// The chunk of either kind, inlined into each instance.
#[inline(always)]
fn body<const DISKS: bool, const FRICTION: bool, const ROTATE: bool, const LANES: bool>(
    pass: &Pass,
    pairs: std::ops::Range<usize>,
    lo: usize,
    load: &mut [Load],
    sink: &mut Sink,
) -> Totals {
    if DISKS {
        disk_chunk::<FRICTION, ROTATE, LANES>(pass, pairs, lo, load, sink)
    } else {
        run_chunk::<FRICTION, ROTATE, LANES>(pass, pairs, lo, load, sink)
    }
}

#[inline(never)]
fn baseline<const DISKS: bool, const FRICTION: bool, const ROTATE: bool>(
    pass: &Pass,
    pairs: std::ops::Range<usize>,
    lo: usize,
    load: &mut [Load],
    sink: &mut Sink,
) -> Totals {
    body::<DISKS, FRICTION, ROTATE, false>(pass, pairs, lo, load, sink)
}

fn avx2<const DISKS: bool, const FRICTION: bool, const ROTATE: bool>(
    pass: &Pass,
    pairs: std::ops::Range<usize>,
    lo: usize,
    load: &mut [Load],
    sink: &mut Sink,
) -> Totals {
    #[cfg(target_arch = "x86_64")]
    if Instructions::Avx2 <= Instructions::detected() {
        // SAFETY: the CPU has AVX2, checked on the line above.
        return unsafe { avx2_body::<DISKS, FRICTION, ROTATE>(pass, pairs, lo, load, sink) };
    }
    baseline::<DISKS, FRICTION, ROTATE>(pass, pairs, lo, load, sink)
}

fn avx512<const DISKS: bool, const FRICTION: bool, const ROTATE: bool>(
    pass: &Pass,
    pairs: std::ops::Range<usize>,
    lo: usize,
    load: &mut [Load],
    sink: &mut Sink,
) -> Totals {
    #[cfg(target_arch = "x86_64")]
    if Instructions::Avx512 <= Instructions::detected() {
        // SAFETY: the CPU has AVX2, AVX-512F and AVX-512VL, checked on the line above.
        return unsafe { avx512_body::<DISKS, FRICTION, ROTATE>(pass, pairs, lo, load, sink) };
    }
    avx2::<DISKS, FRICTION, ROTATE>(pass, pairs, lo, load, sink)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn avx2_body<const DISKS: bool, const FRICTION: bool, const ROTATE: bool>(
    pass: &Pass,
    pairs: std::ops::Range<usize>,
    lo: usize,
    load: &mut [Load],
    sink: &mut Sink,
) -> Totals {
    body::<DISKS, FRICTION, ROTATE, true>(pass, pairs, lo, load, sink)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,avx512f,avx512vl")]
fn avx512_body<const DISKS: bool, const FRICTION: bool, const ROTATE: bool>(
    pass: &Pass,
    pairs: std::ops::Range<usize>,
    lo: usize,
    load: &mut [Load],
    sink: &mut Sink,
) -> Totals {
    body::<DISKS, FRICTION, ROTATE, true>(pass, pairs, lo, load, sink)
}
