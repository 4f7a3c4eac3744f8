//! The stable pose method of Q. Wang, Z. Zhao, "An Accurate and Stable Pose Estimation Method Based on Geometry
//! for Port Hoisting Machinery", IEEE Access 7:39117-39128, 2019 (Sections II-IV).
//!
//! Conventions. The paper writes `p' = R_photo (p - p_s)` with the image plane at `z = -f` (eq. 1-4). Its
//! projection operator `V = t t^T / t^T t` (eq. 6) only depends on the line of sight, so with our unit bearing `b`
//! (camera looking along +z) it is `V = b b^T`, and since `R = diag(1, -1, -1) R_photo` is an isometry of the
//! camera frame the objective below is the same number in both conventions. The solver therefore works in ours
//! (`X_c = R X_w + t`, `t = -R p_s`) and the paper's Euler angles are only formed where the paper uses them, on
//! `photo_from_cv(R)`.
//!
//! Method, as written:
//! - objective (eq. 10-11): `E(R, p_s) = sum_i |(I - V_i) R (p_i - p_s)|^2`;
//! - optimal position for a given attitude (eq. 12-13):
//!   `p_s(R) = [sum R^T (I - V_i) R]^-1 sum R^T (I - V_i) R p_i`, i.e. `t(R) = -A^-1 sum (I - V_i) R p_i` with
//!   `A = sum (I - V_i)`;
//! - optimal attitude (eq. 14-24): with `p'_{v,i} = V_i R (p_i - p_s)` taken from the current estimate, the
//!   rotation that best maps the centred `p_i` onto the centred `p'_{v,i}` is the unit quaternion of the largest
//!   eigenvalue of Horn's 4x4 matrix `N` (eq. 21), turned into `R` by eq. 8. As `p'_{v,i}` depends on the
//!   estimate, the two steps alternate (the scheme of Lu, Hager & Mjolsness' orthogonal iteration, here in the
//!   image-space frame); each step cannot increase `E`;
//! - start (step 2): `p_s = 0`, `q = (1, 0, 0, 0)`. The alternation starts with the position step of eq. 13 (step
//!   3 "iterates between the optimal position and the attitude"), so the initial `p_s` is replaced by `p_s(R_0)`
//!   at once; it stops when the relative decrease of `E` falls below [`WangZhaoOptions::tolerance`] (or `E`
//!   reaches the rounding floor) or after [`WangZhaoOptions::max_iterations`] attitude steps;
//! - local-minimum test (step 4): the physical-meaning constraint `sum_i V_i R (p_i - p_s) >= 0` and the
//!   objective threshold. We read the constraint per point: the projection `V_i X_c,i = b_i (b_i . X_c,i)` of each
//!   point onto its line of sight lies ahead of the camera, `b_i . X_c,i > 0` (a sum of vectors cannot be
//!   compared with 0, and the sum of depths could hide a point behind the camera). The threshold is either the
//!   paper's, on `E` ([`Threshold::Paper`]), or a scale-free chi-square bound on the angular residual
//!   ([`Threshold::ChiSquare`], the default; see there);
//! - recovery (steps 4-5, Fig. 5): with `(alpha, beta, gamma)` of the first attitude (eq. 9 on `R_photo`), the
//!   combination matrix `G = [[-a, -a, a], [-b, b, -b], [g, g, g]]` gives three attitudes (its columns, through
//!   eq. 7); the alternation is re-run from each, and of all runs the one that satisfies the constraint with the
//!   smallest `E` is kept (the final residual comparison of Fig. 5).
//!
//! Beyond the paper: [`WangZhaoOptions::try_all_candidates`] re-runs from every column of `G` instead of stopping
//! at the first run that passes the test, [`WangZhaoOptions::flip_behind`] re-runs from the half turn about the
//! points' plane normal, [`WangZhaoOptions::try_gamma_flip`] also re-runs from the first attitude and the columns
//! of `G` with `gamma + 180 deg`, [`WangZhaoOptions::gauss_newton`] finishes the linearly convergent alternation
//! with Gauss-Newton steps on the same `E`, [`WangZhaoOptions::require_stationary`] refuses a pose where `E` is
//! not stationary, and [`wang_zhao`] returns every distinct local minimum it reached (first run and re-runs), best
//! first.

use crate::geometry::eigen::largest_symmetric_eigenvector4;
use crate::geometry::shape::{is_coplanar, principal_axes};
use crate::pose::{
    distinct_by, euler_yxz_from_matrix, matrix_from_euler_yxz, matrix_from_quaternion,
    matrix_from_rvec, photo_from_cv, Pose,
};
use crate::report::{Stat, Stats};
use crate::stats::chi_square_quantile;
use nalgebra::{Matrix3, Matrix3x6, Matrix4, Matrix6, SymmetricEigen, Vector3, Vector6};

mod options;
pub use options::{
    Threshold, WangZhaoOptions, GAUSS_NEWTON_AFTER, PAPER_THRESHOLD, STATIONARY_RAD,
};

/// Where a run started.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Start {
    /// Step 2: `q = (1, 0, 0, 0)` of the paper's `R_photo` (camera looking down the world -Z axis).
    Identity,
    /// Step 4: column `k` (0, 1 or 2) of the combination matrix G.
    GColumn(usize),
    /// [`WangZhaoOptions::try_gamma_flip`]: the first attitude (`None`) or column `k` of G (`Some(k)`) with
    /// `gamma + 180 deg`.
    GammaFlip(Option<usize>),
}

/// One run of the alternation (step 3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Run {
    /// Its initial attitude.
    pub start: Start,
    /// Whether it is the re-run of [`WangZhaoOptions::flip_behind`] from the run of the same `start`.
    pub flipped: bool,
    /// The final pose (`t = -R p_s(R)`).
    pub pose: Pose,
    /// `E` of eq. 11 at the final pose.
    pub objective: f64,
    /// `sum_i sin^2` of the angles between bearings and points (the statistic of [`Threshold::ChiSquare`]).
    pub angular_residual: f64,
    /// Attitude steps taken.
    pub iterations: usize,
    /// Whether the stopping rule was met before `max_iterations`.
    pub converged: bool,
    /// Whether the Gauss-Newton step of `E` at the final pose turns the attitude by at most [`STATIONARY_RAD`].
    pub stationary: bool,
    /// Whether every point lies ahead of the camera on its line of sight (the physical-meaning constraint).
    pub in_front: bool,
}

/// What [`wang_zhao`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct Report {
    /// Every run, in the order they were made (the first is the run from the identity).
    pub runs: Vec<Run>,
    /// Whether the local-minimum test fired on the first pose.
    pub local_minimum: bool,
    /// The index in `runs` of the pose returned first.
    pub chosen: usize,
}

impl Report {
    /// The path taken: "first pose accepted", "first pose kept" (the test fired but no re-run did better),
    /// "G column k" (k = 1, 2, 3), "first pose, gamma flipped" or "G column k, gamma flipped", followed by
    /// ", flipped" when the pose is a [`WangZhaoOptions::flip_behind`] re-run.
    pub fn path(&self) -> String {
        let Some(run) = self.runs.get(self.chosen) else {
            return "no pose".into();
        };
        let path = match run.start {
            Start::Identity if !self.local_minimum => "first pose accepted".to_string(),
            Start::GColumn(k) => format!("G column {}", k + 1),
            Start::Identity => "first pose kept".to_string(),
            Start::GammaFlip(None) => "first pose, gamma flipped".to_string(),
            Start::GammaFlip(Some(k)) => format!("G column {}, gamma flipped", k + 1),
        };
        if run.flipped {
            path + ", flipped"
        } else {
            path
        }
    }

    /// The report as named stats: `path`, `local_minimum` ("true"/"false"), `objective` and `angular_residual`
    /// of the chosen run, `iterations` of the first run, `iterations_g1`.. `iterations_g3` of the re-runs from G,
    /// `iterations_gamma`, `iterations_g1_gamma`.. of the gamma-flipped ones, with `_flipped` for half-turn re-runs.
    pub fn stats(&self) -> Stats {
        let mut stats: Stats = vec![
            ("path", Stat::Text(self.path())),
            ("local_minimum", Stat::Text(self.local_minimum.to_string())),
        ];
        if let Some(best) = self.runs.get(self.chosen) {
            stats.push(("objective", Stat::Value(best.objective)));
            stats.push(("angular_residual", Stat::Value(best.angular_residual)));
        }
        for run in &self.runs {
            stats.push((iterations_key(run), Stat::Count(run.iterations)));
        }
        stats
    }
}

/// The stats key of a run's iteration count.
fn iterations_key(run: &Run) -> &'static str {
    const KEYS: [[&str; 2]; 8] = [
        ["iterations", "iterations_flipped"],
        ["iterations_g1", "iterations_g1_flipped"],
        ["iterations_g2", "iterations_g2_flipped"],
        ["iterations_g3", "iterations_g3_flipped"],
        ["iterations_gamma", "iterations_gamma_flipped"],
        ["iterations_g1_gamma", "iterations_g1_gamma_flipped"],
        ["iterations_g2_gamma", "iterations_g2_gamma_flipped"],
        ["iterations_g3_gamma", "iterations_g3_gamma_flipped"],
    ];
    let row = match run.start {
        Start::Identity => 0,
        Start::GColumn(k) => 1 + k.min(2),
        Start::GammaFlip(None) => 4,
        Start::GammaFlip(Some(k)) => 5 + k.min(2),
    };
    KEYS[row][usize::from(run.flipped)]
}

/// Two runs whose poses are within this of each other ([`Pose::same_as`]) reached the same minimum.
const SAME_MINIMUM: f64 = 1e-6;

/// The method of the paper (steps 1-5): every distinct local minimum reached, best first (the constraint
/// satisfied, then the lowest `E`), and what was done. Empty on degenerate input (fewer than 3 points, mismatched
/// lengths, non-finite values, all bearings parallel).
pub fn wang_zhao(
    points: &[Vector3<f64>],
    bearings: &[Vector3<f64>],
    options: &WangZhaoOptions,
) -> (Vec<Pose>, Report) {
    let empty = Report {
        runs: Vec::new(),
        local_minimum: false,
        chosen: 0,
    };
    let Some(problem) = Problem::new(points, bearings) else {
        return (Vec::new(), empty);
    };
    // Step 2: q = (1, 0, 0, 0) is the paper's R_photo = I (looking down the world -Z axis), ours diag(1, -1, -1).
    let start = photo_from_cv(&Matrix3::identity());
    let Some(first) = problem.run(start, Start::Identity, options) else {
        return (Vec::new(), empty);
    };
    // Fig. 5's final comparison: the constraint first, then the smallest residual.
    let better = |a: &Run, b: &Run| (!a.in_front, a.objective) < (!b.in_front, b.objective);
    let mut runs = vec![first];
    let flip = |run: &Run| -> Option<Run> {
        let turned = run.pose.rotation * problem.half_turn;
        let mut again = problem.run(turned, run.start, options)?;
        again.flipped = true;
        Some(again)
    };
    let mut base = first;
    if options.flip_behind && !first.in_front {
        if let Some(again) = flip(&first) {
            runs.push(again);
            if better(&again, &first) {
                base = again;
            }
        }
    }
    let local_minimum = !problem.accepts(&base, options);
    if local_minimum || (options.rerun_coplanar && problem.coplanar) {
        for (rotation, start) in restarts(&base, &first, options.try_gamma_flip) {
            let Some(run) = problem.run(rotation, start, options) else {
                continue;
            };
            runs.push(run);
            let mut accepted = problem.accepts(&run, options);
            if options.flip_behind && !run.in_front {
                if let Some(again) = flip(&run) {
                    runs.push(again);
                    accepted |= problem.accepts(&again, options);
                }
            }
            if !options.try_all_candidates && accepted {
                break;
            }
        }
    }
    let (order, poses) = distinct_minima(&runs);
    let report = Report {
        chosen: order[0],
        runs,
        local_minimum,
    };
    (poses, report)
}

/// Step 4's restarts from the accepted-or-not `base` run: the three attitudes of G, and with `gamma_flip` the roll
/// half-turns of `base` (and of the `first` run when `base` is its flip) with their own three.
fn restarts(base: &Run, first: &Run, gamma_flip: bool) -> Vec<(Matrix3<f64>, Start)> {
    let mut starts: Vec<(Matrix3<f64>, Start)> = g_candidates(&base.pose.rotation)
        .into_iter()
        .enumerate()
        .map(|(k, r)| (r, Start::GColumn(k)))
        .collect();
    if gamma_flip {
        let mut sources = vec![base.pose.rotation];
        if base.flipped {
            sources.push(first.pose.rotation);
        }
        for source in sources {
            let turned = roll_half_turn(&source);
            starts.push((turned, Start::GammaFlip(None)));
            starts.extend(
                g_candidates(&turned)
                    .into_iter()
                    .enumerate()
                    .map(|(k, r)| (r, Start::GammaFlip(Some(k)))),
            );
        }
    }
    starts
}

/// The runs in Fig. 5's order (the constraint satisfied first, then the smallest residual), and the distinct
/// minima among their poses in that order.
fn distinct_minima(runs: &[Run]) -> (Vec<usize>, Vec<Pose>) {
    let mut order: Vec<usize> = (0..runs.len()).collect();
    order.sort_by(|&a, &b| {
        let (ka, kb) = (
            (!runs[a].in_front, runs[a].objective),
            (!runs[b].in_front, runs[b].objective),
        );
        ka.0.cmp(&kb.0).then(ka.1.total_cmp(&kb.1))
    });
    let poses = distinct_by(
        order.iter().map(|&i| runs[i].pose).collect(),
        SAME_MINIMUM,
        |p| *p,
    );
    (order, poses)
}

/// The three initial attitudes of the combination matrix G (step 4) for a first attitude `rotation` (ours): the
/// columns `(-a, -b, g)`, `(-a, b, g)`, `(a, -b, g)` of the paper's eq. 9 angles of `photo_from_cv(rotation)`,
/// each turned into `R_photo` by eq. 7 and back into our convention.
pub fn g_candidates(rotation: &Matrix3<f64>) -> [Matrix3<f64>; 3] {
    let [a, b, g] = euler_yxz_from_matrix(&photo_from_cv(rotation));
    [[-a, -b, g], [-a, b, g], [a, -b, g]].map(|c| photo_from_cv(&matrix_from_euler_yxz(c)))
}

/// The attitude turned by 180 deg about the optical axis, `Rz(pi) R`: by eq. 7 (`R_photo = Rz(gamma) Rx(beta)
/// Ry(alpha)` up to signs) the angles `(alpha, beta, gamma + pi)` of eq. 9; `Rz(pi)` commutes with
/// `diag(1, -1, -1)`, so it is the same left factor in both conventions.
pub fn roll_half_turn(rotation: &Matrix3<f64>) -> Matrix3<f64> {
    Matrix3::from_diagonal(&Vector3::new(-1.0, -1.0, 1.0)) * rotation
}

/// `E(R)` of eq. 14 (`E` of eq. 11 at the optimal position of eq. 13) and the matching pose, for a rotation of
/// ours; `None` on degenerate input.
pub fn objective_at(
    points: &[Vector3<f64>],
    bearings: &[Vector3<f64>],
    rotation: &Matrix3<f64>,
) -> Option<(f64, Pose)> {
    let problem = Problem::new(points, bearings)?;
    let t = problem.position(rotation);
    let pose = Pose::new(*rotation, t);
    Some((problem.objective(&pose), pose))
}

/// The precomputed quantities of one problem.
struct Problem {
    points: Vec<Vector3<f64>>,
    /// The centred points of eq. 15.
    centred: Vec<Vector3<f64>>,
    /// `I - V_i`.
    rejectors: Vec<Matrix3<f64>>,
    /// `V_i`.
    projectors: Vec<Matrix3<f64>>,
    /// The unit bearings `b_i` (`V_i = b_i b_i^T`).
    bearings: Vec<Vector3<f64>>,
    /// `(sum (I - V_i))^-1`.
    a_inv: Matrix3<f64>,
    /// `2 n n^T - I`, the half turn about the normal `n` of the points' best-fit plane.
    half_turn: Matrix3<f64>,
    /// Whether the points count as coplanar ([`is_coplanar`]).
    coplanar: bool,
}

impl Problem {
    fn new(points: &[Vector3<f64>], bearings: &[Vector3<f64>]) -> Option<Self> {
        let n = points.len();
        if n < 3 || bearings.len() != n {
            return None;
        }
        if !points
            .iter()
            .chain(bearings)
            .all(|v| v.iter().all(|c| c.is_finite()))
        {
            return None;
        }
        let bearings: Vec<Vector3<f64>> = bearings
            .iter()
            .map(|b| b.try_normalize(0.0))
            .collect::<Option<_>>()?;
        let projectors: Vec<Matrix3<f64>> = bearings.iter().map(|b| b * b.transpose()).collect();
        let rejectors: Vec<Matrix3<f64>> =
            projectors.iter().map(|v| Matrix3::identity() - v).collect();
        let a: Matrix3<f64> = rejectors.iter().sum();
        // A is singular only when every line of sight is the same; its eigenvalues are <= n.
        if a.symmetric_eigenvalues().min() < 1e-12 * n as f64 {
            return None;
        }
        let a_inv = a.try_inverse()?;
        let mean = points.iter().sum::<Vector3<f64>>() / n as f64;
        let (_, _, axes) = principal_axes(points)?;
        let normal: Vector3<f64> = axes.column(2).into();
        let half_turn = normal * normal.transpose() * 2.0 - Matrix3::identity();
        Some(Self {
            points: points.to_vec(),
            centred: points.iter().map(|p| p - mean).collect(),
            rejectors,
            projectors,
            bearings,
            a_inv,
            half_turn,
            coplanar: is_coplanar(points),
        })
    }

    /// Eq. 13 as a translation: `t(R) = -R p_s(R) = -A^-1 sum (I - V_i) R p_i`.
    fn position(&self, rotation: &Matrix3<f64>) -> Vector3<f64> {
        let sum: Vector3<f64> = self
            .rejectors
            .iter()
            .zip(&self.points)
            .map(|(w, p)| w * (rotation * p))
            .sum();
        -(self.a_inv * sum)
    }

    /// Eq. 11.
    fn objective(&self, pose: &Pose) -> f64 {
        self.rejectors
            .iter()
            .zip(&self.points)
            .map(|(w, p)| (w * pose.transform(p)).norm_squared())
            .sum()
    }

    /// Eq. 14-24: the rotation that maps the centred points onto the centred `p'_{v,i} = V_i (R p_i + t)`.
    fn attitude(&self, pose: &Pose) -> Option<Matrix3<f64>> {
        let targets: Vec<Vector3<f64>> = self
            .projectors
            .iter()
            .zip(&self.points)
            .map(|(v, p)| v * pose.transform(p))
            .collect();
        let mean = targets.iter().sum::<Vector3<f64>>() / targets.len() as f64;
        // S[(a, b)] = N_ab = sum_i a-th coordinate of p_i times b-th coordinate of p'_{v,i} (eq. 20-21).
        let s: Matrix3<f64> = self
            .centred
            .iter()
            .zip(&targets)
            .map(|(p, q)| p * (q - mean).transpose())
            .sum();
        let (xx, xy, xz) = (s[(0, 0)], s[(0, 1)], s[(0, 2)]);
        let (yx, yy, yz) = (s[(1, 0)], s[(1, 1)], s[(1, 2)]);
        let (zx, zy, zz) = (s[(2, 0)], s[(2, 1)], s[(2, 2)]);
        #[rustfmt::skip]
        let n = Matrix4::new(
            xx + yy + zz, yz - zy,       zx - xz,       xy - yx,
            yz - zy,      xx - yy - zz,  xy + yx,       zx + xz,
            zx - xz,      xy + yx,       -xx + yy - zz, yz + zy,
            xy - yx,      zx + xz,       yz + zy,       -xx - yy + zz,
        );
        if !n.iter().all(|v| v.is_finite()) {
            return None;
        }
        // Eq. 23-24: the eigenvector of the largest eigenvalue (iteratively where it is nearly multiple).
        let q = largest_symmetric_eigenvector4(&n).unwrap_or_else(|| {
            let eig = SymmetricEigen::new(n);
            eig.eigenvectors.column(eig.eigenvalues.imax()).into_owned()
        });
        Some(matrix_from_quaternion([q[0], q[1], q[2], q[3]]))
    }

    /// Step 3 from `rotation`: alternate eq. 13 and eq. 24 until `E` stops decreasing.
    fn run(&self, rotation: Matrix3<f64>, start: Start, options: &WangZhaoOptions) -> Option<Run> {
        let mut pose = Pose::new(rotation, self.position(&rotation));
        let mut e = self.objective(&pose);
        let mut iterations = 0;
        let mut converged = false;
        while iterations < options.max_iterations {
            let scale: f64 = self
                .points
                .iter()
                .map(|p| pose.transform(p).norm_squared())
                .sum();
            if e <= f64::EPSILON * f64::EPSILON * scale {
                converged = true;
                break;
            }
            let Some(r) = self.attitude(&pose) else {
                break;
            };
            let mut next = Pose::new(r, self.position(&r));
            let mut e_next = self.objective(&next);
            iterations += 1;
            if options.gauss_newton && iterations > GAUSS_NEWTON_AFTER {
                if let Some(gn) = self.gauss_newton_step(&next).map(|(_, p)| p) {
                    let e_gn = self.objective(&gn);
                    if e_gn < e_next {
                        (next, e_next) = (gn, e_gn);
                    }
                }
            }
            if !e_next.is_finite() {
                break;
            }
            if e_next >= e {
                // No decrease: the rounding floor (each step cannot increase E in exact arithmetic).
                if e_next == e {
                    pose = next;
                }
                converged = true;
                break;
            }
            let decrease = (e - e_next) / e;
            pose = next;
            e = e_next;
            if decrease < options.tolerance {
                converged = true;
                break;
            }
        }
        if !(e.is_finite() && pose.translation.iter().all(|v| v.is_finite())) {
            return None;
        }
        let stationary = self
            .gauss_newton_step(&pose)
            .is_some_and(|(omega, _)| omega.norm() <= STATIONARY_RAD);
        Some(Run {
            start,
            flipped: false,
            pose,
            objective: e,
            angular_residual: self.angular_residual(&pose),
            iterations,
            converged,
            stationary,
            in_front: self.in_front(&pose),
        })
    }

    /// One Gauss-Newton step on `E(R, t)` of eq. 11 ([`WangZhaoOptions::gauss_newton`]): with `x_i = R p_i + t`,
    /// residuals `r_i = (I - V_i) x_i` and the perturbation `R <- exp([w]x) R`, `t <- t + dt`, the Jacobian of
    /// `r_i` is `(I - V_i) [-[R p_i]x | I]`; `(w, dt)` solves the 6x6 normal equations. Returns `w` and the pose
    /// at the turned attitude with its position of eq. 13; `None` when the normal matrix is singular.
    fn gauss_newton_step(&self, pose: &Pose) -> Option<(Vector3<f64>, Pose)> {
        let mut h = Matrix6::<f64>::zeros();
        let mut g = Vector6::<f64>::zeros();
        for (w, p) in self.rejectors.iter().zip(&self.points) {
            let rp = pose.rotation * p;
            let mut j = Matrix3x6::<f64>::zeros();
            j.fixed_view_mut::<3, 3>(0, 0)
                .copy_from(&(-(w * rp.cross_matrix())));
            j.fixed_view_mut::<3, 3>(0, 3).copy_from(w);
            h += j.transpose() * j;
            g += j.transpose() * (w * (rp + pose.translation));
        }
        let step = h.cholesky()?.solve(&(-g));
        let omega: Vector3<f64> = step.fixed_rows::<3>(0).into();
        if !omega.iter().all(|v| v.is_finite()) {
            return None;
        }
        let rotation = matrix_from_rvec(&omega) * pose.rotation;
        Some((omega, Pose::new(rotation, self.position(&rotation))))
    }

    /// The physical-meaning constraint, per point: `b_i . X_c,i > 0`, i.e. `V_i X_c,i = b_i (b_i . X_c,i)` ahead
    /// of the camera.
    fn in_front(&self, pose: &Pose) -> bool {
        self.bearings
            .iter()
            .zip(&self.points)
            .all(|(b, p)| b.dot(&pose.transform(p)) > 0.0)
    }

    /// `sum_i sin^2` of the angle between bearing `i` and `X_c,i`: `|(I - V_i) x|^2 / |x|^2`.
    fn angular_residual(&self, pose: &Pose) -> f64 {
        self.rejectors
            .iter()
            .zip(&self.points)
            .map(|(w, p)| {
                let x = pose.transform(p);
                let nx = x.norm_squared();
                if nx > 0.0 {
                    (w * x).norm_squared() / nx
                } else {
                    1.0
                }
            })
            .sum()
    }

    /// Whether a run passes the local-minimum test (constraint and threshold, and with
    /// [`WangZhaoOptions::require_stationary`] a stationary point).
    fn accepts(&self, run: &Run, options: &WangZhaoOptions) -> bool {
        run.in_front
            && (run.stationary || !options.require_stationary)
            && match options.objective_threshold {
                Threshold::Paper(value) => run.objective <= value,
                Threshold::ChiSquare {
                    sigma_rad,
                    significance,
                } => {
                    let dof = (2 * self.points.len()).saturating_sub(6).max(1);
                    let bound = chi_square_quantile(1.0 - significance, dof as f64);
                    run.angular_residual <= bound * sigma_rad * sigma_rad
                }
            }
    }
}

#[cfg(test)]
mod tests;
