//! Pictures of maps, plans and runs: an SVG writer and a raster (RGB / PNG) renderer.
//!
//! A [`Scene`] borrows plain data — a [`Map`], optionally a [`Plan`], finished box
//! [`Trajectory`]s and a [`LiveState`] (robot, box, goal, lidar beams) — and draws it the same
//! way in both back ends:
//!
//! - the free space white, the outside of the boundary and the obstacles dark grey;
//! - the plan's sub-task spaces as translucent outlined squares, their free-space polygons
//!   lightly filled, the midpoint chain as a thin polyline, the sub-goals as numbered dots
//!   (numbers in the SVG only), the goal as a star inside a ring of the goal tolerance;
//! - trajectories green (success) or red (failure), translucent so that many overlapping runs
//!   read as a density, each failure's last point marked;
//! - the live state: lidar beams from the robot, the box (a 0.4 m square at its yaw), the robot
//!   (a disc of radius 0.105 m with a heading tick) and the current goal as a ring.
//!
//! World coordinates are metres, y up. The SVG keeps them (x unchanged, y negated, so its
//! `viewBox` reads in metres) and adds a title line and a legend line above the map. The raster
//! output has no text (tiny-skia draws none); its height follows the aspect ratio of the view.
//! Stroke widths are in metres with a floor of a pixel or two, so that thin lines stay visible
//! on big maps.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use tiny_skia::{
    Color, FillRule, LineCap, LineJoin, Paint, PathBuilder, Pixmap, Stroke, Transform,
};
use tsd_decomp::{Map, Plan};

use crate::Vec2;

/// Robot radius drawn, m (TurtleBot3 Burger footprint).
pub const ROBOT_RADIUS_M: f32 = 0.105;
/// Side of the box drawn, m.
pub const BOX_SIDE_M: f32 = 0.4;
/// Radius of the ring drawn around goals, m: the success tolerance ε_g.
pub const GOAL_TOLERANCE_M: f32 = 0.25;
/// The largest side of a raster image, px; larger requests are scaled down to fit.
pub const MAX_SIDE_PX: u32 = 8192;
/// Nominal width of the SVG picture, px (its `width` attribute); the SVG itself is in metres.
pub const SVG_WIDTH_PX: f32 = 1000.0;

/// Colour of the free space.
pub const FREE_RGB: [u8; 3] = [255, 255, 255];
/// Colour of walls: the outside of the boundary and the obstacles.
pub const WALL_RGB: [u8; 3] = [60, 60, 60];
/// Colour of the box.
pub const BOX_RGB: [u8; 3] = [205, 133, 63];
/// Colour of the robot.
pub const ROBOT_RGB: [u8; 3] = [30, 90, 200];
/// Colour of successful trajectories.
pub const SUCCESS_RGB: [u8; 3] = [0, 150, 70];
/// Colour of failed trajectories.
pub const FAILURE_RGB: [u8; 3] = [215, 40, 40];
/// Colour of the sub-goal dots.
pub const SUBGOAL_RGB: [u8; 3] = [240, 130, 0];
/// Fill colour of the goal star.
pub const GOAL_RGB: [u8; 3] = [255, 200, 0];

const OUTLINE_RGB: [u8; 3] = [30, 30, 30];
const MIDPOINT_RGB: [u8; 3] = [70, 70, 160];
const BEAM_RGB: [u8; 3] = [230, 50, 50];
const TRAIL_RGB: [u8; 3] = [120, 70, 20];
const CURRENT_GOAL_RGB: [u8; 3] = [200, 0, 160];
/// Outline colours of consecutive sub-task squares (cycled), so that overlaps stay readable.
const SQUARE_PALETTE: [[u8; 3]; 4] = [[40, 100, 220], [150, 60, 190], [0, 150, 150], [220, 110, 0]];

/// Everything that can go wrong while writing a picture.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// The file could not be written or moved into place.
    #[error("cannot write {path}: {source}")]
    Io {
        /// The file asked for.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The path does not name a file.
    #[error("cannot write {path}: {problem}")]
    BadPath {
        /// The path given.
        path: PathBuf,
        /// What is wrong with it.
        problem: String,
    },
    /// The PNG encoder failed.
    #[error("cannot encode the png image for {path}: {message}")]
    Encode {
        /// The file asked for.
        path: PathBuf,
        /// The encoder's message.
        message: String,
    },
}

/// One finished run: the box's centre over time, and whether it reached the goal.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trajectory {
    /// The box's centre at each step, m.
    pub points: Vec<Vec2>,
    /// Whether the run succeeded.
    pub success: bool,
}

/// A position and a heading in the map frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Pose {
    /// Centre, m.
    pub position: Vec2,
    /// Heading (robot) or yaw (box), rad, counter-clockwise from +x.
    pub yaw_rad: f32,
}

impl Pose {
    /// A pose from its centre and heading.
    pub fn new(position: Vec2, yaw_rad: f32) -> Self {
        Pose { position, yaw_rad }
    }
}

/// The state of one moment of an episode, for a live frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LiveState<'a> {
    /// The robot's pose.
    pub robot: Pose,
    /// The box's pose.
    pub box_pose: Pose,
    /// The goal the robot is pushing toward now (a sub-goal or the goal), drawn as a ring.
    pub goal: Option<Vec2>,
    /// Lidar beam endpoints in the map frame; each beam is drawn from the robot's centre.
    pub lidar_endpoints: &'a [Vec2],
    /// The box's path so far in this episode (may be empty).
    pub box_trail: &'a [Vec2],
}

/// A raster image: row-major RGB, `height × width × 3` bytes, the top row first.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RgbImage {
    /// Width, px.
    pub width: u32,
    /// Height, px.
    pub height: u32,
    /// The pixels, `[r, g, b]` per pixel, row after row from the top.
    pub data: Vec<u8>,
}

impl RgbImage {
    /// The colour at column `x`, row `y` (from the top), or `None` outside the image.
    pub fn pixel(&self, x: u32, y: u32) -> Option<[u8; 3]> {
        if x >= self.width || y >= self.height {
            return None;
        }
        let i = (y as usize * self.width as usize + x as usize) * 3;
        Some([self.data[i], self.data[i + 1], self.data[i + 2]])
    }
}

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
}

impl<'a> Scene<'a> {
    /// A scene of `map` alone.
    pub fn new(map: &'a Map) -> Self {
        Scene {
            map,
            plan: None,
            trajectories: &[],
            state: None,
            title: None,
            view: None,
        }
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
        let margin = ((max - min).max_element() * 0.03).max(0.2);
        (min - Vec2::splat(margin), max + Vec2::splat(margin))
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

    /// The scene as an SVG document (UTF-8 text), in metres with y negated.
    pub fn to_svg(&self) -> String {
        let (min, max) = self.view_bounds();
        let span = max - min;
        let unit = span.x / SVG_WIDTH_PX;
        let title = self.title_line();
        let legend = self.legend();
        let legend_chars: usize = legend.iter().map(|(t, _)| t.chars().count()).sum();
        let label_font = (span.max_element() / 60.0).max(14.0 * unit);
        // Shrink the text lines to the width (about 0.55 em per character in sans-serif).
        let longest = title.chars().count().max(legend_chars).max(1) as f32;
        let font = label_font.min(0.97 * span.x / (0.55 * longest));
        let lines = if legend.is_empty() { 1.0 } else { 2.0 };
        let band = font * (0.6 + 1.3 * lines);
        // The viewBox in SVG coordinates (x, -y): the view plus the text band above it.
        let (vx, vy, vw, vh) = (min.x, -max.y - band, span.x, span.y + band);
        let mut svg = String::with_capacity(16 * 1024);
        let _ = write!(
            svg,
            r#"<svg xmlns="http://www.w3.org/2000/svg" viewBox="{} {} {} {}" width="{}" height="{}">"#,
            trim_num(vx),
            trim_num(vy),
            trim_num(vw),
            trim_num(vh),
            SVG_WIDTH_PX,
            (SVG_WIDTH_PX * vh / vw).round()
        );
        svg.push('\n');
        let _ = writeln!(svg, "<title>{}</title>", xml_escape(&title));
        let _ = writeln!(
            svg,
            r#"<rect x="{}" y="{}" width="{}" height="{}" fill="white"/>"#,
            trim_num(vx),
            trim_num(vy),
            trim_num(vw),
            trim_num(vh)
        );
        // Everything but the text is clipped to the view, away from the text band.
        let _ = writeln!(
            svg,
            r#"<clipPath id="view"><rect x="{}" y="{}" width="{}" height="{}"/></clipPath>"#,
            trim_num(min.x),
            trim_num(-max.y),
            trim_num(span.x),
            trim_num(span.y)
        );
        svg.push_str("<g clip-path=\"url(#view)\">\n");
        let mut canvas = SvgCanvas {
            out: svg,
            unit,
            font: label_font,
        };
        self.draw(&mut canvas, min, max);
        let mut svg = canvas.out;
        svg.push_str("</g>\n");
        let x = min.x + font * 0.3;
        text_open(&mut svg, "title", Vec2::new(x, vy + font * 1.2), font, unit);
        svg.push_str(&xml_escape(&title));
        svg.push_str("</text>\n");
        if !legend.is_empty() {
            text_open(
                &mut svg,
                "legend",
                Vec2::new(x, vy + font * 2.5),
                font,
                unit,
            );
            for (text, colour) in &legend {
                match colour {
                    Some(rgb) => {
                        let _ = write!(
                            svg,
                            r#"<tspan fill="{}">{}</tspan>"#,
                            hex(*rgb),
                            xml_escape(text)
                        );
                    }
                    None => svg.push_str(&xml_escape(text)),
                }
            }
            svg.push_str("</text>\n");
        }
        svg.push_str("</svg>\n");
        svg
    }

    /// The legend line as pieces of text, each with its colour (`None`: black).
    fn legend(&self) -> Vec<(String, Option<[u8; 3]>)> {
        let mut groups: Vec<Vec<(String, Option<[u8; 3]>)>> = Vec::new();
        if self.plan.is_some() {
            groups.push(vec![
                ("\u{25a1} sub-task space".into(), Some(SQUARE_PALETTE[0])),
                ("\u{25cf} sub-goal".into(), Some(SUBGOAL_RGB)),
                ("\u{2014} midpoints".into(), Some(MIDPOINT_RGB)),
                ("\u{2605} goal".into(), Some([170, 130, 0])),
            ]);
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

    /// The scene as an RGB image `width_px` wide (see [`Scene::raster_size`] for the height).
    pub fn to_rgb(&self, width_px: u32) -> RgbImage {
        let pixmap = self.to_pixmap(width_px);
        let (width, height) = (pixmap.width(), pixmap.height());
        // Every pixel is opaque (an opaque background under source-over drawing), so the
        // premultiplied RGBA of the pixmap is plain RGB plus 255.
        let mut data = vec![0u8; width as usize * height as usize * 3];
        for (rgb, rgba) in data.chunks_exact_mut(3).zip(pixmap.data().chunks_exact(4)) {
            rgb.copy_from_slice(&rgba[..3]);
        }
        RgbImage {
            width,
            height,
            data,
        }
    }

    /// Write the scene as SVG to `path` (atomically: a temporary file, then a rename).
    pub fn save_svg(&self, path: impl AsRef<Path>) -> Result<(), RenderError> {
        write_atomic(path.as_ref(), self.to_svg().as_bytes())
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
        write_atomic(path, &bytes)
    }

    fn to_pixmap(&self, width_px: u32) -> Pixmap {
        let (min, max) = self.view_bounds();
        let (w, h) = self.raster_size(width_px);
        let mut pixmap = Pixmap::new(w, h).expect("raster_size keeps both sides in 1..=8192");
        pixmap.fill(rgba(WALL_RGB, 1.0));
        let scale = w as f32 / (max.x - min.x);
        let mut canvas = RasterCanvas {
            pixmap,
            scale,
            origin: Vec2::new(min.x, max.y),
            builder: PathBuilder::new(),
        };
        self.draw(&mut canvas, min, max);
        canvas.pixmap
    }

    fn outcome_counts(&self) -> (usize, usize) {
        let ns = self.trajectories.iter().filter(|t| t.success).count();
        (ns, self.trajectories.len() - ns)
    }

    /// Draw everything, back to front, on either back end.
    fn draw<C: Canvas>(&self, c: &mut C, view_min: Vec2, view_max: Vec2) {
        let u = c.unit();
        let px = |n: f32| n * u;
        let outline = Line::new(OUTLINE_RGB, 1.0, px(1.0).max(0.01));

        // The walls: dark everywhere (the background), the free space white, obstacles dark.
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

        let (start, goal) = match (self.plan, self.map.task) {
            (Some(p), _) => (Some(v2(p.start)), Some(v2(p.goal))),
            (None, Some(t)) => (Some(t.box_start), Some(t.goal)),
            (None, None) => (None, None),
        };

        if let Some(plan) = self.plan {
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
                    Style::stroke(colour, 0.75, px(2.0).max(0.03)),
                    "subtask-square",
                );
            }
            c.end_group();
        }

        if !self.trajectories.is_empty() {
            c.begin_group("trajectories");
            let (ns, nf) = self.outcome_counts();
            let alpha = |n: usize| (1.5 / (n.max(1) as f32).sqrt()).clamp(0.06, 0.85);
            let width = px(1.5).max(0.03);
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
                px(3.0).max(0.05),
                Style {
                    fill: Some((FAILURE_RGB, 0.8)),
                    stroke: Some(Line::new(OUTLINE_RGB, 0.5, px(0.8))),
                },
                "failure-end",
            );
            c.end_group();
        }

        if let Some(plan) = self.plan {
            c.begin_group("subgoals");
            // Above the runs, so that the planned path stays readable under a dense bundle.
            c.polyline(
                plan.midpoints.iter().copied().map(v2),
                Line::new(MIDPOINT_RGB, 0.8, px(1.0).max(0.015)),
                "midpoints",
            );
            let r = px(4.0).max(0.07);
            let style = Style {
                fill: Some((SUBGOAL_RGB, 1.0)),
                stroke: Some(outline),
            };
            c.circles(plan.subgoals.iter().copied().map(v2), r, style, "subgoal");
            for (i, g) in plan.subgoals.iter().enumerate() {
                c.label(v2(*g) + Vec2::new(r * 1.2, r * 1.2), &format!("{}", i + 1));
            }
            c.end_group();
        }

        if let Some(s) = start {
            let h = BOX_SIDE_M / 2.0;
            c.polygon(
                [
                    s + Vec2::new(-h, -h),
                    s + Vec2::new(h, -h),
                    s + Vec2::new(h, h),
                    s + Vec2::new(-h, h),
                ],
                Style::stroke(OUTLINE_RGB, 0.8, px(1.5).max(0.02)),
                "start",
            );
        }
        if let Some(g) = goal {
            c.circles(
                std::iter::once(g),
                GOAL_TOLERANCE_M,
                Style::stroke(OUTLINE_RGB, 0.6, px(1.0).max(0.015)),
                "goal-tolerance",
            );
            let outer = px(9.0).max(0.25);
            c.polygon(
                star(g, outer, outer * 0.45),
                Style {
                    fill: Some((GOAL_RGB, 1.0)),
                    stroke: Some(outline),
                },
                "goal",
            );
        }

        if let Some(st) = self.state {
            c.begin_group("state");
            let robot = st.robot.position;
            c.polyline(
                st.box_trail.iter().copied(),
                Line::new(TRAIL_RGB, 0.7, px(1.5).max(0.02)),
                "box-trail",
            );
            if is_finite(robot) {
                c.beams(
                    robot,
                    st.lidar_endpoints,
                    Line::new(BEAM_RGB, 0.45, px(1.0)),
                );
                c.circles(
                    st.lidar_endpoints.iter().copied(),
                    px(1.5).max(0.012),
                    Style::fill(BEAM_RGB, 0.9),
                    "lidar-hit",
                );
            }
            if let Some(g) = st.goal {
                c.circles(
                    std::iter::once(g),
                    GOAL_TOLERANCE_M,
                    Style::stroke(CURRENT_GOAL_RGB, 0.9, px(2.0).max(0.03)),
                    "current-goal",
                );
                c.circles(
                    std::iter::once(g),
                    px(2.5).max(0.03),
                    Style::fill(CURRENT_GOAL_RGB, 0.9),
                    "current-goal",
                );
            }
            let b = st.box_pose;
            let (sin, cos) = b.yaw_rad.sin_cos();
            let (ax, ay) = (
                Vec2::new(cos, sin) * (BOX_SIDE_M / 2.0),
                Vec2::new(-sin, cos) * (BOX_SIDE_M / 2.0),
            );
            let p = b.position;
            c.polygon(
                [p - ax - ay, p + ax - ay, p + ax + ay, p - ax + ay],
                Style {
                    fill: Some((BOX_RGB, 1.0)),
                    stroke: Some(outline),
                },
                "box",
            );
            c.circles(
                std::iter::once(robot),
                ROBOT_RADIUS_M,
                Style {
                    fill: Some((ROBOT_RGB, 1.0)),
                    stroke: Some(outline),
                },
                "robot",
            );
            let (sin, cos) = st.robot.yaw_rad.sin_cos();
            c.polyline(
                [robot, robot + Vec2::new(cos, sin) * ROBOT_RADIUS_M],
                Line::new(FREE_RGB, 1.0, px(1.5).max(0.025)),
                "heading",
            );
            c.end_group();
        }
    }
}

/// A stroke: colour, opacity, width in metres.
#[derive(Clone, Copy, Debug)]
struct Line {
    rgb: [u8; 3],
    alpha: f32,
    width_m: f32,
}

impl Line {
    fn new(rgb: [u8; 3], alpha: f32, width_m: f32) -> Self {
        Line {
            rgb,
            alpha,
            width_m,
        }
    }
}

/// How to paint a closed shape: an optional fill `(colour, opacity)` and an optional stroke.
#[derive(Clone, Copy, Debug)]
struct Style {
    fill: Option<([u8; 3], f32)>,
    stroke: Option<Line>,
}

impl Style {
    fn fill(rgb: [u8; 3], alpha: f32) -> Self {
        Style {
            fill: Some((rgb, alpha)),
            stroke: None,
        }
    }

    fn stroke(rgb: [u8; 3], alpha: f32, width_m: f32) -> Self {
        Style {
            fill: None,
            stroke: Some(Line::new(rgb, alpha, width_m)),
        }
    }
}

/// A drawing surface in world coordinates (metres, y up). Non-finite points are skipped.
trait Canvas {
    /// Metres per pixel (nominal for the SVG).
    fn unit(&self) -> f32;
    fn begin_group(&mut self, _id: &str) {}
    fn end_group(&mut self) {}
    fn rect(&mut self, min: Vec2, max: Vec2, style: Style);
    fn polygon<I: IntoIterator<Item = Vec2>>(&mut self, points: I, style: Style, class: &str);
    /// Closed rings filled together by the even-odd rule (pieces and their holes).
    fn region<'r, I: IntoIterator<Item = &'r [[f32; 2]]>>(
        &mut self,
        rings: I,
        style: Style,
        class: &str,
    );
    fn polyline<I: IntoIterator<Item = Vec2>>(&mut self, points: I, stroke: Line, class: &str);
    fn circles<I: IntoIterator<Item = Vec2>>(
        &mut self,
        centres: I,
        radius_m: f32,
        style: Style,
        class: &str,
    );
    /// Segments from `origin` to each end (lidar beams), without allocating per beam.
    fn beams(&mut self, origin: Vec2, ends: &[Vec2], stroke: Line);
    /// A short text label (SVG only).
    fn label(&mut self, _at: Vec2, _text: &str) {}
}

struct SvgCanvas {
    out: String,
    unit: f32,
    font: f32,
}

impl SvgCanvas {
    fn paint_attrs(&mut self, style: Style) {
        match style.fill {
            Some((rgb, a)) => {
                let _ = write!(self.out, r#" fill="{}""#, hex(rgb));
                if a < 1.0 {
                    let _ = write!(self.out, r#" fill-opacity="{}""#, trim_num(a));
                }
            }
            None => self.out.push_str(r#" fill="none""#),
        }
        if let Some(s) = style.stroke {
            self.stroke_attrs(s);
        }
    }

    fn stroke_attrs(&mut self, s: Line) {
        let _ = write!(
            self.out,
            r#" stroke="{}" stroke-width="{}""#,
            hex(s.rgb),
            trim_num(s.width_m)
        );
        if s.alpha < 1.0 {
            let _ = write!(self.out, r#" stroke-opacity="{}""#, trim_num(s.alpha));
        }
    }

    /// `x,y x,y ...` in SVG coordinates, dropping points closer than half a pixel to the last.
    fn points<I: IntoIterator<Item = Vec2>>(&mut self, points: I, decimate: bool) -> usize {
        let tol2 = if decimate {
            (0.5 * self.unit).powi(2)
        } else {
            0.0
        };
        let mut last: Option<Vec2> = None;
        let mut pending: Option<Vec2> = None;
        let mut n = 0;
        for p in points.into_iter().filter(|p| is_finite(*p)) {
            if let Some(l) = last {
                if (p - l).length_squared() < tol2 {
                    pending = Some(p);
                    continue;
                }
            }
            self.point(p, n);
            n += 1;
            last = Some(p);
            pending = None;
        }
        if let Some(p) = pending {
            self.point(p, n);
            n += 1;
        }
        n
    }

    fn point(&mut self, p: Vec2, n: usize) {
        if n > 0 {
            self.out.push(' ');
        }
        let _ = write!(self.out, "{},{}", trim_num(p.x), trim_num(-p.y));
    }
}

impl Canvas for SvgCanvas {
    fn unit(&self) -> f32 {
        self.unit
    }

    fn begin_group(&mut self, id: &str) {
        let _ = writeln!(self.out, r#"<g id="{id}">"#);
    }

    fn end_group(&mut self) {
        self.out.push_str("</g>\n");
    }

    fn rect(&mut self, min: Vec2, max: Vec2, style: Style) {
        let _ = write!(
            self.out,
            r#"<rect x="{}" y="{}" width="{}" height="{}""#,
            trim_num(min.x),
            trim_num(-max.y),
            trim_num(max.x - min.x),
            trim_num(max.y - min.y)
        );
        self.paint_attrs(style);
        self.out.push_str("/>\n");
    }

    fn polygon<I: IntoIterator<Item = Vec2>>(&mut self, points: I, style: Style, class: &str) {
        let _ = write!(self.out, r#"<polygon class="{class}" points=""#);
        self.points(points, false);
        self.out.push('"');
        self.paint_attrs(style);
        if style.stroke.is_some() {
            self.out.push_str(r#" stroke-linejoin="round""#);
        }
        self.out.push_str("/>\n");
    }

    fn region<'r, I: IntoIterator<Item = &'r [[f32; 2]]>>(
        &mut self,
        rings: I,
        style: Style,
        class: &str,
    ) {
        let _ = write!(self.out, r#"<path class="{class}" d=""#);
        let mut any = false;
        for ring in rings {
            let mut first = true;
            for p in ring.iter().copied().map(v2).filter(|p| is_finite(*p)) {
                let _ = write!(
                    self.out,
                    "{}{},{}",
                    if first { "M" } else { "L" },
                    trim_num(p.x),
                    trim_num(-p.y)
                );
                first = false;
            }
            if !first {
                self.out.push('Z');
                any = true;
            }
        }
        if !any {
            self.out.push_str("M0,0");
        }
        self.out.push_str(r#"" fill-rule="evenodd""#);
        self.paint_attrs(style);
        self.out.push_str("/>\n");
    }

    fn polyline<I: IntoIterator<Item = Vec2>>(&mut self, points: I, stroke: Line, class: &str) {
        let _ = write!(self.out, r#"<polyline class="{class}" points=""#);
        self.points(points, true);
        self.out.push_str(r#"" fill="none""#);
        self.stroke_attrs(stroke);
        self.out
            .push_str(r#" stroke-linejoin="round" stroke-linecap="round"/>"#);
        self.out.push('\n');
    }

    fn circles<I: IntoIterator<Item = Vec2>>(
        &mut self,
        centres: I,
        radius_m: f32,
        style: Style,
        class: &str,
    ) {
        for p in centres.into_iter().filter(|p| is_finite(*p)) {
            let _ = write!(
                self.out,
                r#"<circle class="{class}" cx="{}" cy="{}" r="{}""#,
                trim_num(p.x),
                trim_num(-p.y),
                trim_num(radius_m)
            );
            self.paint_attrs(style);
            self.out.push_str("/>\n");
        }
    }

    fn beams(&mut self, origin: Vec2, ends: &[Vec2], stroke: Line) {
        if ends.is_empty() {
            return;
        }
        self.out.push_str(r#"<path class="lidar" d=""#);
        for e in ends.iter().filter(|e| is_finite(**e)) {
            let _ = write!(
                self.out,
                "M{},{}L{},{}",
                trim_num(origin.x),
                trim_num(-origin.y),
                trim_num(e.x),
                trim_num(-e.y)
            );
        }
        self.out.push_str(r#"" fill="none""#);
        self.stroke_attrs(stroke);
        self.out.push_str("/>\n");
    }

    fn label(&mut self, at: Vec2, text: &str) {
        if !is_finite(at) {
            return;
        }
        text_open(
            &mut self.out,
            "label",
            Vec2::new(at.x, -at.y),
            self.font * 0.8,
            self.unit,
        );
        self.out.push_str(&xml_escape(text));
        self.out.push_str("</text>\n");
    }
}

struct RasterCanvas {
    pixmap: Pixmap,
    /// Pixels per metre.
    scale: f32,
    /// The world point at pixel (0, 0): the view's top-left corner.
    origin: Vec2,
    /// Reused between shapes, so that drawing allocates no path per shape.
    builder: PathBuilder,
}

impl RasterCanvas {
    fn px(&self, p: Vec2) -> (f32, f32) {
        (
            (p.x - self.origin.x) * self.scale,
            (self.origin.y - p.y) * self.scale,
        )
    }

    /// Paint the path built so far, then hand its storage back to the builder.
    fn paint(&mut self, style: Style) {
        self.paint_with(style, FillRule::Winding);
    }

    fn paint_with(&mut self, style: Style, fill_rule: FillRule) {
        let builder = std::mem::take(&mut self.builder);
        let Some(path) = builder.finish() else {
            return;
        };
        if let Some((rgb, a)) = style.fill {
            let paint = solid(rgb, a);
            self.pixmap
                .fill_path(&path, &paint, fill_rule, Transform::identity(), None);
        }
        if let Some(s) = style.stroke {
            let paint = solid(s.rgb, s.alpha);
            let stroke = Stroke {
                width: (s.width_m * self.scale).max(0.0),
                line_cap: LineCap::Round,
                line_join: LineJoin::Round,
                ..Stroke::default()
            };
            self.pixmap
                .stroke_path(&path, &paint, &stroke, Transform::identity(), None);
        }
        self.builder = path.clear();
    }

    /// Add points as one open (or closed) subpath, dropping points within half a pixel of the
    /// last one kept.
    fn add_points<I: IntoIterator<Item = Vec2>>(&mut self, points: I, close: bool) {
        let mut last: Option<(f32, f32)> = None;
        let mut pending: Option<(f32, f32)> = None;
        for p in points.into_iter().filter(|p| is_finite(*p)) {
            let (x, y) = self.px(p);
            match last {
                None => self.builder.move_to(x, y),
                Some((lx, ly)) => {
                    if (x - lx).powi(2) + (y - ly).powi(2) < 0.25 {
                        pending = Some((x, y));
                        continue;
                    }
                    self.builder.line_to(x, y);
                }
            }
            last = Some((x, y));
            pending = None;
        }
        if let Some((x, y)) = pending {
            self.builder.line_to(x, y);
        }
        if close && last.is_some() {
            self.builder.close();
        }
    }
}

impl Canvas for RasterCanvas {
    fn unit(&self) -> f32 {
        1.0 / self.scale
    }

    fn rect(&mut self, min: Vec2, max: Vec2, style: Style) {
        self.add_points(
            [min, Vec2::new(max.x, min.y), max, Vec2::new(min.x, max.y)],
            true,
        );
        self.paint(style);
    }

    fn polygon<I: IntoIterator<Item = Vec2>>(&mut self, points: I, style: Style, _class: &str) {
        self.add_points(points, true);
        self.paint(style);
    }

    fn region<'r, I: IntoIterator<Item = &'r [[f32; 2]]>>(
        &mut self,
        rings: I,
        style: Style,
        _class: &str,
    ) {
        for ring in rings {
            self.add_points(ring.iter().copied().map(v2), true);
        }
        self.paint_with(style, FillRule::EvenOdd);
    }

    fn polyline<I: IntoIterator<Item = Vec2>>(&mut self, points: I, stroke: Line, _class: &str) {
        self.add_points(points, false);
        self.paint(Style {
            fill: None,
            stroke: Some(stroke),
        });
    }

    fn circles<I: IntoIterator<Item = Vec2>>(
        &mut self,
        centres: I,
        radius_m: f32,
        style: Style,
        _class: &str,
    ) {
        let r = radius_m * self.scale;
        if r.is_nan() || r <= 0.0 {
            return;
        }
        for p in centres.into_iter().filter(|p| is_finite(*p)) {
            let (x, y) = self.px(p);
            self.builder.push_circle(x, y, r);
        }
        self.paint(style);
    }

    fn beams(&mut self, origin: Vec2, ends: &[Vec2], stroke: Line) {
        // One-pixel lines blended straight into the pixels: tiny-skia's anti-aliased hairlines
        // cost about 20 µs a beam, this about 1 µs, and it allocates nothing.
        let (ox, oy) = self.px(origin);
        for e in ends.iter().filter(|e| is_finite(**e)) {
            let (x, y) = self.px(*e);
            blend_line(&mut self.pixmap, (ox, oy), (x, y), stroke.rgb, stroke.alpha);
        }
    }
}

/// Draw a one-pixel anti-aliased line (Wu's: the coverage of each step split between the two
/// pixels across the line) in `rgb` at opacity `alpha`, clipped to the pixmap. The pixmap
/// must be opaque, as every pixmap here is.
fn blend_line(pixmap: &mut Pixmap, a: (f32, f32), b: (f32, f32), rgb: [u8; 3], alpha: f32) {
    let (w, h) = (pixmap.width() as i64, pixmap.height() as i64);
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let len = dx.abs().max(dy.abs());
    if !(len.is_finite() && alpha > 0.0) {
        return;
    }
    // Clip the parameter range to the image (plus a pixel) so that long beams off-screen cost
    // nothing; this also bounds the loop below.
    let (mut t0, mut t1) = (0.0f32, 1.0f32);
    for (p, d, lo, hi) in [(a.0, dx, -1.0, w as f32), (a.1, dy, -1.0, h as f32)] {
        if d.abs() < 1e-12 {
            if p < lo || p > hi {
                return;
            }
        } else {
            let (ta, tb) = ((lo - p) / d, (hi - p) / d);
            t0 = t0.max(ta.min(tb));
            t1 = t1.min(ta.max(tb));
        }
    }
    if t0 > t1 {
        return;
    }
    let steps = (len * (t1 - t0)).ceil().max(1.0) as i64;
    let pixels = pixmap.pixels_mut();
    let mut plot = |x: i64, y: i64, cov: f32| {
        if x < 0 || y < 0 || x >= w || y >= h || cov <= 0.0 {
            return;
        }
        let k = alpha * cov;
        let px = &mut pixels[(y * w + x) as usize];
        let mix = |dst: u8, src: u8| (dst as f32 + (src as f32 - dst as f32) * k).round() as u8;
        let c = tiny_skia::PremultipliedColorU8::from_rgba(
            mix(px.red(), rgb[0]),
            mix(px.green(), rgb[1]),
            mix(px.blue(), rgb[2]),
            255,
        );
        if let Some(c) = c {
            *px = c;
        }
    };
    let x_major = dx.abs() >= dy.abs();
    for i in 0..=steps {
        let t = t0 + (t1 - t0) * i as f32 / steps as f32;
        // Pixel centres are at integer + 0.5.
        let (x, y) = (a.0 + dx * t - 0.5, a.1 + dy * t - 0.5);
        if x_major {
            let (xi, yf) = (x.round() as i64, y.floor());
            let f = y - yf;
            plot(xi, yf as i64, 1.0 - f);
            plot(xi, yf as i64 + 1, f);
        } else {
            let (yi, xf) = (y.round() as i64, x.floor());
            let f = x - xf;
            plot(xf as i64, yi, 1.0 - f);
            plot(xf as i64 + 1, yi, f);
        }
    }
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

fn v2(p: [f32; 2]) -> Vec2 {
    Vec2::new(p[0], p[1])
}

fn is_finite(p: Vec2) -> bool {
    p.x.is_finite() && p.y.is_finite()
}

fn rgba(rgb: [u8; 3], alpha: f32) -> Color {
    Color::from_rgba8(
        rgb[0],
        rgb[1],
        rgb[2],
        (alpha.clamp(0.0, 1.0) * 255.0).round() as u8,
    )
}

fn solid(rgb: [u8; 3], alpha: f32) -> Paint<'static> {
    let mut paint = Paint {
        anti_alias: true,
        ..Paint::default()
    };
    paint.set_color(rgba(rgb, alpha));
    paint
}

fn hex(rgb: [u8; 3]) -> String {
    format!("#{:02x}{:02x}{:02x}", rgb[0], rgb[1], rgb[2])
}

/// A number with at most 3 decimals (millimetres), without trailing zeros.
fn trim_num(v: f32) -> String {
    if !v.is_finite() {
        return "0".to_string();
    }
    let mut s = format!("{v:.3}");
    if s.contains('.') {
        while s.ends_with('0') {
            s.pop();
        }
        if s.ends_with('.') {
            s.pop();
        }
    }
    if s == "-0" {
        s = "0".to_string();
    }
    s
}

/// Open a `<text>` element at `at` (SVG coordinates) of `font_m` metres. The text is laid out
/// in nominal pixels and scaled to metres: some renderers (librsvg) garble glyphs whose font
/// size is a small fraction of a user unit.
fn text_open(out: &mut String, class: &str, at: Vec2, font_m: f32, unit: f32) {
    let unit = if unit > 0.0 && unit.is_finite() {
        unit
    } else {
        1.0
    };
    let _ = write!(
        out,
        r#"<text class="{class}" transform="translate({} {}) scale({:.6})" font-family="sans-serif" font-size="{}" fill="black" xml:space="preserve">"#,
        trim_num(at.x),
        trim_num(at.y),
        unit,
        trim_num(font_m / unit)
    );
}

fn xml_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for ch in s.chars() {
        match ch {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            _ => out.push(ch),
        }
    }
    out
}

/// Write `bytes` to `path` through a temporary file in the same folder and a rename, so that a
/// reader never sees a half-written file.
fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), RenderError> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let Some(name) = path.file_name() else {
        return Err(RenderError::BadPath {
            path: path.to_path_buf(),
            problem: "the path does not name a file".to_string(),
        });
    };
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let tmp = dir.join(format!(
        ".{}.{}.{}.tmp",
        name.to_string_lossy(),
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    let io = |source| RenderError::Io {
        path: path.to_path_buf(),
        source,
    };
    std::fs::write(&tmp, bytes).map_err(io)?;
    if let Err(e) = std::fs::rename(&tmp, path) {
        let _ = std::fs::remove_file(&tmp);
        return Err(io(e));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_written_without_trailing_zeros() {
        assert_eq!(trim_num(6.0), "6");
        assert_eq!(trim_num(-0.0001), "0");
        assert_eq!(trim_num(1.25), "1.25");
        assert_eq!(trim_num(f32::NAN), "0");
    }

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
