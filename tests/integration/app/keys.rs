//! The explorer's key map: every key sends its message, the η, family, phase, method,
//! knob and speed keys, help, quit and the PNG and session keys.

use super::*;

// ------------------------------------------------------------------ the key map

#[test]
fn every_key_of_the_map_sends_its_message_and_no_key_is_bound_twice() {
    let mut seen = Vec::new();
    for b in KEYMAP {
        for &k in b.keys {
            assert!(!seen.contains(&k), "{k:?} is bound twice");
            seen.push(k);
            let msg = ui::message_of(&event_of(k)).unwrap();
            assert_eq!(
                std::mem::discriminant(&msg),
                std::mem::discriminant(&b.message),
                "{k:?}"
            );
        }
    }
    // A key release and an unbound key send nothing.
    let mut release = KeyEvent::new(KeyCode::Char('q'), KeyModifiers::NONE);
    release.kind = ratatui::crossterm::event::KeyEventKind::Release;
    assert!(ui::message_of(&Event::Key(release)).is_none());
    assert!(ui::message_of(&ch('z')).is_none());
}

#[test]
fn eta_keys_step_by_0_05_and_stop_at_the_end_of_the_range_with_a_message() {
    let mut m = demo_model();
    assert_eq!((m.family, m.eta), (Family::Trimer, 0.3));
    press(&mut m, key(KeyCode::Up));
    assert!((m.eta - 0.35).abs() < 1e-12);
    assert_eq!(sent(&m), vec![Command::Apply(Action::SetEta(m.eta))]);
    for _ in 0..10 {
        press(&mut m, key(KeyCode::Up));
    }
    assert_eq!(m.eta, 0.5, "clamped to the trimer's top");
    let st = m.status.clone().unwrap();
    assert_eq!(st.level, Level::Warning);
    assert!(
        st.text.contains("top") && st.text.contains("0 ≤ η ≤ 0.5"),
        "{}",
        st.text
    );
    // Only the steps that changed η were sent: 0.35, 0.40, 0.45, 0.50.
    assert_eq!(sent(&m).len(), 4);
    m.outbox.clear();
    for _ in 0..12 {
        press(&mut m, key(KeyCode::Down));
    }
    assert_eq!(m.eta, 0.0);
    assert_eq!(sent(&m).len(), 10);
    assert!(m.status.as_ref().unwrap().text.contains("bottom"));
}

#[test]
fn family_keys_cycle_through_every_family_and_keep_eta_valid() {
    let mut m = demo_model();
    let mut order = vec![m.family];
    for _ in 0..5 {
        press(&mut m, key(KeyCode::Right));
        assert!(m.family.accepts(m.eta), "{:?} η {}", m.family, m.eta);
        order.push(m.family);
    }
    use Family::*;
    assert_eq!(
        order,
        vec![
            Trimer,
            RoundedRectangle,
            TruncatedTriangle,
            ElongatedHexagon,
            Disk,
            Trimer
        ]
    );
    press(&mut m, key(KeyCode::Left));
    assert_eq!(m.family, Disk);
    assert_eq!(m.eta, 0.0);
    press(&mut m, ch('F'));
    assert_eq!(m.family, ElongatedHexagon);
    let families: Vec<_> = sent(&m)
        .into_iter()
        .filter_map(|c| match c {
            Command::Apply(Action::SetFamily(f)) => Some(f),
            _ => None,
        })
        .collect();
    assert_eq!(families.len(), 7);
    // Disks have one η: the η keys say so and send nothing.
    press(&mut m, ch('f'));
    assert_eq!(m.family, Disk);
    m.outbox.clear();
    press(&mut m, key(KeyCode::Up));
    assert!(sent(&m).is_empty());
    assert!(m.status.unwrap().text.contains("only η = 0"));
}

#[test]
fn phase_pause_and_method_keys() {
    let mut m = demo_model();
    press(&mut m, ch(' '));
    assert!(m.paused);
    assert_eq!(sent(&m), vec![Command::Pause(true)]);
    press(&mut m, ch(' '));
    assert!(!m.paused);
    m.outbox.clear();
    press(&mut m, ch('s'));
    assert_eq!(sent(&m), vec![Command::Apply(Action::Shear)]);
    // Starting a phase while paused resumes.
    press(&mut m, ch(' '));
    m.outbox.clear();
    press(&mut m, ch('c'));
    assert_eq!(
        sent(&m),
        vec![Command::Apply(Action::Compact), Command::Pause(false)]
    );
    assert!(!m.paused);
    m.outbox.clear();
    assert_eq!(m.method, MethodKind::Cd);
    press(&mut m, ch('m'));
    assert_eq!(m.method, MethodKind::Md);
    press(&mut m, ch('m'));
    assert_eq!(m.method, MethodKind::Cd);
    assert_eq!(
        sent(&m),
        vec![
            Command::Apply(Action::SetMethod(MethodKind::Md)),
            Command::Apply(Action::SetMethod(MethodKind::Cd))
        ]
    );
}

#[test]
fn knob_keys_scale_tolerance_and_time_step_and_refuse_missing_knobs() {
    let mut m = demo_model();
    let tol = m.knob(Knob::Tolerance).unwrap();
    let dt = m.knob(Knob::TimeStep).unwrap();
    press(&mut m, ch('['));
    assert!((m.knob(Knob::Tolerance).unwrap() - tol / 10f64.sqrt()).abs() < 1e-15);
    press(&mut m, ch(']'));
    press(&mut m, ch(']'));
    assert!((m.knob(Knob::Tolerance).unwrap() - tol * 10f64.sqrt()).abs() < 1e-12);
    press(&mut m, ch('{'));
    assert!((m.knob(Knob::TimeStep).unwrap() - dt / 2.0).abs() < 1e-15);
    press(&mut m, ch('}'));
    press(&mut m, ch('}'));
    assert!((m.knob(Knob::TimeStep).unwrap() - dt * 2.0).abs() < 1e-15);
    let knob_cmds = sent(&m)
        .iter()
        .filter(|c| matches!(c, Command::Apply(Action::SetKnob(..))))
        .count();
    assert_eq!(knob_cmds, 6);
    // CD has no stiffness: the key says so and sends nothing.
    m.outbox.clear();
    press(&mut m, ch('K'));
    assert!(sent(&m).is_empty());
    assert!(m.status.as_ref().unwrap().text.contains("no kn/p0 knob"));
    press(&mut m, ch('k'));
    assert!(sent(&m).is_empty());
}

#[test]
fn speed_keys_move_along_the_ladder_and_stop_at_its_ends() {
    let mut m = demo_model();
    assert_eq!(m.speed, 20);
    press(&mut m, ch('+'));
    assert_eq!(m.speed, 50);
    press(&mut m, ch('='));
    assert_eq!(m.speed, 100);
    assert_eq!(sent(&m), vec![Command::Speed(50), Command::Speed(100)]);
    for _ in 0..20 {
        press(&mut m, ch('-'));
    }
    assert_eq!(m.speed, 1);
    assert!(m.status.as_ref().unwrap().text.contains("slowest"));
    for _ in 0..20 {
        press(&mut m, ch('+'));
    }
    assert_eq!(m.speed, 1000);
}

#[test]
fn help_toggles_and_quit_quits() {
    let mut m = demo_model();
    press(&mut m, ch('?'));
    assert!(m.help);
    press(&mut m, ch('?'));
    assert!(!m.help);
    press(&mut m, ch('?'));
    press(&mut m, key(KeyCode::Esc));
    assert!(!m.help);
    press(&mut m, ch('q'));
    assert!(m.quit);
    let mut m = demo_model();
    press(
        &mut m,
        Event::Key(KeyEvent::new(KeyCode::Char('c'), KeyModifiers::CONTROL)),
    );
    assert!(m.quit, "Ctrl-C quits");
    assert!(sent(&m).contains(&Command::Quit));
}

#[test]
fn png_key_writes_the_current_frame_and_session_key_says_when_nothing_is_recorded() {
    let mut m = demo_model();
    let mut e = TestEngine::new(200, Family::Trimer, 0.3);
    for _ in 0..7 {
        e.step();
    }
    let w = Worker::spawn(
        e,
        WorkerSettings {
            paused: true,
            ..Default::default()
        },
    );
    wait_update(&mut m, &w);
    let dir = std::env::temp_dir().join(format!("grains-app-png-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    press(&mut m, ch('p'));
    app::perform(&mut m, &w, &dir);
    // The picture is written aside: the message says so until it is done.
    assert!(m.status.as_ref().unwrap().text.starts_with("writing "));
    wait_written(&mut m, &w);
    let png = dir.join("snapshot-7.png");
    assert!(png.exists(), "{:?}", m.status);
    assert!(m.status.as_ref().unwrap().text.contains("snapshot-7.png"));
    // An engine that does not record says so when asked to save.
    press(&mut m, ch('w'));
    app::perform(&mut m, &w, &dir);
    let t = Instant::now();
    while !m.status.as_ref().unwrap().text.contains("not saved") {
        wait_update(&mut m, &w);
        assert!(t.elapsed() < Duration::from_secs(10), "{:?}", m.status);
    }
    assert_eq!(
        m.status.as_ref().unwrap().text,
        "session not saved: this run is not being recorded"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
