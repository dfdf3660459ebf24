//! `tsd.decompose()` and `tsd.Plan`: task space decomposition seen from Python, the plan's
//! points as numpy arrays.

use numpy::ndarray::Array3;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3};
use pyo3::prelude::*;
use pyo3::types::PyTuple;
use tsd_decomp::{DecompConfig, Plan};

use crate::errors::{config_err, decomp_err, PlanError};
use crate::map::{finite_point, pairs_array, MapArg};
// Where env.rs and policy.rs take it from; it lives beside `Map.square`, its first user.
pub use crate::map::sle_side_arg;

/// The widest indent `Plan.to_json` takes (each level repeats it on every line: a huge one
/// would allocate gigabytes).
const MAX_JSON_INDENT: usize = 16;

/// The result of task space decomposition: the midpoint chain, the sub-task spaces (squares and
/// their free-space polygons) and the sub-goals, the last of which is the goal.
#[pyclass(name = "Plan", module = "tsd._tsd", frozen, eq)]
#[derive(Clone, PartialEq)]
pub struct PyPlan {
    /// The Rust plan.
    pub inner: Plan,
}

#[pymethods]
impl PyPlan {
    /// A plan from the JSON text of `Plan.to_json()`.
    #[staticmethod]
    fn from_json(text: &str) -> PyResult<PyPlan> {
        let inner: Plan = serde_json::from_str(text)
            .map_err(|e| PlanError::new_err(format!("invalid plan json: {e}")))?;
        inner
            .validate()
            .map_err(|e| PlanError::new_err(format!("invalid plan json: {e}")))?;
        Ok(PyPlan { inner })
    }

    /// The plan as JSON text (the same as `tsd decompose --json`).
    #[pyo3(signature = (indent = None))]
    fn to_json(&self, indent: Option<usize>) -> PyResult<String> {
        if let Some(n) = indent.filter(|n| *n > MAX_JSON_INDENT) {
            return Err(config_err(
                "indent",
                n,
                &format!("at most {MAX_JSON_INDENT} spaces"),
            ));
        }
        let text = match indent {
            None => serde_json::to_string(&self.inner),
            Some(n) => {
                let pad = " ".repeat(n);
                let fmt = serde_json::ser::PrettyFormatter::with_indent(pad.as_bytes());
                let mut out = Vec::new();
                let mut ser = serde_json::Serializer::with_formatter(&mut out, fmt);
                serde::Serialize::serialize(&self.inner, &mut ser)
                    .map(|()| String::from_utf8_lossy(&out).into_owned())
            }
        };
        text.map_err(|e| PlanError::new_err(format!("cannot serialise the plan: {e}")))
    }

    /// Name of the map.
    #[getter]
    fn map(&self) -> &str {
        &self.inner.map
    }

    /// The SLE side L, m.
    #[getter]
    fn sle_size(&self) -> f32 {
        self.inner.sle_size_m
    }

    /// The largest distance between consecutive sub-goals, m.
    #[getter]
    fn max_subgoal_distance(&self) -> f32 {
        self.inner.max_subgoal_distance_m
    }

    /// The clearance the box's centre keeps from walls, m.
    #[getter]
    fn clearance(&self) -> f32 {
        self.inner.clearance_m
    }

    /// The box's start, `(2,)` float32.
    #[getter]
    fn start<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f32>> {
        PyArray1::from_slice(py, &self.inner.start)
    }

    /// The goal, `(2,)` float32.
    #[getter]
    fn goal<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f32>> {
        PyArray1::from_slice(py, &self.inner.goal)
    }

    /// The midpoint chain from the start to the goal, `(n, 2)` float32.
    #[getter]
    fn midpoints<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f32>> {
        pairs_array(py, &self.inner.midpoints)
    }

    /// Clearance at each midpoint, `(n,)` float32, m.
    #[getter]
    fn midpoint_clearance<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f32>> {
        PyArray1::from_slice(py, &self.inner.midpoint_clearance_m)
    }

    /// The sub-goals in order, `(k, 2)` float32; the last is the goal.
    #[getter]
    fn subgoals<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f32>> {
        pairs_array(py, &self.inner.subgoals)
    }

    /// The sub-task spaces' squares, `(m, 4, 2)` float32, corners counter-clockwise.
    #[getter]
    fn squares<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray3<f32>>> {
        let spaces = &self.inner.subtask_spaces;
        let flat: Vec<f32> = spaces
            .iter()
            .flat_map(|s| s.square.iter().flat_map(|p| *p))
            .collect();
        let arr = Array3::from_shape_vec((spaces.len(), 4, 2), flat)
            .map_err(|_| PlanError::new_err("a sub-task space's square does not have 4 corners"))?;
        Ok(arr.into_pyarray(py))
    }

    /// Centres of the sub-task spaces' squares, `(m, 2)` float32.
    #[getter]
    fn square_centers<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f32>> {
        let c: Vec<[f32; 2]> = self.inner.subtask_spaces.iter().map(|s| s.center).collect();
        pairs_array(py, &c)
    }

    /// Each sub-task space as the square intersected with the free space: a list (one entry
    /// per sub-task space) of `(n, 2)` float32 rings.
    #[getter]
    fn subtask_polygons<'py>(&self, py: Python<'py>) -> Vec<Vec<Bound<'py, PyArray2<f32>>>> {
        self.inner
            .subtask_spaces
            .iter()
            .map(|s| s.polygons.iter().map(|r| pairs_array(py, r)).collect())
            .collect()
    }

    /// Arc length of the midpoint chain, m.
    #[getter]
    fn path_length(&self) -> f32 {
        self.inner.path_length_m
    }

    /// The role of each sub-goal: `"path"`, `"passage_entry"` (on a doorway's axis before it)
    /// or `"passage_exit"` (past it).
    #[getter]
    fn subgoal_roles(&self) -> PyResult<Vec<String>> {
        // The names are the enum's serde names, as in the plan's JSON.
        (0..self.inner.subgoals.len())
            .map(|i| match serde_json::to_value(self.inner.subgoal_role(i)) {
                Ok(serde_json::Value::String(name)) => Ok(name),
                other => Err(PlanError::new_err(format!(
                    "sub-goal {i}: its role did not serialise to a name ({other:?})"
                ))),
            })
            .collect()
    }

    /// The narrow passages along the chain, as dicts (the fields of the plan's JSON:
    /// `at`, `width_m`, `min_clearance_m`, `length_m`, `below_comfort`, `doorway`, `axis`,
    /// `aligned`, `midpoint_range`).
    #[getter]
    fn passages<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let text = serde_json::to_string(&self.inner.passages)
            .map_err(|e| PlanError::new_err(format!("cannot serialise the passages: {e}")))?;
        py.import("json")?.call_method1("loads", (text,))
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyTuple>> {
        let py = slf.py();
        let ctor = py.get_type::<PyPlan>().getattr("from_json")?;
        let args = PyTuple::new(py, [slf.get().to_json(None)?])?;
        PyTuple::new(py, [ctor.into_any(), args.into_any()])
    }

    fn __repr__(&self) -> String {
        format!(
            "Plan(map={:?}, sle_size={}, max_subgoal_distance={}, subgoals={}, subtask_spaces={}, path_length={:.2})",
            self.inner.map,
            self.inner.sle_size_m,
            self.inner.max_subgoal_distance_m,
            self.inner.subgoals.len(),
            self.inner.subtask_spaces.len(),
            self.inner.path_length_m
        )
    }
}

/// A finite, positive f32 argument.
pub fn positive_arg(name: &str, value: f64) -> PyResult<f32> {
    if !value.is_finite() || value <= 0.0 {
        return Err(config_err(name, value, "must be a positive finite number"));
    }
    Ok(value as f32)
}

/// The default `d_max` for SLE side `sle_size`, m: `min(L / 2, 4)`, tsd-decomp's
/// `default_max_subgoal_distance` (the default of `decompose`, `evaluate` and `tsd decompose`).
#[pyfunction]
pub fn default_max_subgoal_distance(sle_size: f64) -> PyResult<f64> {
    let side = sle_side_arg("sle_size", sle_size)?;
    Ok(f64::from(tsd_decomp::default_max_subgoal_distance(
        side as f32,
    )))
}

/// Decompose the task `start → goal` in `map` into sub-task spaces of side `sle_size` with
/// sub-goals at most `max_subgoal_distance` apart (paper Algorithms 2–4). `start` and `goal`
/// default to the map's task; `sle_size` to `DEFAULT_SLE_SIZE_M` (12 m),
/// `max_subgoal_distance` to `default_max_subgoal_distance(sle_size)`: the defaults of
/// `tsd decompose`, which gives the same plan. `object` (`box:0.55`, `rect:0.6x0.3`,
/// `cylinder:0.4`, optionally `,mass=KG,friction=MU`) and `robot` (a profile's name or a
/// TOML file) set the clearances (default: the paper's box and robot), as `tsd decompose
/// --object --robot`.
#[pyfunction]
#[pyo3(signature = (map, start = None, goal = None, sle_size = None, max_subgoal_distance = None, clearance = None, cell = None, object = None, robot = None))]
#[allow(clippy::too_many_arguments)] // keyword arguments of a Python function
pub fn decompose(
    py: Python<'_>,
    map: MapArg,
    start: Option<(f64, f64)>,
    goal: Option<(f64, f64)>,
    sle_size: Option<f64>,
    max_subgoal_distance: Option<f64>,
    clearance: Option<f64>,
    cell: Option<f64>,
    object: Option<String>,
    robot: Option<String>,
) -> PyResult<PyPlan> {
    let pair = tsd_sim::pair::PairArgs {
        object,
        robot,
        perturb: None,
    };
    let map = map.into_map()?;
    let (start, goal) = task_points(&map, start, goal)?;
    let sle_size = sle_size.unwrap_or(f64::from(tsd_decomp::DEFAULT_SLE_SIZE_M));
    let max_subgoal_distance = match max_subgoal_distance {
        Some(d) => d,
        None => default_max_subgoal_distance(sle_size)?,
    };
    let cfg = decomp_config(&pair, sle_size, max_subgoal_distance, clearance, cell)?;
    let plan = py
        .detach(|| tsd_decomp::decompose(&map, start, goal, &cfg))
        .map_err(decomp_err)?;
    Ok(PyPlan { inner: plan })
}

/// The decomposition configuration from Python arguments (validated by the Rust side): the
/// clearances of the object and the robot of `pair`, then `clearance` and `cell`.
pub fn decomp_config(
    pair: &tsd_sim::pair::PairArgs,
    sle_size: f64,
    max_subgoal_distance: f64,
    clearance: Option<f64>,
    cell: Option<f64>,
) -> PyResult<DecompConfig> {
    let mut cfg = pair
        .decomp_config(DecompConfig::new(
            sle_size as f32,
            max_subgoal_distance as f32,
        ))
        .map_err(crate::errors::sim_err)?;
    if let Some(c) = clearance {
        cfg.clearance_m = positive_arg("clearance", c)?;
    }
    if let Some(c) = cell {
        cfg.cell_m = positive_arg("cell", c)?;
    }
    cfg.validate().map_err(decomp_err)?;
    Ok(cfg)
}

/// The task's start and goal: the given points, else the map's default task.
pub fn task_points(
    map: &tsd_decomp::Map,
    start: Option<(f64, f64)>,
    goal: Option<(f64, f64)>,
) -> PyResult<(tsd_decomp::Vec2, tsd_decomp::Vec2)> {
    let start = match start {
        Some(p) => finite_point("start", p)?,
        None => match map.task {
            Some(t) => t.box_start,
            None => {
                return Err(PlanError::new_err(format!(
                    "map {:?} has no default task: pass start",
                    map.name
                )))
            }
        },
    };
    let goal = match goal {
        Some(p) => finite_point("goal", p)?,
        None => match map.task {
            Some(t) => t.goal,
            None => {
                return Err(PlanError::new_err(format!(
                    "map {:?} has no default task: pass goal",
                    map.name
                )))
            }
        },
    };
    Ok((start, goal))
}
