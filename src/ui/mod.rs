//! The terminal side of the explorer, live or replaying a session: the views
//! ([`view`](mod@view)), the packing drawn in half-blocks ([`packing`]), the key map
//! ([`keys`], one table per mode) and the event loop ([`run`]), generic over the
//! ratatui `Backend` so tests drive it with `TestBackend`.
//!
//! The loop turns terminal events into `app::Message`s in one place ([`message_in`],
//! after the model's mode), hands them to `app::update`, carries out the effects, and
//! draws at a fixed tick
//! independent of the physics: it never waits on the simulation thread, so a key is
//! answered (and redrawn) at once however long a step takes. This module holds no
//! state of its own and computes no physics.

pub mod graphics;
pub mod keys;
pub mod output;
pub mod packing;
pub mod panels;
pub mod signals;
pub mod view;

pub use view::{MIN_SIZE, view, view_with};

use crate::app::{self, Message, Model, Worker};
use ratatui::Terminal;
use ratatui::backend::Backend;
use ratatui::crossterm::event::{self, Event};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// Where terminal events come from: the real terminal, or a script in tests.
pub trait Events {
    /// The next event, waiting at most `timeout`; `Ok(None)` if none came.
    fn next(&mut self, timeout: Duration) -> std::io::Result<Option<Event>>;
}

/// The real terminal's events, read by a thread of their own and handed over a
/// channel, so that the loop keeps its tick (and hears SIGTERM and SIGHUP) whatever
/// happens to the terminal. crossterm 0.29 reads a hung-up terminal forever: its
/// input loop retries a read that returns end of file without end, so a loop that
/// called it directly spun a core and ignored signals once the terminal went away.
/// The reader checks for the hang-up before it lets crossterm read, and reports it
/// as the SIGHUP it is.
#[derive(Debug)]
pub struct TerminalEvents {
    events: std::sync::mpsc::Receiver<std::io::Result<Event>>,
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
}

impl TerminalEvents {
    /// Starts the reader thread (it ends when this is dropped, within 50 ms).
    pub fn start() -> Self {
        use std::sync::atomic::Ordering;
        let (send, events) = std::sync::mpsc::channel();
        let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let stopped = stop.clone();
        let wait = Duration::from_millis(50);
        std::thread::Builder::new()
            .name("terminal input".into())
            .spawn(move || {
                while !stopped.load(Ordering::SeqCst) {
                    if signals::terminal_hung_up(wait) {
                        signals::note_hang_up();
                        return;
                    }
                    // Keys wait in the terminal, resizes in crossterm's signal pipe:
                    // ask crossterm without waiting either way.
                    let got = match event::poll(Duration::ZERO) {
                        Ok(true) => event::read().map(Some),
                        Ok(false) => Ok(None),
                        Err(e) => Err(e),
                    };
                    let failed = got.is_err();
                    if let Some(got) = got.transpose()
                        && (send.send(got).is_err() || failed)
                    {
                        return;
                    }
                }
            })
            .expect("the terminal input thread starts");
        TerminalEvents { events, stop }
    }
}

impl Drop for TerminalEvents {
    fn drop(&mut self) {
        self.stop.store(true, std::sync::atomic::Ordering::SeqCst);
    }
}

impl Events for TerminalEvents {
    fn next(&mut self, timeout: Duration) -> std::io::Result<Option<Event>> {
        use std::sync::mpsc::RecvTimeoutError;
        match self.events.recv_timeout(timeout) {
            Ok(got) => got.map(Some),
            Err(RecvTimeoutError::Timeout) => Ok(None),
            // The reader ended without an error: the terminal hung up, and the quit
            // it raised is taken at the top of the loop. Wait out the tick meanwhile.
            Err(RecvTimeoutError::Disconnected) => {
                std::thread::sleep(timeout);
                Ok(None)
            }
        }
    }
}

/// How the loop runs.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Period at which the loop looks for a new state (default 33 ms, so at most 30
    /// frames a second); a key is handled and redrawn at once.
    pub tick: Duration,
    /// Where PNG snapshots are written.
    pub dir: PathBuf,
    /// The writer thread of the terminal's output, if frames are written on one
    /// ([`output`]): a frame is drawn only once the last has been written.
    pub output: Option<output::OutputStatus>,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            tick: Duration::from_millis(33),
            dir: PathBuf::from("."),
            output: None,
        }
    }
}

/// Why the loop stopped other than by the user's wish.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// Drawing or reading the terminal failed.
    #[error("terminal: {0}")]
    Terminal(String),
    /// The simulation thread died.
    #[error("{0}")]
    Simulation(String),
}

/// The message a terminal event sends in the live explorer, if any (the key map;
/// resizes just redraw).
#[doc(hidden)]
pub fn message_of(ev: &Event) -> Option<Message> {
    message_in(ev, app::Mode::Live)
}

/// The message a terminal event sends in a mode, if any.
pub fn message_in(ev: &Event, mode: app::Mode) -> Option<Message> {
    match ev {
        Event::Key(k) => keys::Key::of(k).and_then(|key| keys::message_in(mode, key)),
        _ => None,
    }
}

/// The message a mouse event sends: a left click on the packing selects the grain
/// under it; anywhere else, nothing.
pub fn click_message(ev: &Event, m: &Model, screen: ratatui::layout::Size) -> Option<Message> {
    use ratatui::crossterm::event::{MouseButton, MouseEventKind};
    let Event::Mouse(me) = ev else { return None };
    if me.kind != MouseEventKind::Down(MouseButton::Left) {
        return None;
    }
    let area = ratatui::layout::Rect::new(0, 0, screen.width, screen.height);
    view::click_to_world(m, area, me.column, me.row).map(Message::SelectAt)
}

/// Frame statistics of a run, for measuring.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RunStats {
    /// Frames drawn.
    pub frames: u64,
    /// Total time spent drawing (view + backend), seconds.
    pub draw_seconds: f64,
    /// Longest single draw, seconds.
    pub max_draw_seconds: f64,
}

/// Runs the explorer until the user quits (`Ok`) or the simulation dies (`Err`).
pub fn run<B: Backend>(
    terminal: &mut Terminal<B>,
    model: &mut Model,
    worker: &Worker,
    events: &mut impl Events,
    opts: &RunOptions,
) -> Result<RunStats, RunError> {
    run_with(terminal, model, worker, events, opts, None)
}

/// [`run`], drawing the packing with the terminal's graphics where the model asks.
pub fn run_with<B: Backend>(
    terminal: &mut Terminal<B>,
    model: &mut Model,
    worker: &Worker,
    events: &mut impl Events,
    opts: &RunOptions,
    mut graphics: Option<graphics::Graphics>,
) -> Result<RunStats, RunError> {
    let mut stats = RunStats::default();
    let term = |e: &dyn std::fmt::Display| RunError::Terminal(e.to_string());
    // Draw only when something changed (a new state, a key, a resize): an unchanged
    // screen costs nothing, leaving the cores to the physics.
    let mut dirty = true;
    let mut next_tick = Instant::now();
    // When the last key or click came, until its answer is drawn (for `t`).
    let mut pending_key: Option<Instant> = None;
    // Frames drawn since `window` began, for the frame rate `t` shows.
    let mut window = (Instant::now(), 0u32);
    // Frames the writer thread had written when last looked at.
    let mut writes_seen = 0;
    loop {
        // A SIGTERM or SIGHUP quits as `q` does (see `signals`).
        if signals::take_quit_signal().is_some() {
            app::update(model, Message::Quit);
            app::perform(model, worker, &opts.dir);
        }
        dirty |= app::poll(model, worker);
        // A picture the graphics encoder finished is drawn at once.
        if let Some(g) = graphics.as_mut()
            && g.poll()
        {
            dirty = true;
            if let Some(t) = &mut model.frame_times {
                t.picture_ms = g.picture_ms;
            }
        }
        // The terminal is still reading the last frame: the next waits for it (and
        // shows the newest state then), so that no queue of old frames builds up.
        let writing = opts.output.as_ref().is_some_and(output::OutputStatus::busy);
        if let (Some(o), Some(times)) = (&opts.output, &mut model.frame_times)
            && let Some((n, ms)) = o.last_write()
            && n != writes_seen
        {
            writes_seen = n;
            times.record_write(ms);
        }
        if dirty && !writing {
            let t = Instant::now();
            terminal
                .draw(|f| view_with(model, f, graphics.as_mut()))
                .map_err(|e| term(&e))?;
            let d = t.elapsed().as_secs_f64();
            stats.frames += 1;
            stats.draw_seconds += d;
            stats.max_draw_seconds = stats.max_draw_seconds.max(d);
            dirty = false;
            window.1 += 1;
            if let Some(times) = &mut model.frame_times {
                times.record(1e3 * d);
                if let Some(k) = pending_key.take() {
                    times.key_ms = times.key_ms.max(1e3 * k.elapsed().as_secs_f64());
                }
            }
        }
        let span = window.0.elapsed().as_secs_f64();
        if span >= 1.0 {
            if let Some(times) = &mut model.frame_times {
                times.fps = f64::from(window.1) / span;
            }
            window = (Instant::now(), 0);
        }
        if model.quit {
            return Ok(stats);
        }
        if let Some(why) = &model.dead {
            return Err(RunError::Simulation(why.clone()));
        }
        // Wait for events until the next tick; an event is handled and drawn at once.
        let now = Instant::now();
        if next_tick <= now {
            next_tick = now + opts.tick;
        }
        let mut wait = next_tick.saturating_duration_since(now);
        if dirty && writing {
            // A frame waits for the writer: look again soon.
            wait = wait.min(Duration::from_millis(2));
        }
        if let Some(ev) = events.next(wait).map_err(|e| term(&e))? {
            if let Event::Resize(..) = ev {
                terminal.autoresize().map_err(|e| term(&e))?;
                dirty = true;
            }
            // A click and a key go the same way: the message, then its effects (a
            // selection asks the worker for the contacts it shows).
            let screen = terminal.size().map_err(|e| term(&e))?;
            if let Some(msg) =
                click_message(&ev, model, screen).or_else(|| message_in(&ev, model.mode()))
            {
                pending_key = Some(Instant::now());
                app::update(model, msg);
                app::perform(model, worker, &opts.dir);
                dirty = true;
            }
        }
    }
}
