"""The marker map: which fiducial markers an object carries and where (``docs/formats.md``, "Marker map").

A map names an OpenCV dictionary and lists markers by id, each with its side length and its pose on the object
(marker -> object); optionally it holds a ChArUco board, whose chessboard corners are then points of the object
too. Reading a map needs no OpenCV: the dictionaries are known here by name and size.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .. import _resect, _schema
from .._schema import Field
from .._validate import input_error, type_error
from ..pose import Pose
from ..sim import square_marker

#: OpenCV's predefined dictionaries (``cv2.aruco.DICT_*``) and how many markers each holds.
DICTIONARY_SIZES: dict[str, int] = {
    **{f"DICT_{b}X{b}_{n}": n for b in (4, 5, 6, 7) for n in (50, 100, 250, 1000)},
    "DICT_ARUCO_ORIGINAL": 1024,
    "DICT_APRILTAG_16H5": 30,
    "DICT_APRILTAG_25H9": 35,
    "DICT_APRILTAG_36H10": 2320,
    "DICT_APRILTAG_36H11": 587,
    "DICT_ARUCO_MIP_36H12": 250,
}

#: The fields of a marker map file.
MAP_FIELDS: tuple[Field, ...] = (
    Field("name", "text", required=False),
    Field("description", "text", required=False),
    Field("units", "text", required=False),
    Field("dictionary", "text", required=False),
    Field("markers", "ids", required=False),  # a list of marker objects, read by MARKER_FIELDS
    Field("charuco", "object", required=False),
)

#: The fields of one marker: its id, its side length and its pose on the object (``rvec`` or ``R``, with ``t``).
MARKER_FIELDS: tuple[Field, ...] = (
    Field("id", "number"),
    Field("size", "number"),
    Field("rvec", "numbers", (3,), required=False),
    Field("R", "matrix", required=False),
    Field("t", "numbers", (3,), required=False),
)

#: The fields of a ChArUco board, with its optional pose on the object.
CHARUCO_FIELDS: tuple[Field, ...] = (
    Field("squares_x", "size"),
    Field("squares_y", "size"),
    Field("square_length", "number"),
    Field("marker_length", "number"),
    Field("dictionary", "text"),
    Field("rvec", "numbers", (3,), required=False),
    Field("R", "matrix", required=False),
    Field("t", "numbers", (3,), required=False),
)

_F64 = NDArray[np.float64]


def marker_corners(size: float) -> _F64:
    """The 4 corners (4, 3) of a square marker of side ``size`` in its own frame, in OpenCV's order: top-left,
    top-right, bottom-right, bottom-left, centred on the origin in the z = 0 plane, x right, y up, z out of the
    marker towards the viewer (as ``cv2.SOLVEPNP_IPPE_SQUARE`` takes them)."""
    return square_marker(size)


@dataclass(frozen=True)
class Marker:
    """One square marker: its dictionary id, side length and pose marker -> object (``X_obj = R X_marker + t``)."""

    id: int
    size: float
    R: _F64 = field(default_factory=lambda: np.eye(3))
    t: _F64 = field(default_factory=lambda: np.zeros(3))

    @property
    def corners(self) -> _F64:
        """The 4 corners (4, 3) in the object frame, OpenCV's order (see :func:`marker_corners`)."""
        return marker_corners(self.size) @ self.R.T + self.t


@dataclass(frozen=True)
class Charuco:
    """A ChArUco board of ``squares_x`` by ``squares_y`` squares and its pose board -> object.

    The board frame is OpenCV's: origin at the outer top-left corner of the board, x along a row, y down the
    columns, z = 0 on the board (``cv2.aruco.CharucoBoard.getChessboardCorners``)."""

    squares_x: int
    squares_y: int
    square_length: float
    marker_length: float
    dictionary: str
    R: _F64 = field(default_factory=lambda: np.eye(3))
    t: _F64 = field(default_factory=lambda: np.zeros(3))

    @property
    def corner_count(self) -> int:
        return (self.squares_x - 1) * (self.squares_y - 1)

    @property
    def corners(self) -> _F64:
        """The inner chessboard corners (K, 3) in the object frame, by ChArUco corner id (row by row)."""
        i, j = np.meshgrid(np.arange(1, self.squares_x), np.arange(1, self.squares_y))
        board = np.column_stack([i.ravel(), j.ravel(), np.zeros(i.size)]).astype(np.float64) * self.square_length
        corners: _F64 = board @ self.R.T + self.t
        return corners


@dataclass(frozen=True)
class MarkerMap:
    """The markers of an object (by id) in one dictionary, and optionally a ChArUco board."""

    dictionary: str | None
    markers: tuple[Marker, ...] = ()
    charuco: Charuco | None = None
    name: str = ""
    units: str = ""

    def marker(self, marker_id: int) -> Marker | None:
        """The marker of this id, or None when the map has none."""
        for m in self.markers:
            if m.id == marker_id:
                return m
        return None

    @property
    def ids(self) -> tuple[int, ...]:
        return tuple(m.id for m in self.markers)

    @property
    def points(self) -> _F64:
        """Every 3D point the map defines (the markers' corners, then the board's corners), (N, 3)."""
        parts = [m.corners for m in self.markers]
        if self.charuco is not None:
            parts.append(self.charuco.corners)
        return np.vstack(parts)

    @property
    def extent(self) -> float:
        """The largest distance of a map point from the origin (a scale for drawing axes)."""
        return float(np.max(np.linalg.norm(self.points, axis=1)))


def dictionary_name(value: str, path: str) -> str:
    """The canonical name (``DICT_APRILTAG_36H11``) of an OpenCV dictionary given in any case, or an InputError
    naming ``path``."""
    name = value.strip().upper()
    if not name.startswith("DICT_"):
        name = "DICT_" + name
    if name not in DICTIONARY_SIZES:
        raise input_error(f"{path}: unknown dictionary {value!r}; expected one of OpenCV's "
                          f"{', '.join(DICTIONARY_SIZES)}", argument=path)
    return name


def _placement(v: dict[str, Any], path: str) -> tuple[_F64, _F64]:
    """The rotation and translation of a marker or board on the object from ``rvec`` or ``R`` and ``t``."""
    if "rvec" in v and "R" in v:
        raise input_error(f"{path}: give rvec or R, not both", argument=f"{path}.R")
    t = np.asarray(v.get("t", [0.0, 0.0, 0.0]), dtype=np.float64)
    if "rvec" in v:
        return Pose.from_rvec(v["rvec"], t).R, t
    if "R" in v:
        try:
            return Pose(v["R"], t).R, t
        except _resect.InputError as exc:
            raise input_error(f"{path}.R: {exc}", argument=f"{path}.R") from None
    return np.eye(3), t


def _positive(value: float, path: str) -> float:
    if value <= 0:
        raise _schema.wrong(path, "a positive number", value)
    return value


def _marker_from_dict(d: Any, path: str, dictionary: str) -> Marker:
    v = _schema.read_fields(_schema.obj(d, path), path, MARKER_FIELDS, "a marker")
    marker_id = v["id"]
    if marker_id != int(marker_id) or not 0 <= marker_id < DICTIONARY_SIZES[dictionary]:
        raise _schema.wrong(f"{path}.id", f"an integer id of {dictionary} (0 to {DICTIONARY_SIZES[dictionary] - 1})",
                            marker_id)
    R, t = _placement(v, path)
    return Marker(int(marker_id), _positive(v["size"], f"{path}.size"), R, t)


def _charuco_from_dict(d: dict[str, Any], path: str) -> Charuco:
    v = _schema.read_fields(d, path, CHARUCO_FIELDS, "a ChArUco board")
    for name in ("squares_x", "squares_y"):
        if v[name] < 2:
            raise _schema.wrong(f"{path}.{name}", "at least 2 squares", v[name])
    square = _positive(v["square_length"], f"{path}.square_length")
    marker = _positive(v["marker_length"], f"{path}.marker_length")
    if marker >= square:
        raise input_error(f"{path}.marker_length: must be smaller than square_length ({square:g}), got {marker:g}",
                          argument=f"{path}.marker_length")
    dictionary = dictionary_name(v["dictionary"], f"{path}.dictionary")
    # the board's white squares hold markers 0, 1, ...: the dictionary must have that many
    needed = (v["squares_x"] * v["squares_y"]) // 2
    if needed > DICTIONARY_SIZES[dictionary]:
        raise input_error(f"{path}.dictionary: {dictionary} holds {DICTIONARY_SIZES[dictionary]} markers; the board "
                          f"needs {needed}", argument=f"{path}.dictionary")
    R, t = _placement(v, path)
    return Charuco(v["squares_x"], v["squares_y"], square, marker, dictionary, R, t)


def marker_map_from_dict(d: Any) -> MarkerMap:
    """A marker map from its parsed JSON; a malformed one raises InputError naming the field's path
    (``markers[2].size: expected a positive number, got -1``)."""
    v = _schema.read_fields(_schema.obj(d, "the marker map"), "", MAP_FIELDS, "a marker map")
    raw = v.get("markers", [])
    if not isinstance(raw, list):
        raise _schema.wrong("markers", "a list of markers", raw)
    if raw and "dictionary" not in v:
        raise input_error("dictionary: missing (required with markers)", argument="dictionary")
    dictionary = dictionary_name(v["dictionary"], "dictionary") if "dictionary" in v else None
    markers: list[Marker] = []
    for i, m in enumerate(raw):
        assert dictionary is not None
        marker = _marker_from_dict(m, f"markers[{i}]", dictionary)
        if any(other.id == marker.id for other in markers):
            raise input_error(f"markers[{i}].id: id {marker.id} is listed twice", argument=f"markers[{i}].id")
        markers.append(marker)
    charuco = _charuco_from_dict(v["charuco"], "charuco") if "charuco" in v else None
    if not markers and charuco is None:
        raise input_error("markers: the map holds no markers and no charuco board", argument="markers")
    return MarkerMap(dictionary, tuple(markers), charuco, v.get("name", ""), v.get("units", ""))


def _placement_to_dict(R: _F64, t: _F64) -> dict[str, Any]:
    return {"rvec": Pose(R, t).rvec.tolist(), "t": t.tolist()}


def marker_map_to_dict(m: MarkerMap) -> dict[str, Any]:
    """The JSON form of a marker map (``marker_map_from_dict`` reads it back)."""
    d: dict[str, Any] = {}
    if m.name:
        d["name"] = m.name
    if m.units:
        d["units"] = m.units
    if m.dictionary is not None:
        d["dictionary"] = m.dictionary
    if m.markers:
        d["markers"] = [{"id": k.id, "size": k.size, **_placement_to_dict(k.R, k.t)} for k in m.markers]
    if m.charuco is not None:
        c = m.charuco
        d["charuco"] = {"squares_x": c.squares_x, "squares_y": c.squares_y, "square_length": c.square_length,
                        "marker_length": c.marker_length, "dictionary": c.dictionary,
                        **_placement_to_dict(c.R, c.t)}
    return d


def read_json_file(path: str | Path, what: str) -> Any:
    """The parsed JSON of a UTF-8 file; a missing or malformed file raises InputError naming it and ``what`` it
    should hold."""
    if not isinstance(path, (str, Path)):
        raise type_error(f"path must be a file's path, got {type(path).__name__}", argument="path")
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8-sig")
    except OSError as exc:
        raise input_error(f"cannot read the {what} {path}: {exc.strerror}", argument="path") from None
    except UnicodeDecodeError:
        raise input_error(f"{path}: not UTF-8 text", argument="path") from None
    try:
        return json.loads(text)
    except (json.JSONDecodeError, RecursionError) as exc:
        raise input_error(f"{path}: not valid JSON: {exc}", argument="path") from None


def read_marker_map(path: str | Path) -> MarkerMap:
    """Read a marker map from a JSON file; errors name the file and the field."""
    data = read_json_file(path, "marker map")
    try:
        return marker_map_from_dict(data)
    except _resect.InputError as exc:
        raise input_error(f"{path}: {exc}", argument=getattr(exc, "argument", None)) from None


def write_marker_map(m: MarkerMap, path: str | Path) -> None:
    Path(path).write_text(json.dumps(marker_map_to_dict(m), indent=2) + "\n", encoding="utf-8")
