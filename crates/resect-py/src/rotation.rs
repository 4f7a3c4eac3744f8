//! Rotation conversions of resect_core::pose.

use crate::convert::{array1, array_from_matrix3, matrix3, vector};
use nalgebra::Vector3;
use numpy::{PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use resect_core::pose;

/// Rotation matrix of a unit quaternion (w, x, y, z), Hamilton convention.
#[pyfunction]
pub fn matrix_from_quaternion<'py>(
    py: Python<'py>,
    q: PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    crate::errors::guard(|| {
        Ok(array_from_matrix3(
            py,
            &pose::matrix_from_quaternion(vector::<4>(&q, "q")?),
        ))
    })
}

/// Unit quaternion (w, x, y, z), w >= 0, of a rotation matrix.
#[pyfunction]
pub fn quaternion_from_matrix<'py>(
    py: Python<'py>,
    r: PyReadonlyArray2<'py, f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    crate::errors::guard(|| {
        Ok(array1(
            py,
            &pose::quaternion_from_matrix(&matrix3(&r, "R")?),
        ))
    })
}

/// Rotation matrix of a rotation vector (OpenCV rvec).
#[pyfunction]
pub fn matrix_from_rvec<'py>(
    py: Python<'py>,
    v: PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    crate::errors::guard(|| {
        let v = vector::<3>(&v, "rvec")?;
        Ok(array_from_matrix3(
            py,
            &pose::matrix_from_rvec(&Vector3::from(v)),
        ))
    })
}

/// Rotation vector of a rotation matrix.
#[pyfunction]
pub fn rvec_from_matrix<'py>(
    py: Python<'py>,
    r: PyReadonlyArray2<'py, f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    crate::errors::guard(|| {
        Ok(array1(
            py,
            pose::rvec_from_matrix(&matrix3(&r, "R")?).as_slice(),
        ))
    })
}

/// The crane paper's eq. 7 (radians): R = R_gamma R_beta R_alpha.
#[pyfunction]
pub fn matrix_from_euler_yxz<'py>(
    py: Python<'py>,
    a: PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    crate::errors::guard(|| {
        Ok(array_from_matrix3(
            py,
            &pose::matrix_from_euler_yxz(vector::<3>(&a, "angles")?),
        ))
    })
}

/// The crane paper's eq. 9 (radians): alpha, beta, gamma of a rotation matrix.
#[pyfunction]
pub fn euler_yxz_from_matrix<'py>(
    py: Python<'py>,
    r: PyReadonlyArray2<'py, f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    crate::errors::guard(|| Ok(array1(py, &pose::euler_yxz_from_matrix(&matrix3(&r, "R")?))))
}

/// Omega, phi, kappa (radians) to M = R_kappa R_phi R_omega.
#[pyfunction]
pub fn matrix_from_omega_phi_kappa<'py>(
    py: Python<'py>,
    a: PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    crate::errors::guard(|| {
        Ok(array_from_matrix3(
            py,
            &pose::matrix_from_omega_phi_kappa(vector::<3>(&a, "angles")?),
        ))
    })
}

/// Omega, phi, kappa (radians) of a rotation matrix.
#[pyfunction]
pub fn omega_phi_kappa_from_matrix<'py>(
    py: Python<'py>,
    r: PyReadonlyArray2<'py, f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    crate::errors::guard(|| {
        Ok(array1(
            py,
            &pose::omega_phi_kappa_from_matrix(&matrix3(&r, "R")?),
        ))
    })
}

/// diag(1, -1, -1) R: our rotation <-> the photogrammetric one.
#[pyfunction]
pub fn photo_from_cv<'py>(
    py: Python<'py>,
    r: PyReadonlyArray2<'py, f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    crate::errors::guard(|| {
        Ok(array_from_matrix3(
            py,
            &pose::photo_from_cv(&matrix3(&r, "R")?),
        ))
    })
}

/// Geodesic angle (radians) between two rotations.
#[pyfunction]
pub fn rotation_angle(a: PyReadonlyArray2<'_, f64>, b: PyReadonlyArray2<'_, f64>) -> PyResult<f64> {
    crate::errors::guard(|| {
        Ok(pose::rotation_angle(
            &matrix3(&a, "R_a")?,
            &matrix3(&b, "R_b")?,
        ))
    })
}

/// Register the functions of this file.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(matrix_from_quaternion, m)?)?;
    m.add_function(wrap_pyfunction!(quaternion_from_matrix, m)?)?;
    m.add_function(wrap_pyfunction!(matrix_from_rvec, m)?)?;
    m.add_function(wrap_pyfunction!(rvec_from_matrix, m)?)?;
    m.add_function(wrap_pyfunction!(matrix_from_euler_yxz, m)?)?;
    m.add_function(wrap_pyfunction!(euler_yxz_from_matrix, m)?)?;
    m.add_function(wrap_pyfunction!(matrix_from_omega_phi_kappa, m)?)?;
    m.add_function(wrap_pyfunction!(omega_phi_kappa_from_matrix, m)?)?;
    m.add_function(wrap_pyfunction!(photo_from_cv, m)?)?;
    m.add_function(wrap_pyfunction!(rotation_angle, m)?)?;
    Ok(())
}
