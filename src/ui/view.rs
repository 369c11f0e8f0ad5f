//! The screen as a pure function of the model: the packing drawn large, the gauges
//! (sin φ, M, Z, Zc, ρ, I), the sin φ–strain chart, the status line (live: phase,
//! method, step, cost and the accuracy knobs; replay: frame, step, strain, playback
//! speed and state), the message line, and the help overlay listing the key map of the
//! mode. A replay draws with the same panels as the live explorer; only the status line
//! and a few words differ. Nothing here changes the model.

use super::keys::{REPLAY_LIVE_KEYS, keymap};
use super::packing::PackingWidget;
use crate::app::{Latest, Level, Mode, Model, Origin, Replay, fps_text};
use crate::shape::Family;
use crate::sim::MethodKind;
use crate::solver::Knob;
use ratatui::Frame;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Modifier, Style};
use ratatui::symbols::Marker;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Axis, Block, Chart, Clear, Dataset, GraphType, LineGauge, Paragraph, Wrap};

/// The smallest terminal the explorer draws in (columns, rows).
pub const MIN_SIZE: (u16, u16) = (60, 20);

const ACCENT: Color = Color::Rgb(230, 159, 0);
const DIM: Style = Style::new().fg(Color::Gray);

/// Draws the whole screen.
pub fn view(m: &Model, f: &mut Frame) {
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
    let [main, status, message] = Layout::vertical([
        Constraint::Min(8),
        Constraint::Length(status_rows),
        Constraint::Length(message_rows),
    ])
    .areas(area);
    let side = (area.width * 38 / 100).clamp(32, 56);
    let [left, right] =
        Layout::horizontal([Constraint::Min(20), Constraint::Length(side)]).areas(main);
    packing_panel(m, f, left);
    let [gauges, chart] =
        Layout::vertical([Constraint::Length(9), Constraint::Min(5)]).areas(right);
    gauges_panel(m, f, gauges);
    if m.eta_map.visible {
        eta_map_panel(m, f, chart);
    } else {
        chart_panel(m, f, chart);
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

fn packing_panel(m: &Model, f: &mut Frame, area: Rect) {
    let family = m
        .latest
        .as_ref()
        .map(|l| l.snapshot.family)
        .unwrap_or(m.family);
    let source = match &m.replay {
        Some(r) => format!("replay of {}", r.dir.display()),
        None => format!("scene {}", m.scene),
    };
    let title = format!(
        " {} ({}) · η {:.3} · {} particles · {source} ",
        family.name(),
        family.letter(),
        m.latest.as_ref().map(|l| l.snapshot.eta).unwrap_or(m.eta),
        m.n,
    );
    let block = Block::bordered().title(title);
    let inner = block.inner(area);
    f.render_widget(block, area);
    match &m.latest {
        Some(l) => f.render_widget(
            PackingWidget {
                snapshot: &l.snapshot,
            },
            inner,
        ),
        None => f.render_widget(
            Paragraph::new("preparing the packing (deposit, inscription)…").style(DIM),
            inner,
        ),
    }
}

fn gauge<'a>(label: &str, value: String, ratio: Option<f64>) -> LineGauge<'a> {
    LineGauge::default()
        .label(Line::from(vec![
            Span::raw(format!("{label:<6}")),
            Span::styled(
                format!("{value:>8} "),
                Style::new().add_modifier(Modifier::BOLD),
            ),
        ]))
        .ratio(ratio.unwrap_or(0.0).clamp(0.0, 1.0))
        .filled_style(Style::new().fg(ACCENT))
        .unfilled_style(Style::new().fg(Color::DarkGray))
}

fn gauges_panel(m: &Model, f: &mut Frame, area: Rect) {
    let block = Block::bordered().title(" gauges ");
    let inner = block.inner(area);
    f.render_widget(block, area);
    let Some(Latest {
        gauges: g,
        snapshot: s,
        ..
    }) = &m.latest
    else {
        f.render_widget(
            Paragraph::new("waiting for the first state…").style(DIM),
            inner,
        );
        return;
    };
    let rows = Layout::vertical([Constraint::Length(1); 7]).split(inner);
    let items = [
        gauge("sin φ", format!("{:.3}", g.sin_phi), Some(g.sin_phi)),
        gauge(
            "walls",
            format!("{:.3}", g.sin_phi_walls),
            Some(g.sin_phi_walls),
        ),
        match g.mobilization {
            Some(v) => gauge("M", format!("{v:.3}"), Some(v)),
            None => gauge("M", "— μ=0".into(), None),
        },
        gauge("Z", format!("{:.3}", g.z), Some(g.z / 6.0)),
        gauge("Zc", format!("{:.3}", g.zc), Some(g.zc / 6.0)),
        gauge(
            "ρ",
            format!("{:.4}", g.packing_fraction),
            Some(g.packing_fraction),
        ),
        gauge(
            "I",
            if s.inertial_number > 0.0 {
                format!("{:.1e}", s.inertial_number)
            } else {
                "—".into()
            },
            Some(if s.inertial_number > 0.0 {
                ((s.inertial_number.log10() + 6.0) / 6.0).clamp(0.0, 1.0)
            } else {
                0.0
            }),
        ),
    ];
    for (w, r) in items.into_iter().zip(rows.iter()) {
        f.render_widget(w, *r);
    }
}

fn chart_panel(m: &Model, f: &mut Frame, area: Rect) {
    let block = Block::bordered().title(" sin φ against εq ");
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
    let ymax = m.chart.iter().map(|p| p.1).fold(0.5, f64::max) * 1.1;
    let chart = Chart::new(vec![
        Dataset::default()
            .marker(Marker::Braille)
            .graph_type(GraphType::Line)
            .style(Style::new().fg(ACCENT))
            .data(&m.chart),
    ])
    .block(block)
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

fn status_line(m: &Model, f: &mut Frame, area: Rect) {
    let sep = Span::styled(" │ ", DIM);
    let bold = Style::new().add_modifier(Modifier::BOLD);
    let mut spans: Vec<Span> = Vec::new();
    let (family, eta) = m
        .latest
        .as_ref()
        .map(|l| (l.snapshot.family, l.snapshot.eta))
        .unwrap_or((m.family, m.eta));
    spans.push(Span::styled(
        format!("{} η {eta:.3}", family.letter()),
        bold,
    ));
    if family != m.family || (eta - m.eta).abs() > 1e-9 {
        spans.push(Span::styled(
            format!(" → {} η {:.3}", m.family.letter(), m.eta),
            Style::new().fg(ACCENT),
        ));
    }
    spans.push(sep.clone());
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
            spans.push(Span::styled(format!("{} ({state})", s.phase), bold));
            spans.push(sep.clone());
            spans.push(Span::styled(m.method.name().to_uppercase(), bold));
            spans.push(sep.clone());
            spans.push(Span::raw(format!("step {}", s.step)));
            spans.push(sep.clone());
            spans.push(Span::raw(format!("{:.2} ms/step", l.ms_per_step)));
            spans.push(sep.clone());
            // More than 1 % of the last second's steps at the cap: the solve is not
            // reaching its tolerance, which the user should see at a glance.
            let at_cap = l.capped_share > crate::study::summary::UNCONVERGED_WARNING;
            let text = if at_cap {
                format!(
                    "{} it res {:.1e} ({:.0} % at cap)",
                    r.iterations,
                    r.residual,
                    100.0 * l.capped_share
                )
            } else {
                format!(
                    "{} it res {:.1e}{}",
                    r.iterations,
                    r.residual,
                    if r.converged { "" } else { " (not converged)" }
                )
            };
            spans.push(if at_cap {
                Span::styled(
                    text,
                    Style::new().fg(Color::Yellow).add_modifier(Modifier::BOLD),
                )
            } else {
                Span::raw(text)
            });
        }
        None => spans.push(Span::styled("starting", DIM)),
    }
    spans.push(sep.clone());
    let knobs: Vec<String> = m
        .knobs
        .iter()
        .map(|(k, v)| knob_text(m.method, *k, *v))
        .collect();
    spans.push(Span::raw(knobs.join(" ")));
    spans.push(sep);
    spans.push(Span::raw(format!("×{} steps/frame", m.speed)));
    if m.session.is_some() {
        spans.push(Span::styled(" │ ", DIM));
        spans.push(Span::styled("● rec", Style::new().fg(Color::Red)));
    }
    f.render_widget(
        Paragraph::new(Line::from(spans)).wrap(Wrap { trim: true }),
        area,
    );
}

fn replay_status_line(m: &Model, r: &Replay, f: &mut Frame, area: Rect) {
    let sep = Span::styled(" │ ", DIM);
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
    // What matters most first: it wraps onto the second row on a narrow terminal.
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
    let mut spans: Vec<Span> = vec![
        state,
        sep.clone(),
        Span::styled(format!("frame {index}/{}", r.last()), bold),
        sep.clone(),
        Span::raw(format!("step {}", s.step)),
        sep.clone(),
        Span::raw(strain),
        sep.clone(),
        Span::raw(fps_text(r.fps)),
        sep.clone(),
        Span::styled(
            format!(
                "{} {} · {} η {:.3}",
                s.phase,
                s.method.name().to_uppercase(),
                s.family.letter(),
                s.eta
            ),
            bold,
        ),
    ];
    if let Some(n) = r.typed {
        spans.push(sep.clone());
        spans.push(Span::styled(format!("go to {n}…"), Style::new().fg(ACCENT)));
    }
    if !r.warnings.is_empty() {
        spans.push(sep);
        spans.push(Span::styled(
            "⚠ session partly unreadable",
            Style::new().fg(Color::Yellow),
        ));
    }
    f.render_widget(
        Paragraph::new(Line::from(spans)).wrap(Wrap { trim: true }),
        area,
    );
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
        let mut p = Paragraph::new(st.text.as_str()).style(style);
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
