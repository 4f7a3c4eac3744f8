//! POSIT (Pose from Orthography and Scaling with ITerations) and its coplanar version:
//! - D. F. DeMenthon, L. S. Davis, "Model-based object pose in 25 lines of code", IJCV 15:123-141, 1995
//!   (non-coplanar points);
//! - D. Oberkampf, D. F. DeMenthon, L. S. Davis, "Iterative pose estimation using coplanar feature points",
//!   CVIU 63(3):495-511, 1996 (coplanar points).
//!
//! With a reference point `M_0` of image `(x_0, y_0)` (normalized coordinates, focal length 1) and the object
//! vectors `A_i = M_0 M_i`, the perspective projection satisfies the fundamental equations of DeMenthon & Davis
//! (their Section 3)
//! `A_i . I = x_i (1 + eps_i) - x_0`, `A_i . J = y_i (1 + eps_i) - y_0`, with `I = i / Z_0`, `J = j / Z_0`
//! (`i`, `j` the first two rows of `R`, `Z_0` the depth of `M_0`) and `eps_i = A_i . k / Z_0`. With the
//! `eps_i` fixed the equations are those of a scaled orthographic projection (POS), linear in `I` and `J`:
//! `I = B x'`, `J = B y'` with `B` the pseudo-inverse of the object matrix `A` (Section 4). POSIT starts with
//! `eps_i = 0`, takes `s = sqrt(|I| |J|)`, `i = I / |I|`, `j = J / |J|`, `k = i x j`, `Z_0 = 1 / s`, updates
//! the `eps_i` and repeats until they, and with them the corrected image points, stop changing (Section 5).
//!
//! For coplanar points `A` has rank 2 and POS determines `I` and `J` only up to multiples of the unit normal
//! `u` of the object plane (Oberkampf et al., Section 3): `I = I_0 + lambda u`, `J = J_0 + mu u` with
//! `I_0 = B x'`, `J_0 = B y'` (rank-2 pseudo-inverse). `|I| = |J|` and `I . J = 0` give
//! `(lambda + i mu)^2 = |J_0|^2 - |I_0|^2 - 2 i I_0 . J_0`, two opposite solutions: the two branches of the
//! planar ambiguity (a plane tilted towards or away from the camera). The first step opens both branches; each
//! branch then keeps, at every later step, the one of its two POS solutions with the smaller image error, and a
//! branch whose pose puts a point behind the camera is dropped (Section 4). Both final poses are returned, the
//! one with the smaller image error first.
//!
//! Points whose bearings have `b_z <= 0` have no normalized image point and are left out.

use crate::geometry::shape::is_coplanar;
use crate::pose::{nearest_rotation, Pose};
use crate::report::{Stat, Stats};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

/// Default cap on the iterations.
pub const DEFAULT_MAX_ITERATIONS: usize = 1000;
/// Default tolerance: stop when no `eps_i` changes by more than this.
pub const DEFAULT_TOLERANCE: f64 = 1e-14;
/// Bearings with `b_z / |b|` at or below this have no normalized image point.
const MIN_BEARING_Z: f64 = 1e-9;
/// Singular values of the object matrix below this fraction of the largest count as zero.
const RANK_TOLERANCE: f64 = 1e-9;

/// Options of POSIT.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PositOptions {
    /// Cap on the iterations (default [`DEFAULT_MAX_ITERATIONS`]).
    pub max_iterations: usize,
    /// Stop when the largest change of an `eps_i` is below this (default [`DEFAULT_TOLERANCE`]).
    pub tolerance: f64,
}

impl Default for PositOptions {
    fn default() -> Self {
        Self {
            max_iterations: DEFAULT_MAX_ITERATIONS,
            tolerance: DEFAULT_TOLERANCE,
        }
    }
}

/// The outcome of one POSIT run (one branch for coplanar points).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PositResult {
    /// The final pose.
    pub pose: Pose,
    /// Iterations taken.
    pub iterations: usize,
    /// Sum of squared normalized image errors of the final pose.
    pub image_error: f64,
    /// Whether the `eps_i` stopped changing before the cap.
    pub converged: bool,
}

/// POSIT for non-coplanar points, Oberkampf et al.'s coplanar POSIT (both branches) for coplanar points: every
/// final pose, the smaller image error first.
pub fn posit(points: &[Vector3<f64>], bearings: &[Vector3<f64>]) -> Vec<Pose> {
    posit_with(points, bearings, &PositOptions::default())
        .into_iter()
        .map(|r| r.pose)
        .collect()
}

/// [`posit`] with options and the reports of every final pose.
pub fn posit_with(
    points: &[Vector3<f64>],
    bearings: &[Vector3<f64>],
    options: &PositOptions,
) -> Vec<PositResult> {
    if points.len() != bearings.len() || points.len() < 4 {
        return Vec::new();
    }
    if is_coplanar(points) {
        posit_coplanar(points, bearings, options)
    } else {
        posit_noncoplanar(points, bearings, options)
            .into_iter()
            .collect()
    }
}

/// The object and image data of POSIT: the reference point, the object vectors and the image points.
struct Setup {
    /// The reference object point `M_0`.
    reference: Vector3<f64>,
    /// Its normalized image point `(x_0, y_0)`.
    reference_image: (f64, f64),
    /// The object vectors `A_i = M_i - M_0` of the other points, rows of `A`.
    vectors: Vec<Vector3<f64>>,
    /// Their normalized image points.
    image: Vec<(f64, f64)>,
    /// Every used object point and its image (for the image error).
    all_points: Vec<Vector3<f64>>,
    all_image: Vec<(f64, f64)>,
}

impl Setup {
    /// The points in front of the camera; the reference is the one nearest their centroid (any point works, a
    /// central one keeps the object vectors short).
    fn new(points: &[Vector3<f64>], bearings: &[Vector3<f64>]) -> Option<Self> {
        let mut all_points = Vec::new();
        let mut all_image = Vec::new();
        for (p, b) in points.iter().zip(bearings) {
            let ok = p.iter().chain(b.iter()).all(|v| v.is_finite());
            if ok && b.z > MIN_BEARING_Z * b.norm() {
                all_points.push(*p);
                all_image.push((b.x / b.z, b.y / b.z));
            }
        }
        if all_points.len() < 4 {
            return None;
        }
        let centroid = all_points.iter().sum::<Vector3<f64>>() / all_points.len() as f64;
        let reference_index = (0..all_points.len())
            .min_by(|&a, &b| {
                (all_points[a] - centroid)
                    .norm_squared()
                    .total_cmp(&(all_points[b] - centroid).norm_squared())
            })
            .unwrap_or(0);
        let reference = all_points[reference_index];
        let reference_image = all_image[reference_index];
        let mut vectors = Vec::new();
        let mut image = Vec::new();
        for (i, (p, q)) in all_points.iter().zip(&all_image).enumerate() {
            if i != reference_index {
                vectors.push(p - reference);
                image.push(*q);
            }
        }
        Some(Self {
            reference,
            reference_image,
            vectors,
            image,
            all_points,
            all_image,
        })
    }

    /// The object matrix `A` (one row per object vector) and its SVD pieces: the pseudo-inverse of the given
    /// rank and the right singular vector of the smallest singular value. `None` below that rank.
    fn pseudo_inverse(&self, rank: usize) -> Option<(DMatrix<f64>, Vector3<f64>)> {
        let m = self.vectors.len();
        let a = DMatrix::from_fn(m, 3, |i, j| self.vectors[i][j]);
        let svd = a.svd(true, true);
        let (u, v_t) = (svd.u?, svd.v_t?);
        let s = &svd.singular_values;
        let mut order: Vec<usize> = (0..s.len()).collect();
        order.sort_by(|&x, &y| s[y].total_cmp(&s[x]));
        if order.len() < rank || s[order[0]].is_nan() || s[order[0]] <= 0.0 {
            return None;
        }
        if s[order[rank - 1]] <= RANK_TOLERANCE * s[order[0]] {
            return None;
        }
        let mut b = DMatrix::zeros(3, m);
        for &k in &order[..rank] {
            b += v_t.row(k).transpose() * u.column(k).transpose() / s[k];
        }
        // The null direction: the right singular vector orthogonal to the kept ones.
        let kept: Vec<Vector3<f64>> = order[..2]
            .iter()
            .map(|&k| Vector3::new(v_t[(k, 0)], v_t[(k, 1)], v_t[(k, 2)]))
            .collect();
        let normal = kept[0].cross(&kept[1]).normalize();
        Some((b, normal))
    }

    /// The corrected image vectors `x'_i = x_i (1 + eps_i) - x_0`, `y'_i` likewise.
    fn corrected(&self, eps: &DVector<f64>) -> (DVector<f64>, DVector<f64>) {
        let (x0, y0) = self.reference_image;
        let xs = DVector::from_fn(self.image.len(), |i, _| {
            self.image[i].0 * (1.0 + eps[i]) - x0
        });
        let ys = DVector::from_fn(self.image.len(), |i, _| {
            self.image[i].1 * (1.0 + eps[i]) - y0
        });
        (xs, ys)
    }

    /// The pose from `I` and `J` and the next `eps_i`; `None` when `I` or `J` vanish.
    fn pose_from(
        &self,
        i_vec: &Vector3<f64>,
        j_vec: &Vector3<f64>,
    ) -> Option<(Pose, DVector<f64>)> {
        let (ni, nj) = (i_vec.norm(), j_vec.norm());
        if !(ni > 0.0 && nj > 0.0 && ni.is_finite() && nj.is_finite()) {
            return None;
        }
        let scale = (ni * nj).sqrt();
        let i = i_vec / ni;
        let j = j_vec / nj;
        let k = i.cross(&j);
        if k.norm().is_nan() || k.norm() <= 0.0 {
            return None;
        }
        let k = k.normalize();
        let z0 = 1.0 / scale;
        let eps = DVector::from_fn(self.vectors.len(), |n, _| self.vectors[n].dot(&k) / z0);
        let rotation = nearest_rotation(&Matrix3::from_rows(&[
            i.transpose(),
            j.transpose(),
            k.transpose(),
        ]));
        let (x0, y0) = self.reference_image;
        let reference_camera = Vector3::new(x0, y0, 1.0) * z0;
        let pose = Pose::new(rotation, reference_camera - rotation * self.reference);
        pose.translation
            .iter()
            .all(|v| v.is_finite())
            .then_some((pose, eps))
    }

    /// Sum of squared normalized image errors; infinite when a point is not in front of the camera.
    fn image_error(&self, pose: &Pose) -> f64 {
        let mut sum = 0.0;
        for (p, (x, y)) in self.all_points.iter().zip(&self.all_image) {
            let c = pose.transform(p);
            if c.z.is_nan() || c.z <= 0.0 {
                return f64::INFINITY;
            }
            sum += (c.x / c.z - x).powi(2) + (c.y / c.z - y).powi(2);
        }
        sum
    }
}

fn max_change(a: &DVector<f64>, b: &DVector<f64>) -> f64 {
    (a - b).amax()
}

/// DeMenthon & Davis' POSIT for non-coplanar points; `None` when the object matrix has rank below 3 or the
/// iteration breaks down.
pub fn posit_noncoplanar(
    points: &[Vector3<f64>],
    bearings: &[Vector3<f64>],
    options: &PositOptions,
) -> Option<PositResult> {
    let setup = Setup::new(points, bearings)?;
    let (b, _) = setup.pseudo_inverse(3)?;
    let mut eps = DVector::zeros(setup.vectors.len());
    let mut iterations = 0;
    let mut converged = false;
    let mut pose = None;
    while iterations < options.max_iterations {
        let (xs, ys) = setup.corrected(&eps);
        let i_vec: Vector3<f64> = Vector3::from_iterator((&b * xs).iter().copied());
        let j_vec: Vector3<f64> = Vector3::from_iterator((&b * ys).iter().copied());
        let (next_pose, next_eps) = setup.pose_from(&i_vec, &j_vec)?;
        iterations += 1;
        let change = max_change(&next_eps, &eps);
        pose = Some(next_pose);
        eps = next_eps;
        if !change.is_finite() {
            return None;
        }
        if change <= options.tolerance {
            converged = true;
            break;
        }
    }
    let pose = pose?;
    Some(PositResult {
        pose,
        iterations,
        image_error: setup.image_error(&pose),
        converged,
    })
}

/// The two POS solutions for coplanar points from the current `eps_i`: `I = I_0 + lambda u`,
/// `J = J_0 + mu u` with `(lambda + i mu)^2 = |J_0|^2 - |I_0|^2 - 2 i I_0 . J_0`.
fn coplanar_pos(
    setup: &Setup,
    b: &DMatrix<f64>,
    normal: &Vector3<f64>,
    eps: &DVector<f64>,
) -> Vec<(Pose, DVector<f64>)> {
    let (xs, ys) = setup.corrected(eps);
    let i0: Vector3<f64> = Vector3::from_iterator((b * xs).iter().copied());
    let j0: Vector3<f64> = Vector3::from_iterator((b * ys).iter().copied());
    let re = j0.norm_squared() - i0.norm_squared();
    let im = -2.0 * i0.dot(&j0);
    let modulus = re.hypot(im).sqrt();
    let angle = 0.5 * im.atan2(re);
    let (lambda, mu) = (modulus * angle.cos(), modulus * angle.sin());
    [1.0, -1.0]
        .iter()
        .filter_map(|sign| {
            setup.pose_from(
                &(i0 + normal * (sign * lambda)),
                &(j0 + normal * (sign * mu)),
            )
        })
        .collect()
}

/// Oberkampf, DeMenthon & Davis' coplanar POSIT: both branches, the smaller image error first (zero, one or two
/// poses).
pub fn posit_coplanar(
    points: &[Vector3<f64>],
    bearings: &[Vector3<f64>],
    options: &PositOptions,
) -> Vec<PositResult> {
    let Some(setup) = Setup::new(points, bearings) else {
        return Vec::new();
    };
    let Some((b, normal)) = setup.pseudo_inverse(2) else {
        return Vec::new();
    };
    let start = DVector::zeros(setup.vectors.len());
    let mut results = Vec::new();
    // The first step opens the two branches; each is then followed on its own.
    for (first_pose, first_eps) in coplanar_pos(&setup, &b, &normal, &start) {
        let mut pose = first_pose;
        let mut eps = first_eps;
        let mut iterations = 1;
        let mut converged = max_change(&eps, &start) <= options.tolerance;
        while !converged && iterations < options.max_iterations {
            let best = coplanar_pos(&setup, &b, &normal, &eps)
                .into_iter()
                .map(|(p, e)| (setup.image_error(&p), p, e))
                .filter(|(err, _, _)| err.is_finite())
                .min_by(|a, b| a.0.total_cmp(&b.0));
            let Some((_, next_pose, next_eps)) = best else {
                break;
            };
            iterations += 1;
            let change = max_change(&next_eps, &eps);
            pose = next_pose;
            eps = next_eps;
            if !change.is_finite() {
                break;
            }
            converged = change <= options.tolerance;
        }
        let image_error = setup.image_error(&pose);
        if image_error.is_finite() {
            results.push(PositResult {
                pose,
                iterations,
                image_error,
                converged,
            });
        }
    }
    results.sort_by(|a, b| a.image_error.total_cmp(&b.image_error));
    results
}

/// The POSIT poses and the report of the best (`branch`: "non-coplanar" or "coplanar", `poses`, then the best
/// pose's `iterations`, `image_error`, `converged`), as the entry point reports it.
pub fn solve_reporting(points: &[Vector3<f64>], bearings: &[Vector3<f64>]) -> (Vec<Pose>, Stats) {
    let results = posit_with(points, bearings, &PositOptions::default());
    let branch = if is_coplanar(points) {
        "coplanar"
    } else {
        "non-coplanar"
    };
    let mut stats: Stats = vec![
        ("branch", Stat::Text(branch.into())),
        ("poses", Stat::Count(results.len())),
    ];
    if let Some(best) = results.first() {
        stats.push(("iterations", Stat::Count(best.iterations)));
        stats.push(("image_error", Stat::Value(best.image_error)));
        stats.push(("converged", Stat::Text(best.converged.to_string())));
    }
    (results.into_iter().map(|r| r.pose).collect(), stats)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pose::rotation_angle;
    use crate::rng::Rng;

    fn scene(rng: &mut Rng, planar: bool) -> (Pose, Vec<Vector3<f64>>, Vec<Vector3<f64>>) {
        // Planar targets tilted by 30..70 deg (coplanar POSIT cannot hold a nearly frontal plane).
        let rotation = if planar {
            let phi = rng.uniform_in(0.0, std::f64::consts::TAU);
            let tilt = rng.uniform_in(30f64, 70.0).to_radians();
            crate::pose::matrix_from_rvec(&(Vector3::new(phi.cos(), phi.sin(), 0.0) * tilt))
                * crate::pose::matrix_from_rvec(&(Vector3::z() * rng.uniform_in(-3.0, 3.0)))
        } else {
            rng.rotation()
        };
        let pose = Pose::new(rotation, Vector3::new(0.2, -0.1, 20.0));
        let points: Vec<_> = (0..8)
            .map(|_| {
                let z = if planar { 0.0 } else { rng.normal() };
                Vector3::new(rng.normal(), rng.normal(), z)
            })
            .collect();
        let bearings = points
            .iter()
            .map(|p| pose.transform(p).normalize())
            .collect();
        (pose, points, bearings)
    }

    #[test]
    fn far_scenes_are_recovered_exactly() {
        let mut rng = Rng::new(21);
        for planar in [false, true] {
            for _ in 0..20 {
                let (pose, points, bearings) = scene(&mut rng, planar);
                let found = posit(&points, &bearings);
                assert!(
                    found
                        .iter()
                        .any(|p| rotation_angle(&p.rotation, &pose.rotation) < 1e-9),
                    "planar {planar}"
                );
            }
        }
    }

    #[test]
    fn degenerate_input_gives_no_pose() {
        let b = Vector3::new(0.0, 0.0, 1.0);
        let line: Vec<_> = (0..6).map(|i| Vector3::new(i as f64, 0.0, 0.0)).collect();
        assert!(posit(&line, &[b; 6]).is_empty());
        let behind = [-b; 6];
        let pts: Vec<_> = (0..6)
            .map(|i| Vector3::new(i as f64, (i * i) as f64, (i % 2) as f64))
            .collect();
        assert!(posit(&pts, &behind).is_empty());
    }
}
