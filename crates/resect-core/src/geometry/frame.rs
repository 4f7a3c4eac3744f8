//! The normalization frame of a problem: world points centred on their centroid and scaled to a mean distance
//! of `sqrt 3`, and the device (camera) frame moved by the mean ray origin and scaled by the same factor (a rigid
//! motion is preserved only by a common scale). A central camera's frame has its device centre at the origin.

use crate::pose::Pose;
use nalgebra::Vector3;

/// The mean distance from the centroid of the normalized world points.
pub const MEAN_DISTANCE: f64 = 1.732_050_807_568_877_2; // sqrt(3)

/// The map `x -> scale (x - world_centre)` of world points, `c -> scale (c - device_centre)` of device points
/// (ray origins), and the map of poses between the original and the normalized problem.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// The centroid of the world points.
    pub world_centre: Vector3<f64>,
    /// The point of the device frame moved to the origin (the mean ray origin; zero for a central camera).
    pub device_centre: Vector3<f64>,
    /// The common scale factor applied after centring.
    pub scale: f64,
}

impl Frame {
    /// The frame that sends `points` to mean distance `mean_distance` from the origin, the device frame
    /// unmoved; `None` when all points coincide or a coordinate is not finite.
    pub fn normalizing(points: &[Vector3<f64>], mean_distance: f64) -> Option<Self> {
        Self::with_device_centre(points, Vector3::zeros(), mean_distance)
    }

    /// The frame of a central problem: world points `x -> scale (x - world_centre)`, the camera frame scaled.
    pub fn central(world_centre: Vector3<f64>, scale: f64) -> Self {
        Self {
            world_centre,
            device_centre: Vector3::zeros(),
            scale,
        }
    }

    /// The frame of a generalized problem: the world points to mean distance [`MEAN_DISTANCE`], the device
    /// frame centred on the mean of `origins`; `None` when the points coincide or values are not finite.
    pub fn of_points_and_origins(
        points: &[Vector3<f64>],
        origins: &[Vector3<f64>],
    ) -> Option<Self> {
        if origins.is_empty() {
            return None;
        }
        let device_centre = origins.iter().sum::<Vector3<f64>>() / origins.len() as f64;
        Self::with_device_centre(points, device_centre, MEAN_DISTANCE)
    }

    fn with_device_centre(
        points: &[Vector3<f64>],
        device_centre: Vector3<f64>,
        mean_distance: f64,
    ) -> Option<Self> {
        if points.is_empty() {
            return None;
        }
        let world_centre = points.iter().sum::<Vector3<f64>>() / points.len() as f64;
        let mean = points
            .iter()
            .map(|p| (p - world_centre).norm())
            .sum::<f64>()
            / points.len() as f64;
        let scale = mean_distance / mean;
        (mean > 0.0
            && scale.is_finite()
            && world_centre
                .iter()
                .chain(device_centre.iter())
                .all(|v| v.is_finite()))
        .then_some(Self {
            world_centre,
            device_centre,
            scale,
        })
    }

    /// The image of one world point.
    pub fn apply(&self, p: &Vector3<f64>) -> Vector3<f64> {
        (p - self.world_centre) * self.scale
    }

    /// The images of all world points.
    pub fn apply_all(&self, points: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
        points.iter().map(|p| self.apply(p)).collect()
    }

    /// The images of device points (ray origins).
    pub fn apply_all_device(&self, points: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
        points
            .iter()
            .map(|c| (c - self.device_centre) * self.scale)
            .collect()
    }

    /// A pose of the normalized problem as a pose of the original one: `t = t' / scale - R cw + cd`.
    pub fn pose_to_original(&self, pose: &Pose) -> Pose {
        let r = pose.rotation;
        Pose::new(
            r,
            pose.translation / self.scale - r * self.world_centre + self.device_centre,
        )
    }

    /// A pose of the original problem as a pose of the normalized one: `t' = scale (t + R cw - cd)`.
    pub fn pose_to_normalized(&self, pose: &Pose) -> Pose {
        let r = pose.rotation;
        Pose::new(
            r,
            (pose.translation + r * self.world_centre - self.device_centre) * self.scale,
        )
    }
}

/// The similarity, the normalized world points and the unit bearings.
pub type NormalizedInput = (Frame, Vec<Vector3<f64>>, Vec<Vector3<f64>>);

/// The input every solver starts from: the similarity that centres and scales the world points (to a mean
/// distance of sqrt 3), the normalized points and the unit bearings; `None` when the counts differ, there are fewer
/// than `min_points`, the points coincide or a value is not finite.
pub fn normalized_input(
    points: &[Vector3<f64>],
    bearings: &[Vector3<f64>],
    min_points: usize,
) -> Option<NormalizedInput> {
    if points.len() != bearings.len() || points.len() < min_points {
        return None;
    }
    let sim = Frame::normalizing(points, MEAN_DISTANCE)?;
    let xs = sim.apply_all(points);
    let bs: Vec<Vector3<f64>> = bearings.iter().map(|b| b.normalize()).collect();
    bs.iter()
        .chain(&xs)
        .all(|v| v.iter().all(|c| c.is_finite()))
        .then_some((sim, xs, bs))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn the_frame_maps_poses_both_ways() {
        let mut rng = Rng::new(4);
        let r = rng.rotation();
        let thick: Vec<_> = (0..10)
            .map(|_| r * Vector3::new(rng.normal(), rng.normal(), 0.1 * rng.normal()))
            .collect();
        let s = Frame::normalizing(&thick, MEAN_DISTANCE).unwrap();
        let mean = thick.iter().map(|p| s.apply(p).norm()).sum::<f64>() / 10.0;
        assert!((mean - MEAN_DISTANCE).abs() < 1e-12);
        let pose = Pose::new(rng.rotation(), Vector3::new(1.0, 2.0, 3.0));
        let back = s.pose_to_original(&s.pose_to_normalized(&pose));
        assert!((back.translation - pose.translation).norm() < 1e-12);
        let x = thick[3];
        // Camera points of the normalized scene are the original ones scaled.
        let pn = s.pose_to_normalized(&pose).transform(&s.apply(&x));
        assert!((pn - pose.transform(&x) * s.scale).norm() < 1e-12);
        // with a device centre, device points map like world points
        let origins: Vec<_> = (0..10).map(|_| rng.unit_vector()).collect();
        let g = Frame::of_points_and_origins(&thick, &origins).unwrap();
        let back = g.pose_to_original(&g.pose_to_normalized(&pose));
        assert!((back.translation - pose.translation).norm() < 1e-12);
        let device = g.apply_all_device(&[pose.transform(&x)])[0];
        assert!((g.pose_to_normalized(&pose).transform(&g.apply(&x)) - device).norm() < 1e-12);
    }
}
