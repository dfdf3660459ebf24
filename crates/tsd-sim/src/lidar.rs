//! A 360° 2D lidar (TurtleBot3 LDS-01-like) cast with parry against the walls and the object.
//!
//! Beam `i` of `n` leaves the robot's centre at angle `heading + 2π i / n` (beam 0 looks straight
//! ahead, the beams turn counter-clockwise). A beam reports the distance to the first wall or
//! object surface it meets — the object's real shape ([`crate::ObjectShape`]: a box's
//! rectangle, a cylinder's circle); only beams whose line passes within the object's bounding
//! circle are cast against it. The robot itself is not seen. Readings are clamped to
//! `[min_range_m, max_range_m]`: a beam with no hit within range reports the maximum range, a hit
//! closer than the minimum range (only possible when touching) reports the minimum. Optional
//! Gaussian noise (seeded, default off) is added before clamping.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use rapier2d::prelude::{PointQuery, Ray};

use crate::world::{check_non_negative, check_positive};
use crate::{Result, SimError, Vec2, World};

/// The lidar: beam directions, range limits and the noise generator.
#[derive(Clone, Debug)]
pub struct Lidar {
    dirs: Vec<Vec2>,
    min_range_m: f32,
    max_range_m: f32,
    noise: Option<Normal<f32>>,
    rng: ChaCha8Rng,
}

impl Lidar {
    /// A lidar of `n_rays` beams with the given range limits and noise standard deviation (m).
    pub fn new(
        n_rays: usize,
        min_range_m: f32,
        max_range_m: f32,
        noise_std_m: f32,
    ) -> Result<Lidar> {
        if n_rays == 0 || n_rays > 4096 {
            return Err(SimError::BadConfig {
                name: "n_rays".into(),
                value: n_rays.to_string(),
                problem: "must be in 1..=4096".into(),
            });
        }
        check_non_negative("lidar_min_range_m", min_range_m)?;
        check_positive("lidar_range_m", max_range_m)?;
        check_non_negative("lidar_noise_std_m", noise_std_m)?;
        if min_range_m >= max_range_m {
            return Err(SimError::BadConfig {
                name: "lidar_min_range_m".into(),
                value: min_range_m.to_string(),
                problem: format!("must be below lidar_range_m = {max_range_m}"),
            });
        }
        let dirs = (0..n_rays)
            .map(|i| {
                let a = std::f32::consts::TAU * i as f32 / n_rays as f32;
                Vec2::new(a.cos(), a.sin())
            })
            .collect();
        let noise = if noise_std_m > 0.0 {
            Some(
                Normal::new(0.0, noise_std_m).map_err(|e| SimError::BadConfig {
                    name: "lidar_noise_std_m".into(),
                    value: noise_std_m.to_string(),
                    problem: e.to_string(),
                })?,
            )
        } else {
            None
        };
        Ok(Lidar {
            dirs,
            min_range_m,
            max_range_m,
            noise,
            rng: ChaCha8Rng::seed_from_u64(0),
        })
    }

    /// Number of beams.
    pub fn n_rays(&self) -> usize {
        self.dirs.len()
    }

    /// Maximum range, m.
    pub fn max_range_m(&self) -> f32 {
        self.max_range_m
    }

    /// Minimum range, m.
    pub fn min_range_m(&self) -> f32 {
        self.min_range_m
    }

    /// Restart the noise generator from `seed`.
    pub fn reseed(&mut self, seed: u64) {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
    }

    /// Scan `world` from the robot's pose; write `n_rays` ranges (m) into `out`.
    pub fn scan(&mut self, world: &World, out: &mut [f32]) {
        let (origin, heading) = world.robot_pose();
        self.scan_from(world, origin, heading, out);
    }

    /// Scan `world` from an arbitrary pose (the robot's body is never seen).
    pub fn scan_from(&mut self, world: &World, origin: Vec2, heading_rad: f32, out: &mut [f32]) {
        debug_assert_eq!(out.len(), self.dirs.len(), "lidar buffer length");
        let rot = Vec2::new(heading_rad.cos(), heading_rad.sin());
        let shape = world.object_shape();
        let box_iso = world.box_iso();
        // The object's bounding circle (a box's half diagonal, a cylinder's radius).
        let half_diag = shape.turn_radius();
        let to_box = box_iso.translation - origin;
        // Whole-box rejection: the box is beyond the range.
        let box_in_range = to_box.length() - half_diag < self.max_range_m;
        // The ray in the box's frame: origin and directions rotated once.
        let local_origin = box_iso.inverse_transform_point(origin);
        let max = self.max_range_m;
        // The walls first (the polyline's readings, cheap among many small obstacles).
        world
            .wall_rays()
            .cast(origin, rot, &self.dirs, max, &mut out[..self.dirs.len()]);
        for (dir_rel, o) in self.dirs.iter().zip(out.iter_mut()) {
            let dir = rot.rotate(*dir_rel);
            let mut d = *o;
            // Cheap test: the beam's line passes within the box's circumscribed circle, ahead.
            if box_in_range
                && to_box.perp_dot(dir).abs() <= half_diag
                && to_box.dot(dir) > -half_diag
            {
                let local = Ray::new(local_origin, box_iso.rotation.inverse_transform_vector(dir));
                if let Some(t) = shape.cast_local_ray(&local, d, true) {
                    d = d.min(t);
                }
            }
            if let Some(noise) = &self.noise {
                d += noise.sample(&mut self.rng);
            }
            *o = d.clamp(self.min_range_m, max);
        }
    }
}

/// Whether `p` is within `margin` of the walls of `world` (used by placement checks).
pub fn near_walls(world: &World, p: Vec2, margin: f32) -> bool {
    world.walls().distance_to_local_point(p, false) <= margin
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::PhysicsConfig;
    use tsd_decomp::Map;

    #[test]
    fn beams_start_at_the_heading_and_turn_counter_clockwise() {
        let map = Map::square(6.0);
        let mut w = World::new(&map, &PhysicsConfig::default(), 0.2, 1).unwrap();
        w.set_box_pose(Vec2::new(5.0, 5.0), 0.0);
        let mut lidar = Lidar::new(4, 0.12, 3.5, 0.0).unwrap();
        let mut out = [0.0; 4];
        // At (1, 2) heading +x: ahead 3.5 (clamped, wall at 5 m), left (+y) 3.5 (4 m), behind 1, right 2.
        lidar.scan_from(&w, Vec2::new(1.0, 2.0), 0.0, &mut out);
        let want = [3.5, 3.5, 1.0, 2.0];
        for (i, (a, b)) in out.iter().zip(want).enumerate() {
            assert!((a - b).abs() < 1e-4, "beam {i}: got {a}, want {b}");
        }
    }
}
