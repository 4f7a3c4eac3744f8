//! The joint refinement of a whole sequence: every frame's state (pose and rates) at once, on every frame's image
//! residuals and the motion model's transition residuals ([`super::motion::transition`]), by Levenberg-Marquardt
//! on the block-tridiagonal normal equations; then each state's marginal covariance, the fixed-interval
//! smoother's (Rauch, Tung & Striebel, AIAA Journal 3(8), 1965), from the same equations.

use super::frames::FrameProblem;
use super::motion::{grouped_gram, transition, Matrix12, ProcessNoise, State, Tangent};
use crate::geometry::block_tridiagonal::{BlockTridiagonal, Factored};
use crate::refine::Termination;
use nalgebra::Matrix6;

/// Which marginal covariances a refinement returns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Marginals {
    /// Every frame's.
    All,
    /// One frame's (the others are zero).
    At(usize),
}

/// How tightly and with which covariances a sequence is refined.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SmoothOptions {
    /// The relative decrease of the cost below which the refinement has converged.
    pub cost_tolerance: f64,
    /// The decrease of the cost (a negative log-likelihood: 1e-6 is a step of about 1e-3 standard deviations)
    /// below which it has converged too.
    pub absolute_tolerance: f64,
    /// The covariances wanted.
    pub marginals: Marginals,
    /// The expected motion energy ([`Smoothed::motion_energy`]) over the transitions from this frame on.
    pub energy_from: Option<usize>,
}

/// The smoothed states, their pose covariances and how the refinement ended.
pub struct Smoothed {
    /// One state per frame (normalized frame).
    pub states: Vec<State>,
    /// The covariance of each state's `(dtheta, dC)` (those asked for).
    pub covariances: Vec<Matrix6<f64>>,
    /// The whole state's covariance of the frame asked for by [`Marginals::At`].
    pub state_covariance: Option<Matrix12>,
    /// Steps solved.
    pub iterations: usize,
    /// Why it stopped.
    pub termination: Termination,
    /// The expected squared whitened motion residual per dimension, of the rotation and of the position
    /// (`E[|z_g|^2] / 6` under the smoother's posterior, averaged over the transitions asked for): 1 when the
    /// process noise fits the motion; the expectation-maximization update of the process noise multiplies its
    /// variance by it (Shumway & Stoffer, J. Time Series Analysis 3(4), 1982).
    pub motion_energy: Option<[f64; 2]>,
}

/// The most Levenberg-Marquardt steps of a sequence.
const MAX_STEPS: usize = 100;
/// A diagonal added to the rates of the first frame, against a sequence too short to determine them (relative to
/// the largest diagonal entry).
const RATE_FLOOR: f64 = 1e-12;

/// The total cost `sum c_k / sigma^2 + 0.5 sum |z|^2` and its normal equations; `None` where a frame's pose
/// has no Jacobian at some point or the cost is not finite.
fn evaluate(
    frames: &[FrameProblem],
    states: &[State],
    sigma: f64,
    noise: &ProcessNoise,
) -> Option<(f64, BlockTridiagonal<12>, Vec<Tangent>)> {
    let n = frames.len();
    let w = 1.0 / (sigma * sigma);
    let mut system = BlockTridiagonal::<12>::zeros(n);
    let mut gradient = vec![Tangent::zeros(); n];
    let mut total = 0.0;
    for (k, (f, s)) in frames.iter().zip(states).enumerate() {
        let (cost, normal, g) = f.linearized(&s.pose())?;
        total += cost * w;
        let mut block = system.diagonal[k].fixed_view_mut::<6, 6>(0, 0);
        block += normal * w;
        let mut gk = gradient[k].fixed_rows_mut::<6>(0);
        gk += g * w;
    }
    for k in 0..n.saturating_sub(1) {
        let dt = frames[k + 1].time - frames[k].time;
        let (z, ja, jb) = transition(&states[k], &states[k + 1], dt, noise);
        total += 0.5 * z.norm_squared();
        system.diagonal[k] += grouped_gram(&ja, &ja);
        system.diagonal[k + 1] += grouped_gram(&jb, &jb);
        system.upper[k] += grouped_gram(&ja, &jb);
        gradient[k] += ja.transpose() * z;
        gradient[k + 1] += jb.transpose() * z;
    }
    total.is_finite().then_some((total, system, gradient))
}

/// The elimination of the system with the floor on the first frame's rates and Marquardt's damping
/// `lambda diag(A)`.
fn factor_damped(system: &BlockTridiagonal<12>, lambda: f64) -> Option<Factored<'_, 12>> {
    let largest = system
        .diagonal
        .iter()
        .map(|d| d.diagonal().max())
        .fold(0.0_f64, f64::max)
        .max(f64::MIN_POSITIVE);
    system.factor_shifted(|k, d| {
        let mut out = *d;
        for i in 0..12 {
            out[(i, i)] += lambda * d[(i, i)].max(largest * 1e-12);
        }
        if k == 0 {
            for i in 6..12 {
                out[(i, i)] += largest * RATE_FLOOR;
            }
        }
        out
    })
}

/// Levenberg-Marquardt from `start` (one state per frame), then the marginal covariances.
pub fn smooth(
    frames: &[FrameProblem],
    start: Vec<State>,
    sigma: f64,
    noise: &ProcessNoise,
    options: &SmoothOptions,
) -> Option<Smoothed> {
    let small = |decrease: f64, cost: f64| {
        decrease <= options.cost_tolerance * cost.max(1.0) || decrease <= options.absolute_tolerance
    };
    let mut states = start;
    let (mut cost, mut system, mut gradient) = evaluate(frames, &states, sigma, noise)?;
    let (mut lambda, mut nu) = (1e-4, 2.0);
    let mut termination = Termination::MaxIterations;
    let mut iterations = 0;
    while iterations < MAX_STEPS {
        iterations += 1;
        let Some(factor) = factor_damped(&system, lambda) else {
            lambda *= nu;
            nu *= 2.0;
            continue;
        };
        let rhs: Vec<Tangent> = gradient.iter().map(|g| -g).collect();
        let step = factor.solve(&rhs);
        let trial: Vec<State> = states.iter().zip(&step).map(|(s, d)| s.moved(d)).collect();
        // the decrease the linearization predicts, -g^T d / 2 for a Gauss-Newton step
        let predicted: f64 = -0.5
            * step
                .iter()
                .zip(&gradient)
                .map(|(d, g)| d.dot(g))
                .sum::<f64>();
        let accepted = evaluate(frames, &trial, sigma, noise).filter(|(c, _, _)| *c < cost);
        match accepted {
            Some((c, sys, g)) => {
                let decrease = cost - c;
                states = trial;
                (cost, system, gradient) = (c, sys, g);
                lambda = (lambda / 3.0).max(1e-12);
                nu = 2.0;
                if small(decrease, cost) || small(predicted, cost) {
                    termination = Termination::CostTolerance;
                    break;
                }
            }
            None => {
                if small(predicted, cost) {
                    termination = Termination::GradientTolerance;
                    break;
                }
                lambda *= nu;
                nu *= 2.0;
            }
        }
    }
    let factor = factor_damped(&system, 0.0)?;
    let pose_block = |c: &Matrix12| c.fixed_view::<6, 6>(0, 0).into_owned();
    let (covariances, state_covariance) = match options.marginals {
        Marginals::All => (
            factor.inverse_diagonal().iter().map(pose_block).collect(),
            None,
        ),
        Marginals::At(k) => {
            let mut all = vec![Matrix6::zeros(); states.len()];
            let whole = factor.inverse_diagonal_at(k);
            all[k] = pose_block(&whole);
            (all, Some(whole))
        }
    };
    let motion_energy = options
        .energy_from
        .filter(|&from| from + 1 < states.len())
        .map(|from| {
            expected_energy(
                frames,
                &states,
                &factor.inverse_blocks_from(from),
                from,
                noise,
            )
        });
    Some(Smoothed {
        states,
        covariances,
        state_covariance,
        iterations,
        termination,
        motion_energy,
    })
}

/// [`Smoothed::motion_energy`] from the inverse's blocks of the transitions `from..`.
fn expected_energy(
    frames: &[FrameProblem],
    states: &[State],
    blocks: &[(Matrix12, Option<Matrix12>)],
    from: usize,
    noise: &ProcessNoise,
) -> [f64; 2] {
    let mut sums = [0.0; 2];
    let mut count = 0usize;
    for j in 0..blocks.len() - 1 {
        let k = from + j;
        let dt = frames[k + 1].time - frames[k].time;
        let (z, ja, jb) = transition(&states[k], &states[k + 1], dt, noise);
        let (saa, sab) = (&blocks[j].0, blocks[j].1.as_ref().unwrap_or(&blocks[j].0));
        let sbb = &blocks[j + 1].0;
        // E[z z^T] = z z^T + Ja Saa Ja^T + Jb Sbb Jb^T + Ja Sab Jb^T + (Ja Sab Jb^T)^T
        let cross = ja * sab * jb.transpose();
        let spread =
            ja * saa * ja.transpose() + jb * sbb * jb.transpose() + cross + cross.transpose();
        for (g, offset) in [(0usize, 0usize), (1, 3)] {
            for i in [
                offset,
                offset + 1,
                offset + 2,
                offset + 6,
                offset + 7,
                offset + 8,
            ] {
                sums[g] += z[i] * z[i] + spread[(i, i)];
            }
        }
        count += 1;
    }
    sums.map(|s| s / (6.0 * count.max(1) as f64))
}
