"""Property tests of the Python API on random shapes and values, extreme floats included: every call returns a
finite pose or raises a typed rs.ResectError, never another exception, a hang or a NaN."""

from __future__ import annotations

from typing import Any

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import array_shapes, arrays

import resect as rs

FLOATS = st.floats(allow_nan=True, allow_infinity=True, width=64) | st.sampled_from(
    [0.0, -0.0, 1e-300, -1e-300, 1e300, -1e300, 1e-7, 1e7, 5e-324])
SHAPES = array_shapes(min_dims=1, max_dims=3, min_side=0, max_side=12)
CAMERA = rs.Camera.pinhole(800.0, 800.0, 319.5, 239.5, width=640, height=480)
PROFILE = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _finite_or_typed(call: Any) -> None:
    try:
        result = call()
    except rs.ResectError as exc:
        assert str(exc)
        return
    poses = result if isinstance(result, list) else [result]
    for pose in poses:
        assert np.all(np.isfinite(pose.R)) and np.all(np.isfinite(pose.t))


@PROFILE
@given(points=arrays(np.float64, SHAPES, elements=FLOATS), pixels=arrays(np.float64, SHAPES, elements=FLOATS))
def test_solve_pnp_on_arbitrary_arrays(points: np.ndarray, pixels: np.ndarray) -> None:
    _finite_or_typed(lambda: rs.solve_pnp(points, pixels, CAMERA))


@PROFILE
@given(n=st.integers(4, 12), scale=st.sampled_from([1e-7, 1e-3, 1.0, 1e3, 1e7]),
       noise=st.floats(0.0, 50.0), seed=st.integers(0, 2**32), method=st.sampled_from(rs.PNP_METHODS))
def test_solve_pnp_on_scaled_noisy_scenes(n: int, scale: float, noise: float, seed: int, method: str) -> None:
    s = rs.sim.wang_zhao_scene(n=n, noise_px=noise, seed=seed)
    _finite_or_typed(lambda: rs.solve_pnp(scale * s.object_points, s.image_points, CAMERA, method=method))


@PROFILE
@given(points=arrays(np.float64, (8, 3), elements=FLOATS), pixels=arrays(np.float64, (8, 2), elements=FLOATS),
       seed=st.integers(0, 2**64 - 1))
def test_ransac_pnp_on_arbitrary_values(points: np.ndarray, pixels: np.ndarray, seed: int) -> None:
    _finite_or_typed(lambda: rs.ransac_pnp(points, pixels, CAMERA, seed=seed, max_iterations=200))


@PROFILE
@given(points=arrays(np.float64, (6, 3), elements=FLOATS), origins=arrays(np.float64, (6, 3), elements=FLOATS),
       directions=arrays(np.float64, (6, 3), elements=FLOATS))
def test_solve_gpnp_on_arbitrary_values(points: np.ndarray, origins: np.ndarray, directions: np.ndarray) -> None:
    _finite_or_typed(lambda: rs.solve_gpnp(points, rs.Rays(origins, directions)))


@PROFILE
@given(n=st.integers(3, 12), w=st.floats(0.0, 180.0), s=st.floats(0.0, 30.0), seed=st.integers(0, 2**32),
       method=st.sampled_from(rs.GPNP_METHODS))
def test_solve_gpnp_on_noisy_devices(n: int, w: float, s: float, seed: int, method: str) -> None:
    g = rs.sim.chen_chang_scene(n_rays=n, w_deg=w, s_deg=s, seed=seed)
    assert g.rays is not None
    _finite_or_typed(lambda: rs.solve_gpnp(g.object_points, g.rays, method=method))


@PROFILE
@given(params=arrays(np.float64, st.integers(0, 10), elements=FLOATS),
       model=st.sampled_from(["SIMPLE_PINHOLE", "PINHOLE", "SIMPLE_RADIAL", "RADIAL", "OPENCV", "OPENCV_FISHEYE",
                              "FULL_OPENCV", "BOGUS"]))
def test_colmap_camera_from_arbitrary_parameters(params: np.ndarray, model: str) -> None:
    try:
        cam = rs.Camera.colmap(model, params, 640, 480, pixel_origin="corner")
    except rs.ResectError:
        return
    pixels = cam.project(np.array([[0.1, -0.2, 1.0], [0.0, 0.0, 2.0]]))
    assert pixels.shape == (2, 2)
