//! The full search of the generalized entry point for every method: Algorithm 1's candidates, then the method's
//! stage (ICP, its multi-start, the paper's point-to-ray baselines); for `auto` also exact NP3P triples, the
//! perspective approximation on all points and the angular refinement of the best distinct starts.

use super::{
    from_lm, rank_and_report, Found, GpnpMethod, GpnpOptions, GpnpSolution, NormalizedProblem,
};
use crate::camera::Rays;
use crate::error::Result;
use crate::estimate::rank::SAME_MINIMUM;
use crate::geometry::shape::widest_triple;
use crate::gpnp::chen_chang_init::{self, chen_chang_init, point_to_ray_error, InitReport};
use crate::gpnp::icp::{icp, icp_multi_start, IcpResult};
use crate::gpnp::np3p;
use crate::gpnp::point_to_ray::{gauss_newton, levenberg_marquardt};
use crate::pose::Pose;
use crate::refine::rays::refine_angular;
use crate::report::{Stat, Stats};
use nalgebra::Vector3;

type V3 = Vector3<f64>;

/// The method's poses of the normalized problem (every one of its stages for `auto`), ranked and reported.
pub(crate) fn solve(
    problem: &NormalizedProblem<'_>,
    method: GpnpMethod,
    options: &GpnpOptions,
) -> Result<Vec<GpnpSolution>> {
    let mut stats: Stats = Vec::new();
    let mut angular_ranking = matches!(method, GpnpMethod::Auto | GpnpMethod::Np3p);
    let found = if method == GpnpMethod::Np3p {
        np3p_found(problem, options, &mut stats)?
    } else {
        let mut found = searched(problem, method, options, &mut stats);
        if options.refine && method != GpnpMethod::Auto {
            angular_ranking = true;
            for f in &mut found {
                *f = from_lm(&refine_angular(
                    &f.pose,
                    problem.xs,
                    problem.nr,
                    &options.lm,
                ));
            }
        }
        found
    };
    if method == GpnpMethod::Auto {
        stats.push(("path", Stat::Text("full".into())));
    }
    rank_and_report(
        problem,
        method,
        angular_ranking,
        found,
        &stats,
        options,
        None,
    )
}

/// A closed-form pose (no iterations).
fn closed(pose: Pose) -> Found {
    Found {
        pose,
        iterations: 0,
        converged: true,
        information: None,
    }
}

/// An ICP result as a found pose.
fn from_icp(r: &IcpResult) -> Found {
    Found {
        pose: r.pose,
        iterations: r.iterations,
        converged: r.converged,
        information: None,
    }
}

/// `pose` appended to `poses` unless one of them is the same minimum.
fn push_distinct(poses: &mut Vec<Pose>, pose: Pose) {
    if !poses.iter().any(|q| q.same_as(&pose, SAME_MINIMUM)) {
        poses.push(pose);
    }
}

/// The exact NP3P solutions of the first three correspondences (the case forced by `options.np3p_case`).
fn np3p_found(
    problem: &NormalizedProblem<'_>,
    options: &GpnpOptions,
    stats: &mut Stats,
) -> Result<Vec<Found>> {
    let (xs, nr) = (problem.xs, problem.nr);
    let p = [xs[0], xs[1], xs[2]];
    let c = [nr.origins[0], nr.origins[1], nr.origins[2]];
    let v = [nr.directions[0], nr.directions[1], nr.directions[2]];
    let (poses, geometry) = np3p::np3p_with_case(&p, (&c, &v), options.np3p_case)?;
    stats.push(("geometry", Stat::Text(geometry.label().into())));
    stats.push(("solutions", Stat::Count(poses.len())));
    Ok(poses.into_iter().map(closed).collect())
}

/// Algorithm 1's candidates, then the stage of `method` from them.
fn searched(
    problem: &NormalizedProblem<'_>,
    method: GpnpMethod,
    options: &GpnpOptions,
    stats: &mut Stats,
) -> Vec<Found> {
    let (xs, nr) = (problem.xs, problem.nr);
    let init = chen_chang_init(xs, nr, &options.init);
    stats.push(("triples_drawn", Stat::Count(init.drawn)));
    stats.push(("triples_dropped", Stat::Count(init.dropped)));
    stats.push(("candidates", Stat::Count(init.candidates.len())));
    let best_start = init.candidates.first().map(|c| c.pose);
    match method {
        GpnpMethod::ChenChangInit => init.candidates.iter().map(|c| closed(c.pose)).collect(),
        GpnpMethod::Icp => best_start
            .map(|s| from_icp(&icp(xs, nr, &s, &options.icp)))
            .into_iter()
            .collect(),
        GpnpMethod::ChenChang => {
            let s = ranked_starts(problem, &init, Vec::new(), options.max_starts);
            stats.push(("starts", Stat::Count(s.len())));
            icp_multi_start(xs, nr, &s, &options.icp)
                .iter()
                .map(from_icp)
                .collect()
        }
        GpnpMethod::GaussNewton => best_start
            .map(|s| from_lm(&gauss_newton(&s, xs, nr, &options.lm)))
            .into_iter()
            .collect(),
        GpnpMethod::LevenbergMarquardt => best_start
            .map(|s| from_lm(&levenberg_marquardt(&s, xs, nr, &options.lm)))
            .into_iter()
            .collect(),
        GpnpMethod::Auto | GpnpMethod::Np3p => auto_stage(problem, &init, options, stats),
    }
}

/// The candidates and `extra` poses by their point-to-ray error, distinct, at most `max_starts` (0: all).
fn ranked_starts(
    problem: &NormalizedProblem<'_>,
    init: &InitReport,
    extra: Vec<Pose>,
    max_starts: usize,
) -> Vec<Pose> {
    let mut ranked: Vec<(f64, Pose)> = init
        .candidates
        .iter()
        .map(|c| (c.error, c.pose))
        .chain(
            extra
                .into_iter()
                .map(|p| (point_to_ray_error(&p, problem.xs, problem.nr), p)),
        )
        .filter(|(e, _)| e.is_finite())
        .collect();
    ranked.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out: Vec<Pose> = Vec::new();
    for (_, p) in ranked {
        if max_starts > 0 && out.len() >= max_starts {
            break;
        }
        push_distinct(&mut out, p);
    }
    out
}

/// `auto`'s stage: exact NP3P triples beside Algorithm 1's candidates, ICP from the best distinct starts, and the
/// angular refinement of the best distinct ICP results, raw starts and whole-set perspective starts.
fn auto_stage(
    problem: &NormalizedProblem<'_>,
    init: &InitReport,
    options: &GpnpOptions,
    stats: &mut Stats,
) -> Vec<Found> {
    let (xs, nr) = (problem.xs, problem.nr);
    let used: Vec<[usize; 3]> = init.candidates.iter().map(|c| c.triple).collect();
    let mut extra = Vec::new();
    for t in np3p_triples(xs, options.auto_np3p_triples, &used) {
        extra.extend(chen_chang_init::triple_poses(
            xs,
            nr,
            t,
            true,
            &init.virtual_centre,
        ));
    }
    stats.push(("np3p_candidates", Stat::Count(extra.len())));
    let s = ranked_starts(problem, init, extra, options.max_starts);
    stats.push(("starts", Stat::Count(s.len())));
    let icps = icp_multi_start(xs, nr, &s, &options.icp);
    let mut seeds: Vec<Pose> = Vec::new();
    for p in icps.iter().map(|r| r.pose).chain(s.iter().copied()) {
        if seeds.len() >= options.auto_refine_starts.max(1) {
            break;
        }
        push_distinct(&mut seeds, p);
    }
    // The perspective approximation on all the points (eq. 15's virtual centre, SQPnP on the ray directions): a
    // start that needs no solvable triple, so noise that leaves every exact or approximated triple without a
    // solution still gives a pose.
    let central = whole_set_perspective_starts(xs, nr, &init.virtual_centre);
    stats.push(("perspective_starts", Stat::Count(central.len())));
    for p in central {
        push_distinct(&mut seeds, p);
    }
    seeds
        .iter()
        .map(|p| from_lm(&refine_angular(p, xs, nr, &options.lm)))
        .collect()
}

/// Triples well spread across the data: the widest triangle found greedily ([`widest_triple`]), then the first
/// triples of Algorithm 1's sampler (which have passed its dropping rules).
fn np3p_triples(points: &[V3], count: usize, used: &[[usize; 3]]) -> Vec<[usize; 3]> {
    let n = points.len();
    let mut out = Vec::new();
    if count == 0 || n < 3 {
        return out;
    }
    out.extend(widest_triple(points));
    for t in used {
        if out.len() >= count {
            break;
        }
        if !out.contains(t) {
            out.push(*t);
        }
    }
    out
}

/// Poses from the perspective approximation of Section 4.1 applied to every point at once: the rays replaced by
/// rays from the virtual `centre` along the same directions, solved by SQPnP ([`crate::pnp::sqpnp::sqpnp`]).
fn whole_set_perspective_starts(points: &[V3], rays: &Rays, centre: &V3) -> Vec<Pose> {
    crate::pnp::sqpnp::sqpnp(points, &rays.directions)
        .into_iter()
        .map(|q| Pose::new(q.rotation, q.translation + centre))
        .filter(Pose::is_finite)
        .collect()
}
