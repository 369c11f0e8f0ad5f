//! Sessions of the real simulation: recording a small run, verifying it bit for bit,
//! resuming from a frame, branching, and the `grains replay` command (summary,
//! verify, branch, GIF, bad input).

use grains::scene::Scene;
use grains::session::{
    RecordPolicy, Recording, Replayable, SessionReader, branch, resume_from, verify,
};
use grains::sim::{Action, MethodKind, Simulation};
use grains::solver::Knob;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The demo scene cut down: 60 trimers, phases capped at 300 steps each.
fn small_scene() -> Scene {
    let mut s = Scene::builtin("demo").unwrap();
    s.n = 60;
    for p in &mut s.phases {
        p.end.max_steps = 300;
    }
    s
}

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("grains-replay-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

const POLICY: RecordPolicy = RecordPolicy {
    frame_every: 100,
    gauges_every: 50,
};

/// Records compaction (300 steps), then shear with a tighter tolerance (300 steps);
/// returns the (step, state hash) of every frame, as the run saw them.
fn record(dir: &Path) -> Vec<(u64, u64)> {
    let scene = small_scene();
    let mut sim = Simulation::new(&scene).unwrap();
    let mut rec = Recording::create(dir, &mut sim, rayon::current_num_threads(), POLICY).unwrap();
    let mut hashes = vec![(0, Replayable::state_hash(&sim))];
    let act = |sim: &mut Simulation, rec: &mut Recording, a: Action| {
        sim.apply(a).unwrap();
        rec.action(sim, &a).unwrap();
    };
    act(&mut sim, &mut rec, Action::Compact);
    for _ in 0..600 {
        if sim.world().step == 300 {
            assert!(sim.phase().unwrap().done, "compaction capped at 300 steps");
            act(&mut sim, &mut rec, Action::Shear);
            let tol = sim.integrator().knob(Knob::Tolerance).unwrap();
            act(&mut sim, &mut rec, Action::SetKnob(Knob::Tolerance, tol / 2.0));
        }
        sim.step();
        rec.after_step(&mut sim).unwrap();
        if sim.world().step % 100 == 0 {
            hashes.push((sim.world().step, Replayable::state_hash(&sim)));
        }
    }
    rec.finish(&mut sim).unwrap();
    hashes
}

#[test]
fn a_recorded_run_verifies_resumes_and_branches_bit_for_bit() {
    let dir = temp("live");
    let hashes = record(&dir);
    let reader = SessionReader::open(&dir).unwrap();
    assert!(reader.warning().is_none(), "{:?}", reader.warning());
    let frames: Vec<(u64, u64)> = reader
        .frames()
        .iter()
        .map(|f| (f.step, f.state_hash))
        .collect();
    assert_eq!(frames, hashes, "the log holds a frame every 100 steps");
    assert_eq!(reader.actions().count(), 3);
    // Gauges: header + a row every 50 steps from 0 to 600.
    let gauges = std::fs::read_to_string(dir.join(grains::session::GAUGES_FILE)).unwrap();
    assert_eq!(gauges.lines().count(), 1 + 13);

    // Verify: re-simulated from scratch, every frame matches.
    let mut sim = Simulation::new(&reader.manifest().scene).unwrap();
    let report = verify(&reader, &mut sim).unwrap();
    assert!(report.ok(), "{report:?}");
    assert_eq!(report.frames_checked, 7);
    assert_eq!(report.steps_simulated, 600);

    // Resume from frame 4 (step 400, in the shear with the tighter tolerance) and run
    // on: the same hashes as the uninterrupted run.
    let mut sim = Simulation::new(&reader.manifest().scene).unwrap();
    assert_eq!(resume_from(&reader, 4, &mut sim).unwrap(), 400);
    assert_eq!(Replayable::state_hash(&sim), hashes[4].1);
    while sim.world().step < 600 {
        sim.step();
        if sim.world().step % 100 == 0 {
            let k = (sim.world().step / 100) as usize;
            assert_eq!(
                Replayable::state_hash(&sim),
                hashes[k].1,
                "resumed run differs at step {}",
                sim.world().step
            );
        }
    }

    // Branch at the end of compaction with MD, run 100 steps, verify the branch.
    let new_dir = temp("live-branch");
    let mut sim = Simulation::new(&reader.manifest().scene).unwrap();
    let changes = [Action::SetMethod(MethodKind::Md), Action::Shear];
    let rec = branch(&reader, 3, &new_dir, &changes, &mut sim).unwrap();
    let mut rec = Recording::continue_with(rec, &sim, POLICY);
    for _ in 0..100 {
        sim.step();
        rec.after_step(&mut sim).unwrap();
    }
    rec.finish(&mut sim).unwrap();
    let b = SessionReader::open(&new_dir).unwrap();
    assert_eq!(b.manifest().parent.as_ref().unwrap().step, 300);
    assert_eq!(b.frames().len(), 2);
    let mut sim = Simulation::new(&b.manifest().scene).unwrap();
    let report = verify(&b, &mut sim).unwrap();
    assert!(report.ok(), "{report:?}");
    assert_eq!(report.steps_simulated, 100);
    std::fs::remove_dir_all(&dir).unwrap();
    std::fs::remove_dir_all(&new_dir).unwrap();
}
