//! parry as an oracle for the hand-written narrow phase: every pair kind of the η-set
//! (the fifteen family pairs and the five families against a wall, each family at
//! several η) on the same shapes, placed at random near contact (three in ten with
//! facing sides turned within 2° of parallel), through the
//! program's pair routines (`narrow::collide`, without history) and through parry's
//! contact manifolds (the adapter `grains::parry`), 10 000 configurations per kind,
//! from a fixed seed (`PROPTEST_RNG_SEED` chooses another).
//!
//! What must agree, per touching part pair (a trimer's lobe with the other body's
//! part; one pair otherwise), with R = 1 for the first body and alert 0.05:
//! * the touching set: a part pair has points (`gap < alert`) in one iff in the other;
//! * a one-point contact: the gap to 1e-9 R and the normal to 1e-8;
//! * a side-to-side (two-point) contact: parry has two points too (counted within the
//!   alert plus `2R sin 1°`), its normal within the entering angle (1°, as a chord,
//!   plus 1 %) of ours, its least gap within `2R sin 1°` of ours — ours measure both
//!   ends from the first body's face for stable keys, parry from the face of least
//!   penetration, which may be the other body's;
//! * the number of points: ours ≤ parry's (our two ends of a side-to-side contact
//!   less than 1e-3 R apart count as parry's one, and, a corner at a face's end, have
//!   their normal within 1.5° of parry's).
//!
//! The documented differences, and how they are handled:
//! * parry's manifolds do not filter points: a corner on a face comes with the far
//!   end of the clipped face, possibly within the alert, and parry does not apply the
//!   side-to-side angle. Its points are filtered by distance here, and it may have two
//!   where we have one (hence "ours ≤ parry's").
//! * A trimer is parry's compound of three balls (against a wall, three balls apart:
//!   parry has no half-plane–compound manifold): one manifold per touching lobe pair,
//!   matched to our lobe features.
//! * Capsules whose core segments cross (a deep overlap no DEM contact reaches) are
//!   skipped: parry's capsule–capsule normal is wrong there.
//! * Configurations with a gap within 1e-7 of the alert are skipped (either side may
//!   round it in or out).

use grains::contact::ContactPoint;
use grains::contact::narrow::{collide, collide_wall};
use grains::math::{Real, Vec2, cross, rotate};
use grains::parry::{Hull, Manifold, Placement, manifolds};
use grains::shape::{ETA0, Family, Geometry, Shape, trimer_lobe_centres};
use grains::world::{Drive, Side, Wall};
use proptest::prelude::*;

const ALERT: Real = 0.05;

/// `sin 1°`: the side-to-side entering angle.
const SIN_ENTER: Real = 0.017_452_406_437_283_51;

/// `2 sin 0.5°`: the distance between two unit normals 1° apart.
const CHORD_ENTER: Real = 0.017_453_070_996_747_87;

fn etas(f: Family) -> &'static [Real] {
    match f {
        Family::Disk => &[0.0],
        Family::Trimer => &[0.05, 0.3, 0.5],
        Family::RoundedRectangle => &[0.0, 0.3, 0.8],
        Family::TruncatedTriangle => &[ETA0, 0.3, 0.5],
        Family::ElongatedHexagon => &[ETA0, 0.5, 0.9],
        Family::Polygon => unreachable!("not of the η-set"),
    }
}

/// The support function `max x·u` over the shape at `pos`, `angle`.
fn support(s: &Shape, pos: Vec2, angle: Real, u: Vec2) -> Real {
    let at = |p: Vec2| pos + rotate(p, angle);
    match s.geometry() {
        Geometry::Disk { radius } => pos.dot(&u) + radius,
        Geometry::Trimer {
            lobe_radius,
            lobe_offset,
        } => {
            trimer_lobe_centres(*lobe_offset)
                .iter()
                .map(|&c| at(c).dot(&u))
                .fold(Real::NEG_INFINITY, Real::max)
                + lobe_radius
        }
        Geometry::RoundedRectangle {
            half_length,
            cap_radius,
        } => {
            at(Vec2::new(*half_length, 0.0))
                .dot(&u)
                .max(at(Vec2::new(-half_length, 0.0)).dot(&u))
                + cap_radius
        }
        Geometry::Polygon(p) => p
            .vertices()
            .iter()
            .map(|&v| at(v).dot(&u))
            .fold(Real::NEG_INFINITY, Real::max),
        Geometry::Rounded(_) => unreachable!(),
    }
}

/// The outward normals of a shape's flat sides at `angle` (a polygon's edges, a
/// capsule's flanks; none for circles).
fn faces(s: &Shape, angle: Real) -> Vec<Vec2> {
    match s.geometry() {
        Geometry::Polygon(p) => {
            let v = p.vertices();
            (0..v.len())
                .map(|i| {
                    let e = v[(i + 1) % v.len()] - v[i];
                    rotate(Vec2::new(e.y, -e.x).normalize(), angle)
                })
                .collect()
        }
        Geometry::RoundedRectangle { half_length, .. } if *half_length > 0.0 => {
            let m = rotate(Vec2::y(), angle);
            vec![m, -m]
        }
        _ => Vec::new(),
    }
}

/// The angle (rad) that turns the face of `faces` most along `d` to point along
/// `target`, if the shape has flat sides.
fn turn_to(faces: &[Vec2], d: Vec2, target: Vec2) -> Option<Real> {
    let n = faces
        .iter()
        .copied()
        .max_by(|a, b| a.dot(&d).total_cmp(&b.dot(&d)))?;
    Some(cross(n, target).atan2(n.dot(&target)))
}

/// The core segment of a capsule in world coordinates.
fn core(s: &Shape, pos: Vec2, angle: Real) -> Option<[Vec2; 2]> {
    match s.geometry() {
        Geometry::RoundedRectangle { half_length, .. } if *half_length > 0.0 => {
            let u = rotate(Vec2::x(), angle) * *half_length;
            Some([pos - u, pos + u])
        }
        _ => None,
    }
}

fn segments_cross(a: [Vec2; 2], b: [Vec2; 2]) -> bool {
    let side = |p: Vec2, q: [Vec2; 2]| cross(q[1] - q[0], p - q[0]);
    side(a[0], b) * side(a[1], b) <= 0.0 && side(b[0], a) * side(b[1], a) <= 0.0
}

/// What a run of configurations exercised: touching part pairs, and those with two
/// points (side-to-side).
#[derive(Clone, Copy, Debug, Default)]
struct Seen {
    touching: usize,
    two_points: usize,
}

/// Our points and parry's manifolds, grouped by part pair (lobe features for circles,
/// `(0, 0)` otherwise), compared by the module's rules. `Err` says what differs.
fn compare(
    ours: &[ContactPoint],
    theirs: &[Manifold],
    parts_first: bool,
    parts_second: bool,
) -> Result<Seen, String> {
    let mut seen = Seen::default();
    if ours
        .iter()
        .any(|p| (p.gap - ALERT).abs() < 1e-7 || p.gap.is_nan())
        || theirs
            .iter()
            .flat_map(|m| &m.points)
            .any(|p| (p.dist - ALERT).abs() < 1e-7)
    {
        return Ok(seen);
    }
    let group = |p: &ContactPoint| {
        let (fa, fb) = ((p.key >> 6) & 63, p.key & 63);
        (
            if parts_first { fa as u32 } else { 0 },
            if parts_second { fb as u32 } else { 0 },
        )
    };
    let mut keys: Vec<(u32, u32)> = ours.iter().map(group).collect();
    for m in theirs {
        if m.points.iter().any(|p| p.dist < ALERT) {
            keys.push((m.part_first, m.part_second));
        }
    }
    keys.sort();
    keys.dedup();
    for k in keys {
        let mine: Vec<&ContactPoint> = ours.iter().filter(|p| group(p) == k).collect();
        let m = theirs.iter().find(|m| {
            (m.part_first, m.part_second) == k && m.points.iter().any(|p| p.dist < ALERT)
        });
        let Some(m) = m else {
            return Err(format!(
                "part pair {k:?}: we touch {mine:?}, parry does not"
            ));
        };
        let kept: Vec<Real> = m
            .points
            .iter()
            .map(|p| p.dist)
            .filter(|&d| d < ALERT)
            .collect();
        if mine.is_empty() {
            return Err(format!("part pair {k:?}: parry touches {m:?}, we do not"));
        }
        // Ours measure both ends of a side-to-side contact from the first body's face,
        // parry's from the face of least penetration: a far end within the alert for
        // one may be up to `2R sin 1°` beyond it for the other, so parry's points are
        // counted with that tolerance (its gaps are compared with it below).
        let counted = if mine.len() == 2 {
            m.points
                .iter()
                .filter(|p| p.dist < ALERT + 2.0 * SIN_ENTER)
                .count()
        } else {
            kept.len()
        };
        // Where the faces' extents overlap by less than 1e-3 R, our two ends nearly
        // coincide and parry reports the one point.
        let coincident = mine.len() == 2 && (mine[0].point - mine[1].point).norm() < 1e-3;
        if mine.len() > counted && !(coincident && counted == 1) {
            return Err(format!(
                "part pair {k:?}: {} points, parry {}; ours {mine:?}, parry {m:?}",
                mine.len(),
                counted
            ));
        }
        seen.touching += 1;
        seen.two_points += usize::from(mine.len() == 2);
        let gap = mine.iter().map(|p| p.gap).fold(Real::INFINITY, Real::min);
        let dist = kept.iter().copied().fold(Real::INFINITY, Real::min);
        let dn = (mine[0].normal - m.normal).norm();
        // Side-to-side: the faces are within 1° of parallel, and parry's normal may be
        // the other face's: |Δn| is the chord of up to 1°, with 1 % for parry's own
        // axis. One point: 1e-9 on the gap, 1e-8 on the normal (a normal from features
        // 1e-7 apart is good to about 1e-9 relative).
        // Ends that nearly coincide are a corner against a face's end, whose normal
        // is defined only to the band: within 1.5° (`sin 1.5°`) of ours.
        let (gap_tol, normal_tol) = if coincident {
            (2.0 * SIN_ENTER, 0.026_176_948_307_873_15)
        } else if mine.len() == 2 {
            (2.0 * SIN_ENTER, 1.01 * CHORD_ENTER)
        } else {
            (1e-9, 1e-8)
        };
        if (gap - dist).abs() > gap_tol || dn > normal_tol {
            return Err(format!(
                "part pair {k:?}: gap {gap} vs {dist}, normals {} vs {} ({dn:.2e}); ours {mine:?}, parry {m:?}",
                mine[0].normal, m.normal
            ));
        }
    }
    Ok(seen)
}

/// One configuration of the pair `(fa, fb)`: the shapes by η index and radius, the
/// orientations, the direction from the first to the second and the distance beyond
/// (or within) contact of their support lines along it. With `tilt`, the second body
/// is turned so that its side facing the first lies `tilt` (rad) off parallel to the
/// first's side facing it: side-to-side contacts, inside and outside the band.
#[allow(clippy::too_many_arguments)]
fn pair_case(
    fa: Family,
    ea: usize,
    fb: Family,
    eb: usize,
    rb: Real,
    aa: Real,
    ab: Real,
    dir: Real,
    delta: Real,
    tilt: Option<Real>,
) -> Result<Seen, String> {
    let sa = Shape::new(fa, etas(fa)[ea % etas(fa).len()], 1.0).unwrap();
    let sb = Shape::new(fb, etas(fb)[eb % etas(fb).len()], rb).unwrap();
    let u = rotate(Vec2::x(), dir);
    let mut ab = ab;
    if let Some(t) = tilt
        && let Some(na) = faces(&sa, aa)
            .into_iter()
            .max_by(|a, b| a.dot(&u).total_cmp(&b.dot(&u)))
        && let Some(turn) = turn_to(&faces(&sb, ab), -u, -na)
    {
        ab += turn + t;
    }
    let pa = Vec2::zeros();
    let reach = support(&sa, pa, aa, u) + support(&sb, Vec2::zeros(), ab, -u);
    let pb = u * (reach + delta);
    if let (Some(ca), Some(cb)) = (core(&sa, pa, aa), core(&sb, pb, ab))
        && segments_cross(ca, cb)
    {
        return Ok(Seen::default());
    }
    let mut ours = Vec::new();
    collide(&sa, pa, aa, &sb, pb, ab, 0, 1, ALERT, &mut ours);
    let theirs = manifolds(
        &sa.hull(),
        Placement::new(pa, aa),
        &sb.hull(),
        Placement::new(pb, ab),
        ALERT,
    );
    let lobes = |s: &Shape| matches!(s.geometry(), Geometry::Trimer { .. });
    compare(&ours, &theirs, lobes(&sa), lobes(&sb))
}

/// One configuration of a family against the floor: the particle's support along
/// the floor's normal puts it `delta` above it; with `tilt`, its lowest side is turned
/// to lie `tilt` (rad) off the floor.
fn wall_case(
    f: Family,
    e: usize,
    angle: Real,
    delta: Real,
    tilt: Option<Real>,
) -> Result<Seen, String> {
    let s = Shape::new(f, etas(f)[e % etas(f).len()], 1.0).unwrap();
    let down = Vec2::new(0.0, -1.0);
    let mut angle = angle;
    if let Some(t) = tilt
        && let Some(turn) = turn_to(&faces(&s, angle), down, down)
    {
        angle += turn + t;
    }
    let low = support(&s, Vec2::zeros(), angle, Vec2::new(0.0, -1.0));
    let pos = Vec2::new(0.3, low + delta);
    let wall = Wall {
        side: Side::Bottom,
        coordinate: 0.0,
        velocity: 0.0,
        drive: Drive::Fixed,
        mass: 1.0,
        reaction: 0.0,
    };
    let mut ours = Vec::new();
    collide_wall(&s, pos, angle, &wall, 0, ALERT, &mut ours);
    let plane = Hull::half_plane(Vec2::new(0.0, 1.0));
    let at = Placement::new(Vec2::zeros(), 0.0);
    let theirs: Vec<Manifold> = match s.geometry() {
        // Lobe by lobe (parry has no half-plane–compound manifold), numbered as ours.
        Geometry::Trimer {
            lobe_radius,
            lobe_offset,
        } => trimer_lobe_centres(*lobe_offset)
            .iter()
            .enumerate()
            .flat_map(|(k, &c)| {
                let lobe = Placement::new(pos + rotate(c, angle), 0.0);
                manifolds(&Hull::ball(*lobe_radius), lobe, &plane, at, ALERT)
                    .into_iter()
                    .map(move |mut m| {
                        m.part_first = k as u32;
                        m
                    })
            })
            .collect(),
        _ => manifolds(&s.hull(), Placement::new(pos, angle), &plane, at, ALERT),
    };
    // Our wall features are 1 + vertex or end: one part pair for a convex body.
    let ours: Vec<ContactPoint> = match s.geometry() {
        Geometry::Trimer { .. } => ours,
        _ => ours
            .into_iter()
            .map(|mut p| {
                p.key &= !4095;
                p
            })
            .collect(),
    };
    compare(
        &ours,
        &theirs,
        matches!(s.geometry(), Geometry::Trimer { .. }),
        false,
    )
}

/// Configurations per pair kind.
const CASES: u32 = 10_000;

/// Largest tilt (rad) of the configurations turned near side-to-side: 2°, beyond the
/// 1.5° that ends a side-to-side contact. Three in ten configurations are so turned.
const TILT: Real = 0.035;

/// Runs `case` on [`CASES`] random inputs of `strategy` (proptest: a failure is shrunk
/// to a minimal configuration) and returns what they exercised.
fn property<S: Strategy>(strategy: S, case: impl Fn(S::Value) -> Result<Seen, String>) -> Seen {
    use proptest::test_runner::{Config, TestRunner};
    use std::cell::Cell;
    let mut runner = TestRunner::new(Config {
        cases: CASES,
        failure_persistence: None,
        // A fixed seed: the same configurations on every run, so that a failure is
        // reproducible (PROPTEST_RNG_SEED=K chooses others).
        rng_seed: proptest::test_runner::RngSeed::Fixed(seed()),
        ..Config::default()
    });
    let total = Cell::new(Seen::default());
    let result = runner.run(&strategy, |v| {
        let seen = case(v).map_err(TestCaseError::fail)?;
        let t = total.get();
        total.set(Seen {
            touching: t.touching + seen.touching,
            two_points: t.two_points + seen.two_points,
        });
        Ok(())
    });
    if let Err(e) = result {
        panic!("{e}");
    }
    total.get()
}

/// The seed of the configurations: `PROPTEST_RNG_SEED` if set, else 1.
fn seed() -> u64 {
    std::env::var("PROPTEST_RNG_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1)
}

/// Does `fa` have flat sides (side-to-side contacts)?
fn flat(f: Family) -> bool {
    matches!(
        f,
        Family::RoundedRectangle | Family::TruncatedTriangle | Family::ElongatedHexagon
    )
}

/// The property for the pair kind `(fa, fb)`, and that it exercised contacts: at least
/// a fifth of the configurations touch, and side-to-side ones occur between flat sides.
fn pair_kind(fa: Family, fb: Family) {
    let tau = std::f64::consts::TAU;
    let seen = property(
        (
            (0..3usize, 0..3usize, 0.5..1.0f64),
            (0.0..tau, 0.0..tau, 0.0..tau, -0.1..0.1f64),
            prop::option::weighted(0.3, -TILT..TILT),
        ),
        |((ea, eb, rb), (aa, ab, dir, delta), tilt)| {
            pair_case(fa, ea, fb, eb, rb, aa, ab, dir, delta, tilt)
        },
    );
    eprintln!("{fa}–{fb}: {CASES} configurations, {seen:?}");
    assert!(seen.touching >= CASES as usize / 5, "{fa} {fb}: {seen:?}");
    if flat(fa) && flat(fb) {
        assert!(seen.two_points > 0, "{fa} {fb}: {seen:?}");
    }
}

/// The property for a family against a wall.
fn wall_kind(f: Family) {
    let seen = property(
        (
            0..3usize,
            0.0..std::f64::consts::TAU,
            -0.1..0.1f64,
            prop::option::weighted(0.3, -TILT..TILT),
        ),
        |(e, angle, delta, tilt)| wall_case(f, e, angle, delta, tilt),
    );
    eprintln!("{f}–wall: {CASES} configurations, {seen:?}");
    assert!(seen.touching >= CASES as usize / 5, "{f}: {seen:?}");
    if flat(f) {
        assert!(seen.two_points > 0, "{f}: {seen:?}");
    }
}

macro_rules! pair_kinds {
    ($($name:ident: $fa:expr, $fb:expr;)*) => {
        $(
            #[test]
            fn $name() {
                pair_kind($fa, $fb);
            }
        )*
    };
}

macro_rules! wall_kinds {
    ($($name:ident: $f:expr;)*) => {
        $(
            #[test]
            fn $name() {
                wall_kind($f);
            }
        )*
    };
}

use Family::{
    Disk as O, ElongatedHexagon as D, RoundedRectangle as B, Trimer as A, TruncatedTriangle as C,
};

pair_kinds! {
    disk_disk: O, O;
    disk_trimer: O, A;
    disk_rounded_rectangle: O, B;
    disk_truncated_triangle: O, C;
    disk_elongated_hexagon: O, D;
    trimer_trimer: A, A;
    trimer_rounded_rectangle: A, B;
    trimer_truncated_triangle: A, C;
    trimer_elongated_hexagon: A, D;
    rounded_rectangle_rounded_rectangle: B, B;
    rounded_rectangle_truncated_triangle: B, C;
    rounded_rectangle_elongated_hexagon: B, D;
    truncated_triangle_truncated_triangle: C, C;
    truncated_triangle_elongated_hexagon: C, D;
    elongated_hexagon_elongated_hexagon: D, D;
}

wall_kinds! {
    disk_wall: O;
    trimer_wall: A;
    rounded_rectangle_wall: B;
    truncated_triangle_wall: C;
    elongated_hexagon_wall: D;
}
