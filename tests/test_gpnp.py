import numpy as np
import pytest

import resect as rs
from common import translation_errors as errors


@pytest.mark.parametrize("method", [m for m in rs.GPNP_METHODS if m not in ("np3p", "chen-chang-init")])
@pytest.mark.parametrize("n", [4, 10, 50])
def test_noise_free_devices_are_posed_exactly(method, n):
    for seed in range(10):
        s = rs.sim.chen_chang_scene(n_rays=n, w_deg=140, s_deg=0, seed=seed)
        er, et = errors(s.pose_true, rs.solve_gpnp(s.object_points, s.rays, method=method))
        assert er < 1e-8 and et < 1e-8, (method, n, seed, er, et)


def test_np3p_contains_the_truth():
    for seed in range(50):
        s = rs.sim.chen_chang_scene(n_rays=3, w_deg=140, s_deg=0, seed=seed)
        poses = rs.np3p(s.object_points, s.rays)
        assert 1 <= len(poses) <= 8
        assert min(max(errors(s.pose_true, p)) for p in poses) < 1e-8


def _pushbroom(seed):
    """Three points seen by a linear pushbroom device: view planes z = const, origins on a line crossing them."""
    rng = np.random.default_rng(seed)
    truth = rs.Pose.from_rvec(rng.normal(size=3), [rng.uniform(-2, 2), rng.uniform(-2, 2), 10.0])
    X = rng.normal(size=(3, 3)) * 2
    Q = truth.transform(X)
    m = np.array([0.3, -0.2, 1.0]) / np.linalg.norm([0.3, -0.2, 1.0])
    origins = np.array([m * q[2] / m[2] for q in Q])
    d = Q - origins
    return X, rs.Rays(origins, d / np.linalg.norm(d, axis=1)[:, None]), truth


def test_np3p_special_cases_closed_form_and_forced():
    assert rs.NP3P_CASES[0] == "auto" and {"parallel-planes", "linear-pushbroom", "general"} <= set(rs.NP3P_CASES)
    for seed in range(100):
        X, rays, truth = _pushbroom(seed)
        auto = rs.np3p(X, rays)
        assert auto[0].stats["geometry"] == "linear pushbroom" and len(auto) <= 4
        for case in ("auto", "linear-pushbroom", "parallel-planes", "general"):
            poses = rs.np3p(X, rays, case=case)
            assert min(max(errors(truth, p)) for p in poses) < 1e-9, (seed, case)
    # moving one origin along its ray leaves the planes but not the line: parallel planes, not a pushbroom
    X, rays, truth = _pushbroom(0)
    o = rays.origins.copy()
    o[1] -= 0.5 * rays.directions[1]
    moved = rs.Rays(o, rays.directions)
    assert rs.np3p(X, moved)[0].stats["geometry"] == "parallel planes"
    with pytest.raises(rs.InputError, match="linear-pushbroom"):
        rs.np3p(X, moved, case="linear-pushbroom")
    with pytest.raises(rs.InputError, match="perspective"):
        rs.np3p(X, rays, case="perspective")
    with pytest.raises(rs.InputError, match="unknown NP3P case"):
        rs.np3p(X, rays, case="fisheye")


def test_np3p_agrees_with_poselib_gp3p():
    poselib = pytest.importorskip("poselib")
    compared = 0
    for seed in range(200):
        s = rs.sim.chen_chang_scene(n_rays=3, w_deg=90, s_deg=0, seed=1000 + seed)
        ours = rs.np3p(s.object_points, s.rays)
        theirs = poselib.gp3p(s.rays.origins, s.rays.directions, s.object_points)
        # PoseLib keeps every algebraic solution; keep those that put the points in front along their rays
        kept = []
        for p in theirs:
            X = s.object_points @ np.asarray(p.R).T + np.asarray(p.t)
            depth = np.sum((X - s.rays.origins) * s.rays.directions, axis=1)
            if np.all(depth > 0):
                kept.append(rs.Pose(np.asarray(p.R), np.asarray(p.t)))
        for q in kept:
            assert min(max(errors(q, p)) for p in ours) < 1e-6, seed
        for p in ours:
            assert min(max(errors(p, q)) for q in kept) < 1e-6, seed
        compared += len(kept)
    assert compared >= 200


def test_noisy_auto_beats_the_paper_objective_and_reports_both():
    better = 0
    for seed in range(30):
        s = rs.sim.chen_chang_scene(n_rays=20, w_deg=50, s_deg=1.0, seed=50 + seed)
        auto = rs.solve_gpnp(s.object_points, s.rays)
        cc = rs.solve_gpnp(s.object_points, s.rays, method="chen-chang")
        assert "point_to_ray_rms" in auto.stats and "angular_rms_rad" in auto.stats
        better += rs.metrics.rotation_angle_deg(s.pose_true.R, auto.R) <= rs.metrics.rotation_angle_deg(s.pose_true.R, cc.R)
    assert better >= 18


def test_two_camera_rig_is_posed_exactly():
    cam = rs.Camera.pinhole(600, 600, 320, 240, 640, 480)
    left = rs.Pose(np.eye(3), np.zeros(3))
    right = rs.Pose.from_rvec([0, -0.4, 0], [-0.3, 0, 0])
    rig = rs.Rig([cam, cam], [left, right])
    truth = rs.Pose.from_rvec([0.1, 0.2, -0.05], [0.2, -0.1, 4.0])
    rng = np.random.default_rng(4)
    X = rng.uniform([-1, -1, -1], [1, 1, 1], (12, 3))
    origins, directions, points = [], [], []
    for i, cam_from_rig in enumerate((left, right)):
        px = cam.project(cam_from_rig.compose(truth).transform(X))
        ok = np.all(np.isfinite(px), axis=1)
        r = rig.rays(i, px[ok])
        origins.append(r.origins)
        directions.append(r.directions)
        points.append(X[ok])
    rays = rs.Rays(np.vstack(origins), np.vstack(directions))
    pose = rs.solve_gpnp(np.vstack(points), rays)
    er, et = errors(truth, pose)
    assert er < 1e-8 and et < 1e-8


def test_bad_input():
    s = rs.sim.chen_chang_scene(n_rays=10, seed=1)
    with pytest.raises(rs.InputError, match="one ray per object point"):
        rs.solve_gpnp(s.object_points[:9], s.rays)
    with pytest.raises(rs.InputError, match="unknown method"):
        rs.solve_gpnp(s.object_points, s.rays, method="nope")
    with pytest.raises(rs.InputError):
        rs.np3p(s.object_points, s.rays)
    parallel = rs.Rays(s.rays.origins, np.tile([0.0, 0.0, 1.0], (10, 1)))
    with pytest.raises(rs.DegenerateError, match="parallel"):
        rs.solve_gpnp(s.object_points, parallel)
    t = np.linspace(0, 1, 10)[:, None]
    with pytest.raises(rs.DegenerateError, match="collinear"):
        rs.solve_gpnp(t * np.array([1.0, 2.0, 3.0]), s.rays)


def _rig_scene(n_cameras, seed, sigma_px, points_per_camera=12):
    """A rig of pinhole cameras looking outwards (yaw spread over 360 deg / n), 0.3 apart from the rig's centre;
    world points 3-10 in front of each camera; pixels with Gaussian noise."""
    rng = np.random.default_rng(seed)
    cam = rs.Camera.pinhole(800, 800, 320, 240, 640, 480)
    exts = []
    for i in range(n_cameras):
        yaw = 2 * np.pi * i / n_cameras + rng.uniform(-0.2, 0.2)
        R = rs.Pose.from_rvec([0, yaw, 0], [0, 0, 0]).R
        exts.append(rs.Pose(R, -R @ (0.3 * np.array([np.sin(yaw), 0.0, np.cos(yaw)]))))
    truth = rs.Pose.from_rvec(rng.uniform(-0.5, 0.5, 3), rng.uniform(-1, 1, 3))
    X, index, px = [], [], []
    for i, ext in enumerate(exts):
        pix = rng.uniform([20, 20], [620, 460], (points_per_camera, 2))
        Xc = cam.unproject(pix) * rng.uniform(3, 10, points_per_camera)[:, None]
        X.append(ext.compose(truth).inverse().transform(Xc))
        px.append(pix + rng.normal(scale=sigma_px, size=pix.shape))
        index += [i] * points_per_camera
    return cam, exts, truth, np.vstack(X), np.array(index), px


def _rig_rays(rig, px):
    rays = [rig.rays(i, p) for i, p in enumerate(px)]
    return rs.Rays(np.vstack([r.origins for r in rays]), np.vstack([r.directions for r in rays]))


def test_rig_with_one_camera_agrees_with_solve_pnp():
    for sigma in (0.0, 1.0):
        cam, exts, truth, X, _, px = _rig_scene(1, 7, sigma, points_per_camera=20)
        rig = rs.Rig([cam], exts)
        pose = rs.solve_gpnp(X, _rig_rays(rig, px))
        central = exts[0].inverse().compose(rs.solve_pnp(X, px[0], cam))
        e = rs.metrics.rotation_angle_deg(central.R, pose.R)
        if sigma == 0:
            assert e < 1e-8 and rs.metrics.rotation_angle_deg(truth.R, pose.R) < 1e-8
            assert np.allclose(pose.t, truth.t, atol=1e-8)
        else:
            # the angular and the reprojection minimum differ by a fraction of the error itself
            assert e < 0.2 * rs.metrics.rotation_angle_deg(truth.R, central.R) + 1e-6


@pytest.mark.parametrize("n_cameras", [2, 3, 4])
def test_rig_accuracy_matches_poselib_generalized(n_cameras):
    poselib = pytest.importorskip("poselib")
    ours, theirs = [], []
    for seed in range(30):
        cam, exts, truth, X, index, px = _rig_scene(n_cameras, 100 + seed, 1.0)
        rig = rs.Rig([cam] * n_cameras, exts)
        pose = rs.solve_gpnp(X, _rig_rays(rig, px))
        ours.append(rs.metrics.rotation_angle_deg(truth.R, pose.R))
        cams, cexts = [], []
        for ext in exts:
            c = poselib.CameraPose()
            c.q, c.t = ext.quaternion, ext.t
            cexts.append(c)
            cams.append({"model": "PINHOLE", "width": 640, "height": 480, "params": [800, 800, 320, 240]})
        p2 = [p for p in px]
        p3 = [X[index == i] for i in range(n_cameras)]
        est, _ = poselib.estimate_generalized_absolute_pose(p2, p3, cexts, cams, {"max_reproj_error": 4.0}, {})
        theirs.append(rs.metrics.rotation_angle_deg(truth.R, np.asarray(est.R)))
    # PoseLib minimizes the reprojection error in pixels (the maximum likelihood for pixel noise), we the angle
    # between rays: for narrow pinhole cameras the two agree to a few percent
    assert np.median(ours) <= 1.1 * np.median(theirs), (np.median(ours), np.median(theirs))
    assert np.max(ours) < 0.5
