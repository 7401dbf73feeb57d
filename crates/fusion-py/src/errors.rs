//! Mapping of the core's errors onto Python exceptions, in one place.
//!
//! The orphan rule forbids `impl From<FusionError> for PyErr`, so errors pass through the local
//! [`PyFusionError`]. Bad input becomes `ValueError`, a cancellation `KeyboardInterrupt`-free
//! `RuntimeError` subclass the Python layer turns into `thermogis.errors.Cancelled`.

use fusion::FusionError;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::PyErr;

pyo3::create_exception!(_fusion, CancelledError, PyRuntimeError);

/// Local wrapper so that `From` can be implemented.
pub struct PyFusionError(pub FusionError);

impl From<FusionError> for PyFusionError {
    fn from(e: FusionError) -> Self {
        Self(e)
    }
}

impl From<PyFusionError> for PyErr {
    fn from(e: PyFusionError) -> Self {
        match e.0 {
            FusionError::Cancelled => CancelledError::new_err("cancelled"),
            other => PyValueError::new_err(other.to_string()),
        }
    }
}

/// `.map_err(to_py_err)?` on any core result.
pub fn to_py_err(e: impl Into<PyFusionError>) -> PyErr {
    e.into().into()
}
