//! The explorer's graphics picture of a large packing: the time to paint it (the PNG
//! painter at the panel's pixel size), to encode it as sixel the way the explorer
//! does (`ui::graphics::sixel`: no dithering, no erase before it) and the way
//! ratatui-image does by default (error diffusion, an erase before it), and the size of
//! each sequence — the bytes the terminal must read and parse before the frame that
//! carries a new picture is done; and the half-block view's picture of the same panel
//! (two pixels per cell) and its cells.
//!
//! `cargo bench --bench picture [-- N]` (default N = 5 000; the deposited packing of
//! the biaxial scene, not compacted: painting and encoding depend on the grains drawn,
//! not on their contacts). One thread; median of 5 repeats of each.

use grains::draw::ColourMode;
use grains::scene::Scene;
use grains::sim::Simulation;
use grains::ui::graphics::{panel_picture, sixel};
use grains::ui::packing::PackingWidget;
use ratatui::layout::{Rect, Size};
use ratatui_image::picker::{Picker, ProtocolType};
use ratatui_image::protocol::Protocol;
use ratatui_image::{FontSize, Resize};
use std::time::Instant;

fn median_ms(mut f: impl FnMut()) -> f64 {
    let mut t: Vec<f64> = (0..5)
        .map(|_| {
            let s = Instant::now();
            f();
            s.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[2]
}

fn length(p: &Protocol) -> usize {
    match p {
        Protocol::Sixel(s) => s.data.len(),
        _ => 0,
    }
}

fn main() {
    let n = std::env::args()
        .skip(1)
        .find_map(|a| a.parse::<usize>().ok())
        .unwrap_or(5000);
    let mut scene = Scene::builtin("biaxial").expect("the built-in biaxial scene");
    scene.n = n;
    let sim = Simulation::new(&scene).expect("the scene's packing");
    let snapshot = sim.snapshot();
    let widget = PackingWidget {
        snapshot: &snapshot,
        overlay: None,
        colour: ColourMode::Family,
        highlight: None,
    };
    // The packing panel of a 150 × 48 terminal with 7 × 15-pixel cells (xterm, a
    // 10-point monospace font): 98 × 45 cells.
    let area = Rect::new(0, 0, 98, 45);
    let font = FontSize {
        width: 7,
        height: 15,
    };
    let img = panel_picture(&widget, area, font).expect("a panel large enough");
    let paint = median_ms(|| {
        std::hint::black_box(panel_picture(&widget, area, font));
    });
    let ours = sixel(&img, font, area).expect("a sixel picture");
    let ours_ms = median_ms(|| {
        std::hint::black_box(sixel(&img, font, area));
    });
    let mut picker = Picker::halfblocks();
    picker.set_protocol_type(ProtocolType::Sixel);
    let image = || {
        image::DynamicImage::ImageRgba8(
            image::RgbaImage::from_raw(img.width, img.height, img.data.clone()).unwrap(),
        )
    };
    let theirs = picker
        .new_protocol(
            image(),
            Size::new(area.width, area.height),
            Resize::Fit(None),
        )
        .expect("ratatui-image's sixel picture");
    let theirs_ms = median_ms(|| {
        std::hint::black_box(
            picker
                .new_protocol(
                    image(),
                    Size::new(area.width, area.height),
                    Resize::Fit(None),
                )
                .ok(),
        );
    });
    // The half-block view of the same panel: a picture of 98 × 90 pixels, two per cell.
    let half = median_ms(|| {
        std::hint::black_box(widget.half_block_picture(area));
    });
    let cells = median_ms(|| {
        let mut buf = ratatui::buffer::Buffer::empty(area);
        ratatui::widgets::Widget::render(widget, area, &mut buf);
        std::hint::black_box(buf);
    });
    println!(
        "half blocks: picture {} × {} px {half:8.1} ms, into the cells {cells:8.1} ms",
        area.width,
        2 * area.height
    );
    println!(
        "picture of {n} disks, {} × {} px ({} × {} cells of {} × {} px)",
        img.width, img.height, area.width, area.height, font.width, font.height
    );
    println!("paint (tiny-skia)                        {paint:8.1} ms");
    println!(
        "sixel, explorer (no dithering, no erase) {ours_ms:8.1} ms {:10} bytes",
        length(&ours)
    );
    println!(
        "sixel, ratatui-image default            {theirs_ms:8.1} ms {:10} bytes",
        length(&theirs)
    );
}
