//! Recording a session: creates the folder, writes the manifest atomically, appends
//! records to the log (synced at every frame) and gauge rows to the table.

use super::log::{RecordRef, encode};
use super::{
    FileAction, GAUGES_FILE, LOG_FILE, Manifest, Replayable, SessionError, io_err, state_hash,
    sync_dir,
};
use crate::contact::ContactSet;
use crate::math::Real;
use crate::measure::{Gauges, Strains};
use crate::sim::{Action, ActivePhase};
use crate::world::World;
use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// The header line of `gauges.csv` (without the newline).
pub const GAUGES_HEADER: &str = "step,time,sigma_xx,sigma_xy,sigma_yx,sigma_yy,sigma_xx_walls,sigma_yy_walls,sigma1,sigma2,sin_phi,sin_phi_walls,packing_fraction,z,z_with_walls,zc,rattler_fraction,mobilization,kind_point,kind_side_to_side,kind_simple,kind_double,kind_triple,kinetic_energy,eps_xx,eps_yy,eps_q,eps_v";

/// The header of `gauges.csv` in sessions recorded before the columns took the names
/// of `metrics.csv` (the same columns in the same order; still read).
pub const GAUGES_HEADER_V1: &str = "step,time,sxx,sxy,syx,syy,wall_sxx,wall_syy,s1,s2,sin_phi,sin_phi_walls,packing_fraction,z,z_with_walls,zc,rattler_fraction,mobilization,kind_point,kind_side_to_side,kind_simple,kind_double,kind_triple,kinetic_energy,eps_xx,eps_yy,eps_q,eps_v";

/// Writes one session folder. Records must come in step order (steps never
/// decrease). Dropping a recorder without [`Recorder::finish`] loses nothing that was
/// synced at a frame: the log and the gauges are synced there.
#[derive(Debug)]
pub struct Recorder {
    dir: PathBuf,
    log_path: PathBuf,
    log: File,
    gauges_path: PathBuf,
    gauges: BufWriter<File>,
    last_step: u64,
    records: usize,
    frames: usize,
    bytes: u64,
}

impl Recorder {
    /// Creates the session folder `dir` (and its parents) with `manifest`, an empty
    /// log and a gauge table holding its header. Refuses a folder that already holds
    /// files, so a session is never overwritten.
    pub fn create(dir: &Path, manifest: &Manifest) -> Result<Recorder, SessionError> {
        if let Ok(mut entries) = std::fs::read_dir(dir)
            && entries.next().is_some()
        {
            return Err(SessionError::Exists(dir.to_path_buf()));
        }
        std::fs::create_dir_all(dir).map_err(io_err(dir, FileAction::CreateFolder))?;
        let log_path = dir.join(LOG_FILE);
        let gauges_path = dir.join(GAUGES_FILE);
        let create = |p: &Path| {
            OpenOptions::new()
                .append(true)
                .create_new(true)
                .open(p)
                .map_err(io_err(p, FileAction::Create))
        };
        let log = create(&log_path)?;
        let mut gauges = BufWriter::new(create(&gauges_path)?);
        writeln!(gauges, "{GAUGES_HEADER}").map_err(io_err(&gauges_path, FileAction::Write))?;
        gauges
            .flush()
            .map_err(io_err(&gauges_path, FileAction::Write))?;
        manifest.write(dir)?;
        sync_dir(dir)?;
        Ok(Recorder {
            dir: dir.to_path_buf(),
            log_path,
            log,
            gauges_path,
            gauges,
            last_step: 0,
            records: 0,
            frames: 0,
            bytes: 0,
        })
    }

    /// The session folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Records written so far.
    pub fn records(&self) -> usize {
        self.records
    }

    /// Frames written so far.
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// Bytes of log written so far.
    pub fn log_bytes(&self) -> u64 {
        self.bytes
    }

    /// Appends an action applied when the simulation had done `step` steps.
    pub fn record_action(&mut self, step: u64, action: &Action) -> Result<(), SessionError> {
        self.append(step, &RecordRef::Action { step, action })
    }

    /// Appends the full state after `step` steps and syncs the log and the gauges to
    /// disk; returns the frame's state hash.
    pub fn record_frame(
        &mut self,
        step: u64,
        world: &World,
        contacts: &ContactSet,
        phase: Option<&ActivePhase>,
    ) -> Result<u64, SessionError> {
        let hash = state_hash(world, contacts);
        self.append(
            step,
            &RecordRef::Frame {
                step,
                state_hash: hash,
                world,
                contacts,
                phase,
            },
        )?;
        self.frames += 1;
        self.sync()?;
        Ok(hash)
    }

    /// Appends the state of `sim` at its current step as a frame (see
    /// [`Recorder::record_frame`]).
    pub fn record_state<S: Replayable>(&mut self, sim: &S) -> Result<u64, SessionError> {
        self.record_frame(sim.current_step(), sim.world(), sim.contacts(), sim.phase())
    }

    /// Appends one gauge row (`time` in t0, strains since the phase started). Rows are
    /// written through a buffer and reach the disk at the next frame or at `finish`.
    pub fn record_gauges(
        &mut self,
        step: u64,
        time: Real,
        g: &Gauges,
        strains: &Strains,
    ) -> Result<(), SessionError> {
        let mut row = format!("{step},{time:?}");
        let mut put = |x: Real| row.push_str(&format!(",{x:?}"));
        g.stress.iter().for_each(|&x| put(x));
        put(g.wall_stress.0);
        put(g.wall_stress.1);
        put(g.principal.0);
        put(g.principal.1);
        put(g.sin_phi);
        put(g.sin_phi_walls);
        put(g.packing_fraction);
        put(g.z);
        put(g.z_with_walls);
        put(g.zc);
        put(g.rattler_fraction);
        match g.mobilization {
            Some(m) => put(m),
            None => row.push(','),
        }
        let mut put = |x: Real| row.push_str(&format!(",{x:?}"));
        g.kinds.iter().for_each(|&x| put(x));
        put(g.kinetic_energy);
        put(strains.xx);
        put(strains.yy);
        put(strains.q);
        put(strains.v);
        row.push('\n');
        self.gauges
            .write_all(row.as_bytes())
            .map_err(io_err(&self.gauges_path, FileAction::Write))
    }

    /// Flushes and syncs everything; the session is complete.
    pub fn finish(mut self) -> Result<(), SessionError> {
        self.sync()
    }

    fn append(&mut self, step: u64, record: &RecordRef<'_>) -> Result<(), SessionError> {
        if step < self.last_step {
            return Err(SessionError::StepBackwards {
                file: self.log_path.clone(),
                step,
                previous: self.last_step,
            });
        }
        let bytes = encode(record).map_err(|message| SessionError::Encode {
            file: self.log_path.clone(),
            message,
        })?;
        // One write per record: the log only ever ends inside the last record.
        self.log
            .write_all(&bytes)
            .map_err(io_err(&self.log_path, FileAction::Write))?;
        self.last_step = step;
        self.records += 1;
        self.bytes += bytes.len() as u64;
        Ok(())
    }

    fn sync(&mut self) -> Result<(), SessionError> {
        self.log
            .sync_data()
            .map_err(io_err(&self.log_path, FileAction::Sync))?;
        self.gauges
            .flush()
            .map_err(io_err(&self.gauges_path, FileAction::Write))?;
        self.gauges
            .get_ref()
            .sync_data()
            .map_err(io_err(&self.gauges_path, FileAction::Sync))
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        // Best effort: buffered gauge rows reach the file even without `finish`.
        let _ = self.gauges.flush();
    }
}
