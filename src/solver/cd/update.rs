//! The update stage of CD: the θ-method `x⁺ = x⁻ + dt ((1 − θ) v⁻ + θ v⁺)` for the
//! particles' positions and angles and the walls' coordinates, with `v⁺` the solved
//! velocities; the impulses stored in the contact set for the next warm start; the
//! walls' reactions (the particles' impulse on each wall along its axis, over dt); the
//! largest interpenetration at the end of the step, from each row's end gap
//! `g + dt ((1 − θ) u_n⁻ + θ u_n⁺)` (before the correction on the positions, if it is
//! on: `correction`); and whether any value became non-finite.

use super::rows::{RowData, Vel};
use super::{CdSolver, Kernel, Workspace};
use crate::contact::ContactSet;
use crate::math::{Real, Vec2};
use crate::solver::UpdateOutcome;
use crate::world::{Side, World, is_wall};

impl CdSolver {
    /// The update stage: stores the impulses, advances bodies and walls with the
    /// θ-method, sets the walls' reactions.
    pub(super) fn update_bodies(
        &mut self,
        world: &mut World,
        contacts: &mut ContactSet,
    ) -> UpdateOutcome {
        let (dt, theta) = (self.step_dt, self.params.theta);
        self.impulse_dt = Some(dt);
        let n = world.bodies.len();
        let split = self.params.split_correction;
        let mut end_gap = std::mem::take(&mut self.ws.end_gap);
        end_gap.clear();
        let ws = &self.ws;
        let points = ws.order.len();
        let mut reaction = [0.0; 4];
        let gaps = split.then_some(&mut end_gap);
        let (mut non_finite, max_overlap) = if self.kernel.is_some_and(Kernel::disks) {
            store(&ws.disk_rows, ws, contacts, dt, theta, &mut reaction, gaps)
        } else {
            store(&ws.rows, ws, contacts, dt, theta, &mut reaction, gaps)
        };
        let b = &mut world.bodies;
        for i in 0..n {
            let k = ws.slot[i] as usize;
            let (v0, v) = (ws.vel0[k], ws.vel[k]);
            b.position[i] += dt
                * Vec2::new(
                    (1.0 - theta) * v0.x + theta * v.x,
                    (1.0 - theta) * v0.y + theta * v.y,
                );
            b.angle[i] += dt * ((1.0 - theta) * v0.w + theta * v.w);
            b.velocity[i] = Vec2::new(v.x, v.y);
            b.spin[i] = v.w;
            non_finite |= !(v.x.is_finite() && v.y.is_finite() && v.w.is_finite());
            non_finite |= !(b.position[i].x.is_finite() && b.position[i].y.is_finite());
        }
        for side in Side::ALL {
            let ax = side.axis();
            let k = ws.slot[n + side as usize] as usize;
            let pick = |v: Vel| if ax == 0 { v.x } else { v.y };
            let (v0, v) = (pick(ws.vel0[k]), pick(ws.vel[k]));
            let w = &mut world.walls[side as usize];
            w.coordinate += dt * ((1.0 - theta) * v0 + theta * v);
            w.velocity = v;
            w.reaction = reaction[side as usize] / dt;
            non_finite |= !(w.coordinate.is_finite() && w.velocity.is_finite());
        }
        self.ws.end_gap = end_gap;
        if split {
            self.correct_positions(world);
        }
        UpdateOutcome {
            max_overlap,
            non_finite,
            contacts: points,
        }
    }
}

/// The update stage for the rows: stores the impulses in the contact set, adds the walls'
/// impulses to `reaction`, and returns (non-finite impulse found, largest overlap at
/// the end of the step).
fn store<R: RowData>(
    rows: &[R],
    ws: &Workspace,
    contacts: &mut ContactSet,
    dt: Real,
    theta: Real,
    reaction: &mut [Real; 4],
    mut end_gaps: Option<&mut Vec<Real>>,
) -> (bool, Real) {
    let mut non_finite = false;
    let mut max_overlap: Real = 0.0;
    for (k, r) in rows.iter().enumerate() {
        let (rn, rt) = r.impulses();
        let st = &mut contacts.state[ws.order[k] as usize];
        st.normal_impulse = rn;
        st.tangent_impulse = rt;
        non_finite |= !(rn.is_finite() && rt.is_finite());
        let un = r.normal_velocity(&ws.vel);
        let end_gap = ws.gap[k] + dt * ((1.0 - theta) * ws.un0[k] + theta * un);
        max_overlap = max_overlap.max(-end_gap);
        if let Some(g) = end_gaps.as_deref_mut() {
            g.push(end_gap);
        }
        let id = contacts.points[ws.order[k] as usize].b;
        if is_wall(id) {
            let side = Side::of(id) as usize;
            let (nx, ny) = r.normal();
            // Impulse on the wall (body b): r_n n + r_t t, t = perp(n).
            let imp = if Side::ALL[side].axis() == 0 {
                rn * nx - rt * ny
            } else {
                rn * ny + rt * nx
            };
            reaction[side] += imp;
        }
    }
    (non_finite, max_overlap)
}
