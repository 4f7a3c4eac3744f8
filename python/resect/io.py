"""Files: the JSON problem format of ``resect solve`` (documented in ``docs/formats.md``), and COLMAP's sparse models
(``read_colmap``, from :mod:`resect.colmap`)."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from . import _resect
from ._validate import as_array
from .camera import Camera
from .colmap import ColmapImage as ColmapImage, read_colmap as read_colmap
from .pose import Pose


@dataclass
class Problem:
    """One resection problem: a camera, control points and their image points, optional names and truth."""

    camera: Camera
    object_points: NDArray[np.float64]
    image_points: NDArray[np.float64]
    point_ids: list[str]
    pose_true: Pose | None = None
    name: str = ""


def _pose_from_json(d: dict[str, Any]) -> Pose:
    if "R" in d and "t" in d:
        return Pose(d["R"], d["t"])
    if "center" in d and "euler_yxz_deg" in d:
        alpha, beta, gamma = d["euler_yxz_deg"]
        return Pose.from_euler_yxz_deg(alpha, beta, gamma, d["center"])
    if "center" in d and "R" in d:
        return Pose.from_center(d["R"], d["center"])
    raise _resect.InputError("pose_true needs R and t, or center with euler_yxz_deg or R")


def problem_from_dict(d: dict[str, Any], name: str = "") -> Problem:
    """A problem from its parsed JSON."""
    for key in ("camera", "object_points", "image_points"):
        if key not in d:
            raise _resect.InputError(f"the problem has no {key!r} entry; see docs/formats.md")
    camera = Camera.from_dict(d["camera"])
    obj = as_array(d["object_points"], "object_points", columns=3)
    img = as_array(d["image_points"], "image_points", columns=2)
    ids = [str(i) for i in d.get("point_ids", range(1, len(obj) + 1))]
    if len(ids) != len(obj):
        raise _resect.InputError(f"point_ids has {len(ids)} entries for {len(obj)} object points")
    truth = _pose_from_json(d["pose_true"]) if "pose_true" in d else None
    return Problem(camera, obj, img, ids, truth, d.get("name", name))


def read_problem(path: str | Path) -> Problem:
    """Read a problem from a JSON file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise _resect.InputError(f"cannot read {path}: {exc.strerror}") from None
    try:
        d = json.loads(text)
    except json.JSONDecodeError as exc:
        raise _resect.InputError(f"{path} is not valid JSON: {exc}") from None
    if not isinstance(d, dict):
        raise _resect.InputError(f"{path} must hold a JSON object; see docs/formats.md")
    return problem_from_dict(d, path.stem)


def problem_to_dict(p: Problem) -> dict[str, Any]:
    """The JSON form of a problem."""
    d: dict[str, Any] = {
        "name": p.name,
        "camera": p.camera.to_dict(),
        "point_ids": p.point_ids,
        "object_points": p.object_points.tolist(),
        "image_points": p.image_points.tolist(),
    }
    if p.pose_true is not None:
        d["pose_true"] = {"R": p.pose_true.R.tolist(), "t": p.pose_true.t.tolist(),
                          "center": p.pose_true.center.tolist(),
                          "euler_yxz_deg": p.pose_true.euler_yxz_deg.tolist()}
    return d
