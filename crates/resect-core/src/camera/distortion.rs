//! The Brown-Conrady lens distortion on normalized image coordinates, shared by the OpenCV and the
//! photogrammetric camera models, and its inversion by Newton's method.
//!
//! References: D. C. Brown, "Decentering distortion of lenses", Photogrammetric Engineering 32(3), 1966
//! (radial and decentering terms); J. Heikkilae, "Geometric camera calibration using circular control points",
//! IEEE TPAMI 22(10), 2000, eq. (3)-(4); the OpenCV documentation of `calib3d` ("Camera Calibration and 3D
//! Reconstruction", the rational and thin prism terms).
//!
//! With `r² = x² + y²`:
//! ```text
//! radial  = (1 + k1 r² + k2 r⁴ + k3 r⁶) / (1 + k4 r² + k5 r⁴ + k6 r⁶)
//! x_d     = x radial + 2 p1 x y + p2 (r² + 2 x²) + s1 r² + s2 r⁴
//! y_d     = y radial + p1 (r² + 2 y²) + 2 p2 x y + s3 r² + s4 r⁴
//! ```
//!
//! Two inversions. [`BrownDistortion::undistort`] takes one point, with step halving and a sampled check of the
//! branch it lands on. [`BrownDistortion::undistort_all`] takes many, eight at a time: from one step of the
//! fixed-point iteration of OpenCV's `cv::undistortPoints` (OpenCV documentation, `calib3d`), a few Newton steps,
//! and a point is accepted only inside the disc of [`BrownDistortion::invertible_radius`], computed once per
//! camera, on which the symmetric part `S` of the Jacobian is positive definite. There every eigenvalue of the
//! Jacobian has a positive real part (its real part lies between the extreme eigenvalues of `S`: I. Bendixson, "Sur
//! les racines d'une équation fondamentale", Acta Mathematica 25, 1902), so its determinant and trace are
//! positive, and for two points `a != b` of the (convex) disc `(a - b)·(D(a) - D(b)) > 0`, so the distortion is
//! one to one there: the disc holds only preimages the per-point check accepts, and each pixel has at most one.

use super::lanes::{self, Lanes, NEWTON_STEPS, NEWTON_TOLERANCE};
use super::UnprojectError;
use crate::geometry::poly;
use nalgebra::{Matrix2, Vector2, Vector3};
use wide::f64x8;

/// Maximum number of Newton iterations of [`BrownDistortion::undistort`].
pub const MAX_UNDISTORT_ITERATIONS: usize = 50;

/// The largest radius of the invertible disc of a distortion with decentering or thin prism terms
/// ([`BrownDistortion::invertible_radius`]), whose bound on those terms is taken at the disc's edge: 76 deg off
/// the axis, beyond the field of any rectilinear lens. Farther points are left to the per-point solver.
pub const MAX_INVERTIBLE_RADIUS: f64 = 4.0;

/// Brown-Conrady distortion coefficients in OpenCV's order and meaning (all dimensionless: they act on
/// normalized image coordinates).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BrownDistortion {
    /// Radial numerator coefficients k1, k2, k3.
    pub k1: f64,
    /// See `k1`.
    pub k2: f64,
    /// See `k1`.
    pub k3: f64,
    /// Radial denominator (rational) coefficients k4, k5, k6.
    pub k4: f64,
    /// See `k4`.
    pub k5: f64,
    /// See `k4`.
    pub k6: f64,
    /// Tangential (decentering) coefficients p1, p2.
    pub p1: f64,
    /// See `p1`.
    pub p2: f64,
    /// Thin prism coefficients: s1 r² + s2 r⁴ on x, s3 r² + s4 r⁴ on y.
    pub s1: f64,
    /// See `s1`.
    pub s2: f64,
    /// See `s1`.
    pub s3: f64,
    /// See `s1`.
    pub s4: f64,
}

impl BrownDistortion {
    /// All coefficients, in the order k1 k2 k3 k4 k5 k6 p1 p2 s1 s2 s3 s4.
    pub fn coefficients(&self) -> [f64; 12] {
        [
            self.k1, self.k2, self.k3, self.k4, self.k5, self.k6, self.p1, self.p2, self.s1,
            self.s2, self.s3, self.s4,
        ]
    }

    /// Whether every coefficient is finite.
    pub fn is_finite(&self) -> bool {
        self.coefficients().iter().all(|c| c.is_finite())
    }

    /// The distorted normalized coordinates, or `None` where the rational denominator vanishes or the result
    /// is not finite.
    pub fn distort(&self, n: &Vector2<f64>) -> Option<Vector2<f64>> {
        self.distort_with_jacobian(n).map(|(d, _)| d)
    }

    /// The distorted normalized coordinates and the 2 x 2 Jacobian of the distortion.
    pub fn distort_with_jacobian(&self, n: &Vector2<f64>) -> Option<(Vector2<f64>, Matrix2<f64>)> {
        let t = self.terms(n.x, n.y);
        if t.den == 0.0 || !t.den.is_finite() {
            return None;
        }
        let d = Vector2::new(t.distorted[0], t.distorted[1]);
        let [j00, j01, j10, j11] = t.jacobian;
        let j = Matrix2::new(j00, j01, j10, j11);
        if d.iter().chain(j.iter()).all(|v| v.is_finite()) {
            Some((d, j))
        } else {
            None
        }
    }

    /// The radial factor at `r²`, its derivative in `r²` and the rational denominator, for one point or lanes of
    /// points; the denominator is left out when its coefficients are zero.
    #[inline(always)]
    fn radial<T: Lanes>(&self, r2: T) -> (T, T, T) {
        let num = ((r2 * self.k3 + self.k2) * r2 + self.k1) * r2 + 1.0;
        // d num / d r²
        let dnum = (r2 * (3.0 * self.k3) + 2.0 * self.k2) * r2 + self.k1;
        if [self.k4, self.k5, self.k6] == [0.0; 3] {
            return (num, dnum, T::from(1.0));
        }
        let den = ((r2 * self.k6 + self.k5) * r2 + self.k4) * r2 + 1.0;
        let dden = (r2 * (3.0 * self.k6) + 2.0 * self.k5) * r2 + self.k4;
        (num / den, (dnum * den - num * dden) / (den * den), den)
    }

    /// The distortion at `(x, y)`, for one point or lanes of points, unchecked (see [`Terms`]). The rational,
    /// decentering and thin prism parts are left out when their coefficients are zero.
    #[inline(always)]
    fn terms<T: Lanes>(&self, x: T, y: T) -> Terms<T> {
        let r2 = x * x + y * y;
        let (radial, dradial, den) = self.radial(r2);
        let (xx, xy, yy) = (x * x, x * y, y * y);
        let two_dradial = dradial * 2.0;
        let (mut xd, mut yd) = (x * radial, y * radial);
        let mut j = [
            radial + xx * two_dradial,
            xy * two_dradial,
            xy * two_dradial,
            radial + yy * two_dradial,
        ];
        if self.p1 != 0.0 || self.p2 != 0.0 {
            let (p1, p2) = (self.p1, self.p2);
            xd = xd + xy * (2.0 * p1) + (r2 + xx * 2.0) * p2;
            yd = yd + (r2 + yy * 2.0) * p1 + xy * (2.0 * p2);
            let cross = x * (2.0 * p1) + y * (2.0 * p2);
            j = [
                j[0] + y * (2.0 * p1) + x * (6.0 * p2),
                j[1] + cross,
                j[2] + cross,
                j[3] + y * (6.0 * p1) + x * (2.0 * p2),
            ];
        }
        if [self.s1, self.s2, self.s3, self.s4] != [0.0; 4] {
            let r4 = r2 * r2;
            xd = xd + r2 * self.s1 + r4 * self.s2;
            yd = yd + r2 * self.s3 + r4 * self.s4;
            // d(s1 r² + s2 r⁴) / d r² and its y counterpart, times 2
            let prism_x = (r2 * (2.0 * self.s2) + self.s1) * 2.0;
            let prism_y = (r2 * (2.0 * self.s4) + self.s3) * 2.0;
            j = [
                j[0] + x * prism_x,
                j[1] + y * prism_x,
                j[2] + x * prism_y,
                j[3] + y * prism_y,
            ];
        }
        Terms {
            distorted: [xd, yd],
            jacobian: j,
            radial,
            den,
        }
    }

    /// The undistorted normalized coordinates of distorted ones, accurate to about 1e-13 (relative to
    /// `max(1, |distorted|)`).
    ///
    /// A few fixed-point steps (`x <- (x_d - tangential(x)) / radial(x)`, kept only while they reduce the
    /// residual) give the start, then Newton's method on the 2 x 2 Jacobian with step halving. The result must
    /// lie on the central branch ([`BrownDistortion::is_on_central_branch`]); a solution on a folded branch
    /// beyond the turning point of the distortion would be a wrong bearing, so it is rejected.
    ///
    /// Errors: `NotFinite` for a non-finite input; `NoConvergence` when the residual does not fall below the
    /// tolerance within [`MAX_UNDISTORT_ITERATIONS`] iterations, the Jacobian is singular, or the solution is
    /// on a folded branch.
    pub fn undistort(&self, distorted: &Vector2<f64>) -> Result<Vector2<f64>, UnprojectError> {
        if !distorted.iter().all(|v| v.is_finite()) || !self.is_finite() {
            return Err(UnprojectError::NotFinite);
        }
        let scale = distorted.norm().max(1.0);
        // Newton runs until the residual reaches rounding level (or stops decreasing); the result is accepted
        // when the residual is below `tolerance`.
        let target = 4.0 * f64::EPSILON * scale;
        let tolerance = 1e-13 * scale;
        let residual_of = |n: &Vector2<f64>| {
            self.distort_with_jacobian(n)
                .map(|(d, j)| (d - distorted, j))
        };

        // Fixed-point start.
        let mut n = *distorted;
        let (mut residual, mut jacobian) = residual_of(&n).ok_or(UnprojectError::NoConvergence)?;
        for _ in 0..5 {
            let r2 = n.norm_squared();
            let num = 1.0 + self.k1 * r2 + self.k2 * r2 * r2 + self.k3 * r2 * r2 * r2;
            let den = 1.0 + self.k4 * r2 + self.k5 * r2 * r2 + self.k6 * r2 * r2 * r2;
            if num == 0.0 || den == 0.0 {
                break;
            }
            let radial = num / den;
            let tangential = (residual + distorted) - n * radial;
            let candidate = (distorted - tangential) / radial;
            match residual_of(&candidate) {
                Some((r, j)) if r.norm() < residual.norm() => {
                    n = candidate;
                    residual = r;
                    jacobian = j;
                }
                _ => break,
            }
        }

        // Newton with step halving.
        for _ in 0..MAX_UNDISTORT_ITERATIONS {
            if residual.norm() <= target {
                break;
            }
            let det = jacobian.determinant();
            let scale = jacobian.abs().max().max(f64::MIN_POSITIVE);
            if !det.is_finite() || det.abs() <= 1e-14 * scale * scale {
                return Err(UnprojectError::NoConvergence);
            }
            let inverse =
                Matrix2::new(jacobian.m22, -jacobian.m12, -jacobian.m21, jacobian.m11) / det;
            let step = inverse * residual;
            let mut t = 1.0;
            let mut accepted = false;
            for _ in 0..30 {
                let candidate = n - step * t;
                if let Some((r, j)) = residual_of(&candidate) {
                    if r.norm() < residual.norm() {
                        n = candidate;
                        residual = r;
                        jacobian = j;
                        accepted = true;
                        break;
                    }
                }
                t *= 0.5;
            }
            if !accepted {
                break;
            }
        }
        if residual.norm() <= tolerance && self.is_on_central_branch(&n) {
            Ok(n)
        } else {
            Err(UnprojectError::NoConvergence)
        }
    }

    /// Whether `n` lies on the branch of the distortion that contains the centre: the Jacobian keeps a positive
    /// determinant on the segment from the origin to `n` (sampled), and a positive trace at `n`. This rejects
    /// preimages beyond a fold of the distortion (where the radial factor turns back or goes negative), which
    /// re-project onto the pixel but are not the bearing that was imaged.
    pub fn is_on_central_branch(&self, n: &Vector2<f64>) -> bool {
        const SAMPLES: usize = 32;
        for i in 1..=SAMPLES {
            let t = i as f64 / SAMPLES as f64;
            match self.distort_with_jacobian(&(n * t)) {
                Some((_, j)) if j.determinant() > 0.0 && (i < SAMPLES || j.trace() > 0.0) => {}
                _ => return false,
            }
        }
        true
    }

    /// Whether every coefficient is zero (the distortion is the identity).
    pub fn is_zero(&self) -> bool {
        self.coefficients().iter().all(|&c| c == 0.0)
    }

    /// The radius of a disc of undistorted normalized coordinates on which the symmetric part of the Jacobian is
    /// positive definite (infinite when the whole plane is such; `NaN` for non-finite coefficients): computed once
    /// per camera, it stands for [`BrownDistortion::is_on_central_branch`] of every point of the disc, which the
    /// distortion maps one to one onto its image.
    ///
    /// The radial part of the Jacobian is symmetric with eigenvalues `R` and `R + 2 s dR/ds` (= `d(r R)/dr`) at
    /// `s = r²`; for a radial distortion the disc ends where the first of them or the rational denominator reaches
    /// zero (the fold). The tangential and thin prism part has a norm of at most `r (α + β r²)`, with
    /// `α = sqrt(48 (p1² + p2²)) + 2 (|s1| + |s3|)` and `β = 4 (|s2| + |s4|)` (Frobenius norm and Cauchy-Schwarz
    /// on its entries), which is at most `c`, its value at `min(fold, MAX_INVERTIBLE_RADIUS)`, on the disc up to
    /// there: the disc then ends where the radial eigenvalues (1 at the centre) come down to `c`, the roots of
    /// `num - c den` and `(R + 2 s dR/ds) den² - c den²`, polynomials in `s`, and there is none for `c >= 1`. It
    /// is shrunk by a relative 1e-9 against rounding.
    pub fn invertible_radius(&self) -> f64 {
        if !self.is_finite() {
            return f64::NAN;
        }
        let num = [1.0, self.k1, self.k2, self.k3];
        let den = [1.0, self.k4, self.k5, self.k6];
        let (dnum, dden) = (poly::derivative(&num), poly::derivative(&den));
        // (R + 2 s dR/ds) den²
        let slope = poly::lin(
            1.0,
            &poly::mul(&num, &den),
            2.0,
            &poly::mul(
                &[0.0, 1.0],
                &poly::lin(1.0, &poly::mul(&dnum, &den), -1.0, &poly::mul(&num, &dden)),
            ),
        );
        let den2 = poly::mul(&den, &den);
        // the first radius where the radial eigenvalues come down to `c`
        let reach_of = |c: f64| {
            let conditions = [
                den.to_vec(),
                poly::lin(1.0, &num, -c, &den),
                poly::lin(1.0, &slope, -c, &den2),
            ];
            let s = conditions
                .iter()
                .flat_map(|p| poly::real_roots(p))
                .filter(|&s| s > 0.0)
                .fold(f64::INFINITY, f64::min);
            s.sqrt()
        };
        let fold = reach_of(0.0);
        let alpha = (48.0 * (self.p1 * self.p1 + self.p2 * self.p2)).sqrt()
            + 2.0 * (self.s1.abs() + self.s3.abs());
        let beta = 4.0 * (self.s2.abs() + self.s4.abs());
        let radius = if alpha == 0.0 && beta == 0.0 {
            fold
        } else {
            let edge = fold.min(MAX_INVERTIBLE_RADIUS);
            let c = edge * (alpha + beta * edge * edge);
            // the radial eigenvalues are 1 at the centre: a bound of 1 or more leaves no disc
            if c < 1.0 {
                edge.min(reach_of(c))
            } else {
                0.0
            }
        };
        radius * (1.0 - 1e-9)
    }

    /// The unit vectors along `(x, y, 1)` of the undistorted normalized coordinates `(x, y)` of many distorted
    /// ones, eight at a time, where the batched iteration settles inside the disc of `radius`
    /// ([`BrownDistortion::invertible_radius`]), and the indices of the points where it does not (increasing),
    /// for the caller's per-point solver ([`BrownDistortion::undistort`]) to decide. Where it settles, the point
    /// is the one [`BrownDistortion::undistort`] finds, to a residual below [`NEWTON_TOLERANCE`] (relative to
    /// `max(1, |distorted|)`).
    ///
    /// Each point starts from one step of the fixed-point iteration of OpenCV's `undistortPoints`,
    /// `x <- (x_d - tangential(x)) / radial(x)` from `x = x_d`, and takes Newton steps on the 2 x 2 Jacobian
    /// (on the radius alone for a radial distortion) until its residual is below the tolerance, at most
    /// [`NEWTON_STEPS`].
    pub fn undistort_all(
        &self,
        radius: f64,
        distorted: &[Vector2<f64>],
    ) -> (Vec<Vector3<f64>>, Vec<usize>) {
        let mut bearings = Vec::with_capacity(distorted.len());
        let mut unsettled = Vec::new();
        for (c, chunk) in distorted.chunks(8).enumerate() {
            let (xd, yd) = lanes::load8(chunk);
            let (x, y, settled) = self.undistort_lanes(radius, xd, yd);
            let s = f64x8::ONE / (x * x + y * y + f64x8::ONE).sqrt();
            let at = (8 * c, chunk.len());
            lanes::push(
                (x * s, y * s, s),
                settled,
                at,
                &mut bearings,
                &mut unsettled,
            );
        }
        (bearings, unsettled)
    }

    /// [`BrownDistortion::undistort_all`] of eight points in lanes: the undistorted coordinates and the mask of
    /// the lanes that settled inside the disc of `radius` (where `x² + y²` is finite).
    fn undistort_lanes(&self, radius: f64, xd: f64x8, yd: f64x8) -> (f64x8, f64x8, f64x8) {
        let tolerance = (xd * xd + yd * yd).max(f64x8::ONE) * (NEWTON_TOLERANCE * NEWTON_TOLERANCE);
        let (x, y, settled) = if self.is_radial() {
            self.radial_newton(xd, yd, tolerance)
        } else {
            self.newton(xd, yd, tolerance)
        };
        let inside = (x * x + y * y).simd_lt(f64x8::splat(radius * radius));
        (x, y, settled & inside)
    }

    /// Whether the distortion is radial only (no decentering, no thin prism).
    fn is_radial(&self) -> bool {
        [self.p1, self.p2, self.s1, self.s2, self.s3, self.s4] == [0.0; 6]
    }

    /// Newton's method on the 2 x 2 Jacobian from one fixed-point step, until the squared residual is below
    /// `tolerance` (per lane) or [`NEWTON_STEPS`] were taken: the coordinates and the lanes that settled.
    #[inline(always)]
    fn newton(&self, xd: f64x8, yd: f64x8, tolerance: f64x8) -> (f64x8, f64x8, f64x8) {
        let start = self.terms(xd, yd);
        // the tangential part at x_d is distorted(x_d) - x_d radial(x_d)
        let mut x = (xd - (start.distorted[0] - xd * start.radial)) / start.radial;
        let mut y = (yd - (start.distorted[1] - yd * start.radial)) / start.radial;
        let mut settled = f64x8::ZERO;
        for step in 0..=NEWTON_STEPS {
            let t = self.terms(x, y);
            let (ex, ey) = (t.distorted[0] - xd, t.distorted[1] - yd);
            settled |= (ex * ex + ey * ey).simd_le(tolerance);
            if settled.all() || step == NEWTON_STEPS {
                break;
            }
            let [a, b, c, d] = t.jacobian;
            let per_det = f64x8::ONE / (a * d - b * c);
            x = settled.select(x, x - (d * ex - b * ey) * per_det);
            y = settled.select(y, y - (a * ey - c * ex) * per_det);
        }
        (x, y, settled)
    }

    /// [`BrownDistortion::newton`] for a radial distortion, in one dimension: the point is `q x_d` with
    /// `q R(q² |x_d|²) = 1`, whose derivative in `q` is `R + 2 r² dR/dr²` at `r² = q² |x_d|²`; the residual of
    /// the 2-D problem is `|q R - 1| |x_d|`. The start `q = 1 / R(|x_d|²)` is the fixed-point step.
    #[inline(always)]
    fn radial_newton(&self, xd: f64x8, yd: f64x8, tolerance: f64x8) -> (f64x8, f64x8, f64x8) {
        let sd = xd * xd + yd * yd;
        let mut q = f64x8::ONE / self.radial(sd).0;
        let mut settled = f64x8::ZERO;
        for step in 0..=NEWTON_STEPS {
            let s = q * q * sd;
            let (radial, dradial, _) = self.radial(s);
            let e = q * radial - f64x8::ONE;
            settled |= (e * e * sd).simd_le(tolerance);
            if settled.all() || step == NEWTON_STEPS {
                break;
            }
            q = settled.select(q, q - e / (radial + s * dradial * 2.0));
        }
        (q * xd, q * yd, settled)
    }
}

/// The distortion at a point (or at points in lanes), unchecked: the distorted coordinates, the Jacobian
/// `[dx_d/dx, dx_d/dy, dy_d/dx, dy_d/dy]`, the radial factor and the rational denominator.
struct Terms<T> {
    distorted: [T; 2],
    jacobian: [T; 4],
    radial: T,
    den: T,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> BrownDistortion {
        BrownDistortion {
            k1: -0.21,
            k2: 0.04,
            k3: 0.003,
            k4: 0.12,
            k5: -0.01,
            k6: 0.002,
            p1: 1.1e-3,
            p2: -6e-4,
            s1: 2e-4,
            s2: -1e-5,
            s3: -3e-4,
            s4: 2e-5,
        }
    }

    #[test]
    fn jacobian_matches_central_differences() {
        let d = sample();
        for &(x, y) in &[
            (0.3, -0.2),
            (-0.7, 0.45),
            (0.01, 0.9),
            (0.0, 0.0),
            (-1.1, -0.6),
        ] {
            let n = Vector2::new(x, y);
            let (_, j) = d.distort_with_jacobian(&n).unwrap();
            let h = 1e-6;
            for c in 0..2 {
                let mut e = Vector2::zeros();
                e[c] = h;
                let fd = (d.distort(&(n + e)).unwrap() - d.distort(&(n - e)).unwrap()) / (2.0 * h);
                for r in 0..2 {
                    let err = (fd[r] - j[(r, c)]).abs();
                    assert!(
                        err <= 1e-6 * j[(r, c)].abs().max(1.0),
                        "({x},{y}) d{r}/d{c}: {} vs {}",
                        j[(r, c)],
                        fd[r]
                    );
                }
            }
        }
    }

    #[test]
    fn undistort_inverts_distort() {
        let d = sample();
        for i in 0..21 {
            for k in 0..21 {
                let n = Vector2::new(-1.0 + 0.1 * i as f64, -0.8 + 0.08 * k as f64);
                let back = d.undistort(&d.distort(&n).unwrap()).unwrap();
                assert!((back - n).norm() < 1e-12, "{n:?} -> {back:?}");
            }
        }
    }

    #[test]
    fn undistort_refuses_beyond_the_turning_point() {
        // x (1 - 0.5 x²) reaches at most 0.544 at x = 0.816: 0.7 has no preimage on the valid branch.
        let d = BrownDistortion {
            k1: -0.5,
            ..Default::default()
        };
        assert_eq!(
            d.undistort(&Vector2::new(0.7, 0.0)),
            Err(UnprojectError::NoConvergence)
        );
        assert_eq!(
            d.undistort(&Vector2::new(f64::NAN, 0.0)),
            Err(UnprojectError::NotFinite)
        );
        let ok = d.undistort(&Vector2::new(0.5, 0.0)).unwrap();
        assert!((d.distort(&ok).unwrap() - Vector2::new(0.5, 0.0)).norm() < 1e-13);
        assert!(ok.x < 0.8165);
    }
}
