//! numpy arrays from the library's vectors, and JSON values as Python objects.

use nalgebra::Vector3;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::prelude::*;

/// An (n, 3) float64 array of points or vectors.
pub(crate) fn vec3s<'py>(py: Python<'py>, v: &[Vector3<f64>]) -> Bound<'py, PyArray2<f64>> {
    let flat: Vec<f64> = v.iter().flat_map(|p| [p.x, p.y, p.z]).collect();
    rows(py, flat, 3)
}

/// A (len / width, width) array from row-major values.
pub(crate) fn rows<'py, T: numpy::Element>(
    py: Python<'py>,
    flat: Vec<T>,
    width: usize,
) -> Bound<'py, PyArray2<T>> {
    let n = flat.len().checked_div(width).unwrap_or(0);
    Array2::from_shape_vec((n, width), flat)
        .expect("rows: the length is a multiple of the width")
        .into_pyarray(py)
}

/// A 1-D array.
pub(crate) fn vector<'py, T: numpy::Element>(
    py: Python<'py>,
    v: Vec<T>,
) -> Bound<'py, PyArray1<T>> {
    PyArray1::from_vec(py, v)
}

/// A serializable value as Python objects (dicts, lists, floats, ints, str, None), through
/// the standard `json` module.
pub(crate) fn to_python<'py>(
    py: Python<'py>,
    value: &impl serde::Serialize,
) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(value)
        .map_err(|e| crate::SolverError::new_err(format!("cannot serialize a result: {e}")))?;
    py.import("json")?.call_method1("loads", (text,))
}
