//! What `grains replay` writes from a session's frames: one frame as a picture or VTK
//! (`--png`, `--vtk`, `--vtk-outlines`), every frame as an animated GIF (`--gif`) or as a
//! ParaView time series (`--vtk-series`). Frames are restored as recorded, with the
//! settings the log's actions set before them; the options are parsed and the outputs
//! checked in `replay`'s `run`.

use super::{ReplayArgs, fresh};
use crate::cli::CliError;
use crate::cli::progress::Progress;
use crate::draw::Overlay;
use crate::render::{RenderOptions, render_rgba};
use crate::session::{self, SessionReader, Visit, walk};
use crate::sim::Simulation;
use std::ops::ControlFlow;
use std::path::Path;

/// The session's frame count, or the error that it has none to `what` (draw, export).
fn frame_count(reader: &SessionReader, what: &str) -> Result<usize, CliError> {
    match reader.frames().len() {
        0 => Err(CliError::Usage(format!(
            "session log '{}' holds no frame to {what}",
            reader.log_path().display()
        ))),
        n => Ok(n),
    }
}

/// Resumes a fresh simulation at a recorded frame (so its contact forces come from the
/// method and time step in force then) and writes the picture and VTK of that state.
pub(super) fn frame_snapshot(reader: &SessionReader, a: &ReplayArgs) -> Result<(), CliError> {
    let frames = frame_count(reader, "draw")?;
    let k = a.frame.unwrap_or(frames - 1);
    if k >= frames {
        return Err(CliError::Usage(format!(
            "--frame {k} is not in the session: it has frames 0 to {}",
            frames - 1
        )));
    }
    let mut sim = fresh(reader)?;
    let step = session::resume_from(reader, k, &mut sim)?;
    let g = sim.gauges();
    let snap = sim.snapshot();
    let forces = sim.contact_forces().to_vec();
    let caption = crate::draw::state_caption(
        &crate::app::snapshot_facts(&snap),
        &g,
        format!("session {}, frame {k}, step {step}", reader.dir().display()),
    );
    let title = format!("grains replay: {}", caption.items().join(", "));
    let options = RenderOptions {
        mode: a.mode,
        caption: Some(caption),
        ..RenderOptions::default()
    };
    let out = crate::cli::snapshot::Outputs {
        png: a.png.as_deref().map(|p| (p, options)),
        vtk: a.vtk.as_deref(),
        vtk_outlines: a.vtk_outlines.as_deref(),
        title,
    };
    crate::cli::snapshot::write_outputs(sim.world(), sim.contacts(), &forces, &sim.network, &out)?;
    if let Some(p) = &a.png {
        println!(
            "picture of frame {k} (step {step}) written to {}",
            p.display()
        );
    }
    if let Some(p) = &a.vtk {
        println!("VTK of frame {k} (step {step}) written to {}", p.display());
    }
    Ok(())
}

/// Visits every frame in order with the simulation holding that frame's state and the
/// settings (method, knobs, family) the logged actions set before it.
fn each_frame(
    reader: &SessionReader,
    sim: &mut Simulation,
    mut f: impl FnMut(&mut Simulation, usize) -> Result<(), CliError>,
) -> Result<(), CliError> {
    walk(reader, sim, 0..reader.entries().len(), false, |sim, v| {
        if let Visit::Frame(info) = v {
            let fr = reader.frame(info.index)?;
            sim.restore(fr.world, fr.contacts, fr.phase);
            f(sim, info.index)?;
        }
        Ok::<_, CliError>(ControlFlow::Continue(()))
    })?;
    Ok(())
}

/// Every frame as a ParaView time series in `dir`: one legacy VTK file per frame (its
/// state and contact forces, as `--vtk` writes one), `session.pvd` listing them with
/// their simulated times, and `session.vtk.series` (the same list in the JSON form
/// ParaView also reads for legacy files).
pub(super) fn vtk_series(
    reader: &SessionReader,
    dir: &Path,
    force: bool,
    json: bool,
) -> Result<(), CliError> {
    let total = frame_count(reader, "export")?;
    crate::cli::output::folder(
        "--vtk-series",
        dir,
        &["session.pvd", "session.vtk.series", "frame_00000.vtk"],
        force,
    )?;
    let mut progress = Progress::new(
        !json,
        || indicatif::ProgressBar::new(total as u64),
        "VTK [{elapsed_precise}] {wide_bar} {pos}/{len} frames",
        indicatif::ProgressStyle::default_bar(),
        None,
    );
    let mut sim = fresh(reader)?;
    let mut files: Vec<(f64, String)> = Vec::new();
    each_frame(reader, &mut sim, |sim, k| {
        let name = format!("frame_{k:05}.vtk");
        let forces = sim.contact_forces().to_vec();
        let out = crate::cli::snapshot::Outputs {
            png: None,
            vtk: Some(&dir.join(&name)),
            vtk_outlines: None,
            title: format!(
                "grains replay {}: frame {k}, step {}, t = {} t0",
                reader.dir().display(),
                sim.world().step,
                sim.world().time
            ),
        };
        crate::cli::snapshot::write_outputs(
            sim.world(),
            sim.contacts(),
            &forces,
            &sim.network,
            &out,
        )?;
        files.push((sim.world().time, name));
        progress.inc();
        Ok(())
    })?;
    progress.finish();
    let mut pvd = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n  <Collection>\n",
    );
    for (t, name) in &files {
        pvd.push_str(&format!(
            "    <DataSet timestep=\"{t}\" group=\"\" part=\"0\" file=\"{name}\"/>\n"
        ));
    }
    pvd.push_str("  </Collection>\n</VTKFile>\n");
    let series = serde_json::json!({
        "file-series-version": "1.0",
        "files": files.iter().map(|(t, name)| serde_json::json!({"name": name, "time": t})).collect::<Vec<_>>(),
    });
    for (name, text) in [
        ("session.pvd", pvd),
        ("session.vtk.series", format!("{series:#}\n")),
    ] {
        let path = dir.join(name);
        std::fs::write(&path, text).map_err(|e| {
            CliError::Render(crate::render::RenderError::WriteFile {
                path: path.display().to_string(),
                reason: e.to_string(),
            })
        })?;
    }
    if json {
        println!(
            "{}",
            serde_json::json!({"vtk_series": dir.join("session.pvd").display().to_string(), "frames": files.len()})
        );
    } else {
        println!(
            "{} frames written to {} (open {} in ParaView)",
            files.len(),
            dir.display(),
            dir.join("session.pvd").display()
        );
    }
    Ok(())
}

/// Renders frame by frame into an animated GIF (looping), with a progress bar on a
/// terminal. Every frame has the first frame's size (a GIF has one canvas): the
/// packing is fitted into it as its walls move.
pub(super) fn export_gif(
    reader: &SessionReader,
    path: &Path,
    fps: u32,
    width: u32,
    json: bool,
) -> Result<(), CliError> {
    use image::codecs::gif::{GifEncoder, Repeat};
    let total = frame_count(reader, "export")?;
    let failed = |source: image::ImageError| CliError::Gif {
        path: path.to_path_buf(),
        source,
    };
    let file = std::fs::File::create(path).map_err(|e| failed(image::ImageError::IoError(e)))?;
    let mut enc = GifEncoder::new_with_speed(std::io::BufWriter::new(file), 10);
    enc.set_repeat(Repeat::Infinite).map_err(failed)?;
    let mut progress = Progress::new(
        !json,
        || indicatif::ProgressBar::new(total as u64),
        "GIF [{elapsed_precise}] {wide_bar} {pos}/{len} frames",
        indicatif::ProgressStyle::default_bar(),
        None,
    );
    let delay = image::Delay::from_numer_denom_ms(1000, fps);
    let mut height = None;
    let mut sim = fresh(reader)?;
    each_frame(reader, &mut sim, |sim, _| {
        let s = sim.snapshot();
        let g = sim.gauges();
        let view = crate::app::snapshot_view(&s);
        let options = RenderOptions {
            width_px: width,
            height_px: height,
            caption: Some(crate::draw::state_caption(
                &crate::app::snapshot_facts(&s),
                &g,
                format!("step {}", s.step),
            )),
            legend: false,
            ..RenderOptions::default()
        };
        let img = render_rgba(&view, &Overlay::default(), &options)?;
        height.get_or_insert(img.height);
        let buf = image::RgbaImage::from_raw(img.width, img.height, img.data).ok_or_else(|| {
            failed(image::ImageError::Parameter(
                image::error::ParameterError::from_kind(
                    image::error::ParameterErrorKind::DimensionMismatch,
                ),
            ))
        })?;
        enc.encode_frame(image::Frame::from_parts(buf, 0, 0, delay))
            .map_err(failed)?;
        progress.inc();
        Ok(())
    })?;
    drop(enc);
    progress.finish();
    let bytes = std::fs::metadata(path).map(|m| m.len()).unwrap_or(0);
    if json {
        println!(
            "{}",
            serde_json::json!({"gif": path.display().to_string(), "frames": total, "fps": fps,
                "width_px": width, "height_px": height, "bytes": bytes})
        );
    } else {
        println!(
            "wrote {} ({total} frames, {width}×{} px, {fps} frames/s, {bytes} bytes)",
            path.display(),
            height.unwrap_or(0)
        );
    }
    Ok(())
}
