//! The free region of an occupancy grid: one 4-connected component of passable cells, cleaned
//! of SLAM noise (small obstacle specks filled) and of diagonal pinches, so that its cell
//! boundary is a set of disjoint simple rings.
//!
//! Cells are indexed `row * width + col` with row 0 at the bottom of the map. Cells outside the
//! grid count as obstacles.

/// Why no region could be built (the caller turns it into a [`crate::DecompError`]).
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum RegionError {
    /// The hint cell is not passable.
    HintBlocked,
    /// No cell of the grid is passable.
    NoFreeCells,
    /// The chosen component is smaller than the minimum free area.
    TooSmall {
        /// Its size, cells.
        cells: usize,
    },
}

/// The cleaned free region and what the cleaning did.
#[derive(Clone, Debug)]
pub(crate) struct RegionMask {
    /// Whether each cell is in the region.
    pub inside: Vec<bool>,
    /// Cells in the region.
    pub cells: usize,
    /// Obstacle specks filled as free.
    pub filled_specks: usize,
    /// Each filled speck: its cell count and the mean of its cells' (col, row).
    pub specks: Vec<(usize, [f64; 2])>,
    /// Region cells given up to remove diagonal pinches or left disconnected by that.
    pub removed_cells: usize,
}

/// Labels of the 4-connected components of `mask` (0 outside the mask, components from 1,
/// numbered in the raster order of their first cell) and their sizes (`sizes[label]`,
/// `sizes[0] == 0`).
///
/// Two passes over horizontal runs of mask cells: runs overlapping a run of the row below are
/// joined (union-find over runs, the root the earliest run), then each component is numbered
/// at its first run. Sequential in memory, no per-cell division: a 10,000 × 10,000 grid takes
/// well under a second.
pub(crate) fn label4(mask: &[bool], w: usize, h: usize) -> (Vec<u32>, Vec<usize>) {
    // Runs of each row: (start column, end column), and where each row's runs begin.
    let mut runs: Vec<(u32, u32)> = Vec::new();
    let mut row_start: Vec<usize> = Vec::with_capacity(h + 1);
    for r in 0..h {
        row_start.push(runs.len());
        let row = &mask[r * w..(r + 1) * w];
        let mut c = 0;
        while c < w {
            if row[c] {
                let c0 = c;
                while c < w && row[c] {
                    c += 1;
                }
                runs.push((c0 as u32, c as u32));
            } else {
                c += 1;
            }
        }
    }
    row_start.push(runs.len());
    let mut parent: Vec<u32> = (0..runs.len() as u32).collect();
    fn find(parent: &mut [u32], mut i: u32) -> u32 {
        while parent[i as usize] != i {
            let p = parent[i as usize];
            parent[i as usize] = parent[p as usize];
            i = p;
        }
        i
    }
    for r in 1..h {
        let (below, here) = (
            row_start[r - 1]..row_start[r],
            row_start[r]..row_start[r + 1],
        );
        let (mut i, mut j) = (below.start, here.start);
        while i < below.end && j < here.end {
            let ((b0, b1), (h0, h1)) = (runs[i], runs[j]);
            if b0 < h1 && h0 < b1 {
                let (x, y) = (find(&mut parent, i as u32), find(&mut parent, j as u32));
                if x != y {
                    let (lo, hi) = (x.min(y), x.max(y));
                    parent[hi as usize] = lo;
                }
            }
            if b1 < h1 {
                i += 1;
            } else {
                j += 1;
            }
        }
    }
    // A component's root is its earliest run, so numbering roots in run order numbers the
    // components in the raster order of their first cell.
    let mut label_of = vec![0u32; runs.len()];
    let mut sizes = vec![0usize];
    let mut labels = vec![0u32; w * h];
    for r in 0..h {
        for k in row_start[r]..row_start[r + 1] {
            let root = find(&mut parent, k as u32) as usize;
            if root == k {
                label_of[k] = sizes.len() as u32;
                sizes.push(0);
            } else {
                label_of[k] = label_of[root];
            }
            let (c0, c1) = runs[k];
            let l = label_of[k];
            sizes[l as usize] += (c1 - c0) as usize;
            labels[r * w + c0 as usize..r * w + c1 as usize].fill(l);
        }
    }
    (labels, sizes)
}

/// Fill every 8-connected component of non-region cells that does not reach the grid's border
/// (a hole) and has fewer than `min_cells` cells. Returns each hole filled: its cell count and
/// the mean (col, row) of its cells.
fn fill_small_holes(
    inside: &mut [bool],
    w: usize,
    h: usize,
    min_cells: usize,
) -> Vec<(usize, [f64; 2])> {
    let mut filled = Vec::new();
    if min_cells == 0 {
        return filled;
    }
    let mut seen = vec![false; w * h];
    let mut stack: Vec<usize> = Vec::new();
    let mut members: Vec<usize> = Vec::new();
    for seed in 0..w * h {
        if inside[seed] || seen[seed] {
            continue;
        }
        seen[seed] = true;
        stack.push(seed);
        members.clear();
        let mut touches_border = false;
        while let Some(i) = stack.pop() {
            members.push(i);
            let (c, r) = ((i % w) as isize, (i / w) as isize);
            for dr in -1isize..=1 {
                for dc in -1isize..=1 {
                    if dr == 0 && dc == 0 {
                        continue;
                    }
                    let (cc, rr) = (c + dc, r + dr);
                    if cc < 0 || rr < 0 || cc >= w as isize || rr >= h as isize {
                        touches_border = true;
                        continue;
                    }
                    let j = rr as usize * w + cc as usize;
                    if !inside[j] && !seen[j] {
                        seen[j] = true;
                        stack.push(j);
                    }
                }
            }
        }
        if !touches_border && members.len() < min_cells {
            let (mut sc, mut sr) = (0.0f64, 0.0f64);
            for &i in &members {
                inside[i] = true;
                sc += (i % w) as f64;
                sr += (i / w) as f64;
            }
            let n = members.len() as f64;
            filled.push((members.len(), [sc / n, sr / n]));
        }
    }
    filled
}

/// Remove diagonal pinches: 2 × 2 blocks whose region cells touch only at a corner. Each is
/// resolved by taking one of the two region cells out (never `keep`, when possible). Returns
/// the number of cells taken out.
fn remove_pinches(inside: &mut [bool], w: usize, h: usize, keep: Option<usize>) -> usize {
    if w < 2 || h < 2 {
        return 0;
    }
    // Blocks are named by their lower-left cell; a change re-examines the blocks around it.
    let mut removed = 0;
    let mut work: Vec<usize> = Vec::new();
    let mut fix = |b: usize, inside: &mut [bool], work: &mut Vec<usize>| {
        let (a, bb, cc, d) = (b, b + 1, b + w, b + w + 1);
        let candidates = if inside[a] && inside[d] && !inside[bb] && !inside[cc] {
            [a, d]
        } else if inside[bb] && inside[cc] && !inside[a] && !inside[d] {
            [bb, cc]
        } else {
            return;
        };
        let victim = if Some(candidates[0]) == keep {
            candidates[1]
        } else {
            candidates[0]
        };
        inside[victim] = false;
        removed += 1;
        let (c, r) = (victim % w, victim / w);
        for rr in r.saturating_sub(1)..=r.min(h - 2) {
            for c2 in c.saturating_sub(1)..=c.min(w - 2) {
                work.push(rr * w + c2);
            }
        }
    };
    for r in 0..h - 1 {
        for c in 0..w - 1 {
            fix(r * w + c, inside, &mut work);
            while let Some(b) = work.pop() {
                fix(b, inside, &mut work);
            }
        }
    }
    removed
}

/// Build the cleaned region from the passable cells.
///
/// The component containing `hint` (a cell index) is chosen, else the largest; it must have at
/// least `min_free_cells` cells. Holes smaller than `min_obstacle_cells` are filled, diagonal
/// pinches are removed and the component is taken again, so that the result is 4-connected and
/// pinch-free.
pub(crate) fn build_region(
    passable: &[bool],
    w: usize,
    h: usize,
    hint: Option<usize>,
    min_free_cells: usize,
    min_obstacle_cells: usize,
) -> Result<RegionMask, RegionError> {
    let (labels, sizes) = label4(passable, w, h);
    let chosen = match hint {
        Some(i) => match labels.get(i) {
            Some(&l) if l != 0 => l,
            _ => return Err(RegionError::HintBlocked),
        },
        None => match (1..sizes.len()).max_by_key(|&l| (sizes[l], std::cmp::Reverse(l))) {
            Some(l) => l as u32,
            None => return Err(RegionError::NoFreeCells),
        },
    };
    let chosen_size = sizes[chosen as usize];
    if chosen_size < min_free_cells.max(1) {
        return Err(RegionError::TooSmall { cells: chosen_size });
    }
    let mut inside: Vec<bool> = labels.iter().map(|&l| l == chosen).collect();
    drop(labels);
    let specks = fill_small_holes(&mut inside, w, h, min_obstacle_cells);
    let filled_specks = specks.len();
    let mut removed_cells = remove_pinches(&mut inside, w, h, hint);
    // Taking cells out may have cut the region: keep one component again (this cannot create
    // new pinches, since a cut-off cell never shares an edge with a kept one).
    let (labels, sizes) = label4(&inside, w, h);
    let keep = hint
        .map(|i| labels[i])
        .filter(|&l| l != 0)
        .or_else(|| {
            (1..sizes.len())
                .max_by_key(|&l| (sizes[l], std::cmp::Reverse(l)))
                .map(|l| l as u32)
        })
        .ok_or(RegionError::TooSmall { cells: 0 })?;
    let mut cells = 0;
    for (flag, &l) in inside.iter_mut().zip(&labels) {
        if *flag && l != keep {
            *flag = false;
            removed_cells += 1;
        }
        cells += usize::from(*flag);
    }
    Ok(RegionMask {
        inside,
        cells,
        filled_specks,
        specks,
        removed_cells,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The flood fill `label4` replaced: the oracle of its test.
    fn label4_flood(mask: &[bool], w: usize, h: usize) -> (Vec<u32>, Vec<usize>) {
        let mut labels = vec![0u32; w * h];
        let mut sizes = vec![0usize];
        let mut stack: Vec<usize> = Vec::new();
        for seed in 0..w * h {
            if !mask[seed] || labels[seed] != 0 {
                continue;
            }
            let label = sizes.len() as u32;
            let mut size = 0;
            labels[seed] = label;
            stack.push(seed);
            while let Some(i) = stack.pop() {
                size += 1;
                let (c, r) = (i % w, i / w);
                let mut visit = |j: usize| {
                    if mask[j] && labels[j] == 0 {
                        labels[j] = label;
                        stack.push(j);
                    }
                };
                if c > 0 {
                    visit(i - 1);
                }
                if c + 1 < w {
                    visit(i + 1);
                }
                if r > 0 {
                    visit(i - w);
                }
                if r + 1 < h {
                    visit(i + w);
                }
            }
            sizes.push(size);
        }
        (labels, sizes)
    }

    #[test]
    fn run_labelling_matches_the_flood_fill_on_random_masks() {
        let mut state = 99u64;
        for case in 0..300 {
            let (w, h) = (1 + case % 37, 1 + (case * 7) % 29);
            let density = 30 + (case % 5) * 15;
            let m: Vec<bool> = (0..w * h)
                .map(|_| {
                    state = state
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    ((state >> 33) % 100) < density as u64
                })
                .collect();
            assert_eq!(
                label4(&m, w, h),
                label4_flood(&m, w, h),
                "case {case}: {w} x {h}"
            );
        }
    }

    fn mask(rows: &[&str]) -> (Vec<bool>, usize, usize) {
        // Rows are given top first, as in an image; the mask is bottom row first.
        let h = rows.len();
        let w = rows[0].len();
        let mut m = vec![false; w * h];
        for (i, row) in rows.iter().enumerate() {
            for (c, ch) in row.chars().enumerate() {
                m[(h - 1 - i) * w + c] = ch == '.';
            }
        }
        (m, w, h)
    }

    #[test]
    fn largest_component_is_chosen_without_a_hint() {
        let (m, w, h) = mask(&["..#...", "..#...", "..#..."]);
        let r = build_region(&m, w, h, None, 1, 0).expect("region");
        assert_eq!(r.cells, 9, "the 3 x 3 part is larger than the 2 x 3 part");
        assert!(!r.inside[0], "the left part is not chosen");
    }

    #[test]
    fn hint_selects_its_component_and_a_blocked_hint_is_an_error() {
        let (m, w, h) = mask(&["..#...", "..#...", "..#..."]);
        let r = build_region(&m, w, h, Some(0), 1, 0).expect("region");
        assert_eq!(r.cells, 6);
        assert_eq!(
            build_region(&m, w, h, Some(2), 1, 0).unwrap_err(),
            RegionError::HintBlocked
        );
    }

    #[test]
    fn small_specks_are_filled_and_large_holes_kept() {
        let (m, w, h) = mask(&[".......", ".#.....", ".....##", ".....##", "......."]);
        let r = build_region(&m, w, h, None, 1, 2).expect("region");
        assert_eq!(r.filled_specks, 1, "only the 1-cell speck is filled");
        assert_eq!(r.cells, 35 - 4, "the 2 x 2 hole stays an obstacle");
    }

    #[test]
    fn diagonal_pinches_are_removed() {
        let (m, w, h) = mask(&["....", "..#.", ".#..", "...."]);
        let r = build_region(&m, w, h, None, 1, 0).expect("region");
        assert!(r.removed_cells >= 1, "a pinch was resolved");
        for rr in 0..h - 1 {
            for c in 0..w - 1 {
                let b = rr * w + c;
                let (a, bb, cc, d) = (
                    r.inside[b],
                    r.inside[b + 1],
                    r.inside[b + w],
                    r.inside[b + w + 1],
                );
                assert!(
                    !((a && d && !bb && !cc) || (bb && cc && !a && !d)),
                    "pinch left at block ({c}, {rr})"
                );
            }
        }
    }

    #[test]
    fn a_too_small_region_is_refused() {
        let (m, w, h) = mask(&["##", "#."]);
        assert_eq!(
            build_region(&m, w, h, None, 2, 0).unwrap_err(),
            RegionError::TooSmall { cells: 1 }
        );
        let none = vec![false; 4];
        assert_eq!(
            build_region(&none, 2, 2, None, 1, 0).unwrap_err(),
            RegionError::NoFreeCells
        );
    }
}
