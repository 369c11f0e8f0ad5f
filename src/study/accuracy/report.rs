//! The accuracy study's outputs from its [`AccuracyRow`]s: `accuracy.csv`, the table
//! as text, the recommendation it supports and the Pareto figure. Writes no file
//! itself.

use super::{AccuracyRow, Bias, COMPARED, Ladder, ShapeSpec, shape_name};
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
        let role = if r.reference_used {
            "reference"
        } else if r.reference {
            "unused reference"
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
        let tag = if r.reference_used {
            " ref"
        } else if r.reference {
            " (ref)"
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

/// The goal on each of the first [`COMPARED`] quantities a recommendation judges:
/// sin φ* and its peak to 0.01, ρ_iso and ρ* to 0.001 (Z* and M* are shown, not
/// judged).
pub const GOALS: [Real; 4] = [GOAL, GOAL, 1e-3, 1e-3];

/// Two-sided 95 % quantile of Student's t with `df` degrees of freedom (the normal
/// quantile beyond 30): a mean over k seeds lies within t·se of the true bias.
pub fn t95(df: usize) -> Real {
    const T: [Real; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
        2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
        2.052, 2.048, 2.045, 2.042,
    ];
    match df {
        0 => Real::INFINITY,
        1..=30 => T[df - 1],
        _ => 1.960,
    }
}

/// Half-width of the 95 % confidence interval of a bias (infinite with one seed).
fn half_width(b: &Bias) -> Real {
    if b.se.is_finite() {
        t95(b.seeds.saturating_sub(1)) * b.se
    } else {
        Real::INFINITY
    }
}

/// The judged quantities of a row whose bias the study resolves: its confidence
/// interval excludes zero.
fn resolved(q: &AccuracyRow) -> Vec<(usize, Bias)> {
    q.bias
        .iter()
        .take(GOALS.len())
        .enumerate()
        .filter_map(|(i, b)| b.map(|b| (i, b)))
        .filter(|(_, b)| b.mean.abs() > half_width(b))
        .collect()
}

/// True if every judged quantity's confidence interval lies within its goal.
fn within_goals(q: &AccuracyRow) -> bool {
    GOALS.iter().enumerate().all(|(i, g)| {
        q.bias
            .get(i)
            .copied()
            .flatten()
            .is_some_and(|b| b.mean.abs() + half_width(&b) <= *g)
    })
}

/// True if every judged quantity's mean difference lies within its goal.
fn means_within_goals(q: &AccuracyRow) -> bool {
    GOALS.iter().enumerate().all(|(i, g)| {
        q.bias
            .get(i)
            .copied()
            .flatten()
            .is_some_and(|b| b.mean.abs() <= *g)
    })
}

/// True if the row is its reference's own run (the tightest value of a ladder whose
/// reference raises nothing): every difference exactly zero over every seed.
fn is_reference_run(q: &AccuracyRow) -> bool {
    q.bias
        .iter()
        .all(|b| b.is_some_and(|b| b.mean == 0.0 && b.se == 0.0))
}

/// Resolved biases in words: "peak −0.0730 ± 0.0120, ρ_iso …".
fn biases_text(list: &[(usize, Bias)]) -> String {
    list.iter()
        .map(|(i, b)| format!("{} {:+.4} ± {:.4}", COMPARED[*i].1, b.mean, b.se))
        .collect::<Vec<_>>()
        .join(", ")
}

/// What the table supports, in sentences, per shape and ladder. A bias is *resolved*
/// when its 95 % confidence interval over the seeds (Student's t) excludes zero. The
/// recommended value is the cheapest whose intervals on sin φ*, the peak, ρ_iso and ρ*
/// all lie within [`GOALS`]; failing that, the cheapest whose mean differences lie
/// within them with none resolved, with the study's resolution said (the interval's
/// half-width on sin φ*), since a bias smaller than that cannot be told from the
/// sample's noise. Only values with at most [`REFERENCE_CAP_SHARE`] of their steps at
/// the sweep cap are recommended (the share a reference may have), never a cut-short
/// row, a reference or the reference's own run. Then: the default's resolved biases, each setting's, and any
/// reference that did not converge.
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
        let cheapest_of = |keep: &dyn Fn(&AccuracyRow) -> bool| {
            ladder
                .iter()
                .filter(|q| {
                    !q.reference
                        && q.cut == 0
                        && !is_reference_run(q)
                        && q.cap_share.is_some_and(|c| c <= REFERENCE_CAP_SHARE)
                        && keep(q)
                })
                .min_by(|a, b| {
                    a.cost
                        .unwrap_or(Real::INFINITY)
                        .total_cmp(&b.cost.unwrap_or(Real::INFINITY))
                })
                .copied()
        };
        let name = format!("{} {}", shape_name(r.shape), r.ladder.label());
        let ratio = |q: &AccuracyRow| match (q.cost, default.and_then(|d| d.cost)) {
            (Some(c), Some(d)) if d > 0.0 => format!("{:.2}× the default's time", c / d),
            _ => "cost unknown".into(),
        };
        let sin_width = |q: &AccuracyRow| {
            q.bias
                .first()
                .copied()
                .flatten()
                .map_or(Real::INFINITY, |b| half_width(&b))
        };
        if let Some(q) = cheapest_of(&within_goals) {
            out.push(format!(
                "{name}: {} is the cheapest value whose 95 % intervals stay within the goals (sin φ* and peak ±{GOAL}, ρ ±0.001) ({})",
                r.ladder.show(q.value),
                ratio(q)
            ));
        } else if let Some(q) = cheapest_of(&|q| resolved(q).is_empty() && means_within_goals(q)) {
            out.push(format!(
                "{name}: {} is the cheapest value whose mean differences on sin φ*, peak, ρ_iso and ρ* lie within the goals, none resolved ({}); at {} seed(s) the study resolves a bias on sin φ* only beyond ±{:.3}, so a bias of {GOAL} is not ruled out",
                r.ladder.show(q.value),
                ratio(q),
                q.bias.first().copied().flatten().map_or(0, |b| b.seeds),
                sin_width(q)
            ));
        } else {
            out.push(format!(
                "{name}: no value but the reference keeps its mean differences within the goals (sin φ* and peak ±{GOAL}, ρ ±0.001) with at most {:.0} % of its steps at the sweep cap",
                100.0 * REFERENCE_CAP_SHARE
            ));
        }
        for q in ladder.iter().filter(|q| !q.reference && q.cut == 0) {
            let list = resolved(q);
            if !list.is_empty() {
                out.push(format!(
                    "{name}: {}{}: resolved bias {}",
                    r.ladder.show(q.value),
                    if q.default { " (default)" } else { "" },
                    biases_text(&list)
                ));
            }
        }
        if let Some(d) = default.filter(|d| resolved(d).is_empty()) {
            out.push(format!(
                "{name}: the default {} shows no resolved bias (Δ sin φ* = {})",
                r.ladder.show(d.value),
                d.bias
                    .first()
                    .copied()
                    .flatten()
                    .map_or("—".into(), |b| format!("{:+.4} ± {:.4}", b.mean, b.se))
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
        // The candidate references come tightest first: one before the one used was
        // passed over for its steps at the cap.
        let at = ladder.iter().position(|q| q.reference_used);
        let used = at.map(|k| ladder[k]);
        for q in ladder[..at.unwrap_or(0)].iter().filter(|q| q.reference) {
            if let (Some(u), Some(share)) = (used, q.cap_share) {
                out.push(format!(
                    "{name}: the reference is {}: {}, its cap raised too, stopped {:.0} % or more of its steps at the cap on some seed ({:.1} % on average)",
                    r.ladder.show(u.value),
                    r.ladder.show(q.value),
                    100.0 * REFERENCE_CAP_SHARE,
                    100.0 * share
                ));
            }
        }
        if let Some((value, share)) = used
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
        for (i, ladder) in super::LADDERS.iter().enumerate() {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shape::Family;

    /// A tolerance-ladder row over three seeds with the given (mean, se) on the four
    /// judged quantities, a cost and a share of steps at the cap.
    fn row(value: Real, bias: [(Real, Real); 4], cost: Real, cap: Real) -> AccuracyRow {
        AccuracyRow {
            shape: (Family::Disk, 0.0),
            ladder: Ladder::CdTolerance,
            value,
            reference: false,
            reference_used: false,
            default: value == 1.666e-4,
            refused: None,
            values: vec![Some(0.0); COMPARED.len()],
            bias: bias
                .iter()
                .map(|&(mean, se)| Some(Bias { mean, se, seeds: 3 }))
                .chain([None, None])
                .collect(),
            max_overlap: None,
            stress_balance: None,
            impulse_error: None,
            cost: Some(cost),
            sweeps_per_step: None,
            cap_share: Some(cap),
            reference_cap_share: None,
            wall_seconds: None,
            cut: 0,
        }
    }

    const NONE: (Real, Real) = (0.0, 1e-4);

    #[test]
    fn student_t_is_wider_for_fewer_seeds_and_tends_to_the_normal() {
        assert_eq!(t95(2), 4.303);
        assert!(t95(1) > t95(2) && t95(2) > t95(30) && t95(30) > t95(31));
        assert_eq!(t95(1000), 1.96);
        assert!(t95(0).is_infinite());
    }

    #[test]
    fn the_recommendation_takes_the_cheapest_value_the_figures_clear() {
        // 1e-3: tight intervals within the goals; 1e-2 cheaper but biased on the peak
        // (resolved: 0.05 ± 0.005); 1e-4 dearer.
        let rows = vec![
            row(1e-2, [NONE, (0.05, 0.005), NONE, NONE], 10.0, 0.0),
            row(1e-3, [(0.001, 0.0005), NONE, NONE, NONE], 20.0, 0.0),
            row(1.666e-4, [NONE; 4], 40.0, 0.0),
            row(1e-4, [NONE; 4], 60.0, 0.0),
        ];
        let text = recommendation(&rows).join("\n");
        assert!(
            text.contains("1e-3 is the cheapest value whose 95 % intervals"),
            "{text}"
        );
        assert!(text.contains("0.50× the default's time"), "{text}");
        assert!(
            text.contains("1e-2: resolved bias peak +0.0500 ± 0.0050"),
            "{text}"
        );
    }

    #[test]
    fn a_value_at_the_cap_or_with_a_large_unresolved_mean_is_not_recommended() {
        // 1e-2: nothing resolved but its mean peak difference (0.05) is beyond the
        // goal; 1e-3 clean but 30 % of its steps at the cap; the default is noisy
        // (intervals wider than the goals) with means within them.
        let rows = vec![
            row(1e-2, [NONE, (0.05, 0.03), NONE, NONE], 10.0, 0.0),
            row(1e-3, [NONE; 4], 20.0, 0.3),
            row(1.666e-4, [(0.004, 0.01), NONE, NONE, NONE], 40.0, 0.0),
        ];
        let text = recommendation(&rows).join("\n");
        assert!(
            text.contains("1.666e-4 is the cheapest value whose mean differences"),
            "{text}"
        );
        assert!(text.contains("only beyond ±0.043"), "{text}");
        assert!(!text.contains(": resolved bias"), "{text}");
        // Nothing clears: every value biased.
        let rows = vec![row(1e-3, [(0.05, 0.001), NONE, NONE, NONE], 20.0, 0.0)];
        let text = recommendation(&rows).join("\n");
        assert!(text.contains("no value but the reference"), "{text}");
    }
}
