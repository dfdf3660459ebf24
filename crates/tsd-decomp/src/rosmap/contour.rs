//! Contours of a cleaned free region: boundary tracing along cell edges, smoothing to the
//! midpoints of the cell edges, Douglas–Peucker simplification and a repair loop that lowers
//! the tolerance of any ring that the simplification made invalid.
//!
//! Coordinates here are lattice units: the corner `(x, y)` is the lower-left corner of cell
//! `(col = x, row = y)`, row 0 at the bottom. The region's outer ring is counter-clockwise, each
//! hole clockwise.

use crate::geometry::{bounds, contains_point, orient, segments_intersect, twice_signed_area};

/// A point in lattice units.
pub(crate) type P = [f64; 2];

/// Trace every ring of the region's cell boundary, region on the left. Returns the rings as
/// corner lists (one entry per change of direction).
pub(crate) fn trace_rings(inside: &[bool], w: usize, h: usize) -> Vec<Vec<[i64; 2]>> {
    let at = |x: i64, y: i64| -> bool {
        x >= 0
            && y >= 0
            && (x as usize) < w
            && (y as usize) < h
            && inside[y as usize * w + x as usize]
    };
    const DIRS: [[i64; 2]; 4] = [[1, 0], [0, 1], [-1, 0], [0, -1]];
    // The cells ahead-left and ahead-right of a vertex for each heading, as offsets from the
    // vertex to the cell's lower-left corner.
    const AHEAD: [([i64; 2], [i64; 2]); 4] = [
        ([0, 0], [0, -1]),
        ([-1, 0], [0, 0]),
        ([-1, -1], [-1, 0]),
        ([0, -1], [-1, -1]),
    ];
    let next_dir = |x: i64, y: i64, d: usize| -> usize {
        let (l, r) = AHEAD[d];
        if !at(x + l[0], y + l[1]) {
            (d + 1) % 4
        } else if !at(x + r[0], y + r[1]) {
            d
        } else {
            (d + 3) % 4
        }
    };
    let vw = w + 1;
    let mut visited = vec![false; (w + 1) * (h + 1)];
    let mut rings = Vec::new();
    for r in 0..h {
        for c in 0..w {
            if !inside[r * w + c] || (r > 0 && inside[(r - 1) * w + c]) {
                continue;
            }
            if visited[r * vw + c] {
                continue;
            }
            // The bottom edge of this cell, heading +x, starts a new ring.
            let start = [c as i64, r as i64];
            let mut ring = Vec::new();
            let (mut x, mut y, mut d) = (start[0], start[1], 0usize);
            loop {
                visited[y as usize * vw + x as usize] = true;
                x += DIRS[d][0];
                y += DIRS[d][1];
                let nd = next_dir(x, y, d);
                if nd != d {
                    ring.push([x, y]);
                }
                d = nd;
                if [x, y] == start {
                    break;
                }
            }
            rings.push(ring);
        }
    }
    rings
}

/// The ring of the midpoints of the unit cell edges of a traced ring, collinear points removed,
/// except that a corner between two straight runs of at least 2 cells is kept as it is: a
/// staircase becomes a straight line, a rectangle stays exact. The ring runs within half a cell
/// of the cell boundary; its area differs from the pixel area by 1/8 cell per cut corner.
pub(crate) fn midpoint_ring(corners: &[[i64; 2]]) -> Vec<P> {
    let n = corners.len();
    let run = |i: usize| {
        let (a, b) = (corners[i % n], corners[(i + 1) % n]);
        (b[0] - a[0]).abs() + (b[1] - a[1]).abs()
    };
    // keep[i]: corner i sits between two runs of at least 2 cells.
    let keep: Vec<bool> = (0..n).map(|i| run(i + n - 1) >= 2 && run(i) >= 2).collect();
    let mut out = Vec::with_capacity(2 * n);
    for i in 0..n {
        let a = corners[i];
        let b = corners[(i + 1) % n];
        let u = [
            (b[0] - a[0]).signum() as f64 * 0.5,
            (b[1] - a[1]).signum() as f64 * 0.5,
        ];
        if keep[i] {
            out.push([a[0] as f64, a[1] as f64]);
        } else {
            out.push([a[0] as f64 + u[0], a[1] as f64 + u[1]]);
        }
        if run(i) > 1 && !keep[(i + 1) % n] {
            out.push([b[0] as f64 - u[0], b[1] as f64 - u[1]]);
        }
    }
    remove_collinear(out)
}

/// The traced ring itself, as points.
pub(crate) fn corner_ring(corners: &[[i64; 2]]) -> Vec<P> {
    corners.iter().map(|c| [c[0] as f64, c[1] as f64]).collect()
}

fn remove_collinear(mut ring: Vec<P>) -> Vec<P> {
    // Repeat until stable: removing a point can make its neighbours collinear.
    loop {
        let n = ring.len();
        if n <= 3 {
            return ring;
        }
        let keep: Vec<bool> = (0..n)
            .map(|i| {
                let (p, q, r) = (ring[(i + n - 1) % n], ring[i], ring[(i + 1) % n]);
                let dot = (q[0] - p[0]) * (r[0] - q[0]) + (q[1] - p[1]) * (r[1] - q[1]);
                // Only straight-through points go; a reversal is kept (and later refused).
                !(orient(p, q, r) == 0.0 && dot > 0.0)
            })
            .collect();
        if keep.iter().all(|&k| k) {
            return ring;
        }
        let mut i = 0;
        ring.retain(|_| {
            i += 1;
            keep[i - 1]
        });
    }
}

fn seg_dist2(p: P, a: P, b: P) -> f64 {
    let ab = [b[0] - a[0], b[1] - a[1]];
    let len2 = ab[0] * ab[0] + ab[1] * ab[1];
    let t = if len2 > 0.0 {
        (((p[0] - a[0]) * ab[0] + (p[1] - a[1]) * ab[1]) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let d = [a[0] + ab[0] * t - p[0], a[1] + ab[1] * t - p[1]];
    d[0] * d[0] + d[1] * d[1]
}

/// Douglas–Peucker on a closed ring with tolerance `tol` (lattice units); iterative.
pub(crate) fn simplify_ring(ring: &[P], tol: f64) -> Vec<P> {
    let n = ring.len();
    if n <= 3 || tol <= 0.0 {
        return ring.to_vec();
    }
    // Anchor at point 0 and the point farthest from it; simplify both halves.
    let far = (1..n)
        .max_by(|&i, &j| {
            let di = (ring[i][0] - ring[0][0]).powi(2) + (ring[i][1] - ring[0][1]).powi(2);
            let dj = (ring[j][0] - ring[0][0]).powi(2) + (ring[j][1] - ring[0][1]).powi(2);
            di.total_cmp(&dj)
        })
        .unwrap_or(1);
    let mut keep = vec![false; n];
    keep[0] = true;
    keep[far] = true;
    let tol2 = tol * tol;
    let mut stack = vec![(0usize, far), (far, n)];
    while let Some((s, e)) = stack.pop() {
        if e <= s + 1 {
            continue;
        }
        let (a, b) = (ring[s], ring[e % n]);
        let mut best = (0.0, s);
        for (i, &p) in ring.iter().enumerate().take(e).skip(s + 1) {
            let d = seg_dist2(p, a, b);
            if d > best.0 {
                best = (d, i);
            }
        }
        if best.0 > tol2 {
            keep[best.1] = true;
            stack.push((s, best.1));
            stack.push((best.1, e));
        }
    }
    ring.iter()
        .zip(&keep)
        .filter_map(|(p, &k)| k.then_some(*p))
        .collect()
}

/// The rings (index 0 is the outer ring, the others holes) that break validity: fewer than 3
/// points, (near) zero or flipped area, repeated points, reversals, any contact between
/// non-adjacent edges (of one ring or of two), a hole outside the outer ring or inside another.
pub(crate) fn broken_rings(rings: &[Vec<P>]) -> Vec<usize> {
    let mut broken = vec![false; rings.len()];
    for (k, ring) in rings.iter().enumerate() {
        let n = ring.len();
        let a2 = twice_signed_area(ring);
        let wrong_sign = if k == 0 { a2 <= 0.0 } else { a2 >= 0.0 };
        if n < 3 || wrong_sign || a2.abs() < 0.2 {
            broken[k] = true;
            continue;
        }
        for i in 0..n {
            let (p, q, r) = (ring[i], ring[(i + 1) % n], ring[(i + 2) % n]);
            let dot = (q[0] - p[0]) * (r[0] - q[0]) + (q[1] - p[1]) * (r[1] - q[1]);
            if p == q || (orient(p, q, r) == 0.0 && dot < 0.0) {
                broken[k] = true;
                break;
            }
        }
    }
    // Edge contacts through a uniform bucket grid; long edges are cut into pieces no longer
    // than a bucket so that each lands in the few buckets it passes through.
    const BUCKET: f64 = 8.0;
    let mut entries: Vec<(u64, u32, u32)> = Vec::new();
    for (k, ring) in rings.iter().enumerate() {
        if broken[k] {
            continue;
        }
        let n = ring.len();
        for i in 0..n {
            let (a, b) = (ring[i], ring[(i + 1) % n]);
            let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
            let pieces = (len / BUCKET).ceil().max(1.0) as usize;
            for s in 0..pieces {
                let t0 = s as f64 / pieces as f64;
                let t1 = (s + 1) as f64 / pieces as f64;
                let p0 = [a[0] + (b[0] - a[0]) * t0, a[1] + (b[1] - a[1]) * t0];
                let p1 = [a[0] + (b[0] - a[0]) * t1, a[1] + (b[1] - a[1]) * t1];
                let bx0 = (p0[0].min(p1[0]) / BUCKET).floor() as i64;
                let bx1 = (p0[0].max(p1[0]) / BUCKET).floor() as i64;
                let by0 = (p0[1].min(p1[1]) / BUCKET).floor() as i64;
                let by1 = (p0[1].max(p1[1]) / BUCKET).floor() as i64;
                for bx in bx0..=bx1 {
                    for by in by0..=by1 {
                        // Lattice coordinates are small (< 2^20 after the image size guard).
                        let key = (((bx + (1 << 24)) as u64) << 32) | (by + (1 << 24)) as u64;
                        entries.push((key, k as u32, i as u32));
                    }
                }
            }
        }
    }
    entries.sort_unstable();
    entries.dedup();
    let mut start = 0;
    while start < entries.len() {
        let mut end = start + 1;
        while end < entries.len() && entries[end].0 == entries[start].0 {
            end += 1;
        }
        let group = &entries[start..end];
        for (x, &(_, k1, i1)) in group.iter().enumerate() {
            for &(_, k2, i2) in &group[x + 1..] {
                let (k1, i1, k2, i2) = (k1 as usize, i1 as usize, k2 as usize, i2 as usize);
                if k1 == k2 {
                    let n = rings[k1].len();
                    if i1 == i2 || (i1 + 1) % n == i2 || (i2 + 1) % n == i1 {
                        continue;
                    }
                }
                if broken[k1] && broken[k2] {
                    continue;
                }
                let (r1, r2) = (&rings[k1], &rings[k2]);
                let (a, b) = (r1[i1], r1[(i1 + 1) % r1.len()]);
                let (c, d) = (r2[i2], r2[(i2 + 1) % r2.len()]);
                if segments_intersect(a, b, c, d) {
                    broken[k1] = true;
                    broken[k2] = true;
                }
            }
        }
        start = end;
    }
    // Containment: without contacts, one vertex decides for the whole ring.
    if let Some(outer) = rings.first().filter(|_| !broken[0]) {
        let boxes: Vec<(P, P)> = rings.iter().map(|r| bounds(r)).collect();
        for k in 1..rings.len() {
            if broken[k] {
                continue;
            }
            let p = rings[k][0];
            if !contains_point(outer, p) {
                broken[k] = true;
                broken[0] = true;
            }
            for j in 1..rings.len() {
                let (lo, hi) = boxes[j];
                if j == k
                    || broken[j]
                    || p[0] < lo[0]
                    || p[0] > hi[0]
                    || p[1] < lo[1]
                    || p[1] > hi[1]
                {
                    continue;
                }
                if contains_point(&rings[j], p) {
                    broken[k] = true;
                    broken[j] = true;
                }
            }
        }
    }
    broken
        .iter()
        .enumerate()
        .filter_map(|(k, &b)| b.then_some(k))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(inside: &mut [bool], w: usize, c0: usize, r0: usize, c1: usize, r1: usize) {
        for r in r0..r1 {
            for c in c0..c1 {
                inside[r * w + c] = true;
            }
        }
    }

    #[test]
    fn a_room_with_a_pillar_traces_one_outer_ring_and_one_hole() {
        let (w, h) = (10, 8);
        let mut inside = vec![false; w * h];
        square(&mut inside, w, 1, 1, 9, 7);
        for r in 3..5 {
            for c in 4..6 {
                inside[r * w + c] = false;
            }
        }
        let rings = trace_rings(&inside, w, h);
        assert_eq!(rings.len(), 2, "outer ring and the pillar");
        let areas: Vec<f64> = rings
            .iter()
            .map(|r| twice_signed_area(&corner_ring(r)) / 2.0)
            .collect();
        assert!(
            areas.contains(&48.0),
            "outer area 8 x 6 cells, got {areas:?}"
        );
        assert!(
            areas.contains(&-4.0),
            "hole area 2 x 2 cells, clockwise, got {areas:?}"
        );
    }

    #[test]
    fn midpoint_ring_keeps_long_corners_and_cuts_single_steps() {
        let square = midpoint_ring(&[[0, 0], [4, 0], [4, 4], [0, 4]]);
        assert_eq!(
            square,
            vec![[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0]],
            "exact"
        );
        // A square with a one-cell notch at (3, 3)-(4, 4): the three corners there are cut,
        // two convex (-1/8 cell each) and one reflex (+1/8), along one straight slope.
        let notch = [[0, 0], [4, 0], [4, 3], [3, 3], [3, 4], [0, 4]];
        let ring = midpoint_ring(&notch);
        let expected_area = 15.0 - 0.125;
        assert!(
            (twice_signed_area(&ring) / 2.0 - expected_area).abs() < 1e-12,
            "area {} != {expected_area}: {ring:?}",
            twice_signed_area(&ring) / 2.0
        );
    }

    #[test]
    fn simplification_keeps_a_straight_staircase_straight() {
        // A 45 degree staircase closed into a triangle.
        let mut corners = vec![[0i64, 0i64]];
        for k in 0..10 {
            corners.push([k + 1, k]);
            corners.push([k + 1, k + 1]);
        }
        corners.push([0, 10]);
        let ring = midpoint_ring(&corners);
        let simple = simplify_ring(&ring, 1.0);
        assert!(simple.len() <= 5, "got {} points: {simple:?}", simple.len());
        assert!(
            broken_rings(&[simple]).is_empty(),
            "the simplified ring is valid"
        );
    }

    #[test]
    fn crossing_and_nested_rings_are_reported() {
        let outer = vec![[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]];
        let hole = |x: f64, y: f64, s: f64| vec![[x, y], [x, y + s], [x + s, y + s], [x + s, y]];
        assert!(broken_rings(&[outer.clone(), hole(2.0, 2.0, 2.0)]).is_empty());
        assert_eq!(
            broken_rings(&[outer.clone(), hole(9.0, 2.0, 2.0)]),
            vec![0, 1]
        );
        assert_eq!(
            broken_rings(&[outer.clone(), hole(2.0, 2.0, 5.0), hole(3.0, 3.0, 1.0)]),
            vec![1, 2]
        );
        let bow = vec![[0.0, 0.0], [10.0, 10.0], [10.0, 0.0], [0.0, 10.0]];
        assert_eq!(broken_rings(&[bow]), vec![0], "a bow tie is not simple");
    }
}
