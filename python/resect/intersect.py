"""Forward intersection: 3D points from two or more posed images (``rs.intersect``), with the covariance of every
point (the poses' covariances propagated when they carry one) and a test of every observation.

The least squares, the covariance and the outlier test are those of the Rust core (``resect_core::triangulation::intersect``):
Gauss-Newton on the image residuals weighted by ``sigma^2 I + A S_pose A^T``; an observation is flagged when
``r^T Q^+ r > chi2_{1 - significance}(rank Q)``, ``Q`` the covariance of its residual (data snooping, Baarda),
the worst one removed and the point refitted while three or more images remain (with two, both are flagged).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Hashable, Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _resect
from ._validate import as_array, as_flag, as_open_unit, as_positive_float, input_error, type_error
from .camera import Camera
from .pose import Pose


@dataclass(frozen=True)
class IntersectedPoint:
    """One intersected point.

    ``point`` (3,), ``covariance`` (3, 3) and ``std`` (3,) in world units; ``images``: the indices of the images
    that saw it; per image (same order): ``residuals`` (m, 2; px, or rad for rays), ``statistics`` (the test
    values), ``outlier`` (bool, flagged observations are left out of the point); ``redundancy`` (2 x used images
    - 3) and ``chi_square`` (the weighted squared residuals of the used images, chi-square with ``redundancy``
    degrees of freedom when the model holds)."""

    point: NDArray[np.float64]
    covariance: NDArray[np.float64]
    images: tuple[int, ...]
    residuals: NDArray[np.float64]
    statistics: NDArray[np.float64]
    outlier: NDArray[np.bool_]
    redundancy: int
    chi_square: float

    @property
    def std(self) -> NDArray[np.float64]:
        """Standard deviations of the coordinates."""
        std: NDArray[np.float64] = np.sqrt(np.clip(np.diag(self.covariance), 0.0, None))
        return std

    def to_dict(self) -> dict[str, Any]:
        """Plain values (JSON-ready)."""
        return {"point": self.point.tolist(), "std": self.std.tolist(), "covariance": self.covariance.tolist(),
                "images": list(self.images), "residuals": self.residuals.tolist(),
                "statistics": self.statistics.tolist(), "outlier": self.outlier.tolist(),
                "redundancy": self.redundancy, "chi_square": self.chi_square}


def intersect(poses: Sequence[Pose], cameras: Camera | Sequence[Camera | None] | None,
              observations: Sequence[Mapping[Hashable, ArrayLike]], *,
              sigma_px: float = 1.0, sigma_rad: float = 1e-3, significance: float = 0.001,
              use_pose_covariance: bool = True) -> dict[Hashable, IntersectedPoint]:
    """Intersect every point seen in two or more images.

    ``poses[i]``: the pose world -> camera of image ``i``; ``cameras``: one :class:`Camera` for all images, or one
    per image, ``None`` for a generalized device whose observations are rays; ``observations[i]``: a mapping
    point id -> pixel ``(u, v)`` (or ray ``(ox, oy, oz, dx, dy, dz)`` in the device frame for a ``None`` camera).
    ``sigma_px`` / ``sigma_rad``: the noise of the observations. With ``use_pose_covariance`` the poses'
    ``covariance`` (when present) is propagated into the points'. Points seen in fewer than two images are left
    out of the result. Raises InputError (shapes, counts), DegenerateError (parallel rays)."""
    for value, name in ((poses, "poses"), (observations, "observations")):
        if isinstance(value, (str, bytes, dict)) or not hasattr(value, "__len__"):
            raise type_error(f"{name} must be a list (one entry per image), got {type(value).__name__}",
                             argument=name)
    k = len(poses)
    if len(observations) != k:
        raise input_error(f"{k} poses but {len(observations)} observation sets; give one per image",
                          reason="length_mismatch", argument="observations", actual=len(observations),
                          reference="poses", expected=k)
    if not (cameras is None or isinstance(cameras, Camera)) and (
            isinstance(cameras, (str, bytes, dict)) or not hasattr(cameras, "__len__")):
        raise type_error(f"cameras must be a resect.Camera, None or a list of them, got {type(cameras).__name__}",
                         argument="cameras")
    per_image: Sequence[Camera | None] = [cameras] * k if isinstance(cameras, Camera) or cameras is None else cameras
    if len(per_image) != k:
        raise input_error(f"{k} poses but {len(per_image)} cameras; give one camera per image (or one)",
                          reason="length_mismatch", argument="cameras", actual=len(per_image), reference="poses",
                          expected=k)
    for i, (pose, cam) in enumerate(zip(poses, per_image)):
        if not isinstance(pose, Pose):
            raise type_error(f"poses[{i}] must be a resect.Pose, got {type(pose).__name__}", argument="poses", index=i)
        if cam is not None and not isinstance(cam, Camera):
            raise type_error(f"cameras[{i}] must be a resect.Camera or None, got {type(cam).__name__}",
                             argument="cameras", index=i)
    sp, sr = as_positive_float(sigma_px, "sigma_px"), as_positive_float(sigma_rad, "sigma_rad")
    alpha = as_open_unit(significance, "significance")
    use_cov = as_flag(use_pose_covariance, "use_pose_covariance")
    for i, obs in enumerate(observations):
        if not hasattr(obs, "keys"):
            raise type_error(f"observations[{i}] must be a mapping point id -> observation, got "
                             f"{type(obs).__name__}", argument="observations", index=i)
    seen: dict[Hashable, list[int]] = {}
    for i, obs in enumerate(observations):
        for pid in obs:
            seen.setdefault(pid, []).append(i)
    result: dict[Hashable, IntersectedPoint] = {}
    for pid, images in seen.items():
        if len(images) < 2:
            continue
        sightings = []
        for i in images:
            pose = poses[i]
            cov = None
            if use_cov and pose.covariance is not None:
                cov = np.ascontiguousarray(pose.covariance, dtype=np.float64)
            cam = per_image[i]
            values = np.ravel(as_array(observations[i][pid], "observations", finite=False)).tolist()
            sightings.append((np.ascontiguousarray(pose.R), np.ascontiguousarray(pose.t), cov,
                              None if cam is None else cam._core, values))
        x = _resect.intersect(sightings, sp, sr, alpha)
        result[pid] = IntersectedPoint(point=x.point, covariance=x.covariance, images=tuple(images),
                                       residuals=x.residuals, statistics=x.statistics, outlier=x.outlier,
                                       redundancy=x.redundancy, chi_square=x.chi_square)
    return result
