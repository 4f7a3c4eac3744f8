"""Pose from points and lines: world lines (two points on each) seen as image segments (two pixels on each),
alone or with point correspondences, through :func:`resect.solve_pnp` and :func:`resect.ransac_pnp` with
``lines=``."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _resect
from ._validate import as_array, as_count, as_open_unit, as_points, input_error, type_error
from .camera import Camera
from .pose import Pose


def line_arrays(lines: Any) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``lines=(line_points, line_pixels)`` as the core's rows: ``line_points`` (M, 2, 3), two world points on
    each line (any two distinct points of it; the residuals are the segment ends' noise when they are the points
    the ends see), and ``line_pixels`` (M, 2, 2), the two pixels of each image segment; (M, 6) and (M, 4) too."""
    if not isinstance(lines, (tuple, list)) or len(lines) != 2:
        raise type_error("lines must be a pair (line_points (M, 2, 3), line_pixels (M, 2, 2))", argument="lines")
    world, pixels = _pairs(lines[0], "line_points", 3), _pairs(lines[1], "line_pixels", 2)
    if len(world) != len(pixels):
        raise input_error(f"lines has {len(world)} world lines but {len(pixels)} image segments; give one segment "
                          f"per line", argument="lines")
    return np.ascontiguousarray(world), np.ascontiguousarray(pixels)


def _pairs(value: Any, name: str, columns: int) -> NDArray[np.float64]:
    """(M, 2, columns) or (M, 2 columns) rows as (M, 2 columns) float64."""
    try:
        a = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise type_error(f"{name} must be an array of shape (M, 2, {columns}), got {type(value).__name__}",
                         argument=name) from None
    if a.ndim == 3 and a.shape[1:] == (2, columns):
        a = a.reshape(len(a), 2 * columns)
    if a.ndim != 2 or a.shape[1] != 2 * columns:
        raise input_error(f"{name} has shape {a.shape}; expected (M, 2, {columns}) or (M, {2 * columns})",
                          argument=name)
    return as_array(a, name, columns=2 * columns, finite=False)


def _points(object_points: ArrayLike | None, image_points: ArrayLike | None
            ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    if object_points is None and image_points is None:
        return np.zeros((0, 3)), np.zeros((0, 2))
    return as_points(object_points, "object_points", 3), as_points(image_points, "image_points", 2)


def refuse_with_lines(**given: Any) -> None:
    """An error naming the first argument that points and lines do not take."""
    for name, value in given.items():
        if value:
            raise input_error(f"{name} cannot be combined with lines (the pose from points and lines takes the "
                              f"method 'auto', the loss and sigma_px)", argument=name)


def solve(object_points: ArrayLike | None, image_points: ArrayLike | None, camera: Camera, lines: Any,
          max_iterations: int, sigma: float | None, ambiguity_significance: float, loss: tuple[str, float],
          first_only: bool) -> list[Pose]:
    """Every distinct pose of the points and lines, best first (see :func:`resect.solve_pnp`); ``sigma`` and the
    loss (its name and scale in pixels) checked by the caller."""
    obj, img = _points(object_points, image_points)
    world, pixels = line_arrays(lines)
    n_max = as_count(max_iterations, "max_iterations", 1, 10**6)
    alpha = as_open_unit(ambiguity_significance, "ambiguity_significance")
    name, scale = loss
    found: list[Pose] = _resect.solve_pnpl(obj, img, world, pixels, camera._core, n_max, sigma, alpha, first_only,
                                           name, scale)
    return found


def ransac(object_points: ArrayLike | None, image_points: ArrayLike | None, camera: Camera, lines: Any,
           options: tuple[float, float, int, int, int, list[float] | None], sigma_px: float | None) -> Pose:
    """The robust pose of points and lines (see :func:`resect.ransac_pnp`)."""
    obj, img = _points(object_points, image_points)
    world, pixels = line_arrays(lines)
    pose, line_inliers, ambiguous = _resect.ransac_pnpl(obj, img, world, pixels, camera._core, *options, sigma_px)
    pose.line_inliers = np.asarray(line_inliers, dtype=bool)
    pose.ambiguous = ambiguous
    return pose
