//! The right-hand panels beside the packing: the gauges, each with a label a newcomer
//! reads, its value and a sparkline of its recent values; and the inspector of the
//! selected grain (its family, η, R, position, velocity, pressure, whether it is a
//! rattler, and its contacts with their forces and friction mobilisation). Pure
//! functions of the model, like the rest of the view.

use crate::app::history::Tracked;
use crate::app::inspect::{GrainFacts, Neighbour, grain_facts};
use crate::app::{Latest, Model};
use crate::contact::ContactKind;
use ratatui::Frame;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Modifier, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Paragraph, Sparkline};

const ACCENT: Color = Color::Rgb(230, 159, 0);
// Dimmed rather than grey, so that it reads on light and dark terminals alike.
const DIM: Style = Style::new().add_modifier(Modifier::DIM);
/// The inspector's colour: the picture's highlight (`draw::HIGHLIGHT`).
pub const HIGHLIGHT: Color = Color::Rgb(240, 0, 240);

/// A gauge's label (what a newcomer reads) and its value as text.
fn label_and_value(t: Tracked, l: &Latest) -> (&'static str, String) {
    let g = &l.gauges;
    match t {
        Tracked::SinPhi => ("sin φ", format!("{:.3}", g.sin_phi)),
        Tracked::SinPhiWalls => ("sin φ walls", format!("{:.3}", g.sin_phi_walls)),
        Tracked::Mobilization => (
            "M friction",
            g.mobilization
                .map_or("— μ=0".to_string(), |v| format!("{v:.3}")),
        ),
        Tracked::Z => ("Z contacts", format!("{:.3}", g.z)),
        Tracked::Zc => ("Zc points", format!("{:.3}", g.zc)),
        Tracked::PackingFraction => ("ρ packing", format!("{:.4}", g.packing_fraction)),
        Tracked::InertialNumber => (
            "I inertial",
            if l.snapshot.inertial_number > 0.0 {
                format!("{:.1e}", l.snapshot.inertial_number)
            } else {
                "—".into()
            },
        ),
    }
}

/// The last `width` values of a gauge scaled to the sparkline's eight levels between
/// their own least and greatest (a flat series sits half-way).
fn spark_data(values: &std::collections::VecDeque<Option<f64>>, width: usize) -> Vec<Option<u64>> {
    let shown: Vec<Option<f64>> = values
        .iter()
        .skip(values.len().saturating_sub(width))
        .copied()
        .collect();
    let (lo, hi) = shown
        .iter()
        .flatten()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    shown
        .iter()
        .map(|v| {
            v.map(|v| {
                if hi - lo > 1e-12 * hi.abs().max(1.0) {
                    1 + ((v - lo) / (hi - lo) * 7.0).round() as u64
                } else {
                    4
                }
            })
        })
        .collect()
}

/// The gauges: label, value, sparkline (the panel's title says what the lines span).
pub fn gauges_panel(m: &Model, f: &mut Frame, area: Rect) {
    let block = Block::bordered().title(" gauges · recent values ");
    let inner = block.inner(area);
    f.render_widget(block, area);
    let Some(l) = &m.latest else {
        f.render_widget(
            Paragraph::new("waiting for the first state…").style(DIM),
            inner,
        );
        return;
    };
    let rows = Layout::vertical([Constraint::Length(1); 7]).split(inner);
    for (t, row) in Tracked::ALL.iter().zip(rows.iter()) {
        let (label, value) = label_and_value(*t, l);
        let [name, val, spark] = Layout::horizontal([
            Constraint::Length(12),
            Constraint::Length(8),
            Constraint::Min(0),
        ])
        .areas(*row);
        f.render_widget(Paragraph::new(label), name);
        f.render_widget(
            Paragraph::new(Span::styled(
                format!("{value:>7} "),
                Style::new().add_modifier(Modifier::BOLD),
            )),
            val,
        );
        if spark.width > 0 {
            let data = spark_data(m.history.of(*t), spark.width as usize);
            f.render_widget(
                Sparkline::default()
                    .data(data)
                    .max(8)
                    .style(Style::new().fg(ACCENT)),
                spark,
            );
        }
    }
}

fn kind_text(k: ContactKind) -> &'static str {
    match k {
        ContactKind::Point => "point",
        ContactKind::SideToSide => "side",
        ContactKind::Simple => "simple",
        ContactKind::Double => "double",
        ContactKind::Triple => "triple",
    }
}

/// The lines the inspector shows for a grain (also what tests read), in 36 columns:
/// forces relative to the mean normal force of the packing's contacts, pressure to
/// the mean grain pressure.
pub fn inspector_lines(g: &GrainFacts, mean_force: f64, mean_pressure: f64) -> Vec<Line<'static>> {
    let bold = Style::new().add_modifier(Modifier::BOLD);
    let mut lines = vec![
        Line::from(vec![
            Span::styled(format!("grain {}", g.index), bold.fg(HIGHLIGHT)),
            Span::raw(format!(
                " · {} {} · R {:.3}",
                g.family.letter(),
                super::view::eta_text(g.family, g.eta),
                g.radius
            )),
        ]),
        Line::from(format!("at ({:.3}, {:.3})", g.position.x, g.position.y)),
        Line::from(format!(
            "v ({:+.1e}, {:+.1e}) ω {:+.1e}",
            g.velocity.x, g.velocity.y, g.spin
        )),
        Line::from(format!(
            "p {} · {}",
            match g.pressure {
                Some(p) if mean_pressure > 0.0 => format!("{:.2}⟨p⟩", p / mean_pressure),
                Some(p) => format!("{p:.2e}"),
                None => "—".into(),
            },
            match g.rattler {
                Some(true) => "rattler (no load)",
                Some(false) => "load-bearing",
                None => "load unknown",
            }
        )),
        Line::from(Span::styled(
            format!(
                "{:<9} kind   fn/⟨f⟩ ft/⟨f⟩    M",
                format!("{} cont.", g.contacts.len())
            ),
            DIM,
        )),
    ];
    for c in &g.contacts {
        let who = match c.other {
            Neighbour::Grain(j) => format!("#{j}"),
            Neighbour::Wall(s) => format!("{} wall", s.name()),
        };
        let rel = |x: f64| {
            if mean_force > 0.0 {
                format!("{:>7.2}", x / mean_force)
            } else {
                format!("{x:>7.1e}")
            }
        };
        lines.push(Line::from(format!(
            "{who:<9} {:<6}{}{} {}",
            kind_text(c.kind),
            rel(c.normal_force),
            rel(c.tangential_force),
            c.mobilization
                .map_or("    —".to_string(), |v| format!("{v:>5.2}"))
        )));
    }
    lines
}

/// The inspector of the selected grain, in place of the chart.
pub fn inspector_panel(m: &Model, i: usize, f: &mut Frame, area: Rect) {
    let block = Block::bordered()
        .title(" inspector · n N walk · Esc clears ")
        .border_style(Style::new().fg(HIGHLIGHT));
    let inner = block.inner(area);
    f.render_widget(block, area);
    let Some((l, g)) = m
        .latest
        .as_ref()
        .and_then(|l| grain_facts(l, i).map(|g| (l, g)))
    else {
        f.render_widget(Paragraph::new("no such grain").style(DIM), inner);
        return;
    };
    let (mean_force, mean_pressure) = l.overlay.as_ref().map_or((0.0, 0.0), |o| {
        let fs: Vec<f64> = o
            .pairs
            .iter()
            .map(|p| p.normal_force)
            .filter(|&x| x > 0.0)
            .collect();
        let mf = if fs.is_empty() {
            0.0
        } else {
            fs.iter().sum::<f64>() / fs.len() as f64
        };
        let mp = if o.pressure.is_empty() {
            0.0
        } else {
            o.pressure.iter().map(|p| p.max(0.0)).sum::<f64>() / o.pressure.len() as f64
        };
        (mf, mp)
    });
    f.render_widget(
        Paragraph::new(inspector_lines(&g, mean_force, mean_pressure)),
        inner,
    );
}
