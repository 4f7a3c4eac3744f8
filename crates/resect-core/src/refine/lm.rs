//! The Levenberg-Marquardt (and Gauss-Newton) minimization every pose refinement shares, on a 6-dof pose under a
//! left rotation-vector increment.
//!
//! K. Levenberg, "A method for the solution of certain non-linear problems in least squares", Quart. Appl.
//! Math. 2(2), 1944; D. W. Marquardt, "An algorithm for least-squares estimation of nonlinear parameters",
//! SIAM J. Appl. Math. 11(2), 1963. The damping update is the one of H. B. Nielsen, "Damping parameter in
//! Marquardt's method", IMM-REP-1999-05 (also Madsen, Nielsen & Tingleff, "Methods for non-linear least squares
//! problems", 2004, Alg. 3.16): on success `lambda *= max(1/3, 1 - (2 rho - 1)^3)`, on failure `lambda *= nu`,
//! `nu *= 2`, with the Marquardt scaling `A + lambda diag(A)`. The iteration loop allocates nothing.
//!
//! The loop is generic over what it moves ([`Manifold`]: a pose, or a pose with intrinsics or a scale) and the
//! dimension `D` of its increments; a pose is the default (`D = 6`).

use crate::geometry::spd::Ldlt;
use crate::pose::{matrix_from_rvec, Pose};
use nalgebra::{Matrix2x6, Matrix6, SMatrix, SVector, Vector2, Vector3, Vector6};
use wide::f64x2;

/// Damping beyond which a failed step ends the refinement (no decrease is possible at this precision).
const MAX_LAMBDA: f64 = 1e16;
/// Below this damping (relative to the diagonal) the damped step is close enough to the Gauss-Newton one for its
/// predicted decrease to stand for the decrease the step would give.
const LIGHT_DAMPING: f64 = 1e-2;
/// Gauss-Newton halves a step at most this many times before it gives up.
const MAX_HALVINGS: usize = 30;

/// Options of the Levenberg-Marquardt refinement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LmOptions {
    /// The cap on linearized steps (accepted or rejected). Default 100.
    pub max_iterations: usize,
    /// Stop when every column of the Jacobian is orthogonal to the residual vector to this cosine,
    /// `max_k |J_k . r| / (|J_k| |r|)` (MINPACK's gtol). Default 1e-10.
    pub gradient_tolerance: f64,
    /// Stop when the step is below `step_tolerance (1 + |t'|)`, with `t'` the translation of the centred,
    /// unit-scaled scene (rotation in radians). Default 1e-12.
    pub step_tolerance: f64,
    /// Stop when an accepted step lowers the cost by less than this fraction. Default 1e-12.
    pub relative_cost_tolerance: f64,
    /// The initial damping, relative to the diagonal of the normal matrix (Marquardt scaling). Default 1e-3.
    pub initial_lambda: f64,
}

impl Default for LmOptions {
    fn default() -> Self {
        Self {
            max_iterations: 100,
            gradient_tolerance: 1e-10,
            step_tolerance: 1e-12,
            relative_cost_tolerance: 1e-12,
            initial_lambda: 1e-3,
        }
    }
}

/// Why the refinement stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Termination {
    /// The residuals are zero or orthogonal to the Jacobian (`gradient_tolerance`).
    GradientTolerance,
    /// The step fell below `step_tolerance`.
    StepTolerance,
    /// The relative decrease of the cost fell below `relative_cost_tolerance`.
    CostTolerance,
    /// `max_iterations` steps were taken.
    MaxIterations,
    /// The damping grew past its limit without any decrease of the cost.
    NoProgress,
    /// The input was unusable: mismatched lengths, no points, or a non-finite cost at the start.
    InvalidInput,
    /// No point is in front of the camera (or in its valid domain) at the pose: there is nothing to minimize
    /// (a start on the wrong side of the points, or a camera -> world pose given as world -> camera).
    NothingImaged,
}

impl Termination {
    /// Why the refinement stopped, in words (for a warning on a pose that did not converge).
    pub fn describe(self) -> &'static str {
        match self {
            Self::GradientTolerance => "the gradient vanished",
            Self::StepTolerance => "the step became negligible",
            Self::CostTolerance => "the cost stopped decreasing",
            Self::MaxIterations => "it reached max_iterations before converging",
            Self::NoProgress => "no step lowered the cost (a flat or ill-conditioned problem)",
            Self::InvalidInput => "the input was unusable (no points, or a non-finite cost at the start)",
            Self::NothingImaged => {
                "no point is in front of the camera at the pose (a camera -> world pose given as world -> camera?)"
            }
        }
    }

    /// Whether this termination means the refinement reached a minimum.
    pub fn is_converged(self) -> bool {
        matches!(
            self,
            Self::GradientTolerance | Self::StepTolerance | Self::CostTolerance
        )
    }
}

/// The cost `0.5 sum r^2`, the normal matrix `J^T J` and the gradient `J^T r` at a pose.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Linearization<const D: usize = 6> {
    pub(crate) cost: f64,
    pub(crate) normal: SMatrix<f64, D, D>,
    pub(crate) gradient: SVector<f64, D>,
    /// Every residual had its Jacobian (no point behind the camera or outside the model's domain).
    pub(crate) complete: bool,
}

impl<const D: usize> Linearization<D> {
    /// A linearization whose completeness is not tracked (reported complete).
    pub(crate) fn untracked(
        (cost, normal, gradient): (f64, SMatrix<f64, D, D>, SVector<f64, D>),
    ) -> Self {
        Self {
            cost,
            normal,
            gradient,
            complete: true,
        }
    }
}

/// The upper triangle of `J^T J` (21 entries, row by row) and `J^T r`, summed over points. The two rows of a point
/// are the two lanes of a packed pair (`u_c u_d` beside `v_c v_d`, one SSE2 multiply and add per entry); the lanes
/// are added at the end.
#[derive(Clone, Copy)]
pub(crate) struct NormalSums {
    upper: [f64x2; 21],
    gradient: [f64x2; 6],
}

impl NormalSums {
    pub(crate) fn new() -> Self {
        Self {
            upper: [f64x2::ZERO; 21],
            gradient: [f64x2::ZERO; 6],
        }
    }

    /// Add the two rows of one point.
    #[inline(always)]
    pub(crate) fn add(&mut self, j: &Matrix2x6<f64>, r: &Vector2<f64>) {
        let rows: [f64x2; 6] = std::array::from_fn(|c| f64x2::new([j[(0, c)], j[(1, c)]]));
        let r = f64x2::new([r[0], r[1]]);
        let mut idx = 0;
        for c in 0..6 {
            self.gradient[c] += rows[c] * r;
            for d in c..6 {
                self.upper[idx] += rows[c] * rows[d];
                idx += 1;
            }
        }
    }

    /// `(J^T J, J^T r)`.
    pub(crate) fn matrices(&self) -> (Matrix6<f64>, Vector6<f64>) {
        let mut a = Matrix6::zeros();
        let mut idx = 0;
        for c in 0..6 {
            for d in c..6 {
                let sum = self.upper[idx].reduce_add();
                a[(c, d)] = sum;
                a[(d, c)] = sum;
                idx += 1;
            }
        }
        let g = Vector6::from_fn(|c, _| self.gradient[c].reduce_add());
        (a, g)
    }
}

/// The pose after the step `(w, dt)`.
/// What the minimization moves: a state and its increments of dimension `D`.
pub(crate) trait Manifold<const D: usize>: Copy {
    /// The state moved by `step`.
    fn stepped(&self, step: &SVector<f64, D>) -> Self;
    /// The size a step is negligible against (`step_tolerance (1 + size)`).
    fn size(&self) -> f64;
}

impl Manifold<6> for Pose {
    fn stepped(&self, step: &Vector6<f64>) -> Self {
        apply_step(self, step)
    }

    fn size(&self) -> f64 {
        self.translation.norm()
    }
}

/// A pose whose attitude turns only about a fixed axis of the camera frame (gravity known exactly): increments
/// (angle about the axis, translation).
#[derive(Debug, Clone, Copy)]
pub(crate) struct AboutAxis {
    pub(crate) pose: Pose,
    /// Unit axis in the camera frame.
    pub(crate) axis: Vector3<f64>,
}

impl Manifold<4> for AboutAxis {
    fn stepped(&self, step: &SVector<f64, 4>) -> Self {
        let full = Vector6::new(
            self.axis.x * step[0],
            self.axis.y * step[0],
            self.axis.z * step[0],
            step[1],
            step[2],
            step[3],
        );
        Self {
            pose: apply_step(&self.pose, &full),
            axis: self.axis,
        }
    }

    fn size(&self) -> f64 {
        self.pose.translation.norm()
    }
}

/// The pose's linearization restricted to turns about `axis`: `B^T A B`, `B^T g` with `B` taking (angle,
/// translation) to the pose's increments.
pub(crate) fn restricted_to_axis(at: &Linearization, axis: &Vector3<f64>) -> Linearization<4> {
    let mut b = SMatrix::<f64, 6, 4>::zeros();
    b.fixed_view_mut::<3, 1>(0, 0).copy_from(axis);
    b.fixed_view_mut::<3, 3>(3, 1)
        .copy_from(&nalgebra::Matrix3::identity());
    Linearization {
        cost: at.cost,
        normal: b.transpose() * at.normal * b,
        gradient: b.transpose() * at.gradient,
        complete: at.complete,
    }
}

pub(crate) fn apply_step(pose: &Pose, step: &Vector6<f64>) -> Pose {
    let w = Vector3::new(step[0], step[1], step[2]);
    let dt = Vector3::new(step[3], step[4], step[5]);
    Pose::new(matrix_from_rvec(&w) * pose.rotation, pose.translation + dt)
}

/// MINPACK's gtol test: the largest cosine between a Jacobian column and the residual vector.
fn gradient_cosine<const D: usize>(a: &SMatrix<f64, D, D>, g: &SVector<f64, D>, cost: f64) -> f64 {
    let rnorm = (2.0 * cost).sqrt();
    (0..D)
        .map(|k| {
            let jn = a[(k, k)].sqrt();
            if jn > 0.0 {
                g[k].abs() / (jn * rnorm)
            } else {
                0.0
            }
        })
        .fold(0.0, f64::max)
}

/// The minimization every pose refinement shares: Levenberg-Marquardt (`damped`, Nielsen's update of the damping
/// with Marquardt's diagonal scaling) or Gauss-Newton with step halving (`!damped`), on a 6-dof pose under the
/// left rotation increment of [`apply_step`]. `linearize` gives the cost `0.5 sum r^2`, `J^T J` and `J^T r` (the
/// damped iteration linearizes every trial); `cost_at` the cost alone (the halvings of Gauss-Newton). `None` when
/// the cost at the start is not finite; else the [`Minimum`]: the pose reached, the steps taken, why it stopped
/// and the linearization there.
///
/// With `final_step`, the damped iteration stops as soon as its next correction would leave a negligible
/// decrease, and every stop on the cost or the gradient (light damping, every point with its Jacobian) applies
/// the last Gauss-Newton correction without a pass over the points to verify it, as a classical adjustment
/// applies its last correction. The decrease left after the step is estimated from the observed rate: with `d_k`
/// the predicted decrease of step `k` relative to the cost, the next is taken as `d_k * (d_k / d_(k-1))` (exact
/// for linear convergence, an overestimate for the quadratic convergence near a small-residual minimum). The
/// linearization returned is then the one before the step ([`Minimum::corrected`]); the caller evaluates the cost
/// at the pose and keeps the one before when the step raised it.
pub(crate) fn minimize_pose<L, C>(
    start: Pose,
    options: &LmOptions,
    damped: bool,
    final_step: bool,
    linearize: L,
    cost_at: C,
) -> Option<Minimum>
where
    L: Fn(&Pose) -> Linearization,
    C: Fn(&Pose) -> f64,
{
    minimize(start, options, damped, final_step, linearize, cost_at)
}

/// [`minimize_pose`] on any [`Manifold`] state.
pub(crate) fn minimize<S, const D: usize, L, C>(
    start: S,
    options: &LmOptions,
    damped: bool,
    final_step: bool,
    linearize: L,
    cost_at: C,
) -> Option<Minimum<S, D>>
where
    S: Manifold<D>,
    L: Fn(&S) -> Linearization<D>,
    C: Fn(&S) -> f64,
{
    let at = linearize(&start);
    if !at.cost.is_finite() {
        return None;
    }
    match damped {
        true => levenberg_marquardt(start, at, options, final_step, &linearize, |_, _, _| false),
        false => Some(gauss_newton(start, at, options, &linearize, &cost_at)),
    }
}

/// The damped [`minimize_pose`] (with its unverified last correction) that gives up as soon as
/// `abandon(pose, cost, iterations)` holds after an accepted step: `None` then, or when the cost at the start is
/// not finite. A caller that knows where a refinement is going (next to a minimum found from another start)
/// saves the steps left.
pub(crate) fn minimize_pose_until<L, A>(
    start: Pose,
    options: &LmOptions,
    linearize: L,
    abandon: A,
) -> Option<Minimum>
where
    L: Fn(&Pose) -> Linearization,
    A: Fn(&Pose, f64, usize) -> bool,
{
    let at = linearize(&start);
    if !at.cost.is_finite() {
        return None;
    }
    levenberg_marquardt(start, at, options, true, &linearize, abandon)
}

/// Why to stop before solving another step at `at`: a zero cost or a gradient within tolerance, the iteration
/// limit, or a normal matrix without a positive diagonal. Else the step is counted in `iterations` and the largest
/// diagonal entry returned.
fn stop_before_step<const D: usize>(
    at: &Linearization<D>,
    iterations: &mut usize,
    options: &LmOptions,
) -> std::result::Result<f64, Termination> {
    if at.cost == 0.0
        || gradient_cosine(&at.normal, &at.gradient, at.cost) <= options.gradient_tolerance
    {
        return Err(Termination::GradientTolerance);
    }
    if *iterations >= options.max_iterations {
        return Err(Termination::MaxIterations);
    }
    *iterations += 1;
    let max_diag = (0..D).map(|k| at.normal[(k, k)]).fold(0.0, f64::max);
    if max_diag.is_nan() || max_diag <= 0.0 {
        return Err(Termination::NoProgress);
    }
    Ok(max_diag)
}

/// A step too small to move the pose (relative to its translation).
fn negligible_step<S: Manifold<D>, const D: usize>(
    step: &SVector<f64, D>,
    state: &S,
    options: &LmOptions,
) -> bool {
    step.norm() <= options.step_tolerance * (1.0 + state.size())
}

/// Gauss-Newton from `pose` (linearized at `at`): the full step, halved until the cost decreases.
fn gauss_newton<S, const D: usize, L, C>(
    mut pose: S,
    mut at: Linearization<D>,
    options: &LmOptions,
    linearize: &L,
    cost_at: &C,
) -> Minimum<S, D>
where
    S: Manifold<D>,
    L: Fn(&S) -> Linearization<D>,
    C: Fn(&S) -> f64,
{
    let mut iterations = 0;
    let termination = loop {
        let max_diag = match stop_before_step(&at, &mut iterations, options) {
            Ok(max_diag) => max_diag,
            Err(stop) => break stop,
        };
        let Some(chol) = Ldlt::new(&ridged(&at.normal, 1e-14, max_diag)) else {
            break Termination::NoProgress;
        };
        let step = chol.solve(&(-at.gradient));
        if negligible_step(&step, &pose, options) {
            break Termination::StepTolerance;
        }
        let Some(trial) = halved_step(&pose, &step, at.cost, cost_at) else {
            break Termination::NoProgress;
        };
        let previous = at.cost;
        pose = trial;
        at = linearize(&pose);
        if previous - at.cost <= options.relative_cost_tolerance * previous {
            break Termination::CostTolerance;
        }
    };
    Minimum {
        pose,
        iterations,
        termination,
        at,
        corrected: None,
    }
}

/// Levenberg-Marquardt from `pose` (linearized at `at`), with the unverified last correction of `final_step`;
/// `None` when `abandon(state, cost, iterations)` holds after an accepted step.
fn levenberg_marquardt<S, const D: usize, L, A>(
    mut pose: S,
    mut at: Linearization<D>,
    options: &LmOptions,
    final_step: bool,
    linearize: &L,
    abandon: A,
) -> Option<Minimum<S, D>>
where
    S: Manifold<D>,
    L: Fn(&S) -> Linearization<D>,
    A: Fn(&S, f64, usize) -> bool,
{
    let mut lambda = options.initial_lambda.max(0.0);
    let mut nu = 2.0;
    let mut iterations = 0;
    let mut corrected = None;
    let mut previous_predicted = f64::NAN; // no rate before the second step
    let termination = loop {
        let max_diag = match stop_before_step(&at, &mut iterations, options) {
            Ok(max_diag) => max_diag,
            Err(stop) => break stop,
        };
        let Some(chol) = Ldlt::new(&ridged(&at.normal, lambda, max_diag)) else {
            match raised_damping(lambda, nu) {
                Some(raised) => (lambda, nu) = raised,
                None => break Termination::NoProgress,
            }
            continue;
        };
        let (cost, a, g) = (at.cost, at.normal, at.gradient);
        let step = chol.solve(&(-g));
        if negligible_step(&step, &pose, options) {
            break Termination::StepTolerance;
        }
        // The decrease the linear model predicts for this step; when the damping is light and it is below the
        // cost tolerance, the minimum is reached to that tolerance without a pass over the points to try it.
        let predicted = -(g.dot(&step) + 0.5 * step.dot(&(a * step)));
        let relative = predicted / cost;
        let next = relative * (relative / previous_predicted);
        previous_predicted = relative;
        if lambda < LIGHT_DAMPING
            && ((final_step && next <= options.relative_cost_tolerance)
                || predicted <= options.relative_cost_tolerance * cost)
        {
            break Termination::CostTolerance;
        }
        // The trial is linearized at once (one pass over the points instead of a cost pass and, on success, a
        // linearization pass); a rejected trial's normal matrix is dropped.
        let trial = pose.stepped(&step);
        let trial_at = linearize(&trial);
        if trial_at.cost.is_finite() && trial_at.cost < cost {
            let decrease = cost - trial_at.cost;
            pose = trial;
            at = trial_at;
            lambda = nielsen_damping(lambda, decrease, predicted);
            nu = 2.0;
            if decrease <= options.relative_cost_tolerance * cost {
                break Termination::CostTolerance;
            }
            if abandon(&pose, at.cost, iterations) {
                return None;
            }
        } else {
            match raised_damping(lambda, nu) {
                Some(raised) => (lambda, nu) = raised,
                None => break Termination::NoProgress,
            }
        }
    };
    // The last correction from the linearization at hand, unverified: the pose is then the minimum to rounding
    // wherever the tolerances stopped the iteration, so starts that reach one minimum give one pose.
    let stopped_near = matches!(
        termination,
        Termination::GradientTolerance | Termination::CostTolerance
    );
    if final_step && stopped_near && lambda < LIGHT_DAMPING && at.cost > 0.0 && at.complete {
        if let Some(next) = newton_corrected(&pose, &at) {
            corrected = Some(pose);
            pose = next;
        }
    }
    Some(Minimum {
        pose,
        iterations,
        termination,
        at,
        corrected,
    })
}

/// Up to `steps` Newton steps from `start` without damping or a line search, each kept while the cost stays
/// within rounding of the one before: a converged pose taken on to its minimum, where a test on the cost can no
/// longer tell a step from rounding (none when a point has no Jacobian there, e.g. behind the camera). `None`
/// when the cost at the start is not finite. The last step is applied unverified; the linearization returned is
/// then the one at the pose before it ([`Minimum::corrected`]).
pub(crate) fn newton_polish<S, const D: usize, L>(
    start: S,
    steps: usize,
    linearize: L,
) -> Option<Minimum<S, D>>
where
    S: Manifold<D>,
    L: Fn(&S) -> Linearization<D>,
{
    let mut at = linearize(&start);
    if !at.cost.is_finite() {
        return None;
    }
    let (mut pose, mut iterations) = (start, 0);
    let mut corrected = None;
    while iterations < steps && at.cost > 0.0 && at.complete {
        let Some(step) = newton_step(&at) else {
            break;
        };
        if step.norm() <= 1e-14 * (1.0 + pose.size()) {
            break;
        }
        let next = pose.stepped(&step);
        iterations += 1;
        if iterations == steps {
            corrected = Some(pose);
            pose = next;
            break;
        }
        let next_at = linearize(&next);
        let kept = next_at.cost <= at.cost * (1.0 + 1e-12);
        if !kept {
            break;
        }
        (pose, at) = (next, next_at);
    }
    Some(Minimum {
        pose,
        iterations,
        termination: Termination::StepTolerance,
        at,
        corrected,
    })
}

/// `pose` moved by the undamped Gauss-Newton step of the linearization `at` there; `None` when its normal matrix
/// does not factor.
fn newton_corrected<S: Manifold<D>, const D: usize>(pose: &S, at: &Linearization<D>) -> Option<S> {
    newton_step(at).map(|step| pose.stepped(&step))
}

/// The undamped Gauss-Newton step of the linearization `at`; `None` when its normal matrix does not factor or
/// the step is not finite.
fn newton_step<const D: usize>(at: &Linearization<D>) -> Option<SVector<f64, D>> {
    Ldlt::new(&at.normal)
        .map(|c| c.solve(&(-at.gradient)))
        .filter(|step| step.iter().all(|v| v.is_finite()))
}

/// `a` with `ridge` times its diagonal (each entry floored at 1e-12 of the largest, `max_diag`) added to the
/// diagonal: Marquardt's scaled damping.
fn ridged<const D: usize>(a: &SMatrix<f64, D, D>, ridge: f64, max_diag: f64) -> SMatrix<f64, D, D> {
    let mut m = *a;
    for k in 0..D {
        m[(k, k)] += ridge * a[(k, k)].max(1e-12 * max_diag);
    }
    m
}

/// The damping and its growth factor after a rejected step or a failed factorization; `None` once the damping
/// would exceed `MAX_LAMBDA`.
fn raised_damping(lambda: f64, nu: f64) -> Option<(f64, f64)> {
    let raised = if lambda > 0.0 { lambda * nu } else { 1e-12 };
    (raised <= MAX_LAMBDA).then_some((raised, nu * 2.0))
}

/// Nielsen's update of the damping after an accepted step, from the ratio of the actual to the predicted decrease.
fn nielsen_damping(lambda: f64, decrease: f64, predicted: f64) -> f64 {
    let rho = if predicted > 0.0 {
        decrease / predicted
    } else {
        1.0
    };
    lambda * (1.0 - (2.0 * rho - 1.0).powi(3)).max(1.0 / 3.0)
}

/// Gauss-Newton's full `step` from `pose`, halved (at most `MAX_HALVINGS` times) until the cost falls below
/// `cost`; `None` when it never does.
fn halved_step<S: Manifold<D>, const D: usize, C: Fn(&S) -> f64>(
    pose: &S,
    step: &SVector<f64, D>,
    cost: f64,
    cost_at: &C,
) -> Option<S> {
    let mut scale = 1.0;
    for _ in 0..=MAX_HALVINGS {
        let trial = pose.stepped(&(step * scale));
        let c = cost_at(&trial);
        if c.is_finite() && c < cost {
            return Some(trial);
        }
        scale *= 0.5;
    }
    None
}

/// Where [`minimize_pose`] stopped: the pose, the steps solved, why it stopped, and the linearization at the pose
/// (at [`Minimum::corrected`] when that is set).
pub(crate) struct Minimum<S = Pose, const D: usize = 6> {
    pub(crate) pose: S,
    pub(crate) iterations: usize,
    pub(crate) termination: Termination,
    pub(crate) at: Linearization<D>,
    /// The state before a last correction applied unverified (`final_step`), where `at` was computed.
    pub(crate) corrected: Option<S>,
}
