"""Ray maps of a simulated catadioptric device, generalized pose on them, and stereo (Chen & Chang 2004, Section 6)."""

import numpy as np
import pytest

import resect as rs


def test_ray_map_poses_and_triangulates_the_catadioptric_device():
    dev = rs.CatadioptricDevice()
    ray_map = dev.ray_map(32, 32)
    u0, u1, v0, v1 = dev.domain
    rng = np.random.default_rng(0)
    px = rng.uniform([u0 + 20, v0 + 20], [u1 - 20, v1 - 20], (38, 2))
    true = dev.true_rays(px)
    interp = ray_map.rays(px)
    angle = np.degrees(np.arccos(np.clip(np.sum(true.directions * interp.directions, axis=1), -1, 1)))
    assert np.max(angle) < 0.01
    # pose the device from 38 known points seen through the calibrated ray map
    depth = rng.uniform(20, 200, 38)
    X_dev = true.origins + depth[:, None] * true.directions
    pose_true = rs.Pose.from_rvec([0.2, -0.1, 0.3], [5.0, -3.0, 40.0])
    X_world = pose_true.inverse().transform(X_dev)
    pose = rs.solve_gpnp(X_world, interp)
    assert rs.metrics.rotation_angle_deg(pose_true.R, pose.R) < 0.01
    # a second device 20 units away, slanted by 10 degrees: triangulate the same points
    pose_b = rs.Pose.from_rvec([0.0, np.radians(10), 0.0], [-20.0, 0.0, 0.0]).compose(pose_true)
    pix_b, dist_b = ray_map.project(pose_b.transform(X_world))
    seen = np.isfinite(dist_b) & (dist_b < 1e-6)
    assert seen.sum() >= 5
    tri = rs.triangulate(interp.__class__(interp.origins[seen], interp.directions[seen]), pose_true,
                         ray_map.rays(pix_b[seen]), pose_b)
    err = np.linalg.norm(tri.points - X_world[seen], axis=1)
    assert np.median(err) < 0.05
    # the true correspondence lies on the matching curve of the ray of A
    i = np.flatnonzero(seen)[0]
    c = pose_true.inverse().R @ interp.origins[i] + pose_true.inverse().t
    d = pose_true.inverse().R @ interp.directions[i]
    curve = rs.matching_curve(c, d, ray_map, pose_b, depth_min=5, depth_max=500)
    assert rs.distance_to_curve(pix_b[i], curve) < 0.5
    with pytest.raises(rs.InputError, match="outside"):
        ray_map.rays([[u1 + 50, v1 + 50]])


def test_catadioptric_device_focal_length_and_projection():
    small, large = rs.CatadioptricDevice(), rs.CatadioptricDevice(focal_px=1500)
    assert large.domain == tuple(3 * x for x in small.domain)
    px = np.array([[12.0, -30.0], [80.0, 75.0]])
    a, b = small.true_rays(px), large.true_rays(3 * px)
    assert np.allclose(a.directions, b.directions, atol=1e-12)
    back, dist = large.project(b.origins + 25.0 * b.directions)
    assert np.allclose(back, 3 * px, atol=1e-6) and np.all(dist < 1e-9)
    for bad in (0.0, -5.0, float("nan")):
        with pytest.raises(rs.InputError):
            rs.CatadioptricDevice(focal_px=bad)

