//! What the tests that run the `grains` binary share: running it, reading its output.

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
