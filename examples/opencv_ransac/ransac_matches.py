"""OpenCV-style PnP on feature matches with wrong correspondences: a calibrated OpenCV camera with distortion,
300 matches of which about half are wrong, solved by rs.ransac_pnp and, when OpenCV is installed, by cv2.solvePnPRansac
on the same data."""

from __future__ import annotations

import numpy as np

import resect as rs


def make_matches(seed: int = 7) -> tuple[rs.Camera, rs.Pose, np.ndarray, np.ndarray, np.ndarray]:
    """A camera, its true pose, 3D points, their matched pixels (some wrong) and the mask of the right ones."""
    rng = np.random.default_rng(seed)
    K = np.array([[1450.0, 0.0, 959.5], [0.0, 1450.0, 539.5], [0.0, 0.0, 1.0]])
    cam = rs.Camera.opencv(K, [-0.12, 0.05, 0.0008, -0.0004, -0.01], width=1920, height=1080)
    truth = rs.Pose.from_rvec([0.3, -0.5, 0.1], [0.4, -0.2, 6.0])
    pixels = rng.uniform([40.0, 40.0], [1880.0, 1040.0], size=(300, 2))
    depths = rng.uniform(3.0, 12.0, size=300)
    points_cam = cam.unproject(pixels) * (depths / cam.unproject(pixels)[:, 2])[:, None]
    world = truth.inverse().transform(points_cam)
    observed = cam.project(points_cam) + rng.normal(0.0, 0.7, size=(300, 2))
    right = rng.random(300) >= 0.45
    observed[~right] = rng.uniform([0.0, 0.0], [1920.0, 1080.0], size=(int((~right).sum()), 2))
    return cam, truth, world, observed, right


def main() -> None:
    cam, truth, world, observed, right = make_matches()
    pose = rs.ransac_pnp(world, observed, cam, threshold_px=3.0, seed=0)
    inliers = np.asarray(pose.inliers)
    print(f"matches {len(world)}, right {int(right.sum())}, inliers found {int(inliers.sum())}")
    print(f"recall {inliers[right].mean():.3f}, precision {right[inliers].mean():.3f}")
    print(f"attitude error {rs.metrics.rotation_angle_deg(truth.R, pose.R):.3f} deg, "
          f"centre error {np.linalg.norm(truth.center - pose.center):.4f} m, rms {pose.rms:.2f} px")
    try:
        import cv2
    except ImportError:
        return
    K = np.array([[1450.0, 0.0, 959.5], [0.0, 1450.0, 539.5], [0.0, 0.0, 1.0]])
    dist = np.array([-0.12, 0.05, 0.0008, -0.0004, -0.01])
    ok, rvec, tvec, cv_inliers = cv2.solvePnPRansac(world, observed, K, dist, reprojectionError=3.0,
                                                    flags=cv2.USAC_DEFAULT)
    cv_pose = rs.Pose.from_rvec(np.ravel(rvec), np.ravel(tvec))
    close = rs.metrics.rotation_angle_deg(cv_pose.R, pose.R) < 0.2
    print(f"OpenCV solvePnPRansac found a pose within 0.2 deg of ours: {bool(ok and close)}")


if __name__ == "__main__":
    main()
