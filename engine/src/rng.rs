//! Named random-number streams.
//!
//! Every random draw of an episode comes from a stream named by a string and an index
//! (`("demand", group)`, `("gpt_on_device", drone << 32 | call)`, `("rl_explore", episode)`,
//! ...; the crate docs list them all). A stream's seed is a fixed function of the scenario
//! seed, the name and the index, so
//!
//! - two policies run on the same seed see the same customers (common random numbers), and
//! - adding a drone or a customer group does not change the draws of the others.
//!
//! Derivation: the name is hashed with 64-bit FNV-1a; the seed, the name hash and the index are
//! mixed with SplitMix64 into a 128-bit state for `Pcg64Mcg`. This is part of the determinism
//! contract: changing it changes every result.

use rand_pcg::Pcg64Mcg;

/// The generator behind every stream.
pub type StreamRng = Pcg64Mcg;

/// 64-bit FNV-1a of `bytes`.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// One SplitMix64 step: a well-mixed function of `x`.
pub fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The 64-bit seed of stream (`name`, `index`) under `root_seed`.
pub fn stream_seed(root_seed: u64, name: &str, index: u64) -> u64 {
    splitmix64(splitmix64(root_seed ^ fnv1a64(name.as_bytes())) ^ splitmix64(index))
}

/// The generator of stream (`name`, `index`) under `root_seed`.
pub fn stream(root_seed: u64, name: &str, index: u64) -> StreamRng {
    let s = stream_seed(root_seed, name, index);
    let state = ((splitmix64(s) as u128) << 64) | splitmix64(s ^ 0x5851_f42d_4c95_7f2d) as u128;
    Pcg64Mcg::new(state | 1)
}

/// A uniform draw in [0, 1) from the top 53 bits of one 64-bit output.
#[inline]
pub fn unit_f64(rng: &mut StreamRng) -> f64 {
    use rand_core::Rng;
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// An exponential draw with mean `mean` (> 0), by inversion.
#[inline]
pub fn exponential(rng: &mut StreamRng, mean: f64) -> f64 {
    -mean * (1.0 - unit_f64(rng)).ln()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_core::Rng;

    #[test]
    fn streams_are_stable_and_distinct() {
        let mut s1 = stream(7, "demand", 0);
        let mut s1b = stream(7, "demand", 0);
        let mut s2 = stream(7, "demand", 1);
        let mut s3 = stream(7, "drone", 0);
        let x = s1.next_u64();
        assert_eq!(x, s1b.next_u64());
        assert_ne!(x, s2.next_u64());
        assert_ne!(x, s3.next_u64());
        assert_ne!(stream_seed(7, "demand", 0), stream_seed(8, "demand", 0));
    }

    const PINNED_DEMAND_SEED: u64 = 0x0624_7e4d_78ce_c481;
    const PINNED_DEMAND_FIRST: u64 = 0x87ee_a577_a695_0093;

    #[test]
    fn known_value_pins_the_derivation() {
        // Changing the derivation changes every result; these pins make that visible.
        assert_eq!(fnv1a64(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(stream_seed(1, "demand", 0), PINNED_DEMAND_SEED);
        assert_eq!(stream(1, "demand", 0).next_u64(), PINNED_DEMAND_FIRST);
    }

    #[test]
    fn unit_draws_are_in_range() {
        let mut r = stream(3, "x", 0);
        for _ in 0..10_000 {
            let u = unit_f64(&mut r);
            assert!((0.0..1.0).contains(&u));
            assert!(exponential(&mut r, 2.0) >= 0.0);
        }
    }
}
