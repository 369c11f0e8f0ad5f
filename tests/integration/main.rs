mod app;
mod cli;
mod contact;
mod md;
mod packing;
mod render;
mod session;
mod shape;
