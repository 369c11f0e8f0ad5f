//! The screen as a pure function of the model: the packing drawn large, the gauges
//! (sin φ, M, Z, Zc, ρ, I), the sin φ–strain chart, the status line (live: phase,
//! method, step, cost and the accuracy knobs; replay: frame, step, strain, playback
//! speed and state), the message line, and the help overlay listing the key map of the
//! mode. A replay draws with the same panels as the live explorer; only the status line
//! and a few words differ. Nothing here changes the model.

use super::graphics::{DrawKey, Graphics};
use super::keys::{REPLAY_LIVE_KEYS, keymap};
use super::packing::PackingWidget;
use super::panels::{gauges_panel, inspector_panel};
use crate::app::inspect::colour_text;
use crate::app::{Level, Mode, Model, Origin, Replay, fps_text};
use crate::draw::ColourMode;
use crate::shape::Family;
use crate::sim::MethodKind;
use crate::solver::Knob;
use ratatui::Frame;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Modifier, Style};
use ratatui::symbols::Marker;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Axis, Block, Chart, Clear, Dataset, GraphType, Paragraph, Wrap};

/// The smallest terminal the explorer draws in (columns, rows).
pub const MIN_SIZE: (u16, u16) = (60, 20);

const ACCENT: Color = Color::Rgb(230, 159, 0);
/// The walls' sin φ in the chart (Okabe–Ito sky blue): beside the accent, and legible on
/// dark and on light backgrounds alike (a light grey vanishes on xterm's white).
pub const WALLS: Color = Color::Rgb(86, 180, 233);
// Dimmed rather than grey, so that it reads on light and dark terminals alike.
const DIM: Style = Style::new().add_modifier(Modifier::DIM);

/// Draws the whole screen.
pub fn view(m: &Model, f: &mut Frame) {
    view_with(m, f, None);
}

/// Draws the whole screen, the packing with the terminal's graphics when the model
/// asks for them and `graphics` has them.
pub fn view_with(m: &Model, f: &mut Frame, graphics: Option<&mut Graphics>) {
    let area = f.area();
    if area.width < MIN_SIZE.0 || area.height < MIN_SIZE.1 {
        too_small(m, f, area);
        return;
    }
    // Two rows of status (they wrap on a narrow terminal), one of message; a replay's
    // message gets two (a branch command is long).
    let (status_rows, message_rows) = match m.mode() {
        Mode::Live => (2, 1),
        Mode::Replay => (2, 2),
    };
    let [_, status, message] = Layout::vertical([
        Constraint::Min(8),
        Constraint::Length(status_rows),
        Constraint::Length(message_rows),
    ])
    .areas(area);
    let a = areas(m, area);
    packing_panel(m, f, a.packing, graphics);
    gauges_panel(m, f, a.gauges);
    if let Some(i) = m.selected {
        inspector_panel(m, i, f, a.chart);
    } else if m.eta_map.visible {
        eta_map_panel(m, f, a.chart);
    } else {
        chart_panel(m, f, a.chart);
    }
    match &m.replay {
        Some(r) => replay_status_line(m, r, f, status),
        None => status_line(m, f, status),
    }
    message_line(m, f, message);
    if m.help {
        help_overlay(m.mode(), f, area);
    }
}

/// Where the panels go on a screen of `area` (the same for every frame of a mode).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Areas {
    /// The packing panel, its border included.
    pub packing: Rect,
    /// The gauges.
    pub gauges: Rect,
    /// The chart, the η map or the inspector.
    pub chart: Rect,
}

/// The panels' places (the event loop maps mouse clicks with it).
pub fn areas(m: &Model, area: Rect) -> Areas {
    let (status_rows, message_rows) = match m.mode() {
        Mode::Live => (2, 1),
        Mode::Replay => (2, 2),
    };
    let [main, _, _] = Layout::vertical([
        Constraint::Min(8),
        Constraint::Length(status_rows),
        Constraint::Length(message_rows),
    ])
    .areas(area);
    let side = (area.width * 38 / 100).clamp(32, 56);
    let [packing, right] =
        Layout::horizontal([Constraint::Min(20), Constraint::Length(side)]).areas(main);
    let [gauges, chart] =
        Layout::vertical([Constraint::Length(9), Constraint::Min(5)]).areas(right);
    Areas {
        packing,
        gauges,
        chart,
    }
}

/// The world point under a click at (`col`, `row`), if it falls on the packing
/// panel's picture.
pub fn click_to_world(m: &Model, screen: Rect, col: u16, row: u16) -> Option<crate::math::Vec2> {
    if screen.width < MIN_SIZE.0 || screen.height < MIN_SIZE.1 {
        return None;
    }
    let l = m.latest.as_ref()?;
    let inner = Block::bordered().inner(areas(m, screen).packing);
    super::packing::cell_to_world(&l.snapshot, inner, col, row)
}

fn too_small(m: &Model, f: &mut Frame, area: Rect) {
    let command = match m.mode() {
        Mode::Live => "grains explore",
        Mode::Replay => "grains replay",
    };
    let text = vec![
        Line::from(format!("{command}: this terminal is too small")),
        Line::from(format!(
            "it is {}×{}; the explorer needs at least {}×{} (columns × rows)",
            area.width, area.height, MIN_SIZE.0, MIN_SIZE.1
        )),
        Line::from("enlarge the window, or press q to quit"),
    ];
    f.render_widget(Paragraph::new(text).wrap(Wrap { trim: true }), area);
}

fn packing_panel(m: &Model, f: &mut Frame, area: Rect, graphics: Option<&mut Graphics>) {
    let family = m
        .latest
        .as_ref()
        .map(|l| l.snapshot.family)
        .unwrap_or(m.family);
    let source = match &m.replay {
        Some(r) => format!("replay of {}", r.dir.display()),
        None => format!("scene {}", m.scene),
    };
    let colours = if m.colour == ColourMode::Family {
        String::new()
    } else {
        format!(" · {}", colour_text(m.colour))
    };
    let name = if family.letter() == family.name() {
        family.name().to_string()
    } else {
        format!("{} ({})", family.name(), family.letter())
    };
    let title = fit_words(
        &format!(
            " {name} · {} · {} particles{colours} · {source} ",
            eta_text(
                family,
                m.latest.as_ref().map(|l| l.snapshot.eta).unwrap_or(m.eta)
            ),
            m.n,
        ),
        area.width.saturating_sub(2) as usize,
    );
    let block = Block::bordered().title(title);
    let inner = block.inner(area);
    f.render_widget(block, area);
    match &m.latest {
        Some(l) => {
            let segments = m
                .selected
                .map(|i| crate::app::inspect::contact_segments(l, i))
                .unwrap_or_default();
            let widget = PackingWidget {
                snapshot: &l.snapshot,
                overlay: l.overlay.as_ref(),
                colour: m.colour,
                highlight: m.selected.map(|i| (i, segments.as_slice())),
            };
            let s = &l.snapshot;
            let key = DrawKey {
                state: (
                    s.step,
                    s.time.to_bits(),
                    s.family as u8,
                    s.eta.to_bits(),
                    s.shapes.len(),
                ),
                view: (
                    ColourMode::ALL
                        .iter()
                        .position(|&c| c == m.colour)
                        .unwrap_or(0),
                    m.selected,
                    inner,
                    l.overlay.is_some(),
                ),
            };
            match graphics {
                Some(g) if m.graphics => g.draw(f, &widget, key, inner),
                Some(g) => g.draw_half_blocks(f, &widget, key, inner),
                None => f.render_widget(widget, inner),
            }
        }
        None => f.render_widget(
            Paragraph::new("preparing the packing (deposit, inscription)…").style(DIM),
            inner,
        ),
    }
}

fn chart_panel(m: &Model, f: &mut Frame, area: Rect) {
    let block = Block::bordered().title(Line::from(vec![
        Span::raw(" sin φ against εq: "),
        Span::styled("contacts", Style::new().fg(ACCENT)),
        Span::raw(", "),
        Span::styled("walls", Style::new().fg(WALLS)),
        Span::raw(" "),
    ]));
    if m.chart.is_empty() {
        let inner = block.inner(area);
        f.render_widget(block, area);
        f.render_widget(
            Paragraph::new(match m.mode() {
                Mode::Live => "the shear curve is drawn here once shear runs (press s)",
                Mode::Replay => "the shear curve is drawn here when the recording shears",
            })
            .style(DIM)
            .wrap(Wrap { trim: true }),
            inner,
        );
        return;
    }
    let xmax = m.chart.iter().map(|p| p.0).fold(0.01, f64::max);
    // The walls' sin φ is spiky: its range is not allowed to squash the curve.
    let ymax = m.chart.iter().map(|p| p.1).fold(0.5, f64::max) * 1.1;
    let walls: Vec<(f64, f64)> = m
        .chart_walls
        .iter()
        .map(|&(x, y)| (x, y.clamp(0.0, ymax)))
        .collect();
    // The window sin φ* is averaged over, shaded once the strain reaches it: a
    // column of dim bars from its start to the strain reached.
    let shade: Vec<(f64, f64)> = match m.star_window {
        Some(q0) => {
            let cols = area.width.saturating_sub(8).max(1) as f64;
            let dx = xmax / cols / 2.0;
            let mut v = Vec::new();
            let mut x = q0;
            while x <= xmax {
                v.push((x, ymax));
                x += dx;
            }
            v
        }
        None => Vec::new(),
    };
    let mut sets = Vec::new();
    if !shade.is_empty() {
        sets.push(
            Dataset::default()
                .name("sin φ* window")
                .marker(Marker::Braille)
                .graph_type(GraphType::Bar)
                .style(Style::new().fg(Color::Rgb(60, 60, 70)))
                .data(&shade),
        );
    }
    sets.push(
        Dataset::default()
            .name("walls")
            .marker(Marker::Braille)
            .graph_type(GraphType::Line)
            .style(Style::new().fg(WALLS))
            .data(&walls),
    );
    sets.push(
        Dataset::default()
            .name("contacts")
            .marker(Marker::Braille)
            .graph_type(GraphType::Line)
            .style(Style::new().fg(ACCENT))
            .data(&m.chart),
    );
    let chart = Chart::new(sets)
        .block(block)
        .legend_position(None)
        .x_axis(
            Axis::default()
                .bounds([0.0, xmax])
                .labels(["0".to_string(), format!("εq {xmax:.3}")])
                .style(DIM),
        )
        .y_axis(
            Axis::default()
                .bounds([0.0, ymax])
                .labels(["0".to_string(), format!("{ymax:.2}")])
                .style(DIM),
        );
    f.render_widget(chart, area);
}

/// A family's colour on the η map (the sweep figures' palette).
fn family_colour(f: Family) -> Color {
    match f {
        Family::Disk => Color::Rgb(31, 119, 180),
        Family::Trimer => Color::Rgb(214, 39, 40),
        Family::RoundedRectangle => Color::Rgb(44, 160, 44),
        Family::TruncatedTriangle => Color::Rgb(148, 103, 189),
        Family::ElongatedHexagon => Color::Rgb(140, 86, 75),
        Family::Polygon => Color::Rgb(127, 127, 127),
    }
}

/// sin φ* against η: a dataset per family and origin (sweep points as dots, shears
/// completed here as blocks, short ones as half blocks), the selected point ringed.
fn eta_map_panel(m: &Model, f: &mut Frame, area: Rect) {
    let map = &m.eta_map;
    let title = match &map.source {
        Some(s) => format!(" sin φ* against η · {s} · e hides "),
        None => " sin φ* against η · e hides ".to_string(),
    };
    let block = Block::bordered().title(title);
    if map.points.is_empty() {
        let inner = block.inner(area);
        f.render_widget(block, area);
        f.render_widget(
            Paragraph::new(
                "no points yet: complete a shear (s) to add one, or load a sweep with grains explore --sweep DIR",
            )
            .style(DIM)
            .wrap(Wrap { trim: true }),
            inner,
        );
        return;
    }
    type Group = (Family, Origin, MethodKind, Vec<(f64, f64)>);
    let mut groups: Vec<Group> = Vec::new();
    for &fam in &Family::ALL {
        for o in [Origin::Sweep, Origin::Live, Origin::LiveShort] {
            for k in [MethodKind::Cd, MethodKind::Md] {
                let pts: Vec<(f64, f64)> = map
                    .points
                    .iter()
                    .filter(|p| p.family == fam && p.origin == o && p.method == k)
                    .map(|p| (p.eta, p.sin_phi_star))
                    .collect();
                if !pts.is_empty() {
                    groups.push((fam, o, k, pts));
                }
            }
        }
    }
    let selected: Vec<(f64, f64)> = map
        .selected_point()
        .map(|p| vec![(p.eta, p.sin_phi_star)])
        .unwrap_or_default();
    let mut sets: Vec<Dataset> = groups
        .iter()
        .map(|(fam, o, k, pts)| {
            let marker = match o {
                Origin::Sweep => Marker::Dot,
                Origin::Live => Marker::Block,
                Origin::LiveShort => Marker::HalfBlock,
            };
            let method = if *k == MethodKind::Md { " MD" } else { "" };
            let name = match o {
                Origin::Sweep => format!("{}{method}", fam.letter()),
                Origin::Live => format!("{}{method} here", fam.letter()),
                Origin::LiveShort => format!("{}{method} short", fam.letter()),
            };
            Dataset::default()
                .name(name)
                .marker(marker)
                .graph_type(GraphType::Scatter)
                .style(Style::new().fg(family_colour(*fam)))
                .data(pts)
        })
        .collect();
    sets.push(
        Dataset::default()
            .marker(Marker::Block)
            .graph_type(GraphType::Scatter)
            .style(Style::new().fg(Color::White).add_modifier(Modifier::BOLD))
            .data(&selected),
    );
    let ys = map.points.iter().map(|p| p.sin_phi_star);
    let (lo, hi) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| {
        (a.min(y), b.max(y))
    });
    let (lo, hi) = ((lo - 0.05).max(0.0), hi + 0.05);
    let chart = Chart::new(sets)
        .block(block)
        .x_axis(
            Axis::default()
                .bounds([0.0, 0.6])
                .labels(["η 0".to_string(), "0.3".to_string(), "0.6".to_string()])
                .style(DIM),
        )
        .y_axis(
            Axis::default()
                .bounds([lo, hi])
                .labels([format!("{lo:.2}"), format!("{hi:.2}")])
                .style(DIM),
        );
    f.render_widget(chart, area);
}

fn knob_text(method: MethodKind, k: Knob, v: f64) -> String {
    match (k, method) {
        (Knob::Tolerance, _) => format!("tol {v:.1e}"),
        (Knob::TimeStep, MethodKind::Cd) => format!("dt {v:.1e}"),
        // MD's time-step knob is the fraction of the contact time π√(m_c/kn) of the most mobile contact.
        (Knob::TimeStep, MethodKind::Md) => format!("dt/Tc {v:.3}"),
        (Knob::Stiffness, _) => format!("kn/p0 {v:.1e}"),
    }
}

/// "η 0.300", or "no η" for a family without one (a user's polygon).
pub fn eta_text(family: Family, eta: f64) -> String {
    if family.has_eta() {
        format!("η {eta:.3}")
    } else {
        "no η".into()
    }
}

/// `text` cut to at most `width` characters at a word boundary, ending in "…" when
/// cut (a single word longer than the width is cut inside it, as nothing else fits).
pub fn fit_words(text: &str, width: usize) -> String {
    if text.chars().count() <= width {
        return text.to_string();
    }
    if width == 0 {
        return String::new();
    }
    let room = width - 1;
    let head: String = text.chars().take(room).collect();
    let cut = match head.rfind(' ') {
        Some(k) if k > 0 => head[..k].trim_end().to_string(),
        _ => head,
    };
    format!("{cut}…")
}

/// One row of items separated by " │ ", keeping the leading items that fit in
/// `width` columns (the items are in order of importance; what does not fit is left
/// out whole, never wrapped or cut).
fn fit_items(items: Vec<Span<'static>>, width: u16) -> Line<'static> {
    let sep = Span::styled(" │ ", DIM);
    let mut spans: Vec<Span<'static>> = Vec::new();
    let mut used = 0usize;
    // An empty item (no knob to show, say) would leave two separators side by side.
    for item in items.into_iter().filter(|i| i.width() > 0) {
        let w = item.width();
        let extra = if spans.is_empty() { w } else { w + 3 };
        if used + extra > width as usize {
            break;
        }
        if !spans.is_empty() {
            spans.push(sep.clone());
        }
        spans.push(item);
        used += extra;
    }
    Line::from(spans)
}

fn status_line(m: &Model, f: &mut Frame, area: Rect) {
    let bold = Style::new().add_modifier(Modifier::BOLD);
    let (family, eta) = m
        .latest
        .as_ref()
        .map(|l| (l.snapshot.family, l.snapshot.eta))
        .unwrap_or((m.family, m.eta));
    let mut what = vec![Span::styled(
        format!("{} {}", family.letter(), eta_text(family, eta)),
        bold,
    )];
    if family != m.family || (eta - m.eta).abs() > 1e-9 {
        what.push(Span::styled(
            format!(" → {} {}", m.family.letter(), eta_text(m.family, m.eta)),
            Style::new().fg(ACCENT),
        ));
    }
    let mut first: Vec<Span<'static>> = vec![Span::styled(
        what.iter()
            .map(|s| s.content.to_string())
            .collect::<String>(),
        if what.len() > 1 {
            Style::new().fg(ACCENT).add_modifier(Modifier::BOLD)
        } else {
            bold
        },
    )];
    let mut second: Vec<Span<'static>> = Vec::new();
    match &m.latest {
        Some(l) => {
            let s = &l.snapshot;
            let r = &s.report;
            let state = if m.dead.is_some() {
                "stopped"
            } else if m.paused {
                "paused"
            } else if l.phase_done {
                "done"
            } else if l.running {
                "running"
            } else {
                "idle"
            };
            first.push(Span::styled(format!("{} ({state})", s.phase), bold));
            first.push(Span::styled(m.method.name().to_uppercase(), bold));
            first.push(Span::raw(format!("step {}", s.step)));
            second.push(Span::raw(format!("{:.2} ms/step", l.ms_per_step)));
            if let Some(t) = m.frame_times {
                second.push(Span::styled(
                    format!(
                        "draw {:.1} ms, max {:.1}{}, key {:.0} ms, {:.0} fps{}",
                        t.last_ms,
                        t.max_ms,
                        write_text(&t),
                        t.key_ms,
                        t.fps,
                        picture_text(&t)
                    ),
                    Style::new().fg(ACCENT),
                ));
            }
            match s.method {
                MethodKind::Cd => {
                    // More than 1 % of the last second's steps at the cap: the solve
                    // is not reaching its tolerance, which the user should see at a
                    // glance.
                    let at_cap = l.capped_share > crate::study::summary::UNCONVERGED_WARNING;
                    second.push(if at_cap {
                        Span::styled(
                            format!(
                                "{} it res {:.1e} ({:.0} % at cap)",
                                r.iterations,
                                r.residual,
                                100.0 * l.capped_share
                            ),
                            Style::new().fg(Color::Yellow).add_modifier(Modifier::BOLD),
                        )
                    } else {
                        Span::raw(format!(
                            "{} it res {:.1e}{}",
                            r.iterations,
                            r.residual,
                            if r.converged { "" } else { " (not converged)" }
                        ))
                    });
                }
                MethodKind::Md => {
                    second.push(Span::raw(format!("×{} steps/frame", m.speed)));
                }
            }
            let knobs: Vec<String> = m
                .knobs
                .iter()
                .map(|(k, v)| knob_text(m.method, *k, *v))
                .collect();
            second.push(Span::raw(knobs.join(" ")));
            match s.method {
                MethodKind::Cd => second.push(Span::raw(format!("×{} steps/frame", m.speed))),
                MethodKind::Md => {
                    second.push(Span::raw(format!("overlap {:.1e} ⟨d⟩", r.max_overlap)))
                }
            }
        }
        None => {
            first.push(Span::styled("starting", DIM));
            second.push(Span::raw(format!("×{} steps/frame", m.speed)));
        }
    }
    if m.session.is_some() {
        first.push(Span::styled("● rec", Style::new().fg(Color::Red)));
    }
    let [top, bottom] =
        Layout::vertical([Constraint::Length(1), Constraint::Length(1)]).areas(area);
    f.render_widget(Paragraph::new(fit_items(first, top.width)), top);
    f.render_widget(Paragraph::new(fit_items(second, bottom.width)), bottom);
}

fn replay_status_line(m: &Model, r: &Replay, f: &mut Frame, area: Rect) {
    let bold = Style::new().add_modifier(Modifier::BOLD);
    let Some(l) = &m.latest else {
        f.render_widget(
            Paragraph::new(Span::styled("replay: opening the session", DIM)),
            area,
        );
        return;
    };
    let s = &l.snapshot;
    let at_end = l.position.is_some_and(|p| p.at_end());
    let state = if m.dead.is_some() {
        Span::styled("■ stopped", Style::new().fg(Color::Red))
    } else if m.paused {
        Span::styled("‖ paused", bold)
    } else if at_end {
        Span::styled("■ end", bold)
    } else {
        Span::styled(
            "▶ playing",
            Style::new().fg(ACCENT).add_modifier(Modifier::BOLD),
        )
    };
    let index = l.position.map_or(0, |p| p.index);
    let strain = if s.phase == crate::sim::PhaseName::Shear {
        format!("εyy {:.4} εq {:.4}", s.strains.yy, s.strains.q)
    } else {
        format!("εv {:.4}", s.strains.v)
    };
    let mut first: Vec<Span<'static>> = vec![
        state,
        Span::styled(format!("frame {index}/{}", r.last()), bold),
        Span::raw(format!("step {}", s.step)),
        Span::raw(strain),
    ];
    if let Some(n) = r.typed {
        first.insert(
            1,
            Span::styled(format!("go to {n}…"), Style::new().fg(ACCENT)),
        );
    }
    let mut second: Vec<Span<'static>> = Vec::new();
    if !r.warnings.is_empty() {
        second.push(Span::styled(
            "⚠ session partly unreadable",
            Style::new().fg(Color::Yellow),
        ));
    }
    second.push(Span::styled(
        format!(
            "{} {} · {} {}",
            s.phase,
            s.method.name().to_uppercase(),
            s.family.letter(),
            eta_text(s.family, s.eta)
        ),
        bold,
    ));
    second.push(Span::raw(fps_text(r.fps)));
    if let Some(t) = m.frame_times {
        second.push(Span::styled(
            format!(
                "draw {:.1} ms, max {:.1}{}{}",
                t.last_ms,
                t.max_ms,
                write_text(&t),
                picture_text(&t)
            ),
            Style::new().fg(ACCENT),
        ));
    }
    let [top, bottom] =
        Layout::vertical([Constraint::Length(1), Constraint::Length(1)]).areas(area);
    f.render_widget(Paragraph::new(fit_items(first, top.width)), top);
    f.render_widget(Paragraph::new(fit_items(second, bottom.width)), bottom);
}

/// The terminal's time to accept the frames handed to the writer thread:
/// ", terminal 61 ms, max 70".
fn write_text(t: &crate::app::history::FrameTimes) -> String {
    t.write_ms.map_or(String::new(), |(last, max)| {
        format!(", terminal {last:.0} ms, max {max:.0}")
    })
}

/// The graphics picture's time, painted and encoded off the frame: ", picture 250 ms".
fn picture_text(t: &crate::app::history::FrameTimes) -> String {
    t.picture_ms
        .map_or(String::new(), |ms| format!(", picture {ms:.0} ms"))
}

fn message_line(m: &Model, f: &mut Frame, area: Rect) {
    let hint = " ? help  q quit ";
    let [text, keys] = Layout::horizontal([
        Constraint::Min(10),
        Constraint::Length(hint.chars().count() as u16),
    ])
    .areas(area);
    if let Some(st) = &m.status {
        let style = match st.level {
            Level::Info => Style::new(),
            Level::Warning => Style::new().fg(Color::Yellow),
            Level::Error => Style::new().fg(Color::Red).add_modifier(Modifier::BOLD),
        };
        // Shortened at a word, never cut mid-word under the help hint: on one row
        // to its width, on two to what two wrapped rows hold.
        let room = if text.height > 1 {
            (text.width as usize * text.height as usize).saturating_sub(text.width as usize / 3)
        } else {
            text.width as usize
        };
        let mut p = Paragraph::new(fit_words(&st.text, room)).style(style);
        if text.height > 1 {
            p = p.wrap(Wrap { trim: true });
        }
        f.render_widget(p, text);
    }
    f.render_widget(Paragraph::new(hint).style(DIM), keys);
}

/// The lines of the help overlay of a mode: one per binding of its key map, its keys
/// then what they do (and, in a replay, what the live keys do there).
pub fn help_lines_for(mode: Mode) -> Vec<Line<'static>> {
    let mut lines: Vec<Line<'static>> = keymap(mode)
        .iter()
        .map(|b| {
            Line::from(vec![
                Span::styled(
                    format!("{:>8}  ", b.label),
                    Style::new().fg(ACCENT).add_modifier(Modifier::BOLD),
                ),
                Span::raw(b.description),
            ])
        })
        .collect();
    if mode == Mode::Replay {
        lines.push(Line::from(Span::styled(REPLAY_LIVE_KEYS, DIM)));
    }
    lines
}

fn help_overlay(mode: Mode, f: &mut Frame, area: Rect) {
    let lines = help_lines_for(mode);
    let n = lines.len() as u16;
    // One column when it fits, two side by side otherwise.
    let columns: u16 = if n + 2 <= area.height { 1 } else { 2 };
    let per_column = n.div_ceil(columns);
    let col_width = lines.iter().map(|l| l.width() as u16).max().unwrap_or(20) + 1;
    let width = (col_width * columns + 2).min(area.width);
    let height = (per_column + 2).min(area.height);
    let popup = Rect {
        x: area.x + (area.width - width) / 2,
        y: area.y + (area.height - height) / 2,
        width,
        height,
    };
    f.render_widget(Clear, popup);
    let block = Block::bordered().title(" keys (? or Esc to close) ");
    let inner = block.inner(popup);
    f.render_widget(block, popup);
    let parts = Layout::horizontal(vec![Constraint::Ratio(1, columns as u32); columns as usize])
        .split(inner);
    for (c, part) in parts.iter().enumerate() {
        let start = c * per_column as usize;
        let end = (start + per_column as usize).min(lines.len());
        f.render_widget(Paragraph::new(lines[start..end].to_vec()), *part);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_items_leave_no_double_separator_and_what_does_not_fit_is_dropped() {
        let items = vec![
            Span::raw("12 it"),
            Span::raw(""),
            Span::raw("tol 1e-4"),
            Span::raw("a long last item"),
        ];
        let line: String = fit_items(items, 20)
            .spans
            .iter()
            .map(|s| s.content.as_ref())
            .collect();
        assert_eq!(line, "12 it │ tol 1e-4");
    }
}
