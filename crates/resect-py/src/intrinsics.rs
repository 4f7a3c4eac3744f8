//! PnP with unknown intrinsics, resect_core::estimate::solve_pnp_intrinsics, with the GIL released.

use crate::camera::PyCamera;
use crate::convert::{check_rows, points2, points3, to_py_err};
use crate::solve::solution_result;
use numpy::PyReadonlyArray2;
use pyo3::prelude::*;
use resect_core::estimate::{
    ransac_pnp_intrinsics as ransac_intrinsics, solve_pnp_intrinsics as solve, SolveOptions,
    Unknown,
};
use resect_core::refine::LmOptions;

/// Every distinct minimum, best first, as `(pose, camera, focal_std, division_std)`.
#[pyfunction]
#[pyo3(signature = (object_points, image_points, camera, unknown, max_iterations, noise_sigma_px, ambiguity_significance))]
#[allow(clippy::type_complexity)]
pub fn solve_pnp_intrinsics<'py>(
    py: Python<'py>,
    object_points: PyReadonlyArray2<'py, f64>,
    image_points: PyReadonlyArray2<'py, f64>,
    camera: PyRef<'py, PyCamera>,
    unknown: &str,
    max_iterations: usize,
    noise_sigma_px: Option<f64>,
    ambiguity_significance: f64,
) -> PyResult<Vec<(Py<PyAny>, PyCamera, Option<f64>, Option<f64>)>> {
    crate::errors::guard(|| {
        let obj = points3(&object_points, "object_points")?;
        let px = points2(&image_points, "image_points")?;
        check_rows(obj.len(), px.len())?;
        let unknown = Unknown::from_name(unknown).map_err(to_py_err)?;
        let options = SolveOptions {
            lm: LmOptions {
                max_iterations,
                ..LmOptions::default()
            },
            noise_sigma: noise_sigma_px,
            ambiguity_significance,
            ..SolveOptions::default()
        };
        let guess = camera.inner;
        let found = py
            .detach(|| solve(&obj, &px, &guess, unknown, &options))
            .map_err(to_py_err)?;
        found
            .iter()
            .map(|s| {
                let pose = solution_result(py, &s.solution)?;
                let camera = PyCamera { inner: s.camera };
                Ok((pose, camera, s.focal_std, s.division_std))
            })
            .collect()
    })
}

/// A robust pose with its camera and the intrinsics' standard deviations.
type RobustWithIntrinsics = (Py<PyAny>, PyCamera, Option<f64>, Option<f64>);

/// Robust pose with the focal length (and the division coefficient with `unknown="focal+radial"`):
/// `(pose with inliers, camera, focal_std, division_std)`.
#[pyfunction]
#[allow(clippy::too_many_arguments)]
#[pyo3(signature = (object_points, image_points, camera, threshold_px, confidence, max_iterations, min_iterations, seed, unknown="focal"))]
pub fn ransac_pnp_intrinsics<'py>(
    py: Python<'py>,
    object_points: PyReadonlyArray2<'py, f64>,
    image_points: PyReadonlyArray2<'py, f64>,
    camera: PyRef<'py, PyCamera>,
    threshold_px: f64,
    confidence: f64,
    max_iterations: usize,
    min_iterations: usize,
    seed: u64,
    unknown: &str,
) -> PyResult<RobustWithIntrinsics> {
    crate::errors::guard(|| {
        let unknown = Unknown::from_name(unknown).map_err(to_py_err)?;
        let obj = points3(&object_points, "object_points")?;
        let px = points2(&image_points, "image_points")?;
        check_rows(obj.len(), px.len())?;
        let options = crate::robust::options(
            threshold_px,
            confidence,
            max_iterations,
            min_iterations,
            seed,
            None,
        );
        let guess = camera.inner;
        let found = py
            .detach(|| ransac_intrinsics(&obj, &px, &guess, unknown, &options))
            .map_err(|e| to_py_err(e.renamed("threshold", "threshold_px")))?;
        let pose = crate::robust::solution_result(py, &found.robust, None)?;
        Ok((
            pose,
            PyCamera {
                inner: found.estimate.camera,
            },
            found.estimate.focal_std,
            found.estimate.division_std,
        ))
    })
}

/// Register the functions of this file.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(solve_pnp_intrinsics, m)?)?;
    m.add_function(wrap_pyfunction!(ransac_pnp_intrinsics, m)?)?;
    Ok(())
}
