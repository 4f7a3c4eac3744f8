//! Small symmetric eigenproblems in closed form.

use nalgebra::{Matrix3, Matrix4, Vector4};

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

/// The unit eigenvector of the largest eigenvalue of a symmetric 4 x 4 matrix (sign arbitrary), the way the
/// quaternion characteristic polynomial method finds the optimal rotation quaternion of Horn's matrix (D. L.
/// Theobald, "Rapid calculation of RMSDs using a quaternion-based characteristic polynomial", Acta Cryst. A61,
/// 2005): Newton's method on the characteristic quartic from Gershgorin's upper bound (monotone, since every root
/// is real), then the largest column of the adjugate of `a - lambda I`. `None` when the matrix has a NaN or the
/// eigenvalue is (nearly) multiple, where the adjugate vanishes: the caller falls back to an iterative solver.
pub fn largest_symmetric_eigenvector4(a: &Matrix4<f64>) -> Option<Vector4<f64>> {
    let scale = a.abs().max();
    if !scale.is_finite() || scale <= 0.0 {
        return None;
    }
    let a = a / scale;
    // det(lambda I - a) = l^4 + c3 l^3 + c2 l^2 + c1 l + c0 from the power sums (Newton's identities)
    let a2 = a * a;
    let (p1, p2, p3) = (a.trace(), a2.trace(), (a2 * a).trace());
    let c3 = -p1;
    let c2 = 0.5 * (p1 * p1 - p2);
    let c1 = -(p1 * p1 * p1 - 3.0 * p1 * p2 + 2.0 * p3) / 6.0;
    let c0 = a.determinant();
    let mut lambda = (0..4)
        .map(|i| {
            a[(i, i)]
                + (0..4)
                    .filter(|&j| j != i)
                    .map(|j| a[(i, j)].abs())
                    .sum::<f64>()
        })
        .fold(f64::NEG_INFINITY, f64::max);
    for _ in 0..NEWTON_STEPS {
        let p = (((lambda + c3) * lambda + c2) * lambda + c1) * lambda + c0;
        let dp = ((4.0 * lambda + 3.0 * c3) * lambda + 2.0 * c2) * lambda + c1;
        // past the largest root the derivative is positive; anything else (a NaN) ends the steps
        if dp.is_nan() || dp <= 0.0 {
            break;
        }
        let step = p / dp;
        lambda -= step;
        if step.abs() <= 1e-15 * (1.0 + lambda.abs()) {
            break;
        }
    }
    let b = a - Matrix4::identity() * lambda;
    // the adjugate of the rank-3 `b` has every column along the eigenvector; the largest is the best conditioned
    let mut best = Vector4::zeros();
    for c in 0..4 {
        let column = Vector4::from_fn(|r, _| cofactor(&b, c, r));
        if column.norm_squared() > best.norm_squared() {
            best = column;
        }
    }
    let norm = best.norm();
    (norm > ADJUGATE_FLOOR && norm.is_finite()).then(|| best / norm)
}

/// Newton steps on the characteristic quartic (from Gershgorin's bound it converges in well under ten).
const NEWTON_STEPS: usize = 60;
/// Below this norm of the adjugate's largest column (matrix scaled to unit largest entry), the largest eigenvalue
/// is too close to the next for the adjugate to give its eigenvector.
const ADJUGATE_FLOOR: f64 = 1e-8;

/// The cofactor `(-1)^(r + c) det(b without row r and column c)`.
fn cofactor(b: &Matrix4<f64>, r: usize, c: usize) -> f64 {
    // the k-th index other than `skip`
    let other = |skip: usize, k: usize| k + usize::from(k >= skip);
    let m = Matrix3::from_fn(|i, j| b[(other(r, i), other(c, j))]);
    let sign = if (r + c).is_multiple_of(2) { 1.0 } else { -1.0 };
    sign * m.determinant()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;
    use nalgebra::Vector3;

    #[test]
    fn the_largest_eigenvector_of_a_4x4_matches_the_iterative_one() {
        let mut rng = Rng::new(36);
        let mut found = 0;
        for k in 0..2000 {
            let scale = 10f64.powi(k % 7 - 3);
            let m = Matrix4::from_fn(|_, _| rng.normal() * scale);
            let a = (m + m.transpose()) * 0.5;
            let eig = nalgebra::SymmetricEigen::new(a);
            let top = eig.eigenvalues.imax();
            let mut sorted = eig.eigenvalues.as_slice().to_vec();
            sorted.sort_by(|x, y| y.total_cmp(x));
            let gap = (sorted[0] - sorted[1]) / a.abs().max();
            let Some(v) = largest_symmetric_eigenvector4(&a) else {
                assert!(gap < 1e-4, "{k}: gap {gap:e}");
                continue;
            };
            found += 1;
            let reference = eig.eigenvectors.column(top);
            let along = v.dot(&reference).abs();
            assert!(
                1.0 - along < 1e-20 / (gap * gap) + 1e-14,
                "{k}: {along} gap {gap:e}"
            );
        }
        assert!(found > 1990, "{found}");
    }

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
