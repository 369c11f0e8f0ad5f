//! The explorer's view of a real mechanical state: the colour modes in the half-block
//! picture, the inspector (keys, clicks, its panel against the state's contacts), the
//! gauges' sparklines, the chart, and the status line at 80 columns. The states come
//! from a real simulation (a short compaction of trimers), so the contacts and forces
//! shown are the physics', and every check compares the screen with the state.

use grains::app::inspect::{Neighbour, contact_segments, grain_facts, reading_order};
use grains::app::{self, Latest, Message, Model, WorkerSettings};
use grains::draw::ColourMode;
use grains::render::overlay::StateOverlay;
use grains::render::{RenderOptions, render_rgba};
use grains::scene::Scene;
use grains::sim::Simulation;
use grains::ui::packing::{PackingWidget, camera};
use grains::ui::view::{areas, fit_words};
use ratatui::Terminal;
use ratatui::backend::TestBackend;
use ratatui::crossterm::event::{
    Event, KeyCode, KeyEvent, KeyModifiers, MouseButton, MouseEvent, MouseEventKind,
};
use ratatui::layout::{Rect, Size};
use ratatui::widgets::Block;

/// A model showing a compacted (part-way) packing of 60 trimers, with its overlay.
fn model_with_state() -> Model {
    let mut scene = Scene::builtin("demo").unwrap();
    scene.n = 60;
    let mut m = Model::new(&scene, &WorkerSettings::default());
    let mut sim = Simulation::new(&scene).unwrap();
    sim.start_compaction();
    for _ in 0..400 {
        sim.step();
    }
    let overlay = app::engine::overlay_of(&mut sim);
    assert!(
        overlay
            .pairs
            .iter()
            .filter(|p| p.normal_force > 0.0)
            .count()
            > 30,
        "a packing with loaded contacts"
    );
    m.latest = Some(Latest {
        snapshot: sim.snapshot(),
        gauges: sim.gauges(),
        ms_per_step: 1.0,
        capped_share: 0.0,
        running: true,
        phase_done: false,
        position: None,
        overlay: Some(overlay),
    });
    m.history.push(&m.latest);
    m
}

fn draw(m: &Model, w: u16, h: u16) -> Terminal<TestBackend> {
    let mut t = Terminal::new(TestBackend::new(w, h)).unwrap();
    t.draw(|f| grains::ui::view(m, f)).unwrap();
    t
}

fn rows(t: &Terminal<TestBackend>) -> Vec<String> {
    let buf = t.backend().buffer();
    buf.content()
        .chunks(buf.area.width as usize)
        .map(|row| row.iter().map(|c| c.symbol()).collect::<String>())
        .collect()
}

fn press(m: &mut Model, c: KeyCode) {
    let ev = Event::Key(KeyEvent::new(c, KeyModifiers::NONE));
    let msg = grains::ui::message_of(&ev).expect("a bound key");
    app::update(m, msg);
}

#[test]
fn the_half_block_picture_is_the_png_painter_s_in_every_colour_mode() {
    let m = model_with_state();
    let l = m.latest.as_ref().unwrap();
    let o = l.overlay.as_ref().unwrap();
    let view = app::snapshot_view(&l.snapshot);
    let (w, h) = (90, 60);
    let mut pictures = Vec::new();
    for mode in ColourMode::ALL {
        let widget = PackingWidget {
            snapshot: &l.snapshot,
            overlay: Some(o),
            colour: mode,
            highlight: None,
        };
        let got = widget.picture(w, h).unwrap();
        let options = RenderOptions {
            width_px: w,
            height_px: Some(h),
            mode,
            caption: None,
            legend: false,
            ..RenderOptions::default()
        };
        let want = render_rgba(&view, &o.overlay(), &options).unwrap();
        assert!(got == want, "{mode:?}: the terminal's picture is the PNG's");
        pictures.push(got);
    }
    // The modes do differ (force chains are drawn, pressures coloured).
    for (a, b) in pictures.iter().zip(pictures.iter().skip(1)) {
        assert!(a != b, "two colour modes drew the same picture");
    }
    // Without an overlay every mode falls back to the family colours.
    let bare = PackingWidget {
        snapshot: &l.snapshot,
        overlay: None,
        colour: ColourMode::ForceChains,
        highlight: None,
    };
    assert!(bare.picture(w, h).unwrap() == pictures[0]);
}

#[test]
fn v_cycles_the_colour_modes_and_the_title_says_which() {
    let mut m = model_with_state();
    let mut seen = vec![m.colour];
    for _ in 0..5 {
        press(&mut m, KeyCode::Char('v'));
        seen.push(m.colour);
    }
    assert_eq!(&seen[..5], &ColourMode::ALL[..]);
    assert_eq!(seen[5], ColourMode::Family, "it wraps");
    while m.colour != ColourMode::ForceChains {
        press(&mut m, KeyCode::Char('v'));
    }
    let screen = rows(&draw(&m, 120, 40)).join("\n");
    assert!(screen.contains("force chains"), "{screen}");
}

#[test]
fn the_inspector_lists_the_selected_grain_s_contacts_and_forces() {
    let mut m = model_with_state();
    let l = m.latest.as_ref().unwrap();
    let o: &StateOverlay = l.overlay.as_ref().unwrap();
    // The most loaded grain: the one with the most force-bearing contacts.
    let n = l.snapshot.shapes.len();
    let count = |i: usize| {
        o.pairs
            .iter()
            .filter(|p| (p.a as usize == i || p.b as usize == i) && p.normal_force > 0.0)
            .count()
    };
    let i = (0..n).max_by_key(|&i| count(i)).unwrap();
    let facts = grain_facts(l, i).unwrap();
    // Every pair touching i, and only those, with its forces.
    let touching: Vec<_> = o
        .pairs
        .iter()
        .filter(|p| p.a as usize == i || p.b as usize == i)
        .collect();
    assert_eq!(facts.contacts.len(), touching.len());
    for c in &facts.contacts {
        let p = touching
            .iter()
            .find(|p| match c.other {
                Neighbour::Grain(j) => {
                    (p.a as usize == j && p.b as usize == i)
                        || (p.a as usize == i && p.b as usize == j)
                }
                Neighbour::Wall(s) => p.a as usize == i && p.b == s.id(),
            })
            .expect("each contact is a pair of the state");
        assert_eq!(c.normal_force, p.normal_force);
        assert_eq!(c.tangential_force, p.tangential_force);
        assert_eq!(c.mobilization, None, "a frictionless compaction");
    }
    assert!(
        facts
            .contacts
            .windows(2)
            .all(|w| w[0].normal_force >= w[1].normal_force),
        "strongest first"
    );
    assert_eq!(facts.rattler, Some(o.rattlers[i]));
    // The panel shows them: each neighbour and its f_n / ⟨f⟩ as printed.
    m.selected = Some(i);
    let screen = rows(&draw(&m, 120, 40)).join("\n");
    assert!(screen.contains(&format!("grain {i}")), "{screen}");
    assert!(screen.contains("inspector"), "{screen}");
    let positive: Vec<f64> = o
        .pairs
        .iter()
        .map(|p| p.normal_force)
        .filter(|&f| f > 0.0)
        .collect();
    let mean = positive.iter().sum::<f64>() / positive.len() as f64;
    for c in facts.contacts.iter().take(10) {
        let who = match c.other {
            Neighbour::Grain(j) => format!("#{j}"),
            Neighbour::Wall(s) => format!("{} wall", s.name()),
        };
        let row = format!("{who:<9} ");
        let line = screen
            .lines()
            .find(|line| line.contains(&row))
            .unwrap_or_else(|| panic!("no row for {who} in\n{screen}"));
        assert!(
            line.contains(&format!("{:.2}", c.normal_force / mean)),
            "{who}: {line}"
        );
    }
    // The picture picks the grain out: the highlight changes its pixels.
    let segs = contact_segments(l, i);
    assert_eq!(segs.len(), touching.len());
    let plain = PackingWidget {
        snapshot: &l.snapshot,
        overlay: l.overlay.as_ref(),
        colour: ColourMode::Family,
        highlight: None,
    };
    let picked = PackingWidget {
        highlight: Some((i, &segs)),
        ..plain
    };
    assert!(plain.picture(200, 200) != picked.picture(200, 200));
}

#[test]
fn keys_walk_the_grains_in_reading_order_and_esc_clears() {
    let mut m = model_with_state();
    let order = reading_order(&m.latest.as_ref().unwrap().snapshot);
    assert_eq!(order.len(), 60);
    press(&mut m, KeyCode::Char('n'));
    assert_eq!(m.selected, Some(order[0]));
    press(&mut m, KeyCode::Char('n'));
    assert_eq!(m.selected, Some(order[1]));
    press(&mut m, KeyCode::Char('N'));
    press(&mut m, KeyCode::Char('N'));
    assert_eq!(m.selected, Some(order[59]), "it wraps backwards");
    // Esc closes the help first, then clears the selection.
    m.help = true;
    press(&mut m, KeyCode::Esc);
    assert!(!m.help && m.selected.is_some());
    press(&mut m, KeyCode::Esc);
    assert_eq!(m.selected, None);
    assert!(m.status.as_ref().unwrap().text.contains("cleared"));
}

#[test]
fn a_click_selects_the_grain_under_it_and_a_click_elsewhere_does_nothing() {
    let mut m = model_with_state();
    let screen = Size::new(120, 40);
    let inner = Block::bordered().inner(areas(&m, Rect::new(0, 0, 120, 40)).packing);
    let l = m.latest.as_ref().unwrap();
    let cam = camera(&l.snapshot, inner);
    let click = |col: u16, row: u16| {
        Event::Mouse(MouseEvent {
            kind: MouseEventKind::Down(MouseButton::Left),
            column: col,
            row,
            modifiers: KeyModifiers::NONE,
        })
    };
    // The cell over each of a few grains' centres selects that grain.
    let mut checked = 0;
    for i in [0usize, 17, 33, 59] {
        let (x, y) = cam.to_pixel(l.snapshot.positions[i]);
        let (col, row) = (inner.x + x as u16, inner.y + (y / 2.0) as u16);
        let msg = grains::ui::click_message(&click(col, row), &m, screen).unwrap();
        let mut m2 = m.clone();
        app::update(&mut m2, msg);
        // The cell's middle may fall on a neighbour when the centre is near a cell
        // edge; it is then a grain within one cell of the one aimed at.
        let got = m2.selected.expect("a grain under its centre");
        let d = (l.snapshot.positions[got] - l.snapshot.positions[i]).norm();
        assert!(
            got == i || d < 2.0 / cam.scale * 2.0,
            "aimed at {i}, got {got}"
        );
        checked += usize::from(got == i);
    }
    assert!(checked >= 3, "{checked} of 4 clicks hit their grain");
    // Outside the packing panel (the gauges, the status line): no message.
    for (col, row) in [(110, 3), (5, 38), (0, 0)] {
        assert!(grains::ui::click_message(&click(col, row), &m, screen).is_none());
    }
    // A right click does nothing either.
    let right = Event::Mouse(MouseEvent {
        kind: MouseEventKind::Down(MouseButton::Right),
        column: inner.x + inner.width / 2,
        row: inner.y + inner.height / 2,
        modifiers: KeyModifiers::NONE,
    });
    assert!(grains::ui::click_message(&right, &m, screen).is_none());
    // A click on empty space inside the frame keeps the selection.
    m.selected = Some(5);
    let corner = cam.to_pixel(l.snapshot.frame_min);
    let msg = grains::ui::click_message(
        &click(
            inner.x + corner.0 as u16 + 1,
            inner.y + (corner.1 / 2.0) as u16 - 1,
        ),
        &m,
        screen,
    );
    if let Some(msg) = msg {
        let before = m.selected;
        let hit = matches!(msg, Message::SelectAt(p) if grains::app::inspect::grain_at(&l.snapshot, p).is_some());
        app::update(&mut m, msg);
        if !hit {
            assert_eq!(m.selected, before);
        }
    }
}

#[test]
fn the_selection_follows_the_grain_and_is_cleared_with_a_message_when_it_is_gone() {
    let mut m = model_with_state();
    m.selected = Some(59);
    // A re-inscription keeps the indices: a new state of as many grains keeps it.
    let mut up = m.latest.clone().unwrap();
    app::inspect::follow(&mut m);
    assert_eq!(m.selected, Some(59));
    // A packing of fewer grains clears it, and says so.
    up.snapshot.shapes.truncate(40);
    up.snapshot.positions.truncate(40);
    up.snapshot.angles.truncate(40);
    m.latest = Some(up);
    app::inspect::follow(&mut m);
    assert_eq!(m.selected, None);
    let st = m.status.as_ref().unwrap();
    assert!(
        st.text.contains("selection cleared") && st.text.contains("40"),
        "{}",
        st.text
    );
}

#[test]
fn at_80x24_nothing_wraps_and_the_gauges_have_labels_and_sparklines() {
    let mut m = model_with_state();
    for _ in 0..30 {
        m.history.push(&m.latest);
    }
    m.status = Some(grains::app::Status {
        text: "a long message about what just happened that goes on and on past the edge of any eighty column terminal window".into(),
        level: grains::app::Level::Info,
    });
    let t = draw(&m, 80, 24);
    let r = rows(&t);
    let screen = r.join("\n");
    for label in [
        "sin φ walls",
        "M friction",
        "Z contacts",
        "Zc points",
        "ρ packing",
    ] {
        assert!(screen.contains(label), "{label} in\n{screen}");
    }
    // Sparkline bars beside the gauges that have values (not M without friction,
    // nor I outside shear).
    for row in r[1..8].iter().filter(|row| !row.contains('—')) {
        assert!(row.chars().any(|c| ('▁'..='█').contains(&c)), "{row}");
    }
    // The status rows hold whole items: each ends at an item, not mid-word, and the
    // CD row keeps its accuracy figures.
    let status = &r[21..23];
    assert!(status[0].contains("step"), "{screen}");
    assert!(status[1].contains("it res"), "{screen}");
    for row in status {
        assert!(row.trim_end().chars().count() <= 80);
        assert!(!row.trim_end().ends_with('│'), "{row}");
    }
    // The message is shortened at a word, with "…", before the help hint.
    let msg = &r[23];
    assert!(msg.contains("…") && msg.contains("? help"), "{msg}");
    let text = msg.split('…').next().unwrap();
    let long = "a long message about what just happened that goes on and on past the edge";
    assert!(long.starts_with(text.trim_end()), "cut at a word: {msg}");
    assert_eq!(fit_words("one two three", 9), "one two…");
    assert_eq!(fit_words("short", 9), "short");
}

#[test]
fn md_s_status_line_shows_the_time_step_stiffness_and_overlap() {
    let mut m = model_with_state();
    let l = m.latest.as_mut().unwrap();
    l.snapshot.method = grains::sim::MethodKind::Md;
    l.snapshot.report.max_overlap = 1.21e-3;
    m.method = grains::sim::MethodKind::Md;
    m.knobs = vec![
        (grains::solver::Knob::TimeStep, 0.05),
        (grains::solver::Knob::Stiffness, 1e4),
    ];
    let r = rows(&draw(&m, 80, 24));
    let status = r[22].clone();
    assert!(status.contains("dt/Tc 0.050"), "{status}");
    assert!(status.contains("overlap 1.2e-3"), "{status}");
    assert!(status.contains("steps/frame"), "{status}");
    assert!(!status.contains("it res"), "{status}");
}

#[test]
fn the_graphics_view_hands_the_terminal_the_painter_s_picture_at_the_panel_s_pixel_size() {
    use grains::ui::graphics::{ViewChoice, choose, panel_picture};
    use ratatui_image::FontSize;
    use ratatui_image::picker::ProtocolType;
    let m = model_with_state();
    let l = m.latest.as_ref().unwrap();
    let o = l.overlay.as_ref().unwrap();
    let widget = PackingWidget {
        snapshot: &l.snapshot,
        overlay: Some(o),
        colour: ColourMode::Pressure,
        highlight: None,
    };
    let area = Rect::new(1, 1, 40, 20);
    let font = FontSize {
        width: 8,
        height: 16,
    };
    let got = panel_picture(&widget, area, font).unwrap();
    assert_eq!((got.width, got.height), (320, 320));
    let want = render_rgba(
        &app::snapshot_view(&l.snapshot),
        &o.overlay(),
        &RenderOptions {
            width_px: 320,
            height_px: Some(320),
            mode: ColourMode::Pressure,
            caption: None,
            legend: false,
            ..RenderOptions::default()
        },
    )
    .unwrap();
    assert!(got == want, "pixel for pixel the PNG painter's picture");
    // Without a graphics protocol the half blocks are chosen, and asking for graphics
    // is refused with the reason.
    for none in [None, Some(ProtocolType::Halfblocks)] {
        assert_eq!(choose(ViewChoice::Auto, none), Ok(false));
        assert!(
            choose(ViewChoice::Graphics, none)
                .unwrap_err()
                .contains("no graphics protocol")
        );
    }
    for p in [
        ProtocolType::Kitty,
        ProtocolType::Sixel,
        ProtocolType::Iterm2,
    ] {
        assert_eq!(choose(ViewChoice::Auto, Some(p)), Ok(true));
        assert_eq!(choose(ViewChoice::Halfblocks, Some(p)), Ok(false));
    }
}

/// A kitty older than 0.28 answers the kitty graphics query but draws ratatui-image's
/// Unicode-placement characters as glyphs: it is told apart by its XTVERSION answer.
#[test]
fn a_kitty_without_unicode_placement_is_not_given_pictures() {
    use grains::ui::graphics::{unusable, xtversion};
    use ratatui_image::picker::ProtocolType;
    // The answers of kitty 0.26.5 and xterm 379, then a device-attributes answer.
    let kitty = xtversion(b"\x1bP>|kitty(0.26.5)\x1b\\\x1b[?62;c");
    assert_eq!(kitty.as_deref(), Some("kitty(0.26.5)"));
    assert_eq!(
        xtversion(b"\x1bP>|XTerm(379)\x1b\\\x1b[?63;1c").as_deref(),
        Some("XTerm(379)")
    );
    assert_eq!(xtversion(b"\x1b[?62;c"), None, "no XTVERSION answer");
    let why = unusable(ProtocolType::Kitty, kitty.as_deref()).expect("too old");
    assert!(why.contains("0.26.5") && why.contains("0.28"), "{why}");
    for ok in ["kitty(0.28.0)", "kitty(0.35.2)", "kitty(1.0)"] {
        assert_eq!(unusable(ProtocolType::Kitty, Some(ok)), None, "{ok}");
    }
    // No answer, or another terminal speaking kitty's protocol: trusted.
    assert_eq!(unusable(ProtocolType::Kitty, None), None);
    assert_eq!(unusable(ProtocolType::Kitty, Some("ghostty 1.1")), None);
    assert_eq!(unusable(ProtocolType::Sixel, Some("kitty(0.26.5)")), None);
}

#[test]
fn the_graphics_view_encodes_again_only_when_the_picture_changed() {
    use grains::ui::graphics::Graphics;
    use ratatui_image::picker::{Picker, ProtocolType};
    let mut m = model_with_state();
    m.graphics = true;
    let mut picker = Picker::halfblocks();
    picker.set_protocol_type(ProtocolType::Kitty);
    let mut g = Graphics::with(picker);
    let mut t = Terminal::new(TestBackend::new(100, 30)).unwrap();
    for _ in 0..3 {
        t.draw(|f| grains::ui::view_with(&m, f, Some(&mut g)))
            .unwrap();
    }
    assert_eq!(g.encoded, 1, "an unchanged state is not encoded again");
    m.colour = ColourMode::ForceChains;
    t.draw(|f| grains::ui::view_with(&m, f, Some(&mut g)))
        .unwrap();
    assert_eq!(g.encoded, 2, "new colours are");
    t.backend_mut().resize(120, 36);
    t.draw(|f| grains::ui::view_with(&m, f, Some(&mut g)))
        .unwrap();
    assert_eq!(g.encoded, 3, "a new panel size is");
}

/// The half-block picture painted on the encoder's thread shows exactly what the
/// half-block widget draws in the frame, and is painted again only when it changed.
#[test]
fn half_blocks_painted_aside_match_the_widget_drawn_in_the_frame() {
    use grains::ui::graphics::Graphics;
    let m = model_with_state();
    assert!(!m.graphics);
    let mut inline = Terminal::new(TestBackend::new(100, 30)).unwrap();
    inline.draw(|f| grains::ui::view(&m, f)).unwrap();
    let mut g = Graphics::half_blocks_aside();
    let mut t = Terminal::new(TestBackend::new(100, 30)).unwrap();
    // The first frame draws in the frame and asks for the picture.
    t.draw(|f| grains::ui::view_with(&m, f, Some(&mut g)))
        .unwrap();
    let start = std::time::Instant::now();
    while !g.poll() {
        assert!(start.elapsed().as_secs() < 20, "the encoder never answered");
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    assert_eq!(g.encoded, 1);
    for _ in 0..3 {
        t.draw(|f| grains::ui::view_with(&m, f, Some(&mut g)))
            .unwrap();
        assert_eq!(
            t.backend().buffer(),
            inline.backend().buffer(),
            "the same cells as the widget drawn in the frame"
        );
    }
    assert!(!g.busy(), "an unchanged state is not painted again");
    assert_eq!(g.encoded, 1);
}

#[test]
fn a_sixel_picture_is_written_without_blanking_the_panel_first() {
    // ratatui-image erases the cells under a sixel picture before sending it; the
    // terminal then shows a blank panel until it has parsed the new picture, which
    // flickers at N = 5 000. The panel's picture is opaque, so it goes without.
    use grains::ui::graphics::Graphics;
    use ratatui_image::picker::{Picker, ProtocolType};
    let mut m = model_with_state();
    m.graphics = true;
    let mut picker = Picker::halfblocks();
    picker.set_protocol_type(ProtocolType::Sixel);
    let mut g = Graphics::with(picker);
    let mut t = Terminal::new(TestBackend::new(100, 30)).unwrap();
    t.draw(|f| grains::ui::view_with(&m, f, Some(&mut g)))
        .unwrap();
    assert_eq!(g.encoded, 1);
    let buf = t.backend().buffer();
    let sixels: Vec<&str> = buf
        .content()
        .iter()
        .map(|c| c.symbol())
        .filter(|s| s.contains("\x1bP"))
        .collect();
    assert_eq!(sixels.len(), 1, "one cell carries the picture");
    assert!(
        sixels[0].starts_with("\x1bP") && sixels[0].ends_with("\x1b\\"),
        "the picture is a bare sixel sequence, with nothing before it: {:?}",
        &sixels[0][..40.min(sixels[0].len())]
    );
}

#[test]
fn the_explorer_s_graphics_encode_aside_and_show_the_last_picture_meanwhile() {
    use grains::ui::graphics::Graphics;
    use ratatui_image::picker::{Picker, ProtocolType};
    let mut m = model_with_state();
    m.graphics = true;
    let mut picker = Picker::halfblocks();
    picker.set_protocol_type(ProtocolType::Kitty);
    let mut g = Graphics::encoding_aside(picker);
    let mut t = Terminal::new(TestBackend::new(100, 30)).unwrap();
    let wait = |g: &mut Graphics| {
        let start = std::time::Instant::now();
        while !g.poll() {
            assert!(start.elapsed().as_secs() < 20, "the encoder never answered");
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
    };
    t.draw(|f| grains::ui::view_with(&m, f, Some(&mut g)))
        .unwrap();
    // Nothing encoded yet: the frame did not wait, and asked for the picture.
    assert_eq!(g.encoded, 0);
    assert!(g.busy());
    wait(&mut g);
    assert_eq!(g.encoded, 1);
    assert!(g.picture_ms.is_some_and(|ms| ms > 0.0));
    for _ in 0..3 {
        t.draw(|f| grains::ui::view_with(&m, f, Some(&mut g)))
            .unwrap();
        assert!(!g.busy(), "an unchanged state is not encoded again");
    }
    m.colour = ColourMode::ForceChains;
    t.draw(|f| grains::ui::view_with(&m, f, Some(&mut g)))
        .unwrap();
    assert!(g.busy(), "new colours are");
    wait(&mut g);
    assert_eq!(g.encoded, 2);
}

#[test]
fn with_a_polygon_scene_the_family_keys_reach_it_and_the_eta_keys_say_it_has_no_eta() {
    use grains::shape::Family;
    let scene = Scene::builtin("pentagons").unwrap();
    let mut m = Model::new(&scene, &WorkerSettings::default());
    assert_eq!(m.family, Family::Polygon);
    press(&mut m, KeyCode::Up);
    let st = m.status.as_ref().unwrap();
    assert!(st.text.contains("no η"), "{}", st.text);
    let mut seen = Vec::new();
    for _ in 0..6 {
        press(&mut m, KeyCode::Char('f'));
        seen.push(m.family);
    }
    let mut want = Family::ALL.to_vec();
    want.push(Family::Polygon);
    assert_eq!(seen, want, "the η-set, then the scene's polygon");
    press(&mut m, KeyCode::Char('F'));
    assert_eq!(m.family, Family::ElongatedHexagon);
    // A scene without a polygon never reaches one.
    let mut m = Model::new(&Scene::builtin("demo").unwrap(), &WorkerSettings::default());
    for _ in 0..10 {
        press(&mut m, KeyCode::Char('f'));
        assert_ne!(m.family, Family::Polygon);
    }
}

#[test]
fn the_chart_draws_the_walls_curve_beside_the_contacts_and_shades_the_star_window() {
    use ratatui::style::Color;
    let mut m = model_with_state();
    let curve = |f: fn(f64) -> f64| {
        (0..=60)
            .map(|k| k as f64 * 0.005)
            .map(|q| (q, f(q)))
            .collect()
    };
    m.chart = curve(|q| 0.4 * (1.0 - (-q / 0.03).exp()));
    m.chart_walls = curve(|q| 0.4 * (1.0 - (-q / 0.03).exp()) + 0.05 * (q * 400.0).sin());
    let colours = |m: &Model| {
        let t = draw(m, 120, 40);
        let buf = t.backend().buffer().clone();
        let chart = areas(m, Rect::new(0, 0, 120, 40)).chart;
        let mut fg = std::collections::HashSet::new();
        for y in chart.y + 1..chart.y + chart.height - 1 {
            for x in chart.x + 1..chart.x + chart.width - 1 {
                fg.insert(format!("{:?}", buf[(x, y)].fg));
            }
        }
        (fg, rows(&t).join("\n"))
    };
    let (before, screen) = colours(&m);
    assert!(screen.contains("contacts, walls"), "{screen}");
    let has = |set: &std::collections::HashSet<String>, c: Color| set.contains(&format!("{c:?}"));
    assert!(has(&before, Color::Rgb(230, 159, 0)), "the contacts' curve");
    assert!(has(&before, grains::ui::view::WALLS), "the walls' curve");
    let shade = Color::Rgb(60, 60, 70);
    assert!(
        !has(&before, shade),
        "no window before the strain reaches it"
    );
    m.star_window = Some(0.2);
    let (after, _) = colours(&m);
    assert!(has(&after, shade), "the sin φ* window shaded");
}

#[test]
fn the_highlight_colour_is_none_of_the_picture_s_other_colours() {
    use grains::draw::{
        CHAIN_POINT, CHAIN_SIDE, CONTACT_COLOURS, HIGHLIGHT, RATTLER, family_colour, viridis,
    };
    // A highlight the colour of a family vanishes among its grains (as sky blue did
    // among disks): every colour the painter uses is far from it.
    let far = |c: grains::draw::Rgba| {
        let d = |a: u8, b: u8| (a as i32 - b as i32).pow(2);
        d(c.r, HIGHLIGHT.r) + d(c.g, HIGHLIGHT.g) + d(c.b, HIGHLIGHT.b) > 80 * 80
    };
    for f in grains::shape::Family::cycle(true) {
        assert!(far(family_colour(f)), "{f:?}");
    }
    for c in CONTACT_COLOURS
        .iter()
        .chain([CHAIN_POINT, CHAIN_SIDE, RATTLER].iter())
    {
        assert!(far(*c), "{c:?}");
    }
    for k in 0..=20 {
        assert!(far(viridis(k as f64 / 20.0)), "viridis {k}");
    }
}
