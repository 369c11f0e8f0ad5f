//! The explorer's screen at fixed sizes, the model following the worker, the run loop
//! on a test backend, and the frame's draw time.

use super::*;

// ------------------------------------------------------------------ the screen

#[test]
fn the_screen_shows_the_packing_gauges_status_and_chart_at_80x24_and_120x40() {
    let (mut m, w, _) = running_model(300);
    press(&mut m, ch('s'));
    app::perform(&mut m, &w, std::path::Path::new("."));
    // Let the shear run a little so the chart has points.
    std::thread::sleep(Duration::from_millis(300));
    wait_update(&mut m, &w);
    assert!(!m.chart.is_empty());
    let g = m.latest.as_ref().unwrap().gauges.clone();
    for (cols, rows) in [(80, 24), (120, 40)] {
        let t = draw(&m, cols, rows);
        let s = screen(&t);
        for label in ["sin φ", "M ", "Z ", "Zc", "ρ", "I "] {
            assert!(s.contains(label), "{cols}×{rows}: no {label:?} in\n{s}");
        }
        for value in [
            format!("{:.3}", g.sin_phi),
            format!("{:.3}", g.mobilization.unwrap()),
            format!("{:.3}", g.z),
            format!("{:.3}", g.zc),
            format!("{:.4}", g.packing_fraction),
        ] {
            assert!(s.contains(&value), "{cols}×{rows}: no {value} in\n{s}");
        }
        for word in [
            "trimer (A)",
            "shear",
            "CD",
            "step",
            "ms/step",
            "it res",
            "tol",
            "dt",
        ] {
            assert!(s.contains(word), "{cols}×{rows}: no {word:?} in\n{s}");
        }
        assert!(s.contains("sin φ against εq"));
        // The packing is drawn in half blocks with true colours.
        assert!(s.matches('▀').count() > 100, "{cols}×{rows}\n{s}");
    }
}

#[test]
fn the_help_overlay_lists_every_key_of_the_map() {
    let (mut m, _w, _) = running_model(100);
    press(&mut m, ch('?'));
    for (cols, rows) in [(80, 24), (120, 40)] {
        let s = screen(&draw(&m, cols, rows));
        assert_lists_keys(&s, KEYMAP, (cols, rows));
    }
}

#[test]
fn a_terminal_too_small_says_so_and_names_the_minimum() {
    let m = demo_model();
    let s = screen(&draw(&m, 50, 15));
    assert!(s.contains("too small"), "{s}");
    assert!(s.contains("60×20"), "{s}");
    assert!(s.contains("50×15"), "{s}");
}

#[test]
fn the_model_follows_the_worker_and_the_chart_keeps_every_coalesced_point() {
    let mut m = demo_model();
    let e = TestEngine::new(100, Family::Trimer, 0.3);
    let w = Worker::spawn(
        e,
        WorkerSettings {
            speed: 5,
            frame: Duration::from_millis(5),
            paused: false,
        },
    );
    wait_update(&mut m, &w);
    press(&mut m, ch('s'));
    app::perform(&mut m, &w, std::path::Path::new("."));
    // The UI does not look for 400 ms: the worker publishes ~80 times meanwhile.
    std::thread::sleep(Duration::from_millis(400));
    let u = wait_update(&mut m, &w);
    assert!(u.notes.contains(&app::Note::Applied(Action::Shear)));
    assert!(u.chart.len() > 20, "{} points", u.chart.len());
    assert_eq!(m.chart.len(), u.chart.len());
    assert!(m.chart.windows(2).all(|p| p[0].0 < p[1].0), "strain grows");
    assert!(m.latest.as_ref().unwrap().snapshot.phase.name() == "shear");
}

#[test]
fn eta_and_family_changes_reach_the_engine_and_the_screen() {
    let (mut m, w, actions) = running_model(200);
    let dir = std::path::Path::new(".");
    press(&mut m, key(KeyCode::Up));
    press(&mut m, key(KeyCode::Right));
    app::perform(&mut m, &w, dir);
    let t = Instant::now();
    while m.latest.as_ref().unwrap().snapshot.family != Family::RoundedRectangle {
        assert!(t.elapsed() < Duration::from_secs(5));
        wait_update(&mut m, &w);
    }
    let a = actions.lock().unwrap().clone();
    assert_eq!(
        a,
        vec![
            Action::SetEta(0.35),
            Action::SetFamily(Family::RoundedRectangle)
        ]
    );
    let snap = &m.latest.as_ref().unwrap().snapshot;
    assert!((snap.eta - 0.35).abs() < 1e-12);
    assert_eq!(snap.phase.name(), "compaction");
    let s = screen(&draw(&m, 120, 40));
    assert!(s.contains("rounded-rectangle (B) · η 0.350"), "{s}");
}

#[test]
fn a_refused_action_is_shown_and_the_model_returns_to_the_engine_s_values() {
    let (mut m, w, _) = running_model(100);
    // MD has no tolerance; ask the engine directly for one to see the refusal.
    press(&mut m, ch('m'));
    app::perform(&mut m, &w, std::path::Path::new("."));
    let t = Instant::now();
    while m.latest.as_ref().unwrap().snapshot.method.name() != "md" {
        assert!(t.elapsed() < Duration::from_secs(5));
        wait_update(&mut m, &w);
    }
    assert_eq!(m.knob(Knob::Tolerance), None);
    assert!(m.knob(Knob::Stiffness).is_some());
    w.send(Command::Apply(Action::SetKnob(Knob::Tolerance, 1e-3)));
    let t = Instant::now();
    loop {
        wait_update(&mut m, &w);
        if m.status.as_ref().unwrap().level == Level::Error {
            break;
        }
        assert!(t.elapsed() < Duration::from_secs(5));
    }
    assert!(m.status.as_ref().unwrap().text.starts_with("refused:"));
}

// ------------------------------------------------------------------ the run loop

#[test]
fn the_run_loop_on_a_test_backend_applies_keys_and_quits() {
    let mut m = demo_model();
    let e = TestEngine::new(300, Family::Trimer, 0.3);
    let actions = Arc::clone(&e.actions);
    let w = Worker::spawn(e, WorkerSettings::default());
    let mut t = Terminal::new(TestBackend::new(120, 40)).unwrap();
    let mut script = Script::new(
        vec![
            None,
            Some(key(KeyCode::Up)),
            None,
            Some(ch('s')),
            None,
            Some(ch('?')),
        ],
        Duration::from_millis(150),
    );
    let _one_loop = one_ui_loop();
    let stats = ui::run(&mut t, &mut m, &w, &mut script, &RunOptions::default()).unwrap();
    assert!(m.quit);
    assert!(stats.frames >= 6);
    let a = actions.lock().unwrap().clone();
    assert_eq!(a, vec![Action::SetEta(0.35), Action::Shear]);
    // The last frame drawn is the help overlay (drawn before `q` was read).
    let s = screen(&t);
    assert!(s.contains("keys (? or Esc to close)"), "{s}");
}

/// A click that selects a grain asks the worker for the contacts the inspector shows,
/// as the selection keys do, even while the simulation is idle (it then publishes only
/// when asked).
#[test]
fn a_click_in_the_run_loop_brings_the_selected_grain_s_contacts() {
    use grains::ui::packing::camera;
    use grains::ui::view::areas;
    use ratatui::crossterm::event::{MouseButton, MouseEvent, MouseEventKind};
    use ratatui::layout::Rect;
    use ratatui::widgets::Block;
    let scene = Scene::builtin("demo").unwrap();
    let mut m = demo_model();
    let sim = grains::sim::Simulation::new(&scene).unwrap();
    let w = Worker::spawn(
        sim,
        WorkerSettings {
            paused: true,
            ..Default::default()
        },
    );
    wait_update(&mut m, &w);
    assert!(m.latest.as_ref().unwrap().overlay.is_none());
    let inner = Block::bordered().inner(areas(&m, Rect::new(0, 0, 120, 40)).packing);
    let (x, y) = {
        let l = m.latest.as_ref().unwrap();
        camera(&l.snapshot, inner).to_pixel(l.snapshot.positions[0])
    };
    let click = Event::Mouse(MouseEvent {
        kind: MouseEventKind::Down(MouseButton::Left),
        column: inner.x + x as u16,
        row: inner.y + (y / 2.0) as u16,
        modifiers: KeyModifiers::NONE,
    });
    let mut t = Terminal::new(TestBackend::new(120, 40)).unwrap();
    let mut script = Script::new(vec![Some(click), None], Duration::from_millis(500));
    ui::run(&mut t, &mut m, &w, &mut script, &RunOptions::default()).unwrap();
    assert!(m.selected.is_some(), "the click selected a grain");
    assert!(
        m.latest.as_ref().unwrap().overlay.is_some(),
        "the selected grain's contacts arrived"
    );
}

#[test]
fn keys_are_answered_at_once_while_a_large_packing_computes_slowly() {
    // N = 1000 and 60 ms a step: the UI must not wait for physics.
    let mut m = demo_model();
    let mut e = TestEngine::new(1000, Family::Trimer, 0.3);
    e.step_time = Duration::from_millis(60);
    let w = Worker::spawn(e, WorkerSettings::default());
    wait_update(&mut m, &w);
    let mut t = Terminal::new(TestBackend::new(120, 40)).unwrap();
    let mut items = Vec::new();
    for k in [
        key(KeyCode::Up),
        ch('?'),
        ch('?'),
        ch('+'),
        ch(' '),
        ch(' '),
    ] {
        items.push(None);
        items.push(Some(k));
    }
    let mut script = Script::new(items, Duration::from_millis(100));
    let start = Instant::now();
    let _one_loop = one_ui_loop();
    let stats = ui::run(&mut t, &mut m, &w, &mut script, &RunOptions::default()).unwrap();
    let wall = start.elapsed().as_secs_f64();
    let latency: Vec<f64> = script
        .handed
        .iter()
        .zip(&script.returns)
        .map(|(a, b)| (*b - *a).as_secs_f64() * 1e3)
        .collect();
    let worst = latency.iter().cloned().fold(0.0, f64::max);
    let fps = stats.frames as f64 / wall;
    println!(
        "N = 1000, 60 ms/step: key handled and redrawn in at most {worst:.1} ms \
         ({latency:.1?}); {fps:.0} frames/s; mean draw {:.2} ms, max {:.2} ms",
        stats.draw_seconds / stats.frames as f64 * 1e3,
        stats.max_draw_seconds * 1e3
    );
    assert!(worst < 100.0, "a key took {worst} ms");
    assert!(fps >= 10.0, "{fps} frames/s");
    assert!((m.eta - 0.35).abs() < 1e-12);
    assert_eq!(m.speed, 50);
}

// ------------------------------------------------------------------ timings

/// A writer that counts the bytes it is given.
struct Count(Arc<AtomicUsize>);

impl std::io::Write for Count {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        self.0.fetch_add(b.len(), Ordering::Relaxed);
        Ok(b.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

#[test]
fn frame_draw_time_at_80x24_200x60_and_for_1000_particles() {
    use ratatui::backend::CrosstermBackend;
    use ratatui::layout::Rect;
    use ratatui::{TerminalOptions, Viewport};
    for n in [300, 1000] {
        let mut e = TestEngine::new(n, Family::Trimer, 0.3);
        e.apply(Action::Shear).unwrap();
        for (cols, rows) in [(80, 24), (120, 40), (200, 60)] {
            let frames = 30;
            // Every frame shows a new state (the particles turn), as while running.
            let mut m = demo_model();
            let mut t = Terminal::new(TestBackend::new(cols, rows)).unwrap();
            let mut test_ms = 0.0;
            for _ in 0..frames {
                e.step();
                app::update(&mut m, Message::Worker(Box::new(update_of(&mut e))));
                let start = Instant::now();
                t.draw(|f| ui::view(&m, f)).unwrap();
                test_ms += start.elapsed().as_secs_f64() * 1e3;
            }
            // The real backend's escape sequences, counted and dropped.
            let written = Arc::new(AtomicUsize::new(0));
            let area = Rect::new(0, 0, cols, rows);
            let mut c = Terminal::with_options(
                CrosstermBackend::new(Count(Arc::clone(&written))),
                TerminalOptions {
                    viewport: Viewport::Fixed(area),
                },
            )
            .unwrap();
            let mut real_ms = 0.0;
            for _ in 0..frames {
                e.step();
                app::update(&mut m, Message::Worker(Box::new(update_of(&mut e))));
                let start = Instant::now();
                c.draw(|f| ui::view(&m, f)).unwrap();
                real_ms += start.elapsed().as_secs_f64() * 1e3;
            }
            let bytes = written.load(Ordering::Relaxed) as f64 / frames as f64;
            let (test_ms, real_ms) = (test_ms / frames as f64, real_ms / frames as f64);
            println!(
                "N = {n}, {cols}×{rows}: {test_ms:.2} ms per frame on TestBackend, \
                 {real_ms:.2} ms on the crossterm backend ({:.0} kB of output per frame)",
                bytes / 1e3
            );
            assert!(test_ms < 100.0 && real_ms < 100.0, "N = {n}, {cols}×{rows}");
        }
    }
}
