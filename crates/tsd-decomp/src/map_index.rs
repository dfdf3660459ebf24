//! [`MapIndex`]: a map's free-space and wall-distance queries through spatial indexes, for
//! callers that ask many of them of one map (the simulator's resets on floors of hundreds of
//! table and chair legs). The answers are exactly [`Map::is_free`]'s and
//! [`Map::distance_to_walls`]'s: the indexes only skip obstacles and walls that cannot change
//! them.

use crate::{Map, Polygon, Vec2, WallIndex};

/// A map's [`Map::is_free`] and [`Map::distance_to_walls`] through indexes: the wall segments
/// in a [`WallIndex`] (exact distances, a bucket grid of about 1 m), the obstacles by their
/// bounding boxes in a bucket grid of about 0.5 m. Built from a map and independent of it
/// afterwards (a change to the map needs a new index).
#[derive(Clone, Debug)]
pub struct MapIndex {
    /// The wall index, built only for maps of at least [`BRUTE_FORCE_SEGMENTS`] segments
    /// (below, every wall is looked at).
    walls: Option<WallIndex>,
    boundary: Polygon,
    obstacles: Vec<Polygon>,
    origin: Vec2,
    bucket_m: f32,
    nx: usize,
    ny: usize,
    /// For bucket `b`, `cells[starts[b]..starts[b + 1]]` are the obstacles whose bounding box
    /// meets it.
    starts: Vec<u32>,
    cells: Vec<u32>,
}

/// Below this many wall segments [`MapIndex::distance_to_walls`] goes over every wall.
pub const BRUTE_FORCE_SEGMENTS: usize = 64;

/// The obstacle buckets' side, m (more for huge maps: at most 1024 buckets a side).
const OBSTACLE_BUCKET_M: f32 = 0.5;

impl MapIndex {
    /// Index `map`'s walls and obstacles.
    pub fn new(map: &Map) -> MapIndex {
        let (min, max) = map.bounds();
        let extent = (max - min).max(Vec2::splat(1e-3));
        let bucket_m = OBSTACLE_BUCKET_M.max(extent.x.max(extent.y) / 1024.0);
        let nx = (extent.x / bucket_m).floor() as usize + 1;
        let ny = (extent.y / bucket_m).floor() as usize + 1;
        let mut lists: Vec<Vec<u32>> = vec![Vec::new(); nx * ny];
        for (i, o) in map.obstacles.iter().enumerate() {
            let (lo, hi) = o.bounds();
            let (x0, y0) = bucket_of(lo, min, bucket_m, nx, ny);
            let (x1, y1) = bucket_of(hi, min, bucket_m, nx, ny);
            for by in y0..=y1 {
                for bx in x0..=x1 {
                    lists[by * nx + bx].push(i as u32);
                }
            }
        }
        let (starts, cells) = crate::clearance::flatten_buckets(&lists);
        let segments = map.boundary.points().len()
            + map
                .obstacles
                .iter()
                .map(|o| o.points().len())
                .sum::<usize>();
        MapIndex {
            walls: (segments >= BRUTE_FORCE_SEGMENTS).then(|| WallIndex::new(map)),
            boundary: map.boundary.clone(),
            obstacles: map.obstacles.clone(),
            origin: min,
            bucket_m,
            nx,
            ny,
            starts,
            cells,
        }
    }

    /// [`Map::is_free`]: inside the boundary and outside every obstacle (only the obstacles
    /// whose bounding box's buckets hold `p` are looked at).
    pub fn is_free(&self, p: Vec2) -> bool {
        if !self.boundary.contains(p) {
            return false;
        }
        let q = (p - self.origin) / self.bucket_m;
        if !(q.x >= 0.0 && q.y >= 0.0) || q.x as usize >= self.nx || q.y as usize >= self.ny {
            // Not on the bucket grid (only possible off the boundary's bounds): every obstacle.
            return !self.obstacles.iter().any(|o| o.contains(p));
        }
        let b = q.y as usize * self.nx + q.x as usize;
        let (s, e) = (self.starts[b] as usize, self.starts[b + 1] as usize);
        !self.cells[s..e]
            .iter()
            .any(|&i| self.obstacles[i as usize].contains(p))
    }

    /// [`Map::distance_to_walls`]: the distance from `p` to the nearest wall segment, m
    /// (through the wall index, or over every wall of a map of fewer than
    /// [`BRUTE_FORCE_SEGMENTS`], where that is quicker than the index's rings of buckets).
    pub fn distance_to_walls(&self, p: Vec2) -> f32 {
        match &self.walls {
            Some(walls) => walls.distance(p),
            None => self
                .obstacles
                .iter()
                .map(|o| o.distance_to_edges(p))
                .fold(self.boundary.distance_to_edges(p), f32::min),
        }
    }

    /// The wall index (`None` below [`BRUTE_FORCE_SEGMENTS`] segments, where none is built).
    pub fn walls(&self) -> Option<&WallIndex> {
        self.walls.as_ref()
    }
}

/// The bucket holding `p` (clamped onto the grid).
fn bucket_of(p: Vec2, origin: Vec2, bucket_m: f32, nx: usize, ny: usize) -> (usize, usize) {
    let q = ((p - origin) / bucket_m).floor().max(Vec2::ZERO);
    ((q.x as usize).min(nx - 1), (q.y as usize).min(ny - 1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn answers_as_the_map_does_around_small_obstacles() {
        let mut m = Map::square(6.0);
        for k in 0..40 {
            let c = Vec2::new(0.5 + 0.13 * k as f32, 0.4 + 0.137 * k as f32);
            m.obstacles
                .push(Polygon::rect(c, c + Vec2::new(0.04, 0.05)));
            m.obstacle_names.push(String::new());
        }
        m.validate().expect("a valid map");
        let index = MapIndex::new(&m);
        for iy in -10..=610 {
            let y = iy as f32 * 0.01 + 0.003;
            for ix in (-10..=610).step_by(7) {
                let p = Vec2::new(ix as f32 * 0.01 + 0.0007, y);
                assert_eq!(index.is_free(p), m.is_free(p), "is_free at {p}");
                assert_eq!(
                    index.distance_to_walls(p).to_bits(),
                    m.distance_to_walls(p).to_bits(),
                    "distance at {p}"
                );
            }
        }
    }
}
