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
//!
//! [`Transport`] is the runner one step at a time (what `tsd/Transport-v0` wraps);
//! [`run_transport`] is a loop over it. With [`RunnerConfig::default`] it is exactly the
//! paper's Algorithm 5 (what `tsd reproduce` uses). [`RunnerConfig::buildings`] adds what real
//! floors need, beyond the paper:
//! - **passage entries**: a sub-goal on a doorway's axis before it
//!   ([`SubgoalRole::PassageEntry`]) is reached only within `entry_radius_m`, so the box
//!   enters square (within `entry_turn_radius_m` where the way turns there by 60° or more,
//!   so that a box carried along a corridor comes to rest in front of a door in its side);
//! - **recovery**: when the box stalls (no progress toward the current sub-goal for
//!   `stall_steps`), leaves the corridor between two sub-goals by more than `off_course_m`,
//!   or spends a sub-goal's budget, the task is planned again from where the box is (with a
//!   [`Replanner`]), at most `max_replans` times and within the first plan's total budget;
//!   and when the box has made no progress for `burst_after_steps` (60), the runner takes
//!   `burst_steps` (15) actions of its own, each drawn uniformly from the allowed ones (a turn
//!   in place only where the footprint, turned, keeps 1 cm beyond the collision margin): a
//!   greedy policy that holds the box in a dead end (pressed into a corner, or circling it)
//!   repeats itself, and a burst moves it out. During a burst
//!   [`Transport::allowed_actions`] allows only the drawn action, so every caller that honours
//!   the mask takes it; the draws are seeded by the transport's start, so a trial replays
//!   exactly;
//! - **safety**: actions that would bring the robot within `safety_margin_m` of a wall within
//!   the next control period (predicted from its pose and the command) are masked, and the
//!   policy picks its best remaining action ([`Policy::act_masked`]); turning in place is never
//!   masked.

use std::sync::Arc;

use serde::{Deserialize, Serialize};
use tsd_decomp::{DecompConfig, Decomposer, Map, Plan, SubgoalRole, WallIndex};

use crate::{EndReason, Policy, PushEnv, Result, SimError, StepInfo, StepResult, Vec2};

/// The largest step budget of one sub-goal: 100 times the paper's 1000 (a trial of a few
/// sub-goals at this budget already runs for minutes; 2^32 - 1 ran for hours and could not be
/// interrupted from Python).
pub const MAX_BUDGET_PER_SUBGOAL: u32 = 100_000;

/// The clearance a recovery burst keeps beyond the collision margin when it draws a turn in
/// place, m ([`Transport::allowed_actions`]).
pub const BURST_TURN_MARGIN_M: f32 = 0.01;

/// How far ahead of a rectangular robot driving straight the safety mask wants clear floor
/// where its circumscribed disc does not fit (a passage narrower than its diagonal), m.
pub const LANE_AHEAD_M: f32 = 0.2;

/// The safety margin of the buildings runner, m ([`RunnerConfig::buildings`]'s
/// `safety_margin_m`; the planner keeps it, with the collision margin, beside a robot wider
/// than the object: [`crate::Pair::decomp_config`]).
pub const BUILDINGS_SAFETY_MARGIN_M: f32 = 0.03;

/// The most re-plans of one transport [`RunnerConfig::max_replans`] takes.
pub const MAX_REPLANS: u32 = 1000;

/// The sub-goal tolerance ε_s of Algorithm 5, m ([`RunnerConfig::subgoal_radius_m`]'s
/// default; `tsd._tsd.SUBGOAL_RADIUS_M` in Python).
pub const DEFAULT_SUBGOAL_RADIUS_M: f32 = 0.5;

/// The step budget of each sub-goal of Algorithm 5 ([`RunnerConfig::budget_per_subgoal`]'s
/// default; `tsd._tsd.SUBGOAL_BUDGET` in Python).
pub const DEFAULT_BUDGET_PER_SUBGOAL: u32 = 1000;

/// Where a robot at `p`, heading `th`, is after `t` seconds of the command `(v, w)`: its
/// centre and heading (the unicycle's arc).
fn predicted_pose(p: Vec2, th: f32, v: f32, w: f32, t: f32) -> (Vec2, f32) {
    if w.abs() < 1e-6 {
        (p + Vec2::from_angle(th) * (v * t), th)
    } else {
        let rad = v / w;
        (
            p + Vec2::new(
                rad * ((th + w * t).sin() - th.sin()),
                rad * (th.cos() - (th + w * t).cos()),
            ),
            th + w * t,
        )
    }
}

/// The walls the safety mask measures a robot's predicted footprint against: the replanner's,
/// else those of the env's map, built on the first call into `walls` (without decomposition
/// there is no replanner).
fn mask_walls<'a>(
    replanner: &'a Option<Arc<Replanner>>,
    walls: &'a mut Option<Arc<WallIndex>>,
    env: &PushEnv,
) -> &'a WallIndex {
    match replanner {
        Some(rp) => rp.walls(),
        None => walls.get_or_insert_with(|| Arc::new(WallIndex::new(env.map()))),
    }
}

/// [`RunnerConfig::entry_turn_radius_m`] of the buildings runner, m: a box carried along a
/// corridor to a door in its side, reached at 0.3 m, slid past the door (the burger's
/// rectangle in the office corridor, 200 trials: 0.025 at 0.3 m, 0.565 at 0.4, 0.77 at 0.45
/// and 0.5; the Waffle Pi's 2 kg box there 0.96, 0.975, 0.97, 0.895: docs/results.md,
/// "part 10").
pub const BUILDINGS_ENTRY_TURN_RADIUS_M: f32 = 0.45;

/// The least turn of the way at a passage entry for [`RunnerConfig::entry_turn_radius_m`],
/// rad (60°).
pub const ENTRY_TURN_RAD: f32 = std::f32::consts::FRAC_PI_3;

/// Parameters of [`run_transport`] and [`Transport`].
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
    /// A passage-entry sub-goal is reached this close, m (`None`: `subgoal_radius_m`, as in
    /// the paper, which has no such sub-goals).
    pub entry_radius_m: Option<f32>,
    /// A passage-entry sub-goal where the way turns (the way in, from the previous sub-goal,
    /// and the way on, to the next, at least [`ENTRY_TURN_RAD`] apart) is reached this close,
    /// m (`None`: `entry_radius_m` there too). A box carried along a corridor to a door in its
    /// side is still moving when it reaches the entry and slides past the door; reached
    /// earlier, it comes to rest in front of it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub entry_turn_radius_m: Option<f32>,
    /// Plan again from the box when it stalls, goes off course or spends a budget (needs a
    /// [`Replanner`]; off in the paper's runner).
    pub recovery: bool,
    /// Recovery: steps without `stall_progress_m` of progress toward the current sub-goal that
    /// count as a stall.
    pub stall_steps: u32,
    /// Recovery: the progress that resets the stall count, m.
    pub stall_progress_m: f32,
    /// Recovery: the box is off course when it is farther than this from the straight segment
    /// between the previous and the current sub-goal, m.
    pub off_course_m: f32,
    /// Recovery: the most plans made after the first.
    pub max_replans: u32,
    /// Mask actions that would bring the robot this close to a wall (`None`: no masking; the
    /// robot's own collision margin is added).
    pub safety_margin_m: Option<f32>,
    /// Recovery: after this many steps without `stall_progress_m` of progress toward the
    /// current sub-goal (counted as for `stall_steps`; again at every multiple), the runner takes
    /// `burst_steps` actions of its own, each drawn uniformly from the allowed ones, before
    /// the policy drives again (0: never). A greedy policy that holds the box in a dead end
    /// repeats itself; the burst moves the robot and the box out of it.
    pub burst_after_steps: u32,
    /// Recovery: the length of one burst of random allowed actions, steps (0: no bursts).
    pub burst_steps: u32,
}

impl Default for RunnerConfig {
    fn default() -> Self {
        RunnerConfig {
            subgoal_radius_m: DEFAULT_SUBGOAL_RADIUS_M,
            goal_radius_m: None,
            budget_per_subgoal: DEFAULT_BUDGET_PER_SUBGOAL,
            trajectory_every: 5,
            entry_radius_m: None,
            entry_turn_radius_m: None,
            recovery: false,
            stall_steps: 200,
            stall_progress_m: 0.1,
            off_course_m: 1.0,
            max_replans: 10,
            safety_margin_m: None,
            burst_after_steps: 0,
            burst_steps: 0,
        }
    }
}

impl RunnerConfig {
    /// The paper's Algorithm 5 (the default).
    pub fn paper() -> Self {
        RunnerConfig::default()
    }

    /// The runner for building floors: passage entries reached within 0.3 m (0.45 m where
    /// the way turns there by 60° or more), recovery by re-planning and by bursts of 15 random
    /// allowed actions after 60 steps without progress, and actions that would touch a wall
    /// masked (3 cm margin).
    pub fn buildings() -> Self {
        RunnerConfig {
            entry_radius_m: Some(0.3),
            entry_turn_radius_m: Some(BUILDINGS_ENTRY_TURN_RADIUS_M),
            recovery: true,
            safety_margin_m: Some(BUILDINGS_SAFETY_MARGIN_M),
            burst_after_steps: 60,
            burst_steps: 15,
            ..RunnerConfig::default()
        }
    }

    /// The runner called `name` (`paper` or `buildings`).
    pub fn named(name: &str) -> Result<Self> {
        match name {
            "paper" => Ok(RunnerConfig::paper()),
            "buildings" => Ok(RunnerConfig::buildings()),
            other => Err(SimError::BadConfig {
                name: "runner".into(),
                value: other.into(),
                problem: "unknown runner (expected `paper` or `buildings`)".into(),
            }),
        }
    }

    /// Check every field's range.
    pub fn validate(&self) -> Result<()> {
        let bad = |name: &str, v: String, problem: &str| SimError::BadConfig {
            name: name.into(),
            value: v,
            problem: problem.into(),
        };
        let pos = |x: f32| x.is_finite() && x > 0.0;
        if !pos(self.subgoal_radius_m) {
            return Err(bad(
                "subgoal_radius_m",
                self.subgoal_radius_m.to_string(),
                "must be finite and positive",
            ));
        }
        for (name, v) in [
            ("goal_radius_m", self.goal_radius_m),
            ("entry_radius_m", self.entry_radius_m),
            ("entry_turn_radius_m", self.entry_turn_radius_m),
        ] {
            if let Some(r) = v.filter(|r| !pos(*r)) {
                return Err(bad(name, r.to_string(), "must be finite and positive"));
            }
        }
        if !(1..=MAX_BUDGET_PER_SUBGOAL).contains(&self.budget_per_subgoal) {
            return Err(bad(
                "budget_per_subgoal",
                self.budget_per_subgoal.to_string(),
                &format!("must be in 1..={MAX_BUDGET_PER_SUBGOAL} steps"),
            ));
        }
        if self.max_replans > MAX_REPLANS {
            return Err(bad(
                "max_replans",
                self.max_replans.to_string(),
                &format!("must be at most {MAX_REPLANS}"),
            ));
        }
        if self.recovery {
            if self.stall_steps == 0 {
                return Err(bad("stall_steps", "0".into(), "must be at least 1"));
            }
            for (name, v) in [
                ("stall_progress_m", self.stall_progress_m),
                ("off_course_m", self.off_course_m),
            ] {
                if !pos(v) {
                    return Err(bad(name, v.to_string(), "must be finite and positive"));
                }
            }
        }
        if let Some(m) = self
            .safety_margin_m
            .filter(|m| !(m.is_finite() && *m >= 0.0))
        {
            return Err(bad(
                "safety_margin_m",
                m.to_string(),
                "must be finite and >= 0",
            ));
        }
        Ok(())
    }
}

/// Why a transport failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FailureCause {
    /// The robot touched a wall.
    Collision,
    /// A sub-goal's step budget was spent (with recovery: the total budget, or every re-plan).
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
    /// Sub-goals reached (of the plan in force at the end; equal to `n_subgoals` on success).
    pub subgoals_reached: usize,
    /// The number of sub-goals of the plan in force at the end.
    pub n_subgoals: usize,
    /// Plans made after the first (recovery).
    pub replans: u32,
    /// Steps at which at least one action was masked (safety).
    pub masked_steps: u64,
    /// Bursts of random allowed actions taken (recovery, `burst_after_steps`).
    pub bursts: u32,
    /// The box's centre at the start, every `trajectory_every` steps and at the end.
    pub box_trajectory: Vec<Vec2>,
}

/// What a [`Transport`] needs to plan again from where the box is: the map's decomposer, the
/// settings and the goal.
#[derive(Debug)]
pub struct Replanner {
    decomposer: Decomposer,
    cfg: DecompConfig,
    goal: Vec2,
}

impl Replanner {
    /// A replanner for the task ending at `goal` on `map` with the decomposition `cfg`.
    /// The settings are checked as [`tsd_decomp::decompose()`] checks them, here and not at
    /// the first re-plan.
    pub fn new(map: &Map, cfg: &DecompConfig, goal: Vec2) -> Result<Replanner> {
        cfg.validate()?;
        Ok(Replanner {
            decomposer: Decomposer::new(map, cfg.cell_m)?,
            cfg: cfg.clone(),
            goal,
        })
    }

    /// A replanner for `plan`'s task (to its goal) on `map`, with the decomposition `plan`
    /// records ([`Plan::decomposition`]): for a plan made for another object or robot than the
    /// paper pair, the whole decomposition it was made with (its object's clearances); else its
    /// L, d_max and clearance (the settings such a plan does not record are [`DecompConfig`]'s
    /// defaults, those of [`tsd_decomp::decompose()`] with L and d_max).
    pub fn for_plan(map: &Map, plan: &Plan) -> Result<Replanner> {
        Replanner::new(
            map,
            &plan.decomposition(),
            Vec2::new(plan.goal[0], plan.goal[1]),
        )
    }

    /// The decomposition re-plans are made with.
    pub fn config(&self) -> &DecompConfig {
        &self.cfg
    }

    /// The map's wall index.
    pub fn walls(&self) -> &WallIndex {
        self.decomposer.walls()
    }

    /// A plan from the box at `p` to the goal. A box closer to a wall than the minimum
    /// clearance is planned from the nearest point (within 0.6 m, or twice the minimum
    /// clearance for an object that needs more) that has it.
    pub fn plan_from(&self, p: Vec2) -> Result<Plan> {
        let walls = self.decomposer.walls();
        let need = self.cfg.min_clearance_m + 0.02;
        let start = if walls.clear_of(p, need) && self.decomposer.map().is_free(p) {
            p
        } else {
            let mut found = None;
            // 12 rings of 5 cm (0.6 m) for the paper's box (min clearance 0.25 m).
            let rings = ((2.0 * self.cfg.min_clearance_m / 0.05).ceil() as usize).max(12);
            'rings: for ring in 1..=rings {
                let r = ring as f32 * 0.05;
                for k in 0..(8 * ring) {
                    let a = k as f32 * std::f32::consts::TAU / (8 * ring) as f32;
                    let q = p + Vec2::from_angle(a) * r;
                    if self.decomposer.map().is_free(q) && walls.clear_of(q, need) {
                        found = Some(q);
                        break 'rings;
                    }
                }
            }
            found.unwrap_or(p)
        };
        Ok(self.decomposer.plan(start, self.goal, &self.cfg)?)
    }
}

/// One step of a [`Transport`].
#[derive(Clone, Debug, PartialEq)]
pub struct TransportStep {
    /// The env's reward for the step (toward the sub-goal in force during it).
    pub reward: f32,
    /// The env's step information after it.
    pub info: StepInfo,
    /// Whether the transport ended with this step.
    pub done: bool,
    /// Whether it ended in success.
    pub success: bool,
    /// Why it failed, if it did.
    pub failure: Option<FailureCause>,
    /// Whether the current sub-goal changed (reached, or a new plan).
    pub advanced: bool,
    /// Whether the task was planned again during this step.
    pub replanned: bool,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Status {
    Running,
    Done(Option<FailureCause>),
}

/// Algorithm 5 one step at a time, on an env the caller owns (see the module documentation).
///
/// ```text
/// let mut t = Transport::new(&mut env, &subgoals, &roles, &cfg)?;
/// while !t.is_done() { let a = policy.act_masked(env.obs(), t.allowed_actions(&env)); t.step(&mut env, a)?; }
/// let outcome = t.finish(&mut env);
/// ```
#[derive(Clone, Debug)]
pub struct Transport {
    subgoals: Vec<Vec2>,
    roles: Vec<SubgoalRole>,
    cfg: RunnerConfig,
    goal_radius: f32,
    k: usize,
    steps: u64,
    budget_used: u32,
    total_budget: u64,
    saved_limit: Option<u32>,
    start: StepInfo,
    trajectory: Vec<Vec2>,
    status: Status,
    replanner: Option<Arc<Replanner>>,
    replans: u32,
    masked_steps: u64,
    stall_best: f32,
    stall_since: u32,
    /// Steps of the current burst still to take (0: the policy drives).
    burst_left: u32,
    /// This step's draw of the burst (`Some` during a burst): which allowed action it takes.
    burst_draw: Option<u64>,
    bursts: u32,
    rng: rand_chacha::ChaCha8Rng,
    allowed: Vec<bool>,
    plan: Option<Plan>,
    /// The walls the safety mask keeps the robot from: the replanner's, else built from the
    /// env's map on the first [`Transport::allowed_actions`] (without decomposition there is
    /// no replanner, and the mask still applies).
    walls: Option<Arc<WallIndex>>,
}

impl Transport {
    /// Start a transport through `subgoals` (with their `roles`; empty: all on the path) from
    /// the env's current state (placed with [`PushEnv::place_for_transport`] or
    /// [`PushEnv::set_state`]). The env's step limit is switched off until [`Transport::finish`].
    ///
    /// Errors: an empty sub-goal list, a non-finite sub-goal, `roles` of another length, a bad
    /// configuration, an env whose episode has ended.
    pub fn new(
        env: &mut PushEnv,
        subgoals: &[Vec2],
        roles: &[SubgoalRole],
        cfg: &RunnerConfig,
    ) -> Result<Transport> {
        if subgoals.is_empty() {
            return Err(SimError::BadConfig {
                name: "subgoals".into(),
                value: "[]".into(),
                problem: "a transport needs at least one sub-goal".into(),
            });
        }
        if !roles.is_empty() && roles.len() != subgoals.len() {
            return Err(SimError::BadLength {
                what: "sub-goal roles".into(),
                expected: subgoals.len(),
                got: roles.len(),
            });
        }
        cfg.validate()?;
        let goal_radius = cfg.goal_radius_m.unwrap_or(env.config().success_radius_m);
        if !(goal_radius.is_finite() && goal_radius > 0.0) {
            return Err(SimError::BadConfig {
                name: "goal_radius_m".into(),
                value: goal_radius.to_string(),
                problem: "must be finite and positive".into(),
            });
        }
        if env.needs_reset() {
            return Err(SimError::ResetNeeded);
        }
        let saved_limit = env.step_limit();
        env.set_step_limit(None);
        let start = env.info();
        let mut t = Transport {
            subgoals: subgoals.to_vec(),
            roles: role_list(roles, subgoals.len()),
            cfg: cfg.clone(),
            goal_radius,
            k: 0,
            steps: 0,
            budget_used: 0,
            total_budget: u64::from(cfg.budget_per_subgoal) * subgoals.len() as u64,
            saved_limit,
            trajectory: if cfg.trajectory_every > 0 {
                vec![start.box_pos]
            } else {
                Vec::new()
            },
            start,
            status: Status::Running,
            replanner: None,
            replans: 0,
            masked_steps: 0,
            stall_best: f32::INFINITY,
            stall_since: 0,
            burst_left: 0,
            burst_draw: None,
            bursts: 0,
            rng: burst_rng(&start),
            allowed: vec![true; env.config().actions.len()],
            plan: None,
            walls: None,
        };
        if let Err(e) = env.set_goal(t.subgoals[0]) {
            env.set_step_limit(saved_limit);
            return Err(e);
        }
        // Sub-goals already reached at the start count as reached.
        if t.advance(env)? {
            t.status = Status::Done(None);
        }
        t.reset_stall(env);
        Ok(t)
    }

    /// Give the transport a replanner (recovery uses it; the safety mask uses its walls).
    pub fn with_replanner(mut self, replanner: Arc<Replanner>) -> Transport {
        self.walls = None;
        self.replanner = Some(replanner);
        self
    }

    /// Give the safety mask the walls of the env's map, built once by the caller (without
    /// them and without a replanner, the first [`Transport::allowed_actions`] builds them).
    pub fn with_walls(mut self, walls: Arc<WallIndex>) -> Transport {
        self.walls = Some(walls);
        self
    }

    /// Whether the transport has ended.
    pub fn is_done(&self) -> bool {
        self.status != Status::Running
    }

    /// The current sub-goal's index.
    pub fn subgoal_index(&self) -> usize {
        self.k.min(self.subgoals.len() - 1)
    }

    /// The sub-goals in force (they change when the task is planned again).
    pub fn subgoals(&self) -> &[Vec2] {
        &self.subgoals
    }

    /// The latest plan made by recovery (`None` before any).
    pub fn replan(&self) -> Option<&Plan> {
        self.plan.as_ref()
    }

    /// Plans made after the first.
    pub fn replans(&self) -> u32 {
        self.replans
    }

    /// Bursts of random allowed actions started so far (recovery, `burst_after_steps`).
    pub fn bursts(&self) -> u32 {
        self.bursts
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    fn radius(&self, k: usize) -> f32 {
        if k + 1 == self.subgoals.len() {
            self.goal_radius
        } else if self.roles[k] == SubgoalRole::PassageEntry {
            let straight = self.cfg.entry_radius_m.unwrap_or(self.cfg.subgoal_radius_m);
            match self.cfg.entry_turn_radius_m {
                Some(r) if self.turns_at(k) => r,
                _ => straight,
            }
        } else {
            self.cfg.subgoal_radius_m
        }
    }

    /// Whether the way turns at sub-goal `k` by at least [`ENTRY_TURN_RAD`]: the way in (from
    /// sub-goal `k - 1`) and the way on (to `k + 1`); false for the first and the last.
    fn turns_at(&self, k: usize) -> bool {
        if k == 0 || k + 1 >= self.subgoals.len() {
            return false;
        }
        let (a, b) = (
            self.subgoals[k] - self.subgoals[k - 1],
            self.subgoals[k + 1] - self.subgoals[k],
        );
        let (la, lb) = (a.length(), b.length());
        la > 1e-6 && lb > 1e-6 && a.dot(b) <= la * lb * ENTRY_TURN_RAD.cos()
    }

    /// Move past every sub-goal the box is within reach of; whether the last was passed.
    fn advance(&mut self, env: &mut PushEnv) -> Result<bool> {
        let last = self.subgoals.len() - 1;
        while self.k <= last && env.info().d_og_m <= self.radius(self.k) {
            self.k += 1;
            if self.k <= last {
                env.set_goal(self.subgoals[self.k])?;
            }
        }
        Ok(self.k > last)
    }

    fn reset_stall(&mut self, env: &PushEnv) {
        self.stall_best = env.info().d_og_m;
        self.stall_since = 0;
        // Progress (a sub-goal reached, a new plan) ends a burst: the policy drives again.
        self.burst_left = 0;
        self.burst_draw = None;
    }

    /// The actions allowed now (all, unless `safety_margin_m` is set).
    ///
    /// A disc robot: an action is masked when the robot's predicted disc after half and after
    /// all of the control period comes within the margin of a wall, unless its centre gains
    /// distance from the walls; turning in place never is (a disc's turn cannot touch a wall).
    ///
    /// A rectangular robot (the TurtleBot3s) keeps the disc's rule and adds its rectangle, at
    /// the predicted pose (position and heading) after half and after all of the period:
    /// - a move is allowed when the disc's rule allows it and the rectangle keeps
    ///   [`BURST_TURN_MARGIN_M`] beyond the collision margin (or its gap grows): the centre
    ///   gaining distance let a turning move swing a rear corner into a pillar;
    /// - or, straight on, in a passage the disc does not fit across (the free width across
    ///   the heading, at the centre, the front or [`LANE_AHEAD_M`] ahead, is below the
    ///   disc's diameter plus the margins), when the rectangle lengthened by
    ///   [`LANE_AHEAD_M`] keeps the margin: the disc alone masked every move through a gap
    ///   narrower than 0.50 m for the Waffle Pi (0.31 m wide), and keeping the disc's rule
    ///   elsewhere keeps the robot where it can still turn;
    /// - a turn in place (whose corners swing out) is masked when the rectangle comes within
    ///   [`BURST_TURN_MARGIN_M`] beyond the collision margin, unless its gap grows.
    ///
    /// With every action masked, a rectangle keeps those that leave the widest gap (a disc:
    /// all of them).
    ///
    /// The disc's walls are the replanner's, else those of the env's map (with or without
    /// decomposition alike); the rectangle is measured against the world's walls, those its
    /// collisions are judged by.
    pub fn allowed_actions(&mut self, env: &PushEnv) -> &[bool] {
        self.allowed.fill(true);
        let Some(margin) = self.cfg.safety_margin_m else {
            self.apply_burst(env, false);
            return &self.allowed;
        };
        if env.world().robot_rect().is_some() {
            self.mask_rect(env, margin);
            self.apply_burst(env, true);
            return &self.allowed;
        }
        let walls = mask_walls(&self.replanner, &mut self.walls, env);
        let cfg = env.config();
        let r =
            cfg.physics.robot_footprint.circumradius() + cfg.physics.collision_margin_m + margin;
        let (p, th) = env.world().robot_pose();
        let dt = cfg.control_period_s;
        let now = walls.distance(p);
        for (a, &(v, w)) in cfg.actions.iter().enumerate() {
            if v == 0.0 {
                continue;
            }
            // Allowed when the disc keeps the margin, or at least gains distance (a robot
            // already close may back off the wall by turning away).
            let ok = [0.5 * dt, dt].iter().all(|t| {
                let q = predicted_pose(p, th, v, w, *t).0;
                walls.clear_of(q, r) || walls.distance(q) > now
            });
            self.allowed[a] = ok;
        }
        if !self.allowed.iter().any(|x| *x) {
            self.allowed.fill(true);
        }
        self.apply_burst(env, true);
        &self.allowed
    }

    /// The safety mask of a rectangular robot ([`Transport::allowed_actions`]).
    fn mask_rect(&mut self, env: &PushEnv, margin: f32) {
        let walls = mask_walls(&self.replanner, &mut self.walls, env);
        let cfg = env.config();
        let world = env.world();
        let (p, th) = world.robot_pose();
        let dt = cfg.control_period_s;
        let gap_now = world.robot_wall_gap();
        let centre_now = walls.distance(p);
        let circ = cfg.physics.robot_footprint.circumradius();
        let r = circ + cfg.physics.collision_margin_m + margin;
        let keep_move = cfg.physics.collision_margin_m + margin;
        let keep_turn = cfg.physics.collision_margin_m + BURST_TURN_MARGIN_M;
        let ahead = LANE_AHEAD_M;
        let hx = world.robot_rect().map_or(0.0, |c| c.half_extents.x);
        // Each action's worst predicted gap, and whether it is allowed.
        let mut worst = vec![f32::INFINITY; cfg.actions.len()];
        for (a, &(v, w)) in cfg.actions.iter().enumerate() {
            let mut ok = true;
            for t in [0.5 * dt, dt] {
                let (q, h) = predicted_pose(p, th, v, w, t);
                let g = world.robot_wall_gap_at_pose(q, h);
                worst[a] = worst[a].min(g);
                let corners_clear = g >= keep_turn || g > gap_now;
                ok &= if v == 0.0 {
                    corners_clear
                } else {
                    let disc = walls.clear_of(q, r) || walls.distance(q) > centre_now;
                    // Else straight on in a passage the disc does not fit across (at the
                    // centre, the front or the floor ahead), with the floor ahead clear (the
                    // ray casts only where the disc's rule did not allow it).
                    (disc && corners_clear)
                        || (w == 0.0
                            && [0.0, hx, hx + ahead].iter().any(|s| {
                                let at = q + Vec2::from_angle(h) * *s;
                                world.width_across(at, h, 2.0 * r) < 2.0 * r
                            })
                            && world
                                .robot_lane_gap(q, h, ahead)
                                .is_some_and(|l| l >= keep_move))
                };
            }
            self.allowed[a] = ok;
        }
        if !self.allowed.iter().any(|x| *x) {
            let best = worst.iter().copied().fold(f32::NEG_INFINITY, f32::max);
            for (x, g) in self.allowed.iter_mut().zip(&worst) {
                *x = *g >= best;
            }
        }
    }

    /// Whether this transport takes bursts of random actions (recovery with `burst_steps` and
    /// `burst_after_steps` set): its callers must then pick from [`Transport::allowed_actions`].
    pub fn bursts_enabled(&self) -> bool {
        self.cfg.recovery && self.cfg.burst_steps > 0 && self.cfg.burst_after_steps > 0
    }

    /// Whether a burst is in progress: this step's action is the runner's, not the policy's
    /// (unless no allowed action is safe to draw, a turn in place too close to a wall: then
    /// [`Transport::allowed_actions`] is the safety mask alone and the policy picks).
    pub fn in_burst(&self) -> bool {
        self.burst_draw.is_some()
    }

    /// During a burst, keep only the drawn one of the allowed actions; with `check_turns`
    /// (the safety mask's walls in force), a turn in place is drawn only where the footprint,
    /// turned as the action turns it (half and all of the period), keeps
    /// [`BURST_TURN_MARGIN_M`] beyond the collision margin or gains distance: a rectangle's
    /// corners swing out (the policy's own turns are never masked). With none to draw from,
    /// the policy picks this step. Outside a burst it does nothing (no wall query).
    fn apply_burst(&mut self, env: &PushEnv, check_turns: bool) {
        let Some(draw) = self.burst_draw else {
            return;
        };
        let cfg = env.config();
        let world = env.world();
        let (_, th) = world.robot_pose();
        let dt = cfg.control_period_s;
        let keep = cfg.physics.collision_margin_m + BURST_TURN_MARGIN_M;
        let gap_now = if check_turns {
            world.robot_wall_gap()
        } else {
            0.0
        };
        let turn_clears = |w: f32| {
            [0.5 * dt, dt].iter().all(|t| {
                let g = world.robot_wall_gap_at_heading(th + w * t);
                g >= keep || g > gap_now
            })
        };
        let drawable: Vec<bool> = self
            .allowed
            .iter()
            .zip(&cfg.actions)
            .map(|(&ok, &(v, w))| ok && (v != 0.0 || !check_turns || turn_clears(w)))
            .collect();
        let n = drawable.iter().filter(|d| **d).count() as u64;
        if n == 0 {
            return;
        }
        let pick = draw % n;
        let mut seen = 0;
        for (x, &d) in self.allowed.iter_mut().zip(&drawable) {
            *x = d && seen == pick;
            seen += u64::from(d);
        }
    }

    /// Start or continue a burst after this step: draw the next step's action.
    fn update_burst(&mut self) {
        use rand::Rng;
        if self.burst_left == 0
            && self.bursts_enabled()
            && self.stall_since > 0
            && self.stall_since.is_multiple_of(self.cfg.burst_after_steps)
        {
            self.burst_left = self.cfg.burst_steps;
            self.bursts += 1;
        }
        if self.burst_left > 0 {
            self.burst_left -= 1;
            self.burst_draw = Some(self.rng.random());
        } else {
            self.burst_draw = None;
        }
    }

    /// Take one step with `action`. Errors: a transport that has ended, an action outside the
    /// action set, a failed re-plan that is not a planning failure.
    pub fn step(&mut self, env: &mut PushEnv, action: usize) -> Result<TransportStep> {
        self.step_with(env, |env| env.step(action))
    }

    /// Take one step whose outcome was observed rather than simulated: the robot's and the
    /// box's poses and the lidar after the last command (see [`PushEnv::step_observed`]). The
    /// sub-goal advance, the re-plans, the budgets and the masks are [`Transport::step`]'s:
    /// the transport controller of the ROS nodes ([`crate::controller`]) runs this runner on a
    /// real (or separately simulated) robot.
    pub fn step_observed(
        &mut self,
        env: &mut PushEnv,
        robot: (Vec2, f32),
        object: (Vec2, f32),
        lidar: Option<&[f32]>,
    ) -> Result<TransportStep> {
        self.step_with(env, |env| env.step_observed(robot, object, lidar))
    }

    fn step_with(
        &mut self,
        env: &mut PushEnv,
        advance_env: impl FnOnce(&mut PushEnv) -> Result<StepResult>,
    ) -> Result<TransportStep> {
        if self.is_done() {
            return Err(SimError::ResetNeeded);
        }
        if self.cfg.safety_margin_m.is_some() && self.allowed.iter().any(|x| !*x) {
            self.masked_steps += 1;
        }
        let before_step = env.info();
        let r = advance_env(env)?;
        self.steps += 1;
        self.budget_used += 1;
        let every = u64::from(self.cfg.trajectory_every);
        if every > 0 && self.steps.is_multiple_of(every) {
            self.trajectory.push(r.info.box_pos);
        }
        let mut out = TransportStep {
            reward: r.reward,
            info: r.info,
            done: false,
            success: false,
            failure: None,
            advanced: false,
            replanned: false,
        };
        if r.info.end == EndReason::Collision {
            return Ok(self.end(out, Some(FailureCause::Collision)));
        }
        let before = self.k;
        let success = self.advance(env)?;
        out.reward = step_reward(env.config(), &before_step, &r, self.k - before);
        if self.k != before {
            self.budget_used = 0;
            out.advanced = true;
            self.reset_stall(env);
        }
        if success {
            out.info = env.info();
            return Ok(self.end(out, None));
        }
        // The env ends an episode on a success within its own radius; when the runner's radius
        // for this sub-goal is smaller, moving the goal (to the same point) continues it.
        if env.needs_reset() {
            env.set_goal(self.subgoals[self.k])?;
        }
        let budget_spent = self.budget_used >= self.cfg.budget_per_subgoal;
        if self.cfg.recovery {
            let d = env.info().d_og_m;
            if d < self.stall_best - self.cfg.stall_progress_m {
                self.stall_best = d;
                self.stall_since = 0;
                self.burst_left = 0;
            } else {
                self.stall_since += 1;
            }
        }
        if self.cfg.recovery && self.replanner.is_some() {
            let stalled = self.stall_since >= self.cfg.stall_steps;
            let off = self.off_course(env.info().box_pos) > self.cfg.off_course_m;
            if self.steps >= self.total_budget {
                return Ok(self.end(out, Some(FailureCause::Budget)));
            }
            if stalled || off || budget_spent {
                if self.replans >= self.cfg.max_replans {
                    if budget_spent {
                        return Ok(self.end(out, Some(FailureCause::Budget)));
                    }
                } else if self.replan_now(env)? {
                    out.replanned = true;
                    out.advanced = true;
                    if self.k >= self.subgoals.len() {
                        out.info = env.info();
                        return Ok(self.end(out, None));
                    }
                } else if budget_spent {
                    return Ok(self.end(out, Some(FailureCause::Budget)));
                }
            }
        } else if budget_spent {
            return Ok(self.end(out, Some(FailureCause::Budget)));
        }
        self.update_burst();
        out.info = env.info();
        Ok(out)
    }

    /// The box's distance from the straight segment between the previous sub-goal (the start
    /// for the first) and the current one.
    fn off_course(&self, b: Vec2) -> f32 {
        let k = self.subgoal_index();
        let a = if k == 0 {
            self.start.box_pos
        } else {
            self.subgoals[k - 1]
        };
        let c = self.subgoals[k];
        let ab = c - a;
        let t = if ab.length_squared() > 1e-12 {
            ((b - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (b - (a + ab * t)).length()
    }

    /// Plan again from the box; whether a new plan is in force (a box from which no plan
    /// exists keeps the old one).
    fn replan_now(&mut self, env: &mut PushEnv) -> Result<bool> {
        let Some(rp) = self.replanner.clone() else {
            return Ok(false);
        };
        self.replans += 1;
        let plan = match rp.plan_from(env.info().box_pos) {
            Ok(p) => p,
            Err(SimError::Decomp(_)) => return Ok(false),
            Err(e) => return Err(e),
        };
        self.subgoals = plan.subgoal_points();
        self.roles = role_list(&plan.subgoal_roles, self.subgoals.len());
        self.k = 0;
        self.budget_used = 0;
        self.plan = Some(plan);
        env.set_goal(self.subgoals[0])?;
        self.advance(env)?;
        if self.k < self.subgoals.len() {
            self.reset_stall(env);
        }
        Ok(true)
    }

    /// End the transport with this step; its info's end reason says how (a spent budget is
    /// `Truncated`, as the env's own step limit would be).
    fn end(&mut self, mut out: TransportStep, failure: Option<FailureCause>) -> TransportStep {
        self.status = Status::Done(failure);
        out.done = true;
        out.success = failure.is_none();
        out.failure = failure;
        out.info.end = match failure {
            None => EndReason::Success,
            Some(FailureCause::Collision) => EndReason::Collision,
            Some(FailureCause::Budget) => EndReason::Truncated,
        };
        out
    }

    /// The outcome so far (final once [`Transport::is_done`]); restores the env's step limit.
    pub fn finish(self, env: &mut PushEnv) -> TransportOutcome {
        env.set_step_limit(self.saved_limit);
        let end = env.info();
        let mut trajectory = self.trajectory;
        if self.cfg.trajectory_every > 0 && trajectory.last() != Some(&end.box_pos) {
            trajectory.push(end.box_pos);
        }
        let (success, failure) = match self.status {
            Status::Done(f) => (f.is_none(), f),
            Status::Running => (false, None),
        };
        TransportOutcome {
            success,
            failure,
            steps: self.steps,
            box_travel_m: end.box_travel_m - self.start.box_travel_m,
            robot_travel_m: end.robot_travel_m - self.start.robot_travel_m,
            subgoals_reached: self.k.min(self.subgoals.len()),
            n_subgoals: self.subgoals.len(),
            replans: self.replans,
            masked_steps: self.masked_steps,
            bursts: self.bursts,
            box_trajectory: trajectory,
        }
    }
}

/// The reward of a transport step that was not a collision (the env's own reward is kept for
/// those): the env's success reward (+1.0) once for each of the `reached` sub-goals the step
/// moved past (the final goal included), else the progress terms of the SLE reward toward the
/// sub-goal in force during the step (paper Eq. 5), `before` being the env's state before it.
///
/// The env alone would pay +1.0 only within its `success_radius_m` (0.25 m) of the current
/// sub-goal, on every step the box spends there: never at an intermediate sub-goal left at
/// ε_s = 0.5 m, and several times for one sub-goal with a smaller ε_s.
fn step_reward(cfg: &crate::EnvConfig, before: &StepInfo, r: &StepResult, reached: usize) -> f32 {
    if r.info.end == EndReason::Collision {
        r.reward
    } else if reached > 0 {
        cfg.reward_success * reached as f32
    } else if r.info.end == EndReason::Success {
        // Within the env's radius but not the runner's: the progress, not the env's bonus.
        cfg.w_o * (before.d_og_m - r.info.d_og_m) + cfg.w_r * (before.d_ro_m - r.info.d_ro_m)
    } else {
        r.reward
    }
}

/// The random stream of a transport's bursts, seeded by its start (the robot's and the box's
/// poses): the same start, the same bursts (a trial replays exactly in every front end).
fn burst_rng(start: &StepInfo) -> rand_chacha::ChaCha8Rng {
    use rand::SeedableRng;
    let mut seed = 0x7473_645f_6275_7273_u64; // "tsd_burs"
    for v in [
        start.robot_pos.x,
        start.robot_pos.y,
        start.robot_heading_rad,
        start.box_pos.x,
        start.box_pos.y,
        start.box_yaw_rad,
    ] {
        seed = (seed ^ u64::from(v.to_bits())).wrapping_mul(0x0000_0100_0000_01b3);
    }
    rand_chacha::ChaCha8Rng::seed_from_u64(seed)
}

fn role_list(roles: &[SubgoalRole], n: usize) -> Vec<SubgoalRole> {
    if roles.len() == n {
        roles.to_vec()
    } else {
        vec![SubgoalRole::Path; n]
    }
}

/// Drive the box through `subgoals` with `policy`, from the env's current state (placed with
/// [`PushEnv::place_for_transport`] or [`PushEnv::set_state`]): the paper's Algorithm 5 with
/// the default configuration. A loop over [`Transport`].
///
/// Errors: an empty sub-goal list, a non-finite sub-goal, a bad radius, an env whose episode
/// has ended, a policy action outside the action set.
pub fn run_transport(
    env: &mut PushEnv,
    subgoals: &[Vec2],
    policy: &mut dyn Policy,
    cfg: &RunnerConfig,
) -> Result<TransportOutcome> {
    run_transport_with(env, subgoals, &[], None, policy, cfg)
}

/// [`run_transport`] with sub-goal roles and a replanner (for [`RunnerConfig::buildings`]).
pub fn run_transport_with(
    env: &mut PushEnv,
    subgoals: &[Vec2],
    roles: &[SubgoalRole],
    replanner: Option<Arc<Replanner>>,
    policy: &mut dyn Policy,
    cfg: &RunnerConfig,
) -> Result<TransportOutcome> {
    run_transport_observed(
        env,
        subgoals,
        roles,
        replanner,
        policy,
        cfg,
        &mut |_, _, _| {},
    )
}

/// [`run_transport_with`] calling `observe(env, transport, step)` after the start (`step`:
/// `None`) and after every step: the same loop, so that an observed run (a replay recorded
/// for an animation) takes exactly the steps of an unobserved one.
pub fn run_transport_observed(
    env: &mut PushEnv,
    subgoals: &[Vec2],
    roles: &[SubgoalRole],
    replanner: Option<Arc<Replanner>>,
    policy: &mut dyn Policy,
    cfg: &RunnerConfig,
    observe: &mut dyn FnMut(&PushEnv, &Transport, Option<&TransportStep>),
) -> Result<TransportOutcome> {
    let mut t = Transport::new(env, subgoals, roles, cfg)?;
    if let Some(rp) = replanner {
        t = t.with_replanner(rp);
    }
    observe(env, &t, None);
    while !t.is_done() {
        let action = if cfg.safety_margin_m.is_some() || t.bursts_enabled() {
            let allowed = t.allowed_actions(env);
            policy.act_masked(env.obs(), allowed)
        } else {
            policy.act(env.obs())
        };
        match t.step(env, action) {
            Ok(step) => observe(env, &t, Some(&step)),
            Err(e) => {
                env.set_step_limit(t.saved_limit);
                return Err(e);
            }
        }
    }
    Ok(t.finish(env))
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
    /// The observation's distance scale D, m (`EnvConfig::distance_scale_m`).
    pub distance_scale_m: f32,
    /// Steering gain on the push-line error.
    pub gain: f32,
    /// Farther than this from the box's centre the robot heads straight for the box, m (0.8
    /// for the paper's box and robot; the object's turning radius and the robot's radius
    /// beyond theirs are added).
    pub near_box_m: f32,
    /// Indices of the actions it uses: forward, forward-left, forward-right, turn left, turn
    /// right (found by their (v, ω) in the action table).
    pub actions: [usize; 5],
}

impl GreedyPusher {
    /// A controller for the default configuration with `n_rays` lidar beams.
    pub fn new(n_rays: usize) -> Self {
        let cfg = crate::EnvConfig {
            n_rays,
            ..crate::EnvConfig::default()
        };
        Self::for_config(&cfg).expect("the default action set has the five pushing motions")
    }

    /// A controller for observations of configuration `cfg`: its lidar count, its distance
    /// scale and, from its action table, the actions that drive forward (ω = 0), forward while
    /// turning left and right, and turn on the spot left and right. Errors when the table
    /// lacks one of them.
    pub fn for_config(cfg: &crate::EnvConfig) -> Result<Self> {
        let find = |what: &str, f: &dyn Fn(f32, f32) -> bool| {
            cfg.actions
                .iter()
                .position(|&(v, w)| f(v, w))
                .ok_or_else(|| SimError::BadConfig {
                    name: "actions".into(),
                    value: format!("{:?}", cfg.actions),
                    problem: format!("the greedy pusher needs an action that {what}"),
                })
        };
        let actions = [
            find("drives forward (v > 0, ω = 0)", &|v, w| {
                v > 0.0 && w == 0.0
            })?,
            find("drives forward turning left (v > 0, ω > 0)", &|v, w| {
                v > 0.0 && w > 0.0
            })?,
            find("drives forward turning right (v > 0, ω < 0)", &|v, w| {
                v > 0.0 && w < 0.0
            })?,
            find("turns left on the spot (v = 0, ω > 0)", &|v, w| {
                v == 0.0 && w > 0.0
            })?,
            find("turns right on the spot (v = 0, ω < 0)", &|v, w| {
                v == 0.0 && w < 0.0
            })?,
        ];
        let paper = tsd_decomp::ObjectSpec::default();
        let near_box_m = if cfg.physics.object.shape == paper.shape
            && cfg.physics.robot_footprint == tsd_decomp::Footprint::default()
        {
            0.8
        } else {
            0.8 + (cfg.physics.object.shape.turn_radius() - paper.shape.turn_radius())
                + (cfg.physics.robot_footprint.circumradius()
                    - tsd_decomp::Footprint::default().circumradius())
        };
        Ok(GreedyPusher {
            n_rays: cfg.n_rays,
            distance_scale_m: cfg.distance_scale_m,
            gain: 0.8,
            near_box_m: near_box_m.max(0.3),
            actions,
        })
    }
}

impl crate::Policy for GreedyPusher {
    fn act(&mut self, obs: &[f32]) -> usize {
        let t = &obs[self.n_rays..];
        let bearing_box = t[2].atan2(t[1]);
        let bearing_goal = t[5].atan2(t[4]);
        let d_ro = t[0] * self.distance_scale_m;
        let mut err = bearing_goal - bearing_box;
        err = (err + std::f32::consts::PI).rem_euclid(std::f32::consts::TAU) - std::f32::consts::PI;
        let target = if d_ro > self.near_box_m {
            bearing_box
        } else {
            bearing_box - self.gain * err.clamp(-1.2, 1.2)
        };
        let [forward, forward_left, forward_right, left, right] = self.actions;
        if target.abs() > 0.7 {
            if target > 0.0 {
                left
            } else {
                right
            }
        } else if target > 0.12 {
            forward_left
        } else if target < -0.12 {
            forward_right
        } else {
            forward
        }
    }
}
