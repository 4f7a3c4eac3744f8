//! The results the binding hands to Python: frozen classes with named, read-only fields.
//!
//! Every field is a Python object made once, when the result is built, so that Python reads it as a struct
//! member (no getter call, no conversion per read): the Python layer copies a result into its own types
//! (`resect.IntersectedPoint`, ...) field by field, at the cost of a slot read each. Poses are the exception:
//! the binding makes them as `resect.Pose` objects at once ([`new_pose`]), for P3P's sake.

use crate::convert::{array1, array_from_matrix3};
use numpy::{PyArray1, PyArray2, ToPyArray};
use pyo3::intern;
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyList, PyString, PyTuple, PyType};
use pyo3::BoundObject;
use resect_core::Pose;

/// `object.__new__` and `resect.Pose`, looked up once.
static OBJECT_NEW: PyOnceLock<Py<PyAny>> = PyOnceLock::new();
static POSE_TYPE: PyOnceLock<Py<PyType>> = PyOnceLock::new();

/// What a solver reports beside its pose; `Default` is a raw pose (nothing reported, zero iterations,
/// converged, not ambiguous, a fit not judged).
pub struct Reported<'a, 'py> {
    pub cost: Option<f64>,
    pub rms: Option<f64>,
    pub residuals: Option<&'a [f64]>,
    pub iterations: usize,
    pub converged: bool,
    pub ambiguous: bool,
    pub fit_ok: bool,
    pub warnings: Option<&'a [String]>,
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
            fit_ok: true,
            warnings: None,
            stats: None,
            covariance: None,
            inliers: None,
        }
    }
}

impl Reported<'_, '_> {
    /// Nothing is reported beside the pose (the values `resect.Pose` holds for a raw pose).
    fn is_raw(&self) -> bool {
        self.cost.is_none()
            && self.rms.is_none()
            && self.residuals.is_none()
            && self.iterations == 0
            && self.converged
            && !self.ambiguous
            && self.fit_ok
            && self.warnings.is_none()
            && self.stats.is_none()
            && self.covariance.is_none()
            && self.inliers.is_none()
    }
}

fn optional<'py, T: IntoPyObject<'py>>(py: Python<'py>, v: Option<T>) -> PyResult<Py<PyAny>> {
    Ok(match v {
        Some(v) => v.into_pyobject(py).map_err(Into::into)?.into_any().unbind(),
        None => py.None(),
    })
}

/// The one way the binding makes a `resect.Pose` of a pose a solver found: the rotation and translation as new
/// arrays and the method's name in the pose's slots, and what the solver reports (`r`) in its other attributes. A
/// raw pose (P3P's) is left with the class's values for them, so it costs three stores.
pub fn new_pose<'py>(
    py: Python<'py>,
    pose: &Pose,
    method: &Bound<'py, PyString>,
    r: Reported<'_, 'py>,
) -> PyResult<Py<PyAny>> {
    let ty = POSE_TYPE.import(py, "resect.pose", "Pose")?;
    let new = OBJECT_NEW.get_or_try_init(py, || {
        py.get_type::<PyAny>().getattr("__new__").map(Bound::unbind)
    })?;
    let obj = new.bind(py).call1((ty,))?;
    obj.setattr(intern!(py, "R"), array_from_matrix3(py, &pose.rotation))?;
    obj.setattr(intern!(py, "t"), array1(py, pose.translation.as_slice()))?;
    obj.setattr(intern!(py, "method"), method)?;
    if !r.is_raw() {
        obj.setattr(intern!(py, "cost"), optional(py, r.cost)?)?;
        obj.setattr(intern!(py, "rms"), optional(py, r.rms)?)?;
        obj.setattr(
            intern!(py, "residuals"),
            optional(py, r.residuals.map(|v| array1(py, v)))?,
        )?;
        obj.setattr(intern!(py, "iterations"), r.iterations)?;
        obj.setattr(intern!(py, "converged"), r.converged)?;
        obj.setattr(intern!(py, "ambiguous"), r.ambiguous)?;
        obj.setattr(intern!(py, "fit_ok"), r.fit_ok)?;
        if let Some(w) = r.warnings {
            obj.setattr(intern!(py, "warnings"), PyTuple::new(py, w)?)?;
        }
        obj.setattr(
            intern!(py, "inliers"),
            optional(py, r.inliers.map(|v| v.to_pyarray(py)))?,
        )?;
        obj.setattr(intern!(py, "stats"), optional(py, r.stats)?)?;
        obj.setattr(intern!(py, "covariance"), optional(py, r.covariance)?)?;
    }
    Ok(obj.unbind())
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
    pub fit_ok: Py<PyArray1<bool>>,
    #[pyo3(get)]
    pub warnings: Py<PyList>,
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
    m.add_class::<PyCentralScene>()?;
    m.add_class::<PyRayScene>()?;
    m.add_class::<PyIntersectionResult>()?;
    m.add_class::<PyTriangulationResult>()?;
    m.add_class::<PyBatchColumns>()?;
    Ok(())
}
