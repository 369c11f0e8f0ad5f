//! The single key map: a table of (keys, message, description) that both the event
//! loop's dispatch and the help overlay read, so the help can never disagree with
//! what the keys do. This module only maps keys; what a message does is `app::update`.

use crate::app::Message;
use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyEventKind, KeyModifiers};

/// A key as the map knows it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Key {
    /// A printable character, as typed (shift gives the upper case or the symbol).
    Char(char),
    /// A character with Control held.
    Ctrl(char),
    /// Arrow up.
    Up,
    /// Arrow down.
    Down,
    /// Arrow left.
    Left,
    /// Arrow right.
    Right,
    /// Escape.
    Esc,
}

impl Key {
    /// The key of a terminal key event; `None` for releases, repeats of other kinds
    /// and keys the map does not use.
    pub fn of(ev: &KeyEvent) -> Option<Key> {
        if ev.kind == KeyEventKind::Release {
            return None;
        }
        let ctrl = ev.modifiers.contains(KeyModifiers::CONTROL);
        Some(match ev.code {
            KeyCode::Char(c) if ctrl => Key::Ctrl(c.to_ascii_lowercase()),
            KeyCode::Char(c) => Key::Char(c),
            KeyCode::Up => Key::Up,
            KeyCode::Down => Key::Down,
            KeyCode::Left => Key::Left,
            KeyCode::Right => Key::Right,
            KeyCode::Esc => Key::Esc,
            _ => return None,
        })
    }
}

/// One line of the key map.
#[derive(Debug)]
pub struct Binding {
    /// The keys that send the message.
    pub keys: &'static [Key],
    /// How the keys are written in the help.
    pub label: &'static str,
    /// The message they send.
    pub message: Message,
    /// What it does, for the help.
    pub description: &'static str,
}

/// Every key of the explorer. η steps by `app::ETA_STEP`, knobs by `app::knob_factor`.
pub static KEYMAP: &[Binding] = &[
    Binding {
        keys: &[Key::Up],
        label: "↑",
        message: Message::EtaUp,
        description: "η + 0.05 (re-inscribe, compact again)",
    },
    Binding {
        keys: &[Key::Down],
        label: "↓",
        message: Message::EtaDown,
        description: "η − 0.05 (re-inscribe, compact again)",
    },
    Binding {
        keys: &[Key::Right, Key::Char('f')],
        label: "→ f",
        message: Message::NextFamily,
        description: "next family: disk A B C D",
    },
    Binding {
        keys: &[Key::Left, Key::Char('F')],
        label: "← F",
        message: Message::PreviousFamily,
        description: "previous family",
    },
    Binding {
        keys: &[Key::Char('c')],
        label: "c",
        message: Message::Compact,
        description: "compact (isotropic pressure p0)",
    },
    Binding {
        keys: &[Key::Char('s')],
        label: "s",
        message: Message::Shear,
        description: "shear (biaxial, μ = 0.5)",
    },
    Binding {
        keys: &[Key::Char(' ')],
        label: "space",
        message: Message::TogglePause,
        description: "pause / resume",
    },
    Binding {
        keys: &[Key::Char('m')],
        label: "m",
        message: Message::ToggleMethod,
        description: "method CD ⇄ MD",
    },
    Binding {
        keys: &[Key::Char('[')],
        label: "[",
        message: Message::TighterTolerance,
        description: "CD tolerance ÷ √10 (more iterations)",
    },
    Binding {
        keys: &[Key::Char(']')],
        label: "]",
        message: Message::LooserTolerance,
        description: "CD tolerance × √10 (fewer iterations)",
    },
    Binding {
        keys: &[Key::Char('{')],
        label: "{",
        message: Message::SmallerTimeStep,
        description: "time step ÷ 2",
    },
    Binding {
        keys: &[Key::Char('}')],
        label: "}",
        message: Message::LargerTimeStep,
        description: "time step × 2",
    },
    Binding {
        keys: &[Key::Char('K')],
        label: "K",
        message: Message::StifferContacts,
        description: "MD stiffness kn/p0 × √10",
    },
    Binding {
        keys: &[Key::Char('k')],
        label: "k",
        message: Message::SofterContacts,
        description: "MD stiffness kn/p0 ÷ √10",
    },
    Binding {
        keys: &[Key::Char('+'), Key::Char('=')],
        label: "+",
        message: Message::SpeedUp,
        description: "more steps per frame",
    },
    Binding {
        keys: &[Key::Char('-')],
        label: "-",
        message: Message::SpeedDown,
        description: "fewer steps per frame",
    },
    Binding {
        keys: &[Key::Char('p')],
        label: "p",
        message: Message::SavePng,
        description: "PNG of this frame: snapshot-<step>.png",
    },
    Binding {
        keys: &[Key::Char('w')],
        label: "w",
        message: Message::SaveSession,
        description: "save the session (sync it to disk, say where)",
    },
    Binding {
        keys: &[Key::Char('?')],
        label: "?",
        message: Message::ToggleHelp,
        description: "this help",
    },
    Binding {
        keys: &[Key::Esc],
        label: "Esc",
        message: Message::CloseHelp,
        description: "close the help",
    },
    Binding {
        keys: &[Key::Char('q'), Key::Ctrl('c')],
        label: "q Ctrl-C",
        message: Message::Quit,
        description: "quit",
    },
];

/// The binding of a key, if it has one.
pub fn binding(key: Key) -> Option<&'static Binding> {
    KEYMAP.iter().find(|b| b.keys.contains(&key))
}

/// The message a key sends, if any.
pub fn message(key: Key) -> Option<Message> {
    binding(key).map(|b| b.message.clone())
}
