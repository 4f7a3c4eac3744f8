//! The ranking of the minima one problem's starts reach, shared by every entry point: non-finite poses dropped,
//! near-duplicates merged, in the problem's normalized frame.

use crate::pose::Pose;

/// Refined minima closer than this (rotation angle in radians, translation relative to its size in the normalized
/// frame) are one minimum.
pub const SAME_MINIMUM: f64 = 1e-7;
/// Unrefined starts closer than this are one start.
pub const SAME_START: f64 = 1e-6;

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
