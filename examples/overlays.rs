//! Pictures of every colour mode on a disk deposit with **synthetic** forces, to look
//! at the renderer's overlays before a solver supplies real ones.
//!
//! The forces are not mechanics: each disk's weight (its area) is passed down, top to
//! bottom, to the disks it rests on, split equally among them and scaled by a seeded
//! factor in [0.4, 1.6) so chains form; one contact in seven is flagged side-to-side
//! only to show that style. Particle pressure is `Σ f_n ℓ / (2 A)` over its contacts
//! (ℓ the centre-to-contact distance, A its area), rattlers are disks with fewer than
//! two drawn contacts.
//!
//! `cargo run --release --example overlays -- DIR` writes `DIR/overlay-<mode>.png`
//! (default DIR: `out`).

use grains::draw::{Caption, ColourMode, ForceSegment, Overlay, PackingView};
use grains::math::{Real, Vec2};
use grains::packing::{DEFAULT_RMIN, default_width, deposit, inscribe, sample_radii};
use grains::render::{RenderOptions, render_packing};
use grains::shape::Family;
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| "out".into()));
    std::fs::create_dir_all(&dir)?;
    let radii = sample_radii(400, DEFAULT_RMIN, 1)?;
    let d = deposit(&radii, default_width(&radii))?;
    let packing = inscribe(&d, Family::Disk, 0.0, 1)?;
    let n = d.len();

    // Touching pairs (the deposit places disks in exact contact).
    let mut below: Vec<Vec<usize>> = vec![Vec::new(); n];
    for (i, supports) in below.iter_mut().enumerate() {
        for j in 0..n {
            let sum = d.radii[i] + d.radii[j];
            if i != j
                && (d.centres[i] - d.centres[j]).norm() <= sum * (1.0 + 1e-7)
                && d.centres[j].y < d.centres[i].y
            {
                supports.push(j);
            }
        }
    }
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| d.centres[b].y.total_cmp(&d.centres[a].y));
    let mut load: Vec<Real> = d.radii.iter().map(|r| r * r).collect();
    let mut forces = Vec::new();
    let mut contacts = vec![0u32; n];
    let mut moment = vec![0.0; n];
    let mut hash = 0x2545_f491_4f6c_dd1d_u64;
    let mut factor = || {
        hash ^= hash << 13;
        hash ^= hash >> 7;
        hash ^= hash << 17;
        0.4 + 1.2 * (hash >> 11) as Real / (1u64 << 53) as Real
    };
    for &i in &order {
        let ci = d.centres[i];
        let on_floor = ci.y - d.radii[i] <= 1e-7 * d.radii[i];
        let k = below[i].len() + usize::from(on_floor);
        if k == 0 {
            continue;
        }
        let share = load[i] / k as Real;
        for &j in &below[i] {
            let f = share * factor();
            load[j] += f;
            forces.push(ForceSegment {
                a: ci,
                b: d.centres[j],
                normal_force: f,
                side_to_side: forces.len() % 7 == 3,
            });
            contacts[i] += 1;
            contacts[j] += 1;
            moment[i] += f * d.radii[i];
            moment[j] += f * d.radii[j];
        }
        if on_floor {
            forces.push(ForceSegment {
                a: ci,
                b: Vec2::new(ci.x, 0.0),
                normal_force: share,
                side_to_side: false,
            });
            contacts[i] += 1;
            moment[i] += share * d.radii[i];
        }
    }
    let pressure: Vec<Real> = (0..n)
        .map(|i| moment[i] / (2.0 * packing.shapes[i].area()))
        .collect();
    let rattlers: Vec<bool> = contacts.iter().map(|&c| c < 2).collect();

    let view = PackingView {
        shapes: &packing.shapes,
        centres: &packing.centres,
        angles: &packing.angles,
        frame_min: Vec2::zeros(),
        frame_max: Vec2::new(packing.width, packing.height),
    };
    let overlay = Overlay {
        pressure: Some(&pressure),
        rattlers: Some(&rattlers),
        contacts: Some(&contacts),
        contacts_label: Some("synthetic contacts per particle"),
        forces: Some(&forces),
    };
    for mode in ColourMode::ALL {
        let options = RenderOptions {
            mode,
            caption: Some(Caption {
                family: Some(Family::Disk),
                particles: Some(n),
                rho: Some(packing.packing_fraction()),
                note: Some("synthetic forces (rendering demo, not mechanics)".into()),
                ..Caption::default()
            }),
            ..RenderOptions::default()
        };
        let path = dir.join(format!("overlay-{}.png", mode.name()));
        render_packing(&view, &overlay, &options)?.save_png(&path)?;
        println!("{}", path.display());
    }
    Ok(())
}
