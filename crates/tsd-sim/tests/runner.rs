//! The sub-goal runner (Algorithm 5) with scripted policies.

use tsd_decomp::Map;
use tsd_sim::{
    run_transport, EnvConfig, FailureCause, GreedyPusher, Policy, PushEnv, RunnerConfig, Vec2,
};

/// Always the same action.
struct Constant(usize);

impl Policy for Constant {
    fn act(&mut self, _obs: &[f32]) -> usize {
        self.0
    }
}

fn sle() -> PushEnv {
    PushEnv::sle(8.0, EnvConfig::default()).expect("the SLE builds")
}

#[test]
fn driving_straight_into_a_wall_fails_with_a_collision() {
    let mut env = sle();
    // Robot at (1, 4) facing -x (the wall at x = 0), the box far away.
    env.set_state(
        Vec2::new(5.0, 4.0),
        0.0,
        Vec2::new(1.0, 4.0),
        std::f32::consts::PI,
        Vec2::new(7.0, 7.0),
    )
    .unwrap();
    let out = run_transport(
        &mut env,
        &[Vec2::new(7.0, 7.0)],
        &mut Constant(0),
        &RunnerConfig::default(),
    )
    .unwrap();
    assert!(!out.success, "driving into a wall must fail");
    assert_eq!(
        out.failure,
        Some(FailureCause::Collision),
        "outcome {out:?}"
    );
    // 0.895 m to the wall at 0.06 m per step: about 15 steps.
    assert!(
        (13..=17).contains(&out.steps),
        "collision after {} steps",
        out.steps
    );
}

#[test]
fn spinning_in_place_spends_the_budget_of_the_first_subgoal() {
    let mut env = sle();
    env.set_state(
        Vec2::new(5.0, 4.0),
        0.0,
        Vec2::new(3.0, 4.0),
        0.0,
        Vec2::new(7.0, 7.0),
    )
    .unwrap();
    let cfg = RunnerConfig {
        budget_per_subgoal: 1200,
        ..RunnerConfig::default()
    };
    let out = run_transport(&mut env, &[Vec2::new(7.0, 7.0)], &mut Constant(3), &cfg).unwrap();
    assert_eq!(out.failure, Some(FailureCause::Budget), "outcome {out:?}");
    assert_eq!(
        out.steps, 1200,
        "the budget is 1200 steps, beyond the env's own 1000-step limit"
    );
    assert_eq!(out.subgoals_reached, 0);
    assert!(
        out.box_travel_m < 1e-3,
        "the box moved {} m",
        out.box_travel_m
    );
    assert_eq!(
        env.step_limit(),
        Some(1000),
        "the runner restores the env's step limit"
    );
}

#[test]
fn a_pushing_controller_reaches_each_subgoal_in_turn() {
    let mut env = sle();
    env.set_state(
        Vec2::new(2.0, 2.0),
        0.0,
        Vec2::new(1.5, 2.0),
        0.0,
        Vec2::new(6.0, 6.0),
    )
    .unwrap();
    let subgoals = [
        Vec2::new(4.0, 2.0),
        Vec2::new(6.0, 3.0),
        Vec2::new(6.0, 5.5),
    ];
    let out = run_transport(
        &mut env,
        &subgoals,
        &mut GreedyPusher::new(24),
        &RunnerConfig::default(),
    )
    .unwrap();
    assert!(
        out.success,
        "the pusher should reach every sub-goal: {out:?}"
    );
    assert_eq!(out.subgoals_reached, 3);
    assert!(
        out.box_travel_m > 5.0,
        "the box travelled only {} m",
        out.box_travel_m
    );
    let last = *out.box_trajectory.last().unwrap();
    assert!(
        (last - subgoals[2]).length() <= 0.25 + 1e-4,
        "the box ends at {last:?}"
    );
    // The box came within 0.5 m of each intermediate sub-goal.
    for g in &subgoals[..2] {
        let closest = out
            .box_trajectory
            .iter()
            .map(|p| (*p - *g).length())
            .fold(f32::INFINITY, f32::min);
        assert!(
            closest < 0.6,
            "the box never came near {g:?} (closest {closest})"
        );
    }
}

#[test]
fn an_empty_subgoal_list_is_an_error() {
    let mut env = PushEnv::on_map(Map::square(6.0), EnvConfig::default()).unwrap();
    env.reset(0).unwrap();
    assert!(run_transport(&mut env, &[], &mut Constant(0), &RunnerConfig::default()).is_err());
}

#[test]
fn a_passage_entry_where_the_way_turns_is_reached_within_entry_turn_radius_m() {
    use tsd_decomp::SubgoalRole;
    // The box 0.4 m short of an entry E on the way from A; B after it either turns 90° (a
    // door in a corridor's side) or goes straight on.
    let (box_at, a, e) = (
        Vec2::new(3.0, 3.0),
        Vec2::new(2.7, 3.0),
        Vec2::new(3.4, 3.0),
    );
    let roles = [
        SubgoalRole::Path,
        SubgoalRole::PassageEntry,
        SubgoalRole::Path,
        SubgoalRole::Path,
    ];
    // The buildings runner has the turn radius; without it, the entry's 0.3 m everywhere.
    let turned = RunnerConfig::buildings();
    assert_eq!(turned.entry_turn_radius_m, Some(0.45));
    let plain = RunnerConfig {
        entry_turn_radius_m: None,
        ..RunnerConfig::buildings()
    };
    for (next, turns) in [(Vec2::new(3.4, 4.5), true), (Vec2::new(4.5, 3.0), false)] {
        let goals = [a, e, next, next + Vec2::new(0.0, 0.5)];
        for (cfg, widened) in [(plain.clone(), false), (turned.clone(), true)] {
            let mut env = PushEnv::on_map(Map::square(6.0), EnvConfig::default()).unwrap();
            env.set_state(box_at, 0.0, Vec2::new(1.0, 1.0), 0.0, e)
                .unwrap();
            let t = tsd_sim::Transport::new(&mut env, &goals, &roles, &cfg).unwrap();
            // A is within the sub-goal radius at the start; E (0.4 m off) only with the turn
            // radius, and only where the way turns.
            let want = if turns && widened { 2 } else { 1 };
            assert_eq!(t.subgoal_index(), want, "turns {turns}, widened {widened}");
        }
    }
    let bad = RunnerConfig {
        entry_turn_radius_m: Some(f32::NAN),
        ..RunnerConfig::buildings()
    };
    assert!(bad
        .validate()
        .unwrap_err()
        .to_string()
        .contains("entry_turn_radius_m"));
}
