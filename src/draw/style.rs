//! How a picture is coloured: the colour modes, the scales they use (pressure map,
//! force-chain threshold and widths) and the [`Style`] that [`super::paint_packing`]
//! takes. Each scale's constant says why its value.

use crate::math::Real;

/// The top of the pressure colour scale, in units of the mean pressure: `p / ⟨p⟩` from 0
/// to this value spans the map, higher values saturate. Two: particle pressures in a
/// packing spread roughly exponentially about their mean, so about nine in ten
/// particles fall on the scale and the strongest ones stand out in yellow.
pub const PRESSURE_SCALE_MAX: Real = 2.0;

/// The default force-chain threshold: a segment is drawn when its normal force exceeds
/// this multiple of the mean normal force. One half: the "strong network" of
/// Radjai et al. (1998) is `f_n > ⟨f_n⟩`; showing from ½⟨f_n⟩ keeps the chains connected
/// while still hiding the weak network's clutter.
pub const DEFAULT_FORCE_THRESHOLD: Real = 0.5;

/// Width of a force-chain line carrying the mean normal force, as a fraction of the
/// mean circumradius ⟨R⟩. A quarter: a chain at 4⟨f_n⟩ is then one radius wide, as
/// wide as a line can get before it hides its particles.
pub const CHAIN_WIDTH_AT_MEAN: Real = 0.25;

/// Force (in units of ⟨f_n⟩) above which force-chain lines stop widening: four, so the
/// widest line is one mean radius wide ([`CHAIN_WIDTH_AT_MEAN`]). Without a cap, the one
/// or two chains at 8–10 ⟨f_n⟩ that polygons carry in shear were two diameters wide and
/// hid the particles and chains around them.
pub const CHAIN_WIDTH_MAX_FORCE: Real = 4.0;

/// How particles are coloured.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ColourMode {
    /// By family, each particle slightly lighter or darker (by a hash of its index) so
    /// that neighbours stay distinguishable.
    #[default]
    Family,
    /// By pressure on the viridis map, `p / ⟨p⟩` from 0 to [`PRESSURE_SCALE_MAX`].
    Pressure,
    /// Rattlers in vermillion, the other particles muted.
    Rattlers,
    /// By number of contacts, one category each for 0 to 5 and one for 6 or more.
    Contacts,
    /// Muted particles under their normal forces: a line between centres whose width is
    /// proportional to `f_n / ⟨f_n⟩`, drawn when above the threshold.
    ForceChains,
}

impl ColourMode {
    /// Every mode, in the order a viewer cycles through them.
    pub const ALL: [ColourMode; 5] = [
        ColourMode::Family,
        ColourMode::Pressure,
        ColourMode::Rattlers,
        ColourMode::Contacts,
        ColourMode::ForceChains,
    ];

    /// The mode's name on the command line: `family`, `pressure`, `rattlers`,
    /// `contacts`, `forces`.
    pub fn name(self) -> &'static str {
        match self {
            ColourMode::Family => "family",
            ColourMode::Pressure => "pressure",
            ColourMode::Rattlers => "rattlers",
            ColourMode::Contacts => "contacts",
            ColourMode::ForceChains => "forces",
        }
    }
}

impl std::str::FromStr for ColourMode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let t = s.trim().to_ascii_lowercase();
        ColourMode::ALL
            .into_iter()
            .find(|m| m.name() == t || (t == "force-chains" && *m == ColourMode::ForceChains))
            .ok_or_else(|| {
                format!(
                    "unknown colour mode '{s}': allowed family, pressure, rattlers, contacts, forces"
                )
            })
    }
}

/// What a picture shows and how: everything [`paint_packing`](super::paint_packing) needs besides the data.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Style {
    /// How particles are coloured.
    pub mode: ColourMode,
    /// Draw particle edges (a thin dark outline). Off for measuring areas in pixels.
    pub edges: bool,
    /// [`ColourMode::ForceChains`] draws a segment only when `f_n > force_threshold ⟨f_n⟩`
    /// (dimensionless; default [`DEFAULT_FORCE_THRESHOLD`]).
    pub force_threshold: Real,
}

impl Default for Style {
    fn default() -> Self {
        Style {
            mode: ColourMode::Family,
            edges: true,
            force_threshold: DEFAULT_FORCE_THRESHOLD,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mode_names_round_trip() {
        for m in ColourMode::ALL {
            assert_eq!(m.name().parse::<ColourMode>(), Ok(m));
        }
        assert!("heat".parse::<ColourMode>().is_err());
    }
}
