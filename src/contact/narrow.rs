//! Narrow phase: one dispatcher, [`collide`], over every pair of families, and
//! [`collide_wall`] for a particle against a wall; each writes zero or more
//! [`ContactPoint`]s with `gap < alert`.
//!
//! Disks and trimers are sets of circles (a trimer's three lobes): every pair of
//! circles closer than the alert distance gives one point whose features are the lobe
//! indices, so a pair of trimers can touch at 1, 2 or 3 places, each with its own
//! normal.

use super::{ContactPoint, point_key};
use crate::math::{Real, Vec2, rotate_cs};
use crate::shape::{Geometry, Shape, trimer_lobe_centres};
use crate::world::{BodyId, Wall};

/// Up to three circles in world coordinates, with their feature ids.
#[derive(Clone, Copy, Debug)]
struct Circles {
    centre: [Vec2; 3],
    radius: Real,
    count: usize,
}

fn circles_of(shape: &Shape, pos: Vec2, angle: Real) -> Option<Circles> {
    match *shape.geometry() {
        Geometry::Disk { radius } => Some(Circles {
            centre: [pos, pos, pos],
            radius,
            count: 1,
        }),
        Geometry::Trimer {
            lobe_radius,
            lobe_offset,
        } => {
            let (s, c) = angle.sin_cos();
            let l = trimer_lobe_centres(lobe_offset);
            Some(Circles {
                centre: [
                    pos + rotate_cs(l[0], c, s),
                    pos + rotate_cs(l[1], c, s),
                    pos + rotate_cs(l[2], c, s),
                ],
                radius: lobe_radius,
                count: 3,
            })
        }
        _ => None,
    }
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
    let d = cb - ca;
    let reach = ra + rb + alert;
    let l2 = d.norm_squared();
    if l2 >= reach * reach {
        return;
    }
    let l = l2.sqrt();
    // Coincident centres: any normal is as good; +x keeps the result deterministic.
    let normal = if l > 0.0 { d / l } else { Vec2::new(1.0, 0.0) };
    let gap = l - ra - rb;
    out.push(ContactPoint {
        a,
        b,
        key: point_key(a, b, fa, fb),
        normal,
        point: ca + normal * (ra + 0.5 * gap),
        gap,
    });
}

/// All contact points between particle `a` (shape `sa` at `pa`, angle `aa`) and
/// particle `b`, `a < b`, with `gap < alert`.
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
    if let (Some(ca), Some(cb)) = (circles_of(sa, pa, aa), circles_of(sb, pb, ab)) {
        for i in 0..ca.count {
            for j in 0..cb.count {
                contact_circle_circle(
                    ca.centre[i],
                    ca.radius,
                    cb.centre[j],
                    cb.radius,
                    a,
                    b,
                    i as u32,
                    j as u32,
                    alert,
                    out,
                );
            }
        }
    }
}

/// All contact points between particle `a` and a wall, with `gap < alert`.
pub fn collide_wall(
    sa: &Shape,
    pa: Vec2,
    aa: Real,
    wall: &Wall,
    a: BodyId,
    alert: Real,
    out: &mut Vec<ContactPoint>,
) {
    let m = wall.side.inward_normal();
    let ax = wall.side.axis();
    // Distance of the centre from the wall line, positive inside the frame.
    let s = (pa[ax] - wall.coordinate) * m[ax];
    if s - sa.circumradius() >= alert {
        return;
    }
    let b = wall.side.id();
    let normal = -m;
    if let Some(c) = circles_of(sa, pa, aa) {
        for i in 0..c.count {
            let si = (c.centre[i][ax] - wall.coordinate) * m[ax];
            let gap = si - c.radius;
            if gap < alert {
                out.push(ContactPoint {
                    a,
                    b,
                    key: point_key(a, b, i as u32, 0),
                    normal,
                    point: c.centre[i] + normal * (c.radius + 0.5 * gap),
                    gap,
                });
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shape::Family;
    use crate::world::{Drive, Side};

    #[test]
    fn two_disks_touching_give_one_point_with_the_right_gap() {
        let s = Shape::new(Family::Disk, 0.0, 1.0).unwrap();
        let mut out = Vec::new();
        collide(
            &s,
            Vec2::zeros(),
            0.0,
            &s,
            Vec2::new(1.9, 0.0),
            0.0,
            0,
            1,
            0.01,
            &mut out,
        );
        assert_eq!(out.len(), 1);
        assert!((out[0].gap + 0.1).abs() < 1e-15);
        assert!((out[0].normal - Vec2::new(1.0, 0.0)).norm() < 1e-15);
        assert!((out[0].point - Vec2::new(0.95, 0.0)).norm() < 1e-15);
    }

    #[test]
    fn a_trimer_flat_on_the_floor_touches_with_two_lobes() {
        // Lobes at 0°, 120°, 240°: rotated by 90° two lobes (at 210° and 330°) are lowest.
        let s = Shape::new(Family::Trimer, 0.3, 1.0).unwrap();
        let Geometry::Trimer {
            lobe_radius,
            lobe_offset,
        } = *s.geometry()
        else {
            panic!()
        };
        let low = lobe_offset * 0.5 + lobe_radius;
        let wall = Wall {
            side: Side::Bottom,
            coordinate: 0.0,
            velocity: 0.0,
            drive: Drive::Fixed,
            mass: 1.0,
            reaction: 0.0,
        };
        let mut out = Vec::new();
        let pos = Vec2::new(0.0, low);
        collide_wall(
            &s,
            pos,
            std::f64::consts::FRAC_PI_2,
            &wall,
            0,
            1e-6,
            &mut out,
        );
        assert_eq!(out.len(), 2);
        for p in &out {
            assert!(p.gap.abs() < 1e-12);
            assert_eq!(p.normal, Vec2::new(0.0, -1.0));
        }
    }
}
