"""PnP with unknown focal length (and division distortion) from Python: exact on noise-free data from a poor
guess, the estimated camera and its standard deviations on the pose, combinations that cannot be honoured
refused with the argument's name."""

import numpy as np
import pytest

import resect as rs


def _phone_scene(f: float, k: float = 0.0, noise: float = 0.0, seed: int = 0) -> tuple[np.ndarray, np.ndarray, rs.Pose]:
    rng = np.random.default_rng(seed)
    X = rng.uniform([-3, -2, 8], [3, 2, 14], size=(25, 3))
    truth = rs.Pose.from_rvec([0.05, -0.1, 0.02], [0.2, -0.1, 0.5])
    params = [f, f, 2016.0, 1512.0] + ([k] if k else [0.0])
    cam = rs.Camera.from_params("division" if k else "pinhole", params)
    x = cam.project((truth.R @ X.T).T + truth.t) + rng.normal(0, noise, (25, 2))
    return X, x, truth


def test_a_phone_image_with_unknown_focal_length() -> None:
    X, x, truth = _phone_scene(3100.0)
    guess = rs.Camera.from_params("pinhole", [1.2 * 4032, 1.2 * 4032, 2016.0, 1512.0, 0.0])
    pose = rs.solve_pnp(X, x, guess, unknown="focal")
    assert pose.camera is not None and pose.intrinsics_std is not None
    assert abs(pose.camera.params[0] - 3100.0) < 1e-6
    assert np.allclose(pose.R, truth.R, atol=1e-9) and np.allclose(pose.t, truth.t, atol=1e-8)
    assert pose.trusted


def test_focal_length_and_distortion_with_noise_are_within_their_precision() -> None:
    X, x, _ = _phone_scene(3000.0, k=-0.04, noise=0.5, seed=3)
    guess = rs.Camera.from_params("pinhole", [4000.0, 4000.0, 2016.0, 1512.0, 0.0])
    pose = rs.solve_pnp(X, x, guess, unknown="focal+radial", sigma_px=0.5)
    assert pose.camera is not None and pose.camera.model == "division"
    f, k = pose.camera.params[0], pose.camera.params[-1]
    std = pose.intrinsics_std
    assert std is not None
    assert abs(f - 3000.0) <= 4 * std["fx"] and abs(k + 0.04) <= 4 * std["k"]
    assert pose.covariance is not None


@pytest.mark.parametrize("bad, argument", [
    ({"unknown": "skew"}, "unknown"), ({"unknown": "focal", "method": "epnp"}, "method"),
    ({"unknown": "focal", "weights": np.ones(25)}, "weights"), ({"unknown": "focal", "loss": "huber"}, "loss"),
    ({"unknown": "focal", "gravity": [0.0, 1.0, 0.0]}, "gravity"),
])
def test_what_cannot_be_combined_with_unknown_intrinsics_is_named(bad: dict[str, object], argument: str) -> None:
    X, x, _ = _phone_scene(3000.0)
    guess = rs.Camera.from_params("pinhole", [3000.0, 3000.0, 2016.0, 1512.0, 0.0])
    with pytest.raises(rs.InputError) as info:
        rs.solve_pnp(X, x, guess, **bad)  # type: ignore[arg-type]
    assert info.value.argument == argument


def test_ransac_with_unknown_focal_length() -> None:
    X, x, truth = _phone_scene(2800.0, noise=0.5, seed=5)
    rng = np.random.default_rng(2)
    X = np.vstack([X] * 4) + rng.normal(0, 0.01, (100, 3))
    x = np.vstack([x] * 4)
    bad = rng.choice(100, 40, replace=False)
    x[bad] = rng.uniform([0, 0], [4032, 3024], (40, 2))
    guess = rs.Camera.from_params("pinhole", [3500.0, 3500.0, 2016.0, 1512.0, 0.0])
    pose = rs.ransac_pnp(X, x, guess, unknown="focal", threshold_px=30.0)
    assert pose.camera is not None and pose.intrinsics_std is not None and pose.inliers is not None
    assert not pose.inliers[bad].any() or pose.inliers[bad].sum() <= 2
    assert abs(pose.camera.params[0] - 2800.0) < 5 * pose.intrinsics_std["fx"]


def test_ransac_with_unknown_focal_length_and_distortion() -> None:
    rng = np.random.default_rng(4)
    truth = rs.Pose.from_rvec([0.05, -0.1, 0.02], [0.2, -0.1, 0.5])
    X = rng.uniform([-3, -2, 8], [3, 2, 14], size=(120, 3))
    cam = rs.Camera.from_params("division", [3000.0, 3000.0, 2016.0, 1512.0, -0.05])
    x = cam.project((truth.R @ X.T).T + truth.t) + rng.normal(0, 0.5, (120, 2))
    bad = rng.choice(120, 40, replace=False)
    x[bad] = rng.uniform([0, 0], [4032, 3024], (40, 2))
    guess = rs.Camera.from_params("pinhole", [3600.0, 3600.0, 2016.0, 1512.0, 0.0])
    pose = rs.ransac_pnp(X, x, guess, unknown="focal+radial", threshold_px=3.0)
    assert pose.camera is not None and pose.camera.model == "division"
    assert pose.inliers is not None and pose.inliers[bad].sum() <= 1 and pose.inliers.sum() >= 78
    std = pose.intrinsics_std
    assert std is not None and "k" in std
    assert abs(pose.camera.params[0] - 3000.0) <= 4 * std["fx"] and abs(pose.camera.params[-1] + 0.05) <= 4 * std["k"]
