import numpy as np
import pytest

import resect as rs


def errors(truth, pose):
    er = np.radians(rs.metrics.rotation_angle_deg(truth.R, pose.R))
    et = np.linalg.norm(pose.t - truth.t) / max(np.linalg.norm(truth.t), 1.0)
    return er, et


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


def test_one_camera_rig_agrees_with_solve_pnp():
    s = rs.sim.wang_zhao_scene(n=10, noise_px=0.5, seed=3)
    rig = rs.Rig([s.camera], [rs.Pose(np.eye(3), np.zeros(3))])
    rays = rig.rays(0, s.image_points)
    g = rs.solve_gpnp(s.object_points, rays)
    c = rs.solve_pnp(s.object_points, s.image_points, s.camera)
    # both minimize a reprojection-type error of the same data; they agree to well under the noise
    assert rs.metrics.rotation_angle_deg(g.R, c.R) < 0.05
    assert np.linalg.norm(g.center - c.center) < 0.02 * np.linalg.norm(c.center)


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
