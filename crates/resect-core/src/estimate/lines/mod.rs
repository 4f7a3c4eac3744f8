//! The validated entry point of the pose from points and lines, [`solve_pnpl`] (the problem of PoseLib's
//! `estimate_absolute_pose_pnpl`, V. Larsson et al., github.com/PoseLib/PoseLib, without its RANSAC), and its
//! robust form [`robust::ransac_pnpl`].
//!
//! A point is a world point seen along a bearing (and at a pixel through a camera); a line is two distinct world
//! points on it seen as an image segment through two image points ([`LineObservation`]). The starts are the poses
//! of minimal samples of three features, each solved by the solver its composition calls for
//! ([`crate::robust::pnpl::minimal_poses`]: P3P, P2P1LL, P1P2LL, P3LL): every sample of a small problem, a fixed
//! number of seeded random ones of a large one. The starts are scored on every feature, the best distinct ones
//! refined on the joint objective ([`crate::refine::lines`]), and the minima ranked and judged as the points-only
//! entry point judges them ([`super::verdict`], [`super::precision`], [`super::rank`]): the fit test on the
//! `2 points + 2 lines - 6` degrees of freedom of all residuals, the ambiguity of a second minimum the noise
//! explains or of an attitude the noise does not pin down, the precision from the joint normal matrix.

pub mod robust;

use super::auto::all_triples;
use super::central::{
    default_sigma, merged_within_precision, Solution, SolveOptions, POLISH_UP_TO,
};
use super::checks::{check_not_collinear, check_weighting, degenerate};
use super::methods::Method;
use super::precision::PosePrecision;
use super::rank::{ranked_minima, SAME_START};
use super::verdict::{
    attitude_pinned, fit_verdict, is_explained_with_dof, pixel_warnings, state_warnings,
    with_precision_stats, ResidualUnits,
};
use crate::camera::CameraModel;
use crate::error::{Configuration, Error, Result};
use crate::geometry::unit_direction;
use crate::limits::check_iterations;
use crate::pose::Pose;
use crate::refine::lines::{LineObservation, PointsAndLines};
use crate::refine::{reported_residuals, LmResult, Observations, Termination, Weighting};
use crate::report::Stat;
use crate::rng::Rng;
use crate::robust::pnpl::minimal_poses;
use nalgebra::{Matrix3, Vector2, Vector3};

type V3 = Vector3<f64>;
type V2 = Vector2<f64>;

/// The pixels of a problem of points and lines and the camera that measured them.
#[derive(Clone, Copy)]
pub struct PnplPixels<'a> {
    /// The camera model.
    pub camera: &'a dyn CameraModel,
    /// The pixel of every point (one per object point).
    pub points: &'a [V2],
    /// The two image points of every segment (one pair per line).
    pub lines: &'a [[V2; 2]],
}

/// Up to this many samples of three features, every one is solved; above, [`RANDOM_SAMPLES`] seeded random ones.
pub const ALL_SAMPLES_UP_TO: usize = 60;

/// The random samples of a large problem.
pub const RANDOM_SAMPLES: usize = 40;

/// The best-scoring distinct starts that are refined.
pub const REFINED_STARTS: usize = 8;

/// The seed of the random samples (the same input gives the same answer).
const SAMPLE_SEED: u64 = 0x706e_706c;

/// Features within this share of the scene's extent of a common line or point make a degenerate configuration,
/// and line directions within this angle (radians) are parallel.
const DEGENERATE_TOLERANCE: f64 = 1e-9;

/// Validate the input, solve every minimal sample the features allow, refine the best starts on points and lines
/// together, and report every distinct minimum, best first (never empty).
///
/// `bearings[i]` is the (not necessarily unit) direction of `object_points[i]` in the camera frame;
/// `line_points[j]` are two distinct world points on line `j` and `line_bearings[j]` the directions of the two
/// image points of its segment (any two distinct points of the imaged line; the residuals are the ends' noise
/// when `line_points[j]` are the points they see). With `pixels`, the residuals and the verdicts are in pixels
/// (a line's through the camera's scale at its ends); without, in radians. A pose needs three features: 3 points
/// or more, 2 points and a line, a point and 2 lines, or 3 lines (more of any kind work alike); a single point
/// with two parallel lines has no minimal solver and gives [`Error::NoPoseFound`].
///
/// Errors: lengths that differ (`bearings`, `line_bearings`, `pixels.points`, `pixels.lines`), non-finite
/// values, a line whose world points or image points coincide ([`Error::ZeroLengthLine`]), fewer than three
/// features ([`Error::TooFewFeatures`]), and the configurations that determine no pose: every world point on one
/// line, lines alone that are all parallel, lines all through one point with every point at it
/// ([`Error::DegenerateConfiguration`]). A configuration that determines the pose only up to a finite set (three
/// features) or barely (a flat cost valley) is reported `ambiguous`.
///
/// The solutions' `residuals` are the points' norms, then the lines' (the norm of a line's two residuals);
/// `method` is [`Method::Auto`]. `options.prior` is not supported (an error); `options.loss` applies to every
/// feature's squared residual norm.
pub fn solve_pnpl(
    object_points: &[V3],
    bearings: &[V3],
    line_points: &[[V3; 2]],
    line_bearings: &[[V3; 2]],
    pixels: Option<PnplPixels<'_>>,
    options: &SolveOptions,
) -> Result<Vec<Solution>> {
    let checked = check_pnpl(
        "solve_pnpl",
        3,
        (object_points, bearings),
        (line_points, line_bearings),
        pixels,
    )?;
    check_options(options)?;
    solve_checked(object_points, &checked, pixels, options, &[])
}

/// Checked points and lines: the points' unit bearings and the lines' observations.
pub(crate) struct Checked {
    pub(crate) unit: Vec<V3>,
    pub(crate) lines: Vec<LineObservation>,
}

/// The options `solve_pnpl` reads: the iteration cap, the loss's scale, no prior.
pub(crate) fn check_options(options: &SolveOptions) -> Result<()> {
    check_iterations(options.lm.max_iterations)?;
    let loss_only = Weighting {
        loss: options.loss,
        weights: None,
    };
    check_weighting(&loss_only, 0)?;
    if options.prior.is_some_and(|p| !p.is_empty()) {
        return Err(Error::InvalidInput(
            "solve_pnpl takes no prior (options.prior); solve with points alone (solve_pnp) for one".into(),
        ));
    }
    Ok(())
}

/// Every input check of the points and the lines, in argument order, for `method`, which needs `required`
/// features.
pub(crate) fn check_pnpl(
    method: &'static str,
    required: usize,
    (object_points, bearings): (&[V3], &[V3]),
    (line_points, line_bearings): (&[[V3; 2]], &[[V3; 2]]),
    pixels: Option<PnplPixels<'_>>,
) -> Result<Checked> {
    let (np, nl) = (object_points.len(), line_points.len());
    let mismatch = |argument, actual, reference, expected| {
        (actual != expected).then_some(Error::LengthMismatch {
            argument,
            actual,
            reference,
            expected,
        })
    };
    let lengths = [
        mismatch("bearings", bearings.len(), "object_points", np),
        mismatch("line_bearings", line_bearings.len(), "line_points", nl),
        pixels.and_then(|p| mismatch("pixels", p.points.len(), "object_points", np)),
        pixels.and_then(|p| mismatch("line_pixels", p.lines.len(), "line_points", nl)),
    ];
    if let Some(e) = lengths.into_iter().flatten().next() {
        return Err(e);
    }
    first_not_finite("object_points", object_points.iter().map(|p| p.as_slice()))?;
    first_not_finite("line_points", line_points.iter().map(|l| pair(l).to_vec()))?;
    if let Some(p) = pixels {
        first_not_finite("pixels", p.points.iter().map(|x| x.as_slice()))?;
        first_not_finite("line_pixels", p.lines.iter().map(|l| pair(l).to_vec()))?;
    }
    let unit = bearings
        .iter()
        .enumerate()
        .map(|(i, b)| {
            unit_direction(b).ok_or_else(|| Error::NotADirection {
                argument: "bearings",
                index: i,
                value: b.iter().copied().collect(),
            })
        })
        .collect::<Result<Vec<V3>>>()?;
    for (j, l) in line_points.iter().enumerate() {
        if (l[1] - l[0]).norm() <= 1e-12 * l[0].amax().max(l[1].amax()) {
            return Err(Error::ZeroLengthLine {
                argument: "line_points",
                index: j,
            });
        }
    }
    let lines = (0..nl)
        .map(|j| line_observation(j, line_points[j], line_bearings[j], pixels))
        .collect::<Result<Vec<_>>>()?;
    if np + nl < required {
        return Err(Error::TooFewFeatures {
            method,
            required,
            points: np,
            lines: nl,
        });
    }
    check_determined(object_points, line_points)?;
    Ok(Checked { unit, lines })
}

fn pair<const D: usize>(l: &[nalgebra::SVector<f64, D>; 2]) -> Vec<f64> {
    l[0].iter().chain(l[1].iter()).copied().collect()
}

/// `NotFinite` for the first row of `argument` that holds a NaN or an infinity.
fn first_not_finite<R: AsRef<[f64]>>(
    argument: &'static str,
    rows: impl Iterator<Item = R>,
) -> Result<()> {
    for (index, row) in rows.enumerate() {
        let row = row.as_ref();
        if !row.iter().all(|v| v.is_finite()) {
            return Err(Error::NotFinite {
                argument,
                index,
                value: row.to_vec(),
            });
        }
    }
    Ok(())
}

/// The observation of line `j`: its bearings checked, its segment of non-zero length.
fn line_observation(
    j: usize,
    points: [V3; 2],
    ends: [V3; 2],
    pixels: Option<PnplPixels<'_>>,
) -> Result<LineObservation> {
    if let Some(b) = ends.iter().find(|b| unit_direction(b).is_none()) {
        return Err(Error::NotADirection {
            argument: "line_bearings",
            index: j,
            value: b.iter().copied().collect(),
        });
    }
    let observed = match pixels {
        Some(p) => LineObservation::from_camera(points, ends, p.camera),
        None => LineObservation::from_bearings(points, ends),
    };
    let coincident_pixels = pixels.is_some_and(|p| (p.lines[j][1] - p.lines[j][0]).norm() == 0.0);
    match observed {
        Some(line) if !coincident_pixels => Ok(line),
        _ => Err(Error::ZeroLengthLine {
            argument: match pixels {
                Some(_) => "line_pixels",
                None => "line_bearings",
            },
            index: j,
        }),
    }
}

/// The configurations that determine no pose: every world point on one line (the rotation about it is free),
/// lines alone all parallel (the translation along them is free), lines through one point with every point at
/// it (the distance to it is free).
fn check_determined(points: &[V3], lines: &[[V3; 2]]) -> Result<()> {
    let all: Vec<V3> = points
        .iter()
        .copied()
        .chain(lines.iter().flatten().copied())
        .collect();
    check_not_collinear(&all)?;
    if lines.is_empty() {
        return Ok(());
    }
    let centroid = all.iter().sum::<V3>() / all.len() as f64;
    let extent = all
        .iter()
        .map(|p| (p - centroid).norm())
        .fold(0.0, f64::max);
    let directions: Vec<V3> = lines.iter().map(|l| (l[1] - l[0]).normalize()).collect();
    let parallel = directions
        .iter()
        .all(|d| d.cross(&directions[0]).norm() <= DEGENERATE_TOLERANCE);
    if parallel && points.is_empty() {
        return Err(degenerate(Configuration::ParallelLines));
    }
    // the point nearest every line in least squares, sum (I - d d^T) c = sum (I - d d^T) X
    let (mut a, mut b) = (Matrix3::zeros(), V3::zeros());
    for (l, d) in lines.iter().zip(&directions) {
        let across = Matrix3::identity() - d * d.transpose();
        a += across;
        b += across * (l[0] - centroid);
    }
    let Some(c) = (!parallel).then(|| a.lu().solve(&b)).flatten() else {
        return Ok(());
    };
    let near = DEGENERATE_TOLERANCE * extent;
    let through = lines.iter().zip(&directions).all(|(l, d)| {
        let x = l[0] - centroid - c;
        (x - d * d.dot(&x)).norm() <= near
    });
    if through && points.iter().all(|p| (p - centroid - c).norm() <= near) {
        return Err(degenerate(Configuration::ConcurrentLines));
    }
    Ok(())
}

/// A checked problem of points and lines: its data, its joint objective in the normalized frame and the options.
struct Problem<'a> {
    object_points: &'a [V3],
    checked: &'a Checked,
    pixels: Option<PnplPixels<'a>>,
    joint: PointsAndLines<'a>,
    options: &'a SolveOptions,
    sigma: f64,
}

/// [`solve_pnpl`] on checked input, with `extra_starts` (original frame) beside the minimal samples' poses.
pub(crate) fn solve_checked(
    object_points: &[V3],
    checked: &Checked,
    pixels: Option<PnplPixels<'_>>,
    options: &SolveOptions,
    extra_starts: &[Pose],
) -> Result<Vec<Solution>> {
    let observations = match pixels {
        Some(p) => Observations::Pixels(p.points, p.camera),
        None => Observations::Bearings(&checked.unit),
    };
    let joint = PointsAndLines::new(object_points, observations, &checked.lines, options.loss)
        .ok_or_else(|| degenerate(Configuration::CoincidentPoints))?;
    let problem = Problem {
        object_points,
        checked,
        pixels,
        joint,
        options,
        sigma: options
            .noise_sigma
            .unwrap_or(default_sigma(pixels.is_some())),
    };
    let samples = feature_samples(object_points.len() + checked.lines.len());
    let frame = &problem.joint.frame;
    let candidates: Vec<Pose> = samples
        .iter()
        .flat_map(|s| {
            minimal_poses(
                &problem.joint.points,
                &checked.unit,
                &problem.joint.lines,
                s,
            )
        })
        .map(|p| frame.pose_to_original(&p))
        .chain(extra_starts.iter().copied())
        .collect();
    let mut scored: Vec<(bool, f64, Pose)> = candidates
        .iter()
        .map(|p| (problem.in_front(p), problem.joint.cost(p), *p))
        .filter(|(_, cost, _)| cost.is_finite())
        .collect();
    scored.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.total_cmp(&b.1)));
    // the best distinct starts, the search stopped once there are enough (hundreds of candidates)
    let mut starts: Vec<Pose> = Vec::with_capacity(REFINED_STARTS);
    let mut kept: Vec<Pose> = Vec::with_capacity(REFINED_STARTS);
    for (_, _, pose) in scored {
        let normalized = frame.pose_to_normalized(&pose);
        if starts.len() == REFINED_STARTS {
            break;
        }
        if normalized.is_finite() && !kept.iter().any(|k| k.same_as(&normalized, SAME_START)) {
            kept.push(normalized);
            starts.push(pose);
        }
    }
    let refined: Vec<LmResult> = starts.iter().map(|s| problem.refined(s)).collect();
    let stats = vec![
        ("points", Stat::Count(object_points.len())),
        ("lines", Stat::Count(checked.lines.len())),
        ("samples", Stat::Count(samples.len())),
        ("starts", Stat::Count(starts.len())),
    ];
    problem.ranked(refined, candidates, stats)
}

/// The minimal samples of `n` features: all of them up to [`ALL_SAMPLES_UP_TO`], else [`RANDOM_SAMPLES`] seeded
/// random ones.
fn feature_samples(n: usize) -> Vec<[usize; 3]> {
    let all = n * n.saturating_sub(1) * n.saturating_sub(2) / 6;
    if all <= ALL_SAMPLES_UP_TO {
        return all_triples(&(0..n).collect::<Vec<_>>());
    }
    let mut rng = Rng::new(SAMPLE_SEED);
    (0..RANDOM_SAMPLES)
        .map(|_| rng.distinct_triple(n))
        .collect()
}

impl Problem<'_> {
    /// Every point in front of the camera (on the side of its bearing and, through a camera, imaged) and every
    /// line's segment meeting it in front.
    fn in_front(&self, pose: &Pose) -> bool {
        let points = self
            .object_points
            .iter()
            .zip(&self.checked.unit)
            .all(|(x, b)| {
                let p = pose.transform(x);
                b.dot(&p) > 0.0 && self.pixels.is_none_or(|px| px.camera.project(&p).is_some())
            });
        points && self.checked.lines.iter().all(|l| l.in_front(pose))
    }

    /// One start refined, or evaluated as it is when the options say not to refine.
    fn refined(&self, start: &Pose) -> LmResult {
        if self.options.refine {
            return self.joint.refine(start, &self.options.lm);
        }
        let (residuals, rms, termination) = reported_residuals(
            self.joint.residual_norms(start),
            Termination::GradientTolerance,
        );
        LmResult {
            pose: *start,
            cost: self.joint.cost(start),
            rms,
            residuals,
            iterations: 0,
            converged: termination.is_converged(),
            termination,
            information: None,
        }
    }

    /// The number of residual components (two per feature).
    fn components(&self) -> usize {
        2 * (self.object_points.len() + self.checked.lines.len())
    }

    /// The precision of a minimum: the refinement's last normal matrix, else one pass over the features.
    fn precision(&self, r: &LmResult) -> Option<PosePrecision> {
        let info = r.information.or_else(|| self.joint.information(&r.pose))?;
        PosePrecision::new(&info, r.cost, self.components(), self.options.noise_sigma)
    }

    /// The refined starts as distinct minima, ranked and judged as [`super::central`] judges the minima of points.
    fn ranked(
        &self,
        results: Vec<LmResult>,
        candidates: Vec<Pose>,
        stats: crate::report::Stats,
    ) -> Result<Vec<Solution>> {
        let options = self.options;
        let mut distinct = ranked_minima(results, |p| self.in_front(p), &self.joint.frame);
        if distinct.is_empty() {
            return Err(Error::NoPoseFound {
                method: "solve_pnpl",
                count: self.components() / 2,
                what: "features",
            });
        }
        let features = self.components() / 2;
        if options.refine && features <= POLISH_UP_TO && distinct[0].1.converged {
            let polish = self.joint.polish(&distinct[0].1.pose);
            let best = &mut distinct[0].1;
            if polish.cost <= best.cost * (1.0 + 1e-12) {
                *best = LmResult {
                    iterations: best.iterations + polish.iterations,
                    converged: best.converged,
                    termination: best.termination,
                    ..polish
                };
            }
        }
        let precisions: Vec<Option<PosePrecision>> =
            distinct.iter().map(|(_, r)| self.precision(r)).collect();
        let (distinct, precisions) = merged_within_precision(distinct, precisions, self.sigma);
        let dof = self.components() as i64 - 6;
        let another_minimum = distinct.iter().skip(1).any(|(in_front, r)| {
            *in_front
                && is_explained_with_dof(r.cost, dof, self.sigma, options.ambiguity_significance)
        });
        let flat = !attitude_pinned(
            precisions[0].as_ref(),
            self.sigma,
            options.ambiguity_angle_deg,
        );
        let ambiguous = another_minimum || flat;
        let units = match self.pixels {
            Some(_) => ResidualUnits::Pixels,
            None => ResidualUnits::Bearings,
        };
        let input_warnings = self.pixels.map_or_else(Vec::new, |p| {
            let all: Vec<V2> = p
                .points
                .iter()
                .chain(p.lines.iter().flatten())
                .copied()
                .collect();
            pixel_warnings(&all, p.camera.image_size())
        });
        Ok(distinct
            .into_iter()
            .zip(precisions)
            .map(|((_, r), precision)| {
                let (fit_ok, mut warnings) = fit_verdict(&r.residuals, self.sigma, 0, units);
                let why = (!r.converged).then(|| r.termination.describe());
                warnings.extend(state_warnings(why, ambiguous));
                warnings.extend(input_warnings.iter().cloned());
                Solution {
                    pose: r.pose,
                    cost: r.cost,
                    rms: r.rms,
                    residuals: r.residuals,
                    iterations: r.iterations,
                    converged: r.converged,
                    method: Method::Auto,
                    ambiguous,
                    fit_ok,
                    warnings,
                    candidates: candidates.clone(),
                    stats: with_precision_stats(stats.clone(), precision.as_ref()),
                    precision,
                }
            })
            .collect())
    }
}
