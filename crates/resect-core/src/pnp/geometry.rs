//! Small geometric helpers shared by the central PnP solvers: principal axes of a point cloud, the coplanarity
//! test, the similarity that normalizes world points, tangent bases of bearings and the angular cost that ranks
//! candidate poses.

use crate::pose::Pose;
use nalgebra::{Matrix3, SymmetricEigen, Vector2, Vector3};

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

/// `Degenerate` when the points lie on one line (or coincide): no pose rotates them about that line uniquely.
pub fn check_not_collinear(points: &[Vector3<f64>]) -> crate::Result<()> {
    if shape_ratios(points).0 < COLLINEAR_RATIO {
        return Err(collinear_error());
    }
    Ok(())
}

/// The error for object points on one line.
pub fn collinear_error() -> crate::Error {
    crate::Error::Degenerate(
        "object points are collinear; a pose needs at least 3 non-collinear points (the rotation about their line \
         is undetermined)"
            .into(),
    )
}

/// `pixels` has one finite pixel per object point (`n` of them).
pub fn check_pixels(pixels: &[Vector2<f64>], n: usize) -> crate::Result<()> {
    if pixels.len() != n {
        return Err(crate::Error::InvalidInput(format!(
            "object_points has {n} points but pixels has {}; give one pixel per object point",
            pixels.len()
        )));
    }
    if let Some(i) = pixels.iter().position(|p| !p.iter().all(|v| v.is_finite())) {
        return Err(crate::Error::InvalidInput(format!(
            "pixels[{i}] = ({}, {}) is not finite",
            pixels[i].x, pixels[i].y
        )));
    }
    Ok(())
}

/// Whether the points count as coplanar (see [`COPLANAR_RATIO`]).
pub fn is_coplanar(points: &[Vector3<f64>]) -> bool {
    shape_ratios(points).1 < COPLANAR_RATIO
}

/// The similarity `x -> scale (x - centroid)` that centres a cloud and scales it to a given mean distance from
/// the centroid, and the map of poses back to the original frame.
#[derive(Debug, Clone, Copy)]
pub struct Similarity {
    /// The centroid of the cloud.
    pub centroid: Vector3<f64>,
    /// The scale factor applied after centring.
    pub scale: f64,
}

impl Similarity {
    /// The similarity that sends `points` to mean distance `mean_distance` from the origin; `None` when all
    /// points coincide or a coordinate is not finite.
    pub fn normalizing(points: &[Vector3<f64>], mean_distance: f64) -> Option<Self> {
        if points.is_empty() {
            return None;
        }
        let centroid = points.iter().sum::<Vector3<f64>>() / points.len() as f64;
        let mean = points.iter().map(|p| (p - centroid).norm()).sum::<f64>() / points.len() as f64;
        let scale = mean_distance / mean;
        (mean > 0.0 && scale.is_finite() && centroid.iter().all(|v| v.is_finite()))
            .then_some(Self { centroid, scale })
    }

    /// The image of one point.
    pub fn apply(&self, p: &Vector3<f64>) -> Vector3<f64> {
        (p - self.centroid) * self.scale
    }

    /// The images of all points.
    pub fn apply_all(&self, points: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
        points.iter().map(|p| self.apply(p)).collect()
    }

    /// A pose of the normalized scene (`X_c' = R X' + t'`, camera frame scaled alike) as a pose of the
    /// original scene: `t = t' / scale - R centroid`.
    pub fn pose_to_original(&self, pose: &Pose) -> Pose {
        let r = pose.rotation;
        Pose::new(r, pose.translation / self.scale - r * self.centroid)
    }

    /// A pose of the original scene as a pose of the normalized one: `t' = scale (t + R centroid)`.
    pub fn pose_to_normalized(&self, pose: &Pose) -> Pose {
        let r = pose.rotation;
        Pose::new(r, (pose.translation + r * self.centroid) * self.scale)
    }
}

/// Two unit vectors that complete the unit vector `b` to a right-handed orthonormal frame `(u1, u2, b)`.
pub fn tangent_basis(b: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let a = b.abs();
    let axis = if a.x <= a.y && a.x <= a.z {
        Vector3::x()
    } else if a.y <= a.z {
        Vector3::y()
    } else {
        Vector3::z()
    };
    let u1 = axis.cross(b).normalize();
    let u2 = b.cross(&u1);
    (u1, u2)
}

/// A rotation taking the unit vector `a` onto +z (rows `u1, u2, a` of its tangent frame).
pub fn rotation_to_z(a: &Vector3<f64>) -> Matrix3<f64> {
    let (u1, u2) = tangent_basis(a);
    Matrix3::from_rows(&[u1.transpose(), u2.transpose(), a.transpose()])
}

/// The angular cost of a pose against bearings: the sum over points of `sin^2` of the angle between the bearing
/// and the transformed point, with 4 (the worst case, counted twice) for a point behind the bearing.
pub fn bearing_cost(pose: &Pose, points: &[Vector3<f64>], bearings: &[Vector3<f64>]) -> f64 {
    bearing_cost_until(pose, points, bearings, f64::INFINITY)
}

/// [`bearing_cost`], abandoned as soon as the partial sum exceeds `bound` (the partial sum is returned then, so
/// that any result above `bound` means "above `bound`"). `sin^2` is `|p x b|^2 / (|p|^2 |b|^2)`: no square root.
pub fn bearing_cost_until(
    pose: &Pose,
    points: &[Vector3<f64>],
    bearings: &[Vector3<f64>],
    bound: f64,
) -> f64 {
    let mut sum = 0.0;
    for (x, b) in points.iter().zip(bearings) {
        let p = pose.transform(x);
        let scale = p.norm_squared() * b.norm_squared();
        sum += if !(scale > 0.0 && scale.is_finite()) || p.dot(b) <= 0.0 {
            4.0
        } else {
            p.cross(b).norm_squared() / scale
        };
        if sum > bound {
            break;
        }
    }
    sum
}

/// The similarity, the normalized world points and the unit bearings.
pub type NormalizedInput = (Similarity, Vec<Vector3<f64>>, Vec<Vector3<f64>>);

/// The input every solver starts from: the similarity that centres and scales the world points (to a mean
/// distance of sqrt 3), the normalized points and the unit bearings; `None` when the counts differ, there are fewer
/// than `min_points`, the points coincide or a value is not finite.
pub fn normalized_input(
    points: &[Vector3<f64>],
    bearings: &[Vector3<f64>],
    min_points: usize,
) -> Option<NormalizedInput> {
    if points.len() != bearings.len() || points.len() < min_points {
        return None;
    }
    let sim = Similarity::normalizing(points, 3f64.sqrt())?;
    let xs = sim.apply_all(points);
    let bs: Vec<Vector3<f64>> = bearings.iter().map(|b| b.normalize()).collect();
    bs.iter()
        .chain(&xs)
        .all(|v| v.iter().all(|c| c.is_finite()))
        .then_some((sim, xs, bs))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn tangent_basis_is_orthonormal_and_right_handed() {
        let mut rng = Rng::new(3);
        for _ in 0..100 {
            let b = rng.unit_vector();
            let (u1, u2) = tangent_basis(&b);
            let m = Matrix3::from_columns(&[u1, u2, b]);
            assert!((m.transpose() * m - Matrix3::identity()).norm() < 1e-14);
            assert!((m.determinant() - 1.0).abs() < 1e-14);
            assert!((rotation_to_z(&b) * b - Vector3::z()).norm() < 1e-14);
        }
    }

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
    fn coplanarity_and_similarity() {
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
        let s = Similarity::normalizing(&thick, 3f64.sqrt()).unwrap();
        let mean = thick.iter().map(|p| s.apply(p).norm()).sum::<f64>() / 10.0;
        assert!((mean - 3f64.sqrt()).abs() < 1e-12);
        let pose = Pose::new(rng.rotation(), Vector3::new(1.0, 2.0, 3.0));
        let back = s.pose_to_original(&s.pose_to_normalized(&pose));
        assert!((back.translation - pose.translation).norm() < 1e-12);
        let x = thick[3];
        // Camera points of the normalized scene are the original ones scaled.
        let pn = s.pose_to_normalized(&pose).transform(&s.apply(&x));
        assert!((pn - pose.transform(&x) * s.scale).norm() < 1e-12);
    }
}
