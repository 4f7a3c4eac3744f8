//! The tolerances of the ranking of the minima one problem's starts reach, shared by every entry point (near-duplicates
//! merged by [`crate::pose::distinct_by`], in the problem's normalized frame).

/// Refined minima closer than this (rotation angle in radians, translation relative to its size in the normalized
/// frame) are one minimum. Refinements of one minimum from different starts stop up to about 1e-6 apart in flat
/// valleys (small n, large noise), and distinct local minima of a PnP problem lie degrees apart: a copy kept as
/// a second minimum would pass the ambiguity test at its own cost.
pub const SAME_MINIMUM: f64 = 1e-5;
/// Unrefined starts closer than this are one start.
pub const SAME_START: f64 = 1e-6;
