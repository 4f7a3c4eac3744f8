"""Robust pose with outliers: LO-RANSAC (MSAC scoring, adaptive stopping, optional PROSAC ordering) with P3P or
NP3P samples, local optimization by Levenberg-Marquardt, and a final refit on the inliers."""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike

from . import _resect
from ._validate import (MAX_ITERATIONS, as_array, as_count, as_float, as_points, as_positive_float, as_seed,
                        input_error, instance_of)
from . import lines as _lines
from .camera import Camera
from .gpnp import GpnpScale, _scale_is_unknown
from .pose import Pose
from .prior import with_gravity
from .rays import Rays


def _options(threshold: float, confidence: float, max_iterations: int, min_iterations: int, seed: int | None,
             scores: ArrayLike | None, threshold_name: str) -> tuple[float, float, int, int, int, list[float] | None]:
    # the core checks the threshold (finite and > 0), the confidence (in (0, 1)) and the scores (one finite score
    # per correspondence)
    thr = as_float(threshold, threshold_name)
    conf = as_float(confidence, "confidence")
    n_max = as_count(max_iterations, "max_iterations", 1, MAX_ITERATIONS)
    n_min = as_count(min_iterations, "min_iterations", 0, MAX_ITERATIONS)
    s = as_seed(seed)
    sc: list[float] | None = None
    if scores is not None:
        sc = as_array(np.ravel(scores), "scores", finite=False).tolist()
    return thr, conf, n_max, n_min, s, sc




def _sigma(value: float | None, name: str) -> float | None:
    return None if value is None else as_positive_float(value, name)


def ransac_pnp(object_points: ArrayLike, image_points: ArrayLike, camera: Camera, threshold_px: float = 3.5,
               confidence: float = 0.9999, max_iterations: int = 10000, min_iterations: int = 20,
               scores: ArrayLike | None = None, seed: int | None = 0, sigma_px: float | None = None,
               gravity: ArrayLike | None = None, gravity_sigma_deg: float = 1.0,
               unknown: Literal["focal", "focal+radial"] | None = None, lines: Any = None) -> Pose:
    """The pose of a central camera from matches with outliers. ``threshold_px``: inlier bound on the
    reprojection error (px; 3.5 keeps 99.8 % of inliers under 1 px Gaussian noise). ``scores``: match qualities
    (higher is better) for PROSAC ordering. ``seed`` (default 0, as every seed of resect): the same seed gives the
    same answer, bit for bit; pass a different seed for different samples (``None`` draws one from the operating
    system's entropy). ``max_iterations`` in [1, 10^6], ``min_iterations`` in [0, 10^6].
    The pose carries ``inliers`` (bool mask), ``rms`` over the inliers and ``stats`` (iterations, inliers,
    refinements, best_score, time_seconds). ``pose.covariance`` is computed on the inliers, with ``sigma_px`` when
    given, else the a-posteriori variance factor (see :class:`Pose`).

    ``gravity=(g_camera, g_world)`` with ``gravity_sigma_deg`` (0: exact), as in :func:`solve_pnp`: samples of two
    points through the upright solver, far fewer than three-point samples need at high outlier rates, and every
    refinement with the gravity prior (weighted with ``sigma_px``, default 1 px).

    ``unknown="focal"``: the focal length is estimated too (``camera`` a pinhole guess; samples of five points
    through P5Pf, then the pose with the focal length on the inliers): ``pose.camera`` and ``pose.intrinsics_std``
    as in :func:`solve_pnp`. ``unknown="focal+radial"``: the division coefficient too (P5Pfr samples; seven
    points at least).

    ``lines=(line_points, line_pixels)`` as in :func:`solve_pnp`: samples of three features (3 points, 2 points
    and a line, a point and 2 lines or 3 lines), a line an inlier when both its ends are within ``threshold_px``
    of the plane of its world line, then the pose on every inlier; ``pose.inliers`` is the points' mask and
    ``pose.line_inliers`` the lines'. ``scores`` then hold the points' scores, then the lines'. Four features at
    least."""
    instance_of(camera, Camera, "camera", "resect.Camera")
    if lines is not None:
        _lines.refuse_with_lines(unknown=unknown is not None, gravity=gravity is not None)
        opts = _options(threshold_px, confidence, max_iterations, min_iterations, seed, scores, "threshold_px")
        return _lines.ransac(object_points, image_points, camera, lines, opts, _sigma(sigma_px, "sigma_px"))
    obj = as_points(object_points, "object_points", 3)  # the compiled module checks the values and the counts
    img = as_points(image_points, "image_points", 2)
    opts = _options(threshold_px, confidence, max_iterations, min_iterations, seed, scores, "threshold_px")
    if unknown is not None:
        if unknown not in ("focal", "focal+radial"):
            raise input_error(f"unknown must be 'focal' or 'focal+radial', got {unknown!r}", argument="unknown")
        if gravity is not None or scores is not None:
            raise input_error(f"unknown={unknown!r} cannot be combined with gravity or scores",
                              argument="gravity" if gravity is not None else "scores")
        thr, conf, n_max, n_min, seed_value, _ = opts
        pose, core, focal_std, division_std = _resect.ransac_pnp_intrinsics(
            obj, img, camera._core, thr, conf, n_max, n_min, seed_value, unknown)
        pose.camera = Camera(core)
        std = {} if focal_std is None else {"fx": focal_std, "fy": focal_std}
        if unknown == "focal+radial" and division_std is not None:
            std["k"] = division_std
        pose.intrinsics_std = std or None
        return pose
    prior = None if gravity is None else with_gravity(None, gravity, gravity_sigma_deg)
    return _resect.ransac_pnp(obj, img, camera._core, *opts, _sigma(sigma_px, "sigma_px"), prior)


def ransac_gpnp(object_points: ArrayLike, rays: Rays, threshold: float = 0.01, confidence: float = 0.9999,
                max_iterations: int = 10000, min_iterations: int = 20, scores: ArrayLike | None = None,
                seed: int | None = 0, sigma_rad: float | None = None, scale: GpnpScale = "known") -> Pose:
    """The pose of a generalized device from point-ray matches with outliers (gP3P samples, the solutions of NP3P;
    angular LM).
    ``seed``: default 0, as for :func:`ransac_pnp`.
    ``threshold``: inlier bound on the angle between a ray and its point (radians). ``pose.covariance`` on the
    inliers' angular residuals, with ``sigma_rad`` when given, else the a-posteriori variance factor.
    ``scale="unknown"``: the world points in units of their own, as :func:`solve_gpnp`: gP4Ps samples of four,
    then the pose with the scale on the inliers; ``pose.scale``, ``pose.scale_std`` and ``pose.ambiguous`` (a
    scale not pinned to 25 %) are set. Five correspondences at least."""
    instance_of(rays, Rays, "rays", "resect.Rays")
    obj = as_points(object_points, "object_points", 3)  # the core checks the values and one ray per point
    opts = _options(threshold, confidence, max_iterations, min_iterations, seed, scores, "threshold")
    sigma = _sigma(sigma_rad, "sigma_rad")
    if _scale_is_unknown(scale):
        pose, estimated, std, ambiguous = _resect.ransac_gpnp_scaled(obj, rays.origins, rays.directions, *opts,
                                                                     sigma)
        pose.scale, pose.scale_std, pose.ambiguous = estimated, std, ambiguous
        return pose
    return _resect.ransac_gpnp(obj, rays.origins, rays.directions, *opts, sigma)
