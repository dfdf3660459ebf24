//! What one [`Transport`] step reports: +1.0 exactly once per sub-goal reached, a spent budget
//! as a truncation, and the buildings runner's wall mask without a replanner (no
//! decomposition).

use tsd_sim::{
    run_transport_with, EndReason, EnvConfig, FailureCause, GreedyPusher, Policy, PushEnv,
    RunnerConfig, Transport, Vec2,
};

/// Always the same action.
struct Constant(usize);

impl Policy for Constant {
    fn act(&mut self, _obs: &[f32]) -> usize {
        self.0
    }
}

/// A box at (2, 4) in the 8 m SLE, the robot behind it, facing +x.
fn pushing_start() -> PushEnv {
    let mut env = PushEnv::sle(8.0, EnvConfig::default()).unwrap();
    env.set_state(
        Vec2::new(2.0, 4.0),
        0.0,
        Vec2::new(1.4, 4.0),
        0.0,
        Vec2::new(3.5, 4.0),
    )
    .unwrap();
    env
}

#[test]
fn the_reward_pays_one_once_for_each_subgoal_reached() {
    let subgoals = [
        Vec2::new(3.5, 4.0),
        Vec2::new(5.0, 4.0),
        Vec2::new(6.3, 4.0),
    ];
    // The default ε_s (0.5 m, beyond the env's 0.25 m success radius) and a smaller one
    // (the env alone would pay on every step the box spends within 0.25 m).
    for radius in [0.5, 0.2] {
        let mut env = pushing_start();
        let cfg = RunnerConfig {
            subgoal_radius_m: radius,
            ..RunnerConfig::default()
        };
        let mut t = Transport::new(&mut env, &subgoals, &[], &cfg).unwrap();
        let mut pusher = GreedyPusher::new(env.config().n_rays);
        let (mut paid, mut reached) = (0usize, 0usize);
        while !t.is_done() {
            let k = t.subgoal_index();
            let a = pusher.act(env.obs());
            let s = t.step(&mut env, a).unwrap();
            let passed = t.subgoal_index() - k + usize::from(s.success);
            if passed > 0 {
                assert_eq!(s.reward, passed as f32, "radius {radius}: {passed} reached");
                paid += passed;
            } else {
                assert!(
                    s.reward < 0.5,
                    "radius {radius}: {} paid, none reached",
                    s.reward
                );
            }
            reached += passed;
        }
        let out = t.finish(&mut env);
        assert!(
            reached >= 2,
            "radius {radius}: {reached} sub-goals reached: {out:?}"
        );
        assert_eq!(reached, out.subgoals_reached);
        assert_eq!(paid, reached, "radius {radius}: +1 paid {paid} times");
    }
}

#[test]
fn a_spent_budget_ends_the_step_as_truncated() {
    let mut env = pushing_start();
    let cfg = RunnerConfig {
        budget_per_subgoal: 5,
        ..RunnerConfig::default()
    };
    let mut t = Transport::new(&mut env, &[Vec2::new(6.0, 6.0)], &[], &cfg).unwrap();
    let mut last = None;
    while !t.is_done() {
        last = Some(t.step(&mut env, 3).unwrap());
    }
    let s = last.unwrap();
    assert_eq!(s.failure, Some(FailureCause::Budget));
    assert_eq!(
        s.info.end,
        EndReason::Truncated,
        "a spent budget is a truncation"
    );
}

#[test]
fn the_buildings_runner_masks_walls_without_a_replanner() {
    let mut env = PushEnv::sle(8.0, EnvConfig::default()).unwrap();
    env.set_state(
        Vec2::new(5.0, 4.0),
        0.0,
        Vec2::new(1.0, 4.0),
        std::f32::consts::PI,
        Vec2::new(7.0, 7.0),
    )
    .unwrap();
    let cfg = RunnerConfig {
        budget_per_subgoal: 100,
        ..RunnerConfig::buildings()
    };
    // No replanner (no decomposition): the mask still turns "forward" away from the wall.
    let goal = Vec2::new(7.0, 7.0);
    let out = run_transport_with(&mut env, &[goal], &[], None, &mut Constant(0), &cfg).unwrap();
    assert_eq!(
        out.failure,
        Some(FailureCause::Budget),
        "the masked robot should spend its budget, not collide: {out:?}"
    );
    assert!(out.masked_steps > 0, "no step was masked");
    assert!(env.world().robot_wall_gap() > 0.0);
}
