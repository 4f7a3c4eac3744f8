//! The equidistant fisheye projection that COLMAP's fisheye models start from: a direction at the angle θ from
//! the optical axis goes to the point of the plane at distance θ from the centre, in the direction of the
//! direction's projection (Kannala and Brandt, IEEE TPAMI 28(8), 2006, eq. (3) with no distortion terms).
//!
//! ```text
//! ρ = sqrt(x² + y²), θ = atan2(ρ, z), m = θ/ρ (x, y)         (limit (x, y)/z as ρ -> 0)
//! ```
//! COLMAP writes θ = atan(ρ/z), the same angle for z > 0. The inverse takes `m` back to the unit bearing
//! `(sin|m| m/|m|, cos|m|)`, for `|m| < π`.
//!
//! The models that distort the equidistant point before the pinhole ([`DistortedEquidistant`]) share their
//! projection and unprojection here: [`project_distorted`], [`unproject_distorted`], and the batch's
//! [`prepare_distorted`] and [`unproject_all_distorted`].

use super::invert::{central_branch_radius, invert_distortion, invert_distortion_beyond};
use super::pinhole::Pinhole;
use super::{checked_bearing, none_settled, with_fallback, CameraModel, UnprojectError};
use nalgebra::{Matrix2, Matrix2x3, Vector2, Vector3};
use std::f64::consts::PI;

/// A camera that images a direction at its equidistant point `m`, distorts `m`, then applies a pinhole.
pub trait DistortedEquidistant: CameraModel {
    /// The focal lengths and principal point.
    fn pinhole(&self) -> Pinhole;
    /// Whether every parameter is finite and the focal lengths positive.
    fn parameters_valid(&self) -> bool;
    /// The distorted point of an equidistant point and the distortion's Jacobian; `None` where not finite.
    fn distortion(&self, m: &Vector2<f64>) -> Option<(Vector2<f64>, Matrix2<f64>)>;
}

/// The pixel of a camera-frame point and its Jacobian (2 x 3).
pub fn project_distorted<C: DistortedEquidistant>(
    camera: &C,
    point: &Vector3<f64>,
) -> Option<(Vector2<f64>, Matrix2x3<f64>)> {
    let (m, jm) = equidistant_with_jacobian(point)?;
    let (d, jd) = camera.distortion(&m)?;
    let k = camera.pinhole();
    Some((
        k.pixel_from_normalized(&d),
        k.normalized_jacobian() * jd * jm,
    ))
}

/// The unit bearing of a pixel: the distortion inverted by Newton's method on its central branch.
pub fn unproject_distorted<C: DistortedEquidistant>(
    camera: &C,
    pixel: &Vector2<f64>,
) -> Result<Vector3<f64>, UnprojectError> {
    if !pixel.iter().all(|v| v.is_finite()) || !camera.parameters_valid() {
        return Err(UnprojectError::NotFinite);
    }
    let distorted = camera.pinhole().normalized_from_pixel(pixel);
    let m = invert_distortion(|m| camera.distortion(m), &distorted)?;
    bearing_from_equidistant(&m).ok_or(UnprojectError::NoConvergence)
}

/// [`central_branch_radius`] of the distortion out to an equidistant radius of π (every direction the model
/// images), or 0 for a camera whose parameters are not finite: what the batch checks once.
pub fn prepare_distorted<C: DistortedEquidistant>(camera: &C) -> f64 {
    match camera.parameters_valid() {
        true => central_branch_radius(|m| camera.distortion(m), PI),
        false => 0.0,
    }
}

/// Every pixel through the per-point solver, which checks the branch only beyond the prepared radius.
pub fn unproject_all_distorted<C: DistortedEquidistant>(
    camera: &C,
    checked_radius: f64,
    pixels: &[Vector2<f64>],
) -> Result<Vec<Vector3<f64>>, (usize, UnprojectError)> {
    if !camera.parameters_valid() {
        return with_fallback(camera, pixels, none_settled(pixels.len()));
    }
    let k = camera.pinhole();
    pixels
        .iter()
        .enumerate()
        .map(|(i, pixel)| {
            let distorted = k.normalized_from_pixel(pixel);
            invert_distortion_beyond(|m| camera.distortion(m), &distorted, checked_radius)
                .and_then(|m| bearing_from_equidistant(&m).ok_or(UnprojectError::NoConvergence))
                .and_then(checked_bearing)
                .map_err(|e| (i, e))
        })
        .collect()
}

/// The equidistant point `m` of a camera-frame point and its Jacobian (2 x 3); `None` for the origin, a point
/// that is not finite, or one on the negative optical axis (θ = π, where the direction of `m` is undefined).
pub fn equidistant_with_jacobian(point: &Vector3<f64>) -> Option<(Vector2<f64>, Matrix2x3<f64>)> {
    if !point.iter().all(|v| v.is_finite()) {
        return None;
    }
    let (x, y, z) = (point.x, point.y, point.z);
    let rho2 = x * x + y * y;
    let rho = rho2.sqrt();
    let w2 = rho2 + z * z;
    if w2 == 0.0 || !w2.is_finite() {
        return None;
    }
    let theta = rho.atan2(z);
    if theta >= PI {
        return None;
    }
    // m = g (x, y) with g = θ/ρ; h = (∂g/∂ρ)/ρ; ∂g/∂z = -1/w².
    let gz = -1.0 / w2;
    let (g, h) = if z > 0.0 && rho <= 1e-9 * z {
        // θ = s - s³/3 + ... with s = ρ/z: g = (1 - s²/3)/z, h = -2/(3 z³)
        let s2 = rho2 / (z * z);
        ((1.0 - s2 / 3.0) / z, -2.0 / (3.0 * z * z * z))
    } else {
        let g = theta / rho;
        (g, (z / w2 - g) / rho2)
    };
    let m = Vector2::new(g * x, g * y);
    let jacobian = Matrix2x3::new(
        g + h * x * x,
        h * x * y,
        gz * x,
        h * x * y,
        g + h * y * y,
        gz * y,
    );
    m.iter()
        .chain(jacobian.iter())
        .all(|v| v.is_finite())
        .then_some((m, jacobian))
}

/// The unit bearing of an equidistant point `m`; `None` for `|m| >= π` (no direction is that far from the axis)
/// or a point that is not finite.
pub fn bearing_from_equidistant(m: &Vector2<f64>) -> Option<Vector3<f64>> {
    let theta = m.norm();
    if !theta.is_finite() || theta >= PI {
        return None;
    }
    if theta == 0.0 {
        return Some(Vector3::new(0.0, 0.0, 1.0));
    }
    let (sin, cos) = theta.sin_cos();
    Some(Vector3::new(sin * m.x / theta, sin * m.y / theta, cos))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_angle_is_the_distance_and_the_inverse_is_the_bearing() {
        for point in [
            Vector3::new(0.3, -0.2, 1.5),
            Vector3::new(1.0, 2.0, -0.5),
            Vector3::new(0.0, 0.0, 4.0),
            Vector3::new(1e-12, 0.0, 1.0),
        ] {
            let (m, _) = equidistant_with_jacobian(&point).unwrap();
            let rho = (point.x * point.x + point.y * point.y).sqrt();
            assert!((m.norm() - rho.atan2(point.z)).abs() < 1e-15);
            let bearing = bearing_from_equidistant(&m).unwrap();
            assert!((bearing - point.normalize()).norm() < 1e-15, "{point:?}");
        }
        assert!(equidistant_with_jacobian(&Vector3::new(0.0, 0.0, -1.0)).is_none());
        assert!(equidistant_with_jacobian(&Vector3::zeros()).is_none());
        assert!(bearing_from_equidistant(&Vector2::new(PI, 0.0)).is_none());
    }
}
