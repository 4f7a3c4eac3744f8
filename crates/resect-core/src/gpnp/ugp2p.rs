//! The generalized upright two-point pose (UGP2P): the known-vertical two-point problem of Z. Kukelova,
//! M. Bujnak, T. Pajdla ("Closed-form solutions to the minimal absolute pose problems with known vertical
//! direction", ACCV 2010) for rays that need not meet, as C. Sweeney, J. Flynn, B. Nuernberger, M. Turk,
//! T. Hollerer solve it for multi-camera devices ("Efficient computation of absolute pose for gravity-aware
//! augmented reality", ISMAR 2015).
//!
//! With gravity known in the device frame (`g_d`, from an IMU) and in the world frame (`g_w`), the rotation is
//! `R = A_d^T R_z(theta) A_w` with `A_d`, `A_w` taking `g_d`, `g_w` onto +z ([`GravityFrames`]). Two world points on
//! the rays `(c_k, v_k)`, `R_z X'_k + t' = c'_k + s_k v'_k` in the aligned frames, are six equations in the angle,
//! `t'` and the two ray parameters. Their difference drops `t'`: its vertical component is linear in `s_1, s_2`,
//! and its horizontal part keeps its length under `R_z`, a quadratic in one unknown: up to two poses
//! ([`two_point_poses`]).
//!
//! Only poses with both ray parameters positive (the points ahead of the ray origins) are returned. Degenerate
//! input gives none: a zero or non-finite vector, both rays horizontal, parallel rays (the translation along them
//! is free), or both points on one vertical line.

use crate::geometry::unit_direction;
use crate::geometry::upright::{two_point_poses, GravityFrames};
use crate::pnp::p3p::PoseSet;
use nalgebra::Vector3;

type V3 = Vector3<f64>;

/// Every pose (0 to 2) world -> device with `R g_w = g_d` (`gravity_device`, `gravity_world`: the same physical
/// direction in each frame, any non-zero length) that puts `points` on the rays `(origins[k], directions[k])`
/// (device frame, directions of any non-zero length) at positive ray parameters, in a fixed-capacity set (no
/// allocation).
pub fn ugp2p(
    points: &[V3; 2],
    origins: &[V3; 2],
    directions: &[V3; 2],
    gravity_device: &V3,
    gravity_world: &V3,
) -> PoseSet {
    let Some(frames) = GravityFrames::new(gravity_device, gravity_world) else {
        return PoseSet::new();
    };
    let (Some(v0), Some(v1)) = (
        unit_direction(&directions[0]),
        unit_direction(&directions[1]),
    ) else {
        return PoseSet::new();
    };
    let finite = |x: &V3| x.iter().all(|v| v.is_finite());
    if !(points.iter().all(finite) && origins.iter().all(finite)) {
        return PoseSet::new();
    }
    let aligned_points = points.map(|p| frames.world(&p));
    let aligned_origins = origins.map(|c| frames.device(&c));
    let aligned_directions = [frames.device(&v0), frames.device(&v1)];
    let (poses, count) = two_point_poses(&aligned_points, &aligned_origins, &aligned_directions);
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

    /// A random upright generalized instance after PoseLib's protocol (origins standard normal, directions in a
    /// 70 degree field of view, ray parameters in [0.1, 10], `t` in [-1, 1]^3), with the pose uniform over SO(3)
    /// and gravity uniform in the world.
    fn instance(rng: &mut Rng) -> (Pose, [V3; 2], [V3; 2], [V3; 2], V3, V3) {
        let pose = Pose::new(
            rng.rotation(),
            V3::new(
                rng.uniform_in(-1.0, 1.0),
                rng.uniform_in(-1.0, 1.0),
                rng.uniform_in(-1.0, 1.0),
            ),
        );
        let half = 35f64.to_radians().tan();
        let (mut points, mut origins, mut directions) =
            ([V3::zeros(); 2], [V3::zeros(); 2], [V3::zeros(); 2]);
        for k in 0..2 {
            origins[k] = V3::new(rng.normal(), rng.normal(), rng.normal());
            let v = V3::new(
                rng.uniform_in(-half, half),
                rng.uniform_in(-half, half),
                1.0,
            );
            let x_dev = origins[k] + v.normalize() * rng.uniform_in(0.1, 10.0);
            points[k] = pose.inverse().transform(&x_dev);
            directions[k] = v * rng.uniform_in(0.5, 2.0);
        }
        let gw = rng.unit_vector() * rng.uniform_in(0.1, 10.0);
        let gd = pose.rotation * gw * rng.uniform_in(0.1, 10.0);
        (pose, points, origins, directions, gd, gw)
    }

    #[test]
    fn noise_free_instances_are_solved_exactly() {
        let mut rng = Rng::new(2015);
        let n = 5000;
        let mut found = 0;
        for _ in 0..n {
            let (truth, points, origins, directions, gd, gw) = instance(&mut rng);
            let poses = ugp2p(&points, &origins, &directions, &gd, &gw);
            assert!(poses.len() <= 2);
            let scene = points
                .iter()
                .chain(origins.iter())
                .map(|x| x.norm().max(truth.transform(x).norm()))
                .fold(truth.translation.norm(), f64::max);
            found += poses.iter().any(|p| {
                rotation_angle(&p.rotation, &truth.rotation) < 1e-9
                    && (p.translation - truth.translation).norm() < 1e-9 * scene
            }) as usize;
            for p in &poses {
                assert!((p.rotation * gw.normalize() - gd.normalize()).norm() < 1e-12);
                for k in 0..2 {
                    // The point lies on its ray, ahead of the origin.
                    let rel = p.transform(&points[k]) - origins[k];
                    assert!(rel.dot(&directions[k]) > 0.0);
                    assert!(rel.normalize().cross(&directions[k].normalize()).norm() < 1e-8);
                }
            }
        }
        // PoseLib's ugp2p finds every one of 1e5 such instances to 1e-9.
        assert_eq!(found, n, "true pose found in {found} of {n}");
    }

    #[test]
    fn central_rays_agree_with_up2p() {
        let mut rng = Rng::new(5);
        for _ in 0..200 {
            let (truth, points, _, _, gd, gw) = instance(&mut rng);
            // Rays through one centre C: the device sees x - C along them.
            let centre = V3::new(rng.normal(), rng.normal(), rng.normal());
            let dirs = points.map(|x| truth.transform(&x) - centre);
            let general = ugp2p(&points, &[centre; 2], &dirs, &gd, &gw);
            let central = crate::pnp::up2p::up2p(&points, &dirs, &gd, &gw);
            assert_eq!(general.len(), central.len());
            for (g, c) in general.iter().zip(&central) {
                assert!(rotation_angle(&g.rotation, &c.rotation) < 1e-9);
                assert!((g.translation - centre - c.translation).norm() < 1e-8);
            }
            // The central pose of rays from C is the device pose moved by -C.
            assert!(central
                .iter()
                .any(|c| (c.translation - (truth.translation - centre)).norm() < 1e-8));
        }
    }

    #[test]
    fn degenerate_input_gives_no_pose() {
        let (truth, points, origins, directions, gd, gw) = instance(&mut Rng::new(9));
        assert!(!ugp2p(&points, &origins, &directions, &gd, &gw).is_empty());
        let nan = V3::new(0.0, f64::NAN, 0.0);
        assert!(ugp2p(&points, &origins, &directions, &V3::zeros(), &gw).is_empty());
        assert!(ugp2p(&points, &origins, &[directions[0], V3::zeros()], &gd, &gw).is_empty());
        assert!(ugp2p(
            &points,
            &[origins[0] + nan, origins[1]],
            &directions,
            &gd,
            &gw
        )
        .is_empty());
        assert!(ugp2p(
            &[points[0], points[1] + nan],
            &origins,
            &directions,
            &gd,
            &gw
        )
        .is_empty());
        // Parallel rays: the device may slide along them.
        let parallel = [
            origins[0],
            truth.transform(&points[1]) - directions[0] * 2.0,
        ];
        assert!(ugp2p(&points, &parallel, &[directions[0]; 2], &gd, &gw).is_empty());
        // Both points on one vertical.
        let vertical = [points[0], points[0] + gw];
        let vertical_dirs = [0, 1].map(|k| truth.transform(&vertical[k]) - origins[k]);
        assert!(ugp2p(&vertical, &origins, &vertical_dirs, &gd, &gw).is_empty());
        // Both rays horizontal (perpendicular to gravity).
        let (u, _) = crate::geometry::tangent::tangent_basis(&gd.normalize());
        let w = gd.normalize().cross(&u);
        let level = [origins[0] + u * 3.0, origins[1] + (u + w) * 2.0]
            .map(|x| truth.inverse().transform(&x));
        assert!(ugp2p(&level, &origins, &[u, u + w], &gd, &gw).is_empty());
    }
}
