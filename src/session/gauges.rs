//! Reading `gauges.csv` back: the rows a [`super::Recorder`] wrote, as [`Gauges`] and
//! [`Strains`] values with their step and time.
//!
//! The file is the one described in the module docs ([`super::GAUGES_HEADER`]); its
//! numbers are Rust's shortest round-trip form, so they read back bit for bit. A row
//! that does not parse (a crash can leave the last one half written) ends the table:
//! the rows before it are kept and [`GaugeTable::warning`] names the file and line.
//! This module computes no gauges.

use super::{FileAction, GAUGES_FILE, GAUGES_HEADER, SessionError, io_err};
use crate::math::Real;
use crate::measure::{Gauges, Strains};
use std::path::Path;

/// One recorded sample.
#[derive(Clone, Debug, PartialEq)]
pub struct GaugeRow {
    /// Steps done when it was measured.
    pub step: u64,
    /// Simulated time (t0).
    pub time: Real,
    /// The gauges.
    pub gauges: Gauges,
    /// The strains since the phase in progress started.
    pub strains: Strains,
}

/// The rows of a session's `gauges.csv`, in file order (steps never decrease).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GaugeTable {
    /// The good rows.
    pub rows: Vec<GaugeRow>,
    /// Set if a row did not parse: which file and line, and why; the rows after it are
    /// ignored.
    pub warning: Option<String>,
}

impl GaugeTable {
    /// The row recorded at `step`, if there is one (the last one if several).
    pub fn at(&self, step: u64) -> Option<&GaugeRow> {
        let end = self.rows.partition_point(|r| r.step <= step);
        self.rows[..end].last().filter(|r| r.step == step)
    }

    /// The rows with `from < step ≤ to`, in order.
    pub fn between(&self, from: u64, to: u64) -> &[GaugeRow] {
        let a = self.rows.partition_point(|r| r.step <= from);
        let b = self.rows.partition_point(|r| r.step <= to);
        &self.rows[a..b.max(a)]
    }
}

/// Reads `gauges.csv` of the session folder `dir`. Errors: the file is missing or
/// unreadable, or its header is neither [`GAUGES_HEADER`] nor the older names of the
/// same columns (another format).
pub fn read_gauges(dir: &Path) -> Result<GaugeTable, SessionError> {
    let file = dir.join(GAUGES_FILE);
    let text = match std::fs::read_to_string(&file) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(SessionError::Missing { file });
        }
        Err(e) => return Err(io_err(&file, FileAction::Read)(e)),
    };
    let mut lines = text.lines();
    let header = lines.next().unwrap_or("");
    if header.trim_end() != GAUGES_HEADER && header.trim_end() != super::recorder::GAUGES_HEADER_V1
    {
        return Err(SessionError::GaugesHeader { file });
    }
    let mut table = GaugeTable::default();
    for (i, line) in lines.enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let previous = table.rows.last().map_or(0, |r| r.step);
        match parse_row(line) {
            Ok(row) if row.step >= previous => table.rows.push(row),
            Ok(row) => {
                table.warning = Some(format!(
                    "session gauges '{}' line {}: step {} is below the previous row's {previous}; ignoring it and the rows after it",
                    file.display(),
                    i + 2,
                    row.step
                ));
                break;
            }
            Err(why) => {
                table.warning = Some(format!(
                    "session gauges '{}' line {}: {why}; ignoring it and the rows after it",
                    file.display(),
                    i + 2
                ));
                break;
            }
        }
    }
    Ok(table)
}

/// Number of columns of a row.
const COLUMNS: usize = 28;

fn parse_row(line: &str) -> Result<GaugeRow, String> {
    let cells: Vec<&str> = line.trim_end().split(',').collect();
    if cells.len() != COLUMNS {
        return Err(format!(
            "{} columns where the header has {COLUMNS}",
            cells.len()
        ));
    }
    let num = |i: usize| -> Result<Real, String> {
        cells[i]
            .parse::<Real>()
            .map_err(|_| format!("column {} is '{}', not a number", i + 1, cells[i]))
    };
    let step = cells[0]
        .parse::<u64>()
        .map_err(|_| format!("step is '{}', not a whole number", cells[0]))?;
    let mobilization = if cells[17].is_empty() {
        None
    } else {
        Some(num(17)?)
    };
    Ok(GaugeRow {
        step,
        time: num(1)?,
        gauges: Gauges {
            stress: [num(2)?, num(3)?, num(4)?, num(5)?],
            wall_stress: (num(6)?, num(7)?),
            principal: (num(8)?, num(9)?),
            sin_phi: num(10)?,
            sin_phi_walls: num(11)?,
            packing_fraction: num(12)?,
            z: num(13)?,
            z_with_walls: num(14)?,
            zc: num(15)?,
            rattler_fraction: num(16)?,
            mobilization,
            kinds: [num(18)?, num(19)?, num(20)?, num(21)?, num(22)?],
            kinetic_energy: num(23)?,
        },
        strains: Strains {
            xx: num(24)?,
            yy: num(25)?,
            q: num(26)?,
            v: num(27)?,
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(step: u64, sin_phi: Real) -> String {
        let mut cells = vec![step.to_string(), "0.5".into()];
        cells.extend((2..COLUMNS).map(|i| match i {
            10 => format!("{sin_phi:?}"),
            17 => String::new(),
            _ => format!("{:?}", i as Real * 0.1),
        }));
        cells.join(",")
    }

    fn folder(name: &str, body: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("grains-gauges-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(d.join(GAUGES_FILE), body).unwrap();
        d
    }

    #[test]
    fn rows_read_back_exactly_and_are_found_by_step() {
        let body = format!(
            "{GAUGES_HEADER}\n{}\n{}\n{}\n",
            row(0, 0.0),
            row(50, 0.1 + 0.2),
            row(100, 1.0 / 3.0)
        );
        let d = folder("ok", &body);
        let t = read_gauges(&d).unwrap();
        assert_eq!(t.rows.len(), 3);
        assert!(t.warning.is_none());
        assert_eq!(t.at(50).unwrap().gauges.sin_phi, 0.1 + 0.2);
        assert_eq!(t.at(100).unwrap().gauges.sin_phi, 1.0 / 3.0);
        assert_eq!(t.at(100).unwrap().gauges.mobilization, None);
        assert_eq!(t.at(100).unwrap().strains.v, 2.7);
        assert!(t.at(75).is_none());
        let steps: Vec<u64> = t.between(0, 100).iter().map(|r| r.step).collect();
        assert_eq!(steps, vec![50, 100]);
        assert!(t.between(100, 50).is_empty());
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_torn_last_row_is_a_warning_and_a_foreign_header_an_error() {
        let full = row(50, 0.25);
        let body = format!(
            "{GAUGES_HEADER}\n{}\n{}",
            row(0, 0.0),
            &full[..full.len() / 2]
        );
        let d = folder("torn", &body);
        let t = read_gauges(&d).unwrap();
        assert_eq!(t.rows.len(), 1);
        let w = t.warning.unwrap();
        assert!(w.contains("gauges.csv") && w.contains("line 3"), "{w}");
        std::fs::write(d.join(GAUGES_FILE), "a,b,c\n1,2,3\n").unwrap();
        let e = read_gauges(&d).unwrap_err().to_string();
        assert!(e.contains("gauges.csv") && e.contains("header"), "{e}");
        std::fs::remove_dir_all(&d).unwrap();
    }
}
