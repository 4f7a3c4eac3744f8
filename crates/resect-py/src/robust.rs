//! LO-RANSAC of resect_core::estimate::{ransac_pnp, ransac_gpnp}, with the GIL released around the loop.

use crate::camera::{unproject_all, PyCamera};
use crate::convert::{check_rows, points2, points3, to_py_err};
use crate::results::{new_pose, Reported};
use numpy::PyReadonlyArray2;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use resect_core::camera::Rays;
use resect_core::estimate;
use resect_core::estimate::RobustSolution;
use resect_core::robust::RansacOptions;

/// A robust solution as a `resect.Pose` of method `ransac`: the inliers, their RMS, the loop's stats (the
/// RANSAC iterations also as the pose's) and the precision on the inliers (with `sigma` when given).
pub(crate) fn solution_result(
    py: Python<'_>,
    s: &RobustSolution,
    sigma: Option<f64>,
) -> PyResult<Py<PyAny>> {
    let stats = PyDict::new(py);
    stats.set_item("iterations", s.stats.iterations)?;
    stats.set_item("inliers", s.stats.inliers)?;
    stats.set_item("refinements", s.stats.refinements)?;
    stats.set_item("best_score", s.stats.best_score)?;
    stats.set_item("time_seconds", s.stats.time_seconds)?;
    let (precision_stats, covariance) =
        crate::precision::precision_of(py, &s.pose, s.precision.as_ref(), sigma, Vec::new())?;
    stats.update(precision_stats.as_mapping())?;
    new_pose(
        py,
        &s.pose,
        pyo3::intern!(py, "ransac"),
        Reported {
            rms: Some(s.rms),
            iterations: s.stats.iterations,
            converged: s.converged,
            fit_ok: s.fit_ok,
            warnings: Some(&s.warnings),
            stats: Some(stats),
            covariance,
            inliers: Some(&s.inliers),
            ..Reported::default()
        },
    )
}

pub(crate) fn options(
    threshold: f64,
    confidence: f64,
    max_iterations: usize,
    min_iterations: usize,
    seed: u64,
    scores: Option<Vec<f64>>,
) -> RansacOptions {
    RansacOptions {
        threshold,
        confidence,
        max_iterations,
        min_iterations,
        seed,
        lo: true,
        scores,
    }
}

/// Robust central pose from pixels through a camera (threshold in px).
#[pyfunction]
#[allow(clippy::too_many_arguments)]
#[pyo3(signature = (object_points, image_points, camera, threshold_px, confidence, max_iterations, min_iterations, seed, scores=None, sigma_px=None, prior=None))]
pub fn ransac_pnp<'py>(
    py: Python<'py>,
    object_points: PyReadonlyArray2<'py, f64>,
    image_points: PyReadonlyArray2<'py, f64>,
    camera: PyRef<'py, PyCamera>,
    threshold_px: f64,
    confidence: f64,
    max_iterations: usize,
    min_iterations: usize,
    seed: u64,
    scores: Option<Vec<f64>>,
    sigma_px: Option<f64>,
    prior: Option<PyRef<'py, crate::precision::PyPosePrior>>,
) -> PyResult<Py<PyAny>> {
    crate::errors::guard(|| {
        let obj = points3(&object_points, "object_points")?;
        let px = points2(&image_points, "image_points")?;
        check_rows(obj.len(), px.len())?;
        let bearings = unproject_all(&camera.inner, &px)?;
        let opts = options(
            threshold_px,
            confidence,
            max_iterations,
            min_iterations,
            seed,
            scores,
        );
        let cam = camera.inner;
        // the core checks the rest and the options; its threshold is the caller's threshold_px
        let prior = prior.map(|p| p.inner);
        let gravity = prior.as_ref().map(|p| (p, sigma_px.unwrap_or(1.0)));
        let s = py
            .detach(|| {
                estimate::ransac_pnp_with_gravity(
                    &obj,
                    &bearings,
                    Some((&cam, &px)),
                    &opts,
                    gravity,
                )
            })
            .map_err(|e| to_py_err(e.renamed("threshold", "threshold_px")))?;
        solution_result(py, &s, sigma_px)
    })
}

/// Robust generalized pose from rays (angular threshold in radians).
#[pyfunction]
#[allow(clippy::too_many_arguments)]
#[pyo3(signature = (object_points, origins, directions, threshold_rad, confidence, max_iterations, min_iterations, seed, scores=None, sigma_rad=None))]
pub fn ransac_gpnp<'py>(
    py: Python<'py>,
    object_points: PyReadonlyArray2<'py, f64>,
    origins: PyReadonlyArray2<'py, f64>,
    directions: PyReadonlyArray2<'py, f64>,
    threshold_rad: f64,
    confidence: f64,
    max_iterations: usize,
    min_iterations: usize,
    seed: u64,
    scores: Option<Vec<f64>>,
    sigma_rad: Option<f64>,
) -> PyResult<Py<PyAny>> {
    crate::errors::guard(|| {
        let obj = points3(&object_points, "object_points")?;
        let rays = Rays::new(
            points3(&origins, "origins")?,
            points3(&directions, "directions")?,
        )
        .map_err(to_py_err)?;
        let opts = options(
            threshold_rad,
            confidence,
            max_iterations,
            min_iterations,
            seed,
            scores,
        );
        let s = py
            .detach(|| estimate::ransac_gpnp(&obj, &rays, &opts))
            .map_err(to_py_err)?;
        solution_result(py, &s, sigma_rad)
    })
}

/// A robust pose with its scale, the scale's standard deviation and the estimate's ambiguity.
type ScaledRobust = (Py<PyAny>, f64, Option<f64>, bool);

/// Robust generalized pose with the world's scale unknown (angular threshold in radians): `(pose, scale,
/// scale_std, ambiguous)`.
#[pyfunction]
#[allow(clippy::too_many_arguments)]
#[pyo3(signature = (object_points, origins, directions, threshold_rad, confidence, max_iterations, min_iterations, seed, scores=None, sigma_rad=None))]
pub fn ransac_gpnp_scaled<'py>(
    py: Python<'py>,
    object_points: PyReadonlyArray2<'py, f64>,
    origins: PyReadonlyArray2<'py, f64>,
    directions: PyReadonlyArray2<'py, f64>,
    threshold_rad: f64,
    confidence: f64,
    max_iterations: usize,
    min_iterations: usize,
    seed: u64,
    scores: Option<Vec<f64>>,
    sigma_rad: Option<f64>,
) -> PyResult<ScaledRobust> {
    crate::errors::guard(|| {
        let obj = points3(&object_points, "object_points")?;
        let rays = Rays::new(
            points3(&origins, "origins")?,
            points3(&directions, "directions")?,
        )
        .map_err(to_py_err)?;
        let opts = options(
            threshold_rad,
            confidence,
            max_iterations,
            min_iterations,
            seed,
            scores,
        );
        let gpnp = estimate::GpnpOptions {
            noise_sigma: sigma_rad,
            ..estimate::GpnpOptions::default()
        };
        let s = py
            .detach(|| estimate::ransac_gpnp_scaled(&obj, &rays, &opts, &gpnp))
            .map_err(|e| to_py_err(e.renamed("noise_sigma", "sigma_rad")))?;
        let pose = solution_result(py, &s.robust, sigma_rad)?;
        Ok((
            pose,
            s.estimate.scale,
            s.estimate.scale_std,
            s.estimate.ambiguous,
        ))
    })
}

/// Register the functions of this file.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(ransac_pnp, m)?)?;
    m.add_function(wrap_pyfunction!(ransac_gpnp, m)?)?;
    m.add_function(wrap_pyfunction!(ransac_gpnp_scaled, m)?)?;
    Ok(())
}
