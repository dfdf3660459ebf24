//! `tsd.Map`, `tsd.maps()` and `tsd.load_map()`: maps seen from Python, polygons as numpy arrays.

use std::path::PathBuf;

use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyTuple;
use tsd_decomp::{Map, Polygon, Vec2};

use crate::errors::{config_err, decomp_err};

/// A map: an outer boundary polygon, obstacle polygons inside it and an optional default task.
#[pyclass(name = "Map", module = "tsd._tsd", frozen)]
#[derive(Clone)]
pub struct PyMap {
    /// The Rust map.
    pub inner: Map,
}

/// An `(n, 2)` float32 array of points.
pub fn points_array<'py>(py: Python<'py>, points: &[Vec2]) -> Bound<'py, PyArray2<f32>> {
    let flat: Vec<f32> = points.iter().flat_map(|p| [p.x, p.y]).collect();
    let arr = PyArray1::from_vec(py, flat);
    arr.reshape([points.len(), 2])
        .expect("a flat array of 2n values reshapes to (n, 2)")
}

/// An `(n, 2)` float32 array from `[x, y]` pairs.
pub fn pairs_array<'py>(py: Python<'py>, points: &[[f32; 2]]) -> Bound<'py, PyArray2<f32>> {
    let flat: Vec<f32> = points.iter().flat_map(|p| *p).collect();
    let arr = PyArray1::from_vec(py, flat);
    arr.reshape([points.len(), 2])
        .expect("a flat array of 2n values reshapes to (n, 2)")
}

/// A length-2 float32 array.
pub fn point_array(py: Python<'_>, p: Vec2) -> Bound<'_, PyArray1<f32>> {
    PyArray1::from_vec(py, vec![p.x, p.y])
}

/// A finite point from a Python `(x, y)`; `what` names it in the error.
pub fn finite_point(what: &str, p: (f64, f64)) -> PyResult<Vec2> {
    if !p.0.is_finite() || !p.1.is_finite() {
        return Err(config_err(
            what,
            format!("({}, {})", p.0, p.1),
            "coordinates must be finite",
        ));
    }
    Ok(Vec2::new(p.0 as f32, p.1 as f32))
}

/// An SLE side from Python: a finite number of metres, at least `tsd_sim::MIN_SLE_SIDE_M`;
/// `name` is the argument's name in the error.
pub fn sle_side_arg(name: &str, value: f64) -> PyResult<f64> {
    if !value.is_finite() || value < f64::from(tsd_sim::MIN_SLE_SIDE_M) {
        return Err(config_err(
            name,
            value,
            "the SLE side must be a finite number of metres >= 3",
        ));
    }
    Ok(value)
}

/// A map from a bundled name or a path (the form every binding accepts).
pub fn resolve_map(name_or_path: &str) -> PyResult<Map> {
    Map::resolve(name_or_path).map_err(decomp_err)
}

/// Either a `Map` object or a bundled name / path.
#[derive(FromPyObject)]
pub enum MapArg {
    /// A `tsd.Map`.
    Map(Py<PyMap>),
    /// A bundled name or a path (`str` or `os.PathLike`).
    Path(PathBuf),
}

impl MapArg {
    /// The Rust map.
    pub fn into_map(self) -> PyResult<Map> {
        match self {
            MapArg::Map(m) => Ok(m.get().inner.clone()),
            MapArg::Path(p) => resolve_map(&p.to_string_lossy()),
        }
    }
}

fn polygon_array<'py>(py: Python<'py>, p: &Polygon) -> Bound<'py, PyArray2<f32>> {
    points_array(py, p.points())
}

#[pymethods]
impl PyMap {
    /// Load a map: a bundled name (see `maps()`) or a path to a map file.
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<PyMap> {
        load_map(path)
    }

    /// The walled `size × size` square of the standard learning environment.
    #[staticmethod]
    fn square(size: f64) -> PyResult<PyMap> {
        let side = sle_side_arg("size", size)?;
        Ok(PyMap {
            inner: Map::square(side as f32),
        })
    }

    /// Parse a map from TOML text (the `maps/*.toml` schema).
    #[staticmethod]
    #[pyo3(signature = (text, origin = "<string>"))]
    fn from_toml(text: &str, origin: &str) -> PyResult<PyMap> {
        Ok(PyMap {
            inner: Map::from_toml_str(text, origin).map_err(decomp_err)?,
        })
    }

    /// The map as TOML text.
    fn to_toml(&self) -> String {
        self.inner.to_toml_string()
    }

    /// Short name.
    #[getter]
    fn name(&self) -> &str {
        &self.inner.name
    }

    /// One line for humans.
    #[getter]
    fn description(&self) -> &str {
        &self.inner.description
    }

    /// Where the map came from: a path, `bundled:NAME`, `<string>`.
    #[getter]
    fn origin(&self) -> &str {
        &self.inner.origin
    }

    /// The outer boundary, `(n, 2)` float32, counter-clockwise.
    #[getter]
    fn boundary<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f32>> {
        polygon_array(py, &self.inner.boundary)
    }

    /// The obstacles, each `(n, 2)` float32, counter-clockwise.
    #[getter]
    fn obstacles<'py>(&self, py: Python<'py>) -> Vec<Bound<'py, PyArray2<f32>>> {
        self.inner
            .obstacles
            .iter()
            .map(|o| polygon_array(py, o))
            .collect()
    }

    /// The obstacles' names (empty string where unnamed).
    #[getter]
    fn obstacle_names(&self) -> Vec<String> {
        self.inner.obstacle_names.clone()
    }

    /// The default box start, `(2,)` float32, or None.
    #[getter]
    fn box_start<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f32>>> {
        self.inner.task.map(|t| point_array(py, t.box_start))
    }

    /// The default goal, `(2,)` float32, or None.
    #[getter]
    fn goal<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f32>>> {
        self.inner.task.map(|t| point_array(py, t.goal))
    }

    /// Axis-aligned bounds `(min, max)`, each `(2,)` float32.
    #[getter]
    fn bounds<'py>(
        &self,
        py: Python<'py>,
    ) -> (Bound<'py, PyArray1<f32>>, Bound<'py, PyArray1<f32>>) {
        let (min, max) = self.inner.bounds();
        (point_array(py, min), point_array(py, max))
    }

    /// Free area, m².
    #[getter]
    fn free_area(&self) -> f32 {
        self.inner.free_area()
    }

    /// Whether `(x, y)` is in the free space.
    fn is_free(&self, x: f64, y: f64) -> PyResult<bool> {
        let p = finite_point("point", (x, y))?;
        Ok(self.inner.is_free(p))
    }

    /// Distance from `(x, y)` to the nearest wall, m.
    fn distance_to_walls(&self, x: f64, y: f64) -> PyResult<f32> {
        let p = finite_point("point", (x, y))?;
        Ok(self.inner.distance_to_walls(p))
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyTuple>> {
        let py = slf.py();
        let this = slf.get();
        let ctor = py.get_type::<PyMap>().getattr("from_toml")?;
        let args = PyTuple::new(py, [this.inner.to_toml_string(), this.inner.origin.clone()])?;
        PyTuple::new(py, [ctor.into_any(), args.into_any()])
    }

    fn __repr__(&self) -> String {
        format!(
            "Map(name={:?}, obstacles={}, origin={:?})",
            self.inner.name,
            self.inner.obstacles.len(),
            self.inner.origin
        )
    }
}

/// The names of the bundled maps.
#[pyfunction]
pub fn maps() -> Vec<&'static str> {
    Map::bundled_names()
}

/// Load a map: a bundled name (see `maps()`) or a path to a map file (`.toml`, or a ROS
/// map_server `.yaml`). A missing file is `FileNotFoundError`, a bad one `MapError`.
#[pyfunction]
pub fn load_map(path: PathBuf) -> PyResult<PyMap> {
    Ok(PyMap {
        inner: resolve_map(&path.to_string_lossy())?,
    })
}
