//! The validated central entry points [`solve_pnp`] and [`solve_pnp_all`]: the input checked and normalized once
//! ([`super::checks::prepare`]), the method's starts ([`Method`]; for `auto` the fast path of [`fast`] first, the
//! full multi-start of [`full`] when its answer does not stand), each start refined by Levenberg-Marquardt in the
//! normalized frame, the minima ranked and judged ([`rank_minima`]: ambiguity, precision) and reported as
//! [`Solution`]s.

pub mod fast;
pub mod full;
pub mod method;

pub use super::methods::Method;

use super::auto::{refined_starts, AMBIGUITY_ANGLE_DEG, AMBIGUITY_SIGNIFICANCE};
use super::checks::{check_weighting, prepare, Prepared};
use super::precision::{information_matrix, max_rotation_std, PosePrecision};
use super::rank::{ranked_minima, SAME_MINIMUM};
use super::verdict::{
    attitude_pinned, better_minimum_warning, fit_verdict, is_explained_with_dof, pixel_warnings,
    state_warnings, with_precision_stats, ResidualUnits,
};
use crate::camera::CameraModel;
use crate::error::{Error, Result};
use crate::limits::check_iterations;
use crate::pnp::wang_zhao::WangZhaoOptions;
use crate::pose::{rotation_angle, Pose};
use crate::refine::prior::PosePrior;
use crate::refine::{
    bearing_residual, reported_residuals, reprojection_residual, LmOptions, LmResult, Loss,
    Termination, Weighting,
};
use crate::refine::{polish_in_frame, refine_in_frame, Observations};
use crate::report::{Stat, Stats};
use nalgebra::{Vector2, Vector3};
use std::borrow::Cow;
use std::cell::OnceCell;

/// Options of [`solve_pnp`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolveOptions {
    /// Refine the best candidate with Levenberg-Marquardt (on pixels when a camera is given, else on bearings).
    /// Default true.
    pub refine: bool,
    /// The refinement's options.
    pub lm: LmOptions,
    /// The standard deviation of the observation noise, in the units of the residuals (pixels per coordinate
    /// with a camera, radians on the tangent plane without). `None`: 1 px with a camera, 1e-3 rad without in the
    /// ambiguity test and as the weight of a prior, and the a-posteriori variance factor in the precision.
    pub noise_sigma: Option<f64>,
    /// Significance level of the ambiguity test (default 0.05): a second local minimum `j` makes the result
    /// `ambiguous` when its residuals pass the chi-square goodness-of-fit test, `sum r_j^2 / sigma^2 <=
    /// chi2_{1 - significance}(2n - 6)`, i.e. when the noise cannot rule it out.
    pub ambiguity_significance: f64,
    /// A pose is also `ambiguous` when the noise cannot pin its attitude down to this angle (degrees, default
    /// 10, the crane paper's bad-pose bound): when `2 sigma_rot` of the first-order covariance exceeds it, the
    /// cost valley is so flat that poses this far away are not ruled out (this is where two minima of the planar
    /// ambiguity have merged into one).
    pub ambiguity_angle_deg: f64,
    /// The options of [`Method::WangZhao`].
    pub wang_zhao: WangZhaoOptions,
    /// Soft priors on the pose (centre, gravity, attitude): every candidate is refined with them and the lowest
    /// total cost wins, so they select among the local minima. Their rows are weighted against the observations
    /// with `noise_sigma` (or its default). Default none.
    pub prior: Option<PosePrior>,
    /// Let `auto` answer from its fast path where that path can stand (default true); false runs the full
    /// multi-start on every problem.
    pub fast_path: bool,
    /// The loss of the refinement (default least squares); its scale is in the residuals' units (pixels with a
    /// camera). A robust loss bounds what a point far off can pull; the fit verdict still judges every point.
    pub loss: Loss,
}

impl Default for SolveOptions {
    fn default() -> Self {
        Self {
            refine: true,
            lm: LmOptions::default(),
            noise_sigma: None,
            ambiguity_significance: AMBIGUITY_SIGNIFICANCE,
            ambiguity_angle_deg: AMBIGUITY_ANGLE_DEG,
            wang_zhao: WangZhaoOptions::default(),
            prior: None,
            fast_path: true,
            loss: Loss::Squared,
        }
    }
}

/// The result of a PnP method.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    /// The pose world -> camera.
    pub pose: Pose,
    /// `0.5 sum r^2` of the final residuals (pixels with a camera, tangent-plane units on bearings).
    pub cost: f64,
    /// Root mean square of the per-point residual norms (pixels with a camera).
    pub rms: f64,
    /// The residual norm of every point.
    pub residuals: Vec<f64>,
    /// Refinement steps taken (0 without refinement).
    pub iterations: usize,
    /// Whether the refinement converged; true for a closed-form pose returned without refinement.
    pub converged: bool,
    /// The method that produced the pose.
    pub method: Method,
    /// Whether another pose explains the data about as well, or the noise does not pin the attitude down.
    pub ambiguous: bool,
    /// Whether the residuals are consistent with the noise ([`fit_verdict`]: every point imaged, none beyond
    /// 10 sigma, the chi-square test at 0.1 %).
    pub fit_ok: bool,
    /// One-line reasons not to trust the pose (a bad fit, no convergence, an ambiguity); empty for a trusted one.
    pub warnings: Vec<String>,
    /// The unrefined solver outputs, best first.
    pub candidates: Vec<Pose>,
    /// What the method reports beside the pose (empty for most methods).
    pub stats: Stats,
    /// The first-order precision of the pose (prior terms included), with `noise_sigma` when given, else the
    /// a-posteriori variance factor; `None` when it cannot be computed (no redundancy and no sigma, a singular
    /// normal matrix, a point behind the camera).
    pub precision: Option<PosePrecision>,
}

/// Validate the input, solve with `method`, refine, and report the best pose.
///
/// `bearings[i]` is the (not necessarily unit) direction of `object_points[i]` in the camera frame. With
/// `camera = Some((model, pixels))`, `pixels[i]` is the pixel of the same point and the refinement and the
/// reported residuals are in pixels; without, they are on the bearings' tangent planes.
pub fn solve_pnp(
    object_points: &[Vector3<f64>],
    bearings: &[Vector3<f64>],
    method: Method,
    options: &SolveOptions,
    camera: Option<(&dyn CameraModel, &[Vector2<f64>])>,
) -> Result<Solution> {
    let mut all = solve_pnp_all(object_points, bearings, method, options, camera)?;
    Ok(all.swap_remove(0))
}

/// Like [`solve_pnp`], but every distinct pose the method finds, each refined when `options.refine`, lowest
/// cost first (never empty).
pub fn solve_pnp_all(
    object_points: &[Vector3<f64>],
    bearings: &[Vector3<f64>],
    method: Method,
    options: &SolveOptions,
    camera: Option<(&dyn CameraModel, &[Vector2<f64>])>,
) -> Result<Vec<Solution>> {
    solve_pnp_weighted(object_points, bearings, method, options, camera, None)
}

/// Like [`solve_pnp_all`], with a weight per point (`weights[i]` the inverse of point `i`'s variance relative to
/// `noise_sigma`: a point measured twice as precisely has weight 4; 0 leaves a point out of the refinement). The
/// refinement, the verdicts and the precision take the weights; the solvers' starts do not.
pub fn solve_pnp_weighted(
    object_points: &[Vector3<f64>],
    bearings: &[Vector3<f64>],
    method: Method,
    options: &SolveOptions,
    camera: Option<(&dyn CameraModel, &[Vector2<f64>])>,
    weights: Option<&[f64]>,
) -> Result<Vec<Solution>> {
    check_iterations(options.lm.max_iterations)?;
    let weighting = Weighting {
        loss: options.loss,
        weights,
    };
    check_weighting(&weighting, object_points.len())?;
    let prepared = prepare(object_points, bearings, method, camera.map(|c| c.1))?;
    let prior = options.prior.filter(|p| !p.is_empty());
    if let Some(p) = &prior {
        p.validate()?;
    }
    // unit bearings where a solver or the refinement on bearings reads them (the fast path on pixels does not)
    let unit_bearings: OnceCell<Cow<'_, [Vector3<f64>]>> = OnceCell::new();
    let unit = || &**unit_bearings.get_or_init(|| prepared.unit_bearings());
    let plain = match camera {
        Some((model, pixels)) => Observations::Pixels(pixels, model),
        None => Observations::Bearings(unit()),
    };
    let observations = match weighting.is_plain() {
        true => plain,
        false => Observations::Weighted(&plain, weighting),
    };
    let problem = Problem {
        method,
        options,
        object_points,
        prepared: &prepared,
        observations,
        camera,
        prior: prior.as_ref(),
        sigma: options
            .noise_sigma
            .unwrap_or(default_sigma(camera.is_some())),
    };
    // A prior or a weighting changes the objective the fast path's test is about: with one, the full search runs.
    let plain_objective = prior.is_none() && weighting.is_plain();
    if method == Method::Auto && options.fast_path && options.refine && plain_objective {
        if let Some(found) = fast::solve(&problem) {
            return Ok(found);
        }
    }
    let (points, rows_bearings) = prepared.solver_rows(unit());
    let (raw, mut stats) = method.solve_reporting(&points, &rows_bearings, options);
    if method == Method::Auto {
        stats.push(("path", Stat::Text("full".into())));
    }
    let candidates: Vec<Pose> = raw
        .iter()
        .map(|p| prepared.frame.pose_to_original(p))
        .collect();
    let witnesses: Vec<Pose> = match method != Method::Auto && points.len() <= CROSS_CHECK_UP_TO {
        true => fast::fast_starts(&points, &rows_bearings, refined_starts(points.len()))
            .iter()
            .map(|p| prepared.frame.pose_to_original(p))
            .collect(),
        false => Vec::new(),
    };
    problem.refine_and_rank(&candidates, &witnesses, candidates.clone(), stats, unit)
}

/// Up to this many points, the answer of a method other than `auto` is judged against the minima the starts of
/// `auto`'s fast path (the best-scoring P3P poses) reach too: with few points the fit test has few degrees of freedom (`2 n - 6`), so a method's wrong minimum
/// can pass it while a better pose exists; such a pose makes the answer `ambiguous`, as it would `auto`'s.
pub const CROSS_CHECK_UP_TO: usize = 6;

/// The noise the verdicts assume when the caller gives none: 1 px on pixels, 1e-3 rad on bearings.
pub(crate) fn default_sigma(pixels: bool) -> f64 {
    if pixels {
        1.0
    } else {
        1e-3
    }
}

/// One checked central problem and what its starts are refined and judged with.
pub(crate) struct Problem<'a> {
    pub(crate) method: Method,
    pub(crate) options: &'a SolveOptions,
    pub(crate) object_points: &'a [Vector3<f64>],
    pub(crate) prepared: &'a Prepared<'a>,
    pub(crate) observations: Observations<'a>,
    pub(crate) camera: Option<(&'a dyn CameraModel, &'a [Vector2<f64>])>,
    pub(crate) prior: Option<&'a PosePrior>,
    /// The noise of the verdicts and of the prior's weight (the caller's or [`default_sigma`]).
    pub(crate) sigma: f64,
}

impl Problem<'_> {
    /// Every start (original frame) refined in the normalized frame (or evaluated, without refinement), then
    /// ranked and judged by [`rank_minima`]; the `witnesses` (starts of other solvers) are refined alike and
    /// judge the ambiguity only. `unit` gives the unit bearings (read only without refinement).
    pub(crate) fn refine_and_rank<'u>(
        &self,
        starts: &[Pose],
        witnesses: &[Pose],
        candidates: Vec<Pose>,
        stats: Stats,
        unit: impl Fn() -> &'u [Vector3<f64>],
    ) -> Result<Vec<Solution>> {
        let refined = |poses: &[Pose]| -> Vec<LmResult> {
            poses.iter().map(|p| self.refined(p, &unit)).collect()
        };
        rank_minima(refined(starts), refined(witnesses), candidates, stats, self)
    }

    /// One start refined in the normalized frame, or evaluated as it is when the options say not to refine.
    fn refined<'u>(&self, start: &Pose, unit: &impl Fn() -> &'u [Vector3<f64>]) -> LmResult {
        let prepared = self.prepared;
        match self.options.refine {
            true => refine_in_frame(
                start,
                &prepared.frame,
                &prepared.normalized,
                self.observations,
                self.prior.map(|p| (p, self.sigma)),
                &self.options.lm,
            ),
            false => {
                let mut r = evaluate(start, self.object_points, unit(), self.camera);
                r.cost += self.prior.map_or(0.0, |p| p.cost(start, self.sigma));
                r
            }
        }
    }

    /// The best minimum `found` taken on to rounding ([`polish_in_frame`]): the tolerances of a refinement stop
    /// it up to about 1e-6 of a standard deviation from the minimum, at a place that depends on the start;
    /// polished, every start that reaches the minimum gives the same pose. The steps taken are added to
    /// `found`'s; a polish that raises the cost leaves `found` as it is.
    fn polished(&self, found: LmResult) -> LmResult {
        let prepared = self.prepared;
        let prior_rows = self.prior.map(|p| (p, self.sigma));
        let polish = polish_in_frame(
            &found.pose,
            &prepared.frame,
            &prepared.normalized,
            self.observations,
            prior_rows,
        );
        let lowered = polish.cost <= found.cost * (1.0 + 1e-12);
        if !lowered {
            return found;
        }
        LmResult {
            iterations: found.iterations + polish.iterations,
            converged: found.converged,
            termination: found.termination,
            ..polish
        }
    }

    /// Whether every object point is in front of the camera under `pose`: on the side of its ray (`b . X > 0`,
    /// with `b` its bearing and `X` the point in the camera frame) and, through a camera, where the camera's
    /// model images it (for a pinhole z > 0; a fisheye or division model also images points behind the image
    /// plane, which the true pose of a wide-angle view has).
    fn in_front(&self, pose: &Pose) -> bool {
        let imaged = |p: &Vector3<f64>| {
            self.camera
                .is_none_or(|(camera, _)| camera.project(p).is_some())
        };
        self.object_points
            .iter()
            .zip(self.prepared.bearings)
            .all(|(x, b)| {
                let p = pose.transform(x);
                b.dot(&p) > 0.0 && imaged(&p)
            })
    }
}

/// The refined starts as the method's distinct minima: poses that put every point in front of the camera first
/// (only those, when there is one), then by cost; near-duplicates merged; each flagged `ambiguous` when another minimum in front passes the noise
/// test or the attitude of the best is not pinned down (see [`SolveOptions`]).
fn rank_minima(
    results: Vec<LmResult>,
    witnesses: Vec<LmResult>,
    candidates: Vec<Pose>,
    stats: Stats,
    problem: &Problem<'_>,
) -> Result<Vec<Solution>> {
    let Problem {
        method,
        options,
        object_points,
        observations,
        prior,
        sigma,
        ..
    } = *problem;
    let mut distinct = ranked_minima(results, |p| problem.in_front(p), &problem.prepared.frame);
    if distinct.is_empty() {
        return Err(Error::NoPoseFound {
            method: method.name(),
            count: object_points.len(),
            what: "points",
        });
    }
    // a refinement that did not converge stopped away from any minimum: nothing to polish to
    if options.refine && object_points.len() <= POLISH_UP_TO && distinct[0].1.converged {
        distinct[0].1 = problem.polished(std::mem::replace(
            &mut distinct[0].1,
            LmResult::invalid(&Pose::identity(), 0),
        ));
    }
    let prior_rows = prior.map_or(0, |p| p.dimension());
    let precision_of = |r: &LmResult| {
        // the refinement's last normal matrix when it has one (the same J^T J), else a pass over the points
        let mut info = match r.information {
            Some(info) if prior.is_none() => info,
            _ => information_matrix(&r.pose, object_points, observations)?,
        };
        if let Some(p) = prior {
            info += p.information(&r.pose) * (sigma * sigma);
        }
        PosePrecision::new(
            &info,
            r.cost,
            2 * object_points.len() + prior_rows,
            options.noise_sigma,
        )
    };
    let precisions: Vec<Option<PosePrecision>> =
        distinct.iter().map(|(_, r)| precision_of(r)).collect();
    let (distinct, precisions) = merged_within_precision(distinct, precisions, sigma);
    let another_minimum = distinct.iter().skip(1).any(|(in_front, r)| {
        *in_front
            && is_explained_with_dof(
                r.cost,
                (2 * object_points.len() + prior_rows) as i64 - 6,
                sigma,
                options.ambiguity_significance,
            )
    });
    let dof = (2 * object_points.len() + prior_rows) as i64 - 6;
    let witnessed = other_explaining_minimum(
        &witnesses,
        &distinct[0].1,
        precisions[0].as_ref(),
        problem,
        dof,
    );
    let flat = !attitude_pinned(precisions[0].as_ref(), sigma, options.ambiguity_angle_deg);
    let ambiguous = another_minimum || witnessed.is_some() || flat;
    let units = match observations.in_pixels() {
        true => ResidualUnits::Pixels,
        false => ResidualUnits::Bearings,
    };
    let weights = observations.split().1.weights;
    let input_warnings = problem.camera.map_or_else(Vec::new, |(model, pixels)| {
        pixel_warnings(pixels, model.image_size())
    });
    Ok(distinct
        .into_iter()
        .zip(precisions)
        .map(|((_, r), precision)| {
            let (fit_ok, mut warnings) = match weights {
                None => fit_verdict(&r.residuals, sigma, prior_rows as i64, units),
                Some(w) => {
                    // the test is on the residuals in units of each point's own noise
                    let scaled: Vec<f64> = r
                        .residuals
                        .iter()
                        .zip(w)
                        .map(|(r, w)| r * w.sqrt())
                        .collect();
                    fit_verdict(&scaled, sigma, prior_rows as i64, units)
                }
            };
            let why = (!r.converged).then(|| r.termination.describe());
            warnings.extend(state_warnings(why, ambiguous));
            if let Some(better) = witnessed.filter(|w| w.rms < BETTER_RMS_SHARE * r.rms) {
                let angle = rotation_angle(&r.pose.rotation, &better.pose.rotation).to_degrees();
                warnings.push(better_minimum_warning(angle, better.rms, r.rms, units));
            }
            warnings.extend(input_warnings.iter().cloned());
            (r, precision, fit_ok, warnings)
        })
        .map(|(r, precision, fit_ok, warnings)| Solution {
            pose: r.pose,
            cost: r.cost,
            rms: r.rms,
            residuals: r.residuals,
            iterations: r.iterations,
            converged: r.converged,
            method,
            ambiguous,
            fit_ok,
            warnings,
            candidates: candidates.clone(),
            stats: with_precision_stats(stats.clone(), precision.as_ref()),
            precision,
        })
        .collect())
}

/// The most points whose best minimum is polished ([`Problem::polished`]): below, a pass over the points costs
/// little and the problems are the ill-conditioned ones, where refinements from different starts stop furthest
/// apart (up to 1e-6 rad); above, they stop within about 1e-7 rad of each other and a polish step costs about a
/// fifth of the solve (at 200 points).
pub const POLISH_UP_TO: usize = 32;

/// Minima closer to the best than this many standard deviations of its attitude are the best one: the
/// refinement stopped in different places of one flat valley, not in two minima.
pub const SAME_WITHIN_STD: f64 = 0.5;

/// A witness minimum fits clearly better than a pose when its rms is below this share of the pose's.
const BETTER_RMS_SHARE: f64 = 0.5;

/// The lowest-cost minimum among the refined `witnesses` that is another minimum than `best` (beyond
/// [`SAME_MINIMUM`] and [`SAME_WITHIN_STD`] standard deviations of its attitude), converged, puts every point in
/// front of the camera and passes the ambiguity test with `dof` degrees of freedom.
fn other_explaining_minimum<'w>(
    witnesses: &'w [LmResult],
    best: &LmResult,
    precision: Option<&PosePrecision>,
    problem: &Problem<'_>,
    dof: i64,
) -> Option<&'w LmResult> {
    let frame = &problem.prepared.frame;
    let best_normalized = frame.pose_to_normalized(&best.pose);
    let std = precision.map(|p| {
        max_rotation_std(
            &p.with_sigma(problem.sigma)
                .covariance_rotation_translation(),
        )
    });
    witnesses
        .iter()
        .filter(|r| r.cost.is_finite() && r.converged)
        .filter(|r| {
            !frame
                .pose_to_normalized(&r.pose)
                .same_as(&best_normalized, SAME_MINIMUM)
        })
        .filter(|r| {
            std.is_none_or(|s| {
                rotation_angle(&best.pose.rotation, &r.pose.rotation) >= SAME_WITHIN_STD * s
            })
        })
        .filter(|r| {
            is_explained_with_dof(
                r.cost,
                dof,
                problem.sigma,
                problem.options.ambiguity_significance,
            )
        })
        .filter(|r| problem.in_front(&r.pose))
        .min_by(|a, b| a.cost.total_cmp(&b.cost))
}

/// The minima (best first) without those within [`SAME_WITHIN_STD`] standard deviations (at noise `sigma`) of the
/// best's attitude, with their precisions.
pub(crate) fn merged_within_precision(
    minima: Vec<(bool, LmResult)>,
    precisions: Vec<Option<PosePrecision>>,
    sigma: f64,
) -> (Vec<(bool, LmResult)>, Vec<Option<PosePrecision>>) {
    let Some(std) = precisions[0]
        .as_ref()
        .map(|p| max_rotation_std(&p.with_sigma(sigma).covariance_rotation_translation()))
    else {
        return (minima, precisions);
    };
    let best = minima[0].1.pose.rotation;
    minima
        .into_iter()
        .zip(precisions)
        .enumerate()
        .filter(|(k, ((_, r), _))| {
            *k == 0 || rotation_angle(&best, &r.pose.rotation) >= SAME_WITHIN_STD * std
        })
        .map(|(_, pair)| pair)
        .unzip()
}

/// Residuals of an unrefined pose, in the units the refinement would use.
fn evaluate(
    pose: &Pose,
    object_points: &[Vector3<f64>],
    bearings: &[Vector3<f64>],
    camera: Option<(&dyn CameraModel, &[Vector2<f64>])>,
) -> LmResult {
    let residuals: Vec<Vector2<f64>> = match camera {
        Some((model, pixels)) => object_points
            .iter()
            .zip(pixels)
            .map(|(x, px)| reprojection_residual(pose, x, px, model).0)
            .collect(),
        None => object_points
            .iter()
            .zip(bearings)
            .map(|(x, b)| bearing_residual(pose, x, b).0)
            .collect(),
    };
    let sq: f64 = residuals.iter().map(|r| r.norm_squared()).sum();
    let (residuals, rms, termination) = reported_residuals(
        residuals.iter().map(|r| r.norm()).collect(),
        Termination::GradientTolerance,
    );
    LmResult {
        pose: *pose,
        cost: 0.5 * sq,
        rms,
        residuals,
        iterations: 0,
        converged: termination.is_converged(),
        termination,
        information: None,
    }
}
