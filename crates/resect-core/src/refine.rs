//! Levenberg-Marquardt refinement of a pose with analytic Jacobians.
//!
//! K. Levenberg, "A method for the solution of certain non-linear problems in least squares", Quart. Appl.
//! Math. 2(2), 1944; D. W. Marquardt, "An algorithm for least-squares estimation of nonlinear parameters",
//! SIAM J. Appl. Math. 11(2), 1963. The damping update is the one of H. B. Nielsen, "Damping parameter in
//! Marquardt's method", IMM-REP-1999-05 (also Madsen, Nielsen & Tingleff, "Methods for non-linear least squares
//! problems", 2004, Alg. 3.16): on success `lambda *= max(1/3, 1 - (2 rho - 1)^3)`, on failure `lambda *= nu`,
//! `nu *= 2`, with the Marquardt scaling `A + lambda diag(A)`.
//!
//! Parameters: a left rotation-vector increment and a translation increment, `R <- exp([w]x) R`,
//! `t <- t + dt`, so that for `p = R X + t`: `dp/dw = -[R X]x`, `dp/dt = I`.
//!
//! Residuals (two per point):
//! - [`refine_reprojection`]: pixel minus observed pixel through any [`CameraModel`]; Jacobian
//!   `d pixel/d p * dp/d(w, t)` (the camera gives `d pixel/d p`).
//! - [`refine_bearings`]: the tangent-plane error of the observed unit bearing `b`: with `(u1, u2, b)` an
//!   orthonormal frame, `r = (u1 . p, u2 . p) / (b . p)`, the coordinates of `p` on the plane tangent to the unit
//!   sphere at `b` (the tangents of the angular error components; radians for small errors).
//!
//! A point that cannot be imaged (behind the camera, or outside the camera's valid domain) gets the constant
//! residual [`BEHIND_CAMERA_RESIDUAL_PX`] (pixels) or [`BEHIND_CAMERA_RESIDUAL_TANGENT`] (bearings) and no
//! Jacobian: steps that move points behind the camera are rejected, and no NaN can appear.
//!
//! The world points are centred and scaled internally (a central camera images `s p` like `p` for `s > 0`), so the
//! step tolerance is independent of the scene's units. The iteration loop allocates nothing.

use crate::camera::{CameraModel, Pinhole};
use crate::pnp::geometry::{symmetric_eigenvalues, tangent_basis, Similarity};
use crate::pose::{matrix_from_rvec, Pose};
use crate::prior::PosePrior;
use crate::spd::Ldlt;
use nalgebra::{Matrix2x3, Matrix2x6, Matrix6, Vector2, Vector3, Vector6};
use wide::f64x2;

#[cfg(target_arch = "x86_64")]
mod pinhole_avx2;
#[cfg(target_arch = "x86_64")]
mod pinhole_avx512;

/// Residual (pixels, on the first coordinate) of a point that the camera cannot image.
pub const BEHIND_CAMERA_RESIDUAL_PX: f64 = 1e6;

/// Residual (tangent units, on the first coordinate) of a point behind its bearing (`b . p <= 0`).
pub const BEHIND_CAMERA_RESIDUAL_TANGENT: f64 = 1e3;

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
}

impl Termination {
    /// Whether this termination means the refinement reached a minimum.
    pub fn is_converged(self) -> bool {
        matches!(
            self,
            Self::GradientTolerance | Self::StepTolerance | Self::CostTolerance
        )
    }
}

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

/// `d r/d p * dp/d(w, t)` without the 3 x 6 product: a row `a` of `d r/d p` gives the row `[rx x a, a]`
/// (`a^T (-[rx]x) = (rx x a)^T`).
#[inline(always)]
fn chain_point_jacobian(dr_dp: &Matrix2x3<f64>, rx: &Vector3<f64>) -> Matrix2x6<f64> {
    let row = |k: usize| {
        let a = Vector3::new(dr_dp[(k, 0)], dr_dp[(k, 1)], dr_dp[(k, 2)]);
        (rx.cross(&a), a)
    };
    let ((w0, a0), (w1, a1)) = (row(0), row(1));
    Matrix2x6::new(
        w0.x, w0.y, w0.z, a0.x, a0.y, a0.z, w1.x, w1.y, w1.z, a1.x, a1.y, a1.z,
    )
}

/// The pixel residual of one point and its Jacobian with respect to `(w, t)`; `None` for the Jacobian (and the
/// constant [`BEHIND_CAMERA_RESIDUAL_PX`]) when the camera cannot image the point.
pub fn reprojection_residual(
    pose: &Pose,
    point: &Vector3<f64>,
    pixel: &Vector2<f64>,
    camera: &dyn CameraModel,
) -> (Vector2<f64>, Option<Matrix2x6<f64>>) {
    let rx = pose.rotation * point;
    let p = rx + pose.translation;
    match camera.project_with_jacobian(&p) {
        Some((px, jp)) if px.iter().chain(jp.iter()).all(|v| v.is_finite()) => {
            (px - pixel, Some(chain_point_jacobian(&jp, &rx)))
        }
        _ => (Vector2::new(BEHIND_CAMERA_RESIDUAL_PX, 0.0), None),
    }
}

/// [`reprojection_error`] for a [`Pinhole`] camera, written out so that the refinement loop inlines it.
#[inline]
pub fn pinhole_error(
    pose: &Pose,
    point: &Vector3<f64>,
    pixel: &Vector2<f64>,
    camera: &Pinhole,
) -> Vector2<f64> {
    let p = pose.rotation * point + pose.translation;
    let iz = 1.0 / p.z;
    let r = Vector2::new(
        camera.fx * p.x * iz + camera.skew * p.y * iz + camera.cx - pixel.x,
        camera.fy * p.y * iz + camera.cy - pixel.y,
    );
    if p.z > 0.0 && iz.is_finite() && r.x.is_finite() && r.y.is_finite() {
        r
    } else {
        Vector2::new(BEHIND_CAMERA_RESIDUAL_PX, 0.0)
    }
}

/// The pixel residual of one point alone (what [`reprojection_residual`] gives, without the Jacobian).
pub fn reprojection_error(
    pose: &Pose,
    point: &Vector3<f64>,
    pixel: &Vector2<f64>,
    camera: &dyn CameraModel,
) -> Vector2<f64> {
    match camera.project(&pose.transform(point)) {
        Some(px) if px.iter().all(|v| v.is_finite()) => px - pixel,
        _ => Vector2::new(BEHIND_CAMERA_RESIDUAL_PX, 0.0),
    }
}

/// The tangent-plane residual of one point against its bearing and the Jacobian with respect to `(w, t)`;
/// `None` for the Jacobian (and the constant [`BEHIND_CAMERA_RESIDUAL_TANGENT`]) when `b . p <= 0`.
pub fn bearing_residual(
    pose: &Pose,
    point: &Vector3<f64>,
    bearing: &Vector3<f64>,
) -> (Vector2<f64>, Option<Matrix2x6<f64>>) {
    let behind = (Vector2::new(BEHIND_CAMERA_RESIDUAL_TANGENT, 0.0), None);
    let Some(b) = bearing.try_normalize(0.0) else {
        return behind;
    };
    let rx = pose.rotation * point;
    let p = rx + pose.translation;
    let q = b.dot(&p);
    if !q.is_finite() || q <= 0.0 {
        return behind;
    }
    let (u1, u2) = tangent_basis(&b);
    let (a1, a2) = (u1.dot(&p), u2.dot(&p));
    let r = Vector2::new(a1 / q, a2 / q);
    let iq2 = 1.0 / (q * q);
    let d1 = u1 / q - b * (a1 * iq2);
    let d2 = u2 / q - b * (a2 * iq2);
    let dr_dp = Matrix2x3::from_rows(&[d1.transpose(), d2.transpose()]);
    (r, Some(chain_point_jacobian(&dr_dp, &rx)))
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

/// Refine a pose on its observations (pixels or bearings) and the soft terms of a [`PosePrior`], whose rows are
/// scaled by `image_sigma`, the noise of the observations (see [`crate::prior`]). The cost reported includes the
/// prior's share; the residuals and rms are the observations' only.
pub fn refine_with_prior(
    pose: &Pose,
    object_points: &[Vector3<f64>],
    observations: Observations<'_>,
    prior: &PosePrior,
    image_sigma: f64,
    options: &LmOptions,
) -> LmResult {
    let prior = Some((prior, image_sigma));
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
        return invalid(pose, 0);
    }
    let sim = Similarity::normalizing(object_points, FRAME_MEAN_DISTANCE).unwrap_or(Similarity {
        centroid: Vector3::zeros(),
        scale: 1.0,
    });
    let xs = sim.apply_all(object_points);
    refine_in_frame(pose, &sim, &xs, observations, prior, options)
}

/// The mean distance from the centroid of the refinement's normalized scene ([`refine_in_frame`]).
pub(crate) const FRAME_MEAN_DISTANCE: f64 = 1.732_050_807_568_877_2; // sqrt(3)

/// The refinement of `pose` (original frame) on the scene `xs = sim(object points)`, normalized by
/// `Similarity::normalizing(.., FRAME_MEAN_DISTANCE)` (a caller that has it already saves the passes): the loop
/// of the observations' kind (pixels through a pinhole camera written out, pixels through any other camera,
/// bearings), with the prior's rows when there is one.
pub(crate) fn refine_in_frame(
    pose: &Pose,
    sim: &Similarity,
    xs: &[Vector3<f64>],
    observations: Observations<'_>,
    prior: Option<(&PosePrior, f64)>,
    options: &LmOptions,
) -> LmResult {
    let n = xs.len();
    if n == 0 {
        return invalid(pose, 0);
    }
    let frame = (sim, xs);
    match observations {
        Observations::Pixels(pixels, camera) if pixels.len() == n => match camera.as_pinhole() {
            Some(pin) if pin.skew == 0.0 => run(
                pose,
                frame,
                options,
                prior,
                |pose, xs| linearize_pinhole(pose, xs, pixels, &pin),
                |pose, xs| pinhole_residual_norms(pose, xs, pixels, &pin),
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
        ),
        _ => invalid(pose, n),
    }
}

fn invalid(pose: &Pose, n: usize) -> LmResult {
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

/// The cost `0.5 sum r^2`, the normal matrix `J^T J` and the gradient `J^T r` at a pose.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Linearization {
    pub(crate) cost: f64,
    pub(crate) normal: Matrix6<f64>,
    pub(crate) gradient: Vector6<f64>,
    /// Every residual had its Jacobian (no point behind the camera or outside the model's domain).
    pub(crate) complete: bool,
}

impl Linearization {
    /// A linearization whose completeness is not tracked (reported complete).
    pub(crate) fn untracked((cost, normal, gradient): (f64, Matrix6<f64>, Vector6<f64>)) -> Self {
        Self {
            cost,
            normal,
            gradient,
            complete: true,
        }
    }
}

/// The [`Linearization`] of per-point residuals at a pose (of the normalized scene).
fn linearize<F>(pose: &Pose, xs: &[Vector3<f64>], residual: &F) -> Linearization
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

/// [`linearize`] for a [`Pinhole`] camera without skew, written out. With `p = R X + t` and `(x, y) = (p_x, p_y) /
/// p_z`, the rows are those of the image Jacobian in the parametrization `(w, d)`, `d = dt + t x w`, in which
/// `dp = w x p + d` (the interaction matrix of visual servoing):
/// `[fx (-x y, 1 + x^2, -y, 1/z, 0, -x/z); fy (-(1 + y^2), x y, x, 0, 1/z, -y/z)]`.
/// The zeros in columns 4 and 5 let one packed sum hold two entries ([`PinholeSums`]); `J^T J` and `J^T r` are
/// mapped back to `(w, t)` once at the end ([`from_camera_increment`]).
fn linearize_pinhole(
    pose: &Pose,
    xs: &[Vector3<f64>],
    pixels: &[Vector2<f64>],
    camera: &Pinhole,
) -> Linearization {
    debug_assert!(camera.skew == 0.0);
    let (cost, sums, complete) = pinhole_sums(pose, xs, pixels, camera);
    let (normal, gradient) = from_camera_increment(&sums.matrices(), &pose.translation);
    Linearization {
        cost,
        normal,
        gradient,
        complete,
    }
}

/// The cost, sums and completeness of [`linearize_pinhole`]: on AVX-512 when the processor has it ([`pinhole_avx512`],
/// four points a step), else on AVX2 with FMA ([`pinhole_avx2`], two points a step), else on SSE2
/// ([`pinhole_sums_sse2`]).
#[allow(unsafe_code)]
fn pinhole_sums(
    pose: &Pose,
    xs: &[Vector3<f64>],
    pixels: &[Vector2<f64>],
    camera: &Pinhole,
) -> (f64, PinholeSums, bool) {
    #[cfg(target_arch = "x86_64")]
    if has_avx2_fma() {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the function's only requirement is a processor with AVX-512F, AVX2 and FMA, checked here.
            return unsafe { pinhole_avx512::pinhole_sums(pose, xs, pixels, camera) };
        }
        // SAFETY: the function's only requirement is a processor with AVX2 and FMA, checked just above.
        return unsafe { pinhole_avx2::pinhole_sums(pose, xs, pixels, camera) };
    }
    pinhole_sums_sse2(pose, xs, pixels, camera)
}

/// Whether the processor has AVX2 and FMA, which the [`pinhole_avx2`] and [`pinhole_avx512`] loops both need.
#[cfg(target_arch = "x86_64")]
fn has_avx2_fma() -> bool {
    std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
}

/// The matched points and pixels as flat values (`x y z` and `u v` per point), both cut to the shorter, for the
/// SIMD loops' loads.
#[cfg(target_arch = "x86_64")]
fn flat<'a>(xs: &'a [Vector3<f64>], pixels: &'a [Vector2<f64>]) -> (&'a [f64], &'a [f64]) {
    let n = xs.len().min(pixels.len());
    (
        bytemuck::cast_slice(&xs[..n]),
        bytemuck::cast_slice(&pixels[..n]),
    )
}

/// [`pinhole_sums`] one point a step, its two rows in the lanes of SSE2 pairs.
fn pinhole_sums_sse2(
    pose: &Pose,
    xs: &[Vector3<f64>],
    pixels: &[Vector2<f64>],
    camera: &Pinhole,
) -> (f64, PinholeSums, bool) {
    let (mut cost, mut sums, mut complete) = (0.0, PinholeSums::default(), true);
    let f = f64x2::new([camera.fx, camera.fy]);
    for (x, px) in xs.iter().zip(pixels) {
        let Some(p) = pinhole_projection(pose, x, px, camera) else {
            cost += BEHIND_CAMERA_PENALTY;
            complete = false;
            continue;
        };
        cost += 0.5 * (p.e0 * p.e0 + p.e1 * p.e1);
        let (nx, ny, nxy) = (p.nx, p.ny, p.nx * p.ny);
        let n = f64x2::new([nx, ny]);
        let iz = f64x2::splat(p.iz);
        sums.add(&[
            f * f64x2::new([-nxy, -(1.0 + ny * ny)]),
            f * f64x2::new([1.0 + nx * nx, nxy]),
            f * f64x2::new([-ny, nx]),
            f * iz,
            -(f * n) * iz,
            f64x2::new([p.e0, p.e1]),
        ]);
    }
    (cost, sums, complete)
}

/// The cost `0.5 r^2` of a point the camera cannot image.
const BEHIND_CAMERA_PENALTY: f64 = 0.5 * BEHIND_CAMERA_RESIDUAL_PX * BEHIND_CAMERA_RESIDUAL_PX;

/// A point of the skew-free pinhole loops: normalized image coordinates, inverse depth and pixel residual.
#[derive(Clone, Copy, Default)]
struct PinholeProjection {
    nx: f64,
    ny: f64,
    iz: f64,
    e0: f64,
    e1: f64,
}

/// [`PinholeProjection`] of `x` observed at `px`; `None` when the point is behind the camera or its residual is
/// not finite.
#[inline(always)]
fn pinhole_projection(
    pose: &Pose,
    x: &Vector3<f64>,
    px: &Vector2<f64>,
    camera: &Pinhole,
) -> Option<PinholeProjection> {
    let (r, t) = (&pose.rotation, &pose.translation);
    let p0 = r[(0, 0)] * x.x + r[(0, 1)] * x.y + r[(0, 2)] * x.z + t.x;
    let p1 = r[(1, 0)] * x.x + r[(1, 1)] * x.y + r[(1, 2)] * x.z + t.y;
    let p2 = r[(2, 0)] * x.x + r[(2, 1)] * x.y + r[(2, 2)] * x.z + t.z;
    let iz = 1.0 / p2;
    let (nx, ny) = (p0 * iz, p1 * iz);
    let e0 = camera.fx * nx + camera.cx - px.x;
    let e1 = camera.fy * ny + camera.cy - px.y;
    (p2 > 0.0 && iz.is_finite() && (e0 * e0 + e1 * e1).is_finite()).then_some(PinholeProjection {
        nx,
        ny,
        iz,
        e0,
        e1,
    })
}

/// `sums += ` the 20 products of [`PinholeSums`] of one point's operands `o` (or two points', lane by lane): its
/// Jacobian columns 1, 2, 3, `q` (4 | 5) and 6 as (first row, second row) pairs, then its residual. `fma(a, b, s)`
/// is `s + a b` in the lanes' type, so that both loops add the same products in the same order.
#[inline(always)]
fn add_pinhole_products<T: Copy>(sums: &mut [T; 20], o: &[T; 6], fma: impl Fn(T, T, T) -> T) {
    let [c0, c1, c2, q, c5, e] = *o;
    let products = [
        // columns 1-3 against 1-3 (upper triangle, row by row), against 6, and 6 against 6
        (c0, c0),
        (c0, c1),
        (c0, c2),
        (c1, c1),
        (c1, c2),
        (c2, c2),
        (c0, c5),
        (c1, c5),
        (c2, c5),
        (c5, c5),
        // columns 1-3, q and 6 against q
        (c0, q),
        (c1, q),
        (c2, q),
        (q, q),
        (c5, q),
        // J^T r by the same columns
        (c0, e),
        (c1, e),
        (c2, e),
        (q, e),
        (c5, e),
    ];
    for (sum, (a, b)) in sums.iter_mut().zip(products) {
        *sum = fma(a, b, *sum);
    }
}

/// The sums of [`linearize_pinhole`], in the order of [`add_pinhole_products`]: with `q` the pair of column 4 (`fx /
/// z` in the first row) and column 5 (`fy / z` in the second), lane 0 of `q * row_k` is the entry `(k, 4)` and
/// lane 1 the entry `(k, 5)`, and `(4, 5)` is zero, so 15 packed sums hold the 21 entries of `J^T J` and 5 the 6
/// of `J^T r`.
#[derive(Clone, Copy, Default)]
struct PinholeSums {
    sums: [f64x2; 20],
}

impl PinholeSums {
    /// Add one point's operands (see [`add_pinhole_products`]).
    #[inline(always)]
    fn add(&mut self, operands: &[f64x2; 6]) {
        add_pinhole_products(&mut self.sums, operands, |a, b, s| s + a * b);
    }

    /// `(J^T J, J^T r)` in the `(w, d)` parametrization.
    fn matrices(&self) -> (Matrix6<f64>, Vector6<f64>) {
        let s = &self.sums;
        let mut a = Matrix6::zeros();
        let mut set = |i: usize, j: usize, v: f64| {
            a[(i, j)] = v;
            a[(j, i)] = v;
        };
        let mut k = 0;
        for i in 0..3 {
            for j in i..3 {
                set(i, j, s[k].reduce_add());
                k += 1;
            }
            set(i, 5, s[6 + i].reduce_add());
            let [to4, to5] = s[10 + i].to_array();
            set(i, 3, to4);
            set(i, 4, to5);
        }
        set(5, 5, s[9].reduce_add());
        let [d44, d55] = s[13].to_array();
        let [to4, to5] = s[14].to_array();
        set(3, 3, d44);
        set(4, 4, d55);
        set(3, 5, to4);
        set(4, 5, to5);
        let [g3, g4] = s[18].to_array();
        let g = Vector6::new(
            s[15].reduce_add(),
            s[16].reduce_add(),
            s[17].reduce_add(),
            g3,
            g4,
            s[19].reduce_add(),
        );
        (a, g)
    }
}

/// `J^T J` and `J^T r` of the increment `(w, d)`, `d = dt + t x w`, in the increment `(w, dt)` of [`apply_step`]:
/// `(w, d) = M (w, dt)` with `M = [[I, 0], [T, I]]`, `T = [t]x`, so `J = J' M`. With `J'^T J' = [[P, Q], [Q^T,
/// S]]` by blocks: `J^T J = [[P + Q T + (Q T)^T + T^T S T, Q + T^T S], [., S]]` and `J^T r = (g_w + T^T g_d,
/// g_d)`.
fn from_camera_increment(
    (normal, gradient): &(Matrix6<f64>, Vector6<f64>),
    t: &Vector3<f64>,
) -> (Matrix6<f64>, Vector6<f64>) {
    let tx = t.cross_matrix();
    let p = normal.fixed_view::<3, 3>(0, 0);
    let q = normal.fixed_view::<3, 3>(0, 3);
    let s = normal.fixed_view::<3, 3>(3, 3);
    let qt = q * tx;
    let ts = tx.transpose() * s;
    let rotation = p + qt + qt.transpose() + ts * tx;
    let cross = q + ts;
    let mut a = *normal;
    a.fixed_view_mut::<3, 3>(0, 0).copy_from(&rotation);
    a.fixed_view_mut::<3, 3>(0, 3).copy_from(&cross);
    a.fixed_view_mut::<3, 3>(3, 0).copy_from(&cross.transpose());
    let mut g = *gradient;
    let gw = gradient.fixed_rows::<3>(0) + tx.transpose() * gradient.fixed_rows::<3>(3);
    g.fixed_rows_mut::<3>(0).copy_from(&gw);
    (a, g)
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
pub(crate) fn apply_step(pose: &Pose, step: &Vector6<f64>) -> Pose {
    let w = Vector3::new(step[0], step[1], step[2]);
    let dt = Vector3::new(step[3], step[4], step[5]);
    Pose::new(matrix_from_rvec(&w) * pose.rotation, pose.translation + dt)
}

/// MINPACK's gtol test: the largest cosine between a Jacobian column and the residual vector.
fn gradient_cosine(a: &Matrix6<f64>, g: &Vector6<f64>, cost: f64) -> f64 {
    let rnorm = (2.0 * cost).sqrt();
    (0..6)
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
/// With `final_step`, a damped iteration whose next correction would leave a negligible decrease applies that
/// last Gauss-Newton correction without a pass over the points to verify it, as a classical adjustment applies
/// its last correction. The decrease left after the step is estimated from the observed rate: with `d_k` the
/// predicted decrease of step `k` relative to the cost, the next is taken as `d_k * (d_k / d_(k-1))` (exact for
/// linear convergence, an overestimate for the quadratic convergence near a small-residual minimum), and the
/// step is applied unverified when that is below `relative_cost_tolerance` (light damping only). The
/// linearization returned is then the one before the step ([`Minimum::corrected`]); the caller evaluates the cost
/// at the pose.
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
    let mut pose = start;
    let mut at = linearize(&pose);
    if !at.cost.is_finite() {
        return None;
    }
    let (mut cost, mut a, mut g) = (at.cost, at.normal, at.gradient);
    let mut lambda = if damped {
        options.initial_lambda.max(0.0)
    } else {
        0.0
    };
    let mut nu = 2.0;
    let mut iterations = 0;
    let mut corrected = None;
    let mut previous_predicted = f64::NAN; // no rate before the second step
    let termination = loop {
        if cost == 0.0 || gradient_cosine(&a, &g, cost) <= options.gradient_tolerance {
            break Termination::GradientTolerance;
        }
        if iterations >= options.max_iterations {
            break Termination::MaxIterations;
        }
        iterations += 1;
        let max_diag = (0..6).map(|k| a[(k, k)]).fold(0.0, f64::max);
        if max_diag.is_nan() || max_diag <= 0.0 {
            break Termination::NoProgress;
        }
        let mut m = a;
        let ridge = if damped { lambda } else { 1e-14 };
        for k in 0..6 {
            m[(k, k)] += ridge * a[(k, k)].max(1e-12 * max_diag);
        }
        let Some(chol) = Ldlt::new(&m) else {
            if !damped {
                break Termination::NoProgress;
            }
            lambda = if lambda > 0.0 { lambda * nu } else { 1e-12 };
            nu *= 2.0;
            if lambda > MAX_LAMBDA {
                break Termination::NoProgress;
            }
            continue;
        };
        let step = chol.solve(&(-g));
        if step.norm() <= options.step_tolerance * (1.0 + pose.translation.norm()) {
            break Termination::StepTolerance;
        }
        // The decrease the linear model predicts for this step; when the damping is light and it is below the
        // cost tolerance, the minimum is reached to that tolerance without a pass over the points to try it.
        let predicted = -(g.dot(&step) + 0.5 * step.dot(&(a * step)));
        let relative = predicted / cost;
        let next = relative * (relative / previous_predicted);
        previous_predicted = relative;
        if damped && lambda < LIGHT_DAMPING {
            if final_step && next <= options.relative_cost_tolerance {
                let newton = Ldlt::new(&a).map_or(step, |c| c.solve(&(-g)));
                corrected = Some(pose);
                pose = apply_step(&pose, &newton);
                break Termination::CostTolerance;
            }
            if predicted <= options.relative_cost_tolerance * cost {
                break Termination::CostTolerance;
            }
        }
        if !damped {
            // Gauss-Newton: the full step, halved until the cost decreases.
            let mut scale = 1.0;
            let mut accepted = None;
            for _ in 0..=MAX_HALVINGS {
                let trial = apply_step(&pose, &(step * scale));
                let c = cost_at(&trial);
                if c.is_finite() && c < cost {
                    accepted = Some((trial, c));
                    break;
                }
                scale *= 0.5;
            }
            let Some((trial, _)) = accepted else {
                break Termination::NoProgress;
            };
            let previous = cost;
            pose = trial;
            at = linearize(&pose);
            (cost, a, g) = (at.cost, at.normal, at.gradient);
            if previous - cost <= options.relative_cost_tolerance * previous {
                break Termination::CostTolerance;
            }
            continue;
        }
        // The trial is linearized at once (one pass over the points instead of a cost pass and, on success, a
        // linearization pass); a rejected trial's normal matrix is dropped.
        let trial = apply_step(&pose, &step);
        let trial_at = linearize(&trial);
        let trial_cost = trial_at.cost;
        if trial_cost.is_finite() && trial_cost < cost {
            let decrease = cost - trial_cost;
            let rho = if predicted > 0.0 {
                decrease / predicted
            } else {
                1.0
            };
            let previous = cost;
            pose = trial;
            at = trial_at;
            (cost, a, g) = (at.cost, at.normal, at.gradient);
            lambda *= (1.0 - (2.0 * rho - 1.0).powi(3)).max(1.0 / 3.0);
            nu = 2.0;
            if decrease <= options.relative_cost_tolerance * previous {
                break Termination::CostTolerance;
            }
        } else {
            lambda = if lambda > 0.0 { lambda * nu } else { 1e-12 };
            nu *= 2.0;
            if lambda > MAX_LAMBDA {
                break Termination::NoProgress;
            }
        }
    };
    Some(Minimum {
        pose,
        iterations,
        termination,
        at,
        corrected,
    })
}

/// Where [`minimize_pose`] stopped: the pose, the steps solved, why it stopped, and the linearization at the pose
/// (at [`Minimum::corrected`] when that is set).
pub(crate) struct Minimum {
    pub(crate) pose: Pose,
    pub(crate) iterations: usize,
    pub(crate) termination: Termination,
    pub(crate) at: Linearization,
    /// The pose before a last correction applied unverified (`final_step`), where `at` was computed.
    pub(crate) corrected: Option<Pose>,
}

/// The norms of `n` residuals.
fn norms(n: usize, residual: impl Fn(usize) -> Vector2<f64>) -> Vec<f64> {
    (0..n).map(|i| residual(i).norm()).collect()
}

/// The residual norms of [`pinhole_error`] over all points, in one loop (on AVX-512 eight points a step,
/// [`pinhole_avx512`], or on AVX2 with FMA four, [`pinhole_avx2`], when the processor has them).
#[allow(unsafe_code)]
fn pinhole_residual_norms(
    pose: &Pose,
    xs: &[Vector3<f64>],
    pixels: &[Vector2<f64>],
    camera: &Pinhole,
) -> Vec<f64> {
    #[cfg(target_arch = "x86_64")]
    if has_avx2_fma() {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the function's only requirement is a processor with AVX-512F, AVX2 and FMA, checked here.
            return unsafe { pinhole_avx512::pinhole_residual_norms(pose, xs, pixels, camera) };
        }
        // SAFETY: the function's only requirement is a processor with AVX2 and FMA, checked just above.
        return unsafe { pinhole_avx2::pinhole_residual_norms(pose, xs, pixels, camera) };
    }
    xs.iter()
        .zip(pixels)
        .map(|(x, px)| pinhole_error(pose, x, px, camera).norm())
        .collect()
}

/// The refinement of one pose on the normalized scene: `linearize_all` gives the cost, `J^T J` and `J^T r` over
/// all points at a pose, `residual_norms` the norm of every point's residual.
fn run<L, E>(
    start: &Pose,
    (sim, xs): (&Similarity, &[Vector3<f64>]),
    options: &LmOptions,
    prior: Option<(&PosePrior, f64)>,
    linearize_all: L,
    residual_norms: E,
) -> LmResult
where
    L: Fn(&Pose, &[Vector3<f64>]) -> Linearization,
    E: Fn(&Pose, &[Vector3<f64>]) -> Vec<f64>,
{
    let n = xs.len();
    // The prior's rows are added to the observations' (the prior's centre moves with the normalization).
    let prior = prior.map(|(p, weight)| (p.normalized(sim), weight));
    let Some(found) = minimize_pose(
        sim.pose_to_normalized(start),
        options,
        true,
        true,
        |p| {
            let mut at = linearize_all(p, xs);
            if let Some((prior, weight)) = &prior {
                prior.accumulate(p, *weight, &mut at.cost, &mut at.normal, &mut at.gradient);
            }
            at
        },
        // the damped iteration takes the cost from the linearization of each trial
        |p| linearize_all(p, xs).cost + prior.map_or(0.0, |(q, w)| q.cost(p, w)),
    ) else {
        return invalid(start, n);
    };
    let Minimum {
        mut pose,
        iterations,
        termination,
        at,
        corrected,
    } = found;
    // the residual norms, their sum of squares and the cost (with the prior's share) at a pose
    let residuals_at = |pose: &Pose| -> (Vec<f64>, f64, f64) {
        let r = residual_norms(pose, xs);
        let sq = r.iter().map(|r| r * r).sum::<f64>();
        let cost = 0.5 * sq + prior.map_or(0.0, |(q, w)| q.cost(pose, w));
        (r, sq, cost)
    };
    let (mut residuals, mut sq, mut cost) = residuals_at(&pose);
    let mut linearized = pose;
    match corrected {
        // the last correction did not lower the cost beyond rounding: the pose before it stands
        Some(before) if cost.is_nan() || cost > at.cost * (1.0 + 1e-12) => {
            pose = before;
            linearized = before;
            (residuals, sq, cost) = residuals_at(&pose);
        }
        Some(before) => linearized = before,
        None => {}
    }
    let rms = (sq / n as f64).sqrt();
    let information = (at.complete && prior.is_none())
        .then(|| normal_to_original(&at.normal, &linearized.rotation, &sim.centroid, sim.scale));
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

/// `J^T J` of the normalized scene's parametrization `(w, t')` in the original one `(w, t)`: the same pose
/// perturbed has `t' = s (t + R c)`, so `dt' = s (dt - [R c]x w)` and `J = J' T` with
/// `T = [[I, 0], [-s [R c]x, s I]]`.
pub(crate) fn normal_to_original(
    normal: &Matrix6<f64>,
    rotation: &nalgebra::Matrix3<f64>,
    centroid: &Vector3<f64>,
    scale: f64,
) -> Matrix6<f64> {
    // by 3 x 3 blocks, N = [[A, B], [B^T, C]] and K = -s [R c]x: T^T N T =
    // [[A + B K + (B K)^T + K^T C K, s (B + K^T C)], [s (B + K^T C)^T, s^2 C]]
    let k = -(rotation * centroid).cross_matrix() * scale;
    let a = normal.fixed_view::<3, 3>(0, 0).into_owned();
    let b = normal.fixed_view::<3, 3>(0, 3).into_owned();
    let c = normal.fixed_view::<3, 3>(3, 3).into_owned();
    let (bk, ck) = (b * k, c * k);
    let top_left = a + bk + bk.transpose() + k.transpose() * ck;
    let top_right = (b + ck.transpose()) * scale;
    let mut out = Matrix6::zeros();
    out.fixed_view_mut::<3, 3>(0, 0).copy_from(&top_left);
    out.fixed_view_mut::<3, 3>(0, 3).copy_from(&top_right);
    out.fixed_view_mut::<3, 3>(3, 0)
        .copy_from(&top_right.transpose());
    out.fixed_view_mut::<3, 3>(3, 3)
        .copy_from(&(c * (scale * scale)));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_blockwise_change_of_frame_is_the_full_product() {
        let mut rng = Rng::new(12);
        let m = Matrix6::from_fn(|_, _| rng.uniform_in(-1.0, 1.0));
        let normal = m * m.transpose();
        let rotation = matrix_from_rvec(&Vector3::new(0.3, -1.2, 0.7));
        let centroid = Vector3::new(1e3, -2e3, 5e2);
        let scale = 0.013;
        let k = -(rotation * centroid).cross_matrix() * scale;
        let mut t = Matrix6::identity();
        t.fixed_view_mut::<3, 3>(3, 0).copy_from(&k);
        t.fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&(nalgebra::Matrix3::identity() * scale));
        let full = t.transpose() * normal * t;
        let blocks = normal_to_original(&normal, &rotation, &centroid, scale);
        assert!(
            (blocks - full).norm() <= 1e-13 * full.norm(),
            "{}",
            (blocks - full).norm()
        );
    }
    use crate::camera::Pinhole;
    use crate::pose::rotation_angle;
    use crate::rng::Rng;

    fn scene(rng: &mut Rng, n: usize, scale: f64) -> (Pose, Vec<Vector3<f64>>) {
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

    fn numeric_jacobian(f: impl Fn(&Pose) -> Vector2<f64>, pose: &Pose) -> Matrix2x6<f64> {
        let mut j = Matrix2x6::zeros();
        for k in 0..6 {
            let h = 1e-6;
            let mut d = Vector6::zeros();
            d[k] = h;
            let plus = f(&apply_step(pose, &d));
            d[k] = -h;
            let minus = f(&apply_step(pose, &d));
            j.set_column(k, &((plus - minus) / (2.0 * h)));
        }
        j
    }

    #[test]
    fn analytic_jacobians_match_finite_differences() {
        let mut rng = Rng::new(31);
        let cam = Pinhole {
            fx: 800.0,
            fy: 780.0,
            cx: 320.0,
            cy: 240.0,
            skew: 0.5,
        };
        let (pose, pts) = scene(&mut rng, 20, 1.0);
        for x in &pts {
            let px = Vector2::new(300.0, 200.0);
            let (_, ja) = reprojection_residual(&pose, x, &px, &cam);
            let jn = numeric_jacobian(|p| reprojection_residual(p, x, &px, &cam).0, &pose);
            let ja = ja.unwrap();
            assert!((ja - jn).norm() < 1e-6 * ja.norm(), "pixel: {ja} vs {jn}");
            let b = (pose.transform(x) + Vector3::new(0.05, -0.03, 0.02)).normalize();
            let (_, ja) = bearing_residual(&pose, x, &b);
            let jn = numeric_jacobian(|p| bearing_residual(p, x, &b).0, &pose);
            let ja = ja.unwrap();
            assert!((ja - jn).norm() < 1e-6 * ja.norm(), "bearing: {ja} vs {jn}");
        }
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
            let direct = crate::precision::information_matrix(&res.pose, &pts, obs).unwrap();
            let from_lm = res.information.expect("every point imaged");
            // the refinement's last linearization may sit one negligible correction before the pose
            assert!(
                (from_lm - direct).norm() <= 1e-6 * direct.norm(),
                "{from_lm} vs {direct}"
            );
        }
    }

    #[test]
    fn the_pinhole_loop_equals_the_generic_one() {
        let mut rng = Rng::new(34);
        let cam = Pinhole {
            fx: 810.0,
            fy: 790.0,
            cx: 320.0,
            cy: 240.0,
            skew: 0.0,
        };
        let (pose, mut pts) = scene(&mut rng, 69, 1.0);
        // behind the camera, inside a full step of every loop (and the last point behind too)
        pts.insert(33, pose.inverse().transform(&Vector3::new(0.5, 0.2, -3.0)));
        pts.push(pose.inverse().transform(&Vector3::new(-0.4, 0.1, -2.0)));
        let pixels: Vec<_> = pts
            .iter()
            .map(|x| {
                cam.project(&pose.transform(x))
                    .unwrap_or(Vector2::new(10.0, 20.0))
                    + Vector2::new(rng.uniform_in(-1.0, 1.0), rng.uniform_in(-1.0, 1.0))
            })
            .collect();
        // the dispatched sums (AVX-512 or AVX2 where the processor has them, four or two points a step: 71 points
        // make several blocks and a short last step) against the SSE2 loop
        let (sse2, dispatched) = (
            pinhole_sums_sse2(&pose, &pts, &pixels, &cam),
            pinhole_sums(&pose, &pts, &pixels, &cam),
        );
        let (a, b) = (sse2.1.matrices(), dispatched.1.matrices());
        assert!(
            (a.0 - b.0).norm() <= 1e-12 * a.0.norm() && (a.1 - b.1).norm() <= 1e-12 * a.1.norm()
        );
        assert!((sse2.0 - dispatched.0).abs() <= 1e-12 * sse2.0 && sse2.2 == dispatched.2);
        // and the AVX2 loop alone, where the dispatch above took AVX-512
        #[cfg(target_arch = "x86_64")]
        if has_avx2_fma() {
            #[allow(unsafe_code)]
            // SAFETY: AVX2 and FMA are checked just above.
            let avx2 = unsafe { pinhole_avx2::pinhole_sums(&pose, &pts, &pixels, &cam) };
            let c = avx2.1.matrices();
            assert!(
                (a.0 - c.0).norm() <= 1e-12 * a.0.norm()
                    && (a.1 - c.1).norm() <= 1e-12 * a.1.norm()
            );
            assert!((sse2.0 - avx2.0).abs() <= 1e-12 * sse2.0 && sse2.2 == avx2.2);
        }
        // the dispatched residual norms (four points a step on AVX2) against the scalar residuals
        let norms = pinhole_residual_norms(&pose, &pts, &pixels, &cam);
        assert_eq!(norms.len(), pts.len());
        for ((x, px), norm) in pts.iter().zip(&pixels).zip(&norms) {
            let scalar = pinhole_error(&pose, x, px, &cam).norm();
            assert!(
                (norm - scalar).abs() <= 1e-9 * scalar.max(1.0),
                "{norm} {scalar}"
            );
        }
        assert!(norms.contains(&BEHIND_CAMERA_RESIDUAL_PX));
        #[cfg(target_arch = "x86_64")]
        if has_avx2_fma() {
            #[allow(unsafe_code)]
            // SAFETY: AVX2 and FMA are checked just above.
            let avx2 = unsafe { pinhole_avx2::pinhole_residual_norms(&pose, &pts, &pixels, &cam) };
            assert_eq!(avx2.len(), norms.len());
            for (a, b) in avx2.iter().zip(&norms) {
                assert!((a - b).abs() <= 1e-9 * b.max(1.0), "{a} {b}");
            }
        }
        let fast = linearize_pinhole(&pose, &pts, &pixels, &cam);
        let generic = linearize(&pose, &pts, &|p, xs, i| {
            reprojection_residual(p, &xs[i], &pixels[i], &cam)
        });
        assert!((fast.cost - generic.cost).abs() <= 1e-12 * generic.cost);
        assert!((fast.normal - generic.normal).norm() <= 1e-12 * generic.normal.norm());
        assert!((fast.gradient - generic.gradient).norm() <= 1e-12 * generic.gradient.norm());
        assert!(!fast.complete && !generic.complete);
        for (x, px) in pts.iter().zip(&pixels) {
            let (a, b) = (
                pinhole_error(&pose, x, px, &cam),
                reprojection_error(&pose, x, px, &cam),
            );
            assert!((a - b).norm() <= 1e-9 * (1.0 + b.norm()), "{a} vs {b}");
        }
    }

    #[test]
    fn the_largest_eigenvalue_in_closed_form_matches_the_iterative_one() {
        let mut rng = Rng::new(35);
        for k in 0..2000 {
            let q = rng.rotation();
            let scale = [1e-8, 1.0, 1e6][k % 3];
            let d = nalgebra::Matrix3::from_diagonal(&Vector3::new(
                rng.uniform_in(0.0, 2.0),
                rng.uniform_in(0.0, 2.0) * [1.0, 1e-9, 1.0][k % 3],
                [rng.uniform_in(0.0, 2.0), 1.0, 0.0][k % 3],
            )) * scale;
            let a = q * d * q.transpose();
            let a = (a + a.transpose()) * 0.5;
            let want = nalgebra::SymmetricEigen::new(a).eigenvalues.max();
            let got = largest_symmetric_eigenvalue(&a);
            assert!((got - want).abs() <= 1e-12 * a.norm(), "{got} vs {want}");
        }
    }

    #[test]
    fn points_behind_the_camera_give_a_finite_penalty() {
        let cam = Pinhole::new(800.0, 800.0, 320.0, 240.0);
        let pose = Pose::identity();
        let x = Vector3::new(0.0, 0.0, -5.0);
        let (r, j) = reprojection_residual(&pose, &x, &Vector2::new(320.0, 240.0), &cam);
        assert_eq!(r.norm(), BEHIND_CAMERA_RESIDUAL_PX);
        assert!(j.is_none());
        let (r, j) = bearing_residual(&pose, &x, &Vector3::z());
        assert_eq!(r.norm(), BEHIND_CAMERA_RESIDUAL_TANGENT);
        assert!(j.is_none());
        let mismatched = refine_bearings(&pose, &[x, x], &[Vector3::z()], &LmOptions::default());
        assert_eq!(mismatched.termination, Termination::InvalidInput);
    }
}

/// What a pose is measured against: pixels through a camera, or unit bearings.
#[derive(Clone, Copy)]
pub enum Observations<'a> {
    /// Pixels and the camera that measured them.
    Pixels(&'a [Vector2<f64>], &'a dyn CameraModel),
    /// Bearings in the camera frame.
    Bearings(&'a [Vector3<f64>]),
}

/// The largest standard deviation (radians) of the rotation over all axes: the square root of the largest
/// eigenvalue of the rotation block of a pose covariance.
pub fn max_rotation_std(covariance: &Matrix6<f64>) -> f64 {
    let block = covariance.fixed_view::<3, 3>(0, 0).into_owned();
    largest_symmetric_eigenvalue(&block).max(0.0).sqrt()
}

/// The largest eigenvalue of a symmetric 3 x 3 matrix in closed form ([`symmetric_eigenvalues`]); accurate to
/// rounding relative to the matrix's norm, like an iterative solver, for the largest eigenvalue (the smaller ones
/// lose precision near a double root). The largest diagonal entry for a multiple of the identity or a NaN.
pub fn largest_symmetric_eigenvalue(a: &nalgebra::Matrix3<f64>) -> f64 {
    symmetric_eigenvalues(a).map_or(a[(0, 0)].max(a[(1, 1)]).max(a[(2, 2)]), |l| l[0])
}
