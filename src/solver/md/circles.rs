//! The circles of disks and trimers, and their contact points with each other and with
//! the walls, for MD's force pass: the narrow phase's circle geometry at alert 0, so the
//! same points, features and arithmetic as `contact::narrow` (a unit test compares
//! them). Kept together so that they can give way to the narrow phase's shared routines.

use crate::contact::{ContactPoint, narrow, point_key};
use crate::math::{Real, Vec2, rotate_cs};
use crate::shape::{Geometry, Shape, trimer_lobe_centres};
use crate::world::{BodyId, Wall};

/// Up to three circles of a body in world coordinates (a disk, a trimer's lobes);
/// `count == 0` for the other families.
#[derive(Clone, Copy, Debug)]
pub(super) struct Circles {
    pub(super) centre: [Vec2; 3],
    pub(super) radius: Real,
    pub(super) count: u8,
}

impl Circles {
    pub(super) const NONE: Circles = Circles {
        centre: [Vec2::new(0.0, 0.0); 3],
        radius: 0.0,
        count: 0,
    };
}

/// The same circles, in the same order, as the narrow phase's circle-based routines.
pub(super) fn circles_of(shape: &Shape, pos: Vec2, angle: Real) -> Circles {
    match *shape.geometry() {
        Geometry::Disk { radius } => Circles {
            centre: [pos; 3],
            radius,
            count: 1,
        },
        Geometry::Trimer {
            lobe_radius,
            lobe_offset,
        } => {
            let (s, c) = angle.sin_cos();
            let l = trimer_lobe_centres(lobe_offset);
            Circles {
                centre: l.map(|v| pos + rotate_cs(v, c, s)),
                radius: lobe_radius,
                count: 3,
            }
        }
        _ => Circles {
            centre: [pos; 3],
            radius: 0.0,
            count: 0,
        },
    }
}

/// The contact point of two circles if they overlap: the narrow phase's circle–circle
/// geometry at alert 0 (same point, bit for bit).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn circle_point(
    ca: Vec2,
    ra: Real,
    cb: Vec2,
    rb: Real,
    a: BodyId,
    b: BodyId,
    fa: u32,
    fb: u32,
) -> Option<ContactPoint> {
    let (normal, point, gap) = narrow::circle_circle_geometry(ca, ra, cb, rb, 0.0)?;
    Some(ContactPoint {
        a,
        b,
        key: point_key(a, b, fa, fb),
        normal,
        point,
        gap,
    })
}

/// The contact point of a circle (feature `k` of body `a`) with a wall if they overlap.
#[inline(always)]
pub(super) fn wall_point(
    c: Vec2,
    r: Real,
    wall: &Wall,
    a: BodyId,
    b: BodyId,
    k: u32,
) -> Option<ContactPoint> {
    let m = wall.side.inward_normal();
    let ax = wall.side.axis();
    let gap = (c[ax] - wall.coordinate) * m[ax] - r;
    (gap < 0.0).then(|| ContactPoint {
        a,
        b,
        key: point_key(a, b, k, 0),
        normal: -m,
        point: c - m * (r + 0.5 * gap),
        gap,
    })
}
