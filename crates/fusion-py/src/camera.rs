//! Binding of the camera model: vectorised project / undistort.

use fusion::{Camera, Intrinsics};
use nalgebra::{Matrix3, Point3, Vector3};
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2,
    PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use rayon::prelude::*;

use crate::errors::to_py_err;

pub fn intrinsics(a: &PyReadonlyArray1<f64>) -> PyResult<Intrinsics> {
    Intrinsics::from_slice(a.as_slice()?).map_err(to_py_err)
}

pub fn camera(
    sensor: &PyReadonlyArray1<f64>,
    r: &PyReadonlyArray2<f64>,
    t: &PyReadonlyArray1<f64>,
) -> PyResult<Camera> {
    let r = r.as_array();
    let t = t.as_slice()?;
    if r.shape() != [3, 3] || t.len() != 3 {
        return Err(pyo3::exceptions::PyValueError::new_err("R must be 3×3 and t of length 3"));
    }
    let rm = Matrix3::from_fn(|i, j| r[[i, j]]);
    Camera::new(intrinsics(sensor)?, rm, Vector3::new(t[0], t[1], t[2])).map_err(to_py_err)
}

pub fn rows3(a: &PyReadonlyArray2<f64>, name: &str) -> PyResult<Vec<[f64; 3]>> {
    if a.shape()[1] != 3 {
        return Err(pyo3::exceptions::PyValueError::new_err(format!("{name} must have shape (N, 3)")));
    }
    let s = a.as_slice()?;
    Ok(s.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
}

/// Pixel coordinates (N, 2) and camera depths (N,).
type UvDepth<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray1<f64>>);

/// project(sensor, R, t, points) -> (uv (N, 2), depth (N,)); NaN uv behind the camera or
/// beyond the lens model's fold.
#[pyfunction]
fn project<'py>(
    py: Python<'py>,
    sensor: PyReadonlyArray1<'py, f64>,
    r: PyReadonlyArray2<'py, f64>,
    t: PyReadonlyArray1<'py, f64>,
    points: PyReadonlyArray2<'py, f64>,
) -> PyResult<UvDepth<'py>> {
    let cam = camera(&sensor, &r, &t)?;
    let pts = rows3(&points, "points")?;
    let (uv, depth): (Vec<[f64; 2]>, Vec<f64>) = py.allow_threads(|| {
        pts.par_iter()
            .map(|p| {
                let p = Point3::from(*p);
                let depth = (cam.r * p.coords + cam.t).z;
                match cam.project(&p) {
                    Some(pr) => ([pr.u, pr.v], depth),
                    None => ([f64::NAN, f64::NAN], depth),
                }
            })
            .unzip()
    });
    let n = uv.len();
    let flat: Vec<f64> = uv.into_iter().flatten().collect();
    let uv = flat.into_pyarray(py).reshape([n, 2])?;
    Ok((uv, depth.into_pyarray(py)))
}

/// undistort(sensor, uv) -> normalised undistorted coordinates (N, 2); NaN where it diverges.
#[pyfunction]
fn undistort<'py>(
    py: Python<'py>,
    sensor: PyReadonlyArray1<'py, f64>,
    uv: PyReadonlyArray2<'py, f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let intr = intrinsics(&sensor)?;
    if uv.shape()[1] != 2 {
        return Err(pyo3::exceptions::PyValueError::new_err("uv must have shape (N, 2)"));
    }
    let s = uv.as_slice()?;
    let out: Vec<f64> = py.allow_threads(|| {
        s.par_chunks_exact(2)
            .flat_map_iter(|c| {
                let (x, y) = intr.from_pixel(c[0], c[1]).unwrap_or((f64::NAN, f64::NAN));
                [x, y]
            })
            .collect()
    });
    let n = out.len() / 2;
    out.into_pyarray(py).reshape([n, 2])
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(project, m)?)?;
    m.add_function(wrap_pyfunction!(undistort, m)?)?;
    Ok(())
}
