//! thermogis._fusion: the PyO3 binding of the fusion core.

use pyo3::prelude::*;

mod ept;

#[pymodule]
fn _fusion(m: &Bound<'_, PyModule>) -> PyResult<()> {
    ept::register(m)?;
    Ok(())
}
