//! Where an episode starts: the rules that place the box, the robot and the goal on a map and
//! its world, drawn from the episode's random stream.
//!
//! - `Placer::random`: the SLE rules of the paper (box ≥ 0.6 m from walls — more for an object
//!   whose turning radius plus 0.1 m is more —, yaw uniform; robot
//!   0.4–1.0 m from the box in a uniform direction, not overlapping anything, heading uniform;
//!   the robot's centre keeps its footprint's circumradius plus a margin from the walls in
//!   every rule, so it can turn in place where it starts;
//!   goal ≥ 0.5 m from walls and ≥ 1.0 m from the box), by rejection sampling over the map's
//!   free space (for the SLE, exactly the uniform distribution);
//! - `Placer::in_layout`: the building regime's rules on a drawn layout (through the door or
//!   along the lane, near a wall or away from it; see [`crate::building_sle`]);
//! - `Placer::for_transport`: the map evaluation protocol's placement (the box jittered
//!   about the task's start, the robot behind it).
//!
//! [`crate::PushEnv`] owns the map and the world and calls these; what it does with a
//! placement (rebuild the world, start the episode) stays there.

use parry2d::query::ShapeDistance;
use parry2d::shape::Cuboid;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rapier2d::math::Pose;
use tsd_decomp::{Footprint, Map, MapIndex};

use crate::building_sle::{self, Doorway, LayoutKind};
use crate::error::{Result, SimError};
use crate::world::{PhysicsConfig, World};
use crate::Vec2;

/// Reset rule: the box's centre keeps at least this distance from the walls, m.
pub const BOX_WALL_MARGIN_M: f32 = 0.6;
/// Reset rule: the robot's distance from the box's centre, m (uniform in this range).
pub const ROBOT_BOX_DISTANCE_M: (f32, f32) = (0.4, 1.0);
/// Reset rule: the goal keeps at least this distance from the walls, m.
pub const GOAL_WALL_MARGIN_M: f32 = 0.5;
/// Reset rule: the goal keeps at least this distance from the box's centre, m.
pub const GOAL_BOX_DISTANCE_M: f32 = 1.0;
/// Transport placement: the box's start is jittered by up to this much in x and y, m.
pub const TRANSPORT_JITTER_M: f32 = 0.25;
/// Transport placement: the robot's distance behind the box, m.
pub const TRANSPORT_ROBOT_DISTANCE_M: (f32, f32) = (0.4, 0.8);
/// Transport placement: the robot's direction deviates at most this much from "behind", rad.
pub const TRANSPORT_ROBOT_SPREAD_RAD: f32 = std::f32::consts::FRAC_PI_4;

/// The building regime's pushability rule (a start must leave the robot room behind the box
/// to push it toward the goal; [`crate::building_sle`]): the push directions tried, evenly
/// spaced.
pub const PUSH_DIRECTIONS: usize = 24;
/// The building regime's pushability rule: a push direction this close to the goal's, rad.
pub const PUSH_CONE_RAD: f32 = std::f32::consts::FRAC_PI_3;

/// Attempts of a rejection sampler before it gives up with [`SimError::Placement`].
pub(crate) const PLACEMENT_TRIES: usize = 10_000;

/// Draws of the transport placement before it gives up.
const TRANSPORT_TRIES: usize = 1000;

/// A reset's placement: box centre, box yaw, robot centre, robot heading, goal.
pub(crate) type Placement = (Vec2, f32, Vec2, f32, Vec2);

/// Whether a `length × width` rectangle at `pose` keeps at least `by` from `shape` at
/// `shape_pose` (parry's distance between the shapes; an unsupported pair is not clear).
fn rect_clear(
    (length_m, width_m): (f32, f32),
    pose: Pose,
    shape_pose: &Pose,
    shape: &dyn parry2d::shape::Shape,
    by: f32,
) -> bool {
    let rect = Cuboid::new(Vec2::new(length_m * 0.5, width_m * 0.5));
    parry2d::query::distance(&pose, &rect, shape_pose, shape)
        .is_ok_and(|d: ShapeDistance| d.distance >= by)
}

/// [`building_sle::segment_clear`] through the map's index: whether every point of `a → b`,
/// 5 cm apart, is free with clearance `c`.
fn segment_clear(index: &MapIndex, a: Vec2, b: Vec2, c: f32) -> bool {
    let n = ((b - a).length() / 0.05).ceil().max(1.0) as usize;
    (0..=n).all(|k| {
        let p = a.lerp(b, k as f32 / n as f32);
        index.is_free(p) && index.distance_to_walls(p) >= c
    })
}

/// The placement rules on one map and the world built on it.
pub(crate) struct Placer<'a> {
    /// The map (its bounds and name).
    pub map: &'a Map,
    /// The map's free space and wall distances, through indexes (the same answers as the
    /// map's own queries, without going over every obstacle).
    pub index: &'a MapIndex,
    /// The world on `map` (its walls and the box's shape).
    pub world: &'a World,
    /// The robot's footprint, the object and the collision margin.
    pub physics: &'a PhysicsConfig,
}

impl Placer<'_> {
    /// The clutter regime's placement with the box under the table `table`: the box's centre
    /// within 3 cm of the table's centre, turned with it ±0.05 rad; the robot near it; a goal in
    /// sight (see the module documentation). `None` when no draw fits.
    pub(crate) fn under_table(
        &self,
        table: &building_sle::Furniture,
        rng: &mut ChaCha8Rng,
    ) -> Option<Placement> {
        let placer = self;
        let pi = std::f32::consts::PI;
        let (min, max) = placer.map.bounds();
        let margin = placer.robot_margin();
        for _ in 0..40 {
            let b = table.center
                + Vec2::new(
                    rng.random_range(-0.03..=0.03),
                    rng.random_range(-0.03..=0.03),
                );
            let yaw = table.yaw_rad
                + std::f32::consts::FRAC_PI_2 * rng.random_range(0..4u32) as f32
                + rng.random_range(
                    -building_sle::UNDER_TABLE_TURN_RAD..=building_sle::UNDER_TABLE_TURN_RAD,
                );
            if !placer.box_fits(b, yaw) {
                continue;
            }
            let Some((robot, heading)) = placer.draw_robot_near(b, yaw, margin, rng) else {
                continue;
            };
            let heading = heading.unwrap_or_else(|| rng.random_range(-pi..pi));
            let goal = (0..200)
                .map(|_| {
                    Vec2::new(
                        rng.random_range(min.x..max.x),
                        rng.random_range(min.y..max.y),
                    )
                })
                .find(|&g| {
                    placer.index.is_free(g)
                        && placer.index.distance_to_walls(g) >= 0.35
                        && (g - b).length() >= GOAL_BOX_DISTANCE_M
                        && segment_clear(placer.index, b, g, 0.15)
                });
            if let Some(goal) = goal {
                return Some((b, yaw, robot, heading, goal));
            }
        }
        None
    }

    /// How far the robot's centre keeps from the walls at a reset, m: its footprint's
    /// circumradius plus the collision margin and 2 cm, for a disc and a rectangle alike, so
    /// that the robot can turn in place where it starts (a rectangle placed by its footprint at
    /// its heading alone could start facing a wall it can neither drive into nor turn beside:
    /// there is no reverse action).
    pub(crate) fn robot_margin(&self) -> f32 {
        self.physics.robot_footprint.circumradius() + self.physics.collision_margin_m + 0.02
    }

    /// How far the box's centre keeps from the walls at an SLE reset, m: the paper's
    /// [`BOX_WALL_MARGIN_M`], or the object's comfortable clearance (its turning radius plus
    /// 0.1 m) when that is more (a large object must be able to turn where it starts).
    fn box_wall_margin(&self) -> f32 {
        BOX_WALL_MARGIN_M.max(self.physics.object.comfort_clearance_m())
    }

    /// Whether the robot's footprint draws its heading with its position (a rectangle, whose
    /// fit depends on it) rather than after (a disc, the paper's order of draws).
    fn heading_first(&self) -> bool {
        matches!(self.physics.robot_footprint, Footprint::Rect { .. })
    }

    /// The SLE rules over the whole map (see the module's documentation).
    pub(crate) fn random(&self, rng: &mut ChaCha8Rng) -> Result<Placement> {
        let (min, max) = self.map.bounds();
        let pi = std::f32::consts::PI;
        let robot_margin = self.robot_margin();
        let box_margin = self.box_wall_margin();
        for _ in 0..PLACEMENT_TRIES {
            let b = Vec2::new(
                rng.random_range(min.x..max.x),
                rng.random_range(min.y..max.y),
            );
            if !self.index.is_free(b) || self.index.distance_to_walls(b) < box_margin {
                continue;
            }
            let box_yaw = rng.random_range(-pi..pi);
            let Some((robot, heading)) = self.draw_robot_near(b, box_yaw, robot_margin, rng) else {
                continue;
            };
            let heading = heading.unwrap_or_else(|| rng.random_range(-pi..pi));
            let mut goal = None;
            for _ in 0..200 {
                let g = Vec2::new(
                    rng.random_range(min.x..max.x),
                    rng.random_range(min.y..max.y),
                );
                if self.index.is_free(g)
                    && self.index.distance_to_walls(g) >= GOAL_WALL_MARGIN_M
                    && (g - b).length() >= GOAL_BOX_DISTANCE_M
                {
                    goal = Some(g);
                    break;
                }
            }
            let Some(goal) = goal else { continue };
            return Ok((b, box_yaw, robot, heading, goal));
        }
        Err(SimError::Placement {
            what: "box".into(),
            problem: format!(
                "no free spot with {BOX_WALL_MARGIN_M} m clearance (and room for the robot and goal) found in map {:?} after {PLACEMENT_TRIES} tries",
                self.map.name
            ),
        })
    }

    /// The building regime's rules on a layout of `kind` other than `Empty` (whose map and
    /// world these are) with its `doorway`; `None` when no placement was found.
    pub(crate) fn in_layout(
        &self,
        kind: LayoutKind,
        doorway: Option<Doorway>,
        rng: &mut ChaCha8Rng,
    ) -> Option<Placement> {
        let pi = std::f32::consts::PI;
        let robot_margin = self.robot_margin();
        let (min, max) = self.map.bounds();
        let through_door = doorway.filter(|_| rng.random_bool(0.5));
        let near_wall = rng.random_bool(0.5);
        // A corridor 1 m wide leaves the box's centre at most 0.5 m from its walls.
        let far = match kind {
            LayoutKind::Corridor | LayoutKind::Turn => 0.45,
            _ => BOX_WALL_MARGIN_M,
        };
        for _ in 0..PLACEMENT_TRIES / 5 {
            let (b, goal) = if let Some(d) = through_door {
                let n = Vec2::new(-d.axis.y, d.axis.x);
                // A door: the box and the goal up to 0.3 m off its axis, the goal up to 2 m
                // past it. A lane: the box on its axis (0.15 m), the goal inside the lane or
                // up to 1.5 m past its end, as far off the axis as the lane leaves room for.
                let (box_off, goal_off, goal_far) = if kind == LayoutKind::Lane {
                    let off = (0.5 * d.width_m - 0.3).clamp(0.01, 0.3);
                    (0.15, off, d.length_m + 1.5)
                } else {
                    (0.3, 0.3, 2.0)
                };
                let b = d.center - d.axis * rng.random_range(0.6..2.0f32)
                    + n * rng.random_range(-box_off..box_off);
                let g = d.center
                    + d.axis * rng.random_range(0.5..goal_far)
                    + n * rng.random_range(-goal_off..goal_off);
                (b, Some(g))
            } else {
                let b = Vec2::new(
                    rng.random_range(min.x..max.x),
                    rng.random_range(min.y..max.y),
                );
                (b, None)
            };
            if !self.index.is_free(b) {
                continue;
            }
            let wall_d = self.index.distance_to_walls(b);
            let ok_margin = if through_door.is_some() {
                wall_d >= 0.3
            } else if near_wall {
                (0.3..far).contains(&wall_d)
            } else {
                wall_d >= far
            };
            let box_yaw = rng.random_range(-pi..pi);
            if !ok_margin || !self.box_fits(b, box_yaw) {
                continue;
            }
            let Some((robot, heading)) = self.draw_robot_near(b, box_yaw, robot_margin, rng) else {
                continue;
            };
            let heading = heading.unwrap_or_else(|| rng.random_range(-pi..pi));
            let goal_ok = |g: Vec2| {
                self.index.is_free(g)
                    && self.index.distance_to_walls(g) >= 0.35
                    && (g - b).length() >= GOAL_BOX_DISTANCE_M
                    && segment_clear(self.index, b, g, 0.25)
            };
            let goal = match goal {
                Some(g) => goal_ok(g).then_some(g),
                None => (0..200)
                    .map(|_| {
                        Vec2::new(
                            rng.random_range(min.x..max.x),
                            rng.random_range(min.y..max.y),
                        )
                    })
                    .find(|g| goal_ok(*g)),
            };
            let Some(goal) = goal else { continue };
            if !self.pushable_toward(b, goal) {
                continue;
            }
            return Some((b, box_yaw, robot, heading, goal));
        }
        None
    }

    /// Whether the robot has room to push the object at `b` toward `goal` at the start: for
    /// one of [`PUSH_DIRECTIONS`] directions within [`PUSH_CONE_RAD`] of the goal's, the
    /// robot's centre, its half length behind the object's narrowest half width, is free,
    /// keeps half the robot's width plus the collision margin from the walls, and sees the
    /// object's centre across no wall. Without it the building regime drew boxes pressed into
    /// a corridor's dead end or a corner with the goal on the robot's side: such a box can
    /// only be pushed deeper in, and no policy solves the episode (docs/results.md, "part
    /// 9"). The rule only rejects: a placement it lets through is drawn as before it.
    pub(crate) fn pushable_toward(&self, b: Vec2, goal: Vec2) -> bool {
        let to_goal = goal - b;
        let len = to_goal.length();
        if len <= f32::EPSILON {
            return true;
        }
        let u = to_goal / len;
        let (rx, ry) = self.physics.robot_footprint.half_extents();
        let back = self.physics.object.shape.half_width() + rx;
        let keep = ry + self.physics.collision_margin_m;
        let cos_cone = PUSH_CONE_RAD.cos();
        (0..PUSH_DIRECTIONS).any(|k| {
            let a = std::f32::consts::TAU * k as f32 / PUSH_DIRECTIONS as f32;
            let d = Vec2::new(a.cos(), a.sin());
            if d.dot(u) < cos_cone {
                return false;
            }
            let p = b - d * back;
            self.index.is_free(p)
                && self.index.distance_to_walls(p) >= keep
                && segment_clear(self.index, b, p, 0.0)
        })
    }

    /// The map evaluation protocol's placement (the paper's evaluation, Sec. V): the box at
    /// `box_start` jittered by ±0.25 m in x and y, yaw uniform; the robot 0.4–0.8 m behind the
    /// box (opposite the direction to `first_subgoal`, ±45°), heading uniform; the goal at
    /// `first_subgoal`. The robot keeps room to turn in place ([`Placer::robot_fits`]); where
    /// no draw leaves a rectangular robot that room (a large box near a corridor's end wall,
    /// the robot between them), a second round of draws asks only that its rectangle at its
    /// heading keep the collision margin and 2 cm from the walls. `None` when every draw
    /// overlaps a wall or the box.
    pub(crate) fn for_transport(
        &self,
        box_start: Vec2,
        first_subgoal: Vec2,
        rng: &mut ChaCha8Rng,
    ) -> Option<Placement> {
        self.draw_for_transport(box_start, first_subgoal, rng, true)
            .or_else(|| {
                self.heading_first()
                    .then(|| self.draw_for_transport(box_start, first_subgoal, rng, false))
                    .flatten()
            })
    }

    /// One round of [`Placer::for_transport`]'s draws; `turn`: the robot must have room to turn
    /// in place, else (a rectangle) only its rectangle at its heading must clear the walls.
    fn draw_for_transport(
        &self,
        box_start: Vec2,
        first_subgoal: Vec2,
        rng: &mut ChaCha8Rng,
        turn: bool,
    ) -> Option<Placement> {
        let pi = std::f32::consts::PI;
        let j = TRANSPORT_JITTER_M;
        let margin = self.robot_margin();
        for _ in 0..TRANSPORT_TRIES {
            let b = box_start + Vec2::new(rng.random_range(-j..=j), rng.random_range(-j..=j));
            let yaw = rng.random_range(-pi..pi);
            let to_goal = first_subgoal - b;
            let behind = if to_goal.length() > 1e-6 {
                -to_goal.normalize()
            } else {
                let a = rng.random_range(-pi..pi);
                Vec2::new(a.cos(), a.sin())
            };
            let spread = rng.random_range(-TRANSPORT_ROBOT_SPREAD_RAD..=TRANSPORT_ROBOT_SPREAD_RAD);
            let d = rng.random_range(TRANSPORT_ROBOT_DISTANCE_M.0..=TRANSPORT_ROBOT_DISTANCE_M.1);
            let robot = b + Vec2::from_angle(spread).rotate(behind) * d;
            let heading = rng.random_range(-pi..pi);
            let fits = if turn {
                self.robot_fits(robot, heading, b, yaw, margin)
            } else {
                self.rect_fits_at_heading(robot, heading, b, yaw)
            };
            if self.box_fits(b, yaw) && fits {
                return Some((b, yaw, robot, heading, first_subgoal));
            }
        }
        None
    }

    /// The reset rule's robot: 0.4–1.0 m from the box at `b` in a uniform direction, clear of
    /// the walls by `margin` and of the box (at most 50 draws). A rectangular robot draws its
    /// heading (uniform) with each position and returns it; a disc robot returns `None` and its
    /// heading is drawn afterwards, as the paper's resets always did.
    pub(crate) fn draw_robot_near(
        &self,
        b: Vec2,
        box_yaw: f32,
        margin: f32,
        rng: &mut ChaCha8Rng,
    ) -> Option<(Vec2, Option<f32>)> {
        let pi = std::f32::consts::PI;
        let heading_first = self.heading_first();
        (0..50).find_map(|_| {
            let a = rng.random_range(-pi..pi);
            let d = rng.random_range(ROBOT_BOX_DISTANCE_M.0..ROBOT_BOX_DISTANCE_M.1);
            let p = b + Vec2::new(a.cos(), a.sin()) * d;
            let heading = heading_first.then(|| rng.random_range(-pi..pi));
            self.robot_fits(p, heading.unwrap_or(0.0), b, box_yaw, margin)
                .then_some((p, heading))
        })
    }

    /// Whether a robot at `p` with `heading` is in the free space, `margin` from the walls and
    /// clear of the box at `box_pos`, `box_yaw` by 1 cm.
    ///
    /// Its centre `margin` ([`Placer::robot_margin`]: the circumradius plus the collision margin
    /// and 2 cm) from the walls, so that it can turn in place. A disc: the object's shape 1 cm
    /// beyond its radius from its centre (the heading plays no part). A rectangle: its
    /// rectangle at `heading` 1 cm from the object's shape (parry's distance between the
    /// shapes), so that it can start close behind the box.
    pub(crate) fn robot_fits(
        &self,
        p: Vec2,
        heading: f32,
        box_pos: Vec2,
        box_yaw: f32,
        margin: f32,
    ) -> bool {
        let box_iso = Pose::new(box_pos, box_yaw);
        let object = self.world.object_shape();
        match self.physics.robot_footprint {
            Footprint::Disc { radius_m } => {
                if !self.index.is_free(p) || self.index.distance_to_walls(p) < margin {
                    return false;
                }
                let gap = object.distance_to_point(&box_iso, p, true);
                gap >= radius_m + 0.01
            }
            Footprint::Rect { length_m, width_m } => {
                self.index.is_free(p)
                    && self.index.distance_to_walls(p) >= margin
                    && rect_clear(
                        (length_m, width_m),
                        Pose::new(p, heading),
                        &box_iso,
                        object.as_parry(),
                        0.01,
                    )
            }
        }
    }

    /// Whether a rectangular robot at `p` with `heading` keeps the collision margin and 2 cm
    /// from the walls and 1 cm from the box (its rectangle, not its circumcircle: it may have
    /// no room to turn there); false for a disc.
    fn rect_fits_at_heading(&self, p: Vec2, heading: f32, box_pos: Vec2, box_yaw: f32) -> bool {
        let Footprint::Rect { length_m, width_m } = self.physics.robot_footprint else {
            return false;
        };
        let (size, pose) = ((length_m, width_m), Pose::new(p, heading));
        let wall_margin = self.physics.collision_margin_m + 0.02;
        self.index.is_free(p)
            && rect_clear(size, pose, &Pose::IDENTITY, self.world.walls(), wall_margin)
            && rect_clear(
                size,
                pose,
                &Pose::new(box_pos, box_yaw),
                self.world.object_shape().as_parry(),
                0.01,
            )
    }

    /// What a robot at `p` with `heading` overlaps, if anything: `Some("wall")` (outside the
    /// free space or into a wall), `Some("box")` (the object at `box_pos`, `box_yaw`), `None`.
    /// A caller's explicit placement ([`crate::PushEnv::set_state`]) is refused on it: no
    /// margin, only real overlaps (a disc's centre closer to a wall or to the object than its
    /// radius; a rectangle at its heading meeting a wall or the object).
    pub(crate) fn robot_overlap(
        &self,
        p: Vec2,
        heading: f32,
        box_pos: Vec2,
        box_yaw: f32,
    ) -> Option<&'static str> {
        let box_iso = Pose::new(box_pos, box_yaw);
        let object = self.world.object_shape();
        match self.physics.robot_footprint {
            Footprint::Disc { radius_m } => {
                if !self.index.is_free(p) || self.index.distance_to_walls(p) < radius_m {
                    Some("wall")
                } else if object.distance_to_point(&box_iso, p, true) < radius_m {
                    Some("box")
                } else {
                    None
                }
            }
            Footprint::Rect { length_m, width_m } => {
                let rect = Cuboid::new(Vec2::new(length_m * 0.5, width_m * 0.5));
                let pose = Pose::new(p, heading);
                let touches = |pos2: &Pose, g2: &dyn parry2d::shape::Shape| {
                    parry2d::query::intersection_test(&pose, &rect, pos2, g2)
                        .map_or(true, |i| i.intersecting)
                };
                if !self.index.is_free(p) || touches(&Pose::IDENTITY, self.world.walls()) {
                    Some("wall")
                } else if touches(&box_iso, object.as_parry()) {
                    Some("box")
                } else {
                    None
                }
            }
        }
    }

    /// Whether a box at `p` with `yaw` lies in the free space: its centre free and its shape
    /// (a box's rectangle, a cylinder's circle) at least 5 mm from every wall.
    pub(crate) fn box_fits(&self, p: Vec2, yaw: f32) -> bool {
        if !self.index.is_free(p) {
            return false;
        }
        let iso = Pose::new(p, yaw);
        let walls = self.world.walls();
        parry2d::query::distance(
            &iso,
            self.world.object_shape().as_parry(),
            &Pose::IDENTITY,
            walls,
        )
        .is_ok_and(|d| d.distance > 0.005)
    }
}
