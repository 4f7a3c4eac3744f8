//! SQPnP: G. Terzakis, M. Lourakis, "A Consistently Fast and Globally Optimal Solution to the
//! Perspective-n-Point Problem", ECCV 2020 (LNCS 12346, pp. 478-494).
//!
//! The objective is the squared object-space error (the paper's Section 3): with `Q_i = I - b_i b_i^T` the
//! projector orthogonal to the unit bearing `b_i`, `E(R, t) = sum_i |Q_i (R X_i + t)|^2`. With the rotation
//! stacked row by row into `r = vec(R)` (9-vector) and `R X_i = A_i r`, `A_i = diag(X_i^T, X_i^T, X_i^T)`, the
//! optimal translation is linear in `r`: `t = P r`, `P = -(sum_i Q_i)^-1 sum_i Q_i A_i`, and the error becomes
//! the quadratic form `E(r) = r^T Omega r` with the 9x9 positive semi-definite
//! `Omega = sum_i (A_i + P)^T Q_i (A_i + P)` (the paper's closed-form elimination of `t`, Section 3.1).
//!
//! PnP is then `min r^T Omega r` over `r` in SO(3) (a non-convex quadratic program). The paper (Section 4)
//! shows that the global minimum lies in a region around the nearest rotations of `+-e` for the eigenvectors
//! `e` of Omega's smallest eigenvalues (scaled to `|e| = sqrt 3`, the norm of every `vec(R)`), and that the
//! search can stop at the k-th eigenvector once the best error found is at most `3 s_k` (its eigenvalue times
//! `|r|^2`): no rotation can do better than the eigenvalue bound of the regions not yet visited. The starts are
//! the eigenvectors of the numerically null eigenvalues (at least one), then further eigenvectors while the bound
//! is not met.
//!
//! From each start, sequential quadratic programming (Section 5) on the six constraints `h(r) = 0` of orthonormal
//! rows (`|r_k|^2 = 1`, `r_j . r_k = 0`): the step `delta` minimizes `(r + delta)^T Omega (r + delta)` subject to
//! the linearized constraints `H delta = -h(r)`, `H = dh/dr` (6x9). With `K` an orthonormal basis of the row
//! space of `H` built by Gram-Schmidt on its rows (so `H K` is lower triangular) and `N` one of its null space
//! (3 columns), `delta = K d_h + N d_n`: `d_h` by forward substitution in `(H K) d_h = -h`, and
//! `d_n = -(N^T Omega N)^-1 N^T Omega (r + K d_h)`. Iterate until `|delta|` is tiny (capped), then project on the
//! nearest rotation. A minimum is kept when most points lie in front of the camera (cheirality), and all distinct
//! minima are returned, least object-space error first.
//!
//! The input is centred and scaled internally ([`Frame`](crate::geometry::frame::Frame)); the method takes bearings in any direction (no
//! normalized image coordinates), three or more points, coplanar or not.

use crate::geometry::frame::normalized_input;
use crate::pose::{nearest_rotation, Pose};
use nalgebra::{Matrix3, SMatrix, SVector, SymmetricEigen, Vector3};

type Vector9 = SVector<f64, 9>;
type Matrix9 = SMatrix<f64, 9, 9>;
type Matrix3x9 = SMatrix<f64, 3, 9>;

/// Cap on SQP steps from one start (the paper reports convergence in a handful of steps).
const MAX_SQP_ITERATIONS: usize = 30;
/// Stop when the step's norm is below this (|r| = sqrt 3).
const STEP_TOLERANCE: f64 = 1e-10;
/// Eigenvalues of Omega below this times its largest count as null (rank-deficient directions).
const NULL_EIGENVALUE_RATIO: f64 = 1e-10;
/// Two minima whose `r` differ by less than this are one.
const SAME_MINIMUM: f64 = 1e-7;

/// The SQPnP poses, every distinct minimum found with the points in front, least object-space error first; empty
/// on degenerate input (fewer than 3 points, all bearings parallel, non-finite values).
pub fn sqpnp(points: &[Vector3<f64>], bearings: &[Vector3<f64>]) -> Vec<Pose> {
    // Non-finite values would stall the eigen-decompositions: normalized_input rejects them.
    let Some((sim, xs, bs)) = normalized_input(points, bearings, 3) else {
        return Vec::new();
    };
    let Some(system) = ObjectSpaceSystem::new(&xs, &bs) else {
        return Vec::new();
    };
    system
        .global_minima(&xs, &bs)
        .into_iter()
        .map(|(_, pose)| sim.pose_to_original(&pose))
        .collect()
}

/// The object-space error `sum_i |(I - b_i b_i^T)(R X_i + t)|^2` of a pose (`b_i` normalized here), the
/// objective SQPnP minimizes.
pub fn object_space_cost(pose: &Pose, points: &[Vector3<f64>], bearings: &[Vector3<f64>]) -> f64 {
    points
        .iter()
        .zip(bearings)
        .map(|(x, b)| {
            let b = b.normalize();
            let p = pose.transform(x);
            (p - b * b.dot(&p)).norm_squared()
        })
        .sum()
}

/// `vec(R)` row by row.
fn vec_rows(r: &Matrix3<f64>) -> Vector9 {
    Vector9::from_iterator(r.transpose().iter().copied())
}

/// The matrix of a row-major 9-vector.
fn mat_rows(r: &Vector9) -> Matrix3<f64> {
    Matrix3::from_iterator(r.iter().copied()).transpose()
}

/// `A(X)` with `A(X) vec(R) = R X`.
fn point_matrix(x: &Vector3<f64>) -> Matrix3x9 {
    let mut a = Matrix3x9::zeros();
    for k in 0..3 {
        for j in 0..3 {
            a[(k, 3 * k + j)] = x[j];
        }
    }
    a
}

/// Whether more than half of the points have a positive depth along their bearings.
fn in_front(pose: &Pose, points: &[Vector3<f64>], bearings: &[Vector3<f64>]) -> bool {
    let front = points
        .iter()
        .zip(bearings)
        .filter(|(x, b)| b.dot(&pose.transform(x)) > 0.0)
        .count();
    2 * front > points.len()
}

/// Omega and P of the (normalized) problem.
struct ObjectSpaceSystem {
    omega: Matrix9,
    p: Matrix3x9,
}

impl ObjectSpaceSystem {
    /// `P = -(sum Q_i)^-1 sum Q_i A_i` and `Omega = sum (A_i + P)^T Q_i (A_i + P)`; `None` when `sum Q_i` is
    /// singular (all bearings parallel) or values are not finite.
    fn new(xs: &[Vector3<f64>], bs: &[Vector3<f64>]) -> Option<Self> {
        let projectors: Vec<Matrix3<f64>> = bs
            .iter()
            .map(|b| Matrix3::identity() - b * b.transpose())
            .collect();
        let q_sum: Matrix3<f64> = projectors.iter().sum();
        let qa_sum: Matrix3x9 = xs
            .iter()
            .zip(&projectors)
            .map(|(x, q)| q * point_matrix(x))
            .sum();
        // sum Q_i has eigenvalues in [0, n]; a tiny one means the bearings are (nearly) all parallel.
        let eig = SymmetricEigen::new(q_sum);
        let smallest = eig.eigenvalues.min();
        if smallest.is_nan() || smallest <= 1e-10 * xs.len() as f64 {
            return None;
        }
        let p = -(q_sum.try_inverse()? * qa_sum);
        let mut omega = Matrix9::zeros();
        for (x, q) in xs.iter().zip(&projectors) {
            let ap = point_matrix(x) + p;
            omega += ap.transpose() * q * ap;
        }
        let omega = 0.5 * (omega + omega.transpose());
        omega
            .iter()
            .chain(p.iter())
            .all(|v| v.is_finite())
            .then_some(Self { omega, p })
    }

    fn cost(&self, r: &Vector9) -> f64 {
        (r.transpose() * self.omega * r)[0]
    }

    fn pose(&self, r: &Vector9) -> Pose {
        Pose::new(mat_rows(r), self.p * r)
    }

    /// The minima from the eigenvector starts (Section 4) that put most points in front, each with its error,
    /// least first, distinct. The stopping bound compares with the best such minimum: a minimum behind the
    /// camera (for planar scenes the mirror image of a valid one has the same error) does not end the search.
    fn global_minima(&self, xs: &[Vector3<f64>], bs: &[Vector3<f64>]) -> Vec<(f64, Pose)> {
        let eig = SymmetricEigen::new(self.omega);
        let mut order: Vec<usize> = (0..9).collect();
        order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
        let values: Vec<f64> = order.iter().map(|&k| eig.eigenvalues[k].max(0.0)).collect();
        let largest = values[8];
        if !largest.is_finite() {
            return Vec::new();
        }
        let nullity = values
            .iter()
            .filter(|&&s| s <= NULL_EIGENVALUE_RATIO * largest)
            .count()
            .max(1);
        let mut minima: Vec<(f64, Vector9)> = Vec::new();
        let mut best = f64::INFINITY;
        for (k, &index) in order.iter().enumerate() {
            // Past the null eigenvectors, a further region is searched only while its bound 3 s_k is below the
            // best error found (the paper's stopping test).
            if k >= nullity && best <= 3.0 * values[k] {
                break;
            }
            let e: Vector9 = eig.eigenvectors.column(index) * 3f64.sqrt();
            for start in [e, -e] {
                let r0 = vec_rows(&nearest_rotation(&mat_rows(&start)));
                if let Some(r) = self.sqp(r0) {
                    let cost = self.cost(&r);
                    if cost.is_finite() && in_front(&self.pose(&r), xs, bs) {
                        best = best.min(cost);
                        minima.push((cost, r));
                    }
                }
            }
        }
        minima.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut distinct: Vec<(f64, Vector9)> = Vec::new();
        for (cost, r) in minima {
            if !distinct.iter().any(|(_, q)| (q - r).norm() < SAME_MINIMUM) {
                distinct.push((cost, r));
            }
        }
        distinct
            .into_iter()
            .map(|(cost, r)| (cost, self.pose(&r)))
            .collect()
    }

    /// SQP from a rotation (Section 5): steps until `|delta| < STEP_TOLERANCE` or the cap, then the nearest
    /// rotation. `None` if the constraint Jacobian degenerates or a value stops being finite.
    fn sqp(&self, mut r: Vector9) -> Option<Vector9> {
        for _ in 0..MAX_SQP_ITERATIONS {
            let delta = self.sqp_step(&r)?;
            r += delta;
            if !r.iter().all(|v| v.is_finite()) {
                return None;
            }
            if delta.norm() < STEP_TOLERANCE {
                break;
            }
        }
        let rot = nearest_rotation(&mat_rows(&r));
        rot.iter().all(|v| v.is_finite()).then(|| vec_rows(&rot))
    }

    /// One step: `delta = K d_h + N d_n` (see the module comment).
    fn sqp_step(&self, r: &Vector9) -> Option<Vector9> {
        let (h, jac) = constraints(r);
        let (k, lower) = gram_schmidt_rows(&jac)?;
        let n = null_space_basis(&k)?;
        // Forward substitution in (H K) d_h = -h, H K lower triangular.
        let mut d_h = [0.0; 6];
        for i in 0..6 {
            let mut s = -h[i];
            for j in 0..i {
                s -= lower[i][j] * d_h[j];
            }
            d_h[i] = s / lower[i][i];
        }
        let mut delta_h = Vector9::zeros();
        for (j, kj) in k.iter().enumerate() {
            delta_h += kj * d_h[j];
        }
        let n_mat = SMatrix::<f64, 9, 3>::from_columns(&n);
        let reduced = n_mat.transpose() * self.omega * n_mat;
        let rhs = -(n_mat.transpose() * self.omega * (r + delta_h));
        // N^T Omega N can be singular (planar scenes: Omega has null directions); a least-norm solve then.
        let d_n = match reduced.cholesky() {
            Some(ch) => ch.solve(&rhs),
            None => {
                reduced
                    .pseudo_inverse(1e-14 * reduced.norm().max(1e-300))
                    .ok()?
                    * rhs
            }
        };
        let delta = delta_h + n_mat * d_n;
        delta.iter().all(|v| v.is_finite()).then_some(delta)
    }
}

/// `h(r)` (orthonormal rows: three unit norms, then r1.r2, r1.r3, r2.r3) and its Jacobian rows.
fn constraints(r: &Vector9) -> ([f64; 6], [Vector9; 6]) {
    let row = |k: usize| Vector3::new(r[3 * k], r[3 * k + 1], r[3 * k + 2]);
    let rows = [row(0), row(1), row(2)];
    let mut h = [0.0; 6];
    let mut jac = [Vector9::zeros(); 6];
    let put = |v: &mut Vector9, k: usize, w: &Vector3<f64>| {
        for j in 0..3 {
            v[3 * k + j] += w[j];
        }
    };
    for k in 0..3 {
        h[k] = rows[k].norm_squared() - 1.0;
        put(&mut jac[k], k, &(rows[k] * 2.0));
    }
    for (m, &(a, b)) in [(0usize, 1usize), (0, 2), (1, 2)].iter().enumerate() {
        h[3 + m] = rows[a].dot(&rows[b]);
        put(&mut jac[3 + m], a, &rows[b]);
        put(&mut jac[3 + m], b, &rows[a]);
    }
    (h, jac)
}

/// Gram-Schmidt on the rows of `H`: the orthonormal `k_j` and the lower-triangular `(H K)_ij = h_i . k_j`.
/// `None` when the rows are (nearly) dependent.
fn gram_schmidt_rows(jac: &[Vector9; 6]) -> Option<([Vector9; 6], [[f64; 6]; 6])> {
    let mut k = [Vector9::zeros(); 6];
    for i in 0..6 {
        let mut v = jac[i];
        // Twice, for orthogonality to rounding.
        for _ in 0..2 {
            for j in 0..i {
                let c = k[j].dot(&v);
                v -= k[j] * c;
            }
        }
        let norm = v.norm();
        if norm.is_nan() || norm <= 1e-10 * jac[i].norm().max(1e-300) {
            return None;
        }
        k[i] = v / norm;
    }
    let mut lower = [[0.0; 6]; 6];
    for i in 0..6 {
        for j in 0..=i {
            lower[i][j] = jac[i].dot(&k[j]);
        }
    }
    Some((k, lower))
}

/// Three orthonormal vectors completing `k` (orthonormal) to a basis of R^9: the columns of the projector
/// `I - sum k_j k_j^T` onto their complement are the unit vectors' remainders, and the basis is built from the
/// largest remainder at each stage, deflating the projector by the vector taken.
fn null_space_basis(k: &[Vector9; 6]) -> Option<[Vector9; 3]> {
    let mut projector = Matrix9::identity();
    for kj in k {
        projector -= kj * kj.transpose();
    }
    let mut out = [Vector9::zeros(); 3];
    for s in 0..3 {
        let (axis, norm) = (0..9)
            .map(|a| (a, projector.column(a).norm()))
            .max_by(|a, b| a.1.total_cmp(&b.1))?;
        if norm.is_nan() || norm <= 1e-6 {
            return None;
        }
        let mut v: Vector9 = projector.column(axis) / norm;
        // once more against every vector before it, for orthogonality to rounding
        for q in k.iter().chain(&out[..s]) {
            v -= q * q.dot(&v);
        }
        let v = v.normalize();
        projector -= v * v.transpose();
        out[s] = v;
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn omega_reproduces_the_object_space_cost_with_the_optimal_translation() {
        let mut rng = Rng::new(11);
        let xs: Vec<Vector3<f64>> = (0..7)
            .map(|_| Vector3::new(rng.normal(), rng.normal(), rng.normal()))
            .collect();
        let bs: Vec<Vector3<f64>> = (0..7)
            .map(|_| (rng.unit_vector() + Vector3::new(0.0, 0.0, 3.0)).normalize())
            .collect();
        let system = ObjectSpaceSystem::new(&xs, &bs).unwrap();
        let rot = rng.rotation();
        let r = vec_rows(&rot);
        assert!((mat_rows(&r) - rot).norm() < 1e-15);
        let pose = system.pose(&r);
        let cost = object_space_cost(&pose, &xs, &bs);
        assert!((system.cost(&r) - cost).abs() < 1e-10 * (1.0 + cost));
        // t = P r is optimal: any other translation costs more.
        for _ in 0..10 {
            let moved = Pose::new(rot, pose.translation + rng.unit_vector() * 1e-3);
            assert!(object_space_cost(&moved, &xs, &bs) > cost);
        }
    }

    #[test]
    fn the_null_space_basis_is_orthonormal_and_orthogonal_to_the_constraint_rows() {
        let mut rng = Rng::new(5);
        for trial in 0..100 {
            // rotations and vectors near them, as the iteration visits
            let near = vec_rows(&rng.rotation()) + Vector9::from_fn(|_, _| 0.1 * rng.normal());
            let (_, jac) = constraints(&near);
            let (k, _) = gram_schmidt_rows(&jac).unwrap();
            let n = null_space_basis(&k).unwrap();
            for (i, a) in n.iter().enumerate() {
                for (j, b) in n.iter().enumerate() {
                    let want = if i == j { 1.0 } else { 0.0 };
                    assert!((a.dot(b) - want).abs() < 1e-14, "trial {trial}: n{i}.n{j}");
                }
                for row in &jac {
                    assert!(
                        row.dot(a).abs() < 1e-13 * row.norm(),
                        "trial {trial}: H n{i}"
                    );
                }
            }
        }
    }

    #[test]
    fn constraint_jacobian_matches_finite_differences() {
        let mut rng = Rng::new(12);
        let r = Vector9::from_fn(|_, _| rng.normal());
        let (h, jac) = constraints(&r);
        for j in 0..9 {
            let mut rp = r;
            rp[j] += 1e-7;
            let (hp, _) = constraints(&rp);
            for i in 0..6 {
                assert!(((hp[i] - h[i]) / 1e-7 - jac[i][j]).abs() < 1e-5);
            }
        }
        let (k, lower) = gram_schmidt_rows(&jac).unwrap();
        let n = null_space_basis(&k).unwrap();
        for i in 0..6 {
            for v in &n {
                assert!(jac[i].dot(v).abs() < 1e-12);
            }
            for j in i + 1..6 {
                assert!(jac[i].dot(&k[j]).abs() < 1e-12);
            }
            assert!(lower[i][i].abs() > 0.0);
        }
    }

    #[test]
    fn degenerate_input_gives_no_pose() {
        let xs: Vec<Vector3<f64>> = (0..5).map(|i| Vector3::new(i as f64, 1.0, 2.0)).collect();
        let same = vec![Vector3::z(); 5];
        assert!(sqpnp(&xs, &same).is_empty());
        assert!(sqpnp(&xs[..2], &same[..2]).is_empty());
        let nan = vec![Vector3::new(f64::NAN, 0.0, 1.0); 5];
        assert!(sqpnp(&xs, &nan).is_empty());
    }
}
