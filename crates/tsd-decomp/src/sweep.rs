//! Segment intersection detection by a plane sweep (Shamos and Hoey, 1976): whether any two
//! of `n` closed segments intersect, except pairs the caller exempts (the adjacent edges of a
//! polygon, which share a vertex), in `O(n log n)` comparisons.
//!
//! The sweep line moves left to right over the segments' endpoints; the segments it cuts are
//! kept sorted bottom to top. Until the first intersection that order never changes, so only
//! segments that become neighbours in it need testing: a new segment against its two
//! neighbours, and the two segments around a removed one against each other. Touching
//! (a vertex on another edge, two vertices at one point) and collinear overlaps count as
//! intersections, exactly as [`crate::map::segments_intersect`] says, which decides every
//! pair tested. Exempt pairs must touch at most at a point (two adjacent edges doubling back
//! along each other break the order: test for those separately). Orientation tests are exact for `f32` inputs evaluated in `f64`, so the
//! order is decided without tolerances.
//!
//! The sorted set is a `Vec` searched by bisection: inserting shifts the segments above,
//! a `memmove` of 4 bytes per segment the sweep line cuts. For traced outlines that is a few
//! hundred; the worst case (a comb of `n` long teeth, all cut at once) is `O(n²)` bytes moved:
//! 0.8 s for a comb of 200,000 points (`examples/validate_speed.rs`), still far from the
//! `O(n²)` segment tests it replaces.

use std::cmp::Ordering;

use crate::map::segments_intersect;
use crate::Vec2;

fn orient(a: Vec2, b: Vec2, c: Vec2) -> f64 {
    (b.x as f64 - a.x as f64) * (c.y as f64 - a.y as f64)
        - (b.y as f64 - a.y as f64) * (c.x as f64 - a.x as f64)
}

/// Lexicographic `(x, y)` order of points.
fn lex(p: Vec2, q: Vec2) -> Ordering {
    p.x.total_cmp(&q.x).then(p.y.total_cmp(&q.y))
}

/// Where segment `(a, b)` (`a` its left end) is relative to point `p` on the sweep line:
/// `Less` if it passes below `p`, `Greater` above, `Equal` through it.
fn side_of(a: Vec2, b: Vec2, p: Vec2) -> Ordering {
    if a.x == b.x {
        if p.y > b.y {
            Ordering::Less
        } else if p.y < a.y {
            Ordering::Greater
        } else {
            Ordering::Equal
        }
    } else {
        // Positive: p is left of a -> b, i.e. above the segment.
        let o = orient(a, b, p);
        if o > 0.0 {
            Ordering::Less
        } else if o < 0.0 {
            Ordering::Greater
        } else {
            Ordering::Equal
        }
    }
}

/// The first intersecting pair `(i, j)`, `i < j`, of `segments` that `exempt(i, j)` does not
/// excuse, or `None` when no two intersect. Endpoints must be finite.
pub fn find_intersection(
    segments: &[(Vec2, Vec2)],
    exempt: impl Fn(usize, usize) -> bool,
) -> Option<(usize, usize)> {
    // Each segment left end first (by x, then y).
    let segs: Vec<(Vec2, Vec2)> = segments
        .iter()
        .map(|&(p, q)| {
            if lex(p, q) == Ordering::Greater {
                (q, p)
            } else {
                (p, q)
            }
        })
        .collect();
    // Events: (point, 0 = insert / 1 = remove, segment). At one point, inserts come first, so
    // a segment starting where another ends is tested against it.
    let mut events: Vec<(Vec2, u8, u32)> = Vec::with_capacity(2 * segs.len());
    for (i, &(a, b)) in segs.iter().enumerate() {
        events.push((a, 0, i as u32));
        events.push((b, 1, i as u32));
    }
    events.sort_unstable_by(|e, f| lex(e.0, f.0).then(e.1.cmp(&f.1)).then(e.2.cmp(&f.2)));
    let test = |i: u32, j: u32| -> Option<(usize, usize)> {
        let (i, j) = (i.min(j) as usize, i.max(j) as usize);
        if i == j || exempt(i, j) {
            return None;
        }
        let (a, b) = segs[i];
        let (c, d) = segs[j];
        segments_intersect(a, b, c, d).then_some((i, j))
    };
    let mut active: Vec<u32> = Vec::new();
    for &(p, kind, s) in &events {
        if kind == 0 {
            let sb = segs[s as usize].1;
            // Segments below the new one: below p, or through p and below its direction.
            let k = active.partition_point(|&t| {
                let (ta, tb) = segs[t as usize];
                match side_of(ta, tb, p) {
                    Ordering::Less => true,
                    Ordering::Greater => false,
                    Ordering::Equal => {
                        if ta.x == tb.x {
                            // A vertical segment through p: below the new one if it ends here.
                            p.y >= tb.y && p.y > ta.y
                        } else {
                            match side_of(ta, tb, sb) {
                                Ordering::Less => true,
                                Ordering::Greater => false,
                                Ordering::Equal => t < s,
                            }
                        }
                    }
                }
            });
            active.insert(k, s);
            if k > 0 {
                if let Some(hit) = test(active[k - 1], s) {
                    return Some(hit);
                }
            }
            if k + 1 < active.len() {
                if let Some(hit) = test(s, active[k + 1]) {
                    return Some(hit);
                }
            }
        } else {
            // The segments through p form a run; s is in it (else search everything).
            let lo = active.partition_point(|&t| {
                let (ta, tb) = segs[t as usize];
                side_of(ta, tb, p) == Ordering::Less
            });
            let k = active[lo..]
                .iter()
                .position(|&t| t == s)
                .map(|i| lo + i)
                .or_else(|| active.iter().position(|&t| t == s));
            let Some(k) = k else {
                // The order broke down, which only an intersection already passed can do:
                // decide by testing the segment against everything still cut.
                for &t in &active {
                    if let Some(hit) = test(t, s) {
                        return Some(hit);
                    }
                }
                continue;
            };
            active.remove(k);
            if k > 0 && k < active.len() {
                if let Some(hit) = test(active[k - 1], active[k]) {
                    return Some(hit);
                }
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    fn brute(segs: &[(Vec2, Vec2)], exempt: impl Fn(usize, usize) -> bool) -> bool {
        (0..segs.len()).any(|i| {
            ((i + 1)..segs.len()).any(|j| {
                !exempt(i, j) && segments_intersect(segs[i].0, segs[i].1, segs[j].0, segs[j].1)
            })
        })
    }

    /// A small deterministic generator (no dependency for a test).
    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self, n: u32) -> i32 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((self.0 >> 33) % n as u64) as i32
        }
    }

    #[test]
    fn the_sweep_agrees_with_testing_every_pair_on_degenerate_integer_segments() {
        // Integer coordinates on a small grid: shared endpoints, collinear overlaps, vertical
        // segments and T-junctions all occur often.
        let mut rng = Lcg(7);
        let mut found = 0;
        for case in 0..20_000 {
            let n = 2 + (case % 7);
            let grid = 3 + (case % 5) as u32;
            let segs: Vec<(Vec2, Vec2)> = (0..n)
                .map(|_| {
                    let p = Vec2::new(rng.next(grid) as f32, rng.next(grid) as f32);
                    let q = Vec2::new(rng.next(grid) as f32, rng.next(grid) as f32);
                    (p, q)
                })
                .filter(|(p, q)| p != q)
                .collect();
            let expected = brute(&segs, |_, _| false);
            let got = find_intersection(&segs, |_, _| false);
            assert_eq!(got.is_some(), expected, "case {case}: {segs:?}");
            if let Some((i, j)) = got {
                let (a, b) = segs[i];
                let (c, d) = segs[j];
                assert!(segments_intersect(a, b, c, d), "a reported pair intersects");
                found += 1;
            }
        }
        assert!(found > 1000, "the cases include intersections ({found})");
    }

    #[test]
    fn the_sweep_agrees_with_testing_every_pair_on_closed_integer_polylines() {
        // Random closed polylines, adjacent edges exempt: the polygon case.
        let mut rng = Lcg(11);
        let (mut simple, mut not_simple) = (0, 0);
        for case in 0..20_000 {
            let n = 4 + (case % 6);
            let grid = 4 + (case % 4) as u32;
            let pts: Vec<Vec2> = (0..n)
                .map(|_| Vec2::new(rng.next(grid) as f32, rng.next(grid) as f32))
                .collect();
            if (0..n).any(|i| pts[i] == pts[(i + 1) % n]) {
                continue;
            }
            // An edge doubling back along the previous one overlaps an exempt neighbour, which
            // the sweep's order cannot represent; `Polygon::validate` refuses such spikes by
            // their own test.
            let spike = (0..n).any(|i| {
                let (p, a, b) = (pts[(i + n - 1) % n], pts[i], pts[(i + 1) % n]);
                orient(p, a, b) == 0.0 && (a - p).dot(b - a) < 0.0
            });
            if spike {
                continue;
            }
            let segs: Vec<(Vec2, Vec2)> = (0..n).map(|i| (pts[i], pts[(i + 1) % n])).collect();
            let adjacent = |i: usize, j: usize| j == i + 1 || (i == 0 && j == n - 1);
            let expected = brute(&segs, adjacent);
            assert_eq!(
                find_intersection(&segs, adjacent).is_some(),
                expected,
                "case {case}: {pts:?}"
            );
            if expected {
                not_simple += 1;
            } else {
                simple += 1;
            }
        }
        assert!(simple > 100 && not_simple > 100, "{simple} / {not_simple}");
    }
}
