//! Contact dynamics (CD): Moreau–Jean time stepping with nonlinear Gauss–Seidel (NLGS)
//! and the exact Signorini–Coulomb law at every contact point.
//!
//! One [`CdSolver::step`] is a fixed list of stages:
//!
//! 1. **detect** the contact points with gap below the alert distance
//!    ([`CdParams::alert`]), carrying over each point's last impulses;
//! 2. **free velocities** `v_free = v⁻ + dt M⁻¹ F_ext`: gravity only if the scene declares
//!    it, the push `p × wall_length` of pressure-driven walls, the imposed velocity of
//!    velocity-driven walls, and the optional viscous damping (`v / (1 + c dt)`);
//! 3. **build** one flat row per contact point (normal, lever arms, local Delassus
//!    entries, inverse masses, body indices, anticipation term), in an order that
//!    follows a space-filling (Morton) curve over the contact points, and apply the
//!    warm-start impulses;
//! 4. **NLGS** sweeps: at each point freeze all other impulses, solve the local 2×2
//!    problem exactly (`law::cd`), and update the two bodies' velocities in place;
//!    stop when the convergence norm falls below [`CdParams::tolerance`];
//! 5. **update** with the θ-method, `x⁺ = x⁻ + dt ((1 − θ) v⁻ + θ v⁺)` (also for angles
//!    and wall coordinates), store the impulses for the next warm start, and the walls'
//!    reactions (force on the wall along its axis = impulse / dt);
//! 6. **report**: iterations, norm reached, convergence, largest interpenetration,
//!    non-finite values, contact count and the effects that ran.
//!
//! # Signorini with gap anticipation (the form used)
//!
//! A point detected at gap `g` (at the start of the step) with normal relative velocity
//! `u_n⁻` at the start reaches, after the explicit part of the θ-update, the predicted
//! gap `g* = g + (1 − θ) dt u_n⁻` (LMGC90's "gap at the θ configuration"). The law is
//! imposed on
//!
//! ```text
//! U_n = u_n⁺ + (max(g*, 0) + β min(g* + δ, 0)) / dt,      0 ≤ r_n ⊥ U_n ≥ 0
//! ```
//!
//! * open point (`g* > 0`): `U_n ≥ 0` lets it close at most by `g*` over the whole
//!   displacement `dt u_n⁺` — that is, it closes exactly when the *next* step's explicit
//!   move `(1 − θ) dt u_n⁺` is included, so penetration is **not created** by the
//!   θ-method's lag (dividing by `θ dt` instead would let the next step's explicit part
//!   push it in by `(1 − θ)/θ` of the gap);
//! * closed point (`g* ≤ 0`): `u_n⁺ ≥ 0` (restitution 0), and when the overlap exceeds
//!   the slop δ ([`CdParams::overlap_slop`]) `u_n⁺ ≥ −β (g* + δ)/dt`: a fraction β
//!   ([`CdParams::overlap_correction`]) of the excess is removed per step, so
//!   penetration left by drift (linearised rotations, curved surfaces, points found
//!   late) is **corrected** down to δ.
//!
//! Without an overlap the law is the exact Moreau velocity Signorini condition
//! `0 ≤ r_n ⊥ u_n⁺ ≥ 0`; the tangential law is exact Coulomb on `u_t⁺`. No restitution.
//!
//! # Convergence norm
//!
//! LMGC90's "Quad" norm: after each sweep, with `Δr_α` the change of the local impulse
//! of point α over that sweep and `W_α` its local Delassus matrix,
//!
//! ```text
//! ε = sqrt( Σ_α |W_α Δr_α|² / Σ_α |W_α r_α|² )
//! ```
//!
//! the quadratic mean of the velocity corrections over the quadratic mean of the
//! velocities the impulses carry. Converged when `ε < tolerance` (default 1.666e-4, the
//! community's habit); a step without any impulse (`Σ |W r|² = 0` and no change) has
//! `ε = 0`.
//!
//! # Degrees of freedom
//!
//! Particles are rigid bodies with 3 DOF. When nothing can make them spin — every
//! particle a disk and no friction — rotations are skipped altogether (2 DOF each, the
//! translational kernel). Walls are bodies with one DOF along their axis: `Fixed`
//! (infinite mass), `Velocity` (imposed), `Pressure` (mass `Wall::mass`, pushed inwards
//! by `pressure × world.wall_length(side)`); a wall does not move tangentially, so a
//! friction impulse on it only acts on the particle.
//!
//! # Determinism
//!
//! The sweep is sequential in a fixed order (Morton code of the contact point, ties by
//! the point's index in the key-sorted contact set): same inputs, same build ⇒
//! bit-identical results. There is no relaxation (ω = 1) and no randomised order.
//!
//! This module does not measure (stress, Z: `measure`), does not decide when a phase
//! ends (scenes), and does not detect contacts itself (`contact::Detector`).

use crate::contact::{ContactSet, Detector};
use crate::effect::{EffectMask, Effects};
use crate::law::cd as law;
use crate::math::{Real, Vec2, cross, perp};
use crate::shape::Family;
use crate::solver::StepReport;
use crate::world::{Drive, Side, World, is_wall};

/// Parameters of the CD solver, with units (⟨d⟩ = 1, areal density 1, so that with a
/// confining pressure p0 = 1 the inertial time `⟨d⟩ √(ρ/p0)` is 1).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CdParams {
    /// Time step (time). Default 2e-3 inertial times: at the quasi-static speeds of the
    /// benchmark (≲ 0.1 ⟨d⟩ per inertial time) a grain moves < 1e-3 ⟨d⟩ per step, well
    /// inside the alert distance, and the linearised gap errors (∝ displacement²) stay
    /// below 1e-6 ⟨d⟩.
    pub dt: Real,
    /// θ of the θ-method (dimensionless, 0.5 < θ ≤ 1 dissipative, 1/2 the benchmark's):
    /// positions advance with `(1 − θ) v⁻ + θ v⁺`.
    pub theta: Real,
    /// Convergence tolerance on the quadratic norm (see the module docs). Default
    /// 1.666e-4, the LMGC90 users' habit.
    pub tolerance: Real,
    /// Most NLGS sweeps per step. When reached the step goes on with the last iterate
    /// and reports `converged = false`. Default 10 000.
    pub max_iterations: u32,
    /// Alert distance (length): points with a gap below it are handed to the solver,
    /// so that contacts which may close during the step are anticipated. Default
    /// 0.02 ⟨d⟩: about 20 steps of a grain moving at 0.5 ⟨d⟩ per inertial time.
    pub alert: Real,
    /// Start each step from the previous step's impulses (default true). Without it
    /// every step starts from zero and needs far more sweeps.
    pub warm_start: bool,
    /// Fraction β of the part of an existing overlap beyond [`CdParams::overlap_slop`]
    /// removed per step (dimensionless, 0..=1, default 0.2). It only acts on overlaps
    /// already there (drift), never on open points; 0 gives the pure velocity Signorini
    /// law.
    pub overlap_correction: Real,
    /// Overlap left alone by the correction (length, default 1e-5 ⟨d⟩). Correcting every
    /// tiny overlap injects a separation velocity β δ / dt each step, which keeps a
    /// static packing agitated (measured: a resting pile then misses its weight balance
    /// by 0.4 % at the default tolerance); overlaps below the slop are far below the
    /// 1e-3 ⟨d⟩ budget and are simply not allowed to grow.
    pub overlap_slop: Real,
    /// Symmetric Gauss–Seidel: alternate the sweep direction (forward, backward, ...)
    /// over the fixed contact order. Still deterministic. Default false: measured on
    /// 1 000 compacted disks under shear it needed *more* sweeps per step (584 against
    /// 449 frictionless, 1 181 against 912 with μ = 0.5).
    pub symmetric: bool,
}

impl Default for CdParams {
    fn default() -> Self {
        CdParams {
            dt: 2e-3,
            theta: 0.5,
            tolerance: 1.666e-4,
            max_iterations: 10_000,
            alert: 0.02,
            warm_start: true,
            overlap_correction: 0.2,
            overlap_slop: 1e-5,
            symmetric: false,
        }
    }
}

/// A body's velocity in the compact array the sweeps update in place: particles
/// `0..N`, then the four walls `N + side`. Half a cache line, never straddling two.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C, align(32))]
struct Vel {
    x: Real,
    y: Real,
    w: Real,
    _pad: Real,
}

/// One contact point as the sweeps see it: everything they need in one record.
#[derive(Clone, Copy, Debug, Default)]
#[repr(C)]
struct Row {
    a: u32,
    b: u32,
    nx: Real,
    ny: Real,
    // Lever arms: ca_n = (x_point − x_a) × n, ca_t = ... × t; same for b.
    ca_n: Real,
    ca_t: Real,
    cb_n: Real,
    cb_t: Real,
    // Inverse mass of a; of b along n and along t (a wall moves only along n).
    ima: Real,
    imb_n: Real,
    imb_t: Real,
    // Inverse inertias times lever arms (angular velocity change per unit impulse).
    ka_n: Real,
    ka_t: Real,
    kb_n: Real,
    kb_t: Real,
    w_nn: Real,
    w_nt: Real,
    w_tt: Real,
    mu: Real,
    // Anticipation term of U_n (length / time).
    bias: Real,
    rn: Real,
    rt: Real,
}

/// Which sweep kernel a step uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kernel {
    /// No friction, every particle a disk: normal impulses only, no rotation (2 DOF).
    FrictionlessDisks,
    /// No friction, some non-circular particle: normal impulses, rotations (3 DOF).
    Frictionless,
    /// Friction, every particle a disk: `w_nt = 0`, decoupled exact solve.
    FrictionDisks,
    /// Friction, general shapes: the general exact 2×2 solve.
    Friction,
}

/// Scratch space of the solver, never saved: rebuilt from the world each step.
#[derive(Debug, Default)]
struct Workspace {
    rows: Vec<Row>,
    /// `rows[k]` is contact point `order[k]` of the contact set.
    order: Vec<u32>,
    keys: Vec<u64>,
    vel: Vec<Vel>,
    vel0: Vec<Vel>,
    /// Start-of-step normal velocity of each row (length / time).
    un0: Vec<Real>,
    gap: Vec<Real>,
}

/// The CD solver: parameters plus a workspace that is never saved.
#[derive(Debug, Default)]
pub struct CdSolver {
    /// Parameters.
    pub params: CdParams,
    ws: Workspace,
    kernel: Option<Kernel>,
    effects_run: EffectMask,
    local_fallbacks: u64,
    sweeps: u64,
}

/// Outcome of an NLGS solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolveOutcome {
    /// Sweeps done.
    pub iterations: u32,
    /// Convergence norm after the last sweep.
    pub residual: Real,
    /// True if `residual < tolerance` within the iteration cap.
    pub converged: bool,
}

impl CdSolver {
    /// A solver with these parameters.
    pub fn new(params: CdParams) -> CdSolver {
        CdSolver {
            params,
            ..CdSolver::default()
        }
    }

    /// One time step: detect, free velocities, NLGS, θ-update, wall reactions, report.
    pub fn step(
        &mut self,
        world: &mut World,
        contacts: &mut ContactSet,
        detector: &mut Detector,
        effects: &Effects,
    ) -> StepReport {
        detector.detect(world, self.params.alert, contacts);
        self.prepare(world, contacts, effects);
        let out = self.solve();
        self.finish(world, contacts, out)
    }

    /// Stages 2–3 of a step on an already detected contact set: free velocities, rows
    /// in sweep order, warm start. Public for benchmarks and studies that time sweeps.
    pub fn prepare(&mut self, world: &World, contacts: &ContactSet, effects: &Effects) {
        let p = self.params;
        let dt = p.dt;
        let n = world.bodies.len();
        let b = &world.bodies;
        let ws = &mut self.ws;
        let mut mask = EffectMask::default();

        // Free velocities of the particles.
        ws.vel0.clear();
        ws.vel0.extend((0..n).map(|i| Vel {
            x: b.velocity[i].x,
            y: b.velocity[i].y,
            w: b.spin[i],
            _pad: 0.0,
        }));
        let g = effects.gravity.map(|g| g.acceleration);
        if g.is_some() {
            mask.insert(EffectMask::GRAVITY);
        }
        let damp = effects.damping.map(|d| 1.0 / (1.0 + d.rate * dt));
        if damp.is_some() {
            mask.insert(EffectMask::DAMPING);
        }
        ws.vel.clear();
        ws.vel.extend(ws.vel0.iter().map(|v| {
            let mut f = *v;
            if let Some(g) = g {
                f.x += dt * g.x;
                f.y += dt * g.y;
            }
            if let Some(c) = damp {
                f.x *= c;
                f.y *= c;
                f.w *= c;
            }
            f
        }));

        // Walls: start velocity, free velocity and inverse mass along the axis.
        let mut wall_im = [0.0; 4];
        if effects.wall_drives {
            mask.insert(EffectMask::WALL_DRIVES);
        }
        for side in Side::ALL {
            let w = world.wall(side);
            let ax = side.axis();
            let (v0, vf, im) = match (effects.wall_drives, w.drive) {
                (true, Drive::Velocity(v)) => (v, v, 0.0),
                (true, Drive::Pressure(pr)) => {
                    let force = pr * world.wall_length(side) * side.inward_normal()[ax];
                    (w.velocity, w.velocity + dt * force / w.mass, 1.0 / w.mass)
                }
                _ => (0.0, 0.0, 0.0),
            };
            wall_im[side as usize] = im;
            let mut a = Vel::default();
            let mut f = Vel::default();
            if ax == 0 {
                a.x = v0;
                f.x = vf;
            } else {
                a.y = v0;
                f.y = vf;
            }
            ws.vel0.push(a);
            ws.vel.push(f);
        }

        // Kernel.
        let friction = effects
            .friction
            .is_some_and(|f| f.particle > 0.0 || f.wall > 0.0);
        let all_disks = b.shape.iter().all(|s| s.family() == Family::Disk);
        let kernel = match (friction, all_disks) {
            (false, true) => Kernel::FrictionlessDisks,
            (false, false) => Kernel::Frictionless,
            (true, true) => Kernel::FrictionDisks,
            (true, false) => Kernel::Friction,
        };
        if friction {
            mask.insert(EffectMask::FRICTION);
        }
        self.kernel = Some(kernel);
        self.effects_run = mask;

        // Sweep order: Morton code of the contact point on a grid of about one grain,
        // ties broken by the point's index (deterministic).
        let pts = &contacts.points;
        ws.keys.clear();
        if !pts.is_empty() {
            let (mut lo, mut hi) = (pts[0].point, pts[0].point);
            for c in pts {
                lo = lo.inf(&c.point);
                hi = hi.sup(&c.point);
            }
            let cell = (world.mean_diameter()).max(1e-300);
            let span = ((hi - lo) / cell).max();
            // At most 2^16 cells per axis.
            let scale = if span > 65_000.0 {
                65_000.0 / span / cell
            } else {
                1.0 / cell
            };
            ws.keys.extend(pts.iter().enumerate().map(|(i, c)| {
                let q = (c.point - lo) * scale;
                let code = morton(q.x as u32, q.y as u32);
                ((code as u64) << 32) | i as u64
            }));
            ws.keys.sort_unstable();
        }
        ws.order.clear();
        ws.order.extend(ws.keys.iter().map(|k| *k as u32));

        // Rows.
        let rot = kernel != Kernel::FrictionlessDisks;
        let (theta, beta, slop) = (p.theta, p.overlap_correction, p.overlap_slop);
        ws.rows.clear();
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
            let (va, vb) = (ws.vel0[ia], ws.vel0[ib]);
            let mut un0 = nx * (vb.x - va.x) + ny * (vb.y - va.y);
            if rot {
                un0 += cb_n * vb.w - ca_n * va.w;
            }
            let gs = c.gap + (1.0 - theta) * dt * un0;
            let bias = (gs.max(0.0) + beta * (gs + slop).min(0.0)) / dt;
            let (rn, rt) = if p.warm_start {
                (
                    st.normal_impulse,
                    if mu > 0.0 { st.tangent_impulse } else { 0.0 },
                )
            } else {
                (0.0, 0.0)
            };
            ws.rows.push(Row {
                a: ia as u32,
                b: ib as u32,
                nx,
                ny,
                ca_n,
                ca_t,
                cb_n,
                cb_t,
                ima,
                imb_n,
                imb_t,
                ka_n: iia * ca_n,
                ka_t: iia * ca_t,
                kb_n: iib * cb_n,
                kb_t: iib * cb_t,
                w_nn,
                w_nt,
                w_tt,
                mu,
                bias,
                rn,
                rt,
            });
            ws.un0.push(un0);
            ws.gap.push(c.gap);
        }
        // Warm start: apply the initial impulses.
        for r in &ws.rows {
            if r.rn != 0.0 || r.rt != 0.0 {
                apply(&mut ws.vel, r, r.rn, r.rt);
            }
        }
    }

    /// One NLGS sweep over the prepared rows; returns the convergence norm (module
    /// docs). Public for benchmarks.
    pub fn sweep(&mut self) -> Real {
        let ws = &mut self.ws;
        let back = self.params.symmetric && self.sweeps % 2 == 1;
        self.sweeps += 1;
        let (dv2, wr2, fallbacks) = match self.kernel {
            Some(Kernel::FrictionlessDisks) => {
                sweep::<false, false, false>(&mut ws.rows, &mut ws.vel, back)
            }
            Some(Kernel::Frictionless) => {
                sweep::<false, true, false>(&mut ws.rows, &mut ws.vel, back)
            }
            Some(Kernel::FrictionDisks) => {
                sweep::<true, true, false>(&mut ws.rows, &mut ws.vel, back)
            }
            Some(Kernel::Friction) => sweep::<true, true, true>(&mut ws.rows, &mut ws.vel, back),
            None => (0.0, 0.0, 0),
        };
        self.local_fallbacks += fallbacks;
        if wr2 > 0.0 {
            (dv2 / wr2).sqrt()
        } else if dv2 > 0.0 {
            Real::INFINITY
        } else {
            0.0
        }
    }

    /// Sweeps until the norm is below the tolerance or the cap is reached.
    pub fn solve(&mut self) -> SolveOutcome {
        let mut iterations = 0;
        let mut residual = 0.0;
        let cap = self.params.max_iterations.max(1);
        while iterations < cap {
            residual = self.sweep();
            iterations += 1;
            if residual < self.params.tolerance {
                return SolveOutcome {
                    iterations,
                    residual,
                    converged: true,
                };
            }
        }
        SolveOutcome {
            iterations,
            residual,
            converged: residual < self.params.tolerance,
        }
    }

    /// Stages 5–6: stores the impulses, advances bodies and walls with the θ-method,
    /// sets the walls' reactions and returns the report.
    pub fn finish(
        &mut self,
        world: &mut World,
        contacts: &mut ContactSet,
        out: SolveOutcome,
    ) -> StepReport {
        let p = self.params;
        let (dt, theta) = (p.dt, p.theta);
        let n = world.bodies.len();
        let ws = &self.ws;
        let mut non_finite = false;
        let mut max_overlap: Real = 0.0;
        let mut reaction = [0.0; 4];
        let rot = self.kernel != Some(Kernel::FrictionlessDisks);
        for (k, r) in ws.rows.iter().enumerate() {
            let st = &mut contacts.state[ws.order[k] as usize];
            st.normal_impulse = r.rn;
            st.tangent_impulse = r.rt;
            non_finite |= !(r.rn.is_finite() && r.rt.is_finite());
            let (va, vb) = (ws.vel[r.a as usize], ws.vel[r.b as usize]);
            let mut un = r.nx * (vb.x - va.x) + r.ny * (vb.y - va.y);
            if rot {
                un += r.cb_n * vb.w - r.ca_n * va.w;
            }
            let end_gap = ws.gap[k] + dt * ((1.0 - theta) * ws.un0[k] + theta * un);
            max_overlap = max_overlap.max(-end_gap);
            if r.b as usize >= n {
                let side = r.b as usize - n;
                let ax = Side::ALL[side].axis();
                // Impulse on the wall (body b): r_n n + r_t t, t = perp(n).
                let imp = if ax == 0 {
                    r.rn * r.nx - r.rt * r.ny
                } else {
                    r.rn * r.ny + r.rt * r.nx
                };
                reaction[side] += imp;
            }
        }
        let b = &mut world.bodies;
        for i in 0..n {
            let (v0, v) = (ws.vel0[i], ws.vel[i]);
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
            let k = n + side as usize;
            let pick = |v: Vel| if ax == 0 { v.x } else { v.y };
            let (v0, v) = (pick(ws.vel0[k]), pick(ws.vel[k]));
            let w = &mut world.walls[side as usize];
            w.coordinate += dt * ((1.0 - theta) * v0 + theta * v);
            w.velocity = v;
            w.reaction = reaction[side as usize] / dt;
            non_finite |= !(w.coordinate.is_finite() && w.velocity.is_finite());
        }
        world.time += dt;
        world.step += 1;
        StepReport {
            step: world.step,
            iterations: out.iterations,
            residual: out.residual,
            converged: out.converged,
            max_overlap,
            non_finite: non_finite || !out.residual.is_finite(),
            contacts: ws.rows.len(),
            effects: self.effects_run,
        }
    }

    /// The kernel the last prepared step used.
    pub fn kernel(&self) -> Option<Kernel> {
        self.kernel
    }

    /// How many local solves fell outside the proven existence regime
    /// (`μ |w_nt| ≥ w_nn`, see `law::cd`) since the solver was made.
    pub fn local_fallbacks(&self) -> u64 {
        self.local_fallbacks
    }

    /// Number of rows (contact points) prepared.
    pub fn rows(&self) -> usize {
        self.ws.rows.len()
    }
}

/// Interleaves the low 16 bits of `x` and `y` (Z-order curve).
#[inline]
fn morton(x: u32, y: u32) -> u32 {
    fn spread(mut v: u32) -> u32 {
        v &= 0xffff;
        v = (v | (v << 8)) & 0x00ff_00ff;
        v = (v | (v << 4)) & 0x0f0f_0f0f;
        v = (v | (v << 2)) & 0x3333_3333;
        (v | (v << 1)) & 0x5555_5555
    }
    spread(x) | (spread(y) << 1)
}

/// Applies the impulse `(dn, dt)` of row `r` to its bodies (`+` on b, `−` on a).
#[inline(always)]
fn apply(vel: &mut [Vel], r: &Row, dn: Real, dtg: Real) {
    let (px, py) = (dn * r.nx - dtg * r.ny, dn * r.ny + dtg * r.nx);
    let va = &mut vel[r.a as usize];
    va.x -= r.ima * px;
    va.y -= r.ima * py;
    va.w -= r.ka_n * dn + r.ka_t * dtg;
    let vb = &mut vel[r.b as usize];
    let (bn, bt) = (r.imb_n * dn, r.imb_t * dtg);
    vb.x += bn * r.nx - bt * r.ny;
    vb.y += bn * r.ny + bt * r.nx;
    vb.w += r.kb_n * dn + r.kb_t * dtg;
}

/// One Gauss–Seidel sweep. `FRICTION`: tangential impulses; `ROT`: angular velocities
/// take part; `COUPLED`: general 2×2 solve (`w_nt ≠ 0`). Returns `Σ |W Δr|²`, `Σ |W r|²`
/// and the number of local fallbacks.
#[inline(never)]
fn sweep<const FRICTION: bool, const ROT: bool, const COUPLED: bool>(
    rows: &mut [Row],
    vel: &mut [Vel],
    backward: bool,
) -> (Real, Real, u64) {
    let mut dv2 = 0.0;
    let mut wr2 = 0.0;
    let mut fallbacks = 0;
    let nv = vel.len();
    let len = rows.len();
    for k in 0..len {
        let r = &mut rows[if backward { len - 1 - k } else { k }];
        let (ia, ib) = (r.a as usize, r.b as usize);
        assert!(ia < nv && ib < nv && ia != ib);
        // SAFETY: both indices were checked just above (the check is hoisted out of the
        // arithmetic; it costs one compare each and no branch misprediction) and differ.
        let (va, vb) = unsafe { (*vel.get_unchecked(ia), *vel.get_unchecked(ib)) };
        let (dx, dy) = (vb.x - va.x, vb.y - va.y);
        let mut un = r.nx * dx + r.ny * dy + r.bias;
        if ROT {
            un += r.cb_n * vb.w - r.ca_n * va.w;
        }
        let (rn0, rt0) = (r.rn, r.rt);
        let (rn, rt);
        if FRICTION {
            let ut = r.nx * dy - r.ny * dx + r.cb_t * vb.w - r.ca_t * va.w;
            let qn = un - (r.w_nn * rn0 + r.w_nt * rt0);
            let qt = ut - (r.w_nt * rn0 + r.w_tt * rt0);
            if COUPLED {
                let (a, b, s) = law::solve(&law::LocalProblem {
                    w_nn: r.w_nn,
                    w_nt: r.w_nt,
                    w_tt: r.w_tt,
                    q_n: qn,
                    q_t: qt,
                    mu: r.mu,
                });
                fallbacks += (s == law::LocalState::Fallback) as u64;
                rn = a;
                rt = b;
            } else {
                (rn, rt) = law::solve_decoupled(r.w_nn, r.w_tt, qn, qt, r.mu);
            }
        } else {
            let qn = un - r.w_nn * rn0;
            rn = law::solve_frictionless(r.w_nn, qn);
            rt = 0.0;
        }
        let (dn, dtg) = (rn - rn0, rt - rt0);
        r.rn = rn;
        r.rt = rt;
        // Velocity updates, in place.
        let (px, py) = (dn * r.nx - dtg * r.ny, dn * r.ny + dtg * r.nx);
        let (bn, bt) = (r.imb_n * dn, r.imb_t * dtg);
        // SAFETY: as above.
        unsafe {
            let a = vel.get_unchecked_mut(ia);
            a.x -= r.ima * px;
            a.y -= r.ima * py;
            if ROT {
                a.w -= r.ka_n * dn + r.ka_t * dtg;
            }
            let b = vel.get_unchecked_mut(ib);
            if FRICTION {
                b.x += bn * r.nx - bt * r.ny;
                b.y += bn * r.ny + bt * r.nx;
            } else {
                b.x += bn * r.nx;
                b.y += bn * r.ny;
            }
            if ROT {
                b.w += r.kb_n * dn + r.kb_t * dtg;
            }
        }
        // Convergence sums.
        if FRICTION {
            let (en, et) = (r.w_nn * dn + r.w_nt * dtg, r.w_nt * dn + r.w_tt * dtg);
            let (fn_, ft) = (r.w_nn * rn + r.w_nt * rt, r.w_nt * rn + r.w_tt * rt);
            dv2 += en * en + et * et;
            wr2 += fn_ * fn_ + ft * ft;
        } else {
            let (en, fn_) = (r.w_nn * dn, r.w_nn * rn);
            dv2 += en * en;
            wr2 += fn_ * fn_;
        }
    }
    (dv2, wr2, fallbacks)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn morton_interleaves() {
        assert_eq!(morton(0, 0), 0);
        assert_eq!(morton(1, 0), 1);
        assert_eq!(morton(0, 1), 2);
        assert_eq!(morton(3, 3), 15);
    }
}
