//! Rasterising pictures with tiny-skia: the [`SkiaPainter`] (an implementation of
//! [`crate::draw::Painter`]), the camera from world to pixels, the layout of a picture
//! (caption band above the packing, legend band below), text (in [`text`]), PNG output
//! and straight-alpha RGBA bytes for other displays (the terminal view).
//!
//! [`overlay`] computes, from a state, the per-particle and per-contact quantities that
//! pictures colour by; [`vtk`] writes the same quantities for ParaView.
//!
//! Outlines are exact: arcs become cubic Béziers of at most 90° (radial error below
//! 3e-4 of the radius, far below a pixel; the arcs are cut by `draw::pieces`), filled
//! with anti-aliasing. This module does
//! not decide what is drawn, nor which words a caption or legend holds; `draw` does.
//! It only places and rasterises them.

pub mod overlay;
pub mod plot;
pub mod text;
pub mod vtk;

use crate::draw::{
    BACKGROUND, Caption, ColourMode, DEFAULT_FORCE_THRESHOLD, EDGE, Legend, LegendItem, Overlay,
    OverlayError, PackingView, Painter, Piece, Rgba, Style, TEXT, legend, paint_packing, pieces,
};
use crate::math::{Real, Vec2};
use crate::shape::Outline;
use std::path::Path;
use tiny_skia::{FillRule, LineCap, Paint, PathBuilder, Pixmap, Rect, Stroke, Transform};

/// The largest arc one cubic Bézier of an outline stands for (rad): 90°, where its
/// radial error is below 3e-4 of the radius.
const BEZIER_ARC: Real = std::f64::consts::FRAC_PI_2;

/// Why a picture could not be made or written.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// The requested size is unusable.
    #[error("image size {0}×{1} pixels is not allowed: both sides must be 16..=16384")]
    BadSize(u32, u32),
    /// A fixed-height picture has no room for the packing besides caption and legend.
    #[error(
        "a {width}×{height} picture leaves {left} pixel rows for the packing after the caption and legend; at least 16 are needed"
    )]
    NoRoom {
        /// Requested width (pixels).
        width: u32,
        /// Requested height (pixels).
        height: u32,
        /// Rows left for the packing.
        left: i64,
    },
    /// The overlay lacks what the colour mode needs.
    #[error(transparent)]
    Overlay(#[from] OverlayError),
    /// Writing an export (VTK) failed.
    #[error("cannot write '{path}': {reason}")]
    WriteFile {
        /// Target file.
        path: String,
        /// Cause.
        reason: String,
    },
    /// Encoding or writing failed.
    #[error("cannot write PNG '{path}': {reason}")]
    Write {
        /// Target file.
        path: String,
        /// Cause.
        reason: String,
    },
}

/// The smallest mean grain diameter, in pixels, at which grain edges are drawn.
pub const MIN_EDGE_GRAIN_PX: Real = 4.0;

/// Maps world coordinates (y up) to pixel coordinates (y down).
#[derive(Clone, Copy, Debug)]
pub struct Camera {
    /// Pixels per world length.
    pub scale: Real,
    /// World point drawn at the left column and the bottom row of the camera's area.
    pub origin: Vec2,
    /// Height of the camera's area in pixels.
    pub height: u32,
    /// Pixel row of the camera's area's top edge (0 when it fills the image; the
    /// caption band's height when a caption is above it).
    pub top: u32,
}

impl Camera {
    /// A camera showing the world box `[min, max]` centred in `width × height` pixels
    /// at the top of the image.
    pub fn fit(min: Vec2, max: Vec2, width: u32, height: u32) -> Camera {
        let size = max - min;
        let scale = (width as Real / size.x).min(height as Real / size.y);
        let shown = Vec2::new(width as Real, height as Real) / scale;
        let origin = min - (shown - size) * 0.5;
        Camera {
            scale,
            origin,
            height,
            top: 0,
        }
    }

    /// Pixel coordinates of a world point.
    pub fn to_pixel(&self, p: Vec2) -> (f32, f32) {
        let q = (p - self.origin) * self.scale;
        (
            q.x as f32,
            (self.top as Real + self.height as Real - q.y) as f32,
        )
    }

    /// The world point at pixel coordinates (the inverse of [`Camera::to_pixel`]).
    pub fn to_world(&self, x: Real, y: Real) -> Vec2 {
        self.origin + Vec2::new(x, self.top as Real + self.height as Real - y) / self.scale
    }
}

/// A picture as straight-alpha (not premultiplied) sRGB bytes, row-major from the top
/// left, 4 bytes per pixel: what a terminal or another encoder wants.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RgbaImage {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width × height × 4` bytes, R, G, B, A.
    pub data: Vec<u8>,
}

impl RgbaImage {
    /// The pixel at column `x`, row `y` (from the top).
    pub fn pixel(&self, x: u32, y: u32) -> Rgba {
        let i = 4 * (y as usize * self.width as usize + x as usize);
        let d = &self.data[i..i + 4];
        Rgba {
            r: d[0],
            g: d[1],
            b: d[2],
            a: d[3],
        }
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
        // The handle length factor 4/3 tan(θ/4) of a piece of sweep θ: the pieces of
        // one arc share θ, so it is computed once per arc.
        let mut handle = (Real::NAN, 0.0);
        for piece in pieces(outline, BEZIER_ARC) {
            match piece {
                Piece::Line { to } => {
                    let (x, y) = cam.to_pixel(to);
                    pb.line_to(x, y);
                }
                Piece::Arc {
                    centre,
                    radius,
                    from,
                    to,
                    sweep,
                } => {
                    if sweep != handle.0 {
                        handle = (sweep, 4.0 / 3.0 * (sweep / 4.0).tan());
                    }
                    let k = handle.1;
                    let p0 = centre + from * radius;
                    let p1 = centre + to * radius;
                    let q0 = p0 + Vec2::new(-from.y, from.x) * (k * radius);
                    let q1 = p1 - Vec2::new(-to.y, to.x) * (k * radius);
                    let (x1, y1) = cam.to_pixel(q0);
                    let (x2, y2) = cam.to_pixel(q1);
                    let (x3, y3) = cam.to_pixel(p1);
                    pb.cubic_to(x1, y1, x2, y2, x3, y3);
                }
            }
        }
        pb.close();
        pb.finish()
    }

    /// The pixel at column `x`, row `y` (from the top), straight alpha.
    pub fn pixel(&self, x: u32, y: u32) -> Rgba {
        let p = self.pixmap.pixels()[(y * self.pixmap.width() + x) as usize].demultiply();
        Rgba {
            r: p.red(),
            g: p.green(),
            b: p.blue(),
            a: p.alpha(),
        }
    }

    /// The picture as straight-alpha RGBA bytes (the pixmap's premultiplied pixels
    /// demultiplied; identical for the opaque pictures `render_packing` makes).
    pub fn to_rgba(&self) -> RgbaImage {
        let mut data = Vec::with_capacity(self.pixmap.pixels().len() * 4);
        for p in self.pixmap.pixels() {
            let c = p.demultiply();
            data.extend_from_slice(&[c.red(), c.green(), c.blue(), c.alpha()]);
        }
        RgbaImage {
            width: self.pixmap.width(),
            height: self.pixmap.height(),
            data,
        }
    }

    /// Writes the picture as PNG.
    pub fn save_png(&self, path: &Path) -> Result<(), RenderError> {
        self.pixmap.save_png(path).map_err(|e| RenderError::Write {
            path: path.display().to_string(),
            reason: e.to_string(),
        })
    }

    /// An axis-aligned rectangle in pixel coordinates, with an optional 1 px edge.
    fn rect_px(&mut self, x: f32, y: f32, w: f32, h: f32, fill: Rgba, edge: Option<Rgba>) {
        let Some(r) = Rect::from_xywh(x, y, w, h) else {
            return;
        };
        self.pixmap
            .fill_rect(r, &paint(fill), Transform::identity(), None);
        if let Some(e) = edge {
            self.frame_px(x, y, w, h, e);
        }
    }

    /// The 1 px outline of an axis-aligned rectangle in pixel coordinates.
    fn frame_px(&mut self, x: f32, y: f32, w: f32, h: f32, colour: Rgba) {
        let Some(r) = Rect::from_xywh(x, y, w, h) else {
            return;
        };
        let path = PathBuilder::from_rect(r);
        let stroke = Stroke {
            width: 1.0,
            ..Stroke::default()
        };
        self.pixmap
            .stroke_path(&path, &paint(colour), &stroke, Transform::identity(), None);
    }

    /// A line in pixel coordinates (butt caps).
    fn line_px(&mut self, x0: f32, y0: f32, x1: f32, y1: f32, width: f32, colour: Rgba) {
        let mut pb = PathBuilder::new();
        pb.move_to(x0, y0);
        pb.line_to(x1, y1);
        let Some(path) = pb.finish() else { return };
        let stroke = Stroke {
            width: width.max(0.8),
            ..Stroke::default()
        };
        self.pixmap
            .stroke_path(&path, &paint(colour), &stroke, Transform::identity(), None);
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
        // Under a pixel wide a line is drawn as an anti-aliased hairline (width 0 in
        // tiny-skia): the same one-pixel trace, without stroking a round-capped
        // outline, which costs far more when thousands of chains are drawn small.
        let px = (width * self.camera.scale) as f32;
        let stroke = Stroke {
            width: if px < 1.0 { 0.0 } else { px },
            line_cap: LineCap::Round,
            ..Stroke::default()
        };
        self.pixmap
            .stroke_path(&path, &paint(colour), &stroke, Transform::identity(), None);
    }
}

/// How to make a picture of a packing.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderOptions {
    /// Width of the picture in pixels (16..=16384).
    pub width_px: u32,
    /// Height of the whole picture in pixels; `None`: the packing's aspect ratio plus
    /// the caption and legend bands. Give it when the picture must fill a fixed area
    /// (a terminal); the packing is then centred in what the bands leave.
    pub height_px: Option<u32>,
    /// How particles are coloured.
    pub mode: ColourMode,
    /// Draw particle edges (where grains are at least [`MIN_EDGE_GRAIN_PX`] across).
    pub edges: bool,
    /// Force-chain threshold, in units of the mean normal force
    /// (default [`DEFAULT_FORCE_THRESHOLD`]).
    pub force_threshold: Real,
    /// Text band above the packing.
    pub caption: Option<Caption>,
    /// Legend band below the packing, explaining the colour mode.
    pub legend: bool,
    /// Font size in pixels per em; `None`: the width / 55, between 11 and 40 px, so
    /// text keeps the same proportion to the picture.
    pub font_px: Option<f32>,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            width_px: 1200,
            height_px: None,
            mode: ColourMode::Family,
            edges: true,
            force_threshold: DEFAULT_FORCE_THRESHOLD,
            caption: None,
            legend: true,
            font_px: None,
        }
    }
}

impl RenderOptions {
    /// The drawing style these options ask for.
    pub fn style(&self) -> Style {
        Style {
            mode: self.mode,
            edges: self.edges,
            force_threshold: self.force_threshold,
        }
    }

    fn font_px(&self) -> f32 {
        self.font_px
            .unwrap_or((self.width_px as f32 / 55.0).clamp(11.0, 40.0))
    }
}

/// Something placed in a band, in pixels relative to the band's top left corner.
enum Placed {
    Text {
        x: f32,
        baseline: f32,
        text: String,
        px: f32,
    },
    Swatch {
        x: f32,
        y: f32,
        size: f32,
        colour: Rgba,
    },
    Bar {
        x: f32,
        y: f32,
        w: f32,
        h: f32,
        colours: Vec<Rgba>,
    },
    Line {
        x0: f32,
        y0: f32,
        x1: f32,
        y1: f32,
        width: f32,
        colour: Rgba,
    },
}

/// A laid-out band: its height and contents.
struct Band {
    height: f32,
    items: Vec<Placed>,
}

const CAPTION_SEPARATOR: &str = "   ·   ";

/// The caption's items in lines no wider than `width` (pixels), wrapping between items.
fn layout_caption(caption: &Caption, width: f32, px: f32) -> Band {
    let items = caption.items();
    if items.is_empty() {
        return Band {
            height: 0.0,
            items: Vec::new(),
        };
    }
    let pad = 0.6 * px;
    let (ascent, _, line_h) = text::line_metrics(px);
    let mut lines: Vec<String> = Vec::new();
    for it in items {
        match lines.last_mut() {
            Some(l)
                if text::text_width(&format!("{l}{CAPTION_SEPARATOR}{it}"), px)
                    <= width - 2.0 * pad =>
            {
                l.push_str(CAPTION_SEPARATOR);
                l.push_str(&it);
            }
            _ => lines.push(it),
        }
    }
    let placed = lines
        .iter()
        .enumerate()
        .map(|(k, l)| Placed::Text {
            x: pad,
            baseline: pad + ascent + k as f32 * line_h,
            text: l.clone(),
            px,
        })
        .collect();
    Band {
        height: 2.0 * pad + lines.len() as f32 * line_h,
        items: placed,
    }
}

/// The legend: its title on one line, then its entries flowing left to right and
/// wrapping; `scale` (pixels per world length) sizes sample lines.
fn layout_legend(lg: &Legend, width: f32, px: f32, scale: f32) -> Band {
    let pad = 0.6 * px;
    let small = 0.9 * px;
    let (ascent, _, line_h) = text::line_metrics(px);
    let (s_ascent, _, s_line_h) = text::line_metrics(small);
    let mut items = vec![Placed::Text {
        x: pad,
        baseline: pad + ascent,
        text: lg.title.clone(),
        px,
    }];
    let gap = 1.2 * px;
    let inner = 0.4 * px;
    let sample_len = 2.5 * px;
    let bar_w = (width - 2.0 * pad).min(16.0 * px);
    // First pass: each entry's size and place in the flow (row, x); then the rows'
    // heights, so that every entry of a row shares its middle line (a thick sample
    // line must not push its label below its neighbours').
    let mut placed_at: Vec<(usize, f32, f32)> = Vec::with_capacity(lg.items.len());
    let mut row_heights: Vec<f32> = vec![0.0];
    let mut x = pad;
    for it in &lg.items {
        let (w, h) = match it {
            LegendItem::Swatch { label, .. } => {
                (px + inner + text::text_width(label, small), s_line_h)
            }
            LegendItem::Line { label, width, .. } => (
                sample_len + inner + text::text_width(label, small),
                s_line_h.max(*width as f32 * scale + 4.0),
            ),
            LegendItem::ColourBar { .. } => (bar_w, px + 0.3 * px + s_line_h),
        };
        if x > pad && x + w > width - pad {
            x = pad;
            row_heights.push(0.0);
        }
        let row = row_heights.len() - 1;
        row_heights[row] = row_heights[row].max(h);
        placed_at.push((row, x, w));
        x += w + gap;
    }
    let first_top = pad + line_h + 0.3 * px;
    let row_tops: Vec<f32> = row_heights
        .iter()
        .scan(first_top, |top, h| {
            let t = *top;
            *top += h + 0.3 * px;
            Some(t)
        })
        .collect();
    for (it, &(row, x, _)) in lg.items.iter().zip(&placed_at) {
        let row_top = row_tops[row];
        let mid = row_top + 0.5 * row_heights[row].max(s_line_h);
        match it {
            LegendItem::Swatch { colour, label } => {
                items.push(Placed::Swatch {
                    x,
                    y: mid - 0.5 * px,
                    size: px,
                    colour: *colour,
                });
                items.push(Placed::Text {
                    x: x + px + inner,
                    baseline: mid - 0.5 * s_line_h + s_ascent,
                    text: label.clone(),
                    px: small,
                });
            }
            LegendItem::Line {
                colour,
                width: lw,
                label,
            } => {
                items.push(Placed::Line {
                    x0: x,
                    y0: mid,
                    x1: x + sample_len,
                    y1: mid,
                    width: *lw as f32 * scale,
                    colour: *colour,
                });
                items.push(Placed::Text {
                    x: x + sample_len + inner,
                    baseline: mid - 0.5 * s_line_h + s_ascent,
                    text: label.clone(),
                    px: small,
                });
            }
            LegendItem::ColourBar { colours, ticks } => {
                items.push(Placed::Bar {
                    x,
                    y: row_top,
                    w: bar_w,
                    h: px,
                    colours: colours.clone(),
                });
                for (t, label) in ticks {
                    let tx = x + *t as f32 * bar_w;
                    items.push(Placed::Line {
                        x0: tx,
                        y0: row_top + px,
                        x1: tx,
                        y1: row_top + 1.25 * px,
                        width: 1.0,
                        colour: TEXT,
                    });
                    let lw = text::text_width(label, small);
                    let lx = (tx - 0.5 * lw).clamp(pad * 0.5, width - lw - pad * 0.5);
                    items.push(Placed::Text {
                        x: lx,
                        baseline: row_top + 1.3 * px + s_ascent,
                        text: label.clone(),
                        px: small,
                    });
                }
            }
        }
    }
    let last = row_heights.len() - 1;
    Band {
        height: row_tops[last] + row_heights[last] + pad,
        items,
    }
}

fn draw_band(p: &mut SkiaPainter, band: &Band, top: f32) {
    for it in &band.items {
        match it {
            Placed::Text {
                x,
                baseline,
                text: s,
                px,
            } => text::draw_text(&mut p.pixmap, s, *x, top + baseline, *px, TEXT),
            Placed::Swatch { x, y, size, colour } => {
                p.rect_px(*x, top + y, *size, *size, *colour, Some(EDGE));
            }
            Placed::Bar {
                x,
                y,
                w,
                h,
                colours,
            } => {
                let n = colours.len().max(1) as f32;
                for (k, c) in colours.iter().enumerate() {
                    // Overlap by a pixel so that no seam of background shows between steps.
                    let x0 = x + k as f32 * w / n;
                    let wk = if k + 1 == colours.len() {
                        w / n
                    } else {
                        w / n + 1.0
                    };
                    p.rect_px(x0, top + y, wk, *h, *c, None);
                }
                p.frame_px(*x, top + y, *w, *h, EDGE);
            }
            Placed::Line {
                x0,
                y0,
                x1,
                y1,
                width,
                colour,
            } => p.line_px(*x0, top + y0, *x1, top + y1, *width, *colour),
        }
    }
}

/// Renders a packing: the caption band (if any) on top, the packing with its walls,
/// the legend band (if asked) below. `overlay` supplies what the colour mode needs
/// (checked: a missing array or a wrong length is an error, not a blank picture).
pub fn render_packing(
    view: &PackingView,
    overlay: &Overlay,
    options: &RenderOptions,
) -> Result<SkiaPainter, RenderError> {
    let mut style = options.style();
    overlay.check(view, style.mode)?;
    let width = options.width_px;
    if !(16..=16384).contains(&width) {
        return Err(RenderError::BadSize(width, options.height_px.unwrap_or(0)));
    }
    let px = options.font_px();
    let w = width as f32;
    let (min, max) = view.bounds();
    let size = max - min;
    // Pixels per world length if the packing fills the width (an upper bound when the
    // height is fixed); it sizes the legend's sample lines.
    let scale_w = (width as Real / size.x) as f32;
    let caption = options
        .caption
        .as_ref()
        .map(|c| layout_caption(c, w, px * 1.1));
    let lg = options
        .legend
        .then(|| layout_legend(&legend(view, overlay, &style), w, px, scale_w));
    let cap_h = caption.as_ref().map_or(0.0, |b| b.height).ceil() as u32;
    let leg_h = lg.as_ref().map_or(0.0, |b| b.height).ceil() as u32;
    let (pack_h, total_h) = match options.height_px {
        Some(h) => {
            let left = h as i64 - cap_h as i64 - leg_h as i64;
            if left < 16 {
                return Err(RenderError::NoRoom {
                    width,
                    height: h,
                    left,
                });
            }
            (left as u32, h)
        }
        None => {
            let ph = ((width as Real) * size.y / size.x).round().max(16.0) as u32;
            (ph, ph + cap_h + leg_h)
        }
    };
    let mut camera = Camera::fit(min, max, width, pack_h);
    camera.top = cap_h;
    // Edges are a few hundredths of a grain wide: below MIN_EDGE_GRAIN_PX pixels per
    // grain they are invisible, yet stroking them costs more than the fills.
    style.edges &= 2.0 * view.mean_radius() * camera.scale >= MIN_EDGE_GRAIN_PX;
    let mut p = SkiaPainter::new(width, total_h, camera)?;
    paint_packing(&mut p, view, overlay, &style);
    if let Some(b) = &caption {
        draw_band(&mut p, b, 0.0);
    }
    if let Some(b) = &lg {
        draw_band(&mut p, b, (cap_h + pack_h) as f32);
    }
    Ok(p)
}

/// Renders a packing and returns it as straight-alpha RGBA bytes (see
/// [`render_packing`]); for a terminal, give `height_px` and usually no caption or
/// legend.
pub fn render_rgba(
    view: &PackingView,
    overlay: &Overlay,
    options: &RenderOptions,
) -> Result<RgbaImage, RenderError> {
    Ok(render_packing(view, overlay, options)?.to_rgba())
}
