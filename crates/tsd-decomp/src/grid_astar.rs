//! The A* over the cells of a [`ClearanceField`] that both the fine midpoint planner
//! ([`crate::midpoints`]) and the coarse route ([`crate::coarse`]) use: 8-connected, a diagonal
//! step only where both cells beside it are passable too, a step into cell `j` costing its
//! length times the cost factor of `j`.

use std::cmp::Reverse;
use std::collections::{BinaryHeap, HashMap};

use crate::ClearanceField;

/// Where the search ends.
pub(crate) enum Goal<'a> {
    /// When this cell is taken from the open set.
    Cell(usize),
    /// At a node past the cells, entered from each cell of `links` at the length given there
    /// times that cell's cost factor, or straight from the start at cost `direct` (if any).
    Linked {
        links: &'a HashMap<usize, f32>,
        direct: Option<f32>,
    },
}

/// The steps to the 8 neighbours of a cell: the orthogonal ones first.
pub(crate) const STEPS: [(i64, i64); 8] = [
    (1, 0),
    (-1, 0),
    (0, 1),
    (0, -1),
    (1, 1),
    (1, -1),
    (-1, 1),
    (-1, -1),
];

/// The parent of a node reached from the start (a source cell, or the goal by `direct`).
const FROM_START: u32 = u32::MAX;

/// A* over the cells of `field` (indices `iy * width + ix`) that are `passable`, from the
/// `sources` (each a passable cell and the cost of reaching it from the start) to `goal`,
/// stepping from cell `i` to cell `j` only where `step_ok(i, j)`.
/// Entering cell `j` costs the step's length (a cell, or a cell times √2) times `factor(j)`;
/// `heuristic(j)` estimates the cost from cell `j` to the goal. Returns the cells of the
/// cheapest path in order, from a source to [`Goal::Cell`]'s cell or to the last cell before
/// [`Goal::Linked`]'s node (none when the direct edge is taken); `None` when the goal cannot
/// be reached.
pub(crate) fn grid_astar(
    field: &ClearanceField,
    passable: impl Fn(usize) -> bool,
    step_ok: impl Fn(usize, usize) -> bool,
    factor: impl Fn(usize) -> f32,
    heuristic: impl Fn(usize) -> f32,
    sources: &[(usize, f32)],
    goal: Goal<'_>,
) -> Option<Vec<usize>> {
    let h = field.cell_m();
    let (nx, ny) = (field.width(), field.height());
    let n = nx * ny;
    // Node `n` is the linked goal (after every cell).
    let (target, links, direct) = match goal {
        Goal::Cell(t) => (t, None, None),
        Goal::Linked { links, direct } => (n, Some(links), direct),
    };
    let mut g = vec![f32::INFINITY; n + 1];
    let mut parent = vec![FROM_START; n + 1];
    let mut closed = vec![false; n + 1];
    let mut heap: BinaryHeap<Reverse<(u32, u32)>> = BinaryHeap::new();
    // f32 bit patterns of non-negative floats sort like the floats.
    let key = |f: f32| f.max(0.0).to_bits();
    if let Some(d) = direct {
        g[n] = d;
        heap.push(Reverse((key(d), n as u32)));
    }
    for &(i, cost) in sources {
        if cost < g[i] {
            g[i] = cost;
            parent[i] = FROM_START;
            heap.push(Reverse((key(cost + heuristic(i)), i as u32)));
        }
    }
    let mut found = false;
    while let Some(Reverse((_, id))) = heap.pop() {
        let id = id as usize;
        if closed[id] {
            continue;
        }
        closed[id] = true;
        if id == target {
            found = true;
            break;
        }
        let (ix, iy) = ((id % nx) as i64, (id / nx) as i64);
        let gi = g[id];
        if let Some(&d) = links.and_then(|l| l.get(&id)) {
            let cost = gi + d * factor(id);
            if cost < g[n] {
                g[n] = cost;
                parent[n] = id as u32;
                heap.push(Reverse((key(cost), n as u32)));
            }
        }
        for (dx, dy) in STEPS {
            let (jx, jy) = (ix + dx, iy + dy);
            if jx < 0 || jy < 0 || jx >= nx as i64 || jy >= ny as i64 {
                continue;
            }
            let j = jy as usize * nx + jx as usize;
            if closed[j] || !passable(j) {
                continue;
            }
            let diagonal = dx != 0 && dy != 0;
            let corner_cut = diagonal
                && !(passable(iy as usize * nx + jx as usize)
                    && passable(jy as usize * nx + ix as usize));
            if corner_cut || !step_ok(id, j) {
                continue;
            }
            let len = if diagonal {
                h * std::f32::consts::SQRT_2
            } else {
                h
            };
            let cost = gi + len * factor(j);
            if cost < g[j] {
                g[j] = cost;
                parent[j] = id as u32;
                heap.push(Reverse((key(cost + heuristic(j)), j as u32)));
            }
        }
    }
    if !found {
        return None;
    }
    let mut cells = Vec::new();
    if target < n {
        cells.push(target);
    }
    let mut cur = target;
    while parent[cur] != FROM_START {
        cur = parent[cur] as usize;
        cells.push(cur);
    }
    cells.reverse();
    Some(cells)
}
