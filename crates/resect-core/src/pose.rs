//! The pose type (world -> camera) and every rotation form the project speaks.
//!
//! Convention: `X_c = R X_w + t`, camera looking along +z, x right, y down. The camera centre is `C = -R^T t`.
//!
//! Rotation forms: matrix; unit quaternion (w, x, y, z), Hamilton, active; rotation vector (OpenCV rvec);
//! the Euler angles alpha, beta, gamma of Wang & Zhao 2019 (IEEE Access 7, eq. 7 and 9: rotations about y, x, z,
//! `R = R_gamma R_beta R_alpha`) and omega-phi-kappa (Wolf & Dewitt, `M = R_kappa R_phi R_omega`). Both Euler forms
//! are defined on the photogrammetric rotation `R_photo = diag(1, -1, -1) R` of a camera that looks along -Z with
//! y up, as the crane paper writes its collinearity equation (its eq. 1-3: `p' = R_photo (p - p_s)`).

use nalgebra::{Matrix3, Vector3};

/// A rigid transform world -> camera: `X_c = rotation * X_w + translation`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Rotation world -> camera.
    pub rotation: Matrix3<f64>,
    /// Translation world -> camera.
    pub translation: Vector3<f64>,
}

impl Default for Pose {
    fn default() -> Self {
        Self::identity()
    }
}

impl Pose {
    /// The identity transform.
    pub fn identity() -> Self {
        Self {
            rotation: Matrix3::identity(),
            translation: Vector3::zeros(),
        }
    }

    /// A pose from its rotation and translation.
    pub fn new(rotation: Matrix3<f64>, translation: Vector3<f64>) -> Self {
        Self {
            rotation,
            translation,
        }
    }

    /// A pose from its rotation and camera centre: `t = -R C`.
    pub fn from_center(rotation: Matrix3<f64>, center: Vector3<f64>) -> Self {
        Self {
            rotation,
            translation: -(rotation * center),
        }
    }

    /// The camera centre in world coordinates, `C = -R^T t`.
    pub fn center(&self) -> Vector3<f64> {
        -(self.rotation.transpose() * self.translation)
    }

    /// The inverse transform camera -> world.
    pub fn inverse(&self) -> Self {
        let rt = self.rotation.transpose();
        Self {
            rotation: rt,
            translation: -(rt * self.translation),
        }
    }

    /// `self ∘ other`: first `other`, then `self`.
    pub fn compose(&self, other: &Pose) -> Self {
        Self {
            rotation: self.rotation * other.rotation,
            translation: self.rotation * other.translation + self.translation,
        }
    }

    /// Transform a world point into the camera frame.
    pub fn transform(&self, point: &Vector3<f64>) -> Vector3<f64> {
        self.rotation * point + self.translation
    }

    /// The unit quaternion (w, x, y, z) of the rotation, with w >= 0.
    pub fn quaternion(&self) -> [f64; 4] {
        quaternion_from_matrix(&self.rotation)
    }

    /// The rotation vector (OpenCV rvec) of the rotation.
    pub fn rvec(&self) -> Vector3<f64> {
        rvec_from_matrix(&self.rotation)
    }

    /// The crane paper's alpha, beta, gamma (radians) of this pose's photogrammetric rotation.
    pub fn euler_yxz(&self) -> [f64; 3] {
        euler_yxz_from_matrix(&photo_from_cv(&self.rotation))
    }

    /// Omega, phi, kappa (radians) of this pose's photogrammetric rotation.
    pub fn omega_phi_kappa(&self) -> [f64; 3] {
        omega_phi_kappa_from_matrix(&photo_from_cv(&self.rotation))
    }

    /// A pose from the photogrammetric rotation `R_photo` (camera looking along -Z, y up) and the camera centre.
    pub fn from_photogrammetric(rotation_photo: &Matrix3<f64>, center: &Vector3<f64>) -> Self {
        Self::from_center(photo_from_cv(rotation_photo), *center)
    }

    /// The photogrammetric rotation `R_photo` and the camera centre of this pose.
    pub fn to_photogrammetric(&self) -> (Matrix3<f64>, Vector3<f64>) {
        (photo_from_cv(&self.rotation), self.center())
    }

    /// Whether every entry of the rotation and the translation is finite.
    pub fn is_finite(&self) -> bool {
        self.rotation
            .iter()
            .chain(self.translation.iter())
            .all(|v| v.is_finite())
    }

    /// Whether two poses of a unit-sized scene (a problem's normalized frame) count as one: rotations less than
    /// `tolerance` radians apart and translations less than `tolerance (1 + the larger norm)` apart.
    pub fn same_as(&self, other: &Pose, tolerance: f64) -> bool {
        let scale = 1.0 + self.translation.norm().max(other.translation.norm());
        rotations_within(&self.rotation, &other.rotation, tolerance)
            && (self.translation - other.translation).norm() < tolerance * scale
    }
}

/// The items in order with those whose pose (`pose_of`, in a normalized frame) is not finite or within
/// `tolerance` of an earlier one's dropped.
pub fn distinct_by<T>(items: Vec<T>, tolerance: f64, pose_of: impl Fn(&T) -> Pose) -> Vec<T> {
    let mut kept: Vec<(Pose, T)> = Vec::with_capacity(items.len());
    for item in items {
        let pose = pose_of(&item);
        if pose.is_finite() && !kept.iter().any(|(q, _)| q.same_as(&pose, tolerance)) {
            kept.push((pose, item));
        }
    }
    kept.into_iter().map(|(_, item)| item).collect()
}

/// `diag(1, -1, -1) R`: turns our rotation into the photogrammetric one and back (the map is its own inverse).
pub fn photo_from_cv(rotation: &Matrix3<f64>) -> Matrix3<f64> {
    let mut m = *rotation;
    for j in 0..3 {
        m[(1, j)] = -m[(1, j)];
        m[(2, j)] = -m[(2, j)];
    }
    m
}

/// The rotation matrix of a quaternion (w, x, y, z); the quaternion is normalized first (crane paper eq. 8).
pub fn matrix_from_quaternion(q: [f64; 4]) -> Matrix3<f64> {
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    let (w, x, y, z) = (q[0] / n, q[1] / n, q[2] / n, q[3] / n);
    Matrix3::new(
        w * w + x * x - y * y - z * z,
        2.0 * (x * y - w * z),
        2.0 * (x * z + w * y),
        2.0 * (x * y + w * z),
        w * w - x * x + y * y - z * z,
        2.0 * (y * z - w * x),
        2.0 * (x * z - w * y),
        2.0 * (y * z + w * x),
        w * w - x * x - y * y + z * z,
    )
}

/// The unit quaternion (w, x, y, z), w >= 0, of a rotation matrix (Shepperd's branch on the largest diagonal term).
pub fn quaternion_from_matrix(m: &Matrix3<f64>) -> [f64; 4] {
    let trace = m[(0, 0)] + m[(1, 1)] + m[(2, 2)];
    let q = if trace > 0.0 {
        let s = 2.0 * (trace + 1.0).sqrt();
        [
            0.25 * s,
            (m[(2, 1)] - m[(1, 2)]) / s,
            (m[(0, 2)] - m[(2, 0)]) / s,
            (m[(1, 0)] - m[(0, 1)]) / s,
        ]
    } else if m[(0, 0)] > m[(1, 1)] && m[(0, 0)] > m[(2, 2)] {
        let s = 2.0 * (1.0 + m[(0, 0)] - m[(1, 1)] - m[(2, 2)]).sqrt();
        [
            (m[(2, 1)] - m[(1, 2)]) / s,
            0.25 * s,
            (m[(0, 1)] + m[(1, 0)]) / s,
            (m[(0, 2)] + m[(2, 0)]) / s,
        ]
    } else if m[(1, 1)] > m[(2, 2)] {
        let s = 2.0 * (1.0 + m[(1, 1)] - m[(0, 0)] - m[(2, 2)]).sqrt();
        [
            (m[(0, 2)] - m[(2, 0)]) / s,
            (m[(0, 1)] + m[(1, 0)]) / s,
            0.25 * s,
            (m[(1, 2)] + m[(2, 1)]) / s,
        ]
    } else {
        let s = 2.0 * (1.0 + m[(2, 2)] - m[(0, 0)] - m[(1, 1)]).sqrt();
        [
            (m[(1, 0)] - m[(0, 1)]) / s,
            (m[(0, 2)] + m[(2, 0)]) / s,
            (m[(1, 2)] + m[(2, 1)]) / s,
            0.25 * s,
        ]
    };
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    let sign = if q[0] < 0.0 { -1.0 } else { 1.0 };
    [
        sign * q[0] / n,
        sign * q[1] / n,
        sign * q[2] / n,
        sign * q[3] / n,
    ]
}

/// The rotation matrix of a rotation vector (Rodrigues' formula, with its series near zero): a rotation for every
/// finite vector, however long (beyond 1e150 through the vector's unit axis, so that nothing overflows).
pub fn matrix_from_rvec(r: &Vector3<f64>) -> Matrix3<f64> {
    let theta = r.norm();
    if theta >= LONG_RVEC {
        return axis_angle_matrix(r);
    }
    let k = r.cross_matrix();
    let (a, b) = if theta < 1e-6 {
        let t2 = theta * theta;
        (1.0 - t2 / 6.0, 0.5 - t2 / 24.0)
    } else {
        (theta.sin() / theta, (1.0 - theta.cos()) / (theta * theta))
    };
    Matrix3::identity() + k * a + k * k * b
}

/// The length of a rotation vector from which Rodrigues' formula in `[r]x` gives way to the unit axis: `theta^2`
/// and the entries of `[r]x^2` overflow from 1.3e154 on (and the rotation, their product, is then NaN).
const LONG_RVEC: f64 = 1e150;

/// The rotation of a long rotation vector through its unit axis `k`, `I + sin(theta) [k]x + (1 - cos(theta))
/// [k]x^2`: the axis is taken from `r` scaled by its largest entry, and the angle, the length of `r`, is capped at
/// the largest float (a vector of three entries near it is longer).
fn axis_angle_matrix(r: &Vector3<f64>) -> Matrix3<f64> {
    let largest = r.amax();
    let scaled = r / largest;
    let length = scaled.norm();
    let k = (scaled / length).cross_matrix();
    let (sin, cos) = (largest * length).min(f64::MAX).sin_cos();
    Matrix3::identity() + k * sin + k * k * (1.0 - cos)
}

/// The rotation vector (axis times angle in [0, pi]) of a rotation matrix, through its quaternion so that it is
/// accurate at every angle, including near 0 and near pi.
pub fn rvec_from_matrix(m: &Matrix3<f64>) -> Vector3<f64> {
    let q = quaternion_from_matrix(m);
    let v = Vector3::new(q[1], q[2], q[3]);
    let s = v.norm();
    if s < 1e-300 {
        return Vector3::zeros();
    }
    let angle = 2.0 * s.atan2(q[0]);
    v * (angle / s)
}

/// The crane paper's eq. 7: `R = R_gamma R_beta R_alpha` (alpha about y, beta about x, gamma about z), radians.
pub fn matrix_from_euler_yxz(angles: [f64; 3]) -> Matrix3<f64> {
    let (sa, ca) = angles[0].sin_cos();
    let (sb, cb) = angles[1].sin_cos();
    let (sg, cg) = angles[2].sin_cos();
    Matrix3::new(
        ca * cg - sa * sb * sg,
        cb * sg,
        sa * cg + ca * sb * sg,
        -ca * sg - sa * sb * cg,
        cb * cg,
        -sa * sg + ca * sb * cg,
        -sa * cb,
        -sb,
        ca * cb,
    )
}

/// The crane paper's eq. 9, inverse of eq. 7: alpha, beta, gamma (radians) of a rotation matrix, with four-quadrant
/// arctangents. At beta = +-90 deg only alpha +- gamma is determined; gamma is then set to 0.
pub fn euler_yxz_from_matrix(m: &Matrix3<f64>) -> [f64; 3] {
    let cos_beta = m[(2, 0)].hypot(m[(2, 2)]);
    let beta = (-m[(2, 1)]).atan2(cos_beta);
    if cos_beta > 1e-12 {
        [
            (-m[(2, 0)]).atan2(m[(2, 2)]),
            beta,
            m[(0, 1)].atan2(m[(1, 1)]),
        ]
    } else {
        [m[(0, 2)].atan2(m[(0, 0)]), beta, 0.0]
    }
}

/// Omega, phi, kappa (radians) to the rotation `M = R_kappa R_phi R_omega` (Wolf & Dewitt, Elements of
/// Photogrammetry, eq. C-33): omega about x, then phi about the once-rotated y, then kappa about the twice-rotated z.
pub fn matrix_from_omega_phi_kappa(angles: [f64; 3]) -> Matrix3<f64> {
    let (so, co) = angles[0].sin_cos();
    let (sp, cp) = angles[1].sin_cos();
    let (sk, ck) = angles[2].sin_cos();
    Matrix3::new(
        cp * ck,
        co * sk + so * sp * ck,
        so * sk - co * sp * ck,
        -cp * sk,
        co * ck - so * sp * sk,
        so * ck + co * sp * sk,
        sp,
        -so * cp,
        co * cp,
    )
}

/// Inverse of [`matrix_from_omega_phi_kappa`]. At phi = +-90 deg only omega +- kappa is determined; kappa is then 0.
pub fn omega_phi_kappa_from_matrix(m: &Matrix3<f64>) -> [f64; 3] {
    let cos_phi = m[(2, 1)].hypot(m[(2, 2)]);
    let phi = m[(2, 0)].atan2(cos_phi);
    if cos_phi > 1e-12 {
        [
            (-m[(2, 1)]).atan2(m[(2, 2)]),
            phi,
            (-m[(1, 0)]).atan2(m[(0, 0)]),
        ]
    } else {
        [m[(1, 2)].atan2(m[(1, 1)]), phi, 0.0]
    }
}

/// The rotation nearest to `m` in the Frobenius norm (SVD, with the sign of the last singular vector fixed so that
/// the determinant is +1).
pub fn nearest_rotation(m: &Matrix3<f64>) -> Matrix3<f64> {
    let svd = m.svd(true, true);
    let (u, v_t) = (svd.u.unwrap(), svd.v_t.unwrap());
    let mut d = Matrix3::identity();
    if (u * v_t).determinant() < 0.0 {
        d[(2, 2)] = -1.0;
    }
    u * d * v_t
}

/// The geodesic angle (radians) of the rotation taking `a` to `b`.
pub fn rotation_angle(a: &Matrix3<f64>, b: &Matrix3<f64>) -> f64 {
    rvec_from_matrix(&(a.transpose() * b)).norm()
}

/// Whether the rotation taking `a` to `b` turns by less than `angle` (radians, at most pi): [`rotation_angle`]
/// `< angle` without its logarithm, from `|a - b|_F^2 = 8 sin^2(theta / 2)` (accurate for small angles, where
/// it reads the differences of the entries directly).
pub fn rotations_within(a: &Matrix3<f64>, b: &Matrix3<f64>, angle: f64) -> bool {
    let half = (0.5 * angle).sin();
    (a - b).norm_squared() < 8.0 * half * half
}

#[cfg(test)]
mod tests {
    use super::*;

    fn is_rotation(m: &Matrix3<f64>) -> bool {
        (m.transpose() * m - Matrix3::identity()).amax() < 1e-12
            && (m.determinant() - 1.0).abs() < 1e-12
    }

    #[test]
    fn every_finite_rotation_vector_gives_a_rotation() {
        for r in [
            Vector3::new(1e200, 0.0, 0.0),
            Vector3::new(-1.3e154, 2e153, 7.0),
            Vector3::new(f64::MAX, -f64::MAX, f64::MAX),
            Vector3::new(0.0, 0.0, -f64::MAX),
        ] {
            let m = matrix_from_rvec(&r);
            assert!(is_rotation(&m), "{r:?}: {m:?}");
            // a turn about the vector's own axis
            let axis = r / r.amax();
            assert!((m * axis - axis).amax() < 1e-12, "{r:?}: {m:?}");
        }
    }

    #[test]
    fn rotations_within_an_angle_agree_with_the_rotation_angle() {
        let mut rng = crate::rng::Rng::new(7);
        for k in 0..2000 {
            let a = rng.rotation();
            // turns from 1e-9 to 3 rad, each tested against bounds 1 % either side of it
            let theta = 1e-9 * (3e9f64).powf(k as f64 / 2000.0);
            let axis = Vector3::new(rng.normal(), rng.normal(), rng.normal()).normalize();
            let b = matrix_from_rvec(&(axis * theta)) * a;
            let angle = rotation_angle(&a, &b);
            assert!(
                (angle - theta).abs() <= 1e-6 * theta + 1e-15,
                "{theta:e}: {angle:e}"
            );
            assert!(rotations_within(&a, &b, 1.01 * theta), "{theta:e}");
            assert!(!rotations_within(&a, &b, 0.99 * theta), "{theta:e}");
        }
    }
}
