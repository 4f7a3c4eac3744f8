//! Camera models and rigs of resect_core::camera.

use crate::convert::{array_from_points3, matrix3, points2, points3, to_py_err, vector};
use crate::errors::InputError;
use nalgebra::{Vector2, Vector3};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use resect_core::camera::{self as core, CameraModel};
use resect_core::Pose;

/// Ray origins and directions as two (N, 3) arrays.
type RayArrays<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>);

fn image_size(width: Option<u32>, height: Option<u32>) -> PyResult<Option<core::ImageSize>> {
    match (width, height) {
        (Some(width), Some(height)) => Ok(Some(core::ImageSize { width, height })),
        (None, None) => Ok(None),
        _ => Err(InputError::new_err(
            "give both width and height, or neither",
        )),
    }
}

/// A central camera model (built by the Python class resect.Camera).
#[pyclass(name = "Camera", module = "resect._resect", frozen)]
#[derive(Clone)]
pub struct PyCamera {
    pub inner: core::Camera,
}

#[pymethods]
impl PyCamera {
    /// A camera of a registered model (`CAMERA_MODELS`) from its parameters in the order of
    /// `model_params(model)` (pixels in our convention), with an optional image size.
    #[staticmethod]
    #[pyo3(signature = (model, params, width=None, height=None))]
    fn from_params(
        model: &str,
        params: Vec<f64>,
        width: Option<u32>,
        height: Option<u32>,
    ) -> PyResult<Self> {
        crate::errors::guard(|| {
            let size = image_size(width, height)?;
            Ok(Self {
                inner: core::Camera::from_params(model, &params, size).map_err(to_py_err)?,
            })
        })
    }

    /// The parameter names of a registered model, in order.
    #[staticmethod]
    fn model_params(model: &str) -> PyResult<Vec<&'static str>> {
        Ok(core::model_info(model).map_err(to_py_err)?.params.to_vec())
    }

    /// A camera of a registered model with the model's example calibration (no image size unless it is the
    /// model's own).
    #[staticmethod]
    fn example(model: &str) -> PyResult<Self> {
        let info = core::model_info(model).map_err(to_py_err)?;
        Ok(Self {
            inner: core::Camera::from_params(info.name, info.example, None).map_err(to_py_err)?,
        })
    }

    #[staticmethod]
    fn colmap(model: &str, params: Vec<f64>, width: u32, height: u32) -> PyResult<Self> {
        crate::errors::guard(|| {
            Ok(Self {
                inner: core::Camera::colmap(model, &params, width, height).map_err(to_py_err)?,
            })
        })
    }

    /// COLMAP's model name and parameters of this camera, or None when COLMAP has no such model.
    fn to_colmap(&self) -> Option<(&'static str, Vec<f64>)> {
        self.inner.to_colmap()
    }

    #[getter]
    fn model(&self) -> &'static str {
        self.inner.model_name()
    }

    #[getter]
    fn params(&self) -> Vec<f64> {
        self.inner.params()
    }

    #[getter]
    fn param_names(&self) -> Vec<&'static str> {
        self.inner.param_names().to_vec()
    }

    #[getter]
    fn width(&self) -> Option<u32> {
        self.inner.image_size().map(|s| s.width)
    }

    #[getter]
    fn height(&self) -> Option<u32> {
        self.inner.image_size().map(|s| s.height)
    }

    /// Pixels (N, 2) of camera-frame points (N, 3); NaN rows where the model cannot image the point.
    fn project<'py>(
        &self,
        py: Python<'py>,
        points: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        crate::errors::guard(|| {
            let pts = points3(&points, "points_cam")?;
            let flat: Vec<f64> = pts
                .iter()
                .flat_map(|p| {
                    self.inner
                        .project(p)
                        .map_or([f64::NAN, f64::NAN], |q| [q.x, q.y])
                })
                .collect();
            Ok(Array2::from_shape_vec((pts.len(), 2), flat)
                .expect("shape matches")
                .into_pyarray(py))
        })
    }

    /// Unit bearings (N, 3) of pixels (N, 2).
    fn unproject<'py>(
        &self,
        py: Python<'py>,
        pixels: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        crate::errors::guard(|| {
            let px = points2(&pixels, "pixels")?;
            let bearings = unproject_all(&self.inner, &px)?;
            Ok(array_from_points3(py, &bearings))
        })
    }

    fn __repr__(&self) -> String {
        format!(
            "Camera({}, {:?})",
            self.inner.model_name(),
            self.inner.params()
        )
    }
}

/// Bearings of every pixel, or an InputError naming the first pixel that cannot be undistorted.
pub fn unproject_all(
    camera: &core::Camera,
    pixels: &[Vector2<f64>],
) -> PyResult<Vec<Vector3<f64>>> {
    try_unproject_all(camera, pixels).map_err(InputError::new_err)
}

/// The rays' directions of every pixel ([`core::Camera::directions_all`]), or an InputError naming the first pixel
/// that cannot be undistorted.
pub fn directions_all(
    camera: &core::Camera,
    pixels: &[Vector2<f64>],
) -> PyResult<Vec<Vector3<f64>>> {
    try_directions_all(camera, pixels).map_err(InputError::new_err)
}

/// [`directions_all`] with the message alone (no GIL needed).
pub fn try_directions_all(
    camera: &core::Camera,
    pixels: &[Vector2<f64>],
) -> Result<Vec<Vector3<f64>>, String> {
    camera
        .directions_all(pixels)
        .map_err(|(i, e)| undistortion_message(pixels, i, e))
}

/// Bearings of every pixel, or the message naming the first pixel that cannot be undistorted (no GIL needed).
pub fn try_unproject_all(
    camera: &core::Camera,
    pixels: &[Vector2<f64>],
) -> Result<Vec<Vector3<f64>>, String> {
    camera
        .unproject_all(pixels)
        .map_err(|(i, e)| undistortion_message(pixels, i, e))
}

/// The message for pixel `i`, which the camera cannot turn into a bearing.
fn undistortion_message(pixels: &[Vector2<f64>], i: usize, e: core::UnprojectError) -> String {
    let p = pixels[i];
    format!(
        "pixel {i} ({}, {}) cannot be turned into a bearing ({e:?}): the distortion model is not invertible \
         there; check the calibration or drop the point",
        p.x, p.y
    )
}

/// A rig of central cameras (built by the Python class resect.Rig).
#[pyclass(name = "Rig", module = "resect._resect", frozen)]
pub struct PyRig {
    inner: core::Rig,
}

#[pymethods]
impl PyRig {
    #[new]
    fn new(
        cameras: Vec<PyRef<'_, PyCamera>>,
        rotations: Vec<PyReadonlyArray2<'_, f64>>,
        translations: Vec<PyReadonlyArray1<'_, f64>>,
    ) -> PyResult<Self> {
        crate::errors::guard(|| {
            if rotations.len() != translations.len() {
                return Err(InputError::new_err("one rotation per translation"));
            }
            let poses = rotations
                .iter()
                .zip(&translations)
                .map(|(r, t)| {
                    Ok(Pose::new(
                        matrix3(r, "R")?,
                        Vector3::from(vector::<3>(t, "t")?),
                    ))
                })
                .collect::<PyResult<Vec<_>>>()?;
            let cams = cameras.iter().map(|c| c.inner).collect();
            Ok(Self {
                inner: core::Rig::new(cams, poses).map_err(to_py_err)?,
            })
        })
    }

    /// (origins, directions) in the rig frame of pixels of one camera.
    fn rays<'py>(
        &self,
        py: Python<'py>,
        camera_index: usize,
        pixels: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<RayArrays<'py>> {
        crate::errors::guard(|| {
            let rays = self
                .inner
                .rays(camera_index, &points2(&pixels, "pixels")?)
                .map_err(to_py_err)?;
            Ok((
                array_from_points3(py, &rays.origins),
                array_from_points3(py, &rays.directions),
            ))
        })
    }
}

/// Validated rays: (origins, unit directions).
#[pyfunction]
pub fn validate_rays<'py>(
    py: Python<'py>,
    origins: PyReadonlyArray2<'py, f64>,
    directions: PyReadonlyArray2<'py, f64>,
) -> PyResult<RayArrays<'py>> {
    crate::errors::guard(|| {
        let rays = core::Rays::new(
            points3(&origins, "origins")?,
            points3(&directions, "directions")?,
        )
        .map_err(to_py_err)?;
        Ok((
            array_from_points3(py, &rays.origins),
            array_from_points3(py, &rays.directions),
        ))
    })
}

/// Register the classes and functions of this file.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyCamera>()?;
    let models: Vec<&str> = core::MODELS.iter().map(|m| m.name).collect();
    m.add("CAMERA_MODELS", pyo3::types::PyTuple::new(m.py(), models)?)?;
    let colmap: Vec<&str> = core::COLMAP_MODELS.iter().map(|(name, _)| *name).collect();
    m.add("COLMAP_MODELS", pyo3::types::PyTuple::new(m.py(), colmap)?)?;
    m.add_class::<PyRig>()?;
    m.add_function(wrap_pyfunction!(validate_rays, m)?)?;
    Ok(())
}
