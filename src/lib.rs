//! grains: how particle shape controls the packing and strength of 2D granular media.
//!
//! The library behind the `grains` program. Layers, each importing only those before
//! it: [`math`] ← [`shape`] ← [`packing`]; [`shape`] ← [`world`] ← [`contact`] ← [`law`] ←
//! [`effect`] ← [`solver`]; [`math`] ← [`limits`] ← [`solver`] (the ranges of every setting); [`shape`] ← [`draw`] ← [`render`]; [`sim`], [`render`] ←
//! [`app`] (the explorer's model, no terminal types) ← [`ui`] (ratatui); [`sim`] ← [`export`] (other programs' inputs); [`cli`] on top.

#![warn(missing_docs)]

pub mod app;
pub mod bench;
pub mod cli;
pub mod contact;
pub mod draw;
pub mod effect;
pub mod export;
pub mod law;
pub mod limits;
pub mod math;
pub mod measure;
pub mod packing;
pub mod parry;
pub mod peers;
pub mod render;
pub mod scene;
pub mod session;
pub mod shape;
pub mod sim;
pub mod solver;
pub mod study;
pub mod ui;
pub mod world;
