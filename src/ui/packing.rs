//! The packing in the terminal: the shared renderer (`render::render_rgba`, i.e.
//! `render::SkiaPainter` walked by `draw::paint_packing`, the same code as the PNG)
//! renders into pixels at (columns × 2·rows), and each cell shows two of them as `▀`, foreground = upper
//! pixel, background = lower pixel, in true colour. A terminal cell is about twice as
//! tall as wide, so the pixels come out nearly square and the shapes undistorted.
//! Every colour mode of the snapshots works here, force chains included (drawn with
//! the snapshots' threshold and widths, as far as cells allow), and the inspector's
//! grain is picked out as in a PNG.
//!
//! [`cell_to_world`] inverts the drawing for the mouse. This module draws only; it
//! decides nothing about what is shown.

use crate::draw::{BACKGROUND, ColourMode, ForceSegment, Highlight};
use crate::math::Vec2;
use crate::render::overlay::StateOverlay;
use crate::render::{Camera, RenderOptions, RgbaImage, render_rgba};
use crate::sim::Snapshot;
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::Color;
use ratatui::widgets::Widget;

/// The widget: a snapshot's particles and walls with their true shapes.
#[derive(Clone, Copy)]
pub struct PackingWidget<'a> {
    /// What to draw.
    pub snapshot: &'a Snapshot,
    /// The state's pressures, rattlers, contacts and forces, if known.
    pub overlay: Option<&'a StateOverlay>,
    /// How to colour the grains (family when the overlay is missing).
    pub colour: ColourMode,
    /// The selected grain and its contacts, picked out.
    pub highlight: Option<(usize, &'a [ForceSegment])>,
}

impl PackingWidget<'_> {
    /// The picture the widget shows in a `width × height`-pixel area (two pixels per
    /// cell vertically), exactly as the PNG painter draws it: `None` if the area is
    /// too small to draw in.
    pub fn picture(&self, width: u32, height: u32) -> Option<RgbaImage> {
        let view = crate::app::snapshot_view(self.snapshot);
        let mut overlay = self.overlay.map(|o| o.overlay()).unwrap_or_default();
        overlay.highlight = self
            .highlight
            .map(|(particle, contacts)| Highlight { particle, contacts });
        let colour = if overlay.check(&view, self.colour).is_ok() {
            self.colour
        } else {
            ColourMode::Family
        };
        let options = RenderOptions {
            width_px: width,
            height_px: Some(height),
            mode: colour,
            caption: None,
            legend: false,
            ..RenderOptions::default()
        };
        // The renderer refuses pictures under 16 pixels a side: too small to show.
        // Its pixels come demultiplied (straight alpha), as a terminal wants them.
        render_rgba(&view, &overlay, &options).ok()
    }

    /// The picture the half-block view shows in `area`: two pixels per cell, one
    /// column of pixels per column of cells.
    pub fn half_block_picture(&self, area: Rect) -> Option<RgbaImage> {
        self.picture(u32::from(area.width), 2 * u32::from(area.height))
    }
}

/// The camera of the widget's picture in a panel of `inner` cells.
pub fn camera(s: &Snapshot, inner: Rect) -> Camera {
    let (min, max) = crate::app::snapshot_view(s).bounds();
    Camera::fit(min, max, inner.width as u32, 2 * inner.height as u32)
}

/// The world point at the middle of cell (`col`, `row`) of the terminal, for a packing
/// drawn in `inner`; `None` outside it.
pub fn cell_to_world(s: &Snapshot, inner: Rect, col: u16, row: u16) -> Option<Vec2> {
    let inside = col >= inner.x
        && col < inner.x + inner.width
        && row >= inner.y
        && row < inner.y + inner.height;
    inside.then(|| {
        let x = (col - inner.x) as f64 + 0.5;
        let y = 2.0 * (row - inner.y) as f64 + 1.0;
        camera(s, inner).to_world(x, y)
    })
}

impl Widget for PackingWidget<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        if let Some(img) = self.half_block_picture(area) {
            half_blocks(&img, area, buf);
        }
    }
}

/// Shows a picture of (`area`'s columns × twice its rows) pixels in `area`, two pixels
/// per cell as `▀`: the widget's drawing, for a picture painted elsewhere.
pub fn half_blocks(img: &RgbaImage, area: Rect, buf: &mut Buffer) {
    let colour = |x: u32, y: u32| {
        let c = img.pixel(x, y);
        Color::Rgb(c.r, c.g, c.b)
    };
    let bg = Color::Rgb(BACKGROUND.r, BACKGROUND.g, BACKGROUND.b);
    for row in 0..area.height {
        for col in 0..area.width {
            let upper = colour(col as u32, 2 * row as u32);
            let lower = colour(col as u32, 2 * row as u32 + 1);
            if let Some(cell) = buf.cell_mut((area.x + col, area.y + row)) {
                if upper == bg && lower == bg {
                    cell.set_char(' ').set_bg(bg);
                } else {
                    cell.set_char('▀').set_fg(upper).set_bg(lower);
                }
            }
        }
    }
}
