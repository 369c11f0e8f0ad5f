mod cli;
mod md;
mod packing;
mod render;
mod shape;
