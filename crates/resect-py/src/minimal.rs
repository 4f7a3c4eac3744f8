//! The minimal solvers exposed on their own: Lambda Twist P3P (resect_core::pnp::p3p).

use crate::camera::{unproject_all, PyCamera};
use crate::convert::{array1, array_from_matrix3, points2, points3};
use crate::errors::InputError;
use numpy::{PyArray1, PyArray2, PyReadonlyArray2};
use pyo3::prelude::*;
use resect_core::pnp::p3p;

/// A pose as numpy arrays: the rotation (3, 3) and the translation (3,).
type RotationTranslation<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray1<f64>>);

/// Every real P3P pose of 3 world points and their observations, as `(R, t)` pairs: `observations` are bearings
/// (3, 3) without a camera, pixels (3, 2) through `camera` with one.
#[pyfunction]
#[pyo3(name = "p3p", signature = (object_points, observations, camera=None))]
pub fn p3p_py<'py>(
    py: Python<'py>,
    object_points: PyReadonlyArray2<'py, f64>,
    observations: PyReadonlyArray2<'py, f64>,
    camera: Option<PyRef<'py, PyCamera>>,
) -> PyResult<Vec<RotationTranslation<'py>>> {
    let obj = points3(&object_points, "object_points")?;
    let bearings = match &camera {
        Some(cam) => unproject_all(&cam.inner, &points2(&observations, "image_points")?)?,
        None => points3(&observations, "bearings")?,
    };
    if obj.len() != 3 || bearings.len() != 3 {
        return Err(InputError::new_err(format!(
            "p3p takes exactly 3 points and 3 observations, got {} and {}",
            obj.len(),
            bearings.len()
        )));
    }
    let poses = p3p::p3p(
        &[obj[0], obj[1], obj[2]],
        &[bearings[0], bearings[1], bearings[2]],
    );
    Ok(poses
        .iter()
        .map(|p| {
            (
                array_from_matrix3(py, &p.rotation),
                array1(py, p.translation.as_slice()),
            )
        })
        .collect())
}

/// Register the functions of this file.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(p3p_py, m)?)?;
    Ok(())
}
