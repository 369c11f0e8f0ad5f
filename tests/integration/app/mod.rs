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

mod keys;
mod replay;
mod screen;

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

fn running_model(n: usize) -> (Model, Worker, Arc<Mutex<Vec<Action>>>) {
    let mut m = demo_model();
    let e = TestEngine::new(n, Family::Trimer, 0.3);
    let actions = Arc::clone(&e.actions);
    let w = Worker::spawn(e, WorkerSettings::default());
    wait_update(&mut m, &w);
    (m, w, actions)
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
    // Up to 10 s for the engine's third step on a loaded machine (the loop stops at
    // the panic, so a quick machine does not wait that long).
    let mut script = Script::new(vec![None; 500], Duration::from_millis(20));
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
