//! The fast path of `auto`: a few Lambda Twist P3P starts (Persson & Nordberg, ECCV 2018) ranked on the data,
//! the best of them refined by Levenberg-Marquardt, and a cheap test of whether the answer can be trusted.
//!
//! Starts: every triple of up to [`ALL_TRIPLES_UP_TO`] points, else the widest triple and a few seeded random
//! ones (none above [`PRE_REFINE_ABOVE`] points). Each P3P pose is scored by the angular cost
//! ([`bearing_cost_until`]) on at most `SCORE_POINTS` evenly spread points, and the best [`REFINED_SMALL`] (small
//! n) or [`REFINED_LARGE`] distinct starts are refined.
//!
//! The answer is kept only when the problem is easy: non-coplanar points, every point in front of the camera, a
//! cost the noise explains (the chi-square test of [`super::is_explained_by_noise`] at [`FIT_SIGNIFICANCE`]) and
//! no ambiguity (no other refined minimum the noise explains, an attitude the noise pins down). Otherwise `auto`
//! runs its full multi-start ([`super::auto::auto_starts`]), so the hard problems get the same answer as before.

use super::geometry::bearing_cost_until;
use super::p3p::{p3p, widest_triple};
use crate::pose::{rotation_angle, Pose};
use crate::refine::LmOptions;
use crate::rng::Rng;
use nalgebra::Vector3;

/// Up to this many points the fast path solves P3P on every triple (C(5, 3) = 10).
pub const ALL_TRIPLES_UP_TO: usize = 5;
/// Random triples beside the widest one above [`ALL_TRIPLES_UP_TO`] points.
const RANDOM_TRIPLES: usize = 2;
/// Random triples above [`PRE_REFINE_ABOVE`] points: none. The widest triple is the best conditioned, its start
/// is refined on a subset before all points, and an answer that fails the fit test sends the problem to the full
/// multi-start anyway (on the crane paper's scenes, n = 100 to 1000 at 1 to 20 px with the matching sigma, the
/// widest triple alone was accepted in every one of 300 scenes per case).
const RANDOM_TRIPLES_PRE_REFINED: usize = 0;
/// The most points a start is scored on.
const SCORE_POINTS: usize = 24;
/// Distinct starts refined for up to [`ALL_TRIPLES_UP_TO`] points.
pub const REFINED_SMALL: usize = 2;
/// Distinct starts refined for more points.
pub const REFINED_LARGE: usize = 1;
/// Above [`ALL_TRIPLES_UP_TO`] points, a start whose score exceeds the best one's by this factor is not refined
/// (a P3P pose in the basin of another minimum of a well-determined problem scores far worse).
const SCORE_RATIO: f64 = 10.0;
/// Starts closer than this (radians) in attitude count as one.
const DISTINCT_ANGLE: f64 = 0.02;
/// Significance of the fit test of the fast answer: a cost the noise explains at this level is accepted.
pub const FIT_SIGNIFICANCE: f64 = 1e-3;

/// The starts of the fast path (poses of the normalized scene), best score first, at most `keep` of them, each
/// at least `DISTINCT_ANGLE` from the ones before it in attitude, and above [`ALL_TRIPLES_UP_TO`] points none
/// scoring beyond `SCORE_RATIO` times the best. `bearings` may be any finite non-zero directions: the few read are
/// scaled to unit length here.
pub fn fast_starts(points: &[Vector3<f64>], bearings: &[Vector3<f64>], keep: usize) -> Vec<Pose> {
    let n = points.len();
    if n < 3 || bearings.len() != n {
        return Vec::new();
    }
    let subset = subset_indices(n);
    // the bearings read here at unit length (the caller's may be any finite non-zero directions)
    let unit = |i: usize| bearings[i].normalize();
    let (sub_points, sub_bearings): (Vec<Vector3<f64>>, Vec<Vector3<f64>>) =
        subset.iter().map(|&i| (points[i], unit(i))).unzip();
    let mut triples: Vec<[usize; 3]> = Vec::with_capacity(10);
    if n <= ALL_TRIPLES_UP_TO {
        for i in 0..n {
            for j in i + 1..n {
                for k in j + 1..n {
                    triples.push([i, j, k]);
                }
            }
        }
    } else {
        // the widest triple of the scored points: spread like the whole cloud at a fraction of the cost
        triples.push(widest_triple(&sub_points).map(|k| subset[k]));
        let mut rng = Rng::new(0x5eed_f00d ^ n as u64);
        let random = if n > PRE_REFINE_ABOVE {
            RANDOM_TRIPLES_PRE_REFINED
        } else {
            RANDOM_TRIPLES
        };
        for _ in 0..random {
            triples.push(rng.distinct_triple(n));
        }
    }
    let mut scored: Vec<(f64, Pose)> = Vec::with_capacity(4 * triples.len());
    let ratio = if n > ALL_TRIPLES_UP_TO {
        SCORE_RATIO
    } else {
        f64::INFINITY
    };
    let mut best = f64::INFINITY;
    for t in triples {
        let p = [points[t[0]], points[t[1]], points[t[2]]];
        let b = [unit(t[0]), unit(t[1]), unit(t[2])];
        for pose in p3p(&p, &b).iter() {
            // a score past SCORE_RATIO times the best so far is past the final bound too, and when only the best
            // start is kept, a score past the best is of no use: stop summing there
            let bound = match (ratio.is_finite(), keep) {
                (true, 1) => best,
                (true, _) => best * ratio,
                (false, _) => ratio,
            };
            let score = bearing_cost_until(pose, &sub_points, &sub_bearings, bound);
            if score.is_finite() {
                best = best.min(score);
                scored.push((score, *pose));
            }
        }
    }
    scored.sort_by(|a, b| a.0.total_cmp(&b.0));
    let bound = match scored.first() {
        Some((best, _)) if n > ALL_TRIPLES_UP_TO => best * SCORE_RATIO,
        _ => f64::INFINITY,
    };
    let mut out: Vec<Pose> = Vec::with_capacity(keep);
    for (score, pose) in scored {
        if out.len() >= keep || score > bound {
            break;
        }
        if !out
            .iter()
            .any(|q| rotation_angle(&q.rotation, &pose.rotation) < DISTINCT_ANGLE)
        {
            out.push(pose);
        }
    }
    out
}

/// The indices of at most `SCORE_POINTS` points evenly strided over `n`.
pub fn subset_indices(n: usize) -> Vec<usize> {
    strided(n, SCORE_POINTS)
}

/// The indices of `m` points (at most `n`) evenly strided over `n`.
fn strided(n: usize, m: usize) -> Vec<usize> {
    let m = m.min(n);
    (0..m).map(|k| k * n / m).collect()
}

/// The indices of the points the starts are refined on first: `n / PRE_REFINE_SHARE` evenly strided, at least
/// `SCORE_POINTS` and at most `PRE_REFINE_MOST`. On large problems a subset of 24 left the refinement on all points
/// three steps from the start; a sixteenth of the points leaves two (12 % faster at n = 2000 and 10,000).
pub fn pre_refine_indices(n: usize) -> Vec<usize> {
    strided(
        n,
        (n / PRE_REFINE_SHARE).clamp(SCORE_POINTS, PRE_REFINE_MOST),
    )
}

const PRE_REFINE_SHARE: usize = 16;
const PRE_REFINE_MOST: usize = 1024;

/// Above this many points the starts are first refined on the [`pre_refine_indices`] points.
pub const PRE_REFINE_ABOVE: usize = 4 * SCORE_POINTS;

/// The refinement on the subset: near its minimum is enough (relative decrease 1e-6, at most 20 steps).
pub fn pre_refine_options() -> LmOptions {
    LmOptions {
        max_iterations: 20,
        relative_cost_tolerance: 1e-6,
        step_tolerance: 1e-8,
        ..LmOptions::default()
    }
}
