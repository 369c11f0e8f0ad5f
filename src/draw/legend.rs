//! What explains a picture's colours: the [`Legend`] of each colour mode, built from
//! the view and the overlay (counts of rattlers and contact categories, the mean
//! pressure), and the number format its labels use.

use super::colour::{
    CHAIN_POINT, CHAIN_SIDE, CONTACT_COLOURS, MUTED, RATTLER, Rgba, family_colour, viridis,
};
use super::overlay::Overlay;
use super::paint::{PackingView, mean_pressure};
use super::style::{
    CHAIN_WIDTH_AT_MEAN, CHAIN_WIDTH_MAX_FORCE, ColourMode, PRESSURE_SCALE_MAX, Style,
};
use crate::math::Real;
use crate::shape::Family;

/// One entry of a legend.
#[derive(Clone, Debug, PartialEq)]
pub enum LegendItem {
    /// A filled square of a colour and its meaning.
    Swatch {
        /// The colour.
        colour: Rgba,
        /// What it means.
        label: String,
    },
    /// A continuous colour bar: `colours` evenly spaced from left to right, with tick
    /// labels at positions in [0, 1] along the bar.
    ColourBar {
        /// Colours sampled evenly along the bar.
        colours: Vec<Rgba>,
        /// Tick positions in [0, 1] and their labels.
        ticks: Vec<(Real, String)>,
    },
    /// A sample line of the given width (world length, at the picture's scale).
    Line {
        /// The colour.
        colour: Rgba,
        /// Width in world length.
        width: Real,
        /// What it means.
        label: String,
    },
}

/// What explains the current colour mode: a title and entries.
#[derive(Clone, Debug, PartialEq)]
pub struct Legend {
    /// One line saying what the colours or lines mean.
    pub title: String,
    /// The entries, in reading order.
    pub items: Vec<LegendItem>,
}

/// A number with three significant digits, in plain notation between 0.001 and 10⁴ and
/// in scientific notation (`1.23e-5`) outside.
pub fn significant(x: Real) -> String {
    let a = x.abs();
    if x == 0.0 || !x.is_finite() {
        format!("{x}")
    } else if (1e-3..1e4).contains(&a) {
        let decimals = (2 - a.log10().floor() as i32).max(0) as usize;
        format!("{x:.decimals$}")
    } else {
        format!("{x:.2e}")
    }
}

/// The legend of `style.mode` for this view and overlay.
pub fn legend(view: &PackingView, overlay: &Overlay, style: &Style) -> Legend {
    match style.mode {
        ColourMode::Family => {
            let mut items = Vec::new();
            for f in Family::ALL {
                if view.shapes.iter().any(|s| s.family() == f) {
                    items.push(LegendItem::Swatch {
                        colour: family_colour(f),
                        label: match f {
                            Family::Disk => "disk".to_string(),
                            _ => format!("{} {}", f.letter(), f.name()),
                        },
                    });
                }
            }
            Legend {
                title: "colour: particle family (shade varies only to separate neighbours)"
                    .to_string(),
                items,
            }
        }
        ColourMode::Pressure => {
            let mean_p = overlay.pressure.map_or(0.0, mean_pressure);
            let colours = (0..=32).map(|k| viridis(k as Real / 32.0)).collect();
            let steps = (PRESSURE_SCALE_MAX / 0.5).round() as usize;
            let ticks = (0..=steps)
                .map(|k| {
                    let v = k as Real * 0.5;
                    let label = if k == steps {
                        format!("≥ {v}")
                    } else {
                        format!("{v}")
                    };
                    (v / PRESSURE_SCALE_MAX, label)
                })
                .collect();
            Legend {
                title: format!(
                    "colour: particle pressure p / ⟨p⟩   (⟨p⟩ = {})",
                    significant(mean_p)
                ),
                items: vec![LegendItem::ColourBar { colours, ticks }],
            }
        }
        ColourMode::Rattlers => {
            let n = overlay
                .rattlers
                .map_or(0, |r| r.iter().filter(|&&x| x).count());
            let total = view.shapes.len();
            Legend {
                title: "colour: rattlers (particles carrying no force)".to_string(),
                items: vec![
                    LegendItem::Swatch {
                        colour: RATTLER,
                        label: format!("rattler ({n} of {total})"),
                    },
                    LegendItem::Swatch {
                        colour: MUTED,
                        label: "force-bearing".to_string(),
                    },
                ],
            }
        }
        ColourMode::Contacts => {
            let what = overlay.contacts_label.unwrap_or("contacts per particle");
            let mut counts = [0usize; 7];
            if let Some(c) = overlay.contacts {
                for &k in c {
                    counts[(k as usize).min(6)] += 1;
                }
            }
            let items = (0..7)
                .map(|k| LegendItem::Swatch {
                    colour: CONTACT_COLOURS[k],
                    label: if k == 6 {
                        format!("6+ ({})", counts[k])
                    } else {
                        format!("{k} ({})", counts[k])
                    },
                })
                .collect();
            Legend {
                title: format!("colour: number of {what}   (in brackets: how many particles)"),
                items,
            }
        }
        ColourMode::ForceChains => {
            let unit = CHAIN_WIDTH_AT_MEAN * view.mean_radius();
            let t = style.force_threshold;
            let mut items: Vec<LegendItem> = [0.5, 1.0, 2.0, 4.0]
                .into_iter()
                .filter(|&m| m > t)
                .map(|m| LegendItem::Line {
                    colour: CHAIN_POINT,
                    width: unit * m.min(CHAIN_WIDTH_MAX_FORCE),
                    label: if m >= CHAIN_WIDTH_MAX_FORCE {
                        format!("≥ {m} ⟨fₙ⟩")
                    } else {
                        format!("{m} ⟨fₙ⟩")
                    },
                })
                .collect();
            // Only where there is one to explain (disks and trimers never touch side
            // to side).
            if overlay
                .forces
                .is_some_and(|f| f.iter().any(|s| s.side_to_side))
            {
                items.push(LegendItem::Line {
                    colour: CHAIN_SIDE,
                    width: unit,
                    label: "side-to-side contact".to_string(),
                });
            }
            Legend {
                title: format!(
                    "force chains between centres: width ∝ fₙ / ⟨fₙ⟩ up to {} ⟨fₙ⟩, shown above {t} ⟨fₙ⟩",
                    CHAIN_WIDTH_MAX_FORCE
                ),
                items,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn three_significant_digits() {
        assert_eq!(significant(2.5013), "2.50");
        assert_eq!(significant(0.012345), "0.0123");
        assert_eq!(significant(123.4), "123");
        assert_eq!(significant(1.5e-6), "1.50e-6");
        assert_eq!(significant(0.0), "0");
    }
}
