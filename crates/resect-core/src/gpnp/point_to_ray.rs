//! The baselines of C.-S. Chen, W.-Y. Chang, "On pose recovery for generalized visual sensors", IEEE TPAMI 26(7),
//! 2004, Section 5 (Fig. 5b, 7a): Gauss-Newton ([`gauss_newton`]) and Levenberg-Marquardt
//! ([`levenberg_marquardt`]) on the point-to-ray objective of eq. (18), residual `(v v^T - I)(R P + t - c)`
//! (eq. 17) in the basis of the plane normal to `v` ([`crate::refine::rays`]). Gauss-Newton takes the undamped
//! step and halves it until the cost decreases (at most 30 halvings); both stop on the options of [`LmOptions`].

use crate::camera::Rays;
use crate::pose::Pose;
use crate::refine::rays::{minimize_on_rays, Objective};
use crate::refine::{LmOptions, LmResult};
use nalgebra::Vector3;

/// Gauss-Newton on eq. (18) from `start`.
pub fn gauss_newton(
    start: &Pose,
    points: &[Vector3<f64>],
    rays: &Rays,
    options: &LmOptions,
) -> LmResult {
    minimize_on_rays(start, points, rays, Objective::PointToRay, false, options)
}

/// Levenberg-Marquardt on eq. (18) from `start`.
pub fn levenberg_marquardt(
    start: &Pose,
    points: &[Vector3<f64>],
    rays: &Rays,
    options: &LmOptions,
) -> LmResult {
    minimize_on_rays(start, points, rays, Objective::PointToRay, true, options)
}
