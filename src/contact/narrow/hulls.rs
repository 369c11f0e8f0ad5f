//! Pair routines whose second body is a user-defined polygon (a `Prim::Hull`), and a
//! user polygon against a wall: parry's contact manifolds (through the adapter
//! `crate::parry`), turned into contact points by the hand-written routines' rules.
//!
//! parry gives one normal and up to two points, unfiltered (a corner on a face comes
//! with the far end of the clipped face). The rules applied here, as in `polygons`:
//! * a point is kept only if its distance is below the alert distance;
//! * two points (side-to-side) only when the two bodies' facing sides are within the
//!   same hysteresis band of parallel ([`Ctx::side_to_side`]) and both points are
//!   kept; otherwise the one point of least distance (the exact gap: parry's GJK/EPA
//!   normal, the deepest clipped end);
//! * keys: `(0, 0)` for the one point of two convex bodies, the lobe index for a
//!   circle; for a side-to-side pair `1 + face` of the routine's first body (the
//!   reference, as in `polygons`) and `1 + end`, ends in increasing order along
//!   `perp(normal)`; against a wall `1 + vertex` (the nearest core vertex);
//! * antisymmetry comes from the dispatcher, which always calls these routines in
//!   one order (rank, then body id) and flips the result.
//!
//! A polygon's parry shape is built once with the particle (it lives in its
//! `RoundedPolygon`); the other body's is built here, per call: mixed scenes are rare,
//! and parry's own cost (≈ 1 µs per pair) dominates.

use super::{Capsule, Circles, ContactPoint, Ctx, Poly, Prim, SIN_LEAVE, push_two};
use crate::math::{Real, Vec2, cross, perp, rotate_cs};
use crate::parry::{Hull, Manifold, Placement, manifolds};
use crate::shape::RoundedPolygon;
use crate::world::Wall;
use std::sync::Arc;

/// A user polygon placed in the world: its shape and its placement.
#[derive(Clone, Debug)]
pub(crate) struct HullPrim {
    pub(crate) poly: Arc<RoundedPolygon>,
    pub(crate) at: Placement,
}

impl HullPrim {
    /// Outward unit normals of the core's edges, world frame.
    fn normals(&self) -> Vec<Vec2> {
        self.poly
            .normals()
            .iter()
            .map(|&n| rotate_cs(n, self.at.cos, self.at.sin))
            .collect()
    }

    /// The core vertex nearest to the world point `x`.
    fn nearest_vertex(&self, x: Vec2) -> usize {
        let local = rotate_cs(x - self.at.position, self.at.cos, -self.at.sin);
        let v = self.poly.vertices();
        (0..v.len())
            .min_by(|&i, &j| {
                (v[i] - local)
                    .norm_squared()
                    .total_cmp(&(v[j] - local).norm_squared())
            })
            .unwrap_or(0)
    }
}

/// The side normals of a capsule (flank 0 along `+perp(u)`, 1 along `−perp(u)`).
fn capsule_faces(cap: &Capsule) -> Vec<Vec2> {
    vec![perp(cap.u), -perp(cap.u)]
}

/// A capsule as parry sees it, and where.
fn capsule_hull(cap: &Capsule) -> (Hull, Placement) {
    let half = 0.5 * (cap.p[1] - cap.p[0]).norm();
    (
        Hull::capsule_x(half, cap.r),
        Placement {
            position: (cap.p[0] + cap.p[1]) * 0.5,
            cos: cap.u.x,
            sin: cap.u.y,
        },
    )
}

/// An η-set polygon (world vertices) as parry sees it, and where.
fn poly_hull(p: &Poly) -> (Hull, Placement) {
    let c = p.v[..p.n].iter().sum::<Vec2>() / p.n as Real;
    let local: Vec<Vec2> = p.v[..p.n].iter().map(|v| v - c).collect();
    (
        Hull::polygon(&local, 0.0).unwrap_or_else(|| Hull::ball(0.0)),
        Placement {
            position: c,
            cos: 1.0,
            sin: 0.0,
        },
    )
}

/// Writes the points of manifold `m` (first → second) by the module's rules;
/// `faces1`, `faces2` are the bodies' side normals (empty for a circle), `f1` the
/// first body's feature for a one-point contact.
fn emit(
    m: &Manifold,
    faces1: &[Vec2],
    faces2: &[Vec2],
    f1: u32,
    ctx: &Ctx,
    out: &mut Vec<ContactPoint>,
) {
    let Some(best) = m.points.iter().min_by(|a, b| a.dist.total_cmp(&b.dist)) else {
        return;
    };
    if best.dist >= ctx.alert {
        return;
    }
    let n = m.normal;
    if m.points.len() == 2 && !faces1.is_empty() && !faces2.is_empty() {
        let fa = most_along(faces1, n);
        let fb = most_along(faces2, -n);
        let sin = cross(faces1[fa], faces2[fb]).abs();
        if sin < SIN_LEAVE
            && faces1[fa].dot(&faces2[fb]) < 0.0
            && m.points.iter().all(|p| p.dist < ctx.alert)
            && ctx.side_to_side(sin)
        {
            let t = perp(n);
            let mut pts: Vec<(Vec2, Real)> = m
                .points
                .iter()
                .map(|p| ((p.on_first + p.on_second) * 0.5, p.dist))
                .collect();
            pts.sort_by(|a, b| t.dot(&a.0).total_cmp(&t.dot(&b.0)));
            // `push_two` takes surface points of the incident body and moves them
            // half a gap back along the normal: give it the second body's points.
            let two = [
                (pts[0].0 + n * (0.5 * pts[0].1), pts[0].1),
                (pts[1].0 + n * (0.5 * pts[1].1), pts[1].1),
            ];
            push_two(ctx, out, n, true, fa, &two);
            return;
        }
    }
    ctx.push(
        out,
        n,
        (best.on_first + best.on_second) * 0.5,
        best.dist,
        f1,
        0,
    );
}

/// Index of the normal most aligned with `d`.
fn most_along(faces: &[Vec2], d: Vec2) -> usize {
    let mut k = 0;
    for i in 1..faces.len() {
        if faces[i].dot(&d) > faces[k].dot(&d) {
            k = i;
        }
    }
    k
}

/// Any primitive (first, lower rank or lower id) against a user polygon (second).
pub(super) fn contact_any_hull(first: &Prim, h: &HullPrim, ctx: &Ctx, out: &mut Vec<ContactPoint>) {
    let hull = h.poly.hull();
    let prediction = ctx.alert.max(0.0);
    let faces2 = h.normals();
    match first {
        Prim::Circles(c) => contact_circles_hull(c, h, ctx, out),
        Prim::Capsule(cap) => {
            let (s1, p1) = capsule_hull(cap);
            for m in manifolds(&s1, p1, hull, h.at, prediction) {
                emit(&m, &capsule_faces(cap), &faces2, 0, ctx, out);
            }
        }
        Prim::Poly(p) => {
            let (s1, p1) = poly_hull(p);
            for m in manifolds(&s1, p1, hull, h.at, prediction) {
                emit(&m, &p.nrm[..p.n], &faces2, 0, ctx, out);
            }
        }
        Prim::Hull(g) => {
            for m in manifolds(g.poly.hull(), g.at, hull, h.at, prediction) {
                emit(&m, &g.normals(), &faces2, 0, ctx, out);
            }
        }
    }
}

/// Circles (a disk, a trimer's lobes) against a user polygon: one point per circle.
fn contact_circles_hull(c: &Circles, h: &HullPrim, ctx: &Ctx, out: &mut Vec<ContactPoint>) {
    let ball = Hull::ball(c.radius);
    for i in 0..c.count {
        let at = Placement {
            position: c.centre[i],
            cos: 1.0,
            sin: 0.0,
        };
        for m in manifolds(&ball, at, h.poly.hull(), h.at, ctx.alert.max(0.0)) {
            emit(&m, &[], &[], i as u32, ctx, out);
        }
    }
}

/// A user polygon against a wall: the nearest vertex's point, or the two ends of the
/// side parallel to the wall (features `1 + vertex`).
pub(super) fn contact_hull_wall(h: &HullPrim, wall: &Wall, ctx: &Ctx, out: &mut Vec<ContactPoint>) {
    let inward = wall.side.inward_normal();
    let ax = wall.side.axis();
    let mut on_line = Vec2::zeros();
    on_line[ax] = wall.coordinate;
    let plane = Hull::half_plane(inward);
    let at = Placement {
        position: on_line,
        cos: 1.0,
        sin: 0.0,
    };
    for m in manifolds(h.poly.hull(), h.at, &plane, at, ctx.alert.max(0.0)) {
        let Some(best) = m.points.iter().min_by(|a, b| a.dist.total_cmp(&b.dist)) else {
            continue;
        };
        if best.dist >= ctx.alert {
            continue;
        }
        let normal = -inward;
        let faces = h.normals();
        let f = most_along(&faces, normal);
        let sin = cross(faces[f], normal).abs();
        let two = m.points.len() == 2
            && sin < SIN_LEAVE
            && m.points.iter().all(|p| p.dist < ctx.alert)
            && ctx.side_to_side(sin);
        let chosen: Vec<_> = if two { m.points.clone() } else { vec![*best] };
        for p in chosen {
            let k = h.nearest_vertex(p.on_first);
            ctx.push(
                out,
                normal,
                (p.on_first + p.on_second) * 0.5,
                p.dist,
                1 + k as u32,
                0,
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::{close, floor, pair, shape, swapped_pairs_agree};
    use super::super::{History, collide_persistent, collide_wall};
    use crate::contact::ContactPoint;
    use crate::math::{PI, Real, Vec2, rotate};
    use crate::shape::{ETA0, Family, PolygonDef, Shape};

    fn polygon(vertices: &[[Real; 2]], rounding: Real, r: Real) -> Shape {
        Shape::polygon(&PolygonDef::new(vertices, rounding).unwrap(), r).unwrap()
    }

    fn square(r: Real) -> Shape {
        polygon(
            &[[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]],
            0.0,
            r,
        )
    }

    /// Half the side of the square of circumradius `r`.
    fn half_side(r: Real) -> Real {
        r / 2f64.sqrt()
    }

    #[test]
    fn two_squares_face_to_face_touch_at_two_points_with_the_hysteresis() {
        let s = square(1.0);
        let h = half_side(1.0);
        let at = |deg: Real| Vec2::new(0.3, 2.0 * h - 0.01 + 0.5 * deg.to_radians().abs());
        // Parallel: two points, one normal, the faces' overlap.
        let out = pair(&s, Vec2::zeros(), 0.0, &s, at(0.0), 0.0, 0.05);
        assert_eq!(out.len(), 2, "{out:?}");
        for p in &out {
            assert!(close(p.gap, -0.01, 1e-12), "{}", p.gap);
            assert!((p.normal - Vec2::y()).norm() < 1e-12);
        }
        assert!(close(out[0].point.x.min(out[1].point.x), 0.3 - h, 1e-12));
        assert!(close(out[0].point.x.max(out[1].point.x), h, 1e-12));
        // Inside the band (1.2°): one point without history, two after two.
        let rot = 1.2f64.to_radians();
        let one = pair(&s, Vec2::zeros(), 0.0, &s, at(1.2), rot, 0.05);
        assert_eq!(one.len(), 1);
        let mut kept = Vec::new();
        collide_persistent(
            &s,
            Vec2::zeros(),
            0.0,
            &s,
            at(1.2),
            rot,
            0,
            1,
            0.05,
            History::new(&out),
            &mut kept,
        );
        assert_eq!(kept.len(), 2);
        // Beyond the band (2°): one point even after two.
        let mut left = Vec::new();
        let rot = 2f64.to_radians();
        collide_persistent(
            &s,
            Vec2::zeros(),
            0.0,
            &s,
            at(2.0),
            rot,
            0,
            1,
            0.05,
            History::new(&out),
            &mut left,
        );
        assert_eq!(left.len(), 1);
    }

    #[test]
    fn side_to_side_keys_persist_through_parallel() {
        let s = square(1.0);
        let y = 2.0 * half_side(1.0) - 0.01;
        let keys = |deg: Real| {
            let mut k: Vec<u64> = pair(
                &s,
                Vec2::zeros(),
                0.0,
                &s,
                Vec2::new(0.2, y),
                deg.to_radians(),
                0.05,
            )
            .iter()
            .map(|p| p.key)
            .collect();
            k.sort();
            k
        };
        let k0 = keys(0.0);
        assert_eq!(k0.len(), 2);
        assert_eq!(keys(0.3), k0);
        assert_eq!(keys(-0.3), k0);
    }

    #[test]
    fn swapping_a_pair_with_a_polygon_negates_the_normal_exactly() {
        let fams = [
            shape(Family::Disk, 0.0, 0.4),
            shape(Family::Trimer, 0.4, 0.5),
            shape(Family::RoundedRectangle, 0.5, 0.5),
            shape(Family::TruncatedTriangle, 0.3, 0.5),
            polygon(&[[0.0, 0.0], [2.0, 0.0], [2.5, 1.0], [0.3, 1.5]], 0.1, 0.45),
            square(0.5),
        ];
        let mut seen = 0;
        for sa in &fams {
            for sb in &fams[4..] {
                seen += swapped_pairs_agree(sa, sb, 0.8, 1e-12);
            }
        }
        assert!(seen > 100, "{seen} points: the configurations barely touch");
    }

    #[test]
    fn a_user_hexagon_touches_like_the_hand_written_one() {
        // D at η0 is the regular hexagon with corners at 0°, 60°, …: the same polygon
        // given by its vertices goes through parry, the η-set one through the SAT.
        let d = shape(Family::ElongatedHexagon, ETA0, 1.0);
        let vs: Vec<[Real; 2]> = (0..6)
            .map(|k| {
                let a = PI / 3.0 * k as Real;
                [a.cos(), a.sin()]
            })
            .collect();
        let u = polygon(&vs, 0.0, 1.0);
        let mut compared = 0;
        for k in 0..200 {
            let t = k as Real;
            let pb = rotate(Vec2::new(1.6 + 0.002 * (k % 50) as Real, 0.0), 0.7 * t);
            let (aa, ab) = (0.31 * t, -0.17 * t);
            let hand = pair(&d, Vec2::zeros(), aa, &d, pb, ab, 0.05);
            let ours = pair(&u, Vec2::zeros(), aa, &u, pb, ab, 0.05);
            assert_eq!(hand.len(), ours.len(), "k = {k}: {hand:?} vs {ours:?}");
            let g = |v: &[ContactPoint]| v.iter().map(|p| p.gap).fold(Real::INFINITY, Real::min);
            if !hand.is_empty() {
                compared += 1;
                assert!(close(g(&hand), g(&ours), 1e-9), "k = {k}");
                assert!((hand[0].normal - ours[0].normal).norm() < 1e-9, "k = {k}");
            }
        }
        assert!(compared > 20, "{compared}");
    }

    #[test]
    fn a_polygon_on_the_floor_touches_at_its_lowest_corner_or_its_side() {
        let s = square(1.0);
        let h = half_side(1.0);
        let mut out = Vec::new();
        collide_wall(
            &s,
            Vec2::new(0.0, h - 0.01),
            0.0,
            &floor(0.0),
            0,
            0.05,
            &mut out,
        );
        assert_eq!(out.len(), 2);
        for p in &out {
            assert!(close(p.gap, -0.01, 1e-12) && p.normal == Vec2::new(0.0, -1.0));
        }
        // Tilted by 5°: the one lowest corner, which keeps its key.
        let tilt = 5f64.to_radians();
        let low = h * (tilt.cos() + tilt.sin());
        let mut one = Vec::new();
        collide_wall(
            &s,
            Vec2::new(0.0, low - 0.01),
            tilt,
            &floor(0.0),
            0,
            0.05,
            &mut one,
        );
        assert_eq!(one.len(), 1);
        assert!(close(one[0].gap, -0.01, 1e-12), "{}", one[0].gap);
        assert!(out.iter().any(|p| p.key == one[0].key));
    }
}
