//! Colours and palettes: the sRGB type, the fixed colours of walls, edges, text and
//! muted particles, the family palette, the contact-count categories and the viridis
//! map. Every palette is colour-blind-safe: categorical colours from Okabe & Ito
//! (2008), the pressure map is viridis (perceptually uniform, readable in grey and by
//! all common colour-vision deficiencies), and force-chain kinds differ in lightness as
//! well as hue. This module says which colour; where it goes is [`super::paint`]'s.

use crate::math::Real;
use crate::shape::Family;

/// An sRGB colour with straight (not premultiplied) alpha.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rgba {
    /// Red.
    pub r: u8,
    /// Green.
    pub g: u8,
    /// Blue.
    pub b: u8,
    /// Alpha (255 = opaque).
    pub a: u8,
}

impl Rgba {
    /// An opaque colour.
    pub const fn rgb(r: u8, g: u8, b: u8) -> Rgba {
        Rgba { r, g, b, a: 255 }
    }

    /// The colour scaled towards black (`f < 1`) or white (`f > 1`).
    pub fn shade(self, f: Real) -> Rgba {
        let m = |c: u8| -> u8 {
            let c = c as Real;
            let v = if f <= 1.0 {
                c * f
            } else {
                c + (255.0 - c) * (f - 1.0)
            };
            v.round().clamp(0.0, 255.0) as u8
        };
        Rgba {
            r: m(self.r),
            g: m(self.g),
            b: m(self.b),
            a: self.a,
        }
    }

    /// Linear interpolation between two colours in sRGB components, `t` in [0, 1].
    pub fn mix(self, other: Rgba, t: Real) -> Rgba {
        let t = t.clamp(0.0, 1.0);
        let m = |a: u8, b: u8| (a as Real + (b as Real - a as Real) * t).round() as u8;
        Rgba {
            r: m(self.r, other.r),
            g: m(self.g, other.g),
            b: m(self.b, other.b),
            a: m(self.a, other.a),
        }
    }
}

/// Background of every picture.
pub const BACKGROUND: Rgba = Rgba::rgb(250, 250, 247);
/// Wall colour.
pub const WALL: Rgba = Rgba::rgb(60, 60, 66);
/// Particle edge colour.
pub const EDGE: Rgba = Rgba::rgb(40, 40, 48);
/// Text colour of captions and legends.
pub const TEXT: Rgba = Rgba::rgb(25, 25, 30);
/// Fill of particles that are context, not subject (rattler and force-chain modes).
pub const MUTED: Rgba = Rgba::rgb(214, 214, 210);
/// Edge of muted particles.
pub const MUTED_EDGE: Rgba = Rgba::rgb(165, 165, 160);
/// Fill of rattlers in [`ColourMode::Rattlers`](super::ColourMode::Rattlers) (Okabe–Ito vermillion).
pub const RATTLER: Rgba = Rgba::rgb(213, 94, 0);
/// Force-chain colour of a point contact (near black: the darkest, most visible line).
pub const CHAIN_POINT: Rgba = Rgba::rgb(25, 25, 30);
/// Force-chain colour of a side-to-side contact (Okabe–Ito vermillion: differs from
/// [`CHAIN_POINT`] in lightness too, so it stays distinct without colour vision).
pub const CHAIN_SIDE: Rgba = Rgba::rgb(213, 94, 0);

/// The inspector's highlight of a selected particle and its contacts: a saturated
/// magenta, outside the Okabe–Ito palette of the families and contact counts, the
/// chains' black and vermillion and the viridis pressure map.
pub const HIGHLIGHT: Rgba = Rgba::rgb(240, 0, 240);

/// The base colour of a family (colour-blind-safe palette, Okabe–Ito).
pub fn family_colour(f: Family) -> Rgba {
    match f {
        Family::Disk => Rgba::rgb(86, 180, 233),
        Family::Trimer => Rgba::rgb(230, 159, 0),
        Family::RoundedRectangle => Rgba::rgb(0, 158, 115),
        Family::TruncatedTriangle => Rgba::rgb(204, 121, 167),
        Family::ElongatedHexagon => Rgba::rgb(213, 94, 0),
        // Okabe–Ito blue: apart from the η-set's five.
        Family::Polygon => Rgba::rgb(0, 114, 178),
    }
}

/// Colours of [`ColourMode::Contacts`](super::ColourMode::Contacts) for 0, 1, 2, 3, 4, 5 and 6 or more contacts:
/// grey for none (a loose particle), then Okabe–Ito yellow, orange, sky blue, bluish
/// green, blue and reddish purple.
pub const CONTACT_COLOURS: [Rgba; 7] = [
    Rgba::rgb(190, 190, 190),
    Rgba::rgb(240, 228, 66),
    Rgba::rgb(230, 159, 0),
    Rgba::rgb(86, 180, 233),
    Rgba::rgb(0, 158, 115),
    Rgba::rgb(0, 114, 178),
    Rgba::rgb(204, 121, 167),
];

/// The colour of a particle with `n` contacts in [`ColourMode::Contacts`](super::ColourMode::Contacts).
pub fn contact_colour(n: u32) -> Rgba {
    CONTACT_COLOURS[(n as usize).min(CONTACT_COLOURS.len() - 1)]
}

/// Viridis (matplotlib's default map by van der Walt and Smith), sampled at 11 evenly
/// spaced stops; [`viridis`] interpolates linearly between them (the error against the
/// full 256-entry table is below 2 levels per channel).
const VIRIDIS: [Rgba; 11] = [
    Rgba::rgb(0x44, 0x01, 0x54),
    Rgba::rgb(0x48, 0x24, 0x75),
    Rgba::rgb(0x41, 0x44, 0x87),
    Rgba::rgb(0x35, 0x5f, 0x8d),
    Rgba::rgb(0x2a, 0x78, 0x8e),
    Rgba::rgb(0x21, 0x91, 0x8c),
    Rgba::rgb(0x22, 0xa8, 0x84),
    Rgba::rgb(0x44, 0xbf, 0x70),
    Rgba::rgb(0x7a, 0xd1, 0x51),
    Rgba::rgb(0xbd, 0xdf, 0x26),
    Rgba::rgb(0xfd, 0xe7, 0x25),
];

/// The viridis colour at `t` in [0, 1] (dark purple at 0, yellow at 1; clamped).
pub fn viridis(t: Real) -> Rgba {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = t * (VIRIDIS.len() - 1) as Real;
    let i = (x.floor() as usize).min(VIRIDIS.len() - 2);
    VIRIDIS[i].mix(VIRIDIS[i + 1], x - i as Real)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn viridis_ends_and_middle() {
        assert_eq!(viridis(0.0), Rgba::rgb(0x44, 0x01, 0x54));
        assert_eq!(viridis(1.0), Rgba::rgb(0xfd, 0xe7, 0x25));
        assert_eq!(viridis(0.5), Rgba::rgb(0x21, 0x91, 0x8c));
        assert_eq!(viridis(7.0), viridis(1.0));
        assert_eq!(viridis(Real::NAN), viridis(0.0));
    }

    #[test]
    fn contact_categories_saturate_at_six() {
        assert_eq!(contact_colour(6), contact_colour(11));
        assert_ne!(contact_colour(5), contact_colour(6));
        for (i, a) in CONTACT_COLOURS.iter().enumerate() {
            assert!(!CONTACT_COLOURS[..i].contains(a), "colour {i} repeats");
        }
    }
}
