//! Generalized PnP of resect_core::gpnp, with the GIL released around the solver.

use crate::convert::{array1, array_from_matrix3, points3, to_py_err};
use numpy::PyReadonlyArray2;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use resect_core::camera::Rays;
use resect_core::gpnp::np3p::Np3pCase;
use resect_core::gpnp::{self, GpnpMethod, GpnpOptions, GpnpSolution};

fn solution_dict<'py>(
    py: Python<'py>,
    s: &GpnpSolution,
    sigma_rad: Option<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("R", array_from_matrix3(py, &s.pose.rotation))?;
    d.set_item("t", array1(py, s.pose.translation.as_slice()))?;
    d.set_item("point_to_ray_rms", s.point_to_ray_rms)?;
    d.set_item("angular_rms_rad", s.angular_rms_rad)?;
    d.set_item("iterations", s.iterations)?;
    d.set_item("converged", s.converged)?;
    d.set_item("method", s.method.name())?;
    crate::precision::set_precision(
        &d,
        &s.pose,
        s.precision.as_ref(),
        sigma_rad,
        s.stats.clone(),
    )?;
    Ok(d)
}

/// Every pose the generalized method finds, best first, as dicts.
#[pyfunction]
#[allow(clippy::too_many_arguments)]
#[pyo3(signature = (object_points, origins, directions, method, triples, max_starts, refine, seed, sigma_rad=None, np3p_case="auto"))]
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
) -> PyResult<Vec<Bound<'py, PyDict>>> {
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
            ..GpnpOptions::default()
        };
        options.init.triples = triples;
        options.init.seed = seed;
        let found = py
            .detach(|| gpnp::solve_gpnp(&obj, &rays, method, &options))
            .map_err(to_py_err)?;
        found
            .iter()
            .map(|s| solution_dict(py, s, sigma_rad))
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
        gpnp::check_singular(&obj, &rays).map_err(to_py_err)?;
        let res = py.detach(|| {
            gpnp::point_to_ray::refine_angular(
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
