//! Binding of the geometric classification's neighbourhood work: local covariance features,
//! connected components over the neighbour graph and the ground filter, with the GIL released.

use fusion::components::{connected_components as components_core, SmoothLink};
use fusion::features::local_features as features_core;
use fusion::ground::{terrain, GroundOptions};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2,
            PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::camera::rows3;

fn finite(points: &[[f64; 3]]) -> PyResult<()> {
    if points.iter().flatten().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(PyValueError::new_err("points must be finite"))
    }
}

/// local_features(points, k=16) -> dict of neighbours (N, k) u32, radius (N,) f32,
/// normal (N, 3) f32 (nz ≥ 0), linearity, planarity, scattering (N,) f32.
#[pyfunction]
#[pyo3(signature = (points, k=16))]
fn local_features<'py>(py: Python<'py>, points: PyReadonlyArray2<'py, f64>, k: usize)
    -> PyResult<Bound<'py, PyDict>> {
    let pts = rows3(&points, "points")?;
    finite(&pts)?;
    if pts.is_empty() {
        return Err(PyValueError::new_err("points must not be empty"));
    }
    let f = py.allow_threads(|| features_core(&pts, k));
    let n = pts.len();
    let d = PyDict::new(py);
    d.set_item("neighbours", f.neighbours.into_pyarray(py).reshape([n, f.k])?)?;
    d.set_item("radius", f.radius.into_pyarray(py))?;
    let normal: Vec<f32> = f.normal.into_iter().flatten().collect();
    d.set_item("normal", normal.into_pyarray(py).reshape([n, 3])?)?;
    d.set_item("linearity", f.linearity.into_pyarray(py))?;
    d.set_item("planarity", f.planarity.into_pyarray(py))?;
    d.set_item("scattering", f.scattering.into_pyarray(py))?;
    Ok(d)
}

/// connected_components(points, neighbours, selected, max_distance, normals=None,
/// max_angle=None) -> labels (N,) u32: 1…C by decreasing size, 0 = not selected.
#[pyfunction]
#[pyo3(signature = (points, neighbours, selected, max_distance, normals=None, max_angle=None))]
fn connected_components<'py>(
    py: Python<'py>,
    points: PyReadonlyArray2<'py, f64>,
    neighbours: PyReadonlyArray2<'py, u32>,
    selected: PyReadonlyArray1<'py, bool>,
    max_distance: f64,
    normals: Option<PyReadonlyArray2<'py, f32>>,
    max_angle: Option<f64>,
) -> PyResult<Bound<'py, PyArray1<u32>>> {
    let pts = rows3(&points, "points")?;
    let n = pts.len();
    let k = neighbours.shape()[1];
    if neighbours.shape()[0] != n || selected.len() != n {
        return Err(PyValueError::new_err("neighbours and selected must have one row per point"));
    }
    let nb = neighbours.as_slice()?;
    if nb.iter().any(|&j| j as usize >= n) {
        return Err(PyValueError::new_err("a neighbour id is out of range"));
    }
    let sel = selected.as_slice()?;
    let nrm: Option<Vec<[f32; 3]>> = match (&normals, max_angle) {
        (Some(a), Some(_)) => {
            if a.shape() != [n, 3] {
                return Err(PyValueError::new_err("normals must have shape (N, 3)"));
            }
            Some(a.as_slice()?.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
        }
        (None, None) => None,
        _ => return Err(PyValueError::new_err("give both normals and max_angle, or neither")),
    };
    let labels = py.allow_threads(|| {
        let link = nrm.as_ref().map(|v| SmoothLink {
            normals: v,
            min_cos: max_angle.unwrap_or(0.0).to_radians().cos() as f32,
        });
        components_core(&pts, nb, k, sel, max_distance, link.as_ref())
    });
    Ok(labels.into_pyarray(py))
}

type Ground<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<bool>>,
                    (f64, f64));

/// ground_heights(points, cell=1.0, max_window=40.0, slope=0.2, initial_threshold=0.15,
/// max_threshold=2.5) -> (height above terrain (N,), terrain (ny, nx), ground cells (ny, nx),
/// origin (x0, y0)): a progressive morphological filter.
#[pyfunction]
#[pyo3(signature = (points, cell=1.0, max_window=40.0, slope=0.2, initial_threshold=0.15,
                    max_threshold=2.5))]
fn ground_heights<'py>(
    py: Python<'py>,
    points: PyReadonlyArray2<'py, f64>,
    cell: f64,
    max_window: f64,
    slope: f64,
    initial_threshold: f64,
    max_threshold: f64,
) -> PyResult<Ground<'py>> {
    let pts = rows3(&points, "points")?;
    finite(&pts)?;
    if pts.is_empty() {
        return Err(PyValueError::new_err("points must not be empty"));
    }
    if !(cell > 0.0 && max_window > 0.0 && slope >= 0.0 && initial_threshold >= 0.0
        && max_threshold >= initial_threshold)
    {
        return Err(PyValueError::new_err("cell and max_window must be > 0, thresholds ≥ 0"));
    }
    let opts = GroundOptions { cell, max_window, slope, initial_threshold, max_threshold };
    let (h, t) = py.allow_threads(|| {
        let t = terrain(&pts, &opts);
        (t.heights(&pts), t)
    });
    let (nx, ny) = (t.nx, t.ny);
    Ok((
        h.into_pyarray(py),
        t.z.into_pyarray(py).reshape([ny, nx])?,
        t.ground.into_pyarray(py).reshape([ny, nx])?,
        (t.origin[0], t.origin[1]),
    ))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(local_features, m)?)?;
    m.add_function(wrap_pyfunction!(connected_components, m)?)?;
    m.add_function(wrap_pyfunction!(ground_heights, m)?)?;
    Ok(())
}
