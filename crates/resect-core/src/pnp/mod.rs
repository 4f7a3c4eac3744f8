//! Central PnP: the solvers (one per file), the [`Method`] that names them and the validated public entry
//! [`solve_pnp`].
//!
//! The solvers are minimal in the sense of the layering: they never fail and return zero or more poses. The entry
//! point validates the input, normalizes the world points (centre and scale, so that unit cubes and coordinates of
//! 1e5 mm behave alike), runs the method, refines the best candidate with Levenberg-Marquardt and reports a
//! [`Solution`], the type every central method returns.

pub mod ansar;
pub mod auto;
pub mod auto_fast;
pub mod dlt;
pub mod epnp;
pub mod geometry;
pub mod ippe;
pub mod oi;
pub mod p3p;
pub mod posit;
mod prepare;
pub mod rpp;
pub mod sqpnp;
pub mod wang_zhao;

use crate::camera::CameraModel;
use crate::error::{Error, Result};
use crate::pose::Pose;
use crate::precision::{information_matrix, PosePrecision};
use crate::prior::PosePrior;
use crate::refine::{bearing_residual, reprojection_residual, LmOptions, LmResult};
use crate::refine::{max_rotation_std, refine_in_frame, Observations};
use geometry::Similarity;
use nalgebra::{Vector2, Vector3};
use prepare::prepare;
use std::borrow::Cow;
use std::cell::OnceCell;

/// A central PnP method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Method {
    /// Every applicable solver's candidates, each refined, the lowest cost kept (4+ points).
    Auto,
    /// The normalized direct linear transform ([`dlt`]): 6+ non-coplanar or 4+ coplanar points.
    Dlt,
    /// EPnP ([`epnp`]): 4+ points, coplanar or not.
    Epnp,
    /// Orthogonal iteration of Lu, Hager & Mjolsness ([`oi`]) from its weak-perspective start: 4+ points.
    Oi,
    /// Robust pose from a planar target of Schweighofer & Pinz ([`rpp`]): both local minima, 4+ coplanar points.
    Rpp,
    /// POSIT ([`posit`]): DeMenthon & Davis for non-coplanar points, Oberkampf et al. (both branches) for
    /// coplanar points; 4+ points.
    Posit,
    /// Ansar & Daniilidis' linear method ([`ansar`]): 4+ points, coplanar or not.
    Ansar,
    /// SQPnP ([`sqpnp`]): globally optimal on the object-space error, 3+ points, coplanar or not.
    Sqpnp,
    /// Wang & Zhao's stable pose method ([`wang_zhao`]): 4+ points, coplanar or not.
    WangZhao,
    /// Lambda Twist P3P ([`p3p`]): every solution of 3 points; with more, the solutions of well-spread triples
    /// ranked over all points.
    P3p,
    /// IPPE ([`ippe`]): 4+ coplanar points, both poses of the planar ambiguity.
    Ippe,
}

impl Method {
    /// Every method, in the order they are documented.
    pub const ALL: &'static [Method] = &[
        Method::Auto,
        Method::Dlt,
        Method::Epnp,
        Method::Oi,
        Method::Rpp,
        Method::Posit,
        Method::Ansar,
        Method::Sqpnp,
        Method::WangZhao,
        Method::P3p,
        Method::Ippe,
    ];

    /// The name the API and the Python bindings use.
    pub fn name(self) -> &'static str {
        match self {
            Method::Auto => "auto",
            Method::Dlt => "dlt",
            Method::Epnp => "epnp",
            Method::Oi => "oi",
            Method::Rpp => "rpp",
            Method::Posit => "posit",
            Method::Ansar => "ansar",
            Method::Sqpnp => "sqpnp",
            Method::WangZhao => "wang-zhao",
            Method::P3p => "p3p",
            Method::Ippe => "ippe",
        }
    }

    /// The method of a name (case-insensitive).
    pub fn from_name(name: &str) -> Result<Method> {
        let wanted = name.trim().to_ascii_lowercase();
        Method::ALL
            .iter()
            .copied()
            .find(|m| m.name() == wanted)
            .ok_or_else(|| {
                let names: Vec<&str> = Method::ALL.iter().map(|m| m.name()).collect();
                Error::InvalidInput(format!(
                    "unknown PnP method {name:?}; choose one of: {}",
                    names.join(", ")
                ))
            })
    }

    /// The fewest points the method accepts for a scene that is coplanar or not.
    pub fn min_points(self, coplanar: bool) -> usize {
        match (self, coplanar) {
            (Method::Dlt, false) => 6,
            (Method::Dlt, true)
            | (Method::Epnp, _)
            | (Method::Auto, _)
            | (Method::Oi, _)
            | (Method::Rpp, _)
            | (Method::Posit, _)
            | (Method::Ansar, _)
            | (Method::WangZhao, _)
            | (Method::Ippe, _) => 4,
            (Method::Sqpnp, _) | (Method::P3p, _) => 3,
        }
    }

    /// Whether the method applies to coplanar (`true`) or non-coplanar (`false`) object points.
    pub fn supports(self, coplanar: bool) -> bool {
        match self {
            Method::Rpp | Method::Ippe => coplanar,
            _ => true,
        }
    }

    /// Run the solver (no validation): candidate poses, best first.
    pub fn solve(self, object_points: &[Vector3<f64>], bearings: &[Vector3<f64>]) -> Vec<Pose> {
        match self {
            Method::Auto => auto::auto_starts(object_points, bearings, &SolveOptions::default()),
            Method::Dlt => dlt::dlt(object_points, bearings),
            Method::Epnp => epnp::epnp(object_points, bearings),
            Method::Oi => oi::oi(object_points, bearings),
            Method::Rpp => rpp::rpp(object_points, bearings),
            Method::Posit => posit::posit(object_points, bearings),
            Method::Ansar => ansar::ansar(object_points, bearings),
            Method::Sqpnp => sqpnp::sqpnp(object_points, bearings),
            Method::WangZhao => {
                wang_zhao::wang_zhao(object_points, bearings, &Default::default()).0
            }
            Method::P3p => p3p::p3p_many(object_points, bearings),
            Method::Ippe => ippe::ippe(object_points, bearings),
        }
    }

    /// Run the solver with its options and the quantities it reports beside its poses (which path it took,
    /// iterations, ...); methods without such a report give an empty list.
    pub fn solve_reporting(
        self,
        object_points: &[Vector3<f64>],
        bearings: &[Vector3<f64>],
        options: &SolveOptions,
    ) -> (Vec<Pose>, Stats) {
        match self {
            Method::Auto => {
                let starts = auto::auto_starts(object_points, bearings, options);
                let count = starts.len();
                (starts, vec![("starts", Stat::Count(count))])
            }
            Method::Oi => oi::solve_reporting(object_points, bearings),
            Method::Rpp => rpp::solve_reporting(object_points, bearings),
            Method::Posit => posit::solve_reporting(object_points, bearings),
            Method::WangZhao => {
                let (poses, report) =
                    wang_zhao::wang_zhao(object_points, bearings, &options.wang_zhao);
                (poses, report.stats())
            }
            _ => (self.solve(object_points, bearings), Vec::new()),
        }
    }

    /// Whether the method needs bearings in front of the image plane (`z > 0`), i.e. works on normalized image
    /// coordinates; points with other bearings are left out of its linear system.
    fn needs_positive_z(self) -> bool {
        matches!(self, Method::Epnp | Method::Auto | Method::Posit)
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A quantity a method reports beside its poses (Python: `pose.stats`).
#[derive(Debug, Clone, PartialEq)]
pub enum Stat {
    /// A count (iterations, restarts, ...).
    Count(usize),
    /// A real value (an objective, a threshold, ...).
    Value(f64),
    /// A label (the path a method took, ...).
    Text(String),
}

/// Named quantities a method reports.
pub type Stats = Vec<(&'static str, Stat)>;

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
    pub wang_zhao: wang_zhao::WangZhaoOptions,
    /// Soft priors on the pose (centre, gravity, attitude): every candidate is refined with them and the lowest
    /// total cost wins, so they select among the local minima. Their rows are weighted against the observations
    /// with `noise_sigma` (or its default). Default none.
    pub prior: Option<PosePrior>,
}

impl Default for SolveOptions {
    fn default() -> Self {
        Self {
            refine: true,
            lm: LmOptions::default(),
            noise_sigma: None,
            ambiguity_significance: 0.05,
            ambiguity_angle_deg: 10.0,
            wang_zhao: wang_zhao::WangZhaoOptions::default(),
            prior: None,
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
    /// Whether another pose explains the data about as well (not detected by these methods yet: false).
    pub ambiguous: bool,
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
    let prepared = prepare(object_points, bearings, method, camera.map(|c| c.1))?;
    let (coplanar, sim, normalized) = (prepared.coplanar, prepared.sim, &prepared.normalized);
    // unit bearings where a solver or the refinement on bearings reads them (the fast path on pixels does not)
    let unit_bearings: OnceCell<Cow<'_, [Vector3<f64>]>> = OnceCell::new();
    let bearings = || &**unit_bearings.get_or_init(|| prepared.unit_bearings());
    let prior = options.prior.filter(|p| !p.is_empty());
    if let Some(p) = &prior {
        p.validate()?;
    }
    let sigma = options
        .noise_sigma
        .unwrap_or(if camera.is_some() { 1.0 } else { 1e-3 });
    let observations = match camera {
        Some((model, pixels)) => Observations::Pixels(pixels, model),
        None => Observations::Bearings(bearings()),
    };
    // every start is refined in the frame normalized above
    let prior_rows = prior.as_ref().map(|p| (p, sigma));
    let refine_start = |start: &Pose| match options.refine {
        true => refine_in_frame(
            start,
            &sim,
            normalized,
            observations,
            prior_rows,
            &options.lm,
        ),
        false => {
            let mut r = evaluate(start, object_points, bearings(), camera);
            r.cost += prior.map_or(0.0, |p| p.cost(start, sigma));
            r
        }
    };
    let report = |starts: &[Pose], candidates: Vec<Pose>, stats: Stats| {
        let results: Vec<LmResult> = starts.iter().map(refine_start).collect();
        let problem = Problem {
            method,
            options,
            object_points,
            observations,
            prior: prior.as_ref(),
            sigma,
        };
        rank_minima(results, candidates, stats, &problem)
    };
    // A prior changes the objective the fast path's test is about: with one, the full search runs.
    if method == Method::Auto && options.refine && !coplanar && prior.is_none() {
        let keep = if normalized.len() <= auto_fast::ALL_TRIPLES_UP_TO {
            auto_fast::REFINED_SMALL
        } else {
            auto_fast::REFINED_LARGE
        };
        // the fast starts scale the few bearings they read
        let starts = auto_fast::fast_starts(normalized, prepared.bearings, keep);
        let count = starts.len();
        let candidates: Vec<Pose> = starts.iter().map(|p| sim.pose_to_original(p)).collect();
        let stats = vec![
            ("starts", Stat::Count(count)),
            ("path", Stat::Text("fast".into())),
        ];
        let polished = pre_refine(&candidates, (&sim, normalized), observations);
        if let Ok(found) = report(&polished, candidates, stats) {
            if is_easy(&found[0], object_points, options, camera.is_some()) {
                return Ok(found);
            }
        }
    }
    let (raw, mut stats) = method.solve_reporting(normalized, bearings(), options);
    if method == Method::Auto {
        stats.push(("path", Stat::Text("full".into())));
    }
    let candidates: Vec<Pose> = raw.iter().map(|p| sim.pose_to_original(p)).collect();
    report(&candidates, candidates.clone(), stats)
}

/// What ranking the minima of one problem needs besides the minima.
struct Problem<'a> {
    method: Method,
    options: &'a SolveOptions,
    object_points: &'a [Vector3<f64>],
    observations: Observations<'a>,
    prior: Option<&'a PosePrior>,
    sigma: f64,
}

/// The fast path's starts refined first on a strided subset of the points, [`auto_fast::pre_refine_indices`]
/// (above [`auto_fast::PRE_REFINE_ABOVE`] points; unchanged below), so that the refinement on all points starts
/// next to its minimum and needs two passes over them. The subset is taken from the problem's normalized frame
/// (`sim`, `normalized`), which serves the refinement of the subset as well.
fn pre_refine(
    starts: &[Pose],
    (sim, normalized): (&Similarity, &[Vector3<f64>]),
    observations: Observations<'_>,
) -> Vec<Pose> {
    let n = normalized.len();
    if n <= auto_fast::PRE_REFINE_ABOVE {
        return starts.to_vec();
    }
    let subset = auto_fast::pre_refine_indices(n);
    let xs: Vec<Vector3<f64>> = subset.iter().map(|&i| normalized[i]).collect();
    let loose = auto_fast::pre_refine_options();
    let refined = |observations: Observations<'_>| -> Vec<Pose> {
        starts
            .iter()
            .map(|s| refine_in_frame(s, sim, &xs, observations, None, &loose).pose)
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
    }
}

/// Whether the fast answer of `auto` can stand: unambiguous, every point in front, and a cost the noise explains
/// at [`auto_fast::FIT_SIGNIFICANCE`].
fn is_easy(
    best: &Solution,
    object_points: &[Vector3<f64>],
    options: &SolveOptions,
    pixels: bool,
) -> bool {
    let sigma = options
        .noise_sigma
        .unwrap_or(if pixels { 1.0 } else { 1e-3 });
    !best.ambiguous
        && object_points.iter().all(|x| best.pose.transform(x).z > 0.0)
        && is_explained_by_noise(
            best.cost,
            object_points.len(),
            sigma,
            auto_fast::FIT_SIGNIFICANCE,
        )
}

/// The refined starts as the method's distinct minima: poses that put every point in front of the camera first,
/// then by cost; near-duplicates merged; each flagged `ambiguous` when another minimum in front passes the noise
/// test or the attitude of the best is not pinned down (see [`SolveOptions`]).
fn rank_minima(
    results: Vec<LmResult>,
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
    } = *problem;
    let mut results: Vec<LmResult> = results
        .into_iter()
        .filter(|r| is_finite_pose(&r.pose) && r.cost.is_finite())
        .collect();
    // Poses that put every point in front of the camera first, then by cost.
    let in_front = |r: &LmResult| {
        object_points
            .iter()
            .all(|x| r.pose.transform(x).dot(&Vector3::z()) > 0.0)
    };
    results.sort_by(|a, b| {
        in_front(b)
            .cmp(&in_front(a))
            .then(a.cost.total_cmp(&b.cost))
    });
    let mut distinct: Vec<LmResult> = Vec::with_capacity(results.len());
    for r in results {
        if !distinct.iter().any(|d| same_pose(&d.pose, &r.pose)) {
            distinct.push(r);
        }
    }
    if distinct.is_empty() {
        return Err(Error::NoSolution(format!(
            "{method} found no pose for these {} points; check the correspondences or try another method",
            object_points.len()
        )));
    }
    let prior_rows = prior.map_or(0, |p| p.dimension());
    let another_minimum = distinct.iter().skip(1).any(|r| {
        in_front(r)
            && is_explained_with_dof(
                r.cost,
                (2 * object_points.len() + prior_rows) as i64 - 6,
                sigma,
                options.ambiguity_significance,
            )
    });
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
    let precisions: Vec<Option<PosePrecision>> = distinct.iter().map(precision_of).collect();
    let flat = precisions[0].is_none_or(|p| {
        let c = p.with_sigma(sigma).covariance_rotation_translation();
        AMBIGUITY_STD_FACTOR * max_rotation_std(&c) > options.ambiguity_angle_deg.to_radians()
    });
    let ambiguous = another_minimum || flat;
    Ok(distinct
        .into_iter()
        .zip(precisions)
        .map(|(r, precision)| Solution {
            pose: r.pose,
            cost: r.cost,
            rms: r.rms,
            residuals: r.residuals,
            iterations: r.iterations,
            converged: r.converged,
            method,
            ambiguous,
            candidates: candidates.clone(),
            stats: with_precision_stats(stats.clone(), precision.as_ref()),
            precision,
        })
        .collect())
}

/// The stats of a pose with the source of its precision: `sigma_source` ("given" or "a-posteriori"), `sigma`,
/// `sigma_a_posteriori` and `redundancy`.
pub fn with_precision_stats(mut stats: Stats, precision: Option<&PosePrecision>) -> Stats {
    if let Some(p) = precision {
        stats.push(("sigma_source", Stat::Text(p.source.name().into())));
        stats.push(("sigma", Stat::Value(p.sigma)));
        stats.push(("sigma_a_posteriori", Stat::Value(p.sigma_a_posteriori)));
        stats.push(("redundancy", Stat::Count(p.redundancy)));
    }
    stats
}

/// How many standard deviations of the attitude must stay within `ambiguity_angle_deg`.
const AMBIGUITY_STD_FACTOR: f64 = 2.0;

/// The chi-square goodness-of-fit test of a local minimum: `2 cost / sigma^2 <= chi2_{1 - alpha}(2n - 6)`.
/// With no redundancy (n = 3) any exact second solution is explained by the noise.
pub fn is_explained_by_noise(cost: f64, n: usize, sigma: f64, significance: f64) -> bool {
    is_explained_with_dof(cost, 2 * n as i64 - 6, sigma, significance)
}

/// The goodness-of-fit test with `dof` degrees of freedom (residual components minus 6; prior rows included).
fn is_explained_with_dof(cost: f64, dof: i64, sigma: f64, significance: f64) -> bool {
    if dof <= 0 {
        return true;
    }
    let statistic = 2.0 * cost / (sigma * sigma);
    // F at the mean, F(dof; dof), falls from 0.683 at one degree of freedom towards 1/2, and F one standard
    // deviation above it, F(dof + sqrt(2 dof); dof), from 0.880 towards Phi(1) = 0.841: a statistic up to there
    // passes a test at a significance up to 0.3 (at the mean) or 0.1 without an evaluation of F
    let k = dof as f64;
    if (statistic <= k && significance <= MEAN_PASSES_UP_TO)
        || (statistic <= k + (2.0 * k).sqrt() && significance <= ONE_SIGMA_PASSES_UP_TO)
    {
        return true;
    }
    // F(x) <= 1 - alpha is x <= chi2_{1 - alpha}: one evaluation of the CDF instead of a quantile search
    crate::stats::chi_square_cdf(statistic, k) <= 1.0 - significance
}

/// The largest significance at which a chi-square statistic equal to its mean passes (`1 - F(1; 1) = 0.317`,
/// rounded down).
const MEAN_PASSES_UP_TO: f64 = 0.3;

/// The largest significance at which a chi-square statistic one standard deviation above its mean passes
/// (`1 - F(1 + sqrt 2; 1) = 0.120`, rounded down).
const ONE_SIGMA_PASSES_UP_TO: f64 = 0.1;

fn is_finite_pose(p: &Pose) -> bool {
    p.rotation
        .iter()
        .chain(p.translation.iter())
        .all(|v| v.is_finite())
}

/// Two poses that differ by less than 1e-7 rad and 1e-7 of the centre's distance count as one.
fn same_pose(a: &Pose, b: &Pose) -> bool {
    let scale = a.center().norm().max(b.center().norm()).max(1e-300);
    crate::pose::rotation_angle(&a.rotation, &b.rotation) < 1e-7
        && (a.center() - b.center()).norm() < 1e-7 * scale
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
    let n = residuals.len().max(1) as f64;
    let sq: f64 = residuals.iter().map(|r| r.norm_squared()).sum();
    LmResult {
        pose: *pose,
        cost: 0.5 * sq,
        rms: (sq / n).sqrt(),
        residuals: residuals.iter().map(|r| r.norm()).collect(),
        iterations: 0,
        converged: true,
        termination: crate::refine::Termination::GradientTolerance,
        information: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shortcut_of_the_fit_test_agrees_with_the_cdf() {
        // the bounds behind the shortcuts, over small and large degrees of freedom
        for dof in (1..=3000).chain([10_000, 100_000, 1_000_000]) {
            let k = dof as f64;
            assert!(
                crate::stats::chi_square_cdf(k, k) <= 1.0 - MEAN_PASSES_UP_TO,
                "{dof}"
            );
            let one_sigma = k + (2.0 * k).sqrt();
            assert!(
                crate::stats::chi_square_cdf(one_sigma, k) <= 1.0 - ONE_SIGMA_PASSES_UP_TO,
                "{dof}"
            );
        }
        // and the test with them against the CDF alone, on both sides of the bounds
        for dof in [1i64, 2, 3, 7, 30, 394, 20_000] {
            let k = dof as f64;
            for alpha in [1e-3, 0.05, 0.1, 0.3, 0.5] {
                for x in [
                    0.0,
                    0.5 * k,
                    k,
                    k + 0.5 * (2.0 * k).sqrt(),
                    k + (2.0 * k).sqrt(),
                    2.0 * k + 9.0,
                ] {
                    let exact = crate::stats::chi_square_cdf(x, k) <= 1.0 - alpha;
                    assert_eq!(
                        is_explained_with_dof(0.5 * x, dof, 1.0, alpha),
                        exact,
                        "{dof} {alpha} {x}"
                    );
                }
            }
        }
    }

    #[test]
    fn method_names_round_trip() {
        for &m in Method::ALL {
            assert_eq!(Method::from_name(m.name()).unwrap(), m);
            assert_eq!(Method::from_name(&m.name().to_uppercase()).unwrap(), m);
        }
        let err = Method::from_name("p4pf").unwrap_err();
        assert!(err.to_string().contains("dlt, epnp"), "{err}");
    }
}
