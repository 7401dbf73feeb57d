//! `thermogis._fusion`: thin PyO3 binding of the `fusion` core.
//!
//! Arrays come in as read-only NumPy views (validated and made contiguous by the Python layer),
//! work runs with the GIL released, results go out as owned NumPy arrays. Each core module has
//! a binding module here with a `register` function.

use pyo3::prelude::*;

mod camera;
mod classify;
mod ept;
mod errors;
mod fusion;
mod render;

#[pymodule]
fn _fusion(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("CancelledError", m.py().get_type::<errors::CancelledError>())?;
    camera::register(m)?;
    fusion::register(m)?;
    ept::register(m)?;
    render::register(m)?;
    classify::register(m)?;
    Ok(())
}
