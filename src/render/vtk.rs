//! Export of one state for ParaView (and any VTK reader) as legacy ASCII `.vtk`
//! POLYDATA, version 3.0: the simplest format ParaView opens directly, readable and
//! diffable as text. Two files, because a legacy dataset has one cell-data block for
//! all its cells and contacts and outlines carry different fields:
//!
//! * [`write_contacts`] — particles and contacts. POINTS: the `N` particle centres
//!   (indices `0..N`, in the world's order), then one point per particle–wall pair at
//!   its contact point (indices `N..N + W`, in the pairs' order). LINES: one per
//!   touching pair (the [`StateOverlay::pairs`] order), centre to centre, or centre to
//!   the wall contact point. POINT_DATA (`N + W` values; wall points carry zeros and
//!   `family = −1`): `radius` (circumscribed, length), `area` (length²), `family`
//!   (0 disk, 1 A trimer, 2 B rounded rectangle, 3 C truncated triangle, 4 D
//!   elongated hexagon), `angle` (rad), `pressure` (force / length), `rattler` (0/1),
//!   `contacts` (force-bearing neighbours, walls included), vectors `velocity`
//!   (length / time) and `director` (`(cos θ, sin θ, 0)`). CELL_DATA (one value per
//!   line): `normal_force` and `tangential_force` (force), `kind` (0 point, 1
//!   side-to-side, 2 trimer simple, 3 double, 4 triple), `wall` (0/1), `points`
//!   (contact points of the pair), `branch_length` (length), vector `force` (resultant
//!   on the second body). With no pair, LINES and CELL_DATA are left out.
//! * [`write_outlines`] — each particle's exact boundary as a polygon (arcs cut into
//!   chords of at most [`ARC_STEP`]), with CELL_DATA `particle`, `family`, `pressure`,
//!   `rattler`, `contacts` per polygon.
//!
//! In ParaView: a Glyph filter (2D disk or sphere, scale by `radius`, factor 2 for
//! diameters) on the contacts file shows the particles; the lines coloured or tubed by
//! `normal_force` show the force network; the outlines file shows true shapes.
//! Coordinates are world coordinates with `z = 0`. This module writes text to a
//! `Write`; it computes nothing itself (see [`super::overlay`]).

use super::overlay::StateOverlay;
use crate::contact::ContactKind;
use crate::draw::pieces;
use crate::math::{Real, Vec2};
use crate::shape::Family;
use crate::world::World;
use std::io::{self, Write};

/// Largest angle (rad) an arc chord of [`write_outlines`] spans: 10°, so a chord's
/// mid-point lies within `R (1 − cos 5°) ≈ 0.004 R` of the arc.
pub const ARC_STEP: Real = std::f64::consts::PI / 18.0;

/// The family's id in exports: 0 disk, 1 A, 2 B, 3 C, 4 D, 5 a user polygon.
pub fn family_id(f: Family) -> i32 {
    match f {
        Family::Disk => 0,
        Family::Trimer => 1,
        Family::RoundedRectangle => 2,
        Family::TruncatedTriangle => 3,
        Family::ElongatedHexagon => 4,
        Family::Polygon => 5,
    }
}

/// The kind's id in exports: 0 point, 1 side-to-side, 2 simple, 3 double, 4 triple.
pub fn kind_id(k: ContactKind) -> i32 {
    match k {
        ContactKind::Point => 0,
        ContactKind::SideToSide => 1,
        ContactKind::Simple => 2,
        ContactKind::Double => 3,
        ContactKind::Triple => 4,
    }
}

/// A title line without line breaks, at most 255 bytes (the format's limit).
fn title_line(title: &str) -> String {
    let mut t: String = title
        .chars()
        .map(|c| if c.is_control() { ' ' } else { c })
        .collect();
    while t.len() > 255 {
        t.pop();
    }
    t
}

fn header(w: &mut impl Write, title: &str) -> io::Result<()> {
    writeln!(w, "# vtk DataFile Version 3.0")?;
    writeln!(w, "{}", title_line(title))?;
    writeln!(w, "ASCII")?;
    writeln!(w, "DATASET POLYDATA")
}

fn scalars<T: std::fmt::Display>(
    w: &mut impl Write,
    name: &str,
    ty: &str,
    values: impl Iterator<Item = T>,
) -> io::Result<()> {
    writeln!(w, "SCALARS {name} {ty} 1")?;
    writeln!(w, "LOOKUP_TABLE default")?;
    for v in values {
        writeln!(w, "{v}")?;
    }
    Ok(())
}

fn vectors(w: &mut impl Write, name: &str, values: impl Iterator<Item = Vec2>) -> io::Result<()> {
    writeln!(w, "VECTORS {name} double")?;
    for v in values {
        writeln!(w, "{} {} 0", v.x, v.y)?;
    }
    Ok(())
}

/// Writes particles and contacts (layout in the module header). `data` must have been
/// computed from `world`.
pub fn write_contacts(
    w: &mut impl Write,
    world: &World,
    data: &StateOverlay,
    title: &str,
) -> io::Result<()> {
    let b = &world.bodies;
    let n = b.len();
    let walls: Vec<Vec2> = data
        .pairs
        .iter()
        .filter(|p| p.is_wall())
        .map(|p| p.to)
        .collect();
    let total = n + walls.len();
    header(w, title)?;
    writeln!(w, "POINTS {total} double")?;
    for p in b.position.iter().chain(&walls) {
        writeln!(w, "{} {} 0", p.x, p.y)?;
    }
    let m = data.pairs.len();
    if m > 0 {
        writeln!(w, "LINES {m} {}", 3 * m)?;
        let mut next_wall = n;
        for p in &data.pairs {
            let end = if p.is_wall() {
                next_wall += 1;
                next_wall - 1
            } else {
                p.b as usize
            };
            writeln!(w, "2 {} {end}", p.a)?;
        }
    }
    writeln!(w, "POINT_DATA {total}")?;
    let pad = walls.len();
    let per = |f: &dyn Fn(usize) -> Real| -> Vec<Real> {
        (0..n).map(f).chain(std::iter::repeat_n(0.0, pad)).collect()
    };
    scalars(
        w,
        "radius",
        "double",
        per(&|i| b.shape[i].circumradius()).into_iter(),
    )?;
    scalars(w, "area", "double", per(&|i| b.shape[i].area()).into_iter())?;
    scalars(
        w,
        "family",
        "int",
        b.shape
            .iter()
            .map(|s| family_id(s.family()))
            .chain(std::iter::repeat_n(-1, pad)),
    )?;
    scalars(w, "angle", "double", per(&|i| b.angle[i]).into_iter())?;
    scalars(
        w,
        "pressure",
        "double",
        per(&|i| data.pressure[i]).into_iter(),
    )?;
    scalars(
        w,
        "rattler",
        "int",
        data.rattlers
            .iter()
            .map(|&r| r as i32)
            .chain(std::iter::repeat_n(0, pad)),
    )?;
    scalars(
        w,
        "contacts",
        "int",
        data.contacts
            .iter()
            .copied()
            .chain(std::iter::repeat_n(0, pad)),
    )?;
    vectors(
        w,
        "velocity",
        b.velocity
            .iter()
            .copied()
            .chain(std::iter::repeat_n(Vec2::zeros(), pad)),
    )?;
    vectors(
        w,
        "director",
        b.angle
            .iter()
            .map(|a| Vec2::new(a.cos(), a.sin()))
            .chain(std::iter::repeat_n(Vec2::zeros(), pad)),
    )?;
    if m > 0 {
        writeln!(w, "CELL_DATA {m}")?;
        let pairs = &data.pairs;
        scalars(
            w,
            "normal_force",
            "double",
            pairs.iter().map(|p| p.normal_force),
        )?;
        scalars(
            w,
            "tangential_force",
            "double",
            pairs.iter().map(|p| p.tangential_force),
        )?;
        scalars(w, "kind", "int", pairs.iter().map(|p| kind_id(p.kind)))?;
        scalars(w, "wall", "int", pairs.iter().map(|p| p.is_wall() as i32))?;
        scalars(w, "points", "int", pairs.iter().map(|p| p.points))?;
        scalars(
            w,
            "branch_length",
            "double",
            pairs.iter().map(|p| p.branch_length()),
        )?;
        vectors(w, "force", pairs.iter().map(|p| p.force))?;
    }
    Ok(())
}

/// The closed boundary of an outline as polygon vertices (the first not repeated at
/// the end), arcs cut into chords of at most [`ARC_STEP`].
pub fn polygonise(outline: &crate::shape::Outline) -> Vec<Vec2> {
    let mut v = vec![outline.start];
    v.extend(pieces(outline, ARC_STEP).map(|p| p.end()));
    // Drop the closing vertex (the outline ends where it starts) and any repeated
    // vertex where a segment ends exactly where the next begins.
    let scale = v
        .iter()
        .map(|p| (p - outline.start).norm())
        .fold(0.0, Real::max);
    let eps = 1e-9 * scale.max(1e-300);
    let mut out: Vec<Vec2> = Vec::with_capacity(v.len());
    for p in v {
        if out.last().is_none_or(|q: &Vec2| (p - q).norm() > eps) {
            out.push(p);
        }
    }
    if out.len() > 1 && (out[0] - out[out.len() - 1]).norm() <= eps {
        out.pop();
    }
    out
}

/// Writes every particle's outline as a polygon with per-particle cell data (layout
/// in the module header).
pub fn write_outlines(
    w: &mut impl Write,
    world: &World,
    data: &StateOverlay,
    title: &str,
) -> io::Result<()> {
    let b = &world.bodies;
    let polys: Vec<Vec<Vec2>> = (0..b.len())
        .map(|i| polygonise(&b.shape[i].outline().placed(b.position[i], b.angle[i])))
        .collect();
    let total: usize = polys.iter().map(Vec::len).sum();
    header(w, title)?;
    writeln!(w, "POINTS {total} double")?;
    for p in polys.iter().flatten() {
        writeln!(w, "{} {} 0", p.x, p.y)?;
    }
    writeln!(w, "POLYGONS {} {}", polys.len(), total + polys.len())?;
    let mut k = 0;
    for poly in &polys {
        let ids: Vec<String> = (k..k + poly.len()).map(|i| i.to_string()).collect();
        writeln!(w, "{} {}", poly.len(), ids.join(" "))?;
        k += poly.len();
    }
    writeln!(w, "CELL_DATA {}", polys.len())?;
    scalars(w, "particle", "int", 0..b.len())?;
    scalars(
        w,
        "family",
        "int",
        b.shape.iter().map(|s| family_id(s.family())),
    )?;
    scalars(w, "pressure", "double", data.pressure.iter())?;
    scalars(w, "rattler", "int", data.rattlers.iter().map(|&r| r as i32))?;
    scalars(w, "contacts", "int", data.contacts.iter())?;
    Ok(())
}

/// Writes a file through `write`, buffered; errors name the file.
pub fn save(
    path: &std::path::Path,
    write: impl FnOnce(&mut io::BufWriter<std::fs::File>) -> io::Result<()>,
) -> Result<(), super::RenderError> {
    let err = |e: io::Error| super::RenderError::WriteFile {
        path: path.display().to_string(),
        reason: e.to_string(),
    };
    let f = std::fs::File::create(path).map_err(err)?;
    let mut w = io::BufWriter::new(f);
    write(&mut w).map_err(err)?;
    w.flush().map_err(err)
}
