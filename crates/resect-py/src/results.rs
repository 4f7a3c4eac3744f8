//! The results the binding hands to Python: frozen classes with named, read-only fields.
//!
//! Every field is a Python object made once, when the result is built, so that Python reads it as a struct
//! member (no getter call, no conversion per read): the Python layer copies a result into its own types
//! (`resect.Pose`, `resect.IntersectedPoint`, ...) field by field, at the cost of a slot read each.

use crate::convert::{array1, array_from_matrix3};
use numpy::{PyArray1, PyArray2, ToPyArray};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyList, PyString};
use pyo3::BoundObject;
use resect_core::Pose;

/// A pose a solver found, world -> camera (or device), with what the solver reports: `cost`, `rms`,
/// `residuals`, `stats`, `covariance` (6 x 6, rotation increment then centre) and `inliers` are None where the
/// solver does not provide them.
#[pyclass(name = "PoseResult", module = "resect._resect", frozen)]
pub struct PyPoseResult {
    /// The rotation (3, 3).
    #[pyo3(get, name = "R")]
    r: Py<PyArray2<f64>>,
    /// The translation (3,).
    #[pyo3(get)]
    t: Py<PyArray1<f64>>,
    /// The final cost (float or None).
    #[pyo3(get)]
    cost: Py<PyAny>,
    /// The RMS residual (float or None).
    #[pyo3(get)]
    rms: Py<PyAny>,
    /// The residual of each point (array or None).
    #[pyo3(get)]
    residuals: Py<PyAny>,
    /// The iterations of the refinement (int).
    #[pyo3(get)]
    iterations: Py<PyAny>,
    /// Whether the refinement converged (bool).
    #[pyo3(get)]
    converged: Py<PyBool>,
    /// Whether another pose explains the data about as well (bool).
    #[pyo3(get)]
    ambiguous: Py<PyBool>,
    /// The name of the method that found the pose.
    #[pyo3(get)]
    method: Py<PyString>,
    /// The method's reported quantities (dict or None).
    #[pyo3(get)]
    stats: Py<PyAny>,
    /// The first-order covariance (6, 6) or None.
    #[pyo3(get)]
    covariance: Py<PyAny>,
    /// The inlier mask of a robust method (bool array or None).
    #[pyo3(get)]
    inliers: Py<PyAny>,
}

/// What a solver reports beside its pose; `Default` is a raw pose (nothing reported, zero iterations,
/// converged, not ambiguous).
pub struct Reported<'a, 'py> {
    pub cost: Option<f64>,
    pub rms: Option<f64>,
    pub residuals: Option<&'a [f64]>,
    pub iterations: usize,
    pub converged: bool,
    pub ambiguous: bool,
    pub stats: Option<Bound<'py, PyDict>>,
    pub covariance: Option<Bound<'py, PyArray2<f64>>>,
    pub inliers: Option<&'a [bool]>,
}

impl Default for Reported<'_, '_> {
    fn default() -> Self {
        Self {
            cost: None,
            rms: None,
            residuals: None,
            iterations: 0,
            converged: true,
            ambiguous: false,
            stats: None,
            covariance: None,
            inliers: None,
        }
    }
}

fn optional<'py, T: IntoPyObject<'py>>(py: Python<'py>, v: Option<T>) -> PyResult<Py<PyAny>> {
    Ok(match v {
        Some(v) => v.into_pyobject(py).map_err(Into::into)?.into_any().unbind(),
        None => py.None(),
    })
}

impl PyPoseResult {
    /// A result of `pose` found by `method`.
    pub fn new<'py>(
        py: Python<'py>,
        pose: &Pose,
        method: &Bound<'py, PyString>,
        r: Reported<'_, 'py>,
    ) -> PyResult<Self> {
        Ok(Self {
            r: array_from_matrix3(py, &pose.rotation).unbind(),
            t: array1(py, pose.translation.as_slice()).unbind(),
            cost: optional(py, r.cost)?,
            rms: optional(py, r.rms)?,
            residuals: optional(py, r.residuals.map(|v| array1(py, v)))?,
            iterations: r.iterations.into_pyobject(py)?.into_any().unbind(),
            converged: PyBool::new(py, r.converged).to_owned().unbind(),
            ambiguous: PyBool::new(py, r.ambiguous).to_owned().unbind(),
            method: method.clone().unbind(),
            stats: optional(py, r.stats)?,
            covariance: optional(py, r.covariance)?,
            inliers: optional(py, r.inliers.map(|v| v.to_pyarray(py)))?,
        })
    }
}

/// Every field of a result at once, in the order of `resect.Pose`'s slots.
type PoseFields = (
    Py<PyArray2<f64>>,
    Py<PyArray1<f64>>,
    Py<PyAny>,
    Py<PyAny>,
    Py<PyAny>,
    Py<PyAny>,
    Py<PyBool>,
    Py<PyBool>,
    Py<PyString>,
    Py<PyAny>,
    Py<PyAny>,
    Py<PyAny>,
);

#[pymethods]
impl PyPoseResult {
    /// `(R, t, cost, rms, residuals, iterations, converged, ambiguous, method, inliers, stats, covariance)`: one
    /// call instead of twelve attribute reads, for `Pose._from_result`.
    fn fields(&self, py: Python<'_>) -> PoseFields {
        (
            self.r.clone_ref(py),
            self.t.clone_ref(py),
            self.cost.clone_ref(py),
            self.rms.clone_ref(py),
            self.residuals.clone_ref(py),
            self.iterations.clone_ref(py),
            self.converged.clone_ref(py),
            self.ambiguous.clone_ref(py),
            self.method.clone_ref(py),
            self.inliers.clone_ref(py),
            self.stats.clone_ref(py),
            self.covariance.clone_ref(py),
        )
    }
}

/// A simulated central scene (the crane paper's protocol): object points (N, 3), their noisy and exact pixels
/// (N, 2), the pinhole camera and image size, the true pose.
#[pyclass(name = "CentralScene", module = "resect._resect", frozen)]
pub struct PyCentralScene {
    #[pyo3(get)]
    pub object_points: Py<PyArray2<f64>>,
    #[pyo3(get)]
    pub image_points: Py<PyArray2<f64>>,
    #[pyo3(get)]
    pub image_points_true: Py<PyArray2<f64>>,
    #[pyo3(get)]
    pub fx: Py<PyAny>,
    #[pyo3(get)]
    pub fy: Py<PyAny>,
    #[pyo3(get)]
    pub cx: Py<PyAny>,
    #[pyo3(get)]
    pub cy: Py<PyAny>,
    #[pyo3(get)]
    pub width: Py<PyAny>,
    #[pyo3(get)]
    pub height: Py<PyAny>,
    #[pyo3(get, name = "R")]
    pub r: Py<PyArray2<f64>>,
    #[pyo3(get)]
    pub t: Py<PyArray1<f64>>,
}

/// A simulated generalized scene (Chen & Chang's protocol): object points (N, 3), the rays' origins and noisy
/// and exact directions (N, 3), the true pose.
#[pyclass(name = "RayScene", module = "resect._resect", frozen)]
pub struct PyRayScene {
    #[pyo3(get)]
    pub object_points: Py<PyArray2<f64>>,
    #[pyo3(get)]
    pub origins: Py<PyArray2<f64>>,
    #[pyo3(get)]
    pub directions: Py<PyArray2<f64>>,
    #[pyo3(get)]
    pub directions_true: Py<PyArray2<f64>>,
    #[pyo3(get, name = "R")]
    pub r: Py<PyArray2<f64>>,
    #[pyo3(get)]
    pub t: Py<PyArray1<f64>>,
}

/// A point intersected from two or more images: the point (3,) and its covariance (3, 3), per image the
/// residuals (m, 2), the test statistics and outlier flags (m,), the test's degrees of freedom, the redundancy
/// and the chi-square of the used images.
#[pyclass(name = "IntersectionResult", module = "resect._resect", frozen)]
pub struct PyIntersectionResult {
    #[pyo3(get)]
    pub point: Py<PyArray1<f64>>,
    #[pyo3(get)]
    pub covariance: Py<PyArray2<f64>>,
    #[pyo3(get)]
    pub residuals: Py<PyArray2<f64>>,
    #[pyo3(get)]
    pub statistics: Py<PyArray1<f64>>,
    #[pyo3(get)]
    pub test_dof: Py<PyList>,
    #[pyo3(get)]
    pub outlier: Py<PyArray1<bool>>,
    #[pyo3(get)]
    pub redundancy: Py<PyAny>,
    #[pyo3(get)]
    pub chi_square: Py<PyAny>,
}

/// Points of corresponding rays of two posed devices: points (N, 3), residuals (N, 2: distance to each ray),
/// near_parallel and in_front flags (N,).
#[pyclass(name = "TriangulationResult", module = "resect._resect", frozen)]
pub struct PyTriangulationResult {
    #[pyo3(get)]
    pub points: Py<PyArray2<f64>>,
    #[pyo3(get)]
    pub residuals: Py<PyArray2<f64>>,
    #[pyo3(get)]
    pub near_parallel: Py<PyArray1<bool>>,
    #[pyo3(get)]
    pub in_front: Py<PyArray1<bool>>,
}

/// The columns of a solved batch, one entry per problem (see the Python `resect.BatchResult`).
#[pyclass(name = "BatchColumns", module = "resect._resect", frozen)]
pub struct PyBatchColumns {
    #[pyo3(get)]
    pub quaternion: Py<PyArray2<f64>>,
    #[pyo3(get)]
    pub translation: Py<PyArray2<f64>>,
    #[pyo3(get)]
    pub center: Py<PyArray2<f64>>,
    #[pyo3(get)]
    pub rms: Py<PyArray1<f64>>,
    #[pyo3(get)]
    pub cost: Py<PyArray1<f64>>,
    #[pyo3(get)]
    pub num_points: Py<PyArray1<i64>>,
    #[pyo3(get)]
    pub num_inliers: Py<PyArray1<i64>>,
    #[pyo3(get)]
    pub converged: Py<PyArray1<bool>>,
    #[pyo3(get)]
    pub ambiguous: Py<PyArray1<bool>>,
    #[pyo3(get)]
    pub error: Py<PyList>,
}

/// A float as a Python object.
pub fn float(py: Python<'_>, v: f64) -> Py<PyAny> {
    pyo3::types::PyFloat::new(py, v).into_any().unbind()
}

/// An integer as a Python object.
pub fn int<'py, T: IntoPyObject<'py>>(py: Python<'py>, v: T) -> PyResult<Py<PyAny>> {
    Ok(v.into_pyobject(py).map_err(Into::into)?.into_any().unbind())
}

/// Register the classes of this file.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyPoseResult>()?;
    m.add_class::<PyCentralScene>()?;
    m.add_class::<PyRayScene>()?;
    m.add_class::<PyIntersectionResult>()?;
    m.add_class::<PyTriangulationResult>()?;
    m.add_class::<PyBatchColumns>()?;
    Ok(())
}
