//! Generalized PnP of resect_core::estimate::solve_gpnp, with the GIL released around the solver.

use crate::convert::{points3, to_py_err};
use crate::results::{new_pose, Reported};
use numpy::PyReadonlyArray2;
use pyo3::prelude::*;
use pyo3::types::{PyString, PyTuple};
use resect_core::camera::Rays;
use resect_core::estimate;
use resect_core::estimate::{GpnpMethod, GpnpOptions, GpnpSolution};
use resect_core::gpnp::np3p::Np3pCase;

/// A solution as a `resect.Pose`: `rms` is the angular RMS (rad); the stats hold both objectives and the
/// precision's source.
fn solution_result(py: Python<'_>, s: &GpnpSolution) -> PyResult<Py<PyAny>> {
    solution_with_ambiguity(py, s, false)
}

fn solution_with_ambiguity(
    py: Python<'_>,
    s: &GpnpSolution,
    ambiguous: bool,
) -> PyResult<Py<PyAny>> {
    let stats = crate::convert::stats_dict(py, &s.stats)?;
    stats.set_item("point_to_ray_rms", s.point_to_ray_rms)?;
    stats.set_item("angular_rms_rad", s.angular_rms_rad)?;
    new_pose(
        py,
        &s.pose,
        &PyString::new(py, s.method.name()),
        Reported {
            rms: Some(s.angular_rms_rad),
            iterations: s.iterations,
            converged: s.converged,
            fit_ok: s.fit_ok,
            ambiguous,
            warnings: Some(&s.warnings),
            stats: Some(stats),
            covariance: s
                .precision
                .as_ref()
                .map(|p| crate::precision::array_from_matrix6(py, &p.covariance(&s.pose))),
            ..Reported::default()
        },
    )
}

/// Every pose the generalized method finds (only the best with `first_only`), best first. `sigma_rad`: the noise of the ray directions, for the fast path's test and the precision.
#[pyfunction]
#[allow(clippy::too_many_arguments)]
#[pyo3(signature = (object_points, origins, directions, method, triples, max_starts, refine, seed, sigma_rad=None, np3p_case="auto", first_only=false))]
pub fn solve_gpnp<'py>(
    py: Python<'py>,
    object_points: PyReadonlyArray2<'py, f64>,
    origins: PyReadonlyArray2<'py, f64>,
    directions: PyReadonlyArray2<'py, f64>,
    method: &str,
    triples: usize,
    max_starts: usize,
    refine: bool,
    seed: u64,
    sigma_rad: Option<f64>,
    np3p_case: &str,
    first_only: bool,
) -> PyResult<Vec<Py<PyAny>>> {
    crate::errors::guard(|| {
        let obj = points3(&object_points, "object_points")?;
        let rays = Rays::new(
            points3(&origins, "origins")?,
            points3(&directions, "directions")?,
        )
        .map_err(to_py_err)?;
        let method = GpnpMethod::from_name(method).map_err(to_py_err)?;
        let mut options = GpnpOptions {
            max_starts,
            refine,
            np3p_case: Np3pCase::from_name(np3p_case).map_err(to_py_err)?,
            noise_sigma: sigma_rad,
            ..GpnpOptions::default()
        };
        options.init.triples = triples;
        options.init.seed = seed;
        let found = py
            .detach(|| estimate::solve_gpnp(&obj, &rays, method, &options))
            .map_err(|e| to_py_err(e.renamed("noise_sigma", "sigma_rad")))?;
        let keep = if first_only { 1 } else { found.len() };
        found[..keep]
            .iter()
            .map(|s| solution_result(py, s))
            .collect()
    })
}

/// A pose with its scale and the scale's standard deviation.
type ScaledResult = (Py<PyAny>, f64, Option<f64>);

/// The pose with the world's scale unknown, every distinct minimum best first (only the best with
/// `first_only`), as `(pose, scale, scale_std)`; the device sees `scale * R X + t`.
#[pyfunction]
#[pyo3(signature = (object_points, origins, directions, sigma_rad=None, first_only=false))]
pub fn solve_gpnp_scaled<'py>(
    py: Python<'py>,
    object_points: PyReadonlyArray2<'py, f64>,
    origins: PyReadonlyArray2<'py, f64>,
    directions: PyReadonlyArray2<'py, f64>,
    sigma_rad: Option<f64>,
    first_only: bool,
) -> PyResult<Vec<ScaledResult>> {
    crate::errors::guard(|| {
        let obj = points3(&object_points, "object_points")?;
        let rays = Rays::new(
            points3(&origins, "origins")?,
            points3(&directions, "directions")?,
        )
        .map_err(to_py_err)?;
        let options = GpnpOptions {
            noise_sigma: sigma_rad,
            ..GpnpOptions::default()
        };
        let found = py
            .detach(|| estimate::solve_gpnp_scaled(&obj, &rays, &options))
            .map_err(|e| to_py_err(e.renamed("noise_sigma", "sigma_rad")))?;
        let keep = if first_only { 1 } else { found.len() };
        found[..keep]
            .iter()
            .map(|s| {
                let pose = solution_with_ambiguity(py, &s.solution, s.ambiguous)?;
                Ok((pose, s.scale, s.scale_std))
            })
            .collect()
    })
}

/// The angular-error refinement from a given pose (method `angular-lm`: iterations and convergence reported).
#[pyfunction]
pub fn refine_gpnp_angular<'py>(
    py: Python<'py>,
    r: PyReadonlyArray2<'py, f64>,
    t: numpy::PyReadonlyArray1<'py, f64>,
    object_points: PyReadonlyArray2<'py, f64>,
    origins: PyReadonlyArray2<'py, f64>,
    directions: PyReadonlyArray2<'py, f64>,
) -> PyResult<Py<PyAny>> {
    crate::errors::guard(|| {
        let start = resect_core::Pose::new(
            crate::convert::matrix3(&r, "R")?,
            nalgebra::Vector3::from(crate::convert::vector::<3>(&t, "t")?),
        );
        let obj = points3(&object_points, "object_points")?;
        let rays = Rays::new(
            points3(&origins, "origins")?,
            points3(&directions, "directions")?,
        )
        .map_err(to_py_err)?;
        if obj.len() != rays.len() || obj.len() < 3 {
            return Err(crate::errors::InputError::new_err(format!(
                "refinement needs at least 3 points with one ray each, got {} points and {} rays",
                obj.len(),
                rays.len()
            )));
        }
        estimate::checks::check_singular(&obj, &rays).map_err(to_py_err)?;
        let res = py.detach(|| {
            resect_core::refine::rays::refine_angular(
                &start,
                &obj,
                &rays,
                &resect_core::refine::LmOptions::default(),
            )
        });
        let (fit_ok, mut warnings) = estimate::verdict::fit_verdict(
            &resect_core::refine::rays::angular_errors(&res.pose, &obj, &rays),
            resect_core::estimate::auto::DEFAULT_SIGMA_RAD,
            0,
            estimate::verdict::ResidualUnits::Rays,
        );
        warnings.extend(estimate::verdict::state_warnings(
            (!res.converged).then(|| res.termination.describe()),
            false,
        ));
        new_pose(
            py,
            &res.pose,
            pyo3::intern!(py, "angular-lm"),
            Reported {
                iterations: res.iterations,
                converged: res.converged,
                fit_ok,
                warnings: Some(&warnings),
                ..Reported::default()
            },
        )
    })
}

/// Register the functions of this file.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let names: Vec<&str> = GpnpMethod::ALL.iter().map(|m| m.name()).collect();
    m.add("GPNP_METHODS", PyTuple::new(m.py(), names)?)?;
    let cases: Vec<&str> = Np3pCase::ALL.iter().map(|c| c.name()).collect();
    m.add("NP3P_CASES", PyTuple::new(m.py(), cases)?)?;
    m.add_function(wrap_pyfunction!(solve_gpnp, m)?)?;
    m.add_function(wrap_pyfunction!(solve_gpnp_scaled, m)?)?;
    m.add_function(wrap_pyfunction!(refine_gpnp_angular, m)?)?;
    Ok(())
}
