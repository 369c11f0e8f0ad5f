//! The plot of a run's gauges (`curves.png` beside `metrics.csv`): the shear against
//! ε_q when the scene shears (sin φ from contacts and walls with sin φ* and its window,
//! M, Z and Zc, ρ), otherwise the compaction against the step (ρ, Z and Zc, sin φ,
//! kinetic energy). It builds a [`Figure`] from the samples; `render::plot` draws it.

use super::summary::{Sample, Summary};
use crate::render::plot::{Curve, Figure, Panel};
use crate::scene::Scene;
use crate::sim::PhaseName;

/// The figure of a run's gauges: the shear against ε_q (sin φ from contacts and walls
/// with sin φ* and its window, M, Z and Zc, ρ) when the scene shears, otherwise the
/// compaction against the step (ρ, Z and Zc, sin φ, kinetic energy).
pub fn curves_figure(scene: &Scene, samples: &[Sample], summary: &Summary) -> Figure {
    let curve = |label: &str, pts: Vec<(f64, f64)>| Curve::line(label, pts);
    let head = format!(
        "{} — {}{}, N = {}, {}",
        scene.name,
        scene.family.name(),
        if scene.family.has_eta() {
            format!(" η = {}", scene.eta)
        } else {
            String::new()
        },
        scene.n,
        scene.method.name().to_uppercase()
    );
    // Z and Zc, or one curve where every contact has a single point (disks).
    let coordination = |z: Vec<(f64, f64)>, zc: Vec<(f64, f64)>| {
        if z == zc {
            vec![curve("Z = Zc", z)]
        } else {
            vec![curve("Z", z), curve("Zc", zc)]
        }
    };
    let shear: Vec<&Sample> = samples
        .iter()
        .filter(|s| s.phase == PhaseName::Shear)
        .collect();
    if let Some(last) = shear.last() {
        let series = |f: &dyn Fn(&Sample) -> Option<f64>| -> Vec<(f64, f64)> {
            shear
                .iter()
                .filter_map(|s| f(s).map(|y| (s.strains.q, y)))
                .collect()
        };
        // The steady window of sin φ*: the last third of the vertical strain.
        let from = shear
            .iter()
            .find(|s| s.strains.yy >= last.strains.yy * 2.0 / 3.0)
            .map(|s| s.strains.q);
        let window = from.map(|a| (a, last.strains.q));
        // sin φ from the walls is instantaneous and spiky: its raw values faint
        // behind, its running mean over a thirtieth of the samples (at least five) on top
        let walls = series(&|s| Some(s.gauges.sin_phi_walls));
        let samples = (walls.len() / 30).max(5) | 1;
        let mut panels = vec![Panel {
            y_label: "sin φ".into(),
            curves: vec![
                Curve {
                    colour: Some(1),
                    faint: true,
                    ..curve("walls (raw)", walls.clone())
                },
                Curve {
                    colour: Some(0),
                    ..curve("contacts", series(&|s| Some(s.gauges.sin_phi)))
                },
                Curve {
                    colour: Some(1),
                    ..curve(
                        &format!("walls, running mean of {samples} samples"),
                        running_mean(&walls, samples),
                    )
                },
            ],
            reference: summary
                .sin_phi_star
                .map(|v| (v, format!("sin φ* = {v:.3}"))),
            window,
            ..Panel::default()
        }];
        if shear.iter().any(|s| s.gauges.mobilization.is_some()) {
            panels.push(Panel {
                y_label: "friction mobilisation M".into(),
                curves: vec![curve("M", series(&|s| s.gauges.mobilization))],
                reference: summary.m_star.map(|v| (v, format!("M* = {v:.3}"))),
                window,
                ..Panel::default()
            });
        }
        panels.push(Panel {
            y_label: "coordination".into(),
            curves: coordination(
                series(&|s| Some(s.gauges.z)),
                series(&|s| Some(s.gauges.zc)),
            ),
            reference: None,
            window,
            ..Panel::default()
        });
        panels.push(Panel {
            y_label: "packing fraction ρ".into(),
            curves: vec![curve("ρ", series(&|s| Some(s.gauges.packing_fraction)))],
            reference: summary.rho_star.map(|v| (v, format!("ρ* = {v:.4}"))),
            window,
            ..Panel::default()
        });
        return Figure {
            title: format!("{head}: biaxial shear"),
            x_label: "deviatoric strain ε_q = ε_yy − ε_xx".into(),
            panels,
            columns: 2,
            x_log: false,
        };
    }
    let series = |f: &dyn Fn(&Sample) -> f64| -> Vec<(f64, f64)> {
        samples.iter().map(|s| (s.step as f64, f(s))).collect()
    };
    Figure {
        title: format!("{head}: compaction"),
        x_label: "step".into(),
        panels: vec![
            Panel {
                y_label: "packing fraction ρ".into(),
                curves: vec![curve("ρ", series(&|s| s.gauges.packing_fraction))],
                ..Panel::default()
            },
            Panel {
                y_label: "coordination".into(),
                curves: coordination(series(&|s| s.gauges.z), series(&|s| s.gauges.zc)),
                ..Panel::default()
            },
            Panel {
                y_label: "sin φ".into(),
                curves: vec![
                    curve("contacts", series(&|s| s.gauges.sin_phi)),
                    curve("walls", series(&|s| s.gauges.sin_phi_walls)),
                ],
                ..Panel::default()
            },
            Panel {
                y_label: "log10 kinetic energy".into(),
                curves: vec![curve(
                    "E_k",
                    series(&|s| s.gauges.kinetic_energy.max(1e-300).log10()),
                )],
                ..Panel::default()
            },
        ],
        columns: 2,
        x_log: false,
    }
}

/// The centred running mean of `points` over `window` consecutive points (fewer at the
/// ends), non-finite points left out. By index, not by x: the strain of a noisy shear's
/// first samples need not grow monotonically.
fn running_mean(points: &[(f64, f64)], window: usize) -> Vec<(f64, f64)> {
    let finite: Vec<(f64, f64)> = points
        .iter()
        .copied()
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .collect();
    let mut prefix = vec![0.0];
    for &(_, y) in &finite {
        prefix.push(prefix.last().unwrap_or(&0.0) + y);
    }
    let half = window / 2;
    (0..finite.len())
        .map(|i| {
            let lo = i.saturating_sub(half);
            let hi = (i + half + 1).min(finite.len());
            (finite[i].0, (prefix[hi] - prefix[lo]) / (hi - lo) as f64)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::running_mean;

    #[test]
    fn the_running_mean_of_an_alternating_series_is_its_mean() {
        let pts: Vec<(f64, f64)> = (0..200)
            .map(|i| (i as f64 * 0.01, if i % 2 == 0 { 1.0 } else { -1.0 }))
            .collect();
        let m = running_mean(&pts, 21);
        assert_eq!(m.len(), pts.len());
        for &(_, y) in &m[20..180] {
            assert!(y.abs() <= 1.0 / 20.0 + 1e-12, "{y}");
        }
        // A constant stays itself, to the ends.
        let c: Vec<(f64, f64)> = (0..50).map(|i| (i as f64, 0.3)).collect();
        assert!(
            running_mean(&c, 5)
                .iter()
                .all(|&(_, y)| (y - 0.3).abs() < 1e-12)
        );
    }
}
