//! Small symmetric positive-definite systems of a size known at compile time: the factorization `A = L D L^T`
//! (the square-root-free form of Cholesky's) written out over fixed-size arrays, so that the loops unroll and
//! each column waits on one division instead of a square root and a division (the normal equations of a pose,
//! 6 x 6, are factored at every step of a refinement; nalgebra's general decomposition takes several times as
//! long there).

use nalgebra::{SMatrix, SVector};

/// `A = L D L^T` of a symmetric positive-definite `D x D` matrix: `l` unit lower triangular by rows (its
/// diagonal not stored), and the reciprocals of the pivots `D`.
#[derive(Debug, Clone, Copy)]
pub struct Ldlt<const D: usize> {
    l: [[f64; D]; D],
    inverse_pivot: [f64; D],
}

impl<const D: usize> Ldlt<D> {
    /// The factors of `a` (its lower triangle is read); `None` when a pivot is not positive (or is not finite),
    /// that is, when `a` is not positive definite to working precision.
    pub fn new(a: &SMatrix<f64, D, D>) -> Option<Self> {
        let mut l = [[0.0; D]; D];
        // ld[i][k] = l[i][k] d[k], kept so that each product is formed once
        let mut ld = [[0.0; D]; D];
        let mut inverse_pivot = [0.0; D];
        // every loop runs over 0..D with the triangle as a condition, so that the compiler unrolls them all
        for j in 0..D {
            let mut pivot = a[(j, j)];
            for k in 0..D {
                if k < j {
                    pivot -= l[j][k] * ld[j][k];
                }
            }
            if !(pivot > 0.0 && pivot.is_finite()) {
                return None;
            }
            inverse_pivot[j] = 1.0 / pivot;
            for i in 0..D {
                if i > j {
                    let mut s = a[(i, j)];
                    for k in 0..D {
                        if k < j {
                            s -= l[i][k] * ld[j][k];
                        }
                    }
                    ld[i][j] = s;
                    l[i][j] = s * inverse_pivot[j];
                }
            }
        }
        Some(Self { l, inverse_pivot })
    }

    /// `x` with `A x = b`: forward substitution with `L`, the pivots, then back substitution with `L^T`.
    pub fn solve(&self, b: &SVector<f64, D>) -> SVector<f64, D> {
        let mut y = [0.0; D];
        for i in 0..D {
            let mut s = b[i];
            for k in 0..D {
                if k < i {
                    s -= self.l[i][k] * y[k];
                }
            }
            y[i] = s;
        }
        for i in 0..D {
            y[i] *= self.inverse_pivot[i];
        }
        for i in (0..D).rev() {
            let mut s = y[i];
            for k in 0..D {
                if k > i {
                    s -= self.l[k][i] * y[k];
                }
            }
            y[i] = s;
        }
        SVector::from(y)
    }

    /// `A^-1`, column by column (symmetric to rounding).
    pub fn inverse(&self) -> SMatrix<f64, D, D> {
        let mut out = SMatrix::<f64, D, D>::zeros();
        for j in 0..D {
            let column = self.solve(&SVector::from_fn(|i, _| f64::from(u8::from(i == j))));
            out.set_column(j, &column);
        }
        out
    }
}

/// The inverse of a symmetric positive definite matrix after scaling it to a unit diagonal (so that rotation and
/// translation of very different units keep their precision); `None` when it is singular.
pub fn invert_equilibrated<const D: usize>(a: &SMatrix<f64, D, D>) -> Option<SMatrix<f64, D, D>> {
    let d = SMatrix::<f64, D, 1>::from_fn(|i, _| {
        let v = a[(i, i)];
        if v > 0.0 && v.is_finite() {
            1.0 / v.sqrt()
        } else {
            0.0
        }
    });
    if d.iter().any(|&v| v == 0.0) {
        return None;
    }
    let scaled = SMatrix::<f64, D, D>::from_fn(|i, j| a[(i, j)] * d[i] * d[j]);
    let inv = Ldlt::new(&scaled)?.inverse();
    let out = SMatrix::<f64, D, D>::from_fn(|i, j| inv[(i, j)] * d[i] * d[j]);
    out.iter().all(|v| v.is_finite()).then_some(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;
    use nalgebra::{Matrix6, Vector6};

    fn random_spd(rng: &mut Rng, conditioning: f64) -> Matrix6<f64> {
        let m = Matrix6::from_fn(|_, _| rng.uniform_in(-1.0, 1.0));
        m * m.transpose() + Matrix6::identity() * conditioning
    }

    #[test]
    fn solves_and_inverts_as_the_general_decomposition() {
        let mut rng = Rng::new(3);
        for k in 0..50 {
            let a = random_spd(&mut rng, 10f64.powi(-(k % 8)));
            let b = Vector6::from_fn(|_, _| rng.uniform_in(-5.0, 5.0));
            let ours = Ldlt::new(&a).unwrap();
            let reference = a.cholesky().unwrap();
            let (x, x_ref) = (ours.solve(&b), reference.solve(&b));
            assert!((x - x_ref).norm() <= 1e-9 * x_ref.norm(), "{k}");
            assert!((a * x - b).norm() <= 1e-8 * b.norm() * a.norm() * x.norm().max(1.0));
            let (inv, inv_ref) = (ours.inverse(), reference.inverse());
            assert!((inv - inv_ref).norm() <= 1e-9 * inv_ref.norm(), "{k}");
        }
    }

    #[test]
    fn refuses_what_is_not_positive_definite() {
        let mut a = Matrix6::<f64>::identity();
        a[(3, 3)] = -1e-3;
        assert!(Ldlt::new(&a).is_none());
        a[(3, 3)] = 0.0;
        assert!(Ldlt::new(&a).is_none());
        a[(3, 3)] = f64::NAN;
        assert!(Ldlt::new(&a).is_none());
        // rank 5: the last pivot is rounding, not positive or far below the others
        let v = Vector6::new(1.0, 2.0, 3.0, 4.0, 5.0, 6.0);
        let rank_one = v * v.transpose();
        assert!(Ldlt::new(&rank_one).is_none());
    }
}
