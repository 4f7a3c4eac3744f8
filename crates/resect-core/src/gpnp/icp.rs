//! Convergent iterations for the NPnP problem: Algorithm 2 of C.-S. Chen, W.-Y. Chang, "On pose recovery for
//! generalized visual sensors", IEEE TPAMI 26(7), 2004, Section 4.2 (the iterative-closest-point principle of
//! Besl & McKay applied to point-to-line correspondences).
//!
//! From `(R_0, t_0)`: Step 1 transforms the points, `P*_m = R_0 P_m + t_0`; Step 2 takes their closest points on
//! the lines, `P'_m = v v^T (P*_m - c) + c` (eq. 16); Step 3 fits the rigid transform minimizing
//! `E = 1/n sum |R P_m + t - P'_m|^2` by the SVD method of K. S. Arun, T. S. Huang, S. D. Blostein, "Least-squares
//! fitting of two 3-D point sets", IEEE TPAMI 9(5), 1987 ([`crate::geometry::rigid::fit_rigid`]); Step 4 stops when the
//! relative decrease `(E_old - E) / E_old` falls below [`IcpOptions::relative_tolerance`]. Each iteration cannot
//! increase eq. (18), so the iteration converges monotonically to a local minimum. An iteration cap and an exact
//! fit (`E` at the rounding level of the scene's size) also stop it.
//!
//! [`icp_multi_start`] is the multi-start strategy of the last paragraph of Section 4.2: every candidate of
//! Algorithm 1 restarts Algorithm 2, and the lowest `E` wins.

use crate::camera::Rays;
use crate::geometry::rigid::fit_rigid;
use crate::pose::Pose;
use nalgebra::Vector3;

type V3 = Vector3<f64>;

/// Options of Algorithm 2.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IcpOptions {
    /// Step 4's threshold on the relative decrease of `E` (default 1e-10).
    pub relative_tolerance: f64,
    /// The iteration cap (default 20000: the convergence is linear and can be slow on small n).
    pub max_iterations: usize,
}

impl Default for IcpOptions {
    fn default() -> Self {
        Self {
            relative_tolerance: 1e-10,
            max_iterations: 20000,
        }
    }
}

/// The outcome of Algorithm 2.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IcpResult {
    /// The final pose.
    pub pose: Pose,
    /// `e(R, t)` of eq. (18) at the final pose (mean squared distance to the lines).
    pub error: f64,
    /// Iterations run.
    pub iterations: usize,
    /// Whether Step 4's test (or an exact fit) stopped it before the cap.
    pub converged: bool,
}

/// `e(R, t)` of eq. (18) with the distance to the full line (as Algorithm 2 minimizes it).
pub fn line_error(pose: &Pose, points: &[V3], rays: &Rays) -> f64 {
    let sum: f64 = points
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let d = pose.transform(p) - rays.origins[i];
            let v = rays.directions[i];
            (d - v * v.dot(&d)).norm_squared()
        })
        .sum();
    sum / points.len().max(1) as f64
}

/// Algorithm 2 from `start`.
pub fn icp(points: &[V3], rays: &Rays, start: &Pose, options: &IcpOptions) -> IcpResult {
    let n = points.len();
    let mut pose = *start;
    let mut result = IcpResult {
        pose,
        error: line_error(&pose, points, rays),
        iterations: 0,
        converged: false,
    };
    if n < 3 || rays.len() != n || !result.error.is_finite() {
        return result;
    }
    // Rounding floor of E for this scene: below it the fit is exact.
    let size2 = points
        .iter()
        .chain(rays.origins.iter())
        .map(|p| p.norm_squared())
        .fold(0.0, f64::max)
        + pose.translation.norm_squared();
    let floor = 1e-30 * size2.max(f64::MIN_POSITIVE);
    let mut e_old = f64::INFINITY;
    let mut closest = vec![V3::zeros(); n];
    for it in 1..=options.max_iterations {
        for (m, (p, q)) in points.iter().zip(closest.iter_mut()).enumerate() {
            let x = pose.transform(p);
            let (c, v) = (rays.origins[m], rays.directions[m]);
            *q = c + v * v.dot(&(x - c));
        }
        let Some((r, t)) = fit_rigid(points, &closest, None) else {
            break;
        };
        let next = Pose::new(r, t);
        let e: f64 = points
            .iter()
            .zip(&closest)
            .map(|(p, q)| (next.transform(p) - q).norm_squared())
            .sum::<f64>()
            / n as f64;
        if !e.is_finite() {
            break;
        }
        pose = next;
        result.iterations = it;
        if e <= floor || (e_old - e) / e_old < options.relative_tolerance {
            result.converged = true;
            break;
        }
        e_old = e;
    }
    result.pose = pose;
    result.error = line_error(&pose, points, rays);
    result
}

/// The multi-start of Section 4.2: Algorithm 2 from every start, all results, lowest error first.
pub fn icp_multi_start(
    points: &[V3],
    rays: &Rays,
    starts: &[Pose],
    options: &IcpOptions,
) -> Vec<IcpResult> {
    let mut out: Vec<IcpResult> = starts
        .iter()
        .map(|s| icp(points, rays, s, options))
        .filter(|r| r.error.is_finite())
        .collect();
    out.sort_by(|a, b| a.error.total_cmp(&b.error));
    out
}
