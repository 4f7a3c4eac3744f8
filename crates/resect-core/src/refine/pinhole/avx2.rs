//! The skew-free pinhole loops of the refinement on AVX2 with FMA. [`pinhole_sums`] takes two points a step in the
//! four lanes of 256-bit registers, `(u_a, v_a, u_b, v_b)`: the projection (one division for both points, the checks
//! of [`super::pinhole_projection`] as lane masks instead of branches) of a block of pairs first, then their
//! Jacobian columns by the formulas of the SSE2 loop with every sum of [`super::add_pinhole_products`] a fused
//! multiply-add. The lanes are folded back into the pairs of [`super::PinholeSums`] at the end (lanes 0 + 2 and
//! 1 + 3), so both paths give the same sums up to rounding. [`pinhole_residual_norms`] takes four points a step, one
//! to a lane. Both read the points' coordinates and pixels as flat values, whole registers at a time, and spread
//! them into their lanes by permutations.

use super::{
    add_pinhole_products, flat, PinholeSums, BEHIND_CAMERA_PENALTY, BEHIND_CAMERA_RESIDUAL_PX,
};
use crate::camera::Pinhole;
use crate::pose::Pose;
use nalgebra::{Vector2, Vector3};
use std::arch::x86_64::{
    __m256d, _mm256_add_pd, _mm256_and_pd, _mm256_andnot_pd, _mm256_blend_pd, _mm256_blendv_pd,
    _mm256_castpd256_pd128, _mm256_cmp_pd, _mm256_div_pd, _mm256_extractf128_pd, _mm256_fmadd_pd,
    _mm256_movemask_pd, _mm256_mul_pd, _mm256_or_pd, _mm256_permute4x64_pd, _mm256_permute_pd,
    _mm256_set1_pd, _mm256_setr_pd, _mm256_setzero_pd, _mm256_sqrt_pd, _mm256_sub_pd,
    _mm256_unpackhi_pd, _mm256_unpacklo_pd, _mm_add_pd, _mm_cvtsd_f64, _mm_unpackhi_pd, _CMP_GT_OQ,
    _CMP_LT_OQ,
};
use wide::f64x2;

/// Two points projected, lane by lane `(u_a, v_a, u_b, v_b)`: normalized image coordinates `n`, inverse depth `iz`
/// (the same in both lanes of a point), pixel residual `e`, and `imaged`, all ones in the lanes of a point in
/// front of the camera with a finite residual (the other lanes of `n`, `iz` and `e` are zeros), with `sq` its
/// squared residual norm in both lanes.
struct Pair {
    n: __m256d,
    iz: __m256d,
    e: __m256d,
    sq: __m256d,
    imaged: __m256d,
}

impl Pair {
    #[target_feature(enable = "avx2,fma")]
    fn zero() -> Self {
        let z = _mm256_setzero_pd();
        Pair {
            n: z,
            iz: z,
            e: z,
            sq: z,
            imaged: z,
        }
    }
}

/// Pairs of points projected ahead of their products in [`pinhole_sums`].
const BLOCK_PAIRS: usize = 8;

/// The pose's rows and the camera, laid out for [`project`].
struct Frame {
    /// `(R_0k, R_1k, R_0k, R_1k)` for k = 0, 1, 2, then `(t_0, t_1, t_0, t_1)`.
    rows: [__m256d; 4],
    /// `R_2k` in every lane for k = 0, 1, 2, then `t_2`.
    depth: [__m256d; 4],
    focal: __m256d,
    centre: __m256d,
}

#[target_feature(enable = "avx2,fma")]
fn frame(pose: &Pose, camera: &Pinhole) -> Frame {
    let (r, t) = (&pose.rotation, &pose.translation);
    let row = |k: usize| _mm256_setr_pd(r[(0, k)], r[(1, k)], r[(0, k)], r[(1, k)]);
    Frame {
        rows: [row(0), row(1), row(2), _mm256_setr_pd(t.x, t.y, t.x, t.y)],
        depth: [
            _mm256_set1_pd(r[(2, 0)]),
            _mm256_set1_pd(r[(2, 1)]),
            _mm256_set1_pd(r[(2, 2)]),
            _mm256_set1_pd(t.z),
        ],
        focal: _mm256_setr_pd(camera.fx, camera.fy, camera.fx, camera.fy),
        centre: _mm256_setr_pd(camera.cx, camera.cy, camera.cx, camera.cy),
    }
}

/// Two points' coordinates and pixels in the lanes of [`Pair`]: `(x_a, x_a, x_b, x_b)` for each coordinate and
/// `(u_a, v_a, u_b, v_b)`.
struct PairInput {
    coordinates: [__m256d; 3],
    pixels: __m256d,
}

/// Four consecutive values as one register (a plain load).
#[target_feature(enable = "avx2,fma")]
fn load4(values: &[f64]) -> __m256d {
    let four: [f64; 4] = values.try_into().expect("four values");
    bytemuck::cast(four)
}

/// Points `i` and `i + 1` of the flat coordinates (`x y z` per point) and pixels (`u v`): coordinate `k` of both
/// is lanes 0 and 3 of the four values from `3 i + k`, spread by one permutation; the pixels are one load.
#[target_feature(enable = "avx2,fma")]
#[inline]
fn two_points(xs: &[f64], pixels: &[f64], i: usize) -> PairInput {
    let coordinate =
        |k: usize| _mm256_permute4x64_pd::<0b11_11_00_00>(load4(&xs[3 * i + k..3 * i + k + 4]));
    PairInput {
        coordinates: [coordinate(0), coordinate(1), coordinate(2)],
        pixels: load4(&pixels[2 * i..2 * i + 4]),
    }
}

/// The last point alone, repeated in the lanes of the second.
#[target_feature(enable = "avx2,fma")]
fn last_point(a: &Vector3<f64>, pa: &Vector2<f64>) -> PairInput {
    PairInput {
        coordinates: [a.x, a.y, a.z].map(|c| _mm256_set1_pd(c)),
        pixels: _mm256_setr_pd(pa.x, pa.y, pa.x, pa.y),
    }
}

/// Two points projected through `f`; `present` masks out the second (zero lanes 2, 3) when there is none.
#[target_feature(enable = "avx2,fma")]
#[inline]
fn project(f: &Frame, input: &PairInput, present: __m256d) -> Pair {
    let [x, y, z] = input.coordinates;
    let along = |m: &[__m256d; 4]| {
        _mm256_fmadd_pd(
            m[2],
            z,
            _mm256_fmadd_pd(m[1], y, _mm256_fmadd_pd(m[0], x, m[3])),
        )
    };
    let (p, depth) = (along(&f.rows), along(&f.depth));
    let iz = _mm256_div_pd(_mm256_set1_pd(1.0), depth);
    let n = _mm256_mul_pd(p, iz);
    let e = _mm256_fmadd_pd(f.focal, n, _mm256_sub_pd(f.centre, input.pixels));
    let e2 = _mm256_mul_pd(e, e);
    let sq = _mm256_add_pd(e2, _mm256_permute_pd::<0b0101>(e2));
    // in front and finite: depth > 0 and a squared residual below infinity (false for NaN)
    let imaged = _mm256_and_pd(
        present,
        _mm256_and_pd(
            _mm256_cmp_pd::<_CMP_GT_OQ>(depth, _mm256_setzero_pd()),
            _mm256_cmp_pd::<_CMP_LT_OQ>(sq, _mm256_set1_pd(f64::INFINITY)),
        ),
    );
    Pair {
        n: _mm256_and_pd(n, imaged),
        iz: _mm256_and_pd(iz, imaged),
        e: _mm256_and_pd(e, imaged),
        sq,
        imaged,
    }
}

/// All ones in every lane, and in lanes 0, 1 only (a step without its second point).
#[target_feature(enable = "avx2,fma")]
fn presence() -> (__m256d, __m256d) {
    let all = f64::from_bits(u64::MAX);
    (_mm256_set1_pd(all), _mm256_setr_pd(all, all, 0.0, 0.0))
}

/// The cost, the sums of [`PinholeSums`] and the completeness over the points of `xs`, as the SSE2 loop gives them.
#[target_feature(enable = "avx2,fma")]
pub(super) fn pinhole_sums(
    pose: &Pose,
    xs: &[Vector3<f64>],
    pixels: &[Vector2<f64>],
    camera: &Pinhole,
) -> (f64, PinholeSums, bool) {
    let f = frame(pose, camera);
    let (both, first) = presence();
    let zero = _mm256_setzero_pd();
    let one = _mm256_set1_pd(1.0);
    let alternate = _mm256_setr_pd(-1.0, 1.0, -1.0, 1.0);
    // per lane: a quarter of the squared norm (each point's two lanes make half of it), half the penalty
    let quarter = _mm256_set1_pd(0.25);
    let half_penalty = _mm256_set1_pd(0.5 * BEHIND_CAMERA_PENALTY);
    let mut acc = [zero; 20];
    let (mut cost, mut missed) = (zero, zero);
    let n = xs.len().min(pixels.len());
    // the points of a block are projected first and their products added after, so that the divisions of a
    // block overlap instead of each holding up the products of its pair
    let mut block: [Pair; BLOCK_PAIRS] = std::array::from_fn(|_| Pair::zero());
    let (xs, pixels) = (&xs[..n], &pixels[..n]);
    let (flat_xs, flat_pixels) = flat(xs, pixels);
    for start in (0..n).step_by(2 * BLOCK_PAIRS) {
        let pairs = (n - start).div_ceil(2).min(BLOCK_PAIRS);
        for (k, slot) in block[..pairs].iter_mut().enumerate() {
            let i = start + 2 * k;
            let (input, present) = match i + 1 < n {
                true => (two_points(flat_xs, flat_pixels, i), both),
                false => (last_point(&xs[i], &pixels[i]), first),
            };
            *slot = project(&f, &input, present);
            let lane_cost =
                _mm256_blendv_pd(half_penalty, _mm256_mul_pd(quarter, slot.sq), slot.imaged);
            cost = _mm256_add_pd(cost, _mm256_and_pd(lane_cost, present));
            missed = _mm256_or_pd(missed, _mm256_andnot_pd(slot.imaged, present));
        }
        for p in &block[..pairs] {
            let fm = _mm256_and_pd(f.focal, p.imaged);
            // (y, x) per point, x y in both lanes, and (1 + x^2, 1 + y^2)
            let swapped = _mm256_permute_pd::<0b0101>(p.n);
            let xy = _mm256_mul_pd(p.n, swapped);
            let one_plus = _mm256_add_pd(one, _mm256_mul_pd(p.n, p.n));
            // columns 1, 2, 3: (-x y, -(1 + y^2)), (1 + x^2, x y), (-y, x); q = f / z; column 6: -(f x, f y) / z
            let operands = [
                _mm256_mul_pd(
                    fm,
                    _mm256_sub_pd(zero, _mm256_blend_pd::<0b1010>(xy, one_plus)),
                ),
                _mm256_mul_pd(fm, _mm256_blend_pd::<0b1010>(one_plus, xy)),
                _mm256_mul_pd(fm, _mm256_mul_pd(swapped, alternate)),
                _mm256_mul_pd(fm, p.iz),
                _mm256_sub_pd(zero, _mm256_mul_pd(_mm256_mul_pd(fm, p.n), p.iz)),
                p.e,
            ];
            add_pinhole_products(&mut acc, &operands, |a, b, s| _mm256_fmadd_pd(a, b, s));
        }
    }
    let total = folded(&cost);
    let complete = _mm256_movemask_pd(missed) == 0;
    (
        total.as_array()[0] + total.as_array()[1],
        PinholeSums {
            sums: std::array::from_fn(|k| folded(&acc[k])),
        },
        complete,
    )
}

/// The norm of every point's residual, [`BEHIND_CAMERA_RESIDUAL_PX`] for a point the camera cannot image (what
/// `pinhole_error` gives, up to rounding): four points a step, one to a lane, so that a division and a square root
/// serve four points.
#[target_feature(enable = "avx2,fma")]
pub(super) fn pinhole_residual_norms(
    pose: &Pose,
    xs: &[Vector3<f64>],
    pixels: &[Vector2<f64>],
    camera: &Pinhole,
) -> Vec<f64> {
    let (r, t) = (&pose.rotation, &pose.translation);
    let splat = _mm256_set1_pd;
    let behind = splat(BEHIND_CAMERA_RESIDUAL_PX);
    let n = xs.len().min(pixels.len());
    let mut norms = Vec::with_capacity(n);
    let (xs, pixels) = (&xs[..n], &pixels[..n]);
    let (flat_xs, flat_pixels) = flat(xs, pixels);
    for start in (0..n).step_by(4) {
        let [x, y, z, u, v] = match n - start {
            4.. => four_points(
                &flat_xs[3 * start..3 * start + 12],
                &flat_pixels[2 * start..2 * start + 8],
            ),
            _ => {
                // a short last step repeats its last point; the extra lanes are not kept
                let at = |k: usize| (start + k).min(n - 1);
                let lanes = |v: &dyn Fn(usize) -> f64| {
                    _mm256_setr_pd(v(at(0)), v(at(1)), v(at(2)), v(at(3)))
                };
                [
                    lanes(&|k| xs[k].x),
                    lanes(&|k| xs[k].y),
                    lanes(&|k| xs[k].z),
                    lanes(&|k| pixels[k].x),
                    lanes(&|k| pixels[k].y),
                ]
            }
        };
        let row = |i: usize, ti: f64| {
            _mm256_fmadd_pd(
                splat(r[(i, 2)]),
                z,
                _mm256_fmadd_pd(
                    splat(r[(i, 1)]),
                    y,
                    _mm256_fmadd_pd(splat(r[(i, 0)]), x, splat(ti)),
                ),
            )
        };
        let (p0, p1, depth) = (row(0, t.x), row(1, t.y), row(2, t.z));
        let iz = _mm256_div_pd(splat(1.0), depth);
        let e0 = _mm256_fmadd_pd(
            splat(camera.fx),
            _mm256_mul_pd(p0, iz),
            _mm256_sub_pd(splat(camera.cx), u),
        );
        let e1 = _mm256_fmadd_pd(
            splat(camera.fy),
            _mm256_mul_pd(p1, iz),
            _mm256_sub_pd(splat(camera.cy), v),
        );
        let sq = _mm256_fmadd_pd(e0, e0, _mm256_mul_pd(e1, e1));
        let imaged = _mm256_and_pd(
            _mm256_cmp_pd::<_CMP_GT_OQ>(depth, _mm256_setzero_pd()),
            _mm256_cmp_pd::<_CMP_LT_OQ>(sq, splat(f64::INFINITY)),
        );
        let norm = _mm256_blendv_pd(behind, _mm256_sqrt_pd(sq), imaged);
        let four: [f64; 4] = bytemuck::cast(norm);
        norms.extend_from_slice(&four[..(n - start).min(4)]);
    }
    norms
}

/// Four points' coordinates and pixels one to a lane, `[x, y, z, u, v]`, from their 12 flat coordinates and 8 flat
/// pixel values: coordinate `k` is lanes 0 and 3 of the values from `k` and from `6 + k`, the pixel values the even
/// and the odd lanes of two loads.
#[target_feature(enable = "avx2,fma")]
fn four_points(xs: &[f64], pixels: &[f64]) -> [__m256d; 5] {
    let coordinate = |k: usize| {
        let first = _mm256_permute4x64_pd::<0b11_00_11_00>(load4(&xs[k..k + 4]));
        let second = _mm256_permute4x64_pd::<0b11_00_11_00>(load4(&xs[6 + k..10 + k]));
        _mm256_blend_pd::<0b1100>(first, second)
    };
    let (a, b) = (load4(&pixels[..4]), load4(&pixels[4..8]));
    // unpacking gives (u_0, u_2, u_1, u_3): lanes 1 and 2 swapped back
    let ordered = |v: __m256d| _mm256_permute4x64_pd::<0b11_01_10_00>(v);
    [
        coordinate(0),
        coordinate(1),
        coordinate(2),
        ordered(_mm256_unpacklo_pd(a, b)),
        ordered(_mm256_unpackhi_pd(a, b)),
    ]
}

/// The two points' halves of one sum added: a pair of [`PinholeSums`].
#[target_feature(enable = "avx2,fma")]
fn folded(v: &__m256d) -> f64x2 {
    let s = _mm_add_pd(_mm256_castpd256_pd128(*v), _mm256_extractf128_pd::<1>(*v));
    f64x2::new([_mm_cvtsd_f64(s), _mm_cvtsd_f64(_mm_unpackhi_pd(s, s))])
}
