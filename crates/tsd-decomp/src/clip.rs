//! The square of a sub-task space intersected with a map's free space (Algorithm 3's
//! polygons): the map's rings, free space on their left, clipped against an axis-aligned
//! square (Liang–Barsky per edge), the runs inside it joined counter-clockwise along the
//! square's sides; rings wholly inside are kept whole (obstacles become holes).

use crate::geometry::signed_area;
use crate::{Map, Vec2};

/// An `side × side` axis-aligned square intersected with a map's free space.
#[derive(Clone, Debug, PartialEq)]
pub struct ClippedSquare {
    /// The square's centre, m: the one asked for, or moved by a fraction of a millimetre (at
    /// most 3 mm) so that no wall vertex lies on the square's sides.
    pub center: Vec2,
    /// The square's side, m.
    pub side_m: f32,
    /// Outer rings of the free pieces, counter-clockwise.
    pub outer: Vec<Vec<Vec2>>,
    /// Obstacles entirely inside the square: holes of the outer rings, clockwise.
    pub holes: Vec<Vec<Vec2>>,
}

impl ClippedSquare {
    /// The free area, m² (outer rings minus holes).
    pub fn area(&self) -> f32 {
        let a: f32 = self.outer.iter().map(|r| signed_area(r)).sum();
        let h: f32 = self.holes.iter().map(|r| signed_area(r)).sum();
        a + h
    }
}

/// The square of side `side_m` centred at `center` intersected with the free space of `map`,
/// exactly (polygon clipping of the boundary and the obstacles against the square).
pub fn free_space_in_square(map: &Map, center: Vec2, side_m: f32) -> ClippedSquare {
    // Rings with the free space on their left: the boundary counter-clockwise, the obstacles
    // clockwise.
    let mut rings: Vec<Vec<Vec2>> = vec![map.boundary.points().to_vec()];
    for o in &map.obstacles {
        let mut r = o.points().to_vec();
        r.reverse();
        rings.push(r);
    }
    let eps = 1e-4;
    let half = Vec2::splat(side_m * 0.5);
    let mut c = center;
    // Nudge the square off any wall vertex so that every crossing is a proper one.
    for k in 0..16 {
        let (lo, hi) = (c - half, c + half);
        let touching = rings.iter().flatten().any(|v| {
            (v.x - lo.x).abs() < eps
                || (v.x - hi.x).abs() < eps
                || (v.y - lo.y).abs() < eps
                || (v.y - hi.y).abs() < eps
        });
        if !touching {
            break;
        }
        c = center + Vec2::new(1.5, 1.0) * eps * (k + 1) as f32;
    }
    let (lo, hi) = (c - half, c + half);
    let (outer, holes) = clip_rings(map, &rings, lo, hi);
    ClippedSquare {
        center: c,
        side_m,
        outer,
        holes,
    }
}

/// Liang–Barsky: the parameter interval of segment `[a, b]` inside the rectangle.
fn clip_segment(a: Vec2, b: Vec2, lo: Vec2, hi: Vec2) -> Option<(f64, f64)> {
    let (ax, ay) = (a.x as f64, a.y as f64);
    let (dx, dy) = (b.x as f64 - ax, b.y as f64 - ay);
    let mut t0 = 0.0f64;
    let mut t1 = 1.0f64;
    for (p, q) in [
        (-dx, ax - lo.x as f64),
        (dx, hi.x as f64 - ax),
        (-dy, ay - lo.y as f64),
        (dy, hi.y as f64 - ay),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
        }
    }
    (t0 < t1).then_some((t0, t1))
}

/// Position of a point on the rectangle's perimeter, counter-clockwise from the lower-left
/// corner: bottom side in [0, 1), right [1, 2), top [2, 3), left [3, 4).
fn perimeter_param(p: Vec2, lo: Vec2, hi: Vec2) -> f64 {
    let (w, h) = ((hi.x - lo.x) as f64, (hi.y - lo.y) as f64);
    let (x, y) = (p.x as f64, p.y as f64);
    let d = [
        (y - lo.y as f64).abs(),
        (x - hi.x as f64).abs(),
        (y - hi.y as f64).abs(),
        (x - lo.x as f64).abs(),
    ];
    let side = (0..4)
        .min_by(|i, j| d[*i].total_cmp(&d[*j]))
        .expect("four sides");
    let t = match side {
        0 => (x - lo.x as f64) / w,
        1 => (y - lo.y as f64) / h,
        2 => (hi.x as f64 - x) / w,
        _ => (hi.y as f64 - y) / h,
    };
    side as f64 + t.clamp(0.0, 1.0)
}

fn corner(k: usize, lo: Vec2, hi: Vec2) -> Vec2 {
    match k % 4 {
        0 => lo,
        1 => Vec2::new(hi.x, lo.y),
        2 => hi,
        _ => Vec2::new(lo.x, hi.y),
    }
}

/// A maximal run of a ring inside the rectangle, from an entry point to an exit point.
struct Run {
    points: Vec<Vec2>,
    s_in: f64,
    s_out: f64,
}

type Rings = Vec<Vec<Vec2>>;

/// Clip rings (free space on their left) to the rectangle: `(outer rings, holes)`.
fn clip_rings(map: &Map, rings: &[Vec<Vec2>], lo: Vec2, hi: Vec2) -> (Rings, Rings) {
    let mut outer = Vec::new();
    let mut holes = Vec::new();
    let mut runs: Vec<Run> = Vec::new();
    for ring in rings {
        let n = ring.len();
        let pieces: Vec<Option<(f64, f64)>> = (0..n)
            .map(|k| clip_segment(ring[k], ring[(k + 1) % n], lo, hi))
            .collect();
        if pieces.iter().all(|p| *p == Some((0.0, 1.0))) {
            if signed_area(ring) > 0.0 {
                outer.push(ring.clone());
            } else {
                holes.push(ring.clone());
            }
            continue;
        }
        let at = |k: usize, t: f64| {
            let (a, b) = (ring[k], ring[(k + 1) % n]);
            Vec2::new(
                (a.x as f64 + t * (b.x as f64 - a.x as f64)) as f32,
                (a.y as f64 + t * (b.y as f64 - a.y as f64)) as f32,
            )
        };
        // A piece continues the previous edge's piece when both meet at the shared vertex.
        let joined = |k: usize| -> bool {
            let prev = (k + n - 1) % n;
            matches!((pieces[prev], pieces[k]), (Some((_, t1)), Some((t0, _))) if t1 == 1.0 && t0 == 0.0)
        };
        for k0 in 0..n {
            let Some((t0, _)) = pieces[k0] else { continue };
            if joined(k0) {
                continue;
            }
            let mut points = vec![at(k0, t0)];
            let mut k = k0;
            loop {
                let (_, t1) = pieces[k].expect("a piece of the run");
                points.push(at(k, t1));
                let next = (k + 1) % n;
                if next == k0 || !joined(next) {
                    break;
                }
                k = next;
            }
            let s_in = perimeter_param(points[0], lo, hi);
            let s_out = perimeter_param(*points.last().expect("two points"), lo, hi);
            runs.push(Run {
                points,
                s_in,
                s_out,
            });
        }
    }
    if runs.is_empty() {
        if outer.is_empty() && map.is_free(lo) {
            // No wall crosses the square's sides and they are in the free space.
            outer.push((0..4).map(|k| corner(k, lo, hi)).collect());
        }
    } else {
        let mut used = vec![false; runs.len()];
        for r0 in 0..runs.len() {
            if used[r0] {
                continue;
            }
            let mut ring: Vec<Vec2> = Vec::new();
            let mut cur = r0;
            loop {
                used[cur] = true;
                ring.extend_from_slice(&runs[cur].points);
                let s_out = runs[cur].s_out;
                // The next entry counter-clockwise along the square's sides.
                let (next, delta) = runs
                    .iter()
                    .enumerate()
                    .map(|(j, r)| (j, (r.s_in - s_out).rem_euclid(4.0)))
                    .min_by(|a, b| a.1.total_cmp(&b.1))
                    .expect("at least one run");
                for k in 0..8 {
                    let cp = k as f64;
                    if cp > s_out && cp < s_out + delta {
                        ring.push(corner(k, lo, hi));
                    }
                }
                if next == r0 || used[next] {
                    break;
                }
                cur = next;
            }
            outer.push(ring);
        }
    }
    let clean = |rings: Vec<Vec<Vec2>>| -> Vec<Vec<Vec2>> {
        rings
            .into_iter()
            .map(|r| {
                let mut out: Vec<Vec2> = Vec::with_capacity(r.len());
                for p in r {
                    if out.last().is_none_or(|q| (p - *q).length() > 1e-6) {
                        out.push(p);
                    }
                }
                while out.len() > 1 && (out[0] - *out.last().expect("non-empty")).length() <= 1e-6 {
                    out.pop();
                }
                out
            })
            .filter(|r| r.len() >= 3 && signed_area(r).abs() > 1e-6)
            .collect()
    };
    (clean(outer), clean(holes))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Polygon;

    #[test]
    fn square_inside_an_open_room_is_the_whole_square() {
        let m = Map::square(20.0);
        let c = free_space_in_square(&m, Vec2::new(10.0, 10.0), 6.0);
        assert_eq!(c.outer.len(), 1, "expected one piece, got {:?}", c.outer);
        assert!((c.area() - 36.0).abs() < 1e-3, "area {}", c.area());
    }

    #[test]
    fn square_over_a_corner_is_clipped_to_the_room() {
        let m = Map::square(6.0);
        let c = free_space_in_square(&m, Vec2::new(1.0, 1.0), 6.0);
        assert_eq!(c.outer.len(), 1);
        assert!((c.area() - 16.0).abs() < 1e-2, "area {} != 16", c.area());
    }

    #[test]
    fn pillar_inside_the_square_is_a_hole_and_a_crossing_pillar_is_cut_out() {
        let mut m = Map::square(10.0);
        m.obstacles
            .push(Polygon::rect(Vec2::new(4.0, 4.0), Vec2::new(5.0, 5.0)));
        m.obstacles
            .push(Polygon::rect(Vec2::new(7.5, 4.0), Vec2::new(8.5, 5.0)));
        m.obstacle_names = vec![String::new(), String::new()];
        m.validate().unwrap();
        let c = free_space_in_square(&m, Vec2::new(5.0, 5.0), 6.0);
        assert_eq!(c.holes.len(), 1, "the inner pillar is not a hole");
        assert_eq!(c.outer.len(), 1);
        // 36 - 1 (inner pillar) - 0.5 (half of the crossing pillar).
        assert!((c.area() - 34.5).abs() < 1e-2, "area {} != 34.5", c.area());
    }

    #[test]
    fn square_across_a_thin_wall_gives_two_pieces() {
        // A U: two 2 m corridors joined at the top, separated by a wall from y = 0 to 8.
        let m = Map {
            boundary: Polygon::new(vec![
                Vec2::new(0.0, 0.0),
                Vec2::new(2.0, 0.0),
                Vec2::new(2.0, 8.0),
                Vec2::new(2.2, 8.0),
                Vec2::new(2.2, 0.0),
                Vec2::new(4.2, 0.0),
                Vec2::new(4.2, 10.0),
                Vec2::new(0.0, 10.0),
            ]),
            ..Map::square(1.0)
        };
        m.validate().unwrap();
        let c = free_space_in_square(&m, Vec2::new(2.1, 3.0), 4.0);
        assert_eq!(c.outer.len(), 2, "expected two pieces, got {:?}", c.outer);
        // x in [0.1, 4.1] minus the wall [2, 2.2], y in [1, 5].
        assert!((c.area() - 4.0 * 3.8).abs() < 1e-2, "area {}", c.area());
    }
}
