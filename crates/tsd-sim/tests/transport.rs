//! The step-by-step [`Transport`] and the buildings runner: `run_transport` is a loop over
//! `Transport`, the paper's runner is unchanged by it, masking keeps a robot off the walls, and
//! recovery plans again when the box stalls.

use std::sync::Arc;

use tsd_decomp::{decompose, DecompConfig, Map, SubgoalRole};
use tsd_sim::{
    run_transport, run_transport_with, EnvConfig, FailureCause, GreedyPusher, Policy, PushEnv,
    Replanner, RunnerConfig, Transport, Vec2,
};

/// Always the same action.
struct Constant(usize);

impl Policy for Constant {
    fn act(&mut self, _obs: &[f32]) -> usize {
        self.0
    }
}

fn corridor_env() -> (PushEnv, Map) {
    let map = Map::bundled("corridor").unwrap();
    let env = PushEnv::on_map(map.clone(), EnvConfig::default()).unwrap();
    (env, map)
}

#[test]
fn stepping_a_transport_by_hand_gives_what_run_transport_gives() {
    let (mut env, map) = corridor_env();
    let t = map.task.unwrap();
    let plan = decompose(&map, t.box_start, t.goal, &DecompConfig::paper(8.0, 2.0)).unwrap();
    let subgoals = plan.subgoal_points();
    let cfg = RunnerConfig::default();
    let n_rays = env.config().n_rays;
    for seed in 0..3u64 {
        env.place_for_transport(t.box_start, subgoals[0], seed)
            .unwrap();
        let a = run_transport(&mut env, &subgoals, &mut GreedyPusher::new(n_rays), &cfg).unwrap();
        env.place_for_transport(t.box_start, subgoals[0], seed)
            .unwrap();
        let mut tr = Transport::new(&mut env, &subgoals, &[], &cfg).unwrap();
        let mut policy = GreedyPusher::new(n_rays);
        let mut steps = 0u64;
        while !tr.is_done() {
            let a = policy.act(env.obs());
            let s = tr.step(&mut env, a).unwrap();
            steps += 1;
            assert_eq!(
                s.done,
                tr.is_done(),
                "the step's done flag is the transport's"
            );
        }
        let b = tr.finish(&mut env);
        assert_eq!(a, b, "seed {seed}: the loop and the steps differ");
        assert_eq!(steps, b.steps, "steps are counted once each");
        assert_eq!(
            env.step_limit(),
            Some(1000),
            "the env's step limit is restored"
        );
    }
}

#[test]
fn a_finished_transport_refuses_another_step() {
    let mut env = PushEnv::sle(8.0, EnvConfig::default()).unwrap();
    env.set_state(
        Vec2::new(5.0, 4.0),
        0.0,
        Vec2::new(1.0, 4.0),
        std::f32::consts::PI,
        Vec2::new(7.0, 7.0),
    )
    .unwrap();
    let cfg = RunnerConfig::default();
    let mut tr = Transport::new(&mut env, &[Vec2::new(7.0, 7.0)], &[], &cfg).unwrap();
    while !tr.is_done() {
        tr.step(&mut env, 0).unwrap();
    }
    assert!(
        tr.step(&mut env, 0).is_err(),
        "a step after the end is an error"
    );
    let out = tr.finish(&mut env);
    assert_eq!(out.failure, Some(FailureCause::Collision));
    let wrong_roles = Transport::new(
        &mut env,
        &[Vec2::new(7.0, 7.0)],
        &[SubgoalRole::Path, SubgoalRole::Path],
        &cfg,
    );
    assert!(wrong_roles.is_err(), "roles of another length are refused");
}

#[test]
fn masking_keeps_a_robot_driving_at_a_wall_from_touching_it() {
    let map = Map::square(8.0);
    let mut env = PushEnv::on_map(map.clone(), EnvConfig::default()).unwrap();
    env.set_state(
        Vec2::new(5.0, 4.0),
        0.0,
        Vec2::new(1.0, 4.0),
        std::f32::consts::PI,
        Vec2::new(7.0, 7.0),
    )
    .unwrap();
    let goal = Vec2::new(7.0, 7.0);
    let rp = Arc::new(Replanner::new(&map, &DecompConfig::new(8.0, 4.0), goal).unwrap());
    let cfg = RunnerConfig {
        budget_per_subgoal: 100,
        recovery: false,
        ..RunnerConfig::buildings()
    };
    // Always "forward": the mask must turn it into a turn before the wall.
    let out = run_transport_with(&mut env, &[goal], &[], Some(rp), &mut Constant(0), &cfg).unwrap();
    assert_eq!(
        out.failure,
        Some(FailureCause::Budget),
        "the masked robot should spend its budget, not collide: {out:?}"
    );
    assert!(out.masked_steps > 0, "no step was masked");
    let gap = env.world().robot_wall_gap();
    assert!(gap > 0.0, "the robot ended {gap} m from the wall");
}

#[test]
fn recovery_plans_again_when_the_box_stalls() {
    let map = Map::square(8.0);
    let mut env = PushEnv::on_map(map.clone(), EnvConfig::default()).unwrap();
    env.set_state(
        Vec2::new(4.0, 4.0),
        0.0,
        Vec2::new(3.0, 4.0),
        0.0,
        Vec2::new(6.5, 6.5),
    )
    .unwrap();
    let goal = Vec2::new(6.5, 6.5);
    let rp = Arc::new(Replanner::new(&map, &DecompConfig::new(8.0, 4.0), goal).unwrap());
    let cfg = RunnerConfig {
        stall_steps: 50,
        budget_per_subgoal: 400,
        ..RunnerConfig::buildings()
    };
    // Spinning in place never moves the box: every 50 steps is a stall.
    let out = run_transport_with(&mut env, &[goal], &[], Some(rp), &mut Constant(3), &cfg).unwrap();
    assert!(!out.success);
    assert!(out.replans >= 2, "only {} re-plans", out.replans);
    assert!(
        out.steps <= 400,
        "the total budget of the first plan (400 steps) was exceeded: {}",
        out.steps
    );
}
