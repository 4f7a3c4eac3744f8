//! The upright two-point pose (UP2P): Z. Kukelova, M. Bujnak, T. Pajdla, "Closed-form solutions to the minimal
//! absolute pose problems with known vertical direction", ACCV 2010.
//!
//! With gravity known in both frames (an IMU gives `g_c` in the camera frame, the map gives `g_w` in the world
//! frame), the rotation is fixed up to one angle about gravity: `R = A_c^T R_z(theta) A_w`, `A_c`, `A_w` taking
//! `g_c`, `g_w` onto +z ([`GravityFrames`]). Two points seen along bearings `b_k` at depths `lambda_k`,
//! `R_z X'_k + t' = lambda_k b'_k` in the aligned frames, are six equations in the angle, `t'` and the two
//! depths. The difference of the two drops `t'`; its vertical component is linear in the depths and its
//! horizontal part keeps its length under `R_z`, which leaves a quadratic in one unknown: up to two poses
//! ([`two_point_poses`], the central case of rays through the origin).
//!
//! Only poses with both depths positive are returned. Degenerate input gives none: a zero or non-finite vector,
//! both bearings horizontal (perpendicular to gravity: the angle is then not fixed by two points), coincident
//! bearings, or both points on one vertical line (e.g. on the gravity axis through the camera).

use crate::geometry::unit_direction;
use crate::geometry::upright::{two_point_poses, GravityFrames};
use crate::pnp::p3p::PoseSet;
use nalgebra::Vector3;

type V3 = Vector3<f64>;

/// Every pose (0 to 2) world -> camera with `R g_w = g_c` (`gravity_camera`, `gravity_world`: the same physical
/// direction in each frame, any non-zero length) that sees `points` along `bearings` (any non-zero directions,
/// camera frame) at positive depths, in a fixed-capacity set (no allocation).
pub fn up2p(
    points: &[V3; 2],
    bearings: &[V3; 2],
    gravity_camera: &V3,
    gravity_world: &V3,
) -> PoseSet {
    let Some(frames) = GravityFrames::new(gravity_camera, gravity_world) else {
        return PoseSet::new();
    };
    let (Some(b0), Some(b1)) = (unit_direction(&bearings[0]), unit_direction(&bearings[1])) else {
        return PoseSet::new();
    };
    if !points.iter().all(|p| p.iter().all(|v| v.is_finite())) {
        return PoseSet::new();
    }
    let aligned_points = points.map(|p| frames.world(&p));
    let aligned_bearings = [frames.device(&b0), frames.device(&b1)];
    let (poses, count) = two_point_poses(&aligned_points, &[V3::zeros(); 2], &aligned_bearings);
    let mut out = PoseSet::new();
    for p in &poses[..count] {
        out.push(frames.pose(p.cos, p.sin, &p.translation));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pose::{rotation_angle, Pose};
    use crate::rng::Rng;

    /// A random upright instance: a pose uniform over SO(3), gravity uniform in the world, two points in front
    /// of the camera (PoseLib's protocol: 70 degree field of view, depths in [0.1, 10], `t` in [-1, 1]^3).
    fn instance(rng: &mut Rng) -> (Pose, [V3; 2], [V3; 2], V3, V3) {
        let pose = Pose::new(
            rng.rotation(),
            V3::new(
                rng.uniform_in(-1.0, 1.0),
                rng.uniform_in(-1.0, 1.0),
                rng.uniform_in(-1.0, 1.0),
            ),
        );
        let half = 35f64.to_radians().tan();
        let mut bearings = [V3::zeros(); 2];
        let mut points = [V3::zeros(); 2];
        for k in 0..2 {
            let b = V3::new(
                rng.uniform_in(-half, half),
                rng.uniform_in(-half, half),
                1.0,
            );
            let x_cam = b.normalize() * rng.uniform_in(0.1, 10.0);
            points[k] = pose.rotation.transpose() * (x_cam - pose.translation);
            // Bearings of any length.
            bearings[k] = b * rng.uniform_in(0.5, 2.0);
        }
        let gw = rng.unit_vector() * rng.uniform_in(0.1, 10.0);
        let gc = pose.rotation * gw * rng.uniform_in(0.1, 10.0);
        (pose, points, bearings, gc, gw)
    }

    fn matches(p: &Pose, truth: &Pose, scene: f64, tol: f64) -> bool {
        rotation_angle(&p.rotation, &truth.rotation) < tol
            && (p.translation - truth.translation).norm() < tol * scene
    }

    fn scene_size(points: &[V3; 2], truth: &Pose) -> f64 {
        points
            .iter()
            .map(|x| truth.transform(x).norm())
            .fold(truth.translation.norm(), f64::max)
    }

    #[test]
    fn noise_free_instances_are_solved_exactly() {
        let mut rng = Rng::new(2010);
        let n = 5000;
        let mut found = 0;
        for _ in 0..n {
            let (truth, points, bearings, gc, gw) = instance(&mut rng);
            let poses = up2p(&points, &bearings, &gc, &gw);
            assert!(poses.len() <= 2);
            let scene = scene_size(&points, &truth);
            found += poses.iter().any(|p| matches(p, &truth, scene, 1e-9)) as usize;
            for p in &poses {
                // Every returned pose sees both points in front along their bearings and keeps gravity.
                assert!((p.rotation * gw.normalize() - gc.normalize()).norm() < 1e-12);
                for k in 0..2 {
                    let x = p.transform(&points[k]);
                    assert!(x.dot(&bearings[k]) > 0.0);
                    assert!(x.normalize().cross(&bearings[k].normalize()).norm() < 1e-9);
                }
            }
        }
        // PoseLib's up2p finds every one of 1e5 such instances to 1e-9.
        assert_eq!(found, n, "true pose found in {found} of {n}");
    }

    #[test]
    fn degenerate_input_gives_no_pose() {
        let gc = V3::new(0.0, 1.0, 0.0);
        let (truth, points, bearings, _, _) = instance(&mut Rng::new(7));
        let gw = truth.rotation.transpose() * gc;
        assert!(!up2p(&points, &bearings, &gc, &gw).is_empty());
        // Zero and non-finite vectors.
        assert!(up2p(&points, &bearings, &V3::zeros(), &gw).is_empty());
        assert!(up2p(&points, &bearings, &gc, &V3::zeros()).is_empty());
        assert!(up2p(&points, &[V3::zeros(), bearings[1]], &gc, &gw).is_empty());
        let nan = V3::new(f64::NAN, 0.0, 0.0);
        assert!(up2p(&[nan, points[1]], &bearings, &gc, &gw).is_empty());
        assert!(up2p(&points, &bearings, &gc, &(gw + nan)).is_empty());
        // Both points on the gravity axis through the camera: the angle about it is free.
        let camera = truth.center();
        let on_axis = [camera + gw * 2.0, camera - gw * 3.0];
        let axis_bearings = on_axis.map(|x| truth.transform(&x));
        assert!(up2p(&on_axis, &axis_bearings, &gc, &gw).is_empty());
        // Both points on one vertical elsewhere.
        let vertical = [points[0], points[0] + gw];
        let vertical_bearings = vertical.map(|x| truth.transform(&x));
        assert!(up2p(&vertical, &vertical_bearings, &gc, &gw).is_empty());
        // Both bearings horizontal (perpendicular to gravity): a one-parameter family, no pose.
        let level = [V3::new(1.0, 0.0, 2.0), V3::new(-1.0, 0.0, 3.0)]
            .map(|x| truth.inverse().transform(&x));
        let level_bearings = level.map(|x| truth.transform(&x));
        assert!(up2p(&level, &level_bearings, &gc, &gw).is_empty());
        // Coincident points.
        assert!(up2p(&[points[0]; 2], &[bearings[0]; 2], &gc, &gw).is_empty());
    }
}
