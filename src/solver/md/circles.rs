//! The keyed contact point of two circles for MD's force pass: the narrow phase's own
//! circle geometry (`circle_circle_geometry`) at alert 0, so MD finds the same points,
//! features and bits as `contact::narrow`. The circles themselves are the narrow
//! phase's (`narrow::Circles::of`, cached per body); walls use `contact_circle_wall`.

use crate::contact::{ContactPoint, narrow, point_key};
use crate::math::{Real, Vec2};
use crate::world::BodyId;

/// The contact point of two circles if they overlap: the narrow phase's circle–circle
/// geometry at alert 0 (same point, bit for bit); `RARE_COINCIDENT` takes its instance
/// with the coincident-centre case out of line (disks).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn circle_point<const RARE_COINCIDENT: bool>(
    ca: Vec2,
    ra: Real,
    cb: Vec2,
    rb: Real,
    a: BodyId,
    b: BodyId,
    fa: u32,
    fb: u32,
) -> Option<ContactPoint> {
    let (normal, point, gap) =
        narrow::circle_circle_geometry_in::<RARE_COINCIDENT>(ca, ra, cb, rb, 0.0)?;
    Some(ContactPoint {
        a,
        b,
        key: point_key(a, b, fa, fb),
        normal,
        point,
        gap,
    })
}
