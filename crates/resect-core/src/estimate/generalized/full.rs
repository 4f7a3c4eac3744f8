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
use crate::gpnp::chen_chang_init::{self, chen_chang_init, point_to_ray_error};
use crate::gpnp::icp::{icp, icp_multi_start};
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
    let (xs, nr) = (problem.xs, problem.nr);
    let mut stats: Stats = Vec::new();
    let mut angular_ranking = matches!(method, GpnpMethod::Auto | GpnpMethod::Np3p);
    let mut found: Vec<Found> = Vec::new();
    let closed = |pose: Pose| Found {
        pose,
        iterations: 0,
        converged: true,
        information: None,
    };
    if method == GpnpMethod::Np3p {
        let p = [xs[0], xs[1], xs[2]];
        let c = [nr.origins[0], nr.origins[1], nr.origins[2]];
        let v = [nr.directions[0], nr.directions[1], nr.directions[2]];
        let (poses, geometry) = np3p::np3p_with_case(&p, (&c, &v), options.np3p_case)?;
        stats.push(("geometry", Stat::Text(geometry.label().into())));
        stats.push(("solutions", Stat::Count(poses.len())));
        found.extend(poses.into_iter().map(closed));
    } else {
        let init = chen_chang_init(xs, nr, &options.init);
        stats.push(("triples_drawn", Stat::Count(init.drawn)));
        stats.push(("triples_dropped", Stat::Count(init.dropped)));
        stats.push(("candidates", Stat::Count(init.candidates.len())));
        let best_start = init.candidates.first().map(|c| c.pose);
        let starts = |extra: Vec<Pose>| {
            let mut ranked: Vec<(f64, Pose)> = init
                .candidates
                .iter()
                .map(|c| (c.error, c.pose))
                .chain(
                    extra
                        .into_iter()
                        .map(|p| (point_to_ray_error(&p, xs, nr), p)),
                )
                .filter(|(e, _)| e.is_finite())
                .collect();
            ranked.sort_by(|a, b| a.0.total_cmp(&b.0));
            let mut out: Vec<Pose> = Vec::new();
            for (_, p) in ranked {
                if options.max_starts > 0 && out.len() >= options.max_starts {
                    break;
                }
                if !out.iter().any(|q| q.same_as(&p, SAME_MINIMUM)) {
                    out.push(p);
                }
            }
            out
        };
        match method {
            GpnpMethod::ChenChangInit => {
                found.extend(init.candidates.iter().map(|c| closed(c.pose)));
            }
            GpnpMethod::Icp => {
                if let Some(s) = best_start {
                    let r = icp(xs, nr, &s, &options.icp);
                    found.push(Found {
                        pose: r.pose,
                        iterations: r.iterations,
                        converged: r.converged,
                        information: None,
                    });
                }
            }
            GpnpMethod::ChenChang => {
                let s = starts(Vec::new());
                stats.push(("starts", Stat::Count(s.len())));
                found.extend(
                    icp_multi_start(xs, nr, &s, &options.icp)
                        .iter()
                        .map(|r| Found {
                            pose: r.pose,
                            iterations: r.iterations,
                            converged: r.converged,
                            information: None,
                        }),
                );
            }
            GpnpMethod::GaussNewton => {
                if let Some(s) = best_start {
                    found.push(from_lm(&gauss_newton(&s, xs, nr, &options.lm)));
                }
            }
            GpnpMethod::LevenbergMarquardt => {
                if let Some(s) = best_start {
                    found.push(from_lm(&levenberg_marquardt(&s, xs, nr, &options.lm)));
                }
            }
            GpnpMethod::Auto | GpnpMethod::Np3p => {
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
                let s = starts(extra);
                stats.push(("starts", Stat::Count(s.len())));
                let icps = icp_multi_start(xs, nr, &s, &options.icp);
                // Angular refinement from the best distinct ICP results and the best raw starts.
                let mut seeds: Vec<Pose> = Vec::new();
                for p in icps.iter().map(|r| r.pose).chain(s.iter().copied()) {
                    if seeds.len() >= options.auto_refine_starts.max(1) {
                        break;
                    }
                    if !seeds.iter().any(|q| q.same_as(&p, SAME_MINIMUM)) {
                        seeds.push(p);
                    }
                }
                // The perspective approximation on all the points (eq. 15's virtual centre, SQPnP on the ray
                // directions): a start that needs no solvable triple, so noise that leaves every exact or
                // approximated triple without a solution still gives a pose.
                let central = whole_set_perspective_starts(xs, nr, &init.virtual_centre);
                stats.push(("perspective_starts", Stat::Count(central.len())));
                for p in central {
                    if !seeds.iter().any(|q| q.same_as(&p, SAME_MINIMUM)) {
                        seeds.push(p);
                    }
                }
                found.extend(
                    seeds
                        .iter()
                        .map(|p| from_lm(&refine_angular(p, xs, nr, &options.lm))),
                );
            }
        }
        if options.refine && method != GpnpMethod::Auto {
            angular_ranking = true;
            for f in &mut found {
                *f = from_lm(&refine_angular(&f.pose, xs, nr, &options.lm));
            }
        }
    }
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
