//! The worker thread: it owns the [`Engine`], steps it, applies the UI's commands
//! between steps, and publishes the newest state into a one-slot mailbox.
//!
//! The UI never waits on physics: it sends [`Command`]s over a channel (never
//! blocking) and takes the newest [`WorkerUpdate`] when it draws. Updates coalesce —
//! only the newest snapshot matters — but the chart points and the action results of
//! the updates it replaces are kept, so no point of the sin φ curve and no refusal is
//! lost. The worker runs at most `speed` steps per frame period and checks its
//! commands between steps, so a key reaches the simulation after at most one step; a
//! command handled between batches is published at once, and the next batch waits for
//! the end of the period (so a replay shows the frame it was sent to before playing on,
//! and the pace stays the one asked for). A batch is one run of the run loop
//! ([`drive`]): until `speed` steps, the end of the period or the phase's end, or a
//! command waiting (an observer that looks at the channel after each step). This
//! module knows nothing about terminals.

use super::engine::{Engine, Position};
use super::picture::PngJob;
use crate::measure::Gauges;
use crate::render::overlay::StateOverlay;
use crate::sim::run::{DriveError, Observer, StepError, Stepper, Until, drive};
use crate::sim::{Action, PhaseName, Snapshot};
use crate::solver::StepReport;
use std::collections::VecDeque;
use std::convert::Infallible;
use std::ops::ControlFlow;
use std::path::PathBuf;
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender, TryRecvError};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// What the UI asks of the worker.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Command {
    /// Apply an action to the engine.
    Apply(Action),
    /// Stop (`true`) or resume (`false`) stepping.
    Pause(bool),
    /// Steps per frame period.
    Speed(u32),
    /// The frame period (a replay plays one frame per period at low speeds).
    Period(Duration),
    /// Show this recorded frame ([`Engine::seek`]).
    Seek(usize),
    /// Bring the recorded session up to date on disk ([`Engine::save`]).
    SaveSession,
    /// Compute the overlay ([`Engine::overlay`]) with every update (`true`), or not:
    /// only the colour modes other than the family's and the inspector need it, and at
    /// thousands of grains it costs milliseconds per update.
    Overlay(bool),
    /// Stop the thread.
    Quit,
}

/// What became of an action, reported back to the UI.
#[derive(Clone, Debug, PartialEq)]
pub enum Note {
    /// The engine accepted the action.
    Applied(Action),
    /// The engine refused the action, saying why.
    Refused(Action, String),
    /// Stepping stopped because of numerical trouble, or the recording failed.
    Trouble(String),
    /// The session was brought up to date on disk: its folder, or why not.
    Saved(Result<std::path::PathBuf, String>),
}

/// The worker's newest state, as the UI receives it.
#[derive(Clone, Debug)]
pub struct WorkerUpdate {
    /// The state.
    pub snapshot: Snapshot,
    /// Its gauges.
    pub gauges: Gauges,
    /// Mean wall-clock time per step over the last batch (ms); 0 if none was run.
    pub ms_per_step: f64,
    /// Steps in the last batch.
    pub batch_steps: u32,
    /// Share of the steps of the last second that ended at the solver's iteration cap
    /// before its tolerance (CD; 0 for MD and when no step ran).
    pub capped_share: f64,
    /// True while the worker is stepping (not paused, phase not done, not stopped).
    pub running: bool,
    /// True if the phase has met its end criterion.
    pub phase_done: bool,
    /// Number of commands the worker had handled when it made this update.
    pub commands_seen: u64,
    /// New points (εq, sin φ) of the shear curve since the previous update taken.
    pub chart: Vec<(f64, f64)>,
    /// The same for sin φ from the walls' forces.
    pub chart_walls: Vec<(f64, f64)>,
    /// True if the curve restarted (a new phase, packing or method) since the previous
    /// update taken: the UI drops its old points.
    pub chart_reset: bool,
    /// Results of actions since the previous update taken.
    pub notes: Vec<Note>,
    /// Where a recording's playback is ([`Engine::position`]); `None` when live.
    pub position: Option<Position>,
    /// The state's pressures, rattlers, contacts and forces (for the colour modes and
    /// the inspector), if the engine has them.
    pub overlay: Option<StateOverlay>,
}

/// Settings of the worker loop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WorkerSettings {
    /// Steps per frame period at most.
    pub speed: u32,
    /// The frame period: the worker publishes at least this often while it steps
    /// (default 40 ms: 25 updates a second, more than the eye needs).
    pub frame: Duration,
    /// Start paused.
    pub paused: bool,
}

impl Default for WorkerSettings {
    fn default() -> Self {
        WorkerSettings {
            speed: 20,
            frame: Duration::from_millis(40),
            paused: false,
        }
    }
}

#[derive(Default)]
struct Mailbox {
    latest: Option<WorkerUpdate>,
    dead: Option<String>,
}

/// A picture's path once written, or why it was not.
type Written = Result<PathBuf, String>;

/// The handle the UI holds: send commands, take the newest update.
///
/// Dropping it stops the thread (after the step in progress) and joins it, and waits
/// for the pictures being written.
pub struct Worker {
    commands: Sender<Command>,
    mailbox: Arc<Mutex<Mailbox>>,
    handle: Option<JoinHandle<()>>,
    /// Pictures written aside ([`Worker::write_aside`]): their results, and their
    /// threads, joined when the worker is dropped.
    written: (Sender<Written>, Receiver<Written>),
    writers: Mutex<Vec<JoinHandle<()>>>,
}

impl Worker {
    /// Starts the worker thread; it takes ownership of the engine and publishes the
    /// initial state at once.
    pub fn spawn<E: Engine>(engine: E, settings: WorkerSettings) -> Worker {
        let (tx, rx) = mpsc::channel();
        let mailbox = Arc::new(Mutex::new(Mailbox::default()));
        let mb = Arc::clone(&mailbox);
        let handle = std::thread::Builder::new()
            .name(THREAD_NAME.into())
            .spawn(move || {
                let inner = Arc::clone(&mb);
                let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(move || {
                    Loop::new(engine, settings, rx, inner).run()
                }));
                if let Err(p) = result {
                    let why = take_panic_report().unwrap_or_else(|| {
                        p.downcast_ref::<&str>()
                            .map(|s| s.to_string())
                            .or_else(|| p.downcast_ref::<String>().cloned())
                            .unwrap_or_else(|| "unknown cause".into())
                    });
                    lock(&mb).dead = Some(format!("the simulation panicked: {why}"));
                }
            })
            .ok();
        if handle.is_none() {
            lock(&mailbox).dead = Some("cannot start the simulation thread".into());
        }
        Worker {
            commands: tx,
            mailbox,
            handle,
            written: mpsc::channel(),
            writers: Mutex::new(Vec::new()),
        }
    }

    /// Paints and writes a PNG on a thread of its own, so that the explorer goes on
    /// meanwhile (a picture of 5 000 grains takes most of a second); the result comes
    /// back through [`Worker::take_written`]. Dropping the worker waits for it, so
    /// that quitting never leaves a picture half written.
    pub fn write_aside(&self, job: PngJob) {
        let tx = self.written.0.clone();
        let spawned = std::thread::Builder::new()
            .name("grains-png".into())
            .spawn(move || {
                let _ = tx.send(job.write());
            });
        match spawned {
            Ok(h) => {
                let mut writers = self.writers.lock().unwrap_or_else(|e| e.into_inner());
                writers.retain(|h| !h.is_finished());
                writers.push(h);
            }
            Err(e) => {
                let _ = self.written.0.send(Err(format!(
                    "cannot start a thread to write the picture: {e}"
                )));
            }
        }
    }

    /// The result of a picture written aside, if one finished since the last call.
    pub fn take_written(&self) -> Option<Written> {
        self.written.1.try_recv().ok()
    }

    /// Sends a command; never blocks (a dead worker ignores it, see [`Worker::dead`]).
    pub fn send(&self, c: Command) {
        let _ = self.commands.send(c);
    }

    /// Takes the newest update, if one arrived since the last call.
    pub fn take(&self) -> Option<WorkerUpdate> {
        lock(&self.mailbox).latest.take()
    }

    /// Why the worker died, if it did (a panic in the engine).
    pub fn dead(&self) -> Option<String> {
        lock(&self.mailbox).dead.clone()
    }
}

impl Drop for Worker {
    fn drop(&mut self) {
        let _ = self.commands.send(Command::Quit);
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
        let writers = std::mem::take(self.writers.get_mut().unwrap_or_else(|e| e.into_inner()));
        for h in writers {
            let _ = h.join();
        }
    }
}

/// The name of the worker thread.
pub const THREAD_NAME: &str = "grains-simulation";

static PANIC_REPORT: Mutex<Option<String>> = Mutex::new(None);

fn take_panic_report() -> Option<String> {
    PANIC_REPORT
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .take()
}

/// Makes a panic in the worker thread quiet: instead of the installed panic hook
/// (which, in the terminal app, restores the terminal while the UI still draws), its
/// message and place are kept for the UI, which stops and reports them. Panics in
/// any other thread go to the hook installed before. Call once, after the terminal
/// set-up has installed its hook.
pub fn quiet_worker_panics() {
    let previous = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        if std::thread::current().name() == Some(THREAD_NAME) {
            let place = info
                .location()
                .map(|l| format!(" (at {}:{})", l.file(), l.line()))
                .unwrap_or_default();
            let what = info
                .payload()
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| info.payload().downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown cause".into());
            *PANIC_REPORT.lock().unwrap_or_else(|e| e.into_inner()) = Some(what + &place);
        } else {
            previous(info);
        }
    }));
}

fn lock(m: &Mutex<Mailbox>) -> std::sync::MutexGuard<'_, Mailbox> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

struct Loop<E> {
    engine: E,
    settings: WorkerSettings,
    rx: Receiver<Command>,
    mailbox: Arc<Mutex<Mailbox>>,
    pending: VecDeque<Command>,
    running: bool,
    stopped: bool,
    seen: u64,
    notes: Vec<Note>,
    chart_reset: bool,
    last_phase: Option<PhaseName>,
    /// The batches of the last second: (start, steps, steps at the iteration cap).
    recent: VecDeque<(Instant, u32, u32)>,
    /// Whether updates carry the overlay ([`Command::Overlay`]).
    overlay: bool,
}

impl<E: Engine> Loop<E> {
    fn new(
        engine: E,
        settings: WorkerSettings,
        rx: Receiver<Command>,
        mailbox: Arc<Mutex<Mailbox>>,
    ) -> Self {
        Loop {
            engine,
            running: !settings.paused,
            settings,
            rx,
            mailbox,
            pending: VecDeque::new(),
            stopped: false,
            seen: 0,
            notes: Vec::new(),
            chart_reset: true,
            last_phase: None,
            recent: VecDeque::new(),
            overlay: false,
        }
    }

    fn stepping(&self) -> bool {
        self.running && !self.stopped && !self.engine.phase_done()
    }

    /// Handles one command; false on `Quit`.
    fn handle(&mut self, c: Command) -> bool {
        self.seen += 1;
        match c {
            Command::Quit => return false,
            Command::Pause(p) => self.running = !p,
            Command::Speed(s) => self.settings.speed = s.max(1),
            Command::Period(d) => self.settings.frame = d.max(Duration::from_millis(1)),
            Command::Seek(i) => {
                if let Err(why) = self.engine.seek(i) {
                    self.notes.push(Note::Trouble(why));
                }
            }
            Command::Overlay(on) => self.overlay = on,
            Command::SaveSession => {
                let r = self.engine.save();
                self.notes.push(Note::Saved(r));
            }
            Command::Apply(a) => {
                match self.engine.apply(a) {
                    Ok(()) => {
                        self.notes.push(Note::Applied(a));
                        // A new packing, phase or method starts a new curve; a knob
                        // does not.
                        if !matches!(a, Action::SetKnob(..)) {
                            self.chart_reset = true;
                            self.stopped = false;
                        }
                    }
                    Err(why) => self.notes.push(Note::Refused(a, why)),
                }
            }
        }
        true
    }

    /// Takes every command already waiting; false on `Quit`.
    fn drain(&mut self) -> bool {
        loop {
            match self.rx.try_recv() {
                Ok(c) => self.pending.push_back(c),
                Err(TryRecvError::Empty) => break,
                Err(TryRecvError::Disconnected) => return false,
            }
        }
        while let Some(c) = self.pending.pop_front() {
            if !self.handle(c) {
                return false;
            }
        }
        true
    }

    fn publish(&mut self, ms_per_step: f64, batch_steps: u32) {
        if let Some(n) = self.engine.take_notice() {
            self.notes.push(Note::Trouble(n));
        }
        let snapshot = self.engine.snapshot();
        let gauges = self.engine.gauges();
        let phase_done = self.engine.phase_done();
        if self.last_phase != Some(snapshot.phase) {
            self.chart_reset = true;
            self.last_phase = Some(snapshot.phase);
        }
        let mut chart = Vec::new();
        let mut chart_walls = Vec::new();
        if let Some(whole) = self.engine.chart() {
            // The engine knows the whole curve: it replaces what the UI has.
            chart = whole;
            chart_walls = self.engine.chart_walls().unwrap_or_default();
            self.chart_reset = true;
        } else if snapshot.phase == PhaseName::Shear {
            chart.push((snapshot.strains.q, gauges.sin_phi));
            chart_walls.push((snapshot.strains.q, gauges.sin_phi_walls));
        }
        let position = self.engine.position();
        let overlay = if self.overlay {
            self.engine.overlay()
        } else {
            None
        };
        let (steps, capped) = self.recent.iter().fold((0u64, 0u64), |(a, b), &(_, s, u)| {
            (a + u64::from(s), b + u64::from(u))
        });
        let mut up = WorkerUpdate {
            snapshot,
            gauges,
            ms_per_step,
            batch_steps,
            capped_share: if steps > 0 {
                capped as f64 / steps as f64
            } else {
                0.0
            },
            running: self.running && !self.stopped && !phase_done,
            phase_done,
            commands_seen: self.seen,
            chart,
            chart_walls,
            chart_reset: std::mem::take(&mut self.chart_reset),
            notes: std::mem::take(&mut self.notes),
            position,
            overlay,
        };
        let mut mb = lock(&self.mailbox);
        if let Some(old) = mb.latest.take() {
            if !up.chart_reset {
                let mut pts = old.chart;
                pts.append(&mut up.chart);
                up.chart = pts;
                let mut pts = old.chart_walls;
                pts.append(&mut up.chart_walls);
                up.chart_walls = pts;
            }
            up.chart_reset |= old.chart_reset;
            let mut notes = old.notes;
            notes.append(&mut up.notes);
            up.notes = notes;
        }
        mb.latest = Some(up);
    }

    fn run(mut self) {
        self.publish(0.0, 0);
        // When the next batch may start: a batch starts at most once per frame period.
        let mut next = Instant::now();
        let mut last_ms = 0.0;
        loop {
            let seen = self.seen;
            if !self.drain() {
                return;
            }
            let handled = self.seen != seen;
            if !self.stepping() {
                if handled || !self.notes.is_empty() || self.chart_reset {
                    self.publish(0.0, 0);
                }
                // Idle: wait for the next command without spinning.
                match self.rx.recv() {
                    Ok(c) => {
                        if !self.handle(c) {
                            return;
                        }
                        self.publish(0.0, 0);
                    }
                    Err(_) => return,
                }
                continue;
            }
            let now = Instant::now();
            if now < next {
                // Commands came in the middle of a period: show what they did now, and
                // step on when the period is over.
                if handled {
                    self.publish(last_ms, 0);
                }
                match self.rx.recv_timeout(next - now) {
                    Ok(c) => self.pending.push_back(c),
                    Err(RecvTimeoutError::Timeout) => {}
                    Err(RecvTimeoutError::Disconnected) => return,
                }
                continue;
            }
            let start = now;
            next = start + self.settings.frame;
            let mut batch = Batch {
                engine: &mut self.engine,
                steps: 0,
                unconverged: 0,
                last_step: 0,
            };
            let mut waiting = Waiting {
                rx: &self.rx,
                pending: &mut self.pending,
                disconnected: false,
            };
            let until = Until::steps(u64::from(self.settings.speed))
                .or_deadline(next)
                .or_phase_end();
            let ran = drive(&mut batch, until, &mut [&mut waiting]);
            let steps = batch.steps;
            self.recent.push_back((start, steps, batch.unconverged));
            while self
                .recent
                .front()
                .is_some_and(|(t, ..)| start.duration_since(*t) > Duration::from_secs(1))
            {
                self.recent.pop_front();
            }
            if waiting.disconnected {
                return;
            }
            match ran {
                Err(DriveError::Step(StepError::NonFinite { step })) => {
                    self.stopped = true;
                    self.notes.push(Note::Trouble(format!(
                        "non-finite values at step {step}: stepping stopped (change η, the \
                         method or a knob to go on)"
                    )));
                }
                Err(DriveError::Step(
                    e @ (StepError::Overlap { .. } | StepError::PackingFraction { .. }),
                )) => {
                    self.stopped = true;
                    self.notes.push(Note::Trouble(format!(
                        "{e}: stepping stopped (change η, the method or a knob to go on)"
                    )));
                }
                _ => {}
            }
            let elapsed = start.elapsed();
            let ms = elapsed.as_secs_f64() * 1e3 / steps.max(1) as f64;
            self.publish(ms, steps);
            last_ms = ms;
            if self.pending.is_empty()
                && let Some(rest) = next.checked_duration_since(Instant::now())
            {
                match self.rx.recv_timeout(rest) {
                    Ok(c) => self.pending.push_back(c),
                    Err(RecvTimeoutError::Timeout) => {}
                    Err(RecvTimeoutError::Disconnected) => return,
                }
            }
        }
    }
}

/// The engine as the run loop steps it in one batch, counting the steps.
struct Batch<'a, E> {
    engine: &'a mut E,
    steps: u32,
    unconverged: u32,
    last_step: u64,
}

impl<E: Engine> Stepper for Batch<'_, E> {
    fn step(&mut self) -> StepReport {
        // The whole step on a thread of the pool: its parallel stages then run there
        // in place, instead of each being handed to the pool from this thread and
        // waited for (one hand-over per step rather than one per stage).
        let engine = &mut *self.engine;
        let r = rayon::scope(|_| engine.step());
        self.steps += 1;
        self.unconverged += u32::from(!r.converged);
        self.last_step = r.step;
        r
    }

    /// The last report's step (0 before the first): a batch never drives to a step.
    fn current_step(&self) -> u64 {
        self.last_step
    }

    fn phase_ended(&self) -> bool {
        self.engine.phase_done()
    }

    fn trouble(&self) -> Option<StepError> {
        self.engine.trouble()
    }
}

/// Stops a batch after a step when a command is waiting, so that it is handled before
/// the next step; notes a closed channel (the UI is gone).
struct Waiting<'a> {
    rx: &'a Receiver<Command>,
    pending: &'a mut VecDeque<Command>,
    disconnected: bool,
}

impl<E: Engine> Observer<Batch<'_, E>, Infallible> for Waiting<'_> {
    fn observe(
        &mut self,
        _: &mut Batch<'_, E>,
        _: &StepReport,
    ) -> Result<ControlFlow<()>, Infallible> {
        Ok(match self.rx.try_recv() {
            Ok(c) => {
                self.pending.push_back(c);
                ControlFlow::Break(())
            }
            Err(TryRecvError::Empty) => ControlFlow::Continue(()),
            Err(TryRecvError::Disconnected) => {
                self.disconnected = true;
                ControlFlow::Break(())
            }
        })
    }
}
