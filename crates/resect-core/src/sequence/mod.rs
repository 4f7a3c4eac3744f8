//! Poses of a sequence of frames: one camera (or device) moving smoothly while it sees a target, so that the
//! frames together choose among each frame's local minima (the two-fold ambiguity of a planar target) and pool
//! their noise.
//!
//! - [`track_offline`]: the whole sequence at once. A Viterbi pass ([`viterbi`]) chooses one minimum per frame
//!   under the motion model, then every state is refined jointly on all the frames' residuals and the motion
//!   ([`smoother`]); each pose carries the smoother's marginal precision and says when the sequence still cannot
//!   choose its minimum.
//! - [`Tracker`]: the causal filter ([`tracker`]), one frame at a time; [`track_online`] runs it over a list.
//!
//! The motion model ([`motion`]) is constant velocity with white-noise acceleration on the attitude and the
//! camera centre. Frames may see different points; a frame without enough points has no pose and the motion
//! bridges it.

pub mod frames;
pub mod motion;
pub mod smoother;
pub mod tracker;
pub mod viterbi;

pub use frames::{FrameInput, Observed};
pub use motion::ProcessNoise;
pub use tracker::Tracker;

use crate::error::{Error, ErrorKind, Result};
use crate::estimate::central::default_sigma;
use crate::estimate::{Solution, SolveOptions};
use crate::geometry::frame::{Frame, MEAN_DISTANCE};
use crate::refine::Termination;
use crate::robust::ransac::RansacOptions;
use frames::{Found, FrameProblem};
use motion::State;
use nalgebra::{Matrix6, Vector3};

/// Options of a sequence.
#[derive(Debug, Clone, PartialEq)]
pub struct SequenceOptions {
    /// The process noise in the input's units (radians and world units per unit of time, per unit of time);
    /// `None`: [`DEFAULT_ANGULAR_PER_FRAME`] and [`DEFAULT_POSITION_PER_FRAME`] of the median camera distance,
    /// per median frame interval.
    pub process_noise: Option<ProcessNoise>,
    /// The options of each frame's own solve (`noise_sigma` is the image noise of the whole sequence; `None`:
    /// estimated from the frames' residuals).
    pub solve: SolveOptions,
    /// RANSAC on each frame first (its inliers are the frame's correspondences), when set.
    pub ransac: Option<RansacOptions>,
    /// The significance of the test that a frame's minimum is chosen: another choice closer than half the
    /// chi-square quantile of one degree of freedom leaves the frame undecided (default 0.05).
    pub ambiguity_significance: f64,
}

impl Default for SequenceOptions {
    fn default() -> Self {
        Self {
            process_noise: None,
            solve: SolveOptions::default(),
            ransac: None,
            ambiguity_significance: 0.05,
        }
    }
}

/// The default change of the angular velocity over one frame interval (radians per frame, one sigma).
pub const DEFAULT_ANGULAR_PER_FRAME: f64 = 0.005;
/// The default change of the centre's velocity over one frame interval, as a share of the median camera distance
/// per frame.
pub const DEFAULT_POSITION_PER_FRAME: f64 = 0.002;

/// The relative decrease of the cost at which the offline refinement has converged (to rounding).
const OFFLINE_COST_TOLERANCE: f64 = 1e-12;

/// `path` of a pose of [`track_offline`].
pub const PATH_OFFLINE: &str = "sequence-offline";
/// `path` of a pose of the [`Tracker`].
pub const PATH_ONLINE: &str = "sequence-online";

impl SequenceOptions {
    /// The options' values checked.
    pub fn validate(&self) -> Result<()> {
        if let Some(p) = &self.process_noise {
            for (parameter, value) in [
                ("process_noise_angular", p.angular),
                ("process_noise_position", p.position),
            ] {
                if !(value.is_finite() && value > 0.0) {
                    return Err(Error::OutOfRange {
                        parameter,
                        value,
                        requirement: "finite and > 0",
                    });
                }
            }
        }
        if let Some(s) = self.solve.noise_sigma {
            if !(s.is_finite() && s > 0.0) {
                return Err(Error::OutOfRange {
                    parameter: "noise_sigma",
                    value: s,
                    requirement: "finite and > 0",
                });
            }
        }
        let a = self.ambiguity_significance;
        if !(a > 0.0 && a < 1.0) {
            return Err(Error::OutOfRange {
                parameter: "ambiguity_significance",
                value: a,
                requirement: "in (0, 1)",
            });
        }
        Ok(())
    }
}

/// An error of one frame's input.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameError {
    /// The frame's position in the input.
    pub index: usize,
    /// What was wrong.
    pub error: Error,
}

/// The poses of a sequence.
#[derive(Debug, Clone)]
pub struct TrackedSequence {
    /// One entry per input frame: its pose, or `None` for a frame without one (no observations, too few or
    /// degenerate points).
    pub frames: Vec<Option<Solution>>,
    /// The frames without a pose and why.
    pub skipped: Vec<(usize, String)>,
    /// The image noise used (given or estimated).
    pub sigma: f64,
    /// The process noise used, in the input's units.
    pub process_noise: ProcessNoise,
}

/// Whether a frame's error leaves it without a pose (too few, degenerate, no solution) rather than being the
/// caller's mistake.
fn skips_frame(e: &Error) -> bool {
    matches!(e.kind(), ErrorKind::Degenerate | ErrorKind::NoSolution)
        || matches!(
            e,
            Error::TooFewPoints { .. } | Error::TooFewDistinctPoints { .. }
        )
}

/// `Ok(())` for an error that skips the frame, else the error with the frame's index.
fn frame_error(index: usize, error: Error) -> std::result::Result<(), FrameError> {
    match skips_frame(&error) {
        true => Ok(()),
        false => Err(FrameError { index, error }),
    }
}

/// The noise from pooled squared residuals `(sum r^2, dof)`: the single-frame default when there is no
/// redundancy.
fn pooled_sigma((sum, dof): (f64, usize), pixels: bool) -> f64 {
    let s = (sum / dof.max(1) as f64).sqrt();
    match dof > 0 && s.is_finite() && s > 0.0 {
        true => s,
        false => default_sigma(pixels),
    }
}

/// The inverse of a candidate's `J^T J`, regularized where its information is flat.
fn regularized_cofactor(normal: &Matrix6<f64>) -> Matrix6<f64> {
    let scale = normal.diagonal().max().max(f64::MIN_POSITIVE);
    let info = normal + Matrix6::identity() * (scale * 1e-9);
    crate::geometry::spd::invert_equilibrated(&info).unwrap_or(Matrix6::identity() / (scale * 1e-9))
}

/// Whether a cost gap (in `0.5 chi^2`) leaves the choice undecided.
fn undecided(gap: f64, options: &SequenceOptions) -> bool {
    undecided_at(gap, options.ambiguity_significance)
}

/// Whether a cost gap leaves the choice undecided at the significance `significance`.
fn undecided_at(gap: f64, significance: f64) -> bool {
    let quantile = crate::stats::chi_square_quantile(1.0 - significance, 1.0);
    gap < 0.5 * quantile
}

/// The online tracker tests its choices at this share of the significance: its window holds few frames, and its
/// labelling reads the motion through a Gaussian approximation, so that a track on the wrong branch of a planar
/// target's ambiguity can lead by a few units (at 2 px on a 10 cm marker, the 0.05 level left 12 % of its
/// trusted poses 10 deg or more off, the 0.001 level 6 %).
pub const ONLINE_SIGNIFICANCE_SHARE: f64 = 0.02;

/// The process noise in the normalized frame, per unit of time: the given one scaled, or the default for a frame
/// interval `interval` and the camera distance of `problem`'s best minimum.
fn normalized_noise(
    options: &SequenceOptions,
    frame: &Frame,
    interval: f64,
    problem: &FrameProblem,
) -> ProcessNoise {
    match options.process_noise {
        Some(p) => ProcessNoise {
            angular: p.angular,
            position: p.position * frame.scale,
        },
        None => {
            let distance = problem.candidates[0].pose.center().norm();
            default_noise(interval, distance)
        }
    }
}

/// The default process noise for a frame interval and a camera distance (normalized frame).
fn default_noise(interval: f64, distance: f64) -> ProcessNoise {
    let per = interval.powf(-1.5);
    ProcessNoise {
        angular: DEFAULT_ANGULAR_PER_FRAME * per,
        position: DEFAULT_POSITION_PER_FRAME * distance * per,
    }
}

/// The median of positive values (1 without any).
fn median(mut v: Vec<f64>) -> f64 {
    v.retain(|x| x.is_finite() && *x > 0.0);
    if v.is_empty() {
        return 1.0;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The normalized frame of a sequence: its world points to mean distance sqrt 3 and, for a generalized device,
/// the device frame centred on the mean ray origin; `None` without points.
pub(crate) fn sequence_frame<'a, 'b: 'a>(
    inputs: impl Iterator<Item = &'a FrameInput<'b>> + Clone,
) -> Option<Frame> {
    let points: Vec<Vector3<f64>> = inputs
        .clone()
        .flat_map(|f| f.object_points.iter().copied())
        .collect();
    let origins: Vec<Vector3<f64>> = inputs
        .flat_map(|f| match f.observed {
            frames::Observed::Rays(rays) => rays.origins.clone(),
            frames::Observed::Central { .. } => Vec::new(),
        })
        .collect();
    match origins.is_empty() {
        true => Frame::normalizing(&points, MEAN_DISTANCE),
        false => Frame::of_points_and_origins(&points, &origins),
    }
}

/// The poses of a whole sequence (`None` entries: frames without observations). Times must increase.
pub fn track_offline(
    inputs: &[Option<FrameInput<'_>>],
    options: &SequenceOptions,
) -> std::result::Result<TrackedSequence, FrameError> {
    options
        .validate()
        .map_err(|error| FrameError { index: 0, error })?;
    check_times(inputs)?;
    let mut out: Vec<Option<Solution>> = vec![None; inputs.len()];
    let mut skipped: Vec<(usize, String)> = Vec::new();
    let Some(frame) = sequence_frame(inputs.iter().flatten()) else {
        skipped.extend((0..inputs.len()).map(|i| (i, "no points".to_string())));
        return Ok(TrackedSequence {
            frames: out,
            skipped,
            sigma: f64::NAN,
            process_noise: options.process_noise.unwrap_or(ProcessNoise {
                angular: f64::NAN,
                position: f64::NAN,
            }),
        });
    };
    let mut problems: Vec<FrameProblem> = Vec::new();
    for (index, input) in inputs.iter().enumerate() {
        let Some(input) = input else {
            skipped.push((index, "no observations".into()));
            continue;
        };
        match FrameProblem::new(index, input, options, &frame) {
            Ok(p) if !p.candidates.is_empty() => problems.push(p),
            Ok(_) => skipped.push((index, "no pose with a Jacobian at every point".into())),
            Err(e) => {
                frame_error(index, e.clone())?;
                skipped.push((index, e.to_string()));
            }
        }
    }
    let pixels = problems.first().is_none_or(|p| p.is_pixels());
    let sigma = options.solve.noise_sigma.unwrap_or_else(|| {
        let pooled = problems.iter().fold((0.0, 0usize), |(s, d), p| {
            let dof = (2 * p.len()).saturating_sub(6);
            (s + 2.0 * p.candidates[0].cost, d + dof)
        });
        pooled_sigma(pooled, pixels)
    });
    let interval = median(problems.windows(2).map(|w| w[1].time - w[0].time).collect());
    let noise = match options.process_noise {
        Some(p) => ProcessNoise {
            angular: p.angular,
            position: p.position * frame.scale,
        },
        None => default_noise(
            interval,
            median(
                problems
                    .iter()
                    .map(|p| p.candidates[0].pose.center().norm())
                    .collect(),
            ),
        ),
    };
    let reported_noise = ProcessNoise {
        angular: noise.angular,
        position: noise.position / frame.scale,
    };
    if problems.is_empty() {
        return Ok(TrackedSequence {
            frames: out,
            skipped,
            sigma,
            process_noise: reported_noise,
        });
    }
    let times: Vec<f64> = problems.iter().map(|p| p.time).collect();
    let candidates: Vec<&[frames::Candidate]> =
        problems.iter().map(|p| p.candidates.as_slice()).collect();
    let estimated = options.process_noise.is_none();
    let (labelling, chosen, smoothed, noise) =
        labelled_and_smoothed(&problems, &candidates, &times, sigma, noise, estimated);
    let reported_noise = ProcessNoise {
        angular: noise.angular,
        position: noise.position / frame.scale,
    };
    for (k, p) in problems.iter().enumerate() {
        let found = match &smoothed {
            Some(s) => Found {
                pose: s.states[k].pose(),
                covariance: s.covariances[k],
                sigma,
                undecided: undecided(labelling.gaps[k], options),
                gap: labelling.gaps[k],
                iterations: s.iterations,
                termination: s.termination,
                path: PATH_OFFLINE,
                event: "smoothed",
            },
            // the joint system is singular: each frame keeps its chosen minimum
            None => Found {
                pose: chosen[k],
                covariance: candidates[k][labelling.labels[k]].cofactor * (sigma * sigma),
                sigma,
                undecided: undecided(labelling.gaps[k], options),
                gap: labelling.gaps[k],
                iterations: 0,
                termination: Termination::NoProgress,
                path: PATH_OFFLINE,
                event: "smoothed",
            },
        };
        out[p.index] = Some(p.report(&found, &frame, options));
    }
    Ok(TrackedSequence {
        frames: out,
        skipped,
        sigma,
        process_noise: reported_noise,
    })
}

/// The rounds of the expectation-maximization of the process noise when none is given.
const NOISE_ROUNDS: usize = 6;
/// The largest factor by which one round changes the process noise's variance.
const NOISE_STEP: f64 = 100.0;

/// The Viterbi labelling and the joint refinement, with the process noise re-estimated from the smoothed motion
/// (`estimated`) until it settles: each round scales each group's variance by its expected whitened energy.
#[allow(clippy::type_complexity)]
fn labelled_and_smoothed(
    problems: &[FrameProblem],
    candidates: &[&[frames::Candidate]],
    times: &[f64],
    sigma: f64,
    mut noise: ProcessNoise,
    estimated: bool,
) -> (
    viterbi::Labelling,
    Vec<crate::pose::Pose>,
    Option<smoother::Smoothed>,
    ProcessNoise,
) {
    let options = smoother::SmoothOptions {
        cost_tolerance: OFFLINE_COST_TOLERANCE,
        absolute_tolerance: 0.0,
        marginals: smoother::Marginals::All,
        energy_from: estimated.then_some(0),
    };
    let mut previous: Option<(Vec<usize>, Vec<State>)> = None;
    let mut round = 0;
    loop {
        let labelling = viterbi::label(candidates, times, sigma, &noise);
        let chosen: Vec<_> = labelling
            .labels
            .iter()
            .zip(candidates)
            .map(|(&l, c)| c[l].pose)
            .collect();
        let start = match previous.take() {
            Some((labels, states)) if labels == labelling.labels => states,
            _ => initial_states(&chosen, times),
        };
        let smoothed = smoother::smooth(problems, start, sigma, &noise, &options);
        round += 1;
        let energy = smoothed.as_ref().and_then(|s| s.motion_energy);
        let Some(energy) = energy.filter(|_| estimated && round < NOISE_ROUNDS) else {
            return (labelling, chosen, smoothed, noise);
        };
        let ratio = energy.map(|e| e.clamp(1.0 / NOISE_STEP, NOISE_STEP));
        if ratio.iter().all(|r| (r - 1.0).abs() < 0.05) {
            return (labelling, chosen, smoothed, noise);
        }
        noise.angular *= ratio[0].sqrt();
        noise.position *= ratio[1].sqrt();
        previous = smoothed.map(|s| (labelling.labels.clone(), s.states));
    }
}

/// The poses of a sequence by the causal [`Tracker`], frame after frame, each `lag` frames late (with the `lag`
/// frames after it).
pub fn track_online(
    inputs: &[Option<FrameInput<'_>>],
    options: &SequenceOptions,
    lag: usize,
) -> std::result::Result<Vec<Option<Solution>>, FrameError> {
    let mut tracker =
        Tracker::new(options.clone(), lag).map_err(|error| FrameError { index: 0, error })?;
    let mut out: Vec<Option<Solution>> = vec![None; inputs.len()];
    for (index, input) in inputs.iter().enumerate() {
        if let Some(f) = input {
            if let Some((at, s)) = tracker.update(index, f)? {
                out[at] = Some(s);
            }
        }
    }
    for (at, s) in tracker.finish() {
        out[at] = Some(s);
    }
    Ok(out)
}

/// Times finite and increasing.
fn check_times(inputs: &[Option<FrameInput<'_>>]) -> std::result::Result<(), FrameError> {
    let mut last = f64::NEG_INFINITY;
    for (index, f) in inputs.iter().enumerate() {
        let Some(f) = f else { continue };
        if !(f.time.is_finite() && f.time > last) {
            return Err(FrameError {
                index,
                error: Error::OutOfRange {
                    parameter: "times",
                    value: f.time,
                    requirement: "finite and increasing from frame to frame",
                },
            });
        }
        last = f.time;
    }
    Ok(())
}

/// States at the chosen poses with rates from their neighbours (central differences inside, one-sided at the
/// ends).
pub(crate) fn initial_states(poses: &[crate::pose::Pose], times: &[f64]) -> Vec<State> {
    let n = poses.len();
    let rate = |a: usize, b: usize| {
        let dt = times[b] - times[a];
        let w = crate::pose::rvec_from_matrix(&(poses[b].rotation * poses[a].rotation.transpose()))
            / dt;
        let v = (poses[b].center() - poses[a].center()) / dt;
        (w, v)
    };
    (0..n)
        .map(|k| {
            let (w, v) = match n {
                1 => (Vector3::zeros(), Vector3::zeros()),
                _ => rate(k.saturating_sub(1).min(n - 2), (k + 1).min(n - 1).max(1)),
            };
            State::at(&poses[k], w, v)
        })
        .collect()
}
