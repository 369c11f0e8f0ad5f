//! `grains shape <family> --eta X [--json]`, or `grains shape --scene FILE`: a shape's
//! exact numbers (for a scene, its family and η, or its user polygon).

use super::{CliError, eta_arg, family_arg, positive_arg};
use crate::scene::Scene;
use crate::shape::{Family, Shape};
use clap::Args;
use std::path::PathBuf;

/// Arguments of `grains shape`.
#[derive(Debug, Args)]
pub struct ShapeArgs {
    /// Family: disk, A|trimer, B|rounded-rectangle, C|truncated-triangle, D|elongated-hexagon.
    #[arg(value_parser = family_arg, required_unless_present = "scene")]
    pub family: Option<Family>,
    /// The shape of a scene file instead (its family and η, or its `[packing.polygon]`).
    #[arg(long, value_name = "FILE", conflicts_with_all = ["family", "eta"])]
    pub scene: Option<PathBuf>,
    /// Shape parameter η = ΔR/R (a number, or eta0 = 1 − √3/2); default: the family's
    /// usual value (0 for disks, 0.3 for A and B, η0 for C and D).
    #[arg(long, value_parser = eta_arg, allow_hyphen_values = true)]
    pub eta: Option<f64>,
    /// Circumscribed radius R (length units; the numbers are for unit areal density).
    // Regression: without allow_hyphen_values, `--radius -1` was rejected as an unknown
    // argument with a misleading tip (`-- -1`) instead of "not a positive number".
    #[arg(long, default_value_t = 1.0, value_parser = positive_arg, allow_hyphen_values = true)]
    pub radius: f64,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Runs `grains shape`.
pub fn run(a: ShapeArgs) -> Result<(), CliError> {
    crate::limits::RADIUS
        .check(a.radius)
        .map_err(|e| super::out_of_range("--radius", e))?;
    let s = match (&a.scene, a.family) {
        (Some(file), _) => {
            let sc = Scene::from_file(file)?;
            Shape::of(sc.family, sc.eta, sc.polygon.as_ref(), a.radius)?
        }
        (None, Some(f)) => Shape::new(f, a.eta.unwrap_or(f.default_eta()), a.radius)?,
        (None, None) => return Err(CliError::Usage("give a family or --scene FILE".into())),
    };
    let vertices = match s.geometry() {
        crate::shape::Geometry::Rounded(p) => Some((p.vertices().len(), p.rounding())),
        _ => None,
    };
    if a.json {
        let v = serde_json::json!({
            "family": s.family().name(),
            "letter": s.family().letter(),
            "eta": s.eta(),
            "radius": s.circumradius(),
            "inradius": s.inradius(),
            "nu": s.nu(),
            "area": s.area(),
            "inertia": s.inertia(1.0),
            "eta_range": s.family().eta_range_text(),
            "vertices": vertices.map(|v| v.0),
            "rounding": vertices.map(|v| v.1),
        });
        println!("{v}");
    } else {
        match vertices {
            Some((n, r)) => println!(
                "{} ({}), {n} vertices, rounding radius {r:.12}  [{}]",
                s.family().name(),
                s.family().letter(),
                s.family().eta_range_text()
            ),
            None => println!(
                "{} ({}), η = {}  [valid: {}]",
                s.family().name(),
                s.family().letter(),
                s.eta(),
                s.family().eta_range_text()
            ),
        }
        println!("  R (circumscribed)  {:.12}", s.circumradius());
        println!("  inscribed radius   {:.12}", s.inradius());
        println!("  ν = area / (π R²)  {:.12}", s.nu());
        println!("  area               {:.12}", s.area());
        println!(
            "  polar moment ∫r²dA {:.12}   (moment of inertia at unit areal density)",
            s.inertia(1.0)
        );
    }
    Ok(())
}
