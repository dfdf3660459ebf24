//! One recorded trial as an MCAP file (`tsd eval --mcap`, `tsd.evaluate(mcap=...)`), for
//! Foxglove or any MCAP reader. Built with the feature `mcap` (tsd-cli and tsd-py enable it).
//!
//! The file has JSON messages (`json` encoding) under Foxglove's well-known schema names, each
//! with a JSON schema (`jsonschema` encoding) of the fields written, all in the frame `map`
//! (the map's metres); the log and publish time of entry `i` of the [`Recording`] is
//! `i` control periods (sim time from 0; the period rounded to the microsecond):
//!
//! | topic | schema | messages |
//! |---|---|---|
//! | `/map` | `foxglove.SceneUpdate` | 1: the walls and obstacles as a line list |
//! | `/plan` | `foxglove.PosesInFrame` | one per plan (the first, then each re-plan): its sub-goals |
//! | `/subgoals` | `foxglove.SceneUpdate` | one per plan: a sphere per sub-goal |
//! | `/scan` | `foxglove.LaserScan` | one per entry: the lidar beams, from the robot's pose |
//! | `/robot` | `foxglove.PoseInFrame` | one per entry |
//! | `/box` | `foxglove.PoseInFrame` | one per entry |
//! | `/tf` | `foxglove.FrameTransform` | one per entry: `map` → `base_link` |
//! | `/bodies` | `foxglove.SceneUpdate` | one per entry: the robot, the box, the current sub-goal |
//!
//! A recording of `n` steps has `n + 1` entries (the start and the state after each step).

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use serde_json::{json, Value};
use tsd_decomp::{Footprint, Shape, Vec2};

use crate::render::Pose;
use crate::replay::{replay_plan_trial, Recording};
use crate::{EnvConfig, EvalConfig, Policy, TrialResult};

/// The frame every message is in.
pub const FRAME: &str = "map";

/// The robot's frame in `/tf`.
pub const ROBOT_FRAME: &str = "base_link";

/// Why an MCAP file could not be written.
#[derive(Debug, thiserror::Error)]
pub enum McapWriteError {
    /// The file could not be created or written.
    #[error("{}: cannot write the MCAP file: {message}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// What failed.
        message: String,
    },
    /// The control period is not a positive finite number.
    #[error("control period {0} s: must be a positive finite number")]
    BadPeriod(f32),
    /// The trial could not be replayed.
    #[error("replaying trial 0 for the MCAP file: {0}")]
    Replay(#[from] crate::SimError),
}

/// What was written: per topic, its schema and message count.
#[derive(Clone, Debug, PartialEq)]
pub struct McapSummary {
    /// `(topic, schema name, messages)`, in the order of the table above.
    pub topics: Vec<(String, String, u64)>,
    /// Entries of the recording (steps + 1).
    pub entries: usize,
    /// The last log time, s of sim time.
    pub duration_s: f64,
    /// The file's size, bytes.
    pub bytes: u64,
}

impl McapSummary {
    /// All the messages written.
    pub fn messages(&self) -> u64 {
        self.topics.iter().map(|t| t.2).sum()
    }
}

/// A trial written as MCAP: what was written and how the replay compared with the evaluation.
#[derive(Clone, Debug)]
pub struct McapRecord {
    /// The file.
    pub path: PathBuf,
    /// What was written.
    pub summary: McapSummary,
    /// The trial's seed.
    pub seed: u64,
    /// Its steps.
    pub steps: u64,
    /// Whether it succeeded.
    pub success: bool,
    /// Whether the replay ended as the evaluated trial did ([`crate::replay::TrialReplay::matches`]).
    pub matches: bool,
}

impl McapRecord {
    /// The `mcap` entry of a report (`tsd eval --json`, `tsd.evaluate(mcap=...)`).
    pub fn json(&self) -> Value {
        let s = &self.summary;
        let topics: serde_json::Map<String, Value> = s
            .topics
            .iter()
            .map(|(t, schema, n)| (t.clone(), json!({"schema": schema, "messages": n})))
            .collect();
        json!({
            "path": self.path.display().to_string(), "trial": 0, "seed": self.seed,
            "steps": self.steps, "success": self.success, "messages": s.messages(),
            "topics": topics, "entries": s.entries, "bytes": s.bytes, "duration_s": s.duration_s,
            "replay_matches_evaluation": self.matches,
        })
    }
}

pub use crate::replay::PlannedMap;

/// Replay trial 0 of the map evaluation [`crate::evaluate_plan`] runs with these arguments
/// (`evaluated`: its result there) with `policy`, and write it to `path` as MCAP.
pub fn record_first_trial(
    path: &Path,
    task: &PlannedMap<'_>,
    env_cfg: &EnvConfig,
    policy: &mut dyn Policy,
    cfg: &EvalConfig,
    evaluated: &TrialResult,
) -> Result<McapRecord, McapWriteError> {
    let (m, p) = (task.map, task.plan);
    let r = replay_plan_trial(m, p, task.decomp, task.dmax, env_cfg, policy, cfg, 0)?;
    let summary = write_mcap(path, &r.recording, env_cfg.control_period_s)?;
    Ok(McapRecord {
        path: path.to_path_buf(),
        summary,
        seed: r.seed,
        steps: r.outcome.steps,
        success: r.outcome.success,
        matches: r.matches(evaluated),
    })
}

/// The topics, their schema names and their schemas.
fn channels() -> [(&'static str, &'static str, Value); 8] {
    [
        ("/map", "foxglove.SceneUpdate", schema::scene_update()),
        ("/plan", "foxglove.PosesInFrame", schema::poses_in_frame()),
        ("/subgoals", "foxglove.SceneUpdate", schema::scene_update()),
        ("/scan", "foxglove.LaserScan", schema::laser_scan()),
        ("/robot", "foxglove.PoseInFrame", schema::pose_in_frame()),
        ("/box", "foxglove.PoseInFrame", schema::pose_in_frame()),
        ("/tf", "foxglove.FrameTransform", schema::frame_transform()),
        ("/bodies", "foxglove.SceneUpdate", schema::scene_update()),
    ]
}

/// Write `rec` (a trial stepped every `control_period_s`) to `path` as MCAP.
pub fn write_mcap(
    path: &Path,
    rec: &Recording,
    control_period_s: f32,
) -> Result<McapSummary, McapWriteError> {
    if !(control_period_s.is_finite() && control_period_s > 0.0) {
        return Err(McapWriteError::BadPeriod(control_period_s));
    }
    let fail = |e: &dyn std::fmt::Display| McapWriteError::Write {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let file = File::create(path).map_err(|e| fail(&e))?;
    let mut out = Out::new(BufWriter::new(file)).map_err(|e| fail(&e))?;
    write_all(&mut out, rec, period_ns(control_period_s)).map_err(|e| fail(&e))?;
    let counts = out.counts.clone();
    out.writer.finish().map_err(|e| fail(&e))?;
    drop(out);
    let bytes = std::fs::metadata(path).map_err(|e| fail(&e))?.len();
    let last = rec.steps.len().saturating_sub(1) as u64 * period_ns(control_period_s);
    Ok(McapSummary {
        topics: channels()
            .iter()
            .zip(counts)
            .map(|((t, s, _), n)| (t.to_string(), s.to_string(), n))
            .collect(),
        entries: rec.steps.len(),
        duration_s: last as f64 * 1e-9,
        bytes,
    })
}

/// A control period in nanoseconds, rounded to the microsecond (an `f32` 0.2 s is
/// 0.200000003 s: its log times would drift off the 0.2 s grid).
fn period_ns(period_s: f32) -> u64 {
    (f64::from(period_s) * 1e6).round() as u64 * 1000
}

/// The writer, its channel ids (in [`channels`]' order) and the messages written on each.
struct Out {
    writer: mcap::Writer<BufWriter<File>>,
    ids: Vec<u16>,
    counts: Vec<u64>,
}

impl Out {
    fn new(w: BufWriter<File>) -> mcap::McapResult<Out> {
        let opts = mcap::WriteOptions::new()
            .compression(None)
            .profile("")
            .library(concat!("tsd ", env!("CARGO_PKG_VERSION")));
        let mut writer = opts.create(w)?;
        let mut ids = Vec::new();
        for (topic, name, schema) in channels() {
            let sid = writer.add_schema(name, "jsonschema", schema.to_string().as_bytes())?;
            ids.push(writer.add_channel(sid, topic, "json", &BTreeMap::new())?);
        }
        let n = ids.len();
        Ok(Out {
            writer,
            ids,
            counts: vec![0; n],
        })
    }

    /// Write `msg` on channel `k` (of [`channels`]) at `t_ns`.
    fn put(&mut self, k: usize, t_ns: u64, msg: &Value) -> mcap::McapResult<()> {
        let header = mcap::records::MessageHeader {
            channel_id: self.ids[k],
            sequence: self.counts[k] as u32,
            log_time: t_ns,
            publish_time: t_ns,
        };
        self.writer
            .write_to_known_channel(&header, msg.to_string().as_bytes())?;
        self.counts[k] += 1;
        Ok(())
    }
}

/// Every message of `rec`, in log-time order.
fn write_all(out: &mut Out, rec: &Recording, dt_ns: u64) -> mcap::McapResult<()> {
    out.put(0, 0, &msg::map_scene(rec, 0))?;
    let mut plan_written = None;
    for (i, s) in rec.steps.iter().enumerate() {
        let t = i as u64 * dt_ns;
        if plan_written != Some(s.plan_index) {
            if let Some(goals) = rec.plans.get(s.plan_index) {
                out.put(1, t, &msg::plan(goals, t))?;
                out.put(2, t, &msg::subgoal_scene(goals, rec, t))?;
            }
            plan_written = Some(s.plan_index);
        }
        out.put(3, t, &msg::laser_scan(s.robot, rec.lidar_at(i), t))?;
        out.put(4, t, &msg::pose_in_frame(s.robot, t))?;
        out.put(5, t, &msg::pose_in_frame(s.box_pose, t))?;
        out.put(6, t, &msg::frame_transform(s.robot, t))?;
        out.put(7, t, &msg::bodies(rec, i, t))?;
    }
    Ok(())
}

/// The messages, as Foxglove's schemas lay them out.
mod msg {
    use super::*;

    pub(super) fn time(t_ns: u64) -> Value {
        json!({"sec": t_ns / 1_000_000_000, "nsec": t_ns % 1_000_000_000})
    }

    fn pose(p: Vec2, yaw: f32, z: f64) -> Value {
        let h = f64::from(yaw) / 2.0;
        json!({
            "position": {"x": p.x, "y": p.y, "z": z},
            "orientation": {"x": 0.0, "y": 0.0, "z": h.sin(), "w": h.cos()},
        })
    }

    fn color(r: f64, g: f64, b: f64, a: f64) -> Value {
        json!({"r": r, "g": g, "b": b, "a": a})
    }

    /// A scene entity with every primitive list (the empty ones too).
    fn entity(id: &str, t_ns: u64, prims: &[(&str, Vec<Value>)]) -> Value {
        let mut e = json!({
            "timestamp": time(t_ns), "frame_id": FRAME, "id": id,
            "lifetime": {"sec": 0, "nsec": 0}, "frame_locked": false, "metadata": [],
        });
        for k in schema::PRIMITIVES {
            let list = prims.iter().find(|p| p.0 == k).map(|p| p.1.clone());
            e[k] = Value::Array(list.unwrap_or_default());
        }
        e
    }

    fn scene(entities: Vec<Value>) -> Value {
        json!({"deletions": [], "entities": entities})
    }

    /// The walls and obstacles as one line list, 0.02 m thick.
    pub(super) fn map_scene(rec: &Recording, t_ns: u64) -> Value {
        let points: Vec<Value> = rec
            .map
            .wall_segments()
            .iter()
            .flat_map(|(a, b)| [*a, *b])
            .map(|p| json!({"x": p.x, "y": p.y, "z": 0.0}))
            .collect();
        let line = json!({
            "type": 2, "pose": pose(Vec2::ZERO, 0.0, 0.0), "thickness": 0.02,
            "scale_invariant": false, "points": points, "color": color(0.1, 0.1, 0.1, 1.0),
            "colors": [], "indices": [],
        });
        scene(vec![entity("walls", t_ns, &[("lines", vec![line])])])
    }

    pub(super) fn plan(goals: &[Vec2], t_ns: u64) -> Value {
        let poses: Vec<Value> = goals.iter().map(|g| pose(*g, 0.0, 0.0)).collect();
        json!({"timestamp": time(t_ns), "frame_id": FRAME, "poses": poses})
    }

    fn sphere(p: Vec2, d: f64, c: Value) -> Value {
        json!({"pose": pose(p, 0.0, 0.0), "size": {"x": d, "y": d, "z": d}, "color": c})
    }

    pub(super) fn subgoal_scene(goals: &[Vec2], rec: &Recording, t_ns: u64) -> Value {
        let d = 2.0 * f64::from(rec.bodies.goal_tolerance_m);
        let s = goals
            .iter()
            .map(|g| sphere(*g, d, color(1.0, 0.5, 0.0, 0.4)))
            .collect();
        scene(vec![entity("subgoals", t_ns, &[("spheres", s)])])
    }

    /// The beams of an entry from its lidar hits (beam `i` at `2π i / n` from the heading).
    pub(super) fn laser_scan(robot: Pose, hits: &[Vec2], t_ns: u64) -> Value {
        let n = hits.len().max(1) as f64;
        let ranges: Vec<f32> = hits
            .iter()
            .map(|h| (*h - robot.position).length())
            .collect();
        json!({
            "timestamp": time(t_ns), "frame_id": FRAME,
            "pose": pose(robot.position, robot.yaw_rad, 0.0),
            "start_angle": 0.0, "end_angle": std::f64::consts::TAU * (n - 1.0) / n,
            "ranges": ranges, "intensities": [],
        })
    }

    pub(super) fn pose_in_frame(p: Pose, t_ns: u64) -> Value {
        json!({"timestamp": time(t_ns), "frame_id": FRAME, "pose": pose(p.position, p.yaw_rad, 0.0)})
    }

    pub(super) fn frame_transform(p: Pose, t_ns: u64) -> Value {
        let q = pose(p.position, p.yaw_rad, 0.0);
        json!({
            "timestamp": time(t_ns), "parent_frame_id": FRAME, "child_frame_id": ROBOT_FRAME,
            "translation": q["position"], "rotation": q["orientation"],
        })
    }

    /// A body 0.2 m tall: a cube for a rectangle's footprint, a flat ellipsoid for a disc's
    /// (spheres and cubes are in every version of Foxglove's SceneEntity; cylinders became
    /// cones in later ones).
    fn body(p: Pose, half: (f32, f32), round: bool, c: Value) -> (&'static str, Value) {
        let (x, y) = (2.0 * f64::from(half.0), 2.0 * f64::from(half.1));
        let v = json!({"pose": pose(p.position, p.yaw_rad, 0.1), "size": {"x": x, "y": y, "z": 0.2}, "color": c});
        (if round { "spheres" } else { "cubes" }, v)
    }

    pub(super) fn bodies(rec: &Recording, i: usize, t_ns: u64) -> Value {
        let s = &rec.steps[i];
        let robot = match rec.bodies.robot {
            Footprint::Disc { radius_m } => ((radius_m, radius_m), true),
            f => (f.half_extents(), false),
        };
        let object = (
            rec.bodies.object.half_extents(),
            matches!(rec.bodies.object, Shape::Cylinder { .. }),
        );
        let r = body(s.robot, robot.0, robot.1, color(0.2, 0.4, 0.9, 1.0));
        let b = body(s.box_pose, object.0, object.1, color(0.6, 0.4, 0.2, 1.0));
        let d = 2.0 * f64::from(rec.bodies.goal_tolerance_m);
        let g = (
            "spheres",
            vec![sphere(s.goal, d, color(0.9, 0.1, 0.1, 0.6))],
        );
        scene(vec![
            entity("robot", t_ns, &[(r.0, vec![r.1])]),
            entity("box", t_ns, &[(b.0, vec![b.1])]),
            entity("subgoal", t_ns, &[g]),
        ])
    }
}

/// JSON schemas of the fields written, under Foxglove's schema names (written here for the
/// fields this module fills; the names are what Foxglove recognises).
mod schema {
    use serde_json::{json, Value};

    /// The primitive lists of a `foxglove.SceneEntity` (`cylinders` of older versions,
    /// `cones` of newer ones: both written, empty).
    pub(super) const PRIMITIVES: [&str; 9] = [
        "arrows",
        "cubes",
        "spheres",
        "cylinders",
        "cones",
        "lines",
        "triangles",
        "texts",
        "models",
    ];

    fn num() -> Value {
        json!({"type": "number"})
    }

    fn obj(title: &str, props: Value) -> Value {
        json!({"title": title, "type": "object", "properties": props})
    }

    fn array(items: Value) -> Value {
        json!({"type": "array", "items": items})
    }

    fn time() -> Value {
        obj(
            "time",
            json!({"sec": {"type": "integer", "minimum": 0}, "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}}),
        )
    }

    fn xyz(title: &str) -> Value {
        obj(title, json!({"x": num(), "y": num(), "z": num()}))
    }

    fn quat() -> Value {
        obj(
            "foxglove.Quaternion",
            json!({"x": num(), "y": num(), "z": num(), "w": num()}),
        )
    }

    fn pose() -> Value {
        obj(
            "foxglove.Pose",
            json!({"position": xyz("foxglove.Vector3"), "orientation": quat()}),
        )
    }

    fn color() -> Value {
        obj(
            "foxglove.Color",
            json!({"r": num(), "g": num(), "b": num(), "a": num()}),
        )
    }

    fn stamped(title: &str, mut props: Value) -> Value {
        props["timestamp"] = time();
        props["frame_id"] = json!({"type": "string"});
        let mut v = obj(title, props);
        v["$schema"] = json!("https://json-schema.org/draft/2020-12/schema");
        v
    }

    pub(super) fn pose_in_frame() -> Value {
        stamped("foxglove.PoseInFrame", json!({"pose": pose()}))
    }

    pub(super) fn poses_in_frame() -> Value {
        stamped("foxglove.PosesInFrame", json!({"poses": array(pose())}))
    }

    pub(super) fn laser_scan() -> Value {
        stamped(
            "foxglove.LaserScan",
            json!({"pose": pose(), "start_angle": num(), "end_angle": num(),
                   "ranges": array(num()), "intensities": array(num())}),
        )
    }

    pub(super) fn frame_transform() -> Value {
        let mut v = obj(
            "foxglove.FrameTransform",
            json!({"timestamp": time(), "parent_frame_id": {"type": "string"},
                   "child_frame_id": {"type": "string"}, "translation": xyz("foxglove.Vector3"),
                   "rotation": quat()}),
        );
        v["$schema"] = json!("https://json-schema.org/draft/2020-12/schema");
        v
    }

    fn primitives() -> Value {
        let sized = |t: &str| {
            obj(
                t,
                json!({"pose": pose(), "size": xyz("foxglove.Vector3"), "color": color()}),
            )
        };
        let line = obj(
            "foxglove.LinePrimitive",
            json!({"type": {"type": "integer", "enum": [0, 1, 2]}, "pose": pose(),
                   "thickness": num(), "scale_invariant": {"type": "boolean"},
                   "points": array(xyz("foxglove.Point3")), "color": color(),
                   "colors": array(color()), "indices": array(json!({"type": "integer"}))}),
        );
        let mut p = json!({
            "cubes": array(sized("foxglove.CubePrimitive")),
            "spheres": array(sized("foxglove.SpherePrimitive")),
            "lines": array(line),
        });
        for k in [
            "arrows",
            "cylinders",
            "cones",
            "triangles",
            "texts",
            "models",
        ] {
            p[k] = array(json!({"type": "object"}));
        }
        p
    }

    pub(super) fn scene_update() -> Value {
        let mut props = primitives();
        props["id"] = json!({"type": "string"});
        props["lifetime"] = time();
        props["frame_locked"] = json!({"type": "boolean"});
        props["metadata"] = array(obj(
            "foxglove.KeyValuePair",
            json!({"key": {"type": "string"}, "value": {"type": "string"}}),
        ));
        let entity = stamped("foxglove.SceneEntity", props);
        let mut v = obj(
            "foxglove.SceneUpdate",
            json!({"deletions": array(json!({"type": "object"})), "entities": array(entity)}),
        );
        v["$schema"] = json!("https://json-schema.org/draft/2020-12/schema");
        v
    }
}
