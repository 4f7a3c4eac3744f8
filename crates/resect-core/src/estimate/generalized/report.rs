//! The report of the generalized entry point: the poses found ranked in the normalized frame, duplicates merged,
//! taken back to the original frame with both objectives (point-to-ray and angular) and the precision.

use super::{Found, GpnpMethod, GpnpOptions, GpnpSolution, NormalizedProblem};
use crate::camera::Rays;
use crate::error::{Error, Result};
use crate::estimate::auto::DEFAULT_SIGMA_RAD;
use crate::estimate::precision::{precision_of_residuals, PosePrecision};
use crate::estimate::rank::SAME_MINIMUM;
use crate::estimate::verdict::{fit_verdict, state_warnings, with_precision_stats, ResidualUnits};
use crate::geometry::frame::Frame;
use crate::gpnp::chen_chang_init::point_to_ray_error;
use crate::metrics::point_to_ray_rms;
use crate::pose::distinct_by;
use crate::pose::Pose;
use crate::refine::frame_change::normal_to_original;
use crate::refine::rays::{angular_errors, angular_residual, AngularRays};
use crate::report::Stats;
use nalgebra::Vector3;

/// The poses found ranked in the normalized frame (by the angular cost when `angular_ranking`, else by eq. 18),
/// duplicates removed, reported in the original frame with both objectives and the precision (never empty).
///
/// With `objective` (the fast path of `auto`), the ranking is by its angular cost and the precision comes from
/// its normal matrix in the normalized frame ([`precision_from_normalized`]); without, from the angular errors
/// and the residuals in the original frame.
pub(crate) fn rank_and_report(
    problem: &NormalizedProblem<'_>,
    method: GpnpMethod,
    angular_ranking: bool,
    found: Vec<Found>,
    stats: &Stats,
    options: &GpnpOptions,
    objective: Option<&AngularRays<'_>>,
) -> Result<Vec<GpnpSolution>> {
    let NormalizedProblem {
        object_points,
        rays,
        frame,
        xs,
        nr,
    } = *problem;
    let n = xs.len();
    // Rank in the normalized frame, remove duplicates, report in the original one.
    let key = |p: &Pose| {
        if let Some(o) = objective {
            o.cost(p)
        } else if angular_ranking {
            angular_errors(p, xs, nr).iter().map(|a| a * a).sum::<f64>()
        } else {
            point_to_ray_error(p, xs, nr)
        }
    };
    let distinct = ranked_distinct(found, key);
    if distinct.is_empty() {
        return Err(Error::NoPoseFound {
            method: method.name(),
            count: n,
            what: "correspondences",
        });
    }
    let solutions: Vec<GpnpSolution> = distinct
        .into_iter()
        .map(|f| {
            let pose = frame.pose_to_original(&f.pose);
            let precision = match objective {
                Some(o) => precision_from_normalized(o, frame, &f, options.noise_sigma),
                None => precision_of_residuals(
                    (0..n).map(|i| angular_residual(&pose, object_points, rays, i)),
                    options.noise_sigma,
                ),
            };
            let sigma = options.noise_sigma.unwrap_or(DEFAULT_SIGMA_RAD);
            let (fit_ok, mut warnings) = fit_verdict(
                &angular_errors(&pose, object_points, rays),
                sigma,
                0,
                ResidualUnits::Rays,
            );
            let why = (!f.converged).then_some("the iterative stage stopped before converging");
            warnings.extend(state_warnings(why, false));
            GpnpSolution {
                pose,
                point_to_ray_rms: point_to_ray_rms(&pose, object_points, rays),
                angular_rms_rad: angular_rms(&pose, object_points, rays),
                iterations: f.iterations,
                converged: f.converged,
                method,
                fit_ok,
                warnings,
                stats: with_precision_stats(stats.clone(), precision.as_ref()),
                precision,
            }
        })
        // Coordinates near the f64 range can overflow on the way back from the normalized frame.
        .filter(|s| s.pose.is_finite())
        .collect();
    if solutions.is_empty() {
        return Err(overflow(method, object_points, rays));
    }
    Ok(solutions)
}

/// The finite poses found with a finite `key`, lowest first, those within [`SAME_MINIMUM`] of a better one dropped.
fn ranked_distinct(found: Vec<Found>, key: impl Fn(&Pose) -> f64) -> Vec<Found> {
    let mut scored: Vec<(f64, Found)> = found
        .into_iter()
        .filter(|f| f.pose.is_finite())
        .map(|f| (key(&f.pose), f))
        .filter(|(k, _)| k.is_finite())
        .collect();
    scored.sort_by(|a, b| a.0.total_cmp(&b.0));
    distinct_by(scored, SAME_MINIMUM, |(_, f)| f.pose)
        .into_iter()
        .map(|(_, f)| f)
        .collect()
}

/// The root-mean-square angle (radians) between the rays and the points under `pose`.
fn angular_rms(pose: &Pose, object_points: &[Vector3<f64>], rays: &Rays) -> f64 {
    let angles = angular_errors(pose, object_points, rays);
    (angles.iter().map(|a| a * a).sum::<f64>() / angles.len() as f64).sqrt()
}

/// The error of a pose that overflowed on its way back to the input's units.
fn overflow(method: GpnpMethod, object_points: &[Vector3<f64>], rays: &Rays) -> Error {
    Error::NoSolution(format!(
        "{method}: the pose overflows in the input's units (coordinates up to {:.1e}); rescale the points and \
         ray origins",
        object_points
            .iter()
            .chain(rays.origins.iter())
            .map(|p| p.amax())
            .fold(0.0, f64::max)
    ))
}

/// The precision in the original frame of the pose `normalized` of the normalized frame, from the angular
/// objective's `J^T J` there: with `t_o = t_n / s - R c_w + c_d` the increments map as `(w, dt_o) = T (w, dt_n)`,
/// `T = [[I, 0], [[R c_w]x, I / s]]`, so `J_o = J_n T^-1` and `J_o^T J_o = T^-T J_n^T J_n T^-1` with
/// `T^-1 = [[I, 0], [-s [R c_w]x, s I]]` (the residuals, hence the cost, are the same in both frames). `None` when
/// a point is behind its ray (it has no Jacobian), as [`precision_of_residuals`].
fn precision_from_normalized(
    objective: &AngularRays<'_>,
    frame: &Frame,
    found: &Found,
    sigma: Option<f64>,
) -> Option<PosePrecision> {
    let normalized = &found.pose;
    let (cost, a) = match found.information {
        Some(known) => known,
        None => {
            let at = objective.linearize(normalized);
            (at.complete.then_some(at.cost)?, at.normal)
        }
    };
    let information =
        normal_to_original(&a, &normalized.rotation, &frame.world_centre, frame.scale);
    PosePrecision::new(&information, cost, 2 * objective.len(), sigma)
}
