//! Transport via sub-goals (the paper's Algorithm 5).
//!
//! ```text
//! k ← 1
//! loop
//!     observe with the goal set to sub-goal g_k; act greedily with the policy
//!     if the box is within ε_s of g_k: k ← k + 1   (the final goal needs ε_g)
//!     if k passes the last sub-goal: success
//!     if the robot collides, or the step budget of g_k is spent: failure
//! ```
//!
//! The budget is counted **per sub-goal**: `budget_per_subgoal` steps (1000) from the moment a
//! sub-goal becomes the goal; reaching a sub-goal starts a fresh budget for the next one. The
//! env's own episode step limit is switched off during a run (and restored afterwards), so the
//! env never truncates a transport. "Without TSD" is the same runner with `&[goal]`.

use serde::{Deserialize, Serialize};

use crate::{EndReason, Policy, PushEnv, Result, SimError, Vec2};

/// Parameters of [`run_transport`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RunnerConfig {
    /// A sub-goal other than the last is reached when the box's centre is this close, m (ε_s).
    pub subgoal_radius_m: f32,
    /// The last sub-goal (the goal) is reached this close, m (ε_g); `None`: the env's
    /// `success_radius_m`.
    pub goal_radius_m: Option<f32>,
    /// Step budget of each sub-goal.
    pub budget_per_subgoal: u32,
    /// Record the box's centre every this many steps (0: no trajectory).
    pub trajectory_every: u32,
}

impl Default for RunnerConfig {
    fn default() -> Self {
        RunnerConfig {
            subgoal_radius_m: 0.5,
            goal_radius_m: None,
            budget_per_subgoal: 1000,
            trajectory_every: 5,
        }
    }
}

/// Why a transport failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FailureCause {
    /// The robot touched a wall.
    Collision,
    /// A sub-goal's step budget was spent.
    Budget,
}

/// The result of one transport.
#[derive(Clone, Debug, PartialEq)]
pub struct TransportOutcome {
    /// Whether the box reached the last sub-goal.
    pub success: bool,
    /// Why it failed (`None` on success).
    pub failure: Option<FailureCause>,
    /// Steps taken in total.
    pub steps: u64,
    /// Distance travelled by the box's centre, m.
    pub box_travel_m: f32,
    /// Distance travelled by the robot's centre, m.
    pub robot_travel_m: f32,
    /// Sub-goals reached (equal to the number of sub-goals on success).
    pub subgoals_reached: usize,
    /// The number of sub-goals of the run.
    pub n_subgoals: usize,
    /// The box's centre at the start, every `trajectory_every` steps and at the end.
    pub box_trajectory: Vec<Vec2>,
}

/// Drive the box through `subgoals` with `policy`, from the env's current state (placed with
/// [`PushEnv::place_for_transport`] or [`PushEnv::set_state`]).
///
/// Errors: an empty sub-goal list, a non-finite sub-goal, a bad radius, an env whose episode
/// has ended, a policy action outside the action set.
pub fn run_transport(
    env: &mut PushEnv,
    subgoals: &[Vec2],
    policy: &mut dyn Policy,
    cfg: &RunnerConfig,
) -> Result<TransportOutcome> {
    if subgoals.is_empty() {
        return Err(SimError::BadConfig {
            name: "subgoals".into(),
            value: "[]".into(),
            problem: "a transport needs at least one sub-goal".into(),
        });
    }
    let bad_radius = |name: &str, r: f32| SimError::BadConfig {
        name: name.into(),
        value: r.to_string(),
        problem: "must be finite and positive".into(),
    };
    if !(cfg.subgoal_radius_m.is_finite() && cfg.subgoal_radius_m > 0.0) {
        return Err(bad_radius("subgoal_radius_m", cfg.subgoal_radius_m));
    }
    let goal_radius = cfg.goal_radius_m.unwrap_or(env.config().success_radius_m);
    if !(goal_radius.is_finite() && goal_radius > 0.0) {
        return Err(bad_radius("goal_radius_m", goal_radius));
    }
    if cfg.budget_per_subgoal == 0 {
        return Err(SimError::BadConfig {
            name: "budget_per_subgoal".into(),
            value: "0".into(),
            problem: "must be at least 1".into(),
        });
    }
    if env.needs_reset() {
        return Err(SimError::ResetNeeded);
    }
    let saved_limit = env.step_limit();
    env.set_step_limit(None);
    let out = run_inner(env, subgoals, policy, cfg, goal_radius);
    env.set_step_limit(saved_limit);
    out
}

fn run_inner(
    env: &mut PushEnv,
    subgoals: &[Vec2],
    policy: &mut dyn Policy,
    cfg: &RunnerConfig,
    goal_radius: f32,
) -> Result<TransportOutcome> {
    let last = subgoals.len() - 1;
    let radius = |k: usize| {
        if k == last {
            goal_radius
        } else {
            cfg.subgoal_radius_m
        }
    };
    let start = env.info();
    let mut trajectory = Vec::new();
    if cfg.trajectory_every > 0 {
        trajectory.push(start.box_pos);
    }
    let mut k = 0usize;
    let mut steps: u64 = 0;
    let mut budget_used: u32 = 0;
    env.set_goal(subgoals[0])?;
    // Sub-goals already reached at the start count as reached.
    let advance = |env: &mut PushEnv, k: &mut usize| -> Result<bool> {
        while *k <= last && env.info().d_og_m <= radius(*k) {
            *k += 1;
            if *k <= last {
                env.set_goal(subgoals[*k])?;
            }
        }
        Ok(*k > last)
    };
    let mut success = advance(env, &mut k)?;
    let mut failure = None;
    while !success {
        if budget_used >= cfg.budget_per_subgoal {
            failure = Some(FailureCause::Budget);
            break;
        }
        let action = policy.act(env.obs());
        let r = env.step(action)?;
        steps += 1;
        budget_used += 1;
        if cfg.trajectory_every > 0 && steps % cfg.trajectory_every as u64 == 0 {
            trajectory.push(r.info.box_pos);
        }
        if r.info.end == EndReason::Collision {
            failure = Some(FailureCause::Collision);
            break;
        }
        let before = k;
        success = advance(env, &mut k)?;
        if k != before {
            budget_used = 0;
        }
        // The env ends an episode on a success within its own radius; when the runner's radius
        // for this sub-goal is smaller, moving the goal (to the same point) continues it.
        if !success && env.needs_reset() {
            env.set_goal(subgoals[k])?;
        }
    }
    let end = env.info();
    if cfg.trajectory_every > 0 && trajectory.last() != Some(&end.box_pos) {
        trajectory.push(end.box_pos);
    }
    Ok(TransportOutcome {
        success,
        failure,
        steps,
        box_travel_m: end.box_travel_m - start.box_travel_m,
        robot_travel_m: end.robot_travel_m - start.robot_travel_m,
        subgoals_reached: k.min(subgoals.len()),
        n_subgoals: subgoals.len(),
        box_trajectory: trajectory,
    })
}

/// A hand-written pushing controller for the default action set (a baseline and a test
/// harness, not the paper's policy): it reads only the observation, steers so that the robot
/// gets behind the box on the line from the goal through the box, and pushes.
///
/// Let `θ_ro` be the box's bearing and `θ_og` the goal's bearing from the box (robot frame).
/// The robot steers toward `θ_ro − gain · wrap(θ_og − θ_ro)`: when the goal is left of the push
/// line it aims at the box's right side, which turns the box left, and vice versa. Far from the
/// box it simply heads for it.
#[derive(Clone, Debug)]
pub struct GreedyPusher {
    /// Index of the first lidar-free observation entry (`n_rays`).
    pub n_rays: usize,
    /// Steering gain on the push-line error.
    pub gain: f32,
}

impl GreedyPusher {
    /// A controller for observations with `n_rays` lidar beams.
    pub fn new(n_rays: usize) -> Self {
        GreedyPusher { n_rays, gain: 0.8 }
    }
}

impl crate::Policy for GreedyPusher {
    fn act(&mut self, obs: &[f32]) -> usize {
        let t = &obs[self.n_rays..];
        let bearing_box = t[2].atan2(t[1]);
        let bearing_goal = t[5].atan2(t[4]);
        let d_ro = t[0] * 10.0;
        let mut err = bearing_goal - bearing_box;
        err = (err + std::f32::consts::PI).rem_euclid(std::f32::consts::TAU) - std::f32::consts::PI;
        let target = if d_ro > 0.8 {
            bearing_box
        } else {
            bearing_box - self.gain * err.clamp(-1.2, 1.2)
        };
        if target.abs() > 0.7 {
            if target > 0.0 {
                3
            } else {
                4
            }
        } else if target > 0.12 {
            1
        } else if target < -0.12 {
            2
        } else {
            0
        }
    }
}
