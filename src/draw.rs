//! What a picture of a packing contains, independent of how it is rasterised.
//!
//! One [`Painter`] trait (world coordinates, y up) and one walk, [`paint_packing`], that
//! both the PNG renderer and the terminal view use, so the two can never disagree about
//! what is drawn. This module chooses colours and geometry; it does not know about
//! pixels, fonts or files (that is `render`).

use crate::math::{Real, Vec2};
use crate::shape::{Family, Outline, Shape};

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
}

/// Background of every picture.
pub const BACKGROUND: Rgba = Rgba::rgb(250, 250, 247);
/// Wall colour.
pub const WALL: Rgba = Rgba::rgb(60, 60, 66);
/// Particle edge colour.
pub const EDGE: Rgba = Rgba::rgb(40, 40, 48);

/// The base colour of a family (colour-blind-safe palette, Okabe–Ito).
pub fn family_colour(f: Family) -> Rgba {
    match f {
        Family::Disk => Rgba::rgb(86, 180, 233),
        Family::Trimer => Rgba::rgb(230, 159, 0),
        Family::RoundedRectangle => Rgba::rgb(0, 158, 115),
        Family::TruncatedTriangle => Rgba::rgb(204, 121, 167),
        Family::ElongatedHexagon => Rgba::rgb(213, 94, 0),
    }
}

/// Where a painter draws: world coordinates, y pointing up.
pub trait Painter {
    /// Fills a closed outline and strokes its edge (`edge_width` in world length; 0 = none).
    fn fill_outline(&mut self, outline: &Outline, fill: Rgba, edge: Rgba, edge_width: Real);
    /// A straight line of the given width (world length), round caps.
    fn line(&mut self, a: Vec2, b: Vec2, width: Real, colour: Rgba);
}

/// The particles of a packing and the frame around them, as a picture needs them.
#[derive(Clone, Copy, Debug)]
pub struct PackingView<'a> {
    /// Particle shapes.
    pub shapes: &'a [Shape],
    /// Particle centres.
    pub centres: &'a [Vec2],
    /// Particle orientations (rad).
    pub angles: &'a [Real],
    /// Lower-left corner of the walls' inner frame.
    pub frame_min: Vec2,
    /// Upper-right corner of the walls' inner frame.
    pub frame_max: Vec2,
}

impl PackingView<'_> {
    /// The region a camera should show: the frame with a margin of 4 % of its size.
    pub fn bounds(&self) -> (Vec2, Vec2) {
        let size = self.frame_max - self.frame_min;
        let m = 0.04 * size.x.max(size.y);
        (
            self.frame_min - Vec2::new(m, m),
            self.frame_max + Vec2::new(m, m),
        )
    }
}

/// How particles are coloured.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ColourMode {
    /// By family, each particle slightly lighter or darker (by a hash of its index) so
    /// that neighbours stay distinguishable.
    #[default]
    Family,
}

/// Paints the walls' frame and every particle with its true shape.
pub fn paint_packing(p: &mut impl Painter, view: &PackingView, mode: ColourMode) {
    let size = view.frame_max - view.frame_min;
    let wall_w = 0.006 * size.x.max(size.y);
    let (a, b) = (view.frame_min, view.frame_max);
    let corners = [a, Vec2::new(b.x, a.y), b, Vec2::new(a.x, b.y)];
    for i in 0..4 {
        p.line(corners[i], corners[(i + 1) % 4], wall_w, WALL);
    }
    for (i, shape) in view.shapes.iter().enumerate() {
        let outline = shape.outline().placed(view.centres[i], view.angles[i]);
        let fill = match mode {
            ColourMode::Family => {
                let h = (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 59;
                family_colour(shape.family()).shade(0.86 + 0.02 * h as Real)
            }
        };
        let edge_w = 0.04 * shape.inradius().max(shape.circumradius() * 0.3);
        p.fill_outline(&outline, fill, EDGE, edge_w.min(0.05));
    }
}
