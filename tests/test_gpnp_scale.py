"""A map with an unknown scale aligned to a calibrated rig: solve_gpnp(..., scale="unknown"). Exact on noise-free
data, a scale standard deviation that covers the error, a rig too small for its scene flagged, typed errors."""

import numpy as np
import pytest

import resect as rs


def _rig_scene(n: int, baseline: float, noise_rad: float, seed: int) -> tuple[np.ndarray, rs.Rays, rs.Pose, float]:
    """Four cameras on a square of side ``baseline`` (metres) see ``n`` points 3-10 m away; the map holds them in
    its own units (``scale`` metres per map unit)."""
    rng = np.random.default_rng(seed)
    corners = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], float) * baseline / 2
    origins = corners[np.arange(n) % 4]
    device = np.column_stack([rng.uniform(-4, 4, n), rng.uniform(-4, 4, n), rng.uniform(3, 10, n)])
    directions = device - origins
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    if noise_rad > 0:
        kick = rng.normal(0, noise_rad, (n, 3))
        kick -= directions * np.sum(kick * directions, axis=1, keepdims=True)
        directions = directions + kick
    pose = rs.Pose.from_rvec(rng.normal(0, 1.0, 3), rng.uniform(-5, 5, 3))
    scale = float(10 ** rng.uniform(-1, 1))
    world = (device - pose.t) @ pose.R / scale
    return world, rs.Rays(origins, directions), pose, scale


def test_noise_free_pose_and_scale_are_exact() -> None:
    for seed in range(20):
        world, rays, truth, scale = _rig_scene(10, 1.0, 0.0, seed)
        pose = rs.solve_gpnp(world, rays, scale="unknown")
        assert pose.scale is not None
        assert abs(pose.scale / scale - 1) < 1e-9
        assert np.allclose(pose.R, truth.R, atol=1e-9) and np.allclose(pose.t, truth.t, atol=1e-8)
        assert pose.fit_ok and not pose.ambiguous, pose.warnings
        device = pose.scale * world @ pose.R.T + pose.t
        assert np.allclose(np.cross(device - rays.origins, rays.directions), 0, atol=1e-8)


def test_the_scale_std_covers_its_error() -> None:
    within = 0
    for seed in range(60):
        world, rays, _, scale = _rig_scene(20, 2.0, 1e-3, seed)
        pose = rs.solve_gpnp(world, rays, scale="unknown", sigma_rad=1e-3)
        assert pose.scale is not None and pose.scale_std is not None
        within += abs(pose.scale - scale) <= 3 * pose.scale_std
        assert pose.covariance is not None and pose.covariance.shape == (6, 6)
    assert within >= 56, within


def test_every_minimum_and_the_small_rig() -> None:
    world, rays, _, _ = _rig_scene(20, 1e-3, 1e-3, 3)
    poses = rs.solve_gpnp_all(world, rays, scale="unknown", sigma_rad=1e-3)
    assert poses and all(p.scale is not None for p in poses)
    assert poses[0].ambiguous
    assert any("scale" in w for w in poses[0].warnings), poses[0].warnings


def test_bad_scale_arguments_name_them() -> None:
    world, rays, _, _ = _rig_scene(8, 1.0, 0.0, 1)
    with pytest.raises(rs.InputError) as e:
        rs.solve_gpnp(world, rays, scale="metric")  # type: ignore[arg-type]
    assert e.value.argument == "scale"
    with pytest.raises(rs.InputError) as e:
        rs.solve_gpnp(world, rays, method="chen-chang", scale="unknown")
    assert e.value.argument == "method"
    central = rs.Rays(np.zeros((8, 3)), rays.directions)
    with pytest.raises(rs.DegenerateError) as d:
        rs.solve_gpnp(world, central, scale="unknown")
    assert d.value.configuration == "central_rays"
    with pytest.raises(rs.InputError):
        rs.solve_gpnp(world[:3], rs.Rays(rays.origins[:3], rays.directions[:3]), scale="unknown")


def test_ransac_with_the_scale_unknown_finds_the_inliers() -> None:
    world, rays, truth, scale = _rig_scene(150, 1.5, 5e-4, 8)
    rng = np.random.default_rng(8)
    bad = rng.random(150) < 0.5
    directions = rays.directions.copy()
    directions[bad] = rng.normal(size=(int(bad.sum()), 3))
    pose = rs.ransac_gpnp(world, rs.Rays(rays.origins, directions), threshold=2e-3, sigma_rad=5e-4, scale="unknown")
    assert pose.inliers is not None and pose.scale is not None and pose.scale_std is not None
    assert np.sum(pose.inliers & ~bad) >= 0.97 * np.sum(~bad) and np.sum(pose.inliers & bad) <= 1
    assert abs(pose.scale - scale) <= 4 * pose.scale_std
    assert np.degrees(np.arccos(np.clip((np.trace(pose.R.T @ truth.R) - 1) / 2, -1, 1))) < 0.2
    assert pose.fit_ok and not pose.ambiguous, pose.warnings
