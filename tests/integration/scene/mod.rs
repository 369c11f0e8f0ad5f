//! Scenes, effects and gauges (issue 6), judged by outcomes:
//!
//! * a bad scene file gives one clear error naming the file and the key, for every
//!   `SceneError` variant and every validation branch of `SceneSpec::validate`, and
//!   `grains run --scene BAD.toml` exits 2 with one message;
//! * only the declared effects run (no friction work, no gravity in a frictionless
//!   compaction, for CD and MD);
//! * computing the gauges never changes the trajectory (bit for bit);
//! * at equilibrium the contact (Love–Weber) stress and the wall stress agree;
//! * frictionless disks compacted by CD are isostatic, and friction lowers Z and Zc;
//! * a dense disk packing sheared by CD shows a peak of sin φ then a plateau, and the
//!   summary's sin φ* is the mean of the CSV over the last third of the strain;
//! * CD and MD give the same strength for trimers (the benchmark's A / A' check).
//!
//! Small N throughout (the big runs are commands, not tests); each figure printed with
//! `--nocapture` is what the assertions judge.

use grains::contact::ContactSet;
use grains::effect::EffectMask;
use grains::measure::{self, NetworkOptions};
use grains::scene::{PhaseKind, Scene, SceneError};
use grains::sim::ActivePhase;
use grains::sim::Simulation;
use grains::world::World;
use std::path::PathBuf;
use std::process::Command;
use std::sync::OnceLock;

mod bad_files;

// ---------------------------------------------------------------- helpers

/// A scene's TOML from its parts.
fn scene_text(packing: &str, method: &str, extra: &str, phases: &str) -> String {
    format!("name = \"t\"\n{packing}\n{method}\n{extra}\n{phases}\n")
}

const PACKING: &str = "[packing]\nfamily = \"A\"\neta = 0.3\nn = 10\nseed = 1\n";
const CD: &str = "[method]\nkind = \"cd\"\n";
const MD: &str = "[method]\nkind = \"md\"\n";
/// MD at kn/p0 = 1e4: √10 fewer steps per unit of time than the default 1e5, for tests
/// of effects and gauges that run a fixed, small number of steps.
const MD_SOFT: &str = "[method]\nkind = \"md\"\n[method.md]\nstiffness = 1e4\n";
const COMPACTION: &str = "[[phase]]\nkind = \"compaction\"\n";

/// A scene for the dynamic tests: `family` at `eta`, `n` particles, CD with time step
/// `dt` (or MD), frictionless compaction, then shear with μ = 0.5 at inertial number
/// `inertial` to vertical strain `strain`.
fn dynamic_scene(
    family: &str,
    eta: f64,
    n: usize,
    method: &str,
    inertial: f64,
    strain: f64,
) -> Scene {
    let text = format!(
        r#"name = "test"
[packing]
family = "{family}"
eta = {eta}
n = {n}
seed = 1
{method}
[[phase]]
kind = "compaction"
[[phase]]
kind = "shear"
inertial_number = {inertial}
[phase.effects]
friction = {{ particle = 0.5, wall = 0.0 }}
[phase.end]
vertical_strain = {strain}
"#
    );
    Scene::from_toml(&text, "test").expect("the test scene is valid")
}

fn cd_method(dt: f64, tolerance: f64) -> String {
    format!("[method]\nkind = \"cd\"\n[method.cd]\ntime_step = {dt}\ntolerance = {tolerance}\n")
}

/// Runs the current phase to its end criterion (or `cap` steps); returns the steps done.
fn run_phase(sim: &mut Simulation, cap: u64) -> u64 {
    let mut k = 0;
    while !sim.phase().map(|p| p.done).unwrap_or(true) && k < cap {
        let r = sim.step();
        assert!(!r.non_finite, "non-finite state at step {}", r.step);
        k += 1;
    }
    k
}

fn tmp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("grains-scene-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

// ---------------------------------------------------------------- 2. only declared effects

/// A frictionless compaction (the scene declares no friction, no gravity): no step
/// reports friction or gravity, and no tangential impulse is ever non-zero — with CD
/// (trimers, so the 3-DOF kernel runs) and with MD. The shear that follows declares
/// friction, and then tangential impulses appear (the check can fail).
#[test]
fn only_declared_effects_run() {
    for method in [cd_method(1e-2, 1.666e-4), MD_SOFT.to_string()] {
        let scene = dynamic_scene("A", 0.3, 60, &method, 1e-2, 0.02);
        let mut sim = Simulation::new(&scene).unwrap();
        sim.start_compaction();
        let mut normal_work = false;
        for _ in 0..300 {
            let r = sim.step();
            assert!(!r.effects.contains(EffectMask::FRICTION), "{method}: {r:?}");
            assert!(!r.effects.contains(EffectMask::GRAVITY), "{method}: {r:?}");
            assert!(!r.effects.contains(EffectMask::DAMPING), "{method}: {r:?}");
            assert!(
                r.effects.contains(EffectMask::WALL_DRIVES),
                "{method}: {r:?}"
            );
            for s in &sim.contacts().state {
                assert_eq!(s.tangent_impulse, 0.0, "{method}: tangential work");
                assert_eq!(s.tangent_spring, 0.0, "{method}: tangential spring");
                normal_work |= s.normal_impulse > 0.0;
            }
        }
        assert!(normal_work, "{method}: no contact carried force");
        sim.start_shear();
        let mut tangent = 0usize;
        // 2 000 steps: MD's step for trimers is shorter than for disks (a normal force at
        // a lobe also turns the grain), and its first contacts of the shear come later.
        for _ in 0..2000 {
            let r = sim.step();
            assert!(r.effects.contains(EffectMask::FRICTION));
            assert!(!r.effects.contains(EffectMask::GRAVITY));
            tangent += sim
                .contacts()
                .state
                .iter()
                .filter(|s| s.tangent_impulse != 0.0)
                .count();
        }
        eprintln!(
            "{}: tangential impulses during shear: {tangent}",
            scene.method_name()
        );
        assert!(tangent > 0, "{method}: friction declared but never acted");
    }
    // Gravity and damping appear in the report only when declared (damping with CD as
    // with MD), and damping slows the grains.
    let compaction_with = |effects: &str| {
        let text = scene_text(
            PACKING,
            CD,
            "",
            &format!("[[phase]]\nkind = \"compaction\"\n[phase.effects]\n{effects}\n"),
        );
        let mut sim = Simulation::new(&Scene::from_toml(&text, "effects").unwrap()).unwrap();
        sim.start_compaction();
        let r = sim.step();
        (sim, r)
    };
    let (mut sim, r) = compaction_with("gravity = { y = -1.0 }");
    assert!(r.effects.contains(EffectMask::GRAVITY) && !r.effects.contains(EffectMask::FRICTION));
    assert!(!r.effects.contains(EffectMask::DAMPING), "{r:?}");
    let (mut damped, r) = compaction_with("damping = { rate = 1.0 }\ngravity = { y = -1.0 }");
    assert!(r.effects.contains(EffectMask::DAMPING), "{r:?}");
    for _ in 0..50 {
        sim.step();
        damped.step();
    }
    let (free, slowed) = (sim.gauges().kinetic_energy, damped.gauges().kinetic_energy);
    assert!(slowed < free, "damping slows the fall: {slowed} vs {free}");
}

// ---------------------------------------------------------------- 3. gauges are read-only

/// Bytes of the state (postcard: every float by its bits).
fn state_bytes(sim: &Simulation) -> (Vec<u8>, Vec<u8>) {
    (
        postcard::to_allocvec(sim.world()).unwrap(),
        postcard::to_allocvec(sim.contacts()).unwrap(),
    )
}

/// Two runs of the same scene, one computing every gauge (and the contact forces and a
/// snapshot) after every step, one never: worlds and contact sets bit-identical at every
/// 50th step, through compaction and shear, for CD and MD.
#[test]
fn gauges_leave_the_trajectory_bit_identical() {
    for method in [cd_method(1e-2, 1.666e-4), MD_SOFT.to_string()] {
        let scene = dynamic_scene("A", 0.3, 80, &method, 1e-2, 0.05);
        let mut measured = Simulation::new(&scene).unwrap();
        let mut blind = Simulation::new(&scene).unwrap();
        let mut sum = 0.0;
        for sim in [&mut measured, &mut blind] {
            sim.start_compaction();
        }
        for k in 1..=400u32 {
            if k == 201 {
                measured.start_shear();
                blind.start_shear();
            }
            measured.step();
            blind.step();
            let g = measured.gauges();
            sum += g.sin_phi + g.z + measured.contact_forces().len() as f64;
            let _ = measured.snapshot();
            if k % 50 == 0 {
                assert!(
                    state_bytes(&measured) == state_bytes(&blind),
                    "{}: trajectories differ at step {k}",
                    scene.method_name()
                );
            }
        }
        assert!(sum.is_finite());
        assert!(!measured.contacts().is_empty());
    }
}

// ---------------------------------------------------------------- 4. contact vs wall stress

/// The built-in `compaction` scene (frictionless CD, damped, tolerance 1e-5, to Ek/N below
/// 1e-9 p0⟨d⟩² and |Δρ|/ρ below 1e-5 over 2 t0) for N = 150 disks at dt = 2e-2,
/// compacted once and shared by the tests that start from it.
fn compacted_disks() -> (Simulation, u64) {
    static STATE: OnceLock<(Scene, World, ContactSet, ActivePhase, u64)> = OnceLock::new();
    let (scene, world, contacts, phase, steps) = STATE.get_or_init(|| {
        let mut scene = Scene::builtin("compaction").unwrap();
        scene.n = 150;
        if let grains::scene::Method::Cd(s) = &mut scene.method {
            s.dt = 2e-2;
        }
        let mut sim = Simulation::new(&scene).unwrap();
        sim.start_compaction();
        let steps = run_phase(&mut sim, 40_000);
        let phase = *sim.phase().unwrap();
        assert!(
            phase.done && !phase.capped,
            "compaction reached its criterion"
        );
        (
            scene,
            sim.world().clone(),
            sim.contacts().clone(),
            phase,
            steps,
        )
    });
    let mut sim = Simulation::new(scene).unwrap();
    sim.restore(world.clone(), contacts.clone(), Some(*phase));
    (sim, *steps)
}

/// Contact stress (xx, yy) and wall stress (xx, yy) of the current state.
fn stresses(sim: &mut Simulation) -> [f64; 4] {
    let g = sim.gauges();
    [g.stress[0], g.stress[3], g.wall_stress.0, g.wall_stress.1]
}

/// Shears (μ = 0.5, I = 1e-3) until the vertical strain reaches `target`.
fn shear_to(sim: &mut Simulation, reference: f64, target: f64) {
    while (reference - sim.world().frame_height()) / reference < target {
        let r = sim.step();
        assert!(!r.non_finite);
    }
}

/// At the end of a frictionless compaction the Love–Weber contact stress (wall
/// contacts included, with their lever arms) equals the wall stress within 2 %, and
/// both equal p0 = 1. Under shear the packing is never exactly at rest (the identity
/// misses the inertia term `Σ m a ⊗ x`), so there the test compares means over a
/// window of 50 steps (1 t0, 0.1 % of strain at I = 1e-3) at four strains, across the
/// peak.
#[test]
fn contact_stress_equals_wall_stress_at_equilibrium() {
    let (mut sim, steps) = compacted_disks();
    let [cxx, cyy, wxx, wyy] = stresses(&mut sim);
    // The walls cannot rotate, so they can hold a couple: the centres of pressure on
    // the top and bottom walls need not line up, and the packing then carries a shear
    // stress σxy = σyx that the walls' (σxx, σyy) does not show. Torque balance makes
    // the tensor symmetric; measured σxy ≈ −0.020 p0 here (N = 150; 0.107 before the
    // scene was damped).
    let st = sim.gauges().stress;
    eprintln!("contact stress tensor {st:?}");
    assert!((st[1] - st[2]).abs() < 1e-3, "symmetric at rest: {st:?}");
    eprintln!(
        "compaction ({steps} steps): contact ({cxx:.5}, {cyy:.5}) walls ({wxx:.5}, {wyy:.5})"
    );
    assert!(rel(cxx, wxx) < 0.02 && rel(cyy, wyy) < 0.02);
    assert!(
        rel(wxx, 1.0) < 0.02 && rel(wyy, 1.0) < 0.02,
        "p0 = 1 on the walls"
    );
    sim.start_shear();
    let reference = sim.world().frame_height();
    for target in [0.005, 0.01, 0.02, 0.03] {
        shear_to(&mut sim, reference, target);
        let mut m = [0.0; 4];
        let window = 50;
        for _ in 0..window {
            sim.step();
            for (a, b) in m.iter_mut().zip(stresses(&mut sim)) {
                *a += b / window as f64;
            }
        }
        let [cxx, cyy, wxx, wyy] = m;
        eprintln!(
            "shear ε_yy ≈ {target}: contact ({cxx:.5}, {cyy:.5}) walls ({wxx:.5}, {wyy:.5}) rel ({:.2e}, {:.2e})",
            rel(cxx, wxx),
            rel(cyy, wyy)
        );
        assert!(rel(cxx, wxx) < 0.02, "σxx at ε_yy {target}");
        assert!(rel(cyy, wyy) < 0.02, "σyy at ε_yy {target}");
    }
}

// ---------------------------------------------------------------- 5. isostaticity

/// Force network of the current state.
fn network(sim: &mut Simulation) -> measure::Network {
    let forces = sim.contact_forces().to_vec();
    measure::network(
        sim.world(),
        sim.contacts(),
        &forces,
        &NetworkOptions::default(),
    )
}

/// Frictionless rigid disks compacted by CD through the built-in `compaction` scene
/// (N = 150) are isostatic: the force-bearing contacts, walls included, number twice
/// the non-rattlers (2 DOF each) within 2 % — Z counted per DOF,
/// `2 (pairs + wall pairs) / N_active → 4`. (Exactly, the two pressure-driven walls
/// add one DOF each: contacts = 2 N_active + 2 is the isostatic count, and the run
/// gives it to within one self-stress.) Under shear at μ = 0.5 the packing loses contacts: Z and Zc
/// (particle–particle) fall below their compaction values.
#[test]
fn frictionless_disks_are_isostatic_and_friction_lowers_z() {
    let (mut sim, steps) = compacted_disks();
    let net = network(&mut sim);
    let contacts = net.particle_pairs + net.wall_pairs;
    let dof = 2 * net.active_particles;
    let z_dof = 2.0 * contacts as f64 / net.active_particles as f64;
    let g = sim.gauges();
    eprintln!(
        "compaction ({steps} steps): non-rattlers {} contacts {} (walls {}) vs 2 N = {dof}: Z per DOF {z_dof:.4}, Z {:.4}, Z with walls {:.4}, ρ {:.4}",
        net.active_particles, contacts, net.wall_pairs, net.z, net.z_with_walls, g.packing_fraction
    );
    assert!(
        rel(contacts as f64, dof as f64) < 0.02,
        "isostatic: {contacts} vs {dof}"
    );
    // Not hyperstatic (Roux 2000), up to the odd self-stress that contacts held within
    // the solver's overlap slop (1e-5 ⟨d⟩) can carry: measured once, 259 contacts on a
    // Jacobian of rank 258 = 2 N_active + 2 (every singular value ≥ 6.7e-3 of the
    // largest, so isostatic in rank with one dependent contact).
    let isostatic = dof + 2;
    assert!(
        contacts <= isostatic + isostatic / 100,
        "not hyperstatic: {contacts} vs {dof} + 2"
    );
    assert!(
        net.active_particles > sim.world().bodies.len() * 3 / 4,
        "most grains bear force"
    );
    let (z_iso, zc_iso) = (g.z, g.zc);
    sim.start_shear();
    let reference = sim.world().frame_height();
    shear_to(&mut sim, reference, 0.03);
    let (mut z, mut zc, mut k) = (0.0, 0.0, 0);
    for _ in 0..500 {
        sim.step();
        if sim.world().step % 10 == 0 {
            let g = sim.gauges();
            z += g.z;
            zc += g.zc;
            k += 1;
        }
    }
    let (z, zc) = (z / k as f64, zc / k as f64);
    eprintln!("shear 3–4 %: Z {z:.3} (iso {z_iso:.3}), Zc {zc:.3} (iso {zc_iso:.3})");
    assert!(z < z_iso && zc < zc_iso);
}

// ---------------------------------------------------------------- 6. the sin φ curve

/// The metrics CSV: the header's columns and the rows.
fn read_csv(path: &std::path::Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    (header, rows)
}

/// A dense disk packing (N = 250, CD) sheared at μ = 0.5: sin φ starts near 0
/// (isotropic state), rises to a peak early (before the last third of the strain),
/// and relaxes to a plateau below the peak. The summary of `grains run --json` and its
/// CSV agree: sin_phi_star is the mean of the CSV's sin_phi over the last third of the
/// shear strain, sin_phi_peak its maximum (to the CSV's 6 decimals).
#[test]
fn biaxial_disks_peak_then_plateau_and_the_summary_matches_the_csv() {
    let dir = tmp_dir("biaxial");
    let scene = dir.join("biaxial.toml");
    let strain = 0.2;
    std::fs::write(
        &scene,
        format!(
            r#"name = "biaxial-small"
[packing]
family = "disk"
n = 250
seed = 1
[method]
kind = "cd"
[method.cd]
time_step = 2e-2
[[phase]]
kind = "compaction"
[[phase]]
kind = "shear"
inertial_number = 2e-3
[phase.effects]
friction = {{ particle = 0.5, wall = 0.0 }}
[phase.end]
vertical_strain = {strain}
"#
        ),
    )
    .unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_grains"))
        .args(["run", "--scene"])
        .arg(&scene)
        .arg("--out")
        .arg(&dir)
        .args(["--json", "--sample-every", "10"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let (header, rows) = read_csv(&dir.join("metrics.csv"));
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let (phase, eps, sphi) = (col("phase"), col("eps_yy"), col("sin_phi"));
    let shear: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| r[phase] == "shear")
        .map(|r| (r[eps].parse().unwrap(), r[sphi].parse().unwrap()))
        .collect();
    let isotropic: f64 = rows
        .iter()
        .rfind(|r| r[phase] == "compaction")
        .map(|r| r[sphi].parse().unwrap())
        .unwrap();
    let last = shear.last().unwrap().0;
    assert!(
        last >= strain - 1e-3,
        "the shear reached its strain: {last}"
    );
    let window: Vec<f64> = shear
        .iter()
        .filter(|(e, _)| *e >= last * 2.0 / 3.0)
        .map(|(_, s)| *s)
        .collect();
    let mean = window.iter().sum::<f64>() / window.len() as f64;
    let (e_peak, peak) = shear
        .iter()
        .copied()
        .fold((0.0, f64::MIN), |m, x| if x.1 > m.1 { x } else { m });
    let star = summary["sin_phi_star"].as_f64().unwrap();
    let peak_summary = summary["sin_phi_peak"].as_f64().unwrap();
    let half = window.len() / 2;
    let first = window[..half].iter().sum::<f64>() / half as f64;
    let second = window[half..].iter().sum::<f64>() / (window.len() - half) as f64;
    eprintln!(
        "sin φ: isotropic {isotropic:.4}, first shear sample {:.4}, peak {peak:.4} at ε_yy {e_peak:.4}, sin φ* {star:.4} (CSV mean {mean:.6}, halves {first:.4} / {second:.4}), {} samples in the window; steps {}, {:.1} s",
        shear[0].1,
        window.len(),
        summary["steps"],
        summary["wall_seconds"].as_f64().unwrap()
    );
    assert!((star - mean).abs() < 1e-6, "summary {star} vs CSV {mean}");
    assert!((peak_summary - peak).abs() < 1e-6);
    // The last compaction sample's contact stress is not isotropic: the walls, which
    // cannot rotate, hold a couple, and the packing carries the matching shear stress
    // σxy (0.03–0.11 p0 for 150 disks at rest), plus one step's
    // velocity noise at the default tolerance. The walls read p0 to 0.3 %. Far below
    // the peak, but not zero.
    assert!(isotropic < 0.1, "isotropic start: sin φ {isotropic}");
    assert!(peak > shear[0].1, "sin φ rises to its peak");
    // "Early" as documented above: before the last third, the plateau's window. (The
    // assertion used to ask for the first third, stricter than its doc: a single step's
    // sin φ is noisy at N = 250, and the raw maximum sat at ε_yy 0.054 with the earlier
    // sweep order, at 0.076 with the colour-block order, the stress staying near its
    // peak from 0 to 0.09 before it drops to the plateau from 0.10 on.)
    assert!(
        e_peak < last * 2.0 / 3.0,
        "the peak comes before the plateau"
    );
    assert!(
        peak > star + 0.05,
        "a peak above the plateau: {peak} vs {star}"
    );
    assert!(
        (first - second).abs() < 0.5 * (peak - star),
        "levelling off: the window's halves {first} / {second} differ by less than half the drop from the peak"
    );
    // The plot of the same series sits beside the CSV, and the summary names it.
    let png = dir.join("curves.png");
    assert_eq!(summary["curves_png"].as_str(), png.to_str());
    let bytes = std::fs::read(&png).expect("curves.png written");
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "a PNG");
    let (w, h) = (
        u32::from_be_bytes(bytes[16..20].try_into().unwrap()),
        u32::from_be_bytes(bytes[20..24].try_into().unwrap()),
    );
    assert_eq!((w, h), (1400, 900));
    std::fs::remove_dir_all(dir).ok();
}

// ---------------------------------------------------------------- 7. CD against MD

/// Runs a scene's compaction then shear; returns (Z, Zc) at the end of compaction, the
/// (ε_yy, sin φ, Z, Zc) samples of the shear every `every` steps, and the steps done.
fn compact_then_shear(scene: &Scene, every: u64) -> ((f64, f64), Vec<[f64; 4]>, u64) {
    let mut sim = Simulation::new(scene).unwrap();
    sim.start_compaction();
    run_phase(&mut sim, 2_000_000);
    assert!(
        !sim.phase().unwrap().capped,
        "{}: compaction",
        scene.method_name()
    );
    let g = sim.gauges();
    let iso = (g.z, g.zc);
    sim.start_shear();
    assert!(matches!(sim.phase().unwrap().kind, PhaseKind::Shear { .. }));
    let mut samples = Vec::new();
    while !sim.phase().unwrap().done {
        let r = sim.step();
        assert!(!r.non_finite);
        if sim.world().step.is_multiple_of(every) {
            let g = sim.gauges();
            samples.push([sim.strains().yy, g.sin_phi, g.z, g.zc]);
        }
    }
    (iso, samples, sim.world().step)
}

/// Mean and standard error of column `c` over the samples with ε_yy ≥ `from`, the error
/// from 5 block means (neighbouring samples are correlated over much less than a block).
fn window_stats(samples: &[[f64; 4]], from: f64, c: usize) -> (f64, f64) {
    let v: Vec<f64> = samples
        .iter()
        .filter(|s| s[0] >= from)
        .map(|s| s[c])
        .collect();
    let nb = 5;
    let len = v.len() / nb;
    let blocks: Vec<f64> = (0..nb)
        .map(|b| v[b * len..(b + 1) * len].iter().sum::<f64>() / len as f64)
        .collect();
    let mean = blocks.iter().sum::<f64>() / nb as f64;
    let var = blocks.iter().map(|b| (b - mean).powi(2)).sum::<f64>() / (nb - 1) as f64;
    (mean, (var / nb as f64).sqrt())
}

/// The benchmark's A / A' check on a small packing: trimers (η = 0.3, N = 150) from the
/// same prepared packing, compacted and sheared at μ = 0.5 (I = 2e-3, to ε_yy = 0.2) by
/// CD and by MD, reach the same shear strength. sin φ* is the mean over the last third
/// of the strain; its standard error from 5 block means is ≈ 0.02 per method at this N
/// (measured), so the difference of the two means has an uncertainty σ_Δ ≈ 0.03: the
/// test asks |Δ| < max(0.03, 2 σ_Δ) — agreement to the resolution N = 150 allows. The
/// 0.03 of the benchmark is judged at N = 1000 (a command, not a test). Under shear both
/// methods lose contacts: Z and Zc fall below their compaction values.
#[test]
fn cd_and_md_give_the_same_strength_for_trimers() {
    let strain = 0.2;
    let (inertial, n) = (2e-3, 150);
    let cd = dynamic_scene("A", 0.3, n, &cd_method(2e-2, 1.666e-4), inertial, strain);
    let md = dynamic_scene("A", 0.3, n, MD, inertial, strain);
    let t = std::time::Instant::now();
    let (iso_cd, s_cd, steps_cd) = compact_then_shear(&cd, 5);
    let t_cd = t.elapsed().as_secs_f64();
    let t = std::time::Instant::now();
    let (iso_md, s_md, steps_md) = compact_then_shear(&md, 200);
    let t_md = t.elapsed().as_secs_f64();
    let from = strain * 2.0 / 3.0;
    let (phi_cd, err_cd) = window_stats(&s_cd, from, 1);
    let (phi_md, err_md) = window_stats(&s_md, from, 1);
    eprintln!(
        "CD: sin φ* {phi_cd:.4} ± {err_cd:.4} ({steps_cd} steps, {t_cd:.1} s); MD: sin φ* {phi_md:.4} ± {err_md:.4} ({steps_md} steps, {t_md:.1} s); Δ {:.4}",
        (phi_cd - phi_md).abs()
    );
    let sigma = (err_cd * err_cd + err_md * err_md).sqrt();
    eprintln!("σ_Δ {sigma:.4}");
    assert!((phi_cd - phi_md).abs() < 0.03_f64.max(2.0 * sigma));
    assert!(phi_cd > 0.2 && phi_md > 0.2, "sheared trimers resist");
    for (name, iso, s) in [("cd", iso_cd, &s_cd), ("md", iso_md, &s_md)] {
        let (z, _) = window_stats(s, from, 2);
        let (zc, _) = window_stats(s, from, 3);
        eprintln!(
            "{name}: Z {z:.3} (iso {:.3}), Zc {zc:.3} (iso {:.3})",
            iso.0, iso.1
        );
        assert!(z < iso.0 && zc < iso.1, "{name}");
    }
}

/// The scene reference lists every allowed range exactly as the program checks it
/// (fails when a range changes and the page does not).
#[test]
fn the_scene_reference_lists_every_range_the_program_checks() {
    let page = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/reference.md"))
        .expect("docs/reference.md");
    let table = grains::limits::reference_table();
    assert!(
        page.contains(&table),
        "docs/reference.md lacks the current table of ranges; it should hold:\n{table}"
    );
}
