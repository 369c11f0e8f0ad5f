//! The η-set shapes against the specification (PROTOCOL.md §1), independently of the
//! code: the closed forms of ν are written out here, the geometry is rebuilt here from
//! the construction in the table, and areas and moments are recomputed by polygonising
//! that construction.

use grains::math::{PI, Real, Vec2};
use grains::shape::{ETA0, Family, Outline, Segment, Shape};

const SQRT3: Real = 1.732_050_807_568_877_2;

/// ν(η) as PROTOCOL.md §1 writes it, term by term.
fn nu_closed_form(family: Family, eta: Real) -> Real {
    let s = 1.0 - eta;
    match family {
        Family::Disk => 1.0,
        Family::Trimer => {
            let a = (1.0 - s + s * s) / (2.0 - s);
            let d = 1.0 - a;
            let tv = (s * SQRT3 / 2.0).atan2(s / 2.0 - d);
            (3.0 / PI) * (a * a * tv + a * d * tv.sin())
        }
        Family::RoundedRectangle => s * s + (4.0 / PI) * eta * s,
        Family::TruncatedTriangle => {
            (4.5 * s * (1.0 - s * s).sqrt() + (3.0 * SQRT3 / 4.0) * (2.0 * s * s - 1.0)) / PI
        }
        Family::ElongatedHexagon => (4.0 * s - 2.0 * s * s / SQRT3) / PI,
        Family::Polygon => unreachable!("not of the η-set"),
    }
}

/// The η range of each family as PROTOCOL.md states it: (low, high, high included).
fn spec_range(family: Family) -> (Real, Real, bool) {
    let eta0 = 1.0 - SQRT3 / 2.0;
    match family {
        Family::Disk => (0.0, 0.0, true),
        Family::Trimer => (0.0, 0.5, true),
        Family::RoundedRectangle => (0.0, 1.0, false),
        Family::TruncatedTriangle => (eta0, 0.5, true),
        Family::ElongatedHexagon => (eta0, 1.0, false),
        Family::Polygon => unreachable!("not of the η-set"),
    }
}

/// A grid of η over the family's whole range, both ends included (an excluded upper
/// end is approached to 1e-9). The low end of C and D is `grains::shape::ETA0`.
fn eta_grid(family: Family, steps: usize) -> Vec<Real> {
    let (lo, hi, inc) = spec_range(family);
    if lo == hi {
        return vec![lo];
    }
    let lo = if lo > 0.0 { ETA0 } else { lo };
    let mut v: Vec<Real> = (0..=steps)
        .map(|k| lo + (hi - lo) * k as Real / steps as Real)
        .collect();
    if !inc {
        *v.last_mut().unwrap() = hi - 1e-9;
        v.insert(v.len() - 1, hi - 1e-4);
    }
    v
}

#[test]
fn eta0_is_one_minus_half_root_three() {
    assert!((ETA0 - (1.0 - 3f64.sqrt() / 2.0)).abs() < 1e-16);
}

#[test]
fn nu_matches_the_closed_forms_on_the_whole_range() {
    for f in Family::ALL {
        for eta in eta_grid(f, 200) {
            let shape = Shape::new(f, eta, 1.0).unwrap();
            let want = nu_closed_form(f, eta);
            let got = shape.nu();
            assert!(
                ((got - want) / want).abs() <= 1e-12,
                "{f} η = {eta}: ν = {got}, closed form {want}"
            );
            // ν does not depend on R.
            let big = Shape::new(f, eta, 3.7).unwrap();
            assert!(
                ((big.nu() - want) / want).abs() <= 1e-12,
                "{f} η = {eta} R = 3.7"
            );
        }
    }
}

#[test]
fn nu_has_the_expected_limits() {
    // Regular hexagon at η0 for C and D: ν = 3√3 / (2π).
    let hex = 3.0 * SQRT3 / (2.0 * PI);
    for f in [Family::TruncatedTriangle, Family::ElongatedHexagon] {
        let nu = Shape::new(f, ETA0, 1.0).unwrap().nu();
        assert!((nu - hex).abs() < 1e-12, "{f}: {nu}");
    }
    // C at η = 1/2: the equilateral triangle inscribed in the unit circle, 3√3/(4π).
    let tri = Shape::new(Family::TruncatedTriangle, 0.5, 1.0)
        .unwrap()
        .nu();
    assert!((tri - 3.0 * SQRT3 / (4.0 * PI)).abs() < 1e-12, "{tri}");
    // A and B at η = 0 are the disk.
    for f in [Family::Trimer, Family::RoundedRectangle] {
        assert!((Shape::new(f, 0.0, 1.0).unwrap().nu() - 1.0).abs() < 1e-12);
    }
}

// ---------------------------------------------------------------------------------
// An independent polygonisation of the construction.

/// A boundary piece: a line to a point, or a counter-clockwise arc.
#[derive(Clone, Copy, Debug)]
enum Piece {
    Line(Vec2),
    Arc {
        centre: Vec2,
        radius: Real,
        start: Real,
        sweep: Real,
    },
}

/// Largest angle (rad) one chord subtends on an arc.
const CHORD_ANGLE: Real = 2.0 * PI / 20_000.0;

/// Polygonises a closed counter-clockwise boundary whose arcs all bulge outwards (true
/// of every η-set shape: a lobe, a cap or a full circle). Chords of an arc lie inside
/// the shape, so the polygon is the shape minus one circular segment per chord:
/// area(shape) − area(polygon) = Σ r²(δ − sin δ)/2 exactly, and the returned bound is
/// that sum. The segments lie inside the circumscribed circle of radius `rc`, so the
/// polar moment differs by at most `rc²` times that bound.
fn polygonise(start: Vec2, pieces: &[Piece]) -> (Vec<Vec2>, Real) {
    let mut v = vec![start];
    let mut missing = 0.0;
    for p in pieces {
        match *p {
            Piece::Line(to) => v.push(to),
            Piece::Arc {
                centre,
                radius,
                start,
                sweep,
            } => {
                let m = (sweep / CHORD_ANGLE).ceil().max(1.0) as usize;
                let delta = sweep / m as Real;
                missing += m as Real * radius * radius * (delta - delta.sin()) / 2.0;
                for k in 1..=m {
                    let t = start + delta * k as Real;
                    v.push(centre + radius * Vec2::new(t.cos(), t.sin()));
                }
            }
        }
    }
    // The last piece ends at the start point: drop the duplicate.
    let last = v.pop().unwrap();
    assert!(
        (last - start).norm() < 1e-9,
        "boundary not closed: {last} vs {start}"
    );
    (v, missing)
}

fn cross(a: Vec2, b: Vec2) -> Real {
    a.x * b.y - a.y * b.x
}

/// Area, centroid and polar moment about the origin of a simple polygon.
fn polygon_moments(v: &[Vec2]) -> (Real, Vec2, Real) {
    let n = v.len();
    let (mut area2, mut c, mut j) = (0.0, Vec2::zeros(), 0.0);
    for i in 0..n {
        let (a, b) = (v[i], v[(i + 1) % n]);
        let w = cross(a, b);
        area2 += w;
        c += (a + b) * w;
        j += w * (a.dot(&a) + a.dot(&b) + b.dot(&b));
    }
    let area = area2 / 2.0;
    (area, c / (6.0 * area), j / 12.0)
}

fn polar(r: Real, t: Real) -> Vec2 {
    Vec2::new(r * t.cos(), r * t.sin())
}

/// The angle of `v` in [0, 2π).
fn angle_of(v: Vec2) -> Real {
    v.y.atan2(v.x).rem_euclid(2.0 * PI)
}

/// The boundary of a family at η for circumradius `r`, built from PROTOCOL.md's table
/// (not from `Shape::outline`).
fn spec_boundary(family: Family, eta: Real, r: Real) -> (Vec2, Vec<Piece>) {
    let s = 1.0 - eta;
    match family {
        Family::Disk => (
            Vec2::new(r, 0.0),
            vec![Piece::Arc {
                centre: Vec2::zeros(),
                radius: r,
                start: 0.0,
                sweep: 2.0 * PI,
            }],
        ),
        Family::Trimer => {
            let a = (1.0 - s + s * s) / (2.0 - s);
            let d = 1.0 - a;
            // Lobe centres 120° apart; the outer intersection of lobes k and k+1 is on
            // the inscribed circle, on their bisector.
            let c: Vec<Vec2> = (0..3)
                .map(|k| polar(d, 2.0 * PI / 3.0 * k as Real))
                .collect();
            let p: Vec<Vec2> = (0..3)
                .map(|k| polar(s, PI / 3.0 + 2.0 * PI / 3.0 * k as Real))
                .collect();
            for k in 0..3 {
                // The construction is consistent: each lobe reaches the circumscribed
                // circle and passes through both of its outer intersection points.
                assert!((c[k].norm() + a - 1.0).abs() < 1e-12);
                assert!(((p[k] - c[k]).norm() - a).abs() < 1e-12, "η = {eta}");
                assert!(
                    ((p[(k + 2) % 3] - c[k]).norm() - a).abs() < 1e-12,
                    "η = {eta}"
                );
            }
            let pieces = (0..3)
                .map(|k| {
                    let from = angle_of(p[(k + 2) % 3] - c[k]);
                    let to = angle_of(p[k] - c[k]);
                    Piece::Arc {
                        centre: c[k] * r,
                        radius: a * r,
                        start: from,
                        sweep: (to - from).rem_euclid(2.0 * PI),
                    }
                })
                .collect();
            (p[2] * r, pieces)
        }
        Family::RoundedRectangle => {
            let (h, c) = (eta * r, s * r);
            (
                Vec2::new(-h, -c),
                vec![
                    Piece::Line(Vec2::new(h, -c)),
                    Piece::Arc {
                        centre: Vec2::new(h, 0.0),
                        radius: c,
                        start: -PI / 2.0,
                        sweep: PI,
                    },
                    Piece::Line(Vec2::new(-h, c)),
                    Piece::Arc {
                        centre: Vec2::new(-h, 0.0),
                        radius: c,
                        start: PI / 2.0,
                        sweep: PI,
                    },
                ],
            )
        }
        Family::TruncatedTriangle => {
            // Chords at distance s with normals at 90°, 210°, 330° (another orientation
            // than the code's on purpose): end points at the normal's angle ± acos(s).
            let beta = s.acos();
            let mut pts = Vec::new();
            for k in 0..3 {
                let alpha = PI / 2.0 + 2.0 * PI / 3.0 * k as Real;
                pts.push(polar(r, alpha - beta));
                pts.push(polar(r, alpha + beta));
            }
            let start = pts[0];
            let mut pieces: Vec<Piece> = pts[1..].iter().map(|&q| Piece::Line(q)).collect();
            pieces.push(Piece::Line(start));
            (start, pieces)
        }
        Family::Polygon => unreachable!("not of the η-set"),
        Family::ElongatedHexagon => {
            let xc = 1.0 - s / SQRT3;
            let pts = [
                Vec2::new(1.0, 0.0),
                Vec2::new(xc, s),
                Vec2::new(-xc, s),
                Vec2::new(-1.0, 0.0),
                Vec2::new(-xc, -s),
                Vec2::new(xc, -s),
            ]
            .map(|q| q * r);
            let mut pieces: Vec<Piece> = pts[1..].iter().map(|&q| Piece::Line(q)).collect();
            pieces.push(Piece::Line(pts[0]));
            (pts[0], pieces)
        }
    }
}

/// η values for the (more expensive) geometric checks: the ends and a few inside.
fn eta_samples(family: Family) -> Vec<Real> {
    eta_grid(family, 6)
}

#[test]
fn area_and_polar_moment_match_an_independent_polygonisation() {
    // For R = 1.3 (not 1, so that R-scaling is exercised too).
    let r = 1.3;
    for f in Family::ALL {
        for eta in eta_samples(f) {
            let shape = Shape::new(f, eta, r).unwrap();
            let (start, pieces) = spec_boundary(f, eta, r);
            let (poly, missing) = polygonise(start, &pieces);
            let (area, centroid, j) = polygon_moments(&poly);
            // Rounding slack: 1e-12 relative (the sums have ≤ 60 000 terms of size R²).
            let (ea, ej) = (1e-12 * shape.area(), 1e-12 * shape.polar_moment());
            // Exact bracket: polygon ≤ shape ≤ polygon + circular segments.
            assert!(
                shape.area() >= area - ea && shape.area() <= area + missing + ea,
                "{f} η = {eta}: area {} vs polygon {area} (+ at most {missing})",
                shape.area()
            );
            assert!(
                shape.polar_moment() >= j - ej && shape.polar_moment() <= j + r * r * missing + ej,
                "{f} η = {eta}: polar moment {} vs polygon {j} (+ at most {})",
                shape.polar_moment(),
                r * r * missing
            );
            // The segments are tiny: δ²/6 ≈ 1.6e-8 of an arc's sector area.
            assert!(missing <= 2e-8 * shape.area(), "{f}: {missing}");
            // The closed form of ν agrees with the construction too.
            let nu_poly = area / (PI * r * r);
            let nu = nu_closed_form(f, eta);
            assert!(nu >= nu_poly - 1e-12 && nu <= nu_poly + missing / (PI * r * r) + 1e-12);
            // The construction is centred (so the moment is about the centroid).
            assert!(
                centroid.norm() <= 1e-9 * r,
                "{f} η = {eta}: centroid {centroid}"
            );
        }
    }
}

#[test]
fn the_trimer_is_the_union_of_its_lobes() {
    for eta in eta_samples(Family::Trimer) {
        let shape = Shape::new(Family::Trimer, eta, 1.0).unwrap();
        let s = 1.0 - eta;
        let a = (1.0 - s + s * s) / (2.0 - s);
        let sum_of_disks = 3.0 * PI * a * a;
        if eta > 0.0 {
            assert!(
                shape.area() < sum_of_disks,
                "η = {eta}: area {} not below 3πa² = {sum_of_disks}",
                shape.area()
            );
        }
        // Union area by inclusion–exclusion on a fine grid with our own membership
        // test (three lobes; no triple point is needed, the count is of the union).
        let d = 1.0 - a;
        let c: Vec<Vec2> = (0..3)
            .map(|k| polar(d, 2.0 * PI / 3.0 * k as Real))
            .collect();
        let n = 1500usize;
        let h = 2.0 / n as Real;
        let mut count = 0usize;
        for iy in 0..n {
            for ix in 0..n {
                let p = Vec2::new(-1.0 + (ix as Real + 0.5) * h, -1.0 + (iy as Real + 0.5) * h);
                if c.iter().any(|ck| (p - ck).norm_squared() <= a * a) {
                    count += 1;
                }
            }
        }
        let grid_area = count as Real * h * h;
        // The cells the boundary (length P ≤ 2π) crosses number at most 4(P/h + 1), so
        // the midpoint count errs by at most 4(P h + h²).
        let bound = 4.0 * (2.0 * PI * h + h * h);
        assert!(
            (grid_area - shape.area()).abs() <= bound,
            "η = {eta}: grid {grid_area} vs {}",
            shape.area()
        );
    }
}

/// `Shape::outline` polygonised, for checks of the code's own geometry.
fn outline_pieces(o: &Outline) -> Vec<Piece> {
    o.segments
        .iter()
        .map(|s| match *s {
            Segment::Line { to } => Piece::Line(to),
            Segment::Arc {
                centre,
                radius,
                start,
                sweep,
            } => Piece::Arc {
                centre,
                radius,
                start,
                sweep,
            },
        })
        .collect()
}

/// Exact (min, max) of |p| over a boundary: lines by projection, arcs by the extremes
/// of |c + r u(θ)|, at θ = angle(c) (far) and angle(c) + π (near) when inside the arc.
fn radial_extent(start: Vec2, pieces: &[Piece]) -> (Real, Real) {
    let (mut lo, mut hi) = (Real::INFINITY, 0.0 as Real);
    let mut cur = start;
    let in_arc = |t: Real, start: Real, sweep: Real| (t - start).rem_euclid(2.0 * PI) <= sweep;
    for p in pieces {
        match *p {
            Piece::Line(to) => {
                let e = to - cur;
                let t = (-cur.dot(&e) / e.norm_squared()).clamp(0.0, 1.0);
                lo = lo.min((cur + e * t).norm());
                hi = hi.max(cur.norm()).max(to.norm());
                cur = to;
            }
            Piece::Arc {
                centre,
                radius,
                start,
                sweep,
            } => {
                let end = centre + polar(radius, start + sweep);
                let begin = centre + polar(radius, start);
                for q in [begin, end] {
                    lo = lo.min(q.norm());
                    hi = hi.max(q.norm());
                }
                let tc = if centre.norm() > 0.0 {
                    centre.y.atan2(centre.x)
                } else {
                    start
                };
                if in_arc(tc, start, sweep) {
                    hi = hi.max(centre.norm() + radius);
                }
                if in_arc(tc + PI, start, sweep) {
                    lo = lo.min((centre.norm() - radius).abs());
                }
                cur = end;
            }
        }
    }
    (lo, hi)
}

#[test]
fn the_code_geometry_is_centred_and_between_its_two_circles() {
    let r = 0.8;
    for f in Family::ALL {
        for eta in eta_samples(f) {
            let shape = Shape::new(f, eta, r).unwrap();
            let o = shape.outline();
            let pieces = outline_pieces(&o);
            let (poly, missing) = polygonise(o.start, &pieces);
            let (area, centroid, _) = polygon_moments(&poly);
            // The outline encloses the shape's area (same bracket as above).
            assert!(
                shape.area() >= area * (1.0 - 1e-12)
                    && shape.area() <= (area + missing) * (1.0 + 1e-12),
                "{f} η = {eta}: outline area {area} vs {}",
                shape.area()
            );
            // Centroid at the origin: the segments shift it by at most missing·R/area.
            assert!(
                centroid.norm() <= missing * r / area + 1e-12 * r,
                "{f} η = {eta}: centroid {centroid}"
            );
            // Every boundary point lies between the inscribed and circumscribed circles
            // and the boundary touches both (to 1e-12 relative).
            assert!((shape.circumradius() - r).abs() < 1e-15);
            assert!((shape.inradius() - (1.0 - eta) * r).abs() < 1e-15);
            for q in &poly {
                assert!(q.norm() <= r * (1.0 + 1e-12), "{f} η = {eta}: {q} outside");
                assert!(
                    q.norm() >= shape.inradius() * (1.0 - 1e-12) - 1e-15,
                    "{f} η = {eta}: {q} inside the inscribed circle"
                );
            }
            let (lo, hi) = radial_extent(o.start, &pieces);
            assert!((hi - r).abs() <= 1e-12 * r, "{f} η = {eta}: max |p| = {hi}");
            assert!(
                (lo - shape.inradius()).abs() <= 1e-12 * r,
                "{f} η = {eta}: min |p| = {lo} vs inradius {}",
                shape.inradius()
            );
        }
    }
}

#[test]
fn contains_agrees_with_the_area_on_a_grid() {
    let r = 1.0;
    let n = 800usize;
    let h = 2.0 * r / n as Real;
    for f in Family::ALL {
        for eta in eta_samples(f) {
            let shape = Shape::new(f, eta, r).unwrap();
            let mut count = 0usize;
            for iy in 0..n {
                for ix in 0..n {
                    let p = Vec2::new(-r + (ix as Real + 0.5) * h, -r + (iy as Real + 0.5) * h);
                    count += shape.contains(p) as usize;
                }
            }
            let grid_area = count as Real * h * h;
            // Boundary length ≤ 2πR (see the_trimer_is_the_union_of_its_lobes).
            let bound = 4.0 * (2.0 * PI * r * h + h * h);
            assert!(
                (grid_area - shape.area()).abs() <= bound,
                "{f} η = {eta}: grid {grid_area} vs {}",
                shape.area()
            );
            // Nothing outside the circumscribed circle, all of the inscribed disk inside.
            for k in 0..360 {
                let t = k as Real * PI / 180.0;
                assert!(!shape.contains(polar(r * (1.0 + 1e-9), t)), "{f} η = {eta}");
                assert!(shape.contains(polar(shape.inradius() * (1.0 - 1e-9), t)));
            }
        }
    }
}

#[test]
fn bad_eta_is_refused_naming_the_family_and_its_range() {
    // What each message must contain: the family's name and its bounds as people read
    // them (η0 ≈ 0.13397 for C and D, strict "< 1" for B and D).
    let expect: [(Family, &[&str]); 5] = [
        (Family::Disk, &["disk", "η = 0"]),
        (Family::Trimer, &["trimer", "0 ≤ η ≤ 0.5"]),
        (
            Family::RoundedRectangle,
            &["rounded-rectangle", "0 ≤ η < 1"],
        ),
        (
            Family::TruncatedTriangle,
            &["truncated-triangle", "0.13397", "≤ 0.5"],
        ),
        (
            Family::ElongatedHexagon,
            &["elongated-hexagon", "0.13397", "< 1"],
        ),
    ];
    for (f, words) in expect {
        let (lo, hi, inc) = spec_range(f);
        let mut bad = vec![
            lo - 1e-9,
            lo - 0.1,
            hi + 1e-9,
            hi + 0.1,
            Real::NAN,
            Real::INFINITY,
        ];
        if !inc {
            bad.push(hi);
        }
        for eta in bad {
            let err = Shape::new(f, eta, 1.0)
                .err()
                .unwrap_or_else(|| panic!("{f}: η = {eta} accepted"));
            let msg = err.to_string();
            for w in words {
                assert!(msg.contains(w), "{f} η = {eta}: '{msg}' lacks '{w}'");
            }
            assert!(msg.contains(f.letter()), "{f}: '{msg}' lacks the letter");
        }
        // The ends themselves are accepted.
        assert!(Shape::new(f, if lo > 0.0 { ETA0 } else { lo }, 1.0).is_ok());
        if inc {
            assert!(Shape::new(f, hi, 1.0).is_ok(), "{f}: η = {hi}");
        }
    }
}
