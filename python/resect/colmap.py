"""COLMAP sparse models in TEXT format (``cameras.txt``, ``images.txt``, ``points3D.txt``) as resection problems.

Every registered image becomes a :class:`ColmapImage`: its camera (COLMAP's model, through
:meth:`resect.Camera.colmap`), COLMAP's pose of it (world -> camera, ``X_c = R X_w + t``), and its 2D-3D
correspondences, every keypoint that has a 3D point, in the file's order. Keypoints are converted to resect's
pixel convention (origin at the centre of the top-left pixel; COLMAP's is at its corner, half a pixel up and to the
left), like the principal point, so that they can be passed to ``solve_pnp`` and ``ransac_pnp`` unchanged. Rows are
kept as COLMAP has them: one 3D point may be seen at two keypoints of one image, and two 3D points may share their
coordinates.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterator, TypeVar

import numpy as np
from numpy.typing import NDArray

from ._validate import input_error
from .camera import Camera
from .pose import Pose

_T = TypeVar("_T")

#: COLMAP's pixel origin (the corner of the top-left pixel) in resect's (its centre).
COLMAP_PIXEL_OFFSET = 0.5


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


def _data_lines(path: Path) -> Iterator[tuple[int, list[str]]]:
    """The line numbers and fields of the lines that are not comments (empty lines kept: images.txt pairs its
    lines, and an image without keypoints has an empty second line)."""
    try:
        text = path.read_text()
    except OSError as exc:
        raise input_error(f"cannot read {path}: {exc.strerror or exc}", argument="folder") from None
    for number, line in enumerate(text.splitlines(), start=1):
        if not line.startswith("#"):
            yield number, line.split()


def _numbers(path: Path, number: int, fields: list[str], kind: Callable[[str], _T]) -> list[_T]:
    try:
        return [kind(f) for f in fields]
    except ValueError:
        raise input_error(f"{path}:{number}: expected numbers, got {' '.join(fields)!r}",
                          argument="folder") from None


def _cameras(path: Path) -> dict[int, Camera]:
    cameras: dict[int, Camera] = {}
    for number, fields in _data_lines(path):
        if not fields:
            continue
        if len(fields) < 5:
            raise input_error(f"{path}:{number}: expected CAMERA_ID MODEL WIDTH HEIGHT PARAMS...",
                              argument="folder")
        camera_id, width, height = _numbers(path, number, [fields[0], fields[2], fields[3]], int)
        params = _numbers(path, number, fields[4:], float)
        cameras[camera_id] = Camera.colmap(fields[1], params, width, height)
    return cameras


def _points(path: Path) -> dict[int, tuple[float, float, float]]:
    points: dict[int, tuple[float, float, float]] = {}
    for number, fields in _data_lines(path):
        if not fields:
            continue
        if len(fields) < 4:
            raise input_error(f"{path}:{number}: expected POINT3D_ID X Y Z ...", argument="folder")
        (point_id,) = _numbers(path, number, fields[:1], int)
        x, y, z = _numbers(path, number, fields[1:4], float)
        points[point_id] = (x, y, z)
    return points


def read_colmap(folder: str | Path) -> list[ColmapImage]:
    """The registered images of the COLMAP TEXT model in ``folder``, by image id.

    Raises InputError naming the file and line of anything that is not COLMAP's TEXT format, an image whose
    camera or 3D point is not in the model, or a missing file.
    """
    root = Path(folder)
    cameras = _cameras(root / "cameras.txt")
    points = _points(root / "points3D.txt")
    images: list[ColmapImage] = []
    lines = [(n, f) for n, f in _data_lines(root / "images.txt")]
    # a header line, then the keypoints' line (possibly empty); trailing empty lines end the file
    while lines and not lines[-1][1]:
        lines.pop()
    if len(lines) % 2:
        lines.append((lines[-1][0] + 1, []))
    for (number, header), (kp_number, keypoints) in zip(lines[::2], lines[1::2]):
        path = root / "images.txt"
        if len(header) < 10:
            raise input_error(f"{path}:{number}: expected IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME",
                              argument="folder")
        (image_id,) = _numbers(path, number, header[:1], int)
        qw, qx, qy, qz, tx, ty, tz = _numbers(path, number, header[1:8], float)
        (camera_id,) = _numbers(path, number, header[8:9], int)
        if camera_id not in cameras:
            raise input_error(f"{path}:{number}: camera {camera_id} is not in cameras.txt", argument="folder")
        if len(keypoints) % 3:
            raise input_error(f"{path}:{kp_number}: expected X Y POINT3D_ID triples", argument="folder")
        xy = np.array(_numbers(path, kp_number, keypoints[0::3] + keypoints[1::3], float),
                      dtype=np.float64).reshape(2, -1).T
        ids = np.array(_numbers(path, kp_number, keypoints[2::3], int), dtype=np.int64)
        seen = ids >= 0
        missing = [int(i) for i in ids[seen] if int(i) not in points]
        if missing:
            raise input_error(f"{path}:{kp_number}: 3D point {missing[0]} is not in points3D.txt",
                              argument="folder")
        object_points = np.array([points[int(i)] for i in ids[seen]], dtype=np.float64).reshape(-1, 3)
        images.append(ColmapImage(
            image_id=image_id, name=" ".join(header[9:]), camera_id=camera_id, camera=cameras[camera_id],
            pose=Pose.from_quaternion(np.array([qw, qx, qy, qz]), np.array([tx, ty, tz])),
            object_points=object_points, image_points=xy[seen] - COLMAP_PIXEL_OFFSET, point3d_ids=ids[seen]))
    return sorted(images, key=lambda image: image.image_id)
