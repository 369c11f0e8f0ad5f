//! The packing in the terminal: the shared painter (`render::SkiaPainter` walked by
//! `draw::paint_packing`, the same code as the PNG) renders into pixels at
//! (columns × 2·rows), and each cell shows two of them as `▀`, foreground = upper
//! pixel, background = lower pixel, in true colour. A terminal cell is about twice as
//! tall as wide, so the pixels come out nearly square and the shapes undistorted.
//! This module draws only; it decides nothing about what is shown.

use crate::draw::{BACKGROUND, PackingView, paint_packing};
use crate::render::{Camera, SkiaPainter};
use crate::sim::Snapshot;
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::Color;
use ratatui::widgets::Widget;

/// The widget: a snapshot's particles and walls with their true shapes.
pub struct PackingWidget<'a> {
    /// What to draw.
    pub snapshot: &'a Snapshot,
}

impl Widget for PackingWidget<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let (w, h) = (area.width as u32, 2 * area.height as u32);
        let s = self.snapshot;
        let view = PackingView {
            shapes: &s.shapes,
            centres: &s.positions,
            angles: &s.angles,
            frame_min: s.frame_min,
            frame_max: s.frame_max,
        };
        let (min, max) = view.bounds();
        let camera = Camera::fit(min, max, w, h);
        // The painter refuses pictures under 16 pixels a side: too small to show.
        let Ok(mut painter) = SkiaPainter::new(w, h, camera) else {
            return;
        };
        paint_packing(&mut painter, &view, Default::default());
        let px = painter.pixmap.pixels();
        // tiny-skia stores premultiplied alpha: demultiply before showing.
        let colour = |i: usize| {
            let c = px[i].demultiply();
            Color::Rgb(c.red(), c.green(), c.blue())
        };
        let bg = Color::Rgb(BACKGROUND.r, BACKGROUND.g, BACKGROUND.b);
        for row in 0..area.height {
            for col in 0..area.width {
                let i = 2 * row as usize * w as usize + col as usize;
                let upper = colour(i);
                let lower = colour(i + w as usize);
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
}
