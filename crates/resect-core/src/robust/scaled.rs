//! The RANSAC estimator of the generalized pose with the world's scale unknown: samples of four points on rays
//! through gP4Ps ([`crate::gpnp::gp4ps`]; Lee, Li, Pollefeys & Fraundorfer's minimal problem on Kukelova, Heller
//! & Fitzgibbon's intersection of three quadrics), the residual the angle between the ray and the direction from
//! its origin to the point moved by the similarity, refits by the angular Levenberg-Marquardt with the scale
//! ([`crate::refine::similarity`]).

use super::estimators::{angle, degenerate_points, lo_options, same_point};
use super::ransac::Estimator;
use crate::camera::Rays;
use crate::gpnp::gp4ps::gp4ps;
use crate::refine::similarity::{refine_scaled, Similarity};
use crate::refine::LmOptions;
use nalgebra::Vector3;

type V3 = Vector3<f64>;

/// Generalized absolute pose with the world's scale: world points and rays of a device (unit directions).
pub struct ScaledGeneralizedPose<'a> {
    points: &'a [V3],
    rays: &'a Rays,
}

impl<'a> ScaledGeneralizedPose<'a> {
    /// An estimator on `points[i]` seen along ray `i` of `rays` (same length, unit directions).
    pub fn new(points: &'a [V3], rays: &'a Rays) -> Self {
        Self { points, rays }
    }

    fn refine(
        &self,
        model: &Similarity,
        inliers: &[usize],
        lm: &LmOptions,
    ) -> Option<(Similarity, bool)> {
        let pts: Vec<V3> = inliers.iter().map(|&i| self.points[i]).collect();
        let sub = Rays {
            origins: inliers.iter().map(|&i| self.rays.origins[i]).collect(),
            directions: inliers.iter().map(|&i| self.rays.directions[i]).collect(),
        };
        let m = refine_scaled(*model, &pts, &sub, lm)?;
        let finite =
            m.state.pose.is_finite() && m.state.log_scale.is_finite() && m.cost.is_finite();
        finite.then_some((m.state, m.converged))
    }
}

impl Estimator for ScaledGeneralizedPose<'_> {
    type Model = Similarity;

    fn num_data(&self) -> usize {
        self.points.len()
    }

    fn sample_size(&self) -> usize {
        4
    }

    fn minimal_solve(&self, s: &[usize], models: &mut Vec<Similarity>) {
        let p = [s[0], s[1], s[2], s[3]].map(|i| self.points[i]);
        if degenerate_points(&[p[0], p[1], p[2]]) && degenerate_points(&[p[1], p[2], p[3]]) {
            return;
        }
        let c = [s[0], s[1], s[2], s[3]].map(|i| self.rays.origins[i]);
        let v = [s[0], s[1], s[2], s[3]].map(|i| self.rays.directions[i]);
        models.extend(gp4ps(&p, &c, &v).into_iter().map(|f| Similarity {
            pose: f.pose,
            log_scale: f.scale.ln(),
        }));
    }

    fn same_position(&self, a: usize, b: usize) -> bool {
        same_point(&self.points[a], &self.points[b])
    }

    fn residual(&self, model: &Similarity, i: usize) -> f64 {
        let d = model.scaled_pose().transform(&self.points[i]) - self.rays.origins[i];
        angle(&d, &self.rays.directions[i]).powi(2)
    }

    fn local_optimize(&self, model: &Similarity, inliers: &[usize]) -> Option<Similarity> {
        self.refine(model, inliers, &lo_options()).map(|r| r.0)
    }

    fn final_refit(&self, model: &Similarity, inliers: &[usize]) -> Option<(Similarity, bool)> {
        self.refine(model, inliers, &LmOptions::default())
    }
}
