//! Levenberg-Marquardt refinement of a pose with analytic Jacobians, in parts: the minimization ([`lm`]), the
//! residuals ([`residuals`]), the written-out pinhole loops behind one kernel dispatch ([`pinhole`]), the angular
//! residuals of rays ([`rays`]), the plane residuals of lines and the joint objective of points and lines ([`lines`]), soft priors ([`prior`]), robust losses and per-point weights ([`loss`]) and the
//! change of frame of normal matrices ([`frame_change`]).
//!
//! The world points are centred and scaled internally ([`Frame`]; a central camera images `s p` like `p` for
//! `s > 0`), so the step tolerance is independent of the scene's units.

pub mod frame_change;
pub mod intrinsics;
pub mod lines;
pub mod lm;
pub mod loss;
pub mod pinhole;
pub mod prior;
pub mod rays;
pub mod residuals;
pub mod similarity;

pub use lm::{LmOptions, Termination};
pub use loss::{Loss, Weighting};
pub use residuals::{
    bearing_residual, pinhole_error, reprojection_error, reprojection_residual,
    BEHIND_CAMERA_RESIDUAL_PX, BEHIND_CAMERA_RESIDUAL_TANGENT,
};

use crate::camera::CameraModel;
use crate::geometry::frame::{Frame, MEAN_DISTANCE};
use crate::pose::Pose;
use frame_change::normal_to_original;
pub(crate) use lm::Linearization;
use lm::{
    minimize, minimize_pose, minimize_pose_until, newton_polish, restricted_to_axis, AboutAxis,
    Minimum, NormalSums,
};
use nalgebra::{Matrix2x6, Matrix6, Vector2, Vector3};
use pinhole::{linearize_pinhole, pinhole_residual_norms};
use prior::PosePrior;

/// The outcome of a refinement.
#[derive(Debug, Clone, PartialEq)]
pub struct LmResult {
    /// The refined pose (the starting pose if nothing could be done).
    pub pose: Pose,
    /// `0.5 sum r^2` over all residual components.
    pub cost: f64,
    /// Root mean square of the per-point residual norms (pixels, or tangent units for bearings).
    pub rms: f64,
    /// The residual norm of every point.
    pub residuals: Vec<f64>,
    /// Linearized steps solved (accepted or rejected).
    pub iterations: usize,
    /// Whether a convergence criterion was met (see [`Termination::is_converged`]).
    pub converged: bool,
    /// Why the refinement stopped.
    pub termination: Termination,
    /// `J^T J` of the residuals at the pose in the `(w, t)` parametrization, when the refinement gives it (every
    /// point imaged, no prior): the information matrix of the pose for unit noise. It is the refinement's last
    /// linearization, which may lie one negligible correction before the pose (see `minimize_pose`): about 1e-7
    /// relative.
    pub information: Option<Matrix6<f64>>,
}

impl LmResult {
    /// The result of a refinement that could not start (mismatched lengths, no points, a non-finite cost): the
    /// start unchanged, infinite cost and residuals.
    pub fn invalid(pose: &Pose, n: usize) -> LmResult {
        LmResult {
            pose: *pose,
            cost: f64::INFINITY,
            rms: f64::INFINITY,
            residuals: vec![f64::INFINITY; n],
            iterations: 0,
            converged: false,
            termination: Termination::InvalidInput,
            information: None,
        }
    }
}

/// What a pose is measured against: pixels through a camera, or unit bearings.
#[derive(Clone, Copy)]
pub enum Observations<'a> {
    /// Pixels and the camera that measured them.
    Pixels(&'a [Vector2<f64>], &'a dyn CameraModel),
    /// Bearings in the camera frame.
    Bearings(&'a [Vector3<f64>]),
    /// Pixels or bearings whose points count by a robust loss or per-point weights.
    Weighted(&'a Observations<'a>, Weighting<'a>),
}

impl<'a> Observations<'a> {
    /// The observations without their weighting, and the weighting (plain for unweighted observations).
    pub fn split(self) -> (Observations<'a>, Weighting<'a>) {
        match self {
            Self::Weighted(inner, weighting) => {
                let (inner, _) = inner.split();
                (inner, weighting)
            }
            plain => (plain, Weighting::plain()),
        }
    }

    /// The residual of point `i` (scene point `x`) at `pose` and its Jacobian, unweighted.
    pub fn residual(
        self,
        pose: &Pose,
        x: &Vector3<f64>,
        i: usize,
    ) -> (Vector2<f64>, Option<Matrix2x6<f64>>) {
        match self {
            Self::Pixels(pixels, camera) => reprojection_residual(pose, x, &pixels[i], camera),
            Self::Bearings(bearings) => bearing_residual(pose, x, &bearings[i]),
            Self::Weighted(inner, _) => inner.residual(pose, x, i),
        }
    }

    /// Whether the residuals are pixels (else tangent-plane units of bearings).
    pub fn in_pixels(self) -> bool {
        match self {
            Self::Pixels(..) => true,
            Self::Bearings(_) => false,
            Self::Weighted(inner, _) => inner.in_pixels(),
        }
    }

    /// The number of observations.
    pub(crate) fn len(self) -> usize {
        match self {
            Self::Pixels(pixels, _) => pixels.len(),
            Self::Bearings(bearings) => bearings.len(),
            Self::Weighted(inner, _) => inner.len(),
        }
    }
}

/// Refine a pose on the pixel reprojection error through `camera` (`pixels[i]` observes `object_points[i]`).
pub fn refine_reprojection(
    pose: &Pose,
    object_points: &[Vector3<f64>],
    pixels: &[Vector2<f64>],
    camera: &dyn CameraModel,
    options: &LmOptions,
) -> LmResult {
    let observations = Observations::Pixels(pixels, camera);
    refine_observations(pose, object_points, observations, None, options)
}

/// [`refine_reprojection`] with a robust loss and per-point weights (`weighting.weights`, when given, one per
/// point; the caller checks them: [`crate::estimate::checks::check_weighting`]).
pub fn refine_reprojection_weighted(
    pose: &Pose,
    object_points: &[Vector3<f64>],
    pixels: &[Vector2<f64>],
    camera: &dyn CameraModel,
    options: &LmOptions,
    weighting: Weighting<'_>,
) -> LmResult {
    let plain = Observations::Pixels(pixels, camera);
    let observations = match weighting.is_plain() {
        true => plain,
        false => Observations::Weighted(&plain, weighting),
    };
    refine_observations(pose, object_points, observations, None, options)
}

/// Refine a pose on the tangent-plane error of unit bearings (`bearings[i]` observes `object_points[i]`).
pub fn refine_bearings(
    pose: &Pose,
    object_points: &[Vector3<f64>],
    bearings: &[Vector3<f64>],
    options: &LmOptions,
) -> LmResult {
    let observations = Observations::Bearings(bearings);
    refine_observations(pose, object_points, observations, None, options)
}

/// A refinement on pixels or bearings with the rows of a soft prior weighted by the image sigma `prior.1` (a
/// gravity of sigma 0 is a hard constraint).
pub fn refine_with_prior(
    pose: &Pose,
    object_points: &[Vector3<f64>],
    observations: Observations<'_>,
    prior: Option<(&PosePrior, f64)>,
    options: &LmOptions,
) -> LmResult {
    refine_observations(pose, object_points, observations, prior, options)
}

/// Every refinement: the scene centred and scaled (a central camera images `s p` like `p`), then
/// [`refine_in_frame`].
fn refine_observations(
    pose: &Pose,
    object_points: &[Vector3<f64>],
    observations: Observations<'_>,
    prior: Option<(&PosePrior, f64)>,
    options: &LmOptions,
) -> LmResult {
    if object_points.is_empty() {
        return LmResult::invalid(pose, 0);
    }
    let sim = Frame::normalizing(object_points, MEAN_DISTANCE)
        .unwrap_or(Frame::central(Vector3::zeros(), 1.0));
    let xs = sim.apply_all(object_points);
    refine_in_frame(pose, &sim, &xs, observations, prior, options)
}

/// The refinement of `pose` (original frame) on the scene `xs = sim(object points)`, normalized by
/// `Frame::normalizing(.., MEAN_DISTANCE)` (a caller that has it already saves the passes): the loop
/// of the observations' kind (pixels through a pinhole camera written out, pixels through any other camera,
/// bearings), with the prior's rows when there is one.
pub(crate) fn refine_in_frame(
    pose: &Pose,
    sim: &Frame,
    xs: &[Vector3<f64>],
    observations: Observations<'_>,
    prior: Option<(&PosePrior, f64)>,
    options: &LmOptions,
) -> LmResult {
    minimize_in_frame(pose, (sim, xs), observations, prior, Minimizer::Lm(options))
}

/// [`refine_in_frame`] without a prior that gives up as soon as `abandon(pose, cost, iterations)` holds after an
/// accepted step (`pose` of the normalized scene): `None` then.
pub(crate) fn refine_in_frame_until(
    pose: &Pose,
    (sim, xs): (&Frame, &[Vector3<f64>]),
    observations: Observations<'_>,
    options: &LmOptions,
    abandon: &dyn Fn(&Pose, f64, usize) -> bool,
) -> Option<LmResult> {
    let abandoned = std::cell::Cell::new(false);
    let watched = |p: &Pose, cost: f64, iterations: usize| {
        let stop = abandon(p, cost, iterations);
        abandoned.set(stop);
        stop
    };
    let found = minimize_in_frame(
        pose,
        (sim, xs),
        observations,
        None,
        Minimizer::LmUntil(options, &watched),
    );
    (!abandoned.get()).then_some(found)
}

/// A converged `pose` (original frame) taken on to the minimum to rounding by [`newton_polish`], on the scene of
/// [`refine_in_frame`]: refinements stopped by their tolerances at different places near one minimum (about
/// 1e-6 of a standard deviation from it) give one pose.
pub(crate) fn polish_in_frame(
    pose: &Pose,
    sim: &Frame,
    xs: &[Vector3<f64>],
    observations: Observations<'_>,
    prior: Option<(&PosePrior, f64)>,
) -> LmResult {
    minimize_in_frame(pose, (sim, xs), observations, prior, Minimizer::Polish)
}

/// How [`run`] minimizes: Levenberg-Marquardt with its options, or the Newton steps of [`newton_polish`].
#[derive(Clone, Copy)]
pub(crate) enum Minimizer<'o> {
    Lm(&'o LmOptions),
    /// Levenberg-Marquardt that gives up when the check says so ([`refine_in_frame_until`]).
    LmUntil(&'o LmOptions, &'o dyn Fn(&Pose, f64, usize) -> bool),
    Polish,
}

/// The most Newton steps of a polish: from a converged refinement one or two reach rounding, a few more in
/// ill-conditioned problems (the steps stop once one is at the level of rounding).
const POLISH_STEPS: usize = 6;

/// [`refine_in_frame`] and [`polish_in_frame`]: the loop of the observations' kind.
fn minimize_in_frame(
    pose: &Pose,
    (sim, xs): (&Frame, &[Vector3<f64>]),
    observations: Observations<'_>,
    prior: Option<(&PosePrior, f64)>,
    options: Minimizer<'_>,
) -> LmResult {
    let n = xs.len();
    if n == 0 {
        return LmResult::invalid(pose, 0);
    }
    let frame = (sim, xs);
    let (plain, weighting) = observations.split();
    let weighted_fits = weighting.weights.is_none_or(|w| w.len() == n);
    if !weighting.is_plain() && plain.len() == n && weighted_fits {
        return run(
            pose,
            frame,
            options,
            prior,
            |pose, xs| {
                linearize_weighted(
                    pose,
                    xs,
                    &|p, xs, i| plain.residual(p, &xs[i], i),
                    &weighting,
                )
            },
            |pose, xs| norms(xs.len(), |i| plain.residual(pose, &xs[i], i).0),
            &weighting,
        );
    }
    match plain {
        Observations::Pixels(pixels, camera) if pixels.len() == n => match camera.as_pinhole() {
            Some(pin) if pin.skew == 0.0 => run(
                pose,
                frame,
                options,
                prior,
                |pose, xs| linearize_pinhole(pose, xs, pixels, &pin),
                |pose, xs| pinhole_residual_norms(pose, xs, pixels, &pin),
                &Weighting::plain(),
            ),
            _ => run(
                pose,
                frame,
                options,
                prior,
                |pose, xs| {
                    linearize(pose, xs, &|p, xs, i| {
                        reprojection_residual(p, &xs[i], &pixels[i], camera)
                    })
                },
                |pose, xs| {
                    norms(xs.len(), |i| {
                        reprojection_error(pose, &xs[i], &pixels[i], camera)
                    })
                },
                &Weighting::plain(),
            ),
        },
        Observations::Bearings(bearings) if bearings.len() == n => run(
            pose,
            frame,
            options,
            prior,
            |pose, xs| {
                linearize(pose, xs, &|p, xs, i| {
                    bearing_residual(p, &xs[i], &bearings[i])
                })
            },
            |pose, xs| norms(xs.len(), |i| bearing_residual(pose, &xs[i], &bearings[i]).0),
            &Weighting::plain(),
        ),
        _ => LmResult::invalid(pose, n),
    }
}

/// The cost, `J^T J` and `J^T r` of a pose against `observations` of the scene `xs` (the loop the refinement runs
/// for the observations' kind); `None` when the lengths differ.
pub(crate) fn linearize_observations(
    pose: &Pose,
    xs: &[Vector3<f64>],
    observations: Observations<'_>,
) -> Option<Linearization> {
    let n = xs.len();
    let (plain, weighting) = observations.split();
    if !weighting.is_plain() {
        let fits = plain.len() == n && weighting.weights.is_none_or(|w| w.len() == n);
        return fits.then(|| {
            linearize_weighted(
                pose,
                xs,
                &|p, xs, i| plain.residual(p, &xs[i], i),
                &weighting,
            )
        });
    }
    match plain {
        Observations::Pixels(pixels, camera) if pixels.len() == n => match camera.as_pinhole() {
            Some(pin) if pin.skew == 0.0 => Some(linearize_pinhole(pose, xs, pixels, &pin)),
            _ => Some(linearize(pose, xs, &|p, xs, i| {
                reprojection_residual(p, &xs[i], &pixels[i], camera)
            })),
        },
        Observations::Bearings(bearings) if bearings.len() == n => {
            Some(linearize(pose, xs, &|p, xs, i| {
                bearing_residual(p, &xs[i], &bearings[i])
            }))
        }
        _ => None,
    }
}

/// The [`Linearization`] of per-point residuals at a pose (of the normalized scene).
pub(crate) fn linearize<F>(pose: &Pose, xs: &[Vector3<f64>], residual: &F) -> Linearization
where
    F: Fn(&Pose, &[Vector3<f64>], usize) -> (Vector2<f64>, Option<Matrix2x6<f64>>),
{
    let (mut cost, mut sums, mut complete) = (0.0, NormalSums::new(), true);
    for i in 0..xs.len() {
        let (r, j) = residual(pose, xs, i);
        cost += 0.5 * r.norm_squared();
        match j {
            Some(j) => sums.add(&j, &r),
            None => complete = false,
        }
    }
    let (normal, gradient) = sums.matrices();
    Linearization {
        cost,
        normal,
        gradient,
        complete,
    }
}

/// [`linearize`] with each point's terms weighted by its loss and weight ([`Weighting::point`]).
pub(crate) fn linearize_weighted<F>(
    pose: &Pose,
    xs: &[Vector3<f64>],
    residual: &F,
    weighting: &Weighting<'_>,
) -> Linearization
where
    F: Fn(&Pose, &[Vector3<f64>], usize) -> (Vector2<f64>, Option<Matrix2x6<f64>>),
{
    let (mut cost, mut sums, mut complete) = (0.0, NormalSums::new(), true);
    for i in 0..xs.len() {
        let (r, j) = residual(pose, xs, i);
        let (point_cost, factor) = weighting.point(i, r.norm_squared());
        cost += point_cost;
        match j {
            Some(j) => {
                let root = factor.sqrt();
                sums.add(&(j * root), &(r * root));
            }
            None => complete = false,
        }
    }
    let (normal, gradient) = sums.matrices();
    Linearization {
        cost,
        normal,
        gradient,
        complete,
    }
}

/// Whether a residual norm is the constant of a point the camera cannot image ([`BEHIND_CAMERA_RESIDUAL_PX`],
/// [`BEHIND_CAMERA_RESIDUAL_TANGENT`]): a penalty the refinement steers by, never a residual to report.
pub fn is_not_imaged(norm: f64) -> bool {
    norm == BEHIND_CAMERA_RESIDUAL_PX || norm == BEHIND_CAMERA_RESIDUAL_TANGENT
}

/// The residual norms as reported: NaN for a point the camera cannot image, the RMS over the imaged points (NaN
/// when none is), and [`Termination::NothingImaged`] when no point is imaged (nothing was minimized).
pub fn reported_residuals(
    mut norms: Vec<f64>,
    termination: Termination,
) -> (Vec<f64>, f64, Termination) {
    let (mut sq, mut imaged) = (0.0, 0usize);
    for r in &mut norms {
        if is_not_imaged(*r) {
            *r = f64::NAN;
        } else {
            sq += *r * *r;
            imaged += 1;
        }
    }
    match imaged {
        0 if !norms.is_empty() => (norms, f64::NAN, Termination::NothingImaged),
        _ => (norms, (sq / imaged.max(1) as f64).sqrt(), termination),
    }
}

/// The norms of `n` residuals.
fn norms(n: usize, residual: impl Fn(usize) -> Vector2<f64>) -> Vec<f64> {
    (0..n).map(|i| residual(i).norm()).collect()
}

/// [`run`]'s minimization when gravity is known exactly: the attitude turns only about the gravity direction of
/// the camera frame (`axis`), from a start that agrees with it. The minimum is reported with the 6-dof
/// linearization at the pose where the last step was computed.
fn minimize_about_axis<L, C>(
    start: Pose,
    axis: Vector3<f64>,
    options: Minimizer<'_>,
    linearized_at: &L,
    cost_at: &C,
) -> Option<Minimum>
where
    L: Fn(&Pose) -> Linearization,
    C: Fn(&Pose) -> f64,
{
    let state = AboutAxis { pose: start, axis };
    let restricted = |s: &AboutAxis| restricted_to_axis(&linearized_at(&s.pose), &axis);
    let found = match options {
        Minimizer::Lm(options) | Minimizer::LmUntil(options, _) => {
            minimize(state, options, true, true, restricted, |s: &AboutAxis| {
                cost_at(&s.pose)
            })
        }
        Minimizer::Polish => newton_polish(state, POLISH_STEPS, restricted),
    }?;
    let corrected = found.corrected.map(|s| s.pose);
    Some(Minimum {
        pose: found.pose.pose,
        iterations: found.iterations,
        termination: found.termination,
        at: linearized_at(&corrected.unwrap_or(found.pose.pose)),
        corrected,
    })
}

/// The refinement of one pose on the normalized scene: `linearize_all` gives the cost, `J^T J` and `J^T r` over
/// all points at a pose, `residual_norms` the norm of every point's residual, `weighting` what each costs.
pub(crate) fn run<L, E>(
    start: &Pose,
    (sim, xs): (&Frame, &[Vector3<f64>]),
    options: Minimizer<'_>,
    prior: Option<(&PosePrior, f64)>,
    linearize_all: L,
    residual_norms: E,
    weighting: &Weighting<'_>,
) -> LmResult
where
    L: Fn(&Pose, &[Vector3<f64>]) -> Linearization,
    E: Fn(&Pose, &[Vector3<f64>]) -> Vec<f64>,
{
    let n = xs.len();
    // The prior's rows are added to the observations' (the prior's centre moves with the normalization).
    let prior = prior.map(|(p, weight)| (p.normalized(sim), weight));
    let linearized_at = |p: &Pose| {
        let mut at = linearize_all(p, xs);
        if let Some((prior, weight)) = &prior {
            prior.accumulate(p, *weight, &mut at.cost, &mut at.normal, &mut at.gradient);
        }
        at
    };
    let normalized_start = sim.pose_to_normalized(start);
    let cost_at = |p: &Pose| linearize_all(p, xs).cost + prior.map_or(0.0, |(q, w)| q.cost(p, w));
    let found = match prior.and_then(|(p, _)| p.hard_gravity()) {
        Some((in_camera, _)) => {
            let prior = prior
                .map(|(p, _)| p)
                .expect("a hard gravity comes from a prior");
            minimize_about_axis(
                prior.onto_hard_gravity(&normalized_start),
                in_camera,
                options,
                &linearized_at,
                &cost_at,
            )
        }
        None => match options {
            Minimizer::Lm(options) => minimize_pose(
                normalized_start,
                options,
                true,
                true,
                linearized_at,
                // the damped iteration takes the cost from the linearization of each trial
                cost_at,
            ),
            Minimizer::LmUntil(options, abandon) => {
                minimize_pose_until(normalized_start, options, linearized_at, abandon)
            }
            Minimizer::Polish => newton_polish(normalized_start, POLISH_STEPS, linearized_at),
        },
    };
    let Some(found) = found else {
        return LmResult::invalid(start, n);
    };
    let Minimum {
        mut pose,
        iterations,
        termination,
        at,
        corrected,
    } = found;
    // the residual norms, their sum of squares and the cost (with the prior's share) at a pose
    let residuals_at = |pose: &Pose| -> (Vec<f64>, f64) {
        let r = residual_norms(pose, xs);
        let observed: f64 = match weighting.is_plain() {
            true => 0.5 * r.iter().map(|r| r * r).sum::<f64>(),
            false => (0..r.len())
                .map(|i| weighting.point(i, r[i] * r[i]).0)
                .sum(),
        };
        let cost = observed + prior.map_or(0.0, |(q, w)| q.cost(pose, w));
        (r, cost)
    };
    let (mut residuals, mut cost) = residuals_at(&pose);
    let mut linearized = pose;
    match corrected {
        // the last correction did not lower the cost beyond rounding: the pose before it stands
        Some(before)
            if cost.is_nan()
                || cost > at.cost * (1.0 + 1e-12)
                || !pose
                    .rotation
                    .iter()
                    .chain(&pose.translation)
                    .all(|v| v.is_finite()) =>
        {
            pose = before;
            linearized = before;
            (residuals, cost) = residuals_at(&pose);
        }
        Some(before) => linearized = before,
        None => {}
    }
    let (residuals, rms, termination) = reported_residuals(residuals, termination);
    let information = (at.complete && prior.is_none()).then(|| {
        normal_to_original(
            &at.normal,
            &linearized.rotation,
            &sim.world_centre,
            sim.scale,
        )
    });
    LmResult {
        pose: sim.pose_to_original(&pose),
        cost,
        rms,
        residuals,
        iterations,
        converged: termination.is_converged(),
        termination,
        information,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::Pinhole;
    use crate::pose::{matrix_from_rvec, rotation_angle};
    use crate::rng::Rng;

    pub(crate) fn scene(rng: &mut Rng, n: usize, scale: f64) -> (Pose, Vec<Vector3<f64>>) {
        let pose = Pose::new(rng.rotation(), Vector3::new(0.1, -0.2, 6.0) * scale);
        let pts = (0..n)
            .map(|_| {
                let c = Vector3::new(
                    rng.uniform_in(-2.0, 2.0),
                    rng.uniform_in(-2.0, 2.0),
                    rng.uniform_in(-2.0, 2.0),
                );
                pose.inverse()
                    .transform(&(c * scale + Vector3::new(0.0, 0.0, 6.0) * scale))
            })
            .collect();
        (pose, pts)
    }

    #[test]
    fn converges_to_the_true_pose_from_a_perturbed_start() {
        let mut rng = Rng::new(32);
        let cam = Pinhole::new(800.0, 800.0, 320.0, 240.0);
        for scale in [1e-3, 1.0, 1e5] {
            let (pose, pts) = scene(&mut rng, 15, scale);
            let pixels: Vec<_> = pts
                .iter()
                .map(|x| cam.project(&pose.transform(x)).unwrap())
                .collect();
            let bearings: Vec<_> = pts.iter().map(|x| pose.transform(x).normalize()).collect();
            let start = Pose::new(
                matrix_from_rvec(&Vector3::new(0.05, -0.04, 0.03)) * pose.rotation,
                pose.translation + Vector3::new(0.2, -0.1, 0.3) * scale,
            );
            for (name, res) in [
                (
                    "pixels",
                    refine_reprojection(&start, &pts, &pixels, &cam, &LmOptions::default()),
                ),
                (
                    "bearings",
                    refine_bearings(&start, &pts, &bearings, &LmOptions::default()),
                ),
            ] {
                let err = rotation_angle(&res.pose.rotation, &pose.rotation);
                let cerr = (res.pose.center() - pose.center()).norm() / pose.center().norm();
                assert!(res.converged, "{name} {scale}: {:?}", res.termination);
                assert!(
                    err < 1e-10 && cerr < 1e-10,
                    "{name} {scale}: {err:e} {cerr:e}"
                );
                assert!(
                    res.iterations > 1 && res.iterations < 50,
                    "{name}: {} iterations",
                    res.iterations
                );
                assert!(res.rms < 1e-8 && res.residuals.len() == pts.len());
            }
            // One iteration is not enough from this start: the cap is honoured and reported.
            let capped = LmOptions {
                max_iterations: 1,
                ..LmOptions::default()
            };
            let res = refine_reprojection(&start, &pts, &pixels, &cam, &capped);
            assert_eq!(res.iterations, 1);
            assert!(!res.converged);
            assert_eq!(res.termination, Termination::MaxIterations);
        }
    }

    #[test]
    fn the_polish_takes_refinements_from_different_starts_to_one_pose() {
        // noisy pixels: the tolerances stop each refinement near the minimum at a place that depends on its
        // start; the polish reaches the minimum itself, so both starts give one pose
        let mut rng = Rng::new(34);
        let cam = Pinhole::new(800.0, 800.0, 320.0, 240.0);
        let (pose, pts) = scene(&mut rng, 6, 1.0);
        let pixels: Vec<_> = pts
            .iter()
            .map(|x| {
                let noise = Vector2::new(rng.uniform_in(-2.0, 2.0), rng.uniform_in(-2.0, 2.0));
                cam.project(&pose.transform(x)).unwrap() + noise
            })
            .collect();
        let sim = Frame::normalizing(&pts, MEAN_DISTANCE).unwrap();
        let xs = sim.apply_all(&pts);
        let observations = Observations::Pixels(&pixels, &cam);
        let refined_from = |w: Vector3<f64>, dt: Vector3<f64>| {
            let start = Pose::new(matrix_from_rvec(&w) * pose.rotation, pose.translation + dt);
            refine_in_frame(&start, &sim, &xs, observations, None, &LmOptions::default())
        };
        let a = refined_from(
            Vector3::new(0.05, -0.04, 0.03),
            Vector3::new(0.2, -0.1, 0.3),
        );
        let b = refined_from(
            Vector3::new(-0.03, 0.06, -0.02),
            Vector3::new(-0.3, 0.2, -0.1),
        );
        let (pa, pb) = (
            polish_in_frame(&a.pose, &sim, &xs, observations, None),
            polish_in_frame(&b.pose, &sim, &xs, observations, None),
        );
        let apart = |p: &Pose, q: &Pose| {
            rotation_angle(&p.rotation, &q.rotation)
                + (p.translation - q.translation).norm() / q.translation.norm()
        };
        assert!(
            apart(&a.pose, &b.pose) > 1e-11,
            "the test needs starts that stop apart"
        );
        assert!(
            apart(&pa.pose, &pb.pose) < 1e-12,
            "{:e}",
            apart(&pa.pose, &pb.pose)
        );
        assert!(pa.cost <= a.cost * (1.0 + 1e-12) && pb.cost <= b.cost * (1.0 + 1e-12));
    }

    #[test]
    fn the_refinement_gives_the_information_matrix_of_its_pose() {
        let mut rng = Rng::new(33);
        let cam = Pinhole {
            fx: 700.0,
            fy: 720.0,
            cx: 300.0,
            cy: 250.0,
            skew: 0.0,
        };
        let (pose, pts) = scene(&mut rng, 12, 1e3);
        let pixels: Vec<_> = pts
            .iter()
            .map(|x| cam.project(&pose.transform(x)).unwrap() + Vector2::new(0.3, -0.2))
            .collect();
        let bearings: Vec<_> = pts.iter().map(|x| pose.transform(x).normalize()).collect();
        let start = Pose::new(
            matrix_from_rvec(&Vector3::new(0.01, -0.02, 0.01)) * pose.rotation,
            pose.translation,
        );
        let lm = LmOptions::default();
        let by_pixels = refine_reprojection(&start, &pts, &pixels, &cam, &lm);
        let by_bearings = refine_bearings(&start, &pts, &bearings, &lm);
        for (res, obs) in [
            (by_pixels, Observations::Pixels(&pixels, &cam)),
            (by_bearings, Observations::Bearings(&bearings)),
        ] {
            let direct =
                crate::estimate::precision::information_matrix(&res.pose, &pts, obs).unwrap();
            let from_lm = res.information.expect("every point imaged");
            // the refinement's last linearization may sit one negligible correction before the pose
            assert!(
                (from_lm - direct).norm() <= 1e-6 * direct.norm(),
                "{from_lm} vs {direct}"
            );
        }
    }
}
