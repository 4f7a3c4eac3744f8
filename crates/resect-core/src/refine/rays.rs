//! Nonlinear least squares on generalized observations (rays), with analytic Jacobians:
//! - the point-to-ray objective of C.-S. Chen, W.-Y. Chang, "On pose recovery for generalized visual sensors",
//!   IEEE TPAMI 26(7), 2004, eq. (18), which its Gauss-Newton and Levenberg-Marquardt baselines minimize
//!   ([`crate::gpnp::point_to_ray`], through [`minimize_on_rays`]), residual
//!   `(v v^T - I)(R P + t - c)` (eq. 17) written in the orthonormal basis `(u1, u2)` of the plane normal to `v`:
//!   `r = (u1 . d, u2 . d)`, `d = R P + t - c`;
//! - the angular refinement ([`refine_angular`]): the tangent-plane error of the direction from `c` to the
//!   transformed point against `v`, `r = (u1 . d, u2 . d) / (v . d)` (the tangents of the angular error
//!   components, radians for small errors; the central bearing residual of [`crate::refine`] with the ray's
//!   origin). Under direction noise every residual has the same scale whatever the depth, whereas the point-to-ray
//!   distance grows with the depth and over-weights far points. A point behind its ray (`v . d <= 0`) gets the
//!   constant residual [`crate::refine::BEHIND_CAMERA_RESIDUAL_TANGENT`] and no Jacobian.
//!
//! Parameters: `R <- exp([w]x) R`, `t <- t + dt`, so `dd/dw = -[R P]x`, `dd/dt = I`. Levenberg-Marquardt uses the
//! damping update of H. B. Nielsen (IMM-REP-1999-05) with Marquardt's scaling, like [`crate::refine`]; Gauss-Newton
//! takes the undamped step and halves it until the cost decreases (at most 30 halvings). Both stop on the options
//! of [`LmOptions`] (gradient cosine, step, relative decrease, iteration cap).
//!
//! The problem is solved in the normalized frame of [`Frame`] (world centred, device centred on the ray
//! origins, both scaled alike), so the tolerances do not depend on the units. [`AngularRays`] is the angular
//! objective of a problem already in that frame with the rays' tangent bases computed once, for the fast path of
//! `auto` ([`crate::estimate::generalized::fast`]): the same residuals, steps and stopping rules as [`refine_angular`].

use super::lm::{minimize_pose, Linearization, LmOptions};
use super::residuals::BEHIND_CAMERA_RESIDUAL_TANGENT;
use super::LmResult;
use crate::camera::Rays;
use crate::geometry::frame::Frame;
use crate::geometry::tangent::tangent_basis;
use crate::pose::Pose;
use nalgebra::{Matrix2x3, Matrix2x6, Matrix3, Matrix3x6, Matrix6, Vector2, Vector3, Vector6};

type V3 = Vector3<f64>;

/// Which residual a refinement minimizes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Objective {
    /// The point-to-ray distance of eq. (17)-(18) (device units).
    PointToRay,
    /// The tangent-plane angular error of the direction from the ray origin (radians).
    Angular,
}

fn point_jacobian(rx: &V3) -> Matrix3x6<f64> {
    let mut j = Matrix3x6::zeros();
    j.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&(-rx.cross_matrix()));
    j.fixed_view_mut::<3, 3>(0, 3)
        .copy_from(&nalgebra::Matrix3::identity());
    j
}

/// The residual of one point against its ray and its Jacobian with respect to `(w, t)`.
pub fn ray_residual(
    objective: Objective,
    pose: &Pose,
    point: &V3,
    origin: &V3,
    direction: &V3,
) -> (Vector2<f64>, Option<Matrix2x6<f64>>) {
    let rx = pose.rotation * point;
    let d = rx + pose.translation - origin;
    let (u1, u2) = tangent_basis(direction);
    match objective {
        Objective::PointToRay => {
            let r = Vector2::new(u1.dot(&d), u2.dot(&d));
            let dr = Matrix2x3::from_rows(&[u1.transpose(), u2.transpose()]);
            (r, Some(dr * point_jacobian(&rx)))
        }
        Objective::Angular => {
            let q = direction.dot(&d);
            if !q.is_finite() || q <= 0.0 {
                return (Vector2::new(BEHIND_CAMERA_RESIDUAL_TANGENT, 0.0), None);
            }
            let (a1, a2) = (u1.dot(&d), u2.dot(&d));
            let iq2 = 1.0 / (q * q);
            let d1 = u1 / q - direction * (a1 * iq2);
            let d2 = u2 / q - direction * (a2 * iq2);
            let dr = Matrix2x3::from_rows(&[d1.transpose(), d2.transpose()]);
            (Vector2::new(a1 / q, a2 / q), Some(dr * point_jacobian(&rx)))
        }
    }
}

/// The tangent-plane angular residual of point `i` against its ray (radians) and its Jacobian in `(w, t)`.
pub fn angular_residual(
    pose: &Pose,
    points: &[V3],
    rays: &Rays,
    i: usize,
) -> (Vector2<f64>, Option<Matrix2x6<f64>>) {
    ray_residual(
        Objective::Angular,
        pose,
        &points[i],
        &rays.origins[i],
        &rays.directions[i],
    )
}

/// The angle (radians) between each ray's direction and the direction from its origin to the transformed point.
pub fn angular_errors(pose: &Pose, points: &[V3], rays: &Rays) -> Vec<f64> {
    points
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let d = pose.transform(p) - rays.origins[i];
            if d.norm() == 0.0 {
                0.0
            } else {
                d.angle(&rays.directions[i])
            }
        })
        .collect()
}

/// Levenberg-Marquardt on the angular error from `start`.
pub fn refine_angular(start: &Pose, points: &[V3], rays: &Rays, options: &LmOptions) -> LmResult {
    minimize_on_rays(start, points, rays, Objective::Angular, true, options)
}

struct Problem<'a> {
    points: &'a [V3],
    rays: &'a Rays,
    objective: Objective,
}

impl Problem<'_> {
    fn residual(&self, pose: &Pose, i: usize) -> (Vector2<f64>, Option<Matrix2x6<f64>>) {
        ray_residual(
            self.objective,
            pose,
            &self.points[i],
            &self.rays.origins[i],
            &self.rays.directions[i],
        )
    }

    fn linearize(&self, pose: &Pose) -> (f64, Matrix6<f64>, Vector6<f64>) {
        let (mut cost, mut a, mut g) = (0.0, Matrix6::zeros(), Vector6::zeros());
        for i in 0..self.points.len() {
            let (r, j) = self.residual(pose, i);
            cost += 0.5 * r.norm_squared();
            if let Some(j) = j {
                a += j.transpose() * j;
                g += j.transpose() * r;
            }
        }
        (cost, a, g)
    }

    fn cost(&self, pose: &Pose) -> f64 {
        (0..self.points.len())
            .map(|i| 0.5 * self.residual(pose, i).0.norm_squared())
            .sum()
    }
}

/// The minimization of `objective` from `start` in the problem's normalized frame: Levenberg-Marquardt when
/// `damped`, else Gauss-Newton with step halving; residuals, cost and rms reported in the original units.
pub fn minimize_on_rays(
    start: &Pose,
    points: &[V3],
    rays: &Rays,
    objective: Objective,
    damped: bool,
    options: &LmOptions,
) -> LmResult {
    let n = points.len();
    if n == 0 || rays.len() != n {
        return LmResult::invalid(start, n);
    }
    let Some(frame) = Frame::of_points_and_origins(points, &rays.origins) else {
        return LmResult::invalid(start, n);
    };
    let (xs, nrays) = (frame.apply_all(points), normalized_rays(&frame, rays));
    let problem = Problem {
        points: &xs,
        rays: &nrays,
        objective,
    };
    let Some(found) = minimize_pose(
        frame.pose_to_normalized(start),
        options,
        damped,
        false,
        |p| Linearization::untracked(problem.linearize(p)),
        |p| problem.cost(p),
    ) else {
        return LmResult::invalid(start, n);
    };
    let (pose, cost, iterations, termination) = (
        found.pose,
        found.at.cost,
        found.iterations,
        found.termination,
    );
    // Residuals in the original units (point-to-ray distances scale with the frame; angles do not).
    let unit = match objective {
        Objective::PointToRay => 1.0 / frame.scale,
        Objective::Angular => 1.0,
    };
    let residuals: Vec<f64> = (0..n)
        .map(|i| problem.residual(&pose, i).0.norm() * unit)
        .collect();
    let rms = (residuals.iter().map(|r| r * r).sum::<f64>() / n as f64).sqrt();
    LmResult {
        pose: frame.pose_to_original(&pose),
        cost: cost * unit * unit,
        rms,
        residuals,
        iterations,
        converged: termination.is_converged(),
        termination,
        information: None,
    }
}

/// The rays in the normalized frame (origins moved and scaled, directions unchanged).
pub fn normalized_rays(frame: &Frame, rays: &Rays) -> Rays {
    Rays {
        origins: frame.apply_all_device(&rays.origins),
        directions: rays.directions.clone(),
    }
}

/// The angular objective of a normalized problem ([`Frame`]) with each ray's tangent basis `(u1, u2)`
/// computed once: residual `(u1 . d, u2 . d) / (v . d)` with `d = R P + t - c`, the constant
/// [`BEHIND_CAMERA_RESIDUAL_TANGENT`] and no Jacobian for a point behind its ray, as [`ray_residual`].
pub struct AngularRays<'a> {
    points: &'a [V3],
    rays: &'a Rays,
    bases: Vec<(V3, V3)>,
}

impl<'a> AngularRays<'a> {
    /// The objective of these (normalized) points and rays.
    pub fn new(points: &'a [V3], rays: &'a Rays) -> Self {
        let bases = rays.directions.iter().map(tangent_basis).collect();
        Self {
            points,
            rays,
            bases,
        }
    }

    /// The number of points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether there are no points.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Point `i` in front along its ray: `(d, v . d)`, `None` behind (`v . d <= 0` or not finite).
    #[inline]
    fn offset(&self, r: &Matrix3<f64>, t: &V3, i: usize) -> (V3, V3, Option<f64>) {
        let rx = r * self.points[i];
        let d = rx + t - self.rays.origins[i];
        let q = self.rays.directions[i].dot(&d);
        (rx, d, (q.is_finite() && q > 0.0).then_some(q))
    }

    /// Half the squared residual of point `i`.
    #[inline]
    fn half_square(&self, r: &Matrix3<f64>, t: &V3, i: usize) -> f64 {
        match self.offset(r, t, i) {
            (_, d, Some(q)) => {
                let (u1, u2) = &self.bases[i];
                let (r1, r2) = (u1.dot(&d) / q, u2.dot(&d) / q);
                0.5 * (r1 * r1 + r2 * r2)
            }
            _ => 0.5 * BEHIND_CAMERA_RESIDUAL_TANGENT * BEHIND_CAMERA_RESIDUAL_TANGENT,
        }
    }

    /// The cost `0.5 sum |r_i|^2` over every point.
    pub fn cost(&self, pose: &Pose) -> f64 {
        let (r, t) = (&pose.rotation, &pose.translation);
        (0..self.points.len())
            .map(|i| self.half_square(r, t, i))
            .sum()
    }

    /// The cost over the points `subset`.
    pub fn cost_on(&self, pose: &Pose, subset: &[usize]) -> f64 {
        let (r, t) = (&pose.rotation, &pose.translation);
        subset.iter().map(|&i| self.half_square(r, t, i)).sum()
    }

    /// Whether every point is in front along its ray.
    pub fn all_in_front(&self, pose: &Pose) -> bool {
        let (r, t) = (&pose.rotation, &pose.translation);
        (0..self.points.len()).all(|i| self.offset(r, t, i).2.is_some())
    }

    /// The cost, `J^T J` and `J^T r` in `(w, t)` (`R <- exp([w]x) R`, `t <- t + dt`). With `e_k = (u_k - r_k v) / q`
    /// the gradient of `r_k` in `d`, a point's Jacobian rows are `((R P) x e_k, e_k)`, so its share of `J^T J` is
    /// `[[X P X^T, X P], [P X^T, P]]` with `P = sum_k e_k e_k^T` and `X = [R P]x`: accumulated as `P`, `X P` and
    /// `X P X^T` (fewer products than the two outer products of 6-vectors).
    pub(crate) fn linearize(&self, pose: &Pose) -> Linearization {
        let (r, t) = (&pose.rotation, &pose.translation);
        let (mut cost, mut complete) = (0.0, true);
        // Upper triangles of the blocks: tt = sum P, ww = sum X P X^T; wt = sum X P (full).
        let (mut tt, mut ww, mut wt) = ([0.0f64; 6], [0.0f64; 6], Matrix3::<f64>::zeros());
        let (mut gw, mut gt) = (V3::zeros(), V3::zeros());
        for i in 0..self.points.len() {
            let (rx, d, Some(q)) = self.offset(r, t, i) else {
                cost += 0.5 * BEHIND_CAMERA_RESIDUAL_TANGENT * BEHIND_CAMERA_RESIDUAL_TANGENT;
                complete = false;
                continue;
            };
            let v = &self.rays.directions[i];
            let (u1, u2) = &self.bases[i];
            let iq = 1.0 / q;
            let (r1, r2) = (u1.dot(&d) * iq, u2.dot(&d) * iq);
            cost += 0.5 * (r1 * r1 + r2 * r2);
            let e1 = (u1 - v * r1) * iq;
            let e2 = (u2 - v * r2) * iq;
            // P (symmetric), upper triangle row-major: 00 01 02 11 12 22.
            let p = [
                e1.x * e1.x + e2.x * e2.x,
                e1.x * e1.y + e2.x * e2.y,
                e1.x * e1.z + e2.x * e2.z,
                e1.y * e1.y + e2.y * e2.y,
                e1.y * e1.z + e2.y * e2.z,
                e1.z * e1.z + e2.z * e2.z,
            ];
            let pm = Matrix3::new(p[0], p[1], p[2], p[1], p[3], p[4], p[2], p[4], p[5]);
            // X P with X = [rx]x: row k of X is rx x (unit k)... computed as rx x (column of P).
            let xp = Matrix3::from_columns(&[
                rx.cross(&pm.column(0).into_owned()),
                rx.cross(&pm.column(1).into_owned()),
                rx.cross(&pm.column(2).into_owned()),
            ]);
            // X P X^T = X (X P)^T, symmetric: column j of X (X P)^T is rx x (row j of X P).
            let c0 = rx.cross(&xp.row(0).transpose());
            let c1 = rx.cross(&xp.row(1).transpose());
            let c2 = rx.cross(&xp.row(2).transpose());
            for k in 0..6 {
                tt[k] += p[k];
            }
            ww[0] += c0.x;
            ww[1] += c1.x;
            ww[2] += c2.x;
            ww[3] += c1.y;
            ww[4] += c2.y;
            ww[5] += c2.z;
            wt += xp;
            let ge = e1 * r1 + e2 * r2;
            gt += ge;
            gw += rx.cross(&ge);
        }
        let sym = |u: &[f64; 6]| Matrix3::new(u[0], u[1], u[2], u[1], u[3], u[4], u[2], u[4], u[5]);
        let mut a = Matrix6::zeros();
        a.fixed_view_mut::<3, 3>(0, 0).copy_from(&sym(&ww));
        a.fixed_view_mut::<3, 3>(0, 3).copy_from(&wt);
        a.fixed_view_mut::<3, 3>(3, 0).copy_from(&wt.transpose());
        a.fixed_view_mut::<3, 3>(3, 3).copy_from(&sym(&tt));
        Linearization {
            cost,
            normal: a,
            gradient: Vector6::new(gw.x, gw.y, gw.z, gt.x, gt.y, gt.z),
            complete,
        }
    }

    /// Levenberg-Marquardt from `start` (normalized frame), as [`refine_angular`]: the pose, its cost, the steps
    /// taken, whether it converged and `J^T J` there when every point is in front (else `None`); `None` when the
    /// cost at the start is not finite.
    pub fn refine(&self, start: &Pose, options: &LmOptions) -> Option<AngularMinimum> {
        minimize_pose(
            *start,
            options,
            true,
            false,
            |p| self.linearize(p),
            |p| self.cost(p),
        )
        .map(|m| AngularMinimum {
            pose: m.pose,
            cost: m.at.cost,
            iterations: m.iterations,
            converged: m.termination.is_converged(),
            information: m.at.complete.then_some(m.at.normal),
        })
    }
}

/// Where [`AngularRays::refine`] stopped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AngularMinimum {
    /// The pose (the frame of the problem).
    pub pose: Pose,
    /// Its cost `0.5 sum |r_i|^2`.
    pub cost: f64,
    /// Levenberg-Marquardt steps.
    pub iterations: usize,
    /// Whether it converged.
    pub converged: bool,
    /// `J^T J` at the pose in `(w, t)`; `None` when a point is behind its ray.
    pub information: Option<Matrix6<f64>>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pose::matrix_from_rvec;
    use crate::sim::chen_chang_scene;

    #[test]
    fn angular_rays_match_the_residuals_of_ray_residual() {
        let s = chen_chang_scene(40, 50.0, 1.0, (10.0, 500.0), 3).unwrap();
        let frame = Frame::of_points_and_origins(&s.object_points, &s.rays.origins).unwrap();
        let (xs, nr) = (
            frame.apply_all(&s.object_points),
            normalized_rays(&frame, &s.rays),
        );
        let objective = AngularRays::new(&xs, &nr);
        let problem = Problem {
            points: &xs,
            rays: &nr,
            objective: Objective::Angular,
        };
        let truth = frame.pose_to_normalized(&s.pose_true);
        let off = matrix_from_rvec(&Vector3::new(0.02, -0.01, 0.03));
        // Near the truth every point is in front; 100 degrees off some are behind their rays.
        let far = matrix_from_rvec(&Vector3::new(1.5, 0.7, -0.4));
        let mut behind_seen = false;
        for pose in [
            truth,
            Pose::new(
                off * truth.rotation,
                truth.translation + Vector3::new(0.1, 0.0, -0.2),
            ),
            Pose::new(far * truth.rotation, truth.translation),
        ] {
            let (cost, normal, gradient) = problem.linearize(&pose);
            let got = objective.linearize(&pose);
            let scale = normal.norm();
            assert!((got.cost - cost).abs() <= 1e-12 * cost.max(1e-300));
            assert!((got.normal - normal).norm() <= 1e-12 * scale);
            assert!((got.gradient - gradient).norm() <= 1e-12 * scale);
            assert!((objective.cost(&pose) - problem.cost(&pose)).abs() <= 1e-12 * cost);
            let in_front = (0..xs.len()).all(|i| problem.residual(&pose, i).1.is_some());
            assert_eq!(objective.all_in_front(&pose), in_front);
            assert_eq!(got.complete, in_front);
            behind_seen |= !in_front;
        }
        assert!(behind_seen);
    }

    #[test]
    fn angular_rays_refine_to_the_minimum_of_refine_angular() {
        let s = chen_chang_scene(30, 50.0, 1.0, (10.0, 500.0), 4).unwrap();
        let frame = Frame::of_points_and_origins(&s.object_points, &s.rays.origins).unwrap();
        let (xs, nr) = (
            frame.apply_all(&s.object_points),
            normalized_rays(&frame, &s.rays),
        );
        let truth = frame.pose_to_normalized(&s.pose_true);
        let start = Pose::new(
            matrix_from_rvec(&Vector3::new(0.05, 0.02, -0.04)) * truth.rotation,
            truth.translation,
        );
        let options = LmOptions::default();
        let got = AngularRays::new(&xs, &nr).refine(&start, &options).unwrap();
        let expected = refine_angular(&start, &xs, &nr, &options);
        assert!(got.converged && expected.converged);
        assert!(rotation_angle_of(&got.pose, &expected.pose) < 1e-9);
        assert!((got.cost - expected.cost).abs() <= 1e-9 * expected.cost);
        assert!(got.information.is_some());
    }

    fn rotation_angle_of(a: &Pose, b: &Pose) -> f64 {
        crate::pose::rotation_angle(&a.rotation, &b.rotation)
    }
}
