//! Pose from points and lines of resect_core::estimate::{solve_pnpl, ransac_pnpl}, with the GIL released around
//! the solver: points with their pixels, world lines by two points each with the two pixels of an image segment
//! on them.

use crate::camera::{directions_all, PyCamera};
use crate::convert::{check_rows, points2, points3, segments2, segments3, to_py_err};
use crate::robust::options;
use crate::solve::{loss_of, solution_result};
use nalgebra::{Vector2, Vector3};
use numpy::PyReadonlyArray2;
use pyo3::prelude::*;
use resect_core::camera::CameraModel;
use resect_core::estimate::{self, PnplPixels, SolveOptions};
use resect_core::refine::LmOptions;

/// The points' bearings and the lines' end bearings through the camera.
type Bearings = (Vec<Vector3<f64>>, Vec<[Vector3<f64>; 2]>);

/// The inputs read and unprojected: world points, pixels, world lines, segments and their bearings.
struct Inputs {
    points: Vec<Vector3<f64>>,
    pixels: Vec<Vector2<f64>>,
    lines: Vec<[Vector3<f64>; 2]>,
    segments: Vec<[Vector2<f64>; 2]>,
    bearings: Bearings,
}

fn inputs(
    object_points: &PyReadonlyArray2<'_, f64>,
    image_points: &PyReadonlyArray2<'_, f64>,
    line_points: &PyReadonlyArray2<'_, f64>,
    line_pixels: &PyReadonlyArray2<'_, f64>,
    camera: &PyCamera,
) -> PyResult<Inputs> {
    let points = points3(object_points, "object_points")?;
    let pixels = points2(image_points, "image_points")?;
    check_rows(points.len(), pixels.len())?;
    let lines = segments3(line_points, "line_points")?;
    let segments = segments2(line_pixels, "line_pixels")?;
    let point_bearings = directions_all(&camera.inner, &pixels)?;
    let ends: Vec<Vector2<f64>> = segments.iter().flatten().copied().collect();
    let end_bearings = directions_all(&camera.inner, &ends)?;
    let line_bearings = end_bearings.chunks_exact(2).map(|b| [b[0], b[1]]).collect();
    Ok(Inputs {
        points,
        pixels,
        lines,
        segments,
        bearings: (point_bearings, line_bearings),
    })
}

/// Every distinct pose of points and lines, best first (only the best with `first_only`); the residuals are
/// the points' then the lines' (pixels).
#[pyfunction]
#[allow(clippy::too_many_arguments)]
#[pyo3(signature = (object_points, image_points, line_points, line_pixels, camera, max_iterations, noise_sigma_px, ambiguity_significance, first_only=false, loss="squared", loss_scale=1.0))]
pub fn solve_pnpl<'py>(
    py: Python<'py>,
    object_points: PyReadonlyArray2<'py, f64>,
    image_points: PyReadonlyArray2<'py, f64>,
    line_points: PyReadonlyArray2<'py, f64>,
    line_pixels: PyReadonlyArray2<'py, f64>,
    camera: PyRef<'py, PyCamera>,
    max_iterations: usize,
    noise_sigma_px: Option<f64>,
    ambiguity_significance: f64,
    first_only: bool,
    loss: &str,
    loss_scale: f64,
) -> PyResult<Vec<Py<PyAny>>> {
    crate::errors::guard(|| {
        let i = inputs(
            &object_points,
            &image_points,
            &line_points,
            &line_pixels,
            &camera,
        )?;
        let options = SolveOptions {
            lm: LmOptions {
                max_iterations,
                ..LmOptions::default()
            },
            noise_sigma: noise_sigma_px,
            ambiguity_significance,
            loss: loss_of(loss, loss_scale)?,
            ..SolveOptions::default()
        };
        let cam = camera.inner;
        let found = py
            .detach(|| {
                let pixels = PnplPixels {
                    camera: &cam as &dyn CameraModel,
                    points: &i.pixels,
                    lines: &i.segments,
                };
                estimate::solve_pnpl(
                    &i.points,
                    &i.bearings.0,
                    &i.lines,
                    &i.bearings.1,
                    Some(pixels),
                    &options,
                )
            })
            .map_err(to_py_err)?;
        let keep = if first_only { 1 } else { found.len() };
        found[..keep]
            .iter()
            .map(|s| solution_result(py, s))
            .collect()
    })
}

/// A robust pose of points and lines: `(pose with the point inliers, line inliers, ambiguous)`.
type RobustPnpl = (Py<PyAny>, Vec<bool>, bool);

/// Robust pose from points and lines (threshold in pixels, on a point's reprojection error and on each end of a
/// line).
#[pyfunction]
#[allow(clippy::too_many_arguments)]
#[pyo3(signature = (object_points, image_points, line_points, line_pixels, camera, threshold_px, confidence, max_iterations, min_iterations, seed, scores=None, sigma_px=None))]
pub fn ransac_pnpl<'py>(
    py: Python<'py>,
    object_points: PyReadonlyArray2<'py, f64>,
    image_points: PyReadonlyArray2<'py, f64>,
    line_points: PyReadonlyArray2<'py, f64>,
    line_pixels: PyReadonlyArray2<'py, f64>,
    camera: PyRef<'py, PyCamera>,
    threshold_px: f64,
    confidence: f64,
    max_iterations: usize,
    min_iterations: usize,
    seed: u64,
    scores: Option<Vec<f64>>,
    sigma_px: Option<f64>,
) -> PyResult<RobustPnpl> {
    crate::errors::guard(|| {
        let i = inputs(
            &object_points,
            &image_points,
            &line_points,
            &line_pixels,
            &camera,
        )?;
        let opts = options(
            threshold_px,
            confidence,
            max_iterations,
            min_iterations,
            seed,
            scores,
        );
        let cam = camera.inner;
        let s = py
            .detach(|| {
                let pixels = PnplPixels {
                    camera: &cam as &dyn CameraModel,
                    points: &i.pixels,
                    lines: &i.segments,
                };
                estimate::ransac_pnpl(
                    &i.points,
                    &i.bearings.0,
                    &i.lines,
                    &i.bearings.1,
                    Some(pixels),
                    &opts,
                )
            })
            .map_err(to_py_err)?;
        let robust = estimate::RobustSolution {
            pose: s.pose,
            inliers: s.point_inliers.clone(),
            stats: s.stats,
            rms: s.rms,
            converged: s.converged,
            fit_ok: s.fit_ok,
            warnings: s.warnings.clone(),
            precision: s.precision,
        };
        let pose = crate::robust::solution_result(py, &robust, sigma_px)?;
        Ok((pose, s.line_inliers, s.ambiguous))
    })
}

/// Register the functions of this file.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(solve_pnpl, m)?)?;
    m.add_function(wrap_pyfunction!(ransac_pnpl, m)?)?;
    Ok(())
}
