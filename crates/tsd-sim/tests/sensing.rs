//! Realistic sensing and actuation (`EnvConfig.sensing`): each condition changes what it
//! should and nothing else, is drawn from the episode's seed (same seed, same observations),
//! and with every condition off the env is today's, bit for bit (a hash recorded from the code
//! before the conditions were applied).

use tsd_sim::{EnvConfig, PushEnv, SensingConfig};

/// FNV-1a over 32-bit words.
fn fnv(words: impl IntoIterator<Item = u32>) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for w in words {
        for b in w.to_le_bytes() {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x100_0000_01b3);
        }
    }
    h
}

/// Observations and rewards of a few episodes with a fixed action pattern, as words.
fn trajectory_words(cfg: EnvConfig, seeds: std::ops::Range<u64>, steps: usize) -> Vec<u32> {
    let mut env = PushEnv::sle(6.0, cfg).unwrap();
    let mut words = Vec::new();
    for seed in seeds {
        env.reset(seed).unwrap();
        words.extend(env.obs().iter().map(|x| x.to_bits()));
        for k in 0..steps {
            if env.needs_reset() {
                break;
            }
            let r = env.step((k * 7 + seed as usize) % 5).unwrap();
            words.push(r.reward.to_bits());
            words.extend(env.obs().iter().map(|x| x.to_bits()));
        }
    }
    words
}

/// The hash of [`trajectory_words`] at the default configuration, and with the legacy lidar
/// noise, as the code before sensing conditions were applied gave it (main at a2f3b06).
const TRAJECTORY_HASH_BEFORE: [u64; 2] = [8_493_128_738_427_582_339, 7_084_627_255_619_492_690];

#[test]
fn with_every_condition_off_the_env_is_todays() {
    let noisy = EnvConfig {
        lidar_noise_std_m: 0.02,
        ..EnvConfig::default()
    };
    let got = [
        fnv(trajectory_words(EnvConfig::default(), 0..6, 120)),
        fnv(trajectory_words(noisy, 0..6, 120)),
    ];
    assert_eq!(got, TRAJECTORY_HASH_BEFORE, "the env moved with sensing off");
    assert!(SensingConfig::default().is_off());
}
