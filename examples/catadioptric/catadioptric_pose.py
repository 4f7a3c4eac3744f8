"""A non-central catadioptric device (a camera looking at a spherical mirror, no single viewpoint): calibrate its
ray map from marks on two surfaces (Chen & Chang 2004, Section 6.1), then find its pose from 38 known points with
rs.solve_gpnp and check it on points the pose did not use."""

from __future__ import annotations

import numpy as np

import resect as rs


def known_points(device: rs.CatadioptricDevice, truth: rs.Pose, count: int,
                 rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """World points seen by the device at random pixels (depth 20-80 along the exact rays), and those pixels."""
    u0, u1, v0, v1 = device.domain
    margin_u, margin_v = 0.1 * (u1 - u0), 0.1 * (v1 - v0)
    pixels = rng.uniform([u0 + margin_u, v0 + margin_v], [u1 - margin_u, v1 - margin_v], size=(count, 2))
    rays = device.true_rays(pixels)
    points_device = rays.origins + rays.directions * rng.uniform(20.0, 80.0, size=(count, 1))
    return truth.inverse().transform(points_device), pixels


def main() -> None:
    rng = np.random.default_rng(38)
    device = rs.CatadioptricDevice()
    ray_map = device.ray_map(32, 32)
    truth = rs.Pose.from_rvec([0.1, -0.2, 0.15], [5.0, -3.0, 40.0])
    world, pixels = known_points(device, truth, 38 + 20, rng)
    measured = pixels + rng.normal(0.0, 0.3, size=pixels.shape)
    pose = rs.solve_gpnp(world[:38], ray_map.rays(measured[:38]))
    print(f"pose from 38 points: attitude error {rs.metrics.rotation_angle_deg(truth.R, pose.R):.3f} deg, "
          f"position error {np.linalg.norm(truth.center - pose.center):.3f}")
    held_out = ray_map.rays(measured[38:])
    points_device = pose.transform(world[38:])
    offsets = points_device - held_out.origins
    along = np.sum(offsets * held_out.directions, axis=1, keepdims=True)
    miss = np.linalg.norm(offsets - along * held_out.directions, axis=1)
    print(f"20 held-out points: median distance to their rays {np.median(miss):.3f} (depths 20-80)")


if __name__ == "__main__":
    main()
