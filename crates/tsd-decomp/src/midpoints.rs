//! Algorithm 2: the chain of midpoints from the box's start to the goal.
//!
//! Midpoints are points of the free space midway between the walls around them. The chain is
//! found as a shortest path on the [`ClearanceField`] grid (8-connected A*) over the cells
//! whose clearance is at least `clearance_m` plus a safety margin of two cells, with a step
//! cost that penalises low clearance:
//!
//! ```text
//! cost(step) = length · (1 + w · max(0, r / clearance(cell) − 1))
//! ```
//!
//! with `w` = [`MidpointConfig::clearance_weight`] and `r` =
//! [`MidpointConfig::comfort_clearance_m`]. Below `r` the path is pushed away from the
//! walls, so in a corridor up to `2r` wide it runs along the centre line (the medial axis);
//! in wider rooms it keeps at least about `r` from the walls and otherwise goes straight
//! instead of wandering along the medial axis of the room.
//!
//! The start and the goal are joined to the grid by straight segments checked against the
//! real walls. The grid path is then shortened by string pulling that never lowers the
//! clearance below what the grid path had there (minus one cell), every segment checked
//! exactly with a [`WallIndex`], and resampled so that consecutive midpoints are at most
//! [`MidpointConfig::spacing_m`] apart. Every point of the resulting polyline is in the free
//! space with at least `clearance_m` to every wall.

use std::collections::{BinaryHeap, HashMap};

use serde::{Deserialize, Serialize};

use crate::box_clearance::DEFAULT_CLEARANCE_M;
pub use crate::box_clearance::MIN_CLEARANCE_M;
use crate::grid_astar::{grid_astar, Goal};
use crate::{ClearanceField, DecompError, Map, Result, Vec2, WallIndex};

/// Parameters of midpoint generation (Algorithm 2).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MidpointConfig {
    /// The clearance the box's centre keeps from every wall, m (default: the box's
    /// half-diagonal plus 0.1 m, [`DEFAULT_CLEARANCE_M`]).
    pub clearance_m: f32,
    /// The largest distance between consecutive midpoints of the output chain, m (default 0.25).
    pub spacing_m: f32,
    /// Clearance beyond which the path is not pushed further from the walls, m (default 1.0,
    /// half the width of a 2 m corridor).
    pub comfort_clearance_m: f32,
    /// Weight `w` of the low-clearance penalty in the step cost (default 2.0; 0 gives the
    /// plain shortest path with clearance).
    pub clearance_weight: f32,
    /// The least clearance the chain may keep where the free space is narrower than
    /// `clearance_m` allows (a doorway, a narrow corridor), m (default [`MIN_CLEARANCE_M`]: the
    /// box's half-width plus 5 cm). Equal to `clearance_m`, the chain keeps `clearance_m`
    /// everywhere and narrower passages are closed (the paper's planner).
    pub min_clearance_m: f32,
    /// Extra cost factor of a grid step at `min_clearance_m`, falling linearly to 0 at
    /// `clearance_m` (default 20): the chain goes below the comfortable clearance only where
    /// it must, or where the way round is more than about this many times longer.
    pub tight_weight: f32,
    /// Whether a task the grid finds no way for (its cells need `min_clearance_m` plus two
    /// cells of margin) is searched again with exact gaps: a cell is then also passable when a
    /// point of it keeps `min_clearance_m` from the walls exactly, and steps through such cells
    /// are checked against the real walls, so the chain passes any gap of `2 ·
    /// min_clearance_m` (within a centimetre) and a refusal measures the gap exactly (default
    /// false, the paper's planner; [`crate::DecompConfig::for_object`] turns it on for any
    /// other object or robot). Not read from or written to files.
    #[serde(skip)]
    pub exact_gaps: bool,
}

impl Default for MidpointConfig {
    fn default() -> Self {
        MidpointConfig {
            clearance_m: DEFAULT_CLEARANCE_M,
            spacing_m: 0.25,
            comfort_clearance_m: 1.0,
            clearance_weight: 2.0,
            min_clearance_m: MIN_CLEARANCE_M,
            tight_weight: 20.0,
            exact_gaps: false,
        }
    }
}

impl MidpointConfig {
    /// Check every field's range; errors are [`DecompError::BadParameter`].
    pub fn validate(&self) -> Result<()> {
        let bad = |name: &str, value: f32, problem: &str| DecompError::BadParameter {
            name: name.into(),
            value: value as f64,
            problem: problem.into(),
        };
        if !self.clearance_m.is_finite() || self.clearance_m <= 0.0 || self.clearance_m > 100.0 {
            return Err(bad(
                "clearance_m",
                self.clearance_m,
                "the clearance must be a positive finite distance of at most 100 m",
            ));
        }
        if !self.spacing_m.is_finite() || self.spacing_m <= 0.0 {
            return Err(bad(
                "spacing_m",
                self.spacing_m,
                "the midpoint spacing must be a positive finite distance",
            ));
        }
        if !self.comfort_clearance_m.is_finite() || self.comfort_clearance_m < 0.0 {
            return Err(bad(
                "comfort_clearance_m",
                self.comfort_clearance_m,
                "the comfort clearance must be a finite distance >= 0",
            ));
        }
        if !self.clearance_weight.is_finite() || self.clearance_weight < 0.0 {
            return Err(bad(
                "clearance_weight",
                self.clearance_weight,
                "the clearance weight must be finite and >= 0",
            ));
        }
        if !self.min_clearance_m.is_finite() || self.min_clearance_m <= 0.0 {
            return Err(bad(
                "min_clearance_m",
                self.min_clearance_m,
                "the minimum clearance must be a positive finite distance",
            ));
        }
        if self.min_clearance_m > self.clearance_m {
            return Err(bad(
                "min_clearance_m",
                self.min_clearance_m,
                &format!(
                    "the minimum clearance may not exceed clearance_m ({} m); set both",
                    self.clearance_m
                ),
            ));
        }
        if !self.tight_weight.is_finite() || self.tight_weight < 0.0 {
            return Err(bad(
                "tight_weight",
                self.tight_weight,
                "the tight-passage weight must be finite and >= 0",
            ));
        }
        Ok(())
    }
}

/// The output of Algorithm 2: an ordered chain of midpoints from the start to the goal.
#[derive(Clone, Debug, PartialEq)]
pub struct MidpointChain {
    /// The midpoints; the first is the start, the last the goal.
    pub points: Vec<Vec2>,
    /// The exact distance from each midpoint to the nearest wall, m.
    pub clearance_m: Vec<f32>,
    /// Arc length of the chain, m.
    pub length_m: f32,
}

impl MidpointChain {
    /// Arc length from the start to each midpoint, m (first 0, last [`MidpointChain::length_m`]).
    pub fn arc_lengths(&self) -> Vec<f32> {
        arc_lengths(&self.points)
    }
}

/// Cumulative arc length along a polyline (first 0).
pub(crate) fn arc_lengths(points: &[Vec2]) -> Vec<f32> {
    let mut out = Vec::with_capacity(points.len());
    let mut s = 0.0f64;
    for (i, p) in points.iter().enumerate() {
        if i > 0 {
            s += (*p - points[i - 1]).length() as f64;
        }
        out.push(s as f32);
    }
    out
}

/// Check that `p` can serve as a start or goal: finite, free, with clearance.
pub(crate) fn check_point(
    map: &Map,
    walls: &WallIndex,
    what: &str,
    p: Vec2,
    clearance_m: f32,
) -> Result<()> {
    let bad = |problem: String| DecompError::BadPoint {
        what: what.into(),
        x: p.x,
        y: p.y,
        problem,
    };
    if !p.is_finite() {
        return Err(bad("the point is not finite".into()));
    }
    if !map.is_free(p) {
        return Err(bad(
            "the point is inside a wall or outside the boundary".into()
        ));
    }
    let d = walls.distance(p);
    if d < clearance_m {
        return Err(bad(format!(
            "the point is {d:.3} m from a wall, closer than the clearance {clearance_m:.3} m"
        )));
    }
    Ok(())
}

/// Algorithm 2: the midpoint chain from `start` to `goal` in `map`, using its clearance
/// `field` and wall index `walls` (both built from the same map).
///
/// Errors: a bad config ([`DecompError::BadParameter`]); a start or goal that is not finite,
/// not free or closer to a wall than `clearance_m` ([`DecompError::BadPoint`]); no path with
/// that clearance ([`DecompError::Unreachable`]).
pub fn midpoint_chain(
    map: &Map,
    field: &ClearanceField,
    walls: &WallIndex,
    start: Vec2,
    goal: Vec2,
    cfg: &MidpointConfig,
) -> Result<MidpointChain> {
    cfg.validate()?;
    let c = cfg.min_clearance_m;
    check_point(map, walls, "box start", start, c)?;
    check_point(map, walls, "goal", goal, c)?;
    let raw = grid_path(map, field, walls, start, goal, cfg, false)
        .or_else(|| {
            cfg.exact_gaps
                .then(|| grid_path(map, field, walls, start, goal, cfg, true))
                .flatten()
        })
        .ok_or_else(|| unreachable_error(map, field, walls, start, goal, cfg))?;
    let pulled = string_pull(field, walls, &raw, c);
    let points = resample(&pulled, cfg.spacing_m);
    let clearance_m = points.iter().map(|p| walls.distance(*p)).collect();
    let length_m = *arc_lengths(&points).last().unwrap_or(&0.0);
    Ok(MidpointChain {
        points,
        clearance_m,
        length_m,
    })
}

/// The error for a task with no grid path: [`DecompError::TooNarrow`] naming the narrowest gap
/// of the widest route when the start and the goal are connected at all, else
/// [`DecompError::Unreachable`]. With [`MidpointConfig::exact_gaps`] the gap is measured on the
/// real walls ([`exact_gap`]) and the width needed is `2 · min_clearance_m`; without, it is the
/// grid's (its clearance field, and two cells of margin a side).
fn unreachable_error(
    map: &Map,
    field: &ClearanceField,
    walls: &WallIndex,
    start: Vec2,
    goal: Vec2,
    cfg: &MidpointConfig,
) -> DecompError {
    let h = field.cell_m();
    let Some((path, gap)) = widest_route(field, start, goal) else {
        return DecompError::Unreachable {
            sx: start.x,
            sy: start.y,
            gx: goal.x,
            gy: goal.y,
            clearance_m: cfg.min_clearance_m,
        };
    };
    let nx = field.width();
    let grid = (
        field.cell_center(path[gap] % nx, path[gap] / nx),
        field.clearances()[path[gap]],
    );
    let (at, clearance) = if cfg.exact_gaps {
        exact_gap(map, field, walls, &path, gap).unwrap_or(grid)
    } else {
        grid
    };
    let grid_margin_m = if cfg.exact_gaps { 0.0 } else { 2.0 * h };
    DecompError::TooNarrow {
        object: describe_object(None),
        sx: start.x,
        sy: start.y,
        gx: goal.x,
        gy: goal.y,
        x: at.x,
        y: at.y,
        width_m: 2.0 * clearance,
        needed_m: 2.0 * (cfg.min_clearance_m + grid_margin_m),
        min_clearance_m: cfg.min_clearance_m,
        cell_m: h,
        exact: cfg.exact_gaps,
        object_width_m: crate::ObjectSpec::default().shape.min_width(),
        robot_width_m: None,
    }
}

/// How a "no path" error names the object: `the box 0.60 × 0.60 m` (the paper's box when
/// `None`, the object every configuration plans for unless it was made for another one).
pub(crate) fn describe_object(object: Option<&crate::ObjectSpec>) -> String {
    format!("the {}", object.copied().unwrap_or_default().shape)
}

/// The route from `start` to `goal` whose narrowest cell is widest (a maximin search over the
/// free cells, 4-connected), as its cells from the start's to the goal's, with the index in it
/// of its narrowest cell (the first from the start); `None` when no free route joins them.
fn widest_route(field: &ClearanceField, start: Vec2, goal: Vec2) -> Option<(Vec<usize>, usize)> {
    let (nx, ny) = (field.width(), field.height());
    let clr = field.clearances();
    let free = field.free_cells();
    let (sx, sy) = field.cell_of(start)?;
    let (gx, gy) = field.cell_of(goal)?;
    let (s, g) = (sy * nx + sx, gy * nx + gx);
    if !free[s] || !free[g] {
        return None;
    }
    let parent = maximin(nx, ny, |i| free[i].then_some(clr[i]), s, g)?;
    // Behind the narrowest gap every cell of the route has more clearance (the route comes
    // there by wide ways); past it, ties with cells along walls are possible. So the gap is the
    // first cell from the start whose clearance is the route's bottleneck.
    let mut path = vec![g];
    let mut cur = g;
    while cur != s {
        cur = parent[cur] as usize;
        path.push(cur);
    }
    path.reverse();
    let bottleneck = path.iter().map(|c| clr[*c]).fold(f32::INFINITY, f32::min);
    let gap = path
        .iter()
        .position(|c| clr[*c] <= bottleneck + 1e-6)
        .unwrap_or(path.len() - 1);
    Some((path, gap))
}

/// A maximin (widest path) search over an `nx × ny` 4-connected lattice whose node `i` has the
/// value `value(i)` (`None`: not passable), from `s` to `g`: the parent of every node reached
/// (`u32::MAX` for the others and `s`), `None` when `g` is not reached.
fn maximin(
    nx: usize,
    ny: usize,
    value: impl Fn(usize) -> Option<f32>,
    s: usize,
    g: usize,
) -> Option<Vec<u32>> {
    let mut best = vec![f32::NEG_INFINITY; nx * ny];
    let mut parent = vec![u32::MAX; nx * ny];
    let mut heap: BinaryHeap<(u32, u32)> = BinaryHeap::new();
    best[s] = value(s)?;
    heap.push((best[s].max(0.0).to_bits(), s as u32));
    let mut done = vec![false; nx * ny];
    while let Some((_, id)) = heap.pop() {
        let id = id as usize;
        if done[id] {
            continue;
        }
        done[id] = true;
        if id == g {
            break;
        }
        let (ix, iy) = ((id % nx) as i64, (id / nx) as i64);
        for (dx, dy) in [(1i64, 0i64), (-1, 0), (0, 1), (0, -1)] {
            let (jx, jy) = (ix + dx, iy + dy);
            if jx < 0 || jy < 0 || jx >= nx as i64 || jy >= ny as i64 {
                continue;
            }
            let j = jy as usize * nx + jx as usize;
            let Some(vj) = value(j).filter(|_| !done[j]) else {
                continue;
            };
            let b = best[id].min(vj);
            if b > best[j] {
                best[j] = b;
                parent[j] = id as u32;
                heap.push((b.max(0.0).to_bits(), j as u32));
            }
        }
    }
    done[g].then_some(parent)
}

/// Points per cell of [`exact_gap`]'s lattice (5: 1 cm at the default 5 cm cell).
const GAP_LATTICE_PER_CELL: usize = 5;

/// A square lattice of points with their exact distances to the walls, computed when first
/// asked (`None`: the point is not in the free space).
struct Lattice<'a> {
    map: &'a Map,
    walls: &'a WallIndex,
    origin: Vec2,
    step: f32,
    n: usize,
    dist: std::cell::RefCell<Vec<Option<Option<f32>>>>,
}

impl Lattice<'_> {
    fn point(&self, k: usize) -> Vec2 {
        self.origin + Vec2::new((k % self.n) as f32, (k / self.n) as f32) * self.step
    }

    fn node(&self, p: Vec2) -> usize {
        let last = (self.n - 1) as f32;
        let q = ((p - self.origin) / self.step).round();
        q.y.clamp(0.0, last) as usize * self.n + q.x.clamp(0.0, last) as usize
    }

    fn dist(&self, k: usize) -> Option<f32> {
        *self.dist.borrow_mut()[k].get_or_insert_with(|| {
            let p = self.point(k);
            self.map.is_free(p).then(|| self.walls.distance(p))
        })
    }

    /// From node `k`, up the distance to the walls (to the best of the 8 neighbours while it
    /// is better) to a local maximum or the lattice's edge.
    fn climb(&self, mut k: usize) -> usize {
        let n = self.n as i64;
        while let Some(here) = self.dist(k) {
            let (x, y) = ((k % self.n) as i64, (k / self.n) as i64);
            let mut best = (k, here);
            for (dx, dy) in crate::grid_astar::STEPS {
                let (jx, jy) = (x + dx, y + dy);
                if jx < 0 || jy < 0 || jx >= n || jy >= n {
                    continue;
                }
                let j = (jy * n + jx) as usize;
                if let Some(d) = self.dist(j).filter(|d| *d > best.1) {
                    best = (j, d);
                }
            }
            if best.0 == k {
                break;
            }
            k = best.0;
        }
        k
    }
}

/// The narrowest gap of the widest way measured on the real walls. Around the grid route's
/// narrowest cell `path[gap]` (field value `E`), a square lattice of a fifth of a cell and
/// half-side `E` + 5 cells; from the last route cells inside it (2 cells from its edge) on
/// either side of the gap, up the exact distance to the walls to where the way is widest
/// ([`Lattice::climb`], which never crosses the gap); between those two, a maximin over the
/// lattice with exact distances. The gap's point and its clearance (the lattice bottleneck:
/// at most the true one, within 0.71 of a lattice step of it).
fn exact_gap(
    map: &Map,
    field: &ClearanceField,
    walls: &WallIndex,
    path: &[usize],
    gap: usize,
) -> Option<(Vec2, f32)> {
    let (h, nx) = (field.cell_m(), field.width());
    let centre = |i: usize| field.cell_center(i % nx, i / nx);
    let middle = centre(path[gap]);
    let half = field.clearances()[path[gap]] + 5.0 * h;
    let inside = |k: &usize| (centre(path[*k]) - middle).abs().max_element() <= half - 2.0 * h;
    let first = (0..=gap).rev().take_while(inside).last()?;
    let last = (gap..path.len()).take_while(inside).last()?;
    let step = h / GAP_LATTICE_PER_CELL as f32;
    let n = (2.0 * half / step).ceil() as usize + 1;
    let lattice = Lattice {
        map,
        walls,
        origin: middle - Vec2::splat(half),
        step,
        n,
        dist: std::cell::RefCell::new(vec![None; n * n]),
    };
    let s = lattice.climb(lattice.node(centre(path[first])));
    let g = lattice.climb(lattice.node(centre(path[last])));
    let parent = maximin(n, n, |k| lattice.dist(k), s, g)?;
    let mut worst = (g, lattice.dist(g)?);
    let mut cur = g;
    while cur != s {
        cur = parent[cur] as usize;
        let d = lattice.dist(cur)?;
        if d <= worst.1 {
            worst = (cur, d);
        }
    }
    Some((lattice.point(worst.0), worst.1))
}

/// Whether the segment `[a, b]` keeps clearance `c` from the walls (exact, sampled every
/// `step`, endpoints included).
pub(crate) fn segment_clear(walls: &WallIndex, a: Vec2, b: Vec2, c: f32, step: f32) -> bool {
    let n = ((b - a).length() / step).ceil().max(1.0) as usize;
    (0..=n).all(|k| walls.clear_of(a.lerp(b, k as f32 / n as f32), c))
}

/// A raw path point: its position and its clearance (grid value, or exact at the ends).
#[derive(Clone, Copy, Debug)]
struct RawPoint {
    p: Vec2,
    clearance: f32,
}

/// The A* nodes of the cells of a [`ClearanceField`]: a cell whose field value keeps the
/// least clearance plus two cells of margin is passable at its centre (every grid step between
/// such cells is clear of the walls); with `exact`, a cell of less but at least the least
/// clearance less 1.5 cells is passable too, at its point of most clearance ([`best_in_cell`])
/// if that keeps the least clearance from the real walls, and a step into or out of such a
/// cell is checked against the real walls.
struct Nodes<'a> {
    map: &'a Map,
    field: &'a ClearanceField,
    walls: &'a WallIndex,
    /// The least clearance, m.
    c: f32,
    /// The field value a cell needs to be passable at its centre, m.
    safe_t: f32,
    exact: bool,
    /// The tight cells looked at so far, with their point (`None`: not passable).
    tight: std::cell::RefCell<HashMap<usize, Option<Vec2>>>,
}

impl Nodes<'_> {
    /// Whether cell `i` is passable only through [`Nodes::exact`] (its field value is below
    /// the margin).
    fn is_tight(&self, i: usize) -> bool {
        self.field.clearances()[i] < self.safe_t
    }

    /// The point of cell `i` the path goes through, `None` when the cell is not passable.
    fn node(&self, i: usize) -> Option<Vec2> {
        let (nx, h) = (self.field.width(), self.field.cell_m());
        let centre = self.field.cell_center(i % nx, i / nx);
        let g = self.field.clearances()[i];
        if g >= self.safe_t {
            return Some(centre);
        }
        if !self.exact || g < self.c - 1.5 * h || !self.field.free_cells()[i] {
            return None;
        }
        *self.tight.borrow_mut().entry(i).or_insert_with(|| {
            let (p, d) = best_in_cell(self.walls, centre, h);
            (d >= self.c && self.map.is_free(p)).then_some(p)
        })
    }

    /// Whether the step from cell `i` to cell `j` (both passable) keeps the least clearance.
    fn step_ok(&self, i: usize, j: usize) -> bool {
        if !self.exact || !(self.is_tight(i) || self.is_tight(j)) {
            return true;
        }
        match (self.node(i), self.node(j)) {
            (Some(a), Some(b)) => {
                segment_clear(self.walls, a, b, self.c, 0.1 * self.field.cell_m())
            }
            _ => false,
        }
    }
}

/// The point of the cell of side `h` centred at `centre` farthest from the walls, with its
/// distance: the best of a 5 × 5 lattice over the cell, then of a 5 × 5 lattice a quarter as
/// fine around it (a fortieth of a cell apart, 1.25 mm at the default cell).
fn best_in_cell(walls: &WallIndex, centre: Vec2, h: f32) -> (Vec2, f32) {
    let mut best = (centre, walls.distance(centre));
    for spread in [0.2 * h, 0.05 * h] {
        let around = best.0;
        for ky in -2i32..=2 {
            for kx in -2i32..=2 {
                let p = around + Vec2::new(kx as f32, ky as f32) * spread;
                let inside = (p - centre).abs().max_element() <= 0.5 * h;
                if inside {
                    let d = walls.distance(p);
                    if d > best.1 {
                        best = (p, d);
                    }
                }
            }
        }
    }
    best
}

/// A* over the safe cells, with the start and goal joined to nearby safe cells; with `exact`,
/// over the cells [`Nodes`] admits with exact gaps.
fn grid_path(
    map: &Map,
    field: &ClearanceField,
    walls: &WallIndex,
    start: Vec2,
    goal: Vec2,
    cfg: &MidpointConfig,
    exact: bool,
) -> Option<Vec<RawPoint>> {
    let h = field.cell_m();
    let (nx, ny) = (field.width(), field.height());
    let c = cfg.min_clearance_m;
    // Two cells of margin make every grid step exactly clear (the field is within
    // [-h/2, +h] of the true distance, a diagonal step passes within 0.71 h of a cell centre).
    let safe_t = c + 2.0 * h;
    let comfort_t = cfg.clearance_m + 2.0 * h;
    let clr = field.clearances();
    let nodes = Nodes {
        map,
        field,
        walls,
        c,
        safe_t,
        exact,
        tight: Default::default(),
    };
    let factor = |g: f32| {
        // Tight cells of exact gaps may read below the margin (never 0: they are free).
        let g = g.max(0.5 * h);
        let spread = if cfg.comfort_clearance_m > 0.0 {
            1.0 + cfg.clearance_weight * (cfg.comfort_clearance_m / g - 1.0).max(0.0)
        } else {
            1.0
        };
        // Below the comfortable clearance (only reachable when min_clearance_m < clearance_m).
        let tight = if g < comfort_t {
            cfg.tight_weight * ((comfort_t - g) / (comfort_t - safe_t)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        spread + tight
    };
    let sample = 0.25 * h;
    let connect_r = 5.0 * h;
    let connectors = |p: Vec2| -> Vec<(usize, f32)> {
        let mut out = Vec::new();
        let Some((cx, cy)) = field.cell_of(p) else {
            return out;
        };
        let r = (connect_r / h).ceil() as usize;
        for iy in cy.saturating_sub(r)..=(cy + r).min(ny - 1) {
            for ix in cx.saturating_sub(r)..=(cx + r).min(nx - 1) {
                let i = iy * nx + ix;
                let Some(q) = nodes.node(i) else {
                    continue;
                };
                let d = (q - p).length();
                if d <= connect_r && segment_clear(walls, p, q, c, sample) {
                    out.push((i, d));
                }
            }
        }
        out
    };
    let start_links: Vec<(usize, f32)> = connectors(start)
        .into_iter()
        .map(|(i, d)| (i, d * factor(clr[i])))
        .collect();
    let goal_links: HashMap<usize, f32> = connectors(goal).into_iter().collect();
    let direct = (goal - start).length();
    let direct =
        (direct <= connect_r && segment_clear(walls, start, goal, c, sample)).then_some(direct);
    let centre = |i: usize| field.cell_center(i % nx, i / nx);
    let cells = grid_astar(
        field,
        |i| nodes.node(i).is_some(),
        |i, j| nodes.step_ok(i, j),
        |i| factor(clr[i]),
        |i| (goal - centre(i)).length(),
        &start_links,
        Goal::Linked {
            links: &goal_links,
            direct,
        },
    )?;
    let end = |p: Vec2| RawPoint {
        p,
        clearance: walls.distance(p),
    };
    let mut raw = Vec::with_capacity(cells.len() + 2);
    raw.push(end(start));
    raw.extend(cells.into_iter().map(|i| RawPoint {
        p: nodes.node(i).unwrap_or_else(|| centre(i)),
        clearance: clr[i],
    }));
    raw.push(end(goal));
    Some(raw)
}

/// Shorten the grid path: from each kept point, jump to the farthest later point reachable by
/// a straight segment that keeps clearance `c` (exact) and does not go below the path's own
/// clearance between the two points minus one cell.
fn string_pull(field: &ClearanceField, walls: &WallIndex, raw: &[RawPoint], c: f32) -> Vec<Vec2> {
    let h = field.cell_m();
    let step = 0.5 * h;
    let mut out = vec![raw[0].p];
    // Prefix-free running minimum is needed per query; the path is short enough to rescan.
    let valid = |i: usize, j: usize| -> bool {
        let floor = raw[i..=j]
            .iter()
            .map(|r| r.clearance)
            .fold(f32::INFINITY, f32::min)
            - h;
        let (a, b) = (raw[i].p, raw[j].p);
        let n = ((b - a).length() / step).ceil().max(1.0) as usize;
        (0..=n).all(|k| {
            let q = a.lerp(b, k as f32 / n as f32);
            // Endpoints are raw points, which are valid by construction.
            (k == 0 || k == n || field.distance_at(q) >= floor) && walls.clear_of(q, c)
        })
    };
    let last = raw.len() - 1;
    let mut i = 0;
    while i < last {
        // Exponential search for a failing jump, then bisect down to a valid one.
        let mut good = i + 1;
        let mut stride = 1;
        let mut bad = None;
        loop {
            let j = (i + stride * 2).min(last);
            if j == good {
                break;
            }
            if valid(i, j) {
                good = j;
                if j == last {
                    break;
                }
                stride *= 2;
            } else {
                bad = Some(j);
                break;
            }
        }
        if let Some(mut hi) = bad {
            while hi - good > 1 {
                let mid = (good + hi) / 2;
                if valid(i, mid) {
                    good = mid;
                } else {
                    hi = mid;
                }
            }
        }
        out.push(raw[good].p);
        i = good;
    }
    out
}

/// Insert points so that no segment is longer than `spacing`; the vertices are kept.
fn resample(poly: &[Vec2], spacing: f32) -> Vec<Vec2> {
    let mut out = Vec::with_capacity(poly.len());
    out.push(poly[0]);
    for w in poly.windows(2) {
        fill_segment(w[0], w[1], spacing, &mut out);
        out.push(w[1]);
    }
    out
}

/// Push the points strictly inside `a → b` that split it evenly into parts of at most
/// `spacing` (the ends are not pushed).
pub(crate) fn fill_segment(a: Vec2, b: Vec2, spacing: f32, out: &mut Vec<Vec2>) {
    let k = ((b - a).length() / spacing).ceil().max(1.0) as usize;
    out.extend((1..k).map(|s| a.lerp(b, s as f32 / k as f32)));
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Polygon;

    fn chain(map: &Map, start: Vec2, goal: Vec2) -> Result<MidpointChain> {
        let field = ClearanceField::new(map, 0.05)?;
        let walls = WallIndex::new(map);
        midpoint_chain(map, &field, &walls, start, goal, &MidpointConfig::default())
    }

    #[test]
    fn chain_runs_along_the_centre_of_a_straight_corridor() {
        let m = Map {
            boundary: Polygon::rect(Vec2::ZERO, Vec2::new(12.0, 2.0)),
            ..Map::square(1.0)
        };
        let ch = chain(&m, Vec2::new(1.0, 1.0), Vec2::new(11.0, 1.0)).unwrap();
        assert_eq!(
            ch.points[0],
            Vec2::new(1.0, 1.0),
            "chain does not begin at the start"
        );
        assert_eq!(
            *ch.points.last().unwrap(),
            Vec2::new(11.0, 1.0),
            "chain misses the goal"
        );
        assert!(
            (ch.length_m - 10.0).abs() < 0.02,
            "length {} != 10",
            ch.length_m
        );
        for p in &ch.points {
            assert!(
                (p.y - 1.0).abs() < 0.06,
                "midpoint {p} is off the centre line"
            );
        }
        for w in ch.points.windows(2) {
            assert!(
                (w[1] - w[0]).length() <= 0.25 + 1e-5,
                "midpoints too far apart"
            );
        }
    }

    #[test]
    fn chain_turns_an_l_corner_keeping_clearance() {
        // An L of 2 m wide corridors.
        let m = Map {
            boundary: Polygon::new(vec![
                Vec2::new(0.0, 0.0),
                Vec2::new(10.0, 0.0),
                Vec2::new(10.0, 10.0),
                Vec2::new(8.0, 10.0),
                Vec2::new(8.0, 2.0),
                Vec2::new(0.0, 2.0),
            ]),
            ..Map::square(1.0)
        };
        m.validate().unwrap();
        let ch = chain(&m, Vec2::new(1.0, 1.0), Vec2::new(9.0, 9.0)).unwrap();
        assert!(
            ch.length_m > 15.0 && ch.length_m < 16.05,
            "L corridor centre line is {} m, expected 15..16.05",
            ch.length_m
        );
        let min = ch.clearance_m.iter().cloned().fold(f32::INFINITY, f32::min);
        assert!(min >= DEFAULT_CLEARANCE_M, "min clearance {min}");
        // Away from the corner, the chain stays on the corridor centre lines.
        for p in &ch.points {
            if p.x < 7.0 {
                assert!(
                    (p.y - 1.0).abs() < 0.08,
                    "midpoint {p} off the first centre line"
                );
            }
            if p.y > 3.0 {
                assert!(
                    (p.x - 9.0).abs() < 0.08,
                    "midpoint {p} off the second centre line"
                );
            }
        }
    }

    #[test]
    fn start_in_a_wall_is_a_bad_point_and_a_closed_passage_is_unreachable() {
        // Two 4 m rooms joined by a 0.6 m slot: closed at 0.38 m clearance.
        let m = Map {
            boundary: Polygon::new(vec![
                Vec2::new(0.0, 0.0),
                Vec2::new(4.0, 0.0),
                Vec2::new(4.0, 1.7),
                Vec2::new(5.0, 1.7),
                Vec2::new(5.0, 0.0),
                Vec2::new(9.0, 0.0),
                Vec2::new(9.0, 4.0),
                Vec2::new(5.0, 4.0),
                Vec2::new(5.0, 2.3),
                Vec2::new(4.0, 2.3),
                Vec2::new(4.0, 4.0),
                Vec2::new(0.0, 4.0),
            ]),
            ..Map::square(1.0)
        };
        m.validate().unwrap();
        let r = chain(&m, Vec2::new(2.0, 2.0), Vec2::new(7.0, 2.0));
        match r {
            Err(DecompError::TooNarrow { x, y, width_m, .. }) => {
                assert!(
                    (4.0..=5.0).contains(&x) && (y - 2.0).abs() < 0.2,
                    "the narrow gap is reported at ({x}, {y}), not in the slot"
                );
                assert!((width_m - 0.6).abs() < 0.1, "the slot is {width_m} m wide?");
            }
            other => panic!("expected TooNarrow, got {other:?}"),
        }

        let r = chain(&m, Vec2::new(4.5, 1.0), Vec2::new(7.0, 2.0));
        assert!(matches!(r, Err(DecompError::BadPoint { .. })), "got {r:?}");
        let r = chain(&m, Vec2::new(2.0, 0.2), Vec2::new(2.0, 2.0));
        assert!(matches!(r, Err(DecompError::BadPoint { .. })), "got {r:?}");
    }

    #[test]
    fn start_equal_to_goal_gives_a_zero_length_chain() {
        let m = Map::square(6.0);
        let p = Vec2::new(3.0, 3.0);
        let ch = chain(&m, p, p).unwrap();
        assert_eq!(ch.points.first(), Some(&p));
        assert_eq!(ch.points.last(), Some(&p));
        assert_eq!(ch.length_m, 0.0, "a start at the goal has a path");
    }
}
