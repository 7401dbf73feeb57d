//! Python binding of the EPT octree (`fusion::ept`).

use fusion::ept::{build_octree, OctreeParams};
use numpy::{PyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

type OctreeArrays<'py> = (Bound<'py, PyArray1<u32>>, Bound<'py, PyArray1<u64>>, Bound<'py, PyArray1<u32>>);

/// Assign points to the nodes of an additive EPT octree.
///
/// Returns ``(keys, counts, order)``: ``keys`` (M*4 flat uint32, reshape to (M, 4): depth, x, y,
/// z) sorted, ``counts`` (M,) points per node, ``order`` (N,) input indices node by node.
#[pyfunction]
#[pyo3(signature = (xyz, cube_min, cube_size, span=128, max_points=100_000, max_depth=24))]
fn ept_octree<'py>(
    py: Python<'py>,
    xyz: PyReadonlyArray2<'py, f64>,
    cube_min: [f64; 3],
    cube_size: f64,
    span: u32,
    max_points: usize,
    max_depth: u32,
) -> PyResult<OctreeArrays<'py>> {
    if xyz.shape()[1] != 3 {
        return Err(PyValueError::new_err(format!("xyz must have shape (N, 3), got {:?}", xyz.shape())));
    }
    let flat = xyz
        .as_slice()
        .map_err(|_| PyValueError::new_err("xyz must be a C-contiguous float64 array"))?;
    let points: &[[f64; 3]] = unsafe {
        // SAFETY: a contiguous (N, 3) f64 array is N consecutive [f64; 3] (same layout, align 8).
        std::slice::from_raw_parts(flat.as_ptr().cast::<[f64; 3]>(), flat.len() / 3)
    };
    let params = OctreeParams { span, max_points, max_depth };
    let tree = py
        .allow_threads(|| build_octree(points, cube_min, cube_size, params))
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    let keys: Vec<u32> = tree.keys.iter().flatten().copied().collect();
    let counts: Vec<u64> = tree.counts.iter().map(|&c| c as u64).collect();
    Ok((
        PyArray1::from_vec(py, keys),
        PyArray1::from_vec(py, counts),
        PyArray1::from_vec(py, tree.order),
    ))
}

/// Add the EPT functions to the extension module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(ept_octree, m)?)?;
    Ok(())
}
