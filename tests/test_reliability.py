"""The bad-input catalogue of docs/reliability.md, one test per row and entry point.

Every public entry point either raises a typed error (a subclass of rs.ResectError whose message names the
argument at fault) or returns a correct answer; never another exception, a NaN pose or a confident wrong pose.
An entry point is one line of ``CENTRAL`` or ``GENERALIZED``; a row of the catalogue is one line of
``CENTRAL_ROWS`` or ``GENERALIZED_ROWS`` (its id is the row's name in the docs table).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, replace
from typing import Any, Callable

import numpy as np
import pytest

import resect as rs

from common import ROOT


# --- problems -------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Central:
    points: Any
    pixels: Any
    camera: Any
    truth: rs.Pose
    coplanar: bool = False


@dataclass(frozen=True)
class Generalized:
    points: Any
    origins: Any
    directions: Any
    truth: rs.Pose


def central(coplanar: bool = False, n: int = 10) -> Central:
    s = rs.sim.wang_zhao_scene(n=n, noise_px=0.0, coplanar=coplanar, seed=4)
    return Central(s.object_points, s.image_points, s.camera, s.pose_true, coplanar)


def generalized(n: int = 10) -> Generalized:
    s = rs.sim.chen_chang_scene(n_rays=n, w_deg=50.0, s_deg=0.0, seed=4)
    assert s.rays is not None
    return Generalized(s.object_points, s.rays.origins, s.rays.directions, s.pose_true)


def similar(p: Central, scale: float, offset: float) -> Central:
    """The same problem in a world scaled by ``scale`` and shifted by ``offset`` along every axis."""
    d = np.full(3, offset)
    R, t = p.truth.R, scale * p.truth.t - p.truth.R @ d
    return replace(p, points=scale * p.points + d, truth=rs.Pose(R, t))


def integer_valued(p: Central) -> Central:
    """Integer object points (the world in centimetres, rounded) with exact pixels."""
    q = similar(p, 100.0, 0.0)
    pts = np.round(q.points).astype(np.int64)
    return replace(q, points=pts, pixels=q.camera.project(q.truth.transform(pts.astype(float))))


def with_value(a: Any, index: tuple[int, int], value: float) -> np.ndarray:
    b = np.array(a, dtype=float)
    b[index] = value
    return b


# --- entry points: one line each -------------------------------------------------------------------------------

def _method(m: str) -> Callable[[Central], Any]:
    return lambda p: rs.solve_pnp(p.points, p.pixels, p.camera, method=m)


CENTRAL: dict[str, Callable[[Central], Any]] = {
    **{f"solve_pnp[{m}]": _method(m) for m in rs.PNP_METHODS},
    "solve_pnp_all": lambda p: rs.solve_pnp_all(p.points, p.pixels, p.camera)[0],
    "refine_pose": lambda p: rs.refine_pose(p.truth, p.points, p.pixels, p.camera),
    "ransac_pnp": lambda p: rs.ransac_pnp(p.points, p.pixels, p.camera, seed=1),
}
PLANAR_ONLY = {"solve_pnp[rpp]", "solve_pnp[ippe]"}
#: The fewest points each entry accepts where that is not 4 ("too-few" gives one less).
MIN_POINTS = {"solve_pnp[dlt]": 6, "solve_pnp[p3p]": 3, "solve_pnp[sqpnp]": 3, "refine_pose": 3,
              "np3p": 3, "refine_gpnp": 3}


def _gmethod(m: str) -> Callable[[Generalized], Any]:
    return lambda g: rs.solve_gpnp(g.points, rs.Rays(g.origins, g.directions), method=m)


GENERALIZED: dict[str, Callable[[Generalized], Any]] = {
    **{f"solve_gpnp[{m}]": _gmethod(m) for m in rs.GPNP_METHODS if m != "np3p"},
    "np3p": lambda g: rs.np3p(g.points, rs.Rays(g.origins, g.directions)),
    "refine_gpnp": lambda g: rs.refine_gpnp(g.truth, g.points, rs.Rays(g.origins, g.directions)),
    "ransac_gpnp": lambda g: rs.ransac_gpnp(g.points, rs.Rays(g.origins, g.directions), seed=1),
}
#: Algorithm 1 alone uses the perspective approximation: close, not exact, on noise-free data.
APPROXIMATE = {"solve_gpnp[chen-chang-init]": 5.0}


# --- the catalogue: one line a row ----------------------------------------------------------------------------

@dataclass(frozen=True)
class Row:
    make: Callable[[Any], Any]  # the corrupted problem from a good one
    expect: str                 # "correct", "input", "degenerate", "typed" (any ResectError) or "finite"
    words: str = ""             # a word the message must contain (case-insensitive)


CENTRAL_ROWS: dict[str, Row] = {
    "shape-columns": Row(lambda p: replace(p, points=np.hstack([p.points, p.points[:, :1]])), "input", "shape"),
    "shape-1d": Row(lambda p: replace(p, pixels=np.ravel(p.pixels)), "input", "shape"),
    "shape-3d": Row(lambda p: replace(p, points=np.asarray(p.points)[:, :, None]), "input", "shape"),
    "opencv-layouts": Row(lambda p: replace(p, points=np.asarray(p.points)[None],
                                            pixels=np.asarray(p.pixels)[:, None, :]), "correct"),
    "dtype-string": Row(lambda p: replace(p, points=np.asarray(p.points).astype(str)), "input", "dtype"),
    "dtype-object": Row(lambda p: replace(p, points=[[1.0, 2.0], [3.0]]), "input", "object_points"),
    "dtype-complex": Row(lambda p: replace(p, points=np.asarray(p.points) + 0j), "input", "complex"),
    "dtype-integer": Row(integer_valued, "correct"),
    "dtype-float32": Row(lambda p: replace(p, pixels=np.asarray(p.pixels, dtype=np.float32)), "correct"),
    "fortran-order": Row(lambda p: replace(p, points=np.asfortranarray(p.points)), "correct"),
    "non-contiguous": Row(lambda p: replace(p, points=np.repeat(p.points, 2, axis=0)[::2]), "correct"),
    "nan-points": Row(lambda p: replace(p, points=with_value(p.points, (2, 1), np.nan)), "input", "non-finite"),
    "inf-pixels": Row(lambda p: replace(p, pixels=with_value(p.pixels, (3, 0), np.inf)), "input", "non-finite"),
    "empty": Row(lambda p: replace(p, points=np.zeros((0, 3)), pixels=np.zeros((0, 2))), "input", "point"),
    "too-few": Row(lambda p: p, "input", "point"),  # cut to one point less than the entry needs
    "mismatched-counts": Row(lambda p: replace(p, pixels=p.pixels[:-1]), "input", "rows"),
    "duplicate-points": Row(lambda p: replace(p, points=np.repeat(p.points[:1], len(p.points), axis=0)), "typed"),
    "collinear": Row(lambda p: replace(p, points=np.linspace(0, 1, len(p.points))[:, None] * [[1.0, 2.0, 3.0]]),
                     "degenerate", "collinear"),
    "point-behind-camera": Row(lambda p: replace(p, points=with_value(p.points, (0, 2), -50.0)), "finite"),
    "huge-coordinates": Row(lambda p: similar(p, 1e7, 0.0), "correct"),
    "tiny-coordinates": Row(lambda p: similar(p, 1e-7, 0.0), "correct"),
    "far-from-origin": Row(lambda p: similar(p, 1.0, 1e7), "correct"),
    "not-a-camera": Row(lambda p: replace(p, camera=None), "input", "camera"),
}

GENERALIZED_ROWS: dict[str, Row] = {
    "shape-columns": Row(lambda g: replace(g, points=np.hstack([g.points, g.points[:, :1]])), "input", "shape"),
    "nan-points": Row(lambda g: replace(g, points=with_value(g.points, (1, 1), np.nan)), "input", "non-finite"),
    "inf-origins": Row(lambda g: replace(g, origins=with_value(g.origins, (2, 0), np.inf)), "input", "non-finite"),
    "empty": Row(lambda g: replace(g, points=np.zeros((0, 3)), origins=np.zeros((0, 3)),
                                   directions=np.zeros((0, 3))), "input"),
    "too-few": Row(lambda g: g, "input"),  # cut to one point less than the entry needs
    "mismatched-counts": Row(lambda g: replace(g, points=g.points[:-1]), "input"),
    "zero-direction": Row(lambda g: replace(g, directions=with_value(with_value(with_value(
        g.directions, (0, 0), 0.0), (0, 1), 0.0), (0, 2), 0.0)), "input", "direction"),
    "all-rays-parallel": Row(lambda g: replace(g, directions=np.tile([[0.0, 0.0, 1.0]], (len(g.points), 1))),
                             "degenerate", "parallel"),
    "collinear": Row(lambda g: replace(g, points=np.linspace(0, 1, len(g.points))[:, None] * [[1.0, 2.0, 3.0]]),
                     "degenerate", "collinear"),
    "fortran-order": Row(lambda g: replace(g, points=np.asfortranarray(g.points)), "correct"),
    "non-contiguous": Row(lambda g: replace(g, directions=np.repeat(g.directions, 2, axis=0)[::2]), "correct"),
}


# --- the checks --------------------------------------------------------------------------------------------------

def _first(result: Any) -> rs.Pose:
    return result[0] if isinstance(result, list) else result


def _rotation_error_deg(truth: rs.Pose, result: Any) -> float:
    """The smallest rotation error over the returned poses (np3p returns all of them)."""
    poses = result if isinstance(result, list) else [result]
    return min(rs.metrics.rotation_angle_deg(truth.R, p.R) for p in poses)


def _check(name: str, row: Row, problem: Any, call: Callable[[Any], Any], truth: rs.Pose,
           tolerance_deg: float) -> None:
    try:
        result = call(problem)
    except rs.ResectError as exc:
        message = str(exc)
        assert row.expect != "correct", f"{name}: refused a valid input: {message}"
        if row.expect == "input":
            assert isinstance(exc, rs.InputError), f"{name}: {type(exc).__name__}: {message}"
        if row.expect == "degenerate":
            assert isinstance(exc, rs.DegenerateError), f"{name}: {type(exc).__name__}: {message}"
        assert len(message) > 20, f"{name}: message too short: {message!r}"
        assert row.words.lower() in message.lower(), f"{name}: message does not say {row.words!r}: {message}"
        return
    pose = _first(result)
    assert np.all(np.isfinite(pose.R)) and np.all(np.isfinite(pose.t)), f"{name}: non-finite pose"
    assert row.expect in ("correct", "finite"), f"{name}: accepted an input it should refuse ({row.expect})"
    if row.expect == "correct":
        assert _rotation_error_deg(truth, result) < tolerance_deg, f"{name}: wrong pose"


def _central_case(entry: str, row_id: str) -> tuple[Central, float]:
    good = central(coplanar=entry in PLANAR_ONLY)
    tolerance = 1e-3 if row_id == "dtype-float32" else 1e-6
    return CENTRAL_ROWS[row_id].make(good), tolerance


@pytest.mark.parametrize("row_id", sorted(CENTRAL_ROWS))
@pytest.mark.parametrize("entry", sorted(CENTRAL))
def test_central_catalogue(entry: str, row_id: str) -> None:
    problem, tolerance = _central_case(entry, row_id)
    if row_id == "too-few":
        k = MIN_POINTS.get(entry, 4) - 1
        problem = replace(problem, points=problem.points[:k], pixels=problem.pixels[:k])
    _check(f"{entry} / {row_id}", CENTRAL_ROWS[row_id], problem, CENTRAL[entry], problem.truth, tolerance)


@pytest.mark.parametrize("row_id", sorted(GENERALIZED_ROWS))
@pytest.mark.parametrize("entry", sorted(GENERALIZED))
def test_generalized_catalogue(entry: str, row_id: str) -> None:
    problem = GENERALIZED_ROWS[row_id].make(generalized(n=3 if entry == "np3p" else 10))
    if row_id == "too-few":
        k = MIN_POINTS.get(entry, 4) - 1
        problem = replace(problem, points=problem.points[:k], origins=problem.origins[:k],
                          directions=problem.directions[:k])
    _check(f"{entry} / {row_id}", GENERALIZED_ROWS[row_id], problem, GENERALIZED[entry], problem.truth,
           APPROXIMATE.get(entry, 1e-6))


# --- options and parameters ---------------------------------------------------------------------------------------

def _raises_input(call: Callable[[], Any], words: str) -> None:
    with pytest.raises(rs.InputError) as info:
        call()
    assert words.lower() in str(info.value).lower(), str(info.value)


@pytest.mark.parametrize("seed", [-1, 2**64, 1.5, "a", [1]])
def test_seed_out_of_range(seed: Any) -> None:
    p, g = central(), generalized()
    _raises_input(lambda: rs.ransac_pnp(p.points, p.pixels, p.camera, seed=seed), "seed")
    _raises_input(lambda: rs.ransac_gpnp(g.points, rs.Rays(g.origins, g.directions), seed=seed), "seed")
    _raises_input(lambda: rs.sim.wang_zhao_scene(n=6, seed=seed), "seed")


@pytest.mark.parametrize("threshold", [0.0, -1.0, np.nan, np.inf])
def test_threshold_not_positive(threshold: float) -> None:
    p, g = central(), generalized()
    _raises_input(lambda: rs.ransac_pnp(p.points, p.pixels, p.camera, threshold_px=threshold), "threshold")
    _raises_input(lambda: rs.ransac_gpnp(g.points, rs.Rays(g.origins, g.directions), threshold=threshold),
                  "threshold")


@pytest.mark.parametrize("kwargs, words", [({"confidence": 1.0}, "confidence"), ({"confidence": 0.0}, "confidence"),
                                           ({"max_iterations": 0}, "iterations")])
def test_ransac_options(kwargs: dict, words: str) -> None:
    p = central()
    _raises_input(lambda: rs.ransac_pnp(p.points, p.pixels, p.camera, **kwargs), words)


@pytest.mark.parametrize("fx, cx, words", [(0.0, 320.0, "fx"), (-800.0, 320.0, "fx"), (np.nan, 320.0, "fx"),
                                           (800.0, np.inf, "cx")])
def test_camera_parameters_not_finite_or_zero(fx: float, cx: float, words: str) -> None:
    _raises_input(lambda: rs.Camera.pinhole(fx, 800.0, cx, 240.0), words)


def test_distortion_not_invertible_in_the_image() -> None:
    """A strong negative k1 folds the image over: pixels beyond the fold have no bearing on the central branch."""
    K = np.array([[800.0, 0.0, 319.5], [0.0, 800.0, 239.5], [0.0, 0.0, 1.0]])
    cam = rs.Camera.opencv(K, [-2.0, 0.0, 0.0, 0.0], width=640, height=480)
    p = central()
    corner = np.array([[0.0, 0.0], [639.0, 479.0], [639.0, 0.0], [0.0, 479.0]])
    pixels = np.vstack([p.pixels[:6], corner])
    points = np.vstack([p.points[:6], p.points[:4] + 5.0])
    with pytest.raises(rs.InputError) as info:
        rs.solve_pnp(points, pixels, cam)
    assert "distortion" in str(info.value).lower() or "undistort" in str(info.value).lower(), str(info.value)


# --- the docs list exactly these rows ----------------------------------------------------------------------------

def test_docs_catalogue_matches_the_tests() -> None:
    text = (ROOT / "docs" / "reliability.md").read_text()
    documented = set(re.findall(r"^\| `([a-z0-9-]+)` \|", text, re.M))
    tested = set(CENTRAL_ROWS) | set(GENERALIZED_ROWS) | {
        "seed-out-of-range", "threshold-not-positive", "ransac-options", "camera-parameters",
        "distortion-not-invertible"}
    assert documented == tested, (sorted(documented - tested), sorted(tested - documented))
