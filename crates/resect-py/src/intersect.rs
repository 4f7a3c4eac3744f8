//! Forward intersection of resect_core::triangulation::intersect for Python.

use crate::camera::PyCamera;
use crate::convert::{array1, matrix3, to_py_err, vector};
use crate::errors::InputError;
use crate::results::{float, int, PyIntersectionResult};
use nalgebra::{Matrix6, Vector2, Vector3};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods, ToPyArray};
use pyo3::prelude::*;
use pyo3::types::PyList;
use resect_core::triangulation::intersect::{intersect, IntersectOptions, Observed, Sighting};
use resect_core::Pose;

/// One image of a point as the Python layer passes it: (R, t, pose covariance (6, 6) in (w, C) or None, camera
/// or None for a ray, the pixel (2 values) or the ray (origin, direction: 6 values)).
type SightingTuple<'py> = (
    PyReadonlyArray2<'py, f64>,
    PyReadonlyArray1<'py, f64>,
    Option<PyReadonlyArray2<'py, f64>>,
    Option<PyRef<'py, PyCamera>>,
    Vec<f64>,
);

fn matrix6(a: &PyReadonlyArray2<'_, f64>) -> PyResult<Matrix6<f64>> {
    if a.shape() != [6, 6] {
        return Err(InputError::new_err(format!(
            "a pose covariance has shape {:?}; expected (6, 6)",
            a.shape()
        )));
    }
    let v = a.as_array();
    Ok(Matrix6::from_fn(|i, j| v[[i, j]]))
}

/// The point seen in two or more images.
#[pyfunction]
#[pyo3(name = "intersect", signature = (sightings, sigma_px, sigma_rad, significance))]
pub fn intersect_py<'py>(
    py: Python<'py>,
    sightings: Vec<SightingTuple<'py>>,
    sigma_px: f64,
    sigma_rad: f64,
    significance: f64,
) -> PyResult<PyIntersectionResult> {
    crate::errors::guard(|| {
        let mut poses = Vec::with_capacity(sightings.len());
        for (r, t, cov, _, values) in &sightings {
            let pose = Pose::new(matrix3(r, "R")?, Vector3::from(vector::<3>(t, "t")?));
            let cov = cov.as_ref().map(matrix6).transpose()?;
            poses.push((pose, cov, values.clone()));
        }
        let cameras: Vec<Option<resect_core::camera::Camera>> = sightings
            .iter()
            .map(|s| s.3.as_ref().map(|c| c.inner))
            .collect();
        let mut list = Vec::with_capacity(poses.len());
        for ((pose, cov, v), camera) in poses.iter().zip(&cameras) {
            let observed = match camera {
            Some(c) if v.len() == 2 => Observed::Pixel {
                camera: c,
                pixel: Vector2::new(v[0], v[1]),
                sigma_px,
            },
            None if v.len() == 6 => Observed::Ray {
                origin: Vector3::new(v[0], v[1], v[2]),
                direction: Vector3::new(v[3], v[4], v[5]),
                sigma_rad,
            },
            _ => {
                return Err(InputError::new_err(format!(
                    "an observation has {} values; give a pixel (u, v) with a camera, or a ray (origin, \
                     direction: 6 values) without",
                    v.len()
                )))
            }
        };
            if !v.iter().all(|x| x.is_finite()) {
                return Err(InputError::new_err(format!(
                    "an observation {v:?} is not finite"
                )));
            }
            list.push(Sighting {
                pose: *pose,
                pose_covariance: *cov,
                observed,
            });
        }
        let options = IntersectOptions {
            significance,
            ..IntersectOptions::default()
        };
        // A single point is microseconds of work: the GIL is kept.
        let x = intersect(&list, &options).map_err(to_py_err)?;
        let flat: Vec<f64> = x.residuals.iter().flat_map(|r| [r.x, r.y]).collect();
        Ok(PyIntersectionResult {
            point: array1(py, x.point.as_slice()).unbind(),
            covariance: Array2::from_shape_fn((3, 3), |(i, j)| x.covariance[(i, j)])
                .into_pyarray(py)
                .unbind(),
            residuals: Array2::from_shape_vec((x.residuals.len(), 2), flat)
                .expect("shape matches")
                .into_pyarray(py)
                .unbind(),
            statistics: array1(py, &x.statistics).unbind(),
            test_dof: PyList::new(py, &x.test_dof)?.unbind(),
            outlier: x.outlier.to_pyarray(py).unbind(),
            redundancy: int(py, x.redundancy)?,
            chi_square: float(py, x.chi_square),
        })
    })
}

/// Register the function of this file.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(intersect_py, m)?)?;
    Ok(())
}
