//! Symmetric positive-definite block-tridiagonal systems: the normal equations of a chain of states coupled only to
//! their neighbours (a sequence under a Markov motion model). Solved by block Cholesky elimination along the chain
//! in `O(n D^3)`; the diagonal blocks of the inverse (each state's marginal covariance) come from the backward
//! recursion of the Rauch-Tung-Striebel smoother, `S_k^-1 + G_k Sigma_(k+1) G_k^T` with `G_k = S_k^-1 B_k`
//! (Rauch, Tung & Striebel, AIAA Journal 3(8), 1965).

use nalgebra::{Cholesky, SMatrix, SVector};

/// A block of the system.
pub type Block<const D: usize> = SMatrix<f64, D, D>;

/// The system `A x = b` with diagonal blocks `diagonal[k]` and the blocks `upper[k] = A[k][k + 1]`.
#[derive(Debug, Clone)]
pub struct BlockTridiagonal<const D: usize> {
    /// The diagonal blocks.
    pub diagonal: Vec<Block<D>>,
    /// The blocks above the diagonal (one fewer).
    pub upper: Vec<Block<D>>,
}

/// The elimination of a [`BlockTridiagonal`] system: the Schur complements `S_k = L_k L_k^T` and the couplings
/// `X_k = L_k^-1 B_k`.
pub struct Factored<'a, const D: usize> {
    upper: &'a [Block<D>],
    schur: Vec<Cholesky<f64, nalgebra::Const<D>>>,
    coupling: Vec<Block<D>>,
}

impl<const D: usize> BlockTridiagonal<D> {
    /// `n` zero blocks.
    pub fn zeros(n: usize) -> Self {
        Self {
            diagonal: vec![Block::<D>::zeros(); n],
            upper: vec![Block::<D>::zeros(); n.saturating_sub(1)],
        }
    }

    /// The block Cholesky elimination along the chain; `None` when a Schur complement is not positive definite.
    pub fn factor(&self) -> Option<Factored<'_, D>> {
        self.factor_shifted(|_, d| *d)
    }

    /// [`BlockTridiagonal::factor`] of the system with each diagonal block `D_k` replaced by `shift(k, D_k)` (a
    /// damping), the system itself unchanged.
    pub fn factor_shifted(
        &self,
        shift: impl Fn(usize, &Block<D>) -> Block<D>,
    ) -> Option<Factored<'_, D>> {
        let n = self.diagonal.len();
        let mut schur: Vec<Cholesky<f64, nalgebra::Const<D>>> = Vec::with_capacity(n);
        let mut coupling: Vec<Block<D>> = Vec::with_capacity(n.saturating_sub(1));
        for (k, d) in self.diagonal.iter().enumerate() {
            // S_k = D_k - B_(k-1)^T S_(k-1)^-1 B_(k-1) = D_k - X_(k-1)^T X_(k-1)
            let d = shift(k, d);
            let s = match k {
                0 => d,
                _ => d - coupling[k - 1].transpose() * coupling[k - 1],
            };
            let ch = Cholesky::new(s)?;
            if k + 1 < n {
                coupling.push(ch.l_dirty().solve_lower_triangular(&self.upper[k])?);
            }
            schur.push(ch);
        }
        Some(Factored {
            upper: &self.upper,
            schur,
            coupling,
        })
    }
}

impl<const D: usize> Factored<'_, D> {
    /// The solution of `A x = b`.
    pub fn solve(&self, b: &[SVector<f64, D>]) -> Vec<SVector<f64, D>> {
        let n = self.schur.len();
        // forward: b'_k = b_k - B_(k-1)^T S_(k-1)^-1 b'_(k-1) = b_k - X_(k-1)^T L_(k-1)^-1 b'_(k-1)
        let mut reduced: Vec<SVector<f64, D>> = Vec::with_capacity(n);
        for k in 0..n {
            let mut r = b[k];
            if k > 0 {
                let half = self.schur[k - 1]
                    .l_dirty()
                    .solve_lower_triangular(&reduced[k - 1])
                    .unwrap_or_else(SVector::<f64, D>::zeros);
                r -= self.coupling[k - 1].transpose() * half;
            }
            reduced.push(r);
        }
        // backward: x_k = S_k^-1 (b'_k - B_k x_(k+1))
        let mut x = vec![SVector::<f64, D>::zeros(); n];
        for k in (0..n).rev() {
            let mut r = reduced[k];
            if k + 1 < n {
                r -= self.upper[k] * x[k + 1];
            }
            x[k] = self.schur[k].solve(&r);
        }
        x
    }

    /// The diagonal blocks of `A^-1`.
    pub fn inverse_diagonal(&self) -> Vec<Block<D>> {
        let n = self.schur.len();
        let mut sigma = vec![Block::<D>::zeros(); n];
        for k in (0..n).rev() {
            sigma[k] = self.backward_step(k, sigma.get(k + 1));
        }
        sigma
    }

    /// The diagonal block `k` of `A^-1` alone (the recursion from the last block down to `k`).
    pub fn inverse_diagonal_at(&self, k: usize) -> Block<D> {
        let n = self.schur.len();
        let mut sigma = self.backward_step(n - 1, None);
        for j in (k..n - 1).rev() {
            sigma = self.backward_step(j, Some(&sigma));
        }
        sigma
    }

    /// The blocks `k..n` of `A^-1` on and above the diagonal: `(Sigma_jj, Sigma_j(j+1))` for `j` in `k..n`, the last
    /// without the second (`Sigma_j(j+1) = -S_j^-1 B_j Sigma_(j+1)(j+1)`).
    pub fn inverse_blocks_from(&self, k: usize) -> Vec<(Block<D>, Option<Block<D>>)> {
        let n = self.schur.len();
        let mut out: Vec<(Block<D>, Option<Block<D>>)> = Vec::with_capacity(n - k);
        let mut next: Option<Block<D>> = None;
        for j in (k..n).rev() {
            let diagonal = self.backward_step(j, next.as_ref());
            let above = next.map(|s| -(self.schur[j].solve(&self.upper[j])) * s);
            out.push((diagonal, above));
            next = Some(diagonal);
        }
        out.reverse();
        out
    }

    /// `Sigma_k` from `Sigma_(k+1)` (none for the last block).
    fn backward_step(&self, k: usize, next: Option<&Block<D>>) -> Block<D> {
        let s_inv = self.schur[k].inverse();
        match next {
            Some(next) => {
                let g = s_inv * self.upper[k];
                s_inv + g * next * g.transpose()
            }
            None => s_inv,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;
    use nalgebra::DMatrix;

    /// `A x`.
    fn multiply(a: &BlockTridiagonal<3>, x: &[SVector<f64, 3>]) -> Vec<SVector<f64, 3>> {
        (0..x.len())
            .map(|k| {
                let mut y = a.diagonal[k] * x[k];
                if k > 0 {
                    y += a.upper[k - 1].transpose() * x[k - 1];
                }
                if k + 1 < x.len() {
                    y += a.upper[k] * x[k + 1];
                }
                y
            })
            .collect()
    }

    fn random_system(rng: &mut Rng, n: usize) -> (BlockTridiagonal<3>, DMatrix<f64>) {
        let mut a = BlockTridiagonal::<3>::zeros(n);
        for k in 0..n {
            let m = Block::<3>::from_fn(|_, _| rng.uniform_in(-1.0, 1.0));
            a.diagonal[k] = m * m.transpose() + Block::<3>::identity() * 4.0;
            if k + 1 < n {
                a.upper[k] = Block::<3>::from_fn(|_, _| rng.uniform_in(-0.7, 0.7));
            }
        }
        let mut dense = DMatrix::<f64>::zeros(3 * n, 3 * n);
        for k in 0..n {
            dense
                .view_mut((3 * k, 3 * k), (3, 3))
                .copy_from(&a.diagonal[k]);
            if k + 1 < n {
                dense
                    .view_mut((3 * k, 3 * k + 3), (3, 3))
                    .copy_from(&a.upper[k]);
                dense
                    .view_mut((3 * k + 3, 3 * k), (3, 3))
                    .copy_from(&a.upper[k].transpose());
            }
        }
        (a, dense)
    }

    #[test]
    fn the_chain_solve_and_the_marginals_equal_the_dense_ones() {
        let mut rng = Rng::new(3);
        for n in [1, 2, 7] {
            let (a, dense) = random_system(&mut rng, n);
            let b: Vec<SVector<f64, 3>> = (0..n)
                .map(|_| SVector::<f64, 3>::from_fn(|_, _| rng.uniform_in(-1.0, 1.0)))
                .collect();
            let f = a.factor().expect("positive definite");
            let x = f.solve(&b);
            let back = multiply(&a, &x);
            for k in 0..n {
                assert!((back[k] - b[k]).norm() < 1e-12);
            }
            let inverse = dense.try_inverse().unwrap();
            for (k, s) in f.inverse_diagonal().iter().enumerate() {
                let want = inverse.view((3 * k, 3 * k), (3, 3));
                assert!((s - want).norm() < 1e-12, "block {k}");
                assert!(
                    (f.inverse_diagonal_at(k) - want).norm() < 1e-12,
                    "block {k} alone"
                );
            }
        }
    }

    #[test]
    fn an_indefinite_system_is_refused() {
        let mut a = BlockTridiagonal::<3>::zeros(2);
        a.diagonal[0] = Block::<3>::identity();
        a.diagonal[1] = Block::<3>::identity();
        a.upper[0] = Block::<3>::identity() * 2.0;
        assert!(a.factor().is_none());
    }
}
