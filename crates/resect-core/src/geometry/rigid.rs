//! Absolute orientation: the rigid transform `(R, t)` minimizing `sum_i w_i |R src_i + t - dst_i|^2`.
//!
//! Two closed forms of the same least-squares problem:
//! - [`fit_rigid`]: K. S. Arun, T. S. Huang, S. D. Blostein, "Least-squares fitting of two 3-D point sets",
//!   IEEE TPAMI 9(5), 1987, with the reflection fix of S. Umeyama, "Least-squares estimation of transformation
//!   parameters between two point patterns", IEEE TPAMI 13(4), 1991 (his eq. 39-43: `R = U S V^T`,
//!   `S = diag(1, 1, det(U V^T))`).
//! - [`fit_rigid_horn`]: B. K. P. Horn, "Closed-form solution of absolute orientation using unit quaternions",
//!   JOSA A 4(4), 1987: the rotation is the eigenvector of the largest eigenvalue of the symmetric 4x4 matrix `N`
//!   built from the cross-covariance (his Section 4.A).
//!
//! Both centre the sets on their weighted centroids, so `t = dst_c - R src_c`. Both return `None` when the
//! rotation is not determined: fewer than 3 points, mismatched lengths, invalid weights, or a source/destination
//! configuration of rank below 2 (all points identical or collinear).

use nalgebra::{Matrix3, Matrix4, SymmetricEigen, Vector3};

/// Relative size below which the second singular value of the cross-covariance counts as zero (points
/// collinear or identical: the rotation about their line is undetermined).
const RANK_TOLERANCE: f64 = 1e-12;

/// Weighted centroids and the cross-covariance `H = sum_i w_i (dst_i - dst_c)(src_i - src_c)^T`.
fn centred_cross_covariance(
    src: &[Vector3<f64>],
    dst: &[Vector3<f64>],
    weights: Option<&[f64]>,
) -> Option<(Vector3<f64>, Vector3<f64>, Matrix3<f64>)> {
    let n = src.len();
    if n < 3 || dst.len() != n || weights.is_some_and(|w| w.len() != n) {
        return None;
    }
    let weight = |i: usize| weights.map_or(1.0, |w| w[i]);
    let mut total = 0.0;
    let (mut cs, mut cd) = (Vector3::zeros(), Vector3::zeros());
    for i in 0..n {
        let w = weight(i);
        if !(w.is_finite() && w >= 0.0) {
            return None;
        }
        total += w;
        cs += src[i] * w;
        cd += dst[i] * w;
    }
    if total <= 0.0 {
        return None;
    }
    cs /= total;
    cd /= total;
    let mut h = Matrix3::zeros();
    for i in 0..n {
        h += (dst[i] - cd) * (src[i] - cs).transpose() * weight(i);
    }
    if !h.iter().all(|v| v.is_finite()) {
        return None;
    }
    Some((cs, cd, h))
}

/// Arun / Umeyama: the rigid transform taking `src` onto `dst` in the weighted least-squares sense, by the SVD
/// of the cross-covariance, always a proper rotation (det = +1) even when the best orthogonal map is a
/// reflection (planar or noisy sets).
pub fn fit_rigid(
    src: &[Vector3<f64>],
    dst: &[Vector3<f64>],
    weights: Option<&[f64]>,
) -> Option<(Matrix3<f64>, Vector3<f64>)> {
    let (cs, cd, h) = centred_cross_covariance(src, dst, weights)?;
    let svd = h.svd(true, true);
    let s = svd.singular_values; // sorted in decreasing order
    if s[0].is_nan() || s[0] <= 0.0 || s[1] <= RANK_TOLERANCE * s[0] {
        return None;
    }
    let (u, v_t) = (svd.u?, svd.v_t?);
    let mut d = Matrix3::identity();
    if (u * v_t).determinant() < 0.0 {
        d[(2, 2)] = -1.0;
    }
    let r = u * d * v_t;
    Some((r, cd - r * cs))
}

/// Horn's quaternion method: the same problem as [`fit_rigid`], solved through the top eigenvector of his
/// symmetric 4x4 matrix `N` (eq. 30 of the paper, with `S_ab = sum_i w_i a(src_i) b(dst_i)` on centred points).
pub fn fit_rigid_horn(
    src: &[Vector3<f64>],
    dst: &[Vector3<f64>],
    weights: Option<&[f64]>,
) -> Option<(Matrix3<f64>, Vector3<f64>)> {
    let (cs, cd, h) = centred_cross_covariance(src, dst, weights)?;
    // Horn's M = sum src dst^T is the transpose of our H.
    let m = h.transpose();
    let (sxx, sxy, sxz) = (m[(0, 0)], m[(0, 1)], m[(0, 2)]);
    let (syx, syy, syz) = (m[(1, 0)], m[(1, 1)], m[(1, 2)]);
    let (szx, szy, szz) = (m[(2, 0)], m[(2, 1)], m[(2, 2)]);
    #[rustfmt::skip]
    let n = Matrix4::new(
        sxx + syy + szz, syz - szy,        szx - sxz,        sxy - syx,
        syz - szy,       sxx - syy - szz,  sxy + syx,        szx + sxz,
        szx - sxz,       sxy + syx,        -sxx + syy - szz, syz + szy,
        sxy - syx,       szx + sxz,        syz + szy,        -sxx - syy + szz,
    );
    let eig = SymmetricEigen::new(n);
    let mut order = [0usize, 1, 2, 3];
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let (l0, l1) = (eig.eigenvalues[order[0]], eig.eigenvalues[order[1]]);
    // The eigenvalues of N are +-s1 +-s2 +-s3 sums of the singular values of M; a double top eigenvalue means
    // the rotation is not unique (rank below 2).
    let scale = eig.eigenvalues.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    if scale.is_nan() || scale <= 0.0 || l0 - l1 <= RANK_TOLERANCE * scale {
        return None;
    }
    let q = eig.eigenvectors.column(order[0]);
    let r = crate::pose::matrix_from_quaternion([q[0], q[1], q[2], q[3]]);
    Some((r, cd - r * cs))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pose::rotation_angle;
    use crate::rng::Rng;

    fn random_set(rng: &mut Rng, n: usize) -> Vec<Vector3<f64>> {
        (0..n)
            .map(|_| Vector3::new(rng.normal(), rng.normal(), rng.normal()) * 3.0)
            .collect()
    }

    type Fit = fn(
        &[Vector3<f64>],
        &[Vector3<f64>],
        Option<&[f64]>,
    ) -> Option<(Matrix3<f64>, Vector3<f64>)>;
    const FITS: [(&str, Fit); 2] = [("arun", fit_rigid), ("horn", fit_rigid_horn)];

    #[test]
    fn exact_recovery_on_random_data() {
        let mut rng = Rng::new(1);
        for (name, fit) in FITS {
            for trial in 0..50 {
                let n = 3 + trial % 20;
                let src = random_set(&mut rng, n);
                let r = rng.rotation();
                let t = Vector3::new(rng.normal(), rng.normal(), rng.normal()) * 10.0;
                let dst: Vec<_> = src.iter().map(|p| r * p + t).collect();
                let w: Vec<f64> = (0..n).map(|_| rng.uniform_in(0.5, 2.0)).collect();
                let (re, te) = fit(&src, &dst, Some(&w)).expect(name);
                assert!(
                    rotation_angle(&r, &re) < 1e-10,
                    "{name}: angle {}",
                    rotation_angle(&r, &re)
                );
                assert!(
                    (te - t).norm() < 1e-9,
                    "{name}: t error {}",
                    (te - t).norm()
                );
                assert!((re.determinant() - 1.0).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn planar_sets_and_a_mirrored_target_give_a_proper_rotation() {
        let mut rng = Rng::new(2);
        // Planar source: the unconstrained orthogonal fit can be a reflection; ours must not be.
        let src: Vec<_> = (0..8)
            .map(|_| Vector3::new(rng.normal(), rng.normal(), 0.0))
            .collect();
        let r = rng.rotation();
        let t = Vector3::new(1.0, -2.0, 3.0);
        let dst: Vec<_> = src.iter().map(|p| r * p + t).collect();
        for (name, fit) in FITS {
            let (re, te) = fit(&src, &dst, None).expect(name);
            assert!(rotation_angle(&r, &re) < 1e-12, "{name}");
            assert!((te - t).norm() < 1e-12, "{name}");
        }
        // A mirrored 3D target: the best orthogonal map is a reflection; the result must still be a rotation.
        let src = random_set(&mut rng, 10);
        let mirror = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -1.0));
        let dst: Vec<_> = src.iter().map(|p| r * mirror * p).collect();
        for (name, fit) in FITS {
            let (re, _) = fit(&src, &dst, None).expect(name);
            assert!(
                (re.determinant() - 1.0).abs() < 1e-12,
                "{name}: det {}",
                re.determinant()
            );
            assert!(
                (re.transpose() * re - Matrix3::identity()).norm() < 1e-12,
                "{name}"
            );
        }
        // Both methods solve the same problem: same answer on the mirrored (noisy-like) case.
        let (ra, _) = fit_rigid(&src, &dst, None).unwrap();
        let (rh, _) = fit_rigid_horn(&src, &dst, None).unwrap();
        assert!(rotation_angle(&ra, &rh) < 1e-9);
    }

    #[test]
    fn degenerate_sets_return_none() {
        let p = Vector3::new(1.0, 2.0, 3.0);
        let same = vec![p; 5];
        let line: Vec<_> = (0..5).map(|i| p * i as f64).collect();
        for (name, fit) in FITS {
            assert!(
                fit(&same, &same, None).is_none(),
                "{name}: identical points"
            );
            assert!(
                fit(&line, &line, None).is_none(),
                "{name}: collinear points"
            );
            assert!(
                fit(&same[..2], &same[..2], None).is_none(),
                "{name}: two points"
            );
            assert!(
                fit(&line, &line[..4], None).is_none(),
                "{name}: mismatched lengths"
            );
            assert!(
                fit(&line, &line, Some(&[0.0; 5])).is_none(),
                "{name}: zero weights"
            );
        }
    }
}
