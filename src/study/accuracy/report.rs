//! The accuracy study's outputs from its [`AccuracyRow`]s: `accuracy.csv`, the table
//! as text, the recommendation it supports and the Pareto figure. Writes no file
//! itself.

use super::{ALL_LADDERS, AccuracyRow, Bias, COMPARED, Ladder, ShapeSpec, shape_name};
use crate::math::Real;
use crate::render::plot::{Curve, Figure, Marker, Panel};

/// Largest share of a reference's steps at the sweep cap for it to count as converged.
pub const REFERENCE_CAP_SHARE: Real = 0.05;

/// The error on sin φ* the recommendation asks a setting to stay within.
pub const GOAL: Real = 0.01;

/// `accuracy.csv`: one line per row, every figure in round-trip form, absent ones
/// empty.
pub fn csv(rows: &[AccuracyRow]) -> String {
    let mut head: Vec<String> = [
        "family", "eta", "method", "knob", "value", "role", "seeds", "refused",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for (key, _) in COMPARED {
        head.push(key.to_string());
        head.push(format!("{key}_bias"));
        head.push(format!("{key}_se"));
    }
    head.extend(
        [
            "max_overlap",
            "stress_balance_star",
            "impulse_error",
            "shear_seconds_per_strain_per_1000",
            "sweeps_per_step",
            "unconverged_fraction",
            "reference_unconverged_fraction",
            "wall_seconds",
            "cut_seeds",
        ]
        .map(String::from),
    );
    let mut out = head.join(",");
    out.push('\n');
    let f = |x: Option<Real>| x.map_or(String::new(), |v| v.to_string());
    for r in rows {
        let role = if r.reference {
            "reference"
        } else if r.default {
            "default"
        } else {
            "ladder"
        };
        let seeds = r.bias.iter().flatten().map(|b| b.seeds).max().unwrap_or(0);
        let mut line = vec![
            r.shape.0.letter().to_string(),
            r.shape.1.to_string(),
            r.ladder.method().name().to_string(),
            r.ladder.key().to_string(),
            r.value.to_string(),
            role.to_string(),
            seeds.to_string(),
            r.refused
                .as_deref()
                .map_or(String::new(), |w| format!("\"{}\"", w.replace('"', "'"))),
        ];
        for (i, _) in COMPARED.iter().enumerate() {
            line.push(f(r.values.get(i).copied().flatten()));
            let b = r.bias.get(i).copied().flatten();
            line.push(f(b.map(|b| b.mean)));
            line.push(f(b.map(|b| b.se).filter(|s| s.is_finite())));
        }
        for x in [
            r.max_overlap,
            r.stress_balance,
            r.impulse_error,
            r.cost,
            r.sweeps_per_step,
            r.cap_share,
            r.reference_cap_share,
            r.wall_seconds,
        ] {
            line.push(f(x));
        }
        line.push(r.cut.to_string());
        out.push_str(&line.join(","));
        out.push('\n');
    }
    out
}

/// The table as text, one block per shape, for the terminal.
pub fn text_table(rows: &[AccuracyRow]) -> String {
    let mut out = String::new();
    let mut shape: Option<ShapeSpec> = None;
    let pm = |b: Option<Bias>, digits: usize| match b {
        Some(b) if b.se.is_finite() => format!("{:+.digits$}±{:.digits$}", b.mean, b.se),
        Some(b) => format!("{:+.digits$}", b.mean),
        None => "—".into(),
    };
    let g = |x: Option<Real>, spec: &dyn Fn(Real) -> String| x.map_or("—".into(), spec);
    for r in rows {
        if shape != Some(r.shape) {
            shape = Some(r.shape);
            out.push_str(&format!(
                "\n{}: setting − reference of its ladder (mean ± standard error over seeds)\n",
                shape_name(r.shape)
            ));
            out.push_str(&format!(
                "{:<20} {:>10} {:>16} {:>16} {:>17} {:>17} {:>9} {:>9} {:>9} {:>9} {:>8} {:>6} {:>9}\n",
                "knob",
                "value",
                "Δ sin φ*",
                "Δ peak",
                "Δ ρ_iso",
                "Δ ρ*",
                "Δ Z*",
                "overlap",
                "balance",
                "impulses",
                "s/ε/1k",
                "sweeps",
                "at cap"
            ));
        }
        let tag = if r.reference {
            " ref"
        } else if r.default {
            " *"
        } else {
            ""
        };
        let value = format!("{}{tag}", r.ladder.show(r.value));
        if let Some(why) = &r.refused {
            out.push_str(&format!(
                "{:<20} {:>10} refused: {why}\n",
                r.ladder.label(),
                value
            ));
            continue;
        }
        let b = |i: usize| r.bias.get(i).copied().flatten();
        out.push_str(&format!(
            "{:<20} {:>10} {:>16} {:>16} {:>17} {:>17} {:>9} {:>9} {:>9} {:>9} {:>8} {:>6} {:>9}\n",
            r.ladder.label(),
            value,
            pm(b(0), 3),
            pm(b(1), 3),
            pm(b(2), 4),
            pm(b(3), 4),
            pm(b(4), 2).split('±').next().unwrap_or("—"),
            g(r.max_overlap, &|x| format!("{x:.1e}")),
            g(r.stress_balance, &|x| format!("{x:.1e}")),
            g(r.impulse_error, &|x| format!("{:.1} %", 100.0 * x)),
            g(r.cost, &|x| format!("{x:.0}")),
            g(r.sweeps_per_step, &|x| format!("{x:.0}")),
            g(r.cap_share, &|x| format!("{:.1} %", 100.0 * x)),
        ));
        if r.cut > 0 {
            out.push_str(&format!(
                "{:<20} {:>10} cut short in {} seed(s): a phase did not end within the study's --max-time (not plotted, not recommended)\n",
                "", "", r.cut
            ));
        }
    }
    out
}

/// What the table supports, in sentences: per shape and ladder, which values keep
/// sin φ* within [`GOAL`] of the reference and at what cost against the default;
/// whether the default itself does; and any reference that did not converge.
pub fn recommendation(rows: &[AccuracyRow]) -> Vec<String> {
    let mut out = Vec::new();
    let mut seen: Vec<(ShapeSpec, Ladder)> = Vec::new();
    for r in rows {
        if seen.contains(&(r.shape, r.ladder)) {
            continue;
        }
        seen.push((r.shape, r.ladder));
        let ladder: Vec<&AccuracyRow> = rows
            .iter()
            .filter(|q| q.shape == r.shape && q.ladder == r.ladder && q.refused.is_none())
            .collect();
        let default = ladder.iter().find(|q| q.default);
        let within = |q: &&&AccuracyRow| {
            q.bias
                .first()
                .copied()
                .flatten()
                .is_some_and(|b| b.mean.abs() + b.se.max(0.0) <= GOAL)
        };
        let cheapest = ladder
            .iter()
            .filter(|q| !q.reference && q.cut == 0)
            .filter(within)
            .min_by(|a, b| {
                a.cost
                    .unwrap_or(Real::INFINITY)
                    .total_cmp(&b.cost.unwrap_or(Real::INFINITY))
            });
        let name = format!("{} {}", shape_name(r.shape), r.ladder.label());
        let ratio = |q: &AccuracyRow| match (q.cost, default.and_then(|d| d.cost)) {
            (Some(c), Some(d)) if d > 0.0 => format!("{:.2}× the default's time", c / d),
            _ => "cost unknown".into(),
        };
        match cheapest {
            Some(q) => out.push(format!(
                "{name}: {} is the cheapest value with |Δ sin φ*| + its standard error ≤ {GOAL} ({})",
                r.ladder.show(q.value),
                ratio(q)
            )),
            None => out.push(format!(
                "{name}: no value keeps |Δ sin φ*| + its standard error within {GOAL} of the reference"
            )),
        }
        if let Some(d) = default {
            let b = d.bias.first().copied().flatten();
            out.push(format!(
                "{name}: the default {} {} (Δ sin φ* = {})",
                r.ladder.show(d.value),
                if within(&d) {
                    "holds up"
                } else {
                    "does not hold up"
                },
                b.map_or("—".into(), |b| format!("{:+.4} ± {:.4}", b.mean, b.se))
            ));
        }
        for q in ladder.iter().filter(|q| q.cut > 0) {
            out.push(format!(
                "{name}: {}{} was cut short in {} seed(s): a phase did not end within the study's --max-time",
                r.ladder.show(q.value),
                if q.reference { " (reference)" } else { "" },
                q.cut
            ));
        }
        if let Some((value, share)) = ladder
            .iter()
            .find(|q| q.reference)
            .and_then(|q| Some((q.value, q.reference_cap_share?)))
            .filter(|&(_, s)| s >= REFERENCE_CAP_SHARE)
        {
            out.push(format!(
                "{name}: warning: the reference ({}) still stopped {:.1} % of its steps at the sweep cap: raise --reference-cap",
                r.ladder.show(value),
                100.0 * share
            ));
        }
    }
    out
}

/// The Pareto figure: per shape, the bias of sin φ* (top row) and of ρ_iso (bottom
/// row) against the shear's cost, one marker series per ladder, the defaults circled
/// and the goal shaded.
pub fn pareto_figure(rows: &[AccuracyRow], head: &str) -> Figure {
    let mut shapes: Vec<ShapeSpec> = Vec::new();
    for r in rows {
        if !shapes.contains(&r.shape) {
            shapes.push(r.shape);
        }
    }
    let markers = [
        Marker::Circle,
        Marker::Square,
        Marker::Triangle,
        Marker::Diamond,
        Marker::Cross,
    ];
    let panel = |shape: ShapeSpec, k: usize, y_label: String, goal: Option<Real>| {
        let mut curves = Vec::new();
        for (i, ladder) in ALL_LADDERS.iter().enumerate() {
            let of: Vec<&AccuracyRow> = rows
                .iter()
                .filter(|r| r.shape == shape && r.ladder == *ladder && r.refused.is_none())
                .filter(|r| r.cut == 0)
                .collect();
            let point = |r: &AccuracyRow| -> Option<((Real, Real), (Real, Real))> {
                let b = r.bias.get(k).copied().flatten()?;
                let se = if b.se.is_finite() { b.se } else { 0.0 };
                Some(((r.cost?, b.mean), (b.mean - se, b.mean + se)))
            };
            let pts: Vec<_> = of.iter().filter_map(|r| point(r)).collect();
            if pts.is_empty() {
                continue;
            }
            curves.push(Curve {
                label: ladder.label().to_string(),
                points: pts.iter().map(|p| p.0).collect(),
                errors: pts.iter().map(|p| p.1).collect(),
                marker: markers[i % markers.len()],
                colour: Some(i),
                faint: false,
            });
        }
        let defaults: Vec<_> = rows
            .iter()
            .filter(|r| r.shape == shape && r.default && r.cut == 0)
            .filter_map(|r| Some((r.cost?, r.bias.get(k).copied().flatten()?.mean)))
            .collect();
        if !defaults.is_empty() {
            curves.push(Curve {
                label: "default settings".into(),
                points: defaults,
                marker: Marker::Ring,
                colour: Some(5),
                ..Curve::default()
            });
        }
        Panel {
            y_label,
            curves,
            reference: Some((0.0, "reference".into())),
            band: goal.map(|g| (-g, g, format!("±{g}"))),
            ..Panel::default()
        }
    };
    let mut panels: Vec<Panel> = shapes
        .iter()
        .map(|&s| {
            panel(
                s,
                0,
                format!("{}: sin φ* − reference", shape_name(s)),
                Some(GOAL),
            )
        })
        .collect();
    panels.extend(
        shapes
            .iter()
            .map(|&s| panel(s, 2, format!("{}: ρ_iso − reference", shape_name(s)), None)),
    );
    Figure {
        title: format!("{head}: error against time, one knob varied at a time"),
        x_label: "shear wall seconds per unit strain per 1 000 particles".into(),
        panels,
        columns: shapes.len().max(1),
        x_log: true,
    }
}
