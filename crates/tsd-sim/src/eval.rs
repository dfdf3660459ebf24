//! The map evaluation protocol (the paper's Tables 4 and 5; docs/results.md): `trials` transports
//! of the box from a map's start to its goal through a list of sub-goals, trial `i` seeded
//! `seed + i`, run in parallel, summarised like the paper's tables.

use std::collections::BTreeMap;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

use tsd_decomp::{DecompConfig, Map, Plan, SubgoalRole};

use crate::runner::{run_transport_with, Replanner};
use crate::{EnvConfig, FailureCause, Policy, PushEnv, Result, RunnerConfig, Vec2};

/// The evaluation defaults of `tsd eval` and `tsd.evaluate` on a map, one table for both.
pub mod defaults {
    /// The SLE side when neither the caller nor the model gives one, m.
    pub const SLE_SIZE_M: f32 = tsd_decomp::DEFAULT_SLE_SIZE_M;
    /// The shipped model family used on a map (`buildings`: `buildings<L>`; `paper`: `sle<L>`),
    /// chosen from the buildings table of docs/results.md.
    pub const MODEL_FAMILY: &str = "buildings";

    /// The default `d_max` for an SLE of side `sle_m`: L/2, capped at 4 m.
    pub fn max_subgoal_distance(sle_m: f32) -> f32 {
        tsd_decomp::default_max_subgoal_distance(sle_m)
    }

    /// The shipped model's name (file stem) of `family` for SLE side `sle_m`, e.g.
    /// `buildings12`, `sle6`; `None` for an unknown family.
    pub fn model_name(family: &str, sle_m: f32) -> Option<String> {
        let stem = match family {
            "paper" => "sle",
            "buildings" => "buildings",
            _ => return None,
        };
        Some(format!("{stem}{}", sle_m.round() as i64))
    }
}

/// The most trials one evaluation runs: 500 times the paper's 200. At 100,000 trials the
/// standard error of a success rate is below 0.16 percentage points, so more add nothing a
/// table can show; such a run already takes hours on two cores, and every trial's result (with
/// its trajectory, a few kB) is kept in memory for the report and the picture.
pub const MAX_TRIALS: usize = 100_000;

/// Check a trial count and the seed of the first trial: `1..=MAX_TRIALS` trials, and trial
/// `trials - 1` seeded `seed + trials - 1` without overflowing `u64`.
pub fn check_trials(trials: usize, seed: u64) -> Result<()> {
    let bad = |name: &str, value: String, problem: String| crate::SimError::BadConfig {
        name: name.into(),
        value,
        problem,
    };
    if trials == 0 {
        return Err(bad("trials", "0".into(), "must be at least 1".into()));
    }
    if trials > MAX_TRIALS {
        return Err(bad(
            "trials",
            trials.to_string(),
            format!("at most {MAX_TRIALS} trials (500 times the paper's 200)"),
        ));
    }
    if seed.checked_add(trials as u64 - 1).is_none() {
        return Err(bad(
            "seed",
            seed.to_string(),
            format!(
                "trial i is seeded seed + i: with {trials} trials the seed must be at most {}",
                u64::MAX - (trials as u64 - 1)
            ),
        ));
    }
    Ok(())
}

/// Parameters of [`evaluate`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EvalConfig {
    /// Number of trials (the paper's 200).
    pub trials: usize,
    /// Trial `i` is seeded `seed + i`.
    pub seed: u64,
    /// The sub-goal runner's parameters (ε_s, ε_g, budget, trajectory sampling).
    pub runner: RunnerConfig,
    /// Keep the box trajectories of the trials (for pictures).
    pub keep_trajectories: bool,
}

impl Default for EvalConfig {
    fn default() -> Self {
        EvalConfig {
            trials: 200,
            seed: 0,
            runner: RunnerConfig::default(),
            keep_trajectories: true,
        }
    }
}

/// One trial of an evaluation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrialResult {
    /// The trial's seed.
    pub seed: u64,
    /// Whether the box reached the goal.
    pub success: bool,
    /// Why it failed, if it did.
    pub failure: Option<FailureCause>,
    /// Steps taken.
    pub steps: u64,
    /// Distance travelled by the box's centre, m.
    pub object_travel_m: f32,
    /// Distance travelled by the robot's centre, m.
    pub robot_travel_m: f32,
    /// Sub-goals reached.
    pub subgoals_reached: usize,
    /// Plans made after the first (the buildings runner's recovery).
    #[serde(default)]
    pub replans: u32,
    /// Recovery bursts of random allowed actions taken (the buildings runner's).
    #[serde(default)]
    pub bursts: u32,
    /// The box's centre along the way (empty unless trajectories are kept).
    #[serde(skip)]
    pub trajectory: Vec<Vec2>,
}

/// The summary of an evaluation: one cell of the paper's Table 4 or 5.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvalReport {
    /// The map's name.
    pub map: String,
    /// The SLE side of the policy, m.
    pub sle_size: f32,
    /// `d_max`, m; `None` without decomposition.
    pub max_subgoal_distance: Option<f32>,
    /// Number of trials.
    pub trials: usize,
    /// Successful trials.
    pub successes: usize,
    /// `successes / trials`.
    pub success_rate: f64,
    /// Mean distance travelled by the box over the successful trials, m (`None` if none).
    pub mean_object_travel_m: Option<f64>,
    /// Mean distance travelled by the robot over the successful trials, m (`None` if none).
    pub mean_robot_travel_m: Option<f64>,
    /// Length of the shortest box path (the midpoint chain), m.
    pub shortest_path_m: f64,
    /// Mean steps per trial (all trials).
    pub mean_steps: f64,
    /// Mean steps over the successful trials (`None` if none).
    pub mean_steps_success: Option<f64>,
    /// The number of sub-goals of the run.
    pub n_subgoals: usize,
    /// Failed trials by cause (`collision`, `budget`).
    pub failures: BTreeMap<String, usize>,
    /// Wall time of the evaluation, s.
    pub wall_time_s: f64,
    /// Every trial, in seed order (left out of the serialised report when empty: a report
    /// whose trials were not kept).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub trial_results: Vec<TrialResult>,
}

/// What is evaluated: a map, the box's start, the sub-goals (the last is the goal), and the
/// labels of the report.
#[derive(Clone, Debug)]
pub struct EvalTask<'a> {
    /// The map.
    pub map: &'a Map,
    /// The box's nominal start (jittered per trial).
    pub box_start: Vec2,
    /// The sub-goals; `[goal]` alone is the paper's "without TSD" baseline.
    pub subgoals: &'a [Vec2],
    /// The SLE side of the policy (a label), m.
    pub sle_size: f32,
    /// `d_max` (a label), m; `None` without decomposition.
    pub max_subgoal_distance: Option<f32>,
    /// The shortest box path (a label), m.
    pub shortest_path_m: f64,
    /// The sub-goals' roles (empty: all on the path).
    pub roles: &'a [SubgoalRole],
    /// What recovery and safety plan with (`None`: the paper's runner has neither).
    pub replanner: Option<Arc<Replanner>>,
}

/// Run the protocol (`cfg.trials` and `cfg.seed` checked by [`check_trials`]): trial `i` places the box and the robot with
/// [`PushEnv::place_for_transport`] from seed `cfg.seed + i`, then drives it with a policy
/// made by `make_policy` (one per worker thread) through the sub-goals.
pub fn evaluate<P, F>(
    task: &EvalTask<'_>,
    env_cfg: &EnvConfig,
    make_policy: F,
    cfg: &EvalConfig,
) -> Result<EvalReport>
where
    P: Policy,
    F: Fn() -> P + Sync,
{
    check_trials(cfg.trials, cfg.seed)?;
    let start_time = std::time::Instant::now();
    let first = *task
        .subgoals
        .first()
        .ok_or_else(|| crate::SimError::BadConfig {
            name: "subgoals".into(),
            value: "[]".into(),
            problem: "an evaluation needs at least one sub-goal".into(),
        })?;
    // Fail early, on this thread, on a bad map or configuration.
    PushEnv::on_map(task.map.clone(), env_cfg.clone())?;
    let results: Vec<Result<TrialResult>> = (0..cfg.trials)
        .into_par_iter()
        .map_init(
            || {
                (
                    PushEnv::on_map(task.map.clone(), env_cfg.clone())
                        .expect("the env was built once already with the same map and config"),
                    make_policy(),
                )
            },
            |(env, policy), i| {
                let seed = cfg.seed + i as u64;
                env.place_for_transport(task.box_start, first, seed)?;
                let out = run_transport_with(
                    env,
                    task.subgoals,
                    task.roles,
                    task.replanner.clone(),
                    policy,
                    &cfg.runner,
                )?;
                Ok(TrialResult::of(seed, out, cfg.keep_trajectories))
            },
        )
        .collect();
    let trial_results = results.into_iter().collect::<Result<Vec<_>>>()?;
    Ok(summarise(
        task,
        trial_results,
        start_time.elapsed().as_secs_f64(),
    ))
}

/// One cell of the paper's tables from its plan: with `max_subgoal_distance` the box goes
/// through the plan's sub-goals, without it straight to the goal (the "without TSD" baseline,
/// Table 4); either way the shortest path reported is the plan's midpoint chain. `decomp` is
/// the plan's decomposition settings: a runner with recovery or safety
/// ([`RunnerConfig::buildings`]) plans again with them (never without TSD, where recovery
/// would decompose the task after all).
#[allow(clippy::too_many_arguments)] // one evaluation cell's parts, each named at the call
pub fn evaluate_plan<P, F>(
    map: &Map,
    plan: &Plan,
    decomp: &DecompConfig,
    sle_size: f32,
    max_subgoal_distance: Option<f32>,
    env_cfg: &EnvConfig,
    make_policy: F,
    cfg: &EvalConfig,
) -> Result<EvalReport>
where
    P: Policy,
    F: Fn() -> P + Sync,
{
    let parts = PlanTask::new(map, plan, decomp, max_subgoal_distance, &cfg.runner)?;
    evaluate(
        &parts.task(map, plan, sle_size, max_subgoal_distance),
        env_cfg,
        make_policy,
        cfg,
    )
}

/// The owned pieces of the [`EvalTask`] that [`evaluate_plan`] runs (shared with the replay of
/// one of its trials, [`crate::replay::replay_plan_trial`]).
pub(crate) struct PlanTask {
    subgoals: Vec<Vec2>,
    roles: Vec<SubgoalRole>,
    replanner: Option<Arc<Replanner>>,
}

impl PlanTask {
    /// The sub-goals (the plan's with `max_subgoal_distance`, else the goal alone), their
    /// roles, and a replanner when the runner recovers or masks actions (with TSD only).
    pub(crate) fn new(
        map: &Map,
        plan: &Plan,
        decomp: &DecompConfig,
        max_subgoal_distance: Option<f32>,
        runner: &RunnerConfig,
    ) -> Result<PlanTask> {
        let goal = Vec2::new(plan.goal[0], plan.goal[1]);
        let (subgoals, roles) = match max_subgoal_distance {
            Some(_) => (plan.subgoal_points(), plan.subgoal_roles.clone()),
            None => (vec![goal], Vec::new()),
        };
        let replanner = replanner_for(map, decomp, goal, runner, max_subgoal_distance.is_some())?;
        Ok(PlanTask {
            subgoals,
            roles,
            replanner,
        })
    }

    /// The sub-goals, their roles and the replanner, owned (the transport controller's).
    pub(crate) fn into_parts(self) -> (Vec<Vec2>, Vec<SubgoalRole>, Option<Arc<Replanner>>) {
        (self.subgoals, self.roles, self.replanner)
    }

    /// The task these pieces make on `map` from `plan`'s start.
    pub(crate) fn task<'a>(
        &'a self,
        map: &'a Map,
        plan: &Plan,
        sle_size: f32,
        max_subgoal_distance: Option<f32>,
    ) -> EvalTask<'a> {
        EvalTask {
            map,
            box_start: Vec2::new(plan.start[0], plan.start[1]),
            subgoals: &self.subgoals,
            sle_size,
            max_subgoal_distance,
            shortest_path_m: f64::from(plan.path_length_m),
            roles: &self.roles,
            replanner: self.replanner.clone(),
        }
    }
}

/// Whether `runner` plans again during a transport (recovery) or masks actions with the map's
/// walls (safety): then it needs a [`Replanner`].
pub fn needs_replanner(runner: &RunnerConfig) -> bool {
    runner.recovery || runner.safety_margin_m.is_some()
}

/// The replanner a transport to `goal` on `map` needs ([`needs_replanner`]), planning with
/// `decomp`; `None` when the runner does not need one or without TSD (`with_tsd` false), where
/// recovery would decompose the task after all. The one rule of the evaluation and the
/// Transport environment.
pub fn replanner_for(
    map: &Map,
    decomp: &DecompConfig,
    goal: Vec2,
    runner: &RunnerConfig,
    with_tsd: bool,
) -> Result<Option<Arc<Replanner>>> {
    if needs_replanner(runner) && with_tsd {
        Ok(Some(Arc::new(Replanner::new(map, decomp, goal)?)))
    } else {
        Ok(None)
    }
}

fn mean(xs: impl Iterator<Item = f64>) -> Option<f64> {
    let (mut s, mut n) = (0.0, 0usize);
    for x in xs {
        s += x;
        n += 1;
    }
    (n > 0).then(|| s / n as f64)
}

impl TrialResult {
    /// The trial seeded `seed` from its transport's outcome (the box's trajectory kept or not).
    fn of(seed: u64, out: crate::TransportOutcome, keep_trajectory: bool) -> TrialResult {
        TrialResult {
            seed,
            success: out.success,
            failure: out.failure,
            steps: out.steps,
            object_travel_m: out.box_travel_m,
            robot_travel_m: out.robot_travel_m,
            subgoals_reached: out.subgoals_reached,
            replans: out.replans,
            bursts: out.bursts,
            trajectory: if keep_trajectory {
                out.box_trajectory
            } else {
                Vec::new()
            },
        }
    }
}

/// The failed trials by cause, `collision` and `budget` (each present, 0 when none).
fn failure_counts(trials: &[TrialResult]) -> BTreeMap<String, usize> {
    let mut failures = BTreeMap::new();
    failures.insert("collision".to_string(), 0);
    failures.insert("budget".to_string(), 0);
    for t in trials {
        if let Some(c) = t.failure {
            let key = match c {
                FailureCause::Collision => "collision",
                FailureCause::Budget => "budget",
            };
            *failures.entry(key.to_string()).or_insert(0) += 1;
        }
    }
    failures
}

fn summarise(task: &EvalTask<'_>, trial_results: Vec<TrialResult>, wall_time_s: f64) -> EvalReport {
    let trials = trial_results.len();
    let ok = || trial_results.iter().filter(|t| t.success);
    let successes = ok().count();
    let failures = failure_counts(&trial_results);
    EvalReport {
        map: task.map.name.clone(),
        sle_size: task.sle_size,
        max_subgoal_distance: task.max_subgoal_distance,
        trials,
        successes,
        success_rate: if trials > 0 {
            successes as f64 / trials as f64
        } else {
            0.0
        },
        mean_object_travel_m: mean(ok().map(|t| t.object_travel_m as f64)),
        mean_robot_travel_m: mean(ok().map(|t| t.robot_travel_m as f64)),
        shortest_path_m: task.shortest_path_m,
        mean_steps: mean(trial_results.iter().map(|t| t.steps as f64)).unwrap_or(0.0),
        mean_steps_success: mean(ok().map(|t| t.steps as f64)),
        n_subgoals: task.subgoals.len(),
        failures,
        wall_time_s,
        trial_results,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::GreedyPusher;

    /// A one-hop task across the 6 m square `map`.
    fn square_task<'a>(map: &'a Map, subgoals: &'a [Vec2]) -> EvalTask<'a> {
        EvalTask {
            map,
            box_start: Vec2::new(2.0, 3.0),
            subgoals,
            sle_size: 6.0,
            max_subgoal_distance: None,
            shortest_path_m: 2.5,
            roles: &[],
            replanner: None,
        }
    }

    #[test]
    fn evaluation_counts_trials_and_is_deterministic() {
        let map = Map::square(6.0);
        let subgoals = [Vec2::new(4.5, 3.0)];
        let task = square_task(&map, &subgoals);
        let env_cfg = EnvConfig::default();
        let cfg = EvalConfig {
            trials: 6,
            seed: 3,
            ..EvalConfig::default()
        };
        let n_rays = env_cfg.n_rays;
        let a = evaluate(&task, &env_cfg, || GreedyPusher::new(n_rays), &cfg).unwrap();
        let b = evaluate(&task, &env_cfg, || GreedyPusher::new(n_rays), &cfg).unwrap();
        assert_eq!(a.trials, 6, "every trial is reported");
        assert_eq!(
            a.successes + a.failures.values().sum::<usize>(),
            6,
            "each trial is a success or a counted failure"
        );
        assert_eq!(
            a.trial_results, b.trial_results,
            "the same seeds give the same trials"
        );
        assert_eq!(
            a.trial_results.iter().map(|t| t.seed).collect::<Vec<_>>(),
            (3..9).collect::<Vec<u64>>(),
            "trial i is seeded seed + i, in order"
        );
    }

    #[test]
    fn trial_counts_out_of_range_and_overflowing_seeds_are_refused() {
        for (trials, seed, words) in [
            (0, 0, "at least 1"),
            (MAX_TRIALS + 1, 0, "at most 100000 trials"),
            (usize::MAX, 0, "at most 100000 trials"),
            (2, u64::MAX, "the seed must be at most 18446744073709551614"),
        ] {
            let e = check_trials(trials, seed).unwrap_err().to_string();
            assert!(e.contains(words), "{trials} trials, seed {seed}: {e}");
        }
        check_trials(MAX_TRIALS, 0).expect("the maximum itself is allowed");
        check_trials(1, u64::MAX).expect("one trial may use the last seed");
    }

    #[test]
    fn evaluate_refuses_zero_trials_before_running_any() {
        let map = Map::square(6.0);
        let subgoals = [Vec2::new(4.5, 3.0)];
        let task = square_task(&map, &subgoals);
        let env_cfg = EnvConfig::default();
        let cfg = EvalConfig {
            trials: 0,
            ..EvalConfig::default()
        };
        let n_rays = env_cfg.n_rays;
        let e = evaluate(&task, &env_cfg, || GreedyPusher::new(n_rays), &cfg).unwrap_err();
        assert!(e.to_string().contains("trials"), "{e}");
    }
}

/// The summary of [`evaluate_sle_runner`]: the SLE's episodes driven through a runner's step
/// rules.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SleRunReport {
    /// Episodes run.
    pub episodes: usize,
    /// Episodes whose box reached the goal.
    pub successes: usize,
    /// `successes / episodes`.
    pub success_rate: f64,
    /// Mean steps per episode (all episodes).
    pub mean_steps: f64,
    /// Failed episodes by cause (`collision`, `budget`).
    pub failures: BTreeMap<String, usize>,
    /// Episodes in which the safety mask masked at least one action.
    pub masked_episodes: usize,
    /// Recovery bursts taken, in all.
    pub bursts: u64,
    /// Every episode, in seed order (the seed, success, cause, steps, bursts).
    pub trial_results: Vec<TrialResult>,
}

/// The runner an SLE episode runs with: `runner` with the env's `max_steps` as the budget of
/// its one sub-goal and no trajectory, validated ([`evaluate_sle_runner`] and
/// [`crate::replay::replay_sle_runner_episode`] alike).
pub(crate) fn sle_runner_config(
    env_cfg: &EnvConfig,
    runner: &RunnerConfig,
) -> Result<RunnerConfig> {
    if env_cfg.max_steps == 0 {
        return Err(crate::SimError::BadConfig {
            name: "max_steps".into(),
            value: "0".into(),
            problem: "an SLE episode needs a step limit (the runner's budget)".into(),
        });
    }
    let mut runner = runner.clone();
    runner.budget_per_subgoal = env_cfg.max_steps;
    runner.trajectory_every = 0;
    runner.validate()?;
    Ok(runner)
}

/// One episode of [`evaluate_sle_runner`]: `env` reset with `seed`, its goal the one sub-goal,
/// driven through `runner` (already [`sle_runner_config`]'s), `observe` called at the start and
/// after every step.
pub(crate) fn sle_runner_episode(
    env: &mut PushEnv,
    policy: &mut dyn Policy,
    seed: u64,
    runner: &RunnerConfig,
    observe: &mut dyn FnMut(
        &PushEnv,
        &crate::runner::Transport,
        Option<&crate::runner::TransportStep>,
    ),
) -> Result<crate::TransportOutcome> {
    env.reset(seed)?;
    let goal = env.goal();
    crate::runner::run_transport_observed(env, &[goal], &[], None, policy, runner, observe)
}

/// The SLE's episodes (`episodes`, episode `i` reset with seed `seed_base + i`, as the greedy
/// SLE evaluation seeds them) each driven to the SLE's goal, its one sub-goal, through
/// `runner`'s step rules: with [`RunnerConfig::buildings`], the safety mask (actions that would
/// bring the robot within the margin of a wall are masked, the policy takes its best remaining
/// one) and the recovery bursts, as a building floor's transports and the robot's controller
/// run a policy. There is nothing to plan in an SLE: no re-plan is made (no replanner), and the
/// episode's budget is the env's `max_steps`. With [`RunnerConfig::paper`] every episode takes
/// the steps the plain greedy evaluation takes.
///
/// Errors: `env_cfg.max_steps == 0` (an SLE episode needs a limit), a bad SLE side or
/// configuration, a bad runner configuration.
pub fn evaluate_sle_runner<P, F>(
    sle_size: f32,
    env_cfg: &EnvConfig,
    make_policy: F,
    episodes: usize,
    seed_base: u64,
    runner: &RunnerConfig,
) -> Result<SleRunReport>
where
    P: Policy,
    F: Fn() -> P + Sync,
{
    check_trials(episodes, seed_base)?;
    let runner = sle_runner_config(env_cfg, runner)?;
    // Fail early, on this thread, on a bad SLE side or configuration.
    PushEnv::sle(sle_size, env_cfg.clone())?;
    let results: Vec<Result<(TrialResult, bool)>> = (0..episodes)
        .into_par_iter()
        .map_init(
            || {
                (
                    PushEnv::sle(sle_size, env_cfg.clone())
                        .expect("the env was built once already with the same SLE and config"),
                    make_policy(),
                )
            },
            |(env, policy), i| {
                let seed = seed_base + i as u64;
                let out = sle_runner_episode(env, policy, seed, &runner, &mut |_, _, _| {})?;
                let masked = out.masked_steps > 0;
                Ok((TrialResult::of(seed, out, false), masked))
            },
        )
        .collect();
    let rows = results.into_iter().collect::<Result<Vec<_>>>()?;
    let masked_episodes = rows.iter().filter(|r| r.1).count();
    let trial_results: Vec<TrialResult> = rows.into_iter().map(|r| r.0).collect();
    let successes = trial_results.iter().filter(|t| t.success).count();
    let failures = failure_counts(&trial_results);
    let n = trial_results.len().max(1) as f64;
    Ok(SleRunReport {
        episodes: trial_results.len(),
        successes,
        success_rate: successes as f64 / n,
        mean_steps: trial_results.iter().map(|t| t.steps as f64).sum::<f64>() / n,
        failures,
        masked_episodes,
        bursts: trial_results.iter().map(|t| u64::from(t.bursts)).sum(),
        trial_results,
    })
}
