//! Numeric types shared by every layer: `Real`, 2D vectors, rotations and 2×2 tensors,
//! and the seeded random number generator.
//!
//! Everything above this module speaks these types (nalgebra's). This module does
//! not know about shapes, bodies or contacts; when parry is used for a general
//! narrow-phase routine, the conversion to its own types happens here and nowhere else.

/// Floating-point type of every physical quantity. Double precision: jammed packings
/// have overlaps and gaps many orders of magnitude below the particle size.
pub type Real = f64;

/// A 2D vector (position, velocity, force, branch vector).
pub type Vec2 = nalgebra::Vector2<Real>;

/// A symmetric or general 2×2 tensor (stress, fabric, strain rate).
pub type Tensor2 = nalgebra::Matrix2<Real>;

/// π in `Real`.
pub const PI: Real = std::f64::consts::PI;

/// The scalar 2D cross product `a.x b.y − a.y b.x` (the z-component of `a × b`).
#[inline(always)]
pub fn cross(a: Vec2, b: Vec2) -> Real {
    a.x * b.y - a.y * b.x
}

/// The vector rotated by +90°: `(−v.y, v.x)`. `perp(n)` is the tangent of a contact
/// frame whose normal is `n`.
#[inline(always)]
pub fn perp(v: Vec2) -> Vec2 {
    Vec2::new(-v.y, v.x)
}

/// `ω × r` for an angular velocity `ω` (rad/time) about the z axis.
#[inline(always)]
pub fn cross_scalar(w: Real, r: Vec2) -> Vec2 {
    Vec2::new(-w * r.y, w * r.x)
}

/// `v` rotated by the angle whose cosine and sine are `c` and `s`.
#[inline(always)]
pub fn rotate_cs(v: Vec2, c: Real, s: Real) -> Vec2 {
    Vec2::new(c * v.x - s * v.y, s * v.x + c * v.y)
}

/// `v` rotated by `angle` radians (counter-clockwise).
#[inline]
pub fn rotate(v: Vec2, angle: Real) -> Vec2 {
    let (s, c) = angle.sin_cos();
    rotate_cs(v, c, s)
}

/// The principal values `(λ1, λ2)`, `λ1 ≥ λ2`, of the symmetric part of a 2×2 tensor.
pub fn principal_values(t: &Tensor2) -> (Real, Real) {
    let a = t[(0, 0)];
    let d = t[(1, 1)];
    let b = 0.5 * (t[(0, 1)] + t[(1, 0)]);
    let mean = 0.5 * (a + d);
    let radius = (0.25 * (a - d) * (a - d) + b * b).sqrt();
    (mean + radius, mean - radius)
}

/// The seeded random number generator used for every random draw of the program
/// (PCG-64: small, fast, serialisable, and stable across platforms and versions).
pub type Rng64 = rand_pcg::Pcg64;

/// An RNG from a seed, and a stream number so that independent draws (radii,
/// orientations) do not depend on each other's count.
pub fn rng(seed: u64, stream: u64) -> Rng64 {
    use rand::{Rng, SeedableRng};
    let mut base = Rng64::seed_from_u64(seed);
    let mut key = [0u8; 32];
    base.fill(&mut key[..]);
    key[31] ^= stream as u8;
    key[30] ^= (stream >> 8) as u8;
    Rng64::from_seed(key)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_and_cross_agree() {
        let v = Vec2::new(1.0, 0.0);
        let r = rotate(v, PI / 2.0);
        assert!((r - Vec2::new(0.0, 1.0)).norm() < 1e-15);
        assert_eq!(cross(Vec2::x(), Vec2::y()), 1.0);
        assert_eq!(perp(Vec2::x()), Vec2::y());
        assert_eq!(cross_scalar(1.0, Vec2::x()), Vec2::y());
    }

    #[test]
    fn principal_values_of_a_rotated_diagonal_tensor() {
        let (s, c) = 0.3f64.sin_cos();
        let q = Tensor2::new(c, -s, s, c);
        let t = q * Tensor2::new(3.0, 0.0, 0.0, 1.0) * q.transpose();
        let (l1, l2) = principal_values(&t);
        assert!((l1 - 3.0).abs() < 1e-14 && (l2 - 1.0).abs() < 1e-14);
    }
}
