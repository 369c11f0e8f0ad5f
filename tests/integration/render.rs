//! The offscreen picture: colours where particles are, background where they are not,
//! pixel area against the packing fraction, determinism, text, overlays.

use grains::draw::{
    BACKGROUND, CHAIN_POINT, Caption, ColourMode, ForceSegment, MUTED, Overlay, PackingView,
    RATTLER, Rgba, WALL, particle_colour, viridis,
};
use grains::math::{Real, Vec2};
use grains::packing::{DEFAULT_RMIN, default_width, deposit, inscribe, sample_radii};
use grains::render::{RenderError, RenderOptions, SkiaPainter, render_packing, render_rgba, text};
use grains::shape::{ETA0, Family, Shape};

fn bare(mode: ColourMode) -> RenderOptions {
    RenderOptions {
        width_px: 600,
        mode,
        legend: false,
        caption: None,
        ..RenderOptions::default()
    }
}

/// The pixel under a world point.
fn at(p: &SkiaPainter, w: Vec2) -> Rgba {
    let (x, y) = p.camera.to_pixel(w);
    p.pixel(x.floor() as u32, y.floor() as u32)
}

struct Scene {
    shapes: Vec<Shape>,
    centres: Vec<Vec2>,
    angles: Vec<Real>,
}

impl Scene {
    fn view(&self) -> PackingView<'_> {
        PackingView {
            shapes: &self.shapes,
            centres: &self.centres,
            angles: &self.angles,
            frame_min: Vec2::zeros(),
            frame_max: Vec2::new(12.0, 6.0),
        }
    }
}

/// Three particles of different families well apart in a 12 × 6 frame.
fn three() -> Scene {
    Scene {
        shapes: vec![
            Shape::new(Family::Disk, 0.0, 1.0).unwrap(),
            Shape::new(Family::Trimer, 0.3, 1.2).unwrap(),
            Shape::new(Family::ElongatedHexagon, ETA0, 1.0).unwrap(),
        ],
        centres: vec![
            Vec2::new(2.0, 2.0),
            Vec2::new(6.0, 3.0),
            Vec2::new(10.0, 2.0),
        ],
        angles: vec![0.0, 0.4, 1.0],
    }
}

#[test]
fn particle_centres_have_the_particle_colour_and_gaps_the_background() {
    let s = three();
    let view = s.view();
    let ov = Overlay::default();
    let p = render_packing(&view, &ov, &bare(ColourMode::Family)).unwrap();
    for i in 0..3 {
        let want = particle_colour(&view, &ov, ColourMode::Family, i, 0.0);
        assert_eq!(at(&p, s.centres[i]), want, "particle {i}");
    }
    for far in [
        Vec2::new(6.0, 5.8),
        Vec2::new(0.2, 5.5),
        Vec2::new(11.8, 0.2),
    ] {
        assert_eq!(at(&p, far), BACKGROUND, "{far:?}");
    }
    // The walls lie just outside the frame, in the wall colour.
    assert_eq!(at(&p, Vec2::new(6.0, -0.03)), WALL);
    assert_eq!(at(&p, Vec2::new(12.03, 3.0)), WALL);
}

#[test]
fn pixel_area_inside_the_frame_matches_the_packing_fraction() {
    let radii = sample_radii(300, DEFAULT_RMIN, 3).unwrap();
    let reference = deposit(&radii, default_width(&radii)).unwrap();
    for (family, eta) in [
        (Family::Disk, 0.0),
        (Family::Trimer, 0.3),
        (Family::RoundedRectangle, 0.5),
        (Family::TruncatedTriangle, ETA0),
        (Family::ElongatedHexagon, 0.4),
    ] {
        let packing = inscribe(&reference, family, eta, 3).unwrap();
        let view = PackingView {
            shapes: &packing.shapes,
            centres: &packing.centres,
            angles: &packing.angles,
            frame_min: Vec2::zeros(),
            frame_max: Vec2::new(packing.width, packing.height),
        };
        // Every particle flagged a rattler: one uniform, high-contrast fill colour, so
        // a pixel is "particle" when its blue channel is below half-way between the
        // fill's (0) and the background's (247): anti-aliased edge pixels then count
        // in proportion to their coverage on average.
        let flags = vec![true; packing.shapes.len()];
        let ov = Overlay {
            rattlers: Some(&flags),
            ..Overlay::default()
        };
        let opts = RenderOptions {
            width_px: 1200,
            edges: false,
            ..bare(ColourMode::Rattlers)
        };
        let p = render_packing(&view, &ov, &opts).unwrap();
        let img = p.to_rgba();
        let cam = p.camera;
        let (mut inside, mut ink) = (0usize, 0usize);
        for y in 0..img.height {
            for x in 0..img.width {
                let wx = cam.origin.x + (x as Real + 0.5) / cam.scale;
                let wy = cam.origin.y
                    + (cam.top as Real + cam.height as Real - (y as Real + 0.5)) / cam.scale;
                if wx <= 0.0 || wy <= 0.0 || wx >= packing.width || wy >= packing.height {
                    continue;
                }
                inside += 1;
                let c = img.pixel(x, y);
                if (c.b as u32) < (BACKGROUND.b as u32 + RATTLER.b as u32) / 2 {
                    ink += 1;
                }
            }
        }
        let measured = ink as Real / inside as Real;
        let rho = packing.packing_fraction();
        assert!(
            (measured / rho - 1.0).abs() < 0.01,
            "{family:?}: pixels {measured:.4}, packing fraction {rho:.4}"
        );
    }
}

#[test]
fn the_same_state_renders_to_identical_bytes() {
    let s = three();
    let view = s.view();
    let counts = [0, 3, 7];
    let ov = Overlay {
        contacts: Some(&counts),
        ..Overlay::default()
    };
    let opts = RenderOptions {
        mode: ColourMode::Contacts,
        caption: Some(Caption {
            family: Some(Family::Trimer),
            eta: Some(0.3),
            sin_phi: Some(0.4),
            ..Caption::default()
        }),
        ..RenderOptions::default()
    };
    let a = render_rgba(&view, &ov, &opts).unwrap();
    let b = render_rgba(&view, &ov, &opts).unwrap();
    assert_eq!(a, b);
    assert_eq!(a.data.len(), 4 * (a.width * a.height) as usize);
}

#[test]
fn a_caption_puts_ink_above_the_packing_and_a_legend_below() {
    let s = three();
    let view = s.view();
    let ov = Overlay::default();
    let none = render_packing(&view, &ov, &bare(ColourMode::Family)).unwrap();
    assert_eq!(none.camera.top, 0);
    let opts = RenderOptions {
        caption: Some(Caption {
            family: Some(Family::Disk),
            rho: Some(0.84),
            z: Some(4.0),
            ..Caption::default()
        }),
        legend: true,
        ..bare(ColourMode::Family)
    };
    let p = render_packing(&view, &ov, &opts).unwrap();
    let img = p.to_rgba();
    let band_top = p.camera.top;
    let band_bottom = p.camera.top + p.camera.height;
    assert!(band_top > 10, "caption band of {band_top} rows");
    assert!(img.height > band_bottom + 10, "no legend band");
    let ink_rows = |rows: std::ops::Range<u32>| {
        rows.filter(|&y| (0..img.width).any(|x| img.pixel(x, y) != BACKGROUND))
            .count()
    };
    assert!(ink_rows(0..band_top) >= 8, "no text in the caption band");
    assert!(
        ink_rows(band_bottom..img.height) >= 8,
        "no text in the legend band"
    );
    // The packing area itself is where it was without bands: same pixels, shifted.
    assert_eq!(
        at(&p, s.centres[0]),
        particle_colour(&view, &ov, ColourMode::Family, 0, 0.0)
    );
}

#[test]
fn greek_letters_of_captions_have_glyphs() {
    for c in ['φ', 'η', 'μ', 'ρ', '⟨', '⟩', 'ₙ', '∝', '≥', '₀'] {
        assert_ne!(text::font().lookup_glyph_index(c), 0, "no glyph for {c}");
    }
}

#[test]
fn every_character_of_every_legend_and_caption_has_a_glyph() {
    let s = three();
    let view = s.view();
    let p = [1.0, 2.0, 3.0];
    let r = [true, false, false];
    let c = [1, 2, 3];
    let f = [ForceSegment {
        a: s.centres[0],
        b: s.centres[1],
        normal_force: 1.0,
        side_to_side: true,
    }];
    let ov = Overlay {
        pressure: Some(&p),
        rattlers: Some(&r),
        contacts: Some(&c),
        contacts_label: None,
        forces: Some(&f),
        highlight: None,
    };
    let mut texts = Vec::new();
    for mode in ColourMode::ALL {
        let style = grains::draw::Style {
            mode,
            ..Default::default()
        };
        let lg = grains::draw::legend(&view, &ov, &style);
        texts.push(lg.title.clone());
        for it in lg.items {
            match it {
                grains::draw::LegendItem::Swatch { label, .. }
                | grains::draw::LegendItem::Line { label, .. } => texts.push(label),
                grains::draw::LegendItem::ColourBar { ticks, .. } => {
                    texts.extend(ticks.into_iter().map(|t| t.1))
                }
            }
        }
    }
    let cap = Caption {
        family: Some(Family::TruncatedTriangle),
        eta: Some(ETA0),
        particles: Some(3),
        method: Some("CD".into()),
        phase: Some("shear".into()),
        strain: Some(0.1),
        sin_phi: Some(0.3),
        rho: Some(0.8),
        z: Some(3.9),
        note: None,
    };
    texts.extend(cap.items());
    for t in texts {
        for ch in t.chars().filter(|c| !c.is_whitespace()) {
            assert_ne!(text::font().lookup_glyph_index(ch), 0, "'{ch}' in '{t}'");
        }
    }
}

#[test]
fn pressure_and_rattler_modes_colour_particles_from_the_overlay() {
    let s = three();
    let view = s.view();
    let p = [0.0, 1.0, 2.0]; // mean 1
    let r = [false, true, false];
    let ov = Overlay {
        pressure: Some(&p),
        rattlers: Some(&r),
        ..Overlay::default()
    };
    let pic = render_packing(&view, &ov, &bare(ColourMode::Pressure)).unwrap();
    assert_eq!(at(&pic, s.centres[0]), viridis(0.0));
    assert_eq!(at(&pic, s.centres[1]), viridis(0.5));
    assert_eq!(at(&pic, s.centres[2]), viridis(1.0));
    let pic = render_packing(&view, &ov, &bare(ColourMode::Rattlers)).unwrap();
    assert_eq!(at(&pic, s.centres[0]), MUTED);
    assert_eq!(at(&pic, s.centres[1]), RATTLER);
}

#[test]
fn force_chains_draw_strong_segments_only() {
    let s = three();
    let view = s.view();
    let seg = |i: usize, j: usize, f: Real| ForceSegment {
        a: s.centres[i],
        b: s.centres[j],
        normal_force: f,
        side_to_side: false,
    };
    // Mean 1: 1.8 is drawn, 0.2 is below half the mean and is not.
    let forces = [seg(0, 1, 1.8), seg(1, 2, 0.2)];
    let ov = Overlay {
        forces: Some(&forces),
        ..Overlay::default()
    };
    let pic = render_packing(&view, &ov, &bare(ColourMode::ForceChains)).unwrap();
    let mid = |i: usize, j: usize| (s.centres[i] + s.centres[j]) * 0.5;
    assert_eq!(at(&pic, mid(0, 1)), CHAIN_POINT);
    assert_ne!(at(&pic, mid(1, 2)), CHAIN_POINT);
    // The particles under the chains are muted.
    assert_eq!(at(&pic, s.centres[2]), MUTED);
}

#[test]
fn a_mode_without_its_data_is_an_error_and_fixed_sizes_are_exact() {
    let s = three();
    let view = s.view();
    let err = render_packing(&view, &Overlay::default(), &bare(ColourMode::Pressure));
    assert!(matches!(err, Err(RenderError::Overlay(_))));
    // A terminal of 80 columns × 24 rows shows 80 × 48 half-block pixels.
    let opts = RenderOptions {
        width_px: 80,
        height_px: Some(48),
        ..bare(ColourMode::Family)
    };
    let img = render_rgba(&view, &Overlay::default(), &opts).unwrap();
    assert_eq!(
        (img.width, img.height, img.data.len()),
        (80, 48, 80 * 48 * 4)
    );
    assert_eq!(img.pixel(0, 0), BACKGROUND);
    // A legend does not fit in 48 rows at the minimum font size.
    let tight = RenderOptions {
        legend: true,
        ..opts
    };
    assert!(matches!(
        render_rgba(&view, &Overlay::default(), &tight),
        Err(RenderError::NoRoom { .. })
    ));
}

#[test]
fn draw_knows_nothing_of_pixels_or_fonts() {
    // The layering rule: `draw` decides what is drawn, `render` rasterises it.
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src/draw");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "rs"))
        .collect();
    files.sort();
    assert!(files.iter().any(|p| p.ends_with("mod.rs")));
    for file in &files {
        let src = std::fs::read_to_string(file).unwrap();
        for forbidden in ["tiny_skia", "fontdue", "Pixmap"] {
            assert!(
                !src.contains(forbidden),
                "{} mentions {forbidden}",
                file.display()
            );
        }
    }
}
