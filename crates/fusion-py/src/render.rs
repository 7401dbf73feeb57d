//! Binding of the survey renderer: a `RenderScene` holding the mesh's BVH, rendering per-pixel
//! truth (hit point, face, incidence cosine, depth) for a posed camera, with the GIL released.

use fusion::render::{render as render_core, NO_FACE};
use fusion::MeshScene;
use numpy::{IntoPyArray, PyArray2, PyArray3, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2,
            PyUntypedArrayMethods};
use pyo3::prelude::*;

use crate::camera::{camera, rows3};
use crate::errors::to_py_err;

/// A triangle mesh prepared for rendering: `RenderScene(vertices (V, 3) f64, triangles (F, 3) u32)`.
#[pyclass(frozen, module = "thermogis._fusion")]
pub struct RenderScene {
    scene: MeshScene,
}

type Rendered<'py> = (
    Bound<'py, PyArray3<f64>>,
    Bound<'py, PyArray2<i64>>,
    Bound<'py, PyArray2<f32>>,
    Bound<'py, PyArray2<f32>>,
);

#[pymethods]
impl RenderScene {
    #[new]
    fn new(
        py: Python<'_>,
        vertices: PyReadonlyArray2<'_, f64>,
        triangles: PyReadonlyArray2<'_, u32>,
    ) -> PyResult<Self> {
        let v = rows3(&vertices, "vertices")?;
        if triangles.shape()[1] != 3 {
            return Err(pyo3::exceptions::PyValueError::new_err("triangles must have shape (F, 3)"));
        }
        let t: Vec<[u32; 3]> =
            triangles.as_slice()?.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
        let scene = py.allow_threads(|| MeshScene::new(v, t)).map_err(to_py_err)?;
        Ok(Self { scene })
    }

    /// Number of triangles.
    #[getter]
    fn n_faces(&self) -> usize {
        self.scene.n_faces()
    }

    /// render(sensor, R, t, max_range=inf) -> (point (H, W, 3) f64, face (H, W) i64,
    /// cos_incidence (H, W) f32, depth (H, W) f32); NaN / −1 where no surface is seen.
    #[pyo3(signature = (sensor, r, t, max_range=f64::INFINITY))]
    fn render<'py>(
        &self,
        py: Python<'py>,
        sensor: PyReadonlyArray1<'py, f64>,
        r: PyReadonlyArray2<'py, f64>,
        t: PyReadonlyArray1<'py, f64>,
        max_range: f64,
    ) -> PyResult<Rendered<'py>> {
        let cam = camera(&sensor, &r, &t)?;
        let out = py.allow_threads(|| render_core(&self.scene, &cam, max_range));
        let (h, w) = (out.height, out.width);
        let point: Vec<f64> = out.point.into_iter().flatten().collect();
        let face: Vec<i64> =
            out.face.into_iter().map(|f| if f == NO_FACE { -1 } else { i64::from(f) }).collect();
        Ok((
            point.into_pyarray(py).reshape([h, w, 3])?,
            face.into_pyarray(py).reshape([h, w])?,
            out.cos_incidence.into_pyarray(py).reshape([h, w])?,
            out.depth.into_pyarray(py).reshape([h, w])?,
        ))
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<RenderScene>()?;
    Ok(())
}
