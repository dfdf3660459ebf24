//! The output of task space decomposition: a [`Plan`].

use serde::{Deserialize, Serialize};

use crate::config::DecompConfig;
use crate::passages::{Passage, SubgoalRole};
use crate::{ObjectSpec, Vec2};

/// One sub-task space: an `L × L` square (its pose) intersected with the free space.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SubTaskSpace {
    /// Centre of the square, m.
    pub center: [f32; 2],
    /// Orientation of the square, rad (0: axis-aligned).
    pub yaw_rad: f32,
    /// Side of the square, m (the SLE side L).
    pub side_m: f32,
    /// The square's corners, counter-clockwise.
    pub square: Vec<[f32; 2]>,
    /// The square intersected with the free space: outer rings of the pieces, counter-clockwise.
    pub polygons: Vec<Vec<[f32; 2]>>,
    /// Obstacles lying entirely inside the square: holes in [`SubTaskSpace::polygons`],
    /// clockwise.
    #[serde(default)]
    pub holes: Vec<Vec<[f32; 2]>>,
    /// Index range `[first, last]` of the midpoints of this piece of the chain.
    pub midpoint_range: [usize; 2],
    /// Indices (into [`Plan::subgoals`]) of the sub-goals of this piece.
    pub subgoal_range: [usize; 2],
}

/// A decomposition of one task (box start → goal) in one map.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// Name of the map.
    pub map: String,
    /// The SLE side L, m.
    pub sle_size_m: f32,
    /// The maximum distance between consecutive sub-goals, m.
    pub max_subgoal_distance_m: f32,
    /// The clearance the box's centre keeps from walls, m.
    pub clearance_m: f32,
    /// The box's start.
    pub start: [f32; 2],
    /// The goal.
    pub goal: [f32; 2],
    /// The midpoint chain from the start to the goal (first = start, last = goal).
    pub midpoints: Vec<[f32; 2]>,
    /// Clearance (distance to the nearest wall) at each midpoint, m.
    pub midpoint_clearance_m: Vec<f32>,
    /// The sub-task spaces, in order along the chain.
    pub subtask_spaces: Vec<SubTaskSpace>,
    /// The sub-goals, in order; the last is the goal.
    pub subgoals: Vec<[f32; 2]>,
    /// The role of each sub-goal (same order): on the path, or on a doorway's axis before or
    /// after it. Empty in plans written before roles existed (read: all `path`).
    #[serde(default)]
    pub subgoal_roles: Vec<SubgoalRole>,
    /// The narrow passages along the chain: where, how narrow, whether below the comfortable
    /// clearance, doorways and their alignment.
    #[serde(default)]
    pub passages: Vec<Passage>,
    /// Arc length of the midpoint chain, m: the shortest box path this plan follows.
    pub path_length_m: f32,
    /// What the plan was made for when that is not the paper pair (the 0.4 m box pushed by
    /// the paper's robot): the object and the whole decomposition (its clearances follow the
    /// object, [`crate::DecompConfig::for_object`]), so that a re-plan plans for the same
    /// object ([`PlannedFor::config`]). Absent (`None`) for the paper pair, whose plans are
    /// written as before, and in plans written before it existed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub planned_for: Option<PlannedFor>,
}

/// The object and the decomposition a [`Plan`] was made with (see [`Plan::planned_for`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlannedFor {
    /// The object planned for.
    pub object: ObjectSpec,
    /// The decomposition, as [`crate::DecompConfig`]'s fields (without its `object`).
    pub decomposition: DecompConfig,
}

impl PlannedFor {
    /// The decomposition with its object: what [`crate::Decomposer::plan`] was given.
    pub fn config(&self) -> DecompConfig {
        DecompConfig {
            object: Some(self.object),
            ..self.decomposition.clone()
        }
    }
}

impl Plan {
    /// The sub-goals as vectors.
    pub fn subgoal_points(&self) -> Vec<Vec2> {
        self.subgoals
            .iter()
            .map(|p| Vec2::new(p[0], p[1]))
            .collect()
    }

    /// The role of sub-goal `i` ([`SubgoalRole::Path`] where the plan has none).
    pub fn subgoal_role(&self, i: usize) -> SubgoalRole {
        self.subgoal_roles.get(i).copied().unwrap_or_default()
    }

    /// Check a plan read from elsewhere (e.g. JSON) for what [`crate::decompose()`] guarantees:
    /// finite numbers, a positive SLE side and sub-goal distance, at least one midpoint,
    /// sub-goal and sub-task space, per-point lists of matching lengths and index ranges inside
    /// them. The error names the first field that fails.
    pub fn validate(&self) -> Result<(), String> {
        let positive = |name: &str, x: f32| {
            if x.is_finite() && x > 0.0 {
                Ok(())
            } else {
                Err(format!("{name} = {x}: must be a positive finite number"))
            }
        };
        positive("sle_size_m", self.sle_size_m)?;
        positive("max_subgoal_distance_m", self.max_subgoal_distance_m)?;
        if !(self.clearance_m.is_finite() && self.clearance_m >= 0.0) {
            return Err(format!(
                "clearance_m = {}: must be finite and >= 0",
                self.clearance_m
            ));
        }
        if !(self.path_length_m.is_finite() && self.path_length_m >= 0.0) {
            return Err(format!(
                "path_length_m = {}: must be finite and >= 0",
                self.path_length_m
            ));
        }
        let finite = |name: &str, pts: &[[f32; 2]]| match pts
            .iter()
            .position(|p| !(p[0].is_finite() && p[1].is_finite()))
        {
            Some(i) => Err(format!("{name}[{i}] = {:?}: not finite", pts[i])),
            None => Ok(()),
        };
        finite("start", &[self.start])?;
        finite("goal", &[self.goal])?;
        let empty = |name: &str| Err(format!("{name}: empty (a plan has at least one)"));
        for (name, list) in [("midpoints", &self.midpoints), ("subgoals", &self.subgoals)] {
            if list.is_empty() {
                return empty(name);
            }
            finite(name, list)?;
        }
        if self.subtask_spaces.is_empty() {
            return empty("subtask_spaces");
        }
        if self.midpoint_clearance_m.len() != self.midpoints.len() {
            return Err(format!(
                "midpoint_clearance_m: {} values for {} midpoints",
                self.midpoint_clearance_m.len(),
                self.midpoints.len()
            ));
        }
        if !self.subgoal_roles.is_empty() && self.subgoal_roles.len() != self.subgoals.len() {
            return Err(format!(
                "subgoal_roles: {} roles for {} sub-goals",
                self.subgoal_roles.len(),
                self.subgoals.len()
            ));
        }
        for (k, t) in self.subtask_spaces.iter().enumerate() {
            let name = |f: &str| format!("subtask_spaces[{k}].{f}");
            positive(&name("side_m"), t.side_m)?;
            if !t.yaw_rad.is_finite() {
                return Err(format!("{} = {}: not finite", name("yaw_rad"), t.yaw_rad));
            }
            finite(&name("center"), &[t.center])?;
            if t.square.len() != 4 {
                return Err(format!(
                    "{}: {} corners, not 4",
                    name("square"),
                    t.square.len()
                ));
            }
            finite(&name("square"), &t.square)?;
            for (ring, what) in t
                .polygons
                .iter()
                .zip(std::iter::repeat("polygons"))
                .chain(t.holes.iter().zip(std::iter::repeat("holes")))
            {
                if ring.len() < 3 {
                    return Err(format!("{}: a ring of {} points", name(what), ring.len()));
                }
                finite(&name(what), ring)?;
            }
            for (f, [a, b], n) in [
                ("midpoint_range", t.midpoint_range, self.midpoints.len()),
                ("subgoal_range", t.subgoal_range, self.subgoals.len()),
            ] {
                if a > b || b >= n {
                    return Err(format!("{} = [{a}, {b}]: outside 0..{n}", name(f)));
                }
            }
        }
        Ok(())
    }

    /// The decomposition to plan this plan's task again with: [`PlannedFor::config`] when the
    /// plan records it, else [`DecompConfig`]'s defaults with the plan's L, d_max and clearance
    /// (the paper pair's, and what plans written before recorded).
    pub fn decomposition(&self) -> DecompConfig {
        match &self.planned_for {
            Some(p) => p.config(),
            None => DecompConfig {
                sle_size_m: self.sle_size_m,
                max_subgoal_distance_m: self.max_subgoal_distance_m,
                clearance_m: self.clearance_m,
                ..DecompConfig::default()
            },
        }
    }

    /// The midpoint chain as vectors.
    pub fn midpoint_points(&self) -> Vec<Vec2> {
        self.midpoints
            .iter()
            .map(|p| Vec2::new(p[0], p[1]))
            .collect()
    }
}
