"""Accuracy measures of both papers (Wang & Zhao 2019 Section V and eq. 26; Chen & Chang 2004 eq. 18)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from . import _resect
from ._validate import as_array
from .camera import Camera
from .pose import Pose
from .rays import Rays


def attitude_error_deg(R_true: ArrayLike, R: ArrayLike) -> float:
    """The crane paper's e_att: the largest angle (deg) between corresponding columns of the two rotations."""
    return _resect.attitude_error_deg(as_array(R_true, "R_true", shape=(3, 3)), as_array(R, "R", shape=(3, 3)))


def position_error_pct(C_true: ArrayLike, C: ArrayLike) -> float:
    """The crane paper's e_pos: ``|C_true - C| / |C_true| * 100``."""
    c_true = as_array(C_true, "C_true", shape=(3,))
    return float(np.linalg.norm(c_true - as_array(C, "C", shape=(3,))) / np.linalg.norm(c_true) * 100.0)


def rotation_angle_deg(R_a: ArrayLike, R_b: ArrayLike) -> float:
    """The geodesic angle (deg) of the rotation taking ``R_a`` to ``R_b``."""
    return float(np.degrees(_resect.rotation_angle(as_array(R_a, "R_a", shape=(3, 3)), as_array(R_b, "R_b", shape=(3, 3)))))


def delta_o(pose_true: Pose, pose: Pose) -> float:
    """The crane paper's eq. 26 Delta-O: distance between the camera centres (units of the input)."""
    return float(np.linalg.norm(pose_true.center - pose.center))


def delta_phi_deg(pose_true: Pose, pose: Pose) -> float:
    """The crane paper's eq. 26 Delta-phi (deg): root sum of squares of the alpha, beta, gamma differences."""
    return _resect.delta_phi_deg(pose_true.R, pose_true.t, pose.R, pose.t)


def reprojection_rms(camera: Camera, pose: Pose, object_points: ArrayLike, image_points: ArrayLike) -> float:
    """RMS reprojection error (px) of a pose; points the camera cannot image count as infinite."""
    projected = camera.project(pose.transform(object_points))
    d2 = np.sum((projected - as_array(image_points, "image_points", columns=2)) ** 2, axis=1)
    d2[~np.isfinite(d2)] = np.inf
    return float(np.sqrt(np.mean(d2)))


def point_to_ray_rms(pose: Pose, object_points: ArrayLike, rays: Rays) -> float:
    """RMS distance (Chen & Chang eq. 18) between the posed world points and their rays."""
    return _resect.point_to_ray_rms(pose.R, pose.t, as_array(object_points, "object_points", columns=3),
                                    rays.origins, rays.directions)
