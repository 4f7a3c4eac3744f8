"""The minimal solvers on their own: Lambda Twist P3P (Persson & Nordberg, ECCV 2018)."""

from __future__ import annotations

from numpy.typing import ArrayLike

from . import _resect
from ._validate import as_points
from .camera import Camera
from .pose import Pose

_p3p = _resect.p3p


def p3p(object_points: ArrayLike, observations: ArrayLike, camera: Camera | None = None) -> list[Pose]:
    """Every real pose (0 to 4) of 3 world points (3, 3) and their observations: unit or non-unit bearings (3, 3)
    in the camera frame, or pixels (3, 2) through ``camera`` (a :class:`resect.Camera`). No refinement and no
    ranking: the exact solutions of the three distance equations, for RANSAC loops and benchmarks."""
    if camera is None:
        try:  # float64 arrays go straight to the core, which checks their shapes and values
            found = _p3p(object_points, observations, None)
        except (TypeError, _resect.InputError):
            found = _p3p(as_points(object_points, "object_points", 3), as_points(observations, "bearings", 3), None)
        return found
    core = getattr(camera, "_core", None)
    if core is None:
        raise _resect.InputError(f"camera must be a resect.Camera, got {type(camera).__name__}")
    try:
        found = _p3p(object_points, observations, core)
    except (TypeError, _resect.InputError):
        found = _p3p(as_points(object_points, "object_points", 3), as_points(observations, "image_points", 2), core)
    return found
