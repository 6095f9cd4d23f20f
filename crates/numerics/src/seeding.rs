//! Seed mixing: the SplitMix64 generator/finaliser and the FNV-1a hash of key text. Every RNG
//! stream of haff (MD trajectories, DSMC particle blocks) is seeded through these, so they are
//! fixed for ever: changing one changes every result.

/// The SplitMix64 increment, `2^64 / golden ratio` (Steele, Lea & Flood, "Fast splittable
/// pseudorandom number generators", OOPSLA 2014).
const GOLDEN_GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

/// One SplitMix64 step (Steele, Lea & Flood 2014): advances `state` by the golden-ratio
/// increment and returns the mixed value (a bijection of the new state).
#[inline]
pub fn splitmix64_next(state: &mut u64) -> u64 {
    *state = state.wrapping_add(GOLDEN_GAMMA);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// SplitMix64 as a bijective 64-bit mixer: the output of one step from state `z`
/// (`splitmix64_next` on a copy of `z`).
#[inline]
pub fn splitmix64(z: u64) -> u64 {
    let mut state = z;
    splitmix64_next(&mut state)
}

/// FNV-1a, 64 bit (Fowler, Noll, Vo): a stable hash of a key text, fixed for ever (unlike
/// `std`'s hasher), so that a seed derived from it never changes between builds.
pub fn key_hash(key: &str) -> u64 {
    key.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The reference outputs of SplitMix64 seeded with 1234567 (the first five values of
    /// Vigna's `splitmix64.c`, as used to seed the xoshiro generators).
    #[test]
    fn splitmix64_matches_the_reference_sequence() {
        let mut state = 1_234_567u64;
        let got: Vec<u64> = (0..5).map(|_| splitmix64_next(&mut state)).collect();
        assert_eq!(
            got,
            [
                6_457_827_717_110_365_317,
                3_203_168_211_198_807_973,
                9_817_491_932_198_370_423,
                4_593_380_528_125_082_431,
                16_408_922_859_458_223_821
            ]
        );
        assert_eq!(splitmix64(1_234_567), got[0]);
    }

    /// FNV-1a's published test vectors.
    #[test]
    fn key_hash_is_fnv1a() {
        assert_eq!(key_hash(""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(key_hash("a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(key_hash("foobar"), 0x8594_4171_f739_67e8);
    }
}
