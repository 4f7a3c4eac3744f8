//! Lines in the refinement: a world line seen as an image segment, its residuals on the interpretation plane and
//! the joint objective of points and lines.
//!
//! The interpretation plane of a segment is the plane through the camera centre and the segment: with `b1, b2`
//! the unit bearings of its two image points (through any central camera model, distortion included, a straight
//! world line stays in that plane), its normal is `n = unit(b1 x b2)` (e.g. R. Hartley, A. Zisserman, "Multiple
//! view geometry in computer vision", 2nd ed., Section 8.1; C. X. Guo, S. I. Roumeliotis, "IMU-RGBD camera 3D
//! pose estimation and extrinsic calibration: observability analysis and consistency improvement", ICRA 2013,
//! for the point-to-plane form). A world line is given by two distinct points `X1, X2` on it; under a pose, the
//! residual of each is the sine of the angle of `p_k = R X_k + t` from the plane, `n . p_k / |p_k|` (the angle
//! to first order), times `scales[k]`: with a camera, the pixels per radian perpendicular to the image of the
//! plane at the segment's end `k` (`|J n x J u| / |J u|`, `J` the camera's projection Jacobian at `b_k` and
//! `u = n x b_k` the line's direction there), so that the residual is in pixels; without, 1 (radians).
//!
//! When `X1, X2` are the points the segment's ends see, the two residuals are, to first order, the noise of the
//! two ends perpendicular to the segment (independent, of the pixels' sigma): the same statistics as a point's
//! two coordinates, so the fit test counts each line as two residual components. For other points on the line
//! the residuals mix the ends' noise (more of it beyond the segment), and the verdicts take them as they are.
//!
//! The Jacobian in the pose increment `(w, t)` of [`super::lm::apply_step`]: `d r_k / d p_k = s_k (n - (n . q) q)
//! / |p_k|` with `q = p_k / |p_k|`, and `dp/dw = -[R X]x`, `dp/dt = I`.

use super::frame_change::normal_to_original;
use super::lm::{Linearization, NormalSums};
use super::{linearize_observations, run, LmOptions, LmResult, Loss, Minimizer, Observations};
use super::{Weighting, BEHIND_CAMERA_RESIDUAL_PX};
use crate::camera::CameraModel;
use crate::geometry::frame::{Frame, MEAN_DISTANCE};
use crate::pose::Pose;
use nalgebra::{Matrix2x6, Matrix6, Vector2, Vector3};

type V3 = Vector3<f64>;

/// Image ends closer than this angle (radians) span no plane: a zero-length segment.
pub const SEGMENT_MIN_ANGLE: f64 = 1e-12;

/// A world line observed as an image segment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineObservation {
    /// Two distinct world points on the line (any two; the points the segment's ends see make the residuals
    /// the ends' noise).
    pub points: [V3; 2],
    /// The unit bearings of the segment's two image points.
    pub ends: [V3; 2],
    /// The unit normal of the interpretation plane, `unit(ends[0] x ends[1])`.
    pub normal: V3,
    /// The residual units per radian at each end: pixels per radian perpendicular to the image line with a
    /// camera, 1 on bearings.
    pub scales: [f64; 2],
}

impl LineObservation {
    /// The line through `points` seen along the bearings `ends` (any positive length); residuals in radians.
    /// `None` when the bearings are not finite non-zero directions or span no plane (a zero-length segment).
    pub fn from_bearings(points: [V3; 2], ends: [V3; 2]) -> Option<Self> {
        let ends = [
            crate::geometry::unit_direction(&ends[0])?,
            crate::geometry::unit_direction(&ends[1])?,
        ];
        let cross = ends[0].cross(&ends[1]);
        let sine = cross.norm();
        let angle = sine.atan2(ends[0].dot(&ends[1]));
        if angle.is_nan() || angle <= SEGMENT_MIN_ANGLE {
            return None;
        }
        Some(Self {
            points,
            ends,
            normal: cross / sine,
            scales: [1.0; 2],
        })
    }

    /// The line through `points` seen along the bearings `ends` of pixels of `camera`: residuals in pixels, by
    /// the camera's scale perpendicular to the image line at each end. `None` as [`Self::from_bearings`], or when
    /// the camera cannot project a bearing back.
    pub fn from_camera(points: [V3; 2], ends: [V3; 2], camera: &dyn CameraModel) -> Option<Self> {
        let line = Self::from_bearings(points, ends)?;
        let scale = |b: &V3| {
            let (_, j) = camera.project_with_jacobian(b)?;
            let (across, along) = (j * line.normal, j * line.normal.cross(b));
            let s = (across.x * along.y - across.y * along.x).abs() / along.norm();
            (s.is_finite() && s > 0.0).then_some(s)
        };
        Some(Self {
            scales: [scale(&line.ends[0])?, scale(&line.ends[1])?],
            ..line
        })
    }

    /// The same observation of the world points mapped by `frame` (the camera frame is only scaled, which the
    /// plane's angles do not see).
    pub fn in_frame(&self, frame: &Frame) -> Self {
        Self {
            points: self.points.map(|x| frame.apply(&x)),
            ..*self
        }
    }

    /// Whether the segment's rays meet the world line in front of the camera under `pose` (a line behind the
    /// camera lies in the same plane and has the same residuals).
    pub fn in_front(&self, pose: &Pose) -> bool {
        let p = self.points.map(|x| pose.transform(&x));
        let d = p[1] - p[0];
        let m = p[0].cross(&d);
        self.ends.iter().all(|b| b.cross(&d).dot(&m) > 0.0)
    }
}

/// The two residuals of a line at `pose` and their Jacobian in `(w, t)`; `None` for the Jacobian (and the
/// constant [`BEHIND_CAMERA_RESIDUAL_PX`]) when a point of the line sits on the camera centre.
pub fn line_residual(
    pose: &Pose,
    line: &LineObservation,
) -> (Vector2<f64>, Option<Matrix2x6<f64>>) {
    let n = line.normal;
    let mut r = Vector2::zeros();
    let mut j = Matrix2x6::zeros();
    for k in 0..2 {
        let rx = pose.rotation * line.points[k];
        let p = rx + pose.translation;
        let norm = p.norm();
        if !(norm > 0.0 && norm.is_finite()) {
            return (Vector2::new(BEHIND_CAMERA_RESIDUAL_PX, 0.0), None);
        }
        let q = p / norm;
        let sine = n.dot(&q);
        r[k] = line.scales[k] * sine;
        let a = (n - q * sine) * (line.scales[k] / norm);
        let w = rx.cross(&a);
        for c in 0..3 {
            j[(k, c)] = w[c];
            j[(k, 3 + c)] = a[c];
        }
    }
    (r, Some(j))
}

/// A problem of points and lines in its normalized frame: the world points of both centred and scaled together,
/// the points' observations, the lines and the loss on each feature's squared residual norm.
pub(crate) struct PointsAndLines<'a> {
    pub(crate) frame: Frame,
    /// The point features' world points in the frame.
    pub(crate) points: Vec<V3>,
    /// Their observations (pixels through a camera, or unit bearings), unweighted.
    pub(crate) observations: Observations<'a>,
    /// The lines, their world points in the frame.
    pub(crate) lines: Vec<LineObservation>,
    pub(crate) loss: Loss,
}

impl<'a> PointsAndLines<'a> {
    /// The problem of `object_points` observed by `observations` and of `lines` (original frame); `None` when
    /// the world points coincide or are not finite.
    pub(crate) fn new(
        object_points: &[V3],
        observations: Observations<'a>,
        lines: &[LineObservation],
        loss: Loss,
    ) -> Option<Self> {
        let all: Vec<V3> = object_points
            .iter()
            .copied()
            .chain(lines.iter().flat_map(|l| l.points))
            .collect();
        let frame = Frame::normalizing(&all, MEAN_DISTANCE)?;
        Some(Self {
            points: frame.apply_all(object_points),
            observations,
            lines: lines.iter().map(|l| l.in_frame(&frame)).collect(),
            frame,
            loss,
        })
    }

    /// The cost, `J^T J` and `J^T r` of every feature at a pose of the normalized frame.
    fn linearize(&self, pose: &Pose) -> Linearization {
        let weighted = Observations::Weighted(&self.observations, self.weighting());
        let observations = match self.loss.is_squared() {
            true => self.observations,
            false => weighted,
        };
        let mut at = match self.points.is_empty() {
            true => Linearization::untracked((0.0, Matrix6::zeros(), Default::default())),
            false => linearize_observations(pose, &self.points, observations)
                .expect("one observation per point"),
        };
        let mut sums = NormalSums::new();
        for line in &self.lines {
            let (r, j) = line_residual(pose, line);
            let (rho, slope) = self.loss.evaluate(r.norm_squared());
            at.cost += 0.5 * rho;
            match j {
                Some(j) => {
                    let root = slope.sqrt();
                    sums.add(&(j * root), &(r * root));
                }
                None => at.complete = false,
            }
        }
        let (normal, gradient) = sums.matrices();
        at.normal += normal;
        at.gradient += gradient;
        at
    }

    /// The residual norm of every point, then of every line, at a pose of the normalized frame.
    fn norms(&self, pose: &Pose) -> Vec<f64> {
        let points = (0..self.points.len()).map(|i| {
            self.observations
                .residual(pose, &self.points[i], i)
                .0
                .norm()
        });
        let lines = self.lines.iter().map(|l| line_residual(pose, l).0.norm());
        points.chain(lines).collect()
    }

    fn weighting(&self) -> Weighting<'static> {
        Weighting {
            loss: self.loss,
            weights: None,
        }
    }

    fn minimized(&self, start: &Pose, minimizer: Minimizer<'_>) -> LmResult {
        run(
            start,
            (&self.frame, &self.points),
            minimizer,
            None,
            |p, _| self.linearize(p),
            |p, _| self.norms(p),
            &self.weighting(),
        )
    }

    /// Levenberg-Marquardt on the joint objective from `start` (original frame).
    pub(crate) fn refine(&self, start: &Pose, options: &LmOptions) -> LmResult {
        self.minimized(start, Minimizer::Lm(options))
    }

    /// A converged pose taken on to its minimum to rounding (Newton steps).
    pub(crate) fn polish(&self, pose: &Pose) -> LmResult {
        self.minimized(pose, Minimizer::Polish)
    }

    /// The joint objective's cost at a pose (original frame).
    pub(crate) fn cost(&self, pose: &Pose) -> f64 {
        self.linearize(&self.frame.pose_to_normalized(pose)).cost
    }

    /// `J^T J` of every feature's residuals at a pose (original frame, parametrization `(w, t)`), each feature's
    /// terms times its loss slope; `None` when a residual has no Jacobian.
    pub(crate) fn information(&self, pose: &Pose) -> Option<Matrix6<f64>> {
        let normalized = self.frame.pose_to_normalized(pose);
        let at = self.linearize(&normalized);
        at.complete.then(|| {
            normal_to_original(
                &at.normal,
                &normalized.rotation,
                &self.frame.world_centre,
                self.frame.scale,
            )
        })
    }

    /// The residual norms (points, then lines) at a pose (original frame).
    pub(crate) fn residual_norms(&self, pose: &Pose) -> Vec<f64> {
        self.norms(&self.frame.pose_to_normalized(pose))
    }
}

/// Refine a pose on points and lines together: the reprojection (or bearing) residuals of `object_points`
/// against `observations` (pixels through a camera, or unit bearings; the weighting of weighted observations is
/// not read) and the plane residuals of `lines`, each feature's squared residual norm under `loss`. The result's
/// residuals are the points' norms, then the lines'; an invalid result for mismatched lengths, no features or
/// coincident world points.
pub fn refine_points_and_lines(
    pose: &Pose,
    object_points: &[V3],
    observations: Observations<'_>,
    lines: &[LineObservation],
    loss: Loss,
    options: &LmOptions,
) -> LmResult {
    let n = object_points.len() + lines.len();
    let (plain, _) = observations.split();
    let fits = plain.len() == object_points.len();
    match PointsAndLines::new(object_points, plain, lines, loss) {
        Some(problem) if fits && n > 0 => problem.refine(pose, options),
        _ => LmResult::invalid(pose, n),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::{OpenCv, Pinhole};
    use crate::refine::lm::apply_step;
    use crate::rng::Rng;
    use nalgebra::Vector6;

    fn in_front(rng: &mut Rng) -> V3 {
        V3::new(
            rng.uniform_in(-1.0, 1.0),
            rng.uniform_in(-1.0, 1.0),
            rng.uniform_in(3.0, 8.0),
        )
    }

    #[test]
    fn analytic_jacobians_match_finite_differences() {
        let mut rng = Rng::new(61);
        let pose = Pose::new(rng.rotation(), V3::new(0.2, -0.1, 0.5));
        let inv = pose.inverse();
        let camera = OpenCv::new(
            700.0,
            720.0,
            320.0,
            240.0,
            [-0.2, 0.05, 0.001, -0.001, 0.0, 0.0, 0.0, 0.0],
        );
        for _ in 0..20 {
            let (a, b) = (in_front(&mut rng), in_front(&mut rng));
            let ends = [a + V3::new(0.01, 0.0, 0.0), b - V3::new(0.0, 0.02, 0.0)];
            let line =
                LineObservation::from_camera([inv.transform(&a), inv.transform(&b)], ends, &camera)
                    .unwrap();
            let (_, ja) = line_residual(&pose, &line);
            let ja = ja.unwrap();
            let mut jn = Matrix2x6::zeros();
            for k in 0..6 {
                let mut d = Vector6::zeros();
                d[k] = 1e-6;
                let plus = line_residual(&apply_step(&pose, &d), &line).0;
                d[k] = -1e-6;
                let minus = line_residual(&apply_step(&pose, &d), &line).0;
                jn.set_column(k, &((plus - minus) / 2e-6));
            }
            assert!((ja - jn).norm() < 1e-6 * ja.norm(), "{ja} vs {jn}");
        }
    }

    #[test]
    fn the_pixel_residual_is_the_distance_of_the_image_from_the_segment_line() {
        // a pinhole: a world point displaced off the plane images at a distance from the image line equal to
        // the residual
        let camera = Pinhole::new(800.0, 800.0, 320.0, 240.0);
        let (a, b) = (V3::new(-0.5, 0.2, 4.0), V3::new(0.7, -0.3, 5.0));
        let line = LineObservation::from_camera([a, b], [a, b], &camera).unwrap();
        let shifted = a + line.normal * 1e-4;
        let (r, _) = line_residual(
            &Pose::identity(),
            &LineObservation {
                points: [shifted, b],
                ..line
            },
        );
        let (pa, pb, ps) = (
            camera.project(&a).unwrap(),
            camera.project(&b).unwrap(),
            camera.project(&shifted).unwrap(),
        );
        let u = (pb - pa).normalize();
        let distance = ((ps - pa).x * u.y - (ps - pa).y * u.x).abs();
        assert!(
            (r[0].abs() - distance).abs() < 1e-3 * distance,
            "{r} {distance}"
        );
        assert!(r[1].abs() < 1e-12);
    }

    #[test]
    fn degenerate_segments_give_no_observation() {
        let x = [V3::zeros(), V3::x()];
        assert!(LineObservation::from_bearings(x, [V3::z(), V3::z() * 2.0]).is_none());
        assert!(LineObservation::from_bearings(x, [V3::z(), V3::zeros()]).is_none());
        assert!(
            LineObservation::from_bearings(x, [V3::z(), V3::new(f64::NAN, 0.0, 1.0)]).is_none()
        );
    }
}
