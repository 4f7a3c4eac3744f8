import numpy as np
import pytest

import resect as rs


def test_wang_zhao_scene_is_seeded_and_follows_the_protocol():
    a = rs.sim.wang_zhao_scene(n=20, noise_px=1.0, coplanar=False, seed=4)
    b = rs.sim.wang_zhao_scene(n=20, noise_px=1.0, coplanar=False, seed=4)
    np.testing.assert_array_equal(a.image_points, b.image_points)
    assert a.object_points.shape == (20, 3)
    assert np.all(np.abs(a.object_points[:, :2]) <= 2) and np.all((a.object_points[:, 2] >= 0) & (a.object_points[:, 2] <= 4))
    assert a.camera.width == 640 and a.camera.height == 480
    exact = a.camera.project(a.pose_true.transform(a.object_points))
    np.testing.assert_allclose(exact, a.observations_true, atol=1e-9)
    assert np.all(exact >= 0) and np.all(exact <= [639, 479])
    c = rs.sim.wang_zhao_scene(n=8, coplanar=True, seed=1)
    assert np.all(c.object_points[:, 2] == 0)


def test_chen_chang_scene_points_lie_on_the_true_rays():
    s = rs.sim.chen_chang_scene(n_rays=50, w_deg=140, s_deg=0, seed=2)
    assert rs.metrics.point_to_ray_rms(s.pose_true, s.object_points, s.rays) < 1e-9
    noisy = rs.sim.chen_chang_scene(n_rays=50, w_deg=140, s_deg=2, seed=2)
    assert rs.metrics.point_to_ray_rms(noisy.pose_true, noisy.object_points, noisy.rays) > 0.1


def test_metrics():
    R = rs.Pose.from_rvec([0, 0, np.radians(5)], np.zeros(3)).R
    assert abs(rs.metrics.attitude_error_deg(np.eye(3), R) - 5) < 1e-9
    assert abs(rs.metrics.rotation_angle_deg(np.eye(3), R) - 5) < 1e-9
    assert abs(rs.metrics.position_error_pct([10, 0, 0], [9, 0, 0]) - 10) < 1e-12


def test_bad_seeds_and_parameters():
    with pytest.raises(rs.InputError, match="seed"):
        rs.sim.wang_zhao_scene(seed=-1)
    with pytest.raises(rs.InputError, match=r"n must be an integer in \[3, ") as info:
        rs.sim.wang_zhao_scene(n=2)
    assert info.value.argument == "n"


def test_rays_are_validated_and_normalized():
    rays = rs.Rays(np.zeros((3, 3)), [[0, 0, 2.0], [1, 0, 0], [0, 3, 4]])
    np.testing.assert_allclose(np.linalg.norm(rays.directions, axis=1), 1.0)
    assert len(rays) == 3
    with pytest.raises(rs.InputError, match="direction 1 is zero"):
        rs.Rays(np.zeros((2, 3)), [[0, 0, 1.0], [0, 0, 0]])
    with pytest.raises(rs.InputError, match="2 origins but 3 directions"):
        rs.Rays(np.zeros((2, 3)), np.ones((3, 3)))
    with pytest.raises(rs.InputError, match="non-finite"):
        rs.Rays([[0, np.nan, 0]], [[0, 0, 1.0]])


def test_rig_rays_pass_through_the_points():
    cam0 = rs.Camera.pinhole(800, 800, 320, 240, 640, 480)
    cam1 = rs.Camera.opencv(np.array([[700, 0, 330], [0, 700, 250], [0, 0, 1.0]]), [-0.1, 0.01, 0, 0], 640, 480)
    cam1_from_rig = rs.Pose.from_rvec([0.0, 0.3, 0.0], [-0.5, 0.0, 0.0])
    rig = rs.Rig([cam0, cam1], [rs.Pose(np.eye(3), np.zeros(3)), cam1_from_rig])
    X = np.array([[0.2, -0.1, 5.0], [-0.4, 0.3, 6.0], [0.1, 0.2, 4.0]])
    for i, (cam, pose) in enumerate([(cam0, rs.Pose(np.eye(3), np.zeros(3))), (cam1, cam1_from_rig)]):
        rays = rig.rays(i, cam.project(pose.transform(X)))
        d = X - rays.origins
        dist = np.linalg.norm(d - np.sum(d * rays.directions, axis=1)[:, None] * rays.directions, axis=1)
        assert np.max(dist) < 1e-9
    with pytest.raises(rs.InputError):
        rig.rays(2, np.zeros((1, 2)))
