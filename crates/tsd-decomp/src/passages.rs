//! Narrow passages of a midpoint chain: where they are, how narrow, and doorways entered
//! straight.
//!
//! A **passage** is a maximal run of the chain whose clearance is below half of
//! [`DecompConfig::narrow_width_m`](crate::DecompConfig::narrow_width_m); its width is twice
//! the least clearance along it, and it is *below comfort* where that clearance is below
//! `clearance_m` (the plan there uses less than the comfortable clearance).
//!
//! A short passage (at most [`DOORWAY_MAX_LENGTH_M`] of chain: a doorway, a gap between
//! pillars) is a **doorway**: the box must enter it nearly square. Its axis is found from the
//! walls (perpendicular to the direction of the nearest wall from the narrowest point), and the
//! chain is rebuilt through it as `… → E → C → X → …`, with `E` and `X` on the axis
//! `passage_approach_m` before and after the narrowest point `C`, when every new segment keeps
//! the minimum clearance (else with a shorter approach, else the chain is left as it was and
//! the doorway is reported unaligned). `E` and `X` become sub-goals, so the policy pushes the
//! box along the axis through the doorway.

use serde::{Deserialize, Serialize};

use crate::midpoints::{arc_lengths, segment_clear};
use crate::{Vec2, WallIndex};

/// A passage this long or shorter (chain arc length) is treated as a doorway by default, m
/// ([`DecompConfig::doorway_max_length_m`](crate::DecompConfig::doorway_max_length_m); it
/// grows with the object).
pub const DOORWAY_MAX_LENGTH_M: f32 = 2.0;

/// A narrow passage of a plan's chain.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Passage {
    /// Index range `[first, last]` of the chain's midpoints inside the passage.
    pub midpoint_range: [usize; 2],
    /// The narrowest point, m.
    pub at: [f32; 2],
    /// Width of the passage there (twice the chain's clearance), m.
    pub width_m: f32,
    /// The chain's least clearance in the passage, m.
    pub min_clearance_m: f32,
    /// Arc length of the chain inside the passage, m.
    pub length_m: f32,
    /// Whether the chain keeps less than the comfortable clearance here.
    pub below_comfort: bool,
    /// Whether it is short enough to count as a doorway (entered straight).
    pub doorway: bool,
    /// Unit vector of the passage's axis at its narrowest point, in the direction of travel.
    pub axis: [f32; 2],
    /// Whether a doorway got its axis sub-goals (always false for a long passage).
    pub aligned: bool,
}

/// The role of a sub-goal in a plan.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SubgoalRole {
    /// A sub-goal of Algorithm 4 on the chain (or the goal).
    #[default]
    Path,
    /// On a doorway's axis before it: the box should reach it closely, to enter square.
    PassageEntry,
    /// On a doorway's axis past it.
    PassageExit,
}

/// How far above the narrow limit (half of `narrow_width_m`) the chain's clearance must rise
/// between two narrow runs for them to be two passages, m. A corridor about as wide as
/// `narrow_width_m` has a clearance that wavers around the limit along it; without this, its
/// stretches below the limit were each a short passage, and so a doorway whose axis
/// sub-goals zig-zagged down the corridor (the switchback's 1.2 m corridors with a 0.3 m box,
/// whose limit is 0.53 m: the 0.4 m box's is 0.6 m and its corridors were one passage).
/// Between two real doorways the clearance rises into the room between them, far more than
/// this.
pub const PASSAGE_HYSTERESIS_M: f32 = 0.1;

/// Maximal runs `[first, last]` of indices whose clearance is below `limit`, two runs joined
/// into one where the clearance between them stays below `limit +`
/// [`PASSAGE_HYSTERESIS_M`].
pub(crate) fn narrow_runs(clearance: &[f32], limit: f32) -> Vec<(usize, usize)> {
    let mut out: Vec<(usize, usize)> = Vec::new();
    let push = |s: usize, e: usize, out: &mut Vec<(usize, usize)>| {
        if let Some(last) = out.last_mut() {
            let peak = clearance[last.1 + 1..s]
                .iter()
                .fold(f32::NEG_INFINITY, |m, &c| m.max(c));
            if peak < limit + PASSAGE_HYSTERESIS_M {
                last.1 = e;
                return;
            }
        }
        out.push((s, e));
    };
    let mut start = None;
    for (i, &c) in clearance.iter().enumerate() {
        match (c < limit, start) {
            (true, None) => start = Some(i),
            (false, Some(s)) => {
                push(s, i - 1, &mut out);
                start = None;
            }
            _ => {}
        }
    }
    if let Some(s) = start {
        push(s, clearance.len() - 1, &mut out);
    }
    out
}

/// The unit vector across a passage at `p` (its perpendicular is the passage's axis): the
/// direction `θ` whose two opposite probes on a small circle around `p` are together closest
/// to the walls, `argmin d(p + r·θ) + d(p − r·θ)`. Symmetric, so a `p` off the passage's middle
/// or at one end of a doorway still gives the right direction.
fn across_passage(walls: &WallIndex, p: Vec2) -> Vec2 {
    const N: usize = 90;
    let r = 0.1;
    (0..N)
        .map(|k| Vec2::from_angle(k as f32 * std::f32::consts::PI / N as f32))
        .min_by(|a, b| {
            let s = |d: &Vec2| walls.distance(p + *d * r) + walls.distance(p - *d * r);
            s(a).total_cmp(&s(b))
        })
        .expect("probes")
}

/// The middle of the passage across `p` along `n`: the point of the line `p + s·n`,
/// `|s| ≤ span_m` (0.4 m for the paper's box), farthest from the walls (1 cm steps).
fn centre_across(walls: &WallIndex, p: Vec2, n: Vec2, span_m: f32) -> Vec2 {
    let k = (span_m / 0.01).round() as i32;
    (-k..=k)
        .map(|i| p + n * (i as f32 * 0.01))
        .max_by(|a, b| walls.distance(*a).total_cmp(&walls.distance(*b)))
        .expect("probes")
}

/// The chain rebuilt through its doorways, and the arc positions of the new axis points.
pub(crate) struct Aligned {
    /// The new chain's vertices (not yet resampled).
    pub vertices: Vec<Vec2>,
    /// For each vertex: its role if it is an axis point.
    pub roles: Vec<Option<SubgoalRole>>,
    /// The narrowest points of the doorways that got axis points.
    pub centres: Vec<Vec2>,
}

/// Rebuild `points` (a resampled chain with its exact `clearance`) through every doorway.
#[allow(clippy::too_many_arguments)] // the chain's parallel arrays and the doorway's sizes
pub(crate) fn align_doorways(
    points: &[Vec2],
    clearance: &[f32],
    walls: &WallIndex,
    narrow_width_m: f32,
    min_clearance_m: f32,
    approach_m: f32,
    doorway_max_length_m: f32,
    centre_span_m: f32,
    step: f32,
) -> Aligned {
    let mut vertices: Vec<Vec2> = Vec::with_capacity(points.len() + 8);
    let mut roles: Vec<Option<SubgoalRole>> = Vec::with_capacity(points.len() + 8);
    let arc = arc_lengths(points);
    let last = points.len().saturating_sub(1);
    let mut next = 0usize; // the first original index not yet copied
    let mut centres = Vec::new();
    for (a, b) in narrow_runs(clearance, 0.5 * narrow_width_m) {
        if arc[b] - arc[a] > doorway_max_length_m || a == 0 || b == last {
            continue;
        }
        let k = (a..=b)
            .min_by(|i, j| clearance[*i].total_cmp(&clearance[*j]))
            .expect("a run has a point");
        let n = across_passage(walls, points[k]);
        let c = centre_across(walls, points[k], n, centre_span_m);
        let axis = Vec2::new(-n.y, n.x);
        for f in [1.0f32, 0.75, 0.5] {
            let r = approach_m * f;
            if r < 0.3 {
                break;
            }
            // The last point before the doorway and the first after it that are r or more
            // from its centre.
            let Some(i) = (0..k).rev().find(|i| (points[*i] - c).length() >= r) else {
                continue;
            };
            let Some(j) = (k + 1..=last).find(|j| (points[*j] - c).length() >= r) else {
                continue;
            };
            if i < next {
                continue;
            }
            // The axis points the way the chain goes through the doorway: from the point
            // before it to the point after it, `r` from its centre. (The run's own ends can be
            // a few centimetres apart across a short, curved run, and gave the axis the wrong
            // way round: the entry past the doorway and the exit before it, so that the box
            // was sent through and back: the many-legs floor's first leg gap with a 0.55 m box.)
            let u = if axis.dot(points[j] - points[i]) < 0.0 {
                -axis
            } else {
                axis
            };
            let (e, x) = (c - u * r, c + u * r);
            let path = [points[i], e, c, x, points[j]];
            if path
                .windows(2)
                .all(|w| segment_clear(walls, w[0], w[1], min_clearance_m, step))
            {
                vertices.extend_from_slice(&points[next..=i]);
                roles.extend(std::iter::repeat_n(None, i + 1 - next));
                vertices.extend_from_slice(&[e, c, x]);
                roles.extend([
                    Some(SubgoalRole::PassageEntry),
                    None,
                    Some(SubgoalRole::PassageExit),
                ]);
                next = j;
                centres.push(c);
                break;
            }
        }
    }
    vertices.extend_from_slice(&points[next..]);
    roles.extend(std::iter::repeat_n(None, points.len() - next));
    Aligned {
        vertices,
        roles,
        centres,
    }
}

/// The passages of a final chain; `aligned_centres` are the narrowest points of the doorways
/// that got axis sub-goals.
pub(crate) fn find_passages(
    points: &[Vec2],
    clearance: &[f32],
    walls: &WallIndex,
    narrow_width_m: f32,
    comfort_clearance_m: f32,
    doorway_max_length_m: f32,
    aligned_centres: &[Vec2],
) -> Vec<Passage> {
    let arc = arc_lengths(points);
    narrow_runs(clearance, 0.5 * narrow_width_m)
        .into_iter()
        .map(|(a, b)| {
            let k = (a..=b)
                .min_by(|i, j| clearance[*i].total_cmp(&clearance[*j]))
                .expect("a run has a point");
            let c = points[k];
            let n = across_passage(walls, c);
            let mut u = Vec2::new(-n.y, n.x);
            let (pa, pb) = (
                points[a.saturating_sub(1)],
                points[(b + 1).min(points.len() - 1)],
            );
            if u.dot(pb - pa) < 0.0 {
                u = -u;
            }
            let length = arc[b] - arc[a];
            let doorway = length <= doorway_max_length_m;
            let aligned = doorway && aligned_centres.iter().any(|e| (*e - c).length() < 0.5);
            Passage {
                midpoint_range: [a, b],
                at: [c.x, c.y],
                width_m: 2.0 * clearance[k],
                min_clearance_m: clearance[k],
                length_m: length,
                below_comfort: clearance[k] < comfort_clearance_m,
                doorway,
                axis: [u.x, u.y],
                aligned,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn narrow_runs_are_maximal_and_reach_the_ends() {
        let c = [1.0, 0.3, 0.3, 1.0, 1.0, 0.2, 0.2];
        assert_eq!(narrow_runs(&c, 0.5), vec![(1, 2), (5, 6)]);
        assert!(narrow_runs(&[1.0, 2.0], 0.5).is_empty());
    }

    #[test]
    fn runs_the_clearance_barely_leaves_between_are_one_passage() {
        // A corridor whose clearance wavers around the limit is one passage; two doorways
        // with a room between them stay two.
        let corridor = [1.0, 0.45, 0.48, 0.55, 0.52, 0.47, 0.58, 0.44, 1.0];
        assert_eq!(narrow_runs(&corridor, 0.5), vec![(1, 7)]);
        let rooms = [1.0, 0.4, 0.4, 0.9, 1.2, 0.9, 0.4, 1.0];
        assert_eq!(narrow_runs(&rooms, 0.5), vec![(1, 2), (6, 6)]);
        // Exactly at the limit plus the hysteresis the runs are two.
        let edge = [0.4, 0.5 + PASSAGE_HYSTERESIS_M, 0.4];
        assert_eq!(narrow_runs(&edge, 0.5), vec![(0, 0), (2, 2)]);
    }
}
