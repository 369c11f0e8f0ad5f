//! Pictures of the model's state: a snapshot as the drawing code sees it (its
//! packing and its caption's facts) and the PNG the `p` key writes.

use super::model::{Latest, Model};
use crate::draw::{ColourMode, Highlight, PackingView, StateFacts, state_caption};
use crate::render::{RenderOptions, render_packing};
use crate::sim::Snapshot;
use std::path::{Path, PathBuf};

/// Width in pixels of the PNG that `p` writes.
pub const PNG_WIDTH: u32 = 1200;

/// The packing of a snapshot as the drawing code sees it: one conversion for the
/// explorer's view, its PNG and a replay's frames.
pub fn snapshot_view(s: &Snapshot) -> PackingView<'_> {
    PackingView {
        shapes: &s.shapes,
        centres: &s.positions,
        angles: &s.angles,
        frame_min: s.frame_min,
        frame_max: s.frame_max,
    }
}

/// What a caption says of a snapshot besides its gauges ([`crate::draw::state_caption`]
/// builds it): the one conversion for the explorer's PNG and the commands' pictures.
pub fn snapshot_facts(s: &Snapshot) -> StateFacts<'static> {
    StateFacts {
        family: s.family,
        eta: s.eta,
        particles: s.shapes.len(),
        method: s.method.name(),
        phase: s.phase.name(),
        shear_strain: (s.phase == crate::sim::PhaseName::Shear).then_some(s.strains.yy),
    }
}

/// Writes the model's current frame as `snapshot-<step>.png` in `dir`.
pub fn write_png(m: &Model, dir: &Path) -> Result<PathBuf, String> {
    png_job(m, dir)?.write()
}

/// What [`PngJob::write`] needs of the model, owned, so that the picture can be painted
/// and written on another thread while the explorer goes on.
#[derive(Debug)]
pub struct PngJob {
    latest: Latest,
    selected: Option<usize>,
    colour: ColourMode,
    note: String,
    /// Where the picture goes: `snapshot-<step>.png` in the directory asked for.
    pub path: PathBuf,
}

/// The model's current frame as a job for `snapshot-<step>.png` in `dir`.
pub fn png_job(m: &Model, dir: &Path) -> Result<PngJob, String> {
    let Some(l) = &m.latest else {
        return Err("nothing to draw yet".into());
    };
    let s = &l.snapshot;
    let note = match (&m.replay, l.position) {
        (Some(r), Some(p)) => format!(
            "session {}, frame {}, step {}",
            r.dir.display(),
            p.index,
            s.step
        ),
        _ => format!("step {}", s.step),
    };
    Ok(PngJob {
        latest: l.clone(),
        selected: m.selected,
        colour: m.colour,
        note,
        path: dir.join(format!("snapshot-{}.png", s.step)),
    })
}

impl PngJob {
    /// Paints the picture and writes it.
    pub fn write(&self) -> Result<PathBuf, String> {
        let l = &self.latest;
        let s = &l.snapshot;
        let view = snapshot_view(s);
        // The explorer's colours and selection, as on the screen (family colours when
        // the state came without its contacts).
        let segments = self
            .selected
            .map(|i| super::inspect::contact_segments(l, i))
            .unwrap_or_default();
        let mut overlay = l.overlay.as_ref().map(|o| o.overlay()).unwrap_or_default();
        overlay.highlight = self.selected.map(|particle| Highlight {
            particle,
            contacts: &segments,
        });
        let mode = if overlay.check(&view, self.colour).is_ok() {
            self.colour
        } else {
            ColourMode::Family
        };
        let options = RenderOptions {
            width_px: PNG_WIDTH,
            mode,
            caption: Some(state_caption(
                &snapshot_facts(s),
                &l.gauges,
                self.note.clone(),
            )),
            ..RenderOptions::default()
        };
        render_packing(&view, &overlay, &options)
            .and_then(|p| p.save_png(&self.path))
            .map_err(|e| e.to_string())?;
        Ok(self.path.clone())
    }
}
