//! The online tracker: a causal filter over the motion model of [`super::motion`], with a few hypotheses. Each
//! frame's update of a hypothesis is the maximum a posteriori state given its prediction (an iterated extended
//! Kalman filter update, Bell & Cathey, IEEE Trans. Automatic Control 38(2), 1993), started from every local
//! minimum of the frame and from the prediction. Because the mirror minimum of a planar target moves smoothly
//! too, one filter would follow whichever branch it met first; the tracker keeps the best few distinct
//! hypotheses with their accumulated negative log-likelihood (the Laplace approximation of each frame's
//! predictive density) and reports the best: a causal form of the Viterbi choice (multiple-hypothesis tracking,
//! Reid, IEEE Trans. Automatic Control 24(6), 1979).

use super::frames::{Candidate, Found, FrameInput, FrameProblem};
use super::motion::{process_covariance, Matrix12, State, Tangent};
use super::{frame_error, normalized_noise, undecided, FrameError, SequenceOptions, PATH_ONLINE};
use crate::error::Error;
use crate::estimate::verdict::is_explained_by_noise;
use crate::estimate::Solution;
use crate::geometry::frame::{Frame, MEAN_DISTANCE};
use crate::pose::rotation_angle;
use crate::refine::Termination;
use nalgebra::{Cholesky, Vector3};

/// The standard deviation of the rates before any motion is seen: radians per unit of time, and normalized
/// units (a scene of mean radius sqrt 3) per unit of time.
const UNKNOWN_ANGULAR_RATE: f64 = 3.0;
const UNKNOWN_RATE: f64 = 30.0;
/// The most Gauss-Newton steps of one update.
const MAX_STEPS: usize = 30;
/// The relative decrease below which an update has converged.
const COST_TOLERANCE: f64 = 1e-12;
/// Two hypotheses are one when their attitudes are this close (radians) and their centres this close (relative
/// to the camera distance).
const SAME_STATE_RAD: f64 = 1e-3;
const SAME_CENTRE: f64 = 1e-3;
/// The hypotheses kept.
const HYPOTHESES: usize = 4;

/// The tracker's belief: the state, its covariance and the time.
#[derive(Debug, Clone)]
struct Belief {
    state: State,
    covariance: Matrix12,
    time: f64,
}

/// One hypothesis: a belief and the negative log-likelihood of the frames under it.
#[derive(Debug, Clone)]
struct Hypothesis {
    belief: Belief,
    cost: f64,
}

/// A causal pose tracker over frames given one at a time.
pub struct Tracker {
    options: SequenceOptions,
    frame: Option<Frame>,
    hypotheses: Vec<Hypothesis>,
    /// `sum r^2 / sigma_unit^2` and the degrees of freedom of the frames seen, for the noise when none is given.
    pooled: (f64, usize),
    /// The first interval between frames: the frame interval of the default process noise.
    interval: Option<f64>,
    last_time: Option<f64>,
}

impl Tracker {
    /// A tracker with `options` (checked).
    pub fn new(options: SequenceOptions) -> crate::error::Result<Self> {
        options.validate()?;
        Ok(Self {
            options,
            frame: None,
            hypotheses: Vec::new(),
            pooled: (0.0, 0),
            interval: None,
            last_time: None,
        })
    }

    /// Forget the motion: the next frame starts the track anew.
    pub fn reset(&mut self) {
        self.hypotheses.clear();
    }

    /// The pose of the next frame, or `None` when the frame has no pose of its own to offer (too few or
    /// degenerate points); the hypotheses then wait for the next frame.
    pub fn update(
        &mut self,
        index: usize,
        input: &FrameInput<'_>,
    ) -> Result<Option<Solution>, FrameError> {
        if let Some(last) = self.last_time {
            if !(input.time.is_finite() && input.time > last) {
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
            None => match Frame::normalizing(input.object_points, MEAN_DISTANCE) {
                Some(f) => *self.frame.insert(f),
                None => return Ok(None),
            },
        };
        let problem = match FrameProblem::new(index, input, &self.options, &frame) {
            Ok(p) if !p.candidates.is_empty() => p,
            Ok(_) => return Ok(None),
            Err(e) => return frame_error(index, e).map(|_| None),
        };
        if let Some(last) = self.last_time {
            self.interval.get_or_insert(problem.time - last);
        }
        self.last_time = Some(problem.time);
        let sigma = self.sigma_with(&problem);
        let (children, event) = match self.hypotheses.is_empty() {
            true => (started(&problem, sigma, 0.0), "started"),
            false => self.followed(&problem, &frame, sigma),
        };
        self.hypotheses = distinct_best(children);
        let best = &self.hypotheses[0];
        let gap = self
            .hypotheses
            .get(1)
            .map_or(f64::INFINITY, |h| h.cost - best.cost);
        let found = Found {
            pose: best.belief.state.pose(),
            covariance: best.belief.covariance.fixed_view::<6, 6>(0, 0).into_owned(),
            sigma,
            undecided: undecided(gap, &self.options),
            gap,
            iterations: 0,
            termination: Termination::CostTolerance,
            path: PATH_ONLINE,
            event,
        };
        Ok(Some(problem.report(&found, &frame, &self.options)))
    }

    /// The noise: the given one, else the pooled a-posteriori sigma of the frames' best minima so far.
    fn sigma_with(&mut self, problem: &FrameProblem<'_>) -> f64 {
        if let Some(s) = self.options.solve.noise_sigma {
            return s;
        }
        let dof = (2 * problem.len()).saturating_sub(6);
        if dof > 0 {
            self.pooled.0 += 2.0 * problem.candidates[0].cost;
            self.pooled.1 += dof;
        }
        super::pooled_sigma(self.pooled, problem.is_pixels())
    }

    /// Every hypothesis updated from every start; when even the best disagrees with the frame beyond the noise
    /// (its residuals fail the fit test while the frame's own minimum passes), fresh hypotheses from the frame's
    /// minima join at the best's cost.
    fn followed(
        &self,
        problem: &FrameProblem<'_>,
        frame: &Frame,
        sigma: f64,
    ) -> (Vec<Hypothesis>, &'static str) {
        let mut children: Vec<Hypothesis> = self
            .hypotheses
            .iter()
            .flat_map(|h| self.children_of(h, problem, frame, sigma))
            .collect();
        children.sort_by(|a, b| a.cost.total_cmp(&b.cost));
        let n = problem.len();
        let significance = crate::estimate::auto::FIT_SIGNIFICANCE;
        let fits = |h: &Hypothesis| {
            is_explained_by_noise(problem.cost(&h.belief.state.pose()), n, sigma, significance)
        };
        let own_fits = is_explained_by_noise(problem.candidates[0].cost, n, sigma, significance);
        match children.first() {
            Some(best) if fits(best) || !own_fits => (children, "updated"),
            best => {
                let base = best.map_or(0.0, |b| b.cost);
                children.extend(started(problem, sigma, base));
                (children, "restarted")
            }
        }
    }

    /// The updates of one hypothesis from the frame's minima and from its prediction.
    fn children_of(
        &self,
        h: &Hypothesis,
        problem: &FrameProblem<'_>,
        frame: &Frame,
        sigma: f64,
    ) -> Vec<Hypothesis> {
        let b = &h.belief;
        let dt = problem.time - b.time;
        let noise = normalized_noise(&self.options, frame, self.interval.unwrap_or(dt), problem);
        let predicted = b.state.predicted(dt);
        let f = b.state.prediction_jacobian(dt);
        let covariance = f * b.covariance * f.transpose() + process_covariance(&noise, dt);
        let Some(prior) = Cholesky::new(covariance) else {
            return Vec::new();
        };
        let information = prior.inverse();
        let log_det_prior_information =
            -2.0 * prior.l().diagonal().iter().map(|d| d.ln()).sum::<f64>();
        problem
            .candidates
            .iter()
            .map(|c| State {
                rotation: c.pose.rotation,
                centre: c.pose.center(),
                ..predicted
            })
            .chain(std::iter::once(predicted))
            .filter_map(|s| map_update(problem, s, &predicted, &information, sigma))
            .filter_map(|u| {
                let posterior = Cholesky::new(u.information)?;
                let log_det = 2.0 * posterior.l().diagonal().iter().map(|d| d.ln()).sum::<f64>();
                Some(Hypothesis {
                    belief: Belief {
                        state: u.state,
                        covariance: posterior.inverse(),
                        time: problem.time,
                    },
                    cost: h.cost + u.cost + 0.5 * (log_det - log_det_prior_information),
                })
            })
            .collect()
    }
}

/// Hypotheses started at this frame alone, one per minimum, at `base` plus the minimum's cost over the best's.
fn started(problem: &FrameProblem<'_>, sigma: f64, base: f64) -> Vec<Hypothesis> {
    let best = problem.candidates[0].cost;
    problem
        .candidates
        .iter()
        .map(|c: &Candidate| {
            let mut covariance = Matrix12::zeros();
            covariance
                .fixed_view_mut::<6, 6>(0, 0)
                .copy_from(&super::candidate_covariance(&c.normal, sigma));
            for i in 0..3 {
                covariance[(6 + i, 6 + i)] = UNKNOWN_ANGULAR_RATE * UNKNOWN_ANGULAR_RATE;
                covariance[(9 + i, 9 + i)] = UNKNOWN_RATE * UNKNOWN_RATE;
            }
            Hypothesis {
                belief: Belief {
                    state: State::at(&c.pose, Vector3::zeros(), Vector3::zeros()),
                    covariance,
                    time: problem.time,
                },
                cost: base + (c.cost - best) / (sigma * sigma),
            }
        })
        .collect()
}

/// The best [`HYPOTHESES`] of `children`, one per state.
fn distinct_best(mut children: Vec<Hypothesis>) -> Vec<Hypothesis> {
    children.sort_by(|a, b| a.cost.total_cmp(&b.cost));
    let mut kept: Vec<Hypothesis> = Vec::with_capacity(HYPOTHESES);
    for c in children {
        let same = |k: &Hypothesis| {
            let (a, b) = (&k.belief.state, &c.belief.state);
            rotation_angle(&a.rotation, &b.rotation) < SAME_STATE_RAD
                && (a.centre - b.centre).norm() < SAME_CENTRE * a.centre.norm().max(1.0)
        };
        if !kept.iter().any(same) {
            kept.push(c);
            if kept.len() == HYPOTHESES {
                break;
            }
        }
    }
    kept
}

/// One maximum a posteriori update.
struct Update {
    state: State,
    cost: f64,
    information: Matrix12,
}

/// `c(pose) / sigma^2 + 0.5 d^T I d` with `d = state - predicted` and its Gauss-Newton normal equations.
fn posterior_terms(
    problem: &FrameProblem<'_>,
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

/// Gauss-Newton with step halving from `start` on [`posterior_terms`].
fn map_update(
    problem: &FrameProblem<'_>,
    start: State,
    predicted: &State,
    information: &Matrix12,
    sigma: f64,
) -> Option<Update> {
    let mut state = start;
    let (mut cost, mut h, mut g) = posterior_terms(problem, &state, predicted, information, sigma)?;
    let mut iterations = 0;
    while iterations < MAX_STEPS {
        iterations += 1;
        let Some(ch) = Cholesky::new(h) else {
            return None;
        };
        let mut step = -ch.solve(&g);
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
        if decrease <= COST_TOLERANCE * cost.max(1.0) {
            break;
        }
    }
    Some(Update {
        state,
        cost,
        information: h,
    })
}
