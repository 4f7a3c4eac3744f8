//! The motion model of a sequence: constant velocity on SE(3) driven by white-noise acceleration (the
//! "white-noise acceleration model" of Bar-Shalom, Li & Kirubarajan, "Estimation with applications to tracking
//! and navigation", Wiley 2001, Section 6.2.2), on the camera's attitude and centre.
//!
//! A state is the rotation world -> camera `R`, the camera centre `C` (world frame), the angular velocity `w` (the
//! left increment per unit of time, `R(t + dt) = exp(w dt) R(t)`) and the velocity `v` of the centre. Its tangent
//! is `(dtheta, dC, dw, dv)` with `R <- exp(dtheta) R`. Between states `a` and `b` a time `dt` apart, the
//! residuals `e_p = (log(R_b R_a^T) - w_a dt, C_b - C_a - v_a dt)` and `e_v = (w_b - w_a, v_b - v_a)` have, per
//! axis, the covariance `q^2 [[dt^3 / 3, dt^2 / 2], [dt^2 / 2, dt]]`, where `q` is the process noise: the standard
//! deviation of the change of velocity over one unit of time.

use crate::geometry::so3::{inverse_left_jacobian, left_jacobian};
use crate::pose::{matrix_from_rvec, rvec_from_matrix, Pose};
use nalgebra::{Matrix3, Matrix6, SMatrix, SVector, Vector3, Vector6};

/// A 12-vector of the state's tangent.
pub type Tangent = SVector<f64, 12>;
/// A 12 x 12 matrix on the state's tangent.
pub type Matrix12 = SMatrix<f64, 12, 12>;

/// The attitude, centre and their rates at one time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct State {
    /// The rotation world -> camera.
    pub rotation: Matrix3<f64>,
    /// The camera centre in the world frame.
    pub centre: Vector3<f64>,
    /// The angular velocity: the left rotation increment per unit of time (camera frame).
    pub angular_velocity: Vector3<f64>,
    /// The velocity of the centre per unit of time.
    pub velocity: Vector3<f64>,
}

/// The process noise: how much the angular velocity (radians per unit of time) and the velocity of the centre
/// (world units per unit of time) change over one unit of time, one standard deviation per axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProcessNoise {
    /// For the angular velocity.
    pub angular: f64,
    /// For the velocity of the centre.
    pub position: f64,
}

impl State {
    /// The state at `pose` with the given rates.
    pub fn at(pose: &Pose, angular_velocity: Vector3<f64>, velocity: Vector3<f64>) -> Self {
        Self {
            rotation: pose.rotation,
            centre: pose.center(),
            angular_velocity,
            velocity,
        }
    }

    /// The pose world -> camera.
    pub fn pose(&self) -> Pose {
        Pose::new(self.rotation, -self.rotation * self.centre)
    }

    /// The state moved along its tangent.
    pub fn moved(&self, step: &Tangent) -> Self {
        let part = |k: usize| Vector3::new(step[k], step[k + 1], step[k + 2]);
        Self {
            rotation: matrix_from_rvec(&part(0)) * self.rotation,
            centre: self.centre + part(3),
            angular_velocity: self.angular_velocity + part(6),
            velocity: self.velocity + part(9),
        }
    }

    /// `self - other` on the tangent at `other`, and its Jacobian in `self`'s tangent.
    pub fn difference(&self, other: &State) -> (Tangent, Matrix12) {
        let phi = rvec_from_matrix(&(self.rotation * other.rotation.transpose()));
        let mut d = Tangent::zeros();
        d.fixed_rows_mut::<3>(0).copy_from(&phi);
        d.fixed_rows_mut::<3>(3)
            .copy_from(&(self.centre - other.centre));
        d.fixed_rows_mut::<3>(6)
            .copy_from(&(self.angular_velocity - other.angular_velocity));
        d.fixed_rows_mut::<3>(9)
            .copy_from(&(self.velocity - other.velocity));
        let mut j = Matrix12::identity();
        j.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&inverse_left_jacobian(&phi));
        (d, j)
    }

    /// The state `dt` later under constant velocity.
    pub fn predicted(&self, dt: f64) -> Self {
        Self {
            rotation: matrix_from_rvec(&(self.angular_velocity * dt)) * self.rotation,
            centre: self.centre + self.velocity * dt,
            ..*self
        }
    }

    /// The Jacobian of [`State::predicted`] on the tangents.
    pub fn prediction_jacobian(&self, dt: f64) -> Matrix12 {
        let turn = self.angular_velocity * dt;
        let mut f = Matrix12::identity();
        f.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&matrix_from_rvec(&turn));
        f.fixed_view_mut::<3, 3>(0, 6)
            .copy_from(&(left_jacobian(&turn) * dt));
        f.fixed_view_mut::<3, 3>(3, 9)
            .copy_from(&(Matrix3::identity() * dt));
        f
    }
}

/// The covariance the process adds over `dt`.
pub fn process_covariance(noise: &ProcessNoise, dt: f64) -> Matrix12 {
    let mut q = Matrix12::zeros();
    for (offset, s) in [(0, noise.angular), (3, noise.position)] {
        let s2 = s * s;
        for i in 0..3 {
            let (p, v) = (offset + i, offset + 6 + i);
            q[(p, p)] = s2 * dt * dt * dt / 3.0;
            q[(p, v)] = s2 * dt * dt / 2.0;
            q[(v, p)] = s2 * dt * dt / 2.0;
            q[(v, v)] = s2 * dt;
        }
    }
    q
}

/// The whitened residuals between states `a` and `b` a time `dt > 0` apart, and their Jacobians in `a`'s and
/// `b`'s tangents: `z = L^-1 e` with `L L^T` the covariance of [`process_covariance`] (per axis,
/// `z_p = e_p / (q sqrt(dt^3 / 3))` and `z_v = (e_v - 1.5 e_p / dt) / (q sqrt(dt / 4))`).
pub fn transition(
    a: &State,
    b: &State,
    dt: f64,
    noise: &ProcessNoise,
) -> (Tangent, Matrix12, Matrix12) {
    let turn = b.rotation * a.rotation.transpose();
    let phi = rvec_from_matrix(&turn);
    let j = inverse_left_jacobian(&phi);
    let mut e = Tangent::zeros();
    e.fixed_rows_mut::<3>(0)
        .copy_from(&(phi - a.angular_velocity * dt));
    e.fixed_rows_mut::<3>(3)
        .copy_from(&(b.centre - a.centre - a.velocity * dt));
    e.fixed_rows_mut::<3>(6)
        .copy_from(&(b.angular_velocity - a.angular_velocity));
    e.fixed_rows_mut::<3>(9)
        .copy_from(&(b.velocity - a.velocity));
    let i3 = Matrix3::identity();
    let mut ja = -Matrix12::identity();
    ja.fixed_view_mut::<3, 3>(0, 0).copy_from(&(-j * turn));
    ja.fixed_view_mut::<3, 3>(0, 6).copy_from(&(-i3 * dt));
    ja.fixed_view_mut::<3, 3>(3, 9).copy_from(&(-i3 * dt));
    let mut jb = Matrix12::identity();
    jb.fixed_view_mut::<3, 3>(0, 0).copy_from(&j);
    whiten(&mut e, noise, dt);
    whiten_rows(&mut ja, noise, dt);
    whiten_rows(&mut jb, noise, dt);
    (e, ja, jb)
}

/// The per-axis factors `(pp, vp, vv)` of `L^-1` (`z_p = pp e_p`, `z_v = vp e_p + vv e_v`) of the rotation and the
/// position groups.
fn whitening_factors(noise: &ProcessNoise, dt: f64) -> [(usize, f64, f64, f64); 2] {
    [(0, noise.angular), (3, noise.position)].map(|(offset, s)| {
        let (pp, vv) = (
            1.0 / (s * (dt * dt * dt / 3.0).sqrt()),
            1.0 / (s * (dt / 4.0).sqrt()),
        );
        (offset, pp, -1.5 / dt * vv, vv)
    })
}

/// `L^-1 e` in place.
fn whiten(e: &mut Tangent, noise: &ProcessNoise, dt: f64) {
    for (offset, pp, vp, vv) in whitening_factors(noise, dt) {
        for i in offset..offset + 3 {
            let (p, v) = (e[i], e[i + 6]);
            e[i] = pp * p;
            e[i + 6] = vp * p + vv * v;
        }
    }
}

/// `L^-1 J` in place.
fn whiten_rows(j: &mut Matrix12, noise: &ProcessNoise, dt: f64) {
    for (offset, pp, vp, vv) in whitening_factors(noise, dt) {
        for i in offset..offset + 3 {
            for c in 0..12 {
                let (p, v) = (j[(i, c)], j[(i + 6, c)]);
                j[(i, c)] = pp * p;
                j[(i + 6, c)] = vp * p + vv * v;
            }
        }
    }
}

/// `L^-1` of [`transition`] as a matrix.
#[cfg(test)]
fn whitening(noise: &ProcessNoise, dt: f64) -> Matrix12 {
    let mut w = Matrix12::identity();
    whiten_rows(&mut w, noise, dt);
    w
}

/// The tangent's coordinates of the rotation group `(dtheta, dw)` and of the position group `(dC, dv)`: the
/// transition's residuals and Jacobians never mix them.
const GROUPS: [[usize; 6]; 2] = [[0, 1, 2, 6, 7, 8], [3, 4, 5, 9, 10, 11]];

/// `a^T b` for two of the transition's Jacobians, by group (6 x 6 products instead of one 12 x 12).
pub fn grouped_gram(a: &Matrix12, b: &Matrix12) -> Matrix12 {
    let mut out = Matrix12::zeros();
    for g in &GROUPS {
        let pick = |m: &Matrix12| Matrix6::from_fn(|r, c| m[(g[r], g[c])]);
        let product = pick(a).transpose() * pick(b);
        for (r, &gr) in g.iter().enumerate() {
            for (c, &gc) in g.iter().enumerate() {
                out[(gr, gc)] = product[(r, c)];
            }
        }
    }
    out
}

/// `J^T J` and `J^T r` of a pose's residuals in the refinement's `(w, t)` taken to the state's `(dtheta, dC)`:
/// `t = -R C`, so `dt = -[t]x w - R dC`.
pub fn normal_in_state(
    pose: &Pose,
    normal: &Matrix6<f64>,
    gradient: &Vector6<f64>,
) -> (Matrix6<f64>, Vector6<f64>) {
    let m = to_rotation_translation(pose);
    (m.transpose() * normal * m, m.transpose() * gradient)
}

/// The map `(dtheta, dC) -> (w, dt)` at `pose`.
pub fn to_rotation_translation(pose: &Pose) -> Matrix6<f64> {
    let mut m = Matrix6::identity();
    m.fixed_view_mut::<3, 3>(3, 0)
        .copy_from(&(-pose.translation.cross_matrix()));
    m.fixed_view_mut::<3, 3>(3, 3).copy_from(&(-pose.rotation));
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state() -> State {
        State {
            rotation: matrix_from_rvec(&Vector3::new(0.4, -0.2, 1.1)),
            centre: Vector3::new(0.3, -1.0, -5.0),
            angular_velocity: Vector3::new(0.02, -0.05, 0.01),
            velocity: Vector3::new(0.1, 0.0, -0.04),
        }
    }

    fn tangent(seed: f64) -> Tangent {
        Tangent::from_fn(|i, _| ((i as f64 + 1.0) * seed).sin() * 1e-6)
    }

    #[test]
    fn the_transition_jacobians_are_those_of_its_residuals() {
        let a = state();
        let b = a.predicted(2.0).moved(&(tangent(0.7) * 1e4));
        let noise = ProcessNoise {
            angular: 0.01,
            position: 0.05,
        };
        let (z, ja, jb) = transition(&a, &b, 2.0, &noise);
        let (da, db) = (tangent(1.3), tangent(2.1));
        let (moved, _, _) = transition(&a.moved(&da), &b.moved(&db), 2.0, &noise);
        let linear = z + ja * da + jb * db;
        // second order in steps of 1e-6, the whitening scaling the residuals by about 1e2
        assert!(
            (moved - linear).norm() < 1e-4 * (da.norm() + db.norm()),
            "{} {}",
            (moved - linear).norm(),
            da.norm()
        );
        // the exact prediction has no position residual
        let (z0, _, _) = transition(&a, &a.predicted(2.0), 2.0, &noise);
        assert!(z0.norm() < 1e-12, "{z0}");
    }

    #[test]
    fn the_grouped_products_equal_the_full_ones() {
        let a = state();
        let b = a.predicted(1.0).moved(&(tangent(0.4) * 1e4));
        let noise = ProcessNoise {
            angular: 0.02,
            position: 0.1,
        };
        let (_, ja, jb) = transition(&a, &b, 1.0, &noise);
        for (x, y) in [(&ja, &ja), (&jb, &jb), (&ja, &jb)] {
            let full = x.transpose() * y;
            assert!((grouped_gram(x, y) - full).norm() <= 1e-12 * full.norm());
        }
    }

    #[test]
    fn the_whitening_inverts_the_process_covariance() {
        let noise = ProcessNoise {
            angular: 0.02,
            position: 0.3,
        };
        for dt in [0.5, 1.0, 3.0] {
            let w = whitening(&noise, dt);
            let q = process_covariance(&noise, dt);
            assert!((w * q * w.transpose() - Matrix12::identity()).norm() < 1e-10);
        }
    }

    #[test]
    fn the_prediction_jacobian_is_that_of_the_prediction() {
        let a = state();
        let d = tangent(0.9);
        let (moved, _) = a.moved(&d).predicted(1.5).difference(&a.predicted(1.5));
        let linear = a.prediction_jacobian(1.5) * d;
        assert!(
            (moved - linear).norm() < 1e-6 * d.norm(),
            "{} {}",
            (moved - linear).norm(),
            d.norm()
        );
    }

    #[test]
    fn the_state_parametrization_matches_the_poses() {
        let a = state();
        let pose = a.pose();
        assert!((pose.center() - a.centre).norm() < 1e-12);
        let d = tangent(0.3);
        let m = to_rotation_translation(&pose);
        let wt = m * d.fixed_rows::<6>(0);
        let moved = a.moved(&d).pose();
        let step = Vector6::new(wt[0], wt[1], wt[2], wt[3], wt[4], wt[5]);
        let by_step = crate::refine::lm::apply_step(&pose, &step);
        assert!((moved.translation - by_step.translation).norm() < 1e-11);
        assert!((moved.rotation - by_step.rotation).norm() < 1e-12);
    }
}
