//! Maps: an outer boundary polygon, obstacle polygons inside it, and a default task.
//!
//! The TOML schema (documented in the README, `maps/*.toml` are examples):
//!
//! ```toml
//! name = "corridor"                 # required
//! description = "a long corridor"   # optional
//! boundary = [[0.0, 0.0], [22.0, 0.0], [22.0, 2.0], [0.0, 2.0]]   # >= 3 points, metres
//!
//! [[obstacles]]                     # any number, each strictly inside the boundary
//! name = "pillar"                   # optional
//! points = [[5.0, 0.5], [5.5, 0.5], [5.5, 1.0], [5.0, 1.0]]
//!
//! [task]                            # optional: the map's default task
//! box_start = [1.0, 1.0]
//! goal = [21.0, 1.0]
//! ```
//!
//! Coordinates are finite and within ±[`MAX_COORD_M`] m of the origin. Polygons are simple (not
//! self-intersecting), of non-zero area, in either winding (they are
//! stored counter-clockwise). Obstacles may not overlap one another or cross the boundary.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::geometry::{self, orient, point_segment_distance, segments_intersect};
use crate::{DecompError, Result, Vec2};

pub use crate::box_clearance::DEFAULT_CLEARANCE_M;

/// The largest coordinate of a map, m: beyond it the spacing of `f32` values exceeds 6 cm.
pub const MAX_COORD_M: f32 = 1_000_000.0;

/// A simple polygon, stored counter-clockwise, without a repeated closing point.
#[derive(Clone, Debug, PartialEq)]
pub struct Polygon {
    points: Vec<Vec2>,
}

impl Polygon {
    /// A polygon from its vertices (either winding). Validation is [`Polygon::validate`].
    pub fn new(mut points: Vec<Vec2>) -> Self {
        if points.len() > 1 && points.first() == points.last() {
            points.pop();
        }
        let mut p = Polygon { points };
        if p.signed_area() < 0.0 {
            p.points.reverse();
        }
        p
    }

    /// An axis-aligned rectangle.
    pub fn rect(min: Vec2, max: Vec2) -> Self {
        Polygon::new(vec![
            min,
            Vec2::new(max.x, min.y),
            max,
            Vec2::new(min.x, max.y),
        ])
    }

    /// The vertices, counter-clockwise.
    pub fn points(&self) -> &[Vec2] {
        &self.points
    }

    /// The edges as `(a, b)` pairs, closing the polygon.
    pub fn edges(&self) -> impl Iterator<Item = (Vec2, Vec2)> + '_ {
        let n = self.points.len();
        (0..n).map(move |i| (self.points[i], self.points[(i + 1) % n]))
    }

    /// Signed area (positive for counter-clockwise), m².
    pub fn signed_area(&self) -> f32 {
        geometry::signed_area(&self.points)
    }

    /// Area, m².
    pub fn area(&self) -> f32 {
        self.signed_area().abs()
    }

    /// Axis-aligned bounds `(min, max)`.
    pub fn bounds(&self) -> (Vec2, Vec2) {
        geometry::bounds(&self.points)
    }

    /// Whether `p` is inside (even-odd rule; points on an edge count as either).
    pub fn contains(&self, p: Vec2) -> bool {
        geometry::contains_point(&self.points, p)
    }

    /// [`Polygon::contains`] for many points at once: the edges are bucketed into horizontal
    /// slabs, so each point tests only the edges spanning its `y` (the same test, the same
    /// answers, in about `O(n + m)` for outlines of short edges instead of `O(n m)`).
    pub fn contains_all(&self, points: &[Vec2]) -> Vec<bool> {
        let n = self.points.len();
        if n < 3 || points.len() < 8 {
            return points.iter().map(|&p| self.contains(p)).collect();
        }
        let (min, max) = self.bounds();
        let slabs = n.clamp(1, 1 << 16);
        let height = (max.y - min.y).max(f32::MIN_POSITIVE);
        let slab_of = |y: f32| (((y - min.y) / height * slabs as f32) as usize).min(slabs - 1);
        let edge_slabs = |i: usize| {
            let (a, b) = (self.points[i], self.points[(i + n - 1) % n]);
            (slab_of(a.y.min(b.y)), slab_of(a.y.max(b.y)))
        };
        // Edges spanning many slabs make the index large: then the plain test is cheaper.
        let total: u64 = (0..n)
            .map(|i| {
                let (lo, hi) = edge_slabs(i);
                (hi - lo + 1) as u64
            })
            .sum();
        if total > 8 * n as u64 + 1024 {
            return points.iter().map(|&p| self.contains(p)).collect();
        }
        let mut start = vec![0u32; slabs + 1];
        for i in 0..n {
            let (lo, hi) = edge_slabs(i);
            for c in &mut start[lo + 1..=hi + 1] {
                *c += 1;
            }
        }
        for k in 1..=slabs {
            start[k] += start[k - 1];
        }
        let mut fill = start.clone();
        let mut edges = vec![0u32; total as usize];
        for i in 0..n {
            let (lo, hi) = edge_slabs(i);
            for f in &mut fill[lo..=hi] {
                edges[*f as usize] = i as u32;
                *f += 1;
            }
        }
        points
            .iter()
            .map(|&p| {
                if !(p.y >= min.y && p.y <= max.y) {
                    return false;
                }
                let k = slab_of(p.y);
                let mut inside = false;
                for &i in &edges[start[k] as usize..start[k + 1] as usize] {
                    let (a, b) = (
                        self.points[i as usize],
                        self.points[(i as usize + n - 1) % n],
                    );
                    if geometry::crosses_ray(a, b, p) {
                        inside = !inside;
                    }
                }
                inside
            })
            .collect()
    }

    /// Distance from `p` to the polygon's boundary (its edges), m.
    pub fn distance_to_edges(&self, p: Vec2) -> f32 {
        self.edges()
            .map(|(a, b)| point_segment_distance(p, a, b))
            .fold(f32::INFINITY, f32::min)
    }

    /// Check: at least 3 finite points, non-zero area, no self-intersection.
    /// `item` names the polygon in the error.
    pub fn validate(&self, origin: &str, item: &str) -> Result<()> {
        let err = |problem: String| DecompError::InvalidMap {
            origin: origin.to_string(),
            item: item.to_string(),
            problem,
        };
        if self.points.len() < 3 {
            return Err(err(format!(
                "a polygon needs at least 3 points, got {}",
                self.points.len()
            )));
        }
        for (i, p) in self.points.iter().enumerate() {
            if !p.x.is_finite() || !p.y.is_finite() {
                return Err(err(format!("point {i} is not finite ({}, {})", p.x, p.y)));
            }
            if p.x.abs() > MAX_COORD_M || p.y.abs() > MAX_COORD_M {
                return Err(err(format!(
                    "point {i} ({}, {}) is more than {MAX_COORD_M} m from the origin, where \
                     32-bit coordinates are coarser than 6 cm (shift the map's origin)",
                    p.x, p.y
                )));
            }
        }
        let n = self.points.len();
        for i in 0..n {
            let (a, b) = (self.points[i], self.points[(i + 1) % n]);
            if (b - a).length() < 1e-6 {
                return Err(err(format!("points {i} and {} coincide", (i + 1) % n)));
            }
        }
        // Crossings first: a symmetric bow tie has zero signed area but is self-intersecting.
        // Adjacent edges share a vertex; they are exempt. A sweep: O(n log n).
        let edges: Vec<(Vec2, Vec2)> = self.edges().collect();
        let adjacent = |i: usize, j: usize| j == i + 1 || (i == 0 && j == n - 1);
        if let Some((i, j)) = crate::sweep::find_intersection(&edges, adjacent) {
            return Err(err(format!(
                "the polygon intersects itself (edge {i} crosses edge {j})"
            )));
        }
        if self.area() < 1e-6 {
            return Err(err("the polygon has zero area".to_string()));
        }
        for i in 0..n {
            let (a, b) = (self.points[i], self.points[(i + 1) % n]);
            // An edge that doubles back along the previous one makes a zero-width spike, which
            // the crossing test skips because the two edges are adjacent.
            let prev = self.points[(i + n - 1) % n];
            if orient(prev, a, b) == 0.0 && (a - prev).dot(b - a) < 0.0 {
                return Err(err(format!(
                    "the polygon intersects itself (edge {i} doubles back along edge {})",
                    (i + n - 1) % n
                )));
            }
        }
        Ok(())
    }
}

/// A map's default task: where the box starts and where it must go.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Task {
    /// The box's centre at the start, m.
    pub box_start: Vec2,
    /// The goal for the box's centre, m.
    pub goal: Vec2,
}

/// A map: the free space is inside `boundary` and outside every obstacle.
#[derive(Clone, Debug)]
pub struct Map {
    /// Short name (`corridor`, `maze`, ...).
    pub name: String,
    /// One line for humans.
    pub description: String,
    /// The outer boundary.
    pub boundary: Polygon,
    /// Obstacles strictly inside the boundary, not overlapping one another.
    pub obstacles: Vec<Polygon>,
    /// Names of the obstacles (same order; empty string where unnamed).
    pub obstacle_names: Vec<String>,
    /// The default task, if the map has one.
    pub task: Option<Task>,
    /// Where the map came from (a path, `bundled:NAME`, `<string>`), used in error messages.
    pub origin: String,
}

#[derive(Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct MapFile {
    name: String,
    #[serde(default)]
    description: String,
    boundary: Vec<PointFile>,
    #[serde(default)]
    obstacles: Vec<ObstacleFile>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    task: Option<TaskFile>,
}

#[derive(Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct ObstacleFile {
    #[serde(default, skip_serializing_if = "String::is_empty")]
    name: String,
    points: Vec<PointFile>,
}

#[derive(Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct TaskFile {
    box_start: PointFile,
    goal: PointFile,
}

/// A point of a map file: exactly two numbers `[x, y]`. A third value (a `z`, a typo, a
/// string) is an error, not silently dropped as serde's `[f32; 2]` would.
#[derive(Clone, Copy, Serialize)]
#[serde(transparent)]
struct PointFile([f32; 2]);

impl<'de> Deserialize<'de> for PointFile {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct Visit;
        impl<'de> serde::de::Visitor<'de> for Visit {
            type Value = PointFile;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a point: exactly two numbers [x, y]")
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                mut seq: A,
            ) -> std::result::Result<PointFile, A::Error> {
                use serde::de::Error;
                let x: f32 = seq
                    .next_element()?
                    .ok_or_else(|| A::Error::invalid_length(0, &self))?;
                let y: f32 = seq
                    .next_element()?
                    .ok_or_else(|| A::Error::invalid_length(1, &self))?;
                let mut n = 2;
                while seq.next_element::<serde::de::IgnoredAny>()?.is_some() {
                    n += 1;
                }
                if n != 2 {
                    return Err(A::Error::invalid_length(n, &self));
                }
                Ok(PointFile([x, y]))
            }
        }
        d.deserialize_seq(Visit)
    }
}

fn v(p: PointFile) -> Vec2 {
    Vec2::new(p.0[0], p.0[1])
}

/// The maps bundled with tsd, embedded in the binary: `(name, TOML text)`.
pub const BUNDLED: &[(&str, &str)] = &[
    ("corridor", include_str!("../../../maps/corridor.toml")),
    (
        "simple_polygon",
        include_str!("../../../maps/simple_polygon.toml"),
    ),
    (
        "complex_polygon",
        include_str!("../../../maps/complex_polygon.toml"),
    ),
    ("maze", include_str!("../../../maps/maze.toml")),
];

impl Map {
    /// Parse and validate a map from TOML text; `origin` names it in errors.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Map> {
        let file: MapFile = toml::from_str(text).map_err(|e| DecompError::Parse {
            origin: origin.to_string(),
            message: crate::toml_error_line(text, &e),
        })?;
        let map = Map {
            name: file.name,
            description: file.description,
            boundary: Polygon::new(file.boundary.into_iter().map(v).collect()),
            obstacle_names: file.obstacles.iter().map(|o| o.name.clone()).collect(),
            obstacles: file
                .obstacles
                .into_iter()
                .map(|o| Polygon::new(o.points.into_iter().map(v).collect()))
                .collect(),
            task: file.task.map(|t| Task {
                box_start: v(t.box_start),
                goal: v(t.goal),
            }),
            origin: origin.to_string(),
        };
        map.validate()?;
        Ok(map)
    }

    /// Load a map file (TOML). Errors name the file.
    pub fn load(path: impl AsRef<Path>) -> Result<Map> {
        let path = path.as_ref();
        let text = crate::fsio::read_regular_to_string(path).map_err(|source| DecompError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Map::from_toml_str(&text, &path.display().to_string())
    }

    /// A bundled map by name.
    pub fn bundled(name: &str) -> Result<Map> {
        match BUNDLED.iter().find(|(n, _)| *n == name) {
            Some((n, text)) => Map::from_toml_str(text, &format!("bundled:{n}")),
            None => Err(DecompError::UnknownMap {
                name: name.to_string(),
                available: Map::bundled_names().join(", "),
            }),
        }
    }

    /// The names of the bundled maps.
    pub fn bundled_names() -> Vec<&'static str> {
        BUNDLED.iter().map(|(n, _)| *n).collect()
    }

    /// The walled `size × size` square of the standard learning environment, corner at the origin.
    pub fn square(size: f32) -> Map {
        Map {
            name: format!("sle{size}"),
            description: format!("standard learning environment, {size} m x {size} m"),
            boundary: Polygon::rect(Vec2::ZERO, Vec2::splat(size)),
            obstacles: Vec::new(),
            obstacle_names: Vec::new(),
            task: None,
            origin: format!("sle:{size}"),
        }
    }

    /// The map as TOML text in the schema above.
    pub fn to_toml_string(&self) -> String {
        let file = MapFile {
            name: self.name.clone(),
            description: self.description.clone(),
            boundary: self
                .boundary
                .points()
                .iter()
                .map(|p| PointFile([p.x, p.y]))
                .collect(),
            obstacles: self
                .obstacles
                .iter()
                .zip(&self.obstacle_names)
                .map(|(o, n)| ObstacleFile {
                    name: n.clone(),
                    points: o.points().iter().map(|p| PointFile([p.x, p.y])).collect(),
                })
                .collect(),
            task: self.task.map(|t| TaskFile {
                box_start: PointFile([t.box_start.x, t.box_start.y]),
                goal: PointFile([t.goal.x, t.goal.y]),
            }),
        };
        toml::to_string(&file).expect("a map always serialises to TOML")
    }

    fn obstacle_item(&self, i: usize) -> String {
        match self.obstacle_names.get(i) {
            Some(n) if !n.is_empty() => format!("obstacle {i} ({n:?})"),
            _ => format!("obstacle {i}"),
        }
    }

    /// Validate the whole map: every polygon, containment, no overlaps, the task's clearance.
    pub fn validate(&self) -> Result<()> {
        let origin = self.origin.as_str();
        let err = |item: String, problem: String| DecompError::InvalidMap {
            origin: origin.to_string(),
            item,
            problem,
        };
        if self.name.trim().is_empty() {
            return Err(err("name".into(), "the map name is empty".into()));
        }
        self.boundary.validate(origin, "boundary")?;
        // One sweep over every wall: when no two polygons touch, each obstacle is wholly
        // inside or wholly outside the boundary and every other obstacle, so one vertex
        // decides. Otherwise the pairwise tests below find and name the culprit.
        let clean = self.cross_polygon_intersection().is_none();
        let firsts: Vec<Vec2> = self
            .obstacles
            .iter()
            .filter_map(|o| o.points().first().copied())
            .collect();
        let inside = if clean && firsts.len() == self.obstacles.len() {
            self.boundary.contains_all(&firsts)
        } else {
            Vec::new()
        };
        for (i, o) in self.obstacles.iter().enumerate() {
            let item = self.obstacle_item(i);
            o.validate(origin, &item)?;
            if clean && !inside.is_empty() {
                let p = o.points()[0];
                if !inside[i] {
                    return Err(err(
                        item,
                        format!("point 0 ({}, {}) lies outside the boundary", p.x, p.y),
                    ));
                }
                continue;
            }
            for (j, p) in o.points().iter().enumerate() {
                if !self.boundary.contains(*p) {
                    return Err(err(
                        item,
                        format!("point {j} ({}, {}) lies outside the boundary", p.x, p.y),
                    ));
                }
            }
            for (a, b) in o.edges() {
                for (c, d) in self.boundary.edges() {
                    if segments_intersect(a, b, c, d) {
                        return Err(err(item, "the obstacle crosses the boundary".into()));
                    }
                }
            }
        }
        let bounds: Vec<(Vec2, Vec2)> = self.obstacles.iter().map(Polygon::bounds).collect();
        let in_box = |p: Vec2, (min, max): (Vec2, Vec2)| {
            p.x >= min.x && p.x <= max.x && p.y >= min.y && p.y <= max.y
        };
        for i in 0..self.obstacles.len() {
            for j in (i + 1)..self.obstacles.len() {
                let (a, b) = (&self.obstacles[i], &self.obstacles[j]);
                let (a0, b0) = (a.points()[0], b.points()[0]);
                if clean && !in_box(a0, bounds[j]) && !in_box(b0, bounds[i]) {
                    continue;
                }
                let crossing = !clean
                    && a.edges()
                        .any(|(p, q)| b.edges().any(|(r, s)| segments_intersect(p, q, r, s)));
                let nested = b.contains(a0) || a.contains(b0);
                if crossing || nested {
                    return Err(err(
                        self.obstacle_item(i),
                        format!(
                            "overlaps {} (overlapping obstacles are not supported: merge them)",
                            self.obstacle_item(j)
                        ),
                    ));
                }
            }
        }
        if let Some(task) = self.task {
            for (what, p) in [("task.box_start", task.box_start), ("task.goal", task.goal)] {
                if !p.x.is_finite() || !p.y.is_finite() {
                    return Err(err(what.into(), format!("not finite ({}, {})", p.x, p.y)));
                }
                if !self.is_free(p) {
                    return Err(err(
                        what.into(),
                        format!(
                            "({}, {}) is inside a wall or outside the boundary",
                            p.x, p.y
                        ),
                    ));
                }
                let d = self.distance_to_walls(p);
                let min = crate::box_clearance::MIN_CLEARANCE_M;
                if d < min {
                    return Err(err(
                        what.into(),
                        format!(
                            "({}, {}) is {d:.3} m from a wall, closer than the clearance {min:.3} m the box needs (its half-width plus 5 cm)",
                            p.x, p.y
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// The first pair of intersecting (or touching) edges of two different polygons of the
    /// map, as indices into [`Map::wall_segments`]; `None` when no two polygons meet. A sweep,
    /// `O(n log n)` in the number of edges.
    fn cross_polygon_intersection(&self) -> Option<(usize, usize)> {
        let segs = self.wall_segments();
        let mut owner = vec![0usize; self.boundary.points().len()];
        for (k, o) in self.obstacles.iter().enumerate() {
            owner.extend(std::iter::repeat_n(k + 1, o.points().len()));
        }
        crate::sweep::find_intersection(&segs, |i, j| owner[i] == owner[j])
    }

    /// Whether `p` is in the free space (inside the boundary, outside every obstacle).
    pub fn is_free(&self, p: Vec2) -> bool {
        self.boundary.contains(p) && !self.obstacles.iter().any(|o| o.contains(p))
    }

    /// Distance from `p` to the nearest wall (boundary or obstacle edge), m.
    pub fn distance_to_walls(&self, p: Vec2) -> f32 {
        self.obstacles
            .iter()
            .map(|o| o.distance_to_edges(p))
            .fold(self.boundary.distance_to_edges(p), f32::min)
    }

    /// Every wall segment: the boundary's edges, then each obstacle's.
    pub fn wall_segments(&self) -> Vec<(Vec2, Vec2)> {
        let mut segs: Vec<_> = self.boundary.edges().collect();
        for o in &self.obstacles {
            segs.extend(o.edges());
        }
        segs
    }

    /// Axis-aligned bounds of the map `(min, max)`.
    pub fn bounds(&self) -> (Vec2, Vec2) {
        self.boundary.bounds()
    }

    /// Free area, m² (boundary minus obstacles).
    pub fn free_area(&self) -> f32 {
        self.boundary.area() - self.obstacles.iter().map(Polygon::area).sum::<f32>()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn square_map_is_valid_and_free_inside() {
        let m = Map::square(6.0);
        m.validate().unwrap();
        assert!(m.is_free(Vec2::new(3.0, 3.0)));
        assert!(!m.is_free(Vec2::new(-0.1, 3.0)));
        assert!((m.distance_to_walls(Vec2::new(1.0, 3.0)) - 1.0).abs() < 1e-6);
    }

    #[test]
    fn polygon_winding_is_normalised_to_counter_clockwise() {
        let p = Polygon::new(vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(0.0, 1.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(1.0, 0.0),
        ]);
        assert!(p.signed_area() > 0.0);
    }
}
