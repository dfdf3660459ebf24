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
    let mut map = Map::square(8.0);
    map.boundary = tsd_decomp::Polygon::rect(Vec2::ZERO, Vec2::new(8.0, 0.42));
    let mut env = waffle_env(map);
    let keep = env.config().physics.collision_margin_m + tsd_sim::runner::BURST_TURN_MARGIN_M;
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
            // Rock back toward heading 0 after a turn left, else turn left (as every caller
            // does, the first allowed action where the mask forbids it).
            let (_, th) = env.world().robot_pose();
            let rock = if th > 0.1 { 4 } else { 3 };
            if allowed[rock] {
                rock
            } else {
                allowed.iter().position(|x| *x).unwrap()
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

/// An env with the Waffle Pi (281 x 306 mm) and a 0.3 m box on `map`.
fn waffle_env(map: Map) -> PushEnv {
    let pair = tsd_sim::Pair::resolve(Some("box:0.3"), Some("tb3_waffle_pi"), None).unwrap();
    let mut cfg = EnvConfig::default();
    pair.apply_env(&mut cfg);
    PushEnv::on_map(map, cfg).unwrap()
}

#[test]
fn masking_lets_a_rectangular_robot_through_a_gap_narrower_than_its_circumscribed_disc() {
    // A 0.45 m corridor: the Waffle Pi's circumscribed disc plus the collision and safety
    // margins needs 0.50 m, its width plus them 0.39 m. Driving straight down the middle
    // keeps 7 cm a side; the mask must allow it (the disc mask masked every forward move).
    let mut map = Map::square(8.0);
    map.boundary = tsd_decomp::Polygon::rect(Vec2::ZERO, Vec2::new(8.0, 0.45));
    let mut env = waffle_env(map);
    let goal = Vec2::new(7.5, 0.225);
    env.set_state(Vec2::new(6.0, 0.225), 0.0, Vec2::new(1.0, 0.225), 0.0, goal)
        .unwrap();
    let run = RunnerConfig {
        budget_per_subgoal: 60,
        recovery: false,
        ..RunnerConfig::buildings()
    };
    let mut tr = Transport::new(&mut env, &[goal], &[], &run).unwrap();
    assert!(
        tr.allowed_actions(&env)[0],
        "forward masked in the middle of the corridor"
    );
    let x0 = env.world().robot_pose().0.x;
    for _ in 0..40 {
        let allowed = tr.allowed_actions(&env).to_vec();
        assert!(
            allowed[0],
            "forward masked at {:?}",
            env.world().robot_pose()
        );
        let s = tr.step(&mut env, 0).unwrap();
        assert_ne!(s.failure, Some(FailureCause::Collision), "{s:?}");
    }
    let travelled = env.world().robot_pose().0.x - x0;
    assert!(
        travelled > 1.5,
        "the robot drove {travelled:.2} m in 40 steps"
    );
    assert!(env.world().robot_wall_gap() > 0.05);
}

#[test]
fn an_action_the_mask_allows_a_rectangular_robot_does_not_touch_a_pillar() {
    // The Waffle Pi beside a 0.4 m pillar, at poses around it (the pillar lane's failure: a
    // forward arc that moves the centre away from the pillar swung a rear corner into it, and
    // turns in place were never masked). From each pose every action is taken from that very
    // pose; where some action stays clear of the pillar, every action the mask allows must
    // (where none does, a robot facing the pillar a few cm off with no reverse, the mask keeps
    // the actions that leave the widest gap); and the mask must mask something somewhere.
    let mut map = Map::square(6.0);
    map.obstacles.push(tsd_decomp::Polygon::rect(
        Vec2::new(2.5, 2.5),
        Vec2::new(2.9, 2.9),
    ));
    map.obstacle_names.push("pillar".into());
    let goal = Vec2::new(5.0, 5.0);
    let run = RunnerConfig {
        recovery: false,
        ..RunnerConfig::buildings()
    };
    let box_at = Vec2::new(1.0, 1.0);
    let (mut poses, mut dead, mut masked, mut checked) = (0, 0, 0, 0);
    for i in 0..15 {
        for j in 0..16 {
            // Centres 0.17-0.29 m from the pillar's left and bottom faces and its corner.
            let d = 0.17 + 0.03 * (i / 3) as f32;
            let p = match i % 3 {
                0 => Vec2::new(2.5 - d, 2.7),
                1 => Vec2::new(2.7, 2.5 - d),
                _ => Vec2::new(2.5 - 0.75 * d, 2.5 - 0.75 * d),
            };
            let th = j as f32 * std::f32::consts::FRAC_PI_8;
            let mut env = waffle_env(map.clone());
            // Skip a robot on the pillar, or touching it (an episode would have ended there).
            let margin = env.config().physics.collision_margin_m;
            if env.set_state(box_at, 0.0, p, th, goal).is_err()
                || env.world().robot_wall_gap() <= margin + 0.005
            {
                continue;
            }
            let n = env.config().actions.len();
            let collides: Vec<bool> = (0..n)
                .map(|a| {
                    let mut e = waffle_env(map.clone());
                    e.set_state(box_at, 0.0, p, th, goal).unwrap();
                    e.step(a).unwrap().info.end == tsd_sim::EndReason::Collision
                })
                .collect();
            let mut tr = Transport::new(&mut env, &[goal], &[], &run).unwrap();
            let allowed = tr.allowed_actions(&env).to_vec();
            assert!(allowed.iter().any(|x| *x), "nothing allowed at {p:?}, {th}");
            if collides.iter().all(|c| *c) {
                dead += 1;
                continue;
            }
            poses += 1;
            masked += usize::from(allowed.iter().any(|x| !*x));
            for a in (0..n).filter(|a| allowed[*a]) {
                checked += 1;
                assert!(
                    !collides[a],
                    "allowed action {a} from {p:?}, heading {th:.2}, hits the pillar \
                     (allowed {allowed:?}, colliding {collides:?})"
                );
            }
        }
    }
    assert!(
        poses > 100 && checked > 300,
        "{poses} poses, {checked} actions"
    );
    assert!(
        masked > 20,
        "only {masked} of {poses} poses masked anything"
    );
    assert!(dead < poses / 4, "{dead} poses where every action collides");
}
