//! One frame of a sequence: its correspondences (the inliers, when RANSAC ran), its local minima as single-frame
//! candidates, its residuals at a pose of the sequence, and the report of the pose the sequence gives it.

use super::motion::normal_in_state;
use super::SequenceOptions;
use crate::camera::{Camera, CameraModel, Rays};
use crate::error::Result;
use crate::estimate::precision::PosePrecision;
use crate::estimate::verdict::{
    attitude_pinned, fit_verdict, state_warnings, with_precision_stats, ResidualUnits,
};
use crate::estimate::{
    ransac_gpnp, ransac_pnp, solve_gpnp, solve_pnp_all, GpnpMethod, GpnpOptions, Method, Solution,
};
use crate::geometry::frame::Frame;
use crate::geometry::unit_direction;
use crate::pose::Pose;
use crate::refine::frame_change::normal_to_original;
use crate::refine::rays::{angular_errors, normalized_rays, AngularRays};
use crate::refine::{
    bearing_residual, linearize_observations, reported_residuals, reprojection_error, Observations,
    Termination,
};
use crate::report::{Stat, Stats};
use nalgebra::{Matrix6, Vector2, Vector3, Vector6};

type V3 = Vector3<f64>;

/// The observations of one frame: the world points it sees and how it sees them.
#[derive(Clone, Copy)]
pub struct FrameInput<'a> {
    /// The world points seen in the frame.
    pub object_points: &'a [V3],
    /// Their observations.
    pub observed: Observed<'a>,
    /// The time of the frame (any unit; the process noise is per this unit).
    pub time: f64,
}

/// How a frame observes its points.
#[derive(Clone, Copy)]
pub enum Observed<'a> {
    /// A central camera, as [`solve_pnp`](crate::estimate::solve_pnp) takes it: the directions in the camera
    /// frame (any positive length) and, through a camera, the pixels (the residuals are then pixels).
    Central {
        /// The directions.
        bearings: &'a [V3],
        /// The camera and the pixels.
        camera: Option<(&'a Camera, &'a [Vector2<f64>])>,
    },
    /// The rays of a generalized device, as [`solve_gpnp`] takes them (the residuals are angles).
    Rays(&'a Rays),
}

/// A frame's observations as the sequence keeps them (the inliers only after RANSAC).
enum Kept {
    Pixels(Camera, Vec<Vector2<f64>>),
    Bearings(Vec<V3>),
    /// The rays and the same in the sequence's normalized frame.
    Rays(Rays, Rays),
}

/// A local minimum of one frame alone, in the sequence's normalized frame.
#[derive(Debug, Clone, Copy)]
pub struct Candidate {
    /// The pose (normalized frame).
    pub pose: Pose,
    /// Its cost `0.5 sum r^2` (units of the residuals).
    pub cost: f64,
    /// `J^T J` in the state's `(dtheta, dC)` (unit noise).
    pub normal: Matrix6<f64>,
    /// Its inverse, regularized where the minimum is flat: the covariance at unit noise.
    pub cofactor: Matrix6<f64>,
}

/// A frame the sequence solves: what it observes (the inliers only after RANSAC) and its candidates.
pub struct FrameProblem {
    /// Position of the frame in the input.
    pub index: usize,
    /// Its time.
    pub time: f64,
    kept: Kept,
    points: Vec<V3>,
    normalized: Vec<V3>,
    inliers: Option<Vec<bool>>,
    /// The poses of the frame's own minima, best first.
    pub own: Vec<Pose>,
    /// Whether the frame's own best pose is ambiguous (another minimum the noise explains, or its attitude not
    /// pinned down).
    pub own_ambiguous: bool,
    /// The same minima in the sequence's normalized frame, with their fits.
    pub candidates: Vec<Candidate>,
}

impl FrameProblem {
    /// The frame's correspondences (RANSAC's inliers when `options.ransac` is set) and its minima.
    pub fn new(
        index: usize,
        input: &FrameInput<'_>,
        options: &SequenceOptions,
        frame: &Frame,
    ) -> Result<Self> {
        let keep: Option<Vec<bool>> = match (&options.ransac, input.observed) {
            (None, _) => None,
            (Some(ransac), Observed::Central { bearings, camera }) => {
                let camera = camera.map(|(c, px)| (c as &dyn CameraModel, px));
                Some(ransac_pnp(input.object_points, bearings, camera, ransac)?.inliers)
            }
            (Some(ransac), Observed::Rays(rays)) => {
                Some(ransac_gpnp(input.object_points, rays, ransac)?.inliers)
            }
        };
        let rows: Vec<usize> = (0..input.object_points.len())
            .filter(|i| keep.as_ref().is_none_or(|k| k[*i]))
            .collect();
        let points: Vec<V3> = rows.iter().map(|&i| input.object_points[i]).collect();
        let (kept, own, own_ambiguous) = match input.observed {
            Observed::Central { bearings, camera } => {
                let bearings: Vec<V3> = rows.iter().map(|&i| bearings[i]).collect();
                let pixels: Option<(Camera, Vec<Vector2<f64>>)> =
                    camera.map(|(c, px)| (*c, rows.iter().map(|&i| px[i]).collect()));
                let solutions = solve_pnp_all(
                    &points,
                    &bearings,
                    Method::Auto,
                    &options.solve,
                    pixels
                        .as_ref()
                        .map(|(c, px)| (c as &dyn CameraModel, px.as_slice())),
                )?;
                let ambiguous = solutions[0].ambiguous;
                let own = solutions.iter().map(|s| s.pose).collect();
                let kept = match pixels {
                    Some((c, px)) => Kept::Pixels(c, px),
                    None => Kept::Bearings(
                        bearings
                            .iter()
                            .map(|b| unit_direction(b).unwrap_or(*b))
                            .collect(),
                    ),
                };
                (kept, own, ambiguous)
            }
            Observed::Rays(rays) => {
                let rays = Rays {
                    origins: rows.iter().map(|&i| rays.origins[i]).collect(),
                    directions: rows.iter().map(|&i| rays.directions[i]).collect(),
                };
                let gpnp = GpnpOptions {
                    noise_sigma: options.solve.noise_sigma,
                    ..GpnpOptions::default()
                };
                let solutions = solve_gpnp(&points, &rays, GpnpMethod::Auto, &gpnp)?;
                let own = solutions.iter().map(|s| s.pose).collect();
                let normalized = normalized_rays(frame, &rays);
                (Kept::Rays(rays, normalized), own, false)
            }
        };
        let mut problem = Self {
            index,
            time: input.time,
            kept,
            normalized: frame.apply_all(&points),
            points,
            inliers: keep,
            own,
            own_ambiguous,
            candidates: Vec::new(),
        };
        problem.candidates = problem
            .own
            .iter()
            .filter_map(|p| {
                let pose = frame.pose_to_normalized(p);
                let (cost, normal, _) = problem.linearized(&pose)?;
                let cofactor = super::regularized_cofactor(&normal);
                Some(Candidate {
                    pose,
                    cost,
                    normal,
                    cofactor,
                })
            })
            .collect();
        Ok(problem)
    }

    /// The number of correspondences used.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether the frame has no correspondence.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Whether the residuals are pixels (else angles: tangent units of bearings or rays).
    pub fn is_pixels(&self) -> bool {
        matches!(self.kept, Kept::Pixels(..))
    }

    /// The cost, `J^T J` and `J^T r` at `pose` (normalized frame) in the state's `(dtheta, dC)`; `None` when a
    /// point has no Jacobian there (behind the camera, outside the model's domain).
    pub fn linearized(&self, pose: &Pose) -> Option<(f64, Matrix6<f64>, Vector6<f64>)> {
        let l = match &self.kept {
            Kept::Pixels(camera, pixels) => linearize_observations(
                pose,
                &self.normalized,
                Observations::Pixels(pixels, camera),
            )?,
            Kept::Bearings(unit) => {
                linearize_observations(pose, &self.normalized, Observations::Bearings(unit))?
            }
            Kept::Rays(_, normalized) => {
                AngularRays::new(&self.normalized, normalized).linearize(pose)
            }
        };
        if !l.complete || !l.cost.is_finite() {
            return None;
        }
        let (normal, gradient) = normal_in_state(pose, &l.normal, &l.gradient);
        Some((l.cost, normal, gradient))
    }

    /// The cost at `pose` (normalized frame); infinite where a point is not imaged.
    pub fn cost(&self, pose: &Pose) -> f64 {
        self.linearized(pose).map_or(f64::INFINITY, |l| l.0)
    }

    /// The residual norm of every point at `pose` (original frame).
    fn residual_norms(&self, pose: &Pose) -> Vec<f64> {
        let points = &self.points;
        match &self.kept {
            Kept::Pixels(c, px) => (0..points.len())
                .map(|i| reprojection_error(pose, &points[i], &px[i], c).norm())
                .collect(),
            Kept::Bearings(unit) => (0..points.len())
                .map(|i| bearing_residual(pose, &points[i], &unit[i]).0.norm())
                .collect(),
            Kept::Rays(rays, _) => angular_errors(pose, points, rays),
        }
    }

    /// The report of the pose the sequence gives this frame: `pose` and `covariance` (of `(dtheta, dC)`, at the
    /// noise `sigma`) in the normalized frame.
    pub fn report(&self, found: &Found<'_>, frame: &Frame, options: &SequenceOptions) -> Solution {
        let pose = frame.pose_to_original(&found.pose);
        let (residuals, rms, termination) =
            reported_residuals(self.residual_norms(&pose), found.termination);
        let cost = 0.5
            * residuals
                .iter()
                .filter(|r| r.is_finite())
                .map(|r| r * r)
                .sum::<f64>();
        let precision = precision_of(found, frame, cost, self.len());
        let sigma = found.sigma;
        let pinned = attitude_pinned(precision.as_ref(), sigma, options.solve.ambiguity_angle_deg);
        let ambiguous = found.undecided || !pinned;
        let units = match self.kept {
            Kept::Pixels(..) => ResidualUnits::Pixels,
            Kept::Bearings(_) => ResidualUnits::Bearings,
            Kept::Rays(..) => ResidualUnits::Rays,
        };
        let (fit_ok, mut warnings) = fit_verdict(&residuals, sigma, 0, units);
        let converged = termination.is_converged();
        let why = (!converged).then(|| termination.describe());
        warnings.extend(state_warnings(why, ambiguous));
        if found.undecided {
            warnings.push(format!(
                "the sequence cannot choose between this frame's minima yet: the next best fits the motion \
                 within {:.2} (half a chi-square of 1 degree of freedom at {})",
                found.gap, options.ambiguity_significance
            ));
        }
        let mut stats: Stats = vec![
            ("path", Stat::Text(found.path.into())),
            ("frame", Stat::Count(self.index)),
            ("track", Stat::Text(found.event.into())),
            ("frame_minima", Stat::Count(self.candidates.len())),
            ("sequence_sigma", Stat::Value(sigma)),
        ];
        if found.gap.is_finite() {
            stats.push(("label_gap", Stat::Value(found.gap)));
        }
        if let Some(k) = &self.inliers {
            stats.push(("inliers", Stat::Count(k.iter().filter(|&&b| b).count())));
        }
        Solution {
            pose,
            cost,
            rms,
            residuals,
            iterations: found.iterations,
            converged,
            method: Method::Auto,
            ambiguous,
            fit_ok,
            warnings,
            candidates: self.own.clone(),
            stats: with_precision_stats(stats, precision.as_ref()),
            precision,
        }
    }
}

/// What the sequence found for one frame.
pub struct Found<'s> {
    /// The pose (normalized frame).
    pub pose: Pose,
    /// The covariance of `(dtheta, dC)` (normalized frame).
    pub covariance: Matrix6<f64>,
    /// The noise of the image residuals.
    pub sigma: f64,
    /// Whether another choice of this frame's minimum explains the sequence about as well.
    pub undecided: bool,
    /// How much worse (in `0.5 chi^2`) the best choice with another minimum of this frame is.
    pub gap: f64,
    /// Steps the estimation took.
    pub iterations: usize,
    /// Why it stopped.
    pub termination: Termination,
    /// `sequence-offline` or `sequence-online`.
    pub path: &'s str,
    /// What the sequence did at this frame: `smoothed` (offline), `started` or `updated` (online).
    pub event: &'s str,
}

/// The precision of the frame's pose from the sequence's covariance, in the original frame.
fn precision_of(found: &Found<'_>, frame: &Frame, cost: f64, n: usize) -> Option<PosePrecision> {
    let m = super::motion::to_rotation_translation(&found.pose);
    let covariance_wt = m * found.covariance * m.transpose();
    let information =
        crate::geometry::spd::invert_equilibrated(&covariance_wt)? * (found.sigma * found.sigma);
    let original = frame.pose_to_original(&found.pose);
    let info = normal_to_original(
        &information,
        &original.rotation,
        &frame.world_centre,
        frame.scale,
    );
    PosePrecision::new(&info, cost, 2 * n, Some(found.sigma))
}
