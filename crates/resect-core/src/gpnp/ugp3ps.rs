//! Generalized upright pose and scale from three points (UGP3PS): the known-vertical problem of Z. Kukelova,
//! M. Bujnak, T. Pajdla ("Closed-form solutions to the minimal absolute pose problems with known vertical
//! direction", ACCV 2010) for a multi-camera device whose world has an unknown scale, solved as the least-squares
//! problem of gDLS (C. Sweeney, V. Fragoso, T. Hollerer, M. Turk, "gDLS: A scalable solution to the generalized
//! pose and scale problem", ECCV 2014) with the rotation restricted to a turn about the known vertical.
//!
//! In the gravity-aligned frames ([`GravityFrames`]) the device sees `s R_z X_k + t` on the ray `(c_k, v_k)`: the
//! angle, `s` and `t` are five unknowns against six constraints (two per ray). All six are used, in the least
//! squares sense, which is exact on noise-free data:
//! 1. With `z = (a, b, s) = s (cos theta, sin theta, 1)`, `s R_z X = K(X) z` for
//!    `K(X) = [[x, -y, 0], [y, x, 0], [0, 0, z]]`, and the distance of the point to its ray is
//!    `|P_k (K_k z + t - c_k)|` with `P_k = I - v_k v_k^T`. The sum of the squared distances is least over `t` at
//!    `t = t0 - M z` (the reduced system below), which leaves `E(z) = z^T G z - 2 g^T z + const`.
//! 2. On the cone `z = s m`, `m = (cos theta, sin theta, 1)`, the best scale is `s = F / Q` with `F = g . m`,
//!    `Q = m^T G m`, and `E = const - F^2 / Q`: the angle maximizes `F^2 / Q` where `F > 0`. Measured from the
//!    direction of `(g_a, g_b)`, in `q = tan(phi / 2)`, `F (1 + q^2)` is a quadratic, `Q (1 + q^2)^2` a quartic,
//!    and the stationarity `2 F' Q - F Q' = 0` a quartic (the quintic terms cancel). Where `F > 0` the maxima are
//!    its roots where it falls from positive to negative; those and `phi = pi` (the root at infinity) are the
//!    candidates, and the best is the least-squares angle.
//! 3. `G` has the squared conditioning of the residuals, and so has the angle from its quartic; one Gauss-Newton
//!    step in the angle and the scale on the residuals themselves brings the error back to theirs.
//!
//! This gives a single pose where the minimal formulation (five of the six constraints, as PoseLib's `ugp3ps`
//! takes them) gives two, and it does not degrade when the points are at one height, where the linear relaxation
//! that treats `a, b, s` as independent loses `s`. On noisy data it is the pose of least point-to-ray distance.
//!
//! The problem is solved in a normalized frame (world points centred and scaled to a unit extent, ray origins
//! centred and scaled likewise). The pose is returned only when its scale and its three ray parameters are
//! positive. Degenerate input gives none: a zero or non-finite vector, coincident world points or points on one
//! vertical line (the turn about it is free), a central device (all origins equal: the scale is then free), or
//! all rays parallel.

use super::ScaledPose;
use crate::geometry::quartic::quartic_falling_roots;
use crate::geometry::unit_direction;
use crate::geometry::upright::{turn_about_z, GravityFrames};
use nalgebra::{Matrix3, Vector3};

type V3 = Vector3<f64>;

/// An extent below this fraction of the coordinates' size is rounding: coincident points, one origin.
const MIN_EXTENT_RATIO: f64 = 1e-12;
/// Centred world points whose horizontal parts are all below this fraction of their extent lie on one vertical.
const VERTICAL_SINE: f64 = 1e-10;
/// `det(sum P_k)` below this means the rays are parallel (it is about the squared sine of their spread).
const MIN_SPREAD_DET: f64 = 1e-16;

/// The least-squares pose and scale (0 or 1) world -> device with `R g_w = g_d` (`gravity_device`,
/// `gravity_world`: the same physical direction in each frame, any non-zero length) that puts `scale * R X + t`
/// for each of the three `points` on its ray `(origins[k], directions[k])` (device frame, directions of any
/// non-zero length) at a positive ray parameter.
pub fn ugp3ps(
    points: &[V3; 3],
    origins: &[V3; 3],
    directions: &[V3; 3],
    gravity_device: &V3,
    gravity_world: &V3,
) -> Vec<ScaledPose> {
    solve(points, origins, directions, gravity_device, gravity_world)
        .into_iter()
        .collect()
}

fn solve(
    points: &[V3; 3],
    origins: &[V3; 3],
    directions: &[V3; 3],
    gravity_device: &V3,
    gravity_world: &V3,
) -> Option<ScaledPose> {
    let frames = GravityFrames::new(gravity_device, gravity_world)?;
    let finite = |x: &V3| x.iter().all(|v| v.is_finite());
    if !(points.iter().all(finite) && origins.iter().all(finite)) {
        return None;
    }
    let mut v = [V3::zeros(); 3];
    for k in 0..3 {
        v[k] = frames.device(&unit_direction(&directions[k])?);
    }
    let (x, x_mean, x_extent) = normalized(&points.map(|p| frames.world(&p)))?;
    let (c, c_mean, c_extent) = normalized(&origins.map(|o| frames.device(&o)))?;
    // Points on one vertical line leave the turn about it free.
    if x.iter()
        .all(|p| p.x * p.x + p.y * p.y <= VERTICAL_SINE * VERTICAL_SINE)
    {
        return None;
    }
    let system = ReducedSystem::new(&x, &c, &v)?;
    let best = best_turn_and_scale(&system.g, &system.g_vec)?;
    let (cos, sin, s) = system.refined(&v, best);
    let z = cone_point(cos, sin, s);
    let t = system.translation(&z);
    // The ray parameters of the points.
    if !(0..3).all(|k| v[k].dot(&(turn_about_z(cos, sin, &x[k]) * s + t - c[k])) > 0.0) {
        return None;
    }
    // Back from the normalized frames: s_n = s L_w / L_c, t_n = (s R_z X_mean + t - c_mean) / L_c.
    let scale = s * c_extent / x_extent;
    let translation = t * c_extent + c_mean - turn_about_z(cos, sin, &x_mean) * scale;
    let pose = frames.pose(cos, sin, &translation);
    (scale > 0.0 && scale.is_finite() && pose.is_finite()).then_some(ScaledPose { pose, scale })
}

/// The vectors centred on their mean and divided by their largest centred length, with the mean and that
/// length; `None` when they coincide (to rounding).
fn normalized(p: &[V3; 3]) -> Option<([V3; 3], V3, f64)> {
    let mean = (p[0] + p[1] + p[2]) / 3.0;
    let centred = p.map(|q| q - mean);
    let extent = centred.iter().fold(0.0f64, |m, q| m.max(q.norm()));
    let size = p.iter().fold(0.0f64, |m, q| m.max(q.amax()));
    if !(extent > MIN_EXTENT_RATIO * size && extent.is_finite()) {
        return None;
    }
    Some((centred.map(|q| q / extent), mean, extent))
}

/// `y` without its component along the unit vector `v`: `(I - v v^T) y`.
fn project_out(v: &V3, y: &V3) -> V3 {
    y - v * v.dot(y)
}

/// `(cos theta, sin theta, 1)` scaled by `s`: the `z` of an angle and a scale.
fn cone_point(cos: f64, sin: f64, s: f64) -> V3 {
    V3::new(s * cos, s * sin, s)
}

/// `K(x)`, the matrix of `z -> K(x) z`.
fn k_matrix(x: &V3) -> Matrix3<f64> {
    Matrix3::new(x.x, -x.y, 0.0, x.y, x.x, 0.0, 0.0, 0.0, x.z)
}

/// The sum of squared point-to-ray distances with the translation eliminated: `E(z) = z^T G z - 2 g^T z + const`
/// and the best translation `t = t0 - M z` of each `z`.
///
/// The best translation solves `W t = r - H z` (`W = sum P_k`, `H = sum P_k K_k`, `r = sum P_k c_k`), so
/// `M = W^-1 H`, `t0 = W^-1 r`, and the residual of ray `k` becomes `e_k(z) = A_k z - b_k` with
/// `A_k = P_k (K_k - M)`, `b_k = P_k (c_k - t0)`: `G = sum A_k^T A_k`, `g = sum A_k^T b_k`, summed from the reduced
/// residuals rather than as `sum K^T P K - H^T W^-1 H`, whose two large terms cancel to the small one.
struct ReducedSystem {
    a: [Matrix3<f64>; 3],
    b: [V3; 3],
    g: Matrix3<f64>,
    g_vec: V3,
    m: Matrix3<f64>,
    t0: V3,
}

impl ReducedSystem {
    /// The system of the points `x`, ray origins `c` and unit directions `v`; `None` for parallel rays.
    fn new(x: &[V3; 3], c: &[V3; 3], v: &[V3; 3]) -> Option<Self> {
        let k = x.map(|p| k_matrix(&p));
        let (mut w, mut h, mut r) = (Matrix3::identity() * 3.0, Matrix3::zeros(), V3::zeros());
        for i in 0..3 {
            let v = &v[i];
            // P K = K - v (K^T v)^T and P c = c - v (v . c) for P = I - v v^T.
            w -= v * v.transpose();
            h += k[i] - v * (k[i].transpose() * v).transpose();
            r += project_out(v, &c[i]);
        }
        let det = w.determinant();
        if det.is_nan() || det <= MIN_SPREAD_DET {
            return None;
        }
        let w_inv = w.try_inverse()?;
        let (m, t0) = (w_inv * h, w_inv * r);
        let reduce = |i: usize| {
            let kr = k[i] - m;
            (
                kr - v[i] * (kr.transpose() * v[i]).transpose(),
                project_out(&v[i], &(c[i] - t0)),
            )
        };
        let (r0, r1, r2) = (reduce(0), reduce(1), reduce(2));
        let (a, b) = ([r0.0, r1.0, r2.0], [r0.1, r1.1, r2.1]);
        // A sum of Gram matrices: symmetric to the last bit (entries (i, j) and (j, i) are the same products).
        let g = a[0].transpose() * a[0] + a[1].transpose() * a[1] + a[2].transpose() * a[2];
        let g_vec = a[0].transpose() * b[0] + a[1].transpose() * b[1] + a[2].transpose() * b[2];
        Some(Self {
            a,
            b,
            g,
            g_vec,
            m,
            t0,
        })
    }

    /// The translation that minimizes the distances for `z`.
    fn translation(&self, z: &V3) -> V3 {
        self.t0 - self.m * z
    }

    /// The sum of squared reduced residuals at `z`, each projected once more: `A_k z - b_k` keeps the rounding
    /// of its two terms along `v_k`, as large as the residual itself near the solution.
    fn cost(&self, v: &[V3; 3], z: &V3) -> f64 {
        (0..3)
            .map(|k| project_out(&v[k], &(self.a[k] * z - self.b[k])).norm_squared())
            .sum()
    }

    /// One Gauss-Newton step in the angle and the scale on the reduced residuals, kept when it lowers their sum
    /// of squares. The quartic's angle carries the rounding of `G`, whose conditioning is the square of the
    /// residuals'; the step brings the error back to the residuals' own.
    fn refined(&self, v: &[V3; 3], (cos, sin, s): (f64, f64, f64)) -> (f64, f64, f64) {
        let z = cone_point(cos, sin, s);
        // dz / dtheta = s (-sin, cos, 0), dz / ds = (cos, sin, 1).
        let (dz_angle, dz_scale) = (V3::new(-s * sin, s * cos, 0.0), V3::new(cos, sin, 1.0));
        let (mut n00, mut n01, mut n11, mut g0, mut g1) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for k in 0..3 {
            let e = self.a[k] * z - self.b[k];
            let (ja, js) = (self.a[k] * dz_angle, self.a[k] * dz_scale);
            n00 += ja.norm_squared();
            n01 += ja.dot(&js);
            n11 += js.norm_squared();
            g0 += ja.dot(&e);
            g1 += js.dot(&e);
        }
        let det = n00 * n11 - n01 * n01;
        let (d_angle, d_scale) = ((n01 * g1 - n11 * g0) / det, (n01 * g0 - n00 * g1) / det);
        if !(d_angle.is_finite() && d_scale.is_finite()) {
            return (cos, sin, s);
        }
        // Turned by atan(d_angle), the angle step to third order, with no sine or cosine to evaluate.
        let (c1, s1) = (cos - sin * d_angle, sin + cos * d_angle);
        let norm = (c1 * c1 + s1 * s1).sqrt();
        let next = (c1 / norm, s1 / norm, s + d_scale);
        if self.cost(v, &cone_point(next.0, next.1, next.2)) < self.cost(v, &z) {
            next
        } else {
            (cos, sin, s)
        }
    }
}

/// The angle (cosine, sine) and the scale that minimize `E(s m)`, `m = (cos, sin, 1)`, with a positive scale:
/// the maximum of `F^2 / Q` over its local maxima and the root at infinity; `None` when no
/// candidate has `F > 0` and `Q > 0`.
fn best_turn_and_scale(g: &Matrix3<f64>, g_vec: &V3) -> Option<(f64, f64, f64)> {
    // Angles phi from the direction of (g_a, g_b): there F = rho cos(phi) + g_s.
    let rho = (g_vec.x * g_vec.x + g_vec.y * g_vec.y).sqrt();
    let (cg, sg) = if rho > 0.0 {
        (g_vec.x / rho, g_vec.y / rho)
    } else {
        (1.0, 0.0)
    };
    let gp = turned_xy(g, cg, sg);
    // F (1 + q^2) = f0 + f2 q^2, Q (1 + q^2)^2 = h0 + h1 q + ... + h4 q^4 for m (1 + q^2) = (1 - q^2, 2q, 1 + q^2).
    let (f0, f2) = (rho + g_vec.z, g_vec.z - rho);
    let h0 = gp[(0, 0)] + gp[(2, 2)] + 2.0 * gp[(0, 2)];
    let h1 = 4.0 * (gp[(0, 1)] + gp[(1, 2)]);
    let h2 = -2.0 * gp[(0, 0)] + 4.0 * gp[(1, 1)] + 2.0 * gp[(2, 2)];
    let h3 = 4.0 * (gp[(1, 2)] - gp[(0, 1)]);
    let h4 = gp[(0, 0)] + gp[(2, 2)] - 2.0 * gp[(0, 2)];
    // 2 F' Q - F Q' in q.
    let stationary = [
        -f0 * h1,
        4.0 * f2 * h0 - 2.0 * f0 * h2,
        3.0 * (f2 * h1 - f0 * h3),
        2.0 * f2 * h2 - 4.0 * f0 * h4,
        f2 * h3,
    ];
    // d/dq (F^2 / Q) = F (2 F' Q - F Q') / Q^2: where F > 0 the maxima are the roots where the quartic falls.
    let (roots, count) = quartic_falling_roots(&stationary);
    let mut best: Option<(f64, f64, f64, f64)> = None;
    let candidates = roots[..count]
        .iter()
        .map(|&q| half_angle_turn(q))
        .chain([(-1.0, 0.0)]);
    for (c, s) in candidates {
        let m = V3::new(c, s, 1.0);
        let (f, q) = (rho * c + g_vec.z, m.dot(&(gp * m)));
        if !(f > 0.0 && q > 0.0) {
            continue;
        }
        let value = f * f / q;
        if best.is_none_or(|b| value > b.0) {
            best = Some((value, c, s, f / q));
        }
    }
    let (_, c, s, scale) = best?;
    Some((cg * c - sg * s, sg * c + cg * s, scale))
}

/// `B^T G B` for the turn `B` by the angle of cosine `c` and sine `s` about z (G symmetric).
fn turned_xy(g: &Matrix3<f64>, c: f64, s: f64) -> Matrix3<f64> {
    let (g00, g01, g11) = (g[(0, 0)], g[(0, 1)], g[(1, 1)]);
    let (cc, cs, ss) = (c * c, c * s, s * s);
    let a00 = cc * g00 + 2.0 * cs * g01 + ss * g11;
    let a11 = ss * g00 - 2.0 * cs * g01 + cc * g11;
    let a01 = (cc - ss) * g01 + cs * (g11 - g00);
    let a02 = c * g[(0, 2)] + s * g[(1, 2)];
    let a12 = c * g[(1, 2)] - s * g[(0, 2)];
    Matrix3::new(a00, a01, a02, a01, a11, a12, a02, a12, g[(2, 2)])
}

/// The cosine and sine of `phi = 2 atan(q)`, without overflow for large `q`.
fn half_angle_turn(q: f64) -> (f64, f64) {
    if q.abs() <= 1.0 {
        let k = 1.0 / (1.0 + q * q);
        ((1.0 - q * q) * k, 2.0 * q * k)
    } else {
        let r = 1.0 / q;
        let k = 1.0 / (r * r + 1.0);
        ((r * r - 1.0) * k, 2.0 * r * k)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pose::{rotation_angle, Pose};
    use crate::rng::Rng;

    struct Instance {
        truth: ScaledPose,
        points: [V3; 3],
        origins: [V3; 3],
        directions: [V3; 3],
        gd: V3,
        gw: V3,
    }

    /// A random instance after PoseLib's protocol (origins standard normal, directions in a 70 degree field of
    /// view, ray parameters in [0.1, 10], `t` in [-1, 1]^3, the scale's inverse in [0.1, 10]), with the pose
    /// uniform over SO(3) and gravity uniform in the world.
    fn instance(rng: &mut Rng) -> Instance {
        let pose = Pose::new(
            rng.rotation(),
            V3::new(
                rng.uniform_in(-1.0, 1.0),
                rng.uniform_in(-1.0, 1.0),
                rng.uniform_in(-1.0, 1.0),
            ),
        );
        let scale = 1.0 / rng.uniform_in(0.1, 10.0);
        let half = 35f64.to_radians().tan();
        let (mut points, mut origins, mut directions) =
            ([V3::zeros(); 3], [V3::zeros(); 3], [V3::zeros(); 3]);
        for k in 0..3 {
            origins[k] = V3::new(rng.normal(), rng.normal(), rng.normal());
            let v = V3::new(
                rng.uniform_in(-half, half),
                rng.uniform_in(-half, half),
                1.0,
            );
            let x_dev = origins[k] + v.normalize() * rng.uniform_in(0.1, 10.0);
            points[k] = pose.inverse().transform(&x_dev) / scale;
            directions[k] = v * rng.uniform_in(0.5, 2.0);
        }
        let gw = rng.unit_vector() * rng.uniform_in(0.1, 10.0);
        let gd = pose.rotation * gw * rng.uniform_in(0.1, 10.0);
        Instance {
            truth: ScaledPose { pose, scale },
            points,
            origins,
            directions,
            gd,
            gw,
        }
    }

    impl Instance {
        fn solve(&self) -> Vec<ScaledPose> {
            ugp3ps(
                &self.points,
                &self.origins,
                &self.directions,
                &self.gd,
                &self.gw,
            )
        }

        /// The largest device-frame coordinate of the scene.
        fn size(&self) -> f64 {
            let device = self
                .points
                .map(|x| self.truth.pose.transform(&(x * self.truth.scale)));
            device
                .iter()
                .chain(&self.origins)
                .map(|p| p.norm())
                .fold(self.truth.pose.translation.norm(), f64::max)
        }

        fn matches(&self, p: &ScaledPose, tol: f64) -> bool {
            rotation_angle(&p.pose.rotation, &self.truth.pose.rotation) < tol
                && (p.pose.translation - self.truth.pose.translation).norm() < tol * self.size()
                && (p.scale - self.truth.scale).abs() < tol * self.truth.scale
        }

        /// The sum of squared distances of the scaled, moved points to their rays.
        fn cost(&self, p: &ScaledPose) -> f64 {
            (0..3)
                .map(|k| {
                    let rel = p.pose.transform(&(self.points[k] * p.scale)) - self.origins[k];
                    rel.cross(&self.directions[k].normalize()).norm_squared()
                })
                .sum()
        }
    }

    #[test]
    fn noise_free_instances_are_solved_exactly() {
        let mut rng = Rng::new(2014);
        let n = 5000;
        let mut found = 0;
        for _ in 0..n {
            let inst = instance(&mut rng);
            let sols = inst.solve();
            assert!(sols.len() <= 1);
            found += sols.iter().any(|p| inst.matches(p, 1e-9)) as usize;
            for p in &sols {
                assert!(p.scale > 0.0);
                assert!(
                    (p.pose.rotation * inst.gw.normalize() - inst.gd.normalize()).norm() < 1e-12
                );
            }
        }
        // PoseLib's ugp3ps finds every one of 1e5 such instances to 1e-9.
        assert_eq!(found, n, "true pose found in {found} of {n}");
    }

    #[test]
    fn points_at_one_height_are_solved_exactly() {
        let mut rng = Rng::new(3);
        for _ in 0..500 {
            let mut inst = instance(&mut rng);
            // Move the points along the vertical onto the first one's height and re-aim the rays.
            let up = inst.gw.normalize();
            let height = inst.points[0].dot(&up);
            for k in 0..3 {
                inst.points[k] += up * (height - inst.points[k].dot(&up));
                let x_dev = inst
                    .truth
                    .pose
                    .transform(&(inst.points[k] * inst.truth.scale));
                inst.directions[k] = x_dev - inst.origins[k];
            }
            let sols = inst.solve();
            assert!(sols.iter().any(|p| inst.matches(p, 1e-8)));
        }
    }

    #[test]
    fn noisy_rays_give_the_least_squares_pose() {
        let mut rng = Rng::new(8);
        for _ in 0..500 {
            let mut inst = instance(&mut rng);
            for d in &mut inst.directions {
                *d = d.normalize() + V3::new(rng.normal(), rng.normal(), rng.normal()) * 1e-3;
            }
            let sols = inst.solve();
            let Some(p) = sols.first() else { continue };
            // The least-squares pose fits the rays at least as well as the truth, and lies near it.
            assert!(inst.cost(p) <= inst.cost(&inst.truth) * (1.0 + 1e-9));
            // A small turn or scale change about the solution costs more.
            for (angle, factor) in [
                (1e-5, 1.0),
                (-1e-5, 1.0),
                (0.0, 1.0 + 1e-5),
                (0.0, 1.0 - 1e-5),
            ] {
                let turn = crate::pose::matrix_from_rvec(&(inst.gw.normalize() * angle));
                let moved = ScaledPose {
                    pose: Pose::new(p.pose.rotation * turn, p.pose.translation),
                    scale: p.scale * factor,
                };
                let refit = best_translation(&inst, &moved);
                assert!(inst.cost(&refit) >= inst.cost(p) * (1.0 - 1e-9));
            }
        }
    }

    /// The pose with its translation replaced by the one that fits the rays best.
    fn best_translation(inst: &Instance, p: &ScaledPose) -> ScaledPose {
        let (mut w, mut r) = (Matrix3::zeros(), V3::zeros());
        for k in 0..3 {
            let v = inst.directions[k].normalize();
            let projector = Matrix3::identity() - v * v.transpose();
            w += projector;
            r += projector * (inst.origins[k] - p.pose.rotation * inst.points[k] * p.scale);
        }
        let t = w.try_inverse().unwrap() * r;
        ScaledPose {
            pose: Pose::new(p.pose.rotation, t),
            scale: p.scale,
        }
    }

    #[test]
    fn the_turned_matrix_is_the_product() {
        let mut rng = Rng::new(1);
        let a = Matrix3::from_fn(|_, _| rng.normal());
        let g = a.transpose() * a;
        let (c, s) = 0.3f64.sin_cos();
        let b = Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0);
        assert!((turned_xy(&g, c, s) - b.transpose() * g * b).norm() < 1e-14 * g.norm());
    }

    #[test]
    fn the_turn_opposite_the_linear_term_is_a_candidate() {
        // G z = g for z = 2 (1, 0, 1), with (g_a, g_b) = (-2, 0) pointing away from the solution's (1, 0): in
        // q = tan(phi / 2) from that direction the solution is the root at infinity, the quartic a cubic.
        let g = Matrix3::new(1.0, 0.0, -2.0, 0.0, 1.0, 0.0, -2.0, 0.0, 5.0);
        let z = V3::new(2.0, 0.0, 2.0);
        let (cos, sin, scale) = best_turn_and_scale(&g, &(g * z)).unwrap();
        assert!((cos - 1.0).abs() < 1e-15 && sin.abs() < 1e-15 && (scale - 2.0).abs() < 1e-14);
        let (c, s) = half_angle_turn(1e200);
        assert!((c + 1.0).abs() < 1e-15 && s.abs() < 1e-15);
    }

    #[test]
    fn degenerate_input_gives_no_pose() {
        let inst = instance(&mut Rng::new(12));
        assert_eq!(inst.solve().len(), 1);
        let (p, o, d, gd, gw) = (inst.points, inst.origins, inst.directions, inst.gd, inst.gw);
        let nan = V3::new(f64::NAN, 0.0, 0.0);
        assert!(ugp3ps(&p, &o, &d, &V3::zeros(), &gw).is_empty());
        assert!(ugp3ps(&p, &o, &d, &gd, &nan).is_empty());
        assert!(ugp3ps(&p, &o, &[d[0], d[1], V3::zeros()], &gd, &gw).is_empty());
        assert!(ugp3ps(&p, &[o[0], o[1], nan], &d, &gd, &gw).is_empty());
        assert!(ugp3ps(&[p[0], nan, p[2]], &o, &d, &gd, &gw).is_empty());
        // Coincident world points.
        assert!(ugp3ps(&[p[0]; 3], &o, &d, &gd, &gw).is_empty());
        // A central device: the scale is free.
        let centre = o[0];
        let central = p.map(|x| inst.truth.pose.transform(&(x * inst.truth.scale)) - centre);
        assert!(ugp3ps(&p, &[centre; 3], &central, &gd, &gw).is_empty());
        // The points on one vertical: the turn about it is free.
        let up = gw.normalize();
        let vertical = [p[0], p[0] + up, p[0] - up * 2.0];
        let vertical_dirs =
            [0, 1, 2].map(|k| inst.truth.pose.transform(&(vertical[k] * inst.truth.scale)) - o[k]);
        assert!(ugp3ps(&vertical, &o, &vertical_dirs, &gd, &gw).is_empty());
        // All rays parallel.
        let v = d[0];
        let along = p.map(|x| inst.truth.pose.transform(&(x * inst.truth.scale)) - v * 3.0);
        assert!(ugp3ps(&p, &along, &[v; 3], &gd, &gw).is_empty());
    }
}
