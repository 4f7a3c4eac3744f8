"""Marker detection in one image with OpenCV's ArUco and ChArUco detectors: the object points of the map that an
image shows and their pixels."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from . import _opencv
from .markers import MarkerMap

_F64 = NDArray[np.float64]


@dataclass(frozen=True)
class Detection:
    """What one image shows of a marker map.

    ``object_points`` (N, 3) and ``image_points`` (N, 2, pixel origin at the centre of the top-left pixel) row by
    row; ``marker_ids`` the map's markers found (4 rows each, in the map's corner order), then the ChArUco corners
    found (``charuco_ids``, one row each)."""

    object_points: _F64
    image_points: _F64
    marker_ids: tuple[int, ...] = ()
    charuco_ids: tuple[int, ...] = ()

    @property
    def n_markers(self) -> int:
        return len(self.marker_ids)

    @property
    def n_points(self) -> int:
        return len(self.object_points)

    def observation(self) -> tuple[_F64, _F64] | None:
        """``(object_points, image_points)`` for the pose estimation, or None when nothing was found."""
        return (self.object_points, self.image_points) if self.n_points else None


def empty_detection() -> Detection:
    return Detection(np.zeros((0, 3)), np.zeros((0, 2)))


def _gray(image: NDArray[Any]) -> NDArray[np.uint8]:
    """An 8-bit single-channel copy of a gray, BGR or BGRA image."""
    cv2 = _opencv.cv2()
    img = np.asarray(image)
    if img.dtype != np.uint8:
        img = np.clip(img, 0, 255).astype(np.uint8)
    if img.ndim == 3 and img.shape[2] == 1:
        img = img[:, :, 0]
    if img.ndim == 3:
        code = cv2.COLOR_BGRA2GRAY if img.shape[2] == 4 else cv2.COLOR_BGR2GRAY
        img = cv2.cvtColor(img, code)
    if img.ndim != 2:
        raise ValueError(f"expected a gray or colour image, got an array of shape {np.shape(image)}")
    return img


def detector_parameters() -> Any:
    """OpenCV's detector parameters with sub-pixel corner refinement."""
    aruco = _opencv.cv2().aruco
    params = aruco.DetectorParameters()
    params.cornerRefinementMethod = aruco.CORNER_REFINE_SUBPIX
    return params


class Detector:
    """Finds the markers (and the ChArUco board) of ``marker_map`` in images; ids the map does not list are
    ignored."""

    def __init__(self, marker_map: MarkerMap) -> None:
        aruco = _opencv.cv2().aruco
        self.marker_map = marker_map
        self._aruco = None
        if marker_map.markers:
            assert marker_map.dictionary is not None
            self._aruco = aruco.ArucoDetector(_opencv.dictionary(marker_map.dictionary), detector_parameters())
        self._charuco = None
        board = marker_map.charuco
        if board is not None:
            cv_board = aruco.CharucoBoard((board.squares_x, board.squares_y), board.square_length,
                                          board.marker_length, _opencv.dictionary(board.dictionary))
            self._charuco = aruco.CharucoDetector(cv_board, aruco.CharucoParameters(), detector_parameters())

    def detect(self, image: NDArray[Any]) -> Detection:
        gray = _gray(image)
        obj: list[_F64] = []
        img: list[_F64] = []
        marker_ids: list[int] = []
        if self._aruco is not None:
            corners, ids, _rejected = self._aruco.detectMarkers(gray)
            found = [] if ids is None else ids.ravel().astype(int).tolist()
            for quad, marker_id in zip(corners, found):
                marker = self.marker_map.marker(marker_id)
                if marker is None or found.count(marker_id) > 1:  # not in the map, or seen twice: which is it?
                    continue
                marker_ids.append(marker.id)
                obj.append(marker.corners)
                img.append(np.asarray(quad, dtype=np.float64).reshape(4, 2))
        charuco_ids: list[int] = []
        if self._charuco is not None:
            assert self.marker_map.charuco is not None
            corners, ids, _marker_corners, _marker_ids = self._charuco.detectBoard(gray)
            if ids is not None and len(ids):
                charuco_ids = ids.ravel().astype(int).tolist()
                obj.append(self.marker_map.charuco.corners[charuco_ids])
                img.append(np.asarray(corners, dtype=np.float64).reshape(-1, 2))
        if not obj:
            return empty_detection()
        return Detection(np.vstack(obj), np.vstack(img), tuple(marker_ids), tuple(charuco_ids))
