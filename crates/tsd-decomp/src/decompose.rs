//! Algorithms 3 and 4: cutting the midpoint chain into sub-task spaces and placing sub-goals.
//!
//! **Sub-task spaces (Algorithm 3).** The chain is cut greedily into consecutive pieces: a
//! piece grows midpoint by midpoint while its axis-aligned bounding box, grown by
//! [`DecompConfig::margin_m`] on every side, still fits in an `L × L` square. The squares
//! are **axis-aligned** (yaw 0) and centred on the piece's bounding box, so the piece keeps
//! at least the margin from the square's sides (room for the box and the robot behind it).
//! Consecutive pieces share their joint midpoint, so consecutive sub-task spaces overlap
//! there. When the last piece comes out shorter than the one before it, the cut between them
//! moves back until their lengths are balanced, as long as the last piece still fits.
//! Each sub-task space's polygons are the square intersected with the free space, computed
//! exactly by clipping the map's rings against the square ([`crate::clip`]).
//!
//! **Sub-goals (Algorithm 4).** A piece of arc length `ℓ` gets `n = ceil(ℓ / d_max)`
//! sub-goals spaced evenly, `ℓ / n` apart along the chain, the last at the piece's end;
//! so no hop is longer than `d_max` and no hop is needlessly short. With
//! [`DecompConfig::visible_subgoals`] (the default), every sub-goal is also in sight of the
//! previous one (the straight segment between them keeps the clearance from every wall): a
//! hop that is not is split at the midpoint nearest its middle, recursively, so extra
//! sub-goals appear only around corners. The last sub-goal is the goal.

use serde::{Deserialize, Serialize};

use crate::box_clearance::DEFAULT_CLEARANCE_M;
use crate::box_clearance::MIN_CLEARANCE_M;
use crate::clip::free_space_in_square;
use crate::midpoints::{arc_lengths, fill_segment, midpoint_chain, segment_clear, MidpointConfig};
use crate::object::ObjectSpec;
use crate::object::PAPER_ROBOT_RADIUS_M;
use crate::passages::{align_doorways, find_passages, SubgoalRole, DOORWAY_MAX_LENGTH_M};
use crate::{ClearanceField, DecompError, Map, Plan, Result, SubTaskSpace, Vec2, WallIndex};

/// The smallest `d_max` accepted, m.
pub const MIN_SUBGOAL_DISTANCE_M: f32 = 0.1;

/// The smallest midpoint spacing accepted, m (a finer chain costs time and memory in
/// proportion: 0.01 m puts 10,000 midpoints on a 100 m path).
pub const MIN_SPACING_M: f32 = 0.01;

/// The SLE side `L` of every entry point when the caller gives none (`tsd decompose`,
/// `tsd eval`, `tsd.decompose`, `tsd.evaluate`, `DecompConfig::default()`), m: the largest
/// side the paper trained.
pub const DEFAULT_SLE_SIZE_M: f32 = 12.0;

/// The largest default `d_max`, m (see [`default_max_subgoal_distance`]).
pub const MAX_DEFAULT_SUBGOAL_DISTANCE_M: f32 = 4.0;

/// The default `d_max` for an SLE side `L`, m: `L / 2` (the most [`DecompConfig::validate`]
/// accepts), capped at [`MAX_DEFAULT_SUBGOAL_DISTANCE_M`].
pub fn default_max_subgoal_distance(sle_size_m: f32) -> f32 {
    (sle_size_m / 2.0).min(MAX_DEFAULT_SUBGOAL_DISTANCE_M)
}

/// Parameters of task space decomposition.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DecompConfig {
    /// The SLE side `L`, m: each sub-task space is an `L × L` square (default
    /// [`DEFAULT_SLE_SIZE_M`], 12; the paper uses 6, 8 and 12; at least 3).
    pub sle_size_m: f32,
    /// The largest arc length between consecutive sub-goals `d_max`, m (default
    /// [`default_max_subgoal_distance`] of the default `L`, 4; the paper uses 2, 4 and 6; at
    /// most `L / 2`).
    pub max_subgoal_distance_m: f32,
    /// The clearance the box's centre keeps from every wall, m (default
    /// [`DEFAULT_CLEARANCE_M`], the box's half-diagonal plus 0.1 m).
    pub clearance_m: f32,
    /// The clearance grid's cell, m (default 0.05).
    pub cell_m: f32,
    /// The distance every midpoint of a piece keeps from the sides of its square, m (default 1).
    pub margin_m: f32,
    /// The largest distance between consecutive midpoints, m (default 0.25).
    pub spacing_m: f32,
    /// Clearance beyond which the midpoint path is not pushed away from walls, m (default 1).
    pub comfort_clearance_m: f32,
    /// Weight of the low-clearance penalty of the midpoint path (default 2).
    pub clearance_weight: f32,
    /// Whether each sub-goal must be in sight of the previous one (the straight segment between
    /// them keeps `clearance_m` from every wall), adding sub-goals around corners where it is
    /// not (default true). The policy heads straight for its goal, so a sub-goal behind a wall
    /// would lead it into the wall.
    pub visible_subgoals: bool,
    /// How much more than `clearance_m` the straight segment between consecutive sub-goals
    /// keeps from every wall for them to count as in sight, m (default 0.25). The box drifts
    /// sideways while it is pushed; this keeps its straight-line path off wall tips. Where the
    /// chain itself keeps less (a narrow passage), a hop counts as in sight when it keeps what
    /// the chain keeps along it, less 3 cm.
    pub sight_margin_m: f32,
    /// The least clearance the chain may keep where the free space is narrower than
    /// `clearance_m` allows, m (default [`crate::MIN_CLEARANCE_M`], the box's half-width plus 5 cm);
    /// equal to `clearance_m`, narrower passages are closed (the paper's planner,
    /// [`DecompConfig::paper`]).
    pub min_clearance_m: f32,
    /// Extra cost of the chain going below `clearance_m` (see [`MidpointConfig::tight_weight`];
    /// default 20).
    pub tight_weight: f32,
    /// Passages narrower than this (twice the chain's clearance) are reported in the plan, and
    /// short ones (doorways, gaps between pillars) get sub-goals on their axis before and after
    /// them, m (default 1.2; 0 turns both off).
    pub narrow_width_m: f32,
    /// How far before and after a doorway its axis sub-goals stand, m (default 0.8).
    pub passage_approach_m: f32,
    /// The largest distance between sub-goals where the chain runs through a narrow passage
    /// (clearance below `narrow_width_m / 2`), m (default 1.0; at most `d_max` is used): short
    /// hops keep re-centring a box that drifts toward a wall close by.
    pub passage_subgoal_distance_m: f32,
    /// A narrow passage this long or shorter (chain arc length) is a doorway, entered straight
    /// on its axis, m (default [`DOORWAY_MAX_LENGTH_M`], 2).
    pub doorway_max_length_m: f32,
    /// The object this configuration was made for by [`DecompConfig::for_object`] (`None`: the
    /// paper's box). Not read from or written to files: it names the object in a refusal
    /// ([`DecompError::TooNarrow`]) and sizes the search for a doorway's middle.
    #[serde(skip)]
    pub object: Option<ObjectSpec>,
}

impl Default for DecompConfig {
    fn default() -> Self {
        let m = MidpointConfig::default();
        DecompConfig {
            sle_size_m: DEFAULT_SLE_SIZE_M,
            max_subgoal_distance_m: default_max_subgoal_distance(DEFAULT_SLE_SIZE_M),
            clearance_m: DEFAULT_CLEARANCE_M,
            cell_m: crate::clearance::DEFAULT_CELL_M,
            margin_m: 1.0,
            spacing_m: m.spacing_m,
            comfort_clearance_m: m.comfort_clearance_m,
            clearance_weight: m.clearance_weight,
            visible_subgoals: true,
            sight_margin_m: 0.25,
            min_clearance_m: m.min_clearance_m,
            tight_weight: m.tight_weight,
            narrow_width_m: 1.2,
            passage_approach_m: 0.8,
            passage_subgoal_distance_m: 1.0,
            doorway_max_length_m: DOORWAY_MAX_LENGTH_M,
            object: None,
        }
    }
}

impl DecompConfig {
    /// This configuration for pushing `object` with a robot of circumradius `robot_radius_m`.
    ///
    /// Every distance that was sized for the paper's 0.4 m box and 0.105 m robot follows the
    /// pair; `self`'s values are read as the paper box's, so a tuned configuration stays
    /// tuned (e.g. the TurtleBot3 world's `clearance_m = 0.25`, the paper box's least
    /// clearance, becomes the new object's least clearance):
    ///
    /// - **clearances** (`clearance_m`, `min_clearance_m`, `comfort_clearance_m`, and half of
    ///   `narrow_width_m`) go through one monotone map `f` with `f(0.25) = ` the object's
    ///   [`ObjectSpec::min_clearance_m`] (half-width + 5 cm), `f(0.383) = ` its
    ///   [`ObjectSpec::comfort_clearance_m`] (turning radius + 0.1 m), linear between them and
    ///   shifted by the same amounts below and above. A configuration that closes narrow
    ///   passages (`min_clearance_m == clearance_m`, the paper's planner) keeps closing them;
    ///   `narrow_width_m = 0` (passage handling off) stays off;
    /// - **lengths along the path**: `passage_approach_m` (the box must be square on a
    ///   doorway's axis before it, with the robot behind it, and clear of it after) grows by the
    ///   object's turning radius and the robot's radius beyond the paper pair's;
    ///   `passage_subgoal_distance_m` and `doorway_max_length_m` (a wider object's narrow run
    ///   around a doorway is longer) by the turning radius, twice for the doorway length;
    ///   `margin_m` (room in the SLE square for the object and the robot behind it) by the
    ///   turning radius and the robot's diameter;
    /// - unchanged: the SLE side, `d_max`, the cell, the midpoint spacing, the sight margin and
    ///   the weights (they belong to the policy and the grid, not to the object).
    ///
    /// The paper's box with the paper robot gives back `self` unchanged.
    pub fn for_object(mut self, object: &ObjectSpec, robot_radius_m: f32) -> DecompConfig {
        let paper = ObjectSpec::default();
        let robot_delta = if robot_radius_m.is_finite() && robot_radius_m > 0.0 {
            robot_radius_m - PAPER_ROBOT_RADIUS_M
        } else {
            0.0
        };
        if object.shape == paper.shape && robot_delta == 0.0 {
            // Mass and friction do not change the geometry.
            if *object != paper {
                self.object = Some(*object);
            }
            return self;
        }
        let (min0, comfort0) = (MIN_CLEARANCE_M, DEFAULT_CLEARANCE_M);
        let (min1, comfort1) = (object.min_clearance_m(), object.comfort_clearance_m());
        let same_shape = object.shape == paper.shape;
        let f = |c: f32| -> f32 {
            if same_shape {
                // Only the robot differs: the object's clearances stay as they are.
                c
            } else if c == min0 {
                min1
            } else if c == comfort0 {
                comfort1
            } else if c < min0 {
                c - min0 + min1
            } else if c > comfort0 {
                c - comfort0 + comfort1
            } else {
                min1 + (c - min0) / (comfort0 - min0) * (comfort1 - min1)
            }
        };
        let closes_narrow = self.min_clearance_m >= self.clearance_m;
        let turn_delta = object.shape.turn_radius() - paper.shape.turn_radius();
        self.clearance_m = f(self.clearance_m).max(f32::EPSILON);
        self.min_clearance_m = if closes_narrow {
            self.clearance_m
        } else {
            f(self.min_clearance_m).clamp(f32::EPSILON, self.clearance_m)
        };
        self.comfort_clearance_m = f(self.comfort_clearance_m).max(0.0);
        if self.narrow_width_m > 0.0 {
            self.narrow_width_m = (2.0 * f(0.5 * self.narrow_width_m)).max(0.0);
        }
        self.passage_approach_m = (self.passage_approach_m + turn_delta + robot_delta).max(0.0);
        self.passage_subgoal_distance_m = (self.passage_subgoal_distance_m + turn_delta).max(0.25);
        self.doorway_max_length_m = (self.doorway_max_length_m + 2.0 * turn_delta).max(0.0);
        self.margin_m = (self.margin_m + turn_delta + 2.0 * robot_delta).max(0.0);
        self.object = Some(*object);
        self
    }

    /// How a refusal names the object planned for: `the box 0.60 × 0.60 m`.
    pub fn object_description(&self) -> String {
        crate::midpoints::describe_object(self.object.as_ref())
    }

    /// How far to either side of a doorway's narrowest chain point its middle is looked for,
    /// m: 0.4 for the paper's box, plus the object's turning radius beyond it.
    fn doorway_centre_span_m(&self) -> f32 {
        const PAPER_SPAN_M: f32 = 0.4;
        match &self.object {
            None => PAPER_SPAN_M,
            Some(o) => {
                PAPER_SPAN_M + o.shape.turn_radius() - ObjectSpec::default().shape.turn_radius()
            }
        }
        .max(0.05)
    }

    /// The default configuration for SLE side `L` with the default `d_max` of that side
    /// ([`default_max_subgoal_distance`]).
    pub fn for_sle(sle_size_m: f32) -> DecompConfig {
        DecompConfig::new(sle_size_m, default_max_subgoal_distance(sle_size_m))
    }

    /// The default configuration for SLE side `sle_size_m` and sub-goal distance `d_max`.
    pub fn new(sle_size_m: f32, max_subgoal_distance_m: f32) -> DecompConfig {
        DecompConfig {
            sle_size_m,
            max_subgoal_distance_m,
            ..DecompConfig::default()
        }
    }

    /// The planner of the paper's reproduction (`tsd reproduce`): the clearance is kept
    /// everywhere (`min_clearance_m = clearance_m`, narrower passages closed), no passage
    /// handling, sub-goals by Algorithm 4 and the sight rule only.
    pub fn paper(sle_size_m: f32, max_subgoal_distance_m: f32) -> DecompConfig {
        DecompConfig {
            min_clearance_m: DEFAULT_CLEARANCE_M,
            narrow_width_m: 0.0,
            ..DecompConfig::new(sle_size_m, max_subgoal_distance_m)
        }
    }

    /// The midpoint generation part of the configuration.
    pub fn midpoint_config(&self) -> MidpointConfig {
        MidpointConfig {
            clearance_m: self.clearance_m,
            spacing_m: self.spacing_m,
            comfort_clearance_m: self.comfort_clearance_m,
            clearance_weight: self.clearance_weight,
            min_clearance_m: self.min_clearance_m,
            tight_weight: self.tight_weight,
            exact_gaps: self.object.is_some(),
        }
    }

    /// Check every field's range; errors are [`DecompError::BadParameter`] naming the field.
    pub fn validate(&self) -> Result<()> {
        let bad = |name: &str, value: f32, problem: String| DecompError::BadParameter {
            name: name.into(),
            value: value as f64,
            problem,
        };
        let l = self.sle_size_m;
        if !l.is_finite() || l < 3.0 {
            return Err(bad(
                "sle_size_m",
                l,
                "the SLE side must be a finite length of at least 3 m".into(),
            ));
        }
        let d = self.max_subgoal_distance_m;
        if !d.is_finite() || d <= 0.0 {
            return Err(bad(
                "max_subgoal_distance_m",
                d,
                "the sub-goal distance must be a positive finite length".into(),
            ));
        }
        if d < MIN_SUBGOAL_DISTANCE_M {
            return Err(bad(
                "max_subgoal_distance_m",
                d,
                format!(
                    "the sub-goal distance must be at least {MIN_SUBGOAL_DISTANCE_M} m (a \
                     sub-goal is reached within 0.5 m; a tinier one asks for countless sub-goals)"
                ),
            ));
        }
        if d > l / 2.0 {
            return Err(bad(
                "max_subgoal_distance_m",
                d,
                format!(
                    "the sub-goal distance may not exceed half the SLE side ({:.3} m): the \
                     policy never saw a goal that far",
                    l / 2.0
                ),
            ));
        }
        if !self.cell_m.is_finite() || self.cell_m <= 0.0 || self.cell_m > 0.5 {
            return Err(bad(
                "cell_m",
                self.cell_m,
                "the grid cell must be a finite length in (0, 0.5] m".into(),
            ));
        }
        if self.spacing_m < MIN_SPACING_M {
            return Err(bad(
                "spacing_m",
                self.spacing_m,
                format!("the midpoint spacing must be at least {MIN_SPACING_M} m"),
            ));
        }
        self.midpoint_config().validate()?;
        let m = self.margin_m;
        if !m.is_finite() || m < 0.0 {
            return Err(bad(
                "margin_m",
                m,
                "the margin must be a finite length >= 0".into(),
            ));
        }
        for (name, v) in [
            ("narrow_width_m", self.narrow_width_m),
            ("passage_approach_m", self.passage_approach_m),
            ("doorway_max_length_m", self.doorway_max_length_m),
        ] {
            if !v.is_finite() || v < 0.0 {
                return Err(bad(name, v, "must be a finite length >= 0".into()));
            }
        }
        let v = self.passage_subgoal_distance_m;
        if !v.is_finite() || v < 0.25 {
            return Err(bad(
                "passage_subgoal_distance_m",
                v,
                "must be a finite length >= 0.25 m".into(),
            ));
        }
        let sm = self.sight_margin_m;
        if !sm.is_finite() || sm < 0.0 {
            return Err(bad(
                "sight_margin_m",
                sm,
                "the sight margin must be a finite length >= 0".into(),
            ));
        }
        if l - 2.0 * m < 2.0 * self.spacing_m {
            return Err(bad(
                "margin_m",
                m,
                format!(
                    "the SLE side {l} m minus twice the margin leaves less than two midpoint \
                     spacings ({} m) for the path",
                    2.0 * self.spacing_m
                ),
            ));
        }
        Ok(())
    }
}

/// A map prepared for decomposition: its clearance field and wall index, built once and
/// reused for any number of tasks and configurations with the same grid cell.
#[derive(Clone, Debug)]
pub struct Decomposer {
    map: Map,
    field: ClearanceField,
    walls: WallIndex,
    /// The fine cell, m (the field's own cell unless `coarse`).
    cell_m: f32,
    /// Whether the map is too large for one fine grid: `field` is then the coarse field and
    /// the chain is planned coarse-to-fine ([`crate::coarse`]).
    coarse: bool,
}

impl Decomposer {
    /// Rasterise `map` with cells of `cell_m` and index its walls. A map whose grid at
    /// `cell_m` would exceed [`crate::clearance::MAX_CELLS`] is rasterised coarsely instead
    /// and planned coarse-to-fine ([`crate::coarse`]); errors when even the coarsest grid
    /// of [`crate::coarse::COARSE_CELLS_M`] is too large.
    pub fn new(map: &Map, cell_m: f32) -> Result<Decomposer> {
        if crate::coarse::needs_coarse(map, cell_m) {
            if let Some(coarse_m) = crate::coarse::coarse_cell_m(map) {
                return Ok(Decomposer {
                    map: map.clone(),
                    field: crate::coarse::coarse_field(map, coarse_m),
                    walls: WallIndex::new(map),
                    cell_m,
                    coarse: true,
                });
            }
        }
        Ok(Decomposer {
            map: map.clone(),
            field: ClearanceField::new(map, cell_m)?,
            walls: WallIndex::new(map),
            cell_m,
            coarse: false,
        })
    }

    /// Whether this map is planned coarse-to-fine (its fine grid would be too large).
    pub fn is_coarse(&self) -> bool {
        self.coarse
    }

    /// The map.
    pub fn map(&self) -> &Map {
        &self.map
    }

    /// The clearance field (the coarse one when [`Decomposer::is_coarse`]).
    pub fn field(&self) -> &ClearanceField {
        &self.field
    }

    /// The wall index.
    pub fn walls(&self) -> &WallIndex {
        &self.walls
    }

    /// The sub-goals of the piece `[a, b]` of the chain (the previous sub-goal is its first
    /// midpoint), with their roles: the piece is split at the axis points (`pins`, arc
    /// positions) inside it, each part gets `n = ceil(ℓ / d_max)` evenly spaced sub-goals; with
    /// `cfg.visible_subgoals`, a hop whose end is out of sight of its start is split at the
    /// midpoint nearest its middle, recursively (a hop along one segment of the chain is always
    /// in sight). A hop counts as in sight when its straight segment keeps `clearance_m +
    /// sight_margin_m` from the walls, or, where the chain itself keeps less along the hop, what
    /// the chain keeps less 3 cm (never less than `min_clearance_m`).
    #[allow(clippy::too_many_arguments)] // the chain's parallel arrays and the piece's bounds
    fn piece_subgoals(
        &self,
        points: &[Vec2],
        clearance: &[f32],
        arc: &[f32],
        pins: &[(f32, SubgoalRole)],
        a: usize,
        b: usize,
        cfg: &DecompConfig,
    ) -> Vec<(Vec2, SubgoalRole)> {
        let eps = 1e-4;
        let mut parts: Vec<(f32, SubgoalRole)> = pins
            .iter()
            .filter(|(s, _)| *s > arc[a] + eps && *s < arc[b] - eps)
            .copied()
            .collect();
        let end_role = pins
            .iter()
            .find(|(s, _)| (*s - arc[b]).abs() <= eps)
            .map_or(SubgoalRole::Path, |(_, r)| *r);
        parts.push((arc[b], end_role));
        let mut stops: Vec<(f32, SubgoalRole)> = Vec::new();
        let mut s_prev = arc[a];
        for (s_end, role) in parts {
            let len = s_end - s_prev;
            let mut d = cfg.max_subgoal_distance_m;
            if cfg.narrow_width_m > 0.0 {
                let lo = arc.partition_point(|s| *s < s_prev);
                let hi = arc.partition_point(|s| *s <= s_end).min(clearance.len());
                let kept = clearance[lo.min(hi)..hi]
                    .iter()
                    .copied()
                    .fold(f32::INFINITY, f32::min);
                // The hop from a doorway's entry to its exit stays one hop.
                if kept < 0.5 * cfg.narrow_width_m && role != SubgoalRole::PassageExit {
                    d = d.min(cfg.passage_subgoal_distance_m);
                }
            }
            let n = ((len / d) - 1e-5).ceil().max(1.0) as usize;
            stops.extend((1..n).map(|k| (s_prev + len * k as f32 / n as f32, SubgoalRole::Path)));
            stops.push((s_end, role));
            s_prev = s_end;
        }
        let mut out: Vec<(f32, SubgoalRole)> = Vec::new();
        let mut s0 = arc[a];
        for (s1, role) in stops {
            if cfg.visible_subgoals {
                let mut hop = Vec::new();
                self.split_hidden_hop(points, clearance, arc, s0, s1, cfg, &mut hop);
                let last = hop.len() - 1;
                out.extend(
                    hop.into_iter()
                        .enumerate()
                        .map(|(i, s)| (s, if i == last { role } else { SubgoalRole::Path })),
                );
            } else {
                out.push((s1, role));
            }
            s0 = s1;
        }
        let last = out.len() - 1;
        out.iter()
            .enumerate()
            .map(|(i, (s, role))| {
                let p = if i == last {
                    points[b]
                } else {
                    point_at(points, arc, *s)
                };
                (p, *role)
            })
            .collect()
    }

    /// Push the arc positions of the hop `s0 → s1`, split at chain vertices until every part's
    /// end is in sight of its start (`s0` itself is not pushed).
    #[allow(clippy::too_many_arguments)] // the chain's parallel arrays and the hop's bounds
    fn split_hidden_hop(
        &self,
        points: &[Vec2],
        chain_clearance: &[f32],
        arc: &[f32],
        s0: f32,
        s1: f32,
        cfg: &DecompConfig,
        out: &mut Vec<f32>,
    ) {
        let eps = 1e-5;
        let lo = arc.partition_point(|s| *s <= s0 + eps);
        let hi = arc.partition_point(|s| *s < s1 - eps);
        let (p0, p1) = (point_at(points, arc, s0), point_at(points, arc, s1));
        let step = 0.5 * self.cell_m;
        let mut clearance = cfg.clearance_m + cfg.sight_margin_m;
        if cfg.narrow_width_m > 0.0 {
            // What the chain keeps along the hop (its vertices from just before s0 to just
            // after s1).
            let kept = chain_clearance[lo.saturating_sub(1)..(hi + 1).min(chain_clearance.len())]
                .iter()
                .copied()
                .fold(f32::INFINITY, f32::min);
            clearance = clearance.min((kept - 0.03).max(cfg.min_clearance_m));
        }
        if lo >= hi || segment_clear(&self.walls, p0, p1, clearance, step) {
            out.push(s1);
            return;
        }
        // The vertex strictly inside (s0, s1) nearest the hop's middle (the paper's planner);
        // with passage handling, the chain's sharpest corner inside the hop, so that a hop
        // round a corner is split once, at the corner, not at every resampled midpoint.
        let mid = 0.5 * (s0 + s1);
        let nearest_mid =
            |i: &usize, j: &usize| (arc[*i] - mid).abs().total_cmp(&(arc[*j] - mid).abs());
        let turn = |i: usize| turn_at(points, i);
        let v = if cfg.narrow_width_m > 0.0 {
            (lo..hi)
                .max_by(|i, j| {
                    turn(*i)
                        .total_cmp(&turn(*j))
                        .then_with(|| nearest_mid(j, i))
                })
                .expect("a vertex inside the hop")
        } else {
            (lo..hi)
                .min_by(nearest_mid)
                .expect("a vertex inside the hop")
        };
        self.split_hidden_hop(points, chain_clearance, arc, s0, arc[v], cfg, out);
        self.split_hidden_hop(points, chain_clearance, arc, arc[v], s1, cfg, out);
    }

    /// Decompose the task `start → goal` (the box's centre) with `cfg`; `cfg.cell_m` must be
    /// the decomposer's cell. Errors as [`decompose`].
    pub fn plan(&self, start: Vec2, goal: Vec2, cfg: &DecompConfig) -> Result<Plan> {
        cfg.validate()?;
        if cfg.cell_m != self.cell_m {
            return Err(DecompError::BadParameter {
                name: "cell_m".into(),
                value: cfg.cell_m as f64,
                problem: format!(
                    "this decomposer's grid has {} m cells; build one with the new cell",
                    self.cell_m
                ),
            });
        }
        let chain = if self.coarse {
            crate::coarse::coarse_chain(
                &self.map,
                &self.field,
                &self.walls,
                self.cell_m,
                start,
                goal,
                &cfg.midpoint_config(),
            )
        } else {
            midpoint_chain(
                &self.map,
                &self.field,
                &self.walls,
                start,
                goal,
                &cfg.midpoint_config(),
            )
        };
        let chain = chain.map_err(|mut e| {
            if let DecompError::TooNarrow {
                object,
                object_width_m,
                ..
            } = &mut e
            {
                *object = cfg.object_description();
                *object_width_m = cfg.object.unwrap_or_default().shape.min_width();
            }
            e
        })?;
        let (points, clearance, roles, aligned_centres) = if cfg.narrow_width_m > 0.0 {
            let al = align_doorways(
                &chain.points,
                &chain.clearance_m,
                &self.walls,
                cfg.narrow_width_m,
                cfg.min_clearance_m,
                cfg.passage_approach_m,
                cfg.doorway_max_length_m,
                cfg.doorway_centre_span_m(),
                0.5 * self.cell_m,
            );
            let (pts, roles) = resample_with_roles(&al.vertices, &al.roles, cfg.spacing_m);
            let clr: Vec<f32> = pts.iter().map(|p| self.walls.distance(*p)).collect();
            (pts, clr, roles, al.centres)
        } else {
            let n = chain.points.len();
            (
                chain.points.clone(),
                chain.clearance_m.clone(),
                vec![None; n],
                Vec::new(),
            )
        };
        let passages = if cfg.narrow_width_m > 0.0 {
            find_passages(
                &points,
                &clearance,
                &self.walls,
                cfg.narrow_width_m,
                cfg.clearance_m,
                cfg.doorway_max_length_m,
                &aligned_centres,
            )
        } else {
            Vec::new()
        };
        let points = &points;
        let arc = arc_lengths(points);
        let mut pins: Vec<(f32, SubgoalRole)> = roles
            .iter()
            .zip(&arc)
            .filter_map(|(r, s)| r.map(|r| (*s, r)))
            .collect();
        if cfg.narrow_width_m > 0.0 {
            // In a narrow passage a sub-goal stands at each corner of the chain (a turn of
            // 30° or more), so that hops run along its straight stretches.
            // A corner the chain cuts has several vertices close together: one sub-goal for
            // each cluster (vertices less than 0.6 m apart), at its middle vertex.
            let corners: Vec<usize> = (1..points.len().saturating_sub(1))
                .filter(|&i| clearance[i] < 0.5 * cfg.narrow_width_m && turn_at(points, i) >= 0.3)
                .collect();
            let mut clusters: Vec<Vec<usize>> = Vec::new();
            for i in corners {
                match clusters.last_mut() {
                    Some(c) if arc[i] - arc[*c.last().expect("non-empty")] < 0.6 => c.push(i),
                    _ => clusters.push(vec![i]),
                }
            }
            for c in clusters {
                let s = arc[c[c.len() / 2]];
                if pins.iter().all(|(p, _)| (p - s).abs() > 0.5) {
                    pins.push((s, SubgoalRole::Path));
                }
            }
            pins.sort_by(|a, b| a.0.total_cmp(&b.0));
        }
        let pieces = cut_pieces(points, &arc, cfg.sle_size_m - 2.0 * cfg.margin_m);
        let mut subgoal_roles: Vec<SubgoalRole> = Vec::new();

        let mut subgoals: Vec<[f32; 2]> = Vec::new();
        let mut spaces = Vec::with_capacity(pieces.len());
        for (k, &(a, b)) in pieces.iter().enumerate() {
            let (lo, hi) = crate::geometry::bounds(&points[a..=b]);
            let clipped = free_space_in_square(&self.map, (lo + hi) * 0.5, cfg.sle_size_m);
            let first = subgoals.len();
            for (p, role) in self.piece_subgoals(points, &clearance, &arc, &pins, a, b, cfg) {
                subgoals.push([p.x, p.y]);
                subgoal_roles.push(role);
            }
            if k + 1 == pieces.len() {
                *subgoals.last_mut().expect("every piece has a sub-goal") = [goal.x, goal.y];
            }
            let c = clipped.center;
            let h = cfg.sle_size_m * 0.5;
            spaces.push(SubTaskSpace {
                center: [c.x, c.y],
                yaw_rad: 0.0,
                side_m: cfg.sle_size_m,
                square: [(-h, -h), (h, -h), (h, h), (-h, h)]
                    .iter()
                    .map(|(x, y)| [c.x + x, c.y + y])
                    .collect(),
                polygons: clipped.outer.iter().map(|r| to_arrays(r)).collect(),
                holes: clipped.holes.iter().map(|r| to_arrays(r)).collect(),
                midpoint_range: [a, b],
                subgoal_range: [first, subgoals.len() - 1],
            });
        }
        Ok(Plan {
            map: self.map.name.clone(),
            sle_size_m: cfg.sle_size_m,
            max_subgoal_distance_m: cfg.max_subgoal_distance_m,
            clearance_m: cfg.clearance_m,
            start: [start.x, start.y],
            goal: [goal.x, goal.y],
            midpoints: points.iter().map(|p| [p.x, p.y]).collect(),
            midpoint_clearance_m: clearance,
            subtask_spaces: spaces,
            subgoals,
            subgoal_roles,
            passages,
            path_length_m: *arc.last().unwrap_or(&0.0),
        })
    }
}

/// Decompose the task `start → goal` (the box's centre) in `map`: the midpoint chain
/// (Algorithm 2), the sub-task spaces (Algorithm 3) and the sub-goals (Algorithm 4).
///
/// Deterministic: the same inputs give the same plan. Errors: a parameter out of range, e.g.
/// `d_max > L / 2` ([`DecompError::BadParameter`]); a start or goal that is not finite,
/// inside a wall or too close to one ([`DecompError::BadPoint`]); a goal that cannot be
/// reached with the clearance ([`DecompError::Unreachable`]).
pub fn decompose(map: &Map, start: Vec2, goal: Vec2, cfg: &DecompConfig) -> Result<Plan> {
    cfg.validate()?;
    Decomposer::new(map, cfg.cell_m)?.plan(start, goal, cfg)
}

fn to_arrays(ring: &[Vec2]) -> Vec<[f32; 2]> {
    ring.iter().map(|p| [p.x, p.y]).collect()
}

/// Insert points so that no segment is longer than `spacing`, keeping the vertices and their
/// roles (inserted points have none).
fn resample_with_roles(
    poly: &[Vec2],
    roles: &[Option<SubgoalRole>],
    spacing: f32,
) -> (Vec<Vec2>, Vec<Option<SubgoalRole>>) {
    let mut out = vec![poly[0]];
    let mut out_roles = vec![roles[0]];
    for (w, r) in poly.windows(2).zip(&roles[1..]) {
        let (a, b) = (w[0], w[1]);
        if (b - a).length() < 1e-6 {
            continue;
        }
        let before = out.len();
        fill_segment(a, b, spacing, &mut out);
        out_roles.resize(out_roles.len() + out.len() - before, None);
        out.push(b);
        out_roles.push(*r);
    }
    (out, out_roles)
}

/// The chain's turning angle at vertex `i`, rad (0 at the ends).
fn turn_at(points: &[Vec2], i: usize) -> f32 {
    if i == 0 || i + 1 >= points.len() {
        return 0.0;
    }
    let (a, b) = (points[i] - points[i - 1], points[i + 1] - points[i]);
    if a.length() < 1e-6 || b.length() < 1e-6 {
        return 0.0;
    }
    a.normalize().dot(b.normalize()).clamp(-1.0, 1.0).acos()
}

/// The point at arc length `s` along the chain.
fn point_at(points: &[Vec2], arc: &[f32], s: f32) -> Vec2 {
    if points.len() < 2 {
        // A chain of one point: the start is the goal (within the chain's merge distance).
        return points[0];
    }
    let i = arc.partition_point(|a| *a <= s).clamp(1, points.len() - 1);
    let (s0, s1) = (arc[i - 1], arc[i]);
    let t = if s1 > s0 {
        ((s - s0) / (s1 - s0)).clamp(0.0, 1.0)
    } else {
        0.0
    };
    points[i - 1].lerp(points[i], t)
}

/// Cut the chain into pieces `[first, last]` (sharing joints) whose bounding boxes fit in a
/// `room × room` square.
fn cut_pieces(points: &[Vec2], arc: &[f32], room: f32) -> Vec<(usize, usize)> {
    let last = points.len() - 1;
    if last == 0 {
        return vec![(0, 0)];
    }
    let fits = |a: usize, b: usize| {
        let (lo, hi) = crate::geometry::bounds(&points[a..=b]);
        let e = hi - lo;
        e.x <= room && e.y <= room
    };
    let mut pieces = Vec::new();
    let mut a = 0;
    while a < last {
        let (mut lo, mut hi) = (points[a].min(points[a + 1]), points[a].max(points[a + 1]));
        let mut b = a + 1;
        while b < last {
            let (nlo, nhi) = (lo.min(points[b + 1]), hi.max(points[b + 1]));
            let e = nhi - nlo;
            if e.x > room || e.y > room {
                break;
            }
            (lo, hi) = (nlo, nhi);
            b += 1;
        }
        pieces.push((a, b));
        a = b;
    }
    // Balance the last two pieces: move their joint back while the last piece still fits and
    // stays no longer than the one before it.
    if pieces.len() >= 2 {
        let k = pieces.len() - 1;
        let p = pieces[k - 1].0;
        let mut j = pieces[k].0;
        while j > p + 1 && fits(j - 1, last) && arc[last] - arc[j - 1] <= arc[j - 1] - arc[p] {
            j -= 1;
        }
        pieces[k - 1].1 = j;
        pieces[k].0 = j;
    }
    pieces
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pieces_fit_and_share_joints() {
        let pts: Vec<Vec2> = (0..=80).map(|i| Vec2::new(i as f32 * 0.25, 0.0)).collect();
        let arc = arc_lengths(&pts);
        let pieces = cut_pieces(&pts, &arc, 4.0);
        assert_eq!(pieces.first().unwrap().0, 0);
        assert_eq!(pieces.last().unwrap().1, 80);
        for w in pieces.windows(2) {
            assert_eq!(w[0].1, w[1].0, "pieces do not share a joint");
        }
        for (a, b) in &pieces {
            assert!(
                arc[*b] - arc[*a] <= 4.0 + 1e-5,
                "piece longer than the room"
            );
        }
        // 20 m in 4 m pieces: exactly 5.
        assert_eq!(pieces.len(), 5, "{pieces:?}");
    }

    #[test]
    fn last_piece_is_balanced_with_the_one_before() {
        let pts: Vec<Vec2> = (0..=36).map(|i| Vec2::new(i as f32 * 0.25, 0.0)).collect();
        let arc = arc_lengths(&pts);
        let pieces = cut_pieces(&pts, &arc, 4.0);
        // 9 m: 4 + 4 + 1 greedily; balanced, 4 + 2.5 + 2.5.
        assert_eq!(pieces.len(), 3);
        let l1 = arc[pieces[1].1] - arc[pieces[1].0];
        let l2 = arc[pieces[2].1] - arc[pieces[2].0];
        assert!(
            (l1 - l2).abs() <= 0.25 + 1e-5,
            "pieces {l1} and {l2} not balanced"
        );
    }
}
