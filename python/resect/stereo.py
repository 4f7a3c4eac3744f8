"""Non-central devices described by a ray map, and stereo with two posed devices (Chen & Chang 2004, Section 6)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _resect
from ._validate import (MAX_CURVE_SAMPLES, MAX_GRID_MARKS, MAX_GRID_SIDE, as_array, as_count, as_finite_float,
                        as_positive_float, input_error, instance_of)
from .pose import Pose
from .rays import Rays


class RayMap:
    """The ray model of Section 6.1: calibration marks on a grid of pixels (``grid_u`` columns, ``grid_v`` rows,
    strictly increasing, at least 4 each), each with its 3D point on an inner and on an outer calibration surface
    (device frame, row-major: mark (row j, col i) at index ``j * len(grid_u) + i``). Starting and passing points
    are interpolated by bicubic natural splines; a ray runs from the starting point through the passing point.
    Accuracy falls like h^4 inside the grid and like h^2 at its border: calibrate a few marks beyond the pixels
    you use."""

    __slots__ = ("_core",)

    def __init__(self, grid_u: ArrayLike, grid_v: ArrayLike, inner: ArrayLike, outer: ArrayLike) -> None:
        u = as_array(np.ravel(grid_u), "grid_u")
        v = as_array(np.ravel(grid_v), "grid_v")
        self._core = _resect.RayMap(u.tolist(), v.tolist(), as_array(inner, "inner", columns=3),
                                    as_array(outer, "outer", columns=3))

    def rays(self, pixels: ArrayLike) -> Rays:
        """The rays of pixels (N, 2) inside the calibrated grid."""
        o, d = self._core.rays(as_array(pixels, "pixels", columns=2))
        return Rays(o, d)

    def project(self, points_device: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """For device-frame points (N, 3): the pixel whose ray passes closest, and that distance (NaN if none)."""
        return self._core.project(as_array(points_device, "points_device", columns=3))

    @property
    def domain(self) -> tuple[float, float, float, float]:
        """(u_min, u_max, v_min, v_max) of the calibrated grid."""
        return self._core.domain


class CatadioptricDevice:
    """A simulated non-central catadioptric device: a pinhole camera (``focal_px``, default 500) looking at a convex
    spherical mirror of radius 1 at distance 3 (no single viewpoint), with exact ray tracing and two calibration
    spheres (radii 5 and 10). Its pixels span [-f/5, f/5]^2, about 94 deg around the axis pointing back at the
    camera; the rays do not depend on ``focal_px``, only how many pixels cover them."""

    __slots__ = ("_core",)

    def __init__(self, focal_px: float = 500.0) -> None:
        self._core = _resect.CatadioptricDevice(as_positive_float(focal_px, "focal_px"))

    def true_rays(self, pixels: ArrayLike) -> Rays:
        """The exact rays of pixels."""
        o, d = self._core.true_rays(as_array(pixels, "pixels", columns=2))
        return Rays(o, d)

    def project(self, points_device: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """For device-frame points (N, 3): the pixel whose true ray passes closest (the exact image through the
        mirror), and that distance (NaN if none)."""
        return self._core.project(as_array(points_device, "points_device", columns=3))

    def ray_map(self, rows: int, cols: int) -> RayMap:
        """A ray map calibrated on a ``rows`` x ``cols`` grid of marks spanning the device's pixels (each at least
        4, ``rows`` x ``cols`` at most 10^6 marks)."""
        r = as_count(rows, "rows", 4, MAX_GRID_SIDE)
        c = as_count(cols, "cols", 4, MAX_GRID_SIDE)
        if r * c > MAX_GRID_MARKS:
            raise input_error(f"rows x cols must be at most {MAX_GRID_MARKS:.0e} marks, got {r} x {c}",
                              reason="out_of_range", argument="rows", parameter="rows", value=r,
                              requirement=f"rows x cols <= {MAX_GRID_MARKS}")
        u0, u1, v0, v1 = self.domain
        us, vs = np.linspace(u0, u1, c), np.linspace(v0, v1, r)
        inner, outer = self._core.calibration_marks(us.tolist(), vs.tolist())
        return RayMap(us, vs, inner, outer)

    @property
    def domain(self) -> tuple[float, float, float, float]:
        """(u_min, u_max, v_min, v_max) of the pixels the device is used on."""
        return self._core.domain


@dataclass(frozen=True)
class Triangulation:
    """Points seen by two posed devices: ``points`` (N, 3, world), ``residuals`` (N, 2: distance to each ray),
    ``near_parallel`` and ``in_front`` (N,) flags."""

    points: NDArray[np.float64]
    residuals: NDArray[np.float64]
    near_parallel: NDArray[np.bool_]
    in_front: NDArray[np.bool_]


def triangulate(rays_a: Rays, pose_a: Pose, rays_b: Rays, pose_b: Pose) -> Triangulation:
    """The least-squares point of each pair of corresponding rays of two devices posed world -> device."""
    for value, name, cls, what in ((rays_a, "rays_a", Rays, "resect.Rays"), (pose_a, "pose_a", Pose, "resect.Pose"),
                                   (rays_b, "rays_b", Rays, "resect.Rays"), (pose_b, "pose_b", Pose, "resect.Pose")):
        instance_of(value, cls, name, what)
    x = _resect.triangulate(rays_a.origins, rays_a.directions, pose_a.R, pose_a.t, rays_b.origins, rays_b.directions,
                            pose_b.R, pose_b.t)
    return Triangulation(x.points, x.residuals, x.near_parallel, x.in_front)


def matching_curve(origin_world: ArrayLike, direction_world: ArrayLike, device_b: RayMap, pose_b: Pose, *,
                   depth_min: float = 1.0, depth_max: float = 1000.0, samples: int = 200,
                   tolerance: float = 1e-6) -> NDArray[np.float64]:
    """The pixels (M, 2) of device B (a ray map, posed world -> device) whose rays meet the world ray: a polyline,
    nearest depth first. ``samples`` (the depths tried, each a search over the ray map) in [2, 10^4]."""
    n = as_count(samples, "samples", 2, MAX_CURVE_SAMPLES)
    # the core checks 0 < depth_min < depth_max
    lo, hi = as_finite_float(depth_min, "depth_min"), as_finite_float(depth_max, "depth_max")
    tol = as_positive_float(tolerance, "tolerance")
    origin = as_array(origin_world, "origin_world", shape=(3,))
    direction = as_array(direction_world, "direction_world", shape=(3,))
    instance_of(device_b, RayMap, "device_b", "resect.RayMap")
    instance_of(pose_b, Pose, "pose_b", "resect.Pose")
    return _resect.matching_curve(origin, direction, device_b._core, pose_b.R, pose_b.t, lo, hi, n, tol)


def distance_to_curve(pixel: ArrayLike, curve: ArrayLike) -> float:
    """Distance (px) from a pixel to a matching-curve polyline."""
    p = as_array(pixel, "pixel", shape=(2,))
    c = as_array(curve, "curve", columns=2)
    if len(c) == 1:
        return float(np.linalg.norm(p - c[0]))
    a, b = c[:-1], c[1:]
    ab = b - a
    t = np.clip(np.sum((p - a) * ab, axis=1) / np.maximum(np.sum(ab * ab, axis=1), 1e-300), 0, 1)
    return float(np.min(np.linalg.norm(a + t[:, None] * ab - p, axis=1)))
