//! User-defined grains: a convex polygon given by its vertices, optionally rounded
//! (the set of points within a rounding radius of the polygon), placed with its
//! centroid at the particle's centre and scaled so that the farthest point of the
//! rounded outline from the centroid is the particle's circumradius R.
//!
//! [`PolygonDef`] is the validated definition as a scene file gives it (vertices in
//! either orientation, any unit); [`PolygonDef::shape`] builds the particle of a given
//! R. Area, centroid and polar moment are exact: Green's theorem on the outline's
//! straight sides and circular corner arcs, in closed form ([`outline_integrals`]);
//! a test checks them against parry's mass properties. Every refusal names the vertex
//! (numbered from 0 as written in the file) and the reason.
//!
//! This module does not detect contacts (the narrow phase does, through the parry
//! shape each [`RoundedPolygon`] carries) nor draw.

use super::{Outline, Segment};
use crate::math::{PI, Real, Vec2, cross};
use crate::parry::Hull;
use serde::{Deserialize, Serialize};

/// Most vertices a polygon may have: contact keys give a face 6 bits (`1 + face < 64`).
pub const MAX_POLYGON_VERTICES: usize = 62;

/// Why a polygon definition is refused; `vertex` numbers the vertices from 0 in the
/// order they were written.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PolygonError {
    /// Fewer than three vertices, or more than [`MAX_POLYGON_VERTICES`].
    #[error("{0} vertices given: a polygon needs from 3 to {MAX_POLYGON_VERTICES}")]
    Count(usize),
    /// A coordinate is not a finite number.
    #[error("vertex {vertex} has a coordinate that is not a finite number")]
    NotFinite {
        /// The vertex.
        vertex: usize,
    },
    /// Two vertices coincide.
    #[error("vertex {vertex} repeats vertex {other}")]
    Duplicate {
        /// The later vertex.
        vertex: usize,
        /// The earlier one it repeats.
        other: usize,
    },
    /// The vertices enclose no area (all on one line).
    #[error("the vertices enclose no area (they lie on one line)")]
    ZeroArea,
    /// A vertex lies on the line through its two neighbours.
    #[error("vertex {vertex} is collinear with its neighbours (remove it)")]
    Collinear {
        /// The vertex.
        vertex: usize,
    },
    /// The outline turns the other way at a vertex, or winds more than once.
    #[error("the polygon is not convex at vertex {vertex}")]
    NonConvex {
        /// The vertex.
        vertex: usize,
    },
    /// The rounding radius is negative or not finite.
    #[error("rounding radius {0} must be a finite number ≥ 0")]
    Rounding(Real),
}

impl PolygonError {
    /// The vertex the error is about, if any.
    pub fn vertex(&self) -> Option<usize> {
        match *self {
            PolygonError::NotFinite { vertex }
            | PolygonError::Duplicate { vertex, .. }
            | PolygonError::Collinear { vertex }
            | PolygonError::NonConvex { vertex } => Some(vertex),
            _ => None,
        }
    }
}

/// A validated polygon definition: the vertices as given (either orientation, any
/// unit) and the rounding radius in the same unit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "PolygonInput", into = "PolygonInput")]
pub struct PolygonDef {
    input: PolygonInput,
    /// Counter-clockwise, centroid of the rounded shape at the origin, scaled to R = 1.
    unit: Vec<Vec2>,
    /// Rounding radius for R = 1.
    unit_rounding: Real,
    /// Area, polar moment about the centroid, for R = 1.
    unit_area: Real,
    unit_polar: Real,
}

/// The definition as written: `vertices = [[x, y], ...]`, `rounding = r`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PolygonInput {
    /// The vertices, in order around the outline (either orientation).
    pub vertices: Vec<[Real; 2]>,
    /// Rounding radius, in the vertices' unit (default 0: sharp corners).
    #[serde(default)]
    pub rounding: Real,
}

impl TryFrom<PolygonInput> for PolygonDef {
    type Error = PolygonError;
    fn try_from(p: PolygonInput) -> Result<PolygonDef, PolygonError> {
        PolygonDef::new(&p.vertices, p.rounding)
    }
}

impl From<PolygonDef> for PolygonInput {
    fn from(d: PolygonDef) -> PolygonInput {
        d.input
    }
}

/// Relative tolerance under which two vertices coincide or three are collinear.
const DEGENERATE: Real = 1e-9;

impl PolygonDef {
    /// Validates a definition (see [`PolygonError`] for what is refused).
    pub fn new(vertices: &[[Real; 2]], rounding: Real) -> Result<PolygonDef, PolygonError> {
        let n = vertices.len();
        if !(3..=MAX_POLYGON_VERTICES).contains(&n) {
            return Err(PolygonError::Count(n));
        }
        if let Some(vertex) = vertices
            .iter()
            .position(|v| !(v[0].is_finite() && v[1].is_finite()))
        {
            return Err(PolygonError::NotFinite { vertex });
        }
        if !(rounding.is_finite() && rounding >= 0.0) {
            return Err(PolygonError::Rounding(rounding));
        }
        let v: Vec<Vec2> = vertices.iter().map(|p| Vec2::new(p[0], p[1])).collect();
        let size = v
            .iter()
            .flat_map(|a| v.iter().map(move |b| (a - b).norm()))
            .fold(0.0, Real::max);
        for j in 0..n {
            for i in 0..j {
                if (v[j] - v[i]).norm() <= DEGENERATE * size {
                    return Err(PolygonError::Duplicate {
                        vertex: j,
                        other: i,
                    });
                }
            }
        }
        let signed: Real = (0..n).map(|i| cross(v[i], v[(i + 1) % n])).sum::<Real>() * 0.5;
        if signed.abs() <= DEGENERATE * size * size {
            return Err(PolygonError::ZeroArea);
        }
        // Work counter-clockwise, remembering the user's numbering.
        let order: Vec<usize> = if signed > 0.0 {
            (0..n).collect()
        } else {
            (0..n).rev().collect()
        };
        let ccw: Vec<Vec2> = order.iter().map(|&i| v[i]).collect();
        let mut turning = 0.0;
        for k in 0..n {
            let (p, q, r) = (ccw[(k + n - 1) % n], ccw[k], ccw[(k + 1) % n]);
            let (e1, e2) = (q - p, r - q);
            let c = cross(e1, e2);
            if c.abs() <= DEGENERATE * e1.norm() * e2.norm() {
                return Err(PolygonError::Collinear { vertex: order[k] });
            }
            if c < 0.0 {
                return Err(PolygonError::NonConvex { vertex: order[k] });
            }
            turning += c.atan2(e1.dot(&e2));
            // All left turns, but winding twice (a pentagram): not convex.
            if turning > 2.0 * PI * (1.0 + 1e-9) {
                return Err(PolygonError::NonConvex { vertex: order[k] });
            }
        }
        // Centre on the rounded shape's centroid and scale the farthest point to 1.
        let (area, first, _) = outline_integrals(&rounded_outline(&ccw, rounding));
        let c = first / area;
        let reach = ccw.iter().map(|p| (p - c).norm()).fold(0.0, Real::max) + rounding;
        let k = 1.0 / reach;
        let unit: Vec<Vec2> = ccw.iter().map(|p| (p - c) * k).collect();
        let unit_rounding = rounding * k;
        let (unit_area, first, polar) = outline_integrals(&rounded_outline(&unit, unit_rounding));
        // About the centroid (≈ 0 now, removed exactly by the parallel-axis theorem).
        let cu = first / unit_area;
        Ok(PolygonDef {
            input: PolygonInput {
                vertices: vertices.to_vec(),
                rounding,
            },
            unit,
            unit_rounding,
            unit_area,
            unit_polar: polar - unit_area * cu.norm_squared(),
        })
    }

    /// The definition as written.
    pub fn input(&self) -> &PolygonInput {
        &self.input
    }

    /// The number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.unit.len()
    }

    /// `ν = area / (π R²)` (dimensionless), the same for every R.
    pub fn nu(&self) -> Real {
        self.unit_area / PI
    }

    /// The particle of circumradius `radius` (area, polar moment, geometry).
    pub fn shape(&self, radius: Real) -> (RoundedPolygon, Real, Real) {
        let vertices: Vec<Vec2> = self.unit.iter().map(|p| p * radius).collect();
        let rounding = self.unit_rounding * radius;
        (
            RoundedPolygon::new(vertices, rounding),
            self.unit_area * radius * radius,
            self.unit_polar * radius.powi(4),
        )
    }
}

/// A placed-ready user polygon in its body frame: counter-clockwise vertices around
/// the centroid, the rounding radius, the outward unit normal of each edge
/// `v[i] → v[i+1]`, and the parry shape the narrow phase queries.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(from = "RoundedPolygonData", into = "RoundedPolygonData")]
pub struct RoundedPolygon {
    vertices: Vec<Vec2>,
    normals: Vec<Vec2>,
    rounding: Real,
    hull: Hull,
}

#[derive(Serialize, Deserialize)]
struct RoundedPolygonData {
    vertices: Vec<Vec2>,
    rounding: Real,
}

impl From<RoundedPolygonData> for RoundedPolygon {
    fn from(d: RoundedPolygonData) -> RoundedPolygon {
        RoundedPolygon::new(d.vertices, d.rounding)
    }
}

impl From<RoundedPolygon> for RoundedPolygonData {
    fn from(p: RoundedPolygon) -> RoundedPolygonData {
        RoundedPolygonData {
            vertices: p.vertices,
            rounding: p.rounding,
        }
    }
}

impl PartialEq for RoundedPolygon {
    fn eq(&self, other: &Self) -> bool {
        self.vertices == other.vertices && self.rounding == other.rounding
    }
}

impl RoundedPolygon {
    /// From counter-clockwise convex vertices (validated by [`PolygonDef`]).
    fn new(vertices: Vec<Vec2>, rounding: Real) -> RoundedPolygon {
        let n = vertices.len();
        let normals = (0..n)
            .map(|i| {
                let e = vertices[(i + 1) % n] - vertices[i];
                Vec2::new(e.y, -e.x) / e.norm()
            })
            .collect();
        // Validated vertices are convex with no collinear triple: parry keeps them all.
        let hull = Hull::polygon(&vertices, rounding).unwrap_or_else(|| Hull::ball(rounding));
        RoundedPolygon {
            vertices,
            normals,
            rounding,
            hull,
        }
    }

    /// Vertices of the core polygon, counter-clockwise, body frame (length).
    pub fn vertices(&self) -> &[Vec2] {
        &self.vertices
    }
    /// Outward unit normal of edge `i` (from vertex `i` to `i + 1`), body frame.
    pub fn normals(&self) -> &[Vec2] {
        &self.normals
    }
    /// Rounding radius (length).
    pub fn rounding(&self) -> Real {
        self.rounding
    }
    /// The parry shape (body frame).
    pub fn hull(&self) -> &Hull {
        &self.hull
    }
    /// The exact boundary, counter-clockwise.
    pub fn outline(&self) -> Outline {
        rounded_outline(&self.vertices, self.rounding)
    }
    /// Largest distance from the centroid of a line tangent to the outline: the
    /// inscribed radius about the centroid (length).
    pub fn inradius(&self) -> Real {
        (0..self.vertices.len())
            .map(|i| self.normals[i].dot(&self.vertices[i]))
            .fold(Real::INFINITY, Real::min)
            + self.rounding
    }
    /// True if the body-frame point `p` is in the shape.
    pub fn contains(&self, p: Vec2) -> bool {
        let n = self.vertices.len();
        let inside = (0..n).all(|i| self.normals[i].dot(&(p - self.vertices[i])) <= 0.0);
        inside
            || (0..n).any(|i| {
                let (a, b) = (self.vertices[i], self.vertices[(i + 1) % n]);
                let e = b - a;
                let t = ((p - a).dot(&e) / e.norm_squared()).clamp(0.0, 1.0);
                (p - (a + e * t)).norm() <= self.rounding
            })
    }
}

/// The outline of the counter-clockwise convex polygon `v` rounded by `r`: at each
/// vertex an arc of radius `r` about it (none if `r = 0`), then the edge pushed out by
/// `r` along its normal.
fn rounded_outline(v: &[Vec2], r: Real) -> Outline {
    let n = v.len();
    let normal = |i: usize| {
        let e = v[(i + 1) % n] - v[i];
        Vec2::new(e.y, -e.x) / e.norm()
    };
    let mut segments = Vec::with_capacity(2 * n);
    let start = v[0] + normal(n - 1) * r;
    for i in 0..n {
        let (nin, nout) = (normal((i + n - 1) % n), normal(i));
        if r > 0.0 {
            let a0 = nin.y.atan2(nin.x);
            let sweep = cross(nin, nout).atan2(nin.dot(&nout));
            segments.push(Segment::Arc {
                centre: v[i],
                radius: r,
                start: a0,
                sweep,
            });
        }
        segments.push(Segment::Line {
            to: v[(i + 1) % n] + nout * r,
        });
    }
    Outline { start, segments }
}

/// Exact area, first moment `∫ x dA` and polar moment `∫ |x|² dA` about the origin of
/// the region a counter-clockwise outline of straight lines and circular arcs
/// encloses (Green's theorem: each line contributes the triangle it makes with the
/// origin, each arc the triangles to its centre plus its circular sector).
pub fn outline_integrals(o: &Outline) -> (Real, Vec2, Real) {
    // The signed triangle (0, a, b).
    let tri = |a: Vec2, b: Vec2| {
        let c = cross(a, b);
        (
            0.5 * c,
            (a + b) * (c / 6.0),
            c * (a.dot(&a) + a.dot(&b) + b.dot(&b)) / 12.0,
        )
    };
    let (mut area, mut first, mut polar) = (0.0, Vec2::zeros(), 0.0);
    let mut add = |(a, f, j): (Real, Vec2, Real)| {
        area += a;
        first += f;
        polar += j;
    };
    let mut at = o.start;
    for s in &o.segments {
        match *s {
            Segment::Line { to } => {
                add(tri(at, to));
                at = to;
            }
            Segment::Arc {
                centre,
                radius,
                start,
                sweep,
            } => {
                let end = start + sweep;
                let p1 = centre + Vec2::new(radius * end.cos(), radius * end.sin());
                add(tri(at, centre));
                add(tri(centre, p1));
                // The sector about its centre, moved to the origin.
                let a = 0.5 * radius * radius * sweep;
                let m = Vec2::new(end.sin() - start.sin(), start.cos() - end.cos())
                    * (radius.powi(3) / 3.0);
                let j = 0.25 * radius.powi(4) * sweep;
                add((
                    a,
                    m + centre * a,
                    j + 2.0 * centre.dot(&m) + centre.norm_squared() * a,
                ));
                at = p1;
            }
        }
    }
    (area, first, polar)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn regular(n: usize) -> Vec<[Real; 2]> {
        (0..n)
            .map(|k| {
                let a = 2.0 * PI * k as Real / n as Real;
                [a.cos(), a.sin()]
            })
            .collect()
    }

    #[test]
    fn a_regular_polygon_has_its_closed_form_area_and_moment() {
        for n in [3, 4, 5, 7] {
            let d = PolygonDef::new(&regular(n), 0.0).unwrap();
            let (_, area, j) = d.shape(2.0);
            let t = 2.0 * PI / n as Real;
            let a1 = 0.5 * n as Real * t.sin();
            // J = (A R²/6)(2 + cos t) for a regular polygon of circumradius R.
            let j1 = a1 / 6.0 * (2.0 + t.cos());
            assert!((area - 4.0 * a1).abs() < 1e-12, "{n}: {area}");
            assert!((j - 16.0 * j1).abs() < 1e-12, "{n}: {j}");
        }
    }

    #[test]
    fn a_fully_rounded_segment_of_zero_length_limit_is_a_disk() {
        // A tiny triangle rounded by 1: within O(ε) of the unit disk.
        let d = PolygonDef::new(&[[0.0, 0.0], [1e-6, 0.0], [0.0, 1e-6]], 1.0).unwrap();
        let (_, area, j) = d.shape(1.0);
        assert!((area - PI).abs() < 1e-5 && (j - 0.5 * PI).abs() < 1e-5);
    }

    #[test]
    fn either_orientation_gives_the_same_shape() {
        let mut v = vec![[0.0, 0.0], [3.0, 0.0], [3.5, 1.0], [0.5, 2.0]];
        let a = PolygonDef::new(&v, 0.2).unwrap();
        v.reverse();
        let b = PolygonDef::new(&v, 0.2).unwrap();
        assert!((a.nu() - b.nu()).abs() < 1e-14);
        let (pa, ..) = a.shape(1.0);
        let far = pa.vertices().iter().map(|p| p.norm()).fold(0.0, Real::max) + pa.rounding();
        assert!((far - 1.0).abs() < 1e-14);
    }

    #[test]
    fn bad_input_names_the_vertex() {
        let sq = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        assert_eq!(PolygonDef::new(&sq[..2], 0.0), Err(PolygonError::Count(2)));
        let mut v = sq.to_vec();
        v[2] = [Real::NAN, 1.0];
        assert_eq!(
            PolygonDef::new(&v, 0.0),
            Err(PolygonError::NotFinite { vertex: 2 })
        );
        let v = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [1.0, 0.0]];
        assert_eq!(
            PolygonDef::new(&v, 0.0),
            Err(PolygonError::Duplicate {
                vertex: 3,
                other: 1
            })
        );
        let v = [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]];
        assert_eq!(PolygonDef::new(&v, 0.0), Err(PolygonError::ZeroArea));
        let v = [[0.0, 0.0], [0.5, 0.0], [1.0, 0.0], [1.0, 1.0]];
        assert_eq!(
            PolygonDef::new(&v, 0.0),
            Err(PolygonError::Collinear { vertex: 1 })
        );
        let v = [[0.0, 0.0], [1.0, 0.0], [0.5, 0.2], [1.0, 1.0], [0.0, 1.0]];
        assert_eq!(
            PolygonDef::new(&v, 0.0),
            Err(PolygonError::NonConvex { vertex: 2 })
        );
        let star: Vec<[Real; 2]> = (0..5)
            .map(|k| {
                let a = 4.0 * PI * k as Real / 5.0;
                [a.cos(), a.sin()]
            })
            .collect();
        assert!(matches!(
            PolygonDef::new(&star, 0.0),
            Err(PolygonError::NonConvex { .. })
        ));
        assert_eq!(
            PolygonDef::new(&sq, -0.1),
            Err(PolygonError::Rounding(-0.1))
        );
    }
}

#[cfg(test)]
mod parry_check {
    //! The closed forms against parry's mass properties (an independent computation).
    use super::*;
    use crate::parry::{Hull, mass_properties};

    #[test]
    fn area_centroid_and_polar_moment_agree_with_parry() {
        let shapes: [&[[Real; 2]]; 3] = [
            &[[0.0, 0.0], [3.0, 0.0], [3.5, 1.0], [0.5, 2.0]],
            &[[1.0, 0.0], [0.0, 1.0], [-1.0, 0.2], [-0.4, -0.9]],
            &[[0.0, 0.0], [1.0, 0.0], [0.0, 0.2]],
        ];
        for v in shapes {
            let d = PolygonDef::new(v, 0.0).unwrap();
            let (p, area, polar) = d.shape(1.3);
            let (pa, pc, pj) = mass_properties(&Hull::polygon(p.vertices(), 0.0).unwrap());
            assert!((area - pa).abs() < 1e-12 * pa, "{area} vs {pa}");
            assert!(pc.norm() < 1e-12, "centroid {pc}");
            assert!((polar - pj).abs() < 1e-12 * pj, "{polar} vs {pj}");
        }
    }

    #[test]
    fn a_rounded_polygon_is_the_limit_of_its_fine_polygonisations() {
        // parry sums no arcs: compare with the outline cut into fine chords (error
        // O(1/k²) in the number of chords per corner).
        let d = PolygonDef::new(&[[0.0, 0.0], [3.0, 0.0], [3.5, 1.0], [0.5, 2.0]], 0.4).unwrap();
        let (p, area, polar) = d.shape(1.0);
        let mut pts = Vec::new();
        let o = p.outline();
        for s in &o.segments {
            match *s {
                Segment::Line { to } => pts.push(to),
                Segment::Arc {
                    centre,
                    radius,
                    start,
                    sweep,
                } => {
                    for i in 1..=400 {
                        let a = start + sweep * i as Real / 400.0;
                        pts.push(centre + Vec2::new(radius * a.cos(), radius * a.sin()));
                    }
                }
            }
        }
        pts.dedup_by(|a, b| (*a - *b).norm() < 1e-12);
        let (pa, pc, pj) = mass_properties(&Hull::polygon(&pts, 0.0).unwrap());
        assert!((area - pa).abs() < 1e-5 * area, "{area} vs {pa}");
        assert!(pc.norm() < 1e-5, "{pc}");
        assert!((polar - pj).abs() < 1e-5 * polar, "{polar} vs {pj}");
        assert!(area > pa && polar > pj, "chords cut inside the arcs");
    }
}
