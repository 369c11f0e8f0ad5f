//! `grains pack`: reference disk deposit, inscription of a family, optional picture.
//!
//! A deposit has no forces, so its picture can only be coloured by family or by the
//! number of contacts of the reference disks (the circumscribing circles: for disks
//! these are the particles' contacts; for other families the inscribed shapes mostly
//! do not touch until they are compacted).

use super::{CliError, count_arg, eta_arg, family_arg, positive_arg};
use crate::draw::{Caption, ColourMode, Overlay, PackingView};
use crate::math::{Real, Vec2};
use crate::packing::{DEFAULT_RMIN, DiskPacking, default_width, deposit, inscribe, sample_radii};
use crate::render::{RenderOptions, render_packing};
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
    #[arg(long, default_value_t = 1, allow_hyphen_values = true, value_parser = super::seed_arg)]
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
    /// Width of the picture in pixels (16 to 16384).
    #[arg(long, default_value_t = 1200, value_parser = clap::value_parser!(u32).range(16..=16384))]
    pub width_px: u32,
    /// Colouring of the picture: family, or contacts (number of contacts of each
    /// reference disk, walls included).
    #[arg(long, value_parser = pack_mode_arg, default_value = "family")]
    pub mode: ColourMode,
    /// Leave out the caption above the picture.
    #[arg(long)]
    pub no_caption: bool,
    /// Leave out the legend below the picture.
    #[arg(long)]
    pub no_legend: bool,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
    /// Overwrite output files that already exist (without it they are refused before
    /// any work starts).
    #[arg(long)]
    pub force: bool,
}

/// The colour modes that mean something for a deposit without forces.
fn pack_mode_arg(s: &str) -> Result<ColourMode, String> {
    match s.parse::<ColourMode>()? {
        m @ (ColourMode::Family | ColourMode::Contacts) => Ok(m),
        m => Err(format!(
            "colour mode '{}' needs forces, which a deposit does not have: allowed family, contacts",
            m.name()
        )),
    }
}

/// Relative gap below which two reference disks (or a disk and the floor or a side
/// wall) count as touching: the deposit places disks in exact contact up to rounding
/// (about 1e-12), and the next closest pairs are orders of magnitude farther apart.
const TOUCH_TOLERANCE: Real = 1e-7;

/// Number of contacts of every reference disk: other disks whose gap is below
/// `TOUCH_TOLERANCE (Ri + Rj)`, plus the floor and the side walls within
/// `TOUCH_TOLERANCE Ri`. A sweep along x keeps it near-linear in the number of disks.
fn deposit_contacts(d: &DiskPacking) -> Vec<u32> {
    let n = d.len();
    let mut counts = vec![0u32; n];
    let rmax = d.radii.iter().cloned().fold(0.0, Real::max);
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&i, &j| d.centres[i].x.total_cmp(&d.centres[j].x));
    for (k, &i) in order.iter().enumerate() {
        let (ci, ri) = (d.centres[i], d.radii[i]);
        for &j in &order[k + 1..] {
            let cj = d.centres[j];
            if cj.x - ci.x > 2.0 * rmax * (1.0 + TOUCH_TOLERANCE) {
                break;
            }
            let sum = ri + d.radii[j];
            if (cj - ci).norm() - sum <= TOUCH_TOLERANCE * sum {
                counts[i] += 1;
                counts[j] += 1;
            }
        }
        let tol = TOUCH_TOLERANCE * ri;
        let walls = [ci.y - ri, ci.x - ri, d.width - ci.x - ri];
        counts[i] += walls.iter().filter(|&&g| g <= tol).count() as u32;
    }
    counts
}

/// Runs `grains pack`.
pub fn run(a: PackArgs) -> Result<(), CliError> {
    let eta = a.eta.unwrap_or(a.family.default_eta());
    // Validate the shape before the (possibly long) deposit.
    crate::shape::Shape::new(a.family, eta, 1.0)?;
    let rmin = a.rmin.unwrap_or(DEFAULT_RMIN);
    crate::limits::RMIN
        .check(rmin)
        .map_err(|e| super::out_of_range("--rmin", e))?;
    if let Some(p) = &a.png {
        super::output::file("--png", p, a.force)?;
    }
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
        let contacts = (a.mode == ColourMode::Contacts).then(|| deposit_contacts(&reference));
        let overlay = Overlay {
            contacts: contacts.as_deref(),
            contacts_label: Some("contacts per reference disk, walls included"),
            ..Overlay::default()
        };
        let caption = (!a.no_caption).then(|| Caption {
            family: Some(a.family),
            eta: (a.family != Family::Disk).then_some(eta),
            particles: Some(packing.shapes.len()),
            rho: Some(packing.packing_fraction()),
            note: Some(format!("geometric deposit, seed {}", a.seed)),
            ..Caption::default()
        });
        let options = RenderOptions {
            width_px: a.width_px,
            mode: a.mode,
            caption,
            legend: !a.no_legend,
            ..RenderOptions::default()
        };
        render_packing(&view, &overlay, &options)?.save_png(path)?;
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
