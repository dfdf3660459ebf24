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
//! - the robot 0.4–1.0 m from the box in a uniform direction, clear of the walls and the box;
//! - every one of these placements (since 2026-12-25) leaves the robot room to push the box
//!   toward the goal: for one of 24 directions within 60° of the goal's, the robot's centre,
//!   its half length behind the object's narrowest half width, is free, half the robot's width
//!   plus the collision margin from the walls, with no wall between it and the box (a draw
//!   without is drawn again). Before, a wide robot could start with the box pressed into a
//!   corridor's dead end and the goal on its own side, which no pusher solves (3 of 400 fresh
//!   episodes for the Waffle Pi with `mixed` objects; docs/results.md, "part 9").
//!
//! The observation and the actions are the paper's, so one network runs in both regimes.
//!
//! ## Clutter (`SleRegime::BuildingsClutter`, `buildings_clutter`)
//!
//! The same layouts, drawn from the same stream, then furnished (only in this regime: the
//! `buildings` regime's draws do not move; [`add_clutter`]):
//! - 1 to `min(4, ⌈L² / 16⌉)` *tables*: four legs at the corners of a rectangle whose sides
//!   are 0.45–0.6 m, each with a *chair* on each side with probability ½ (four legs, sides
//!   0.3–0.45 m, 0.3–0.45 m from the table's row of legs), and 0–2 lone chairs;
//! - a piece's legs alike: squares of side, or discs (octagons) of diameter, 3–8 cm
//!   ([`LEG_SIZE_M`]); every two legs of the layout at least 0.3 m apart centre to centre, the
//!   legs of a piece 0.3–0.6 m apart along its sides ([`LEG_SPACING_M`]); each piece turned
//!   at random;
//! - the legs keep 0.35 m from the layout's walls, and 0.8 m from a door's or a lane's
//!   passage (its axis from 0.5 m before the opening to 0.5 m past its end), so clutter never
//!   closes a doorway;
//! - in half of the episodes whose first table could hold the object *the box starts under
//!   it*: that table is 0.55–0.6 m across, the box's centre within 3 cm of the table's centre,
//!   turned with the table ±0.05 rad (a box that does not fit there starts as in the other
//!   episodes); the robot 0.4–1.0 m away clear of everything (between the legs or outside),
//!   the goal at least 0.35 m from every wall and 1 m from the box, the straight segment to it
//!   0.15 m from every wall and leg (between two legs, not through one);
//! - a layout with no room for a piece (a narrow corridor) has none of it;
//! - the other episodes are placed by the building regime's rules (with the legs as walls:
//!   the box's "wall close by" is often a leg).
//!
//! A leg is a map obstacle named `table 0 leg 2`, `chair 0.1 leg 3` (the second chair of table
//! 0), `chair 1 leg 0` (the second lone chair): the physics, the lidar and the planner see them as they
//! see any wall.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use tsd_decomp::{Map, ObjectSpec, Polygon};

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
    /// The building regime with clutter: its layouts furnished with tables and chairs, whose
    /// legs the box may start among (see the module documentation).
    BuildingsClutter,
}

impl SleRegime {
    /// The regime's name (`empty`, `buildings`, `buildings_clutter`).
    pub fn name(self) -> &'static str {
        match self {
            SleRegime::Empty => "empty",
            SleRegime::Buildings => "buildings",
            SleRegime::BuildingsClutter => "buildings_clutter",
        }
    }

    /// Whether the resets draw building layouts (`buildings`, `buildings_clutter`).
    pub fn draws_layouts(self) -> bool {
        self != SleRegime::Empty
    }

    /// Whether the layouts are furnished with clutter (`buildings_clutter`).
    pub fn clutter(self) -> bool {
        self == SleRegime::BuildingsClutter
    }
}

impl std::str::FromStr for SleRegime {
    type Err = String;

    /// `empty`, `buildings` or `buildings_clutter` (`tsd train --sle-regime`,
    /// `tsd.train(sle_regime=...)`).
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "empty" => Ok(SleRegime::Empty),
            "buildings" => Ok(SleRegime::Buildings),
            "buildings_clutter" => Ok(SleRegime::BuildingsClutter),
            other => Err(format!(
                "unknown SLE regime {other:?} (expected `empty`, `buildings` or `buildings_clutter`)"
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
    /// The furniture whose legs [`add_clutter`] put in the map (none without clutter).
    pub furniture: Vec<Furniture>,
    /// The table of `furniture` the box starts under, if any.
    pub box_under: Option<usize>,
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

/// Draw one layout of the building regime in an `size × size` square (`size ≥ 3`), for the
/// paper's box.
pub fn draw_layout(size: f32, rng: &mut ChaCha8Rng) -> Layout {
    draw_layout_for(size, &ObjectSpec::default(), rng)
}

/// The passage width `w` drawn for a layout, widened for an object larger than the paper's
/// box: at least the object's largest extent plus `margin_m` (for the paper's box no drawn
/// width is below that, so its layouts do not move).
fn passage_for(w: f32, object: &ObjectSpec, margin_m: f32) -> f32 {
    let (hx, hy) = object.shape.half_extents();
    w.max(2.0 * hx.max(hy) + margin_m)
}

/// Draw one layout of the building regime in an `size × size` square (`size ≥ 3`) for
/// `object`: the layouts of [`draw_layout`], from the same stream, with a doorway at least
/// the object's largest extent + 0.2 m wide and a lane at least its extent + 0.25 m (the
/// paper's box: 0.6 and 0.65 m, below every drawn width).
pub fn draw_layout_for(size: f32, object: &ObjectSpec, rng: &mut ChaCha8Rng) -> Layout {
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
            let w = passage_for(rng.random_range(0.8..1.0f32), object, 0.2);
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
            let w = passage_for(rng.random_range(0.65..1.0f32), object, 0.25);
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
    Layout {
        kind,
        map,
        doorway,
        furniture: Vec::new(),
        box_under: None,
    }
}

/// The sizes of a leg (a square's side or a disc's diameter), m.
pub const LEG_SIZE_M: (f32, f32) = (0.03, 0.08);
/// The spacing of the legs of one piece of furniture along its sides, m; also the least
/// distance between any two legs of a layout (the first value).
pub const LEG_SPACING_M: (f32, f32) = (0.3, 0.6);
/// How far the legs keep from the layout's walls, m.
const LEG_WALL_CLEARANCE_M: f32 = 0.35;
/// How far the legs keep from a doorway's or a lane's passage, m.
const LEG_PASSAGE_CLEARANCE_M: f32 = 0.8;
/// Draws of a piece's position before it is given up.
const FURNITURE_TRIES: usize = 60;

/// What a piece of furniture is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FurnitureKind {
    /// A table (the box may start under one).
    Table,
    /// A chair.
    Chair,
}

/// A piece of furniture: four legs at the corners of a rectangle.
#[derive(Clone, Debug, PartialEq)]
pub struct Furniture {
    /// A table or a chair.
    pub kind: FurnitureKind,
    /// The rectangle's centre, m.
    pub center: Vec2,
    /// The rectangle's turn, rad.
    pub yaw_rad: f32,
    /// The rectangle's sides (the spacing of the legs), m.
    pub sides_m: (f32, f32),
    /// A leg's size (a square's side, a disc's diameter), m.
    pub leg_size_m: f32,
    /// Whether the legs are discs (octagons) rather than squares.
    pub round_legs: bool,
    /// The legs' centres, m.
    pub legs: [Vec2; 4],
}

impl Furniture {
    /// A piece at `center` turned by `yaw` with `sides`; its legs' centres.
    fn new(
        kind: FurnitureKind,
        center: Vec2,
        yaw: f32,
        sides: (f32, f32),
        leg: f32,
        round: bool,
    ) -> Furniture {
        let rot = Vec2::from_angle(yaw);
        let (hx, hy) = (0.5 * sides.0, 0.5 * sides.1);
        let legs = [(hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy)]
            .map(|(x, y)| center + rot.rotate(Vec2::new(x, y)));
        Furniture {
            kind,
            center,
            yaw_rad: yaw,
            sides_m: sides,
            leg_size_m: leg,
            round_legs: round,
            legs,
        }
    }

    /// The polygon of leg `i`.
    pub fn leg_polygon(&self, i: usize) -> Polygon {
        let c = self.legs[i];
        let h = 0.5 * self.leg_size_m;
        let points = if self.round_legs {
            (0..8)
                .map(|k| {
                    let a = self.yaw_rad + std::f32::consts::TAU * (k as f32 + 0.5) / 8.0;
                    c + Vec2::from_angle(a) * h
                })
                .collect()
        } else {
            let rot = Vec2::from_angle(self.yaw_rad);
            [(h, h), (-h, h), (-h, -h), (h, -h)]
                .iter()
                .map(|&(x, y)| c + rot.rotate(Vec2::new(x, y)))
                .collect()
        };
        Polygon::new(points)
    }

    /// Whether `p` lies inside the rectangle of the legs' centres.
    pub fn holds(&self, p: Vec2) -> bool {
        let local = Vec2::from_angle(-self.yaw_rad).rotate(p - self.center);
        local.x.abs() < 0.5 * self.sides_m.0 && local.y.abs() < 0.5 * self.sides_m.1
    }
}

/// Distance from `p` to the segment `a → b`.
fn segment_distance(p: Vec2, a: Vec2, b: Vec2) -> f32 {
    let ab = b - a;
    let t = if ab.length_squared() > 0.0 {
        ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a + ab * t - p).length()
}

/// The most the box under a table is turned from the table, rad.
pub(crate) const UNDER_TABLE_TURN_RAD: f32 = 0.05;

/// Whether a box of `object` could start under a table of `sides` with legs of `leg` m,
/// turned with it (the inner gap leaves 1 cm a side at the worst turn).
fn fits_under(object: &ObjectSpec, sides: (f32, f32), leg: f32) -> bool {
    let (hx, hy) = object.shape.half_extents();
    let (s, c) = (UNDER_TABLE_TURN_RAD.sin(), UNDER_TABLE_TURN_RAD.cos());
    let (ex, ey) = (hx * c + hy * s, hx * s + hy * c);
    2.0 * ex + leg + 0.02 <= sides.0 && 2.0 * ey + leg + 0.02 <= sides.1
}

/// Furnish `layout` (in an `size × size` square) with tables and chairs drawn from `rng`, and
/// decide whether the box starts under the first table (when `object` fits there); see the
/// module documentation. The layout's map stays valid.
pub fn add_clutter(layout: &mut Layout, size: f32, object: &ObjectSpec, rng: &mut ChaCha8Rng) {
    let base = layout.map.clone();
    let passage = layout.doorway.map(|d| {
        (
            d.center - d.axis * 0.5,
            d.center + d.axis * (d.length_m + 0.5),
        )
    });
    let mut legs: Vec<Vec2> = Vec::new();
    let mut pieces: Vec<Furniture> = Vec::new();
    // Names: table i, chair i.k (the k-th chair of table i), chair j (a lone chair).
    let mut names: Vec<String> = Vec::new();
    let (mut tables, mut lone) = (0usize, 0usize);
    let fits = |f: &Furniture, legs: &[Vec2]| {
        f.legs.iter().all(|&p| {
            base.is_free(p)
                && base.distance_to_walls(p) >= LEG_WALL_CLEARANCE_M
                && passage.is_none_or(|(a, b)| segment_distance(p, a, b) >= LEG_PASSAGE_CLEARANCE_M)
                && legs.iter().all(|q| (p - *q).length() >= LEG_SPACING_M.0)
        })
    };
    let under = rng.random_bool(0.5);
    let n_tables = rng.random_range(1..=((size * size / 16.0).ceil() as usize).clamp(1, 4));
    let (lo, hi) = base.bounds();
    for t in 0..n_tables + rng.random_range(0..=2usize) {
        let table = t < n_tables;
        let host = table && t == 0 && under;
        let (kind, range) = if host {
            (FurnitureKind::Table, (0.55, 0.6))
        } else if table {
            (FurnitureKind::Table, (0.45, 0.6))
        } else {
            (FurnitureKind::Chair, (0.3, 0.45))
        };
        let sides = (
            rng.random_range(range.0..=range.1),
            rng.random_range(range.0..=range.1),
        );
        let leg = rng.random_range(LEG_SIZE_M.0..=LEG_SIZE_M.1);
        let round = rng.random_bool(0.5);
        let placed = (0..FURNITURE_TRIES).find_map(|_| {
            let c = Vec2::new(rng.random_range(lo.x..hi.x), rng.random_range(lo.y..hi.y));
            let yaw = rng.random_range(0.0..std::f32::consts::FRAC_PI_2);
            let f = Furniture::new(kind, c, yaw, sides, leg, round);
            fits(&f, &legs).then_some(f)
        });
        let Some(f) = placed else { continue };
        if host && fits_under(object, sides, leg) {
            layout.box_under = Some(pieces.len());
        }
        legs.extend(f.legs);
        names.push(if table {
            tables += 1;
            format!("table {}", tables - 1)
        } else {
            lone += 1;
            format!("chair {}", lone - 1)
        });
        let (centre, yaw) = (f.center, f.yaw_rad);
        let half = (0.5 * f.sides_m.0, 0.5 * f.sides_m.1);
        pieces.push(f);
        if !table {
            continue;
        }
        // A chair on each side with probability ½, its row of legs 0.3–0.45 m from the table's.
        let mut chairs = 0;
        for side in 0..4u32 {
            if !rng.random_bool(0.5) {
                continue;
            }
            let chair = (
                rng.random_range(0.3..=0.45f32),
                rng.random_range(0.3..=0.45f32),
            );
            let gap = rng.random_range(0.3..=0.45f32);
            let leg = rng.random_range(LEG_SIZE_M.0..=LEG_SIZE_M.1);
            let round = rng.random_bool(0.5);
            let a = yaw + std::f32::consts::FRAC_PI_2 * side as f32;
            // Along the side's normal: the table's half size, the gap, the chair's half depth.
            let (reach, depth) = if side % 2 == 0 {
                (half.0, chair.0)
            } else {
                (half.1, chair.1)
            };
            let c = centre + Vec2::from_angle(a) * (reach + gap + 0.5 * depth);
            let f = Furniture::new(FurnitureKind::Chair, c, yaw, chair, leg, round);
            if fits(&f, &legs) {
                legs.extend(f.legs);
                pieces.push(f);
                names.push(format!("chair {}.{chairs}", tables - 1));
                chairs += 1;
            }
        }
    }
    for (f, name) in pieces.iter().zip(&names) {
        for k in 0..4 {
            layout.map.obstacles.push(f.leg_polygon(k));
            layout.map.obstacle_names.push(format!("{name} leg {k}"));
        }
    }
    layout.furniture = pieces;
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
