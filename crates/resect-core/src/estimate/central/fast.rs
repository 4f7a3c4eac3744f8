//! The fast path of the central `auto`: a few Lambda Twist P3P starts (Persson & Nordberg, ECCV 2018) ranked on
//! the data, the best of them refined by Levenberg-Marquardt, and a cheap test of whether the answer can be
//! trusted; the parameters are those of [`super::super::auto`].
//!
//! Starts: every triple of up to [`FAST_ALL_TRIPLES_UP_TO`] points, else the widest triple and a few seeded
//! random ones (none above [`PRE_REFINE_ABOVE`] points); on coplanar points also both IPPE poses (Collins &
//! Bartoli, IJCV 2014), the two minima of the planar ambiguity. Each P3P pose is scored by the angular cost
//! ([`bearing_cost_until`]) on at most [`SCORE_POINTS`](crate::estimate::auto::SCORE_POINTS) evenly spread points, and the best [`REFINED_SMALL`](crate::estimate::auto::REFINED_SMALL)
//! (small n) or [`REFINED_LARGE`](crate::estimate::auto::REFINED_LARGE) distinct starts are refined (above [`PRE_REFINE_ABOVE`] points first on a
//! strided subset, [`pre_refine_indices`]).
//!
//! The answer is kept only when the problem is easy ([`is_easy`]): every point in front of the camera, a cost the
//! noise explains (the chi-square test of [`is_explained_by_noise`] at [`FIT_SIGNIFICANCE`]) and no ambiguity (no
//! other refined minimum the noise explains, an attitude the noise pins down). Otherwise `auto` runs its full
//! multi-start ([`super::full`]), so the hard problems get the same answer as with the full search alone.

use super::{rank_minima, Problem, Solution};
use crate::estimate::auto::{
    all_triples, pre_refine_indices, refined_starts, score_indices, CENTRAL_RANDOM_TRIPLES,
    CENTRAL_RANDOM_TRIPLES_PRE_REFINED, DISTINCT_START_ANGLE, FAST_ALL_TRIPLES_UP_TO,
    FIT_SIGNIFICANCE, PRE_REFINE_ABOVE, SCORE_RATIO,
};
use crate::estimate::verdict::is_explained_by_noise;
use crate::geometry::angular::bearing_cost_until;
use crate::geometry::frame::Frame;
use crate::geometry::shape::widest_triple;
use crate::pnp::ippe::ippe;
use crate::pnp::p3p::p3p;
use crate::pose::{rotations_within, Pose};
use crate::refine::{refine_in_frame, refine_in_frame_until, LmOptions, LmResult, Observations};
use crate::report::Stat;
use crate::rng::Rng;
use nalgebra::{Vector2, Vector3};

/// The fast path's solutions of `problem` when its answer stands ([`is_easy`]), else `None`.
pub(crate) fn solve(problem: &Problem<'_>) -> Option<Vec<Solution>> {
    let prepared = problem.prepared;
    let normalized = &prepared.normalized;
    // the fast starts, on one row per distinct position, scale the few bearings they read
    let (points, bearings) = prepared.solver_rows(prepared.bearings);
    // on a plane, both minima of its two-fold ambiguity in closed form (IPPE) beside the best P3P poses
    let keep = match prepared.coplanar {
        true => refined_starts(points.len()).min(PLANAR_P3P_STARTS),
        false => refined_starts(points.len()),
    };
    let mut starts = fast_starts(&points, &bearings, keep);
    if prepared.coplanar {
        starts.extend(ippe(&points, &bearings));
    }
    let candidates: Vec<Pose> = starts
        .iter()
        .map(|p| prepared.frame.pose_to_original(p))
        .collect();
    let stats = vec![
        ("starts", Stat::Count(starts.len())),
        ("path", Stat::Text("fast".into())),
    ];
    let polished = pre_refine(
        &candidates,
        (&prepared.frame, normalized),
        problem.observations,
    );
    let refined = refined_distinct(problem, &polished);
    let found = rank_minima(refined, Vec::new(), candidates, stats, problem).ok()?;
    is_easy(&found[0], problem).then_some(found)
}

/// A refinement of the fast path is given up once it comes within this ([`Pose::same_as`], normalized frame) of
/// a minimum an earlier start reached, at no lower cost: it is on its way there. Refinements bound for another
/// minimum passed no closer than 1e-3 to a found one (2,000 crane scenes per case, 4-6 points, coplanar and not,
/// 1-3 px), and two minima this close are one within the precision of any pose from 4-6 points.
const MERGE_RADIUS: f64 = 1e-4;

/// Each start refined (best score first) on all points, except those that come within [`MERGE_RADIUS`] of a
/// converged minimum found before them: the minima the full refinement of every start reaches, without the
/// steps spent on copies of them (at 4-6 points, all but one or two of the 8-16 starts are copies).
fn refined_distinct(problem: &Problem<'_>, starts: &[Pose]) -> Vec<LmResult> {
    let frame = &problem.prepared.frame;
    let scene = (frame, problem.prepared.normalized.as_slice());
    let mut minima: Vec<(Pose, f64)> = Vec::with_capacity(4);
    let mut found: Vec<LmResult> = Vec::with_capacity(starts.len());
    for start in starts {
        let known = |pose: &Pose, cost: f64, _: usize| {
            minima
                .iter()
                .any(|(m, c)| cost >= *c && m.same_as(pose, MERGE_RADIUS))
        };
        let Some(r) = refine_in_frame_until(
            start,
            scene,
            problem.observations,
            &problem.options.lm,
            &known,
        ) else {
            continue;
        };
        if r.converged && r.cost.is_finite() {
            minima.push((frame.pose_to_normalized(&r.pose), r.cost));
        }
        found.push(r);
    }
    found
}

/// The most P3P starts refined beside the two IPPE poses on coplanar points: with 8, the fast path's verdicts
/// matched the full search's on 16,000 coplanar scenes of 4 and 5 points (with 4, three of them differed).
const PLANAR_P3P_STARTS: usize = 8;

/// Whether the fast answer of `auto` can stand: unambiguous, every point in front, and a cost the noise explains
/// at [`FIT_SIGNIFICANCE`].
fn is_easy(best: &Solution, problem: &Problem<'_>) -> bool {
    !best.ambiguous
        && problem.in_front(&best.pose)
        && is_explained_by_noise(
            best.cost,
            problem.object_points.len(),
            problem.sigma,
            FIT_SIGNIFICANCE,
        )
}

/// The fast path's starts refined first on a strided subset of the points ([`pre_refine_indices`], above
/// [`PRE_REFINE_ABOVE`] points; unchanged below), so that the refinement on all points starts next to its minimum
/// and needs two passes over them. The subset is taken from the problem's normalized frame (`frame`,
/// `normalized`), which serves the refinement of the subset as well.
fn pre_refine(
    starts: &[Pose],
    (frame, normalized): (&Frame, &[Vector3<f64>]),
    observations: Observations<'_>,
) -> Vec<Pose> {
    let n = normalized.len();
    if n <= PRE_REFINE_ABOVE {
        return starts.to_vec();
    }
    let subset = pre_refine_indices(n);
    let xs: Vec<Vector3<f64>> = subset.iter().map(|&i| normalized[i]).collect();
    let loose = pre_refine_options();
    let refined = |observations: Observations<'_>| -> Vec<Pose> {
        starts
            .iter()
            .map(|s| refine_in_frame(s, frame, &xs, observations, None, &loose).pose)
            .collect()
    };
    match observations {
        Observations::Pixels(pixels, model) => {
            let px: Vec<Vector2<f64>> = subset.iter().map(|&i| pixels[i]).collect();
            refined(Observations::Pixels(&px, model))
        }
        Observations::Bearings(bearings) => {
            let bs: Vec<Vector3<f64>> = subset.iter().map(|&i| bearings[i]).collect();
            refined(Observations::Bearings(&bs))
        }
        // the starts come near a minimum on the unweighted subset; the weighting is the final refinement's
        Observations::Weighted(inner, _) => pre_refine(starts, (frame, normalized), *inner),
    }
}

/// The refinement on the subset: near its minimum is enough (relative decrease 1e-6, at most 20 steps).
fn pre_refine_options() -> LmOptions {
    LmOptions {
        max_iterations: 20,
        relative_cost_tolerance: 1e-6,
        step_tolerance: 1e-8,
        ..LmOptions::default()
    }
}

/// The starts of the fast path (poses of the normalized scene), best score first, at most `keep` of them, each
/// at least [`DISTINCT_START_ANGLE`] from the ones before it in attitude, and above [`FAST_ALL_TRIPLES_UP_TO`] points none
/// scoring beyond [`SCORE_RATIO`] times the best. `bearings` may be any finite non-zero directions: the few read are
/// scaled to unit length here.
pub fn fast_starts(points: &[Vector3<f64>], bearings: &[Vector3<f64>], keep: usize) -> Vec<Pose> {
    let n = points.len();
    if n < 3 || bearings.len() != n {
        return Vec::new();
    }
    let subset = score_indices(n);
    // the bearings read here at unit length (the caller's may be any finite non-zero directions)
    let unit = |i: usize| bearings[i].normalize();
    let (sub_points, sub_bearings): (Vec<Vector3<f64>>, Vec<Vector3<f64>>) =
        subset.iter().map(|&i| (points[i], unit(i))).unzip();
    let mut triples: Vec<[usize; 3]> = Vec::with_capacity(10);
    if n <= FAST_ALL_TRIPLES_UP_TO {
        let order: Vec<usize> = (0..n).collect();
        triples = all_triples(&order);
    } else {
        // the widest triple of the scored points: spread like the whole cloud at a fraction of the cost
        triples.extend(widest_triple(&sub_points).map(|t| t.map(|k| subset[k])));
        let mut rng = Rng::new(0x5eed_f00d ^ n as u64);
        let random = if n > PRE_REFINE_ABOVE {
            CENTRAL_RANDOM_TRIPLES_PRE_REFINED
        } else {
            CENTRAL_RANDOM_TRIPLES
        };
        for _ in 0..random {
            triples.push(rng.distinct_triple(n));
        }
    }
    let mut scored: Vec<(f64, Pose)> = Vec::with_capacity(4 * triples.len());
    let ratio = if n > FAST_ALL_TRIPLES_UP_TO {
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
        Some((best, _)) if n > FAST_ALL_TRIPLES_UP_TO => best * SCORE_RATIO,
        _ => f64::INFINITY,
    };
    let mut out: Vec<Pose> = Vec::with_capacity(keep);
    for (score, pose) in scored {
        if out.len() >= keep || score > bound {
            break;
        }
        if !out
            .iter()
            .any(|q| rotations_within(&q.rotation, &pose.rotation, DISTINCT_START_ANGLE))
        {
            out.push(pose);
        }
    }
    out
}
