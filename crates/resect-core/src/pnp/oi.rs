//! Orthogonal iteration (OI): C.-P. Lu, G. D. Hager, E. Mjolsness, "Fast and globally convergent pose estimation
//! from video images", IEEE TPAMI 22(6):610-622, 2000.
//!
//! The object-space collinearity error (the paper's eq. 17)
//! `E(R, t) = sum_i |(I - V_i)(R p_i + t)|^2`, with the line-of-sight projection `V_i = b_i b_i^T / (b_i^T b_i)`
//! (eq. 16) of each observation, is minimized by alternating two closed forms:
//! - for a given rotation the optimal translation (eq. 20):
//!   `t(R) = (1/n) (I - (1/n) sum_j V_j)^{-1} sum_i (V_i - I) R p_i`;
//! - for the current estimate, the points projected on their lines of sight `q_i = V_i (R^k p_i + t(R^k))`
//!   (eq. 22) define an absolute orientation problem whose SVD solution is the next rotation (eq. 24-25):
//!   `R^{k+1} = argmin_R sum_i |R p_i + t - q_i|^2` ([`crate::geometry::rigid::fit_rigid`]).
//!
//! The error never increases (the paper's Section 3.2, global convergence); iterations stop when its relative
//! decrease falls below a tolerance, when it reaches the rounding floor, or after a capped number of steps. The
//! start is either a given rotation ([`oi_from`]) or the weak-perspective initialization of the paper's
//! Section 4: the rotation of the absolute orientation between the object points and the image points lifted to
//! the plane `z = 1` (the scaled orthographic model, in which all points share one depth).

use crate::geometry::rigid::fit_rigid;
use crate::pose::{nearest_rotation, Pose};
use crate::report::{Stat, Stats};
use nalgebra::{Matrix3, Vector3};

/// Default cap on the iterations. OI converges linearly, and slowly along the flat valley of a tilted planar
/// target: on noise-free coplanar scenes of the crane paper's simulator it needs up to about 3700 iterations to
/// reach the rounding floor (and more than 500 in about 7 % of them to be within 1e-8 rad), so the cap is set
/// well above that; each iteration costs one 3x3 SVD and O(n).
pub const DEFAULT_MAX_ITERATIONS: usize = 5000;
/// Default tolerance on the relative decrease of the objective between two iterations.
pub const DEFAULT_TOLERANCE: f64 = 1e-12;
/// The objective counts as zero (noise-free data, converged to rounding) below this fraction of the squared
/// camera-frame extent of the points.
const OBJECTIVE_FLOOR: f64 = 1e-28;
/// Bearings with `b_z / |b|` at or below this have no normalized image point (weak-perspective start only).
const MIN_BEARING_Z: f64 = 1e-9;

/// Options of the orthogonal iteration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OiOptions {
    /// Cap on the iterations (default [`DEFAULT_MAX_ITERATIONS`]).
    pub max_iterations: usize,
    /// Stop when the objective decreases by less than this fraction of itself (default [`DEFAULT_TOLERANCE`]).
    pub tolerance: f64,
}

impl Default for OiOptions {
    fn default() -> Self {
        Self {
            max_iterations: DEFAULT_MAX_ITERATIONS,
            tolerance: DEFAULT_TOLERANCE,
        }
    }
}

/// The outcome of one orthogonal iteration run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OiResult {
    /// The final pose.
    pub pose: Pose,
    /// Iterations taken.
    pub iterations: usize,
    /// The object-space error `E(R, t)` of the final pose (eq. 17).
    pub objective: f64,
    /// Whether the tolerance (or the rounding floor) was reached before the cap.
    pub converged: bool,
}

/// The line-of-sight projections of the observations and the factor of the optimal translation.
pub(crate) struct LinesOfSight {
    /// `V_i` (eq. 16).
    pub(crate) projections: Vec<Matrix3<f64>>,
    /// `(1/n) (I - (1/n) sum V_i)^{-1}`, so that `t(R) = factor sum_i (V_i - I) R p_i` (eq. 20).
    pub(crate) factor: Matrix3<f64>,
}

impl LinesOfSight {
    /// `None` when a bearing is zero or not finite, or when all bearings are parallel (`I - F` singular).
    pub(crate) fn new(bearings: &[Vector3<f64>]) -> Option<Self> {
        let n = bearings.len();
        if n == 0 {
            return None;
        }
        let mut projections = Vec::with_capacity(n);
        let mut mean = Matrix3::zeros();
        for b in bearings {
            let nb = b.norm_squared();
            if !(nb.is_finite() && nb > 0.0) {
                return None;
            }
            let v = b * b.transpose() / nb;
            mean += v;
            projections.push(v);
        }
        mean /= n as f64;
        let complement = Matrix3::identity() - mean;
        // The eigenvalues of I - F lie in [0, 1]; its smallest is 0 exactly when all lines of sight coincide.
        let smallest = complement.symmetric_eigenvalues().min();
        if smallest.is_nan() || smallest <= 1e-12 {
            return None;
        }
        let factor = complement.try_inverse()? / n as f64;
        factor.iter().all(|v| v.is_finite()).then_some(Self {
            projections,
            factor,
        })
    }

    /// The optimal translation for a rotation (eq. 20).
    pub(crate) fn translation(&self, r: &Matrix3<f64>, points: &[Vector3<f64>]) -> Vector3<f64> {
        let sum: Vector3<f64> = self
            .projections
            .iter()
            .zip(points)
            .map(|(v, p)| {
                let x = r * p;
                v * x - x
            })
            .sum();
        self.factor * sum
    }

    /// The object-space error (eq. 17).
    pub(crate) fn objective(
        &self,
        r: &Matrix3<f64>,
        t: &Vector3<f64>,
        points: &[Vector3<f64>],
    ) -> f64 {
        self.projections
            .iter()
            .zip(points)
            .map(|(v, p)| {
                let x = r * p + t;
                (x - v * x).norm_squared()
            })
            .sum()
    }
}

/// The weak-perspective start of the paper's Section 4: the rotation of the absolute orientation taking the
/// object points onto their normalized image points `(b_x / b_z, b_y / b_z, 1)` (onto the unit bearings when a
/// bearing has `b_z <= 0`). `None` when the absolute orientation is undetermined (collinear points).
pub fn weak_perspective_rotation(
    points: &[Vector3<f64>],
    bearings: &[Vector3<f64>],
) -> Option<Matrix3<f64>> {
    if points.len() != bearings.len() || points.len() < 3 {
        return None;
    }
    let all_in_front = bearings.iter().all(|b| b.z > MIN_BEARING_Z * b.norm());
    let image: Vec<Vector3<f64>> = bearings
        .iter()
        .map(|b| if all_in_front { b / b.z } else { b.normalize() })
        .collect();
    fit_rigid(points, &image, None).map(|(r, _)| r)
}

/// Orthogonal iteration from the rotation `r0` with the default options: the final pose, the iterations taken
/// and the final object-space error. `None` on degenerate input (fewer than 3 points, parallel bearings, a
/// rank-deficient absolute orientation at the start, non-finite values).
pub fn oi_from(
    points: &[Vector3<f64>],
    bearings: &[Vector3<f64>],
    r0: &Matrix3<f64>,
) -> Option<(Pose, usize, f64)> {
    oi_from_with(points, bearings, r0, &OiOptions::default())
        .map(|r| (r.pose, r.iterations, r.objective))
}

/// Orthogonal iteration from the rotation `r0` (projected onto the rotations if it is not one).
pub fn oi_from_with(
    points: &[Vector3<f64>],
    bearings: &[Vector3<f64>],
    r0: &Matrix3<f64>,
    options: &OiOptions,
) -> Option<OiResult> {
    if points.len() != bearings.len() || points.len() < 3 || !r0.iter().all(|v| v.is_finite()) {
        return None;
    }
    if !points.iter().all(|p| p.iter().all(|v| v.is_finite())) {
        return None;
    }
    let lines = LinesOfSight::new(bearings)?;
    let mut r = nearest_rotation(r0);
    let mut t = lines.translation(&r, points);
    let mut objective = lines.objective(&r, &t, points);
    if !objective.is_finite() {
        return None;
    }
    let extent: f64 = points.iter().map(|p| (r * p + t).norm_squared()).sum();
    let floor = OBJECTIVE_FLOOR * extent.max(f64::MIN_POSITIVE);
    let mut iterations = 0;
    let mut converged = objective <= floor;
    let mut projected = vec![Vector3::zeros(); points.len()];
    while !converged && iterations < options.max_iterations {
        // eq. 22: the current points projected on their lines of sight.
        for ((q, v), p) in projected.iter_mut().zip(&lines.projections).zip(points) {
            *q = v * (r * p + t);
        }
        // eq. 24-25: the absolute orientation step, then the optimal translation (eq. 20).
        let Some((r_next, _)) = fit_rigid(points, &projected, None) else {
            break;
        };
        let t_next = lines.translation(&r_next, points);
        let next = lines.objective(&r_next, &t_next, points);
        iterations += 1;
        if !next.is_finite() || next > objective {
            // An increase is rounding at the minimum: keep the better pose.
            converged = next.is_finite();
            break;
        }
        let decrease = objective - next;
        r = r_next;
        t = t_next;
        objective = next;
        converged = objective <= floor || decrease <= options.tolerance * (objective + decrease);
    }
    Some(OiResult {
        pose: Pose::new(r, t),
        iterations,
        objective,
        converged,
    })
}

/// The OI pose from the weak-perspective start, with its report; `None` on degenerate input.
pub fn oi_with(
    points: &[Vector3<f64>],
    bearings: &[Vector3<f64>],
    options: &OiOptions,
) -> Option<OiResult> {
    let r0 = weak_perspective_rotation(points, bearings)?;
    oi_from_with(points, bearings, &r0, options)
}

/// The OI pose from the weak-perspective start (zero or one pose).
pub fn oi(points: &[Vector3<f64>], bearings: &[Vector3<f64>]) -> Vec<Pose> {
    oi_with(points, bearings, &OiOptions::default())
        .map(|r| r.pose)
        .into_iter()
        .collect()
}

/// The OI pose and its report (`iterations`, `objective`, `converged`), as the entry point reports it.
pub fn solve_reporting(points: &[Vector3<f64>], bearings: &[Vector3<f64>]) -> (Vec<Pose>, Stats) {
    match oi_with(points, bearings, &OiOptions::default()) {
        Some(r) => (vec![r.pose], report(&r)),
        None => (Vec::new(), Vec::new()),
    }
}

/// The stats of one OI run.
pub(crate) fn report(r: &OiResult) -> Stats {
    vec![
        ("iterations", Stat::Count(r.iterations)),
        ("objective", Stat::Value(r.objective)),
        ("converged", Stat::Text(r.converged.to_string())),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pose::rotation_angle;
    use crate::rng::Rng;

    #[test]
    fn the_translation_is_optimal_and_the_truth_is_a_fixed_point() {
        let mut rng = Rng::new(11);
        let pose = Pose::new(rng.rotation(), Vector3::new(0.3, -0.2, 6.0));
        let points: Vec<_> = (0..8)
            .map(|_| Vector3::new(rng.normal(), rng.normal(), rng.normal()))
            .collect();
        let bearings: Vec<_> = points
            .iter()
            .map(|p| pose.transform(p).normalize())
            .collect();
        let lines = LinesOfSight::new(&bearings).unwrap();
        let t = lines.translation(&pose.rotation, &points);
        assert!((t - pose.translation).norm() < 1e-12);
        let (p, iterations, objective) = oi_from(&points, &bearings, &pose.rotation).unwrap();
        assert!(iterations <= 1 && objective < 1e-20);
        assert!(rotation_angle(&p.rotation, &pose.rotation) < 1e-12);
    }

    #[test]
    fn degenerate_input_gives_no_pose() {
        let b = Vector3::new(0.0, 0.0, 1.0);
        let pts: Vec<_> = (0..5).map(|i| Vector3::new(i as f64, 1.0, 0.0)).collect();
        assert!(oi(&pts, &[b; 5]).is_empty(), "parallel bearings");
        assert!(oi(&pts[..2], &[b; 2]).is_empty(), "two points");
        assert!(oi_from(&pts, &[b; 5], &Matrix3::from_element(f64::NAN)).is_none());
    }
}
