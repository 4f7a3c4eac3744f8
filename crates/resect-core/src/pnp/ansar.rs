//! The linear point algorithm of A. Ansar, K. Daniilidis, "Linear Pose Estimation from Points or Lines",
//! IEEE TPAMI 25(5):578-589, 2003 (Section 3, the point case).
//!
//! The camera-frame points are `lambda_i b_i` with unknown depths `lambda_i` along the unit bearings. The
//! distances of the world points are preserved (the paper's eq. 3 for points):
//! `d_ij^2 = lambda_ii - 2 (b_i . b_j) lambda_ij + lambda_jj`, with the products `lambda_ij = lambda_i lambda_j`
//! as unknowns. With a homogenizing `rho = 1` the `n (n - 1) / 2` pair equations form the linear system
//! `M lambda_bar = 0` (eq. 4), `lambda_bar = (lambda_12, ..., lambda_(n-1)n, lambda_11, ..., lambda_nn, rho)` of
//! `n (n + 1) / 2 + 1` entries. Each row holds its own `lambda_ij`, so M has full row rank and a null space of
//! dimension `n + 1` (eq. 5): `lambda_bar = sum_k omega_k v_k` over an orthonormal null basis (SVD).
//!
//! The coefficients `omega` follow by relinearization (eq. 6-8): the products must be consistent,
//! `lambda_ij lambda_kl = lambda_il lambda_kj` for all indices (every 2x2 minor of the symmetric matrix
//! `Lambda = (lambda_ij)` vanishes, `Lambda = lambda lambda^T` has rank 1), which is a linear system
//! `K omega_bar = 0` in the `(n + 1)(n + 2) / 2` products `omega_ab = omega_a omega_b`. Its null vector (one
//! dimension for n >= 4, the paper's count) gives `omega` up to scale as the rank-1 factor of the symmetric
//! matrix `(omega_ab)`; the scale and sign come from `rho = 1`. The depths are the rank-1 factor of `Lambda` (the
//! least-squares form of the paper's `lambda_i = sqrt(lambda_ii)`, identical on exact data), and the pose is
//! the absolute orientation of the world points onto `lambda_i b_i` ([`fit_rigid`], the paper's Section 3.2
//! uses the same step).
//!
//! Only distances enter, so coplanar and non-coplanar points are handled alike (the paper's Section 3).
//!
//! Size: `M` is `O(n^2) x O(n^2)` and `K` is `O(n^4) x O(n^2)`, so the linear solution uses at most
//! [`MAX_POINTS`] well-spread points (greedy farthest-point subsets); with more points, a few such subsets are
//! solved and ranked by the angular reprojection error over all points (the rest only score).

use crate::geometry::angular::bearing_cost;
use crate::geometry::frame::normalized_input;
use crate::geometry::rigid::fit_rigid;
use crate::pose::Pose;
use nalgebra::{DMatrix, DVector, SymmetricEigen, Vector3};

/// The most points the linear systems are built from (`K` then has 406 rows and 45 columns; about 2 ms per
/// subset on one core, against 0.1 ms for 4 points).
pub const MAX_POINTS: usize = 8;
/// Farthest-point subsets tried when there are more than [`MAX_POINTS`] points.
const SUBSETS: usize = 3;

/// The Ansar-Daniilidis poses, best (least angular reprojection error) first: one per subset solved, empty on
/// degenerate input (fewer than 4 points, non-finite values, a rank-deficient system).
pub fn ansar(points: &[Vector3<f64>], bearings: &[Vector3<f64>]) -> Vec<Pose> {
    let n = points.len();
    let Some((sim, xs, bs)) = normalized_input(points, bearings, 4) else {
        return Vec::new();
    };
    let subsets: Vec<Vec<usize>> = if n <= MAX_POINTS {
        vec![(0..n).collect()]
    } else {
        spread_subsets(&xs, MAX_POINTS, SUBSETS)
    };
    let mut candidates: Vec<(f64, Pose)> = subsets
        .iter()
        .filter_map(|subset| {
            let sx: Vec<Vector3<f64>> = subset.iter().map(|&i| xs[i]).collect();
            let sb: Vec<Vector3<f64>> = subset.iter().map(|&i| bs[i]).collect();
            let pose = solve_subset(&sx, &sb)?;
            let cost = bearing_cost(&pose, &xs, &bs);
            cost.is_finite().then_some((cost, pose))
        })
        .collect();
    candidates.sort_by(|a, b| a.0.total_cmp(&b.0));
    candidates
        .into_iter()
        .map(|(_, pose)| sim.pose_to_original(&pose))
        .collect()
}

/// Greedy farthest-point subsets of `size` indices, each started from a different point (the point farthest
/// from the centroid, then the next ones in that order).
fn spread_subsets(xs: &[Vector3<f64>], size: usize, count: usize) -> Vec<Vec<usize>> {
    let centroid = xs.iter().sum::<Vector3<f64>>() / xs.len() as f64;
    let mut by_distance: Vec<usize> = (0..xs.len()).collect();
    by_distance.sort_by(|&a, &b| {
        (xs[b] - centroid)
            .norm_squared()
            .total_cmp(&(xs[a] - centroid).norm_squared())
    });
    by_distance
        .iter()
        .take(count)
        .map(|&first| {
            let mut chosen = vec![first];
            let mut nearest: Vec<f64> = xs.iter().map(|x| (x - xs[first]).norm()).collect();
            while chosen.len() < size {
                let next = (0..xs.len())
                    .filter(|i| !chosen.contains(i))
                    .max_by(|&a, &b| nearest[a].total_cmp(&nearest[b]))
                    .expect("fewer chosen than points");
                chosen.push(next);
                for (i, d) in nearest.iter_mut().enumerate() {
                    *d = d.min((xs[i] - xs[next]).norm());
                }
            }
            chosen
        })
        .collect()
}

/// The index layout of `lambda_bar`: pairs `i < j` first, then the squares, then `rho`.
struct Layout {
    n: usize,
}

impl Layout {
    fn pairs(&self) -> usize {
        self.n * (self.n - 1) / 2
    }

    fn len(&self) -> usize {
        self.pairs() + self.n + 1
    }

    fn rho(&self) -> usize {
        self.len() - 1
    }

    /// The entry of `lambda_ij` (symmetric; `i == j` the square).
    fn index(&self, i: usize, j: usize) -> usize {
        let (i, j) = (i.min(j), i.max(j));
        if i == j {
            self.pairs() + i
        } else {
            // Pairs (0,1), (0,2), ..., (0,n-1), (1,2), ...
            i * (2 * self.n - i - 1) / 2 + (j - i - 1)
        }
    }
}

/// A typical depth: the median over pairs of `d_ij / |b_i - b_j|` (the depth at which the pair's chord subtends
/// its angle). Dividing the world by it makes the unknowns `lambda_ij` and `rho` of one order, which balances the
/// least-squares null spaces under noise (on exact data it changes nothing).
fn typical_depth(xs: &[Vector3<f64>], bs: &[Vector3<f64>]) -> Option<f64> {
    let mut ratios: Vec<f64> = Vec::new();
    for i in 0..xs.len() {
        for j in i + 1..xs.len() {
            let chord = (bs[i] - bs[j]).norm();
            if chord > 0.0 {
                ratios.push((xs[i] - xs[j]).norm() / chord);
            }
        }
    }
    if ratios.is_empty() {
        return None;
    }
    ratios.sort_by(f64::total_cmp);
    let median = ratios[ratios.len() / 2];
    (median.is_finite() && median > 0.0).then_some(median)
}

/// Depths and pose from at most [`MAX_POINTS`] points.
fn solve_subset(xs: &[Vector3<f64>], bs: &[Vector3<f64>]) -> Option<Pose> {
    let depth = typical_depth(xs, bs)?;
    let scaled: Vec<Vector3<f64>> = xs.iter().map(|x| x / depth).collect();
    let pose = solve_scaled(&scaled, bs)?;
    Some(Pose::new(pose.rotation, pose.translation * depth))
}

/// [`solve_subset`] on a world scaled to depths of about 1.
fn solve_scaled(xs: &[Vector3<f64>], bs: &[Vector3<f64>]) -> Option<Pose> {
    let n = xs.len();
    let layout = Layout { n };
    let null = distance_null_space(xs, bs, &layout)?;
    let omega = relinearize(&null, &layout)?;
    let lambda_bar = &null * omega;
    let rho = lambda_bar[layout.rho()];
    if rho.is_nan() || rho.abs() <= 1e-12 * lambda_bar.norm() {
        return None;
    }
    let lambda_bar = lambda_bar / rho;
    let products = DMatrix::from_fn(n, n, |i, j| lambda_bar[layout.index(i, j)]);
    let depths = rank_one_factor(&products)?;
    let cams: Vec<Vector3<f64>> = bs.iter().zip(depths.iter()).map(|(b, &l)| b * l).collect();
    let (r, t) = fit_rigid(xs, &cams, None)?;
    let pose = Pose::new(r, t);
    pose.rotation
        .iter()
        .chain(pose.translation.iter())
        .all(|v| v.is_finite())
        .then_some(pose)
}

/// An orthonormal basis (columns) of the null space of `M` (eq. 4-5): the right singular vectors of the `n + 1`
/// smallest singular values (M padded with zero rows to a square matrix so that the SVD gives them all).
fn distance_null_space(
    xs: &[Vector3<f64>],
    bs: &[Vector3<f64>],
    layout: &Layout,
) -> Option<DMatrix<f64>> {
    let n = layout.n;
    let size = layout.len();
    let mut m = DMatrix::<f64>::zeros(size, size);
    let mut row = 0;
    for i in 0..n {
        for j in i + 1..n {
            m[(row, layout.index(i, i))] = 1.0;
            m[(row, layout.index(j, j))] = 1.0;
            m[(row, layout.index(i, j))] = -2.0 * bs[i].dot(&bs[j]);
            m[(row, layout.rho())] = -(xs[i] - xs[j]).norm_squared();
            row += 1;
        }
    }
    let svd = m.try_svd(false, true, 1e-15, 500)?;
    let v_t = svd.v_t?;
    let mut order: Vec<usize> = (0..size).collect();
    order.sort_by(|&a, &b| svd.singular_values[a].total_cmp(&svd.singular_values[b]));
    let columns: Vec<DVector<f64>> = order[..n + 1]
        .iter()
        .map(|&k| v_t.row(k).transpose())
        .collect();
    Some(DMatrix::from_columns(&columns))
}

/// The null-space coefficients `omega` (up to scale) from the rank-1 constraints on `Lambda` (eq. 6-8).
fn relinearize(null: &DMatrix<f64>, layout: &Layout) -> Option<DVector<f64>> {
    let n = layout.n;
    let dim = null.ncols(); // n + 1
    let unknowns = dim * (dim + 1) / 2;
    let product_index = |a: usize, b: usize| {
        let (a, b) = (a.min(b), a.max(b));
        a * (2 * dim - a + 1) / 2 + (b - a)
    };
    let index_pairs: Vec<(usize, usize)> = (0..n)
        .flat_map(|i| (i + 1..n).map(move |k| (i, k)))
        .collect();
    // Minors of rows {i, k} and columns {j, l}; by symmetry the transposed minor is the same constraint.
    let mut rows: Vec<DVector<f64>> = Vec::new();
    for (p, &(i, k)) in index_pairs.iter().enumerate() {
        for &(j, l) in &index_pairs[p..] {
            let (ij, kl) = (layout.index(i, j), layout.index(k, l));
            let (il, kj) = (layout.index(i, l), layout.index(k, j));
            let mut row = DVector::<f64>::zeros(unknowns);
            for a in 0..dim {
                for b in 0..dim {
                    let c = null[(ij, a)] * null[(kl, b)] - null[(il, a)] * null[(kj, b)];
                    row[product_index(a, b)] += c;
                }
            }
            rows.push(row);
        }
    }
    if rows.len() + 1 < unknowns {
        return None;
    }
    let k = DMatrix::from_rows(&rows.iter().map(|r| r.transpose()).collect::<Vec<_>>());
    let svd = k.try_svd(false, true, 1e-15, 500)?;
    let v_t = svd.v_t?;
    let smallest = (0..svd.singular_values.len())
        .min_by(|&a, &b| svd.singular_values[a].total_cmp(&svd.singular_values[b]))?;
    if v_t.nrows() < unknowns {
        return None;
    }
    let u = v_t.row(smallest);
    let products = DMatrix::from_fn(dim, dim, |a, b| u[product_index(a, b)]);
    symmetric_rank_one(&products)
}

/// The vector `w` with `w w^T` nearest to the symmetric `m` up to sign: the eigenvector of the eigenvalue of
/// largest magnitude, scaled by the root of that magnitude.
fn symmetric_rank_one(m: &DMatrix<f64>) -> Option<DVector<f64>> {
    if !m.iter().all(|v| v.is_finite()) {
        return None;
    }
    let eig = SymmetricEigen::try_new(m.clone(), 1e-15, 500)?;
    let top = (0..eig.eigenvalues.len()).max_by(|&a, &b| {
        eig.eigenvalues[a]
            .abs()
            .total_cmp(&eig.eigenvalues[b].abs())
    })?;
    let value = eig.eigenvalues[top];
    (value.abs() > 0.0).then(|| eig.eigenvectors.column(top) * value.abs().sqrt())
}

/// The depths: the rank-1 factor of `Lambda` with positive sum; `None` when `Lambda`'s dominant eigenvalue is
/// not positive (no real depths).
fn rank_one_factor(products: &DMatrix<f64>) -> Option<DVector<f64>> {
    if !products.iter().all(|v| v.is_finite()) {
        return None;
    }
    let eig = SymmetricEigen::try_new(products.clone(), 1e-15, 500)?;
    let top = (0..eig.eigenvalues.len())
        .max_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]))?;
    let value = eig.eigenvalues[top];
    if value.is_nan() || value <= 0.0 {
        return None;
    }
    let mut depths: DVector<f64> = eig.eigenvectors.column(top) * value.sqrt();
    if depths.sum() < 0.0 {
        depths = -depths;
    }
    Some(depths)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_indices_are_a_bijection() {
        for n in 4..=MAX_POINTS {
            let layout = Layout { n };
            let mut seen = vec![false; layout.len()];
            for i in 0..n {
                for j in i..n {
                    let k = layout.index(i, j);
                    assert!(!seen[k]);
                    seen[k] = true;
                    assert_eq!(k, layout.index(j, i));
                }
            }
            assert_eq!(seen.iter().filter(|&&s| !s).count(), 1);
            assert!(!seen[layout.rho()]);
        }
    }

    #[test]
    fn spread_subsets_are_distinct_indices() {
        let xs: Vec<Vector3<f64>> = (0..20)
            .map(|i| Vector3::new((i * 7 % 11) as f64, (i * 3 % 5) as f64, i as f64))
            .collect();
        for s in spread_subsets(&xs, MAX_POINTS, SUBSETS) {
            let mut sorted = s.clone();
            sorted.sort();
            sorted.dedup();
            assert_eq!(sorted.len(), MAX_POINTS);
        }
    }

    #[test]
    fn degenerate_input_gives_no_pose() {
        let xs: Vec<Vector3<f64>> = (0..5).map(|i| Vector3::new(i as f64, 1.0, 2.0)).collect();
        let bs = vec![Vector3::z(); 5];
        assert!(ansar(&xs, &bs).is_empty());
        assert!(ansar(&xs[..3], &bs[..3]).is_empty());
        let nan = vec![Vector3::new(f64::NAN, 0.0, 1.0); 5];
        assert!(ansar(&xs, &nan).is_empty());
    }
}
