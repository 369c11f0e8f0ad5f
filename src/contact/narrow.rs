//! Narrow phase: one dispatcher, [`collide`] (or [`collide_persistent`] with the
//! previous step's points), over every pair of families, and [`collide_wall`] /
//! [`collide_wall_persistent`] for a particle against a wall; each writes zero or more
//! [`ContactPoint`]s with `gap < alert`.
//!
//! # Primitives and pair routines
//!
//! Each shape is turned, in world coordinates, into one primitive: a set of circles
//! (disk: one; trimer A: its three lobes; a rounded-cap rectangle with η = 0 is a
//! disk), a capsule (B: a core segment swept by a disk), or a convex polygon (C, D).
//! The dispatcher orders the two bodies (circles < capsule < polygon, then by body id
//! for two of the same kind), calls one `contact_<a>_<b>` routine and, if it swapped
//! them, negates the normals and swaps the features. So the normal of `(a, b)` is
//! exactly `−` the normal of `(b, a)`, bit for bit.
//!
//! | routine | method | points |
//! |---|---|---|
//! | `contact_circle_circle` | centre distance | one per pair of circles (trimer lobes) |
//! | `contact_circle_capsule` | closest point on the core segment | one per circle |
//! | `contact_circle_polygon` | face of largest separation, then its segment | one per circle |
//! | `contact_capsule_capsule` | segment–segment distance (SAT on the two normals when the cores cross) | one, or two flank–flank |
//! | `contact_capsule_polygon` | SAT on the polygon's normals and the core's normal, exact distance when the cores are apart | one, or two flank–face |
//! | `contact_polygon_polygon` | SAT on both polygons' normals, reference-face / incident-edge clipping | one, or two edge–edge |
//! | `contact_circles_wall`, `contact_capsule_wall`, `contact_polygon_wall` | signed distance to the wall line | one, or two when a flank / edge is parallel to the wall |
//!
//! # Gaps and normals
//!
//! For a **one-point** contact the gap is the exact signed distance between the two
//! convex pieces (for a trimer: between the lobe and the other body): the Euclidean
//! distance when they are apart, minus the penetration depth when they overlap (for
//! polygons the SAT separation is the exact penetration depth; when they are apart the
//! SAT axis only bounds the distance, so the closest vertex–edge pair is searched among
//! the features within `alert` of the separating line). The normal is the unit vector
//! along the closest points (apart) or the axis of least penetration (overlap); the
//! point is midway between the two surfaces along it.
//!
//! A **two-point** (side-to-side) contact shares the normal of its *reference face*
//! (a polygon edge, a capsule flank, a wall); each point is one end of the
//! *incident* edge or flank clipped to the reference face's extent, and its gap is the
//! distance of that incident surface point to the reference face's line. At an
//! unclipped capsule end that bulges towards the face, the end cap's support point is
//! used instead of the flank's end, so the gap there is the exact distance and equals
//! the one-point gap at the switch. For a pair of polygons the reference face is on the
//! body with the lower id (the first one) whenever the contact is side-to-side, so that
//! the keys do not change when the relative angle jitters through exactly parallel
//! (which face has the larger SAT separation flips with the sign of that angle).
//!
//! # When two points, and why it does not flicker
//!
//! Two points are reported when the incident edge (or flank) is within an angle θ of
//! parallel to the reference face, their projections overlap, and both clipped ends
//! have `gap < alert`; otherwise the one exact point. θ has **hysteresis**: a pair
//! becomes side-to-side below [`SIDE_TO_SIDE_ENTER_DEG`] = 1° and stays so until
//! [`SIDE_TO_SIDE_LEAVE_DEG`] = 1.5°, using the previous step's point count of the pair
//! (looked up in the persisting contact set through [`History`], only when the angle is
//! inside that band). Sweeping the angle therefore switches once each way, and jitter
//! around either threshold never flickers. (choice) 1°: a side-to-side contact at
//! equilibrium is flattened to angles of order overlap / edge length ≈ 1e-3 rad, far
//! below it, while edges at 1° are already within ≈ 0.01 ⟨d⟩ of each other along a
//! particle's edge; the 0.5° band is wider than any per-step rotation of a quasi-static
//! run. Without a history ([`collide`]) the rule is the 1° one alone. A clipped end
//! whose gap reaches `alert` is never reported: the count can also change there, but
//! only for a point at gap ≈ alert > 0, which carries no force.
//!
//! # Keys
//!
//! Feature ids (6 bits each, see [`super::point_key`]): a lobe index for circles
//! (0 for a disk); `(0, 0)` for the single point of two convex bodies (one closest
//! point exists, so the key persists while they touch, whichever vertex or face is
//! closest); for a side-to-side pair `1 + reference face` on the reference body and
//! `1 + clipped end` (0 at the start of the reference face, 1 at its end) on the other.
//! Against a wall: the lobe index for circles, `1 + vertex` for a polygon, `1 + end`
//! for a capsule (the single point keeps its key when the second one appears).
//!
//! This module computes geometry only; it does not filter by bounding circles (the
//! broad phase does) and knows nothing of forces.

use super::{ContactPoint, pair_of_key, point_key};
use crate::math::{Real, Vec2, cross, perp, rotate_cs};
use crate::shape::{Geometry, Shape, trimer_lobe_centres};
use crate::world::{BodyId, Wall};

/// Angle (degrees) below which a near-parallel pair of edges / flanks, or an edge and a
/// wall, becomes a two-point side-to-side contact. See the module docs.
pub const SIDE_TO_SIDE_ENTER_DEG: Real = 1.0;

/// Angle (degrees) above which a side-to-side contact goes back to one point
/// (hysteresis; see the module docs).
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
    /// the incident edge and the reference face.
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
#[derive(Clone, Copy, Debug)]
pub(crate) enum Prim {
    Circles(Circles),
    Capsule(Capsule),
    Poly(Poly),
}

impl Prim {
    fn rank(&self) -> u8 {
        match self {
            Prim::Circles(_) => 0,
            Prim::Capsule(_) => 1,
            Prim::Poly(_) => 2,
        }
    }
}

/// The primitive of `shape` at `pos` with orientation of cosine `c` and sine `s`.
#[inline]
pub(crate) fn prim_of(shape: &Shape, pos: Vec2, c: Real, s: Real) -> Prim {
    match *shape.geometry() {
        Geometry::Disk { radius } => Prim::Circles(Circles {
            centre: [pos; 3],
            radius,
            count: 1,
        }),
        Geometry::Trimer {
            lobe_radius,
            lobe_offset,
        } => {
            let l = trimer_lobe_centres(lobe_offset);
            Prim::Circles(Circles {
                centre: [
                    pos + rotate_cs(l[0], c, s),
                    pos + rotate_cs(l[1], c, s),
                    pos + rotate_cs(l[2], c, s),
                ],
                radius: lobe_radius,
                count: 3,
            })
        }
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

/// Circle–circle: one point if the surfaces are closer than `alert`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn contact_circle_circle(
    ca: Vec2,
    ra: Real,
    cb: Vec2,
    rb: Real,
    a: BodyId,
    b: BodyId,
    fa: u32,
    fb: u32,
    alert: Real,
    out: &mut Vec<ContactPoint>,
) {
    let ctx = Ctx {
        a,
        b,
        flip: false,
        alert,
        hist: History::none(),
    };
    circle_circle(ca, ra, cb, rb, fa, fb, &ctx, out);
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn circle_circle(
    ca: Vec2,
    ra: Real,
    cb: Vec2,
    rb: Real,
    fa: u32,
    fb: u32,
    ctx: &Ctx,
    out: &mut Vec<ContactPoint>,
) {
    if let Some((normal, point, gap)) = circle_circle_geometry(ca, ra, cb, rb, ctx.alert) {
        ctx.push(out, normal, point, gap, fa, fb);
    }
}

/// Circle–circle geometry: `(normal from a to b, point midway between the surfaces,
/// gap)` if the surfaces are closer than `alert`. The one routine for every pair of
/// circles (disks, trimer lobes), shared with MD's neighbour-list pass.
#[inline(always)]
pub fn circle_circle_geometry(
    ca: Vec2,
    ra: Real,
    cb: Vec2,
    rb: Real,
    alert: Real,
) -> Option<(Vec2, Vec2, Real)> {
    let d = cb - ca;
    let reach = ra + rb + alert;
    let l2 = d.norm_squared();
    if l2 >= reach * reach {
        return None;
    }
    let l = l2.sqrt();
    // Coincident centres: any normal is as good; +x keeps the result deterministic.
    let normal = if l > 0.0 { d / l } else { Vec2::new(1.0, 0.0) };
    let gap = l - ra - rb;
    Some((normal, ca + normal * (ra + 0.5 * gap), gap))
}

/// Circle (centre `c`, radius `r`, feature `fc`) against a capsule: one point.
#[inline]
fn contact_circle_capsule(
    c: Vec2,
    r: Real,
    cap: &Capsule,
    fc: u32,
    ctx: &Ctx,
    out: &mut Vec<ContactPoint>,
) {
    let q = closest_on_segment(c, cap.p[0], cap.p[1]);
    let d = q - c;
    let reach = r + cap.r + ctx.alert;
    let l2 = d.norm_squared();
    if l2 >= reach * reach {
        return;
    }
    let l = l2.sqrt();
    // Centre on the core segment: the flank normal is a shortest way out.
    let normal = if l > 0.0 { d / l } else { perp(cap.u) };
    let gap = l - r - cap.r;
    ctx.push(out, normal, c + normal * (r + 0.5 * gap), gap, fc, 0);
}

/// Circle against a convex polygon: one point. The face of largest separation holds
/// the closest point when the centre is outside (its segment is searched), and gives
/// the exact penetration when the centre is inside.
#[inline]
fn contact_circle_polygon(
    c: Vec2,
    r: Real,
    poly: &Poly,
    fc: u32,
    ctx: &Ctx,
    out: &mut Vec<ContactPoint>,
) {
    let mut best = Real::NEG_INFINITY;
    let mut f = 0;
    for i in 0..poly.n {
        let s = poly.nrm[i].dot(&(c - poly.v[i]));
        if s > best {
            best = s;
            f = i;
        }
    }
    if best - r >= ctx.alert {
        return;
    }
    let (normal, gap) = if best > 0.0 {
        let q = closest_on_segment(c, poly.v[f], poly.v[poly.next(f)]);
        let d = q - c;
        let l = d.norm();
        if l - r >= ctx.alert {
            return;
        }
        (if l > 0.0 { d / l } else { -poly.nrm[f] }, l - r)
    } else {
        (-poly.nrm[f], best - r)
    };
    ctx.push(out, normal, c + normal * (r + 0.5 * gap), gap, fc, 0);
}

/// Signed distance between two convex cores with the closest points and the normal
/// (first → second): `d > 0` apart, `d ≤ 0` minus the penetration depth.
#[derive(Clone, Copy, Debug)]
struct CoreDist {
    d: Real,
    n: Vec2,
    p: Vec2,
    q: Vec2,
}

impl CoreDist {
    /// Midway between the surfaces of the pieces with radii `ra`, `rb` swept round
    /// the cores.
    #[inline(always)]
    fn point(&self, ra: Real, rb: Real) -> Vec2 {
        (self.p + self.q) * 0.5 + self.n * (0.5 * (ra - rb))
    }
}

/// Signed distance between segments `a` and `b` (unit axes `ua`, `ub`).
fn segment_segment(a: [Vec2; 2], ua: Vec2, b: [Vec2; 2], ub: Vec2) -> CoreDist {
    let d1 = cross(ua, b[0] - a[0]);
    let d2 = cross(ua, b[1] - a[0]);
    let d3 = cross(ub, a[0] - b[0]);
    let d4 = cross(ub, a[1] - b[0]);
    let crossing = d1 * d2 <= 0.0 && d3 * d4 <= 0.0;
    if !crossing {
        // Apart: the closest pair has an end point of one segment.
        let mut best = (Real::INFINITY, a[0], b[0]);
        for &q in &b {
            let p = closest_on_segment(q, a[0], a[1]);
            let l2 = (q - p).norm_squared();
            if l2 < best.0 {
                best = (l2, p, q);
            }
        }
        for &p in &a {
            let q = closest_on_segment(p, b[0], b[1]);
            let l2 = (q - p).norm_squared();
            if l2 < best.0 {
                best = (l2, p, q);
            }
        }
        let l = best.0.sqrt();
        if l > 0.0 {
            return CoreDist {
                d: l,
                n: (best.2 - best.1) / l,
                p: best.1,
                q: best.2,
            };
        }
    }
    // Crossing (or touching): the Minkowski difference is a parallelogram whose faces
    // have the two segments' normals; the least overlap along them is the depth.
    let mut best = (Real::INFINITY, Vec2::zeros(), b[0]);
    for u in [perp(ua), -perp(ua), perp(ub), -perp(ub)] {
        let ha = u.dot(&a[0]).max(u.dot(&a[1]));
        let (qb, lb) = if u.dot(&b[0]) <= u.dot(&b[1]) {
            (b[0], u.dot(&b[0]))
        } else {
            (b[1], u.dot(&b[1]))
        };
        let depth = ha - lb;
        if depth < best.0 {
            best = (depth, u, qb);
        }
    }
    let (depth, n, q) = best;
    CoreDist {
        d: -depth,
        n,
        p: q + n * depth,
        q,
    }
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

/// The flank of `cap` facing a reference face `r0 → r1` (outward unit normal `n`,
/// pointing towards the capsule), clipped to the face: the two incident surface points
/// and their gaps (distance to the face line along `n`), ordered along `r0 → r1`.
#[inline]
fn flank_on_face(r0: Vec2, r1: Vec2, n: Vec2, cap: &Capsule) -> Option<[(Vec2, Real); 2]> {
    let m = perp(cap.u);
    let m = if m.dot(&n) < 0.0 { m } else { -m };
    let t = perp(n);
    let (lo, hi) = (t.dot(&r0), t.dot(&r1));
    let ends = clip(cap.p[0] + m * cap.r, cap.p[1] + m * cap.r, t, lo, hi)?;
    let surface = |(x, e): ClipEnd| -> (Vec2, Real) {
        let x = match e {
            // An unclipped end whose cap bulges towards the face: the cap's support
            // point, on the boundary and the exact distance there.
            Some(k) => {
                let outward = if k == 0 { -cap.u } else { cap.u };
                if outward.dot(&n) < 0.0 {
                    cap.p[k] - n * cap.r
                } else {
                    x
                }
            }
            None => x,
        };
        (x, n.dot(&(x - r0)))
    };
    Some([surface(ends[0]), surface(ends[1])])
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

/// Capsule–capsule: the exact segment–segment distance minus the radii (one point),
/// or two flank points when the flanks are side by side (reference: the first body's
/// flank facing the second).
fn contact_capsule_capsule(ca: &Capsule, cb: &Capsule, ctx: &Ctx, out: &mut Vec<ContactPoint>) {
    let core = segment_segment(ca.p, ca.u, cb.p, cb.u);
    let gap = core.d - ca.r - cb.r;
    if gap >= ctx.alert {
        return;
    }
    let sin = cross(ca.u, cb.u).abs();
    if sin < SIN_LEAVE && ctx.side_to_side(sin) {
        let m = perp(ca.u);
        let side = m.dot(&((cb.p[0] + cb.p[1]) - (ca.p[0] + ca.p[1])));
        let (n, face) = if side >= 0.0 { (m, 0) } else { (-m, 1) };
        // Reference flank, oriented so that `n` is its outward normal (r0 → r1 along
        // perp(n)).
        let (f0, f1) = (ca.p[0] + n * ca.r, ca.p[1] + n * ca.r);
        let (r0, r1) = if perp(n).dot(&(f1 - f0)) >= 0.0 {
            (f0, f1)
        } else {
            (f1, f0)
        };
        if let Some(pts) = flank_on_face(r0, r1, n, cb)
            && pts[0].1 < ctx.alert
            && pts[1].1 < ctx.alert
        {
            push_two(ctx, out, n, true, face, &pts);
            return;
        }
    }
    ctx.push(out, core.n, core.point(ca.r, cb.r), gap, 0, 0);
}

/// Capsule–polygon: SAT over the polygon's normals and the core's normal; exact
/// segment–polygon distance when the core is outside; two points when the flank lies
/// along a polygon face (the reference).
fn contact_capsule_polygon(cap: &Capsule, poly: &Poly, ctx: &Ctx, out: &mut Vec<ContactPoint>) {
    let alert = ctx.alert + cap.r;
    let mut sep_p = Real::NEG_INFINITY;
    let mut f = 0;
    for i in 0..poly.n {
        let nn = poly.nrm[i];
        let s = nn
            .dot(&(cap.p[0] - poly.v[i]))
            .min(nn.dot(&(cap.p[1] - poly.v[i])));
        if s > sep_p {
            sep_p = s;
            f = i;
        }
    }
    if sep_p >= alert {
        return;
    }
    let m = perp(cap.u);
    let (mut lo, mut hi, mut ilo, mut ihi) = (Real::INFINITY, Real::NEG_INFINITY, 0, 0);
    for i in 0..poly.n {
        let x = m.dot(&(poly.v[i] - cap.p[0]));
        if x < lo {
            lo = x;
            ilo = i;
        }
        if x > hi {
            hi = x;
            ihi = i;
        }
    }
    let (sep_s, axis, vs) = if lo >= -hi {
        (lo, m, ilo)
    } else {
        (-hi, -m, ihi)
    };
    if sep_s >= alert {
        return;
    }
    let core = if sep_p.max(sep_s) > 0.0 {
        // Cores apart: the closest pair has a segment end or a polygon vertex.
        let mut best = (Real::INFINITY, cap.p[0], poly.v[0]);
        for &p in &cap.p {
            for i in 0..poly.n {
                let q = closest_on_segment(p, poly.v[i], poly.v[poly.next(i)]);
                let l2 = (q - p).norm_squared();
                if l2 < best.0 {
                    best = (l2, p, q);
                }
            }
        }
        for &q in &poly.v[..poly.n] {
            let p = closest_on_segment(q, cap.p[0], cap.p[1]);
            let l2 = (q - p).norm_squared();
            if l2 < best.0 {
                best = (l2, p, q);
            }
        }
        let l = best.0.sqrt();
        CoreDist {
            d: l,
            n: (best.2 - best.1) / l,
            p: best.1,
            q: best.2,
        }
    } else if sep_p >= sep_s {
        let nf = poly.nrm[f];
        let k = usize::from(nf.dot(&cap.p[1]) < nf.dot(&cap.p[0]));
        let p = cap.p[k];
        CoreDist {
            d: sep_p,
            n: -nf,
            p,
            q: p - nf * sep_p,
        }
    } else {
        let q = poly.v[vs];
        CoreDist {
            d: sep_s,
            n: axis,
            p: q - axis * sep_s,
            q,
        }
    };
    let gap = core.d - cap.r;
    if gap >= ctx.alert {
        return;
    }
    let nf = poly.nrm[f];
    let sin = nf.dot(&cap.u).abs();
    if sin < SIN_LEAVE
        && ctx.side_to_side(sin)
        && let Some(pts) = flank_on_face(poly.v[f], poly.v[poly.next(f)], nf, cap)
        && pts[0].1 < ctx.alert
        && pts[1].1 < ctx.alert
    {
        push_two(ctx, out, nf, false, f, &pts);
        return;
    }
    ctx.push(out, core.n, core.point(cap.r, 0.0), gap, 0, 0);
}

/// Largest separation of `q` from the faces of `p`: `(separation, face)`; stops early
/// once it reaches `alert`.
#[inline(always)]
fn max_separation(p: &Poly, q: &Poly, alert: Real) -> (Real, usize) {
    let mut best = Real::NEG_INFINITY;
    let mut f = 0;
    for i in 0..p.n {
        let n = p.nrm[i];
        let v0 = n.dot(&p.v[i]);
        let mut m = Real::INFINITY;
        for j in 0..q.n {
            m = m.min(n.dot(&q.v[j]));
        }
        let s = m - v0;
        if s > best {
            best = s;
            f = i;
            if s >= alert {
                break;
            }
        }
    }
    (best, f)
}

/// Exact distance between polygons `r` and `inc` known to be apart, `r` inside
/// `n·x ≤ c` and `inc` inside `n·x ≥ c + sep`, `0 < sep < alert`: returns
/// `(distance², point on r, point on inc)`. Only features within `alert` of the
/// separating band can hold a closest pair closer than `alert`; beyond, the result is
/// only an upper bound ≥ alert, which the caller rejects anyway.
// Indices, not iterators: each loop also reads the next vertex of the same polygon.
#[allow(clippy::needless_range_loop)]
fn separated_closest(
    r: &Poly,
    inc: &Poly,
    n: Vec2,
    c: Real,
    sep: Real,
    alert: Real,
) -> (Real, Vec2, Vec2) {
    let mut in_r = [false; 6];
    let mut in_i = [false; 6];
    for i in 0..r.n {
        in_r[i] = n.dot(&r.v[i]) > c + sep - alert;
    }
    for j in 0..inc.n {
        in_i[j] = n.dot(&inc.v[j]) < c + alert;
    }
    let mut best = (Real::INFINITY, r.v[0], inc.v[0]);
    for j in 0..inc.n {
        if !in_i[j] {
            continue;
        }
        let q = inc.v[j];
        for i in 0..r.n {
            let i1 = r.next(i);
            if in_r[i] || in_r[i1] {
                let p = closest_on_segment(q, r.v[i], r.v[i1]);
                let l2 = (q - p).norm_squared();
                if l2 < best.0 {
                    best = (l2, p, q);
                }
            }
        }
    }
    for i in 0..r.n {
        if !in_r[i] {
            continue;
        }
        let p = r.v[i];
        for j in 0..inc.n {
            let j1 = inc.next(j);
            if in_i[j] || in_i[j1] {
                let q = closest_on_segment(p, inc.v[j], inc.v[j1]);
                let l2 = (q - p).norm_squared();
                if l2 < best.0 {
                    best = (l2, p, q);
                }
            }
        }
    }
    best
}

/// Polygon–polygon: SAT over both polygons' face normals; the face of largest
/// separation is the reference, the other polygon's most anti-parallel edge the
/// incident edge. Side-to-side: the incident edge clipped to the reference face (on
/// the first body), two points. Otherwise one exact point.
fn contact_polygon_polygon(pa: &Poly, pb: &Poly, ctx: &Ctx, out: &mut Vec<ContactPoint>) {
    let alert = ctx.alert;
    let (sa, ia) = max_separation(pa, pb, alert);
    if sa >= alert {
        return;
    }
    let (sb, ib) = max_separation(pb, pa, alert);
    if sb >= alert {
        return;
    }
    let ref_first = sa >= sb;
    // The candidate faces of a side-to-side contact: A's and B's, mutually most
    // anti-parallel.
    let (fa, fb) = if ref_first {
        (ia, pb.most_anti(pa.nrm[ia]))
    } else {
        (pa.most_anti(pb.nrm[ib]), ib)
    };
    let sin = cross(pa.nrm[fa], pb.nrm[fb]).abs();
    if sin < SIN_LEAVE && pa.nrm[fa].dot(&pb.nrm[fb]) < 0.0 && ctx.side_to_side(sin) {
        // Reference on the first body, whichever separation is larger, for stable keys.
        let n = pa.nrm[fa];
        let (r0, r1) = (pa.v[fa], pa.v[pa.next(fa)]);
        let g = if ref_first { fb } else { pb.most_anti(n) };
        let t = perp(n);
        if let Some(ends) = clip(pb.v[g], pb.v[pb.next(g)], t, t.dot(&r0), t.dot(&r1)) {
            let pts = ends.map(|(x, _)| (x, n.dot(&(x - r0))));
            if pts[0].1 < alert && pts[1].1 < alert {
                push_two(ctx, out, n, true, fa, &pts);
                return;
            }
        }
    }
    let (r, inc, fref, sep) = if ref_first {
        (pa, pb, ia, sa)
    } else {
        (pb, pa, ib, sb)
    };
    let n = r.nrm[fref];
    // (distance, point on r, point on inc, normal r → inc)
    let (d, pr, qi, nri) = if sep <= 0.0 {
        // The support vertex of `inc` along −n: its SAT separation is `sep`.
        let mut best = (Real::INFINITY, 0);
        for k in 0..inc.n {
            let x = n.dot(&inc.v[k]);
            if x < best.0 {
                best = (x, k);
            }
        }
        let q = inc.v[best.1];
        (sep, q - n * sep, q, n)
    } else {
        let c = n.dot(&r.v[fref]);
        let (l2, p, q) = separated_closest(r, inc, n, c, sep, alert);
        let l = l2.sqrt();
        if l >= alert {
            return;
        }
        (l, p, q, if l > 0.0 { (q - p) / l } else { n })
    };
    let (normal, p, q) = if ref_first {
        (nri, pr, qi)
    } else {
        (-nri, qi, pr)
    };
    ctx.push(out, normal, (p + q) * 0.5, d, 0, 0);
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
        _ => unreachable!("primitives are ordered by rank"),
    }
}

/// Signed distance of `x` from the wall line, positive inside the frame (length).
#[inline(always)]
fn wall_distance(x: Vec2, wall: &Wall) -> Real {
    let ax = wall.side.axis();
    (x[ax] - wall.coordinate) * wall.side.inward_normal()[ax]
}

/// Circles against a wall: one point per circle (feature: lobe index).
fn contact_circles_wall(c: &Circles, wall: &Wall, ctx: &Ctx, out: &mut Vec<ContactPoint>) {
    let normal = -wall.side.inward_normal();
    for i in 0..c.count {
        let gap = wall_distance(c.centre[i], wall) - c.radius;
        if gap < ctx.alert {
            ctx.push(
                out,
                normal,
                c.centre[i] + normal * (c.radius + 0.5 * gap),
                gap,
                i as u32,
                0,
            );
        }
    }
}

/// Capsule against a wall: the lower end's cap (one point), or two points when the
/// flank is parallel to the wall (feature `1 + end`).
fn contact_capsule_wall(cap: &Capsule, wall: &Wall, ctx: &Ctx, out: &mut Vec<ContactPoint>) {
    let m = wall.side.inward_normal();
    let normal = -m;
    let s = [
        wall_distance(cap.p[0], wall) - cap.r,
        wall_distance(cap.p[1], wall) - cap.r,
    ];
    let k = usize::from(s[1] < s[0]);
    if s[k] >= ctx.alert {
        return;
    }
    let sin = m.dot(&cap.u).abs();
    if sin < SIN_LEAVE && ctx.side_to_side(sin) {
        // The wall is the reference face; the lower end's cap support point and the
        // upper end of the flank facing the wall.
        let fm = perp(cap.u);
        let fm = if fm.dot(&m) < 0.0 { fm } else { -fm };
        let x = [
            if k == 0 {
                cap.p[0] - m * cap.r
            } else {
                cap.p[0] + fm * cap.r
            },
            if k == 1 {
                cap.p[1] - m * cap.r
            } else {
                cap.p[1] + fm * cap.r
            },
        ];
        let g = [wall_distance(x[0], wall), wall_distance(x[1], wall)];
        if g[0] < ctx.alert && g[1] < ctx.alert {
            for e in 0..2 {
                ctx.push(
                    out,
                    normal,
                    x[e] + normal * (0.5 * g[e]),
                    g[e],
                    1 + e as u32,
                    0,
                );
            }
            return;
        }
    }
    let x = cap.p[k] - m * cap.r;
    ctx.push(
        out,
        normal,
        x + normal * (0.5 * s[k]),
        s[k],
        1 + k as u32,
        0,
    );
}

/// Polygon against a wall: the lowest vertex (one point), or the two ends of the edge
/// parallel to the wall (feature `1 + vertex`).
fn contact_polygon_wall(poly: &Poly, wall: &Wall, ctx: &Ctx, out: &mut Vec<ContactPoint>) {
    let normal = -wall.side.inward_normal();
    let mut s = [0.0; 6];
    let mut k = 0;
    for i in 0..poly.n {
        s[i] = wall_distance(poly.v[i], wall);
        if s[i] < s[k] {
            k = i;
        }
    }
    if s[k] >= ctx.alert {
        return;
    }
    let (kp, kn) = (poly.prev(k), poly.next(k));
    let w = if s[kp] < s[kn] { kp } else { kn };
    let sin = (s[w] - s[k]) / (poly.v[w] - poly.v[k]).norm();
    let two = sin < SIN_LEAVE && s[w] < ctx.alert && ctx.side_to_side(sin);
    let which = [k, w];
    for &i in &which[..if two { 2 } else { 1 }] {
        ctx.push(
            out,
            normal,
            poly.v[i] + normal * (0.5 * s[i]),
            s[i],
            1 + i as u32,
            0,
        );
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
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::{PI, rotate};
    use crate::shape::{ETA0, Family};
    use crate::world::{Drive, Side};

    fn shape(f: Family, eta: Real, r: Real) -> Shape {
        Shape::new(f, eta, r).unwrap()
    }

    fn pair(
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

    fn floor(y: Real) -> Wall {
        Wall {
            side: Side::Bottom,
            coordinate: y,
            velocity: 0.0,
            drive: Drive::Fixed,
            mass: 1.0,
            reaction: 0.0,
        }
    }

    fn close(a: Real, b: Real, tol: Real) -> bool {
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
    fn two_disks_touching_give_one_point_with_the_right_gap() {
        let s = shape(Family::Disk, 0.0, 1.0);
        let out = pair(&s, Vec2::zeros(), 0.0, &s, Vec2::new(1.9, 0.0), 0.0, 0.01);
        assert_eq!(out.len(), 1);
        assert!((out[0].gap + 0.1).abs() < 1e-15);
        assert!((out[0].normal - Vec2::new(1.0, 0.0)).norm() < 1e-15);
        assert!((out[0].point - Vec2::new(0.95, 0.0)).norm() < 1e-15);
    }

    #[test]
    fn a_trimer_flat_on_the_floor_touches_with_two_lobes() {
        // Lobes at 0°, 120°, 240°: rotated by 90° two lobes (at 210° and 330°) are lowest.
        let s = shape(Family::Trimer, 0.3, 1.0);
        let Geometry::Trimer {
            lobe_radius,
            lobe_offset,
        } = *s.geometry()
        else {
            panic!()
        };
        let low = lobe_offset * 0.5 + lobe_radius;
        let mut out = Vec::new();
        let pos = Vec2::new(0.0, low);
        collide_wall(&s, pos, PI / 2.0, &floor(0.0), 0, 1e-6, &mut out);
        assert_eq!(out.len(), 2);
        for p in &out {
            assert!(p.gap.abs() < 1e-12);
            assert_eq!(p.normal, Vec2::new(0.0, -1.0));
        }
    }

    #[test]
    fn disk_on_the_flank_and_on_the_cap_of_a_capsule() {
        let d = shape(Family::Disk, 0.0, 0.5);
        let b = shape(Family::RoundedRectangle, 0.4, 1.0); // h = 0.4, r = 0.6
        // above the flank
        let out = pair(&d, Vec2::new(0.1, 1.2), 0.0, &b, Vec2::zeros(), 0.0, 0.2);
        assert_eq!(out.len(), 1);
        assert!(close(out[0].gap, 0.1, 1e-15));
        assert!((out[0].normal - Vec2::new(0.0, -1.0)).norm() < 1e-15);
        assert!((out[0].point - Vec2::new(0.1, 0.65)).norm() < 1e-15);
        // beyond the right cap, on the axis
        let out = pair(&d, Vec2::new(1.5, 0.0), 0.0, &b, Vec2::zeros(), 0.0, 0.2);
        assert!(close(out[0].gap, 1.1 - 1.1, 1e-15) && out[0].normal.x == -1.0);
        assert_eq!(out[0].key, point_key(0, 1, 0, 0));
    }

    #[test]
    fn disk_against_a_hexagon_face_vertex_and_inside() {
        let d = shape(Family::Disk, 0.0, 0.3);
        let h = shape(Family::ElongatedHexagon, ETA0, 1.0); // regular, flat top y = s
        let s = 1.0 - ETA0;
        // above the top face
        let out = pair(
            &h,
            Vec2::zeros(),
            0.0,
            &d,
            Vec2::new(0.1, s + 0.35),
            0.0,
            0.1,
        );
        assert_eq!(out.len(), 1);
        assert!(close(out[0].gap, 0.05, 1e-14), "{}", out[0].gap);
        assert!((out[0].normal - Vec2::new(0.0, 1.0)).norm() < 1e-14);
        // beyond the tip (1, 0) on the x axis: vertex region
        let out = pair(&h, Vec2::zeros(), 0.0, &d, Vec2::new(1.32, 0.0), 0.0, 0.1);
        assert!(close(out[0].gap, 0.02, 1e-14));
        assert!((out[0].normal - Vec2::new(1.0, 0.0)).norm() < 1e-14);
        // centre inside, 0.1 below the top face: penetration r + 0.1
        let out = pair(
            &h,
            Vec2::zeros(),
            0.0,
            &d,
            Vec2::new(0.0, s - 0.1),
            0.0,
            0.1,
        );
        assert!(close(out[0].gap, -0.4, 1e-14));
        assert!((out[0].normal - Vec2::new(0.0, 1.0)).norm() < 1e-14);
    }

    #[test]
    fn trimer_lobes_against_capsule_and_hexagon_each_give_a_point() {
        let t = shape(Family::Trimer, 0.3, 1.0);
        let Geometry::Trimer {
            lobe_radius,
            lobe_offset,
        } = *t.geometry()
        else {
            panic!()
        };
        // lobes 1 and 2 at 120° and 240°: lowest two at angle π/2 sit at y = −d/2
        let b = shape(Family::RoundedRectangle, 0.5, 2.0); // h = 1, r = 1
        let y = 1.0 + lobe_radius + lobe_offset * 0.5 + 0.01;
        let out = pair(
            &b,
            Vec2::zeros(),
            0.0,
            &t,
            Vec2::new(0.0, y),
            PI / 2.0,
            0.05,
        );
        assert_eq!(out.len(), 2);
        for p in &out {
            assert!(close(p.gap, 0.01, 1e-13), "{}", p.gap);
            assert!((p.normal - Vec2::new(0.0, 1.0)).norm() < 1e-13);
        }
        let h = shape(Family::ElongatedHexagon, 0.3, 2.0); // top face at y = 1.4
        let y = 1.4 + lobe_radius + lobe_offset * 0.5 - 0.02;
        let out = pair(
            &t,
            Vec2::new(0.0, y),
            PI / 2.0,
            &h,
            Vec2::zeros(),
            0.0,
            0.05,
        );
        assert_eq!(out.len(), 2);
        for p in &out {
            assert!(close(p.gap, -0.02, 1e-13), "{}", p.gap);
            assert!((p.normal - Vec2::new(0.0, -1.0)).norm() < 1e-13);
        }
        let feats: Vec<u64> = out.iter().map(|p| (p.key >> 6) & 63).collect();
        assert_eq!(feats, vec![1, 2]);
    }

    #[test]
    fn crossed_capsules_get_the_least_overlap_axis() {
        let b = shape(Family::RoundedRectangle, 0.5, 1.0); // h = 0.5, r = 0.5
        let out = pair(
            &b,
            Vec2::zeros(),
            0.0,
            &b,
            Vec2::new(0.0, 0.1),
            PI / 2.0,
            0.01,
        );
        assert_eq!(out.len(), 1);
        // Cores: [−.5,.5]×{0} and {0}×[−.4,.6]; least overlap along ±x is 0.5, along
        // +y is 0.4 (move B up by 0.4): depth 0.4, gap = −0.4 − 1.
        assert!(close(out[0].gap, -1.4, 1e-15), "{}", out[0].gap);
        assert!((out[0].normal - Vec2::new(0.0, 1.0)).norm() < 1e-15);
    }

    #[test]
    fn parallel_capsules_touch_side_to_side_with_flank_keys() {
        let b = shape(Family::RoundedRectangle, 0.5, 1.0);
        let out = pair(&b, Vec2::zeros(), 0.0, &b, Vec2::new(0.3, 0.99), 0.0, 0.05);
        assert_eq!(out.len(), 2);
        for p in &out {
            assert!(close(p.gap, -0.01, 1e-15));
            assert_eq!(p.normal, Vec2::new(0.0, 1.0));
        }
        // the overlap of the flanks in projection is [−0.2, 0.5]; the reference flank
        // (the top one, outward normal +y) runs from +x to −x
        assert!(close(out[0].point.x, 0.5, 1e-15) && close(out[1].point.x, -0.2, 1e-15));
        assert_eq!(out[0].key, point_key(0, 1, 1, 1));
        assert_eq!(out[1].key, point_key(0, 1, 1, 2));
        // beyond the angle: one point
        let out = pair(&b, Vec2::zeros(), 0.0, &b, Vec2::new(0.3, 0.99), 0.03, 0.05);
        assert_eq!(out.len(), 1);
    }

    #[test]
    fn capsule_flat_on_a_hexagon_face_gives_two_points() {
        let b = shape(Family::RoundedRectangle, 0.3, 0.5); // h = 0.15, r = 0.35
        let h = shape(Family::TruncatedTriangle, 0.3, 1.0);
        // C's faces tangent to the inscribed circle have normals at 30°, 150°, 270°:
        // rotate by −30° + 90° so a tangent face is the top y = 0.7.
        let ang = PI / 3.0;
        let out = pair(&b, Vec2::new(0.0, 1.04), 0.0, &h, Vec2::zeros(), ang, 0.05);
        assert_eq!(out.len(), 2, "{out:?}");
        for p in &out {
            assert!(close(p.gap, -0.01, 1e-14), "{}", p.gap);
            assert!((p.normal - Vec2::new(0.0, -1.0)).norm() < 1e-14);
        }
        // tilted by 5°: one point, the lower cap
        let out = pair(
            &b,
            Vec2::new(0.0, 1.1),
            5f64.to_radians(),
            &h,
            Vec2::zeros(),
            ang,
            0.05,
        );
        assert_eq!(out.len(), 1);
        let expect = 1.1 - 0.15 * 5f64.to_radians().sin() - 0.35 - 0.7;
        assert!(close(out[0].gap, expect, 1e-14), "{} {expect}", out[0].gap);
    }

    #[test]
    fn hexagons_edge_to_edge_and_vertex_to_face() {
        let h = shape(Family::ElongatedHexagon, ETA0, 1.0);
        let s = 1.0 - ETA0;
        // B above A, faces anti-parallel, shifted by 0.2 along x: two points
        let out = pair(
            &h,
            Vec2::zeros(),
            0.0,
            &h,
            Vec2::new(0.2, 2.0 * s - 0.01),
            0.0,
            0.05,
        );
        assert_eq!(out.len(), 2);
        let half = 0.5; // regular hexagon of R = 1: edge length 1
        // the top face of A (counter-clockwise) runs from +x to −x
        assert!(close(out[0].point.x, half, 1e-14));
        assert!(close(out[1].point.x, -half + 0.2, 1e-14));
        for p in &out {
            assert!(close(p.gap, -0.01, 1e-14));
            assert!((p.normal - Vec2::new(0.0, 1.0)).norm() < 1e-15);
        }
        // B rotated by 30°: a corner points down on A's top face
        let out = pair(
            &h,
            Vec2::zeros(),
            0.0,
            &h,
            Vec2::new(0.1, s + 1.0 - 0.02),
            PI / 6.0,
            0.05,
        );
        assert_eq!(out.len(), 1);
        assert!(close(out[0].gap, -0.02, 1e-14), "{}", out[0].gap);
        assert!((out[0].normal - Vec2::new(0.0, 1.0)).norm() < 1e-14);
        // corner to corner, apart along x: tips (1, 0) and (2.1 − 1, 0)
        let out = pair(&h, Vec2::zeros(), 0.0, &h, Vec2::new(2.03, 0.0), 0.0, 0.05);
        assert_eq!(out.len(), 1);
        assert!(close(out[0].gap, 0.03, 1e-14));
        // diagonal corner–corner: the SAT axis is not the distance direction
        let dir = Vec2::new(1.0, 1.0).normalize();
        let c = 1.0 + 0.3;
        let out = pair(
            &h,
            Vec2::zeros(),
            PI / 4.0,
            &h,
            dir * (c + 1.0),
            PI / 4.0,
            0.5,
        );
        assert_eq!(out.len(), 1);
        assert!(close(out[0].gap, 0.3, 1e-14), "{}", out[0].gap);
        assert!((out[0].normal - dir).norm() < 1e-14);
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
                for k in 0..40 {
                    let pa = Vec2::new(0.0, 0.0);
                    let pb = rotate(Vec2::new(0.85, 0.0), 0.37 * k as Real);
                    let (aa, ab) = (0.11 * k as Real, -0.23 * k as Real);
                    let mut o1 = Vec::new();
                    let mut o2 = Vec::new();
                    collide(sa, pa, aa, sb, pb, ab, 3, 7, 0.1, &mut o1);
                    collide(sb, pb, ab, sa, pa, aa, 7, 3, 0.1, &mut o2);
                    assert_eq!(o1.len(), o2.len());
                    let f = |p: &ContactPoint| (p.key >> 6 & 63, p.key & 63);
                    o2.sort_by_key(|p| (f(p).1, f(p).0));
                    o1.sort_by_key(f);
                    for (p, q) in o1.iter().zip(&o2) {
                        assert_eq!(p.normal, -q.normal);
                        assert_eq!(p.gap, q.gap);
                        assert_eq!(f(p), (f(q).1, f(q).0));
                        assert!((p.normal.norm() - 1.0).abs() < 1e-15);
                    }
                }
            }
        }
    }

    #[test]
    fn capsule_and_hexagon_on_the_floor() {
        let b = shape(Family::RoundedRectangle, 0.5, 1.0);
        let mut out = Vec::new();
        collide_wall(
            &b,
            Vec2::new(0.0, 0.49),
            0.0,
            &floor(0.0),
            0,
            0.05,
            &mut out,
        );
        assert_eq!(out.len(), 2);
        assert!(out.iter().all(|p| close(p.gap, -0.01, 1e-15)));
        out.clear();
        // tilted by 10°: the lower cap only, feature 1 + end (end 0 is at −x, lower
        // for a positive angle)
        let a = 10f64.to_radians();
        collide_wall(&b, Vec2::new(0.0, 0.6), a, &floor(0.0), 0, 0.05, &mut out);
        assert_eq!(out.len(), 1);
        assert!(close(out[0].gap, 0.6 - 0.5 * a.sin() - 0.5, 1e-15));
        assert_eq!(out[0].key, point_key(0, Side::Bottom.id(), 1, 0));
        out.clear();
        let h = shape(Family::ElongatedHexagon, 0.3, 1.0);
        collide_wall(
            &h,
            Vec2::new(0.0, 0.69),
            0.0,
            &floor(0.0),
            0,
            0.05,
            &mut out,
        );
        assert_eq!(out.len(), 2);
        assert!(out.iter().all(|p| close(p.gap, -0.01, 1e-15)));
        out.clear();
        collide_wall(
            &h,
            Vec2::new(0.0, 0.99),
            PI / 2.0,
            &floor(0.0),
            0,
            0.05,
            &mut out,
        );
        assert_eq!(out.len(), 1);
        assert!(close(out[0].gap, -0.01, 1e-15));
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
