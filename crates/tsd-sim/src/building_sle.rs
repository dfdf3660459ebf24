//! The *building regime* of the standard learning environment: an `L × L` square that holds,
//! episode by episode, what building floors have and the paper's empty square lacks.
//!
//! Each reset draws one layout from the episode's seed (the probabilities are
//! [`LAYOUT_WEIGHTS`]):
//!
//! | layout | what it is |
//! |---|---|
//! | `empty` | the paper's empty square (keeps the open-room skill) |
//! | `door` | an interior wall (0.1–0.2 m thick) across the square with one doorway 0.8–1.0 m wide |
//! | `corridor` | a straight corridor 1.0–2.0 m wide and `L` long |
//! | `turn` | an L-shaped corridor 1.0–2.0 m wide with a 90° turn |
//! | `pillars` | the square with 2–6 pillars 0.3–0.6 m across, at least 0.75 m apart |
//! | `lane` | a lane 0.65–1.0 m wide between two rows of 2–4 square pillars 0.3–0.5 m across, 0.5–1.0 m apart along the row (the aisle between pillar rows of a hall) |
//!
//! Every layout is rotated by a random multiple of 90° about the square's centre. The box, the
//! robot and the goal are then placed from the same seed:
//! - in half of the `door` episodes *through the door*: the box 0.6–2.0 m before the doorway and
//!   at most 0.3 m off its axis, the goal 0.5–2.0 m past it and at most 0.3 m off the axis (what
//!   the sub-goals of a plan ask at a door);
//! - in half of the `lane` episodes *along the lane*: the box 0.6–2.0 m before its entrance and
//!   at most 0.15 m off its axis, the goal from 0.5 m into the lane to 1.5 m past its end and at
//!   most `min(0.3, w/2 − 0.3)` m off the axis;
//! - otherwise anywhere: the box's centre at least 0.6 m from the walls in half of the episodes
//!   and 0.3–0.6 m (a wall close by) in the other half, its square clear of every wall; the goal
//!   at least 0.35 m from the walls, at least 1 m from the box, and in sight of it (the straight
//!   segment keeps 0.25 m from every wall: the policy is only ever asked to push toward a goal
//!   in sight);
//! - the robot 0.4–1.0 m from the box in a uniform direction, clear of the walls and the box.
//!
//! The observation and the actions are the paper's, so one network runs in both regimes.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use tsd_decomp::{Map, Polygon};

use crate::Vec2;

/// What the SLE's resets draw.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SleRegime {
    /// The paper's SLE: an empty walled square.
    #[default]
    Empty,
    /// The building regime: doors, corridors, turns and pillars (see the module documentation).
    Buildings,
}

impl SleRegime {
    /// The regime's name (`empty`, `buildings`).
    pub fn name(self) -> &'static str {
        match self {
            SleRegime::Empty => "empty",
            SleRegime::Buildings => "buildings",
        }
    }
}

impl std::str::FromStr for SleRegime {
    type Err = String;

    /// `empty` or `buildings` (`tsd train --sle-regime`, `tsd.train(sle_regime=...)`).
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "empty" => Ok(SleRegime::Empty),
            "buildings" => Ok(SleRegime::Buildings),
            other => Err(format!(
                "unknown SLE regime {other:?} (expected `empty` or `buildings`)"
            )),
        }
    }
}

/// The kinds of layout of the building regime.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LayoutKind {
    /// The empty square.
    Empty,
    /// A wall across the square with one doorway.
    Door,
    /// A straight corridor.
    Corridor,
    /// An L-shaped corridor.
    Turn,
    /// Pillars in the square.
    Pillars,
    /// A lane between two rows of pillars.
    Lane,
}

/// Relative weights of the layouts, in the order of [`LayoutKind`].
pub const LAYOUT_WEIGHTS: [(LayoutKind, f32); 6] = [
    (LayoutKind::Empty, 0.20),
    (LayoutKind::Door, 0.25),
    (LayoutKind::Corridor, 0.10),
    (LayoutKind::Turn, 0.15),
    (LayoutKind::Pillars, 0.15),
    (LayoutKind::Lane, 0.15),
];

/// A doorway (or a lane's entrance): its centre, the unit vector across the wall (the passage's
/// axis) and its width.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Doorway {
    /// The doorway's centre, m.
    pub center: Vec2,
    /// Unit vector along the passage (across the wall).
    pub axis: Vec2,
    /// Width of the opening, m.
    pub width_m: f32,
    /// Length of the passage along its axis from the centre, m (a door's: 0; a lane's: from its
    /// entrance to its end).
    pub length_m: f32,
}

/// One drawn layout.
#[derive(Clone, Debug)]
pub struct Layout {
    /// What kind it is.
    pub kind: LayoutKind,
    /// The map (valid; its boundary inside `[0, L]²`).
    pub map: Map,
    /// The doorway of a `door` layout, the entrance of a `lane` layout.
    pub doorway: Option<Doorway>,
}

/// Rotate `p` by `quarter` × 90° about `c`.
fn rot(p: Vec2, c: Vec2, quarter: u32) -> Vec2 {
    let d = p - c;
    let r = match quarter % 4 {
        0 => d,
        1 => Vec2::new(-d.y, d.x),
        2 => -d,
        _ => Vec2::new(d.y, -d.x),
    };
    c + r
}

fn poly(points: &[(f32, f32)], c: Vec2, quarter: u32) -> Polygon {
    Polygon::new(
        points
            .iter()
            .map(|&(x, y)| rot(Vec2::new(x, y), c, quarter))
            .collect(),
    )
}

/// Draw one layout of the building regime in an `size × size` square (`size ≥ 3`).
pub fn draw_layout(size: f32, rng: &mut ChaCha8Rng) -> Layout {
    let total: f32 = LAYOUT_WEIGHTS.iter().map(|(_, w)| w).sum();
    let mut u = rng.random_range(0.0..total);
    let mut kind = LayoutKind::Empty;
    for (k, w) in LAYOUT_WEIGHTS {
        if u < w {
            kind = k;
            break;
        }
        u -= w;
    }
    let quarter = rng.random_range(0..4u32);
    let l = size;
    let c = Vec2::splat(l * 0.5);
    let mut map = Map::square(size);
    map.name = format!("sle{size}-buildings");
    let mut doorway = None;
    match kind {
        LayoutKind::Empty => {}
        LayoutKind::Door => {
            let t = rng.random_range(0.1..0.2f32);
            let a = rng.random_range(0.35 * l..0.65 * l - t);
            let w = rng.random_range(0.8..1.0f32);
            let d0 = rng.random_range(0.5..l - 0.5 - w);
            let d1 = d0 + w;
            map.boundary = poly(
                &[
                    (0.0, 0.0),
                    (a, 0.0),
                    (a, d0),
                    (a + t, d0),
                    (a + t, 0.0),
                    (l, 0.0),
                    (l, l),
                    (a + t, l),
                    (a + t, d1),
                    (a, d1),
                    (a, l),
                    (0.0, l),
                ],
                c,
                quarter,
            );
            let center = rot(Vec2::new(a + 0.5 * t, 0.5 * (d0 + d1)), c, quarter);
            let axis = rot(Vec2::new(1.0, 0.0), Vec2::ZERO, quarter);
            doorway = Some(Doorway {
                center,
                axis,
                width_m: w,
                length_m: 0.0,
            });
        }
        LayoutKind::Corridor => {
            let w = rng.random_range(1.0..2.0f32);
            let y0 = rng.random_range(0.0..l - w);
            map.boundary = poly(
                &[(0.0, y0), (l, y0), (l, y0 + w), (0.0, y0 + w)],
                c,
                quarter,
            );
        }
        LayoutKind::Turn => {
            let w = rng.random_range(1.0..2.0f32);
            // Legs along the bottom and up the right side of the square.
            map.boundary = poly(
                &[
                    (0.0, 0.0),
                    (l, 0.0),
                    (l, l),
                    (l - w, l),
                    (l - w, w),
                    (0.0, w),
                ],
                c,
                quarter,
            );
        }
        LayoutKind::Pillars => {
            let n = rng.random_range(2..=6usize);
            let mut placed: Vec<(Vec2, f32)> = Vec::new();
            for _ in 0..200 {
                if placed.len() == n {
                    break;
                }
                let half = 0.5 * rng.random_range(0.3..0.6f32);
                let p = Vec2::new(
                    rng.random_range(0.6 + half..l - 0.6 - half),
                    rng.random_range(0.6 + half..l - 0.6 - half),
                );
                let ok = placed.iter().all(|(q, hq)| {
                    let d = (p - *q).abs();
                    d.x - half - hq >= 0.75 || d.y - half - hq >= 0.75
                });
                if ok {
                    placed.push((p, half));
                }
            }
            for (i, (p, h)) in placed.iter().enumerate() {
                map.obstacles.push(Polygon::rect(*p - *h, *p + *h));
                map.obstacle_names.push(format!("pillar {i}"));
            }
        }
        LayoutKind::Lane => {
            let w = rng.random_range(0.65..1.0f32);
            let half = 0.5 * rng.random_range(0.3..0.5f32);
            let gap = rng.random_range(0.5..1.0f32);
            let pitch = 2.0 * half + gap;
            let cy = rng.random_range(0.35 * l..0.65 * l);
            let x0 = rng.random_range(0.3 * l..0.45 * l);
            // 2 to 4 pillars per row, as many as fit 0.3 m inside the square (in a small square
            // one pair: a gap between two pillars).
            let fit = ((l - 0.3 - x0 + gap) / pitch).floor() as usize;
            let n = rng.random_range(2..=4usize).min(fit).max(1);
            for k in 0..n {
                let x = x0 + half + k as f32 * pitch;
                for (side, y) in [
                    ("left", cy + 0.5 * w + half),
                    ("right", cy - 0.5 * w - half),
                ] {
                    let p = rot(Vec2::new(x, y), c, quarter);
                    map.obstacles
                        .push(Polygon::rect(p - Vec2::splat(half), p + Vec2::splat(half)));
                    map.obstacle_names.push(format!("pillar {side} {k}"));
                }
            }
            let center = rot(Vec2::new(x0 + half, cy), c, quarter);
            let axis = rot(Vec2::new(1.0, 0.0), Vec2::ZERO, quarter);
            doorway = Some(Doorway {
                center,
                axis,
                width_m: w,
                length_m: (n - 1) as f32 * pitch,
            });
        }
    }
    Layout { kind, map, doorway }
}

/// Whether the straight segment `a → b` keeps at least `c` from every wall of `map` (sampled
/// every 5 cm, both ends included).
pub fn segment_clear(map: &Map, a: Vec2, b: Vec2, c: f32) -> bool {
    let n = ((b - a).length() / 0.05).ceil().max(1.0) as usize;
    (0..=n).all(|k| {
        let p = a.lerp(b, k as f32 / n as f32);
        map.is_free(p) && map.distance_to_walls(p) >= c
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn a_regime_parses_from_its_name_and_nothing_else() {
        for r in [SleRegime::Empty, SleRegime::Buildings] {
            assert_eq!(r.name().parse::<SleRegime>(), Ok(r));
        }
        let err = "forest".parse::<SleRegime>().unwrap_err();
        assert!(
            err.contains("\"forest\"") && err.contains("`buildings`"),
            "{err}"
        );
    }

    #[test]
    fn every_layout_kind_is_drawn_and_every_map_is_valid() {
        let mut seen = std::collections::HashSet::new();
        for seed in 0..400u64 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            for size in [3.0f32, 6.0, 8.0, 12.0] {
                let lay = draw_layout(size, &mut rng);
                lay.map
                    .validate()
                    .unwrap_or_else(|e| panic!("seed {seed}, L {size}, {:?}: {e}", lay.kind));
                let (lo, hi) = lay.map.bounds();
                assert!(
                    lo.x >= -1e-4 && lo.y >= -1e-4 && hi.x <= size + 1e-4 && hi.y <= size + 1e-4,
                    "layout leaves the square"
                );
                if let Some(d) = lay.doorway {
                    assert!(
                        lay.map.is_free(d.center),
                        "the doorway's centre is not free"
                    );
                    let clear = lay.map.distance_to_walls(d.center);
                    assert!(
                        (clear - 0.5 * d.width_m).abs() < 0.02,
                        "the doorway's centre is {clear} m from the jambs, width {}",
                        d.width_m
                    );
                }
                seen.insert(format!("{:?}", lay.kind));
            }
        }
        assert_eq!(seen.len(), 6, "not every layout kind was drawn: {seen:?}");
    }
}
