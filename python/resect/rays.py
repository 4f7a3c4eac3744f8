"""Generalized observations: rays (origin c, unit direction v) of a non-central device, and multi-camera rigs
(Chen & Chang 2004, Section 2)."""

from __future__ import annotations

from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _resect
from ._validate import as_array, as_count, input_error, instance_of
from .camera import Camera
from .pose import Pose


class Rays:
    """Rays ``origins[i] + s * directions[i]`` (s > 0) in the device frame; directions are normalized here."""

    __slots__ = ("origins", "directions")

    origins: NDArray[np.float64]
    directions: NDArray[np.float64]

    def __init__(self, origins: ArrayLike, directions: ArrayLike) -> None:
        o = as_array(origins, "origins", columns=3)
        d = as_array(directions, "directions", columns=3)
        if len(d):
            # each direction scaled to its largest component first: the core's norm of (1e200, 1e200, 1e200)
            # would overflow (and of 1e-200 underflow) to a zero direction
            scale = np.max(np.abs(d), axis=1)
            zero = ~(scale > 0)
            if zero.any():
                i = int(np.argmax(zero))
                raise input_error(f"ray direction {i} is zero; every ray needs a direction", reason="not_a_direction",
                                  argument="directions", index=i, value=d[i].tolist())
            d = d / scale[:, None]
        self.origins, self.directions = _resect.validate_rays(o, d)

    def __len__(self) -> int:
        return len(self.origins)

    def __repr__(self) -> str:
        return f"Rays(n={len(self)})"


class Rig:
    """Central cameras rigidly mounted together: camera ``i`` sees ``X_cam = camera_from_rig[i] * X_rig``."""

    __slots__ = ("cameras", "camera_from_rig", "_core")

    def __init__(self, cameras: Sequence[Camera], camera_from_rig_poses: Sequence[Pose]) -> None:
        cameras = list(cameras)
        poses = list(camera_from_rig_poses)
        for c in cameras:
            instance_of(c, Camera, "cameras", "list of resect.Camera")
        for p in poses:
            instance_of(p, Pose, "camera_from_rig_poses", "list of resect.Pose")
        if len(cameras) != len(poses):
            raise input_error(f"{len(cameras)} cameras but {len(poses)} poses; give one pose per camera",
                              reason="length_mismatch", argument="camera_from_rig_poses", actual=len(poses),
                              reference="cameras", expected=len(cameras))
        self.cameras = cameras
        self.camera_from_rig = poses
        self._core = _resect.Rig([c._core for c in cameras], [p.R for p in poses], [p.t for p in poses])

    def rays(self, camera_index: int, pixels: ArrayLike) -> Rays:
        """Rays in the rig frame of pixels (N, 2) of camera ``camera_index``."""
        i = as_count(camera_index, "camera_index", 0, len(self.cameras) - 1)
        origins, directions = self._core.rays(i, as_array(pixels, "pixels", columns=2))
        return Rays(origins, directions)

    def __repr__(self) -> str:
        return f"Rig(cameras={len(self.cameras)})"
