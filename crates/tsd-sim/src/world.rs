//! The rapier2d pushing world: static walls from a [`Map`], a robot (a disc or a rectangle,
//! [`Footprint`]) and the pushed object (a square or rectangular box, or a cylinder,
//! [`Shape`]).
//!
//! The walls of a map are one static collider: an *oriented* (one-sided) polyline holding every
//! wall loop, wound so that the free space lies on its outward side (the boundary clockwise, the
//! obstacles counter-clockwise). A body pushed hard against a wall is always resolved back into
//! the free space, never through it, which is what keeps thin maze walls tight.
//!
//! A control period (0.2 s by default) is split into `substeps` rapier steps (default 1, with
//! `solver_iterations` = 4 internal TGS substeps of 0.05 s). While the box is near a wall (its
//! centre closer than its half diagonal plus `wall_zone_m` = 0.1 m), the period is split into
//! `wall_substeps` = 6 rapier steps of one solver iteration each instead (more iterations for a
//! robot much heavier than the object: [`wall_iteration_factor`]): with a single long step
//! a box squeezed between the robot and a wall, turning, sank a corner up to 5 cm into the wall
//! (the contact points are only recomputed between rapier steps); with 6 short ones the soak's
//! deepest overlap is about 1 cm. Away from walls one step costs a third as much. Before every
//! rapier step the robot's velocity is set to the command (v along its heading, ω), so the
//! command is tracked ideally while the solver still stops the robot at walls and lets it push
//! the box. Nothing tunnels: the robot moves at most 0.3 m/s × 0.2 s = 0.06 m per control period
//! and the box about as much, far less than the robot's radius (0.105 m) or the box's half side
//! (0.2 m); the bodies carry a soft-CCD prediction of 0.1 m so that contacts with walls exist
//! before the bodies reach them (speculative contacts), and the walls are one-sided. The box
//! never sleeps and contact recycling is off (both left stale box–wall contacts). The soak test
//! (`crate::soak`) checks all of it over all maps.
//!
//! Geometric queries (lidar, robot–wall contact) run directly on the wall polyline (which has its
//! own BVH) and the object's shape ([`ObjectShape`]: a cuboid or a ball, no allocation per
//! query) with parry, so no query pipeline is rebuilt per step.
//!
//! The robot–wall gap of a disc robot is the distance from its centre to the walls minus its
//! radius (one point query). A rectangular robot is first tested the same way against its
//! circumradius, which settles every step where no wall is near; only within that distance is
//! its rectangle, at its pose, queried against the wall polyline (parry's distance, and its
//! contact for the depth of an overlap).

use parry2d::shape::{Ball, Shape as ParryShape};
use rapier2d::prelude::*;
use serde::{Deserialize, Serialize};
use tsd_decomp::{Footprint, Map, ObjectSpec, Shape};

use crate::wall_rays::WallRays;
use crate::{Result, SimError, Vec2};

/// Physical parameters of the pushing world.
///
/// The robot's footprint and the object were `robot_radius_m`, `box_side_m`, `box_mass_kg` and
/// `box_friction` before objects and robots became inputs; configurations and model metadata
/// written that way still read (as a disc robot and a square box), and a file that gives both
/// the old and the new form of one is refused.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "PhysicsConfigFile")]
pub struct PhysicsConfig {
    /// The robot's footprint (default: the paper's disc, r = 0.105 m, TurtleBot3 Burger's
    /// navigation footprint).
    pub robot_footprint: Footprint,
    /// Mass of the robot, kg.
    pub robot_mass_kg: f32,
    /// The pushed object: its shape, size, mass and friction (default: the paper's 0.4 m,
    /// 0.5 kg box).
    pub object: ObjectSpec,
    /// How far a box released at 0.3 m/s slides before it stops, m (floor friction).
    ///
    /// The box's linear and angular damping are derived from it for the physics time step.
    pub box_stop_distance_m: f32,
    /// Friction coefficient of the robot's collider.
    pub robot_friction: f32,
    /// Friction coefficient of the walls (pairs use the average of the two coefficients).
    pub wall_friction: f32,
    /// Rapier solver iterations (internal TGS substeps) per rapier step.
    pub solver_iterations: usize,
    /// The robot touches a wall when its footprint is within this distance of it, m.
    pub collision_margin_m: f32,
    /// Soft-CCD prediction distance of the robot and the box, m (speculative contacts).
    pub ccd_prediction_m: f32,
    /// Rapier's contact prediction distance, m: pairs closer than this get speculative
    /// contacts (it covers the box's corners swinging into a wall while it turns).
    pub prediction_distance_m: f32,
    /// Rapier steps per control period while the box is near a wall (see the module docs);
    /// 0: the same as elsewhere.
    pub wall_substeps: usize,
    /// Rapier solver iterations per rapier step while the box is near a wall.
    pub wall_solver_iterations: usize,
    /// The box is near a wall when its shape could come within this distance of one (its
    /// centre closer than its turning radius plus this), m.
    pub wall_zone_m: f32,
    /// Natural frequency of the soft contact constraints, Hz (contacts with walls use twice it).
    pub contact_frequency_hz: f32,
    /// Damping ratio of the soft contact constraints.
    pub contact_damping_ratio: f32,
}

impl Default for PhysicsConfig {
    fn default() -> Self {
        PhysicsConfig {
            robot_footprint: Footprint::default(),
            robot_mass_kg: 1.0,
            object: ObjectSpec::default(),
            box_stop_distance_m: 0.08,
            robot_friction: 0.5,
            wall_friction: 0.1,
            solver_iterations: 4,
            collision_margin_m: 0.01,
            ccd_prediction_m: 0.1,
            prediction_distance_m: 0.02,
            wall_substeps: 6,
            wall_solver_iterations: 1,
            wall_zone_m: 0.1,
            contact_frequency_hz: 30.0,
            contact_damping_ratio: 10.0,
        }
    }
}

/// [`PhysicsConfig`] as files write it: today's fields, plus the fields it had before objects
/// and robots became inputs (read into the new ones).
#[derive(Deserialize)]
#[serde(default, deny_unknown_fields)]
struct PhysicsConfigFile {
    robot_footprint: Option<Footprint>,
    robot_mass_kg: f32,
    object: Option<ObjectSpec>,
    box_stop_distance_m: f32,
    robot_friction: f32,
    wall_friction: f32,
    solver_iterations: usize,
    collision_margin_m: f32,
    ccd_prediction_m: f32,
    prediction_distance_m: f32,
    wall_substeps: usize,
    wall_solver_iterations: usize,
    wall_zone_m: f32,
    contact_frequency_hz: f32,
    contact_damping_ratio: f32,
    // The fields before objects and robots became inputs.
    robot_radius_m: Option<f32>,
    box_side_m: Option<f32>,
    box_mass_kg: Option<f32>,
    box_friction: Option<f32>,
}

impl Default for PhysicsConfigFile {
    fn default() -> Self {
        let d = PhysicsConfig::default();
        PhysicsConfigFile {
            robot_footprint: None,
            robot_mass_kg: d.robot_mass_kg,
            object: None,
            box_stop_distance_m: d.box_stop_distance_m,
            robot_friction: d.robot_friction,
            wall_friction: d.wall_friction,
            solver_iterations: d.solver_iterations,
            collision_margin_m: d.collision_margin_m,
            ccd_prediction_m: d.ccd_prediction_m,
            prediction_distance_m: d.prediction_distance_m,
            wall_substeps: d.wall_substeps,
            wall_solver_iterations: d.wall_solver_iterations,
            wall_zone_m: d.wall_zone_m,
            contact_frequency_hz: d.contact_frequency_hz,
            contact_damping_ratio: d.contact_damping_ratio,
            robot_radius_m: None,
            box_side_m: None,
            box_mass_kg: None,
            box_friction: None,
        }
    }
}

impl TryFrom<PhysicsConfigFile> for PhysicsConfig {
    type Error = String;

    fn try_from(f: PhysicsConfigFile) -> std::result::Result<Self, String> {
        let robot_footprint = match (f.robot_footprint, f.robot_radius_m) {
            (Some(_), Some(_)) => {
                return Err(
                    "physics: give the robot as `robot_footprint` or as the older `robot_radius_m`, not both"
                        .into(),
                )
            }
            (Some(fp), None) => fp,
            (None, Some(radius_m)) => Footprint::Disc { radius_m },
            (None, None) => Footprint::default(),
        };
        let legacy_box =
            f.box_side_m.is_some() || f.box_mass_kg.is_some() || f.box_friction.is_some();
        let object = match (f.object, legacy_box) {
            (Some(_), true) => {
                return Err(
                    "physics: give the object as `object` or as the older `box_side_m`/`box_mass_kg`/`box_friction`, not both"
                        .into(),
                )
            }
            (Some(o), false) => o,
            (None, _) => {
                let d = ObjectSpec::default();
                ObjectSpec {
                    shape: Shape::Square {
                        side_m: f.box_side_m.unwrap_or(tsd_decomp::object::PAPER_BOX_SIDE_M),
                    },
                    mass_kg: f.box_mass_kg.unwrap_or(d.mass_kg),
                    friction: f.box_friction.unwrap_or(d.friction),
                }
            }
        };
        Ok(PhysicsConfig {
            robot_footprint,
            robot_mass_kg: f.robot_mass_kg,
            object,
            box_stop_distance_m: f.box_stop_distance_m,
            robot_friction: f.robot_friction,
            wall_friction: f.wall_friction,
            solver_iterations: f.solver_iterations,
            collision_margin_m: f.collision_margin_m,
            ccd_prediction_m: f.ccd_prediction_m,
            prediction_distance_m: f.prediction_distance_m,
            wall_substeps: f.wall_substeps,
            wall_solver_iterations: f.wall_solver_iterations,
            wall_zone_m: f.wall_zone_m,
            contact_frequency_hz: f.contact_frequency_hz,
            contact_damping_ratio: f.contact_damping_ratio,
        })
    }
}

/// The release speed at which [`PhysicsConfig::box_stop_distance_m`] is defined, m/s.
pub const BOX_STOP_REFERENCE_SPEED: f32 = 0.3;

fn bad(name: &str, value: impl ToString, problem: &str) -> SimError {
    SimError::BadConfig {
        name: name.to_string(),
        value: value.to_string(),
        problem: problem.to_string(),
    }
}

/// Check that `value` is finite and positive.
pub(crate) fn check_positive(name: &str, value: f32) -> Result<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(bad(name, value, "must be finite and positive"))
    }
}

/// Check that `value` is finite and not negative.
pub(crate) fn check_non_negative(name: &str, value: f32) -> Result<()> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(bad(name, value, "must be finite and not negative"))
    }
}

impl PhysicsConfig {
    /// Validate every field (NaN, negative, zero where it matters).
    pub fn validate(&self) -> Result<()> {
        self.robot_footprint.validate().map_err(|e| {
            bad(
                "physics.robot_footprint",
                self.robot_footprint,
                &e.to_string(),
            )
        })?;
        check_positive("physics.robot_mass_kg", self.robot_mass_kg)?;
        self.object
            .validate()
            .map_err(|e| bad("physics.object", self.object.spec_string(), &e.to_string()))?;
        check_positive("physics.box_stop_distance_m", self.box_stop_distance_m)?;
        check_non_negative("physics.robot_friction", self.robot_friction)?;
        check_non_negative("physics.wall_friction", self.wall_friction)?;
        check_non_negative("physics.collision_margin_m", self.collision_margin_m)?;
        check_non_negative("physics.ccd_prediction_m", self.ccd_prediction_m)?;
        check_positive("physics.prediction_distance_m", self.prediction_distance_m)?;
        check_non_negative("physics.wall_zone_m", self.wall_zone_m)?;
        if self.wall_substeps > 100 {
            return Err(bad(
                "physics.wall_substeps",
                self.wall_substeps,
                "must be in 0..=100",
            ));
        }
        check_positive("physics.contact_frequency_hz", self.contact_frequency_hz)?;
        check_non_negative("physics.contact_damping_ratio", self.contact_damping_ratio)?;
        for (name, n) in [
            ("physics.solver_iterations", self.solver_iterations),
            (
                "physics.wall_solver_iterations",
                self.wall_solver_iterations,
            ),
        ] {
            if n == 0 || n > 64 {
                return Err(bad(name, n, "must be in 1..=64"));
            }
        }
        Ok(())
    }

    /// The box's damping coefficient (1/s) for a physics step of `dt` seconds.
    ///
    /// Rapier scales velocities by `1 / (1 + dt c)` after each step, so a box released at
    /// speed `v` slides `v / c + v dt`; solving for the configured stop distance gives `c`.
    pub fn box_damping(&self, dt: f32) -> Result<f32> {
        let v = BOX_STOP_REFERENCE_SPEED;
        let slack = self.box_stop_distance_m - v * dt;
        if slack <= 1e-4 {
            return Err(bad(
                "physics.box_stop_distance_m",
                self.box_stop_distance_m,
                &format!(
                    "must exceed the distance travelled in one physics step at {v} m/s ({:.3} m): use more substeps",
                    v * dt
                ),
            ));
        }
        Ok(v / slack)
    }
}

/// The rapier2d world of one environment.
pub struct World {
    physics: PhysicsWorld,
    robot: RigidBodyHandle,
    object: RigidBodyHandle,
    walls: SharedShape,
    /// The walls as the lidar casts them ([`crate::wall_rays`]).
    wall_rays: WallRays,
    box_shape: Cuboid,
    object_shape: ObjectShape,
    robot_shape: Option<Cuboid>,
    cfg: PhysicsConfig,
    substeps: usize,
    wall_substeps: usize,
    wall_iterations: usize,
    dt: f32,
    wall_dt: f32,
    box_damping: f32,
    wall_box_damping: f32,
    current_dt: f32,
    last_substeps: usize,
}

impl std::fmt::Debug for World {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("World")
            .field("robot", &self.robot_pose())
            .field("box", &self.box_pose())
            .field("substeps", &self.substeps)
            .field("dt", &self.dt)
            .finish_non_exhaustive()
    }
}

/// The wall polyline of a map: every loop, oriented so that the free space is outward.
pub fn wall_polyline(map: &Map) -> Polyline {
    let mut vertices = Vec::new();
    let mut indices = Vec::new();
    let mut push_loop = |pts: &mut dyn Iterator<Item = Vec2>| {
        let start = vertices.len() as u32;
        vertices.extend(pts);
        let n = vertices.len() as u32 - start;
        for i in 0..n {
            indices.push([start + i, start + (i + 1) % n]);
        }
    };
    // The boundary is stored counter-clockwise: reverse it so that the exterior is solid.
    push_loop(&mut map.boundary.points().iter().rev().copied());
    for o in &map.obstacles {
        push_loop(&mut o.points().iter().copied());
    }
    Polyline::with_flags(vertices, Some(indices), PolylineFlags::ORIENTED)
}

/// The collider of the robot's footprint.
fn robot_collider(fp: &Footprint) -> ColliderBuilder {
    match *fp {
        Footprint::Disc { radius_m } => ColliderBuilder::ball(radius_m),
        Footprint::Rect { length_m, width_m } => {
            ColliderBuilder::cuboid(length_m * 0.5, width_m * 0.5)
        }
    }
}

/// The collider of the object's shape.
fn object_collider(shape: &Shape) -> ColliderBuilder {
    match *shape {
        Shape::Cylinder { diameter_m } => ColliderBuilder::ball(diameter_m * 0.5),
        _ => {
            let (hx, hy) = shape.half_extents();
            ColliderBuilder::cuboid(hx, hy)
        }
    }
}

/// The robot-to-object mass ratio of the paper's pair (1.0 kg robot, 0.5 kg box), for which the
/// wall-zone solver settings were validated (see [`wall_iteration_factor`]).
pub const PAPER_MASS_RATIO: f32 = 2.0;

/// How many times [`PhysicsConfig::wall_solver_iterations`] the solver runs per rapier step
/// near walls: `⌈(robot mass / object mass) / PAPER_MASS_RATIO⌉`, at least 1 (1 for the paper's
/// pair and any lighter robot or heavier object).
///
/// A robot driven at its command pushes a box wedged against a wall with its whole momentum
/// every step; the Gauss–Seidel solver's one iteration converges more slowly the heavier the
/// robot is against the box, and the soak saw a 1.8 kg Waffle Pi sink a 0.5 kg box's corner
/// 2.4 cm into a wall (the paper's pair: at most 1.6 cm). Scaling the iterations with the mass
/// ratio keeps the solver as converged per unit of ratio as the paper's pair.
pub fn wall_iteration_factor(cfg: &PhysicsConfig) -> usize {
    let ratio = cfg.robot_mass_kg / cfg.object.mass_kg;
    // Finite and positive: validated; at most 64 iterations in all.
    ((ratio / PAPER_MASS_RATIO).ceil() as usize).clamp(1, 64 / cfg.wall_solver_iterations.max(1))
}

/// Sides of the polygon that outlines a disc or a cylinder ([`World::object_outline`]).
pub const CYLINDER_OUTLINE_SIDES: usize = 24;

/// The object's shape as parry sees it: a cuboid (a square or rectangular box) or a ball (a
/// cylinder). An enum rather than a `dyn` shape, so that the hot queries (the lidar's rays, the
/// wall-zone test) dispatch with a `match` and nothing is allocated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ObjectShape {
    /// A square or rectangular box.
    Cuboid(Cuboid),
    /// A cylinder.
    Ball(Ball),
}

impl ObjectShape {
    /// The parry shape of `shape`.
    pub fn of(shape: &Shape) -> ObjectShape {
        match *shape {
            Shape::Cylinder { diameter_m } => ObjectShape::Ball(Ball::new(diameter_m * 0.5)),
            _ => {
                let (hx, hy) = shape.half_extents();
                ObjectShape::Cuboid(Cuboid::new(Vec2::new(hx, hy)))
            }
        }
    }

    /// The shape as a parry trait object (for parry's pairwise queries).
    pub fn as_parry(&self) -> &dyn ParryShape {
        match self {
            ObjectShape::Cuboid(c) => c,
            ObjectShape::Ball(b) => b,
        }
    }

    /// The radius of the smallest disc about the centre holding the shape (the disc it sweeps
    /// turning in place), m: a box's half diagonal, a cylinder's radius.
    pub fn turn_radius(&self) -> f32 {
        match self {
            ObjectShape::Cuboid(c) => c.half_extents.length(),
            ObjectShape::Ball(b) => b.radius,
        }
    }

    /// The distance along `ray` (in the shape's frame) to the shape's surface, if within
    /// `max_toi` (`solid`: a ray starting inside hits at 0).
    #[inline]
    pub fn cast_local_ray(&self, ray: &Ray, max_toi: f32, solid: bool) -> Option<f32> {
        match self {
            ObjectShape::Cuboid(c) => c.cast_local_ray(ray, max_toi, solid),
            ObjectShape::Ball(b) => b.cast_local_ray(ray, max_toi, solid),
        }
    }

    /// The distance from the shape at `pose` to the point `p`, m (`solid`: 0 inside).
    pub fn distance_to_point(&self, pose: &Pose, p: Vec2, solid: bool) -> f32 {
        match self {
            ObjectShape::Cuboid(c) => c.distance_to_point(pose, p, solid),
            ObjectShape::Ball(b) => b.distance_to_point(pose, p, solid),
        }
    }

    /// The outline of the shape at `pose`: a box's four corners (counter-clockwise from
    /// `(+hx, +hy)`), a [`CYLINDER_OUTLINE_SIDES`]-gon on a cylinder's rim.
    pub fn outline(&self, pose: &Pose) -> Vec<Vec2> {
        match self {
            ObjectShape::Cuboid(c) => rect_outline(c.half_extents, pose).to_vec(),
            ObjectShape::Ball(b) => circle_outline(b.radius, pose),
        }
    }
}

/// The corners of the rectangle of half extents `h` at `pose`, counter-clockwise from
/// `(+hx, +hy)`.
fn rect_outline(h: Vec2, pose: &Pose) -> [Vec2; 4] {
    [
        pose.transform_point(Vec2::new(h.x, h.y)),
        pose.transform_point(Vec2::new(-h.x, h.y)),
        pose.transform_point(Vec2::new(-h.x, -h.y)),
        pose.transform_point(Vec2::new(h.x, -h.y)),
    ]
}

/// A regular [`CYLINDER_OUTLINE_SIDES`]-gon with its vertices on the circle of `radius` about
/// `pose`'s centre (the first at the pose's x axis).
fn circle_outline(radius: f32, pose: &Pose) -> Vec<Vec2> {
    (0..CYLINDER_OUTLINE_SIDES)
        .map(|i| {
            let a = std::f32::consts::TAU * i as f32 / CYLINDER_OUTLINE_SIDES as f32;
            pose.transform_point(Vec2::new(a.cos(), a.sin()) * radius)
        })
        .collect()
}

/// The outline of the footprint `fp` at `pose` (see [`World::robot_outline`]).
pub fn footprint_outline(fp: &Footprint, pose: &Pose) -> Vec<Vec2> {
    match *fp {
        Footprint::Disc { radius_m } => circle_outline(radius_m, pose),
        Footprint::Rect { length_m, width_m } => {
            rect_outline(Vec2::new(length_m * 0.5, width_m * 0.5), pose).to_vec()
        }
    }
}

impl World {
    /// Build the world of `map`, the robot and the box parked at the map's first free corner
    /// region (callers place them with [`World::set_robot_pose`] / [`World::set_box_pose`]).
    ///
    /// `control_period_s` is split into `substeps` rapier steps.
    pub fn new(
        map: &Map,
        cfg: &PhysicsConfig,
        control_period_s: f32,
        substeps: usize,
    ) -> Result<World> {
        cfg.validate()?;
        check_positive("control_period_s", control_period_s)?;
        if substeps == 0 || substeps > 100 {
            return Err(bad("substeps", substeps, "must be in 1..=100"));
        }
        let dt = control_period_s / substeps as f32;
        let box_damping = cfg.box_damping(dt)?;
        let wall_substeps = if cfg.wall_substeps == 0 {
            substeps
        } else {
            cfg.wall_substeps
        };
        let wall_dt = control_period_s / wall_substeps as f32;
        let wall_iterations = cfg.wall_solver_iterations * wall_iteration_factor(cfg);
        let wall_box_damping = cfg.box_damping(wall_dt)?;
        let walls = SharedShape::new(wall_polyline(map));
        let (hx, hy) = cfg.object.shape.half_extents();
        let (min, max) = map.bounds();
        let centre = (min + max) * 0.5;
        let mut world = World {
            physics: PhysicsWorld::new(),
            robot: RigidBodyHandle::invalid(),
            object: RigidBodyHandle::invalid(),
            walls,
            wall_rays: WallRays::new(map),
            box_shape: Cuboid::new(Vec2::new(hx, hy)),
            object_shape: ObjectShape::of(&cfg.object.shape),
            robot_shape: match cfg.robot_footprint {
                Footprint::Disc { .. } => None,
                Footprint::Rect { length_m, width_m } => {
                    Some(Cuboid::new(Vec2::new(length_m * 0.5, width_m * 0.5)))
                }
            },
            cfg: cfg.clone(),
            substeps,
            wall_substeps,
            wall_iterations,
            dt,
            wall_dt,
            box_damping,
            wall_box_damping,
            current_dt: dt,
            last_substeps: substeps,
        };
        world.rebuild(
            (centre - Vec2::new(1.0, 0.0), 0.0),
            (centre + Vec2::new(1.0, 0.0), 0.0),
        );
        Ok(world)
    }

    /// Recreate the rapier state from scratch with the robot and box at the given poses.
    ///
    /// Resets use this, so that an episode does not depend on the history of the world
    /// (warm-start caches, sleeping islands): same seed, same trajectory.
    pub fn rebuild(&mut self, robot: (Vec2, f32), object: (Vec2, f32)) {
        let cfg = &self.cfg;
        let mut pw = PhysicsWorld::new();
        pw.gravity = Vec2::ZERO;
        pw.integration_parameters.dt = self.dt;
        pw.integration_parameters.num_solver_iterations = cfg.solver_iterations;
        pw.integration_parameters.normalized_prediction_distance = cfg.prediction_distance_m;
        // Recycled contacts may be stale by up to 5 cm: a box turning against a wall would
        // sink its corner that deep before the pair is recomputed.
        pw.integration_parameters.contact_recycling = false;
        pw.integration_parameters.contact_softness =
            SpringCoefficients::new(cfg.contact_frequency_hz, cfg.contact_damping_ratio);
        pw.integration_parameters.static_contact_softness =
            SpringCoefficients::new(2.0 * cfg.contact_frequency_hz, cfg.contact_damping_ratio);
        pw.insert_collider(
            ColliderBuilder::new(self.walls.clone())
                .friction(cfg.wall_friction)
                .restitution(0.0),
            None,
        );
        let (robot_handle, _) = pw.insert(
            RigidBodyBuilder::dynamic()
                .translation(robot.0)
                .rotation(robot.1)
                .soft_ccd_prediction(cfg.ccd_prediction_m)
                .can_sleep(false),
            robot_collider(&cfg.robot_footprint)
                .mass(cfg.robot_mass_kg)
                .friction(cfg.robot_friction)
                .restitution(0.0),
        );
        let (box_handle, _) = pw.insert(
            RigidBodyBuilder::dynamic()
                .translation(object.0)
                .rotation(object.1)
                .linear_damping(self.box_damping)
                .angular_damping(self.box_damping)
                .soft_ccd_prediction(cfg.ccd_prediction_m)
                // A box woken from sleep by the robot sank its corners into walls: its contacts
                // with the walls were stale. Two bodies never cost much awake.
                .can_sleep(false),
            object_collider(&cfg.object.shape)
                .mass(cfg.object.mass_kg)
                .friction(cfg.object.friction)
                .restitution(0.0),
        );
        self.physics = pw;
        self.robot = robot_handle;
        self.object = box_handle;
        self.current_dt = self.dt;
        self.last_substeps = self.substeps;
    }

    /// The physical parameters.
    pub fn config(&self) -> &PhysicsConfig {
        &self.cfg
    }

    /// Rapier steps per control period away from walls.
    pub fn substeps(&self) -> usize {
        self.substeps
    }

    /// Rapier steps per control period while the box is near a wall.
    pub fn wall_substeps(&self) -> usize {
        self.wall_substeps
    }

    /// Solver iterations per rapier step near walls ([`wall_iteration_factor`] times
    /// [`PhysicsConfig::wall_solver_iterations`]).
    pub fn wall_solver_iterations(&self) -> usize {
        self.wall_iterations
    }

    /// Rapier steps taken by the last [`World::step`].
    pub fn last_substeps(&self) -> usize {
        self.last_substeps
    }

    /// Whether the object could come within the wall zone of a wall: its centre closer to one
    /// than its turning radius plus [`PhysicsConfig::wall_zone_m`].
    pub fn box_near_wall(&self) -> bool {
        let (p, _) = self.box_pose();
        let reach = self.object_shape.turn_radius() + self.cfg.wall_zone_m;
        self.walls().distance_to_local_point(p, false) < reach
    }

    /// Length of one rapier step away from walls, s.
    pub fn physics_dt(&self) -> f32 {
        self.dt
    }

    /// The box's damping coefficient (linear and angular), 1/s.
    pub fn box_damping(&self) -> f32 {
        self.box_damping
    }

    /// The wall polyline (one-sided, free space outward).
    pub fn walls(&self) -> &Polyline {
        self.walls
            .as_polyline()
            .expect("the wall shape is always a polyline")
    }

    /// The walls as the lidar casts them: the same readings as [`World::walls`], cheaper on
    /// floors of many small obstacles ([`crate::wall_rays`]).
    pub fn wall_rays(&self) -> &WallRays {
        &self.wall_rays
    }

    /// The object's bounding box (half extents), in its own frame: the box itself for a square
    /// or a rectangle, the bounding square of a cylinder. Geometric queries want
    /// [`World::object_shape`], the object's real shape.
    pub fn box_shape(&self) -> &Cuboid {
        &self.box_shape
    }

    /// The object's real shape, in its own frame (a cuboid for a box, a ball for a cylinder).
    pub fn object_shape(&self) -> &ObjectShape {
        &self.object_shape
    }

    /// The robot's rectangle (half extents), in its own frame; `None` for a disc robot.
    pub fn robot_rect(&self) -> Option<&Cuboid> {
        self.robot_shape.as_ref()
    }

    /// Advance one control period with the command `v` (m/s, along the heading) and `omega`
    /// (rad/s). Returns whether the robot touched a wall after any rapier step.
    pub fn step(&mut self, v: f32, omega: f32) -> bool {
        let mut touched = false;
        let near = self.wall_substeps != self.substeps && self.box_near_wall();
        let (n, dt, damping, iterations) = if near {
            (
                self.wall_substeps,
                self.wall_dt,
                self.wall_box_damping,
                self.wall_iterations,
            )
        } else {
            (
                self.substeps,
                self.dt,
                self.box_damping,
                self.cfg.solver_iterations,
            )
        };
        if dt != self.current_dt {
            self.current_dt = dt;
            self.physics.integration_parameters.dt = dt;
            self.physics.integration_parameters.num_solver_iterations = iterations;
            let rb = &mut self.physics.bodies[self.object];
            rb.set_linear_damping(damping);
            rb.set_angular_damping(damping);
        }
        self.last_substeps = n;
        for _ in 0..n {
            let rb = &mut self.physics.bodies[self.robot];
            let heading = rb.rotation().angle();
            rb.set_linvel(Vec2::new(heading.cos(), heading.sin()) * v, true);
            rb.set_angvel(omega, true);
            self.physics.step();
            touched |= self.robot_touches_wall();
        }
        touched
    }

    /// Distance from the robot's footprint to the nearest wall, m (negative when it overlaps:
    /// minus the depth of the overlap).
    ///
    /// A disc: the distance from its centre to the walls minus its radius. A rectangle: its
    /// rectangle at the robot's pose against the wall polyline.
    pub fn robot_wall_gap(&self) -> f32 {
        let (p, _) = self.robot_pose();
        match &self.robot_shape {
            None => {
                self.walls().distance_to_local_point(p, false)
                    - self.cfg.robot_footprint.circumradius()
            }
            Some(rect) => self.rect_wall_gap(rect, self.physics.bodies[self.robot].position()),
        }
    }

    /// [`World::robot_wall_gap`] with the robot turned in place to `heading_rad` (its centre
    /// kept): what a turn in place would leave. A disc's gap does not depend on the heading.
    pub fn robot_wall_gap_at_heading(&self, heading_rad: f32) -> f32 {
        self.robot_wall_gap_at_pose(self.robot_pose().0, heading_rad)
    }

    /// [`World::robot_wall_gap`] with the robot at `position`, heading `heading_rad` (a
    /// predicted pose; the world is not moved): what a command would leave. A disc: the
    /// distance from `position` to the walls minus its radius.
    pub fn robot_wall_gap_at_pose(&self, position: Vec2, heading_rad: f32) -> f32 {
        match &self.robot_shape {
            None => {
                self.walls().distance_to_local_point(position, false)
                    - self.cfg.robot_footprint.circumradius()
            }
            Some(rect) => self.rect_wall_gap(rect, &Pose::new(position, heading_rad)),
        }
    }

    /// The gap to the walls of a rectangular robot at `position`, heading `heading_rad`, with
    /// its rectangle lengthened forward by `ahead_m` (the room to drive on); `None` for a disc
    /// robot.
    pub fn robot_lane_gap(&self, position: Vec2, heading_rad: f32, ahead_m: f32) -> Option<f32> {
        let rect = self.robot_shape.as_ref()?;
        let ahead = ahead_m.max(0.0);
        let long = Cuboid::new(Vec2::new(
            rect.half_extents.x + 0.5 * ahead,
            rect.half_extents.y,
        ));
        let centre = position + Vec2::from_angle(heading_rad) * (0.5 * ahead);
        Some(self.rect_wall_gap(&long, &Pose::new(centre, heading_rad)))
    }

    /// The free width across `heading_rad` at `position`: the distances to the first wall to
    /// the left and to the right (each at most `max_m`), added, m.
    pub fn width_across(&self, position: Vec2, heading_rad: f32, max_m: f32) -> f32 {
        let rot = Vec2::from_angle(heading_rad + std::f32::consts::FRAC_PI_2);
        let mut out = [0.0; 2];
        self.wall_rays.cast(
            position,
            rot,
            &[Vec2::new(1.0, 0.0), Vec2::new(-1.0, 0.0)],
            max_m,
            &mut out,
        );
        out[0] + out[1]
    }

    /// The signed gap between the rectangle `rect` at `pose` and the walls, m.
    fn rect_wall_gap(&self, rect: &Cuboid, pose: &Pose) -> f32 {
        let walls = self.walls();
        match parry2d::query::distance(pose, rect, &Pose::IDENTITY, walls) {
            Ok(d) if d.distance > 0.0 => d.distance,
            _ => parry2d::query::contact(pose, rect, &Pose::IDENTITY, walls, 0.0)
                .ok()
                .flatten()
                .map_or(0.0, |c| c.dist.min(0.0)),
        }
    }

    /// Whether the robot's footprint is within the collision margin of a wall.
    pub fn robot_touches_wall(&self) -> bool {
        let margin = self.cfg.collision_margin_m;
        match &self.robot_shape {
            None => self.robot_wall_gap() <= margin,
            Some(rect) => {
                let rb = &self.physics.bodies[self.robot];
                let pose = *rb.position();
                let walls = self.walls();
                // Far from every wall (its circumscribed disc clear by the margin): no query.
                let centre_gap = walls.distance_to_local_point(pose.translation, false)
                    - self.cfg.robot_footprint.circumradius();
                if centre_gap > margin {
                    return false;
                }
                self.rect_wall_gap(rect, &pose) <= margin
            }
        }
    }

    /// The robot's centre and heading (rad).
    pub fn robot_pose(&self) -> (Vec2, f32) {
        let rb = &self.physics.bodies[self.robot];
        (rb.translation(), rb.rotation().angle())
    }

    /// The box's centre and yaw (rad).
    pub fn box_pose(&self) -> (Vec2, f32) {
        let rb = &self.physics.bodies[self.object];
        (rb.translation(), rb.rotation().angle())
    }

    /// The box's pose as a parry pose (for queries against its cuboid).
    pub fn box_iso(&self) -> Pose {
        *self.physics.bodies[self.object].position()
    }

    /// The box's velocity: linear (m/s) and angular (rad/s).
    pub fn box_velocity(&self) -> (Vec2, f32) {
        let rb = &self.physics.bodies[self.object];
        (rb.linvel(), rb.angvel())
    }

    /// The robot's velocity: linear (m/s) and angular (rad/s).
    pub fn robot_velocity(&self) -> (Vec2, f32) {
        let rb = &self.physics.bodies[self.robot];
        (rb.linvel(), rb.angvel())
    }

    /// Teleport the robot (velocity zeroed).
    pub fn set_robot_pose(&mut self, p: Vec2, heading_rad: f32) {
        let rb = &mut self.physics.bodies[self.robot];
        rb.set_position(Pose::new(p, heading_rad), true);
        rb.set_linvel(Vec2::ZERO, true);
        rb.set_angvel(0.0, true);
    }

    /// Teleport the box (velocity zeroed).
    pub fn set_box_pose(&mut self, p: Vec2, yaw_rad: f32) {
        self.set_box_state(p, yaw_rad, Vec2::ZERO, 0.0);
    }

    /// Teleport the box with a velocity (m/s, rad/s): for tests of the floor friction.
    pub fn set_box_state(&mut self, p: Vec2, yaw_rad: f32, linvel: Vec2, angvel: f32) {
        let rb = &mut self.physics.bodies[self.object];
        rb.set_position(Pose::new(p, yaw_rad), true);
        rb.set_linvel(linvel, true);
        rb.set_angvel(angvel, true);
    }

    /// The object's outline in the map frame: the four corners of a box (as
    /// [`World::box_corners`]), a regular [`CYLINDER_OUTLINE_SIDES`]-gon on a cylinder's rim.
    pub fn object_outline(&self) -> Vec<Vec2> {
        self.object_shape.outline(&self.box_iso())
    }

    /// The robot's outline in the map frame: the four corners of a rectangle, a regular
    /// [`CYLINDER_OUTLINE_SIDES`]-gon on a disc's rim.
    pub fn robot_outline(&self) -> Vec<Vec2> {
        let pose = *self.physics.bodies[self.robot].position();
        footprint_outline(&self.cfg.robot_footprint, &pose)
    }

    /// The robot's pose as a parry pose (for queries against its footprint).
    pub fn robot_iso(&self) -> Pose {
        *self.physics.bodies[self.robot].position()
    }

    /// The four corners of the box, in the map frame (of its bounding square for a cylinder;
    /// [`World::object_outline`] follows the shape).
    pub fn box_corners(&self) -> [Vec2; 4] {
        let iso = self.box_iso();
        let h = self.box_shape.half_extents;
        [
            iso.transform_point(Vec2::new(h.x, h.y)),
            iso.transform_point(Vec2::new(-h.x, h.y)),
            iso.transform_point(Vec2::new(-h.x, -h.y)),
            iso.transform_point(Vec2::new(h.x, -h.y)),
        ]
    }
}

/// A control period split between two commands: the sensing delay ([`crate::sensing`]).
impl World {
    /// Advance one control period executing the command `first` (m/s, rad/s) for its first
    /// `split` (a fraction of the period, 0..=1) and `then` for the rest; returns whether the
    /// robot touched a wall after any rapier step.
    ///
    /// The period's rapier steps are [`World::step`]'s (as many and as long, near a wall as
    /// away from one); the step in which the command changes is cut in two at the change, each
    /// piece with the box's damping for its length. A piece shorter than 1 % of the step is
    /// not cut off: that step runs the other command whole. `split <= 0` is `step(then)` and
    /// `split >= 1` is `step(first)`, exactly.
    pub fn step_split(&mut self, first: (f32, f32), split: f32, then: (f32, f32)) -> bool {
        if split.is_nan() || split <= 0.0 {
            return self.step(then.0, then.1);
        }
        if split >= 1.0 {
            return self.step(first.0, first.1);
        }
        let near = self.wall_substeps != self.substeps && self.box_near_wall();
        let (n, dt, damping, iterations) = if near {
            (
                self.wall_substeps,
                self.wall_dt,
                self.wall_box_damping,
                self.cfg.wall_solver_iterations,
            )
        } else {
            (
                self.substeps,
                self.dt,
                self.box_damping,
                self.cfg.solver_iterations,
            )
        };
        self.set_step_length(dt, damping, iterations);
        self.last_substeps = n;
        let at = split * n as f32;
        let mut touched = false;
        for k in 0..n {
            let into = at - k as f32;
            if into <= 0.01 {
                touched |= self.rapier_step(then);
            } else if into >= 0.99 {
                touched |= self.rapier_step(first);
            } else {
                for (cmd, piece) in [(first, into), (then, 1.0 - into)] {
                    let piece_dt = dt * piece;
                    let piece_damping = self.cfg.box_damping(piece_dt).unwrap_or(damping);
                    self.set_step_length(piece_dt, piece_damping, iterations);
                    touched |= self.rapier_step(cmd);
                }
                self.set_step_length(dt, damping, iterations);
            }
        }
        touched
    }

    /// Set the rapier step's length, the box's damping and the solver iterations.
    fn set_step_length(&mut self, dt: f32, damping: f32, iterations: usize) {
        if dt != self.current_dt {
            self.current_dt = dt;
            self.physics.integration_parameters.dt = dt;
            self.physics.integration_parameters.num_solver_iterations = iterations;
            let rb = &mut self.physics.bodies[self.object];
            rb.set_linear_damping(damping);
            rb.set_angular_damping(damping);
        }
    }

    /// One rapier step with the robot's velocity set to the command `(v, ω)`, as in
    /// [`World::step`]; whether the robot touches a wall after it.
    fn rapier_step(&mut self, (v, omega): (f32, f32)) -> bool {
        let rb = &mut self.physics.bodies[self.robot];
        let heading = rb.rotation().angle();
        rb.set_linvel(Vec2::new(heading.cos(), heading.sin()) * v, true);
        rb.set_angvel(omega, true);
        self.physics.step();
        self.robot_touches_wall()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_released_at_reference_speed_stops_within_a_tenth_of_a_metre() {
        let map = Map::square(6.0);
        for substeps in [1, 2, 4] {
            let mut w = World::new(&map, &PhysicsConfig::default(), 0.2, substeps).unwrap();
            w.set_robot_pose(Vec2::new(1.0, 1.0), 0.0);
            let start = Vec2::new(3.0, 3.0);
            w.set_box_state(start, 0.0, Vec2::new(0.3, 0.0), 0.0);
            for _ in 0..50 {
                w.step(0.0, 0.0);
            }
            let (p, _) = w.box_pose();
            let slid = (p - start).length();
            assert!(
                slid > 0.03 && slid <= 0.1,
                "with {substeps} substeps the box slid {slid} m, expected (0.03, 0.1]"
            );
            let (v, _) = w.box_velocity();
            assert!(v.length() < 1e-3, "box still moving at {v:?}");
        }
    }

    #[test]
    fn wall_polyline_has_every_segment_of_the_map() {
        let map = Map::square(6.0);
        assert_eq!(wall_polyline(&map).num_segments(), 4);
    }
}
