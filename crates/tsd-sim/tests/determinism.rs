//! Determinism and the SLE's reset distribution.

use tsd_sim::{EnvConfig, PushEnv, Vec2};

fn rollout(env: &mut PushEnv, seed: u64, steps: usize) -> Vec<(Vec<f32>, f32, bool)> {
    let mut out = vec![(env.reset(seed).unwrap().to_vec(), 0.0, false)];
    for i in 0..steps {
        let r = env.step((i * 7 + i / 3) % 5).unwrap();
        out.push((env.obs().to_vec(), r.reward, r.terminated || r.truncated));
        if r.terminated || r.truncated {
            break;
        }
    }
    out
}

#[test]
fn the_same_seed_gives_the_same_trajectory_step_for_step() {
    let mut a = PushEnv::sle(6.0, EnvConfig::default()).unwrap();
    let mut b = PushEnv::sle(6.0, EnvConfig::default()).unwrap();
    // b first runs other episodes: history must not matter.
    rollout(&mut b, 99, 300);
    rollout(&mut b, 98, 300);
    for seed in [0, 1, 42] {
        let ra = rollout(&mut a, seed, 300);
        let rb = rollout(&mut b, seed, 300);
        assert_eq!(ra.len(), rb.len(), "seed {seed}: episode lengths differ");
        for (t, (x, y)) in ra.iter().zip(&rb).enumerate() {
            assert_eq!(x, y, "seed {seed}: step {t} differs");
        }
    }
    let r0 = rollout(&mut a, 0, 10);
    let r1 = rollout(&mut a, 1, 10);
    assert_ne!(r0[0].0, r1[0].0, "different seeds give different starts");
}

#[test]
fn sle_placements_satisfy_their_constraints_over_many_seeds() {
    for size in [6.0f32, 8.0, 12.0] {
        let mut env = PushEnv::sle(size, EnvConfig::default()).unwrap();
        let mut min_box = f32::INFINITY;
        let mut max_box = f32::NEG_INFINITY;
        for seed in 0..1000 {
            env.reset(seed).unwrap();
            let i = env.info();
            let wall = |p: Vec2| p.x.min(p.y).min(size - p.x).min(size - p.y);
            assert!(
                wall(i.box_pos) >= 0.6 - 1e-5,
                "L={size} seed {seed}: box {:?}",
                i.box_pos
            );
            assert!(
                (0.4 - 1e-5..=1.0 + 1e-5).contains(&i.d_ro_m),
                "L={size} seed {seed}: d_ro {}",
                i.d_ro_m
            );
            assert!(
                wall(i.robot_pos) >= 0.105,
                "L={size} seed {seed}: robot {:?} in a wall",
                i.robot_pos
            );
            assert!(
                wall(i.goal) >= 0.5 - 1e-5,
                "L={size} seed {seed}: goal {:?}",
                i.goal
            );
            assert!(
                i.d_og_m >= 1.0 - 1e-5,
                "L={size} seed {seed}: goal {} m from the box",
                i.d_og_m
            );
            assert!(i.box_yaw_rad.abs() <= std::f32::consts::PI + 1e-5);
            min_box = min_box.min(i.box_pos.x);
            max_box = max_box.max(i.box_pos.x);
        }
        assert!(
            min_box < 0.8 && max_box > size - 0.8,
            "L={size}: the box covers the square ({min_box}..{max_box})"
        );
    }
}
