//! Pair routines whose first body is a capsule (B: a core segment swept by a disk of
//! radius r) against a capsule or a convex polygon.
//!
//! | routine | method | points |
//! |---|---|---|
//! | `contact_capsule_capsule` | segment–segment distance (SAT on the two normals when the cores cross) | one, or two flank–flank |
//! | `contact_capsule_polygon` | SAT on the polygon's normals and the core's normal, exact distance when the cores are apart | one, or two flank–face |
//!
//! The one point's gap is the signed distance between the cores minus the radii. A
//! side-to-side contact takes as reference face the first capsule's flank facing the
//! other body, or the polygon's face; the incident flank is clipped to it. At an
//! unclipped capsule end that bulges towards the face, the end cap's support point is
//! used instead of the flank's end, so the gap there is the exact distance and equals
//! the one-point gap at the switch.

use super::{
    Capsule, ClipEnd, ContactPoint, Ctx, Poly, SIN_LEAVE, clip, closest_on_segment, push_two,
};
use crate::math::{Real, Vec2, cross, perp};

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

/// Capsule–capsule: the exact segment–segment distance minus the radii (one point),
/// or two flank points when the flanks are side by side (reference: the first body's
/// flank facing the second).
pub(super) fn contact_capsule_capsule(
    ca: &Capsule,
    cb: &Capsule,
    ctx: &Ctx,
    out: &mut Vec<ContactPoint>,
) {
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
pub(super) fn contact_capsule_polygon(
    cap: &Capsule,
    poly: &Poly,
    ctx: &Ctx,
    out: &mut Vec<ContactPoint>,
) {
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

#[cfg(test)]
mod tests {
    use super::super::tests::{close, pair, shape};
    use crate::contact::point_key;
    use crate::math::{PI, Vec2};
    use crate::shape::Family;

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
}
