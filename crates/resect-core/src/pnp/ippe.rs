//! IPPE: T. Collins, A. Bartoli, "Infinitesimal Plane-Based Pose Estimation", IJCV 109(3):252-286, 2014.
//!
//! Coplanar points only. The pose of a plane follows from the first-order behaviour of the plane-to-image
//! homography at a single plane point: its image `v` and the 2x2 Jacobian `J` of the homography there fix the
//! rotation up to the two-fold ambiguity of planar pose, in closed form. The steps, with the paper's names:
//! 1. Plane coordinates: the points are centred on their centroid, expressed in their principal axes and scaled to
//!    mean distance sqrt(2); the centroid is the plane origin, the point the paper recommends for the Jacobian.
//!    The bearings are rotated so that their mean points along +z (a rotation of the camera frame that IPPE
//!    commutes with), and become normalized image coordinates `q_i`.
//! 2. The homography `H` from the plane to the normalized image by the normalized DLT (Hartley), 4+ points.
//! 3. At the origin: `v = (H13, H23) / H33` and `J_ij = (H_ij H33 - H3j H_i3) / H33^2`.
//! 4. `R_v`, the rotation taking the z axis onto the ray `(v, 1)` (about their common normal);
//!    `B = [I2 | -v] R_v[:, 0:2]` (2x2); `A = B^-1 J`; `gamma` the largest singular value of `A`;
//!    `R22 = A / gamma` is the upper-left block of `R_v^T R`.
//! 5. `b b^T = I2 - R22^T R22` gives `b` up to sign; the first two columns of the 3x3 rotation are
//!    `(R22[:, k], +-b_k)` and the third is their cross product. The two rotations are `R_1 = R_v [..., +b]`,
//!    `R_2 = R_v [..., -b]`: the two poses of the planar ambiguity.
//! 6. For each rotation the translation in closed form: the linear least squares of the image equations
//!    `[I2 | -q_i] (R p_i + t) = 0` over all points.
//!
//! The closed form has one ill-conditioned configuration: when the plane is seen almost fronto-parallel along the
//! ray to the centroid, `b` is nearly zero and, being a square root, carries the square root of the rounding
//! error of `J` (up to 1e-4 rad on exact data). Only there (`|b| <` [`FRONTO_PARALLEL_B`], where the two
//! poses of the ambiguity are also nearly one) each pose is polished by Gauss-Newton steps (Levenberg-Marquardt with
//! negligible damping) on the bearings, which brings exact data to about 2e-8 rad; elsewhere the poses are the paper's closed form untouched.
//!
//! Both poses are returned, the one with the lower angular reprojection cost first. The solver never fails: it
//! returns nothing for non-coplanar, collinear or otherwise degenerate input.

use crate::geometry::angular::bearing_cost;
use crate::geometry::frame::Frame;
use crate::geometry::shape::{principal_axes, COPLANAR_RATIO};
use crate::geometry::tangent::rotation_to_z;
use crate::pose::Pose;
use crate::refine::{refine_bearings, LmOptions};
use nalgebra::{Matrix2, Matrix3, SMatrix, SVector, SymmetricEigen, Vector2, Vector3};

/// Below this `|b|` (the sine of the angle between the plane normal and the ray to the centroid) the closed form
/// has lost digits to the square root and the poses are polished.
pub const FRONTO_PARALLEL_B: f64 = 1e-3;
/// The cap on polishing steps.
const POLISH_STEPS: usize = 20;

/// Bearings with `z / |b|` at or below this (after the rotation to their mean) give no image point.
const MIN_BEARING_Z: f64 = 1e-9;

/// The two IPPE poses of coplanar points (4 or more), lower angular cost first; empty on degenerate input.
pub fn ippe(points: &[Vector3<f64>], bearings: &[Vector3<f64>]) -> Vec<Pose> {
    if points.len() != bearings.len() || points.len() < 4 {
        return Vec::new();
    }
    solve(points, bearings).unwrap_or_default()
}

/// Step 1's plane frame of the object points.
struct PlaneFrame {
    centroid: Vector3<f64>,
    /// The principal axes as columns, the plane's normal last.
    axes: Matrix3<f64>,
    /// The scale that brings the points' mean distance from the centroid to sqrt(2).
    scale: f64,
    /// The points' scaled coordinates on the plane of the first two axes.
    plane: Vec<Vector2<f64>>,
}

/// The plane frame of the points; `None` unless they are coplanar and span the plane.
fn plane_coordinates(points: &[Vector3<f64>]) -> Option<PlaneFrame> {
    let (centroid, variances, axes) = principal_axes(points)?;
    if variances[1].is_nan()
        || variances[1] <= 0.0
        || variances[2].max(0.0).sqrt() >= COPLANAR_RATIO * variances[0].sqrt()
    {
        return None;
    }
    let plane: Vec<Vector2<f64>> = points
        .iter()
        .map(|p| {
            let d = p - centroid;
            Vector2::new(axes.column(0).dot(&d), axes.column(1).dot(&d))
        })
        .collect();
    let mean_radius = plane.iter().map(|u| u.norm()).sum::<f64>() / plane.len() as f64;
    let scale = std::f64::consts::SQRT_2 / mean_radius;
    if !(scale.is_finite() && scale > 0.0) {
        return None;
    }
    let world_axes = Matrix3::from_columns(&[
        axes.column(0).into_owned(),
        axes.column(1).into_owned(),
        axes.column(2).into_owned(),
    ]);
    Some(PlaneFrame {
        centroid,
        axes: world_axes,
        scale,
        plane: plane.iter().map(|u| u * scale).collect(),
    })
}

/// A pose near the fronto-parallel case polished by a few Levenberg-Marquardt steps on the bearings, when that
/// lowers its angular cost `cost`; the pose and its cost.
fn polished(
    pose: Pose,
    cost: f64,
    points: &[Vector3<f64>],
    bearings: &[Vector3<f64>],
) -> (Pose, f64) {
    let options = LmOptions {
        max_iterations: POLISH_STEPS,
        initial_lambda: 1e-12,
        ..LmOptions::default()
    };
    let candidate = refine_bearings(&pose, points, bearings, &options).pose;
    let candidate_cost = bearing_cost(&candidate, points, bearings);
    if candidate_cost < cost {
        (candidate, candidate_cost)
    } else {
        (pose, cost)
    }
}

fn solve(points: &[Vector3<f64>], bearings: &[Vector3<f64>]) -> Option<Vec<Pose>> {
    // Step 1: plane frame and rotated image.
    let PlaneFrame {
        centroid,
        axes: world_axes,
        scale,
        plane,
    } = plane_coordinates(points)?;
    let mean_bearing = bearings
        .iter()
        .map(|b| b.try_normalize(0.0).unwrap_or_else(Vector3::zeros))
        .sum::<Vector3<f64>>()
        .try_normalize(1e-12)?;
    let q_rot = rotation_to_z(&mean_bearing);
    let mut used_plane = Vec::with_capacity(points.len());
    let mut image = Vec::with_capacity(points.len());
    for (u, b) in plane.iter().zip(bearings) {
        let b = q_rot * b;
        if b.z > MIN_BEARING_Z * b.norm() {
            used_plane.push(*u);
            image.push(Vector2::new(b.x / b.z, b.y / b.z));
        }
    }
    if used_plane.len() < 4 {
        return None;
    }
    // Steps 2-5.
    let h = homography(&used_plane, &image)?;
    let (v, jac) = image_and_jacobian(&h)?;
    let (rotations, b_norm) = ippe_rotations(&v, &jac)?;
    // Step 6 and the map back to the world frame: X_c = Q^T (R' s A^T (X - c) + t') / s.
    let sim = Frame::central(centroid, scale);
    let mut poses: Vec<(f64, Pose)> = Vec::with_capacity(2);
    for r in rotations {
        let Some(t) = translation(&r, &used_plane, &image) else {
            continue;
        };
        let normalized = Pose::new(
            q_rot.transpose() * r * world_axes.transpose(),
            q_rot.transpose() * t,
        );
        let mut pose = sim.pose_to_original(&normalized);
        let mut cost = bearing_cost(&pose, points, bearings);
        if b_norm < FRONTO_PARALLEL_B {
            (pose, cost) = polished(pose, cost, points, bearings);
        }
        if pose.is_finite() && cost.is_finite() {
            poses.push((cost, pose));
        }
    }
    poses.sort_by(|a, b| a.0.total_cmp(&b.0));
    Some(poses.into_iter().map(|(_, p)| p).collect())
}

/// The centroid and mean-distance-sqrt(2) similarity of 2D points, as a homogeneous 3x3 matrix.
fn hartley_normalization(points: &[Vector2<f64>]) -> Option<Matrix3<f64>> {
    let n = points.len() as f64;
    let c = points.iter().sum::<Vector2<f64>>() / n;
    let mean = points.iter().map(|p| (p - c).norm()).sum::<f64>() / n;
    let s = std::f64::consts::SQRT_2 / mean;
    (s.is_finite() && s > 0.0)
        .then(|| Matrix3::new(s, 0.0, -s * c.x, 0.0, s, -s * c.y, 0.0, 0.0, 1.0))
}

/// The normalized DLT homography `H` with `(q, 1) ~ H (u, 1)` (step 2).
fn homography(plane: &[Vector2<f64>], image: &[Vector2<f64>]) -> Option<Matrix3<f64>> {
    let tp = hartley_normalization(plane)?;
    let ti = hartley_normalization(image)?;
    let mut ata = SMatrix::<f64, 9, 9>::zeros();
    for (u, q) in plane.iter().zip(image) {
        let x = tp * Vector3::new(u.x, u.y, 1.0);
        let y = ti * Vector3::new(q.x, q.y, 1.0);
        // The two rows of (y x H x) = 0 that are independent for y_3 = 1.
        let mut r1 = SVector::<f64, 9>::zeros();
        let mut r2 = SVector::<f64, 9>::zeros();
        for c in 0..3 {
            r1[3 + c] = -y.z * x[c];
            r1[6 + c] = y.y * x[c];
            r2[c] = y.z * x[c];
            r2[6 + c] = -y.x * x[c];
        }
        ata += r1 * r1.transpose() + r2 * r2.transpose();
    }
    if !ata.iter().all(|v| v.is_finite()) {
        return None;
    }
    let eig = SymmetricEigen::new(ata);
    let k = eig.eigenvalues.imin();
    let h = eig.eigenvectors.column(k);
    let hn = Matrix3::new(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], h[8]);
    let h = ti.try_inverse()? * hn * tp;
    let norm = h.norm();
    (norm > 0.0 && norm.is_finite()).then(|| h / norm)
}

/// The image `v` of the plane origin and the Jacobian `J` of the homography there (step 3).
fn image_and_jacobian(h: &Matrix3<f64>) -> Option<(Vector2<f64>, Matrix2<f64>)> {
    let h33 = h[(2, 2)];
    if h33.is_nan() || h33.abs() <= 1e-12 * h.norm() {
        return None;
    }
    let v = Vector2::new(h[(0, 2)] / h33, h[(1, 2)] / h33);
    let jac = Matrix2::new(
        (h[(0, 0)] - h[(2, 0)] * v.x) / h33,
        (h[(0, 1)] - h[(2, 1)] * v.x) / h33,
        (h[(1, 0)] - h[(2, 0)] * v.y) / h33,
        (h[(1, 1)] - h[(2, 1)] * v.y) / h33,
    );
    jac.iter().all(|x| x.is_finite()).then_some((v, jac))
}

/// The rotation about `z x (v, 1)` taking the z axis onto the ray through `(v, 1)`.
fn ray_rotation(v: &Vector2<f64>) -> Matrix3<f64> {
    let ray = Vector3::new(v.x, v.y, 1.0).normalize();
    let k = Vector3::z().cross(&ray); // |k| = sin(theta), ray.z = cos(theta) > 0
    let kx = k.cross_matrix();
    Matrix3::identity() + kx + kx * kx / (1.0 + ray.z)
}

/// The two IPPE rotations (plane frame to camera frame) from the image `v` of the plane origin and the Jacobian
/// `J` there (steps 4 and 5), and `|b|`.
fn ippe_rotations(v: &Vector2<f64>, jac: &Matrix2<f64>) -> Option<([Matrix3<f64>; 2], f64)> {
    let rv = ray_rotation(v);
    let b_mat = Matrix2::new(
        rv[(0, 0)] - v.x * rv[(2, 0)],
        rv[(0, 1)] - v.x * rv[(2, 1)],
        rv[(1, 0)] - v.y * rv[(2, 0)],
        rv[(1, 1)] - v.y * rv[(2, 1)],
    );
    let a = b_mat.try_inverse()? * jac;
    // Largest singular value of a 2x2 matrix in closed form.
    let f2 = a.norm_squared();
    let det = a.determinant();
    let gamma = (0.5 * (f2 + (f2 * f2 - 4.0 * det * det).max(0.0).sqrt())).sqrt();
    if !(gamma > 0.0 && gamma.is_finite()) {
        return None;
    }
    let r22 = a / gamma;
    let bb = Matrix2::identity() - r22.transpose() * r22;
    // b b^T = bb (rank one, positive semi-definite): take the square root on the larger diagonal entry.
    let (b11, b12, b22) = (bb[(0, 0)].max(0.0), bb[(0, 1)], bb[(1, 1)].max(0.0));
    let b = if b11 >= b22 {
        let b1 = b11.sqrt();
        Vector2::new(b1, if b1 > 0.0 { b12 / b1 } else { 0.0 })
    } else {
        let b2 = b22.sqrt();
        Vector2::new(b12 / b2, b2)
    };
    let rotation = |sign: f64| {
        let c1 = Vector3::new(r22[(0, 0)], r22[(1, 0)], sign * b.x);
        let c2 = Vector3::new(r22[(0, 1)], r22[(1, 1)], sign * b.y);
        rv * Matrix3::from_columns(&[c1, c2, c1.cross(&c2)])
    };
    Some(([rotation(1.0), rotation(-1.0)], b.norm()))
}

/// The translation of a rotation by linear least squares on `[I2 | -q_i] (R (u_i, 0) + t) = 0` (step 6).
fn translation(
    r: &Matrix3<f64>,
    plane: &[Vector2<f64>],
    image: &[Vector2<f64>],
) -> Option<Vector3<f64>> {
    let mut normal = Matrix3::zeros();
    let mut rhs = Vector3::zeros();
    for (u, q) in plane.iter().zip(image) {
        let m = Matrix3::new(1.0, 0.0, -q.x, 0.0, 1.0, -q.y, -q.x, -q.y, q.norm_squared());
        let x = r.column(0) * u.x + r.column(1) * u.y;
        normal += m;
        rhs -= m * x;
    }
    let t = normal.lu().solve(&rhs)?;
    t.iter().all(|x| x.is_finite()).then_some(t)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pose::rotation_angle;
    use crate::rng::Rng;

    #[test]
    fn ray_rotation_maps_z_onto_the_ray() {
        let v = Vector2::new(0.3, -0.7);
        let r = ray_rotation(&v);
        let ray = Vector3::new(v.x, v.y, 1.0).normalize();
        assert!((r * Vector3::z() - ray).norm() < 1e-15);
        assert!((r.transpose() * r - Matrix3::identity()).norm() < 1e-15);
    }

    #[test]
    fn tilted_plane_is_recovered_first() {
        let mut rng = Rng::new(5);
        let pose = Pose::from_center(
            crate::pose::matrix_from_rvec(&Vector3::new(2.6, 0.4, 0.1)),
            Vector3::new(0.3, -0.5, 4.0),
        );
        let pts: Vec<_> = (0..8)
            .map(|_| Vector3::new(rng.uniform_in(-1.0, 1.0), rng.uniform_in(-1.0, 1.0), 0.0))
            .collect();
        let bs: Vec<_> = pts.iter().map(|p| pose.transform(p).normalize()).collect();
        let sols = ippe(&pts, &bs);
        assert_eq!(sols.len(), 2);
        assert!(rotation_angle(&sols[0].rotation, &pose.rotation) < 1e-10);
        assert!((sols[0].translation - pose.translation).norm() < 1e-9);
    }
}
