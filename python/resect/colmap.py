"""COLMAP sparse models, in TEXT (``cameras.txt``, ``images.txt``, ``points3D.txt``) or BINARY format
(``cameras.bin``, ``images.bin``, ``points3D.bin``), as resection problems; :func:`read_colmap` is also
``resect.io.read_colmap``.

Every registered image becomes a :class:`ColmapImage`: its camera (COLMAP's model, through
:meth:`resect.Camera.colmap`), COLMAP's pose of it (world -> camera, ``X_c = R X_w + t``), and its 2D-3D
correspondences, every keypoint that has a 3D point, in the file's order. COLMAP puts the pixel origin at the corner
of the top-left pixel, resect at its centre: the reader moves the principal point and the keypoints by -0.5 px, both,
so that they can be passed to ``solve_pnp`` and ``ransac_pnp`` unchanged. Rows are kept as COLMAP has them: one 3D
point may be seen at two keypoints of one image, and two 3D points may share their coordinates.

The binary layouts are COLMAP's, little-endian: ``cameras.bin`` a uint64 count, then per camera uint32 id, int32
model id, uint64 width and height, the model's float64 parameters; ``images.bin`` a uint64 count, then per image
uint32 id, float64 qw qx qy qz tx ty tz, uint32 camera id, the name NUL-terminated, a uint64 count of keypoints and
per keypoint float64 x y and int64 3D point id (-1: none); ``points3D.bin`` a uint64 count, then per point uint64
id, float64 x y z, uint8 r g b, float64 error, a uint64 track length and per track element uint32 image id and
keypoint index.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ._colmap_models import COLMAP_CAMERA_MODELS, colmap_model_params
from ._resect import InputError, ResectError
from ._validate import input_error, type_error
from .camera import Camera
from .pose import Pose

#: COLMAP's pixel origin (the corner of the top-left pixel) in resect's (its centre).
COLMAP_PIXEL_OFFSET = 0.5

#: The files of a model, without their extension.
_FILES = ("cameras", "images", "points3D")
#: The extensions of the two formats, the one COLMAP prefers (binary) first.
_SUFFIXES = (".bin", ".txt")

_COUNT = np.dtype("<u8")
_CAMERA = np.dtype([("camera_id", "<u4"), ("model_id", "<i4"), ("width", "<u8"), ("height", "<u8")])
_IMAGE = np.dtype([("image_id", "<u4"), ("q", "<f8", (4,)), ("t", "<f8", (3,)), ("camera_id", "<u4")])
_POINT2D = np.dtype([("xy", "<f8", (2,)), ("point3d_id", "<i8")])
_POINT3D = np.dtype([("point3d_id", "<u8"), ("xyz", "<f8", (3,)), ("rgb", "u1", (3,)), ("error", "<f8"),
                     ("track_length", "<u8")])
_TRACK_ELEMENT = 8
#: The smallest image record: its header, an empty name's NUL and the keypoint count.
_MIN_IMAGE = _IMAGE.itemsize + 1 + _COUNT.itemsize
_MAX_SIZE = 2**32 - 1


@dataclass(frozen=True)
class ColmapImage:
    """One registered image of a COLMAP model and its correspondences."""

    image_id: int
    name: str
    camera_id: int
    camera: Camera
    #: COLMAP's pose of the image, world -> camera.
    pose: Pose
    #: (N, 3) the 3D points of the keypoints that have one, in the file's order.
    object_points: NDArray[np.float64]
    #: (N, 2) those keypoints in resect's pixel convention.
    image_points: NDArray[np.float64]
    #: (N,) the COLMAP ids of the 3D points.
    point3d_ids: NDArray[np.int64]


@dataclass(frozen=True)
class _ImageRecord:
    """An image as a file holds it (COLMAP's conventions), with where it is for the messages."""

    #: where the image's record is (text: its first line), and where its keypoints are (text: the second line)
    where: str
    points_where: str
    image_id: int
    q: NDArray[np.float64]
    t: NDArray[np.float64]
    camera_id: int
    name: str
    #: (K, 2) every keypoint, COLMAP's pixel convention.
    xy: NDArray[np.float64]
    #: (K,) their 3D point ids, -1 for none.
    point3d_ids: NDArray[np.int64]


@dataclass(frozen=True)
class _Points:
    """The 3D points of a model: ids sorted, coordinates in that order, and where ids are small enough (COLMAP
    numbers its points from 1) the row of every id, -1 for none, so that looking ids up is one gather."""

    file: str
    ids: NDArray[np.int64]
    xyz: NDArray[np.float64]
    row_of_id: NDArray[np.int64] | None


def _error(message: str) -> InputError:
    return input_error(message, argument="path")


# --- finding the model -------------------------------------------------------------------------------------------


def _present(folder: Path) -> dict[str, list[str]]:
    """The model files ``folder`` holds, by extension."""
    return {suffix: [name for name in _FILES if (folder / f"{name}{suffix}").is_file()] for suffix in _SUFFIXES}


def _holds_model_files(folder: Path) -> bool:
    return any(_present(folder).values())


def _model_suffix(folder: Path) -> str:
    """The extension of the model in ``folder``: binary where its three files are there (COLMAP's preference),
    else text; an error naming the missing files of an incomplete model."""
    present = _present(folder)
    for suffix in _SUFFIXES:
        if len(present[suffix]) == len(_FILES):
            return suffix
    suffix = max(_SUFFIXES, key=lambda s: len(present[s]))
    missing = [f"{name}{suffix}" for name in _FILES if name not in present[suffix]]
    raise _error(f"{folder} holds an incomplete COLMAP model: {', '.join(missing)} missing")


def _subfolders(path: Path) -> list[Path]:
    try:
        return sorted(p for p in path.iterdir() if p.is_dir())
    except OSError as exc:
        raise _error(f"cannot read {path}: {exc.strerror or exc}") from None


def model_folder(path: str | Path) -> Path:
    """The folder of the COLMAP model at ``path``: ``path`` itself when it holds model files, else its one
    subfolder that does (``sparse`` holding ``0``). Raises InputError when there is no model, or several."""
    if not isinstance(path, (str, Path)) and not hasattr(path, "__fspath__"):
        raise type_error(f"path must be a folder's path, got {type(path).__name__}", argument="path")
    root = Path(path)
    if not root.exists():
        raise _error(f"cannot read {root}: no such folder")
    if not root.is_dir():
        raise _error(f"{root} is a file; pass the folder of a COLMAP model (cameras, images and points3D, .bin or "
                     ".txt)")
    if _holds_model_files(root):
        return root
    models = [p for p in _subfolders(root) if _holds_model_files(p)]
    if not models:
        raise _error(f"no COLMAP model in {root}: expected cameras, images and points3D (.bin or .txt) in it or in "
                     "one of its folders")
    if len(models) > 1:
        names = ", ".join(p.name for p in models)
        raise _error(f"{root} holds {len(models)} COLMAP models ({names}); pass the folder of one of them, e.g. "
                     f"{models[0]}")
    return models[0]


# --- shared by both formats --------------------------------------------------------------------------------------


def _read_bytes(path: Path) -> bytes:
    try:
        return path.read_bytes()
    except OSError as exc:
        raise _error(f"cannot read {path}: {exc.strerror or exc}") from None


def _camera(where: str, camera_id: int, model: str, params: list[float], width: int, height: int) -> Camera:
    """The camera of one record of a cameras file, COLMAP's pixel convention; an error naming the record for a
    model resect does not support or parameters it refuses."""
    if model.upper() not in Camera.COLMAP_MODELS:
        kind = "has COLMAP's camera model" if colmap_model_params(model) is not None else "has the unknown model"
        raise _error(f"{where}: camera {camera_id} {kind} {model}, which resect does not support (it reads "
                     f"{', '.join(Camera.COLMAP_MODELS)})")
    if not (0 < width <= _MAX_SIZE and 0 < height <= _MAX_SIZE):
        raise _error(f"{where}: camera {camera_id} has an image size of {width} x {height} px")
    try:
        return Camera.colmap(model, params, width, height, pixel_origin="corner")
    except ResectError as exc:
        raise _error(f"{where}: camera {camera_id}: {exc}") from None


def _point_table(file: str, ids: NDArray[np.int64], xyz: NDArray[np.float64]) -> _Points:
    order = np.argsort(ids, kind="stable")
    ids, xyz = ids[order], xyz[order]
    twice = np.flatnonzero(ids[1:] == ids[:-1])
    if twice.size:
        raise _error(f"{file}: 3D point {int(ids[twice[0]])} appears twice")
    row_of_id = None
    if ids.size and ids[0] >= 0 and ids[-1] < 4 * ids.size + 2**20:
        row_of_id = np.full(int(ids[-1]) + 1, -1, dtype=np.int64)
        row_of_id[ids] = np.arange(ids.size)
    return _Points(file, ids, xyz, row_of_id)


def _rows(points: _Points, ids: NDArray[np.int64]) -> NDArray[np.int64]:
    """The row of each id in ``points``, -1 where there is none."""
    if points.row_of_id is not None:
        table = points.row_of_id
        inside = (ids >= 0) & (ids < table.size)
        return np.where(inside, table[np.where(inside, ids, 0)], -1)
    if not points.ids.size:
        return np.full(ids.shape, -1, dtype=np.int64)
    rows = np.minimum(np.searchsorted(points.ids, ids), points.ids.size - 1)
    return np.where(points.ids[rows] == ids, rows, -1)


def _image(record: _ImageRecord, cameras: dict[int, Camera], cameras_file: str, points: _Points) -> ColmapImage:
    """One image in resect's conventions: its camera, pose and the keypoints that have a 3D point."""
    camera = cameras.get(record.camera_id)
    if camera is None:
        raise _error(f"{record.where}: camera {record.camera_id} is not in {cameras_file}")
    seen = record.point3d_ids != -1
    ids = record.point3d_ids[seen]
    rows = _rows(points, ids)
    if np.any(rows < 0):
        missing = np.unique(ids[rows < 0])
        more = f" (and {missing.size - 1} more)" if missing.size > 1 else ""
        raise _error(f"{record.points_where}: image {record.image_id} ({record.name}) refers to 3D point "
                     f"{int(missing[0])}{more}, which is not in {points.file}")
    try:
        pose = Pose.from_colmap(record.q, record.t)
    except ResectError as exc:
        raise _error(f"{record.where}: the pose of image {record.image_id} ({record.name}): {exc}") from None
    return ColmapImage(
        image_id=record.image_id, name=record.name, camera_id=record.camera_id, camera=camera, pose=pose,
        object_points=np.ascontiguousarray(points.xyz[rows]),
        image_points=record.xy[seen] - COLMAP_PIXEL_OFFSET, point3d_ids=ids)


# --- TEXT --------------------------------------------------------------------------------------------------------


def _data_lines(path: Path) -> list[tuple[int, list[str]]]:
    """The line numbers and fields of the lines that are not comments (empty lines kept: images.txt pairs its
    lines, and an image without keypoints has an empty second line)."""
    data = _read_bytes(path)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise _error(f"{path}:{line}: not UTF-8 text (byte {exc.start})") from None
    return [(number, line.split()) for number, line in enumerate(text.splitlines(), start=1)
            if not line.startswith("#")]


def _numbers(where: str, fields: list[str], dtype: type[np.float64] | type[np.int64]) -> NDArray[Any]:
    try:
        return np.array(fields, dtype=dtype)
    except (ValueError, OverflowError):
        kind = "integers" if dtype is np.int64 else "numbers"
        shown = " ".join(fields)
        raise _error(f"{where}: expected {kind}, got {shown if len(shown) < 80 else shown[:77] + '...'!r}") from None


def _text_cameras(path: Path) -> dict[int, Camera]:
    cameras: dict[int, Camera] = {}
    for number, fields in _data_lines(path):
        if not fields:
            continue
        where = f"{path}:{number}"
        if len(fields) < 5:
            raise _error(f"{where}: expected CAMERA_ID MODEL WIDTH HEIGHT PARAMS...")
        camera_id, width, height = (int(v) for v in _numbers(where, [fields[0], fields[2], fields[3]], np.int64))
        params = _numbers(where, fields[4:], np.float64).tolist()
        cameras[camera_id] = _camera(where, camera_id, fields[1], params, width, height)
    return cameras


def _text_points(path: Path) -> _Points:
    ids: list[int] = []
    xyz: list[NDArray[np.float64]] = []
    for number, fields in _data_lines(path):
        if not fields:
            continue
        where = f"{path}:{number}"
        if len(fields) < 4:
            raise _error(f"{where}: expected POINT3D_ID X Y Z R G B ERROR TRACK...")
        ids.append(int(_numbers(where, fields[:1], np.int64)[0]))
        xyz.append(_numbers(where, fields[1:4], np.float64))
    return _point_table(path.name, np.array(ids, dtype=np.int64), np.array(xyz, dtype=np.float64).reshape(-1, 3))


def _text_image(path: Path, number: int, header: list[str], kp_number: int, keypoints: list[str]) -> _ImageRecord:
    where = f"{path}:{number}"
    if len(header) < 10:
        raise _error(f"{where}: expected IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME")
    ints = _numbers(where, [header[0], header[8]], np.int64)
    pose = _numbers(where, header[1:8], np.float64)
    kp_where = f"{path}:{kp_number}"
    if len(keypoints) % 3:
        raise _error(f"{kp_where}: expected X Y POINT3D_ID triples")
    xy = _numbers(kp_where, keypoints[0::3] + keypoints[1::3], np.float64).reshape(2, -1).T
    return _ImageRecord(where=where, points_where=kp_where, image_id=int(ints[0]), q=pose[:4], t=pose[4:],
                        camera_id=int(ints[1]), name=" ".join(header[9:]), xy=np.ascontiguousarray(xy),
                        point3d_ids=_numbers(kp_where, keypoints[2::3], np.int64))


def _text_images(path: Path) -> list[_ImageRecord]:
    lines = _data_lines(path)
    # a header line, then the keypoints' line (possibly empty); trailing empty lines end the file
    while lines and not lines[-1][1]:
        lines.pop()
    if len(lines) % 2:
        lines.append((lines[-1][0] + 1, []))
    return [_text_image(path, number, header, kp_number, keypoints)
            for (number, header), (kp_number, keypoints) in zip(lines[::2], lines[1::2])]


# --- BINARY ------------------------------------------------------------------------------------------------------


def _take(data: bytes, offset: int, dtype: np.dtype[Any], count: int, path: Path, what: str) -> NDArray[Any]:
    """``count`` items of ``dtype`` at ``offset``; an error naming the file, the byte offset and what was being
    read when the file ends before them."""
    need = dtype.itemsize * count
    if offset + need > len(data):
        raise _error(f"{path}: truncated at byte {offset}: reading {what} ({need} bytes), the file has "
                     f"{len(data) - offset} left")
    return np.frombuffer(data, dtype, count, offset)


def _record_count(data: bytes, path: Path, what: str, smallest: int) -> int:
    """The count at the start of a binary file, checked against the file's size (each record takes at least
    ``smallest`` bytes)."""
    count = int(_take(data, 0, _COUNT, 1, path, f"the number of {what}")[0])
    if count * smallest > len(data) - _COUNT.itemsize:
        raise _error(f"{path}: truncated: it declares {count} {what} of at least {smallest} bytes each, but holds "
                     f"{len(data)} bytes")
    return count


def _check_end(data: bytes, offset: int, path: Path, count: int, what: str) -> None:
    if offset != len(data):
        raise _error(f"{path}: {len(data) - offset} bytes after the last of its {count} {what} (byte {offset}); "
                     f"not a COLMAP {path.name} file")


def _binary_cameras(path: Path) -> dict[int, Camera]:
    data = _read_bytes(path)
    count = _record_count(data, path, "cameras", _CAMERA.itemsize)
    cameras: dict[int, Camera] = {}
    offset = _COUNT.itemsize
    for index in range(count):
        where = f"{path}: camera record {index} at byte {offset}"
        head = _take(data, offset, _CAMERA, 1, path, f"camera record {index}")[0]
        camera_id, model_id = int(head["camera_id"]), int(head["model_id"])
        if not 0 <= model_id < len(COLMAP_CAMERA_MODELS):
            raise _error(f"{where}: camera {camera_id} has the unknown camera model id {model_id} (COLMAP's are 0 to "
                         f"{len(COLMAP_CAMERA_MODELS) - 1})")
        model, names = COLMAP_CAMERA_MODELS[model_id]
        offset += _CAMERA.itemsize
        params = _take(data, offset, np.dtype("<f8"), len(names), path,
                       f"the {len(names)} parameters of camera record {index} ({model})").tolist()
        offset += 8 * len(names)
        cameras[camera_id] = _camera(where, camera_id, model, params, int(head["width"]), int(head["height"]))
    _check_end(data, offset, path, count, "cameras")
    return cameras


def _binary_image(data: bytes, offset: int, index: int, path: Path) -> tuple[_ImageRecord, int]:
    """The image record at ``offset`` and the offset after it."""
    where = f"{path}: image record {index} at byte {offset}"
    head = _take(data, offset, _IMAGE, 1, path, f"image record {index}")[0]
    start = offset + _IMAGE.itemsize
    end = data.find(b"\0", start)
    if end < 0:
        raise _error(f"{path}: truncated at byte {start}: the name of image record {index} has no terminating NUL")
    try:
        name = data[start:end].decode("utf-8")
    except UnicodeDecodeError:
        raise _error(f"{where}: the image name (byte {start}) is not UTF-8") from None
    offset = end + 1
    count = int(_take(data, offset, _COUNT, 1, path, f"the keypoint count of image record {index} ({name})")[0])
    offset += _COUNT.itemsize
    keypoints = _take(data, offset, _POINT2D, count, path, f"the {count} keypoints of image record {index} ({name})")
    record = _ImageRecord(where=where, points_where=where, image_id=int(head["image_id"]),
                          q=head["q"].astype(np.float64), t=head["t"].astype(np.float64),
                          camera_id=int(head["camera_id"]), name=name, xy=keypoints["xy"],
                          point3d_ids=keypoints["point3d_id"].astype(np.int64))
    return record, offset + _POINT2D.itemsize * count


def _binary_images(path: Path) -> list[_ImageRecord]:
    data = _read_bytes(path)
    count = _record_count(data, path, "images", _MIN_IMAGE)
    records: list[_ImageRecord] = []
    offset = _COUNT.itemsize
    for index in range(count):
        record, offset = _binary_image(data, offset, index, path)
        records.append(record)
    _check_end(data, offset, path, count, "images")
    return records


def _point_offsets(data: bytes, count: int, path: Path) -> NDArray[np.int64]:
    """The byte offset of every record of points3D.bin (each is as long as its track)."""
    size, head = len(data), _POINT3D.itemsize
    track_length = struct.Struct("<Q").unpack_from
    length_at = head - _COUNT.itemsize  # the track length ends the record's fixed part
    offsets: list[int] = []
    append = offsets.append
    offset = _COUNT.itemsize
    for index in range(count):
        if offset + head > size:
            raise _error(f"{path}: truncated at byte {offset}: reading point record {index} ({head} bytes), the file "
                         f"has {size - offset} left")
        (length,) = track_length(data, offset + length_at)
        end = offset + head + _TRACK_ELEMENT * length
        if end > size:
            raise _error(f"{path}: truncated at byte {offset + head}: reading the track of point record {index} "
                         f"({_TRACK_ELEMENT * length} bytes), the file has {size - offset - head} left")
        append(offset)
        offset = end
    _check_end(data, offset, path, count, "points")
    return np.array(offsets, dtype=np.int64)


def _gather(data: bytes, offsets: NDArray[np.int64], width: int) -> NDArray[np.uint8]:
    """The ``width`` bytes at each offset, one row each (in blocks of rows, to bound the index's memory)."""
    raw = np.frombuffer(data, np.uint8)
    out = np.empty((offsets.size, width), dtype=np.uint8)
    columns = np.arange(width)
    block = 1 << 16
    for start in range(0, offsets.size, block):
        out[start:start + block] = raw[offsets[start:start + block, None] + columns]
    return out


def _binary_points(path: Path) -> _Points:
    data = _read_bytes(path)
    count = _record_count(data, path, "points", _POINT3D.itemsize)
    offsets = _point_offsets(data, count, path)
    # each record's id and coordinates: the bytes before its colour
    head = np.dtype([("point3d_id", "<u8"), ("xyz", "<f8", (3,))])
    records = _gather(data, offsets, head.itemsize).view(head).reshape(count)
    return _point_table(path.name, records["point3d_id"].astype(np.int64), records["xyz"].astype(np.float64))


# --- the model ---------------------------------------------------------------------------------------------------


def read_colmap(path: str | Path) -> list[ColmapImage]:
    """The registered images of the COLMAP model at ``path``, by image id, in resect's conventions.

    ``path`` is the model's folder (``cameras``, ``images`` and ``points3D``, ``.bin`` or ``.txt``; the binary files
    where both are there, as COLMAP does) or a folder holding exactly one such folder (``sparse`` holding ``0``).
    Each image comes with its camera (``Camera.colmap(..., pixel_origin="corner")``: the principal point moved by
    -0.5 px to resect's pixel origin), COLMAP's pose (world -> camera) and its keypoints that have a 3D point, moved
    by -0.5 px likewise, with those points: pass them to ``solve_pnp`` or ``ransac_pnp`` as they are.

    Raises InputError (``argument`` "path") for a folder with no model or several, an incomplete model, a camera
    model resect does not support, an image whose camera or 3D point is not in the model, and anything that is not
    COLMAP's format, naming the file and line (text) or the record and byte offset (binary).
    """
    folder = model_folder(path)
    suffix = _model_suffix(folder)
    files = {name: folder / f"{name}{suffix}" for name in _FILES}
    if suffix == ".bin":
        cameras, points, records = (_binary_cameras(files["cameras"]), _binary_points(files["points3D"]),
                                    _binary_images(files["images"]))
    else:
        cameras, points, records = (_text_cameras(files["cameras"]), _text_points(files["points3D"]),
                                    _text_images(files["images"]))
    images = [_image(record, cameras, files["cameras"].name, points) for record in records]
    return sorted(images, key=lambda image: image.image_id)
