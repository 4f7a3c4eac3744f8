//! The robust pose from points and lines, [`ransac_pnpl`]: the LO-RANSAC loop of [`crate::robust::ransac`] over
//! mixed minimal samples ([`crate::robust::pnpl::PointsAndLinesPose`]), then [`super::solve_pnpl`]'s search and
//! verdicts on the inliers, with the loop's model among its starts, and the inliers recomputed at its pose.

use super::{check_pnpl, solve_checked, Checked, PnplPixels};
use crate::error::{Error, Result};
use crate::estimate::central::SolveOptions;
use crate::estimate::precision::PosePrecision;
use crate::estimate::robust::{consensus_verdict, validate_options};
use crate::estimate::verdict::state_warnings;
use crate::pose::Pose;
use crate::robust::pnpl::PointsAndLinesPose;
use crate::robust::ransac::{self, Estimator, RansacOptions, RansacStats};
use nalgebra::Vector3;

type V3 = Vector3<f64>;

/// The result of [`ransac_pnpl`]: [`crate::estimate::RobustSolution`]'s fields, with the inliers of the points
/// and of the lines apart.
#[derive(Debug, Clone, PartialEq)]
pub struct RobustPnplSolution {
    /// The pose world -> camera.
    pub pose: Pose,
    /// Which points are inliers of `pose` (reprojection error within the threshold).
    pub point_inliers: Vec<bool>,
    /// Which lines are inliers of `pose` (both plane residuals within the threshold).
    pub line_inliers: Vec<bool>,
    /// What the loop did (its inliers over points and lines together).
    pub stats: RansacStats,
    /// Root mean square error over the inliers (a line's larger end residual), in the threshold's units.
    pub rms: f64,
    /// Whether the confidence was reached before `max_iterations` and the final refinement converged.
    pub converged: bool,
    /// Whether the consensus is more than chance ([`crate::estimate::robust::MIN_INLIERS`] features and
    /// [`crate::estimate::robust::MIN_INLIER_RATIO`] of them).
    pub fit_ok: bool,
    /// Whether another pose explains the inliers about as well, or their noise does not pin the attitude down.
    pub ambiguous: bool,
    /// One-line reasons not to trust the pose (a small consensus, no convergence, an ambiguity).
    pub warnings: Vec<String>,
    /// The first-order precision of the pose on its inliers, with the a-posteriori variance factor.
    pub precision: Option<PosePrecision>,
}

/// Robust pose from points and lines: LO-RANSAC over samples of three features (the composition picks P3P,
/// P2P1LL, P1P2LL or P3LL), a point an inlier when its reprojection error (pixels with `pixels`, else the angle
/// in radians) is within `options.threshold`, a line when both its plane residuals are; the final pose is
/// [`super::solve_pnpl`]'s best minimum on the inliers. The arguments are those of [`super::solve_pnpl`];
/// `options.scores`, when given, hold one score per point, then one per line. Needs 4 features or more.
pub fn ransac_pnpl(
    object_points: &[V3],
    bearings: &[V3],
    line_points: &[[V3; 2]],
    line_bearings: &[[V3; 2]],
    pixels: Option<PnplPixels<'_>>,
    options: &RansacOptions,
) -> Result<RobustPnplSolution> {
    // three features fit a pose exactly: nothing to tell inliers from outliers
    let checked = check_pnpl(
        "ransac_pnpl",
        4,
        (object_points, bearings),
        (line_points, line_bearings),
        pixels,
    )?;
    let (np, nl) = (object_points.len(), line_points.len());
    validate_options(options, np + nl)?;
    let estimator = PointsAndLinesPose::new(
        object_points,
        &checked.unit,
        pixels.map(|p| (p.camera, p.points)),
        &checked.lines,
    );
    let found = ransac::ransac(&estimator, options).ok_or_else(|| {
        Error::NoSolution(
            "ransac_pnpl found no pose: every sample drawn was degenerate or had no solution; check the \
             correspondences or raise max_iterations"
                .into(),
        )
    })?;
    let inliers: Vec<usize> = (0..np + nl).filter(|&i| found.inliers[i]).collect();
    let solve_options = SolveOptions::default();
    let best = inlier_subset(&estimator, &inliers, pixels)
        .and_then(|(sub, checked_sub, px)| {
            let px = px.as_ref().map(|(points, lines)| PnplPixels {
                camera: pixels.map(|p| p.camera).expect("pixels of a camera"),
                points,
                lines,
            });
            solve_checked(&sub, &checked_sub, px, &solve_options, &[found.model]).ok()
        })
        .map(|mut all| all.swap_remove(0));
    let t2 = options.threshold * options.threshold;
    let pose = best.as_ref().map_or(found.model, |s| s.pose);
    let flags: Vec<bool> = (0..np + nl)
        .map(|i| estimator.residual(&pose, i) <= t2)
        .collect();
    let (sum, count) = (0..np + nl)
        .filter(|&i| flags[i])
        .fold((0.0, 0usize), |(s, c), i| {
            (s + estimator.residual(&pose, i), c + 1)
        });
    let (fit_ok, mut warnings) = consensus_verdict(&flags);
    let converged = found.converged && best.as_ref().is_some_and(|s| s.converged);
    let ambiguous = best.as_ref().is_none_or(|s| s.ambiguous);
    let why = (!converged).then_some(
        "the confidence was not reached within max_iterations, or the final refinement did not converge",
    );
    warnings.extend(state_warnings(why, ambiguous));
    Ok(RobustPnplSolution {
        pose,
        point_inliers: flags[..np].to_vec(),
        line_inliers: flags[np..].to_vec(),
        stats: found.stats,
        rms: if count == 0 {
            f64::NAN
        } else {
            (sum / count as f64).sqrt()
        },
        converged,
        fit_ok,
        ambiguous,
        warnings,
        precision: best.and_then(|s| s.precision),
    })
}

/// The points' pixels and the lines' pixels of a subset.
type SubsetPixels = (
    Vec<nalgebra::Vector2<f64>>,
    Vec<[nalgebra::Vector2<f64>; 2]>,
);

/// The inlier features as a checked problem of their own (`None` when they are too few for a pose).
fn inlier_subset(
    estimator: &PointsAndLinesPose<'_>,
    inliers: &[usize],
    pixels: Option<PnplPixels<'_>>,
) -> Option<(Vec<V3>, Checked, Option<SubsetPixels>)> {
    let (points, unit, point_pixels, lines) = estimator.subset(inliers);
    if points.len() + lines.len() < 3 {
        return None;
    }
    let np = pixels.map_or(0, |p| p.points.len());
    let line_pixels = pixels.map(|p| {
        inliers
            .iter()
            .filter(|&&i| i >= np)
            .map(|&i| p.lines[i - np])
            .collect::<Vec<_>>()
    });
    let checked = Checked { unit, lines };
    Some((points, checked, line_pixels.map(|l| (point_pixels, l))))
}
