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
//!
//! **Sectors** ([`Lidar::binned`], `EnvConfig::lidar_sector_samples`): with `k > 1` samples per
//! beam, beam `i` casts `k` rays spread evenly over its sector `[θ_i − π/n, θ_i + π/n)` and
//! reads the minimum, as the ROS nodes bin a real scan (LDS-01's 360 samples into 24 beams is
//! `k = 15`: the rays at θ_i − 7°, …, θ_i + 7°). A thin obstacle between two beams' centres
//! (a 3–8 cm table leg is narrower than the 0.26 m between two of 24 beams at 1 m) is then seen
//! by the beam whose sector holds it; with one ray per beam (`k = 1`, the default and the
//! paper's) it is not.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use rapier2d::prelude::{PointQuery, Ray};

use crate::world::{check_non_negative, check_positive};
use crate::{Result, SimError, Vec2, World};

/// The lidar: beam directions, range limits and the noise generator.
#[derive(Clone, Debug)]
pub struct Lidar {
    /// The rays, `samples` per beam, beam by beam.
    dirs: Vec<Vec2>,
    /// Rays per beam (1: the beam's centre only).
    samples: usize,
    /// The first ray's angle from the heading, rad (0 when `samples` is 1).
    first_ray_rad: f32,
    /// The rays' readings before the per-beam minimum (`samples > 1` only).
    scratch: Vec<f32>,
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
        Lidar::binned(n_rays, 1, min_range_m, max_range_m, noise_std_m)
    }

    /// A lidar of `n_rays` beams, each the minimum of `samples` rays over its sector (see the
    /// module's documentation); `samples = 1` is [`Lidar::new`].
    pub fn binned(
        n_rays: usize,
        samples: usize,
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
        if samples == 0 || samples > MAX_SECTOR_SAMPLES || n_rays * samples > 8192 {
            return Err(SimError::BadConfig {
                name: "lidar_sector_samples".into(),
                value: samples.to_string(),
                problem: format!(
                    "must be in 1..={MAX_SECTOR_SAMPLES}, with at most 8192 rays in all ({n_rays} beams)"
                ),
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
        // The rays evenly spaced from angle 0 (as `WallRays::cast` wants them); the scan turns
        // them by `first_ray_rad` so that ray `j` of beam `i` lies at
        // `2π/n · (i + (j + ½)/k − ½)`, evenly over the beam's sector (its centre when k = 1).
        let rays = n_rays * samples;
        let dirs = (0..rays)
            .map(|r| {
                let a = std::f32::consts::TAU * r as f32 / rays as f32;
                Vec2::new(a.cos(), a.sin())
            })
            .collect();
        let width = std::f32::consts::TAU / n_rays as f32;
        let first_ray_rad = width * (0.5 / samples as f32 - 0.5);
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
            samples,
            first_ray_rad,
            scratch: if samples > 1 {
                vec![0.0; n_rays * samples]
            } else {
                Vec::new()
            },
            min_range_m,
            max_range_m,
            noise,
            rng: ChaCha8Rng::seed_from_u64(0),
        })
    }

    /// Number of beams.
    pub fn n_rays(&self) -> usize {
        self.dirs.len() / self.samples
    }

    /// Rays per beam (1: the beam's centre only).
    pub fn sector_samples(&self) -> usize {
        self.samples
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
        debug_assert_eq!(out.len(), self.n_rays(), "lidar buffer length");
        let (dirs, max) = (&self.dirs, self.max_range_m);
        if self.samples == 1 {
            cast_rays(world, origin, heading_rad, dirs, max, out);
        } else {
            let first = heading_rad + self.first_ray_rad;
            cast_rays(world, origin, first, dirs, max, &mut self.scratch);
            for (o, sector) in out.iter_mut().zip(self.scratch.chunks_exact(self.samples)) {
                *o = sector.iter().copied().fold(f32::INFINITY, f32::min);
            }
        }
        for o in out.iter_mut() {
            let mut d = *o;
            if let Some(noise) = &self.noise {
                d += noise.sample(&mut self.rng);
            }
            *o = d.clamp(self.min_range_m, self.max_range_m);
        }
    }
}

/// The most rays per beam a lidar casts.
pub const MAX_SECTOR_SAMPLES: usize = 64;

/// The distance along each ray of `dirs` (relative to `heading_rad`) from `origin` to the first
/// wall or the object, at most `max` (not clamped below, no noise), into `out`.
fn cast_rays(
    world: &World,
    origin: Vec2,
    heading_rad: f32,
    dirs: &[Vec2],
    max: f32,
    out: &mut [f32],
) {
    let rot = Vec2::new(heading_rad.cos(), heading_rad.sin());
    let shape = world.object_shape();
    let box_iso = world.box_iso();
    // The object's bounding circle (a box's half diagonal, a cylinder's radius).
    let half_diag = shape.turn_radius();
    let to_box = box_iso.translation - origin;
    // Whole-box rejection: the box is beyond the range.
    let box_in_range = to_box.length() - half_diag < max;
    // The ray in the box's frame: origin and directions rotated once.
    let local_origin = box_iso.inverse_transform_point(origin);
    // The walls first (the polyline's readings, cheap among many small obstacles).
    world.wall_rays().cast(origin, rot, dirs, max, out);
    if !box_in_range {
        return;
    }
    for (dir_rel, o) in dirs.iter().zip(out.iter_mut()) {
        let dir = rot.rotate(*dir_rel);
        // Cheap test: the ray's line passes within the box's circumscribed circle, ahead.
        if to_box.perp_dot(dir).abs() <= half_diag && to_box.dot(dir) > -half_diag {
            let local = Ray::new(local_origin, box_iso.rotation.inverse_transform_vector(dir));
            if let Some(t) = shape.cast_local_ray(&local, *o, true) {
                *o = o.min(t);
            }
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
    fn a_binned_beam_reads_the_nearest_return_in_its_sector() {
        // A thin post 1 m away at 5° left of the heading: between beams 0 and 1 of 24 (15°
        // apart), inside beam 0's sector [-7.5°, 7.5°).
        let mut map = Map::square(6.0);
        let a = 5f32.to_radians();
        let c = Vec2::new(1.0 + a.cos(), 3.0 + a.sin());
        let h = 0.02;
        map.obstacles.push(tsd_decomp::Polygon::rect(
            c - Vec2::splat(h),
            c + Vec2::splat(h),
        ));
        let mut w = World::new(&map, &PhysicsConfig::default(), 0.2, 1).unwrap();
        w.set_box_pose(Vec2::new(5.0, 5.0), 0.0);
        let origin = Vec2::new(1.0, 3.0);
        let mut rays = Lidar::new(24, 0.12, 3.5, 0.0).unwrap();
        let mut binned = Lidar::binned(24, 15, 0.12, 3.5, 0.0).unwrap();
        assert_eq!((binned.n_rays(), binned.sector_samples()), (24, 15));
        let (mut one, mut min) = ([0.0; 24], [0.0; 24]);
        rays.scan_from(&w, origin, 0.0, &mut one);
        binned.scan_from(&w, origin, 0.0, &mut min);
        // The centre ray misses the post (it sees the wall 4 m ahead, clamped); the sector's
        // 5° ray hits its near face.
        assert_eq!(one[0], 3.5);
        assert!(
            (min[0] - (1.0 - h / a.cos())).abs() < 0.01,
            "beam 0: {}",
            min[0]
        );
        // The other beams: no post in their sectors; a sector's minimum is never above its
        // centre ray's reading.
        for i in 1..24 {
            assert!(min[i] <= one[i] + 1e-5, "beam {i}: {} > {}", min[i], one[i]);
        }
        // Turned by 180°, the post is behind: beam 12's sector holds it.
        binned.scan_from(&w, origin, std::f32::consts::PI, &mut min);
        assert!(min[12] < 1.0, "beam 12: {}", min[12]);
        assert!(Lidar::binned(24, 0, 0.12, 3.5, 0.0).is_err());
        assert!(Lidar::binned(24, 65, 0.12, 3.5, 0.0).is_err());
    }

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
