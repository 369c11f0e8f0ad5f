//! A replay's answers to the keys: play, pause, step, seek, type a frame number, change
//! the playback speed; messages that would change the physics are refused with the
//! `grains replay … --branch` command that does it. Also the pace at which the worker
//! plays frames.

use super::message::Message;
use super::model::{Level, Model, Replay};
use super::worker::{Command, WorkerSettings, WorkerUpdate};
use std::time::Duration;

/// The playback speed a replay starts at (recorded frames per second): a session
/// records a frame every 500 steps, so this shows 2000 steps a second.
pub const REPLAY_FPS: f64 = 4.0;

/// The slowest playback speed (frames per second); the speed keys halve and double.
pub const REPLAY_FPS_MIN: f64 = 0.25;

/// The fastest playback speed (frames per second); above 32 frames a second the
/// screen shows every second, fourth… frame (it is redrawn at most 30 times a second).
pub const REPLAY_FPS_MAX: f64 = 128.0;

/// How the worker plays `fps` frames per second: frames per period and the period.
/// At most 32 periods a second, so fast playback skips frames rather than redraw
/// faster than the eye (and the terminal) can follow.
pub fn pace(fps: f64) -> (u32, Duration) {
    let fps = fps.clamp(REPLAY_FPS_MIN, REPLAY_FPS_MAX);
    let per_period = (fps / 32.0).ceil().max(1.0);
    (per_period as u32, Duration::from_secs_f64(per_period / fps))
}

/// The worker settings of a replay that starts paused at `fps` frames per second.
pub fn replay_settings(fps: f64) -> WorkerSettings {
    let (speed, frame) = pace(fps);
    WorkerSettings {
        speed,
        frame,
        paused: true,
    }
}

/// The speed as people read it: "4 frames/s", "0.5 frames/s".
pub fn fps_text(fps: f64) -> String {
    format!("{fps} frames/s")
}

/// What a live-only message would change, and the `grains replay` flag that changes it
/// in a branch.
fn live_only(msg: &Message) -> Option<(&'static str, &'static str)> {
    Some(match msg {
        Message::EtaUp | Message::EtaDown => ("η is", "--eta X"),
        Message::NextFamily | Message::PreviousFamily => ("the family is", "--family F"),
        Message::Compact => ("the protocol is", "--compact"),
        Message::Shear => ("the protocol is", "--shear"),
        Message::ToggleMethod => ("the method is", "--method cd|md"),
        Message::TighterTolerance | Message::LooserTolerance => {
            ("the tolerance is", "--tolerance X")
        }
        Message::SmallerTimeStep | Message::LargerTimeStep => ("the time step is", "--dt X"),
        Message::StifferContacts | Message::SofterContacts => ("the stiffness is", "--stiffness X"),
        Message::JumpToMapPoint => ("the packing is", "--family F --eta X"),
        _ => return None,
    })
}

/// Asks the worker for frame `want` (clamped to the last), saying where that is; a
/// key that cannot move (at an end already) says so instead. `typed` is true for a
/// frame number the user typed: one past the end is then named.
fn seek_to(m: &mut Model, want: usize, typed: bool) {
    let Some(last) = m.replay.as_ref().map(Replay::last) else {
        return;
    };
    let current = m.frame_shown().unwrap_or(0);
    let to = want.min(last);
    let past = typed && want > last;
    if past && to == current {
        m.say(
            Level::Warning,
            format!(
                "frame {want} is past the end: the session has frames 0 to {last}, this is the last"
            ),
        );
        return;
    }
    if to == current {
        let text = if to == 0 {
            format!("already at the first frame (0 of 0–{last})")
        } else {
            format!("already at the last frame ({last} of 0–{last})")
        };
        m.say(Level::Warning, text);
        return;
    }
    if let Some(r) = m.replay.as_mut() {
        r.target = Some(to);
    }
    m.send(Command::Seek(to));
    if past {
        m.say(
            Level::Warning,
            format!("frame {want} is past the end: showing the last, frame {last}"),
        );
    } else {
        m.say(Level::Info, format!("frame {to} of 0–{last}"));
    }
}

/// A replay's answer to a message; `Some` gives back the messages both modes treat
/// alike (help, quit, PNG, worker news).
pub(super) fn replay_update(m: &mut Model, msg: Message) -> Option<Message> {
    let r = m.replay.as_ref()?;
    let (last, fps, dir) = (r.last(), r.fps, r.dir.clone());
    let current = m.frame_shown().unwrap_or(0);
    let tenth = r.frames.div_ceil(10).max(1);
    if let Some((what, flag)) = live_only(&msg) {
        m.say(
            Level::Warning,
            format!(
                "{what} recorded: to change it, branch from this frame with grains replay {} --resume-frame {current} --branch NEWDIR {flag}",
                dir.display()
            ),
        );
        return None;
    }
    match msg {
        Message::TogglePause => {
            if last == 0 {
                m.say(Level::Warning, "the session has one frame: nothing to play");
            } else if current >= last {
                // At the end, play means play again.
                seek_to(m, 0, false);
                m.paused = false;
                m.send(Command::Pause(false));
                m.say(
                    Level::Info,
                    format!("playing from the start at {}", fps_text(fps)),
                );
            } else {
                m.paused = !m.paused;
                m.send(Command::Pause(m.paused));
                let text = if m.paused {
                    format!("paused at frame {current}")
                } else {
                    format!("playing at {}", fps_text(fps))
                };
                m.say(Level::Info, text);
            }
        }
        Message::StepForward | Message::StepBack => {
            if !m.paused {
                m.paused = true;
                m.send(Command::Pause(true));
            }
            let want = if matches!(msg, Message::StepForward) {
                current + 1
            } else {
                current.saturating_sub(1)
            };
            seek_to(m, want, false);
        }
        Message::SeekForward => seek_to(m, current + tenth, false),
        Message::SeekBack => seek_to(m, current.saturating_sub(tenth), false),
        Message::SeekStart => seek_to(m, 0, false),
        Message::SeekEnd => seek_to(m, last, false),
        Message::Digit(d) => {
            let r = m.replay.as_mut()?;
            let n = r
                .typed
                .unwrap_or(0)
                .saturating_mul(10)
                .saturating_add(d.min(9) as usize)
                .min(999_999_999);
            r.typed = Some(n);
            m.say(
                Level::Info,
                format!("go to frame {n}: press g (Esc forgets it)"),
            );
        }
        Message::GoTo => match m.replay.as_mut()?.typed.take() {
            Some(n) => seek_to(m, n, true),
            None => m.say(
                Level::Warning,
                format!("type a frame number first, then g (e.g. 5g; frames 0 to {last})"),
            ),
        },
        Message::SpeedUp | Message::SpeedDown => {
            let up = matches!(msg, Message::SpeedUp);
            let new = if up { fps * 2.0 } else { fps / 2.0 };
            if !(REPLAY_FPS_MIN..=REPLAY_FPS_MAX).contains(&new) {
                let end = if up { "fastest" } else { "slowest" };
                m.say(
                    Level::Warning,
                    format!("{} is the {end} playback", fps_text(fps)),
                );
                return None;
            }
            m.replay.as_mut()?.fps = new;
            let (speed, period) = pace(new);
            m.speed = speed;
            m.send(Command::Speed(speed));
            m.send(Command::Period(period));
            m.say(Level::Info, format!("playback → {}", fps_text(new)));
        }
        Message::SaveSession => m.say(
            Level::Warning,
            format!(
                "a replay is read-only: the session is on disk in {}",
                dir.display()
            ),
        ),
        Message::CloseHelp => {
            if m.replay.as_mut()?.typed.take().is_some() {
                m.help = false;
                m.say(Level::Info, "frame number forgotten");
            } else {
                // The help, then the selection, as in the live explorer.
                return Some(Message::CloseHelp);
            }
        }
        other => return Some(other),
    }
    None
}

/// What a replay makes of the worker's news (no phase announcements: the end of the
/// recording is announced instead).
pub(super) fn receive_replay(m: &mut Model, up: &WorkerUpdate) {
    let caught_up = up.commands_seen >= m.commands_sent;
    let Some(r) = m.replay.as_mut() else { return };
    if caught_up {
        r.target = None;
    }
    let last = r.last();
    let was_end = m
        .latest
        .as_ref()
        .and_then(|l| l.position)
        .is_some_and(|p| p.at_end());
    if let Some(p) = up.position
        && p.at_end()
        && !was_end
        && !m.paused
        && caught_up
    {
        m.say(
            Level::Info,
            format!("end of the recording (frame {last}): space plays it again, ← steps back"),
        );
    }
}
