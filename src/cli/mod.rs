//! The command line: one file per subcommand, argument types parsed and validated by
//! clap (with `--help` on every subcommand), then handed to the library.
//!
//! `main.rs` only parses, dispatches and prints errors. Input errors ([`CliError::Input`])
//! exit with code 2 and one message naming the value and what is allowed; failures while
//! working (a file that cannot be written) exit with code 1.

use crate::shape::{Family, parse_eta};
use clap::{Parser, Subcommand};

pub mod explore;
pub mod pack;
pub mod replay;
pub mod run;
pub mod scene_args;
pub mod shape;
pub mod snapshot;

/// grains: particle shape and the packing and strength of 2D granular media.
#[derive(Debug, Parser)]
#[command(name = "grains", version, about, long_about = None)]
pub struct Cli {
    /// What to do; with none, the explorer opens on the default scene.
    #[command(subcommand)]
    pub command: Option<Command>,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Print a shape's exact numbers (ν, area, polar moment) for R = 1.
    Shape(shape::ShapeArgs),
    /// Build a reference disk packing by geometric deposition and inscribe a family in it.
    Pack(pack::PackArgs),
    /// Open the live terminal explorer on a scene (the default when no command is given).
    Explore(explore::ExploreArgs),
    /// Run a scene headless: compaction and shear with a progress bar, metrics CSV, summary.
    Run(run::RunArgs),
    /// Play a recorded session in the terminal explorer; or summarise it, verify it,
    /// branch it from a frame, export a GIF or draw one frame.
    Replay(replay::ReplayArgs),
    /// Run a scene's compaction (and shear to a strain) headless and write a picture of
    /// the final state, optionally with its ParaView (VTK) export.
    Snapshot(snapshot::SnapshotArgs),
}

/// Why a command failed.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// Bad input: the message names the value and what is allowed (exit code 2).
    #[error("{0}")]
    Input(String),
    /// Something failed while working (exit code 1).
    #[error("{0}")]
    Failed(String),
}

impl CliError {
    /// The process exit code for this error: 2 for bad input, 1 otherwise.
    pub fn exit_code(&self) -> i32 {
        match self {
            CliError::Input(_) => 2,
            CliError::Failed(_) => 1,
        }
    }
}

impl From<crate::shape::ShapeError> for CliError {
    fn from(e: crate::shape::ShapeError) -> Self {
        CliError::Input(e.to_string())
    }
}

impl From<crate::packing::PackingError> for CliError {
    fn from(e: crate::packing::PackingError) -> Self {
        CliError::Input(e.to_string())
    }
}

impl From<crate::render::RenderError> for CliError {
    fn from(e: crate::render::RenderError) -> Self {
        match e {
            crate::render::RenderError::BadSize(..) => CliError::Input(e.to_string()),
            _ => CliError::Failed(e.to_string()),
        }
    }
}

/// Runs a parsed command line.
pub fn run(cli: Cli) -> Result<(), CliError> {
    match cli
        .command
        .unwrap_or_else(|| Command::Explore(Default::default()))
    {
        Command::Shape(a) => shape::run(a),
        Command::Pack(a) => pack::run(a),
        Command::Explore(a) => explore::run(a),
        Command::Run(a) => run::run(a),
        Command::Replay(a) => replay::run(a),
        Command::Snapshot(a) => snapshot::run(a),
    }
}

/// clap value parser for a shape family.
pub fn family_arg(s: &str) -> Result<Family, String> {
    s.parse::<Family>().map_err(|e| e.to_string())
}

/// clap value parser for η (a number, or `eta0`).
pub fn eta_arg(s: &str) -> Result<f64, String> {
    parse_eta(s).map_err(|e| e.to_string())
}

/// clap value parser for a particle count: a whole number from 1 to 10 000 000.
pub fn count_arg(s: &str) -> Result<usize, String> {
    match s.trim().parse::<usize>() {
        Ok(n) if (1..=10_000_000).contains(&n) => Ok(n),
        _ => Err(format!(
            "'{s}' is not a particle count: give a whole number from 1 to 10000000"
        )),
    }
}

/// clap value parser for a positive finite length.
pub fn positive_arg(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        _ => Err(format!("'{s}' is not a positive number")),
    }
}
