//! The overlap correction on the positions (`CdParams::split_correction`, off by
//! default). After the update, the points still overlapping beyond the slop δ at the
//! end of the step are pushed apart by the fraction β of their excess (the same β and δ
//! as the velocity law's correction), by displacements found with projected
//! Gauss–Seidel sweeps over the step's own rows — normal parts only, no friction — on
//! pseudo-velocities that move the bodies and are then forgotten. The velocities, the
//! impulses and the walls' reactions of the step are untouched, so a correction leaves
//! no velocity behind: an inelastic impact does not rebound, and a packing at rest is
//! not agitated by its own overlaps. With it off, the correction is the bias of the
//! velocity law (`rows`), which lifts the grains out with a velocity they keep.
//!
//! What it does not do: solve the displacements exactly (at most
//! [`CORRECTION_SWEEPS`] sweeps: it corrects drift, again each step), nor move the
//! points that are open at the end of the step; a point it closes is seen by the next
//! step's detection.

use super::kernels::{Pass, Sums, Vels, norm, sweep_disks, sweep_general};
use super::rows::{DiskRow, Row, Vel};
use super::{CdSolver, Kernel};
use crate::math::{Real, Vec2};
use crate::world::{Side, World};

/// Most sweeps of a correction.
pub const CORRECTION_SWEEPS: u32 = 32;

/// A correction stops once a sweep changes the displacements by less than this
/// fraction of their size (the sweeps' convergence norm).
const CORRECTION_TOLERANCE: Real = 1e-3;

/// A row's copy for the correction: no impulse, no friction, and the displacement it
/// asks for as its bias (`u_n + bias ≥ 0`: the gap opens by at least `-bias`).
trait Corrector: Copy {
    fn corrector(&self, bias: Real) -> Self;
}

impl Corrector for Row {
    fn corrector(&self, bias: Real) -> Row {
        Row {
            rn: 0.0,
            rt: 0.0,
            mu: 0.0,
            bias,
            ..*self
        }
    }
}

impl Corrector for DiskRow {
    fn corrector(&self, bias: Real) -> DiskRow {
        DiskRow {
            rn: 0.0,
            rt: 0.0,
            mu: 0.0,
            bias,
            ..*self
        }
    }
}

/// The correctors of the rows whose end gap is below zero, into `out`: each asks its
/// gap to open by `β max(0, −g − δ)`.
fn correctors<R: Corrector>(
    rows: &[R],
    end_gap: &[Real],
    beta: Real,
    slop: Real,
    out: &mut Vec<R>,
) {
    out.clear();
    out.extend(
        rows.iter()
            .zip(end_gap)
            .filter(|&(_, &g)| g < 0.0)
            .map(|(r, &g)| r.corrector(-beta * (-g - slop).max(0.0))),
    );
}

/// Sweeps the correctors until their norm is below the tolerance or the cap; the
/// displacements are left in `disp`.
fn sweep<R>(rows: &mut [R], disp: &mut [Vel], kernel: fn(&mut [R], Vels, Pass) -> Sums) {
    let vels = Vels {
        ptr: disp.as_mut_ptr(),
        len: disp.len(),
    };
    let pass = Pass {
        backward: false,
        partial: false,
        omega: 1.0,
    };
    for _ in 0..CORRECTION_SWEEPS {
        if norm(kernel(rows, vels, pass)) < CORRECTION_TOLERANCE {
            return;
        }
    }
}

impl CdSolver {
    /// Moves the bodies apart where the step left them overlapping beyond the slop
    /// (module docs), from each row's gap at the end of the step (`ws.end_gap`, in the
    /// sweep order); nothing when no point overlaps beyond the slop.
    pub(super) fn correct_positions(&mut self, world: &mut World) {
        let p = self.params;
        let beta = p.overlap_correction * (self.step_dt / p.dt);
        let ws = &mut self.ws;
        if beta == 0.0 || !ws.end_gap.iter().any(|&g| g < -p.overlap_slop) {
            return;
        }
        ws.disp.clear();
        ws.disp.resize(ws.slots, Vel::default());
        if self.kernel.is_some_and(Kernel::disks) {
            let rows = &mut ws.correct_disk_rows;
            correctors(&ws.disk_rows, &ws.end_gap, beta, p.overlap_slop, rows);
            sweep(rows, &mut ws.disp, sweep_disks::<false>);
        } else {
            let rows = &mut ws.correct_rows;
            correctors(&ws.rows, &ws.end_gap, beta, p.overlap_slop, rows);
            sweep(rows, &mut ws.disp, sweep_general::<false>);
        }
        let n = world.bodies.len();
        let b = &mut world.bodies;
        for i in 0..n {
            let d = ws.disp[ws.slot[i] as usize];
            b.position[i] += Vec2::new(d.x, d.y);
            b.angle[i] += d.w;
        }
        for side in Side::ALL {
            let d = ws.disp[ws.slot[n + side as usize] as usize];
            world.walls[side as usize].coordinate += if side.axis() == 0 { d.x } else { d.y };
        }
    }
}
