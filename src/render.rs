//! Rasterising pictures with tiny-skia: the [`SkiaPainter`] (an implementation of
//! [`crate::draw::Painter`]), the camera from world to pixels, and PNG output.
//!
//! Outlines are exact: arcs become cubic Béziers of at most 90° (radial error below
//! 3e-4 of the radius, far below a pixel), filled with anti-aliasing. This module does
//! not decide what is drawn; `draw` does.

use crate::draw::{BACKGROUND, PackingView, Painter, Rgba, paint_packing};
use crate::math::{Real, Vec2};
use crate::shape::{Outline, Segment};
use std::path::Path;
use tiny_skia::{FillRule, LineCap, Paint, PathBuilder, Pixmap, Stroke, Transform};

/// Why a picture could not be made or written.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// The requested size is unusable.
    #[error("image size {0}×{1} pixels is not allowed: both sides must be 16..=16384")]
    BadSize(u32, u32),
    /// Encoding or writing failed.
    #[error("cannot write PNG '{path}': {reason}")]
    Write {
        /// Target file.
        path: String,
        /// Cause.
        reason: String,
    },
}

/// Maps world coordinates (y up) to pixel coordinates (y down).
#[derive(Clone, Copy, Debug)]
pub struct Camera {
    /// Pixels per world length.
    pub scale: Real,
    /// World point drawn at the pixel origin's column and the bottom row.
    pub origin: Vec2,
    /// Image height in pixels.
    pub height: u32,
}

impl Camera {
    /// A camera showing the world box `[min, max]` centred in `width × height` pixels.
    pub fn fit(min: Vec2, max: Vec2, width: u32, height: u32) -> Camera {
        let size = max - min;
        let scale = (width as Real / size.x).min(height as Real / size.y);
        let shown = Vec2::new(width as Real, height as Real) / scale;
        let origin = min - (shown - size) * 0.5;
        Camera {
            scale,
            origin,
            height,
        }
    }

    /// Pixel coordinates of a world point.
    pub fn to_pixel(&self, p: Vec2) -> (f32, f32) {
        let q = (p - self.origin) * self.scale;
        (q.x as f32, (self.height as Real - q.y) as f32)
    }
}

/// A tiny-skia pixmap with a camera: draws world-coordinate primitives.
pub struct SkiaPainter {
    /// The pixels (premultiplied RGBA).
    pub pixmap: Pixmap,
    /// World to pixel mapping.
    pub camera: Camera,
}

fn paint(c: Rgba) -> Paint<'static> {
    let mut p = Paint::default();
    p.set_color_rgba8(c.r, c.g, c.b, c.a);
    p.anti_alias = true;
    p
}

impl SkiaPainter {
    /// A blank picture of `width × height` pixels filled with the background.
    pub fn new(width: u32, height: u32, camera: Camera) -> Result<SkiaPainter, RenderError> {
        if !(16..=16384).contains(&width) || !(16..=16384).contains(&height) {
            return Err(RenderError::BadSize(width, height));
        }
        let mut pixmap = Pixmap::new(width, height).ok_or(RenderError::BadSize(width, height))?;
        let b = BACKGROUND;
        pixmap.fill(tiny_skia::Color::from_rgba8(b.r, b.g, b.b, b.a));
        Ok(SkiaPainter { pixmap, camera })
    }

    fn path_of(&self, outline: &Outline) -> Option<tiny_skia::Path> {
        let cam = &self.camera;
        let mut pb = PathBuilder::new();
        let (x, y) = cam.to_pixel(outline.start);
        pb.move_to(x, y);
        for seg in &outline.segments {
            match *seg {
                Segment::Line { to } => {
                    let (x, y) = cam.to_pixel(to);
                    pb.line_to(x, y);
                }
                Segment::Arc {
                    centre,
                    radius,
                    start,
                    sweep,
                } => {
                    let pieces = (sweep.abs() / (std::f64::consts::FRAC_PI_2))
                        .ceil()
                        .max(1.0);
                    let step = sweep / pieces;
                    let k = 4.0 / 3.0 * (step / 4.0).tan();
                    let mut a0 = start;
                    for _ in 0..pieces as usize {
                        let a1 = a0 + step;
                        let (s0, c0) = a0.sin_cos();
                        let (s1, c1) = a1.sin_cos();
                        let p0 = centre + Vec2::new(c0, s0) * radius;
                        let p1 = centre + Vec2::new(c1, s1) * radius;
                        let q0 = p0 + Vec2::new(-s0, c0) * (k * radius);
                        let q1 = p1 - Vec2::new(-s1, c1) * (k * radius);
                        let (x1, y1) = cam.to_pixel(q0);
                        let (x2, y2) = cam.to_pixel(q1);
                        let (x3, y3) = cam.to_pixel(p1);
                        pb.cubic_to(x1, y1, x2, y2, x3, y3);
                        a0 = a1;
                    }
                }
            }
        }
        pb.close();
        pb.finish()
    }

    /// Writes the picture as PNG.
    pub fn save_png(&self, path: &Path) -> Result<(), RenderError> {
        self.pixmap.save_png(path).map_err(|e| RenderError::Write {
            path: path.display().to_string(),
            reason: e.to_string(),
        })
    }
}

impl Painter for SkiaPainter {
    fn fill_outline(&mut self, outline: &Outline, fill: Rgba, edge: Rgba, edge_width: Real) {
        let Some(path) = self.path_of(outline) else {
            return;
        };
        self.pixmap.fill_path(
            &path,
            &paint(fill),
            FillRule::Winding,
            Transform::identity(),
            None,
        );
        let w = (edge_width * self.camera.scale) as f32;
        if w > 0.0 {
            let stroke = Stroke {
                width: w.max(0.6),
                ..Stroke::default()
            };
            self.pixmap
                .stroke_path(&path, &paint(edge), &stroke, Transform::identity(), None);
        }
    }

    fn line(&mut self, a: Vec2, b: Vec2, width: Real, colour: Rgba) {
        let mut pb = PathBuilder::new();
        let (x0, y0) = self.camera.to_pixel(a);
        let (x1, y1) = self.camera.to_pixel(b);
        pb.move_to(x0, y0);
        pb.line_to(x1, y1);
        let Some(path) = pb.finish() else { return };
        let stroke = Stroke {
            width: ((width * self.camera.scale) as f32).max(0.8),
            line_cap: LineCap::Round,
            ..Stroke::default()
        };
        self.pixmap
            .stroke_path(&path, &paint(colour), &stroke, Transform::identity(), None);
    }
}

/// Renders a packing into a picture `width` pixels wide (height from the aspect ratio).
pub fn render_packing(view: &PackingView, width: u32) -> Result<SkiaPainter, RenderError> {
    let (min, max) = view.bounds();
    let size = max - min;
    let height = ((width as Real) * size.y / size.x).round().max(16.0) as u32;
    let camera = Camera::fit(min, max, width, height);
    let mut p = SkiaPainter::new(width, height, camera)?;
    paint_packing(&mut p, view, Default::default());
    Ok(p)
}
