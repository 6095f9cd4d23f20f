//! RNG streams derived from a scene's master seed, one per job (alpha, trajectory), so results
//! do not depend on how jobs are spread over threads.

/// FNV-1a key hash (one implementation, in `haff-numerics`).
pub use haff_numerics::seeding::key_hash;
use haff_numerics::seeding::splitmix64;

/// The seed of the stream at `path` (e.g. `[alpha index, trajectory]`) below `master`.
/// Each level is injective in its index for a fixed parent (an odd multiplier, then the
/// bijective mixer), so sibling streams never share a seed.
pub fn stream_seed(master: u64, path: &[u64]) -> u64 {
    path.iter().fold(splitmix64(master), |acc, &index| {
        splitmix64(acc ^ index.wrapping_add(1).wrapping_mul(0xD6E8_FEB8_6659_FD93))
    })
}

/// The seed of trajectory `trajectory` of the sweep point `point_key` (e.g.
/// [`crate::md_run::md_point_key`]) below the scene's `master` seed. It depends on nothing
/// else: adding alphas, densities or trajectories to a scene never changes the others.
pub fn trajectory_seed(master: u64, point_key: &str, trajectory: usize) -> u64 {
    stream_seed(master, &[key_hash(point_key), trajectory as u64])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_differ_by_path_and_master() {
        let mut seen = std::collections::HashSet::new();
        for master in 0..4 {
            for a in 0..8 {
                for t in 0..32 {
                    assert!(seen.insert(stream_seed(master, &[a, t])));
                }
            }
        }
        assert_ne!(stream_seed(1, &[0, 1]), stream_seed(1, &[1, 0]));
    }

    /// FNV-1a's published test vectors (the hash must never change: seeds derive from it).
    #[test]
    fn key_hash_is_fnv1a() {
        assert_eq!(key_hash(""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(key_hash("a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(key_hash("foobar"), 0x8594_4171_f739_67e8);
    }
}
