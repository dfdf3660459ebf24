//! Coarse-to-fine planning of maps too large for one fine grid (a building floor of hundreds of
//! metres).
//!
//! A map whose grid at the requested cell (0.05 m by default) would exceed
//! [`crate::clearance::MAX_CELLS`] is planned in two stages:
//!
//! 1. **Coarse route.** The whole map is rasterised once with the smallest cell of
//!    [`COARSE_CELLS_M`] that keeps the grid within [`COARSE_MAX_CELLS`], *conservatively*: a
//!    cell is free only when no wall touches it, so walls thinner than a cell still block. An
//!    8-connected A* with the fine planner's clearance-shaped step cost finds a route from the
//!    start to the goal. It is optimistic about narrow gaps (a door of 0.8 m and a gap of
//!    0.45 m both leave free coarse cells): the fine stage decides what is passable.
//! 2. **Fine chain in windows.** The route is cut every [`WINDOW_STRETCH_M`] or so, at the
//!    route point with the most clearance (exact, from the walls) near each cut. Each stretch
//!    gets a window: the stretch's bounding box grown by [`WINDOW_MARGIN_M`], rasterised at the
//!    fine cell (its edge acts as a wall). Today's midpoint chain (Algorithm 2, unchanged) runs
//!    in each window between consecutive cut points, and the chains are joined. Where a window
//!    has no way (the coarse route went through a gap that is too narrow), it is retried once
//!    with a margin three times as wide; if that fails too, the coarse cells around the gap the
//!    window names are closed and a new coarse route is sought (at most [`MAX_REROUTES`]
//!    times). The error that remains is reported with the task's own start and goal.
//!
//! So the clearance semantics are the fine planner's (a 0.8 m door passes, a 0.45 m gap is
//! refused), memory is bounded by the coarse grid plus one window per thread, and the rest of the
//! decomposition (doorways, sub-task spaces, sub-goals) runs on the joined chain as usual. Maps
//! whose fine grid fits are not affected: they never come here.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use crate::clearance::{ClearanceField, MAX_CELLS};
use crate::grid_astar::{grid_astar, Goal};
use crate::midpoints::{arc_lengths, check_point, midpoint_chain, MidpointChain, MidpointConfig};
use crate::{DecompError, Map, Result, Vec2, WallIndex};

/// The cells tried for the coarse route, m, finest first.
pub const COARSE_CELLS_M: [f32; 5] = [0.1, 0.125, 0.2, 0.25, 0.5];

/// The largest coarse grid, in cells (a 500 m × 500 m floor fits at 0.2 m).
pub const COARSE_MAX_CELLS: usize = 8_000_000;

/// The arc length of the coarse route between consecutive cuts, m (about).
pub const WINDOW_STRETCH_M: f32 = 20.0;

/// The margin of a fine window around its stretch of the coarse route, m.
pub const WINDOW_MARGIN_M: f32 = 4.0;

/// The number of cells of the grid of `map` at `cell_m` (with its one-cell border), as
/// [`ClearanceField::new`] counts them.
pub fn grid_cells(map: &Map, cell_m: f32) -> f64 {
    let (min, max) = map.bounds();
    let extent = max - min;
    let nx = (extent.x / cell_m).ceil() as f64 + 2.0;
    let ny = (extent.y / cell_m).ceil() as f64 + 2.0;
    nx * ny
}

/// The smallest fine cell planned coarse-to-fine, m: with finer cells a map too large for one
/// grid is refused as before (the windows would be too large).
pub const MIN_FINE_CELL_M: f32 = 0.025;

/// Whether `map` at `cell_m` is planned coarse-to-fine: its grid exceeds [`MAX_CELLS`] and
/// `cell_m` is at least [`MIN_FINE_CELL_M`] (and finite, and the map's bounds finite).
pub fn needs_coarse(map: &Map, cell_m: f32) -> bool {
    let (min, max) = map.bounds();
    cell_m.is_finite()
        && cell_m >= MIN_FINE_CELL_M
        && min.is_finite()
        && max.is_finite()
        && grid_cells(map, cell_m) > MAX_CELLS as f64
}

/// The coarse cell for `map`: the smallest of [`COARSE_CELLS_M`] whose grid fits
/// [`COARSE_MAX_CELLS`], if any.
pub fn coarse_cell_m(map: &Map) -> Option<f32> {
    COARSE_CELLS_M
        .iter()
        .copied()
        .find(|c| grid_cells(map, *c) <= COARSE_MAX_CELLS as f64)
}

/// The conservative coarse field of `map` with cells of `cell_m`: a cell is free when its
/// centre is in the free space and no wall passes through it.
pub fn coarse_field(map: &Map, cell_m: f32) -> ClearanceField {
    let (min, max) = map.bounds();
    let extent = max - min;
    let nx = (extent.x / cell_m).ceil() as usize + 2;
    let ny = (extent.y / cell_m).ceil() as usize + 2;
    let origin = min - Vec2::splat(cell_m);
    ClearanceField::from_segments(map.wall_segments(), origin, cell_m, nx, ny, true)
}

/// The midpoint chain from `start` to `goal`, coarse-to-fine (see the module's documentation):
/// `coarse` is [`coarse_field`] of `map`, `fine_cell_m` the cell of the windows.
pub fn coarse_chain(
    map: &Map,
    coarse: &ClearanceField,
    walls: &WallIndex,
    fine_cell_m: f32,
    start: Vec2,
    goal: Vec2,
    cfg: &MidpointConfig,
) -> Result<MidpointChain> {
    cfg.validate()?;
    let c = cfg.min_clearance_m;
    check_point(map, walls, "box start", start, c)?;
    check_point(map, walls, "goal", goal, c)?;
    let unreachable = DecompError::Unreachable {
        sx: start.x,
        sy: start.y,
        gx: goal.x,
        gy: goal.y,
        clearance_m: c,
    };
    let segments = map.wall_segments();
    let mut blocked: Vec<bool> = Vec::new();
    let mut attempt = 0;
    let results = loop {
        let Some(route) = coarse_route(coarse, &blocked, start, goal, cfg) else {
            return Err(unreachable);
        };
        let cuts = cut_route(&route, walls, cfg.clearance_m.max(c) + 0.1);
        let results = plan_windows(map, walls, &segments, fine_cell_m, &route, &cuts, cfg);
        // A window with no way: the coarse route went through a gap too narrow for the fine
        // planner. Close the coarse cells around the gap and look for another route.
        let gap = match results.last() {
            Some(Err(DecompError::TooNarrow { x, y, .. })) => Some(Vec2::new(*x, *y)),
            _ => None,
        };
        match gap {
            Some(at) if attempt < MAX_REROUTES => {
                if blocked.is_empty() {
                    blocked = vec![false; coarse.width() * coarse.height()];
                }
                block_around(coarse, &mut blocked, at, GAP_BLOCK_M);
                attempt += 1;
            }
            _ => break results,
        }
    };
    let mut points: Vec<Vec2> = Vec::new();
    let mut clearance_m: Vec<f32> = Vec::new();
    for r in results {
        let chain = match r {
            Ok(chain) => chain,
            Err(e) => return Err(with_task(e, start, goal)),
        };
        let skip = usize::from(!points.is_empty());
        points.extend_from_slice(&chain.points[skip..]);
        clearance_m.extend_from_slice(&chain.clearance_m[skip..]);
    }
    let length_m = *arc_lengths(&points).last().unwrap_or(&0.0);
    Ok(MidpointChain {
        points,
        clearance_m,
        length_m,
    })
}

/// How many times a coarse route is replaced after a window found its gap too narrow.
pub const MAX_REROUTES: usize = 8;

/// The radius around a too-narrow gap whose coarse cells are closed before rerouting, m.
const GAP_BLOCK_M: f32 = 0.5;

/// Close the coarse cells whose centre is within `r` of `at`.
fn block_around(field: &ClearanceField, blocked: &mut [bool], at: Vec2, r: f32) {
    let h = field.cell_m();
    let k = (r / h).ceil() as usize + 1;
    let Some((cx, cy)) = field.cell_of(at) else {
        return;
    };
    let (nx, ny) = (field.width(), field.height());
    for iy in cy.saturating_sub(k)..=(cy + k).min(ny - 1) {
        for ix in cx.saturating_sub(k)..=(cx + k).min(nx - 1) {
            if (field.cell_center(ix, iy) - at).length() <= r {
                blocked[iy * nx + ix] = true;
            }
        }
    }
}

/// The fine chain of each stretch of `route` between consecutive `cuts`, each in its window
/// (retried once with a wider margin), on up to 8 threads: in order, up to the first failure
/// (the last element then).
fn plan_windows(
    map: &Map,
    walls: &WallIndex,
    segments: &[(Vec2, Vec2)],
    fine_cell_m: f32,
    route: &[Vec2],
    cuts: &[usize],
    cfg: &MidpointConfig,
) -> Vec<Result<MidpointChain>> {
    let (lo_map, hi_map) = map.bounds();
    let window_chain = |k: usize, margin: f32| -> Result<MidpointChain> {
        let (i, j) = (cuts[k], cuts[k + 1]);
        let (mut lo, mut hi) = (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY));
        for p in &route[i..=j] {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
        let lo = (lo - Vec2::splat(margin)).max(lo_map);
        let hi = (hi + Vec2::splat(margin)).min(hi_map);
        let h = fine_cell_m;
        let nx = ((hi.x - lo.x) / h).ceil() as usize + 2;
        let ny = ((hi.y - lo.y) / h).ceil() as usize + 2;
        if nx as f64 * ny as f64 > MAX_CELLS as f64 {
            return Err(DecompError::BadParameter {
                name: "cell_m".into(),
                value: h as f64,
                problem: format!(
                    "a window of {:.0} x {:.0} m of the coarse-to-fine plan needs more than \
                     {MAX_CELLS} cells of this size",
                    hi.x - lo.x,
                    hi.y - lo.y
                ),
            });
        }
        let origin = lo - Vec2::splat(h);
        let (y0, y1) = (origin.y, origin.y + ny as f32 * h);
        // Every segment spanning one of the window's rows (the even-odd rule needs those left
        // and right of the window too).
        let strip: Vec<(Vec2, Vec2)> = segments
            .iter()
            .filter(|(a, b)| a.y.max(b.y) >= y0 && a.y.min(b.y) <= y1)
            .copied()
            .collect();
        let field = ClearanceField::from_segments(strip, origin, h, nx, ny, false);
        midpoint_chain(map, &field, walls, route[i], route[j], cfg)
    };
    let plan_window = |k: usize| -> Result<MidpointChain> {
        window_chain(k, WINDOW_MARGIN_M).or_else(|_| window_chain(k, 3.0 * WINDOW_MARGIN_M))
    };
    let n = cuts.len() - 1;
    let threads = std::thread::available_parallelism()
        .map_or(1, |t| t.get())
        .clamp(1, 8)
        .min(n);
    // Workers take the windows in order and stop taking new ones after a failure, so every
    // window before the first failing one is planned (the outcome does not depend on timing).
    let next = AtomicUsize::new(0);
    let failed = AtomicBool::new(false);
    let mut results: Vec<Option<Result<MidpointChain>>> = (0..n).map(|_| None).collect();
    std::thread::scope(|s| {
        let workers: Vec<_> = (0..threads)
            .map(|_| {
                let (plan_window, next, failed) = (&plan_window, &next, &failed);
                s.spawn(move || {
                    let mut done = Vec::new();
                    while !failed.load(Ordering::SeqCst) {
                        let k = next.fetch_add(1, Ordering::SeqCst);
                        if k >= n {
                            break;
                        }
                        let r = plan_window(k);
                        if r.is_err() {
                            failed.store(true, Ordering::SeqCst);
                        }
                        done.push((k, r));
                    }
                    done
                })
            })
            .collect();
        for w in workers {
            for (k, r) in w.join().expect("a window's planner panicked") {
                results[k] = Some(r);
            }
        }
    });
    // In order, up to and including the first failure.
    let mut out = Vec::with_capacity(n);
    for r in results {
        let Some(r) = r else { break };
        let stop = r.is_err();
        out.push(r);
        if stop {
            break;
        }
    }
    out
}

/// A window's error restated for the whole task (its start and goal).
fn with_task(mut e: DecompError, start: Vec2, goal: Vec2) -> DecompError {
    if let DecompError::Unreachable { sx, sy, gx, gy, .. }
    | DecompError::TooNarrow { sx, sy, gx, gy, .. } = &mut e
    {
        (*sx, *sy, *gx, *gy) = (start.x, start.y, goal.x, goal.y);
    }
    e
}

/// Indices into `route` where it is cut: 0, then about every [`WINDOW_STRETCH_M`] the point
/// with the most clearance within a quarter stretch of the mark (only points keeping at least
/// `keep` m from the walls), and the last point.
fn cut_route(route: &[Vec2], walls: &WallIndex, keep: f32) -> Vec<usize> {
    let arc = arc_lengths(route);
    let total = *arc.last().unwrap_or(&0.0);
    let last = route.len() - 1;
    let mut cuts = vec![0usize];
    let mut mark = WINDOW_STRETCH_M;
    while mark < total - 0.5 * WINDOW_STRETCH_M {
        let q = 0.25 * WINDOW_STRETCH_M;
        let lo = arc
            .partition_point(|s| *s < mark - q)
            .max(cuts[cuts.len() - 1] + 1);
        let hi = arc.partition_point(|s| *s <= mark + q).min(last);
        let best = (lo..hi)
            .map(|i| (i, walls.distance(route[i])))
            .filter(|(_, d)| *d >= keep)
            .max_by(|a, b| a.1.total_cmp(&b.1).then(b.0.cmp(&a.0)));
        match best {
            Some((i, _)) => {
                cuts.push(i);
                mark = arc[i] + WINDOW_STRETCH_M;
            }
            None => mark += 0.5 * WINDOW_STRETCH_M,
        }
    }
    cuts.push(last);
    cuts
}

/// The weight of the coarse A*'s distance heuristic: above 1 the search is greedier (the route
/// may be up to this factor costlier than the best, in exchange for far fewer cells expanded on
/// a large floor; the route only guides the fine windows).
const HEURISTIC_WEIGHT: f32 = 2.0;

/// The coarse route from `start` to `goal`: weighted A* ([`HEURISTIC_WEIGHT`]), 8-connected, over the free cells of the coarse
/// field, with the fine planner's step cost; the start, the cell centres, the goal.
fn coarse_route(
    field: &ClearanceField,
    blocked: &[bool],
    start: Vec2,
    goal: Vec2,
    cfg: &MidpointConfig,
) -> Option<Vec<Vec2>> {
    let h = field.cell_m();
    let (nx, ny) = (field.width(), field.height());
    let clr = field.clearances();
    let free = field.free_cells();
    // A free cell's wall may be up to about 1.2 cells farther than its field value says; a cell
    // is passable when the fine planner might find the clearance there.
    let passable = |i: usize| {
        free[i]
            && clr[i] + 1.2 * h >= cfg.min_clearance_m
            && !blocked.get(i).copied().unwrap_or(false)
    };
    let (safe_t, comfort_t) = (cfg.min_clearance_m, cfg.clearance_m);
    let factor = |g: f32| {
        let g = g.max(0.5 * h);
        let spread = if cfg.comfort_clearance_m > 0.0 {
            1.0 + cfg.clearance_weight * (cfg.comfort_clearance_m / g - 1.0).max(0.0)
        } else {
            1.0
        };
        let tight = if g < comfort_t && comfort_t > safe_t {
            cfg.tight_weight * ((comfort_t - g) / (comfort_t - safe_t)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        spread + tight
    };
    // The passable cell nearest `p` within three cells.
    let anchor = |p: Vec2| -> Option<usize> {
        let (cx, cy) = field.cell_of(p)?;
        let mut best: Option<(f32, usize)> = None;
        for iy in cy.saturating_sub(3)..=(cy + 3).min(ny - 1) {
            for ix in cx.saturating_sub(3)..=(cx + 3).min(nx - 1) {
                let i = iy * nx + ix;
                let d = (field.cell_center(ix, iy) - p).length();
                if passable(i) && best.is_none_or(|(bd, _)| d < bd) {
                    best = Some((d, i));
                }
            }
        }
        best.map(|(_, i)| i)
    };
    let s = anchor(start)?;
    let t = anchor(goal)?;
    let centre = |i: usize| field.cell_center(i % nx, i / nx);
    let cells = grid_astar(
        field,
        passable,
        |_, _| true,
        |j| factor(clr[j]),
        |j| HEURISTIC_WEIGHT * (goal - centre(j)).length(),
        &[(s, 0.0)],
        Goal::Cell(t),
    )?;
    let mut route = Vec::with_capacity(cells.len() + 2);
    route.push(start);
    route.extend(cells.iter().map(|i| centre(*i)));
    route.push(goal);
    Some(route)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Polygon;

    #[test]
    fn the_coarse_field_keeps_walls_thinner_than_a_cell() {
        // A 4 cm wall across a 10 x 4 m room, off the cell centres of a 0.2 m grid.
        let mut m = Map::square(10.0);
        m.obstacles
            .push(Polygon::rect(Vec2::new(5.03, 0.3), Vec2::new(5.07, 9.7)));
        m.obstacle_names.push("thin".into());
        m.validate().expect("the test map is valid");
        let f = coarse_field(&m, 0.2);
        let (ix, _) = f.cell_of(Vec2::new(5.05, 5.0)).expect("on the grid");
        for y in [0.4f32, 2.0, 5.0, 9.6] {
            let (_, iy) = f.cell_of(Vec2::new(5.05, y)).expect("on the grid");
            assert!(!f.is_free_cell(ix, iy), "the thin wall vanished at y = {y}");
        }
        let (jx, jy) = f.cell_of(Vec2::new(2.0, 5.0)).expect("on the grid");
        assert!(f.is_free_cell(jx, jy), "the room is not free");
    }

    #[test]
    fn only_grids_over_the_budget_go_coarse() {
        let small = Map::square(100.0);
        assert!(!needs_coarse(&small, 0.05), "a 100 m square fits one grid");
        let big = Map::square(300.0);
        assert!(
            needs_coarse(&big, 0.05),
            "a 300 m square does not fit one grid"
        );
        assert!(
            !needs_coarse(&big, 0.01),
            "too fine a cell is refused as before"
        );
        assert_eq!(coarse_cell_m(&big), Some(0.125));
    }
}
