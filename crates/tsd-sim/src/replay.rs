//! Replays: one trial of an evaluation run again, deterministically, with everything an
//! animation draws recorded at every step (see [`crate::render::save_gif`]).
//!
//! On a map, [`replay_trial`] repeats what [`crate::evaluate`] does for trial `i` — a fresh env,
//! [`PushEnv::place_for_transport`] from seed `seed + i`, the same sub-goal runner loop
//! ([`run_transport_observed`]) — so the replayed outcome equals the evaluated one
//! ([`TrialReplay::matches`] checks it). In the SLE, [`SleWatch`] wraps the environments of a
//! greedy evaluation: it notes the outcome of one episode seed during the evaluation itself,
//! and records that episode when it is run again on its own.

use tsd_decomp::{DecompConfig, Map, Plan};

use crate::eval::{EvalTask, PlanTask};
use crate::render::{BodySizes, Pose};
use crate::runner::run_transport_observed;
use crate::{
    EndReason, EnvConfig, Environment, EvalConfig, Policy, PushEnv, Result, SimError, StepOutcome,
    TransportOutcome, TrialResult, Vec2,
};

/// The state of one moment of a recorded run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReplayStep {
    /// The robot's pose.
    pub robot: Pose,
    /// The box's pose.
    pub box_pose: Pose,
    /// The goal pushed toward now: the current sub-goal (the goal for the last).
    pub goal: Vec2,
    /// The current sub-goal's index in the plan in force.
    pub subgoal_index: usize,
    /// The plan in force: 0 the first one, `i` the `i`-th re-plan ([`Recording::replans`]).
    pub plan_index: usize,
}

/// A run recorded step by step: the start and the state after each step.
#[derive(Clone, Debug)]
pub struct Recording {
    /// The map the run is on (in the SLE: the episode's layout).
    pub map: Map,
    /// The sizes of the bodies, from the env's configuration.
    pub bodies: BodySizes,
    /// Lidar beams per step.
    pub n_rays: usize,
    /// The start and the state after every step (`n_steps() + 1` entries).
    pub steps: Vec<ReplayStep>,
    /// The lidar hits of every entry of `steps`, `n_rays` each, in the map frame.
    pub lidar: Vec<Vec2>,
    /// The plans made by recovery, in order.
    pub replans: Vec<Plan>,
    /// The sub-goals in force under each plan: the first plan's, then each re-plan's
    /// (`plans[s.plan_index]` at step `s`; empty in the SLE, which has no plan).
    pub plans: Vec<Vec<Vec2>>,
    /// Whether the run succeeded, once it has ended (`None` while it runs).
    pub success: Option<bool>,
    /// The world rectangle `(min, max)` an animation shows (`None`: the map's bounds; in the
    /// SLE, whose layouts differ in size, [`SleWatch`] sets the whole square).
    pub view: Option<(Vec2, Vec2)>,
}

impl Recording {
    /// An empty recording of a run in `env`.
    fn new(env: &PushEnv) -> Recording {
        Recording {
            map: env.map().clone(),
            bodies: BodySizes::from_config(env.config()),
            n_rays: env.lidar_ranges().len(),
            steps: Vec::new(),
            lidar: Vec::new(),
            replans: Vec::new(),
            plans: Vec::new(),
            success: None,
            view: None,
        }
    }

    /// The number of steps recorded (after the start).
    pub fn n_steps(&self) -> usize {
        self.steps.len().saturating_sub(1)
    }

    /// The lidar hits of entry `i` of [`Recording::steps`].
    pub fn lidar_at(&self, i: usize) -> &[Vec2] {
        self.lidar
            .get(i * self.n_rays..(i + 1) * self.n_rays)
            .unwrap_or(&[])
    }

    /// The box's centre at every entry of [`Recording::steps`].
    pub fn box_trail(&self) -> Vec<Vec2> {
        self.steps.iter().map(|s| s.box_pose.position).collect()
    }

    /// Note the env's state now, pushing toward `goal` (sub-goal `k` of plan `plan_index`).
    fn push(&mut self, env: &PushEnv, goal: Vec2, subgoal_index: usize, plan_index: usize) {
        let info = env.info();
        self.steps.push(ReplayStep {
            robot: Pose::new(info.robot_pos, info.robot_heading_rad),
            box_pose: Pose::new(info.box_pos, info.box_yaw_rad),
            goal,
            subgoal_index,
            plan_index,
        });
        // Beam i leaves at heading + 2π i / n (the lidar's own layout).
        let n = self.n_rays.max(1) as f32;
        let (p, heading) = (info.robot_pos, info.robot_heading_rad);
        self.lidar
            .extend(env.lidar_ranges().iter().enumerate().map(|(i, r)| {
                p + Vec2::from_angle(heading + std::f32::consts::TAU * i as f32 / n) * *r
            }));
    }
}

/// What the evaluation ran: the map, its plan, the planner's settings and `d_max`.
pub struct PlannedMap<'a> {
    /// The map.
    pub map: &'a tsd_decomp::Map,
    /// The plan evaluated.
    pub plan: &'a tsd_decomp::Plan,
    /// The planner's settings (for re-plans).
    pub decomp: &'a tsd_decomp::DecompConfig,
    /// `d_max` (`None`: without decomposition).
    pub dmax: Option<f32>,
}

/// One trial of a map evaluation, run again and recorded.
#[derive(Clone, Debug)]
pub struct TrialReplay {
    /// The trial's seed.
    pub seed: u64,
    /// Everything that happened, step by step.
    pub recording: Recording,
    /// The runner's outcome.
    pub outcome: TransportOutcome,
}

impl TrialReplay {
    /// Whether the replay ended as the evaluated `trial` did: the same seed, success, cause,
    /// steps, sub-goals reached, re-plans and (bit for bit) distances travelled.
    pub fn matches(&self, trial: &TrialResult) -> bool {
        let o = &self.outcome;
        self.seed == trial.seed
            && o.success == trial.success
            && o.failure == trial.failure
            && o.steps == trial.steps
            && o.subgoals_reached == trial.subgoals_reached
            && o.replans == trial.replans
            && o.box_travel_m.to_bits() == trial.object_travel_m.to_bits()
            && o.robot_travel_m.to_bits() == trial.robot_travel_m.to_bits()
    }
}

/// Run trial `trial` of [`crate::evaluate`]`(task, env_cfg, _, cfg)` again with `policy` (a
/// fresh one, as the evaluation's workers make), recording every step.
///
/// Errors: a trial index not below `cfg.trials`, and whatever the evaluation would refuse.
pub fn replay_trial(
    task: &EvalTask<'_>,
    env_cfg: &EnvConfig,
    policy: &mut dyn Policy,
    cfg: &EvalConfig,
    trial: usize,
) -> Result<TrialReplay> {
    crate::check_trials(cfg.trials, cfg.seed)?;
    if trial >= cfg.trials {
        return Err(SimError::BadConfig {
            name: "trial".into(),
            value: trial.to_string(),
            problem: format!("must be below the number of trials, {}", cfg.trials),
        });
    }
    let first = *task.subgoals.first().ok_or_else(|| SimError::BadConfig {
        name: "subgoals".into(),
        value: "[]".into(),
        problem: "a replay needs at least one sub-goal".into(),
    })?;
    let seed = cfg.seed + trial as u64;
    let mut env = PushEnv::on_map(task.map.clone(), env_cfg.clone())?;
    env.place_for_transport(task.box_start, first, seed)?;
    let mut rec = Recording::new(&env);
    let outcome = run_transport_observed(
        &mut env,
        task.subgoals,
        task.roles,
        task.replanner.clone(),
        policy,
        &cfg.runner,
        &mut |env, t, step| {
            if rec.plans.is_empty() {
                rec.plans.push(t.subgoals().to_vec());
            }
            if step.is_some_and(|s| s.replanned) {
                if let Some(p) = t.replan() {
                    rec.replans.push(p.clone());
                    rec.plans.push(t.subgoals().to_vec());
                }
            }
            let k = t.subgoal_index();
            rec.push(env, t.subgoals()[k], k, rec.replans.len());
        },
    )?;
    rec.success = Some(outcome.success);
    Ok(TrialReplay {
        seed,
        recording: rec,
        outcome,
    })
}

/// [`replay_trial`] of the evaluation [`crate::evaluate_plan`] runs with the same arguments.
#[allow(clippy::too_many_arguments)] // evaluate_plan's arguments, and the trial
pub fn replay_plan_trial(
    map: &Map,
    plan: &Plan,
    decomp: &DecompConfig,
    max_subgoal_distance: Option<f32>,
    env_cfg: &EnvConfig,
    policy: &mut dyn Policy,
    cfg: &EvalConfig,
    trial: usize,
) -> Result<TrialReplay> {
    let parts = PlanTask::new(map, plan, decomp, max_subgoal_distance, &cfg.runner)?;
    // The SLE side and the shortest path are labels of the report; a replay uses neither.
    let task = parts.task(map, plan, 0.0, max_subgoal_distance);
    replay_trial(&task, env_cfg, policy, cfg, trial)
}

/// Episode `seed` of [`crate::evaluate_sle_runner`]`(sle_size, env_cfg, _, _, _, runner)` run
/// again with `policy` (a fresh one, as the evaluation's workers make), recording every step;
/// [`TrialReplay::matches`] checks it against the evaluation's row of that seed.
///
/// Errors: whatever the evaluation would refuse.
pub fn replay_sle_runner_episode(
    sle_size: f32,
    env_cfg: &EnvConfig,
    policy: &mut dyn Policy,
    seed: u64,
    runner: &crate::RunnerConfig,
) -> Result<TrialReplay> {
    let runner = crate::eval::sle_runner_config(env_cfg, runner)?;
    let mut env = PushEnv::sle(sle_size, env_cfg.clone())?;
    let mut rec: Option<Recording> = None;
    let outcome =
        crate::eval::sle_runner_episode(&mut env, policy, seed, &runner, &mut |env, t, _| {
            // The episode's layout is drawn by the reset, before the first call.
            let rec = rec.get_or_insert_with(|| {
                let mut r = Recording::new(env);
                r.view = sle_view(env);
                r
            });
            let k = t.subgoal_index();
            rec.push(env, t.subgoals()[k], k, 0);
        })?;
    let mut recording = rec.ok_or_else(|| SimError::BadConfig {
        name: "seed".into(),
        value: seed.to_string(),
        problem: "the replay recorded nothing".into(),
    })?;
    recording.success = Some(outcome.success);
    Ok(TrialReplay {
        seed,
        recording,
        outcome,
    })
}

/// The rectangle an SLE animation shows: the whole square and a margin (the layouts differ in
/// size).
fn sle_view(env: &PushEnv) -> Option<(Vec2, Vec2)> {
    env.sle_size().map(|l| {
        let m = (0.03 * l).max(0.2);
        (Vec2::splat(-m), Vec2::splat(l + m))
    })
}

/// How one SLE episode ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SleOutcome {
    /// Steps taken.
    pub steps: u64,
    /// Whether the box reached the goal.
    pub success: bool,
    /// How the env ended it (`None`: still running, or cut by a step limit of the caller's).
    pub end: EndReason,
}

/// A [`PushEnv`] that notes how the episode of one seed ends and, if asked, records it; it
/// steps exactly as the env it wraps.
pub struct SleWatch {
    env: PushEnv,
    watch: Option<u64>,
    record: bool,
    watching: bool,
    outcome: Option<SleOutcome>,
    recording: Option<Recording>,
}

impl SleWatch {
    /// Wrap `env`, watching the episode seeded `watch` (`None`: none), recording it if `record`.
    pub fn new(env: PushEnv, watch: Option<u64>, record: bool) -> SleWatch {
        SleWatch {
            env,
            watch,
            record,
            watching: false,
            outcome: None,
            recording: None,
        }
    }

    /// How the watched episode ended (or stands), if this env ran it.
    pub fn outcome(&self) -> Option<SleOutcome> {
        self.outcome
    }

    /// The watched episode's recording, if this env ran it with recording on.
    pub fn into_recording(self) -> Option<Recording> {
        self.recording
    }

    fn note(&mut self) {
        let info = self.env.info();
        self.outcome = Some(SleOutcome {
            steps: u64::from(info.steps),
            success: info.end == EndReason::Success,
            end: info.end,
        });
        if let Some(rec) = self.recording.as_mut() {
            rec.push(&self.env, info.goal, 0, 0);
            rec.success = (info.end != EndReason::None).then_some(info.end == EndReason::Success);
        }
    }
}

impl Environment for SleWatch {
    fn obs_dim(&self) -> usize {
        Environment::obs_dim(&self.env)
    }

    fn n_actions(&self) -> usize {
        Environment::n_actions(&self.env)
    }

    fn reset(&mut self, seed: u64, obs: &mut [f32]) -> Result<()> {
        Environment::reset(&mut self.env, seed, obs)?;
        self.watching = self.watch == Some(seed);
        if self.watching {
            if self.record {
                let mut rec = Recording::new(&self.env);
                rec.view = sle_view(&self.env);
                self.recording = Some(rec);
            }
            self.note();
        }
        Ok(())
    }

    fn step(&mut self, action: usize, obs: &mut [f32]) -> Result<StepOutcome> {
        let out = Environment::step(&mut self.env, action, obs)?;
        if self.watching {
            self.note();
        }
        Ok(out)
    }
}
