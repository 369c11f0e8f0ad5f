//! Preparing a packing (PROTOCOL.md §2): the size sampler, the geometric deposit and
//! the inscription, checked from the outside.

use grains::math::{PI, Real, Vec2};
use grains::packing::{DEFAULT_RMIN, DiskPacking, default_width, deposit, inscribe, sample_radii};
use grains::shape::{ETA0, Family, Segment};

#[test]
fn radii_are_uniform_by_area_fraction() {
    let n = 100_000;
    let rmin = DEFAULT_RMIN;
    let rmax = 3.0 * rmin;
    let radii = sample_radii(n, rmin, 1).unwrap();
    assert_eq!(radii.len(), n);
    let bins = 10;
    let mut area = vec![0.0; bins];
    for &r in &radii {
        assert!(
            r >= rmin && r <= rmax,
            "radius {r} outside [{rmin}, {rmax}]"
        );
        let k = (((r - rmin) / (rmax - rmin)) * bins as Real).floor() as usize;
        area[k.min(bins - 1)] += PI * r * r;
    }
    let mean = area.iter().sum::<Real>() / bins as Real;
    // Sampling noise: the sparsest bin (R near 3 Rmin) holds ≈ 3.6 % of the disks,
    // ≈ 3 600 of them, whose area varies by a few % within the bin, so its total area
    // has a relative standard deviation ≈ 1/√3600 ≈ 1.7 %; the densest bins ≈ 0.6 %.
    // 3 % is thus ≈ 2 σ for the worst of the ten bins: about one seed in seven would
    // exceed it by chance (seed 1: worst bin 2.4 %). The seed is fixed, so the test is
    // deterministic; the bias check below, at 20× the sample, is the sharp one.
    for (k, a) in area.iter().enumerate() {
        assert!(
            ((a - mean) / mean).abs() <= 0.03,
            "bin {k}: area {a} vs mean {mean} ({:+.2} %)",
            100.0 * (a - mean) / mean
        );
    }
    // Number density ∝ 1/R²: the first bin holds 1/4 of the disks, the last 1/28
    // ((1/R − 1/R') over the bin, normalised), within sampling noise.
    let share = |lo: Real, hi: Real| (1.0 / lo - 1.0 / hi) / (1.0 - 1.0 / 3.0);
    let first = radii.iter().filter(|&&r| r < 1.2 * rmin).count() as Real / n as Real;
    let last = radii.iter().filter(|&&r| r >= 2.8 * rmin).count() as Real / n as Real;
    assert!((first - share(1.0, 1.2)).abs() < 0.005, "{first}");
    assert!((last - share(2.8, 3.0)).abs() < 0.003, "{last}");
    // DEFAULT_RMIN makes the mean diameter 1.
    let mean_d = 2.0 * radii.iter().sum::<Real>() / n as Real;
    assert!((mean_d - 1.0).abs() < 0.005, "mean diameter {mean_d}");
}

#[test]
fn radii_have_no_bias_by_area_at_large_n() {
    // N = 2 000 000: the sparsest bin holds ≈ 72 000 disks, σ ≈ 0.37 %; no bin may be
    // off by 1 % (≈ 2.7 σ). A wrong inverse transform (e.g. uniform in R, or density
    // ∝ 1/R) is off by tens of %.
    let rmin = DEFAULT_RMIN;
    let radii = sample_radii(2_000_000, rmin, 2).unwrap();
    let mut area = [0.0; 10];
    for &r in &radii {
        let k = (((r - rmin) / (2.0 * rmin)) * 10.0).floor() as usize;
        area[k.min(9)] += PI * r * r;
    }
    let mean = area.iter().sum::<Real>() / 10.0;
    for (k, a) in area.iter().enumerate() {
        assert!(((a - mean) / mean).abs() <= 0.01, "bin {k}: {a} vs {mean}");
    }
}

#[test]
fn radii_are_reproducible_from_the_seed() {
    let a = sample_radii(10_000, DEFAULT_RMIN, 42).unwrap();
    let b = sample_radii(10_000, DEFAULT_RMIN, 42).unwrap();
    let c = sample_radii(10_000, DEFAULT_RMIN, 43).unwrap();
    let bits = |v: &[Real]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&a), bits(&b), "same seed, different radii");
    let same = a.iter().zip(&c).filter(|(x, y)| x == y).count();
    assert_eq!(same, 0, "seeds 42 and 43 share {same} radii");
    // A shorter draw is a prefix of a longer one with the same seed.
    let p = sample_radii(100, DEFAULT_RMIN, 42).unwrap();
    assert_eq!(bits(&p), bits(&a[..100]));
}

#[test]
fn bad_sampler_and_deposit_input_is_refused() {
    assert!(sample_radii(0, DEFAULT_RMIN, 1).is_err());
    for rmin in [0.0, -1.0, Real::NAN, Real::INFINITY] {
        assert!(sample_radii(10, rmin, 1).is_err(), "rmin = {rmin}");
    }
    assert!(deposit(&[], 10.0).is_err());
    let e = deposit(&[1.0, 2.0], 3.0).unwrap_err().to_string();
    assert!(e.contains("width") && e.contains('4'), "{e}");
    assert!(deposit(&[1.0], Real::NAN).is_err());
}

fn deposit_n(n: usize, seed: u64) -> DiskPacking {
    let radii = sample_radii(n, DEFAULT_RMIN, seed).unwrap();
    let p = deposit(&radii, default_width(&radii)).unwrap();
    // The deposit keeps the input order and radii.
    assert_eq!(p.radii, radii);
    p
}

/// True if (0, 1) — the support force that balances gravity (0, −1) — is a
/// non-negative combination of the given unit normals (each pointing from a support
/// towards the disk): one normal along +y, or two whose cone holds +y.
fn holds_up(normals: &[Vec2]) -> bool {
    let up = Vec2::new(0.0, 1.0);
    let tol = 1e-9;
    let cross = |a: Vec2, b: Vec2| a.x * b.y - a.y * b.x;
    for (i, a) in normals.iter().enumerate() {
        for b in &normals[i + 1..] {
            let det = cross(*a, *b);
            if det.abs() < 1e-12 {
                continue;
            }
            // up = la a + lb b (Cramer).
            let la = cross(up, *b) / det;
            let lb = cross(*a, up) / det;
            if la >= -tol && lb >= -tol {
                return true;
            }
        }
    }
    false
}

#[test]
fn the_stability_check_itself() {
    let n = |x: Real, y: Real| Vec2::new(x, y).normalize();
    // Two supports on either side hold a disk up; two on the same side do not.
    assert!(holds_up(&[n(-1.0, 1.0), n(1.0, 1.0)]));
    assert!(!holds_up(&[n(0.6, 0.8), n(0.8, 0.6)]));
    // Against the left wall (normal +x), resting on a disk to its right.
    assert!(holds_up(&[Vec2::new(1.0, 0.0), n(-0.5, 1.0)]));
    assert!(!holds_up(&[Vec2::new(1.0, 0.0), n(0.5, 1.0)]));
    // One support is not enough, nor is a disk on top.
    assert!(!holds_up(&[n(0.1, 1.0)]));
    assert!(!holds_up(&[n(-1.0, -1.0), n(1.0, -1.0)]));
}

#[test]
fn deposits_are_overlap_free_contained_stable_and_dense() {
    for seed in [1, 2, 3] {
        let p = deposit_n(2000, seed);
        let n = p.len();
        assert_eq!(n, 2000);
        let w = p.width;
        for i in 0..n {
            let (ci, ri) = (p.centres[i], p.radii[i]);
            // Inside the box: walls at 0 and width, floor at 0 (1e-9 R slack).
            assert!(
                ci.x - ri >= -1e-9 * ri,
                "seed {seed} disk {i} through the left wall"
            );
            assert!(
                ci.x + ri <= w + 1e-9 * ri,
                "seed {seed} disk {i} through the right wall"
            );
            assert!(
                ci.y - ri >= -1e-9 * ri,
                "seed {seed} disk {i} through the floor"
            );
            assert!(ci.y + ri <= p.height + 1e-12);
            // No overlap beyond 1e-9 R, and the supports placed before disk i.
            let mut normals = Vec::new();
            let on_floor = (ci.y - ri).abs() <= 1e-9 * ri;
            if (ci.x - ri).abs() <= 1e-9 * ri {
                normals.push(Vec2::new(1.0, 0.0));
            }
            if (w - ci.x - ri).abs() <= 1e-9 * ri {
                normals.push(Vec2::new(-1.0, 0.0));
            }
            for j in 0..n {
                if j == i {
                    continue;
                }
                let (cj, rj) = (p.centres[j], p.radii[j]);
                let dist = (ci - cj).norm();
                let gap = dist - (ri + rj);
                assert!(
                    gap >= -1e-9 * ri.min(rj),
                    "seed {seed}: disks {i} and {j} overlap by {}",
                    -gap
                );
                if j < i && gap.abs() <= 1e-9 * (ri + rj) {
                    normals.push((ci - cj) / dist);
                }
            }
            // Stable when placed: on the floor, or held by two earlier supports.
            assert!(
                on_floor || holds_up(&normals),
                "seed {seed}: disk {i} at {ci} (R {ri}) is not stable; normals {normals:?}"
            );
        }
        // Packing fraction in the deposit's bounding box. A sequential geometric
        // deposit (no rearrangement) of this polydisperse mixture is looser than random
        // close packing of disks (≈ 0.84–0.86 in 2D) and cannot approach the hexagonal
        // 0.907; measured over the bounding box it also loses the rough top layer and
        // the wall layers (≈ ⟨d⟩/H ≈ 2–3 % each at N = 2000). Hence 0.75–0.88.
        let rho = p.packing_fraction();
        assert!((0.75..=0.88).contains(&rho), "seed {seed}: ρ = {rho}");
        // Roughly as tall as wide (the width is chosen for ρ ≈ 0.8).
        let aspect = p.height / p.width;
        assert!(
            (0.8..=1.25).contains(&aspect),
            "seed {seed}: H/W = {aspect}"
        );
    }
}

#[test]
fn the_same_seed_gives_the_same_deposit() {
    let a = deposit_n(2000, 5);
    let b = deposit_n(2000, 5);
    let bits = |p: &DiskPacking| {
        let mut v: Vec<u64> = p
            .centres
            .iter()
            .flat_map(|c| [c.x.to_bits(), c.y.to_bits()])
            .collect();
        v.extend(p.radii.iter().map(|r| r.to_bits()));
        v.push(p.width.to_bits());
        v.push(p.height.to_bits());
        v
    };
    assert_eq!(bits(&a), bits(&b));
    let c = deposit_n(2000, 6);
    assert_ne!(bits(&a), bits(&c));
}

/// Points of a placed outline: segment ends and, on arcs, 64 points per arc.
fn outline_points(start: Vec2, segments: &[Segment]) -> Vec<Vec2> {
    let mut v = vec![start];
    for s in segments {
        match *s {
            Segment::Line { to } => v.push(to),
            Segment::Arc {
                centre,
                radius,
                start,
                sweep,
            } => {
                for k in 0..=64 {
                    let t = start + sweep * k as Real / 64.0;
                    v.push(centre + radius * Vec2::new(t.cos(), t.sin()));
                }
            }
        }
    }
    v
}

#[test]
fn inscribed_shapes_fit_their_disks() {
    let reference = deposit_n(2000, 11);
    let cases = [
        (Family::Disk, 0.0),
        (Family::Trimer, 0.3),
        (Family::Trimer, 0.5),
        (Family::RoundedRectangle, 0.7),
        (Family::TruncatedTriangle, 0.5),
        (Family::ElongatedHexagon, ETA0),
        (Family::ElongatedHexagon, 0.8),
    ];
    for (f, eta) in cases {
        let p = inscribe(&reference, f, eta, 9).unwrap();
        assert_eq!(p.shapes.len(), reference.len());
        assert_eq!(p.centres, reference.centres);
        assert_eq!((p.width, p.height), (reference.width, reference.height));
        for i in 0..p.shapes.len() {
            let (shape, c, r) = (&p.shapes[i], p.centres[i], reference.radii[i]);
            assert_eq!(shape.family(), f);
            assert_eq!(shape.eta(), eta);
            assert_eq!(shape.circumradius(), r);
            let t = p.angles[i];
            assert!((0.0..2.0 * PI).contains(&t), "{f}: orientation {t}");
            let o = shape.outline().placed(c, t);
            let pts = outline_points(o.start, &o.segments);
            let far = pts.iter().map(|q| (q - c).norm()).fold(0.0, Real::max);
            // Inside the disk, and touching it (the disk is the circumscribed circle).
            assert!(
                far <= r * (1.0 + 1e-12),
                "{f}: particle {i} leaves its disk ({far} > {r})"
            );
            assert!(
                far >= r * (1.0 - 1e-3),
                "{f}: particle {i} does not reach its disk"
            );
        }
        // Packing fraction of the shapes = that of the disks scaled by ν.
        let nu = p.shapes[0].nu();
        let want = nu * reference.packing_fraction();
        assert!((p.packing_fraction() - want).abs() < 1e-12, "{f}");
        // Orientations: reproducible from the seed, different for another seed, and
        // spread over [0, 2π) (mean of a uniform ≈ π, within 4 σ = 4·π/√(3·2000)).
        let again = inscribe(&reference, f, eta, 9).unwrap();
        let bits = |v: &[Real]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&p.angles), bits(&again.angles));
        let other = inscribe(&reference, f, eta, 10).unwrap();
        assert_ne!(bits(&p.angles), bits(&other.angles));
        let mean = p.angles.iter().sum::<Real>() / p.angles.len() as Real;
        assert!(
            (mean - PI).abs() < 4.0 * PI / (3.0 * 2000.0 as Real).sqrt(),
            "{mean}"
        );
    }
    // A bad η is refused by the inscription too.
    assert!(inscribe(&reference, Family::TruncatedTriangle, 0.05, 1).is_err());
}
