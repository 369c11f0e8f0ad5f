//! Recent values of the gauges, one per state received, for the sparklines beside
//! them; and the drawing-time figures the `t` key shows. Kept in the model so that the
//! view stays a pure function of it; nothing here is recorded or computed from physics.

use super::model::Latest;
use std::collections::VecDeque;

/// How many recent values each sparkline keeps (wider than any gauge panel).
pub const HISTORY_LEN: usize = 120;

/// The gauges a sparkline follows, in the panel's order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Tracked {
    /// sin φ of the contact stress.
    SinPhi,
    /// sin φ from the walls' forces.
    SinPhiWalls,
    /// Friction mobilisation M.
    Mobilization,
    /// Coordination Z.
    Z,
    /// Contact points per grain Zc.
    Zc,
    /// Packing fraction ρ.
    PackingFraction,
    /// Inertial number I (log10).
    InertialNumber,
}

impl Tracked {
    /// Every tracked gauge, in the panel's order.
    pub const ALL: [Tracked; 7] = [
        Tracked::SinPhi,
        Tracked::SinPhiWalls,
        Tracked::Mobilization,
        Tracked::Z,
        Tracked::Zc,
        Tracked::PackingFraction,
        Tracked::InertialNumber,
    ];

    /// The gauge's value in a state, if it has one (no M without friction, no I
    /// outside shear).
    pub fn value(self, l: &Latest) -> Option<f64> {
        let g = &l.gauges;
        let v = match self {
            Tracked::SinPhi => g.sin_phi,
            Tracked::SinPhiWalls => g.sin_phi_walls,
            Tracked::Mobilization => g.mobilization?,
            Tracked::Z => g.z,
            Tracked::Zc => g.zc,
            Tracked::PackingFraction => g.packing_fraction,
            Tracked::InertialNumber => {
                let i = l.snapshot.inertial_number;
                if i > 0.0 {
                    i.log10()
                } else {
                    return None;
                }
            }
        };
        v.is_finite().then_some(v)
    }
}

/// The recent values of every tracked gauge (oldest first).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct History {
    series: [VecDeque<Option<f64>>; 7],
}

impl History {
    /// Adds the newest state's values (nothing without a state).
    pub fn push(&mut self, l: &Option<Latest>) {
        let Some(l) = l else { return };
        for (k, t) in Tracked::ALL.iter().enumerate() {
            let s = &mut self.series[k];
            if s.len() == HISTORY_LEN {
                s.pop_front();
            }
            s.push_back(t.value(l));
        }
    }

    /// The recent values of a gauge, oldest first (`None` where it had none).
    pub fn of(&self, t: Tracked) -> &VecDeque<Option<f64>> {
        let k = Tracked::ALL.iter().position(|&x| x == t).unwrap_or(0);
        &self.series[k]
    }
}

/// Drawing times, measured by the event loop and shown by `t`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FrameTimes {
    /// The last frame's drawing time (ms): the view and the backend's diff, and the
    /// terminal's writes where they are not handed to a writer thread.
    pub last_ms: f64,
    /// The longest of the frames since `t` was pressed (ms).
    pub max_ms: f64,
    /// Frames drawn since `t` was pressed.
    pub frames: u64,
    /// The longest time a key waited for its answer to be drawn (ms).
    pub key_ms: f64,
    /// Frames drawn per second over the last whole second (the explorer draws only
    /// when something changed, so an idle screen reads 0).
    pub fps: f64,
    /// The graphics view: the last picture's painting and encoding time (ms), spent
    /// off the frame, on the encoder's thread; `None` in the half-block view.
    pub picture_ms: Option<f64>,
    /// Where a writer thread writes the frames (`ui::output`): the time the terminal
    /// took to accept the last frame and the longest since `t` was pressed (ms).
    pub write_ms: Option<(f64, f64)>,
}

impl FrameTimes {
    /// Adds a frame's drawing time.
    pub fn record(&mut self, ms: f64) {
        self.last_ms = ms;
        self.max_ms = self.max_ms.max(ms);
        self.frames += 1;
    }

    /// Adds the time the terminal took to accept a frame.
    pub fn record_write(&mut self, ms: f64) {
        let max = self.write_ms.map_or(ms, |(_, m)| m.max(ms));
        self.write_ms = Some((ms, max));
    }
}
