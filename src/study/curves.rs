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
        "{} — {} η = {}, N = {}, {}",
        scene.name,
        scene.family.name(),
        scene.eta,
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
        let mut panels = vec![Panel {
            y_label: "sin φ".into(),
            curves: vec![
                curve("contacts", series(&|s| Some(s.gauges.sin_phi))),
                curve("walls", series(&|s| Some(s.gauges.sin_phi_walls))),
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
