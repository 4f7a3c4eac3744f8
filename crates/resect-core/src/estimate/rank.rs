//! The tolerances of the ranking of the minima one problem's starts reach, shared by every entry point (near-duplicates
//! merged by [`crate::pose::distinct_by`], in the problem's normalized frame), and that ranking ([`ranked_minima`]).

use crate::geometry::frame::Frame;
use crate::pose::{distinct_by, Pose};
use crate::refine::LmResult;

/// Refined minima closer than this (rotation angle in radians, translation relative to its size in the normalized
/// frame) are one minimum. Refinements of one minimum from different starts stop up to about 1e-6 apart in flat
/// valleys (small n, large noise), and distinct local minima of a PnP problem lie degrees apart: a copy kept as
/// a second minimum would pass the ambiguity test at its own cost.
pub const SAME_MINIMUM: f64 = 1e-5;
/// Unrefined starts closer than this are one start.
pub const SAME_START: f64 = 1e-6;

/// The refined results ranked: finite costs only, poses that put every point in front first (`in_front`), then by
/// cost; copies within [`SAME_MINIMUM`] (in `frame`'s normalized coordinates) merged. A mirror pose with points
/// behind is dropped when a pose in front exists, and a refinement stopped short (the iteration limit, no
/// progress) is no second minimum: the best stands whatever it is, with its `converged`.
pub(crate) fn ranked_minima(
    results: Vec<LmResult>,
    in_front: impl Fn(&Pose) -> bool,
    frame: &Frame,
) -> Vec<(bool, LmResult)> {
    let mut results: Vec<(bool, LmResult)> = results
        .into_iter()
        .filter(|r| r.cost.is_finite())
        .map(|r| (in_front(&r.pose), r))
        .collect();
    results.sort_by(|(fa, a), (fb, b)| fb.cmp(fa).then(a.cost.total_cmp(&b.cost)));
    let mut distinct = distinct_by(results, SAME_MINIMUM, |(_, r)| {
        frame.pose_to_normalized(&r.pose)
    });
    if distinct.first().is_some_and(|(in_front, _)| *in_front) {
        distinct.retain(|(in_front, _)| *in_front);
    }
    let mut k = 0;
    distinct.retain(|(_, r)| {
        k += 1;
        k == 1 || r.converged
    });
    distinct
}
