//! rapier2d (f64) stepping a jammed disk packing at rest, timed per step: the peer that
//! grains' contact dynamics is compared with. Reads a packing in the plain-text format
//! of the shared peer packings, builds one rigid ball per disk inside four walls at the
//! box edges (left and bottom fixed, right and top pushed inwards at the confining
//! pressure p0 = 1, as grains confines the same packing), steps it without gravity and
//! prints one JSON object.
//!
//! Usage: `rapier2d-peer PACKING [options]` (`--help` lists them).

use rapier2d_f64::prelude::*;
use std::collections::HashMap;
use std::f64::consts::PI;
use std::process::ExitCode;
use std::time::Instant;

const HELP: &str = "\
rapier2d-peer: rapier2d-f64 stepping a disk packing at rest, one thread, timed per step

usage: rapier2d-peer PACKING [options]

PACKING is a file in the format of the shared peer packings: a first line `N Lx phi Ly`
(count, box width, packing fraction, box height; lower corner at the origin), then
`x y r` per disk. Disks get mass pi r^2 and inertia m r^2 / 2 (areal density 1).

options:
  --friction MU        particle friction (default: the `muX` in the file name)
  --wall-friction MU   friction between particles and walls (default 0, as in grains)
  --steps K            timed steps (default 200)
  --warmup W           untimed steps before them (default 20)
  --dt DT              time step (default: rapier's, 1/60)
  --iterations N       num_solver_iterations, rapier's substeps (default 4)
  --pgs N              num_internal_pgs_iterations per substep (default 1)
  --stabilization N    num_internal_stabilization_iterations per substep (default 1)
  --no-recycling       contact_recycling off (rapier's default is on: a pair that
                       moved less than 0.05 length units keeps its contact points
                       without running the narrow phase)
  --pressure P         push the right and top walls inwards at P per unit length
                       (default 1, the p0 of the packings; the walls have mass
                       sqrt(N) <m> and slide along their normal, as grains' force-
                       driven walls); the left and bottom walls are fixed
  --fixed-walls        all four walls fixed on the box edges instead
  --sleep              let bodies fall asleep (rapier's default for a body; off here,
                       because a sleeping packing is not stepped at all)
  -h, --help           this text

Exit codes: 0 done, 2 bad input (one line on stderr saying what).";

struct Options {
    path: String,
    friction: Option<f64>,
    wall_friction: f64,
    steps: usize,
    warmup: usize,
    dt: Option<f64>,
    iterations: Option<usize>,
    pgs: Option<usize>,
    stabilization: Option<usize>,
    recycling: bool,
    sleep: bool,
    pressure: Option<f64>,
}

fn parse_args(args: &[String]) -> Result<Option<Options>, String> {
    let mut o = Options {
        path: String::new(),
        friction: None,
        wall_friction: 0.0,
        steps: 200,
        warmup: 20,
        dt: None,
        iterations: None,
        pgs: None,
        stabilization: None,
        recycling: true,
        sleep: false,
        pressure: Some(1.0),
    };
    let mut path = None;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let mut value = |name: &str| {
            it.next()
                .cloned()
                .ok_or_else(|| format!("{name} needs a value"))
        };
        match a.as_str() {
            "-h" | "--help" => return Ok(None),
            "--friction" => o.friction = Some(number(&value(a)?, a)?),
            "--wall-friction" => o.wall_friction = number(&value(a)?, a)?,
            "--steps" => o.steps = count(&value(a)?, a)?,
            "--warmup" => o.warmup = count(&value(a)?, a)?,
            "--dt" => o.dt = Some(number(&value(a)?, a)?),
            "--iterations" => o.iterations = Some(count(&value(a)?, a)?),
            "--pgs" => o.pgs = Some(count(&value(a)?, a)?),
            "--stabilization" => o.stabilization = Some(count(&value(a)?, a)?),
            "--no-recycling" => o.recycling = false,
            "--sleep" => o.sleep = true,
            "--pressure" => o.pressure = Some(number(&value(a)?, a)?),
            "--fixed-walls" => o.pressure = None,
            s if s.starts_with('-') => return Err(format!("unknown option {s} (see --help)")),
            s => {
                if path.replace(s.to_string()).is_some() {
                    return Err("one packing file only".into());
                }
            }
        }
    }
    o.path = path.ok_or("no packing file given (see --help)")?;
    if o.steps == 0 {
        return Err("--steps must be at least 1".into());
    }
    if o.iterations == Some(0) {
        return Err("--iterations must be at least 1".into());
    }
    if let Some(mu) = o.friction
        && !(mu >= 0.0 && mu.is_finite())
    {
        return Err(format!("--friction must be a finite number >= 0, not {mu}"));
    }
    if !(o.wall_friction >= 0.0 && o.wall_friction.is_finite()) {
        return Err(format!(
            "--wall-friction must be a finite number >= 0, not {}",
            o.wall_friction
        ));
    }
    if let Some(p) = o.pressure
        && !(p > 0.0 && p.is_finite())
    {
        return Err(format!("--pressure must be a finite number > 0, not {p}"));
    }
    if let Some(dt) = o.dt
        && !(dt > 0.0 && dt.is_finite())
    {
        return Err(format!("--dt must be a finite number > 0, not {dt}"));
    }
    Ok(Some(o))
}

fn number(s: &str, name: &str) -> Result<f64, String> {
    s.parse()
        .map_err(|_| format!("{name} takes a number, not {s:?}"))
}

fn count(s: &str, name: &str) -> Result<usize, String> {
    s.parse()
        .map_err(|_| format!("{name} takes a whole number, not {s:?}"))
}

/// The friction coefficient in a packing's file name: `..._mu0.5.txt` gives 0.5.
fn friction_from_name(path: &str) -> Option<f64> {
    let name = std::path::Path::new(path).file_stem()?.to_str()?;
    let at = name.rfind("mu")?;
    let digits: String = name[at + 2..]
        .chars()
        .take_while(|c| c.is_ascii_digit() || *c == '.')
        .collect();
    digits.trim_end_matches('.').parse().ok()
}

/// What a collider belongs to: a wall (left, right, bottom, top) or a disk.
#[derive(Clone, Copy)]
enum Part {
    Wall(usize),
    Disk(usize),
}

struct Packing {
    lx: f64,
    ly: f64,
    /// (x, y, r) per disk.
    disks: Vec<[f64; 3]>,
}

fn read_packing(path: &str) -> Result<Packing, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{path}: cannot read: {e}"))?;
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let (_, header) = lines.next().ok_or_else(|| format!("{path}: empty file"))?;
    let h: Vec<&str> = header.split_whitespace().collect();
    let bad_header = || {
        format!(
            "{path}:1: bad header {header:?}: expected `N Lx phi Ly` (a count, then the box width, packing fraction and box height, all positive)"
        )
    };
    if h.len() != 4 {
        return Err(bad_header());
    }
    let n: usize = h[0].parse().map_err(|_| bad_header())?;
    let f: Vec<f64> = h[1..]
        .iter()
        .map(|s| s.parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| bad_header())?;
    let (lx, ly) = (f[0], f[2]);
    if n == 0 || !f.iter().all(|v| v.is_finite() && *v > 0.0) {
        return Err(bad_header());
    }
    let mut disks = Vec::with_capacity(n);
    for (i, line) in lines {
        let v: Vec<f64> = line
            .split_whitespace()
            .map(|s| s.parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|_| format!("{path}:{}: expected `x y r`, got {line:?}", i + 1))?;
        if v.len() != 3 || !v.iter().all(|x| x.is_finite()) {
            return Err(format!(
                "{path}:{}: expected three finite numbers `x y r`, got {line:?}",
                i + 1
            ));
        }
        if v[2] <= 0.0 {
            return Err(format!("{path}:{}: radius {} must be > 0", i + 1, v[2]));
        }
        disks.push([v[0], v[1], v[2]]);
    }
    if disks.len() != n {
        return Err(format!(
            "{path}: the header says {n} disks but the file has {}",
            disks.len()
        ));
    }
    Ok(Packing { lx, ly, disks })
}

/// A string's body inside JSON quotes.
fn json_escape(s: &str) -> String {
    let mut out = String::new();
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if (c as u32) < 0x20 => out.push_str(&format!("\\u{:04x}", c as u32)),
            c => out.push(c),
        }
    }
    out
}

/// This thread's CPU time in milliseconds.
fn thread_cpu_ms() -> f64 {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `t` is a valid timespec for clock_gettime to write into.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) };
    t.tv_sec as f64 * 1e3 + t.tv_nsec as f64 * 1e-6
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let m = v.len() / 2;
    if v.len() % 2 == 1 {
        v[m]
    } else {
        0.5 * (v[m - 1] + v[m])
    }
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let o = match parse_args(&args) {
        Ok(Some(o)) => o,
        Ok(None) => {
            println!("{HELP}");
            return ExitCode::SUCCESS;
        }
        Err(e) => {
            eprintln!("rapier2d-peer: {e}");
            return ExitCode::from(2);
        }
    };
    let packing = match read_packing(&o.path) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("rapier2d-peer: {e}");
            return ExitCode::from(2);
        }
    };
    let Some(mu) = o.friction.or_else(|| friction_from_name(&o.path)) else {
        eprintln!(
            "rapier2d-peer: {}: no `muX` in the file name: give the friction with --friction",
            o.path
        );
        return ExitCode::from(2);
    };
    run(&o, &packing, mu)
}

fn run(o: &Options, packing: &Packing, mu: f64) -> ExitCode {
    let mut world = PhysicsWorld::new();
    world.gravity = Vector::ZERO;
    let p = &mut world.integration_parameters;
    if let Some(dt) = o.dt {
        p.dt = dt;
    }
    if let Some(n) = o.iterations {
        p.num_solver_iterations = n;
    }
    if let Some(n) = o.pgs {
        p.num_internal_pgs_iterations = n;
    }
    if let Some(n) = o.stabilization {
        p.num_internal_stabilization_iterations = n;
    }
    p.contact_recycling = o.recycling;
    let params = *p;

    // Four walls, their inner faces on the box edges, overlapping at the corners (walls
    // never collide with walls). The `Min` rule makes a particle–wall contact's
    // friction min(mu, wall friction).
    let (lx, ly) = (packing.lx, packing.ly);
    let rmax = packing.disks.iter().map(|d| d[2]).fold(0.0, f64::max);
    let h = 2.0 * rmax; // half thickness
    let walls = [
        // (centre, half extents, length of the inner face)
        ([-h, 0.5 * ly], [h, 0.5 * ly + 2.0 * h], ly),
        ([lx + h, 0.5 * ly], [h, 0.5 * ly + 2.0 * h], ly),
        ([0.5 * lx, -h], [0.5 * lx + 2.0 * h, h], lx),
        ([0.5 * lx, ly + h], [0.5 * lx + 2.0 * h, h], lx),
    ];
    // Unless --fixed-walls, the right and top walls are dynamic: pushed inwards by p0
    // times their length, sliding along their normal only, of mass sqrt(N) <m> as
    // grains' force-driven walls. Walls never collide with walls (collision groups).
    let n = packing.disks.len();
    let mean_mass = packing.disks.iter().map(|d| PI * d[2] * d[2]).sum::<f64>() / n as f64;
    let wall_mass = (n as f64).sqrt() * mean_mass;
    let wall_groups =
        InteractionGroups::new(Group::GROUP_1, Group::GROUP_2, InteractionTestMode::And);
    let disk_groups = InteractionGroups::new(Group::GROUP_2, Group::ALL, InteractionTestMode::And);
    let mut wall_colliders = Vec::new();
    let mut wall_bodies = Vec::new();
    for (k, (c, e, len)) in walls.iter().enumerate() {
        // 0 left, 1 right, 2 bottom, 3 top.
        let driven = o.pressure.is_some() && (k == 1 || k == 3);
        let body = if driven {
            RigidBodyBuilder::dynamic()
                .enabled_translations(k == 1, k == 3)
                .lock_rotations()
                .can_sleep(false)
        } else {
            RigidBodyBuilder::fixed()
        };
        let mut collider = ColliderBuilder::cuboid(e[0], e[1])
            .friction(o.wall_friction)
            .friction_combine_rule(CoefficientCombineRule::Min)
            .collision_groups(wall_groups);
        if driven {
            collider =
                collider.mass_properties(MassProperties::new(Vector::ZERO, wall_mass, wall_mass));
        }
        let (bh, ch) = world.insert(body.translation(Vector::new(c[0], c[1])), collider);
        if driven {
            let p0 = o.pressure.unwrap_or(0.0);
            let f = if k == 1 {
                Vector::new(-p0 * len, 0.0)
            } else {
                Vector::new(0.0, -p0 * len)
            };
            world.bodies[bh].add_force(f, true);
        }
        wall_colliders.push(ch);
        wall_bodies.push(bh);
    }
    let wall_start: Vec<Vector> = wall_bodies
        .iter()
        .map(|b| world.bodies[*b].translation())
        .collect();

    // The disks: mass and inertia set explicitly (rapier's density-based 2D values are
    // the same, pi r^2 and m r^2 / 2 at density 1, but the setting then does not rest
    // on that), no restitution (rapier's default 0), no sleeping unless --sleep.
    let mut bodies = Vec::with_capacity(packing.disks.len());
    let mut disk_colliders = Vec::with_capacity(packing.disks.len());
    for &[x, y, r] in &packing.disks {
        let m = PI * r * r;
        let (bh, ch) = world.insert(
            RigidBodyBuilder::dynamic()
                .translation(Vector::new(x, y))
                .can_sleep(o.sleep),
            ColliderBuilder::ball(r)
                .mass_properties(MassProperties::new(Vector::ZERO, m, 0.5 * m * r * r))
                .friction(mu)
                .restitution(0.0)
                .collision_groups(disk_groups),
        );
        bodies.push(bh);
        disk_colliders.push(ch);
    }
    for (bh, d) in bodies.iter().zip(&packing.disks) {
        let (m, r) = (world.bodies[*bh].mass(), d[2]);
        if ((m - PI * r * r) / (PI * r * r)).abs() > 1e-12 {
            eprintln!("rapier2d-peer: a disk of radius {r} got mass {m}, not pi r^2");
            return ExitCode::from(1);
        }
    }

    for _ in 0..o.warmup {
        world.step();
    }
    let mut ms = Vec::with_capacity(o.steps);
    let mut cpu = Vec::with_capacity(o.steps);
    for _ in 0..o.steps {
        let (t, c) = (Instant::now(), thread_cpu_ms());
        world.step();
        cpu.push(thread_cpu_ms() - c);
        ms.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let cpu_median = median(&mut cpu);
    let ms_min = ms.iter().copied().fold(f64::INFINITY, f64::min);
    let ms_median = median(&mut ms);

    // Contacts after the last step. A manifold handed to the solver has solver contacts
    // (its points within rapier's prediction distance, 0.02 length units by default);
    // "touching" counts those whose two bodies overlap (gap <= 0, computed here from the
    // bodies' positions: with contact recycling rapier's own point distances may be a
    // few steps old), grains' notion of a contact at rest.
    let mut owner: HashMap<ColliderHandle, Part> = HashMap::new();
    for (k, w) in wall_colliders.iter().enumerate() {
        owner.insert(*w, Part::Wall(k));
    }
    for (i, c) in disk_colliders.iter().enumerate() {
        owner.insert(*c, Part::Disk(i));
    }
    let position = |i: usize| {
        let t = world.bodies[bodies[i]].translation();
        (t.x, t.y, packing.disks[i][2])
    };
    let gap = |a: Part, b: Part| -> f64 {
        match (a, b) {
            (Part::Disk(i), Part::Disk(j)) => {
                let ((xi, yi, ri), (xj, yj, rj)) = (position(i), position(j));
                (xi - xj).hypot(yi - yj) - ri - rj
            }
            (Part::Disk(i), Part::Wall(k)) | (Part::Wall(k), Part::Disk(i)) => {
                let (x, y, r) = position(i);
                let w = world.bodies[wall_bodies[k]].translation();
                [x - (w.x + h), (w.x - h) - x, y - (w.y + h), (w.y - h) - y][k] - r
            }
            (Part::Wall(_), Part::Wall(_)) => f64::INFINITY,
        }
    };
    let (mut manifolds, mut points, mut wall_manifolds) = (0usize, 0usize, 0usize);
    let (mut touching, mut touching_walls) = (0usize, 0usize);
    let mut max_overlap: f64 = 0.0;
    let mut wall_impulse = vec![0.0; walls.len()];
    for pair in world.narrow_phase.contact_pairs() {
        let Some(rigid) = pair.rigid() else {
            continue;
        };
        let (a, b) = (owner[&pair.collider1], owner[&pair.collider2]);
        let wall = match (a, b) {
            (Part::Wall(k), _) | (_, Part::Wall(k)) => Some(k),
            _ => None,
        };
        let k: usize = rigid
            .solver_manifolds()
            .iter()
            .map(|m| m.data.solver_contacts.len())
            .sum();
        if k == 0 {
            continue;
        }
        manifolds += 1;
        points += k;
        let g = gap(a, b);
        max_overlap = max_overlap.max(-g);
        if g <= 0.0 {
            touching += 1;
        }
        if let Some(w) = wall {
            wall_manifolds += 1;
            if g <= 0.0 {
                touching_walls += 1;
            }
            wall_impulse[w] += pair.total_impulse_magnitude();
        }
    }
    // Mean normal stress on the four walls, from the last step's impulses.
    let wall_stress: f64 = wall_impulse
        .iter()
        .zip(&walls)
        .map(|(j, (_, _, len))| j / params.dt / len)
        .sum::<f64>()
        / walls.len() as f64;

    let (mut max_disp, mut sum_d2, mut ke) = (0.0f64, 0.0, 0.0);
    for (bh, d) in bodies.iter().zip(&packing.disks) {
        let b = &world.bodies[*bh];
        let dx = b.translation() - Vector::new(d[0], d[1]);
        max_disp = max_disp.max(dx.length());
        sum_d2 += dx.length_squared();
        let (m, r) = (PI * d[2] * d[2], d[2]);
        ke += 0.5 * m * b.linvel().length_squared() + 0.25 * m * r * r * b.angvel().powi(2);
    }
    // How far the driven walls moved (0 with fixed walls).
    let wall_move = wall_bodies
        .iter()
        .zip(&wall_start)
        .map(|(b, x0)| (world.bodies[*b].translation() - *x0).length())
        .fold(0.0, f64::max);
    let mean_d = 2.0 * packing.disks.iter().map(|d| d[2]).sum::<f64>() / n as f64;

    println!(
        "{{\"program\":\"rapier2d-f64\",\"version\":\"{}\",\"packing\":\"{}\",\"n\":{},\"friction\":{},\
\"wall_friction\":{},\"contacts\":{},\"contact_points\":{},\"wall_contacts\":{},\
\"touching_contacts\":{},\"touching_wall_contacts\":{},\"ms_per_step_median\":{:.4},\
\"ms_per_step_min\":{:.4},\"cpu_ms_per_step_median\":{:.4},\"ns_per_contact_point_substep\":{:.1},\"steps\":{},\"warmup\":{},\"dt\":{},\"solver_iterations\":{},\
\"substeps\":{},\"pgs_iterations\":{},\"stabilization_iterations\":{},\
\"contact_recycling\":{},\"sleep\":{},\"walls\":\"{}\",\"pressure\":{},\"wall_displacement\":{:.4e},\"threads\":1,\"max_displacement\":{:.4e},\
\"rms_displacement\":{:.4e},\"max_displacement_per_diameter\":{:.4e},\"max_overlap\":{:.4e},\
\"wall_stress\":{:.4e},\"kinetic_energy_per_particle\":{:.4e}}}",
        rapier2d_f64::VERSION,
        json_escape(&o.path),
        n,
        mu,
        o.wall_friction,
        manifolds,
        points,
        wall_manifolds,
        touching,
        touching_walls,
        ms_median,
        ms_min,
        cpu_median,
        ms_median * 1e6 / (points.max(1) * params.num_solver_iterations) as f64,
        o.steps,
        o.warmup,
        params.dt,
        params.num_solver_iterations,
        params.num_solver_iterations,
        params.num_internal_pgs_iterations,
        params.num_internal_stabilization_iterations,
        params.contact_recycling,
        o.sleep,
        if o.pressure.is_some() {
            "pressure"
        } else {
            "fixed"
        },
        o.pressure.map_or("null".to_string(), |p| p.to_string()),
        wall_move,
        max_disp,
        (sum_d2 / n as f64).sqrt(),
        max_disp / mean_d,
        max_overlap,
        wall_stress,
        ke / n as f64,
    );
    ExitCode::SUCCESS
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn friction_is_read_from_the_name() {
        assert_eq!(friction_from_name("a/jammed_N1000_mu0.5.txt"), Some(0.5));
        assert_eq!(friction_from_name("jammed_N1000_mu0.0.txt"), Some(0.0));
        assert_eq!(friction_from_name("packing.txt"), None);
    }
}
