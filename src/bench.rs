//! The solvers' cost on standard states (`grains bench`, and the criterion benchmarks
//! under `benches/`): the states, built once and cached, and the figures measured on
//! them.
//!
//! **States** ([`standard_states`]): a packing of the protocol (seeded radii, geometric
//! deposit, inscription) compacted by CD, frictionless, at pressure p0 = 1 on the top and
//! right walls with viscous damping (rate 5 per t0 for disks, 1 for polygons, for which 5
//! is overdamped), dt = 1e-2, until the kinetic energy per particle is below 1e-6
//! p0⟨d⟩² (at least 1 000 steps, at most 8 000 for disks and 20 000 for the others);
//! then velocities set to zero and 50 undamped frictionless steps give the state **at
//! rest**; 100 more steps with μ = 0.5 between particles (0 with the walls) the state
//! **at rest with friction**; from it, **shear**: the top wall moving down at the
//! benchmark's inertial number I = 1e-3, both lateral walls at p0, 100 steps. A packing
//! read from a file ([`states_from`]) skips the compaction and the settling: it is
//! timed on its own contacts, with and without friction, one step after it is read. Each state is cached as JSON in a folder the caller names; a file that
//! does not read is rebuilt.
//!
//! **Figures**: [`cd_figures`] replays the same steps from a state (after 10 that let
//! the impulses adapt to the effects) and gives the median time per step over repeats,
//! the sweeps per step, the share of steps at the sweep cap, and the time of one full
//! NLGS sweep per contact point, with the sweep's rows by phase (spatial domains, then
//! interfaces) and the bound they put on its speed-up on more threads
//! ([`sweep_speedup_bound`]); [`md_figures`] the time per particle-step after 2 000
//! steps that load the tangential springs. Times are wall clock, medians of repeats, on
//! a rayon pool of the given size: on a shared machine, compare figures measured side
//! by side. Nothing here changes what a step computes.

use crate::contact::{ContactSet, Detector};
use crate::effect::{Damping, Effects, Friction};
use crate::math::Real;
use crate::measure::{kinetic_energy, packing_fraction};
use crate::packing::{DEFAULT_RMIN, PackingError, default_width, deposit, inscribe, sample_radii};
use crate::shape::Family;
use crate::solver::cd::{CdParams, CdSolver};
use crate::solver::md::{MdParams, MdSolver};
use crate::world::{Drive, Side, World};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// A world and its contact set (with the impulses of its last step).
pub type State = (World, ContactSet);

/// The three situations of a standard state, in [`standard_states`]'s order.
pub const SITUATIONS: [&str; 3] = ["rest-frictionless", "rest-friction", "shear-friction"];

/// Friction between particles in the frictional situations (none with the walls).
pub const FRICTION: Real = 0.5;

/// Most compaction steps for disks and for other families (which compact far more
/// slowly).
const COMPACTION_MAX_STEPS: [usize; 2] = [8000, 20_000];
/// Kinetic energy per particle (p0 ⟨d⟩²) below which compaction stops.
const COMPACTION_KE: Real = 1e-6;
/// Version of the cached states, in their file names: raise it when the recipe changes.
const CACHE_VERSION: u32 = 1;

/// The standard packings of `grains bench`: family, η, N, and the name of their states.
pub const STANDARD: [(Family, Real, usize); 4] = [
    (Family::Disk, 0.0, 1000),
    (Family::Disk, 0.0, 5000),
    (Family::TruncatedTriangle, 0.3, 1000),
    (Family::Trimer, 0.3, 1000),
];

/// The name of a standard packing, as `grains bench --states` takes it.
pub fn standard_name(family: Family, eta: Real, n: usize) -> String {
    if family == Family::Disk {
        format!("disk-{n}")
    } else {
        format!("{}{eta}-{n}", family.letter())
    }
}

/// Why a state could not be built.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    /// The packing could not be prepared.
    #[error(transparent)]
    Packing(#[from] PackingError),
    /// The MD solver refused the state.
    #[error("MD cannot step this state: {0}")]
    Md(String),
}

/// The CD parameters the states are built and timed with: the defaults at the
/// benchmark's step dt = 1e-2 (that of the built-in scenes).
pub fn cd_params() -> CdParams {
    CdParams {
        dt: 1e-2,
        ..CdParams::default()
    }
}

/// The effects of the frictionless situations: pressure-driven walls.
pub fn frictionless() -> Effects {
    Effects {
        wall_drives: true,
        ..Effects::default()
    }
}

/// The effects of the frictional situations: μ = [`FRICTION`] between particles.
pub fn frictional() -> Effects {
    Effects {
        friction: Some(Friction {
            particle: FRICTION,
            wall: 0.0,
        }),
        wall_drives: true,
        ..Effects::default()
    }
}

/// A rayon pool of `threads` threads.
pub fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("a thread pool")
}

/// The states of `n` particles of `family` at `eta` (see the module docs): read from
/// `cache` if there, or built (minutes for 5 000 disks or polygons) and written there.
/// `log` hears the compaction's progress every 1 000 steps and one line when done.
pub fn standard_states(
    family: Family,
    eta: Real,
    n: usize,
    cache: &Path,
    log: &mut dyn FnMut(String),
) -> Result<[State; 3], BenchError> {
    let path = cache.join(format!(
        "cd-states-v{CACHE_VERSION}-{}.json",
        standard_name(family, eta, n)
    ));
    if let Some(s) = read_cache(&path) {
        return Ok(s);
    }
    let radii = sample_radii(n, DEFAULT_RMIN, 1)?;
    let dp = deposit(&radii, default_width(&radii))?;
    let p = inscribe(&dp, family, eta, 1)?;
    let mut world = crate::sim::world_of(&p, 1.0, 1);
    world.walls[Side::Top as usize].drive = Drive::Pressure(1.0);
    world.walls[Side::Right as usize].drive = Drive::Pressure(1.0);
    let rate = if family == Family::Disk { 5.0 } else { 1.0 };
    let damped = Effects {
        damping: Some(Damping { rate }),
        ..frictionless()
    };
    let mut solver = CdSolver::new(cd_params());
    let (mut contacts, mut detector) = (ContactSet::default(), Detector::new());
    let t0 = Instant::now();
    let mut steps = 0;
    let max_steps = COMPACTION_MAX_STEPS[(family != Family::Disk) as usize];
    let name = standard_name(family, eta, n);
    while steps < max_steps {
        solver.step(&mut world, &mut contacts, &mut detector, &damped);
        steps += 1;
        let ke = kinetic_energy(&world) / n as Real;
        if steps >= 1000 && ke < COMPACTION_KE {
            break;
        }
        if steps % 1000 == 0 {
            log(format!(
                "compacting {name}: step {steps} of at most {max_steps}, kinetic energy per particle {ke:.1e} (to {COMPACTION_KE:.0e}), {:.0} s",
                t0.elapsed().as_secs_f64()
            ));
        }
    }
    log(format!(
        "compacted {n} {} in {steps} steps ({:.0} s): kinetic energy per particle {:.1e}, ρ {:.4}",
        family.name(),
        t0.elapsed().as_secs_f64(),
        kinetic_energy(&world) / n as Real,
        packing_fraction(&world)
    ));
    let states = situations(world, contacts, true);
    write_cache(&path, &states);
    Ok(states)
}

/// The states of a given world (a packing read from a file): no compaction, the
/// velocities set to zero, pressure p0 = 1 on the top and right walls, then the
/// situations as for a standard packing. Cached under `cache` by `key`.
pub fn states_from(mut world: World, cache: &Path, key: &str) -> [State; 3] {
    let path = cache.join(format!("cd-states-v{CACHE_VERSION}-file-{key}.json"));
    if let Some(s) = read_cache(&path) {
        return s;
    }
    world.walls[Side::Top as usize].drive = Drive::Pressure(1.0);
    world.walls[Side::Right as usize].drive = Drive::Pressure(1.0);
    let states = situations(world, ContactSet::default(), false);
    write_cache(&path, &states);
    states
}

/// At rest, at rest with friction, in shear, from a world at the end of its compaction.
fn situations(mut world: World, mut contacts: ContactSet, settle: bool) -> [State; 3] {
    let mut solver = CdSolver::new(cd_params());
    let mut detector = Detector::new();
    world
        .bodies
        .velocity
        .iter_mut()
        .for_each(|v| *v = Default::default());
    world.bodies.spin.iter_mut().for_each(|w| *w = 0.0);
    world.walls.iter_mut().for_each(|w| w.velocity = 0.0);
    let start = (world.clone(), contacts.clone());
    for _ in 0..if settle { 50 } else { 1 } {
        solver.step(&mut world, &mut contacts, &mut detector, &frictionless());
    }
    let rest = (world.clone(), contacts.clone());
    if settle {
        // Friction switched on: the first ≈ 25 steps rearrange the contacts (hundreds
        // to thousands of sweeps each), then the packing holds.
        for _ in 0..100 {
            solver.step(&mut world, &mut contacts, &mut detector, &frictional());
        }
    } else {
        // A packing from a file is timed with friction on its own contacts.
        (world, contacts) = start;
        solver.step(&mut world, &mut contacts, &mut detector, &frictional());
    }
    let rest_friction = (world.clone(), contacts.clone());
    // Biaxial shear at I = ε̇ ⟨d⟩ √(ρ/p0) = 1e-3 (⟨d⟩ = ρ = p0 = 1).
    world.walls[Side::Top as usize].drive = Drive::Velocity(-1e-3 * world.frame_height());
    world.walls[Side::Left as usize].drive = Drive::Pressure(1.0);
    for _ in 0..100 {
        solver.step(&mut world, &mut contacts, &mut detector, &frictional());
    }
    [rest, rest_friction, (world, contacts)]
}

fn read_cache(path: &Path) -> Option<[State; 3]> {
    serde_json::from_str(&std::fs::read_to_string(path).ok()?).ok()
}

/// Writes the cache atomically; a cache that cannot be written only costs a rebuild.
fn write_cache(path: &Path, states: &[State; 3]) {
    let Ok(text) = serde_json::to_string(states) else {
        return;
    };
    if let Some(dir) = path.parent() {
        let _ = std::fs::create_dir_all(dir);
    }
    let tmp = path.with_extension("json.tmp");
    if std::fs::write(&tmp, text).is_ok() {
        let _ = std::fs::rename(&tmp, path);
    }
}

/// The default cache folder: `$XDG_CACHE_HOME/grains/bench`, else
/// `$HOME/.cache/grains/bench`, else `grains-bench-cache` in the working folder.
pub fn default_cache() -> PathBuf {
    let base = std::env::var_os("XDG_CACHE_HOME")
        .filter(|v| !v.is_empty())
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache")));
    match base {
        Some(b) => b.join("grains").join("bench"),
        None => PathBuf::from("grains-bench-cache"),
    }
}

/// What a CD step costs on a state.
#[derive(Clone, Debug, Serialize)]
pub struct CdFigures {
    /// Threads of the pool.
    pub threads: usize,
    /// Contact points handed to the solver (mean over the measured steps).
    pub contact_points: f64,
    /// NLGS sweeps per step (mean).
    pub sweeps_per_step: f64,
    /// Share of the measured steps that ended at the sweep cap.
    pub cap_share: f64,
    /// Wall milliseconds per step (median over repeats).
    pub ms_per_step: f64,
    /// Wall nanoseconds of one full sweep per contact point (median over repeats).
    pub ns_per_contact_sweep: f64,
    /// Steps measured (per repeat).
    pub steps: usize,
    /// The largest ω of the sweeps' adaptive over-relaxation (1: none).
    pub relaxation: f64,
    /// Conjugate-gradient steps after the sweeps (`CdParams::nncg`).
    pub nncg: bool,
    /// The rows of each group of each phase of a sweep (the spatial domains first,
    /// then the interfaces up to the root's), on the state the sweep was timed on.
    pub phase_rows: Vec<Vec<usize>>,
    /// What the rows by phase allow a sweep on more threads ([`sweep_speedup_bound`]),
    /// for 2, 4, 8, 16, 32 and 64 threads.
    pub sweep_speedup_bound: Vec<SpeedupBound>,
}

/// The bound of a sweep's speed-up on `threads` threads.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct SpeedupBound {
    /// Threads.
    pub threads: usize,
    /// Upper bound of a sweep's speed-up against one thread.
    pub speedup: f64,
}

/// Thread counts of [`CdFigures::sweep_speedup_bound`].
pub const MODEL_THREADS: [usize; 6] = [2, 4, 8, 16, 32, 64];

/// An upper bound of a sweep's speed-up on `threads` threads from its rows by phase
/// (`CdSolver::phase_rows`), as work counts: the phases one after the other, each
/// phase's groups claimed in order by whichever thread is free first, every row
/// costing the same. Not counted: the hand-over between phases, memory bandwidth
/// shared by the cores, and the conjugate steps (on one thread). The root's interface
/// and the largest domain bound it whatever the threads.
pub fn sweep_speedup_bound(phases: &[Vec<usize>], threads: usize) -> f64 {
    let total: usize = phases.iter().flatten().sum();
    let mut span = 0;
    let mut load = vec![0usize; threads.max(1)];
    for groups in phases {
        load.fill(0);
        for &rows in groups {
            *load.iter_mut().min().expect("one thread at least") += rows;
        }
        span += load.iter().max().copied().unwrap_or(0);
    }
    if span == 0 {
        1.0
    } else {
        total as f64 / span as f64
    }
}

/// Median of a non-empty list.
fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let k = v.len();
    if k % 2 == 1 {
        v[k / 2]
    } else {
        0.5 * (v[k / 2 - 1] + v[k / 2])
    }
}

/// Times `steps` CD steps with `params` from `state` (after 10 unmeasured ones),
/// `repeats` times from the same start, and a full sweep (see the module docs).
pub fn cd_figures(
    state: &State,
    effects: &Effects,
    params: CdParams,
    threads: usize,
    steps: usize,
    repeats: usize,
) -> CdFigures {
    let pool = pool(threads);
    pool.install(|| {
        let (mut w, mut cs) = state.clone();
        let (mut s, mut det) = (CdSolver::new(params), Detector::new());
        for _ in 0..10 {
            s.step(&mut w, &mut cs, &mut det, effects);
        }
        let start = (w, cs);
        let (mut times, mut sweeps, mut capped, mut points) = (Vec::new(), 0u64, 0usize, 0usize);
        for r in 0..repeats.max(1) {
            let (mut w, mut cs) = start.clone();
            let (mut s, mut det) = (CdSolver::new(params), Detector::new());
            let t = Instant::now();
            for _ in 0..steps {
                let rep = s.step(&mut w, &mut cs, &mut det, effects);
                if r == 0 {
                    sweeps += rep.iterations as u64;
                    capped += !rep.converged as usize;
                    points += rep.contacts;
                }
            }
            times.push(t.elapsed().as_secs_f64() * 1e3 / steps as f64);
        }
        // One full sweep: from the last state, `solve` with a zero tolerance and full
        // sweeps only, a fixed number of sweeps, so that the threads work as in a step.
        let (mut w, mut cs) = start.clone();
        let mut s = CdSolver::new(params);
        let mut det = Detector::new();
        s.step(&mut w, &mut cs, &mut det, effects);
        det.detect(&w, s.params.alert, &mut cs);
        s.prepare(&w, &cs, effects);
        s.params.tolerance = 0.0;
        s.params.partial_sweeps = false;
        let rows = s.rows().max(1);
        let phase_rows = s.phase_rows();
        // About 20 million point-sweeps per repeat.
        let k = (2e7 / rows as f64).clamp(5.0, 2000.0) as u32;
        s.params.max_iterations = k;
        let sweep_ns: Vec<f64> = (0..repeats.max(1))
            .map(|_| {
                let t = Instant::now();
                std::hint::black_box(s.solve());
                t.elapsed().as_secs_f64() * 1e9 / (k as f64 * rows as f64)
            })
            .collect();
        CdFigures {
            threads,
            contact_points: points as f64 / steps as f64,
            sweeps_per_step: sweeps as f64 / steps as f64,
            cap_share: capped as f64 / steps as f64,
            ms_per_step: median(times),
            ns_per_contact_sweep: median(sweep_ns),
            steps,
            relaxation: params.relaxation,
            nncg: params.nncg,
            sweep_speedup_bound: MODEL_THREADS
                .iter()
                .map(|&threads| SpeedupBound {
                    threads,
                    speedup: sweep_speedup_bound(&phase_rows, threads),
                })
                .collect(),
            phase_rows,
        }
    })
}

/// What an MD step costs on a state.
#[derive(Clone, Debug, Serialize)]
pub struct MdFigures {
    /// Threads of the pool.
    pub threads: usize,
    /// Contact points after the loading steps.
    pub contact_points: usize,
    /// Wall nanoseconds per particle-step (median over repeats).
    pub ns_per_particle_step: f64,
    /// Wall milliseconds per step (median over repeats).
    pub ms_per_step: f64,
    /// The MD time step as a fraction of the contact time, and kn/p0.
    pub time_step_fraction: f64,
    /// kn / p0.
    pub stiffness_ratio: f64,
    /// Steps measured (per repeat).
    pub steps: usize,
}

/// Times MD on `state` with friction μ = [`FRICTION`] at `params`: 2 000 steps that
/// load the tangential springs, then `repeats` blocks of `steps`.
pub fn md_figures(
    state: &State,
    params: MdParams,
    threads: usize,
    steps: usize,
    repeats: usize,
) -> Result<MdFigures, BenchError> {
    let pool = pool(threads);
    pool.install(|| {
        let (mut w, mut cs) = state.clone();
        let mut s = MdSolver::new(params, &w, 1.0).map_err(|e| BenchError::Md(e.to_string()))?;
        let mut det = Detector::new();
        let effects = frictional();
        for _ in 0..2000 {
            s.step(&mut w, &mut cs, &mut det, &effects);
        }
        let n = w.bodies.len();
        let times: Vec<f64> = (0..repeats.max(1))
            .map(|_| {
                let t = Instant::now();
                for _ in 0..steps {
                    std::hint::black_box(s.step(&mut w, &mut cs, &mut det, &effects));
                }
                t.elapsed().as_secs_f64() / steps as f64
            })
            .collect();
        let per_step = median(times);
        Ok(MdFigures {
            threads,
            contact_points: cs.len(),
            ns_per_particle_step: per_step * 1e9 / n as f64,
            ms_per_step: per_step * 1e3,
            time_step_fraction: params.time_step_fraction,
            stiffness_ratio: params.stiffness_ratio,
            steps,
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn states_are_cached_and_read_back_equal() {
        let dir = std::env::temp_dir().join(format!("grains-bench-test-{}", std::process::id()));
        let mut lines = Vec::new();
        let a = standard_states(Family::Disk, 0.0, 30, &dir, &mut |l| lines.push(l)).unwrap();
        let built = lines.len();
        assert!(
            lines[built - 1].starts_with("compacted 30 disk"),
            "{lines:?}"
        );
        let b = standard_states(Family::Disk, 0.0, 30, &dir, &mut |l| lines.push(l)).unwrap();
        assert_eq!(lines.len(), built, "read from the cache the second time");
        for (x, y) in a.iter().zip(&b) {
            assert_eq!(x.0.bodies.position, y.0.bodies.position);
            assert_eq!(x.1.len(), y.1.len());
        }
        // The shear state's top wall moves down; the others are at rest.
        assert!(matches!(b[2].0.walls[Side::Top as usize].drive, Drive::Velocity(v) if v < 0.0));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn the_speedup_bound_counts_the_phases_one_after_the_other() {
        // Two domains of 10 rows and an interface of 1: 21 rows, 11 on the longer path.
        let two = [vec![10, 10], vec![1]];
        assert_eq!(sweep_speedup_bound(&two, 1), 1.0);
        assert!((sweep_speedup_bound(&two, 2) - 21.0 / 11.0).abs() < 1e-12);
        assert_eq!(sweep_speedup_bound(&two, 8), sweep_speedup_bound(&two, 2));
        // Eight domains on three threads: three rounds of claims, 3 + 3 + 2.
        let eight = [vec![5; 8], vec![1; 4], vec![1; 2], vec![1]];
        let span = 15.0 + 2.0 + 1.0 + 1.0;
        assert!((sweep_speedup_bound(&eight, 3) - 47.0 / span).abs() < 1e-12);
        assert_eq!(sweep_speedup_bound(&[], 4), 1.0);
    }

    #[test]
    fn the_figures_count_what_the_steps_did() {
        let dir = std::env::temp_dir().join(format!("grains-bench-fig-{}", std::process::id()));
        let s = standard_states(Family::Disk, 0.0, 40, &dir, &mut |_| {}).unwrap();
        let f = cd_figures(&s[1], &frictional(), cd_params(), 1, 5, 2);
        assert!(f.contact_points > 40.0, "a compacted packing has contacts");
        assert!(f.sweeps_per_step >= 1.0 && f.ms_per_step > 0.0 && f.ns_per_contact_sweep > 0.0);
        assert!((0.0..=1.0).contains(&f.cap_share));
        let m = md_figures(&s[0], MdParams::default(), 1, 5, 2).unwrap();
        assert!(m.ns_per_particle_step > 0.0 && m.contact_points > 0);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
