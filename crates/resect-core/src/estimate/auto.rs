//! The parameters of `auto`, central and generalized alike: a fast path of minimal-solver starts on a few
//! triples, scored on a strided subset of the points, the best refined and tested ([`super::verdict`]); the full
//! multi-start when the test fails. One set of values for both paths; where the two differ, the name says which
//! path the value is for.

/// Up to this many points the fast path solves the minimal problem (P3P, NP3P) on every triple (C(5, 3) = 10).
pub const FAST_ALL_TRIPLES_UP_TO: usize = 6;
/// The most points a start of the fast path is scored on.
pub const SCORE_POINTS: usize = 24;
/// Distinct starts the fast path refines up to [`FAST_ALL_TRIPLES_UP_TO`] points (per stage).
pub const REFINED_SMALL: usize = 16;
/// Distinct starts the fast path refines above [`FAST_ALL_TRIPLES_UP_TO`] points (per stage).
pub const REFINED_LARGE: usize = 1;
/// Above [`FAST_ALL_TRIPLES_UP_TO`] points, a start whose score exceeds the best one's by this factor is not
/// refined (a pose in the basin of another minimum of a well-determined problem scores far worse).
pub const SCORE_RATIO: f64 = 10.0;
/// Starts closer than this (radians) in attitude count as one.
pub const DISTINCT_START_ANGLE: f64 = 0.02;
/// Significance of the fit test of the fast answer: a cost the noise explains at this level is accepted.
pub const FIT_SIGNIFICANCE: f64 = 1e-3;
/// Significance at which a second minimum counts as explained by the noise (an ambiguous problem); the default
/// of the central `ambiguity_significance`.
pub const AMBIGUITY_SIGNIFICANCE: f64 = 0.05;
/// The attitude must be pinned down to this (degrees) at two standard deviations; the default of the central
/// `ambiguity_angle_deg` (the crane paper's bad-pose bound).
pub const AMBIGUITY_ANGLE_DEG: f64 = 10.0;

/// Central fast path: random triples beside the widest one above [`FAST_ALL_TRIPLES_UP_TO`] points.
pub const CENTRAL_RANDOM_TRIPLES: usize = 2;
/// Central fast path: random triples above [`PRE_REFINE_ABOVE`] points: none. The widest triple is the best
/// conditioned, its start is refined on a subset before all points, and an answer that fails the fit test sends
/// the problem to the full multi-start anyway.
pub const CENTRAL_RANDOM_TRIPLES_PRE_REFINED: usize = 0;
/// Central fast path: above this many points the starts are first refined on the [`pre_refine_indices`] points.
pub const PRE_REFINE_ABOVE: usize = 4 * SCORE_POINTS;
/// Central fast path: the share of the points the starts are pre-refined on (one in this many).
const PRE_REFINE_SHARE: usize = 16;
/// Central fast path: the most points the starts are pre-refined on.
const PRE_REFINE_MOST: usize = 1024;
/// Central full path: up to this many points P3P runs on every triple (C(8, 3) = 56 triples).
pub const FULL_ALL_TRIPLES_UP_TO: usize = 8;

/// Generalized fast path: random triples of the second stage above [`FAST_ALL_TRIPLES_UP_TO`] points.
pub const GENERALIZED_RANDOM_TRIPLES: usize = 3;
/// Generalized fast path: the noise of the ray directions the fit test assumes when the caller gives none
/// (radians per tangent component, about 0.6 degrees): a wrong minimum of a well-posed problem fits far worse,
/// and noisier data takes the full search.
pub const DEFAULT_SIGMA_RAD: f64 = 0.01;

/// How many starts a stage of the fast path refines for `n` points.
pub fn refined_starts(n: usize) -> usize {
    if n <= FAST_ALL_TRIPLES_UP_TO {
        REFINED_SMALL
    } else {
        REFINED_LARGE
    }
}

/// The indices of `m` points (at most `n`) evenly strided over `n`.
pub fn strided(n: usize, m: usize) -> Vec<usize> {
    let m = m.min(n);
    (0..m).map(|k| k * n / m).collect()
}

/// The indices of at most [`SCORE_POINTS`] points evenly strided over `n`.
pub fn score_indices(n: usize) -> Vec<usize> {
    strided(n, SCORE_POINTS)
}

/// The indices of the points the central starts are refined on first: `n / PRE_REFINE_SHARE` evenly strided, at
/// least [`SCORE_POINTS`] and at most `PRE_REFINE_MOST` (it leaves the refinement on all points two steps from
/// its minimum).
pub fn pre_refine_indices(n: usize) -> Vec<usize> {
    strided(
        n,
        (n / PRE_REFINE_SHARE).clamp(SCORE_POINTS, PRE_REFINE_MOST),
    )
}

/// Every triple of `0..n`, as indices in `order` (`order.len() == n`).
pub fn all_triples(order: &[usize]) -> Vec<[usize; 3]> {
    let n = order.len();
    let mut out = Vec::with_capacity(n * n.saturating_sub(1) * n.saturating_sub(2) / 6);
    for i in 0..n {
        for j in i + 1..n {
            for k in j + 1..n {
                out.push([order[i], order[j], order[k]]);
            }
        }
    }
    out
}
