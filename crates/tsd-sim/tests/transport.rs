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

/// A stalled transport in an 8 m square: the box at (4, 4), the robot at (3, 4) facing +x,
/// the goal at (6.5, 6.5). A policy that spins in place never moves the box.
fn stalled_square() -> (PushEnv, Vec2, Arc<Replanner>) {
    let map = Map::square(8.0);
    let mut env = PushEnv::on_map(map.clone(), EnvConfig::default()).unwrap();
    let goal = Vec2::new(6.5, 6.5);
    env.set_state(Vec2::new(4.0, 4.0), 0.0, Vec2::new(3.0, 4.0), 0.0, goal)
        .unwrap();
    let rp = Arc::new(Replanner::new(&map, &DecompConfig::new(8.0, 4.0), goal).unwrap());
    (env, goal, rp)
}

#[test]
fn a_stall_starts_a_burst_of_random_allowed_actions_that_replays_exactly() {
    let cfg = RunnerConfig {
        stall_steps: 1000, // no re-plan: only the bursts act
        budget_per_subgoal: 400,
        ..RunnerConfig::buildings()
    };
    assert_eq!((cfg.burst_after_steps, cfg.burst_steps), (60, 15));
    let (mut env, goal, rp) = stalled_square();
    let mut tr = Transport::new(&mut env, &[goal], &[], &cfg)
        .unwrap()
        .with_replanner(rp.clone());
    assert!(tr.bursts_enabled());
    let mut taken = Vec::new();
    let mut burst_steps = Vec::new();
    let mut step = 0u32;
    while !tr.is_done() {
        let allowed = tr.allowed_actions(&env).to_vec();
        let in_burst = tr.in_burst();
        // Asking twice in one step gives the same mask (Python asks, then steps).
        assert_eq!(tr.allowed_actions(&env), &allowed[..]);
        let a = if in_burst {
            assert_eq!(
                allowed.iter().filter(|x| **x).count(),
                1,
                "step {step}: a burst allows exactly its drawn action: {allowed:?}"
            );
            burst_steps.push(step);
            allowed.iter().position(|x| *x).unwrap()
        } else {
            3 // spin in place: no progress
        };
        taken.push(a);
        tr.step(&mut env, a).unwrap();
        step += 1;
    }
    let out = tr.finish(&mut env);
    // The first burst is the 15 steps after the 60th without progress (unless it moved the
    // box 0.1 m closer, which ends the stall).
    assert!(out.bursts >= 1, "no burst in {} stalled steps", out.steps);
    assert_eq!(burst_steps.first(), Some(&60), "{burst_steps:?}");
    assert!(burst_steps.len() <= 15 * out.bursts as usize);
    let drawn: std::collections::BTreeSet<usize> =
        burst_steps.iter().map(|s| taken[*s as usize]).collect();
    assert!(
        drawn.len() >= 2,
        "the burst's draws are not random: {drawn:?}"
    );

    // The same start draws the same bursts.
    let (mut env2, _, _) = stalled_square();
    let mut tr2 = Transport::new(&mut env2, &[goal], &[], &cfg)
        .unwrap()
        .with_replanner(rp);
    for (i, a) in taken.iter().enumerate() {
        let allowed = tr2.allowed_actions(&env2).to_vec();
        let b = if tr2.in_burst() {
            allowed.iter().position(|x| *x).unwrap()
        } else {
            3
        };
        assert_eq!(b, *a, "step {i}: the replay took another action");
        tr2.step(&mut env2, b).unwrap();
    }
    assert_eq!(tr2.finish(&mut env2), out);
}

#[test]
fn bursts_are_off_in_the_paper_runner_and_with_zero_fields() {
    for cfg in [
        RunnerConfig::paper(),
        RunnerConfig {
            burst_steps: 0,
            ..RunnerConfig::buildings()
        },
        RunnerConfig {
            burst_after_steps: 0,
            ..RunnerConfig::buildings()
        },
        RunnerConfig {
            recovery: false,
            ..RunnerConfig::buildings()
        },
    ] {
        let cfg = RunnerConfig {
            stall_steps: 1000,
            budget_per_subgoal: 200,
            ..cfg
        };
        let (mut env, goal, rp) = stalled_square();
        let out =
            run_transport_with(&mut env, &[goal], &[], Some(rp), &mut Constant(3), &cfg).unwrap();
        assert_eq!(out.bursts, 0, "{cfg:?}");
        assert!(
            out.robot_travel_m < 0.05,
            "a spinning robot moved {} m without bursts: {cfg:?}",
            out.robot_travel_m
        );
    }
    // With them, run_transport takes the runner's actions during a burst: the robot moves.
    let cfg = RunnerConfig {
        stall_steps: 1000,
        budget_per_subgoal: 200,
        ..RunnerConfig::buildings()
    };
    let (mut env, goal, rp) = stalled_square();
    let out = run_transport_with(&mut env, &[goal], &[], Some(rp), &mut Constant(3), &cfg).unwrap();
    assert!(out.bursts >= 1);
    assert!(out.robot_travel_m > 0.05, "{out:?}");
}

#[test]
fn a_burst_turns_a_rectangular_robot_in_place_only_where_its_corners_clear_the_walls() {
    // The Waffle Pi (281 x 306 mm) along a 0.42 m corridor: turned 0.2 rad its corners keep
    // 3 cm from the walls, turned 0.4 rad 1.5 cm, less than the 2 cm (collision margin + 1
    // cm) a burst's turn must keep. The policy rocks between heading 0 and 0.2 rad and never
    // moves the box, so bursts come; a burst must not draw the turn to 0.4 rad, and nothing
    // collides (drawing uniformly among the mask's actions, it would).
    let pair = tsd_sim::Pair::resolve(Some("box:0.3"), Some("tb3_waffle_pi"), None).unwrap();
    let mut cfg = EnvConfig::default();
    pair.apply_env(&mut cfg);
    let keep = cfg.physics.collision_margin_m + tsd_sim::runner::BURST_TURN_MARGIN_M;
    let mut map = Map::square(8.0);
    map.boundary = tsd_decomp::Polygon::rect(Vec2::ZERO, Vec2::new(8.0, 0.42));
    let mut env = PushEnv::on_map(map, cfg).unwrap();
    let goal = Vec2::new(7.5, 0.21);
    env.set_state(Vec2::new(6.0, 0.21), 0.0, Vec2::new(2.0, 0.21), 0.0, goal)
        .unwrap();
    let run = RunnerConfig {
        budget_per_subgoal: 400,
        ..RunnerConfig::buildings()
    };
    let mut tr = Transport::new(&mut env, &[goal], &[], &run).unwrap();
    let (mut draws, mut turns) = (0, 0);
    let dt = env.config().control_period_s;
    while !tr.is_done() {
        let allowed = tr.allowed_actions(&env).to_vec();
        // A burst allows its one drawn action; with none safe to draw, the mask alone.
        let drawn = tr.in_burst() && allowed.iter().filter(|x| **x).count() == 1;
        let a = if drawn {
            draws += 1;
            let a = allowed.iter().position(|x| *x).unwrap();
            let w = env.world();
            let (_, th) = w.robot_pose();
            let (v, omega) = env.config().actions[a];
            if v == 0.0 {
                turns += 1;
                let now = w.robot_wall_gap();
                for t in [0.5 * dt, dt] {
                    let g = w.robot_wall_gap_at_heading(th + omega * t);
                    assert!(
                        g >= keep || g > now,
                        "a burst turned in place to a gap of {g:.3} m (from {now:.3})"
                    );
                }
            }
            a
        } else {
            // Rock back toward heading 0 after a turn left, else turn left.
            let (_, th) = env.world().robot_pose();
            if th > 0.1 {
                4
            } else {
                3
            }
        };
        let s = tr.step(&mut env, a).unwrap();
        assert_ne!(
            s.failure,
            Some(FailureCause::Collision),
            "step {}: {s:?}",
            tr.steps()
        );
    }
    let out = tr.finish(&mut env);
    assert!(out.bursts >= 2, "{out:?}");
    assert!(draws > 0 && turns > 0, "{draws} draws, {turns} turns");
}
