//! Particle–wall routines: each primitive against one wall of the frame, by the signed
//! distance of its points to the wall line ([`wall_distance`]).
//!
//! | routine | points |
//! |---|---|
//! | `contact_circles_wall` | one per circle ([`contact_circle_wall`]) |
//! | `contact_capsule_wall` | the lower end's cap, or two when the flank is parallel to the wall |
//! | `contact_polygon_wall` | the lowest vertex, or the two ends of the edge parallel to the wall |
//!
//! The wall is always the reference face and the second body; the normal is the wall's
//! outward normal (from the particle into the wall). Features: the lobe index for
//! circles, `1 + end` for a capsule, `1 + vertex` for a polygon, so the single point
//! keeps its key when the second one appears.

use super::{Capsule, Circles, ContactPoint, Ctx, Poly, SIN_LEAVE, point_key};
use crate::math::{Real, Vec2, perp};
use crate::world::{BodyId, Wall};

/// Signed distance of the point `x` from the wall line, positive inside the frame
/// (length): `(x − wall) · inward normal`, along the wall's axis only. The one
/// definition for every contact with a wall (the detection's cull, the pair routines,
/// a solver's direct circle path).
#[inline(always)]
pub fn wall_distance(x: Vec2, wall: &Wall) -> Real {
    let ax = wall.side.axis();
    (x[ax] - wall.coordinate) * wall.side.inward_normal()[ax]
}

/// One circle (centre `c`, radius `r`, feature `k` of particle `a`) against a wall: its
/// contact point if `gap < alert` (length), with the narrow phase's conventions —
/// normal the wall's outward normal, point midway between the circle and the wall,
/// key `point_key(a, wall id, k, 0)`. The one routine for every circle–wall point
/// (disks, trimer lobes, a solver's direct circle path).
#[inline(always)]
pub fn contact_circle_wall(
    c: Vec2,
    r: Real,
    wall: &Wall,
    a: BodyId,
    k: u32,
    alert: Real,
) -> Option<ContactPoint> {
    let normal = -wall.side.inward_normal();
    let gap = wall_distance(c, wall) - r;
    let b = wall.side.id();
    (gap < alert).then(|| ContactPoint {
        a,
        b,
        key: point_key(a, b, k, 0),
        normal,
        point: c + normal * (r + 0.5 * gap),
        gap,
    })
}

/// Circles against a wall: one point per circle (feature: lobe index).
pub(super) fn contact_circles_wall(
    c: &Circles,
    wall: &Wall,
    ctx: &Ctx,
    out: &mut Vec<ContactPoint>,
) {
    for i in 0..c.count {
        if let Some(p) =
            contact_circle_wall(c.centre[i], c.radius, wall, ctx.a, i as u32, ctx.alert)
        {
            out.push(p);
        }
    }
}

/// Capsule against a wall: the lower end's cap (one point), or two points when the
/// flank is parallel to the wall (feature `1 + end`).
pub(super) fn contact_capsule_wall(
    cap: &Capsule,
    wall: &Wall,
    ctx: &Ctx,
    out: &mut Vec<ContactPoint>,
) {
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
pub(super) fn contact_polygon_wall(
    poly: &Poly,
    wall: &Wall,
    ctx: &Ctx,
    out: &mut Vec<ContactPoint>,
) {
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

#[cfg(test)]
mod tests {
    use super::super::tests::{close, floor, shape};
    use super::super::{collide_wall, trimer_lobes_at};
    use super::*;
    use crate::math::{PI, rotate_cs};
    use crate::shape::{Family, Geometry, trimer_lobe_centres};
    use crate::world::{Drive, Side};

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

    /// The arithmetic a solver's direct circle path used before it called
    /// [`contact_circle_wall`]: the two must agree bit for bit.
    fn direct_wall_point(c: Vec2, r: Real, wall: &Wall, a: BodyId, k: u32) -> Option<ContactPoint> {
        let m = wall.side.inward_normal();
        let ax = wall.side.axis();
        let gap = (c[ax] - wall.coordinate) * m[ax] - r;
        let b = wall.side.id();
        (gap < 0.0).then(|| ContactPoint {
            a,
            b,
            key: point_key(a, b, k, 0),
            normal: -m,
            point: c - m * (r + 0.5 * gap),
            gap,
        })
    }

    #[test]
    fn the_circle_wall_point_is_the_direct_one_bit_for_bit() {
        let mut hits = 0;
        for (s, side) in Side::ALL.into_iter().enumerate() {
            let wall = Wall {
                side,
                coordinate: [0.0, 3.0, 2.5, -0.0][s],
                velocity: 0.0,
                drive: Drive::Fixed,
                mass: 1.0,
                reaction: 0.0,
            };
            for k in 0..200 {
                let t = k as Real * 0.37;
                let c = Vec2::new(1.5 + 1.6 * t.cos(), 1.25 + 1.4 * (1.3 * t).sin());
                let r = 0.05 + 0.3 * (0.7 * t).cos().abs();
                let mine = contact_circle_wall(c, r, &wall, 7, k % 3, 0.0);
                assert_eq!(mine, direct_wall_point(c, r, &wall, 7, k % 3));
                hits += usize::from(mine.is_some());
                let d = wall_distance(c, &wall);
                assert_eq!(
                    d,
                    (c[side.axis()] - wall.coordinate) * side.inward_normal()[side.axis()]
                );
            }
        }
        assert!(hits > 20, "{hits}");
    }

    #[test]
    fn trimer_lobes_are_the_body_frame_centres_rotated_and_moved() {
        let s = shape(Family::Trimer, 0.4, 1.0);
        let Geometry::Trimer { lobe_offset, .. } = *s.geometry() else {
            panic!()
        };
        let pos = Vec2::new(0.3, -1.2);
        for k in 0..20 {
            let (sn, cs) = (0.41 * k as Real - PI).sin_cos();
            let placed = trimer_lobes_at(lobe_offset, pos, cs, sn);
            let body = trimer_lobe_centres(lobe_offset);
            for (p, l) in placed.iter().zip(body) {
                assert_eq!(*p, pos + rotate_cs(l, cs, sn));
            }
        }
    }
}
