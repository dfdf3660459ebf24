//! Segment intersection detection by a plane sweep (Shamos and Hoey, 1976): whether any two
//! of `n` closed segments intersect, except pairs the caller exempts (the adjacent edges of a
//! polygon, which share a vertex), in `O(n log n)` comparisons.
//!
//! The sweep line moves left to right over the segments' endpoints; the segments it cuts are
//! kept sorted bottom to top. Until the first intersection that order never changes, so only
//! segments that become neighbours in it need testing: a new segment against its two
//! neighbours, and the two segments around a removed one against each other. Touching
//! (a vertex on another edge, two vertices at one point) and collinear overlaps count as
//! intersections, exactly as [`crate::geometry::segments_intersect`] says, which decides every
//! pair tested. Exempt pairs must touch at most at a point (two adjacent edges doubling back
//! along each other break the order: test for those separately). Orientation tests are exact for `f32` inputs evaluated in `f64`, so the
//! order is decided without tolerances.
//!
//! The sorted set is a list of chunks of at most 512 segments, searched by bisection over the
//! chunks and then within one: an insertion or removal moves at most 512 entries however many
//! segments the sweep line cuts (a comb of `n` long teeth, all cut at once, is the worst case:
//! `O(n log n + n²/256)` pointer moves, a few hundred milliseconds for a million points).

use std::cmp::Ordering;

use crate::geometry::{orient, segments_intersect};
use crate::Vec2;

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

/// The segments the sweep line cuts, bottom to top, in chunks of at most `2 × CHUNK`: an
/// insertion or removal moves at most that many entries (plus one pointer per chunk when a
/// chunk splits or empties), however many segments are cut at once.
#[derive(Default)]
struct Active {
    chunks: Vec<Vec<u32>>,
}

/// Half the largest chunk of [`Active`].
const CHUNK: usize = 256;

/// A place in [`Active`]: chunk, index in it (`(chunks.len(), 0)` is the end).
type At = (usize, usize);

impl Active {
    /// The first place whose segment fails `below` (which holds for a prefix).
    fn lower(&self, below: impl Fn(u32) -> bool) -> At {
        let ci = self
            .chunks
            .partition_point(|c| below(*c.last().expect("chunks are never empty")));
        match self.chunks.get(ci) {
            Some(c) => (ci, c.partition_point(|&t| below(t))),
            None => (ci, 0),
        }
    }

    fn neighbours(&self, ci: usize, k: usize, after: usize) -> (Option<u32>, Option<u32>) {
        let c = &self.chunks[ci];
        let prev = match k {
            0 => ci
                .checked_sub(1)
                .and_then(|p| self.chunks[p].last().copied()),
            _ => Some(c[k - 1]),
        };
        let next = match c.get(after) {
            Some(&t) => Some(t),
            None => self.chunks.get(ci + 1).and_then(|n| n.first().copied()),
        };
        (prev, next)
    }

    /// Insert `s` at `at`; its neighbours below and above.
    fn insert(&mut self, at: At, s: u32) -> (Option<u32>, Option<u32>) {
        if self.chunks.is_empty() {
            self.chunks.push(vec![s]);
            return (None, None);
        }
        let (ci, k) = if at.0 == self.chunks.len() {
            let last = self.chunks.len() - 1;
            (last, self.chunks[last].len())
        } else {
            at
        };
        self.chunks[ci].insert(k, s);
        let around = self.neighbours(ci, k, k + 1);
        if self.chunks[ci].len() > 2 * CHUNK {
            let tail = self.chunks[ci].split_off(CHUNK);
            self.chunks.insert(ci + 1, tail);
        }
        around
    }

    /// Where `s` is, searching on from `from`, then everywhere.
    fn find(&self, from: At, s: u32) -> Option<At> {
        let (mut ci, mut k) = from;
        while let Some(c) = self.chunks.get(ci) {
            if let Some(i) = c[k.min(c.len())..].iter().position(|&t| t == s) {
                return Some((ci, k + i));
            }
            (ci, k) = (ci + 1, 0);
        }
        self.chunks
            .iter()
            .enumerate()
            .find_map(|(ci, c)| c.iter().position(|&t| t == s).map(|k| (ci, k)))
    }

    /// Remove the segment at `at`; the neighbours that meet in its place.
    fn remove(&mut self, (ci, k): At) -> (Option<u32>, Option<u32>) {
        self.chunks[ci].remove(k);
        let around = if self.chunks[ci].is_empty() {
            let prev = ci
                .checked_sub(1)
                .and_then(|p| self.chunks[p].last().copied());
            let next = self.chunks.get(ci + 1).and_then(|n| n.first().copied());
            self.chunks.remove(ci);
            (prev, next)
        } else {
            self.neighbours(ci, k, k)
        };
        around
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
    let mut active = Active::default();
    for &(p, kind, s) in &events {
        if kind == 0 {
            let sb = segs[s as usize].1;
            // Segments below the new one: below p, or through p and below its direction.
            let at = active.lower(|t| {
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
            let (below, above) = active.insert(at, s);
            for t in [below, above].into_iter().flatten() {
                if let Some(hit) = test(t, s) {
                    return Some(hit);
                }
            }
        } else {
            // The segments through p form a run; s is in it (else search everything).
            let lo = active.lower(|t| {
                let (ta, tb) = segs[t as usize];
                side_of(ta, tb, p) == Ordering::Less
            });
            let Some(at) = active.find(lo, s) else {
                // The order broke down, which only an intersection already passed can do:
                // decide by testing the segment against everything still cut.
                for t in active.chunks.iter().flatten() {
                    if let Some(hit) = test(*t, s) {
                        return Some(hit);
                    }
                }
                continue;
            };
            if let (Some(t), Some(u)) = active.remove(at) {
                if let Some(hit) = test(t, u) {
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
    fn the_sweep_agrees_with_testing_every_pair_when_thousands_are_cut_at_once() {
        // Nearly horizontal segments, one per row, with ragged ends: the sweep line cuts up to
        // all of them, so chunks split and empty; half the cases add one crossing segment.
        let mut rng = Lcg(5);
        for case in 0..12 {
            let n = 1500 + 100 * case;
            let mut segs: Vec<(Vec2, Vec2)> = (0..n)
                .map(|i| {
                    let y = i as f32;
                    let a = Vec2::new(rng.next(50) as f32, y + 0.01 * rng.next(40) as f32);
                    let b = Vec2::new(100.0 + rng.next(50) as f32, y + 0.01 * rng.next(40) as f32);
                    (a, b)
                })
                .collect();
            if case % 2 == 1 {
                let r = 10 + rng.next(n as u32 - 20) as usize;
                let x = 60.0 + rng.next(30) as f32;
                segs.insert(
                    r,
                    (
                        Vec2::new(x, r as f32 - 2.5),
                        Vec2::new(x + 1.0, r as f32 + 2.5),
                    ),
                );
            }
            let expected = brute(&segs, |_, _| false);
            assert_eq!(
                expected,
                case % 2 == 1,
                "case {case}: the generator's intent"
            );
            assert_eq!(
                find_intersection(&segs, |_, _| false).is_some(),
                expected,
                "case {case}"
            );
        }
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
