//! The one adapter to parry2d-f64: our shapes and poses in, our vectors out.
//!
//! parry is built on glam; the program speaks nalgebra (`math`). Every conversion
//! between the two happens in this module and nowhere else, so that no other module
//! names a parry or glam type: [`Hull`] wraps a parry shape, [`manifolds`] returns
//! [`Manifold`]s in world coordinates with our [`Vec2`], [`mass_properties`] returns
//! plain numbers. The conversions are exact (two `f64` copied per vector).
//!
//! What the narrow phase takes from here: parry's contact manifolds for the
//! user-defined polygons (`contact::narrow::hulls`), and the oracle the property test
//! compares the hand-written pair routines against. Manifolds are computed fresh on
//! every call (a new manifold, no workspace kept): parry's spatial-coherence cache
//! reuses old points below an *absolute* motion of 1e-3, which would let points go
//! stale in other units, and the narrow phase must be a pure function of the
//! positions for determinism and for the antisymmetry of its pairs. The points are
//! returned unfiltered, as parry gives them (a corner on a face comes with a second,
//! clipped point that may be far from touching): the caller filters by distance.
//!
//! This module knows nothing of bodies, walls or contact keys.

use crate::math::{Real, Vec2};
use parry2d_f64::math::{Pose, Rotation, Vector};
use parry2d_f64::query::{ContactManifold, DefaultQueryDispatcher, PersistentQueryDispatcher};
use parry2d_f64::shape::SharedShape;

#[inline(always)]
fn to_parry(v: Vec2) -> Vector {
    Vector::new(v.x, v.y)
}

#[inline(always)]
fn from_parry(v: Vector) -> Vec2 {
    Vec2::new(v.x, v.y)
}

/// A convex shape (or a compound of convex parts) as parry sees it, in its own body
/// frame. Cheap to clone (shared).
#[derive(Clone)]
pub struct Hull {
    shape: SharedShape,
}

impl std::fmt::Debug for Hull {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Hull({:?})", self.shape.shape_type())
    }
}

impl Hull {
    /// A disk of `radius` centred at the origin.
    pub fn ball(radius: Real) -> Hull {
        Hull {
            shape: SharedShape::ball(radius),
        }
    }

    /// The points within `radius` of the segment `(−half_length, 0)–(half_length, 0)`.
    pub fn capsule_x(half_length: Real, radius: Real) -> Hull {
        Hull {
            shape: SharedShape::capsule_x(half_length, radius),
        }
    }

    /// A convex polygon with counter-clockwise `vertices`, rounded by `rounding` (0: sharp).
    /// `None` if parry refuses it (fewer than three non-collinear vertices). Convexity is
    /// not checked by parry: the caller must have checked it.
    pub fn polygon(vertices: &[Vec2], rounding: Real) -> Option<Hull> {
        let pts: Vec<Vector> = vertices.iter().map(|&v| to_parry(v)).collect();
        let shape = if rounding > 0.0 {
            SharedShape::round_convex_polyline(pts, rounding)?
        } else {
            SharedShape::convex_polyline(pts)?
        };
        Some(Hull { shape })
    }

    /// The union of `parts`, each placed at a body-frame offset (no rotation): parry's
    /// compound, for detection only (its mass properties sum the parts).
    pub fn compound(parts: &[(Vec2, Hull)]) -> Hull {
        let shapes = parts
            .iter()
            .map(|(at, h)| (Pose::from_translation(to_parry(*at)), h.shape.clone()))
            .collect();
        Hull {
            shape: SharedShape::compound(shapes),
        }
    }

    /// The half-plane `n · x ≤ 0` of the body frame (`n` its outward unit normal): a
    /// wall, placed at a point of its line.
    pub fn half_plane(outward_normal: Vec2) -> Hull {
        Hull {
            shape: SharedShape::halfspace(to_parry(outward_normal)),
        }
    }
}

/// A placement: the body frame's origin (length) and the cosine and sine of its
/// orientation (the narrow phase's own `angle.sin_cos()`, so both see one rotation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    /// Where the body frame's origin is (length).
    pub position: Vec2,
    /// Cosine of the orientation.
    pub cos: Real,
    /// Sine of the orientation.
    pub sin: Real,
}

impl Placement {
    /// At `position` with orientation `angle` (rad, counter-clockwise).
    pub fn new(position: Vec2, angle: Real) -> Placement {
        let (sin, cos) = angle.sin_cos();
        Placement { position, cos, sin }
    }

    fn pose(&self) -> Pose {
        Pose::from_parts(
            to_parry(self.position),
            Rotation {
                re: self.cos,
                im: self.sin,
            },
        )
    }
}

/// One point of a manifold, in world coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ManifoldPoint {
    /// The point on the first shape's surface (length).
    pub on_first: Vec2,
    /// The point on the second shape's surface (length).
    pub on_second: Vec2,
    /// Signed distance along the normal (length); negative = overlap.
    pub dist: Real,
}

/// A contact manifold: one normal, up to two points, in world coordinates.
#[derive(Clone, Debug, PartialEq)]
pub struct Manifold {
    /// Unit normal from the first shape to the second (world frame).
    pub normal: Vec2,
    /// The points, unfiltered (see the module docs).
    pub points: Vec<ManifoldPoint>,
    /// Index of the first shape's part (0 unless a compound).
    pub part_first: u32,
    /// Index of the second shape's part (0 unless a compound).
    pub part_second: u32,
}

/// parry's contact manifolds between `first` at `p1` and `second` at `p2`, for shapes
/// within `prediction` (length) of each other; fresh each call (no cache). An empty
/// list if the pair is unsupported by parry (a half-plane against a compound).
pub fn manifolds(
    first: &Hull,
    p1: Placement,
    second: &Hull,
    p2: Placement,
    prediction: Real,
) -> Vec<Manifold> {
    let pose1 = p1.pose();
    let pose12 = pose1.inverse() * p2.pose();
    let mut raw: Vec<ContactManifold<(), ()>> = Vec::new();
    let mut workspace = None;
    if DefaultQueryDispatcher
        .contact_manifolds(
            &pose12,
            &*first.shape,
            &*second.shape,
            prediction,
            &mut raw,
            &mut workspace,
        )
        .is_err()
    {
        return Vec::new();
    }
    raw.iter()
        .filter(|m| !m.points.is_empty())
        .map(|m| {
            // A compound's points and normal are in its part's frame.
            let frame1 = m.subshape_pos1().map_or(pose1, |sp| pose1 * *sp);
            let frame2 = m
                .subshape_pos2()
                .map_or(pose1 * pose12, |sp| pose1 * pose12 * *sp);
            let normal = from_parry(frame1.rotation * m.local_n1);
            Manifold {
                normal,
                points: m
                    .points
                    .iter()
                    .map(|c| ManifoldPoint {
                        on_first: from_parry(frame1.transform_point(c.local_p1)),
                        on_second: from_parry(frame2.transform_point(c.local_p2)),
                        dist: c.dist,
                    })
                    .collect(),
                part_first: m.subshape1,
                part_second: m.subshape2,
            }
        })
        .collect()
}

/// A shape's area (length²), centroid (body frame) and polar second moment of area about
/// the centroid (length⁴), from parry's mass properties at unit density.
pub fn mass_properties(hull: &Hull) -> (Real, Vec2, Real) {
    let m = hull.shape.mass_properties(1.0);
    (m.mass(), from_parry(m.local_com), m.principal_inertia())
}
