//! Broad phase: a uniform grid rebuilt every step by a counting sort.
//!
//! The cell side is the largest circumscribed diameter plus the alert distance, so
//! every pair whose bounding circles come within the alert distance lies in the same
//! or adjacent cells; each cell is paired with itself and four forward neighbours, so
//! every candidate pair appears once. The order of candidates is fixed by the cell
//! order and the particle indices, never by hashing: detection is deterministic.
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
}

impl Grid {
    /// Rebuilds the grid over `positions`, cell side `cell`, covering `[min, max]`
    /// (positions outside are put in the border cells).
    pub fn rebuild(&mut self, positions: &[Vec2], min: Vec2, max: Vec2, cell: Real) {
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
    }

    fn cell(&self, ix: usize, iy: usize) -> &[u32] {
        let k = iy * self.nx + ix;
        &self.items[self.cell_start[k] as usize..self.cell_start[k + 1] as usize]
    }

    /// Calls `f(i, j)` with `i < j` for every pair in the same or adjacent cells, each
    /// pair once, in a fixed order.
    pub fn for_each_pair(&self, mut f: impl FnMut(u32, u32)) {
        let (nx, ny) = (self.nx, self.ny);
        for iy in 0..ny {
            for ix in 0..nx {
                let here = self.cell(ix, iy);
                for (k, &i) in here.iter().enumerate() {
                    for &j in &here[k + 1..] {
                        f(i.min(j), i.max(j));
                    }
                }
                let mut visit = |jx: usize, jy: usize| {
                    for &i in here {
                        for &j in self.cell(jx, jy) {
                            f(i.min(j), i.max(j));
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
/// are closer than `alert`, in a deterministic order (cells row by row, then particle
/// order within cells). Reuses the grid's buffers: no allocation in steady state.
pub fn candidates(world: &World, alert: Real, grid: &mut Grid, out: &mut Vec<(u32, u32)>) {
    out.clear();
    let b = &world.bodies;
    if b.len() < 2 {
        return;
    }
    let rmax = world.max_radius();
    let cell = 2.0 * rmax + alert;
    let (mut min, mut max) = (
        Vec2::new(Real::INFINITY, Real::INFINITY),
        Vec2::new(Real::NEG_INFINITY, Real::NEG_INFINITY),
    );
    for p in &b.position {
        min = min.inf(p);
        max = max.sup(p);
    }
    grid.rebuild(&b.position, min, max + Vec2::new(1e-9, 1e-9), cell);
    let mut radius = std::mem::take(&mut grid.radius);
    radius.clear();
    radius.extend(b.shape.iter().map(|s| s.circumradius()));
    grid.for_each_pair(|i, j| {
        let (iu, ju) = (i as usize, j as usize);
        let reach = radius[iu] + radius[ju] + alert;
        if (b.position[iu] - b.position[ju]).norm_squared() < reach * reach {
            out.push((i, j));
        }
    });
    grid.radius = radius;
}
