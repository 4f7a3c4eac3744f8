"""The simulation protocols of both papers, drawn by the seeded generators of the core (the same scenes in Rust,
Python and the benchmarks).

- :func:`wang_zhao_scene`: Wang & Zhao 2019, Section V.A (f = 800 px, 640 x 480, points in [-2,2]^2 x [0,4]).
- :func:`chen_chang_scene`: Chen & Chang 2004, Section 5 (rays from a disk of radius 10, points at depth
  10..500, Euler angles in [0, W], direction noise within a cone of S degrees).
- :func:`target_sequence`: a camera moving about a target (a square marker, a board, a crane's control points),
  frame after frame, smooth or jerky.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from . import _resect
from ._validate import (MAX_POINTS, as_count, as_finite_float, as_flag, as_points, as_seed, input_error,
                        type_error)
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


#: The motions of :func:`target_sequence`.
SEQUENCE_MOTIONS = ("smooth", "jerky")


@dataclass(frozen=True)
class SequenceFrame:
    """One simulated frame: the true pose, the indices of the target points in the image and their noisy pixels."""
    pose_true: Pose
    visible: np.ndarray
    image_points: np.ndarray


def square_marker(size: float = 0.1) -> np.ndarray:
    """The 4 corners of a square marker of side ``size``, centred in its z = 0 plane, in OpenCV's order
    (top-left, top-right, bottom-right, bottom-left)."""
    h = as_finite_float(size, "size") / 2.0
    return np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]])


def sequence_camera() -> Camera:
    """The camera of :func:`target_sequence`: the crane paper's virtual camera, f = 800 px, 640 x 480."""
    return Camera.pinhole(800.0, 800.0, 319.5, 239.5, 640, 480)


def target_sequence(target: Any, frames: int = 600, motion: str = "smooth", noise_px: float = 1.0,
                    distance: tuple[float, float] = (6.0, 15.0), max_tilt_deg: float = 70.0,
                    seed: int | None = 0) -> list[SequenceFrame]:
    """A camera moving about ``target`` (points in its own frame; a planar target in its z = 0 plane, seen from
    +z) through :func:`sequence_camera`: the distance between ``distance`` target sizes (the largest distance
    between two target points), the viewing direction tilted from 0 to ``max_tilt_deg`` from the target's
    normal, rolling and panning; ``motion`` "smooth" (slow sinusoids) or "jerky" (with a hand shake). Pixels
    get Gaussian noise ``noise_px``; points outside the image are not observed."""
    pts = as_points(target, "target", 3)
    if motion not in SEQUENCE_MOTIONS:
        raise input_error(f"motion must be one of {', '.join(SEQUENCE_MOTIONS)}, got {motion!r}", argument="motion")
    near, far = (as_finite_float(v, "distance") for v in distance)
    raw = _resect.target_sequence(pts, as_count(frames, "frames", 1, 10**7), motion,
                                  as_finite_float(noise_px, "noise_px"), (near, far),
                                  as_finite_float(max_tilt_deg, "max_tilt_deg"), as_seed(seed))
    return [SequenceFrame(Pose(np.array(r), np.array(t)), np.array(v, dtype=np.int64),
                          np.array(px, dtype=np.float64).reshape(-1, 2)) for r, t, v, px in raw]
