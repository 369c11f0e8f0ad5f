mod cli;
mod md;
mod packing;
mod render;
mod session;
mod shape;
