//! Small symmetric eigenproblems in closed form.

use nalgebra::Matrix3;

/// The eigenvalues of a symmetric 3 x 3 matrix, largest first, by the trigonometric solution of its
/// characteristic cubic (O. K. Smith, "Eigenvalues of a symmetric 3 x 3 matrix", Comm. ACM 4(4), 1961); `None`
/// for a multiple of the identity or a matrix with a NaN.
pub fn symmetric_eigenvalues(a: &Matrix3<f64>) -> Option<[f64; 3]> {
    let q = a.trace() / 3.0;
    let off = a[(0, 1)].powi(2) + a[(0, 2)].powi(2) + a[(1, 2)].powi(2);
    let spread =
        (a[(0, 0)] - q).powi(2) + (a[(1, 1)] - q).powi(2) + (a[(2, 2)] - q).powi(2) + 2.0 * off;
    let p = (spread / 6.0).sqrt();
    if p.is_nan() || p <= 0.0 {
        return None;
    }
    let b = (a - Matrix3::identity() * q) / p;
    let phi = (b.determinant() / 2.0).clamp(-1.0, 1.0).acos() / 3.0;
    let l1 = q + 2.0 * p * phi.cos();
    let l3 = q + 2.0 * p * (phi + 2.0 * std::f64::consts::FRAC_PI_3).cos();
    Some([l1, 3.0 * q - l1 - l3, l3])
}

/// The largest eigenvalue of a symmetric 3 x 3 matrix in closed form ([`symmetric_eigenvalues`]); accurate to
/// rounding relative to the matrix's norm, like an iterative solver, for the largest eigenvalue (the smaller ones
/// lose precision near a double root). The largest diagonal entry for a multiple of the identity or a NaN.
pub fn largest_symmetric_eigenvalue(a: &Matrix3<f64>) -> f64 {
    symmetric_eigenvalues(a).map_or(a[(0, 0)].max(a[(1, 1)]).max(a[(2, 2)]), |l| l[0])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;
    use nalgebra::Vector3;

    #[test]
    fn the_largest_eigenvalue_in_closed_form_matches_the_iterative_one() {
        let mut rng = Rng::new(35);
        for k in 0..2000 {
            let q = rng.rotation();
            let scale = [1e-8, 1.0, 1e6][k % 3];
            let d = Matrix3::from_diagonal(&Vector3::new(
                rng.uniform_in(0.0, 2.0),
                rng.uniform_in(0.0, 2.0) * [1.0, 1e-9, 1.0][k % 3],
                [rng.uniform_in(0.0, 2.0), 1.0, 0.0][k % 3],
            )) * scale;
            let a = q * d * q.transpose();
            let a = (a + a.transpose()) * 0.5;
            let want = nalgebra::SymmetricEigen::new(a).eigenvalues.max();
            let got = largest_symmetric_eigenvalue(&a);
            assert!((got - want).abs() <= 1e-12 * a.norm(), "{got} vs {want}");
        }
    }
}
