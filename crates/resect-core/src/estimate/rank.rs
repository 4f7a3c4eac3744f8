//! The tolerances of the ranking of the minima one problem's starts reach, shared by every entry point (near-duplicates
//! merged by [`crate::pose::distinct_by`], in the problem's normalized frame).

/// Refined minima closer than this (rotation angle in radians, translation relative to its size in the normalized
/// frame) are one minimum.
pub const SAME_MINIMUM: f64 = 1e-7;
/// Unrefined starts closer than this are one start.
pub const SAME_START: f64 = 1e-6;
