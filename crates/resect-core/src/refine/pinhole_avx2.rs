//! The pinhole sums of [`super::linearize_pinhole`] on AVX2 with FMA: two points a step. Each point's
//! projection and residual are computed in scalar; the Jacobian columns of both points are then built in the four
//! lanes of 256-bit registers, `(u_a, v_a, u_b, v_b)`, from the same formulas as [`super::pinhole_point`], and every
//! sum is a fused multiply-add. The lanes are folded back into the pairs of [`super::PinholeSums`] at the end
//! (lanes 0 + 2 and 1 + 3), so both paths give the same sums up to rounding.

use super::{PinholeSums, BEHIND_CAMERA_PENALTY};
use crate::camera::Pinhole;
use crate::pose::Pose;
use nalgebra::{Vector2, Vector3};
use std::arch::x86_64::{
    __m256d, _mm256_add_pd, _mm256_blend_pd, _mm256_castpd256_pd128, _mm256_extractf128_pd,
    _mm256_fmadd_pd, _mm256_mul_pd, _mm256_permute_pd, _mm256_set1_pd, _mm256_setr_pd,
    _mm256_setzero_pd, _mm256_sub_pd, _mm_add_pd, _mm_cvtsd_f64, _mm_unpackhi_pd,
};
use wide::f64x2;

/// One point in scalar: normalized coordinates, inverse depth and residual, all zero (with `valid` false) for a
/// point behind the camera or with a residual that is not finite.
#[derive(Clone, Copy, Default)]
struct Projected {
    nx: f64,
    ny: f64,
    iz: f64,
    e0: f64,
    e1: f64,
    valid: bool,
}

#[inline(always)]
fn project(pose: &Pose, x: &Vector3<f64>, px: &Vector2<f64>, camera: &Pinhole) -> Projected {
    let (r, t) = (&pose.rotation, &pose.translation);
    let p0 = r[(0, 0)] * x.x + r[(0, 1)] * x.y + r[(0, 2)] * x.z + t.x;
    let p1 = r[(1, 0)] * x.x + r[(1, 1)] * x.y + r[(1, 2)] * x.z + t.y;
    let p2 = r[(2, 0)] * x.x + r[(2, 1)] * x.y + r[(2, 2)] * x.z + t.z;
    let iz = 1.0 / p2;
    let (nx, ny) = (p0 * iz, p1 * iz);
    let e0 = camera.fx * nx + camera.cx - px.x;
    let e1 = camera.fy * ny + camera.cy - px.y;
    if p2 > 0.0 && iz.is_finite() && (e0 * e0 + e1 * e1).is_finite() {
        Projected {
            nx,
            ny,
            iz,
            e0,
            e1,
            valid: true,
        }
    } else {
        Projected::default()
    }
}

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
    let mut add_cost = |p: &Projected| {
        if p.valid {
            cost += 0.5 * (p.e0 * p.e0 + p.e1 * p.e1);
        } else {
            cost += BEHIND_CAMERA_PENALTY;
            complete = false;
        }
    };
    let mut i = 0;
    while i < n {
        let a = project(pose, &xs[i], &pixels[i], camera);
        add_cost(&a);
        let b = if i + 1 < n {
            let b = project(pose, &xs[i + 1], &pixels[i + 1], camera);
            add_cost(&b);
            b
        } else {
            Projected::default()
        };
        i += 2;
        // the focal lengths, zero in the lanes of a point left out (whose values are all zero, so finite)
        let (ma, mb) = (f64::from(u8::from(a.valid)), f64::from(u8::from(b.valid)));
        let f = _mm256_setr_pd(fx * ma, fy * ma, fx * mb, fy * mb);
        let nv = _mm256_setr_pd(a.nx, a.ny, b.nx, b.ny);
        let iz = _mm256_setr_pd(a.iz, a.iz, b.iz, b.iz);
        let e = _mm256_setr_pd(a.e0, a.e1, b.e0, b.e1);
        let swapped = _mm256_permute_pd::<0b0101>(nv); // (y, x) per point
        let xy = _mm256_mul_pd(nv, swapped); // x y in both lanes
        let squares = _mm256_mul_pd(nv, nv); // (x^2, y^2)
        let one_plus = _mm256_add_pd(one, squares); // (1 + x^2, 1 + y^2)
                                                    // columns 1, 2, 3: (-x y, -(1 + y^2)), (1 + x^2, x y), (-y, x); q = f / z; column 6: -(f x, f y) / z
        let c0 = _mm256_mul_pd(
            f,
            _mm256_sub_pd(zero, _mm256_blend_pd::<0b1010>(xy, one_plus)),
        );
        let c1 = _mm256_mul_pd(f, _mm256_blend_pd::<0b1010>(one_plus, xy));
        let c2 = _mm256_mul_pd(f, _mm256_mul_pd(swapped, alternate));
        let q = _mm256_mul_pd(f, iz);
        let c5 = _mm256_sub_pd(zero, _mm256_mul_pd(_mm256_mul_pd(f, nv), iz));
        // the residual pairs with the rows through the same focal lengths: zero for a point left out
        let e = _mm256_mul_pd(e, _mm256_setr_pd(ma, ma, mb, mb));
        let products: [(__m256d, __m256d); 20] = [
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
            (c0, q),
            (c1, q),
            (c2, q),
            (q, q),
            (c5, q),
            (c0, e),
            (c1, e),
            (c2, e),
            (q, e),
            (c5, e),
        ];
        for (sum, (u, v)) in acc.iter_mut().zip(products) {
            *sum = _mm256_fmadd_pd(u, v, *sum);
        }
    }
    (cost, folded(&acc), complete)
}

/// The two points' halves added: the pairs of [`PinholeSums`], in its field order.
#[target_feature(enable = "avx2,fma")]
fn folded(acc: &[__m256d; 20]) -> PinholeSums {
    let pair = |v: &__m256d| {
        let s = _mm_add_pd(_mm256_castpd256_pd128(*v), _mm256_extractf128_pd::<1>(*v));
        f64x2::new([_mm_cvtsd_f64(s), _mm_cvtsd_f64(_mm_unpackhi_pd(s, s))])
    };
    let a: [f64x2; 20] = std::array::from_fn(|k| pair(&acc[k]));
    PinholeSums {
        rotation: [a[0], a[1], a[2], a[3], a[4], a[5]],
        with_last: [a[6], a[7], a[8]],
        last: a[9],
        with_q: [a[10], a[11], a[12], a[13], a[14]],
        gradient: [a[15], a[16], a[17], a[18], a[19]],
    }
}
