//! Preparing a packing: time per deposit (N = 1000, 5000), per size sampling
//! (N = 100 000) and per inscription of 5000 disks for each family.
//!
//! Run with `cargo bench --bench packing`; the claim it supports is that an N = 5000
//! reference deposit takes well under 2 s in release.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use grains::packing::{DEFAULT_RMIN, default_width, deposit, inscribe, sample_radii};
use grains::shape::Family;
use std::hint::black_box;

fn bench_deposit(c: &mut Criterion) {
    let mut g = c.benchmark_group("deposit");
    g.sample_size(10);
    for n in [1000usize, 5000] {
        let radii = sample_radii(n, DEFAULT_RMIN, 1).unwrap();
        let width = default_width(&radii);
        g.bench_with_input(BenchmarkId::from_parameter(n), &radii, |b, radii| {
            b.iter(|| deposit(black_box(radii), width).unwrap())
        });
    }
    g.finish();
}

fn bench_sample(c: &mut Criterion) {
    c.bench_function("sample_radii/100000", |b| {
        b.iter(|| sample_radii(black_box(100_000), DEFAULT_RMIN, black_box(7)).unwrap())
    });
}

fn bench_inscribe(c: &mut Criterion) {
    let radii = sample_radii(5000, DEFAULT_RMIN, 1).unwrap();
    let reference = deposit(&radii, default_width(&radii)).unwrap();
    let mut g = c.benchmark_group("inscribe_5000");
    for f in Family::ALL {
        let eta = f.default_eta();
        g.bench_with_input(BenchmarkId::from_parameter(f.letter()), &f, |b, &f| {
            b.iter(|| inscribe(black_box(&reference), f, eta, 3).unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, bench_deposit, bench_sample, bench_inscribe);
criterion_main!(benches);
