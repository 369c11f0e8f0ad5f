//! grains: how particle shape controls the packing and strength of 2D granular media.
//!
//! The library behind the `grains` program. Layers, each importing only those before
//! it (see the README and DESIGN notes): [`math`] ← [`shape`] ← [`packing`];
//! [`shape`] ← [`draw`] ← [`render`]; [`cli`] on top.

#![warn(missing_docs)]

pub mod cli;
pub mod draw;
pub mod math;
pub mod packing;
pub mod render;
pub mod shape;
