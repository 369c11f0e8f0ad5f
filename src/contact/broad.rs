//! Broad phase: a uniform grid rebuilt every step by a counting sort.
//!
//! The cell side is the largest circumscribed diameter plus the alert distance, so
//! every pair whose bounding circles come within the alert distance lies in the same
//! or adjacent cells; each cell is paired with itself and four forward neighbours, so
//! every candidate pair appears once. The order of candidates is fixed by the cell
//! order and the particle indices, never by hashing: detection is deterministic.
//!
//! Positions and bounding radii are copied in cell order during the rebuild so the
//! pair walk reads contiguous memory; the candidates are then sorted by `(i, j)`.
//!
//! With 3:1 polydispersity a cell holds up to ~9 small grains; a hierarchy of grids
//! would prune more pairs, but the bounding-circle test that follows costs a few
//! nanoseconds and the narrow phase dominates (see `benches/contact.rs`).

use crate::math::{Real, Vec2};
use crate::world::World;

/// The grid, kept between steps only to reuse its allocations.
#[derive(Debug, Default, Clone)]
pub struct Grid {
    origin: Vec2,
    cell: Real,
    nx: usize,
    ny: usize,
    cell_start: Vec<u32>,
    items: Vec<u32>,
    cell_of: Vec<u32>,
    fill: Vec<u32>,
    radius: Vec<Real>,
    /// Positions and bounding radii copied in cell order, so that the pair walk reads
    /// contiguous memory instead of jumping through the body arrays.
    pos: Vec<Vec2>,
    rad: Vec<Real>,
}

impl Grid {
    /// Rebuilds the grid over `positions` (with bounding radii `radii`), cell side
    /// `cell`, covering `[min, max]` (positions outside are put in the border cells).
    pub fn rebuild(
        &mut self,
        positions: &[Vec2],
        radii: &[Real],
        min: Vec2,
        max: Vec2,
        cell: Real,
    ) {
        let size = max - min;
        self.origin = min;
        self.cell = cell;
        self.nx = ((size.x / cell).floor() as usize).clamp(1, 1 << 15);
        self.ny = ((size.y / cell).floor() as usize).clamp(1, 1 << 15);
        // Cells at least `cell` wide: stretch them to tile the frame exactly.
        let (nx, ny) = (self.nx, self.ny);
        let inv_x = nx as Real / size.x.max(Real::MIN_POSITIVE);
        let inv_y = ny as Real / size.y.max(Real::MIN_POSITIVE);
        self.cell_of.clear();
        self.cell_of.extend(positions.iter().map(|p| {
            let ix = (((p.x - min.x) * inv_x).floor().max(0.0) as usize).min(nx - 1);
            let iy = (((p.y - min.y) * inv_y).floor().max(0.0) as usize).min(ny - 1);
            (iy * nx + ix) as u32
        }));
        self.cell_start.clear();
        self.cell_start.resize(nx * ny + 1, 0);
        for &c in &self.cell_of {
            self.cell_start[c as usize + 1] += 1;
        }
        for k in 0..nx * ny {
            self.cell_start[k + 1] += self.cell_start[k];
        }
        self.items.clear();
        self.items.resize(positions.len(), 0);
        self.fill.clear();
        self.fill.extend_from_slice(&self.cell_start[..nx * ny]);
        for (i, &c) in self.cell_of.iter().enumerate() {
            self.items[self.fill[c as usize] as usize] = i as u32;
            self.fill[c as usize] += 1;
        }
        self.pos.clear();
        self.pos
            .extend(self.items.iter().map(|&i| positions[i as usize]));
        self.rad.clear();
        self.rad
            .extend(self.items.iter().map(|&i| radii[i as usize]));
    }

    fn cell(&self, ix: usize, iy: usize) -> std::ops::Range<usize> {
        let k = iy * self.nx + ix;
        self.cell_start[k] as usize..self.cell_start[k + 1] as usize
    }

    /// Calls `f(i, j)` with `i < j` for every pair in the same or adjacent cells whose
    /// bounding circles come within `alert`, each pair once, in a fixed order.
    pub fn for_each_pair(&self, alert: Real, mut f: impl FnMut(u32, u32)) {
        let (nx, ny) = (self.nx, self.ny);
        let (pos, rad, items) = (&self.pos, &self.rad, &self.items);
        let mut test = |k: usize, l: usize| {
            let reach = rad[k] + rad[l] + alert;
            if (pos[k] - pos[l]).norm_squared() < reach * reach {
                let (i, j) = (items[k], items[l]);
                f(i.min(j), i.max(j));
            }
        };
        for iy in 0..ny {
            for ix in 0..nx {
                let here = self.cell(ix, iy);
                for k in here.clone() {
                    for l in k + 1..here.end {
                        test(k, l);
                    }
                }
                let mut visit = |jx: usize, jy: usize| {
                    let there = self.cell(jx, jy);
                    for k in here.clone() {
                        for l in there.clone() {
                            test(k, l);
                        }
                    }
                };
                if ix + 1 < nx {
                    visit(ix + 1, iy);
                }
                if iy + 1 < ny {
                    if ix > 0 {
                        visit(ix - 1, iy + 1);
                    }
                    visit(ix, iy + 1);
                    if ix + 1 < nx {
                        visit(ix + 1, iy + 1);
                    }
                }
            }
        }
    }
}

/// Fills `out` with every particle pair `(i, j)`, `i < j`, whose circumscribed circles
/// are closer than `alert`, sorted by `(i, j)`: the narrow phase then walks the bodies
/// in index order (which, for a deposited packing, is spatially coherent) and emits
/// points almost in key order, so the contact set's sort is nearly free. Reuses the
/// grid's buffers: no allocation in steady state.
pub fn candidates(world: &World, alert: Real, grid: &mut Grid, out: &mut Vec<(u32, u32)>) {
    out.clear();
    let b = &world.bodies;
    if b.len() < 2 {
        return;
    }
    let mut radius = std::mem::take(&mut grid.radius);
    radius.clear();
    radius.extend(b.shape.iter().map(|s| s.circumradius()));
    let rmax = radius.iter().copied().fold(0.0, Real::max);
    let cell = 2.0 * rmax + alert;
    let (mut min, mut max) = (
        Vec2::new(Real::INFINITY, Real::INFINITY),
        Vec2::new(Real::NEG_INFINITY, Real::NEG_INFINITY),
    );
    for p in &b.position {
        min = min.inf(p);
        max = max.sup(p);
    }
    grid.rebuild(&b.position, &radius, min, max + Vec2::new(1e-9, 1e-9), cell);
    grid.radius = radius;
    grid.for_each_pair(alert, |i, j| out.push((i, j)));
    out.sort_unstable();
}
