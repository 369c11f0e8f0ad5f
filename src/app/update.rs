//! [`update`], the only function that changes the model, and the live explorer's
//! answers: η, family, method, knobs, speed, and the worker's news. A replay's keys
//! are answered first by [`super::playback`]; what both modes treat alike comes here.

use super::eta_map::{MapPoint, Origin};
use super::message::{Effect, Message};
use super::model::{ETA_STEP, Latest, Level, Model, SPEEDS};
use super::playback::{receive_replay, replay_update};
use super::worker::{Command, Note, WorkerUpdate};
use crate::math::Real;
use crate::shape::Family;
use crate::sim::{Action, MethodKind};
use crate::solver::Knob;

/// The factor one key press applies to a knob: tolerance and stiffness move by
/// √10 (a decade in two presses), the time step by 2.
pub fn knob_factor(k: Knob) -> Real {
    match k {
        Knob::Tolerance | Knob::Stiffness => 10f64.sqrt(),
        Knob::TimeStep => 2.0,
    }
}

/// The largest η the η keys reach for a family: the top of its range, or one step
/// below an open top (B and D are degenerate at η = 1).
pub fn eta_top(f: Family) -> Real {
    let (_, hi, inclusive) = f.eta_range();
    if inclusive { hi } else { hi - ETA_STEP }
}

/// `x` on the grid of η steps when it is within rounding of it, so that 0.3 + 0.05
/// is 0.35 exactly (the nearest double), not 0.35000000000000003.
fn snap(x: Real) -> Real {
    let per_unit = (1.0 / ETA_STEP).round();
    let g = (x * per_unit).round() / per_unit;
    if (g - x).abs() < 1e-9 { g } else { x }
}

fn step_eta(m: &mut Model, up: bool) {
    let f = m.family;
    let (lo, _, _) = f.eta_range();
    let top = eta_top(f);
    if f == Family::Disk {
        m.say(
            Level::Warning,
            "disks have only η = 0: press → for another family",
        );
        return;
    }
    if !f.has_eta() {
        m.say(
            Level::Warning,
            format!("{}: press → for another family", f.eta_range_text()),
        );
        return;
    }
    let at_end = if up {
        m.eta >= top - 1e-12
    } else {
        m.eta <= lo + 1e-12
    };
    if at_end {
        let end = if up { "top" } else { "bottom" };
        m.say(
            Level::Warning,
            format!(
                "η = {:.3} is the {end} of the {} range ({})",
                m.eta,
                f.name(),
                f.eta_range_text()
            ),
        );
        return;
    }
    let target = if up {
        m.eta + ETA_STEP
    } else {
        m.eta - ETA_STEP
    };
    m.eta = snap(target.clamp(lo, top));
    m.send(Command::Apply(Action::SetEta(m.eta)));
    m.say(
        Level::Info,
        format!("η → {:.3}: re-inscribing and compacting again", m.eta),
    );
}

fn step_family(m: &mut Model, next: bool) {
    // The η-set, then the scene's polygon if it has one.
    m.family = if next {
        m.family.next_in(m.with_polygon)
    } else {
        m.family.previous_in(m.with_polygon)
    };
    if !m.family.accepts(m.eta) {
        m.eta = m.family.default_eta();
    }
    m.send(Command::Apply(Action::SetFamily(m.family)));
    m.say(
        Level::Info,
        format!(
            "family → {} ({}), η = {:.3}: re-inscribing and compacting again",
            m.family.name(),
            m.family.letter(),
            m.eta
        ),
    );
}

fn step_knob(m: &mut Model, k: Knob, up: bool) {
    let Some(v) = m.knob(k) else {
        m.say(
            Level::Warning,
            format!(
                "{} has no {} knob",
                m.method.name().to_uppercase(),
                k.name()
            ),
        );
        return;
    };
    let f = knob_factor(k);
    let new = if up { v * f } else { v / f };
    for e in m.knobs.iter_mut() {
        if e.0 == k {
            e.1 = new;
        }
    }
    m.send(Command::Apply(Action::SetKnob(k, new)));
    m.say(Level::Info, format!("{} → {:.3e}", k.name(), new));
}

fn step_speed(m: &mut Model, up: bool) {
    let i = SPEEDS.iter().position(|&s| s >= m.speed).unwrap_or(0);
    let j = if up {
        (i + 1).min(SPEEDS.len() - 1)
    } else {
        i.saturating_sub(1)
    };
    if SPEEDS[j] == m.speed {
        let end = if up { "fastest" } else { "slowest" };
        m.say(
            Level::Warning,
            format!("{} steps per frame is the {end} speed", m.speed),
        );
        return;
    }
    m.speed = SPEEDS[j];
    m.send(Command::Speed(m.speed));
    m.say(Level::Info, format!("speed → {} steps per frame", m.speed));
}

fn note_text(n: &Note) -> (Level, String) {
    match n {
        Note::Applied(Action::SetEta(e)) => {
            (Level::Info, format!("η = {e:.3}: re-inscribed, compacting"))
        }
        Note::Applied(Action::SetFamily(f)) => (
            Level::Info,
            format!("{} ({}): re-inscribed, compacting", f.name(), f.letter()),
        ),
        Note::Applied(Action::Compact) => (Level::Info, "compaction started".into()),
        Note::Applied(Action::Shear) => (Level::Info, "biaxial shear started".into()),
        Note::Applied(Action::StartPhase(p)) => (Level::Info, format!("{} started", p.kind.name())),
        Note::Applied(Action::SetMethod(k)) => (
            Level::Info,
            format!(
                "method → {} (contact history reset)",
                k.name().to_uppercase()
            ),
        ),
        Note::Applied(Action::SetKnob(k, v)) => (Level::Info, format!("{} = {v:.3e}", k.name())),
        Note::Refused(_, why) => (Level::Error, format!("refused: {why}")),
        Note::Trouble(why) => (Level::Error, why.clone()),
        Note::Saved(Ok(dir)) => (
            Level::Info,
            format!(
                "session saved in {} (recorded as it runs; replay it with `grains replay {}`)",
                dir.display(),
                dir.display()
            ),
        ),
        Note::Saved(Err(why)) => (Level::Warning, format!("session not saved: {why}")),
    }
}

fn receive(m: &mut Model, up: WorkerUpdate) {
    m.updates += 1;
    if m.replay.is_some() {
        receive_replay(m, &up);
    }
    // Settings come from the simulation only once it has seen every command sent:
    // an older update must not undo a key pressed since.
    if up.commands_seen >= m.commands_sent {
        m.family = up.snapshot.family;
        m.eta = up.snapshot.eta;
        m.method = up.snapshot.method;
        m.knobs = up.snapshot.knobs.clone();
    }
    if up.chart_reset {
        m.chart.clear();
        m.chart_walls.clear();
        m.star_window = None;
    }
    m.chart.extend(up.chart.iter().copied());
    m.chart_walls.extend(up.chart_walls.iter().copied());
    star_window(m, &up);
    for n in &up.notes {
        let (level, text) = note_text(n);
        m.say(level, text);
    }
    if m.updates == 1 && up.notes.is_empty() && m.replay.is_none() {
        match &m.session {
            Some(dir) => {
                let text = format!(
                    "running, recording to {} — press ? for the keys",
                    dir.display()
                );
                m.say(Level::Info, text)
            }
            None => m.say(Level::Info, "running — press ? for the keys"),
        }
    }
    let was_done = m.latest.as_ref().is_some_and(|l| l.phase_done);
    if up.phase_done
        && !was_done
        && m.replay.is_none()
        && up.snapshot.phase == crate::sim::PhaseName::Shear
    {
        add_live_shear(m, &up);
    }
    if up.phase_done && !was_done && m.replay.is_none() {
        let next = if up.snapshot.phase == crate::sim::PhaseName::Shear {
            "c compacts again, ↑ ↓ → ← change the packing"
        } else {
            "s shears, ↑ ↓ → ← change the packing"
        };
        m.say(
            Level::Info,
            format!(
                "{} reached its end at step {}: {next}",
                up.snapshot.phase, up.snapshot.step
            ),
        );
    }
    m.latest = Some(Latest {
        snapshot: up.snapshot,
        gauges: up.gauges,
        ms_per_step: up.ms_per_step,
        capped_share: up.capped_share,
        running: up.running,
        phase_done: up.phase_done,
        position: up.position,
        overlay: up.overlay.clone(),
    });
    m.history.push(&m.latest);
    super::inspect::follow(m);
}

/// Finds where the window of sin φ* begins: the last third of the shear's vertical
/// strain (`study::summary` averages over it). A curve that arrives whole (a replay)
/// has its start located on the curve by the strain it reached.
fn star_window(m: &mut Model, up: &WorkerUpdate) {
    let s = &up.snapshot;
    if s.phase != crate::sim::PhaseName::Shear || m.star_window.is_some() {
        return;
    }
    let start = crate::study::summary::STAR_WINDOW_START * m.shear_strain;
    if s.strains.yy < start {
        return;
    }
    m.star_window = Some(if m.replay.is_some() && s.strains.yy > 0.0 {
        // The whole curve came at once: εq grows in proportion to εyy closely
        // enough to place the shading.
        s.strains.q * start / s.strains.yy
    } else {
        s.strains.q
    });
}

/// A shear just reached its end: its point on the η map.
fn add_live_shear(m: &mut Model, up: &WorkerUpdate) {
    let s = &up.snapshot;
    let (f, eta) = (s.family, s.eta);
    let added = m
        .eta_map
        .add_shear(
            f,
            eta,
            s.method,
            &m.chart,
            s.strains.yy,
            up.gauges.packing_fraction,
        )
        .cloned();
    if let Some(p) = added {
        let apart = if p.origin == Origin::LiveShort {
            format!(
                " (ended at ε_yy {:.3}, below the map's {:.3}: drawn apart)",
                s.strains.yy, m.eta_map.final_strain
            )
        } else {
            String::new()
        };
        m.say(
            Level::Info,
            format!(
                "η map: {} η {:.3} sin φ* {:.3} added{apart} — e shows the map",
                f.letter(),
                eta,
                p.sin_phi_star
            ),
        );
    }
}

fn point_text(p: &MapPoint) -> String {
    let origin = match p.origin {
        Origin::Sweep => "sweep",
        Origin::Live => "explored here",
        Origin::LiveShort => "explored here, short shear",
    };
    let rho = p.rho.map_or(String::new(), |r| format!(", ρ {r:.4}"));
    format!(
        "{} ({}) η {:.3} {}: sin φ* {:.3}{rho} [{origin}]",
        p.family.name(),
        p.family.letter(),
        p.eta,
        p.method.name().to_uppercase(),
        p.sin_phi_star
    )
}

fn select_point(m: &mut Model, forward: bool) {
    m.eta_map.visible = true;
    match m.eta_map.step_selection(forward).map(point_text) {
        Some(t) => m.say(Level::Info, format!("selected {t} — j jumps there")),
        None => m.say(
            Level::Warning,
            "the η map is empty: load a sweep (grains explore --sweep DIR) or complete a shear (s)",
        ),
    }
}

fn jump_to_point(m: &mut Model) {
    let Some(p) = m.eta_map.selected_point().cloned() else {
        m.say(
            Level::Warning,
            "no point selected on the η map: < and > select one",
        );
        return;
    };
    if p.method != m.method {
        m.method = p.method;
        m.send(Command::Apply(Action::SetMethod(p.method)));
    }
    if p.family != m.family {
        m.family = p.family;
        m.send(Command::Apply(Action::SetFamily(p.family)));
    }
    m.eta = p.eta;
    m.send(Command::Apply(Action::SetEta(p.eta)));
    m.say(
        Level::Info,
        format!(
            "jumped to {}: re-inscribing and compacting, then s shears",
            point_text(&p)
        ),
    );
}

/// Changes the model for one message; effects go to [`Model::outbox`].
pub fn update(m: &mut Model, msg: Message) {
    handle(m, msg);
    m.ask_overlay();
}

/// [`update`] but for the overlay request.
fn handle(m: &mut Model, msg: Message) {
    let msg = if m.replay.is_some() {
        match replay_update(m, msg) {
            Some(msg) => msg,
            None => return,
        }
    } else {
        msg
    };
    match msg {
        Message::EtaUp => step_eta(m, true),
        Message::EtaDown => step_eta(m, false),
        Message::NextFamily => step_family(m, true),
        Message::PreviousFamily => step_family(m, false),
        Message::Compact | Message::Shear => {
            let (action, what) = if matches!(msg, Message::Compact) {
                (Action::Compact, "compaction")
            } else {
                (Action::Shear, "shear")
            };
            m.send(Command::Apply(action));
            if m.paused {
                m.paused = false;
                m.send(Command::Pause(false));
            }
            m.say(Level::Info, format!("starting {what}…"));
        }
        Message::TogglePause => {
            m.paused = !m.paused;
            m.send(Command::Pause(m.paused));
            m.say(Level::Info, if m.paused { "paused" } else { "resumed" });
        }
        Message::ToggleMethod => {
            m.method = match m.method {
                MethodKind::Cd => MethodKind::Md,
                MethodKind::Md => MethodKind::Cd,
            };
            m.send(Command::Apply(Action::SetMethod(m.method)));
            m.say(
                Level::Info,
                format!("method → {}…", m.method.name().to_uppercase()),
            );
        }
        Message::TighterTolerance => step_knob(m, Knob::Tolerance, false),
        Message::LooserTolerance => step_knob(m, Knob::Tolerance, true),
        Message::SmallerTimeStep => step_knob(m, Knob::TimeStep, false),
        Message::LargerTimeStep => step_knob(m, Knob::TimeStep, true),
        Message::StifferContacts => step_knob(m, Knob::Stiffness, true),
        Message::SofterContacts => step_knob(m, Knob::Stiffness, false),
        Message::SpeedUp => step_speed(m, true),
        Message::SpeedDown => step_speed(m, false),
        Message::StepForward
        | Message::StepBack
        | Message::SeekForward
        | Message::SeekBack
        | Message::SeekStart
        | Message::SeekEnd
        | Message::Digit(_)
        | Message::GoTo => m.say(
            Level::Warning,
            "frames are for replays: `grains replay DIR` plays a recorded session",
        ),
        Message::SavePng => {
            if m.latest.is_some() {
                m.outbox.push(Effect::WritePng);
            } else {
                m.say(Level::Warning, "nothing to draw yet");
            }
        }
        Message::SaveSession => {
            m.send(Command::SaveSession);
            m.say(Level::Info, "saving the session…");
        }
        Message::ToggleEtaMap => {
            m.eta_map.visible = !m.eta_map.visible;
            if m.eta_map.visible && m.eta_map.points.is_empty() {
                m.say(
                    Level::Info,
                    "η map shown: complete a shear (s) to add a point, or load a sweep with grains explore --sweep DIR",
                );
            }
        }
        Message::NextMapPoint => select_point(m, true),
        Message::PreviousMapPoint => select_point(m, false),
        Message::JumpToMapPoint => jump_to_point(m),
        Message::CycleColour => super::inspect::cycle_colour(m),
        Message::NextGrain => super::inspect::step_selection(m, true),
        Message::PreviousGrain => super::inspect::step_selection(m, false),
        Message::SelectAt(p) => super::inspect::select_at(m, p),
        Message::ToggleFrameTimes => {
            m.frame_times = match m.frame_times {
                Some(_) => None,
                None => Some(super::history::FrameTimes::default()),
            }
        }
        Message::ToggleGraphics => {
            if m.graphics_available {
                m.graphics = !m.graphics;
                m.say(
                    Level::Info,
                    if m.graphics {
                        "packing drawn with the terminal's graphics"
                    } else {
                        "packing drawn in half blocks"
                    },
                );
            } else if let Some(why) = &m.graphics_unusable {
                let text = format!("{why}: half blocks only");
                m.say(Level::Warning, text);
            } else {
                m.say(
                    Level::Warning,
                    "this terminal has no graphics protocol (kitty, sixel, iTerm2), or tmux hides it: half blocks only",
                );
            }
        }
        Message::ToggleHelp => m.help = !m.help,
        Message::CloseHelp => {
            if m.help {
                m.help = false;
            } else {
                super::inspect::clear_selection(m);
            }
        }
        Message::Quit => {
            m.quit = true;
            m.send(Command::Quit);
        }
        Message::Worker(up) => receive(m, *up),
        Message::WorkerDied(why) => {
            m.say(Level::Error, why.clone());
            m.dead = Some(why);
        }
        Message::PngWritten(Ok(p)) => m.say(Level::Info, format!("wrote {}", p.display())),
        Message::PngWritten(Err(e)) => m.say(Level::Error, e),
    }
}
