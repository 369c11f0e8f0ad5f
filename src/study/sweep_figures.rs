//! The figures of an η sweep, as PNGs beside `sweep.csv`: sin φ* against η; M* and
//! M_η = M(η)/M(η_min) − 1 against η; ρ_iso against η; Z* and Zc* against η; ρ_iso
//! normalised by ρ(η_min) against η − η_min with the fitted packing law; and sin φ* of
//! MD against CD where both ran. One colour and marker per family (MD drawn as rings of
//! the family's colour), a point per (family, method, η) at the mean over seeds, bars
//! from the smallest to the largest seed.
//!
//! This module only turns rows into figures; it computes no physics beyond the means
//! and the fit (`sweep::PackingFit`).

use super::sweep::{PackingFit, Point, Row, points};
use crate::render::plot::{Curve, Figure, Marker, Panel, write_png};
use crate::shape::Family;
use crate::sim::MethodKind;
use std::path::{Path, PathBuf};

/// A family's marker (and colour: its index in [`Family::ALL`]).
fn marker(f: Family) -> Marker {
    match f {
        Family::Disk => Marker::Circle,
        Family::Trimer => Marker::Triangle,
        Family::RoundedRectangle => Marker::Square,
        Family::TruncatedTriangle => Marker::Diamond,
        Family::ElongatedHexagon => Marker::Cross,
        Family::Polygon => Marker::Circle,
    }
}

fn colour(f: Family) -> usize {
    Family::ALL.iter().position(|g| *g == f).unwrap_or(0)
}

fn label(f: Family, m: MethodKind, methods: usize) -> String {
    let name = match f {
        Family::Disk => "disks".to_string(),
        _ => format!("{} {}", f.letter(), f.name()),
    };
    if methods > 1 {
        format!("{name} ({})", m.name().to_uppercase())
    } else {
        name
    }
}

/// The (family, method) series of `pts`, each a curve of markers with seed bars;
/// `y` maps a point to its plotted value and bar (None leaves it out).
/// A point's plotted value and its bar `(low, high)`, if it is plotted.
type Value = Option<(f64, (f64, f64))>;

fn series(pts: &[Point], y: &dyn Fn(&Point) -> Value) -> Vec<Curve> {
    let both = [MethodKind::Cd, MethodKind::Md]
        .iter()
        .all(|k| pts.iter().any(|p| p.method == *k));
    let methods = if both { 2 } else { 1 };
    let mut keys: Vec<(Family, MethodKind)> = Vec::new();
    for p in pts {
        if !keys.contains(&(p.family, p.method)) {
            keys.push((p.family, p.method));
        }
    }
    keys.into_iter()
        .map(|(f, m)| {
            let (points, errors) = pts
                .iter()
                .filter(|p| p.family == f && p.method == m)
                .filter_map(|p| y(p).map(|(v, bar)| ((p.eta, v), bar)))
                .unzip();
            Curve {
                label: label(f, m, methods),
                points,
                errors,
                marker: if m == MethodKind::Md {
                    Marker::Ring
                } else {
                    marker(f)
                },
                colour: Some(colour(f)),
                faint: false,
            }
        })
        .collect()
}

fn plain(p: &Point) -> Value {
    Some((p.mean, p.spread))
}

fn panel(y_label: &str, curves: Vec<Curve>) -> Panel {
    Panel {
        y_label: y_label.into(),
        curves,
        ..Panel::default()
    }
}

fn figure(title: String, x_label: &str, panels: Vec<Panel>) -> Figure {
    let columns = panels.len().min(2);
    Figure {
        title,
        x_label: x_label.into(),
        panels,
        columns,
        x_log: false,
    }
}

/// The per-family fits of the packing law to ρ_iso (CD rows first: the reference
/// method; MD only for a family without CD).
pub fn packing_fits(rows: &[Row]) -> Vec<PackingFit> {
    let rho = points(rows, "rho_iso");
    let mut fits = Vec::new();
    for f in Family::ALL {
        for m in [MethodKind::Cd, MethodKind::Md] {
            let own: Vec<&Point> = rho
                .iter()
                .filter(|p| p.family == f && p.method == m)
                .collect();
            if own.is_empty() {
                continue;
            }
            if let Some(fit) = PackingFit::of(&own) {
                fits.push(fit);
            }
            break;
        }
    }
    fits
}

/// Writes every figure into `dir` (named `<stem>.png`), `head` starting each title (N,
/// seeds); returns the files written.
pub fn write_all(rows: &[Row], head: &str, dir: &Path) -> Result<Vec<PathBuf>, String> {
    let eta = "shape parameter η";
    let mut figures: Vec<(&str, Figure)> = Vec::new();
    let sin = points(rows, "sin_phi_star");
    figures.push((
        "sin_phi_star",
        figure(
            format!("{head}: shear strength in steady shear"),
            eta,
            vec![panel(
                "sin φ* (mean over ε_yy 0.2–0.3)",
                series(&sin, &plain),
            )],
        ),
    ));
    let m = points(rows, "m_star");
    let m_eta = |p: &Point| {
        let first = m
            .iter()
            .filter(|q| q.family == p.family && q.method == p.method)
            .min_by(|a, b| a.eta.total_cmp(&b.eta))?;
        (first.mean > 0.0).then(|| {
            let r = |v: f64| v / first.mean - 1.0;
            (r(p.mean), (r(p.spread.0), r(p.spread.1)))
        })
    };
    figures.push((
        "mobilisation",
        figure(
            format!("{head}: friction mobilisation"),
            eta,
            vec![
                panel("M* = ⟨|f_t| / (μ f_n)⟩", series(&m, &plain)),
                panel("M_η = M(η) / M(η_min) − 1", series(&m, &m_eta)),
            ],
        ),
    ));
    let rho = points(rows, "rho_iso");
    figures.push((
        "packing_fraction",
        figure(
            format!("{head}: packing fraction after isotropic compaction"),
            eta,
            vec![panel("ρ_iso", series(&rho, &plain))],
        ),
    ));
    figures.push((
        "coordination",
        figure(
            format!("{head}: coordination in steady shear"),
            eta,
            vec![
                panel(
                    "Z* (force-bearing neighbours)",
                    series(&points(rows, "z_star"), &plain),
                ),
                panel(
                    "Zc* (force-bearing contacts)",
                    series(&points(rows, "zc_star"), &plain),
                ),
            ],
        ),
    ));
    figures.push(("packing_fit", fit_figure(rows, head)));
    if let Some(f) = cd_md_figure(&sin, head) {
        figures.push(("cd_vs_md", f));
    }
    let mut written = Vec::new();
    for (stem, f) in figures {
        let path = dir.join(format!("{stem}.png"));
        write_png(&f, 1200, if f.panels.len() > 2 { 900 } else { 520 }, &path)?;
        written.push(path);
    }
    Ok(written)
}

/// ρ_iso / ρ(η_min) against η − η_min, the points and the fitted law of each family.
fn fit_figure(rows: &[Row], head: &str) -> Figure {
    let rho = points(rows, "rho_iso");
    let fits = packing_fits(rows);
    let mut curves = Vec::new();
    for fit in &fits {
        let own: Vec<&Point> = rho
            .iter()
            .filter(|p| p.family == fit.family && p.method == MethodKind::Cd)
            .collect();
        let own: Vec<&Point> = if own.is_empty() {
            rho.iter().filter(|p| p.family == fit.family).collect()
        } else {
            own
        };
        let x = |p: &Point| p.eta - fit.eta_min;
        curves.push(Curve {
            label: label(fit.family, MethodKind::Cd, 1),
            points: own.iter().map(|p| (x(p), p.mean / fit.rho0)).collect(),
            errors: own
                .iter()
                .map(|p| (p.spread.0 / fit.rho0, p.spread.1 / fit.rho0))
                .collect(),
            marker: marker(fit.family),
            colour: Some(colour(fit.family)),
            faint: false,
        });
        let last = own.iter().map(|p| p.eta).fold(fit.eta_min, f64::max);
        let line: Vec<(f64, f64)> = (0..=40)
            .map(|i| fit.eta_min + (last - fit.eta_min) * i as f64 / 40.0)
            .filter_map(|e| fit.ratio(e).map(|r| (e - fit.eta_min, r)))
            .collect();
        curves.push(Curve {
            colour: Some(colour(fit.family)),
            ..Curve::line(
                format!("fit: α = {:.3}, β = {:.3}", fit.alpha, fit.beta),
                line,
            )
        });
    }
    figure(
        format!("{head}: packing fraction against the law ρ = (ν / ν₀) ρ₀ / (1 − (α x + β x²) ρ₀)"),
        "x = η − η_min",
        vec![panel("ρ_iso / ρ(η_min)", curves)],
    )
}

/// sin φ* of MD against CD, one point per (family, η) run with both, bars over seeds.
fn cd_md_figure(sin: &[Point], head: &str) -> Option<Figure> {
    let mut curves = Vec::new();
    for f in Family::ALL {
        let pairs: Vec<(&Point, &Point)> = sin
            .iter()
            .filter(|p| p.family == f && p.method == MethodKind::Cd)
            .filter_map(|c| {
                sin.iter()
                    .find(|m| m.family == f && m.method == MethodKind::Md && m.eta == c.eta)
                    .map(|m| (c, m))
            })
            .collect();
        if pairs.is_empty() {
            continue;
        }
        curves.push(Curve {
            label: label(f, MethodKind::Cd, 1),
            points: pairs.iter().map(|(c, m)| (c.mean, m.mean)).collect(),
            errors: pairs.iter().map(|(_, m)| m.spread).collect(),
            marker: marker(f),
            colour: Some(colour(f)),
            faint: false,
        });
    }
    (!curves.is_empty()).then(|| {
        figure(
            format!("{head}: the two methods, sin φ* (one point per η)"),
            "sin φ* with CD (rigid, exact Coulomb)",
            vec![Panel {
                diagonal: true,
                ..panel("sin φ* with MD (soft)", curves)
            }],
        )
    })
}
