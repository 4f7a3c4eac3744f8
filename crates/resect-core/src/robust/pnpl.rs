//! Absolute pose from points and lines for the RANSAC loop ([`super::ransac::Estimator`]), as PoseLib's
//! `estimate_absolute_pose_pnpl` (V. Larsson et al., PoseLib, github.com/PoseLib/PoseLib): a minimal sample is
//! three features, and its composition picks the solver: three points Lambda Twist P3P
//! ([`crate::pnp::p3p::p3p`]), two points and a line [`crate::pnp::p2p1ll`], a point and two lines
//! [`crate::pnp::p1p2ll`], three lines [`crate::pnp::p3ll`] (the last three on three quadrics, E3Q3).
//!
//! The data are the points, then the lines. A point's error is its reprojection error (pixels, through a camera)
//! or the angle between its bearing and the transformed point (radians); a line's is the larger of its two plane
//! residuals ([`crate::refine::lines`]), so that a line is an inlier when both its ends are. The local
//! optimization is Levenberg-Marquardt on the joint objective of the inliers.

use super::estimators::degenerate_points;
use super::ransac::Estimator;
use crate::camera::CameraModel;
use crate::pnp::{p1p2ll::p1p2ll, p2p1ll::p2p1ll, p3ll::p3ll, p3p::p3p};
use crate::pose::Pose;
use crate::refine::lines::{line_residual, refine_points_and_lines, LineObservation};
use crate::refine::{LmOptions, Loss, Observations};
use nalgebra::{Vector2, Vector3};

type V3 = Vector3<f64>;

/// The Levenberg-Marquardt options of a local optimization (the loop refits again on the final inliers).
fn lo_options() -> LmOptions {
    LmOptions {
        max_iterations: 10,
        ..LmOptions::default()
    }
}

/// The poses of a minimal sample of three features (indices below `points.len()` are points, the others lines
/// offset by it), by the solver its composition calls for; none for a degenerate sample.
pub fn minimal_poses(
    points: &[V3],
    bearings: &[V3],
    lines: &[LineObservation],
    sample: &[usize; 3],
) -> Vec<Pose> {
    let np = points.len();
    let (mut p, mut l) = (Vec::with_capacity(3), Vec::with_capacity(3));
    for &i in sample {
        match i < np {
            true => p.push(i),
            false => l.push(&lines[i - np]),
        }
    }
    let direction = |line: &LineObservation| line.points[1] - line.points[0];
    match (p.as_slice(), l.as_slice()) {
        ([a, b, c], []) => {
            let x = [points[*a], points[*b], points[*c]];
            match degenerate_points(&x) {
                true => Vec::new(),
                false => p3p(&x, &[bearings[*a], bearings[*b], bearings[*c]])
                    .iter()
                    .copied()
                    .collect(),
            }
        }
        ([a, b], [m]) => p2p1ll(
            &[bearings[*a], bearings[*b]],
            &[points[*a], points[*b]],
            &m.normal,
            &m.points[0],
            &direction(m),
        ),
        ([a], [m, k]) => p1p2ll(
            &bearings[*a],
            &points[*a],
            &[m.normal, k.normal],
            &[m.points[0], k.points[0]],
            &[direction(m), direction(k)],
        ),
        ([], [m, k, j]) => p3ll(
            &[m.normal, k.normal, j.normal],
            &[m.points[0], k.points[0], j.points[0]],
            &[direction(m), direction(k), direction(j)],
        ),
        _ => Vec::new(),
    }
}

/// Central absolute pose from points and lines.
pub struct PointsAndLinesPose<'a> {
    points: &'a [V3],
    /// Unit bearings of the points.
    bearings: &'a [V3],
    /// The camera and the points' pixels, when the errors are in pixels.
    pixels: Option<(&'a dyn CameraModel, &'a [Vector2<f64>])>,
    lines: &'a [LineObservation],
}

impl<'a> PointsAndLinesPose<'a> {
    /// An estimator on `points[i]` seen along the unit `bearings[i]` (and at `pixels[i]` through the camera,
    /// when given: errors in pixels, the lines built by [`LineObservation::from_camera`]) and on `lines`.
    pub fn new(
        points: &'a [V3],
        bearings: &'a [V3],
        pixels: Option<(&'a dyn CameraModel, &'a [Vector2<f64>])>,
        lines: &'a [LineObservation],
    ) -> Self {
        Self {
            points,
            bearings,
            pixels,
            lines,
        }
    }

    /// The features of `indices`: the points' world points, bearings and pixels, and the lines.
    pub fn subset(
        &self,
        indices: &[usize],
    ) -> (Vec<V3>, Vec<V3>, Vec<Vector2<f64>>, Vec<LineObservation>) {
        let np = self.points.len();
        let (mut x, mut b, mut px, mut l) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for &i in indices {
            if i < np {
                x.push(self.points[i]);
                b.push(self.bearings[i]);
                if let Some((_, pixels)) = self.pixels {
                    px.push(pixels[i]);
                }
            } else {
                l.push(self.lines[i - np]);
            }
        }
        (x, b, px, l)
    }

    fn refine(&self, model: &Pose, inliers: &[usize]) -> Option<Pose> {
        let (x, b, px, l) = self.subset(inliers);
        let observations = match self.pixels {
            Some((camera, _)) => Observations::Pixels(&px, camera),
            None => Observations::Bearings(&b),
        };
        let r = refine_points_and_lines(model, &x, observations, &l, Loss::Squared, &lo_options());
        (r.cost.is_finite() && r.pose.is_finite()).then_some(r.pose)
    }
}

impl Estimator for PointsAndLinesPose<'_> {
    type Model = Pose;

    fn num_data(&self) -> usize {
        self.points.len() + self.lines.len()
    }

    fn sample_size(&self) -> usize {
        3
    }

    fn minimal_solve(&self, sample: &[usize], models: &mut Vec<Pose>) {
        let sample = [sample[0], sample[1], sample[2]];
        models.extend(minimal_poses(
            self.points,
            self.bearings,
            self.lines,
            &sample,
        ));
    }

    fn residual(&self, model: &Pose, i: usize) -> f64 {
        let np = self.points.len();
        if i >= np {
            let line = &self.lines[i - np];
            if !line.in_front(model) {
                return f64::INFINITY;
            }
            let (r, _) = line_residual(model, line);
            return r.x.powi(2).max(r.y.powi(2));
        }
        let p = model.transform(&self.points[i]);
        match self.pixels {
            Some((camera, pixels)) => match camera.project(&p) {
                Some(px) if self.bearings[i].dot(&p) > 0.0 => (px - pixels[i]).norm_squared(),
                _ => f64::INFINITY,
            },
            None => {
                let b = &self.bearings[i];
                b.cross(&p).norm().atan2(b.dot(&p)).powi(2)
            }
        }
    }

    fn local_optimize(&self, model: &Pose, inliers: &[usize]) -> Option<Pose> {
        self.refine(model, inliers)
    }
}
