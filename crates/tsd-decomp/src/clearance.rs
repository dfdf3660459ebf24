//! The clearance field: the free space rasterised on a square grid and, for every free cell,
//! the Euclidean distance from its centre to the nearest wall; plus [`WallIndex`], an exact
//! distance-to-walls query accelerated by a bucket grid.
//!
//! Rasterising is a scanline fill of all the map's rings at once (even-odd rule: the boundary
//! and the obstacles together), so it costs `rows × edges`, not `cells × edges`. The distance
//! transform is the exact separable squared EDT of Felzenszwalb and Huttenlocher (2012): one 1D
//! pass along the columns, one along the rows.
//!
//! Accuracy: the transform measures the distance to the nearest *occupied cell centre*, `E`,
//! which overestimates the true distance `D` to the wall by at most about one cell; the field
//! stores `E − cell/2`, which is within `[−cell/2, +cell]` of `D` (for walls at least one cell
//! thick). Code that needs a guarantee uses [`WallIndex`] on the real polygons.

use crate::{DecompError, Map, Result, Vec2};

/// The default grid cell, m.
pub const DEFAULT_CELL_M: f32 = 0.05;

/// The largest grid [`ClearanceField::new`] accepts, in cells (about 200 MB of working memory).
pub const MAX_CELLS: usize = 16_000_000;

/// The free space of a map on a grid, with the distance to the nearest wall at each free cell.
///
/// Cells are indexed `(ix, iy)`, `ix` along x; cell `(ix, iy)` covers
/// `origin + [ix, ix + 1) × cell_m` in x and likewise in y, and its centre is
/// [`ClearanceField::cell_center`]. A one-cell border of occupied cells surrounds the map.
#[derive(Clone, Debug)]
pub struct ClearanceField {
    origin: Vec2,
    cell_m: f32,
    nx: usize,
    ny: usize,
    free: Vec<bool>,
    clearance: Vec<f32>,
}

impl ClearanceField {
    /// Rasterise `map` with square cells of side `cell_m` and compute the distance transform.
    ///
    /// Errors: `cell_m` not finite or not positive, or a grid larger than [`MAX_CELLS`]
    /// ([`DecompError::BadParameter`] named `cell_m`).
    pub fn new(map: &Map, cell_m: f32) -> Result<ClearanceField> {
        let bad = |problem: String| DecompError::BadParameter {
            name: "cell_m".into(),
            value: cell_m as f64,
            problem,
        };
        if !cell_m.is_finite() || cell_m <= 0.0 {
            return Err(bad("the grid cell must be a positive finite length".into()));
        }
        let (min, max) = map.bounds();
        if !min.is_finite() || !max.is_finite() {
            return Err(bad("the map's bounds are not finite".into()));
        }
        let extent = max - min;
        let nx_f = (extent.x / cell_m).ceil() as f64 + 2.0;
        let ny_f = (extent.y / cell_m).ceil() as f64 + 2.0;
        if nx_f * ny_f > MAX_CELLS as f64 {
            return Err(bad(format!(
                "a {:.0} x {:.0} m map needs {:.0} cells of this size, more than {MAX_CELLS}",
                extent.x,
                extent.y,
                nx_f * ny_f
            )));
        }
        let (nx, ny) = (nx_f as usize, ny_f as usize);
        let origin = min - Vec2::splat(cell_m);
        let free = rasterise(map.wall_segments(), origin, cell_m, nx, ny);
        let clearance = distance_transform(&free, nx, ny, cell_m);
        Ok(ClearanceField {
            origin,
            cell_m,
            nx,
            ny,
            free,
            clearance,
        })
    }

    /// The field of the `nx × ny` cells of side `cell_m` from `origin` (a window of a map),
    /// rasterised from the map's wall segments `segments` (for the even-odd rule every segment
    /// that spans one of the window's rows, wherever it is in x). The window's outermost cells
    /// are occupied, so the window's edge acts as a wall. With `conservative`, every cell a
    /// segment passes through is occupied as well (so that walls thinner than a cell still
    /// block; used for the coarse raster of [`crate::coarse`]).
    pub(crate) fn from_segments(
        segments: Vec<(Vec2, Vec2)>,
        origin: Vec2,
        cell_m: f32,
        nx: usize,
        ny: usize,
        conservative: bool,
    ) -> ClearanceField {
        let mark: Vec<(Vec2, Vec2)> = if conservative {
            segments.clone()
        } else {
            Vec::new()
        };
        let mut free = rasterise(segments, origin, cell_m, nx, ny);
        for (a, b) in mark {
            mark_segment(&mut free, origin, cell_m, nx, ny, a, b);
        }
        if nx > 0 && ny > 0 {
            free[..nx].fill(false);
            free[(ny - 1) * nx..].fill(false);
            for iy in 0..ny {
                free[iy * nx] = false;
                free[iy * nx + nx - 1] = false;
            }
        }
        let clearance = distance_transform(&free, nx, ny, cell_m);
        ClearanceField {
            origin,
            cell_m,
            nx,
            ny,
            free,
            clearance,
        }
    }

    /// The side of a cell, m.
    pub fn cell_m(&self) -> f32 {
        self.cell_m
    }

    /// The grid's lower-left corner (the corner of cell `(0, 0)`), m.
    pub fn origin(&self) -> Vec2 {
        self.origin
    }

    /// Number of cells along x.
    pub fn width(&self) -> usize {
        self.nx
    }

    /// Number of cells along y.
    pub fn height(&self) -> usize {
        self.ny
    }

    /// The centre of cell `(ix, iy)`, m.
    pub fn cell_center(&self, ix: usize, iy: usize) -> Vec2 {
        self.origin + Vec2::new(ix as f32 + 0.5, iy as f32 + 0.5) * self.cell_m
    }

    /// The cell containing `p`, if `p` is on the grid.
    pub fn cell_of(&self, p: Vec2) -> Option<(usize, usize)> {
        let q = (p - self.origin) / self.cell_m;
        if !(q.x >= 0.0 && q.y >= 0.0) {
            return None;
        }
        let (ix, iy) = (q.x as usize, q.y as usize);
        (ix < self.nx && iy < self.ny).then_some((ix, iy))
    }

    /// Whether the centre of cell `(ix, iy)` is in the free space (false off the grid).
    pub fn is_free_cell(&self, ix: usize, iy: usize) -> bool {
        ix < self.nx && iy < self.ny && self.free[iy * self.nx + ix]
    }

    /// The clearance of cell `(ix, iy)`, m: 0 for occupied cells and off the grid.
    pub fn cell_clearance(&self, ix: usize, iy: usize) -> f32 {
        if ix < self.nx && iy < self.ny {
            self.clearance[iy * self.nx + ix]
        } else {
            0.0
        }
    }

    /// All cell clearances, row-major (`iy * width + ix`), m.
    pub fn clearances(&self) -> &[f32] {
        &self.clearance
    }

    /// All cells' free flags, row-major (`iy * width + ix`).
    pub fn free_cells(&self) -> &[bool] {
        &self.free
    }

    /// The clearance at `p`, m: bilinear interpolation between the four nearest cell centres
    /// (occupied cells count as 0), 0 off the grid.
    pub fn distance_at(&self, p: Vec2) -> f32 {
        let q = (p - self.origin) / self.cell_m - Vec2::splat(0.5);
        if !(q.x >= 0.0 && q.y >= 0.0) {
            return 0.0;
        }
        let (ix, iy) = (q.x as usize, q.y as usize);
        if ix + 1 >= self.nx || iy + 1 >= self.ny {
            return 0.0;
        }
        let (fx, fy) = (q.x - ix as f32, q.y - iy as f32);
        let at = |x: usize, y: usize| self.clearance[y * self.nx + x];
        let bottom = at(ix, iy) * (1.0 - fx) + at(ix + 1, iy) * fx;
        let top = at(ix, iy + 1) * (1.0 - fx) + at(ix + 1, iy + 1) * fx;
        bottom * (1.0 - fy) + top * fy
    }

    /// Number of free cells.
    pub fn free_count(&self) -> usize {
        self.free.iter().filter(|f| **f).count()
    }
}

/// Scanline fill: a cell is free when its centre is inside an odd number of the map's rings.
fn rasterise(
    mut edges: Vec<(Vec2, Vec2)>,
    origin: Vec2,
    cell: f32,
    nx: usize,
    ny: usize,
) -> Vec<bool> {
    let mut free = vec![false; nx * ny];
    // Horizontal edges never cross a scanline.
    edges.retain(|(a, b)| a.y != b.y);
    // Sort by lower end so each row only looks at edges that can reach it.
    edges.sort_by(|a, b| a.0.y.min(a.1.y).total_cmp(&b.0.y.min(b.1.y)));
    let mut active: Vec<(Vec2, Vec2)> = Vec::new();
    let mut next = 0;
    let mut xs: Vec<f32> = Vec::new();
    for iy in 0..ny {
        let y = origin.y + (iy as f32 + 0.5) * cell;
        while next < edges.len() && edges[next].0.y.min(edges[next].1.y) <= y {
            active.push(edges[next]);
            next += 1;
        }
        active.retain(|(a, b)| a.y.max(b.y) > y);
        xs.clear();
        for (a, b) in &active {
            // Half-open rule: an edge counts when y is in [min y, max y).
            if (a.y > y) != (b.y > y) {
                xs.push(a.x + (y - a.y) * (b.x - a.x) / (b.y - a.y));
            }
        }
        xs.sort_by(f32::total_cmp);
        let row = &mut free[iy * nx..(iy + 1) * nx];
        for pair in xs.chunks_exact(2) {
            // Cells whose centre x = origin + (ix + 0.5) cell lies in [x0, x1).
            let lo = ((pair[0] - origin.x) / cell - 0.5).ceil().max(0.0) as usize;
            let hi = ((pair[1] - origin.x) / cell - 0.5)
                .ceil()
                .clamp(0.0, nx as f32) as usize;
            if lo < hi {
                row[lo..hi].fill(true);
            }
        }
    }
    free
}

/// Mark every cell that the segment `a → b` passes through (or touches) as occupied: the cells
/// of the segment's bounding box that its line meets (separating axes: the box's two, then the
/// line's normal).
fn mark_segment(
    free: &mut [bool],
    origin: Vec2,
    cell: f32,
    nx: usize,
    ny: usize,
    a: Vec2,
    b: Vec2,
) {
    let lo = ((a.min(b) - origin) / cell).floor();
    let hi = ((a.max(b) - origin) / cell).floor();
    if hi.x < 0.0 || hi.y < 0.0 || lo.x >= nx as f32 || lo.y >= ny as f32 {
        return;
    }
    let (x0, y0) = (lo.x.max(0.0) as usize, lo.y.max(0.0) as usize);
    let (x1, y1) = ((hi.x as usize).min(nx - 1), (hi.y as usize).min(ny - 1));
    let d = b - a;
    // A cell is touched when its corners are not all strictly on one side of the line.
    let n = Vec2::new(-d.y, d.x);
    let half = 0.5 * cell * (n.x.abs() + n.y.abs());
    for iy in y0..=y1 {
        for ix in x0..=x1 {
            let c = origin + Vec2::new(ix as f32 + 0.5, iy as f32 + 0.5) * cell;
            if (n.dot(c - a)).abs() <= half {
                free[iy * nx + ix] = false;
            }
        }
    }
}

/// Exact Euclidean distance from each free cell centre to the nearest occupied cell centre,
/// minus half a cell; 0 for occupied cells.
fn distance_transform(free: &[bool], nx: usize, ny: usize, cell: f32) -> Vec<f32> {
    const FAR: f64 = 1e30;
    // Column pass: squared 1D distance to the nearest occupied cell in the column, by two sweeps
    // (the border is occupied, so every column has one).
    let mut d2 = vec![0.0f64; nx * ny];
    let mut col = vec![0.0f64; ny];
    for ix in 0..nx {
        let mut last: Option<usize> = None;
        for (iy, c) in col.iter_mut().enumerate() {
            if !free[iy * nx + ix] {
                last = Some(iy);
            }
            *c = last.map_or(FAR, |l| (iy - l) as f64);
        }
        let mut last: Option<usize> = None;
        for iy in (0..ny).rev() {
            if !free[iy * nx + ix] {
                last = Some(iy);
            }
            if let Some(l) = last {
                col[iy] = col[iy].min((l - iy) as f64);
            }
            let c = col[iy];
            d2[iy * nx + ix] = if c >= FAR { FAR } else { c * c };
        }
    }
    // Row pass: lower envelope of parabolas.
    let mut out = vec![0.0f32; nx * ny];
    let mut f = vec![0.0f64; nx];
    let mut v = vec![0usize; nx];
    let mut z = vec![0.0f64; nx + 1];
    for iy in 0..ny {
        f.copy_from_slice(&d2[iy * nx..(iy + 1) * nx]);
        let row = &mut out[iy * nx..(iy + 1) * nx];
        edt_1d(&f, &mut v, &mut z, row);
        for (ix, r) in row.iter_mut().enumerate() {
            *r = if free[iy * nx + ix] {
                (r.sqrt() * cell - 0.5 * cell).max(0.0)
            } else {
                0.0
            };
        }
    }
    out
}

/// Felzenszwalb–Huttenlocher 1D squared distance transform of the sampled function `f`
/// (finite values), written to `out` (squared distances, in cells²).
fn edt_1d(f: &[f64], v: &mut [usize], z: &mut [f64], out: &mut [f32]) {
    let n = f.len();
    if n == 0 {
        return;
    }
    let mut k = 0usize;
    v[0] = 0;
    z[0] = f64::NEG_INFINITY;
    z[1] = f64::INFINITY;
    for q in 1..n {
        let qf = q as f64;
        loop {
            let p = v[k] as f64;
            let s = ((f[q] + qf * qf) - (f[v[k]] + p * p)) / (2.0 * qf - 2.0 * p);
            if s <= z[k] && k > 0 {
                k -= 1;
            } else {
                k += 1;
                v[k] = q;
                z[k] = s;
                z[k + 1] = f64::INFINITY;
                break;
            }
        }
    }
    k = 0;
    for (q, o) in out.iter_mut().enumerate() {
        let qf = q as f64;
        while z[k + 1] < qf {
            k += 1;
        }
        let p = v[k] as f64;
        *o = ((qf - p) * (qf - p) + f[v[k]]) as f32;
    }
}

/// Exact distances to a map's walls (its polygons' edges), using a bucket grid over the
/// segments so that a query only looks at the walls near the point.
#[derive(Clone, Debug)]
pub struct WallIndex {
    origin: Vec2,
    bucket_m: f32,
    nx: usize,
    ny: usize,
    segments: Vec<(Vec2, Vec2)>,
    /// For bucket `b`, `cells[starts[b]..starts[b + 1]]` are its segment indices.
    starts: Vec<u32>,
    cells: Vec<u32>,
}

/// Per-bucket lists of indices laid end to end: `(starts, cells)`, bucket `b`'s list being
/// `cells[starts[b]..starts[b + 1]]`.
pub(crate) fn flatten_buckets(lists: &[Vec<u32>]) -> (Vec<u32>, Vec<u32>) {
    let mut starts = Vec::with_capacity(lists.len() + 1);
    let mut cells = Vec::with_capacity(lists.iter().map(Vec::len).sum());
    starts.push(0);
    for l in lists {
        cells.extend_from_slice(l);
        starts.push(cells.len() as u32);
    }
    (starts, cells)
}

impl WallIndex {
    /// Index the wall segments of `map` with buckets of about 1 m (fewer for huge maps).
    pub fn new(map: &Map) -> WallIndex {
        let segments = map.wall_segments();
        let (min, max) = map.bounds();
        let extent = (max - min).max(Vec2::splat(1e-3));
        // About 1 m buckets, at most 1024 along a side.
        let bucket_m = 1.0f32.max(extent.x.max(extent.y) / 1024.0);
        let nx = (extent.x / bucket_m).ceil() as usize + 1;
        let ny = (extent.y / bucket_m).ceil() as usize + 1;
        let origin = min;
        let mut lists: Vec<Vec<u32>> = vec![Vec::new(); nx * ny];
        for (i, (a, b)) in segments.iter().enumerate() {
            let lo = ((a.min(*b) - origin) / bucket_m).floor();
            let hi = ((a.max(*b) - origin) / bucket_m).floor();
            let (x0, y0) = (lo.x.max(0.0) as usize, lo.y.max(0.0) as usize);
            let (x1, y1) = (
                (hi.x.max(0.0) as usize).min(nx - 1),
                (hi.y.max(0.0) as usize).min(ny - 1),
            );
            for by in y0..=y1 {
                for bx in x0..=x1 {
                    // Only buckets the segment actually passes near.
                    let c = origin + Vec2::new(bx as f32 + 0.5, by as f32 + 0.5) * bucket_m;
                    if crate::geometry::point_segment_distance(c, *a, *b)
                        <= bucket_m * std::f32::consts::FRAC_1_SQRT_2 + 1e-4
                    {
                        lists[by * nx + bx].push(i as u32);
                    }
                }
            }
        }
        let (starts, cells) = flatten_buckets(&lists);
        WallIndex {
            origin,
            bucket_m,
            nx,
            ny,
            segments,
            starts,
            cells,
        }
    }

    /// The exact distance from `p` to the nearest wall segment, m.
    pub fn distance(&self, p: Vec2) -> f32 {
        if self.segments.is_empty() || !p.is_finite() {
            return f32::INFINITY;
        }
        let q = (p - self.origin) / self.bucket_m;
        let (cx, cy) = (q.x.floor() as i64, q.y.floor() as i64);
        let max_ring = self.nx.max(self.ny) as i64 + 1;
        let inside = cx >= 0 && cy >= 0 && (cx as usize) < self.nx && (cy as usize) < self.ny;
        if !inside {
            return self.brute_force(p);
        }
        let mut best = f32::INFINITY;
        for ring in 0..=max_ring {
            // Everything in rings beyond `ring` is at least `ring * bucket` away... minus the
            // offset of p inside its own bucket, hence the `ring - 1`.
            if best <= (ring - 1).max(0) as f32 * self.bucket_m {
                break;
            }
            for by in (cy - ring)..=(cy + ring) {
                for bx in (cx - ring)..=(cx + ring) {
                    if (by - cy).abs() != ring && (bx - cx).abs() != ring {
                        continue;
                    }
                    if bx < 0 || by < 0 || bx as usize >= self.nx || by as usize >= self.ny {
                        continue;
                    }
                    let b = by as usize * self.nx + bx as usize;
                    let (s, e) = (self.starts[b] as usize, self.starts[b + 1] as usize);
                    for &i in &self.cells[s..e] {
                        let (a, c) = self.segments[i as usize];
                        best = best.min(crate::geometry::point_segment_distance(p, a, c));
                    }
                }
            }
        }
        best
    }

    /// Whether `p` is at least `r` from every wall (exact, but only looks within `r`).
    pub fn clear_of(&self, p: Vec2, r: f32) -> bool {
        if !p.is_finite() {
            return false;
        }
        let lo = ((p - Vec2::splat(r) - self.origin) / self.bucket_m).floor();
        let hi = ((p + Vec2::splat(r) - self.origin) / self.bucket_m).floor();
        if lo.x < 0.0 || lo.y < 0.0 || hi.x >= self.nx as f32 || hi.y >= self.ny as f32 {
            return self.brute_force(p) >= r;
        }
        for by in lo.y as usize..=hi.y as usize {
            for bx in lo.x as usize..=hi.x as usize {
                let b = by * self.nx + bx;
                let (s, e) = (self.starts[b] as usize, self.starts[b + 1] as usize);
                for &i in &self.cells[s..e] {
                    let (a, c) = self.segments[i as usize];
                    if crate::geometry::point_segment_distance(p, a, c) < r {
                        return false;
                    }
                }
            }
        }
        true
    }

    fn brute_force(&self, p: Vec2) -> f32 {
        self.segments
            .iter()
            .map(|(a, b)| crate::geometry::point_segment_distance(p, *a, *b))
            .fold(f32::INFINITY, f32::min)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Polygon;

    fn room_with_pillar() -> Map {
        let mut m = Map::square(6.0);
        m.obstacles
            .push(Polygon::rect(Vec2::new(2.5, 2.5), Vec2::new(3.5, 3.5)));
        m.obstacle_names.push("pillar".into());
        m.validate().expect("the test room is valid");
        m
    }

    #[test]
    fn edt_1d_matches_brute_force_on_a_sampled_function() {
        let f = [0.0, 1e30, 1e30, 4.0, 1e30, 0.0, 1e30, 1e30, 1e30, 2.0];
        let mut v = vec![0; f.len()];
        let mut z = vec![0.0; f.len() + 1];
        let mut out = vec![0.0f32; f.len()];
        edt_1d(&f, &mut v, &mut z, &mut out);
        for (q, o) in out.iter().enumerate() {
            let brute = f
                .iter()
                .enumerate()
                .map(|(p, fp)| (q as f64 - p as f64).powi(2) + fp)
                .fold(f64::INFINITY, f64::min);
            assert!(
                (*o as f64 - brute).abs() < 1e-6,
                "edt at {q} is {o}, brute force says {brute}"
            );
        }
    }

    #[test]
    fn field_marks_the_room_free_and_the_pillar_occupied() {
        let m = room_with_pillar();
        let f = ClearanceField::new(&m, 0.05).unwrap();
        let c = f.cell_of(Vec2::new(1.0, 1.0)).unwrap();
        assert!(f.is_free_cell(c.0, c.1), "a point in the room is not free");
        let c = f.cell_of(Vec2::new(3.0, 3.0)).unwrap();
        assert!(!f.is_free_cell(c.0, c.1), "the pillar's centre is free");
        let c = f.cell_of(Vec2::new(-0.02, 3.0)).unwrap();
        assert!(!f.is_free_cell(c.0, c.1), "outside the boundary is free");
        // Free area from the raster against the exact one (36 - 1 m²).
        let area = f.free_count() as f32 * 0.05 * 0.05;
        assert!(
            (area - 35.0).abs() < 0.05,
            "rasterised free area {area} m², expected 35"
        );
    }

    #[test]
    fn field_distances_match_the_exact_wall_distance_within_a_cell() {
        let m = room_with_pillar();
        let f = ClearanceField::new(&m, 0.05).unwrap();
        let walls = WallIndex::new(&m);
        let mut worst = 0.0f32;
        for iy in 0..f.height() {
            for ix in 0..f.width() {
                if !f.is_free_cell(ix, iy) {
                    continue;
                }
                let p = f.cell_center(ix, iy);
                let exact = m.distance_to_walls(p);
                let err = f.cell_clearance(ix, iy) - exact;
                assert!(
                    (-0.5 * 0.05 - 1e-4..=0.05 + 1e-4).contains(&err),
                    "cell at {p} has clearance {} but the wall is {exact} m away",
                    f.cell_clearance(ix, iy)
                );
                assert!(
                    (walls.distance(p) - exact).abs() < 1e-5,
                    "wall index says {} at {p}, brute force {exact}",
                    walls.distance(p)
                );
                worst = worst.max(err.abs());
            }
        }
        assert!(worst > 0.0, "no free cell was checked");
    }

    #[test]
    fn distance_at_interpolates_between_cell_centres() {
        let m = Map::square(6.0);
        let f = ClearanceField::new(&m, 0.1).unwrap();
        let d = f.distance_at(Vec2::new(1.23, 3.0));
        assert!(
            (d - 1.23).abs() < 0.06,
            "clearance 1.23 m from the wall reads {d}"
        );
        assert_eq!(
            f.distance_at(Vec2::new(-5.0, 3.0)),
            0.0,
            "off the grid is not 0"
        );
    }

    #[test]
    fn wall_index_clear_of_agrees_with_distance() {
        let m = room_with_pillar();
        let walls = WallIndex::new(&m);
        for (p, r) in [
            (Vec2::new(1.0, 1.0), 0.9),
            (Vec2::new(1.0, 1.0), 1.1),
            (Vec2::new(2.0, 3.0), 0.49),
            (Vec2::new(2.0, 3.0), 0.51),
        ] {
            assert_eq!(
                walls.clear_of(p, r),
                walls.distance(p) >= r,
                "clear_of({p}, {r}) disagrees with distance {}",
                walls.distance(p)
            );
        }
    }

    #[test]
    fn bad_cell_sizes_are_refused() {
        let m = Map::square(6.0);
        for c in [0.0, -1.0, f32::NAN, f32::INFINITY, 1e-5] {
            assert!(
                matches!(
                    ClearanceField::new(&m, c),
                    Err(DecompError::BadParameter { .. })
                ),
                "cell {c} was accepted"
            );
        }
    }
}
