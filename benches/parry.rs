//! The price of generality: time per pair of the hand-written narrow phase against
//! parry's contact manifolds on the same shapes and placements, for every pair kind of
//! the η-set (each family at its usual η, R = 0.5) and each family against a wall; and
//! the user polygons' pairs, which go through parry in the program (regular pentagons,
//! sharp and rounded).
//!
//! As in `contact`, each kind is timed over 1 024 random placements near contact
//! (centre distance between the inscribed and the circumscribed sums, + 10 %), so that
//! branches are not all predicted alike; criterion's throughput is in pairs. The parry
//! side is what the program would pay through its adapter: a fresh manifold per call,
//! world-frame points in our vectors (unfiltered; the filter costs nothing here).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use grains::contact::ContactPoint;
use grains::contact::narrow::{collide, collide_wall};
use grains::math::{PI, Real, Vec2};
use grains::parry::{Hull, Placement, manifolds};
use grains::shape::{ETA0, Family, PolygonDef, Shape};
use grains::world::{Drive, Side, Wall};
use rand::{Rng, SeedableRng};
use std::hint::black_box;
use std::time::Duration;

const PLACEMENTS: usize = 1024;
const ALERT: Real = 0.01;

fn shape(f: Family) -> Shape {
    let eta = match f {
        Family::Disk => 0.0,
        Family::TruncatedTriangle | Family::ElongatedHexagon => ETA0,
        _ => 0.3,
    };
    Shape::new(f, eta, 0.5).unwrap()
}

fn pentagon(rounding: Real) -> Shape {
    let v: Vec<[Real; 2]> = (0..5)
        .map(|k| {
            let a = PI / 2.0 + 2.0 * PI * k as Real / 5.0;
            [a.cos(), a.sin()]
        })
        .collect();
    Shape::polygon(&PolygonDef::new(&v, rounding).unwrap(), 0.5).unwrap()
}

fn floor() -> Wall {
    Wall {
        side: Side::Bottom,
        coordinate: 0.0,
        velocity: 0.0,
        drive: Drive::Fixed,
        mass: 1.0,
        reaction: 0.0,
    }
}

/// Placements of `sb` relative to `sa` at the origin: (angle a, position b, angle b).
fn placements(sa: &Shape, sb: &Shape, rng: &mut impl Rng) -> Vec<(Real, Vec2, Real)> {
    (0..PLACEMENTS)
        .map(|_| {
            let dir: Real = rng.random::<Real>() * 2.0 * PI;
            let (ia, ib) = (sa.inradius(), sb.inradius());
            let d = ia
                + ib
                + rng.random::<Real>() * (sa.circumradius() + sb.circumradius() - ia - ib + 0.1);
            (
                rng.random::<Real>() * 2.0 * PI,
                Vec2::new(dir.cos(), dir.sin()) * d,
                rng.random::<Real>() * 2.0 * PI,
            )
        })
        .collect()
}

fn bench_pair(
    g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    name: &str,
    sa: &Shape,
    sb: &Shape,
    rng: &mut impl Rng,
    ours: &str,
) {
    let place = placements(sa, sb, rng);
    let mut out: Vec<ContactPoint> = Vec::with_capacity(16 * PLACEMENTS);
    {
        g.bench_function(format!("{name}/{ours}"), |b| {
            b.iter(|| {
                out.clear();
                for &(aa, pb, ab) in &place {
                    collide(sa, Vec2::zeros(), aa, sb, pb, ab, 0, 1, ALERT, &mut out);
                }
                black_box(out.len())
            })
        });
    }
    let (ha, hb) = (sa.hull(), sb.hull());
    g.bench_function(format!("{name}/parry"), |b| {
        b.iter(|| {
            let mut n = 0;
            for &(aa, pb, ab) in &place {
                n += manifolds(
                    &ha,
                    Placement::new(Vec2::zeros(), aa),
                    &hb,
                    Placement::new(pb, ab),
                    ALERT,
                )
                .len();
            }
            black_box(n)
        })
    });
}

fn bench_wall(
    g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    name: &str,
    s: &Shape,
    rng: &mut impl Rng,
    ours: &str,
) {
    let wall = floor();
    let place: Vec<(Vec2, Real)> = (0..PLACEMENTS)
        .map(|_| {
            let y = s.inradius() + rng.random::<Real>() * (s.circumradius() - s.inradius());
            (Vec2::new(1.0, y), rng.random::<Real>() * 2.0 * PI)
        })
        .collect();
    let mut out: Vec<ContactPoint> = Vec::with_capacity(4 * PLACEMENTS);
    {
        g.bench_function(format!("{name}-wall/{ours}"), |b| {
            b.iter(|| {
                out.clear();
                for &(p, a) in &place {
                    collide_wall(s, p, a, &wall, 0, ALERT, &mut out);
                }
                black_box(out.len())
            })
        });
    }
    // A trimer against a wall: three balls (parry has no half-plane–compound manifold).
    let h = s.hull();
    let plane = Hull::half_plane(Vec2::new(0.0, 1.0));
    let at = Placement::new(Vec2::zeros(), 0.0);
    let lobes: Option<(Hull, [Vec2; 3])> = match s.geometry() {
        grains::shape::Geometry::Trimer {
            lobe_radius,
            lobe_offset,
        } => Some((
            Hull::ball(*lobe_radius),
            grains::shape::trimer_lobe_centres(*lobe_offset),
        )),
        _ => None,
    };
    g.bench_function(format!("{name}-wall/parry"), |b| {
        b.iter(|| {
            let mut n = 0;
            for &(p, a) in &place {
                n += match &lobes {
                    Some((ball, centres)) => centres
                        .iter()
                        .map(|&c| {
                            let lobe = Placement::new(p + grains::math::rotate(c, a), 0.0);
                            manifolds(ball, lobe, &plane, at, ALERT).len()
                        })
                        .sum(),
                    None => manifolds(&h, Placement::new(p, a), &plane, at, ALERT).len(),
                };
            }
            black_box(n)
        })
    });
}

fn pair_kinds(c: &mut Criterion) {
    let fams = [
        (Family::Disk, "disk"),
        (Family::Trimer, "A"),
        (Family::RoundedRectangle, "B"),
        (Family::TruncatedTriangle, "C"),
        (Family::ElongatedHexagon, "D"),
    ];
    let mut g = c.benchmark_group("hand_vs_parry");
    g.throughput(Throughput::Elements(PLACEMENTS as u64));
    let mut rng = rand::rngs::StdRng::seed_from_u64(1);
    for (i, &(fa, na)) in fams.iter().enumerate() {
        for &(fb, nb) in &fams[i..] {
            bench_pair(
                &mut g,
                &format!("{na}-{nb}"),
                &shape(fa),
                &shape(fb),
                &mut rng,
                "hand",
            );
        }
        bench_wall(&mut g, na, &shape(fa), &mut rng, "hand");
    }
    g.finish();
    // The user polygons: through parry in the program (`collide` dispatches to it), so
    // `program` is the program's path (parry plus the rules), `parry` the bare call.
    let mut g = c.benchmark_group("polygon");
    g.throughput(Throughput::Elements(PLACEMENTS as u64));
    for (name, p) in [
        ("pentagon", pentagon(0.0)),
        ("rounded-pentagon", pentagon(0.05)),
    ] {
        bench_pair(
            &mut g,
            &format!("{name}-{name}"),
            &p,
            &p,
            &mut rng,
            "program",
        );
        bench_pair(
            &mut g,
            &format!("disk-{name}"),
            &shape(Family::Disk),
            &p,
            &mut rng,
            "program",
        );
        bench_wall(&mut g, name, &p, &mut rng, "program");
    }
    g.finish();
}

fn config() -> Criterion {
    Criterion::default()
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(1))
}

criterion_group! { name = benches; config = config(); targets = pair_kinds }
criterion_main!(benches);
