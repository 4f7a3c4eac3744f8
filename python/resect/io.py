"""Files: the JSON problem format of ``resect solve`` (documented in ``docs/formats.md``), and COLMAP's sparse models
(``read_colmap``, from :mod:`resect.colmap`)."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from . import _resect, _schema
from ._schema import Field
from ._validate import input_error, type_error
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


#: The fields of a problem file (docs/formats.md). ``camera`` is one of the camera forms (``Camera.from_dict``);
#: ``object_points`` holds N rows of 3 numbers, ``image_points`` (and ``image_points_exact``, kept for reference
#: and not used) N rows of 2, ``point_ids`` N strings or integers.
PROBLEM_FIELDS: tuple[Field, ...] = (
    Field("name", "text", required=False),
    Field("description", "text", required=False),
    Field("camera", "object"),
    Field("point_ids", "ids", required=False),
    Field("object_points", "rows", (3,)),
    Field("image_points", "rows", (2,)),
    Field("image_points_exact", "rows", (2,), required=False),
    Field("pose_true", "object", required=False),
)

#: The fields of ``pose_true``: ``R`` and ``t``, or ``center`` with ``euler_yxz_deg`` or with ``R`` (``R`` and
#: ``t`` win when all are given, as ``problem_to_dict`` writes them).
POSE_FIELDS: tuple[Field, ...] = (
    Field("R", "matrix", required=False),
    Field("t", "numbers", (3,), required=False),
    Field("center", "numbers", (3,), required=False),
    Field("euler_yxz_deg", "numbers", (3,), required=False),
)


def _pose_from_json(d: dict[str, Any], path: str = "pose_true") -> Pose:
    v = _schema.read_fields(d, path, POSE_FIELDS, "a pose")
    try:
        if "R" in v and "t" in v:
            return Pose(v["R"], v["t"])
        if "center" in v and "euler_yxz_deg" in v:
            alpha, beta, gamma = v["euler_yxz_deg"]
            return Pose.from_euler_yxz_deg(alpha, beta, gamma, v["center"])
        if "center" in v and "R" in v:
            return Pose.from_center(v["R"], v["center"])
    except _resect.InputError as exc:
        raise input_error(f"{path}: {exc}", argument=path) from None
    raise input_error(f"{path}: expected R and t, or center with euler_yxz_deg or with R, got "
                      f"{', '.join(v) or 'none of them'}", argument=path)


def problem_from_dict(d: Any, name: str = "") -> Problem:
    """A problem from its parsed JSON (the fields of :data:`PROBLEM_FIELDS`); a malformed one raises InputError
    naming the field's path (``camera.fx: expected a number, got "abc"``, ``image_points[3]: expected 2 numbers,
    got 3``)."""
    v = _schema.read_fields(_schema.obj(d, "the problem"), "", PROBLEM_FIELDS, "a problem")
    camera = Camera.from_dict(v["camera"], "camera")
    obj = _schema.rows(v["object_points"], "object_points", 3)
    img = _schema.rows(v["image_points"], "image_points", 2, len(obj))
    if "image_points_exact" in v:
        _schema.rows(v["image_points_exact"], "image_points_exact", 2, len(obj))
    ids = _schema.ids(v["point_ids"], "point_ids", len(obj)) if "point_ids" in v else \
        [str(i) for i in range(1, len(obj) + 1)]
    truth = _pose_from_json(v["pose_true"]) if "pose_true" in v else None
    return Problem(camera, obj, img, ids, truth, v.get("name", name))


def read_problem(path: str | Path) -> Problem:
    """Read a problem from a JSON file (UTF-8); anything malformed raises InputError naming the file and the
    field; a ``path`` that is not a path (``None``, a number, bytes) raises InputTypeError naming it."""
    if not isinstance(path, (str, Path)) and not hasattr(path, "__fspath__"):
        raise type_error(f"path must be a file's path, got {type(path).__name__}", argument="path")
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise _resect.InputError(f"cannot read {path}: {exc.strerror}") from None
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise input_error(f"{path}: not UTF-8 text (byte 0x{data[exc.start]:02x} at offset {exc.start})",
                          argument="path") from None
    try:
        d = json.loads(text)
    except json.JSONDecodeError as exc:
        raise input_error(f"{path}: not valid JSON: {exc}", argument="path") from None
    except RecursionError:
        raise input_error(f"{path}: not valid JSON: nested too deeply", argument="path") from None
    try:
        return problem_from_dict(d, path.stem)
    except _resect.InputError as exc:
        raise input_error(f"{path}: {exc}", argument=getattr(exc, "argument", None)) from None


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
