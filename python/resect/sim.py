"""The simulation protocols of both papers, drawn by the seeded generators of the core (the same scenes in Rust,
Python and the benchmarks).

- :func:`wang_zhao_scene`: Wang & Zhao 2019, Section V.A (f = 800 px, 640 x 480, points in [-2,2]^2 x [0,4]).
- :func:`chen_chang_scene`: Chen & Chang 2004, Section 5 (rays from a disk of radius 10, points at depth
  10..500, Euler angles in [0, W], direction noise within a cone of S degrees).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import _resect
from ._validate import MAX_POINTS, as_count, as_finite_float, as_flag, as_seed, input_error, type_error
from .camera import Camera
from .pose import Pose
from .rays import Rays


@dataclass(frozen=True)
class Scene:
    """A simulated problem: world points, their observations (pixels and a camera, or rays) and the truth."""

    object_points: np.ndarray
    observations: object
    pose_true: Pose
    camera: Camera | None = None
    rays: Rays | None = None
    observations_true: object = None

    @property
    def image_points(self) -> np.ndarray:
        """The observed pixels (central scenes)."""
        if self.camera is None:
            raise AttributeError("a generalized scene has rays, not image points")
        return self.observations  # type: ignore[return-value]


def wang_zhao_scene(n: int = 6, noise_px: float = 0.0, coplanar: bool = False, attitude_deg: float | None = None,
                    seed: int | None = 0) -> Scene:
    """The crane paper's simulated scene: ``n`` control points, pixel noise ``noise_px`` (sigma, px), coplanar
    (z = 0) or not, a random attitude or the given tilt (deg) of the viewing direction (Fig. 10 experiment).
    ``n`` in [3, 10^6]."""
    s = _resect.wang_zhao_scene(as_count(n, "n", 3, MAX_POINTS), as_finite_float(noise_px, "noise_px"),
                                as_flag(coplanar, "coplanar"),
                                None if attitude_deg is None else as_finite_float(attitude_deg, "attitude_deg"),
                                as_seed(seed))
    return Scene(object_points=s.object_points, observations=s.image_points, pose_true=Pose(s.R, s.t),
                 camera=Camera.pinhole(s.fx, s.fy, s.cx, s.cy, s.width, s.height),
                 observations_true=s.image_points_true)


def chen_chang_scene(n_rays: int = 50, w_deg: float = 50.0, s_deg: float = 0.0,
                     depth: tuple[float, float] = (10.0, 500.0), seed: int | None = 0) -> Scene:
    """Chen & Chang's simulated generalized device: ``n_rays`` rays, rotation Euler angles in [0, w_deg], direction
    noise uniform in [0, s_deg] degrees, points at distance ``depth`` along their rays. ``n_rays`` in
    [3, 10^6]."""
    count = as_count(n_rays, "n_rays", 3, MAX_POINTS)
    if isinstance(depth, (str, bytes)) or not hasattr(depth, "__len__"):
        raise type_error(f"depth must be a pair (near, far), got {depth!r}", argument="depth")
    if len(depth) != 2:
        raise input_error(f"depth must be a pair (near, far), got {depth!r}", argument="depth")
    near, far = as_finite_float(depth[0], "depth"), as_finite_float(depth[1], "depth")
    s = _resect.chen_chang_scene(count, as_finite_float(w_deg, "w_deg"), as_finite_float(s_deg, "s_deg"),
                                 (near, far), as_seed(seed))
    rays = Rays(s.origins, s.directions)
    return Scene(object_points=s.object_points, observations=rays, pose_true=Pose(s.R, s.t), rays=rays,
                 observations_true=Rays(s.origins, s.directions_true))
