//! The seeds of a training run's episodes: training episode k uses [`train_seed`]`(seed, k)`
//! (top bit set); evaluation round r uses seeds [`EVAL_SEED_BASE`]` + r·eval_episodes + j`,
//! the final test [`TEST_SEED_BASE`]` + j`, so the three never overlap and evaluations are
//! always on fresh episodes.

/// First seed of the evaluation episodes.
pub const EVAL_SEED_BASE: u64 = 1_000_000;
/// First seed of the final test episodes.
pub const TEST_SEED_BASE: u64 = 2_000_000;

/// SplitMix64: a well-mixed 64-bit function of `x`.
pub(crate) fn splitmix64(mut x: u64) -> u64 {
    x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    x ^ (x >> 31)
}

/// The reset seed of training episode `k` of a run seeded `seed` (top bit set, so it never
/// equals an evaluation or test seed).
pub fn train_seed(seed: u64, k: u64) -> u64 {
    splitmix64(splitmix64(seed) ^ k) | (1 << 63)
}

/// Whether the training episode of seed `seed` acts greedily, for a share `share` of the
/// episodes (`DqnConfig::greedy_episodes`): a function of the seed alone, so resuming keeps it.
pub(crate) fn greedy_episode(share: f32, seed: u64) -> bool {
    // Uniform in [0, 1) from the seed's hash; not computed at all when the share is 0.
    share > 0.0
        && ((splitmix64(seed ^ 0x6772_6565_6479_2121) >> 11) as f64 / (1u64 << 53) as f64)
            < f64::from(share)
}

#[cfg(test)]
mod greedy_episode_tests {
    use super::greedy_episode;

    #[test]
    fn the_greedy_share_of_training_episodes_is_the_configured_one() {
        for share in [0.0f32, 0.1, 0.25, 0.5, 0.9] {
            let n = 100_000u64;
            let greedy = (0..n)
                .filter(|&k| greedy_episode(share, super::train_seed(7, k)))
                .count() as f64;
            let got = greedy / n as f64;
            assert!(
                (got - f64::from(share)).abs() < 0.01,
                "share {share}: {got} of the episodes acted greedily"
            );
        }
    }
}
