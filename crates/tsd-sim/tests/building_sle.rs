//! The SLE's building regime: every reset places the box, the robot and the goal in the free
//! space of a valid layout, deterministically from the seed, with the paper's observation; the
//! empty regime is the paper's SLE, unchanged.

use tsd_sim::{EnvConfig, PushEnv, SleRegime};

fn env(size: f32, regime: SleRegime) -> PushEnv {
    PushEnv::sle(
        size,
        EnvConfig {
            sle_regime: regime,
            ..EnvConfig::default()
        },
    )
    .unwrap()
}

#[test]
fn building_resets_place_everything_in_the_free_space_of_varied_layouts() {
    for size in [6.0f32, 8.0, 12.0] {
        let mut e = env(size, SleRegime::Buildings);
        let mut layouts = std::collections::HashSet::new();
        for seed in 0..150u64 {
            e.reset(seed).unwrap();
            let info = e.info();
            let map = e.map();
            assert!(
                map.is_free(info.box_pos),
                "L {size} seed {seed}: box not free"
            );
            assert!(
                map.is_free(info.robot_pos),
                "L {size} seed {seed}: robot not free"
            );
            assert!(
                map.is_free(info.goal),
                "L {size} seed {seed}: goal not free"
            );
            assert!(
                map.distance_to_walls(info.robot_pos)
                    > e.config().physics.robot_footprint.circumradius(),
                "L {size} seed {seed}: the robot overlaps a wall"
            );
            assert!(
                e.obs().iter().all(|x| x.is_finite()),
                "a NaN in the observation"
            );
            assert_eq!(e.obs().len(), 32, "the observation is the paper's");
            layouts.insert((map.boundary.points().len(), map.obstacles.len()));
        }
        assert!(
            layouts.len() >= 4,
            "L {size}: only {} layouts seen",
            layouts.len()
        );
    }
}

#[test]
fn the_same_seed_gives_the_same_building_episode_and_the_empty_regime_is_the_paper_sle() {
    let mut a = env(8.0, SleRegime::Buildings);
    let mut b = env(8.0, SleRegime::Buildings);
    for seed in [3u64, 17, 99] {
        a.reset(seed).unwrap();
        b.reset(seed).unwrap();
        assert_eq!(
            a.obs(),
            b.obs(),
            "seed {seed}: different first observations"
        );
        for _ in 0..20 {
            if a.needs_reset() {
                break;
            }
            let ra = a.step(1).unwrap();
            let rb = b.step(1).unwrap();
            assert_eq!(ra.reward, rb.reward);
            assert_eq!(a.obs(), b.obs());
        }
    }
    let mut p = env(8.0, SleRegime::Empty);
    let mut q = PushEnv::sle(8.0, EnvConfig::default()).unwrap();
    for seed in 0..5u64 {
        p.reset(seed).unwrap();
        q.reset(seed).unwrap();
        assert_eq!(
            p.obs(),
            q.obs(),
            "the empty regime differs from the default SLE"
        );
        assert_eq!(p.map().boundary.points().len(), 4);
    }
}
