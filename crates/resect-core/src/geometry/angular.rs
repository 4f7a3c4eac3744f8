//! The angular cost that ranks candidate poses against bearings.

use crate::pose::Pose;
use nalgebra::Vector3;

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
