//! The minimal solvers beyond P3P, each on exactly its number of correspondences, returning every real solution
//! as raw poses (with the focal length or scale they estimate): the 1D radial camera, the focal length (and the
//! division distortion), the upright (known gravity) solvers, central and generalized, and the solvers with lines.

use crate::convert::wrong_shape;
use crate::errors::InputError;
use crate::minimal::{float_array, rows};
use crate::results::{new_pose, Reported};
use nalgebra::{Vector2, Vector3};
use pyo3::intern;
use pyo3::prelude::*;
use resect_core::gpnp::{gp3p::gp3p, gp4ps::gp4ps, ugp2p::ugp2p, ugp3ps::ugp3ps};
use resect_core::pnp::{
    p1p2ll::p1p2ll, p2p1ll::p2p1ll, p3ll::p3ll, p4pf::p4pf, p5p_radial::p5p_radial, p5pfr,
    p6lp::p6lp, up1p2pl::up1p2pl, up2p::up2p, up4pl::up4pl,
};
use resect_core::Pose;

/// Exactly `N` rows of a float64 (M, C) array.
fn exactly<const N: usize, const C: usize>(
    a: &Bound<'_, PyAny>,
    name: &str,
    solver: &str,
) -> PyResult<[[f64; C]; N]> {
    let r = rows::<C>(float_array(a, name)?, name)?;
    <[[f64; C]; N]>::try_from(r).map_err(|r: Vec<[f64; C]>| {
        InputError::new_err(format!(
            "{solver} takes exactly {N} rows of {name}, got {}",
            r.len()
        ))
    })
}

fn points<const N: usize>(
    a: &Bound<'_, PyAny>,
    name: &str,
    solver: &str,
) -> PyResult<[Vector3<f64>; N]> {
    Ok(exactly::<N, 3>(a, name, solver)?.map(Vector3::from))
}

fn pixels<const N: usize>(
    a: &Bound<'_, PyAny>,
    name: &str,
    solver: &str,
) -> PyResult<[Vector2<f64>; N]> {
    Ok(exactly::<N, 2>(a, name, solver)?.map(Vector2::from))
}

/// A finite 3-vector (a gravity direction).
fn direction(v: [f64; 3], name: &str) -> PyResult<Vector3<f64>> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(Vector3::from(v))
    } else {
        Err(wrong_shape(name, &[3], "3 finite values"))
    }
}

fn raw(
    py: Python<'_>,
    poses: &[Pose],
    name: &Bound<'_, pyo3::types::PyString>,
) -> PyResult<Vec<Py<PyAny>>> {
    poses
        .iter()
        .map(|p| new_pose(py, p, name, Reported::default()))
        .collect()
}

/// The 1D radial camera of 5 points and their pixels about the distortion centre (t_z is 0: undefined).
#[pyfunction]
#[pyo3(name = "p5p_radial")]
pub fn p5p_radial_py<'py>(
    py: Python<'py>,
    object_points: &Bound<'py, PyAny>,
    image_points: &Bound<'py, PyAny>,
) -> PyResult<Vec<Py<PyAny>>> {
    crate::errors::guard(|| {
        let x = points::<5>(object_points, "object_points", "p5p_radial")?;
        let u = pixels::<5>(image_points, "image_points", "p5p_radial")?;
        raw(py, &p5p_radial(&x, &u), intern!(py, "p5p_radial"))
    })
}

/// The poses with the focal length (and the division coefficient with `radial`) of 5 points and their pixels
/// about the principal point: `(pose, focal, k)`.
#[pyfunction]
#[pyo3(name = "p5pfr", signature = (object_points, image_points, radial=true))]
pub fn p5pfr_py<'py>(
    py: Python<'py>,
    object_points: &Bound<'py, PyAny>,
    image_points: &Bound<'py, PyAny>,
    radial: bool,
) -> PyResult<Vec<(Py<PyAny>, f64, f64)>> {
    crate::errors::guard(|| {
        let name = if radial { "p5pfr" } else { "p5pf" };
        let x = points::<5>(object_points, "object_points", name)?;
        let u = pixels::<5>(image_points, "image_points", name)?;
        let found = if radial {
            p5pfr::p5pfr(&x, &u)
        } else {
            p5pfr::p5pf(&x, &u)
        };
        let method = pyo3::types::PyString::new(py, name);
        found
            .iter()
            .map(|s| {
                Ok((
                    new_pose(py, &s.pose, &method, Reported::default())?,
                    s.focal,
                    s.division,
                ))
            })
            .collect()
    })
}

/// The upright poses of 2 points and their bearings with gravity known in the camera and the world.
#[pyfunction]
#[pyo3(name = "up2p")]
pub fn up2p_py<'py>(
    py: Python<'py>,
    object_points: &Bound<'py, PyAny>,
    bearings: &Bound<'py, PyAny>,
    gravity_camera: [f64; 3],
    gravity_world: [f64; 3],
) -> PyResult<Vec<Py<PyAny>>> {
    crate::errors::guard(|| {
        let x = points::<2>(object_points, "object_points", "up2p")?;
        let b = points::<2>(bearings, "bearings", "up2p")?;
        let (gc, gw) = (
            direction(gravity_camera, "gravity")?,
            direction(gravity_world, "gravity")?,
        );
        raw(py, &up2p(&x, &b, &gc, &gw), intern!(py, "up2p"))
    })
}

/// The upright poses of a generalized device from 2 points on 2 rays, gravity known in the device and the world.
#[pyfunction]
#[pyo3(name = "ugp2p")]
pub fn ugp2p_py<'py>(
    py: Python<'py>,
    object_points: &Bound<'py, PyAny>,
    origins: &Bound<'py, PyAny>,
    directions: &Bound<'py, PyAny>,
    gravity_device: [f64; 3],
    gravity_world: [f64; 3],
) -> PyResult<Vec<Py<PyAny>>> {
    crate::errors::guard(|| {
        let x = points::<2>(object_points, "object_points", "ugp2p")?;
        let o = points::<2>(origins, "origins", "ugp2p")?;
        let d = points::<2>(directions, "directions", "ugp2p")?;
        let (gd, gw) = (
            direction(gravity_device, "gravity")?,
            direction(gravity_world, "gravity")?,
        );
        raw(py, &ugp2p(&x, &o, &d, &gd, &gw), intern!(py, "ugp2p"))
    })
}

/// The poses of 3 image lines (plane normals, camera frame) of 3 world lines (a point and a direction each).
#[pyfunction]
#[pyo3(name = "p3ll")]
pub fn p3ll_py<'py>(
    py: Python<'py>,
    lines: &Bound<'py, PyAny>,
    line_points: &Bound<'py, PyAny>,
    line_directions: &Bound<'py, PyAny>,
) -> PyResult<Vec<Py<PyAny>>> {
    crate::errors::guard(|| {
        let l = points::<3>(lines, "lines", "p3ll")?;
        let x = points::<3>(line_points, "line_points", "p3ll")?;
        let v = points::<3>(line_directions, "line_directions", "p3ll")?;
        raw(py, &p3ll(&l, &x, &v), intern!(py, "p3ll"))
    })
}

/// The poses of 6 image lines (plane normals) through the images of 6 world points.
#[pyfunction]
#[pyo3(name = "p6lp")]
pub fn p6lp_py<'py>(
    py: Python<'py>,
    lines: &Bound<'py, PyAny>,
    object_points: &Bound<'py, PyAny>,
) -> PyResult<Vec<Py<PyAny>>> {
    crate::errors::guard(|| {
        let l = points::<6>(lines, "lines", "p6lp")?;
        let x = points::<6>(object_points, "object_points", "p6lp")?;
        raw(py, &p6lp(&l, &x), intern!(py, "p6lp"))
    })
}

/// The poses of 2 points (bearings) and 1 line (image line of a world line).
#[pyfunction]
#[pyo3(name = "p2p1ll")]
pub fn p2p1ll_py<'py>(
    py: Python<'py>,
    bearings: &Bound<'py, PyAny>,
    object_points: &Bound<'py, PyAny>,
    lines: &Bound<'py, PyAny>,
    line_points: &Bound<'py, PyAny>,
    line_directions: &Bound<'py, PyAny>,
) -> PyResult<Vec<Py<PyAny>>> {
    crate::errors::guard(|| {
        let b = points::<2>(bearings, "bearings", "p2p1ll")?;
        let x = points::<2>(object_points, "object_points", "p2p1ll")?;
        let [l] = points::<1>(lines, "lines", "p2p1ll")?;
        let [lx] = points::<1>(line_points, "line_points", "p2p1ll")?;
        let [lv] = points::<1>(line_directions, "line_directions", "p2p1ll")?;
        raw(py, &p2p1ll(&b, &x, &l, &lx, &lv), intern!(py, "p2p1ll"))
    })
}

/// The poses of 1 point (bearing) and 2 lines (image lines of world lines).
#[pyfunction]
#[pyo3(name = "p1p2ll")]
pub fn p1p2ll_py<'py>(
    py: Python<'py>,
    bearings: &Bound<'py, PyAny>,
    object_points: &Bound<'py, PyAny>,
    lines: &Bound<'py, PyAny>,
    line_points: &Bound<'py, PyAny>,
    line_directions: &Bound<'py, PyAny>,
) -> PyResult<Vec<Py<PyAny>>> {
    crate::errors::guard(|| {
        let [b] = points::<1>(bearings, "bearings", "p1p2ll")?;
        let [x] = points::<1>(object_points, "object_points", "p1p2ll")?;
        let l = points::<2>(lines, "lines", "p1p2ll")?;
        let lx = points::<2>(line_points, "line_points", "p1p2ll")?;
        let lv = points::<2>(line_directions, "line_directions", "p1p2ll")?;
        raw(py, &p1p2ll(&b, &x, &l, &lx, &lv), intern!(py, "p1p2ll"))
    })
}

/// The upright poses with the world's scale of a generalized device from 3 points on 3 rays: `(pose, scale)`.
#[pyfunction]
#[pyo3(name = "ugp3ps")]
pub fn ugp3ps_py<'py>(
    py: Python<'py>,
    object_points: &Bound<'py, PyAny>,
    origins: &Bound<'py, PyAny>,
    directions: &Bound<'py, PyAny>,
    gravity_device: [f64; 3],
    gravity_world: [f64; 3],
) -> PyResult<Vec<(Py<PyAny>, f64)>> {
    crate::errors::guard(|| {
        let x = points::<3>(object_points, "object_points", "ugp3ps")?;
        let o = points::<3>(origins, "origins", "ugp3ps")?;
        let d = points::<3>(directions, "directions", "ugp3ps")?;
        let (gd, gw) = (
            direction(gravity_device, "gravity")?,
            direction(gravity_world, "gravity")?,
        );
        let name = intern!(py, "ugp3ps");
        ugp3ps(&x, &o, &d, &gd, &gw)
            .iter()
            .map(|s| Ok((new_pose(py, &s.pose, name, Reported::default())?, s.scale)))
            .collect()
    })
}

/// The poses with the focal length of 4 points and their pixels relative to the principal point:
/// `(pose, focal)`.
#[pyfunction]
#[pyo3(name = "p4pf")]
pub fn p4pf_py<'py>(
    py: Python<'py>,
    object_points: &Bound<'py, PyAny>,
    image_points: &Bound<'py, PyAny>,
) -> PyResult<Vec<(Py<PyAny>, f64)>> {
    crate::errors::guard(|| {
        let x = points::<4>(object_points, "object_points", "p4pf")?;
        let u = pixels::<4>(image_points, "image_points", "p4pf")?;
        let name = intern!(py, "p4pf");
        p4pf(&x, &u)
            .iter()
            .map(|s| Ok((new_pose(py, &s.pose, name, Reported::default())?, s.focal)))
            .collect()
    })
}

/// Every generalized pose of 3 points on 3 rays (the three-quadric gP3P).
#[pyfunction]
#[pyo3(name = "gp3p")]
pub fn gp3p_py<'py>(
    py: Python<'py>,
    object_points: &Bound<'py, PyAny>,
    origins: &Bound<'py, PyAny>,
    directions: &Bound<'py, PyAny>,
) -> PyResult<Vec<Py<PyAny>>> {
    crate::errors::guard(|| {
        let x = points::<3>(object_points, "object_points", "gp3p")?;
        let o = points::<3>(origins, "origins", "gp3p")?;
        let d = points::<3>(directions, "directions", "gp3p")?;
        raw(py, &gp3p(&x, &o, &d), intern!(py, "gp3p"))
    })
}

/// Every generalized pose with the world's scale of 4 points on 4 rays: `(pose, scale)`.
#[pyfunction]
#[pyo3(name = "gp4ps")]
pub fn gp4ps_py<'py>(
    py: Python<'py>,
    object_points: &Bound<'py, PyAny>,
    origins: &Bound<'py, PyAny>,
    directions: &Bound<'py, PyAny>,
) -> PyResult<Vec<(Py<PyAny>, f64)>> {
    crate::errors::guard(|| {
        let x = points::<4>(object_points, "object_points", "gp4ps")?;
        let o = points::<4>(origins, "origins", "gp4ps")?;
        let d = points::<4>(directions, "directions", "gp4ps")?;
        let name = intern!(py, "gp4ps");
        gp4ps(&x, &o, &d)
            .iter()
            .map(|s| Ok((new_pose(py, &s.pose, name, Reported::default())?, s.scale)))
            .collect()
    })
}

/// The upright poses of 4 bearings of points on 4 world lines (a point and a direction each).
#[pyfunction]
#[pyo3(name = "up4pl")]
pub fn up4pl_py<'py>(
    py: Python<'py>,
    bearings: &Bound<'py, PyAny>,
    line_points: &Bound<'py, PyAny>,
    line_directions: &Bound<'py, PyAny>,
    gravity_camera: [f64; 3],
    gravity_world: [f64; 3],
) -> PyResult<Vec<Py<PyAny>>> {
    crate::errors::guard(|| {
        let b = points::<4>(bearings, "bearings", "up4pl")?;
        let x = points::<4>(line_points, "line_points", "up4pl")?;
        let v = points::<4>(line_directions, "line_directions", "up4pl")?;
        let (gc, gw) = (
            direction(gravity_camera, "gravity")?,
            direction(gravity_world, "gravity")?,
        );
        raw(py, &up4pl(&b, &x, &v, &gc, &gw), intern!(py, "up4pl"))
    })
}

/// The upright poses of 1 point and 2 bearings of points on world lines.
#[pyfunction]
#[pyo3(name = "up1p2pl")]
#[allow(clippy::too_many_arguments)]
pub fn up1p2pl_py<'py>(
    py: Python<'py>,
    bearings: &Bound<'py, PyAny>,
    object_points: &Bound<'py, PyAny>,
    line_bearings: &Bound<'py, PyAny>,
    line_points: &Bound<'py, PyAny>,
    line_directions: &Bound<'py, PyAny>,
    gravity_camera: [f64; 3],
    gravity_world: [f64; 3],
) -> PyResult<Vec<Py<PyAny>>> {
    crate::errors::guard(|| {
        let [b] = points::<1>(bearings, "bearings", "up1p2pl")?;
        let [x] = points::<1>(object_points, "object_points", "up1p2pl")?;
        let lb = points::<2>(line_bearings, "line_bearings", "up1p2pl")?;
        let lx = points::<2>(line_points, "line_points", "up1p2pl")?;
        let lv = points::<2>(line_directions, "line_directions", "up1p2pl")?;
        let (gc, gw) = (
            direction(gravity_camera, "gravity")?,
            direction(gravity_world, "gravity")?,
        );
        raw(
            py,
            &up1p2pl(&b, &x, &lb, &lx, &lv, &gc, &gw),
            intern!(py, "up1p2pl"),
        )
    })
}

/// Register the functions of this file.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(ugp3ps_py, m)?)?;
    m.add_function(wrap_pyfunction!(p4pf_py, m)?)?;
    m.add_function(wrap_pyfunction!(gp3p_py, m)?)?;
    m.add_function(wrap_pyfunction!(gp4ps_py, m)?)?;
    m.add_function(wrap_pyfunction!(up4pl_py, m)?)?;
    m.add_function(wrap_pyfunction!(up1p2pl_py, m)?)?;
    m.add_function(wrap_pyfunction!(p3ll_py, m)?)?;
    m.add_function(wrap_pyfunction!(p6lp_py, m)?)?;
    m.add_function(wrap_pyfunction!(p2p1ll_py, m)?)?;
    m.add_function(wrap_pyfunction!(p1p2ll_py, m)?)?;
    m.add_function(wrap_pyfunction!(p5p_radial_py, m)?)?;
    m.add_function(wrap_pyfunction!(p5pfr_py, m)?)?;
    m.add_function(wrap_pyfunction!(up2p_py, m)?)?;
    m.add_function(wrap_pyfunction!(ugp2p_py, m)?)?;
    Ok(())
}
