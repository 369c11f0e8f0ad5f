mod cli;
mod packing;
mod shape;
