//! The minimal solvers exposed on their own: Lambda Twist P3P (resect_core::pnp::p3p).

use crate::camera::{unproject_all, PyCamera};
use crate::convert::{array1, array_from_matrix3};
use crate::errors::InputError;
use nalgebra::{Vector2, Vector3};
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use resect_core::pnp::p3p;

/// A pose as numpy arrays: the rotation (3, 3) and the translation (3,).
type RotationTranslation<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray1<f64>>);

/// Every real P3P pose of 3 world points and their observations, as `(R, t)` pairs: `observations` are bearings
/// (3, 3) without a camera, pixels (3, 2) through `camera` with one.
/// The rows of a C-contiguous (N, C) float64 array (copied without the borrow tracking of a readonly view, which
/// costs more than P3P itself); InputError for another shape, layout or a NaN or inf.
fn small_rows<const C: usize>(a: &Bound<'_, PyArray2<f64>>, name: &str) -> PyResult<Vec<[f64; C]>> {
    let shape = a.shape();
    if shape.len() != 2 || shape[1] != C {
        return Err(InputError::new_err(format!(
            "{name} has shape {shape:?}; expected (N, {C})"
        )));
    }
    let flat = a
        .to_vec()
        .map_err(|_| InputError::new_err(format!("{name} is not C-contiguous")))?;
    if let Some(k) = flat.iter().position(|v| !v.is_finite()) {
        return Err(InputError::new_err(format!(
            "{name} holds a non-finite value (NaN or inf) at index ({}, {})",
            k / C,
            k % C
        )));
    }
    Ok(flat
        .chunks_exact(C)
        .map(|r| std::array::from_fn(|k| r[k]))
        .collect())
}

/// Every real P3P pose of 3 world points and their observations, as `(R, t)` pairs: `observations` are bearings
/// (3, 3) without a camera, pixels (3, 2) through `camera` with one.
#[pyfunction]
#[pyo3(name = "p3p", signature = (object_points, observations, camera=None))]
pub fn p3p_py<'py>(
    py: Python<'py>,
    object_points: &Bound<'py, PyArray2<f64>>,
    observations: &Bound<'py, PyArray2<f64>>,
    camera: Option<PyRef<'py, PyCamera>>,
) -> PyResult<Vec<RotationTranslation<'py>>> {
    crate::errors::guard(|| {
        let obj: Vec<Vector3<f64>> = small_rows::<3>(object_points, "object_points")?
            .into_iter()
            .map(Vector3::from)
            .collect();
        let bearings = match &camera {
            Some(cam) => {
                let px: Vec<Vector2<f64>> = small_rows::<2>(observations, "image_points")?
                    .into_iter()
                    .map(Vector2::from)
                    .collect();
                unproject_all(&cam.inner, &px)?
            }
            None => small_rows::<3>(observations, "bearings")?
                .into_iter()
                .map(Vector3::from)
                .collect(),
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
    })
}

/// Register the functions of this file.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(p3p_py, m)?)?;
    Ok(())
}
