"""The minimal solvers on their own: Lambda Twist P3P (Persson & Nordberg, ECCV 2018)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from . import _resect
from ._validate import as_points, input_error, type_error
from .camera import Camera
from .pose import Pose

_p3p = _resect.p3p


def _no_pose(object_points: ArrayLike, bearings: ArrayLike) -> list[Pose]:
    """P3P found no pose: an InputError when a bearing is zero; bearings of any scale (1e200, 1e-200) scaled to
    their largest component and solved again (the core's norm would overflow or underflow); else no pose."""
    b = as_points(bearings, "bearings", 3)
    scale = np.max(np.abs(b), axis=1)
    if len(b) and not np.all(scale > 0):
        i = int(np.argmin(scale > 0))
        raise input_error(f"bearings row {i} is zero; a bearing needs a direction", reason="not_a_direction",
                          argument="bearings", index=i, value=b[i].tolist())
    if len(b) and np.all(np.isfinite(scale)) and not np.all((scale > 1e-100) & (scale < 1e100)):
        found: list[Pose] = _p3p(as_points(object_points, "object_points", 3), b / scale[:, None], None)
        return found
    return []


def p3p(object_points: ArrayLike, observations: ArrayLike, camera: Camera | None = None) -> list[Pose]:
    """Every real pose (0 to 4) of 3 world points (3, 3) and their observations: unit or non-unit bearings (3, 3)
    in the camera frame, or pixels (3, 2) through ``camera`` (a :class:`resect.Camera`). No refinement and no
    ranking: the exact solutions of the three distance equations, for RANSAC loops and benchmarks."""
    if camera is None:
        try:  # float64 arrays go straight to the core, which checks their shapes and values
            found = _p3p(object_points, observations, None)
        except (TypeError, _resect.InputError):
            object_points, observations = as_points(object_points, "object_points", 3), as_points(observations,
                                                                                                "bearings", 3)
            found = _p3p(object_points, observations, None)
        return found or _no_pose(object_points, observations)
    if not isinstance(camera, Camera):
        raise type_error(f"camera must be a resect.Camera, got {type(camera).__name__}", argument="camera")
    core = camera._core
    try:
        found = _p3p(object_points, observations, core)
    except (TypeError, _resect.InputError):
        found = _p3p(as_points(object_points, "object_points", 3), as_points(observations, "image_points", 2), core)
    return found
