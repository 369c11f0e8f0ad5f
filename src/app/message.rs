//! What can happen to the explorer's model ([`Message`]) and what [`update`](fn@super::update)
//! asks to be done outside it ([`Effect`]). Keys become messages in `ui`; the worker's
//! news and the results of effects come back as messages too.

use super::worker::{Command, WorkerUpdate};
use std::path::PathBuf;

/// Everything that can happen to the model.
#[derive(Clone, Debug)]
pub enum Message {
    /// η one step up (clamped to the family's range).
    EtaUp,
    /// η one step down (clamped to the family's range).
    EtaDown,
    /// The next family (disk, A, B, C, D, wrapping).
    NextFamily,
    /// The previous family.
    PreviousFamily,
    /// Start isotropic compaction (and resume).
    Compact,
    /// Start biaxial shear (and resume).
    Shear,
    /// Pause or resume stepping.
    TogglePause,
    /// Switch between CD and MD.
    ToggleMethod,
    /// CD tolerance ÷ √10.
    TighterTolerance,
    /// CD tolerance × √10.
    LooserTolerance,
    /// Time step ÷ 2.
    SmallerTimeStep,
    /// Time step × 2.
    LargerTimeStep,
    /// MD stiffness × √10.
    StifferContacts,
    /// MD stiffness ÷ √10.
    SofterContacts,
    /// More steps per frame.
    SpeedUp,
    /// Fewer steps per frame.
    SpeedDown,
    /// Replay: show the next frame (and pause).
    StepForward,
    /// Replay: show the previous frame (and pause).
    StepBack,
    /// Replay: jump forward a tenth of the frames.
    SeekForward,
    /// Replay: jump back a tenth of the frames.
    SeekBack,
    /// Replay: the first frame.
    SeekStart,
    /// Replay: the last frame.
    SeekEnd,
    /// Replay: a digit of a frame number being typed (0 to 9).
    Digit(u8),
    /// Replay: go to the frame number typed.
    GoTo,
    /// Write the current frame as `snapshot-<step>.png`.
    SavePng,
    /// Bring the recorded session up to date on disk and say where it is (the run is
    /// recorded as it goes; this syncs a frame of the current state).
    SaveSession,
    /// Show or hide the η map (sin φ* against η) in place of the shear curve.
    ToggleEtaMap,
    /// Select the next point of the η map (by family, then η).
    NextMapPoint,
    /// Select the previous point of the η map.
    PreviousMapPoint,
    /// Take the selected point's family, η and method: re-inscribe and compact.
    JumpToMapPoint,
    /// The picture's next colour mode.
    CycleColour,
    /// Select the next grain (reading order).
    NextGrain,
    /// Select the previous grain.
    PreviousGrain,
    /// Select the grain under this world point (a click on the packing).
    SelectAt(crate::math::Vec2),
    /// Show or hide the drawing-time figures.
    ToggleFrameTimes,
    /// Switch the packing between half blocks and the terminal's graphics.
    ToggleGraphics,
    /// Show or hide the help overlay.
    ToggleHelp,
    /// Hide the help overlay if it is open, else (in a replay) forget a frame number
    /// being typed, else clear the inspector's selection.
    CloseHelp,
    /// Leave the explorer.
    Quit,
    /// The simulation thread's newest state.
    Worker(Box<WorkerUpdate>),
    /// The simulation thread died; the text says why.
    WorkerDied(String),
    /// A PNG was written (its path) or could not be (why).
    PngWritten(Result<PathBuf, String>),
}

/// Something `update` wants done outside the model.
#[derive(Clone, Debug, PartialEq)]
pub enum Effect {
    /// Send a command to the simulation thread.
    Send(Command),
    /// Write the current frame as a PNG in the working directory.
    WritePng,
}
