//! Contact detection cost: time per narrow-phase pair for each pair kind, and broad +
//! narrow time per step (`Detector::detect`) on deposited packings of 1 000, 10 000 and
//! 100 000 particles.
//!
//! Pair kinds are timed over 1 024 random placements near contact (relative distance
//! within ±10 % of touching), so that branches are not all predicted alike; the figure
//! is per pair (criterion's throughput is in elements = pairs).

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use grains::contact::narrow::{collide, collide_wall};
use grains::contact::{ContactPoint, ContactSet, Detector};
use grains::math::{PI, Real, Vec2};
use grains::packing::{DEFAULT_RMIN, default_width, deposit, inscribe, sample_radii};
use grains::shape::{ETA0, Family, Shape};
use grains::world::World;
use rand::{Rng, SeedableRng};
use std::hint::black_box;
use std::time::Duration;

const PLACEMENTS: usize = 1024;

fn shape(f: Family) -> Shape {
    let eta = match f {
        Family::Disk => 0.0,
        Family::TruncatedTriangle | Family::ElongatedHexagon => ETA0,
        _ => 0.3,
    };
    Shape::new(f, eta, 0.5).unwrap()
}

fn pair_kinds(c: &mut Criterion) {
    let fams = [
        (Family::Disk, "disk"),
        (Family::Trimer, "trimer"),
        (Family::RoundedRectangle, "B"),
        (Family::ElongatedHexagon, "hexagon"),
    ];
    let mut g = c.benchmark_group("narrow_pair");
    g.throughput(Throughput::Elements(PLACEMENTS as u64));
    let mut rng = rand::rngs::StdRng::seed_from_u64(1);
    for (i, &(fa, na)) in fams.iter().enumerate() {
        for &(fb, nb) in &fams[i..] {
            let (sa, sb) = (shape(fa), shape(fb));
            let place: Vec<(Real, Vec2, Real)> = (0..PLACEMENTS)
                .map(|_| {
                    let dir: Real = rng.random::<Real>() * 2.0 * PI;
                    // Between the inscribed and circumscribed sums: mostly near contact.
                    let d = sa.inradius()
                        + sb.inradius()
                        + rng.random::<Real>() * (1.0 - sa.inradius() - sb.inradius() + 0.1);
                    (
                        rng.random::<Real>() * 2.0 * PI,
                        Vec2::new(dir.cos(), dir.sin()) * d,
                        rng.random::<Real>() * 2.0 * PI,
                    )
                })
                .collect();
            let mut out: Vec<ContactPoint> = Vec::with_capacity(16 * PLACEMENTS);
            g.bench_function(format!("{na}-{nb}"), |b| {
                b.iter(|| {
                    out.clear();
                    for &(aa, pb, ab) in &place {
                        collide(&sa, Vec2::zeros(), aa, &sb, pb, ab, 0, 1, 0.01, &mut out);
                    }
                    black_box(out.len())
                })
            });
        }
        let s = shape(fa);
        let world = grains::sim::world_of(
            &grains::packing::Packing {
                shapes: vec![s.clone()],
                centres: vec![Vec2::new(1.0, 1.0)],
                angles: vec![0.0],
                width: 2.0,
                height: 2.0,
            },
            1.0,
            1,
        );
        let wall = world.walls[0];
        let place: Vec<(Vec2, Real)> = (0..PLACEMENTS)
            .map(|_| {
                (
                    Vec2::new(
                        1.0,
                        s.inradius() + rng.random::<Real>() * (1.0 - s.inradius()),
                    ),
                    rng.random::<Real>() * 2.0 * PI,
                )
            })
            .collect();
        let mut out: Vec<ContactPoint> = Vec::with_capacity(4 * PLACEMENTS);
        g.bench_function(format!("{na}-wall"), |b| {
            b.iter(|| {
                out.clear();
                for &(p, a) in &place {
                    collide_wall(&s, p, a, &wall, 0, 0.01, &mut out);
                }
                black_box(out.len())
            })
        });
    }
    g.finish();
}

fn world(n: usize, family: Family) -> World {
    let radii = sample_radii(n, DEFAULT_RMIN, 7).unwrap();
    let disks = deposit(&radii, default_width(&radii)).unwrap();
    let eta = match family {
        Family::Disk => 0.0,
        Family::TruncatedTriangle | Family::ElongatedHexagon => ETA0,
        _ => 0.3,
    };
    grains::sim::world_of(&inscribe(&disks, family, eta, 3).unwrap(), 1.0, 1)
}

fn detect_per_step(c: &mut Criterion) {
    let mut g = c.benchmark_group("detect_step");
    g.sample_size(10);
    for family in [Family::Disk, Family::ElongatedHexagon] {
        for n in [1_000usize, 10_000, 100_000] {
            let w = world(n, family);
            let mut det = Detector::new();
            let mut set = ContactSet::default();
            det.detect(&w, 0.01, &mut set);
            g.throughput(Throughput::Elements(n as u64));
            g.bench_with_input(BenchmarkId::new(family.name(), n), &n, |b, _| {
                b.iter(|| {
                    det.detect(&w, 0.01, &mut set);
                    black_box(set.len())
                })
            });
        }
    }
    g.finish();
}

fn config() -> Criterion {
    Criterion::default()
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(1))
}

criterion_group! { name = benches; config = config(); targets = pair_kinds, detect_per_step }
criterion_main!(benches);
