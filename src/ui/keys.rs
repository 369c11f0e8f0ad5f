//! The key map: a table of (keys, message, description) per mode — [`KEYMAP`] for the
//! live explorer, [`REPLAY_KEYMAP`] for a replay — that both the event loop's dispatch
//! and the help overlay read, so the help can never disagree with what the keys do.
//! In a replay, a key of the live map that the replay map does not rebind still sends
//! its message, and `app::update` says why it does nothing there (and how to branch
//! instead). This module only maps keys; what a message does is `app::update`.

use crate::app::{Message, Mode};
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
    /// Home.
    Home,
    /// End.
    End,
    /// Page up.
    PageUp,
    /// Page down.
    PageDown,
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
            KeyCode::Home => Key::Home,
            KeyCode::End => Key::End,
            KeyCode::PageUp => Key::PageUp,
            KeyCode::PageDown => Key::PageDown,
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

/// The view's keys, the same in the live and the replay map: colours, the
/// inspector, drawing times, half blocks or graphics.
const COLOURS: Binding = Binding {
    keys: &[Key::Char('v')],
    label: "v",
    message: Message::CycleColour,
    description: "next colour mode (forces…)",
};
const NEXT_GRAIN: Binding = Binding {
    keys: &[Key::Char('n')],
    label: "n click",
    message: Message::NextGrain,
    description: "inspect next grain / click",
};
const PREVIOUS_GRAIN: Binding = Binding {
    keys: &[Key::Char('N')],
    label: "N",
    message: Message::PreviousGrain,
    description: "inspect previous grain",
};
const FRAME_TIMES: Binding = Binding {
    keys: &[Key::Char('t')],
    label: "t",
    message: Message::ToggleFrameTimes,
    description: "drawing and key times",
};
const GRAPHICS: Binding = Binding {
    keys: &[Key::Char('V')],
    label: "V",
    message: Message::ToggleGraphics,
    description: "half blocks ⇄ graphics",
};

/// `?`: the help overlay, the same in the live and the replay map.
const HELP: Binding = Binding {
    keys: &[Key::Char('?')],
    label: "?",
    message: Message::ToggleHelp,
    description: "this help",
};

/// `q` / Ctrl-C: quit, the same in both maps.
const QUIT: Binding = Binding {
    keys: &[Key::Char('q'), Key::Ctrl('c')],
    label: "q Ctrl-C",
    message: Message::Quit,
    description: "quit",
};

/// Every key of the explorer. η steps by `app::ETA_STEP`, knobs by `app::knob_factor`.
pub static KEYMAP: &[Binding] = &[
    Binding {
        keys: &[Key::Up],
        label: "↑",
        message: Message::EtaUp,
        description: "η + 0.05: re-inscribe",
    },
    Binding {
        keys: &[Key::Down],
        label: "↓",
        message: Message::EtaDown,
        description: "η − 0.05: re-inscribe",
    },
    Binding {
        keys: &[Key::Right, Key::Char('f')],
        label: "→ f",
        message: Message::NextFamily,
        description: "next family: disk A B C D P",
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
        description: "compact (isotropic, p0)",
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
        description: "CD tolerance ÷ √10 (tighter)",
    },
    Binding {
        keys: &[Key::Char(']')],
        label: "]",
        message: Message::LooserTolerance,
        description: "CD tolerance × √10 (looser)",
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
        description: "PNG: snapshot-<step>.png",
    },
    Binding {
        keys: &[Key::Char('w')],
        label: "w",
        message: Message::SaveSession,
        description: "sync the session, say where",
    },
    Binding {
        keys: &[Key::Char('e')],
        label: "e",
        message: Message::ToggleEtaMap,
        description: "η map: sin φ* against η",
    },
    Binding {
        keys: &[Key::Char('>')],
        label: ">",
        message: Message::NextMapPoint,
        description: "η map: next point",
    },
    Binding {
        keys: &[Key::Char('<')],
        label: "<",
        message: Message::PreviousMapPoint,
        description: "η map: previous point",
    },
    Binding {
        keys: &[Key::Char('j')],
        label: "j",
        message: Message::JumpToMapPoint,
        description: "η map: go to the point",
    },
    COLOURS,
    NEXT_GRAIN,
    PREVIOUS_GRAIN,
    FRAME_TIMES,
    GRAPHICS,
    HELP,
    Binding {
        keys: &[Key::Esc],
        label: "Esc",
        message: Message::CloseHelp,
        description: "close help / clear selection",
    },
    QUIT,
];

/// The keys of a replay (`grains replay DIR`). Frames are numbered from 0, as
/// `grains replay --frame K` and `--resume-frame K` count them.
pub static REPLAY_KEYMAP: &[Binding] = &[
    Binding {
        keys: &[Key::Char(' ')],
        label: "space",
        message: Message::TogglePause,
        description: "play / pause (again at end)",
    },
    Binding {
        keys: &[Key::Right, Key::Char('.')],
        label: "→ .",
        message: Message::StepForward,
        description: "next frame (pauses)",
    },
    Binding {
        keys: &[Key::Left, Key::Char(',')],
        label: "← ,",
        message: Message::StepBack,
        description: "previous frame (pauses)",
    },
    Binding {
        keys: &[Key::PageDown, Key::Char(']')],
        label: "PgDn ]",
        message: Message::SeekForward,
        description: "forward a tenth of the frames",
    },
    Binding {
        keys: &[Key::PageUp, Key::Char('[')],
        label: "PgUp [",
        message: Message::SeekBack,
        description: "back a tenth of the frames",
    },
    Binding {
        keys: &[Key::Home],
        label: "Home",
        message: Message::SeekStart,
        description: "first frame",
    },
    Binding {
        keys: &[Key::End],
        label: "End",
        message: Message::SeekEnd,
        description: "last frame",
    },
    Binding {
        keys: &[
            Key::Char('0'),
            Key::Char('1'),
            Key::Char('2'),
            Key::Char('3'),
            Key::Char('4'),
            Key::Char('5'),
            Key::Char('6'),
            Key::Char('7'),
            Key::Char('8'),
            Key::Char('9'),
        ],
        label: "0-9",
        message: Message::Digit(0),
        description: "type a frame number…",
    },
    Binding {
        keys: &[Key::Char('g')],
        label: "g",
        message: Message::GoTo,
        description: "…and go to it (e.g. 5g)",
    },
    Binding {
        keys: &[Key::Char('+'), Key::Char('=')],
        label: "+",
        message: Message::SpeedUp,
        description: "faster: frames per second × 2",
    },
    Binding {
        keys: &[Key::Char('-')],
        label: "-",
        message: Message::SpeedDown,
        description: "slower: frames per second ÷ 2",
    },
    Binding {
        keys: &[Key::Char('p')],
        label: "p",
        message: Message::SavePng,
        description: "PNG: snapshot-<step>.png",
    },
    COLOURS,
    NEXT_GRAIN,
    PREVIOUS_GRAIN,
    FRAME_TIMES,
    GRAPHICS,
    HELP,
    Binding {
        keys: &[Key::Esc],
        label: "Esc",
        message: Message::CloseHelp,
        description: "close help/number/selection",
    },
    QUIT,
];

/// The line the replay's help adds under its keys: what the live keys do there.
pub const REPLAY_LIVE_KEYS: &str = "↑ ↓ f F c s m { } k K w: say how to branch instead";

/// The key map of a mode.
pub fn keymap(mode: Mode) -> &'static [Binding] {
    match mode {
        Mode::Live => KEYMAP,
        Mode::Replay => REPLAY_KEYMAP,
    }
}

/// The binding of a key in the live explorer, if it has one.
pub fn binding(key: Key) -> Option<&'static Binding> {
    KEYMAP.iter().find(|b| b.keys.contains(&key))
}

/// The binding of a key in a mode: in a replay, the replay map's, else the live map's
/// (whose messages the replay refuses with a reason).
pub fn binding_in(mode: Mode, key: Key) -> Option<&'static Binding> {
    keymap(mode)
        .iter()
        .find(|b| b.keys.contains(&key))
        .or_else(|| binding(key))
}

/// The message a key sends in the live explorer, if any.
pub fn message(key: Key) -> Option<Message> {
    message_in(Mode::Live, key)
}

/// The message a key sends in a mode, if any (a digit key sends its digit).
pub fn message_in(mode: Mode, key: Key) -> Option<Message> {
    binding_in(mode, key).map(|b| match (&b.message, key) {
        (Message::Digit(_), Key::Char(c)) => Message::Digit(c.to_digit(10).unwrap_or(0) as u8),
        (m, _) => m.clone(),
    })
}
