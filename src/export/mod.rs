//! Exports of a state to other programs' input formats, so that a scene that outgrows
//! grains can be carried on elsewhere with the same particles and the same contact law.
//!
//! [`lammps`]: a disk packing as a LAMMPS data file and input script
//! (`gran/hooke/history`), with the gauges the script prints worked out the same way
//! on grains' side so that the two runs can be compared.
//!
//! This module builds text: it writes no files (the command line does, atomically)
//! and runs no phase (the caller brings the state, compacted or not, through the one
//! run loop of `sim::run`; the LAMMPS export steps a copy of it once, to read its
//! velocities at the positions' time).

pub mod lammps;
