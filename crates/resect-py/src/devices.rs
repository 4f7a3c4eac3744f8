//! Ray maps, the simulated catadioptric device and stereo of resect_core (Chen & Chang 2004, Section 6).

use crate::convert::{
    array1, array_from_points2, array_from_points3, matrix3, points2, points3, to_py_err, vector,
};
use crate::results::PyTriangulationResult;
use nalgebra::Vector3;
use numpy::{PyReadonlyArray1, PyReadonlyArray2, ToPyArray};
use pyo3::prelude::*;
use resect_core::camera::catadioptric::{catadioptric_device_with_focal, CatadioptricDevice};
use resect_core::camera::{RayMap, Rays};
use resect_core::triangulation::stereo::{self, MatchingCurveOptions};
use resect_core::Pose;

type RayArrays<'py> = (
    Bound<'py, numpy::PyArray2<f64>>,
    Bound<'py, numpy::PyArray2<f64>>,
);

/// Pixels (N, 2) and distances (N,).
type Projected<'py> = (
    Bound<'py, numpy::PyArray2<f64>>,
    Bound<'py, numpy::PyArray1<f64>>,
);

fn pose_of(r: &PyReadonlyArray2<'_, f64>, t: &PyReadonlyArray1<'_, f64>) -> PyResult<Pose> {
    Ok(Pose::new(
        matrix3(r, "R")?,
        Vector3::from(vector::<3>(t, "t")?),
    ))
}

fn rays_of(o: &PyReadonlyArray2<'_, f64>, d: &PyReadonlyArray2<'_, f64>) -> PyResult<Rays> {
    Rays::new(points3(o, "origins")?, points3(d, "directions")?).map_err(to_py_err)
}

/// A two-surface ray map (built by the Python class resect.RayMap).
#[pyclass(name = "RayMap", module = "resect._resect", frozen)]
pub struct PyRayMap {
    inner: RayMap,
}

#[pymethods]
impl PyRayMap {
    #[new]
    fn new(
        grid_u: Vec<f64>,
        grid_v: Vec<f64>,
        inner: PyReadonlyArray2<'_, f64>,
        outer: PyReadonlyArray2<'_, f64>,
    ) -> PyResult<Self> {
        crate::errors::guard(|| {
            let map = RayMap::new(
                grid_u,
                grid_v,
                points3(&inner, "inner")?,
                points3(&outer, "outer")?,
            )
            .map_err(to_py_err)?;
            Ok(Self { inner: map })
        })
    }

    /// (origins, directions) of pixels (N, 2).
    fn rays<'py>(
        &self,
        py: Python<'py>,
        pixels: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<RayArrays<'py>> {
        crate::errors::guard(|| {
            let rays = self
                .inner
                .rays(&points2(&pixels, "pixels")?)
                .map_err(to_py_err)?;
            Ok((
                array_from_points3(py, &rays.origins),
                array_from_points3(py, &rays.directions),
            ))
        })
    }

    /// (pixels (N, 2), distances (N,)) of device-frame points: the pixel whose ray passes closest, NaN if none.
    fn project<'py>(
        &self,
        py: Python<'py>,
        points: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Projected<'py>> {
        crate::errors::guard(|| {
            let pts = points3(&points, "points")?;
            Ok(projected(py, &pts, |p| self.inner.project(p)))
        })
    }

    /// (u_min, u_max, v_min, v_max) of the calibrated grid.
    #[getter]
    fn domain(&self) -> (f64, f64, f64, f64) {
        let g = (self.inner.grid_pixels_u(), self.inner.grid_pixels_v());
        (g.0[0], g.0[g.0.len() - 1], g.1[0], g.1[g.1.len() - 1])
    }
}

/// (pixels, distances) of points through a device's `project` (NaN where it finds no pixel).
fn projected<'py, F>(
    py: Python<'py>,
    points: &[nalgebra::Vector3<f64>],
    project: F,
) -> Projected<'py>
where
    F: Fn(&nalgebra::Vector3<f64>) -> Option<(nalgebra::Vector2<f64>, f64)>,
{
    let found: Vec<_> = points.iter().map(project).collect();
    let px: Vec<_> = found
        .iter()
        .map(|f| f.map_or(nalgebra::Vector2::repeat(f64::NAN), |(p, _)| p))
        .collect();
    let d: Vec<f64> = found
        .iter()
        .map(|f| f.map_or(f64::NAN, |(_, d)| d))
        .collect();
    (array_from_points2(py, &px), array1(py, &d))
}

/// The simulated non-central catadioptric device (a pinhole camera looking at a spherical mirror).
#[pyclass(name = "CatadioptricDevice", module = "resect._resect", frozen)]
pub struct PyCatadioptric {
    inner: CatadioptricDevice,
}

#[pymethods]
impl PyCatadioptric {
    #[new]
    #[pyo3(signature = (focal_px = 500.0))]
    fn new(focal_px: f64) -> PyResult<Self> {
        crate::errors::guard(|| {
            if !(focal_px.is_finite() && focal_px > 0.0) {
                return Err(crate::errors::InputError::new_err(format!(
                    "focal_px must be a positive finite number, got {focal_px}"
                )));
            }
            Ok(Self {
                inner: catadioptric_device_with_focal(focal_px),
            })
        })
    }

    /// The exact rays (origins on the mirror, reflected directions) of pixels.
    fn true_rays<'py>(
        &self,
        py: Python<'py>,
        pixels: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<RayArrays<'py>> {
        crate::errors::guard(|| {
            let rays = self
                .inner
                .true_rays(&points2(&pixels, "pixels")?)
                .map_err(to_py_err)?;
            Ok((
                array_from_points3(py, &rays.origins),
                array_from_points3(py, &rays.directions),
            ))
        })
    }

    /// The calibration marks (inner, outer) of a grid of pixels (row-major, rows = len(vs)).
    fn calibration_marks<'py>(
        &self,
        py: Python<'py>,
        us: Vec<f64>,
        vs: Vec<f64>,
    ) -> PyResult<RayArrays<'py>> {
        crate::errors::guard(|| {
            let (inner, outer) = self.inner.calibration_marks(&us, &vs).map_err(to_py_err)?;
            Ok((
                array_from_points3(py, &inner),
                array_from_points3(py, &outer),
            ))
        })
    }

    /// (pixels (N, 2), distances (N,)) of device-frame points: the pixel whose true ray passes closest (exact
    /// projection through the mirror), NaN if none.
    fn project<'py>(
        &self,
        py: Python<'py>,
        points: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Projected<'py>> {
        crate::errors::guard(|| {
            let pts = points3(&points, "points")?;
            Ok(projected(py, &pts, |p| self.inner.project(p)))
        })
    }

    /// (u_min, u_max, v_min, v_max) of the pixels the device is used on.
    #[getter]
    fn domain(&self) -> (f64, f64, f64, f64) {
        let d = self.inner.domain;
        (d.u_min, d.u_max, d.v_min, d.v_max)
    }
}

/// Points of corresponding rays of two posed devices.
#[pyfunction]
#[allow(clippy::too_many_arguments)]
pub fn triangulate<'py>(
    py: Python<'py>,
    origins_a: PyReadonlyArray2<'py, f64>,
    directions_a: PyReadonlyArray2<'py, f64>,
    r_a: PyReadonlyArray2<'py, f64>,
    t_a: PyReadonlyArray1<'py, f64>,
    origins_b: PyReadonlyArray2<'py, f64>,
    directions_b: PyReadonlyArray2<'py, f64>,
    r_b: PyReadonlyArray2<'py, f64>,
    t_b: PyReadonlyArray1<'py, f64>,
) -> PyResult<PyTriangulationResult> {
    crate::errors::guard(|| {
        let (a, b) = (
            rays_of(&origins_a, &directions_a)?,
            rays_of(&origins_b, &directions_b)?,
        );
        let found = stereo::triangulate(&a, &pose_of(&r_a, &t_a)?, &b, &pose_of(&r_b, &t_b)?)
            .map_err(to_py_err)?;
        let pts: Vec<_> = found.iter().map(|t| t.point).collect();
        let res: Vec<_> = found
            .iter()
            .map(|t| nalgebra::Vector2::new(t.residuals[0], t.residuals[1]))
            .collect();
        let near_parallel: Vec<bool> = found.iter().map(|t| t.near_parallel).collect();
        let in_front: Vec<bool> = found.iter().map(|t| t.in_front).collect();
        Ok(PyTriangulationResult {
            points: array_from_points3(py, &pts).unbind(),
            residuals: array_from_points2(py, &res).unbind(),
            near_parallel: near_parallel.to_pyarray(py).unbind(),
            in_front: in_front.to_pyarray(py).unbind(),
        })
    })
}

/// The matching curve (M, 2) in device B (a ray map posed by R_b, t_b) of a world ray.
#[pyfunction]
#[allow(clippy::too_many_arguments)]
pub fn matching_curve<'py>(
    py: Python<'py>,
    origin: PyReadonlyArray1<'py, f64>,
    direction: PyReadonlyArray1<'py, f64>,
    device_b: PyRef<'py, PyRayMap>,
    r_b: PyReadonlyArray2<'py, f64>,
    t_b: PyReadonlyArray1<'py, f64>,
    depth_min: f64,
    depth_max: f64,
    samples: usize,
    tolerance: f64,
) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
    crate::errors::guard(|| {
        let ray = (
            Vector3::from(vector::<3>(&origin, "origin")?),
            Vector3::from(vector::<3>(&direction, "direction")?),
        );
        let opts = MatchingCurveOptions {
            depth_min,
            depth_max,
            samples,
            tolerance,
        };
        let curve = stereo::matching_curve(ray, &device_b.inner, &pose_of(&r_b, &t_b)?, &opts)
            .map_err(to_py_err)?;
        Ok(array_from_points2(py, &curve))
    })
}

/// Register the classes and functions of this file.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyRayMap>()?;
    m.add_class::<PyCatadioptric>()?;
    m.add_function(wrap_pyfunction!(triangulate, m)?)?;
    m.add_function(wrap_pyfunction!(matching_curve, m)?)?;
    Ok(())
}
