//! The η-set of particle shapes (PROTOCOL.md §1): disk, A trimer, B rounded-cap
//! rectangle, C truncated triangle, D elongated hexagon.
//!
//! Every shape has a circumscribing circle of radius `R` and a concentric inscribed
//! circle of radius `R − ΔR`; the shape parameter is `η = ΔR / R` and `s = 1 − η`.
//! A [`Shape`] is built from `(family, η, R)` by [`Shape::new`], which refuses an η
//! outside the family's range (never clamps). It carries its exact geometry in the
//! body frame (centroid at the origin), its exact area, its polar second moment of
//! area about the centroid, and `ν = area / (π R²)`.
//!
//! Areas and moments are exact: closed forms for disks and rounded-cap rectangles,
//! Green's theorem on the three outer arcs for the trimer (the **union** of its lobes,
//! overlaps counted once — a generic compound shape that sums its parts would be
//! 30–90 % too large), and the shoelace formulas for the polygons. Masses follow from an
//! areal density chosen by the caller (`mass = density × area`).
//!
//! Beside the η-set, a scene may define its own grain: a convex polygon, optionally
//! rounded ([`Family::Polygon`], built by [`Shape::polygon`] from a validated
//! [`PolygonDef`], see `polygon`). It has no η: its η is reported as 0.
//!
//! This module does not detect contacts nor draw; it only describes shapes.

mod polygon;

pub use polygon::{
    MAX_POLYGON_VERTICES, PolygonDef, PolygonError, PolygonInput, RoundedPolygon, outline_integrals,
};

use crate::math::{PI, Real, Vec2};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;
use std::sync::Arc;

/// `η0 = 1 − √3/2 ≈ 0.134`: at η0 both the truncated triangle (C) and the elongated
/// hexagon (D) are the regular hexagon; it is the lower end of their η ranges.
pub const ETA0: Real = 1.0 - 0.866_025_403_784_438_6;

/// A particle shape family of the η-set.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Family {
    /// Circle; only η = 0.
    Disk,
    /// A: three equal overlapping disks, 120° apart (non-convex).
    Trimer,
    /// B: a rectangle capped by two half-disks (a "stadium" or 2D spherocylinder).
    RoundedRectangle,
    /// C: a hexagon with three alternate sides tangent to the inscribed circle.
    TruncatedTriangle,
    /// D: an equiangular hexagon elongated along its tip-to-tip axis.
    ElongatedHexagon,
    /// A user-defined convex polygon, optionally rounded (a scene's `[packing.polygon]`);
    /// not of the η-set: it has no η, and is not in [`Family::ALL`].
    Polygon,
}

impl Family {
    /// Every family, in the order the explorer cycles through them.
    pub const ALL: [Family; 5] = [
        Family::Disk,
        Family::Trimer,
        Family::RoundedRectangle,
        Family::TruncatedTriangle,
        Family::ElongatedHexagon,
    ];

    /// The benchmark's letter: `disk`, `A`, `B`, `C`, `D`.
    pub fn letter(self) -> &'static str {
        match self {
            Family::Disk => "disk",
            Family::Trimer => "A",
            Family::RoundedRectangle => "B",
            Family::TruncatedTriangle => "C",
            Family::ElongatedHexagon => "D",
            Family::Polygon => "P",
        }
    }

    /// A readable name: `disk`, `trimer`, `rounded-rectangle`, ...
    pub fn name(self) -> &'static str {
        match self {
            Family::Disk => "disk",
            Family::Trimer => "trimer",
            Family::RoundedRectangle => "rounded-rectangle",
            Family::TruncatedTriangle => "truncated-triangle",
            Family::ElongatedHexagon => "elongated-hexagon",
            Family::Polygon => "polygon",
        }
    }

    /// The valid η range as `(low, high, high_included)`; the low end is always included.
    pub fn eta_range(self) -> (Real, Real, bool) {
        match self {
            Family::Disk => (0.0, 0.0, true),
            // (choice) beyond 1/2 the three lobes leave a hole at the centre.
            Family::Trimer => (0.0, 0.5, true),
            Family::RoundedRectangle => (0.0, 1.0, false),
            Family::TruncatedTriangle => (ETA0, 0.5, true),
            Family::ElongatedHexagon => (ETA0, 1.0, false),
            // No η: the one value stored is 0.
            Family::Polygon => (0.0, 0.0, true),
        }
    }

    /// The valid η range written for people, e.g. `0 ≤ η ≤ 0.5`.
    pub fn eta_range_text(self) -> String {
        if self == Family::Polygon {
            return "a polygon has no η (its shape is its vertices)".to_string();
        }
        let (lo, hi, inc) = self.eta_range();
        let lo_txt = if lo == ETA0 {
            "η0 = 1 − √3/2 ≈ 0.13397".to_string()
        } else {
            format!("{lo}")
        };
        if lo == hi {
            format!("η = {lo} only")
        } else {
            format!("{lo_txt} ≤ η {} {hi}", if inc { "≤" } else { "<" })
        }
    }

    /// True if `eta` lies in this family's range.
    pub fn accepts(self, eta: Real) -> bool {
        let (lo, hi, inc) = self.eta_range();
        eta.is_finite() && eta >= lo && if inc { eta <= hi } else { eta < hi }
    }

    /// True for the families of the η-set (all but [`Family::Polygon`]).
    pub fn has_eta(self) -> bool {
        self != Family::Polygon
    }

    /// The families a scene can switch between, in the explorer's order: the η-set,
    /// then the scene's polygon if it defines one.
    pub fn cycle(with_polygon: bool) -> Vec<Family> {
        let mut v = Family::ALL.to_vec();
        if with_polygon {
            v.push(Family::Polygon);
        }
        v
    }

    /// The family after this one in [`Family::cycle`]`(with_polygon)`, wrapping.
    pub fn next_in(self, with_polygon: bool) -> Family {
        let c = Family::cycle(with_polygon);
        let i = c.iter().position(|f| *f == self).unwrap_or(c.len() - 1);
        c[(i + 1) % c.len()]
    }

    /// The family before this one in [`Family::cycle`]`(with_polygon)`, wrapping.
    pub fn previous_in(self, with_polygon: bool) -> Family {
        let c = Family::cycle(with_polygon);
        let i = c.iter().position(|f| *f == self).unwrap_or(0);
        c[(i + c.len() - 1) % c.len()]
    }

    /// The next family in [`Family::ALL`], wrapping.
    pub fn next(self) -> Family {
        let i = Family::ALL.iter().position(|f| *f == self).unwrap_or(0);
        Family::ALL[(i + 1) % Family::ALL.len()]
    }

    /// The previous family in [`Family::ALL`], wrapping.
    pub fn previous(self) -> Family {
        let i = Family::ALL.iter().position(|f| *f == self).unwrap_or(0);
        Family::ALL[(i + Family::ALL.len() - 1) % Family::ALL.len()]
    }

    /// The η the explorer and examples use when none is given: 0 for disks, 0.3 for the
    /// trimer and B, η0 (the regular hexagon) for C and D.
    pub fn default_eta(self) -> Real {
        match self {
            Family::Disk => 0.0,
            Family::Trimer | Family::RoundedRectangle => 0.3,
            Family::TruncatedTriangle | Family::ElongatedHexagon => ETA0,
            Family::Polygon => 0.0,
        }
    }
}

impl fmt::Display for Family {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The names accepted for a family on the command line and in scene files.
pub const FAMILY_NAMES: &str = "disk, A|trimer, B|rounded-rectangle, C|truncated-triangle, D|elongated-hexagon, P|polygon (with [packing.polygon] vertices)";

impl FromStr for Family {
    type Err = ShapeError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "disk" | "disc" | "circle" => Ok(Family::Disk),
            "a" | "trimer" => Ok(Family::Trimer),
            "b" | "rounded-rectangle" | "rounded" | "stadium" => Ok(Family::RoundedRectangle),
            "c" | "truncated-triangle" | "triangle" => Ok(Family::TruncatedTriangle),
            "d" | "elongated-hexagon" | "hexagon" => Ok(Family::ElongatedHexagon),
            "p" | "polygon" => Ok(Family::Polygon),
            _ => Err(ShapeError::UnknownFamily(s.to_string())),
        }
    }
}

/// Parses an η value: a decimal number, or `eta0` for η0 = 1 − √3/2 exactly.
pub fn parse_eta(s: &str) -> Result<Real, ShapeError> {
    let t = s.trim();
    if t.eq_ignore_ascii_case("eta0") || t == "η0" {
        return Ok(ETA0);
    }
    match t.parse::<Real>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(ShapeError::NotANumber(s.to_string())),
    }
}

/// Why a shape could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ShapeError {
    /// η is outside the family's range.
    #[error("η = {eta} is outside the range of family {family} ({letter}): allowed {range}")]
    EtaOutOfRange {
        /// Family name.
        family: &'static str,
        /// Family letter.
        letter: &'static str,
        /// The value given.
        eta: Real,
        /// The allowed range, for people.
        range: String,
    },
    /// The circumscribed radius is not a positive finite number.
    #[error("radius R = {0} must be a positive finite number")]
    BadRadius(Real),
    /// The family name is unknown.
    #[error("unknown shape family '{0}': allowed {FAMILY_NAMES}")]
    UnknownFamily(String),
    /// η is not a number.
    #[error("η '{0}' is not a number (write e.g. 0.3, or eta0 for 1 − √3/2)")]
    NotANumber(String),
    /// A polygon is defined by its vertices, not by a family and η.
    #[error(
        "a polygon is defined by its vertices (a scene's [packing.polygon]; grains shape --scene FILE), not by a family and η"
    )]
    PolygonNeedsVertices,
}

/// A convex polygon with at most six vertices, counter-clockwise, in the body frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Polygon {
    count: u8,
    vertices: [Vec2; 6],
}

impl Polygon {
    /// Builds a polygon from counter-clockwise vertices, dropping repeated vertices
    /// (closer than `1e-12 R`) so that degenerate sides (C at η = 1/2) do not exist.
    fn from_vertices(points: &[Vec2], radius: Real) -> Polygon {
        let mut v = [Vec2::zeros(); 6];
        let mut n = 0usize;
        for p in points {
            if n > 0 && (p - v[n - 1]).norm() <= 1e-12 * radius {
                continue;
            }
            v[n] = *p;
            n += 1;
        }
        while n > 1 && (v[n - 1] - v[0]).norm() <= 1e-12 * radius {
            n -= 1;
        }
        Polygon {
            count: n as u8,
            vertices: v,
        }
    }

    /// The vertices, counter-clockwise, in the body frame.
    pub fn vertices(&self) -> &[Vec2] {
        &self.vertices[..self.count as usize]
    }

    /// Signed area (positive for counter-clockwise vertices), shoelace formula.
    pub fn area(&self) -> Real {
        let v = self.vertices();
        let n = v.len();
        (0..n)
            .map(|i| crate::math::cross(v[i], v[(i + 1) % n]))
            .sum::<Real>()
            * 0.5
    }

    /// Polar second moment of area about the origin, exact for a polygon.
    pub fn polar_moment(&self) -> Real {
        let v = self.vertices();
        let n = v.len();
        let mut j = 0.0;
        for i in 0..n {
            let (a, b) = (v[i], v[(i + 1) % n]);
            let c = crate::math::cross(a, b);
            j += c * (a.dot(&a) + a.dot(&b) + b.dot(&b));
        }
        j / 12.0
    }

    /// Centroid, exact for a polygon.
    pub fn centroid(&self) -> Vec2 {
        let v = self.vertices();
        let n = v.len();
        let mut c = Vec2::zeros();
        for i in 0..n {
            let (a, b) = (v[i], v[(i + 1) % n]);
            c += (a + b) * crate::math::cross(a, b);
        }
        c / (6.0 * self.area())
    }
}

/// The exact geometry of a shape in its body frame (centroid at the origin).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Geometry {
    /// A disk of the given radius.
    Disk {
        /// Radius (length).
        radius: Real,
    },
    /// Three disks of radius `lobe_radius` centred at distance `lobe_offset` from the
    /// origin at angles 0°, 120°, 240° in the body frame.
    Trimer {
        /// Radius `a R` of each lobe (length).
        lobe_radius: Real,
        /// Distance `d R = (1 − a) R` of each lobe's centre from the centroid (length).
        lobe_offset: Real,
    },
    /// The set of points within `cap_radius` of the segment from `(−half_length, 0)`
    /// to `(+half_length, 0)`.
    RoundedRectangle {
        /// Half the length of the core segment, `η R` (length).
        half_length: Real,
        /// Radius of the caps and half-width of the rectangle, `s R` (length).
        cap_radius: Real,
    },
    /// A convex polygon (C and D).
    Polygon(Polygon),
    /// A user-defined convex polygon, optionally rounded (shared: every particle of a
    /// packing has its own size, but copying a shape only counts a reference).
    Rounded(Arc<RoundedPolygon>),
}

/// A particle shape of the η-set (or a user polygon), with its exact area and moment of
/// inertia.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Shape {
    family: Family,
    eta: Real,
    radius: Real,
    geometry: Geometry,
    area: Real,
    polar_moment: Real,
}

impl Shape {
    /// Builds the shape of `family` with parameter `eta` and circumscribed radius `radius`.
    ///
    /// Errors if η is outside the family's range (see [`Family::eta_range_text`]) or the
    /// radius is not positive.
    pub fn new(family: Family, eta: Real, radius: Real) -> Result<Shape, ShapeError> {
        if !(radius.is_finite() && radius > 0.0) {
            return Err(ShapeError::BadRadius(radius));
        }
        if !family.accepts(eta) {
            return Err(ShapeError::EtaOutOfRange {
                family: family.name(),
                letter: family.letter(),
                eta,
                range: family.eta_range_text(),
            });
        }
        let r = radius;
        let s = 1.0 - eta;
        let (geometry, area, polar_moment) = match family {
            Family::Polygon => return Err(ShapeError::PolygonNeedsVertices),
            Family::Disk => (
                Geometry::Disk { radius: r },
                PI * r * r,
                0.5 * PI * r.powi(4),
            ),
            // At η = 0 the three lobes coincide: the trimer is the disk, and is given
            // the disk's geometry so that a contact is one point, not nine copies of
            // it (which multiply MD's stiffness by up to nine and blow up its step).
            Family::Trimer if eta == 0.0 => (
                Geometry::Disk { radius: r },
                PI * r * r,
                0.5 * PI * r.powi(4),
            ),
            Family::Trimer => {
                let a = (1.0 - s + s * s) / (2.0 - s);
                let d = 1.0 - a;
                let (area1, j1) = trimer_unit_area_and_moment(s);
                (
                    Geometry::Trimer {
                        lobe_radius: a * r,
                        lobe_offset: d * r,
                    },
                    area1 * r * r,
                    j1 * r.powi(4),
                )
            }
            Family::RoundedRectangle => {
                let (h, c) = (eta, s);
                let area1 = 4.0 * h * c + PI * c * c;
                // Rectangle 2h × 2c plus two half-disks of radius c whose flat sides
                // are at x = ±h (parallel-axis theorem, worked out in closed form).
                let j1 = 4.0 / 3.0 * h * c * (h * h + c * c)
                    + 0.5 * PI * c.powi(4)
                    + PI * c * c * h * h
                    + 8.0 / 3.0 * h * c.powi(3);
                (
                    Geometry::RoundedRectangle {
                        half_length: h * r,
                        cap_radius: c * r,
                    },
                    area1 * r * r,
                    j1 * r.powi(4),
                )
            }
            Family::TruncatedTriangle => {
                // Three chords at distance s with normals at 30°, 150°, 270°: their
                // end points are at the normal's angle ± acos(s). At η0 this is the
                // regular hexagon with corners at 0°, 60°, ..., like D.
                let beta = s.clamp(-1.0, 1.0).acos();
                let mut pts = Vec::with_capacity(6);
                for k in 0..3 {
                    let alpha = PI / 6.0 + 2.0 * PI / 3.0 * k as Real;
                    for ang in [alpha - beta, alpha + beta] {
                        pts.push(Vec2::new(r * ang.cos(), r * ang.sin()));
                    }
                }
                let p = Polygon::from_vertices(&pts, r);
                (Geometry::Polygon(p), p.area(), p.polar_moment())
            }
            Family::ElongatedHexagon => {
                let xc = 1.0 - s / 3f64.sqrt();
                let pts = [
                    Vec2::new(r, 0.0),
                    Vec2::new(xc * r, s * r),
                    Vec2::new(-xc * r, s * r),
                    Vec2::new(-r, 0.0),
                    Vec2::new(-xc * r, -s * r),
                    Vec2::new(xc * r, -s * r),
                ];
                let p = Polygon::from_vertices(&pts, r);
                (Geometry::Polygon(p), p.area(), p.polar_moment())
            }
        };
        Ok(Shape {
            family,
            eta,
            radius,
            geometry,
            area,
            polar_moment,
        })
    }

    /// The user polygon `def` scaled to the circumradius `radius`.
    pub fn polygon(def: &PolygonDef, radius: Real) -> Result<Shape, ShapeError> {
        if !(radius.is_finite() && radius > 0.0) {
            return Err(ShapeError::BadRadius(radius));
        }
        let (p, area, polar_moment) = def.shape(radius);
        Ok(Shape {
            family: Family::Polygon,
            eta: 0.0,
            radius,
            geometry: Geometry::Rounded(Arc::new(p)),
            area,
            polar_moment,
        })
    }

    /// The shape of `family` and `eta` (or the scene's polygon `def` when the family is
    /// [`Family::Polygon`]) of circumradius `radius`.
    pub fn of(
        family: Family,
        eta: Real,
        def: Option<&PolygonDef>,
        radius: Real,
    ) -> Result<Shape, ShapeError> {
        match (family, def) {
            (Family::Polygon, Some(d)) => Shape::polygon(d, radius),
            _ => Shape::new(family, eta, radius),
        }
    }

    /// The family.
    pub fn family(&self) -> Family {
        self.family
    }
    /// The shape parameter η = ΔR / R (dimensionless).
    pub fn eta(&self) -> Real {
        self.eta
    }
    /// Radius R of the circumscribing circle (length).
    pub fn circumradius(&self) -> Real {
        self.radius
    }
    /// Radius (1 − η) R of the inscribed circle (length); for a user polygon the
    /// largest circle about its centroid that it contains.
    pub fn inradius(&self) -> Real {
        match &self.geometry {
            Geometry::Rounded(p) => p.inradius(),
            _ => (1.0 - self.eta) * self.radius,
        }
    }
    /// The exact geometry in the body frame.
    pub fn geometry(&self) -> &Geometry {
        &self.geometry
    }
    /// Exact area (length²).
    pub fn area(&self) -> Real {
        self.area
    }
    /// `ν = area / (π R²)` (dimensionless).
    pub fn nu(&self) -> Real {
        self.area / (PI * self.radius * self.radius)
    }
    /// Polar second moment of area about the centroid, `∫ |x|² dA` (length⁴); the
    /// moment of inertia is this times the areal density.
    pub fn polar_moment(&self) -> Real {
        self.polar_moment
    }
    /// The largest distance from the centroid of the line of a contact normal through
    /// a point of the boundary (length): 0 for a disk (every normal passes through its
    /// centre), the lobe offset for a trimer and the core half-length for a rounded-cap
    /// rectangle (normals pass through a lobe's or a cap's centre, or cross the flank),
    /// the circumradius for a polygon (a vertex pressed by any face). A normal force at
    /// this lever turns the body as well as pushing it: the contact's effective mass
    /// along its normal is `1 / (1/m + ℓ²/I)`, which sets MD's contact time.
    pub fn normal_lever(&self) -> Real {
        match self.geometry {
            Geometry::Disk { .. } => 0.0,
            Geometry::Trimer { lobe_offset, .. } => lobe_offset,
            Geometry::RoundedRectangle { half_length, .. } => half_length,
            Geometry::Polygon(_) | Geometry::Rounded(_) => self.radius,
        }
    }

    /// The shape as parry sees it, in its body frame: a ball, parry's compound of three
    /// balls for a trimer (for detection only: a compound's mass properties sum its
    /// parts), a capsule, a convex polygon, or the user polygon's own hull. The narrow
    /// phase's hand-written routines do not use it; the oracle test and the benchmarks
    /// compare them with it.
    pub fn hull(&self) -> crate::parry::Hull {
        use crate::parry::Hull;
        match &self.geometry {
            Geometry::Disk { radius } => Hull::ball(*radius),
            Geometry::Trimer {
                lobe_radius,
                lobe_offset,
            } => Hull::compound(
                &trimer_lobe_centres(*lobe_offset).map(|c| (c, Hull::ball(*lobe_radius))),
            ),
            Geometry::RoundedRectangle {
                half_length,
                cap_radius,
            } if *half_length > 0.0 => Hull::capsule_x(*half_length, *cap_radius),
            Geometry::RoundedRectangle { cap_radius, .. } => Hull::ball(*cap_radius),
            Geometry::Polygon(p) => {
                Hull::polygon(p.vertices(), 0.0).unwrap_or_else(|| Hull::ball(self.radius))
            }
            Geometry::Rounded(p) => p.hull().clone(),
        }
    }

    /// Mass for an areal density (mass / length²).
    pub fn mass(&self, density: Real) -> Real {
        density * self.area
    }
    /// Moment of inertia about the centroid for an areal density (mass · length²).
    pub fn inertia(&self, density: Real) -> Real {
        density * self.polar_moment
    }

    /// True if the body-frame point `p` is inside the shape (or on its border).
    pub fn contains(&self, p: Vec2) -> bool {
        match self.geometry {
            Geometry::Rounded(ref poly) => poly.contains(p),
            Geometry::Disk { radius } => p.norm_squared() <= radius * radius,
            Geometry::Trimer {
                lobe_radius,
                lobe_offset,
            } => trimer_lobe_centres(lobe_offset)
                .iter()
                .any(|c| (p - c).norm_squared() <= lobe_radius * lobe_radius),
            Geometry::RoundedRectangle {
                half_length,
                cap_radius,
            } => {
                let x = p.x.clamp(-half_length, half_length);
                (p - Vec2::new(x, 0.0)).norm_squared() <= cap_radius * cap_radius
            }
            Geometry::Polygon(poly) => {
                let v = poly.vertices();
                let n = v.len();
                (0..n).all(|i| crate::math::cross(v[(i + 1) % n] - v[i], p - v[i]) >= 0.0)
            }
        }
    }
}

/// One piece of a shape's boundary: a straight line or a circular arc.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Segment {
    /// A straight line from the current point to `to`.
    Line {
        /// End point.
        to: Vec2,
    },
    /// A counter-clockwise circular arc about `centre`, from the polar angle `start`
    /// (rad) through `sweep` (rad, positive); it begins at the current point.
    Arc {
        /// Centre.
        centre: Vec2,
        /// Radius (length).
        radius: Real,
        /// Start angle (rad).
        start: Real,
        /// Sweep (rad).
        sweep: Real,
    },
}

/// The exact closed boundary of a shape, counter-clockwise: a start point and the
/// segments that follow it. A disk is one full arc.
#[derive(Clone, Debug, PartialEq)]
pub struct Outline {
    /// First point of the boundary.
    pub start: Vec2,
    /// Boundary segments, in order; the last one ends at `start`.
    pub segments: Vec<Segment>,
}

impl Outline {
    /// The outline moved to a body at `centre` with orientation `angle` (rad).
    pub fn placed(&self, centre: Vec2, angle: Real) -> Outline {
        let (s, c) = angle.sin_cos();
        let tf = |p: Vec2| centre + crate::math::rotate_cs(p, c, s);
        Outline {
            start: tf(self.start),
            segments: self
                .segments
                .iter()
                .map(|seg| match *seg {
                    Segment::Line { to } => Segment::Line { to: tf(to) },
                    Segment::Arc {
                        centre: ac,
                        radius,
                        start,
                        sweep,
                    } => Segment::Arc {
                        centre: tf(ac),
                        radius,
                        start: start + angle,
                        sweep,
                    },
                })
                .collect(),
        }
    }
}

impl Shape {
    /// The exact boundary in the body frame, for drawing.
    pub fn outline(&self) -> Outline {
        let arc = |centre: Vec2, radius: Real, start: Real, sweep: Real| Segment::Arc {
            centre,
            radius,
            start,
            sweep,
        };
        let at = |centre: Vec2, radius: Real, ang: Real| {
            centre + Vec2::new(radius * ang.cos(), radius * ang.sin())
        };
        match self.geometry {
            Geometry::Rounded(ref p) => p.outline(),
            Geometry::Disk { radius } => Outline {
                start: Vec2::new(radius, 0.0),
                segments: vec![arc(Vec2::zeros(), radius, 0.0, 2.0 * PI)],
            },
            Geometry::Trimer {
                lobe_radius,
                lobe_offset,
            } => {
                let t = trimer_arc_half_angle(1.0 - self.eta);
                let centres = trimer_lobe_centres(lobe_offset);
                let phis = [0.0, 2.0 * PI / 3.0, -2.0 * PI / 3.0];
                Outline {
                    start: at(centres[0], lobe_radius, -t),
                    segments: (0..3)
                        .map(|k| arc(centres[k], lobe_radius, phis[k] - t, 2.0 * t))
                        .collect(),
                }
            }
            Geometry::RoundedRectangle {
                half_length: h,
                cap_radius: c,
            } => Outline {
                start: Vec2::new(h, -c),
                segments: vec![
                    arc(Vec2::new(h, 0.0), c, -PI / 2.0, PI),
                    Segment::Line {
                        to: Vec2::new(-h, c),
                    },
                    arc(Vec2::new(-h, 0.0), c, PI / 2.0, PI),
                    Segment::Line {
                        to: Vec2::new(h, -c),
                    },
                ],
            },
            Geometry::Polygon(p) => {
                let v = p.vertices();
                Outline {
                    start: v[0],
                    segments: v
                        .iter()
                        .skip(1)
                        .chain(std::iter::once(&v[0]))
                        .map(|&to| Segment::Line { to })
                        .collect(),
                }
            }
        }
    }
}

/// Centres of a trimer's three lobes in the body frame, at angles 0°, 120°, 240°.
pub fn trimer_lobe_centres(lobe_offset: Real) -> [Vec2; 3] {
    let (s3, c3) = (2.0 * PI / 3.0).sin_cos();
    [
        Vec2::new(lobe_offset, 0.0),
        Vec2::new(lobe_offset * c3, lobe_offset * s3),
        Vec2::new(lobe_offset * c3, -lobe_offset * s3),
    ]
}

/// Half-angle `θv` of the outer arc of each trimer lobe, seen from the lobe's centre
/// (R = 1): the arc runs from −θv to θv around the lobe centred at `(d, 0)`.
pub fn trimer_arc_half_angle(s: Real) -> Real {
    let a = (1.0 - s + s * s) / (2.0 - s);
    let d = 1.0 - a;
    (s * 3f64.sqrt() / 2.0).atan2(s / 2.0 - d)
}

/// Area and polar moment of the union of a trimer's lobes for R = 1, by Green's
/// theorem on its boundary: three arcs, each from −θv to θv about its lobe centre.
///
/// Area = ½∮(x dy − y dx), polar moment = ¼∮ r² (x dy − y dx); on the arc
/// `p = c + a(cos θ, sin θ)` with `c = (d, 0)`: `x dy − y dx = (a² + a d cos θ) dθ` and
/// `r² = d² + a² + 2 a d cos θ`, both integrated in closed form.
fn trimer_unit_area_and_moment(s: Real) -> (Real, Real) {
    let a = (1.0 - s + s * s) / (2.0 - s);
    let d = 1.0 - a;
    let t = trimer_arc_half_angle(s);
    let (st, ct) = t.sin_cos();
    let area = 3.0 * (a * a * t + a * d * st);
    // ∫_{−t}^{t} (A + B cos θ)(C cos θ + D) dθ with A = d² + a², B = 2ad, C = ad, D = a².
    let (aa, bb, cc, dd) = (d * d + a * a, 2.0 * a * d, a * d, a * a);
    let integral = 2.0 * aa * dd * t + 2.0 * (aa * cc + bb * dd) * st + bb * cc * (t + st * ct);
    (area, 3.0 * 0.25 * integral)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn families_parse_from_letters_and_names() {
        for f in Family::ALL {
            assert_eq!(f.letter().parse::<Family>().unwrap(), f);
            assert_eq!(f.name().parse::<Family>().unwrap(), f);
        }
        assert!("E".parse::<Family>().is_err());
    }

    #[test]
    fn out_of_range_eta_is_refused_with_the_range() {
        let e = Shape::new(Family::TruncatedTriangle, 0.05, 1.0).unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("truncated-triangle") && msg.contains("0.5"),
            "{msg}"
        );
        assert!(Shape::new(Family::Disk, 0.1, 1.0).is_err());
        assert!(Shape::new(Family::RoundedRectangle, 1.0, 1.0).is_err());
        assert!(Shape::new(Family::Trimer, 0.5, 1.0).is_ok());
        assert!(Shape::new(Family::Trimer, 0.51, 1.0).is_err());
        assert!(Shape::new(Family::ElongatedHexagon, ETA0, 1.0).is_ok());
        assert!(Shape::new(Family::Disk, 0.0, -1.0).is_err());
        assert!(Shape::new(Family::Disk, Real::NAN, 1.0).is_err());
    }

    #[test]
    fn c_and_d_are_the_regular_hexagon_at_eta0() {
        let c = Shape::new(Family::TruncatedTriangle, ETA0, 1.0).unwrap();
        let d = Shape::new(Family::ElongatedHexagon, ETA0, 1.0).unwrap();
        let (Geometry::Polygon(pc), Geometry::Polygon(pd)) = (c.geometry(), d.geometry()) else {
            panic!("polygons expected")
        };
        assert_eq!(pc.vertices().len(), 6);
        for (a, b) in pc.vertices().iter().zip(pd.vertices()) {
            assert!((a - b).norm() < 1e-12, "{a} vs {b}");
        }
    }

    #[test]
    fn c_at_one_half_is_a_triangle() {
        let c = Shape::new(Family::TruncatedTriangle, 0.5, 1.0).unwrap();
        let Geometry::Polygon(p) = c.geometry() else {
            panic!()
        };
        assert_eq!(p.vertices().len(), 3);
    }

    #[test]
    fn contains_agrees_with_radii() {
        for f in Family::ALL {
            let s = Shape::new(f, f.default_eta(), 2.0).unwrap();
            assert!(s.contains(Vec2::new(0.99 * s.inradius(), 0.0)));
            assert!(!s.contains(Vec2::new(0.0, 1.01 * s.circumradius())));
        }
    }
}
