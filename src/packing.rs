//! Preparing a packing (PROTOCOL.md §2): seeded polydisperse radii, a random geometric
//! deposition of disks, and the inscription of a shape family into those disks.
//!
//! * [`sample_radii`]: `N` radii in `[Rmin, 3 Rmin]`, uniform by area fraction (number
//!   density ∝ 1/R²), by inverse transform of one uniform draw per radius.
//! * [`deposit`]: each disk, in the order given, is put at the **lowest stable position**
//!   of the free surface: on the floor, in a floor corner, against a side wall resting on
//!   one disk, or resting on two disks. The result is dense and overlap-free.
//! * [`inscribe`]: every disk becomes a particle of a family whose circumscribing
//!   circle is that disk, with a seeded uniform random orientation. One reference
//!   packing therefore serves every family and η.
//!
//! Units: lengths are in units of the mean particle diameter of the size distribution
//! ([`DEFAULT_RMIN`] makes ⟨d⟩ = 1). This module does no dynamics; the packing it returns
//! is the initial state that compaction starts from.

use crate::math::{PI, Real, Vec2, rng};
use crate::shape::{Family, PolygonDef, Shape, ShapeError};
use rand::Rng;
use serde::{Deserialize, Serialize};

/// Ratio `Rmax / Rmin` of the size distribution (the benchmark's 3).
pub const SIZE_RATIO: Real = 3.0;

/// `Rmin` for which the mean diameter ⟨d⟩ of the distribution is 1: for number
/// density ∝ 1/R² on `[Rmin, 3 Rmin]`, ⟨R⟩ = 1.5 ln 3 · Rmin, so Rmin = 1 / (3 ln 3).
/// Sizes near 1 keep absolute tolerances (and parry's coherence cache) meaningful.
// Regression: the literal was 0.303_413_075_420_770_4, wrong from the 10th digit
// (⟨d⟩ = 0.9999999996), which `default_rmin_gives_unit_mean_diameter` caught.
pub const DEFAULT_RMIN: Real = 0.303_413_075_542_279_14;

/// Fraction of the deposit's total disk area used to size the box width,
/// `W = √(Σ π R² / 0.8)`: a geometric deposit reaches a packing fraction near 0.8, so the
/// packing comes out roughly as tall as it is wide.
pub const WIDTH_PACKING_GUESS: Real = 0.8;

/// Why a packing could not be prepared.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PackingError {
    /// No particles requested.
    #[error("the number of particles must be at least 1 (got {0})")]
    NoParticles(usize),
    /// Rmin not positive.
    #[error("Rmin = {0} must be a positive finite length")]
    BadRmin(Real),
    /// The box is narrower than the largest disk.
    #[error("box width {width} is smaller than the largest diameter {diameter}")]
    BoxTooNarrow {
        /// Width requested.
        width: Real,
        /// Largest diameter.
        diameter: Real,
    },
    /// The shape could not be built.
    #[error(transparent)]
    Shape(#[from] ShapeError),
}

/// `n` radii in `[rmin, 3 rmin]` with a uniform distribution by area fraction.
///
/// `R = 1 / (1/Rmin − u (1/Rmin − 1/Rmax))` with `u` uniform in `[0, 1)`: number
/// density ∝ 1/R², so every radius bin of equal width holds the same total area.
pub fn sample_radii(n: usize, rmin: Real, seed: u64) -> Result<Vec<Real>, PackingError> {
    if n == 0 {
        return Err(PackingError::NoParticles(n));
    }
    if !(rmin.is_finite() && rmin > 0.0) {
        return Err(PackingError::BadRmin(rmin));
    }
    let rmax = SIZE_RATIO * rmin;
    let (a, b) = (1.0 / rmin, 1.0 / rmax);
    let mut g = rng(seed, 1);
    Ok((0..n)
        .map(|_| {
            let u: Real = g.random();
            1.0 / (a - u * (a - b))
        })
        .collect())
}

/// A deposited disk packing inside `[0, width] × [0, ∞)`; `height` is the top of the
/// highest disk.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DiskPacking {
    /// Disk centres (length).
    pub centres: Vec<Vec2>,
    /// Disk radii (length).
    pub radii: Vec<Real>,
    /// Box width (length).
    pub width: Real,
    /// Height of the highest disk top (length).
    pub height: Real,
}

impl DiskPacking {
    /// Σ π R² / (width × height): the packing fraction of the deposit in its bounding box.
    pub fn packing_fraction(&self) -> Real {
        let area: Real = self.radii.iter().map(|r| PI * r * r).sum();
        area / (self.width * self.height)
    }

    /// Number of disks.
    pub fn len(&self) -> usize {
        self.radii.len()
    }

    /// True if there are no disks.
    pub fn is_empty(&self) -> bool {
        self.radii.is_empty()
    }
}

/// The box width for a set of radii: `√(Σ π R² / 0.8)`, at least 2 Rmax.
pub fn default_width(radii: &[Real]) -> Real {
    let area: Real = radii.iter().map(|r| PI * r * r).sum();
    let rmax = radii.iter().cloned().fold(0.0, Real::max);
    (area / WIDTH_PACKING_GUESS).sqrt().max(2.0 * rmax)
}

/// A uniform grid over the deposit, growing upwards, for neighbour queries.
struct Grid {
    cell: Real,
    nx: usize,
    rows: Vec<Vec<Vec<u32>>>,
}

impl Grid {
    fn new(width: Real, cell: Real) -> Grid {
        let nx = ((width / cell).ceil() as usize).max(1);
        Grid {
            cell,
            nx,
            rows: Vec::new(),
        }
    }
    fn cell_of(&self, p: Vec2) -> (usize, usize) {
        let ix = ((p.x / self.cell).floor().max(0.0) as usize).min(self.nx - 1);
        let iy = (p.y / self.cell).floor().max(0.0) as usize;
        (ix, iy)
    }
    fn insert(&mut self, p: Vec2, id: u32) {
        let (ix, iy) = self.cell_of(p);
        while self.rows.len() <= iy {
            self.rows.push(vec![Vec::new(); self.nx]);
        }
        self.rows[iy][ix].push(id);
    }
    /// Calls `f` for every id in cells overlapping the disc of radius `reach` around `p`.
    fn for_near(&self, p: Vec2, reach: Real, mut f: impl FnMut(u32)) {
        let x0 = ((p.x - reach) / self.cell).floor().max(0.0) as usize;
        let x1 = (((p.x + reach) / self.cell).floor().max(0.0) as usize).min(self.nx - 1);
        let y0 = ((p.y - reach) / self.cell).floor().max(0.0) as usize;
        let y1 = ((p.y + reach) / self.cell).floor().max(0.0) as usize;
        for iy in y0..=y1.min(self.rows.len().saturating_sub(1)) {
            if iy >= self.rows.len() {
                break;
            }
            for ix in x0..=x1 {
                for &id in &self.rows[iy][ix] {
                    f(id);
                }
            }
        }
    }
}

/// Relative tolerance on contact distances in the deposit: a new disk touches its
/// supports to rounding error, and two disks closer than `(1 − 1e-10)(Ri + Rj)` overlap.
const TOUCH_TOL: Real = 1e-10;

/// Deposits disks of the given radii, in order, each at the lowest stable position
/// inside a box of width `width` (walls at x = 0 and x = width, floor at y = 0).
///
/// A disk is stable on the floor; against a side wall when it also rests on a disk on
/// the inner side below it; on two disks when gravity is a positive combination of the
/// two contact normals (its centre lies between its supports). Among all stable,
/// overlap-free candidates the lowest wins (ties: the leftmost).
///
/// Disks whose neighbourhood no disk of radius `Rmin` can reach any more are dropped
/// from the candidate search (an exact test: the circle of radius `R + Rmin` around them
/// is covered by their neighbours' exclusion zones and the walls), which keeps the
/// search to the free surface and the cost near-linear in N.
pub fn deposit(radii: &[Real], width: Real) -> Result<DiskPacking, PackingError> {
    if radii.is_empty() {
        return Err(PackingError::NoParticles(0));
    }
    let rmin = radii.iter().cloned().fold(Real::INFINITY, Real::min);
    let rmax = radii.iter().cloned().fold(0.0, Real::max);
    if !(rmin.is_finite() && rmin > 0.0) {
        return Err(PackingError::BadRmin(rmin));
    }
    // NaN widths are refused too.
    if width.is_nan() || width < 2.0 * rmax {
        return Err(PackingError::BoxTooNarrow {
            width,
            diameter: 2.0 * rmax,
        });
    }
    let n = radii.len();
    let mut centres: Vec<Vec2> = Vec::with_capacity(n);
    let mut placed_r: Vec<Real> = Vec::with_capacity(n);
    let mut grid = Grid::new(width, 2.0 * rmax + 2.0 * rmin);
    let mut active: Vec<u32> = Vec::new();
    let mut is_active: Vec<bool> = Vec::with_capacity(n);
    let mut near: Vec<u32> = Vec::new();

    for &r in radii {
        let mut best: Option<Vec2> = None;
        let mut consider = |p: Vec2, centres: &[Vec2], placed_r: &[Real], grid: &Grid| {
            if let Some(b) = best
                && (p.y > b.y + 1e-12 || (p.y >= b.y - 1e-12 && p.x >= b.x))
            {
                return;
            }
            if p.y < r * (1.0 - TOUCH_TOL)
                || p.x < r * (1.0 - TOUCH_TOL)
                || p.x > width - r * (1.0 - TOUCH_TOL)
            {
                return;
            }
            let mut free = true;
            grid.for_near(p, r + rmax, |k| {
                if free {
                    let k = k as usize;
                    let rr = (r + placed_r[k]) * (1.0 - TOUCH_TOL);
                    if (centres[k] - p).norm_squared() < rr * rr {
                        free = false;
                    }
                }
            });
            if free {
                best = Some(p);
            }
        };
        // Floor corners.
        consider(Vec2::new(r, r), &centres, &placed_r, &grid);
        consider(Vec2::new(width - r, r), &centres, &placed_r, &grid);
        for &j in &active {
            let j = j as usize;
            let (cj, rj) = (centres[j], placed_r[j]);
            let dj = r + rj;
            // On the floor beside disk j.
            let dy = cj.y - r;
            if dy.abs() < dj {
                let dx = (dj * dj - dy * dy).sqrt();
                consider(Vec2::new(cj.x - dx, r), &centres, &placed_r, &grid);
                consider(Vec2::new(cj.x + dx, r), &centres, &placed_r, &grid);
            }
            // Against the left wall, resting on j (j must be on the inner side).
            let dx = cj.x - r;
            if dx > 0.0 && dx < dj {
                let y = cj.y + (dj * dj - dx * dx).sqrt();
                consider(Vec2::new(r, y), &centres, &placed_r, &grid);
            }
            // Against the right wall.
            let dx = (width - r) - cj.x;
            if dx > 0.0 && dx < dj {
                let y = cj.y + (dj * dj - dx * dx).sqrt();
                consider(Vec2::new(width - r, y), &centres, &placed_r, &grid);
            }
            // On two disks j and k.
            near.clear();
            grid.for_near(cj, rj + 2.0 * r + rmax, |k| {
                if (k as usize) > j && is_active[k as usize] {
                    near.push(k);
                }
            });
            for &k in &near {
                let k = k as usize;
                let (ck, rk) = (centres[k], placed_r[k]);
                if let Some(p) = resting_on_two(cj, dj, ck, r + rk) {
                    consider(p, &centres, &placed_r, &grid);
                }
            }
        }
        let p = best.expect("the free surface always has a stable position above it");
        let id = centres.len() as u32;
        centres.push(p);
        placed_r.push(r);
        grid.insert(p, id);
        active.push(id);
        is_active.push(true);
        // The new disk may have buried its neighbours (and itself, in a tight hole).
        let mut buried = Vec::new();
        grid.for_near(p, r + 2.0 * rmin + 2.0 * rmax, |k| {
            if is_active[k as usize] {
                buried.push(k);
            }
        });
        for k in buried {
            if is_buried(k as usize, &centres, &placed_r, &grid, width, rmin, rmax) {
                is_active[k as usize] = false;
            }
        }
        active.retain(|&k| is_active[k as usize]);
    }
    let height = centres
        .iter()
        .zip(&placed_r)
        .map(|(c, r)| c.y + r)
        .fold(0.0, Real::max);
    Ok(DiskPacking {
        centres,
        radii: placed_r,
        width,
        height,
    })
}

/// The upper position at distance `dj` from `cj` and `dk` from `ck` where gravity
/// (−y) is balanced by positive contact forces along both normals, if it exists.
fn resting_on_two(cj: Vec2, dj: Real, ck: Vec2, dk: Real) -> Option<Vec2> {
    let e = ck - cj;
    let l2 = e.norm_squared();
    let l = l2.sqrt();
    if l >= dj + dk || l <= (dj - dk).abs() || l == 0.0 {
        return None;
    }
    let a = (dj * dj - dk * dk + l2) / (2.0 * l);
    let h2 = dj * dj - a * a;
    if h2 <= 0.0 {
        return None;
    }
    let h = h2.sqrt();
    let u = e / l;
    let base = cj + u * a;
    let w = Vec2::new(-u.y, u.x);
    let p1 = base + w * h;
    let p2 = base - w * h;
    let p = if p1.y >= p2.y { p1 } else { p2 };
    // Gravity balance: (0, 1) = λj nj + λk nk with λ ≥ 0, n the normals towards p.
    let nj = p - cj;
    let nk = p - ck;
    let det = crate::math::cross(nj, nk);
    if det.abs() < 1e-14 {
        return None;
    }
    let up = Vec2::new(0.0, 1.0);
    let lj = crate::math::cross(up, nk) / det;
    let lk = crate::math::cross(nj, up) / det;
    (lj >= 0.0 && lk >= 0.0).then_some(p)
}

/// True if no disk of radius `rmin` can touch disk `j` any more: every point of the
/// circle of radius `R_j + rmin` around it is within an exclusion zone (a neighbour's
/// `R_k + rmin` disc, or closer than `rmin` to the floor or a wall). A larger disk that
/// touched `j` would contain a disk of radius `rmin` touching `j` at the same point, so
/// the test holds for every radius of the distribution.
fn is_buried(
    j: usize,
    centres: &[Vec2],
    radii: &[Real],
    grid: &Grid,
    width: Real,
    rmin: Real,
    rmax: Real,
) -> bool {
    let c = centres[j];
    let rho = radii[j] + rmin;
    // Covered angular intervals, in (−π, π].
    let mut iv: Vec<(Real, Real)> = Vec::with_capacity(16);
    let mut add_arc = |mid: Real, half: Real| {
        if half >= PI {
            iv.push((-PI, PI));
            return;
        }
        let (a, b) = (mid - half, mid + half);
        // Normalise to (−π, π], splitting across the cut.
        let wrap = |x: Real| {
            let mut y = x;
            while y <= -PI {
                y += 2.0 * PI;
            }
            while y > PI {
                y -= 2.0 * PI;
            }
            y
        };
        let (a, b) = (wrap(a), wrap(b));
        if a <= b {
            iv.push((a, b));
        } else {
            iv.push((a, PI));
            iv.push((-PI, b));
        }
    };
    // Half-plane exclusions: a point q of the circle is excluded if its distance to a
    // wall is below rmin, i.e. the circle's parameter angle lies in an arc around the
    // wall's inward normal direction reversed.
    let mut half_plane = |dist_centre: Real, dir: Real| {
        // Points with (q − c)·d > dist_centre − rmin, d the unit vector towards the wall.
        let lim = (dist_centre - rmin) / rho;
        if lim < 1.0 {
            let half = if lim <= -1.0 { PI } else { lim.acos() };
            add_arc(dir, half);
        }
    };
    half_plane(c.y, -PI / 2.0);
    half_plane(c.x, PI);
    half_plane(width - c.x, 0.0);
    grid.for_near(c, rho + rmax + rmin, |k| {
        let k = k as usize;
        if k == j {
            return;
        }
        let d = centres[k] - c;
        let l = d.norm();
        let rk = radii[k] + rmin;
        if l >= rho + rk || l == 0.0 {
            return;
        }
        if l + rho <= rk {
            add_arc(0.0, PI);
            return;
        }
        let cos_half = ((rho * rho + l * l - rk * rk) / (2.0 * rho * l)).clamp(-1.0, 1.0);
        add_arc(d.y.atan2(d.x), cos_half.acos());
    });
    iv.sort_by(|a, b| a.0.total_cmp(&b.0));
    // Covered if the union of intervals spans (−π, π] with no gap above 1e-12 rad.
    let mut reach = -PI;
    for (a, b) in iv {
        if a > reach + 1e-12 {
            return false;
        }
        reach = reach.max(b);
    }
    reach >= PI - 1e-12
}

/// A packing of particles of one family: each particle's shape, centre and orientation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Packing {
    /// Particle shapes; particle `i` is inscribed in disk `i` of the reference packing.
    pub shapes: Vec<Shape>,
    /// Centres (length).
    pub centres: Vec<Vec2>,
    /// Orientations (rad), uniform in `[0, 2π)`.
    pub angles: Vec<Real>,
    /// Box width (length).
    pub width: Real,
    /// Box height of the reference deposit (length).
    pub height: Real,
}

impl Packing {
    /// Σ area / (width × height).
    pub fn packing_fraction(&self) -> Real {
        self.shapes.iter().map(|s| s.area()).sum::<Real>() / (self.width * self.height)
    }
}

/// Inscribes a particle of `family` with parameter `eta` in every disk of `reference`,
/// with an orientation drawn uniformly in `[0, 2π)` from `seed`.
pub fn inscribe(
    reference: &DiskPacking,
    family: Family,
    eta: Real,
    seed: u64,
) -> Result<Packing, PackingError> {
    inscribe_with(reference, family, eta, None, seed)
}

/// As [`inscribe`], and for [`Family::Polygon`] the user polygon `polygon` (the same
/// orientations as any other family for a seed).
pub fn inscribe_with(
    reference: &DiskPacking,
    family: Family,
    eta: Real,
    polygon: Option<&PolygonDef>,
    seed: u64,
) -> Result<Packing, PackingError> {
    let mut g = rng(seed, 2);
    let mut shapes = Vec::with_capacity(reference.len());
    let mut angles = Vec::with_capacity(reference.len());
    for &r in &reference.radii {
        shapes.push(Shape::of(family, eta, polygon, r)?);
        let u: Real = g.random();
        angles.push(2.0 * PI * u);
    }
    Ok(Packing {
        shapes,
        centres: reference.centres.clone(),
        angles,
        width: reference.width,
        height: reference.height,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_rmin_gives_unit_mean_diameter() {
        let mean_r = 1.5 * (3.0 as Real).ln() * DEFAULT_RMIN;
        assert!((2.0 * mean_r - 1.0).abs() < 1e-12);
    }

    #[test]
    fn two_disks_on_the_floor_support_a_third() {
        let p = resting_on_two(Vec2::new(1.0, 1.0), 2.0, Vec2::new(3.0, 1.0), 2.0).unwrap();
        assert!((p - Vec2::new(2.0, 1.0 + 3f64.sqrt())).norm() < 1e-12);
        // A disk far to the side of both supports is not stable.
        assert!(resting_on_two(Vec2::new(0.0, 0.0), 1.0, Vec2::new(0.0, 1.5), 1.0).is_none());
    }

    #[test]
    fn a_small_deposit_is_dense_and_overlap_free() {
        let radii = sample_radii(300, DEFAULT_RMIN, 7).unwrap();
        let p = deposit(&radii, default_width(&radii)).unwrap();
        for i in 0..p.len() {
            for j in 0..i {
                let d = (p.centres[i] - p.centres[j]).norm();
                assert!(d >= (p.radii[i] + p.radii[j]) * (1.0 - 1e-9));
            }
        }
        assert!(p.packing_fraction() > 0.7, "{}", p.packing_fraction());
    }
}
