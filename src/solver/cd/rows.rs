//! The contact solve's set-up: each body's start and free velocity in its slot, one
//! row per contact point in the sweep order (`schedule`), and the warm start.
//!
//! **The law a row imposes: Signorini with gap anticipation.** A point detected at gap
//! `g` with normal relative velocity `u_n⁻` at the start of the step reaches, after the
//! explicit part of the θ-update, the predicted gap `g* = g + (1 − θ) dt u_n⁻` (LMGC90's
//! "gap at the θ configuration"). The law is imposed on
//!
//! ```text
//! U_n = u_n⁺ + (max(g*, 0) + β min(g* + δ, 0)) / dt,      0 ≤ r_n ⊥ U_n ≥ 0
//! ```
//!
//! * open point (`g* > 0`): it closes by at most `g*` over the whole displacement
//!   `dt u_n⁺`, so the next step's explicit move `(1 − θ) dt u_n⁺` does not create
//!   penetration (dividing by `θ dt` instead would let it push the point in by
//!   `(1 − θ)/θ` of the gap);
//! * closed point (`g* ≤ 0`): `u_n⁺ ≥ 0` (restitution 0), and beyond the slop δ
//!   (`CdParams::overlap_slop`) `u_n⁺ ≥ −β (g* + δ)/dt`: a fraction β
//!   (`CdParams::overlap_correction`, per step of the nominal length) of the excess
//!   is removed per step, so penetration left by drift (linearised rotations, curved
//!   surfaces, points found late) is corrected down to δ.
//!
//! Without an overlap this is Moreau's velocity Signorini condition `0 ≤ r_n ⊥ u_n⁺ ≥ 0`;
//! the tangential law is exact Coulomb on `u_t⁺`. No restitution.
//!
//! **Degrees of freedom.** Particles are rigid bodies with 3 DOF; when nothing can make
//! them spin (every particle a disk, no friction) rotations are left out (2 DOF). Walls
//! have one DOF along their axis, with the start velocity, free velocity and inverse
//! mass their drive gives (`effect::wall_drive`); a wall does not move tangentially, so
//! a friction impulse on it acts on the particle only. Disk rows ([`DiskRow`]) drop the
//! lever arms along `n` (`w_nt = 0`) and carry `1 / w_nn` and `1 / w_tt`; general rows
//! ([`Row`]) carry the reciprocals of their local solve (`law::LocalInverses`).
//!
//! **Warm start.** Each point starts from the impulses it had at the end of the last
//! step (kept in the contact set by key), multiplied by `dt / dt_last` so that they
//! stand for the same forces when the step changes ([`CdSolver::set_time_step`], the
//! step control); a point without friction starts with no tangential impulse.

use super::schedule::schedule;
use super::{CdSolver, Kernel, Workspace};
use crate::contact::ContactSet;
use crate::effect::{Effects, FreeMotion};
use crate::law::cd as law;
use crate::math::{Real, cross, perp};
use crate::shape::Family;
use crate::world::{Side, World, is_wall};

/// A body's velocity in the compact array the sweeps update in place: particles
/// `0..N`, then the four walls `N + side`. Half a cache line, never straddling two.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C, align(32))]
pub(super) struct Vel {
    pub(super) x: Real,
    pub(super) y: Real,
    pub(super) w: Real,
    _pad: Real,
}

/// One contact point between general (non-circular) bodies as the sweeps see it:
/// everything they need in one record, in the order the kernel reads it.
#[derive(Clone, Copy, Debug, Default)]
#[repr(C)]
pub(super) struct Row {
    pub(super) a: u32,
    pub(super) b: u32,
    pub(super) nx: Real,
    pub(super) ny: Real,
    // Lever arms: ca_n = (x_point − x_a) × n, ca_t = ... × t; same for b.
    pub(super) ca_n: Real,
    pub(super) ca_t: Real,
    pub(super) cb_n: Real,
    pub(super) cb_t: Real,
    // Anticipation term of U_n (length / time).
    pub(super) bias: Real,
    pub(super) rn: Real,
    pub(super) rt: Real,
    pub(super) w_nn: Real,
    pub(super) w_nt: Real,
    pub(super) w_tt: Real,
    pub(super) mu: Real,
    // Reciprocals of the local solve, computed once per step.
    pub(super) inv: law::LocalInverses,
    // Inverse mass of a; of b along n and along t (a wall moves only along n).
    pub(super) ima: Real,
    pub(super) imb_n: Real,
    pub(super) imb_t: Real,
    // Inverse inertias times lever arms (angular velocity change per unit impulse).
    pub(super) ka_n: Real,
    pub(super) ka_t: Real,
    pub(super) kb_n: Real,
    pub(super) kb_t: Real,
}

/// One contact point when every particle is a disk: the lever arms along `n` vanish
/// (`w_nt = 0`), so the row drops them and carries `1 / w_nn`, `1 / w_tt` instead,
/// which takes the two divisions off each local solve. 144 bytes, against 200 for
/// [`Row`].
#[derive(Clone, Copy, Debug, Default)]
#[repr(C)]
pub(super) struct DiskRow {
    pub(super) a: u32,
    pub(super) b: u32,
    pub(super) nx: Real,
    pub(super) ny: Real,
    // Lever arms along t: ca_t = (x_point − x_a) × t; same for b (0 on a wall).
    pub(super) ca_t: Real,
    pub(super) cb_t: Real,
    pub(super) bias: Real,
    pub(super) rn: Real,
    pub(super) rt: Real,
    pub(super) inv_nn: Real,
    pub(super) inv_tt: Real,
    pub(super) mu: Real,
    pub(super) ima: Real,
    pub(super) imb_n: Real,
    pub(super) imb_t: Real,
    // Inverse inertia times lever arm along t.
    pub(super) ka_t: Real,
    pub(super) kb_t: Real,
    pub(super) w_nn: Real,
    pub(super) w_tt: Real,
}

/// What the common stages (warm start, storing impulses, end gaps) need of a row.
pub(super) trait RowData: Copy + Send {
    fn impulses(&self) -> (Real, Real);
    /// The velocity slots of the row's two bodies, `a`'s first.
    fn slots(&self) -> (u32, u32);
    fn normal(&self) -> (Real, Real);
    /// Normal relative velocity `u_n` of the point for the velocities `vel`.
    fn normal_velocity(&self, vel: &[Vel]) -> Real;
    /// Applies the impulse `(dn, dt)` to the row's bodies (`+` on b, `−` on a).
    fn apply(&self, vel: &mut [Vel], dn: Real, dt: Real);
    /// Sets the impulses, leaving the velocities alone (`nncg`, which moves them
    /// itself).
    fn set_impulses(&mut self, rn: Real, rt: Real);
}

impl RowData for Row {
    fn impulses(&self) -> (Real, Real) {
        (self.rn, self.rt)
    }
    fn slots(&self) -> (u32, u32) {
        (self.a, self.b)
    }
    fn set_impulses(&mut self, rn: Real, rt: Real) {
        self.rn = rn;
        self.rt = rt;
    }
    fn normal(&self) -> (Real, Real) {
        (self.nx, self.ny)
    }
    fn normal_velocity(&self, vel: &[Vel]) -> Real {
        let (va, vb) = (vel[self.a as usize], vel[self.b as usize]);
        self.nx * (vb.x - va.x) + self.ny * (vb.y - va.y) + self.cb_n * vb.w - self.ca_n * va.w
    }
    fn apply(&self, vel: &mut [Vel], dn: Real, dtg: Real) {
        let (px, py) = (dn * self.nx - dtg * self.ny, dn * self.ny + dtg * self.nx);
        let va = &mut vel[self.a as usize];
        va.x -= self.ima * px;
        va.y -= self.ima * py;
        va.w -= self.ka_n * dn + self.ka_t * dtg;
        let vb = &mut vel[self.b as usize];
        let (bn, bt) = (self.imb_n * dn, self.imb_t * dtg);
        vb.x += bn * self.nx - bt * self.ny;
        vb.y += bn * self.ny + bt * self.nx;
        vb.w += self.kb_n * dn + self.kb_t * dtg;
    }
}

impl RowData for DiskRow {
    fn impulses(&self) -> (Real, Real) {
        (self.rn, self.rt)
    }
    fn slots(&self) -> (u32, u32) {
        (self.a, self.b)
    }
    fn set_impulses(&mut self, rn: Real, rt: Real) {
        self.rn = rn;
        self.rt = rt;
    }
    fn normal(&self) -> (Real, Real) {
        (self.nx, self.ny)
    }
    fn normal_velocity(&self, vel: &[Vel]) -> Real {
        let (va, vb) = (vel[self.a as usize], vel[self.b as usize]);
        self.nx * (vb.x - va.x) + self.ny * (vb.y - va.y)
    }
    fn apply(&self, vel: &mut [Vel], dn: Real, dtg: Real) {
        let (px, py) = (dn * self.nx - dtg * self.ny, dn * self.ny + dtg * self.nx);
        let va = &mut vel[self.a as usize];
        va.x -= self.ima * px;
        va.y -= self.ima * py;
        va.w -= self.ka_t * dtg;
        let vb = &mut vel[self.b as usize];
        let (bn, bt) = (self.imb_n * dn, self.imb_t * dtg);
        vb.x += bn * self.nx - bt * self.ny;
        vb.y += bn * self.ny + bt * self.nx;
        vb.w += self.kb_t * dtg;
    }
}

impl CdSolver {
    /// The contact solve's set-up: sweep order and velocity slots, the start and free
    /// velocities of every body in its slot, one row per contact point, warm start.
    pub(super) fn prepare_rows(
        &mut self,
        world: &World,
        contacts: &ContactSet,
        motion: &FreeMotion,
        effects: &Effects,
    ) {
        let b = &world.bodies;
        // Sweep order and velocity slots (needs positions only).
        schedule(world, contacts, &mut self.ws, self.domain_particles);
        let wall_im = free_velocities(world, motion, &mut self.ws);

        // Kernel.
        let friction = effects.friction.is_some();
        let all_disks = b.shape.iter().all(|s| s.family() == Family::Disk);
        let kernel = match (friction, all_disks) {
            (false, true) => Kernel::FrictionlessDisks,
            (false, false) => Kernel::Frictionless,
            (true, true) => Kernel::FrictionDisks,
            (true, false) => Kernel::Friction,
        };
        self.kernel = Some(kernel);

        self.build_rows(world, contacts, motion.dt, effects, kernel, wall_im);
        let ws = &mut self.ws;
        if all_disks {
            warm_start(&ws.disk_rows, &mut ws.vel);
        } else {
            warm_start(&ws.rows, &mut ws.vel);
        }
    }

    /// One row per contact point, in the sweep order, with its warm-start impulses.
    fn build_rows(
        &mut self,
        world: &World,
        contacts: &ContactSet,
        dt: Real,
        effects: &Effects,
        kernel: Kernel,
        wall_im: [Real; 4],
    ) {
        let p = self.params;
        let n = world.bodies.len();
        let b = &world.bodies;
        let ws = &mut self.ws;
        let friction = effects.friction.is_some();
        let all_disks = kernel.disks();
        let rot = kernel != Kernel::FrictionlessDisks;
        // β per step of the nominal length: a step shortened by the step control removes
        // its share, so that the correction's speed β δ / dt does not grow as steps
        // shrink (which would throw colliding grains apart). Exactly β at dt = p.dt.
        let (theta, slop) = (p.theta, p.overlap_slop);
        // With the correction on the positions, the law keeps the anticipation only.
        let beta = if p.split_correction {
            0.0
        } else {
            p.overlap_correction * (dt / p.dt)
        };
        let warm = if p.warm_start {
            dt / self.impulse_dt.unwrap_or(dt)
        } else {
            0.0
        };
        let pts = &contacts.points;
        ws.rows.clear();
        ws.disk_rows.clear();
        ws.un0.clear();
        ws.gap.clear();
        for &ci in &ws.order {
            let c = &pts[ci as usize];
            let st = &contacts.state[ci as usize];
            let ia = c.a as usize;
            let (nx, ny) = (c.normal.x, c.normal.y);
            let t = perp(c.normal);
            let disk_a = b.shape[ia].family() == Family::Disk;
            let ra = c.point - b.position[ia];
            let (ca_n, ca_t) = if disk_a {
                (0.0, cross(ra, t))
            } else {
                (cross(ra, c.normal), cross(ra, t))
            };
            let ima = 1.0 / b.mass[ia];
            let iia = if rot { 1.0 / b.inertia[ia] } else { 0.0 };
            let (ib, cb_n, cb_t, imb_n, imb_t, iib) = if is_wall(c.b) {
                let side = Side::of(c.b);
                (
                    n + side as usize,
                    0.0,
                    0.0,
                    wall_im[side as usize],
                    0.0,
                    0.0,
                )
            } else {
                let ib = c.b as usize;
                let rb = c.point - b.position[ib];
                let cb_n = if b.shape[ib].family() == Family::Disk {
                    0.0
                } else {
                    cross(rb, c.normal)
                };
                let im = 1.0 / b.mass[ib];
                let ii = if rot { 1.0 / b.inertia[ib] } else { 0.0 };
                (ib, cb_n, cross(rb, t), im, im, ii)
            };
            let mu = if friction {
                effects.mu(is_wall(c.b))
            } else {
                0.0
            };
            let w_nn = ima + imb_n + iia * ca_n * ca_n + iib * cb_n * cb_n;
            let w_tt = ima + imb_t + iia * ca_t * ca_t + iib * cb_t * cb_t;
            let w_nt = iia * ca_n * ca_t + iib * cb_n * cb_t;
            let (sa, sb) = (ws.slot[ia] as usize, ws.slot[ib] as usize);
            let (va, vb) = (ws.vel0[sa], ws.vel0[sb]);
            let mut un0 = nx * (vb.x - va.x) + ny * (vb.y - va.y);
            if rot {
                un0 += cb_n * vb.w - ca_n * va.w;
            }
            let gs = c.gap + (1.0 - theta) * dt * un0;
            let bias = (gs.max(0.0) + beta * (gs + slop).min(0.0)) / dt;
            let (rn, rt) = if warm != 0.0 {
                (
                    warm * st.normal_impulse,
                    if mu > 0.0 {
                        warm * st.tangent_impulse
                    } else {
                        0.0
                    },
                )
            } else {
                (0.0, 0.0)
            };
            let parts = Parts {
                a: sa as u32,
                b: sb as u32,
                nx,
                ny,
                ca_n,
                ca_t,
                cb_n,
                cb_t,
                bias,
                rn,
                rt,
                w_nn,
                w_nt,
                w_tt,
                mu,
                ima,
                imb_n,
                imb_t,
                iia,
                iib,
            };
            if all_disks {
                ws.disk_rows.push(parts.disk_row());
            } else {
                ws.rows.push(parts.row());
            }
            ws.un0.push(un0);
            ws.gap.push(c.gap);
        }
    }
}

/// A contact point's row before it is packed for its kernel: the bodies' slots, the
/// normal, the lever arms, the local Delassus entries, the inverse masses (of `b` along
/// `n` and `t`) and inertias, the anticipation term, the starting impulses and μ.
struct Parts {
    a: u32,
    b: u32,
    nx: Real,
    ny: Real,
    ca_n: Real,
    ca_t: Real,
    cb_n: Real,
    cb_t: Real,
    bias: Real,
    rn: Real,
    rt: Real,
    w_nn: Real,
    w_nt: Real,
    w_tt: Real,
    mu: Real,
    ima: Real,
    imb_n: Real,
    imb_t: Real,
    iia: Real,
    iib: Real,
}

impl Parts {
    /// The row of the disk kernels (`ca_n = cb_n = 0`).
    fn disk_row(&self) -> DiskRow {
        DiskRow {
            a: self.a,
            b: self.b,
            nx: self.nx,
            ny: self.ny,
            ca_t: self.ca_t,
            cb_t: self.cb_t,
            bias: self.bias,
            rn: self.rn,
            rt: self.rt,
            inv_nn: 1.0 / self.w_nn,
            inv_tt: 1.0 / self.w_tt,
            mu: self.mu,
            ima: self.ima,
            imb_n: self.imb_n,
            imb_t: self.imb_t,
            ka_t: self.iia * self.ca_t,
            kb_t: self.iib * self.cb_t,
            w_nn: self.w_nn,
            w_tt: self.w_tt,
        }
    }

    /// The row of the general kernels.
    fn row(&self) -> Row {
        Row {
            a: self.a,
            b: self.b,
            nx: self.nx,
            ny: self.ny,
            ca_n: self.ca_n,
            ca_t: self.ca_t,
            cb_n: self.cb_n,
            cb_t: self.cb_t,
            bias: self.bias,
            rn: self.rn,
            rt: self.rt,
            w_nn: self.w_nn,
            w_nt: self.w_nt,
            w_tt: self.w_tt,
            mu: self.mu,
            inv: law::LocalInverses::new(self.w_nn, self.w_nt, self.w_tt, self.mu),
            ima: self.ima,
            imb_n: self.imb_n,
            imb_t: self.imb_t,
            ka_n: self.iia * self.ca_n,
            ka_t: self.iia * self.ca_t,
            kb_n: self.iib * self.cb_n,
            kb_t: self.iib * self.cb_t,
        }
    }
}

/// The start and free velocities of every body in its slot (`ws.vel0`, `ws.vel`): the
/// particles' from the free motion of the effects (their own velocities without a body
/// effect), the walls' from their drives. Returns the walls' inverse masses along
/// their axes.
fn free_velocities(world: &World, motion: &FreeMotion, ws: &mut Workspace) -> [Real; 4] {
    let n = world.bodies.len();
    let b = &world.bodies;
    // Start and free velocities of the particles, each in its slot.
    ws.vel0.clear();
    ws.vel0.resize(ws.slots, Vel::default());
    ws.vel.clear();
    ws.vel.resize(ws.slots, Vel::default());
    let free = motion.bodies();
    for i in 0..n {
        let v = Vel {
            x: b.velocity[i].x,
            y: b.velocity[i].y,
            w: b.spin[i],
            _pad: 0.0,
        };
        let f = match free {
            Some((fv, fw)) => Vel {
                x: fv[i].x,
                y: fv[i].y,
                w: fw[i],
                _pad: 0.0,
            },
            None => v,
        };
        let k = ws.slot[i] as usize;
        ws.vel0[k] = v;
        ws.vel[k] = f;
    }

    // Walls: start velocity, free velocity and inverse mass along the axis.
    let mut wall_im = [0.0; 4];
    for side in Side::ALL {
        let m = motion.walls[side as usize];
        wall_im[side as usize] = m.inverse_mass;
        let mut a = Vel::default();
        let mut f = Vel::default();
        if side.axis() == 0 {
            a.x = m.start;
            f.x = m.free;
        } else {
            a.y = m.start;
            f.y = m.free;
        }
        let k = ws.slot[n + side as usize] as usize;
        ws.vel0[k] = a;
        ws.vel[k] = f;
    }
    wall_im
}

/// Warm start: applies each row's initial impulses to its bodies' velocities.
fn warm_start<R: RowData>(rows: &[R], vel: &mut [Vel]) {
    for r in rows {
        let (rn, rt) = r.impulses();
        if rn != 0.0 || rt != 0.0 {
            r.apply(vel, rn, rt);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_have_the_documented_sizes() {
        assert_eq!(std::mem::size_of::<DiskRow>(), 144);
        assert_eq!(std::mem::size_of::<Row>(), 200);
        assert_eq!(std::mem::size_of::<Vel>(), 32);
    }
}
