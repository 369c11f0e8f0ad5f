//! What a picture of a packing contains, independent of how it is rasterised.
//!
//! One [`Painter`] trait (world coordinates, y up) and one walk, [`paint_packing`], that
//! both the PNG renderer and the terminal view use, so the two can never disagree about
//! what is drawn. This module chooses colours, geometry and the words of captions and
//! legends ([`Caption::items`], [`state_caption`], [`legend()`]); it does not know about
//! pixels, fonts or files (that is `render`), and it computes no physics: pressures,
//! rattlers, contact counts and forces are supplied by the caller in an [`Overlay`],
//! the gauges of a caption by `measure`.
//!
//! Its files: [`colour`] (palettes), [`style`] (colour modes and their scales),
//! [`overlay`] (the caller's per-particle data), [`paint`] (the walk), [`outline`] (an
//! outline cut into pieces, the one flattening every consumer of outlines uses),
//! [`caption`] and [`legend`](mod@legend) (the words).

pub mod caption;
pub mod colour;
pub mod legend;
pub mod outline;
pub mod overlay;
pub mod paint;
pub mod style;

pub use caption::{Caption, StateFacts, state_caption};
pub use colour::{
    BACKGROUND, CHAIN_POINT, CHAIN_SIDE, CONTACT_COLOURS, EDGE, HIGHLIGHT, MUTED, MUTED_EDGE,
    RATTLER, Rgba, TEXT, WALL, contact_colour, family_colour, viridis,
};
pub use legend::{Legend, LegendItem, legend, significant};
pub use outline::{Piece, Pieces, pieces};
pub use overlay::{ForceSegment, Highlight, Overlay, OverlayError};
pub use paint::{
    PackingView, Painter, chain_segments, inside_frame, paint_packing, particle_colour,
};
pub use style::{
    CHAIN_WIDTH_AT_MEAN, CHAIN_WIDTH_MAX_FORCE, ColourMode, DEFAULT_FORCE_THRESHOLD,
    PRESSURE_SCALE_MAX, Style,
};

#[cfg(test)]
mod testing {
    use crate::math::{Real, Vec2};
    use crate::shape::{Family, Shape};

    /// One disk of radius 1 at (2, 2), unrotated, for views in a 4 × 4 frame.
    pub(super) fn one_disk() -> (Vec<Shape>, Vec<Vec2>, Vec<Real>) {
        (
            vec![Shape::new(Family::Disk, 0.0, 1.0).unwrap()],
            vec![Vec2::new(2.0, 2.0)],
            vec![0.0],
        )
    }
}
