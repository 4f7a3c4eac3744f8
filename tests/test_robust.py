"""RANSAC for central cameras and generalized devices: inliers found among outliers, repeatable with a seed."""

import numpy as np
import pytest

import resect as rs


def outlier_scene(n, ratio, seed):
    s = rs.sim.wang_zhao_scene(n=n, noise_px=1.0, seed=seed)
    rng = np.random.default_rng(seed)
    px = s.image_points.copy()
    bad = rng.random(n) < ratio
    px[bad] = rng.uniform([0, 0], [639, 479], (bad.sum(), 2))
    return s, px, ~bad


@pytest.mark.parametrize("ratio", [0.0, 0.5, 0.7])
def test_ransac_pnp_finds_the_inliers(ratio):
    recall, precision = [], []
    for seed in range(10):
        s, px, good = outlier_scene(200, ratio, seed)
        pose = rs.ransac_pnp(s.object_points, px, s.camera, seed=seed)
        truly = good & (np.linalg.norm(px - s.observations_true, axis=1) < 3.5)
        recall.append(np.sum(pose.inliers & truly) / truly.sum())
        precision.append(np.sum(pose.inliers & good) / pose.inliers.sum())
        assert rs.metrics.rotation_angle_deg(s.pose_true.R, pose.R) < 1.0
        assert pose.stats["iterations"] >= 20
    assert np.mean(recall) >= 0.99 and np.mean(precision) >= 0.99


def test_ransac_is_repeatable_and_validates():
    s, px, _ = outlier_scene(100, 0.5, 3)
    a = rs.ransac_pnp(s.object_points, px, s.camera, seed=11)
    b = rs.ransac_pnp(s.object_points, px, s.camera, seed=11)
    np.testing.assert_array_equal(a.R, b.R)
    np.testing.assert_array_equal(a.inliers, b.inliers)
    with pytest.raises(rs.InputError, match="threshold"):
        rs.ransac_pnp(s.object_points, px, s.camera, threshold_px=0)
    with pytest.raises(rs.InputError, match="confidence"):
        rs.ransac_pnp(s.object_points, px, s.camera, confidence=1.0)
    with pytest.raises(rs.InputError, match="seed"):
        rs.ransac_pnp(s.object_points, px, s.camera, seed=-3)
    with pytest.raises(rs.InputError, match="scores"):
        rs.ransac_pnp(s.object_points, px, s.camera, scores=[1.0, 2.0])


def test_ransac_gpnp_with_half_outliers():
    s = rs.sim.chen_chang_scene(n_rays=200, w_deg=50, s_deg=0.5, seed=4)
    rng = np.random.default_rng(4)
    d = s.rays.directions.copy()
    bad = rng.random(200) < 0.5
    d[bad] = rng.normal(size=(bad.sum(), 3))
    rays = rs.Rays(s.rays.origins, d)
    pose = rs.ransac_gpnp(s.object_points, rays, threshold=np.radians(1.0), seed=1)
    assert np.sum(pose.inliers & ~bad) / np.sum(~bad) >= 0.99
    ref = rs.solve_gpnp(s.object_points[~bad], rs.Rays(s.rays.origins[~bad], d[~bad]))
    e, e_ref = (rs.metrics.rotation_angle_deg(s.pose_true.R, p.R) for p in (pose, ref))
    assert e <= 1.05 * e_ref + 1e-6


def _same(a, b):
    np.testing.assert_array_equal(a.R, b.R)
    np.testing.assert_array_equal(a.t, b.t)
    np.testing.assert_array_equal(a.inliers, b.inliers)
    assert a.stats["iterations"] == b.stats["iterations"]


def test_the_default_seed_is_zero_and_repeats_bit_for_bit():
    s, px, _ = outlier_scene(100, 0.6, 5)
    first = rs.ransac_pnp(s.object_points, px, s.camera)
    _same(first, rs.ransac_pnp(s.object_points, px, s.camera))
    _same(first, rs.ransac_pnp(s.object_points, px, s.camera, seed=0))
    g = rs.sim.chen_chang_scene(n_rays=60, w_deg=50, s_deg=0.5, seed=2)
    d = g.rays.directions.copy()
    d[::3] = np.random.default_rng(2).normal(size=(20, 3))
    rays = rs.Rays(g.rays.origins, d)
    first = rs.ransac_gpnp(g.object_points, rays, threshold=np.radians(1.0))
    _same(first, rs.ransac_gpnp(g.object_points, rays, threshold=np.radians(1.0)))
    _same(first, rs.ransac_gpnp(g.object_points, rays, threshold=np.radians(1.0), seed=0))


def test_every_public_seed_defaults_to_zero():
    import importlib
    import inspect
    import pkgutil

    found = {}
    for info in pkgutil.walk_packages(rs.__path__, "resect."):
        if info.name == "resect.__main__":
            continue  # runs the command line
        try:
            module = importlib.import_module(info.name)
        except ImportError:  # an optional dependency (dask, pyarrow, matplotlib) not installed
            continue
        for name, fn in vars(module).items():
            if name.startswith("_") or not callable(fn) or getattr(fn, "__module__", None) != info.name:
                continue
            try:
                params = inspect.signature(fn).parameters
            except (TypeError, ValueError):
                continue
            if "seed" in params and params["seed"].default is not inspect.Parameter.empty:
                found[f"{info.name}.{name}"] = params["seed"].default
    assert {"resect.robust.ransac_pnp", "resect.robust.ransac_gpnp", "resect.gpnp.solve_gpnp"} <= set(found)
    # the benchmarks and the crane example keep the seeds their committed results were made with
    recorded = {"resect.bench.chen_chang.run", "resect.bench.chen_chang_devices.run",
                "resect.bench.chen_chang_stereo.run", "resect.bench.wang_zhao.run", "resect.crane.synthesize",
                "resect.measure.crane_monitoring.synthesize_project"}
    assert {k: v for k, v in found.items() if v != 0 and k not in recorded} == {}
