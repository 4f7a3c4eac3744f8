//! The generalized pose with the world's scale unknown (`solve_gpnp(..., scale="unknown")`): world points whose
//! map has an unknown scale (a SLAM or SfM map) seen along the rays of a calibrated non-central device (a rig,
//! a catadioptric sensor), `s R X + t = c + lambda v`. Its minimal case is four points (G. H. Lee, B. Li,
//! M. Pollefeys, F. Fraundorfer, "Minimal solutions for the multi-camera pose estimation problem", IJRR 2015;
//! solved here by [`crate::gpnp::gp4ps`], on Kukelova, Heller & Fitzgibbon's intersection of three quadrics).
//!
//! Starts: gP4Ps on every four-point subset up to [`ALL_SUBSETS_UP_TO`] points, else on [`RANDOM_SUBSETS`]
//! seeded subsets drawn in Chen & Chang's canonical order (so the answer does not depend on the order of the
//! points); each similarity scored by the angular cost, the best [`REFINED_STARTS`] distinct ones refined by
//! Levenberg-Marquardt on the angular error with the scale ([`crate::refine::similarity`]).
//!
//! Normalization: world points and ray origins each centred and scaled by their own RMS spread (the two frames'
//! units are unrelated), so results do not depend on either unit.
//!
//! Verdicts, as the central `unknown="focal"`: the chi-square fit with `2n - 7` degrees of freedom, `ambiguous`
//! when another minimum is explained by the noise, when the attitude is not pinned down, or when the scale is not
//! pinned to [`SCALE_AMBIGUOUS_SHARE`] (two standard deviations; a rig whose baseline is small against the scene
//! barely sees the scale); the precision of the pose with the scale eliminated, and the scale's standard deviation.

use super::{check_noise_sigma, GpnpMethod, GpnpOptions, GpnpSolution};
use crate::camera::Rays;
use crate::error::{Configuration, Error, Result};
use crate::estimate::auto::{
    AMBIGUITY_ANGLE_DEG, AMBIGUITY_SIGNIFICANCE, DEFAULT_SIGMA_RAD, DISTINCT_START_ANGLE,
};
use crate::estimate::checks::{check_distinct, check_generalized};
use crate::estimate::precision::PosePrecision;
use crate::estimate::rank::SAME_MINIMUM;
use crate::estimate::robust::{
    consensus_verdict, inlier_rms, validate_options, validate_points, RobustSolution,
};
use crate::estimate::verdict::{
    attitude_pinned, fit_verdict, is_explained_with_dof, state_warnings, with_precision_stats,
    ResidualUnits,
};
use crate::geometry::spd::invert_equilibrated;
use crate::gpnp::chen_chang_init::canonical_order;
use crate::gpnp::gp4ps::gp4ps;
use crate::limits::check_iterations;
use crate::metrics::point_to_ray_rms;
use crate::pose::{distinct_by, rotation_angle, Pose};
use crate::refine::rays::{angular_errors, AngularRays};
use crate::refine::similarity::{refine_scaled, ScaledMinimum, Similarity};
use crate::report::Stat;
use crate::rng::Rng;
use crate::robust::ransac::{ransac, RansacOptions};
use crate::robust::scaled::ScaledGeneralizedPose;
use nalgebra::{Matrix3, Matrix6, SMatrix, Vector3};

type V3 = Vector3<f64>;
type M7 = SMatrix<f64, 7, 7>;

/// Every four-point subset starts up to this many points (35 subsets at 7).
pub const ALL_SUBSETS_UP_TO: usize = 7;
/// Seeded four-point subsets above [`ALL_SUBSETS_UP_TO`] points.
pub const RANDOM_SUBSETS: usize = 24;
/// The distinct starts refined.
pub const REFINED_STARTS: usize = 6;
/// A scale whose two standard deviations exceed this share of it is not pinned down: `ambiguous`.
pub const SCALE_AMBIGUOUS_SHARE: f64 = 0.25;
/// From this share (two standard deviations) a weakly determined scale is warned about.
pub const SCALE_WARNING_SHARE: f64 = 0.1;
/// Origins within this fraction of their distance to the origin of the device frame (or of the unit) coincide.
const CENTRAL_RATIO: f64 = 1e-12;
/// The seed of the random subsets.
const SUBSET_SEED: u64 = 0x5ca1e;

/// A generalized pose with the world's scale.
#[derive(Debug, Clone, PartialEq)]
pub struct ScaledGpnpSolution {
    /// The pose world -> device (the device sees `scale * R X + t`), its residuals, verdicts and the precision of
    /// the pose with the scale eliminated.
    pub solution: GpnpSolution,
    /// The world's scale: device units per world unit.
    pub scale: f64,
    /// The scale's standard deviation (`None` without a precision).
    pub scale_std: Option<f64>,
    /// Whether another minimum explains the data about as well, or the noise pins down neither the attitude nor
    /// the scale.
    pub ambiguous: bool,
}

/// Validate, normalize, solve and report the similarities found, best first (never empty): the pose and scale
/// with the world's scale unknown. Needs 4 points at least, and rays from two origins at least.
pub fn solve_gpnp_scaled(
    object_points: &[V3],
    rays: &Rays,
    options: &GpnpOptions,
) -> Result<Vec<ScaledGpnpSolution>> {
    check_noise_sigma(options)?;
    check_iterations(options.lm.max_iterations)?;
    let rays = check_scaled(object_points, rays)?;
    solve_from(object_points, &rays, options, None)
}

/// The checks of a scaled problem: those of any generalized one, 4 distinct points, rays from two origins.
fn check_scaled(object_points: &[V3], rays: &Rays) -> Result<Rays> {
    let rays = check_generalized(object_points, rays, GpnpMethod::Auto)?;
    check_distinct(object_points, METHOD, 4)?;
    if central(&rays.origins) {
        return Err(Error::DegenerateConfiguration {
            configuration: Configuration::CentralRays,
        });
    }
    Ok(rays)
}

/// The solutions of a checked problem, `extra` (a similarity of the original frames) among the starts.
fn solve_from(
    object_points: &[V3],
    rays: &Rays,
    options: &GpnpOptions,
    extra: Option<&Similarity>,
) -> Result<Vec<ScaledGpnpSolution>> {
    let n = object_points.len();
    let frames = TwoFrames::of(object_points, &rays.origins);
    let xs: Vec<V3> = object_points.iter().map(|p| frames.world(p)).collect();
    let nr = Rays {
        origins: rays.origins.iter().map(|c| frames.device(c)).collect(),
        directions: rays.directions.clone(),
    };
    let objective = AngularRays::new(&xs, &nr);
    let mut starts = starts(&xs, &nr, &objective);
    starts.extend(extra.map(|s| frames.to_normalized(s)));
    let mut minima: Vec<ScaledMinimum> = starts
        .iter()
        .filter_map(|s| refine_scaled(*s, &xs, &nr, &options.lm))
        .filter(|m| m.cost.is_finite())
        .collect();
    minima.sort_by(|a, b| a.cost.total_cmp(&b.cost));
    let minima = distinct_by(minima, SAME_MINIMUM, |m| m.state.pose);
    if minima.is_empty() {
        return Err(Error::NoPoseFound {
            method: METHOD,
            count: n,
            what: "correspondences",
        });
    }
    let sigma = options.noise_sigma.unwrap_or(DEFAULT_SIGMA_RAD);
    let dof = 2 * n as i64 - 7;
    let explained = minima
        .iter()
        .filter(|m| is_explained_with_dof(m.cost, dof, sigma, AMBIGUITY_SIGNIFICANCE))
        .count();
    let report = Report {
        object_points,
        rays,
        frames: &frames,
        options,
        sigma,
        starts: starts.len(),
        minima: minima.len(),
    };
    Ok(minima
        .iter()
        .map(|m| report.solution(m, explained > 1))
        .collect())
}

/// A robust pose with the world's scale: the RANSAC outcome, and the estimate on its inliers.
#[derive(Debug, Clone, PartialEq)]
pub struct RobustScaled {
    /// The pose, the inliers, what the loop did, its verdicts (the estimate's pose and precision).
    pub robust: RobustSolution,
    /// The estimate on the inliers ([`solve_gpnp_scaled`]): the scale and its precision, the verdicts.
    pub estimate: ScaledGpnpSolution,
}

/// Robust generalized pose with the world's scale unknown: LO-RANSAC over gP4Ps samples
/// ([`crate::robust::scaled::ScaledGeneralizedPose`], `options.threshold` in radians), then
/// [`solve_gpnp_scaled`] on the inliers with the consensus among its starts. Needs 5 or more correspondences.
pub fn ransac_gpnp_scaled(
    object_points: &[V3],
    rays: &Rays,
    options: &RansacOptions,
    gpnp: &GpnpOptions,
) -> Result<RobustScaled> {
    let n = object_points.len();
    rays.check_count(n)?;
    validate_points(object_points, 5, "ransac_gpnp (scale unknown)")?;
    check_noise_sigma(gpnp)?;
    let rays = check_scaled(object_points, rays)?;
    validate_options(options, n)?;
    let est = ScaledGeneralizedPose::new(object_points, &rays);
    let r = ransac(&est, options).ok_or_else(|| {
        Error::NoSolution(
            "ransac_gpnp (scale unknown) found no pose: every sample drawn was degenerate or had no solution; \
             check the correspondences or raise max_iterations"
                .to_string(),
        )
    })?;
    let kept: Vec<usize> = (0..n).filter(|&i| r.inliers[i]).collect();
    let (mut fit_ok, mut warnings) = consensus_verdict(&r.inliers);
    if kept.len() < 4 {
        return Err(Error::NoSolution(format!(
            "ransac_gpnp (scale unknown) found only {} inliers; a pose with the scale needs 4",
            kept.len()
        )));
    }
    let pts: Vec<V3> = kept.iter().map(|&i| object_points[i]).collect();
    let sub = Rays {
        origins: kept.iter().map(|&i| rays.origins[i]).collect(),
        directions: kept.iter().map(|&i| rays.directions[i]).collect(),
    };
    let sub = check_scaled(&pts, &sub)?;
    // never empty: the consensus is among the starts
    let best = solve_from(&pts, &sub, gpnp, Some(&r.model))?.swap_remove(0);
    fit_ok &= best.solution.fit_ok;
    warnings.extend(best.solution.warnings.iter().cloned());
    let why = (!r.converged).then_some(
        "the confidence was not reached within max_iterations, or the final refit did not converge",
    );
    warnings.extend(state_warnings(why, false));
    let model = Similarity {
        pose: best.solution.pose,
        log_scale: best.scale.ln(),
    };
    Ok(RobustScaled {
        robust: RobustSolution {
            pose: best.solution.pose,
            inliers: r.inliers.clone(),
            stats: r.stats,
            rms: inlier_rms(&est, &model, &r.inliers),
            converged: r.converged && best.solution.converged,
            fit_ok,
            warnings,
            precision: best.solution.precision,
        },
        estimate: best,
    })
}

const METHOD: &str = "auto (scale unknown)";

/// Whether every origin is the same point (to rounding).
fn central(origins: &[V3]) -> bool {
    let first = origins[0];
    let size = origins.iter().map(|c| c.norm()).fold(1.0_f64, f64::max);
    origins
        .iter()
        .all(|c| (c - first).norm() <= CENTRAL_RATIO * size)
}

/// The world and the device frames, each centred and scaled by its own RMS spread.
struct TwoFrames {
    world_centre: V3,
    world_scale: f64,
    device_centre: V3,
    device_scale: f64,
}

impl TwoFrames {
    fn of(points: &[V3], origins: &[V3]) -> Self {
        let (world_centre, world_scale) = centre_and_spread(points);
        let (device_centre, device_scale) = centre_and_spread(origins);
        Self {
            world_centre,
            world_scale,
            device_centre,
            device_scale,
        }
    }

    fn world(&self, p: &V3) -> V3 {
        (p - self.world_centre) / self.world_scale
    }

    fn device(&self, c: &V3) -> V3 {
        (c - self.device_centre) / self.device_scale
    }

    /// The similarity of the normalized frames from that of the original ones (the inverse of
    /// [`TwoFrames::to_original`]): `s_n = s k_w / k_d`, `t_n = (s R c_w + t - c_d) / k_d`.
    fn to_normalized(&self, original: &Similarity) -> Similarity {
        let scale = original.scale();
        let rotation = original.pose.rotation;
        let translation = (scale * (rotation * self.world_centre) + original.pose.translation
            - self.device_centre)
            / self.device_scale;
        Similarity {
            pose: Pose::new(rotation, translation),
            log_scale: original.log_scale + (self.world_scale / self.device_scale).ln(),
        }
    }

    /// The similarity of the original frames from that of the normalized ones: `d = k_d d_n + c_d` and
    /// `X_n = (X - c_w) / k_w` give `s = s_n k_d / k_w` and `t = k_d t_n - s R c_w + c_d`.
    fn to_original(&self, normalized: &Similarity) -> Similarity {
        let scale = normalized.scale() * self.device_scale / self.world_scale;
        let rotation = normalized.pose.rotation;
        let translation = self.device_scale * normalized.pose.translation
            - scale * (rotation * self.world_centre)
            + self.device_centre;
        Similarity {
            pose: Pose::new(rotation, translation),
            log_scale: scale.ln(),
        }
    }

    /// The map of increments `(w, dt_n, dl) -> (w, dt, dl)` at `original`: `dt = s [R c_w]x w + k_d dt_n -
    /// s R c_w dl` (from `t = k_d t_n - s R c_w + c_d` under `R <- exp([w]x) R`, `s <- s exp(dl)`).
    fn increment_map(&self, original: &Similarity) -> M7 {
        let src = original.scale() * (original.pose.rotation * self.world_centre);
        let mut t = M7::identity();
        t.fixed_view_mut::<3, 3>(3, 0)
            .copy_from(&src.cross_matrix());
        t.fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&(Matrix3::identity() * self.device_scale));
        t.fixed_view_mut::<3, 1>(3, 6).copy_from(&(-src));
        t
    }
}

/// The centroid and the RMS distance to it (1 for coincident points).
fn centre_and_spread(points: &[V3]) -> (V3, f64) {
    let centre = points.iter().sum::<V3>() / points.len() as f64;
    let spread = (points
        .iter()
        .map(|p| (p - centre).norm_squared())
        .sum::<f64>()
        / points.len() as f64)
        .sqrt();
    (centre, if spread > 0.0 { spread } else { 1.0 })
}

/// The gP4Ps similarities of the start subsets, scored on the angular cost, the best [`REFINED_STARTS`]
/// distinct ones (normalized frames).
fn starts(xs: &[V3], rays: &Rays, objective: &AngularRays<'_>) -> Vec<Similarity> {
    let mut scored: Vec<(f64, Similarity)> = Vec::new();
    for s in subsets(xs) {
        let p = s.map(|i| xs[i]);
        let c = s.map(|i| rays.origins[i]);
        let v = s.map(|i| rays.directions[i]);
        for found in gp4ps(&p, &c, &v) {
            let state = Similarity {
                pose: found.pose,
                log_scale: found.scale.ln(),
            };
            let cost = objective.cost(&state.scaled_pose());
            if cost.is_finite() && state.log_scale.is_finite() {
                scored.push((cost, state));
            }
        }
    }
    scored.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut kept: Vec<Similarity> = Vec::with_capacity(REFINED_STARTS);
    for (_, s) in scored {
        let near = kept.iter().any(|k| {
            rotation_angle(&k.pose.rotation, &s.pose.rotation) < DISTINCT_START_ANGLE
                && (k.log_scale - s.log_scale).abs() < DISTINCT_START_ANGLE
        });
        if !near {
            kept.push(s);
            if kept.len() == REFINED_STARTS {
                break;
            }
        }
    }
    kept
}

/// The four-point subsets the starts are solved on: all of them up to [`ALL_SUBSETS_UP_TO`] points, else
/// [`RANDOM_SUBSETS`] seeded ones, by position in the canonical order.
fn subsets(xs: &[V3]) -> Vec<[usize; 4]> {
    let order = canonical_order(xs);
    let n = order.len();
    if n <= ALL_SUBSETS_UP_TO {
        let mut out = Vec::new();
        for a in 0..n {
            for b in a + 1..n {
                for c in b + 1..n {
                    for d in c + 1..n {
                        out.push([order[a], order[b], order[c], order[d]]);
                    }
                }
            }
        }
        return out;
    }
    let mut rng = Rng::new(SUBSET_SEED);
    (0..RANDOM_SUBSETS)
        .map(|_| {
            let mut s = [0usize; 4];
            let mut k = 0;
            while k < 4 {
                let i = order[rng.below(n)];
                if !s[..k].contains(&i) {
                    s[k] = i;
                    k += 1;
                }
            }
            s
        })
        .collect()
}

/// What every reported solution shares.
struct Report<'a> {
    object_points: &'a [V3],
    rays: &'a Rays,
    frames: &'a TwoFrames,
    options: &'a GpnpOptions,
    sigma: f64,
    starts: usize,
    minima: usize,
}

impl Report<'_> {
    fn solution(&self, m: &ScaledMinimum, another_explained: bool) -> ScaledGpnpSolution {
        let original = self.frames.to_original(&m.state);
        let scale = original.scale();
        let scaled_points: Vec<V3> = self.object_points.iter().map(|p| p * scale).collect();
        let pose = original.pose;
        let n = self.object_points.len();
        let (precision, scale_std) = match self.precision(m, &original) {
            Some((p, s)) => (Some(p), Some(s)),
            None => (None, None),
        };
        let angles = angular_errors(&pose, &scaled_points, self.rays);
        let (fit_ok, mut warnings) = fit_verdict(&angles, self.sigma, -1, ResidualUnits::Rays);
        let scale_pinned = |share: f64| scale_std.is_some_and(|s| 2.0 * s <= share * scale);
        let ambiguous = another_explained
            || !attitude_pinned(precision.as_ref(), self.sigma, AMBIGUITY_ANGLE_DEG)
            || !scale_pinned(SCALE_AMBIGUOUS_SHARE);
        if !scale_pinned(SCALE_WARNING_SHARE) {
            warnings.push(match scale_std {
                Some(s) => format!(
                    "the scale is weakly determined: {scale:.6} +/- {s:.2e} (1 sigma); rays from origins further \
                     apart, or points nearer the device, pin it down"
                ),
                None => "the scale is not determined (a singular normal matrix)".to_string(),
            });
        }
        let why = (!m.converged).then_some("the refinement stopped before converging");
        warnings.extend(state_warnings(why, ambiguous));
        let mut stats = vec![
            ("starts", Stat::Count(self.starts)),
            ("minima", Stat::Count(self.minima)),
            ("scale", Stat::Value(scale)),
        ];
        if let Some(s) = scale_std {
            stats.push(("scale_std", Stat::Value(s)));
        }
        let rms = (angles.iter().map(|a| a * a).sum::<f64>() / n as f64).sqrt();
        ScaledGpnpSolution {
            solution: GpnpSolution {
                pose,
                point_to_ray_rms: point_to_ray_rms(&pose, &scaled_points, self.rays),
                angular_rms_rad: rms,
                iterations: m.iterations,
                converged: m.converged,
                method: GpnpMethod::Auto,
                fit_ok,
                warnings,
                stats: with_precision_stats(stats, precision.as_ref()),
                precision,
            },
            scale,
            scale_std,
            ambiguous,
        }
    }

    /// The pose's precision with the scale eliminated, and the scale's standard deviation, in the original
    /// frames: the cofactor `(J^T J)^-1` of the normalized increments mapped by [`TwoFrames::increment_map`].
    fn precision(&self, m: &ScaledMinimum, original: &Similarity) -> Option<(PosePrecision, f64)> {
        let information = m.information?;
        let cofactor_normalized = invert_equilibrated(&information)?;
        let t = self.frames.increment_map(original);
        let cofactor = t * cofactor_normalized * t.transpose();
        let pose_block: Matrix6<f64> = cofactor.fixed_view::<6, 6>(0, 0).into_owned();
        let pose_information = invert_equilibrated(&pose_block)?;
        let n = self.object_points.len();
        let precision = PosePrecision::new(
            &pose_information,
            m.cost,
            2 * n - 1,
            self.options.noise_sigma,
        )?;
        let scale_std = precision.sigma * cofactor[(6, 6)].max(0.0).sqrt() * original.scale();
        Some((precision, scale_std))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coincident_origins_are_central() {
        let o = vec![V3::new(1.0, 2.0, 3.0); 4];
        assert!(central(&o));
        let mut o2 = o.clone();
        o2[2].x += 1e-6;
        assert!(!central(&o2));
    }

    #[test]
    fn frames_map_back_to_the_original_similarity() {
        let points = vec![
            V3::new(10.0, 0.0, 0.0),
            V3::new(0.0, 12.0, 1.0),
            V3::new(3.0, 4.0, 15.0),
        ];
        let origins = vec![V3::new(0.1, 0.0, 0.0), V3::new(-0.1, 0.05, 0.0)];
        let frames = TwoFrames::of(&points, &origins);
        let normalized = Similarity {
            pose: Pose::new(
                crate::pose::matrix_from_rvec(&V3::new(0.1, 0.2, 0.3)),
                V3::new(0.5, -0.2, 3.0),
            ),
            log_scale: 0.7,
        };
        let original = frames.to_original(&normalized);
        let back = frames.to_normalized(&original);
        assert!((back.log_scale - normalized.log_scale).abs() < 1e-12);
        assert!((back.pose.translation - normalized.pose.translation).norm() < 1e-12);
        for p in &points {
            let d_n = normalized.scaled_pose().transform(&frames.world(p));
            let d = original.scaled_pose().transform(p);
            assert!((frames.device(&d) - d_n).norm() < 1e-12);
        }
    }
}
