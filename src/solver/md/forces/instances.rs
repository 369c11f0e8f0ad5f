//! The disks' chunk of the force pass compiled three times — for the baseline, for
//! AVX2 and for AVX-512 (its VL subset, on 256-bit registers: the same lanes, twice
//! as many registers for the four-point force law) — and the one a solver runs.
//!
//! Every instance performs the same operations in the same order (Rust forms no fused
//! multiply–add by itself, and each lane of a vector operation is rounded as the scalar
//! one), so all give the same bits (tested). Each wider instance is called through a
//! wrapper that checks the CPU again (a cached load), so that a function pointer to it
//! is safe to call anywhere.

use super::{ChunkFn, Load, Pass, Sink, Totals, disk_chunk};
use crate::solver::md::Instructions;

/// The disk chunk for these effects on `instructions`.
pub(super) fn disk_chunk_fn(friction: bool, rotate: bool, instructions: Instructions) -> ChunkFn {
    match (friction, rotate) {
        (false, false) => pick::<false, false>(instructions),
        (false, true) => pick::<false, true>(instructions),
        // Friction makes bodies spin.
        (true, _) => pick::<true, true>(instructions),
    }
}

fn pick<const FRICTION: bool, const ROTATE: bool>(instructions: Instructions) -> ChunkFn {
    match instructions {
        Instructions::Baseline => baseline::<FRICTION, ROTATE>,
        Instructions::Avx2 => avx2::<FRICTION, ROTATE>,
        Instructions::Avx512 => avx512::<FRICTION, ROTATE>,
    }
}

#[inline(never)]
fn baseline<const FRICTION: bool, const ROTATE: bool>(
    pass: &Pass,
    pairs: std::ops::Range<usize>,
    lo: usize,
    load: &mut [Load],
    sink: &mut Sink,
) -> Totals {
    disk_chunk::<FRICTION, ROTATE, false>(pass, pairs, lo, load, sink)
}

fn avx2<const FRICTION: bool, const ROTATE: bool>(
    pass: &Pass,
    pairs: std::ops::Range<usize>,
    lo: usize,
    load: &mut [Load],
    sink: &mut Sink,
) -> Totals {
    #[cfg(target_arch = "x86_64")]
    if Instructions::Avx2 <= Instructions::detected() {
        // SAFETY: the CPU has AVX2, checked on the line above.
        return unsafe { avx2_body::<FRICTION, ROTATE>(pass, pairs, lo, load, sink) };
    }
    baseline::<FRICTION, ROTATE>(pass, pairs, lo, load, sink)
}

fn avx512<const FRICTION: bool, const ROTATE: bool>(
    pass: &Pass,
    pairs: std::ops::Range<usize>,
    lo: usize,
    load: &mut [Load],
    sink: &mut Sink,
) -> Totals {
    #[cfg(target_arch = "x86_64")]
    if Instructions::Avx512 <= Instructions::detected() {
        // SAFETY: the CPU has AVX2, AVX-512F and AVX-512VL, checked on the line above.
        return unsafe { avx512_body::<FRICTION, ROTATE>(pass, pairs, lo, load, sink) };
    }
    avx2::<FRICTION, ROTATE>(pass, pairs, lo, load, sink)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn avx2_body<const FRICTION: bool, const ROTATE: bool>(
    pass: &Pass,
    pairs: std::ops::Range<usize>,
    lo: usize,
    load: &mut [Load],
    sink: &mut Sink,
) -> Totals {
    disk_chunk::<FRICTION, ROTATE, true>(pass, pairs, lo, load, sink)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,avx512f,avx512vl")]
fn avx512_body<const FRICTION: bool, const ROTATE: bool>(
    pass: &Pass,
    pairs: std::ops::Range<usize>,
    lo: usize,
    load: &mut [Load],
    sink: &mut Sink,
) -> Totals {
    disk_chunk::<FRICTION, ROTATE, true>(pass, pairs, lo, load, sink)
}
