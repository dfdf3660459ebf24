//! [`DecompConfig`]: the parameters of task space decomposition ([`crate::decompose()`]), and
//! the defaults of every entry point.

use serde::{Deserialize, Serialize};

use crate::box_clearance::DEFAULT_CLEARANCE_M;
use crate::box_clearance::MIN_CLEARANCE_M;
use crate::midpoints::MidpointConfig;
use crate::object::ObjectSpec;
use crate::object::PAPER_ROBOT_RADIUS_M;
use crate::passages::DOORWAY_MAX_LENGTH_M;
use crate::{DecompError, Result};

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
    /// The robot's width across its heading, where [`DecompConfig::for_robot_width`] found it
    /// wider than the object (`None`: the object sets the least gap). Not read from or written
    /// to files (the clearances it raised are): it names the robot in a refusal.
    #[serde(skip)]
    pub robot_width_m: Option<f32>,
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
            robot_width_m: None,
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

    /// This configuration for a robot `width_m` wide across its heading that keeps `margin_m`
    /// from the walls on each side (the runner's: its collision margin plus its safety
    /// margin): the robot follows the object through every gap, so where half its width plus
    /// that margin is more than the object's least clearance, it sets `min_clearance_m`, and
    /// `clearance_m` and `comfort_clearance_m` where they are below it. A robot that needs no
    /// more than the object (the paper's and both TurtleBot3s with every object of 0.3 m or
    /// more) gives back `self` unchanged.
    pub fn for_robot_width(mut self, width_m: f32, margin_m: f32) -> DecompConfig {
        let object_width = self.object.unwrap_or_default().shape.min_width();
        if !(width_m.is_finite() && margin_m.is_finite() && width_m > object_width) {
            return self;
        }
        let need = 0.5 * width_m + margin_m.max(0.0);
        if need > self.min_clearance_m {
            self.robot_width_m = Some(width_m);
            self.min_clearance_m = need;
            self.clearance_m = self.clearance_m.max(need);
            self.comfort_clearance_m = self.comfort_clearance_m.max(need);
        }
        self
    }

    /// How a refusal names the object planned for: `the box 0.60 × 0.60 m`.
    pub fn object_description(&self) -> String {
        crate::midpoints::describe_object(self.object.as_ref())
    }

    /// How far to either side of a doorway's narrowest chain point its middle is looked for,
    /// m: 0.4 for the paper's box, plus the object's turning radius beyond it.
    pub(crate) fn doorway_centre_span_m(&self) -> f32 {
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
