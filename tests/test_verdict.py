"""The verdict every pose carries: fit_ok (the residuals against the stated noise), warnings (one-line reasons)
and trusted (converged, fit_ok, not ambiguous), from every entry point and every method."""

from __future__ import annotations

import numpy as np
import pytest

import resect as rs


@pytest.fixture
def scene():
    return rs.sim.wang_zhao_scene(n=12, noise_px=0.5, seed=3)


def with_outliers(scene):
    px = scene.image_points.copy()
    px[[1, 4, 7]] += [[300.0, -200.0], [500.0, 100.0], [-250.0, 400.0]]
    return px


def test_a_good_pose_is_trusted_by_every_method(scene) -> None:
    for method in rs.PNP_METHODS:
        if method in ("rpp", "ippe"):
            continue
        pose = rs.solve_pnp(scene.object_points, scene.image_points, scene.camera, method=method, sigma_px=0.5)
        assert pose.fit_ok and pose.trusted and pose.warnings == (), (method, pose.warnings)
    pose = rs.ransac_pnp(scene.object_points, scene.image_points, scene.camera, seed=1)
    assert pose.trusted, pose.warnings


def test_outliers_are_flagged_by_every_method(scene) -> None:
    px = with_outliers(scene)
    for method in rs.PNP_METHODS:
        if method in ("rpp", "ippe"):
            continue
        pose = rs.solve_pnp(scene.object_points, px, scene.camera, method=method, sigma_px=0.5)
        assert not pose.fit_ok and not pose.trusted, method
        assert any("outliers? use ransac_pnp" in w for w in pose.warnings), (method, pose.warnings)
    # RANSAC sets them aside and is trusted
    pose = rs.ransac_pnp(scene.object_points, px, scene.camera, seed=1)
    assert pose.trusted and pose.inliers.sum() == 9


def test_the_default_noise_is_one_pixel(scene) -> None:
    noisy = rs.sim.wang_zhao_scene(n=30, noise_px=4.0, seed=5)
    pose = rs.solve_pnp(noisy.object_points, noisy.image_points, noisy.camera)
    assert not pose.fit_ok and any("sigma_px = 1" in w for w in pose.warnings), pose.warnings
    pose = rs.solve_pnp(noisy.object_points, noisy.image_points, noisy.camera, sigma_px=4.0)
    assert pose.fit_ok, pose.warnings


def test_a_start_with_every_point_behind_the_camera_is_not_converged(scene) -> None:
    # the pose turned half a turn about its x axis: every point behind the camera, nothing to minimize
    flip = np.diag([1.0, -1.0, -1.0])
    behind = rs.Pose(flip @ scene.pose_true.R, flip @ scene.pose_true.t)
    assert (behind.transform(scene.object_points)[:, 2] < 0).all()
    pose = rs.refine_pose(behind, scene.object_points, scene.image_points, scene.camera)
    assert not pose.converged and not pose.fit_ok and not pose.trusted
    assert np.isnan(pose.rms) and np.isnan(pose.residuals).all()
    assert any("behind the camera" in w for w in pose.warnings)
    assert any("did not converge" in w for w in pose.warnings)
    d = pose.to_dict()
    assert d["rms"] is None and d["residuals"] == [None] * 12 and d["trusted"] is False


def test_solve_pnp_all_gives_only_poses_in_front(scene) -> None:
    for seed in range(5):
        s = rs.sim.wang_zhao_scene(n=4, noise_px=1.0, coplanar=True, seed=seed)
        poses = rs.solve_pnp_all(s.object_points, s.image_points, s.camera)
        for p in poses:
            assert (p.transform(s.object_points)[:, 2] > 0).all()
            assert isinstance(p.fit_ok, bool) and isinstance(p.warnings, tuple)


def test_the_batch_carries_the_verdict(scene) -> None:
    good, bad = scene.image_points, with_outliers(scene)
    obj = np.vstack([scene.object_points, scene.object_points])
    result = rs.solve_pnp_batch(obj, np.vstack([good, bad]), [0, 12, 24], scene.camera, sigma_px=0.5)
    assert list(result.fit_ok) == [True, False] and list(result.trusted) == [True, False]
    assert result.warnings[0] == "" and "outliers" in result.warnings[1]
    pose = result.pose(1)
    assert not pose.trusted and any("outliers" in w for w in pose.warnings)
    cols = result.columns([10, 11])
    assert list(cols["trusted"]) == [True, False]


def test_ransac_on_pure_outliers_is_flagged_or_refused() -> None:
    rng = np.random.default_rng(0)
    obj = rng.uniform(-5, 5, (2000, 3)) + [0, 0, 30]
    camera = rs.Camera.pinhole(800, 800, 320, 240, 640, 480)
    px = rng.uniform([0, 0], [640, 480], (2000, 2))
    try:
        pose = rs.ransac_pnp(obj, px, camera, seed=0)
    except rs.NoSolutionError:
        return
    assert not pose.trusted and any("chance" in w for w in pose.warnings), (pose.inliers.sum(), pose.warnings)


def test_generalized_poses_carry_the_verdict() -> None:
    device = rs.sim.chen_chang_scene(n_rays=20, seed=2)
    pose = rs.solve_gpnp(device.object_points, device.rays)
    assert pose.fit_ok and pose.trusted, pose.warnings


def test_pixels_of_an_implausible_spread_are_named(scene) -> None:
    # normalized coordinates passed as pixels
    fx, _, cx, cy, _ = scene.camera.params
    normalized = (scene.image_points - [cx, cy]) / fx
    pose = rs.solve_pnp(scene.object_points, normalized, scene.camera)
    assert any("normalized coordinates" in w for w in pose.warnings), pose.warnings
    assert not pose.trusted
    # pixels of an image four times the camera's size
    big = rs.Camera.pinhole(fx, fx, cx, cy, 160, 120)
    pose = rs.solve_pnp(scene.object_points, scene.image_points, big)
    assert any("outside the 160 x 120 image" in w for w in pose.warnings), pose.warnings
    pose = rs.ransac_pnp(scene.object_points, scene.image_points, big, seed=1)
    assert any("outside the 160 x 120 image" in w for w in pose.warnings), pose.warnings
    # a good scene says nothing of its pixels
    pose = rs.solve_pnp(scene.object_points, scene.image_points, scene.camera, sigma_px=0.5)
    assert pose.warnings == ()


def _rotation_error(a: np.ndarray, b: np.ndarray) -> float:
    """About the angle between the rotations in radians (the arccos of the trace loses precision near 0)."""
    return float(np.linalg.norm(a - b) / np.sqrt(2.0))


@pytest.mark.parametrize("coplanar", [False, True])
def test_noise_free_scenes_give_every_method_the_exact_pose_or_a_flag(coplanar: bool) -> None:
    # with few points the fit test is weak: a wrong minimum of 1.4 px passes it at sigma_px = 1, and is then
    # caught by the better pose other solvers reach
    wrong_flagged = 0
    for method in rs.PNP_METHODS:
        for n, seeds in ((4, range(60)), (5, range(30)), (6, range(20)), (9, range(10)), (16, range(5))):
            for seed in seeds:
                s = rs.sim.wang_zhao_scene(n=n, noise_px=0.0, coplanar=coplanar, seed=seed)
                try:
                    pose = rs.solve_pnp(s.object_points, s.image_points, s.camera, method=method)
                except rs.ResectError:
                    continue  # no pose is no wrong pose (ippe and rpp need coplanar points, the DLT six)
                exact = _rotation_error(pose.R, s.pose_true.R) < 1e-8 and pose.rms < 1e-6
                assert exact or not pose.trusted, (method, n, seed, pose.rms, pose.warnings)
                wrong_flagged += not exact
    assert wrong_flagged > 0  # the local methods do stop in wrong minima, so the test has cases to judge


def test_a_wrong_minimum_that_fits_the_noise_is_named_by_the_better_one() -> None:
    s = rs.sim.wang_zhao_scene(n=4, noise_px=0.0, seed=58)
    pose = rs.solve_pnp(s.object_points, s.image_points, s.camera, method="posit")
    assert 1.0 < pose.rms < 2.0 and pose.fit_ok  # posit's minimum passes the fit test on its own
    assert pose.ambiguous and not pose.trusted
    assert any("fits better (rms 0.0000 px against 1.3834)" in w for w in pose.warnings), pose.warnings
    best = rs.solve_pnp(s.object_points, s.image_points, s.camera)
    assert best.trusted and _rotation_error(best.R, s.pose_true.R) < 1e-8
