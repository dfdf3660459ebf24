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

use crate::clip::free_space_in_square;
pub use crate::config::{
    default_max_subgoal_distance, DecompConfig, DEFAULT_SLE_SIZE_M, MAX_DEFAULT_SUBGOAL_DISTANCE_M,
    MIN_SPACING_M, MIN_SUBGOAL_DISTANCE_M,
};
use crate::midpoints::{arc_lengths, fill_segment, midpoint_chain, segment_clear};
use crate::passages::{align_doorways, find_passages, SubgoalRole};
use crate::{ClearanceField, DecompError, Map, Plan, Result, SubTaskSpace, Vec2, WallIndex};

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
                robot_width_m,
                ..
            } = &mut e
            {
                *object = cfg.object_description();
                *object_width_m = cfg.object.unwrap_or_default().shape.min_width();
                *robot_width_m = cfg.robot_width_m;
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
            planned_for: cfg.object.map(|object| crate::PlannedFor {
                object,
                decomposition: DecompConfig {
                    object: None,
                    ..cfg.clone()
                },
            }),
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
