//! Refinement of a generalized pose with the world's scale: a similarity `X -> s R X + t` moving world points
//! onto the rays of a device, on the angular error of each ray, through the one Levenberg-Marquardt loop of
//! [`super::lm`] (the problem of aligning a map with an unknown scale to a calibrated rig; its minimal case is
//! [`crate::gpnp::gp4ps`]).
//!
//! The state moves by `R <- exp([w]x) R`, `t <- t + dt`, `log s <- log s + dl`. With `d = s R X + t - c` and the
//! angular residual `r(d)` of [`super::rays::ray_residual`], the Jacobian of `d` is `[-[s R X]x, I, s R X]`: the
//! pose's columns are those of a pose whose "rotation" is `s R`, and the scale's column is the translation block
//! applied to `s R X`.

use super::lm::{apply_step, minimize, newton_polish, Linearization, LmOptions, Manifold, Minimum};
use super::rays::{ray_residual, Objective};
use crate::camera::Rays;
use crate::pose::Pose;
use nalgebra::{SMatrix, SVector, Vector2, Vector3, Vector6};

type V3 = Vector3<f64>;

/// A pose with the world's scale: the device sees `scale * R X + t`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Similarity {
    /// Rotation and translation world -> device.
    pub pose: Pose,
    /// `log s` of the world's scale `s`.
    pub log_scale: f64,
}

impl Similarity {
    /// The world's scale `s`.
    pub fn scale(&self) -> f64 {
        self.log_scale.exp()
    }

    /// The map `X -> s R X + t` as a pose whose rotation block is `s R` (what the angular objectives read).
    pub fn scaled_pose(&self) -> Pose {
        Pose::new(self.pose.rotation * self.scale(), self.pose.translation)
    }
}

impl Manifold<7> for Similarity {
    fn stepped(&self, step: &SVector<f64, 7>) -> Self {
        let pose_step = Vector6::from_fn(|i, _| step[i]);
        Self {
            pose: apply_step(&self.pose, &pose_step),
            log_scale: self.log_scale + step[6],
        }
    }

    fn size(&self) -> f64 {
        self.pose.translation.norm() + self.log_scale.abs()
    }
}

/// The angular residual of point `i` on its ray and its Jacobian in `(w, dt, dl)`; `None` for a point behind
/// its ray.
pub fn scaled_residual(
    state: &Similarity,
    points: &[V3],
    rays: &Rays,
    i: usize,
) -> (Vector2<f64>, Option<SMatrix<f64, 2, 7>>) {
    let scaled = state.scaled_pose();
    let (r, j) = ray_residual(
        Objective::Angular,
        &scaled,
        &points[i],
        &rays.origins[i],
        &rays.directions[i],
    );
    let j = j.map(|j6| {
        let srx = scaled.rotation * points[i];
        let scale_column = j6.fixed_view::<2, 3>(0, 3) * srx;
        let mut j7 = SMatrix::<f64, 2, 7>::zeros();
        j7.fixed_view_mut::<2, 6>(0, 0).copy_from(&j6);
        j7.set_column(6, &scale_column);
        j7
    });
    (r, j)
}

/// The cost `0.5 sum |r_i|^2`, `J^T J` and `J^T r` over every point at `state`.
pub(crate) fn linearize_scaled(state: &Similarity, points: &[V3], rays: &Rays) -> Linearization<7> {
    let mut at = Linearization {
        cost: 0.0,
        normal: SMatrix::<f64, 7, 7>::zeros(),
        gradient: SVector::<f64, 7>::zeros(),
        complete: true,
    };
    for i in 0..points.len() {
        let (r, j) = scaled_residual(state, points, rays, i);
        at.cost += 0.5 * r.norm_squared();
        match j {
            Some(j) => {
                at.normal += j.transpose() * j;
                at.gradient += j.transpose() * r;
            }
            None => at.complete = false,
        }
    }
    at
}

/// Where [`refine_scaled`] stopped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScaledMinimum {
    /// The similarity reached.
    pub state: Similarity,
    /// `0.5 sum |r_i|^2` there (radians squared).
    pub cost: f64,
    /// Steps solved.
    pub iterations: usize,
    /// Whether it converged.
    pub converged: bool,
    /// `J^T J` there in `(w, dt, dl)`; `None` when a point is behind its ray.
    pub information: Option<SMatrix<f64, 7, 7>>,
}

/// Newton steps that take a converged similarity on to its minimum, to rounding (so that the answer does not
/// depend on where the damped loop stopped).
const POLISH_STEPS: usize = 3;

/// Levenberg-Marquardt on the angular error from `start`, a converged result polished by up to
/// [`POLISH_STEPS`] Newton steps; `None` when the cost at the start is not finite.
pub fn refine_scaled(
    start: Similarity,
    points: &[V3],
    rays: &Rays,
    options: &LmOptions,
) -> Option<ScaledMinimum> {
    let linearize = |s: &Similarity| linearize_scaled(s, points, rays);
    let Minimum {
        pose: mut state,
        iterations,
        termination,
        mut at,
        ..
    } = minimize(start, options, true, false, linearize, |s: &Similarity| {
        linearize(s).cost
    })?;
    let converged = termination.is_converged();
    if converged {
        if let Some(polished) = newton_polish(state, POLISH_STEPS, linearize) {
            let polished_at = linearize(&polished.pose);
            if polished_at.cost <= at.cost * (1.0 + 1e-12) {
                (state, at) = (polished.pose, polished_at);
            }
        }
    }
    Some(ScaledMinimum {
        state,
        cost: at.cost,
        iterations,
        converged,
        information: at.complete.then_some(at.normal),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pose::matrix_from_rvec;
    use crate::rng::Rng;

    fn scene(rng: &mut Rng, truth: &Similarity) -> (Vec<V3>, Rays) {
        let points: Vec<V3> = (0..12)
            .map(|_| {
                V3::new(
                    rng.uniform_in(-2.0, 2.0),
                    rng.uniform_in(-2.0, 2.0),
                    rng.uniform_in(4.0, 8.0),
                )
            })
            .collect();
        let origins: Vec<V3> = (0..12)
            .map(|_| V3::new(rng.uniform_in(-1.0, 1.0), rng.uniform_in(-1.0, 1.0), 0.0))
            .collect();
        let scaled = truth.scaled_pose();
        let directions = points
            .iter()
            .zip(&origins)
            .map(|(x, c)| (scaled.transform(x) - c).normalize())
            .collect();
        (
            points,
            Rays {
                origins,
                directions,
            },
        )
    }

    #[test]
    fn the_jacobian_matches_central_differences() {
        let mut rng = Rng::new(3);
        let state = Similarity {
            pose: Pose::new(
                matrix_from_rvec(&V3::new(0.1, -0.2, 0.05)),
                V3::new(0.2, 0.1, -0.3),
            ),
            log_scale: 0.3,
        };
        let (points, rays) = scene(&mut rng, &state);
        let moved = Similarity {
            log_scale: 0.31,
            pose: Pose::new(
                matrix_from_rvec(&V3::new(0.0, 0.01, 0.0)) * state.pose.rotation,
                state.pose.translation + V3::new(0.01, 0.0, 0.02),
            ),
        };
        let (_, j) = scaled_residual(&moved, &points, &rays, 5);
        let j = j.unwrap();
        let h = 1e-7;
        for k in 0..7 {
            let mut step = SVector::<f64, 7>::zeros();
            step[k] = h;
            let plus = scaled_residual(&moved.stepped(&step), &points, &rays, 5).0;
            let minus = scaled_residual(&moved.stepped(&(-step)), &points, &rays, 5).0;
            let numeric = (plus - minus) / (2.0 * h);
            assert!(
                (numeric - j.column(k)).norm() < 1e-6,
                "column {k}: {numeric} against {}",
                j.column(k)
            );
        }
    }

    #[test]
    fn refinement_recovers_pose_and_scale_from_a_perturbed_start() {
        let mut rng = Rng::new(11);
        let truth = Similarity {
            pose: Pose::new(
                matrix_from_rvec(&V3::new(0.3, 0.1, -0.2)),
                V3::new(-0.4, 0.2, 1.0),
            ),
            log_scale: (0.4_f64).ln(),
        };
        let (points, rays) = scene(&mut rng, &truth);
        let start = Similarity {
            pose: Pose::new(
                matrix_from_rvec(&V3::new(0.02, -0.03, 0.01)) * truth.pose.rotation,
                truth.pose.translation + V3::new(0.05, -0.05, 0.1),
            ),
            log_scale: truth.log_scale + 0.1,
        };
        let m = refine_scaled(start, &points, &rays, &LmOptions::default()).unwrap();
        assert!(m.converged);
        assert!((m.state.scale() - truth.scale()).abs() < 1e-9 * truth.scale());
        assert!((m.state.pose.rotation - truth.pose.rotation).norm() < 1e-9);
        assert!((m.state.pose.translation - truth.pose.translation).norm() < 1e-9);
        assert!(m.information.is_some());
    }
}
