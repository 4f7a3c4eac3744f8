//! EPnP: V. Lepetit, F. Moreno-Noguer, P. Fua, "EPnP: An Accurate O(n) Solution to the PnP Problem",
//! IJCV 81(2):155-166, 2009.
//!
//! Every world point is a barycentric combination of four control points (three for a planar scene, the
//! paper's Section 3.4): `X_i = sum_j alpha_ij c_j`, `sum_j alpha_ij = 1` (eq. 1). The control points are the
//! centroid and the centroid plus the principal axes scaled by the square roots of the principal variances.
//! The camera-frame control points stack into a 12-vector (9 planar) `x` with `M x = 0` (eq. 7), two rows per
//! point from its normalized image coordinates `(u, v) = (b_x / b_z, b_y / b_z)` (eq. 5-6; points with
//! `b_z <= 0` carry no such row and are skipped). `x = sum_k beta_k v_k` over the eigenvectors of `M^T M` of
//! the smallest eigenvalues (eq. 8), and the betas come from the preserved control-point distances
//! `|c^c_a - c^c_b|^2 = |c^w_a - c^w_b|^2` (eq. 9-10):
//! - N = 1: `beta = sum |v_a - v_b| |c_a - c_b| / sum |v_a - v_b|^2` (Section 3.3, case N = 1);
//! - N = 2 and N = 3: the linearization on the products `beta_kl = beta_k beta_l` (eq. 13 and its N = 3 analog);
//! - N = 4: the paper code's approximation on `beta_11, beta_12, beta_13, beta_14`, and the relinearization of
//!   the paper's Section 3.3 (exact on noise-free 4-point scenes, where the null space is four-dimensional);
//! - planar (three control points, three distances): N = 1, N = 2 (three equations, three unknowns) and N = 3
//!   by Gauss-Newton from the N = 2 estimate.
//!
//! Every estimate is refined by Gauss-Newton on the distance residuals over all betas (Section 3.5, eq. 15),
//! the pose follows from the camera-frame points by absolute orientation ([`crate::geometry::rigid::fit_rigid`]), and the
//! candidates are ranked by their angular reprojection error. World points are centred and scaled internally.

use crate::geometry::angular::bearing_cost;
use crate::geometry::frame::Frame;
use crate::geometry::rigid::fit_rigid;
use crate::geometry::shape::{is_coplanar, principal_axes};
use crate::pose::{rotation_angle as rotation_angle_between, Pose};
use nalgebra::{DMatrix, DVector, Matrix4, SymmetricEigen, Vector3, Vector4};

/// Gauss-Newton iterations on the betas (the paper's code uses 5; exact data converges quadratically).
const BETA_GN_ITERATIONS: usize = 50;

/// Bearings with `b_z / |b|` at or below this give no image row (normalized coordinates undefined).
const MIN_BEARING_Z: f64 = 1e-9;

/// The EPnP poses, best (least angular reprojection error) first; empty on degenerate input.
pub fn epnp(points: &[Vector3<f64>], bearings: &[Vector3<f64>]) -> Vec<Pose> {
    if points.len() != bearings.len() || points.len() < 4 {
        return Vec::new();
    }
    let Some(sim) = Frame::normalizing(points, 3f64.sqrt()) else {
        return Vec::new();
    };
    let xs = sim.apply_all(points);
    let Some(frame) = ControlFrame::new(&xs) else {
        return Vec::new();
    };
    let Some(null) = null_space(&frame, bearings) else {
        return Vec::new();
    };
    let pairs = frame.pairs();
    let rho: Vec<f64> = pairs
        .iter()
        .map(|&(a, b)| (frame.world[a] - frame.world[b]).norm_squared())
        .collect();
    let diffs = NullDiffs::new(&null, &pairs);

    let mut candidates: Vec<(f64, Pose)> = Vec::new();
    for mut betas in initial_betas(&diffs, &rho) {
        gauss_newton(&diffs, &rho, &mut betas);
        if let Some(pose) = pose_from_betas(&frame, &null, &betas, &xs, bearings) {
            let pose = sim.pose_to_original(&pose);
            let cost = bearing_cost(&pose, points, bearings);
            if cost.is_finite() {
                candidates.push((cost, pose));
            }
        }
    }
    candidates.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out: Vec<Pose> = Vec::new();
    for (_, pose) in candidates {
        let scale = 1.0 + pose.center().norm();
        if !out.iter().any(|q| {
            rotation_angle_between(&q.rotation, &pose.rotation) < 1e-9
                && (q.center() - pose.center()).norm() < 1e-9 * scale
        }) {
            out.push(pose);
        }
    }
    out
}

/// Control points and barycentric coordinates of the (normalized) world points.
struct ControlFrame {
    /// The world control points: 4, or 3 for a planar scene.
    world: Vec<Vector3<f64>>,
    /// `alphas[i][j]`: the weight of control point j in point i.
    alphas: Vec<Vec<f64>>,
}

impl ControlFrame {
    fn new(xs: &[Vector3<f64>]) -> Option<Self> {
        let (centroid, variances, axes) = principal_axes(xs)?;
        let k = if is_coplanar(xs) { 3 } else { 4 };
        let mut world = vec![centroid];
        let mut scales = Vec::new();
        for a in 0..k - 1 {
            let s = variances[a].sqrt();
            if s.is_nan() || s <= 0.0 {
                return None;
            }
            world.push(centroid + axes.column(a) * s);
            scales.push(s);
        }
        // The axes are orthonormal, so the barycentric coordinates are projections on them (eq. 1).
        let alphas = xs
            .iter()
            .map(|x| {
                let d = x - centroid;
                let rest: Vec<f64> = (0..k - 1)
                    .map(|a| axes.column(a).dot(&d) / scales[a])
                    .collect();
                let mut row = vec![1.0 - rest.iter().sum::<f64>()];
                row.extend(rest);
                row
            })
            .collect();
        Some(Self { world, alphas })
    }

    fn count(&self) -> usize {
        self.world.len()
    }

    fn pairs(&self) -> Vec<(usize, usize)> {
        let k = self.count();
        (0..k)
            .flat_map(|a| (a + 1..k).map(move |b| (a, b)))
            .collect()
    }
}

/// The null-space basis: `null[k][j]` is camera control point j of the k-th eigenvector of `M^T M`, for the
/// eigenvalues in increasing order (4 vectors, 3 for a planar scene).
fn null_space(frame: &ControlFrame, bearings: &[Vector3<f64>]) -> Option<Vec<Vec<Vector3<f64>>>> {
    let k = frame.count();
    let dim = 3 * k;
    let mut mtm = DMatrix::<f64>::zeros(dim, dim);
    let mut used = 0;
    let mut row = DVector::<f64>::zeros(dim);
    for (alpha, b) in frame.alphas.iter().zip(bearings) {
        let norm = b.norm();
        if !b.iter().all(|v| v.is_finite()) || b.z <= MIN_BEARING_Z * norm {
            continue;
        }
        let (u, v) = (b.x / b.z, b.y / b.z);
        for (axis, coord) in [(0, u), (1, v)] {
            row.fill(0.0);
            for j in 0..k {
                row[3 * j + axis] = alpha[j];
                row[3 * j + 2] = -alpha[j] * coord;
            }
            mtm.ger(1.0, &row, &row, 1.0);
        }
        used += 1;
    }
    if used < 4 || !mtm.iter().all(|v| v.is_finite()) {
        return None;
    }
    let eig = SymmetricEigen::new(mtm);
    let mut order: Vec<usize> = (0..dim).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let n_vectors = if k == 4 { 4 } else { 3 };
    Some(
        order[..n_vectors]
            .iter()
            .map(|&c| {
                let v = eig.eigenvectors.column(c);
                (0..k)
                    .map(|j| Vector3::new(v[3 * j], v[3 * j + 1], v[3 * j + 2]))
                    .collect()
            })
            .collect(),
    )
}

/// Differences `v_k[a] - v_k[b]` of every null vector over every control-point pair.
struct NullDiffs {
    /// `d[k][p]` for null vector k and pair p.
    d: Vec<Vec<Vector3<f64>>>,
}

impl NullDiffs {
    fn new(null: &[Vec<Vector3<f64>>], pairs: &[(usize, usize)]) -> Self {
        Self {
            d: null
                .iter()
                .map(|v| pairs.iter().map(|&(a, b)| v[a] - v[b]).collect())
                .collect(),
        }
    }

    fn dot(&self, k: usize, l: usize, p: usize) -> f64 {
        self.d[k][p].dot(&self.d[l][p])
    }

    fn pairs(&self) -> usize {
        self.d[0].len()
    }

    fn vectors(&self) -> usize {
        self.d.len()
    }
}

/// Least-squares solution of the linearized distance constraints on the given products `beta_k beta_l`.
fn linearized(diffs: &NullDiffs, rho: &[f64], products: &[(usize, usize)]) -> Option<Vec<f64>> {
    let p = diffs.pairs();
    let l = DMatrix::from_fn(p, products.len(), |r, c| {
        let (k, m) = products[c];
        if k == m {
            diffs.dot(k, k, r)
        } else {
            2.0 * diffs.dot(k, m, r)
        }
    });
    let b = l
        .svd(true, true)
        .solve(&DVector::from_column_slice(rho), 1e-14)
        .ok()?;
    b.iter()
        .all(|v| v.is_finite())
        .then(|| b.iter().copied().collect())
}

/// The starting betas of every null-space dimension the paper solves (padded with zeros to all vectors).
fn initial_betas(diffs: &NullDiffs, rho: &[f64]) -> Vec<Vec<f64>> {
    let nv = diffs.vectors();
    let pad = |b: &[f64]| {
        let mut v = b.to_vec();
        v.resize(nv, 0.0);
        v
    };
    let mut out = Vec::new();
    // N = 1 (closed form).
    let (mut num, mut den) = (0.0, 0.0);
    for (p, r) in rho.iter().enumerate() {
        let dv = diffs.dot(0, 0, p).sqrt();
        num += dv * r.sqrt();
        den += dv * dv;
    }
    if den > 0.0 {
        out.push(pad(&[num / den]));
    }
    // N = 2: beta_11, beta_12, beta_22.
    if let Some(b) = linearized(diffs, rho, &[(0, 0), (0, 1), (1, 1)]) {
        out.push(pad(&[b[0].abs().sqrt(), b[1].signum() * b[2].abs().sqrt()]));
    }
    if nv == 4 {
        // N = 3: beta_11, beta_12, beta_13, beta_22, beta_23, beta_33 (six equations, six unknowns).
        if let Some(b) = linearized(
            diffs,
            rho,
            &[(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)],
        ) {
            out.push(pad(&[
                b[0].abs().sqrt(),
                b[1].signum() * b[3].abs().sqrt(),
                b[2].signum() * b[5].abs().sqrt(),
            ]));
        }
        // N = 4, the paper code's approximation on beta_11, beta_12, beta_13, beta_14.
        if let Some(b) = linearized(diffs, rho, &[(0, 0), (0, 1), (0, 2), (0, 3)]) {
            let b1 = b[0].abs().sqrt();
            if b1 > 0.0 {
                out.push(vec![b1, b[1] / b1, b[2] / b1, b[3] / b1]);
            }
        }
        // N = 4 by relinearization (the paper's Section 3.3, case N = 4): exact on noise-free data with 4 points.
        if let Some(b) = relinearized(diffs, rho) {
            out.push(b);
        }
    }
    // Planar N = 3 has no linearization with three distances: the N = 2 estimate seeds Gauss-Newton over all
    // three betas (done for every estimate in `gauss_newton`).
    out
}

/// Relinearization for N = 4 (Kipnis & Shamir 1999, as used by the paper): the six distance equations are
/// linear in the ten products `B_kl = beta_k beta_l`, whose solutions form `B = B_0 + sum_m lambda_m N_m` with a
/// four-dimensional null space; `B` must be of rank one, so every 2x2 minor `B_ik B_jl - B_il B_jk` vanishes,
/// which is linear in the fourteen unknowns `lambda_m lambda_m'` and `lambda_m`. The betas follow from `B`.
fn relinearized(diffs: &NullDiffs, rho: &[f64]) -> Option<Vec<f64>> {
    const NV: usize = 4;
    let products: Vec<(usize, usize)> =
        (0..NV).flat_map(|k| (k..NV).map(move |l| (k, l))).collect();
    let index = |k: usize, l: usize| {
        products
            .iter()
            .position(|&p| p == (k.min(l), k.max(l)))
            .unwrap_or(0)
    };
    let np = diffs.pairs();
    let l = DMatrix::from_fn(np, products.len(), |r, c| {
        let (k, m) = products[c];
        if k == m {
            diffs.dot(k, k, r)
        } else {
            2.0 * diffs.dot(k, m, r)
        }
    });
    let b0 = l
        .clone()
        .svd(true, true)
        .solve(&DVector::from_column_slice(rho), 1e-14)
        .ok()?;
    let eig = SymmetricEigen::new(l.transpose() * &l);
    let mut order: Vec<usize> = (0..products.len()).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let null: Vec<DVector<f64>> = order[..NV]
        .iter()
        .map(|&c| eig.eigenvectors.column(c).into_owned())
        .collect();
    // Unknowns z: lambda_m lambda_m' (m <= m', 10 of them) then lambda_m (4).
    let quad: Vec<(usize, usize)> = (0..NV).flat_map(|k| (k..NV).map(move |l| (k, l))).collect();
    let pairs: Vec<(usize, usize)> = (0..NV)
        .flat_map(|i| (i + 1..NV).map(move |j| (i, j)))
        .collect();
    let mut rows: Vec<(Vec<f64>, f64)> = Vec::new();
    for &(i, j) in &pairs {
        for &(k, m) in &pairs {
            // B_ik B_jm - B_im B_jk = 0, each B an affine form in lambda.
            let mut row = vec![0.0; quad.len() + NV];
            let mut constant = 0.0;
            for (sign, (a, c)) in [(1.0, ((i, k), (j, m))), (-1.0, ((i, m), (j, k)))] {
                let (ia, ic) = (index(a.0, a.1), index(c.0, c.1));
                constant += sign * b0[ia] * b0[ic];
                for q in 0..NV {
                    row[quad.len() + q] += sign * (b0[ia] * null[q][ic] + b0[ic] * null[q][ia]);
                    for r in 0..NV {
                        let col = quad
                            .iter()
                            .position(|&p| p == (q.min(r), q.max(r)))
                            .unwrap_or(0);
                        row[col] += sign * null[q][ia] * null[r][ic];
                    }
                }
            }
            rows.push((row, -constant));
        }
    }
    let a = DMatrix::from_fn(rows.len(), quad.len() + NV, |r, c| rows[r].0[c]);
    let rhs = DVector::from_iterator(rows.len(), rows.iter().map(|r| r.1));
    let z = a.svd(true, true).solve(&rhs, 1e-14).ok()?;
    let mut b = b0;
    for q in 0..NV {
        b += &null[q] * z[quad.len() + q];
    }
    // beta from the rank-one B: magnitudes from the diagonal, signs relative to the largest one.
    let diag: Vec<f64> = (0..NV).map(|k| b[index(k, k)]).collect();
    let top = (0..NV).max_by(|&x, &y| diag[x].abs().total_cmp(&diag[y].abs()))?;
    let betas: Vec<f64> = (0..NV)
        .map(|k| {
            if k == top {
                diag[k].abs().sqrt()
            } else {
                b[index(top, k)].signum() * diag[k].abs().sqrt()
            }
        })
        .collect();
    betas.iter().all(|v| v.is_finite()).then_some(betas)
}

/// Gauss-Newton on `r_p(beta) = |sum_k beta_k (v_k[a] - v_k[b])|^2 - rho_p` over all betas (eq. 15), damped in
/// the Levenberg-Marquardt manner so that a poor start (the relinearized N = 4 case) still reaches the exact betas
/// instead of stopping at the first step that does not decrease the cost.
fn gauss_newton(diffs: &NullDiffs, rho: &[f64], betas: &mut [f64]) {
    let (np, nv) = (diffs.pairs(), diffs.vectors());
    if np > MAX_PAIRS || nv > MAX_VECTORS || betas.len() != nv {
        return;
    }
    // the residuals and their Jacobian in fixed-size arrays (at most 6 pairs and 4 betas): no allocation per step
    let eval =
        |betas: &[f64], jac: &mut [[f64; MAX_VECTORS]; MAX_PAIRS], res: &mut [f64; MAX_PAIRS]| {
            let mut sum = 0.0;
            for p in 0..np {
                let w: Vector3<f64> = (0..nv).map(|k| diffs.d[k][p] * betas[k]).sum();
                res[p] = w.norm_squared() - rho[p];
                for k in 0..nv {
                    jac[p][k] = 2.0 * w.dot(&diffs.d[k][p]);
                }
                sum += res[p] * res[p];
            }
            sum
        };
    let mut jac = [[0.0; MAX_VECTORS]; MAX_PAIRS];
    let mut res = [0.0; MAX_PAIRS];
    let mut cost = eval(betas, &mut jac, &mut res);
    let mut lambda = 0.0;
    let mut rejected = 0;
    for _ in 0..BETA_GN_ITERATIONS {
        if cost == 0.0 || rejected > 12 {
            return;
        }
        // J^T J and J^T r; the betas beyond `nv` get an identity block and no gradient (a zero step)
        let mut jtj = Matrix4::<f64>::identity();
        let mut jtr = Vector4::<f64>::zeros();
        for k in 0..nv {
            for l in 0..nv {
                jtj[(k, l)] = (0..np).map(|p| jac[p][k] * jac[p][l]).sum();
            }
            jtr[k] = (0..np).map(|p| jac[p][k] * res[p]).sum();
        }
        let mut damped = jtj;
        for k in 0..nv {
            damped[(k, k)] += lambda * jtj[(k, k)].max(1e-300);
        }
        let Some(step) = damped.cholesky().map(|c| c.solve(&(-jtr))) else {
            lambda = if lambda == 0.0 { 1e-6 } else { lambda * 10.0 };
            rejected += 1;
            continue;
        };
        let mut trial = [0.0; MAX_VECTORS];
        for k in 0..nv {
            trial[k] = betas[k] + step[k];
        }
        let (mut jt, mut rt) = (jac, res);
        let trial_cost = eval(&trial[..nv], &mut jt, &mut rt);
        if trial_cost.is_nan() || trial_cost >= cost {
            lambda = if lambda == 0.0 { 1e-6 } else { lambda * 10.0 };
            rejected += 1;
            continue;
        }
        rejected = 0;
        lambda *= 0.1;
        betas.copy_from_slice(&trial[..nv]);
        (jac, res, cost) = (jt, rt, trial_cost);
        let size = betas.iter().map(|b| b * b).sum::<f64>().sqrt();
        if step.norm() <= 1e-15 * size {
            return;
        }
    }
}

/// The most control-point pairs of the Gauss-Newton on the betas (four control points).
const MAX_PAIRS: usize = 6;
/// The most null vectors, and betas, of the Gauss-Newton on the betas.
const MAX_VECTORS: usize = 4;

/// The pose (of the normalized scene) from betas: camera control points, camera points (sign chosen so that
/// most lie in front of their bearings), then absolute orientation.
fn pose_from_betas(
    frame: &ControlFrame,
    null: &[Vec<Vector3<f64>>],
    betas: &[f64],
    xs: &[Vector3<f64>],
    bearings: &[Vector3<f64>],
) -> Option<Pose> {
    let control: Vec<Vector3<f64>> = (0..frame.count())
        .map(|j| null.iter().zip(betas).map(|(v, b)| v[j] * *b).sum())
        .collect();
    let mut camera: Vec<Vector3<f64>> = frame
        .alphas
        .iter()
        .map(|a| a.iter().zip(&control).map(|(w, c)| c * *w).sum())
        .collect();
    let balance: i64 = camera
        .iter()
        .zip(bearings)
        .map(|(p, b)| p.dot(b).signum() as i64)
        .sum();
    if balance < 0 {
        camera.iter_mut().for_each(|p| *p = -*p);
    }
    let (r, t) = fit_rigid(xs, &camera, None)?;
    Some(Pose::new(r, t))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pose::rotation_angle;
    use crate::rng::Rng;

    #[test]
    fn exact_on_general_and_planar_scenes() {
        let mut rng = Rng::new(21);
        for planar in [false, true] {
            for n in [4, 5, 6, 12, 40] {
                let pose = Pose::from_center(rng.rotation(), Vector3::new(0.3, -0.2, 0.1));
                let axis = pose.rotation.transpose() * Vector3::z();
                let tilt = rng.rotation();
                let pts: Vec<_> = (0..n)
                    .map(|_| {
                        let z = if planar {
                            0.0
                        } else {
                            rng.uniform_in(-1.0, 1.0)
                        };
                        pose.center()
                            + axis * 6.0
                            + tilt
                                * Vector3::new(
                                    rng.uniform_in(-2.0, 2.0),
                                    rng.uniform_in(-2.0, 2.0),
                                    z,
                                )
                    })
                    .collect();
                let bs: Vec<_> = pts.iter().map(|p| pose.transform(p).normalize()).collect();
                let sols = epnp(&pts, &bs);
                assert!(!sols.is_empty(), "planar {planar} n {n}");
                let err = rotation_angle(&sols[0].rotation, &pose.rotation);
                let cerr = (sols[0].center() - pose.center()).norm() / pose.center().norm();
                assert!(
                    err < 1e-9 && cerr < 1e-9,
                    "planar {planar} n {n}: rotation {err:e}, centre {cerr:e}"
                );
            }
        }
    }

    #[test]
    fn degenerate_input_gives_no_pose() {
        let p = vec![Vector3::new(1.0, 2.0, 3.0); 6];
        let b = vec![Vector3::z(); 6];
        assert!(epnp(&p, &b).is_empty());
        let pts: Vec<_> = (0..6)
            .map(|i| Vector3::new(i as f64, (i * i) as f64, (i % 3) as f64))
            .collect();
        let behind = vec![-Vector3::z(); 6];
        assert!(epnp(&pts, &behind).is_empty());
    }
}
