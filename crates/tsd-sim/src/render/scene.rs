//! What a picture shows and in which order: the [`Scene`] builder, its view and title, the
//! legend, and the drawing of each layer (walls, sub-task spaces, runs, sub-goals, start and
//! goal, live state) on any [`Canvas`].

use std::fmt::Write as _;
use std::path::Path;

use tsd_decomp::{Footprint, Map, Plan, Shape};

use super::canvas::{Canvas, Line, Style};
use super::svg::trim_num;
use super::{
    is_finite, v2, BodySizes, LiveState, Pose, RenderError, Trajectory, BEAM_RGB, BOX_RGB,
    CURRENT_GOAL_RGB, FAILURE_RGB, FREE_RGB, GOAL_RGB, MAX_SIDE_PX, MIDPOINT_RGB, OUTLINE_RGB,
    PASSAGE_RGB, ROBOT_RGB, SQUARE_PALETTE, SUBGOAL_RGB, SUCCESS_RGB, TIGHT_RGB, TRAIL_RGB,
    WALL_RGB,
};
use crate::Vec2;

/// What to draw: a map and, optionally, a plan, runs and a live state. Build it with
/// [`Scene::new`] and the `with_*` methods, then call [`Scene::to_svg`], [`Scene::to_rgb`],
/// [`Scene::save_svg`] or [`Scene::save_png`].
#[derive(Clone, Debug)]
pub struct Scene<'a> {
    /// The map.
    pub map: &'a Map,
    /// A decomposition to draw (sub-task spaces, midpoints, sub-goals, goal).
    pub plan: Option<&'a Plan>,
    /// Finished box trajectories.
    pub trajectories: &'a [Trajectory],
    /// The current state, for a live frame.
    pub state: Option<LiveState<'a>>,
    /// The SVG's title line; `None` for one made from the map, the plan and the runs.
    pub title: Option<String>,
    /// The world rectangle `(min, max)` to show; `None` for the map's bounds with a margin.
    pub view: Option<(Vec2, Vec2)>,
    /// The sizes of the robot, the box and the goal ring.
    pub bodies: BodySizes,
}

impl<'a> Scene<'a> {
    /// A scene of `map` alone, with the bodies of the default environment configuration.
    pub fn new(map: &'a Map) -> Self {
        Scene {
            map,
            plan: None,
            trajectories: &[],
            state: None,
            title: None,
            view: None,
            bodies: BodySizes::default(),
        }
    }

    /// Draw the robot, the box and the goal rings at these sizes (e.g.
    /// [`BodySizes::from_config`] of the environment that produced the state).
    pub fn with_bodies(mut self, bodies: BodySizes) -> Self {
        self.bodies = bodies;
        self
    }

    /// Draw `plan` too.
    pub fn with_plan(mut self, plan: &'a Plan) -> Self {
        self.plan = Some(plan);
        self
    }

    /// Draw these finished runs.
    pub fn with_trajectories(mut self, trajectories: &'a [Trajectory]) -> Self {
        self.trajectories = trajectories;
        self
    }

    /// Draw this live state.
    pub fn with_state(mut self, state: LiveState<'a>) -> Self {
        self.state = Some(state);
        self
    }

    /// Use this title line in the SVG.
    pub fn with_title(mut self, title: impl Into<String>) -> Self {
        self.title = Some(title.into());
        self
    }

    /// Show only the world rectangle `(min, max)` (e.g. one sub-task space of a big map).
    pub fn with_view(mut self, min: Vec2, max: Vec2) -> Self {
        self.view = Some((min, max));
        self
    }

    /// Show the world rectangle `(min, max)` with the margin a map's own bounds get (3 % of the
    /// larger side, at least 0.2 m): an SLE's square, so that every layout of the building
    /// regime (a corridor is narrower than its square) is drawn in the same frame.
    pub fn with_framed_view(self, min: Vec2, max: Vec2) -> Self {
        let (a, b) = with_margin(min.min(max), min.max(max));
        self.with_view(a, b)
    }

    /// The world rectangle `(min, max)` that is drawn: the view if set (and valid), else the
    /// map's bounds grown by a margin of 3% of the larger side, at least 0.2 m.
    pub fn view_bounds(&self) -> (Vec2, Vec2) {
        if let Some((a, b)) = self.view {
            let (min, max) = (a.min(b), a.max(b));
            if is_finite(min) && is_finite(max) && (max - min).min_element() > 1e-3 {
                return (min, max);
            }
        }
        let (min, max) = self.map.bounds();
        if !is_finite(min) || !is_finite(max) || (max - min).min_element() <= 1e-3 {
            // A map that failed validation; draw something rather than nothing.
            return (Vec2::splat(-0.5), Vec2::splat(0.5));
        }
        with_margin(min, max)
    }

    /// The raster size `(width, height)` for a requested width: the height follows the view's
    /// aspect ratio; both sides are at least 1 and at most [`MAX_SIDE_PX`] (keeping the ratio).
    pub fn raster_size(&self, width_px: u32) -> (u32, u32) {
        let (min, max) = self.view_bounds();
        let span = max - min;
        let mut scale = width_px.clamp(1, MAX_SIDE_PX) as f32 / span.x;
        if span.y * scale > MAX_SIDE_PX as f32 {
            scale = MAX_SIDE_PX as f32 / span.y;
        }
        let w = ((span.x * scale).round() as u32).clamp(1, MAX_SIDE_PX);
        let h = ((span.y * scale).round() as u32).clamp(1, MAX_SIDE_PX);
        (w, h)
    }

    /// The title line: the one set, or the map's name, the plan's figures and the run counts.
    pub fn title_line(&self) -> String {
        if let Some(t) = &self.title {
            return t.clone();
        }
        let mut s = self.map.name.clone();
        if let Some(p) = self.plan {
            let _ = write!(
                s,
                " | plan: L = {} m, d_max = {} m, {} sub-task spaces, {} sub-goals, path {:.1} m",
                trim_num(p.sle_size_m),
                trim_num(p.max_subgoal_distance_m),
                p.subtask_spaces.len(),
                p.subgoals.len(),
                p.path_length_m
            );
        }
        s
    }

    /// The legend line as pieces of text, each with its colour (`None`: black).
    pub(super) fn legend(&self) -> Vec<(String, Option<[u8; 3]>)> {
        let mut groups: Vec<Vec<(String, Option<[u8; 3]>)>> = Vec::new();
        if self.plan.is_some() {
            groups.push(vec![
                ("\u{25a1} sub-task space".into(), Some(SQUARE_PALETTE[0])),
                ("\u{25cf} sub-goal".into(), Some(SUBGOAL_RGB)),
                ("\u{2014} midpoints".into(), Some(MIDPOINT_RGB)),
                ("\u{2605} goal".into(), Some([170, 130, 0])),
            ]);
            if self.plan.is_some_and(|p| !p.passages.is_empty()) {
                groups.push(vec![
                    ("\u{2016} narrow passage (width)".into(), Some(PASSAGE_RGB)),
                    ("\u{2016} below comfort".into(), Some(TIGHT_RGB)),
                ]);
            }
        }
        let (ns, nf) = self.outcome_counts();
        if ns + nf > 0 {
            groups.push(vec![
                (format!("{} runs:", ns + nf), None),
                (format!("\u{25a0} {ns} success"), Some(SUCCESS_RGB)),
                (format!("\u{25a0} {nf} failure"), Some(FAILURE_RGB)),
            ]);
        }
        if self.state.is_some() {
            groups.push(vec![
                ("\u{25cf} robot".into(), Some(ROBOT_RGB)),
                ("\u{25a0} box".into(), Some(BOX_RGB)),
                ("\u{25cb} current goal".into(), Some(CURRENT_GOAL_RGB)),
                ("\u{2014} lidar".into(), Some(BEAM_RGB)),
            ]);
        }
        let mut parts = Vec::new();
        for (g, items) in groups.into_iter().enumerate() {
            if g > 0 {
                parts.push(("   |   ".to_string(), None));
            }
            for (i, item) in items.into_iter().enumerate() {
                if i > 0 {
                    parts.push(("  ".to_string(), None));
                }
                parts.push(item);
            }
        }
        parts
    }

    /// Write the scene as SVG to `path` (atomically, see [`crate::fsio::write_atomic`]).
    pub fn save_svg(&self, path: impl AsRef<Path>) -> Result<(), RenderError> {
        write_file(path.as_ref(), self.to_svg().as_bytes())
    }

    /// Write the scene as a PNG `width_px` wide to `path` (atomically).
    pub fn save_png(&self, path: impl AsRef<Path>, width_px: u32) -> Result<(), RenderError> {
        let path = path.as_ref();
        let bytes = self
            .to_pixmap(width_px)
            .encode_png()
            .map_err(|e| RenderError::Encode {
                path: path.to_path_buf(),
                message: e.to_string(),
            })?;
        write_file(path, &bytes)
    }

    /// The numbers of successful and failed runs.
    fn outcome_counts(&self) -> (usize, usize) {
        let ns = self.trajectories.iter().filter(|t| t.success).count();
        (ns, self.trajectories.len() - ns)
    }

    /// Draw everything, back to front, on either back end.
    pub(super) fn draw<C: Canvas>(&self, c: &mut C, view_min: Vec2, view_max: Vec2) {
        self.draw_walls(c, view_min, view_max);
        if let Some(plan) = self.plan {
            draw_subtask_spaces(c, plan);
        }
        if !self.trajectories.is_empty() {
            self.draw_trajectories(c);
        }
        if let Some(plan) = self.plan {
            // Above the runs, so that the planned path stays readable under a dense bundle.
            draw_passages(c, plan);
            draw_subgoals(c, plan);
        }
        let (start, goal) = self.start_and_goal();
        if let Some(s) = start {
            self.draw_start(c, s);
        }
        if let Some(g) = goal {
            self.draw_goal(c, g);
        }
        if let Some(state) = self.state {
            self.draw_state(c, &state);
        }
    }

    /// The box's start and the goal: the plan's, else the map's task, else none.
    fn start_and_goal(&self) -> (Option<Vec2>, Option<Vec2>) {
        match (self.plan, self.map.task) {
            (Some(p), _) => (Some(v2(p.start)), Some(v2(p.goal))),
            (None, Some(t)) => (Some(t.box_start), Some(t.goal)),
            (None, None) => (None, None),
        }
    }

    /// Dark everywhere (the background), the free space white, obstacles dark.
    fn draw_walls<C: Canvas>(&self, c: &mut C, view_min: Vec2, view_max: Vec2) {
        c.begin_group("walls");
        c.rect(view_min, view_max, Style::fill(WALL_RGB, 1.0));
        c.polygon(
            self.map.boundary.points().iter().copied(),
            Style::fill(FREE_RGB, 1.0),
            "boundary",
        );
        for o in &self.map.obstacles {
            c.polygon(
                o.points().iter().copied(),
                Style::fill(WALL_RGB, 1.0),
                "obstacle",
            );
        }
        c.end_group();
    }

    /// The runs, translucent by outcome so that many read as a density, and where each
    /// failure ended.
    fn draw_trajectories<C: Canvas>(&self, c: &mut C) {
        let u = c.unit();
        c.begin_group("trajectories");
        let (ns, nf) = self.outcome_counts();
        let alpha = |n: usize| (1.5 / (n.max(1) as f32).sqrt()).clamp(0.06, 0.85);
        let width = (1.5 * u).max(0.03);
        for t in self.trajectories {
            let (colour, a, class) = if t.success {
                (SUCCESS_RGB, alpha(ns), "success")
            } else {
                (FAILURE_RGB, alpha(nf), "failure")
            };
            c.polyline(t.points.iter().copied(), Line::new(colour, a, width), class);
        }
        // Where each failure ended, on top of the density.
        let ends = self
            .trajectories
            .iter()
            .filter(|t| !t.success)
            .filter_map(|t| t.points.last().copied());
        c.circles(
            ends,
            (3.0 * u).max(0.05),
            Style {
                fill: Some((FAILURE_RGB, 0.8)),
                stroke: Some(Line::new(OUTLINE_RGB, 0.5, 0.8 * u)),
            },
            "failure-end",
        );
        c.end_group();
    }

    /// The box's start: the object's outline (axis-aligned), of its size.
    fn draw_start<C: Canvas>(&self, c: &mut C, s: Vec2) {
        let u = c.unit();
        let style = Style::stroke(OUTLINE_RGB, 0.8, (1.5 * u).max(0.02));
        match self.bodies.object {
            Shape::Cylinder { diameter_m } => {
                c.circles(std::iter::once(s), diameter_m * 0.5, style, "start");
            }
            shape => {
                let (hx, hy) = shape.half_extents();
                c.polygon(rect_corners(s, 0.0, hx, hy), style, "start");
            }
        }
    }

    /// The goal: a star inside a ring of the goal tolerance.
    fn draw_goal<C: Canvas>(&self, c: &mut C, g: Vec2) {
        let u = c.unit();
        c.circles(
            std::iter::once(g),
            self.bodies.goal_tolerance_m,
            Style::stroke(OUTLINE_RGB, 0.6, (1.0 * u).max(0.015)),
            "goal-tolerance",
        );
        let outer = (9.0 * u).max(0.25);
        c.polygon(
            star(g, outer, outer * 0.45),
            Style {
                fill: Some((GOAL_RGB, 1.0)),
                stroke: Some(outline(u)),
            },
            "goal",
        );
    }

    /// A live frame: the box's trail, the lidar beams, the current goal, the box and the robot.
    fn draw_state<C: Canvas>(&self, c: &mut C, st: &LiveState<'_>) {
        let u = c.unit();
        c.begin_group("state");
        c.polyline(
            st.box_trail.iter().copied(),
            Line::new(TRAIL_RGB, 0.7, (1.5 * u).max(0.02)),
            "box-trail",
        );
        if is_finite(st.robot.position) {
            draw_lidar(c, st.robot.position, st.lidar_endpoints);
        }
        if let Some(g) = st.goal {
            self.draw_current_goal(c, g);
        }
        self.draw_box(c, st.box_pose);
        self.draw_robot(c, st.robot);
        c.end_group();
    }

    /// The goal pushed toward now: a ring of the goal tolerance around a dot.
    fn draw_current_goal<C: Canvas>(&self, c: &mut C, g: Vec2) {
        let u = c.unit();
        c.circles(
            std::iter::once(g),
            self.bodies.goal_tolerance_m,
            Style::stroke(CURRENT_GOAL_RGB, 0.9, (2.0 * u).max(0.03)),
            "current-goal",
        );
        c.circles(
            std::iter::once(g),
            (2.5 * u).max(0.03),
            Style::fill(CURRENT_GOAL_RGB, 0.9),
            "current-goal",
        );
    }

    /// The object: a filled square or rectangle at its yaw, or a filled circle (a cylinder).
    fn draw_box<C: Canvas>(&self, c: &mut C, b: Pose) {
        let u = c.unit();
        let style = Style {
            fill: Some((BOX_RGB, 1.0)),
            stroke: Some(outline(u)),
        };
        match self.bodies.object {
            Shape::Cylinder { diameter_m } => {
                c.circles(std::iter::once(b.position), diameter_m * 0.5, style, "box");
            }
            shape => {
                let (hx, hy) = shape.half_extents();
                c.polygon(rect_corners(b.position, b.yaw_rad, hx, hy), style, "box");
            }
        }
    }

    /// The robot: a filled disc or rectangle (at its heading) with a tick from its centre
    /// along its heading.
    fn draw_robot<C: Canvas>(&self, c: &mut C, robot: Pose) {
        let u = c.unit();
        let style = Style {
            fill: Some((ROBOT_RGB, 1.0)),
            stroke: Some(outline(u)),
        };
        let tick = match self.bodies.robot {
            Footprint::Disc { radius_m } => {
                c.circles(std::iter::once(robot.position), radius_m, style, "robot");
                radius_m
            }
            Footprint::Rect { length_m, width_m } => {
                let (hx, hy) = (length_m * 0.5, width_m * 0.5);
                c.polygon(
                    rect_corners(robot.position, robot.yaw_rad, hx, hy),
                    style,
                    "robot",
                );
                hx
            }
        };
        let (sin, cos) = robot.yaw_rad.sin_cos();
        c.polyline(
            [robot.position, robot.position + Vec2::new(cos, sin) * tick],
            Line::new(FREE_RGB, 1.0, (1.5 * u).max(0.025)),
            "heading",
        );
    }
}

/// The corners of the rectangle of half extents `hx` (along `yaw`) and `hy` about `p`.
fn rect_corners(p: Vec2, yaw: f32, hx: f32, hy: f32) -> [Vec2; 4] {
    let (sin, cos) = yaw.sin_cos();
    let (ax, ay) = (Vec2::new(cos, sin) * hx, Vec2::new(-sin, cos) * hy);
    [p - ax - ay, p + ax - ay, p + ax + ay, p - ax + ay]
}

/// The thin dark outline of filled shapes.
fn outline(unit: f32) -> Line {
    Line::new(OUTLINE_RGB, 1.0, unit.max(0.01))
}

/// The plan's sub-task spaces: their free-space pieces lightly filled (holes cut out), their
/// squares outlined in cycling colours.
fn draw_subtask_spaces<C: Canvas>(c: &mut C, plan: &Plan) {
    let u = c.unit();
    c.begin_group("plan");
    for (i, sts) in plan.subtask_spaces.iter().enumerate() {
        let colour = SQUARE_PALETTE[i % SQUARE_PALETTE.len()];
        // The free-space pieces with their holes (obstacles inside the square), even-odd.
        c.region(
            sts.polygons.iter().chain(&sts.holes).map(Vec::as_slice),
            Style::fill(colour, 0.10),
            "subtask-space",
        );
        c.polygon(
            sts.square.iter().copied().map(v2),
            Style::stroke(colour, 0.75, (2.0 * u).max(0.03)),
            "subtask-square",
        );
    }
    c.end_group();
}

/// The midpoint chain as a thin polyline and the sub-goals as numbered dots.
fn draw_subgoals<C: Canvas>(c: &mut C, plan: &Plan) {
    let u = c.unit();
    c.begin_group("subgoals");
    c.polyline(
        plan.midpoints.iter().copied().map(v2),
        Line::new(MIDPOINT_RGB, 0.8, u.max(0.015)),
        "midpoints",
    );
    let r = (4.0 * u).max(0.07);
    let style = Style {
        fill: Some((SUBGOAL_RGB, 1.0)),
        stroke: Some(outline(u)),
    };
    c.circles(plan.subgoals.iter().copied().map(v2), r, style, "subgoal");
    for (i, g) in plan.subgoals.iter().enumerate() {
        c.label(v2(*g) + Vec2::new(r * 1.2, r * 1.2), &format!("{}", i + 1));
    }
    c.end_group();
}

/// Each narrow passage of the plan: a bar across it at its narrowest point, as long as the
/// passage is wide, labelled with the width (red where the plan keeps less than the
/// comfortable clearance).
fn draw_passages<C: Canvas>(c: &mut C, plan: &Plan) {
    let u = c.unit();
    c.begin_group("passages");
    for p in &plan.passages {
        let at = v2(p.at);
        let axis = v2(p.axis);
        let across = Vec2::new(-axis.y, axis.x) * (0.5 * p.width_m);
        let rgb = if p.below_comfort {
            TIGHT_RGB
        } else {
            PASSAGE_RGB
        };
        c.polyline(
            [at - across, at + across],
            Line::new(rgb, 0.9, (3.0 * u).max(0.04)),
            "passage",
        );
        c.label(
            at + across + Vec2::new(2.0 * u, 2.0 * u),
            &format!("{:.2} m", p.width_m),
        );
    }
    c.end_group();
}

/// Lidar beams from `robot` to each endpoint, and a dot at each hit.
fn draw_lidar<C: Canvas>(c: &mut C, robot: Vec2, ends: &[Vec2]) {
    let u = c.unit();
    c.beams(robot, ends, Line::new(BEAM_RGB, 0.45, u));
    c.circles(
        ends.iter().copied(),
        (1.5 * u).max(0.012),
        Style::fill(BEAM_RGB, 0.9),
        "lidar-hit",
    );
}

/// Write through the workspace's atomic writer, with this module's errors.
pub(super) fn write_file(path: &Path, bytes: &[u8]) -> Result<(), RenderError> {
    if path.file_name().is_none() {
        return Err(RenderError::BadPath {
            path: path.to_path_buf(),
            problem: "the path does not name a file".to_string(),
        });
    }
    crate::fsio::write_atomic(path, bytes).map_err(|source| RenderError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// A five-pointed star around `c`, CCW, first point up.
fn star(c: Vec2, outer: f32, inner: f32) -> [Vec2; 10] {
    let mut pts = [Vec2::ZERO; 10];
    for (i, p) in pts.iter_mut().enumerate() {
        let r = if i % 2 == 0 { outer } else { inner };
        let a = std::f32::consts::FRAC_PI_2 + i as f32 * std::f32::consts::PI / 5.0;
        *p = c + Vec2::new(a.cos(), a.sin()) * r;
    }
    pts
}

/// `(min, max)` grown on every side by 3 % of the larger side, at least 0.2 m.
fn with_margin(min: Vec2, max: Vec2) -> (Vec2, Vec2) {
    let margin = ((max - min).max_element() * 0.03).max(0.2);
    (min - Vec2::splat(margin), max + Vec2::splat(margin))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn star_has_its_first_point_straight_above_the_centre() {
        let s = star(Vec2::new(1.0, 1.0), 2.0, 1.0);
        assert!(
            (s[0] - Vec2::new(1.0, 3.0)).length() < 1e-5,
            "first point {:?}",
            s[0]
        );
    }
}
