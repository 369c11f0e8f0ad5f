//! grains: how particle shape controls the packing and strength of 2D granular media.
//!
//! The library behind the `grains` program. Layers, each importing only those before
//! it: [`math`] ← [`shape`] ← [`packing`]; [`shape`] ← [`world`] ← [`contact`] ←
//! [`effect`] ← [`solver`]; [`shape`] ← [`draw`] ← [`render`]; [`cli`] on top.

#![warn(missing_docs)]

pub mod cli;
pub mod contact;
pub mod draw;
pub mod effect;
pub mod law;
pub mod math;
pub mod packing;
pub mod render;
pub mod shape;
pub mod solver;
pub mod world;
