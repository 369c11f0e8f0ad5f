//! Pair routines whose first body is a set of circles (a disk, a trimer's lobes): one
//! point per circle of the first body that comes within `alert` of the second.
//!
//! | routine | method |
//! |---|---|
//! | `circle_circle` | centre distance (one per pair of circles) |
//! | `contact_circle_capsule` | closest point on the core segment |
//! | `contact_circle_polygon` | face of largest separation, then its segment |
//!
//! Every point is the exact one of its circle (no side-to-side case: a circle touches
//! a convex body at one point), keyed by the circle's index. Circles against a wall
//! are in `walls`.

use super::{Capsule, ContactPoint, Ctx, Poly, closest_on_segment};
use crate::math::{Real, Vec2, perp};

/// Circle–circle (features `fa`, `fb`): one point if the surfaces are closer than
/// `alert`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn circle_circle(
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
    circle_circle_geometry_in::<false>(ca, ra, cb, rb, alert)
}

/// [`circle_circle_geometry`], the same arithmetic and bits; with `RARE_COINCIDENT` the
/// coincident-centre case is a call out of line, so the common case costs one
/// predicted branch instead of a select: for MD's disks, whose centres never meet in
/// practice (a trimer's lobe loop runs faster with the select inline).
#[inline(always)]
pub fn circle_circle_geometry_in<const RARE_COINCIDENT: bool>(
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
    let normal = if l > 0.0 {
        d / l
    } else if RARE_COINCIDENT {
        coincident_normal()
    } else {
        Vec2::new(1.0, 0.0)
    };
    let gap = l - ra - rb;
    Some((normal, ca + normal * (ra + 0.5 * gap), gap))
}

/// The normal taken for coincident centres (and a NaN distance), out of line.
#[cold]
#[inline(never)]
fn coincident_normal() -> Vec2 {
    Vec2::new(1.0, 0.0)
}

/// Circle (centre `c`, radius `r`, feature `fc`) against a capsule: one point.
#[inline]
pub(super) fn contact_circle_capsule(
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
pub(super) fn contact_circle_polygon(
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

#[cfg(test)]
mod tests {
    use super::super::tests::{close, pair, shape};
    use crate::contact::point_key;
    use crate::math::{PI, Real, Vec2};
    use crate::shape::{ETA0, Family, Geometry};

    #[test]
    fn coincident_centres_take_the_x_normal_and_a_non_finite_centre_stays_non_finite() {
        // Both instances: the select inline, and the case out of line (MD's disks).
        for geometry in [
            super::circle_circle_geometry_in::<false>,
            super::circle_circle_geometry_in::<true>,
        ] {
            let c = Vec2::new(0.3, -0.2);
            let (normal, point, gap) = geometry(c, 0.5, c, 0.4, 0.0).unwrap();
            assert_eq!(normal, Vec2::new(1.0, 0.0));
            assert_eq!(gap, -0.9);
            assert_eq!(point, c + normal * (0.5 - 0.45));
            // A NaN centre is no contact the test can rule out: its gap must stay NaN so
            // that the step's checks see it, not become the finite −(ra + rb) of
            // coincident centres.
            let nan = Vec2::new(Real::NAN, 0.0);
            let (_, _, gap) = geometry(c, 0.5, nan, 0.4, 0.0).unwrap();
            assert!(gap.is_nan());
            // Apart, the two instances agree to the bit.
            let (cb, rb) = (Vec2::new(1.0, 0.1), 0.45);
            assert_eq!(
                geometry(c, 0.5, cb, rb, 0.0),
                super::circle_circle_geometry(c, 0.5, cb, rb, 0.0)
            );
        }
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
}
