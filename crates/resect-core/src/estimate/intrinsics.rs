//! The validated entry point of PnP with unknown intrinsics, [`solve_pnp_intrinsics`]: the pose with the focal
//! length, or with the focal length and a one-parameter division distortion, from the pixels of known points.
//!
//! Starts come from the minimal solvers of the problem on a few subsets of the points (P4Pf and P5Pf for the
//! focal length, P5Pfr for the focal length and distortion) and from the guess camera's own PnP, at the guess and
//! at a few scalings of its focal length. Each start is refined with the intrinsics
//! ([`crate::refine::intrinsics`]), the minima ranked by cost and judged as every pose is: the chi-square fit test
//! with `2n - 7` (`2n - 8`) degrees of freedom, the ambiguity test against the other minima, the attitude's and
//! the focal length's first-order precision.

use super::central::{default_sigma, solve_pnp_all, Solution, SolveOptions};
use super::checks::{check_not_collinear, check_pixels};
use super::methods::Method;
use super::precision::PosePrecision;
use super::rank::SAME_MINIMUM;
use super::robust::{consensus_verdict, validate_options, RobustSolution};
use super::verdict::{
    attitude_pinned, fit_verdict, is_explained_with_dof, pixel_warnings, state_warnings,
    with_precision_stats, ResidualUnits,
};
use crate::camera::{Camera, CameraModel, Division, Model, Pinhole};
use crate::error::{not_finite, Error, Result};
use crate::geometry::frame::{Frame, MEAN_DISTANCE};
use crate::pnp::{p4pf, p5pfr};
use crate::pose::Pose;
use crate::refine::intrinsics::{
    refine_with_intrinsics, residual_norms, BaseIntrinsics, IntrinsicsMinimum, WithIntrinsics,
};
use crate::refine::reported_residuals;
use crate::report::{Stat, Stats};
use crate::robust::estimators::IntrinsicsPose;
use crate::robust::{ransac, RansacOptions};
use nalgebra::{Matrix6, Vector2, Vector3};

/// What is unknown beside the pose.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Unknown {
    /// The focal length (both focal lengths scaled alike: the aspect ratio and principal point are the guess's).
    Focal,
    /// The focal length and the division model's coefficient.
    FocalRadial,
}

impl Unknown {
    /// The names the entry points accept.
    pub const NAMES: [&'static str; 2] = ["focal", "focal+radial"];

    /// The unknown of a name.
    pub fn from_name(name: &str) -> Result<Unknown> {
        match name {
            "focal" => Ok(Self::Focal),
            "focal+radial" | "focal+division" => Ok(Self::FocalRadial),
            _ => Err(Error::UnknownName {
                what: "unknown intrinsics",
                name: name.to_string(),
                choices: Self::NAMES.to_vec(),
            }),
        }
    }

    /// The name of the unknown.
    pub fn name(self) -> &'static str {
        match self {
            Self::Focal => "focal",
            Self::FocalRadial => "focal+radial",
        }
    }

    /// The fewest points: enough for the fit to be judged (four give the focal length and the pose with one
    /// equation to spare, P4Pf's problem; five give the division coefficient too with two to spare).
    pub fn min_points(self) -> usize {
        match self {
            Self::Focal => 4,
            Self::FocalRadial => 5,
        }
    }
}

/// A pose with the intrinsics estimated with it.
#[derive(Debug, Clone, PartialEq)]
pub struct IntrinsicsSolution {
    /// The pose and its verdicts, as every entry point reports them; its precision is the pose's marginal one
    /// (the intrinsics' uncertainty included).
    pub solution: Solution,
    /// The guess camera with the estimated focal lengths (a [`Division`] camera for [`Unknown::FocalRadial`]).
    pub camera: Camera,
    /// The standard deviation of the focal length along x (px), `None` without a precision.
    pub focal_std: Option<f64>,
    /// The standard deviation of the division coefficient, for [`Unknown::FocalRadial`].
    pub division_std: Option<f64>,
}

/// Focal scalings of the guess whose PnP poses start the refinement beside the minimal solvers'.
const FOCAL_SCALINGS: [f64; 3] = [1.0, 0.6, 1.7];

/// A focal length more uncertain than this (relative, 2 sigma) gets a warning.
const FOCAL_WARN_RELATIVE: f64 = 0.1;

/// A focal length more uncertain than this (relative, 2 sigma) is not pinned down: other focal lengths with
/// other distances explain the pixels about as well, and the pose is `ambiguous` (the focal length's analogue of
/// the attitude's 10 deg).
const FOCAL_PINNED_RELATIVE: f64 = 0.25;

/// The most random subsets of the points a minimal solver is run on, beside the widest one.
const RANDOM_SUBSETS: usize = 6;

/// Validate the input, estimate the pose with the unknown intrinsics, and report every distinct minimum, best
/// first (never empty). `guess` is a pinhole or division camera: its principal point and aspect ratio are kept,
/// its focal length (and coefficient) start the refinement.
pub fn solve_pnp_intrinsics(
    object_points: &[Vector3<f64>],
    pixels: &[Vector2<f64>],
    guess: &Camera,
    unknown: Unknown,
    options: &SolveOptions,
) -> Result<Vec<IntrinsicsSolution>> {
    let n = object_points.len();
    check_pixels(pixels, n)?;
    if let Some(e) = not_finite("object_points", object_points) {
        return Err(e);
    }
    if n < unknown.min_points() {
        return Err(Error::TooFewPoints {
            method: unknown.name(),
            required: unknown.min_points(),
            actual: n,
        });
    }
    check_not_collinear(object_points)?;
    guess.validate()?;
    let (base, division) = base_of(guess, unknown)?;
    let frame = Frame::normalizing(object_points, MEAN_DISTANCE)
        .unwrap_or(Frame::central(Vector3::zeros(), 1.0));
    let xs = frame.apply_all(object_points);
    let problem = IntrinsicsProblem {
        object_points,
        xs: &xs,
        frame: &frame,
        pixels,
        base,
        guess,
        options,
    };
    let solutions = match unknown {
        Unknown::Focal => problem.solve::<7>(division, &focal_starts(&problem, division)),
        Unknown::FocalRadial => problem.solve::<8>(division, &focal_radial_starts(&problem)),
    };
    if solutions.is_empty() {
        return Err(Error::NoPoseFound {
            method: unknown.name(),
            count: n,
            what: "points",
        });
    }
    Ok(solutions)
}

/// The guess's pinhole part and division coefficient; an error naming `camera` for another model or a skew.
fn base_of(guess: &Camera, unknown: Unknown) -> Result<(BaseIntrinsics, f64)> {
    let (pinhole, k) = match guess.model() {
        Model::Pinhole(p) => (*p, 0.0),
        Model::Division(d) => (d.pinhole, d.k),
        _ => {
            return Err(Error::InvalidInput(format!(
            "camera: unknown={:?} needs a pinhole or division camera as the guess, got a {} camera",
            unknown.name(),
            guess.model().info().name
        )))
        }
    };
    if pinhole.skew != 0.0 {
        return Err(Error::InvalidInput(
            "camera: unknown intrinsics need a camera without skew".into(),
        ));
    }
    let base = BaseIntrinsics {
        fx: pinhole.fx,
        fy: pinhole.fy,
        cx: pinhole.cx,
        cy: pinhole.cy,
    };
    Ok((base, k))
}

/// One checked problem with unknown intrinsics.
struct IntrinsicsProblem<'a> {
    object_points: &'a [Vector3<f64>],
    /// The object points in `frame` (centred, scaled).
    xs: &'a [Vector3<f64>],
    frame: &'a Frame,
    pixels: &'a [Vector2<f64>],
    base: BaseIntrinsics,
    guess: &'a Camera,
    options: &'a SolveOptions,
}

/// A start: a pose (original frame), the focal length along x (px) and the division coefficient.
#[derive(Debug, Clone, Copy)]
struct Start {
    pose: Pose,
    focal: f64,
    division: f64,
}

/// The camera the guess becomes with focal length `focal` along x and coefficient `division`.
fn camera_with(
    base: &BaseIntrinsics,
    focal: f64,
    division: f64,
    guess: &Camera,
    radial: bool,
) -> Camera {
    let s = focal / base.fx;
    let pinhole = Pinhole::new(s * base.fx, s * base.fy, base.cx, base.cy);
    let model = match (radial, *guess.model()) {
        (true, _) | (false, Model::Division(_)) => Model::Division(Division {
            pinhole,
            k: division,
        }),
        _ => Model::Pinhole(pinhole),
    };
    Camera::new(model, guess.image_size()).expect("a camera with positive focal lengths")
}

/// The pixels relative to the principal point, with the aspect ratio undone (square pixels of focal `fx`).
fn centred_pixels(base: &BaseIntrinsics, pixels: &[Vector2<f64>]) -> Vec<Vector2<f64>> {
    let aspect = base.fx / base.fy;
    pixels
        .iter()
        .map(|p| Vector2::new(p.x - base.cx, (p.y - base.cy) * aspect))
        .collect()
}

/// The subsets of `size` points the minimal solvers run on: the spread-out one (the points farthest apart in
/// the image, greedily) and a few random ones from a fixed seed.
fn subsets(pixels: &[Vector2<f64>], size: usize) -> Vec<Vec<usize>> {
    let n = pixels.len();
    if n < size {
        return Vec::new();
    }
    let mut spread = vec![0usize];
    while spread.len() < size {
        let next = (0..n)
            .filter(|i| !spread.contains(i))
            .max_by(|&a, &b| {
                let d = |i: usize| {
                    spread
                        .iter()
                        .map(|&j| (pixels[i] - pixels[j]).norm())
                        .fold(f64::INFINITY, f64::min)
                };
                d(a).total_cmp(&d(b))
            })
            .expect("n >= size");
        spread.push(next);
    }
    let mut all = vec![spread];
    let mut rng = crate::rng::Rng::new(0x5eed_f0ca1);
    for _ in 0..RANDOM_SUBSETS.min(n.saturating_sub(size)) {
        let mut pick: Vec<usize> = Vec::with_capacity(size);
        while pick.len() < size {
            let i = rng.below(n);
            if !pick.contains(&i) {
                pick.push(i);
            }
        }
        all.push(pick);
    }
    all
}

/// The starts of the focal-length problem: P4Pf and P5Pf on a few subsets, and the guess's PnP at a few focal
/// scalings.
fn focal_starts(problem: &IntrinsicsProblem<'_>, division: f64) -> Vec<Start> {
    let centred = centred_pixels(&problem.base, problem.pixels);
    let mut starts = Vec::new();
    if division == 0.0 {
        for subset in subsets(&centred, 4) {
            let points: [Vector3<f64>; 4] =
                std::array::from_fn(|k| problem.object_points[subset[k]]);
            let px: [Vector2<f64>; 4] = std::array::from_fn(|k| centred[subset[k]]);
            starts.extend(p4pf::p4pf(&points, &px).into_iter().map(|s| Start {
                pose: s.pose,
                focal: s.focal,
                division,
            }));
        }
        for subset in subsets(&centred, 5) {
            let points: [Vector3<f64>; 5] =
                std::array::from_fn(|k| problem.object_points[subset[k]]);
            let px: [Vector2<f64>; 5] = std::array::from_fn(|k| centred[subset[k]]);
            starts.extend(p5pfr::p5pf(&points, &px).into_iter().map(|s| Start {
                pose: s.pose,
                focal: s.focal,
                division,
            }));
        }
    }
    starts.extend(scaled_guess_starts(problem, division));
    starts
}

/// The starts of the focal-length and distortion problem: P5Pfr on a few subsets, and the guess's PnP.
fn focal_radial_starts(problem: &IntrinsicsProblem<'_>) -> Vec<Start> {
    let centred = centred_pixels(&problem.base, problem.pixels);
    let mut starts = Vec::new();
    for subset in subsets(&centred, 5) {
        let points: [Vector3<f64>; 5] = std::array::from_fn(|k| problem.object_points[subset[k]]);
        let px: [Vector2<f64>; 5] = std::array::from_fn(|k| centred[subset[k]]);
        starts.extend(p5pfr::p5pfr(&points, &px).into_iter().map(|s| Start {
            pose: s.pose,
            focal: s.focal,
            division: s.division,
        }));
    }
    let guess_k = match *problem.guess.model() {
        Model::Division(d) => d.k,
        _ => 0.0,
    };
    starts.extend(scaled_guess_starts(problem, guess_k));
    starts
}

/// The poses of the guess camera's PnP (`auto`) at the scalings [`FOCAL_SCALINGS`] of its focal length.
fn scaled_guess_starts(problem: &IntrinsicsProblem<'_>, division: f64) -> Vec<Start> {
    let base = &problem.base;
    FOCAL_SCALINGS
        .iter()
        .filter_map(|&s| {
            let camera = camera_with(base, s * base.fx, division, problem.guess, division != 0.0);
            let bearings: Vec<Vector3<f64>> = problem
                .pixels
                .iter()
                .map(|p| camera.unproject(p).ok())
                .collect::<Option<_>>()?;
            let options = SolveOptions {
                ambiguity_angle_deg: 180.0,
                ..SolveOptions::default()
            };
            let observed = Some((&camera as &dyn CameraModel, problem.pixels));
            let found = solve_pnp_all(
                problem.object_points,
                &bearings,
                Method::Auto,
                &options,
                observed,
            )
            .ok()?;
            Some(found.into_iter().take(2).map(move |sol| Start {
                pose: sol.pose,
                focal: s * base.fx,
                division,
            }))
        })
        .flatten()
        .collect()
}

/// A refined minimum in the original frame.
struct Refined<const D: usize> {
    pose: Pose,
    focal: f64,
    division: f64,
    found: IntrinsicsMinimum<D>,
    residuals: Vec<f64>,
}

impl IntrinsicsProblem<'_> {
    /// Every start refined, the minima ranked, merged and judged.
    fn solve<const D: usize>(&self, division: f64, starts: &[Start]) -> Vec<IntrinsicsSolution> {
        let mut refined: Vec<Refined<D>> = starts
            .iter()
            .filter(|s| s.focal.is_finite() && s.focal > 0.0 && s.pose.is_finite())
            .filter_map(|s| self.refined::<D>(s, division))
            .filter(|r| r.found.cost.is_finite() && r.focal > 0.0)
            .collect();
        refined.sort_by(|a, b| a.found.cost.total_cmp(&b.found.cost));
        let mut distinct: Vec<Refined<D>> = Vec::new();
        for r in refined {
            let same = distinct.iter().any(|d| {
                let (a, b) = (
                    self.frame.pose_to_normalized(&d.pose),
                    self.frame.pose_to_normalized(&r.pose),
                );
                a.same_as(&b, SAME_MINIMUM) && ((d.focal - r.focal) / d.focal).abs() < SAME_MINIMUM
            });
            if !same {
                distinct.push(r);
            }
        }
        self.judged(distinct)
    }

    /// A start refined with the intrinsics in the normalized frame; `None` when the cost there is not finite.
    fn refined<const D: usize>(&self, start: &Start, fixed_division: f64) -> Option<Refined<D>> {
        let state = WithIntrinsics::<D> {
            pose: self.frame.pose_to_normalized(&start.pose),
            log_scale: (start.focal / self.base.fx).ln(),
            division: if D > 7 {
                start.division
            } else {
                fixed_division
            },
        };
        let found =
            refine_with_intrinsics(state, &self.base, self.xs, self.pixels, &self.options.lm)?;
        let residuals = residual_norms(&found.state, &self.base, self.xs, self.pixels);
        Some(Refined {
            pose: self.frame.pose_to_original(&found.state.pose),
            focal: found.state.log_scale.exp() * self.base.fx,
            division: found.state.division,
            found,
            residuals,
        })
    }

    /// The minima as solutions, best first, with their verdicts.
    fn judged<const D: usize>(&self, distinct: Vec<Refined<D>>) -> Vec<IntrinsicsSolution> {
        let n = self.object_points.len();
        let options = self.options;
        let sigma = options.noise_sigma.unwrap_or(default_sigma(true));
        let extra = D as i64 - 6;
        let dof = 2 * n as i64 - D as i64;
        let another = distinct.iter().skip(1).any(|r| {
            r.found.termination.is_converged()
                && is_explained_with_dof(r.found.cost, dof, sigma, options.ambiguity_significance)
        });
        let radial = D > 7;
        let input_warnings = pixel_warnings(self.pixels, self.guess.image_size());
        let mut first_flat = None;
        distinct
            .into_iter()
            .enumerate()
            .map(|(rank, r)| {
                let precision = self.precision::<D>(&r);
                let (pose_precision, focal_std, division_std) = match &precision {
                    Some((p, f, k)) => (Some(*p), Some(*f), radial.then_some(*k)),
                    None => (None, None, None),
                };
                let within = |share: f64| focal_std.is_some_and(|s| 2.0 * s <= share * r.focal);
                let focal_pinned = within(FOCAL_PINNED_RELATIVE);
                let flat = !attitude_pinned(pose_precision.as_ref(), sigma, options.ambiguity_angle_deg)
                    || !focal_pinned;
                if rank == 0 {
                    first_flat = Some(flat);
                }
                let ambiguous = another || first_flat.unwrap_or(flat);
                let (residuals, rms, termination) = reported_residuals(r.residuals, r.found.termination);
                let (fit_ok, mut warnings) = fit_verdict(&residuals, sigma, -extra, ResidualUnits::Pixels);
                let converged = termination.is_converged();
                warnings.extend(state_warnings((!converged).then(|| termination.describe()), ambiguous));
                if !within(FOCAL_WARN_RELATIVE) {
                    warnings.push(match focal_std {
                        Some(s) => format!(
                            "the focal length is poorly determined: {:.0} px +- {:.0} px (1 sigma); a wider \
                             spread of points in depth and over the image pins it down",
                            r.focal, s
                        ),
                        None => "the focal length is not determined (a singular normal matrix)".into(),
                    });
                }
                warnings.extend(input_warnings.iter().cloned());
                let mut stats: Stats = vec![
                    ("unknown", Stat::Text(if radial { "focal+radial" } else { "focal" }.into())),
                    ("focal", Stat::Value(r.focal)),
                ];
                if let Some(s) = focal_std {
                    stats.push(("focal_std", Stat::Value(s)));
                }
                if radial {
                    stats.push(("division", Stat::Value(r.division)));
                }
                let solution = Solution {
                    pose: r.pose,
                    cost: r.found.cost,
                    rms,
                    residuals,
                    iterations: r.found.iterations,
                    converged,
                    method: Method::Auto,
                    ambiguous,
                    fit_ok,
                    warnings,
                    candidates: Vec::new(),
                    stats: with_precision_stats(stats, pose_precision.as_ref()),
                    precision: pose_precision,
                };
                IntrinsicsSolution {
                    solution,
                    camera: camera_with(&self.base, r.focal, r.division, self.guess, radial),
                    focal_std,
                    division_std,
                }
            })
            .collect()
    }

    /// The pose's marginal precision (original frame), the focal length's and the coefficient's standard
    /// deviations, from the normal matrix of the refinement.
    fn precision<const D: usize>(&self, r: &Refined<D>) -> Option<(PosePrecision, f64, f64)> {
        let normal = r.found.normal?;
        let inverse = crate::geometry::spd::invert_equilibrated(&normal)?;
        let pose_block: Matrix6<f64> = inverse.fixed_view::<6, 6>(0, 0).into_owned();
        // the pose's information with the intrinsics eliminated, back to the original frame
        let info_normalized = crate::geometry::spd::invert_equilibrated(&pose_block)?;
        let normalized_pose = self.frame.pose_to_normalized(&r.pose);
        let info = crate::refine::frame_change::normal_to_original(
            &info_normalized,
            &normalized_pose.rotation,
            &self.frame.world_centre,
            self.frame.scale,
        );
        let n = self.object_points.len();
        let precision = PosePrecision::new(
            &info,
            r.found.cost,
            2 * n - (D - 6),
            self.options.noise_sigma,
        )?;
        let s = precision.sigma;
        let focal_std = s * inverse[(6, 6)].sqrt() * r.focal;
        let division_std = if D > 7 {
            s * inverse[(7, 7)].sqrt()
        } else {
            0.0
        };
        Some((precision, focal_std, division_std))
    }
}

/// A robust pose with the focal length: the RANSAC outcome, and the estimate on its inliers.
#[derive(Debug, Clone, PartialEq)]
pub struct RobustIntrinsics {
    /// The pose, the inliers, what the loop did, its verdicts (the inliers' pose refined with the focal length).
    pub robust: RobustSolution,
    /// The estimate on the inliers ([`solve_pnp_intrinsics`]): the camera, the focal length's precision.
    pub estimate: IntrinsicsSolution,
}

/// The fewest points of [`ransac_pnp_intrinsics`]: a sample of five and one more.
pub const RANSAC_MIN_POINTS: usize = 6;

/// Robust PnP with unknown intrinsics: LO-RANSAC over P5Pf samples (`Unknown::Focal`) or P5Pfr samples
/// (`Unknown::FocalRadial`, the division coefficient too), on pixels relative to the guess's principal point;
/// then [`solve_pnp_intrinsics`] on the inliers, started at the consensus's intrinsics. `options.threshold` is in
/// pixels. Needs [`RANSAC_MIN_POINTS`].
pub fn ransac_pnp_intrinsics(
    object_points: &[Vector3<f64>],
    pixels: &[Vector2<f64>],
    guess: &Camera,
    unknown: Unknown,
    options: &RansacOptions,
) -> Result<RobustIntrinsics> {
    let n = object_points.len();
    check_pixels(pixels, n)?;
    if let Some(e) = not_finite("object_points", object_points) {
        return Err(e);
    }
    let method = match unknown {
        Unknown::Focal => "ransac_pnp with unknown focal",
        Unknown::FocalRadial => "ransac_pnp with unknown focal and radial distortion",
    };
    // a five-point sample and one more to tell inliers from outliers
    if n < RANSAC_MIN_POINTS {
        return Err(Error::TooFewPoints {
            method,
            required: RANSAC_MIN_POINTS,
            actual: n,
        });
    }
    check_not_collinear(object_points)?;
    guess.validate()?;
    validate_options(options, n)?;
    let (base, division) = base_of(guess, unknown)?;
    let centred = centred_pixels(&base, pixels);
    let found = match unknown {
        Unknown::Focal if division != 0.0 => {
            return Err(Error::InvalidInput(
                "camera: ransac_pnp with unknown focal needs a pinhole guess (a division guess keeps its \
                 distortion: use unknown=\"focal+radial\")"
                    .into(),
            ))
        }
        Unknown::Focal => ransac::ransac(&IntrinsicsPose::<7>::new(object_points, &centred), options),
        Unknown::FocalRadial => {
            ransac::ransac(&IntrinsicsPose::<8>::new(object_points, &centred), options)
        }
    }
    .ok_or_else(|| {
        Error::NoSolution(format!(
            "{method} found no pose: every sample was degenerate or had no solution"
        ))
    })?;
    let rows: Vec<usize> = (0..n).filter(|&i| found.inliers[i]).collect();
    let pts: Vec<Vector3<f64>> = rows.iter().map(|&i| object_points[i]).collect();
    let px: Vec<Vector2<f64>> = rows.iter().map(|&i| pixels[i]).collect();
    // the consensus's division coefficient is on coordinates normalized by its own focal length, as the camera's
    let radial = unknown == Unknown::FocalRadial;
    let start = camera_with(
        &base,
        found.model.focal,
        found.model.division,
        guess,
        radial,
    );
    let mut estimate =
        solve_pnp_intrinsics(&pts, &px, &start, unknown, &SolveOptions::default())?.swap_remove(0);
    let (consensus_ok, mut warnings) = consensus_verdict(&found.inliers);
    warnings.extend(estimate.solution.warnings.iter().cloned());
    estimate.solution.warnings = warnings.clone();
    let robust = RobustSolution {
        pose: estimate.solution.pose,
        inliers: found.inliers,
        stats: found.stats,
        rms: estimate.solution.rms,
        converged: found.converged && estimate.solution.converged,
        fit_ok: consensus_ok && estimate.solution.fit_ok,
        warnings,
        precision: estimate.solution.precision,
    };
    Ok(RobustIntrinsics { robust, estimate })
}
