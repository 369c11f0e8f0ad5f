//! The deterministic state hash: 64-bit FNV-1a over the postcard bytes of the state.

use crate::contact::ContactSet;
use crate::world::World;

/// A 64-bit FNV-1a hasher that postcard can write into (no allocation, a fixed byte
/// order: the hash depends on the values only, never on addresses or iteration order).
#[derive(Clone, Copy, Debug)]
pub struct Fnv1a(pub u64);

impl Fnv1a {
    /// FNV-1a 64-bit offset basis.
    pub const OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
    /// FNV-1a 64-bit prime.
    pub const PRIME: u64 = 0x0000_0100_0000_01b3;

    /// A hasher at the offset basis.
    pub fn new() -> Fnv1a {
        Fnv1a(Self::OFFSET)
    }

    /// Feeds bytes.
    #[inline]
    pub fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 ^ b as u64).wrapping_mul(Self::PRIME);
        }
    }
}

impl Default for Fnv1a {
    fn default() -> Self {
        Fnv1a::new()
    }
}

impl Extend<u8> for Fnv1a {
    fn extend<I: IntoIterator<Item = u8>>(&mut self, iter: I) {
        for b in iter {
            self.0 = (self.0 ^ b as u64).wrapping_mul(Self::PRIME);
        }
    }
}

impl<'a> Extend<&'a u8> for Fnv1a {
    fn extend<I: IntoIterator<Item = &'a u8>>(&mut self, iter: I) {
        for &b in iter {
            self.0 = (self.0 ^ b as u64).wrapping_mul(Self::PRIME);
        }
    }
}

/// The hash of a state: FNV-1a over the postcard encoding of `(world, contacts)`.
///
/// Every f64 enters by its bits (so `0.0` and `-0.0` differ, as they may in a
/// trajectory), arrays in index order, contact points in key order. Two states with
/// equal hashes are, for verification purposes, the same state.
pub fn state_hash(world: &World, contacts: &ContactSet) -> u64 {
    match postcard::to_extend(&(world, contacts), Fnv1a::new()) {
        Ok(h) => h.0,
        // The state types are plain data with derived `Serialize`: postcard cannot fail
        // on them (it fails only on `collect_str`-style or unsized sequences).
        Err(_) => unreachable!("postcard cannot fail on World and ContactSet"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv1a_known_values() {
        // Reference values of 64-bit FNV-1a.
        let mut h = Fnv1a::new();
        h.write(b"");
        assert_eq!(h.0, 0xcbf2_9ce4_8422_2325);
        let mut h = Fnv1a::new();
        h.write(b"a");
        assert_eq!(h.0, 0xaf63_dc4c_8601_ec8c);
        let mut h = Fnv1a::new();
        h.write(b"foobar");
        assert_eq!(h.0, 0x8594_4171_f739_67e8);
    }

    #[test]
    fn extend_matches_write() {
        let mut a = Fnv1a::new();
        a.write(b"grains");
        let mut b = Fnv1a::new();
        b.extend(b"grains".iter().copied());
        assert_eq!(a.0, b.0);
    }
}
