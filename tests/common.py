"""What several test files share: the repository's paths, the crane problems and the pose error measures."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import numpy as np

import resect as rs

#: The repository root.
ROOT = Path(__file__).resolve().parents[1]


def crane(name: str = "noncoplanar") -> rs.io.Problem:
    """One of the crane paper's stored problems (``"coplanar"`` or ``"noncoplanar"``)."""
    return rs.crane.load(name)


def crane_file(name: str = "noncoplanar") -> str:
    """The path of a stored crane problem's JSON file."""
    return str(resources.files("resect").joinpath("data", f"crane_{name}.json"))


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    """A uniformly drawn rotation matrix."""
    q = rng.normal(size=4)
    return rs.Pose.from_quaternion(q / np.linalg.norm(q), np.zeros(3)).R


def rotation_error_rad(truth: rs.Pose, pose: rs.Pose) -> float:
    """The angle (rad) of the rotation between two poses' attitudes."""
    return float(np.radians(rs.metrics.rotation_angle_deg(truth.R, pose.R)))


def translation_errors(truth: rs.Pose, pose: rs.Pose) -> tuple[float, float]:
    """The rotation error (rad) and the translation error relative to ``max(|t|, 1)``."""
    et = np.linalg.norm(pose.t - truth.t) / max(np.linalg.norm(truth.t), 1.0)
    return rotation_error_rad(truth, pose), float(et)


def center_errors(truth: rs.Pose, pose: rs.Pose) -> tuple[float, float]:
    """The rotation error (rad) and the camera centre's error relative to ``|C|``."""
    ec = np.linalg.norm(pose.center - truth.center) / np.linalg.norm(truth.center)
    return rotation_error_rad(truth, pose), float(ec)
