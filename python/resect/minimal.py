"""The minimal solvers on their own, every real solution without refinement or ranking (for RANSAC loops and
benchmarks): Lambda Twist P3P (Persson & Nordberg, ECCV 2018), the 1D radial camera, the focal length with and
without a division distortion, the generalized three-point pose and the pose with the world's scale, the upright
(known gravity) solvers and the solvers with lines."""

from __future__ import annotations

from typing import Any, cast

import numpy as np
from numpy.typing import ArrayLike

from . import _resect
from ._validate import as_points, input_error, instance_of, type_error
from .camera import Camera
from .pose import Pose
from .rays import Rays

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


def _rows(value: ArrayLike, name: str, columns: int) -> np.ndarray:
    return np.ascontiguousarray(as_points(value, name, columns), dtype=np.float64)


def _gravity_pair(gravity: ArrayLike) -> tuple[list[float], list[float]]:
    """``(g_camera, g_world)``, two finite non-zero 3-vectors; an error names ``gravity``."""
    pair = np.asarray(gravity, dtype=np.float64) if not isinstance(gravity, str) else None
    if pair is None or pair.shape != (2, 3) or not np.all(np.isfinite(pair)) or not np.all(np.any(pair, axis=1)):
        raise input_error(f"gravity must be (g_camera, g_world), two finite non-zero 3-vectors; got {gravity!r}",
                          argument="gravity")
    return pair[0].tolist(), pair[1].tolist()


def p5p_radial(object_points: ArrayLike, image_points: ArrayLike) -> list[Pose]:
    """Every 1D radial camera (0 to 4) of 5 world points and their pixels relative to the distortion centre
    (principal point): the first two rows of ``[R | t]``, whatever the radial distortion and focal length; ``t[2]``
    is 0 (a radial camera does not see depth along its axis). Thirthala & Pollefeys; Kukelova et al., ICCV 2013."""
    try:
        found: list[Pose] = _resect.p5p_radial(object_points, image_points)
    except (TypeError, _resect.InputError):
        found = _resect.p5p_radial(_rows(object_points, "object_points", 3), _rows(image_points, "image_points", 2))
    return found


def p4pf(object_points: ArrayLike, image_points: ArrayLike) -> list[tuple[Pose, float]]:
    """Every pose with the focal length (px) of 4 world points (not coplanar) and their pixels relative to the
    principal point (square pixels): ``(pose, focal)`` pairs. Bujnak, Kukelova & Pajdla 2008, solved by the
    intersection of three quadrics (Kukelova, Heller & Fitzgibbon, CVPR 2016)."""
    try:  # float64 arrays go straight to the core
        found: list[tuple[Pose, float]] = _resect.p4pf(object_points, image_points)
    except (TypeError, _resect.InputError):
        found = _resect.p4pf(_rows(object_points, "object_points", 3), _rows(image_points, "image_points", 2))
    return found


def p5pf(object_points: ArrayLike, image_points: ArrayLike) -> list[tuple[Pose, float]]:
    """Every pose with the focal length (px) of 5 world points and their pixels relative to the principal point
    (square pixels): ``(pose, focal)`` pairs. Kukelova, Bujnak & Pajdla, ICCV 2013."""
    found = _resect.p5pfr(_rows(object_points, "object_points", 3), _rows(image_points, "image_points", 2), False)
    return [(pose, focal) for pose, focal, _ in found]


def p5pfr(object_points: ArrayLike, image_points: ArrayLike) -> list[tuple[Pose, float, float]]:
    """Every pose with the focal length (px) and the division coefficient ``k`` (on normalized coordinates, as the
    ``division`` camera has it) of 5 world points and their pixels relative to the principal point:
    ``(pose, focal, k)``. Kukelova, Bujnak & Pajdla, ICCV 2013."""
    found: list[tuple[Pose, float, float]] = _resect.p5pfr(_rows(object_points, "object_points", 3),
                                                           _rows(image_points, "image_points", 2), True)
    return found


def up2p(object_points: ArrayLike, bearings: ArrayLike, gravity: ArrayLike) -> list[Pose]:
    """Every upright pose (0 to 2) of 2 world points and their bearings (camera frame) with gravity known:
    ``gravity=(g_camera, g_world)`` as in :func:`solve_pnp`. Kukelova, Bujnak & Pajdla, ACCV 2010."""
    try:  # float64 arrays and a pair of 3-lists go straight to the core
        gc, gw = cast(Any, gravity)
        found: list[Pose] = _resect.up2p(object_points, bearings, gc, gw)
    except (TypeError, ValueError, _resect.InputError):
        gc, gw = _gravity_pair(gravity)
        found = _resect.up2p(_rows(object_points, "object_points", 3), _rows(bearings, "bearings", 3), gc, gw)
    return found


def ugp2p(object_points: ArrayLike, rays: Rays, gravity: ArrayLike) -> list[Pose]:
    """Every upright pose (0 to 2) of a generalized device from 2 world points on 2 of its rays, gravity known
    in the device and the world (``gravity=(g_device, g_world)``)."""
    instance_of(rays, Rays, "rays", "resect.Rays")
    try:
        gc, gw = cast(Any, gravity)
        found: list[Pose] = _resect.ugp2p(object_points, rays.origins, rays.directions, gc, gw)
    except (TypeError, ValueError, _resect.InputError):
        gc, gw = _gravity_pair(gravity)
        found = _resect.ugp2p(_rows(object_points, "object_points", 3), rays.origins, rays.directions, gc, gw)
    return found


def _lines_call(name: str, arrays: dict[str, ArrayLike]) -> list[Pose]:
    """A line solver of the core on float64 rows (converted and named when they are not)."""
    fn = getattr(_resect, name)
    try:
        found: list[Pose] = fn(*arrays.values())
    except (TypeError, _resect.InputError):
        found = fn(*(_rows(v, k, 3) for k, v in arrays.items()))
    return found


def p3ll(lines: ArrayLike, line_points: ArrayLike, line_directions: ArrayLike) -> list[Pose]:
    """Every pose of 3 image lines and the 3 world lines they image. An image line is the normal of the plane
    through the camera centre that holds it (camera frame: ``l . x = 0`` for its points' bearings ``x``); a world
    line is a point on it and its direction. On three quadrics (Kukelova, Heller & Fitzgibbon, CVPR 2016)."""
    return _lines_call("p3ll", {"lines": lines, "line_points": line_points, "line_directions": line_directions})


def p6lp(lines: ArrayLike, object_points: ArrayLike) -> list[Pose]:
    """Every pose of 6 image lines (plane normals, as for :func:`p3ll`) through the images of 6 world points."""
    return _lines_call("p6lp", {"lines": lines, "object_points": object_points})


def p2p1ll(bearings: ArrayLike, object_points: ArrayLike, lines: ArrayLike, line_points: ArrayLike,
           line_directions: ArrayLike) -> list[Pose]:
    """Every pose of 2 points (bearings and world points) and 1 image line of a world line (rows of one)."""
    return _lines_call("p2p1ll", {"bearings": bearings, "object_points": object_points, "lines": lines,
                                  "line_points": line_points, "line_directions": line_directions})


def p1p2ll(bearings: ArrayLike, object_points: ArrayLike, lines: ArrayLike, line_points: ArrayLike,
           line_directions: ArrayLike) -> list[Pose]:
    """Every pose of 1 point (a row each) and 2 image lines of world lines."""
    return _lines_call("p1p2ll", {"bearings": bearings, "object_points": object_points, "lines": lines,
                                  "line_points": line_points, "line_directions": line_directions})


def gp3p(object_points: ArrayLike, rays: Rays) -> list[Pose]:
    """Every pose (0 to 8) of a generalized device from 3 world points on 3 of its rays: the solutions of
    :func:`resect.np3p` (Chen & Chang) by the faster intersection of three quadrics (Kukelova, Heller &
    Fitzgibbon, CVPR 2016)."""
    instance_of(rays, Rays, "rays", "resect.Rays")
    try:
        found: list[Pose] = _resect.gp3p(object_points, rays.origins, rays.directions)
    except (TypeError, _resect.InputError):
        found = _resect.gp3p(_rows(object_points, "object_points", 3), rays.origins, rays.directions)
    return found


def gp4ps(object_points: ArrayLike, rays: Rays) -> list[tuple[Pose, float]]:
    """Every pose with the world's scale of a generalized device from 4 world points on 4 of its rays:
    ``(pose, scale)``, the device seeing ``scale R X + t`` (the minimal case of
    ``solve_gpnp(..., scale="unknown")``)."""
    instance_of(rays, Rays, "rays", "resect.Rays")
    try:
        found: list[tuple[Pose, float]] = _resect.gp4ps(object_points, rays.origins, rays.directions)
    except (TypeError, _resect.InputError):
        found = _resect.gp4ps(_rows(object_points, "object_points", 3), rays.origins, rays.directions)
    return found


def ugp3ps(object_points: ArrayLike, rays: Rays, gravity: ArrayLike) -> list[tuple[Pose, float]]:
    """Every upright pose with the world's scale of a generalized device from 3 world points on 3 of its rays,
    gravity known in the device and the world: ``(pose, scale)``, the device seeing ``scale R X + t``."""
    instance_of(rays, Rays, "rays", "resect.Rays")
    try:
        gc, gw = cast(Any, gravity)
        found: list[tuple[Pose, float]] = _resect.ugp3ps(object_points, rays.origins, rays.directions, gc, gw)
    except (TypeError, ValueError, _resect.InputError):
        gc, gw = _gravity_pair(gravity)
        found = _resect.ugp3ps(_rows(object_points, "object_points", 3), rays.origins, rays.directions, gc, gw)
    return found


def up4pl(bearings: ArrayLike, line_points: ArrayLike, line_directions: ArrayLike,
          gravity: ArrayLike) -> list[Pose]:
    """Every upright pose of 4 bearings of points that lie on 4 known world lines (a point and a direction each),
    gravity known: ``gravity=(g_camera, g_world)``. Sweeney, Flynn & Turk, 3DV 2014."""
    try:
        gc, gw = cast(Any, gravity)
        found: list[Pose] = _resect.up4pl(bearings, line_points, line_directions, gc, gw)
    except (TypeError, ValueError, _resect.InputError):
        gc, gw = _gravity_pair(gravity)
        found = _resect.up4pl(_rows(bearings, "bearings", 3), _rows(line_points, "line_points", 3),
                              _rows(line_directions, "line_directions", 3), gc, gw)
    return found


def up1p2pl(bearings: ArrayLike, object_points: ArrayLike, line_bearings: ArrayLike, line_points: ArrayLike,
            line_directions: ArrayLike, gravity: ArrayLike) -> list[Pose]:
    """Every upright pose of 1 point (rows of one) and 2 bearings of points on known world lines, gravity known."""
    try:
        gc, gw = cast(Any, gravity)
        found: list[Pose] = _resect.up1p2pl(bearings, object_points, line_bearings, line_points, line_directions,
                                            gc, gw)
    except (TypeError, ValueError, _resect.InputError):
        gc, gw = _gravity_pair(gravity)
        found = _resect.up1p2pl(_rows(bearings, "bearings", 3), _rows(object_points, "object_points", 3),
                                _rows(line_bearings, "line_bearings", 3), _rows(line_points, "line_points", 3),
                                _rows(line_directions, "line_directions", 3), gc, gw)
    return found
