//! A boundary (computed or read from `boundary.csv`) as numpy arrays, its surface, the
//! comparison of two boundaries, and the per-ray test of a boundary against clouds.

use crate::arrays::{rows, to_python, vec3s, vector};
use crate::to_py;
use nalgebra::Vector3;
use numpy::PyReadonlyArray2;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use softreach::workspace::boundary::{BoundaryPoint, CsvPoint, write_csv};
use softreach::workspace::job::BoundaryOutcome;
use softreach::workspace::surface::Surface;
use std::path::{Path, PathBuf};

/// The rows of a boundary, its summary and its surface.
#[pyclass(module = "softreach._native", frozen)]
pub(crate) struct NativeBoundary {
    points: Vec<BoundaryPoint>,
    n_u: usize,
    /// `summary.json`'s content as JSON text (None for a boundary read from a CSV alone).
    summary: Option<String>,
    surface: Option<Surface>,
    out_dir: Option<PathBuf>,
}

impl NativeBoundary {
    pub(crate) fn from_outcome(outcome: BoundaryOutcome, n_u: usize) -> PyResult<Self> {
        let mut summary = serde_json::to_value(&outcome.run.summary)
            .map_err(|e| crate::SolverError::new_err(e.to_string()))?;
        summary["surface"] = serde_json::to_value(outcome.surface_stats())
            .map_err(|e| crate::SolverError::new_err(e.to_string()))?;
        summary["fingerprint"] = outcome.fingerprint.clone().into();
        summary["resumed_rows"] = outcome.resumed_rows.into();
        Ok(NativeBoundary {
            points: outcome.run.points,
            n_u,
            summary: Some(summary.to_string()),
            surface: outcome.surface,
            out_dir: outcome.out_dir,
        })
    }

    fn csv_points(&self) -> Vec<CsvPoint> {
        softreach::workspace::job::csv_points(&self.points)
    }
}

#[pymethods]
impl NativeBoundary {
    /// Every column of `boundary.csv` as numpy arrays (strings as lists).
    fn columns<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let p = &self.points;
        let d = PyDict::new(py);
        let ints = |f: fn(&BoundaryPoint) -> usize| -> Vec<i64> {
            p.iter().map(|x| f(x) as i64).collect()
        };
        let floats = |f: fn(&BoundaryPoint) -> f64| -> Vec<f64> { p.iter().map(f).collect() };
        d.set_item("index", vector(py, ints(|x| x.index)))?;
        d.set_item(
            "kind",
            p.iter().map(|x| x.kind.as_str()).collect::<Vec<_>>(),
        )?;
        d.set_item(
            "label",
            p.iter().map(|x| x.label.as_str()).collect::<Vec<_>>(),
        )?;
        d.set_item("parent", vector(py, ints(|x| x.parent)))?;
        d.set_item("theta_z", vector(py, floats(|x| x.theta_z)))?;
        d.set_item("theta_x", vector(py, floats(|x| x.theta_x)))?;
        d.set_item(
            "targets",
            vec3s(py, &p.iter().map(|x| x.v).collect::<Vec<_>>()),
        )?;
        d.set_item(
            "points",
            vec3s(py, &p.iter().map(|x| x.p).collect::<Vec<_>>()),
        )?;
        let u: Vec<f64> = p.iter().flat_map(|x| x.u.iter().copied()).collect();
        d.set_item("tensions", rows(py, u, self.n_u))?;
        d.set_item("distance", vector(py, floats(|x| x.distance)))?;
        d.set_item(
            "status",
            p.iter()
                .map(|x| softreach::workspace::boundary::status_word(x.status))
                .collect::<Vec<_>>(),
        )?;
        d.set_item("iterations", vector(py, ints(|x| x.iterations)))?;
        d.set_item("residual", vector(py, floats(|x| x.residual)))?;
        d.set_item("wall_seconds", vector(py, floats(|x| x.wall_seconds)))?;
        d.set_item(
            "start",
            p.iter().map(|x| x.start.as_str()).collect::<Vec<_>>(),
        )?;
        d.set_item(
            "self_contact",
            p.iter().map(|x| x.self_contact).collect::<Vec<_>>(),
        )?;
        Ok(d)
    }

    /// Number of rows.
    fn __len__(&self) -> usize {
        self.points.len()
    }

    /// Tendons (columns of `tensions`).
    #[getter]
    fn n_u(&self) -> usize {
        self.n_u
    }

    /// `summary.json`'s content as a dict, None for a boundary read from a CSV alone.
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        match &self.summary {
            Some(text) => Ok(Some(py.import("json")?.call_method1("loads", (text,))?)),
            None => Ok(None),
        }
    }

    /// The output folder, when the run had one.
    #[getter]
    fn out_dir(&self) -> Option<PathBuf> {
        self.out_dir.clone()
    }

    /// The closed surface over the points, None when they are not a full sweep: a dict with
    /// `vertices` (k, 3), `triangles` (t, 3), `rows` (k,), `folded` (t,), `patch` (t,) and
    /// `stats` (volume, area, hull, folds).
    fn surface<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some(s) = &self.surface else {
            return Ok(None);
        };
        let d = PyDict::new(py);
        d.set_item("vertices", vec3s(py, &s.vertices))?;
        let tris: Vec<i64> = s
            .triangles
            .iter()
            .flat_map(|t| t.iter().map(|&i| i as i64))
            .collect();
        d.set_item("triangles", rows(py, tris, 3))?;
        d.set_item(
            "rows",
            vector(py, s.rows.iter().map(|&r| r as i64).collect()),
        )?;
        d.set_item("folded", vector(py, s.folded.clone()))?;
        d.set_item("patch", vector(py, s.patch.clone()))?;
        d.set_item("stats", to_python(py, &s.stats)?)?;
        Ok(Some(d))
    }

    /// Write the rows as `boundary.csv` (atomically) to `path`.
    fn to_csv(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        let (points, n_u) = (&self.points, self.n_u);
        crate::uninterrupted(py, |_| write_csv(&path, points, n_u))
    }
}

/// Read a `boundary.csv` (and the `summary.json` beside it, when there is one).
#[pyfunction]
pub(crate) fn read_boundary(py: Python<'_>, path: PathBuf) -> PyResult<NativeBoundary> {
    let (points, n_u) =
        crate::uninterrupted(py, |_| softreach::workspace::boundary::read_boundary(&path))?;
    let surface = Surface::build(&points).ok();
    let summary = path
        .parent()
        .map(|d| d.join("summary.json"))
        .and_then(|f| std::fs::read_to_string(f).ok())
        .filter(|t| serde_json::from_str::<serde_json::Value>(t).is_ok());
    Ok(NativeBoundary {
        points,
        n_u,
        summary,
        surface,
        out_dir: None,
    })
}

/// One side of a comparison: a boundary object or a `boundary.csv` path.
fn side(obj: &Bound<'_, PyAny>) -> PyResult<Vec<CsvPoint>> {
    if let Ok(b) = obj.cast::<NativeBoundary>() {
        return Ok(b.get().csv_points());
    }
    let path: PathBuf = obj.extract().map_err(|_| {
        PyValueError::new_err("compare takes Boundary objects or paths of boundary.csv files")
    })?;
    softreach::workspace::boundary::read_csv(Path::new(&path)).map_err(to_py)
}

/// Symmetric Hausdorff distance, mean nearest distance and per-row deviations of two
/// boundaries (their `boundary` rows), as `softreach compare` computes them.
#[pyfunction]
pub(crate) fn compare<'py>(
    py: Python<'py>,
    a: &Bound<'py, PyAny>,
    b: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyAny>> {
    let (a, b) = (side(a)?, side(b)?);
    let c = softreach::workspace::boundary::compare(&a, &b).map_err(to_py)?;
    to_python(py, &c)
}

/// The points of one cloud of a check: a boundary object (its solved rows), a path of a
/// `forward.csv`, `boundary.csv` or any CSV with `px,py,pz` (its usable rows), or an (n, 3)
/// float64 array of tip positions (m).
fn cloud_points(obj: &Bound<'_, PyAny>) -> PyResult<Vec<Vector3<f64>>> {
    if let Ok(b) = obj.cast::<NativeBoundary>() {
        return Ok(softreach::workspace::certificate::cloud_from_csv(
            &b.get().csv_points(),
        ));
    }
    if let Ok(a) = obj.extract::<PyReadonlyArray2<'_, f64>>() {
        let a = a.as_array();
        if a.ncols() != 3 {
            return Err(PyValueError::new_err(format!(
                "a cloud array must have shape (n, 3), got (n, {})",
                a.ncols()
            )));
        }
        return Ok(a
            .rows()
            .into_iter()
            .map(|r| Vector3::new(r[0], r[1], r[2]))
            .collect());
    }
    let path: PathBuf = obj.extract().map_err(|_| {
        PyValueError::new_err(
            "a cloud is a Boundary, a ForwardCloud, an (n, 3) array of points or the path of a CSV file",
        )
    })?;
    softreach::workspace::certificate::cloud_from_file(&path).map_err(to_py)
}

/// The per-ray test of a boundary (object or `boundary.csv` path) against the union of
/// `clouds`, as `softreach verify` runs it: the summary's fields, and per checked row its
/// index (`rows`) and margin (`margins`, m).
#[pyfunction]
pub(crate) fn verify<'py>(
    py: Python<'py>,
    boundary: &Bound<'py, PyAny>,
    clouds: Vec<Bound<'py, PyAny>>,
    tol: f64,
) -> PyResult<Bound<'py, PyDict>> {
    use softreach::workspace::certificate::{
        closest_point_check_with_margins, promises_from_csv, promises_from_file,
    };
    let promises = if let Ok(b) = boundary.cast::<NativeBoundary>() {
        let promises = promises_from_csv(&b.get().csv_points()).map_err(to_py)?;
        if promises.is_empty() {
            return Err(PyValueError::new_err(
                "the boundary has no boundary or interior rows to check",
            ));
        }
        promises
    } else {
        // The file's reader refuses a file without such rows, naming it.
        let path: PathBuf = boundary.extract().map_err(|_| {
            PyValueError::new_err("the boundary is a Boundary object or the path of a boundary.csv")
        })?;
        promises_from_file(&path).map_err(to_py)?
    };
    if clouds.is_empty() {
        return Err(PyValueError::new_err(
            "verify needs at least one cloud to check the boundary against",
        ));
    }
    let mut points = Vec::new();
    for c in &clouds {
        points.extend(cloud_points(c)?);
    }
    let (check, margins) = crate::uninterrupted(py, |_| {
        Ok(closest_point_check_with_margins(&promises, &points, tol))
    })?;
    if check.against == 0 {
        return Err(PyValueError::new_err("the clouds have no finite points"));
    }
    let d = PyDict::new(py);
    d.set_item("check", to_python(py, &check)?)?;
    d.set_item(
        "rows",
        vector(py, promises.iter().map(|p| p.row as i64).collect()),
    )?;
    d.set_item("margins", vector(py, margins))?;
    Ok(d)
}
