//! The equidistant fisheye projection that COLMAP's fisheye models start from: a direction at the angle θ from
//! the optical axis goes to the point of the plane at distance θ from the centre, in the direction of the
//! direction's projection (Kannala and Brandt, IEEE TPAMI 28(8), 2006, eq. (3) with no distortion terms).
//!
//! ```text
//! ρ = sqrt(x² + y²), θ = atan2(ρ, z), m = θ/ρ (x, y)         (limit (x, y)/z as ρ -> 0)
//! ```
//! COLMAP writes θ = atan(ρ/z), the same angle for z > 0. The inverse takes `m` back to the unit bearing
//! `(sin|m| m/|m|, cos|m|)`, for `|m| < π`.

use nalgebra::{Matrix2x3, Vector2, Vector3};
use std::f64::consts::PI;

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
