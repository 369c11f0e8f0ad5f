//! Polygon–polygon (C, D): SAT over both polygons' face normals, then
//! reference-face / incident-edge clipping.
//!
//! The face of largest separation is the reference, the other polygon's most
//! anti-parallel edge the incident edge. When the polygons overlap, the SAT separation
//! is the exact penetration depth. When they are apart the SAT axis only bounds the
//! distance, so the closest vertex–edge pair is searched among the features within
//! `alert` of the separating line. Whenever the contact is side-to-side the reference
//! face is on the body with the lower id (the routine's first), so that the keys do not
//! change when the relative angle jitters through exactly parallel (which face has the
//! larger SAT separation flips with the sign of that angle).

use super::{ContactPoint, Ctx, Poly, SIN_LEAVE, clip, closest_on_segment, push_two};
use crate::math::{Real, Vec2, cross, perp};

/// Largest separation of `q` from the faces of `p`: `(separation, face)`; stops early
/// once it reaches `alert`.
#[inline(always)]
fn max_separation(p: &Poly, q: &Poly, alert: Real) -> (Real, usize) {
    // `q`'s vertices by coordinate, the unused slots holding its first vertex again (a
    // repeated vertex leaves the minimum as it is): six independent dot products per
    // face, each `n.x x + n.y y` as `Vec2::dot` computes it.
    let (mut xs, mut ys) = ([q.v[0].x; 6], [q.v[0].y; 6]);
    for j in 0..q.n {
        xs[j] = q.v[j].x;
        ys[j] = q.v[j].y;
    }
    let mut best = Real::NEG_INFINITY;
    let mut f = 0;
    for i in 0..p.n {
        let n = p.nrm[i];
        let v0 = n.dot(&p.v[i]);
        // A compare rather than `f64::min`, whose NaN handling costs as much as the
        // dot product; the same value (`m` is never NaN, and a NaN `x` is skipped).
        let mut m = Real::INFINITY;
        for j in 0..6 {
            let x = n.x * xs[j] + n.y * ys[j];
            if x < m {
                m = x;
            }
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
pub(super) fn contact_polygon_polygon(
    pa: &Poly,
    pb: &Poly,
    ctx: &Ctx,
    out: &mut Vec<ContactPoint>,
) {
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

#[cfg(test)]
mod tests {
    use super::super::tests::{close, pair, shape};
    use crate::math::{PI, Vec2};
    use crate::shape::{ETA0, Family};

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
}
