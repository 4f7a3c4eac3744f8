//! Helpers shared by the integration tests (each test file includes them with `mod common;`): pose errors against
//! a known truth, in the several meanings the tests assert on; `solve_pnp` options; small scene pieces; the stats
//! of a solution; medians.

// Each test file is a crate of its own and uses only some of these helpers; the rest would warn as dead code.
#![allow(dead_code)]

use nalgebra::{Matrix3, Vector3};
use resect_core::camera::Pinhole;
use resect_core::estimate::SolveOptions;
use resect_core::pose::{rotation_angle, Pose};
use resect_core::report::Stat;
use resect_core::sim;

// ---------------------------------------------------------------------------------------------------------------
// Pose errors

/// Rotation angle between the attitudes (rad), and the distance between the camera centres relative to the true
/// centre's distance from the world origin.
pub fn rotation_and_centre_error(truth: &Pose, pose: &Pose) -> (f64, f64) {
    let c = truth.center();
    (
        rotation_angle(&truth.rotation, &pose.rotation),
        (pose.center() - c).norm() / c.norm(),
    )
}

/// Rotation angle between the attitudes (rad), and the difference of the translations relative to the true
/// translation's norm (a zero true translation divides by 1e-300 rather than by zero).
pub fn rotation_and_translation_error(truth: &Pose, pose: &Pose) -> (f64, f64) {
    let rot = rotation_angle(&truth.rotation, &pose.rotation);
    let tr = (truth.translation - pose.translation).norm() / truth.translation.norm().max(1e-300);
    (rot, tr)
}

/// The larger of the two errors of [`rotation_and_translation_error`]: one number to hold against a tolerance.
pub fn rotation_or_translation_error(truth: &Pose, pose: &Pose) -> f64 {
    let (rot, tr) = rotation_and_translation_error(truth, pose);
    rot.max(tr)
}

/// The smallest [`rotation_or_translation_error`] over `poses` (infinite when there is none): how close the
/// nearest of several solutions comes to the truth.
pub fn best_rotation_or_translation_error(truth: &Pose, poses: &[Pose]) -> f64 {
    poses
        .iter()
        .map(|p| rotation_or_translation_error(truth, p))
        .fold(f64::INFINITY, f64::min)
}

/// Rotation angle between the attitudes in degrees, and the absolute distance between the translations (in the
/// scene's units, not relative).
pub fn rotation_deg_and_translation_distance(truth: &Pose, pose: &Pose) -> (f64, f64) {
    (
        rotation_angle(&truth.rotation, &pose.rotation).to_degrees(),
        (truth.translation - pose.translation).norm(),
    )
}

/// Whether one of `poses` is the truth to 1e-6: the rotation angle (rad), and the centre relative to the true
/// centre's distance from the origin (or absolutely, within a unit of the origin).
pub fn finds_truth(poses: &[Pose], truth: &Pose) -> bool {
    let scale = truth.center().norm().max(1.0);
    poses.iter().any(|p| {
        rotation_angle(&p.rotation, &truth.rotation) < 1e-6
            && (p.center() - truth.center()).norm() < 1e-6 * scale
    })
}

/// Whether every entry of the pose's rotation and translation is finite.
pub fn is_finite_pose(pose: &Pose) -> bool {
    pose.rotation
        .iter()
        .chain(pose.translation.iter())
        .all(|v| v.is_finite())
}

// ---------------------------------------------------------------------------------------------------------------
// Problems

/// `solve_pnp` options without the final Levenberg-Marquardt refinement: the method's own answer.
pub fn unrefined() -> SolveOptions {
    SolveOptions {
        refine: false,
        ..SolveOptions::default()
    }
}

/// The pinhole camera of the crane paper's simulation protocol (`sim::wang_zhao_scene`): 800 px focal length, the
/// principal point at the centre of the 640 x 480 image.
pub fn wang_zhao_camera() -> Pinhole {
    Pinhole::new(
        sim::WANG_ZHAO_FOCAL_PX,
        sim::WANG_ZHAO_FOCAL_PX,
        0.5 * (sim::WANG_ZHAO_WIDTH as f64 - 1.0),
        0.5 * (sim::WANG_ZHAO_HEIGHT as f64 - 1.0),
    )
}

/// Six points on one line, `(i, 2 i, 1)` for i = 0..5: the degenerate configuration every PnP method must reject.
pub fn collinear_points() -> Vec<Vector3<f64>> {
    (0..6)
        .map(|i| Vector3::new(i as f64, 2.0 * i as f64, 1.0))
        .collect()
}

/// A camera at `centre` looking at `target`, the image's up along +Z (x = z cross Z, y = z cross x).
pub fn looking_at(centre: Vector3<f64>, target: Vector3<f64>) -> Pose {
    let z = (target - centre).normalize();
    let x = z.cross(&Vector3::z()).normalize();
    let y = z.cross(&x);
    Pose::from_center(
        Matrix3::from_rows(&[x.transpose(), y.transpose(), z.transpose()]),
        centre,
    )
}

// ---------------------------------------------------------------------------------------------------------------
// Solutions and statistics

/// The value a solution's stats (central or generalized) hold under `key`, if any.
pub fn stat(stats: &[(&str, Stat)], key: &str) -> Option<Stat> {
    stats
        .iter()
        .find(|(k, _)| *k == key)
        .map(|(_, v)| v.clone())
}

/// The median: the middle value, or the mean of the two middle values of an even count. Sorts `v`.
pub fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// The upper median: the value at index `len / 2` once sorted (the median of an odd count, the upper of the two
/// middle values of an even one). Sorts `v`.
pub fn upper_median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}
