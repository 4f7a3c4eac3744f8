//! The pinhole sums of [`super::linearize_pinhole`] on AVX2 with FMA: two points a step. Each point's projection
//! and residual come from [`super::pinhole_projection`] in scalar; the Jacobian columns of both points are then
//! built in the four lanes of 256-bit registers, `(u_a, v_a, u_b, v_b)`, by the formulas of the SSE2 loop, and
//! every sum of [`super::add_pinhole_products`] is a fused multiply-add. The lanes are folded back into the pairs of
//! [`super::PinholeSums`] at the end (lanes 0 + 2 and 1 + 3), so both paths give the same sums up to rounding.

use super::{
    add_pinhole_products, pinhole_projection, PinholeProjection, PinholeSums, BEHIND_CAMERA_PENALTY,
};
use crate::camera::Pinhole;
use crate::pose::Pose;
use nalgebra::{Vector2, Vector3};
use std::arch::x86_64::{
    __m256d, _mm256_add_pd, _mm256_blend_pd, _mm256_castpd256_pd128, _mm256_extractf128_pd,
    _mm256_fmadd_pd, _mm256_mul_pd, _mm256_permute_pd, _mm256_set1_pd, _mm256_setr_pd,
    _mm256_setzero_pd, _mm256_sub_pd, _mm_add_pd, _mm_cvtsd_f64, _mm_unpackhi_pd,
};
use wide::f64x2;

/// The cost, the sums of [`PinholeSums`] and the completeness over the points of `xs`, as the SSE2 loop gives them.
#[target_feature(enable = "avx2,fma")]
pub(super) fn pinhole_sums(
    pose: &Pose,
    xs: &[Vector3<f64>],
    pixels: &[Vector2<f64>],
    camera: &Pinhole,
) -> (f64, PinholeSums, bool) {
    let (fx, fy) = (camera.fx, camera.fy);
    let one = _mm256_set1_pd(1.0);
    let zero = _mm256_setzero_pd();
    let alternate = _mm256_setr_pd(-1.0, 1.0, -1.0, 1.0);
    let mut acc = [zero; 20];
    let (mut cost, mut complete) = (0.0, true);
    let n = xs.len().min(pixels.len());
    for i in (0..n).step_by(2) {
        // a point left out (behind the camera, past the end) is all zeros with a zero weight: its lanes add nothing
        let (a, ma) = weighted(
            pinhole_projection(pose, &xs[i], &pixels[i], camera),
            &mut cost,
        );
        let (b, mb) = match i + 1 < n {
            true => weighted(
                pinhole_projection(pose, &xs[i + 1], &pixels[i + 1], camera),
                &mut cost,
            ),
            false => (PinholeProjection::default(), 0.0),
        };
        // every point imaged (a missing second point of the last step counts as imaged)
        complete &= ma > 0.0 && (mb > 0.0 || i + 1 >= n);
        let f = _mm256_setr_pd(fx * ma, fy * ma, fx * mb, fy * mb);
        let nv = _mm256_setr_pd(a.nx, a.ny, b.nx, b.ny);
        let iz = _mm256_setr_pd(a.iz, a.iz, b.iz, b.iz);
        let swapped = _mm256_permute_pd::<0b0101>(nv); // (y, x) per point
        let xy = _mm256_mul_pd(nv, swapped); // x y in both lanes
        let one_plus = _mm256_add_pd(one, _mm256_mul_pd(nv, nv)); // (1 + x^2, 1 + y^2)
                                                                  // columns 1, 2, 3: (-x y, -(1 + y^2)), (1 + x^2, x y), (-y, x); q = f / z; column 6: -(f x, f y) / z
        let operands = [
            _mm256_mul_pd(
                f,
                _mm256_sub_pd(zero, _mm256_blend_pd::<0b1010>(xy, one_plus)),
            ),
            _mm256_mul_pd(f, _mm256_blend_pd::<0b1010>(one_plus, xy)),
            _mm256_mul_pd(f, _mm256_mul_pd(swapped, alternate)),
            _mm256_mul_pd(f, iz),
            _mm256_sub_pd(zero, _mm256_mul_pd(_mm256_mul_pd(f, nv), iz)),
            _mm256_setr_pd(a.e0 * ma, a.e1 * ma, b.e0 * mb, b.e1 * mb),
        ];
        add_pinhole_products(&mut acc, &operands, |a, b, s| _mm256_fmadd_pd(a, b, s));
    }
    (cost, folded(&acc), complete)
}

/// A point and its weight (1, or 0 with zeros for a point the camera cannot image), its cost (the penalty for
/// such a point) added to `cost`.
#[inline(always)]
fn weighted(p: Option<PinholeProjection>, cost: &mut f64) -> (PinholeProjection, f64) {
    match p {
        Some(p) => {
            *cost += 0.5 * (p.e0 * p.e0 + p.e1 * p.e1);
            (p, 1.0)
        }
        None => {
            *cost += BEHIND_CAMERA_PENALTY;
            (PinholeProjection::default(), 0.0)
        }
    }
}

/// The two points' halves added: the pairs of [`PinholeSums`].
#[target_feature(enable = "avx2,fma")]
fn folded(acc: &[__m256d; 20]) -> PinholeSums {
    let pair = |v: &__m256d| {
        let s = _mm_add_pd(_mm256_castpd256_pd128(*v), _mm256_extractf128_pd::<1>(*v));
        f64x2::new([_mm_cvtsd_f64(s), _mm_cvtsd_f64(_mm_unpackhi_pd(s, s))])
    };
    PinholeSums {
        sums: std::array::from_fn(|k| pair(&acc[k])),
    }
}
