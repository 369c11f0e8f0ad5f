//! The explorer replaying a recorded session: its own key map, play, pause, step, seek
//! and speed, the recorded gauges, a torn session, and a frame written as PNG.

use super::*;

// ------------------------------------------------------------------ replay mode

/// The demo session committed in the repository.
fn demo_session() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/demo")
}

/// A session opened in replay mode: the model and the worker playing it (paused).
/// The steps of a session's frames, read from the session itself (the demo session is
/// re-recorded whenever the physics changes, so tests must not hard-code them).
fn frame_steps(dir: &Path) -> Vec<u64> {
    grains::session::SessionReader::open(dir)
        .unwrap()
        .frames()
        .iter()
        .map(|f| f.step)
        .collect()
}

fn replaying(dir: &Path) -> (Model, Worker) {
    let e = ReplayEngine::open(dir, None).unwrap();
    let m = Model::replaying(&e.info());
    let w = Worker::spawn(e, app::replay_settings(app::REPLAY_FPS));
    (m, w)
}

/// A key as the replay's event loop handles it: mapped in replay mode, the model
/// updated, the effects carried out.
fn press_replay(m: &mut Model, w: &Worker, ev: Event) {
    let msg = ui::message_in(&ev, m.mode()).unwrap_or_else(|| panic!("no message for {ev:?}"));
    app::update(m, msg);
    app::perform(m, w, Path::new("."));
}

/// Feeds the worker's updates to the model until it shows frame `k` and has seen
/// every command sent.
fn wait_frame(m: &mut Model, w: &Worker, k: usize) {
    let t = Instant::now();
    loop {
        if let Some(u) = w.take() {
            app::update(m, Message::Worker(Box::new(u)));
        }
        let shown = m.latest.as_ref().and_then(|l| l.position).map(|p| p.index);
        if shown == Some(k) && m.replay.as_ref().unwrap().target.is_none() {
            return;
        }
        assert!(
            t.elapsed() < Duration::from_secs(10),
            "frame {k} never shown (at {shown:?}): {:?}",
            m.status
        );
        std::thread::sleep(Duration::from_millis(2));
    }
}

fn status_text(m: &Model) -> String {
    m.status
        .as_ref()
        .map(|s| s.text.clone())
        .unwrap_or_default()
}

/// The gauges the model shows are the session's recorded row at the frame's step (if
/// it has one), and the screen shows them; true if there was a row.
fn shows_recorded_gauges(m: &Model, table: &GaugeTable, screen_text: &str) -> bool {
    let l = m.latest.as_ref().unwrap();
    let Some(row) = table.at(l.snapshot.step) else {
        return false;
    };
    assert_eq!(l.gauges, row.gauges, "step {}", l.snapshot.step);
    let g = &row.gauges;
    let mut values = vec![
        format!("{:.3}", g.sin_phi),
        format!("{:.3}", g.sin_phi_walls),
        format!("{:.3}", g.z),
        format!("{:.3}", g.zc),
        format!("{:.4}", g.packing_fraction),
    ];
    values.extend(g.mobilization.map(|v| format!("{v:.3}")));
    for v in values {
        assert!(
            screen_text.contains(&v),
            "step {}: no {v} in\n{screen_text}",
            l.snapshot.step
        );
    }
    true
}

#[test]
fn every_key_of_the_replay_map_sends_its_message_and_no_key_is_bound_twice() {
    let mut seen = Vec::new();
    for b in REPLAY_KEYMAP {
        for &k in b.keys {
            assert!(!seen.contains(&k), "{k:?} is bound twice");
            seen.push(k);
            let msg = ui::message_in(&event_of(k), Mode::Replay).unwrap();
            assert_eq!(
                std::mem::discriminant(&msg),
                std::mem::discriminant(&b.message),
                "{k:?}"
            );
        }
    }
    // Digits send their own value; → steps a frame in a replay but changes the family
    // live; a live key the replay does not rebind still sends its message.
    assert!(matches!(
        ui::message_in(&ch('7'), Mode::Replay),
        Some(Message::Digit(7))
    ));
    assert!(matches!(
        ui::message_in(&key(KeyCode::Right), Mode::Replay),
        Some(Message::StepForward)
    ));
    assert!(matches!(
        ui::message_of(&key(KeyCode::Right)),
        Some(Message::NextFamily)
    ));
    assert!(matches!(
        ui::message_in(&key(KeyCode::Up), Mode::Replay),
        Some(Message::EtaUp)
    ));
    assert!(ui::message_of(&ch('7')).is_none(), "digits do nothing live");
}

#[test]
fn the_demo_replays_with_play_pause_step_seek_and_speed_keys() {
    let dir = demo_session();
    let table = grains::session::read_gauges(&dir).unwrap();
    // The frames' steps, from the session itself (the demo is re-recorded whenever the
    // physics changes).
    let steps: Vec<u64> = grains::session::SessionReader::open(&dir)
        .unwrap()
        .frames()
        .iter()
        .map(|f| f.step)
        .collect();
    let last = steps.len() - 1;
    assert!(last >= 8, "the demo has {} frames", steps.len());
    let tenth = steps.len().div_ceil(10);
    let (mut m, w) = replaying(&dir);
    assert_eq!(m.mode(), Mode::Replay);
    wait_frame(&mut m, &w, 0);
    let s = screen(&draw(&m, 120, 40));
    for word in [
        "replay".to_string(),
        format!("frame 0/{last}"),
        "step 0".into(),
        "4 frames/s".into(),
        "paused".into(),
    ] {
        assert!(s.contains(&word), "no {word:?} in\n{s}");
    }
    assert!(
        s.contains("replay of") && s.contains("sessions/demo"),
        "{s}"
    );
    assert!(shows_recorded_gauges(&m, &table, &s));

    // Step back from the first frame stays there and says so, sending nothing.
    let sent_before = m.commands_sent;
    press_replay(&mut m, &w, key(KeyCode::Left));
    assert_eq!(m.commands_sent, sent_before);
    assert!(
        status_text(&m).contains("already at the first frame"),
        "{:?}",
        m.status
    );

    // One step forward: frame 1.
    press_replay(&mut m, &w, key(KeyCode::Right));
    wait_frame(&mut m, &w, 1);
    let s = screen(&draw(&m, 120, 40));
    assert!(
        s.contains(&format!("frame 1/{last}")) && s.contains(&format!("step {}", steps[1])),
        "{s}"
    );

    // End, then the gauges shown are the recorded ones of the last frame, in shear.
    press_replay(&mut m, &w, key(KeyCode::End));
    wait_frame(&mut m, &w, last);
    let s = screen(&draw(&m, 120, 40));
    for word in [
        format!("frame {last}/{last}"),
        format!("step {}", steps[last]),
        "shear".into(),
        "εyy 0.0500".into(),
    ] {
        assert!(s.contains(&word), "no {word:?} in\n{s}");
    }
    assert!(shows_recorded_gauges(&m, &table, &s));
    assert!(!m.chart.is_empty(), "the recorded shear curve is drawn");
    assert_eq!(m.chart[0].0, 0.0);
    // Step forward at the end stays there.
    press_replay(&mut m, &w, key(KeyCode::Right));
    assert!(
        status_text(&m).contains("already at the last frame"),
        "{:?}",
        m.status
    );

    // A typed frame number past the end clamps to the last frame.
    press_replay(&mut m, &w, key(KeyCode::Home));
    wait_frame(&mut m, &w, 0);
    for c in ['4', '2', 'g'] {
        press_replay(&mut m, &w, ch(c));
    }
    assert!(
        status_text(&m).contains("frame 42 is past the end"),
        "{:?}",
        m.status
    );
    wait_frame(&mut m, &w, last);
    // A typed number in range, and PgUp / PgDn by a tenth of the frames (rounded up).
    for c in ['5', 'g'] {
        press_replay(&mut m, &w, ch(c));
    }
    wait_frame(&mut m, &w, 5);
    let s = screen(&draw(&m, 120, 40));
    assert!(
        s.contains(&format!("frame 5/{last}")) && s.contains(&format!("step {}", steps[5])),
        "{s}"
    );
    press_replay(&mut m, &w, key(KeyCode::PageDown));
    wait_frame(&mut m, &w, 5 + tenth);
    press_replay(&mut m, &w, key(KeyCode::PageUp));
    press_replay(&mut m, &w, key(KeyCode::PageUp));
    wait_frame(&mut m, &w, 5 - tenth);

    // Speed: × 2 up to the fastest, ÷ 2; shown on screen.
    press_replay(&mut m, &w, ch('+'));
    assert_eq!(m.replay.as_ref().unwrap().fps, 8.0);
    assert!(screen(&draw(&m, 120, 40)).contains("8 frames/s"));
    for _ in 0..4 {
        press_replay(&mut m, &w, ch('+'));
    }
    assert_eq!(m.replay.as_ref().unwrap().fps, app::REPLAY_FPS_MAX);
    press_replay(&mut m, &w, ch('+'));
    assert!(status_text(&m).contains("fastest"), "{:?}", m.status);
    assert!(sent(&m).is_empty(), "effects were carried out");

    // Play to the end at 128 frames/s; the end is announced.
    press_replay(&mut m, &w, ch(' '));
    assert!(!m.paused);
    assert!(screen(&draw(&m, 120, 40)).contains("playing"));
    wait_frame(&mut m, &w, last);
    let t = Instant::now();
    while !status_text(&m).contains("end of the recording") {
        assert!(t.elapsed() < Duration::from_secs(5), "{:?}", m.status);
        wait_update(&mut m, &w);
    }
    assert!(screen(&draw(&m, 120, 40)).contains("end"));
    // Space at the end plays again from the start; space pauses.
    press_replay(&mut m, &w, ch(' '));
    assert!(status_text(&m).contains("from the start"), "{:?}", m.status);
    press_replay(&mut m, &w, ch(' '));
    assert!(m.paused);
    // Let the worker catch up (it may have played a frame or two) before seeking.
    let t = Instant::now();
    while m.replay.as_ref().unwrap().target.is_some() {
        assert!(t.elapsed() < Duration::from_secs(5));
        wait_update(&mut m, &w);
    }
    press_replay(&mut m, &w, key(KeyCode::Home));
    wait_frame(&mut m, &w, 0);
    press_replay(&mut m, &w, ch('-'));
    assert_eq!(m.replay.as_ref().unwrap().fps, 64.0);
}

#[test]
fn live_keys_in_a_replay_say_how_to_branch_and_change_nothing() {
    let (mut m, w) = replaying(&demo_session());
    wait_frame(&mut m, &w, 0);
    press_replay(&mut m, &w, ch('3'));
    press_replay(&mut m, &w, ch('g'));
    wait_frame(&mut m, &w, 3);
    let sent_before = m.commands_sent;
    for (ev, flag) in [
        (key(KeyCode::Up), "--eta X"),
        (key(KeyCode::Down), "--eta X"),
        (ch('f'), "--family F"),
        (ch('F'), "--family F"),
        (ch('c'), "--compact"),
        (ch('s'), "--shear"),
        (ch('m'), "--method"),
        (ch('{'), "--dt X"),
        (ch('}'), "--dt X"),
        (ch('k'), "--stiffness X"),
        (ch('K'), "--stiffness X"),
    ] {
        press_replay(&mut m, &w, ev.clone());
        let st = m.status.clone().unwrap();
        assert_eq!(st.level, Level::Warning, "{ev:?}");
        assert!(
            st.text.contains("recorded")
                && st.text.contains("--resume-frame 3 --branch")
                && st.text.contains(flag),
            "{ev:?}: {}",
            st.text
        );
    }
    // The whole message fits on screen (two rows at 120 columns).
    let s = screen(&draw(&m, 120, 40));
    assert!(s.contains("--stiffness X"), "{s}");
    press_replay(&mut m, &w, ch('w'));
    assert!(status_text(&m).contains("read-only"), "{:?}", m.status);
    assert_eq!(m.commands_sent, sent_before, "nothing reached the worker");
    // Esc forgets a typed number.
    press_replay(&mut m, &w, ch('9'));
    press_replay(&mut m, &w, key(KeyCode::Esc));
    assert_eq!(m.replay.as_ref().unwrap().typed, None);
    press_replay(&mut m, &w, ch('g'));
    assert!(status_text(&m).contains("type a frame number first"));
}

#[test]
fn a_replay_shows_the_recorded_gauges_at_every_frame_that_has_a_row() {
    let dir = demo_session();
    let table = grains::session::read_gauges(&dir).unwrap();
    let frames = grains::session::SessionReader::open(&dir)
        .unwrap()
        .frames()
        .len();
    let (mut m, w) = replaying(&dir);
    wait_frame(&mut m, &w, 0);
    let mut with_row = 0;
    for k in 0..frames {
        if k > 0 {
            press_replay(&mut m, &w, key(KeyCode::Right));
        }
        wait_frame(&mut m, &w, k);
        let s = screen(&draw(&m, 120, 40));
        assert!(s.contains(&format!("frame {k}/{}", frames - 1)), "{s}");
        if shows_recorded_gauges(&m, &table, &s) {
            with_row += 1;
        }
    }
    assert!(with_row >= 5, "{with_row} frames with a gauge row");
}

#[test]
fn the_replay_help_lists_its_keys_and_a_small_terminal_says_so() {
    let (mut m, w) = replaying(&demo_session());
    wait_frame(&mut m, &w, 0);
    press_replay(&mut m, &w, ch('?'));
    for (cols, rows) in [(80, 24), (120, 40)] {
        let s = screen(&draw(&m, cols, rows));
        assert_lists_keys(&s, REPLAY_KEYMAP, (cols, rows));
        assert!(s.contains(ui::keys::REPLAY_LIVE_KEYS), "{s}");
    }
    let s = screen(&draw(&m, 50, 15));
    assert!(
        s.contains("grains replay: this terminal is too small"),
        "{s}"
    );
    assert!(s.contains("60×20") && s.contains("50×15"), "{s}");
    // The 80×24 screen still shows the status.
    press_replay(&mut m, &w, ch('?'));
    let s = screen(&draw(&m, 80, 24));
    let last = frame_steps(&demo_session()).len() - 1;
    assert!(
        s.contains(&format!("frame 0/{last}")) && s.contains("step 0"),
        "{s}"
    );
}

#[test]
fn the_run_loop_plays_a_replay_with_its_own_key_map() {
    let (mut m, w) = replaying(&demo_session());
    let mut t = Terminal::new(TestBackend::new(120, 40)).unwrap();
    let mut script = Script::new(
        vec![
            None,
            Some(key(KeyCode::End)),
            None,
            Some(key(KeyCode::Left)),
            None,
            Some(key(KeyCode::Left)),
            None,
        ],
        Duration::from_millis(150),
    );
    let _one_loop = one_ui_loop();
    ui::run(&mut t, &mut m, &w, &mut script, &RunOptions::default()).unwrap();
    assert!(m.quit);
    let s = screen(&t);
    // End, then two frames back.
    let steps = frame_steps(&demo_session());
    let last = steps.len() - 1;
    let shown = format!("frame {}/{last}", last - 2);
    assert!(
        s.contains(&shown) && s.contains(&format!("step {}", steps[last - 2])),
        "{s}"
    );
    assert_eq!(
        m.family,
        Family::Trimer,
        "← stepped a frame, not the family"
    );
}

#[test]
fn a_torn_session_plays_its_complete_frames_with_the_warning_shown() {
    let dir = std::env::temp_dir().join(format!("grains-app-torn-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for f in ["manifest.json", "log.bin", "gauges.csv"] {
        std::fs::copy(demo_session().join(f), dir.join(f)).unwrap();
    }
    let steps: Vec<u64> = grains::session::SessionReader::open(&dir)
        .unwrap()
        .frames()
        .iter()
        .map(|f| f.step)
        .collect();
    let complete = steps.len() - 1;
    let log = dir.join("log.bin");
    let bytes = std::fs::read(&log).unwrap();
    std::fs::write(&log, &bytes[..bytes.len() - 100]).unwrap();
    let e = ReplayEngine::open(&dir, None).unwrap();
    let info = e.info();
    assert_eq!(info.frames, complete, "the torn last frame is left out");
    assert_eq!(info.warnings.len(), 1);
    let (mut m, w) = (
        Model::replaying(&info),
        Worker::spawn(e, app::replay_settings(4.0)),
    );
    let st = m.status.clone().unwrap();
    assert_eq!(st.level, Level::Warning);
    assert!(
        st.text.contains("log.bin")
            && st.text.contains("byte")
            && st.text.contains(&format!("{complete} complete frames")),
        "{}",
        st.text
    );
    wait_frame(&mut m, &w, 0);
    press_replay(&mut m, &w, key(KeyCode::End));
    wait_frame(&mut m, &w, complete - 1);
    let s = screen(&draw(&m, 120, 40));
    let shown = format!("frame {}/{}", complete - 1, complete - 1);
    assert!(
        s.contains(&shown) && s.contains(&format!("step {}", steps[complete - 1])),
        "{s}"
    );
    assert!(s.contains("⚠"), "{s}");
    drop(w);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn p_in_a_replay_writes_the_frame_shown_with_its_frame_in_the_caption() {
    let (mut m, w) = replaying(&demo_session());
    wait_frame(&mut m, &w, 0);
    press_replay(&mut m, &w, ch('2'));
    press_replay(&mut m, &w, ch('g'));
    wait_frame(&mut m, &w, 2);
    let dir = std::env::temp_dir().join(format!("grains-app-replay-png-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    app::update(&mut m, Message::SavePng);
    app::perform(&mut m, &w, &dir);
    wait_written(&mut m, &w);
    let png = dir.join(format!("snapshot-{}.png", frame_steps(&demo_session())[2]));
    assert!(png.exists(), "{:?}", m.status);
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    std::fs::remove_dir_all(&dir).unwrap();
}
