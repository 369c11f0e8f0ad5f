//! Line plots of a run's gauges as PNG (plotters on an RGB buffer, text in the embedded
//! DejaVu Sans, written by tiny-skia's PNG encoder like every other picture).
//!
//! A figure is a grid of [`Panel`]s sharing one x quantity; each panel holds a few
//! labelled [`Curve`]s — lines, or markers with optional vertical error bars —
//! optionally a horizontal reference line (a steady-state mean), a shaded x window (the
//! interval it was averaged over) and the diagonal y = x (one method against another). This module only draws what
//! it is given; which gauges are plotted, and over which window, is the caller's choice.

use plotters::prelude::*;
use plotters::style::FontStyle;
use std::path::Path;
use std::sync::Once;

/// How a curve's points are marked.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Marker {
    /// No marker: the points are joined by a line.
    #[default]
    Line,
    /// Filled circles.
    Circle,
    /// Filled squares.
    Square,
    /// Filled triangles.
    Triangle,
    /// Filled diamonds.
    Diamond,
    /// Crosses.
    Cross,
    /// Open circles (e.g. a second method beside the first).
    Ring,
}

/// One labelled curve: `(x, y)` points in the caller's units, drawn in order.
#[derive(Clone, Debug, Default)]
pub struct Curve {
    /// Legend text.
    pub label: String,
    /// The points; non-finite ones are skipped.
    pub points: Vec<(f64, f64)>,
    /// How the points are drawn.
    pub marker: Marker,
    /// Vertical error bars, `(low, high)` in y, one per point (empty: no bars).
    pub errors: Vec<(f64, f64)>,
    /// Palette index of its colour (None: its position in the panel).
    pub colour: Option<usize>,
    /// Drawn light (a quarter of its colour's opacity), behind what matters: e.g. raw,
    /// spiky values under their running mean.
    pub faint: bool,
}

impl Curve {
    /// A line through `points`.
    pub fn line(label: impl Into<String>, points: Vec<(f64, f64)>) -> Curve {
        Curve {
            label: label.into(),
            points,
            ..Curve::default()
        }
    }
}

/// One panel of a figure.
#[derive(Clone, Debug, Default)]
pub struct Panel {
    /// Y-axis label (quantity and unit).
    pub y_label: String,
    /// The curves, drawn in the palette's order.
    pub curves: Vec<Curve>,
    /// A horizontal reference line and its legend text (e.g. the mean sin φ*).
    pub reference: Option<(f64, String)>,
    /// An x interval shaded behind the curves (e.g. the averaging window).
    pub window: Option<(f64, f64)>,
    /// Draw the diagonal y = x, and give both axes the same range.
    pub diagonal: bool,
    /// A y interval shaded across the panel (e.g. an allowed error), with its legend.
    pub band: Option<(f64, f64, String)>,
}

/// A figure: a title, the shared x label and the panels, laid out `columns` wide.
#[derive(Clone, Debug)]
pub struct Figure {
    /// Title line above the panels.
    pub title: String,
    /// X-axis label (quantity and unit), shared by every panel.
    pub x_label: String,
    /// The panels, row by row.
    pub panels: Vec<Panel>,
    /// Panels per row (≥ 1).
    pub columns: usize,
    /// A logarithmic x axis (points with x ≤ 0 are left out).
    pub x_log: bool,
}

const FONT: &str = "sans-serif";
/// The curve colours (the first four of matplotlib's tab10, then brown and grey).
pub const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(127, 127, 127),
];

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The embedded font is a valid TrueType file (it is also what fontdue reads for
        // captions); a failure here would leave plotters without any text.
        let _ = plotters::style::register_font(FONT, FontStyle::Normal, super::text::FONT_BYTES);
    });
}

/// Range of `values` with a 5 % margin; a flat or empty range is widened to stay drawable.
fn padded_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let span = hi - lo;
    let pad = if span > 0.0 {
        0.05 * span
    } else {
        0.5 * lo.abs().max(1e-3)
    };
    (lo - pad, hi + pad)
}

/// A tick label: at most four decimals, trailing zeros dropped (`10000`, `0.05`).
fn tick(v: f64) -> String {
    let s = format!("{v:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.into() }
}

/// A tick label of a log axis drawn in log10 x: x itself with two significant digits
/// (`0.5`, `20`, `3e+03`).
fn tick_log(v: f64) -> String {
    let x = 10f64.powf(v);
    if (0.01..10_000.0).contains(&x) {
        let digits = (1 - x.log10().floor() as i32).max(0) as usize;
        tick(format!("{x:.digits$}").parse().unwrap_or(x))
    } else {
        format!("{x:.0e}")
    }
}

/// Draws `figure` at `width`×`height` pixels into an RGB buffer (row-major, 3 bytes per
/// pixel). Errors name what failed in plotters.
pub fn render_rgb(figure: &Figure, width: u32, height: u32) -> Result<Vec<u8>, String> {
    register_font();
    let mut buf = vec![255u8; width as usize * height as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let (title_area, body) = root.split_vertically(36);
        title_area
            .titled(&figure.title, (FONT, 20))
            .map_err(|e| e.to_string())?;
        let columns = figure.columns.max(1);
        let rows = figure.panels.len().div_ceil(columns).max(1);
        let cells = body.split_evenly((rows, columns));
        // A log axis is drawn as a linear one in log10 x, its ticks labelled in x.
        let log_x = |x: f64| if x > 0.0 { x.log10() } else { f64::NAN };
        let panels: Vec<Panel> = if figure.x_log {
            figure
                .panels
                .iter()
                .map(|p| Panel {
                    curves: p
                        .curves
                        .iter()
                        .map(|c| Curve {
                            points: c.points.iter().map(|&(x, y)| (log_x(x), y)).collect(),
                            ..c.clone()
                        })
                        .collect(),
                    window: p.window.map(|(a, b)| (log_x(a), log_x(b))),
                    ..p.clone()
                })
                .collect()
        } else {
            figure.panels.clone()
        };
        let x_range = padded_range(
            panels
                .iter()
                .flat_map(|p| p.curves.iter().flat_map(|c| c.points.iter().map(|q| q.0))),
        );
        for (panel, cell) in panels.iter().zip(cells.iter()) {
            draw_panel(panel, cell, &figure.x_label, x_range, figure.x_log)?;
        }
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(buf)
}

fn draw_panel(
    panel: &Panel,
    area: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
    x_label: &str,
    x_range: (f64, f64),
    x_log: bool,
) -> Result<(), String> {
    let mut y_range = padded_range(
        panel
            .curves
            .iter()
            .flat_map(|c| {
                c.points.iter().enumerate().flat_map(|(i, q)| {
                    let (lo, hi) = c.errors.get(i).copied().unwrap_or((q.1, q.1));
                    [q.1, lo, hi]
                })
            })
            .chain(panel.reference.iter().map(|r| r.0))
            .chain(panel.band.iter().flat_map(|b| [b.0, b.1])),
    );
    let mut x_range = x_range;
    if panel.diagonal {
        let both = (x_range.0.min(y_range.0), x_range.1.max(y_range.1));
        (x_range, y_range) = (both, both);
    }
    let mut chart = ChartBuilder::on(area)
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(64)
        .build_cartesian_2d(x_range.0..x_range.1, y_range.0..y_range.1)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(&panel.y_label)
        .label_style((FONT, 14))
        .x_label_formatter(&|v| if x_log { tick_log(*v) } else { tick(*v) })
        .y_label_formatter(&|v| tick(*v))
        .axis_desc_style((FONT, 16))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(|e| e.to_string())?;
    if let Some((a, b)) = panel.window {
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(a, y_range.0), (b, y_range.1)],
                RGBColor(255, 236, 179).filled(),
            )))
            .map_err(|e| e.to_string())?;
    }
    if let Some((lo, hi, label)) = &panel.band {
        let shade = RGBColor(220, 235, 220);
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(x_range.0, *lo), (x_range.1, *hi)],
                shade.filled(),
            )))
            .map_err(|e| e.to_string())?
            .label(label.clone())
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 18, y + 5)], shade.filled()));
    }
    if panel.diagonal {
        chart
            .draw_series(LineSeries::new(
                [(x_range.0, x_range.0), (x_range.1, x_range.1)],
                RGBColor(160, 160, 160).stroke_width(1),
            ))
            .map_err(|e| e.to_string())?
            .label("y = x")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], RGBColor(160, 160, 160)));
    }
    for (i, c) in panel.curves.iter().enumerate() {
        let full = PALETTE[c.colour.unwrap_or(i) % PALETTE.len()];
        let colour = if c.faint {
            full.mix(0.25)
        } else {
            full.mix(1.0)
        };
        let finite = || {
            c.points
                .iter()
                .copied()
                .enumerate()
                .filter(|(_, (x, y))| x.is_finite() && y.is_finite())
        };
        if c.marker == Marker::Line {
            // plotters joins thick polylines with unlimited mitres, which spike far out
            // of the panel at the sharp turns of a dense noisy series: dense series get
            // hairlines.
            let width = if c.points.len() > 300 { 1 } else { 2 };
            chart
                .draw_series(LineSeries::new(
                    finite().map(|(_, p)| p),
                    colour.stroke_width(width),
                ))
                .map_err(|e| e.to_string())?
                .label(c.label.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2))
                });
            continue;
        }
        let bars = finite().filter_map(|(k, (x, y))| {
            let (lo, hi) = c.errors.get(k).copied()?;
            (lo.is_finite() && hi.is_finite() && hi > lo)
                .then(|| ErrorBar::new_vertical(x, lo, y, hi, colour.stroke_width(1), 8))
        });
        chart.draw_series(bars).map_err(|e| e.to_string())?;
        // Each marker is an element in pixel offsets around its point, composed onto
        // the point for the series and onto the legend's sample position (one concrete
        // element type per marker kind, as plotters' series and legends need).
        let (fill, ring, r) = (colour.filled(), colour.stroke_width(2), 5);
        macro_rules! markers {
            ($shape:expr) => {{
                let shape = $shape;
                chart
                    .draw_series(finite().map(|(_, p)| EmptyElement::at(p) + shape()))
                    .map_err(|e| e.to_string())?
                    .label(c.label.clone())
                    .legend(move |(x, y)| EmptyElement::at((x + 9, y)) + shape());
            }};
        }
        match c.marker {
            Marker::Line | Marker::Circle => markers!(move || Circle::new((0, 0), r, fill)),
            Marker::Ring => markers!(move || Circle::new((0, 0), r, ring)),
            Marker::Square => {
                markers!(move || Rectangle::new([(1 - r, 1 - r), (r - 1, r - 1)], fill))
            }
            Marker::Triangle => {
                markers!(move || { Polygon::new(vec![(0, -r - 1), (r + 1, r), (-r - 1, r)], fill) })
            }
            Marker::Diamond => markers!(move || {
                Polygon::new(vec![(0, -r - 1), (r + 1, 0), (0, r + 1), (-r - 1, 0)], fill)
            }),
            Marker::Cross => markers!(move || Cross::new((0, 0), r, ring)),
        }
    }
    if let Some((y, label)) = &panel.reference {
        let y = *y;
        chart
            .draw_series(LineSeries::new(
                [(x_range.0, y), (x_range.1, y)],
                BLACK.stroke_width(1),
            ))
            .map_err(|e| e.to_string())?
            .label(label.clone())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], BLACK.stroke_width(1))
            });
    }
    let corner = legend_corner(panel, x_range, y_range);
    chart
        .configure_series_labels()
        .position(corner)
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(200, 200, 200))
        .label_font((FONT, 14))
        .draw()
        .map_err(|e| e.to_string())?;
    Ok(())
}

/// The corner for a panel's legend: of the four, the one whose box (a third of the
/// width, a height growing with the number of entries) covers the fewest points and
/// error bars, the upper right on a tie.
fn legend_corner(panel: &Panel, x_range: (f64, f64), y_range: (f64, f64)) -> SeriesLabelPosition {
    let entries = panel.curves.iter().filter(|c| !c.label.is_empty()).count()
        + usize::from(panel.reference.is_some())
        + usize::from(panel.band.is_some())
        + usize::from(panel.diagonal);
    let (w, h) = (1.0 / 3.0, (0.08 + 0.055 * entries as f64).min(0.9));
    let frac = |v: f64, (lo, hi): (f64, f64)| (v - lo) / (hi - lo);
    let covered = |right: bool, upper: bool| {
        let in_box = |x: f64, y: f64| {
            let (fx, fy) = (frac(x, x_range), frac(y, y_range));
            let fx_ok = if right { fx >= 1.0 - w } else { fx <= w };
            let fy_ok = if upper { fy >= 1.0 - h } else { fy <= h };
            fx_ok && fy_ok
        };
        panel
            .curves
            .iter()
            .flat_map(|c| {
                c.points.iter().enumerate().map(move |(k, &(x, y))| {
                    let (lo, hi) = c.errors.get(k).copied().unwrap_or((y, y));
                    [y, lo, hi].iter().any(|&v| v.is_finite() && in_box(x, v))
                })
            })
            .filter(|&hit| hit)
            .count()
    };
    [
        (true, true, SeriesLabelPosition::UpperRight),
        (false, true, SeriesLabelPosition::UpperLeft),
        (true, false, SeriesLabelPosition::LowerRight),
        (false, false, SeriesLabelPosition::LowerLeft),
    ]
    .into_iter()
    .min_by_key(|&(right, upper, _)| covered(right, upper))
    .map_or(SeriesLabelPosition::UpperRight, |(_, _, p)| p)
}

/// Draws `figure` and writes it as a PNG at `path`.
pub fn write_png(figure: &Figure, width: u32, height: u32, path: &Path) -> Result<(), String> {
    let rgb = render_rgb(figure, width, height)?;
    let mut pixmap = tiny_skia::Pixmap::new(width, height)
        .ok_or_else(|| format!("a {width}×{height} plot is not a valid picture size"))?;
    for (px, c) in pixmap
        .data_mut()
        .chunks_exact_mut(4)
        .zip(rgb.chunks_exact(3))
    {
        px.copy_from_slice(&[c[0], c[1], c[2], 255]);
    }
    pixmap
        .save_png(path)
        .map_err(|e| format!("cannot write '{}': {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn figure() -> Figure {
        let curve = |label: &str, f: fn(f64) -> f64| {
            Curve::line(
                label,
                (0..100)
                    .map(|i| (i as f64 * 0.003, f(i as f64 * 0.003)))
                    .collect(),
            )
        };
        Figure {
            title: "sin φ against ε_q".into(),
            x_label: "ε_q".into(),
            panels: vec![Panel {
                y_label: "sin φ".into(),
                curves: vec![curve("contacts", |x| (10.0 * x).tanh() * 0.4)],
                reference: Some((0.38, "sin φ* = 0.38".into())),
                window: Some((0.2, 0.3)),
                ..Panel::default()
            }],
            columns: 1,
            x_log: false,
        }
    }

    #[test]
    fn a_plot_has_its_curve_and_its_shaded_window() {
        let (w, h) = (400, 300);
        let rgb = render_rgb(&figure(), w, h).unwrap();
        assert_eq!(rgb.len(), (w * h * 3) as usize);
        let is = |c: [u8; 3]| rgb.chunks_exact(3).filter(|p| **p == c).count();
        let blue = rgb
            .chunks_exact(3)
            .filter(|p| p[2] > 150 && p[0] < 100 && p[1] < 160)
            .count();
        assert!(blue > 200, "the curve is drawn: {blue} bluish pixels");
        assert!(is([255, 236, 179]) > 1000, "the window is shaded");
        // Text was rasterised: some grey-level antialiased pixels that are neither the
        // background nor a palette colour.
        let grey = rgb
            .chunks_exact(3)
            .filter(|p| p[0] == p[1] && p[1] == p[2] && p[0] > 20 && p[0] < 200)
            .count();
        assert!(grey > 100, "labels are drawn: {grey} grey pixels");
    }

    #[test]
    fn ticks_are_short() {
        assert_eq!(tick(10000.0), "10000");
        assert_eq!(tick(0.15000000000000002), "0.15");
        assert_eq!(tick(-0.00001), "0");
        assert_eq!(tick(2.5), "2.5");
    }

    #[test]
    fn empty_and_flat_series_still_draw() {
        let mut f = figure();
        f.panels[0].curves[0].points = vec![(0.0, 1.0), (1.0, 1.0), (2.0, f64::NAN)];
        f.panels.push(Panel::default());
        assert!(render_rgb(&f, 300, 400).is_ok());
    }

    #[test]
    fn markers_draw_their_error_bars_and_the_diagonal() {
        let curve = Curve {
            label: "C".into(),
            points: vec![(0.2, 0.5), (0.8, 0.5)],
            errors: vec![(0.1, 0.9), (0.45, 0.55)],
            marker: Marker::Square,
            colour: Some(1),
            faint: false,
        };
        let f = Figure {
            title: "t".into(),
            x_label: "x".into(),
            panels: vec![Panel {
                y_label: "y".into(),
                curves: vec![curve],
                diagonal: true,
                ..Panel::default()
            }],
            columns: 1,
            x_log: false,
        };
        let (w, h) = (400, 400);
        let rgb = render_rgb(&f, w, h).unwrap();
        let red = |x: usize, y: usize| {
            let p = &rgb[3 * (y * w as usize + x)..][..3];
            p == [214, 39, 40]
        };
        // Rows holding the curve's colour: the first point's bar spans 0.1–0.9 in y,
        // far more rows than a marker (11 pixels) alone.
        let rows = (0..h as usize)
            .filter(|&y| (0..w as usize).any(|x| red(x, y)))
            .count();
        assert!(rows > 150, "{rows} rows of the curve's colour");
        // The diagonal adds a grey line (antialiased: count grey levels).
        let greys = |rgb: &[u8]| {
            rgb.chunks_exact(3)
                .filter(|p| p[0] == p[1] && p[1] == p[2] && (100..=215).contains(&p[0]))
                .count()
        };
        let mut plain = f.clone();
        plain.panels[0].diagonal = false;
        let without = greys(&render_rgb(&plain, w, h).unwrap());
        assert!(
            greys(&rgb) > without + 100,
            "{} against {without}",
            greys(&rgb)
        );
    }
}
