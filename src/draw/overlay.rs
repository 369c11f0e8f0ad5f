//! What a caller adds to a picture besides the packing: per-particle pressures,
//! rattler flags and contact counts, and the normal forces as segments. `draw`
//! computes none of them (that is `measure`'s and the caller's work); it only checks
//! that the data a colour mode needs are there and the right length.

use super::paint::PackingView;
use super::style::ColourMode;
use crate::math::{Real, Vec2};

/// A force drawn as a segment: centre to centre (the branch vector of a particle pair)
/// or centre to the contact point on a wall.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ForceSegment {
    /// One end (a particle centre).
    pub a: Vec2,
    /// The other end (the other centre, or the contact point on a wall).
    pub b: Vec2,
    /// Normal force of the pair, summed over its contact points (force; any unit, only
    /// ratios to the mean are drawn).
    pub normal_force: Real,
    /// True for a side-to-side contact (two contact points sharing one normal).
    pub side_to_side: bool,
}

/// Per-particle and per-contact data a caller may add to a picture. Indices follow
/// [`PackingView::shapes`]. Only the data the chosen [`ColourMode`] needs must be
/// present ([`Overlay::check`]).
#[derive(Clone, Copy, Debug, Default)]
pub struct Overlay<'a> {
    /// Particle pressure `p = tr(σ_p)/2` or any non-negative scalar (its unit cancels:
    /// the map shows `p / ⟨p⟩`).
    pub pressure: Option<&'a [Real]>,
    /// True for a rattler (a floating particle carrying no force).
    pub rattlers: Option<&'a [bool]>,
    /// Number of contacts of each particle (the caller chooses: force-bearing contacts,
    /// geometric contacts, side-to-side counted twice or not; the legend says which if
    /// the caller names it in [`Overlay::contacts_label`]).
    pub contacts: Option<&'a [u32]>,
    /// What the contact counts are, for the legend's title after "number of" (e.g.
    /// "force-bearing contacts per particle"); default "contacts per particle".
    pub contacts_label: Option<&'a str>,
    /// Normal forces as segments.
    pub forces: Option<&'a [ForceSegment]>,
    /// A particle to pick out (the explorer's inspector), in any colour mode.
    pub highlight: Option<Highlight<'a>>,
}

/// A particle picked out of the picture: its outline drawn thick in
/// [`super::colour::HIGHLIGHT`], and its contacts as lines of that colour on top.
#[derive(Clone, Copy, Debug)]
pub struct Highlight<'a> {
    /// Index of the particle.
    pub particle: usize,
    /// Its contacts, centre to centre (or to the contact point on a wall).
    pub contacts: &'a [ForceSegment],
}

/// Why an overlay cannot serve a colour mode.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum OverlayError {
    /// The mode needs data the overlay does not have.
    #[error("colour mode '{mode}' needs {what}, which was not supplied")]
    Missing {
        /// The mode's name.
        mode: &'static str,
        /// The missing data.
        what: &'static str,
    },
    /// A per-particle array has the wrong length.
    #[error("{what} has {got} entries but the packing has {expected} particles")]
    Length {
        /// The array.
        what: &'static str,
        /// Its length.
        got: usize,
        /// The number of particles.
        expected: usize,
    },
}

impl Overlay<'_> {
    /// Checks that the data `mode` needs are present and that every per-particle array
    /// has one entry per particle of `view`.
    pub fn check(&self, view: &PackingView, mode: ColourMode) -> Result<(), OverlayError> {
        let n = view.shapes.len();
        let len = |what: &'static str, got: usize| {
            if got == n {
                Ok(())
            } else {
                Err(OverlayError::Length {
                    what,
                    got,
                    expected: n,
                })
            }
        };
        if let Some(p) = self.pressure {
            len("pressure", p.len())?;
        }
        if let Some(r) = self.rattlers {
            len("rattler flags", r.len())?;
        }
        if let Some(c) = self.contacts {
            len("contact counts", c.len())?;
        }
        let missing = |what| {
            Err(OverlayError::Missing {
                mode: mode.name(),
                what,
            })
        };
        match mode {
            ColourMode::Family => Ok(()),
            ColourMode::Pressure if self.pressure.is_none() => missing("particle pressures"),
            ColourMode::Rattlers if self.rattlers.is_none() => missing("rattler flags"),
            ColourMode::Contacts if self.contacts.is_none() => missing("contact counts"),
            ColourMode::ForceChains if self.forces.is_none() => missing("force segments"),
            _ => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::draw::testing::one_disk;

    #[test]
    fn overlay_check_names_missing_data_and_bad_lengths() {
        let (s, c, a) = one_disk();
        let view = PackingView {
            shapes: &s,
            centres: &c,
            angles: &a,
            frame_min: Vec2::zeros(),
            frame_max: Vec2::new(4.0, 4.0),
        };
        let empty = Overlay::default();
        assert!(empty.check(&view, ColourMode::Family).is_ok());
        for m in &ColourMode::ALL[1..] {
            assert!(
                matches!(empty.check(&view, *m), Err(OverlayError::Missing { .. })),
                "{m:?}"
            );
        }
        let p = [1.0, 2.0];
        let bad = Overlay {
            pressure: Some(&p),
            ..Overlay::default()
        };
        assert_eq!(
            bad.check(&view, ColourMode::Pressure),
            Err(OverlayError::Length {
                what: "pressure",
                got: 2,
                expected: 1
            })
        );
    }
}
