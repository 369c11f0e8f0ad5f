//! The terminal explorer driven as a user would: key events through the key map into
//! `app::update`, the screen drawn on ratatui's `TestBackend` at fixed sizes, the
//! simulation on its worker thread. The engine here is a deterministic test double (a
//! real packing from `grains::packing`, gauges that move with the steps, actions
//! recorded), so these tests check the explorer, not the physics.

use grains::app::{
    self, Command, Effect, Engine, Level, MapPoint, Message, Mode, Model, Origin, ReplayEngine,
    Worker, WorkerSettings, WorkerUpdate,
};
use grains::math::{Real, Vec2};
use grains::measure::{Gauges, Strains};
use grains::packing::{
    DEFAULT_RMIN, DiskPacking, Packing, default_width, deposit, inscribe, sample_radii,
};
use grains::scene::Scene;
use grains::session::GaugeTable;
use grains::shape::Family;
use grains::sim::{Action, MethodKind, PhaseName, Snapshot};
use grains::solver::{Knob, StepReport};
use grains::ui::keys::{KEYMAP, Key, REPLAY_KEYMAP};
use grains::ui::{self, Events, RunOptions};
use ratatui::Terminal;
use ratatui::backend::TestBackend;
use ratatui::crossterm::event::{Event, KeyCode, KeyEvent, KeyModifiers};
use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

// ------------------------------------------------------------------ the test engine

/// A deterministic engine: a real deposit and inscription; each step turns every
/// particle a little and moves the gauges; actions are recorded.
struct TestEngine {
    reference: DiskPacking,
    packing: Packing,
    family: Family,
    eta: Real,
    method: MethodKind,
    knobs: Vec<(Knob, Real)>,
    step: u64,
    phase: PhaseName,
    phase_start: u64,
    /// Steps after which a phase is done (None: never).
    phase_length: Option<u64>,
    /// Wall time each step takes (to imitate a large packing).
    step_time: Duration,
    actions: Arc<Mutex<Vec<Action>>>,
}

fn cd_knobs() -> Vec<(Knob, Real)> {
    vec![(Knob::Tolerance, 1.666e-4), (Knob::TimeStep, 2e-3)]
}

impl TestEngine {
    fn new(n: usize, family: Family, eta: Real) -> TestEngine {
        let radii = sample_radii(n, DEFAULT_RMIN, 1).unwrap();
        let reference = deposit(&radii, default_width(&radii)).unwrap();
        let packing = inscribe(&reference, family, eta, 1).unwrap();
        TestEngine {
            reference,
            packing,
            family,
            eta,
            method: MethodKind::Cd,
            knobs: cd_knobs(),
            step: 0,
            phase: PhaseName::Compaction,
            phase_start: 0,
            phase_length: None,
            step_time: Duration::ZERO,
            actions: Arc::new(Mutex::new(Vec::new())),
        }
    }

    fn reinscribe(&mut self) {
        self.packing = inscribe(&self.reference, self.family, self.eta, 1).unwrap();
        self.start(PhaseName::Compaction);
    }

    fn start(&mut self, phase: PhaseName) {
        self.phase = phase;
        self.phase_start = self.step;
    }
}

impl Engine for TestEngine {
    fn step(&mut self) -> StepReport {
        if !self.step_time.is_zero() {
            std::thread::sleep(self.step_time);
        }
        self.step += 1;
        for (i, a) in self.packing.angles.iter_mut().enumerate() {
            *a += 1e-3 * (i % 7) as Real;
        }
        StepReport {
            step: self.step,
            iterations: 10 + (self.step % 5) as u32,
            residual: 1e-4 / (1 + self.step) as Real,
            converged: true,
            contacts: 2 * self.packing.shapes.len(),
            ..Default::default()
        }
    }

    fn apply(&mut self, a: Action) -> Result<(), String> {
        self.actions.lock().unwrap().push(a);
        match a {
            Action::SetEta(e) => {
                if !self.family.accepts(e) {
                    return Err(format!(
                        "η = {e} is outside {}",
                        self.family.eta_range_text()
                    ));
                }
                self.eta = e;
                self.reinscribe();
            }
            Action::SetFamily(f) => {
                self.family = f;
                if !f.accepts(self.eta) {
                    self.eta = f.default_eta();
                }
                self.reinscribe();
            }
            Action::Compact => self.start(PhaseName::Compaction),
            Action::Shear => self.start(PhaseName::Shear),
            Action::StartPhase(p) => self.start(PhaseName::of(p.kind)),
            Action::SetMethod(m) => {
                self.method = m;
                self.knobs = match m {
                    MethodKind::Cd => cd_knobs(),
                    MethodKind::Md => vec![(Knob::TimeStep, 0.05), (Knob::Stiffness, 1e4)],
                };
            }
            Action::SetKnob(k, v) => match self.knobs.iter_mut().find(|e| e.0 == k) {
                Some(e) => e.1 = v,
                None => return Err(format!("{} has no {}", self.method.name(), k.name())),
            },
        }
        Ok(())
    }

    fn snapshot(&self) -> Snapshot {
        let shear = self.phase == PhaseName::Shear;
        let q = if shear {
            1e-3 * (self.step - self.phase_start) as Real
        } else {
            0.0
        };
        Snapshot {
            step: self.step,
            time: self.step as Real * 2e-3,
            family: self.family,
            eta: self.eta,
            method: self.method,
            phase: self.phase,
            phase_done: self.phase_done(),
            shapes: self.packing.shapes.clone(),
            positions: self.packing.centres.clone(),
            angles: self.packing.angles.clone(),
            frame_min: Vec2::zeros(),
            frame_max: Vec2::new(self.packing.width, self.packing.height),
            report: StepReport {
                step: self.step,
                iterations: 10 + (self.step % 5) as u32,
                residual: 1e-4,
                converged: true,
                ..Default::default()
            },
            strains: Strains {
                yy: q,
                q,
                ..Default::default()
            },
            inertial_number: if shear { 1e-3 } else { 0.0 },
            time_step: 2e-3,
            knobs: self.knobs.clone(),
            velocities: vec![Vec2::zeros(); self.packing.shapes.len()],
            spins: vec![0.0; self.packing.shapes.len()],
            friction: None,
        }
    }

    fn gauges(&mut self) -> Gauges {
        let t = self.step as Real;
        Gauges {
            sin_phi: 0.25 + 0.1 * (t * 0.01).sin(),
            sin_phi_walls: 0.24 + 0.1 * (t * 0.01).sin(),
            packing_fraction: self.packing.packing_fraction(),
            z: 3.5 + 0.5 * (t * 0.003).sin(),
            zc: 4.5,
            mobilization: Some(0.3),
            ..Default::default()
        }
    }

    fn phase_done(&self) -> bool {
        self.phase_length
            .is_some_and(|l| self.step - self.phase_start >= l)
    }
}

// ------------------------------------------------------------------ helpers

fn demo_model() -> Model {
    let scene = Scene::builtin("demo").unwrap();
    Model::new(&scene, &WorkerSettings::default())
}

/// The screen of a test backend as text, rows joined by newlines.
fn screen(t: &Terminal<TestBackend>) -> String {
    let buf = t.backend().buffer();
    let w = buf.area.width as usize;
    buf.content()
        .chunks(w)
        .map(|row| row.iter().map(|c| c.symbol()).collect::<String>())
        .collect::<Vec<_>>()
        .join("\n")
}

fn draw(m: &Model, w: u16, h: u16) -> Terminal<TestBackend> {
    let mut t = Terminal::new(TestBackend::new(w, h)).unwrap();
    t.draw(|f| ui::view(m, f)).unwrap();
    t
}

fn sent(m: &Model) -> Vec<Command> {
    m.outbox
        .iter()
        .filter_map(|e| match e {
            Effect::Send(c) => Some(*c),
            _ => None,
        })
        .collect()
}

fn key(c: KeyCode) -> Event {
    Event::Key(KeyEvent::new(c, KeyModifiers::NONE))
}

fn ch(c: char) -> Event {
    let m = if c.is_ascii_uppercase() || "?{}+".contains(c) {
        KeyModifiers::SHIFT
    } else {
        KeyModifiers::NONE
    };
    Event::Key(KeyEvent::new(KeyCode::Char(c), m))
}

fn press(m: &mut Model, ev: Event) {
    let msg = ui::message_of(&ev).unwrap_or_else(|| panic!("no message for {ev:?}"));
    app::update(m, msg);
}

/// Waits for the worker's next update and feeds it to the model.
/// Waits for the picture being written aside and takes its result into the model.
fn wait_written(m: &mut Model, w: &Worker) {
    let t = Instant::now();
    loop {
        if let Some(r) = w.take_written() {
            app::update(m, Message::PngWritten(r));
            return;
        }
        assert!(
            t.elapsed() < Duration::from_secs(20),
            "the picture never came"
        );
        std::thread::sleep(Duration::from_millis(2));
    }
}

fn wait_update(m: &mut Model, w: &Worker) -> WorkerUpdate {
    let t = Instant::now();
    loop {
        if let Some(u) = w.take() {
            app::update(m, Message::Worker(Box::new(u.clone())));
            return u;
        }
        assert!(
            t.elapsed() < Duration::from_secs(10),
            "no update from the worker"
        );
        std::thread::sleep(Duration::from_millis(2));
    }
}

fn event_of(k: Key) -> Event {
    match k {
        Key::Char(c) => ch(c),
        Key::Ctrl(c) => Event::Key(KeyEvent::new(KeyCode::Char(c), KeyModifiers::CONTROL)),
        Key::Up => key(KeyCode::Up),
        Key::Down => key(KeyCode::Down),
        Key::Left => key(KeyCode::Left),
        Key::Right => key(KeyCode::Right),
        Key::Esc => key(KeyCode::Esc),
        Key::Home => key(KeyCode::Home),
        Key::End => key(KeyCode::End),
        Key::PageUp => key(KeyCode::PageUp),
        Key::PageDown => key(KeyCode::PageDown),
    }
}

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

// ------------------------------------------------------------------ the screen

fn running_model(n: usize) -> (Model, Worker, Arc<Mutex<Vec<Action>>>) {
    let mut m = demo_model();
    let e = TestEngine::new(n, Family::Trimer, 0.3);
    let actions = Arc::clone(&e.actions);
    let w = Worker::spawn(e, WorkerSettings::default());
    wait_update(&mut m, &w);
    (m, w, actions)
}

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

/// The help screen `s` (drawn at `size` = columns × rows) shows every key of `map`
/// with its description.
fn assert_lists_keys(s: &str, map: &[ui::keys::Binding], size: (u16, u16)) {
    let (cols, rows) = size;
    for b in map {
        assert!(
            s.contains(b.label),
            "{cols}×{rows}: no key {:?} in\n{s}",
            b.label
        );
        assert!(
            s.contains(b.description),
            "{cols}×{rows}: no {:?} in\n{s}",
            b.description
        );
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

/// Events from a script: each item is an event, or a pause during which the loop
/// sees only timeouts. Records when each event was handed over and when the loop
/// came back for the next one (after handling and redrawing).
struct Script {
    items: VecDeque<Option<Event>>,
    pause: Duration,
    pause_until: Option<Instant>,
    handed: Vec<Instant>,
    returns: Vec<Instant>,
    calls: u64,
}

impl Script {
    fn new(items: Vec<Option<Event>>, pause: Duration) -> Script {
        Script {
            items: items.into(),
            pause,
            pause_until: None,
            handed: Vec::new(),
            returns: Vec::new(),
            calls: 0,
        }
    }
}

impl Events for Script {
    fn next(&mut self, timeout: Duration) -> std::io::Result<Option<Event>> {
        self.calls += 1;
        if self.handed.len() > self.returns.len() {
            self.returns.push(Instant::now());
        }
        if let Some(until) = self.pause_until {
            if Instant::now() < until {
                std::thread::sleep(timeout.min(until - Instant::now()));
                return Ok(None);
            }
            self.pause_until = None;
        }
        match self.items.pop_front() {
            Some(Some(ev)) => {
                self.handed.push(Instant::now());
                Ok(Some(ev))
            }
            Some(None) => {
                self.pause_until = Some(Instant::now() + self.pause);
                std::thread::sleep(timeout.min(self.pause));
                Ok(None)
            }
            None => Ok(Some(ch('q'))),
        }
    }
}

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

/// The engine's state as the worker would send it.
fn update_of(e: &mut TestEngine) -> WorkerUpdate {
    let snapshot = e.snapshot();
    let q = snapshot.strains.q;
    let gauges = e.gauges();
    WorkerUpdate {
        chart: vec![(q, gauges.sin_phi)],
        chart_walls: vec![(q, gauges.sin_phi_walls)],
        snapshot,
        gauges,
        ms_per_step: 1.0,
        batch_steps: 1,
        capped_share: 0.0,
        running: true,
        phase_done: false,
        commands_seen: 0,
        chart_reset: false,
        notes: Vec::new(),
        position: None,
        overlay: None,
    }
}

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

// ------------------------------------------------------------------ the layering rule

#[test]
fn nothing_in_app_imports_a_terminal_crate() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src/app");
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        let text = std::fs::read_to_string(&path).unwrap();
        for forbidden in ["ratatui", "crossterm", "crate::ui"] {
            let used = text
                .lines()
                .filter(|l| !l.trim_start().starts_with("//"))
                .any(|l| l.contains(forbidden));
            assert!(!used, "{} uses {forbidden}", path.display());
        }
    }
}

// ------------------------------------------------------------------ failures

/// An engine that panics at its third step.
struct Panicking(TestEngine);

impl Engine for Panicking {
    fn step(&mut self) -> StepReport {
        let r = self.0.step();
        assert!(r.step < 3, "engine failure at step {}", r.step);
        r
    }
    fn apply(&mut self, a: Action) -> Result<(), String> {
        self.0.apply(a)
    }
    fn snapshot(&self) -> Snapshot {
        self.0.snapshot()
    }
    fn gauges(&mut self) -> Gauges {
        self.0.gauges()
    }
    fn phase_done(&self) -> bool {
        false
    }
}

#[test]
fn a_panic_in_the_engine_stops_the_loop_with_its_message() {
    let mut m = demo_model();
    let w = Worker::spawn(
        Panicking(TestEngine::new(50, Family::Disk, 0.0)),
        WorkerSettings::default(),
    );
    let mut t = Terminal::new(TestBackend::new(80, 24)).unwrap();
    let mut script = Script::new(vec![None; 50], Duration::from_millis(20));
    let _one_loop = one_ui_loop();
    let err = ui::run(&mut t, &mut m, &w, &mut script, &RunOptions::default()).unwrap_err();
    let text = err.to_string();
    assert!(
        text.contains("the simulation panicked") && text.contains("engine failure at step 3"),
        "{text}"
    );
}

#[test]
fn without_a_terminal_explore_says_so_and_exits_with_2() {
    for args in [
        &["explore"][..],
        &[][..],
        &["explore", "--family", "C", "-n", "500"][..],
    ] {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_grains"))
            .args(args)
            .stdin(std::process::Stdio::null())
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains("needs an interactive terminal")
                && err.contains("grains run")
                && err.contains("grains pack --png"),
            "{err}"
        );
        assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    }
    // Bad input is named before the terminal is looked at.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_grains"))
        .args(["explore", "--family", "B", "--eta", "1.2"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("0 ≤ η < 1"));
}

#[test]
fn the_end_of_a_phase_is_announced_with_what_to_do_next() {
    let mut m = demo_model();
    let mut e = TestEngine::new(100, Family::Trimer, 0.3);
    e.phase_length = Some(30);
    let w = Worker::spawn(e, WorkerSettings::default());
    let t = Instant::now();
    while !m.latest.as_ref().is_some_and(|l| l.phase_done) {
        assert!(t.elapsed() < Duration::from_secs(5));
        wait_update(&mut m, &w);
    }
    let l = m.latest.as_ref().unwrap();
    assert_eq!(l.snapshot.step, 30, "the worker stops stepping at the end");
    assert!(!l.running);
    let st = m.status.as_ref().unwrap().text.clone();
    assert!(
        st.contains("compaction reached its end at step 30") && st.contains("s shears"),
        "{st}"
    );
    let s = screen(&draw(&m, 120, 40));
    assert!(s.contains("compaction (done)"), "{s}");
}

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

// ------------------------------------------------------------------ the η map

/// The update that ends a shear at vertical strain `yy` (the model's chart holds the
/// curve already).
fn shear_end(e: &mut TestEngine, yy: Real, done: bool) -> Message {
    let mut up = update_of(e);
    up.chart.clear();
    up.snapshot.phase = PhaseName::Shear;
    up.snapshot.strains.yy = yy;
    up.phase_done = done;
    Message::Worker(Box::new(up))
}

#[test]
fn completed_shears_join_the_eta_map_and_j_jumps_to_the_selected_point() {
    let mut e = TestEngine::new(50, Family::Trimer, 0.3);
    let mut m = demo_model();
    // A curve rising to a plateau of 0.4 over its last two thirds.
    m.chart = (0..=90)
        .map(|i| {
            let q = i as f64 * 1e-3;
            (q, if q > 0.03 { 0.4 } else { q * 10.0 })
        })
        .collect();
    app::update(&mut m, shear_end(&mut e, 0.1, true));
    assert_eq!(m.eta_map.points.len(), 1);
    let p = m.eta_map.points[0].clone();
    assert!((p.sin_phi_star - 0.4).abs() < 1e-12, "{p:?}");
    assert_eq!((p.family, p.eta), (Family::Trimer, 0.3));
    // The demo shears to 10 %, below the benchmark's 30 %: drawn apart.
    assert_eq!(p.origin, Origin::LiveShort);
    // The same shear's later updates add nothing; a new one to the final strain does.
    app::update(&mut m, shear_end(&mut e, 0.1, true));
    assert_eq!(m.eta_map.points.len(), 1);
    app::update(&mut m, shear_end(&mut e, 0.2, false));
    app::update(&mut m, shear_end(&mut e, 0.3, true));
    assert_eq!(m.eta_map.points.len(), 2);
    assert_eq!(m.eta_map.points[1].origin, Origin::Live);

    // e shows the map in place of the shear curve.
    assert!(!m.eta_map.visible);
    press(&mut m, ch('e'));
    assert!(m.eta_map.visible);
    assert!(screen(&draw(&m, 120, 40)).contains("sin φ* against η"));
    press(&mut m, ch('e'));
    assert!(!screen(&draw(&m, 120, 40)).contains("sin φ* against η"));

    // > selects in (family, η) order; j takes the point's method, family and η.
    m.eta_map.points.push(MapPoint {
        family: Family::RoundedRectangle,
        eta: 0.4,
        method: MethodKind::Md,
        sin_phi_star: 0.5,
        rho: Some(0.8),
        origin: Origin::Sweep,
    });
    m.eta_map.selected = None;
    for _ in 0..3 {
        press(&mut m, ch('>'));
    }
    assert_eq!(
        m.eta_map.selected_point().unwrap().family,
        Family::RoundedRectangle
    );
    m.outbox.clear();
    press(&mut m, ch('j'));
    assert_eq!(
        sent(&m),
        vec![
            Command::Apply(Action::SetMethod(MethodKind::Md)),
            Command::Apply(Action::SetFamily(Family::RoundedRectangle)),
            Command::Apply(Action::SetEta(0.4)),
        ]
    );
    press(&mut m, ch('<'));
    assert_eq!(m.eta_map.selected_point().unwrap().family, Family::Trimer);
}

// ------------------------------------------------------------------ convergence

#[test]
fn the_status_line_warns_when_over_1_percent_of_the_last_seconds_steps_hit_the_cap() {
    let mut e = TestEngine::new(50, Family::Disk, 0.0);
    let mut m = demo_model();
    for (share, warned) in [(0.0, false), (0.01, false), (0.05, true)] {
        let mut up = update_of(&mut e);
        up.capped_share = share;
        app::update(&mut m, Message::Worker(Box::new(up)));
        let t = draw(&m, 120, 40);
        let text = screen(&t);
        assert_eq!(text.contains("% at cap"), warned, "share {share}:\n{text}");
        if warned {
            assert!(text.contains("5 % at cap"), "{text}");
            let buf = t.backend().buffer();
            let w = buf.area.width as usize;
            let at = buf
                .content()
                .chunks(w)
                .flat_map(|row| row.iter())
                .position(|c| c.symbol() == "%")
                .unwrap();
            // The warning is in the warning colour, not the plain text's.
            let cell = &buf.content()[at];
            assert_eq!(cell.fg, ratatui::style::Color::Yellow, "{cell:?}");
        }
    }
}

/// Events that raise `signal` in this process after a few quiet ticks, then stay quiet
/// (falling back to `q` after far more ticks than a quit takes, so that a loop that
/// ignores the signal fails the test instead of hanging it).
struct RaiseAfter {
    signal: i32,
    calls: u32,
}

impl Events for RaiseAfter {
    fn next(&mut self, timeout: Duration) -> std::io::Result<Option<Event>> {
        self.calls += 1;
        if self.calls == 3 {
            // SAFETY: raising a signal whose handler only stores to an atomic.
            unsafe {
                libc::raise(self.signal);
            }
        }
        if self.calls > 300 {
            return Ok(Some(ch('q')));
        }
        std::thread::sleep(timeout.min(Duration::from_millis(5)));
        Ok(None)
    }
}

#[test]
fn sigterm_and_sighup_quit_the_explorer_as_q_does() {
    ui::signals::catch_quit_signals();
    for signal in [libc::SIGTERM, libc::SIGHUP] {
        let mut m = demo_model();
        let w = Worker::spawn(
            TestEngine::new(100, Family::Trimer, 0.3),
            WorkerSettings::default(),
        );
        let mut t = Terminal::new(TestBackend::new(120, 40)).unwrap();
        let mut events = RaiseAfter { signal, calls: 0 };
        let _one_loop = one_ui_loop();
        ui::run(&mut t, &mut m, &w, &mut events, &RunOptions::default()).unwrap();
        assert!(m.quit);
        assert!(
            events.calls < 10,
            "{}: the loop quit only after {} ticks (by the fallback q)",
            ui::signals::name(signal),
            events.calls
        );
    }
    // The rest of this test process is killed by SIGTERM as usual.
    ui::signals::restore_default_signals();
}

/// Keys pressed faster than the worker answers apply in order to the latest state:
/// a burst of ↑ and ↓, with the worker's updates arriving in between, records each η
/// once, in order (a stale update used to reset the model's η, so quick keys repeated
/// values: `SetEta 0.4, 0.4, 0.35, 0.35 …`).
#[test]
fn a_burst_of_keys_applies_in_order_to_the_latest_state() {
    let (mut m, w, actions) = running_model(100);
    let dir = std::path::Path::new(".");
    let mut keys = vec![KeyCode::Up; 4];
    keys.extend(vec![KeyCode::Down; 9]);
    for (i, k) in keys.into_iter().enumerate() {
        press(&mut m, key(k));
        app::perform(&mut m, &w, dir);
        if i % 3 == 1 {
            // An update computed before the last keys were seen arrives now.
            if let Some(u) = w.take() {
                app::update(&mut m, Message::Worker(Box::new(u)));
            }
        }
    }
    let t = Instant::now();
    while actions.lock().unwrap().len() < 13 {
        assert!(
            t.elapsed() < Duration::from_secs(10),
            "{:?}",
            actions.lock()
        );
        wait_update(&mut m, &w);
    }
    let got: Vec<Action> = actions.lock().unwrap().clone();
    let want: Vec<Action> = [
        0.35, 0.4, 0.45, 0.5, 0.45, 0.4, 0.35, 0.3, 0.25, 0.2, 0.15, 0.1, 0.05,
    ]
    .into_iter()
    .map(Action::SetEta)
    .collect();
    assert_eq!(got.len(), want.len(), "{got:?}");
    for (g, w) in got.iter().zip(&want) {
        match (g, w) {
            (Action::SetEta(a), Action::SetEta(b)) => assert!((a - b).abs() < 1e-12, "{got:?}"),
            _ => panic!("{got:?}"),
        }
    }
    wait_update(&mut m, &w);
    assert!((m.eta - 0.05).abs() < 1e-12, "model η {}", m.eta);
}

/// Serialises the tests that run `ui::run`: the loop takes any quit signal the process
/// received, so the signal test must not have its signal taken by another test's loop.
fn one_ui_loop() -> std::sync::MutexGuard<'static, ()> {
    static LOOP: Mutex<()> = Mutex::new(());
    LOOP.lock().unwrap_or_else(|e| e.into_inner())
}
