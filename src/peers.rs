//! Disk packings in the plain-text format other programs are timed on, so that grains
//! can be timed on exactly the same contacts (`grains bench --packing FILE`).
//!
//! The format: a first line `N Lx phi Ly` (count, box width, packing fraction, box
//! height; the box's lower corner at the origin), then one line `x y r` per disk. Blank
//! lines and lines starting with `#` are skipped. [`read`] checks the header against the
//! disks (the count, and φ against the disks' area to 1 %) and refuses radii ≤ 0, disks
//! outside the box and overlapping disks, each with one line naming the line of the file.
//! Such packings come from soft, jammed simulations, so overlaps and wall penetrations up
//! to [`OVERLAP_TOLERANCE`] of the smaller radius are accepted as the contacts they are.
//!
//! [`PeerPacking::world`] rescales lengths to grains' unit, the mean diameter ⟨d⟩ = 1,
//! and builds a world of disks at rest inside fixed walls on the box. It does no
//! dynamics: what drives the walls is the caller's choice.

use crate::math::{PI, Real, Vec2};
use crate::shape::{Family, Shape};
use crate::world::World;
use std::path::{Path, PathBuf};

/// Largest overlap of two disks, or of a disk with the box, accepted as a contact of a
/// soft jammed packing, as a fraction of the smaller radius.
pub const OVERLAP_TOLERANCE: Real = 0.01;

/// A packing read from a file, in the file's own length unit.
#[derive(Clone, Debug, PartialEq)]
pub struct PeerPacking {
    /// Box width.
    pub width: Real,
    /// Box height.
    pub height: Real,
    /// The packing fraction the header states.
    pub phi: Real,
    /// Disk centres.
    pub centres: Vec<Vec2>,
    /// Disk radii.
    pub radii: Vec<Real>,
}

/// Why a packing file was refused: the file, the line (1-based, 0 for the file as a
/// whole) and what is wrong with it.
#[derive(Debug, thiserror::Error)]
pub enum PeersError {
    /// The file could not be read.
    #[error("cannot read packing '{}'", .0.display())]
    Read(PathBuf, #[source] std::io::Error),
    /// A line of the file is wrong.
    #[error("packing '{}', line {line}: {problem}", .file.display())]
    Line {
        /// The file.
        file: PathBuf,
        /// The line (1-based).
        line: usize,
        /// What is wrong and what is allowed.
        problem: String,
    },
    /// The file as a whole does not hold together.
    #[error("packing '{}': {problem}", .file.display())]
    File {
        /// The file.
        file: PathBuf,
        /// What is wrong and what is allowed.
        problem: String,
    },
}

/// Reads and checks a packing file (see the module docs).
pub fn read(path: &Path) -> Result<PeerPacking, PeersError> {
    let text = std::fs::read_to_string(path).map_err(|e| PeersError::Read(path.into(), e))?;
    parse(&text, path)
}

/// Parses and checks the text of a packing file named `file` (for the messages).
pub fn parse(text: &str, file: &Path) -> Result<PeerPacking, PeersError> {
    let line_err = |line: usize, problem: String| PeersError::Line {
        file: file.into(),
        line,
        problem,
    };
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let (hl, header) = lines.next().ok_or_else(|| PeersError::File {
        file: file.into(),
        problem: "it is empty; expected a first line 'N Lx phi Ly'".into(),
    })?;
    let fields = numbers(header).ok_or_else(|| {
        line_err(
            hl,
            format!("'{header}' is not a header; expected four numbers 'N Lx phi Ly'"),
        )
    })?;
    let [n, width, phi, height] = fields[..] else {
        return Err(line_err(
            hl,
            format!(
                "the header has {} numbers; expected four, 'N Lx phi Ly'",
                fields.len()
            ),
        ));
    };
    if !(n >= 1.0 && n.fract() == 0.0 && n <= crate::limits::PARTICLES.max) {
        return Err(line_err(
            hl,
            format!(
                "N = {n} is not allowed: a whole number of disks from 1 to {}",
                crate::limits::PARTICLES.max
            ),
        ));
    }
    for (name, v) in [("Lx", width), ("Ly", height)] {
        if !(v > 0.0 && v.is_finite()) {
            return Err(line_err(
                hl,
                format!("{name} = {v} is not allowed: a positive box size"),
            ));
        }
    }
    if !(phi > 0.0 && phi < 1.0) {
        return Err(line_err(
            hl,
            format!("phi = {phi} is not allowed: a packing fraction between 0 and 1"),
        ));
    }
    let n = n as usize;
    let (mut centres, mut radii, mut lines_of) = (
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    );
    for (ln, l) in lines {
        let v = numbers(l).filter(|v| v.len() == 3).ok_or_else(|| {
            line_err(
                ln,
                format!("'{l}' is not a disk; expected three numbers 'x y r'"),
            )
        })?;
        let (c, r) = (Vec2::new(v[0], v[1]), v[2]);
        if r <= 0.0 {
            return Err(line_err(
                ln,
                format!("radius {r} is not allowed: a radius must be positive"),
            ));
        }
        let slack = OVERLAP_TOLERANCE * r;
        if c.x - r < -slack
            || c.x + r > width + slack
            || c.y - r < -slack
            || c.y + r > height + slack
        {
            return Err(line_err(
                ln,
                format!(
                    "the disk at ({}, {}) of radius {r} is not inside the box [0, {width}] × [0, {height}]",
                    v[0], v[1]
                ),
            ));
        }
        centres.push(c);
        radii.push(r);
        lines_of.push(ln);
    }
    if radii.len() != n {
        return Err(PeersError::File {
            file: file.into(),
            problem: format!(
                "the header says N = {n} but the file holds {} disks",
                radii.len()
            ),
        });
    }
    let area: Real = radii.iter().map(|r| PI * r * r).sum();
    let measured = area / (width * height);
    if (measured - phi).abs() > 0.01 * phi {
        return Err(line_err(
            hl,
            format!(
                "phi = {phi} does not match the disks, which cover {measured:.6} of the box (1 % allowed)"
            ),
        ));
    }
    if let Some((a, b, depth)) = worst_overlap(&centres, &radii) {
        return Err(PeersError::File {
            file: file.into(),
            problem: format!(
                "the disks of lines {} and {} overlap by {:.2} % of the smaller radius; at most {} % (the contacts of a soft jammed packing) is accepted",
                lines_of[a],
                lines_of[b],
                100.0 * depth,
                100.0 * OVERLAP_TOLERANCE
            ),
        });
    }
    Ok(PeerPacking {
        width,
        height,
        phi,
        centres,
        radii,
    })
}

/// The numbers of a line split at whitespace, if all are finite numbers.
fn numbers(line: &str) -> Option<Vec<Real>> {
    line.split_whitespace()
        .map(|w| w.parse::<Real>().ok().filter(|v| v.is_finite()))
        .collect()
}

/// The first pair of disks whose overlap exceeds the tolerance (indices, overlap over
/// the smaller radius), found on a grid of cells one largest diameter wide.
fn worst_overlap(centres: &[Vec2], radii: &[Real]) -> Option<(usize, usize, Real)> {
    let cell = 2.0 * radii.iter().cloned().fold(0.0, Real::max);
    let key = |p: &Vec2| ((p.x / cell).floor() as i64, (p.y / cell).floor() as i64);
    let mut grid: std::collections::HashMap<(i64, i64), Vec<usize>> = Default::default();
    for (i, c) in centres.iter().enumerate() {
        grid.entry(key(c)).or_default().push(i);
    }
    let mut worst: Option<(usize, usize, Real)> = None;
    for (i, c) in centres.iter().enumerate() {
        let (kx, ky) = key(c);
        for dx in -1..=1 {
            for dy in -1..=1 {
                for &j in grid.get(&(kx + dx, ky + dy)).into_iter().flatten() {
                    if j <= i {
                        continue;
                    }
                    let depth =
                        (radii[i] + radii[j] - (c - centres[j]).norm()) / radii[i].min(radii[j]);
                    if depth > OVERLAP_TOLERANCE && worst.is_none_or(|w| depth > w.2) {
                        worst = Some((i, j, depth));
                    }
                }
            }
        }
    }
    worst
}

impl PeerPacking {
    /// Number of disks.
    pub fn len(&self) -> usize {
        self.radii.len()
    }

    /// True if there are no disks (never, for a packing [`read`] accepted).
    pub fn is_empty(&self) -> bool {
        self.radii.is_empty()
    }

    /// The mean diameter, the file's length unit over grains'.
    pub fn mean_diameter(&self) -> Real {
        2.0 * self.radii.iter().sum::<Real>() / self.len() as Real
    }

    /// A hash of every number of the packing, which names its cached states.
    pub fn fingerprint(&self) -> u64 {
        let mut h = crate::session::Fnv1a::new();
        for v in [self.width, self.height, self.phi]
            .into_iter()
            .chain(self.centres.iter().flat_map(|c| [c.x, c.y]))
            .chain(self.radii.iter().copied())
        {
            h.write(&v.to_bits().to_le_bytes());
        }
        h.0
    }

    /// The packing as a grains world of disks at rest (density 1, lengths over ⟨d⟩),
    /// inside fixed walls on the box.
    pub fn world(&self, seed: u64) -> World {
        let d = self.mean_diameter();
        let shapes: Vec<Shape> = self
            .radii
            .iter()
            .map(|r| Shape::new(Family::Disk, 0.0, r / d).expect("a positive radius"))
            .collect();
        let centres: Vec<Vec2> = self.centres.iter().map(|c| c / d).collect();
        World::enclosing(
            &shapes,
            &centres,
            &vec![0.0; self.len()],
            (self.width / d, self.height / d),
            1.0,
            seed,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse_text(t: &str) -> Result<PeerPacking, String> {
        parse(t, Path::new("p.txt")).map_err(|e| e.to_string())
    }

    /// Two touching unit disks in a 4 × 2 box: φ = 2π / 8.
    fn pair(extra: &str) -> String {
        format!("2 4 {} 2\n1 1 1\n3 1 1\n{extra}", 2.0 * PI / 8.0)
    }

    #[test]
    fn a_good_packing_reads_and_rescales_to_unit_mean_diameter() {
        let p = parse_text(&format!("# two disks\n{}", pair(""))).unwrap();
        assert_eq!(p.len(), 2);
        assert_eq!(p.mean_diameter(), 2.0);
        let w = p.world(1);
        assert_eq!(w.bodies.len(), 2);
        assert!((w.frame_width() - 2.0).abs() < 1e-12);
        assert!((w.bodies.position[1].x - 1.5).abs() < 1e-12);
        assert!((w.bodies.shape[0].circumradius() - 0.5).abs() < 1e-12);
    }

    #[test]
    fn each_fault_is_refused_with_the_line_that_holds_it() {
        let phi = 2.0 * PI / 8.0;
        for (text, needle) in [
            ("", "empty"),
            ("2 4 0.7\n", "header has 3 numbers"),
            ("two 4 0.7 2\n", "not a header"),
            ("2.5 4 0.7 2\n", "whole number"),
            (&format!("2 -4 {phi} 2\n1 1 1\n3 1 1\n"), "Lx = -4"),
            (
                &format!("2 4 {phi} 2\n1 1 1\n"),
                "N = 2 but the file holds 1",
            ),
            (&format!("2 4 {phi} 2\n1 1 1\n3 1 1\n3 1 1\n"), "holds 3"),
            (&format!("2 4 {phi} 2\n1 1 1\n3 1 0\n"), "line 3: radius 0"),
            (
                &format!("2 4 {phi} 2\n1 1 1\n3 1\n"),
                "line 3: '3 1' is not a disk",
            ),
            (
                &format!("2 4 {phi} 2\n1 1 1\n3.5 1 1\n"),
                "not inside the box",
            ),
            ("2 4 0.5 2\n1 1 1\n3 1 1\n", "does not match the disks"),
            (
                &format!("2 4 {phi} 2\n1 1 1\n2.9 1 1\n"),
                "lines 2 and 3 overlap by 10.00 %",
            ),
        ] {
            let e = parse_text(text).unwrap_err();
            assert!(e.contains(needle), "{text:?}: {e}");
        }
    }

    #[test]
    fn overlaps_of_a_soft_jammed_packing_are_accepted() {
        let phi = 2.0 * PI / 8.0;
        // 0.5 % of the radius between the disks and with the left wall.
        let t = format!("2 4 {phi} 2\n0.995 1 1\n2.99 1 1\n");
        assert!(parse_text(&t).is_ok());
    }
}
