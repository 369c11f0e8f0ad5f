//! The circles of disks and trimers, cached per body for MD's force pass, and their
//! keyed contact point: the narrow phase's own routines (`trimer_lobes_at`,
//! `circle_circle_geometry`; walls use `contact_circle_wall` directly) at alert 0, so MD
//! finds the same points, features and bits as `contact::narrow`.

use crate::contact::{ContactPoint, narrow, point_key};
use crate::math::{Real, Vec2};
use crate::shape::{Geometry, Shape};
use crate::world::BodyId;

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
            Circles {
                centre: narrow::trimer_lobes_at(lobe_offset, pos, c, s),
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
