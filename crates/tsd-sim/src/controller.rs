//! The transport controller of a real (or separately simulated) robot: the buildings runner's
//! logic driven by observed poses and scans instead of the simulator.
//!
//! A [`Controller`] holds the plan (sub-goals, roles, a replanner), a mirror [`PushEnv`] on the
//! map and the policy. Each control period the robot's node hands it what it observed — the
//! robot's pose (odometry), the box's pose (a tag or motion-capture node), the lidar beams —
//! and gets back the command to publish. The mirror env is never simulated: it takes the
//! observed state ([`PushEnv::step_observed`]), and the same [`Transport`] as `tsd eval` runs
//! on it ([`Transport::step_observed`]): sub-goal advance, doorway entries, re-plans, budgets,
//! the wall-safety mask. So a node and `tsd eval` share every decision but the physics.
//!
//! The controller commands zero when the transport has ended (success or failure) and before
//! it has started; the node's own watchdog (`tsd.ros.safety`) stops it on stale or implausible
//! inputs.

use std::sync::Arc;

use tsd_decomp::{DecompConfig, Map, Plan, SubgoalRole};

use crate::eval::PlanTask;
use crate::runner::{FailureCause, Replanner, RunnerConfig, Transport};
use crate::{EnvConfig, Policy, PushEnv, Result, SimError, Vec2};

/// What the robot's sensors reported for one control period.
#[derive(Clone, Debug, PartialEq)]
pub struct Observed {
    /// The robot's centre (map frame, m) and heading (rad).
    pub robot: (Vec2, f32),
    /// The box's centre (map frame, m) and yaw (rad).
    pub object: (Vec2, f32),
    /// The lidar part of the observation (`n_rays` values, ranges / max range), binned from
    /// the real scan; `None`: cast in the map (a robot without a lidar, tests).
    pub lidar: Option<Vec<f32>>,
}

/// The controller's decision for one control period.
#[derive(Clone, Debug, PartialEq)]
pub struct Command {
    /// The action the policy chose (`None` once the transport has ended).
    pub action: Option<usize>,
    /// Linear velocity to command, m/s (0 when ended).
    pub v: f32,
    /// Angular velocity to command, rad/s (0 when ended).
    pub omega: f32,
    /// The index of the sub-goal in force.
    pub subgoal_index: usize,
    /// The sub-goals in force (they change when the runner plans again).
    pub replanned: bool,
    /// Plans made during the transport, beyond the first.
    pub replans: u32,
    /// The action is the runner's, not the policy's: a recovery burst of random allowed
    /// actions after a stall (`RunnerConfig::burst_after_steps`).
    pub burst: bool,
    /// Control periods so far.
    pub steps: u64,
    /// `None` while running; `Some("success")` or `Some("failed: <reason>")` at the end.
    pub outcome: Option<String>,
}

/// The buildings runner on observed states (see the module documentation).
pub struct Controller<P: Policy> {
    env: PushEnv,
    policy: P,
    runner: RunnerConfig,
    subgoals: Vec<Vec2>,
    roles: Vec<SubgoalRole>,
    replanner: Option<Arc<Replanner>>,
    transport: Option<Transport>,
    outcome: Option<String>,
}

impl<P: Policy> std::fmt::Debug for Controller<P> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Controller")
            .field("subgoals", &self.subgoals.len())
            .field("started", &self.transport.is_some())
            .field("outcome", &self.outcome)
            .finish_non_exhaustive()
    }
}

fn failure_text(f: Option<FailureCause>) -> String {
    match f {
        None => "success".into(),
        Some(FailureCause::Collision) => "failed: collision (the robot touched a wall)".into(),
        Some(FailureCause::Budget) => "failed: budget (the step budget ran out)".into(),
    }
}

impl<P: Policy> Controller<P> {
    /// A controller for `plan` on `map` (made with `decomp`; `max_subgoal_distance` `None`:
    /// straight to the goal, no decomposition), the runner `runner`, an env configured as the
    /// policy's (`env_cfg`, the model's with the robot's profile and the object applied).
    pub fn new(
        map: &Map,
        plan: &Plan,
        decomp: &DecompConfig,
        max_subgoal_distance: Option<f32>,
        runner: &RunnerConfig,
        env_cfg: &EnvConfig,
        policy: P,
    ) -> Result<Controller<P>> {
        let parts = PlanTask::new(map, plan, decomp, max_subgoal_distance, runner)?;
        let mut env = PushEnv::on_map(map.clone(), env_cfg.clone())?;
        env.set_step_limit(None);
        let (subgoals, roles, replanner) = parts.into_parts();
        Ok(Controller {
            env,
            policy,
            runner: runner.clone(),
            subgoals,
            roles,
            replanner,
            transport: None,
            outcome: None,
        })
    }

    /// The sub-goals in force (the plan's, or a re-plan's).
    pub fn subgoals(&self) -> &[Vec2] {
        match &self.transport {
            Some(t) => t.subgoals(),
            None => &self.subgoals,
        }
    }

    /// The env configuration the controller reads observations with.
    pub fn env_config(&self) -> &EnvConfig {
        self.env.config()
    }

    /// The last observation handed to the policy.
    pub fn obs(&self) -> &[f32] {
        self.env.obs()
    }

    /// `None` while running, else `"success"` or `"failed: <reason>"`.
    pub fn outcome(&self) -> Option<&str> {
        self.outcome.as_deref()
    }

    /// The decision for the period that starts with observation `seen`. The first call starts
    /// the transport from it; every later one takes it as the outcome of the previous command.
    pub fn act(&mut self, seen: &Observed) -> Result<Command> {
        if self.outcome.is_some() {
            return Ok(self.stopped(false));
        }
        let lidar = seen.lidar.as_deref();
        let mut replanned = false;
        match &mut self.transport {
            None => {
                let goal = self.subgoals[0];
                self.env.set_state(
                    seen.object.0,
                    seen.object.1,
                    seen.robot.0,
                    seen.robot.1,
                    goal,
                )?;
                self.env.set_step_limit(None);
                if let Some(l) = lidar {
                    // The first observation's lidar is the robot's, not the map's.
                    self.env.set_observed_lidar(l)?;
                }
                let mut t =
                    Transport::new(&mut self.env, &self.subgoals, &self.roles, &self.runner)?;
                if let Some(rp) = &self.replanner {
                    t = t.with_replanner(rp.clone());
                }
                if t.is_done() {
                    self.transport = Some(t);
                    self.outcome = Some("success".into());
                    return Ok(self.stopped(false));
                }
                self.transport = Some(t);
            }
            Some(t) => {
                let step = t.step_observed(&mut self.env, seen.robot, seen.object, lidar)?;
                replanned = step.replanned;
                if step.done {
                    self.outcome = Some(failure_text(step.failure));
                    return Ok(self.stopped(replanned));
                }
            }
        }
        let t = self
            .transport
            .as_mut()
            .expect("the transport was started above");
        let allowed = t.allowed_actions(&self.env).to_vec();
        let burst = t.in_burst();
        let action = self.policy.act_masked(self.env.obs(), &allowed);
        let &(v, omega) = self
            .env
            .config()
            .actions
            .get(action)
            .ok_or(SimError::BadAction {
                action: i64::try_from(action).unwrap_or(i64::MAX),
                n_actions: self.env.config().actions.len(),
            })?;
        Ok(Command {
            action: Some(action),
            v,
            omega,
            subgoal_index: t.subgoal_index(),
            replanned,
            replans: t.replans(),
            burst,
            steps: t.steps(),
            outcome: None,
        })
    }

    fn stopped(&self, replanned: bool) -> Command {
        let (k, replans, steps) = match &self.transport {
            Some(t) => (t.subgoal_index(), t.replans(), t.steps()),
            None => (0, 0, 0),
        };
        Command {
            action: None,
            v: 0.0,
            omega: 0.0,
            subgoal_index: k,
            replanned,
            replans,
            burst: false,
            steps,
            outcome: self.outcome.clone(),
        }
    }
}
