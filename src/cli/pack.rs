//! `grains pack`: reference disk deposit, inscription of a family, optional picture.

use super::{CliError, count_arg, eta_arg, family_arg, positive_arg};
use crate::draw::PackingView;
use crate::math::Vec2;
use crate::packing::{DEFAULT_RMIN, default_width, deposit, inscribe, sample_radii};
use crate::render::render_packing;
use crate::shape::Family;
use clap::Args;
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `grains pack`.
#[derive(Debug, Args)]
pub struct PackArgs {
    /// Family: disk, A|trimer, B|rounded-rectangle, C|truncated-triangle, D|elongated-hexagon.
    #[arg(long, value_parser = family_arg, default_value = "disk")]
    pub family: Family,
    /// Shape parameter η (a number, or eta0); default: the family's usual value.
    #[arg(long, value_parser = eta_arg, allow_hyphen_values = true)]
    pub eta: Option<f64>,
    /// Number of particles.
    #[arg(short = 'n', long = "particles", value_parser = count_arg, default_value = "1000")]
    pub n: usize,
    /// Seed of the radii and the orientations.
    #[arg(long, default_value_t = 1, allow_hyphen_values = true)]
    pub seed: u64,
    /// Smallest radius Rmin (length; Rmax = 3 Rmin). Default: 1/(3 ln 3), so that the
    /// mean diameter is 1.
    // Regression: without allow_hyphen_values, `--rmin -1` was rejected as an unknown
    // argument (with clap's usage lines) instead of naming the value and the rule.
    #[arg(long, value_parser = positive_arg, allow_hyphen_values = true)]
    pub rmin: Option<f64>,
    /// Write a picture of the packing to this PNG file.
    #[arg(long)]
    pub png: Option<PathBuf>,
    /// Width of the picture in pixels.
    #[arg(long, default_value_t = 1200)]
    pub width_px: u32,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Runs `grains pack`.
pub fn run(a: PackArgs) -> Result<(), CliError> {
    let eta = a.eta.unwrap_or(a.family.default_eta());
    // Validate the shape before the (possibly long) deposit.
    crate::shape::Shape::new(a.family, eta, 1.0)?;
    let rmin = a.rmin.unwrap_or(DEFAULT_RMIN);
    let t0 = Instant::now();
    let radii = sample_radii(a.n, rmin, a.seed)?;
    let reference = deposit(&radii, default_width(&radii))?;
    let deposit_s = t0.elapsed().as_secs_f64();
    let packing = inscribe(&reference, a.family, eta, a.seed)?;
    if let Some(path) = &a.png {
        let view = PackingView {
            shapes: &packing.shapes,
            centres: &packing.centres,
            angles: &packing.angles,
            frame_min: Vec2::zeros(),
            frame_max: Vec2::new(packing.width, packing.height),
        };
        render_packing(&view, a.width_px)?.save_png(path)?;
    }
    if a.json {
        let v = serde_json::json!({
            "family": a.family.name(),
            "eta": eta,
            "n": reference.len(),
            "seed": a.seed,
            "rmin": rmin,
            "rmax": 3.0 * rmin,
            "box_width": reference.width,
            "box_height": reference.height,
            "deposit_packing_fraction": reference.packing_fraction(),
            "shape_packing_fraction": packing.packing_fraction(),
            "deposit_seconds": deposit_s,
            "png": a.png.as_ref().map(|p| p.display().to_string()),
        });
        println!("{v}");
    } else {
        println!(
            "{} particles of {} ({}) at η = {:.5}, seed {}",
            reference.len(),
            a.family.name(),
            a.family.letter(),
            eta,
            a.seed
        );
        println!(
            "box {:.3} × {:.3} (width × height of the deposit, unit: mean diameter)",
            reference.width, reference.height
        );
        println!(
            "packing fraction of the disk deposit {:.4}; of the inscribed shapes {:.4}",
            reference.packing_fraction(),
            packing.packing_fraction()
        );
        println!("deposit took {:.3} s", deposit_s);
        if let Some(p) = &a.png {
            println!("picture written to {}", p.display());
        }
    }
    Ok(())
}
