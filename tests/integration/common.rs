//! What several test modules share: running the `grains` binary and reading its
//! output; a world of given bodies in a given frame.

use grains::math::{Real, Vec2};
use grains::packing::Packing;
use grains::shape::Shape;
use grains::world::{Side, World};
use std::ffi::OsStr;
use std::process::{Command, Output};

/// Runs the `grains` binary with `args` and waits for it.
pub fn grains<S: AsRef<OsStr>>(args: &[S]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_grains"))
        .args(args)
        .output()
        .expect("the grains binary runs")
}

/// A stream's bytes as text.
pub fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// A world of the given bodies (shape, centre, angle) inside walls `[left, right] ×
/// [bottom, top]`, density 1, everything at rest, walls fixed; `seed` seeds the
/// world's random stream.
pub fn world_in(
    bodies: &[(Shape, Vec2, Real)],
    [left, right, bottom, top]: [Real; 4],
    seed: u64,
) -> World {
    let p = Packing {
        shapes: bodies.iter().map(|b| b.0.clone()).collect(),
        centres: bodies.iter().map(|b| b.1).collect(),
        angles: bodies.iter().map(|b| b.2).collect(),
        width: right - left,
        height: top - bottom,
    };
    let mut w = grains::sim::world_of(&p, 1.0, seed);
    w.walls[Side::Left as usize].coordinate = left;
    w.walls[Side::Right as usize].coordinate = right;
    w.walls[Side::Bottom as usize].coordinate = bottom;
    w.walls[Side::Top as usize].coordinate = top;
    w
}
