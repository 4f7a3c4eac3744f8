//! The MSAC score of a pose over the matches of a [`Pinhole`] camera, four matches a step.
//!
//! The RANSAC loop scores every hypothesis on every match, so the reprojection is written out here instead of
//! going through [`crate::camera::CameraModel::project`]: the world points and pixels are held four matches to a
//! step, one coordinate per lane ([`PinholeMatches`]), and the formula of [`lane_residual`] is evaluated on a step at
//! a time, on AVX2
//! registers where the processor has them ([`Kernel::active`]) and on portable lanes (SSE2 pairs) otherwise. Both
//! loops evaluate the operations of the scalar residual in its order (no fused multiply-adds), so their residuals
//! are those of [`PinholeMatches::residual`] bit for bit, and both sum them in the same order.
//!
//! The residual is `|K (p / p_z) - u|^2` with `p = R X + t`, `INFINITY` where `p_z <= 0` (the camera cannot image
//! the point), as in [`Pinhole::project`]; the score is `sum_i min(e_i^2, T^2)` (P. H. S. Torr, A. Zisserman,
//! "MLESAC", CVIU 78(1), 2000), abandoned as `INFINITY` once a partial sum exceeds the bound.

use crate::camera::Pinhole;
use crate::pose::Pose;
use crate::refine::pinhole::Kernel;
use nalgebra::{Vector2, Vector3};
use wide::f64x4;

/// Matches a step of the vector loop.
const LANES: usize = 4;
/// Steps between two comparisons of the partial score with the bound.
const STEPS_PER_CHECK: usize = 8;

/// Four matches of a step: `x`, `y`, `z` of the points and `u`, `v` of the pixels, one match to a lane.
type Step = [[f64; LANES]; 5];

/// World points and their pixels, four matches to a [`Step`] (the last one padded with zeros).
#[derive(Debug, Clone)]
pub struct PinholeMatches {
    camera: Pinhole,
    len: usize,
    steps: Vec<Step>,
}

/// The pose and camera as the constants of [`lane_residual`].
#[derive(Clone, Copy)]
struct Projection {
    r: [[f64; 3]; 3],
    t: [f64; 3],
    camera: Pinhole,
}

impl Projection {
    fn new(pose: &Pose, camera: &Pinhole) -> Self {
        let (r, t) = (&pose.rotation, &pose.translation);
        Self {
            r: std::array::from_fn(|i| std::array::from_fn(|j| r[(i, j)])),
            t: [t.x, t.y, t.z],
            camera: *camera,
        }
    }
}

/// The squared reprojection error of the point `(x, y, z)` observed at `(u, v)`; `INFINITY` behind the camera.
#[inline(always)]
fn lane_residual(p: &Projection, x: f64, y: f64, z: f64, u: f64, v: f64) -> f64 {
    let (r, t, k) = (&p.r, &p.t, &p.camera);
    let p0 = r[0][0] * x + r[0][1] * y + r[0][2] * z + t[0];
    let p1 = r[1][0] * x + r[1][1] * y + r[1][2] * z + t[1];
    let p2 = r[2][0] * x + r[2][1] * y + r[2][2] * z + t[2];
    let iz = 1.0 / p2;
    let (nx, ny) = (p0 * iz, p1 * iz);
    let e0 = k.fx * nx + k.skew * ny + k.cx - u;
    let e1 = k.fy * ny + k.cy - v;
    let sq = e0 * e0 + e1 * e1;
    if p2 > 0.0 {
        sq
    } else {
        f64::INFINITY
    }
}

impl PinholeMatches {
    /// The matches of `points[i]` imaged at `pixels[i]` through `camera` (the shorter length of the two).
    pub fn new(camera: &Pinhole, points: &[Vector3<f64>], pixels: &[Vector2<f64>]) -> Self {
        let len = points.len().min(pixels.len());
        let mut steps = vec![[[0.0; LANES]; 5]; len.div_ceil(LANES)];
        for (i, (x, u)) in points.iter().zip(pixels).enumerate() {
            let (step, lane) = (&mut steps[i / LANES], i % LANES);
            for (c, value) in [x.x, x.y, x.z, u.x, u.y].into_iter().enumerate() {
                step[c][lane] = value;
            }
        }
        Self {
            camera: *camera,
            len,
            steps,
        }
    }

    /// The number of matches.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether there are no matches.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The squared reprojection error of match `i` under `pose` (`INFINITY` behind the camera).
    pub fn residual(&self, pose: &Pose, i: usize) -> f64 {
        let (c, k) = (&self.steps[i / LANES], i % LANES);
        lane_residual(
            &Projection::new(pose, &self.camera),
            c[0][k],
            c[1][k],
            c[2][k],
            c[3][k],
            c[4][k],
        )
    }

    /// The MSAC score `sum_i min(e_i^2, t2)` of `pose`, or `INFINITY` once a partial sum exceeds `bound`.
    #[allow(unsafe_code)]
    pub fn msac_score(&self, pose: &Pose, t2: f64, bound: f64) -> f64 {
        let p = Projection::new(pose, &self.camera);
        match Kernel::active() {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: the only requirement is a processor with AVX2 and FMA, which `Kernel::active` checked.
            Kernel::Avx2 => unsafe { score_avx2(&p, self, t2, bound) },
            _ => score_lanes(&p, self, t2, bound),
        }
    }
}

/// The steps of `m` whose four lanes all hold matches, then the short last one with its number of matches.
fn split_steps(m: &PinholeMatches) -> (&[Step], Option<(&Step, usize)>) {
    let full = m.len / LANES;
    let (steps, rest) = m.steps.split_at(full);
    (steps, rest.first().map(|last| (last, m.len - full * LANES)))
}

/// [`PinholeMatches::msac_score`] on portable lanes (SSE2 pairs on x86_64): the steps summed lane by lane, the
/// lanes summed `(a0 + a1) + (a2 + a3)` and the partial score compared with the bound every [`STEPS_PER_CHECK`]
/// steps.
fn score_lanes(p: &Projection, m: &PinholeMatches, t2: f64, bound: f64) -> f64 {
    let sp = f64x4::splat;
    let (r, t, k) = (&p.r, &p.t, &p.camera);
    let rows: [[f64x4; 4]; 3] =
        std::array::from_fn(|i| [sp(r[i][0]), sp(r[i][1]), sp(r[i][2]), sp(t[i])]);
    let (fx, fy, skew, cx, cy) = (sp(k.fx), sp(k.fy), sp(k.skew), sp(k.cx), sp(k.cy));
    let (zero, one, t2v, inf) = (sp(0.0), sp(1.0), sp(t2), sp(f64::INFINITY));
    let truncated = |s: &Step| {
        let [x, y, z, u, v] = s.map(f64x4::new);
        let row = |c: &[f64x4; 4]| c[0] * x + c[1] * y + c[2] * z + c[3];
        let (p0, p1, p2) = (row(&rows[0]), row(&rows[1]), row(&rows[2]));
        let iz = one / p2;
        let (nx, ny) = (p0 * iz, p1 * iz);
        let e0 = fx * nx + skew * ny + cx - u;
        let e1 = fy * ny + cy - v;
        let residual = p2.simd_gt(zero).select(e0 * e0 + e1 * e1, inf);
        residual.simd_lt(t2v).select(residual, t2v)
    };
    let lane_sum = |a: f64x4| {
        let a = a.to_array();
        (a[0] + a[1]) + (a[2] + a[3])
    };
    let (steps, last) = split_steps(m);
    let mut score = 0.0;
    for block in steps.chunks(STEPS_PER_CHECK) {
        let acc = block.iter().fold(zero, |acc, s| acc + truncated(s));
        score += lane_sum(acc);
        if score > bound {
            return f64::INFINITY;
        }
    }
    if let Some((s, valid)) = last {
        let kept = f64x4::new(std::array::from_fn(|l| if l < valid { 1.0 } else { 0.0 }));
        score += lane_sum(truncated(s) * kept);
    }
    if score > bound {
        f64::INFINITY
    } else {
        score
    }
}

/// [`score_lanes`] on AVX2 registers, the same operations in the same order.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn score_avx2(p: &Projection, m: &PinholeMatches, t2: f64, bound: f64) -> f64 {
    use std::arch::x86_64::{
        __m256d, _mm256_add_pd, _mm256_and_pd, _mm256_blendv_pd, _mm256_castpd256_pd128,
        _mm256_cmp_pd, _mm256_div_pd, _mm256_extractf128_pd, _mm256_mul_pd, _mm256_set1_pd,
        _mm256_setr_pd, _mm256_setzero_pd, _mm256_sub_pd, _mm_add_pd, _mm_cvtsd_f64,
        _mm_unpackhi_pd, _mm_unpacklo_pd, _CMP_GT_OQ, _CMP_LT_OQ,
    };
    let sp = _mm256_set1_pd;
    let (add, sub, mul) = (_mm256_add_pd, _mm256_sub_pd, _mm256_mul_pd);
    let (r, t, k) = (&p.r, &p.t, &p.camera);
    let rows: [[__m256d; 4]; 3] =
        std::array::from_fn(|i| [sp(r[i][0]), sp(r[i][1]), sp(r[i][2]), sp(t[i])]);
    let (fx, fy, skew, cx, cy) = (sp(k.fx), sp(k.fy), sp(k.skew), sp(k.cx), sp(k.cy));
    let (zero, one, t2v, inf) = (_mm256_setzero_pd(), sp(1.0), sp(t2), sp(f64::INFINITY));
    let truncated = |s: &Step| {
        let [x, y, z, u, v] = s.map(bytemuck::cast::<[f64; LANES], __m256d>);
        let row = |c: &[__m256d; 4]| add(add(add(mul(c[0], x), mul(c[1], y)), mul(c[2], z)), c[3]);
        let (p0, p1, p2) = (row(&rows[0]), row(&rows[1]), row(&rows[2]));
        let iz = _mm256_div_pd(one, p2);
        let (nx, ny) = (mul(p0, iz), mul(p1, iz));
        let e0 = sub(add(add(mul(fx, nx), mul(skew, ny)), cx), u);
        let e1 = sub(add(mul(fy, ny), cy), v);
        let sq = add(mul(e0, e0), mul(e1, e1));
        let residual = _mm256_blendv_pd(inf, sq, _mm256_cmp_pd::<_CMP_GT_OQ>(p2, zero));
        _mm256_blendv_pd(t2v, residual, _mm256_cmp_pd::<_CMP_LT_OQ>(residual, t2v))
    };
    let lane_sum = |a: __m256d| {
        let (low, high) = (_mm256_castpd256_pd128(a), _mm256_extractf128_pd::<1>(a));
        let pairs = _mm_add_pd(_mm_unpacklo_pd(low, high), _mm_unpackhi_pd(low, high));
        _mm_cvtsd_f64(pairs) + _mm_cvtsd_f64(_mm_unpackhi_pd(pairs, pairs))
    };
    let (steps, last) = split_steps(m);
    let mut score = 0.0;
    for block in steps.chunks(STEPS_PER_CHECK) {
        let acc = block.iter().fold(zero, |acc, s| add(acc, truncated(s)));
        score += lane_sum(acc);
        if score > bound {
            return f64::INFINITY;
        }
    }
    if let Some((s, valid)) = last {
        let all = f64::from_bits(u64::MAX);
        let mask = |l: usize| if l < valid { all } else { 0.0 };
        let kept = _mm256_setr_pd(mask(0), mask(1), mask(2), mask(3));
        score += lane_sum(_mm256_and_pd(truncated(s), kept));
    }
    if score > bound {
        f64::INFINITY
    } else {
        score
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::CameraModel;
    use crate::rng::Rng;
    use nalgebra::{Rotation3, Vector3};

    fn case(n: usize, seed: u64) -> (Pinhole, Pose, Vec<Vector3<f64>>, Vec<Vector2<f64>>) {
        let mut rng = Rng::new(seed);
        let camera = Pinhole {
            fx: 800.0,
            fy: 790.0,
            cx: 320.0,
            cy: 240.0,
            skew: 1.5,
        };
        let axis = Vector3::new(rng.normal(), rng.normal(), rng.normal());
        let pose = Pose::new(
            *Rotation3::new(axis * 0.3).matrix(),
            Vector3::new(0.1, -0.2, 3.0),
        );
        // Some points behind the camera, some pixels far off.
        let points = (0..n)
            .map(|_| {
                Vector3::new(
                    rng.uniform_in(-2.0, 2.0),
                    rng.uniform_in(-2.0, 2.0),
                    rng.uniform_in(-5.0, 2.0),
                )
            })
            .collect();
        let pixels = (0..n)
            .map(|_| Vector2::new(rng.uniform_in(0.0, 640.0), rng.uniform_in(0.0, 480.0)))
            .collect();
        (camera, pose, points, pixels)
    }

    fn reference(camera: &Pinhole, pose: &Pose, x: &Vector3<f64>, u: &Vector2<f64>) -> f64 {
        camera
            .project(&pose.transform(x))
            .map_or(f64::INFINITY, |px| (px - u).norm_squared())
    }

    #[test]
    fn residuals_are_the_projections() {
        let (camera, pose, points, pixels) = case(37, 1);
        let m = PinholeMatches::new(&camera, &points, &pixels);
        for i in 0..points.len() {
            let (ours, theirs) = (
                m.residual(&pose, i),
                reference(&camera, &pose, &points[i], &pixels[i]),
            );
            assert!(
                ours == theirs || (ours - theirs).abs() <= 1e-12 * theirs,
                "{i}: {ours} against {theirs}"
            );
        }
    }

    /// The pinhole seen only through `project`, so that the estimator takes the generic path.
    struct Opaque(Pinhole);

    impl CameraModel for Opaque {
        fn project(&self, p: &Vector3<f64>) -> Option<Vector2<f64>> {
            self.0.project(p)
        }
        fn project_with_jacobian(
            &self,
            p: &Vector3<f64>,
        ) -> Option<(Vector2<f64>, nalgebra::Matrix2x3<f64>)> {
            self.0.project_with_jacobian(p)
        }
        fn unproject(
            &self,
            u: &Vector2<f64>,
        ) -> Result<Vector3<f64>, crate::camera::UnprojectError> {
            self.0.unproject(u)
        }
    }

    #[test]
    fn ransac_answers_as_through_the_camera_model() {
        use crate::robust::estimators::{CentralPose, CentralResidual};
        use crate::robust::ransac::{ransac, RansacOptions};
        let s = crate::sim::wang_zhao_scene(150, 1.0, false, None, 5).unwrap();
        let mut rng = Rng::new(6);
        let pixels: Vec<Vector2<f64>> = s
            .pixels
            .iter()
            .map(|p| {
                if rng.uniform() < 0.7 {
                    Vector2::new(rng.uniform_in(0.0, 640.0), rng.uniform_in(0.0, 480.0))
                } else {
                    *p
                }
            })
            .collect();
        let bearings: Vec<Vector3<f64>> = pixels
            .iter()
            .map(|p| s.camera.unproject(p).unwrap())
            .collect();
        let options = RansacOptions {
            threshold: 3.5,
            ..RansacOptions::default()
        };
        let opaque = Opaque(s.camera);
        let run = |camera: &dyn CameraModel| {
            let residual = CentralResidual::Reprojection {
                camera,
                pixels: &pixels,
            };
            ransac(
                &CentralPose::new(&s.object_points, &bearings, residual),
                &options,
            )
            .unwrap()
        };
        let (fast, generic) = (run(&s.camera), run(&opaque));
        assert_eq!(fast.inliers, generic.inliers);
        assert_eq!(fast.stats.iterations, generic.stats.iterations);
        assert!((fast.model.rotation - generic.model.rotation).amax() < 1e-12);
        assert!((fast.model.translation - generic.model.translation).amax() < 1e-12);
    }

    #[test]
    fn every_kernel_gives_the_same_score() {
        for n in [1, 5, 16, 17, 63, 200] {
            let (camera, pose, points, pixels) = case(n, 40 + n as u64);
            let m = PinholeMatches::new(&camera, &points, &pixels);
            let p = Projection::new(&pose, &camera);
            let t2 = 150.0 * 150.0;
            let portable = score_lanes(&p, &m, t2, f64::INFINITY);
            #[cfg(target_arch = "x86_64")]
            if Kernel::Avx2.is_available() {
                #[allow(unsafe_code)]
                // SAFETY: the processor has AVX2 and FMA.
                let avx2 = unsafe { score_avx2(&p, &m, t2, f64::INFINITY) };
                assert_eq!(avx2.to_bits(), portable.to_bits(), "n {n}");
            }
            assert!(portable.is_finite() && portable > 0.0);
        }
    }

    #[test]
    fn score_is_the_truncated_sum_and_stops_at_the_bound() {
        for n in [1, 3, 4, 5, 16, 17, 63] {
            let (camera, pose, points, pixels) = case(n, 2 + n as u64);
            let m = PinholeMatches::new(&camera, &points, &pixels);
            let t2 = 150.0 * 150.0;
            let sum: f64 = (0..n).map(|i| m.residual(&pose, i).min(t2)).sum();
            let score = m.msac_score(&pose, t2, f64::INFINITY);
            assert!(
                (score - sum).abs() <= 1e-9 * sum,
                "n {n}: {score} against {sum}"
            );
            assert_eq!(m.msac_score(&pose, t2, 0.5 * sum), f64::INFINITY, "n {n}");
            assert_eq!(m.msac_score(&pose, t2, sum * (1.0 + 1e-9)), score, "n {n}");
        }
    }
}
