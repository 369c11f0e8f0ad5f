mod cli;
mod packing;
mod render;
mod shape;
