//! A disk packing as LAMMPS input: a data file (`atom_style sphere`, `dimension 2`) and
//! an input script that runs the same MD at rest between the same walls, with
//! `pair_style gran/hooke/history` — the law `law::md` implements (Cundall & Strack).
//!
//! **What maps exactly.** Positions, velocities and spins (written to round-trip);
//! radii (as diameters); masses (LAMMPS computes a sphere's mass from the data file's
//! density column as `ρ 4/3 π r³` even in 2D, so the column holds `m / (4/3 π r³)`
//! and the mass comes out as grains' `ρs π r²` per unit thickness); the moment of
//! inertia (`fix nve/sphere disc` uses the disk's `m r²/2`, not the sphere's
//! `2/5 m r²`); `kn = (kn/p0) p0` and `kt = (kt/kn) kn`; the friction coefficients
//! between grains and against the walls (`xmu` of the pair style and of each
//! `fix wall/gran`); the time step; the Verlet skin; gravity (`fix gravity`, a force
//! `m g`). The time scheme too: grains' leapfrog (kick, then drift) and LAMMPS'
//! velocity Verlet both evaluate the forces at `x(n+1)` with `v(n+½)`, but grains keeps
//! its velocities half a step behind the positions, and velocity Verlet reads them at
//! the positions' time: [`probe`] synchronises them, `v(n) = (v(n−½) + v(n+½)) / 2`,
//! from one step of a copy of the simulation, which also gives the contact forces at
//! the positions themselves (grains' contact set is that of the positions the last
//! step started from).
//!
//! **What does not.** (1) The dashpots: grains sets `cn = 2ζ√(m* kn)` per pair (a
//! fixed fraction ζ of critical damping for every pair), LAMMPS `meff γn` with one
//! `γn` for all. The export takes `γn = 2ζ√(kn/m_ref)` at the reduced mass of two
//! grains of the mean mass, `m_ref = ⟨m⟩/2`, so a pair of reduced mass `m*` is damped
//! at `ζ √(m*/m_ref)`; the script's header gives that range. `γt = γn √(kt/kn)`
//! (grains' `ct = cn √(kt/kn)`), `dampflag 1`. (2) The Coulomb cap: grains caps at
//! `μ max(f_n, 0)` and resets the spring to carry the cap alone; LAMMPS caps at
//! `μ |f_n|` and rescales spring and tangential dashpot together. Both differ only
//! while a contact slides or pulls. (3) The tangential spring history is not in a
//! LAMMPS data file: LAMMPS starts with every spring at zero (grains' comparison run
//! zeroes its springs too). (4) Viscous damping `−c m v` (a scene's `damping`
//! effect) becomes `fix langevin` at zero temperature with `damp = 1/c` (exact in
//! translation); its drag torque uses the sphere's `2/5 m r²`, so spins decay at
//! `0.8 c` instead of `c`. (5) **Walls.** grains' walls are servo-driven by the
//! pressure; LAMMPS has no counterpart (`fix wall/gran` planes are fixed or moved by
//! a prescribed motion). **(choice)** The export holds every wall where it is in the
//! exported state (`fix wall/gran … xplane`, `yplane` at the frame, which is also the
//! box): the relaxation of a compacted packing at constant volume, which grains runs
//! the same way with the wall drives off ([`held_phase`]). An exported initial
//! (uncompacted) state is therefore held loose: nothing in the script compacts it.
//! So the two programs run the same model at or near rest; in a collisional flow the
//! damping differs pair by pair and trajectories part (`benches/README.md`).
//!
//! **Gauges.** The script prints ρ (Σ π r² over the box area), Z (twice the
//! overlapping particle pairs per particle, every particle counted: `compute
//! contact/atom`), the mean contact stress (Love–Weber: the pair virial plus each wall
//! contact's force times the distance from the centre to the wall, over the box
//! area) and the walls' mean stress (their forces over their lengths); the wall
//! forces, dashpot and friction included, are `fix wall/gran`'s own (its per-atom
//! `contacts` output), each given to the nearer of the two walls of its fix.
//! [`Figures::of`] computes the same four from grains' state, so the two runs compare
//! like with like; Z here is not grains' gauge Z, which drops rattlers and weak
//! contacts.
//!
//! This module builds text, checks that the scene is made of disks and, in [`probe`],
//! steps a copy of the simulation once (the caller's is never touched); it writes no
//! files and runs no phase.

use crate::contact::{ContactForce, ContactSet};
use crate::effect::Effects;
use crate::math::{PI, Real, Vec2};
use crate::measure::{packing_fraction, stress_tensor, wall_stress};
use crate::shape::Family;
use crate::sim::{Action, Config, EndCriteria, Phase, PhaseKind, Simulation};
use crate::solver::Method;
use crate::solver::md::{MdParams, MdSolver};
use crate::world::{Side, World, is_wall};
use std::fmt::Write;

/// The data file's name in the output folder.
pub const DATA_FILE: &str = "data.grains";
/// The input script's name in the output folder.
pub const SCRIPT_FILE: &str = "in.grains";
/// The notes' name in the output folder.
pub const README_FILE: &str = "README.txt";
/// Every file an export writes.
pub const FILES: [&str; 3] = [DATA_FILE, SCRIPT_FILE, README_FILE];

/// Why a state cannot be exported.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ExportError {
    /// Only disks have a LAMMPS granular counterpart.
    #[error(
        "grains export lammps takes disk scenes only (LAMMPS granular particles are spheres, atom_style sphere); this scene's family is {0}: give a disk scene or --family disk"
    )]
    NotDisks(String),
    /// Nothing to export.
    #[error("the scene has no particles to export")]
    Empty,
    /// The MD parameters do not make a solver (a time step beyond the stability limit).
    #[error("the MD parameters of the export: {0}")]
    Solver(String),
}

/// Refuses every family but disks, with the one line that says what is allowed.
pub fn check_family(family: Family) -> Result<(), ExportError> {
    match family {
        Family::Disk => Ok(()),
        f => Err(ExportError::NotDisks(format!(
            "{} ({})",
            f.name(),
            f.letter()
        ))),
    }
}

/// The phase in which grains relaxes a state as the exported script does: the
/// configuration's compaction effects (friction, damping, gravity) with the wall drives
/// off, so that every wall stays where it is, and no end but the caller's step count.
pub fn held_phase(config: &Config) -> Phase {
    let effects = config
        .phases
        .iter()
        .find(|p| matches!(p.kind, PhaseKind::Compaction))
        .map(|p| p.effects)
        .unwrap_or_default();
    Phase {
        kind: PhaseKind::Compaction,
        effects: Effects {
            wall_drives: false,
            ..effects
        }
        .validated(),
        end: EndCriteria {
            max_steps: u64::MAX,
            ..EndCriteria::default()
        },
    }
}

/// A state as velocity Verlet reads it, and the figures of its positions.
#[derive(Clone, Debug)]
pub struct Probe {
    /// The simulation's world with its velocities and spins synchronised to its
    /// positions and the walls' reactions of its positions: what to export.
    pub world: World,
    /// The figures of its positions (contacts and forces of a force pass there).
    pub figures: Figures,
}

/// What LAMMPS will start from, and grains' figures at the same positions: one MD step
/// (`md`, in the `held` phase, springs from zero, as the script runs) of a copy of
/// `sim`, which is left untouched. The velocities and spins are the means of those
/// before and after that step; the contacts, forces and wall reactions are its force
/// pass's, at the positions of `sim`.
pub fn probe(sim: &Simulation, md: &MdParams, held: &Phase) -> Result<Probe, ExportError> {
    let solver = |e: crate::sim::SimError| ExportError::Solver(e.to_string());
    let mut copy = sim.fork(&Method::Md(*md)).map_err(solver)?;
    copy.apply(Action::StartPhase(*held)).map_err(solver)?;
    let mut contacts = copy.contacts().clone();
    for s in &mut contacts.state {
        s.tangent_spring = 0.0;
    }
    copy.restore(copy.world().clone(), contacts, copy.phase().copied());
    let mut world = copy.world().clone();
    copy.step();
    let after = copy.world();
    let b = &mut world.bodies;
    for i in 0..b.len() {
        b.velocity[i] = 0.5 * (b.velocity[i] + after.bodies.velocity[i]);
        b.spin[i] = 0.5 * (b.spin[i] + after.bodies.spin[i]);
    }
    for (w, a) in world.walls.iter_mut().zip(&after.walls) {
        w.reaction = a.reaction;
    }
    let forces = copy.contact_forces().to_vec();
    let figures = Figures::of(&world, copy.contacts(), &forces);
    Ok(Probe { world, figures })
}

/// grains' MD parameters for one state, as LAMMPS' granular styles take them.
#[derive(Clone, Debug, PartialEq)]
pub struct Mapping {
    /// Particles.
    pub n: usize,
    /// Normal stiffness `kn` (force / length), exact.
    pub kn: Real,
    /// Tangential stiffness `kt` (force / length), exact.
    pub kt: Real,
    /// `γn` (1 / time): `2ζ√(kn/m_ref)`.
    pub gamma_n: Real,
    /// `γt` (1 / time): `γn √(kt/kn)`.
    pub gamma_t: Real,
    /// Friction between grains (`xmu` of the pair style).
    pub mu_particle: Real,
    /// Friction against the walls (`xmu` of `fix wall/gran`).
    pub mu_wall: Real,
    /// grains' damping ratio ζ.
    pub zeta: Real,
    /// The reduced mass at which LAMMPS damps at exactly ζ (mass): `⟨m⟩ / 2`.
    pub reference_mass: Real,
    /// The damping ratios LAMMPS gives the lightest and the heaviest contact (a pair
    /// of the lightest grains, a heaviest grain on a wall).
    pub zeta_range: (Real, Real),
    /// Time step (time), grains' MD step for this state.
    pub dt: Real,
    /// Verlet skin (length).
    pub skin: Real,
    /// Viscous damping rate `c` (1 / time), if the phase declares it.
    pub damping_rate: Option<Real>,
    /// Gravity (length / time²), if the phase declares it.
    pub gravity: Option<Vec2>,
    /// The walls, which are the box: `[x_lo, x_hi, y_lo, y_hi]` (length).
    pub frame: [Real; 4],
}

impl Mapping {
    /// The mapping of `world` under MD parameters `md`, pressure `p0` (force / length)
    /// and the effects of the relaxation (see [`held_phase`]).
    pub fn of(
        world: &World,
        md: &MdParams,
        p0: Real,
        effects: &Effects,
    ) -> Result<Mapping, ExportError> {
        let b = &world.bodies;
        if b.is_empty() {
            return Err(ExportError::Empty);
        }
        if let Some(s) = b.shape.iter().find(|s| s.family() != Family::Disk) {
            check_family(s.family())?;
        }
        let solver =
            MdSolver::new(*md, world, p0).map_err(|e| ExportError::Solver(e.to_string()))?;
        let (kn, kt) = (solver.kn(), solver.kt());
        let n = b.len();
        let mean_mass = b.mass.iter().sum::<Real>() / n as Real;
        let m_min = b.mass.iter().copied().fold(Real::INFINITY, Real::min);
        let m_max = b.mass.iter().copied().fold(0.0, Real::max);
        let reference_mass = 0.5 * mean_mass;
        let zeta = md.damping_ratio;
        let gamma_n = 2.0 * zeta * (kn / reference_mass).sqrt();
        let at = |m: Real| zeta * (m / reference_mass).sqrt();
        let x = |s: Side| world.wall(s).coordinate;
        Ok(Mapping {
            n,
            kn,
            kt,
            gamma_n,
            gamma_t: gamma_n * (kt / kn).sqrt(),
            mu_particle: effects.mu(false),
            mu_wall: effects.mu(true),
            zeta,
            reference_mass,
            zeta_range: (at(0.5 * m_min), at(m_max)),
            dt: solver.dt(),
            skin: solver.skin(),
            damping_rate: effects.damping.map(|d| d.rate),
            gravity: effects.gravity.map(|g| g.acceleration),
            frame: [x(Side::Left), x(Side::Right), x(Side::Bottom), x(Side::Top)],
        })
    }
}

/// The three files of an export, as text.
#[derive(Clone, Debug, PartialEq)]
pub struct Export {
    /// The mapping they were written from.
    pub mapping: Mapping,
    /// `data.grains`: the LAMMPS data file.
    pub data: String,
    /// `in.grains`: the LAMMPS input script.
    pub script: String,
    /// `README.txt`: how to run it and what it compares.
    pub readme: String,
}

impl Export {
    /// The files' names and texts, in [`FILES`] order.
    pub fn files(&self) -> [(&'static str, &str); 3] {
        [
            (DATA_FILE, &self.data),
            (SCRIPT_FILE, &self.script),
            (README_FILE, &self.readme),
        ]
    }
}

/// The export of `world` (disks only) whose script relaxes it for `steps` MD steps:
/// `md`, `p0` and `effects` as for [`Mapping::of`]; `title` says where the state came
/// from (written into every file).
pub fn export(
    world: &World,
    md: &MdParams,
    p0: Real,
    effects: &Effects,
    steps: u64,
    title: &str,
) -> Result<Export, ExportError> {
    let mapping = Mapping::of(world, md, p0, effects)?;
    Ok(Export {
        data: data_file(world, &mapping, title),
        script: script(&mapping, steps, title),
        readme: readme(&mapping, steps, title),
        mapping,
    })
}

/// The data file: the box (the walls), every particle once (id `i + 1`, type 1,
/// diameter, the density that gives its mass, position) and its velocity and spin.
fn data_file(world: &World, m: &Mapping, title: &str) -> String {
    let b = &world.bodies;
    let [xlo, xhi, ylo, yhi] = m.frame;
    let mut s = String::new();
    // The first line is the data file's title, which LAMMPS skips.
    let _ = writeln!(
        s,
        "LAMMPS data file (atom_style sphere, 2d) by grains: {title}"
    );
    let _ = writeln!(s);
    let _ = writeln!(s, "{} atoms", b.len());
    let _ = writeln!(s, "1 atom types");
    let _ = writeln!(s);
    let _ = writeln!(s, "{xlo:e} {xhi:e} xlo xhi");
    let _ = writeln!(s, "{ylo:e} {yhi:e} ylo yhi");
    let _ = writeln!(s, "-0.5 0.5 zlo zhi");
    let _ = writeln!(s);
    let _ = writeln!(s, "Atoms # sphere");
    let _ = writeln!(s);
    for i in 0..b.len() {
        let r = b.shape[i].circumradius();
        let p = b.position[i];
        let _ = writeln!(
            s,
            "{} 1 {:e} {:e} {:e} {:e} 0",
            i + 1,
            2.0 * r,
            sphere_density(b.mass[i], r),
            p.x,
            p.y
        );
    }
    let _ = writeln!(s);
    let _ = writeln!(s, "Velocities");
    let _ = writeln!(s);
    for i in 0..b.len() {
        let v = b.velocity[i];
        let _ = writeln!(s, "{} {:e} {:e} 0 0 0 {:e}", i + 1, v.x, v.y, b.spin[i]);
    }
    s
}

/// The density LAMMPS needs in the data file for a sphere of radius `r` to have mass
/// `mass`: it computes `ρ 4/3 π r³` whatever the dimension.
pub fn sphere_density(mass: Real, r: Real) -> Real {
    mass / (4.0 / 3.0 * PI * r * r * r)
}

/// The input script.
fn script(m: &Mapping, steps: u64, title: &str) -> String {
    let [xlo, xhi, ylo, yhi] = m.frame;
    let mut s = String::new();
    let w = &mut s;
    let _ = writeln!(
        w,
        "# LAMMPS input written by grains {}",
        env!("CARGO_PKG_VERSION")
    );
    let _ = writeln!(w, "# State: {title}");
    let _ = writeln!(w, "#");
    let _ = writeln!(
        w,
        "# Run:  lmp -in {SCRIPT_FILE}                  (one process)"
    );
    let _ = writeln!(
        w,
        "#       mpirun -np K lmp -in {SCRIPT_FILE}     (K processes)"
    );
    let _ = writeln!(
        w,
        "# It relaxes the packing for {steps} MD steps with every wall held where it is and"
    );
    let _ = writeln!(
        w,
        "# prints rho, Z, the mean contact stress p and the walls' mean stress p_walls."
    );
    let _ = writeln!(w, "#");
    let _ = writeln!(
        w,
        "# Units: lj with grains' units (length <d>, pressure p0, areal density"
    );
    let _ = writeln!(
        w,
        "# rho_s, time t0); forces are per unit thickness, as in grains."
    );
    let _ = writeln!(
        w,
        "# Maps exactly: radii, masses (the data file's density column is"
    );
    let _ = writeln!(
        w,
        "#   m / (4/3 pi r^3), since LAMMPS computes a sphere's mass even in 2d),"
    );
    let _ = writeln!(
        w,
        "#   the disk's moment of inertia m r^2 / 2 (fix nve/sphere disc), kn, kt,"
    );
    let _ = writeln!(
        w,
        "#   the friction coefficients, the time step, gravity, the skin."
    );
    let _ = writeln!(
        w,
        "#   The time scheme too: velocity Verlet and grains' leapfrog both evaluate"
    );
    let _ = writeln!(
        w,
        "#   forces at x(n+1) with v(n+1/2); the data file's velocities are grains'"
    );
    let _ = writeln!(
        w,
        "#   synchronised to the positions, (v(n-1/2) + v(n+1/2)) / 2."
    );
    let _ = writeln!(w, "# Does not map exactly:");
    let _ = writeln!(
        w,
        "#   - dashpots: grains damps every pair at zeta = {} of critical,",
        m.zeta
    );
    let _ = writeln!(
        w,
        "#     cn = 2 zeta sqrt(m* kn); LAMMPS uses meff gamma_n with one gamma_n."
    );
    let _ = writeln!(
        w,
        "#     gamma_n = 2 zeta sqrt(kn / m_ref) with m_ref = <m>/2 = {:e}, so a contact",
        m.reference_mass
    );
    let _ = writeln!(
        w,
        "#     of reduced mass m* is damped at zeta sqrt(m*/m_ref): here {:.3} to {:.3}.",
        m.zeta_range.0, m.zeta_range.1
    );
    let _ = writeln!(
        w,
        "#     gamma_t = gamma_n sqrt(kt/kn) (grains: ct = cn sqrt(kt/kn)), dampflag 1."
    );
    let _ = writeln!(
        w,
        "#   - Coulomb cap: grains mu max(fn, 0) with the spring reset to carry it;"
    );
    let _ = writeln!(
        w,
        "#     LAMMPS mu |fn| with spring and dashpot rescaled (differ while sliding)."
    );
    let _ = writeln!(
        w,
        "#   - tangential springs start at zero (a data file cannot carry them)."
    );
    let _ = writeln!(
        w,
        "#   - walls: grains drives them by the pressure p0 (a servo); LAMMPS has no"
    );
    let _ = writeln!(
        w,
        "#     counterpart, so every wall is held at its position in this state"
    );
    let _ = writeln!(
        w,
        "#     (fix wall/gran planes on the box), as grains' comparison run holds them."
    );
    if m.damping_rate.is_some() {
        let _ = writeln!(
            w,
            "#   - viscous damping -c m v: fix langevin at T = 0, damp = 1/c (exact in"
        );
        let _ = writeln!(
            w,
            "#     translation; its drag torque uses 2/5 m r^2, so spins decay at 0.8 c)."
        );
    }
    let _ = writeln!(w);
    let _ = writeln!(w, "units           lj");
    let _ = writeln!(w, "dimension       2");
    let _ = writeln!(w, "atom_style      sphere");
    let _ = writeln!(w, "boundary        f f p");
    let _ = writeln!(w, "comm_modify     vel yes");
    let _ = writeln!(w, "read_data       {DATA_FILE}");
    let _ = writeln!(w);
    let _ = writeln!(w, "variable        kn equal {:e}", m.kn);
    let _ = writeln!(w, "variable        kt equal {:e}", m.kt);
    let _ = writeln!(w, "variable        gamma_n equal {:e}", m.gamma_n);
    let _ = writeln!(w, "variable        gamma_t equal {:e}", m.gamma_t);
    let _ = writeln!(w, "variable        mu equal {:e}", m.mu_particle);
    let _ = writeln!(w, "variable        mu_wall equal {:e}", m.mu_wall);
    let _ = writeln!(w, "variable        steps equal {steps}");
    let _ = writeln!(
        w,
        "pair_style      gran/hooke/history ${{kn}} ${{kt}} ${{gamma_n}} ${{gamma_t}} ${{mu}} 1"
    );
    let _ = writeln!(w, "pair_coeff      * *");
    let _ = writeln!(w, "timestep        {:e}", m.dt);
    let _ = writeln!(w, "neighbor        {:e} bin", m.skin);
    let _ = writeln!(w, "neigh_modify    delay 0 every 1 check yes");
    let _ = writeln!(w);
    let _ = writeln!(w, "# The walls, held: the box's four sides.");
    for (id, axis, lo, hi) in [
        ("walls_x", "xplane", xlo, xhi),
        ("walls_y", "yplane", ylo, yhi),
    ] {
        let _ = writeln!(
            w,
            "fix             {id} all wall/gran hooke/history ${{kn}} ${{kt}} ${{gamma_n}} ${{gamma_t}} ${{mu_wall}} 1 {axis} {lo:e} {hi:e} contacts"
        );
    }
    if let Some(c) = m.damping_rate {
        let _ = writeln!(
            w,
            "fix             drag all langevin 0.0 0.0 {:e} 1 omega yes",
            1.0 / c
        );
    }
    if let Some(g) = m.gravity {
        let mag = g.norm();
        if mag > 0.0 {
            let _ = writeln!(
                w,
                "fix             weight all gravity {mag:e} vector {:e} {:e} 0",
                g.x / mag,
                g.y / mag
            );
        }
    }
    let _ = writeln!(w, "fix             move all nve/sphere disc");
    let _ = writeln!(w, "fix             flat all enforce2d");
    let _ = writeln!(w);
    let _ = writeln!(
        w,
        "# Gauges, defined as grains' export computes them on its side."
    );
    let _ = writeln!(w, "compute         radius all property/atom radius");
    let _ = writeln!(w, "variable        disk_area atom PI*c_radius^2");
    let _ = writeln!(w, "compute         grains_area all reduce sum v_disk_area");
    let _ = writeln!(w, "variable        rho equal c_grains_area/(lx*ly)");
    let _ = writeln!(w, "compute         touching all contact/atom");
    let _ = writeln!(w, "compute         touching_sum all reduce sum c_touching");
    let _ = writeln!(w, "variable        Z equal c_touching_sum/atoms");
    let _ = writeln!(w, "compute         pair_stress all pressure NULL pair");
    let _ = writeln!(
        w,
        "# The walls' forces on each particle (fix wall/gran's contacts output: column 2 or 3\n# is the force along x or y), given to the nearer wall, and their Love-Weber terms."
    );
    for (name, gap) in [
        ("left", format!("x-({xlo:e})")),
        ("right", format!("({xhi:e})-x")),
        ("bottom", format!("y-({ylo:e})")),
        ("top", format!("({yhi:e})-y")),
    ] {
        let _ = writeln!(w, "variable        gap_{name} atom {gap}");
    }
    for (name, sign, fix, col, other) in [
        ("left", "", "walls_x", 2, "right"),
        ("right", "-", "walls_x", 2, "left"),
        ("bottom", "", "walls_y", 3, "top"),
        ("top", "-", "walls_y", 3, "bottom"),
    ] {
        let nearer = if sign.is_empty() { "<" } else { "<=" };
        let _ = writeln!(
            w,
            "variable        f_{name} atom {sign}f_{fix}[{col}]*(v_gap_{name}{nearer}v_gap_{other})"
        );
    }
    let _ = writeln!(
        w,
        "variable        lw_xx atom v_f_left*v_gap_left+v_f_right*v_gap_right"
    );
    let _ = writeln!(
        w,
        "variable        lw_yy atom v_f_bottom*v_gap_bottom+v_f_top*v_gap_top"
    );
    let _ = writeln!(
        w,
        "compute         walls all reduce sum v_f_left v_f_right v_f_bottom v_f_top v_lw_xx v_lw_yy"
    );
    let _ = writeln!(
        w,
        "variable        p equal 0.5*(c_pair_stress[1]+c_pair_stress[2])+0.5*(c_walls[5]+c_walls[6])/(lx*ly)"
    );
    let _ = writeln!(
        w,
        "variable        p_walls equal 0.5*(0.5*(c_walls[1]+c_walls[2])/ly+0.5*(c_walls[3]+c_walls[4])/lx)"
    );
    let _ = writeln!(w, "thermo_style    custom step v_rho v_Z v_p v_p_walls ke");
    let _ = writeln!(w, "thermo_modify   norm no format float %.8g");
    let _ = writeln!(w, "thermo          {}", (steps / 10).max(1));
    let _ = writeln!(w);
    let _ = writeln!(w, "run             ${{steps}}");
    let _ = writeln!(w, "run             0 post no");
    let _ = writeln!(
        w,
        "print           \"lammps relaxed: steps ${{steps}} rho $(v_rho:%.6f) Z $(v_Z:%.6f) p $(v_p:%.6f) p_walls $(v_p_walls:%.6f)\""
    );
    s
}

/// The notes beside the files.
fn readme(m: &Mapping, steps: u64, title: &str) -> String {
    format!(
        "A grains MD scene for LAMMPS (written by grains {version}).\n\
         State: {title}\n\
         \n\
         Files\n\
         \x20 {DATA_FILE}  the {n} disks: LAMMPS data file, atom_style sphere, 2d (diameter,\n\
         \x20              density m / (4/3 pi r^3) so that the mass is grains' ρs π r², x, y;\n\
         \x20              velocities and spins)\n\
         \x20 {SCRIPT_FILE}    the input script: pair_style gran/hooke/history, fix wall/gran on the\n\
         \x20              four sides of the box, fix nve/sphere disc, fix enforce2d, time step\n\
         \x20              {dt:e}; its header says what maps exactly and what does not\n\
         \n\
         Run\n\
         \x20 lmp -in {SCRIPT_FILE}                 one process\n\
         \x20 mpirun -np K lmp -in {SCRIPT_FILE}    K processes\n\
         (LAMMPS with its GRANULAR package; run it in this folder.)\n\
         \n\
         It relaxes the packing for {steps} steps with the walls held at their place (grains\n\
         drives its walls by the pressure, which LAMMPS cannot do: see the script's header),\n\
         prints rho, Z (overlapping pairs, every particle counted), the mean contact stress\n\
         p (Love-Weber, wall contacts included) and the walls' mean stress p_walls every\n\
         {every} steps, and a last line 'lammps relaxed: …'. The same relaxation in grains:\n\
         grains export lammps … --compare, which prints the same four figures.\n",
        version = env!("CARGO_PKG_VERSION"),
        n = m.n,
        dt = m.dt,
        every = (steps / 10).max(1),
    )
}

/// The four figures the script prints, from grains' side.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Figures {
    /// Packing fraction: the particles' area over the frame's.
    pub packing_fraction: Real,
    /// Twice the overlapping particle–particle pairs per particle (all particles).
    pub coordination: Real,
    /// Mean of the Love–Weber contact stress, wall contacts included (force / length).
    pub mean_stress: Real,
    /// Mean of the walls' stress, from their reactions (force / length).
    pub wall_stress: Real,
}

impl Figures {
    /// The figures of a state: `forces[k]` belongs to `contacts.points[k]`.
    pub fn of(world: &World, contacts: &ContactSet, forces: &[ContactForce]) -> Figures {
        let pairs = contacts
            .points
            .iter()
            .filter(|p| !is_wall(p.b) && p.gap < 0.0)
            .count();
        let n = world.bodies.len().max(1) as Real;
        let s = stress_tensor(world, contacts, forces);
        let w = wall_stress(world);
        Figures {
            packing_fraction: packing_fraction(world),
            coordination: 2.0 * pairs as Real / n,
            mean_stress: 0.5 * (s[(0, 0)] + s[(1, 1)]),
            wall_stress: 0.5 * (w[(0, 0)] + w[(1, 1)]),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::effect::Friction;
    use crate::packing::{DEFAULT_RMIN, default_width, deposit, inscribe, sample_radii};

    fn world(family: Family, eta: Real) -> World {
        let r = sample_radii(60, DEFAULT_RMIN, 3).unwrap();
        let d = deposit(&r, default_width(&r)).unwrap();
        let p = inscribe(&d, family, eta, 3).unwrap();
        let mut w = World::enclosing(
            &p.shapes,
            &p.centres,
            &p.angles,
            (p.width, p.height),
            1.0,
            3,
        );
        for (i, v) in w.bodies.velocity.iter_mut().enumerate() {
            *v = Vec2::new(1e-3 * i as Real, -0.1 / (i + 1) as Real);
        }
        w
    }

    fn effects() -> Effects {
        Effects {
            friction: Some(Friction {
                particle: 0.3,
                wall: 0.1,
            }),
            ..Effects::default()
        }
    }

    /// The lines of a section of the data file (from the header to the next blank
    /// line after its first entry).
    fn section<'a>(data: &'a str, header: &str) -> Vec<Vec<&'a str>> {
        let mut lines = data.lines().skip_while(|l| !l.starts_with(header)).skip(1);
        let _ = lines.next(); // the blank line after the header
        lines
            .take_while(|l| !l.trim().is_empty())
            .map(|l| l.split_whitespace().collect())
            .collect()
    }

    #[test]
    fn every_atom_is_written_once_with_its_mass_diameter_and_motion() {
        let w = world(Family::Disk, 0.0);
        let e = export(&w, &MdParams::default(), 1.0, &effects(), 100, "test").unwrap();
        let n = w.bodies.len();
        assert!(e.data.contains(&format!("\n{n} atoms\n")));
        let atoms = section(&e.data, "Atoms # sphere");
        assert_eq!(atoms.len(), n);
        let mut seen = vec![false; n];
        for row in &atoms {
            assert_eq!(row.len(), 7, "{row:?}");
            let id: usize = row[0].parse().unwrap();
            assert!(!seen[id - 1], "atom {id} twice");
            seen[id - 1] = true;
            let i = id - 1;
            let num = |k: usize| row[k].parse::<Real>().unwrap();
            let r = 0.5 * num(2);
            // LAMMPS: mass = density × 4/3 π r³, radius = diameter / 2.
            let mass = num(3) * 4.0 / 3.0 * PI * r.powi(3);
            assert_eq!(r, w.bodies.shape[i].circumradius());
            assert!((mass / w.bodies.mass[i] - 1.0).abs() < 1e-14);
            assert_eq!(
                (num(4), num(5)),
                (w.bodies.position[i].x, w.bodies.position[i].y)
            );
        }
        assert!(seen.iter().all(|s| *s));
        let vel = section(&e.data, "Velocities");
        assert_eq!(vel.len(), n);
        for row in &vel {
            let i = row[0].parse::<usize>().unwrap() - 1;
            assert_eq!(row[1].parse::<Real>().unwrap(), w.bodies.velocity[i].x);
            assert_eq!(row[2].parse::<Real>().unwrap(), w.bodies.velocity[i].y);
        }
    }

    #[test]
    fn the_script_names_the_pair_style_and_the_scene_parameters() {
        let w = world(Family::Disk, 0.0);
        let md = MdParams {
            stiffness_ratio: 2e4,
            damping_ratio: 0.5,
            ..MdParams::default()
        };
        let e = export(&w, &md, 2.0, &effects(), 1234, "test").unwrap();
        let m = &e.mapping;
        let solver = MdSolver::new(md, &w, 2.0).unwrap();
        assert_eq!(m.kn, 4e4);
        assert_eq!(m.kt, 4e4 * md.tangential_ratio);
        assert_eq!(m.dt, solver.dt());
        // γn reproduces grains' dashpot 2ζ√(m* kn) at the reference mass.
        let cn = crate::law::md::dashpot(0.5, m.reference_mass, m.kn);
        assert!((m.gamma_n * m.reference_mass / cn - 1.0).abs() < 1e-14);
        assert!(m.zeta_range.0 < 0.5 && m.zeta_range.1 > 0.5);
        let s = &e.script;
        for line in [
            "pair_style      gran/hooke/history ${kn} ${kt} ${gamma_n} ${gamma_t} ${mu} 1"
                .to_string(),
            format!("variable        kn equal {:e}", m.kn),
            format!("variable        kt equal {:e}", m.kt),
            format!("variable        gamma_n equal {:e}", m.gamma_n),
            format!("variable        mu equal {:e}", 0.3),
            format!("variable        mu_wall equal {:e}", 0.1),
            format!("timestep        {:e}", m.dt),
            "variable        steps equal 1234".to_string(),
            "fix             move all nve/sphere disc".to_string(),
            "fix             flat all enforce2d".to_string(),
            "dimension       2".to_string(),
            "units           lj".to_string(),
        ] {
            assert!(s.lines().any(|l| l == line), "missing `{line}` in\n{s}");
        }
        assert!(s.contains("xplane") && s.contains("yplane"));
        assert!(!s.contains("langevin"), "no damping declared, no drag");
        let damped = Effects {
            damping: Some(crate::effect::Damping { rate: 2.0 }),
            ..effects()
        };
        let e = export(&w, &md, 2.0, &damped, 10, "test").unwrap();
        assert!(e.script.contains("langevin 0.0 0.0 5e-1 1 omega yes"));
    }

    #[test]
    fn only_disks_are_exported() {
        let w = world(Family::Trimer, 0.3);
        let e = export(&w, &MdParams::default(), 1.0, &effects(), 10, "t").unwrap_err();
        assert!(matches!(e, ExportError::NotDisks(_)));
        assert!(e.to_string().contains("disk"), "{e}");
        assert!(check_family(Family::Disk).is_ok());
    }

    #[test]
    fn the_probe_synchronises_velocities_and_leaves_the_simulation_untouched() {
        let mut scene = crate::scene::Scene::builtin("compaction").unwrap();
        scene.config.n = 40;
        scene.config.method = Method::Md(MdParams::default());
        let mut sim = Simulation::new(&scene).unwrap();
        sim.start_compaction();
        for _ in 0..300 {
            sim.step();
        }
        let held = held_phase(&scene);
        let before = sim.world().clone();
        let p = probe(&sim, &MdParams::default(), &held).unwrap();
        assert_eq!(sim.world(), &before, "the probe steps a copy");
        assert_eq!(p.world.bodies.position, before.bodies.position);
        // The next step of the copy, by hand: v(n+½) = 2 v(n) − v(n−½).
        let mut copy = sim.fork(&Method::Md(MdParams::default())).unwrap();
        copy.apply(Action::StartPhase(held)).unwrap();
        copy.step();
        for i in 0..before.bodies.len() {
            let mean = 0.5 * (before.bodies.velocity[i] + copy.world().bodies.velocity[i]);
            assert!((p.world.bodies.velocity[i] - mean).norm() < 1e-15);
        }
        assert!(p.figures.packing_fraction > 0.0 && p.figures.coordination > 0.0);
    }

    #[test]
    fn the_held_phase_keeps_the_compaction_effects_without_wall_drives() {
        let mut config = crate::scene::Scene::builtin("compaction").unwrap().config;
        config.phases[0].effects.friction = Some(Friction {
            particle: 0.2,
            wall: 0.0,
        });
        let p = held_phase(&config);
        assert!(!p.effects.wall_drives);
        assert_eq!(p.effects.mu(false), 0.2);
        assert_eq!(p.effects.damping, config.phases[0].effects.damping);
    }
}
