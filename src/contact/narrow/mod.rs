//! Narrow phase: one dispatcher, [`collide`] (or [`collide_persistent`] with the
//! previous step's points), over every pair of families, and [`collide_wall`] /
//! [`collide_wall_persistent`] for a particle against a wall; each writes zero or more
//! [`ContactPoint`]s with `gap < alert`.
//!
//! Each shape is placed in world coordinates as one primitive: circles (a disk, a
//! trimer's three lobes, a rounded-cap rectangle with η = 0), a capsule (B: a core
//! segment swept by a disk), a convex polygon (C, D) or a hull (a user-defined
//! polygon, whose contacts come from parry's manifolds in `hulls`). The dispatcher
//! orders the two bodies (circles < capsule < polygon < hull, then by body id for two
//! of the same kind), calls one `contact_<a>_<b>` routine (in `circles`, `capsules`,
//! `polygons` or `hulls`, by the kind of the first body — any body against a hull —,
//! or in `walls`) and, if it swapped them, negates the
//! normals and swaps the features. So the normal of `(a, b)` is exactly
//! `−` the normal of `(b, a)`, bit for bit.
//!
//! A **one-point** contact's gap is the exact signed distance between the two convex
//! pieces (for a trimer: between one lobe and the other body), minus the penetration
//! depth when they overlap; its normal runs along the closest points (apart) or the
//! axis of least penetration (overlap); its point is midway between the surfaces. A
//! **two-point** (side-to-side) contact shares the normal of its reference face (a
//! polygon edge, a capsule flank, a wall); each point is one end of the incident edge
//! or flank clipped to that face, its gap the distance to the face's line. Two points
//! are reported when the incident edge is within θ of parallel to the face, their
//! projections overlap and both ends have `gap < alert`, else the one exact point. θ
//! has hysteresis (enter below [`SIDE_TO_SIDE_ENTER_DEG`], leave above
//! [`SIDE_TO_SIDE_LEAVE_DEG`], reading the pair's previous point count through
//! [`History`]), so jitter around either threshold never flickers; without a history
//! ([`collide`]) the entering angle alone decides.
//!
//! Keys (feature ids, 6 bits each, see [`super::point_key`]): the lobe index for
//! circles (0 for a disk); `(0, 0)` for the one point of two convex bodies, whichever
//! feature is closest, so the key persists while they touch; for a side-to-side pair
//! `1 + reference face` on the reference body and `1 + clipped end` (0 at the start of
//! the face) on the other. Against a wall: see `walls`.
//!
//! The signed distance to a wall ([`wall_distance`]), one circle's wall contact
//! ([`contact_circle_wall`]), the circle–circle geometry ([`circle_circle_geometry`])
//! and a trimer's placed lobes ([`trimer_lobes_at`]) are public so that a solver with
//! its own fast path builds the same points, bit for bit. This module computes
//! geometry only: it does not filter by bounding circles (the broad phase does) and
//! knows nothing of forces.

mod capsules;
mod circles;
mod hulls;
mod polygons;
mod walls;

pub use circles::{circle_circle_geometry, circle_circle_geometry_in};
pub use walls::{contact_circle_wall, wall_distance};

use super::{ContactPoint, pair_of_key, point_key};
use crate::math::{Real, Vec2, rotate_cs};
use crate::shape::{Geometry, Shape, trimer_lobe_centres};
use crate::world::{BodyId, Wall};
use capsules::{contact_capsule_capsule, contact_capsule_polygon};
use circles::{circle_circle, contact_circle_capsule, contact_circle_polygon};
use polygons::contact_polygon_polygon;
use walls::{contact_capsule_wall, contact_circles_wall, contact_polygon_wall};

/// Angle (degrees) below which a near-parallel pair of edges / flanks, or an edge and a
/// wall, becomes a two-point side-to-side contact. **(choice)** 1°: a side-to-side
/// contact at equilibrium is flattened to angles of order overlap / edge length ≈
/// 1e-3 rad, far below it, while edges at 1° are already within ≈ 0.01 ⟨d⟩ of each
/// other along a particle's edge.
pub const SIDE_TO_SIDE_ENTER_DEG: Real = 1.0;

/// Angle (degrees) above which a side-to-side contact goes back to one point
/// (hysteresis). **(choice)** 1.5°: the 0.5° band is wider than any per-step rotation
/// of a quasi-static run, so sweeping the angle switches once each way.
pub const SIDE_TO_SIDE_LEAVE_DEG: Real = 1.5;

/// `sin(1°)`.
const SIN_ENTER: Real = 0.017_452_406_437_283_51;
/// `sin(1.5°)`.
const SIN_LEAVE: Real = 0.026_176_948_307_873_15;

/// The previous step's contact points (sorted by key), which the narrow phase reads to
/// apply the side-to-side hysteresis. Empty means no history.
#[derive(Clone, Copy, Debug, Default)]
pub struct History<'a> {
    points: &'a [ContactPoint],
}

impl<'a> History<'a> {
    /// No history: the side-to-side rule is the entering angle alone.
    pub fn none() -> History<'static> {
        History { points: &[] }
    }

    /// A history over points sorted by key (as in `ContactSet::points`).
    pub fn new(points: &'a [ContactPoint]) -> History<'a> {
        debug_assert!(points.windows(2).all(|w| w[0].key <= w[1].key));
        History { points }
    }

    /// How many points the pair `(a, b)` had (a binary search, O(log n)).
    pub fn count(&self, a: BodyId, b: BodyId) -> usize {
        let pk = pair_of_key(point_key(a, b, 0, 0));
        let i = self.points.partition_point(|p| pair_of_key(p.key) < pk);
        self.points[i..]
            .iter()
            .take_while(|p| pair_of_key(p.key) == pk)
            .count()
    }
}

/// Where a pair routine writes: the caller's ids, whether the routine's first body is
/// the caller's `b`, the alert distance and the history.
#[derive(Clone, Copy)]
struct Ctx<'h> {
    a: BodyId,
    b: BodyId,
    flip: bool,
    alert: Real,
    hist: History<'h>,
}

impl Ctx<'_> {
    /// Writes a point given in the routine's order: `normal` from its first body to its
    /// second, `f1`/`f2` the features of its first/second body.
    #[inline(always)]
    fn push(
        &self,
        out: &mut Vec<ContactPoint>,
        normal: Vec2,
        point: Vec2,
        gap: Real,
        f1: u32,
        f2: u32,
    ) {
        let (normal, fa, fb) = if self.flip {
            (-normal, f2, f1)
        } else {
            (normal, f1, f2)
        };
        out.push(ContactPoint {
            a: self.a,
            b: self.b,
            key: point_key(self.a, self.b, fa, fb),
            normal,
            point,
            gap,
        });
    }

    /// The side-to-side rule with hysteresis, for `sin` = |sine of the angle| between
    /// the incident edge and the reference face: the pair's previous point count is
    /// looked up only inside the band. (A clipped end whose gap reaches `alert` is never
    /// reported, so the count can also change there, but only for a point at
    /// gap ≈ alert > 0, which carries no force.)
    #[inline]
    fn side_to_side(&self, sin: Real) -> bool {
        sin < SIN_ENTER || (sin < SIN_LEAVE && self.hist.count(self.a, self.b) >= 2)
    }
}

/// Up to three circles in world coordinates.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Circles {
    pub(crate) centre: [Vec2; 3],
    pub(crate) radius: Real,
    pub(crate) count: usize,
}

impl Circles {
    /// No circle (a body that is not made of circles).
    pub(crate) const NONE: Circles = Circles {
        centre: [Vec2::new(0.0, 0.0); 3],
        radius: 0.0,
        count: 0,
    };

    /// The circles of a disk or a trimer at `pos` and `angle`, as the pair routines
    /// see them ([`Circles::NONE`] for the other families); MD caches them per body.
    pub(crate) fn of(shape: &Shape, pos: Vec2, angle: Real) -> Circles {
        match shape.geometry() {
            Geometry::Disk { .. } | Geometry::Trimer { .. } => {
                let (s, c) = angle.sin_cos();
                match prim_of(shape, pos, c, s) {
                    Prim::Circles(k) => k,
                    _ => Circles::NONE,
                }
            }
            _ => Circles::NONE,
        }
    }
}

/// A capsule in world coordinates: the points within `r` of the segment `p[0]–p[1]`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Capsule {
    pub(crate) p: [Vec2; 2],
    /// Unit axis from `p[0]` to `p[1]`.
    pub(crate) u: Vec2,
    pub(crate) r: Real,
}

/// A convex polygon in world coordinates, counter-clockwise, with the outward unit
/// normal of each edge `v[i] → v[i+1]`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Poly {
    pub(crate) n: usize,
    pub(crate) v: [Vec2; 6],
    pub(crate) nrm: [Vec2; 6],
}

impl Poly {
    #[inline(always)]
    fn next(&self, i: usize) -> usize {
        if i + 1 == self.n { 0 } else { i + 1 }
    }
    #[inline(always)]
    fn prev(&self, i: usize) -> usize {
        if i == 0 { self.n - 1 } else { i - 1 }
    }
    /// Index of the edge whose normal is most anti-parallel to `d`.
    #[inline]
    fn most_anti(&self, d: Vec2) -> usize {
        let mut best = Real::INFINITY;
        let mut k = 0;
        for i in 0..self.n {
            let x = self.nrm[i].dot(&d);
            if x < best {
                best = x;
                k = i;
            }
        }
        k
    }
}

/// A shape placed in the world.
#[derive(Clone, Debug)]
pub(crate) enum Prim {
    Circles(Circles),
    Capsule(Capsule),
    Poly(Poly),
    /// A user-defined polygon: through parry (`hulls`).
    Hull(hulls::HullPrim),
}

impl Prim {
    fn rank(&self) -> u8 {
        match self {
            Prim::Circles(_) => 0,
            Prim::Capsule(_) => 1,
            Prim::Poly(_) => 2,
            Prim::Hull(_) => 3,
        }
    }
}

/// The primitive of `shape` at `pos` with orientation of cosine `c` and sine `s`.
#[inline]
pub(crate) fn prim_of(shape: &Shape, pos: Vec2, c: Real, s: Real) -> Prim {
    match *shape.geometry() {
        Geometry::Rounded(ref poly) => Prim::Hull(hulls::HullPrim {
            poly: poly.clone(),
            at: crate::parry::Placement {
                position: pos,
                cos: c,
                sin: s,
            },
        }),
        Geometry::Disk { radius } => Prim::Circles(Circles {
            centre: [pos; 3],
            radius,
            count: 1,
        }),
        Geometry::Trimer {
            lobe_radius,
            lobe_offset,
        } => Prim::Circles(Circles {
            centre: trimer_lobes_at(lobe_offset, pos, c, s),
            radius: lobe_radius,
            count: 3,
        }),
        Geometry::RoundedRectangle {
            half_length,
            cap_radius,
        } => {
            if half_length > 0.0 {
                let u = Vec2::new(c, s);
                Prim::Capsule(Capsule {
                    p: [pos - u * half_length, pos + u * half_length],
                    u,
                    r: cap_radius,
                })
            } else {
                Prim::Circles(Circles {
                    centre: [pos; 3],
                    radius: cap_radius,
                    count: 1,
                })
            }
        }
        Geometry::Polygon(p) => {
            let vb = p.vertices();
            let n = vb.len();
            let mut v = [Vec2::zeros(); 6];
            let mut nrm = [Vec2::zeros(); 6];
            for i in 0..n {
                v[i] = pos + rotate_cs(vb[i], c, s);
            }
            for i in 0..n {
                let e = v[if i + 1 == n { 0 } else { i + 1 }] - v[i];
                nrm[i] = Vec2::new(e.y, -e.x) / e.norm();
            }
            Prim::Poly(Poly { n, v, nrm })
        }
    }
}

/// The centres of a trimer's three lobes (body-frame centres
/// [`trimer_lobe_centres`]`(lobe_offset)`, in that order) for a trimer at `pos` with
/// orientation of cosine `c` and sine `s` (from `angle.sin_cos()`), in world
/// coordinates (length). The one placement of the lobes: the lobe features 0, 1, 2 of
/// the contact keys are these circles.
#[inline(always)]
pub fn trimer_lobes_at(lobe_offset: Real, pos: Vec2, c: Real, s: Real) -> [Vec2; 3] {
    trimer_lobe_centres(lobe_offset).map(|v| pos + rotate_cs(v, c, s))
}

/// The point of the segment `a–b` closest to `p`.
#[inline(always)]
fn closest_on_segment(p: Vec2, a: Vec2, b: Vec2) -> Vec2 {
    let e = b - a;
    let l2 = e.norm_squared();
    let t = if l2 > 0.0 {
        ((p - a).dot(&e) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    a + e * t
}

/// One end of an incident edge clipped to a reference face: the point, and the end
/// point index of the edge if it was not clipped.
type ClipEnd = (Vec2, Option<usize>);

/// Clips the segment `i0–i1` to the slab `lo ≤ t·x ≤ hi`; the two ends are returned in
/// increasing `t·x`. `None` if the projections do not overlap.
#[inline]
fn clip(i0: Vec2, i1: Vec2, t: Vec2, lo: Real, hi: Real) -> Option<[ClipEnd; 2]> {
    let (p0, p1) = (t.dot(&i0), t.dot(&i1));
    let (x0, x1, e0, e1, q0, q1) = if p0 <= p1 {
        (i0, i1, 0, 1, p0, p1)
    } else {
        (i1, i0, 1, 0, p1, p0)
    };
    let span = q1 - q0;
    if q1 < lo || q0 > hi || span <= 0.0 {
        return None;
    }
    let d = x1 - x0;
    let start = if q0 < lo {
        (x0 + d * ((lo - q0) / span), None)
    } else {
        (x0, Some(e0))
    };
    let end = if q1 > hi {
        (x0 + d * ((hi - q0) / span), None)
    } else {
        (x1, Some(e1))
    };
    Some([start, end])
}

/// Writes the two points of a side-to-side contact whose reference face (feature
/// `face`) is on the routine's first body (`ref_first`) or second; `pts` are incident
/// surface points with their gaps, `n` the reference face's outward normal.
#[inline]
fn push_two(
    ctx: &Ctx,
    out: &mut Vec<ContactPoint>,
    n: Vec2,
    ref_first: bool,
    face: usize,
    pts: &[(Vec2, Real); 2],
) {
    for (k, &(x, g)) in pts.iter().enumerate() {
        let point = x - n * (0.5 * g);
        let (fr, fi) = (1 + face as u32, 1 + k as u32);
        if ref_first {
            ctx.push(out, n, point, g, fr, fi);
        } else {
            ctx.push(out, -n, point, g, fi, fr);
        }
    }
}

/// All contact points between particle `a` (shape `sa` at `pa`, angle `aa`) and
/// particle `b`, with `gap < alert`, without a history (side-to-side below 1° only).
#[allow(clippy::too_many_arguments)]
pub fn collide(
    sa: &Shape,
    pa: Vec2,
    aa: Real,
    sb: &Shape,
    pb: Vec2,
    ab: Real,
    a: BodyId,
    b: BodyId,
    alert: Real,
    out: &mut Vec<ContactPoint>,
) {
    collide_persistent(sa, pa, aa, sb, pb, ab, a, b, alert, History::none(), out);
}

/// As [`collide`], with the previous step's points for the side-to-side hysteresis.
#[allow(clippy::too_many_arguments)]
pub fn collide_persistent(
    sa: &Shape,
    pa: Vec2,
    aa: Real,
    sb: &Shape,
    pb: Vec2,
    ab: Real,
    a: BodyId,
    b: BodyId,
    alert: Real,
    hist: History,
    out: &mut Vec<ContactPoint>,
) {
    let (sna, ca) = aa.sin_cos();
    let (snb, cb) = ab.sin_cos();
    collide_prims(
        &prim_of(sa, pa, ca, sna),
        &prim_of(sb, pb, cb, snb),
        a,
        b,
        alert,
        hist,
        out,
    );
}

/// The dispatcher on placed primitives (orders them, see the module docs).
#[inline]
pub(crate) fn collide_prims(
    x: &Prim,
    y: &Prim,
    a: BodyId,
    b: BodyId,
    alert: Real,
    hist: History,
    out: &mut Vec<ContactPoint>,
) {
    let (rx, ry) = (x.rank(), y.rank());
    let flip = rx > ry || (rx == ry && a > b);
    let ctx = Ctx {
        a,
        b,
        flip,
        alert,
        hist,
    };
    let (p1, p2) = if flip { (y, x) } else { (x, y) };
    match (p1, p2) {
        (Prim::Circles(c1), Prim::Circles(c2)) => {
            for i in 0..c1.count {
                for j in 0..c2.count {
                    circle_circle(
                        c1.centre[i],
                        c1.radius,
                        c2.centre[j],
                        c2.radius,
                        i as u32,
                        j as u32,
                        &ctx,
                        out,
                    );
                }
            }
        }
        (Prim::Circles(c1), Prim::Capsule(cap)) => {
            for i in 0..c1.count {
                contact_circle_capsule(c1.centre[i], c1.radius, cap, i as u32, &ctx, out);
            }
        }
        (Prim::Circles(c1), Prim::Poly(poly)) => {
            for i in 0..c1.count {
                contact_circle_polygon(c1.centre[i], c1.radius, poly, i as u32, &ctx, out);
            }
        }
        (Prim::Capsule(c1), Prim::Capsule(c2)) => contact_capsule_capsule(c1, c2, &ctx, out),
        (Prim::Capsule(cap), Prim::Poly(poly)) => contact_capsule_polygon(cap, poly, &ctx, out),
        (Prim::Poly(q1), Prim::Poly(q2)) => contact_polygon_polygon(q1, q2, &ctx, out),
        (p, Prim::Hull(h)) => hulls::contact_any_hull(p, h, &ctx, out),
        _ => unreachable!("primitives are ordered by rank"),
    }
}

/// All contact points between particle `a` and a wall, with `gap < alert`, without a
/// history.
pub fn collide_wall(
    sa: &Shape,
    pa: Vec2,
    aa: Real,
    wall: &Wall,
    a: BodyId,
    alert: Real,
    out: &mut Vec<ContactPoint>,
) {
    collide_wall_persistent(sa, pa, aa, wall, a, alert, History::none(), out);
}

/// As [`collide_wall`], with the previous step's points for the hysteresis.
#[allow(clippy::too_many_arguments)]
pub fn collide_wall_persistent(
    sa: &Shape,
    pa: Vec2,
    aa: Real,
    wall: &Wall,
    a: BodyId,
    alert: Real,
    hist: History,
    out: &mut Vec<ContactPoint>,
) {
    if wall_distance(pa, wall) - sa.circumradius() >= alert {
        return;
    }
    let (s, c) = aa.sin_cos();
    collide_wall_prim(&prim_of(sa, pa, c, s), wall, a, alert, hist, out);
}

/// A placed primitive against a wall.
#[inline]
pub(crate) fn collide_wall_prim(
    x: &Prim,
    wall: &Wall,
    a: BodyId,
    alert: Real,
    hist: History,
    out: &mut Vec<ContactPoint>,
) {
    let ctx = Ctx {
        a,
        b: wall.side.id(),
        flip: false,
        alert,
        hist,
    };
    match x {
        Prim::Circles(c) => contact_circles_wall(c, wall, &ctx, out),
        Prim::Capsule(c) => contact_capsule_wall(c, wall, &ctx, out),
        Prim::Poly(p) => contact_polygon_wall(p, wall, &ctx, out),
        Prim::Hull(h) => hulls::contact_hull_wall(h, wall, &ctx, out),
    }
}

#[cfg(test)]
mod tests {
    //! Tests of the dispatcher, and helpers shared by the pair routines' tests.
    use super::*;
    use crate::math::rotate;
    use crate::shape::Family;
    use crate::world::{Drive, Side};

    /// Collides `sa` and `sb` (centres `distance` apart, 40 turns of both) in both
    /// orders and checks that the swap negates every normal exactly, keeps every gap
    /// and swaps the feature keys; normals are unit to `tol`. Returns the points seen.
    pub(super) fn swapped_pairs_agree(sa: &Shape, sb: &Shape, distance: Real, tol: Real) -> usize {
        let mut seen = 0;
        for k in 0..40 {
            let pa = Vec2::new(0.0, 0.0);
            let pb = rotate(Vec2::new(distance, 0.0), 0.37 * k as Real);
            let (aa, ab) = (0.11 * k as Real, -0.23 * k as Real);
            let mut o1 = Vec::new();
            let mut o2 = Vec::new();
            collide(sa, pa, aa, sb, pb, ab, 3, 7, 0.1, &mut o1);
            collide(sb, pb, ab, sa, pa, aa, 7, 3, 0.1, &mut o2);
            assert_eq!(o1.len(), o2.len());
            seen += o1.len();
            let f = |p: &ContactPoint| (p.key >> 6 & 63, p.key & 63);
            o2.sort_by_key(|p| (f(p).1, f(p).0));
            o1.sort_by_key(f);
            for (p, q) in o1.iter().zip(&o2) {
                assert_eq!(p.normal, -q.normal);
                assert_eq!(p.gap, q.gap);
                assert_eq!(f(p), (f(q).1, f(q).0));
                assert!((p.normal.norm() - 1.0).abs() < tol);
            }
        }
        seen
    }

    pub(super) fn shape(f: Family, eta: Real, r: Real) -> Shape {
        Shape::new(f, eta, r).unwrap()
    }

    pub(super) fn pair(
        sa: &Shape,
        pa: Vec2,
        aa: Real,
        sb: &Shape,
        pb: Vec2,
        ab: Real,
        alert: Real,
    ) -> Vec<ContactPoint> {
        let mut out = Vec::new();
        collide(sa, pa, aa, sb, pb, ab, 0, 1, alert, &mut out);
        out.sort_by_key(|p| p.key);
        out
    }

    pub(super) fn floor(y: Real) -> Wall {
        Wall {
            side: Side::Bottom,
            coordinate: y,
            velocity: 0.0,
            drive: Drive::Fixed,
            mass: 1.0,
            reaction: 0.0,
        }
    }

    pub(super) fn close(a: Real, b: Real, tol: Real) -> bool {
        (a - b).abs() <= tol
    }

    #[test]
    fn hysteresis_sines_match_the_documented_angles() {
        assert!(close(
            SIN_ENTER,
            SIDE_TO_SIDE_ENTER_DEG.to_radians().sin(),
            1e-17
        ));
        assert!(close(
            SIN_LEAVE,
            SIDE_TO_SIDE_LEAVE_DEG.to_radians().sin(),
            1e-17
        ));
    }

    #[test]
    fn swapping_the_pair_negates_the_normal_exactly() {
        let fams = [
            shape(Family::Disk, 0.0, 0.4),
            shape(Family::Trimer, 0.4, 0.5),
            shape(Family::RoundedRectangle, 0.5, 0.5),
            shape(Family::TruncatedTriangle, 0.3, 0.5),
            shape(Family::ElongatedHexagon, 0.6, 0.5),
        ];
        for sa in &fams {
            for sb in &fams {
                swapped_pairs_agree(sa, sb, 0.85, 1e-15);
            }
        }
    }

    #[test]
    fn history_counts_a_pairs_points() {
        let mk = |a, b, f| ContactPoint {
            a,
            b,
            key: point_key(a, b, f, 0),
            normal: Vec2::x(),
            point: Vec2::zeros(),
            gap: 0.0,
        };
        let pts = [mk(0, 1, 0), mk(0, 2, 1), mk(0, 2, 2), mk(3, 4, 0)];
        let h = History::new(&pts);
        assert_eq!(h.count(0, 2), 2);
        assert_eq!(h.count(0, 1), 1);
        assert_eq!(h.count(1, 2), 0);
        assert_eq!(h.count(3, 4), 1);
    }
}
