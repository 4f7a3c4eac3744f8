//! The validated robust entry points [`ransac_pnp`] and [`ransac_gpnp`]: the generic LO-RANSAC loop of
//! [`crate::robust::ransac`] over the central and generalized absolute-pose estimators of
//! [`crate::robust::estimators`].
//!
//! The returned pose is the best model of the loop refined on its inliers (Levenberg-Marquardt on the
//! reprojection error with a camera, on the bearings without, on the angular error for rays), with the inlier set
//! recomputed for the refined pose.

use super::checks::{
    check_distinct, check_generalized, check_length, check_not_collinear, check_pixels,
};
use super::generalized::GpnpMethod;
use super::precision::{precision_of_residuals, PosePrecision};
use super::verdict::{pixel_warnings, state_warnings};
use crate::camera::{CameraModel, Rays};
use crate::error::{not_finite, Error, Result};
use crate::geometry::unit_direction;
use crate::limits::check_iterations;
use crate::pose::Pose;
use crate::refine::prior::PosePrior;
use crate::refine::rays::angular_residual;
use crate::refine::{bearing_residual, reprojection_residual};
use crate::robust::estimators::{CentralPose, CentralResidual, GeneralizedPose};
use crate::robust::ransac::{self, Estimator, RansacOptions, RansacStats};
use nalgebra::{Vector2, Vector3};

type V3 = Vector3<f64>;

/// The result of a robust pose estimation.
#[derive(Debug, Clone, PartialEq)]
pub struct RobustSolution {
    /// The pose world -> camera (or device).
    pub pose: Pose,
    /// Which correspondences are inliers of `pose` (residual within the threshold).
    pub inliers: Vec<bool>,
    /// What the loop did.
    pub stats: RansacStats,
    /// Root mean square residual over the inliers, in the threshold's units (pixels with a camera, radians
    /// otherwise).
    pub rms: f64,
    /// Whether the confidence was reached before `max_iterations` and the final refinement converged.
    pub converged: bool,
    /// Whether the consensus is more than chance: at least [`MIN_INLIERS`] inliers and [`MIN_INLIER_RATIO`] of
    /// the correspondences.
    pub fit_ok: bool,
    /// One-line reasons not to trust the pose (a small consensus, no convergence); empty for a trusted one.
    pub warnings: Vec<String>,
    /// The first-order precision of the pose on its inliers, with the a-posteriori variance factor (rescale
    /// with [`PosePrecision::with_sigma`] for a known noise).
    pub precision: Option<PosePrecision>,
}

/// The options' values and the scores against `n` data.
pub(crate) fn validate_options(options: &RansacOptions, n: usize) -> Result<()> {
    let t = options.threshold;
    if !(t.is_finite() && t > 0.0) {
        return Err(Error::OutOfRange {
            parameter: "threshold",
            value: t,
            requirement: "finite and > 0 (the inlier bound on the residual, in pixels with a camera, radians \
                          otherwise)",
        });
    }
    let c = options.confidence;
    if !(c > 0.0 && c < 1.0) {
        return Err(Error::OutOfRange {
            parameter: "confidence",
            value: c,
            requirement: "in (0, 1), e.g. 0.9999",
        });
    }
    if options.max_iterations == 0 {
        return Err(Error::OutOfRange {
            parameter: "max_iterations",
            value: 0.0,
            requirement: "at least 1",
        });
    }
    check_iterations(options.max_iterations)?;
    if let Some(s) = &options.scores {
        check_length("scores", s.len(), n)?;
        if let Some(index) = s.iter().position(|v| !v.is_finite()) {
            return Err(Error::NotFinite {
                argument: "scores",
                index,
                value: vec![s[index]],
            });
        }
    }
    Ok(())
}

pub(crate) fn validate_points(
    object_points: &[V3],
    required: usize,
    method: &'static str,
) -> Result<()> {
    if object_points.len() >= required {
        if let Some(e) = not_finite("object_points", object_points) {
            return Err(e);
        }
    }
    check_distinct(object_points, method, required)
}

/// The RMS of the residual norms over the inliers.
pub(crate) fn inlier_rms<E: Estimator>(est: &E, model: &E::Model, inliers: &[bool]) -> f64 {
    let (sum, count) = inliers
        .iter()
        .enumerate()
        .filter(|(_, &b)| b)
        .fold((0.0, 0usize), |(s, c), (i, _)| {
            (s + est.residual(model, i), c + 1)
        });
    if count == 0 {
        f64::NAN
    } else {
        (sum / count as f64).sqrt()
    }
}

fn finish<E: Estimator<Model = Pose>>(
    est: &E,
    options: &RansacOptions,
    what: &str,
) -> Result<RobustSolution> {
    let r = ransac::ransac(est, options).ok_or_else(|| {
        Error::NoSolution(format!(
            "{what} found no pose: every one of the samples drawn was degenerate or had no solution; check the \
             correspondences (collinear or coincident points?) or raise max_iterations"
        ))
    })?;
    let rms = inlier_rms(est, &r.model, &r.inliers);
    let (fit_ok, mut warnings) = consensus_verdict(&r.inliers);
    let why = (!r.converged).then_some(
        "the confidence was not reached within max_iterations, or the final refit did not converge",
    );
    warnings.extend(state_warnings(why, false));
    Ok(RobustSolution {
        pose: r.model,
        inliers: r.inliers,
        stats: r.stats,
        rms,
        converged: r.converged,
        fit_ok,
        warnings,
        precision: None,
    })
}

/// The fewest inliers a consensus needs to be more than a chance one (a minimal sample's three always agree,
/// and a few outliers fall near any pose).
pub const MIN_INLIERS: usize = 6;

/// The smallest inlier ratio a consensus needs.
pub const MIN_INLIER_RATIO: f64 = 0.05;

/// Whether a consensus is large enough ([`MIN_INLIERS`], [`MIN_INLIER_RATIO`]), with the warning when not.
pub(crate) fn consensus_verdict(inliers: &[bool]) -> (bool, Vec<String>) {
    let n = inliers.len();
    let count = inliers.iter().filter(|&&b| b).count();
    if count >= MIN_INLIERS && count as f64 >= MIN_INLIER_RATIO * n as f64 {
        return (true, Vec::new());
    }
    let share = 100.0 * count as f64 / n.max(1) as f64;
    let warning = format!(
        "only {count} of {n} correspondences ({share:.1} %) are inliers: the consensus may be chance (at least \
         {MIN_INLIERS} and {} % are needed); check the matches or the threshold",
        100.0 * MIN_INLIER_RATIO
    );
    (false, vec![warning])
}

/// Robust central PnP: LO-RANSAC over P3P samples.
///
/// `bearings[i]` is the direction (any positive length) of `object_points[i]` in the camera frame. With
/// `camera = Some((model, pixels))` the residual is the reprojection error in pixels (`options.threshold` in
/// pixels) and the refinements are on the pixels; without, the residual is the angle between the bearing and the
/// transformed point (`options.threshold` in radians) and the refinements are on the bearings. Needs 4 or more
/// correspondences, not collinear.
pub fn ransac_pnp(
    object_points: &[V3],
    bearings: &[V3],
    camera: Option<(&dyn CameraModel, &[Vector2<f64>])>,
    options: &RansacOptions,
) -> Result<RobustSolution> {
    ransac_pnp_with_gravity(object_points, bearings, camera, options, None)
}

/// [`ransac_pnp`] with a known gravity direction (`gravity.gravity`, sigma 0 for exact): samples of two points
/// through the upright solver (Kukelova et al. 2010; far fewer samples at high outlier rates), and every
/// refinement with the gravity prior weighted by the image sigma `gravity.1` (pixels with a camera).
pub fn ransac_pnp_with_gravity(
    object_points: &[V3],
    bearings: &[V3],
    camera: Option<(&dyn CameraModel, &[Vector2<f64>])>,
    options: &RansacOptions,
    gravity: Option<(&PosePrior, f64)>,
) -> Result<RobustSolution> {
    let n = object_points.len();
    if let Some((prior, _)) = gravity {
        prior.validate()?;
    }
    check_length("bearings", bearings.len(), n)?;
    if let Some((_, pixels)) = camera {
        check_pixels(pixels, n)?;
    }
    // Three points fit up to four poses exactly: nothing to tell inliers from outliers.
    validate_points(object_points, 4, "ransac_pnp")?;
    check_not_collinear(object_points)?;
    let unit: Vec<Option<V3>> = bearings.iter().map(unit_direction).collect();
    if let Some(i) = unit.iter().position(Option::is_none) {
        return Err(Error::NotADirection {
            argument: "bearings",
            index: i,
            value: bearings[i].iter().copied().collect(),
        });
    }
    validate_options(options, n)?;
    let unit: Vec<V3> = unit.into_iter().flatten().collect();
    let residual = match camera {
        Some((camera, pixels)) => CentralResidual::Reprojection { camera, pixels },
        None => CentralResidual::Angular,
    };
    let mut est = CentralPose::new(object_points, &unit, residual);
    if let Some((prior, sigma)) = gravity.filter(|(p, _)| p.gravity.is_some()) {
        est = est.with_gravity(*prior, sigma);
    }
    let mut found = finish(&est, options, "ransac_pnp")?;
    if let Some((model, pixels)) = camera {
        found
            .warnings
            .extend(pixel_warnings(pixels, model.image_size()));
    }
    let inliers = (0..n).filter(|&i| found.inliers[i]);
    let pose = found.pose;
    found.precision = match camera {
        Some((model, pixels)) => precision_of_residuals(
            inliers.map(|i| reprojection_residual(&pose, &object_points[i], &pixels[i], model)),
            None,
        ),
        None => precision_of_residuals(
            inliers.map(|i| bearing_residual(&pose, &object_points[i], &unit[i])),
            None,
        ),
    };
    Ok(found)
}

/// Robust generalized PnP: LO-RANSAC over NP3P samples on the rays of a generalized device.
///
/// Ray `i` of `rays` observes `object_points[i]`; the residual is the angle between the ray's direction and the
/// direction from its origin to the transformed point (`options.threshold` in radians). Needs 4 or more
/// correspondences, not collinear, and rays in more than one direction.
pub fn ransac_gpnp(
    object_points: &[V3],
    rays: &Rays,
    options: &RansacOptions,
) -> Result<RobustSolution> {
    let n = object_points.len();
    rays.check_count(n)?;
    validate_points(object_points, 4, "ransac_gpnp")?;
    let rays = check_generalized(object_points, rays, GpnpMethod::Auto)?;
    validate_options(options, n)?;
    let est = GeneralizedPose::new(object_points, &rays);
    let mut found = finish(&est, options, "ransac_gpnp")?;
    let pose = found.pose;
    found.precision = precision_of_residuals(
        (0..n)
            .filter(|&i| found.inliers[i])
            .map(|i| angular_residual(&pose, object_points, &rays, i)),
        None,
    );
    Ok(found)
}
