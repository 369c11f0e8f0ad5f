//! Sessions: round trip, verification with a deterministic test double, corrupt and
//! hand-edited files, a fuzz run of the reader, and a recorder killed mid-run.

use grains::contact::{ContactPoint, ContactSet, point_key};
use grains::math::{Real, Vec2};
use grains::measure::{Gauges, Strains};
use grains::packing::Packing;
use grains::scene::Scene;
use grains::session::log::{self, Record};
use grains::session::{
    GAUGES_FILE, LOG_FILE, LogProblem, MANIFEST_FILE, Manifest, Recorder, Replayable, SessionError,
    SessionReader, branch, replay, resume_from, state_hash, verify,
};
use grains::shape::{Family, Shape};
use grains::sim::{Action, ActivePhase};
use grains::solver::Knob;
use grains::world::World;
use rand::{Rng, RngCore, SeedableRng};
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};

mod bad_files;

// ------------------------------------------------------------------ the test double

/// A deterministic stand-in for the simulation: a small world of disks moved by a
/// simple rule that uses floats, the world's RNG and the contact set's persistent
/// state, with settings (gain, time step) that only actions change — like the
/// method and knobs of the real simulation, they are not part of the state.
#[derive(Clone, Debug)]
struct Toy {
    world: World,
    contacts: ContactSet,
    phase: Option<ActivePhase>,
    scene_phase: grains::scene::Phase,
    gain: Real,
    dt: Real,
    /// If set, nudges one coordinate by one ulp at this step: a "bug" verify must find.
    tamper_at: Option<u64>,
}

impl Toy {
    fn new(scene: &Scene) -> Toy {
        let n = 8;
        let mut shapes = Vec::new();
        let mut centres = Vec::new();
        for i in 0..n {
            let r = 0.5 + 0.05 * i as Real;
            shapes.push(Shape::new(Family::Disk, 0.0, r).unwrap());
            centres.push(Vec2::new(
                0.7 + 1.1 * (i % 4) as Real,
                0.7 + 1.2 * (i / 4) as Real,
            ));
        }
        let p = Packing {
            shapes,
            centres,
            angles: vec![0.25; n],
            width: 5.0,
            height: 3.0,
        };
        Toy {
            world: grains::sim::world_of(&p, 1.0, scene.seed),
            contacts: ContactSet::default(),
            phase: None,
            scene_phase: scene.phases[0],
            gain: 1.0,
            dt: 0.01,
            tamper_at: None,
        }
    }
}

impl Replayable for Toy {
    fn apply(&mut self, a: &Action) -> Result<(), String> {
        match *a {
            Action::SetEta(x) if x < 0.0 => return Err(format!("η = {x} < 0")),
            Action::SetEta(x) => self.gain = x,
            Action::SetKnob(Knob::TimeStep, v) => self.dt = v,
            Action::Compact => {
                self.phase = Some(ActivePhase {
                    kind: self.scene_phase.kind,
                    effects: self.scene_phase.effects,
                    end: self.scene_phase.end,
                    start_step: self.world.step,
                    reference: (self.world.frame_width(), self.world.frame_height()),
                    last_rho: 0.0,
                    last_check: self.world.time,
                    done: false,
                    capped: false,
                    start_time: self.world.time,
                })
            }
            _ => {}
        }
        Ok(())
    }

    fn step(&mut self) {
        let w = &mut self.world;
        let b = &mut w.bodies;
        let dt = self.dt;
        for i in 0..b.len() {
            let u: Real = w.rng.random::<Real>() - 0.5;
            b.velocity[i].x += self.gain * u * dt;
            b.velocity[i].y -= 0.5 * dt;
            b.spin[i] += 0.1 * u;
            let r = b.shape[i].circumradius();
            let next = b.position[i] + b.velocity[i] * dt;
            if next.y < r || next.y > 3.0 - r {
                b.velocity[i].y *= -0.8;
            }
            if next.x < r || next.x > 5.0 - r {
                b.velocity[i].x *= -0.8;
            }
            b.position[i] += b.velocity[i] * dt;
            b.angle[i] += b.spin[i] * dt;
        }
        if self.tamper_at == Some(w.step) {
            let x = b.position[0].x;
            b.position[0].x = Real::from_bits(x.to_bits() + 1);
        }
        let mut fresh = Vec::new();
        for i in 0..b.len() {
            for j in i + 1..b.len() {
                let d = b.position[j] - b.position[i];
                let dist = d.norm();
                let gap = dist - b.shape[i].circumradius() - b.shape[j].circumradius();
                if gap < 0.2 {
                    fresh.push(ContactPoint {
                        a: i as u32,
                        b: j as u32,
                        key: point_key(i as u32, j as u32, 0, 0),
                        normal: d / dist,
                        point: b.position[i] + d * 0.5,
                        gap,
                    });
                }
            }
        }
        let mut scratch = Vec::new();
        self.contacts.update(&mut fresh, &mut scratch);
        for (s, p) in self.contacts.state.iter_mut().zip(&self.contacts.points) {
            s.normal_impulse += (0.2 - p.gap) * dt;
            s.tangent_spring = 0.5 * s.tangent_spring + p.gap * 1e-3;
        }
        w.time += dt;
        w.step += 1;
        if let Some(ph) = &mut self.phase {
            ph.last_rho = w.time.sin();
        }
    }

    fn world(&self) -> &World {
        &self.world
    }

    fn contacts(&self) -> &ContactSet {
        &self.contacts
    }

    fn phase(&self) -> Option<&ActivePhase> {
        self.phase.as_ref()
    }

    fn restore(&mut self, world: World, contacts: ContactSet, phase: Option<ActivePhase>) {
        self.world = world;
        self.contacts = contacts;
        self.phase = phase;
    }
}

// ------------------------------------------------------------------ helpers

fn scene() -> Scene {
    Scene::builtin("compaction").unwrap()
}

/// A fresh, empty temporary folder for one test.
fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("grains-session-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

struct Recorded {
    frames: Vec<(u64, u64, World, ContactSet, Option<ActivePhase>)>,
    gauge_rows: usize,
}

/// The actions of the standard run: (step, action).
fn script() -> Vec<(u64, Action)> {
    vec![
        (0, Action::Compact),
        (7, Action::SetEta(2.5)),
        (13, Action::SetKnob(Knob::TimeStep, 0.02)),
        (13, Action::SetEta(0.5)),
        (30, Action::SetKnob(Knob::TimeStep, 0.005)),
    ]
}

/// Records `steps` steps of the double, a frame every `every` steps (and at step 0),
/// the script's actions at their steps and a gauge row at each frame.
fn record(dir: &Path, steps: u64, every: u64) -> Recorded {
    let scene = scene();
    let mut sim = Toy::new(&scene);
    let mut rec = Recorder::create(dir, &Manifest::new(&scene, 1)).unwrap();
    let script = script();
    let mut out = Recorded {
        frames: Vec::new(),
        gauge_rows: 0,
    };
    loop {
        let s = sim.current_step();
        if s.is_multiple_of(every) {
            let h = rec
                .record_frame(s, &sim.world, &sim.contacts, sim.phase.as_ref())
                .unwrap();
            assert_eq!(h, sim.state_hash());
            out.frames
                .push((s, h, sim.world.clone(), sim.contacts.clone(), sim.phase));
            let g = Gauges {
                packing_fraction: 0.8 + s as Real * 1e-3,
                mobilization: s.is_multiple_of(2).then_some(0.1),
                ..Gauges::default()
            };
            rec.record_gauges(s, sim.world.time, &g, &Strains::default())
                .unwrap();
            out.gauge_rows += 1;
        }
        for (_, a) in script.iter().filter(|(at, _)| *at == s) {
            rec.record_action(s, a).unwrap();
            sim.apply(a).unwrap();
        }
        if s == steps {
            break;
        }
        sim.step();
    }
    rec.finish().unwrap();
    out
}

fn bits(w: &World, c: &ContactSet) -> Vec<u8> {
    postcard::to_stdvec(&(w, c)).unwrap()
}

// ------------------------------------------------------------------ round trip, verify

#[test]
fn round_trip_is_bit_exact() {
    let dir = temp_dir("roundtrip");
    let recorded = record(&dir, 40, 5);
    let r = SessionReader::open(&dir).unwrap();
    assert!(r.warning().is_none(), "{:?}", r.warning());
    assert_eq!(r.manifest().scene, scene());
    assert_eq!(r.manifest().program_version, env!("CARGO_PKG_VERSION"));
    assert_eq!(r.frames().len(), recorded.frames.len());
    assert_eq!(r.actions().count(), script().len());
    for (i, (step, hash, world, contacts, phase)) in recorded.frames.iter().enumerate() {
        let f = r.frame(i).unwrap();
        assert_eq!(f.step, *step);
        assert_eq!(f.state_hash, *hash);
        assert_eq!(&f.world, world);
        assert_eq!(&f.contacts, contacts);
        assert_eq!(&f.phase, phase);
        assert_eq!(
            bits(&f.world, &f.contacts),
            bits(world, contacts),
            "frame {i}"
        );
        assert_eq!(state_hash(&f.world, &f.contacts), *hash);
    }
    // Contact history was really recorded (not just empty sets).
    assert!(
        recorded
            .frames
            .iter()
            .any(|f| f.3.state.iter().any(|s| s.normal_impulse != 0.0))
    );
    let csv = std::fs::read_to_string(dir.join(GAUGES_FILE)).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 1 + recorded.gauge_rows);
    let columns = lines[0].split(',').count();
    assert!(lines.iter().all(|l| l.split(',').count() == columns));
    // Numbers round-trip exactly.
    let rho: Real = lines[2].split(',').nth(12).unwrap().parse().unwrap();
    assert_eq!(rho, 0.8 + 5.0 * 1e-3);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn verify_finds_no_divergence_with_the_same_rule() {
    let dir = temp_dir("verify-ok");
    let recorded = record(&dir, 40, 5);
    let r = SessionReader::open(&dir).unwrap();
    let report = verify(&r, &mut Toy::new(&scene())).unwrap();
    assert!(report.ok(), "{report:?}");
    assert_eq!(report.frames_checked, recorded.frames.len());
    assert_eq!(report.steps_simulated, 40);
    assert!(report.log_warning.is_none());
    assert!(report.platform_note.is_none());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn verify_reports_the_first_divergent_frame() {
    let dir = temp_dir("verify-tampered");
    record(&dir, 40, 5);
    let r = SessionReader::open(&dir).unwrap();
    let mut sim = Toy::new(&scene());
    // One ulp on one coordinate during step 22 (from 22 to 23 steps done): the first
    // frame after it is at step 25.
    sim.tamper_at = Some(22);
    let report = verify(&r, &mut sim).unwrap();
    assert_eq!(report.first_divergence, Some(25), "{report:?}");
    assert_eq!(report.frames_checked, 6); // steps 0, 5, …, 25
    let d = report.divergence.unwrap();
    assert_eq!(d.frame_index, 5);
    assert_ne!(d.expected, d.found);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn replay_visits_every_frame_and_can_stop() {
    let dir = temp_dir("replay");
    let recorded = record(&dir, 40, 5);
    let r = SessionReader::open(&dir).unwrap();
    let mut seen = Vec::new();
    let played = replay(&r, &mut Toy::new(&scene()), |sim, f| {
        seen.push((f.step, sim.state_hash()));
        if f.step == 30 {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    })
    .unwrap();
    assert_eq!((played.start_step, played.end_step), (0, 30));
    let expected: Vec<(u64, u64)> = recorded.frames[..7].iter().map(|f| (f.0, f.1)).collect();
    assert_eq!(seen, expected);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn verify_reports_an_action_the_simulation_refuses() {
    let dir = temp_dir("verify-refused");
    let scene = scene();
    let mut rec = Recorder::create(&dir, &Manifest::new(&scene, 1)).unwrap();
    let sim = Toy::new(&scene);
    rec.record_frame(0, &sim.world, &sim.contacts, None)
        .unwrap();
    rec.record_action(0, &Action::SetEta(-1.0)).unwrap();
    rec.finish().unwrap();
    let r = SessionReader::open(&dir).unwrap();
    let e = verify(&r, &mut Toy::new(&scene)).unwrap_err();
    assert!(matches!(e, SessionError::Replay { step: 0, .. }), "{e}");
    assert!(e.to_string().contains(LOG_FILE), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn recording_steps_backwards_is_refused() {
    let dir = temp_dir("backwards");
    let scene = scene();
    let mut rec = Recorder::create(&dir, &Manifest::new(&scene, 1)).unwrap();
    rec.record_action(5, &Action::Compact).unwrap();
    let e = rec.record_action(4, &Action::Compact).unwrap_err();
    assert!(matches!(
        e,
        SessionError::StepBackwards {
            step: 4,
            previous: 5,
            ..
        }
    ));
    // An existing session is never overwritten.
    let e = Recorder::create(&dir, &Manifest::new(&scene, 1)).unwrap_err();
    assert!(matches!(e, SessionError::Exists(_)), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn resume_from_a_frame_continues_the_recorded_trajectory() {
    let dir = temp_dir("resume");
    let recorded = record(&dir, 40, 5);
    let r = SessionReader::open(&dir).unwrap();
    // Frame 3 is step 15: after the time-step and gain changes at step 13, which are
    // settings outside the state — resuming must re-apply them.
    let mut sim = Toy::new(&scene());
    let step = resume_from(&r, 3, &mut sim).unwrap();
    assert_eq!(step, 15);
    assert_eq!(sim.dt, 0.02);
    assert_eq!(sim.gain, 0.5);
    assert_eq!(sim.state_hash(), recorded.frames[3].1);
    for _ in 15..25 {
        sim.step();
    }
    assert_eq!(sim.state_hash(), recorded.frames[5].1);
    assert!(matches!(
        resume_from(&r, 99, &mut Toy::new(&scene())),
        Err(SessionError::NoFrame {
            index: 99,
            count: 9,
            ..
        })
    ));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn branch_writes_a_session_that_names_its_parent_and_verifies() {
    let parent = temp_dir("branch-parent");
    let child = temp_dir("branch-child");
    let recorded = record(&parent, 40, 5);
    let r = SessionReader::open(&parent).unwrap();
    let changes = [Action::SetKnob(Knob::TimeStep, 0.001)];
    let mut sim = Toy::new(&scene());
    let mut rec = branch(&r, 4, &child, &changes, &mut sim).unwrap();
    assert_eq!(sim.current_step(), 20);
    assert_eq!(sim.dt, 0.001);
    for _ in 0..10 {
        sim.step();
        rec.record_state(&sim).unwrap();
    }
    rec.finish().unwrap();

    let b = SessionReader::open(&child).unwrap();
    let p = b.manifest().parent.as_ref().unwrap();
    assert_eq!(p.session, parent.display().to_string());
    assert_eq!((p.frame_index, p.step), (4, 20));
    assert_eq!(p.state_hash, recorded.frames[4].1);
    assert_eq!(p.changes, changes);
    assert_eq!(b.frames().len(), 11);
    assert_eq!(b.frames()[0].state_hash, recorded.frames[4].1);
    let report = verify(&b, &mut Toy::new(&scene())).unwrap();
    assert!(report.ok(), "{report:?}");
    assert_eq!(report.start_step, 20);
    assert_eq!(report.frames_checked, 11);
    // The branch really differs from the parent after the change.
    assert_ne!(b.frames()[5].state_hash, recorded.frames[5].1);
    let _ = std::fs::remove_dir_all(&parent);
    let _ = std::fs::remove_dir_all(&child);
}

// ------------------------------------------------------------------ crash safety

const CRASH_ENV: &str = "GRAINS_SESSION_CRASH_CHILD_DIR";

/// Not a test on its own: when the crash test re-runs this binary with `CRASH_ENV`
/// set, it records frames into that folder forever, printing each synced frame.
#[test]
fn crash_child_records_forever() {
    let Some(dir) = std::env::var_os(CRASH_ENV) else {
        return;
    };
    use std::io::Write;
    let scene = scene();
    let mut sim = Toy::new(&scene);
    let mut rec = Recorder::create(Path::new(&dir), &Manifest::new(&scene, 1)).unwrap();
    let mut out = std::io::stdout();
    for i in 0u64.. {
        sim.step();
        let s = sim.current_step();
        if i % 3 == 0 {
            rec.record_action(s, &Action::SetEta(1.0 + (i % 7) as Real))
                .unwrap();
            sim.apply(&Action::SetEta(1.0 + (i % 7) as Real)).unwrap();
        }
        rec.record_frame(s, &sim.world, &sim.contacts, None)
            .unwrap();
        rec.record_gauges(s, sim.world.time, &Gauges::default(), &Strains::default())
            .unwrap();
        writeln!(out, "synced frame {}", rec.frames()).unwrap();
        out.flush().unwrap();
    }
}

#[cfg(unix)]
#[test]
fn a_recorder_killed_mid_run_leaves_a_readable_session() {
    use std::io::BufRead;
    use std::process::{Command, Stdio};
    let dir = temp_dir("sigkill");
    /// Kills the child however this test ends, so no recorder is left running.
    struct KillOnDrop(std::process::Child);
    impl Drop for KillOnDrop {
        fn drop(&mut self) {
            let _ = self.0.kill();
            let _ = self.0.wait();
        }
    }
    let child = Command::new(std::env::current_exe().unwrap())
        .args([
            "session::crash_child_records_forever",
            "--exact",
            "--nocapture",
            "--test-threads=1",
        ])
        .env(CRASH_ENV, &dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut child = KillOnDrop(child);
    let stdout = child.0.stdout.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in std::io::BufReader::new(stdout).lines() {
            let Ok(line) = line else { break };
            if let Some(n) = line.strip_prefix("synced frame ")
                && tx.send(n.trim().parse::<usize>().unwrap()).is_err()
            {
                break;
            }
        }
    });
    let mut synced = 0;
    while synced < 200 {
        synced = rx
            .recv_timeout(std::time::Duration::from_secs(60))
            .expect("the recording child reports frames");
    }
    child.0.kill().unwrap(); // SIGKILL: no destructor, no flush runs
    let status = child.0.wait().unwrap();
    assert!(!status.success());

    let r = SessionReader::open(&dir).unwrap();
    // Every frame the child reported as synced is there, and perhaps a few more.
    assert!(
        r.frames().len() >= synced,
        "{} < {synced}",
        r.frames().len()
    );
    if let Some(w) = r.warning() {
        // Only the very last record can be torn.
        assert_eq!(w.offset, r.good_len());
        assert!(
            matches!(
                w.problem,
                LogProblem::TornHeader { .. } | LogProblem::TornPayload { .. }
            ),
            "{w}"
        );
    }
    let last = r.last_frame().unwrap().unwrap();
    assert_eq!(last.world.step, last.step);
    assert_eq!(state_hash(&last.world, &last.contacts), last.state_hash);
    // The session verifies up to its last complete frame.
    let report = verify(&r, &mut Toy::new(&scene())).unwrap();
    assert!(report.ok(), "{report:?}");
    assert_eq!(report.frames_checked, r.frames().len());
    let _ = std::fs::remove_dir_all(&dir);
}

/// A session of format 1 (before phases carried a cap on their duration; the recorded
/// demo is one) still opens, with every record read through the old layout.
#[test]
fn a_format_1_session_still_reads() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/demo");
    let r = SessionReader::open(&dir).unwrap();
    assert_eq!(r.manifest().format_version, 1);
    assert!(r.warning().is_none(), "{:?}", r.warning());
    assert!(r.frames().len() > 2);
    let last = r.frame(r.frames().len() - 1).unwrap();
    assert!(last.phase.is_some_and(|p| p.end.max_time.is_none()));
}

/// One vocabulary: a quantity has the same column name in `metrics.csv`, a session's
/// `gauges.csv` and the gauges' JSON (they used to differ: `rho`/`packing_fraction`,
/// `m`/`mobilization`, `z_walls`/`z_with_walls`, `s1`/`sigma1`).
#[test]
fn metrics_gauges_and_json_name_each_quantity_alike() {
    let metrics: Vec<&str> = grains::study::CSV_HEADER.split(',').collect();
    let gauges: Vec<&str> = grains::session::GAUGES_HEADER.split(',').collect();
    for q in [
        "step",
        "time",
        "sin_phi",
        "sin_phi_walls",
        "sigma1",
        "sigma2",
        "sigma_xx_walls",
        "sigma_yy_walls",
        "packing_fraction",
        "z",
        "z_with_walls",
        "zc",
        "rattler_fraction",
        "mobilization",
        "kinetic_energy",
        "eps_xx",
        "eps_yy",
        "eps_q",
        "eps_v",
    ] {
        assert!(metrics.contains(&q), "metrics.csv lacks {q}");
        assert!(gauges.contains(&q), "gauges.csv lacks {q}");
    }
    let json = serde_json::to_value(Gauges::default()).unwrap();
    for q in [
        "sin_phi",
        "sin_phi_walls",
        "packing_fraction",
        "z",
        "z_with_walls",
        "zc",
        "rattler_fraction",
        "mobilization",
        "kinetic_energy",
    ] {
        assert!(json.get(q).is_some(), "the gauges' JSON lacks {q}");
    }
    // A session recorded with the old names still reads (the demo is one).
    let demo = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/demo");
    let header = std::fs::read_to_string(demo.join("gauges.csv")).unwrap();
    assert!(
        header.starts_with("step,time,sxx"),
        "the demo's gauges are of the old names"
    );
    let t = grains::session::read_gauges(&demo).unwrap();
    assert!(t.warning.is_none() && !t.rows.is_empty());
}
