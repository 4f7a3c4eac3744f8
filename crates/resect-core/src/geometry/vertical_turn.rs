//! The one unknown angle of an upright pose (known gravity direction) as polynomials in its half-angle tangent,
//! for the upright minimal solvers with lines; the gravity frames are those of [`super::upright`].
//!
//! Gravity fixes two degrees of the rotation: with `A_c`, `A_w` rotations taking the camera and the world gravity
//! directions onto `+z` ([`GravityFrames`]), every rotation with `R g_w = g_c` is `R = A_c^T R_z(phi) W`,
//! `W = R_z(phi_0) A_w`. The fixed pre-rotation `phi_0 = pi / 4` ([`PRE_ROTATION`]) keeps the singularity of the
//! half-angle parametrization `q = tan(phi / 2)` (`phi = pi`, `q` infinite) away from the quarter and half turns
//! that aligned scenes often have. Only a rotation exactly at `phi = pi` (an angle of `5 pi / 4` about the
//! vertical between the gravity frames) is lost: the solvers' polynomials drop a degree there; measured on the
//! upright solvers' scenes, rotations 1e-8 from it are still found to 1e-9.
//!
//! A scalar product `w . R_z(phi) v` is `alpha cos(phi) + beta sin(phi) + gamma` ([`trig_form`]); scaled by
//! `1 + q^2` it is a quadratic in `q` ([`half_angle_quadratic`]), so the constraints of the upright solvers become
//! polynomials in `q`.

pub use crate::geometry::upright::rotation_z;
use crate::geometry::upright::GravityFrames;
use nalgebra::{Matrix3, Vector3};

type V3 = Vector3<f64>;

/// The pre-rotation `phi_0` about the vertical, radians.
pub const PRE_ROTATION: f64 = std::f64::consts::FRAC_PI_4;

/// `(A_c, W)` of the module documentation for the gravity directions (any finite non-zero length) in the camera
/// and the world; `None` for a zero or non-finite one.
pub fn upright_frames(
    gravity_camera: &V3,
    gravity_world: &V3,
) -> Option<(Matrix3<f64>, Matrix3<f64>)> {
    let frames = GravityFrames::new(gravity_camera, gravity_world)?;
    let (c, s) = (PRE_ROTATION.cos(), PRE_ROTATION.sin());
    Some((
        *frames.device_rotation(),
        rotation_z(c, s) * frames.world_rotation(),
    ))
}

/// The cosine and sine of `phi` at `q = tan(phi / 2)`.
pub fn cos_sin(q: f64) -> (f64, f64) {
    let d = 1.0 + q * q;
    ((1.0 - q * q) / d, 2.0 * q / d)
}

/// `w . R_z(phi) v` as `[alpha, beta, gamma]`: `alpha cos(phi) + beta sin(phi) + gamma`.
pub fn trig_form(w: &V3, v: &V3) -> [f64; 3] {
    [w.x * v.x + w.y * v.y, w.y * v.x - w.x * v.y, w.z * v.z]
}

/// A trigonometric form at cosine `c` and sine `s`.
pub fn eval_trig(f: &[f64; 3], c: f64, s: f64) -> f64 {
    f[0] * c + f[1] * s + f[2]
}

/// `(1 + q^2) (alpha cos(phi) + beta sin(phi) + gamma)` at `q = tan(phi / 2)`, lowest degree first.
pub fn half_angle_quadratic(f: &[f64; 3]) -> [f64; 3] {
    let [alpha, beta, gamma] = *f;
    [gamma + alpha, 2.0 * beta, gamma - alpha]
}

/// `out += sign a b` for polynomials lowest degree first (`out` at least `a.len() + b.len() - 1` long).
pub fn add_product(out: &mut [f64], sign: f64, a: &[f64], b: &[f64]) {
    for (i, x) in a.iter().enumerate() {
        for (j, y) in b.iter().enumerate() {
            out[i + j] += sign * x * y;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::poly;
    use crate::rng::Rng;

    #[test]
    fn forms_and_quadratics_match_the_rotation() {
        let mut rng = Rng::new(5);
        for _ in 0..100 {
            let (w, v) = (rng.unit_vector(), rng.unit_vector());
            let q = rng.normal() * 3.0;
            let (c, s) = cos_sin(q);
            let direct = w.dot(&(rotation_z(c, s) * v));
            let f = trig_form(&w, &v);
            assert!((eval_trig(&f, c, s) - direct).abs() < 1e-14);
            let p = poly::eval(&half_angle_quadratic(&f), q);
            assert!((p - (1.0 + q * q) * direct).abs() < 1e-12 * (1.0 + q * q));
        }
    }

    #[test]
    fn frames_take_gravity_onto_z() {
        let mut rng = Rng::new(6);
        let r = rng.rotation();
        let g_w = rng.unit_vector() * 9.81;
        let (a_c, w) = upright_frames(&(r * g_w), &g_w).unwrap();
        assert!((a_c * (r * g_w).normalize() - V3::z()).norm() < 1e-14);
        assert!((w * g_w.normalize() - V3::z()).norm() < 1e-14);
        // The rotation taking one frame to the other is about z.
        let upright = a_c * r * w.transpose();
        assert!((upright * V3::z() - V3::z()).norm() < 1e-14);
        assert!(upright_frames(&V3::zeros(), &g_w).is_none());
    }
}
