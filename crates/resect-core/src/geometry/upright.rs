//! Known-gravity ("upright") poses: the frames that put gravity on +z, and the two-point pose that the central
//! and the generalized solvers share (Z. Kukelova, M. Bujnak, T. Pajdla, "Closed-form solutions to the minimal
//! absolute pose problems with known vertical direction", ACCV 2010, for bearings; C. Sweeney, J. Flynn,
//! B. Nuernberger, M. Turk, T. Hollerer, "Efficient computation of absolute pose for gravity-aware augmented
//! reality", ISMAR 2015, for rays of a multi-camera device).
//!
//! Gravity frames: with unit gravity directions `g_d` in the device (camera) frame and `g_w` in the world frame, a
//! pose world -> device has `R g_w = g_d`, so `R = A_d^T R_z(theta) A_w`, where `A_d`, `A_w` are rotations taking
//! `g_d`, `g_w` onto +z ([`rotation_to_z`]) and `R_z(theta)` turns by `theta` about +z. In the aligned frames
//! `x' = A_d x`, `X' = A_w X` the pose is `x' = R_z X' + t'` with `t = A_d^T t'`: one angle and a translation.
//!
//! Two points on two rays, aligned frames: `R_z X_k + t = c_k + lambda_k d_k` (k = 1, 2). The difference drops
//! `t`: `R_z D = e + lambda_1 d_1 - lambda_2 d_2` with `D = X_1 - X_2`, `e = c_1 - c_2`. `R_z` keeps the vertical
//! component, `lambda_1 d_1z - lambda_2 d_2z = D_z - e_z`: a line `lambda = lambda_0 + mu n`, `n = (d_2z, d_1z)`,
//! in the plane of the ray parameters. It turns the horizontal one, so `w = e_xy + lambda_1 d_1xy - lambda_2 d_2xy
//! = w_0 + mu w_1` has the length of `D_xy`: `|w_1|^2 mu^2 + 2 (w_0 . w_1) mu + |w_0|^2 - |D_xy|^2 = 0`, the
//! quadratic of the problem's (at most) two solutions. Each real root gives the ray parameters, the angle that
//! turns `D_xy` onto `w`, and `t` (the mean of the two points' `c_k + lambda_k d_k - R_z X_k`).

use crate::geometry::tangent::rotation_to_z;
use crate::geometry::unit_direction;
use crate::pose::Pose;
use nalgebra::{Matrix3, Vector3};

type V3 = Vector3<f64>;

/// A discriminant down to minus this fraction of its terms is a rounded double root.
const DOUBLE_ROOT_RATIO: f64 = 1e-12;
/// Below this sine a direction counts as vertical (the pair's difference), horizontal (both rays) or parallel
/// (the rays): the angle is then not determined, and rounding alone would make up a pose.
const DEGENERATE_SINE: f64 = 1e-10;

/// The rotations taking gravity onto +z in the device frame and in the world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GravityFrames {
    device: Matrix3<f64>,
    world: Matrix3<f64>,
}

impl GravityFrames {
    /// The frames of the gravity directions in the device and the world frame (any non-zero length); `None` for
    /// a zero or non-finite one.
    pub fn new(gravity_device: &V3, gravity_world: &V3) -> Option<Self> {
        let device = rotation_to_z(&unit_direction(gravity_device)?);
        // The same vector in both frames (e.g. both y-up) has the same frame.
        let world = if gravity_world == gravity_device {
            device
        } else {
            rotation_to_z(&unit_direction(gravity_world)?)
        };
        Some(Self { device, world })
    }

    /// `A_d`, the rotation taking gravity onto +z in the device frame.
    pub fn device_rotation(&self) -> &Matrix3<f64> {
        &self.device
    }

    /// `A_w`, the rotation taking gravity onto +z in the world frame.
    pub fn world_rotation(&self) -> &Matrix3<f64> {
        &self.world
    }

    /// A device-frame vector in the aligned device frame (`A_d v`).
    pub fn device(&self, v: &V3) -> V3 {
        self.device * v
    }

    /// A world-frame vector in the aligned world frame (`A_w x`).
    pub fn world(&self, x: &V3) -> V3 {
        self.world * x
    }

    /// The pose world -> device of the aligned pose `x' = R_z X' + t'` (`R_z` by its cosine and sine):
    /// `R = A_d^T R_z A_w`, `t = A_d^T t'`.
    pub fn pose(&self, cos: f64, sin: f64, translation: &V3) -> Pose {
        let w = &self.world;
        // The rows of R_z A_w.
        let turned = Matrix3::from_rows(&[
            (w.row(0) * cos - w.row(1) * sin),
            (w.row(0) * sin + w.row(1) * cos),
            w.row(2).into_owned(),
        ]);
        Pose::new(self.device.tr_mul(&turned), self.device.tr_mul(translation))
    }
}

/// `R_z X` for the rotation by the angle of cosine `cos` and sine `sin` about +z.
pub fn turn_about_z(cos: f64, sin: f64, x: &V3) -> V3 {
    V3::new(cos * x.x - sin * x.y, sin * x.x + cos * x.y, x.z)
}

/// `R_z`, the rotation about +z of cosine `c` and sine `s`.
pub fn rotation_z(c: f64, s: f64) -> Matrix3<f64> {
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// A pose in the aligned frames: `x' = R_z X' + translation`, `R_z` by its cosine and sine.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AlignedPose {
    /// Cosine of the angle about +z.
    pub cos: f64,
    /// Sine of the angle about +z.
    pub sin: f64,
    /// Translation in the aligned device frame.
    pub translation: V3,
}

/// Every pose (0 to 2) of the aligned frames that puts the aligned world points `points` on the rays
/// `(origins[k], directions[k])` (aligned device frame, unit directions) at positive ray parameters. None when
/// the rotation is not determined: both rays horizontal, the rays parallel, or the points on one vertical.
pub fn two_point_poses(
    points: &[V3; 2],
    origins: &[V3; 2],
    directions: &[V3; 2],
) -> ([AlignedPose; 2], usize) {
    let mut out = [AlignedPose {
        cos: 1.0,
        sin: 0.0,
        translation: V3::zeros(),
    }; 2];
    let [d1, d2] = directions;
    let d = points[0] - points[1];
    let e = origins[0] - origins[1];
    let d_xy2 = d.x * d.x + d.y * d.y;
    // The vertical line lambda_1 d_1z - lambda_2 d_2z = h: its point nearest the origin and its direction.
    let nz2 = d1.z * d1.z + d2.z * d2.z;
    let min_sine2 = DEGENERATE_SINE * DEGENERATE_SINE;
    if !(d_xy2 > min_sine2 * d.norm_squared() && nz2 > min_sine2) {
        return (out, 0);
    }
    let h = (d.z - e.z) / nz2;
    let (l1, l2) = (h * d1.z, -h * d2.z);
    let (n1, n2) = (d2.z, d1.z);
    let horizontal = |v: V3| nalgebra::Vector2::new(v.x, v.y);
    let w0 = horizontal(e + d1 * l1 - d2 * l2);
    let w1 = horizontal(d1 * n1 - d2 * n2);
    let (a, b, c) = (w1.norm_squared(), w0.dot(&w1), w0.norm_squared() - d_xy2);
    if a.is_nan() || a <= min_sine2 * nz2 {
        return (out, 0);
    }
    let (roots, count) = quadratic_roots(a, b, c);
    let mut kept = 0;
    for &mu in &roots[..count] {
        let lambda = [l1 + mu * n1, l2 + mu * n2];
        if !(lambda[0] > 0.0 && lambda[1] > 0.0) {
            continue;
        }
        let w = w0 + w1 * mu;
        // The turn taking D_xy onto w: cosine and sine up to the common factor |D_xy| |w|.
        let (kc, ks) = (d.x * w.x + d.y * w.y, d.x * w.y - d.y * w.x);
        let k = (kc * kc + ks * ks).sqrt();
        if !(k > 0.0 && k.is_finite()) {
            continue;
        }
        let (cos, sin) = (kc / k, ks / k);
        let on_ray =
            |i: usize| origins[i] + directions[i] * lambda[i] - turn_about_z(cos, sin, &points[i]);
        let translation = (on_ray(0) + on_ray(1)) * 0.5;
        if translation.iter().all(|v| v.is_finite()) {
            out[kept] = AlignedPose {
                cos,
                sin,
                translation,
            };
            kept += 1;
        }
    }
    (out, kept)
}

/// The real roots of `a mu^2 + 2 b mu + c` (`a > 0`), without cancellation; a double root once.
fn quadratic_roots(a: f64, b: f64, c: f64) -> ([f64; 2], usize) {
    let disc = b * b - a * c;
    if disc.is_nan() || disc < -DOUBLE_ROOT_RATIO * (b * b + (a * c).abs()) {
        return ([0.0; 2], 0);
    }
    let q = -(b + disc.max(0.0).sqrt().copysign(b));
    if q == 0.0 {
        // b = 0 and c = 0: the double root at zero.
        return ([0.0; 2], 1);
    }
    if disc <= 0.0 {
        return ([q / a, 0.0], 1);
    }
    ([q / a, c / q], 2)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn frames_map_gravity_and_compose_back() {
        let mut rng = Rng::new(21);
        for _ in 0..100 {
            let truth = rng.rotation();
            let gw = rng.unit_vector() * 3.0;
            let gd = truth * gw * 0.5;
            let frames = GravityFrames::new(&gd, &gw).unwrap();
            assert!((frames.device(&gd.normalize()) - V3::z()).norm() < 1e-14);
            assert!((frames.world(&gw.normalize()) - V3::z()).norm() < 1e-14);
            // The aligned rotation of the truth is a turn about z; composing it back gives the truth.
            let aligned = frames.device * truth * frames.world.transpose();
            assert!((aligned[(2, 2)] - 1.0).abs() < 1e-12);
            let t = rng.unit_vector();
            let pose = frames.pose(aligned[(0, 0)], aligned[(1, 0)], &frames.device(&t));
            assert!((pose.rotation - truth).norm() < 1e-12);
            assert!((pose.translation - t).norm() < 1e-14);
            let x = rng.unit_vector();
            assert!(
                (turn_about_z(aligned[(0, 0)], aligned[(1, 0)], &x) - aligned * x).norm() < 1e-12
            );
        }
        assert!(GravityFrames::new(&V3::zeros(), &V3::z()).is_none());
        assert!(GravityFrames::new(&V3::z(), &V3::new(f64::NAN, 0.0, 1.0)).is_none());
    }

    #[test]
    fn quadratic_roots_are_stable() {
        // mu^2 - 2 (1e8) mu + 1 = 0: roots 2e8 and 5e-9, the small one without cancellation.
        let (r, n) = quadratic_roots(1.0, -1e8, 1.0);
        assert_eq!(n, 2);
        assert!((r[0] - 2e8).abs() < 1e-6 && (r[1] - 5e-9).abs() < 1e-22);
        assert_eq!(quadratic_roots(1.0, 1.0, 2.0).1, 0);
        let (r, n) = quadratic_roots(1.0, -1.0, 1.0);
        assert_eq!((n, r[0]), (1, 1.0));
    }
}
