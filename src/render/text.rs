//! Text for pictures: DejaVu Sans (embedded, licence in `assets/fonts/`) rasterised by
//! fontdue and blended into tiny-skia's premultiplied pixmap.
//!
//! tiny-skia draws no text, so glyph coverage masks are composited here with the
//! "source over" rule in premultiplied space, which is exact for any background
//! alpha. One line at a time, left to right, with the font's kerning; no shaping,
//! bidirectional text or line breaking (the layout in `render` wraps between caption
//! items). Pen positions are rounded to whole pixels, which is invisible at the sizes
//! used (≥ 11 px).

use crate::draw::Rgba;
use std::sync::OnceLock;
use tiny_skia::{Pixmap, PremultipliedColorU8};

/// The embedded font file (DejaVu Sans 2.37, Bitstream Vera / Arev licence).
pub const FONT_BYTES: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// The parsed embedded font, parsed once per process.
pub fn font() -> &'static fontdue::Font {
    static FONT: OnceLock<fontdue::Font> = OnceLock::new();
    FONT.get_or_init(|| {
        // The bytes are compiled in and a unit test parses them: this cannot fail at
        // run time unless the build itself is broken.
        fontdue::Font::from_bytes(FONT_BYTES, fontdue::FontSettings::default())
            .expect("the embedded DejaVu Sans font parses")
    })
}

/// Vertical metrics of a line of text at `px` pixels per em: `(ascent, descent,
/// line height)`, descent negative, all in pixels.
pub fn line_metrics(px: f32) -> (f32, f32, f32) {
    match font().horizontal_line_metrics(px) {
        Some(m) => (m.ascent, m.descent, m.new_line_size),
        None => (0.8 * px, -0.2 * px, 1.2 * px),
    }
}

/// Pen advances of the characters of `s` at `px`, kerning included (pixels).
fn advances(s: &str, px: f32) -> impl Iterator<Item = (char, f32)> + '_ {
    let f = font();
    let mut prev: Option<char> = None;
    s.chars().map(move |c| {
        let kern = prev
            .and_then(|p| f.horizontal_kern(p, c, px))
            .unwrap_or(0.0);
        prev = Some(c);
        (c, kern + f.metrics(c, px).advance_width)
    })
}

/// Width of `s` set in one line at `px` pixels per em (pixels).
pub fn text_width(s: &str, px: f32) -> f32 {
    advances(s, px).map(|(_, a)| a).sum()
}

/// Draws `s` with its baseline at pixel row `baseline`, starting at column `x`.
pub fn draw_text(pixmap: &mut Pixmap, s: &str, x: f32, baseline: f32, px: f32, colour: Rgba) {
    let f = font();
    let (w, h) = (pixmap.width() as i64, pixmap.height() as i64);
    let pixels = pixmap.pixels_mut();
    let mut pen = x;
    let mut prev: Option<char> = None;
    for c in s.chars() {
        if let Some(p) = prev {
            pen += f.horizontal_kern(p, c, px).unwrap_or(0.0);
        }
        prev = Some(c);
        let (m, coverage) = f.rasterize(c, px);
        // fontdue's `ymin` is the bitmap's bottom edge above the baseline (y up).
        let left = (pen + m.xmin as f32).round() as i64;
        let top = (baseline - m.ymin as f32 - m.height as f32).round() as i64;
        for row in 0..m.height as i64 {
            let y = top + row;
            if !(0..h).contains(&y) {
                continue;
            }
            for col in 0..m.width as i64 {
                let xx = left + col;
                if !(0..w).contains(&xx) {
                    continue;
                }
                let cov = coverage[(row * m.width as i64 + col) as usize];
                if cov == 0 {
                    continue;
                }
                let i = (y * w + xx) as usize;
                pixels[i] = blend(pixels[i], colour, cov);
            }
        }
        pen += m.advance_width;
    }
}

/// Source-over of a straight-alpha colour with coverage `cov` onto a premultiplied
/// pixel: `dst' = src·α + dst·(1 − α)` with `src` premultiplied by `α = cov·a`.
fn blend(dst: PremultipliedColorU8, c: Rgba, cov: u8) -> PremultipliedColorU8 {
    let a = (cov as f32 / 255.0) * (c.a as f32 / 255.0);
    let k = 1.0 - a;
    let out_a = (255.0 * a + dst.alpha() as f32 * k).round().min(255.0);
    let ch = |s: u8, d: u8| (s as f32 * a + d as f32 * k).round().min(out_a) as u8;
    let (r, g, b) = (
        ch(c.r, dst.red()),
        ch(c.g, dst.green()),
        ch(c.b, dst.blue()),
    );
    // Every channel is at most the alpha by construction, so this always succeeds.
    PremultipliedColorU8::from_rgba(r, g, b, out_a as u8).unwrap_or(dst)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn greek_letters_and_symbols_exist_in_the_font() {
        for c in "φημρ⟨⟩∝≥ₙ₀εσ·≈".chars() {
            assert_ne!(font().lookup_glyph_index(c), 0, "no glyph for {c}");
        }
    }

    #[test]
    fn blending_is_source_over_in_premultiplied_space() {
        let white = PremultipliedColorU8::from_rgba(255, 255, 255, 255).unwrap();
        let black = Rgba::rgb(0, 0, 0);
        assert_eq!(
            blend(white, black, 255),
            PremultipliedColorU8::from_rgba(0, 0, 0, 255).unwrap()
        );
        let half = blend(white, black, 128);
        assert_eq!((half.red(), half.alpha()), (127, 255));
        // Onto a transparent pixel: premultiplied result, channels ≤ alpha.
        let clear = PremultipliedColorU8::TRANSPARENT;
        let p = blend(clear, Rgba::rgb(200, 100, 0), 128);
        assert_eq!(p.alpha(), 128);
        // Demultiplying 8-bit premultiplied values loses up to one level.
        assert!(p.demultiply().red().abs_diff(200) <= 1);
    }

    #[test]
    fn text_has_width_and_ink() {
        assert!(text_width("sin φ = 0.4", 20.0) > 50.0);
        let mut pm = Pixmap::new(200, 40).unwrap();
        pm.fill(tiny_skia::Color::WHITE);
        draw_text(&mut pm, "φ", 10.0, 30.0, 24.0, Rgba::rgb(0, 0, 0));
        let dark = pm.pixels().iter().filter(|p| p.red() < 128).count();
        assert!(dark > 20, "{dark}");
    }
}
