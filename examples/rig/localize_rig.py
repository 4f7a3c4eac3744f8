"""Multi-camera rig localization: three pinhole cameras on a vehicle (front, left, right), each seeing a few
landmarks of a mapped scene; the rig pose is found from all of them at once with rs.solve_gpnp, which a single
camera's rs.solve_pnp cannot match with so few points."""

from __future__ import annotations

import numpy as np

import resect as rs


def yaw(deg: float) -> np.ndarray:
    """A camera-from-rig rotation turning the view by ``deg`` about the rig's vertical (camera y) axis."""
    a = np.radians(deg)
    return np.array([[np.cos(a), 0.0, -np.sin(a)], [0.0, 1.0, 0.0], [np.sin(a), 0.0, np.cos(a)]])


def build_rig() -> rs.Rig:
    """Three cameras 0.5 m apart, looking forward, left and right."""
    cam = rs.Camera.pinhole(700.0, 700.0, 639.5, 359.5, width=1280, height=720)
    mounts = [rs.Pose.from_center(yaw(a), c) for a, c in ((0.0, [0.0, 0.0, 0.3]), (-80.0, [-0.5, 0.0, 0.0]),
                                                           (80.0, [0.5, 0.0, 0.0]))]
    return rs.Rig([cam, cam, cam], mounts)


def observe(rig: rs.Rig, truth: rs.Pose, seed: int = 11) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Six landmarks per camera: their world points and their pixels with 0.5 px noise, camera by camera."""
    rng = np.random.default_rng(seed)
    world, measured = [], []
    for cam, mount in zip(rig.cameras, rig.camera_from_rig):
        pixels = rng.uniform([50.0, 50.0], [1230.0, 670.0], size=(6, 2))
        bearings = cam.unproject(pixels)
        points_cam = bearings * rng.uniform(4.0, 30.0, size=(6, 1)) / bearings[:, 2:3]
        world.append(truth.inverse().transform(mount.inverse().transform(points_cam)))
        measured.append(pixels + rng.normal(0.0, 0.5, size=(6, 2)))
    return world, measured


def main() -> None:
    rig = build_rig()
    truth = rs.Pose.from_rvec([0.02, 0.6, -0.01], [3.0, 1.5, -2.0])   # rig from world
    world, measured = observe(rig, truth)
    rays = [rig.rays(i, pixels) for i, pixels in enumerate(measured)]
    all_rays = rs.Rays(np.vstack([r.origins for r in rays]), np.vstack([r.directions for r in rays]))
    pose = rs.solve_gpnp(np.vstack(world), all_rays)
    print(f"rig: {len(rig.cameras)} cameras, {sum(len(w) for w in world)} landmarks, 0.5 px noise")
    print(f"rig pose: attitude error {rs.metrics.rotation_angle_deg(truth.R, pose.R):.3f} deg, "
          f"position error {100 * np.linalg.norm(truth.center - pose.center):.1f} cm")
    cam, mount = rig.cameras[0], rig.camera_from_rig[0]
    alone = rs.solve_pnp(world[0], measured[0], cam)
    rig_from_world = mount.inverse().compose(alone)
    print(f"front camera alone: attitude error {rs.metrics.rotation_angle_deg(truth.R, rig_from_world.R):.3f} deg, "
          f"position error {100 * np.linalg.norm(truth.center - rig_from_world.center):.1f} cm")


if __name__ == "__main__":
    main()
