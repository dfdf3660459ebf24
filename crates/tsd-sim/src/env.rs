//! The paper's MDP on the pushing world: [`EnvConfig`], [`PushEnv`] and its step results.
//!
//! - **Actions** (Eq. 4): a configurable list of `(v, ω)` commands, by default
//!   `0: (0.3, 0)`, `1: (0.3, +1)`, `2: (0.3, −1)`, `3: (0, +1)`, `4: (0, −1)` (m/s, rad/s).
//! - **Observation** (`n_rays + 8` floats, all in the robot's frame): the lidar ranges divided by
//!   the maximum range; the box's centre seen from the robot `d_ro / D, cos θ_ro, sin θ_ro`; the
//!   goal seen from the box's centre `d_og / D, cos θ_og, sin θ_og`; the box's yaw relative to the
//!   robot modulo 90° `cos 4ψ, sin 4ψ`; `D = distance_scale_m` (10 m), distances not clipped.
//!   A zero-length direction (the goal exactly at the box's centre) reads as `(1, 0)`. With
//!   [`EnvConfig::object_descriptor`] (layout v2, `n_rays + 13`), the yaw pair follows the
//!   object's symmetry and the object's shape and extents follow it (the `obs` module).
//! - **Reward** (Eq. 5): `reward_collision` (−0.05, terminal) when the robot touches a wall;
//!   else `reward_success` (+1.0, terminal) when the box's centre is within `success_radius_m`
//!   of the goal; else `w_o (d_og(t−1) − d_og(t)) + w_r (d_ro(t−1) − d_ro(t))`. A collision takes
//!   precedence over a success reached in the same step. The box touching a wall is allowed.
//! - **Episode**: at most `max_steps` steps; reaching the limit truncates (Gymnasium semantics).
//! - **Resets** place the box, the robot and the goal at random from the episode's seed, by the
//!   paper's SLE rules (box ≥ 0.6 m from walls, yaw uniform; robot 0.4–1.0 m from the box in a
//!   uniform direction, not overlapping anything, heading uniform; goal ≥ 0.5 m from walls and
//!   ≥ 1.0 m from the box), by rejection sampling over the map's free space (for the SLE this
//!   is exactly the uniform distribution), or by the building regime's rules; the rules are
//!   [`crate::placement`]'s.
//! - **Sensing and actuation** (`sensing`, all off by default): lidar noise, lost returns and
//!   angular jitter, a delay and velocity tracking of the command, noise of the box's pose in
//!   the observation, drawn from the episode's seed ([`crate::sensing`]).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use tsd_decomp::Map;

use crate::building_sle::{self, LayoutKind, SleRegime};
use crate::object_draw::ObjectDraw;
use crate::placement::{Placement, Placer};
pub use crate::placement::{
    BOX_WALL_MARGIN_M, GOAL_BOX_DISTANCE_M, GOAL_WALL_MARGIN_M, PUSH_CONE_RAD, PUSH_DIRECTIONS,
    ROBOT_BOX_DISTANCE_M, TRANSPORT_JITTER_M, TRANSPORT_ROBOT_DISTANCE_M,
    TRANSPORT_ROBOT_SPREAD_RAD,
};
use crate::sensing::{Sensing, SensingConfig};
use crate::world::{check_non_negative, check_positive};
use crate::{Environment, Lidar, PhysicsConfig, Result, SimError, StepOutcome, Vec2, World};

/// The paper's action set (Eq. 4): `(v m/s, ω rad/s)`.
pub const PAPER_ACTIONS: [(f32, f32); 5] =
    [(0.3, 0.0), (0.3, 1.0), (0.3, -1.0), (0.0, 1.0), (0.0, -1.0)];

/// The smallest SLE side, m: a box 0.6 m from every wall and a goal 1 m away need 3 m.
pub const MIN_SLE_SIDE_M: f32 = 3.0;
/// The largest SLE side, m: the largest coordinate a map may have.
pub const MAX_SLE_SIDE_M: f32 = tsd_decomp::map::MAX_COORD_M;

/// Layouts of the building regime drawn before a reset gives up.
const LAYOUT_TRIES: usize = 20;

/// Configuration of a [`PushEnv`]; part of a model's metadata.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EnvConfig {
    /// Number of lidar beams.
    pub n_rays: usize,
    /// Maximum lidar range, m (the lidar part of the observation is divided by it).
    pub lidar_range_m: f32,
    /// Minimum lidar range, m (closer hits read as this).
    pub lidar_min_range_m: f32,
    /// Standard deviation of the Gaussian lidar noise, m (0: no noise).
    pub lidar_noise_std_m: f32,
    /// Rays cast per beam, the beam reading their minimum over its sector, as the ROS nodes
    /// bin a real scan (`crate::lidar`; 15 for a TurtleBot3's 360-sample LDS-01 read as 24
    /// beams). 1, the default and the paper's: the beam's centre ray only, which passes
    /// between thin obstacles (table legs) the real binned scan sees.
    #[serde(skip_serializing_if = "is_one")]
    pub lidar_sector_samples: usize,
    /// The discrete action set: `(v m/s, ω rad/s)` per action.
    pub actions: Vec<(f32, f32)>,
    /// Duration of one step (a command is held this long), s.
    pub control_period_s: f32,
    /// Rapier steps per control period (the robot's velocity is set before each).
    pub substeps: usize,
    /// Step limit of an episode (truncation); 0 disables it.
    pub max_steps: u32,
    /// Success when the box's centre is within this distance of the goal, m (ε_g).
    pub success_radius_m: f32,
    /// Reward of a success (terminal).
    pub reward_success: f32,
    /// Reward of a collision of the robot with a wall (terminal).
    pub reward_collision: f32,
    /// Weight of the box's progress toward the goal.
    pub w_o: f32,
    /// Weight of the robot's progress toward the box.
    pub w_r: f32,
    /// Added to the reward of every step whose action turns in place (`v = 0`) and does not
    /// end the episode; 0, the default and the paper's: turning in place earns nothing. A
    /// negative value gives the cycle of two opposite in-place turns, which the greedy policy
    /// can be caught in (docs/results.md), a negative value of its own.
    #[serde(skip_serializing_if = "is_zero_f32")]
    pub reward_turn_in_place: f32,
    /// Weight `w_a` of the box's alignment with its way to the goal, a potential-based term
    /// added to every step that does not end the episode: `w_a (Φ(t) − Φ(t−1))` with
    /// `Φ = −(1 − cos kψ) / 2`, `ψ` the box's yaw relative to the direction from its centre to
    /// the goal and `k` the object's symmetry (4 square, 2 rectangle: the long side along the
    /// way; a cylinder has no term). A box turned off its way (a square by 45°, a rectangle
    /// broadside) costs `w_a` and earns it back when turned straight again, so over an episode
    /// the term sums to `w_a (Φ(end) − Φ(start))`. Moving the goal resets `Φ(t−1)` (no
    /// jump). 0, the default and the paper's: no term.
    #[serde(skip_serializing_if = "is_zero_f32")]
    pub reward_box_align: f32,
    /// The distance scale D of the observation, m.
    pub distance_scale_m: f32,
    /// Physical parameters of the world.
    pub physics: PhysicsConfig,
    /// What the SLE's resets draw: the paper's empty square (default) or the building regime
    /// (doors, corridors, turns, pillars; [`crate::building_sle`]). Only SLE environments
    /// ([`PushEnv::sle`]) use it; an environment on a map keeps its map.
    pub sle_regime: SleRegime,
    /// Realistic sensing and actuation conditions (all off by default; [`crate::sensing`]).
    pub sensing: SensingConfig,
    /// Whether the observation describes the object (layout v2, `n_rays + 13` floats): the
    /// yaw pair follows the object's symmetry and the object's shape and extents are appended
    /// (the `obs` module). Off by default: the paper's layout v1 (`n_rays + 8`), unchanged.
    #[serde(skip_serializing_if = "is_false")]
    pub object_descriptor: bool,
    /// The distribution the SLE's resets draw the object from, one per episode
    /// ([`crate::object_draw`]; `None`, the default: every episode pushes
    /// `physics.object`). Needs [`EnvConfig::object_descriptor`] (the policy must see which
    /// object it pushes). Only SLE environments ([`PushEnv::sle`]) draw; an environment on a
    /// map keeps `physics.object`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub object_draw: Option<ObjectDraw>,
}

fn is_false(b: &bool) -> bool {
    !*b
}

fn is_one(n: &usize) -> bool {
    *n == 1
}

fn is_zero_f32(x: &f32) -> bool {
    *x == 0.0
}

impl Default for EnvConfig {
    fn default() -> Self {
        EnvConfig {
            n_rays: 24,
            lidar_range_m: 3.5,
            lidar_min_range_m: 0.12,
            lidar_noise_std_m: 0.0,
            lidar_sector_samples: 1,
            actions: PAPER_ACTIONS.to_vec(),
            control_period_s: 0.2,
            substeps: 1,
            max_steps: 1000,
            success_radius_m: 0.25,
            reward_success: 1.0,
            reward_collision: -0.05,
            w_o: 1.0,
            w_r: 0.1,
            reward_turn_in_place: 0.0,
            reward_box_align: 0.0,
            distance_scale_m: 10.0,
            physics: PhysicsConfig::default(),
            sle_regime: SleRegime::Empty,
            sensing: SensingConfig::default(),
            object_descriptor: false,
            object_draw: None,
        }
    }
}

fn check_finite(name: &str, value: f32) -> Result<()> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(SimError::BadConfig {
            name: name.to_string(),
            value: value.to_string(),
            problem: "must be finite".into(),
        })
    }
}

impl EnvConfig {
    /// Validate every field: NaN, infinities, negative or zero values where they make no sense.
    pub fn validate(&self) -> Result<()> {
        // The lidar checks its own fields.
        Lidar::binned(
            self.n_rays,
            self.lidar_sector_samples,
            self.lidar_min_range_m,
            self.lidar_range_m,
            self.lidar_noise_std_m,
        )?;
        if self.actions.is_empty() {
            return Err(SimError::BadConfig {
                name: "actions".into(),
                value: "[]".into(),
                problem: "the action set is empty".into(),
            });
        }
        for (i, (v, w)) in self.actions.iter().enumerate() {
            check_finite(&format!("actions[{i}].v"), *v)?;
            check_finite(&format!("actions[{i}].omega"), *w)?;
        }
        check_positive("control_period_s", self.control_period_s)?;
        check_positive("success_radius_m", self.success_radius_m)?;
        check_finite("reward_success", self.reward_success)?;
        check_finite("reward_collision", self.reward_collision)?;
        check_finite("w_o", self.w_o)?;
        check_finite("reward_turn_in_place", self.reward_turn_in_place)?;
        check_finite("reward_box_align", self.reward_box_align)?;
        check_finite("w_r", self.w_r)?;
        check_positive("distance_scale_m", self.distance_scale_m)?;
        check_non_negative("lidar_noise_std_m", self.lidar_noise_std_m)?;
        self.physics.validate()?;
        self.sensing.validate()?;
        if let Some(draw) = &self.object_draw {
            draw.validate()?;
            if !self.object_descriptor {
                return Err(SimError::BadConfig {
                    name: "object_draw".into(),
                    value: "set".into(),
                    problem: "an object distribution needs the object's descriptor in the observation (object_descriptor = true, layout v2): a layout v1 policy cannot tell the objects apart".into(),
                });
            }
        }
        if self.substeps == 0 || self.substeps > 100 {
            return Err(SimError::BadConfig {
                name: "substeps".into(),
                value: self.substeps.to_string(),
                problem: "must be in 1..=100".into(),
            });
        }
        self.physics
            .box_damping(self.control_period_s / self.substeps as f32)?;
        Ok(())
    }

    /// Length of an observation: `n_rays + 8` (layout v1), `n_rays + 13` with the object's
    /// descriptor ([`EnvConfig::object_descriptor`], layout v2).
    pub fn obs_dim(&self) -> usize {
        if self.object_descriptor {
            self.n_rays + 8 + crate::obs_object::OBJECT_DESCRIPTOR_LEN
        } else {
            self.n_rays + 8
        }
    }

    /// Number of actions.
    pub fn n_actions(&self) -> usize {
        self.actions.len()
    }

    /// A stable human-readable descriptor of the observation layout.
    ///
    /// Layout v1 (the paper's, the default), e.g.
    /// `lidar24/3.5m+box(d/10m,cos,sin)+goal_from_box(d/10m,cos,sin)+yaw4(cos,sin)`; layout v2
    /// (with [`EnvConfig::object_descriptor`]), e.g.
    /// `v2:lidar24/3.5m+box(d/10m,cos,sin)+goal_from_box(d/10m,cos,sin)+yaw_sym(cos,sin)+object(square,rect,cylinder,l/1m,w/1m)`.
    /// The v2 descriptor does not name the object: one model may be run with any object, the
    /// observation says which.
    ///
    /// Two configurations with the same layout produce observations that mean the same thing.
    pub fn obs_layout(&self) -> String {
        let v1 = format!(
            "lidar{}/{}m+box(d/{}m,cos,sin)+goal_from_box(d/{}m,cos,sin)",
            self.n_rays, self.lidar_range_m, self.distance_scale_m, self.distance_scale_m
        );
        if self.object_descriptor {
            format!(
                "v2:{v1}+yaw_sym(cos,sin)+object(square,rect,cylinder,l/{s}m,w/{s}m)",
                s = crate::obs_object::OBJECT_SCALE_M
            )
        } else {
            format!("{v1}+yaw4(cos,sin)")
        }
    }
}

/// Why an episode ended.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EndReason {
    /// The episode is running (or was never started).
    #[default]
    None,
    /// The box reached the goal (terminated).
    Success,
    /// The robot touched a wall (terminated).
    Collision,
    /// The step limit was reached (truncated).
    Truncated,
}

/// The state of an episode after a step or a reset.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepInfo {
    /// The robot's centre, m.
    pub robot_pos: Vec2,
    /// The robot's heading, rad.
    pub robot_heading_rad: f32,
    /// The box's centre, m.
    pub box_pos: Vec2,
    /// The box's yaw, rad.
    pub box_yaw_rad: f32,
    /// The current goal, m.
    pub goal: Vec2,
    /// Distance from the box's centre to the goal, m.
    pub d_og_m: f32,
    /// Distance from the robot's centre to the box's centre, m.
    pub d_ro_m: f32,
    /// Distance travelled by the box's centre since the episode began, m.
    pub box_travel_m: f32,
    /// Distance travelled by the robot's centre since the episode began, m.
    pub robot_travel_m: f32,
    /// Steps taken in this episode.
    pub steps: u32,
    /// Why the episode ended, if it did.
    pub end: EndReason,
}

/// What [`PushEnv::step`] returns; the observation is [`PushEnv::obs`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepResult {
    /// The reward of the transition.
    pub reward: f32,
    /// Terminal state (success or collision).
    pub terminated: bool,
    /// Cut by the step limit.
    pub truncated: bool,
    /// The state after the step.
    pub info: StepInfo,
}

/// The pushing environment: a world, a lidar, a goal and the episode's bookkeeping.
#[derive(Debug)]
pub struct PushEnv {
    cfg: EnvConfig,
    map: Map,
    /// The map's index for the resets' placement queries, built at the first one after the
    /// map changed.
    index: std::sync::OnceLock<tsd_decomp::MapIndex>,
    world: World,
    lidar: Lidar,
    /// The sensing and actuation conditions at run time (`cfg.sensing`).
    sensing: Sensing,
    goal: Vec2,
    obs: Vec<f32>,
    ranges: Vec<f32>,
    prev_d_og: f32,
    prev_d_ro: f32,
    /// The alignment potential Φ after the previous step ([`EnvConfig::reward_box_align`]).
    prev_align: f32,
    steps: u32,
    step_limit: Option<u32>,
    end: EndReason,
    started: bool,
    box_travel: f32,
    robot_travel: f32,
    last_box: Vec2,
    last_robot: Vec2,
    /// The SLE side when this is an SLE environment (its resets follow `cfg.sle_regime`).
    sle_size: Option<f32>,
    /// Observed lidar ranges, m, that the observation uses instead of casting the lidar in the
    /// map ([`PushEnv::step_observed`], [`PushEnv::set_observed_lidar`]).
    observed_ranges: Option<Vec<f32>>,
    /// The box's pose as estimated for this control period ([`Sensing::box_estimate`], made
    /// once per period): what the observation shows.
    box_seen: (Vec2, f32),
}

fn wrap_angle(a: f32) -> f32 {
    let t = std::f32::consts::TAU;
    let r = a.rem_euclid(t);
    if r > std::f32::consts::PI {
        r - t
    } else {
        r
    }
}

impl PushEnv {
    /// The standard learning environment: an empty walled `size_m × size_m` square (`size_m ≥ 3`).
    pub fn sle(size_m: f32, cfg: EnvConfig) -> Result<PushEnv> {
        if !size_m.is_finite() || size_m < MIN_SLE_SIDE_M {
            return Err(SimError::BadConfig {
                name: "size_m".into(),
                value: size_m.to_string(),
                problem: "the SLE side must be finite and at least 3 m".into(),
            });
        }
        let mut env = PushEnv::on_map(Map::square(size_m), cfg)?;
        env.sle_size = Some(size_m);
        Ok(env)
    }

    /// An environment on any map. Place things with [`PushEnv::set_state`] or
    /// [`PushEnv::place_for_transport`], or let [`PushEnv::reset`] place them at random.
    pub fn on_map(map: Map, cfg: EnvConfig) -> Result<PushEnv> {
        cfg.validate()?;
        map.validate()?;
        let world = World::new(&map, &cfg.physics, cfg.control_period_s, cfg.substeps)?;
        let lidar = Lidar::binned(
            cfg.n_rays,
            cfg.lidar_sector_samples,
            cfg.lidar_min_range_m,
            cfg.lidar_range_m,
            cfg.lidar_noise_std_m,
        )?;
        let sensing = Sensing::new(&cfg.sensing, cfg.lidar_range_m, cfg.lidar_noise_std_m)?;
        let step_limit = (cfg.max_steps > 0).then_some(cfg.max_steps);
        Ok(PushEnv {
            sensing,
            obs: vec![0.0; cfg.obs_dim()],
            ranges: vec![0.0; cfg.n_rays],
            map,
            index: std::sync::OnceLock::new(),
            world,
            lidar,
            goal: Vec2::ZERO,
            prev_d_og: 0.0,
            prev_d_ro: 0.0,
            prev_align: 0.0,
            steps: 0,
            step_limit,
            end: EndReason::None,
            started: false,
            box_travel: 0.0,
            robot_travel: 0.0,
            last_box: Vec2::ZERO,
            last_robot: Vec2::ZERO,
            sle_size: None,
            observed_ranges: None,
            box_seen: (Vec2::ZERO, 0.0),
            cfg,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &EnvConfig {
        &self.cfg
    }

    /// The map.
    pub fn map(&self) -> &Map {
        &self.map
    }

    /// The physics world (read-only).
    pub fn world(&self) -> &World {
        &self.world
    }

    /// The current observation (`obs_dim` long).
    pub fn obs(&self) -> &[f32] {
        &self.obs
    }

    /// The last lidar scan, m.
    pub fn lidar_ranges(&self) -> &[f32] {
        &self.ranges
    }

    /// The SLE's side, m, for an env made by [`PushEnv::sle`] (`None` on a map).
    pub fn sle_size(&self) -> Option<f32> {
        self.sle_size
    }

    /// The current goal.
    pub fn goal(&self) -> Vec2 {
        self.goal
    }

    /// The step limit in force (`None`: unlimited). Starts as `max_steps` (0 → `None`).
    pub fn step_limit(&self) -> Option<u32> {
        self.step_limit
    }

    /// Override the step limit (the sub-goal runner disables it and counts its own budget).
    pub fn set_step_limit(&mut self, limit: Option<u32>) {
        self.step_limit = limit;
    }

    /// Whether the current episode has ended (or none was started).
    pub fn needs_reset(&self) -> bool {
        !self.started || self.end != EndReason::None
    }

    /// Start an episode with random placements drawn from `seed`; returns the first observation.
    pub fn reset(&mut self, seed: u64) -> Result<&[f32]> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        self.draw_object(seed)?;
        let (box_pos, box_yaw, robot_pos, heading, goal) = match self.sle_size {
            Some(size) if self.cfg.sle_regime.draws_layouts() => {
                self.sample_building_episode(size, &mut rng)?
            }
            _ => self.placer().random(&mut rng)?,
        };
        self.lidar.reseed(seed ^ 0x9e37_79b9_7f4a_7c15);
        self.sensing.reseed(seed);
        self.start(box_pos, box_yaw, robot_pos, heading, goal);
        Ok(&self.obs)
    }

    /// An SLE with an object distribution: draw the episode's object (its own stream of
    /// `seed`) and rebuild the world around it. Nothing is drawn otherwise.
    fn draw_object(&mut self, seed: u64) -> Result<()> {
        let (Some(_), Some(draw)) = (self.sle_size, &self.cfg.object_draw) else {
            return Ok(());
        };
        let object = draw.draw_for_seed(seed);
        if object != self.cfg.physics.object {
            self.cfg.physics.object = object;
            self.world = World::new(
                &self.map,
                &self.cfg.physics,
                self.cfg.control_period_s,
                self.cfg.substeps,
            )?;
        }
        Ok(())
    }

    /// The placement rules on the env's map and world.
    fn placer(&self) -> Placer<'_> {
        Placer {
            map: &self.map,
            index: self
                .index
                .get_or_init(|| tsd_decomp::MapIndex::new(&self.map)),
            world: &self.world,
            physics: &self.cfg.physics,
        }
    }

    /// The building regime's reset: draw a layout, rebuild the world on it, place the box, the
    /// robot and the goal (see [`crate::building_sle`]).
    fn sample_building_episode(&mut self, size: f32, rng: &mut ChaCha8Rng) -> Result<Placement> {
        // A layout with no room for a placement (rare: a narrow corridor with a near-wall draw)
        // is redrawn, from the same stream, so a reset never fails on a drawn layout.
        let mut last = LayoutKind::Empty;
        for _ in 0..LAYOUT_TRIES {
            let mut layout = building_sle::draw_layout_for(size, &self.cfg.physics.object, rng);
            if self.cfg.sle_regime.clutter() {
                building_sle::add_clutter(&mut layout, size, &self.cfg.physics.object, rng);
            }
            last = layout.kind;
            if let Some(p) = self.place_in_layout(size, layout, rng)? {
                return Ok(p);
            }
        }
        Err(SimError::Placement {
            what: "box".into(),
            problem: format!(
                "no placement found in {LAYOUT_TRIES} building layouts of the {size} m SLE (last: {last:?})"
            ),
        })
    }

    /// Rebuild the world on `layout` and place the box, the robot and the goal in it (`None`
    /// when no placement was found).
    fn place_in_layout(
        &mut self,
        size: f32,
        layout: building_sle::Layout,
        rng: &mut ChaCha8Rng,
    ) -> Result<Option<Placement>> {
        if layout.kind == LayoutKind::Empty && layout.furniture.is_empty() {
            let (lo, hi) = self.map.bounds();
            let square = lo == Vec2::ZERO && hi == Vec2::splat(size);
            if !square || self.map.boundary.points().len() != 4 || !self.map.obstacles.is_empty() {
                self.map = Map::square(size);
                self.index = std::sync::OnceLock::new();
                self.world = World::new(
                    &self.map,
                    &self.cfg.physics,
                    self.cfg.control_period_s,
                    self.cfg.substeps,
                )?;
            }
            return self.placer().random(rng).map(Some);
        }
        self.world = World::new(
            &layout.map,
            &self.cfg.physics,
            self.cfg.control_period_s,
            self.cfg.substeps,
        )?;
        self.map = layout.map;
        self.index = std::sync::OnceLock::new();
        if let Some(table) = layout.box_under.map(|i| &layout.furniture[i]) {
            if let Some(p) = self.placer().under_table(table, rng) {
                return Ok(Some(p));
            }
        }
        Ok(self.placer().in_layout(layout.kind, layout.doorway, rng))
    }

    /// Place everything explicitly and start an episode (the caller's placement on a map).
    ///
    /// Errors when a value is not finite, the box or the robot is not in the free space, the goal
    /// lies outside the map's boundary, or the robot overlaps the box.
    pub fn set_state(
        &mut self,
        box_pos: Vec2,
        box_yaw_rad: f32,
        robot_pos: Vec2,
        robot_heading_rad: f32,
        goal: Vec2,
    ) -> Result<()> {
        let finite = |name: &str, v: f32| check_finite(name, v);
        finite("box_pos.x", box_pos.x)?;
        finite("box_pos.y", box_pos.y)?;
        finite("box_yaw_rad", box_yaw_rad)?;
        finite("robot_pos.x", robot_pos.x)?;
        finite("robot_pos.y", robot_pos.y)?;
        finite("robot_heading_rad", robot_heading_rad)?;
        self.check_goal(goal)?;
        if !self.placer().box_fits(box_pos, box_yaw_rad) {
            return Err(SimError::Placement {
                what: "box".into(),
                problem: format!(
                    "a box at ({}, {}) overlaps a wall of map {:?} or lies outside it",
                    box_pos.x, box_pos.y, self.map.name
                ),
            });
        }
        match self
            .placer()
            .robot_overlap(robot_pos, robot_heading_rad, box_pos, box_yaw_rad)
        {
            Some("box") => {
                return Err(SimError::Placement {
                    what: "robot".into(),
                    problem: format!(
                        "a robot at ({}, {}) overlaps the box at ({}, {})",
                        robot_pos.x, robot_pos.y, box_pos.x, box_pos.y
                    ),
                })
            }
            Some(_) => {
                return Err(SimError::Placement {
                    what: "robot".into(),
                    problem: format!(
                        "a robot at ({}, {}) overlaps a wall of map {:?} or lies outside it",
                        robot_pos.x, robot_pos.y, self.map.name
                    ),
                })
            }
            None => {}
        }
        self.start(box_pos, box_yaw_rad, robot_pos, robot_heading_rad, goal);
        Ok(())
    }

    /// The map evaluation protocol's placement (the paper's map evaluation, Tables 4 and 5):
    /// the box at `box_start` jittered by ±0.25 m in x and y, yaw uniform; the robot 0.4–0.8 m
    /// behind the box (opposite the direction to `first_subgoal`, ±45°), heading uniform; the
    /// goal at `first_subgoal`. Draws until nothing overlaps a wall or the box, at most a
    /// bounded number of times ([`crate::placement`]).
    pub fn place_for_transport(
        &mut self,
        box_start: Vec2,
        first_subgoal: Vec2,
        seed: u64,
    ) -> Result<()> {
        for (name, v) in [
            ("box_start.x", box_start.x),
            ("box_start.y", box_start.y),
            ("first_subgoal.x", first_subgoal.x),
            ("first_subgoal.y", first_subgoal.y),
        ] {
            check_finite(name, v)?;
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let placed = self
            .placer()
            .for_transport(box_start, first_subgoal, &mut rng);
        if let Some((b, yaw, robot, heading, goal)) = placed {
            self.lidar.reseed(seed ^ 0x9e37_79b9_7f4a_7c15);
            self.sensing.reseed(seed);
            self.start(b, yaw, robot, heading, goal);
            return Ok(());
        }
        Err(SimError::Placement {
            what: "robot".into(),
            problem: format!(
                "no placement of the box near ({}, {}) with the robot behind it fits in map {:?}",
                box_start.x, box_start.y, self.map.name
            ),
        })
    }

    fn start(&mut self, box_pos: Vec2, box_yaw: f32, robot_pos: Vec2, heading: f32, goal: Vec2) {
        self.world.rebuild(
            (robot_pos, wrap_angle(heading)),
            (box_pos, wrap_angle(box_yaw)),
        );
        self.goal = goal;
        self.steps = 0;
        self.end = EndReason::None;
        self.started = true;
        self.observed_ranges = None;
        self.box_travel = 0.0;
        self.robot_travel = 0.0;
        self.last_box = box_pos;
        self.last_robot = robot_pos;
        self.step_limit = (self.cfg.max_steps > 0).then_some(self.cfg.max_steps);
        self.sensing.start_episode();
        let (d_og, d_ro) = self.distances();
        self.prev_d_og = d_og;
        self.prev_d_ro = d_ro;
        self.prev_align = self.align_potential();
        self.estimate_box();
        self.observe();
    }

    /// A goal is finite and inside the map's boundary: one outside could never be reached, and
    /// its distance would leave the observation's declared bounds.
    fn check_goal(&self, goal: Vec2) -> Result<()> {
        check_finite("goal.x", goal.x)?;
        check_finite("goal.y", goal.y)?;
        if !self.map.boundary.contains(goal) {
            return Err(SimError::Placement {
                what: "goal".into(),
                problem: format!(
                    "a goal at ({}, {}) lies outside the boundary of map {:?}",
                    goal.x, goal.y, self.map.name
                ),
            });
        }
        Ok(())
    }

    /// Move the goal (the runner's sub-goals). The observation and the progress reward follow it
    /// from now on (no reward jump). Moving the goal after a success continues the episode.
    pub fn set_goal(&mut self, goal: Vec2) -> Result<()> {
        self.check_goal(goal)?;
        self.goal = goal;
        if self.end == EndReason::Success {
            self.end = EndReason::None;
        }
        let (d_og, _) = self.distances();
        self.prev_d_og = d_og;
        self.prev_align = self.align_potential();
        if self.started {
            self.observe();
        }
        Ok(())
    }

    /// The alignment potential Φ of [`EnvConfig::reward_box_align`] in the true state: 0 when
    /// the box's sides (a rectangle's long side) lie along the way from its centre to the goal,
    /// −1 when turned furthest from it; 0 for a cylinder, with the term off, or with the goal
    /// at the box's centre.
    fn align_potential(&self) -> f32 {
        if self.cfg.reward_box_align == 0.0 {
            return 0.0;
        }
        let k = self.cfg.physics.object.shape.symmetry();
        let (bp, yaw) = self.world.box_pose();
        let to_goal = self.goal - bp;
        if k == 0 || to_goal.length() < 1e-6 {
            return 0.0;
        }
        let psi = yaw - to_goal.y.atan2(to_goal.x);
        -(1.0 - (k as f32 * psi).cos()) / 2.0
    }

    fn distances(&self) -> (f32, f32) {
        let (rp, _) = self.world.robot_pose();
        let (bp, _) = self.world.box_pose();
        ((self.goal - bp).length(), (bp - rp).length())
    }

    /// The state of the episode.
    pub fn info(&self) -> StepInfo {
        let (rp, rh) = self.world.robot_pose();
        let (bp, by) = self.world.box_pose();
        StepInfo {
            robot_pos: rp,
            robot_heading_rad: rh,
            box_pos: bp,
            box_yaw_rad: by,
            goal: self.goal,
            d_og_m: (self.goal - bp).length(),
            d_ro_m: (bp - rp).length(),
            box_travel_m: self.box_travel,
            robot_travel_m: self.robot_travel,
            steps: self.steps,
            end: self.end,
        }
    }

    /// Apply action `action` for one control period.
    pub fn step(&mut self, action: usize) -> Result<StepResult> {
        if self.needs_reset() {
            return Err(SimError::ResetNeeded);
        }
        let Some(&(v, omega)) = self.cfg.actions.get(action) else {
            return Err(SimError::BadAction {
                action: i64::try_from(action).unwrap_or(i64::MAX),
                n_actions: self.cfg.actions.len(),
            });
        };
        self.observed_ranges = None;
        let touched = self.execute(v, omega);
        self.estimate_box();
        self.observe();
        self.conclude_step(touched, self.turn_cost(v))
    }

    /// Execute `(v, omega)` for one control period through the actuation conditions (delay,
    /// velocity tracking; [`crate::sensing`]); whether the robot touched a wall.
    fn execute(&mut self, v: f32, omega: f32) -> bool {
        let a = self.sensing.actuate(v, omega);
        if a.delay_periods > 0.0 {
            self.world
                .step_split(a.previous, a.delay_periods, a.executed)
        } else {
            self.world.step(a.executed.0, a.executed.1)
        }
    }

    /// Execute the velocity command `(v, omega)` (m/s, rad/s) for one control period, as
    /// [`PushEnv::step`] executes an action's: the simulated robot of the ROS nodes, which
    /// follows `cmd_vel`. The command must be finite; limits are the caller's (the robot
    /// profile's firmware clamp). A simulated robot keeps driving after the box reaches the
    /// env's goal or the step limit (the controller decides when a transport ends): only a
    /// collision, or no episode started, ends it.
    pub fn step_command(&mut self, v: f32, omega: f32) -> Result<StepResult> {
        if matches!(self.end, EndReason::Success | EndReason::Truncated) {
            self.end = EndReason::None;
        }
        if self.needs_reset() {
            return Err(SimError::ResetNeeded);
        }
        check_finite("command.v", v)?;
        check_finite("command.omega", omega)?;
        self.observed_ranges = None;
        let touched = self.execute(v, omega);
        self.estimate_box();
        self.observe();
        self.conclude_step(touched, self.turn_cost(v))
    }

    /// Take an observed state as the outcome of the last control period, without simulating
    /// it: the robot's and the box's poses (from odometry and a box-pose source) and, when
    /// given, the lidar part of the observation (`n_rays` values, ranges divided by the maximum
    /// range, as the `obs` module describes them; else the lidar is cast in this env's map). The
    /// reward, the collision check (the robot's footprint against the map's walls), the success
    /// check and the step count follow as after [`PushEnv::step`]. The transport controller of
    /// the ROS nodes ([`crate::controller`]) drives the runner with it.
    pub fn step_observed(
        &mut self,
        robot: (Vec2, f32),
        object: (Vec2, f32),
        lidar: Option<&[f32]>,
    ) -> Result<StepResult> {
        if self.needs_reset() {
            return Err(SimError::ResetNeeded);
        }
        for (name, v) in [
            ("robot.x", robot.0.x),
            ("robot.y", robot.0.y),
            ("robot.yaw", robot.1),
            ("box.x", object.0.x),
            ("box.y", object.0.y),
            ("box.yaw", object.1),
        ] {
            check_finite(name, v)?;
        }
        self.world.set_robot_pose(robot.0, wrap_angle(robot.1));
        self.world.set_box_pose(object.0, wrap_angle(object.1));
        let touched = self.world.robot_touches_wall();
        self.observed_ranges = None;
        self.estimate_box();
        if let Some(l) = lidar {
            self.set_observed_lidar(l)?;
        } else {
            self.observe();
        }
        self.conclude_step(touched, 0.0)
    }

    /// Read the lidar part of the observation from `lidar` (`n_rays` values, ranges divided by
    /// the maximum range) instead of casting it in the map, until the next reset,
    /// [`PushEnv::set_state`] or [`PushEnv::step`]; the observation is made again with it.
    pub fn set_observed_lidar(&mut self, lidar: &[f32]) -> Result<()> {
        if lidar.len() != self.cfg.n_rays {
            return Err(SimError::BadLength {
                what: "observed lidar".into(),
                expected: self.cfg.n_rays,
                got: lidar.len(),
            });
        }
        if let Some(i) = lidar.iter().position(|x| !x.is_finite()) {
            return Err(SimError::BadConfig {
                name: format!("observed lidar[{i}]"),
                value: lidar[i].to_string(),
                problem: "must be finite (a beam with no return reads as 1.0)".into(),
            });
        }
        let max = self.cfg.lidar_range_m;
        self.observed_ranges = Some(lidar.iter().map(|x| x * max).collect());
        if self.started {
            self.observe();
        }
        Ok(())
    }

    /// What a step at speed `v` adds to the reward for turning in place
    /// ([`EnvConfig::reward_turn_in_place`]; 0 when it drives).
    fn turn_cost(&self, v: f32) -> f32 {
        if v == 0.0 {
            self.cfg.reward_turn_in_place
        } else {
            0.0
        }
    }

    /// The bookkeeping after a control period (the world moved, the observation is made): the
    /// step count, the distances travelled, the reward and why the episode ended.
    fn conclude_step(&mut self, touched: bool, turn_cost: f32) -> Result<StepResult> {
        self.steps += 1;
        let (rp, _) = self.world.robot_pose();
        let (bp, _) = self.world.box_pose();
        self.box_travel += (bp - self.last_box).length();
        self.robot_travel += (rp - self.last_robot).length();
        self.last_box = bp;
        self.last_robot = rp;
        let (d_og, d_ro) = self.distances();
        let align = self.align_potential();
        let (reward, terminated, truncated);
        if touched {
            reward = self.cfg.reward_collision;
            terminated = true;
            truncated = false;
            self.end = EndReason::Collision;
        } else if d_og <= self.cfg.success_radius_m {
            reward = self.cfg.reward_success;
            terminated = true;
            truncated = false;
            self.end = EndReason::Success;
        } else {
            reward = self.cfg.w_o * (self.prev_d_og - d_og)
                + self.cfg.w_r * (self.prev_d_ro - d_ro)
                + self.cfg.reward_box_align * (align - self.prev_align)
                + turn_cost;
            terminated = false;
            truncated = self.step_limit.is_some_and(|l| self.steps >= l);
            if truncated {
                self.end = EndReason::Truncated;
            }
        }
        self.prev_d_og = d_og;
        self.prev_d_ro = d_ro;
        self.prev_align = align;
        if let Some(i) = self.obs.iter().position(|x| !x.is_finite()) {
            self.end = EndReason::Collision;
            return Err(SimError::NonFinite {
                what: format!("observation[{i}]"),
                step: self.steps,
            });
        }
        Ok(StepResult {
            reward,
            terminated,
            truncated,
            info: self.info(),
        })
    }

    /// A lidar scan of `n` evenly spaced beams from the robot's centre (beam 0 along the
    /// heading, counter-clockwise), m, with this env's range limits and no noise: what the
    /// simulated robot of the ROS nodes publishes (a beam with no return reads as the maximum).
    pub fn scan_beams(&self, n: usize) -> Result<Vec<f32>> {
        let mut lidar = Lidar::new(n, self.cfg.lidar_min_range_m, self.cfg.lidar_range_m, 0.0)?;
        let mut out = vec![0.0; n];
        lidar.scan(&self.world, &mut out);
        Ok(out)
    }

    /// This control period's estimate of the box's pose (the true one with the sensing
    /// conditions off): once per period, so that observing again in the same period (a goal
    /// moved, an observed scan) shows the same estimate and updates no filter.
    fn estimate_box(&mut self) {
        self.box_seen = self.sensing.box_estimate(self.world.box_pose());
    }

    fn observe(&mut self) {
        match &self.observed_ranges {
            Some(r) => self.ranges.copy_from_slice(r),
            None => self
                .sensing
                .scan(&mut self.lidar, &self.world, &mut self.ranges),
        }
        let inv_max = 1.0 / self.cfg.lidar_range_m;
        let n = self.ranges.len();
        for (o, r) in self.obs[..n].iter_mut().zip(&self.ranges) {
            *o = r * inv_max;
        }
        let (rp, heading) = self.world.robot_pose();
        // The box's pose as estimated (the true one with the sensing conditions off).
        let (bp, yaw) = self.box_seen;
        // Rotation into the robot's frame: the conjugate of the heading.
        let to_robot = Vec2::new(heading.cos(), -heading.sin());
        let inv_d = 1.0 / self.cfg.distance_scale_m;
        let polar = |v: Vec2, out: &mut [f32]| {
            let len = v.length();
            let dir = if len > 1e-9 {
                to_robot.rotate(v / len)
            } else {
                Vec2::X
            };
            out[0] = len * inv_d;
            // A rotated unit vector can round to 1 + 1 ulp; the observation space says [-1, 1].
            out[1] = dir.x.clamp(-1.0, 1.0);
            out[2] = dir.y.clamp(-1.0, 1.0);
        };
        let tail = &mut self.obs[n..];
        polar(bp - rp, &mut tail[0..3]);
        polar(self.goal - bp, &mut tail[3..6]);
        if self.cfg.object_descriptor {
            let shape = &self.cfg.physics.object.shape;
            let (c, s) = crate::obs_object::yaw_pair(shape, yaw - heading);
            tail[6] = c;
            tail[7] = s;
            crate::obs_object::object_descriptor(
                shape,
                &mut tail[8..8 + crate::obs_object::OBJECT_DESCRIPTOR_LEN],
            );
        } else {
            let psi4 = 4.0 * (yaw - heading);
            tail[6] = psi4.cos();
            tail[7] = psi4.sin();
        }
        debug_assert!(
            self.obs.iter().all(|x| x.is_finite()),
            "non-finite observation {:?}",
            self.obs
        );
    }
}

impl Environment for PushEnv {
    fn obs_dim(&self) -> usize {
        self.cfg.obs_dim()
    }

    fn n_actions(&self) -> usize {
        self.cfg.actions.len()
    }

    fn reset(&mut self, seed: u64, obs: &mut [f32]) -> Result<()> {
        check_len(obs, self.obs.len())?;
        PushEnv::reset(self, seed)?;
        obs.copy_from_slice(&self.obs);
        Ok(())
    }

    fn step(&mut self, action: usize, obs: &mut [f32]) -> Result<StepOutcome> {
        check_len(obs, self.obs.len())?;
        let r = PushEnv::step(self, action)?;
        obs.copy_from_slice(&self.obs);
        Ok(StepOutcome {
            reward: r.reward,
            terminated: r.terminated,
            truncated: r.truncated,
            success: r.info.end == EndReason::Success,
        })
    }
}

fn check_len(obs: &[f32], expected: usize) -> Result<()> {
    if obs.len() == expected {
        Ok(())
    } else {
        Err(SimError::BadLength {
            what: "observation buffer".into(),
            expected,
            got: obs.len(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_layout_has_thirty_two_floats() {
        let cfg = EnvConfig::default();
        assert_eq!(cfg.obs_dim(), 32);
        assert_eq!(
            cfg.obs_layout(),
            "lidar24/3.5m+box(d/10m,cos,sin)+goal_from_box(d/10m,cos,sin)+yaw4(cos,sin)"
        );
    }

    #[test]
    fn wrap_angle_stays_in_minus_pi_to_pi() {
        for a in [-10.0f32, -3.2, 0.0, 3.2, 10.0] {
            let w = wrap_angle(a);
            assert!(
                (-std::f32::consts::PI..=std::f32::consts::PI).contains(&w),
                "{a} wrapped to {w}"
            );
            assert!(
                (w.cos() - a.cos()).abs() < 1e-4 && (w.sin() - a.sin()).abs() < 1e-4,
                "{a} wrapped to a different angle {w}"
            );
        }
    }
}
