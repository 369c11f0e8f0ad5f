//! Contact detection checked against an independent oracle.
//!
//! The oracle never looks at the narrow phase's code: every shape is split into convex
//! pieces (a core point set swept by a disk: a disk, each trimer lobe, a capsule, a
//! polygon), and the signed distance of two convex pieces is
//! `max over unit u of (−h_A(u) − h_B(−u))` with `h` the support function — the
//! Euclidean distance when they are apart, minus the penetration depth when they
//! overlap (duality of the separating-hyperplane theorem). The maximum is found by
//! dense sampling of u, the pieces' face normals, then golden-section refinement.

use grains::contact::narrow::{self, SIDE_TO_SIDE_ENTER_DEG, SIDE_TO_SIDE_LEAVE_DEG};
use grains::contact::{ContactKind, ContactPoint, ContactSet, Detector, pair_of_key, point_key};
use grains::math::{PI, Real, Vec2, cross, perp, rotate};
use grains::packing::Packing;
use grains::shape::{ETA0, Family, Geometry, Shape};
use grains::world::{Side, Wall, World, is_wall};
use proptest::prelude::*;
use std::collections::BTreeSet;

/// A convex piece: the convex hull of `core` swept by a disk of radius `r`.
#[derive(Clone, Debug)]
struct Piece {
    core: Vec<Vec2>,
    r: Real,
}

fn pieces(s: &Shape, pos: Vec2, ang: Real) -> Vec<Piece> {
    match *s.geometry() {
        Geometry::Disk { radius } => vec![Piece {
            core: vec![pos],
            r: radius,
        }],
        Geometry::Trimer {
            lobe_radius,
            lobe_offset,
        } => (0..3)
            .map(|k| {
                let phi = ang + 2.0 * PI * k as Real / 3.0;
                Piece {
                    core: vec![pos + Vec2::new(phi.cos(), phi.sin()) * lobe_offset],
                    r: lobe_radius,
                }
            })
            .collect(),
        Geometry::RoundedRectangle {
            half_length,
            cap_radius,
        } => {
            let u = Vec2::new(ang.cos(), ang.sin());
            let core = if half_length > 0.0 {
                vec![pos - u * half_length, pos + u * half_length]
            } else {
                vec![pos]
            };
            vec![Piece {
                core,
                r: cap_radius,
            }]
        }
        Geometry::Rounded(_) => unreachable!("not of the η-set"),
        Geometry::Polygon(p) => vec![Piece {
            core: p.vertices().iter().map(|v| pos + rotate(*v, ang)).collect(),
            r: 0.0,
        }],
    }
}

fn support(p: &Piece, u: Vec2) -> Real {
    p.core.iter().map(|c| c.dot(&u)).fold(Real::MIN, Real::max) + p.r
}

fn face_normals(p: &Piece) -> Vec<Vec2> {
    let n = p.core.len();
    let mut out = Vec::new();
    if n >= 2 {
        for i in 0..n {
            let e = p.core[(i + 1) % n] - p.core[i];
            if e.norm() > 0.0 {
                let m = perp(e).normalize();
                out.push(m);
                out.push(-m);
            }
        }
    }
    out
}

/// Signed distance between two convex pieces (oracle).
fn signed_distance(a: &Piece, b: &Piece) -> Real {
    let f = |t: Real| {
        let u = Vec2::new(t.cos(), t.sin());
        -support(a, u) - support(b, -u)
    };
    const SAMPLES: usize = 1440;
    let step = 2.0 * PI / SAMPLES as Real;
    let mut cands: Vec<(Real, Real)> = (0..SAMPLES)
        .map(|k| {
            let t = k as Real * step;
            (f(t), t)
        })
        .collect();
    for m in face_normals(a).into_iter().chain(face_normals(b)) {
        let t = m.y.atan2(m.x);
        cands.push((f(t), t));
    }
    cands.sort_by(|x, y| y.0.total_cmp(&x.0));
    let mut best = cands[0].0;
    for &(_, t0) in cands.iter().take(4) {
        let (mut lo, mut hi) = (t0 - step, t0 + step);
        let g = 0.5 * (5f64.sqrt() - 1.0);
        let (mut x1, mut x2) = (hi - g * (hi - lo), lo + g * (hi - lo));
        let (mut f1, mut f2) = (f(x1), f(x2));
        for _ in 0..80 {
            if f1 > f2 {
                hi = x2;
                x2 = x1;
                f2 = f1;
                x1 = hi - g * (hi - lo);
                f1 = f(x1);
            } else {
                lo = x1;
                x1 = x2;
                f1 = f2;
                x2 = lo + g * (hi - lo);
                f2 = f(x2);
            }
        }
        best = best.max(f1).max(f2);
    }
    best
}

fn segment_distance(x: Vec2, a: Vec2, b: Vec2) -> Real {
    let e = b - a;
    let t = if e.norm_squared() > 0.0 {
        ((x - a).dot(&e) / e.norm_squared()).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (x - a - e * t).norm()
}

/// Signed distance of a point to a piece's boundary (negative inside).
fn sdf(p: &Piece, x: Vec2) -> Real {
    let c = &p.core;
    let d = match c.len() {
        1 => (x - c[0]).norm(),
        2 => segment_distance(x, c[0], c[1]),
        n => {
            let inside = (0..n).all(|i| cross(c[(i + 1) % n] - c[i], x - c[i]) >= 0.0);
            if inside {
                (0..n)
                    .map(|i| {
                        let e = c[(i + 1) % n] - c[i];
                        Vec2::new(e.y, -e.x).normalize().dot(&(x - c[i]))
                    })
                    .fold(Real::MIN, Real::max)
            } else {
                (0..n)
                    .map(|i| segment_distance(x, c[i], c[(i + 1) % n]))
                    .fold(Real::MAX, Real::min)
            }
        }
    };
    d - p.r
}

fn wall_distance(x: Vec2, w: &Wall) -> Real {
    let ax = w.side.axis();
    (x[ax] - w.coordinate) * w.side.inward_normal()[ax]
}

fn piece_wall_distance(p: &Piece, w: &Wall) -> Real {
    p.core
        .iter()
        .map(|c| wall_distance(*c, w))
        .fold(Real::MAX, Real::min)
        - p.r
}

/// The η values exercised per family (η0 and the ends of the ranges included).
fn etas(f: Family) -> &'static [Real] {
    match f {
        Family::Disk => &[0.0],
        Family::Trimer => &[0.05, 0.3, 0.5],
        Family::RoundedRectangle => &[0.0, 0.3, 0.5, 0.9],
        Family::TruncatedTriangle => &[ETA0, 0.3, 0.5],
        Family::ElongatedHexagon => &[ETA0, 0.5, 0.9],
        Family::Polygon => unreachable!("not of the η-set"),
    }
}

fn shape_of(fi: usize, ei: usize, r: Real) -> Shape {
    let f = Family::ALL[fi % 5];
    let e = etas(f);
    Shape::new(f, e[ei % e.len()], r).unwrap()
}

fn world_of(bodies: &[(Shape, Vec2, Real)], width: Real, height: Real) -> World {
    let p = Packing {
        shapes: bodies.iter().map(|b| b.0.clone()).collect(),
        centres: bodies.iter().map(|b| b.1).collect(),
        angles: bodies.iter().map(|b| b.2).collect(),
        width,
        height,
    };
    grains::sim::world_of(&p, 1.0, 1)
}

fn feature_a(p: &ContactPoint) -> usize {
    ((p.key >> 6) & 63) as usize
}
fn feature_b(p: &ContactPoint) -> usize {
    (p.key & 63) as usize
}

/// The piece of a body a point's feature designates (the lobe for a trimer).
fn piece_of<'p>(s: &Shape, ps: &'p [Piece], feature: usize) -> &'p Piece {
    if s.family() == Family::Trimer {
        &ps[feature]
    } else {
        &ps[0]
    }
}

const ALERT: Real = 0.05;
/// Pairs whose oracle distance lies this close to 0 or to the alert are not compared
/// (the oracle's own precision is far better; this only avoids ties).
const AMBIGUOUS: Real = 1e-7;

fn body_strategy() -> impl Strategy<Value = (usize, usize, Real, Real, Real, Real)> {
    (
        0..5usize,
        0..4usize,
        0.25..0.8f64,
        0.0..3.0f64,
        0.0..3.0f64,
        0.0..(2.0 * PI),
    )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// Random mixes of every family at several η in a box with walls: the pairs the
    /// detector finds touching (gap < 0) and within the alert are exactly those the
    /// oracle finds.
    #[test]
    fn touching_pairs_match_the_oracle(
        spec in prop::collection::vec(body_strategy(), 2..14),
        only in prop::option::of(0..5usize),
    ) {
        let bodies: Vec<(Shape, Vec2, Real)> = spec
            .iter()
            .map(|&(f, e, r, x, y, a)| (shape_of(only.unwrap_or(f), e, r), Vec2::new(x, y), a))
            .collect();
        let world = world_of(&bodies, 3.0, 3.0);
        let mut set = ContactSet::default();
        Detector::new().detect(&world, ALERT, &mut set);
        let mut found_touch = BTreeSet::new();
        let mut found_alert = BTreeSet::new();
        for p in &set.points {
            prop_assert!((p.normal.norm() - 1.0).abs() < 1e-12);
            found_alert.insert((p.a, p.b));
            if p.gap < 0.0 {
                found_touch.insert((p.a, p.b));
            }
        }
        let ps: Vec<Vec<Piece>> = bodies.iter().map(|b| pieces(&b.0, b.1, b.2)).collect();
        let mut ambiguous = BTreeSet::new();
        let mut oracle_touch = BTreeSet::new();
        let mut oracle_alert = BTreeSet::new();
        let mut judge = |key: (u32, u32), d: Real| {
            if d.abs() < AMBIGUOUS || (d - ALERT).abs() < AMBIGUOUS {
                ambiguous.insert(key);
            }
            if d < 0.0 {
                oracle_touch.insert(key);
            }
            if d < ALERT {
                oracle_alert.insert(key);
            }
        };
        for i in 0..bodies.len() {
            for j in i + 1..bodies.len() {
                let far = (bodies[i].1 - bodies[j].1).norm()
                    > bodies[i].0.circumradius() + bodies[j].0.circumradius() + ALERT + 1e-6;
                if far {
                    continue;
                }
                let d = ps[i]
                    .iter()
                    .flat_map(|x| ps[j].iter().map(move |y| signed_distance(x, y)))
                    .fold(Real::MAX, Real::min);
                judge((i as u32, j as u32), d);
            }
            for w in &world.walls {
                let d = ps[i]
                    .iter()
                    .map(|x| piece_wall_distance(x, w))
                    .fold(Real::MAX, Real::min);
                judge((i as u32, w.side.id()), d);
            }
        }
        let strip = |s: &BTreeSet<(u32, u32)>| -> BTreeSet<(u32, u32)> {
            s.difference(&ambiguous).copied().collect()
        };
        prop_assert_eq!(strip(&found_touch), strip(&oracle_touch));
        prop_assert_eq!(strip(&found_alert), strip(&oracle_alert));
        // Kinds: trimers simple/double/triple, the others point/side-to-side.
        for pair in set.pairs(&world) {
            let trimer = [pair.a, pair.b].iter().any(|&id| {
                !is_wall(id) && world.bodies.shape[id as usize].family() == Family::Trimer
            });
            prop_assert_eq!(pair.kind, ContactKind::classify(pair.count, trimer));
            let most = if trimer { 9 } else { 2 };
            prop_assert!(pair.count <= most);
        }
    }

    /// Every pair of families at a random relative placement near contact: one-point
    /// gaps equal the oracle's signed distance (to 1e-9 R) whether apart or
    /// overlapping; surface points lie on the two boundaries; normals are unit and
    /// exactly antisymmetric under swapping the pair; two-point contacts share a normal
    /// and, for shapes apart, never report less than the true distance.
    #[test]
    fn gaps_and_normals_match_the_oracle(
        fa in 0..5usize, ea in 0..4usize, ra in 0.3..0.9f64, aa in 0.0..(2.0 * PI),
        fb in 0..5usize, eb in 0..4usize, rb in 0.3..0.9f64, ab in 0.0..(2.0 * PI),
        dir in 0.0..(2.0 * PI), reach in 0.6..1.05f64,
    ) {
        let sa = shape_of(fa, ea, ra);
        let sb = shape_of(fb, eb, rb);
        let pa = Vec2::new(0.1, -0.2);
        let pb = pa + Vec2::new(dir.cos(), dir.sin()) * (reach * (ra + rb) + ALERT);
        let mut out = Vec::new();
        narrow::collide(&sa, pa, aa, &sb, pb, ab, 0, 1, ALERT, &mut out);
        let mut swapped = Vec::new();
        narrow::collide(&sb, pb, ab, &sa, pa, aa, 1, 0, ALERT, &mut swapped);
        prop_assert_eq!(out.len(), swapped.len());
        out.sort_by_key(|p| (feature_a(p), feature_b(p)));
        swapped.sort_by_key(|p| (feature_b(p), feature_a(p)));
        for (p, q) in out.iter().zip(&swapped) {
            prop_assert_eq!(p.normal, -q.normal);
            prop_assert_eq!(p.gap, q.gap);
            prop_assert_eq!((feature_a(p), feature_b(p)), (feature_b(q), feature_a(q)));
        }
        let (qa, qb) = (pieces(&sa, pa, aa), pieces(&sb, pb, ab));
        let rmin = ra.min(rb);
        let trimer = sa.family() == Family::Trimer || sb.family() == Family::Trimer;
        for p in &out {
            prop_assert!((p.normal.norm() - 1.0).abs() < 1e-12);
            prop_assert!(p.gap < ALERT);
            let (x, y) = (piece_of(&sa, &qa, feature_a(p)), piece_of(&sb, &qb, feature_b(p)));
            let d = signed_distance(x, y);
            if out.len() == 1 || trimer {
                prop_assert!((p.gap - d).abs() < 1e-9 * rmin, "gap {} oracle {}", p.gap, d);
            } else if d > 0.0 {
                // Apart: a distance along the shared normal between two boundary
                // points is never below the Euclidean distance.
                prop_assert!(p.gap >= d - 1e-9 * rmin, "gap {} oracle {}", p.gap, d);
            } else {
                // Overlapping: the depth along the reference normal may exceed the
                // least penetration (taken along the other face's normal, within 1.5°
                // of it) by at most the faces' length times the angle.
                let slack = 2.0 * (ra + rb) * SIDE_TO_SIDE_LEAVE_DEG.to_radians().sin();
                prop_assert!(p.gap >= d - slack, "gap {} oracle {}", p.gap, d);
            }
            if p.gap > -0.1 * rmin {
                let sa_pt = p.point - p.normal * (0.5 * p.gap);
                let sb_pt = p.point + p.normal * (0.5 * p.gap);
                prop_assert!(sdf(x, sa_pt).abs() < 1e-9, "{} {:?}", sdf(x, sa_pt), p);
                prop_assert!(sdf(y, sb_pt).abs() < 1e-9, "{} {:?}", sdf(y, sb_pt), p);
            }
        }
        if !trimer && out.len() == 2 {
            prop_assert_eq!(out[0].normal, out[1].normal);
        }
        // Every pair the oracle finds within the alert is reported, and conversely.
        let d = qa
            .iter()
            .flat_map(|x| qb.iter().map(move |y| signed_distance(x, y)))
            .fold(Real::MAX, Real::min);
        if (d - ALERT).abs() > AMBIGUOUS {
            prop_assert_eq!(!out.is_empty(), d < ALERT);
        }
    }

    /// Flat faces placed side by side within 0.9° of parallel (capsule flanks, polygon
    /// edges): two points sharing the reference face's normal, whose gaps are the
    /// distances of the incident face's clipped ends to the reference face's line
    /// (computed here independently).
    #[test]
    fn side_to_side_contacts_report_the_two_clipped_ends(
        fa in 2..5usize, ea in 0..4usize, ra in 0.3..0.9f64, aa in 0.0..(2.0 * PI),
        fb in 2..5usize, eb in 0..4usize, rb in 0.3..0.9f64,
        face_a in 0..6usize, face_b in 0..6usize,
        delta_deg in -0.9..0.9f64, shift in 0.0..1.0f64, gap in -0.01..0.02f64,
    ) {
        // A is the reference: the polygon if there is one (B–polygon), else body 0.
        let (fa, fb) = if fa >= fb { (fa, fb) } else { (fb, fa) };
        let sa = shape_of(fa, ea, ra);
        let sb = shape_of(fb, eb, rb);
        let fa_ = flat_faces(&sa);
        let fb_ = flat_faces(&sb);
        prop_assume!(!fa_.is_empty() && !fb_.is_empty());
        // Faces in the body frame: (start, end, outward normal), counter-clockwise.
        let (a0, a1, na) = fa_[face_a % fa_.len()];
        let (b0, b1, nb) = fb_[face_b % fb_.len()];
        // Place A at the origin, B so that its face is anti-parallel to A's, tilted by
        // delta, shifted along the face and at the given gap from A's face line.
        let pa = Vec2::zeros();
        let (ra0, ra1, n) = (rotate(a0, aa), rotate(a1, aa), rotate(na, aa));
        let ang_b = (-n).y.atan2((-n).x) - nb.y.atan2(nb.x) + delta_deg.to_radians();
        let (wb0, wb1) = (rotate(b0, ang_b), rotate(b1, ang_b));
        let t = perp(n);
        let (la, lb) = ((ra1 - ra0).norm(), (wb1 - wb0).norm());
        // Slide B's face along t so that the projections overlap by at least 20 %.
        let lo = t.dot(&ra0) - 0.8 * lb.min(la);
        let hi = t.dot(&ra1) - 0.2 * lb.min(la);
        let start = lo + shift * (hi - lo);
        let offset_t = start - t.dot(&wb0).min(t.dot(&wb1));
        // Lowest point of B's face above A's line at `gap`.
        let low = n.dot(&wb0).min(n.dot(&wb1)) - n.dot(&ra0);
        let pb = t * offset_t + n * (gap - low);
        let mut out = Vec::new();
        narrow::collide(&sa, pa, aa, &sb, pb, ang_b, 0, 1, ALERT, &mut out);
        prop_assert_eq!(out.len(), 2, "{:?}", out);
        prop_assert_eq!(out[0].normal, out[1].normal);
        prop_assert!((out[0].normal - n).norm() < 1e-12);
        // Expected: B's face (in the world) clipped to [t·ra0, t·ra1].
        let (i0, i1) = (pb + wb0, pb + wb1);
        let (lo, hi) = (t.dot(&ra0), t.dot(&ra1));
        let mut expect = Vec::new();
        for (x, other) in [(i0, i1), (i1, i0)] {
            let px = t.dot(&x);
            let po = t.dot(&other);
            let clipped = if px < lo || px > hi {
                let target = if px < lo { lo } else { hi };
                x + (other - x) * ((target - px) / (po - px))
            } else {
                // An unclipped capsule end whose cap bulges towards A: its cap's lowest
                // point.
                if let Some(rcap) = cap_radius(&sb) {
                    let toward = n.dot(&x) < n.dot(&other);
                    if toward { x - perp_toward(x, other, n) * rcap - n * rcap } else { x }
                } else {
                    x
                }
            };
            expect.push(n.dot(&(clipped - ra0)));
        }
        expect.sort_by(|a, b| a.total_cmp(b));
        let mut got: Vec<Real> = out.iter().map(|p| p.gap).collect();
        got.sort_by(|a, b| a.total_cmp(b));
        for (g, e) in got.iter().zip(&expect) {
            prop_assert!((g - e).abs() < 1e-12, "got {:?} expected {:?}", got, expect);
        }
        // Beyond the leaving angle the same faces give one exact point.
        let tilt = 2.5f64.to_radians() * delta_deg.signum().max(0.0).mul_add(2.0, -1.0);
        let mut out = Vec::new();
        narrow::collide(&sa, pa, aa, &sb, pb + n * 0.02, ang_b + tilt, 0, 1, ALERT, &mut out);
        prop_assert!(out.len() <= 1);
    }
}

/// For a capsule, its cap radius; `None` for a polygon.
fn cap_radius(s: &Shape) -> Option<Real> {
    match *s.geometry() {
        Geometry::RoundedRectangle { cap_radius, .. } => Some(cap_radius),
        _ => None,
    }
}

/// The capsule flank point `x` was built as core end + r·m (m facing A); this returns
/// that m, so that `x − m r` is the core end again.
fn perp_toward(x: Vec2, other: Vec2, n: Vec2) -> Vec2 {
    let m = perp((other - x).normalize());
    if m.dot(&n) < 0.0 { m } else { -m }
}

/// The flat faces of a shape in its body frame, (start, end, outward normal) with the
/// end counter-clockwise after the start: polygon edges, capsule flanks.
fn flat_faces(s: &Shape) -> Vec<(Vec2, Vec2, Vec2)> {
    match *s.geometry() {
        Geometry::Polygon(p) => {
            let v = p.vertices();
            (0..v.len())
                .map(|i| {
                    let (a, b) = (v[i], v[(i + 1) % v.len()]);
                    let e = b - a;
                    (a, b, Vec2::new(e.y, -e.x).normalize())
                })
                .collect()
        }
        Geometry::RoundedRectangle {
            half_length: h,
            cap_radius: r,
        } if h > 0.0 => vec![
            (Vec2::new(h, r), Vec2::new(-h, r), Vec2::new(0.0, 1.0)),
            (Vec2::new(-h, -r), Vec2::new(h, -r), Vec2::new(0.0, -1.0)),
        ],
        _ => vec![],
    }
}

/// Point counts of pair (0, 1) while B's angle follows `angles` (degrees relative to
/// exactly parallel), with the contact set persisting from step to step; also the keys.
fn sweep(shape: &Shape, a_angle: Real, angles: &[Real]) -> Vec<(usize, Vec<u64>)> {
    // A at the origin with a flat face on top (polygon edge or capsule flank at y = s,
    // at angle `a_angle`); B above it upside down, rotating about the midpoint of its
    // lower face.
    let s = shape.inradius();
    let gap = 0.002;
    let body = (shape.clone(), Vec2::zeros(), a_angle);
    let mut world = world_of(&[body.clone(), body], 1.0, 1.0);
    // The frame far away, so that the walls do not interfere.
    for w in world.walls.iter_mut() {
        w.coordinate = match w.side {
            Side::Bottom | Side::Left => -1e3,
            Side::Top | Side::Right => 1e3,
        };
    }
    let mut det = Detector::new();
    let mut set = ContactSet::default();
    let pivot = Vec2::new(0.07 * s, s + gap);
    let mut res = Vec::new();
    for &deg in angles {
        let phi = deg.to_radians();
        world.bodies.angle[1] = a_angle + PI + phi;
        world.bodies.position[1] = pivot + rotate(Vec2::new(0.0, s), phi);
        det.detect(&world, 0.1, &mut set);
        let keys: Vec<u64> = set
            .points
            .iter()
            .filter(|p| pair_of_key(p.key) == pair_of_key(point_key(0, 1, 0, 0)))
            .map(|p| p.key)
            .collect();
        res.push((keys.len(), keys));
    }
    res
}

fn transitions(r: &[(usize, Vec<u64>)]) -> Vec<usize> {
    (1..r.len()).filter(|&i| r[i].0 != r[i - 1].0).collect()
}

/// Shapes with the angle that puts a face tangent to the inscribed circle on top.
fn sweep_shapes() -> Vec<(Shape, Real)> {
    vec![
        (
            Shape::new(Family::ElongatedHexagon, ETA0, 0.5).unwrap(),
            0.0,
        ),
        (Shape::new(Family::TruncatedTriangle, 0.3, 0.5).unwrap(), PI),
        (Shape::new(Family::RoundedRectangle, 0.4, 0.5).unwrap(), 0.0),
    ]
}

/// Rounding of the measured angle at a threshold (degrees).
const EPS_DEG: Real = 1e-9;

#[test]
fn sweeping_through_parallel_switches_once_each_way_at_the_documented_angles() {
    let step = 0.01;
    let down: Vec<Real> = (0..=600).map(|k| 3.0 - step * k as Real).collect();
    for (shape, a_angle) in sweep_shapes() {
        let r = sweep(&shape, a_angle, &down);
        let tr = transitions(&r);
        assert_eq!(tr.len(), 2, "{:?}: transitions at {:?}", shape.family(), tr);
        // Enters side-to-side once |angle| < 1°, leaves once |angle| ≥ 1.5°.
        let (enter, leave) = (down[tr[0]], down[tr[1]]);
        assert!(
            enter <= SIDE_TO_SIDE_ENTER_DEG + EPS_DEG
                && enter > SIDE_TO_SIDE_ENTER_DEG - 1.5 * step
        );
        assert!(
            leave <= -SIDE_TO_SIDE_LEAVE_DEG + EPS_DEG
                && leave > -SIDE_TO_SIDE_LEAVE_DEG - 1.5 * step
        );
        assert_eq!(r[tr[0]].0, 2);
        // The two points keep their keys through exactly parallel.
        for k in tr[0]..tr[1] {
            assert_eq!(
                r[k].1,
                r[tr[0]].1,
                "{:?}: keys changed at {}°",
                shape.family(),
                down[k]
            );
        }
        // And back up.
        let up: Vec<Real> = down.iter().rev().copied().collect();
        let r = sweep(&shape, a_angle, &up);
        let tr = transitions(&r);
        assert_eq!(tr.len(), 2);
        assert!(
            up[tr[0]] >= -SIDE_TO_SIDE_ENTER_DEG - EPS_DEG
                && up[tr[0]] < -SIDE_TO_SIDE_ENTER_DEG + 1.5 * step
        );
        assert!(
            up[tr[1]] >= SIDE_TO_SIDE_LEAVE_DEG - EPS_DEG
                && up[tr[1]] < SIDE_TO_SIDE_LEAVE_DEG + 1.5 * step
        );
    }
}

#[test]
fn jitter_around_either_threshold_does_not_flicker() {
    // Deterministic pseudo-random jitter of ±0.2° around each threshold.
    let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut jitter = || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x >> 11) as Real / (1u64 << 53) as Real * 0.4 - 0.2
    };
    for (shape, a_angle) in sweep_shapes() {
        for (centre, from) in [(SIDE_TO_SIDE_ENTER_DEG, 3.0), (SIDE_TO_SIDE_LEAVE_DEG, 0.0)] {
            let mut angles = vec![from];
            angles.extend((0..300).map(|_| centre + jitter()));
            let r = sweep(&shape, a_angle, &angles);
            let tr = transitions(&r);
            assert!(
                tr.len() <= 1,
                "{:?} around {centre}°: {} switches",
                shape.family(),
                tr.len()
            );
        }
    }
}

#[test]
fn a_hexagon_rocking_on_the_floor_switches_once() {
    let h = Shape::new(Family::ElongatedHexagon, 0.3, 0.5).unwrap();
    let s = h.inradius();
    let mut world = world_of(&[(h.clone(), Vec2::new(5.0, s), 0.0)], 10.0, 10.0);
    let mut det = Detector::new();
    let mut set = ContactSet::default();
    let mut counts = Vec::new();
    let angles: Vec<Real> = (0..=400).map(|k| 2.0 - 0.01 * k as Real).collect();
    for &deg in &angles {
        let phi: Real = deg.to_radians();
        // Rest on the lowest vertex of the bottom edge at gap 0.
        world.bodies.angle[0] = phi;
        let v = match h.geometry() {
            Geometry::Polygon(p) => p.vertices().to_vec(),
            _ => unreachable!(),
        };
        let low = v
            .iter()
            .map(|v| rotate(*v, phi).y)
            .fold(Real::MAX, Real::min);
        world.bodies.position[0] = Vec2::new(5.0, -low);
        det.detect(&world, 0.1, &mut set);
        counts.push(
            set.points
                .iter()
                .filter(|p| p.b == Side::Bottom.id())
                .count(),
        );
    }
    let tr: Vec<usize> = (1..counts.len())
        .filter(|&i| counts[i] != counts[i - 1])
        .collect();
    assert_eq!(tr.len(), 2, "{tr:?}");
    assert!(angles[tr[0]] < 1.0 && angles[tr[0]] > 0.98);
    assert!(angles[tr[1]] <= -1.5 && angles[tr[1]] > -1.52);
}

#[test]
fn pair_kinds_are_classified_for_every_family() {
    // A trimer resting on a hexagon's top face with two lobes: double.
    let t = Shape::new(Family::Trimer, 0.3, 0.5).unwrap();
    let h = Shape::new(Family::ElongatedHexagon, 0.3, 1.0).unwrap();
    let Geometry::Trimer {
        lobe_radius,
        lobe_offset,
    } = *t.geometry()
    else {
        unreachable!()
    };
    let y = h.inradius() + lobe_radius + 0.5 * lobe_offset - 1e-3;
    let world = world_of(
        &[
            (h, Vec2::new(3.0, 3.0), 0.0),
            (t, Vec2::new(3.0, 3.0 + y), 0.5 * PI),
            // two rounded rectangles side by side, flank on flank: side-to-side
            (
                Shape::new(Family::RoundedRectangle, 0.5, 0.5).unwrap(),
                Vec2::new(7.0, 3.0),
                0.0,
            ),
            (
                Shape::new(Family::RoundedRectangle, 0.5, 0.5).unwrap(),
                Vec2::new(7.1, 3.499),
                0.0,
            ),
            // a disk on the hexagon's right tip: point
            (
                Shape::new(Family::Disk, 0.0, 0.3).unwrap(),
                Vec2::new(4.299, 3.0),
                0.0,
            ),
        ],
        10.0,
        10.0,
    );
    let mut set = ContactSet::default();
    Detector::new().detect(&world, 0.01, &mut set);
    let kinds: Vec<(u32, u32, ContactKind)> = set
        .pairs(&world)
        .iter()
        .map(|p| (p.a, p.b, p.kind))
        .collect();
    assert_eq!(
        kinds,
        vec![
            (0, 1, ContactKind::Double),
            (0, 4, ContactKind::Point),
            (2, 3, ContactKind::SideToSide),
        ]
    );
    // A trimer touching at three places is triple (the set is built by hand: the
    // classification reads the families only).
    let mk = |f| ContactPoint {
        a: 0,
        b: 1,
        key: point_key(0, 1, f, f),
        normal: Vec2::x(),
        point: Vec2::zeros(),
        gap: 0.0,
    };
    let set = ContactSet {
        points: vec![mk(0), mk(1), mk(2)],
        state: vec![Default::default(); 3],
    };
    assert_eq!(set.pairs(&world)[0].kind, ContactKind::Triple);
}

#[test]
fn detection_is_deterministic_and_reuses_state() {
    let bodies: Vec<(Shape, Vec2, Real)> = (0..60)
        .map(|k| {
            let f = Family::ALL[k % 5];
            let s = Shape::new(f, f.default_eta(), 0.35 + 0.01 * (k % 7) as Real).unwrap();
            let p = Vec2::new(0.4 + 0.62 * (k % 8) as Real, 0.4 + 0.62 * (k / 8) as Real);
            (s, p, 0.7 * k as Real)
        })
        .collect();
    let world = world_of(&bodies, 5.3, 5.3);
    let mut d1 = Detector::new();
    let mut s1 = ContactSet::default();
    d1.detect(&world, ALERT, &mut s1);
    let mut s2 = ContactSet::default();
    Detector::new().detect(&world, ALERT, &mut s2);
    assert_eq!(s1, s2);
    assert!(s1.len() > 20, "{}", s1.len());
    d1.detect(&world, ALERT, &mut s1);
    assert!(s1.state.iter().all(|s| s.age == 1));
}

/// The degenerate ends of the η ranges touch at one point per pair, as the disks they
/// are: a trimer at η = 0 (three coincident lobes) and a rounded-cap rectangle at η = 0
/// (a capsule of zero length), against each other and against a disk.
#[test]
fn degenerate_shapes_at_eta_zero_touch_at_one_point() {
    let shapes = [
        Shape::new(Family::Trimer, 0.0, 0.5).unwrap(),
        Shape::new(Family::RoundedRectangle, 0.0, 0.5).unwrap(),
        Shape::new(Family::Disk, 0.0, 0.5).unwrap(),
    ];
    for a in &shapes {
        for b in &shapes {
            for angle in [0.0, 0.3, 1.7] {
                let mut out = Vec::new();
                narrow::collide(
                    a,
                    Vec2::new(0.0, 0.0),
                    angle,
                    b,
                    Vec2::new(0.99, 0.05),
                    -angle,
                    0,
                    1,
                    0.0,
                    &mut out,
                );
                assert_eq!(
                    out.len(),
                    1,
                    "{:?} against {:?} at {angle}: {out:?}",
                    a.family(),
                    b.family()
                );
            }
        }
    }
}
