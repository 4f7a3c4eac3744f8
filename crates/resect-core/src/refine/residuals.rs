//! The residuals the refinement minimizes, two per point, with their Jacobians in the pose increment `(w, t)`
//! of [`super::lm::apply_step`] (`R <- exp([w]x) R`, `t <- t + dt`, so that for `p = R X + t`: `dp/dw = -[R X]x`,
//! `dp/dt = I`):
//! - [`reprojection_residual`]: pixel minus observed pixel through any [`CameraModel`]; Jacobian
//!   `d pixel/d p * dp/d(w, t)` (the camera gives `d pixel/d p`).
//! - [`bearing_residual`]: the tangent-plane error of the observed unit bearing `b`: with `(u1, u2, b)` an
//!   orthonormal frame, `r = (u1 . p, u2 . p) / (b . p)`, the coordinates of `p` on the plane tangent to the unit
//!   sphere at `b` (the tangents of the angular error components; radians for small errors).
//!
//! A point that cannot be imaged (behind the camera, or outside the camera's valid domain) gets the constant
//! residual [`BEHIND_CAMERA_RESIDUAL_PX`] (pixels) or [`BEHIND_CAMERA_RESIDUAL_TANGENT`] (bearings) and no
//! Jacobian: steps that move points behind the camera are rejected, and no NaN can appear.

use crate::camera::{CameraModel, Pinhole};
use crate::geometry::tangent::tangent_basis;
use crate::pose::Pose;
use nalgebra::{Matrix2x3, Matrix2x6, Vector2, Vector3};

/// Residual (pixels, on the first coordinate) of a point that the camera cannot image.
pub const BEHIND_CAMERA_RESIDUAL_PX: f64 = 1e6;

/// Residual (tangent units, on the first coordinate) of a point behind its bearing (`b . p <= 0`).
pub const BEHIND_CAMERA_RESIDUAL_TANGENT: f64 = 1e3;

/// `d r/d p * dp/d(w, t)` without the 3 x 6 product: a row `a` of `d r/d p` gives the row `[rx x a, a]`
/// (`a^T (-[rx]x) = (rx x a)^T`).
#[inline(always)]
fn chain_point_jacobian(dr_dp: &Matrix2x3<f64>, rx: &Vector3<f64>) -> Matrix2x6<f64> {
    let row = |k: usize| {
        let a = Vector3::new(dr_dp[(k, 0)], dr_dp[(k, 1)], dr_dp[(k, 2)]);
        (rx.cross(&a), a)
    };
    let ((w0, a0), (w1, a1)) = (row(0), row(1));
    Matrix2x6::new(
        w0.x, w0.y, w0.z, a0.x, a0.y, a0.z, w1.x, w1.y, w1.z, a1.x, a1.y, a1.z,
    )
}

/// The pixel residual of one point and its Jacobian with respect to `(w, t)`; `None` for the Jacobian (and the
/// constant [`BEHIND_CAMERA_RESIDUAL_PX`]) when the camera cannot image the point.
pub fn reprojection_residual(
    pose: &Pose,
    point: &Vector3<f64>,
    pixel: &Vector2<f64>,
    camera: &dyn CameraModel,
) -> (Vector2<f64>, Option<Matrix2x6<f64>>) {
    let rx = pose.rotation * point;
    let p = rx + pose.translation;
    match camera.project_with_jacobian(&p) {
        Some((px, jp)) if px.iter().chain(jp.iter()).all(|v| v.is_finite()) => {
            (px - pixel, Some(chain_point_jacobian(&jp, &rx)))
        }
        _ => (Vector2::new(BEHIND_CAMERA_RESIDUAL_PX, 0.0), None),
    }
}

/// [`reprojection_error`] for a [`Pinhole`] camera, written out so that the refinement loop inlines it.
#[inline]
pub fn pinhole_error(
    pose: &Pose,
    point: &Vector3<f64>,
    pixel: &Vector2<f64>,
    camera: &Pinhole,
) -> Vector2<f64> {
    let p = pose.rotation * point + pose.translation;
    let iz = 1.0 / p.z;
    let r = Vector2::new(
        camera.fx * p.x * iz + camera.skew * p.y * iz + camera.cx - pixel.x,
        camera.fy * p.y * iz + camera.cy - pixel.y,
    );
    if p.z > 0.0 && iz.is_finite() && r.x.is_finite() && r.y.is_finite() {
        r
    } else {
        Vector2::new(BEHIND_CAMERA_RESIDUAL_PX, 0.0)
    }
}

/// The pixel residual of one point alone (what [`reprojection_residual`] gives, without the Jacobian).
pub fn reprojection_error(
    pose: &Pose,
    point: &Vector3<f64>,
    pixel: &Vector2<f64>,
    camera: &dyn CameraModel,
) -> Vector2<f64> {
    match camera.project(&pose.transform(point)) {
        Some(px) if px.iter().all(|v| v.is_finite()) => px - pixel,
        _ => Vector2::new(BEHIND_CAMERA_RESIDUAL_PX, 0.0),
    }
}

/// The tangent-plane residual of one point against its bearing and the Jacobian with respect to `(w, t)`;
/// `None` for the Jacobian (and the constant [`BEHIND_CAMERA_RESIDUAL_TANGENT`]) when `b . p <= 0`.
pub fn bearing_residual(
    pose: &Pose,
    point: &Vector3<f64>,
    bearing: &Vector3<f64>,
) -> (Vector2<f64>, Option<Matrix2x6<f64>>) {
    let behind = (Vector2::new(BEHIND_CAMERA_RESIDUAL_TANGENT, 0.0), None);
    let Some(b) = bearing.try_normalize(0.0) else {
        return behind;
    };
    let rx = pose.rotation * point;
    let p = rx + pose.translation;
    let q = b.dot(&p);
    if !q.is_finite() || q <= 0.0 {
        return behind;
    }
    let (u1, u2) = tangent_basis(&b);
    let (a1, a2) = (u1.dot(&p), u2.dot(&p));
    let r = Vector2::new(a1 / q, a2 / q);
    let iq2 = 1.0 / (q * q);
    let d1 = u1 / q - b * (a1 * iq2);
    let d2 = u2 / q - b * (a2 * iq2);
    let dr_dp = Matrix2x3::from_rows(&[d1.transpose(), d2.transpose()]);
    (r, Some(chain_point_jacobian(&dr_dp, &rx)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::refine::lm::apply_step;
    use crate::refine::tests::scene;
    use crate::refine::{refine_bearings, LmOptions, Termination};
    use crate::rng::Rng;
    use nalgebra::Vector6;

    fn numeric_jacobian(f: impl Fn(&Pose) -> Vector2<f64>, pose: &Pose) -> Matrix2x6<f64> {
        let mut j = Matrix2x6::zeros();
        for k in 0..6 {
            let h = 1e-6;
            let mut d = Vector6::zeros();
            d[k] = h;
            let plus = f(&apply_step(pose, &d));
            d[k] = -h;
            let minus = f(&apply_step(pose, &d));
            j.set_column(k, &((plus - minus) / (2.0 * h)));
        }
        j
    }

    #[test]
    fn analytic_jacobians_match_finite_differences() {
        let mut rng = Rng::new(31);
        let cam = Pinhole {
            fx: 800.0,
            fy: 780.0,
            cx: 320.0,
            cy: 240.0,
            skew: 0.5,
        };
        let (pose, pts) = scene(&mut rng, 20, 1.0);
        for x in &pts {
            let px = Vector2::new(300.0, 200.0);
            let (_, ja) = reprojection_residual(&pose, x, &px, &cam);
            let jn = numeric_jacobian(|p| reprojection_residual(p, x, &px, &cam).0, &pose);
            let ja = ja.unwrap();
            assert!((ja - jn).norm() < 1e-6 * ja.norm(), "pixel: {ja} vs {jn}");
            let b = (pose.transform(x) + Vector3::new(0.05, -0.03, 0.02)).normalize();
            let (_, ja) = bearing_residual(&pose, x, &b);
            let jn = numeric_jacobian(|p| bearing_residual(p, x, &b).0, &pose);
            let ja = ja.unwrap();
            assert!((ja - jn).norm() < 1e-6 * ja.norm(), "bearing: {ja} vs {jn}");
        }
    }

    #[test]
    fn points_behind_the_camera_give_a_finite_penalty() {
        let cam = Pinhole::new(800.0, 800.0, 320.0, 240.0);
        let pose = Pose::identity();
        let x = Vector3::new(0.0, 0.0, -5.0);
        let (r, j) = reprojection_residual(&pose, &x, &Vector2::new(320.0, 240.0), &cam);
        assert_eq!(r.norm(), BEHIND_CAMERA_RESIDUAL_PX);
        assert!(j.is_none());
        let (r, j) = bearing_residual(&pose, &x, &Vector3::z());
        assert_eq!(r.norm(), BEHIND_CAMERA_RESIDUAL_TANGENT);
        assert!(j.is_none());
        let mismatched = refine_bearings(&pose, &[x, x], &[Vector3::z()], &LmOptions::default());
        assert_eq!(mismatched.termination, Termination::InvalidInput);
    }
}
