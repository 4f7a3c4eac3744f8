//! The skew-free pinhole loops of the refinement on AVX-512: [`pinhole_sums`] is the loop of [`super::avx2`]
//! with four points a step in the eight lanes of 512-bit registers, `(u_a, v_a, u_b, v_b, u_c, v_c, u_d, v_d)`, so
//! that one fused multiply-add serves four points' products. The checks of [`super::pinhole_projection`] are lane
//! masks; the lanes are folded back into the pairs of [`super::PinholeSums`] at the end (the even lanes, the odd
//! lanes). [`pinhole_residual_norms`] takes eight points a step, one to a lane. Both read the points' coordinates
//! and pixels as flat values, whole registers at a time, and spread them into their lanes by permutations.

use super::{
    add_pinhole_products, flat, PinholeSums, BEHIND_CAMERA_PENALTY, BEHIND_CAMERA_RESIDUAL_PX,
};
use crate::camera::Pinhole;
use crate::pose::Pose;
use nalgebra::{Vector2, Vector3};
use std::arch::x86_64::{
    __m256d, __m512d, __m512i, __mmask8, _mm256_add_pd, _mm256_castpd256_pd128,
    _mm256_extractf128_pd, _mm512_add_pd, _mm512_castpd256_pd512, _mm512_castpd512_pd256,
    _mm512_cmp_pd_mask, _mm512_div_pd, _mm512_extractf64x4_pd, _mm512_fmadd_pd,
    _mm512_mask_blend_pd, _mm512_maskz_mov_pd, _mm512_mul_pd, _mm512_permute_pd,
    _mm512_permutex2var_pd, _mm512_reduce_add_pd, _mm512_set1_pd, _mm512_setr_epi64,
    _mm512_setr_pd, _mm512_setzero_pd, _mm512_sqrt_pd, _mm512_sub_pd, _mm_add_pd, _mm_cvtsd_f64,
    _mm_unpackhi_pd, _CMP_GT_OQ, _CMP_LT_OQ,
};
use wide::f64x2;

/// Four points projected, lane by lane: normalized image coordinates `n`, inverse depth `iz`, pixel residual `e`
/// (zeros in the lanes of a point not imaged), the squared residual norm `sq` in both lanes of a point, and the
/// mask of the lanes of points in front of the camera with a finite residual.
#[derive(Clone, Copy)]
struct Quad {
    n: __m512d,
    iz: __m512d,
    e: __m512d,
    sq: __m512d,
    imaged: __mmask8,
}

/// The pose's rows and the camera, laid out for [`project`] (see [`super::avx2`]).
struct Frame {
    rows: [__m512d; 4],
    depth: [__m512d; 4],
    focal: __m512d,
    centre: __m512d,
}

/// The lanes `(a, b)` repeated four times.
#[target_feature(enable = "avx512f,avx2,fma")]
fn pairs(a: f64, b: f64) -> __m512d {
    _mm512_setr_pd(a, b, a, b, a, b, a, b)
}

#[target_feature(enable = "avx512f,avx2,fma")]
fn frame(pose: &Pose, camera: &Pinhole) -> Frame {
    let (r, t) = (&pose.rotation, &pose.translation);
    Frame {
        rows: [
            pairs(r[(0, 0)], r[(1, 0)]),
            pairs(r[(0, 1)], r[(1, 1)]),
            pairs(r[(0, 2)], r[(1, 2)]),
            pairs(t.x, t.y),
        ],
        depth: [
            _mm512_set1_pd(r[(2, 0)]),
            _mm512_set1_pd(r[(2, 1)]),
            _mm512_set1_pd(r[(2, 2)]),
            _mm512_set1_pd(t.z),
        ],
        focal: pairs(camera.fx, camera.fy),
        centre: pairs(camera.cx, camera.cy),
    }
}

/// Four points' coordinates and pixels in the lanes of [`Quad`]: `(x_a, x_a, x_b, x_b, ..)` for each coordinate
/// and `(u_a, v_a, u_b, v_b, ..)`.
struct QuadInput {
    coordinates: [__m512d; 3],
    pixels: __m512d,
}

/// Eight consecutive values as one register (a plain load).
#[target_feature(enable = "avx512f,avx2,fma")]
fn load8(values: &[f64]) -> __m512d {
    let eight: [f64; 8] = values.try_into().expect("eight values");
    bytemuck::cast(eight)
}

/// The lanes `(a, b, c, d, ..)` of a register as an index vector of [`_mm512_permutex2var_pd`].
#[target_feature(enable = "avx512f,avx2,fma")]
fn indices(i: [i64; 8]) -> __m512i {
    _mm512_setr_epi64(i[0], i[1], i[2], i[3], i[4], i[5], i[6], i[7])
}

/// Points `i .. i + 4` of the flat coordinates (`x y z` per point) and pixels (`u v`), by two loads and three
/// lane permutations for the coordinates and one load for the pixels.
#[target_feature(enable = "avx512f,avx2,fma")]
#[inline]
fn four_points(xs: &[f64], pixels: &[f64], i: usize) -> QuadInput {
    let low = load8(&xs[3 * i..3 * i + 8]);
    let four: [f64; 4] = xs[3 * i + 8..3 * i + 12].try_into().expect("four values");
    let high = _mm512_castpd256_pd512(bytemuck::cast::<[f64; 4], __m256d>(four));
    // lanes 0-7 index `low` (values 0-7 of the 12), 8-11 index `high` (values 8-11)
    let coordinate = |k: i64| {
        let at = [k, k + 3, k + 6, k + 9];
        _mm512_permutex2var_pd(
            low,
            indices([at[0], at[0], at[1], at[1], at[2], at[2], at[3], at[3]]),
            high,
        )
    };
    QuadInput {
        coordinates: [coordinate(0), coordinate(1), coordinate(2)],
        pixels: load8(&pixels[2 * i..2 * i + 8]),
    }
}

/// The points from `i` to the end (fewer than four), the last one repeated in the lanes past the end.
#[target_feature(enable = "avx512f,avx2,fma")]
fn last_points(xs: &[Vector3<f64>], pixels: &[Vector2<f64>], i: usize) -> QuadInput {
    let at = |o: usize| (i + o).min(xs.len() - 1);
    let coordinate = |k: usize| {
        let [a, b, c, d] = [0, 1, 2, 3].map(|o| xs[at(o)][k]);
        _mm512_setr_pd(a, a, b, b, c, c, d, d)
    };
    let [a, b, c, d] = [0, 1, 2, 3].map(|o| &pixels[at(o)]);
    QuadInput {
        coordinates: [coordinate(0), coordinate(1), coordinate(2)],
        pixels: _mm512_setr_pd(a.x, a.y, b.x, b.y, c.x, c.y, d.x, d.y),
    }
}

/// Four points projected through `f`; `present` masks out the lanes of padding points.
#[target_feature(enable = "avx512f,avx2,fma")]
#[inline]
fn project(f: &Frame, input: &QuadInput, present: __mmask8) -> Quad {
    let [cx, cy, cz] = input.coordinates;
    let along = |m: &[__m512d; 4]| {
        _mm512_fmadd_pd(
            m[2],
            cz,
            _mm512_fmadd_pd(m[1], cy, _mm512_fmadd_pd(m[0], cx, m[3])),
        )
    };
    let (p, depth) = (along(&f.rows), along(&f.depth));
    let iz = _mm512_div_pd(_mm512_set1_pd(1.0), depth);
    let n = _mm512_mul_pd(p, iz);
    let e = _mm512_fmadd_pd(f.focal, n, _mm512_sub_pd(f.centre, input.pixels));
    let e2 = _mm512_mul_pd(e, e);
    let sq = _mm512_add_pd(e2, _mm512_permute_pd::<0b0101_0101>(e2));
    // in front and finite: depth > 0 and a squared residual below infinity (false for NaN)
    let imaged = present
        & _mm512_cmp_pd_mask::<_CMP_GT_OQ>(depth, _mm512_setzero_pd())
        & _mm512_cmp_pd_mask::<_CMP_LT_OQ>(sq, _mm512_set1_pd(f64::INFINITY));
    Quad {
        n: _mm512_maskz_mov_pd(imaged, n),
        iz: _mm512_maskz_mov_pd(imaged, iz),
        e: _mm512_maskz_mov_pd(imaged, e),
        sq,
        imaged,
    }
}

/// Steps of four points projected ahead of their products.
const BLOCK_QUADS: usize = 8;

/// The cost, the sums of [`PinholeSums`] and the completeness over the points of `xs`, as the SSE2 loop gives them.
#[target_feature(enable = "avx512f,avx2,fma")]
pub(super) fn pinhole_sums(
    pose: &Pose,
    xs: &[Vector3<f64>],
    pixels: &[Vector2<f64>],
    camera: &Pinhole,
) -> (f64, PinholeSums, bool) {
    let f = frame(pose, camera);
    let zero = _mm512_setzero_pd();
    let one = _mm512_set1_pd(1.0);
    let alternate = pairs(-1.0, 1.0);
    // per lane: a quarter of the squared norm (each point's two lanes make half of it), half the penalty
    let quarter = _mm512_set1_pd(0.25);
    let half_penalty = _mm512_set1_pd(0.5 * BEHIND_CAMERA_PENALTY);
    let mut acc = [zero; 20];
    let (mut cost, mut missed) = (zero, 0u8);
    let n = xs.len().min(pixels.len());
    let empty = Quad {
        n: zero,
        iz: zero,
        e: zero,
        sq: zero,
        imaged: 0,
    };
    let mut block = [empty; BLOCK_QUADS];
    let (xs, pixels) = (&xs[..n], &pixels[..n]);
    let (flat_xs, flat_pixels) = flat(xs, pixels);
    for start in (0..n).step_by(4 * BLOCK_QUADS) {
        let quads = (n - start).div_ceil(4).min(BLOCK_QUADS);
        for (k, slot) in block[..quads].iter_mut().enumerate() {
            let i = start + 4 * k;
            // a short last step repeats its last point in lanes that `present` leaves out
            let (input, present) = match n - i {
                4.. => (four_points(flat_xs, flat_pixels, i), 0xff),
                left => (last_points(xs, pixels, i), ((1u32 << (2 * left)) - 1) as u8),
            };
            *slot = project(&f, &input, present);
            let lane_cost =
                _mm512_mask_blend_pd(slot.imaged, half_penalty, _mm512_mul_pd(quarter, slot.sq));
            cost = _mm512_add_pd(cost, _mm512_maskz_mov_pd(present, lane_cost));
            missed |= present & !slot.imaged;
        }
        for q in &block[..quads] {
            let fm = _mm512_maskz_mov_pd(q.imaged, f.focal);
            // (y, x) per point, x y in both lanes, and (1 + x^2, 1 + y^2)
            let swapped = _mm512_permute_pd::<0b0101_0101>(q.n);
            let xy = _mm512_mul_pd(q.n, swapped);
            let one_plus = _mm512_add_pd(one, _mm512_mul_pd(q.n, q.n));
            // columns 1, 2, 3: (-x y, -(1 + y^2)), (1 + x^2, x y), (-y, x); q = f / z; column 6: -(f x, f y) / z
            let odd: __mmask8 = 0b1010_1010;
            let operands = [
                _mm512_mul_pd(
                    fm,
                    _mm512_sub_pd(zero, _mm512_mask_blend_pd(odd, xy, one_plus)),
                ),
                _mm512_mul_pd(fm, _mm512_mask_blend_pd(odd, one_plus, xy)),
                _mm512_mul_pd(fm, _mm512_mul_pd(swapped, alternate)),
                _mm512_mul_pd(fm, q.iz),
                _mm512_sub_pd(zero, _mm512_mul_pd(_mm512_mul_pd(fm, q.n), q.iz)),
                q.e,
            ];
            add_pinhole_products(&mut acc, &operands, |a, b, s| _mm512_fmadd_pd(a, b, s));
        }
    }
    (
        _mm512_reduce_add_pd(cost),
        PinholeSums {
            sums: std::array::from_fn(|k| folded(&acc[k])),
        },
        missed == 0,
    )
}

/// The four points' parts of one sum added: a pair of [`PinholeSums`].
#[target_feature(enable = "avx512f,avx2,fma")]
fn folded(v: &__m512d) -> f64x2 {
    let half = _mm256_add_pd(_mm512_castpd512_pd256(*v), _mm512_extractf64x4_pd::<1>(*v));
    let s = _mm_add_pd(
        _mm256_castpd256_pd128(half),
        _mm256_extractf128_pd::<1>(half),
    );
    f64x2::new([_mm_cvtsd_f64(s), _mm_cvtsd_f64(_mm_unpackhi_pd(s, s))])
}

/// The norm of every point's residual, [`BEHIND_CAMERA_RESIDUAL_PX`] for a point the camera cannot image (what
/// `pinhole_error` gives, up to rounding): eight points a step, one to a lane.
#[target_feature(enable = "avx512f,avx2,fma")]
pub(super) fn pinhole_residual_norms(
    pose: &Pose,
    xs: &[Vector3<f64>],
    pixels: &[Vector2<f64>],
    camera: &Pinhole,
) -> Vec<f64> {
    let (r, t) = (&pose.rotation, &pose.translation);
    let splat = _mm512_set1_pd;
    let behind = splat(BEHIND_CAMERA_RESIDUAL_PX);
    let n = xs.len().min(pixels.len());
    let mut norms = Vec::with_capacity(n);
    let (xs, pixels) = (&xs[..n], &pixels[..n]);
    let (flat_xs, flat_pixels) = flat(xs, pixels);
    for start in (0..n).step_by(8) {
        let [x, y, z, u, v] = match n - start {
            8.. => eight_points(
                &flat_xs[3 * start..3 * start + 24],
                &flat_pixels[2 * start..2 * start + 16],
            ),
            _ => {
                // a short last step repeats its last point; the extra lanes are not kept
                let at = |k: usize| (start + k).min(n - 1);
                let gather = |v: &dyn Fn(usize) -> f64| {
                    let l: [f64; 8] = std::array::from_fn(|k| v(at(k)));
                    bytemuck::cast::<[f64; 8], __m512d>(l)
                };
                [
                    gather(&|k| xs[k].x),
                    gather(&|k| xs[k].y),
                    gather(&|k| xs[k].z),
                    gather(&|k| pixels[k].x),
                    gather(&|k| pixels[k].y),
                ]
            }
        };
        let row = |i: usize, ti: f64| {
            _mm512_fmadd_pd(
                splat(r[(i, 2)]),
                z,
                _mm512_fmadd_pd(
                    splat(r[(i, 1)]),
                    y,
                    _mm512_fmadd_pd(splat(r[(i, 0)]), x, splat(ti)),
                ),
            )
        };
        let (p0, p1, depth) = (row(0, t.x), row(1, t.y), row(2, t.z));
        let iz = _mm512_div_pd(splat(1.0), depth);
        let e0 = _mm512_fmadd_pd(
            splat(camera.fx),
            _mm512_mul_pd(p0, iz),
            _mm512_sub_pd(splat(camera.cx), u),
        );
        let e1 = _mm512_fmadd_pd(
            splat(camera.fy),
            _mm512_mul_pd(p1, iz),
            _mm512_sub_pd(splat(camera.cy), v),
        );
        let sq = _mm512_fmadd_pd(e0, e0, _mm512_mul_pd(e1, e1));
        let imaged = _mm512_cmp_pd_mask::<_CMP_GT_OQ>(depth, _mm512_setzero_pd())
            & _mm512_cmp_pd_mask::<_CMP_LT_OQ>(sq, splat(f64::INFINITY));
        let norm = _mm512_mask_blend_pd(imaged, behind, _mm512_sqrt_pd(sq));
        let lanes: [f64; 8] = bytemuck::cast(norm);
        norms.extend_from_slice(&lanes[..(n - start).min(8)]);
    }
    norms
}

/// Eight points' coordinates and pixels one to a lane, `[x, y, z, u, v]`, from their 24 flat coordinates and 16
/// flat pixel values: three loads and two permutations for each coordinate, two loads and one permutation for each
/// pixel value.
#[target_feature(enable = "avx512f,avx2,fma")]
fn eight_points(xs: &[f64], pixels: &[f64]) -> [__m512d; 5] {
    let [a, b, c] = [0, 8, 16].map(|o| load8(&xs[o..o + 8]));
    // coordinate k of point j is value 3 j + k: points 0-4 (and 5 for k < 2) in a b, the rest in c
    let coordinate = |k: i64| {
        let from_ab = |j: i64| if 3 * j + k < 16 { 3 * j + k } else { 0 };
        let ab = _mm512_permutex2var_pd(a, indices(std::array::from_fn(|j| from_ab(j as i64))), b);
        let pick = |j: i64| {
            if 3 * j + k < 16 {
                j
            } else {
                3 * j + k - 16 + 8
            }
        };
        _mm512_permutex2var_pd(ab, indices(std::array::from_fn(|j| pick(j as i64))), c)
    };
    let [p, q] = [0, 8].map(|o| load8(&pixels[o..o + 8]));
    let pixel =
        |k: i64| _mm512_permutex2var_pd(p, indices(std::array::from_fn(|j| 2 * j as i64 + k)), q);
    [
        coordinate(0),
        coordinate(1),
        coordinate(2),
        pixel(0),
        pixel(1),
    ]
}
