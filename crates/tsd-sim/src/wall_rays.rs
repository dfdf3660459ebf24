//! The lidar's casts against the walls, cheap on floors of many small obstacles (table and
//! chair legs).
//!
//! The walls of a map are one polyline with its own tree (`World::walls`); a beam
//! cast through a floor of hundreds of legs visits many of the tree's nodes. Here the walls
//! are split in two: the boundary and the large obstacles stay in a polyline with a tree,
//! and each *small* obstacle (at most [`SMALL_MAX_SEGMENTS`] edges, within
//! [`SMALL_MAX_RADIUS_M`] of its centroid) is kept on its own with its bounding circle. A scan
//! casts every beam against the polyline, then, for each small obstacle within range, only
//! the beams whose line passes through its circle against its edges.
//!
//! The readings are exactly the single polyline's: each edge's time of impact is computed by
//! the same segment cast, and a beam's reading is the least of them (the circle test only
//! skips edges a beam cannot reach, with a margin for rounding).

use rapier2d::prelude::{Polyline, PolylineFlags, Ray, RayCast, Segment};
use tsd_decomp::Map;

use crate::Vec2;

/// The most edges an obstacle kept apart as small may have.
pub const SMALL_MAX_SEGMENTS: usize = 32;
/// The largest bounding-circle radius of an obstacle kept apart as small, m.
pub const SMALL_MAX_RADIUS_M: f32 = 0.5;

/// A small obstacle: its bounding circle and its edges.
#[derive(Clone, Debug)]
struct Small {
    centre: Vec2,
    radius: f32,
    edges: Vec<Segment>,
}

/// The walls of a map as the lidar casts them (see the module documentation).
#[derive(Clone, Debug)]
pub struct WallRays {
    big: Polyline,
    small: Vec<Small>,
}

fn closed_loop(points: &[Vec2], vertices: &mut Vec<Vec2>, indices: &mut Vec<[u32; 2]>) {
    let start = vertices.len() as u32;
    vertices.extend_from_slice(points);
    let n = points.len() as u32;
    for i in 0..n {
        indices.push([start + i, start + (i + 1) % n]);
    }
}

impl WallRays {
    /// The walls of `map` (a valid map).
    pub fn new(map: &Map) -> WallRays {
        // Wound as `world::wall_polyline` winds them (the boundary reversed), so that
        // every edge is the same segment, end for end.
        let (mut vertices, mut indices) = (Vec::new(), Vec::new());
        let boundary: Vec<Vec2> = map.boundary.points().iter().rev().copied().collect();
        closed_loop(&boundary, &mut vertices, &mut indices);
        let mut small = Vec::new();
        for o in &map.obstacles {
            let pts = o.points();
            let centre = pts.iter().copied().sum::<Vec2>() / pts.len().max(1) as f32;
            let radius = pts
                .iter()
                .map(|p| (*p - centre).length())
                .fold(0.0, f32::max);
            if pts.len() <= SMALL_MAX_SEGMENTS && radius <= SMALL_MAX_RADIUS_M {
                let n = pts.len();
                let edges = (0..n)
                    .map(|i| Segment::new(pts[i], pts[(i + 1) % n]))
                    .collect();
                small.push(Small {
                    centre,
                    // Rounding of the circle test.
                    radius: radius + 1e-4,
                    edges,
                });
            } else {
                closed_loop(pts, &mut vertices, &mut indices);
            }
        }
        WallRays {
            big: Polyline::with_flags(vertices, Some(indices), PolylineFlags::ORIENTED),
            small,
        }
    }

    /// How many obstacles are kept apart as small.
    pub fn small_obstacles(&self) -> usize {
        self.small.len()
    }

    /// The distance along each beam from `origin` to the first wall, at most `max_m`: beam
    /// `i` points along `rot.rotate(dirs[i])`, where `dirs[i]` is at the angle `2π i / n` of
    /// `n = dirs.len()` beams (as `Lidar` builds them); written into `out` (as long
    /// as `dirs`).
    pub fn cast(&self, origin: Vec2, rot: Vec2, dirs: &[Vec2], max_m: f32, out: &mut [f32]) {
        let world_dirs: Vec<Vec2> = dirs.iter().map(|d| rot.rotate(*d)).collect();
        for (dir, o) in world_dirs.iter().zip(out.iter_mut()) {
            let ray = Ray::new(origin, *dir);
            *o = self.big.cast_local_ray(&ray, max_m, true).unwrap_or(max_m);
        }
        let n = world_dirs.len();
        if n == 0 {
            return;
        }
        let step = std::f32::consts::TAU / n as f32;
        // Into the frame of beam 0.
        let to_local = Vec2::new(rot.x, -rot.y);
        for s in &self.small {
            let c = s.centre - origin;
            let reach = max_m + s.radius + 1e-3;
            if c.length_squared() > reach * reach {
                continue;
            }
            let d = c.length();
            // The beams whose angle may fall within the circle's angular half-width (a beam
            // of margin for rounding); every beam when the origin is inside the circle.
            let (first, count) = if d <= s.radius || n <= 8 {
                (0, n)
            } else {
                let local = to_local.rotate(c);
                let centre = local.y.atan2(local.x) / step;
                let half = (s.radius / d).min(1.0).asin() / step + 1.0;
                let lo = (centre - half).floor() as i64;
                let hi = (centre + half).ceil() as i64;
                (
                    lo.rem_euclid(n as i64) as usize,
                    ((hi - lo + 1) as usize).min(n),
                )
            };
            for k in 0..count {
                let i = (first + k) % n;
                let dir = world_dirs[i];
                if c.dot(dir) < -s.radius || c.perp_dot(dir).abs() > s.radius {
                    continue;
                }
                let ray = Ray::new(origin, dir);
                let o = &mut out[i];
                for e in &s.edges {
                    if let Some(t) = e.cast_local_ray(&ray, *o, true) {
                        *o = o.min(t);
                    }
                }
            }
        }
    }
}
