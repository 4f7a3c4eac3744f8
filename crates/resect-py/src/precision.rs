//! Pose priors (resect_core::refine::prior) and pose precision (resect_core::estimate::precision) for Python.

use crate::convert::matrix3;
use crate::errors::InputError;
use nalgebra::{Matrix3, Matrix6, Vector3};
use numpy::{PyArray2, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use resect_core::estimate::precision::{euler_yxz_std_deg, omega_phi_kappa_std_deg, PosePrecision};
use resect_core::estimate::verdict::with_precision_stats;
use resect_core::refine::prior::PosePrior;
use resect_core::report::Stats;
use resect_core::Pose;

/// Soft priors on a camera pose: an approximate centre (world units), the direction of gravity in the camera
/// frame (x right, y down, z forward) and an approximate attitude (rotation world -> camera), each with its sigma.
#[pyclass(name = "PosePrior", module = "resect._resect", frozen)]
#[derive(Clone)]
pub struct PyPosePrior {
    /// The core prior.
    pub inner: PosePrior,
}

fn vec3(v: Option<Vec<f64>>, name: &str) -> PyResult<Option<Vector3<f64>>> {
    match v {
        None => Ok(None),
        Some(v) if v.len() == 3 => Ok(Some(Vector3::new(v[0], v[1], v[2]))),
        Some(v) => Err(InputError::new_err(format!(
            "{name} must have 3 values, got {}",
            v.len()
        ))),
    }
}

fn rows3(a: &[Vec<f64>]) -> PyResult<Matrix3<f64>> {
    if a.len() != 3 || a.iter().any(|r| r.len() != 3) {
        return Err(InputError::new_err(
            "attitude must be a 3 x 3 rotation matrix (world -> camera)",
        ));
    }
    Ok(Matrix3::from_fn(|i, j| a[i][j]))
}

fn paired<T>(value: Option<T>, sigma: Option<f64>, name: &str) -> PyResult<Option<(T, f64)>> {
    match (value, sigma) {
        (None, None) => Ok(None),
        (Some(v), Some(s)) => Ok(Some((v, s))),
        (Some(_), None) => Err(InputError::new_err(format!(
            "{name} is given without {name}_sigma; give both (or neither)"
        ))),
        (None, Some(_)) => Err(InputError::new_err(format!(
            "{name}_sigma is given without {name}; give both (or neither)"
        ))),
    }
}

#[pymethods]
impl PyPosePrior {
    #[new]
    #[pyo3(signature = (center=None, center_sigma=None, gravity=None, gravity_sigma_deg=None, attitude=None, attitude_sigma_deg=None, gravity_world=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        center: Option<Vec<f64>>,
        center_sigma: Option<f64>,
        gravity: Option<Vec<f64>>,
        gravity_sigma_deg: Option<f64>,
        attitude: Option<Vec<Vec<f64>>>,
        attitude_sigma_deg: Option<f64>,
        gravity_world: Option<Vec<f64>>,
    ) -> PyResult<Self> {
        crate::errors::guard(|| {
            let center = paired(vec3(center, "center")?, center_sigma, "center")?;
            let gravity = match (vec3(gravity, "gravity")?, gravity_sigma_deg) {
                (Some(g), Some(s)) => Some((g, s)),
                (None, None) => None,
                _ => {
                    return Err(InputError::new_err(
                        "give gravity and gravity_sigma_deg together (or neither)",
                    ))
                }
            };
            let attitude = match (attitude, attitude_sigma_deg) {
                (Some(a), Some(s)) => Some((rows3(&a)?, s)),
                (None, None) => None,
                _ => {
                    return Err(InputError::new_err(
                        "give attitude and attitude_sigma_deg together (or neither)",
                    ))
                }
            };
            let world = vec3(gravity_world, "gravity_world")?;
            let missing_gravity = world.is_some() && gravity.is_none();
            let inner = PosePrior::new(
                center,
                gravity.map(|(g, s)| (g, s.to_radians())),
                world,
                attitude.map(|(a, s)| (a, s.to_radians())),
            )
            .map_err(|e| {
                if missing_gravity {
                    crate::convert::exception(
                        e.kind(),
                        e.to_string(),
                        Some(e.reason()),
                        &[("argument", resect_core::FieldValue::Str("gravity"))],
                    )
                } else {
                    crate::convert::to_py_err(e)
                }
            })?;
            Ok(Self { inner })
        })
    }

    /// The approximate centre, or None.
    #[getter]
    fn center(&self) -> Option<[f64; 3]> {
        self.inner
            .center
            .map(|c| [c.center.x, c.center.y, c.center.z])
    }

    /// The centre's sigma (world units), or None.
    #[getter]
    fn center_sigma(&self) -> Option<f64> {
        self.inner.center.map(|c| c.sigma)
    }

    /// Gravity in the camera frame (unit), or None.
    #[getter]
    fn gravity(&self) -> Option<[f64; 3]> {
        self.inner.gravity.map(|g| {
            let v = g.in_camera.normalize();
            [v.x, v.y, v.z]
        })
    }

    /// Gravity in the world frame (unit).
    #[getter]
    fn gravity_world(&self) -> Option<[f64; 3]> {
        self.inner.gravity.map(|g| {
            let v = g.in_world.normalize();
            [v.x, v.y, v.z]
        })
    }

    /// The gravity sigma (degrees), or None.
    #[getter]
    fn gravity_sigma_deg(&self) -> Option<f64> {
        self.inner.gravity.map(|g| g.sigma_rad.to_degrees())
    }

    /// The approximate rotation world -> camera, or None.
    #[getter]
    fn attitude<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray2<f64>>> {
        self.inner
            .attitude
            .map(|a| crate::convert::array_from_matrix3(py, &a.rotation))
    }

    /// The attitude sigma (degrees), or None.
    #[getter]
    fn attitude_sigma_deg(&self) -> Option<f64> {
        self.inner.attitude.map(|a| a.sigma_rad.to_degrees())
    }

    fn __repr__(&self) -> String {
        let mut parts = Vec::new();
        if let Some(c) = self.inner.center {
            parts.push(format!(
                "center=[{}, {}, {}], center_sigma={}",
                c.center.x, c.center.y, c.center.z, c.sigma
            ));
        }
        if let Some(g) = self.inner.gravity {
            parts.push(format!(
                "gravity=[{}, {}, {}], gravity_sigma_deg={}",
                g.in_camera.x,
                g.in_camera.y,
                g.in_camera.z,
                g.sigma_rad.to_degrees()
            ));
        }
        if let Some(a) = self.inner.attitude {
            parts.push(format!(
                "attitude=..., attitude_sigma_deg={}",
                a.sigma_rad.to_degrees()
            ));
        }
        format!("PosePrior({})", parts.join(", "))
    }
}

/// A 6 x 6 matrix as an array.
pub fn array_from_matrix6<'py>(py: Python<'py>, m: &Matrix6<f64>) -> Bound<'py, PyArray2<f64>> {
    crate::convert::array_from_rows(py, m.transpose().as_slice(), 6)
}

/// A pose's precision: the stats `sigma_source`, `sigma`, `sigma_a_posteriori`, `redundancy` (added to
/// `stats`) and the covariance (6 x 6, rotation increment then centre) when there is one; with `sigma = Some(s)`
/// the covariance uses `s`.
#[allow(clippy::type_complexity)]
pub fn precision_of<'py>(
    py: Python<'py>,
    pose: &Pose,
    precision: Option<&PosePrecision>,
    sigma: Option<f64>,
    stats: Stats,
) -> PyResult<(Bound<'py, PyDict>, Option<Bound<'py, PyArray2<f64>>>)> {
    let precision = precision.map(|p| sigma.map_or(*p, |s| p.with_sigma(s)));
    let stats = with_precision_stats(stats, precision.as_ref());
    let covariance = precision.map(|p| array_from_matrix6(py, &p.covariance(pose)));
    Ok((crate::convert::stats_dict(py, &stats)?, covariance))
}

/// The standard deviations (degrees) of alpha beta gamma and of omega phi kappa of a rotation whose left
/// increment has the covariance `rotation_covariance` (3 x 3, rad^2).
#[pyfunction]
pub fn angle_std_deg(
    rotation: PyReadonlyArray2<'_, f64>,
    rotation_covariance: PyReadonlyArray2<'_, f64>,
) -> PyResult<([f64; 3], [f64; 3])> {
    crate::errors::guard(|| {
        let r: Matrix3<f64> = matrix3(&rotation, "R")?;
        let c = matrix3(&rotation_covariance, "rotation_covariance")?;
        let a = euler_yxz_std_deg(&r, &c);
        let o = omega_phi_kappa_std_deg(&r, &c);
        Ok(([a.x, a.y, a.z], [o.x, o.y, o.z]))
    })
}

/// Register the class and functions of this file.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyPosePrior>()?;
    m.add_function(wrap_pyfunction!(angle_std_deg, m)?)?;
    Ok(())
}
