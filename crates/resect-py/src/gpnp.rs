//! Generalized PnP of resect_core::gpnp, with the GIL released around the solver.

use crate::convert::{array1, array_from_matrix3, points3, to_py_err};
use numpy::{PyArray1, PyArray2, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use resect_core::camera::Rays;
use resect_core::estimate;
use resect_core::estimate::{GpnpMethod, GpnpOptions, GpnpSolution};
use resect_core::gpnp::np3p::Np3pCase;

/// A solution as the tuple `resect.Pose._from_core` reads through `gpnp._pose`: (R, t, angular rms (rad),
/// iterations, converged, method, stats, covariance); the stats hold both objectives and the precision's source.
type SolutionTuple<'py> = (
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray1<f64>>,
    f64,
    usize,
    bool,
    &'static str,
    Bound<'py, PyDict>,
    Option<Bound<'py, PyArray2<f64>>>,
);

fn solution_tuple<'py>(py: Python<'py>, s: &GpnpSolution) -> PyResult<SolutionTuple<'py>> {
    let stats = crate::convert::stats_dict(py, &s.stats)?;
    stats.set_item("point_to_ray_rms", s.point_to_ray_rms)?;
    stats.set_item("angular_rms_rad", s.angular_rms_rad)?;
    Ok((
        array_from_matrix3(py, &s.pose.rotation),
        array1(py, s.pose.translation.as_slice()),
        s.angular_rms_rad,
        s.iterations,
        s.converged,
        s.method.name(),
        stats,
        s.precision
            .as_ref()
            .map(|p| crate::precision::array_from_matrix6(py, &p.covariance(&s.pose))),
    ))
}

/// Every pose the generalized method finds (only the best with `first_only`), best first, as tuples (see
/// [`SolutionTuple`]). `sigma_rad`: the noise of the ray directions, for the fast path's test and the precision.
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
) -> PyResult<Vec<SolutionTuple<'py>>> {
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
            .map_err(to_py_err)?;
        let keep = if first_only { 1 } else { found.len() };
        found[..keep]
            .iter()
            .map(|s| solution_tuple(py, s))
            .collect()
    })
}

/// The angular-error refinement from a given pose: (R, t, angular rms (rad), iterations, converged).
#[pyfunction]
#[allow(clippy::type_complexity)]
pub fn refine_gpnp_angular<'py>(
    py: Python<'py>,
    r: PyReadonlyArray2<'py, f64>,
    t: numpy::PyReadonlyArray1<'py, f64>,
    object_points: PyReadonlyArray2<'py, f64>,
    origins: PyReadonlyArray2<'py, f64>,
    directions: PyReadonlyArray2<'py, f64>,
) -> PyResult<Bound<'py, PyDict>> {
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
        let d = PyDict::new(py);
        d.set_item("R", array_from_matrix3(py, &res.pose.rotation))?;
        d.set_item("t", array1(py, res.pose.translation.as_slice()))?;
        d.set_item("iterations", res.iterations)?;
        d.set_item("converged", res.converged)?;
        Ok(d)
    })
}

/// Register the functions of this file.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let names: Vec<&str> = GpnpMethod::ALL.iter().map(|m| m.name()).collect();
    m.add("GPNP_METHODS", PyTuple::new(m.py(), names)?)?;
    let cases: Vec<&str> = Np3pCase::ALL.iter().map(|c| c.name()).collect();
    m.add("NP3P_CASES", PyTuple::new(m.py(), cases)?)?;
    m.add_function(wrap_pyfunction!(solve_gpnp, m)?)?;
    m.add_function(wrap_pyfunction!(refine_gpnp_angular, m)?)?;
    Ok(())
}
