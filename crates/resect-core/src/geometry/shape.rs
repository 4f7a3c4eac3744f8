//! The shape of a point cloud: its principal axes, how flat and how thin it is, and the coplanarity and
//! collinearity tests every solver and entry point shares.

use super::eigen::symmetric_eigenvalues;
use nalgebra::{Matrix3, SymmetricEigen, Vector3};

/// Coplanarity threshold: a cloud counts as planar when the smallest singular value of its centred coordinates is
/// below `COPLANAR_RATIO` times the largest (a thickness of 0.1 % of its extent). Below this ratio the 3D linear
/// systems lose about three digits to the thin dimension and the planar formulations are both better conditioned
/// and accurate to within the thickness.
pub const COPLANAR_RATIO: f64 = 1e-3;

/// Collinearity threshold: the second singular value of the centred cloud below `COLLINEAR_RATIO` times the
/// largest means the points lie on a line and the rotation about it is undetermined. The singular values come from
/// the eigenvalues of the covariance, whose rounding alone puts exactly collinear points at ratios near 1e-8, so
/// the threshold sits well above that floor: points within 1e-6 of the extent from a line determine no pose.
pub const COLLINEAR_RATIO: f64 = 1e-6;

/// Centroid, principal variances (eigenvalues of the covariance, decreasing) and principal axes (the matching
/// columns, a right-handed frame) of a point cloud. `None` for an empty or non-finite cloud.
pub fn principal_axes(
    points: &[Vector3<f64>],
) -> Option<(Vector3<f64>, Vector3<f64>, Matrix3<f64>)> {
    let (centroid, cov) = centred_covariance(points)?;
    let (values, axes) = principal_of(cov);
    Some((centroid, values, axes))
}

/// The eigenvalues of a covariance (decreasing, clamped at zero) and its eigenvectors as a right-handed frame, by
/// the Jacobi iteration.
fn principal_of(cov: Matrix3<f64>) -> (Vector3<f64>, Matrix3<f64>) {
    let eig = SymmetricEigen::new(cov);
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let values = Vector3::new(
        eig.eigenvalues[order[0]].max(0.0),
        eig.eigenvalues[order[1]].max(0.0),
        eig.eigenvalues[order[2]].max(0.0),
    );
    let e1: Vector3<f64> = eig.eigenvectors.column(order[0]).into();
    let e2: Vector3<f64> = eig.eigenvectors.column(order[1]).into();
    (values, Matrix3::from_columns(&[e1, e2, e1.cross(&e2)]))
}

/// Singular values of the centred cloud relative to the largest: `(s2 / s1, s3 / s1)`, zeros for a single point.
///
/// The eigenvalues of the covariance come in closed form ([`symmetric_eigenvalues`]) when the cloud is clearly
/// three-dimensional: that solution is off by up to about 1e-8 of the largest eigenvalue near repeated ones, far
/// inside the margin of 1e-4 kept from the collinear and coplanar thresholds. Thinner clouds take the Jacobi
/// iteration, accurate down to rounding.
pub fn shape_ratios(points: &[Vector3<f64>]) -> (f64, f64) {
    match centred_covariance(points) {
        Some((_, cov)) => shapes_of_covariance(&cov),
        None => (0.0, 0.0),
    }
}

/// [`shape_ratios`] of a cloud from its covariance (or any positive multiple of it).
pub fn shapes_of_covariance(cov: &Matrix3<f64>) -> (f64, f64) {
    let v = match symmetric_eigenvalues(cov) {
        Some([l1, l2, l3]) if l1 > 0.0 && l2 > 1e-4 * l1 && l3 > 1e-4 * l1 => {
            Vector3::new(l1, l2, l3)
        }
        _ => principal_of(*cov).0,
    };
    if v[0] > 0.0 {
        ((v[1] / v[0]).sqrt(), (v[2] / v[0]).sqrt())
    } else {
        (0.0, 0.0)
    }
}

/// The centroid and covariance of a cloud; `None` for an empty or non-finite one.
fn centred_covariance(points: &[Vector3<f64>]) -> Option<(Vector3<f64>, Matrix3<f64>)> {
    if points.is_empty() {
        return None;
    }
    let n = points.len() as f64;
    let centroid = points.iter().sum::<Vector3<f64>>() / n;
    let mut cov = Matrix3::zeros();
    for p in points {
        let d = p - centroid;
        cov += d * d.transpose();
    }
    cov /= n;
    cov.iter().all(|v| v.is_finite()).then_some((centroid, cov))
}

/// Whether the points count as coplanar (see [`COPLANAR_RATIO`]).
pub fn is_coplanar(points: &[Vector3<f64>]) -> bool {
    shape_ratios(points).1 < COPLANAR_RATIO
}

/// A triple of large area, found greedily: the point farthest from the centroid, the point farthest from it, and
/// the point farthest from the line through both (the first of equals); `None` below three points.
pub fn widest_triple(points: &[Vector3<f64>]) -> Option<[usize; 3]> {
    if points.len() < 3 {
        return None;
    }
    let centroid = points.iter().sum::<Vector3<f64>>() / points.len() as f64;
    let farthest = |score: &dyn Fn(&Vector3<f64>) -> f64, skip: &[usize]| {
        let mut best = (f64::NEG_INFINITY, 0);
        for (i, p) in points.iter().enumerate() {
            let s = score(p);
            if s > best.0 && !skip.contains(&i) {
                best = (s, i);
            }
        }
        best.1
    };
    let i = farthest(&|p| (p - centroid).norm_squared(), &[]);
    let j = farthest(&|p| (p - points[i]).norm_squared(), &[i]);
    let edge = points[j] - points[i];
    let k = farthest(&|p| edge.cross(&(p - points[i])).norm_squared(), &[i, j]);
    Some([i, j, k])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn closed_form_eigenvalues_match_jacobi() {
        let mut rng = Rng::new(5);
        for k in 0..2000 {
            let q = rng.rotation();
            // spreads from isotropic to thin (repeated and tiny eigenvalues included)
            let d = Vector3::new(
                1.0,
                rng.uniform_in(0.0, 1.0),
                10f64.powf(-8.0 * (k % 5) as f64 / 4.0),
            );
            let a = q * Matrix3::from_diagonal(&d) * q.transpose();
            let mut jacobi: Vec<f64> = SymmetricEigen::new(a).eigenvalues.iter().copied().collect();
            jacobi.sort_by(|x, y| y.total_cmp(x));
            let closed = symmetric_eigenvalues(&a).unwrap();
            for (c, j) in closed.iter().zip(&jacobi) {
                assert!(
                    (c - j).abs() <= 1e-7 * jacobi[0],
                    "{closed:?} vs {jacobi:?}"
                );
            }
        }
        // shape ratios take either path and agree with the Jacobi ones
        for thin in [1.0, 1e-3, 1e-5, 1e-9] {
            let pts: Vec<Vector3<f64>> = (0..20)
                .map(|_| {
                    Vector3::new(
                        rng.uniform_in(-1.0, 1.0),
                        rng.uniform_in(-1.0, 1.0),
                        thin * rng.uniform_in(-1.0, 1.0),
                    )
                })
                .collect();
            let (_, v, _) = principal_axes(&pts).unwrap();
            let (f, t) = shape_ratios(&pts);
            assert!(
                (f - (v[1] / v[0]).sqrt()).abs() <= 1e-6
                    && (t - (v[2] / v[0]).sqrt()).abs() <= 1e-6 * (1.0 + t)
            );
        }
    }

    #[test]
    fn coplanarity() {
        let mut rng = Rng::new(4);
        let r = rng.rotation();
        let flat: Vec<_> = (0..10)
            .map(|_| r * Vector3::new(rng.normal(), rng.normal(), 0.0))
            .collect();
        assert!(is_coplanar(&flat));
        let thick: Vec<_> = (0..10)
            .map(|_| r * Vector3::new(rng.normal(), rng.normal(), 0.1 * rng.normal()))
            .collect();
        assert!(!is_coplanar(&thick));
    }
}
