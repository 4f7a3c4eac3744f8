//! The Jacobians of the exponential map of SO(3) (e.g. Sola, Deray & Atchuthan, "A micro Lie theory for state
//! estimation in robotics", arXiv:1812.01537, eq. 145-146): `exp(phi + d) = exp(J_l(phi) d) exp(phi)` to first
//! order, so that `log(exp(e) exp(phi)) = phi + J_l^-1(phi) e`.

use nalgebra::{Matrix3, Vector3};

/// `J_l(phi) = I + (1 - cos theta) / theta^2 [phi]x + (theta - sin theta) / theta^3 [phi]x^2`.
pub fn left_jacobian(phi: &Vector3<f64>) -> Matrix3<f64> {
    let theta = phi.norm();
    let k = phi.cross_matrix();
    let (a, b) = if theta < 1e-5 {
        let t2 = theta * theta;
        (0.5 - t2 / 24.0, 1.0 / 6.0 - t2 / 120.0)
    } else {
        let t2 = theta * theta;
        (
            (1.0 - theta.cos()) / t2,
            (theta - theta.sin()) / (t2 * theta),
        )
    };
    Matrix3::identity() + k * a + k * k * b
}

/// `J_l^-1(phi) = I - [phi]x / 2 + (1 / theta^2 - (1 + cos theta) / (2 theta sin theta)) [phi]x^2`.
pub fn inverse_left_jacobian(phi: &Vector3<f64>) -> Matrix3<f64> {
    let theta = phi.norm();
    let k = phi.cross_matrix();
    let c = if theta < 1e-6 {
        1.0 / 12.0 + theta * theta / 720.0
    } else {
        1.0 / (theta * theta) - (1.0 + theta.cos()) / (2.0 * theta * theta.sin())
    };
    Matrix3::identity() - k * 0.5 + k * k * c
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pose::{matrix_from_rvec, rvec_from_matrix};

    #[test]
    fn the_left_jacobian_and_its_inverse_are_first_order_exact_and_inverse() {
        for phi in [
            Vector3::new(0.3, -1.1, 0.4),
            Vector3::new(1e-7, 2e-7, -1e-7),
            Vector3::new(0.0, 2.9, 0.1),
        ] {
            let (jl, jinv) = (left_jacobian(&phi), inverse_left_jacobian(&phi));
            assert!((jl * jinv - Matrix3::identity()).norm() < 1e-12);
            let h = 1e-6;
            for axis in 0..3 {
                let mut d = Vector3::zeros();
                d[axis] = h;
                // exp(phi + d) against exp(J_l d) exp(phi)
                let left = matrix_from_rvec(&(phi + d));
                let right = matrix_from_rvec(&(jl * d)) * matrix_from_rvec(&phi);
                assert!((left - right).norm() < 1e-10, "{}", (left - right).norm());
                // log(exp(e) exp(phi)) = phi + J_l^-1 e
                let moved = rvec_from_matrix(&(matrix_from_rvec(&d) * matrix_from_rvec(&phi)));
                assert!((moved - phi - jinv * d).norm() < 1e-10);
            }
        }
    }
}
