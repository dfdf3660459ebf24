//! The soak test (`tsd bench soak`): many random-action steps over the SLE and the given maps,
//! checking at every step that nothing is lost (its figures: ARCHITECTURE.md, `world.rs`).
//!
//! Each map (and a 6 m SLE) gets an equal share of the steps, run on its own env in parallel.
//! Actions are random but *sticky* (an action is repeated with probability 0.75), so that the
//! robot drives long straight pushes into walls and corners rather than dithering in place.
//! Episodes reset (random placement with clearance, from a seed drawn from the soak's seed) on
//! termination or truncation. Every step checks, with the map's own geometry (not the physics):
//!
//! - no NaN or infinity in the observation;
//! - the robot's and the box's centres are in the free space (`Map::is_free`);
//! - the robot's footprint overlaps no wall by more than [`SOAK_TOLERANCE_M`];
//! - the object overlaps no wall by more than [`SOAK_TOLERANCE_M`].
//!
//! How deep a body overlaps the walls, for each shape: a disc (the paper's robot, a cylinder)
//! by its radius less the distance from its centre to the walls; a rectangle (a box, a
//! rectangular robot) by the deepest of its corners beyond a wall and of the map's wall
//! vertices inside it (a wall corner poking into a side, which no corner of the rectangle
//! shows), measured to the rectangle's nearest side.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use tsd_decomp::{Footprint, Map, Shape};

use crate::{EndReason, EnvConfig, PushEnv, Vec2};

/// How far a body may overlap a wall before the soak reports it, m.
pub const SOAK_TOLERANCE_M: f32 = 0.02;
/// At most this many violations are kept with their details (all are counted).
pub const MAX_REPORTED_VIOLATIONS: usize = 10;

/// One broken invariant.
#[derive(Clone, Debug, PartialEq)]
pub struct Violation {
    /// The map's name.
    pub map: String,
    /// The seed of the episode.
    pub episode_seed: u64,
    /// The step within the episode.
    pub step: u32,
    /// What broke.
    pub what: String,
    /// The robot's centre then.
    pub robot_pos: Vec2,
    /// The box's centre then.
    pub box_pos: Vec2,
}

/// Figures of one map.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MapSoak {
    /// The map's name.
    pub map: String,
    /// Steps run.
    pub steps: u64,
    /// Episodes started.
    pub episodes: u64,
    /// Episodes ended by a collision.
    pub collisions: u64,
    /// Episodes ended by a success.
    pub successes: u64,
    /// Episodes truncated.
    pub truncations: u64,
    /// The deepest overlap of the robot's footprint with a wall seen, m.
    pub max_robot_overlap_m: f32,
    /// The deepest the object overlapped a wall, m (a box: a corner beyond a wall or a wall
    /// corner inside it; a cylinder: its rim).
    pub max_box_overlap_m: f32,
    /// Violations counted.
    pub violations: u64,
}

/// The result of [`soak`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SoakReport {
    /// Steps run in total.
    pub steps: u64,
    /// Episodes in total.
    pub episodes: u64,
    /// Violations counted in total.
    pub violation_count: u64,
    /// The first violations (at most [`MAX_REPORTED_VIOLATIONS`]), with details.
    pub violations: Vec<Violation>,
    /// Per map (the SLE first).
    pub maps: Vec<MapSoak>,
}

impl SoakReport {
    /// Whether nothing broke, and every map was stepped (a map given no steps tested nothing).
    pub fn passed(&self) -> bool {
        self.violation_count == 0 && self.maps.iter().all(|m| m.steps > 0)
    }
}

/// Run `steps` random-action steps in total over a 6 m SLE and every map of `maps`, with the
/// default [`EnvConfig`].
pub fn soak(maps: &[Map], steps: u64, seed: u64) -> SoakReport {
    soak_with(maps, steps, seed, &EnvConfig::default())
}

/// [`soak`] with a given environment configuration.
pub fn soak_with(maps: &[Map], steps: u64, seed: u64, cfg: &EnvConfig) -> SoakReport {
    let mut all = vec![Map::square(6.0)];
    all.extend(maps.iter().cloned());
    let share = steps / all.len() as u64;
    let extra = steps % all.len() as u64;
    let results: Vec<(MapSoak, Vec<Violation>)> = all
        .par_iter()
        .enumerate()
        .map(|(i, map)| {
            let n = share + u64::from((i as u64) < extra);
            soak_map(map, n, seed.wrapping_add(i as u64 * 0x1000_0000_0001), cfg)
        })
        .collect();
    let mut report = SoakReport::default();
    for (m, v) in results {
        report.steps += m.steps;
        report.episodes += m.episodes;
        report.violation_count += m.violations;
        for x in v {
            if report.violations.len() < MAX_REPORTED_VIOLATIONS {
                report.violations.push(x);
            }
        }
        report.maps.push(m);
    }
    report
}

fn soak_map(map: &Map, steps: u64, seed: u64, cfg: &EnvConfig) -> (MapSoak, Vec<Violation>) {
    let mut stats = MapSoak {
        map: map.name.clone(),
        ..MapSoak::default()
    };
    let mut found = Vec::new();
    let mut env = match PushEnv::on_map(map.clone(), cfg.clone()) {
        Ok(e) => e,
        Err(e) => {
            record(
                &mut found,
                &mut stats,
                Violation {
                    map: map.name.clone(),
                    episode_seed: seed,
                    step: 0,
                    what: format!("the env could not be built: {e}"),
                    robot_pos: Vec2::ZERO,
                    box_pos: Vec2::ZERO,
                },
            );
            return (stats, found);
        }
    };
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n_actions = env.config().actions.len();
    let robot_disc = match env.config().physics.robot_footprint {
        Footprint::Disc { radius_m } => Some(radius_m),
        Footprint::Rect { .. } => None,
    };
    let robot_r = env.config().physics.robot_footprint.circumradius();
    let object_disc = match env.config().physics.object.shape {
        Shape::Cylinder { diameter_m } => Some(diameter_m * 0.5),
        _ => None,
    };
    let object_r = env.config().physics.object.shape.turn_radius();
    let vertices = wall_vertices(map);
    let mut episode_seed = 0;
    let mut action = 0;
    let mut need_reset = true;
    while stats.steps < steps {
        if need_reset {
            episode_seed = rng.random::<u64>();
            if let Err(e) = env.reset(episode_seed) {
                record(
                    &mut found,
                    &mut stats,
                    Violation {
                        map: map.name.clone(),
                        episode_seed,
                        step: 0,
                        what: format!("reset failed: {e}"),
                        robot_pos: Vec2::ZERO,
                        box_pos: Vec2::ZERO,
                    },
                );
                return (stats, found);
            }
            stats.episodes += 1;
            need_reset = false;
        }
        if rng.random::<f32>() >= 0.75 {
            action = rng.random_range(0..n_actions);
        }
        let result = env.step(action);
        stats.steps += 1;
        let info = env.info();
        let mut problems: Vec<String> = Vec::new();
        match result {
            Err(e) => {
                problems.push(format!("step failed: {e}"));
                need_reset = true;
            }
            Ok(res) => {
                if let Some(i) = env.obs().iter().position(|x| !x.is_finite()) {
                    problems.push(format!("observation[{i}] = {}", env.obs()[i]));
                }
                if res.terminated || res.truncated {
                    need_reset = true;
                    match res.info.end {
                        EndReason::Collision => stats.collisions += 1,
                        EndReason::Success => stats.successes += 1,
                        EndReason::Truncated => stats.truncations += 1,
                        EndReason::None => {}
                    }
                }
            }
        }
        let (rp, bp) = (info.robot_pos, info.box_pos);
        if !map.is_free(rp) {
            problems.push(format!(
                "the robot's centre ({}, {}) left the free space",
                rp.x, rp.y
            ));
        } else {
            let overlap = match robot_disc {
                Some(r) => r - map.distance_to_walls(rp),
                None => rect_overlap(map, &vertices, &env.world().robot_outline(), rp, robot_r),
            };
            stats.max_robot_overlap_m = stats.max_robot_overlap_m.max(overlap);
            if overlap > SOAK_TOLERANCE_M {
                problems.push(format!("the robot overlaps a wall by {overlap:.4} m"));
            }
        }
        if !map.is_free(bp) {
            problems.push(format!(
                "the box's centre ({}, {}) left the free space",
                bp.x, bp.y
            ));
        } else if let Some(r) = object_disc {
            let depth = r - map.distance_to_walls(bp);
            stats.max_box_overlap_m = stats.max_box_overlap_m.max(depth);
            if depth > SOAK_TOLERANCE_M {
                problems.push(format!("the cylinder overlaps a wall by {depth:.4} m"));
            }
        } else {
            let corners = env.world().box_corners();
            for (ci, c) in corners.iter().enumerate() {
                if !map.is_free(*c) {
                    let depth = map.distance_to_walls(*c);
                    stats.max_box_overlap_m = stats.max_box_overlap_m.max(depth);
                    if depth > SOAK_TOLERANCE_M {
                        problems.push(format!("box corner {ci} is {depth:.4} m beyond a wall"));
                    }
                }
            }
            let depth = vertices_inside(&vertices, &corners, bp, object_r);
            stats.max_box_overlap_m = stats.max_box_overlap_m.max(depth);
            if depth > SOAK_TOLERANCE_M {
                problems.push(format!("a wall corner is {depth:.4} m inside the box"));
            }
        }
        for what in problems {
            record(
                &mut found,
                &mut stats,
                Violation {
                    map: map.name.clone(),
                    episode_seed,
                    step: info.steps,
                    what,
                    robot_pos: rp,
                    box_pos: bp,
                },
            );
            need_reset = true;
        }
    }
    (stats, found)
}

/// Every vertex of the map's walls (the boundary's and the obstacles').
fn wall_vertices(map: &Map) -> Vec<Vec2> {
    let mut v: Vec<Vec2> = map.boundary.points().to_vec();
    for o in &map.obstacles {
        v.extend_from_slice(o.points());
    }
    v
}

/// How deep the convex polygon `outline` (counter-clockwise, about `centre`, within `radius` of
/// it) overlaps the walls of `map`: the deepest of its vertices beyond a wall and of the wall
/// `vertices` inside it; 0 or less when it does not.
fn rect_overlap(map: &Map, vertices: &[Vec2], outline: &[Vec2], centre: Vec2, radius: f32) -> f32 {
    let mut depth = vertices_inside(vertices, outline, centre, radius);
    for c in outline {
        if !map.is_free(*c) {
            depth = depth.max(map.distance_to_walls(*c));
        }
    }
    depth
}

/// The deepest of `vertices` inside the convex polygon `outline` (counter-clockwise, within
/// `radius` of `centre`), measured to its nearest side; 0 when none is inside.
fn vertices_inside(vertices: &[Vec2], outline: &[Vec2], centre: Vec2, radius: f32) -> f32 {
    let n = outline.len();
    let mut deepest = 0.0f32;
    for v in vertices {
        if (*v - centre).length_squared() > radius * radius {
            continue;
        }
        // Inside a convex counter-clockwise polygon: left of every side; the depth is the
        // distance to the nearest side.
        let mut inside = f32::INFINITY;
        for i in 0..n {
            let (a, b) = (outline[i], outline[(i + 1) % n]);
            let e = b - a;
            let d = e.perp_dot(*v - a) / e.length();
            inside = inside.min(d);
        }
        deepest = deepest.max(inside);
    }
    deepest
}

fn record(found: &mut Vec<Violation>, stats: &mut MapSoak, v: Violation) {
    stats.violations += 1;
    if found.len() < MAX_REPORTED_VIOLATIONS {
        found.push(v);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The corners of an axis-aligned square of half side `h` about `c`, counter-clockwise.
    fn square(c: Vec2, h: f32) -> [Vec2; 4] {
        [
            c + Vec2::new(h, h),
            c + Vec2::new(-h, h),
            c + Vec2::new(-h, -h),
            c + Vec2::new(h, -h),
        ]
    }

    #[test]
    fn a_wall_corner_inside_a_box_side_is_an_overlap_its_corners_do_not_show() {
        // A 0.1 m leg at (2..2.1, 2..2.1) and a 0.4 m box beside it.
        let map = Map::from_toml_str(
            "name = \"pillar\"\nboundary = [[0.0, 0.0], [6.0, 0.0], [6.0, 6.0], [0.0, 6.0]]\n[[obstacles]]\nname = \"leg\"\npoints = [[2.0, 2.0], [2.1, 2.0], [2.1, 2.1], [2.0, 2.1]]\n",
            "pillar",
        )
        .unwrap();
        let vertices = wall_vertices(&map);
        let centre = Vec2::new(2.0 - 0.2 + 0.03, 1.85);
        let corners = square(centre, 0.2);
        // The box's top-right corner (2.03, 2.05) is 3 cm inside the leg.
        let depth = rect_overlap(&map, &vertices, &corners, centre, 0.2 * 2f32.sqrt());
        assert!(depth > 0.02, "depth {depth}");
        assert!((depth - 0.03).abs() < 1e-4, "depth {depth}");
        // Raised so that its right side spans the leg: its corners are all free, the leg's
        // corners (2, 2) and (2, 2.1) are 3 cm inside its right side.
        let centre = Vec2::new(2.0 - 0.2 + 0.03, 2.15);
        let corners = square(centre, 0.2);
        assert!(corners.iter().all(|c| map.is_free(*c)));
        let depth = rect_overlap(&map, &vertices, &corners, centre, 0.2 * 2f32.sqrt());
        assert!((depth - 0.03).abs() < 1e-4, "depth {depth}");
        // Clear of the pillar: nothing.
        let far = square(Vec2::new(1.0, 1.0), 0.2);
        assert_eq!(
            rect_overlap(&map, &vertices, &far, Vec2::new(1.0, 1.0), 0.3),
            0.0
        );
    }
}
