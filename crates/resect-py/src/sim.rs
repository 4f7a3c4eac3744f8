//! The scene simulators and accuracy metrics of resect_core.

use crate::convert::{
    array1, array_from_matrix3, array_from_points2, array_from_points3, matrix3, points3, to_py_err,
};
use crate::results::{float, int, PyCentralScene, PyRayScene};
use nalgebra::Vector3;
use numpy::{PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use resect_core::{metrics, sim, Pose};

/// The crane paper's protocol (Section V.A).
#[pyfunction]
#[pyo3(signature = (n, noise_px, coplanar, attitude_deg, seed))]
pub fn wang_zhao_scene(
    py: Python<'_>,
    n: usize,
    noise_px: f64,
    coplanar: bool,
    attitude_deg: Option<f64>,
    seed: u64,
) -> PyResult<PyCentralScene> {
    crate::errors::guard(|| {
        let s =
            sim::wang_zhao_scene(n, noise_px, coplanar, attitude_deg, seed).map_err(to_py_err)?;
        Ok(PyCentralScene {
            object_points: array_from_points3(py, &s.object_points).unbind(),
            image_points: array_from_points2(py, &s.pixels).unbind(),
            image_points_true: array_from_points2(py, &s.pixels_true).unbind(),
            fx: float(py, s.camera.fx),
            fy: float(py, s.camera.fy),
            cx: float(py, s.camera.cx),
            cy: float(py, s.camera.cy),
            width: int(py, s.image_size.0)?,
            height: int(py, s.image_size.1)?,
            r: array_from_matrix3(py, &s.pose_true.rotation).unbind(),
            t: array1(py, s.pose_true.translation.as_slice()).unbind(),
        })
    })
}

/// Chen & Chang's protocol (Section 5).
#[pyfunction]
#[pyo3(signature = (n_rays, w_deg, s_deg, depth, seed))]
pub fn chen_chang_scene(
    py: Python<'_>,
    n_rays: usize,
    w_deg: f64,
    s_deg: f64,
    depth: (f64, f64),
    seed: u64,
) -> PyResult<PyRayScene> {
    crate::errors::guard(|| {
        let s = sim::chen_chang_scene(n_rays, w_deg, s_deg, depth, seed).map_err(to_py_err)?;
        Ok(PyRayScene {
            object_points: array_from_points3(py, &s.object_points).unbind(),
            origins: array_from_points3(py, &s.rays.origins).unbind(),
            directions: array_from_points3(py, &s.rays.directions).unbind(),
            directions_true: array_from_points3(py, &s.rays_true.directions).unbind(),
            r: array_from_matrix3(py, &s.pose_true.rotation).unbind(),
            t: array1(py, s.pose_true.translation.as_slice()).unbind(),
        })
    })
}

fn pose_of(r: &PyReadonlyArray2<'_, f64>, t: &PyReadonlyArray1<'_, f64>) -> PyResult<Pose> {
    Ok(Pose::new(
        matrix3(r, "R")?,
        Vector3::from(crate::convert::vector::<3>(t, "t")?),
    ))
}

/// e_att of the crane paper (degrees).
#[pyfunction]
pub fn attitude_error_deg(
    r_true: PyReadonlyArray2<'_, f64>,
    r: PyReadonlyArray2<'_, f64>,
) -> PyResult<f64> {
    crate::errors::guard(|| {
        Ok(metrics::attitude_error_deg(
            &matrix3(&r_true, "R_true")?,
            &matrix3(&r, "R")?,
        ))
    })
}

/// Delta-phi of the crane paper's eq. 26 (degrees).
#[pyfunction]
pub fn delta_phi_deg(
    r_true: PyReadonlyArray2<'_, f64>,
    t_true: PyReadonlyArray1<'_, f64>,
    r: PyReadonlyArray2<'_, f64>,
    t: PyReadonlyArray1<'_, f64>,
) -> PyResult<f64> {
    crate::errors::guard(|| {
        Ok(metrics::delta_phi_deg(
            &pose_of(&r_true, &t_true)?,
            &pose_of(&r, &t)?,
        ))
    })
}

/// RMS point-to-ray distance (Chen & Chang eq. 18) of world points under a pose.
#[pyfunction]
pub fn point_to_ray_rms(
    r: PyReadonlyArray2<'_, f64>,
    t: PyReadonlyArray1<'_, f64>,
    object_points: PyReadonlyArray2<'_, f64>,
    origins: PyReadonlyArray2<'_, f64>,
    directions: PyReadonlyArray2<'_, f64>,
) -> PyResult<f64> {
    crate::errors::guard(|| {
        let rays = resect_core::camera::Rays::new(
            points3(&origins, "origins")?,
            points3(&directions, "directions")?,
        )
        .map_err(to_py_err)?;
        let pts = points3(&object_points, "object_points")?;
        if pts.len() != rays.len() {
            return Err(crate::errors::InputError::new_err(format!(
                "object_points has {} rows but there are {} rays",
                pts.len(),
                rays.len()
            )));
        }
        Ok(metrics::point_to_ray_rms(&pose_of(&r, &t)?, &pts, &rays))
    })
}

/// A frame of a simulated sequence: the true `R` (rows), `t`, the visible target points and their pixels.
type SequenceFrameRows = (Vec<[f64; 3]>, [f64; 3], Vec<usize>, Vec<[f64; 2]>);

/// A camera moving about a target, frame after frame (`sim::sequence::target_sequence`).
#[pyfunction]
#[allow(clippy::too_many_arguments)]
#[pyo3(signature = (target, frames, motion, noise_px, distance, max_tilt_deg, seed))]
pub fn target_sequence(
    target: numpy::PyReadonlyArray2<'_, f64>,
    frames: usize,
    motion: &str,
    noise_px: f64,
    distance: (f64, f64),
    max_tilt_deg: f64,
    seed: u64,
) -> PyResult<Vec<SequenceFrameRows>> {
    use resect_core::sim::sequence::{target_sequence as simulate, Motion, SequenceSpec};
    crate::errors::guard(|| {
        let points = crate::convert::points3(&target, "target")?;
        let motion = match motion {
            "smooth" => Motion::Smooth,
            _ => Motion::Jerky,
        };
        let spec = SequenceSpec {
            frames,
            motion,
            noise_px,
            distance,
            max_tilt_deg,
            seed,
        };
        Ok(simulate(&points, &spec)
            .into_iter()
            .map(|f| {
                let r = f.pose_true.rotation;
                let rows = (0..3).map(|i| [r[(i, 0)], r[(i, 1)], r[(i, 2)]]).collect();
                let t = f.pose_true.translation;
                let px = f.pixels.iter().map(|p| [p.x, p.y]).collect();
                (rows, [t.x, t.y, t.z], f.visible, px)
            })
            .collect())
    })
}

/// Register the functions of this file.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(wang_zhao_scene, m)?)?;
    m.add_function(wrap_pyfunction!(chen_chang_scene, m)?)?;
    m.add_function(wrap_pyfunction!(target_sequence, m)?)?;
    m.add_function(wrap_pyfunction!(attitude_error_deg, m)?)?;
    m.add_function(wrap_pyfunction!(delta_phi_deg, m)?)?;
    m.add_function(wrap_pyfunction!(point_to_ray_rms, m)?)?;
    Ok(())
}
