//! ROS occupancy grids (the `map_server` / `nav2_map_server` format: a YAML file and a PGM or
//! PNG image) as tsd [`Map`]s.
//!
//! # The YAML file
//!
//! ```yaml
//! image: turtlebot3_world.pgm     # required; relative to the YAML file's folder, or absolute
//! resolution: 0.05                # required; metres per cell, finite and > 0
//! origin: [-10.0, -10.0, 0.0]     # required; [x, y, yaw]: pose of the lower-left corner of
//!                                 #   the lower-left cell, metres and radians, finite
//! negate: 0                       # optional, 0 / 1 (or false / true); default 0
//! occupied_thresh: 0.65           # required; in [0, 1]
//! free_thresh: 0.196              # required; in [0, 1] and < occupied_thresh
//! mode: trinary                   # optional: trinary (default), scale or raw
//! tsd:                            # optional, tsd's own section (ROS tools ignore it)
//!   name: turtlebot3_world        #   the map's name (default: the file's stem)
//!   description: ...              #   one line for humans
//!   task: {box_start: [x, y], goal: [x, y]}   # the map's default task, metres
//! ```
//!
//! Any other key is an error (a misspelt `ocupied_thresh` must not pass silently).
//!
//! # Occupancy, exactly as map_server computes it
//!
//! The image is read as gray values `v` in `0..=maxval` (PGM P5 / P2, 8- or 16-bit; PNG with
//! gray, gray + alpha, RGB, RGBA or a palette, colour reduced to Rec. 601 luminance as nav2's
//! GraphicsMagick does; PNG alpha is not averaged in). Then `p = (maxval - v) / maxval`, or
//! `p = v / maxval` when `negate` is set, and a cell is
//! - **occupied** if `p > occupied_thresh`,
//! - **free** if `p < free_thresh`,
//! - **unknown** otherwise.
//!
//! In `scale` mode a pixel with alpha below 255 is unknown, and the cells between the two
//! thresholds (partial occupancy) are unknown as well. In `raw` mode the gray value is the
//! occupancy in percent (`negate` is ignored, as in nav2): `p = v / 100`, thresholded the same
//! way, and values above 100 are unknown. With map_saver's defaults (254 free, 0 occupied, 205
//! unknown, thresholds 0.65 / 0.196) a saved map reads back exactly.
//!
//! Unknown cells are obstacles unless [`RosImportConfig::unknown_is_free`].
//!
//! # Frames
//!
//! Image row 0 is the **top** of the map (largest y). [`OccupancyGrid`] stores cells as
//! `nav_msgs/OccupancyGrid` does: index `row * width + col`, row 0 at the **bottom**. Cell
//! `(col, row)` covers `[col, col + 1] × [row, row + 1] × resolution` in the grid frame, whose
//! origin is the lower-left corner of the lower-left cell; a point of the grid frame `q` is
//! `origin_xy + R(yaw) q` in the map frame. So the centre of cell `(col, row)` is
//! `origin_xy + R(yaw) ((col + 0.5) res, (row + 0.5) res)`. A non-zero yaw rotates the whole map
//! about `origin_xy`. Every coordinate of the resulting [`Map`] is in metres in the map frame.
//!
//! # Conversion to a [`Map`]
//!
//! 1. **Region.** The passable cells (free, plus unknown if `unknown_is_free`) are split into
//!    4-connected components (two cells touching only at a corner are not connected: nothing
//!    passes there). The component containing the task's start is chosen, else the largest; it
//!    must cover at least `min_free_area_m2`. Every other free cell (free pockets inside walls,
//!    pinholes, free space behind a wall) becomes obstacle.
//! 2. **Specks.** Every occupied cell inside the region stays an obstacle by default, however
//!    small: at 5 cm per cell a table or chair leg is one or two cells, and a box pushed through
//!    it would hit a real leg. Erasing specks is explicit: with
//!    [`RosImportConfig::min_obstacle_area_m2`] above 0 (TOML also `erase_specks_below_m2`,
//!    `tsd import-map --erase-specks-below M2`), holes in the region (8-connected groups of
//!    non-region cells not reaching the image border) smaller than it are filled as free, and
//!    [`FreeRegion::erased_specks`] lists each one (cells, area, position).
//!    Where two region cells touch only diagonally (a 2 × 2 block with free cells on one
//!    diagonal and obstacles on the other), one of them is made obstacle, so that the region's
//!    outline never touches itself; the region is then taken again as one 4-connected component.
//! 3. **Contours.** The cell edges between the region and the rest are traced into rings (the
//!    region on the left): one counter-clockwise outer ring, the [`Map::boundary`], and one
//!    clockwise ring per hole, the [`Map::obstacles`]. The rings run along cell **corners**; they
//!    are then smoothed: single-cell steps are cut through the midpoints of the cell edges
//!    (a staircase becomes a straight slope), corners between straight runs of two cells or
//!    more are kept (a rectangle stays exact); the result is within half a cell of the pixel
//!    outline and its area within 1/8 cell per cut corner of the pixel area. Then each ring is
//!    simplified by Douglas–Peucker with `simplify_tolerance_m` (default: one cell).
//! 4. **Repair.** If a simplified ring has too few points, a flipped or zero area, or touches
//!    itself or another ring, or a hole leaves the boundary or enters another hole, the
//!    rings involved are simplified again with half the tolerance, then a quarter, then not at
//!    all (the midpoint ring), then the raw cell-corner ring, which is always valid. The map is
//!    finally checked by [`Map::validate`].
//!
//! Start and goal: [`check_task`] says whether both lie in the same cleaned free region, and
//! names the file and the point (`start`, `goal`) when they do not.

mod contour;
mod image;
mod region;

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::{DecompError, Map, Polygon, Result, Task, Vec2};

impl Map {
    /// A bundled name, or else a path to a map file: a ROS map_server YAML (read with the
    /// default import settings) or a TOML map.
    pub fn resolve(name_or_path: &str) -> Result<Map> {
        let path = Path::new(name_or_path);
        if Map::bundled_names().contains(&name_or_path) {
            Map::bundled(name_or_path)
        } else if is_ros_yaml(path) {
            load_ros_map(path, &RosImportConfig::default(), None)
        } else if path.exists() || name_or_path.contains(['/', '.']) {
            Map::load(name_or_path)
        } else {
            Map::bundled(name_or_path)
        }
    }
}

/// Options of the conversion from an occupancy grid to a [`Map`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RosImportConfig {
    /// Treat unknown cells as free (default `false`: unknown is obstacle).
    pub unknown_is_free: bool,
    /// Obstacle specks inside the free region smaller than this are erased (filled as free),
    /// m² (default 0: every obstacle is kept, the 3–5 cm legs of tables and chairs included).
    /// A configuration that sets it keeps its meaning: 0.01 (the default before thin
    /// obstacles were kept, a 10 cm square: 4 cells at 5 cm) erases SLAM noise and legs alike.
    /// Also read as `erase_specks_below_m2`. What was erased is reported by
    /// [`FreeRegion::erased_specks`].
    #[serde(alias = "erase_specks_below_m2")]
    pub min_obstacle_area_m2: f32,
    /// The chosen free region must be at least this large, m² (default 0.25).
    pub min_free_area_m2: f32,
    /// Douglas–Peucker tolerance of the contours, m (default `None`: one cell).
    pub simplify_tolerance_m: Option<f32>,
}

impl Default for RosImportConfig {
    fn default() -> Self {
        RosImportConfig {
            unknown_is_free: false,
            min_obstacle_area_m2: 0.0,
            min_free_area_m2: 0.25,
            simplify_tolerance_m: None,
        }
    }
}

impl RosImportConfig {
    /// Check the ranges: areas and tolerance finite and non-negative.
    pub fn validate(&self) -> Result<()> {
        let bad = |name: &str, value: f32, problem: &str| DecompError::BadParameter {
            name: name.to_string(),
            value: f64::from(value),
            problem: problem.to_string(),
        };
        for (name, v) in [
            ("min_obstacle_area_m2", self.min_obstacle_area_m2),
            ("min_free_area_m2", self.min_free_area_m2),
        ] {
            if !v.is_finite() || v < 0.0 {
                return Err(bad(name, v, "must be finite and >= 0"));
            }
        }
        if let Some(t) = self.simplify_tolerance_m {
            if !t.is_finite() || t < 0.0 {
                return Err(bad("simplify_tolerance_m", t, "must be finite and >= 0"));
            }
        }
        Ok(())
    }
}

/// The state of one cell of an occupancy grid.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Cell {
    /// Free space.
    Free,
    /// An obstacle.
    Occupied,
    /// Not observed (or, in `scale` mode, partially occupied).
    Unknown,
}

/// How map_server turns gray values into occupancy (the YAML's `mode`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum RosMapMode {
    /// Free, occupied or unknown by the thresholds (the default).
    #[default]
    Trinary,
    /// Like trinary, with partial occupancy between the thresholds and alpha < 255 unknown.
    Scale,
    /// The gray value is the occupancy in percent; above 100 is unknown.
    Raw,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct YamlFile {
    image: String,
    resolution: f64,
    origin: Vec<f64>,
    #[serde(default)]
    negate: Option<yaml_serde::Value>,
    occupied_thresh: f64,
    free_thresh: f64,
    #[serde(default)]
    mode: Option<String>,
    #[serde(default)]
    tsd: Option<TsdSection>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TsdSection {
    #[serde(default)]
    name: Option<String>,
    #[serde(default)]
    description: Option<String>,
    #[serde(default)]
    task: Option<TaskSection>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TaskSection {
    box_start: [f64; 2],
    goal: [f64; 2],
}

/// An occupancy grid: cells (row 0 at the bottom), their size and the grid's pose.
#[derive(Clone, Debug)]
pub struct OccupancyGrid {
    source: String,
    image: Option<PathBuf>,
    name: String,
    description: String,
    width: usize,
    height: usize,
    resolution_m: f64,
    origin: [f64; 2],
    yaw_rad: f64,
    cells: Vec<Cell>,
    task: Option<Task>,
}

fn ros_err(file: &str, field: &str, problem: impl Into<String>) -> DecompError {
    DecompError::RosMap {
        file: file.to_string(),
        field: field.to_string(),
        problem: problem.into(),
    }
}

impl OccupancyGrid {
    /// Load a map_server YAML file and its image. Errors name the file and the field.
    pub fn load(yaml_path: impl AsRef<Path>) -> Result<OccupancyGrid> {
        let yaml_path = yaml_path.as_ref();
        let file = yaml_path.display().to_string();
        let text =
            crate::fsio::read_regular_to_string(yaml_path).map_err(|source| DecompError::Io {
                path: yaml_path.to_path_buf(),
                source,
            })?;
        let y: YamlFile = yaml_serde::from_str(&text).map_err(|e| DecompError::Parse {
            origin: file.clone(),
            message: e.to_string(),
        })?;
        let err = |field: &str, problem: String| ros_err(&file, field, problem);
        if !(y.resolution.is_finite() && y.resolution > 0.0) {
            return Err(err(
                "resolution",
                format!("must be finite and > 0, got {}", y.resolution),
            ));
        }
        if y.origin.len() != 3 {
            return Err(err(
                "origin",
                format!("must be [x, y, yaw], got {} numbers", y.origin.len()),
            ));
        }
        if let Some(i) = y.origin.iter().position(|v| !v.is_finite()) {
            return Err(err("origin", format!("element {i} is not finite")));
        }
        for (name, t) in [
            ("occupied_thresh", y.occupied_thresh),
            ("free_thresh", y.free_thresh),
        ] {
            if !(0.0..=1.0).contains(&t) {
                return Err(err(name, format!("must be in [0, 1], got {t}")));
            }
        }
        if y.free_thresh >= y.occupied_thresh {
            return Err(err(
                "free_thresh",
                format!(
                    "must be below occupied_thresh ({} >= {})",
                    y.free_thresh, y.occupied_thresh
                ),
            ));
        }
        let negate = match &y.negate {
            None => false,
            Some(yaml_serde::Value::Bool(b)) => *b,
            Some(yaml_serde::Value::Number(n)) if n.as_i64() == Some(0) => false,
            Some(yaml_serde::Value::Number(n)) if n.as_i64() == Some(1) => true,
            Some(other) => {
                return Err(err(
                    "negate",
                    format!("must be 0 or 1 (or false / true), got {other:?}"),
                ))
            }
        };
        let mode = match y.mode.as_deref().map(str::to_ascii_lowercase).as_deref() {
            None | Some("trinary") => RosMapMode::Trinary,
            Some("scale") => RosMapMode::Scale,
            Some("raw") => RosMapMode::Raw,
            Some(other) => {
                return Err(err(
                    "mode",
                    format!("must be trinary, scale or raw, got {other:?}"),
                ))
            }
        };
        if y.image.trim().is_empty() {
            return Err(err("image", "is empty".to_string()));
        }
        let image_path = {
            let p = Path::new(&y.image);
            if p.is_absolute() {
                p.to_path_buf()
            } else {
                yaml_path.parent().unwrap_or(Path::new("")).join(p)
            }
        };
        let img = image::read_image(&image_path)?;
        let cells = classify(&img, negate, y.occupied_thresh, y.free_thresh, mode);
        let tsd = y.tsd.unwrap_or(TsdSection {
            name: None,
            description: None,
            task: None,
        });
        let task = match tsd.task {
            Some(t) => {
                for (name, p) in [
                    ("tsd.task.box_start", t.box_start),
                    ("tsd.task.goal", t.goal),
                ] {
                    if !p.iter().all(|v| v.is_finite()) {
                        return Err(err(name, "is not finite".to_string()));
                    }
                }
                Some(Task {
                    box_start: Vec2::new(t.box_start[0] as f32, t.box_start[1] as f32),
                    goal: Vec2::new(t.goal[0] as f32, t.goal[1] as f32),
                })
            }
            None => None,
        };
        let stem = yaml_path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "rosmap".to_string());
        let name = tsd.name.filter(|n| !n.trim().is_empty()).unwrap_or(stem);
        let description = tsd.description.unwrap_or_else(|| {
            format!(
                "ROS occupancy grid {}: {} x {} cells of {} m",
                yaml_path.file_name().unwrap_or_default().to_string_lossy(),
                img.width,
                img.height,
                y.resolution
            )
        });
        Ok(OccupancyGrid {
            source: file,
            image: Some(image_path),
            name,
            description,
            width: img.width,
            height: img.height,
            resolution_m: y.resolution,
            origin: [y.origin[0], y.origin[1]],
            yaw_rad: y.origin[2],
            cells,
            task,
        })
    }

    /// A grid from cells in memory, `row * width + col`, row 0 at the bottom; `source` names it
    /// in errors. The origin is the lower-left corner of cell (0, 0).
    pub fn from_cells(
        width: usize,
        height: usize,
        resolution_m: f32,
        origin: Vec2,
        yaw_rad: f32,
        cells: Vec<Cell>,
        source: &str,
    ) -> Result<OccupancyGrid> {
        let err = |field: &str, problem: String| ros_err(source, field, problem);
        if width == 0 || height == 0 || width.checked_mul(height) != Some(cells.len()) {
            return Err(err(
                "cells",
                format!(
                    "{} cells do not make a {width} x {height} grid",
                    cells.len()
                ),
            ));
        }
        if cells.len() > image::MAX_PIXELS {
            return Err(err(
                "cells",
                format!("the grid is too large ({} cells)", cells.len()),
            ));
        }
        if !(resolution_m.is_finite() && resolution_m > 0.0) {
            return Err(err(
                "resolution",
                format!("must be finite and > 0, got {resolution_m}"),
            ));
        }
        if !(origin.is_finite() && yaw_rad.is_finite()) {
            return Err(err("origin", "is not finite".to_string()));
        }
        Ok(OccupancyGrid {
            source: source.to_string(),
            image: None,
            name: "grid".to_string(),
            description: format!("occupancy grid: {width} x {height} cells of {resolution_m} m"),
            width,
            height,
            resolution_m: f64::from(resolution_m),
            origin: [f64::from(origin.x), f64::from(origin.y)],
            yaw_rad: f64::from(yaw_rad),
            cells,
            task: None,
        })
    }

    /// The YAML file (or the `source` given to [`OccupancyGrid::from_cells`]).
    pub fn source(&self) -> &str {
        &self.source
    }

    /// The image file, for a grid loaded from YAML.
    pub fn image_path(&self) -> Option<&Path> {
        self.image.as_deref()
    }

    /// The map's name (`tsd.name`, else the YAML file's stem).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Columns.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Rows.
    pub fn height(&self) -> usize {
        self.height
    }

    /// The side of a cell, m.
    pub fn resolution_m(&self) -> f32 {
        self.resolution_m as f32
    }

    /// The map-frame position of the lower-left corner of cell (0, 0), m.
    pub fn origin(&self) -> Vec2 {
        Vec2::new(self.origin[0] as f32, self.origin[1] as f32)
    }

    /// The grid's rotation about [`OccupancyGrid::origin`], rad.
    pub fn yaw_rad(&self) -> f32 {
        self.yaw_rad as f32
    }

    /// The default task of the YAML's `tsd.task` section, if any.
    pub fn task(&self) -> Option<Task> {
        self.task
    }

    /// All cells, `row * width + col`, row 0 at the bottom.
    pub fn cells(&self) -> &[Cell] {
        &self.cells
    }

    /// The cell at `(col, row)`, row 0 at the bottom; `None` outside the grid.
    pub fn cell(&self, col: usize, row: usize) -> Option<Cell> {
        (col < self.width && row < self.height).then(|| self.cells[row * self.width + col])
    }

    /// How many cells are in state `state`.
    pub fn count(&self, state: Cell) -> usize {
        self.cells.iter().filter(|&&c| c == state).count()
    }

    /// The cell `(col, row)` containing the map-frame point `p`; `None` outside the grid.
    pub fn cell_at(&self, p: Vec2) -> Option<(usize, usize)> {
        let (dx, dy) = (
            f64::from(p.x) - self.origin[0],
            f64::from(p.y) - self.origin[1],
        );
        let (s, c) = self.yaw_rad.sin_cos();
        let (qx, qy) = (c * dx + s * dy, -s * dx + c * dy);
        let (col, row) = (
            (qx / self.resolution_m).floor(),
            (qy / self.resolution_m).floor(),
        );
        let inside =
            col >= 0.0 && row >= 0.0 && col < self.width as f64 && row < self.height as f64;
        inside.then_some((col as usize, row as usize))
    }

    /// The map-frame centre of cell `(col, row)`.
    pub fn cell_center(&self, col: usize, row: usize) -> Vec2 {
        self.lattice_to_world([col as f64 + 0.5, row as f64 + 0.5])
    }

    fn lattice_to_world(&self, q: [f64; 2]) -> Vec2 {
        let (s, c) = self.yaw_rad.sin_cos();
        let (x, y) = (q[0] * self.resolution_m, q[1] * self.resolution_m);
        Vec2::new(
            (self.origin[0] + c * x - s * y) as f32,
            (self.origin[1] + s * x + c * y) as f32,
        )
    }

    fn passable(&self, cfg: &RosImportConfig) -> Vec<bool> {
        self.cells.iter().map(|&c| passable(cfg, c)).collect()
    }

    fn area_to_cells(&self, area_m2: f32) -> usize {
        let cells = f64::from(area_m2) / (self.resolution_m * self.resolution_m);
        cells.ceil().min(usize::MAX as f64) as usize
    }

    fn describe_point(&self, p: Vec2, cfg: &RosImportConfig) -> String {
        match self.cell_at(p) {
            None => format!(
                "({}, {}) is outside the {} x {} grid",
                p.x, p.y, self.width, self.height
            ),
            Some((c, r)) => {
                let state = self.cells[r * self.width + c];
                let what = match state {
                    Cell::Free => "free",
                    Cell::Occupied => "occupied",
                    Cell::Unknown if cfg.unknown_is_free => "unknown (counted as free)",
                    Cell::Unknown => "unknown (counted as obstacle)",
                };
                format!("({}, {}) is in cell ({c}, {r}), which is {what}", p.x, p.y)
            }
        }
    }

    fn region_for(
        &self,
        cfg: &RosImportConfig,
        hint: Option<Vec2>,
        hint_field: &str,
    ) -> Result<FreeRegion> {
        cfg.validate()?;
        let hint_cell = match hint {
            None => None,
            Some(p) => {
                if !p.is_finite() {
                    return Err(ros_err(
                        &self.source,
                        hint_field,
                        format!("({}, {}) is not finite", p.x, p.y),
                    ));
                }
                match self.cell_at(p) {
                    Some((c, r)) => Some(r * self.width + c),
                    None => {
                        return Err(ros_err(
                            &self.source,
                            hint_field,
                            format!("{}: not in the free space", self.describe_point(p, cfg)),
                        ))
                    }
                }
            }
        };
        let min_free = self.area_to_cells(cfg.min_free_area_m2);
        let min_obstacle = self.area_to_cells(cfg.min_obstacle_area_m2);
        let passable = self.passable(cfg);
        let res2 = self.resolution_m * self.resolution_m;
        let mask = region::build_region(
            &passable,
            self.width,
            self.height,
            hint_cell,
            min_free,
            min_obstacle,
        )
        .map_err(|e| match e {
            region::RegionError::HintBlocked => {
                let p = hint.unwrap_or(Vec2::ZERO);
                ros_err(
                    &self.source,
                    hint_field,
                    format!("{}: not in the free space", self.describe_point(p, cfg)),
                )
            }
            region::RegionError::NoFreeCells => ros_err(
                &self.source,
                "image",
                if cfg.unknown_is_free {
                    "no cell is free or unknown"
                } else {
                    "no cell is free (unknown counts as obstacle)"
                },
            ),
            region::RegionError::TooSmall { cells } => ros_err(
                &self.source,
                if hint.is_some() { hint_field } else { "image" },
                format!(
                    "the free region is {:.3} m² ({cells} cells), smaller than min_free_area_m2 = {}",
                    cells as f64 * res2,
                    cfg.min_free_area_m2
                ),
            ),
        })?;
        let erased = mask
            .specks
            .iter()
            .map(|&(cells, [c, r])| ErasedSpeck {
                cells,
                area_m2: cells as f64 * res2,
                at: self.lattice_to_world([c + 0.5, r + 0.5]),
            })
            .collect();
        Ok(FreeRegion {
            width: self.width,
            height: self.height,
            resolution_m: self.resolution_m,
            mask,
            erased,
        })
    }

    /// The cleaned free region (steps 1 and 2 of the module doc): the component containing
    /// `hint`, else the largest. A hint outside the free space is an error naming `start`.
    pub fn free_region(&self, cfg: &RosImportConfig, hint: Option<Vec2>) -> Result<FreeRegion> {
        self.region_for(cfg, hint, "start")
    }

    /// Convert to a [`Map`] (the module doc's steps 1 to 4). The region is the one containing
    /// `task_hint`, else the one containing the `tsd.task` start, else the largest. The map's
    /// task is `tsd.task` when the YAML has one (checked like [`check_task`]).
    pub fn to_map(&self, cfg: &RosImportConfig, task_hint: Option<Vec2>) -> Result<Map> {
        let region = match (task_hint, self.task) {
            (Some(h), _) => self.region_for(cfg, Some(h), "start")?,
            (None, Some(t)) => self.region_for(cfg, Some(t.box_start), "tsd.task.box_start")?,
            (None, None) => self.region_for(cfg, None, "start")?,
        };
        if let Some(t) = self.task {
            if task_hint.is_some() {
                // The hint chose the region: the file's start must be in it as well.
                self.point_in_region(cfg, &region, t.box_start, "tsd.task.box_start", None)?;
            }
            self.point_in_region(cfg, &region, t.goal, "tsd.task.goal", Some(t.box_start))?;
        }
        self.region_to_map(&region, cfg)
    }

    /// Convert an already computed region to a [`Map`] (steps 3 and 4 of the module doc).
    pub fn region_to_map(&self, region: &FreeRegion, cfg: &RosImportConfig) -> Result<Map> {
        cfg.validate()?;
        if region.width != self.width || region.height != self.height {
            return Err(ros_err(
                &self.source,
                "region",
                format!(
                    "a {} x {} region does not fit this {} x {} grid",
                    region.width, region.height, self.width, self.height
                ),
            ));
        }
        let traced = contour::trace_rings(&region.mask.inside, self.width, self.height);
        let (outer, holes): (Vec<_>, Vec<_>) = traced
            .into_iter()
            .partition(|r| crate::geometry::twice_signed_area(&contour::corner_ring(r)) > 0.0);
        if outer.len() != 1 {
            return Err(ros_err(
                &self.source,
                "image",
                format!(
                    "the free region has {} outer contours instead of 1",
                    outer.len()
                ),
            ));
        }
        let corners: Vec<Vec<[i64; 2]>> = outer.into_iter().chain(holes).collect();
        let tol_cells = match cfg.simplify_tolerance_m {
            Some(t) => f64::from(t) / self.resolution_m,
            None => 1.0,
        };
        let mids: Vec<Vec<contour::P>> =
            corners.iter().map(|c| contour::midpoint_ring(c)).collect();
        // Levels 0..=2: tolerance / 2^level; 3: the midpoint ring; 4: the cell-corner ring.
        const LAST: usize = 4;
        let ring_at = |k: usize, level: usize| -> Vec<contour::P> {
            match level {
                0..=2 => contour::simplify_ring(&mids[k], tol_cells / f64::from(1u32 << level)),
                3 => mids[k].clone(),
                _ => contour::corner_ring(&corners[k]),
            }
        };
        let mut levels = vec![0usize; corners.len()];
        let mut rings: Vec<Vec<contour::P>> = (0..corners.len()).map(|k| ring_at(k, 0)).collect();
        loop {
            let broken = contour::broken_rings(&rings);
            if broken.is_empty() {
                break;
            }
            // A ring at the last level is valid by construction: what it touches is lowered.
            let mut lowered = false;
            for &k in &broken {
                if levels[k] < LAST {
                    levels[k] += 1;
                    rings[k] = ring_at(k, levels[k]);
                    lowered = true;
                }
            }
            if !lowered {
                return Err(ros_err(
                    &self.source,
                    "image",
                    format!("contour {} cannot be made a valid polygon", broken[0]),
                ));
            }
        }
        let to_poly = |ring: &[contour::P]| {
            Polygon::new(ring.iter().map(|&q| self.lattice_to_world(q)).collect())
        };
        let boundary = to_poly(&rings[0]);
        let obstacles: Vec<Polygon> = rings[1..].iter().map(|r| to_poly(r)).collect();
        let map = Map {
            name: self.name.clone(),
            description: self.description.clone(),
            boundary,
            obstacle_names: vec![String::new(); obstacles.len()],
            obstacles,
            task: self.task,
            origin: self.source.clone(),
        };
        map.validate()?;
        Ok(map)
    }

    /// Check that `p` is in `region`; `start` (for the message) is the point that chose it.
    fn point_in_region(
        &self,
        cfg: &RosImportConfig,
        region: &FreeRegion,
        p: Vec2,
        field: &str,
        start: Option<Vec2>,
    ) -> Result<()> {
        if !p.is_finite() {
            return Err(ros_err(
                &self.source,
                field,
                format!("({}, {}) is not finite", p.x, p.y),
            ));
        }
        let other = match start {
            Some(s) => format!("than the start ({}, {})", s.x, s.y),
            None => "than the one chosen".to_string(),
        };
        match self.cell_at(p) {
            Some((c, r)) if region.contains(c, r) => Ok(()),
            Some((c, r)) if passable(cfg, self.cells[r * self.width + c]) => Err(ros_err(
                &self.source,
                field,
                format!("({}, {}) is in a different free region {other}", p.x, p.y),
            )),
            _ => Err(ros_err(
                &self.source,
                field,
                format!("{}: not in the free space", self.describe_point(p, cfg)),
            )),
        }
    }

    /// Whether `start` and `goal` both lie in one cleaned free region (the one [`to_map`]
    /// keeps for that start). Errors name the file and `start` or `goal`.
    ///
    /// [`to_map`]: OccupancyGrid::to_map
    pub fn check_task(&self, cfg: &RosImportConfig, start: Vec2, goal: Vec2) -> Result<()> {
        let region = self.region_for(cfg, Some(start), "start")?;
        self.point_in_region(cfg, &region, goal, "goal", Some(start))
    }
}

/// Whether a cell in state `c` is free space under `cfg`.
fn passable(cfg: &RosImportConfig, c: Cell) -> bool {
    c == Cell::Free || (cfg.unknown_is_free && c == Cell::Unknown)
}

/// Map the gray values of an image to cells (row 0 at the bottom), as map_server does.
fn classify(
    img: &image::GrayImage,
    negate: bool,
    occupied_thresh: f64,
    free_thresh: f64,
    mode: RosMapMode,
) -> Vec<Cell> {
    let maxval = f64::from(img.maxval);
    let threshold = |p: f64| {
        if p > occupied_thresh {
            Cell::Occupied
        } else if p < free_thresh {
            Cell::Free
        } else {
            Cell::Unknown
        }
    };
    let table: Vec<Cell> = (0..=img.maxval)
        .map(|v| {
            let v = f64::from(v);
            match mode {
                RosMapMode::Raw if v > 100.0 => Cell::Unknown,
                RosMapMode::Raw => threshold(v / 100.0),
                _ if negate => threshold(v / maxval),
                _ => threshold((maxval - v) / maxval),
            }
        })
        .collect();
    let (w, h) = (img.width, img.height);
    let mut cells = vec![Cell::Unknown; w * h];
    for (image_row, src) in img.samples.chunks_exact(w).enumerate() {
        let row = h - 1 - image_row;
        let dst = &mut cells[row * w..(row + 1) * w];
        for (col, (d, &v)) in dst.iter_mut().zip(src).enumerate() {
            *d = table[usize::from(v)];
            if mode == RosMapMode::Scale {
                if let Some(alpha) = &img.alpha {
                    if alpha[image_row * w + col] < 255 {
                        *d = Cell::Unknown;
                    }
                }
            }
        }
    }
    cells
}

/// The cleaned free region of a grid: which cells are in it, and what the cleaning changed.
#[derive(Clone, Debug)]
pub struct FreeRegion {
    width: usize,
    height: usize,
    resolution_m: f64,
    mask: region::RegionMask,
    erased: Vec<ErasedSpeck>,
}

/// An obstacle speck erased by [`RosImportConfig::min_obstacle_area_m2`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ErasedSpeck {
    /// Its cells.
    pub cells: usize,
    /// Its area, cells × resolution², m².
    pub area_m2: f64,
    /// The mean of its cells' centres, map frame, m.
    pub at: Vec2,
}

impl FreeRegion {
    /// Whether cell `(col, row)` (row 0 at the bottom) is in the region.
    pub fn contains(&self, col: usize, row: usize) -> bool {
        col < self.width && row < self.height && self.mask.inside[row * self.width + col]
    }

    /// Cells in the region.
    pub fn cell_count(&self) -> usize {
        self.mask.cells
    }

    /// The region's area, cells × resolution², m².
    pub fn area_m2(&self) -> f64 {
        self.mask.cells as f64 * self.resolution_m * self.resolution_m
    }

    /// Obstacle specks filled as free (holes below `min_obstacle_area_m2`).
    pub fn filled_specks(&self) -> usize {
        self.mask.filled_specks
    }

    /// Every speck erased (filled as free) by `min_obstacle_area_m2`, in raster order: none at
    /// the default.
    pub fn erased_specks(&self) -> &[ErasedSpeck] {
        &self.erased
    }

    /// A one-paragraph report of the erased specks for humans: their count, total area and
    /// positions (the first `max_listed`), or `None` when none was erased.
    pub fn erased_report(&self, max_listed: usize) -> Option<String> {
        if self.erased.is_empty() {
            return None;
        }
        let area: f64 = self.erased.iter().map(|s| s.area_m2).sum();
        let mut out = format!(
            "erased {} obstacle speck(s) below min_obstacle_area_m2, {:.4} m² in all:",
            self.erased.len(),
            area
        );
        for s in self.erased.iter().take(max_listed) {
            out.push_str(&format!(
                " ({:.2}, {:.2}) {:.4} m²;",
                s.at.x, s.at.y, s.area_m2
            ));
        }
        if self.erased.len() > max_listed {
            out.push_str(&format!(" and {} more", self.erased.len() - max_listed));
        } else {
            out.pop();
        }
        Some(out)
    }

    /// Cells taken out of the region to remove diagonal pinches (or cut off by that).
    pub fn removed_cells(&self) -> usize {
        self.mask.removed_cells
    }
}

/// Load a map_server YAML file and convert it to a [`Map`] (see the module doc). `task_hint`
/// picks the free region (the one containing it); without it the YAML's `tsd.task` start does,
/// else the largest region is taken.
pub fn load_ros_map(
    yaml_path: &Path,
    cfg: &RosImportConfig,
    task_hint: Option<Vec2>,
) -> Result<Map> {
    OccupancyGrid::load(yaml_path)?.to_map(cfg, task_hint)
}

/// Whether `start` and `goal` lie in the same cleaned free region of `grid`; errors name the
/// grid's file and the point at fault (`start` or `goal`).
pub fn check_task(
    grid: &OccupancyGrid,
    cfg: &RosImportConfig,
    start: Vec2,
    goal: Vec2,
) -> Result<()> {
    grid.check_task(cfg, start, goal)
}

/// Whether a path names a map_server YAML file (by its extension, `.yaml` or `.yml`).
pub fn is_ros_yaml(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("yaml") || e.eq_ignore_ascii_case("yml"))
}
