//! The online tracker: the offline estimation ([`super::viterbi`] then [`super::smoother`]) over a sliding window
//! of the latest frames, causal (a frame's pose uses that frame and the ones before it only; with a lag of `L`
//! frames, the `L` after it too). Every update re-decides the choice of minima over the whole window, so a track
//! that took a wrong branch (the mirror minimum of a planar target moves smoothly too, and the two meet where the
//! target faces the camera) turns back as soon as the frames after the meeting tell them apart: a filter carrying
//! one state forward could not. The states of the last update start the next one.
//!
//! A frame whose own minimum is unambiguous (no other minimum the noise explains, its attitude pinned down) and
//! that fits the prediction needs no new choice: it updates the last state alone, the maximum a posteriori
//! state given the prediction from the last frame's state and covariance (an iterated extended Kalman filter
//! update, Bell & Cathey, IEEE Trans. Automatic Control 38(2), 1993), at a few microseconds.

use super::frames::{Candidate, Found, FrameInput, FrameProblem};
use super::motion::{process_covariance, Matrix12, ProcessNoise, State, Tangent};
use super::smoother::{smooth, Marginals, SmoothOptions};
use super::viterbi::label;
use super::{
    frame_error, initial_states, normalized_noise, pooled_sigma, undecided_at, FrameError,
    SequenceOptions, ONLINE_SIGNIFICANCE_SHARE, PATH_ONLINE,
};
use crate::error::Error;
use crate::estimate::central::default_sigma;
use crate::estimate::verdict::is_explained_by_noise;
use crate::estimate::Solution;
use crate::geometry::frame::Frame;
use crate::pose::rotation_angle;
use crate::refine::Termination;
use nalgebra::Cholesky;
use std::collections::VecDeque;

/// The frames of the window (the latest one included).
pub const WINDOW: usize = 12;
/// The decrease of the cost (a negative log-likelihood) at which a window's refinement has converged: a step of
/// about 0.03 standard deviations. Each window starts from the last one's states, a step or two from its optimum.
const ONLINE_COST_TOLERANCE: f64 = 1e-3;
/// The most Gauss-Newton steps of the update of one state.
const MAX_UPDATE_STEPS: usize = 20;
/// A state of the last update starts this one when it is this close to the minimum chosen now (radians).
const SAME_BASIN_RAD: f64 = 0.05;
/// The weight of each update's estimate in the running estimate of the process noise (when none is given).
const NOISE_RATE: f64 = 0.05;
/// The largest factor by which one update changes the process noise's variance.
const NOISE_STEP: f64 = 16.0;
/// The degrees of freedom of the residuals pooled before their sigma replaces the default (1 px) when no noise
/// is given.
const POOLED_DOF: usize = 30;

/// A causal pose tracker over frames given one at a time.
pub struct Tracker {
    options: SequenceOptions,
    lag: usize,
    frame: Option<Frame>,
    window: VecDeque<FrameProblem>,
    /// The labels and states the last update ended with, one per frame of the window.
    last: Vec<(usize, State)>,
    /// `sum r^2` and the degrees of freedom of the frames' best minima, for the noise when none is given.
    pooled: (f64, usize),
    /// The first interval between frames: the frame interval of the default process noise.
    interval: Option<f64>,
    /// The factors on the default process noise (rotation, position) estimated so far, and the updates that
    /// estimated them.
    noise_factor: [f64; 2],
    noise_updates: usize,
    /// The last frame's state and its whole covariance, for the update of an unambiguous frame.
    belief: Option<(State, Matrix12)>,
}

impl Tracker {
    /// A tracker with `options` (checked) whose poses come `lag` frames late (0: each frame's pose at once;
    /// `lag < WINDOW`).
    pub fn new(options: SequenceOptions, lag: usize) -> crate::error::Result<Self> {
        options.validate()?;
        if lag >= WINDOW {
            return Err(Error::OutOfRange {
                parameter: "lag",
                value: lag as f64,
                requirement: "below the tracker's window of 12 frames",
            });
        }
        Ok(Self {
            options,
            lag,
            frame: None,
            window: VecDeque::with_capacity(WINDOW),
            last: Vec::new(),
            pooled: (0.0, 0),
            interval: None,
            noise_factor: [1.0, 1.0],
            noise_updates: 0,
            belief: None,
        })
    }

    /// Forget the motion: the next frame starts the track anew.
    pub fn reset(&mut self) {
        self.window.clear();
        self.last.clear();
        self.belief = None;
    }

    /// The pose of the frame `lag` frames before this one (of this one without a lag), `None` while there is
    /// none yet or when that frame has no pose of its own to offer (too few or degenerate points).
    pub fn update(
        &mut self,
        index: usize,
        input: &FrameInput<'_>,
    ) -> Result<Option<(usize, Solution)>, FrameError> {
        if let Some(last) = self.window.back() {
            if !(input.time.is_finite() && input.time > last.time) {
                return Err(FrameError {
                    index,
                    error: Error::OutOfRange {
                        parameter: "times",
                        value: input.time,
                        requirement: "finite and increasing from frame to frame",
                    },
                });
            }
        }
        let frame = match self.frame {
            Some(f) => f,
            None => match super::sequence_frame(std::iter::once(input)) {
                Some(f) => *self.frame.insert(f),
                None => return Ok(None),
            },
        };
        let problem = match FrameProblem::new(index, input, &self.options, &frame) {
            Ok(p) if !p.candidates.is_empty() => p,
            Ok(_) => return Ok(None),
            Err(e) => return frame_error(index, e).map(|_| None),
        };
        if let Some(last) = self.window.back() {
            self.interval.get_or_insert(problem.time - last.time);
        }
        self.add_residuals(&problem);
        if self.window.len() == WINDOW {
            self.window.pop_front();
            if !self.last.is_empty() {
                self.last.remove(0);
            }
        }
        self.window.push_back(problem);
        Ok(self.estimate(&frame))
    }

    /// The poses of the frames still held back by the lag (after the last frame), oldest first, with their
    /// frames' indices.
    pub fn finish(&mut self) -> Vec<(usize, Solution)> {
        let Some(frame) = self.frame else {
            return Vec::new();
        };
        let n = self.window.len();
        let held = self.lag.min(n);
        (0..held)
            .filter_map(|k| self.estimate_at(&frame, n - held + k))
            .collect()
    }

    fn add_residuals(&mut self, problem: &FrameProblem) {
        let dof = (2 * problem.len()).saturating_sub(6);
        if dof > 0 {
            self.pooled.0 += 2.0 * problem.candidates[0].cost;
            self.pooled.1 += dof;
        }
    }

    /// The noise: the given one, else the pooled a-posteriori sigma once enough residuals are in.
    fn sigma(&self, pixels: bool) -> f64 {
        match (self.options.solve.noise_sigma, self.pooled.1 >= POOLED_DOF) {
            (Some(s), _) => s,
            (None, true) => pooled_sigma(self.pooled, pixels),
            (None, false) => default_sigma(pixels),
        }
    }

    /// The window estimated, and the pose of the frame `lag` back.
    fn estimate(&mut self, frame: &Frame) -> Option<(usize, Solution)> {
        let n = self.window.len();
        if self.lag == 0 && n >= 3 {
            if let Some(found) = self.updated_alone(frame) {
                return Some(found);
            }
        }
        (n > self.lag).then(|| self.estimate_at(frame, n - 1 - self.lag))?
    }

    /// The noise of the motion now (normalized frame).
    fn noise(&self, frame: &Frame) -> ProcessNoise {
        let interval = self.interval.unwrap_or(1.0);
        let latest = self.window.back().expect("a frame in the window");
        let base = normalized_noise(&self.options, frame, interval, latest);
        ProcessNoise {
            angular: base.angular * self.noise_factor[0],
            position: base.position * self.noise_factor[1],
        }
    }

    /// The latest frame's update of the last state alone, when the frame's own minimum is unambiguous and the
    /// update fits the frame and stays at that minimum; `None` otherwise (the window is solved then).
    fn updated_alone(&mut self, frame: &Frame) -> Option<(usize, Solution)> {
        let n = self.window.len();
        let (last_state, last_covariance) = self.belief.take()?;
        let latest = &self.window[n - 1];
        if latest.own_ambiguous || self.last.len() + 1 != n {
            return None;
        }
        let sigma = self.sigma(latest.is_pixels());
        let dt = latest.time - self.window[n - 2].time;
        let noise = self.noise(frame);
        let latest = &self.window[n - 1];
        let predicted = last_state.predicted(dt);
        let f = last_state.prediction_jacobian(dt);
        let prior = f * last_covariance * f.transpose() + process_covariance(&noise, dt);
        let information = Cholesky::new(prior)?.inverse();
        let own = &latest.candidates[0];
        let start = State {
            rotation: own.pose.rotation,
            centre: own.pose.center(),
            ..predicted
        };
        let (state, h, iterations) = map_update(latest, start, &predicted, &information, sigma)?;
        let pose = state.pose();
        let significance = crate::estimate::auto::FIT_SIGNIFICANCE;
        let fits = is_explained_by_noise(latest.cost(&pose), latest.len(), sigma, significance);
        if !fits || rotation_angle(&state.rotation, &own.pose.rotation) > SAME_BASIN_RAD {
            return None;
        }
        let covariance = Cholesky::new(h)?.inverse();
        self.belief = Some((state, covariance));
        self.last.push((0, state));
        let found = Found {
            pose,
            covariance: covariance.fixed_view::<6, 6>(0, 0).into_owned(),
            sigma,
            undecided: false,
            gap: f64::INFINITY,
            iterations,
            termination: Termination::CostTolerance,
            path: PATH_ONLINE,
            event: "updated",
        };
        Some((latest.index, latest.report(&found, frame, &self.options)))
    }

    /// The window estimated, and the pose of its frame `at`.
    fn estimate_at(&mut self, frame: &Frame, at: usize) -> Option<(usize, Solution)> {
        let single = self.window.len() == 1;
        let pixels = self.window.back().is_some_and(|p| p.is_pixels());
        let sigma = self.sigma(pixels);
        let noise = self.noise(frame);
        let estimated = self.options.process_noise.is_none();
        let problems: &[FrameProblem] = self.window.make_contiguous();
        let times: Vec<f64> = problems.iter().map(|p| p.time).collect();
        let candidates: Vec<&[Candidate]> =
            problems.iter().map(|p| p.candidates.as_slice()).collect();
        let labelling = label(&candidates, &times, sigma, &noise);
        let chosen: Vec<_> = labelling
            .labels
            .iter()
            .zip(&candidates)
            .map(|(&l, c)| c[l].pose)
            .collect();
        let mut start = initial_states(&chosen, &times);
        // the states of the last update where they are still at the minima chosen now (a state the motion pulled
        // into another basin would hold the window there)
        let near =
            |s: &State, k: usize| rotation_angle(&s.rotation, &chosen[k].rotation) < SAME_BASIN_RAD;
        let mut warm = vec![false; start.len()];
        for (k, (l, s)) in self.last.iter().enumerate() {
            if k < start.len() && *l == labelling.labels[k] && near(s, k) {
                (start[k], warm[k]) = (*s, true);
            }
        }
        // a new frame after a warm one starts from its prediction when that lies in the chosen basin
        for k in 1..start.len() {
            let predicted = start[k - 1].predicted(times[k] - times[k - 1]);
            if !warm[k] && warm[k - 1] && near(&predicted, k) {
                start[k] = predicted;
            }
        }
        let options = SmoothOptions {
            cost_tolerance: 0.0,
            absolute_tolerance: ONLINE_COST_TOLERANCE,
            marginals: Marginals::At(at),
            // two or three frames fit any velocity: the motion's energy is read from four on
            energy_from: (estimated && problems.len() >= 4).then(|| problems.len() - 2),
        };
        let smoothed = smooth(problems, start, sigma, &noise, &options)?;
        if let Some(energy) = smoothed.motion_energy {
            // a running expectation-maximization of the process noise, one transition per update, with the
            // weight 1/k of a running mean for the first updates
            self.noise_updates += 1;
            let weight = NOISE_RATE.max(1.0 / self.noise_updates as f64);
            for (factor, e) in self.noise_factor.iter_mut().zip(energy) {
                *factor *= e.clamp(1.0 / NOISE_STEP, NOISE_STEP).powf(0.5 * weight);
            }
        }
        self.last = labelling
            .labels
            .iter()
            .copied()
            .zip(smoothed.states.iter().copied())
            .collect();
        let newest = problems.len() - 1;
        self.belief = (at == newest)
            .then(|| {
                smoothed
                    .state_covariance
                    .map(|c| (smoothed.states[newest], c))
            })
            .flatten();
        let found = Found {
            pose: smoothed.states[at].pose(),
            covariance: smoothed.covariances[at],
            sigma,
            undecided: undecided_at(
                labelling.gaps[at],
                self.options.ambiguity_significance * ONLINE_SIGNIFICANCE_SHARE,
            ),
            gap: labelling.gaps[at],
            iterations: smoothed.iterations,
            termination: smoothed.termination,
            path: PATH_ONLINE,
            event: if single { "started" } else { "updated" },
        };
        Some((
            problems[at].index,
            problems[at].report(&found, frame, &self.options),
        ))
    }
}

/// `c(pose) / sigma^2 + 0.5 d^T I d` with `d = state - predicted`, and its Gauss-Newton normal equations.
fn posterior_terms(
    problem: &FrameProblem,
    state: &State,
    predicted: &State,
    information: &Matrix12,
    sigma: f64,
) -> Option<(f64, Matrix12, Tangent)> {
    let (cost, normal, gradient) = problem.linearized(&state.pose())?;
    let (d, j) = state.difference(predicted);
    let w = 1.0 / (sigma * sigma);
    let jti = j.transpose() * information;
    let mut h = jti * j;
    let mut g = jti * d;
    let mut hp = h.fixed_view_mut::<6, 6>(0, 0);
    hp += normal * w;
    let mut gp = g.fixed_rows_mut::<6>(0);
    gp += gradient * w;
    let total = cost * w + 0.5 * d.dot(&(information * d));
    total.is_finite().then_some((total, h, g))
}

/// The maximum a posteriori state from `start`: Gauss-Newton with step halving on [`posterior_terms`]; the state,
/// the normal matrix there (the posterior information) and the steps taken.
fn map_update(
    problem: &FrameProblem,
    start: State,
    predicted: &State,
    information: &Matrix12,
    sigma: f64,
) -> Option<(State, Matrix12, usize)> {
    let mut state = start;
    let (mut cost, mut h, mut g) = posterior_terms(problem, &state, predicted, information, sigma)?;
    let mut steps = 0;
    while steps < MAX_UPDATE_STEPS {
        steps += 1;
        let mut step = -Cholesky::new(h)?.solve(&g);
        let mut accepted = None;
        for _ in 0..10 {
            let trial = state.moved(&step);
            if let Some(t) = posterior_terms(problem, &trial, predicted, information, sigma) {
                if t.0 <= cost {
                    accepted = Some((trial, t));
                    break;
                }
            }
            step *= 0.5;
        }
        let Some((trial, (c, hn, gn))) = accepted else {
            break;
        };
        let decrease = cost - c;
        (state, cost, h, g) = (trial, c, hn, gn);
        if decrease <= ONLINE_COST_TOLERANCE {
            break;
        }
    }
    Some((state, h, steps))
}
