//! Sessions of the real simulation: recording a small run, verifying it bit for bit,
//! resuming from a frame, branching, and the `grains replay` command (summary,
//! verify, branch, GIF, bad input).

use super::common::{grains, text};
use grains::scene::Scene;
use grains::session::{
    RecordPolicy, Recording, Replayable, SessionReader, branch, resume_from, verify,
};
use grains::sim::{Action, MethodKind, Simulation};
use grains::solver::Knob;
use std::path::{Path, PathBuf};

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
    let mut rec =
        Recording::create(dir, &scene, &mut sim, rayon::current_num_threads(), POLICY).unwrap();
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
            act(
                &mut sim,
                &mut rec,
                Action::SetKnob(Knob::Tolerance, tol / 2.0),
            );
        }
        sim.step();
        rec.after_step(&mut sim).unwrap();
        if sim.world().step.is_multiple_of(100) {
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
        if sim.world().step.is_multiple_of(100) {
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

// ------------------------------------------------------------------ grains replay

/// The demo session committed in the repository.
fn demo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/demo")
}

/// A copy of the demo session in a fresh temporary folder.
fn demo_copy(name: &str) -> PathBuf {
    let d = temp(name);
    std::fs::create_dir_all(&d).unwrap();
    for f in ["manifest.json", "log.bin", "gauges.csv"] {
        std::fs::copy(demo().join(f), d.join(f)).unwrap();
    }
    d
}

#[test]
fn the_demo_session_replays_and_verifies() {
    let d = demo();
    let out = grains(&["replay", d.to_str().unwrap(), "--summary"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let s = text(&out.stdout);
    assert!(s.contains("scene demo") && s.contains("frames"), "{s}");
    let out = grains(&["replay", d.to_str().unwrap(), "--verify"]);
    assert!(
        out.status.success(),
        "{}{}",
        text(&out.stdout),
        text(&out.stderr)
    );
    assert!(text(&out.stdout).contains("match bit for bit"));
}

#[test]
fn branch_from_the_demo_then_verify_the_branch_and_export_a_gif() {
    let new = temp("cli-branch");
    let d = demo();
    let out = grains(&[
        "replay",
        d.to_str().unwrap(),
        "--resume-frame",
        "8",
        "--branch",
        new.to_str().unwrap(),
        "--method",
        "md",
        "--shear",
        "--steps",
        "300",
        "--json",
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["steps_run"], 300);
    let m = std::fs::read_to_string(new.join("manifest.json")).unwrap();
    assert!(
        m.contains("\"parent\"") && m.contains("\"frame_index\": 8"),
        "{m}"
    );
    let out = grains(&["replay", new.to_str().unwrap(), "--verify", "--json"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["ok"], true);

    let gif = new.join("b.gif");
    let out = grains(&[
        "replay",
        new.to_str().unwrap(),
        "--gif",
        gif.to_str().unwrap(),
        "--width-px",
        "160",
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    use image::AnimationDecoder;
    let dec = image::codecs::gif::GifDecoder::new(std::io::BufReader::new(
        std::fs::File::open(&gif).unwrap(),
    ))
    .unwrap();
    let frames = dec.into_frames().collect_frames().unwrap();
    let reader = SessionReader::open(&new).unwrap();
    assert_eq!(frames.len(), reader.frames().len());
    assert_eq!(frames[0].buffer().width(), 160);
    std::fs::remove_dir_all(&new).unwrap();
}

/// Runs `grains replay DIR [extra]` and expects exit code 2, no panic, and one line on
/// stderr naming `file`.
fn assert_bad_session(dir: &Path, extra: &[&str], file: &str) {
    let mut args = vec!["replay", dir.to_str().unwrap()];
    args.extend_from_slice(extra);
    let out = grains(&args);
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "one message: {err}");
    assert!(err.contains(file), "names {file}: {err}");
}

#[test]
fn bad_sessions_exit_2_with_one_message_naming_the_file() {
    // Missing folder.
    let missing = temp("missing");
    assert_bad_session(&missing, &[], missing.to_str().unwrap());
    // Not a session: a folder without a manifest.
    let empty = temp("not-a-session");
    std::fs::create_dir_all(&empty).unwrap();
    std::fs::write(empty.join("notes.txt"), "hello").unwrap();
    assert_bad_session(&empty, &["--verify"], "manifest.json");
    // A flipped byte inside a record of the log.
    let flipped = demo_copy("flipped");
    let log = flipped.join("log.bin");
    let mut bytes = std::fs::read(&log).unwrap();
    let at = bytes.len() / 2;
    bytes[at] ^= 0x10;
    std::fs::write(&log, bytes).unwrap();
    for extra in [&["--summary"][..], &["--verify"][..]] {
        assert_bad_session(&flipped, extra, "log.bin");
    }
    // A wrong format version.
    let version = demo_copy("version");
    let m = version.join("manifest.json");
    let text_m = std::fs::read_to_string(&m).unwrap();
    std::fs::write(
        &m,
        text_m.replace("\"format_version\": 1", "\"format_version\": 7"),
    )
    .unwrap();
    assert_bad_session(&version, &["--verify"], "manifest.json");
    // A flipped byte in the manifest's JSON.
    let manifest = demo_copy("manifest-byte");
    let m = manifest.join("manifest.json");
    let mut bytes = std::fs::read(&m).unwrap();
    bytes[0] ^= 0x01; // '{' becomes 'z'
    std::fs::write(&m, bytes).unwrap();
    assert_bad_session(&manifest, &[], "manifest.json");
    for d in [empty, flipped, version, manifest] {
        std::fs::remove_dir_all(d).unwrap();
    }
}

#[test]
fn a_log_torn_by_a_crash_is_a_warning_and_what_is_before_it_verifies() {
    let torn = demo_copy("torn");
    let log = torn.join("log.bin");
    let bytes = std::fs::read(&log).unwrap();
    std::fs::write(&log, &bytes[..bytes.len() - 100]).unwrap();
    let out = grains(&["replay", torn.to_str().unwrap(), "--verify"]);
    let err = text(&out.stderr);
    // What is before the tear is checked and matches; the rest cannot be, so the
    // verification does not call itself a success (it used to exit 0).
    assert!(text(&out.stdout).contains("match bit for bit"), "{err}");
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("WARNING") && err.contains("log.bin") && err.contains("byte"));
    assert!(
        err.contains("could be verified") && err.contains("cannot be checked"),
        "{err}"
    );
    // An empty log has nothing to verify (it used to print \"verified: 0 frames\").
    std::fs::write(&log, b"").unwrap();
    let out = grains(&["replay", torn.to_str().unwrap(), "--verify"]);
    let err = text(&out.stderr);
    assert_ne!(out.status.code(), Some(0), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    std::fs::remove_dir_all(&torn).unwrap();
}

#[test]
fn a_divergence_exits_1_and_names_the_step_with_the_platform_note() {
    // Change the scene's seed consistently: the log no longer matches the scene.
    let d = demo_copy("diverge");
    let m = d.join("manifest.json");
    let t = std::fs::read_to_string(&m).unwrap();
    std::fs::write(&m, t.replace("\"seed\": 1", "\"seed\": 2")).unwrap();
    let out = grains(&["replay", d.to_str().unwrap(), "--verify"]);
    assert_eq!(out.status.code(), Some(1), "{}", text(&out.stderr));
    let err = text(&out.stderr);
    assert!(err.contains("diverged at frame 0 (step 0)"), "{err}");
    assert!(err.contains("same thread count"), "{err}");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn the_explorer_worker_records_its_session_and_w_says_where() {
    use grains::app::{self, Command as Cmd, Message, Model, RecordedSimulation, Worker};
    use std::time::{Duration, Instant};
    let dir = temp("explorer");
    let scene = small_scene();
    let engine =
        RecordedSimulation::start(&scene, Simulation::new(&scene).unwrap(), &dir, POLICY).unwrap();
    let settings = app::WorkerSettings {
        speed: 50,
        ..Default::default()
    };
    let mut m = Model::recording(&scene, &settings, &dir);
    assert!(m.status.as_ref().unwrap().text.contains("recording to"));
    {
        let w = Worker::spawn(engine, settings);
        w.send(Cmd::Apply(Action::Compact));
        let t = Instant::now();
        while m.latest.as_ref().is_none_or(|l| l.snapshot.step < 150) {
            app::poll(&mut m, &w);
            assert!(t.elapsed() < Duration::from_secs(20), "no progress");
            std::thread::sleep(Duration::from_millis(5));
        }
        app::update(&mut m, Message::SaveSession);
        app::perform(&mut m, &w, &dir);
        while !m.status.as_ref().unwrap().text.contains("session saved in") {
            app::poll(&mut m, &w);
            assert!(t.elapsed() < Duration::from_secs(20), "{:?}", m.status);
            std::thread::sleep(Duration::from_millis(5));
        }
        assert!(
            m.status
                .as_ref()
                .unwrap()
                .text
                .contains(&dir.display().to_string())
        );
        // Dropping the worker closes the session with a last frame.
    }
    let reader = SessionReader::open(&dir).unwrap();
    assert!(reader.warning().is_none());
    assert!(reader.frames().len() >= 3, "{:?}", reader.frames());
    assert_eq!(
        reader.actions().next().map(|(s, a)| (s, *a)),
        Some((0, Action::Compact))
    );
    let mut sim = Simulation::new(&reader.manifest().scene).unwrap();
    let report = verify(&reader, &mut sim).unwrap();
    assert!(report.ok(), "{report:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A recorded frame becomes a picture and a VTK file (issue 8: snapshots from a saved
/// session frame); a frame index outside the session is an input error.
#[test]
fn a_recorded_frame_renders_to_png_and_vtk() {
    let dir = temp("frame-png");
    std::fs::create_dir_all(&dir).unwrap();
    let png = dir.join("frame.png");
    let vtk = dir.join("frame.vtk");
    let d = demo();
    let out = grains(&[
        "replay",
        d.to_str().unwrap(),
        "--frame",
        "3",
        "--png",
        png.to_str().unwrap(),
        "--vtk",
        vtk.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    let v = std::fs::read_to_string(&vtk).unwrap();
    assert!(v.starts_with("# vtk DataFile Version 3.0") && v.contains("LINES"));
    let bad = grains(&[
        "replay",
        d.to_str().unwrap(),
        "--frame",
        "999",
        "--png",
        png.to_str().unwrap(),
    ]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(text(&bad.stderr).contains("--frame 999"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// `grains replay DIR` plays the session in the terminal; without one (as here: output
/// captured, input closed) it must not hang but say so, naming what works without a
/// terminal, after checking the session (a bad folder is named first).
#[test]
fn replay_without_a_terminal_says_so_and_names_the_headless_actions() {
    let d = demo();
    for extra in [&[][..], &["--view"][..], &["--view", "--frame", "3"][..]] {
        let mut args = vec!["replay", d.to_str().unwrap()];
        args.extend_from_slice(extra);
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_grains"))
            .args(&args)
            .stdin(std::process::Stdio::null())
            .output()
            .unwrap();
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
        for alt in [
            "interactive terminal",
            "--summary",
            "--verify",
            "--png",
            "--gif",
        ] {
            assert!(err.contains(alt), "{args:?}: no {alt} in {err}");
        }
        assert!(out.stdout.is_empty(), "{}", text(&out.stdout));
    }
    // A bad folder, a frame outside the session and a conflicting flag are named
    // before the terminal is looked at.
    let missing = temp("view-missing");
    assert_bad_session(&missing, &["--view"], missing.to_str().unwrap());
    let frames = grains::session::SessionReader::open(&d)
        .unwrap()
        .frames()
        .len();
    assert_bad_session(
        &d,
        &["--frame", &frames.to_string()],
        &format!("frames 0 to {}", frames - 1),
    );
    let out = grains(&["replay", d.to_str().unwrap(), "--view", "--verify"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("--verify"),
        "{}",
        text(&out.stderr)
    );
}

/// `--summary` and `--verify` say when `gauges.csv` is missing or damaged (they used to
/// count 0 rows in silence); the frames do not depend on it, so both still succeed.
#[test]
fn summary_and_verify_warn_when_the_gauges_are_missing_or_damaged() {
    let d = demo_copy("gauges-warning");
    let dir = d.to_str().unwrap();
    let text_of = |args: &[&str]| {
        let out = grains(args);
        assert!(out.status.success(), "{args:?}: {}", text(&out.stderr));
        text(&out.stderr)
    };
    assert!(!text_of(&["replay", dir, "--summary"]).contains("warning"));
    let g = d.join("gauges.csv");
    let rows = std::fs::read_to_string(&g).unwrap();
    let cut: String = rows.lines().take(5).collect::<Vec<_>>().join("\n") + "\n1,2,3\n";
    std::fs::write(&g, cut).unwrap();
    let e = text_of(&["replay", dir, "--summary"]);
    assert!(e.contains("warning") && e.contains("line 6"), "{e}");
    std::fs::remove_file(&g).unwrap();
    for mode in ["--summary", "--verify"] {
        let e = text_of(&["replay", dir, mode]);
        assert!(
            e.contains("warning") && e.contains("gauges.csv"),
            "{mode}: {e}"
        );
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// A log with a corrupt record in its middle: `--png` draws from the frames before it,
/// as the player does, and says so; the summary shows what is readable and refuses.
#[test]
fn a_picture_of_a_corrupt_log_uses_the_frames_before_the_damage() {
    let d = demo_copy("corrupt-png");
    let log = d.join("log.bin");
    let mut bytes = std::fs::read(&log).unwrap();
    let mid = bytes.len() / 2;
    bytes[mid] ^= 0xff;
    std::fs::write(&log, &bytes).unwrap();
    let png = d.join("f.png");
    let out = grains(&[
        "replay",
        d.to_str().unwrap(),
        "--png",
        png.to_str().unwrap(),
    ]);
    let e = text(&out.stderr);
    assert!(out.status.success(), "{e}");
    assert!(e.contains("warning") && e.contains("corrupt"), "{e}");
    assert_eq!(&std::fs::read(&png).unwrap()[..4], b"\x89PNG");
    let out = grains(&["replay", d.to_str().unwrap(), "--summary"]);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
    let _ = std::fs::remove_dir_all(&d);
}

/// `--vtk-series OUTDIR` writes every frame as a ParaView time series: `session.pvd`
/// lists one VTK file per recorded frame with its simulated time, in order; a second
/// export into the same folder is refused without `--force`.
#[test]
fn vtk_series_writes_every_frame_with_its_time() {
    let out_dir = temp("vtk-series");
    let d = demo();
    let frames = SessionReader::open(&d).unwrap().frames().len();
    let run = |extra: &[&str]| {
        let mut args = vec![
            "replay",
            d.to_str().unwrap(),
            "--vtk-series",
            out_dir.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        grains(&args)
    };
    let out = run(&[]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let pvd = std::fs::read_to_string(out_dir.join("session.pvd")).unwrap();
    let times: Vec<f64> = pvd
        .lines()
        .filter(|l| l.contains("<DataSet"))
        .map(|l| {
            let file = l
                .split("file=\"")
                .nth(1)
                .unwrap()
                .split('"')
                .next()
                .unwrap();
            let vtk = std::fs::read_to_string(out_dir.join(file)).unwrap();
            assert!(vtk.starts_with("# vtk DataFile Version 3.0"), "{file}");
            l.split("timestep=\"")
                .nth(1)
                .unwrap()
                .split('"')
                .next()
                .unwrap()
                .parse()
                .unwrap()
        })
        .collect();
    assert_eq!(times.len(), frames, "{pvd}");
    assert!(times.windows(2).all(|w| w[1] > w[0]), "{times:?}");
    let series: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("session.vtk.series")).unwrap())
            .unwrap();
    assert_eq!(series["files"].as_array().unwrap().len(), frames);
    let again = run(&[]);
    assert_eq!(again.status.code(), Some(2));
    assert!(
        text(&again.stderr).contains("--force"),
        "{}",
        text(&again.stderr)
    );
    assert!(run(&["--force"]).status.success());
    let _ = std::fs::remove_dir_all(&out_dir);
}
