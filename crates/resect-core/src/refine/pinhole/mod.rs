//! The reprojection error of a skew-free [`Pinhole`] camera, written out: its linearization (cost, `J^T J`,
//! `J^T r`) and its residual norms over all points, on the widest kernel the processor runs. The kernel is chosen
//! once per process ([`Kernel::active`]): AVX2 with FMA ([`avx2`], two points a step) where the processor
//! has it, else SSE2 pairs ([`sse2`], one point a step). Every kernel the processor runs
//! is tested against the scalar residuals and their generic linearization.

use super::lm::Linearization;
use super::residuals::{pinhole_error, BEHIND_CAMERA_RESIDUAL_PX};
use crate::camera::Pinhole;
use crate::pose::Pose;
use nalgebra::{Matrix6, Vector2, Vector3, Vector6};
use std::sync::OnceLock;
use wide::f64x2;

#[cfg(target_arch = "x86_64")]
mod avx2;
mod sse2;

/// A kernel of the pinhole loops.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kernel {
    /// SSE2 pairs, one point a step (every x86_64 processor; portable lanes elsewhere).
    Sse2,
    /// AVX2 with FMA.
    Avx2,
}

impl Kernel {
    /// Every kernel, narrowest first.
    pub const ALL: [Kernel; 2] = [Kernel::Sse2, Kernel::Avx2];

    /// The kernel every call of this process uses: the widest one the processor runs, or the one named by the
    /// environment variable `RESECT_PINHOLE_KERNEL` (`sse2`, `avx2`; a kernel the processor lacks is
    /// ignored), read once for measurements that compare kernels in one build.
    pub fn active() -> Kernel {
        static ACTIVE: OnceLock<Kernel> = OnceLock::new();
        *ACTIVE.get_or_init(|| {
            let widest = Kernel::widest_available();
            std::env::var("RESECT_PINHOLE_KERNEL")
                .ok()
                .and_then(|name| Kernel::from_name(&name))
                .filter(|k| k.is_available())
                .unwrap_or(widest)
        })
    }

    /// The kernel of a name (`sse2`, `avx2`).
    pub fn from_name(name: &str) -> Option<Kernel> {
        match name.trim().to_ascii_lowercase().as_str() {
            "sse2" => Some(Kernel::Sse2),
            "avx2" => Some(Kernel::Avx2),
            _ => None,
        }
    }

    /// Whether this processor runs the kernel.
    pub fn is_available(self) -> bool {
        match self {
            Kernel::Sse2 => true,
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx2 => has_avx2_fma(),
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    /// The widest kernel this processor runs.
    pub fn widest_available() -> Kernel {
        if Kernel::Avx2.is_available() {
            Kernel::Avx2
        } else {
            Kernel::Sse2
        }
    }
}

/// [`linearize`] for a [`Pinhole`] camera without skew, written out. With `p = R X + t` and `(x, y) = (p_x, p_y) /
/// p_z`, the rows are those of the image Jacobian in the parametrization `(w, d)`, `d = dt + t x w`, in which
/// `dp = w x p + d` (the interaction matrix of visual servoing):
/// `[fx (-x y, 1 + x^2, -y, 1/z, 0, -x/z); fy (-(1 + y^2), x y, x, 0, 1/z, -y/z)]`.
/// The zeros in columns 4 and 5 let one packed sum hold two entries ([`PinholeSums`]); `J^T J` and `J^T r` are
/// mapped back to `(w, t)` once at the end ([`from_camera_increment`]).
pub(crate) fn linearize_pinhole(
    pose: &Pose,
    xs: &[Vector3<f64>],
    pixels: &[Vector2<f64>],
    camera: &Pinhole,
) -> Linearization {
    debug_assert!(camera.skew == 0.0);
    let (cost, sums, complete) = pinhole_sums(Kernel::active(), pose, xs, pixels, camera);
    let (normal, gradient) = from_camera_increment(&sums.matrices(), &pose.translation);
    Linearization {
        cost,
        normal,
        gradient,
        complete,
    }
}

/// The cost, sums and completeness of [`linearize_pinhole`] on `kernel` (one the processor runs).
#[allow(unsafe_code)]
fn pinhole_sums(
    kernel: Kernel,
    pose: &Pose,
    xs: &[Vector3<f64>],
    pixels: &[Vector2<f64>],
    camera: &Pinhole,
) -> (f64, PinholeSums, bool) {
    match kernel {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: the kernel's only requirement is a processor with AVX2 and FMA, which `Kernel::active` checked.
        Kernel::Avx2 => unsafe { avx2::pinhole_sums(pose, xs, pixels, camera) },
        _ => sse2::pinhole_sums(pose, xs, pixels, camera),
    }
}

/// The residual norms of [`pinhole_error`] over all points, in one loop on the active kernel (four points a step
/// on AVX2).
pub(crate) fn pinhole_residual_norms(
    pose: &Pose,
    xs: &[Vector3<f64>],
    pixels: &[Vector2<f64>],
    camera: &Pinhole,
) -> Vec<f64> {
    residual_norms_on(Kernel::active(), pose, xs, pixels, camera)
}

#[allow(unsafe_code)]
fn residual_norms_on(
    kernel: Kernel,
    pose: &Pose,
    xs: &[Vector3<f64>],
    pixels: &[Vector2<f64>],
    camera: &Pinhole,
) -> Vec<f64> {
    match kernel {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as in `pinhole_sums`.
        Kernel::Avx2 => unsafe { avx2::pinhole_residual_norms(pose, xs, pixels, camera) },
        _ => xs
            .iter()
            .zip(pixels)
            .map(|(x, px)| pinhole_error(pose, x, px, camera).norm())
            .collect(),
    }
}

/// Whether the processor has AVX2 and FMA, which the [`avx2`] kernel needs.
#[cfg(target_arch = "x86_64")]
fn has_avx2_fma() -> bool {
    std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
}

/// The matched points and pixels as flat values (`x y z` and `u v` per point), both cut to the shorter, for the
/// SIMD loops' loads.
#[cfg(target_arch = "x86_64")]
fn flat<'a>(xs: &'a [Vector3<f64>], pixels: &'a [Vector2<f64>]) -> (&'a [f64], &'a [f64]) {
    let n = xs.len().min(pixels.len());
    (
        bytemuck::cast_slice(&xs[..n]),
        bytemuck::cast_slice(&pixels[..n]),
    )
}

/// The cost `0.5 r^2` of a point the camera cannot image.
const BEHIND_CAMERA_PENALTY: f64 = 0.5 * BEHIND_CAMERA_RESIDUAL_PX * BEHIND_CAMERA_RESIDUAL_PX;

/// A point of the skew-free pinhole loops: normalized image coordinates, inverse depth and pixel residual.
#[derive(Clone, Copy, Default)]
struct PinholeProjection {
    nx: f64,
    ny: f64,
    iz: f64,
    e0: f64,
    e1: f64,
}

/// [`PinholeProjection`] of `x` observed at `px`; `None` when the point is behind the camera or its residual is
/// not finite.
#[inline(always)]
fn pinhole_projection(
    pose: &Pose,
    x: &Vector3<f64>,
    px: &Vector2<f64>,
    camera: &Pinhole,
) -> Option<PinholeProjection> {
    let (r, t) = (&pose.rotation, &pose.translation);
    let p0 = r[(0, 0)] * x.x + r[(0, 1)] * x.y + r[(0, 2)] * x.z + t.x;
    let p1 = r[(1, 0)] * x.x + r[(1, 1)] * x.y + r[(1, 2)] * x.z + t.y;
    let p2 = r[(2, 0)] * x.x + r[(2, 1)] * x.y + r[(2, 2)] * x.z + t.z;
    let iz = 1.0 / p2;
    let (nx, ny) = (p0 * iz, p1 * iz);
    let e0 = camera.fx * nx + camera.cx - px.x;
    let e1 = camera.fy * ny + camera.cy - px.y;
    (p2 > 0.0 && iz.is_finite() && (e0 * e0 + e1 * e1).is_finite()).then_some(PinholeProjection {
        nx,
        ny,
        iz,
        e0,
        e1,
    })
}

/// `sums += ` the 20 products of [`PinholeSums`] of one point's operands `o` (or two points', lane by lane): its
/// Jacobian columns 1, 2, 3, `q` (4 | 5) and 6 as (first row, second row) pairs, then its residual. `fma(a, b, s)`
/// is `s + a b` in the lanes' type, so that both loops add the same products in the same order.
#[inline(always)]
fn add_pinhole_products<T: Copy>(sums: &mut [T; 20], o: &[T; 6], fma: impl Fn(T, T, T) -> T) {
    let [c0, c1, c2, q, c5, e] = *o;
    let products = [
        // columns 1-3 against 1-3 (upper triangle, row by row), against 6, and 6 against 6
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
        // columns 1-3, q and 6 against q
        (c0, q),
        (c1, q),
        (c2, q),
        (q, q),
        (c5, q),
        // J^T r by the same columns
        (c0, e),
        (c1, e),
        (c2, e),
        (q, e),
        (c5, e),
    ];
    for (sum, (a, b)) in sums.iter_mut().zip(products) {
        *sum = fma(a, b, *sum);
    }
}

/// The sums of [`linearize_pinhole`], in the order of [`add_pinhole_products`]: with `q` the pair of column 4 (`fx /
/// z` in the first row) and column 5 (`fy / z` in the second), lane 0 of `q * row_k` is the entry `(k, 4)` and
/// lane 1 the entry `(k, 5)`, and `(4, 5)` is zero, so 15 packed sums hold the 21 entries of `J^T J` and 5 the 6
/// of `J^T r`.
#[derive(Clone, Copy, Default)]
struct PinholeSums {
    sums: [f64x2; 20],
}

impl PinholeSums {
    /// Add one point's operands (see [`add_pinhole_products`]).
    #[inline(always)]
    fn add(&mut self, operands: &[f64x2; 6]) {
        add_pinhole_products(&mut self.sums, operands, |a, b, s| s + a * b);
    }

    /// `(J^T J, J^T r)` in the `(w, d)` parametrization.
    fn matrices(&self) -> (Matrix6<f64>, Vector6<f64>) {
        let s = &self.sums;
        let mut a = Matrix6::zeros();
        let mut set = |i: usize, j: usize, v: f64| {
            a[(i, j)] = v;
            a[(j, i)] = v;
        };
        let mut k = 0;
        for i in 0..3 {
            for j in i..3 {
                set(i, j, s[k].reduce_add());
                k += 1;
            }
            set(i, 5, s[6 + i].reduce_add());
            let [to4, to5] = s[10 + i].to_array();
            set(i, 3, to4);
            set(i, 4, to5);
        }
        set(5, 5, s[9].reduce_add());
        let [d44, d55] = s[13].to_array();
        let [to4, to5] = s[14].to_array();
        set(3, 3, d44);
        set(4, 4, d55);
        set(3, 5, to4);
        set(4, 5, to5);
        let [g3, g4] = s[18].to_array();
        let g = Vector6::new(
            s[15].reduce_add(),
            s[16].reduce_add(),
            s[17].reduce_add(),
            g3,
            g4,
            s[19].reduce_add(),
        );
        (a, g)
    }
}

/// `J^T J` and `J^T r` of the increment `(w, d)`, `d = dt + t x w`, in the increment `(w, dt)` of [`apply_step`]:
/// `(w, d) = M (w, dt)` with `M = [[I, 0], [T, I]]`, `T = [t]x`, so `J = J' M`. With `J'^T J' = [[P, Q], [Q^T,
/// S]]` by blocks: `J^T J = [[P + Q T + (Q T)^T + T^T S T, Q + T^T S], [., S]]` and `J^T r = (g_w + T^T g_d,
/// g_d)`.
fn from_camera_increment(
    (normal, gradient): &(Matrix6<f64>, Vector6<f64>),
    t: &Vector3<f64>,
) -> (Matrix6<f64>, Vector6<f64>) {
    let tx = t.cross_matrix();
    let p = normal.fixed_view::<3, 3>(0, 0);
    let q = normal.fixed_view::<3, 3>(0, 3);
    let s = normal.fixed_view::<3, 3>(3, 3);
    let qt = q * tx;
    let ts = tx.transpose() * s;
    let rotation = p + qt + qt.transpose() + ts * tx;
    let cross = q + ts;
    let mut a = *normal;
    a.fixed_view_mut::<3, 3>(0, 0).copy_from(&rotation);
    a.fixed_view_mut::<3, 3>(0, 3).copy_from(&cross);
    a.fixed_view_mut::<3, 3>(3, 0).copy_from(&cross.transpose());
    let mut g = *gradient;
    let gw = gradient.fixed_rows::<3>(0) + tx.transpose() * gradient.fixed_rows::<3>(3);
    g.fixed_rows_mut::<3>(0).copy_from(&gw);
    (a, g)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::CameraModel;
    use crate::refine::linearize;
    use crate::refine::residuals::{reprojection_error, reprojection_residual};
    use crate::rng::Rng;

    fn scene(rng: &mut Rng, n: usize, scale: f64) -> (Pose, Vec<Vector3<f64>>) {
        crate::refine::tests::scene(rng, n, scale)
    }

    /// 71 points (several blocks of every kernel and a short last step), two of them behind the camera (one inside
    /// a full step of every loop, one last), with their noisy pixels.
    fn fixture() -> (Pinhole, Pose, Vec<Vector3<f64>>, Vec<Vector2<f64>>) {
        let mut rng = Rng::new(34);
        let cam = Pinhole {
            fx: 810.0,
            fy: 790.0,
            cx: 320.0,
            cy: 240.0,
            skew: 0.0,
        };
        let (pose, mut pts) = scene(&mut rng, 69, 1.0);
        pts.insert(33, pose.inverse().transform(&Vector3::new(0.5, 0.2, -3.0)));
        pts.push(pose.inverse().transform(&Vector3::new(-0.4, 0.1, -2.0)));
        let pixels: Vec<_> = pts
            .iter()
            .map(|x| {
                cam.project(&pose.transform(x))
                    .unwrap_or(Vector2::new(10.0, 20.0))
                    + Vector2::new(rng.uniform_in(-1.0, 1.0), rng.uniform_in(-1.0, 1.0))
            })
            .collect();
        (cam, pose, pts, pixels)
    }

    /// The kernels this processor runs (SSE2 always), named on stderr so that a run says what it tested.
    fn available_kernels() -> Vec<Kernel> {
        let kernels: Vec<Kernel> = Kernel::ALL
            .iter()
            .copied()
            .filter(|k| k.is_available())
            .collect();
        eprintln!("pinhole kernels tested on this processor: {kernels:?}");
        kernels
    }

    #[test]
    fn every_available_kernel_linearizes_as_the_scalar_path() {
        let (cam, pose, pts, pixels) = fixture();
        let generic = linearize(&pose, &pts, &|p, xs, i| {
            reprojection_residual(p, &xs[i], &pixels[i], &cam)
        });
        assert!(!generic.complete);
        for kernel in available_kernels() {
            let (cost, sums, complete) = pinhole_sums(kernel, &pose, &pts, &pixels, &cam);
            let (normal, gradient) = from_camera_increment(&sums.matrices(), &pose.translation);
            assert!(
                (cost - generic.cost).abs() <= 1e-12 * generic.cost,
                "{kernel:?}"
            );
            assert!(
                (normal - generic.normal).norm() <= 1e-12 * generic.normal.norm(),
                "{kernel:?}"
            );
            assert!(
                (gradient - generic.gradient).norm() <= 1e-12 * generic.gradient.norm(),
                "{kernel:?}"
            );
            assert_eq!(complete, generic.complete, "{kernel:?}");
        }
        let dispatched = linearize_pinhole(&pose, &pts, &pixels, &cam);
        assert!((dispatched.cost - generic.cost).abs() <= 1e-12 * generic.cost);
    }

    #[test]
    fn every_available_kernel_gives_the_scalar_residual_norms() {
        let (cam, pose, pts, pixels) = fixture();
        let scalar: Vec<f64> = pts
            .iter()
            .zip(&pixels)
            .map(|(x, px)| pinhole_error(&pose, x, px, &cam).norm())
            .collect();
        assert!(scalar.contains(&BEHIND_CAMERA_RESIDUAL_PX));
        for kernel in available_kernels() {
            let norms = residual_norms_on(kernel, &pose, &pts, &pixels, &cam);
            assert_eq!(norms.len(), pts.len(), "{kernel:?}");
            for (norm, s) in norms.iter().zip(&scalar) {
                assert!(
                    (norm - s).abs() <= 1e-9 * s.max(1.0),
                    "{kernel:?}: {norm} {s}"
                );
            }
        }
        assert_eq!(
            pinhole_residual_norms(&pose, &pts, &pixels, &cam).len(),
            pts.len()
        );
    }

    #[test]
    fn the_written_out_error_equals_the_camera_model_one() {
        let (cam, pose, pts, pixels) = fixture();
        for (x, px) in pts.iter().zip(&pixels) {
            let (a, b) = (
                pinhole_error(&pose, x, px, &cam),
                reprojection_error(&pose, x, px, &cam),
            );
            assert!((a - b).norm() <= 1e-9 * (1.0 + b.norm()), "{a} vs {b}");
        }
    }
}
